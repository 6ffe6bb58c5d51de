"""A four-beam Janus Doppler velocity log in bottom-track mode (paper Sec. 3.3.2, Fig. 8).

Four beams leave the transducer at ``beam_angle`` from its z axis (down), at azimuths
45°, 135°, 225° and 315° about it (the "X" Janus layout, beams 1 and 3, 2 and 4 opposite).
In the instrument frame (FRD when the DVL is aligned with the hull) beam i points along

    b_i = (sin β cos a_i, sin β sin a_i, cos β).

**Per beam.** The beam, turned into NED with the vehicle's true attitude, is cast from the
transducer against the seabed (:func:`~uuvtwin.core.environment.seabed.ray_intersect`). The
bottom-track range gate is in slant range, as a real DVL's time gate is:
``min_altitude / cos β <= r <= max_slant_range`` (the altitude limits of a datasheet are for
a level beam over a flat bottom; ``max_slant_range`` defaults to ``max_altitude / cos β``).
A beam without a hit inside the gate is lost. The Doppler shift of a beam measures the
transducer's velocity over ground along it, f_d = 2 (v_T · b_i)/λ; the module reports it
as the beam velocity b_i · v_T + noise, with v_T = [u, v, w] + ω × r_mount (the seabed is
still). The paper's eqs. 25–34 write this for Unity's Y-up axes and solve each component
from two beams only; here all valid beams are used.

**Velocity.** Least squares over the valid beams, B v = m with the rows b_i of the valid
beams: v = (BᵀB)⁻¹ Bᵀ m. Four beams: over-determined, and the one redundant combination is
the Janus **error velocity** (Teledyne RD Instruments, "ADCP Coordinate Transformation:
Formulas and Calculations", 2010: e = d (b1 + b2 − b3 − b4) with d = 1/(2√2 sin β) for its
pairs (1, 2) and (3, 4); here the pairs are (1, 3) and (2, 4)):

    e = (m_1 + m_3 − m_2 − m_4) / (2 √2 sin β)

the difference between the vertical velocities seen by the two opposite pairs, scaled so
that its noise equals that of one horizontal component (σ_b / (√2 sin β)); it is zero for
a rigid, uniform bottom and grows with noise, a moving bottom or a bad beam. Three beams:
the exact solve, no error velocity (NaN); ``n_beams == 3`` is the flag. Fewer: no
solution.

**Altitude.** The plane through the hit points (least squares for four, exact for three),
as depth = a + b Δn + c Δe about the transducer; the altitude is a, the vertical distance
from the transducer to that plane right below it. The hit points are placed with the
instrument's true attitude (a DVL's own tilt sensor). On a planar seabed it is exact whatever
the attitude; the mean of the beams' vertical ranges would be off on a slope.

**Lock.** ``valid`` is 1 when at least three beams are in their gate and the altitude lies
in [min_altitude, max_altitude]; otherwise velocity, error velocity, altitude and figure of
merit are NaN (the per-beam fields still say what each beam saw).

**Figure of merit.** The predicted standard deviation of the 3-D velocity error,
σ_b √trace((BᵀB)⁻¹), with σ_b the per-beam noise at the measured speed: 0.0104 m/s at
1.5 m/s with four beams at 30° and the default noise (σ_b = 0.005 m/s).

**Noise.** Per beam, white, σ_b = velocity_noise + velocity_noise_fraction · |v_T| on the
beam velocity and σ_r = range_noise + range_noise_fraction · r on the slant range. A call
draws eight standard normals from the generator, four beam velocities then four ranges,
whether or not a beam is valid, so the stream does not depend on the geometry.

**Mounting.** The transducer sits at ``mount_position`` (FRD, from the centre of buoyancy,
where eta is given). ``mount_rotation`` (roll, pitch, yaw of the instrument in the body,
zyx) is a misalignment the DVL does not know about: it reports in its own axes, so a
rotation shows as a velocity error of about |v| × angle.
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from uuvtwin.core._jit import jit
from uuvtwin.core.borrowed import stack_array
from uuvtwin.core.environment.seabed import Seabed, ray_intersect
from uuvtwin.core.vehicle.dynamics import rotation, rotation_rows

N_BEAMS_MAX = 4

FIELDS: tuple[str, ...] = (
    "t",
    "valid",
    "vx",
    "vy",
    "vz",
    "error_velocity",
    "altitude",
    "fom",
    "n_beams",
    "range_1",
    "range_2",
    "range_3",
    "range_4",
    "beam_valid_1",
    "beam_valid_2",
    "beam_valid_3",
    "beam_valid_4",
    "beam_velocity_1",
    "beam_velocity_2",
    "beam_velocity_3",
    "beam_velocity_4",
)
"""DVL message: t (s), valid (bottom lock), velocity over ground of the transducer in the
instrument frame (FRD when aligned; m/s), Janus error velocity (m/s; NaN unless 4 beams),
altitude (m), figure of merit (predicted 3-D velocity σ, m/s), number of beams used, then
per beam: measured slant range (m, NaN if lost), in-gate flag (1/0), beam velocity (m/s,
positive towards the bottom along the beam, NaN if lost)."""
T, VALID, VX, VY, VZ, ERROR_VELOCITY, ALTITUDE, FOM, N_BEAMS = range(9)
RANGE_1 = FIELDS.index("range_1")
BEAM_VALID_1 = FIELDS.index("beam_valid_1")
BEAM_VELOCITY_1 = FIELDS.index("beam_velocity_1")
RANGES = slice(RANGE_1, RANGE_1 + N_BEAMS_MAX)
BEAM_VALID = slice(BEAM_VALID_1, BEAM_VALID_1 + N_BEAMS_MAX)
BEAM_VELOCITIES = slice(BEAM_VELOCITY_1, BEAM_VELOCITY_1 + N_BEAMS_MAX)
VELOCITY = slice(VX, VZ + 1)
SIZE = len(FIELDS)

Vec3 = tuple[float, float, float]
_SMALL_ANGLE = math.radians(10.0)


class DvlSettings(BaseModel):
    """The DVL's geometry, range limits and noise. Defaults: a 600 kHz-class bottom-tracking
    Janus DVL on a REMUS 100 hull (orders of magnitude of such units' datasheets; the
    individual values are assumed, each said below)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    enabled: bool = Field(True, description="whether the DVL produces messages at all")
    rate: float = Field(10.0, gt=0.0, le=50.0, description="Hz, ping rate (paper Sec. 3.3.2)")
    beam_angle: float = Field(
        math.radians(30.0),
        gt=0.0,
        le=math.radians(45.0),
        description="rad, angle of each beam from the transducer's z axis (30°, usual Janus)",
    )
    beam_azimuths: tuple[float, float, float, float] = Field(
        (math.radians(45.0), math.radians(135.0), math.radians(225.0), math.radians(315.0)),
        description=(
            "rad, azimuth of beams 1–4 about the transducer's z axis from its x axis towards "
            "y; beams 1 and 3, 2 and 4 must be opposite (Janus); default the 'X' layout"
        ),
    )
    mount_position: Vec3 = Field(
        (0.25, 0.0, 0.09),
        description=(
            "m, transducer position in the body (FRD) from the centre of buoyancy (assumed: "
            "in the belly ahead of the CB; the REMUS 100 hull radius is 0.095 m)"
        ),
    )
    mount_rotation: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description=(
            "rad, unknown misalignment of the instrument in the body: roll, pitch, yaw "
            "(zyx), each at most 10°"
        ),
    )
    min_altitude: float = Field(
        0.5, gt=0.0, description="m, lowest altitude of bottom lock (assumed, 600 kHz class)"
    )
    max_altitude: float = Field(
        80.0, gt=0.0, description="m, highest altitude of bottom lock (assumed, 600 kHz class)"
    )
    max_slant_range: float | None = Field(
        None,
        gt=0.0,
        description=(
            "m, farthest echo along a beam (the range gate and the ray cast's reach); "
            "null = max_altitude / cos(beam_angle)"
        ),
    )
    velocity_noise: float = Field(
        0.002,
        ge=0.0,
        description="m/s, per-beam velocity noise σ at rest (assumed, single ping)",
    )
    velocity_noise_fraction: float = Field(
        0.002,
        ge=0.0,
        description="per-beam velocity noise σ per m/s of transducer speed (assumed: 0.2 %)",
    )
    range_noise: float = Field(
        0.01, ge=0.0, description="m, slant range noise σ at zero range (assumed)"
    )
    range_noise_fraction: float = Field(
        0.005, ge=0.0, description="slant range noise σ per m of range (assumed: 0.5 %)"
    )

    @model_validator(mode="after")
    def _check(self) -> "DvlSettings":
        a = self.beam_azimuths
        for i, j in ((0, 2), (1, 3)):
            gap = math.remainder(a[j] - a[i] - math.pi, 2.0 * math.pi)
            if abs(gap) > 1e-6:
                raise ValueError(
                    f"beam_azimuths: beams {i + 1} and {j + 1} must be opposite (Janus), "
                    f"got {math.degrees(a[i]):.3f}° and {math.degrees(a[j]):.3f}°"
                )
        if abs(math.sin(a[1] - a[0])) < math.sin(math.radians(20.0)):
            raise ValueError(
                "beam_azimuths: the two beam pairs must be at least 20° apart, or the "
                "velocity across them is lost"
            )
        for name, angle in zip(("roll", "pitch", "yaw"), self.mount_rotation, strict=True):
            if abs(angle) > _SMALL_ANGLE:
                raise ValueError(
                    f"mount_rotation {name} is {math.degrees(angle):.2f}°; it models a small "
                    "misalignment, at most 10° (set beam_azimuths for a rotated layout)"
                )
        if self.min_altitude >= self.max_altitude:
            raise ValueError(
                f"min_altitude ({self.min_altitude} m) must be below max_altitude "
                f"({self.max_altitude} m)"
            )
        shortest = self.min_altitude / math.cos(self.beam_angle)
        if self.max_slant_range is not None and self.max_slant_range <= shortest:
            raise ValueError(
                f"max_slant_range ({self.max_slant_range} m) must exceed the shortest gate "
                f"range min_altitude / cos(beam_angle) = {shortest:.3f} m"
            )
        return self


