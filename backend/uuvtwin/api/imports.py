"""Field logs uploaded to ``POST /api/recordings``: the upload kept on disk, then the import
(:mod:`uuvtwin.imports.build`) as a job whose progress ``GET /api/imports/{id}`` gives.

A recording of the twin goes on to the manager's ``save_upload`` as before; anything else the
content names a log format of (or that the upload's ``format`` says) is imported. One import
runs at a time: the decoders take a core and the machine's others are the simulations'. It
runs in a child process (:mod:`uuvtwin.imports.child`), followed by a thread, so the server
keeps to its own memory and outlives a decoder's crash; ``DELETE`` on the job and the
server's stop kill it, and an import that ends without its report leaves no recording. The
uploader owns the recording to be (the tokens come with the job's answer); the job itself is
read with the owner token. A failed job answers its ``GET`` with the 422 it ended in, and the
topics and types it found when it held nothing the twin can show.
"""

import logging
import secrets
import shutil
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Annotated, Any

from fastapi import Form

from uuvtwin.imports import detect as formats
from uuvtwin.imports.report import NEEDS, NothingToShowError, UnreadableLogError
from uuvtwin.io.protocol import ImportJob, RecordingInfo
from uuvtwin.io.recording import RecordingError, check_bounded
from uuvtwin.io.store import RecordingRow, token_hash
from uuvtwin.session.manager import Manager, MiB, private_error
from uuvtwin.session.session import SessionError

if TYPE_CHECKING:
    from uuvtwin.imports.child import ImportProcess

log = logging.getLogger("uuvtwin.imports")

MAX_PENDING = 4
"""jobs queued or running at once: more is a 429 (each holds its upload on disk)"""
KEPT = 256
"""finished jobs remembered (the oldest forgotten first)"""
CHUNK = 1 << 20


@dataclass
class ImportForm:
    """What an upload may say besides its file (multipart form fields)."""

    format: str | None = None
    mapping: str | None = None
    """JSON: a CSV's columns (uuvtwin.imports.csv_table.Mapping)"""
    origin: str | None = None
    """LAT,LON in degrees"""
    dock: str | None = None
    """LAT,LON,DEPTH,HEADING_DEG"""


@dataclass
class _Job:
    id: str
    file: str
    format: str
    bytes: int
    owner_hash: str
    share_hash: str
    state: str = "queued"
    fraction: float = 0.0
    decoded: int = 0
    report: dict[str, Any] | None = None
    recording: dict[str, Any] | None = None
    error: dict[str, str] | None = None
    found: dict[str, str] | None = None
    status: int = 200
    finished: float | None = None
    folder: Path = field(default_factory=Path)
    process: "ImportProcess | None" = None
    cancelled: bool = False
    thread: threading.Thread | None = None

    def public(self) -> ImportJob:
        return ImportJob.model_validate(
            {
                "id": self.id,
                "file": self.file,
                "format": self.format,
                "state": self.state,
                "bytes": self.bytes,
                "fraction": self.fraction,
                "decoded": self.decoded,
                "report": self.report,
                "recording": self.recording,
                "error": self.error,
                "found": self.found,
                "needs": NEEDS if self.found is not None else None,
            }
        )


def import_form(
    format: Annotated[
        str | None, Form(description="the log's format (default: found from its content)")
    ] = None,
    mapping: Annotated[str | None, Form(description="JSON: a CSV's columns")] = None,
    origin: Annotated[str | None, Form(description="LAT,LON (degrees): the NED origin")] = None,
    dock: Annotated[
        str | None, Form(description="LAT,LON,DEPTH,HEADING_DEG: the surveyed dock entry")
    ] = None,
) -> ImportForm:
    return ImportForm(format or None, mapping or None, origin or None, dock or None)


def is_recording(upload: IO[bytes], form: ImportForm) -> bool:
    """An MCAP file of the twin's own profile, given as it is: an upload, not an import."""
    if form.format is not None:
        return False
    head = upload.read(len(formats.MCAP_MAGIC))
    upload.seek(0)
    if head != formats.MCAP_MAGIC:
        return False
    profile = formats.mcap_profile(upload)
    upload.seek(0)
    # a header too damaged to name its profile: the recording's checks say what is wrong
    return profile in ("uuvtwin", None)


