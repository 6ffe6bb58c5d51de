"""Commands in (issue 12): an external controller flies a session over the WebSocket, TCP and
UDP, in lockstep and free-running, with its failsafes; bad commands are refused unharmed."""

import contextlib
import json
import math
import os
import random
import select
import signal
import socket
import subprocess
import sys
import threading
import time
import tty
from pathlib import Path
from typing import Any

import orjson
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from live_server import Server
from uuvtwin.client import Controller
from uuvtwin.io.recording import Recording, is_complete

sys.path.insert(0, str(Path(__file__).parents[1] / "examples"))
import controller as example

EXAMPLE = Path(__file__).parents[1] / "examples" / "controller.py"
FUNNEL = 0.5
"""m, the docking preset's funnel: success is entering within it."""
FIN_MAX = math.radians(20)


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Any:
    s = Server(tmp_path_factory.mktemp("control"))
    yield s
    s.stop()


def external(server: Server, **control: Any) -> tuple[str, str, dict[str, Any]]:
    """A docking session flown from outside: its id, owner token and creation answer."""
    overrides = control.pop("overrides", {})
    seed = control.pop("seed", 1)
    body = server.create(seed=seed, overrides=overrides, control={"source": "external", **control})
    return body["session"]["id"], body["owner_token"], body


def control_url(server: Server, id: str) -> str:
    return f"{server.ws}/api/sessions/{id}/control"


def info(server: Server, id: str, token: str) -> dict[str, Any]:
    return dict(server.get(f"/api/sessions/{id}", token=token))


def delete(server: Server, id: str, token: str) -> None:
    status, _ = server.request("DELETE", f"/api/sessions/{id}?recordings=keep", token=token)
    assert status == 204


def wait_for(what: Any, timeout: float = 60.0) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if value := what():
            return value
        time.sleep(0.02)
    raise AssertionError(f"not within {timeout} s")


def frames(server: Server, name: str) -> list[dict[str, Any]]:
    """The recorded frames without their wall-clock stamps (once the writer has closed the
    file: a run that just finished closes its recording a moment later)."""
    path = server.data / "recordings" / name
    wait_for(lambda: is_complete(path))
    out = []
    with Recording(path) as rec:
        for data in rec.frame_data():
            frame = orjson.loads(data)
            frame.pop("log_time")
            frame.pop("wall_time")
            out.append(frame)
    return out


class Watch:
    """A browser's stream of the session at 20 frames a second, counted in a thread."""

    def __init__(self, server: Server, id: str, token: str) -> None:
        self.ws = connect(f"{server.ws}/api/sessions/{id}/stream?rate=20")
        self.ws.send(json.dumps({"type": "auth", "token": token}))
        self.frames = 0
        self.first: float | None = None
        self.last = 0.0
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        with contextlib.suppress(ConnectionClosed):
            for message in self.ws:
                if isinstance(message, str) and message.startswith('{"type":"frame"'):
                    self.last = time.monotonic()
                    self.first = self.first or self.last
                    self.frames += 1

    def stop(self) -> None:
        self.ws.close()
        self.thread.join()

    def rate(self) -> float:
        assert self.first is not None
        return self.frames / max(1e-9, self.last - self.first)


# --- docking ---------------------------------------------------------------------------


