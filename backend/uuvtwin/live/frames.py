"""From readings to frames: what a live vehicle said, as the twin's :class:`Frame`, at the
session's rate.

Readings come in whenever their messages do, each with the time it was received; a frame is
asked for at the session's rate. A field holds its last value with its age
(``Frame.fields``); a field never received is null. The attitude and the depth stand on
their own (``Frame.attitude``, ``Frame.depth``): a vehicle without a positioning system (a
BlueROV2 with its autopilot's attitude and a depth sensor) has them but no pose, and its
``estimate`` stays null until a horizontal position comes. Each shown field says where it
came from:

- ``fused``: the vehicle's own navigation solution (an INS, an autopilot's EKF, a DVL's
  dead-reckoned position), shown as it came.
- ``sensor``: one raw sensor's measurement shown as it came (a depth sensor's depth, a
  compass's heading, a DVL's body velocity and altitude).
- ``filter``: the twin's navigation over raw sensors. Where the vehicle sends no fused
  position, a horizontal position filter (:class:`PositionFilter`) dead-reckons on the DVL's
  velocity, turned to NED by the attitude, and is corrected by GPS and USBL fixes with the
  twin's Kalman update (``core.navigation.kalman``). The velocity over ground from a DVL and
  an attitude is ``filter`` too.

With a surveyed dock, the distance to its entry and the navigation mode by distance are the
simulation's own (``core.navigation.modes.mode_for``, its thresholds and hysteresis).

Independent of links and of asyncio: the importers of field logs build frames with it too.
Units and frames as everywhere: SI, radians, NED world (from :attr:`FrameBuilder.origin`), FRD
body.
"""

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from uuvtwin.core.geodesy import Origin, geodetic_to_ned, ned_to_geodetic
from uuvtwin.core.navigation import kalman
from uuvtwin.core.navigation.modes import ModeSettings, mode_for
from uuvtwin.core.vehicle.dynamics import rotation
from uuvtwin.io.protocol import SENSORS
from uuvtwin.live.reading import Reading

FUSED, FILTER, SENSOR = "fused", "filter", "sensor"

DVL_HOLD = 2.0
"""s a DVL velocity is dead-reckoned on at most: past that without a new one the position
stops moving (and its covariance growing with it) rather than drifting on an old velocity."""
VELOCITY_NOISE = 0.05
"""m/s, 1 sigma of a DVL-over-ground velocity: the dead reckoning's process noise."""
GPS_SIGMA = 3.0
"""m, 1 sigma of a GNSS fix."""
USBL_SIGMA = 2.0
"""m, 1 sigma of a USBL fix (horizontal)."""
GATE = 100.0
"""chi-square, 2 degrees of freedom: a fix further than ~10 sigma is an outlier, not fused
(a GNSS fix through the water, a USBL multipath)."""
VEHICLES = ("remus", "rov")
"""The bodies the scene draws: the REMUS (hull, fins, propeller) or a generic ROV (no fins)."""
ROV_MAV_TYPES = {12}
"""MAVLink MAV_TYPEs that are ROVs: 12, SUBMARINE, is what ArduSub sends, and every ArduSub
frame is an ROV (BlueROV2 and its kin); MAVLink has no type for a torpedo AUV."""


def _vehicle_of(mav_type: float) -> str | None:
    return "rov" if int(mav_type) in ROV_MAV_TYPES else None


@functools.lru_cache(maxsize=256)
def holds(fused: bool, names: tuple[str, ...]) -> tuple[tuple[str, str, str], ...]:
    """What a valid reading with the values ``names`` holds, in the order it holds them:
    (field, the value it is taken from, where it came from). The one rule of what a reading
    shows, for readings one by one (:meth:`FrameBuilder.add`) and as columns
    (:meth:`FrameBuilder.feed`)."""
    shown = FUSED if fused else SENSOR
    have = set(names)
    out = [(n, n, shown) for n in ("roll", "pitch", "heading", "p", "q", "r", "altitude")]
    out = [h for h in out if h[0] in have]
    if "depth" in have:
        out.append(("depth", "depth", shown))
    elif fused and "down" in have:
        out.append(("depth", "down", FUSED))
    out += [(n, n, SENSOR) for n in ("n", "delta_s", "delta_r") if n in have]
    for group in (("u", "v", "w"), ("vn", "ve", "vd")):
        if have.issuperset(group):
            out += [(n, n, shown) for n in group]
    if "speed" in have:
        out.append(("speed", "speed", shown))
    return tuple(out)


