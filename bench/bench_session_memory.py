"""A simulated session's memory for a minute's run and an hour's, against another checkout.

Run from backend/:  ``uv run python ../bench/bench_session_memory.py OTHER_CHECKOUT``

Each tree runs in its own process (``--sample``): the docking on the estimate (every sensor,
the camera) as a session flies it (:class:`uuvtwin.session.simulated.SimulatedSource`,
frames and camera images let go as the session does once sent and recorded), 60 s and
3600 s long with the dock 4.9 km off (the hour's run docks at ~3300 s), measured right after
its start, at mid-run and once it has ended: the bytes tracemalloc sees allocated (numpy's
arrays included) and the growth of the resident set. The kernels are loaded before the
first measure (a tiny run), so neither counts the compiler.
"""

import json
import subprocess
import sys
import time
from pathlib import Path

from _common import machine

HERE = Path(__file__).resolve().parent.parent
RUNS = ((60.0, 30.0), (3600.0, 1800.0))
"""(duration, mid-run), s."""


def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def sample(duration: float, mid: float) -> dict[str, float]:
    import gc
    import tracemalloc

    from uuvtwin.core.scenarios.models import Scenario
    from uuvtwin.core.scenarios.presets import preset
    from uuvtwin.session.simulated import SimulatedSource

    def scenario(d: float) -> Scenario:
        data = preset("docking").model_dump()
        data["duration"] = d
        data["mission"]["dock_position"] = (3500.0, 3500.0, 25.0)
        return Scenario.model_validate(data)

    SimulatedSource(scenario(2.0), 1).step(10)
    gc.collect()
    rss0 = _rss()
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    cpu0 = time.process_time()
    source = SimulatedSource(scenario(duration), 1)
    start = tracemalloc.get_traced_memory()[0] - base, _rss() - rss0
    while source.t < mid:
        source.step(250)
        source.camera_messages()
    flying = tracemalloc.get_traced_memory()[0] - base, _rss() - rss0
    while not source.finished:
        source.step(250)
        source.camera_messages()
    ended = tracemalloc.get_traced_memory()[0] - base
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    mib = 2**20
    return {
        "traced_start_mib": start[0] / mib,
        "traced_mid_mib": flying[0] / mib,
        "traced_ended_mib": ended / mib,
        "traced_peak_mib": peak / mib,
        "rss_start_mib": start[1] / mib,
        "rss_mid_mib": flying[1] / mib,
        "cpu_s": time.process_time() - cpu0,
    }


def main() -> None:
    other = Path(sys.argv[1]).resolve()
    print(machine())
    print(f"load average: {Path('/proc/loadavg').read_text().split()[:3]}")
    command = ["uv", "run", "--quiet", "--frozen", "python", str(Path(__file__).resolve())]
    for duration, mid in RUNS:
        for tree in (other, HERE):
            out = subprocess.run(
                [*command, "--sample", str(duration), str(mid)],
                cwd=tree / "backend",
                check=True,
                capture_output=True,
                text=True,
            ).stdout
            figures = json.loads(out.splitlines()[-1])
            shown = ", ".join(f"{k} {v:.1f}" for k, v in figures.items())
            print(f"{tree.name:>10} {duration:6.0f} s run (mid {mid:.0f} s): {shown}")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--sample"]:
        print(json.dumps(sample(float(sys.argv[2]), float(sys.argv[3]))))
    else:
        main()
