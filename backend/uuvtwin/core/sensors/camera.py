"""The CCD camera in the nose: a synthetic image of the dock's light (paper Secs. 3.3.3, 3.4.3).

The paper renders its camera in Unity; here the image is synthesised from the physics in
:mod:`uuvtwin.core.sensors.optics`, so the light fades with range, blurs with scatter and
finally sinks into the sensor's noise by itself, with no rule "visible below 50 m".

The image is one channel, 8 bits: the **green channel** of an RGB sensor, the one the green
dock light (520 nm) shows in. What goes into a pixel, in electrons:

- **background**: the water's backscattered daylight (optics.ambient_radiance, over the green
  channel's band) through the lens, the same in every pixel (no vignetting);
- **the light**: a pinhole projection (principal point at the image centre,
  f = (W/2)/tan(hfov/2)) of the lamp at the camera frame's (x forward, y right, z down)
  direction (x, y, z): u = c_x + f_x y/x, v = c_y + f_y z/x; its power E·A_aperture (E the
  direct irradiance, zero behind the camera or outside the beam cone) spread as a Gaussian of
  σ² = σ_lens² + f²(σ_scatter(r)² + σ_source(r)²), integrated over each pixel; the aureole
  (glow) around it, a wider Gaussian;
- **marine snow**: a Poisson number of small bright specks per frame, each a Gaussian of
  sub-pixel σ and a peak 10–35 % above the background (particles scatter the daylight a
  little more than the water), that the image navigation must reject.

Then the sensor: saturation at the full well, shot noise (variance = signal) and read noise
as a Gaussian of variance signal + σ_read², the gain to DN, the dark level, rounding and
clipping to 0–255. Exposure is fixed (no auto-exposure), so the picture darkens with depth
as the paper's does (Sec. 4.1).

**Speed.** Only a region of interest around the light is rendered pixel by pixel; there the
signal is at least ``ROI_EPSILON`` DN above the background. Everywhere else the background is
uniform, and its pixels are drawn from their exact 8-bit distribution (rounded, clipped
Gaussian) by inverse-CDF lookup of a 16-bit uniform per pixel (of which most pixels need
only the high byte: compiled passes look the high bytes up, by comparing them with the few
cells where the DN steps up, 32 or 64 pixels at a time, and list the few pixels that need
their low byte too), several times faster than drawing a normal per pixel. Probabilities
below 2⁻¹⁶ per pixel are lost that way, i.e. the Gaussian's tails beyond ≈ 4.3 σ; a real
sensor's tails are not Gaussian anyway. The normals of the region of interest and of the
snow's pixels have the same resolution: the 2¹⁶ equally likely quantiles of the standard
normal, looked up by a 16-bit uniform. The region of interest, its snow and the snow outside
it are exposed and converted to DN in one compiled pass (:func:`_expose`), as numpy would
compute them, sum for sum.
``region_of_interest=False`` renders the same image the straightforward way (the baseline of
bench/bench_camera.py; with ``noise=False`` both give the same expected image to within
1 DN, tested).
"""

import math
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator
from scipy.special import ndtr, ndtri

from uuvtwin.core._jit import jit, jit_inline
from uuvtwin.core.sensors.optics import (
    OpticsParams,
    ambient_radiance,
    blur_angle,
    cone_factor,
    direct_irradiance,
    glow_irradiance,
    light_geometry,
    photon_energy,
    source_angle,
)
from uuvtwin.core.vehicle.dynamics import rotation

Vec3 = tuple[float, float, float]

ROI_EPSILON = 0.02
"""DN; beyond the region of interest the light adds less than this to any pixel."""
_LUT_BITS = 16
_NORMAL_QUANTILES = ndtri((np.arange(1 << _LUT_BITS) + 0.5) / (1 << _LUT_BITS))
"""The standard normal's 2¹⁶ quantiles of equal probability: a normal draw by lookup of a
16-bit uniform, at the background's resolution, about three times faster than
``standard_normal``."""


