"""MAVLink against pymavlink's own encoder and parser: what the vehicle's messages decode to
(to their resolution), what our encoder writes, and a damaged stream losing only its damaged
frames, each counted.

No real telemetry log is used: the ArduSub .tlog files published with
clydemcqueen/ardusub_log_tools are binary and cannot be read from the reference store, and
the shared pymavlink sample is a DataFlash log, not a MAVLink stream (the next issue's)."""

import math
import re
import struct
from datetime import UTC, datetime, timedelta
from typing import Any

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from uuvtwin.live.formats import decoder, encoder
from uuvtwin.live.formats.binary import Bad, BinaryDecoder, Good, Outcome
from uuvtwin.live.formats.mavlink import SURFACE_PRESSURE, WATER_DENSITY, Decoder, G, heartbeat
from uuvtwin.live.reading import Reading

LAT_LON = 1e-7 * math.pi / 180
"""rad, the resolution of a degE7 latitude or longitude."""


def sender() -> mavlink.MAVLink:
    return mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def packed(msg: Any, v1: bool = False, tx: mavlink.MAVLink | None = None) -> bytes:
    tx = tx or sender()
    return bytes(msg.pack(tx, force_mavlink1=v1))


def f32(x: float) -> float:
    value: float = struct.unpack("<f", struct.pack("<f", x))[0]
    return value


def one(data: bytes) -> Reading:
    d = Decoder()
    readings = d.feed(data)
    assert len(readings) == 1, (readings, d.counters)
    assert (d.counters.checksum_errors, d.counters.framing_errors, d.counters.skipped) == (0, 0, 0)
    return readings[0]


@pytest.fixture(autouse=True, scope="module")
def compiled() -> None:
    """The decoder's kernels loaded (or compiled) once, before hypothesis times a test."""
    Decoder().feed(packed(sender().attitude_encode(1, 0, 0, 0, 0, 0, 0)))


angle = st.floats(-3.0, 3.0, width=32)
rate = st.floats(-10, 10, width=32)
lat = st.integers(-900_000_000, 900_000_000)
lon = st.integers(-1_800_000_000, 1_800_000_000)
version = st.sampled_from([False, True])


@given(st.tuples(angle, angle, angle, rate, rate, rate), version)
def test_attitude(values: tuple[float, ...], v1: bool) -> None:
    roll, pitch, yaw, p, q, r = values
    reading = one(packed(sender().attitude_encode(1234, *values), v1))
    assert (reading.kind, reading.sensor, reading.fused) == ("ATTITUDE", "ins", True)
    v = reading.values
    assert (v["roll"], v["pitch"], v["p"], v["q"], v["r"]) == (roll, pitch, p, q, r)
    assert 0 <= v["heading"] < 2 * math.pi
    assert math.remainder(v["heading"] - yaw, 2 * math.pi) == pytest.approx(0, abs=1e-12)


@given(lat, lon, st.integers(-1_000_000, 0), st.tuples(*[st.integers(-3000, 3000)] * 3), version)
def test_global_position_int(
    la: int, lo: int, rel: int, vel: tuple[int, int, int], v1: bool
) -> None:
    msg = sender().global_position_int_encode(10, la, lo, rel - 3000, rel, *vel, 9000)
    reading = one(packed(msg, v1))
    v = reading.values
    if la == lo == 0:
        assert "latitude" not in v
    else:
        assert v["latitude"] == pytest.approx(math.radians(la / 1e7), abs=LAT_LON / 100)
        assert v["longitude"] == pytest.approx(math.radians(lo / 1e7), abs=LAT_LON / 100)
    assert v["depth"] == pytest.approx(-rel / 1000, abs=1e-9)
    assert (v["vn"], v["ve"], v["vd"]) == pytest.approx([x / 100 for x in vel], abs=1e-12)
    assert v["heading"] == pytest.approx(math.pi / 2)


def test_global_position_int_unknown_heading_and_no_position() -> None:
    msg = sender().global_position_int_encode(10, 0, 0, 0, -2500, 0, 0, 0, 65535)
    assert one(packed(msg)).values == {"depth": 2.5, "vn": 0.0, "ve": 0.0, "vd": 0.0}


