"""A run between two chunks: the loop's state and a window of its trace rows, flown on in
chunks by the compiled loops (:func:`uuvtwin.core.scenarios.loop.fly`, or
:func:`uuvtwin.core.scenarios.navigated.fly_navigated` on the estimate), so the caller can
show progress or wait for an external controller.

The window: the loops write row k into row k - k0 of arrays of a fixed length (the outputs,
the faults' current, the sensors' logs; the current is read from the same rows). When a chunk
would run past their end, the rows flown are handed to the flight's takers (the summary's
tally, a whole trace being put together) and the window moves on to the flight's step,
keeping the few rows before it that are still read (the command of the step before, the
camera's newest capture). So a flight holds the same rows whatever its duration; a window
as long as the run, the default, never moves.
"""

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uuvtwin.core.control.autopilot import new_autopilot_state
from uuvtwin.core.environment.current import CurrentProcess, CurrentSettings
from uuvtwin.core.faults import Faults, compile_faults
from uuvtwin.core.scenarios.camera_fusion import camera_message
from uuvtwin.core.scenarios.loop import Carried, Rows, World, fly
from uuvtwin.core.scenarios.mission import (
    G_CROSSED,
    G_T0,
    G_WAVE_K,
    GUIDANCE_STATE_SIZE,
    place_dock,
)
from uuvtwin.core.scenarios.models import Scenario
from uuvtwin.core.scenarios.navigated import S_MODE, estimate, fly_navigated
from uuvtwin.core.scenarios.navigation_setup import Navigation, navigation_for
from uuvtwin.core.scenarios.pinned import Pinned
from uuvtwin.core.scenarios.prepared import Prepared, draw_current, streams
from uuvtwin.core.scenarios.rows import (
    EST_SIZE,
    ESTIMATE_SIGMA,
    ESTIMATE_VELOCITY,
    REF_SIZE,
    SETPOINT,
)
from uuvtwin.core.vehicle.dynamics import STATE_SIZE


@dataclass
class Flight:
    """A run between two chunks: the loop's state and the window of its trace rows."""

    prep: Prepared
    dt: float
    wave_steps: int
    x: np.ndarray
    pid: np.ndarray
    g: np.ndarray
    out_x: np.ndarray
    out_u: np.ndarray
    out_ref: np.ndarray
    out_est: np.ndarray
    out_mode: np.ndarray
    faults: Faults
    currents: np.ndarray
    """The current at the window's steps (NaN past the run's end)."""
    current: CurrentProcess
    """The current's process as it stands at step k0, before the changes from there on."""
    n: int
    """The run's last step (its duration)."""
    keep: int
    """Rows before the flight's step that a move of the window keeps."""
    navigation: Navigation | None = None
    k: int = 0
    """Next step; steps k0..k-1 are written, in rows 0..k-k0-1 of the outputs."""
    k0: int = 0
    """The step of the window's row 0."""
    current_changes: list[tuple[int, CurrentSettings]] = field(default_factory=list)
    """The current's changes so far and the steps they act from (ascending)."""
    taken: int = 0
    """Steps before this one are handed to the takers."""
    takers: list["Taker"] = field(default_factory=list)
    calls: dict[Any, Pinned] = field(default_factory=dict, repr=False)
    """The kernels it calls again and again, each pinned to the flight's objects."""

    @property
    def rows(self) -> int:
        return int(self.out_x.shape[0])

    def row(self, k: int) -> int:
        """The window's row of step k (which must be in it)."""
        r = k - self.k0
        if not 0 <= r < self.rows:
            raise IndexError(f"step {k} is not in the flight's window ({self.k0} + {self.rows})")
        return r

    def logs(self) -> dict[str, tuple[np.ndarray, int]]:
        """Each logged sensor's window of messages and the steps between them (row j holds
        the sample of step (j + k0 // every) every); none when the run flies on the truth."""
        nav = self.navigation
        if nav is None:
            return {}
        m, s = nav.mem, nav.suite
        return {
            "dvl": (m.log_dvl, s.every_dvl),
            "depth": (m.log_depth, s.every_depth),
            "gps": (m.log_gps, s.every_gps),
            "usbl": (m.log_usbl, s.every_usbl),
            "photodetector": (m.log_photodetector, s.every_photodetector),
        }

    def call(self, kernel: Any) -> Pinned:
        """``kernel`` as this flight calls it: without typing its arguments at every call."""
        pinned = self.calls.get(kernel)
        if pinned is None:
            pinned = self.calls[kernel] = Pinned(kernel)
        return pinned


Taker = Callable[[Flight, int, int], None]
"""Reads steps k_from..k_to-1 of a flight's window (and its camera messages so far) before the
window lets them go; at the end of the run, :func:`uuvtwin.core.scenarios.trace.land` hands
on the last step with them."""


