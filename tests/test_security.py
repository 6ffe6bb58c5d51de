"""The server attacked as an anonymous user on the same machine would, and as a web page in
that user's browser would (issue 9): each hole found has its test here, against a real
``uuvtwin serve`` on 127.0.0.1, real sockets and real files.
"""

import asyncio
import base64
import contextlib
import http.client
import json
import os
import resource
import shutil
import socket
import subprocess
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
import psutil
import pytest
import uvicorn
import websockets
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.records import Chunk, DataEnd, Footer, Header
from mcap.writer import MCAP0_MAGIC
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import PlainTextResponse
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus

from live_server import STARTUP, Server, bearer, closed_with, free_port
from uuvtwin.api.connections import BoundedWebSocketProtocol, TimedH11Protocol

MiB = 2**20


def rss(server: Server) -> int:
    return int(psutil.Process(server.process.pid).memory_info().rss)


@pytest.fixture(scope="module")
def seabeds(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("seabeds")
    grid = 40.0 + np.add.outer(np.arange(12.0), np.arange(10.0))
    np.save(folder / "bay.npy", grid)
    return folder


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory, seabeds: Path) -> Any:
    s = Server(tmp_path_factory.mktemp("secure"), "--no-demo", "--seabeds", str(seabeds))
    yield s
    s.stop()


def _create(server: Server, **body: Any) -> tuple[int, Any]:
    return server.request("POST", "/api/sessions", {"scenario": "docking", **body})


async def _hello(url: str, token: str | None = None, **kw: Any) -> dict[str, Any]:
    async with websockets.connect(url, max_size=None, **kw) as ws:
        if token is not None:
            await ws.send(json.dumps({"type": "auth", "token": token}))
        return dict(json.loads(await ws.recv()))


# --- 1. no request names a server path ------------------------------------------------------


def test_a_scenario_cannot_read_a_server_file(server: Server) -> None:
    before = rss(server)
    for path, fmt in (("/etc/passwd", "esri_ascii"), ("/dev/zero", "raw16"), ("../bay.npy", None)):
        overrides: dict[str, Any] = {
            "environment.seabed.source": "file",
            "environment.seabed.path": path,
        }
        if fmt:
            overrides["environment.seabed.format"] = fmt
        status, answer = _create(server, overrides=overrides)
        assert status == 422, answer
        assert "is not one of this server's seabeds" in answer["detail"]
        assert "root:" not in answer["detail"] and "bay.npy" in answer["detail"]
    assert rss(server) - before < 50 * MiB  # /dev/zero was never opened


def test_a_seabed_is_named_from_the_operators_folder(server: Server, seabeds: Path) -> None:
    assert server.get("/api/seabeds") == [{"name": "bay.npy", "size": pytest.approx(1088, abs=64)}]
    bay = {"environment.seabed.source": "file", "environment.seabed.path": "bay.npy"}
    status, c = _create(server, public=True, overrides=bay)
    assert status == 201, c
    hello = asyncio.run(_hello(f"{server.ws}/api/sessions/{c['session']['id']}/stream"))
    expected = 40.0 + np.add.outer(np.arange(12.0), np.arange(10.0))
    assert np.array_equal(np.array(hello["seabed"]["depth"]), expected)
    # the caller knows it by its name (the hello is also what the recording holds): the
    # operator's folder never leaves the server, nor in an error about the file
    assert hello["scenario"]["environment"]["seabed"]["path"] == "bay.npy"
    assert str(seabeds) not in json.dumps(hello)
    status, answer = _create(server, overrides={**bay, "environment.seabed.format": "raw16"})
    assert status == 422 and "bay.npy" in answer["detail"], answer
    assert str(seabeds) not in answer["detail"]


def test_no_error_names_a_server_path(server: Server) -> None:
    c = _create(server, seed=36, public=True)[1]
    name = f"{c['session']['id']}.mcap"
    ref = {"name": name, "token": None}
    status, answer = server.request("POST", "/api/compare", {"a": ref, "b": ref})
    assert status == 422 and name in answer["detail"], answer  # still being written
    assert str(server.data) not in answer["detail"]