@dataclass(frozen=True)
class Dock:
    """A surveyed dock entry: where a live session measures its distance and mode from."""

    latitude: float
    """rad"""
    longitude: float
    """rad"""
    depth: float
    """m below the surface"""
    heading: float
    """rad, the dock's axis, clockwise from true north"""


@dataclass(slots=True)
class Held:
    """One field's last value, when it was received and where it came from."""

    value: float
    at: float
    """s since the Unix epoch"""
    source: str


class PositionFilter:
    """The twin's horizontal position from raw sensors: a two-state (north, east) Kalman
    filter that dead-reckons on the velocity over ground and takes position fixes.

    It starts at the first fix: a DVL alone knows how far the vehicle went, not where it is.
    """

    def __init__(self, velocity_noise: float = VELOCITY_NOISE) -> None:
        self.q = velocity_noise**2
        self.x: np.ndarray | None = None
        self.P = np.zeros((2, 2))
        self._velocity: tuple[float, float, float] | None = None
        """(vn, ve, time) of the newest velocity over ground"""
        self._t: float | None = None
        self._phi = np.eye(2)
        self._work = np.zeros((2, 2))
        self._H = np.eye(2)

    def _advance(self, t: float) -> None:
        if self.x is None or self._t is None:
            return
        if self._velocity is not None and t > self._t:
            vn, ve, since = self._velocity
            # integrate only while the velocity is fresh
            end = min(t, since + DVL_HOLD)
            dt = max(0.0, end - self._t)
            if dt > 0.0:
                self.x += (vn * dt, ve * dt)
                kalman.propagate(self.P, self._phi, np.eye(2) * (self.q * dt), self._work)
        self._t = max(self._t, t)

    def velocity(self, vn: float, ve: float, t: float) -> None:
        self._advance(t)
        self._velocity = (vn, ve, t)

    def fix(self, north: float, east: float, sigma: float, t: float) -> bool:
        """Fuse a position fix (m, NED); False when it is gated out as an outlier."""
        if self.x is None:
            self.x = np.array([north, east])
            self.P = np.eye(2) * sigma**2
            self._t = t
            return True
        self._advance(t)
        dx = np.zeros(2)
        innovation = np.array([north, east]) - self.x
        nis = kalman.update(self.P, dx, self._H, innovation, np.eye(2) * sigma**2, GATE)
        self.x += dx
        return nis >= 0.0

    def position(self, t: float) -> tuple[float, float] | None:
        """(north, east) at time t, dead-reckoned from the last update."""
        if self.x is None or self._t is None:
            return None
        n, e = float(self.x[0]), float(self.x[1])
        if self._velocity is not None and t > self._t:
            vn, ve, since = self._velocity
            dt = max(0.0, min(t, since + DVL_HOLD) - self._t)
            n, e = n + vn * dt, e + ve * dt
        return n, e


class SensorSeen:
    """A sensor slot's validity and the age of its last valid message."""

    def __init__(self) -> None:
        self.valid = False
        self.last_valid: float | None = None
        self.last: float | None = None

    def seen(self, at: float, valid: bool) -> None:
        self.valid, self.last = valid, at
        if valid:
            self.last_valid = at


class Columns(Protocol):
    """One kind's readings as columns, a row each (a decoder's, e.g. ``mavlink.Columns``)."""

    sensor: str
    fused: bool
    values: dict[str, np.ndarray]
    """float64"""
    present: dict[str, np.ndarray]
    """bool, for a value that some rows do not have"""
    valid: np.ndarray | None
    """bool (None: every row is valid)"""


_SOURCES = (FUSED, FILTER, SENSOR)
_BITS = {source: 1 << k for k, source in enumerate(_SOURCES)}


