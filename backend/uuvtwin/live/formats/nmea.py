"""NMEA 0183 sentences from a GNSS receiver, an INS or a Nortek DVL, read with pynmeagps'
message definitions.

A whole buffer's sentences are framed, checked and read into columns in compiled code
(:mod:`.nmea_scan`): a sentence runs from ``$`` or ``!`` to the line end (a log's leading
timestamp or prefix is skipped, a sentence split over chunks is joined), its checksum is
checked (a sentence without one is accepted), and the fields of GGA, RMC, VTG, ZDA, HDT, THS
and PASHR are read where pynmeagps' payload definitions put them, coordinates rounded as
its ``dmm2ddd`` rounds them; PHTRO, PRDID and Nortek's PNORBT / PNORWT, which pynmeagps does
not know, are definitions in its format (:data:`USER_DEFINED`, what its ``userdefined``
parameter takes). pynmeagps' own ``NMEAMessage`` takes ~150 us a GGA and Python's string
splitting ~10 us a sentence; a log has millions. The readings come as columns, a kind at a
time (:meth:`Decoder.decode`, for a log), or as :class:`Reading` objects in the stream's
order (:meth:`Decoder.feed`, for a link). The encoder builds ``NMEAMessage``.

Readings, in the twin's units (SI, radians, FRD body frame):

- GGA: gps latitude, longitude, height (MSL altitude + geoid separation), time of day;
  valid when the fix quality is above 0.
- RMC: gps latitude, longitude, speed, course, full UTC time; valid when the status is A.
- VTG: gps speed and course. ZDA: gps time alone.
- HDT, THS: ins heading (THS valid unless its mode is V).
- PASHR: ins roll, pitch, heading, in three layouts: the time-first one of the RT300, Trimble
  and Hemisphere receivers (``$PASHR,hhmmss.ss,HHH.HH,T,RRR.RR,PPP.PP,heave,...``, with or
  without the trailing IMU status field), Ashtech's ``$PASHR,ATT,`` (GPS time of week, no
  UTC time; valid when its reset flag is 0) and ``$PASHR,HPR,``. We take all of them as
  roll positive starboard down and pitch positive bow up, the FRD signs and the usual ones
  of attitude sentences; the Trimble and Spectra pages we read list the fields without
  their signs, so this is not checked against a manufacturer's document.
- PHTRO (iXblue attitude): pitch with a letter, M bow up / P bow down; roll with a letter,
  B port down / T port up. Port down is negative FRD roll.
- PRDID (Teledyne RDI's, sent by many AHRS): pitch, roll, heading; pitch positive bow up,
  roll positive heeling to starboard (as QPS and Norwegian Subsea document it): both FRD.
- PNORBT6/7/8/9 (Nortek DVL bottom track, data formats 356 to 359; the even ones carry
  ``TAG=`` before each value): dvl u, v, w, the DVL's XYZ velocity (Nortek: X towards beam 1,
  right-handed, Z out of the transducer face; a down-looking DVL with beam 1 forward gives
  FRD as it is), fom, altitude as the mean of the beams' vertical distances; invalid
  velocities are -32.768, invalid distances 0.
- PNORWT (water track) and Nortek's per-beam or speed-and-direction formats (PNORBT0/1/3/4,
  the Signature's PNORBT) are counted but make no reading: a water-relative velocity has no
  field in :data:`uuvtwin.live.reading.FIELDS`, and one beam or a direction is no body
  velocity.
"""

import functools
import math
from datetime import UTC, date, datetime, time

import numpy as np
from pynmeagps import NMEAMessage, calc_checksum
from pynmeagps.nmeatypes_core import GET

from uuvtwin.live.formats import nmea_scan as scan
from uuvtwin.live.formats.nmea_scan import KNOT, MAX_SENTENCE, NORTEK_INVALID_VELOCITY, USER_DEFINED
from uuvtwin.live.reading import MAX_PROBLEMS, Columns, Counters, Reading, Sensor

__all__ = ["KNOT", "MAX_SENTENCE", "NORTEK_INVALID_VELOCITY", "USER_DEFINED", "Decoder", "encode"]

