"""A session: one source of frames, paced to real time × speed, recorded, and watched.

One asyncio task per session runs the clock. The source's work (the compiled flight, the
camera, reading a recording) and the recorder's writes go to a worker thread, one call at a
time under the session's lock, so the event loop only ever fans out text that is ready.
"""

import asyncio
import contextlib
import logging
import math
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import orjson

from uuvtwin.io.protocol import CameraHeader, ControlRequest, Event, Hello, Parameters
from uuvtwin.io.recording import Recorder, Recording
from uuvtwin.session.control import Pilot
from uuvtwin.session.fanout import Watcher
from uuvtwin.session.history import PlotHistory

log = logging.getLogger("uuvtwin.session")

MAX_BATCH_WALL = 1.0
"""s of wall time a session may fall behind before its clock gives up catching up (at
100× on a busy machine the flight may be slower than asked: the clock then runs as fast as
the flight does instead of piling up work)."""
TICK = 0.02
"""s of wall time between the clock's ticks (the simulation's 50 Hz at 1×)."""
IDLE_FLUSH = 0.5
"""s: a paused or finished session's recorder is flushed this often (the crash window)."""
DISK_CHECK = 0.5
"""s of wall time between two looks at the free disk while recording (a lockstep run
records some 8 MB a second: far less than the reserve it keeps)."""
INLINE_WALL = 0.002
"""s: a batch expected to take less runs on the event loop itself. Handing it to a worker
thread and back, the two threads taking the interpreter lock from each other, costs more
than such a batch: a lockstep run answered in process went 130-146x real time inline
against 78-87x through the thread (measured). A longer batch would hold up every other
session's watchers: it goes to the thread."""


class SessionError(Exception):
    """A request the session cannot honour; ``kind`` becomes the API's error code."""

    def __init__(
        self, kind: str, detail: str, status: int = 409, retry_after: float | None = None
    ) -> None:
        super().__init__(detail)
        self.kind = kind
        self.detail = detail
        self.status = status
        self.retry_after = retry_after
        """s, for a 429: when the request may be made again (the Retry-After header)."""


class Source(Protocol):
    """What a session needs of its frames' origin: simulated, replayed or live."""

    kind: str
    dt: float
    duration: float | None
    finished: bool
    outcome: str | None
    seekable: bool
    """:meth:`seek` goes to a time (a replay)."""
    tunable: bool
    """:meth:`apply` changes the run as it goes (a simulation)."""

    @property
    def t(self) -> float: ...

    @property
    def parameters(self) -> Parameters | None:
        """What :meth:`apply` last set; None: nothing to tune."""
        ...

    @property
    def recording(self) -> Recording | None:
        """The recording it plays, if it plays one: a share link's ?t= reads a frame there."""
        ...

    @property
    def start_ns(self) -> int | None:
        """log_time of t = 0 where the source has its own (a recording's); None: now."""
        ...

    def seek(self, t: float) -> dict[str, Any] | None:
        """Go to time t (seekable sources only); the frame to show there."""
        ...

    def apply(self, parameters: Parameters) -> float:
        """Change the run from the next step (tunable sources only); the time it acts from."""
        ...

    def recorded_events(self) -> list[dict[str, Any]] | None:
        """The events of a recorded run, shown at once; None: the session records its own."""
        ...

    def raw_messages(self) -> list[tuple[int, bytes]]:
        """(arrival ns since the Unix epoch, bytes) a live link delivered since the last call,
        for the recording; [] for other sources."""
        ...

    def link(self) -> dict[str, Any] | None:
        """A live source's link counters (protocol.LinkStatus); None for other sources."""
        ...

    def begin(self) -> None: ...

    def step(self, n: int) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]: ...

    def camera(self) -> tuple[dict[str, Any], bytes] | None: ...

    def camera_messages(self) -> list[tuple[dict[str, Any], bytes]]: ...

    def scene(self) -> dict[str, Any]: ...


