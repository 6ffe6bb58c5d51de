"""Error-state Kalman filter around the strapdown INS.

The INS (:mod:`uuvtwin.core.sensors.ins`) carries the nominal state on the ellipsoid and
integrates the bias-corrected IMU; the filter estimates its small errors

    dx = [dp (NED, m), dv (NED, m/s), phi (attitude, rad), db_g (rad/s), db_a (m/s^2)]

with the truth C_nb = (I + [phi x]) C_nb_est, fuses each aiding measurement as it comes,
injects the estimate into the INS and resets dx to zero. The error dynamics are the usual
short-term ones (Groves 2013, Sec. 14.2): dp' = dv, dv' = -[f_n x] phi - C_nb db_a,
phi' = -C_nb db_g, biases first-order Gauss-Markov; the earth-rate couplings are left out,
as they act over hours, not the minutes of a docking.
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.borrowed import stack_array
from uuvtwin.core.geodesy import Origin, radii
from uuvtwin.core.navigation.kalman import propagate, update
from uuvtwin.core.sensors.imu import ImuSettings
from uuvtwin.core.sensors.ins import (
    LAT,
    LON,
    H,
    _dcm_rows,
    _qmul,
    _qrot,
    ins_ned,
    ins_step,
)
from uuvtwin.core.vec3 import mv, vec

N = 15
P_, V_, PHI, BG, BA = 0, 3, 6, 9, 12
_N3 = 3 * N
"""A three-row Jacobian's size (the stack's scratch sizes are constants)."""
CHI2_GATE_1, CHI2_GATE_3 = 10.8, 16.3  # 99.9 % of chi-square with 1 and 3 degrees of freedom


class FilterSettings(BaseModel):
    """Initial uncertainty and the measurement noise the filter assumes (1 sigma)."""

    model_config = ConfigDict(extra="forbid")

    initial_position: float = Field(2.0, gt=0, description="m, at start (a GPS fix)")
    initial_velocity: float = Field(0.1, gt=0, description="m/s")
    initial_attitude: float = Field(
        math.radians(0.2), gt=0, description="rad (roll, pitch); heading as well"
    )
    depth_noise: float = Field(0.05, gt=0, description="m, pressure depth")
    dvl_noise: float = Field(0.01, gt=0, description="m/s, per DVL velocity component")
    gps_noise: float = Field(2.0, gt=0, description="m, horizontal; vertical twice that")
    usbl_noise: float = Field(0.005, gt=0, description="share of the slant range, per axis")
    usbl_noise_floor: float = Field(0.2, gt=0, description="m, per axis")


class NavFilter(NamedTuple):
    origin: Origin
    gyro_psd: float
    accel_psd: float
    gyro_bias_psd: float
    accel_bias_psd: float
    gyro_tau: float
    accel_tau: float
    depth_var: float
    dvl_var: float
    gps_var: float
    usbl_share: float
    usbl_floor: float


def nav_filter(settings: FilterSettings, imu: ImuSettings, origin: Origin) -> NavFilter:
    return NavFilter(
        origin=origin,
        gyro_psd=imu.gyro_arw**2,
        accel_psd=imu.accel_vrw**2,
        gyro_bias_psd=2.0 * imu.gyro_bias_instability**2 / imu.gyro_bias_time_constant,
        accel_bias_psd=2.0 * imu.accel_bias_instability**2 / imu.accel_bias_time_constant,
        gyro_tau=imu.gyro_bias_time_constant,
        accel_tau=imu.accel_bias_time_constant,
        depth_var=settings.depth_noise**2,
        dvl_var=settings.dvl_noise**2,
        gps_var=settings.gps_noise**2,
        usbl_share=settings.usbl_noise,
        usbl_floor=settings.usbl_noise_floor,
    )


def initial_covariance(settings: FilterSettings, imu: ImuSettings) -> np.ndarray:
    sig = np.concatenate(
        [
            np.full(3, settings.initial_position),
            np.full(3, settings.initial_velocity),
            np.full(3, settings.initial_attitude),
            np.full(3, max(imu.gyro_bias_initial, 1e-9)),
            np.full(3, max(imu.accel_bias_initial, 1e-9)),
        ]
    )
    return np.diag(sig**2)


class Workspace(NamedTuple):
    Phi: np.ndarray
    Qd: np.ndarray
    scratch: np.ndarray
    dx: np.ndarray


def new_workspace() -> Workspace:
    return Workspace(np.zeros((N, N)), np.zeros((N, N)), np.zeros((N, N)), np.zeros(N))


@jit
def predict(
    nf: NavFilter,
    ins: np.ndarray,
    bias: np.ndarray,
    P: np.ndarray,
    omega: np.ndarray,
    force: np.ndarray,
    dt: float,
    w: Workspace,
) -> None:
    """Integrate one IMU sample (mean rate, mean specific force over dt) with the biases
    taken out, and grow the covariance."""
    # nothing allocated in the step's kernels: tuples and scratch on the stack
    C = _dcm_rows((ins[6], ins[7], ins[8], ins[9]))
    w_b = stack_array(3, np.float64)
    f_b = stack_array(3, np.float64)
    for i in range(3):
        w_b[i] = omega[i] - bias[i]
        f_b[i] = force[i] - bias[3 + i]
    ins_step(ins, w_b, f_b, dt)
    f_n = mv(C, vec(f_b))  # not BLAS: its dispatch costs more than 9 products
    Phi, Qd = w.Phi, w.Qd
    Phi[:, :] = 0.0
    Qd[:, :] = 0.0
    for i in range(N):
        Phi[i, i] = 1.0
    for i in range(3):
        Phi[P_ + i, V_ + i] = dt
        for j in range(3):
            Phi[V_ + i, BA + j] = -C[i][j] * dt
            Phi[PHI + i, BG + j] = -C[i][j] * dt
        Phi[BG + i, BG + i] = 1.0 - dt / nf.gyro_tau
        Phi[BA + i, BA + i] = 1.0 - dt / nf.accel_tau
        Qd[V_ + i, V_ + i] = nf.accel_psd * dt
        Qd[PHI + i, PHI + i] = nf.gyro_psd * dt
        Qd[BG + i, BG + i] = nf.gyro_bias_psd * dt
        Qd[BA + i, BA + i] = nf.accel_bias_psd * dt
    # dv' = -[f_n x] phi
    Phi[V_ + 0, PHI + 1] = f_n[2] * dt
    Phi[V_ + 0, PHI + 2] = -f_n[1] * dt
    Phi[V_ + 1, PHI + 0] = -f_n[2] * dt
    Phi[V_ + 1, PHI + 2] = f_n[0] * dt
    Phi[V_ + 2, PHI + 0] = f_n[1] * dt
    Phi[V_ + 2, PHI + 1] = -f_n[0] * dt
    propagate(P, Phi, Qd, w.scratch)


@jit
def inject(ins: np.ndarray, bias: np.ndarray, dx: np.ndarray) -> None:
    """Move the estimated errors into the INS and the biases; dx back to zero."""
    R_M, R_N = radii(ins[LAT])
    ins[LAT] += dx[P_] / (R_M + ins[H])
    ins[LON] += dx[P_ + 1] / ((R_N + ins[H]) * math.cos(ins[LAT]))
    ins[H] -= dx[P_ + 2]
    for i in range(3):
        ins[3 + i] += dx[V_ + i]
    q = _qmul(_qrot(dx[PHI], dx[PHI + 1], dx[PHI + 2]), (ins[6], ins[7], ins[8], ins[9]))
    norm = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    for i in range(4):
        ins[6 + i] = q[i] / norm
    for i in range(6):
        bias[i] += dx[BG + i]
    dx[:] = 0.0


@jit_inline
def _zero_rows(Hm: np.ndarray) -> np.ndarray:
    for i in range(Hm.shape[0]):
        for j in range(Hm.shape[1]):
            Hm[i, j] = 0.0
    return Hm


@jit_inline
def _depth(origin: Origin, ins: np.ndarray, Hm: np.ndarray) -> float:
    Hm[0, P_ + 2] = 1.0
    return ins_ned(ins, origin)[2]


@jit
def depth_model(origin: Origin, ins: np.ndarray) -> tuple[float, np.ndarray]:
    """The depth (m) the INS predicts and its Jacobian (1, N) over the error state."""
    Hm = np.zeros((1, N))
    return _depth(origin, ins, Hm), Hm


@jit
def fuse_depth(
    nf: NavFilter, ins: np.ndarray, bias: np.ndarray, P: np.ndarray, depth: float, w: Workspace
) -> float:
    """A pressure depth (m). Returns the NIS (negative: rejected as an outlier)."""
    Hm = _zero_rows(stack_array(N, np.float64).reshape((1, N)))
    innovation = stack_array(1, np.float64)
    R = stack_array(1, np.float64).reshape((1, 1))
    innovation[0] = depth - _depth(nf.origin, ins, Hm)
    R[0, 0] = nf.depth_var
    nis = update(P, w.dx, Hm, innovation, R, CHI2_GATE_1)
    inject(ins, bias, w.dx)
    return nis


@jit_inline
def _body_velocity(ins: np.ndarray, pred: np.ndarray, Hm: np.ndarray, C: np.ndarray) -> None:
    """pred and Hm (zeros) of :func:`body_velocity_model`; C (3, 3) is scratch."""
    (
        (C[0, 0], C[0, 1], C[0, 2]),
        (C[1, 0], C[1, 1], C[1, 2]),
        (C[2, 0], C[2, 1], C[2, 2]),
    ) = _dcm_rows((ins[6], ins[7], ins[8], ins[9]))
    v0, v1, v2 = ins[3], ins[4], ins[5]
    for i in range(3):  # C^T v in BLAS's order (its bits: checked on the golden runs)
        pred[i] = C[0, i] * v0 + C[1, i] * v1 + C[2, i] * v2
    # v_b = C^T (I - [phi x]) (v + dv)  ->  d v_b = C^T dv + C^T [v x] phi
    vx = np.array([[0.0, -v2, v1], [v2, 0.0, -v0], [-v1, v0, 0.0]])
    CtV = C.T @ vx  # BLAS, whose rounding the filter's runs have
    for i in range(3):
        for j in range(3):
            Hm[i, V_ + j] = C[j, i]
            Hm[i, PHI + j] = CtV[i, j]


@jit
def body_velocity_model(ins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The body-axes velocity over ground (m/s) the INS predicts and its Jacobian (3, N)."""
    pred = np.empty(3)
    Hm = np.zeros((3, N))
    _body_velocity(ins, pred, Hm, np.empty((3, 3)))
    return pred, Hm


