"""Field logs into readings: every format from files its own writer made, and public samples.

References are independent of the code under test: poses are chosen in NED/FRD, turned into
ROS's ENU/FLU quaternions by scipy's Rotation, written by rosbags' and mcap's writers, and
must come back as chosen; the DataFlash sample is held to pymavlink's own mavlogdump text;
the NMEA sample to pynmea2.
"""

import json
import math
import re
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pynmea2
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.writer import Writer as McapWriter
from mcap_ros2.writer import Writer as Ros2McapWriter
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Bag2Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

from uuvtwin.imports import readers
from uuvtwin.imports.build import import_file
from uuvtwin.imports.csv_table import Mapping
from uuvtwin.imports.detect import detect, detect_bytes
from uuvtwin.imports.report import NothingToShowError, Report, UnreadableLogError
from uuvtwin.io.recording import Recording

SAMPLES = Path(__file__).resolve().parents[2] / "shared" / "samples"
DATA = Path(__file__).resolve().parent / "data"
NMEA_LOG = DATA / "nmea_log.txt"

T0 = 1_700_000_000.0
"""s since the epoch of the generated logs' first message"""
ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
FLU_FRD = np.diag([1.0, -1.0, -1.0])


def poses(n: int = 20) -> list[dict[str, float]]:
    """A vehicle turning and diving, in NED/FRD: the truth the files are written from."""
    out = []
    for k in range(n):
        out.append(
            {
                "t": T0 + 0.1 * k,
                "north": 10.0 + 0.5 * k,
                "east": -4.0 + 0.2 * k,
                "down": 3.0 + 0.05 * k,
                "roll": 0.05 * math.sin(k),
                "pitch": -0.1 + 0.01 * k,
                "heading": (5.9 + 0.1 * k) % (2 * math.pi),  # wraps through north
                "u": 1.2,
                "v": 0.1,
                "w": -0.05,
                "p": 0.01,
                "q": -0.02,
                "r": 0.03,
                "lat": 30.0 + 1e-5 * k,
                "lon": 122.2 - 2e-5 * k,
                "alt": -3.0,
                "pressure": 101325.0 + 1025 * 9.80665 * (3.0 + 0.05 * k),
            }
        )
    return out


def enu_quaternion(pose: dict[str, float]) -> tuple[float, float, float, float]:
    """ROS's body(FLU)-to-world(ENU) quaternion (x, y, z, w) of a NED/FRD attitude."""
    R_ned_frd = Rotation.from_euler("ZYX", [pose["heading"], pose["pitch"], pose["roll"]])
    R_enu_flu = ENU_NED @ R_ned_frd.as_matrix() @ FLU_FRD
    x, y, z, w = Rotation.from_matrix(R_enu_flu).as_quat()
    return float(x), float(y), float(z), float(w)


def angle_error(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


# --- ROS messages, for rosbags' writers -------------------------------------------------


class RosMessages:
    def __init__(self, store: Stores) -> None:
        self.ts = get_typestore(store)
        self.ros1 = store == Stores.ROS1_NOETIC
        if "tf2_msgs/msg/TFMessage" not in self.ts.types:
            # the ROS 1 store has no tf2_msgs: its definition, as ROS 1's tf2_msgs has it
            self.ts.register(
                get_types_from_msg(
                    "geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"
                )
            )
        self.T = self.ts.types

    def header(self, t: float, frame: str) -> Any:
        stamp = self.T["builtin_interfaces/msg/Time"](sec=int(t), nanosec=round(t % 1 * 1e9))
        if self.ros1:
            return self.T["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def vec(self, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    def pose(self, p: dict[str, float]) -> Any:
        x, y, z, w = enu_quaternion(p)
        # ENU position of the NED one: east, north, up
        point = self.T["geometry_msgs/msg/Point"](x=p["east"], y=p["north"], z=-p["down"])
        q = self.T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)
        return self.T["geometry_msgs/msg/Pose"](position=point, orientation=q)

    def odometry(self, p: dict[str, float]) -> Any:
        T = self.T
        cov = np.zeros(36)
        # FLU body velocity of the FRD one
        twist = T["geometry_msgs/msg/Twist"](
            linear=self.vec(p["u"], -p["v"], -p["w"]), angular=self.vec(p["p"], -p["q"], -p["r"])
        )
        return T["nav_msgs/msg/Odometry"](
            header=self.header(p["t"], "odom"),
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=self.pose(p), covariance=cov),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov),
        )

    def imu(self, p: dict[str, float]) -> Any:
        x, y, z, w = enu_quaternion(p)
        z9 = np.zeros(9)
        return self.T["sensor_msgs/msg/Imu"](
            header=self.header(p["t"], "imu_link"),
            orientation=self.T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
            orientation_covariance=z9,
            angular_velocity=self.vec(p["p"], -p["q"], -p["r"]),
            angular_velocity_covariance=z9,
            linear_acceleration=self.vec(0.0, 0.0, 9.8),
            linear_acceleration_covariance=z9,
        )

    def fix(self, p: dict[str, float]) -> Any:
        T = self.T
        return T["sensor_msgs/msg/NavSatFix"](
            header=self.header(p["t"], "gps"),
            status=T["sensor_msgs/msg/NavSatStatus"](status=0, service=1),
            latitude=p["lat"],
            longitude=p["lon"],
            altitude=p["alt"],
            position_covariance=np.zeros(9),
            position_covariance_type=0,
        )

    def pressure(self, p: dict[str, float]) -> Any:
        return self.T["sensor_msgs/msg/FluidPressure"](
            header=self.header(p["t"], "depth"), fluid_pressure=p["pressure"], variance=0.0
        )

    def tf(self, p: dict[str, float]) -> Any:
        T = self.T
        x, y, z, w = enu_quaternion(p)
        transform = T["geometry_msgs/msg/Transform"](
            translation=self.vec(p["east"], p["north"], -p["down"]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        )
        stamped = T["geometry_msgs/msg/TransformStamped"](
            header=self.header(p["t"], "map"), child_frame_id="base_link", transform=transform
        )
        return T["tf2_msgs/msg/TFMessage"](transforms=[stamped])

    def string(self, text: str) -> Any:
        return self.T["std_msgs/msg/String"](data=text)

    def topics(self, p: dict[str, float]) -> list[tuple[str, str, Any]]:
        return [
            ("/odom", "nav_msgs/msg/Odometry", self.odometry(p)),
            ("/imu", "sensor_msgs/msg/Imu", self.imu(p)),
            ("/fix", "sensor_msgs/msg/NavSatFix", self.fix(p)),
            ("/pressure", "sensor_msgs/msg/FluidPressure", self.pressure(p)),
            ("/tf", "tf2_msgs/msg/TFMessage", self.tf(p)),
            ("/chatter", "std_msgs/msg/String", self.string("hello")),
        ]


def write_bag1(path: Path, only_strings: bool = False) -> Path:
    m = RosMessages(Stores.ROS1_NOETIC)
    with Bag1Writer(path) as w:
        conns: dict[str, Any] = {}
        for p in poses():
            for topic, msgtype, msg in m.topics(p):
                if only_strings and msgtype != "std_msgs/msg/String":
                    continue
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, msgtype, typestore=m.ts)
                w.write(conns[topic], round(p["t"] * 1e9), m.ts.serialize_ros1(msg, msgtype))
    return path


