"""``uuvtwin view``: a real viser server on loopback, read by a real WebSocket client speaking
viser's own protocol (zstd-compressed msgpack windows), which checks the scene it is sent
against the campaign's traces and clicks a run as the browser would."""

import asyncio
import json
import signal
import subprocess
import sys
import urllib.request
from pathlib import Path

import msgspec
import numpy as np
import pytest
import viser
import websockets
import zstandard

from live_server import free_port, interruptible
from uuvtwin.campaign.batch import fly_batch
from uuvtwin.campaign.plan import Plan, parse_grid
from uuvtwin.campaign.results import Parts, write_results
from uuvtwin.cli import main
from uuvtwin.core.scenarios.presets import apply_overrides, preset
from uuvtwin.view import load, open_view
from uuvtwin.view.scene import DOCKED, FAILED, MODE_COLOURS, enu

SHORT = [
    "initial.position=[962,962,25]",
    "mission.final_leg=25",
    "environment.dock.funnel_radius=1.5",
    "duration=60",
]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Path:
    """Two runs on navigation with 1 Hz traces: a success radius of 1 m docks, one of 1 cm
    does not."""
    out = tmp_path_factory.mktemp("view")
    scenario = apply_overrides(preset("docking"), SHORT).model_dump(mode="json")
    plan = Plan(scenario, runs=1, grid=parse_grid(["mission.funnel_radius=1,0.01"]))
    parts = Parts(out)
    parts.write(fly_batch(plan.scenario, plan.all_runs(), trace_period=1.0))
    (out / "plan.json").write_text(json.dumps(plan.to_json()))
    write_results(out, plan, parts)
    return out


def decode(raw: bytes) -> tuple[list[dict], list[bytes]]:
    """One window of viser's messages and its binary buffers (8-byte aligned after it)."""
    size, compressed = int.from_bytes(raw[0:8], "little"), int.from_bytes(raw[8:16], "little")
    inner = msgspec.msgpack.decode(
        zstandard.ZstdDecompressor().decompress(raw[16 : 16 + compressed], max_output_size=size)
    )
    buffers, offset = [], 16 + compressed
    for length in inner["binaryBufferLengths"]:
        offset += -offset % 8
        buffers.append(raw[offset : offset + length])
        offset += length
    return inner["messages"], buffers


async def client(port: int, click: str) -> list[dict]:
    """Connect as the browser does, take the scene, report a camera, click ``click``."""
    camera = {
        "type": "ViewerCameraMessage",
        "wxyz": [1, 0, 0, 0],
        "position": [0, 0, 10],
        "fov": 1.0,
        "near": 0.01,
        "far": 1e4,
        "image_height": 480,
        "image_width": 640,
        "look_at": [0, 0, 0],
        "up_direction": [0, 0, 1],
    }
    clicked = {
        "type": "SceneNodeClickMessage",
        "name": click,
        "instance_index": None,
        "ray_origin": [0, 0, 0],
        "ray_direction": [1, 0, 0],
        "screen_pos": [0.5, 0.5],
        "modifier": None,
    }
    messages: list[dict] = []
    protocol = websockets.Subprotocol(f"viser-v{viser.__version__}")
    async with websockets.connect(f"ws://127.0.0.1:{port}", subprotocols=[protocol]) as ws:
        stage = 0
        while stage < 3:
            try:
                raw = await asyncio.wait_for(ws.recv(), 2.0)
            except TimeoutError:
                stage += 1
                if stage == 1:
                    await ws.send(msgspec.msgpack.encode(camera))  # now a connected client
                elif stage == 2:
                    await ws.send(msgspec.msgpack.encode(clicked))
                continue
            window, buffers = decode(raw)
            for m in window:
                for key, value in m.get("props", {}).items():
                    if isinstance(value, dict) and "__binary_index" in value:
                        m["props"][key] = np.frombuffer(
                            buffers[value["__binary_index"]], dtype=value["dtype"]
                        )
                messages.append(m)
    return messages


