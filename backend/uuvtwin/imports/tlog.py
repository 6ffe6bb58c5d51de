"""MAVLink telemetry logs (``.tlog``, as QGroundControl and MAVProxy write them): each
message is an 8-byte big-endian time (µs since the Unix epoch, when the ground station got
it) and the MAVLink frame, read by the live link's MAVLink decoder.

The records are walked here, so each frame gets its own time and the decoder sees only
MAVLink (a timestamp's bytes may look like a frame's start). A record whose time is not
plausible or whose frame does not begin with MAVLink's magic is damage: the walk picks up
at the next place where a plausible time is followed by a magic byte. The times are the
ground station's, for every message: the autopilot's own clocks are not on one axis.
"""

import contextlib
import mmap
import os
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from uuvtwin.core._jit import jit
from uuvtwin.imports.detect import (
    MAVLINK_V1,
    MAVLINK_V2,
    TLOG_FIRST_US,
    TLOG_LAST_US,
    mavlink_frame_length,
)
from uuvtwin.imports.mapped import forget
from uuvtwin.imports.report import Report
from uuvtwin.imports.stream import counted, timed
from uuvtwin.imports.topics import Timed
from uuvtwin.live.formats import mavlink

Progress = Callable[[float], None]
BATCH = 1 << 18
"""bytes of MAVLink frames handed to the decoder at once: a batch's readings as objects take
~40 times its size (a 40 MB import peaked 99 MB over the app with 1 MiB, 69 MB with this)"""
JUMP_US = 86_400_000_000
"""µs: a time a day away from the last one is damage, not a record"""
_MAGICS = (bytes([MAVLINK_V1]), bytes([MAVLINK_V2]))
_WINDOW = 1 << 20
"""bytes searched for a magic byte at once"""


def _plausible(us: int, last: int | None) -> bool:
    if not TLOG_FIRST_US <= us <= TLOG_LAST_US:
        return False
    return last is None or abs(us - last) <= JUMP_US


def _record(data: mmap.mmap, pos: int, last: int | None) -> int | None:
    """The frame length of the record at ``pos`` if it is one, else None. Its time must be
    near the last record's, or (the first record, or the last one's time was damaged
    into another plausible date) near the next record's: two records agreeing outvote
    the one before them, so one bad time cannot make every later record look wrong."""
    us = int.from_bytes(data[pos : pos + 8], "big")
    length = mavlink_frame_length(data, pos + 8)
    if length is None or not _plausible(us, None):
        return None
    if last is not None and abs(us - last) <= JUMP_US:
        return length
    after = pos + 8 + length
    if after + 8 >= len(data):
        return length if last is None else None
    follows = mavlink_frame_length(data, after + 8) is not None
    return (
        length
        if follows and _plausible(int.from_bytes(data[after : after + 8], "big"), us)
        else None
    )


Batch = list[tuple[np.ndarray, mavlink.Columns]]
"""A stretch of the log's readings: per message kind, its times (s) and its columns, whose
offsets are in the file"""


def read(path: Path, report: Report, progress: Progress | None = None) -> Iterator[Timed]:
    for batch in batches(path, report, progress):
        yield from timed(batch)


def batches(path: Path, report: Report, progress: Progress | None = None) -> Iterator[Batch]:
    """The log's readings as columns, a batch at a time (:data:`BATCH` bytes of frames)."""
    decoder = mavlink.Decoder()
    report.note("times: the ground station's receive time of each message (the .tlog's own)")
    with open(path, "rb") as f:
        size = f.seek(0, 2)
        if size == 0:
            return
        data = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            yield from _walk(data, f.fileno(), decoder, report, progress)
        finally:
            # a kernel's first compile (in a test run) can keep its arguments a while, the
            # map's view among them: the map then goes when they do
            with contextlib.suppress(BufferError):
                data.close()
    counted(report, decoder.counters)


@jit
def _frame_length(data: np.ndarray, pos: int) -> int:
    """:func:`mavlink_frame_length` compiled (-1: none)."""
    if pos + 2 > len(data):
        return -1
    n = int(data[pos + 1])
    if data[pos] == MAVLINK_V1:
        return 6 + n + 2
    if data[pos] == MAVLINK_V2:
        if pos + 3 > len(data):
            return -1
        return 10 + n + 2 + (13 if data[pos + 2] & 0x01 else 0)
    return -1


@jit
def _records(
    data: np.ndarray,
    pos: int,
    last: int,
    out: np.ndarray,
    filled: int,
    n: int,
    starts: np.ndarray,
    at: np.ndarray,
    us: np.ndarray,
) -> tuple[int, int, int, int]:
    """The records from ``pos`` that :func:`_record` takes without looking further (a
    plausible time near the last one, a MAVLink header, the whole frame in the file), their
    frames copied into ``out`` after its first ``filled`` bytes, until ``out`` holds
    :data:`BATCH`; (pos, filled, records, last time)."""
    size = len(data)
    while pos + 8 < size and filled < BATCH and n < len(starts):
        t = 0
        for k in range(8):
            t = (t << 8) | int(data[pos + k])
        length = _frame_length(data, pos + 8)
        if length < 0 or t < TLOG_FIRST_US or t > TLOG_LAST_US or abs(t - last) > JUMP_US:
            break
        if pos + 8 + length > size:
            break
        out[filled : filled + length] = data[pos + 8 : pos + 8 + length]
        starts[n], at[n], us[n] = filled, pos + 8, t
        n += 1
        filled += length
        last = t
        pos += 8 + length
    return pos, filled, n, last


