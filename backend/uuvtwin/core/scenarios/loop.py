"""The compiled mission loop: environment -> guidance -> autopilot -> vehicle, step by step."""

import math
from typing import NamedTuple

import numpy as np

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.borrowed import borrowed
from uuvtwin.core.control.autopilot import Autopilot, autopilot_step
from uuvtwin.core.control.guidance import Path, carrot, path_point, project
from uuvtwin.core.control.pid import ssa
from uuvtwin.core.environment.sea import Sea, orbital
from uuvtwin.core.environment.seabed import Seabed
from uuvtwin.core.faults import (
    Faults,
    command_faults,
    fault_step,
    vehicle_faults,
    water_faults,
)
from uuvtwin.core.scenarios.mission import (
    DOCKING,
    EXTERNAL_ACTUATORS,
    EXTERNAL_SETPOINTS,
    G_ATTACK,
    G_CRAB,
    G_EXT,
    G_EXT_DEPTH,
    G_EXT_DISTANCE,
    G_EXTERNAL,
    G_S,
    G_SETPOINT,
    G_WAVE_A,
    G_WAVE_B,
    G_WAVE_K,
    MissionLaw,
    entry_plane_crossing,
    remember_nose,
    target_distance,
)
from uuvtwin.core.scenarios.rows import REF_SETPOINT
from uuvtwin.core.vehicle.dynamics import STATE_SIZE, VehicleModel, rk4_step, rotation_rows


@jit_inline
def water(
    ocean: Sea,
    g: np.ndarray,
    currents: np.ndarray,
    x: np.ndarray,
    k: int,
    row: int,
    dt: float,
    wave_steps: int,
) -> tuple[float, float, float]:
    """Water velocity (NED, m/s) at step k: the current (``row`` of the window ``currents``)
    plus the waves' orbital velocity.

    The orbital velocity is sampled every ``wave_steps`` steps, at the vehicle's position
    of the moment, and interpolated linearly in between: wave periods are seconds and wave
    lengths tens of metres, while the vehicle moves 15 cm between samples. The samples live
    in g, so chunked runs give the same result.
    """
    k0 = int(g[G_WAVE_K])
    if g[G_WAVE_K] < 0.0 or k < k0 or k > k0 + 2 * wave_steps:  # no usable samples
        k0 = k
        g[G_WAVE_A : G_WAVE_A + 3] = orbital(ocean, x[0], x[1], x[2], k * dt)
        g[G_WAVE_B : G_WAVE_B + 3] = orbital(ocean, x[0], x[1], x[2], (k + wave_steps) * dt)
    elif k > k0 + wave_steps:  # move the window on by one sample
        k0 += wave_steps
        g[G_WAVE_A : G_WAVE_A + 3] = g[G_WAVE_B : G_WAVE_B + 3]
        g[G_WAVE_B : G_WAVE_B + 3] = orbital(ocean, x[0], x[1], x[2], (k0 + wave_steps) * dt)
    g[G_WAVE_K] = k0
    f = (k - k0) / wave_steps
    return (
        currents[row, 0] + g[G_WAVE_A] + f * (g[G_WAVE_B] - g[G_WAVE_A]),
        currents[row, 1] + g[G_WAVE_A + 1] + f * (g[G_WAVE_B + 1] - g[G_WAVE_A + 1]),
        currents[row, 2] + g[G_WAVE_A + 2] + f * (g[G_WAVE_B + 2] - g[G_WAVE_A + 2]),
    )