class _Run:
    """A run of readings as columns, taken by :meth:`FrameBuilder.advance`: per channel (a
    field held, a sensor seen, ...) the last position at or before each position that feeds
    it, and what to do with it; the position fixes, which the filter takes in order."""

    def __init__(self, times: np.ndarray) -> None:
        self.n = len(times)
        self.times = times
        self.at: list[float] = times.tolist()
        self.cursor = 0
        """positions before this are applied"""
        self._has: list[np.ndarray] = []
        self.apply: list[Callable[[int], None]] = []
        self.lasts = np.empty((self.n, 0), dtype=np.int64)
        """per position, per channel: the last position at or before it that feeds it"""
        self.fixes: list[tuple[int, Callable[[], tuple[float, float, float]]]] = []
        self.next_fix = 0

    def channel(self, apply: Callable[[int], None]) -> np.ndarray:
        """A new channel's mask (set True where a position feeds it)."""
        has = np.zeros(self.n, dtype=bool)
        self._has.append(has)
        self.apply.append(apply)
        return has

    def close(self) -> None:
        index = np.arange(self.n)
        lasts = [np.maximum.accumulate(np.where(has, index, -1)) for has in self._has]
        self.lasts = np.stack(lasts, axis=1) if lasts else self.lasts
        self.fixes.sort(key=lambda fix: fix[0])