@pytest.mark.parametrize("transport, seed, binary", [("websocket", 7, False), ("tcp", 11, True)])
def test_example_docks_in_lockstep(server: Server, transport: str, seed: int, binary: bool) -> None:
    """The example's own PIDs dock from the published sensors on seeds it was not tuned
    for (it was tuned on seed 1), within the funnel, over both transports, in JSON and in
    binary frames."""
    listen = ["tcp://127.0.0.1:0"] if transport == "tcp" else []
    id, token, body = external(server, seed=seed, listen=listen)
    url = control_url(server, id)
    if transport == "tcp":
        (url,) = body["session"]["controller"]["listening"]
        assert url.startswith("tcp://127.0.0.1:")
    watched = Watch(server, id, token)
    result = example.fly(url, token, timeout=300.0, binary=binary)
    watched.stop()
    # a browser at 20 frames a second gets about that many, whatever the run's pace
    assert 5.0 < watched.rate() < 40.0
    finished = result["finished"]
    assert finished is not None, result
    if binary:  # the frame says the outcome; the summary is the end event's, on the stream
        ends = [e["data"] for e in _events(server, id, token) if e["kind"] == "docked"]
        finished["summary"] = ends[-1] if ends else {"outcome_reason": finished}
    summary = finished["summary"]
    assert finished["outcome"] == "docked", summary["outcome_reason"]
    assert summary["terminal_radial_error_m"] < FUNNEL
    assert result["errors"] == []
    state = info(server, id, token)
    assert state["state"] == "finished" and state["outcome"] == "docked"
    link = state["controller"]
    assert link["failsafes"] == 0 and link["rejected"] == 0
    # every tick answered: one command a control period of the run
    assert link["commands"] == pytest.approx(finished["t"] / 0.1, abs=2)
    recorded = frames(server, state["recording"])
    assert recorded[-1]["t"] == pytest.approx(finished["t"], abs=0.021)  # the end's last step
    # the frames carry the controller's own commands, not the autopilot's
    assert {round(f["control"]["n"], 6) for f in recorded[10:]} == {150.0}


# --- lockstep is deterministic -----------------------------------------------------------


def _fly_for(url: str, token: str, sleep: Any) -> list[float]:
    """A plain controller answering each tick after ``sleep()`` s; the INS headings it saw."""
    seen = []
    with Controller.connect(url, token, 60.0) as c:
        while (t := c.tick()) is not None:
            ins = c.sensors["ins"]
            seen.append(ins["heading"])
            time.sleep(sleep())
            c.actuators(150.0, 0.02 * (ins["depth"] - 5.0), 0.3 * math.sin(0.05 * t))
    return seen


def test_lockstep_is_bit_identical_whatever_the_controller_speed(server: Server) -> None:
    overrides = {"duration": 40.0}
    rng = random.Random(5)
    runs = []
    for sleep in (lambda: 0.0, lambda: rng.uniform(0.0, 0.02)):
        id, token, _ = external(server, seed=3, overrides=overrides)
        seen = _fly_for(control_url(server, id), token, sleep)
        state = wait_for(
            lambda i=id, k=token: (s := info(server, i, k))["state"] == "finished" and s
        )
        runs.append((seen, frames(server, state["recording"])))
    (seen_a, frames_a), (seen_b, frames_b) = runs
    assert len(frames_a) == round(40.0 / 0.02) + 1
    assert seen_a == seen_b
    assert frames_a == frames_b  # every field of every frame, to the bit


# --- failsafes ---------------------------------------------------------------------------


def _kill(process: subprocess.Popen[bytes]) -> None:
    process.send_signal(signal.SIGKILL)
    process.wait()


def _example(url: str, token: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, str(EXAMPLE), "--url", url, "--token", token],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _events(server: Server, id: str, token: str) -> list[dict[str, Any]]:
    with connect(f"{server.ws}/api/sessions/{id}/stream") as ws:
        ws.send(json.dumps({"type": "auth", "token": token}))
        while True:
            message = json.loads(ws.recv(30))
            if message["type"] == "hello":
                return list(message["events"])