class DvlParams(NamedTuple):
    """What :func:`dvl_measure` needs; from :func:`compile_dvl`."""

    beams: np.ndarray
    """(4, 3) unit beam directions in the instrument frame."""
    beams_body: np.ndarray
    """(4, 3) the same in the body frame (through the mount rotation)."""
    mount_position: np.ndarray
    """(3,) m, FRD from the CB."""
    sin_beam: float
    min_range: float
    """m, near end of the slant range gate."""
    max_range: float
    """m, far end of the gate and the ray cast's reach."""
    min_altitude: float
    max_altitude: float
    velocity_noise: float
    velocity_noise_fraction: float
    range_noise: float
    range_noise_fraction: float


def beam_directions(beam_angle: float, azimuths: tuple[float, ...]) -> np.ndarray:
    """(n, 3) unit beam vectors in the instrument frame (z down)."""
    a = np.asarray(azimuths, dtype=np.float64)
    s = math.sin(beam_angle)
    return np.column_stack((s * np.cos(a), s * np.sin(a), np.full(a.shape, math.cos(beam_angle))))


def compile_dvl(settings: DvlSettings) -> DvlParams:
    beams = beam_directions(settings.beam_angle, settings.beam_azimuths)
    mount = rotation(*settings.mount_rotation)  # instrument → body
    cos_beam = math.cos(settings.beam_angle)
    max_range = settings.max_slant_range
    if max_range is None:
        max_range = settings.max_altitude / cos_beam
    return DvlParams(
        beams=np.ascontiguousarray(beams),
        beams_body=np.ascontiguousarray(beams @ mount.T),
        mount_position=np.array(settings.mount_position, dtype=np.float64),
        sin_beam=math.sin(settings.beam_angle),
        min_range=settings.min_altitude / cos_beam,
        max_range=float(max_range),
        min_altitude=float(settings.min_altitude),
        max_altitude=float(settings.max_altitude),
        velocity_noise=float(settings.velocity_noise),
        velocity_noise_fraction=float(settings.velocity_noise_fraction),
        range_noise=float(settings.range_noise),
        range_noise_fraction=float(settings.range_noise_fraction),
    )


