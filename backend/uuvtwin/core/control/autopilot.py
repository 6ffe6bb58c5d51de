"""The three-channel autopilot: guidance errors in, U = [n, delta_s, delta_r] out.

Each channel is the same PID kernel, fuzzy-tuned or plain (see :mod:`pid`). The propeller
channel adds a feed-forward of the target speed so that the PID only trims: in steady flight
kT n^2 = -Xuu U^2, hence n = U sqrt(-Xuu / kT).
"""

import math
from typing import NamedTuple

import numpy as np

from uuvtwin.core._jit import jit
from uuvtwin.core.control.pid import ChannelTables, compile_channel, new_pid_state, pid_step
from uuvtwin.core.scenarios.models import AutopilotSettings
from uuvtwin.core.vehicle.remus100 import VehicleSettings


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


def autopilot(settings: AutopilotSettings, vehicle: VehicleSettings) -> Autopilot:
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
    )


def new_autopilot_state() -> np.ndarray:
    """PID memory of the three channels, rows distance, pitch, heading."""
    return np.stack([new_pid_state() for _ in range(3)])


@jit
def autopilot_step(
    ap: Autopilot,
    state: np.ndarray,
    e_distance: float,
    e_pitch: float,
    e_heading: float,
    speed: float,
    dt: float,
    u_out: np.ndarray,
) -> None:
    """u_out = [n, delta_s, delta_r] for the three errors and the target speed (m/s)."""
    u_out[0] = ap.n_per_speed * speed + pid_step(ap.distance, state[0], e_distance, dt)
    u_out[1] = pid_step(ap.pitch, state[1], e_pitch, dt)
    u_out[2] = pid_step(ap.heading, state[2], e_heading, dt)
