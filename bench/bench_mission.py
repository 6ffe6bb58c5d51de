"""Real-time factor of the paper's missions, end to end.

Run from backend/:  ``uv run python ../bench/bench_mission.py``

``simulate()`` from the scenario to the summary: building the environment, the compiled
mission loop, the trace and the summary. The docking mission (1414 m, ~950 s simulated)
flown on the true state (target >= 3000x) and on navigation with every sensor, the camera
rendered and processed at 10 Hz from 50 m (target >= 300x), seeds 1-5; the spiral (300 s)
on the true state. Baseline measured in this run: the same code as plain Python
(``NUMBA_DISABLE_JIT=1``, in a subprocess) on the mission's first 10 s.
"""

import json
import statistics
import sys
import time

from _common import machine, run_plain
from uuvtwin.core.scenarios.presets import preset
from uuvtwin.core.scenarios.run import simulate

VARIANTS = {
    "docking-truth": ("docking", False, 3000.0),
    "docking-navigation": ("docking", True, 300.0),
    "spiral-truth": ("spiral", False, None),
}


def rtf(variant: str, seed: int, duration: float | None = None) -> float:
    name, navigation, _ = VARIANTS[variant]
    scenario = preset(name)
    scenario.navigation.enabled = navigation
    if duration is not None:
        scenario = scenario.model_copy(update={"duration": duration})
    t0 = time.perf_counter()
    summary = simulate(scenario, seed).summary
    return float(summary["sim_time_s"]) / (time.perf_counter() - t0)


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--plain":
        print(json.dumps({"rtf": rtf(sys.argv[2], 1, duration=10.0)}))
        return
    print(machine())
    for variant, (_, _, target) in VARIANTS.items():
        seeds = range(1, 6) if target else range(1, 4)
        rtf(variant, 1, duration=5.0)  # compile (or load the cache) outside the timing
        factors = [rtf(variant, seed) for seed in seeds]
        median = statistics.median(factors)
        baseline = run_plain(__file__, variant)["rtf"]
        print(
            f"{variant:19s} real-time factor median {median:7.0f}x (min {min(factors):.0f}, "
            f"max {max(factors):.0f}, seeds {seeds.start}-{seeds.stop - 1}); plain Python "
            f"{baseline:.1f}x; compiled/plain {median / baseline:.0f}"
        )
        if target:
            print(f"  target >= {target:.0f}x: {median / target:.2f} of target")


if __name__ == "__main__":
    main()
