"""Fly a uuvtwin session from a controller of your own, synchronously or with asyncio.

Create a session flown from outside (``control.source = "external"``), then link to it with
its owner token over the session's WebSocket, a TCP or UDP socket it listens on, or the
operator's serial line (``serial:///dev/ttyUSB0?baud=115200``; synchronous only)::

    from uuvtwin.client import Controller, create_session

    session, token = create_session("http://127.0.0.1:8000", control={"source": "external"})
    with Controller.connect(f"ws://127.0.0.1:8000/api/sessions/{session}/control", token) as c:
        while (t := c.tick()) is not None:            # None: the run has ended
            ins = c.sensors["ins"]                     # the newest message of each sensor
            c.actuators(n=80.0, delta_s=0.0, delta_r=0.1 * ins["heading"])

A tick is the time a command should answer; in lockstep the run waits for it. Messages are
those of ``protocol/schema/TwinMessage.json`` (in) and ``ControllerMessage.json`` (out);
:attr:`Controller.errors` keeps what the twin refused.

``binary=True`` speaks our binary frame (``protocol/frame.md``) instead of JSON, with the same
messages as dicts: a command carries the same f64 numbers, so a lockstep run is the same
either way. A sensor then comes as its frames' fields (``sensors["ins"]`` merges the INS's
attitude, position and velocity frames; ``time`` s since the Unix epoch, no run time ``t``),
and ``finished`` has no summary.
"""

import asyncio
import json
import socket
import time
import urllib.request
from collections import deque
from collections.abc import Callable
from typing import Any
from urllib.parse import parse_qs, urlsplit

import serial
from websockets.asyncio.client import connect as ws_connect_async
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect as ws_connect

from uuvtwin.live.formats import frame_control
from uuvtwin.live.formats.frame import Decoder, Encoder

Message = dict[str, Any]


def create_session(base: str, **body: Any) -> tuple[str, str]:
    """POST /api/sessions (``body``: CreateSession's fields; scenario defaults to docking)."""
    data = json.dumps({"scenario": "docking", **body}).encode()
    request = urllib.request.Request(
        base.rstrip("/") + "/api/sessions",
        data=data,
        method="POST",
        headers={"Content-Type": "application/json"},
    )
    with urllib.request.urlopen(request, timeout=600) as r:
        created = json.loads(r.read())
    return created["session"]["id"], created["owner_token"]


class _State:
    """What both clients keep from the twin's messages, and how they write and read them."""

    def __init__(self, binary: bool) -> None:
        self.binary = binary
        self._encoder = Encoder()
        self._decoder = Decoder(control=True)
        self._pending: deque[Message] = deque()
        """Messages read from the wire, not yet taken."""
        self.linked: Message = {}
        self.sensors: dict[str, Message] = {}
        self.errors: list[Message] = []
        self.acks: list[Message] = []
        self.t: float | None = None
        """The newest tick."""
        self.finished: Message | None = None
        """The twin's last word on the run: its outcome and summary."""
        self.seq = 0

    def take(self, message: Message) -> bool:
        """Keep a message; True when it is a tick."""
        kind = message.get("type")
        if kind == "sensor" and self.binary:
            self.sensors.setdefault(message["sensor"], {}).update(message)
        elif kind == "sensor":
            self.sensors[message["sensor"]] = message
        elif kind == "tick":
            self.t = float(message["t"])
            return True
        elif kind == "finished":
            self.finished = message
        elif kind == "linked":
            self.linked = message
        elif kind == "error":
            self.errors.append(message)
        elif kind == "ack":
            self.acks.append(message)
            del self.acks[:-100]
        return False

    def command(self, kind: str, t: float | None, **fields: Any) -> str | bytes:
        when = self.t if t is None else t
        message = {"type": kind, "seq": self.seq, "t": when if when is not None else 0.0}
        message.update({k: v for k, v in fields.items() if v is not None})
        self.seq += 1
        return self.encode(message)

    def encode(self, message: Message) -> str | bytes:
        """JSON text, or frames."""
        if self.binary:
            return self._encoder.encode(frame_control.reading(message))
        return json.dumps(message)

    def decode(self, data: str | bytes) -> None:
        """Queue what came: a JSON message, or the messages of the frames in it."""
        if isinstance(data, str):
            self._pending.append(json.loads(data))
        else:
            self._pending.extend(frame_control.message(r) for r in self._decoder.feed(data))