class ImageNavSettings(BaseModel):
    """The image navigation pipeline (paper Sec. 3.4.3): Otsu, small-area removal, centroid."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    smoothing_sigma: float = Field(
        1.0,
        ge=0.0,
        le=5.0,
        description=(
            "px, σ of the Gaussian smoothing before Otsu's threshold (0 = none); about the "
            "blur of a distant light, so it sharpens the light's contrast against the noise"
        ),
    )
    min_area: int = Field(
        40,
        ge=1,
        description=(
            "px, smallest connected area above the noise floor kept as the light; marine snow "
            "is smaller (at most 23 px in 1000 default frames), the default light is ≈ 100 px "
            "at 45 m, 290 px at 30 m"
        ),
    )
    noise_k: float = Field(
        5.0,
        gt=0.0,
        description=(
            "threshold floor in σ of the smoothed background: Otsu splits pure noise when "
            "the light is faint or absent, so the threshold is never below "
            "background + noise_k·σ (at 5σ a frame of pure noise almost never has a bright "
            "area the size of min_area)"
        ),
    )


class CameraSettings(BaseModel):
    """The nose camera: geometry, sensor and the marine snow in front of it."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    width: int = Field(640, ge=16, le=4096, description="px, image width")
    height: int = Field(480, ge=16, le=4096, description="px, image height")
    hfov: float = Field(
        math.radians(60.0),
        gt=0.0,
        lt=math.radians(170.0),
        description="rad, horizontal field of view (full angle)",
    )
    vfov: float | None = Field(
        None,
        gt=0.0,
        lt=math.radians(170.0),
        description=(
            "rad, vertical field of view (full angle); null: from the aspect ratio with "
            "square pixels, 2·atan(H/W·tan(hfov/2)) (46.8° for 640×480 at 60°)"
        ),
    )
    mount_offset: Vec3 = Field(
        (0.55, 0.0, 0.04),
        description=(
            "m, FRD position of the lens on the body (REMUS 100 nose tip is 0.61 m ahead of "
            "the centre of buoyancy; the camera sits just behind it, below the photodetector)"
        ),
    )
    mount_rotation: Vec3 = Field(
        (0.0, 0.0, 0.0),
        description=(
            "rad, roll, pitch, yaw (zyx) of the camera frame from the body frame; zero: "
            "looking along the body x axis, image right = body y, image down = body z"
        ),
    )
    capture_rate: float = Field(
        25.0, gt=0.0, le=50.0, description="Hz, image capture (paper: 25 Hz; each costs ~2 ms)"
    )
    message_rate: float = Field(
        10.0, gt=0.0, le=50.0, description="Hz, navigation messages (paper: 10 Hz, UDP port 8082)"
    )
    pixel_pitch: float = Field(
        5.6e-6, gt=0.0, description="m, pixel size (a VGA 1/4-inch-class sensor)"
    )
    f_number: float = Field(2.0, gt=0.0, description="lens f-number (focal length / aperture)")
    quantum_efficiency: float = Field(
        0.4,
        gt=0.0,
        le=1.0,
        description="electrons per photon at 520 nm in the green channel, Bayer filter included",
    )
    band_width: float = Field(
        100.0, gt=0.0, description="nm, width of the green channel's passband (for daylight)"
    )
    exposure: float = Field(
        7.5e-4,
        gt=0.0,
        description=(
            "s, fixed exposure time; 0.75 ms puts daylit water at the surface just below "
            "the full well with the default water, so the image is never blank white"
        ),
    )
    gain: float = Field(0.0125, gt=0.0, description="DN per electron (the full well spans 250 DN)")
    read_noise: float = Field(10.0, ge=0.0, description="electrons rms, read noise")
    dark_level: float = Field(
        8.0, ge=0.0, le=64.0, description="DN, black level of the output with no light"
    )
    full_well: float = Field(
        20000.0, gt=0.0, description="electrons a pixel holds (a 5.6 µm CCD pixel)"
    )
    lens_blur: float = Field(
        0.7, ge=0.0, description="px, σ of the lens and pixel crosstalk point-spread function"
    )
    snow_per_frame: float = Field(
        20.0, ge=0.0, description="mean number of marine-snow specks per frame (Poisson)"
    )
    snow_sigma_min: float = Field(0.4, gt=0.0, description="px, smallest speck σ")
    snow_sigma_max: float = Field(0.8, gt=0.0, le=3.0, description="px, largest speck σ")
    snow_contrast_min: float = Field(
        0.1,
        ge=0.0,
        description=(
            "a speck's peak signal over the background's, lowest: marine snow scatters the "
            "daylight somewhat more than the water around it"
        ),
    )
    snow_contrast_max: float = Field(
        0.35, ge=0.0, description="a speck's peak signal over the background's, highest"
    )
    navigation: ImageNavSettings = Field(
        default_factory=ImageNavSettings, description="the image navigation pipeline"
    )

    @model_validator(mode="after")
    def _check_ranges(self) -> "CameraSettings":
        if self.snow_sigma_min > self.snow_sigma_max:
            raise ValueError(
                f"snow_sigma_min ({self.snow_sigma_min} px) must not exceed snow_sigma_max "
                f"({self.snow_sigma_max} px)"
            )
        if self.snow_contrast_min > self.snow_contrast_max:
            raise ValueError(
                f"snow_contrast_min ({self.snow_contrast_min}) must not exceed "
                f"snow_contrast_max ({self.snow_contrast_max})"
            )
        return self