def write_bag2(path: Path, storage: StoragePlugin) -> Path:
    m = RosMessages(Stores.ROS2_HUMBLE)
    with Bag2Writer(path, version=9, storage_plugin=storage) as w:
        conns: dict[str, Any] = {}
        for p in poses():
            for topic, msgtype, msg in m.topics(p):
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, msgtype, typestore=m.ts)
                w.write(conns[topic], round(p["t"] * 1e9), m.ts.serialize_cdr(msg, msgtype))
    return path


def write_ros2_mcap(path: Path, chunk_size: int = 1024) -> Path:
    """ROS 2 messages in CDR by mcap-ros2-support's writer (small chunks, for damage)."""
    m = RosMessages(Stores.ROS2_HUMBLE)
    with open(path, "wb") as f:
        w = Ros2McapWriter(f, chunk_size=chunk_size)
        schemas: dict[str, Any] = {}
        for p in poses():
            for topic, msgtype, msg in m.topics(p):
                if msgtype not in schemas:
                    text, _ = m.ts.generate_msgdef(msgtype, ros_version=2)
                    schemas[msgtype] = w.register_msgdef(msgtype.replace("/msg/", "/msg/"), text)
                w.write_message(
                    topic, schemas[msgtype], _as_dict(msg), log_time=round(p["t"] * 1e9)
                )
        w.finish()
    return path


def _as_dict(msg: Any) -> Any:
    if hasattr(msg, "__dataclass_fields__"):
        return {k: _as_dict(getattr(msg, k)) for k in msg.__dataclass_fields__}
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, list):
        return [_as_dict(x) for x in msg]
    return msg


def write_foxglove_mcap(path: Path) -> Path:
    """Foxglove's schemas, JSON-encoded, by mcap's own writer; world frames ENU."""
    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start(profile="", library="test")
        ids = {}
        for name, topic in (
            ("foxglove.PoseInFrame", "/pose"),
            ("foxglove.LocationFix", "/fix"),
            ("foxglove.FrameTransform", "/tf"),
        ):
            schema = w.register_schema(name, "jsonschema", b"{}")
            ids[name] = w.register_channel(topic, "json", schema)
        for p in poses():
            stamp = {"sec": int(p["t"]), "nsec": round(p["t"] % 1 * 1e9)}
            x, y, z, qw = enu_quaternion(p)
            position = {"x": p["east"], "y": p["north"], "z": -p["down"]}
            orientation = {"x": x, "y": y, "z": z, "w": qw}
            messages = {
                "foxglove.PoseInFrame": {
                    "timestamp": stamp,
                    "frame_id": "map",
                    "pose": {"position": position, "orientation": orientation},
                },
                "foxglove.LocationFix": {
                    "timestamp": stamp,
                    "frame_id": "gps",
                    "latitude": p["lat"],
                    "longitude": p["lon"],
                    "altitude": p["alt"],
                },
                "foxglove.FrameTransform": {
                    "timestamp": stamp,
                    "parent_frame_id": "world",
                    "child_frame_id": "vehicle",
                    "translation": position,
                    "rotation": orientation,
                },
            }
            for name, obj in messages.items():
                t = round(p["t"] * 1e9)
                w.add_message(ids[name], log_time=t, data=json.dumps(obj).encode(), publish_time=t)
        w.finish()
    return path


def read_all(path: Path, fmt: str | None = None, **kw: Any) -> tuple[list[Any], Report]:
    fmt = fmt or detect(path)
    report = Report(fmt)
    return list(readers.read(path, fmt, report, **kw)), report


def by_kind(items: list[Any]) -> dict[str, list[Any]]:
    out: dict[str, list[Any]] = {}
    for t, r in items:
        out.setdefault(r.kind, []).append((t, r))
    return out