# --- 2. private sessions are private, and so is what is made from them ------------------------


def test_a_private_session_and_its_recording_need_a_token(server: Server) -> None:
    c = _create(server, seed=21)[1]
    id, owner, share = c["session"]["id"], c["owner_token"], c["share_token"]
    name = f"{id}.mcap"
    assert id not in {s["id"] for s in server.get("/api/sessions")}
    assert id in {s["id"] for s in server.get("/api/sessions", token=share)}
    assert server.request("GET", f"/api/sessions/{id}")[0] == 401
    assert server.request("GET", f"/api/sessions/{id}", token="wrong")[0] == 403
    assert name not in {r["name"] for r in server.get("/api/recordings")}
    assert name in {r["name"] for r in server.get("/api/recordings", token=share)}
    assert server.request("GET", f"/api/recordings/{name}")[0] == 401
    assert server.request("GET", f"/api/recordings/{name}", token="wrong")[0] == 403
    status, data = server.request("GET", f"/api/recordings/{name}", token=share)
    assert status == 200 and data[:8] == MCAP0_MAGIC
    # a replay needs the token, and may not make the private recording public
    replay = f"/api/recordings/{name}/sessions"
    assert server.request("POST", replay, {})[0] == 401
    assert server.request("POST", replay, {"public": True}, token=share)[0] == 403
    # deleting deletes the recording (the default) ...
    assert server.request("DELETE", f"/api/sessions/{id}", token=owner)[0] == 204
    assert server.request("GET", f"/api/recordings/{name}", token=owner)[0] == 404
    assert not (server.data / "recordings" / name).exists()


def test_a_deleted_sessions_kept_recording_stays_private(server: Server) -> None:
    c = _create(server, seed=22)[1]
    id, owner, share = c["session"]["id"], c["owner_token"], c["share_token"]
    path = f"/api/sessions/{id}?recordings=keep"
    assert server.request("DELETE", path, token=owner)[0] == 204
    name = f"{id}.mcap"
    assert server.request("GET", f"/api/recordings/{name}")[0] == 401
    assert server.request("GET", f"/api/recordings/{name}", token=share)[0] == 200
    assert server.request("DELETE", f"/api/sessions/{id}?recordings=maybe", token=owner)[0] in (
        404,
        422,
    )
    # the owner's choice is stated in the API
    op = server.get("/openapi.json")["paths"]["/api/sessions/{id}"]["delete"]
    choice = next(p for p in op["parameters"] if p["name"] == "recordings")
    assert choice["schema"]["enum"] == ["delete", "keep"]
    assert choice["schema"]["default"] == "delete"
    assert "keep" in choice["description"] and "delete" in choice["description"]


# --- 3. a failed create leaves the manager as it was -----------------------------------------


def _damaged_recording(good: bytes) -> bytes:
    """A recording whose index and hello read, but whose frames do not decode."""
    return good.replace(b'"type":"frame"', b'"type":"frXme"')


def test_failed_replays_leave_no_zombie(tmp_path: Path) -> None:
    s = Server(tmp_path, "--no-demo", "--max-sessions", "3")
    try:
        c = s.create(seed=23, public=True, speed=10.0)
        id, owner = c["session"]["id"], c["owner_token"]
        # frames recorded first: a run restarted before its first frame has nothing to damage
        deadline = time.monotonic() + STARTUP  # its first run may compile the kernels
        while s.get(f"/api/sessions/{id}")["t"] < 1.0:
            assert time.monotonic() < deadline, "the session never ran"
            time.sleep(0.1)
        assert s.control(id, owner, action="restart")[0] == 200  # finishes the first run
        good = (tmp_path / "recordings" / f"{id}.mcap").read_bytes()
        # an uncompressed copy so the damage is in plain text
        status, up = s.upload("bad.mcap", _uncompressed(good))
        assert status == 201, up
        bad, token = up["recording"]["name"], up["owner_token"]
        for _ in range(6):
            status, answer = s.request("POST", f"/api/recordings/{bad}/sessions", {}, token=token)
            assert status == 422, answer
        assert [x["id"] for x in s.get("/api/sessions")] == [id]
        # the cap counts only what exists: two more sessions fit
        assert s.create(seed=24)["session"]["id"]
        assert s.create(seed=25)["session"]["id"]
        status, answer = s.request("POST", "/api/sessions", {"scenario": "docking"})
        assert status == 429 and "sessions" in answer["detail"], answer
    finally:
        s.stop()