@jit_inline
def steer(
    ap: Autopilot,
    path: Path,
    law: MissionLaw,
    g: np.ndarray,
    pid: np.ndarray,
    k: int,
    dt: float,
    eta: np.ndarray,
    v_ned: tuple[float, float, float],
    u_cmd: np.ndarray,
) -> float:
    """Guidance and autopilot at step k for a vehicle at pose eta (6,) moving at v_ned over
    ground: u_cmd = [n, delta_s, delta_r]. Returns the target point's arc length (NaN
    before it starts). The caller chooses what eta is: the truth, or the navigation's
    estimate; nothing else about the vehicle is looked at."""
    t = k * dt
    p = eta[0:3]
    s = project(path, p, g[G_S])
    g[G_S] = s
    s_target = target_distance(law, g, t, s)
    e_distance = 0.0 if math.isnan(s_target) else s_target - s
    aim = carrot(path, s, ap.lookahead)
    vn, ve, vd = v_ned
    horizontal = math.hypot(vn, ve)
    if math.hypot(horizontal, vd) > ap.min_course_speed:
        # Crab angle (course - heading) and angle of attack (pitch - flight path), low
        # passed: steering heading + crab to the line of sight makes the course follow it
        # with the heading's clean rate for damping.
        blend = dt / (ap.drift_time_constant + dt)
        crab = ssa(math.atan2(ve, vn) - eta[5])
        attack = ssa(eta[4] - math.atan2(-vd, horizontal))
        g[G_CRAB] += blend * ssa(crab - g[G_CRAB])
        g[G_ATTACK] += blend * ssa(attack - g[G_ATTACK])
        g[G_CRAB] = min(max(g[G_CRAB], -ap.max_crab), ap.max_crab)
        g[G_ATTACK] = min(max(g[G_ATTACK], -ap.max_attack), ap.max_attack)
    dn, de, dd = aim[0] - p[0], aim[1] - p[1], max(aim[2], ap.min_depth) - p[2]
    g[G_SETPOINT] = ssa(math.atan2(de, dn) - g[G_CRAB])
    g[G_SETPOINT + 1] = math.atan2(-dd, math.hypot(dn, de)) + g[G_ATTACK]
    g[G_SETPOINT + 2] = law.speed
    speed = law.speed
    if g[G_EXTERNAL] == EXTERNAL_ACTUATORS:  # an external controller's own commands
        u_cmd[0], u_cmd[1], u_cmd[2] = g[G_EXT], g[G_EXT + 1], g[G_EXT + 2]
        return s_target
    if g[G_EXTERNAL] == EXTERNAL_SETPOINTS:  # an external controller's setpoints
        speed = g[G_EXT + 2]
        pitch = g[G_EXT + 1]
        if math.isnan(pitch):
            depth = max(g[G_EXT_DEPTH], ap.min_depth)
            pitch = math.atan2(p[2] - depth, ap.lookahead) + g[G_ATTACK]
        g[G_SETPOINT], g[G_SETPOINT + 1], g[G_SETPOINT + 2] = g[G_EXT], pitch, speed
        # the speed channel steers a distance: how far ahead a point moving at the set speed
        # would be, bounded by the lookahead so a long stop cannot wind it up
        along = vn * math.cos(eta[5]) + ve * math.sin(eta[5])
        ahead = g[G_EXT_DISTANCE] + (speed - along) * dt
        g[G_EXT_DISTANCE] = min(max(ahead, -ap.lookahead), ap.lookahead)
        e_distance = g[G_EXT_DISTANCE]
    e_heading = ssa(eta[5] - g[G_SETPOINT])
    e_pitch = ssa(eta[4] - g[G_SETPOINT + 1])
    autopilot_step(ap, pid, e_distance, e_pitch, e_heading, speed, dt, k, u_cmd)
    return s_target


@jit_inline
def record(
    path: Path,
    k: int,
    x: np.ndarray,
    u_cmd: np.ndarray,
    s_target: float,
    g: np.ndarray,
    out_x: np.ndarray,
    out_u: np.ndarray,
    out_ref: np.ndarray,
) -> None:
    """Row k of the trace: the true state, the command applied from then, the target point
    and the autopilot's setpoints (heading, pitch, speed)."""
    for i in range(STATE_SIZE):
        out_x[k, i] = x[i]
    for i in range(3):
        out_u[k, i] = u_cmd[i]
        out_ref[k, REF_SETPOINT + i] = g[G_SETPOINT + i]
    if math.isnan(s_target):
        out_ref[k, 0], out_ref[k, 1], out_ref[k, 2] = math.nan, math.nan, math.nan
    else:
        out_ref[k, 0], out_ref[k, 1], out_ref[k, 2] = path_point(path, s_target)


Vec3 = tuple[float, float, float]