class _Wire:
    """A blocking link carrying one JSON object a message (WebSocket, lines on TCP and a
    serial line, UDP datagrams), or frames (``binary``: binary WebSocket messages, a byte
    stream, datagrams). ``serial:///dev/ttyUSB0?baud=115200``: the operator's control line
    (``uuvtwin serve --control``)."""

    def __init__(self, url: str, timeout: float, binary: bool) -> None:
        parts = urlsplit(url)
        self.kind = parts.scheme
        self.binary = binary
        self.buf = b""
        if self.kind in ("ws", "wss"):
            # no permessage-deflate: deflating messages of a few hundred bytes costs both
            # ends at every one and saves nothing worth it on a control link
            self.ws = ws_connect(url, open_timeout=timeout, max_size=2**20, compression=None)
        elif self.kind in ("tcp", "udp"):
            family = socket.SOCK_STREAM if self.kind == "tcp" else socket.SOCK_DGRAM
            self.sock = socket.socket(socket.AF_INET, family)
            self.sock.settimeout(timeout)
            self.sock.connect((parts.hostname or "127.0.0.1", parts.port or 0))
            if self.kind == "tcp":
                self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        elif self.kind == "serial":
            baud = int(parse_qs(parts.query).get("baud", ["115200"])[-1])
            self.port = serial.Serial(parts.path, baud, timeout=timeout)
        else:
            raise ValueError(f"{url!r}: ws://, tcp://, udp:// or serial://")

    def send(self, data: str | bytes) -> None:
        if self.kind in ("ws", "wss"):
            self.ws.send(data)
            return
        if isinstance(data, str):
            data = data.encode() + (b"" if self.kind == "udp" else b"\n")
        if self.kind == "serial":
            self.port.write(data)
        else:
            self.sock.sendall(data)

    def _chunk(self, timeout: float | None) -> bytes | None:
        """What came on a byte stream; None once it has closed."""
        if self.kind == "serial":
            self.port.timeout = timeout
            data: bytes = self.port.read(max(1, self.port.in_waiting))
            if not data:
                raise TimeoutError("nothing on the serial line")
            return data
        self.sock.settimeout(timeout)
        return self.sock.recv(65536) or None

    def recv(self, timeout: float | None) -> str | bytes | None:
        """The next message (a JSON text; frames: the bytes that came); None once the twin
        has closed the link."""
        if self.kind in ("ws", "wss"):
            try:
                return self.ws.recv(timeout)
            except ConnectionClosed:
                return None
        if self.kind == "udp":
            self.sock.settimeout(timeout)
            data = self.sock.recv(65536)
            return data if self.binary else data.decode()
        if self.binary:
            return self._chunk(timeout)
        while b"\n" not in self.buf:
            chunk = self._chunk(timeout)
            if chunk is None:
                return None
            self.buf += chunk
        line, _, self.buf = self.buf.partition(b"\n")
        return line.decode()

    def close(self) -> None:
        if self.kind in ("ws", "wss"):
            self.ws.close()
        elif self.kind == "serial":
            self.port.close()
        else:
            self.sock.close()


class Controller(_State):
    """A blocking controller link. :meth:`tick` reads until the next tick; :meth:`actuators`
    and :meth:`setpoints` answer it."""

    def __init__(self, url: str, token: str, timeout: float = 30.0, binary: bool = False) -> None:
        super().__init__(binary)
        self.timeout = timeout
        self.wire = _Wire(url, timeout, binary)
        self.wire.send(self.encode({"type": "auth", "token": token}))
        self._beat = time.monotonic()

    @classmethod
    def connect(
        cls, url: str, token: str, timeout: float = 30.0, binary: bool = False
    ) -> "Controller":
        return cls(url, token, timeout, binary)

    def __enter__(self) -> "Controller":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def recv(self, timeout: float | None = None) -> Message | None:
        """The next message from the twin (kept as it comes); None once the link is gone."""
        while not self._pending:
            data = self.wire.recv(self.timeout if timeout is None else timeout)
            if data is None:
                return None
            self.decode(data)
        message = self._pending.popleft()
        self.take(message)
        return message

    def tick(self, timeout: float | None = None) -> float | None:
        """Read on to the next tick and return its time; None when the link is gone or
        nothing came for ``timeout`` s (default the link's)."""
        try:
            while (message := self.recv(timeout)) is not None:
                if message.get("type") == "tick":
                    self._heartbeat()
                    return float(message["t"])
                if message.get("type") == "finished":
                    return None
        except (TimeoutError, OSError):
            return None
        return None

    def _heartbeat(self) -> None:
        if time.monotonic() - self._beat >= 1.0:
            self._beat = time.monotonic()
            self.wire.send(self.encode({"type": "heartbeat"}))

    def actuators(self, n: float, delta_s: float, delta_r: float, t: float | None = None) -> None:
        """Propeller (rad/s), stern planes and rudder (rad) from the tick at t (default the
        newest)."""
        self.wire.send(self.command("actuators", t, n=n, delta_s=delta_s, delta_r=delta_r))

    def setpoints(
        self,
        heading: float,
        speed: float,
        depth: float | None = None,
        pitch: float | None = None,
        t: float | None = None,
    ) -> None:
        """What the built-in autopilot steers to: heading (rad), speed (m/s), and depth (m)
        or pitch (rad)."""
        data = self.command("setpoints", t, heading=heading, speed=speed, depth=depth, pitch=pitch)
        self.wire.send(data)

    def pose(
        self,
        position: tuple[float, float, float],
        attitude: tuple[float, float, float],
        velocity: tuple[float, float, float],
        t: float | None = None,
    ) -> None:
        """With navigation = external: the vehicle's pose from your filter (NED m, roll,
        pitch, heading rad, velocity over ground NED m/s) at the tick t (default the newest)."""
        data = self.command(
            "pose", t, position=list(position), attitude=list(attitude), velocity=list(velocity)
        )
        self.wire.send(data)

    def send(self, message: Message) -> None:
        """Any message, as it is (for what the helpers do not cover)."""
        self.wire.send(self.encode(message))

    def close(self) -> None:
        self.wire.close()