_ATTITUDE = ("roll", "pitch", "heading")
_MAKES: dict[str, tuple[Sensor, tuple[str, ...], bool, bool]] = {
    "GGA": ("gps", ("latitude", "longitude", "height"), False, True),
    "RMC": ("gps", ("latitude", "longitude", "speed", "course"), True, True),
    "VTG": ("gps", ("speed", "course"), False, False),
    "ZDA": ("gps", (), True, True),
    "HDT": ("ins", ("heading",), False, False),
    "THS": ("ins", ("heading",), False, False),
    "PASHR": ("ins", _ATTITUDE, False, True),
    "PHTRO": ("ins", _ATTITUDE, False, False),
    "PRDID": ("ins", _ATTITUDE, False, False),
    **{
        f"PNORBT{n}": ("dvl", ("u", "v", "w", "fom", "altitude"), True, False) for n in (6, 7, 8, 9)
    },
}
"""Per kind of :data:`nmea_scan.KINDS`: its sensor, its values, whether it has a time, a time
of day."""
assert tuple(_MAKES) == scan.KINDS
_COLUMN = {name: i for i, name in enumerate(scan.VALUES)}
_MADE = [
    (kind, sensor, tuple((name, _COLUMN[name], 1 << _COLUMN[name]) for name in names))
    for kind, (sensor, names, _, _) in _MAKES.items()
]
"""Per kind: (kind, sensor, its values as (name, column, bit))."""
FEW = 64
"""sentences of a call counted by kind in Python, not numpy (whose calls cost more than a
link's line or two takes to count)"""


