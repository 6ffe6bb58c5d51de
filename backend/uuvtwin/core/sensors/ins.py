"""Strapdown inertial navigation on the WGS84 ellipsoid (the paper's eqs. 18-24, corrected).

The mechanisation is the standard local-level (NED) one (Groves 2013, Sec. 5.4; Titterton
& Weston 2004, Ch. 3):

    Ċ_nb = C_nb [ω_ib×] − [ω_in×] C_nb,      ω_in = ω_ie + ω_en
    v̇    = C_nb f − (2 ω_ie + ω_en) × v + g
    lat' = v_n / (R_M + h),  lon' = v_e / ((R_N + h) cos lat),  h' = −v_d

with ω_ie^n = Ω [cos lat, 0, −sin lat] and the transport rate
ω_en^n = [v_e/(R_N+h), −v_n/(R_M+h), −v_e tan lat/(R_N+h)]. The paper prints the velocity
equation with a product instead of the cross product, R_M without its 3/2 power, a garbled
R_N and ω_en, and never integrates the attitude; this module does all of it.

**Integration.** Like a real strapdown IMU, :mod:`uuvtwin.core.sensors.imu` reports the
*mean* rate and specific force over each sample interval (angle and velocity increments
Δθ, Δv divided by dt). A step (Savage 1998; Groves 2013, Sec. 5.5) turns the body by the
rotation vector Δθ + (1/12) Δθ_prev × Δθ (the two-sample coning term) and the navigation
frame by ζ = ω_in dt at mid-step, q ← q(−ζ) ⊗ q ⊗ q(φ); it resolves the velocity increment
Δv + ½ Δθ × Δv + (1/6) Δθ × (Δθ × Δv) + (1/12)(Δθ_prev × Δv + Δv_prev × Δθ) (the body's
turn during the interval to second order, and the sculling term) through the attitude at
the start and (I − ½[ζ×]), and adds gravity and Coriolis at mid-step; position follows by
the trapezoidal rule with the radii at mid-step (one predictor and one corrector pass).
Each step is third order locally; with a perfect IMU at 50 Hz the docking run from the
surface is followed to 0.3 m and 1e-6 rad over 300 s (tests/test_ins.py).

**State** (:data:`STATE_SIZE` floats, in this order):

====== ============ ===================================================================
 0     LAT          rad, geodetic latitude
 1     LON          rad, longitude
 2     H            m, height above the ellipsoid (−depth at an origin on the ellipsoid)
 3-5   V            m/s, velocity over ground in local-level NED (v_n, v_e, v_d)
 6-9   Q            quaternion (w, x, y, z), body (FRD) → local-level NED
 10-12 PREV_DTHETA  rad, the previous step's angle increment Δθ (for coning)
 13-15 PREV_DV      m/s, the previous step's velocity increment Δv (for sculling)
 16    HAVE_PREV    1.0 once a step has been taken, else 0.0
 17    PREV_DT      s, the previous step's dt (its increments are used only on that grid)
====== ============ ===================================================================

The attitude is relative to the local level at the vehicle; the simulation's eta is relative
to the NED frame at the session's origin, which 1 km away leans by 1.6e-4 rad:
:func:`ins_euler_tangent` and :func:`ins_velocity_tangent` give the estimate in the
simulation's frame.
"""

import math

import numpy as np

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.geodesy import (
    OMEGA_IE,
    Origin,
    geodetic_to_ned,
    gravity,
    local_to_tangent_rotation,
    mercator,
    ned_to_geodetic,
    radii,
)
from uuvtwin.core.vec3 import Mat3, cross, minus, mv, over, plus, times, vec
from uuvtwin.core.vehicle.dynamics import rotation

LAT, LON, H = 0, 1, 2
V = slice(3, 6)
Q = slice(6, 10)
PREV_DTHETA = 10
PREV_DV = 13
HAVE_PREV = 16
PREV_DT = 17
STATE_SIZE = 18


Quat = tuple[float, float, float, float]


@jit_inline
def _qmul(p: Quat, q: Quat) -> Quat:
    return (
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    )


