"""The paper's missions flown on the true state: docking and spiral, and their robustness."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from plain_python import run_plain
from uuvtwin.core.control.fuzzy import TERMS
from uuvtwin.core.scenarios.presets import apply_overrides, preset
from uuvtwin.core.scenarios.run import simulate


def on_truth(name):
    """A preset flown on the true state (issue 2's control, before the sensors)."""
    return apply_overrides(preset(name), ["navigation.enabled=false"])


@pytest.mark.parametrize("seed", range(1, 21))
def test_docking_on_the_true_state_succeeds(seed):
    summary = simulate(on_truth("docking"), seed).summary
    assert summary["finite"]
    assert summary["docked"], summary
    assert summary["terminal_radial_error_m"] <= 0.25
    assert summary["terminal_heading_error_deg"] <= 10.0
    # ~1414 m at 1.5 m/s: the time law of the target point, not a lucky wander
    assert 900 < summary["time_to_dock_s"] < 1000


@pytest.mark.parametrize("seed", range(1, 6))
def test_spiral_tracking_with_random_current(seed):
    summary = simulate(preset("spiral"), seed).summary
    assert summary["finite"]
    assert summary["tracking_rms_m"] <= 1.0, summary
    assert summary["max_depth_m"] > 30.0  # it did descend along eq. 46


def test_spiral_time_is_counted_from_its_start():
    result = simulate(preset("spiral"), 1)
    trace, t0 = result.trace, result.summary["spiral_start_s"]
    started = np.isfinite(trace.desired[:, 0])
    tau = trace.t[started] - t0
    w, R = math.pi / 33, 13.5
    expected = np.stack(
        [R * np.cos(w * tau) + 48, R * np.sin(w * tau) + 15, 13.5 / 66 * tau], axis=1
    )
    assert np.allclose(trace.desired[started], expected, atol=1e-6)  # eqs. 44-46


def test_a_scenario_and_seed_reproduce_a_run_bit_for_bit():
    scenario = on_truth("docking").model_copy(update={"duration": 60.0})
    a, b = simulate(scenario, 7).trace, simulate(scenario, 7).trace
    c = simulate(scenario, 8).trace
    for name in ("eta", "nu", "u", "current"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.current, c.current)


def test_plain_pid_with_the_same_interface_also_docks():
    summary = simulate(apply_overrides(on_truth("docking"), ["autopilot.kind=pid"]), 3).summary
    assert summary["docked"]


def test_progress_is_reported_up_to_the_end():
    seen = []
    simulate(
        preset("spiral").model_copy(update={"duration": 50.0}),
        1,
        progress=lambda t, T: seen.append((t, T)),
    )
    assert seen == sorted(seen) and seen[-1] == (50.0, 50.0)


PLAIN_MISSION = """
import json, numpy as np
from uuvtwin.core.scenarios.presets import preset
from uuvtwin.core.scenarios.run import simulate
scenario = preset("{name}").model_copy(update={{"duration": 4.0}})
scenario.navigation.enabled = False
trace = simulate(scenario, 5).trace
print(json.dumps({{"eta": trace.eta.tolist(), "u": trace.u.tolist()}}))
"""


@pytest.mark.parametrize("name", ["docking", "spiral"])
def test_mission_loop_compiled_and_plain_python_agree(name):
    plain = run_plain(PLAIN_MISSION.format(name=name))
    compiled = simulate(on_truth(name).model_copy(update={"duration": 4.0}), 5).trace
    assert np.allclose(plain["eta"], compiled.eta, rtol=0, atol=1e-9)
    assert np.allclose(plain["u"], compiled.u, rtol=0, atol=1e-9)


terms = st.sampled_from(TERMS)
table = st.lists(st.lists(terms, min_size=7, max_size=7), min_size=7, max_size=7)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    mission=st.sampled_from(["docking", "spiral"]),
    seed=st.integers(0, 2**31 - 1),
    speed=st.tuples(st.floats(0, 0.5), st.floats(0, 0.5)).map(sorted),
    direction=st.tuples(st.floats(0, 2 * math.pi), st.floats(0, 2 * math.pi)).map(sorted),
    position=st.tuples(st.floats(-50, 50), st.floats(-50, 50), st.floats(0, 30)),
    attitude=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.6, 0.6), st.floats(-math.pi, math.pi)),
    velocity=st.tuples(st.floats(-0.5, 2.5), *[st.floats(-0.3, 0.3)] * 5),
    rules=st.tuples(table, table, table),
    channel=st.sampled_from(["distance", "pitch", "heading"]),
)
def test_no_nan_or_runaway_on_random_scenarios(
    mission, seed, speed, direction, position, attitude, velocity, rules, channel
):
    scenario = preset(mission).model_copy(update={"duration": 40.0})
    data = scenario.model_dump(mode="json")
    data["environment"]["current"].update(
        speed_min=speed[0],
        speed_max=speed[1],
        direction_min=direction[0],
        direction_max=direction[1],
    )
    data["initial"].update(position=position, attitude=attitude, velocity=velocity)
    data["autopilot"][channel]["rules"] = {"dkp": rules[0], "dki": rules[1], "dkd": rules[2]}
    scenario = type(scenario).model_validate(data)
    result = simulate(scenario, seed)
    trace = result.trace
    assert result.summary["finite"]
    assert np.all(np.abs(trace.nu[:, :3]) < 5.0)  # m/s: a 2.6 m/s vehicle in a 0.5 m/s sea
    assert np.all(np.abs(trace.nu[:, 3:]) < 10.0)  # rad/s
    assert np.all((trace.eta[:, 2] > -2.0) & (trace.eta[:, 2] < 200.0))
