"""The missions' geometry and time laws: the path to follow, how the target point moves
along it, and the dock's entry plane that ends a docking.

The loop keeps its memory in one float array (indices ``G_*``): where the vehicle is on
the path, when the target point started, what happened at the entry plane, the crab and
attack estimates, and the wave samples.
"""

import math
from typing import NamedTuple

import numpy as np

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.control.guidance import Path, helix_path
from uuvtwin.core.control.pid import ssa
from uuvtwin.core.scenarios.approach import docking_path
from uuvtwin.core.scenarios.models import DockingMission, Scenario, SpiralMission

SPIRAL = 0
DOCKING = 1

G_S, G_T0, G_CROSSED, G_T_CROSS, G_RADIAL, G_HEADING, G_CRAB, G_ATTACK = range(8)
G_NOSE, G_NOSE_N, G_PSI = 8, 9, 12  # nose: distance to the entry plane, NED (3), heading
G_WAVE_K, G_WAVE_A, G_WAVE_B = 13, 14, 17  # orbital velocity samples: first step, two (3)
G_ENTRY, G_DOCK_HEADING, G_AXIS = 20, 23, 24  # the dock now: entry (3), heading, cos/sin (2)
G_BEHIND = 26  # 1 when the nose ended the last step behind the entry plane
G_SETPOINT = 27  # what the autopilot steers to: heading, pitch (rad), speed (m/s)
G_COURSE = 30  # at the entry plane: the nose's course over ground off the dock's axis (rad)
# An external controller (session.control): G_EXTERNAL says what it gives, G_EXT holds it:
# actuators n, delta_s, delta_r; or setpoints heading, pitch (NaN: from the depth), speed,
# then the depth (NaN: the pitch is given) and the speed channel's distance error.
G_EXTERNAL, G_EXT, G_EXT_DEPTH, G_EXT_DISTANCE = 31, 32, 35, 36
# An external filter's pose (session.control, navigation = external): in use when G_NAV_ON is
# 1; its time, then north, east, down, roll, pitch, heading and the velocity over ground NED.
G_NAV_ON, G_NAV_T, G_NAV = 37, 38, 39
GUIDANCE_STATE_SIZE = 48
AUTOPILOT, EXTERNAL_ACTUATORS, EXTERNAL_SETPOINTS = 0, 1, 2


class MissionLaw(NamedTuple):
    """How the target point moves, and the dock's entry plane (docking only)."""

    kind: int
    speed: float
    """m/s, speed of the target point along the path."""
    s_start: float
    """m, arc length where the target point starts (the spiral's start)."""
    acceleration_time: float
    dock_entry: np.ndarray
    dock_axis: np.ndarray
    dock_heading: float
    nose: float
    """m, nose ahead of the centre of buoyancy."""
    reach: float
    """m, off the axis within which crossing the entry plane is reaching the dock."""


@jit_inline
def target_distance(law: MissionLaw, g: np.ndarray, t: float, s: float) -> float:
    """Arc length of the target point at time t (NaN before it starts)."""
    if law.kind == SPIRAL:
        if g[G_T0] < 0.0:
            if s < law.s_start:
                return math.nan
            g[G_T0] = t  # the spiral's time starts when the vehicle reaches its start
        return law.s_start + law.speed * (t - g[G_T0])
    ta = law.acceleration_time
    if t < ta:
        return 0.5 * law.speed * t * t / ta
    return law.speed * (t - 0.5 * ta)


@jit_inline
def external_pose(
    g: np.ndarray, t: float, eta: np.ndarray, v: tuple[float, float, float]
) -> tuple[float, float, float]:
    """The pose guidance flies on at time t: the vehicle's own estimate (eta, v), or an
    external filter's (G_NAV), carried from its time to t by its velocity; eta is written."""
    if g[G_NAV_ON] == 0.0:
        return v
    late = t - g[G_NAV_T]
    for i in range(3):
        eta[i] = g[G_NAV + i] + g[G_NAV + 6 + i] * late
        eta[3 + i] = g[G_NAV + 3 + i]
    return g[G_NAV + 6], g[G_NAV + 7], g[G_NAV + 8]


@jit_inline
def nose(law: MissionLaw, x: np.ndarray) -> tuple[float, float, float]:
    """NED position of the vehicle's nose: along R(Theta)'s first column, which the roll
    does not enter (two angles' cosines and sines, not three)."""
    cth, cpsi, spsi = math.cos(x[4]), math.cos(x[5]), math.sin(x[5])
    r00, r10, r20 = cpsi * cth, spsi * cth, -math.sin(x[4])
    return x[0] + law.nose * r00, x[1] + law.nose * r10, x[2] + law.nose * r20


