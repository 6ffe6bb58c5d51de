"""Faults as scenario data: what breaks, when, and how much; and what the run does with it.

A fault has a window: from ``start`` (s) or from the moment the vehicle first comes within
``start_distance`` (m) of the dock's entry, to ``end`` (s) or ``end_distance`` (m), or to the
end of the run. Its onset and its end are events of the run, with the time and the distance.

The kernels see a fault table (:func:`compile_faults`) and ask it, each step, what is wrong
now: :func:`fault_step` moves the windows on; the ``*_faults`` functions change a sensor's
message after it was measured, the command the fins and the propeller receive, the vehicle
model (thrust, drag), the water, the optics. Everything is a pure function of the table and
the run's state; the only randomness (the direction of a USBL outlier) is drawn when the table
is compiled, from a generator the caller seeds.

The navigation's side, :func:`notice`: each aiding sensor's last accepted update and its
innovation-gate rejections; a sensor silent (or rejected) for longer than the timeout is
``lost``, an event, and ``back`` when it is accepted again.
"""

import json
import math
from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.sensors import dvl as dvl_sensor
from uuvtwin.core.sensors import gps as gps_sensor
from uuvtwin.core.sensors import imu as imu_sensor
from uuvtwin.core.sensors import photodetector as photo_sensor
from uuvtwin.core.sensors import usbl as usbl_sensor
from uuvtwin.core.sensors.optics import OpticsParams
from uuvtwin.core.vehicle.dynamics import VehicleModel

FaultKind = Literal[
    "dvl_bottom_lock_loss",
    "dvl_beam_failure",
    "dvl_scale_factor",
    "usbl_dropout",
    "usbl_outlier",
    "turbidity",
    "camera_blinded",
    "photodetector_saturation",
    "gyro_bias_step",
    "accel_bias_step",
    "gps_denied",
    "rudder_stuck",
    "stern_plane_stuck",
    "rudder_slow",
    "stern_plane_slow",
    "thrust_loss",
    "added_drag",
    "current_gust",
    "current_shear",
    "dock_light",
]
KINDS: tuple[str, ...] = FaultKind.__args__  # type: ignore[attr-defined]
(
    DVL_BOTTOM_LOCK_LOSS,
    DVL_BEAM_FAILURE,
    DVL_SCALE_FACTOR,
    USBL_DROPOUT,
    USBL_OUTLIER,
    TURBIDITY,
    CAMERA_BLINDED,
    PHOTODETECTOR_SATURATION,
    GYRO_BIAS_STEP,
    ACCEL_BIAS_STEP,
    GPS_DENIED,
    RUDDER_STUCK,
    STERN_PLANE_STUCK,
    RUDDER_SLOW,
    STERN_PLANE_SLOW,
    THRUST_LOSS,
    ADDED_DRAG,
    CURRENT_GUST,
    CURRENT_SHEAR,
    DOCK_LIGHT,
) = range(len(KINDS))

VALUE: dict[str, tuple[float | None, float, float, str]] = {
    # kind: (default, lower, upper, what value means); a kind not listed takes no value
    "dvl_scale_factor": (None, -0.5, 0.5, "scale-factor error: velocities times (1 + value)"),
    "usbl_outlier": (20.0, 0.0, 1e4, "m, each fix displaced this far in a random direction"),
    "turbidity": (3.0, 1.0, 100.0, "the water's attenuation times this"),
    "rudder_stuck": (None, -math.pi / 2, math.pi / 2, "rad, held angle (null: where it was)"),
    "stern_plane_stuck": (None, -math.pi / 2, math.pi / 2, "rad, held angle (null: where it was)"),
    "rudder_slow": (5.0, 1.0, 1000.0, "the fin follows its command this many times slower"),
    "stern_plane_slow": (5.0, 1.0, 1000.0, "the fin follows its command this many times slower"),
    "thrust_loss": (0.5, 0.0, 1.0, "share of the propeller's thrust lost"),
    "added_drag": (1.0, 0.0, 100.0, "extra axial drag, as a share of the hull's"),
    "dock_light": (0.0, 0.0, 1.0, "the light's intensity times this (0: off)"),
}
VECTOR = {"gyro_bias_step": "rad/s", "accel_bias_step": "m/s^2"}
"""Kinds whose ``vector`` is required (body axes), with its unit."""
WATER = ("current_gust", "current_shear")
"""Kinds whose ``vector`` (NED, m/s) is added to the current."""

Vec3 = tuple[float, float, float]


