"""Mamdani fuzzy inference of the paper's fuzzy PID (Li, Huang, Chen 2022, section 3.2.2).

Two inputs, the quantized error ``e_q`` and error rate ``ec_q``, and three outputs, the gain
corrections ΔKp, ΔKi, ΔKd; all live on the universe [-6, 6] with the seven terms
NB NM NS ZO PS PM PB (paper Fig. 6: triangles, peaks at -6, -4, ..., 6).

Inference is the textbook Mamdani one, as scikit-fuzzy does it:

- firing strength of rule (row r of e, column c of ec) = min(μ_r(e_q), μ_c(ec_q));
- implication min (the consequent is clipped at the firing strength);
- aggregation max;
- defuzzification by centroid.

The centroid is *exact*, not taken over a sampled output universe. The aggregated set is
piecewise linear: every clipped term is a trapezoid, and the set bends only at trapezoid
corners or where pieces of two trapezoids cross. The kernel collects those x, sorts them and
integrates the trapezoids between them in closed form. A sampled universe (tried first, 121 or
241 points, the usual choice) has an O(h) error whenever a firing strength is small: the
clipped ramps are then narrower than the grid step. Against a 0.001-step reference that was up
to 0.07 (121 points) and 0.02 (241 points) universe units on edited breakpoints, for the same
cost as the exact centroid (about 2 µs for the three outputs).

Speed: only the nonzero input memberships are visited (≤ 2 per input with the default
triangles, hence ≤ 4 rules fire), firing strengths are merged per consequent term (max), and
the centroid works on the few active terms only. Nothing assumes the default breakpoints:
edited triangles that overlap more just make more rules fire.

Quantization (the paper's formula, corrected): an input range [i, j] maps to the universe by
``12 / (j - i) * (x - (i + j) / 2)``, clipped to [-6, 6]. The paper prints ``x + (i+j)/2``,
which sends i and j to -6 and +6 only when i + j = 0.

The rule tables :data:`PAPER_DKP`, :data:`PAPER_DKI`, :data:`PAPER_DKD` are the paper's Tables
1-3 exactly as printed (rows e NB..PB, columns ec NB..PB). Two cells differ from the usual
fuzzy-PID tables (ΔKp e=ZO ec=NS is PM, usually PS; ΔKi e=NB ec=PS is PS, usually NS); they are
kept as printed on purpose and a test pins them. Table 3 prints row PS as a single "ZO": the
whole row is ZO.
"""

import math
from typing import Annotated, Any, Literal, NamedTuple

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.borrowed import stack_array

TERMS: tuple[str, ...] = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
"""The seven linguistic terms, negative big ... positive big, in universe order."""