def test_free_running_failsafe_within_a_second_and_back(server: Server) -> None:
    id, token, _ = external(server, mode="free")
    url = control_url(server, id)
    first = _example(url, token)
    try:
        wait_for(lambda: info(server, id, token)["controller"]["commands"] > 20)
        t_kill = info(server, id, token)["t"]
        _kill(first)
        killed = time.monotonic()
        wait_for(lambda: info(server, id, token)["controller"]["failsafe"], 10.0)
        noticed = time.monotonic() - killed
    finally:
        _kill(first)
    # silence 1 s; the margin is for a shared machine and the polling
    assert noticed < 1.0 + 1.0
    state = info(server, id, token)
    assert state["state"] == "running"  # the session goes on: the vehicle coasts
    # a second of coasting to look at (a controller can start and answer within a tick)
    wait_for(lambda: info(server, id, token)["t"] > state["t"] + 1.0)
    second = _example(url, token)
    try:
        wait_for(lambda: not info(server, id, token)["controller"]["failsafe"], 30.0)
    finally:
        _kill(second)
    events = _events(server, id, token)
    delete(server, id, token)  # its recording closed, and kept
    kinds = [(e["kind"], e["data"].get("returned")) for e in events]
    seen = [k for k in kinds if k[0] in ("controller", "failsafe")][:3]
    assert seen == [("controller", False), ("failsafe", None), ("controller", True)]
    # the failsafe the kill caused: on a loaded machine a stall of a second (the controller's
    # or the server's) is a silence too, with its own failsafe and return before the kill
    fail = next(e["t"] for e in events if e["kind"] == "failsafe" and e["t"] >= t_kill)
    back = next(
        e["t"]
        for e in events
        if e["kind"] == "controller" and e["data"]["returned"] and e["t"] >= fail
    )
    recorded = frames(server, state["recording"])
    # from the next tick after the failsafe to the return: propeller stopped, fins centred
    held = {tuple(f["control"].values()) for f in recorded if fail + 0.1 <= f["t"] < back}
    near = [f["t"] for f in recorded if fail - 0.5 <= f["t"] < back + 0.5]
    assert held == {(0.0, 0.0, 0.0)}, (fail, back, near[:60])
    before = [f["control"]["n"] for f in recorded if f["t"] < fail - 1.5]
    assert before and min(before[-10:]) == 150.0


def test_lockstep_failsafe_at_the_deadline_and_back(server: Server) -> None:
    id, token, _ = external(server, deadline=1.0)
    with Controller.connect(control_url(server, id), token) as c:
        for _ in range(20):
            assert c.tick() is not None
            c.actuators(150.0, 0.0, 0.0)
        t_stop = c.tick()  # and not answered: the run waits at it
        assert t_stop == pytest.approx(2.0)
        time.sleep(0.5)
        assert info(server, id, token)["controller"]["waiting"]
        assert info(server, id, token)["t"] == pytest.approx(2.0)
        wait_for(lambda: info(server, id, token)["controller"]["failsafe"], 10.0)
        # on the session's clock now, with the propeller stopped
        t_on = wait_for(lambda: (t := c.tick()) and t >= t_stop + 1.0 and t)
        c.actuators(150.0, 0.0, 0.0, t=t_on)
        wait_for(lambda: not info(server, id, token)["controller"]["failsafe"], 10.0)
    events = [e for e in _events(server, id, token) if e["kind"] in ("controller", "failsafe")]
    # (gone again since: a next failsafe may follow)
    assert [e["kind"] for e in events][:3] == ["controller", "failsafe", "controller"]
    assert events[1]["t"] == pytest.approx(t_stop)
    state = info(server, id, token)
    delete(server, id, token)  # its recording closed, and kept
    by_t = {round(f["t"], 2): f for f in frames(server, state["recording"])}
    assert by_t[round(t_stop - 0.02, 2)]["control"]["n"] == 150.0
    assert by_t[round(t_stop, 2)]["control"]["n"] == 0.0  # the failsafe from the tick on


# --- external navigation -----------------------------------------------------------------