class Fault(BaseModel):
    """One fault: its kind, its window (time or distance to the dock) and its size."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    kind: FaultKind
    start: float | None = Field(
        None, ge=0, description="s, onset (null: at start_distance, or from the run's start)"
    )
    end: float | None = Field(None, gt=0, description="s, end (null: end_distance or never)")
    start_distance: float | None = Field(
        None, gt=0, description="m, onset when the vehicle first comes this close to the dock"
    )
    end_distance: float | None = Field(
        None, ge=0, description="m, end when the vehicle first comes this close to the dock"
    )
    value: float | None = Field(None, description="the fault's size; its meaning by kind")
    vector: Vec3 | None = Field(
        None,
        description="bias step (body, rad/s or m/s^2) or added current (NED, m/s), by kind",
    )
    beams: tuple[int, ...] = Field(
        (1,), description="dvl_beam_failure: the failed beams, 1-4", max_length=4
    )
    depth: float | None = Field(
        None, description="m, current_shear: the layer's depth; the current changes below it"
    )
    ramp: float = Field(
        5.0, gt=0, description="s, current_gust and current_shear: the time or m the change takes"
    )

    @model_validator(mode="after")
    def _consistent(self) -> "Fault":
        name = self.kind
        if self.start is not None and self.start_distance is not None:
            raise ValueError(f"{name}: give start or start_distance, not both")
        if self.end is not None and self.end_distance is not None:
            raise ValueError(f"{name}: give end or end_distance, not both")
        if self.end is not None and self.end <= (self.start or 0.0):
            raise ValueError(f"{name}: end {self.end:g} s must be after start")
        if (
            self.end_distance is not None
            and self.start_distance is not None
            and self.end_distance >= self.start_distance
        ):
            raise ValueError(f"{name}: end_distance must be nearer the dock than start_distance")
        if name in VALUE:
            default, lo, hi, meaning = VALUE[name]
            value = self.value if self.value is not None else default
            if value is None and not name.endswith("_stuck"):
                raise ValueError(f"{name}: needs a value ({meaning})")
            if value is not None and not lo <= value <= hi:
                raise ValueError(f"{name}: value {value:g} outside [{lo:g}, {hi:g}] ({meaning})")
            self.value = value
        elif self.value is not None:
            raise ValueError(f"{name}: takes no value")
        if (name in VECTOR or name in WATER) and self.vector is None:
            unit = VECTOR.get(name, "m/s, NED")
            raise ValueError(f"{name}: needs a vector ({unit})")
        if name not in VECTOR and name not in WATER and self.vector is not None:
            raise ValueError(f"{name}: takes no vector")
        if name == "current_shear" and self.depth is None:
            raise ValueError("current_shear: needs the layer's depth (m)")
        if any(not 1 <= b <= dvl_sensor.N_BEAMS_MAX for b in self.beams):
            raise ValueError(f"{name}: beams are numbered 1 to {dvl_sensor.N_BEAMS_MAX}")
        return self

    @property
    def by_distance(self) -> bool:
        return self.start_distance is not None or self.end_distance is not None


# the fault table's columns
C_KIND, C_START, C_END, C_START_D, C_END_D, C_VALUE, C_VEC, C_BEAMS, C_DEPTH, C_RAMP = (
    0,
    1,
    2,
    3,
    4,
    5,
    6,
    9,
    13,
    14,
)
COLUMNS = 15
# a fault's state: phase (0 waiting, 1 on, 2 over), onset and end times, a held value
F_PHASE, F_ON, F_OFF, F_HELD = range(4)
STATE_SIZE = 4
OUTLIER_DIRECTIONS = 64
MAX_EVENTS = 64
"""Fault and navigation events a run keeps (onsets, ends, sensors lost and back)."""
# an event row: t (s), source (fault index; -1 - sensor for the navigation's), what, distance
E_T, E_SOURCE, E_WHAT, E_DISTANCE = range(4)
ON, OFF, LOST, BACK = 1.0, 0.0, 2.0, 3.0
EVENT_NAMES = {ON: "on", OFF: "off", LOST: "lost", BACK: "back"}
SENSORS = ("dvl", "usbl", "depth", "gps", "photodetector", "camera")
"""The aiding sensors whose health the navigation follows."""
S_DVL, S_USBL, S_DEPTH, S_GPS, S_PHOTODETECTOR, S_CAMERA = range(len(SENSORS))
# a sensor's health: last accepted (s), when it was first expected, rejections, lost (1/0)
H_ACCEPTED, H_EXPECTED, H_REJECTED, H_LOST = range(4)


class Faults(NamedTuple):
    """A run's faults as the kernels take them, and what happened to them."""

    table: np.ndarray
    """(F, COLUMNS) the faults, one a row."""
    state: np.ndarray
    """(F, STATE_SIZE)."""
    directions: np.ndarray
    """(F, OUTLIER_DIRECTIONS, 3) unit vectors for USBL outliers, drawn at compile time."""
    counters: np.ndarray
    """(3,) events written, USBL outliers made, the vehicle's distance to the dock now (m)."""
    events: np.ndarray
    """(MAX_EVENTS, 4) t, source, what, distance."""
    health: np.ndarray
    """(len(SENSORS), 4) each aiding sensor's health."""
    water: np.ndarray
    """(W + 1, 3) the current the faults add at each row of the flight's window of rows
    (step k at row k - k0; NED, m/s), for the trace."""
    timeout: float
    """s, how long an expected sensor may stay silent or rejected before it is lost."""