def assert_pose(values: dict[str, float], p: dict[str, float], position: bool = True) -> None:
    """As written: float64 in the messages, so to rounding."""
    if position:
        for key in ("north", "east", "down"):
            assert values[key] == pytest.approx(p[key], abs=1e-9)
    for key in ("roll", "pitch", "heading"):
        assert angle_error(values[key], p[key]) < 1e-9, key
    assert 0.0 <= values["heading"] < 2 * math.pi


def check_ros_readings(items: list[Any]) -> None:
    truth = poses()
    kinds = by_kind(items)
    assert {k: len(v) for k, v in kinds.items()} == {
        "Odometry": 20,
        "Imu": 20,
        "NavSatFix": 20,
        "FluidPressure": 20,
        "tf": 20,
    }
    for (t, r), p in zip(kinds["Odometry"], truth, strict=True):
        assert t == pytest.approx(p["t"], abs=1e-6)
        assert r.fused and r.sensor == "ins"
        assert_pose(r.values, p)
        for key in ("u", "v", "w", "p", "q", "r"):
            assert r.values[key] == pytest.approx(p[key], abs=1e-12), key
    for (_, r), p in zip(kinds["tf"], truth, strict=True):
        assert_pose(r.values, p)
    for (_, r), p in zip(kinds["Imu"], truth, strict=True):
        assert not r.fused
        assert_pose(r.values, p, position=False)
        assert (r.values["p"], r.values["q"], r.values["r"]) == pytest.approx(
            (p["p"], p["q"], p["r"])
        )
    for (_, r), p in zip(kinds["NavSatFix"], truth, strict=True):
        assert r.values["latitude"] == pytest.approx(math.radians(p["lat"]), abs=1e-15)
        assert r.values["longitude"] == pytest.approx(math.radians(p["lon"]), abs=1e-15)
        assert r.values["height"] == p["alt"]
    for (_, r), p in zip(kinds["FluidPressure"], truth, strict=True):
        assert r.values["pressure"] == p["pressure"]
        assert r.values["depth"] == pytest.approx(p["down"], abs=1e-9)


# --- the frame conventions, by hand -------------------------------------------------------


def test_enu_flu_to_ned_frd_by_hand() -> None:
    from uuvtwin.imports import axes

    # ROS yaw 90 degrees (facing +y, north) is heading 0; yaw 0 (east) is heading 90 degrees
    s = math.sqrt(0.5)
    assert axes.attitude((0.0, 0.0, s, s), False, False) == pytest.approx((0.0, 0.0, 0.0))
    assert axes.attitude((0.0, 0.0, 0.0, 1.0), False, False) == pytest.approx((0, 0, math.pi / 2))
    # nose up in ROS is a negative rotation about +y (left): pitch up in FRD is positive
    q = Rotation.from_euler("y", -0.3).as_quat()
    roll, pitch, _ = axes.attitude(tuple(q), False, False)
    assert (roll, pitch) == pytest.approx((0.0, 0.3))
    assert axes.position(1.0, 2.0, 3.0, False) == (2.0, 1.0, -3.0)
    assert axes.position(1.0, 2.0, 3.0, True) == (1.0, 2.0, 3.0)


# --- ROS bags ------------------------------------------------------------------------------


def test_ros1_bag_from_rosbags_writer(tmp_path: Path) -> None:
    bag = write_bag1(tmp_path / "dive.bag")
    assert detect(bag) == "rosbag1"
    items, report = read_all(bag)
    check_ros_readings(items)
    assert report.kinds["/chatter"].read == 20 and report.kinds["/chatter"].skipped == 20
    assert report.topics["/chatter"] == "std_msgs/String"
    assert report.problem_count == 0


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_ros2_bag_from_rosbags_writer(tmp_path: Path, storage: StoragePlugin) -> None:
    bag = write_bag2(tmp_path / "dive", storage)
    assert detect(bag) == "rosbag2"
    items, report = read_all(bag)
    check_ros_readings(items)
    assert report.problem_count == 0


def test_ros2_storage_file_alone(tmp_path: Path) -> None:
    """An upload is one file: the .db3 without its metadata.yaml reads by its own tables."""
    bag = write_bag2(tmp_path / "dive", StoragePlugin.SQLITE3)
    (db3,) = bag.glob("*.db3")
    assert detect(db3) == "rosbag2"
    items, _ = read_all(db3)
    check_ros_readings(items)


def test_ros2_bag_whose_metadata_disagrees_reads_its_storage(tmp_path: Path) -> None:
    bag = write_bag2(tmp_path / "dive", StoragePlugin.SQLITE3)
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    # metadata that names the topics under other names: no connection matches the storage
    meta.write_text(text.replace("name: /", "name: /renamed/"))
    items, report = read_all(bag)
    check_ros_readings(items)
    assert any("directly" in note for note in report.notes), report.notes


# --- MCAP from other tools -----------------------------------------------------------------


def test_ros2_cdr_mcap_from_mcap_ros2_writer(tmp_path: Path) -> None:
    path = write_ros2_mcap(tmp_path / "dive.mcap")
    assert detect(path) == "mcap"
    items, report = read_all(path)
    check_ros_readings(items)
    assert report.kinds["/chatter"].skipped == 20