def test_external_navigation_in_lockstep(server: Server) -> None:
    """navigation = external: the run waits for each tick's pose, the autopilot flies on it
    (the frames' estimate is the pose), commands are refused."""
    id, token, _ = external(server, source="autopilot", navigation="external")
    offset = 2.0  # m east: this filter's own bias
    sent = {}
    with Controller.connect(control_url(server, id), token) as c:
        while (t := c.tick()) is not None and t < 20.0:
            ins = c.sensors["ins"]
            position = (ins["north"], ins["east"] + offset, ins["down"])
            attitude = (ins["roll"], ins["pitch"], ins["heading"])
            c.pose(position, attitude, (ins["vn"], ins["ve"], ins["vd"]))
            sent[round(t, 2)] = position
        c.actuators(150.0, 0.0, 0.0)
        assert c.recv() is not None
        while not c.errors:
            c.recv()
        assert c.errors[0]["error"] == "not_commanding"
    state = info(server, id, token)
    assert state["controller"]["failsafes"] == 0
    delete(server, id, token)
    by_t = {round(f["t"], 2): f for f in frames(server, state["recording"])}
    for t in (5.0, 15.0):  # at a tick the estimate is the pose sent for it, to the bit
        assert tuple(by_t[t]["estimate"]["position"]) == sent[t]
    assert by_t[19.9]["control"]["n"] > 100.0


# --- bad commands ------------------------------------------------------------------------


def test_malformed_commands_are_refused_and_the_session_unharmed(server: Server) -> None:
    id, token, _ = external(server)
    url = control_url(server, id)
    with connect(url) as ws:
        ws.send(json.dumps({"type": "auth", "token": token}))
        messages: list[dict[str, Any]] = []

        def until(kind: str) -> dict[str, Any]:
            while True:
                m = json.loads(ws.recv(30))
                messages.append(m)
                if m["type"] == kind:
                    return m

        until("tick")
        good = {"type": "actuators", "seq": 0, "t": 0.0, "n": 100.0, "delta_s": 0.0}
        bad = {
            "n": [{**good, "delta_r": 0.0, "n": "fast"}, "invalid", "n"],
            "nan": [
                '{"type":"actuators","seq":0,"t":0,"n":NaN,"delta_s":0,"delta_r":0}',
                "invalid",
                "n",
            ],
            "angle": [{**good, "delta_r": 1.0}, "out_of_range", "delta_r"],
            "propeller": [{**good, "delta_r": 0.0, "n": 1e4}, "out_of_range", "n"],
            "missing": [good, "invalid", "delta_r"],
            "extra": [{**good, "delta_r": 0.0, "boost": 1}, "invalid", "boost"],
            "future": [{**good, "delta_r": 0.0, "t": 50.0}, "future", "50"],
            "text": ["hello", "invalid", "JSON"],
            "type": [{"type": "fly"}, "invalid", "fly"],
            "setpoints": [
                {"type": "setpoints", "seq": 0, "t": 0.0, "heading": 0.0, "speed": 1.0},
                "invalid",
                "depth or pitch",
            ],
        }
        for name, (message, kind, where) in bad.items():
            ws.send(message if isinstance(message, str) else json.dumps(message))
            error = until("error")
            assert error["error"] == kind, (name, error)
            assert where.lower() in error["detail"].lower(), (name, error)
        assert info(server, id, token)["t"] == 0.0  # nothing taken: the run still waits
        # a flood: dropped beyond the bucket, said so, and the channel still works
        for _ in range(1000):
            ws.send('{"type": "heartbeat"}')
        flood = until("error")
        assert flood["error"] == "flood"
        time.sleep(2.5)  # the bucket refills
        ws.send(json.dumps({**good, "delta_r": 0.0, "seq": 5}))
        ack = until("ack")
        assert ack == {"type": "ack", "seq": 5, "t": 0.0}
        assert until("tick")["t"] == pytest.approx(0.1)  # it flies on
        ws.send(json.dumps({**good, "delta_r": 0.0, "seq": 5}))
        assert until("error")["error"] == "seq"
    state = info(server, id, token)
    assert state["state"] == "running" and state["controller"]["rejected"] >= 11
    delete(server, id, token)