def compile_faults(
    faults: list[Fault], rng: np.random.Generator, n_steps: int, timeout: float
) -> Faults:
    """The kernel input for a flight whose window of rows holds ``n_steps`` + 1 steps."""
    table = np.full((len(faults), COLUMNS), np.nan)
    for i, f in enumerate(faults):
        row = table[i]
        row[C_KIND] = KINDS.index(f.kind)
        by_time = f.start_distance is None  # from start (s), or from the run's start
        row[C_START] = f.start if f.start is not None else (0.0 if by_time else math.nan)
        row[C_END] = f.end if f.end is not None else math.inf
        row[C_START_D] = f.start_distance if f.start_distance is not None else math.nan
        row[C_END_D] = f.end_distance if f.end_distance is not None else math.nan
        row[C_VALUE] = f.value if f.value is not None else math.nan
        row[C_VEC : C_VEC + 3] = f.vector if f.vector is not None else (0.0, 0.0, 0.0)
        row[C_BEAMS : C_BEAMS + 4] = [float(b in f.beams) for b in range(1, 5)]
        row[C_DEPTH] = f.depth if f.depth is not None else math.nan
        row[C_RAMP] = f.ramp
    directions = rng.standard_normal((len(faults), OUTLIER_DIRECTIONS, 3))
    directions /= np.linalg.norm(directions, axis=2, keepdims=True)
    state = np.zeros((len(faults), STATE_SIZE))
    state[:, F_ON] = state[:, F_OFF] = math.nan
    health = np.zeros((len(SENSORS), 4))
    health[:, H_ACCEPTED] = health[:, H_EXPECTED] = math.nan
    return Faults(
        table=table,
        state=state,
        directions=directions,
        counters=np.array([0.0, 0.0, math.inf]),
        events=np.zeros((MAX_EVENTS, 4)),
        health=health,
        water=np.zeros((n_steps + 1, 3)),
        timeout=timeout,
    )


@jit_inline
def _event(f: Faults, t: float, source: float, what: float, distance: float) -> None:
    i = int(f.counters[0])
    if i < MAX_EVENTS:
        f.events[i, E_T], f.events[i, E_SOURCE] = t, source
        f.events[i, E_WHAT], f.events[i, E_DISTANCE] = what, distance
        f.counters[0] = i + 1


@jit_inline
def fault_step(f: Faults, t: float, distance: float, x: np.ndarray) -> None:
    """Move every fault's window on to time t, the vehicle (state x) ``distance`` m from the
    dock (inf: no dock). An onset or an end is an event; a stuck fin holds its angle from its
    onset (or the fault's value)."""
    f.counters[2] = distance
    for i in range(f.table.shape[0]):
        row, s = f.table[i], f.state[i]
        if s[F_PHASE] == 0.0:
            due = t >= row[C_START] if math.isnan(row[C_START_D]) else distance <= row[C_START_D]
            if due:
                s[F_PHASE], s[F_ON] = 1.0, t
                kind = int(row[C_KIND])
                if kind in (RUDDER_STUCK, STERN_PLANE_STUCK):
                    angle = x[14] if kind == RUDDER_STUCK else x[13]
                    s[F_HELD] = angle if math.isnan(row[C_VALUE]) else row[C_VALUE]
                _event(f, t, i, ON, distance)
        if s[F_PHASE] == 1.0:
            over = t >= row[C_END] if math.isnan(row[C_END_D]) else distance <= row[C_END_D]
            if over:
                s[F_PHASE], s[F_OFF] = 2.0, t
                _event(f, t, i, OFF, distance)


