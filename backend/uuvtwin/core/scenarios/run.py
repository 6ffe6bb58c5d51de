"""Fly a scenario: environment -> guidance -> autopilot -> vehicle, step after step.

The loop is one compiled kernel (:func:`fly`) over preallocated arrays, run in chunks so
the caller can show progress. A run is a pure function of (scenario, seed): the seed is
split into independent streams for the current, the waves and the seabed, so adding a
random component elsewhere never changes these.
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from uuvtwin.core._jit import jit
from uuvtwin.core.control.autopilot import (
    Autopilot,
    autopilot,
    autopilot_step,
    new_autopilot_state,
)
from uuvtwin.core.control.guidance import (
    Path,
    carrot,
    helix_path,
    path_point,
    polyline_path,
    project,
)
from uuvtwin.core.control.pid import ssa
from uuvtwin.core.environment.current import CurrentProcess
from uuvtwin.core.environment.sea import Sea, orbital, sea
from uuvtwin.core.environment.seabed import Seabed, seabed_from_settings
from uuvtwin.core.environment.waves import wave_field
from uuvtwin.core.scenarios.models import DockingMission, Scenario, SpiralMission
from uuvtwin.core.vehicle.dynamics import (
    STATE_SIZE,
    VehicleModel,
    rk4_step,
    rotation_rows,
    vehicle_model,
)

SPIRAL = 0
DOCKING = 1

# Guidance memory, one float array: where the vehicle is on the path, when the target point
# started moving, and what happened at the dock's entry plane.
G_S, G_T0, G_CROSSED, G_T_CROSS, G_RADIAL, G_HEADING, G_CRAB, G_ATTACK = range(8)
G_NOSE, G_NOSE_N, G_PSI = 8, 9, 12  # nose: distance to the entry plane, NED (3), heading
G_WAVE_K, G_WAVE_A, G_WAVE_B = 13, 14, 17  # orbital velocity samples: first step, two (3)
GUIDANCE_STATE_SIZE = 20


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


@jit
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


@jit
def nose(law: MissionLaw, x: np.ndarray) -> tuple[float, float, float]:
    """NED position of the vehicle's nose."""
    (r00, _, _), (r10, _, _), (r20, _, _) = rotation_rows(x[3], x[4], x[5])
    return x[0] + law.nose * r00, x[1] + law.nose * r10, x[2] + law.nose * r20


@jit
def plane_distance(law: MissionLaw, p: tuple[float, float, float]) -> float:
    """Signed distance (m) of a point ahead of the dock's entry plane."""
    e, axis = law.dock_entry, law.dock_axis
    return (p[0] - e[0]) * axis[0] + (p[1] - e[1]) * axis[1] + (p[2] - e[2]) * axis[2]


@jit
def remember_nose(law: MissionLaw, g: np.ndarray, x: np.ndarray) -> None:
    """Keep the nose's place, its distance to the entry plane and the heading for the next
    step's crossing test."""
    b = nose(law, x)
    g[G_NOSE_N], g[G_NOSE_N + 1], g[G_NOSE_N + 2] = b
    g[G_NOSE] = plane_distance(law, b)
    g[G_PSI] = x[5]


@jit
def entry_plane_crossing(
    law: MissionLaw, g: np.ndarray, t: float, dt: float, x: np.ndarray
) -> bool:
    """Record where the nose crossed the dock's entry plane during the step that ended in x
    (the step began with :func:`remember_nose`)."""
    b = nose(law, x)
    d_old = g[G_NOSE]
    d_new = plane_distance(law, b)
    if not (d_old < 0.0 <= d_new):
        return False
    # Within one step (3 cm) the nose moves on a straight line to well under a millimetre.
    f = -d_old / (d_new - d_old)
    radial2 = 0.0  # the crossing point lies in the plane: its distance to the entry is radial
    for i in range(3):
        rel = g[G_NOSE_N + i] + f * (b[i] - g[G_NOSE_N + i]) - law.dock_entry[i]
        radial2 += rel * rel
    psi = g[G_PSI] + f * ssa(x[5] - g[G_PSI])
    g[G_CROSSED] = 1.0
    g[G_T_CROSS] = t + f * dt
    g[G_RADIAL] = math.sqrt(radial2)
    g[G_HEADING] = abs(ssa(psi - law.dock_heading))
    return True


