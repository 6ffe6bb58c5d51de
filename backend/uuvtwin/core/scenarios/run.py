"""Fly a scenario: prepare its inputs, run the compiled loop in chunks, summarise.

The loop is one compiled kernel (:func:`uuvtwin.core.scenarios.loop.fly`) over
preallocated arrays, run in chunks so the caller can show progress. A run is a pure
function of (scenario, seed): the seed is split into independent streams for the current,
the waves and the seabed, so adding a random component elsewhere never changes these.
"""

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uuvtwin.core._jit import jit
from uuvtwin.core.control.autopilot import (
    Autopilot,
    autopilot,
    new_autopilot_state,
)
from uuvtwin.core.control.guidance import (
    Path,
    path_point,
)
from uuvtwin.core.environment.current import CurrentProcess
from uuvtwin.core.environment.sea import Sea, sea
from uuvtwin.core.environment.seabed import Seabed, seabed_from_settings
from uuvtwin.core.environment.waves import wave_field
from uuvtwin.core.scenarios.loop import fly
from uuvtwin.core.scenarios.mission import (
    G_CROSSED,
    G_DOCK_HEADING,
    G_ENTRY,
    G_HEADING,
    G_RADIAL,
    G_S,
    G_T0,
    G_T_CROSS,
    G_WAVE_K,
    GUIDANCE_STATE_SIZE,
    MissionLaw,
    plan,
    target_distance,
)
from uuvtwin.core.scenarios.models import DockingMission, Scenario, SpiralMission
from uuvtwin.core.vehicle.dynamics import (
    STATE_SIZE,
    VehicleModel,
    vehicle_model,
)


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


def prepare(scenario: Scenario, seed: int) -> Prepared:
    rng = streams(seed)
    x0 = initial_state(scenario)
    n_steps = round(scenario.duration / scenario.dt)
    vehicle = scenario.vehicle
    path, law = plan(scenario, x0)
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
    g[G_ENTRY : G_ENTRY + 3] = prep.law.dock_entry
    g[G_DOCK_HEADING] = prep.law.dock_heading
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