@dataclass
class Clock:
    """Simulated time as a function of wall time: t = t0 + (wall - wall0) · speed."""

    speed: float = 1.0
    paused: bool = False
    t0: float = 0.0
    wall0: float = 0.0

    def anchor(self, t: float) -> None:
        self.t0, self.wall0 = t, time.monotonic()

    def due(self) -> float:
        return self.t0 + (time.monotonic() - self.wall0) * self.speed


def camera_message(header: dict[str, Any], jpeg: bytes) -> bytes:
    """The binary camera message: 4-byte big-endian header length, JSON header, JPEG."""
    head = orjson.dumps(header)
    return struct.pack(">I", len(head)) + head + jpeg


def _dumps(message: dict[str, Any]) -> str:
    # orjson: a frame in ~10 µs where json takes ~200; it writes NaN as null, which is what
    # the nullable fields mean
    return orjson.dumps(message).decode()


@dataclass
class _Made:
    """What one step of the source made, stamped: for the watchers and the recording."""

    frames: list[dict[str, Any]]
    events: list[dict[str, Any]]
    data: list[bytes] = field(default_factory=list)
    """Each frame's JSON."""
    texts: list[tuple[float, str]] = field(default_factory=list)
    """(t, JSON text) of each frame, for the watchers."""
    images: list[bytes] = field(default_factory=list)
    """Camera messages for the watchers."""
    raw: list[tuple[int, bytes]] = field(default_factory=list)
    camera: list[tuple[dict[str, Any], bytes]] = field(default_factory=list)
    """The source's raw bytes and camera images, for the recording."""


