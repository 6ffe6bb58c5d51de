"""The PID kernel: plain PID by hand, fuzzy gains, anti-windup, angle wrap, settings."""

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pydantic import ValidationError

from plain_python import run_plain
from uuvtwin.core.control.fuzzy import RuleSet, compile_fuzzy, fuzzy_infer, quantize
from uuvtwin.core.control.pid import (
    PID_STATE_SIZE,
    S_EC,
    S_INTEGRAL,
    S_U,
    S_U_RAW,
    ChannelSettings,
    compile_channel,
    new_pid_state,
    pid_gains,
    pid_step,
    ssa,
)

WIDE = {"u_min": -100.0, "u_max": 100.0, "integral_limit": 100.0}


def test_plain_pid_matches_hand_computation() -> None:
    s = ChannelSettings(k0=(2.0, 0.5, 0.1), **WIDE)
    ch = compile_channel(s, fuzzy=False)
    state = new_pid_state()
    dt = 0.1
    # step 1: I = 0.1, ec = 0 (no previous error):  U = 2*1 + 0.5*0.1 = 2.05
    assert pid_step(ch, state, 1.0, dt) == pytest.approx(2.05, abs=1e-12)
    # step 2: I = 0.15, ec = (0.5 - 1)/0.1 = -5:      U = 1 + 0.075 - 0.5 = 0.575
    assert pid_step(ch, state, 0.5, dt) == pytest.approx(0.575, abs=1e-12)
    # step 3: I = 0.125, ec = (-0.25 - 0.5)/0.1 = -7.5: U = -0.5 + 0.0625 - 0.75 = -1.1875
    assert pid_step(ch, state, -0.25, dt) == pytest.approx(-1.1875, abs=1e-12)
    assert state[S_INTEGRAL] == pytest.approx(0.125, abs=1e-12)
    assert state[S_EC] == pytest.approx(-7.5, abs=1e-12)
    assert pid_gains(ch, state) == (2.0, 0.5, 0.1)


def test_plain_pid_ignores_the_fuzzy_settings() -> None:
    a = ChannelSettings(k0=(2.0, 0.5, 0.1), dk_max=(9.0, 9.0, 9.0), **WIDE)
    b = ChannelSettings(
        k0=(2.0, 0.5, 0.1), dk_max=(0.0, 0.0, 0.0), rules=RuleSet(dkp=[["PB"] * 7] * 7), **WIDE
    )
    ca, cb = compile_channel(a, fuzzy=False), compile_channel(b, fuzzy=False)
    sa, sb = new_pid_state(), new_pid_state()
    for e in np.sin(np.linspace(0.0, 6.0, 50)):
        assert pid_step(ca, sa, e, 0.05) == pid_step(cb, sb, e, 0.05)
    # ...while the fuzzy one with the same settings does react to them
    fa, sf = compile_channel(a, fuzzy=True), new_pid_state()
    outs = [pid_step(fa, sf, e, 0.05) for e in np.sin(np.linspace(0.0, 6.0, 50))]
    sp = new_pid_state()
    plain = [pid_step(ca, sp, e, 0.05) for e in np.sin(np.linspace(0.0, 6.0, 50))]
    assert not np.allclose(outs, plain)


def test_fuzzy_gains_are_k0_plus_scaled_inference() -> None:
    s = ChannelSettings(
        e_range=(-2.0, 2.0), ec_range=(-4.0, 4.0), k0=(1.0, 0.2, 0.3), dk_max=(0.6, 0.06, 0.12)
    )
    ch = compile_channel(s, fuzzy=True)
    state = new_pid_state()
    assert pid_gains(ch, state) == (1.0, 0.2, 0.3)  # before the first step: K0
    # first step, e at the top of its range (e_q = +6), ec = 0: only rule PB x ZO fires,
    # consequents NM, PM, PM -> outputs -4, 4, 4 -> ΔK = out/6 * dk_max
    pid_step(ch, state, 2.0, 0.1)
    assert np.allclose(pid_gains(ch, state), (1.0 - 0.4, 0.2 + 0.04, 0.3 + 0.08), atol=1e-12)
    # a later step, against the inference computed here
    e, dt = 0.7, 0.1
    ec = (e - 2.0) / dt
    out = fuzzy_infer(
        compile_fuzzy(s.inputs, s.outputs, s.rules), quantize(e, -2.0, 2.0), quantize(ec, -4, 4)
    )
    i_expected = 2.0 * dt + e * dt
    kp, ki, kd = (k + o / 6.0 * d for k, o, d in zip(s.k0, out, s.dk_max, strict=True))
    u = pid_step(ch, state, e, dt)
    assert np.allclose(pid_gains(ch, state), (kp, ki, kd), atol=1e-12)
    assert u == pytest.approx(max(-1.0, min(1.0, kp * e + ki * i_expected + kd * ec)), abs=1e-12)


