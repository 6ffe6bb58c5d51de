"""A file of a link format (a raw capture, an NMEA or Water Linked log) through the link's
own decoder, in chunks: the file is never held whole. A text line's leading date-time (a
logger's prefix) times readings whose sentence has none (see :mod:`.clock`). NMEA's readings
come as columns (:func:`batches`), never one object a sentence unless asked for."""

import contextlib
import gc
import math
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from uuvtwin.imports.clock import MAX_WAITING, Clock, prefix_time
from uuvtwin.imports.report import Report
from uuvtwin.imports.topics import Timed
from uuvtwin.live import formats
from uuvtwin.live.formats import nmea
from uuvtwin.live.reading import Columns, Counters, readings

Progress = Callable[[float], None]
CHUNK = 1 << 20
TEXT = ("nmea", "wl-dvl")
_LOOKBACK = 4096
"""bytes of the previous chunk kept to find a line's start (sentences are ≤ 512 bytes)"""


Batch = list[tuple[np.ndarray, Columns]]
"""A stretch of a log's readings: per message kind, its times (s) and its columns, whose
offsets are in the file"""


def read(path: Path, report: Report, fmt: str, progress: Progress | None = None) -> Iterator[Timed]:
    if fmt == "nmea":
        for batch in batches(path, report, progress):
            yield from timed(batch)
        return
    decoder = formats.decoder(fmt)
    clock = Clock(report)
    text = fmt in TEXT
    for chunk, window, base in _chunks(path, fmt, report, progress):
        with collector_paused():
            readings = decoder.feed(chunk)
        prefixes: list[float | None] = []
        for r in readings:
            report.kind(r.kind).decoded += 1
            prefix = None
            if text and r.offset is not None and r.offset >= base:
                at = r.offset - base
                start = window.rfind(b"\n", 0, at) + 1
                if at > start:
                    prefix = prefix_time(window[start:at])
            prefixes.append(prefix)
        yield from clock.place(readings, prefixes)
    clock.close()
    counted(report, decoder.counters)


def timed(batch: Batch) -> Iterator[Timed]:
    """A batch's readings as objects with their times, in the stream's order."""
    with collector_paused():
        made = readings([columns for _, columns in batch])
    if len(batch) == 1:
        yield from zip(batch[0][0].tolist(), made, strict=True)
    elif batch:
        order = np.argsort(np.concatenate([c.order for _, c in batch]), kind="stable")
        times = np.concatenate([t for t, _ in batch])[order]
        yield from zip(times.tolist(), made, strict=True)


def batches(path: Path, report: Report, progress: Progress | None = None) -> Iterator[Batch]:
    """An NMEA log's readings as columns, a chunk at a time, with their times."""
    decoder = nmea.Decoder()
    clock = Clock(report)
    held: list[Batch] = []
    """readings before the log's first time, waiting for it"""
    waiting = 0
    for chunk, window, base in _chunks(path, "nmea", report, progress):
        columns = decoder.decode(chunk)
        if not columns:
            continue
        for c in columns:
            report.kind(c.kind).decoded += len(c.order)
        batch, first = _timed(clock, columns, window, base)
        if first is None:
            n = sum(len(c.order) for c in columns)
            if waiting + n <= MAX_WAITING:
                held.append(batch)
                waiting += n
            else:
                report.problem("start", f"{n} readings before any time in the log: dropped")
        else:
            if waiting or any(np.isnan(t).any() for t, _ in batch):
                report.note("readings before the log's first time take that time")
                for t, _ in [pair for b in held for pair in b] + batch:
                    t[np.isnan(t)] = first
                yield from held
                held, waiting = [], 0
            yield batch
    if waiting:
        report.problem("end", f"{waiting} readings with no time in the log")
    counted(report, decoder.counters)