@given(
    st.sampled_from(["scaled_pressure", "scaled_pressure2", "scaled_pressure3"]),
    st.floats(900, 20000, width=32),
    st.integers(-2000, 4000),
    version,
)
def test_scaled_pressure(name: str, hpa: float, cdeg: int, v1: bool) -> None:
    msg = getattr(sender(), f"{name}_encode")(99, hpa, 0.0, cdeg)
    reading = one(packed(msg, v1))
    assert (reading.kind, reading.sensor) == (name.upper(), "depth")
    v = reading.values
    assert v["pressure"] == pytest.approx(hpa * 100, rel=1e-12)
    assert v["temperature"] == pytest.approx(cdeg / 100, abs=1e-12)
    if name == "scaled_pressure":
        assert "depth" not in v  # the enclosure's barometer
    else:
        assert v["depth"] == pytest.approx((hpa * 100 - SURFACE_PRESSURE) / (WATER_DENSITY * G))


def test_depth_uses_the_decoder_s_water_and_surface() -> None:
    d = Decoder(water_density=1000.0, surface_pressure=100_000.0)
    (reading,) = d.feed(packed(sender().scaled_pressure2_encode(1, 1000 + 98.0665, 0.0, 0)))
    assert reading.values["depth"] == pytest.approx(1.0, abs=1e-6)


def test_local_position_ned_ahrs2_vfr_hud() -> None:
    tx = sender()
    local = one(packed(tx.local_position_ned_encode(5, 10.5, -3.25, 7.0, 0.5, -0.25, 0.125)))
    assert local.values == {
        "north": 10.5,
        "east": -3.25,
        "down": 7.0,
        "vn": 0.5,
        "ve": -0.25,
        "vd": 0.125,
    }
    ahrs2 = one(packed(tx.ahrs2_encode(0.1, -0.2, -1.0, -12.0, 473977418, 85455939), v1=True))
    assert ahrs2.values["heading"] == pytest.approx(2 * math.pi - 1.0)
    assert ahrs2.values["latitude"] == pytest.approx(math.radians(47.3977418), abs=LAT_LON)
    hud = one(packed(tx.vfr_hud_encode(0.0, 1.25, 350, 40, -12.0, -0.5)))
    assert hud.values == pytest.approx({"speed": 1.25, "heading": math.radians(350), "vd": 0.5})


def test_vfr_hud_heading_only_until_attitude_gives_a_finer_one() -> None:
    # ArduSub sends both: VFR_HUD's whole degrees after ATTITUDE's float yaw would move the
    # compass by up to half a degree each time
    tx, d = sender(), Decoder()
    hud = packed(tx.vfr_hud_encode(0.0, 1.0, 237, 40, 0.0, 0.0), tx=tx)
    attitude = packed(tx.attitude_encode(10, 0.0, 0.0, math.radians(237.4), 0, 0, 0), tx=tx)
    first, fine, later = d.feed(hud + attitude + hud)
    assert first.values["heading"] == pytest.approx(math.radians(237))
    assert fine.values["heading"] == pytest.approx(math.radians(237.4), abs=1e-6)
    assert later.values == pytest.approx({"speed": 1.0, "vd": 0.0})


@given(lat, lon, st.integers(0, 6), st.integers(0, 65535), st.integers(0, 35999), version)
def test_gps_raw_int(la: int, lo: int, fix: int, vel: int, cog: int, v1: bool) -> None:
    us = 1_797_000_000_250_000
    msg = sender().gps_raw_int_encode(us, fix, la, lo, 0, 100, 100, vel, cog, 12, 45_500)
    reading = one(packed(msg, v1))
    assert (reading.sensor, reading.fused, reading.valid) == ("gps", False, fix >= 2)
    assert reading.time == pytest.approx(1_797_000_000.25)
    v = reading.values
    assert v["height"] == 45.5
    assert v["course"] == pytest.approx(math.radians(cog / 100))
    assert v.get("speed") == (None if vel == 65535 else pytest.approx(vel / 100))
    if (la, lo) != (0, 0):
        assert v["longitude"] == pytest.approx(math.radians(lo / 1e7), abs=LAT_LON / 100)


