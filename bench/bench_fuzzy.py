"""Fuzzy inference: the compiled kernel against scikit-fuzzy on the same inputs.

Run from backend/:  ``uv run python ../bench/bench_fuzzy.py``

Times, per call, the three outputs (ΔKp, ΔKi, ΔKd) of the paper's default system:
- ours: :func:`uuvtwin.core.control.fuzzy.fuzzy_infer` inside a jitted loop over
  pre-generated random inputs (exact centroid);
- scikit-fuzzy, its fastest reasonable path: input memberships by ``trimf`` vectorised over
  all inputs up front, then per input numpy min/max aggregation on a 121-point output
  universe and ``defuzz(..., 'centroid')``;
- for context, ``skfuzzy.control`` (the full Mamdani API) on a handful of inputs;
- ``pid_step`` (fuzzy and plain) per call in a jitted loop.

Also prints the largest disagreement with skfuzzy on the 121-point universe (mostly its
discretisation) and on a 0.001-step universe (the reference the tests use). Not pass/fail.
"""

import time
from typing import Any

import numba
import numpy as np
import skfuzzy as fuzz

from _common import best, machine
from uuvtwin.core.control.fuzzy import (
    TERMS,
    MembershipSet,
    RuleSet,
    compile_fuzzy,
    fuzzy_infer,
)
from uuvtwin.core.control.pid import ChannelSettings, compile_channel, new_pid_state, pid_step

N_OURS = 300_000
N_SKFUZZY = 3_000
N_CONTROL = 30
N_FINE = 60


# plain njit (no disk cache): these loops are not core kernels
@numba.njit
def infer_many(ft: Any, e_q: np.ndarray, ec_q: np.ndarray, out: np.ndarray) -> None:
    for i in range(e_q.shape[0]):
        a, b, c = fuzzy_infer(ft, e_q[i], ec_q[i])
        out[i, 0] = a
        out[i, 1] = b
        out[i, 2] = c


@numba.njit
def pid_many(ch: Any, state: np.ndarray, errors: np.ndarray, dt: float) -> float:
    s = 0.0
    for i in range(errors.shape[0]):
        s += pid_step(ch, state, errors[i], dt)
    return s


class SkfuzzyLowLevel:
    """The same Mamdani system with skfuzzy's low-level functions on a sampled universe."""

    def __init__(self, ms: MembershipSet, rules: RuleSet, n: int) -> None:
        self.x = np.linspace(-6.0, 6.0, n)
        self.abc = ms.as_array()
        self.out_mf = np.array([fuzz.trimf(self.x, abc) for abc in self.abc])
        self.rules = rules.as_indices()

    def memberships(self, values: np.ndarray) -> np.ndarray:
        """(len(values), 7) memberships, trimf vectorised over all the inputs."""
        return np.stack([fuzz.trimf(values, abc) for abc in self.abc], axis=1)

    def infer(self, mu_e: np.ndarray, mu_ec: np.ndarray) -> list[float]:
        strength = np.fmin.outer(mu_e, mu_ec)  # (7, 7) rule firing strengths
        result = []
        for k in range(3):
            w = np.zeros(7)
            np.maximum.at(w, self.rules[k].ravel(), strength.ravel())
            agg = np.max(np.fmin(w[:, None], self.out_mf), axis=0)
            result.append(0.0 if agg.max() == 0.0 else fuzz.defuzz(self.x, agg, "centroid"))
        return result

    def run(self, e_q: np.ndarray, ec_q: np.ndarray) -> np.ndarray:
        mu_e, mu_ec = self.memberships(e_q), self.memberships(ec_q)
        return np.array([self.infer(mu_e[i], mu_ec[i]) for i in range(e_q.size)])


