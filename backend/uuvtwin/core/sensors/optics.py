"""Light in the water: the dock's green light and daylight, as both optical sensors see them.

One model for both optical sensors (paper Secs. 3.4.3–3.4.4), so the camera and the
four-quadrant photodetector cannot disagree about how bright the light is at a given place.

**The dock light.** A green source (λ = 520 nm) on the dock's axis, shining out of the dock
toward an approaching vehicle with radiant intensity I (W/sr) inside a cone of half-angle
θ½; the cone's edge falls off smoothly (raised cosine over ``edge_width``) to zero at θ½,
as the beam of a real lamp behind a reflector does.

**Direct light** (Beer–Lambert): at range r and angle θ off the light's axis the irradiance
on a surface facing the light is

    E(r) = I · cone(θ) · e^(−c r) / r²,

with c the beam attenuation coefficient (absorption + scattering): every photon scattered
even slightly leaves the direct beam.

**Forward scatter.** Photons scattered at small angles still reach the receiver, from
directions near the source's. Two effects, both growing with range:

- the direct spot is blurred by a point-spread function whose angular σ grows as
  ``blur_rate`` · r (many small-angle deflections along the path);
- an aureole (glow) around the light: the share ``glow_fraction`` of the light scattered out
  of the beam but not yet absorbed, I · cone · (e^(−K_d r) − e^(−c r)) / r², arrives spread
  as a Gaussian of angular σ ``glow_width``. K_d stands in for the attenuation of that
  diffuse light, which is far smaller than c.

**Ambient light and backscatter.** Daylight enters at the surface with spectral irradiance
E₀ (W m⁻² nm⁻¹ at 520 nm) and decays with depth z as E_d(z) = E₀ e^(−K_d z). Looking
horizontally through open water, a camera sees no surface behind the light, only the light
the water itself scatters back toward it (the path radiance, or backscatter); its radiance
is ``backscatter_ratio`` · E_d(z) (W m⁻² sr⁻¹ nm⁻¹). This veil is the background the light
must outshine; it hides the light by contrast and by its shot noise, and it darkens with
depth as the paper's images do (Sec. 4.1).

**Why c = 0.15 /m.** Beam attenuation of green light is about 0.05–0.1 /m in clear oceanic
water and 0.2 to several /m in turbid coastal water; 0.15 /m is clear shelf water, where the
paper's 50 m hand-over to the camera is 7.5 attenuation lengths and its 30 m hand-over to
the photodetector 4.5. With the default light (30 W/sr) and the default sensors, at 25 m
depth in daylight, the light then sinks into the camera's noise at ≈ 51 m and into the
photodetector's at ≈ 34 m by physics alone (tests/test_camera.py and
tests/test_photodetector.py hold both, and show that they move with c). Between 45 m and
60 m the camera's signal falls thirtyfold: e^(−c·15 m) and the inverse square together.
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from uuvtwin.core._jit import jit

PLANCK = 6.62607015e-34
"""J s (exact, SI 2019)."""
LIGHT_SPEED = 299792458.0
"""m/s (exact)."""
ELEMENTARY_CHARGE = 1.602176634e-19
"""C (exact, SI 2019)."""
MIN_RANGE = 1e-3
"""m; closer than this the inverse-square law is clamped (the lamp is not a point there)."""


class WaterOptics(BaseModel):
    """Optical properties of the water at the light's wavelength (green, ≈ 520 nm)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    attenuation: float = Field(
        0.15,
        gt=0.0,
        description=(
            "1/m, beam attenuation coefficient c (Beer–Lambert) at 520 nm; 0.15: clear shelf "
            "water (clear ocean ≈ 0.05–0.1, turbid coast 0.2 to several)"
        ),
    )
    diffuse_attenuation: float = Field(
        0.08,
        gt=0.0,
        description=(
            "1/m, diffuse attenuation K_d of daylight with depth at 520 nm (Jerlov coastal "
            "type 1 ≈ 0.08); must be below c: scattered light is not lost"
        ),
    )
    surface_irradiance: float = Field(
        1.3,
        ge=0.0,
        description=(
            "W m⁻² nm⁻¹, daylight spectral irradiance just below the surface at 520 nm "
            "(sun high, clear sky ≈ 1.3; 0 = night)"
        ),
    )
    backscatter_ratio: float = Field(
        0.03,
        ge=0.0,
        description=(
            "1/sr, radiance of the water seen horizontally (its backscattered daylight) per "
            "unit downwelling irradiance; between upwelling (≈ 0.01) and downwelling radiance"
        ),
    )
    blur_rate: float = Field(
        1e-4,
        ge=0.0,
        description=(
            "rad/m, growth with range of the angular σ of the forward-scatter point-spread "
            "function of the direct light (0.1 mrad per m: 5 mrad at 50 m)"
        ),
    )
    glow_fraction: float = Field(
        0.05,
        ge=0.0,
        le=1.0,
        description=(
            "share of the light scattered out of the beam but not absorbed that arrives "
            "within the aureole around the light"
        ),
    )
    glow_width: float = Field(
        0.035,
        gt=0.0,
        description="rad, angular σ of the aureole around the light (≈ 2°)",
    )

    @model_validator(mode="after")
    def _diffuse_below_beam(self) -> "WaterOptics":
        if self.diffuse_attenuation >= self.attenuation:
            raise ValueError(
                f"diffuse_attenuation K_d ({self.diffuse_attenuation} /m) must be below the "
                f"beam attenuation c ({self.attenuation} /m): scattering takes light out of "
                "the beam without destroying it"
            )
        return self


