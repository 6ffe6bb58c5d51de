"""The docking mission flown on navigation: sensors -> filter -> modes -> control, with the
dock swaying on its mooring."""

import math

import numpy as np
import pytest

from uuvtwin.core.control.autopilot import new_autopilot_state
from uuvtwin.core.scenarios.loop import steer
from uuvtwin.core.scenarios.mission import G_T0, GUIDANCE_STATE_SIZE
from uuvtwin.core.scenarios.presets import preset
from uuvtwin.core.scenarios.run import prepare, simulate

SEEDS = range(1, 21)


@pytest.fixture(scope="module")
def runs():
    return {seed: simulate(preset("docking"), seed) for seed in SEEDS}


@pytest.mark.parametrize("seed", SEEDS)
def test_docking_on_navigation_with_the_dock_swaying_succeeds(runs, seed):
    summary = runs[seed].summary
    assert summary["finite"]
    assert summary["docked"], summary
    assert summary["terminal_radial_error_m"] <= 0.5
    assert summary["terminal_heading_error_deg"] <= 10.0
    assert summary["final_estimate_error_m"] < 0.5


@pytest.mark.parametrize("seed", SEEDS)
def test_modes_hand_over_in_order_each_within_five_percent_of_its_threshold(runs, seed):
    transitions = runs[seed].summary["nav_mode_transitions"]
    assert [t["mode"] for t in transitions] == ["I", "II", "III", "IV"]
    for t, edge in zip(transitions[1:], (1000.0, 50.0, 30.0), strict=True):
        assert 0.95 * edge <= t["distance_m"] <= edge
    times = [t["t_s"] for t in transitions]
    assert times == sorted(times)


def test_the_dock_really_sways_and_the_relative_sensors_see_it(runs):
    trace = runs[1].trace
    usbl = trace.sensors["usbl"]
    assert len(usbl) > 500 and np.nanmean(usbl[:, 1]) > 0.9
    # the camera sees the light from about 50 m on, the photodetector from about 30 m
    camera, photo = trace.sensors["camera"], trace.sensors["photodetector"]
    assert camera.shape[0] > 250 and camera[:, 1].mean() > 0.95
    assert photo.shape[0] > 100 and photo[:, 1].mean() > 0.9


def test_estimate_errors_per_mode_shrink_as_the_sensors_close_in(runs):
    for seed in SEEDS:
        errors = runs[seed].summary["max_position_error_m"]
        assert errors["I"] < 10.0  # INS + DVL over the first ~290 s
        assert errors["III"] < 0.5 and errors["IV"] < 0.5


def test_control_uses_only_the_estimate():
    """Replay the autopilot from the estimate alone, with the truth wiped out (NaN): it
    must give the very commands of the run. Had the loop steered on the truth anywhere,
    the replay would part from it."""
    scenario = preset("docking").model_copy(update={"duration": 120.0})
    result = simulate(scenario, 4)
    trace = result.trace
    trace.eta[:] = np.nan
    trace.nu[:] = np.nan
    prep = prepare(scenario, 4)
    g = np.zeros(GUIDANCE_STATE_SIZE)
    g[G_T0] = -1.0
    pid = new_autopilot_state()
    u = np.zeros(3)
    for k in range(len(trace.t) - 1):
        v = tuple(float(c) for c in trace.estimate_velocity[k])
        steer(
            prep.autopilot,
            prep.path,
            prep.law,
            g,
            pid,
            k,
            scenario.dt,
            trace.estimate[k].copy(),
            v,
            u,
        )
        assert np.array_equal(u, trace.u[k]), k


def test_summary_and_trace_carry_the_navigation():
    result = simulate(preset("docking").model_copy(update={"duration": 30.0}), 2)
    summary, trace = result.summary, result.trace
    assert set(summary) >= {
        "nav_mode_transitions",
        "max_position_error_m",
        "final_estimate_error_m",
    }
    assert trace.estimate.shape == trace.eta.shape
    assert np.all(np.isfinite(trace.estimate))
    # the covariance is an output too: position sigma a few metres at most, never zero
    sigma = trace.estimate_sigma
    assert sigma.shape == (len(trace.t), 15) and np.all(sigma > 0)
    assert np.all(sigma[:, 0:3] < 5.0)
    assert set(trace.sensors) >= {"dvl", "depth", "gps", "usbl", "photodetector", "camera"}
    # GPS gives a fix only with the antenna at the surface (depth < 0.5 m)
    gps = trace.sensors["gps"]
    depth_then = np.interp(gps[:, 0], trace.t, trace.eta[:, 2])
    assert len(gps) == 30 and np.all(gps[depth_then > 0.5, 1] == 0.0)
    assert math.isclose(trace.sensors["depth"][1, 0] - trace.sensors["depth"][0, 0], 0.1)


def test_a_dock_that_sways_onto_the_nose_between_steps_still_counts_the_crossing():
    """Seed 30 once sailed through the dock uncounted: the dock moved onto the nose between
    two steps, so no single step saw the nose go from behind the plane to past it."""
    from uuvtwin.core.scenarios.mission import (
        G_CROSSED,
        entry_plane_crossing,
        place_dock,
        remember_nose,
    )
    from uuvtwin.core.scenarios.run import initial_state, plan

    scenario = preset("docking")
    law = plan(scenario, initial_state(scenario))[1]
    heading = law.dock_heading
    axis = np.array([math.cos(heading), math.sin(heading), 0.0])
    g = np.zeros(GUIDANCE_STATE_SIZE)
    x = np.zeros(15)
    x[5] = heading
    x[0:3] = law.dock_entry - (law.nose + 0.010) * axis  # nose 10 mm behind the plane
    place_dock(g, *law.dock_entry, heading)
    remember_nose(law, g, x)
    x[0:3] += 0.005 * axis  # a step: still 5 mm behind
    assert not entry_plane_crossing(law, g, 0.0, 0.02, x)
    entry = law.dock_entry - 0.006 * axis  # the dock sways 6 mm toward the vehicle
    place_dock(g, *entry, heading)
    remember_nose(law, g, x)
    x[0:3] += 0.030 * axis
    assert entry_plane_crossing(law, g, 0.02, 0.02, x)
    assert g[G_CROSSED] == 1.0