class Session:
    def __init__(
        self,
        id: str,
        name: str,
        source: Source,
        *,
        scenario_name: str,
        seed: int | None,
        public: bool,
        created: float,
        recordings: Path | None,
        speed: float = 1.0,
        recovered: bool = False,
        capture_rate: float = 25.0,
        on_change: Callable[["Session"], None] | None = None,
        on_recording: Callable[["Session", str], None] | None = None,
        disk_low: Callable[[], bool] | None = None,
    ) -> None:
        self.id = id
        self.name = name
        self.source = source
        self.scenario_name = scenario_name
        self.seed = seed
        self.public = public
        self.created = created
        self.recovered = recovered
        self.capture_rate = capture_rate
        self.failed: str | None = None
        self.owner_hash = ""
        self.share_hash = ""
        """SHA-256 of the tokens (io.store.token_hash); the manager sets them."""
        self.clock = Clock(speed=speed)
        self.events: list[dict[str, Any]] = []
        self.watchers: set[Watcher] = set()
        self._recordings = recordings
        self._run_count = 0
        self.recording: str | None = None
        self._recorder: Recorder | None = None
        self._lock = asyncio.Lock()
        self._changed = asyncio.Event()
        self._task: asyncio.Task[None] | None = None
        self._scene: dict[str, Any] | None = None
        self._last_capture = -math.inf
        self._step_wall = math.inf
        """s the last batch took a step (steps, frames and recording), in its thread's CPU
        time (a busy machine's waits are not the batch's): whether the next batch runs on the
        event loop (:data:`INLINE_WALL`)."""
        self._disk_checked = -math.inf
        self._last_frame: str | None = None
        """The newest frame sent, for a watcher who joins while the clock stands still."""
        self._on_change = on_change
        self._on_recording = on_recording
        self._disk_low = disk_low
        """True when the disk is nearly full: the recording then stops, closed while there is
        still room for its index, and the session goes on unrecorded."""
        self.history = PlotHistory()
        """The run so far for a joining client's plots: kept as frames come, or read from
        the recording a replay plays (:meth:`_read_history`)."""
        self._history_task: asyncio.Task[None] | None = None
        self.recordings_written: list[str] = []
        """Every recording this session opened (a failed start removes them)."""
        self.start_ns = time.time_ns()
        self.pilot: Pilot | None = getattr(source, "pilot", None)
        """An external controller's channel (session.control); None: none."""
        if self.pilot is not None:
            self.pilot.attach(id, self._publish_event, self._changed.set, self.clock.anchor)

    # --- life ----------------------------------------------------------------------------

    async def start(self) -> None:
        async with self._lock:
            await asyncio.to_thread(self._open_run)
            await asyncio.to_thread(self._stand)
        self.clock.anchor(self.source.t)
        self._task = asyncio.create_task(self._run(), name=f"session {self.id}")
        played = self.source.recording
        if played is not None:
            self._history_task = asyncio.create_task(self._read_history(played.path))

    async def _read_history(self, path: Path) -> None:
        try:
            self.history = await asyncio.to_thread(PlotHistory.read, path)
        except (OSError, ValueError) as exc:
            log.error("history unreadable", extra={"session": self.id, "error": str(exc)})
            return
        self._history_task = None
        self._send_history(self.watchers)

    def _send_history(self, watchers: set[Watcher]) -> None:
        if self._history_task is not None and not self._history_task.done():
            return  # still reading: all watchers get it once read
        texts: dict[bool, str] = {}
        whole = self.source.recording is not None and self.source.duration is not None
        for w in watchers:
            all_of_it = whole and w.whole_history
            if all_of_it not in texts:
                t = self.source.duration if all_of_it else self.source.t
                texts[all_of_it] = _dumps(self.history.message(t or 0.0))
            w.send(texts[all_of_it])

    async def stop(self) -> None:
        for task in (self._task, self._history_task):
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await task
        async with self._lock:
            await self._close_recorder()
        for w in list(self.watchers):
            w.close()
        if self.pilot is not None:
            self.pilot.close()

    def _stand(self) -> None:
        """A recording has a frame where it stands before it plays: the one a watcher sees."""
        if self.source.seekable:
            frame = self.source.seek(self.source.t)
            if frame is not None:
                self._last_frame = _dumps(frame)

    def _open_run(self) -> None:
        """Start a recording for the source's run (simulated sources only: a replay is one)."""
        self._scene = self.source.scene()
        recorded = self.source.recorded_events()
        if recorded is not None:
            self.events = list(recorded)
            start = self.source.start_ns
            self.start_ns = start if start is not None else time.time_ns()
            return
        self.start_ns = time.time_ns()
        self.history = PlotHistory()
        if self._recordings is None:
            return
        self._run_count += 1
        suffix = "" if self._run_count == 1 else f"-run{self._run_count}"
        name = f"{self.id}{suffix}.mcap"
        self.recordings_written.append(name)
        self._recorder = Recorder(self._recordings / name, self.start_ns)
        self.recording = name
        if self._on_recording is not None:
            self._on_recording(self, name)
        self._recorder.write_hello(Hello.model_validate(self.hello("owner", 20.0)))

    async def _close_recorder(self) -> None:
        # Let go on the loop, where events are published, then close in a thread (closing
        # syncs the file to disk): an event published meanwhile finds no recorder rather
        # than a closed one.
        recorder, self._recorder = self._recorder, None
        if recorder is not None:
            await asyncio.to_thread(recorder.close)

    @property
    def state(self) -> str:
        if self.failed:
            return "failed"
        if self.source.finished:
            return "finished"
        if self.clock.paused:
            return "paused"
        return "starting" if self._last_frame is None and self.source.t == 0.0 else "running"

    def info(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "name": self.name,
            "source": self.source.kind,
            "scenario": self.scenario_name,
            "seed": self.seed,
            "state": self.state,
            "speed": self.clock.speed,
            "t": self.source.t,
            "duration": self.source.duration,
            "outcome": self.source.outcome,
            "recovered": self.recovered,
            "created": self.created,
            "recording": self.recording,
            "link": self.source.link(),
            "controller": self.pilot.status() if self.pilot is not None else None,
        }

    def hello(self, access: str, rate: float) -> dict[str, Any]:
        assert self._scene is not None
        return {
            "type": "hello",
            "session": self.info(),
            "access": access,
            **self._scene,
            "start_ns": self.start_ns,
            "frame_rate": rate,
            "events": self.events,
        }

    # --- the clock -------------------------------------------------------------------------

    async def _run(self) -> None:
        try:
            while True:
                if self.clock.paused or self.source.finished:
                    self._changed.clear()
                    with contextlib.suppress(TimeoutError):
                        await asyncio.wait_for(self._changed.wait(), IDLE_FLUSH)
                    if self._recorder is not None:
                        await asyncio.to_thread(self._recorder.flush)
                    continue
                tick_end = time.monotonic() + TICK
                self._changed.clear()
                pilot = self.pilot
                n = self._steps_due() if pilot is None else pilot.steps_due(self._steps_due)
                if n > 0:
                    await self._advance(n)
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(
                        self._changed.wait(), max(0.0, tick_end - time.monotonic())
                    )
        except asyncio.CancelledError:
            raise
        except Exception as exc:
            self.failed = f"{type(exc).__name__}: {exc}"
            log.exception("session failed", extra={"session": self.id})
            self._publish_event({"t": self.source.t, "kind": "error", "message": self.failed})
            self._publish_state()

    def _steps_due(self) -> int:
        src = self.source
        behind = self.clock.due() - src.t
        most = max(1, math.ceil(MAX_BATCH_WALL * self.clock.speed / src.dt))
        n = math.floor(behind / src.dt + 1e-9)
        if n > most:
            # the flight cannot keep up: run as fast as it can from here
            self.clock.anchor(src.t)
            n = most
        return n

    async def _advance(self, n: int, force_last: bool = False) -> None:
        async with self._lock:
            want_camera = self._camera_watched()
            if n * self._step_wall <= INLINE_WALL and not want_camera:
                made = self._work(n, want_camera)
            else:
                # one hop with the recording in it: recorded in a second hop while the tick
                # goes out, the worker took the interpreter lock from the sending (measured)
                made = await asyncio.to_thread(self._work, n, want_camera)
        if self.pilot is not None:
            self.pilot.flush()  # the tick out at once: a lockstep run waits for its answer
        frames, events = made.texts, made.events
        if frames:
            starting = self._last_frame is None
            self._last_frame = frames[-1][1]
            if starting:
                self._publish_state()  # starting → running
        # a lockstep run goes at its controller's pace: watchers get frames by that speed
        speed = self.clock.speed if self.pilot is None else max(self.clock.speed, self.pilot.pace)
        for t, text in frames:
            for w in self.watchers:
                w.offer_frame(t, text, speed)
        if (force_last or self.clock.paused) and frames:
            # a step, or the batch in flight when a pause came: every watcher sees where the
            # clock stopped, whatever its rate kept
            for w in self.watchers:
                w.show_frame(frames[-1][1])
        for event in events:
            self._publish_event(event, record=False)
        self._offer_images(made.images)
        if self.source.finished:
            async with self._lock:
                await self._close_recorder()
            self._publish_state()

    def _work(self, n: int, want_camera: bool) -> _Made:
        """In the worker thread: step the source, stamp and record what it made."""
        src = self.source
        began = time.thread_time()
        frames, events = src.step(n)
        made = _Made(frames, events)
        stamp = time.time_ns()
        keep = src.recording is None  # a replay's history is its recording's
        for frame in frames:
            frame["log_time"] = self._ns(frame["t"])
            frame["wall_time"] = stamp
            if keep:
                self.history.add(frame)
            data = orjson.dumps(frame)
            made.data.append(data)
            made.texts.append((frame["t"], data.decode()))
        for event in events:
            self._stamp(event)
        # taken whether or not they are recorded: a source keeps them until taken (a session
        # whose recording stopped on a full disk grew by 300 kB an image at 10 Hz)
        made.raw = src.raw_messages()
        made.camera = src.camera_messages()
        if want_camera and src.t - self._last_capture >= 1.0 / self.capture_rate - 1e-9:
            made.images = self._capture()
        self._record(made)
        self._step_wall = (time.thread_time() - began) / max(1, n)
        return made

    def _record(self, made: _Made) -> None:
        """In the worker thread: write what a step made to the recording."""
        recorder = self._recorder
        if recorder is None:
            return
        now = time.monotonic()
        due = now - self._disk_checked >= DISK_CHECK
        if due:
            self._disk_checked = now
        if due and self._disk_low is not None and self._disk_low():
            self._recorder = None
            recorder.close()
            message = "recording stopped at this time: the server's disk is nearly full"
            made.events.append(
                self._stamp({"t": self.source.t, "kind": "error", "message": message})
            )
            log.error("recording stopped: disk full", extra={"session": self.id})
            return
        for frame, data in zip(made.frames, made.data, strict=True):
            # recorded as sent: the sources make their frames to the protocol (the tests hold
            # them to its schema), no model need check each one again
            recorder.write_frame_json(frame, data)
        for event in made.events:
            recorder.write_event(Event.model_validate(event))
        for log_time, data in made.raw:
            recorder.write_raw(log_time, data)
        for header, jpeg in made.camera:
            header["log_time"] = self._ns(header["t"])
            recorder.write_camera(CameraHeader.model_validate(header), jpeg)

    def _capture(self) -> list[bytes]:
        """The camera image for watchers at the source's time: none or one message."""
        images = self._shot()
        if images:
            self._last_capture = self.source.t
        return images

    def _shot(self) -> list[bytes]:
        shot = self.source.camera()
        if shot is None:
            return []
        header, jpeg = shot
        header["log_time"] = self._ns(header["t"])
        return [camera_message(header, jpeg)]

    def _camera_watched(self) -> bool:
        return any(w.camera for w in self.watchers)

    def _offer_images(self, images: list[bytes]) -> None:
        for message in images:
            for w in self.watchers:
                if w.camera:
                    w.offer_image(message)

    def _ns(self, t: float) -> int:
        return self.start_ns + round(t * 1e9)

    def _stamp(self, event: dict[str, Any]) -> dict[str, Any]:
        event.setdefault("type", "event")
        event.setdefault("data", {})
        event["log_time"] = self._ns(event["t"])
        return event

    # --- fan-out ---------------------------------------------------------------------------

    def _publish_event(self, event: dict[str, Any], record: bool = True) -> None:
        """Every event reaches every watcher and the list a new watcher's hello carries."""
        self._stamp(event)
        if record and self._recorder is not None:
            self._recorder.write_event(Event.model_validate(event))
        self.events.append(event)
        text = _dumps(event)
        for w in self.watchers:
            w.send(text)
        if self._on_change is not None:
            self._on_change(self)

    def _publish_state(self) -> None:
        text = _dumps({"type": "state", "session": self.info()})
        for w in self.watchers:
            w.send(text)
        if self._on_change is not None:
            self._on_change(self)

    def watch(self, access: str, rate: float, whole_history: bool = False) -> Watcher:
        """A new watcher, its hello and the newest frame already queued (a paused session's
        frames would otherwise only come when someone resumes it)."""
        w = Watcher(rate=rate, access=access, next_t=self.source.t, whole_history=whole_history)
        self.greet(w)
        if self._last_frame is not None:
            w.show_frame(self._last_frame)
        self.watchers.add(w)
        return w

    def greet(self, w: Watcher) -> None:
        """A hello for the watcher as it is now (on joining, a restart, a new token), and
        the run so far for its plots."""
        w.send(_dumps(self.hello(w.access, w.rate)))
        self._send_history({w})

    async def subscribe(self, w: Watcher, camera: bool) -> None:
        """Camera images on or off. On while the clock stands (paused, ended, a recovered
        run): the image of now at once, since no new one comes until the clock moves."""
        w.camera = camera
        if not camera or not (self.clock.paused or self.source.finished):
            return
        async with self._lock:
            images = await asyncio.to_thread(self._still)
        for message in images:
            w.offer_image(message)

    def _still(self) -> list[bytes]:
        """In the worker thread: the camera image at the source's time (a recording's last
        before it), without counting it as a capture."""
        played = self.source.recording
        if played is None:
            return self._shot()
        recorded = played.camera_at(self.source.t)
        if recorded is None:
            return []
        return [camera_message(recorded[0].model_dump(mode="json"), recorded[1])]

    async def show(self, w: Watcher, t: float) -> None:
        """Start a watcher at time t of a recording (a share link's ?t=): it sees the frame
        there until the session's own clock moves on."""
        at = self.source.recording
        if at is None:
            return
        frame = await asyncio.to_thread(at.frame_at, t)
        if frame is not None:
            w.show_frame(_dumps(frame.model_dump(mode="json")))

    def unwatch(self, w: Watcher) -> None:
        self.watchers.discard(w)
        w.close()

    # --- controls --------------------------------------------------------------------------

    async def control(self, req: ControlRequest) -> None:
        action = req.action
        if self.failed and action != "restart":
            raise SessionError("session_failed", f"session {self.id} failed: {self.failed}")
        if action == "pause":
            self.clock.paused = True
            if self._last_frame is not None:
                for w in self.watchers:
                    w.show_frame(self._last_frame)
        elif action == "resume":
            if self.source.finished:
                raise SessionError("finished", "the run has ended: restart it (or seek)")
            self.clock.paused = False
            self.clock.anchor(self.source.t)
        elif action == "speed":
            if req.speed is None:
                raise SessionError("missing_speed", "speed: give a time factor 0.1-100", 422)
            self.clock.speed = req.speed
            self.clock.anchor(self.source.t)
        elif action == "step":
            if not self.clock.paused:
                raise SessionError("not_paused", "pause the session before stepping it")
            if self.source.finished:
                raise SessionError("finished", "the run has ended: nothing left to step")
            await self._advance(req.steps, force_last=True)
        elif action == "restart":
            await self._restart()
        elif action == "seek":
            await self._seek(req.t)
        self._publish_control(req)

    def _publish_control(self, req: ControlRequest) -> None:
        detail: dict[str, object] = {"action": req.action}
        if req.action == "speed":
            detail["speed"] = req.speed
        if req.action == "seek":
            detail["t"] = req.t
        words = {"speed": f"speed {req.speed:g}×" if req.speed else "speed", "seek": "seek"}
        message = words.get(req.action, req.action)
        if req.action == "seek" and req.t is not None:
            message = f"seek to {req.t:.2f} s"
        self._publish_event(
            {"t": self.source.t, "kind": "control", "message": message, "data": detail}
        )
        self._publish_state()
        self._changed.set()

    async def _restart(self) -> None:
        async with self._lock:
            await self._close_recorder()
            await asyncio.to_thread(self.source.begin)
            self.failed = None
            self.events = []
            self._last_capture = -math.inf
            self._last_frame = None
            await asyncio.to_thread(self._open_run)
            await asyncio.to_thread(self._stand)
        self.clock.anchor(0.0)
        for w in self.watchers:
            w.rewind(0.0)
            self.greet(w)

    async def _seek(self, t: float | None) -> None:
        if not self.source.seekable:
            raise SessionError("not_seekable", f"a {self.source.kind} session cannot seek")
        if t is None:
            raise SessionError("missing_t", "seek: give t, the time in seconds to go to", 422)
        async with self._lock:
            frame = await asyncio.to_thread(self.source.seek, t)
            images = await asyncio.to_thread(self._capture) if self._camera_watched() else []
        self.clock.anchor(self.source.t)
        for w in self.watchers:
            w.rewind(self.source.t)
        self._send_history(self.watchers)
        if frame is not None:
            text = self._last_frame = _dumps(frame)
            for w in self.watchers:
                w.show_frame(text)
        self._offer_images(images)

    async def apply(self, parameters: Parameters) -> dict[str, Any]:
        """Change the current's bounds or the autopilot from the next control tick."""
        if not self.source.tunable:
            raise SessionError(
                "not_tunable", f"a {self.source.kind} session has no parameters to change"
            )
        if parameters.current is None and parameters.autopilot is None:
            raise SessionError("empty", "parameters: give current and/or autopilot", 422)
        async with self._lock:
            t = await asyncio.to_thread(self.source.apply, parameters)
        changed = [k for k in ("current", "autopilot") if getattr(parameters, k) is not None]
        event = {
            "t": t,
            "kind": "parameters",
            "message": f"{' and '.join(changed)} changed from {t:.2f} s",
            "data": parameters.model_dump(mode="json", exclude_none=True),
        }
        self._publish_event(event)
        return event
