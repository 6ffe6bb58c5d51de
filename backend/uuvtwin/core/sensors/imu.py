"""Strapdown IMU: three gyros and three accelerometers on the vehicle's body axes.

The simulation moves the vehicle in the session's local NED frame T, a flat frame fixed at
the origin and turning with the earth. A real IMU senses motion relative to *inertial*
space: the gyros see the earth's rotation (15°/h) on top of the vehicle's turn rate, the
accelerometers see specific force (acceleration minus gravitation), including the
Coriolis part of moving over a rotating earth. :func:`imu_truth` gives exactly those ideal
readings at one instant, written in T (an earth-fixed frame, so only the earth's rate
appears):

    ω_ib^b = ω_Tb^b + C_bT ω_ie^T
    f^b    = C_bT (a^T + 2 ω_ie^T × v^T − g^T)

where g^T is normal gravity (gravitation + centrifugal) along the ellipsoid normal *at the
vehicle*, which 1 km from the origin leans 1.6e-4 rad from T's down axis. This equals the
local-level form f = C_bn(a_n + (2ω_ie + ω_en) × v_n − g_n), since a_n + ω_en × v_n = C_nT a^T.

A strapdown IMU reports not instants but increments: the angle Δθ and velocity Δv gathered
over each sample interval. The message therefore holds the interval's *means* (Δθ/dt,
Δv/dt, over the dt ending at t), which :func:`imu_interval_truth` forms from the states at
both ends, and which the INS (:mod:`uuvtwin.core.sensors.ins`) integrates: a perfect IMU fed
to it reproduces the true path on the ellipsoid (tests/test_ins.py).

The sensor sits at the body origin (the centre of buoyancy), aligned with the body axes.

:func:`imu_measure` adds what a navigation-grade unit adds: white rate and acceleration
noise (angle and velocity random walk) and biases that wander as first-order Gauss–Markov
processes from a random turn-on value. The bias state lives in a (6,) array that the caller
keeps: [gyro x, y, z (rad/s), accelerometer x, y, z (m/s²)].
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.geodesy import OMEGA_IE, Origin, gravity, ned_to_geodetic
from uuvtwin.core.vec3 import Mat3, Vec3, cross, minus, mtv, mv, over, plus, times, vec
from uuvtwin.core.vehicle.dynamics import rotation_rows

FIELDS: tuple[str, ...] = ("t", "valid", "omega_x", "omega_y", "omega_z", "f_x", "f_y", "f_z")
"""IMU message: t (s, the end of the sample interval), valid, the interval's mean angular
rate ω_ib^b (rad/s, FRD body axes) and mean specific force f^b (m/s²)."""
T, VALID, OMEGA_X, OMEGA_Y, OMEGA_Z, F_X, F_Y, F_Z = range(len(FIELDS))
SIZE = len(FIELDS)
OMEGA = slice(OMEGA_X, OMEGA_Z + 1)
SPECIFIC_FORCE = slice(F_X, F_Z + 1)

G0 = 9.80665
"""m/s², standard gravity: the g of datasheets' µg."""
_DEG_PER_ROOT_HOUR = math.radians(1.0) / 60.0  # 1 deg/√h in rad/√s
_DEG_PER_HOUR = math.radians(1.0) / 3600.0  # 1 deg/h in rad/s
_MPS_PER_ROOT_HOUR = 1.0 / 60.0  # 1 m/s/√h in m/s/√s
_MICRO_G = 1e-6 * G0