@jit_inline
def move(
    m: VehicleModel,
    ocean: Sea,
    law: MissionLaw,
    g: np.ndarray,
    currents: np.ndarray,
    x: np.ndarray,
    u_cmd: np.ndarray,
    k: int,
    row: int,
    dt: float,
    wave_steps: int,
    work: np.ndarray,
    faults: Faults,
) -> tuple[bool, Vec3, Vec3, VehicleModel]:
    """The truth's step k (``row`` of the flight's window): the faults' windows moved on
    and applied to the command, the vehicle and the water; water, one RK4 step of x in
    place (work[0] keeps the derivative at its start), the dock's entry-plane test. Returns
    whether the nose crossed it, the water velocity at the step's end, its rate over the
    step and the vehicle as it flew (for the IMU's truth)."""
    t = k * dt
    e = law.dock_entry
    near = math.sqrt((x[0] - e[0]) ** 2 + (x[1] - e[1]) ** 2 + (x[2] - e[2]) ** 2)
    fault_step(faults, t, near if law.kind == DOCKING else math.inf, x)
    command_faults(faults, x, u_cmd)
    vehicle = vehicle_faults(faults, m)
    extra0 = water_faults(faults, t, x[2])
    extra1 = water_faults(faults, t + dt, x[2])
    faults.water[row, 0], faults.water[row, 1], faults.water[row, 2] = extra0
    water0 = water(ocean, g, currents, x, k, row, dt, wave_steps)
    water1 = water(ocean, g, currents, x, k + 1, row + 1, dt, wave_steps)
    water0 = (water0[0] + extra0[0], water0[1] + extra0[1], water0[2] + extra0[2])
    water1 = (water1[0] + extra1[0], water1[1] + extra1[1], water1[2] + extra1[2])
    if law.kind == DOCKING:
        remember_nose(law, g, x)
    rk4_step(vehicle, ocean, t, x, u_cmd, water0, water1, dt, work)
    x[5] = ssa(x[5])
    crossed = law.kind == DOCKING and entry_plane_crossing(law, g, t, dt, x)
    rate = (
        (water1[0] - water0[0]) / dt,
        (water1[1] - water0[1]) / dt,
        (water1[2] - water0[2]) / dt,
    )
    return crossed, water1, rate, vehicle


class World(NamedTuple):
    """What a flight flies in and by, the same through a chunk (a retune swaps the autopilot
    or redraws the current's samples between chunks)."""

    model: VehicleModel
    ocean: Sea
    seabed: Seabed
    path: Path
    autopilot: Autopilot
    law: MissionLaw
    currents: np.ndarray
    """(rows, 3) the current at each step of the flight's window (row 0 at step
    ``Rows.k0``), NED (m/s)."""
    dt: float
    wave_steps: int
    """Steps between two samples of the waves' orbital velocity."""


class Carried(NamedTuple):
    """The loop's state from one chunk to the next, changed in place: the vehicle's state,
    the autopilot's memory, the guidance state (mission.G_*), the faults' windows."""

    x: np.ndarray
    pid: np.ndarray
    g: np.ndarray
    faults: Faults


class Rows(NamedTuple):
    """The window of trace rows a flight writes: row r at step k0 + r, t = (k0 + r) dt
    (layouts in :mod:`.rows`). The faults' current and the world's current share it."""

    x: np.ndarray
    u: np.ndarray
    ref: np.ndarray
    est: np.ndarray
    mode: np.ndarray
    k0: int


@jit
def fly(world: World, carried: Carried, rows: Rows, k_begin: int, k_end: int) -> int:
    """Steps k_begin..k_end-1 in place; row k - k0 of the outputs holds the state at
    t = k dt, the command applied from then and the target point. Returns the next k, which
    is less than k_end when the vehicle crossed the dock's entry plane (that state is row
    k - k0)."""
    # the caller holds them through the call: the loop moves no reference counts
    world, carried, rows = borrowed(world), borrowed(carried), borrowed(rows)
    m, ocean, path, ap, law = world.model, world.ocean, world.path, world.autopilot, world.law
    currents, dt, wave_steps = world.currents, world.dt, world.wave_steps
    x, pid, g, faults = carried.x, carried.pid, carried.g, carried.faults
    out_x, out_u, out_ref, k0 = rows.x, rows.u, rows.ref, rows.k0
    u_cmd = np.zeros(3)
    work = np.zeros((5, STATE_SIZE))  # RK4 scratch
    for k in range(k_begin, k_end):
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation_rows(x[3], x[4], x[5])
        v_ned = (
            r00 * x[6] + r01 * x[7] + r02 * x[8],
            r10 * x[6] + r11 * x[7] + r12 * x[8],
            r20 * x[6] + r21 * x[7] + r22 * x[8],
        )
        s_target = steer(ap, path, law, g, pid, k, dt, x[0:6], v_ned, u_cmd)

        record(path, k - k0, x, u_cmd, s_target, g, out_x, out_u, out_ref)
        if move(m, ocean, law, g, currents, x, u_cmd, k, k - k0, dt, wave_steps, work, faults)[0]:
            return k + 1
    return k_end
