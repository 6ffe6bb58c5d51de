"""Long runs streamed instead of allocated (issue 9, item 4): a flight writes into a window of
rows that moves on as it flies, its summary tallied from the rows as they go, so a running
session holds the same memory for an hour's run as for a minute's.

References: the summary's trace figures as the whole trace gave them (the code before the
window, kept here), numpy's own sum for the pairwise tally, a flight whose window never moves
for the trace, and tracemalloc for the memory.
"""

import gc
import math
import tracemalloc
from typing import Any

import numpy as np
import pytest

from uuvtwin.core.navigation.modes import NAMES
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.outcome import operating_area, outside
from uuvtwin.core.scenarios.presets import preset
from uuvtwin.core.scenarios.run import (
    RunResult,
    Trace,
    advance,
    land,
    navigation_summary,
    prepare,
    simulate,
    summarise,
    take_off,
    tally_for,
)
from uuvtwin.core.scenarios.tally import PairwiseSum
from uuvtwin.core.scenarios.trace import Whole
from uuvtwin.core.sensors import image_nav
from uuvtwin.session.simulated import SimulatedSource

TIMING = ("wall_time_s", "real_time_factor")


def _scenario(name: str, **changes: Any) -> Scenario:
    """A preset with dotted-path changes (``mission.dock_position``)."""
    data = preset(name).model_dump()
    for path, value in changes.items():
        node = data
        *parents, last = path.split(".")
        for key in parents:
            node = node[key]
        node[last] = value
    return Scenario.model_validate(data)


NEAR = {"mission.dock_position": (110.0, 110.0, 10.0), "duration": 300.0}
"""A docking 155 m off: on the estimate, with the camera for its last 50 m."""
FAULTS = [
    {"kind": "current_gust", "start": 20.0, "end": 40.0, "vector": (0.2, -0.1, 0.0)},
    {"kind": "dvl_bottom_lock_loss", "start": 30.0, "end": 45.0},
]
SCENARIOS = {
    # the endings: docked, out of time, out of the area, a spiral flown to its end
    "docked": (_scenario("docking", **NEAR, faults=FAULTS), 1, "docked"),
    "timeout": (_scenario("docking", **{**NEAR, "duration": 40.0}), 2, "timeout"),
    "left_area": (
        _scenario(
            "docking",
            **NEAR,
            **{
                "navigation.enabled": False,
                "mission.dock_heading": math.pi,
                "mission.area_margin": 8.0,
            },
        ),
        1,
        "left_area",
    ),
    "spiral": (_scenario("spiral", duration=120.0), 1, "completed"),
}


def whole_trace_figures(
    scenario: Scenario, summary: dict[str, Any], trace: Trace
) -> dict[str, Any]:
    """The summary's figures that read the trace, as they were computed from the whole trace
    before the window (summary.py and outcome.py at 4547126)."""
    out: dict[str, Any] = {}
    finite = bool(
        np.all(np.isfinite(trace.eta))
        and np.all(np.isfinite(trace.nu))
        and np.all(np.isfinite(trace.u))
    )
    out["finite"] = finite
    out["sim_time_s"] = float(trace.t[-1])
    out["max_depth_m"] = float(np.nanmax(trace.eta[:, 2]))
    mission = scenario.mission
    if mission.kind == "docking" and summary["terminal_radial_error_m"] is None:
        entry = np.array(mission.dock_position)
        distance = np.linalg.norm(trace.eta[:, 0:3] - entry, axis=1)
        closest = int(np.argmin(distance))
        nearest = (
            f"closest {distance[closest]:.1f} m from the entry at t = {trace.t[closest]:.0f} s"
        )
        if outside(operating_area(scenario), float(trace.eta[-1, 0]), float(trace.eta[-1, 1])):
            out["outcome"] = "left_area"
            out["outcome_reason"] = (
                f"left the operating area (the start and the dock +- {mission.area_margin:g} m) "
                f"at t = {trace.t[-1]:.0f} s; {nearest}"
            )
        else:
            out["outcome"] = "timeout"
            out["outcome_reason"] = (
                f"no entry into the dock within the {scenario.duration:g} s; {nearest}"
            )
    if mission.kind == "spiral":
        started = np.flatnonzero(np.isfinite(trace.desired[:, 0]))
        t_start = trace.t[started[0]]
        window = started[trace.t[started] >= t_start + mission.settle_time]
        err = np.linalg.norm(trace.eta[window, 0:3] - trace.desired[window], axis=1)
        out["tracking_rms_m"] = float(np.sqrt(np.mean(err**2)))
        out["tracking_max_m"] = float(np.max(err))
        out["spiral_start_s"] = float(t_start)
    if scenario.navigation.enabled:
        error = np.linalg.norm(trace.estimate[:, 0:3] - trace.eta[:, 0:3], axis=1)
        out["max_position_error_m"] = {
            NAMES[mode]: float(np.max(error[trace.mode == mode]))
            for mode in NAMES
            if np.any(trace.mode == mode)
        }
        out["final_estimate_error_m"] = float(error[-1])
        camera = trace.sensors["camera"]
        out["camera_messages"] = len(camera)
        out["camera_detections"] = int(sum(m[image_nav.VALID] for m in camera))
    return out


