"""One control channel: fuzzy PID (paper section 3.2.2, eq. 17) or plain PID, one kernel.

Per step, with error e and its rate ec = de/dt:

- the fuzzy part quantizes e and ec by their ranges onto [-6, 6] and infers (ΔKp, ΔKi, ΔKd)
  in universe units (:mod:`uuvtwin.core.control.fuzzy`); ΔK = out / 6 · dk_max;
- the gains are K = K0 + ΔK (ΔK = 0 for a plain PID, ``compile_channel(..., fuzzy=False)``);
- U = Kp e + Ki ∫e dt + Kd de/dt, saturated to [u_min, u_max].

Integral: rectangle rule (∫ += e dt), clamped to ±integral_limit, with conditional
integration as anti-windup: when a step's increment would push the output beyond u_max (or
below u_min), the integral only grows until the output meets the limit, and not at all when
the output is already there. Dropping the whole increment instead would leave the output
stuck one increment short of the limit; integrating regardless winds up.

Derivative: on the error, ec = 0 on the first step (and for dt ≤ 0). For an angular channel
the error and its differences are wrapped with :func:`ssa`, so a heading error going from
+179° to -179° is a +2° change.

Gains are not clamped: a ΔK larger than K0 in magnitude makes that gain change sign.
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.control.fuzzy import (
    UNIVERSE_MAX,
    FuzzyTables,
    MembershipSet,
    RuleSet,
    compile_fuzzy,
    fuzzy_infer,
    quantize,
)

# Layout of the state vector (float64); the gains are kept for telemetry.
S_INTEGRAL = 0
"""∫e dt (error unit · s), after anti-windup and clamp."""
S_E_PREV = 1
"""previous error (wrapped if angular)."""
S_HAS_PREV = 2
"""1.0 once a step has run, else 0.0."""
S_KP = 3
S_KI = 4
S_KD = 5
"""gains used by the last step (K0 + ΔK)."""
S_EC = 6
"""error rate de/dt used by the last step."""
S_U_RAW = 7
"""unsaturated output of the last step."""
S_U = 8
"""saturated output of the last step."""
PID_STATE_SIZE = 9


class ChannelSettings(BaseModel):
    """Settings of one fuzzy-PID channel (e.g. depth → stern planes, heading → rudder)."""

    model_config = ConfigDict(extra="forbid")

    e_range: tuple[float, float] = Field(
        (-1.0, 1.0),
        description="quantization range [i, j] of the error e, in the channel's error unit "
        "(rad for an angle); maps onto the fuzzy universe [-6, 6]",
    )
    ec_range: tuple[float, float] = Field(
        (-1.0, 1.0),
        description="quantization range [i, j] of the error rate ec = de/dt, in the error "
        "unit per second; maps onto [-6, 6]",
    )
    k0: tuple[float, float, float] = Field(
        (1.0, 0.1, 0.1),
        description="base gains (Kp, Ki, Kd): actuator unit per error unit, per error unit·s, "
        "per error unit/s",
    )
    dk_max: tuple[float, float, float] = Field(
        (0.5, 0.05, 0.05),
        description="gain change (ΔKp, ΔKi, ΔKd) at fuzzy output +6 (ΔK = out/6 · dk_max), "
        "same units as k0",
    )
    u_min: float = Field(-1.0, description="lower output saturation, in the actuator unit")
    u_max: float = Field(1.0, description="upper output saturation, in the actuator unit")
    integral_limit: float = Field(
        10.0,
        gt=0.0,
        description="anti-windup clamp on |∫e dt|, in error unit · s",
    )
    angular: bool = Field(
        False,
        description="the error is an angle in rad: wrap it and its differences to [-π, π)",
    )
    inputs: MembershipSet = Field(
        default_factory=MembershipSet,
        description="membership triangles of the quantized e and ec on [-6, 6]",
    )
    outputs: MembershipSet = Field(
        default_factory=MembershipSet,
        description="membership triangles of the fuzzy outputs ΔKp, ΔKi, ΔKd on [-6, 6]",
    )
    rules: RuleSet = Field(
        default_factory=RuleSet, description="rule tables; default the paper's Tables 1-3"
    )

    @field_validator("e_range", "ec_range", "k0", "dk_max")
    @classmethod
    def _finite(cls, value: tuple[float, ...], info: ValidationInfo) -> tuple[float, ...]:
        name = info.field_name
        if not all(math.isfinite(v) for v in value):
            raise ValueError(f"{name} must be finite, got {value}")
        return value

    @field_validator("e_range", "ec_range")
    @classmethod
    def _range(cls, value: tuple[float, float], info: ValidationInfo) -> tuple[float, float]:
        name = info.field_name
        i, j = value
        if not i < j:
            raise ValueError(
                f"{name}: lower bound i must be less than upper bound j, got i={i}, j={j}"
            )
        return value

    @field_validator("u_min", "u_max", "integral_limit")
    @classmethod
    def _finite_scalar(cls, value: float, info: ValidationInfo) -> float:
        name = info.field_name
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value}")
        return value

    @model_validator(mode="after")
    def _saturation(self) -> "ChannelSettings":
        if not self.u_min < self.u_max:
            raise ValueError(
                f"u_min must be less than u_max, got u_min={self.u_min}, u_max={self.u_max}"
            )
        return self


class ChannelTables(NamedTuple):
    """A channel compiled for :func:`pid_step`."""

    fuzzy: bool
    """True: fuzzy PID (gains K0 + ΔK); False: plain PID with the gains K0."""
    angular: bool
    e_lo: float
    e_hi: float
    ec_lo: float
    ec_hi: float
    k0: tuple[float, float, float]
    """Base gains Kp, Ki, Kd. (Tuples, not arrays: the hot path binds the channel a few
    times a step, and each array in it is a reference count moved each time.)"""
    dk_scale: tuple[float, float, float]
    """dk_max / 6: ΔK per fuzzy output unit."""
    u_min: float
    u_max: float
    integral_limit: float
    tables: FuzzyTables


def compile_channel(settings: ChannelSettings, fuzzy: bool) -> ChannelTables:
    """Compile channel settings for :func:`pid_step`; ``fuzzy=False`` gives a plain PID."""
    return ChannelTables(
        fuzzy=bool(fuzzy),
        angular=bool(settings.angular),
        e_lo=float(settings.e_range[0]),
        e_hi=float(settings.e_range[1]),
        ec_lo=float(settings.ec_range[0]),
        ec_hi=float(settings.ec_range[1]),
        k0=(float(settings.k0[0]), float(settings.k0[1]), float(settings.k0[2])),
        dk_scale=(
            float(settings.dk_max[0]) / UNIVERSE_MAX,
            float(settings.dk_max[1]) / UNIVERSE_MAX,
            float(settings.dk_max[2]) / UNIVERSE_MAX,
        ),
        u_min=float(settings.u_min),
        u_max=float(settings.u_max),
        integral_limit=float(settings.integral_limit),
        tables=compile_fuzzy(settings.inputs, settings.outputs, settings.rules),
    )


def new_pid_state() -> np.ndarray:
    """A fresh state vector (no integral, no previous error)."""
    return np.zeros(PID_STATE_SIZE, dtype=np.float64)


@jit
def ssa(angle: float) -> float:
    """Smallest signed angle: wrap to [-π, π)."""
    a = angle + math.pi
    if 0.0 <= a < 2.0 * math.pi:  # already in range: the modulo would return a itself
        return a - math.pi
    return a % (2.0 * math.pi) - math.pi


@jit_inline
def pid_step(
    ch: ChannelTables, state: np.ndarray, e: float, dt: float, retune: bool = True
) -> float:
    """Advance the channel by dt (s) with error e; update ``state`` in place; return U.

    U is saturated to [u_min, u_max]. With ``retune`` False a fuzzy channel keeps the gains
    its rules gave last time (the rules may run slower than the PID law). See the module
    docstring for the details.
    """
    if ch.angular:
        e = ssa(e)
    ec = 0.0
    if state[S_HAS_PREV] != 0.0 and dt > 0.0:
        de = e - state[S_E_PREV]
        if ch.angular:
            de = ssa(de)
        ec = de / dt
    kp = ch.k0[0]
    ki = ch.k0[1]
    kd = ch.k0[2]
    if ch.fuzzy and not retune and state[S_HAS_PREV] != 0.0:
        kp = state[S_KP]
        ki = state[S_KI]
        kd = state[S_KD]
    elif ch.fuzzy:
        out_p, out_i, out_d = fuzzy_infer(
            ch.tables, quantize(e, ch.e_lo, ch.e_hi), quantize(ec, ch.ec_lo, ch.ec_hi)
        )
        kp += out_p * ch.dk_scale[0]
        ki += out_i * ch.dk_scale[1]
        kd += out_d * ch.dk_scale[2]
    i_old = state[S_INTEGRAL]
    i_new = i_old
    if dt > 0.0:
        i_new = min(max(i_old + e * dt, -ch.integral_limit), ch.integral_limit)
    u = kp * e + ki * i_new + kd * ec
    push = ki * (i_new - i_old)  # what this step's integration adds to u
    limit = ch.u_max if push > 0.0 else ch.u_min
    if (push > 0.0 and u > ch.u_max) or (push < 0.0 and u < ch.u_min):
        # conditional integration: integrate at most up to the saturation limit, never on
        # into it (and never backwards when already beyond it)
        u_hold = kp * e + ki * i_old + kd * ec
        if (push > 0.0 and u_hold >= limit) or (push < 0.0 and u_hold <= limit):
            i_new = i_old
        else:
            i_new = i_old + (limit - u_hold) / ki
        u = kp * e + ki * i_new + kd * ec
    u_sat = min(max(u, ch.u_min), ch.u_max)
    state[S_INTEGRAL] = i_new
    state[S_E_PREV] = e
    state[S_HAS_PREV] = 1.0
    state[S_KP] = kp
    state[S_KI] = ki
    state[S_KD] = kd
    state[S_EC] = ec
    state[S_U_RAW] = u
    state[S_U] = u_sat
    return u_sat


@jit
def pid_gains(ch: ChannelTables, state: np.ndarray) -> tuple[float, float, float]:
    """Gains (Kp, Ki, Kd) of the last step, or K0 before the first step (for telemetry)."""
    if state[S_HAS_PREV] == 0.0:
        return ch.k0[0], ch.k0[1], ch.k0[2]
    return state[S_KP], state[S_KI], state[S_KD]