def _uncompressed(recording: bytes) -> bytes:
    """The same messages, written again without compression, with a damaged frame."""
    from io import BytesIO

    from mcap.reader import make_reader
    from mcap.writer import CompressionType, Writer

    out = BytesIO()
    writer = Writer(out, compression=CompressionType.NONE)
    writer.start(profile="uuvtwin")  # the twin's own: an upload, not a field log to import
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    for schema, channel, message in make_reader(BytesIO(recording)).iter_messages():
        if schema is not None and schema.id not in schemas:
            schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
        if channel.id not in channels:
            channels[channel.id] = writer.register_channel(
                channel.topic, channel.message_encoding, schemas.get(channel.schema_id, 0)
            )
        data = message.data
        if channel.topic == "/uuvtwin/frame":
            data = b"{not json"
        writer.add_message(channels[channel.id], message.log_time, data, message.publish_time)
    writer.finish()
    return out.getvalue()


# --- 4. memory and disk stay bounded ----------------------------------------------------------


def _zstd_bomb(size: int) -> bytes:
    """An MCAP file of one chunk: a few kilobytes of zstd that declare ``size`` bytes."""
    frame = zstandard.ZstdCompressor(level=19).compress(b"\0" * (16 * MiB))
    builder = RecordBuilder()
    Header(profile="", library="bomb").write(builder)
    Chunk(
        message_start_time=0,
        message_end_time=0,
        uncompressed_size=size,
        uncompressed_crc=0,
        compression="zstd",
        data=frame,
    ).write(builder)
    DataEnd(data_section_crc=0).write(builder)
    Footer(summary_start=0, summary_offset_start=0, summary_crc=0).write(builder)
    return MCAP0_MAGIC + builder.end() + MCAP0_MAGIC


def test_a_zstd_bomb_is_refused_without_decompressing(server: Server) -> None:
    bomb = _zstd_bomb(2**30)
    assert len(bomb) < 100_000
    before = rss(server)
    status, answer = server.upload("bomb.mcap", bomb)
    assert status == 422, answer
    assert "uncompressed" in answer["detail"] or "decompress" in answer["detail"]
    server.get("/api/recordings")
    assert rss(server) - before < 100 * MiB
    assert not [p for p in (server.data / "recordings").iterdir() if "bomb" in p.name]


def test_a_long_duration_is_refused_before_anything_is_allocated(server: Server) -> None:
    before = rss(server)
    status, answer = _create(server, overrides={"duration": 1e5})
    assert status == 422 and "duration" in answer["detail"] and "3600" in answer["detail"]
    assert rss(server) - before < 50 * MiB


@pytest.mark.parametrize(
    "override",
    ["sensors.camera.capture_rate", "sensors.camera.message_rate", "sensors.photodetector.rate"],
)
def test_sensor_rates_are_bounded(server: Server, override: str) -> None:
    # a camera frame costs ~2 ms: 1e6 Hz would hold a core for as long as the run lasts
    status, answer = _create(server, overrides={override: 1e6})
    assert status == 422 and override.rsplit(".", 1)[1] in answer["detail"]