N_TERMS = 7
UNIVERSE_MIN = -6.0
UNIVERSE_MAX = 6.0
MU_EPS = 1e-12
"""Memberships at or below this count as zero (floating-point rounding at a foot)."""
CAND_SIZE = 2 + 4 * N_TERMS + 9 * (N_TERMS * (N_TERMS - 1) // 2)
"""Scratch size for :func:`clipped_centroid`: the two ends, 4 corners per term, and up to 9
crossings per pair of terms."""

_FBUF_SIZE = 5 * N_TERMS + CAND_SIZE + 4 * 3 * N_TERMS
"""fuzzy_infer's float scratch: memberships, strengths, candidates, pieces."""
_IBUF_SIZE = 3 * N_TERMS
"""fuzzy_infer's index scratch."""

Term = Literal["NB", "NM", "NS", "ZO", "PS", "PM", "PB"]
_Seven = Field(min_length=7, max_length=7)
RuleTable = Annotated[tuple[Annotated[tuple[Term, ...], _Seven], ...], _Seven]
"""7 × 7 terms; the sizes are in the type so that the JSON Schema (and the form built on it)
says so too."""

# Paper Table 1, ΔKp. Rows e = NB..PB, columns ec = NB..PB.
PAPER_DKP: RuleTable = (
    ("PB", "PB", "PM", "PM", "PS", "ZO", "ZO"),
    ("PB", "PB", "PM", "PS", "PS", "ZO", "NS"),
    ("PM", "PM", "PM", "PS", "ZO", "NS", "NS"),
    ("PM", "PM", "PM", "ZO", "NS", "NM", "NM"),  # e=ZO, ec=NS: PM as printed (usually PS)
    ("PS", "PS", "ZO", "NS", "NS", "NM", "NM"),
    ("PS", "ZO", "NS", "NM", "NM", "NM", "NB"),
    ("ZO", "ZO", "NM", "NM", "NM", "NB", "NB"),
)
"""Paper Table 1: fuzzy rules of ΔKp, exactly as printed."""

# Paper Table 2, ΔKi.
PAPER_DKI: RuleTable = (
    ("NB", "NB", "NM", "NM", "PS", "ZO", "ZO"),  # e=NB, ec=PS: PS as printed (usually NS)
    ("NB", "NB", "NM", "NS", "NS", "ZO", "ZO"),
    ("NB", "NM", "NS", "NS", "ZO", "PS", "PS"),
    ("NM", "NM", "NS", "ZO", "PS", "PM", "PM"),
    ("NM", "NS", "ZO", "PS", "PS", "PM", "PB"),
    ("ZO", "ZO", "PS", "PS", "PM", "PB", "PB"),
    ("ZO", "ZO", "PS", "PM", "PM", "PB", "PB"),
)
"""Paper Table 2: fuzzy rules of ΔKi, exactly as printed."""

# Paper Table 3, ΔKd.
PAPER_DKD: RuleTable = (
    ("PS", "NS", "NB", "NB", "NB", "NM", "PS"),
    ("PS", "NS", "NB", "NM", "NM", "NS", "ZO"),
    ("ZO", "NS", "NM", "NM", "NS", "NS", "ZO"),
    ("ZO", "NS", "NS", "NS", "NS", "NS", "ZO"),
    ("ZO", "ZO", "ZO", "ZO", "ZO", "ZO", "ZO"),  # printed as one "ZO" spanning the row
    ("PB", "NS", "PS", "PS", "PS", "PS", "PB"),
    ("PB", "PM", "PM", "PM", "PS", "PS", "PB"),
)
"""Paper Table 3: fuzzy rules of ΔKd, exactly as printed (row PS all ZO)."""


# --------------------------------------------------------------------------------------------
# Settings (pydantic, edited as JSON from the web form)
# --------------------------------------------------------------------------------------------


class Triangle(BaseModel):
    """A triangular membership function with feet a, c and peak b (a ≤ b ≤ c, a < c).

    a = b (or b = c) is a shoulder: the membership jumps to 1 at b. Outside [a, c] it is 0.
    Also accepted as a JSON list ``[a, b, c]``.
    """

    model_config = ConfigDict(extra="forbid")

    a: float = Field(-1.0, description="left foot (membership 0), universe units [-6, 6]")
    b: float = Field(0.0, description="peak (membership 1), universe units [-6, 6]")
    c: float = Field(1.0, description="right foot (membership 0), universe units [-6, 6]")

    @model_validator(mode="before")
    @classmethod
    def _from_list(cls, data: Any) -> Any:
        if isinstance(data, list | tuple):
            if len(data) != 3:
                raise ValueError(
                    f"a triangle is [a, b, c] with 3 breakpoints, got {len(data)} values"
                )
            return {"a": data[0], "b": data[1], "c": data[2]}
        return data

    @model_validator(mode="after")
    def _check(self) -> "Triangle":
        a, b, c = self.a, self.b, self.c
        if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
            raise ValueError(f"triangle breakpoints must be finite, got a={a}, b={b}, c={c}")
        if not (a <= b <= c):
            raise ValueError(
                f"triangle breakpoints must satisfy a ≤ b ≤ c, got a={a}, b={b}, c={c}"
            )
        if not a < c:
            raise ValueError(f"triangle has zero width: a = c = {a} (need a < c)")
        return self

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.a, self.b, self.c)


def _tri(a: float, b: float, c: float) -> Triangle:
    return Triangle(a=a, b=b, c=c)