def test_the_scene_a_browser_gets(campaign):
    tracks, dock = load(campaign)
    port = free_port()
    view = open_view(tracks, dock, port=port)
    try:
        page = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10).read()
        assert b"<html" in page.lower()
        messages = asyncio.run(client(port, "/runs/seed-2/end"))
    finally:
        view.server.stop()
    nodes = {m["name"]: m for m in messages if "name" in m and "props" in m}
    at = {m["name"]: m["position"] for m in messages if m["type"] == "SetPositionMessage"}

    # the runs: each path as line segments from its trace, coloured by its outcome
    rows = {t.label: t for t in tracks}
    assert rows["seed 1"].docked is True and rows["seed 2"].docked is False
    for label, rgb in (("seed 1", DOCKED), ("seed 2", FAILED)):
        name = label.replace(" ", "-")
        with np.load(campaign / "traces" / f"{name}.npz") as trace:
            points = enu(trace["eta"][:, 0:3])
        segments = nodes[f"/runs/{name}/path"]["props"]["points"].reshape(-1, 2, 3)
        assert np.allclose(segments[:, 0], points[:-1], atol=1e-3)
        assert np.allclose(segments[:, 1], points[1:], atol=1e-3)
        colours = nodes[f"/runs/{name}/path"]["props"]["colors"].reshape(-1, 3)
        assert (colours == rgb).all()
        assert np.allclose(at[f"/runs/{name}/end"], points[-1])
        # the hand-overs II -> III -> IV, where the trace's mode changed, in the mode's colour
        with np.load(campaign / "traces" / f"{name}.npz") as trace:
            changed = np.flatnonzero(np.diff(trace["mode"]) != 0) + 1
            new_modes = trace["mode"][changed].astype(int)
        changed, new_modes = changed[new_modes > 0], new_modes[new_modes > 0]
        cloud = nodes[f"/runs/{name}/handovers"]["props"]
        assert list(new_modes[:3]) == [2, 3, 4]  # and maybe back to III as the light is lost
        assert np.allclose(cloud["points"].reshape(-1, 3), points[changed], atol=1e-3)
        assert (cloud["colors"].reshape(-1, 3) == [MODE_COLOURS[m] for m in new_modes]).all()

    # the dock, its funnel at the mouth and the hand-over spheres around the entry
    entry = enu(np.array(preset("docking").mission.dock_position))
    radii = sorted(nodes[f"/handover/{n}"]["props"]["radius"] for n in ("II", "III", "IV"))
    assert radii == [30.0, 50.0, 1000.0]
    assert np.allclose(at["/handover/II"], entry)
    vertices = nodes["/dock/funnel"]["props"]["vertices"].reshape(-1, 3)
    mouth = vertices[: len(vertices) // 2]
    assert np.allclose(np.linalg.norm(mouth - entry, axis=1), 1.5, atol=1e-4)  # the funnel

    # the click on seed 2's marker showed its summary in the panel
    assert view.selected == "seed 2"
    shown = [m["updates"]["_markdown"] for m in messages if m["type"] == "GuiUpdateMessage"]
    assert "| run | seed 2 |" in shown[-1]
    assert f"| outcome | {rows['seed 2'].summary['outcome']} |" in shown[-1]


def test_a_trace_from_simulate_and_bad_paths(tmp_path, capsys):
    assert main(["simulate", "--duration", "5", "--trace", str(tmp_path / "t.npz")]) == 0
    tracks, dock = load(tmp_path / "t.npz")
    assert dock is not None and len(tracks) == 1 and len(tracks[0].points) == 6  # 1 Hz, 0-5 s
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="not a campaign's folder"):
        load(tmp_path / "empty")
    with pytest.raises(ValueError, match="not a campaign's folder, a recording"):
        load(tmp_path / "t.txt")


def test_uuvtwin_view_serves_until_interrupted(campaign):
    port = free_port()
    args = [sys.executable, "-m", "uuvtwin.cli", "view", str(campaign), "--port", str(port)]
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, text=True, preexec_fn=interruptible)
    try:
        line = proc.stderr.readline()  # once the scene is drawn (or the error)
        assert f"2 runs at http://127.0.0.1:{port}" in line, line + proc.stderr.read()
        page = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10).read()
        assert b"<html" in page.lower()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    finally:
        proc.kill()
        proc.wait()


def test_a_recording_is_drawn_from_its_frames_and_its_dock(tmp_path):
    from test_recording import RATE, START_NS, make_frame, make_hello
    from uuvtwin.io.protocol import Event
    from uuvtwin.io.recording import Recorder

    path = tmp_path / "s1.mcap"
    with Recorder(path, START_NS) as recorder:
        recorder.write_hello(make_hello())
        frames = [make_frame(k) for k in range(round(5.5 * RATE) + 1)]  # 0-5.5 s
        for frame in frames:
            recorder.write_frame(frame)
        summary = {"docked": True, "outcome": "docked", "time_to_dock_s": 5.0}
        recorder.write_event(
            Event(t=5.0, log_time=START_NS + 5 * 10**9, kind="docked", message="", data=summary)
        )
    (track,), dock = load(path)
    expected = [f.truth.position for f in frames if abs(f.t - round(f.t)) < 1e-9]
    expected.append(frames[-1].truth.position)  # and where it ended
    assert np.allclose(track.points, expected) and len(expected) == 7
    assert track.docked is True and track.summary["time_to_dock_s"] == 5.0
    hello = make_hello()
    assert np.allclose(dock.entry, hello.dock.pose.position)
    assert dock.heading == hello.dock.pose.attitude[2] and dock.handovers == hello.mode_distances
