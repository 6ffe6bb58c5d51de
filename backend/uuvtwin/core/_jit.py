"""One switch for the compiled fast path.

Every numerical kernel of the core is written once, as plain Python over numpy arrays,
tuples and NamedTuples, and decorated with :data:`jit`. With numba (the default) it is
compiled to machine code and cached on disk; with ``NUMBA_DISABLE_JIT=1`` the very same
functions run as plain Python, which is how the tests hold the two paths to each other.
No fastmath: it would let the compiler assume away the NaNs that the run checks for.

Numba's cache checks only the file of the cached function, not the files of the functions
it inlined, so an edited kernel could keep running its old machine code inside a caller
from another module. The cache therefore lives in a folder named by a hash of the whole
core's source: any edit starts a fresh cache.
"""

import hashlib
import os
from pathlib import Path
from typing import Any

import numba


def _cache_dir() -> Path:
    core = Path(__file__).resolve().parent
    digest = hashlib.sha256(numba.__version__.encode())
    for source in sorted(core.rglob("*.py")):
        digest.update(source.relative_to(core).as_posix().encode())
        digest.update(source.read_bytes())
    root = os.environ.get("UUVTWIN_NUMBA_CACHE") or Path.home() / ".cache" / "uuvtwin" / "numba"
    return Path(root) / digest.hexdigest()[:16]


if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = str(_cache_dir())  # type: ignore[attr-defined]

jit: Any = numba.njit(cache=True, error_model="numpy")
"""Decorator for core kernels: ``@jit`` compiles with numba and caches the machine code."""

jit_inline: Any = numba.njit(cache=True, error_model="numpy", inline="always")
"""For a kernel called once a step with large NamedTuple arguments: numba inlines it into
its caller, so the arguments are not copied at every call."""