class MembershipSet(BaseModel):
    """The seven triangles NB..PB on the universe [-6, 6] (paper Fig. 6 by default)."""

    model_config = ConfigDict(extra="forbid")

    NB: Triangle = Field(default_factory=lambda: _tri(-6, -6, -4), description="negative big")
    NM: Triangle = Field(default_factory=lambda: _tri(-6, -4, -2), description="negative medium")
    NS: Triangle = Field(default_factory=lambda: _tri(-4, -2, 0), description="negative small")
    ZO: Triangle = Field(default_factory=lambda: _tri(-2, 0, 2), description="zero")
    PS: Triangle = Field(default_factory=lambda: _tri(0, 2, 4), description="positive small")
    PM: Triangle = Field(default_factory=lambda: _tri(2, 4, 6), description="positive medium")
    PB: Triangle = Field(default_factory=lambda: _tri(4, 6, 6), description="positive big")

    @model_validator(mode="after")
    def _overlap_universe(self) -> "MembershipSet":
        for t in TERMS:
            tr: Triangle = getattr(self, t)
            if not (tr.a < UNIVERSE_MAX and tr.c > UNIVERSE_MIN):
                raise ValueError(
                    f"{t}: triangle (a={tr.a}, b={tr.b}, c={tr.c}) does not overlap the universe "
                    f"(-6, 6); need a < 6 and c > -6"
                )
        return self

    def as_array(self) -> np.ndarray:
        """The breakpoints as a (7, 3) float64 array, rows NB..PB, columns a, b, c."""
        return np.array([getattr(self, t).as_tuple() for t in TERMS], dtype=np.float64)


def _check_table(name: str, value: Any) -> Any:
    if not isinstance(value, list | tuple) or len(value) != N_TERMS:
        n = len(value) if isinstance(value, list | tuple) else type(value).__name__
        raise ValueError(f"{name}: a rule table has 7 rows (e = NB..PB), got {n}")
    for r, row in enumerate(value):
        if not isinstance(row, list | tuple) or len(row) != N_TERMS:
            n = len(row) if isinstance(row, list | tuple) else type(row).__name__
            raise ValueError(f"{name}: row e={TERMS[r]} must have 7 cells (ec = NB..PB), got {n}")
        for c, cell in enumerate(row):
            if cell not in TERMS:
                raise ValueError(
                    f"{name}: unknown term {cell!r} at row e={TERMS[r]}, column ec={TERMS[c]}; "
                    f"expected one of {', '.join(TERMS)}"
                )
    return value


class RuleSet(BaseModel):
    """The three 7×7 rule tables: ``table[r][c]`` is the consequent when e is TERMS[r] and ec
    is TERMS[c]. Defaults are the paper's Tables 1-3 exactly as printed."""

    model_config = ConfigDict(extra="forbid")

    dkp: RuleTable = Field(
        PAPER_DKP, description="ΔKp consequents, rows e NB..PB, columns ec NB..PB (term names)"
    )
    dki: RuleTable = Field(
        PAPER_DKI, description="ΔKi consequents, rows e NB..PB, columns ec NB..PB (term names)"
    )
    dkd: RuleTable = Field(
        PAPER_DKD, description="ΔKd consequents, rows e NB..PB, columns ec NB..PB (term names)"
    )

    @field_validator("dkp", "dki", "dkd", mode="before")
    @classmethod
    def _check_tables(cls, value: Any, info: ValidationInfo) -> Any:
        return _check_table(str(info.field_name), value)

    def as_indices(self) -> np.ndarray:
        """Consequent term indices as a (3, 7, 7) int64 array: [output, e row, ec column]."""
        return np.array(
            [
                [[TERMS.index(cell) for cell in row] for row in table]
                for table in (self.dkp, self.dki, self.dkd)
            ],
            dtype=np.int64,
        )


# --------------------------------------------------------------------------------------------
# Compiled tables and kernels
# --------------------------------------------------------------------------------------------


class FuzzyTables(NamedTuple):
    """Everything the inference kernel needs, compiled once per settings change."""

    in_abc: np.ndarray
    """(7, 3) float64 input triangles (a, b, c), rows NB..PB, shared by e and ec."""
    out_abc: np.ndarray
    """(7, 3) float64 output triangles (a, b, c), rows NB..PB, shared by the 3 outputs."""
    rules: np.ndarray
    """(3, 7, 7) int64 consequent term index, [output ΔKp/ΔKi/ΔKd, e row, ec column]."""


def compile_fuzzy(inputs: MembershipSet, outputs: MembershipSet, rules: RuleSet) -> FuzzyTables:
    """Compile settings into arrays for :func:`fuzzy_infer` (run once per settings change)."""
    return FuzzyTables(
        in_abc=np.ascontiguousarray(inputs.as_array()),
        out_abc=np.ascontiguousarray(outputs.as_array()),
        rules=np.ascontiguousarray(rules.as_indices()),
    )


