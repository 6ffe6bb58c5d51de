"""A .tlog or an NMEA log imported from the reader's columns (no object a message) makes the
recording and the report that its readings fed one by one make, topic by topic and message by
message; the frames hold the file's own messages as pymavlink reads them; offsets past 2**31
bytes."""

import datetime
import math
import random
import struct
from pathlib import Path
from typing import Any

import orjson
import pytest
from mcap.reader import make_reader
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from pynmeagps import GET, NMEAMessage

from uuvtwin.imports import build, readers, stream, tlog
from uuvtwin.imports.report import Report
from uuvtwin.live.frames import Dock

T0 = 1_760_000_000.0
LAT, LON = 47.37, 8.54
"""degrees, where the dive is"""


def dive(seed: int, seconds: float = 240.0, back_in_time: bool = False) -> list[bytes]:
    """.tlog records of an ArduSub dive, by pymavlink's encoder: the usual telemetry at its
    rates with jittered times (ties among them), no position for the first 10 s, GPS fixes
    with and without a fix and one far outlier, a NaN, headings not known, and 5 s without
    anything halfway."""
    rng = random.Random(seed)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    out: list[tuple[float, bytes]] = []
    t = 0.0
    step = 0
    while t < seconds:
        if seconds / 2 < t < seconds / 2 + 5:
            t += 0.02
            continue
        ms = round(t * 1000)
        n, e = 2.0 * math.sin(t / 30), 0.3 * t
        lat = LAT + n / 111_000 if t > 10 else 0.0
        lon = LON + e / 75_000 if t > 10 else 0.0
        depth = 2.0 + t / 60
        yaw = math.remainder(0.02 * t + 3.0, 2 * math.pi)
        messages = [mav.attitude_encode(ms, 0.05 * math.sin(t), -0.1, yaw, 0.01, 0.0, 0.02)]
        if step % 2 == 0:
            hdg = 65535 if step % 50 == 0 else round(math.degrees(yaw) * 100) % 36000
            messages.append(
                mav.global_position_int_encode(
                    ms, round(lat * 1e7), round(lon * 1e7), 0, round(-depth * 1000), 10, 30, 1, hdg
                )
            )
            pressure = (101_325.0 + 1025.0 * 9.80665 * (depth + rng.gauss(0, 0.01))) / 100
            messages.append(mav.scaled_pressure2_encode(ms, pressure, 0.0, 1200))
        if step % 5 == 0:
            fix = 0 if step % 15 == 0 else 3
            far = 0.05 if step % 185 == 0 else 0.0  # ~5 km away: gated out
            messages.append(
                mav.gps_raw_int_encode(
                    round((T0 + t) * 1e6), fix, round((lat + far + rng.gauss(0, 2e-5)) * 1e7),
                    round(lon * 1e7), 0, 100, 100, 30, 9000, 8,
                )
            )  # fmt: skip
            x = math.nan if step % 45 == 0 else n
            messages.append(mav.local_position_ned_encode(ms, x, e, depth, 0.1, 0.3, 0.01))
            messages.append(mav.vfr_hud_encode(0.0, 0.3, round(math.degrees(yaw)) % 360, 0, 0, 0))
        if step % 10 == 0:
            messages.append(mav.heartbeat_encode(12, 3, 0, 0, 4))
            messages.append(mav.ahrs2_encode(0.0, -0.1, yaw, 0.0, *((0, 0) if t < 20 else
                            (round(lat * 1e7), round(lon * 1e7)))))  # fmt: skip
            ignore = mavlink.GPS_INPUT_IGNORE_FLAG_VEL_HORIZ if step % 20 else 0
            messages.append(
                mav.gps_input_encode(
                    round((T0 + t) * 1e6), 0, ignore, 0, 0, 3, round(lat * 1e7),
                    round(lon * 1e7), 0.0, 1.0, 1.0, 0.1, 0.3, 0.0, 0.0, 0.0, 0.0, 8,
                )
            )  # fmt: skip
        for m in messages:
            at = T0 + t + rng.choice((0.0, 0.0, 0.001, 0.003))
            out.append((at, bytes(m.pack(mav))))
        step += 1
        t += 0.1 if rng.random() < 0.9 else 0.1 + rng.random() * 0.05
    out.sort(key=lambda item: item[0])
    if back_in_time:  # a ground station's clock stepped back by 1.5 s once
        out = [(at - 1.5 if i > len(out) // 3 else at, m) for i, (at, m) in enumerate(out)]
    return [struct.pack(">Q", round(at * 1e6)) + m for at, m in out]


one_by_one: list[Report] = []
"""an import's reports where it took the readings one by one"""


@pytest.fixture(autouse=True)
def _count_one_by_one(monkeypatch: pytest.MonkeyPatch) -> None:
    real = build._Readings

    def counted(stream: Any, report: Report) -> Any:
        one_by_one.append(report)
        return real(stream, report)

    monkeypatch.setattr(build, "_Readings", counted)


def topics(recording: Path) -> dict[str, list[tuple[int, Any]]]:
    out: dict[str, list[tuple[int, Any]]] = {}
    with open(recording, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            data = orjson.loads(message.data)
            out.setdefault(channel.topic, []).append((message.log_time, data))
    return out


def imported(
    path: Path, folder: Path, monkeypatch: pytest.MonkeyPatch, columns: bool, **options: Any
) -> tuple[dict[str, Any], dict[str, list[tuple[int, Any]]]]:
    """The import's report and recording, from the reader's columns or its readings."""
    monkeypatch.setattr(readers, "COLUMNS", readers.COLUMNS if columns else ())
    one_by_one.clear()
    out = folder / ("columns" if columns else "readings")
    report = build.import_file(path, out, build.Options(**options))
    # from columns unless its times go back (then read again, one by one)
    assert len(one_by_one) == (0 if columns and "stepped" not in path.name else 1)
    recording = out / report.pop("recording")
    found = topics(recording)
    # the hello names its recording and when it was made
    found["/uuvtwin/hello"] = [(t, {**h, "session": None}) for t, h in found["/uuvtwin/hello"]]
    return report, found


DOCK = Dock(math.radians(LAT + 10 / 111_000), math.radians(LON + 50 / 75_000), 6.0, 1.0)


@pytest.mark.parametrize(
    ("seed", "options"),
    [(1, {}), (2, {"dock": DOCK}), (3, {"origin": None, "dock": DOCK})],
)
def test_columns_make_the_recording_of_the_readings(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, seed: int, options: dict[str, Any]
) -> None:
    path = tmp_path / "dive.tlog"
    path.write_bytes(b"".join(dive(seed, 720.0)))
    assert path.stat().st_size > 3 * tlog.BATCH  # runs across batches
    ours, recorded = imported(path, tmp_path, monkeypatch, True, **options)
    theirs, reference = imported(path, tmp_path, monkeypatch, False, **options)
    assert ours == theirs
    assert ours["time"]["gaps"]  # the 5 s without messages
    assert recorded.keys() == reference.keys()
    for topic, messages in reference.items():
        assert len(recorded[topic]) == len(messages), topic
        for a, b in zip(recorded[topic], messages, strict=True):
            assert a == b, topic
    frames = [f for _, f in recorded["/uuvtwin/frame"]]
    assert len(frames) > 2000
    # what the log holds is in the frames: no position for 10 s, then the autopilot's and
    # the filter's over the GPS fixes, whichever is newer
    sources = {f["fields"].get("position", {}).get("source") for f in frames}
    assert sources == {None, "fused", "filter"}
    if "dock" in options:
        assert {f["mode"] for f in frames} > {0}


def nmea_dive(seconds: float) -> bytes:
    """An NMEA log by pynmeagps' writer: GGA (no fix for the first 10 s), RMC and VTG at 1 Hz,
    after them HDT and THS at 10 Hz (THS unknown every 50th; the time they take is the last
    GGA's or RMC's), 5 s without anything halfway."""
    out = []
    for k in range(round(seconds * 10)):
        t = k / 10
        if seconds / 2 < t < seconds / 2 + 5:
            continue
        if k % 10 == 0:
            clock = datetime.datetime.fromtimestamp(T0 + t, datetime.UTC)
            lat, lon = LAT + 2.0 * math.sin(t / 30) / 111_000, LON + 0.3 * t / 75_000
            fix = {"lat": lat, "NS": "N", "lon": lon, "EW": "E"}
            quality = 1 if t > 10 else 0
            out.append(
                NMEAMessage(
                    "GP",
                    "GGA",
                    GET,
                    time=clock.time(),
                    quality=quality,
                    numSV=8,
                    HDOP=0.9,
                    alt=-2.0,
                    altUnit="M",
                    sep=48.0,
                    sepUnit="M",
                    **fix,
                )
            )
            out.append(
                NMEAMessage(
                    "GP",
                    "RMC",
                    GET,
                    time=clock.time(),
                    date=clock.date(),
                    status="A" if t > 10 else "V",
                    spd=0.6,
                    cog=90.0,
                    posMode="A",
                    **fix,
                )
            )
            out.append(
                NMEAMessage(
                    "GP",
                    "VTG",
                    GET,
                    cogt=90.0,
                    cogtUnit="T",
                    sogn=0.6,
                    sognUnit="N",
                    sogk=1.1,
                    sogkUnit="K",
                    posMode="A",
                )
            )
        heading = math.degrees(0.02 * t + 3.0) % 360
        out.append(NMEAMessage("HE", "HDT", GET, headingT=round(heading, 1), headingTu="T"))
        mode = "V" if k % 50 == 0 else "A"
        out.append(NMEAMessage("IN", "THS", GET, headt=round(heading, 2), mi=mode))
    return b"".join(m.serialize() for m in out)


@pytest.mark.parametrize("options", [{}, {"dock": DOCK}])
def test_an_nmea_log_from_columns_makes_the_recording_of_its_readings(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, options: dict[str, Any]
) -> None:
    path = tmp_path / "dive.nmea"
    path.write_bytes(nmea_dive(900.0))
    monkeypatch.setattr(stream, "CHUNK", 1 << 16)
    assert path.stat().st_size > 4 * stream.CHUNK  # runs across chunks
    ours, recorded = imported(path, tmp_path, monkeypatch, True, **options)
    theirs, reference = imported(path, tmp_path, monkeypatch, False, **options)
    assert ours == theirs
    assert ours["time"]["gaps"]  # the 5 s without sentences
    assert recorded == reference
    frames = [f for _, f in recorded["/uuvtwin/frame"]]
    assert len(frames) > 8_500
    # each frame's heading is the last HDT/THS stamped before it: the one sent 0.9 s after
    # the last whole second's GGA (0.1 degree of resolution), but at the gap's edges
    headings = [(f["t"], f["estimate"]["attitude"][2]) for f in frames if f.get("estimate")]
    assert len(headings) > 8_500
    for t, heading in [(t, h) for t, h in headings if not 449 < t < 456]:
        sent = math.floor(t + 1e-6) + 0.9
        assert abs(math.remainder(heading - (0.02 * sent + 3.0), 2 * math.pi)) < 1e-3, t


def test_a_log_back_in_time_is_put_in_order_as_the_readings_are(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "stepped.tlog"
    path.write_bytes(b"".join(dive(4, 60.0, back_in_time=True)))
    ours, recorded = imported(path, tmp_path, monkeypatch, True)
    theirs, reference = imported(path, tmp_path, monkeypatch, False)
    assert ours == theirs
    assert recorded == reference


def test_frames_hold_the_files_messages_as_pymavlink_reads_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each frame's roll and pitch are the last ATTITUDE's or AHRS2's before it, its heading
    theirs or GLOBAL_POSITION_INT's (where known), its depth the last GLOBAL_POSITION_INT's,
    LOCAL_POSITION_NED's or SCALED_PRESSURE2's, to their resolution on the wire."""
    path = tmp_path / "dive.tlog"
    path.write_bytes(b"".join(dive(5, 60.0)))
    report, recorded = imported(path, tmp_path, monkeypatch, True)
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    messages = []
    while (m := log.recv_msg()) is not None:
        messages.append(m)
    t0 = messages[0]._timestamp
    assert report["time"]["start_ns"] == round(t0 * 1e9)
    frames = [f for _, f in recorded["/uuvtwin/frame"]]
    i = 0
    attitude: list[float] | None = None
    depth: float | None = None
    checked = 0
    for frame in frames:
        while i < len(messages) and messages[i]._timestamp - t0 - 1e-6 < frame["t"]:
            m = messages[i]
            if m.get_type() in ("ATTITUDE", "AHRS2"):
                attitude = [m.roll, m.pitch, m.yaw]
            elif m.get_type() == "GLOBAL_POSITION_INT":
                depth = -m.relative_alt / 1000
                if m.hdg != 65535 and attitude is not None:
                    attitude[2] = math.radians(m.hdg / 100)
            elif m.get_type() == "LOCAL_POSITION_NED":
                depth = m.z
            elif m.get_type() == "SCALED_PRESSURE2":
                depth = (m.press_abs * 100 - 101_325.0) / (1025.0 * 9.80665)
            i += 1
        assert attitude is not None and depth is not None
        for ours, theirs in zip(frame["attitude"], attitude, strict=True):
            assert abs(math.remainder(ours - theirs, 2 * math.pi)) < 1e-6
        assert frame["depth"] == pytest.approx(depth, abs=1e-6)
        checked += 1
    assert checked == len(frames) > 500


def test_offsets_past_two_gibibytes(tmp_path: Path) -> None:
    """Records after more than 2**31 bytes of a hole (a sparse file: zeros that are no
    record, skipped without reading them) are read at their offsets, past any int32, and the
    hole is said where it is."""
    records = dive(6, 3.0)
    path = tmp_path / "sparse.tlog"
    head, tail = b"".join(records[:20]), b"".join(records[20:])
    hole = 2**31 + 12_345
    with open(path, "wb") as f:
        f.write(head)
        f.seek(len(head) + hole)
        f.write(tail)
    report = Report("tlog")
    items = list(readers.read(path, "tlog", report))
    assert len(items) == len(records)
    offsets = [r.offset for _, r in items]
    assert offsets[20] == len(head) + hole + 8 > 2**31
    expected = [len(head) + hole + 8 + sum(len(r) for r in records[20:k]) for k in range(20, 30)]
    assert offsets[20:30] == expected
    skipped = f"{hole} bytes that are no .tlog record, skipped"
    assert report.problems == [(f"byte {len(head)}", skipped)]
    assert report.bytes_skipped == hole


def test_stream_offsets_past_two_gibibytes() -> None:
    """The decoder's stream offset (its frames without the .tlog's times, or a link's
    bytes) past 2**31: a frame's reading and a damaged frame's problem are placed there."""
    from uuvtwin.live.formats.mavlink import Decoder

    frames = [record[8:] for record in dive(7, 1.0)]
    bad = bytearray(frames[1])
    bad[-1] ^= 0xFF  # its CRC
    decoder = Decoder()
    start = 2**31 + 3  # as after 2 GiB of a stream
    decoder._start = decoder._quiet = start
    (columns,) = [c for c in decoder.decode(frames[0] + bytes(bad)) if c.kind == "ATTITUDE"]
    assert columns.offset.tolist() == [start]
    assert decoder.counters.checksum_errors == 1
    ((offset, what),) = decoder.counters.problems
    assert offset == start + len(frames[0]) and "CRC" in what
