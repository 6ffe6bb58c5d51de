"""The full control step and the vehicle model alone: compiled against plain Python.

Run from backend/:  ``uv run python ../bench/bench_control_step.py``

One control step = sample the water (current + waves) + guidance (projection on the path,
line of sight) + the three fuzzy-PID channels + one RK4 step of the 6-DOF model + storing
the trace row, exactly the loop of the docking mission (:func:`fly`). It is timed over the
whole mission compiled, and over a few hundred steps of the same code as plain Python
(``NUMBA_DISABLE_JIT=1``, in a subprocess): the baseline measured in this run. Target:
<= 3 us a step compiled. Variants: fuzzy rules every step instead of at 10 Hz; the RK4
step of the vehicle alone.
"""

import json
import sys
from typing import Any

import numba
import numpy as np

from _common import best, machine, run_plain
from uuvtwin.core.environment.sea import calm
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.presets import apply_overrides, preset
from uuvtwin.core.scenarios.run import Prepared, advance, prepare, take_off
from uuvtwin.core.vehicle.dynamics import new_workspace, rk4_step

TARGET_US = 3.0
PLAIN_STEPS = 300


def fly_steps(scenario: Scenario, prep: Prepared, n: int) -> int:
    flight = take_off(scenario, prep, 1)
    advance(flight, n)
    return flight.k


@numba.njit
def rk4_many(
    m: Any,
    ocean: Any,
    x: np.ndarray,
    u: np.ndarray,
    currents: np.ndarray,
    n: int,
    dt: float,
    work: np.ndarray,
) -> None:
    for k in range(n):
        c0, c1 = currents[k], currents[k + 1]
        rk4_step(m, ocean, k * dt, x, u, (c0[0], c0[1], c0[2]), (c1[0], c1[1], c1[2]), dt, work)


def cruising(prep: Prepared) -> np.ndarray:
    x = prep.x0.copy()
    x[2], x[6], x[12] = 25.0, 1.5, 150.0
    return x


def per_step_us(variant: str, n: int, repeats: int) -> float:
    """Microseconds per step of ``variant`` ('mission', 'mission-rules-every-step', 'rk4')."""
    scenario = preset("docking")
    scenario.navigation.enabled = False  # the control step of the truth loop (issue 2)
    if variant == "mission-rules-every-step":
        scenario = apply_overrides(scenario, [f"autopilot.gain_update_period={scenario.dt}"])
    prep = prepare(scenario, 1)
    dt = scenario.dt
    if variant == "rk4":
        # the vehicle alone, deep (no waves felt), in the mission's current
        u = np.array([150.0, 0.0, 0.0])
        work = new_workspace()
        ocean = calm()
        rk4_many(prep.model, ocean, cruising(prep), u, prep.currents, 10, dt, work)
        seconds = best(
            lambda: rk4_many(prep.model, ocean, cruising(prep), u, prep.currents, n, dt, work),
            repeats,
        )
        return seconds / n * 1e6
    fly_steps(scenario, prep, 10)  # compile outside the timing
    steps = fly_steps(scenario, prep, n)
    return best(lambda: fly_steps(scenario, prep, n), repeats) / steps * 1e6


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--plain":
        print(json.dumps({"us": per_step_us(sys.argv[2], PLAIN_STEPS, 1)}))
        return
    print(machine())
    print(f"{'variant':34s} {'compiled us':>12s} {'plain us':>10s} {'plain/compiled':>15s}")
    for variant in ("mission", "mission-rules-every-step", "rk4"):
        compiled = per_step_us(variant, 47_000, 5)
        baseline = run_plain(__file__, variant)["us"]
        print(f"{variant:34s} {compiled:12.2f} {baseline:10.1f} {baseline / compiled:15.0f}")
        if variant == "mission":
            print(
                f"  full control step: {compiled:.2f} us, target {TARGET_US} us: "
                f"{TARGET_US / compiled:.2f} of target speed"
            )


if __name__ == "__main__":
    main()