class ImuSettings(BaseModel):
    """Error model of the IMU. Defaults: a navigation-grade (ring-laser gyro) unit of the
    Honeywell HG9900 class, whose datasheet gives gyro bias stability 0.003 °/h, angle random
    walk 0.002 °/√h and accelerometer bias 25 µg; the accelerometer's velocity random walk
    (0.01 m/s/√h ≈ 17 µg/√Hz) and the Gauss–Markov correlation times (1 h) are assumed,
    within Groves (2013, Principles of GNSS, Inertial, and Multisensor Integrated Navigation
    Systems, 2nd ed., Sec. 4.4) ranges for navigation grade."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    enabled: bool = Field(True, description="whether the IMU produces messages at all")
    rate: float = Field(
        50.0,
        gt=0.0,
        le=1000.0,
        description="Hz, output rate; the default is every simulation step (dt = 0.02 s)",
    )
    gyro_arw: float = Field(
        0.002 * _DEG_PER_ROOT_HOUR,
        ge=0.0,
        description="rad/√s, gyro angle random walk (0.002 °/√h, HG9900 class)",
    )
    gyro_bias_instability: float = Field(
        0.003 * _DEG_PER_HOUR,
        ge=0.0,
        description=(
            "rad/s, stationary standard deviation of the Gauss–Markov gyro bias "
            "(0.003 °/h, HG9900 class)"
        ),
    )
    gyro_bias_time_constant: float = Field(
        3600.0, gt=0.0, description="s, correlation time of the gyro bias (assumed 1 h)"
    )
    gyro_bias_initial: float = Field(
        0.003 * _DEG_PER_HOUR,
        ge=0.0,
        description=(
            "rad/s, standard deviation of the turn-on gyro bias draw "
            "(run-to-run repeatability; as the stability, HG9900 class)"
        ),
    )
    accel_vrw: float = Field(
        0.01 * _MPS_PER_ROOT_HOUR,
        ge=0.0,
        description="m/s/√s, accelerometer velocity random walk (0.01 m/s/√h ≈ 17 µg/√Hz)",
    )
    accel_bias_instability: float = Field(
        25.0 * _MICRO_G,
        ge=0.0,
        description=(
            "m/s², stationary standard deviation of the Gauss–Markov accelerometer bias "
            "(25 µg, HG9900 class)"
        ),
    )
    accel_bias_time_constant: float = Field(
        3600.0, gt=0.0, description="s, correlation time of the accelerometer bias (assumed 1 h)"
    )
    accel_bias_initial: float = Field(
        25.0 * _MICRO_G,
        ge=0.0,
        description="m/s², standard deviation of the turn-on accelerometer bias draw (25 µg)",
    )


class ImuParams(NamedTuple):
    """What :func:`imu_measure` needs, per sample interval dt."""

    dt: float
    """s, sample interval, 1/rate."""
    gyro_white: float
    """rad/s, standard deviation of one sample's rate noise, ARW/√dt."""
    gyro_phi: float
    """exp(−dt/T) of the gyro bias."""
    gyro_drive: float
    """rad/s, standard deviation of the gyro bias's step, σ√(1−φ²)."""
    gyro_initial: float
    accel_white: float
    accel_phi: float
    accel_drive: float
    accel_initial: float


def compile_imu(settings: ImuSettings) -> ImuParams:
    """Turn the settings into the kernel's per-sample numbers."""
    dt = 1.0 / settings.rate
    phi_g = math.exp(-dt / settings.gyro_bias_time_constant)
    phi_a = math.exp(-dt / settings.accel_bias_time_constant)
    return ImuParams(
        dt=dt,
        gyro_white=settings.gyro_arw / math.sqrt(dt),
        gyro_phi=phi_g,
        gyro_drive=settings.gyro_bias_instability * math.sqrt(1.0 - phi_g * phi_g),
        gyro_initial=settings.gyro_bias_initial,
        accel_white=settings.accel_vrw / math.sqrt(dt),
        accel_phi=phi_a,
        accel_drive=settings.accel_bias_instability * math.sqrt(1.0 - phi_a * phi_a),
        accel_initial=settings.accel_bias_initial,
    )


@jit_inline
def _down_in_tangent(origin: Origin, lat: float, lon: float) -> Vec3:
    """The ellipsoid's down at (lat, lon) in the origin's NED frame T: C_eT^T C_en[:, 2]
    with both of :func:`ned_to_ecef_rotation`'s matrices written out (no arrays)."""
    sl, cl = math.sin(lat), math.cos(lat)
    so, co = math.sin(lon), math.cos(lon)
    down_e = (-cl * co, -cl * so, -sl)
    sl, cl = math.sin(origin.lat), math.cos(origin.lat)
    so, co = math.sin(origin.lon), math.cos(origin.lon)
    return mtv(((-sl * co, -so, -cl * co), (-sl * so, co, -cl * so), (cl, 0.0, -sl)), down_e)


class _Instant(NamedTuple):
    w_ib: Vec3
    """rad/s, ω_ib^b."""
    f: Vec3
    """m/s², f^b."""
    w_dot: Vec3
    """rad/s², dω_ib^b/dt."""
    w_Tb: Vec3
    """rad/s, the body's rate relative to T (ν's p, q, r)."""
    C_Tb: Mat3
    a_T: Vec3
    """m/s², acceleration relative to the earth, in T."""
    w_ie_T: Vec3


@jit_inline
def _instant(origin: Origin, eta: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray) -> _Instant:
    lat, lon, h = ned_to_geodetic(origin, eta[0], eta[1], eta[2])
    C_Tb = rotation_rows(eta[3], eta[4], eta[5])
    v_b = vec(nu)
    w_b = vec(nu, 3)
    v_T = mv(C_Tb, v_b)
    a_T = mv(C_Tb, plus(vec(nu_dot), cross(w_b, v_b)))
    w_ie_T = (OMEGA_IE * math.cos(origin.lat), 0.0, -OMEGA_IE * math.sin(origin.lat))
    down_T = _down_in_tangent(origin, lat, lon)
    f_T = minus(plus(a_T, times(2.0, cross(w_ie_T, v_T))), times(gravity(lat, h), down_T))
    w_ie_b = mtv(C_Tb, w_ie_T)
    # the earth's rate is fixed in T, so in the body it turns against the body's rate
    w_dot = minus(vec(nu_dot, 3), cross(w_b, w_ie_b))
    return _Instant(plus(w_b, w_ie_b), mtv(C_Tb, f_T), w_dot, w_b, C_Tb, a_T, w_ie_T)