def _chunks(
    path: Path, fmt: str, report: Report, progress: Progress | None
) -> Iterator[tuple[bytes, bytes, int]]:
    """The file a chunk at a time, each with the window of bytes read up to its end (a text
    line's start, and so its prefix, is found there) and where the window starts in the
    file. A text format's last line without a line end is ended; one cut short is reported."""
    size = max(1, path.stat().st_size)
    window, base, done = b"", 0, 0
    with open(path, "rb") as f:
        while True:
            chunk = f.read(CHUNK)
            last = not chunk
            if last:
                if fmt not in TEXT or _cut_short(window, done, fmt, report):
                    return
                chunk = b"\r\n"  # ends a last line that has no line end
            keep = window[-_LOOKBACK:]
            base += len(window) - len(keep)
            window = keep + chunk
            yield chunk, window, base
            if last:
                return
            done += len(chunk)
            if progress is not None:
                progress(done / size)


def _timed(
    clock: Clock, columns: list[Columns], window: bytes, base: int
) -> tuple[Batch, float | None]:
    """The columns with their times (NaN before the log's first time), and the first time
    known among them (None: none yet). ``window`` holds the stream from offset ``base``: a
    sentence's line before it is its prefix."""
    n = max(int(c.order[-1]) for c in columns) + 1
    time, tod, prefix = np.full(n, math.nan), np.full(n, math.nan), np.full(n, math.nan)
    made = np.zeros(n, dtype=np.bool_)
    text = np.frombuffer(window, dtype=np.uint8)
    for c in columns:
        made[c.order] = True
        if c.time is not None:
            time[c.order] = c.time
        if c.time_of_day is not None:
            tod[c.order] = c.time_of_day
        at = c.offset - base
        inside = at > 0
        prefixed = np.zeros(len(at), dtype=np.bool_)
        prefixed[inside] = text[at[inside] - 1] != ord("\n")
        for i in np.flatnonzero(prefixed).tolist():
            end = int(at[i])
            p = prefix_time(window[window.rfind(b"\n", 0, end) + 1 : end])
            if p is not None:
                prefix[c.order[i]] = p
    rows = np.flatnonzero(made)
    times = np.full(n, math.nan)
    times[rows] = clock.times(time[rows], tod[rows], prefix[rows])
    known = times[rows][~np.isnan(times[rows])]
    first = float(known[0]) if len(known) else None
    return [(times[c.order], c) for c in columns], first


def _cut_short(window: bytes, size: int, fmt: str, report: Report) -> bool:
    """The file's last line is an NMEA sentence with neither its line end nor its checksum:
    it cannot be told from one cut short (a sentence may lack a checksum, not both), so it is
    skipped and said; ``window`` ends the file of ``size`` bytes."""
    if fmt != "nmea" or window.endswith(b"\n"):
        return False
    start = window.rfind(b"$", window.rfind(b"\n") + 1)
    if start < 0 or b"*" in window[start:]:
        return False
    offset = size - (len(window) - start)
    report.problem(f"byte {offset}", "the last sentence has no line end and no checksum: cut short")
    report.framing_errors += 1
    report.bytes_skipped += len(window) - start
    return True


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """The cyclic garbage collector held off while a decoder makes a chunk's readings: they
    hold no cycles, and its passes over the thousands of new objects cost as much as making
    them (a .tlog's reading 4.2 -> 2.3 us, NMEA 5.7 -> 6.9 MB/s). Never across a ``yield``:
    the caller's code runs with it on."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def counted(report: Report, counters: Counters) -> None:
    """The decoder's counts into the report: its kinds are messages read; readings the
    caller counted as decoded as it went."""
    for name, n in counters.kinds.items():
        k = report.kind(name)
        k.read = max(k.read, n, k.decoded)
        k.skipped = k.read - k.decoded
    report.checksum_errors += counters.checksum_errors
    report.framing_errors += counters.framing_errors
    report.bytes_skipped += counters.skipped
    for offset, what in counters.problems:
        report.problem(f"byte {offset}", what)
    lost = counters.checksum_errors + counters.framing_errors - len(counters.problems)
    report.problem_count += max(0, lost)