CHUNK = 2.0
"""s between looks at the operating area, and the window's reach: it moves 50 times a run."""


def still(scenario: Scenario, seed: int) -> RunResult:
    """:func:`simulate`'s run (in chunks of :data:`CHUNK`) in a window as long as the run."""
    prep = prepare(scenario, seed)
    flight = take_off(scenario, prep, seed)
    tally, whole = tally_for(scenario, flight), Whole()
    flight.takers.append(whole.take)
    per_chunk, area = round(CHUNK / scenario.dt), operating_area(scenario)
    assert flight.rows == flight.n + 1
    while flight.k < flight.n:
        going = advance(flight, min(flight.n, flight.k + per_chunk))
        if not going or outside(area, float(flight.x[0]), float(flight.x[1])):
            break
    land(flight)
    assert flight.k0 == 0  # it never moved
    summary = summarise(scenario, seed, tally, flight.g, 1.0)
    summary.update(navigation_summary(flight, tally))
    return RunResult(summary=summary, trace=whole.trace(flight), seabed=prep.seabed)


@pytest.fixture(scope="module")
def runs() -> dict[str, tuple[RunResult, RunResult]]:
    """Each scenario flown with a window that moves every 2 s, and with one that never moves."""
    return {
        name: (simulate(scenario, seed, chunk=CHUNK), still(scenario, seed))
        for name, (scenario, seed, _) in SCENARIOS.items()
    }


def test_the_pairwise_tally_is_numpys_sum() -> None:
    rng = np.random.default_rng(9)
    lengths = [*range(1, 300), *rng.integers(300, 400_000, 25).tolist()]
    for n in lengths:
        values = rng.random(n) ** 2 * rng.choice([1.0, 1e-3, 1e3], n)
        total = PairwiseSum(n)
        i = 0
        while i < n:
            step = int(rng.integers(1, 3000))
            total.add(values[i : i + step])
            i += step
        assert total.total == np.add.reduce(values), n
        assert total.total / n == np.mean(values), n
    # a sequential sum of the same values is another number: the order matters
    values = rng.random(100_000)
    assert math.fsum(values) != np.add.reduce(values) or sum(values.tolist()) != np.add.reduce(
        values
    )
    with pytest.raises(ValueError, match="3 values for a sum of 2"):
        PairwiseSum(2).add(np.ones(3))