def test_anti_windup_stops_integration_in_saturation() -> None:
    s = ChannelSettings(k0=(1.0, 1.0, 0.0), u_min=-1.0, u_max=1.0, integral_limit=100.0)
    ch = compile_channel(s, fuzzy=False)
    state = new_pid_state()
    dt = 0.1
    integrals = []
    for _ in range(100):
        assert pid_step(ch, state, 0.8, dt) <= 1.0
        integrals.append(state[S_INTEGRAL])
    # Kp e = 0.8, so the integral may only grow to 0.2, where the output meets u_max;
    # without anti-windup it would reach 100 * 0.08 = 8
    assert state[S_U] == 1.0 and state[S_U_RAW] == pytest.approx(1.0)
    assert max(integrals) == pytest.approx(0.2, abs=1e-12)
    assert integrals[2] == pytest.approx(0.2, abs=1e-12)  # 0.08, 0.16, then 0.04 of 0.08
    assert integrals[-1] == integrals[-50]  # frozen while saturated
    # the error reverses: integration resumes at once (it pulls out of saturation)
    before = state[S_INTEGRAL]
    u = pid_step(ch, state, -0.5, dt)
    assert state[S_INTEGRAL] == pytest.approx(before - 0.05)
    assert u == pytest.approx(-0.5 + before - 0.05)


def test_anti_windup_below_and_integral_clamp() -> None:
    s = ChannelSettings(k0=(0.0, 1.0, 0.0), u_min=-5.0, u_max=5.0, integral_limit=0.3)
    ch = compile_channel(s, fuzzy=False)
    state = new_pid_state()
    for _ in range(50):
        pid_step(ch, state, -1.0, 0.1)
    assert state[S_INTEGRAL] == pytest.approx(-0.3)  # clamp reached before saturation
    s2 = ChannelSettings(k0=(0.0, 1.0, 0.0), u_min=-0.2, u_max=5.0, integral_limit=10.0)
    ch2, st2 = compile_channel(s2, fuzzy=False), new_pid_state()
    for _ in range(50):
        u = pid_step(ch2, st2, -1.0, 0.1)
    assert u == -0.2 and st2[S_INTEGRAL] == pytest.approx(-0.2, abs=1e-12)  # held at u_min


def test_angular_error_rate_wraps() -> None:
    dt = 0.5
    for angular, expected in ((True, math.radians(2.0) / dt), (False, math.radians(-358) / dt)):
        s = ChannelSettings(angular=angular, **WIDE)
        ch = compile_channel(s, fuzzy=False)
        state = new_pid_state()
        pid_step(ch, state, math.radians(179.0), dt)
        pid_step(ch, state, math.radians(-179.0), dt)
        assert state[S_EC] == pytest.approx(expected, rel=1e-9)


def test_angular_error_itself_is_wrapped() -> None:
    s = ChannelSettings(angular=True, k0=(1.0, 0.0, 0.0), **WIDE)
    ch = compile_channel(s, fuzzy=False)
    assert pid_step(ch, new_pid_state(), math.radians(350.0), 0.1) == pytest.approx(
        math.radians(-10.0)
    )


@given(st.floats(-100.0, 100.0))
def test_ssa_wraps_to_half_open_interval(a: float) -> None:
    w = ssa(a)
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-9)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-9)


def test_ssa_edges() -> None:
    assert ssa(math.pi) == -math.pi
    assert ssa(-math.pi) == -math.pi
    assert ssa(0.0) == 0.0
    assert ssa(math.radians(-358.0)) == pytest.approx(math.radians(2.0))