@jit
def _solve3(A: np.ndarray, b: np.ndarray) -> tuple[float, float, float, float]:
    """x of A x = b for a symmetric 3×3 A by cofactors, and trace(A⁻¹); det 0 → NaNs."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    c11 = A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]
    c12 = A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]
    c22 = A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if det == 0.0:
        return np.nan, np.nan, np.nan, np.nan
    # A symmetric: the cofactor matrix is too, and A⁻¹ = C / det
    x0 = (c00 * b[0] + c01 * b[1] + c02 * b[2]) / det
    x1 = (c01 * b[0] + c11 * b[1] + c12 * b[2]) / det
    x2 = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det
    return x0, x1, x2, (c00 + c11 + c22) / det


@jit
def dvl_measure(
    t: float,
    eta: np.ndarray,
    nu: np.ndarray,
    seabed: Seabed,
    params: DvlParams,
    rng: np.random.Generator,
    out: np.ndarray,
) -> None:
    """One ping at time t (s) of a vehicle at eta (6,), nu (6,) over the seabed, into out.

    ``out`` (:data:`SIZE`,) takes the message laid out as :data:`FIELDS`.
    """
    R = rotation_rows(eta[3], eta[4], eta[5])
    rm = params.mount_position
    # scratch on the stack: a ping allocates nothing
    origin = stack_array(3, np.float64)
    for k in range(3):
        origin[k] = eta[k] + R[k][0] * rm[0] + R[k][1] * rm[1] + R[k][2] * rm[2]
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    # over ground at the transducer: the seabed is still, so this is what the echoes see
    vt0 = u + q * rm[2] - r * rm[1]
    vt1 = v + r * rm[0] - p * rm[2]
    vt2 = w + p * rm[1] - q * rm[0]
    sigma_v = params.velocity_noise + params.velocity_noise_fraction * math.sqrt(
        vt0 * vt0 + vt1 * vt1 + vt2 * vt2
    )
    noise_v = stack_array(N_BEAMS_MAX, np.float64)
    noise_r = stack_array(N_BEAMS_MAX, np.float64)
    for i in range(N_BEAMS_MAX):
        noise_v[i] = rng.standard_normal()
    for i in range(N_BEAMS_MAX):
        noise_r[i] = rng.standard_normal()

    out[:] = np.nan
    out[T] = t
    direction = stack_array(3, np.float64)
    BtB = stack_array(9, np.float64).reshape((3, 3))
    Btm = stack_array(3, np.float64)
    G = stack_array(9, np.float64).reshape((3, 3))  # plane fit: rows (1, Δn, Δe), rhs Δd
    g = stack_array(3, np.float64)
    for j in range(3):
        Btm[j] = 0.0
        g[j] = 0.0
        for k in range(3):
            BtB[j, k] = 0.0
            G[j, k] = 0.0
    m = stack_array(N_BEAMS_MAX, np.float64)
    n_valid = 0
    for i in range(N_BEAMS_MAX):
        bb = params.beams_body[i]
        for k in range(3):
            direction[k] = R[k][0] * bb[0] + R[k][1] * bb[1] + R[k][2] * bb[2]
        s = ray_intersect(seabed, origin, direction, params.max_range)
        ok = s >= params.min_range and s <= params.max_range  # False for nan
        out[BEAM_VALID_1 + i] = 1.0 if ok else 0.0
        if not ok:
            continue
        n_valid += 1
        s_meas = s + (params.range_noise + params.range_noise_fraction * s) * noise_r[i]
        m[i] = bb[0] * vt0 + bb[1] * vt1 + bb[2] * vt2 + sigma_v * noise_v[i]
        out[RANGE_1 + i] = s_meas
        out[BEAM_VELOCITY_1 + i] = m[i]
        b = params.beams[i]
        for j in range(3):
            Btm[j] += b[j] * m[i]
            for k in range(3):
                BtB[j, k] += b[j] * b[k]
        dn = s_meas * direction[0]
        de = s_meas * direction[1]
        row = (1.0, dn, de)
        for j in range(3):
            g[j] += row[j] * s_meas * direction[2]
            for k in range(3):
                G[j, k] += row[j] * row[k]
    out[N_BEAMS] = n_valid
    out[VALID] = 0.0
    if n_valid < 3:
        return
    altitude, _, _, _ = _solve3(G, g)
    if np.isnan(altitude):  # hit points in a vertical plane: no plane fit
        altitude = g[0] / n_valid
    if not (params.min_altitude <= altitude <= params.max_altitude):
        return
    vx, vy, vz, trace_inv = _solve3(BtB, Btm)
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    sigma_b = params.velocity_noise + params.velocity_noise_fraction * speed
    out[VALID] = 1.0
    out[VX] = vx
    out[VY] = vy
    out[VZ] = vz
    out[ALTITUDE] = altitude
    out[FOM] = sigma_b * math.sqrt(trace_inv)
    if n_valid == N_BEAMS_MAX:
        out[ERROR_VELOCITY] = (m[0] + m[2] - m[1] - m[3]) / (2.0 * math.sqrt(2.0) * params.sin_beam)


@jit
def dvl_to_ned(msg: np.ndarray, phi: float, theta: float, psi: float) -> tuple[float, float, float]:
    """(v_n, v_e, v_d) m/s: the message's velocity turned into NED with a given attitude.

    The navigation unit passes its own attitude estimate. NaNs without bottom lock.
    """
    if msg[VALID] != 1.0:
        return np.nan, np.nan, np.nan
    R = rotation_rows(phi, theta, psi)
    vx, vy, vz = msg[VX], msg[VY], msg[VZ]
    return (
        R[0][0] * vx + R[0][1] * vy + R[0][2] * vz,
        R[1][0] * vx + R[1][1] * vy + R[1][2] * vz,
        R[2][0] * vx + R[2][1] * vy + R[2][2] * vz,
    )


@jit
def drop_beams(msg: np.ndarray, params: DvlParams, failed: np.ndarray) -> None:
    """Take the beams flagged in ``failed`` (4,) out of a message as if they had no echo:
    the velocity is solved again from the beams left (at least three), the plane fit's
    altitude kept; with fewer than three there is no bottom lock."""
    BtB = np.zeros((3, 3))
    Btm = np.zeros(3)
    n_valid = 0
    for i in range(N_BEAMS_MAX):
        if failed[i]:
            msg[BEAM_VALID_1 + i] = 0.0
            msg[RANGE_1 + i] = np.nan
            msg[BEAM_VELOCITY_1 + i] = np.nan
        if not msg[BEAM_VALID_1 + i]:
            continue
        n_valid += 1
        b = params.beams[i]
        for j in range(3):
            Btm[j] += b[j] * msg[BEAM_VELOCITY_1 + i]
            for k in range(3):
                BtB[j, k] += b[j] * b[k]
    msg[N_BEAMS] = n_valid
    if n_valid == N_BEAMS_MAX or not msg[VALID]:
        return
    msg[ERROR_VELOCITY] = np.nan
    if n_valid < 3:
        msg[VALID] = 0.0
        msg[VX] = msg[VY] = msg[VZ] = msg[ALTITUDE] = msg[FOM] = np.nan
        return
    vx, vy, vz, trace_inv = _solve3(BtB, Btm)
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    msg[VX], msg[VY], msg[VZ] = vx, vy, vz
    msg[FOM] = (params.velocity_noise + params.velocity_noise_fraction * speed) * math.sqrt(
        trace_inv
    )
