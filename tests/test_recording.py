"""Session recordings: MCAP files checked with mcap's own reader, seeks by time, and the
recovery of a file whose writer was killed."""

import base64
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap.writer import Writer
from scipy.spatial.transform import Rotation

import uuvtwin
from uuvtwin.io import foxglove
from uuvtwin.io.protocol import (
    SENSORS,
    CameraHeader,
    Control,
    DockGeometry,
    Event,
    Fins,
    Frame,
    Hello,
    Origin,
    Pose,
    Propeller,
    SensorStatus,
    SessionInfo,
    Setpoint,
    VehicleGeometry,
)
from uuvtwin.io.recording import (
    Recorder,
    Recording,
    RecordingError,
    _Writer,
    is_complete,
    recover,
)

START_NS = 1_781_000_000_123_456_789
RATE = 50.0
LAT0, LON0 = math.radians(43.1), math.radians(5.9)
JPEG = b"\xff\xd8\xff\xe0 not really a JPEG, but bytes all the same \xff\xd9"


def make_hello(start_ns: int = START_NS) -> Hello:
    dock = Pose(position=(400.0, 300.0, 30.0), attitude=(0.0, 0.0, 0.6))
    return Hello(
        session=SessionInfo(
            id="s1",
            name="docking",
            source="simulated",
            scenario="docking",
            seed=1,
            state="running",
            speed=1.0,
            t=0.0,
            duration=None,
            outcome=None,
            recovered=False,
            created=start_ns / 1e9,
            recording="s1.mcap",
        ),
        access="owner",
        scenario={"name": "docking", "seed": 1},
        origin=Origin(latitude=LAT0, longitude=LON0, height=0.0),
        start_ns=start_ns,
        frame_rate=RATE,
        seabed=None,
        dock=DockGeometry(pose=dock, funnel_radius=0.5, light_offset=0.3),
        vehicle=VehicleGeometry(
            length=1.6,
            diameter=0.19,
            profile=[(0.0, 0.0), (0.2, 0.095), (1.4, 0.095), (1.6, 0.02)],
            fins=Fins(x=-0.65, span=0.1, chord=0.08, root_radius=0.08, max_angle=0.236),
            propeller=Propeller(x=-0.8, diameter=0.1),
        ),
        waves=None,
        path=[(0.0, 0.0, 20.0), (400.0, 300.0, 30.0)],
        mode_distances=(200.0, 50.0, 10.0),
        events=[],
    )


def attitude(t: float) -> tuple[float, float, float]:
    return (0.05 * math.sin(t), -0.1 + 0.02 * math.cos(t), 0.6 + 0.01 * t)


def make_frame(k: int, start_ns: int = START_NS) -> Frame:
    t = k / RATE
    n, e, d = 1.5 * t, 1.1 * t, 20.0 + 0.05 * t
    truth = Pose(position=(n, e, d), attitude=attitude(t))
    estimate = Pose(position=(n + 0.3, e - 0.2, d + 0.05), attitude=attitude(t))
    return Frame(
        t=t,
        log_time=start_ns + round(t * 1e9),
        truth=truth,
        estimate=estimate,
        velocity=(1.5, 0.01, 0.02, 0.0, 0.001, 0.01),
        velocity_ned=(1.5, 1.1, 0.05),
        speed=1.86,
        latitude=LAT0 + n / 6_371_000.0,
        longitude=LON0 + e / (6_371_000.0 * math.cos(LAT0)),
        depth=d,
        altitude=10.0,
        mode=1,
        distance_to_dock=500.0 - 1.86 * t,
        sensors={s: SensorStatus(valid=True, age=0.01, in_use=True) for s in SENSORS},
        control=Control(n=120.0, delta_s=0.01, delta_r=-0.02),
        actuators=Control(n=119.0, delta_s=0.009, delta_r=-0.019),
        setpoint=Setpoint(heading=0.6, pitch=-0.1, speed=1.5),
        current=(0.1, 0.05, 0.0),
        dock=Pose(position=(400.0, 300.0, 30.0), attitude=(0.0, 0.01, 0.6)),
        position_error=0.36,
    )


def make_event(t: float, kind: str, message: str) -> Event:
    return Event(t=t, log_time=START_NS + round(t * 1e9), kind=kind, message=message)


