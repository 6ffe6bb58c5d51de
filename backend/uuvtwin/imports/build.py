"""A log file -> a recording of the twin in ``recordings/``, and the import's report.

The readings stream through: a small reorder window (topics of a bag interleave a little out
of time order), then the frame builder at a fixed rate on the log's own time axis, then the
recorder. Gaps of more than a second between readings are events on the timeline, with no
frames inside them. The original file goes into the recording as an attachment (with the
options used), so that :func:`rebuild` can redo the import when the decoders improve.
"""

import bisect
import heapq
import itertools
import json
import math
import os
import secrets
import struct
import tempfile
import time
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import orjson
from mcap.opcode import Opcode
from mcap.records import AttachmentIndex

from uuvtwin.core.geodesy import DEFAULT_ORIGIN, Origin
from uuvtwin.core.navigation.modes import ModeSettings
from uuvtwin.imports import readers
from uuvtwin.imports.csv_table import Mapping
from uuvtwin.imports.detect import detect
from uuvtwin.imports.report import NothingToShowError, Report, UnreadableLogError
from uuvtwin.imports.scene import scene
from uuvtwin.imports.topics import Timed
from uuvtwin.io.protocol import Event, Hello
from uuvtwin.io.recording import Recorder
from uuvtwin.live.frames import Dock, FrameBuilder

FRAME_RATE = 10.0
"""Hz, frames of an import on the log's time axis"""
PERIOD = 1.0 / FRAME_RATE
GAP = 1.0
"""s without a reading that is an event on the timeline"""
REORDER = 2.0
"""s: readings are put in time order within this window"""
AGREE = 3
"""readings that agree on a time outvote fewer first ones (one damaged stamp at the start
would otherwise make every later reading look wrong)"""
JUMP = 43_200.0
"""s: a reading this far from the log's running time has a damaged time: dropped"""
TIME_RESOLUTION = 1e-6
"""s: times closer than this are one time (a float of seconds since the epoch resolves
0.24 µs: a reading stamped at a frame's time may come out a hair after it)"""
HEAD = 5000
"""readings looked at for the origin (the first latitude/longitude) before frames begin"""
MEDIA_TYPE = "application/octet-stream"
META = "uuvtwin.import"
"""the metadata record that says how the recording was imported"""

Progress = Callable[[str, float, int], None]
"""(phase, fraction of the file read, messages decoded so far)"""


