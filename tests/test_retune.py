"""Changes while a flight is under way (core/scenarios/retune.py): the current redrawn from
the next sample with the same random draws, the autopilot replaced with its memory kept,
and the run still a pure function of (scenario, seed, changes)."""

import numpy as np

from uuvtwin.core.control.autopilot import AutopilotSettings
from uuvtwin.core.environment.current import CurrentProcess, CurrentSettings
from uuvtwin.core.scenarios.flight import advance, take_off
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.prepared import draw_current, prepare, streams
from uuvtwin.core.scenarios.presets import preset
from uuvtwin.core.scenarios.retune import (
    change_autopilot,
    change_current,
    next_sample,
)

SEED = 4


def currents_with_changes(
    first: CurrentSettings, changes: list[tuple[int, CurrentSettings]], seed: int, dt: float, n: int
) -> np.ndarray:
    """(n, 3) the current at steps 0..n-1 drawn whole, its settings changing at the given steps
    (clipped into the run): what a flight's windows must add up to."""
    process = CurrentProcess(first, streams(seed)["current"])
    return draw_current(process, [(min(max(k, 0), n), s) for k, s in changes], 0, n, dt)


def _scenario() -> Scenario:
    """The docking preset on the truth, 60 s: the current's changes act on the vehicle."""
    s = preset("docking")
    data = s.model_dump()
    data["duration"] = 60.0
    data["navigation"]["enabled"] = False
    return Scenario.model_validate(data)


def test_without_changes_the_current_is_the_one_prepare_draws() -> None:
    s = _scenario()
    n = prepare(s, SEED).currents.shape[0]
    got = currents_with_changes(s.environment.current, [], SEED, s.dt, n)
    np.testing.assert_array_equal(got, prepare(s, SEED).currents)


def test_a_change_bounds_the_current_from_its_step_and_leaves_the_past() -> None:
    s = _scenario()
    first = s.environment.current
    calm = first.model_copy(update={"speed_min": 0.0, "speed_max": 0.05})
    n = prepare(s, SEED).currents.shape[0]
    before = currents_with_changes(first, [], SEED, s.dt, n)
    after = currents_with_changes(first, [(250, calm)], SEED, s.dt, n)
    np.testing.assert_array_equal(after[:250], before[:250])
    # the bounded process reaches the water through the smoothing lag: no jump at the change,
    # inside the new bounds (but for e^-10 of the step) ten time constants later
    lag = round(10 * first.smoothing_time_constant / s.dt)
    speed = np.linalg.norm(after[:, :2], axis=1)
    assert abs(speed[250] - speed[249]) < 0.01
    assert speed[250 + lag :].max() <= 0.05 + 1e-5
    assert np.linalg.norm(before[250 + lag :, :2], axis=1).max() > 0.1  # it did bound it
    # a change before the first step or past the end is clipped into the run
    np.testing.assert_array_equal(
        currents_with_changes(first, [(-5, calm)], SEED, s.dt, n),
        currents_with_changes(first, [(0, calm)], SEED, s.dt, n),
    )
    np.testing.assert_array_equal(
        currents_with_changes(first, [(10 * n, calm)], SEED, s.dt, n), before
    )


def _fly(s: Scenario, change_at: float | None, settings: CurrentSettings) -> np.ndarray:
    prep = prepare(s, SEED)
    flight = take_off(s, prep, SEED)
    n = flight.out_x.shape[0] - 1
    changes = []
    if change_at is not None:
        advance(flight, round(change_at / s.dt))
        k = next_sample(flight)
        assert k == flight.k + 1
        changes.append((k, settings))
        assert change_current(flight, changes) == k
    advance(flight, n)
    return flight.out_x[: flight.k].copy()


def test_a_current_change_mid_flight_acts_from_the_next_sample_and_reproduces() -> None:
    s = _scenario()
    strong = s.environment.current.model_copy(
        update={"speed_min": 0.4, "speed_max": 0.5, "direction_min": 1.5, "direction_max": 1.6}
    )
    plain = _fly(s, None, strong)
    changed = _fly(s, 20.0, strong)
    k = round(20.0 / s.dt)
    # the state up to the change is the same (the sample it ended on is not redrawn) ...
    np.testing.assert_array_equal(changed[: k + 2], plain[: k + 2])
    # ... then the stronger current moves it (the guidance takes back most of it) ...
    assert not np.array_equal(changed[k + 2], plain[k + 2])
    assert np.abs(changed[-1, :3] - plain[-1, :3]).max() > 0.1
    # ... and the same changes at the same steps give the same run
    np.testing.assert_array_equal(_fly(s, 20.0, strong), changed)


def test_an_autopilot_change_acts_from_the_next_step_and_keeps_the_pid_memory() -> None:
    s = _scenario()
    prep = prepare(s, SEED)
    flight = take_off(s, prep, SEED)
    advance(flight, round(10.0 / s.dt))
    memory = flight.pid.copy()
    old = flight.prep.autopilot
    sluggish = AutopilotSettings.model_validate({**s.autopilot.model_dump(), "kind": "pid"})
    change_autopilot(flight, s, sluggish)
    assert flight.prep.autopilot is not old
    np.testing.assert_array_equal(flight.pid, memory)  # bumpless: integrals and errors kept
    k = flight.k
    advance(flight, k + round(10.0 / s.dt))
    reference = take_off(s, prepare(s, SEED), SEED)
    advance(reference, k + round(10.0 / s.dt))
    np.testing.assert_array_equal(flight.out_x[:k], reference.out_x[:k])
    assert not np.array_equal(flight.out_u[k + 1 : flight.k], reference.out_u[k + 1 : flight.k])