def test_quotas_answer_429_with_retry_after(tmp_path: Path) -> None:
    s = Server(tmp_path, "--no-demo", "--quota", "create=2/600", "--quota", "upload=1/600")
    try:
        assert s.create(seed=1)["session"]
        assert s.create(seed=2)["session"]
        req = urllib.request.Request(
            s.base + "/api/sessions",
            data=json.dumps({"scenario": "docking"}).encode(),
            headers={"Content-Type": "application/json"},
            method="POST",
        )
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(req)
        assert refused.value.code == 429
        assert 200 <= int(refused.value.headers["Retry-After"]) <= 600
        assert "quota" in json.loads(refused.value.read())["detail"]
        # a replay is a session created: it takes the same quota
        status, answer = s.request("POST", "/api/recordings/any.mcap/sessions", {})
        assert status == 429 and "create" in answer["detail"], answer
        assert s.upload("a.mcap", b"not an mcap")[0] == 422  # the one upload allowed
        status, answer = s.upload("b.mcap", b"not an mcap")
        assert status == 429, answer
    finally:
        s.stop()


def _chunked_upload(server: Server, data: bytes) -> tuple[int, Any]:
    """An upload with no Content-Length: its body in chunks, as a streaming client sends."""
    boundary = "uuvtwin-chunked"
    disposition = 'Content-Disposition: form-data; name="file"; filename="c.bin"'
    body = f"--{boundary}\r\n{disposition}\r\n\r\n".encode() + data
    body += f"\r\n--{boundary}--\r\n".encode()
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=60)
    try:
        connection.request(
            "POST",
            "/api/recordings",
            body=iter([body[i : i + 16384] for i in range(0, len(body), 16384)]),
            headers={"Content-Type": f"multipart/form-data; boundary={boundary}"},
        )
        response = connection.getresponse()
        return response.status, json.loads(response.read())
    finally:
        connection.close()


def test_the_byte_quota_counts_what_arrives_not_what_is_declared(tmp_path: Path) -> None:
    s = Server(tmp_path, "--no-demo", "--quota", "upload_bytes=100000/3600")
    try:
        status, answer = _chunked_upload(s, b"x" * 60_000)
        assert status == 422, answer  # not a recording nor a log: but its bytes counted
        status, answer = _chunked_upload(s, b"x" * 60_000)
        assert status == 429 and "upload_bytes" in answer["detail"], answer
    finally:
        s.stop()


def test_replays_are_capped_and_cost_one_descriptor_each(tmp_path: Path) -> None:
    s = Server(tmp_path, "--no-demo", "--max-sessions", "40")
    try:
        c = s.create(seed=35, public=True, speed=50.0, overrides={"duration": 20.0})
        id = c["session"]["id"]
        deadline = time.monotonic() + STARTUP  # its first run may compile the kernels
        while s.get(f"/api/sessions/{id}")["state"] != "finished":
            assert time.monotonic() < deadline, "the run never finished"
            time.sleep(0.2)
        time.sleep(1.0)  # its recording closed
        process = psutil.Process(s.process.pid)
        rss0, fds0 = rss(s), process.num_fds()
        made = 0
        while True:
            status, answer = s.request("POST", f"/api/recordings/{id}.mcap/sessions", {})
            if status != 201:
                break
            made += 1
        assert status == 429 and answer["error"] == "too_many_sessions", answer
        assert made == 39  # the cap counts every session: the run and its replays
        time.sleep(2.0)  # their histories read
        fds, grown = process.num_fds() - fds0, rss(s) - rss0
        print(f"{made} replays: {fds} descriptors, {grown / MiB:.1f} MiB")
        assert fds <= made + 4, fds  # a replay keeps its recording open, nothing more
        assert grown < 3 * MiB * made, grown / MiB  # 1.6 MiB each measured
    finally:
        s.stop()


def test_restarts_keep_only_the_newest_runs(server: Server) -> None:
    c = _create(server, seed=26, public=True, speed=5.0)[1]
    id, owner = c["session"]["id"], c["owner_token"]
    for _ in range(5):
        assert server.control(id, owner, action="restart")[0] == 200
    runs = sorted(p.name for p in (server.data / "recordings").glob(f"{id}*.mcap"))
    assert runs == [f"{id}-run4.mcap", f"{id}-run5.mcap", f"{id}-run6.mcap"]
    listed = [r["name"] for r in server.get("/api/recordings") if r["name"].startswith(id)]
    assert sorted(listed) == runs


