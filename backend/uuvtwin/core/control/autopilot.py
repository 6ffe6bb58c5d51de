"""The three-channel autopilot: guidance errors in, U = [n, delta_s, delta_r] out.

Each channel is the same PID kernel, fuzzy-tuned or plain (see :mod:`pid`). The propeller
channel adds a feed-forward of the target speed so that the PID only trims: in steady flight
kT n^2 = -Xuu U^2, hence n = U sqrt(-Xuu / kT).
"""

import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from uuvtwin.core._jit import jit_inline
from uuvtwin.core.control.pid import (
    ChannelSettings,
    ChannelTables,
    compile_channel,
    new_pid_state,
    pid_step,
)
from uuvtwin.core.vehicle.remus100 import VehicleSettings


def _channel(
    e: float,
    ec: float,
    k0: tuple[float, float, float],
    u_max: float,
    *,
    angular: bool,
    integral: float,
) -> ChannelSettings:
    return ChannelSettings(
        e_range=(-e, e),
        ec_range=(-ec, ec),
        k0=k0,
        dk_max=(0.5 * k0[0], 0.5 * k0[1], 0.5 * k0[2]),
        u_min=-u_max,
        u_max=u_max,
        integral_limit=integral,
        angular=angular,
    )


class AutopilotSettings(BaseModel):
    """Three fuzzy-PID channels (paper Sec. 3.2.2): U = [n, delta_s, delta_r].

    Errors, actual minus desired as in eqs. 15-16 so that each channel's sign matches its
    actuator: e_d = along-path distance from the vehicle to the target point (m, positive
    when the target is ahead: more propeller); e_theta = flight-path angle minus its
    line-of-sight value (rad, positive = climbing too steeply: stern planes down); e_psi =
    course minus its line-of-sight value (rad, positive = too far to starboard: rudder to
    port). Course and flight-path angle, the direction of the velocity over ground, take the
    place of the paper's heading and pitch so that current and the vehicle's own angle of
    attack leave no steady offset from the path.
    """

    model_config = ConfigDict(extra="forbid")

    kind: Literal["fuzzy_pid", "pid"] = Field("fuzzy_pid", description="fuzzy PID or plain PID")
    distance: ChannelSettings = _channel(
        5.0, 1.0, (12.0, 1.0, 8.0), 100.0, angular=False, integral=50.0
    )
    pitch: ChannelSettings = _channel(
        math.radians(20), 0.2, (1.0, 0.05, 1.5), math.radians(20), angular=True, integral=8.0
    )
    heading: ChannelSettings = _channel(
        math.radians(30), 0.2, (1.0, 0.04, 1.5), math.radians(20), angular=True, integral=8.0
    )
    gain_update_period: float = Field(
        0.1,
        gt=0,
        description="s, how often the fuzzy rules re-tune the gains (10 Hz, the rate of the "
        "paper's navigation messages); the PID law itself runs every step",
    )
    lookahead: float = Field(6.0, gt=0, description="m, line-of-sight lookahead along the path")
    min_course_speed: float = Field(
        0.3, gt=0, description="m/s, below this speed the crab and attack estimates hold"
    )
    min_depth: float = Field(
        1.0, ge=0, description="m, never steer shallower: at the surface waves and air take over"
    )
    drift_time_constant: float = Field(
        5.0, gt=0, description="s, low-pass of the crab angle and the angle of attack"
    )
    max_crab: float = Field(
        math.radians(25), gt=0, description="rad, bound on the crab-angle estimate"
    )
    max_attack: float = Field(
        math.radians(6),
        gt=0,
        description="rad, bound on the angle-of-attack estimate (trim needs ~3 deg); at the "
        "surface the vehicle cannot climb and an unbounded estimate would pitch it up",
    )


class Autopilot(NamedTuple):
    distance: ChannelTables
    pitch: ChannelTables
    heading: ChannelTables
    n_per_speed: float
    """rad/s of propeller per m/s of steady speed (feed-forward)."""
    lookahead: float
    min_course_speed: float
    drift_time_constant: float
    min_depth: float
    max_crab: float
    max_attack: float
    retune_every: int
    """Steps between fuzzy re-tunings of the gains."""


def autopilot(settings: AutopilotSettings, vehicle: VehicleSettings, dt: float) -> Autopilot:
    fuzzy = settings.kind == "fuzzy_pid"
    return Autopilot(
        distance=compile_channel(settings.distance, fuzzy),
        pitch=compile_channel(settings.pitch, fuzzy),
        heading=compile_channel(settings.heading, fuzzy),
        n_per_speed=math.sqrt(-vehicle.Xuu / vehicle.kT),
        lookahead=settings.lookahead,
        min_course_speed=settings.min_course_speed,
        drift_time_constant=settings.drift_time_constant,
        min_depth=settings.min_depth,
        max_crab=settings.max_crab,
        max_attack=settings.max_attack,
        retune_every=max(1, round(settings.gain_update_period / dt)),
    )


def new_autopilot_state() -> np.ndarray:
    """PID memory of the three channels, rows distance, pitch, heading."""
    return np.stack([new_pid_state() for _ in range(3)])


@jit_inline
def autopilot_step(
    ap: Autopilot,
    state: np.ndarray,
    e_distance: float,
    e_pitch: float,
    e_heading: float,
    speed: float,
    dt: float,
    step: int,
    u_out: np.ndarray,
) -> None:
    """u_out = [n, delta_s, delta_r] for the three errors and the target speed (m/s) at the
    given step count (the fuzzy rules re-tune the gains every ``retune_every`` steps)."""
    retune = step % ap.retune_every == 0
    u_out[0] = ap.n_per_speed * speed + pid_step(ap.distance, state[0], e_distance, dt, retune)
    u_out[1] = pid_step(ap.pitch, state[1], e_pitch, dt, retune)
    u_out[2] = pid_step(ap.heading, state[2], e_heading, dt, retune)