@jit_inline
def _on(f: Faults, i: int, kind: int) -> bool:
    return int(f.table[i, C_KIND]) == kind and f.state[i, F_PHASE] == 1.0


@jit
def any_on(f: Faults, kind: int) -> bool:
    for i in range(f.table.shape[0]):  # noqa: SIM110 (numba compiles no generator)
        if _on(f, i, kind):
            return True
    return False


@jit_inline
def command_faults(f: Faults, x: np.ndarray, u_cmd: np.ndarray) -> None:
    """The command as the actuators receive it: a stuck fin commanded to its held angle
    (its first-order servo then stays there), a slow one to the point that makes it move
    ``value`` times slower towards its command."""
    for i in range(f.table.shape[0]):
        if f.state[i, F_PHASE] != 1.0:
            continue
        kind = int(f.table[i, C_KIND])
        if kind == RUDDER_STUCK:
            u_cmd[2] = f.state[i, F_HELD]
        elif kind == STERN_PLANE_STUCK:
            u_cmd[1] = f.state[i, F_HELD]
        elif kind == RUDDER_SLOW:
            u_cmd[2] = x[14] + (u_cmd[2] - x[14]) / f.table[i, C_VALUE]
        elif kind == STERN_PLANE_SLOW:
            u_cmd[1] = x[13] + (u_cmd[1] - x[13]) / f.table[i, C_VALUE]


@jit_inline
def vehicle_faults(f: Faults, m: VehicleModel) -> VehicleModel:
    """The vehicle as it flies now: m itself, or m with its thrust coefficient and axial
    drag changed by the faults on."""
    thrust, drag = 1.0, 1.0
    for i in range(f.table.shape[0]):
        if _on(f, i, THRUST_LOSS):
            thrust *= 1.0 - f.table[i, C_VALUE]
        elif _on(f, i, ADDED_DRAG):
            drag += f.table[i, C_VALUE]
    if thrust == 1.0 and drag == 1.0:
        return m
    return VehicleModel(
        M_RB=m.M_RB,
        M_A=m.M_A,
        M_inv=m.M_inv,
        W=m.W,
        B=m.B,
        r_g=m.r_g,
        stations=m.stations,
        reach=m.reach,
        Xuu=m.Xuu * drag,
        Yvv=m.Yvv,
        Yrr=m.Yrr,
        Zww=m.Zww,
        Zqq=m.Zqq,
        Kpp=m.Kpp,
        Mww=m.Mww,
        Mqq=m.Mqq,
        Nvv=m.Nvv,
        Nrr=m.Nrr,
        Yuv=m.Yuv,
        Yur=m.Yur,
        Zuw=m.Zuw,
        Zuq=m.Zuq,
        Muw=m.Muw,
        Muq=m.Muq,
        Nuv=m.Nuv,
        Nur=m.Nur,
        Yuudr=m.Yuudr,
        Zuuds=m.Zuuds,
        Muuds=m.Muuds,
        Nuudr=m.Nuudr,
        kT=m.kT * thrust,
        kQ=m.kQ,
        n_min=m.n_min,
        n_max=m.n_max,
        fin_max=m.fin_max,
        T_prop=m.T_prop,
        T_fin=m.T_fin,
    )


@jit_inline
def water_faults(f: Faults, t: float, depth: float) -> tuple[float, float, float]:
    """The current the faults add at time t and depth (NED, m/s): a gust ramped in over
    ``ramp`` s from its onset and out over ``ramp`` s from its end; a shear layer's extra
    current below its depth, over a transition ``ramp`` m thick."""
    n, e, d = 0.0, 0.0, 0.0
    for i in range(f.table.shape[0]):
        row, s = f.table[i], f.state[i]
        kind = int(row[C_KIND])
        if (kind != CURRENT_GUST and kind != CURRENT_SHEAR) or s[F_PHASE] == 0.0:
            continue
        ramp = row[C_RAMP]
        if kind == CURRENT_GUST:
            share = min(1.0, (t - s[F_ON]) / ramp)
            if s[F_PHASE] == 2.0:
                share = min(share, max(0.0, 1.0 - (t - s[F_OFF]) / ramp))
        else:
            if s[F_PHASE] == 2.0:
                continue
            share = 0.5 * (1.0 + math.tanh(2.0 * (depth - row[C_DEPTH]) / ramp))
        n += share * row[C_VEC]
        e += share * row[C_VEC + 1]
        d += share * row[C_VEC + 2]
    return n, e, d