class CameraGeometry(NamedTuple):
    """Pinhole and radiometry derived once from the settings."""

    width: int
    height: int
    fx: float
    """px, focal length for the horizontal axis, (W/2)/tan(hfov/2)."""
    fy: float
    """px, for the vertical axis, (H/2)/tan(vfov/2)."""
    cx: float
    """px, principal point: the image centre in pixel-index coordinates, (W − 1)/2."""
    cy: float
    aperture_area: float
    """m², of the entrance pupil, π/4·(f/N)²."""
    pixel_etendue: float
    """m² sr, aperture area × solid angle of one pixel, for the background."""
    R_cam_to_body: np.ndarray
    """(3, 3) the mount rotation."""


def vertical_fov(settings: CameraSettings) -> float:
    """rad, the vertical field of view (set, or from the aspect ratio with square pixels)."""
    if settings.vfov is not None:
        return settings.vfov
    return 2.0 * math.atan(settings.height / settings.width * math.tan(0.5 * settings.hfov))


def camera_geometry(settings: CameraSettings) -> CameraGeometry:
    """Focal lengths, principal point, aperture and étendue of the camera."""
    fx = 0.5 * settings.width / math.tan(0.5 * settings.hfov)
    fy = 0.5 * settings.height / math.tan(0.5 * vertical_fov(settings))
    focal_m = fx * settings.pixel_pitch
    aperture = math.pi / 4.0 * (focal_m / settings.f_number) ** 2
    pixel_solid_angle = 1.0 / (fx * fy)  # sr: fx, fy are pixels per radian at the centre
    return CameraGeometry(
        width=settings.width,
        height=settings.height,
        fx=fx,
        fy=fy,
        cx=0.5 * (settings.width - 1),
        cy=0.5 * (settings.height - 1),
        aperture_area=aperture,
        pixel_etendue=aperture * pixel_solid_angle,
        R_cam_to_body=rotation(*settings.mount_rotation),
    )


def electrons_per_joule(settings: CameraSettings, optics: OpticsParams) -> float:
    """Electrons collected per joule of 520 nm light reaching the aperture."""
    return settings.quantum_efficiency / photon_energy(optics.wavelength)


def background_electrons(
    depth: float,
    settings: CameraSettings,
    optics: OpticsParams,
    geom: CameraGeometry | None = None,
) -> float:
    """Mean electrons per pixel from the water's backscattered daylight at ``depth`` (m)."""
    geom = camera_geometry(settings) if geom is None else geom
    radiance = ambient_radiance(depth, optics) * settings.band_width  # W m⁻² sr⁻¹
    return radiance * geom.pixel_etendue * settings.exposure * electrons_per_joule(settings, optics)


class LightSpot(NamedTuple):
    """The light as the sensor receives it in one exposure (electrons, pixels)."""

    u: float
    """px, projected centre, pixel-index coordinates."""
    v: float
    direct: float
    """electrons in the direct spot."""
    sigma_u: float
    """px, σ of the direct spot along u."""
    sigma_v: float
    glow: float
    """electrons in the aureole."""
    glow_sigma_u: float
    glow_sigma_v: float


@jit
def _radiometry(
    cam: np.ndarray, light_pos: np.ndarray, light_axis: np.ndarray, p: OpticsParams
) -> tuple[float, float, float, float, float, float, float]:
    """What the optics give the light spot, in one call from Python: range (m), cone factor,
    direct and glow irradiance (W/m²), blur and source angles (rad), photon energy (J)."""
    r, cos_off = light_geometry(cam, light_pos, light_axis)
    cone = cone_factor(cos_off, p)
    return (
        r,
        cone,
        direct_irradiance(r, cone, p),
        glow_irradiance(r, cone, p),
        blur_angle(r, p),
        source_angle(r, p),
        photon_energy(p.wavelength),
    )


