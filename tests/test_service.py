"""The service for real: ``uuvtwin serve`` on 127.0.0.1, WebSocket clients, SQLite, MCAP.

One server serves most tests (starting one costs seconds); the crash test kills its own.
"""

import asyncio
import contextlib
import itertools
import json
import socket
import statistics
import struct
import time
from pathlib import Path
from typing import Any

import pytest
import websockets
from mcap.reader import make_reader

from live_server import Server, bearer, closed_with

RATE = 20.0


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Any:
    s = Server(tmp_path_factory.mktemp("serve"), "--no-demo")
    yield s
    s.stop()


async def _frames(url: str, seconds: float, **kw: Any) -> tuple[dict[str, Any], list[Any]]:
    """Hello and every text message for ``seconds`` after it."""
    async with websockets.connect(url, max_size=None, **kw) as ws:
        hello = json.loads(await ws.recv())
        out: list[Any] = []
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                m = await asyncio.wait_for(ws.recv(), left)
            except TimeoutError:
                break
            out.append(json.loads(m) if isinstance(m, str) else m)
        return hello, out


def _wait_running(
    server: Server, id: str, t: float, timeout: float = 300.0, token: str | None = None
) -> dict[str, Any]:
    """Until the session's clock passes t (the first flight compiles on a cold cache)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        info = server.get(f"/api/sessions/{id}", token=token)
        if info["t"] >= t:
            return dict(info)
        time.sleep(0.2)
    raise AssertionError(f"session {id} did not reach t = {t} s")


def test_fifty_clients_get_frames_at_the_configured_rate(server: Server) -> None:
    c = server.create(seed=2, public=True)
    id = c["session"]["id"]
    _wait_running(server, id, 0.5)
    window = 4.0

    async def client(all_in: asyncio.Barrier) -> tuple[dict[str, Any], list[float], list[int]]:
        url = f"{server.ws}/api/sessions/{id}/stream"
        async with websockets.connect(url, max_size=None) as ws:
            hello = json.loads(await ws.recv())
            await all_in.wait()
            ts: list[float] = []
            walls: list[int] = []
            # the first second drains what queued while the others connected
            start = time.monotonic() + 1.0
            end = start + window
            while (left := end - time.monotonic()) > 0:
                try:
                    m = json.loads(await asyncio.wait_for(ws.recv(), left))
                except TimeoutError:
                    break
                if m["type"] == "frame" and time.monotonic() >= start:
                    ts.append(m["t"])
                    walls.append(m["wall_time"])
            return hello, ts, walls

    async def all_clients() -> list[tuple[dict[str, Any], list[float], list[int]]]:
        barrier = asyncio.Barrier(50)
        return await asyncio.gather(*(client(barrier) for _ in range(50)))

    for hello, ts, walls in asyncio.run(all_clients()):
        assert hello["type"] == "hello" and hello["access"] == "viewer"
        assert hello["frame_rate"] == RATE
        assert ts == sorted(ts)
        # simulated time between frames: 20 Hz, and none dropped (a gap is 2 or 3 steps)
        gaps = [b - a for a, b in itertools.pairwise(ts)]
        assert abs(sum(gaps) / len(gaps) - 1 / RATE) < 0.005 and max(gaps) < 0.07
        # at 1x by the server's clock (when it made each frame: a busy client reading late
        # does not count); and this client kept up with most of the 80 frames of 4 s
        pace = (ts[-1] - ts[0]) / ((walls[-1] - walls[0]) * 1e-9)
        assert 0.85 < pace < 1.15, pace
        assert 40 <= len(ts) <= 4 * 84, len(ts)


def _stalled_client(port: int, path: str) -> socket.socket:
    """A WebSocket client that completes the handshake and then never reads."""
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    s.sendall(
        (
            f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
            "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
            "Sec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    return s


def test_a_client_that_never_reads_delays_no_one(server: Server) -> None:
    c = server.create(seed=3, public=True, speed=10.0)
    id = c["session"]["id"]
    _wait_running(server, id, 1.0)
    stalled = [_stalled_client(server.port, f"/api/sessions/{id}/stream?rate=50") for _ in range(3)]
    try:
        time.sleep(5.0)  # the stalled sockets' buffers fill: 250 frames each

        async def watch() -> list[float]:
            arrival = []
            async with websockets.connect(f"{server.ws}/api/sessions/{id}/stream") as ws:
                await ws.recv()
                end = time.monotonic() + 3.0
                while time.monotonic() < end:
                    m = json.loads(await ws.recv())
                    if m["type"] == "frame":
                        arrival.append(time.monotonic())
            return arrival

        arrival = asyncio.run(watch())
    finally:
        for s in stalled:
            s.close()
    gaps = [b - a for a, b in itertools.pairwise(arrival)]
    # faster than real time the rate is per wall second: 20 frames a second for 3 s
    assert len(arrival) > 50
    assert max(gaps) < 0.25, max(gaps)


def test_share_token_cannot_control_and_missing_token_is_401(server: Server) -> None:
    c = server.create(seed=4)
    id, owner, share = c["session"]["id"], c["owner_token"], c["share_token"]
    assert len(share) >= 43 and len(owner) >= 43  # 256 bits, URL-safe base64
    assert server.control(id, share, action="pause")[0] == 403
    assert server.control(id, "", action="pause")[0] == 401
    status, body = server.control(id, "wrong", action="pause")
    assert status == 403 and set(body) == {"error", "detail"}
    assert server.request("DELETE", f"/api/sessions/{id}", token=share)[0] == 403
    assert server.request("PATCH", f"/api/sessions/{id}/parameters", {}, token=share)[0] == 403
    status, info = server.control(id, owner, action="pause")
    assert status == 200 and info["state"] == "paused"
    # the share link opens it read-only
    status, opened = server.request(
        "GET", f"/s/{share}?t=1.5", headers={"Accept": "application/json"}
    )
    assert status == 200 and opened["session"]["id"] == id and opened["t"] == 1.5
    stream = f"{server.ws}/api/sessions/{id}/stream"
    hello, _ = asyncio.run(_frames(stream, 0.2, additional_headers=bearer(share)))
    assert hello["access"] == "viewer"
    hello, _ = asyncio.run(_frames(stream, 0.2, additional_headers=bearer(owner)))
    assert hello["access"] == "owner"
    assert server.request("GET", "/s/not-a-token")[0] == 404


def test_a_watcher_joining_a_paused_session_sees_where_it_stands(server: Server) -> None:
    c = server.create(seed=6, public=True)
    id, owner = c["session"]["id"], c["owner_token"]
    _wait_running(server, id, 1.0)
    url = f"{server.ws}/api/sessions/{id}/stream"

    async def watch_the_pause() -> list[dict[str, Any]]:
        async with websockets.connect(url, max_size=None) as ws:
            await ws.recv()  # hello
            status, info = await asyncio.to_thread(server.control, id, owner, action="pause")
            assert status == 200 and info["state"] == "paused"
            seen = []
            with contextlib.suppress(TimeoutError):
                while True:
                    m = json.loads(await asyncio.wait_for(ws.recv(), 1.0))
                    if m["type"] == "frame":
                        seen.append(m)
            return seen

    before = asyncio.run(watch_the_pause())
    hello, after = asyncio.run(_frames(url, 1.0))
    assert hello["type"] == "hello" and hello["session"]["state"] == "paused"
    # the frame the clock stopped at, and only that: nothing moves while paused
    assert [m for m in after if m["type"] == "frame"] == [before[-1]]


def test_a_private_session_refuses_a_stream_without_token(server: Server) -> None:
    c = server.create(seed=5)
    url = f"{server.ws}/api/sessions/{c['session']['id']}/stream"
    code, reason = asyncio.run(closed_with(url, json.dumps({"type": "auth"})))
    assert code == 4401 and "token" in reason
    code, _ = asyncio.run(closed_with(url, json.dumps({"type": "auth", "token": "wrong"})))
    assert code == 4403
    # the token in the first message opens it; in the URL it is refused, never logged
    hello, _ = asyncio.run(_auth_hello(url, c["share_token"]))
    assert hello["type"] == "hello" and hello["access"] == "viewer"
    code, reason = asyncio.run(closed_with(f"{url}?token={c['share_token']}"))
    assert code == 4422 and "URL" in reason


async def _auth_hello(url: str, token: str) -> tuple[dict[str, Any], None]:
    async with websockets.connect(url) as ws:
        await ws.send(json.dumps({"type": "auth", "token": token}))
        return json.loads(await ws.recv()), None


def test_a_foreign_origin_is_refused(server: Server) -> None:
    c = server.create(seed=5, public=True)
    url = f"{server.ws}/api/sessions/{c['session']['id']}/stream"
    code, _ = asyncio.run(closed_with(url, origin="http://evil.example"))
    assert code == 4403
    hello, _ = asyncio.run(_frames(url, 0.1, origin=f"http://127.0.0.1:{server.port}"))
    assert hello["type"] == "hello"


def test_bad_input_gets_a_clear_error_and_the_server_keeps_serving(server: Server) -> None:
    before = server.get("/api/sessions")  # the public ones
    cases = [
        ({"scenario": "docking", "seed": -1}, "seed"),
        ({"scenario": "nowhere"}, "nowhere"),
        ({"scenario": "docking", "overrides": {"environment.current.speed_max": -1}}, "speed_max"),
        ({"scenario": "docking", "overrides": {"no.such.setting": 1}}, "no"),
        ({"scenario": "docking", "speed": 1000}, "speed"),
    ]
    for body, named in cases:
        status, answer = server.request("POST", "/api/sessions", body)
        assert status == 422, (body, status, answer)
        assert answer["error"] == "invalid" and named in answer["detail"], answer
    status, answer = server.request(
        "POST", "/api/sessions", headers={"Content-Type": "application/json"}
    )
    assert status == 422
    # over the 1 MiB limit: refused from its Content-Length, and counted when chunked
    assert _raw_post(server.port, 2 * 1024 * 1024, chunked=False).startswith(b"HTTP/1.1 413")
    assert _raw_post(server.port, 2 * 1024 * 1024, chunked=True).startswith(b"HTTP/1.1 413")
    assert server.request("GET", "/api/sessions/nope")[0] == 404
    assert server.request("GET", "/api/recordings/..%2F..%2Fetc%2Fpasswd")[0] in (404, 422)
    assert server.request("GET", "/api/recordings/../uuvtwin.sqlite")[0] == 404
    # nothing stored was lost, and the server still serves
    assert [s["id"] for s in server.get("/api/sessions")] == [s["id"] for s in before]

    async def garbage() -> dict[str, Any]:
        c = server.create(seed=6, public=True)
        async with websockets.connect(
            f"{server.ws}/api/sessions/{c['session']['id']}/stream"
        ) as ws:
            await ws.recv()
            await ws.send("not json")
            while True:
                m = json.loads(await ws.recv())
                if m["type"] == "error":
                    await ws.send(json.dumps({"type": "ping", "id": 7}))
                    while (pong := json.loads(await ws.recv()))["type"] != "pong":
                        pass
                    return {"error": m, "pong": pong}

    answer = asyncio.run(garbage())
    assert answer["error"]["error"] == "invalid" and answer["pong"]["id"] == 7


def _raw_post(port: int, size: int, *, chunked: bool) -> bytes:
    """POST a JSON body of ``size`` bytes to /api/sessions; the response's first bytes. The
    server may answer before the body is sent, so a broken pipe is not a failure here."""
    body = b'{"scenario": "docking", "name": "' + b"x" * size + b'"}'
    head = f"POST /api/sessions HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
    head += "Content-Type: application/json\r\n"
    head += "Transfer-Encoding: chunked\r\n" if chunked else f"Content-Length: {len(body)}\r\n"
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall((head + "\r\n").encode())
        try:
            step = 64 * 1024
            for i in range(0, len(body), step):
                part = body[i : i + step]
                s.sendall(b"%x\r\n%s\r\n" % (len(part), part) if chunked else part)
            if chunked:
                s.sendall(b"0\r\n\r\n")
        except (BrokenPipeError, ConnectionResetError):
            pass
        return s.recv(256)


def test_parameter_change_applies_at_the_next_tick_and_is_an_event(server: Server) -> None:
    c = server.create(seed=7, public=True)
    id, owner = c["session"]["id"], c["owner_token"]
    _wait_running(server, id, 0.5)
    current = server.get(f"/api/sessions/{id}/parameters", token=owner)["current"]
    current.update(speed_min=0.0, speed_max=0.0)

    async def change() -> tuple[dict[str, Any], list[Any]]:
        async with websockets.connect(f"{server.ws}/api/sessions/{id}/stream?rate=50") as ws:
            await ws.recv()
            status, applied = await asyncio.to_thread(
                server.request,
                "PATCH",
                f"/api/sessions/{id}/parameters",
                {"current": current},
                owner,
            )
            assert status == 200, applied
            seen = []
            end = time.monotonic() + 8.0
            while time.monotonic() < end:
                seen.append(json.loads(await ws.recv()))
            return applied, seen

    applied, seen = asyncio.run(change())
    t = applied["t"]
    events = [m for m in seen if m["type"] == "event" and m["kind"] == "parameters"]
    assert events and events[0]["t"] == t
    speeds = [
        (f["t"], (f["current"][0] ** 2 + f["current"][1] ** 2) ** 0.5)
        for f in seen
        if f["type"] == "frame"
    ]
    # the lagged current fades from its speed toward zero from t on (5 s lag)
    before = [s for ft, s in speeds if ft < t]
    after = [s for ft, s in speeds if ft > t + 6.0]
    assert before and after and max(after) < 0.5 * min(before)


def test_camera_frames_only_to_subscribers(server: Server) -> None:
    # near the dock: the camera sees the light
    c = server.create(
        seed=8,
        public=True,
        overrides={"initial.position": [965.0, 965.0, 25.0]},
    )
    id = c["session"]["id"]

    async def watch(subscribe: bool, done: asyncio.Event) -> list[bytes]:
        async with websockets.connect(f"{server.ws}/api/sessions/{id}/stream") as ws:
            await ws.recv()
            if subscribe:
                await ws.send(json.dumps({"type": "subscribe", "camera": True}))
            images: list[bytes] = []
            # from the first image (a cold cache compiles the camera's kernels first), 2 s;
            # the client that did not subscribe watches as long as the one that did
            start = time.monotonic() + 120.0
            while time.monotonic() < start + 2.0 and not done.is_set():
                try:
                    m = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                if isinstance(m, bytes):
                    start = min(start, time.monotonic())
                    images.append(m)
            if subscribe:
                done.set()
            return images

    async def both() -> list[list[bytes]]:
        done = asyncio.Event()
        return await asyncio.gather(watch(False, done), watch(True, done))

    def header(image: bytes) -> dict[str, Any]:
        size = struct.unpack(">I", image[:4])[0]
        return dict(json.loads(image[4 : 4 + size]))

    _wait_running(server, id, 1.0)
    plain, images = asyncio.run(both())
    assert plain == []
    assert len(images) >= 10, len(images)  # 50 at 25 Hz for 2 s on an idle machine
    # captured at 25 Hz of simulated time, each one sent
    times = [header(i)["t"] for i in images]
    assert statistics.median(b - a for a, b in itertools.pairwise(times)) == pytest.approx(0.04)
    assert header(images[-1])["type"] == "camera" and header(images[-1])["width"] == 640
    size = struct.unpack(">I", images[-1][:4])[0]
    assert images[-1][4 + size : 4 + size + 2] == b"\xff\xd8"


def test_recording_is_mcap_with_foxglove_schemas_and_replay_seeks(server: Server) -> None:
    c = server.create(seed=9, speed=20.0, public=True)
    id, owner = c["session"]["id"], c["owner_token"]
    _wait_running(server, id, 40.0)
    assert server.control(id, owner, action="pause")[0] == 200
    name = server.get(f"/api/sessions/{id}")["recording"]
    # a recording being written is listed, not complete; restart finishes it
    listed = {r["name"]: r for r in server.get("/api/recordings")}
    assert listed[name]["complete"] is False
    assert server.control(id, owner, action="restart")[0] == 200
    listed = {r["name"]: r for r in server.get("/api/recordings")}
    assert listed[name]["complete"] is True and listed[name]["duration"] >= 40.0
    assert listed[name]["title"] == c["session"]["name"]
    status, data = server.request("GET", f"/api/recordings/{name}")
    assert status == 200
    path = Path(server.data) / "recordings" / name
    assert data == path.read_bytes()
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    schemas = {s.name for s in summary.schemas.values()}
    assert {"foxglove.PoseInFrame", "foxglove.LocationFix", "foxglove.FrameTransform"} <= schemas
    assert {"uuvtwin.Frame", "uuvtwin.Hello", "uuvtwin.Event"} <= schemas
    assert {ch.message_encoding for ch in summary.channels.values()} == {"json"}

    status, r = server.request("POST", f"/api/recordings/{name}/sessions", {"name": "replay"})
    assert status == 201, r
    rid, rowner = r["session"]["id"], r["owner_token"]
    assert r["session"]["source"] == "replay"

    async def seek_to(t: float) -> dict[str, Any]:
        async with websockets.connect(
            f"{server.ws}/api/sessions/{rid}/stream", additional_headers=bearer(rowner)
        ) as ws:
            hello = json.loads(await ws.recv())
            assert hello["session"]["state"] == "paused"
            status, info = await asyncio.to_thread(server.control, rid, rowner, action="seek", t=t)
            assert status == 200 and abs(info["t"] - t) < 1e-9
            while True:
                # a frame within a step before t: the seek's (the session's newest frame
                # before it, queued with the hello, is elsewhere)
                m = json.loads(await asyncio.wait_for(ws.recv(), 5.0))
                if m["type"] == "frame" and t - 0.02 - 1e-9 <= m["t"] <= t:
                    return m

    for t in (31.37, 5.0, 39.9):
        assert asyncio.run(seek_to(t))["type"] == "frame"
    status, body = server.control(rid, rowner, action="seek", t=1e6)
    assert status == 200 and body["t"] == pytest.approx(body["duration"])
    status, body = server.control(id, owner, action="seek", t=1.0)
    assert status == 409 and "cannot seek" in body["detail"]


def test_kill_9_while_recording_loses_at_most_a_second(tmp_path: Path) -> None:
    server = Server(tmp_path, "--no-demo")
    try:
        c = server.create(seed=10, speed=1.0)
        id, share = c["session"]["id"], c["share_token"]
        _wait_running(server, id, 4.0, token=share)
        t_kill = server.get(f"/api/sessions/{id}", token=share)["t"]
        server.kill()
    finally:
        server.stop()
    name = f"{id}.mcap"
    server = Server(tmp_path, "--no-demo")
    try:
        info = server.get(f"/api/sessions/{id}", token=share)
        assert info["recovered"] is True and info["source"] == "replay"
        with open(tmp_path / "recordings" / name, "rb") as f:
            reader = make_reader(f)
            frames = [
                json.loads(m.data)["t"]
                for _, ch, m in reader.iter_messages(topics=["/uuvtwin/frame"])
            ]
        assert frames[0] == 0.0
        assert frames[-1] >= t_kill - 1.0, (frames[-1], t_kill)
        steps = [round((b - a) / 0.02) for a, b in itertools.pairwise(frames)]
        assert set(steps) == {1}  # nothing missing in between
        # the share link still opens it after the restart
        status, opened = server.request(
            "GET", f"/s/{share}", headers={"Accept": "application/json"}
        )
        assert status == 200 and opened["session"]["id"] == id
    finally:
        server.stop()


def test_upload_a_recording_then_replay_it_and_refuse_what_is_not_one(server: Server) -> None:
    done = [r for r in server.get("/api/recordings") if r["complete"]]
    assert done, "an earlier test finishes a recording"
    data = (Path(server.data) / "recordings" / done[0]["name"]).read_bytes()
    status, uploaded = server.upload("../../field log.mcap", data)
    assert status == 201, uploaded
    info, owner = uploaded["recording"], uploaded["owner_token"]
    assert info["name"].startswith("upload-") and "/" not in info["name"]
    assert info["complete"] and info["size"] == len(data)
    # the upload is its uploader's: private until they share it
    assert info["name"] not in {r["name"] for r in server.get("/api/recordings")}
    assert info["name"] in {r["name"] for r in server.get("/api/recordings", token=owner)}
    path = f"/api/recordings/{info['name']}/sessions"
    assert server.request("POST", path, {})[0] == 401
    status, created = server.request("POST", path, {}, token=owner)
    assert status == 201 and created["session"]["source"] == "replay"
    before = {r["name"] for r in server.get("/api/recordings")}
    for bad in (b"not an mcap at all", data[: len(data) // 2]):
        status, answer = server.upload("broken.mcap", bad)
        assert status == 422 and answer["error"] == "bad_recording", answer
        assert "broken.mcap" in answer["detail"]
    assert {r["name"] for r in server.get("/api/recordings")} == before


def test_autopilot_change_is_an_event_and_in_force(server: Server) -> None:
    c = server.create(seed=11, public=True)
    id, owner = c["session"]["id"], c["owner_token"]
    autopilot = server.get(f"/api/sessions/{id}/parameters", token=owner)["autopilot"]
    autopilot["heading"]["k0"] = [2.0, 0.02, 1.0]
    rules = autopilot["heading"]["rules"]["dkp"]
    rules[3][3] = "PB"
    status, applied = server.request(
        "PATCH", f"/api/sessions/{id}/parameters", {"autopilot": autopilot}, token=owner
    )
    assert status == 200, applied
    assert applied["event"]["kind"] == "parameters"
    now = server.get(f"/api/sessions/{id}/parameters", token=owner)["autopilot"]["heading"]
    assert now["k0"] == [2.0, 0.02, 1.0] and now["rules"]["dkp"][3][3] == "PB"
    hello, _ = asyncio.run(_frames(f"{server.ws}/api/sessions/{id}/stream", 0.1))
    assert any(e["kind"] == "parameters" for e in hello["events"])
    # a bad table is refused with the reason, and what was in force stays
    autopilot["heading"]["rules"]["dkp"][0][0] = "HUGE"
    status, answer = server.request(
        "PATCH", f"/api/sessions/{id}/parameters", {"autopilot": autopilot}, token=owner
    )
    assert status == 422 and "dkp" in answer["detail"], answer
    again = server.get(f"/api/sessions/{id}/parameters", token=owner)["autopilot"]["heading"]
    assert again["rules"]["dkp"][0][0] != "HUGE"