class AsyncController(_State):
    """The same over asyncio (WebSocket or TCP)::

    async with AsyncController(url, token) as c:
        while (t := await c.tick()) is not None:
            await c.actuators(80.0, 0.0, 0.0)
    """

    def __init__(self, url: str, token: str, timeout: float = 30.0, binary: bool = False) -> None:
        super().__init__(binary)
        self.url, self.token, self.timeout = url, token, timeout
        self.kind = urlsplit(url).scheme
        self._send: Callable[[str | bytes], Any] | None = None
        self._recv: Callable[[], Any] | None = None
        self._close: Callable[[], Any] | None = None

    async def __aenter__(self) -> "AsyncController":
        if self.kind in ("ws", "wss"):
            ws = await ws_connect_async(
                self.url, open_timeout=self.timeout, max_size=2**20, compression=None
            )  # no permessage-deflate, as for the blocking link
            self._send, self._recv, self._close = ws.send, ws.recv, ws.close
        elif self.kind == "tcp":
            parts = urlsplit(self.url)
            reader, writer = await asyncio.open_connection(parts.hostname, parts.port)

            async def send(data: str | bytes) -> None:
                writer.write(data if isinstance(data, bytes) else data.encode() + b"\n")
                await writer.drain()

            async def recv() -> str | bytes:
                data = await (reader.read(65536) if self.binary else reader.readline())
                if not data:
                    raise ConnectionError("the twin closed the link")
                return data if self.binary else data.decode()

            async def close() -> None:
                writer.close()

            self._send, self._recv, self._close = send, recv, close
        else:
            raise ValueError(f"{self.url!r}: ws:// or tcp://")
        await self.send({"type": "auth", "token": self.token})
        return self

    async def __aexit__(self, *_: object) -> None:
        if self._close is not None:
            await self._close()

    async def send(self, message: Message) -> None:
        assert self._send is not None, "use: async with AsyncController(...) as c"
        await self._send(self.encode(message))

    async def recv(self) -> Message | None:
        assert self._recv is not None, "use: async with AsyncController(...) as c"
        while not self._pending:
            try:
                data = await asyncio.wait_for(self._recv(), self.timeout)
            except (ConnectionClosed, ConnectionError, TimeoutError):
                return None
            self.decode(data)
        message = self._pending.popleft()
        self.take(message)
        return message

    async def tick(self) -> float | None:
        while (message := await self.recv()) is not None:
            if message.get("type") == "tick":
                return float(message["t"])
            if message.get("type") == "finished":
                return None
        return None

    async def actuators(
        self, n: float, delta_s: float, delta_r: float, t: float | None = None
    ) -> None:
        assert self._send is not None
        await self._send(self.command("actuators", t, n=n, delta_s=delta_s, delta_r=delta_r))

    async def setpoints(
        self,
        heading: float,
        speed: float,
        depth: float | None = None,
        pitch: float | None = None,
        t: float | None = None,
    ) -> None:
        assert self._send is not None
        fields = {"heading": heading, "speed": speed, "depth": depth, "pitch": pitch}
        await self._send(self.command("setpoints", t, **fields))