@jit_inline
def plane_distance(g: np.ndarray, p: tuple[float, float, float]) -> float:
    """Signed distance (m) of a point ahead of the dock's entry plane, where the dock is now
    (g[G_ENTRY], g[G_DOCK_HEADING]: it may sway)."""
    return (p[0] - g[G_ENTRY]) * g[G_AXIS] + (p[1] - g[G_ENTRY + 1]) * g[G_AXIS + 1]


@jit
def place_dock(g: np.ndarray, north: float, east: float, down: float, heading: float) -> None:
    """Where the dock's entry is now (it may sway)."""
    g[G_ENTRY], g[G_ENTRY + 1], g[G_ENTRY + 2] = north, east, down
    g[G_DOCK_HEADING] = heading
    g[G_AXIS], g[G_AXIS + 1] = math.cos(heading), math.sin(heading)


@jit_inline
def remember_nose(law: MissionLaw, g: np.ndarray, x: np.ndarray) -> None:
    """Keep the nose's place, its distance to the entry plane and the heading for the next
    step's crossing test."""
    b = nose(law, x)
    g[G_NOSE_N], g[G_NOSE_N + 1], g[G_NOSE_N + 2] = b
    d = plane_distance(g, b)
    if g[G_BEHIND] > 0.0 and d >= 0.0:
        # the swaying dock came onto the nose between two steps: it crosses in this one
        d = -1e-12
    g[G_NOSE] = d
    g[G_PSI] = x[5]


@jit_inline
def entry_plane_crossing(
    law: MissionLaw, g: np.ndarray, t: float, dt: float, x: np.ndarray
) -> bool:
    """Record where the nose crossed the dock's entry plane during the step that ended in x
    (the step began with :func:`remember_nose`)."""
    b = nose(law, x)
    d_old = g[G_NOSE]
    d_new = plane_distance(g, b)
    g[G_BEHIND] = 1.0 if d_new < 0.0 else 0.0
    if not (d_old < 0.0 <= d_new):
        return False
    # Within one step (3 cm) the nose moves on a straight line to well under a millimetre.
    f = -d_old / (d_new - d_old)
    radial2 = 0.0  # the crossing point lies in the plane: its distance to the entry is radial
    for i in range(3):
        rel = g[G_NOSE_N + i] + f * (b[i] - g[G_NOSE_N + i]) - g[G_ENTRY + i]
        radial2 += rel * rel
    course = math.atan2(b[1] - g[G_NOSE_N + 1], b[0] - g[G_NOSE_N])
    if radial2 > law.reach * law.reach:
        return False  # through the plane but nowhere near the dock: fly on
    psi = g[G_PSI] + f * ssa(x[5] - g[G_PSI])
    g[G_CROSSED] = 1.0
    g[G_T_CROSS] = t + f * dt
    g[G_RADIAL] = math.sqrt(radial2)
    g[G_HEADING] = abs(ssa(psi - g[G_DOCK_HEADING]))
    g[G_COURSE] = abs(ssa(course - g[G_DOCK_HEADING]))
    return True


def dock_heading(mission: DockingMission, x0: np.ndarray) -> float:
    """rad, the dock's axis: as set, or else the bearing from the start to the dock (the
    paper's case: 45 deg, which is also its initial heading)."""
    if mission.dock_heading is not None:
        return mission.dock_heading
    return math.atan2(mission.dock_position[1] - x0[1], mission.dock_position[0] - x0[0])


def plan(scenario: Scenario, x0: np.ndarray) -> tuple[Path, MissionLaw]:
    """The path and the time law of the scenario's mission, from the initial state x0."""
    mission = scenario.mission
    nose = scenario.vehicle.x_cb_from_nose
    if isinstance(mission, SpiralMission):
        path = helix_path(
            mission.lead_in,
            mission.center,
            mission.radius,
            mission.depth0,
            mission.angular_rate,
            mission.descent_rate,
        )
        law = MissionLaw(
            SPIRAL,
            math.hypot(mission.radius * mission.angular_rate, mission.descent_rate),
            float(path.s_points[-1]),
            0.0,
            np.zeros(3),
            np.zeros(3),
            0.0,
            nose,
            0.0,
        )
    else:
        heading = dock_heading(mission, x0)
        path = docking_path(x0[:3], float(x0[5]), mission, heading)
        law = MissionLaw(
            DOCKING,
            mission.approach_speed,
            0.0,
            mission.acceleration_time,
            np.array(mission.dock_position, dtype=float),
            np.array([math.cos(heading), math.sin(heading), 0.0]),
            heading,
            nose,
            mission.dock_reach,
        )
    return path, law