def make_camera(t: float) -> CameraHeader:
    return CameraHeader(
        t=t,
        log_time=START_NS + round(t * 1e9),
        width=640,
        height=480,
        detected=True,
        centroid=(320.5, 240.25),
        bearing=(0.01, -0.02),
    )


N_FRAMES = 300
EVENTS = [(1.0, "mode", "mode II"), (3.0, "missed", "missed the funnel"), (5.5, "error", "oops")]
CAMERA_TIMES = [2.0, 2.1]


@pytest.fixture(scope="module")
def recording_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "session.mcap"
    with Recorder(path, START_NS) as recorder:
        recorder.write_hello(make_hello())
        for k in range(N_FRAMES):
            recorder.write_frame(make_frame(k))
            t = k / RATE
            for t_event, kind, message in EVENTS:
                if t_event == t:
                    recorder.write_event(make_event(t, kind, message))
            if t in CAMERA_TIMES:
                recorder.write_camera(make_camera(t), JPEG)
    return path


def read_all(path: Path) -> list[tuple[str, int, int, dict[str, Any]]]:
    """(topic, log_time, publish_time, decoded JSON) per message, by mcap's own reader."""
    with open(path, "rb") as f:
        return [
            (channel.topic, message.log_time, message.publish_time, json.loads(message.data))
            for _, channel, message in make_reader(f).iter_messages()
        ]


def by_topic(path: Path, topic: str) -> list[dict[str, Any]]:
    return [data for t, _, _, data in read_all(path) if t == topic]


# --- the file, through mcap's reader -----------------------------------------------------