class FrameBuilder:
    """Readings in, frames out. ``origin``: the local NED frame's origin; without one the
    first geodetic position received becomes it (or the dock's, when one is surveyed)."""

    def __init__(
        self,
        origin: Origin | None = None,
        dock: Dock | None = None,
        modes: ModeSettings | None = None,
        stale_after: float = 3.0,
        vehicle: str | None = None,
    ) -> None:
        self.dock = dock
        self.declared_vehicle = vehicle
        """The body the operator said it is; None: the link's messages tell (the REMUS unless
        they say otherwise)."""
        self._reported_vehicle: str | None = None
        self.modes = modes or ModeSettings()
        self.stale_after = stale_after
        if origin is None and dock is not None:
            origin = Origin(dock.latitude, dock.longitude, 0.0)
        self.origin = origin
        self.filter = PositionFilter()
        self._held: dict[str, Held] = {}
        self._sensors = {name: SensorSeen() for name in SENSORS}
        self._mode = 0
        self._fused_position_at = -math.inf
        self._filter_position_at = -math.inf
        self._run: _Run | None = None
        self._dock_at: tuple[Origin, tuple[float, float, float]] | None = None
        """the dock's place in the NED frame of the origin it was converted in"""

    @property
    def vehicle(self) -> str:
        """One of :data:`VEHICLES`: what the scene should draw."""
        return self.declared_vehicle or self._reported_vehicle or "remus"

    # --- readings in -----------------------------------------------------------------------

    def _hold(self, name: str, value: float, at: float, source: str) -> None:
        if math.isfinite(value):
            self._held[name] = Held(float(value), at, source)

    def _value(self, name: str) -> float | None:
        held = self._held.get(name)
        return None if held is None else held.value

    def _ned(self, lat: float, lon: float) -> tuple[float, float]:
        if self.origin is None:
            self.origin = Origin(lat, lon, 0.0)
        n, e, _ = geodetic_to_ned(self.origin, lat, lon, 0.0)
        return n, e

    def add(self, reading: Reading, received: float) -> None:
        """One reading, received at ``received`` (s since the Unix epoch)."""
        v = reading.values
        if reading.sensor in self._sensors:
            self._sensors[reading.sensor].seen(received, reading.valid)
        if not reading.valid:
            return
        if "mav_type" in v:
            self._reported_vehicle = _vehicle_of(v["mav_type"])
        for name, key, source in holds(reading.fused, tuple(v)):
            self._hold(name, v[key], received, source)
            if name == "w":
                self._dead_reckon(received)
        self._position(reading, received)

    def _position(self, reading: Reading, at: float) -> None:
        v = reading.values
        if reading.fused:
            if "latitude" in v and "longitude" in v:
                n, e = self._ned(v["latitude"], v["longitude"])
            elif "north" in v and "east" in v:
                n, e = v["north"], v["east"]
            else:
                return
            self._hold("north", n, at, FUSED)
            self._hold("east", e, at, FUSED)
            self._fused_position_at = at
            return
        fix: tuple[float, float, float] | None = None
        if reading.sensor == "gps" and "latitude" in v and "longitude" in v:
            fix = self._gps_fix(v["latitude"], v["longitude"])
        elif reading.sensor == "usbl" and self.dock is not None and "usbl_north" in v:
            fix = self._usbl_fix(v["usbl_north"], v["usbl_east"])
        if fix is not None and self.filter.fix(*fix, at):
            self._filter_position_at = at

    def _dead_reckon(self, at: float) -> None:
        """A body velocity turned to NED by the attitude: the velocity over ground."""
        heading = self._value("heading")
        if heading is None:
            return
        u, v, w = (self._held[k].value for k in ("u", "v", "w"))
        R = rotation(self._value("roll") or 0.0, self._value("pitch") or 0.0, heading)
        vn, ve, vd = (float(x) for x in R @ np.array([u, v, w]))
        self.filter.velocity(vn, ve, at)
        if self._held.get("vn", Held(0.0, -math.inf, FILTER)).source != FUSED:
            for name, value in (("vn", vn), ("ve", ve), ("vd", vd)):
                self._hold(name, value, at, FILTER)
        if self._filter_position_at > -math.inf:
            self._filter_position_at = at

    def feed(self, groups: Sequence[tuple[np.ndarray, Columns]], times: np.ndarray) -> None:
        """A run of readings in time order as columns: each group's rows are at those
        positions of the run, ``times`` the positions' receive times (s since the Unix
        epoch). Nothing is applied yet: :meth:`advance` applies the readings before a
        position as :meth:`add` would have one by one, without an object a reading (the last
        value of each field, the position fixes in order). The previous run must have been
        advanced to its end. Body velocities, which are dead-reckoned on the attitude of
        their instant, need :meth:`add`."""
        if self._run is not None and self._run.cursor < self._run.n:
            raise ValueError("the previous run of readings is not all applied")
        run = _Run(times)
        n = len(times)
        held: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        seen: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        valid_at = np.ones(n, dtype=bool)
        geo = np.zeros(n, dtype=bool)
        lat, lon, north, east = (np.full(n, np.nan) for _ in range(4))
        first_geodetic = n

        when = run.at

        def hold(name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            if name not in held:
                value, source = np.zeros(n), np.zeros(n, dtype=np.int8)

                def apply(i: int) -> None:
                    # an item a frame: cheaper than the whole column as a list
                    self._held[name] = Held(value.item(i), when[i], _SOURCES[source.item(i)])

                held[name] = (run.channel(apply), value, source)
            return held[name]

        def sensor(name: str) -> tuple[np.ndarray, np.ndarray]:
            if name not in seen:
                s = self._sensors[name]

                def any_reading(i: int) -> None:
                    s.valid, s.last = bool(valid_at[i]), when[i]

                def valid_reading(i: int) -> None:
                    s.last_valid = when[i]

                seen[name] = run.channel(any_reading), run.channel(valid_reading)
            return seen[name]

        converted: dict[int, tuple[float, float]] = {}

        def horizontal(i: int) -> tuple[float, float]:
            if i not in converted:  # north and east are most often of one reading
                converted.clear()
                geodetic = geo[i]
                n_e = (float(north[i]), float(east[i]))
                converted[i] = self._ned(float(lat[i]), float(lon[i])) if geodetic else n_e
            return converted[i]

        def fused_at(i: int) -> None:
            self._fused_position_at = when[i]

        def fused_value(k: int, name: str) -> Callable[[int], None]:
            return lambda i: self._hold(name, horizontal(i)[k], when[i], FUSED)

        fused_position = run.channel(fused_at)
        fused_north = run.channel(fused_value(0, "north"))
        fused_east = run.channel(fused_value(1, "east"))
        mav_type = np.zeros(n)

        def vehicle(i: int) -> None:
            self._reported_vehicle = _vehicle_of(mav_type[i])

        vehicles = run.channel(vehicle)
        for at, c in groups:
            valid = np.ones(len(at), dtype=bool) if c.valid is None else c.valid
            valid_at[at] = valid
            if c.sensor in self._sensors:
                any_reading, valid_reading = sensor(c.sensor)
                any_reading[at] = True
                valid_reading[at[valid]] = True
            varies = [k for k in c.values if k in c.present]
            pattern = np.zeros(len(at), dtype=np.int64)
            for bit, k in enumerate(varies):
                pattern |= c.present[k].astype(np.int64) << bit
            for code in np.unique(pattern[valid]).tolist():
                rows = valid & (pattern == code)
                names = tuple(
                    k for k in c.values if k not in c.present or code >> varies.index(k) & 1
                )
                where = at[rows]
                if "mav_type" in names:
                    vehicles[where] = True
                    mav_type[where] = c.values["mav_type"][rows]
                for name, key, source in holds(c.fused, names):
                    if name in ("u", "v", "w"):
                        raise ValueError("body velocities are dead-reckoned one by one: add()")
                    values = c.values[key][rows]
                    finite = np.isfinite(values)
                    has, value, sources = hold(name)
                    has[where[finite]] = True
                    value[where[finite]] = values[finite]
                    sources[where[finite]] = _SOURCES.index(source)
                geodetic = "latitude" in names and "longitude" in names
                if geodetic:
                    lat[where], lon[where] = c.values["latitude"][rows], c.values["longitude"][rows]
                    geo[where] = True
                if c.fused and (geodetic or ("north" in names and "east" in names)):
                    fused_position[where] = True
                    if geodetic:
                        finite = np.isfinite(lat[where]) & np.isfinite(lon[where])
                        fused_north[where[finite]] = fused_east[where[finite]] = True
                    else:
                        north[where], east[where] = c.values["north"][rows], c.values["east"][rows]
                        fused_north[where[np.isfinite(north[where])]] = True
                        fused_east[where[np.isfinite(east[where])]] = True
                if geodetic and (c.fused or c.sensor == "gps") and len(where):
                    first_geodetic = min(first_geodetic, int(where[0]))
                if c.fused:
                    continue
                if c.sensor == "gps" and geodetic:
                    fixes = zip(lat[where].tolist(), lon[where].tolist(), strict=True)
                    fix: Callable[[float, float], tuple[float, float, float]] = self._gps_fix
                elif c.sensor == "usbl" and self.dock is not None and "usbl_north" in names:
                    dn, de = c.values["usbl_north"][rows], c.values["usbl_east"][rows]
                    fixes = zip(dn.tolist(), de.tolist(), strict=True)
                    fix = self._usbl_fix
                else:
                    continue
                for i, (a, b) in zip(where.tolist(), fixes, strict=True):
                    run.fixes.append((i, functools.partial(fix, a, b)))
        if self.origin is None and first_geodetic < n:
            # one by one, the first position received would have made it
            self._ned(float(lat[first_geodetic]), float(lon[first_geodetic]))
        run.close()
        self._run = run

    def _gps_fix(self, lat: float, lon: float) -> tuple[float, float, float]:
        return *self._ned(lat, lon), GPS_SIGMA

    def _usbl_fix(self, north: float, east: float) -> tuple[float, float, float]:
        # the transceiver is the dock's: its fix is the vehicle relative to the dock
        dn, de = self._dock_ned()[:2]
        return dn + north, de + east, USBL_SIGMA

    def advance(self, position: int) -> None:
        """Apply the fed run's readings before ``position`` (see :meth:`feed`)."""
        run = self._run
        if run is None or position <= run.cursor:
            return
        position = min(position, run.n)
        cursor = run.cursor
        for apply, last in zip(run.apply, run.lasts[position - 1].tolist(), strict=True):
            if last >= cursor:
                apply(last)
        while run.next_fix < len(run.fixes) and run.fixes[run.next_fix][0] < position:
            i, fix = run.fixes[run.next_fix]
            if self.filter.fix(*fix(), run.at[i]):
                self._filter_position_at = run.at[i]
            run.next_fix += 1
        run.cursor = position

    def _dock_ned(self) -> tuple[float, float, float]:
        assert self.dock is not None and self.origin is not None
        if self._dock_at is None or self._dock_at[0] != self.origin:
            n, e = self._ned(self.dock.latitude, self.dock.longitude)
            self._dock_at = (self.origin, (n, e, self.dock.depth))
        return self._dock_at[1]

    # --- frames out ------------------------------------------------------------------------

    def _age(self, now: float, *names: str) -> dict[str, Any] | None:
        """Where the fields came from together (all fused: fused; any ours: filter; else
        sensor) and the age of the newest; None unless all were received."""
        newest, sources = -math.inf, 0
        for name in names:
            held = self._held.get(name)
            if held is None:
                return None
            newest = max(newest, held.at)
            sources |= _BITS[held.source]
        source = FUSED if sources == _BITS[FUSED] else FILTER if sources & _BITS[FILTER] else SENSOR
        return {"source": source, "age": max(0.0, now - newest)}

    def _horizontal(self, now: float) -> tuple[float, float, dict[str, Any]] | None:
        """(north, east) and its origin: the newer of the vehicle's fused one and ours."""
        if self._fused_position_at >= self._filter_position_at and "north" in self._held:
            n, e = self._held["north"].value, self._held["east"].value
            return n, e, {"source": FUSED, "age": max(0.0, now - self._fused_position_at)}
        position = self.filter.position(now)
        if position is None:
            return None
        return *position, {"source": FILTER, "age": max(0.0, now - self._filter_position_at)}

    def frame(self, t: float, now: float) -> dict[str, Any]:
        """The frame at session time t (s) made at ``now`` (s since the Unix epoch), as the
        protocol's Frame but for ``log_time`` and ``wall_time``, which its session stamps."""
        fields: dict[str, dict[str, Any]] = {}
        val = self._value
        depth = val("depth")
        horizontal = self._horizontal(now)
        angles = ("roll", "pitch", "heading")
        attitude = [val(k) for k in angles]
        held = [k for k in angles if k in self._held]
        if held and (s := self._age(now, *held)) is not None:
            fields["attitude"] = s
        estimate = latitude = longitude = None
        position: tuple[float, float, float] | None = None
        # no horizontal position (a vehicle without a positioning system): no pose, and no
        # made-up place in it; the attitude and the depth are shown on their own
        if horizontal is not None and self.origin is not None:
            n, e, status = horizontal
            position = (n, e, depth if depth is not None else 0.0)
            fields["position"] = status
            # a pose is whole: an angle never received is drawn level (Frame.attitude says so)
            estimate = {"position": list(position), "attitude": [a or 0.0 for a in attitude]}
            latitude, longitude, _ = ned_to_geodetic(self.origin, n, e, position[2])
        velocity = None
        if (s := self._age(now, "u", "v", "w")) is not None:
            rates = [val(k) or 0.0 for k in ("p", "q", "r")]
            velocity = [self._held[k].value for k in ("u", "v", "w")] + rates
            fields["velocity"] = s
        velocity_ned = speed = None
        if (s := self._age(now, "vn", "ve", "vd")) is not None:
            velocity_ned = [self._held[k].value for k in ("vn", "ve", "vd")]
            speed = math.hypot(*velocity_ned)
            fields["velocity_ned"] = fields["speed"] = s
        elif (s := self._age(now, "speed")) is not None:
            speed = self._held["speed"].value
            fields["speed"] = s
        if (s := self._age(now, "depth")) is not None:
            fields["depth"] = s
        if (s := self._age(now, "altitude")) is not None:
            fields["altitude"] = s
        actuators = None
        if (s := self._age(now, "n", "delta_s", "delta_r")) is not None:
            actuators = {k: self._held[k].value for k in ("n", "delta_s", "delta_r")}
            fields["actuators"] = s
        dock = distance = None
        if self.dock is not None and self.origin is not None:
            dn, de, dd = self._dock_ned()
            dock = {"position": [dn, de, dd], "attitude": [0.0, 0.0, self.dock.heading]}
            if position is not None:
                distance = math.dist(position, (dn, de, dd))
                m = self.modes
                thresholds = (m.usbl_distance, m.camera_distance, m.light_distance)
                self._mode = int(mode_for(distance, self._mode, thresholds, m.hysteresis))
        return {
            "type": "frame",
            "t": t,
            "truth": None,
            "estimate": estimate,
            "attitude": attitude if held else None,
            "velocity": velocity,
            "velocity_ned": velocity_ned,
            "speed": speed,
            "latitude": latitude,
            "longitude": longitude,
            "depth": depth,
            "altitude": val("altitude"),
            "mode": self._mode,
            "distance_to_dock": distance,
            "sensors": {name: self._status(s, now) for name, s in self._sensors.items()},
            "control": None,
            "actuators": actuators,
            "setpoint": None,
            "current": None,
            "dock": dock,
            "position_error": None,
            "fields": fields,
        }

    def _status(self, s: SensorSeen, now: float) -> dict[str, Any]:
        age = None if s.last_valid is None else max(0.0, now - s.last_valid)
        # in use: it has fed the frame lately (a live vehicle's filter is not ours to know)
        used = s.last is not None and now - s.last <= self.stale_after
        return {"valid": s.valid, "age": age, "in_use": used}