def test_gps_input_time_from_its_gps_week() -> None:
    """GPS week 2449 plus 3 days is 2026-12-16T00:00:00 GPS time, 18 leap seconds ahead of UTC."""
    tx = sender()
    flags = mavlink.GPS_INPUT_IGNORE_FLAG_VEL_VERT
    msg = tx.gps_input_encode(
        0,
        0,
        flags,
        3 * 86_400_000,
        2449,
        3,
        473977418,
        85455939,
        0.0,
        1.0,
        1.0,
        0.5,
        -0.5,
        9.0,
        0.0,
        0.0,
        0.0,
        0,
        yaw=36000,
    )
    reading = one(packed(msg))
    utc = datetime(1980, 1, 6, tzinfo=UTC) + timedelta(weeks=2449, days=3, seconds=-18)
    assert reading.time == utc.timestamp() == 1_797_379_182.0
    assert reading.values["heading"] == 0.0
    assert (reading.values["vn"], reading.values["ve"]) == (0.5, -0.5)
    assert "vd" not in reading.values


def test_system_time_stamps_the_boot_clock() -> None:
    tx = sender()
    d = Decoder()
    assert d.feed(packed(tx.attitude_encode(1000, 0, 0, 0, 0, 0, 0)))[0].time is None
    d.feed(packed(tx.system_time_encode(1_797_000_010_000_000, 10_000)))
    (later,) = d.feed(packed(tx.attitude_encode(12_500, 0, 0, 0, 0, 0, 0)))
    assert later.time == pytest.approx(1_797_000_012.5)


