"""The sessions of one server: create, find, authorise, restore after a restart, delete; and
the recordings they leave, with the access of what made them.

After a restart every stored session comes back as a replay of its recording, with its id
and its tokens, so a share link keeps working; a recording its writer never finished (the
server was killed) is recovered first and the session marked recovered.

Every request that fails leaves the manager as it was: a session is registered only once it
has started and been stored, and whatever a failed start wrote is removed.
"""

import asyncio
import contextlib
import errno
import json
import logging
import os
import re
import secrets
import shutil
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Protocol

from pydantic import ValidationError

from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.presets import apply_overrides, preset
from uuvtwin.io.protocol import CreateReplay, CreateSession
from uuvtwin.io.recording import (
    Recording,
    RecordingError,
    check_bounded,
    is_complete,
    recover,
)
from uuvtwin.io.store import RecordingRow, SessionRow, Store, token_hash
from uuvtwin.live.links import LinkSpec
from uuvtwin.session.control import Pilot
from uuvtwin.session.control_links import Listeners, listen, parse_listen
from uuvtwin.session.live import LiveSource
from uuvtwin.session.replay import ReplaySource
from uuvtwin.session.session import Session, SessionError, Source
from uuvtwin.session.simulated import SimulatedSource

log = logging.getLogger("uuvtwin.sessions")

RECORDING_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,120}\.mcap$")
"""What a recording's name may be: no separators, no leading dot, so no client-given name can
point outside the recordings folder."""
SEABED_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,120}\.(raw|r16|asc|npy)$")
"""What a seabed's name may be: a file directly in the operator's seabeds folder."""
DEMO = CreateSession(
    scenario="docking", seed=1, name="Demo docking (seed 1)", public=True, overrides={}
)
GiB = 2**30
MiB = 2**20


@dataclass
class Settings:
    data: Path
    """Where the SQLite file lives."""
    recordings: Path
    frame_rate: float = 20.0
    """Hz, the decimated stream a client gets unless it asks for another rate."""
    demo: bool = True
    """Create the demo docking session when the store is empty (the first start)."""
    max_upload: int = 2 * GiB
    """bytes, largest recording or field log a client may upload (a 2 GB log fits)."""
    max_running: int = 16
    """Simulated sessions that may run at once (each may take a core at 100×)."""
    max_sessions: int = 64
    """Sessions of any kind (simulated, replays, live) the server holds at once: each replay
    keeps its recording open."""
    max_duration: float = 3600.0
    """s, the longest simulated run a request may ask for (a run's trace is allocated whole:
    about 0.5 kB a step, 90 MB an hour at 50 Hz)."""
    disk_budget: int = 20 * GiB
    """bytes the recordings folder may hold; past it the oldest recordings that no session
    uses are removed first, and a write that still does not fit is refused (507)."""
    min_free: int = 256 * MiB
    """bytes the disk must keep free: below it health says so and writes are refused (507)."""
    runs_kept: int = 3
    """Recordings kept per session: a restart starts a new one and the oldest goes."""
    seabeds: Path | None = None
    """The operator's folder of heightmaps a scenario may name (``--seabeds DIR``)."""
    max_seabed: int = 64 * MiB
    """bytes, the largest heightmap file read from the seabeds folder."""
    links: tuple[LinkSpec, ...] = ()
    """The operator's telemetry links (``--link``, ``--config``): a live session each."""
    controls: tuple[tuple[str, str], ...] = ()
    """The operator's control channels (``--control NAME=URL``): serial lines and sockets on
    any address, where a controller's owner token says which session it flies."""


def _tokens() -> tuple[str, str]:
    # 32 bytes = 256 bits each, URL-safe: they travel in paths
    return secrets.token_urlsafe(32), secrets.token_urlsafe(32)


def _disk_full(exc: OSError) -> bool:
    return exc.errno in (errno.ENOSPC, errno.EDQUOT)


def disk_full_error(what: str) -> SessionError:
    return SessionError("disk_full", f"{what}: the server's disk is full", 507)


class Held(Protocol):
    """What access is decided on: a session, a recording, a campaign."""

    public: bool
    owner_hash: str
    share_hash: str


