"""What every benchmark prints and how it times: the machine line, best-of-N wall time."""

import os
import platform
import time
from collections.abc import Callable

import numba
import numpy as np


def machine() -> str:
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"machine: {model}, {os.cpu_count()} cores; Python {platform.python_version()}, "
        f"numpy {np.__version__}, numba {numba.__version__}"
    )


def best(fn: Callable[[], object], repeats: int = 5) -> float:
    """Shortest of ``repeats`` wall times (s): the run least disturbed by the machine."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)
