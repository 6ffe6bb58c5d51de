"""A file of a link format (a raw capture, an NMEA or Water Linked log) through the link's
own decoder, in chunks: the file is never held whole. A text line's leading date-time (a
logger's prefix) times readings whose sentence has none (see :mod:`.clock`)."""

import contextlib
import gc
from collections.abc import Callable, Iterator
from pathlib import Path

from uuvtwin.imports.clock import Clock, prefix_time
from uuvtwin.imports.report import Report
from uuvtwin.imports.topics import Timed
from uuvtwin.live import formats
from uuvtwin.live.reading import Counters

Progress = Callable[[float], None]
CHUNK = 1 << 20
TEXT = ("nmea", "wl-dvl")
_LOOKBACK = 4096
"""bytes of the previous chunk kept to find a line's start (sentences are ≤ 512 bytes)"""


def read(path: Path, report: Report, fmt: str, progress: Progress | None = None) -> Iterator[Timed]:
    decoder = formats.decoder(fmt)
    clock = Clock(report)
    size = max(1, path.stat().st_size)
    text = fmt in TEXT
    window, base = b"", 0
    done = 0
    with open(path, "rb") as f:
        while True:
            chunk = f.read(CHUNK)
            last = not chunk
            if last:
                if not text or _cut_short(window, done, fmt, report):
                    break
                chunk = b"\r\n"  # ends a last line that has no line end
            keep = window[-_LOOKBACK:]
            base += len(window) - len(keep)
            window = keep + chunk
            with collector_paused():
                readings = decoder.feed(chunk)
            for r in readings:
                report.kind(r.kind).decoded += 1
                prefix = None
                if text and r.offset is not None and r.offset >= base:
                    at = r.offset - base
                    start = window.rfind(b"\n", 0, at) + 1
                    if at > start:
                        prefix = prefix_time(window[start:at])
                yield from clock.place(r, prefix)
            if last:
                break
            done += len(chunk)
            if progress is not None:
                progress(done / size)
    clock.close()
    counted(report, decoder.counters)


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