def grants(row: Held, token: str | None) -> str | None:
    """owner, viewer, or None: what a token (or none) may do with a session, a recording or
    a campaign."""
    if token:
        h = token_hash(token)
        if secrets.compare_digest(h, row.owner_hash):
            return "owner"
        if secrets.compare_digest(h, row.share_hash):
            return "viewer"
    return "viewer" if row.public else None


def owner_pilot(session: Session) -> Callable[[str], Pilot | None]:
    """What a controller's token flies: the session's pilot for its owner token."""
    return lambda token: session.pilot if grants(session, token) == "owner" else None


def private_error(what: str, token: str | None) -> SessionError:
    if not token:
        detail = f"{what} is private: give its owner or share token"
        return SessionError("unauthorized", detail, 401)
    return SessionError("forbidden", f"this token does not open {what}", 403)


class Manager:
    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.sessions: dict[str, Session] = {}
        settings.data.mkdir(parents=True, exist_ok=True)
        settings.recordings.mkdir(parents=True, exist_ok=True)
        self.store = Store(settings.data / "uuvtwin.sqlite")
        self._controls: Listeners | None = None

    # --- life --------------------------------------------------------------------------------

    async def start(self) -> None:
        """Restore the stored sessions (an app may be started again after a stop)."""
        if self.store.closed:
            self.store = Store(self.settings.data / "uuvtwin.sqlite")
        self._clean_partials()
        rows = self.store.all()
        if self.store.read_only:
            log.error(
                "the disk is full: sessions come back, and nothing is stored until a restart "
                "with room",
                extra={"data": str(self.settings.data)},
            )
        else:
            self._adopt_recordings(rows)
        for row in rows:
            try:
                await self._restore(row)
            except OSError as exc:
                # a full disk must not stop the others coming back (they are read-only now)
                log.error(
                    "session could not be restored",
                    extra={"session": row.id, "error": str(exc)},
                )
        for spec in self.settings.links:
            await self.add_live(spec)
        self._controls = Listeners()
        for name, url in self.settings.controls:
            address = await self._controls.open(url, self._pilot_for, operator=True)
            log.info("control channel open", extra={"control": name, "address": address})
        if not rows and self.settings.demo:
            try:
                demo, owner, _share = await self.create(DEMO)
            except SessionError as exc:
                log.error("demo session not created", extra={"error": exc.detail})
                return
            # public: anyone may watch; the owner token, which controls it, goes to a file
            # only the operator can read (no token is ever logged)
            where = self.settings.data / "demo-owner-token"
            where.write_text(owner + "\n")
            where.chmod(0o600)
            log.info(
                "demo session ready",
                extra={"session": demo.id, "public": True, "owner_token_file": str(where)},
            )

    async def add_live(self, spec: LinkSpec) -> Session:
        """A declared link as a live session from the server's start: public (anyone may
        watch it on the sessions page), owned by the operator, whose owner token goes to a
        file only they can read. Its earlier runs come back as replays of their recordings."""
        source = LiveSource(spec)
        owner, share = _tokens()
        row = SessionRow(
            id=secrets.token_hex(8),
            name=spec.name,
            source="live",
            scenario=spec.name,
            scenario_json=None,
            seed=None,
            public=True,
            owner_hash=token_hash(owner),
            share_hash=token_hash(share),
            created=time.time(),
        )
        session = self._session(row, source, recordings=self.settings.recordings)
        await self._launch(session, row)
        source.start()
        where = self.settings.data / f"live-{spec.name}-owner-token"
        where.write_text(owner + "\n")
        where.chmod(0o600)
        log.info(
            "live session ready",
            extra={"session": row.id, "link": spec.name, "owner_token_file": str(where)},
        )
        return session

    def _pilot_for(self, token: str) -> Pilot | None:
        """The externally controlled session an owner token flies (the operator's channels)."""
        for session in self.sessions.values():
            if session.pilot is not None and grants(session, token) == "owner":
                return session.pilot
        return None

    async def stop(self) -> None:
        if self._controls is not None:
            self._controls.close()
        for session in list(self.sessions.values()):
            try:
                await session.stop()
                self._save(session)
            except (OSError, RecordingError) as exc:
                # a full disk fails the last chunk's write: the file is recovered on restart
                log.error(
                    "session did not stop cleanly",
                    extra={"session": session.id, "error": str(exc)},
                )
        self.sessions.clear()
        self.store.close()

    def _clean_partials(self) -> None:
        """Uploads and recoveries a kill interrupted leave hidden files: never of use."""
        for path in self.settings.recordings.iterdir():
            hidden_upload = path.name.startswith(".") and path.name.endswith(".part")
            if hidden_upload or path.name.endswith(".recovering"):
                with contextlib.suppress(OSError):
                    path.unlink()
                    log.warning("partial file removed", extra={"file": path.name})

    def _adopt_recordings(self, rows: list[SessionRow]) -> None:
        """Give every recording on disk a row: a session's runs take its access; a file the
        operator put in the folder by hand is public (the folder is theirs)."""
        known = {r.name for r in self.store.recordings()}
        by_id = {row.id: row for row in rows}
        for path in self._files():
            if path.name in known:
                continue
            stem = path.name.removesuffix(".mcap")
            owner = by_id.get(stem.split("-run")[0])
            entry = self._describe(path)
            if owner is not None:
                record = RecordingRow(
                    name=path.name,
                    session=owner.id,
                    public=owner.public,
                    owner_hash=owner.owner_hash,
                    share_hash=owner.share_hash,
                    created=path.stat().st_mtime,
                    title=owner.name,
                    source=owner.source,
                    scenario=owner.scenario,
                    outcome=owner.outcome,
                    **entry,
                )
            else:
                nobody = token_hash(secrets.token_urlsafe(32))
                record = RecordingRow(
                    name=path.name,
                    session=None,
                    public=True,
                    owner_hash=nobody,
                    share_hash=token_hash(secrets.token_urlsafe(32)),
                    created=path.stat().st_mtime,
                    title=stem,
                    source="file",
                    **entry,
                )
            self.store.add_recording(record)

    def _describe(self, path: Path) -> dict[str, Any]:
        """size, duration and complete of a file the server did not write itself."""
        size = path.stat().st_size
        if not is_complete(path):
            return {"size": size, "duration": None, "complete": False}
        try:
            check_bounded(path, self._decompressed_limit(size))
            with Recording(path) as r:
                return {"size": size, "duration": r.duration, "complete": True}
        except (RecordingError, OSError):
            return {"size": size, "duration": None, "complete": False}

    async def _restore(self, row: SessionRow) -> None:
        if row.recording is None:
            log.warning("session without recording dropped", extra={"session": row.id})
            self.store.delete(row.id)
            return
        path = self.settings.recordings / row.recording
        if not path.is_file() or path.is_symlink():
            log.warning(
                "recording missing; session dropped",
                extra={"session": row.id, "recording": row.recording},
            )
            self.store.delete(row.id)
            return
        recovered = row.recovered
        if not is_complete(path):
            try:
                report = recover(path)
            except (RecordingError, OSError) as exc:
                log.error(
                    "recording could not be recovered",
                    extra={"session": row.id, "recording": row.recording, "error": str(exc)},
                )
                return
            recovered = True
            self.store.update(row.id, recovered=True)
            self.store.update_recording(row.recording, **self._describe(path))
            log.warning(
                "recording recovered",
                extra={
                    "session": row.id,
                    "recording": row.recording,
                    "messages": report.messages,
                },
            )
        try:
            source = ReplaySource(path)
        except (RecordingError, OSError) as exc:
            log.error("recording unreadable", extra={"session": row.id, "error": str(exc)})
            return
        # the run stood at its recording's end when the server went: the view stays there
        source.seek(source.duration or 0.0)
        session = self._session(row, source, recordings=None, recovered=recovered)
        session.recording = row.recording
        session.clock.paused = True
        await session.start()
        self.sessions[row.id] = session

    # --- create ------------------------------------------------------------------------------

    def scenario(self, req: CreateSession) -> Scenario:
        """The preset with the request's overrides; ValueError naming the bad field. A
        request never names a server path: a seabed file is a name in the seabeds folder."""
        base = preset(req.scenario)
        assignments = [f"{path}={json.dumps(value)}" for path, value in req.overrides.items()]
        try:
            scenario = apply_overrides(base, assignments)
        except ValidationError as exc:
            first = exc.errors()[0]
            where = ".".join(str(p) for p in first["loc"])
            raise ValueError(f"overrides: {where}: {first['msg']}") from None
        if not scenario.duration <= self.settings.max_duration:
            raise ValueError(
                f"overrides: duration: {scenario.duration:g} s is longer than this server's "
                f"limit of {self.settings.max_duration:g} s"
            )
        seabed = scenario.environment.seabed
        if seabed.source == "file" and seabed.path != base.environment.seabed.path:
            path = self.seabed_path(seabed.path or "")
            scenario = apply_overrides(scenario, [f"environment.seabed.path={json.dumps(path)}"])
        return scenario

    def seabeds(self) -> list[dict[str, Any]]:
        """The heightmaps a scenario may name (environment.seabed.path = NAME)."""
        folder = self.settings.seabeds
        if folder is None or not folder.is_dir():
            return []
        return [
            {"name": p.name, "size": p.stat().st_size}
            for p in sorted(folder.iterdir())
            if SEABED_NAME.fullmatch(p.name) and p.is_file() and not p.is_symlink()
        ]

    def seabed_path(self, name: str) -> str:
        folder = self.settings.seabeds
        listed = {s["name"]: s["size"] for s in self.seabeds()}
        if name not in listed or folder is None:
            offered = ", ".join(listed) or "none: the server was started without --seabeds"
            raise ValueError(
                f"overrides: environment.seabed.path: {name[:80]!r} is not one of this "
                f"server's seabeds (GET /api/seabeds: {offered})"
            )
        if listed[name] > self.settings.max_seabed:
            raise ValueError(
                f"overrides: environment.seabed.path: {name} is over the "
                f"{self.settings.max_seabed // MiB} MiB limit for heightmaps"
            )
        return str(folder / name)

    def _room_for_session(self, simulated: bool) -> None:
        if len(self.sessions) >= self.settings.max_sessions:
            raise SessionError(
                "too_many_sessions",
                f"the server holds {len(self.sessions)} sessions, the most it allows: delete "
                "one of yours first",
                429,
            )
        running = [
            s
            for s in self.sessions.values()
            if s.source.kind == "simulated" and not s.source.finished
        ]
        if simulated and len(running) >= self.settings.max_running:
            raise SessionError(
                "too_many_sessions",
                f"{len(running)} simulated sessions are running, the most this server allows: "
                "delete one or wait for one to finish",
                429,
            )

    async def create(self, req: CreateSession) -> tuple[Session, str, str]:
        self._room_for_session(simulated=True)
        scenario = self.scenario(req)
        self.check_disk("create a session", 0)
        # drawing the run's current, waves and seabed takes a few hundred ms: off the loop
        for url in req.control.listen:
            parse_listen(url)  # ValueError: the request's mistake, before anything opens
        try:
            source = await asyncio.to_thread(
                SimulatedSource, scenario, req.seed, req.publish, req.control
            )
        except ValueError as exc:
            # a heightmap's error names its file: the caller gave, and sees, only its name
            folder = self.settings.seabeds
            detail = str(exc).replace(f"{folder}{os.sep}", "") if folder else str(exc)
            raise ValueError(detail) from None
        owner, share = _tokens()
        row = SessionRow(
            id=secrets.token_hex(8),
            name=req.name or f"{req.scenario} seed {req.seed}",
            source="simulated",
            scenario=req.scenario,
            scenario_json=scenario.model_dump_json(),
            seed=req.seed,
            public=req.public,
            owner_hash=token_hash(owner),
            share_hash=token_hash(share),
            created=time.time(),
        )
        session = self._session(row, source, recordings=self.settings.recordings)
        session.clock.speed = req.speed
        if session.pilot is not None and req.control.listen:
            await listen(session.pilot, req.control.listen, owner_pilot(session))
        await self._launch(session, row)
        log.info(
            "session created",
            extra={"session": row.id, "scenario": req.scenario, "seed": req.seed},
        )
        return session, owner, share

    async def create_replay(
        self, name: str, req: CreateReplay, token: str | None
    ) -> tuple[Session, str, str]:
        self._room_for_session(simulated=False)
        record, path = self.recording_for(name, token)
        if req.public and not record.public:
            raise SessionError(
                "private_recording",
                f"recording {name} is private: a replay of it cannot be public",
                403,
            )
        if not is_complete(path):
            raise SessionError(
                "recording_unfinished",
                f"recording {name} is still being written (or was never finished)",
            )
        try:
            source = await asyncio.to_thread(ReplaySource, path)
        except RecordingError as exc:
            raise SessionError("bad_recording", str(exc).replace(str(path), name), 422) from None
        owner, share = _tokens()
        row = SessionRow(
            id=secrets.token_hex(8),
            name=req.name or f"replay of {record.title or name}",
            source="replay",
            scenario=name,
            scenario_json=None,
            seed=None,
            public=req.public,
            owner_hash=token_hash(owner),
            share_hash=token_hash(share),
            created=time.time(),
            recording=name,
            recovered=source.recording.recovered,
        )
        session = self._session(row, source, recordings=None, recovered=row.recovered)
        session.recording = name
        session.clock.paused = True
        try:
            await self._launch(session, row)
        except BaseException:
            source.recording.close()
            raise
        return session, owner, share

    async def _launch(self, session: Session, row: SessionRow) -> None:
        """Start and store a new session, registering it only when both worked; a failure
        stops it and removes every file it wrote."""
        try:
            await session.start()
            row.recording = session.recording
            self.store.add(row)
        except BaseException as exc:
            with contextlib.suppress(Exception):
                await session.stop()
            if row.source == "simulated":
                for name in session.recordings_written:
                    self._remove_recording(name)
            self.store.delete(row.id)
            if isinstance(exc, OSError) and _disk_full(exc):
                raise disk_full_error("create a session") from None
            raise
        self.sessions[row.id] = session

    def _session(
        self, row: SessionRow, source: Source, *, recordings: Path | None, recovered: bool = False
    ) -> Session:
        capture = 25.0
        if isinstance(source, SimulatedSource):
            capture = source.scenario.sensors.camera.capture_rate
        session = Session(
            row.id,
            row.name,
            source,
            scenario_name=row.scenario,
            seed=row.seed,
            public=row.public,
            created=row.created,
            recordings=recordings,
            recovered=recovered,
            capture_rate=capture,
            on_change=self._save,
            on_recording=self._recording_opened,
            disk_low=self._disk_low,
        )
        session.owner_hash = row.owner_hash
        session.share_hash = row.share_hash
        return session

    def _recording_opened(self, session: Session, name: str) -> None:
        """A session's run opened a new recording: it takes the session's access, and runs
        past the newest ``runs_kept`` of this session go."""
        self.store.add_recording(
            RecordingRow(
                name=name,
                session=session.id,
                public=session.public,
                owner_hash=session.owner_hash,
                share_hash=session.share_hash,
                created=time.time(),
                title=session.name,
                source=session.source.kind,
                scenario=session.scenario_name,
            )
        )
        runs = [r for r in self.store.recordings() if r.session == session.id and r.name != name]
        for old in runs[: max(0, len(runs) - (self.settings.runs_kept - 1))]:
            self._remove_recording(old.name)

    def _save(self, session: Session) -> None:
        """Keep the rows in step with what a restart and the recordings list need: the
        session's newest recording and outcome, and each of its recordings' size, and once
        closed, duration."""
        if session.id not in self.sessions or self.store.read_only:
            return
        outcome = session.source.outcome
        self.store.update(session.id, recording=session.recording, outcome=outcome)
        for name in session.recordings_written:
            record = self.store.recording(name)
            if record is None or record.complete:
                continue
            path = self.settings.recordings / name
            with contextlib.suppress(OSError, RecordingError):
                complete = is_complete(path)
                duration = None
                if complete:
                    with Recording(path) as r:
                        duration = r.duration
                self.store.update_recording(
                    name,
                    size=path.stat().st_size,
                    complete=complete,
                    duration=duration,
                    outcome=outcome if name == session.recording else record.outcome,
                )

    # --- find and authorise ------------------------------------------------------------------

    def get(self, id: str) -> Session:
        session = self.sessions.get(id)
        if session is None:
            raise SessionError("not_found", f"no session {id!r}", 404)
        return session

    def access(self, session: Session, token: str | None) -> str | None:
        """owner, viewer, or None (no right to watch)."""
        return grants(session, token)

    def visible(self, id: str, token: str | None) -> Session:
        """The session, if the token (or none, for a public one) may watch it."""
        session = self.get(id)
        if self.access(session, token) is None:
            raise private_error(f"session {id}", token)
        return session

    def require_owner(self, session: Session, token: str | None) -> None:
        if not token:
            raise SessionError("unauthorized", "this needs the session's owner token (Bearer)", 401)
        if self.access(session, token) != "owner":
            raise SessionError("forbidden", "only the session's owner may do this", 403)

    def listed(self, token: str | None) -> list[Session]:
        """The public sessions and those the token opens."""
        return [s for s in self.sessions.values() if self.access(s, token) is not None]

    def by_share(self, token: str) -> Session:
        row = self.store.by_share_hash(token_hash(token))
        if row is None or row.id not in self.sessions:
            raise SessionError("link_expired", "no session has this share link (any more)", 404)
        return self.sessions[row.id]

    async def delete(self, session: Session, keep_recordings: bool = False) -> list[str]:
        """Stop and forget a session; its recordings go too unless kept (they keep its
        tokens' access). The names of the recordings removed."""
        await session.stop()
        self.sessions.pop(session.id, None)
        self.store.delete(session.id)
        removed: list[str] = []
        if not keep_recordings and session.source.kind != "replay":
            for record in self.store.recordings():
                if record.session == session.id:
                    self._remove_recording(record.name)
                    removed.append(record.name)
        log.info(
            "session deleted",
            extra={"session": session.id, "recordings_removed": len(removed)},
        )
        return removed

    # --- recordings ----------------------------------------------------------------------------

    def _files(self) -> Iterator[Path]:
        """The recordings folder's files that may be recordings: no symlinks (a link placed
        there must not make the server read elsewhere), no hidden files."""
        for path in sorted(self.settings.recordings.iterdir()):
            if RECORDING_NAME.fullmatch(path.name) and not path.is_symlink() and path.is_file():
                yield path

    def recording_path(self, name: str) -> Path:
        if not RECORDING_NAME.fullmatch(name):
            raise SessionError(
                "bad_name",
                f"recording name {name!r}: letters, digits, '.', '_', '-' ending in .mcap",
                422,
            )
        path = self.settings.recordings / name
        if path.is_symlink() or not path.is_file():
            raise SessionError("not_found", f"no recording {name!r}", 404)
        return path

    def recording_for(self, name: str, token: str | None) -> tuple[RecordingRow, Path]:
        """A recording's row and file, if the token (or none, for a public one) opens it."""
        path = self.recording_path(name)
        record = self.store.recording(name)
        if record is None:
            raise SessionError("not_found", f"no recording {name!r}", 404)
        if grants(record, token) is None:
            raise private_error(f"recording {name}", token)
        return record, path

    def recordings(self, token: str | None) -> list[dict[str, Any]]:
        """The recordings the token may see, from the store: listing opens no file."""
        in_use = {s.recording: s.id for s in self.sessions.values() if s.recording}
        out = []
        for r in self.store.recordings():
            if grants(r, token) is None:
                continue
            out.append(
                {
                    "name": r.name,
                    "size": r.size,
                    "duration": r.duration,
                    "complete": r.complete,
                    "session": r.session if r.session in self.sessions else in_use.get(r.name),
                    "created": r.created,
                    "title": r.title,
                    "source": r.source,
                    "scenario": r.scenario,
                    "outcome": r.outcome,
                }
            )
        return out

    def _remove_recording(self, name: str) -> None:
        with contextlib.suppress(FileNotFoundError):
            (self.settings.recordings / name).unlink()
        self.store.delete_recording(name)

    def delete_recording(self, name: str, token: str | None) -> None:
        record, _ = self.recording_for(name, token)
        if grants(record, token) != "owner":
            if not token:
                raise SessionError("unauthorized", "deleting needs the owner token (Bearer)", 401)
            raise SessionError("forbidden", "only the recording's owner may delete it", 403)
        if any(s.recording == name for s in self.sessions.values()):
            raise SessionError(
                "in_use", f"recording {name} is a session's: delete the session instead"
            )
        self._remove_recording(name)

    # --- disk ----------------------------------------------------------------------------------

    def disk(self) -> dict[str, Any]:
        """What health reports: free bytes, the recordings' bytes and the budget."""
        usage = shutil.disk_usage(self.settings.recordings)
        used = sum(r.size for r in self.store.recordings())
        return {
            "free": usage.free,
            "recordings": used,
            "budget": self.settings.disk_budget,
            "full": usage.free < self.settings.min_free,
        }

    def _disk_low(self) -> bool:
        # half the reserve: what is left is for closing recordings and recovering them
        free = shutil.disk_usage(self.settings.recordings).free
        return free < self.settings.min_free // 2

    def check_disk(self, what: str, incoming: int) -> None:
        """Room for ``incoming`` more bytes: the oldest recordings no session uses go first
        when the budget is exceeded; 507 when there is still no room."""
        if shutil.disk_usage(self.settings.recordings).free - incoming < self.settings.min_free:
            raise disk_full_error(what)
        rows = self.store.recordings()
        # the files' own sizes: a recording being written grows between its rows' updates
        sizes = {p.name: p.stat().st_size for p in self._files()}
        for r in rows:
            r.size = sizes.get(r.name, 0)
        used = sum(sizes.values()) + incoming
        in_use = {s.recording for s in self.sessions.values()}
        for r in rows:  # oldest first
            if used <= self.settings.disk_budget:
                break
            if r.name in in_use or (r.session is not None and r.session in self.sessions):
                continue
            log.warning("recording removed for the disk budget", extra={"recording": r.name})
            self._remove_recording(r.name)
            used -= r.size
        if used > self.settings.disk_budget:
            raise SessionError(
                "over_budget",
                f"{what}: the recordings would take {used // MiB} MiB, over this server's "
                f"budget of {self.settings.disk_budget // MiB} MiB, and all are in use",
                507,
            )

    def _decompressed_limit(self, size: int) -> int:
        # our recordings compress JSON frames about 10 ×; 64 × with 64 MiB of slack leaves
        # room for other writers and none for a bomb
        return 64 * size + 64 * MiB

    def save_upload(self, filename: str | None, data: IO[bytes]) -> tuple[dict[str, Any], str, str]:
        """Keep an uploaded recording under a fresh name once it reads as one; the uploader
        owns it (the tokens, shown once)."""
        self.check_disk("upload", 0)
        stem = re.sub(r"[^A-Za-z0-9_-]+", "-", Path(filename or "upload").stem).strip("-")
        name = f"upload-{secrets.token_hex(4)}-{stem[:60] or 'recording'}.mcap"
        shown = (filename or "upload")[:200]
        final = self.settings.recordings / name
        partial = self.settings.recordings / f".{name}.part"
        written = 0
        try:
            with open(partial, "xb") as out:
                while chunk := data.read(1 << 20):
                    written += len(chunk)
                    if written > self.settings.max_upload:
                        raise SessionError(
                            "too_large",
                            f"upload is over the {self.settings.max_upload // MiB} MiB limit",
                            413,
                        )
                    out.write(chunk)
            self.check_disk("upload", written)
            if not is_complete(partial):
                raise RecordingError(f"{shown}: not a complete MCAP file")
            check_bounded(partial, self._decompressed_limit(written))
            with Recording(partial) as r:
                duration = r.duration
        except (RecordingError, OSError, SessionError) as exc:
            with contextlib.suppress(OSError):
                partial.unlink()
            if isinstance(exc, SessionError):
                raise
            if isinstance(exc, OSError) and _disk_full(exc):
                raise disk_full_error("upload") from None
            if isinstance(exc, OSError):
                raise
            detail = str(exc).replace(str(partial), shown)
            raise SessionError("bad_recording", detail, 422) from None
        os.replace(partial, final)
        owner, share = _tokens()
        self.store.add_recording(
            RecordingRow(
                name=name,
                session=None,
                public=False,
                owner_hash=token_hash(owner),
                share_hash=token_hash(share),
                created=time.time(),
                size=written,
                duration=duration,
                complete=True,
                title=Path(shown).name,
                source="upload",
            )
        )
        info = next(r for r in self.recordings(owner) if r["name"] == name)
        return info, owner, share
