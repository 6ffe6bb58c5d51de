"""What every decoder makes of its bytes: readings, in the twin's units, named once here.

A decoder (one per format, in ``uuvtwin.live.formats``) turns bytes into :class:`Reading`
objects whatever carried the bytes: a serial line, a socket, a log file. The live source and
the importers build frames from readings alone, so they never see a format.

Units and frames as everywhere in the twin: SI, radians (latitude and longitude too), NED
world, FRD body.
"""

from dataclasses import dataclass, field
from typing import Literal, Protocol

import numpy as np

FIELDS: dict[str, str] = {
    "latitude": "rad, WGS84",
    "longitude": "rad, WGS84",
    "height": "m above the WGS84 ellipsoid",
    "north": "m, local NED position (from the origin)",
    "east": "m, local NED position",
    "down": "m, local NED position",
    "depth": "m below the surface",
    "altitude": "m above the seabed",
    "roll": "rad",
    "pitch": "rad",
    "heading": "rad, clockwise from true north, 0 to 2 pi",
    "p": "rad/s, body roll rate",
    "q": "rad/s, body pitch rate",
    "r": "rad/s, body yaw rate",
    "u": "m/s, body forward velocity (FRD)",
    "v": "m/s, body starboard velocity",
    "w": "m/s, body down velocity",
    "vn": "m/s, velocity over ground north",
    "ve": "m/s, velocity over ground east",
    "vd": "m/s, velocity over ground down",
    "speed": "m/s, speed over ground",
    "course": "rad, course over ground",
    "pressure": "Pa, absolute",
    "temperature": "degrees Celsius",
    "fom": "m/s, DVL figure of merit (velocity uncertainty)",
    "usbl_north": "m, USBL fix of the vehicle relative to the transceiver, NED",
    "usbl_east": "m",
    "usbl_down": "m",
    "bearing_h": "rad, light bearing in the image, horizontal",
    "bearing_v": "rad, light bearing in the image, vertical",
    "n": "rad/s, propeller speed",
    "delta_s": "rad, stern planes",
    "delta_r": "rad, rudder",
    "mav_type": "MAVLink MAV_TYPE of the vehicle (HEARTBEAT): 12 submarine, 2 quadrotor ...",
}
"""Every field a reading may carry, with its unit: the one vocabulary of the real platform."""

Sensor = Literal[
    "ins", "dvl", "depth", "gps", "usbl", "camera", "photodetector", "actuators", "control"
]
"""``control``: a control channel's message in our binary frame (a command, a tick), never a
measurement: only a decoder asked for them makes such readings."""


@dataclass(slots=True)
class Reading:
    """One decoded message: what it measured, by field name (keys of :data:`FIELDS`)."""

    kind: str
    """The format's own name of the message: GGA, ATTITUDE, velocity, ..."""
    sensor: Sensor
    """Which of the twin's sensor slots it feeds (the sensor table's rows)."""
    fused: bool
    """A navigation solution the vehicle computed itself (INS, autopilot EKF), not a raw
    sensor: the live source shows it as it is instead of running our filter over it."""
    values: dict[str, float] = field(default_factory=dict)
    time: float | None = None
    """s since the Unix epoch, from the message itself where it has a full date and time;
    None where it has none (the receiver's clock then stamps it)."""
    time_of_day: float | None = None
    """s since midnight UTC, where the message has a time but no date (NMEA GGA)."""
    valid: bool = True
    """The message says its measurement is good (a fix, bottom lock, a valid DVL velocity)."""
    offset: int | None = None
    """Byte offset of the message's first byte in the stream (for a file's report)."""
    text: str | None = None
    """The message's text, where its format carries one (an auth token, an error's detail)."""


@dataclass
class Counters:
    """What a decoder has seen, for the link panel and an import's report."""

    bytes: int = 0
    messages: int = 0
    """Messages decoded, whatever their kind (known kinds make readings)."""
    kinds: dict[str, int] = field(default_factory=dict)
    checksum_errors: int = 0
    framing_errors: int = 0
    """Frames that began but could not be read: bad length, truncated, unparseable."""
    skipped: int = 0
    """Bytes thrown away between frames (garbage, or the rest of a damaged frame)."""
    problems: list[tuple[int, str]] = field(default_factory=list)
    """(byte offset, what is wrong), the first :data:`MAX_PROBLEMS` of them."""

    def problem(self, offset: int, what: str) -> None:
        if len(self.problems) < MAX_PROBLEMS:
            self.problems.append((offset, what))

    def counted(self, kind: str) -> None:
        self.messages += 1
        self.kinds[kind] = self.kinds.get(kind, 0) + 1


MAX_PROBLEMS = 100


@dataclass(slots=True)
class Columns:
    """The readings of one message kind in one decoder call (a MAVLink or NMEA decoder's
    ``decode``), a row each: a log's millions of messages never become objects one by one."""

    kind: str
    sensor: Sensor
    fused: bool
    order: np.ndarray
    """int, each row's frame number among the call's frames: the stream's order"""
    offset: np.ndarray
    """int64, each row's frame's first byte in the stream"""
    values: dict[str, np.ndarray]
    """float64 columns"""
    present: dict[str, np.ndarray]
    """bool, for a value that some rows do not have"""
    time: np.ndarray | None
    """float64, s since the Unix epoch; NaN: none (None: no row has one)"""
    valid: np.ndarray | None
    """bool (None: every row is valid)"""
    time_of_day: np.ndarray | None = None
    """float64, s since midnight UTC where a message has a time but no date; NaN: none"""

    def readings(self) -> list[Reading]:
        names = list(self.values)
        columns = [self.values[k].tolist() for k in names]
        n = len(self.order)
        # the columns are of one length (strict would cost a check a row)
        values = [dict(zip(names, row, strict=False)) for row in zip(*columns, strict=False)]
        if not names:
            values = [{} for _ in range(n)]
        for name, present in self.present.items():
            for i in np.flatnonzero(~present).tolist():
                del values[i][name]
        times = (
            [None] * n if self.time is None else [None if t != t else t for t in self.time.tolist()]
        )
        valid = [True] * n if self.valid is None else self.valid.tolist()
        kind, sensor, fused = self.kind, self.sensor, self.fused
        if self.time_of_day is None:
            rows = zip(values, times, valid, self.offset.tolist(), strict=False)
            return [Reading(kind, sensor, fused, v, t, None, ok, at) for v, t, ok, at in rows]
        tods = [None if t != t else t for t in self.time_of_day.tolist()]
        both = zip(values, times, tods, valid, self.offset.tolist(), strict=False)
        return [Reading(kind, sensor, fused, v, t, d, ok, at) for v, t, d, ok, at in both]


def readings(batch: list[Columns]) -> list[Reading]:
    """A batch's readings as objects, in the stream's order."""
    if len(batch) == 1:
        return batch[0].readings()
    if not batch:
        return []
    made = [r for columns in batch for r in columns.readings()]
    order = np.argsort(np.concatenate([c.order for c in batch]), kind="stable")
    return [made[i] for i in order.tolist()]


class Decoder(Protocol):
    """A format's decoder: bytes in, in any chunks, readings out. It never raises on bad
    input: it counts it (``counters``), skips to the next frame it can find and goes on."""

    format: str
    counters: Counters

    def feed(self, data: bytes) -> list[Reading]: ...