class DockLight(BaseModel):
    """The green guide light on the dock (paper Sec. 3.4.4), pointing out of the dock."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    intensity: float = Field(
        30.0,
        ge=0.0,
        description=(
            "W/sr, radiant intensity on the beam's axis (≈ 25 W of green light into a 30° "
            "cone: a strong LED docking beacon)"
        ),
    )
    half_angle: float = Field(
        math.radians(30.0),
        gt=0.0,
        le=math.pi / 2,
        description="rad, half-angle of the beam cone; no light outside it",
    )
    edge_width: float = Field(
        math.radians(3.0),
        ge=0.0,
        description="rad, width of the cone's soft edge, inside the half-angle",
    )
    wavelength: float = Field(
        520e-9, gt=0.0, description="m, wavelength of the light (green, the paper's colour)"
    )
    source_diameter: float = Field(
        0.05, ge=0.0, description="m, diameter of the lamp's emitting face"
    )

    @model_validator(mode="after")
    def _edge_inside_cone(self) -> "DockLight":
        if self.edge_width > self.half_angle:
            raise ValueError(
                f"edge_width ({self.edge_width} rad) must not exceed half_angle "
                f"({self.half_angle} rad)"
            )
        return self


class OpticsParams(NamedTuple):
    """Water and light, as the sensor kernels take them; from :func:`compile_optics`."""

    attenuation: float
    """1/m, beam attenuation c."""
    diffuse_attenuation: float
    """1/m, K_d."""
    surface_irradiance: float
    """W m⁻² nm⁻¹ at the surface."""
    backscatter_ratio: float
    """1/sr."""
    blur_rate: float
    """rad/m."""
    glow_fraction: float
    glow_width: float
    """rad."""
    intensity: float
    """W/sr."""
    cos_half_angle: float
    cos_inner_angle: float
    """cos of the angle where the cone's soft edge begins."""
    half_angle: float
    """rad."""
    edge_width: float
    """rad."""
    wavelength: float
    """m."""
    source_diameter: float
    """m."""


def compile_optics(water: WaterOptics, light: DockLight) -> OpticsParams:
    """The kernel input for both optical sensors."""
    return OpticsParams(
        attenuation=float(water.attenuation),
        diffuse_attenuation=float(water.diffuse_attenuation),
        surface_irradiance=float(water.surface_irradiance),
        backscatter_ratio=float(water.backscatter_ratio),
        blur_rate=float(water.blur_rate),
        glow_fraction=float(water.glow_fraction),
        glow_width=float(water.glow_width),
        intensity=float(light.intensity),
        cos_half_angle=math.cos(light.half_angle),
        cos_inner_angle=math.cos(light.half_angle - light.edge_width),
        half_angle=float(light.half_angle),
        edge_width=float(light.edge_width),
        wavelength=float(light.wavelength),
        source_diameter=float(light.source_diameter),
    )


