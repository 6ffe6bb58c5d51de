"""``format=mavlink``: MAVLink 1 and 2 from an ArduSub (BlueROV2) vehicle.

The frames are checked as pymavlink's ``MAVLink.decode`` checks them (CRC with the
message's CRC_EXTRA, header) and their payloads laid out as pymavlink's message definitions
say, but a whole buffer at once in compiled code (:mod:`.mavlink_scan`): a log holds millions
of frames, and pymavlink takes ~10 µs and an object for each. The framing is the shared scan's
rule (:mod:`.binary`), because pymavlink's own parse loop skips a failed frame's whole claimed
length and so loses a good frame that follows a false start byte (0xFE, 0xFD) in garbage. A
frame of a message the ardupilotmega dialect does not know cannot have its CRC checked: it is
a framing error. Signed frames are read without checking their signature (the twin holds no
key). The readings come as columns, a kind at a time (:meth:`Decoder.decode`, for a log), or
as :class:`Reading` objects in the stream's order (:meth:`Decoder.feed`, for a link).

Readings, in the twin's units:

- HEARTBEAT: ``mav_type`` (MAV_TYPE: 12 submarine, which ArduSub reports for every frame;
  MAVLink does not tell an ROV from a torpedo AUV). Heartbeats of ground stations and of
  components that are no autopilot (cameras, companion computers) make no reading.
- ATTITUDE, AHRS2 (the autopilot's EKF and its second estimator), GLOBAL_POSITION_INT,
  LOCAL_POSITION_NED, VFR_HUD: fused. GLOBAL_POSITION_INT's ``relative_alt`` (mm above home,
  where ArduSub arms at the surface) gives the depth; lat = lon = 0 is no position.
- SCALED_PRESSURE, SCALED_PRESSURE2, SCALED_PRESSURE3: absolute pressure and temperature.
  On a BlueROV2 the first is the barometer inside the electronics enclosure and the second
  the external depth sensor (Bar30): the second and third also give a depth, from
  ``(pressure - surface_pressure) / (water_density * g)`` with the decoder's own constants.
  ArduSub's depth (in GLOBAL_POSITION_INT) uses the surface pressure it measured at boot and
  its BARO_SPEC_GRAV, so where both come it is the better one.
- GPS_RAW_INT (the vehicle's receiver) and GPS_INPUT (a position sent to the vehicle, such
  as Water Linked's Underwater GPS): sensor ``gps``.
- SYSTEM_TIME makes no reading: it ties the autopilot's boot clock to UTC, and from then on
  every message with a ``time_boot_ms`` has its ``time``.

Heights above mean sea level (``alt`` of GLOBAL_POSITION_INT, AHRS2, VFR_HUD) are left out:
a reading's height is above the ellipsoid (GPS_RAW_INT's ``alt_ellipsoid``).
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from uuvtwin.live.formats import mavlink_scan as scan
from uuvtwin.live.reading import MAX_PROBLEMS, Columns, Counters, Reading, Sensor, readings

G = 9.80665
"""m/s², standard gravity."""
WATER_DENSITY = 1025.0
"""kg/m³, sea water: the pressure-to-depth density unless the decoder is given another."""
SURFACE_PRESSURE = 101_325.0
"""Pa, standard atmosphere at the surface."""
UNKNOWN_U16 = 65_535
"""MAVLink's 'not known' of a uint16 speed or angle (UINT16_MAX)."""
DEG_E7 = math.radians(1e-7)
CDEG = math.radians(0.01)
GPS_EPOCH = 315_964_800
"""s, 1980-01-06T00:00:00Z, the start of GPS week 0."""
GPS_LEAP_SECONDS = 18
"""GPS - UTC since 2017-01-01."""
UNIX_US_INT = 10**15
"""A time_usec above this (2001-09) is since the Unix epoch, not since boot."""
FEW = 64
"""frames of a call grouped by kind in Python, not numpy (whose calls cost more than a
link's datagram of one or two frames takes to decode)"""
DEG = math.pi / 180.0
"""rad a degree, as ``math.radians`` multiplies"""