@jit
def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p ⊗ q (w, x, y, z)."""
    return np.array(_qmul((p[0], p[1], p[2], p[3]), (q[0], q[1], q[2], q[3])))


@jit_inline
def _qrot(x: float, y: float, z: float) -> Quat:
    n2 = x * x + y * y + z * z
    n = math.sqrt(n2)
    if n < 1e-6:
        # series: keeps full precision where sin(n/2)/n would lose digits
        c = 1.0 - n2 / 8.0 + n2 * n2 / 384.0
        s = 0.5 - n2 / 48.0 + n2 * n2 / 3840.0
    else:
        c = math.cos(0.5 * n)
        s = math.sin(0.5 * n) / n
    return (c, s * x, s * y, s * z)


@jit
def quat_from_rotation_vector(x: float, y: float, z: float) -> np.ndarray:
    """The quaternion of a turn by |v| about v = (x, y, z), rad."""
    return np.array(_qrot(x, y, z))


@jit
def quat_from_euler(phi: float, theta: float, psi: float) -> np.ndarray:
    """The quaternion of R(φ, θ, ψ) (zyx, body → NED), w ≥ 0."""
    cf, sf = math.cos(0.5 * phi), math.sin(0.5 * phi)
    ct, st = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cp, sp = math.cos(0.5 * psi), math.sin(0.5 * psi)
    q = np.array(
        [
            cf * ct * cp + sf * st * sp,
            sf * ct * cp - cf * st * sp,
            cf * st * cp + sf * ct * sp,
            cf * ct * sp - sf * st * cp,
        ]
    )
    if q[0] < 0.0:
        q = -q
    return q


@jit_inline
def _dcm_rows(q: Quat) -> Mat3:
    w, x, y, z = q
    return (
        (1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
        (2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)),
        (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)),
    )


@jit
def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """C (3, 3) of a unit quaternion: body → navigation frame."""
    C = np.empty((3, 3))
    (
        (C[0, 0], C[0, 1], C[0, 2]),
        (C[1, 0], C[1, 1], C[1, 2]),
        (C[2, 0], C[2, 1], C[2, 2]),
    ) = _dcm_rows((q[0], q[1], q[2], q[3]))
    return C


@jit
def dcm_to_quat(C: np.ndarray) -> np.ndarray:
    """Unit quaternion (w ≥ 0) of a rotation matrix (Shepperd's method: no small divisor)."""
    tr = C[0, 0] + C[1, 1] + C[2, 2]
    q = np.empty(4)
    if tr >= C[0, 0] and tr >= C[1, 1] and tr >= C[2, 2]:
        s = 2.0 * math.sqrt(1.0 + tr)
        q[0] = 0.25 * s
        q[1] = (C[2, 1] - C[1, 2]) / s
        q[2] = (C[0, 2] - C[2, 0]) / s
        q[3] = (C[1, 0] - C[0, 1]) / s
    elif C[0, 0] >= C[1, 1] and C[0, 0] >= C[2, 2]:
        s = 2.0 * math.sqrt(1.0 + 2.0 * C[0, 0] - tr)
        q[0] = (C[2, 1] - C[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (C[0, 1] + C[1, 0]) / s
        q[3] = (C[0, 2] + C[2, 0]) / s
    elif C[1, 1] >= C[2, 2]:
        s = 2.0 * math.sqrt(1.0 + 2.0 * C[1, 1] - tr)
        q[0] = (C[0, 2] - C[2, 0]) / s
        q[1] = (C[0, 1] + C[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (C[1, 2] + C[2, 1]) / s
    else:
        s = 2.0 * math.sqrt(1.0 + 2.0 * C[2, 2] - tr)
        q[0] = (C[1, 0] - C[0, 1]) / s
        q[1] = (C[0, 2] + C[2, 0]) / s
        q[2] = (C[1, 2] + C[2, 1]) / s
        q[3] = 0.25 * s
    if q[0] < 0.0:
        q = -q
    return q / math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)


@jit
def dcm_to_euler(C: np.ndarray) -> tuple[float, float, float]:
    """(φ, θ, ψ), rad, zyx, of a body → NED rotation matrix; ψ in (−π, π]."""
    s = min(1.0, max(-1.0, -C[2, 0]))
    return math.atan2(C[2, 1], C[2, 2]), math.asin(s), math.atan2(C[1, 0], C[0, 0])


@jit
def ins_init(
    lat: float, lon: float, h: float, v_ned: np.ndarray, phi: float, theta: float, psi: float
) -> np.ndarray:
    """A state at (lat, lon, h) (rad, rad, m) moving at v_ned (m/s, local level), with
    attitude (φ, θ, ψ) (rad) relative to the local level; no IMU sample taken yet."""
    state = np.zeros(STATE_SIZE)
    state[LAT] = lat
    state[LON] = lon
    state[H] = h
    state[3] = v_ned[0]
    state[4] = v_ned[1]
    state[5] = v_ned[2]
    state[Q] = quat_from_euler(phi, theta, psi)
    return state


@jit
def ins_init_from_truth(origin: Origin, eta: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """The state of a vehicle at the simulation's (eta, nu) (origin's NED frame), exactly:
    position through ECEF, velocity and attitude turned to the local level."""
    lat, lon, h = ned_to_geodetic(origin, eta[0], eta[1], eta[2])
    C_Tn = local_to_tangent_rotation(origin, lat, lon)
    C_Tb = rotation(eta[3], eta[4], eta[5])
    C_nb = np.zeros((3, 3))
    v_n = np.zeros(3)
    for i in range(3):
        for j in range(3):
            C_nb[i, j] = C_Tn[0, i] * C_Tb[0, j] + C_Tn[1, i] * C_Tb[1, j] + C_Tn[2, i] * C_Tb[2, j]
    for i in range(3):
        v_n[i] = C_nb[i, 0] * nu[0] + C_nb[i, 1] * nu[1] + C_nb[i, 2] * nu[2]
    state = np.zeros(STATE_SIZE)
    state[LAT] = lat
    state[LON] = lon
    state[H] = h
    state[V] = v_n
    state[Q] = dcm_to_quat(C_nb)
    return state


@jit_inline
def _rotate(C: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C v, summed in a fixed order (BLAS would not promise the same bits everywhere)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = C[i, 0] * v[0] + C[i, 1] * v[1] + C[i, 2] * v[2]
    return out


@jit
def ins_step(state: np.ndarray, omega_ib: np.ndarray, f_b: np.ndarray, dt: float) -> None:
    """Advance the state in place by dt (s), given the IMU's mean angular rate ω_ib^b
    (rad/s) and mean specific force f^b (m/s²) over that interval (its increments / dt)."""
    a = times(dt, vec(omega_ib))  # Δθ
    u = times(dt, vec(f_b))  # Δv
    if state[HAVE_PREV] > 0.0 and abs(dt - state[PREV_DT]) <= 1e-9 * dt:
        a0 = vec(state, PREV_DTHETA)
        u0 = vec(state, PREV_DV)
    else:
        a0 = (0.0, 0.0, 0.0)  # no neighbour on this grid: drop the third-order terms once
        u0 = (0.0, 0.0, 0.0)
    # rotation vector of the body: increment plus the two-sample coning term
    phi_b = plus(a, over(cross(a0, a), 12.0))
    # specific-force increment in the body frame at the interval's start: the body's turn
    # during the interval to second order (the α×(α×Δv) term rectifies in a roll: 1e-4
    # m/s² at 0.6 rad/s, 50 Hz) and the two-sample sculling term
    a_x_u = cross(a, u)
    dv_b = plus(
        plus(plus(u, times(0.5, a_x_u)), over(cross(a, a_x_u), 6.0)),
        over(plus(cross(a0, u), cross(u0, a)), 12.0),
    )
    q_body = _qrot(phi_b[0], phi_b[1], phi_b[2])
    lat0, lon0, h0 = state[LAT], state[LON], state[H]
    v0 = vec(state, 3)
    q0 = (state[6], state[7], state[8], state[9])
    dv_n0 = mv(_dcm_rows(q0), dv_b)
    lat_m, h_m = lat0, h0
    v_m = v0
    lat1, lon1, h1 = lat0, lon0, h0
    v1 = v0
    q1 = q0
    for _ in range(2):  # predictor, then corrector with the mid-step from the predictor
        R_M, R_N = radii(lat_m)
        sl, cl = math.sin(lat_m), math.cos(lat_m)
        w_ie = (OMEGA_IE * cl, 0.0, -OMEGA_IE * sl)
        w_en = (
            v_m[1] / (R_N + h_m),
            -v_m[0] / (R_M + h_m),
            -v_m[1] * (sl / cl) / (R_N + h_m),
        )
        zeta = times(dt, plus(w_ie, w_en))
        q1 = _qmul(_qrot(-zeta[0], -zeta[1], -zeta[2]), _qmul(q0, q_body))
        norm = math.sqrt(q1[0] ** 2 + q1[1] ** 2 + q1[2] ** 2 + q1[3] ** 2)
        q1 = (q1[0] / norm, q1[1] / norm, q1[2] / norm, q1[3] / norm)
        # the navigation frame turns by ζ meanwhile: resolve the increment at mid-interval
        dv_n = minus(dv_n0, times(0.5, cross(zeta, dv_n0)))
        coriolis = cross(plus(times(2.0, w_ie), w_en), v_m)
        v1 = minus(plus(v0, dv_n), times(dt, coriolis))
        v1 = (v1[0], v1[1], v1[2] + gravity(lat_m, h_m) * dt)
        v_m = times(0.5, plus(v0, v1))
        h1 = h0 - v_m[2] * dt
        h_m = 0.5 * (h0 + h1)
        lat1 = lat0 + v_m[0] / (R_M + h_m) * dt
        lon1 = lon0 + v_m[1] / ((R_N + h_m) * cl) * dt
        lat_m = 0.5 * (lat0 + lat1)
    state[LAT] = lat1
    state[LON] = lon1
    state[H] = h1
    state[3], state[4], state[5] = v1
    state[6], state[7], state[8], state[9] = q1
    state[PREV_DTHETA], state[PREV_DTHETA + 1], state[PREV_DTHETA + 2] = a
    state[PREV_DV], state[PREV_DV + 1], state[PREV_DV + 2] = u
    state[HAVE_PREV] = 1.0
    state[PREV_DT] = dt


@jit
def ins_dcm(state: np.ndarray) -> np.ndarray:
    """C_nb (3, 3): body → local-level NED."""
    return quat_to_dcm(state[Q].copy())


@jit
def ins_euler(state: np.ndarray) -> tuple[float, float, float]:
    """(φ, θ, ψ), rad, relative to the local level at the vehicle."""
    return dcm_to_euler(ins_dcm(state))


@jit
def _tangent_attitude(origin: Origin, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    C_Tn = local_to_tangent_rotation(origin, state[LAT], state[LON])
    C_nb = ins_dcm(state)
    C_Tb = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C_Tb[i, j] = C_Tn[i, 0] * C_nb[0, j] + C_Tn[i, 1] * C_nb[1, j] + C_Tn[i, 2] * C_nb[2, j]
    return C_Tn, C_Tb


@jit
def ins_euler_tangent(state: np.ndarray, origin: Origin) -> tuple[float, float, float]:
    """(φ, θ, ψ), rad, relative to the origin's NED frame: the simulation's eta[3:6]."""
    return dcm_to_euler(_tangent_attitude(origin, state)[1])


@jit
def ins_velocity_tangent(state: np.ndarray, origin: Origin) -> np.ndarray:
    """(3,) velocity over ground, m/s, in the origin's NED frame."""
    return _rotate(_tangent_attitude(origin, state)[0], state[V].copy())


@jit
def ins_attitude_velocity_tangent(
    state: np.ndarray, origin: Origin
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """:func:`ins_euler_tangent` and :func:`ins_velocity_tangent` at once (one rotation
    between the frames for both)."""
    C_Tn, C_Tb = _tangent_attitude(origin, state)
    v = _rotate(C_Tn, state[V].copy())
    return dcm_to_euler(C_Tb), (v[0], v[1], v[2])


@jit
def ins_ned(state: np.ndarray, origin: Origin) -> tuple[float, float, float]:
    """(n, e, d), m, of the estimate in the origin's NED frame (exact, through ECEF)."""
    return geodetic_to_ned(origin, state[LAT], state[LON], state[H])


@jit
def ins_mercator(state: np.ndarray, lon0: float, lat_ts: float = 0.0) -> tuple[float, float]:
    """(x east, y north), m, on the Mercator map (see :func:`geodesy.mercator`): the
    paper's eqs. 22-23."""
    return mercator(state[LAT], state[LON], lon0, lat_ts)


@jit
def ins_reset_position(state: np.ndarray, lat: float, lon: float, h: float) -> None:
    """Overwrite the position with a fix (the paper's surface GPS correction, Sec. 3.4.1);
    velocity and attitude are kept."""
    state[LAT] = lat
    state[LON] = lon
    state[H] = h