@jit
def imu_faults(f: Faults, msg: np.ndarray) -> None:
    """Bias steps added to the IMU's message (body axes)."""
    for i in range(f.table.shape[0]):
        row = f.table[i]
        if _on(f, i, GYRO_BIAS_STEP):
            for j in range(3):
                msg[imu_sensor.OMEGA_X + j] += row[C_VEC + j]
        elif _on(f, i, ACCEL_BIAS_STEP):
            for j in range(3):
                msg[imu_sensor.F_X + j] += row[C_VEC + j]


@jit
def dvl_faults(f: Faults, msg: np.ndarray, params: dvl_sensor.DvlParams) -> None:
    """A ping as the faulty DVL reports it: no bottom lock (every beam out of its gate),
    failed beams taken out of the solution, velocities off by a scale factor."""
    for i in range(f.table.shape[0]):
        row = f.table[i]
        if _on(f, i, DVL_BOTTOM_LOCK_LOSS):
            dvl_sensor.drop_beams(msg, params, np.ones(dvl_sensor.N_BEAMS_MAX))
        elif _on(f, i, DVL_BEAM_FAILURE):
            dvl_sensor.drop_beams(msg, params, row[C_BEAMS : C_BEAMS + dvl_sensor.N_BEAMS_MAX])
    for i in range(f.table.shape[0]):
        if _on(f, i, DVL_SCALE_FACTOR):
            scale = 1.0 + f.table[i, C_VALUE]
            for j in range(3):
                msg[dvl_sensor.VX + j] *= scale
            for j in range(dvl_sensor.N_BEAMS_MAX):
                msg[dvl_sensor.BEAM_VELOCITY_1 + j] *= scale
            msg[dvl_sensor.ERROR_VELOCITY] *= scale


@jit
def usbl_faults(f: Faults, msg: np.ndarray) -> None:
    """A fix lost (dropout) or displaced by the fault's value in a direction drawn for it."""
    for i in range(f.table.shape[0]):
        if _on(f, i, USBL_DROPOUT):
            msg[usbl_sensor.VALID] = 0.0
        elif _on(f, i, USBL_OUTLIER) and msg[usbl_sensor.VALID]:
            j = int(f.counters[1]) % OUTLIER_DIRECTIONS
            f.counters[1] += 1
            for a in range(3):
                shift = f.table[i, C_VALUE] * f.directions[i, j, a]
                msg[usbl_sensor.N + a] += shift
                msg[usbl_sensor.X + a] = math.nan  # the dock-frame solution no longer holds
            msg[usbl_sensor.OUTLIER] = 1.0


@jit
def gps_faults(f: Faults, msg: np.ndarray) -> None:
    """No fix while GPS is denied."""
    if any_on(f, GPS_DENIED):
        msg[gps_sensor.VALID] = 0.0
        for j in (gps_sensor.LAT, gps_sensor.LON, gps_sensor.H, gps_sensor.SIGMA_H):
            msg[j] = math.nan


@jit
def photodetector_faults(f: Faults, msg: np.ndarray) -> None:
    """A saturated detector: every quadrant at full scale, so its offsets and bearings read
    zero and it still reports a light (the device cannot tell); the innovation gate is what
    can."""
    if not any_on(f, PHOTODETECTOR_SATURATION):
        return
    full = max(
        msg[photo_sensor.CURRENT_A],
        msg[photo_sensor.CURRENT_B],
        msg[photo_sensor.CURRENT_C],
        msg[photo_sensor.CURRENT_D],
        1e-6,  # A: at least the amplifier's full scale
    )
    for j in range(4):
        msg[photo_sensor.CURRENT_A + j] = full
    msg[photo_sensor.SUM] = 4.0 * full
    msg[photo_sensor.DX] = msg[photo_sensor.DY] = 0.0
    msg[photo_sensor.BEARING_H] = msg[photo_sensor.BEARING_V] = 0.0
    msg[photo_sensor.VALID] = 1.0


