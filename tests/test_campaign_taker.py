"""A campaign's worker keeps a run's rows every so often as the run flies (``trace.Every``),
not its whole trace: the rows the whole trace has at those steps, in memory that does not grow
with the run's duration.

References: :func:`simulate`'s whole trace, decimated as the campaign did before; tracemalloc.
"""

import gc
import tracemalloc

import numpy as np
import pytest

from uuvtwin.campaign.batch import TRACE_FIELDS, decimated, fly_batch
from uuvtwin.campaign.plan import Run
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.presets import preset
from uuvtwin.core.scenarios.run import Every, Trace, fly_scenario, simulate


def _docking(duration: float, dock: tuple[float, float, float]) -> Scenario:
    data = preset("docking").model_dump()
    data["duration"] = duration
    data["mission"]["dock_position"] = dock
    return Scenario.model_validate(data)


NEAR = _docking(300.0, (110.0, 110.0, 10.0))
"""A docking 155 m off, on the estimate, with the camera for its last 50 m: it docks."""


def decimate(trace: Trace, every: int) -> dict[str, np.ndarray]:
    """The whole trace's rows every ``every`` steps and its last (the campaign's way before)."""
    n = trace.t.shape[0]
    rows = np.unique(np.append(np.arange(0, n, every), n - 1))
    return {name: np.asarray(getattr(trace, name))[rows] for name in TRACE_FIELDS}


@pytest.fixture(scope="module")
def whole() -> Trace:
    return simulate(NEAR, 1, chunk=2.0).trace


@pytest.mark.parametrize("every", [1, 7, 50, 100, 1000])
def test_the_rows_kept_are_the_whole_traces(whole: Trace, every: int) -> None:
    kept = Every(every, TRACE_FIELDS)
    summary, flight = fly_scenario(NEAR, 1, [kept.take], chunk=2.0)
    assert summary["docked"]
    assert flight.k0 > 0  # the window moved on: the rows came in many takes
    rows, reference = kept.rows(), decimate(whole, every)
    assert rows.keys() == reference.keys()
    for name in TRACE_FIELDS:
        assert rows[name].dtype == reference[name].dtype, name
        np.testing.assert_array_equal(rows[name], reference[name], err_msg=name)
    # the last step ends the rows whether or not it falls on the grid
    assert rows["t"][-1] == whole.t[-1]


def test_a_campaign_batch_keeps_its_runs_rows_every_period() -> None:
    scenario = NEAR.model_dump(mode="json")
    (flown,) = fly_batch(scenario, [Run(seed=1, settings={})], trace_period=1.0)
    assert flown.summary is not None and flown.summary["docked"] and flown.cause is None
    assert flown.trace is not None
    reference = decimate(simulate(NEAR, 1).trace, round(1.0 / NEAR.dt))
    for name in TRACE_FIELDS:
        np.testing.assert_array_equal(flown.trace[name], reference[name], err_msg=name)


def _peak(duration: float) -> int:
    """tracemalloc's peak bytes over a run of ``duration`` s kept every second (a dock 4.9 km
    off: the vehicle is still on its way at the end)."""
    scenario = _docking(duration, (3500.0, 3500.0, 25.0))
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        kept = decimated(scenario.dt, 1.0)
        summary, _ = fly_scenario(scenario, 1, [kept.take])
        assert summary["outcome"] == "timeout"
        assert len(kept.rows()["t"]) == round(duration) + 1
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def test_a_workers_memory_does_not_grow_with_the_runs_duration() -> None:
    """The whole trace of the 1200 s run would be ~0.4 kB a step: ~24 MB more than the 60 s
    run's; the rows kept every second are ~140 bytes a second."""
    fly_scenario(_docking(2.0, (3500.0, 3500.0, 25.0)), 1, [])  # compiled, loaded
    minute, long = _peak(60.0), _peak(1200.0)
    mib = 2**20
    assert long - minute < 1 * mib, (minute, long)
