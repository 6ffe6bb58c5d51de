"""6-DOF rigid-body and hydrodynamic model, in Fossen's form.

    eta_dot = J(eta) nu
    M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau

with nu_r = nu - nu_c, the velocity relative to the water. The water velocity nu_c is the
(time-varying) current plus the wave orbital velocity near the surface, both given in NED and
rotated into the body here. The paper's eq. 9 keeps D and drops C, and its eq. 13 prints D
with the wrong sign (a coasting vehicle would gain energy); this is the standard form.

State vector x (15,): eta = x[0:6] = [x, y, z, phi, theta, psi] (NED, rad),
nu = x[6:12] = [u, v, w, p, q, r] (FRD body, m/s, rad/s), actuators x[12:15] =
[n, delta_s, delta_r] (propeller rad/s, stern planes rad, rudder rad).
"""

import math
from typing import NamedTuple

import numpy as np

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.environment.sea import Sea
from uuvtwin.core.environment.waves import surface_elevation
from uuvtwin.core.vec3 import Mat3
from uuvtwin.core.vehicle.hull import myring_radius
from uuvtwin.core.vehicle.remus100 import VehicleSettings

STATE_SIZE = 15
ETA = slice(0, 6)
NU = slice(6, 12)
ACTUATORS = slice(12, 15)


class VehicleModel(NamedTuple):
    """Everything the compiled kernels need, derived once from :class:`VehicleSettings`."""

    M_RB: np.ndarray
    M_A: np.ndarray
    M_inv: np.ndarray
    W: float
    B: float
    r_g: tuple[float, float, float]
    """m, the centre of gravity from the CB (body axes)."""
    stations: np.ndarray
    """(N, 3) hull strips for buoyancy at the surface: body x from the CB (m), radius (m),
    share of the displaced volume."""
    reach: float
    """m, largest distance of the hull surface from the CB (bounds the surface check)."""
    Xuu: float
    Yvv: float
    Yrr: float
    Zww: float
    Zqq: float
    Kpp: float
    Mww: float
    Mqq: float
    Nvv: float
    Nrr: float
    Yuv: float
    Yur: float
    Zuw: float
    Zuq: float
    Muw: float
    Muq: float
    Nuv: float
    Nur: float
    Yuudr: float
    Zuuds: float
    Muuds: float
    Nuudr: float
    kT: float
    kQ: float
    n_min: float
    n_max: float
    fin_max: float
    T_prop: float
    T_fin: float