@jit
def position_model(origin: Origin, ins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The position (n, e, d) in the origin's NED frame (m) the INS predicts and its
    Jacobian (3, N): the identity on the position error, whose NED is the vehicle's own
    (the origin's frame is turned from it by the arc between them: 5e-5 rad at 300 m)."""
    Hm = np.zeros((3, N))
    for i in range(3):
        Hm[i, P_ + i] = 1.0
    return np.array(ins_ned(ins, origin)), Hm


@jit
def fuse_body_velocity(
    nf: NavFilter,
    ins: np.ndarray,
    bias: np.ndarray,
    P: np.ndarray,
    v_b: np.ndarray,
    w: Workspace,
) -> float:
    """A DVL bottom-track velocity over ground in the body axes (m/s)."""
    pred = stack_array(3, np.float64)
    Hm = _zero_rows(stack_array(_N3, np.float64).reshape((3, N)))
    _body_velocity(ins, pred, Hm, stack_array(9, np.float64).reshape((3, 3)))
    R = _zero_rows(stack_array(9, np.float64).reshape((3, 3)))
    for i in range(3):
        R[i, i] = nf.dvl_var
        pred[i] = v_b[i] - pred[i]  # the innovation
    nis = update(P, w.dx, Hm, pred, R, CHI2_GATE_3)
    inject(ins, bias, w.dx)
    return nis


@jit
def fuse_position(
    nf: NavFilter,
    ins: np.ndarray,
    bias: np.ndarray,
    P: np.ndarray,
    fix: np.ndarray,
    sigma_h: float,
    sigma_v: float,
    w: Workspace,
) -> float:
    """A position fix (n, e, d) in the origin's NED frame (m): GPS at the surface, USBL."""
    pred = ins_ned(ins, nf.origin)
    Hm = _zero_rows(stack_array(_N3, np.float64).reshape((3, N)))
    R = _zero_rows(stack_array(9, np.float64).reshape((3, 3)))
    innovation = stack_array(3, np.float64)
    R[0, 0], R[1, 1], R[2, 2] = sigma_h**2, sigma_h**2, sigma_v**2
    for i in range(3):
        Hm[i, P_ + i] = 1.0
        innovation[i] = fix[i] - pred[i]
    nis = update(P, w.dx, Hm, innovation, R, CHI2_GATE_3)
    inject(ins, bias, w.dx)
    return nis