@jit
def photon_energy(wavelength: float) -> float:
    """J per photon of that wavelength (m)."""
    return PLANCK * LIGHT_SPEED / wavelength


@jit
def cone_factor(cos_off_axis: float, p: OpticsParams) -> float:
    """Share of the on-axis intensity at cos(angle off the light's axis): 1 in the core,
    a raised-cosine fall in the soft edge, 0 outside the cone (and behind the lamp)."""
    if cos_off_axis >= p.cos_inner_angle:
        return 1.0
    if cos_off_axis <= p.cos_half_angle:
        return 0.0
    angle = math.acos(min(max(cos_off_axis, -1.0), 1.0))
    s = (p.half_angle - angle) / p.edge_width  # 0 at the rim, 1 where the core begins
    return 0.5 - 0.5 * math.cos(math.pi * s)


@jit
def light_geometry(
    point: np.ndarray, light_pos: np.ndarray, light_axis: np.ndarray
) -> tuple[float, float]:
    """(range m, cos of the angle off the light's axis) of a point seen from the light.

    ``light_axis`` need not be a unit vector; all vectors are NED (3,).
    """
    dx = point[0] - light_pos[0]
    dy = point[1] - light_pos[1]
    dz = point[2] - light_pos[2]
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    a = math.sqrt(light_axis[0] ** 2 + light_axis[1] ** 2 + light_axis[2] ** 2)
    if r <= 0.0 or a <= 0.0:
        return max(r, MIN_RANGE), 1.0
    cos_off = (dx * light_axis[0] + dy * light_axis[1] + dz * light_axis[2]) / (r * a)
    return max(r, MIN_RANGE), cos_off


@jit
def direct_irradiance(r: float, cone: float, p: OpticsParams) -> float:
    """W/m² of unscattered light at range r (m) facing the light: I·cone·e^(−cr)/r²."""
    return p.intensity * cone * math.exp(-p.attenuation * r) / (r * r)


@jit
def glow_irradiance(r: float, cone: float, p: OpticsParams) -> float:
    """W/m² arriving in the aureole: the scattered, unabsorbed share that stays near the
    light's direction, glow_fraction · I · cone · (e^(−K_d r) − e^(−c r)) / r²."""
    scattered = math.exp(-p.diffuse_attenuation * r) - math.exp(-p.attenuation * r)
    return p.glow_fraction * p.intensity * cone * max(scattered, 0.0) / (r * r)


@jit
def blur_angle(r: float, p: OpticsParams) -> float:
    """rad, angular σ of the forward-scatter blur of the direct light after r metres."""
    return p.blur_rate * r


@jit
def source_angle(r: float, p: OpticsParams) -> float:
    """rad, σ of a Gaussian with the second moment of the lamp's uniform disc at range r
    (a disc of angular radius ρ has σ = ρ/2)."""
    return 0.25 * p.source_diameter / r


@jit
def ambient_radiance(depth: float, p: OpticsParams) -> float:
    """W m⁻² sr⁻¹ nm⁻¹, spectral radiance of the water seen horizontally at ``depth`` (m,
    positive down; above the surface counts as the surface)."""
    z = max(depth, 0.0)
    return p.backscatter_ratio * p.surface_irradiance * math.exp(-p.diffuse_attenuation * z)


@jit
def mounted_position(
    body_pos_ned: np.ndarray, R_body_to_ned: np.ndarray, offset_body: np.ndarray
) -> np.ndarray:
    """NED of a sensor mounted at ``offset_body`` (FRD, m) on a body at ``body_pos_ned``."""
    out = np.empty(3)
    for i in range(3):
        out[i] = body_pos_ned[i] + (
            R_body_to_ned[i, 0] * offset_body[0]
            + R_body_to_ned[i, 1] * offset_body[1]
            + R_body_to_ned[i, 2] * offset_body[2]
        )
    return out