def take_off(scenario: Scenario, prep: Prepared, seed: int, chunk: int | None = None) -> Flight:
    """A flight at t = 0 with a window for chunks of ``chunk`` steps at most (None: the whole
    duration at once, a window that never moves)."""
    dt = scenario.dt
    n = round(scenario.duration / dt)
    # the camera's newest capture is up to a capture period back (camera_fusion.capture_step)
    keep = math.ceil(1.0 / (scenario.sensors.camera.capture_rate * dt)) + 2
    rows = n + 1 if chunk is None else min(n + 1, chunk + keep + 1)
    g = np.zeros(GUIDANCE_STATE_SIZE)
    g[G_T0] = -1.0
    g[G_WAVE_K] = -1.0
    entry = prep.law.dock_entry
    place_dock(g, entry[0], entry[1], entry[2], prep.law.dock_heading)
    flight = Flight(
        prep=prep,
        dt=dt,
        wave_steps=max(1, round(scenario.wave_sample_period / dt)),
        x=prep.x0.copy(),
        pid=new_autopilot_state(),
        g=g,
        out_x=np.full((rows, STATE_SIZE), np.nan),
        out_u=np.full((rows, 3), np.nan),
        out_ref=np.full((rows, REF_SIZE), np.nan),
        out_est=np.full((rows, EST_SIZE), np.nan),
        out_mode=np.zeros(rows),
        faults=compile_faults(
            scenario.faults,
            streams(seed)["faults"],
            rows - 1,
            scenario.navigation.modes.sensor_timeout,
        ),
        currents=np.full((rows, 3), np.nan),
        current=copy.deepcopy(prep.current),
        n=n,
        keep=keep,
        navigation=(
            navigation_for(scenario, prep, seed, rows - 1) if scenario.navigation.enabled else None
        ),
    )
    draw_window_current(flight)
    return flight


def draw_window_current(flight: Flight) -> None:
    """The current at the window's steps, with the changes so far (in place: the kernels
    keep the array)."""
    m = min(flight.rows, flight.n + 1 - flight.k0)
    drawn = draw_current(
        copy.deepcopy(flight.current), flight.current_changes, flight.k0, flight.k0 + m, flight.dt
    )
    flight.currents[:m] = drawn
    flight.currents[m:] = np.nan


def hand_on(flight: Flight, k_to: int) -> None:
    """Give the takers steps flight.taken..k_to-1 (and the camera messages so far)."""
    if k_to > flight.taken:
        for taker in flight.takers:
            taker(flight, flight.taken, k_to)
        flight.taken = k_to


def _move_window(flight: Flight) -> None:
    """Row 0 to ``keep`` steps before the flight's: what was before is handed on first."""
    hand_on(flight, flight.k)
    k0 = max(flight.k0, flight.k - flight.keep)
    shift, used = k0 - flight.k0, flight.k - flight.k0 + 1
    if shift == 0:
        return
    for rows, blank in (
        (flight.out_x, np.nan),
        (flight.out_u, np.nan),
        (flight.out_ref, np.nan),
        (flight.out_est, np.nan),
        (flight.out_mode, 0.0),
        (flight.faults.water, 0.0),
    ):
        rows[: used - shift] = rows[shift:used]
        rows[used - shift :] = blank
    for log, every in flight.logs().values():
        moved = k0 // every - flight.k0 // every
        log[: log.shape[0] - moved] = log[moved:]
        log[log.shape[0] - moved :] = np.nan
    draw_current(flight.current, flight.current_changes, flight.k0, k0, flight.dt)
    flight.k0 = k0
    draw_window_current(flight)
    nav = flight.navigation
    if nav is not None:  # the takers have them, and so has every frame made so far
        nav.camera_first += len(nav.camera_messages)
        nav.camera_messages.clear()


def advance(flight: Flight, k_end: int) -> bool:
    """Fly on to step k_end; False when the flight ended early (entry plane, or not finite).
    Steps before the flight's minus ``keep`` may leave the window: read them before."""
    if k_end - flight.k0 >= flight.rows:
        _move_window(flight)
        if k_end - flight.k0 >= flight.rows:
            raise ValueError(
                f"a chunk to step {k_end} from {flight.k} is longer than the flight's window"
            )
    p = flight.prep
    nav = flight.navigation
    # built at each call: a retune may have swapped the autopilot since the last
    world = World(
        model=p.model,
        ocean=p.ocean,
        seabed=p.seabed,
        path=p.path,
        autopilot=p.autopilot,
        law=p.law,
        currents=flight.currents,
        dt=flight.dt,
        wave_steps=flight.wave_steps,
    )
    carried = Carried(x=flight.x, pid=flight.pid, g=flight.g, faults=flight.faults)
    rows = Rows(
        x=flight.out_x,
        u=flight.out_u,
        ref=flight.out_ref,
        est=flight.out_est,
        mode=flight.out_mode,
        k0=flight.k0,
    )
    if nav is None:
        k_next = flight.call(fly)(world, carried, rows, flight.k, k_end)
    else:
        fly_on = flight.call(fly_navigated)
        while True:
            k_next = fly_on(
                world,
                nav.suite,
                nav.nav,
                nav.mem,
                nav.rng,
                carried,
                rows,
                flight.k,
                k_end,
                nav.camera_done,
            )
            if k_next >= 0:
                break
            flight.k = -k_next - 1
            camera_message(flight, nav)
    flight.k = k_next
    # a crossing in the chunk's last step also returns k_end: the guidance state says so
    crossed = bool(flight.g[G_CROSSED])
    return k_next == k_end and not crossed and bool(np.all(np.isfinite(flight.x)))


def settle(flight: Flight) -> None:
    """The flight's step's row from its state as it stands (the last command still acts):
    the end of a run, or where it waits for an external controller."""
    r = flight.row(flight.k)
    flight.out_x[r] = flight.x
    if flight.k > 0:
        flight.out_u[r] = flight.out_u[r - 1]
        flight.out_ref[r, SETPOINT] = flight.out_ref[r - 1, SETPOINT]
    if flight.navigation is not None:
        mem = flight.navigation.mem
        v = flight.call(estimate)(flight.navigation.nav, mem, flight.out_est[r])
        flight.out_est[r, ESTIMATE_VELOCITY] = v
        flight.out_est[r, ESTIMATE_SIGMA] = np.sqrt(np.diag(mem.P))
        flight.out_mode[r] = flight.navigation.mem.status[S_MODE]
