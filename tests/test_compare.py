"""``uuvtwin compare A B`` against closed forms: a run compared with itself moved by a known
offset, and with itself started a known time later (apart by speed × delay by time, not at
all by distance to the dock)."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from test_recording import START_NS, make_frame, make_hello
from uuvtwin.core.geodesy import Origin, geodetic_to_ned, ned_to_geodetic
from uuvtwin.imports.compare import compare
from uuvtwin.io.protocol import Origin as OriginMessage
from uuvtwin.io.protocol import Pose
from uuvtwin.io.recording import Recorder

RATE = 10.0
SPEED = 1.5
"""m/s over ground"""
SINK = 0.05
"""m/s down"""
DURATION = 20.0
HEADING = 3.1
"""rad: near ±180°, where a heading difference wraps"""
START = np.array([-10.0, 20.0, 5.0])
U = np.array([math.cos(HEADING), math.sin(HEADING), 0.0])
VELOCITY = SPEED * U + np.array([0.0, 0.0, SINK])
DOCK = START + VELOCITY * (DURATION + 5.0)
ORIGIN = Origin(math.radians(43.1), math.radians(5.9), 0.0)


def write(
    path: Path,
    delay: float = 0.0,
    shift: tuple[float, float, float] = (0.0, 0.0, 0.0),
    turn: float = 0.0,
    origin: Origin = ORIGIN,
    attitude_only: bool = False,
) -> Path:
    """The run: still for ``delay`` s, then A's straight line, moved by ``shift`` (NED, m)
    and turned by ``turn`` (rad); frames in the NED of ``origin``, latitude/longitude
    always of A's origin's frame (the earth is one). ``attitude_only``: frames of a vehicle
    that knows its attitude and depth only (no pose, no latitude/longitude)."""
    hello = make_hello().model_copy(
        update={
            "frame_rate": RATE,
            "origin": OriginMessage(latitude=origin.lat, longitude=origin.lon, height=0.0),
        }
    )
    with Recorder(path, START_NS) as rec:
        rec.write_hello(hello)
        for k in range(round((DURATION + delay) * RATE) + 1):
            t = k / RATE
            p = START + VELOCITY * max(0.0, t - delay) + np.array(shift)
            lat, lon, _ = ned_to_geodetic(ORIGIN, p[0], p[1], 0.0)
            # the frame's own NED in its origin's frame: what the latitude/longitude say
            n, e, _ = geodetic_to_ned(origin, lat, lon, 0.0)
            heading = math.remainder(HEADING + turn, math.tau)
            pose = Pose(position=(n, e, float(p[2])), attitude=(0.0, 0.0, heading))
            frame = make_frame(k).model_copy(
                update={
                    "t": t,
                    "log_time": START_NS + round(t * 1e9),
                    "truth": pose,
                    "estimate": pose,
                    "latitude": lat,
                    "longitude": lon,
                    "depth": float(p[2]),
                    "distance_to_dock": float(np.linalg.norm(DOCK - (p - np.array(shift)))),
                }
            )
            if attitude_only:
                frame = frame.model_copy(
                    update={
                        "truth": None,
                        "estimate": None,
                        "latitude": None,
                        "longitude": None,
                        "attitude": (0.0, 0.0, heading),
                    }
                )
            rec.write_frame(frame)
    return path


def test_an_offset_run_differs_by_its_offset(tmp_path: Path) -> None:
    a = write(tmp_path / "a.mcap")
    # B in a frame of its own origin, 1 km away: compared on the earth
    other = Origin(ORIGIN.lat + 1e-4, ORIGIN.lon - 1e-4, 0.0)
    b = write(tmp_path / "b.mcap", shift=(2.0, -1.0, 0.5), turn=math.radians(5.0), origin=other)
    result = compare(a, b, "time")
    assert result["matched"] == result["of"] == round(DURATION * RATE) + 1
    s = result["summary"]
    for q, expected in (("north", 2.0), ("east", -1.0), ("depth", 0.5), ("heading", 5.0)):
        assert s[q]["mean"] == pytest.approx(expected, abs=1e-6), q
        assert s[q]["max_abs"] == pytest.approx(abs(expected), abs=1e-6), q
    assert s["horizontal"]["rms"] == pytest.approx(math.sqrt(5.0), abs=1e-6)
    assert result["notes"] == []


def test_a_late_run_is_apart_by_time_and_together_by_distance(tmp_path: Path) -> None:
    a = write(tmp_path / "a.mcap")
    delay = 3.0
    b = write(tmp_path / "late.mcap", delay=delay)
    by_time = compare(a, b, "time")
    s = by_time["series"]
    moving = s["x"] >= delay
    # B at t is where A was at t - delay: behind by speed × delay, above by sink × delay
    assert s["horizontal"][moving] == pytest.approx(SPEED * delay, abs=1e-6)
    assert s["depth"][moving] == pytest.approx(-SINK * delay, abs=1e-6)
    early = s["x"] <= delay
    assert s["horizontal"][early] == pytest.approx(SPEED * s["x"][early], abs=1e-6)
    assert by_time["summary"]["horizontal"]["max_abs"] == pytest.approx(SPEED * delay, abs=1e-6)
    # shifted back by the delay they are one run
    shifted = compare(a, b, "time", offset=delay)
    assert shifted["summary"]["horizontal"]["max_abs"] == pytest.approx(0.0, abs=1e-6)
    by_distance = compare(a, b, "distance")
    assert by_distance["matched"] == round(DURATION * RATE) + 1
    for q in ("horizontal", "depth", "heading"):
        assert by_distance["summary"][q]["max_abs"] == pytest.approx(0.0, abs=1e-6), q


def compare_command(*args: str) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "uuvtwin.cli", "compare", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


def test_the_command_prints_and_plots(tmp_path: Path) -> None:
    (tmp_path / "recordings").mkdir()
    write(tmp_path / "recordings" / "a.mcap")
    write(tmp_path / "b.mcap", shift=(0.0, 0.0, 1.0))
    png = tmp_path / "diff.png"
    b = str(tmp_path / "b.mcap")
    done = compare_command(
        "a.mcap", b, "--data", str(tmp_path), "--by", "distance", "--plot", str(png)
    )
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert out["by"] == "distance" and "series" not in out
    assert out["summary"]["depth"]["mean"] == pytest.approx(1.0, abs=1e-6)
    image = imread(png)
    assert image.shape[:2] == (700, 900)  # 9 × 7 in at 100 dpi
    assert np.std(image[..., :3]) > 0.05  # drawn, not blank
    missing = compare_command("nope.mcap", "a.mcap", "--data", str(tmp_path))
    assert missing.returncode == 2 and "no recording nope.mcap" in missing.stdout


def test_the_api_compares_what_the_tokens_open(tmp_path: Path) -> None:
    from live_server import Server

    (tmp_path / "recordings").mkdir()
    write(tmp_path / "recordings" / "a.mcap")
    write(tmp_path / "recordings" / "late.mcap", delay=3.0)
    write(tmp_path / "recordings" / "rov.mcap", shift=(0.0, 0.0, 0.4), attitude_only=True)
    # files the operator put in the folder are public: no token needed
    server = Server(tmp_path, "--no-demo")
    try:
        body = {"a": {"name": "a.mcap"}, "b": {"name": "late.mcap"}, "by": "distance"}
        status, out = server.request("POST", "/api/compare", body)
        assert status == 200, out
        assert out["summary"]["horizontal"]["max_abs"] == pytest.approx(0.0, abs=1e-6)
        assert len(out["series"]["x"]) == out["matched"] == round(DURATION * RATE) + 1
        status, out = server.request("POST", "/api/compare", {**body, "by": "time"})
        assert out["summary"]["horizontal"]["max_abs"] == pytest.approx(SPEED * 3.0, abs=1e-6)
        # a log without positions: its unknown differences come as nulls
        rov = {**body, "b": {"name": "rov.mcap"}, "by": "time"}
        status, out = server.request("POST", "/api/compare", rov)
        assert status == 200, out
        assert out["summary"]["depth"]["mean"] == pytest.approx(0.4, abs=1e-9)
        assert out["summary"]["horizontal"]["mean"] is None
        assert set(out["series"]["horizontal"]) == {None}
        status, out = server.request("POST", "/api/compare", {**body, "b": {"name": "no.mcap"}})
        assert status == 404 and "no.mcap" in out["detail"]
    finally:
        server.stop()


def test_a_log_without_positions_compares_its_depth_and_heading(tmp_path: Path) -> None:
    """A ROV that knows its attitude and depth only, 0.4 m deeper and turned 7°: depth and
    heading differ by that, position is unknown and said to be."""
    a = write(tmp_path / "a.mcap")
    b = write(
        tmp_path / "b.mcap", shift=(0.0, 0.0, 0.4), turn=math.radians(7.0), attitude_only=True
    )
    result = compare(a, b, "time")
    s = result["summary"]
    assert result["matched"] == result["of"] == round(DURATION * RATE) + 1
    assert s["depth"]["mean"] == pytest.approx(0.4, abs=1e-9)
    assert s["depth"]["max_abs"] == pytest.approx(0.4, abs=1e-9)
    assert s["heading"]["mean"] == pytest.approx(7.0, abs=1e-9)
    for q in ("horizontal", "north", "east"):
        assert s[q]["mean"] is None, q
    assert any("no position in b.mcap" in n for n in result["notes"])
    assert not np.isfinite(result["series"]["horizontal"]).any()
