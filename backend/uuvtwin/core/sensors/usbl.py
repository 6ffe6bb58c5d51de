"""Ultra-short baseline acoustic positioning: transceiver on the dock, transponder on the UUV.

Paper Sec. 3.4.2, Fig. 9, eqs. 35–37, read correctly: the transceiver interrogates, the
vehicle's transponder replies after a fixed turnaround, and

- the slant range l comes from the round-trip time, T = 2R/c + turnaround; the unit
  converts the measured T back with its nominal sound speed, l = c_nom (T − turnaround)/2;
- φ_x, φ_y are the **phase differences** of the reply across the x- and y-axis element pairs
  of spacing d (the paper calls them angles): φ_x = 2π d cos α_x / λ, with α_x the angle
  between the line of sight and the array's x axis; the unit inverts them with its nominal
  wavelength, so x = l cos α_x = λ l φ_x / (2π d) (eq. 35), y likewise (eq. 36) and
  z = √(l² − x² − y²) (eq. 37), the root in front of the array (a planar array cannot
  tell front from back). Phases are measured modulo 2π, so they are wrapped into (−π, π];
  with d ≤ λ/2 (enforced) that loses nothing.

**The array's axes.** The paper's array has its z axis down, towards the seabed. A dock at
25 m sees the approaching vehicle at its own depth, on that array's horizon, where
z = √(l² − x² − y²) is ill-conditioned (a 0.3 % error in the direction cosine makes tens of
metres of z at 500 m) and the phase sits at ±π, on the wrap. The default mounting therefore
pitches the array by −90° so that its z axis looks out of the dock's mouth, along −x of the
dock frame, where the approach path is; ``mount_attitude = (0, 0, 0)`` is the paper's
z-down array. ``tests/test_usbl.py`` shows both.

Frames: the array frame's attitude in the dock frame is ``mount_attitude`` (roll, pitch,
yaw, zyx), its origin ``mount_offset`` (dock frame). The dock frame (see
:mod:`uuvtwin.core.sensors.dock`) has its origin at the entry centre, x along the dock's
axis, y to its right, z down; it follows the dock's sway. The message gives the fix in the
dock frame (relative to the entry centre: what docking needs) and in NED, placed with the
dock's **surveyed** position and its current heading (a dock's transceiver carries a
compass; it cannot know how far its mooring has swung), so the NED fix carries the sway.

**Noise.** Phase σ_φ = phase_noise (1 + R / phase_noise_range): the phase of a matched
filter's output scatters as 1/√SNR, and spherical spreading makes SNR ∝ 1/R², so σ_φ grows
linearly at long range, over a floor (calibration, multipath) at short range. Timing σ_t on
the round trip. With probability ``outlier_probability`` the detector takes a multipath
arrival: the range is longer by a uniform draw in [0, outlier_magnitude] and each phase is
off by a uniform draw in ±outlier_phase. A call draws three standard normals (time, phase
x, phase y) then four uniforms (outlier?, its range, its phase x, its phase y), whether or
not it is valid, so the stream does not depend on the geometry.

**Latency.** The fix refers to the interrogation time t and to the transponder position
passed in, taken as the reply point; it is delivered at t + 2R/c + turnaround. (The real
reply leaves at t + R/c + turnaround: at 1.5 m/s and 1000 m the vehicle has moved 1.0 m by
then. A caller that wants it exactly passes the position at that instant; R from the
previous fix is good enough.) At 1000 m the round trip (1.34 s) is longer than the 1 Hz
period: a real system lengthens its cycle, the caller decides.
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from uuvtwin.core._jit import jit
from uuvtwin.core.sensors.dock import DockParams, dock_to_ned, ned_to_dock
from uuvtwin.core.vehicle.dynamics import rotation

FIELDS: tuple[str, ...] = (
    "t",
    "valid",
    "t_delivered",
    "range",
    "phase_x",
    "phase_y",
    "x",
    "y",
    "z",
    "n",
    "e",
    "d",
    "bearing",
    "elevation",
    "outlier",
)
"""USBL message: t (s, interrogation: the time the fix refers to), valid, t_delivered (s, the
reply's arrival), slant range (m), phase differences φ_x, φ_y (rad, wrapped), the
transponder's position in the dock frame x, y, z (m, from the entry centre), in NED n, e, d
(m, placed with the dock's surveyed position), bearing (rad, [0, 2π), clockwise from north,
of the fix seen from the entry centre), elevation (rad, above the horizontal), outlier (1
when the fix came from a multipath arrival; simulation truth, no device reports it)."""
(
    T,
    VALID,
    T_DELIVERED,
    RANGE,
    PHASE_X,
    PHASE_Y,
    X,
    Y,
    Z,
    N,
    E,
    D,
    BEARING,
    ELEVATION,
    OUTLIER,
) = range(len(FIELDS))
DOCK_FRAME = slice(X, Z + 1)
NED = slice(N, D + 1)
SIZE = len(FIELDS)

Vec3 = tuple[float, float, float]


class UsblSettings(BaseModel):
    """The USBL's acoustics, noise and mounting. Defaults: a mid-frequency (19–34 kHz band)
    USBL of the paper's 1000 m reach; the noise is set for ≈ 0.36 % of slant range RMS at
    500 m, within the 0.1–1 % that commercial USBL systems quote (assumed)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    enabled: bool = Field(True, description="whether the USBL produces fixes at all")
    rate: float = Field(1.0, gt=0.0, le=10.0, description="Hz, interrogation rate (assumed)")
    sound_speed: float = Field(
        1500.0, gt=1300.0, lt=1700.0, description="m/s, speed of sound in the water"
    )
    nominal_sound_speed: float = Field(
        1500.0,
        gt=1300.0,
        lt=1700.0,
        description="m/s, the speed of sound the unit assumes (set apart from sound_speed "
        "for a scale error)",
    )
    turnaround: float = Field(
        0.01,
        ge=0.0,
        description="s, the transponder's fixed reply delay, known to the unit (assumed)",
    )
    carrier_frequency: float = Field(
        25e3, gt=0.0, description="Hz, carrier of the reply (mid-frequency band)"
    )
    element_spacing: float = Field(
        0.03,
        gt=0.0,
        description="m, spacing d of each element pair (half a wavelength at 25 kHz, 1500 m/s)",
    )
    phase_noise: float = Field(
        0.004, ge=0.0, description="rad, phase difference noise σ at short range (assumed)"
    )
    phase_noise_range: float = Field(
        500.0,
        gt=0.0,
        description="m, range at which the phase noise σ has doubled (σ_φ = σ0 (1 + R/r0))",
    )
    timing_noise: float = Field(
        20e-6, ge=0.0, description="s, round-trip time noise σ (assumed; 1.5 cm of range)"
    )
    max_range: float = Field(1000.0, gt=0.0, description="m, reach (paper Sec. 3.4.2)")
    outlier_probability: float = Field(
        0.01, ge=0.0, le=1.0, description="chance that a fix comes from a multipath arrival"
    )
    outlier_magnitude: float = Field(
        30.0, ge=0.0, description="m, largest extra range of a multipath arrival (assumed)"
    )
    outlier_phase: float = Field(
        0.3, ge=0.0, le=math.pi, description="rad, largest phase error of a multipath arrival"
    )
    mount_offset: Vec3 = Field(
        (0.0, 0.0, -0.6),
        description="m, the transceiver in the dock frame (assumed: on the funnel's top rim)",
    )
    mount_attitude: Vec3 = Field(
        (0.0, -math.pi / 2.0, 0.0),
        description=(
            "rad, roll, pitch, yaw (zyx) of the array axes in the dock frame; default: z "
            "looking out of the dock's mouth; (0, 0, 0): z down as in the paper's Fig. 9"
        ),
    )

    @model_validator(mode="after")
    def _check(self) -> "UsblSettings":
        half_wavelength = 0.5 * self.nominal_sound_speed / self.carrier_frequency
        if self.element_spacing > half_wavelength * (1.0 + 1e-9):
            raise ValueError(
                f"element_spacing ({self.element_spacing} m) must be at most half a wavelength "
                f"({half_wavelength:.5f} m at {self.carrier_frequency:g} Hz): wider pairs make "
                "the phase ambiguous and this model does not resolve it"
            )
        return self


class UsblParams(NamedTuple):
    """What :func:`usbl_measure` needs; from :func:`compile_usbl`."""

    sound_speed: float
    nominal_sound_speed: float
    turnaround: float
    wavenumber_spacing: float
    """2π d / λ with the true λ: phase per unit direction cosine."""
    nominal_wavenumber_spacing: float
    """2π d / λ with the unit's λ."""
    phase_noise: float
    phase_noise_range: float
    timing_noise: float
    max_range: float
    outlier_probability: float
    outlier_magnitude: float
    outlier_phase: float
    mount_offset: np.ndarray
    """(3,) m, dock frame."""
    mount_rotation: np.ndarray
    """(3, 3) array → dock frame."""
    surveyed_north: float
    surveyed_east: float
    surveyed_down: float
    """m, NED of the dock's entry centre as surveyed."""


def compile_usbl(settings: UsblSettings, dock: DockParams) -> UsblParams:
    """The kernel input; ``dock`` gives the surveyed position the NED fix is placed from."""
    d = settings.element_spacing
    f = settings.carrier_frequency
    return UsblParams(
        sound_speed=float(settings.sound_speed),
        nominal_sound_speed=float(settings.nominal_sound_speed),
        turnaround=float(settings.turnaround),
        wavenumber_spacing=2.0 * math.pi * d * f / settings.sound_speed,
        nominal_wavenumber_spacing=2.0 * math.pi * d * f / settings.nominal_sound_speed,
        phase_noise=float(settings.phase_noise),
        phase_noise_range=float(settings.phase_noise_range),
        timing_noise=float(settings.timing_noise),
        max_range=float(settings.max_range),
        outlier_probability=float(settings.outlier_probability),
        outlier_magnitude=float(settings.outlier_magnitude),
        outlier_phase=float(settings.outlier_phase),
        mount_offset=np.array(settings.mount_offset, dtype=np.float64),
        mount_rotation=np.ascontiguousarray(rotation(*settings.mount_attitude)),
        surveyed_north=dock.north,
        surveyed_east=dock.east,
        surveyed_down=dock.down,
    )


@jit
def wrap_phase(phase: float) -> float:
    """The phase in (−π, π], as a phase comparator reads it."""
    # identity on (−π, π] itself, so an in-range phase keeps every bit
    return phase - 2.0 * math.pi * math.ceil((phase - math.pi) / (2.0 * math.pi))


@jit
def usbl_measure(
    t: float,
    vehicle_ned: np.ndarray,
    dock_pose: tuple[float, float, float, float],
    params: UsblParams,
    rng: np.random.Generator,
    out: np.ndarray,
) -> None:
    """One interrogation at time t (s) into out (:data:`SIZE`,), laid out as :data:`FIELDS`.

    ``vehicle_ned`` (3,) m is the transponder's NED position at the reply (see the module's
    note on latency); ``dock_pose`` = (north, east, down, heading) of the dock now, from
    :func:`~uuvtwin.core.sensors.dock.dock_pose`.
    """
    north, east, down, heading = dock_pose
    xd, yd, zd = ned_to_dock(
        vehicle_ned[0], vehicle_ned[1], vehicle_ned[2], north, east, down, heading
    )
    M = params.mount_rotation
    o = params.mount_offset
    rx = xd - o[0]
    ry = yd - o[1]
    rz = zd - o[2]
    ax = M[0, 0] * rx + M[1, 0] * ry + M[2, 0] * rz  # Mᵀ: dock → array
    ay = M[0, 1] * rx + M[1, 1] * ry + M[2, 1] * rz
    az = M[0, 2] * rx + M[1, 2] * ry + M[2, 2] * rz
    r_true = math.sqrt(ax * ax + ay * ay + az * az)

    n_time = rng.standard_normal()
    n_phase_x = rng.standard_normal()
    n_phase_y = rng.standard_normal()
    u_outlier = rng.random()
    u_range = rng.random()
    u_phase_x = rng.random()
    u_phase_y = rng.random()

    out[:] = np.nan
    out[T] = t
    out[VALID] = 0.0
    out[OUTLIER] = 0.0
    if not (0.0 < r_true <= params.max_range):
        return
    round_trip = 2.0 * r_true / params.sound_speed + params.turnaround
    measured = round_trip + params.timing_noise * n_time
    sigma_phase = params.phase_noise * (1.0 + r_true / params.phase_noise_range)
    phase_x = params.wavenumber_spacing * ax / r_true + sigma_phase * n_phase_x
    phase_y = params.wavenumber_spacing * ay / r_true + sigma_phase * n_phase_y
    outlier = u_outlier < params.outlier_probability
    if outlier:
        measured += 2.0 * params.outlier_magnitude * u_range / params.sound_speed
        phase_x += params.outlier_phase * (2.0 * u_phase_x - 1.0)
        phase_y += params.outlier_phase * (2.0 * u_phase_y - 1.0)
    phase_x = wrap_phase(phase_x)
    phase_y = wrap_phase(phase_y)

    slant = 0.5 * params.nominal_sound_speed * (measured - params.turnaround)
    x = slant * phase_x / params.nominal_wavenumber_spacing  # eq. 35
    y = slant * phase_y / params.nominal_wavenumber_spacing  # eq. 36
    z = math.sqrt(max(slant * slant - x * x - y * y, 0.0))  # eq. 37
    px = M[0, 0] * x + M[0, 1] * y + M[0, 2] * z + o[0]
    py = M[1, 0] * x + M[1, 1] * y + M[1, 2] * z + o[1]
    pz = M[2, 0] * x + M[2, 1] * y + M[2, 2] * z + o[2]
    n, e, d = dock_to_ned(
        px, py, pz, params.surveyed_north, params.surveyed_east, params.surveyed_down, heading
    )

    out[VALID] = 1.0
    out[T_DELIVERED] = t + round_trip
    out[RANGE] = slant
    out[PHASE_X] = phase_x
    out[PHASE_Y] = phase_y
    out[X] = px
    out[Y] = py
    out[Z] = pz
    out[N] = n
    out[E] = e
    out[D] = d
    bearing = heading + math.atan2(py, px)
    out[BEARING] = bearing - 2.0 * math.pi * math.floor(bearing / (2.0 * math.pi))
    out[ELEVATION] = math.atan2(-pz, math.hypot(px, py))
    out[OUTLIER] = 1.0 if outlier else 0.0