def test_header_channels_and_schemas(recording_path: Path) -> None:
    assert is_complete(recording_path)
    with open(recording_path, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == "uuvtwin"
    assert header.library.startswith(f"uuvtwin/{uuvtwin.__version__} mcap-python/")
    assert summary is not None
    schemas = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
    assert {topic: s.name for topic, s in schemas.items()} == {
        "/uuvtwin/hello": "uuvtwin.Hello",
        "/uuvtwin/frame": "uuvtwin.Frame",
        "/uuvtwin/event": "uuvtwin.Event",
        "/uuvtwin/camera": "uuvtwin.CameraHeader",
        "/vehicle/pose": "foxglove.PoseInFrame",
        "/vehicle/estimate": "foxglove.PoseInFrame",
        "/vehicle/fix": "foxglove.LocationFix",
        "/tf": "foxglove.FrameTransform",
        "/tf_static": "foxglove.FrameTransform",
        "/camera/image": "foxglove.CompressedImage",
        "/log": "foxglove.Log",
    }
    assert all(s.encoding == "jsonschema" for s in schemas.values())
    assert all(c.message_encoding == "json" for c in summary.channels.values())
    assert json.loads(schemas["/uuvtwin/frame"].data) == Frame.model_json_schema()
    assert all(c.compression == "zstd" for c in summary.chunk_indexes)


def test_message_counts_and_times(recording_path: Path) -> None:
    messages = read_all(recording_path)
    counts: dict[str, int] = {}
    for topic, *_ in messages:
        counts[topic] = counts.get(topic, 0) + 1
    assert counts == {
        "/uuvtwin/hello": 1,
        "/uuvtwin/frame": N_FRAMES,
        "/vehicle/pose": N_FRAMES,
        "/vehicle/estimate": N_FRAMES,
        "/vehicle/fix": N_FRAMES,
        "/tf": 2 * N_FRAMES,
        "/tf_static": 1,
        "/uuvtwin/event": len(EVENTS),
        "/log": len(EVENTS),
        "/uuvtwin/camera": len(CAMERA_TIMES),
        "/camera/image": len(CAMERA_TIMES),
    }
    for topic, log_time, publish_time, data in messages:
        assert isinstance(log_time, int)
        assert publish_time == log_time
        if topic == "/uuvtwin/hello":
            assert log_time == START_NS
        elif "log_time" in data:
            assert log_time == data["log_time"]
        else:
            stamp = data["timestamp"]
            assert log_time == stamp["sec"] * 1_000_000_000 + stamp["nsec"]


def test_frames_are_the_protocol_frames(recording_path: Path) -> None:
    frames = [Frame.model_validate(d) for d in by_topic(recording_path, "/uuvtwin/frame")]
    assert frames == [make_frame(k) for k in range(N_FRAMES)]
    (hello,) = by_topic(recording_path, "/uuvtwin/hello")
    assert Hello.model_validate(hello) == make_hello()


def test_every_message_matches_its_channel_schema(recording_path: Path) -> None:
    jsonschema_rs = pytest.importorskip("jsonschema_rs")
    with open(recording_path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            assert schema is not None
            validator = jsonschema_rs.validator_for(json.loads(schema.data))
            assert validator.is_valid(json.loads(message.data)), channel.topic


def test_foxglove_pose_quaternion_and_position(recording_path: Path) -> None:
    k = 123
    frame = make_frame(k)
    assert frame.truth is not None
    pose = by_topic(recording_path, "/vehicle/pose")[k]
    assert pose["frame_id"] == "ned"
    sec, nsec = divmod(frame.log_time, 1_000_000_000)
    assert pose["timestamp"] == {"sec": sec, "nsec": nsec}
    p = pose["pose"]
    assert p["position"] == dict(zip("xyz", frame.truth.position, strict=True))
    roll, pitch, heading = frame.truth.attitude
    expected = Rotation.from_euler("ZYX", [heading, pitch, roll]).as_quat()  # x, y, z, w
    q = np.array([p["orientation"][c] for c in "xyzw"])
    assert min(np.abs(q - expected).max(), np.abs(q + expected).max()) < 1e-12
    # and it turns body axes into NED: the nose points along the heading
    nose = Rotation.from_quat(q).apply([1.0, 0.0, 0.0])
    assert nose[:2] / np.linalg.norm(nose[:2]) == pytest.approx(
        [math.cos(heading), math.sin(heading)]
    )
    estimate = by_topic(recording_path, "/vehicle/estimate")[k]["pose"]
    assert estimate["position"]["x"] == pytest.approx(frame.truth.position[0] + 0.3)


def test_quaternion_matches_scipy_at_any_attitude() -> None:
    angles = np.random.default_rng(3).uniform([-3.2, -1.5, -3.2], [3.2, 1.5, 3.2], (500, 3))
    for roll, pitch, heading in angles:
        q = foxglove.quaternion(roll, pitch, heading)
        expected = Rotation.from_euler("ZYX", [heading, pitch, roll])
        assert Rotation.from_quat([q[c] for c in "xyzw"]).approx_equal(expected, atol=1e-12)


def test_foxglove_fix_transforms_image_and_log(recording_path: Path) -> None:
    k = 77
    frame = make_frame(k)
    fix = by_topic(recording_path, "/vehicle/fix")[k]
    assert fix["latitude"] == pytest.approx(math.degrees(frame.latitude), abs=1e-12)
    assert fix["longitude"] == pytest.approx(math.degrees(frame.longitude), abs=1e-12)
    assert 43.0 < fix["latitude"] < 43.2
    assert fix["altitude"] == -frame.depth
    assert fix["position_covariance"] == [0.0] * 9
    assert fix["position_covariance_type"] == 0

    transforms = by_topic(recording_path, "/tf")[2 * k : 2 * k + 2]
    by_child = {tf["child_frame_id"]: tf for tf in transforms}
    assert set(by_child) == {"vehicle", "dock"}
    assert all(tf["parent_frame_id"] == "ned" for tf in transforms)
    assert frame.truth is not None and frame.dock is not None
    assert by_child["vehicle"]["translation"] == dict(zip("xyz", frame.truth.position, strict=True))
    assert by_child["dock"]["translation"] == dict(zip("xyz", frame.dock.position, strict=True))

    # the world z up for Foxglove's 3D panel: north is ENU's y, east its x, down its −z
    (static,) = by_topic(recording_path, "/tf_static")
    assert (static["parent_frame_id"], static["child_frame_id"]) == ("enu", "ned")
    q = static["rotation"]
    turn = Rotation.from_quat([q["x"], q["y"], q["z"], q["w"]])
    assert np.allclose(turn.apply(np.eye(3)), [[0, 1, 0], [1, 0, 0], [0, 0, -1]], atol=1e-12)
    n, e, d = frame.truth.position
    assert turn.apply([n, e, d]) == pytest.approx([e, n, -d], abs=1e-9)

    images = by_topic(recording_path, "/camera/image")
    assert [i["format"] for i in images] == ["jpeg", "jpeg"]
    assert base64.b64decode(images[0]["data"]) == JPEG

    logs = by_topic(recording_path, "/log")
    assert [(g["message"], g["name"], g["level"]) for g in logs] == [
        ("mode II", "mode", 2),
        ("missed the funnel", "missed", 3),
        ("oops", "error", 4),
    ]


# --- Recording: reading by time ----------------------------------------------------------


def test_recording_summary(recording_path: Path) -> None:
    with Recording(recording_path) as rec:
        assert rec.hello == make_hello()
        assert rec.start_ns == START_NS
        assert rec.end_ns == make_frame(N_FRAMES - 1).log_time
        assert rec.duration == pytest.approx((N_FRAMES - 1) / RATE)
        assert rec.counts["/uuvtwin/frame"] == N_FRAMES
        assert rec.counts["/tf"] == 2 * N_FRAMES
        assert not rec.recovered


@pytest.fixture(scope="module")
def chunked_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Frames in chunks of 7, and one chunk that starts with an event 5 ms before its
    first frame: a window from that chunk's start holds no frame."""
    path = tmp_path_factory.mktemp("rec") / "chunked.mcap"
    with Recorder(path, START_NS, flush_interval=math.inf) as recorder:
        recorder.write_hello(make_hello())
        for k in range(N_FRAMES):
            if k == 101:
                recorder.write_event(make_event(k / RATE - 0.005, "mode", "mode III"))
            recorder.write_frame(make_frame(k))
            if k % 7 == 6 or k == 100:
                recorder.flush()
    return path


def test_chunked_file_has_many_chunks(chunked_path: Path) -> None:
    with open(chunked_path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    assert len(summary.chunk_indexes) >= N_FRAMES // 7


def test_the_batch_writer_writes_what_mcaps_writer_writes(tmp_path: Path) -> None:
    """The recorder adds a frame's messages in one call into mcap's chunk: the file must be
    byte for byte what mcap's own add_message writes, across chunk ends (small chunks),
    with times that go back (an event stamped before the frame already written)."""
    rng = np.random.default_rng(3)
    batches = [
        (int(t), [(int(c), rng.bytes(int(rng.integers(0, 300)))) for c in rng.integers(0, 3, 4)])
        for t in np.cumsum(rng.integers(-5, 40, 400)) + 10**9
    ]
    files = []
    for name in ("mcap", "batch"):
        path = tmp_path / f"{name}.mcap"
        with open(path, "wb") as f:
            writer = _Writer(f, chunk_size=4096)
            writer.start(profile="p", library="l")
            schema = writer.register_schema("s", "jsonschema", b"{}")
            channels = [writer.register_channel(f"/c{i}", "json", schema) for i in range(3)]
            for t, messages in batches:
                if name == "batch":
                    writer.add_messages(t, [(channels[c], data) for c, data in messages])
                    continue
                for c, data in messages:
                    writer.add_message(channels[c], log_time=t, data=data, publish_time=t)
            writer.finish()
        files.append(path.read_bytes())
    assert files[0] == files[1]
    with open(tmp_path / "batch.mcap", "rb") as f:
        got = [
            (m.log_time, m.data) for _, _, m in make_reader(f).iter_messages(log_time_order=False)
        ]
    assert got == [(t, data) for t, messages in batches for _, data in messages]


def check_frame_at(rec: Recording, ks: range) -> None:
    for k in ks:
        t = k / RATE
        for probe in (t, t + 0.5 / RATE, t + 0.999 / RATE):
            frame = rec.frame_at(probe)
            assert frame is not None and frame.t == t, probe
        if k:
            before = rec.frame_at(t - 1e-6)
            assert before is not None and before.t == (k - 1) / RATE


def test_frame_at_every_frame_across_chunk_boundaries(chunked_path: Path) -> None:
    with Recording(chunked_path) as rec:
        check_frame_at(rec, range(N_FRAMES))


def test_frame_at_in_full_chunks(recording_path: Path) -> None:
    # written at once, so its chunks are full (256 KiB): each call parses one, a sample will do
    with Recording(recording_path) as rec:
        check_frame_at(rec, range(0, N_FRAMES, 23))


def test_frame_at_outside_the_recording(chunked_path: Path) -> None:
    with Recording(chunked_path) as rec:
        assert rec.frame_at(-1e-6) is None
        assert rec.frame_at(-100.0) is None
        last = rec.frame_at(1e6)
        assert last is not None and last.t == (N_FRAMES - 1) / RATE
        assert rec.frame_at(0.0) == make_frame(0)


def test_frames_in_a_window(chunked_path: Path) -> None:
    with Recording(chunked_path) as rec:
        window = list(rec.frames(1.0, 2.0))
        assert [f.t for f in window] == [k / RATE for k in range(50, 100)]
        assert len(list(rec.frames())) == N_FRAMES


def test_events_and_camera(recording_path: Path) -> None:
    with Recording(recording_path) as rec:
        assert [(e.t, e.kind, e.message) for e in rec.events()] == EVENTS
        assert rec.camera_at(1.99) is None
        at = rec.camera_at(2.05)
        assert at is not None
        header, jpeg = at
        assert header == make_camera(2.0)
        assert jpeg == JPEG
        latest = rec.camera_at(100.0)
        assert latest is not None and latest[0].t == 2.1


# --- files that are not recordings -------------------------------------------------------


def test_not_an_mcap_file(tmp_path: Path) -> None:
    for name, content in [
        ("text.mcap", b"hello, this is plain text and not MCAP\n" * 10),
        ("empty.mcap", b""),
        ("short.mcap", b"\x89MC"),
    ]:
        path = tmp_path / name
        path.write_bytes(content)
        assert not is_complete(path)
        with pytest.raises(RecordingError, match=f"{name} is not an MCAP file"):
            Recording(path)
        with pytest.raises(RecordingError, match=name):
            recover(path)
    assert not list(tmp_path.glob("*.recovering"))


def test_mcap_without_hello(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        channel = writer.register_channel("/chatter", "json", 0)
        writer.add_message(channel, log_time=1, data=b"{}", publish_time=1)
        writer.finish()
    with pytest.raises(RecordingError, match=r"foreign\.mcap has no /uuvtwin/hello"):
        Recording(path)


def test_unfinished_file_asks_for_recovery(tmp_path: Path) -> None:
    path = tmp_path / "open.mcap"
    recorder = Recorder(path, START_NS)
    recorder.write_hello(make_hello())
    recorder.write_frame(make_frame(0))
    recorder.flush()
    with pytest.raises(RecordingError, match=r"open\.mcap is unfinished.*recover"):
        Recording(path)
    recorder.close()
    with pytest.raises(RecordingError, match=r"open\.mcap is complete"):
        recover(path)


def test_damaged_chunk(tmp_path: Path, chunked_path: Path) -> None:
    path = tmp_path / "damaged.mcap"
    data = bytearray(chunked_path.read_bytes())
    with open(chunked_path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    last = summary.chunk_indexes[-1]
    middle = last.chunk_start_offset + last.chunk_length // 2
    data[middle : middle + 64] = bytes(64)
    path.write_bytes(bytes(data))
    with Recording(path) as rec:  # the summary and the first chunk are intact
        assert rec.frame_at(1.0) is not None
        with pytest.raises(RecordingError, match=r"damaged\.mcap is damaged"):
            rec.frame_at(1e6)


def test_recover_a_file_cut_anywhere(tmp_path: Path, chunked_path: Path) -> None:
    data = chunked_path.read_bytes()
    with open(chunked_path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunks = summary.chunk_indexes[:4]
    cuts = [c.chunk_start_offset for c in chunks]  # at a record boundary
    cuts += [c.chunk_start_offset + c.chunk_length for c in chunks]  # before its indexes
    cuts += [c.chunk_start_offset + 30 for c in chunks]  # inside a chunk's header
    cuts += list(range(200, len(data), len(data) // 17))  # anywhere
    cuts.append(len(data) - 1)  # in the closing magic: every message is there
    recovered = []
    for cut in sorted(cuts):
        path = tmp_path / f"cut-{cut}.mcap"
        path.write_bytes(data[:cut])
        report = recover(path)
        assert is_complete(path)
        times = [d["t"] for d in by_topic(path, "/uuvtwin/frame")]
        assert times == [k / RATE for k in range(len(times))], cut
        assert report.messages == len(read_all(path))
        recovered.append(len(times))
    assert recovered == sorted(recovered)
    assert recovered[0] == 0 and recovered[-1] == N_FRAMES
    assert len(set(recovered)) > 10


def test_recorder_never_overwrites(recording_path: Path) -> None:
    with pytest.raises(FileExistsError):
        Recorder(recording_path, START_NS)


def test_flush_makes_messages_durable_before_close(tmp_path: Path) -> None:
    path = tmp_path / "flushed.mcap"
    recorder = Recorder(path, START_NS, flush_interval=math.inf)
    recorder.write_hello(make_hello())
    for k in range(10):
        recorder.write_frame(make_frame(k))
    recorder.flush()
    recorder.write_frame(make_frame(10))  # still in the chunk in progress
    topics = []
    with open(path, "rb") as f, pytest.raises(EndOfFile):  # no footer yet
        for _, channel, _ in NonSeekingReader(f).iter_messages(log_time_order=False):
            topics.append(channel.topic)
    assert topics.count("/uuvtwin/frame") == 10
    report = recover(path)  # as if the process died now
    assert report.messages == len(topics)
    assert report.last_log_time == make_frame(9).log_time
    assert is_complete(path)
    with Recording(path) as rec:
        assert rec.recovered
        assert rec.counts["/uuvtwin/frame"] == 10


# --- kill -9 -----------------------------------------------------------------------------

CHILD = """
import sys, time
from pathlib import Path
from uuvtwin.io.protocol import Frame, Hello
from uuvtwin.io.recording import Recorder

path, hello_file, frame_file, rate = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
hello = Hello.model_validate_json(Path(hello_file).read_text())
template = Frame.model_validate_json(Path(frame_file).read_text())
recorder = Recorder(Path(path), hello.start_ns)
recorder.write_hello(hello)
wall0 = time.monotonic()
k = 0
while True:
    t = k / rate
    log_time = hello.start_ns + round(t * 1e9)
    recorder.write_frame(template.model_copy(update={"t": t, "log_time": log_time}))
    print(t, flush=True)
    k += 1
    time.sleep(max(0.0, wall0 + k / rate - time.monotonic()))
"""


def test_sigkill_loses_at_most_one_second(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    (tmp_path / "hello.json").write_text(make_hello().model_dump_json())
    (tmp_path / "frame.json").write_text(make_frame(0).model_dump_json())
    backend = str(Path(uuvtwin.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([backend, os.environ.get("PYTHONPATH", "")])}
    args = [str(path), str(tmp_path / "hello.json"), str(tmp_path / "frame.json"), str(RATE)]
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert child.stdout is not None and child.stderr is not None
    try:
        first = child.stdout.readline()
        assert first, child.stderr.read()
        written = [float(first)]
        started = time.monotonic()
        while time.monotonic() - started < 3.0:
            line = child.stdout.readline()
            assert line, child.stderr.read()
            written.append(float(line))
        child.send_signal(signal.SIGKILL)
        written += [float(line) for line in child.stdout.read().split()]
    finally:
        child.kill()
        child.wait()
    assert child.returncode == -signal.SIGKILL
    assert written[-1] > 2.5

    assert not is_complete(path)
    report = recover(path)
    assert is_complete(path)
    times = [d["t"] for d in by_topic(path, "/uuvtwin/frame")]
    # every frame from the first, in order, up to less than a second before the kill
    assert times == [k / RATE for k in range(len(times))]
    assert written[-1] - times[-1] <= 1.0, (written[-1], times[-1])
    assert report.last_log_time is not None
    assert report.last_log_time >= make_frame(len(times) - 1).log_time
    with Recording(path) as rec:
        assert rec.recovered
        assert rec.hello == make_hello()
        last = rec.frame_at(1e6)
        assert last is not None and last.t == times[-1]