def light_spot(
    camera_pos_ned: np.ndarray,
    R_body_to_ned: np.ndarray,
    light_pos_ned: np.ndarray,
    light_axis_ned: np.ndarray,
    settings: CameraSettings,
    optics: OpticsParams,
    geom: CameraGeometry | None = None,
) -> LightSpot | None:
    """Where the light lands and how much of it, or None when none reaches the sensor
    (behind the camera or outside the beam cone)."""
    g = camera_geometry(settings) if geom is None else geom
    cam = np.asarray(camera_pos_ned, dtype=float)
    rel = np.asarray(light_pos_ned, dtype=float) - cam
    R_cam_to_ned = np.asarray(R_body_to_ned, dtype=float) @ g.R_cam_to_body
    x, y, z = R_cam_to_ned.T @ rel
    r, cone, direct_e, glow_e, blur, source, photon = _radiometry(
        cam, np.asarray(light_pos_ned, float), np.asarray(light_axis_ned, float), optics
    )
    if x <= 0.0 or cone <= 0.0:
        return None
    incidence = x / r  # the aperture is seen at an angle: its projected area
    to_e = g.aperture_area * incidence * settings.exposure * (settings.quantum_efficiency / photon)
    direct = direct_e * to_e
    glow = glow_e * to_e
    ang2 = blur**2 + source**2
    lens2 = settings.lens_blur**2
    glow2 = ang2 + optics.glow_width**2
    return LightSpot(
        u=g.cx + g.fx * y / x,
        v=g.cy + g.fy * z / x,
        direct=direct,
        sigma_u=math.sqrt(lens2 + g.fx * g.fx * ang2),
        sigma_v=math.sqrt(lens2 + g.fy * g.fy * ang2),
        glow=glow,
        glow_sigma_u=math.sqrt(lens2 + g.fx * g.fx * glow2),
        glow_sigma_v=math.sqrt(lens2 + g.fy * g.fy * glow2),
    )


def _reach(total: float, sigma_u: float, sigma_v: float, eps_e: float) -> tuple[float, float]:
    """Half-widths (px) beyond which a Gaussian of ``total`` electrons adds < eps_e a pixel."""
    peak = total / (2.0 * math.pi * sigma_u * sigma_v)
    if peak <= eps_e:
        return 0.0, 0.0
    k = math.sqrt(2.0 * math.log(peak / eps_e))
    return k * sigma_u + 1.0, k * sigma_v + 1.0


class SpotShares(NamedTuple):
    """The light spot over a block of pixels, as the kernels take it: each component's
    electrons and its shares by row and by column (the Gaussians are separable)."""

    direct: float
    direct_rows: np.ndarray
    direct_cols: np.ndarray
    glow: float
    glow_rows: np.ndarray
    glow_cols: np.ndarray


_NO_SHARES = np.zeros(0)


def _spot_shares(spot: LightSpot | None, row0: int, col0: int, rows: int, cols: int) -> SpotShares:
    """The spot's shares over ``rows`` × ``cols`` pixels from image pixel (row0, col0): of
    each unit 1-D Gaussian, the share in each pixel (pixel i spans [i − ½, i + ½]), all four
    from one ``ndtr`` of their pixel edges. A component that brings no light (or no spot)
    gets none, and adds nothing."""
    if spot is None:
        return SpotShares(0.0, _NO_SHARES, _NO_SHARES, 0.0, _NO_SHARES, _NO_SHARES)
    axes = []  # (first pixel, count, centre, σ) of each share
    for total, su, sv in (
        (spot.direct, spot.sigma_u, spot.sigma_v),
        (spot.glow, spot.glow_sigma_u, spot.glow_sigma_v),
    ):
        if total > 0.0:
            axes += [(row0, rows, spot.v, sv), (col0, cols, spot.u, su)]
    cdf = ndtr(
        np.concatenate(
            [
                (np.arange(first, first + count + 1, dtype=float) - 0.5 - centre) / sigma
                for first, count, centre, sigma in axes
            ]
            or [_NO_SHARES]
        )
    )
    shares = []
    start = 0
    for _, count, _, _ in axes:
        shares.append(cdf[start + 1 : start + count + 1] - cdf[start : start + count])
        start += count + 1
    direct = shares[:2] if spot.direct > 0.0 else [_NO_SHARES, _NO_SHARES]
    glow = shares[-2:] if spot.glow > 0.0 else [_NO_SHARES, _NO_SHARES]
    return SpotShares(spot.direct, direct[0], direct[1], spot.glow, glow[0], glow[1])


@jit_inline
def _add_spot(signal: np.ndarray, spot: SpotShares) -> None:
    """signal += total · rows[i] · cols[j] for the direct spot, then the aureole (the sums
    numpy's ``signal += total * np.outer(rows, cols)`` makes)."""
    for total, gy, gx in (
        (spot.direct, spot.direct_rows, spot.direct_cols),
        (spot.glow, spot.glow_rows, spot.glow_cols),
    ):
        if gy.size:
            for i in range(signal.shape[0]):
                for j in range(signal.shape[1]):
                    signal[i, j] += total * (gy[i] * gx[j])


class Sensor(NamedTuple):
    """What turns electrons into DN (from the settings)."""

    full_well: float
    read_noise2: float
    """electrons², σ_read²."""
    gain: float
    dark_level: float


