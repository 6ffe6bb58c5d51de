"""Importing field logs: throughput of the readers for MAVLink (.tlog) and NMEA, against
the usual library's own parse loop over the same file in the same run, and the server's
resident memory while it imports a large log uploaded to it.

Run from backend/:  ``uv run --frozen python ../bench/bench_import.py [--mb 16]
[--memory-mb 1024]``

- tlog: a BlueROV2's MAVLink 2 mix (bench_decoders' messages, ATTITUDE every other one)
  with the .tlog's 8-byte time before each, repeated to the size asked with the times
  running on; the reader as columns (``tlog.batches``: every message checked, every reading's
  values computed, a numpy column a field), as objects (``uuvtwin.imports.readers``: a
  ``Reading`` for every message) and the whole import (frames at 10 Hz into a recording),
  against pymavlink's ``mavlogfile.recv_msg`` loop over the same file, interleaved.
- nmea: GGA, RMC, HDT, PASHR and PNORBT7 lines (bench_decoders' messages) repeated; the
  reader as columns (``stream.batches``: every sentence checked, every reading's values and
  time computed, a numpy column a field) and as objects (``uuvtwin.imports.readers``),
  against ``pynmea2.parse`` of each line, interleaved (``--nmea-only``: this part alone);
  and the whole import of an NMEA dive as a GNSS and heading feed sends it (pynmeagps'
  writer, test_import_columns' dive), its frames at 10 Hz.
- memory: ``uuvtwin serve`` on 127.0.0.1, the .tlog of ``--memory-mb`` streamed to
  ``POST /api/recordings``, the job polled to its end; the server's resident set before the
  upload, sampled each second while it imports, and its peak (VmHWM); the import's child
  process (its pid from the server's log) sampled alike, and its peak (``ru_maxrss``, which
  the server logs when the child ends).

Rates are of CPU time (one core's work on a shared machine), best of 3 for the readers and
pymavlink.
Target (issue 11): >= 50 MB/s for MAVLink and NMEA, decoding (pymavlink's parse loop the
baseline); < 300 MB resident importing 1 GB. A whole import's rate is bound by its frames, ten
a second of log, whatever the log's bytes: it is given in hours of log a CPU minute too.
"""

import argparse
import contextlib
import http.client
import json
import random
import struct
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pynmea2

from _common import best, machine

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
from bench_decoders import mavlink_messages, nmea_messages  # noqa: E402
from live_server import Server  # noqa: E402
from test_import_columns import nmea_dive  # noqa: E402
from uuvtwin.imports import readers, stream, tlog  # noqa: E402
from uuvtwin.imports.build import import_file  # noqa: E402
from uuvtwin.imports.report import Report  # noqa: E402

TARGET_MB_S = 50.0
TARGET_RSS_MB = 300.0
T0_US = 1_700_000_000_000_000
STEP_US = 5_000
"""µs between messages: 200 a second, a BlueROV2's telemetry rate"""
MB = 1e6
GARBAGE = b"\xfd\x00 no record \xfe"


def write_tlog(path: Path, size: float, garbage_at: int | None = None) -> int:
    """A .tlog of about ``size`` bytes: one block of records written again and again, its
    times shifted on each time; the number of messages. ``garbage_at``: GARBAGE written
    after the first block that ends past this offset (a damaged stretch the report must
    place)."""
    msgs = mavlink_messages(random.Random(1))
    block = bytearray()
    stamps = []
    for i, m in enumerate(msgs):
        stamps.append(len(block))
        block += struct.pack(">Q", T0_US + i * STEP_US) + m
    base = np.frombuffer(bytes(block), dtype=np.uint8).copy()
    at = np.array(stamps)
    times = np.array([T0_US + i * STEP_US for i in range(len(msgs))], dtype=">u8")
    repeats = max(1, round(size / len(block)))
    with open(path, "wb") as f:
        for r in range(repeats):
            shifted = (times + np.uint64(r * len(msgs) * STEP_US)).astype(">u8")
            view = base.copy()
            view[(at[:, None] + np.arange(8)).ravel()] = shifted.view(np.uint8)
            f.write(view.tobytes())
            if garbage_at is not None and f.tell() > garbage_at:
                f.write(GARBAGE)
                garbage_at = None
    return repeats * len(msgs)


def write_nmea(path: Path, size: float) -> int:
    lines = nmea_messages(random.Random(1))
    block = b"".join(lines)
    repeats = max(1, round(size / len(block)))
    with open(path, "wb") as f:
        for _ in range(repeats):
            f.write(block)
    return repeats * len(lines)


def cpu(fn: Callable[[], object], repeats: int = 3) -> float:
    return best(fn, repeats, time.process_time)


def read_all(path: Path, fmt: str) -> int:
    report = Report(fmt)
    return sum(1 for _ in readers.read(path, fmt, report))


def read_columns(path: Path) -> int:
    report = Report("tlog")
    return sum(len(c.order) for batch in tlog.batches(path, report) for _, c in batch)


def pymavlink_loop(path: Path) -> int:
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    n = 0
    while log.recv_msg() is not None:
        n += 1
    return n