@jit
def water(
    ocean: Sea,
    g: np.ndarray,
    currents: np.ndarray,
    x: np.ndarray,
    k: int,
    dt: float,
    wave_steps: int,
) -> tuple[float, float, float]:
    """Water velocity (NED, m/s) at step k: the current plus the waves' orbital velocity.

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
        currents[k, 0] + g[G_WAVE_A] + f * (g[G_WAVE_B] - g[G_WAVE_A]),
        currents[k, 1] + g[G_WAVE_A + 1] + f * (g[G_WAVE_B + 1] - g[G_WAVE_A + 1]),
        currents[k, 2] + g[G_WAVE_A + 2] + f * (g[G_WAVE_B + 2] - g[G_WAVE_A + 2]),
    )


@jit
def fly(
    m: VehicleModel,
    ocean: Sea,
    path: Path,
    ap: Autopilot,
    law: MissionLaw,
    x: np.ndarray,
    pid: np.ndarray,
    g: np.ndarray,
    currents: np.ndarray,
    dt: float,
    wave_steps: int,
    k_begin: int,
    k_end: int,
    out_x: np.ndarray,
    out_u: np.ndarray,
    out_ref: np.ndarray,
) -> int:
    """Steps k_begin..k_end-1 in place; row k of the outputs holds the state at t = k dt,
    the command applied from then and the target point. Returns the next k, which is less
    than k_end when the vehicle crossed the dock's entry plane (that state is row k)."""
    u_cmd = np.zeros(3)
    work = np.zeros((5, STATE_SIZE))  # RK4 scratch
    for k in range(k_begin, k_end):
        t = k * dt
        p = x[0:3]
        s = project(path, p, g[G_S])
        g[G_S] = s
        s_target = target_distance(law, g, t, s)
        moving = not math.isnan(s_target)
        e_distance = s_target - s if moving else 0.0
        aim = carrot(path, s, ap.lookahead)

        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rotation_rows(x[3], x[4], x[5])
        vn = r00 * x[6] + r01 * x[7] + r02 * x[8]
        ve = r10 * x[6] + r11 * x[7] + r12 * x[8]
        vd = r20 * x[6] + r21 * x[7] + r22 * x[8]
        horizontal = math.hypot(vn, ve)
        if math.hypot(horizontal, vd) > ap.min_course_speed:
            # Crab angle (course - heading) and angle of attack (pitch - flight path), low
            # passed: steering heading + crab to the line of sight makes the course follow it
            # with the heading's clean rate for damping.
            blend = dt / (ap.drift_time_constant + dt)
            crab = ssa(math.atan2(ve, vn) - x[5])
            attack = ssa(x[4] - math.atan2(-vd, horizontal))
            g[G_CRAB] += blend * ssa(crab - g[G_CRAB])
            g[G_ATTACK] += blend * ssa(attack - g[G_ATTACK])
            g[G_CRAB] = min(max(g[G_CRAB], -ap.max_crab), ap.max_crab)
            g[G_ATTACK] = min(max(g[G_ATTACK], -ap.max_attack), ap.max_attack)
        dn, de, dd = aim[0] - p[0], aim[1] - p[1], max(aim[2], ap.min_depth) - p[2]
        e_heading = ssa(x[5] + g[G_CRAB] - math.atan2(de, dn))
        e_pitch = ssa(x[4] - g[G_ATTACK] - math.atan2(-dd, math.hypot(dn, de)))
        autopilot_step(ap, pid, e_distance, e_pitch, e_heading, law.speed, dt, k, u_cmd)

        for i in range(STATE_SIZE):
            out_x[k, i] = x[i]
        for i in range(3):
            out_u[k, i] = u_cmd[i]
        if moving:
            out_ref[k, 0], out_ref[k, 1], out_ref[k, 2] = path_point(path, s_target)
        else:
            for i in range(3):
                out_ref[k, i] = math.nan

        water0 = water(ocean, g, currents, x, k, dt, wave_steps)
        water1 = water(ocean, g, currents, x, k + 1, dt, wave_steps)
        if law.kind == DOCKING:
            remember_nose(law, g, x)
        rk4_step(m, ocean, t, x, u_cmd, water0, water1, dt, work)
        x[5] = ssa(x[5])
        if law.kind == DOCKING and entry_plane_crossing(law, g, t, dt, x):
            return k + 1
    return k_end


@dataclass
class Trace:
    """What happened, sample by sample (row k at t = k dt)."""

    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    actuators: np.ndarray
    u: np.ndarray
    desired: np.ndarray
    current: np.ndarray
    path: np.ndarray

    def save(self, file: Any) -> None:
        np.savez_compressed(file, **self.__dict__)