@dataclass
class Options:
    format: str | None = None
    mapping: Mapping | None = None
    origin: Origin | None = None
    dock: Dock | None = None

    def as_json(self) -> dict[str, Any]:
        return {
            "format": self.format,
            "mapping": None if self.mapping is None else self.mapping.model_dump(mode="json"),
            "origin": None if self.origin is None else list(self.origin),
            "dock": None if self.dock is None else list(vars(self.dock).values()),
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> "Options":
        return cls(
            format=obj.get("format"),
            mapping=None if obj.get("mapping") is None else Mapping.model_validate(obj["mapping"]),
            origin=None if obj.get("origin") is None else Origin(*obj["origin"]),
            dock=None if obj.get("dock") is None else Dock(*obj["dock"]),
        )


@dataclass
class _Span:
    first: float | None = None
    last: float | None = None
    gaps: list[tuple[float, float]] = field(default_factory=list)


def _ordered(stream: Iterator[Timed], report: Report) -> Iterator[Timed]:
    """In time order within :data:`REORDER`; a later one that comes too late takes the time
    already reached; an absurd time (a damaged stamp) is dropped and counted. The first
    readings' times are not trusted alone: if the :data:`AGREE` readings after them agree
    with each other and not with them, those first ones are the damaged ones."""
    heap: list[tuple[float, int, Any]] = []
    n = 0
    running: float | None = None
    out: float | None = None
    far: list[Timed] = []
    """readings far from the first ones' time, while nothing has been given out"""

    def drop(t: float, r: Any) -> None:
        report.problem(_where(r), f"{r.kind}: time {t} is far from the log's ({running})")

    for t, r in stream:
        if not math.isfinite(t):
            drop(t, r)
            continue
        if running is not None and abs(t - running) > JUMP:
            if out is not None or len(heap) >= AGREE:
                drop(t, r)
                continue
            far.append((t, r))
            times = [x for x, _ in far]
            if len(far) < AGREE or max(times) - min(times) > JUMP:
                continue
            first = [(t0, r0) for t0, _, r0 in heap]
            heap.clear()
            running = max(times)
            for t0, r0 in first:
                drop(t0, r0)
            for t0, r0 in far:
                heapq.heappush(heap, (t0, n, r0))
                n += 1
            far.clear()
            continue
        for t0, r0 in far:
            drop(t0, r0)
        far.clear()
        running = t if running is None else max(running, t)
        heapq.heappush(heap, (t, n, r))
        n += 1
        while heap and heap[0][0] < running - REORDER:
            t0, _, r0 = heapq.heappop(heap)
            out = t0 if out is None else max(out, t0)
            yield out, r0
    for t0, r0 in far:
        drop(t0, r0)
    while heap:
        t0, _, r0 = heapq.heappop(heap)
        out = t0 if out is None else max(out, t0)
        yield out, r0


def _where(r: Any) -> str:
    return f"byte {r.offset}" if r.offset is not None else "message"


class _ImportRecorder(Recorder):
    def attach(self, name: str, file: Path, log_time: int) -> None:
        """The file as an attachment, streamed: mcap's ``add_attachment`` takes the data as
        bytes and copies them twice more, three times a log's size in memory."""
        writer = self._writer
        name_b, media_b = name.encode(), MEDIA_TYPE.encode()
        size = file.stat().st_size
        with self._lock:
            assert not writer._Writer__enable_data_crcs  # type: ignore[attr-defined]
            writer._Writer__flush()  # type: ignore[attr-defined]
            stream = self._file
            offset = stream.tell()
            fields = struct.pack("<QQI", log_time, time.time_ns(), len(name_b)) + name_b
            fields += struct.pack("<I", len(media_b)) + media_b + struct.pack("<Q", size)
            length = len(fields) + size + 4
            stream.write(struct.pack("<BQ", Opcode.ATTACHMENT, length) + fields)
            crc = zlib.crc32(fields)
            with open(file, "rb") as f:
                while chunk := f.read(1 << 20):
                    crc = zlib.crc32(chunk, crc)
                    stream.write(chunk)
            stream.write(struct.pack("<I", crc))
            writer._Writer__statistics.attachment_count += 1  # type: ignore[attr-defined]
            writer._Writer__attachment_indexes.append(  # type: ignore[attr-defined]
                AttachmentIndex(
                    offset=offset,
                    length=9 + length,
                    log_time=log_time,
                    create_time=struct.unpack_from("<Q", fields, 8)[0],
                    data_size=size,
                    name=name,
                    media_type=MEDIA_TYPE,
                )
            )

    def metadata(self, name: str, values: dict[str, str]) -> None:
        with self._lock:
            self._writer.add_metadata(name, values)


def extract(recording: Path, index: AttachmentIndex, target: Path) -> None:
    """An attachment's data into ``target``, streamed (the reader would load it whole)."""
    with open(recording, "rb") as f, open(target, "wb") as out:
        f.seek(index.offset + 9 + 8 + 8)
        (n,) = struct.unpack("<I", f.read(4))
        f.seek(n, 1)
        (n,) = struct.unpack("<I", f.read(4))
        f.seek(n, 1)
        (left,) = struct.unpack("<Q", f.read(8))
        if left != index.data_size:
            raise UnreadableLogError(f"{recording.name}: attachment {index.name} is damaged")
        while left:
            chunk = f.read(min(left, 1 << 20))
            if not chunk:
                raise UnreadableLogError(f"{recording.name}: attachment {index.name} is cut short")
            out.write(chunk)
            left -= len(chunk)


def _originals(path: Path) -> list[tuple[str, Path]]:
    """(name in the recording, file): a rosbag2 folder is each of its files."""
    if path.is_dir():
        return [(f"{path.name}/{p.name}", p) for p in sorted(path.iterdir()) if p.is_file()]
    return [(path.name, path)]


def _size(path: Path) -> int:
    return sum(p.stat().st_size for _, p in _originals(path))


def import_file(
    path: Path,
    recordings: Path,
    options: Options | None = None,
    progress: Progress | None = None,
    name: str | None = None,
) -> dict[str, Any]:
    """Import ``path`` (a file or a rosbag2 folder) as a new recording in ``recordings``;
    the report. UnreadableLogError (NothingToShowError) when nothing can be imported: no recording
    is left behind then."""
    options = options or Options()
    fmt = options.format or detect(path)
    report = Report(fmt)
    if fmt in readers.COLUMNS:
        try:
            return _import(path, recordings, options, fmt, report, progress, name)
        except _DisorderedError:
            # out of time order, or a damaged time: the readings one by one put it right
            report = Report(fmt)
    return _import(path, recordings, options, fmt, report, progress, name, columns=False)


def _import(
    path: Path,
    recordings: Path,
    options: Options,
    fmt: str,
    report: Report,
    progress: Progress | None,
    name: str | None,
    columns: bool = True,
) -> dict[str, Any]:
    report.bytes_total = _size(path)
    step = (lambda f: progress("decoding", f, report.decoded)) if progress is not None else None
    source: _Source
    if columns:
        source = _Columns(readers.batches(path, fmt, report, step))
    else:
        source = _Readings(readers.read(path, fmt, report, step, options.mapping), report)
    found = source.head()
    if found is None:
        found_topics = report.topics or {k: "message" for k in report.kinds}
        raise NothingToShowError(path.name, found_topics)
    t0, origin = found
    origin = options.origin or origin or DEFAULT_ORIGIN
    if t0 > 1e9:  # after 2001: a real date
        start_ns = round(t0 * 1e9)
    else:
        start_ns = path.stat().st_mtime_ns
        report.note("the log's clock has no date: t = 0 is the file's modification time")
    name = name or recording_name(path)
    recordings.mkdir(parents=True, exist_ok=True)
    final = recordings / name
    partial = partial_path(recordings, name)
    try:
        span = _write(partial, name, path, fmt, options, origin, start_ns, t0, source)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    os.replace(partial, final)
    return {
        "recording": name,
        **report.as_json(),
        "time": {
            "start_ns": start_ns,
            "first": span.first,
            "last": span.last,
            "duration": (span.last or 0.0) - (span.first or 0.0),
            "gaps": [{"from": a, "to": b} for a, b in span.gaps],
        },
        "origin": {"latitude": origin.lat, "longitude": origin.lon},
    }


def recording_name(path: Path) -> str:
    """A new recording's file name, made from the log's."""
    stem = "".join(c if c.isalnum() or c in "-_" else "-" for c in path.stem)[:60] or "log"
    return f"import-{secrets.token_hex(4)}-{stem}.mcap"


def partial_path(recordings: Path, name: str) -> Path:
    """Where the recording ``name`` is written until it is whole (a hidden file: a killed
    import leaves only this behind)."""
    return recordings / f".{name}.part"


def _origin(head: list[Timed]) -> Origin | None:
    for _, r in head:
        if r.valid and "latitude" in r.values and "longitude" in r.values:
            return Origin(r.values["latitude"], r.values["longitude"], 0.0)
    return None


class _DisorderedError(Exception):
    """A log read as columns whose times are not in order: it is read again one by one."""


class _Timeline:
    """Frames at ``k / FRAME_RATE`` on the log's time axis (never a sum of periods, which
    drifts below the reading it should hold), into the recording; a gap of more than
    :data:`GAP` between two readings is an event, with no frames inside it."""

    def __init__(
        self, recorder: "_ImportRecorder", frames: FrameBuilder, start_ns: int, t0: float
    ) -> None:
        self.recorder, self.frames, self.start_ns, self.t0 = recorder, frames, start_ns, t0
        self.k = 0
        """the next frame's number"""
        self.last: float | None = None
        """s, the last reading's time on the axis"""
        self.span = _Span()

    def frame(self) -> None:
        t = self.k * PERIOD
        frame = self.frames.frame(t, self.t0 + t)
        frame["log_time"] = self.start_ns + round(t * 1e9)
        frame["wall_time"] = None  # a log's frames were made by no server
        # made to the protocol by the frame builder (its tests hold it to the schema): no
        # model checks each one again, as a live session records its frames
        self.recorder.write_frame_json(frame, orjson.dumps(frame))
        self.k += 1

    def emit(self, until: float) -> None:
        while self.k * PERIOD <= until:
            self.frame()

    def reading(self, t: float) -> None:
        """A reading at ``t`` comes: the frames before it, or the gap to it."""
        last = self.last
        if last is not None and t - last > GAP:
            self.gap(t)
        elif last is not None:
            self.emit(t - TIME_RESOLUTION)
        self.arrived(t)

    def arrived(self, t: float) -> None:
        self.last = t
        if self.span.first is None:
            self.span.first = t

    def gap(self, t: float) -> None:
        last = self.last
        assert last is not None
        self.emit(last)
        self.span.gaps.append((last, t))
        ns = self.start_ns + round(last * 1e9)
        text = f"no data for {t - last:.1f} s"
        event = {"t": last, "log_time": ns, "kind": "gap", "message": text}
        event["data"] = {"from": last, "to": t}
        self.recorder.write_event(Event.model_validate(event))
        self.k = math.ceil((t - TIME_RESOLUTION) / PERIOD)

    def end(self) -> _Span:
        if self.last is not None:
            self.emit(self.last)
        self.span.last = self.last
        return self.span


class _Source(Protocol):
    def head(self) -> tuple[float, Origin | None] | None:
        """The log's first time (s since the Unix epoch) and the origin its first readings
        give; None: the log has no reading."""

    def write(self, line: _Timeline) -> None:
        """All the readings into the frame builder, the frames and gaps as they come."""


class _Readings:
    """A reader's readings one by one, in time order (:func:`_ordered`)."""

    def __init__(self, stream: Iterator[Timed], report: Report) -> None:
        self.stream = _ordered(stream, report)
        self.first: list[Timed] = []

    def head(self) -> tuple[float, Origin | None] | None:
        for item in self.stream:
            self.first.append(item)
            if "latitude" in item[1].values or len(self.first) >= HEAD:
                break
        return (self.first[0][0], _origin(self.first)) if self.first else None

    def write(self, line: _Timeline) -> None:
        for t_abs, r in _chain(self.first, self.stream):
            line.reading(t_abs - line.t0)
            line.frames.add(r, t_abs)


class _Columns:
    """A log's readings as its reader's columns, a batch at a time, fed to the frame builder a
    run at a time (:meth:`FrameBuilder.feed`): no object a message. A .tlog's times are the
    ground station's, an NMEA log's its sentences' or its prefixes', in order: a log whose
    times go back, or jump by more than :data:`JUMP`, raises :class:`_DisorderedError` (the
    readings one by one then put it in order or drop the damaged times, as for every other
    format)."""

    def __init__(self, batches: Iterator[list[tuple[np.ndarray, Any]]]) -> None:
        self.batches = (_batch(b) for b in batches if b)
        self.first: list[_Batch] = []
        self.previous: float | None = None

    def _checked(self, run: "_Batch") -> "_Batch":
        times = run.times
        before = times[0] if self.previous is None else self.previous
        steps = np.diff(times, prepend=before)
        if (steps < 0).any() or (steps > JUMP).any():
            raise _DisorderedError
        self.previous = float(times[-1])
        return run

    def head(self) -> tuple[float, Origin | None] | None:
        seen = 0
        for run in self.batches:
            self.first.append(self._checked(run))
            at, origin = run.first_position()
            if at is not None and seen + at < HEAD:
                return float(self.first[0].times[0]), origin
            seen += len(run.times)
            if seen >= HEAD:
                break
        return (float(self.first[0].times[0]), None) if self.first else None

    def write(self, line: _Timeline) -> None:
        frames = line.frames
        for run in itertools.chain(self.first, map(self._checked, self.batches)):
            frames.feed(run.groups, run.times)
            t = run.times - line.t0
            triggers = (t - TIME_RESOLUTION).tolist()
            steps = np.diff(t, prepend=t[0] if line.last is None else line.last)
            starts = [0, *np.flatnonzero(steps > GAP).tolist(), len(t)]
            period = PERIOD
            for a, b in itertools.pairwise(starts):
                if a == b:
                    continue
                lo = a
                if line.last is None or steps[a] > GAP:
                    if line.last is not None:
                        frames.advance(a)
                        line.gap(float(t[a]))
                    line.arrived(float(t[a]))
                    lo = a + 1
                # frame k comes before the first reading at or after k / rate (+ resolution)
                while (i := bisect.bisect_left(triggers, line.k * period, lo, b)) < b:
                    frames.advance(i)
                    line.frame()
                    lo = i
                line.arrived(float(t[b - 1]))
            frames.advance(len(t))


@dataclass
class _Batch:
    """A batch of a .tlog's readings: its columns at their positions in the stream's
    order, and each position's time."""

    groups: list[tuple[np.ndarray, Any]]
    times: np.ndarray

    def first_position(self) -> tuple[int | None, Origin | None]:
        """Where the first reading with a latitude is, and the origin it gives if valid."""
        best: tuple[int, Any, int] | None = None
        for at, c in self.groups:
            if "latitude" not in c.values:
                continue
            rows = np.flatnonzero(c.present.get("latitude", np.ones(len(at), dtype=bool)))
            if len(rows) and (best is None or at[rows[0]] < best[0]):
                best = (int(at[rows[0]]), c, int(rows[0]))
        if best is None:
            return None, None
        first, c, row = best
        if c.valid is not None and not c.valid[row]:
            return first, None
        lat, lon = c.values["latitude"][row], c.values["longitude"][row]
        return first, Origin(float(lat), float(lon), 0.0)


def _batch(batch: list[tuple[np.ndarray, Any]]) -> _Batch:
    """A reader's batch (per kind: times and columns) in the stream's order."""
    order = np.concatenate([c.order for _, c in batch])
    sort = np.argsort(order, kind="stable")
    position = np.empty(len(order), dtype=np.int64)
    position[sort] = np.arange(len(order))
    times = np.concatenate([t for t, _ in batch])[sort]
    groups, start = [], 0
    for _, c in batch:
        groups.append((position[start : start + len(c.order)], c))
        start += len(c.order)
    return _Batch(groups, times)


def _write(
    partial: Path,
    name: str,
    path: Path,
    fmt: str,
    options: Options,
    origin: Origin,
    start_ns: int,
    t0: float,
    source: _Source,
) -> _Span:
    hello = make_hello(name, path.name, fmt, origin, options.dock, start_ns)
    distances = dict(
        zip(
            ("usbl_distance", "camera_distance", "light_distance"),
            hello.mode_distances,
            strict=True,
        )
    )
    frames = FrameBuilder(origin, options.dock, ModeSettings(**distances))
    with _ImportRecorder(partial, start_ns, flush_interval=5.0) as recorder:
        recorder.write_hello(hello)
        line = _Timeline(recorder, frames, start_ns, t0)
        source.write(line)
        span = line.end()
        _keep_original(recorder, path, options, start_ns)
    return span


def make_hello(
    recording: str, title: str, fmt: str, origin: Origin, dock: Dock | None, start_ns: int
) -> Hello:
    """The hello of an imported log's recording: a finished session of real telemetry."""
    info = {
        "id": recording.removesuffix(".mcap"),
        "name": title,
        "source": "live",
        "scenario": f"import ({fmt})",
        "seed": None,
        "state": "finished",
        "speed": 1.0,
        "t": 0.0,
        "duration": None,
        "outcome": None,
        "recovered": False,
        "created": time.time(),
        "recording": recording,
    }
    hello = {"type": "hello", "session": info, "access": "owner", **scene(title, fmt, origin, dock)}
    hello |= {"start_ns": start_ns, "frame_rate": FRAME_RATE, "events": []}
    return Hello.model_validate(hello)


def _chain(head: list[Timed], rest: Iterator[Timed]) -> Iterator[Timed]:
    yield from head
    yield from rest


def _keep_original(recorder: _ImportRecorder, path: Path, options: Options, start_ns: int) -> None:
    kept = []
    for inner, file in _originals(path):
        recorder.attach(inner, file, start_ns)
        kept.append(inner)
    recorder.metadata(
        META,
        {"options": json.dumps(options.as_json()), "originals": json.dumps(kept)},
    )


def rebuild(recordings: Path, name: str, progress: Progress | None = None) -> dict[str, Any]:
    """Import a recording's original again, with the options of its first import, and
    replace the recording with the new one."""
    from mcap.reader import make_reader

    source = recordings / name
    if not source.is_file():
        raise UnreadableLogError(f"no recording {name} in {recordings}")
    with open(source, "rb") as f:
        reader = make_reader(f)
        meta = next((m for m in reader.iter_metadata() if m.name == META), None)
        summary = reader.get_summary()
    if meta is None or summary is None:
        raise UnreadableLogError(f"{name} was not made by an import: nothing to rebuild from")
    options = Options.from_json(json.loads(meta.metadata["options"]))
    kept = json.loads(meta.metadata["originals"])
    indexes = {a.name: a for a in summary.attachment_indexes}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for inner in kept:
            if inner not in indexes:
                raise UnreadableLogError(f"{name} has lost its original {inner}")
            target = folder / inner
            target.parent.mkdir(parents=True, exist_ok=True)
            extract(source, indexes[inner], target)
        original = folder / kept[0].split("/")[0]
        rebuilt = f".rebuilt-{name}"
        report = import_file(original, recordings, options, progress, name=rebuilt)
    os.replace(recordings / rebuilt, source)
    report["recording"] = name
    return report