class Decoder:
    """MAVLink bytes in, in any chunks; readings out, as :class:`Reading` objects
    (:meth:`feed`) or as columns, one :class:`Columns` a message kind (:meth:`decode`: a
    log's millions of messages never become objects one by one)."""

    format = "mavlink"

    def __init__(
        self, water_density: float = WATER_DENSITY, surface_pressure: float = SURFACE_PRESSURE
    ) -> None:
        self.water_density = water_density
        self.surface_pressure = surface_pressure
        self.counters = Counters()
        self._pending = b""
        self._start = 0
        """Stream offset of ``_pending[0]``."""
        self._quiet = 0
        """Stream offset up to which a bad frame's claim runs: no second count there."""
        self._boot: float | None = None
        """UTC of the autopilot's boot (s since the Unix epoch), once SYSTEM_TIME said it."""
        self._fine_heading = False
        """ATTITUDE or AHRS2 has given a heading: VFR_HUD's whole degrees are then left out,
        or the newest of the two would make the compass jump by up to half a degree."""
        self._read_message: dict[int, tuple[np.dtype[Any], Callable[[_Rows], Columns | None]]]
        self._read_message = {
            getattr(mavlink, f"MAVLINK_MSG_ID_{kind}"): (scan.layout(kind), read)
            for kind, read in (
                ("HEARTBEAT", self._heartbeat),
                ("ATTITUDE", self._attitude),
                ("AHRS2", self._ahrs2),
                ("GLOBAL_POSITION_INT", self._global_position),
                ("LOCAL_POSITION_NED", self._local_position),
                ("VFR_HUD", self._vfr_hud),
                ("SCALED_PRESSURE", self._pressure),
                ("SCALED_PRESSURE2", self._pressure),
                ("SCALED_PRESSURE3", self._pressure),
                ("GPS_RAW_INT", self._gps_raw),
                ("GPS_INPUT", self._gps_input),
            )
        }

    @property
    def pending(self) -> int:
        """Bytes held for a frame not yet complete."""
        return len(self._pending)

    def feed(self, data: bytes) -> list[Reading]:
        return readings(self.decode(data))

    def decode(self, data: bytes) -> list["Columns"]:
        """The readings of ``data`` (and of what an earlier call held back), by kind."""
        counters = self.counters
        counters.bytes += len(data)
        held = self._pending + bytes(data)
        buf = np.frombuffer(held, dtype=np.uint8)
        room = max(0, MAX_PROBLEMS - len(counters.problems))
        found = scan.scan(buf, self._start, self._quiet, room)
        counters.checksum_errors += found.checksum_errors
        counters.framing_errors += found.framing_errors
        counters.skipped += found.skipped
        for at, (kind, a, b, c) in zip(
            found.problem_at.tolist(), found.problem.tolist(), strict=True
        ):
            counters.problem(self._start + at, scan.describe(kind, a, b, c))
        out: list[Columns] = []
        if len(found.msgid):
            groups = self._count(found.msgid)
            system_time = groups.get(mavlink.MAVLINK_MSG_ID_SYSTEM_TIME)
            boots = _boots(buf, found.at, system_time)
            fine = [
                groups[i][0]
                for i in (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_AHRS2)
                if i in groups
            ]
            first_fine = min(fine) if fine else len(found.msgid)
            for msgid, order in groups.items():
                if msgid not in self._read_message:
                    continue
                dtype, read = self._read_message[msgid]
                at = found.at[order]
                msg = scan.payloads(buf, at, dtype)
                rows = _Rows(scan.NAMES[msgid], msg, order, at + self._start, boots, first_fine)
                columns = read(rows)
                if columns is not None and len(columns.order):
                    out.append(columns)
            if boots[0].size:
                self._boot = float(boots[1][-1])
            self._fine_heading = self._fine_heading or bool(fine)
        self._pending = held[found.consumed :]
        self._start += found.consumed
        self._quiet = found.quiet
        return out

    def _count(self, msgid: np.ndarray) -> dict[int, np.ndarray]:
        """The frames counted by kind; per message id (in the order the ids first came), the
        numbers of its frames."""
        groups: dict[int, np.ndarray] = {}
        if len(msgid) <= FEW:
            numbers: dict[int, list[int]] = {}
            for i, m in enumerate(msgid.tolist()):
                numbers.setdefault(m, []).append(i)
            groups = {m: np.array(n, dtype=np.int64) for m, n in numbers.items()}
        else:
            ids, first, counts = np.unique(msgid, return_index=True, return_counts=True)
            by_id = np.argsort(msgid, kind="stable")
            bounds = np.concatenate(([0], np.cumsum(counts))).tolist()
            for i in np.argsort(first).tolist():
                groups[int(ids[i])] = by_id[bounds[i] : bounds[i + 1]]
        kinds = self.counters.kinds
        for m, n in groups.items():
            name = scan.NAMES[m]
            kinds[name] = kinds.get(name, 0) + len(n)
        self.counters.messages += len(msgid)
        return groups

    def _boot_at(self, rows: "_Rows") -> np.ndarray:
        """Per row: the boot's UTC as the SYSTEM_TIME before it said it (NaN: none yet)."""
        numbers, boots = rows.boots
        k = np.searchsorted(numbers, rows.order) - 1
        prior = math.nan if self._boot is None else self._boot
        return np.where(k >= 0, boots[np.maximum(k, 0)] if boots.size else prior, prior)

    def _since_boot(self, rows: "_Rows", ms: np.ndarray) -> np.ndarray:
        return self._boot_at(rows) + ms.astype(np.float64) / 1e3

    def _time_us(self, rows: "_Rows", us: np.ndarray) -> np.ndarray:
        since = self._boot_at(rows) + us.astype(np.float64) / 1e6
        return np.where(us > UNIX_US_INT, us.astype(np.float64) / 1e6, since)

    def _heartbeat(self, rows: "_Rows") -> "Columns | None":
        msg = rows.msg
        vehicle = (msg["type"] != mavlink.MAV_TYPE_GCS) & (
            msg["autopilot"] != mavlink.MAV_AUTOPILOT_INVALID
        )
        kept = rows.where(vehicle)
        values = {"mav_type": kept.msg["type"].astype(np.float64)}
        return kept.columns("ins", False, values)

    def _attitude(self, rows: "_Rows") -> "Columns":
        m = rows.msg
        values = {
            "roll": _f64(m["roll"]),
            "pitch": _f64(m["pitch"]),
            "heading": _heading_of(_f64(m["yaw"])),
            "p": _f64(m["rollspeed"]),
            "q": _f64(m["pitchspeed"]),
            "r": _f64(m["yawspeed"]),
        }
        return rows.columns("ins", True, values, time=self._since_boot(rows, m["time_boot_ms"]))

    def _ahrs2(self, rows: "_Rows") -> "Columns":
        m = rows.msg
        values = {"roll": _f64(m["roll"]), "pitch": _f64(m["pitch"])}
        values["heading"] = _heading_of(_f64(m["yaw"]))
        present = _geodetic(values, m["lat"], m["lng"])
        return rows.columns("ins", True, values, present)

    def _global_position(self, rows: "_Rows") -> "Columns":
        m = rows.msg
        values = {
            "depth": -_f64(m["relative_alt"]) / 1e3,
            "vn": _f64(m["vx"]) / 100,
            "ve": _f64(m["vy"]) / 100,
            "vd": _f64(m["vz"]) / 100,
            "heading": _from_cdeg_of(m["hdg"]),
        }
        present = _geodetic(values, m["lat"], m["lon"])
        present["heading"] = m["hdg"] != UNKNOWN_U16
        time = self._since_boot(rows, m["time_boot_ms"])
        return rows.columns("ins", True, values, present, time)

    def _local_position(self, rows: "_Rows") -> "Columns":
        m = rows.msg
        names = {"north": "x", "east": "y", "down": "z", "vn": "vx", "ve": "vy", "vd": "vz"}
        values = {ours: _f64(m[theirs]) for ours, theirs in names.items()}
        return rows.columns("ins", True, values, time=self._since_boot(rows, m["time_boot_ms"]))

    def _vfr_hud(self, rows: "_Rows") -> "Columns":
        m = rows.msg
        values = {"speed": _f64(m["groundspeed"]), "vd": -_f64(m["climb"])}
        values["heading"] = _heading_of(_f64(m["heading"]) * DEG)
        coarse = np.full(len(m), not self._fine_heading) & (rows.order < rows.first_fine)
        return rows.columns("ins", True, values, {"heading": coarse})

    def _pressure(self, rows: "_Rows") -> "Columns":
        m = rows.msg
        pressure = _f64(m["press_abs"]) * 100
        values = {"pressure": pressure, "temperature": _f64(m["temperature"]) / 100}
        if rows.kind != "SCALED_PRESSURE":
            values["depth"] = (pressure - self.surface_pressure) / (self.water_density * G)
        time = self._since_boot(rows, m["time_boot_ms"])
        return rows.columns("depth", False, values, time=time)

    def _gps_raw(self, rows: "_Rows") -> "Columns":
        m = rows.msg
        values = {
            "height": _f64(m["alt_ellipsoid"]) / 1e3,
            "speed": _f64(m["vel"]) / 100,
            "course": _from_cdeg_of(m["cog"]),
        }
        present = _geodetic(values, m["lat"], m["lon"])
        present["height"] = m["alt_ellipsoid"] != 0
        present["speed"] = m["vel"] != UNKNOWN_U16
        present["course"] = m["cog"] != UNKNOWN_U16
        valid = m["fix_type"] >= mavlink.GPS_FIX_TYPE_2D_FIX
        time = self._time_us(rows, m["time_usec"])
        return rows.columns("gps", False, values, present, time, valid)

    def _gps_input(self, rows: "_Rows") -> "Columns":
        m = rows.msg
        values = {"vn": _f64(m["vn"]), "ve": _f64(m["ve"]), "vd": _f64(m["vd"])}
        values["heading"] = _from_cdeg_of(m["yaw"])
        present = _geodetic(values, m["lat"], m["lon"])
        horizontal = m["ignore_flags"] & mavlink.GPS_INPUT_IGNORE_FLAG_VEL_HORIZ == 0
        present |= {"vn": horizontal, "ve": horizontal}
        present["vd"] = m["ignore_flags"] & mavlink.GPS_INPUT_IGNORE_FLAG_VEL_VERT == 0
        present["heading"] = m["yaw"] != 0  # 0: not known; 36000: north
        week = m["time_week"].astype(np.int64)
        week_s = week * 604_800 + _f64(m["time_week_ms"]) / 1e3
        time = np.where(
            week != 0, GPS_EPOCH + week_s - GPS_LEAP_SECONDS, self._time_us(rows, m["time_usec"])
        )
        valid = m["fix_type"] >= mavlink.GPS_FIX_TYPE_2D_FIX
        return rows.columns("gps", False, values, present, time, valid)