@dataclass
class RunResult:
    summary: dict[str, Any]
    trace: Trace
    seabed: Seabed = field(repr=False)


@dataclass
class Prepared:
    """A scenario turned into the compiled kernels' inputs."""

    model: VehicleModel
    ocean: Sea
    path: Path
    autopilot: Autopilot
    law: MissionLaw
    currents: np.ndarray
    x0: np.ndarray
    seabed: Seabed


def streams(seed: int) -> dict[str, np.random.Generator]:
    names = ("current", "waves", "seabed")
    children = np.random.SeedSequence(seed).spawn(len(names))
    return {n: np.random.default_rng(c) for n, c in zip(names, children, strict=True)}


def initial_state(scenario: Scenario) -> np.ndarray:
    x = np.zeros(STATE_SIZE)
    x[0:3] = scenario.initial.position
    x[3:6] = scenario.initial.attitude
    x[6:12] = scenario.initial.velocity
    x[12] = scenario.initial.propeller
    return x


def docking_path(start: np.ndarray, mission: DockingMission, heading: float) -> Path:
    """Glide down to dock depth, run onto the dock's axis, then along it into the dock."""
    entry = np.array(mission.dock_position, dtype=float)
    axis = np.array([math.cos(heading), math.sin(heading), 0.0])
    final = entry - mission.final_leg * axis
    points = [start.copy()]
    run = final[:2] - start[:2]
    horizontal = float(np.hypot(*run))
    glide = (entry[2] - start[2]) / math.tan(mission.descent_angle)
    if 1.0 < glide < horizontal - 1.0:
        points.append(np.array([*(start[:2] + run * glide / horizontal), entry[2]]))
    points += [final, entry]
    return polyline_path(np.array(points))


def prepare(scenario: Scenario, seed: int) -> Prepared:
    rng = streams(seed)
    x0 = initial_state(scenario)
    mission = scenario.mission
    n_steps = round(scenario.duration / scenario.dt)
    vehicle = scenario.vehicle
    nose = vehicle.x_cb_from_nose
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
        )
    else:
        heading = mission.dock_heading if mission.dock_heading is not None else x0[5]
        path = docking_path(x0[:3], mission, heading)
        law = MissionLaw(
            DOCKING,
            mission.approach_speed,
            0.0,
            mission.acceleration_time,
            np.array(mission.dock_position, dtype=float),
            np.array([math.cos(heading), math.sin(heading), 0.0]),
            heading,
            nose,
        )
    environment = scenario.environment
    currents = CurrentProcess(environment.current, rng["current"]).sample(scenario.dt, n_steps + 1)
    return Prepared(
        model=vehicle_model(vehicle),
        ocean=sea(wave_field(environment.waves, rng["waves"])),
        path=path,
        autopilot=autopilot(scenario.autopilot, vehicle, scenario.dt),
        law=law,
        currents=currents,
        x0=x0,
        seabed=seabed_from_settings(environment.seabed, rng["seabed"]),
    )


@jit
def sample_path(path: Path, length: float, step: float) -> np.ndarray:
    """Points every ``step`` metres of arc from the start to ``length`` (for drawing)."""
    n = int(length / step) + 1
    out = np.empty((n, 3))
    for i in range(n):
        out[i, 0], out[i, 1], out[i, 2] = path_point(path, i * step)
    return out


@dataclass
class Flight:
    """A run between two chunks: the loop's state and the trace rows written so far."""

    prep: Prepared
    dt: float
    wave_steps: int
    x: np.ndarray
    pid: np.ndarray
    g: np.ndarray
    out_x: np.ndarray
    out_u: np.ndarray
    out_ref: np.ndarray
    k: int = 0
    """Next step; rows 0..k-1 of the outputs are written."""


def take_off(scenario: Scenario, prep: Prepared) -> Flight:
    """A flight at t = 0 with room for the scenario's whole duration."""
    dt = scenario.dt
    n = round(scenario.duration / dt)
    g = np.zeros(GUIDANCE_STATE_SIZE)
    g[G_T0] = -1.0
    g[G_WAVE_K] = -1.0
    return Flight(
        prep=prep,
        dt=dt,
        wave_steps=max(1, round(scenario.wave_sample_period / dt)),
        x=prep.x0.copy(),
        pid=new_autopilot_state(),
        g=g,
        out_x=np.full((n + 1, STATE_SIZE), np.nan),
        out_u=np.full((n + 1, 3), np.nan),
        out_ref=np.full((n + 1, 3), np.nan),
    )