def test_heartbeats_of_vehicles_only() -> None:
    tx = sender()
    sub = packed(tx.heartbeat_encode(12, 3, 0, 0, 4))
    gcs = packed(tx.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    camera = packed(
        tx.heartbeat_encode(mavlink.MAV_TYPE_CAMERA, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    )
    d = Decoder()
    readings = d.feed(sub + gcs + camera)
    assert [(r.kind, r.values) for r in readings] == [("HEARTBEAT", {"mav_type": 12.0})]
    assert d.counters.kinds == {"HEARTBEAT": 3}


def test_signed_frames_are_read() -> None:
    tx = sender()
    tx.signing.secret_key = bytes(range(32))
    tx.signing.sign_outgoing = True
    tx.signing.timestamp = 1
    data = packed(tx.attitude_encode(1, 0.5, 0, 0, 0, 0, 0), tx=tx)
    assert data[2] & mavlink.MAVLINK_IFLAG_SIGNED
    assert one(data).values["roll"] == 0.5


def test_bad_crc_and_unknown_id_are_counted_and_the_next_frame_read() -> None:
    good = packed(sender().attitude_encode(1, 0.25, 0, 0, 0, 0, 0))
    bad = bytearray(good)
    bad[12] ^= 0x10
    unknown = bytearray(packed(sender().attitude_encode(1, 0.25, 0, 0, 0, 0, 0)))
    unknown[7:10] = (60_000).to_bytes(3, "little")  # a v2 message id no dialect has
    d = Decoder()
    readings = d.feed(bytes(bad) + bytes(unknown) + good)
    assert [r.values["roll"] for r in readings] == [0.25]
    assert (d.counters.checksum_errors, d.counters.framing_errors) == (1, 1)
    assert d.counters.skipped == len(bad) + len(unknown)
    assert d.counters.problems[0][1].startswith("invalid MAVLink CRC")


def test_pymavlink_parse_loop_loses_a_frame_after_a_false_start_and_we_do_not() -> None:
    """Why the framing is ours: a garbage 0xFE claiming 200 bytes swallows the frames in them."""
    good = packed(sender().attitude_encode(1, 0.25, 0, 0, 0, 0, 0))
    stream = b"\xfe\xc8" + good * 3 + bytes(200)
    theirs = mavlink.MAVLink(None)
    theirs.robust_parsing = True
    parsed = theirs.parse_buffer(stream) or []
    assert sum(m.get_type() == "ATTITUDE" for m in parsed) < 3
    assert len(Decoder().feed(stream)) == 3


# ---- what we write, read back by pymavlink's own parser ------------------------------------


def parse_with_pymavlink(data: bytes) -> list[Any]:
    rx = mavlink.MAVLink(None)
    return rx.parse_buffer(data) or []


def test_encoded_attitude_and_position_as_pymavlink_reads_them() -> None:
    reading = Reading(
        "state",
        "ins",
        True,
        {
            "roll": 0.1,
            "pitch": -0.2,
            "heading": 4.0,
            "latitude": math.radians(47.3977418),
            "longitude": math.radians(-122.0),
            "depth": 12.345,
            "vn": 1.0,
            "ve": -0.5,
            "vd": 0.02,
        },
    )
    msgs = parse_with_pymavlink(encoder("mavlink")(reading))
    assert [m.get_type() for m in msgs] == ["ATTITUDE", "GLOBAL_POSITION_INT"]
    att, pos = msgs
    assert (att.roll, att.pitch) == (f32(0.1), f32(-0.2))
    assert att.yaw == pytest.approx(4.0 - 2 * math.pi, abs=1e-6)
    assert (pos.lat, pos.lon, pos.relative_alt) == (473977418, -1220000000, -12345)
    assert (pos.vx, pos.vy, pos.vz, pos.hdg) == (100, -50, 2, 22918)
    assert all(m.get_header().srcSystem == 1 and m._header.mlen <= 255 for m in msgs)
    assert msgs[0]._msgbuf[0] == mavlink.PROTOCOL_MARKER_V2


def test_encoded_depth_is_scaled_pressure2_and_reads_back() -> None:
    reading = Reading("depth", "depth", False, {"depth": 18.0, "temperature": 11.5})
    (msg,) = parse_with_pymavlink(encoder("mavlink")(reading))
    assert msg.get_type() == "SCALED_PRESSURE2"
    assert msg.press_abs == pytest.approx((SURFACE_PRESSURE + WATER_DENSITY * G * 18.0) / 100)
    assert msg.temperature == 1150
    (back,) = decoder("mavlink").feed(encoder("mavlink")(reading))
    assert back.values["depth"] == pytest.approx(18.0, abs=1e-3)  # press_abs is float32 hPa


def test_heartbeat_is_a_submarine_s_once_a_second_message() -> None:
    (msg,) = parse_with_pymavlink(heartbeat())
    assert msg.get_type() == "HEARTBEAT"
    assert (msg.type, msg.autopilot) == (mavlink.MAV_TYPE_SUBMARINE, 3)
    first, second = Decoder().feed(heartbeat() + heartbeat())
    assert first.values == second.values == {"mav_type": 12.0}


KINDS = [
    "ATTITUDE",
    "AHRS2",
    "GLOBAL_POSITION_INT",
    "LOCAL_POSITION_NED",
    "VFR_HUD",
    "SCALED_PRESSURE",
    "SCALED_PRESSURE2",
    "SCALED_PRESSURE3",
    "GPS_RAW_INT",
    "GPS_INPUT",
]


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_round_trips_through_our_encoder(kind: str) -> None:
    tx = sender()
    reference = {
        "ATTITUDE": tx.attitude_encode(1, 0.1, 0.2, 0.3, 0.01, 0.02, 0.03),
        "AHRS2": tx.ahrs2_encode(0.1, 0.2, 0.3, 0.0, 473977418, 85455939),
        "GLOBAL_POSITION_INT": tx.global_position_int_encode(
            1, 473977418, 85455939, -2500, -2500, 10, 20, 30, 9000
        ),
        "LOCAL_POSITION_NED": tx.local_position_ned_encode(1, 1, 2, 3, 0.5, 0.25, 0.125),
        "VFR_HUD": tx.vfr_hud_encode(1.5, 1.5, 90, 0, 0, -0.25),
        "SCALED_PRESSURE": tx.scaled_pressure_encode(1, 1013.25, 0.0, 2150),
        "SCALED_PRESSURE2": tx.scaled_pressure2_encode(1, 1513.25, 0.0, 1150),
        "SCALED_PRESSURE3": tx.scaled_pressure3_encode(1, 2013.25, 0.0, 950),
        "GPS_RAW_INT": tx.gps_raw_int_encode(
            1_797_000_000_000_000, 3, 473977418, 85455939, 0, 65535, 65535, 150, 9000, 255, 45_000
        ),
        "GPS_INPUT": tx.gps_input_encode(
            1_797_000_000_000_000,
            0,
            mavlink.GPS_INPUT_IGNORE_FLAG_ALT,
            0,
            0,
            3,
            473977418,
            85455939,
            0.0,
            1.0,
            1.0,
            0.5,
            0.25,
            0.125,
            0.0,
            0.0,
            0.0,
            0,
            yaw=9000,
        ),
    }[kind]
    (first,) = Decoder().feed(packed(reference))
    (again,) = Decoder().feed(encoder("mavlink")(first))
    assert again.kind == kind
    assert again.values == pytest.approx(first.values, rel=1e-6, abs=1e-6)
    assert (again.sensor, again.fused, again.valid) == (first.sensor, first.fused, first.valid)


# ---- robustness --------------------------------------------------------------------------


@st.composite
def messages(draw: st.DrawFn) -> bytes:
    tx = sender()
    tx.seq = draw(st.integers(0, 255))
    kind = draw(st.sampled_from(["attitude", "position", "pressure", "gps", "heartbeat", "hud"]))
    if kind == "attitude":
        msg = tx.attitude_encode(draw(st.integers(0, 2**32 - 1)), *draw(st.tuples(*[angle] * 6)))
    elif kind == "position":
        msg = tx.global_position_int_encode(
            0,
            draw(lat),
            draw(lon),
            0,
            draw(st.integers(-900_000, 0)),
            1,
            2,
            3,
            draw(st.integers(0, 35999)),
        )
    elif kind == "pressure":
        msg = tx.scaled_pressure2_encode(0, draw(st.floats(900, 9000, width=32)), 0.0, 1000)
    elif kind == "gps":
        msg = tx.gps_raw_int_encode(0, 3, draw(lat), draw(lon), 0, 1, 1, 2, 3, 9)
    elif kind == "heartbeat":
        msg = tx.heartbeat_encode(draw(st.sampled_from([12, 6])), 3, 0, 0, 4)
    else:
        msg = tx.vfr_hud_encode(0.0, draw(st.floats(0, 5, width=32)), 10, 0, 0.0, 0.0)
    return packed(msg, draw(version), tx)


@st.composite
def damaged_streams(draw: st.DrawFn) -> tuple[bytes, list[bytes], int, list[int]]:
    """MAVLink 1 and 2 frames with garbage between them, some damaged (a bit flipped after
    the start byte, or cut short), the last one intact. Returns the stream, the intact
    frames, the number of runs of damaged frames, and where to chunk it."""
    stream = b""
    intact: list[bytes] = []
    runs, in_run = 0, False
    n = draw(st.integers(1, 8))
    for i in range(n):
        stream += draw(st.binary(max_size=24))
        data = bytearray(draw(messages()))
        damage = "none" if i == n - 1 else draw(st.sampled_from(["none", "flip", "cut"]))
        if damage == "flip":
            bit = draw(st.integers(8, 8 * len(data) - 1))
            data[bit // 8] ^= 1 << (bit % 8)
        elif damage == "cut":
            data = data[: draw(st.integers(1, len(data) - 1))]
        if damage == "none":
            intact.append(bytes(data))
            in_run = False
        elif not in_run:
            runs, in_run = runs + 1, True
        stream += bytes(data)
    cuts = sorted(draw(st.lists(st.integers(0, len(stream)), max_size=10)))
    return stream, intact, runs, cuts


def as_tuple(r: Reading) -> tuple[Any, ...]:
    return (r.kind, r.sensor, r.fused, r.valid, r.time, r.values)


# A false start in the garbage passes its CRC once in 65536 tries and then makes a reading of
# its own: derandomized, so that a run is the same run every time.
@settings(max_examples=300, deadline=None, derandomize=True)
@given(damaged_streams())
def test_damage_loses_only_the_damaged_frames_and_counts_them(
    case: tuple[bytes, list[bytes], int, list[int]],
) -> None:
    stream, intact, runs, cuts = case
    d = Decoder()
    got = []
    for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True):
        got += d.feed(stream[a:b])
    starts, pos = [], 0
    for frame in intact:
        pos = stream.index(frame, pos)
        starts.append(pos)
        pos += len(frame)
    # a damaged frame whose claimed bytes (running into the next frame) pass their CRC after
    # all is a frame, once in 65536: the framing's rule (pymavlink's too) takes it
    assume(all(r.offset in starts for r in got))
    # the intact frames as a clean stream (one decoder: a reading may depend on the frames
    # before it, as VFR_HUD's heading does on ATTITUDE's)
    clean = Decoder().feed(b"".join(intact))
    assert [as_tuple(r) for r in got] == [as_tuple(r) for r in clean]
    c = d.counters
    assert c.messages == len(intact)
    assert c.checksum_errors + c.framing_errors >= runs
    assert c.skipped == len(stream) - sum(map(len, intact))


@given(st.binary(max_size=2000), st.integers(1, 64))
def test_random_bytes_never_raise(data: bytes, chunk: int) -> None:
    d = Decoder()
    for i in range(0, len(data), chunk):
        d.feed(data[i : i + chunk])
    assert d.counters.bytes == len(data)
    assert d.counters.skipped <= len(data)


class PymavlinkFrames(BinaryDecoder):
    """The reference framing: the shared scan of :mod:`binary` over pymavlink's own ``decode``
    of each frame (what the decoder did before its framing was compiled). A reading per frame,
    of its kind only."""

    format = "mavlink"

    def __init__(self) -> None:
        super().__init__(re.compile(b"[\xfd\xfe]"), 1)
        self._mav = mavlink.MAVLink(None)

    def _read(self, buf: bytearray, at: int) -> Outcome:
        if len(buf) - at < 3:
            return None
        if buf[at] == mavlink.PROTOCOL_MARKER_V2:
            flags = buf[at + 2]
            if flags & ~mavlink.MAVLINK_IFLAG_SIGNED:
                return Bad(False, f"MAVLink 2 incompat_flags 0x{flags:02x}")
            size = mavlink.HEADER_LEN_V2 + buf[at + 1] + 2
            size += mavlink.MAVLINK_SIGNATURE_BLOCK_LEN if flags & 1 else 0
        else:
            size = mavlink.HEADER_LEN_V1 + buf[at + 1] + 2
        if len(buf) - at < size:
            return None
        try:
            msg = self._mav.decode(buf[at : at + size])
        except mavlink.MAVError as error:
            return Bad(error.message.startswith("invalid MAVLink CRC"), error.message, size)
        if isinstance(msg, mavlink.MAVLink_unknown):
            return Bad(False, f"{msg.get_type()}: not in the dialect, CRC not checkable", size)
        return Good(size, msg.get_type(), [Reading(msg.get_type(), "ins", False)])


def chunked(d: Any, stream: bytes, cuts: list[int]) -> list[Reading]:
    got: list[Reading] = []
    for a, b in zip([0, *cuts], [*cuts, len(stream)], strict=True):
        got += d.feed(stream[a:b])
    return got


def same_framing(stream: bytes, cuts: list[int]) -> None:
    ours, theirs = Decoder(), PymavlinkFrames()
    got, reference = chunked(ours, stream, cuts), chunked(theirs, stream, cuts)
    assert vars(ours.counters) == vars(theirs.counters)
    assert ours.pending == theirs.pending
    made = {r.offset for r in got}
    assert made <= {r.offset for r in reference}
    assert [r.kind for r in got] == [r.kind for r in reference if r.offset in made]


@settings(max_examples=300, deadline=None, derandomize=True)
@given(damaged_streams())
def test_framing_is_pymavlink_s_decode_over_the_shared_scan(
    case: tuple[bytes, list[bytes], int, list[int]],
) -> None:
    """Every frame found, every problem counted and worded, every byte skipped as the shared
    scan of binary.py finds them with pymavlink's own decode of each frame, in any chunks."""
    stream, _, _, cuts = case
    same_framing(stream, cuts)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.one_of(
            messages(),
            st.binary(max_size=40),
            st.sampled_from(
                [b"\xfd\x04\x02", b"\xfe\xff", b"\xfd\x00\x00\x00\x00\x00\xff\xff\xff"]
            ),
        ),
        max_size=12,
    ),
    st.lists(st.integers(0, 600), max_size=6),
)
def test_framing_of_false_starts_unknown_ids_and_flags(parts: list[bytes], cuts: list[int]) -> None:
    stream = b"".join(parts)
    same_framing(stream, sorted(c for c in cuts if c <= len(stream)))


def test_unknown_id_and_incompat_flags_are_worded_as_before() -> None:
    good = packed(sender().attitude_encode(1, 0.25, 0, 0, 0, 0, 0))
    unknown = bytearray(good)
    unknown[7:10] = (60_000).to_bytes(3, "little")
    flagged = bytearray(good)
    flagged[2] = 0x04
    d = Decoder()
    assert len(d.feed(bytes(unknown) + bytes(flagged) + good)) == 1
    assert [what for _, what in d.counters.problems] == [
        "UNKNOWN_60000: not in the dialect, CRC not checkable",
        "MAVLink 2 incompat_flags 0x04",
    ]