def _sensor(settings: CameraSettings) -> Sensor:
    return Sensor(settings.full_well, settings.read_noise**2, settings.gain, settings.dark_level)


@jit_inline
def _pixel_dn(signal: float, z: float, noisy: bool, sensor: Sensor) -> np.uint8:
    """Electrons → 8-bit output: full well, shot + read noise (a standard normal z, unless
    not noisy), gain, dark level, rounding, clipping."""
    s = min(signal, sensor.full_well)
    if noisy:
        s = s + math.sqrt(s + sensor.read_noise2) * z
    dn = sensor.dark_level + sensor.gain * s
    return np.uint8(np.rint(min(max(dn, 0.0), 255.0)))


class Snow(NamedTuple):
    """Marine snow of one frame: the pixels it falls on and its electrons there."""

    pixels: np.ndarray
    """flat indices into the image, ascending, each once (overlapping specks are summed)."""
    electrons: np.ndarray


@jit
def _integrate_specks(
    x: np.ndarray,
    y: np.ndarray,
    sigma: np.ndarray,
    total: np.ndarray,
    reach: int,
    width: int,
    height: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Each speck's Gaussian (centre x, y, σ, ``total`` electrons) integrated over the pixels
    of its window, ±``reach`` around its centre pixel and inside the image, and summed per
    pixel: (flat indices, ascending, each once; electrons)."""
    m = 2 * reach + 1
    flat = np.empty(x.size * m * m, dtype=np.int64)
    e = np.empty(x.size * m * m)
    share_x = np.empty(m)
    share_y = np.empty(m)
    k = 0
    for i in range(x.size):
        col0 = int(np.rint(x[i])) - reach
        row0 = int(np.rint(y[i])) - reach
        scale = math.sqrt(2.0) * sigma[i]
        for j in range(m):  # pixel p spans [p − ½, p + ½]
            dx = col0 + j - x[i]
            dy = row0 + j - y[i]
            share_x[j] = 0.5 * (math.erf((dx + 0.5) / scale) - math.erf((dx - 0.5) / scale))
            share_y[j] = 0.5 * (math.erf((dy + 0.5) / scale) - math.erf((dy - 0.5) / scale))
        for a in range(m):
            row = row0 + a
            if 0 <= row < height:
                for b in range(m):
                    col = col0 + b
                    if 0 <= col < width:
                        flat[k] = row * width + col
                        e[k] = total[i] * share_y[a] * share_x[b]
                        k += 1
    # by pixel, and within a pixel in the order the specks came (the sums' order): the keys
    # are unique, so any sort gives that order
    keys = np.sort(flat[:k] * k + np.arange(k))
    pixels = np.empty(k, dtype=np.int64)
    electrons = np.zeros(k)
    u = -1
    for key in keys:
        pixel, j = divmod(key, k)
        if u < 0 or pixel != pixels[u]:
            u += 1
            pixels[u] = pixel
        electrons[u] += e[j]
    return pixels[: u + 1], electrons[: u + 1]


def _marine_snow(settings: CameraSettings, bg_e: float, rng: np.random.Generator) -> Snow:
    """Draw the frame's specks: count, place, size, brightness; integrate each over pixels."""
    n = int(rng.poisson(settings.snow_per_frame))
    x = rng.uniform(-0.5, settings.width - 0.5, n)
    y = rng.uniform(-0.5, settings.height - 0.5, n)
    sigma = rng.uniform(settings.snow_sigma_min, settings.snow_sigma_max, n)
    contrast = rng.uniform(settings.snow_contrast_min, settings.snow_contrast_max, n)
    total = contrast * bg_e * 2.0 * math.pi * sigma * sigma
    reach = math.ceil(3.0 * settings.snow_sigma_max)
    return Snow(*_integrate_specks(x, y, sigma, total, reach, settings.width, settings.height))


_NO_SNOW = Snow(np.zeros(0, dtype=np.int64), np.zeros(0))
_NO_DRAWS = np.zeros(0, dtype=np.uint16)


@jit
def _outside(pixels: np.ndarray, width: int, r0: int, r1: int, c0: int, c1: int) -> int:
    """How many of the flat ``pixels`` lie outside rows r0..r1−1 × columns c0..c1−1."""
    n = 0
    for p in pixels:
        row, col = divmod(p, width)
        if not (r0 <= row < r1 and c0 <= col < c1):
            n += 1
    return n


@jit
def _expose(
    image: np.ndarray,
    r0: int,
    c0: int,
    rows: int,
    cols: int,
    bg_e: float,
    spot: SpotShares,
    snow: Snow,
    z_roi: np.ndarray,
    z_out: np.ndarray,
    quantiles: np.ndarray,
    noisy: bool,
    sensor: Sensor,
) -> None:
    """The region of interest (``rows`` × ``cols`` from pixel (r0, c0): background, spot and
    snow) and the snow outside it, into ``image``; each pixel's normal is the one of
    ``quantiles`` its 16-bit uniform picks: ``z_roi`` row by row over the region, ``z_out``
    over the snow's pixels outside it, in their order."""
    width = image.shape[1]
    signal = np.full((rows, cols), bg_e)
    _add_spot(signal, spot)
    for k in range(snow.pixels.size):
        row, col = divmod(snow.pixels[k], width)
        if r0 <= row < r0 + rows and c0 <= col < c0 + cols:
            signal[row - r0, col - c0] += snow.electrons[k]
    for i in range(rows):
        for j in range(cols):
            z = quantiles[z_roi[i * cols + j]] if noisy else 0.0
            image[r0 + i, c0 + j] = _pixel_dn(signal[i, j], z, noisy, sensor)
    flat = image.ravel()
    m = 0
    for k in range(snow.pixels.size):
        row, col = divmod(snow.pixels[k], width)
        if not (r0 <= row < r0 + rows and c0 <= col < c0 + cols):
            z = quantiles[z_out[m]]
            flat[snow.pixels[k]] = _pixel_dn(bg_e + snow.electrons[k], z, True, sensor)
            m += 1


def _background_steps(mean_dn: float, sigma_dn: float) -> np.ndarray:
    """(255,) int64: the inverse-CDF sampling of a pixel of N(mean_dn, sigma_dn²) rounded
    and clipped to 0–255, by a 16-bit uniform draw i: the pixel's DN is the number of steps
    at or below i (step k is the draw at which DN k + 1 begins)."""
    n = 1 << _LUT_BITS
    k = np.arange(255, dtype=float)
    if sigma_dn <= 0.0:
        return np.where(k < np.rint(np.clip(mean_dn, 0.0, 255.0)), 0, n)
    return np.rint(ndtr((k + 0.5 - mean_dn) / sigma_dn) * n).astype(np.int64)


@jit_inline
def _dn_at(steps: np.ndarray, draw: int, k: int) -> int:
    """The DN of a 16-bit ``draw``, counting the steps from k (a DN at or below it)."""
    while k < steps.size and steps[k] <= draw:
        k += 1
    return k


@jit_inline
def _cells(steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(256,) uint8 each: the DN of each cell's first draw, and how many steps lie inside the
    cell (after its first draw): the mixed cells are those with one or more."""
    first = np.empty(256, dtype=np.uint8)
    inside = np.empty(256, dtype=np.uint8)
    k = 0
    for cell in range(256):
        k = _dn_at(steps, cell << 8, k)
        first[cell] = k
        inside[cell] = _dn_at(steps, (cell << 8) | 0xFF, k) - k
    return first, inside


_GROUP = 8
"""Cell bounds compared per pass of :func:`_lookup_cells`: eight, unrolled, so that the
compiler compares 32 or 64 high bytes at once."""
_MAX_BOUNDS = 2 * _GROUP
"""Beyond this many steps of DN across the cells (a background spread over more than
≈ 2 DN), the per-pixel table lookup is the faster."""


@jit
def _cell_bounds(first: np.ndarray, mixed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The high-byte lookup as comparisons: (the cells c − 1 for each DN that begins at cell
    c, so that a cell's DN is cell 0's plus how many of them lie below it; the mixed cells),
    each padded to whole groups of ``_GROUP`` (with 255, below no cell, and with a repeat of
    a mixed cell)."""
    span = int(first[255]) - int(first[0])
    below = np.full(-(-span // _GROUP) * _GROUP, 255, dtype=np.uint8)
    j = 0
    for cell in range(1, 256):
        for _ in range(first[cell] - first[cell - 1]):
            below[j] = cell - 1
            j += 1
    cells = np.flatnonzero(mixed).astype(np.uint8)
    padded = np.full(-(-cells.size // _GROUP) * _GROUP, cells[0] if cells.size else 0, np.uint8)
    padded[: cells.size] = cells
    return below, padded


@jit
def _count_below(high: np.ndarray, image: np.ndarray, bounds: np.ndarray) -> None:
    """image += how many of the eight ``bounds`` lie below each high byte."""
    b0, b1, b2, b3 = bounds[0], bounds[1], bounds[2], bounds[3]
    b4, b5, b6, b7 = bounds[4], bounds[5], bounds[6], bounds[7]
    for i in range(high.size):
        x = high[i]
        image[i] += (
            np.uint8(x > b0)
            + np.uint8(x > b1)
            + np.uint8(x > b2)
            + np.uint8(x > b3)
            + np.uint8(x > b4)
            + np.uint8(x > b5)
            + np.uint8(x > b6)
            + np.uint8(x > b7)
        )


@jit
def _mark_cells(high: np.ndarray, marks: np.ndarray, cells: np.ndarray) -> None:
    """marks |= whether each high byte is one of the eight ``cells``."""
    c0, c1, c2, c3 = cells[0], cells[1], cells[2], cells[3]
    c4, c5, c6, c7 = cells[4], cells[5], cells[6], cells[7]
    for i in range(high.size):
        x = high[i]
        marks[i] |= (
            (x == c0) | (x == c1) | (x == c2) | (x == c3) | (x == c4) | (x == c5) | (x == c6)
        ) | (x == c7)


@jit
def _lookup_cells(high: np.ndarray, steps: np.ndarray, image: np.ndarray, at: np.ndarray) -> int:
    """Each pixel's DN from the high byte of its 16-bit draw, into ``image``: a cell (a high
    byte, 2⁸ draws) holds one DN, except the few that hold a step; the indices of the pixels
    that fell in one of those go to ``at``, in order, and their count is returned.

    Unless the DN spans many cells, no table is looked up per pixel: a cell's DN is counted
    by comparisons with the cells where the DN steps up, and the mixed cells are found by
    comparisons too, both over 32 or 64 pixels at once. The few mixed pixels are then listed
    eight at a time (a 64-bit word of marks), and only the words that hold one pixel by
    pixel."""
    first, inside = _cells(steps)
    mixed = np.minimum(inside, 1)
    m = 0
    if int(first[255]) - int(first[0]) > _MAX_BOUNDS:
        for i in range(high.size):  # no branch: a mixed cell is a random few % of the pixels
            cell = high[i]
            image[i] = first[cell]
            at[m] = i
            m += int(mixed[cell])
        return m
    below, cells = _cell_bounds(first, mixed)
    image[:] = first[0]
    for g in range(0, below.size, _GROUP):
        _count_below(high, image, below[g : g + _GROUP])
    marks = np.zeros(-(-high.size // 8) * 8, dtype=np.uint8)
    for g in range(0, cells.size, _GROUP):
        _mark_cells(high, marks[: high.size], cells[g : g + _GROUP])
    words = marks.view(np.uint64)
    marked = np.empty(words.size, dtype=np.int64)
    n = 0
    for j in range(words.size):  # no branch: a word holds a mixed pixel at random
        marked[n] = j
        n += words[j] != 0
    for j in marked[:n]:
        for i in range(8 * j, 8 * j + 8):
            at[m] = i
            m += int(marks[i])
    return m


@jit
def _resolve_cells(
    image: np.ndarray, high: np.ndarray, at: np.ndarray, low: np.ndarray, steps: np.ndarray
) -> None:
    """The pixels listed in ``at`` take the DN of their whole draw, high and low byte: from
    their cell's first DN, one step up for each step at or below the draw, tried as many
    times as a cell holds steps (once, mostly) with no branch on the outcome, which is a
    coin toss per pixel."""
    tries = int(_cells(steps)[1].max())
    bounded = np.full(steps.size + 1, 1 << _LUT_BITS, dtype=np.int64)  # above every draw
    bounded[: steps.size] = steps
    for j in range(at.size):
        i = at[j]
        draw = (int(high[i]) << 8) | int(low[j])
        dn = int(image[i])
        for _ in range(tries):
            dn += bounded[dn] <= draw
        image[i] = dn


def _random_bytes(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n,) uint8 uniform: whole 64-bit draws, about twice as fast as ``rng.bytes``."""
    return rng.integers(0, 1 << 64, -(-n // 8), dtype=np.uint64).view(np.uint8)[:n]


def _background(
    bg_e: float, settings: CameraSettings, rng: np.random.Generator | None
) -> np.ndarray:
    """The uniform background, noisy or not, by inverse-CDF lookup of a 16-bit uniform per
    pixel. The uniform's high byte alone settles the DN except in the few cells of 2⁸ values
    that hold a step of the CDF; only those pixels draw their low byte. The result has the
    distribution of a full 16-bit lookup, at a fraction of the random bytes."""
    h, w = settings.height, settings.width
    s = min(bg_e, settings.full_well)
    mean_dn = settings.dark_level + settings.gain * s
    if rng is None:
        return np.full((h, w), int(np.rint(np.clip(mean_dn, 0.0, 255.0))), dtype=np.uint8)
    sigma_dn = settings.gain * math.sqrt(s + settings.read_noise**2)
    steps = _background_steps(mean_dn, sigma_dn)
    high = _random_bytes(rng, h * w)
    image = np.empty(h * w, dtype=np.uint8)
    at = np.empty(h * w, dtype=np.int64)
    m = _lookup_cells(high, steps, image, at)
    _resolve_cells(image, high, at[:m], _random_bytes(rng, m), steps)
    return image.reshape(h, w)


def render(
    camera_pos_ned: np.ndarray,
    R_body_to_ned: np.ndarray,
    light_pos_ned: np.ndarray,
    light_axis_ned: np.ndarray,
    depth: float,
    settings: CameraSettings,
    optics: OpticsParams,
    rng: np.random.Generator,
    *,
    noise: bool = True,
    region_of_interest: bool = True,
) -> np.ndarray:
    """One frame (H, W) uint8 of the green channel, seen from the camera's pose.

    ``camera_pos_ned`` is the lens (see :func:`uuvtwin.core.sensors.optics.mounted_position`
    with ``settings.mount_offset``), ``R_body_to_ned`` the vehicle's attitude (the mount
    rotation is applied here), ``light_axis_ned`` the direction the light shines (out of the
    dock), ``depth`` (m) the camera's depth below the surface for the daylight.
    ``noise=False`` gives the expected image (no shot, read noise or snow). The generator is
    drawn in a fixed order, so a seed reproduces a frame.
    """
    geom = camera_geometry(settings)
    h, w = settings.height, settings.width
    bg_e = background_electrons(depth, settings, optics, geom)
    spot = light_spot(
        camera_pos_ned, R_body_to_ned, light_pos_ned, light_axis_ned, settings, optics, geom
    )
    if not region_of_interest:
        return _render_full(bg_e, spot, settings, rng if noise else None)

    image = _background(bg_e, settings, rng if noise else None)
    snow = _marine_snow(settings, bg_e, rng) if noise else _NO_SNOW

    # the region of interest: where the light adds at least ROI_EPSILON DN
    r0 = r1 = c0 = c1 = 0
    if spot is not None:
        eps_e = ROI_EPSILON / settings.gain
        du, dv = _reach(spot.direct, spot.sigma_u, spot.sigma_v, eps_e)
        gu, gv = _reach(spot.glow, spot.glow_sigma_u, spot.glow_sigma_v, eps_e)
        du, dv = max(du, gu), max(dv, gv)
        c0 = max(math.floor(spot.u - du), 0)
        c1 = max(min(math.ceil(spot.u + du) + 1, w), c0)
        r0 = max(math.floor(spot.v - dv), 0)
        r1 = max(min(math.ceil(spot.v + dv) + 1, h), r0)
    rows, cols = r1 - r0, c1 - c0
    if rows * cols == 0:
        rows = cols = 0
    # the normals' draws: the region's first, then the snow's outside it
    z_roi = _random_bytes(rng, 2 * rows * cols).view(np.uint16) if noise and rows else _NO_DRAWS
    outside = _outside(snow.pixels, w, r0, r0 + rows, c0, c0 + cols)
    z_out = _random_bytes(rng, 2 * outside).view(np.uint16) if outside else _NO_DRAWS
    shares = _spot_shares(spot, r0, c0, rows, cols)
    _expose(
        image,
        r0,
        c0,
        rows,
        cols,
        bg_e,
        shares,
        snow,
        z_roi,
        z_out,
        _NORMAL_QUANTILES,
        noise,
        _sensor(settings),
    )
    return image


def _render_full(
    bg_e: float,
    spot: LightSpot | None,
    settings: CameraSettings,
    rng: np.random.Generator | None,
) -> np.ndarray:
    """Every pixel the straightforward way: signal, then a normal per pixel."""
    h, w = settings.height, settings.width
    signal = np.full((h, w), bg_e)
    _add_spot(signal, _spot_shares(spot, 0, 0, h, w))
    if rng is None:
        return _to_dn(signal, np.zeros(signal.shape), False, _sensor(settings))
    snow = _marine_snow(settings, bg_e, rng)
    signal.ravel()[snow.pixels] += snow.electrons
    return _to_dn(signal, rng.standard_normal(signal.shape), True, _sensor(settings))


@jit
def _to_dn(signal: np.ndarray, z: np.ndarray, noisy: bool, sensor: Sensor) -> np.ndarray:
    """Each pixel of ``signal`` (electrons) to DN, with its standard normal of ``z``."""
    out = np.empty(signal.shape, dtype=np.uint8)
    for i in range(signal.shape[0]):
        for j in range(signal.shape[1]):
            out[i, j] = _pixel_dn(signal[i, j], z[i, j], noisy, sensor)
    return out