def advance(flight: Flight, k_end: int) -> bool:
    """Fly on to step k_end; False when the flight ended early (entry plane, or not finite)."""
    p = flight.prep
    k_next = fly(
        p.model,
        p.ocean,
        p.path,
        p.autopilot,
        p.law,
        flight.x,
        flight.pid,
        flight.g,
        p.currents,
        flight.dt,
        flight.wave_steps,
        flight.k,
        k_end,
        flight.out_x,
        flight.out_u,
        flight.out_ref,
    )
    flight.k = k_next
    return k_next == k_end and bool(np.all(np.isfinite(flight.x)))


def simulate(
    scenario: Scenario,
    seed: int,
    progress: Callable[[float, float], None] | None = None,
    chunk: float = 20.0,
) -> RunResult:
    """Run a scenario to its end (duration, or the dock's entry plane)."""
    wall0 = time.perf_counter()
    prep = prepare(scenario, seed)
    flight = take_off(scenario, prep)
    n = flight.out_x.shape[0] - 1
    per_chunk = max(1, round(chunk / flight.dt))
    while flight.k < n:
        going = advance(flight, min(n, flight.k + per_chunk))
        if progress is not None:
            progress(flight.k * flight.dt, scenario.duration)
        if not going:
            break
    trace = land(flight)
    summary = summarise(scenario, seed, trace, flight.g, time.perf_counter() - wall0)
    return RunResult(summary=summary, trace=trace, seabed=prep.seabed)


def land(flight: Flight) -> Trace:
    """The trace up to the flight's last state (the row at step k)."""
    k, p, g = flight.k, flight.prep, flight.g
    flight.out_x[k] = flight.x
    flight.out_u[k] = flight.out_u[k - 1]  # the last command still acts at the end
    s_target = target_distance(p.law, g, k * flight.dt, float(g[G_S]))
    if not math.isnan(s_target):
        flight.out_ref[k] = path_point(p.path, s_target)
    rows = k + 1
    return Trace(
        t=np.arange(rows) * flight.dt,
        eta=flight.out_x[:rows, 0:6],
        nu=flight.out_x[:rows, 6:12],
        actuators=flight.out_x[:rows, 12:15],
        u=flight.out_u[:rows],
        desired=flight.out_ref[:rows],
        current=p.currents[:rows],
        path=sample_path(p.path, float(g[G_S]) + 50.0, 1.0),
    )


def summarise(
    scenario: Scenario, seed: int, trace: Trace, g: np.ndarray, wall: float
) -> dict[str, Any]:
    finite = bool(
        np.all(np.isfinite(trace.eta))
        and np.all(np.isfinite(trace.nu))
        and np.all(np.isfinite(trace.u))
    )
    mission = scenario.mission
    summary: dict[str, Any] = {
        "scenario": scenario.name,
        "seed": seed,
        "sim_time_s": float(trace.t[-1]),
        "wall_time_s": wall,
        "real_time_factor": float(trace.t[-1]) / wall if wall > 0 else None,
        "finite": finite,
        "docked": None,
        "time_to_dock_s": None,
        "terminal_radial_error_m": None,
        "terminal_heading_error_deg": None,
        "tracking_rms_m": None,
        "tracking_max_m": None,
        "max_depth_m": float(np.nanmax(trace.eta[:, 2])),
    }
    if isinstance(mission, DockingMission):
        crossed = bool(g[G_CROSSED])
        docked = (
            crossed
            and g[G_RADIAL] <= mission.funnel_radius
            and g[G_HEADING] <= mission.max_heading_error
        )
        summary["docked"] = bool(docked)
        if crossed:
            summary["time_to_dock_s"] = float(g[G_T_CROSS]) if docked else None
            summary["terminal_radial_error_m"] = float(g[G_RADIAL])
            summary["terminal_heading_error_deg"] = math.degrees(g[G_HEADING])
    else:
        assert isinstance(mission, SpiralMission)
        started = np.flatnonzero(np.isfinite(trace.desired[:, 0]))
        if started.size:
            t_start = trace.t[started[0]]
            window = started[trace.t[started] >= t_start + mission.settle_time]
            if window.size:
                err = np.linalg.norm(trace.eta[window, 0:3] - trace.desired[window], axis=1)
                summary["tracking_rms_m"] = float(np.sqrt(np.mean(err**2)))
                summary["tracking_max_m"] = float(np.max(err))
            summary["spiral_start_s"] = float(t_start)
    return summary