def skew(a: np.ndarray) -> np.ndarray:
    """S(a) with S(a) b = a x b."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def rigid_body_mass(s: VehicleSettings) -> np.ndarray:
    """M_RB about the body origin (CB), Fossen eq. 3.44, with r_g the CG offset."""
    r_g = np.array([s.xg, s.yg, s.zg])
    M = np.zeros((6, 6))
    M[:3, :3] = s.mass * np.eye(3)
    M[:3, 3:] = -s.mass * skew(r_g)
    M[3:, :3] = s.mass * skew(r_g)
    M[3:, 3:] = np.diag([s.Ixx, s.Iyy, s.Izz])
    return M


def added_mass(s: VehicleSettings) -> np.ndarray:
    """M_A from the added-mass derivatives; symmetric (Mwdot = Zqdot, Nvdot = Yrdot)."""
    M = np.zeros((6, 6))
    M[0, 0] = -s.Xudot
    M[1, 1] = -s.Yvdot
    M[1, 5] = M[5, 1] = -s.Yrdot
    M[2, 2] = -s.Zwdot
    M[2, 4] = M[4, 2] = -s.Zqdot
    M[3, 3] = -s.Kpdot
    M[4, 4] = -s.Mqdot
    M[5, 5] = -s.Nrdot
    return M


def hull_stations(s: VehicleSettings, n: int = 16) -> np.ndarray:
    """Strips of the Myring hull; x measured from the volume centroid, which the model
    takes as the centre of buoyancy, so a submerged hull has no buoyancy moment."""
    edges = np.linspace(0.0, s.length, n + 1)
    xi = 0.5 * (edges[1:] + edges[:-1])
    radius = myring_radius(s, xi)
    share = radius**2 / np.sum(radius**2)
    x = s.x_cb_from_nose - xi
    x -= np.sum(share * x)
    return np.stack([x, radius, share], axis=1)


def vehicle_model(s: VehicleSettings) -> VehicleModel:
    """Assemble the compiled model; M is constant, so it is inverted once here."""
    M_RB = rigid_body_mass(s)
    M_A = added_mass(s)
    return VehicleModel(
        M_RB=M_RB,
        M_A=M_A,
        M_inv=np.linalg.inv(M_RB + M_A),
        W=s.weight,
        B=s.buoyancy,
        r_g=(float(s.xg), float(s.yg), float(s.zg)),
        stations=hull_stations(s),
        reach=max(s.x_cb_from_nose, s.length - s.x_cb_from_nose) + 0.5 * s.diameter,
        Xuu=s.Xuu,
        Yvv=s.Yvv,
        Yrr=s.Yrr,
        Zww=s.Zww,
        Zqq=s.Zqq,
        Kpp=s.Kpp,
        Mww=s.Mww,
        Mqq=s.Mqq,
        Nvv=s.Nvv,
        Nrr=s.Nrr,
        Yuv=s.Yuv,
        Yur=s.Yurf,
        Zuw=s.Zuw,
        Zuq=s.Zuqf,
        Muw=s.Muwl + s.Muwf,
        Muq=s.Muqf,
        Nuv=s.Nuvl + s.Nuvf,
        Nur=s.Nurf,
        Yuudr=s.Yuudr,
        Zuuds=s.Zuuds,
        Muuds=s.Muuds,
        Nuudr=s.Nuudr,
        kT=s.kT,
        kQ=s.kQ,
        n_min=s.n_min,
        n_max=s.n_max,
        fin_max=s.fin_max,
        T_prop=s.propeller_time_constant,
        T_fin=s.fin_time_constant,
    )


Vec6 = tuple[float, float, float, float, float, float]


@jit
def rotation(phi: float, theta: float, psi: float) -> np.ndarray:
    """R(Theta): body (FRD) to NED, zyx convention (paper eq. 7), as a 3x3 array."""
    R = np.empty((3, 3))
    (
        (R[0, 0], R[0, 1], R[0, 2]),
        (R[1, 0], R[1, 1], R[1, 2]),
        (R[2, 0], R[2, 1], R[2, 2]),
    ) = rotation_rows(phi, theta, psi)
    return R


@jit
def rotation_rows(phi: float, theta: float, psi: float) -> Mat3:
    """The rows of R(Theta) as tuples, for the hot path."""
    return _rows(
        math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    )


@jit_inline
def _rows(cphi: float, sphi: float, cth: float, sth: float, cpsi: float, spsi: float) -> Mat3:
    """R(Theta)'s rows from the angles' cosines and sines (the dynamics needs those too)."""
    return (
        (cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth),
        (spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi),
        (-sth, cth * sphi, cth * cphi),
    )


@jit_inline
def mat6_vec(M: np.ndarray, v: Vec6) -> Vec6:
    """M v for a 6x6 matrix, as a tuple (the hot path allocates nothing); each row summed
    left to right, written out (a helper per row made 7 inlines of each product, and the
    navigated loop's compile grew with them)."""
    return (
        M[0, 0] * v[0]
        + M[0, 1] * v[1]
        + M[0, 2] * v[2]
        + M[0, 3] * v[3]
        + M[0, 4] * v[4]
        + M[0, 5] * v[5],
        M[1, 0] * v[0]
        + M[1, 1] * v[1]
        + M[1, 2] * v[2]
        + M[1, 3] * v[3]
        + M[1, 4] * v[4]
        + M[1, 5] * v[5],
        M[2, 0] * v[0]
        + M[2, 1] * v[1]
        + M[2, 2] * v[2]
        + M[2, 3] * v[3]
        + M[2, 4] * v[4]
        + M[2, 5] * v[5],
        M[3, 0] * v[0]
        + M[3, 1] * v[1]
        + M[3, 2] * v[2]
        + M[3, 3] * v[3]
        + M[3, 4] * v[4]
        + M[3, 5] * v[5],
        M[4, 0] * v[0]
        + M[4, 1] * v[1]
        + M[4, 2] * v[2]
        + M[4, 3] * v[3]
        + M[4, 4] * v[4]
        + M[4, 5] * v[5],
        M[5, 0] * v[0]
        + M[5, 1] * v[1]
        + M[5, 2] * v[2]
        + M[5, 3] * v[3]
        + M[5, 4] * v[4]
        + M[5, 5] * v[5],
    )


@jit_inline
def coriolis(M: np.ndarray, nu: Vec6) -> Vec6:
    """C(nu) nu for a symmetric mass matrix M (Fossen eq. 3.46 / 6.43).

    C(nu) = [[0, -S(a1)], [-S(a1), -S(a2)]] with [a1; a2] = M nu, so
    C(nu) nu = [w x a1, v x a1 + w x a2]. The same piece serves C_RB and C_A; it does no
    work (nu . C(nu) nu = 0), which is what keeps energy honest.
    """
    a = mat6_vec(M, nu)
    u, v, w, p, q, r = nu
    return (
        q * a[2] - r * a[1],
        r * a[0] - p * a[2],
        p * a[1] - q * a[0],
        v * a[2] - w * a[1] + q * a[5] - r * a[4],
        w * a[0] - u * a[2] + r * a[3] - p * a[5],
        u * a[1] - v * a[0] + p * a[4] - q * a[3],
    )


@jit_inline
def damping(m: VehicleModel, nu_r: Vec6) -> Vec6:
    """D(nu_r) nu_r: quadratic drag plus body and fin lift (Prestero, sign as Fossen).

    D is positive (dissipative): the hydrodynamic force is -D(nu_r) nu_r.
    """
    u, v, w, p, q, r = nu_r
    return (
        -(m.Xuu * abs(u) * u),
        -(m.Yvv * abs(v) * v + m.Yrr * abs(r) * r + m.Yuv * u * v + m.Yur * u * r),
        -(m.Zww * abs(w) * w + m.Zqq * abs(q) * q + m.Zuw * u * w + m.Zuq * u * q),
        -(m.Kpp * abs(p) * p),
        -(m.Mww * abs(w) * w + m.Mqq * abs(q) * q + m.Muw * u * w + m.Muq * u * q),
        -(m.Nvv * abs(v) * v + m.Nrr * abs(r) * r + m.Nuv * u * v + m.Nur * u * r),
    )


@jit_inline
def restoring(m: VehicleModel, B: float, cphi: float, sphi: float, cth: float, sth: float) -> Vec6:
    """g(eta), Fossen eq. 4.6 with the body origin at the centre of buoyancy; roll and pitch
    by their cosines and sines."""
    W = m.W
    xg, yg, zg = m.r_g[0], m.r_g[1], m.r_g[2]
    return (
        (W - B) * sth,
        -(W - B) * cth * sphi,
        -(W - B) * cth * cphi,
        -yg * W * cth * cphi + zg * W * cth * sphi,
        zg * W * sth + xg * W * cth * cphi,
        -xg * W * cth * sphi - yg * W * sth,
    )


@jit_inline
def control_forces(m: VehicleModel, u_r: float, n: float, delta_s: float, delta_r: float) -> Vec6:
    """tau from the propeller (thrust, reaction torque) and the fins (lift ~ u_r^2 delta)."""
    uu = u_r * abs(u_r)
    return (
        m.kT * n * abs(n),
        m.Yuudr * uu * delta_r,
        m.Zuuds * uu * delta_s,
        m.kQ * n * abs(n),
        m.Muuds * uu * delta_s,
        m.Nuudr * uu * delta_r,
    )


@jit
def saturate(value: float, low: float, high: float) -> float:
    return min(max(value, low), high)


@jit
def circle_wet_share(depth: float, radius: float) -> float:
    """Share of a circle of the given radius under water, its centre ``depth`` below."""
    if depth >= radius:
        return 1.0
    if depth <= -radius:
        return 0.0
    half = math.acos(depth / radius)  # half the angle of the dry segment
    return 1.0 - (2.0 * half - math.sin(2.0 * half)) / (2.0 * math.pi)


@jit
def hydrostatics(
    m: VehicleModel, ocean: Sea, t: float, x: np.ndarray
) -> tuple[float, float, float]:
    """Submerged share of the hull and the buoyancy's pitch and yaw moments about the CB.

    Deep down: (1, 0, 0). Near the surface the hull is cut into strips, each wet by the
    local wave height: this gives a floating vehicle its waterplane stiffness, which holds
    it level where the small metacentric height z_g alone would not.
    """
    if x[2] > ocean.crest + m.reach:
        return 1.0, 0.0, 0.0
    (r00, _, _), (r10, _, _), (r20, r21, r22) = rotation_rows(x[3], x[4], x[5])
    wet = 0.0
    pitch = 0.0
    yaw = 0.0
    for i in range(m.stations.shape[0]):
        xs, radius, share = m.stations[i, 0], m.stations[i, 1], m.stations[i, 2]
        north = x[0] + r00 * xs
        east = x[1] + r10 * xs
        depth = x[2] + r20 * xs + surface_elevation(ocean.waves, north, east, t)
        f = share * circle_wet_share(depth, radius)
        wet += f
        # buoyancy force -B f along NED z, in the body: -B f R[2, :]; moment x_s e_x x F
        pitch += xs * r22 * m.B * f
        yaw -= xs * r21 * m.B * f
    return wet, pitch, yaw


@jit_inline
def state_derivative(
    m: VehicleModel,
    ocean: Sea,
    t: float,
    x: np.ndarray,
    u_cmd: np.ndarray,
    water: tuple[float, float, float],
    water_rate: tuple[float, float, float],
    out: np.ndarray,
) -> None:
    """out = x_dot at time t; ``water``: NED velocity of the water around the vehicle
    (current and waves, m/s) at t, and its time derivative."""
    phi, theta, psi = x[3], x[4], x[5]
    u, v, w, p, q, r = x[6], x[7], x[8], x[9], x[10], x[11]
    nu = (u, v, w, p, q, r)
    # each angle's cosine and sine once: the rotation, g(eta) and the kinematics share them
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = _rows(
        cphi, sphi, cth, sth, math.cos(psi), math.sin(psi)
    )

    wn, we, wd = water
    an, ae, ad = water_rate

    # Water velocity in the body and its rate: d/dt (R^T v) = R^T v_dot - omega x (R^T v).
    uc = r00 * wn + r10 * we + r20 * wd
    vc = r01 * wn + r11 * we + r21 * wd
    wc = r02 * wn + r12 * we + r22 * wd
    nu_c_dot = (
        r00 * an + r10 * ae + r20 * ad - (q * wc - r * vc),
        r01 * an + r11 * ae + r21 * ad - (r * uc - p * wc),
        r02 * an + r12 * ae + r22 * ad - (p * vc - q * uc),
        0.0,
        0.0,
        0.0,
    )
    nu_r = (u - uc, v - vc, w - wc, p, q, r)

    # Out of the water there is neither buoyancy nor flow: at the surface the hydrodynamic
    # forces shrink with the submerged share of the hull (the added mass in M is kept).
    if x[2] > ocean.crest + m.reach:  # deep down (checked here: a call costs more)
        wet, buoyancy_pitch, buoyancy_yaw = 1.0, 0.0, 0.0
    else:
        wet, buoyancy_pitch, buoyancy_yaw = hydrostatics(m, ocean, t, x)
    c_rb = coriolis(m.M_RB, nu)
    c_a = coriolis(m.M_A, nu_r)
    d = damping(m, nu_r)
    g = restoring(m, m.B * wet, cphi, sphi, cth, sth)
    tau = control_forces(m, nu_r[0], x[12], x[13], x[14])
    # M_A nu_r_dot = M_A nu_dot - M_A nu_c_dot: the fluid's acceleration moves to the right.
    ma = mat6_vec(m.M_A, nu_c_dot)
    f = (
        tau[0] - c_rb[0] - g[0] + wet * (ma[0] - c_a[0] - d[0]),
        wet * (tau[1] + ma[1] - c_a[1] - d[1]) - c_rb[1] - g[1],
        wet * (tau[2] + ma[2] - c_a[2] - d[2]) - c_rb[2] - g[2],
        tau[3] - c_rb[3] - g[3] + wet * (ma[3] - c_a[3] - d[3]),
        wet * (tau[4] + ma[4] - c_a[4] - d[4]) - c_rb[4] - g[4] + buoyancy_pitch,
        wet * (tau[5] + ma[5] - c_a[5] - d[5]) - c_rb[5] - g[5] + buoyancy_yaw,
    )
    nu_dot = mat6_vec(m.M_inv, f)

    out[0] = r00 * u + r01 * v + r02 * w
    out[1] = r10 * u + r11 * v + r12 * w
    out[2] = r20 * u + r21 * v + r22 * w
    tth = math.tan(theta)
    out[3] = p + sphi * tth * q + cphi * tth * r
    out[4] = cphi * q - sphi * r
    out[5] = (sphi * q + cphi * r) / cth
    for i in range(6):
        out[6 + i] = nu_dot[i]

    out[12] = (saturate(u_cmd[0], m.n_min, m.n_max) - x[12]) / m.T_prop
    out[13] = (saturate(u_cmd[1], -m.fin_max, m.fin_max) - x[13]) / m.T_fin
    out[14] = (saturate(u_cmd[2], -m.fin_max, m.fin_max) - x[14]) / m.T_fin


def new_workspace() -> np.ndarray:
    """Scratch memory for :func:`rk4_step`, allocated once per run: (5, STATE_SIZE)."""
    return np.zeros((5, STATE_SIZE))


@jit
def rk4_step(
    m: VehicleModel,
    ocean: Sea,
    t: float,
    x: np.ndarray,
    u_cmd: np.ndarray,
    water0: tuple[float, float, float],
    water1: tuple[float, float, float],
    dt: float,
    work: np.ndarray,
) -> None:
    """One classical Runge-Kutta step of x in place; the water velocity (NED) goes linearly
    from water0 at t to water1 at t + dt."""
    k1, k2, k3, k4, xs = work[0], work[1], work[2], work[3], work[4]
    rate = (
        (water1[0] - water0[0]) / dt,
        (water1[1] - water0[1]) / dt,
        (water1[2] - water0[2]) / dt,
    )
    mid = (
        0.5 * (water0[0] + water1[0]),
        0.5 * (water0[1] + water1[1]),
        0.5 * (water0[2] + water1[2]),
    )
    state_derivative(m, ocean, t, x, u_cmd, water0, rate, k1)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + 0.5 * dt * k1[i]
    state_derivative(m, ocean, t + 0.5 * dt, xs, u_cmd, mid, rate, k2)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + 0.5 * dt * k2[i]
    state_derivative(m, ocean, t + 0.5 * dt, xs, u_cmd, mid, rate, k3)
    for i in range(STATE_SIZE):
        xs[i] = x[i] + dt * k3[i]
    state_derivative(m, ocean, t + dt, xs, u_cmd, water1, rate, k4)
    for i in range(STATE_SIZE):
        x[i] += (dt / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