def test_foxglove_json_mcap(tmp_path: Path) -> None:
    path = write_foxglove_mcap(tmp_path / "fox.mcap")
    items, report = read_all(path)
    kinds = by_kind(items)
    truth = poses()
    assert len(kinds["PoseInFrame"]) == len(kinds["FrameTransform"]) == 20
    for (t, r), p in zip(kinds["PoseInFrame"], truth, strict=True):
        assert t == pytest.approx(p["t"], abs=1e-6)
        assert_pose(r.values, p)
    for (_, r), p in zip(kinds["FrameTransform"], truth, strict=True):
        assert_pose(r.values, p)
    for (_, r), p in zip(kinds["LocationFix"], truth, strict=True):
        assert r.values["latitude"] == pytest.approx(math.radians(p["lat"]), abs=1e-15)
    assert report.problem_count == 0


def test_our_own_recording_is_not_an_import(tmp_path: Path) -> None:
    out = import_file(write_foxglove_mcap(tmp_path / "fox.mcap"), tmp_path / "rec")
    ours = tmp_path / "rec" / out["recording"]
    assert detect(ours) == "recording"
    with pytest.raises(UnreadableLogError, match="already a recording"):
        import_file(ours, tmp_path / "rec")


# --- MAVLink: .tlog, BlueOS's JSON, raw captures --------------------------------------------


def mavlink_messages() -> list[tuple[float, Any]]:
    """(receive time s, message) of a diving ArduSub, packed by pymavlink's own encoder."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    out: list[tuple[float, Any]] = []
    for k, p in enumerate(poses()):
        ms = 1000 + 100 * k
        out.append((p["t"], mavlink.MAVLink_heartbeat_message(12, 3, 0, 0, 4, 3)))
        yaw = p["heading"] if p["heading"] <= math.pi else p["heading"] - 2 * math.pi
        out.append(
            (
                p["t"] + 0.01,
                mavlink.MAVLink_attitude_message(
                    ms, p["roll"], p["pitch"], yaw, p["p"], p["q"], p["r"]
                ),
            )
        )
        out.append(
            (
                p["t"] + 0.02,
                mavlink.MAVLink_global_position_int_message(
                    ms,
                    round(p["lat"] * 1e7),
                    round(p["lon"] * 1e7),
                    0,
                    round(-p["down"] * 1000),
                    0,
                    0,
                    0,
                    65535,
                ),
            )
        )
    return out


def tlog_records() -> list[bytes]:
    """.tlog records as MAVProxy and QGroundControl write them: a big-endian µs time, then
    the frame."""
    import struct

    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    return [struct.pack(">Q", round(t * 1e6)) + msg.pack(mav) for t, msg in mavlink_messages()]


def write_tlog(path: Path) -> Path:
    path.write_bytes(b"".join(tlog_records()))
    return path


def check_mavlink_readings(items: list[Any], times: bool = True) -> None:
    kinds = by_kind(items)
    assert len(kinds["ATTITUDE"]) == len(kinds["GLOBAL_POSITION_INT"]) == 20
    for (t, r), p in zip(kinds["ATTITUDE"], poses(), strict=True):
        if times:
            assert t == pytest.approx(p["t"] + 0.01, abs=1e-6)
        # float32 on the wire
        for key in ("roll", "pitch", "heading"):
            assert angle_error(r.values[key], p[key]) < 1e-6, key
    for (_, r), p in zip(kinds["GLOBAL_POSITION_INT"], poses(), strict=True):
        # 1e-7 degree integers
        assert math.degrees(r.values["latitude"]) == pytest.approx(p["lat"], abs=1e-7)
        assert math.degrees(r.values["longitude"]) == pytest.approx(p["lon"], abs=1e-7)
        assert r.values["depth"] == pytest.approx(p["down"], abs=1e-3)


def test_tlog_from_pymavlink_encoder(tmp_path: Path) -> None:
    from pymavlink import mavutil

    path = write_tlog(tmp_path / "dive.tlog")
    assert detect(path) == "tlog"
    items, report = read_all(path)
    check_mavlink_readings(items)
    # pymavlink's own .tlog reader as the reference for times and values
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    reference = []
    while (m := log.recv_match(type="ATTITUDE")) is not None:
        reference.append(m)
    ours = by_kind(items)["ATTITUDE"]
    assert len(reference) == len(ours)
    for (t, r), m in zip(ours, reference, strict=True):
        assert t == pytest.approx(m._timestamp, abs=1e-6)
        assert r.values["roll"] == m.roll and r.values["pitch"] == m.pitch
    assert report.kinds["HEARTBEAT"].read == 20
    assert report.problem_count == 0


def test_tlog_with_garbage_and_a_bad_crc_loses_only_those(tmp_path: Path) -> None:
    records = tlog_records()
    clean, _ = read_all(write_tlog(tmp_path / "a.tlog"), "tlog")
    # a flip inside the fourth record's frame (its CRC fails), garbage after the tenth
    data = bytearray(b"".join(records))
    data[sum(map(len, records[:3])) + 8 + 12] ^= 0x10
    cut = sum(map(len, records[:10]))
    data[cut:cut] = b"\xfd\x00garbage\xfe"
    path = tmp_path / "bad.tlog"
    path.write_bytes(bytes(data))
    items, report = read_all(path, "tlog")
    lost = _signature_times(clean) - _signature_times(items)
    assert sum(lost.values()) <= 1  # the record whose CRC fails, if it made a reading
    assert report.checksum_errors == 1
    # located: the damaged frame after its record's time, the garbage where it was put
    where = {w for w, _ in report.problems}
    assert where == {f"byte {sum(map(len, records[:3])) + 8}", f"byte {cut}"}
    assert not _signature_times(items) - _signature_times(clean)


def test_tlog_columns_are_the_readings_across_batches(tmp_path: Path) -> None:
    """The reader's columns (tlog.batches) and its Reading objects (what an import builds
    frames from) are the same readings, over a log of several 256 KiB batches; pymavlink's
    own .tlog loop reads as many messages."""
    import struct

    from pymavlink import mavutil

    from uuvtwin.imports import tlog

    frames = [record[8:] for record in tlog_records()]
    t0 = 1_797_000_000_000_000
    data = b"".join(
        struct.pack(">Q", t0 + i * 5000) + frames[i % len(frames)] for i in range(20_000)
    )
    assert len(data) > 3 * tlog.BATCH
    path = tmp_path / "long.tlog"
    path.write_bytes(data)
    items, report = read_all(path, "tlog")
    columns = []
    for batch in tlog.batches(path, Report("tlog")):
        for times, c in batch:
            for i, (t, offset) in enumerate(zip(times.tolist(), c.offset.tolist(), strict=True)):
                values = {
                    k: float(v[i])
                    for k, v in c.values.items()
                    if k not in c.present or c.present[k][i]
                }
                columns.append((t, c.kind, offset, values))
    columns.sort(key=lambda row: row[2])
    assert [(t, r.kind, r.offset, r.values) for t, r in items] == columns
    assert report.problem_count == 0
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    n = 0
    while log.recv_msg() is not None:
        n += 1
    assert sum(k.read for k in report.kinds.values()) == n == 20_000


def _signature_times(items: list[Any]) -> Counter[tuple[str, float]]:
    return Counter((r.kind, round(t, 6)) for t, r in items)


def write_blueos_mcap(path: Path) -> Path:
    """MAVLink as BlueOS's recorder writes it: mavlink2rest JSON on mavlink/out."""
    with open(path, "wb") as f:
        w = McapWriter(f)
        w.start(profile="", library="blueos-test")
        channel = w.register_channel("mavlink/out", "json", 0)
        for t, msg in mavlink_messages():
            body = {"type": msg.get_type()}
            for name in msg.get_fieldnames():
                body[name] = getattr(msg, name)
            body["type"] = msg.get_type()
            if msg.get_type() == "HEARTBEAT":
                body["mavtype"] = {"type": "MAV_TYPE_SUBMARINE"}
            obj = {"header": {"system_id": 1, "component_id": 1, "sequence": 0}, "message": body}
            ns = round(t * 1e9)
            w.add_message(channel, log_time=ns, data=json.dumps(obj).encode(), publish_time=ns)
        w.finish()
    return path


