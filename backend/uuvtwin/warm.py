"""``uuvtwin warm``: compile (or load) every kernel a run and a session use, once, so the
first ``simulate`` or the server's first frame does not wait for the compiler; then clean
the cache of what this code can no longer use. ``scripts/setup`` runs it."""

import argparse
import json
import logging
import sys
import time
from typing import Any

SESSION_FRAMES = 25
"""Frames a docking session makes here: enough to reach every kernel a frame calls."""


def warm() -> dict[str, Any]:
    """Fly every preset and start a docking session; what it took and what it removed."""
    from uuvtwin.core._jit import KERNELS, clean_cache
    from uuvtwin.core.scenarios.presets import PRESETS, preset
    from uuvtwin.core.scenarios.run import simulate
    from uuvtwin.session.simulated import SimulatedSource

    start = time.perf_counter()
    for name in PRESETS:
        simulate(preset(name), 1)
    source = SimulatedSource(preset("docking"), 1)
    source.step(SESSION_FRAMES)
    source.scene()
    _warm_mavlink()
    return {
        "kernels": len(KERNELS),
        "loaded": _count(KERNELS, "_cache_hits"),
        "compiled": _count(KERNELS, "_cache_misses"),
        "seconds": round(time.perf_counter() - start, 2),
        "cache_files_removed": clean_cache(),
    }


def _warm_mavlink() -> None:
    """The MAVLink decoder's kernels, as a live link and a .tlog import call them (and
    known to :func:`clean_cache`, which would otherwise take their cache files for stale)."""
    import struct
    import tempfile
    from pathlib import Path

    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    from uuvtwin.imports import tlog
    from uuvtwin.imports.report import Report
    from uuvtwin.live.formats.mavlink import Decoder

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    frame = mav.attitude_encode(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0).pack(mav)
    Decoder().feed(frame * 3)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "warm.tlog"
        t0 = 1_700_000_000_000_000  # µs since the Unix epoch, as a ground station stamps
        path.write_bytes(b"".join(struct.pack(">Q", t0 + i) + frame for i in range(3)))
        for _ in tlog.read(path, Report(format="tlog")):
            pass


def _count(kernels: list[Any], counter: str) -> int:
    """Signatures called from Python that were loaded from the cache or compiled (numba's
    own counters; kernels compiled inside those are not counted; none with numba off)."""
    return sum(sum(getattr(k, counter, {}).values()) for k in kernels)


def report_compiles() -> None:
    """Show the core's compiles on stderr (a command line's progress while it waits)."""
    compiles = logging.getLogger("uuvtwin.compile")
    if not compiles.handlers and not logging.getLogger().handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("uuvtwin: %(message)s"))
        compiles.addHandler(handler)
        compiles.setLevel(logging.INFO)


def cmd_warm(_args: argparse.Namespace) -> int:
    report_compiles()
    print(json.dumps(warm()))
    return 0


def add_warm_command(sub: Any) -> None:
    warm_parser = sub.add_parser(
        "warm", help="compile the simulation's kernels now (scripts/setup does), clean the cache"
    )
    warm_parser.set_defaults(func=cmd_warm)