@jit
def quantize(x: float, lo: float, hi: float) -> float:
    """Map x from the input range [lo, hi] onto the universe [-6, 6], clipped.

    ``12 / (hi - lo) * (x - (lo + hi) / 2)``: the paper's formula with its sign corrected.
    """
    q = 12.0 / (hi - lo) * (x - 0.5 * (lo + hi))
    if q < UNIVERSE_MIN:
        return UNIVERSE_MIN
    if q > UNIVERSE_MAX:
        return UNIVERSE_MAX
    return q


@jit_inline
def tri(a: float, b: float, c: float, x: float) -> float:
    """Membership of x in the triangle (a, b, c): 1 at b, 0 outside (a, c), as skfuzzy.trimf."""
    if x == b:
        return 1.0
    if a < x < b:
        return (x - a) / (b - a)
    if b < x < c:
        return (c - x) / (c - b)
    return 0.0


@jit_inline
def _add(cand: np.ndarray, n: int, x: float) -> int:
    """Append x to cand[:n] if it lies inside the universe; return the new count."""
    if UNIVERSE_MIN < x < UNIVERSE_MAX:
        cand[n] = x
        return n + 1
    return n


@jit_inline
def _envelope(
    abc: np.ndarray, w: np.ndarray, act: np.ndarray, na: int, x: float
) -> tuple[float, float]:
    """Left and right limit at x of the set max over active t of min(w[t], μ_t)."""
    fl = 0.0
    fr = 0.0
    for j in range(na):
        t = act[j]
        a = abc[t, 0]
        b = abc[t, 1]
        c = abc[t, 2]
        # left limit of the triangle
        if a < x <= b:
            m = (x - a) / (b - a)
        elif b < x <= c:
            m = (c - x) / (c - b)
        else:
            m = 0.0
        fl = max(fl, min(w[t], m))
        # right limit
        if a <= x < b:
            m = (x - a) / (b - a)
        elif b <= x < c:
            m = (c - x) / (c - b)
        else:
            m = 0.0
        fr = max(fr, min(w[t], m))
    return fl, fr


@jit
def clipped_centroid(
    abc: np.ndarray, w: np.ndarray, act: np.ndarray, cand: np.ndarray, seg: np.ndarray
) -> float:
    """Exact centroid on [-6, 6] of the set max_t min(w[t], μ_t) (Mamdani: min implication,
    max aggregation); 0 when the set is empty.

    ``abc`` (7, 3) output triangles, ``w`` (7,) strength per consequent term; ``act`` (7,)
    int64, ``cand`` (:data:`CAND_SIZE`,) and ``seg`` (21, 4) are scratch buffers.

    The set is piecewise linear. Each clipped term is a trapezoid with corners a, xl, xr, c
    (xl, xr where μ_t = w[t]) made of three straight pieces (rise, plateau, fall); the set
    can only bend at those corners or where a piece of one term crosses a piece of another.
    All such x in (-6, 6) are collected and sorted, and the set is integrated exactly as
    trapezoids between them (left/right limits at vertical edges, a = b or b = c).
    """
    na = 0
    for t in range(N_TERMS):
        if w[t] > 0.0:
            act[na] = t
            na += 1
    if na == 0:
        return 0.0
    cand[0] = UNIVERSE_MIN
    n = 1
    ns = 0  # pieces y = m x + q on [x0, x1]
    for j in range(na):
        t = act[j]
        a = abc[t, 0]
        b = abc[t, 1]
        c = abc[t, 2]
        wt = w[t]
        first = ns
        xl = a + wt * (b - a)
        xr = c - wt * (c - b)
        n = _add(cand, n, a)
        n = _add(cand, n, xl)
        n = _add(cand, n, xr)
        n = _add(cand, n, c)
        if b > a:
            seg[ns, 0] = 1.0 / (b - a)
            seg[ns, 1] = -a / (b - a)
            seg[ns, 2] = a
            seg[ns, 3] = xl
            ns += 1
        seg[ns, 0] = 0.0
        seg[ns, 1] = wt
        seg[ns, 2] = xl
        seg[ns, 3] = xr
        ns += 1
        if c > b:
            seg[ns, 0] = -1.0 / (c - b)
            seg[ns, 1] = c / (c - b)
            seg[ns, 2] = xr
            seg[ns, 3] = c
            ns += 1
        # crossings of this term's pieces with those of the earlier terms
        for u in range(first, ns):
            m1 = seg[u, 0]
            for v in range(first):
                m2 = seg[v, 0]
                if m1 != m2:
                    x = (seg[v, 1] - seg[u, 1]) / (m1 - m2)
                    if seg[u, 2] < x < seg[u, 3] and seg[v, 2] < x < seg[v, 3]:
                        n = _add(cand, n, x)
    cand[n] = UNIVERSE_MAX
    n += 1
    # insertion sort: a few dozen values at most
    for i in range(2, n - 1):
        x = cand[i]
        k = i - 1
        while cand[k] > x:
            cand[k + 1] = cand[k]
            k -= 1
        cand[k + 1] = x
    area = 0.0
    moment = 0.0
    x0 = cand[0]
    f0 = _envelope(abc, w, act, na, x0)[1]
    for i in range(1, n):
        x1 = cand[i]
        if x1 > x0:
            f1, f1r = _envelope(abc, w, act, na, x1)
            h = x1 - x0
            area += 0.5 * h * (f0 + f1)
            moment += h / 6.0 * (f0 * (2.0 * x0 + x1) + f1 * (x0 + 2.0 * x1))
            x0 = x1
            f0 = f1r
    if area <= 0.0:
        return 0.0
    return moment / area