def test_blueos_mavlink_json_mcap(tmp_path: Path) -> None:
    path = write_blueos_mcap(tmp_path / "blueos.mcap")
    assert detect(path) == "mcap"
    items, report = read_all(path)
    check_mavlink_readings(items, times=False)
    assert report.kinds["mavlink/out"].read == 60


def test_raw_capture_decoded_again(tmp_path: Path) -> None:
    """A live session's recording with its link's raw bytes: decoded again by the link's
    decoder, at the bytes' arrival times."""
    from uuvtwin.core.geodesy import DEFAULT_ORIGIN
    from uuvtwin.imports.build import make_hello
    from uuvtwin.io.recording import Recorder

    lines = [line for line in _nmea_lines() if "$GPRMC" in line or "$GPGGA" in line]
    path = tmp_path / "live.mcap"
    start = round(1693609004.5 * 1e9)
    with Recorder(path, start) as rec:
        rec.write_hello(make_hello("live.mcap", "link", "nmea", DEFAULT_ORIGIN, None, start))
        for k, line in enumerate(lines):
            sentence = line[line.index("$") :] + "\r\n"
            # split across two arrivals: the decoder joins them
            half = len(sentence) // 2
            rec.write_raw(start + k * 10_000_000, sentence[:half].encode())
            rec.write_raw(start + k * 10_000_000 + 5_000_000, sentence[half:].encode())
    assert detect(path) == "raw"
    items, report = read_all(path)
    assert report.kinds["RMC"].decoded == sum("RMC" in x for x in lines)
    assert len(items) == len(lines)
    assert [r.kind for _, r in items] == [("RMC" if "RMC" in x else "GGA") for x in lines]


# --- public samples --------------------------------------------------------------------------


def _sample(*parts: str) -> Path:
    path = SAMPLES.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"shared sample {path} is absent")
    return path


@pytest.mark.parametrize("bag", ["sqlite3-talker", "mcap-talker"])
def test_rosbag2_talker_samples_are_refused_with_their_topics(tmp_path: Path, bag: str) -> None:
    """rosbag2's own test bags: std_msgs/String and rcl_interfaces/Log, nothing to show;
    their metadata.yaml disagrees with their storage (rosbags reads no message through it),
    so the storage is read directly and the refusal lists what is really in it."""
    path = _sample("rosbag2", bag)
    with pytest.raises(NothingToShowError) as refused:
        import_file(path, tmp_path / "rec")
    assert refused.value.found["/topic"] == "std_msgs/String"
    assert refused.value.found["/rosout"] == "rcl_interfaces/Log"
    assert "/topic (std_msgs/String)" in str(refused.value)
    assert "nav_msgs/Odometry" in str(refused.value)
    assert not (tmp_path / "rec").exists() or not list((tmp_path / "rec").iterdir())
    # and the storage was read: its 20 messages counted
    _, report = read_all(path, "rosbag2")
    assert sum(k.read for k in report.kinds.values()) == 20


