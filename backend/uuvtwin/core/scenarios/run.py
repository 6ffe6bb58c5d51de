"""Fly a scenario: :func:`simulate` from scenario and seed to summary and trace.

The run's pieces, one a module: :mod:`.prepared` (the kernels' inputs),
:mod:`.navigation_setup` (sensors and filter), :mod:`.camera_fusion` (the camera's
messages), :mod:`.flight` (the chunked compiled flight), :mod:`.trace` and :mod:`.summary`.
Their names used by the shell are exported here too.
"""

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from uuvtwin.core.environment.seabed import Seabed
from uuvtwin.core.scenarios.camera_fusion import camera_view, capture_step
from uuvtwin.core.scenarios.flight import Flight, Taker, advance, settle, take_off
from uuvtwin.core.scenarios.mission import plan
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.navigation_setup import Navigation
from uuvtwin.core.scenarios.outcome import operating_area, outside
from uuvtwin.core.scenarios.prepared import Prepared, initial_state, prepare, streams
from uuvtwin.core.scenarios.summary import navigation_summary, summarise
from uuvtwin.core.scenarios.tally import Tally, tally_for
from uuvtwin.core.scenarios.trace import Every, Trace, Whole, land, sample_path

__all__ = [
    "CHUNK",
    "Every",
    "Flight",
    "Navigation",
    "Prepared",
    "RunResult",
    "Tally",
    "Trace",
    "advance",
    "camera_view",
    "capture_step",
    "fly_scenario",
    "initial_state",
    "land",
    "navigation_summary",
    "plan",
    "prepare",
    "sample_path",
    "settle",
    "simulate",
    "streams",
    "summarise",
    "take_off",
    "tally_for",
]


CHUNK = 20.0
"""s of flight between simulate's progress reports and its looks at the operating area (a
session looks at the same steps: a run that leaves the area ends where simulate's does)."""


@dataclass
class RunResult:
    summary: dict[str, Any]
    trace: Trace
    seabed: Seabed = field(repr=False)


def simulate(
    scenario: Scenario,
    seed: int,
    progress: Callable[[float, float], None] | None = None,
    chunk: float = CHUNK,
) -> RunResult:
    """Run a scenario to its end (duration, or the dock's entry plane)."""
    whole = Whole()
    summary, flight = fly_scenario(scenario, seed, [whole.take], progress, chunk)
    return RunResult(summary=summary, trace=whole.trace(flight), seabed=flight.prep.seabed)


def fly_scenario(
    scenario: Scenario,
    seed: int,
    takers: list[Taker],
    progress: Callable[[float, float], None] | None = None,
    chunk: float = CHUNK,
) -> tuple[dict[str, Any], Flight]:
    """Run a scenario to its end, handing its rows to ``takers`` as its window moves on
    (:class:`Whole` keeps them all, :class:`Every` a row every so often); the summary and the
    landed flight."""
    wall0 = time.perf_counter()
    prep = prepare(scenario, seed)
    per_chunk = max(1, round(chunk / scenario.dt))
    flight = take_off(scenario, prep, seed, per_chunk)
    tally = tally_for(scenario, flight)
    flight.takers += takers
    n = flight.n
    area = operating_area(scenario)
    while flight.k < n:
        going = advance(flight, min(n, flight.k + per_chunk))
        if progress is not None:
            progress(flight.k * flight.dt, scenario.duration)
        if not going or outside(area, float(flight.x[0]), float(flight.x[1])):
            break
    land(flight)
    summary = summarise(scenario, seed, tally, flight.g, time.perf_counter() - wall0)
    summary.update(navigation_summary(flight, tally))
    return summary, flight
