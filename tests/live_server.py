"""A real server for tests and benchmarks: ``uuvtwin serve`` in a subprocess on 127.0.0.1."""

import asyncio
import contextlib
import json
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time
import tty
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import websockets
from websockets.exceptions import ConnectionClosed

STARTUP = 300.0
"""s: a cold numba cache compiles the flight kernels when the first session starts."""
RELAXED = ("--quota", "create=10000/60", "--quota", "upload=10000/60")


def interruptible() -> None:
    """A child's SIGINT as at a terminal (Popen's ``preexec_fn``): a test run started in the
    background of a shell without job control ignores SIGINT, and its children would inherit
    that, so Ctrl-C would never reach them."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Server:
    def __init__(self, data: Path, *args: str) -> None:
        self.data = data
        self.port = free_port()
        self.base = f"http://127.0.0.1:{self.port}"
        self.ws = f"ws://127.0.0.1:{self.port}"
        self.log = open(data / f"server-{self.port}.log", "ab")  # noqa: SIM115
        command = [sys.executable, "-m", "uuvtwin.cli", "serve", "--port", str(self.port)]
        if not any(a.startswith("--quota") for a in args):
            # the suites create sessions faster than any person: the quotas have tests of
            # their own (test_security.py)
            args = (*args, *RELAXED)
        self.process = subprocess.Popen(
            [*command, "--data", str(data), *args],
            stdout=self.log,
            stderr=subprocess.STDOUT,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        deadline = time.monotonic() + STARTUP
        while True:
            if self.process.poll() is not None:
                raise RuntimeError(f"server exited: see {self.log.name}")
            try:
                self.get("/api/health")
                break
            except OSError:
                if time.monotonic() > deadline:
                    self.stop()
                    raise
                time.sleep(0.2)

    def request(
        self,
        method: str,
        path: str,
        body: Any = None,
        token: str | None = None,
        headers: dict[str, str] | None = None,
        raw: bytes | None = None,
    ) -> tuple[int, Any]:
        data = raw if body is None else json.dumps(body).encode()
        h = {"Content-Type": "application/json"} if body is not None else {}
        if token:
            h["Authorization"] = f"Bearer {token}"
        h.update(headers or {})
        req = urllib.request.Request(self.base + path, data=data, method=method, headers=h)
        try:
            with urllib.request.urlopen(req, timeout=STARTUP) as r:
                raw = r.read()
                status = r.status
        except urllib.error.HTTPError as e:
            raw, status = e.read(), e.code
        return status, (json.loads(raw) if raw[:1] in (b"{", b"[") else raw)

    def get(self, path: str, token: str | None = None) -> Any:
        status, body = self.request("GET", path, token=token)
        if status != 200:
            raise AssertionError(f"GET {path}: {status} {body}")
        return body

    def create(self, **fields: Any) -> dict[str, Any]:
        status, body = self.request("POST", "/api/sessions", {"scenario": "docking", **fields})
        if status != 201:
            raise AssertionError(f"create: {status} {body}")
        return dict(body)

    def control(self, id: str, token: str, **req: Any) -> tuple[int, Any]:
        return self.request("POST", f"/api/sessions/{id}/control", req, token=token)

    def upload(self, name: str, data: bytes, token: str | None = None) -> tuple[int, Any]:
        """POST a file to /api/recordings as a browser's form would."""
        boundary = "uuvtwin-test-boundary"
        disposition = f'Content-Disposition: form-data; name="file"; filename="{name}"'
        head = f"--{boundary}\r\n{disposition}\r\nContent-Type: application/octet-stream\r\n\r\n"
        body = head.encode() + data + f"\r\n--{boundary}--\r\n".encode()
        req = urllib.request.Request(
            self.base + "/api/recordings",
            data=body,
            method="POST",
            headers={
                "Content-Type": f"multipart/form-data; boundary={boundary}",
                **({"Authorization": f"Bearer {token}"} if token else {}),
            },
        )
        try:
            with urllib.request.urlopen(req) as r:
                return r.status, json.loads(r.read())
        except urllib.error.HTTPError as e:
            return e.code, json.loads(e.read())

    def kill(self) -> None:
        self.process.send_signal(signal.SIGKILL)
        self.process.wait()

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.kill()
        self.log.close()


def bearer(token: str) -> dict[str, str]:
    """The handshake header that opens a private stream (clients that can set headers)."""
    return {"Authorization": f"Bearer {token}"}


async def closed_with(url: str, first: str | None = None, **kw: Any) -> tuple[int, str]:
    """The close code and reason a stream ends with (after sending ``first``, if given)."""
    async with websockets.connect(url, **kw) as ws:
        if first is not None:
            await ws.send(first)
        try:
            while True:
                await asyncio.wait_for(ws.recv(), 15.0)
        except ConnectionClosed:
            pass
        assert ws.close_code is not None
        return ws.close_code, ws.close_reason or ""


def _null_modem(a: int, b: int, stop: threading.Event) -> None:
    while not stop.is_set():
        for fd in select.select([a, b], [], [], 0.1)[0]:
            try:
                data = os.read(fd, 65536)
            except OSError:
                return
            os.write(b if fd == a else a, data)


@contextlib.contextmanager
def serial_cable() -> Iterator[tuple[str, str]]:
    """Two ptys joined as a cable between two serial ports (bytes copied both ways between
    their masters): the paths of its two ends, the twin's and the controller's."""
    (twin_master, twin_slave), (our_master, our_slave) = os.openpty(), os.openpty()
    for fd in (twin_master, our_master):
        tty.setraw(fd)
    stop = threading.Event()
    cable = threading.Thread(target=_null_modem, args=(twin_master, our_master, stop))
    cable.start()
    try:
        yield os.ttyname(twin_slave), os.ttyname(our_slave)
    finally:
        stop.set()
        cable.join()
        for fd in (twin_master, twin_slave, our_master, our_slave):
            os.close(fd)