def test_disk_budget_removes_the_oldest_unused_recording_first(tmp_path: Path) -> None:
    s = Server(tmp_path, "--no-demo", "--disk-budget-gib", str(3 * MiB / 2**30))
    try:
        c = s.create(seed=27, public=True, speed=10.0)
        id, owner = c["session"]["id"], c["owner_token"]
        assert s.control(id, owner, action="restart")[0] == 200
        good = (tmp_path / "recordings" / f"{id}.mcap").read_bytes()
        padded = good  # a recording of about 100 kB: the budget holds a few
        names = []
        for i in range(60):
            status, up = s.upload(f"u{i}.mcap", padded)
            if status != 201:
                break
            names.append(up["recording"]["name"])
        on_disk = {p.name for p in (tmp_path / "recordings").glob("*.mcap")}
        total = sum(p.stat().st_size for p in (tmp_path / "recordings").glob("*.mcap"))
        assert total <= 3 * MiB + len(padded)
        assert names[-1] in on_disk and names[0] not in on_disk  # oldest went first
        assert f"{id}-run2.mcap" in on_disk  # in use: kept
    finally:
        s.stop()


def test_a_client_that_never_reads_is_cut_off(server: Server) -> None:
    c = _create(server, seed=28, public=True)[1]
    url = f"{server.ws}/api/sessions/{c['session']['id']}/stream"
    before = rss(server)

    async def flood() -> int | None:
        async with websockets.connect(url, max_queue=1, write_limit=2**20) as ws:
            ping = json.dumps({"type": "ping", "id": "x" * 100})
            try:
                for _ in range(20_000):
                    await ws.send(ping)
            except ConnectionClosed:
                pass
            await asyncio.sleep(1.0)
            with pytest.raises(ConnectionClosed):
                while True:
                    await asyncio.wait_for(ws.recv(), 10.0)
            return ws.close_code

    code = asyncio.run(flood())
    assert code == 1008
    assert rss(server) - before < 100 * MiB


def _raw_websocket(server: Server, path: str) -> socket.socket:
    """A WebSocket opened by hand: a client that sends what it likes and reads nothing."""
    sock = socket.create_connection(("127.0.0.1", server.port))
    key = base64.b64encode(os.urandom(16)).decode()
    head = (
        f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{server.port}\r\nUpgrade: websocket\r\n"
        f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
    )
    sock.sendall(f"{head}\r\n".encode())
    answer = b""
    while b"\r\n\r\n" not in answer:
        answer += sock.recv(1)
    assert answer.startswith(b"HTTP/1.1 101"), answer
    return sock


def test_a_client_that_pings_and_never_reads_is_cut_off(server: Server) -> None:
    c = _create(server, seed=34, public=True)[1]
    sock = _raw_websocket(server, f"/api/sessions/{c['session']['id']}/stream")
    # protocol pings (masked with zeros), 125 bytes each: a pong for every one comes back
    ping = bytes([0x89, 0x80 | 125]) + b"\0\0\0\0" + b"p" * 125
    batch = ping * 8192  # ~1 MiB
    before = peak = rss(server)
    sent = 0
    sock.settimeout(30.0)
    try:
        while sent < 256 * MiB:
            sock.sendall(batch)
            sent += len(batch)
            peak = max(peak, rss(server))
    except OSError:
        pass  # cut off
    finally:
        sock.close()
    print(f"cut off after {sent / MiB:.0f} MiB of pings; RSS +{(peak - before) / MiB:.0f} MiB")
    assert sent < 64 * MiB, "never cut off"
    assert peak - before < 64 * MiB
    assert server.get("/api/health")["status"] in ("ok", "degraded")