class _Batch:
    """MAVLink frames of the records read since the last flush, their times stripped."""

    def __init__(self) -> None:
        self.frames = np.empty(BATCH + 512, dtype=np.uint8)
        self.filled = 0
        self.n = 0
        most = BATCH // 8 + 1
        self.starts = np.empty(most, dtype=np.int64)
        """per record: its frame's offset in ``frames``"""
        self.at = np.empty(most, dtype=np.int64)
        """per record: its frame's offset in the file"""
        self.us = np.empty(most, dtype=np.int64)
        """per record: its time, µs since the Unix epoch"""

    @property
    def full(self) -> bool:
        return self.filled >= BATCH or self.n == len(self.starts)

    def add(self, data: np.ndarray, pos: int, length: int, us: int) -> None:
        self.frames[self.filled : self.filled + length] = data[pos + 8 : pos + 8 + length]
        self.starts[self.n], self.at[self.n], self.us[self.n] = self.filled, pos + 8, us
        self.filled += length
        self.n += 1


def _walk(
    data: mmap.mmap,
    fd: int,
    decoder: mavlink.Decoder,
    report: Report,
    progress: Progress | None,
) -> Iterator[Batch]:
    size = len(data)
    view = np.frombuffer(data, dtype=np.uint8)
    batch = _Batch()
    stripped = 0
    """offset in the decoder's stream (the frames without their times) of the batch's first"""
    problems = 0
    last: int | None = None
    pos = 0
    released = 0

    def flush() -> Iterator[Batch]:
        nonlocal problems, stripped
        n = batch.n
        starts, at, seconds = batch.starts[:n] + stripped, batch.at[:n], batch.us[:n] * 1e-6
        made: Batch = []
        for columns in decoder.decode(batch.frames[: batch.filled].tobytes()):
            i = np.maximum(np.searchsorted(starts, columns.offset, side="right") - 1, 0)
            columns.offset = at[i]
            made.append((seconds[i], columns))
            report.kind(columns.kind).decoded += len(columns.order)
        yield made
        # the decoder's problems are at offsets of its stream: into the file's
        fresh = decoder.counters.problems[problems:]
        for k, (offset, what) in enumerate(fresh):
            j = max(int(np.searchsorted(starts, offset, side="right")) - 1, 0)
            decoder.counters.problems[problems + k] = (int(at[j] + offset - starts[j]), what)
        problems = len(decoder.counters.problems)
        stripped += batch.filled
        batch.filled = batch.n = 0

    try:
        while pos + 8 < size:
            if last is not None:
                pos, batch.filled, batch.n, last = _records(
                    view, pos, last, batch.frames, batch.filled, batch.n,
                    batch.starts, batch.at, batch.us,
                )  # fmt: skip
                if batch.full:
                    yield from flush()
                    released = forget(data, released, pos)
                    if progress is not None:
                        progress(pos / size)
                    continue
                if pos + 8 >= size:
                    break
            us = int.from_bytes(data[pos : pos + 8], "big")
            length = _record(data, pos, last)
            if length is not None and pos + 8 + length <= size:
                batch.add(view, pos, length, us)
                last = us
                pos += 8 + length
                continue
            if length is not None:
                report.problem(f"byte {pos}", f"the last record is cut short ({size - pos} bytes)")
                report.bytes_skipped += size - pos
                pos = size
                break
            resume = _next_record(data, fd, pos + 1, last)
            report.bytes_skipped += resume - pos
            report.problem(f"byte {pos}", f"{resume - pos} bytes that are no .tlog record, skipped")
            pos = resume
        if pos < size:
            report.bytes_skipped += size - pos
        if batch.n:
            yield from flush()
    finally:
        del view  # the map cannot close while an array looks into it


def _next_record(data: mmap.mmap, fd: int, start: int, last: int | None) -> int:
    """The next offset from ``start`` where a plausible time precedes a MAVLink magic. The
    magic bytes are looked for with ``find`` (memchr), a window at a time (a regular
    expression's character class took 11 s over 2 GB of zeros), and a file's holes (zeros
    that are not on disk, in a sparse file) are skipped without reading them."""
    size = len(data)
    pos = start + 8
    while pos < size:
        try:
            pos = max(pos, os.lseek(fd, pos, os.SEEK_DATA))
        except OSError:  # ENXIO: nothing but a hole to the end
            return size
        end = min(size, pos + _WINDOW)
        found = []
        for magic in _MAGICS:
            at = data.find(magic, pos, end)
            while at >= 0:
                found.append(at)
                at = data.find(magic, at + 1, end)
        for at in sorted(found):
            if _record(data, at - 8, last) is not None:
                return at - 8
        pos = end
    return size