def test_refusals_as_close_codes(server: Server) -> None:
    id, token, _ = external(server)
    plain = server.create(seed=1)["session"]["id"]
    viewer = server.create(seed=1, control={"source": "external"})["share_token"]

    def closed(url: str, first: str) -> int:
        with connect(url) as ws:
            with contextlib.suppress(ConnectionClosed):
                ws.send(first)
                while True:
                    ws.recv(15)
            assert ws.close_code is not None
            return ws.close_code

    auth = json.dumps({"type": "auth", "token": token})
    assert closed(control_url(server, "nope"), auth) == 4404
    assert closed(control_url(server, plain), auth) == 4409
    assert closed(control_url(server, id), json.dumps({"type": "auth"})) == 4401
    assert closed(control_url(server, id), json.dumps({"type": "auth", "token": viewer})) == 4403


# --- TCP and UDP -------------------------------------------------------------------------


def test_udp_and_tcp_carry_the_same_messages(server: Server) -> None:
    id, token, body = external(server, listen=["udp://127.0.0.1:0", "tcp://127.0.0.1:0"])
    udp_url, tcp_url = body["session"]["controller"]["listening"]
    assert udp_url.startswith("udp://127.0.0.1:")
    host, port = udp_url.removeprefix("udp://").split(":")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.settimeout(10)
        sock.sendto(
            b'{"type": "actuators", "seq": 0, "t": 0, "n": 1, "delta_s": 0, "delta_r": 0}',
            (host, int(port)),
        )
        refused = json.loads(sock.recv(65536))
        assert refused["error"] == "unauthorized"  # nothing before the auth
    with Controller.connect(udp_url, token) as c:
        assert c.tick() == 0.0
        assert c.linked["mode"] == "lockstep" and c.sensors["ins"]["t"] == 0.0
        c.actuators(120.0, 0.0, 0.0)
        assert c.tick() == pytest.approx(0.1)
        with Controller.connect(tcp_url, token) as d:  # a second controller joins
            assert d.tick() == pytest.approx(0.1)
            d.actuators(120.0, 0.0, 0.0)
            assert d.tick() == pytest.approx(0.2)
        assert c.acks[0] == {"type": "ack", "seq": 0, "t": 0.0}
    link = info(server, id, token)["controller"]
    assert link["commands"] == 2 and link["latency"] is not None
    delete(server, id, token)


# --- the operator's channels: a serial line (a pty here) ---------------------------------


def _lines(fd: int, until: str, timeout: float = 30.0) -> list[dict[str, Any]]:
    """Messages read from a pty's master end up to one of type ``until``."""
    out: list[dict[str, Any]] = []
    buf = b""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.5)
        if not ready:
            continue
        buf += os.read(fd, 65536)
        while b"\n" in buf:
            line, buf = buf.split(b"\n", 1)
            out.append(json.loads(line))
            if out[-1]["type"] == until:
                return out
    raise AssertionError(f"no {until} in {out}")


def test_serial_line_of_the_operator(tmp_path: Path) -> None:
    master, slave = os.openpty()
    tty.setraw(master)
    path = os.ttyname(slave)
    server = Server(tmp_path, "--control", f"line=serial://{path}?baud=115200")
    try:
        id, token, _ = external(server)
        os.write(
            master, b'{"type": "actuators", "seq": 0, "t": 0, "n": 1, "delta_s": 0, "delta_r": 0}\n'
        )
        assert _lines(master, "error")[-1]["error"] == "unauthorized"
        os.write(master, json.dumps({"type": "auth", "token": token}).encode() + b"\n")
        got = _lines(master, "tick")
        assert got[0]["type"] == "linked" and got[0]["session"] == id
        assert {m["sensor"] for m in got if m["type"] == "sensor"} >= {"ins"}
        command = {"type": "actuators", "seq": 0, "t": 0.0, "n": 120.0, "delta_s": 0.0}
        os.write(master, json.dumps({**command, "delta_r": 0.05}).encode() + b"\n")
        got = _lines(master, "tick")
        assert {"type": "ack", "seq": 0, "t": 0.0} in got
        assert got[-1]["t"] == pytest.approx(0.1)
        link = info(server, id, token)["controller"]
        assert link["commands"] == 1 and link["connected"] == 1
    finally:
        server.stop()
        os.close(master)
        os.close(slave)