class Imports:
    def __init__(self, manager: Manager) -> None:
        self.manager = manager
        self.folder = manager.settings.data / "imports"
        # uploads a kill left behind: their jobs went with the process
        shutil.rmtree(self.folder, ignore_errors=True)
        self.jobs: OrderedDict[str, _Job] = OrderedDict()
        self._lock = threading.Lock()
        self._one = threading.Semaphore(1)

    def start(
        self, filename: str | None, upload: IO[bytes], form: ImportForm
    ) -> tuple[ImportJob, str, str]:
        """Keep the upload and queue its import; the job and the recording's tokens. The
        format and the options are checked before: a bad one is a 422 now, not a job."""
        self.manager.check_disk("upload", 0)
        shown = Path(filename or "upload").name[:200] or "upload"
        with self._lock:
            pending = sum(j.state in ("queued", "importing") for j in self.jobs.values())
        if pending >= MAX_PENDING:
            raise SessionError(
                "busy", f"{pending} imports are waiting: retry in a minute", 429, retry_after=60
            )
        _check(form)
        id = secrets.token_hex(8)
        folder = self.folder / id
        folder.mkdir(parents=True)
        path = folder / _safe(shown)
        try:
            written = self._keep(upload, path)
            self.manager.check_disk("import", written)
            fmt = form.format or formats.detect(path)
            if fmt == "recording":
                raise UnreadableLogError(f"{shown} is a recording of the twin: upload it as it is")
            if _is_mcap(path):
                _bounded(path, self.manager._decompressed_limit(written), shown)
        except BaseException as exc:
            shutil.rmtree(folder, ignore_errors=True)
            if isinstance(exc, UnreadableLogError):
                detail = str(exc).replace(path.name, shown)
                raise SessionError("bad_recording", detail, 422) from None
            raise
        owner, share = secrets.token_urlsafe(32), secrets.token_urlsafe(32)
        job = _Job(id, shown, fmt, written, token_hash(owner), token_hash(share), folder=folder)
        job.thread = threading.Thread(
            target=self._run, args=(job, path, form), name=f"import-{id}", daemon=True
        )
        with self._lock:
            self.jobs[id] = job
            self._forget()
        job.thread.start()
        log.info("import queued", extra={"job": id, "format": fmt, "bytes": written})
        return job.public(), owner, share

    def get(self, id: str, token: str | None) -> tuple[ImportJob, int]:
        """The job and the status its GET answers with (422 for one that failed so)."""
        job = self._owned(id, token)
        return job.public(), job.status

    def cancel(self, id: str, token: str | None) -> None:
        """Forget the job: a queued one never starts, a running one's process is killed and
        its thread removes the upload and what was written. A finished job's recording stays
        (it is deleted as any recording is)."""
        job = self._owned(id, token)
        with self._lock:
            job.cancelled = True
            self.jobs.pop(id, None)
            process = job.process
        if process is not None:
            process.kill()
        log.info("import cancelled", extra={"job": id})

    def stop(self) -> None:
        """The server is stopping: every import's process killed, and their threads given
        a moment to remove what was written."""
        with self._lock:
            jobs = list(self.jobs.values())
            for job in jobs:
                job.cancelled = True
        for job in jobs:
            if job.process is not None:
                job.process.kill()
        for job in jobs:
            if job.thread is not None:
                job.thread.join(timeout=10.0)

    def _owned(self, id: str, token: str | None) -> _Job:
        job = self.jobs.get(id)
        if job is None:
            raise SessionError("not_found", f"no import {id!r}", 404)
        if not token or not secrets.compare_digest(token_hash(token), job.owner_hash):
            raise private_error(f"import {id}", token)
        return job

    def _keep(self, upload: IO[bytes], path: Path) -> int:
        limit = self.manager.settings.max_upload
        written = 0
        with open(path, "xb") as out:
            while chunk := upload.read(CHUNK):
                written += len(chunk)
                if written > limit:
                    raise SessionError(
                        "too_large", f"upload is over the {limit // MiB} MiB limit", 413
                    )
                out.write(chunk)
        return written

    def _run(self, job: _Job, path: Path, form: ImportForm) -> None:
        from uuvtwin.imports.build import partial_path, recording_name
        from uuvtwin.imports.child import ImportDiedError, ImportProcess

        def progress(_phase: str, fraction: float, decoded: int) -> None:
            job.fraction, job.decoded = min(1.0, fraction), decoded

        recordings = self.manager.settings.recordings
        name = recording_name(path)
        done = False
        try:
            with self._one:
                with self._lock:
                    if job.cancelled:
                        return
                    job.state = "importing"
                    job.process = process = ImportProcess(
                        path,
                        recordings,
                        name,
                        job.folder,
                        job.format,
                        form.mapping,
                        form.origin,
                        form.dock,
                    )
                log.info("import started", extra={"job": job.id, "pid": process.pid})
                try:
                    report = process.result(progress)
                finally:
                    peak = round(process.peak / MiB)
                    log.info("import ended", extra={"job": job.id, "peak_mib": peak})
            if job.cancelled:
                return
            self._register(job, report)
            done = True
            job.report, job.fraction = report, 1.0
            job.decoded = report["messages"]["decoded"]
            job.state = "done"
        except ImportDiedError as exc:
            if not job.cancelled:
                log.warning("import died", extra={"job": job.id, "output": exc.output[-5:]})
            self._fail(job, 500, "internal", str(exc))
        except NothingToShowError as exc:
            self._fail(job, 422, "nothing_to_show", str(exc).replace(path.name, job.file))
            job.found = exc.found
        except (UnreadableLogError, RecordingError, ValueError) as exc:
            self._fail(job, 422, "unreadable", str(exc).replace(str(path), job.file))
        except SessionError as exc:
            self._fail(job, exc.status, exc.kind, exc.detail)
        except Exception as exc:  # a decoder's bug must not leave the job importing forever
            log.exception("import failed", extra={"job": job.id})
            self._fail(job, 500, "internal", f"the import failed: {type(exc).__name__}")
        finally:
            if not done:  # a killed import's partial file, or a whole one never registered
                partial_path(recordings, name).unlink(missing_ok=True)
                (recordings / name).unlink(missing_ok=True)
            shutil.rmtree(job.folder, ignore_errors=True)
            job.finished = time.time()

    def _register(self, job: _Job, report: dict[str, Any]) -> None:
        name = report["recording"]
        path = self.manager.settings.recordings / name
        row = RecordingRow(
            name=name,
            session=None,
            public=False,
            owner_hash=job.owner_hash,
            share_hash=job.share_hash,
            created=time.time(),
            size=path.stat().st_size,
            duration=report["time"]["duration"],
            complete=True,
            title=job.file,
            source="import",
            scenario=f"import ({job.format})",
        )
        self.manager.store.add_recording(row)
        job.recording = {k: getattr(row, k) for k in RecordingInfo.model_fields}

    def _fail(self, job: _Job, status: int, kind: str, detail: str) -> None:
        job.state, job.status, job.error = "failed", status, {"error": kind, "detail": detail}

    def _forget(self) -> None:
        done = [id for id, j in self.jobs.items() if j.finished is not None]
        for id in done[: max(0, len(self.jobs) - KEPT)]:
            del self.jobs[id]