class Decoder:
    """NMEA bytes in any chunks -> readings, as :class:`Reading` objects (:meth:`feed`, for a
    link) or as columns, one :class:`Columns` a kind (:meth:`decode`, for a log); garbage,
    damaged and unknown sentences counted."""

    format = "nmea"

    def __init__(self) -> None:
        self.counters = Counters()
        self._pending = b""
        self._start = 0
        """Stream offset of ``_pending[0]``."""
        self._rows = scan.rows_for(np.empty(0, dtype=np.uint8))
        """room for a call's sentences, grown to the longest call's"""

    @property
    def pending(self) -> int:
        """Bytes held for a sentence not yet ended."""
        return len(self._pending)

    def feed(self, data: bytes) -> list[Reading]:
        """The readings of ``data`` (and of what an earlier call held back), in order."""
        rows, start = self._scan(data)
        if not len(rows.ints):
            return []
        ints = rows.ints.tolist()
        floats = rows.floats[:, scan.F_VALUES :].tolist()
        outcome = rows.flags[:, scan.OUTCOME].tolist()
        out = []
        for (at, _, _, _, k, _, _, bits), f, made in zip(ints, floats, outcome, strict=True):
            if made > scan.INVALID:
                continue
            kind, sensor, names = _MADE[k]
            values = {name: f[j] for name, j, bit in names if bits & bit}
            t = f[-2] if bits & scan.TIME_BIT else None
            tod = f[-1] if bits & scan.TOD_BIT else None
            out.append(Reading(kind, sensor, False, values, t, tod, made == scan.VALID, start + at))
        return out

    def decode(self, data: bytes) -> list[Columns]:
        """The readings of ``data`` (and of what an earlier call held back), by kind."""
        rows, start = self._scan(data)
        outcome = rows.flags[:, scan.OUTCOME]
        made = np.flatnonzero(outcome <= scan.INVALID)
        kind = rows.ints[made, scan.KIND]
        unique, first = np.unique(kind, return_index=True)
        out = []
        for i in np.argsort(first).tolist():
            name = scan.KINDS[unique[i]]
            sensor, names, has_time, has_tod = _MAKES[name]
            order = made[kind == unique[i]]
            bits = rows.ints[order, scan.BITS]
            floats = rows.floats[order]
            values: dict[str, np.ndarray] = {}
            present: dict[str, np.ndarray] = {}
            for value in names:
                j = _COLUMN[value]
                values[value] = floats[:, scan.F_VALUES + j]
                has = (bits & (1 << j)) != 0
                if not has.all():
                    present[value] = has
            out.append(
                Columns(
                    name,
                    sensor,
                    False,
                    order,
                    rows.ints[order, scan.AT] + start,
                    values,
                    present,
                    floats[:, scan.F_TIME] if has_time else None,
                    outcome[order] == scan.VALID,
                    floats[:, scan.F_TOD] if has_tod else None,
                )
            )
        return out

    def _scan(self, data: bytes) -> tuple[scan.Rows, int]:
        """The sentences of ``data`` and what was held, counted; their rows, and the stream
        offset of the rows' buffer."""
        counters = self.counters
        counters.bytes += len(data)
        held = self._pending + bytes(data)
        buf = np.frombuffer(held, dtype=np.uint8)
        room = max(0, MAX_PROBLEMS - len(counters.problems))
        self._rows = scan.rows_for(buf, self._rows)
        found = scan.scan(buf, room, self._rows)
        rows = found.rows
        counters.checksum_errors += found.checksum_errors
        counters.framing_errors += found.framing_errors
        counters.skipped += found.skipped
        problems = []
        if len(found.problem):
            for kind, at, a, b in found.problem.tolist():
                problems.append((at, scan.describe(kind, a, b, buf, at)))
        if found.unreadable:
            unreadable = np.flatnonzero(rows.flags[:, scan.OUTCOME] == scan.UNREADABLE)
            ints = rows.ints[unreadable]
            counters.framing_errors += len(unreadable)
            counters.skipped += int((ints[:, scan.END] - ints[:, scan.AT] + 1).sum())
            for row in unreadable[:room].tolist():
                problems.append((int(rows.ints[row, scan.AT]), _unreadable(rows, row)))
            problems.sort()
        for at, what in problems[:room]:
            counters.problem(self._start + at, what)
        if len(rows.ints):
            self._count(rows, buf)
        start = self._start
        self._pending = held[found.consumed :]
        self._start += found.consumed
        return rows, start

    def _count(self, rows: scan.Rows, buf: np.ndarray) -> None:
        """The sentences read (all but the unreadable ones), by kind."""
        counts: dict[int, int] = {}
        outcome = rows.flags[:, scan.OUTCOME]
        if len(outcome) <= FEW:
            for key, made in zip(rows.ints[:, scan.KEY].tolist(), outcome.tolist(), strict=True):
                if made != scan.UNREADABLE:
                    counts[key] = counts.get(key, 0) + 1
        else:
            keys = rows.ints[outcome != scan.UNREADABLE, scan.KEY]
            unique, first, many = np.unique(keys, return_index=True, return_counts=True)
            for i in np.argsort(first).tolist():
                counts[int(unique[i])] = int(many[i])
        kinds = self.counters.kinds
        for key, n in counts.items():
            if key:
                name = _kind_of(key)
                kinds[name] = kinds.get(name, 0) + n
        if 0 in counts:  # kinds of more than 8 characters
            long = (outcome != scan.UNREADABLE) & (rows.ints[:, scan.KEY] == 0)
            for row in np.flatnonzero(long).tolist():
                at, kend = int(rows.ints[row, scan.AT]), int(rows.ints[row, scan.KEND])
                name = bytes(buf[at + 1 if buf[at + 1] == ord("P") else at + 3 : kend]).decode()
                kinds[name] = kinds.get(name, 0) + 1
        self.counters.messages += sum(counts.values())


@functools.lru_cache(maxsize=1024)
def _kind_of(key: int) -> str:
    return scan.kind_of(key)


def _unreadable(rows: scan.Rows, row: int) -> str:
    kind = scan.KINDS[rows.ints[row, scan.KIND]]
    layout = list(scan.LAYOUTS.values())[rows.ints[row, scan.LAYOUT]]
    k = int(rows.ints[row, scan.REASON])
    status = int(rows.flags[row, k])
    what = {scan.MISSING: "missing", scan.BAD: "malformed"}.get(status, "no such date")
    return f"{kind}: unreadable ({layout[1][k][0]} {what})"


# -- encoding -------------------------------------------------------------------------------


