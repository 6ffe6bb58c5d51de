"""Control: the paper's fuzzy PID (section 3.2.2) and plain PID, one channel at a time.

- :mod:`.fuzzy`: the seven terms, the paper's rule tables (Tables 1-3, as printed), membership
  and rule settings, quantization onto [-6, 6], and the compiled Mamdani inference
  (min / min / max / exact centroid).
- :mod:`.pid`: channel settings, :func:`compile_channel`, and :func:`pid_step`, the one
  kernel that is a fuzzy PID (``fuzzy=True``) or a plain PID (``fuzzy=False``).

Settings are pydantic models (validated JSON from the web form); ``compile_*`` turns them
into NamedTuples of arrays that the numba kernels take.
"""

from uuvtwin.core.control.fuzzy import (
    PAPER_DKD,
    PAPER_DKI,
    PAPER_DKP,
    TERMS,
    FuzzyTables,
    MembershipSet,
    RuleSet,
    Triangle,
    compile_fuzzy,
    fuzzy_infer,
    quantize,
)
from uuvtwin.core.control.pid import (
    PID_STATE_SIZE,
    ChannelSettings,
    ChannelTables,
    compile_channel,
    new_pid_state,
    pid_gains,
    pid_step,
    ssa,
)

__all__ = [
    "PAPER_DKD",
    "PAPER_DKI",
    "PAPER_DKP",
    "PID_STATE_SIZE",
    "TERMS",
    "ChannelSettings",
    "ChannelTables",
    "FuzzyTables",
    "MembershipSet",
    "RuleSet",
    "Triangle",
    "compile_channel",
    "compile_fuzzy",
    "fuzzy_infer",
    "new_pid_state",
    "pid_gains",
    "pid_step",
    "quantize",
    "ssa",
]