def skfuzzy_control(ms: MembershipSet, rules: RuleSet, n: int) -> Any:
    from skfuzzy import control as ctrl

    x = np.linspace(-6.0, 6.0, n)
    e = ctrl.Antecedent(x, "e")
    ec = ctrl.Antecedent(x, "ec")
    outs = [ctrl.Consequent(x, name) for name in ("dkp", "dki", "dkd")]
    for var in (e, ec, *outs):
        for t in TERMS:
            var[t] = fuzz.trimf(x, getattr(ms, t).as_tuple())
    tables = (rules.dkp, rules.dki, rules.dkd)
    system = ctrl.ControlSystem(
        [
            ctrl.Rule(
                e[TERMS[r]] & ec[TERMS[c]],
                tuple(outs[k][tables[k][r][c]] for k in range(3)),
            )
            for r in range(7)
            for c in range(7)
        ]
    )
    return ctrl.ControlSystemSimulation(system)


def main() -> None:
    import warnings

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    print(machine() + f", scikit-fuzzy {fuzz.__version__}")
    ms, rules = MembershipSet(), RuleSet()
    ft = compile_fuzzy(ms, ms, rules)
    rng = np.random.default_rng(2022)
    e_q = rng.uniform(-6.0, 6.0, N_OURS)
    ec_q = rng.uniform(-6.0, 6.0, N_OURS)
    out = np.empty((N_OURS, 3))
    infer_many(ft, e_q[:10], ec_q[:10], out[:10])  # compile
    t_ours = best(lambda: infer_many(ft, e_q, ec_q, out)) / N_OURS * 1e6

    sk = SkfuzzyLowLevel(ms, rules, 121)
    sub_e, sub_ec = e_q[:N_SKFUZZY], ec_q[:N_SKFUZZY]
    sk.run(sub_e[:5], sub_ec[:5])
    t0 = time.perf_counter()
    ref121 = sk.run(sub_e, sub_ec)
    t_sk = (time.perf_counter() - t0) / N_SKFUZZY * 1e6
    err121 = np.abs(ref121 - out[:N_SKFUZZY]).max()

    fine = SkfuzzyLowLevel(ms, rules, 12001)
    ref_fine = fine.run(e_q[:N_FINE], ec_q[:N_FINE])
    err_fine = np.abs(ref_fine - out[:N_FINE]).max()

    sim = skfuzzy_control(ms, rules, 121)
    t0 = time.perf_counter()
    for i in range(N_CONTROL):
        sim.input["e"] = e_q[i]
        sim.input["ec"] = ec_q[i]
        sim.compute()
    t_ctrl = (time.perf_counter() - t0) / N_CONTROL * 1e6

    # a smooth error sweeping the default ranges: e in about ±1.3, de/dt in about ±0.7 per s
    t = 0.1 * np.arange(N_OURS)
    errors = np.sin(0.3 * t) + 0.3 * np.sin(1.1 * t) + rng.normal(0.0, 0.002, N_OURS)
    pid_times = {}
    for fuzzy in (True, False):
        ch = compile_channel(ChannelSettings(), fuzzy)
        pid_many(ch, new_pid_state(), errors[:10], 0.1)

        def run(ch: Any = ch) -> None:
            pid_many(ch, new_pid_state(), errors, 0.1)

        pid_times[fuzzy] = best(run) / N_OURS * 1e6

    print("fuzzy inference, 3 outputs, per call (paper's default system, random inputs):")
    print(f"  ours (numba, exact centroid)        {t_ours:10.3f} µs   ({N_OURS} inputs)")
    print(f"  skfuzzy low-level, 121-pt universe  {t_sk:10.1f} µs   ({N_SKFUZZY} inputs)")
    print(f"  skfuzzy.control, 121-pt universe    {t_ctrl:10.1f} µs   ({N_CONTROL} inputs)")
    print(f"  ratio skfuzzy low-level / ours      {t_sk / t_ours:10.0f} x")
    print(f"  ratio skfuzzy.control / ours        {t_ctrl / t_ours:10.0f} x")
    print(f"max |ours - skfuzzy 121-pt|           {err121:10.2e}  (universe units of 12)")
    print(f"max |ours - skfuzzy 0.001 step|       {err_fine:10.2e}  ({N_FINE} inputs)")
    print("pid_step per call (numba loop):")
    print(f"  fuzzy PID                           {pid_times[True]:10.3f} µs")
    print(f"  plain PID                           {pid_times[False]:10.3f} µs")


if __name__ == "__main__":
    main()
