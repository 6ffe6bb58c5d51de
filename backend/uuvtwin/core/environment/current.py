"""A random ocean current whose speed and direction wander in time, as in the paper (3.1.2).

The paper draws the current from C#'s random function, 0–0.25 m/s and 0–360°, "changing with
time". White noise would make the vehicle jitter and a single draw would not vary, so here
speed and direction are each a first-order Gauss–Markov (Ornstein–Uhlenbeck) process: it
forgets its past with a time constant T and, left alone, settles to a normal distribution of
standard deviation sigma about the middle of its bounds. Bounds are walls that reflect the
path, so it stays continuous (no jump from one bound to the other) and never leaves them.

The direction is the one the water flows *toward*, clockwise from north (NED). When the bounds
span the whole circle there are no walls: the direction wanders about the one it started in
and is reported wrapped into [0, 2π).

Each step uses the exact discretisation of the process, so the statistics do not depend on
the step dt. A step draws two standard normals from the generator (speed, then direction);
that is why sampling in chunks gives the same path as sampling at once.
"""

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from uuvtwin.core._jit import jit

TWO_PI = 2.0 * math.pi
_FULL_CIRCLE_TOL = 1e-9


class CurrentSettings(BaseModel):
    """Bounds and time scales of the random current (paper: 0–0.25 m/s, 0–360°)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    enabled: bool = Field(True, description="whether there is a current at all")
    speed_min: float = Field(0.0, ge=0.0, description="m/s, lowest current speed")
    speed_max: float = Field(0.25, ge=0.0, description="m/s, highest current speed")
    direction_min: float = Field(
        0.0,
        ge=0.0,
        le=TWO_PI,
        description="rad, lowest direction the water flows toward, clockwise from north",
    )
    direction_max: float = Field(
        TWO_PI,
        ge=0.0,
        le=TWO_PI,
        description=(
            "rad, highest direction the water flows toward, clockwise from north; "
            "min 0 and max 2π is the full circle, where the direction wraps freely"
        ),
    )
    speed_time_constant: float = Field(
        120.0, gt=0.0, description="s, correlation time of the speed (Gauss–Markov T)"
    )
    direction_time_constant: float = Field(
        300.0, gt=0.0, description="s, correlation time of the direction (Gauss–Markov T)"
    )
    speed_sigma: float = Field(
        0.0625,
        ge=0.0,
        description="m/s, stationary standard deviation of the speed before the bounds fold it",
    )
    direction_sigma: float = Field(
        0.5,
        ge=0.0,
        description="rad, stationary standard deviation of the direction before the bounds",
    )
    smoothing_time_constant: float = Field(
        5.0,
        ge=0.0,
        description=(
            "s, first-order lag on speed and direction; a Gauss-Markov path has no smooth "
            "rate, and the vehicle feels the current's rate through its added mass"
        ),
    )

    @model_validator(mode="after")
    def _check_bounds(self) -> "CurrentSettings":
        if self.speed_min > self.speed_max:
            raise ValueError(
                f"speed_min ({self.speed_min} m/s) must not exceed speed_max ({self.speed_max} m/s)"
            )
        if self.direction_min > self.direction_max:
            raise ValueError(
                f"direction_min ({self.direction_min} rad) must not exceed direction_max "
                f"({self.direction_max} rad); a range across north is not supported"
            )
        return self

    @property
    def full_circle(self) -> bool:
        """True when the direction bounds cover 360°, so the direction wraps instead."""
        return self.direction_max - self.direction_min >= TWO_PI - _FULL_CIRCLE_TOL


@jit
def reflect_into(x: float, lower: float, upper: float) -> float:
    """Fold x back into [lower, upper] as a path bouncing off two walls (unbounded if inf)."""
    if not (np.isfinite(lower) and np.isfinite(upper)):
        return x
    width = upper - lower
    if width <= 0.0:
        return lower
    y = (x - lower) % (2.0 * width)
    if y > width:
        y = 2.0 * width - y
    y = lower + y
    # rounding in the fold may step a hair outside; the walls are hard
    return min(max(y, lower), upper)


@jit
def gauss_markov_path(
    x0: float,
    mean: float,
    sigma: float,
    time_constant: float,
    lower: float,
    upper: float,
    dt: float,
    noise: np.ndarray,
) -> np.ndarray:
    """Exact first-order Gauss–Markov steps from x0, reflected at the bounds.

    Returns len(noise) + 1 values: x0 and the state after each step of dt, each step driven
    by one standard normal of ``noise``.
    """
    n = noise.shape[0]
    out = np.empty(n + 1)
    phi = np.exp(-dt / time_constant)
    q = sigma * np.sqrt(-np.expm1(-2.0 * dt / time_constant))
    x = x0
    out[0] = x
    for k in range(n):
        x = reflect_into(mean + phi * (x - mean) + q * noise[k], lower, upper)
        out[k + 1] = x
    return out


@jit
def lag(y0: float, path: np.ndarray, dt: float, time_constant: float) -> np.ndarray:
    """First-order lag of ``path`` (one value per step of dt) starting from y0.

    A convex combination of values inside the bounds stays inside them.
    """
    out = np.empty(path.shape[0])
    blend = 1.0 if time_constant <= 0.0 else -np.expm1(-dt / time_constant)
    y = y0
    out[0] = y
    for k in range(1, path.shape[0]):
        y += blend * (path[k] - y)
        out[k] = y
    return out


def _wrap(angle: float) -> float:
    """Angle in [0, 2π)."""
    a = angle % TWO_PI
    return 0.0 if a >= TWO_PI else a


def _circular_distance(a: float, b: float) -> float:
    d = abs(a - b) % TWO_PI
    return min(d, TWO_PI - d)


class CurrentProcess:
    """The seeded current of one run: call :meth:`sample` each tick, it continues its path."""

    def __init__(self, settings: CurrentSettings, rng: np.random.Generator) -> None:
        self._rng = rng
        self._settings = settings
        self._speed = float(rng.uniform(settings.speed_min, settings.speed_max))
        self._direction = float(rng.uniform(settings.direction_min, settings.direction_max))
        if settings.full_circle:
            self._direction = _wrap(self._direction)
        # on the full circle the direction wanders about where it started (uniform over runs)
        self._direction_mean = self._mean_direction(settings)
        # what the vehicle feels: the lagged speed and (unwrapped) direction
        self._felt_speed = self._speed
        self._felt_direction = self._direction

    @property
    def settings(self) -> CurrentSettings:
        return self._settings

    def _mean_direction(self, settings: CurrentSettings) -> float:
        if settings.full_circle:
            return self._direction
        return 0.5 * (settings.direction_min + settings.direction_max)

    def speed_direction(self) -> tuple[float, float]:
        """Speed (m/s) and direction (rad, toward, clockwise from north, wrapped) of the
        process now, before the smoothing lag that :meth:`sample` applies."""
        speed = self._speed if self._settings.enabled else 0.0
        return speed, _wrap(self._direction) if self._settings.full_circle else self._direction

    def update_settings(self, settings: CurrentSettings) -> None:
        """Use new bounds and time scales from now on; the state is moved inside the bounds.

        A direction outside new bounds goes to the nearer bound around the circle (355° into
        [0°, 30°] becomes 0°, not 30°).
        """
        was_full = self._settings.full_circle
        self._settings = settings
        self._speed = min(max(self._speed, settings.speed_min), settings.speed_max)
        direction = _wrap(self._direction)
        if not settings.full_circle:
            lo, hi = settings.direction_min, settings.direction_max
            if not lo <= direction <= hi:
                near_lo = _circular_distance(direction, lo) <= _circular_distance(direction, hi)
                direction = lo if near_lo else hi
            self._direction = direction
            self._direction_mean = self._mean_direction(settings)
        elif not was_full:
            self._direction = direction
            self._direction_mean = direction
        # The felt current keeps its state: the lag carries it to the new bounds in a few
        # time constants instead of jolting the vehicle through its added mass.

    def sample_polar(self, dt: float, n: int) -> np.ndarray:
        """(n, 2) speed (m/s) and direction (rad, wrapped) at t, t+dt, ..., then moves on.

        Row 0 is the state now; afterwards the state is the one n steps later. Disabled: zero
        speed, the state stands still and no random numbers are drawn.
        """
        if not dt >= 0.0 or not math.isfinite(dt):
            raise ValueError(f"dt must be a finite number of seconds >= 0, got {dt}")
        if n < 0:
            raise ValueError(f"n must be >= 0 samples, got {n}")
        s = self._settings
        out = np.zeros((n, 2))
        if not s.enabled:
            out[:, 1] = self.speed_direction()[1]
            return out
        noise = self._rng.standard_normal((n, 2))
        speed = gauss_markov_path(
            self._speed,
            0.5 * (s.speed_min + s.speed_max),
            s.speed_sigma,
            s.speed_time_constant,
            s.speed_min,
            s.speed_max,
            dt,
            np.ascontiguousarray(noise[:, 0]),
        )
        lo, hi = (-np.inf, np.inf) if s.full_circle else (s.direction_min, s.direction_max)
        direction = gauss_markov_path(
            self._direction,
            self._direction_mean,
            s.direction_sigma,
            s.direction_time_constant,
            lo,
            hi,
            dt,
            np.ascontiguousarray(noise[:, 1]),
        )
        self._speed = float(speed[n])
        self._direction = float(direction[n])
        tau = s.smoothing_time_constant
        felt_speed = lag(self._felt_speed, speed, dt, tau)
        # unwrap the direction about the felt one so the lag turns the short way round
        offset = TWO_PI * round((self._felt_direction - direction[0]) / TWO_PI)
        felt_direction = lag(self._felt_direction, direction + offset, dt, tau)
        self._felt_speed = float(felt_speed[n])
        self._felt_direction = float(felt_direction[n])
        speed, direction = felt_speed, felt_direction
        out[:, 0] = speed[:n]
        out[:, 1] = np.mod(direction[:n], TWO_PI) if s.full_circle else direction[:n]
        if s.full_circle:
            out[out[:, 1] >= TWO_PI, 1] = 0.0
        return out

    def sample(self, dt: float, n: int) -> np.ndarray:
        """(n, 3) NED current velocity [north, east, 0] (m/s) at t, t+dt, ..., then moves on."""
        polar = self.sample_polar(dt, n)
        vel = np.zeros((n, 3))
        vel[:, 0] = polar[:, 0] * np.cos(polar[:, 1])
        vel[:, 1] = polar[:, 0] * np.sin(polar[:, 1])
        return vel