def test_state_layout() -> None:
    state = new_pid_state()
    assert state.shape == (PID_STATE_SIZE,) and state.dtype == np.float64
    assert not state.any()


# --------------------------------------------------------------------------------------------
# Settings validation
# --------------------------------------------------------------------------------------------


def test_range_with_i_not_below_j_is_rejected() -> None:
    with pytest.raises(ValidationError) as err:
        ChannelSettings(e_range=(1.0, 1.0))
    assert "e_range" in str(err.value) and "i=1.0, j=1.0" in str(err.value)
    with pytest.raises(ValidationError, match="ec_range"):
        ChannelSettings(ec_range=(2.0, -2.0))


def test_bad_saturation_and_limits_are_rejected() -> None:
    with pytest.raises(ValidationError, match="u_min must be less than u_max"):
        ChannelSettings(u_min=1.0, u_max=1.0)
    with pytest.raises(ValidationError, match="integral_limit"):
        ChannelSettings(integral_limit=0.0)
    with pytest.raises(ValidationError, match="k0 must be finite"):
        ChannelSettings(k0=(1.0, float("inf"), 0.0))
    with pytest.raises(ValidationError):
        ChannelSettings.model_validate({"kp": 1.0})  # unknown field


def test_nested_errors_name_their_place() -> None:
    bad = ChannelSettings().model_dump(mode="json")  # as the web form sends it
    bad["rules"]["dkd"][6][0] = "PX"
    with pytest.raises(ValidationError) as err:
        ChannelSettings.model_validate(bad)
    assert "'PX' at row e=PB, column ec=NB" in str(err.value)
    bad = ChannelSettings().model_dump(mode="json")
    bad["outputs"]["NM"] = {"a": -4.0, "b": -6.0, "c": -2.0}
    with pytest.raises(ValidationError) as err:
        ChannelSettings.model_validate(bad)
    assert err.value.errors()[0]["loc"][:2] == ("outputs", "NM")


def test_settings_json_round_trip_and_schema() -> None:
    s = ChannelSettings(e_range=(-0.5, 1.5), angular=True, k0=(3.0, 0.0, 1.0))
    assert ChannelSettings.model_validate_json(s.model_dump_json()) == s
    schema = ChannelSettings.model_json_schema()
    assert all("description" in p for p in schema["properties"].values())
    json.dumps(schema)


# --------------------------------------------------------------------------------------------
# Compiled == plain Python
# --------------------------------------------------------------------------------------------

_SCRIPT = """
import json, sys
from uuvtwin.core.control.pid import ChannelSettings, compile_channel, new_pid_state, pid_step
spec = json.loads(sys.stdin.read())
out = []
for angular in (False, True):
    for fuzzy in (False, True):
        ch = compile_channel(ChannelSettings.model_validate(spec[str(angular)]), fuzzy)
        st = new_pid_state()
        out.append([pid_step(ch, st, e, spec["dt"]).hex() for e in spec["errors"]])
        out.append([float(v).hex() for v in st])
print(json.dumps(out))
"""


def test_compiled_equals_plain_python() -> None:
    rng = np.random.default_rng(11)
    errors = list(np.cumsum(rng.normal(0.0, 0.3, 300)))
    settings = {
        angular: ChannelSettings(
            e_range=(-2.0, 1.0),
            ec_range=(-3.0, 3.0),
            k0=(1.0, 0.3, 0.2),
            dk_max=(0.5, 0.1, 0.1),
            u_min=-1.5,
            u_max=1.5,
            integral_limit=2.0,
            angular=angular,
        ).model_dump()
        for angular in (False, True)
    }
    spec = {"False": settings[False], "True": settings[True], "dt": 0.05, "errors": errors}
    plain = run_plain(_SCRIPT, json.dumps(spec))
    compiled = []
    for angular in (False, True):
        for fuzzy in (False, True):
            ch = compile_channel(ChannelSettings.model_validate(settings[angular]), fuzzy)
            state = new_pid_state()
            compiled.append([pid_step(ch, state, e, 0.05).hex() for e in errors])
            compiled.append([float(v).hex() for v in state])
    assert compiled == plain
    assert len({tuple(c) for c in compiled[::2]}) == 4  # four different runs