def _check(form: ImportForm) -> None:
    """The options as the import's process will read them: a bad one is a 422 now."""
    from pydantic import ValidationError

    from uuvtwin.imports.csv_table import Mapping
    from uuvtwin.imports.readers import IMPORTABLE
    from uuvtwin.imports.scene import parse_dock, parse_origin

    if form.format is not None and form.format not in IMPORTABLE:
        raise SessionError(
            "invalid", f"format {form.format!r}: the formats are {', '.join(IMPORTABLE)}", 422
        )
    try:
        if form.mapping:
            Mapping.model_validate_json(form.mapping)
        if form.origin:
            parse_origin(form.origin)
        if form.dock:
            parse_dock(form.dock)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise SessionError("invalid", f"mapping.{where}: {first['msg']}", 422) from None
    except ValueError as exc:
        raise SessionError("invalid", str(exc).replace("--", ""), 422) from None


def _safe(name: str) -> str:
    # the file keeps its name (the recording's is made from it), minus anything path-like
    cleaned = "".join(c if c.isalnum() or c in "._-" else "-" for c in name).lstrip(".")
    return cleaned[:120] or "upload"


def _is_mcap(path: Path) -> bool:
    with open(path, "rb") as f:
        return f.read(len(formats.MCAP_MAGIC)) == formats.MCAP_MAGIC


def _bounded(path: Path, limit: int, shown: str) -> None:
    """A foreign MCAP's chunks declare no more than the limit the server's own uploads
    have: a few kilobytes of zstd may claim gigabytes, each a decoder's CPU time."""
    try:
        check_bounded(path, limit)
    except RecordingError as exc:
        if "chunk compression" in str(exc):
            return  # lz4: at most 255 × the file, and the reader decompresses chunk by chunk
        raise UnreadableLogError(str(exc).replace(str(path), shown)) from None