@jit
def imu_truth(origin: Origin, eta: np.ndarray, nu: np.ndarray, nu_dot: np.ndarray) -> np.ndarray:
    """Ideal (6,) [ω_ib^b (rad/s), f^b (m/s²)] at one instant of a vehicle moving in the
    origin's NED frame.

    eta = [x, y, z, φ, θ, ψ] and nu = [u, v, w, p, q, r] as in the simulation (relative to
    the origin's NED frame T), nu_dot = dν/dt of the body-frame components.
    """
    s = _instant(origin, eta, nu, nu_dot)
    out = np.empty(6)
    out[0], out[1], out[2] = s.w_ib
    out[3], out[4], out[5] = s.f
    return out


@jit
def imu_interval_truth(
    origin: Origin,
    eta0: np.ndarray,
    nu0: np.ndarray,
    nu_dot0: np.ndarray,
    eta1: np.ndarray,
    nu1: np.ndarray,
    nu_dot1: np.ndarray,
    dt: float,
) -> np.ndarray:
    """Ideal (6,) [mean ω_ib^b (rad/s), mean f^b (m/s²)] over an interval of dt (s) between
    two states, as a strapdown IMU reports them (angle and velocity increments / dt).

    Each is the cubic Hermite mean ½(x₀+x₁) + dt/12·(ẋ₀−ẋ₁) of the two instants. The
    trapezoid alone would leave a permanent tilt of dt²/12·ω̇(t₀) from the rate's slope at
    the start (3e-5 rad for the 1 rad/s² that waves give a vehicle at the surface: 15 m of
    drift in 300 s, as much as the accelerometer bias), and in the turning body frame its
    error rectifies: a vehicle rolling at p sees a vertical error dt²/12·g·p̄², 6e-5 m/s²
    for 0.2 rad of roll at 0.5 Hz. The slope of f^b is −ω_Tb × f^b plus the jerk turned
    into the body; the jerk, which the states do not hold, is the interval's mean.

    nu_dot0 and nu_dot1 are dν/dt at the interval's ends *as seen from inside it*: where
    the forcing jumps at a sample (the loop's water acceleration is constant between wave
    samples, and the added mass turns its jump into one of ν̇), take the one-sided
    derivatives, e.g. the dynamics' state_derivative at both ends with this interval's
    water rate. Shared central differences at samples where ν̇ is smooth are as good (their
    errors cancel between neighbouring intervals); across a jump they leave 1e-5 rad of tilt.
    """
    s0 = _instant(origin, eta0, nu0, nu_dot0)
    s1 = _instant(origin, eta1, nu1, nu_dot1)
    jerk = over(minus(s1.a_T, s0.a_T), dt)
    fd0 = minus(
        mtv(s0.C_Tb, plus(jerk, times(2.0, cross(s0.w_ie_T, s0.a_T)))),
        cross(s0.w_Tb, s0.f),
    )
    fd1 = minus(
        mtv(s1.C_Tb, plus(jerk, times(2.0, cross(s1.w_ie_T, s1.a_T)))),
        cross(s1.w_Tb, s1.f),
    )
    k = dt / 12.0
    out = np.empty(6)
    out[0], out[1], out[2] = plus(
        times(0.5, plus(s0.w_ib, s1.w_ib)), times(k, minus(s0.w_dot, s1.w_dot))
    )
    out[3], out[4], out[5] = plus(times(0.5, plus(s0.f, s1.f)), times(k, minus(fd0, fd1)))
    return out


@jit
def imu_bias_init(params: ImuParams, rng: np.random.Generator) -> np.ndarray:
    """The turn-on (6,) bias state [gyro (rad/s), accelerometer (m/s²)]; draws 6 normals."""
    bias = np.empty(6)
    for i in range(3):
        bias[i] = params.gyro_initial * rng.standard_normal()
    for i in range(3, 6):
        bias[i] = params.accel_initial * rng.standard_normal()
    return bias


@jit
def imu_measure(
    t: float,
    truth: np.ndarray,
    params: ImuParams,
    bias: np.ndarray,
    rng: np.random.Generator,
    out: np.ndarray,
) -> None:
    """One sample into out (FIELDS): truth + bias + white noise, then step the bias.

    truth is :func:`imu_interval_truth`'s (6,) for the interval ending at t; bias is
    updated in place by one exact Gauss–Markov step of dt. Draws 12 standard normals: 6
    for the white noise (gyro x, y, z, accel x, y, z), then 6 for the bias steps in the
    same order.
    """
    out[T] = t
    out[VALID] = 1.0
    for i in range(3):
        out[OMEGA_X + i] = truth[i] + bias[i] + params.gyro_white * rng.standard_normal()
    for i in range(3):
        out[F_X + i] = truth[3 + i] + bias[3 + i] + params.accel_white * rng.standard_normal()
    for i in range(3):
        bias[i] = params.gyro_phi * bias[i] + params.gyro_drive * rng.standard_normal()
    for i in range(3, 6):
        bias[i] = params.accel_phi * bias[i] + params.accel_drive * rng.standard_normal()
