"""A batch of a campaign's runs, flown one after another in one process: a Dask task.

A batch, not a run, is the task so that a worker loads the compiled kernels once and the
scheduler's cost per task is spread over several runs.
"""

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from uuvtwin.campaign.plan import Run
from uuvtwin.core.scenarios.models import DockingMission, Scenario
from uuvtwin.core.scenarios.presets import apply_overrides
from uuvtwin.core.scenarios.run import Every, fly_scenario

TRACE_FIELDS = ("t", "eta", "desired", "estimate", "mode")
"""What a decimated trace keeps: enough to draw the run and its navigation error."""


@dataclass
class Flown:
    """One run's outcome as a worker returns it."""

    run: Run
    summary: dict[str, Any] | None
    """The run's summary (as simulate's); None when the run raised."""
    cause: str | None
    """Why a docking run failed (None when it docked or is not a docking run)."""
    wall_time_s: float
    """Wall time of the whole run on the worker, the scenario's validation included."""
    trace: dict[str, np.ndarray] | None = None


def failure_cause(scenario: Scenario, summary: dict[str, Any]) -> str | None:
    """The core's one-word ``outcome`` when its summary has one, else the same words read
    from the summary's fields (a core from before outcomes)."""
    mission = scenario.mission
    if not isinstance(mission, DockingMission) or summary["docked"]:
        return None
    if summary.get("outcome"):
        return str(summary["outcome"])
    if not summary["finite"]:
        return "diverged"
    radial = summary["terminal_radial_error_m"]
    if radial is None:
        return "timeout"
    if radial > mission.funnel_radius:
        return "missed_funnel"
    if math.radians(summary["terminal_heading_error_deg"]) > mission.max_heading_error:
        return "heading"
    return "not docked"


def decimated(dt: float, period: float) -> Every:
    """A taker of the run's rows every ``period`` seconds, and its last row (the worker's
    memory is then the same for a run of an hour as for one of a minute)."""
    return Every(max(1, round(period / dt)), TRACE_FIELDS)


def fly_batch(
    scenario: dict[str, Any], runs: list[Run], trace_period: float | None = None
) -> list[Flown]:
    """Fly each run on the base scenario with its settings; a run that raises is kept as a
    failure named by its exception, so one defect does not lose the batch."""
    base = Scenario.model_validate(scenario)
    out = []
    for run in runs:
        t0 = time.perf_counter()
        try:
            flown = apply_overrides(base, run.assignments())
            kept = None if trace_period is None else decimated(flown.dt, trace_period)
            summary, _ = fly_scenario(flown, run.seed, [] if kept is None else [kept.take])
        except Exception as exc:
            error = f"error: {type(exc).__name__}: {exc}"
            out.append(Flown(run, None, error, time.perf_counter() - t0))
            continue
        trace = None if kept is None else kept.rows()
        cause = failure_cause(flown, summary)
        out.append(Flown(run, summary, cause, time.perf_counter() - t0, trace))
    return out