@dataclass(slots=True)
class _Rows:
    """One message kind's frames of a :meth:`Decoder.decode`."""

    kind: str
    msg: np.ndarray
    """the payloads, a row each, fields by pymavlink's names"""
    order: np.ndarray
    offset: np.ndarray
    boots: tuple[np.ndarray, np.ndarray]
    first_fine: int
    """frame number of the call's first ATTITUDE or AHRS2"""

    def where(self, keep: np.ndarray) -> "_Rows":
        return _Rows(
            self.kind,
            self.msg[keep],
            self.order[keep],
            self.offset[keep],
            self.boots,
            self.first_fine,
        )

    def columns(
        self,
        sensor: Sensor,
        fused: bool,
        values: dict[str, np.ndarray],
        present: dict[str, np.ndarray] | None = None,
        time: np.ndarray | None = None,
        valid: np.ndarray | None = None,
    ) -> Columns:
        return Columns(
            self.kind, sensor, fused, self.order, self.offset, values, present or {}, time, valid
        )


def _boots(
    buf: np.ndarray, at: np.ndarray, rows: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """(frame numbers, boot times) of the SYSTEM_TIMEs that tie the boot clock to UTC."""
    if rows is None:
        return np.empty(0, dtype=np.int64), np.empty(0)
    msg = scan.payloads(buf, at[rows], scan.layout("SYSTEM_TIME"))
    said = msg["time_unix_usec"] > 0
    unix = msg["time_unix_usec"][said].astype(np.float64)
    return rows[said], unix / 1e6 - msg["time_boot_ms"][said].astype(np.float64) / 1e3


def _f64(column: np.ndarray) -> np.ndarray:
    return column.astype(np.float64)


def _heading_of(angle: np.ndarray) -> np.ndarray:
    """0 <= heading < 2 pi: a tiny negative angle modulo 2 pi rounds to 2 pi itself."""
    heading = np.mod(angle, 2 * math.pi)
    heading[heading == 2 * math.pi] = 0.0
    return heading


def _from_cdeg_of(cdeg: np.ndarray) -> np.ndarray:
    """0 .. 2 pi from centidegrees, where 36000 (GPS_INPUT's north) is 0 too."""
    return (cdeg.astype(np.int64) % 36_000) * CDEG


def _geodetic(
    values: dict[str, np.ndarray], lat: np.ndarray, lon: np.ndarray
) -> dict[str, np.ndarray]:
    """Latitude and longitude into ``values``; their presence (lat = lon = 0: none)."""
    values["latitude"] = _f64(lat) * DEG_E7
    values["longitude"] = _f64(lon) * DEG_E7
    known = (lat != 0) | (lon != 0)
    return {"latitude": known, "longitude": known}


def _deg_e7(angle: float) -> int:
    return round(math.degrees(angle) * 1e7)


def _cdeg(angle: float | None) -> int:
    return UNKNOWN_U16 if angle is None else round(math.degrees(angle) * 100) % 36_000


class Encoder:
    """MAVLink 2 frames, pymavlink's own, from one vehicle (system 1, autopilot component)."""

    def __init__(
        self,
        mav_type: int = mavlink.MAV_TYPE_SUBMARINE,
        water_density: float = WATER_DENSITY,
        surface_pressure: float = SURFACE_PRESSURE,
    ) -> None:
        self.mav_type = mav_type
        self.water_density = water_density
        self.surface_pressure = surface_pressure
        self._mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=mavlink.MAV_COMP_ID_AUTOPILOT1)
        self._boot = time.time()
        self._write: dict[str, Callable[[Reading], Any]] = {
            "ATTITUDE": self._attitude,
            "AHRS2": self._ahrs2,
            "GLOBAL_POSITION_INT": self._global_position,
            "LOCAL_POSITION_NED": self._local_position,
            "VFR_HUD": self._vfr_hud,
            "SCALED_PRESSURE": self._pressure(self._mav.scaled_pressure_encode),
            "SCALED_PRESSURE2": self._pressure(self._mav.scaled_pressure2_encode),
            "SCALED_PRESSURE3": self._pressure(self._mav.scaled_pressure3_encode),
            "GPS_RAW_INT": self._gps_raw,
            "GPS_INPUT": self._gps_input,
        }

    def _pack(self, msg: Any) -> bytes:
        data = bytes(msg.pack(self._mav))
        self._mav.seq = (self._mav.seq + 1) % 256
        return data

    def heartbeat(self) -> bytes:
        """The HEARTBEAT a vehicle sends once a second (armed, ArduPilot, active)."""
        return self._pack(
            self._mav.heartbeat_encode(
                self.mav_type,
                mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                0,
                mavlink.MAV_STATE_ACTIVE,
            )
        )

    def encode(self, reading: Reading) -> bytes:
        """A reading of a MAVLink kind as that message; any other by what it carries:
        attitude as ATTITUDE, a fused position as GLOBAL_POSITION_INT, a local one as
        LOCAL_POSITION_NED, a GPS fix as GPS_RAW_INT, a depth as SCALED_PRESSURE2 (b"" if
        none fits). Fields it lacks are sent as 0, or as MAVLink's 'not known' where the
        message has one."""
        if reading.kind == "HEARTBEAT":
            return self.heartbeat()
        if reading.kind in self._write:
            kinds = [reading.kind]
        else:
            kinds = [
                kind
                for kind, sensor, names in _FITS
                if reading.sensor == sensor and any(name in reading.values for name in names)
            ]
        return b"".join(self._pack(self._write[kind](reading)) for kind in kinds)

    def _boot_ms(self, reading: Reading) -> int:
        now = time.time() if reading.time is None else reading.time
        return max(0, round((now - self._boot) * 1e3)) % 2**32

    def _attitude(self, r: Reading) -> Any:
        v = r.values
        return self._mav.attitude_encode(
            self._boot_ms(r),
            v.get("roll", 0.0),
            v.get("pitch", 0.0),
            _signed_angle(v.get("heading", 0.0)),
            v.get("p", 0.0),
            v.get("q", 0.0),
            v.get("r", 0.0),
        )

    def _ahrs2(self, r: Reading) -> Any:
        v = r.values
        lat, lon = v.get("latitude", 0.0), v.get("longitude", 0.0)
        yaw = _signed_angle(v.get("heading", 0.0))
        return self._mav.ahrs2_encode(
            v.get("roll", 0.0), v.get("pitch", 0.0), yaw, 0.0, _deg_e7(lat), _deg_e7(lon)
        )

    def _global_position(self, r: Reading) -> Any:
        v = r.values
        up_mm = round(-v.get("depth", 0.0) * 1e3)
        return self._mav.global_position_int_encode(
            self._boot_ms(r),
            _deg_e7(v.get("latitude", 0.0)),
            _deg_e7(v.get("longitude", 0.0)),
            up_mm,  # home at the sea surface: above mean sea level is above home
            up_mm,
            round(v.get("vn", 0.0) * 100),
            round(v.get("ve", 0.0) * 100),
            round(v.get("vd", 0.0) * 100),
            _cdeg(v.get("heading")),
        )

    def _local_position(self, r: Reading) -> Any:
        v = r.values
        names = ("north", "east", "down", "vn", "ve", "vd")
        return self._mav.local_position_ned_encode(
            self._boot_ms(r), *(v.get(name, 0.0) for name in names)
        )

    def _vfr_hud(self, r: Reading) -> Any:
        v = r.values
        heading = round(math.degrees(v.get("heading", 0.0))) % 360
        speed = v.get("speed", 0.0)
        return self._mav.vfr_hud_encode(speed, speed, heading, 0, 0.0, -v.get("vd", 0.0))

    def _pressure(self, encode: Callable[..., Any]) -> Callable[[Reading], Any]:
        def write(r: Reading) -> Any:
            v = r.values
            pressure = v.get("pressure")
            if pressure is None:
                depth = v.get("depth", 0.0)
                pressure = self.surface_pressure + self.water_density * G * depth
            temperature = round(v.get("temperature", 0.0) * 100)
            return encode(self._boot_ms(r), pressure / 100, 0.0, temperature)

        return write

    def _gps_raw(self, r: Reading) -> Any:
        v = r.values
        us = round(r.time * 1e6) if r.time is not None else 0
        speed = v.get("speed")
        return self._mav.gps_raw_int_encode(
            us,
            mavlink.GPS_FIX_TYPE_3D_FIX if r.valid else mavlink.GPS_FIX_TYPE_NO_FIX,
            _deg_e7(v.get("latitude", 0.0)),
            _deg_e7(v.get("longitude", 0.0)),
            0,
            UNKNOWN_U16,
            UNKNOWN_U16,
            UNKNOWN_U16 if speed is None else round(speed * 100),
            _cdeg(v.get("course")),
            255,
            alt_ellipsoid=round(v.get("height", 0.0) * 1e3),
        )

    def _gps_input(self, r: Reading) -> Any:
        v = r.values
        us = round(r.time * 1e6) if r.time is not None else 0
        ignore = mavlink.GPS_INPUT_IGNORE_FLAG_ALT
        if "vn" not in v:
            ignore |= mavlink.GPS_INPUT_IGNORE_FLAG_VEL_HORIZ
        if "vd" not in v:
            ignore |= mavlink.GPS_INPUT_IGNORE_FLAG_VEL_VERT
        heading = v.get("heading")
        yaw = 0 if heading is None else (round(math.degrees(heading) * 100) % 36_000 or 36_000)
        return self._mav.gps_input_encode(
            us,
            0,
            ignore,
            0,
            0,
            mavlink.GPS_FIX_TYPE_3D_FIX if r.valid else mavlink.GPS_FIX_TYPE_NO_FIX,
            _deg_e7(v.get("latitude", 0.0)),
            _deg_e7(v.get("longitude", 0.0)),
            0.0,
            1.0,
            1.0,
            v.get("vn", 0.0),
            v.get("ve", 0.0),
            v.get("vd", 0.0),
            0.0,
            0.0,
            0.0,
            0,
            yaw=yaw,
        )


def _signed_angle(angle: float) -> float:
    """-pi .. pi, MAVLink's yaw."""
    return math.remainder(angle, 2 * math.pi)


_FITS: tuple[tuple[str, Sensor, tuple[str, ...]], ...] = (
    ("ATTITUDE", "ins", ("roll", "pitch", "heading")),
    ("GLOBAL_POSITION_INT", "ins", ("latitude",)),
    ("LOCAL_POSITION_NED", "ins", ("north",)),
    ("GPS_RAW_INT", "gps", ("latitude",)),
    ("SCALED_PRESSURE2", "depth", ("depth", "pressure")),
)
"""The message a reading of another format is written as: (kind, its sensor slot, any of
these values)."""

_ENCODER = Encoder()
encode = _ENCODER.encode
heartbeat = _ENCODER.heartbeat