def pynmea2_loop(path: Path) -> int:
    n = 0
    with open(path, encoding="ascii") as f:
        for line in f:
            pynmea2.parse(line.strip())
            n += 1
    return n


def throughput(folder: Path, size: float) -> None:
    log = folder / "bench.tlog"
    n = write_tlog(log, size)
    mb = log.stat().st_size / MB
    read_columns(log)  # the kernels loaded (or compiled) once, outside the clock
    # interleaved, so that the other engineers' load falls on both alike
    columns = objects = whole = theirs = 0.0
    for _ in range(3):
        columns = max(columns, mb / cpu(lambda: read_columns(log), 1))
        objects = max(objects, mb / cpu(lambda: read_all(log, "tlog"), 1))
        whole = max(whole, mb / cpu(lambda: import_file(log, folder / "recordings"), 1))
        theirs = max(theirs, mb / cpu(lambda: pymavlink_loop(log), 1))
    frames = n * STEP_US // 100_000  # the log's seconds at 10 Hz
    print(f"tlog: {mb:.1f} MB, {n} messages, {frames} frames an import")
    print(f"  reader, columns {columns:7.2f} MB/s CPU ({columns * n / mb:,.0f} msg/s)")
    print(f"  reader, objects {objects:7.2f} MB/s CPU (a Reading object for every message)")
    print(
        f"  whole import    {whole:7.2f} MB/s CPU (frames at 10 Hz, recording, original: "
        f"{mb / whole / frames * 1e6:.0f} us a frame, {log_hours(mb / whole, frames):.0f} h of "
        "log a CPU minute)"
    )
    print(
        f"  pymavlink loop  {theirs:7.2f} MB/s CPU   ratio columns/pymavlink "
        f"{columns / theirs:.1f}, objects/pymavlink {objects / theirs:.1f}, "
        f"whole import/pymavlink {whole / theirs:.1f}"
    )
    print(target(columns, objects))
    nmea_throughput(folder, size, theirs)


def log_hours(seconds: float, frames: int) -> float:
    """Hours of log imported a minute, from the CPU seconds of ``frames`` frames at 10 Hz."""
    return frames / 10 / 3600 / seconds * 60


def target(columns: float, objects: float) -> str:
    met = {"columns (the import's path)": columns, "objects (the live link's)": objects}
    said = [f"{k} {'met' if v >= TARGET_MB_S else 'NOT met'}" for k, v in met.items()]
    return f"  target {TARGET_MB_S:.0f} MB/s, decoding: " + ", ".join(said)


def read_nmea_columns(path: Path) -> int:
    report = Report("nmea")
    return sum(len(c.order) for batch in stream.batches(path, report) for _, c in batch)


def nmea_throughput(folder: Path, size: float, pymavlink: float | None) -> None:
    """The NMEA reader as columns and as objects against pynmea2's parse loop, interleaved;
    ``pymavlink``: the tlog's pymavlink loop (MB/s), the issue's baseline (measured here on a
    tlog of the same size if the tlog part did not run)."""
    if pymavlink is None:
        log = folder / "baseline.tlog"
        write_tlog(log, size)
        pymavlink = log.stat().st_size / MB / cpu(lambda: pymavlink_loop(log), 1)
    nmea = folder / "bench.nmea"
    n = write_nmea(nmea, size)
    mb = nmea.stat().st_size / MB
    read_nmea_columns(nmea)  # the kernels loaded (or compiled) once, outside the clock
    columns = objects = theirs = 0.0
    for _ in range(3):
        columns = max(columns, mb / cpu(lambda: read_nmea_columns(nmea), 1))
        objects = max(objects, mb / cpu(lambda: read_all(nmea, "nmea"), 1))
        theirs = max(theirs, mb / cpu(lambda: pynmea2_loop(nmea), 1))
    print(f"nmea: {mb:.1f} MB, {n} sentences")
    print(f"  reader, columns {columns:7.2f} MB/s CPU ({columns * n / mb:,.0f} sentences/s)")
    print(f"  reader, objects {objects:7.2f} MB/s CPU (a Reading object for every reading)")
    print(
        f"  pynmea2 loop    {theirs:7.2f} MB/s CPU   ratio columns/pynmea2 "
        f"{columns / theirs:.1f}, objects/pynmea2 {objects / theirs:.1f}"
    )
    print(f"  pymavlink loop  {pymavlink:7.2f} MB/s CPU over a tlog   ratio columns/pymavlink "
          f"{columns / pymavlink:.1f}, objects/pymavlink {objects / pymavlink:.1f}")  # fmt: skip
    print(target(columns, objects))
    nmea_dive_import(folder, size)