def _dumped(name: str) -> list[dict[str, float]]:
    """pymavlink's mavlogdump text of test.BIN: the messages of one type, in order."""
    out = []
    pattern = re.compile(rf": {name} \{{(.*)\}}$")
    for line in _sample("pymavlink", "test.BIN.py3.dumped").read_text().splitlines():
        m = pattern.search(line)
        if m:
            fields = dict(kv.split(" : ", 1) for kv in m.group(1).split(", "))
            out.append({k: float(v) for k, v in fields.items() if _number(v)})
    return out


def _number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def test_dataflash_sample_matches_mavlogdump() -> None:
    path = _sample("pymavlink", "test.BIN")
    assert detect(path) == "dataflash"
    items, report = read_all(path)
    kinds = by_kind(items)
    att = _dumped("ATT")
    assert len(kinds["ATT"]) == len(att) == 24
    for (_, r), m in zip(kinds["ATT"], att, strict=True):
        # ATT stores centidegrees: the dump's two decimals are all there is
        assert math.degrees(r.values["roll"]) == pytest.approx(m["Roll"], abs=1e-9)
        assert math.degrees(r.values["pitch"]) == pytest.approx(m["Pitch"], abs=1e-9)
        assert math.degrees(r.values["heading"]) == pytest.approx(m["Yaw"] % 360, abs=1e-9)
    gps = _dumped("GPS")
    assert len(kinds["GPS"]) == len(gps) == 5
    for (_, r), m in zip(kinds["GPS"], gps, strict=True):
        # 1e-7 degree integers in the log
        assert math.degrees(r.values["latitude"]) == pytest.approx(m["Lat"], abs=1e-9)
        assert math.degrees(r.values["longitude"]) == pytest.approx(m["Lng"], abs=1e-9)
        assert r.values["height"] == pytest.approx(m["Alt"], abs=1e-6)
        assert r.valid == (m["Status"] >= 3)
    nkf1 = _dumped("NKF1")
    for (_, r), m in zip(kinds["NKF1"], nkf1, strict=True):
        assert (r.values["north"], r.values["east"], r.values["down"]) == pytest.approx(
            (m["PN"], m["PE"], m["PD"])
        )
    assert len(kinds["POS"]) == 23 and len(kinds["AHR2"]) == 23 and len(kinds["BARO"]) == 8
    assert report.kinds["PARM"].skipped == report.kinds["PARM"].read == 809
    # ArduPlane's CTUN carries no depth: read, not used
    assert report.kinds["CTUN"].decoded == 0 and report.kinds["CTUN"].read == 23
    # UTC from the log's GPS: the first GPS week/ms is 2017-10-29
    assert items[0][0] == pytest.approx(1509241629.94, abs=5.0)


def _nmea_lines() -> list[str]:
    if not NMEA_LOG.exists():
        pytest.skip(f"{NMEA_LOG} (an excerpt of ardusub_log_tools' testing/nmea_log.txt) absent")
    return NMEA_LOG.read_text().splitlines()


def test_nmea_last_line_without_line_end_or_checksum_is_cut_short(tmp_path: Path) -> None:
    """A sentence may lack its checksum or, last in a file, its line end; with neither it
    cannot be told from one cut short by a power loss: skipped and said."""
    rmc = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A"
    assert pynmea2.parse(rmc, check=True).latitude == pytest.approx(48.1173)
    for tail, kept in [(rmc, 2), (rmc[:-3], 1), (rmc[:-3] + "\r\n", 2), (rmc[:30], 1)]:
        path = tmp_path / "cut.nmea"
        path.write_text(rmc + "\r\n" + tail)
        items, report = read_all(path, "nmea")
        assert len(items) == kept, tail
        cut = [what for _, what in report.problems if "cut short" in what]
        assert len(cut) == 2 - kept
        if cut:
            assert report.problems[0][0] == f"byte {len(rmc) + 2}"
            assert report.bytes_skipped == len(tail)


def test_ardusub_nmea_sample_against_pynmea2() -> None:
    """The ArduSub NMEA log (a logger's prefix before each sentence) read by the live NMEA
    decoder: every RMC and GGA as pynmea2 reads it, at the sentence's UTC time."""
    lines = _nmea_lines()
    assert detect(NMEA_LOG) == "nmea"
    items, report = read_all(NMEA_LOG)
    expected = []
    for line in lines:
        if "$" not in line or line.startswith("#"):
            continue
        msg = pynmea2.parse(line[line.index("$") :])
        if msg.sentence_type in ("RMC", "GGA"):
            expected.append(msg)
    got = [(t, r) for t, r in items if r.kind in ("RMC", "GGA")]
    assert len(got) == len(expected) > 50
    for (t, r), msg in zip(got, expected, strict=True):
        assert r.kind == msg.sentence_type
        assert math.degrees(r.values["latitude"]) == pytest.approx(msg.latitude, abs=1e-9)
        assert math.degrees(r.values["longitude"]) == pytest.approx(msg.longitude, abs=1e-9)
        # 2023-09-01 (RMC's date), the sentence's UTC time of day
        tod = msg.timestamp
        seconds = tod.hour * 3600 + tod.minute * 60 + tod.second + tod.microsecond * 1e-6
        assert t == pytest.approx(1693526400.0 + seconds, abs=1e-3)
    assert report.kinds["HDT"].read > 0 and report.kinds["HDT"].decoded == 0
    assert report.problem_count == 0


# --- CSV -------------------------------------------------------------------------------------