def _utc(reading: Reading) -> tuple[date | None, time | None]:
    if reading.time is not None:
        moment = datetime.fromtimestamp(reading.time, UTC)
        return moment.date(), moment.time()
    if reading.time_of_day is not None:
        seconds = reading.time_of_day % 86400.0
        whole = int(seconds)
        micro = min(round((seconds - whole) * 1e6), 999_999)
        return None, time(whole // 3600, whole // 60 % 60, whole % 60, micro)
    return None, None


def _hhmmss(t: time | None) -> str:
    return "" if t is None else f"{t:%H%M%S}.{t.microsecond // 10_000:02d}"


def _degrees(radians: float, places: int) -> str:
    return f"{math.degrees(radians):.{places}f}"


def _encode_gps(reading: Reading) -> bytes:
    values = reading.values
    if "latitude" not in values or "longitude" not in values:
        return b""
    lat, lon = math.degrees(values["latitude"]), math.degrees(values["longitude"])
    day, clock = _utc(reading)
    stamp = _hhmmss(clock)
    # height above the ellipsoid goes out as altitude with a zero geoid separation:
    # their sum, all a reader needs, is the height again
    gga = NMEAMessage(
        "GP",
        "GGA",
        GET,
        hpnmeamode=True,
        time=stamp,
        lat=lat,
        lon=lon,
        quality=1 if reading.valid else 0,
        numSV="",
        HDOP="",
        alt=f"{values.get('height', 0.0):.3f}",
        altUnit="M",
        sep="0.000",
        sepUnit="M",
        diffAge="",
        diffStation="",
    ).serialize()
    if day is None:
        return gga
    speed, course = values.get("speed"), values.get("course")
    rmc = NMEAMessage(
        "GP",
        "RMC",
        GET,
        hpnmeamode=True,
        time=stamp,
        status="A" if reading.valid else "V",
        lat=lat,
        lon=lon,
        spd="" if speed is None else f"{speed / KNOT:.3f}",
        cog="" if course is None else _degrees(course % math.tau, 2),
        date=day,
        mv="",
        mvEW="",
        posMode="A" if reading.valid else "N",
        navStatus="S" if reading.valid else "V",
    ).serialize()
    return gga + rmc


def _encode_ins(reading: Reading) -> bytes:
    values = reading.values
    heading = values.get("heading")
    if "roll" in values and "pitch" in values:
        # pynmeagps makes only the ATT/HPR PASHR layouts; the time-first one is written here
        true = "" if heading is None else _degrees(heading % math.tau, 3)
        fields = [
            "PASHR",
            _hhmmss(_utc(reading)[1]),
            true,
            "T" if heading is not None else "",
            _degrees(values["roll"], 3),
            _degrees(values["pitch"], 3),
            "",
            "",
            "",
            "",
            "",
            "",
        ]
        content = ",".join(fields)
        return f"${content}*{calc_checksum(content)}\r\n".encode()
    if heading is not None:
        hdt = NMEAMessage("HE", "HDT", GET, headingT=_degrees(heading % math.tau, 3), headingTu="T")
        return hdt.serialize()
    return b""


def _encode_dvl(reading: Reading) -> bytes:
    values = reading.values
    if not {"u", "v", "w"} <= values.keys():
        return b""
    if reading.valid:
        u, v, w = (f"{values[k]:.4f}" for k in ("u", "v", "w"))
    else:
        u = v = w = f"{NORTEK_INVALID_VELOCITY:.3f}"
    distance = f"{values['altitude']:.2f}" if "altitude" in values else "0.00"
    msg = NMEAMessage(
        "P",
        "NORBT7",
        GET,
        userdefined=USER_DEFINED,
        pingTime="" if reading.time is None else f"{reading.time:.4f}",
        dt1="0.000",
        dt2="0.000",
        vx=u,
        vy=v,
        vz=w,
        fom=f"{values.get('fom', 10.0):.4f}",
        d1=distance,
        d2=distance,
        d3=distance,
        d4=distance,
    )
    return msg.serialize()


def encode(reading: Reading) -> bytes:
    """GGA (+ RMC with a full time) for gps, PASHR (HDT for a heading alone) for ins, PNORBT7
    for dvl; b"" for anything else or a reading without the fields its sentence needs."""
    if reading.sensor == "gps":
        return _encode_gps(reading)
    if reading.sensor == "ins":
        return _encode_ins(reading)
    if reading.sensor == "dvl":
        return _encode_dvl(reading)
    return b""