def nmea_dive_import(folder: Path, size: float) -> None:
    """The whole import of an NMEA dive by pynmeagps' writer (test_import_columns'), as a
    GNSS and heading feed sends it: 1 Hz GGA, RMC, VTG, 10 Hz HDT and THS, ~60 bytes a frame
    of the import; its MB/s is bound by the frames at 10 Hz, not by the bytes."""
    dive = folder / "dive.nmea"
    dive.write_bytes(nmea_dive(max(60.0, size / 600)))
    mb = dive.stat().st_size / MB
    import_file(dive, folder / "recordings")  # loaded once, outside the clock
    seconds = cpu(lambda: import_file(dive, folder / "recordings"))
    report = import_file(dive, folder / "recordings")
    frames = round(report["time"]["duration"] * 10) + 1
    print(
        f"nmea dive: {mb:.1f} MB, {frames} frames: whole import {mb / seconds:.2f} MB/s CPU, "
        f"{seconds / frames * 1e6:.0f} us a frame ({mb * MB / frames:.0f} bytes), "
        f"{log_hours(seconds, frames):.0f} h of log a CPU minute"
    )


def status_kb(pid: int, key: str) -> int:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise KeyError(key)


def multipart(path: Path, boundary: str) -> tuple[Iterator[bytes], int]:
    head = (
        f'--{boundary}\r\nContent-Disposition: form-data; name="file"; '
        f'filename="{path.name}"\r\nContent-Type: application/octet-stream\r\n\r\n'
    ).encode()
    tail = f"\r\n--{boundary}--\r\n".encode()

    def body() -> Iterator[bytes]:
        yield head
        with open(path, "rb") as f:
            while chunk := f.read(1 << 20):
                yield chunk
        yield tail

    return body(), len(head) + path.stat().st_size + len(tail)


def logged(server: Server, message: str) -> dict[str, object] | None:
    """The server's first log line ``message``, if it has come."""
    for line in Path(server.log.name).read_text(errors="replace").splitlines():
        if line.startswith("{") and f'"message": "{message}"' in line:
            return dict(json.loads(line))
    return None


def memory(folder: Path, size: float) -> None:
    tlog = folder / "big.tlog"
    # a damaged stretch near the end: its place in the report must be right (the server
    # takes up to 2 GiB: offsets past 2**31 are the CLI's and test_import_columns')
    write_tlog(tlog, size, garbage_at=int(size * 0.95))
    mb = tlog.stat().st_size / MB
    data = folder / "server"
    data.mkdir()
    server = Server(data, "--no-demo")
    try:
        pid = server.process.pid
        before = status_kb(pid, "VmRSS") / 1024
        body, length = multipart(tlog, "bench-import")
        conn = http.client.HTTPConnection("127.0.0.1", server.port, timeout=3600)
        t0 = time.monotonic()
        headers = {
            "Content-Type": "multipart/form-data; boundary=bench-import",
            "Content-Length": str(length),
        }
        conn.request("POST", "/api/recordings", body=body, headers=headers)
        answer = conn.getresponse()
        started = json.loads(answer.read())
        uploaded = time.monotonic() - t0
        assert answer.status == 202, started
        path = f"/api/imports/{started['job']['id']}"
        sampled = child_sampled = 0.0
        child: int | None = None
        while True:
            _, job = server.request("GET", path, token=started["owner_token"])
            sampled = max(sampled, status_kb(pid, "VmRSS") / 1024)
            if child is None and (line := logged(server, "import started")) is not None:
                child = int(str(line["pid"]))
            if child is not None:
                # once ended it has no status (or, a zombie, no VmRSS)
                with contextlib.suppress(OSError, KeyError):
                    child_sampled = max(child_sampled, status_kb(child, "VmRSS") / 1024)
            if job["state"] in ("done", "failed"):
                break
            time.sleep(1.0)
        took = time.monotonic() - t0
        hwm = status_kb(pid, "VmHWM") / 1024
        after = status_kb(pid, "VmRSS") / 1024
        ended = logged(server, "import ended")
    finally:
        server.stop()
    print(f"memory: {mb:.0f} MB .tlog uploaded in {uploaded:.0f} s, imported in {took:.0f} s")
    print(f"  job {job['state']}: {job['decoded']} messages decoded")
    report = job.get("report") or {}
    print(f"  report: {report.get('problems')}, {report.get('bytes_skipped')} bytes skipped")
    print(f"  server resident before {before:.0f} MB, peak (VmHWM) {hwm:.0f} MB")
    print(f"  sampled each second while importing: at most {sampled:.0f} MB; after {after:.0f} MB")
    peak = ended["peak_mib"] if ended is not None else "?"
    print(
        f"  the import's child (pid {child}): sampled at most {child_sampled:.0f} MB, "
        f"peak {peak} MB"
    )
    print(f"  target < {TARGET_RSS_MB:.0f} MB: {'met' if hwm < TARGET_RSS_MB else 'NOT met'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--mb", type=float, default=16.0, help="size of the throughput logs, MB (0: none)"
    )
    ap.add_argument("--memory-mb", type=float, default=0.0, help="size of the upload, MB")
    ap.add_argument("--nmea-only", action="store_true", help="the NMEA throughput alone")
    args = ap.parse_args()
    print(machine())
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if args.mb and args.nmea_only:
            nmea_throughput(folder, args.mb * MB, None)
        elif args.mb:
            throughput(folder, args.mb * MB)
        if args.memory_mb:
            memory(folder, args.memory_mb * MB)


if __name__ == "__main__":
    main()