@jit
def optics_faults(f: Faults, optics: OpticsParams) -> OpticsParams:
    """The water and the dock light as they are now: optics itself, or with the attenuation
    raised (turbidity) and the light dimmed."""
    attenuation, intensity = 1.0, 1.0
    for i in range(f.table.shape[0]):
        if _on(f, i, TURBIDITY):
            attenuation *= f.table[i, C_VALUE]
        elif _on(f, i, DOCK_LIGHT):
            intensity *= f.table[i, C_VALUE]
    if attenuation == 1.0 and intensity == 1.0:
        return optics
    return OpticsParams(
        attenuation=optics.attenuation * attenuation,
        diffuse_attenuation=optics.diffuse_attenuation * attenuation,
        surface_irradiance=optics.surface_irradiance,
        backscatter_ratio=optics.backscatter_ratio,
        blur_rate=optics.blur_rate * attenuation,
        glow_fraction=optics.glow_fraction,
        glow_width=optics.glow_width,
        intensity=optics.intensity * intensity,
        cos_half_angle=optics.cos_half_angle,
        cos_inner_angle=optics.cos_inner_angle,
        half_angle=optics.half_angle,
        edge_width=optics.edge_width,
        wavelength=optics.wavelength,
        source_diameter=optics.source_diameter,
    )


def camera_faults(f: Faults, image: np.ndarray) -> np.ndarray:
    """A blinded camera sees white: no light stands out of the frame."""
    if any_on(f, CAMERA_BLINDED):
        return np.full_like(image, 255)
    return image


@jit
def notice(f: Faults, sensor: int, t: float, expected: bool, nis: float) -> None:
    """The navigation's view of an aiding sensor at time t: ``expected`` whether it should
    deliver now (the mode uses it, the vehicle is where it works), ``nis`` the update's
    normalised innovation (NaN: no update; negative: rejected by the gate). Silent or
    rejected for longer than the timeout while expected: lost; accepted again: back."""
    h = f.health[sensor]
    if not expected:
        h[H_EXPECTED] = math.nan
        return
    if math.isnan(h[H_EXPECTED]):
        h[H_EXPECTED] = t
    if not math.isnan(nis):
        if nis >= 0.0:
            h[H_ACCEPTED] = t
            if h[H_LOST] == 1.0:
                h[H_LOST] = 0.0
                _event(f, t, -1.0 - sensor, BACK, f.counters[2])
        else:
            h[H_REJECTED] += 1.0
    since = h[H_EXPECTED] if math.isnan(h[H_ACCEPTED]) else max(h[H_ACCEPTED], h[H_EXPECTED])
    if h[H_LOST] == 0.0 and t - since > f.timeout:
        h[H_LOST] = 1.0
        _event(f, t, -1.0 - sensor, LOST, f.counters[2])


def fault_events(f: Faults) -> list[dict[str, object]]:
    """The run's fault and navigation events, in time order, for its summary."""
    out: list[dict[str, object]] = []
    for t, source, what, distance in f.events[: int(f.counters[0])]:
        event: dict[str, object] = {
            "t_s": float(t),
            "event": EVENT_NAMES[float(what)],
            "distance_m": float(distance) if math.isfinite(distance) else None,
        }
        if source >= 0:
            event.update(fault=int(source), kind=KINDS[int(f.table[int(source), C_KIND])])
        else:
            event["sensor"] = SENSORS[int(-1 - source)]
        out.append(event)
    return out


def active_mask(events: list[dict[str, object]], fault: int, t: np.ndarray) -> np.ndarray:
    """Where in time t (s) fault number ``fault`` was on, from the run's events."""
    on = np.zeros(t.shape, dtype=bool)
    start = None
    for e in events:
        if e.get("fault") != fault:
            continue
        if e["event"] == "on":
            start = float(e["t_s"])  # type: ignore[arg-type]
        elif start is not None:
            on |= (t >= start) & (t < float(e["t_s"]))  # type: ignore[arg-type]
            start = None
    if start is not None:
        on |= t >= start
    return on


def parse_fault(spec: str) -> Fault:
    """``--fault`` text: a JSON object, or ``KIND[,key=value...]`` with JSON values
    (``rudder_stuck,start=300,value=0.1``, ``gyro_bias_step,start=60,vector=[0.001,0,0]``)."""
    text = spec.strip()
    if text.startswith("{"):
        return Fault.model_validate_json(text)
    kind, *rest = _split(text)
    data: dict[str, object] = {"kind": kind}
    for item in rest:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--fault {spec!r}: expected key=value, got {item!r}")
        try:
            data[key.strip()] = json.loads(raw)
        except json.JSONDecodeError:
            data[key.strip()] = raw
    return Fault.model_validate(data)


def _split(text: str) -> list[str]:
    """Split at the commas outside brackets."""
    parts, depth, current = [], 0, ""
    for ch in text:
        depth += (ch in "[{") - (ch in "]}")
        if ch == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += ch
    parts.append(current)
    return parts