def test_a_flood_of_idle_connections_neither_runs_out_of_descriptors_nor_keeps_others_out(
    tmp_path: Path,
) -> None:
    s = Server(tmp_path, "--no-demo", "--max-connections", "100")
    held: list[socket.socket] = []
    log = Path(s.log.name)
    logged = log.stat().st_size
    try:
        # a machine with few descriptors: 400 connections would run it out at 256
        resource.prlimit(s.process.pid, resource.RLIMIT_NOFILE, (256, 256))
        soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
        resource.setrlimit(resource.RLIMIT_NOFILE, (max(soft, min(hard, 4096)), hard))
        held = [socket.create_connection(("127.0.0.1", s.port)) for _ in range(400)]
        # each new connection makes room: the oldest idle ones go, not the newcomer (which
        # would otherwise wait for the head timeout of those before it, 256 at a time)
        assert s.get("/api/health")["status"] in ("ok", "degraded")
        closed = 0
        for sock in held:
            sock.settimeout(0.01)
            with contextlib.suppress(TimeoutError):
                closed += sock.recv(1) == b""
        assert closed >= 280, closed  # 300 past the limit of 100
    finally:
        for sock in held:
            sock.close()
        s.stop()
    # asyncio may still run out for a moment (it accepts a burst before any connection is
    # made) and logs each failed accept, then every retry it scheduled as it shuts down:
    # twenty lines from one place per ten seconds
    grown = len(log.read_text()) - logged
    print(f"{closed} idle connections let go; the log grew {grown} bytes")
    assert grown < 64 * 1024


def test_connections_are_forgotten_once_gone_or_upgraded() -> None:
    # in process, to see the protocol's table: a uvicorn on 127.0.0.1 with the server's
    # protocols and an app of one page and one WebSocket
    async def page(_: Request) -> PlainTextResponse:
        return PlainTextResponse("ok")

    async def hello(ws: WebSocket) -> None:
        await ws.accept()
        await ws.send_text("hi")
        await ws.close()

    app = Starlette(routes=[Route("/", page), WebSocketRoute("/ws", hello)])
    port = free_port()
    config = uvicorn.Config(
        app,
        host="127.0.0.1",
        port=port,
        http=TimedH11Protocol,
        ws=BoundedWebSocketProtocol,
        lifespan="off",
        log_config=None,
    )
    served = uvicorn.Server(config)
    thread = threading.Thread(target=served.run)
    thread.start()
    try:
        while not served.started:
            time.sleep(0.05)

        async def visit() -> None:
            for _ in range(20):
                async with websockets.connect(f"ws://127.0.0.1:{port}/ws") as ws:
                    assert await ws.recv() == "hi"

        asyncio.run(visit())
        for _ in range(5):
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/") as r:
                assert r.read() == b"ok"
        time.sleep(0.5)
        assert len(TimedH11Protocol.waiting) == 0  # none held for ever
    finally:
        served.should_exit = True
        thread.join()


def test_idle_and_slow_connections_are_closed(server: Server) -> None:
    idle = [socket.create_connection(("127.0.0.1", server.port)) for _ in range(20)]
    slow = socket.create_connection(("127.0.0.1", server.port))
    slow.sendall(b"GET /api/health HTTP/1.1\r\n")
    start = time.monotonic()
    closed_at = None
    slow.settimeout(1.0)
    while time.monotonic() - start < 30:
        try:
            if slow.recv(1) == b"":
                closed_at = time.monotonic() - start
                break
        except TimeoutError:
            slow.sendall(b"X")  # a byte a second: never a complete header
    assert closed_at is not None and 8.0 <= closed_at <= 20.0
    for s in idle:
        s.settimeout(5.0)
        assert s.recv(1) == b""  # closed by the server, which kept serving
        s.close()
    assert server.get("/api/health")["status"] in ("ok", "degraded")


# --- 5. a full disk --------------------------------------------------------------------------


@pytest.fixture
def small_disk(tmp_path: Path) -> Any:
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(mount)],
        capture_output=True,
        check=False,
    )
    if done.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here: {done.stderr.decode().strip()}")
    yield mount
    subprocess.run(["umount", "-l", str(mount)], check=False)