@jit
def fuzzy_infer(ft: FuzzyTables, e_q: float, ec_q: float) -> tuple[float, float, float]:
    """Mamdani inference: (ΔKp, ΔKi, ΔKd) in universe units [-6, 6] for e_q, ec_q in [-6, 6].

    Firing min, implication min, aggregation max, exact centroid (:func:`clipped_centroid`).
    Inputs outside [-6, 6] are clipped. An output is 0 when none of its rules fires.
    """
    e_q = min(max(e_q, UNIVERSE_MIN), UNIVERSE_MAX)
    ec_q = min(max(ec_q, UNIVERSE_MIN), UNIVERSE_MAX)
    # scratch on the stack: no allocation, no reference counts (three calls every 5th step)
    fbuf = stack_array(_FBUF_SIZE, np.float64)
    for i in range(2 * N_TERMS, 5 * N_TERMS):
        fbuf[i] = 0.0  # w; the rest is written before it is read
    mu_e = fbuf[0:N_TERMS]
    mu_ec = fbuf[N_TERMS : 2 * N_TERMS]
    w = fbuf[2 * N_TERMS : 5 * N_TERMS].reshape((3, N_TERMS))
    cand = fbuf[5 * N_TERMS : 5 * N_TERMS + CAND_SIZE]
    seg = fbuf[5 * N_TERMS + CAND_SIZE :].reshape((3 * N_TERMS, 4))
    ibuf = stack_array(_IBUF_SIZE, np.int64)
    i_e = ibuf[0:N_TERMS]
    i_ec = ibuf[N_TERMS : 2 * N_TERMS]
    act = ibuf[2 * N_TERMS :]
    abc = ft.in_abc
    ne = 0
    nec = 0
    # A membership below MU_EPS is rounding at a triangle's foot, not a rule firing: with
    # it, a set clipped at 1e-16 would decide the centroid alone (hypothesis found one).
    for t in range(N_TERMS):
        m = tri(abc[t, 0], abc[t, 1], abc[t, 2], e_q)
        if m > MU_EPS:
            mu_e[ne] = m
            i_e[ne] = t
            ne += 1
        m = tri(abc[t, 0], abc[t, 1], abc[t, 2], ec_q)
        if m > MU_EPS:
            mu_ec[nec] = m
            i_ec[nec] = t
            nec += 1
    # only the nonzero memberships fire; w[k, t] = strongest rule of output k concluding t
    for p in range(ne):
        r = i_e[p]
        for q in range(nec):
            c = i_ec[q]
            s = min(mu_e[p], mu_ec[q])
            for k in range(3):
                t = ft.rules[k, r, c]
                if s > w[k, t]:
                    w[k, t] = s
    out = ft.out_abc
    return (
        clipped_centroid(out, w[0], act, cand, seg),
        clipped_centroid(out, w[1], act, cand, seg),
        clipped_centroid(out, w[2], act, cand, seg),
    )
