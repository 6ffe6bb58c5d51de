"""A flight's outputs as the trace of the run, sample by sample: a block of its window's rows
(:func:`rows_of`, what its takers read), or the whole run put together from them
(:class:`Whole`, for a caller that wants it all)."""

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from uuvtwin.core._jit import jit
from uuvtwin.core.control.guidance import Path, path_point
from uuvtwin.core.faults import water_faults
from uuvtwin.core.scenarios.flight import Flight, hand_on, settle
from uuvtwin.core.scenarios.mission import G_S, target_distance
from uuvtwin.core.scenarios.rows import (
    DESIRED,
    ESTIMATE,
    ESTIMATE_SIGMA,
    ESTIMATE_VELOCITY,
    SETPOINT,
)
from uuvtwin.core.sensors import image_nav
from uuvtwin.core.vehicle.dynamics import ACTUATORS, ETA, NU


@dataclass
class Trace:
    """What happened, sample by sample (row k at t = k dt)."""

    t: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    actuators: np.ndarray
    u: np.ndarray
    desired: np.ndarray
    """(N, 3) the target point on the path, NED (m)."""
    setpoint: np.ndarray
    """(N, 3) what the autopilot steers to: heading, pitch (rad), speed (m/s)."""
    current: np.ndarray
    path: np.ndarray
    estimate: np.ndarray
    """(N, 6) the navigation's eta; NaN when the run flew on the true state."""
    estimate_velocity: np.ndarray
    """(N, 3) the navigation's velocity over ground, NED (m/s)."""
    estimate_sigma: np.ndarray
    """(N, 15) the filter's standard deviations: position (m, NED), velocity (m/s),
    attitude (rad), gyro bias (rad/s), accelerometer bias (m/s^2)."""
    mode: np.ndarray
    """(N,) navigation mode 1-4 (I-IV); 0 when the run flew on the true state."""
    sensors: dict[str, np.ndarray]
    """Each sensor's messages, one row per sample, columns as its module's FIELDS."""

    def save(self, file: Any) -> None:
        arrays = {k: v for k, v in self.__dict__.items() if k != "sensors"}
        arrays.update({f"sensor_{name}": log for name, log in self.sensors.items()})
        np.savez_compressed(file, **arrays)


SAMPLED = tuple(f.name for f in fields(Trace) if f.name not in ("path", "sensors"))
"""The trace's fields with one row a step."""


@jit
def sample_path(path: Path, length: float, step: float) -> np.ndarray:
    """Points every ``step`` metres of arc from the start to ``length`` (for drawing)."""
    n = int(length / step) + 1
    out = np.empty((n, 3))
    for i in range(n):
        out[i, 0], out[i, 1], out[i, 2] = path_point(path, i * step)
    return out


def rows_of(flight: Flight, k_from: int, k_to: int) -> Trace:
    """Steps k_from..k_to-1 of the flight's window (views but for t and the current; no
    path, no sensors)."""
    a, b = flight.row(k_from), flight.row(k_to - 1) + 1
    x, est = flight.out_x[a:b], flight.out_est[a:b]
    return Trace(
        t=np.arange(k_from, k_to) * flight.dt,
        eta=x[:, ETA],
        nu=x[:, NU],
        actuators=x[:, ACTUATORS],
        u=flight.out_u[a:b],
        desired=flight.out_ref[a:b, DESIRED],
        setpoint=flight.out_ref[a:b, SETPOINT],
        current=flight.currents[a:b] + flight.faults.water[a:b],
        path=np.empty((0, 3)),
        estimate=est[:, ESTIMATE],
        estimate_velocity=est[:, ESTIMATE_VELOCITY],
        estimate_sigma=est[:, ESTIMATE_SIGMA],
        mode=flight.out_mode[a:b],
        sensors={},
    )