def _fill(folder: Path, leave: int) -> Path:
    filler = folder / "filler"
    free = shutil.disk_usage(folder).free
    with open(filler, "wb") as f:
        f.truncate(0)
        f.write(b"\1" * max(0, free - leave))
    return filler


def test_a_full_disk_is_reported_refused_cleanly_and_survived(small_disk: Path) -> None:
    s = Server(small_disk, "--no-demo", "--min-free-mib", "1")
    try:
        c = s.create(seed=29, public=True)
        id = c["session"]["id"]
        assert s.get("/api/health")["status"] == "ok"
        _fill(small_disk, 256 * 1024)
        health = s.get("/api/health")
        assert health["status"] == "degraded" and "disk full" in health["problems"][0]
        status, answer = _create(s, seed=30)
        assert status == 507 and answer["error"] == "disk_full", answer
        status, answer = s.upload("x.mcap", b"\0" * 4096)
        assert status == 507, answer
        leftovers = [
            p.name
            for p in (small_disk / "recordings").iterdir()
            if p.name.endswith(".part") or p.stat().st_size == 0
        ]
        assert leftovers == []
    finally:
        s.stop()
    # shutdown on a full disk went through (uvicorn re-raises the SIGTERM it handled)
    log = Path(s.log.name).read_text()
    assert "Application shutdown complete" in log and "Traceback" not in log
    s = Server(small_disk, "--no-demo", "--min-free-mib", "1")
    try:
        assert id in {x["id"] for x in s.get("/api/sessions")}
    finally:
        s.stop()


# --- 6. no token in a log ----------------------------------------------------------------------


def test_no_token_reaches_the_log(server: Server) -> None:
    c = _create(server, seed=31)[1]
    id, owner, share = c["session"]["id"], c["owner_token"], c["share_token"]
    server.request("GET", f"/s/{share}")
    server.request("GET", f"/s/{share}", headers={"Accept": "application/json"})
    server.control(id, owner, action="pause")
    url = f"{server.ws}/api/sessions/{id}/stream"
    asyncio.run(_hello(url, share))
    asyncio.run(_hello(url, additional_headers=bearer(owner)))
    asyncio.run(closed_with(f"{url}?token={owner}"))
    time.sleep(0.5)
    log = Path(server.log.name).read_text()
    assert f"/s/{share[:8]}" not in log and "[redacted]" in log
    assert owner not in log and share not in log


# --- 7. the browser as an attack path ----------------------------------------------------------


def test_another_host_is_refused(server: Server) -> None:
    status, answer = server.request("GET", "/api/sessions", headers={"Host": "evil.example"})
    assert status == 421 and answer["error"] == "bad_host"
    status, _ = server.request("GET", "/", headers={"Host": f"evil.example:{server.port}"})
    assert status == 421
    assert (
        server.request("GET", "/api/health", headers={"Host": f"localhost:{server.port}"})[0] == 200
    )

    async def rebound() -> None:
        async with websockets.connect(
            f"{server.ws}/api/sessions/x/stream",
            additional_headers={"Host": "evil.example"},
            origin="http://evil.example",
        ):
            pass

    with pytest.raises((InvalidStatus, InvalidHandshake)):
        asyncio.run(rebound())


def test_a_cross_site_upload_is_refused_and_nothing_is_stored(server: Server) -> None:
    before = sorted(p.name for p in (server.data / "recordings").iterdir())
    boundary = "b"
    body = (
        f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="x.mcap"\r\n\r\n'
        f"data\r\n--{boundary}--\r\n"
    ).encode()
    status, answer = server.request(
        "POST",
        "/api/recordings",
        headers={
            "Content-Type": f"multipart/form-data; boundary={boundary}",
            "Origin": "http://evil.example",
        },
        raw=body,
    )
    assert status == 403 and answer["error"] == "cross_site"
    status, _ = server.request("POST", "/api/sessions", {}, headers={"Origin": "null"})
    assert status == 403
    assert sorted(p.name for p in (server.data / "recordings").iterdir()) == before