@pytest.mark.parametrize("name", SCENARIOS)
def test_the_streamed_summary_is_the_whole_traces(runs, name: str) -> None:
    scenario, _, ending = SCENARIOS[name]
    moving, still = runs[name]
    assert moving.summary["outcome"] == ending
    want = whole_trace_figures(scenario, moving.summary, moving.trace)
    assert {k: moving.summary[k] for k in want} == want
    if name == "docked":  # on the estimate, the camera in use, the modes handed over
        assert moving.summary["camera_messages"] > 100
        assert len(moving.summary["max_position_error_m"]) >= 3
    # the window's moves change nothing in the summary nor in the trace
    assert {k: v for k, v in moving.summary.items() if k not in TIMING} == {
        k: v for k, v in still.summary.items() if k not in TIMING
    }
    for field, a in moving.trace.__dict__.items():
        if field == "sensors":
            assert a.keys() == still.trace.sensors.keys()
            for sensor, log in a.items():
                np.testing.assert_array_equal(log, still.trace.sensors[sensor], err_msg=sensor)
        else:
            np.testing.assert_array_equal(a, getattr(still.trace, field), err_msg=field)


def _fly_session(
    scenario: Scenario, seed: int, batch: int = 37
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    source = SimulatedSource(scenario, seed)
    frames: list[dict[str, Any]] = []
    while not source.finished:
        frames += source.step(batch)[0]
        source.camera_messages()
    assert source.summary is not None
    return frames, source.summary


@pytest.mark.parametrize("name", ["docked", "spiral"])
def test_a_sessions_frames_and_summary_are_the_whole_runs(runs, name: str) -> None:
    """A session flies in the moving window: each frame is its row of the whole trace, its
    summary simulate's."""
    scenario, seed, _ = SCENARIOS[name]
    frames, summary = _fly_session(scenario, seed)
    still = runs[name][1]
    trace = still.trace
    assert len(frames) == len(trace.t) > 2000
    assert {k: v for k, v in still.summary.items() if k not in TIMING} == summary
    navigated = scenario.navigation.enabled
    for k, frame in enumerate(frames):
        assert frame["t"] == trace.t[k]
        assert frame["truth"]["position"] == trace.eta[k, 0:3].tolist()
        assert frame["control"] == dict(
            zip(("n", "delta_s", "delta_r"), trace.u[k].tolist(), strict=True)
        )
        if navigated:
            assert frame["estimate"]["position"] == trace.estimate[k, 0:3].tolist()
            assert frame["mode"] == max(1, int(trace.mode[k]))
    seen = [frame["sensors"]["camera"]["age"] for frame in frames]
    assert (not navigated) or sum(age is not None for age in seen) > 100


def _traced(duration: float, mid: float) -> tuple[int, int]:
    """tracemalloc's bytes held by a docking session on the estimate of ``duration`` s, right
    after its start and after ``mid`` s of flight (its frames and images let go, as the
    session does once it has sent and recorded them); the dock 4.9 km off, an hour away."""
    scenario = _scenario(
        "docking", duration=duration, **{"mission.dock_position": (3500.0, 3500.0, 25.0)}
    )
    gc.collect()
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        source = SimulatedSource(scenario, 1)
        started = tracemalloc.get_traced_memory()[0] - base
        while source.t < mid:
            source.step(250)
            source.camera_messages()
        flying = tracemalloc.get_traced_memory()[0] - base
        assert not source.finished
    finally:
        tracemalloc.stop()
    return started, flying


def test_a_running_sessions_memory_does_not_grow_with_its_duration() -> None:
    """Before: an hour's session held ~86 MiB from its start (its whole trace preallocated),
    a minute's ~1.5 MiB."""
    SimulatedSource(_scenario("docking", duration=2.0), 1).step(10)  # compiled, loaded
    minute = _traced(60.0, 30.0)
    hour = _traced(3600.0, 400.0)
    mib = 2**20
    assert hour[0] < 8 * mib and hour[1] < 8 * mib, (minute, hour)
    assert abs(hour[0] - minute[0]) < 1 * mib, (minute, hour)
    assert abs(hour[1] - minute[1]) < 2 * mib, (minute, hour)