def land(flight: Flight) -> None:
    """The run ends at the flight's step: its row completed and handed on with the rest."""
    k, p, g = flight.k, flight.prep, flight.g
    settle(flight)
    r = flight.row(k)
    s_target = target_distance(p.law, g, k * flight.dt, float(g[G_S]))
    if not np.isnan(s_target):
        flight.out_ref[r, DESIRED] = path_point(p.path, s_target)
    flight.faults.water[r] = water_faults(flight.faults, k * flight.dt, float(flight.x[2]))
    hand_on(flight, k + 1)


@dataclass
class Whole:
    """The whole trace of a flight, put together from what its window hands on (a taker:
    :meth:`take`); as much memory as the run is long."""

    rows: dict[str, np.ndarray] = field(default_factory=dict)
    logs: dict[str, np.ndarray] = field(default_factory=dict)
    camera: list[np.ndarray] = field(default_factory=list)

    def take(self, flight: Flight, k_from: int, k_to: int) -> None:
        block = rows_of(flight, k_from, k_to)
        for name in SAMPLED:
            part = getattr(block, name)
            whole = self.rows.get(name)
            if whole is None:
                whole = self.rows[name] = np.empty((flight.n + 1, *part.shape[1:]))
            whole[k_from:k_to] = part
        for name, (log, every) in flight.logs().items():
            # the samples of steps k_from..k_to-1 (sample j is taken at step j every)
            j_from, j_to = -(-k_from // every), -(-k_to // every)
            whole = self.logs.get(name)
            if whole is None:
                whole = self.logs[name] = np.full((flight.n // every + 1, log.shape[1]), np.nan)
            base = flight.k0 // every
            whole[j_from:j_to] = log[j_from - base : j_to - base]
        nav = flight.navigation
        if nav is not None:
            seen = len(self.camera) - nav.camera_first
            self.camera += nav.camera_messages[seen:]

    def trace(self, flight: Flight) -> Trace:
        """The trace up to the flight's last step (handed on by :func:`land`)."""
        rows = flight.taken
        t_end = (rows - 1) * flight.dt
        sensors: dict[str, np.ndarray] = {}
        if flight.navigation is not None:
            sensors = {
                name: log[np.isfinite(log[:, 0]) & (log[:, 0] <= t_end)]
                for name, log in self.logs.items()
            }
            sensors["camera"] = np.array(self.camera).reshape(-1, len(image_nav.FIELDS))
        path = sample_path(flight.prep.path, float(flight.g[G_S]) + 50.0, 1.0)
        return Trace(
            **{name: self.rows[name][:rows] for name in SAMPLED}, path=path, sensors=sensors
        )


@dataclass
class Every:
    """The flight's rows at steps 0, ``every``, 2 ``every``, ... and its last, of the trace's
    fields ``names`` (a taker: :meth:`take`): a run at a glance in memory that does not grow
    with every step, the rows :class:`Whole`'s trace would give for those steps."""

    every: int
    names: tuple[str, ...]
    parts: dict[str, list[np.ndarray]] = field(default_factory=dict)
    last: dict[str, np.ndarray] = field(default_factory=dict)
    """the newest row handed on, which ends the rows if it is not on the grid"""
    k_last: int = -1

    def take(self, flight: Flight, k_from: int, k_to: int) -> None:
        block = rows_of(flight, k_from, k_to)
        on_grid = np.arange(-(-k_from // self.every) * self.every, k_to, self.every) - k_from
        for name in self.names:
            # as Whole holds them: float64, copied out of the window that moves on
            part = np.asarray(getattr(block, name), dtype=np.float64)
            self.parts.setdefault(name, []).append(part[on_grid].copy())
            self.last[name] = part[-1].copy()
        self.k_last = k_to - 1

    def rows(self) -> dict[str, np.ndarray]:
        """Each field's rows, the last step's ending them."""
        tail = self.k_last % self.every != 0
        return {
            name: np.concatenate(self.parts[name] + ([self.last[name][None]] if tail else []))
            for name in self.names
        }