def test_pages_and_files_carry_the_security_headers(server: Server) -> None:
    for path in ("/", "/api/health", "/api/sessions/nope"):
        req = urllib.request.Request(server.base + path)
        try:
            with urllib.request.urlopen(req) as r:
                headers = r.headers
        except urllib.error.HTTPError as e:
            headers = e.headers
        csp = headers["Content-Security-Policy"]
        assert "default-src 'self'" in csp and "frame-ancestors 'none'" in csp
        assert headers["X-Content-Type-Options"] == "nosniff"
        assert headers["X-Frame-Options"] == "DENY"
        assert headers["Referrer-Policy"] == "no-referrer"


# --- 8. every error is the documented JSON or close code ----------------------------------------


def test_bad_bodies_and_paths_get_json_errors(server: Server) -> None:
    raw = b'{"scenario": "docking", "overrides": {"duration": Infinity}}'
    status, answer = server.request(
        "POST", "/api/sessions", headers={"Content-Type": "application/json"}, raw=raw
    )
    assert status == 422 and set(answer) == {"error", "detail"}, answer
    status, answer = _create(
        server,
        overrides={"environment.seabed.source": "file", "environment.seabed.path": "gone.npy"},
    )
    assert status == 422 and "gone.npy" in answer["detail"]
    for path in ("/%00", "/a%00b.js", "/" + "a" * 5000, "/" + "a/" * 2000):
        status, _ = server.request("GET", path)
        assert status in (200, 404, 414), (path[:20], status)


def test_stream_refusals_are_close_codes_and_bad_messages_errors(server: Server) -> None:
    c = _create(server, seed=32, public=True)[1]
    url = f"{server.ws}/api/sessions/{c['session']['id']}/stream"
    assert asyncio.run(closed_with(f"{server.ws}/api/sessions/nope/stream"))[0] == 4404
    for t in ("nan", "inf", "1e300", "-1", "x"):
        code, reason = asyncio.run(closed_with(f"{url}?t={t}"))
        assert code == 4422 and "t" in reason, (t, code, reason)

    async def oddities() -> list[dict[str, Any]]:
        async with websockets.connect(url) as ws:
            await ws.recv()
            await ws.send(b"\x00\x01binary")
            await ws.send("")
            await ws.send(json.dumps({"type": "ping", "id": 1}))
            got = []
            while len(got) < 3:
                m = json.loads(await asyncio.wait_for(ws.recv(), 10.0))
                if m["type"] in ("error", "pong"):
                    got.append(m)
            return got

    first, second, pong = asyncio.run(oddities())
    assert first["error"] == "invalid" and "binary" in first["detail"]
    assert second["error"] == "invalid" and pong == {"type": "pong", "id": 1}


def test_a_growing_recording_downloads_with_a_true_length(server: Server) -> None:
    c = _create(server, seed=33, public=True)[1]
    name = f"{c['session']['id']}.mcap"
    with urllib.request.urlopen(f"{server.base}/api/recordings/{name}") as r:
        length = int(r.headers["Content-Length"])
        data = r.read()
    assert len(data) == length and data[:8] == MCAP0_MAGIC


def test_hidden_partials_are_cleaned_and_symlinks_not_followed(tmp_path: Path) -> None:
    recordings = tmp_path / "recordings"
    recordings.mkdir()
    (recordings / ".upload-1234-x.mcap.part").write_bytes(b"half an upload")
    secret = tmp_path / "secret.mcap"
    secret.write_bytes(b"not for you")
    os.symlink(secret, recordings / "link.mcap")
    s = Server(tmp_path, "--no-demo")
    try:
        assert not (recordings / ".upload-1234-x.mcap.part").exists()
        assert "link.mcap" not in {r["name"] for r in s.get("/api/recordings")}
        assert s.request("GET", "/api/recordings/link.mcap")[0] == 404
    finally:
        s.stop()