def test_csv_with_a_mapping(tmp_path: Path) -> None:
    path = tmp_path / "nav.csv"
    rows = ["time_ms;lat_deg;lon_deg;depth_m;yaw_deg;pitch_deg;roll_deg"]
    for p in poses():
        rows.append(
            f"{p['t'] * 1000:.0f};{p['lat']:.7f};{p['lon']:.7f};{p['down']:.2f};"
            f"{math.degrees(p['heading']):.2f};{math.degrees(p['pitch']):.2f};"
            f"{math.degrees(p['roll']):.2f}"
        )
    rows.insert(5, "1700000000350;not-a-number;122.2;3.0;10;0;0")
    path.write_text("\n".join(rows) + "\n")
    assert detect(path) == "csv"
    mapping = Mapping(
        time="time_ms",
        time_unit="ms",
        columns={
            "latitude": "lat_deg",
            "longitude": "lon_deg",
            "depth": "depth_m",
            "heading": "yaw_deg",
            "pitch": "pitch_deg",
            "roll": "roll_deg",
        },
    )
    items, report = read_all(path, mapping=mapping)
    assert len(items) == 21
    assert report.problems == [("line 6", "latitude column: 'not-a-number' is not a number")]
    good = [(t, r) for t, r in items if "latitude" in r.values]
    for (t, r), p in zip(good, poses(), strict=True):
        assert t == pytest.approx(p["t"], abs=1e-3)
        assert math.degrees(r.values["latitude"]) == pytest.approx(p["lat"], abs=1e-7)
        assert r.values["depth"] == pytest.approx(p["down"], abs=0.005)
        assert angle_error(r.values["heading"], p["heading"]) < math.radians(0.005)


def test_csv_without_a_mapping_says_what_it_needs(tmp_path: Path) -> None:
    path = tmp_path / "x.csv"
    path.write_text("a,b\n1,2\n3,4\n")
    with pytest.raises(UnreadableLogError, match=r"needs a mapping .*\['a', 'b'\]"):
        read_all(path, "csv")


# --- detection -----------------------------------------------------------------------------


def test_detection_is_by_content_not_name(tmp_path: Path) -> None:
    bag = write_bag1(tmp_path / "dive.bag")
    disguised = tmp_path / "dive.csv"
    disguised.write_bytes(bag.read_bytes())
    assert detect(disguised) == "rosbag1"
    assert detect_bytes(b"2023-09-01 15:56:44.626 | DEBUG | x - $GPHDT,,*4F\n" * 5) == "nmea"
    wl = b'{"type": "velocity", "vx": 0.1, "vy": 0.0, "vz": 0.0}\n' * 3
    assert detect_bytes(wl) == "wl-dvl"
    assert detect_bytes(b"") is None
    with pytest.raises(UnreadableLogError, match="--format"):
        (tmp_path / "junk").write_bytes(bytes(range(256)) * 4)
        detect(tmp_path / "junk")


def test_a_bag_of_strings_is_refused_with_its_topics(tmp_path: Path) -> None:
    bag = write_bag1(tmp_path / "talk.bag", only_strings=True)
    with pytest.raises(NothingToShowError, match=r"/chatter \(std_msgs/String\)"):
        import_file(bag, tmp_path / "rec")


# --- the recording ---------------------------------------------------------------------------


def test_import_makes_a_replayable_recording(tmp_path: Path) -> None:
    from uuvtwin.session.replay import ReplaySource

    src = write_ros2_mcap(tmp_path / "dive.mcap")
    out = import_file(src, tmp_path / "rec")
    assert out["format"] == "mcap"
    assert out["messages"]["by_kind"]["/odom"] == {"read": 20, "decoded": 20, "skipped": 0}
    assert out["time"]["duration"] == pytest.approx(1.9, abs=1e-6)
    replay = ReplaySource(tmp_path / "rec" / out["recording"])
    try:
        assert replay.duration == pytest.approx(1.9, abs=0.11)
        frame = replay.seek(1.05)
        assert frame is not None
        # the frame at 1.0 s holds the odometry of 1.0 s: the eleventh pose
        p = poses()[10]
        assert frame["estimate"]["position"][2] == pytest.approx(p["down"], abs=1e-9)
        assert angle_error(frame["estimate"]["attitude"][2], p["heading"]) < 1e-9
    finally:
        replay.close()
    with Recording(tmp_path / "rec" / out["recording"]) as rec:
        assert rec.hello.start_ns == round(T0 * 1e9)
    # the original is inside
    from mcap.reader import make_reader

    with open(tmp_path / "rec" / out["recording"], "rb") as f:
        (attachment,) = list(make_reader(f).iter_attachments())
    assert attachment.data == src.read_bytes()


# --- damaged files ---------------------------------------------------------------------------

_DAMAGE = settings(
    max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _damaged_reads(path: Path, fmt: str) -> tuple[list[Any], Report]:
    """Never raises anything but UnreadableLogError on a damaged file."""
    try:
        return read_all(path, fmt)
    except UnreadableLogError as refused:
        return [], Report(f"refused: {refused}")


def _signature(items: list[Any]) -> Counter[tuple[Any, ...]]:
    """A reading by where it is (its byte offset, else its time) and what it says: a
    truncated log may lose the messages that set its clock (DataFlash's GPS)."""
    return Counter(
        (
            r.kind,
            r.offset if r.offset is not None else round(t, 6),
            tuple(sorted((k, round(v, 9)) for k, v in r.values.items())),
        )
        for t, r in items
    )


class Clean(dict[str, tuple[bytes, list[Any]]]):
    def __repr__(self) -> str:  # hypothesis prints its arguments on failure
        return f"Clean({sorted(self)})"


@pytest.fixture(scope="module")
def clean_files(tmp_path_factory: pytest.TempPathFactory) -> Clean:
    folder = tmp_path_factory.mktemp("clean")
    files = {
        "mcap": write_ros2_mcap(folder / "a.mcap").read_bytes(),
        "rosbag1": write_bag1(folder / "a.bag").read_bytes(),
        "tlog": write_tlog(folder / "a.tlog").read_bytes(),
    }
    if NMEA_LOG.exists():
        files["nmea"] = NMEA_LOG.read_bytes()
    if (SAMPLES / "pymavlink" / "test.BIN").exists():
        files["dataflash"] = (SAMPLES / "pymavlink" / "test.BIN").read_bytes()
    out = Clean()
    for fmt, data in files.items():
        path = folder / f"clean-{fmt}"
        path.write_bytes(data)
        out[fmt] = (data, read_all(path, fmt)[0])
    return out


FORMATS = ["mcap", "rosbag1", "tlog", "nmea", "dataflash"]


def _clean(clean_files: dict[str, Any], fmt: str) -> tuple[bytes, list[Any]]:
    if fmt not in clean_files:
        pytest.skip(f"no {fmt} sample here")
    return clean_files[fmt]


@pytest.mark.parametrize("fmt", FORMATS)
@_DAMAGE
@given(cut=st.floats(0.0, 1.0))
def test_truncated_keeps_what_was_read(
    tmp_path: Path, clean_files: dict[str, Any], fmt: str, cut: float
) -> None:
    data, clean = _clean(clean_files, fmt)
    path = tmp_path / f"cut-{fmt}"
    path.write_bytes(data[: int(len(data) * cut)])
    items, _ = _damaged_reads(path, fmt)
    # what was read is the clean file's, and nothing else
    assert not _signature(items) - _signature(clean)
    if fmt in ("nmea", "dataflash", "tlog"):
        # every message that ends well before the cut is there (a message is < 600 bytes)
        kept = {(r.kind, r.offset) for _, r in items}
        end = len(data) * cut - 600
        assert all((r.kind, r.offset) in kept for _, r in clean if r.offset < end)


def test_an_opcode_flipped_to_data_ends_does_not_end_the_scan(tmp_path: Path) -> None:
    """A message index's opcode (0x07) with bit 3 flipped is DataEnd's (0x0F): the scan went
    on past it, not stopped there with 1 reading of 100 and no problem said (hypothesis found
    it). So is a footer's (0x02) anywhere but before the closing magic."""
    from mcap.reader import make_reader

    raw = write_ros2_mcap(tmp_path / "a.mcap").read_bytes()
    clean, _ = read_all(tmp_path / "a.mcap", "mcap")
    with open(tmp_path / "a.mcap", "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and len(summary.chunk_indexes) > 3
    index = min(summary.chunk_indexes[0].message_index_offsets.values())
    for opcode in (0x0F, 0x02):
        assert raw[index] == 0x07
        damaged = bytearray(raw)
        damaged[index] = opcode
        path = tmp_path / f"flip-{opcode}.mcap"
        path.write_bytes(bytes(damaged))
        items, report = read_all(path, "mcap")
        assert _signature(items) == _signature(clean)
        assert [where for where, _ in report.problems] == [f"byte {index}"]


@pytest.mark.parametrize("fmt", FORMATS)
@_DAMAGE
@given(data=st.data())
def test_bit_flips_and_garbage_never_crash(
    tmp_path: Path, clean_files: dict[str, Any], fmt: str, data: st.DataObject
) -> None:
    raw, clean = _clean(clean_files, fmt)
    damaged = bytearray(raw)
    flips = data.draw(st.integers(1, 4))
    for _ in range(flips):
        i = data.draw(st.integers(0, len(damaged) - 1))
        damaged[i] ^= 1 << data.draw(st.integers(0, 7))
    at = data.draw(st.integers(0, len(damaged)))
    garbage = data.draw(st.binary(min_size=0, max_size=200))
    damaged[at:at] = garbage
    path = tmp_path / f"bad-{fmt}"
    path.write_bytes(bytes(damaged))
    items, report = _damaged_reads(path, fmt)
    if fmt == "nmea":
        # at most two sentences per flip and one for the garbage are lost
        assert len(items) >= len(clean) - 9
    if fmt == "mcap":
        # a flip or the garbage spoils at most the chunk it is in: 24 chunks of at most 6
        # readings; the scan picks up at the next chunk whose CRC holds. More is lost only
        # where both copies of a definition (its chunk's, the summary's) are hit: each such
        # topic's 20 messages, each reported
        undefined = {
            what.split(" on channel ")[-1].split(",")[0]
            for _, what in report.problems
            if "no record defines" in what or "is unreadable" in what
        }
        assert len(items) >= len(clean) - 5 * 6 - 20 * len(undefined)
        assert not _signature(items) - _signature(clean)  # CRCs: nothing read wrong
        assert report.problem_count > 0 or len(items) == len(clean)
    if fmt == "tlog":
        # a flip of a length byte misframes at most a 255-byte payload's worth of records
        # (< 8 of these) before the walk finds a plausible time again; CRCs: nothing wrong
        assert len(items) >= len(clean) - 8 * (flips + 1)

        def said(items: list[Any]) -> Counter[tuple[Any, ...]]:
            # by what it says only: the inserted garbage moves the offsets after it
            return Counter((r.kind, tuple(sorted(r.values.items()))) for _, r in items)

        assert not said(items) - said(clean)
    assert all(math.isfinite(t) for t, _ in items)
