"""The CCD camera: a synthetic image whose light fades by physics, and the paper's pipeline."""

import math

import cv2
import numpy as np
import pytest
from pydantic import ValidationError
from scipy.stats import norm

from plain_python import run_plain
from uuvtwin.core.sensors import camera as camera_module
from uuvtwin.core.sensors import image_nav as image_nav_module
from uuvtwin.core.sensors.camera import (
    CameraSettings,
    ImageNavSettings,
    background_electrons,
    camera_geometry,
    light_spot,
    render,
    vertical_fov,
)
from uuvtwin.core.sensors.image_nav import (
    AREA,
    BACKGROUND,
    BEARING_H,
    BEARING_V,
    FIELDS,
    NOISE,
    THRESHOLD,
    VALID,
    U,
    V,
    background_statistics,
    image_navigation,
)
from uuvtwin.core.sensors.optics import (
    DockLight,
    OpticsParams,
    WaterOptics,
    ambient_radiance,
    compile_optics,
)
from uuvtwin.core.vehicle.dynamics import rotation

DEPTH = 25.0  # the paper's dock depth (Sec. 4.2)
LIGHT = np.array([0.0, 0.0, DEPTH])
AXIS_WEST = np.array([-1.0, 0.0, 0.0])  # the light shines west, out of the dock
R_NORTH = np.eye(3)  # vehicle level, heading north, toward the light
CAM = CameraSettings()
OPTICS = compile_optics(WaterOptics(), DockLight())


def _on_axis(range_m: float) -> np.ndarray:
    return np.array([-range_m, 0.0, DEPTH])


def _on_axis_frame(range_m: float, seed: int, optics: OpticsParams = OPTICS) -> np.ndarray:
    """The camera looking north at the light ``range_m`` ahead on the dock's axis."""
    return render(
        _on_axis(range_m),
        R_NORTH,
        LIGHT,
        AXIS_WEST,
        DEPTH,
        CAM,
        optics,
        np.random.default_rng(seed),
    )


def _detections(range_m: float, seeds: range, optics: OpticsParams = OPTICS) -> float:
    hits = sum(int(image_navigation(_on_axis_frame(range_m, s, optics), CAM)[VALID]) for s in seeds)
    return hits / len(seeds)


def test_fields_layout() -> None:
    assert FIELDS[:2] == ("t", "valid")
    assert len(set(FIELDS)) == len(FIELDS)
    assert (FIELDS[U], FIELDS[BEARING_H], FIELDS[THRESHOLD]) == ("u", "bearing_h", "threshold")


def test_settings_defaults_and_validation() -> None:
    g = camera_geometry(CAM)
    assert (CAM.width, CAM.height) == (640, 480)
    assert g.fx == pytest.approx(320.0 / math.tan(math.radians(30.0)))  # 554.26 px
    assert g.fy == pytest.approx(g.fx)  # square pixels
    assert math.degrees(vertical_fov(CAM)) == pytest.approx(46.826, abs=1e-3)
    assert (g.cx, g.cy) == (319.5, 239.5)
    with pytest.raises(ValidationError, match="snow_sigma_min"):
        CameraSettings(snow_sigma_min=0.9, snow_sigma_max=0.5)
    with pytest.raises(ValidationError, match="Extra inputs"):
        CameraSettings.model_validate({"colour": True})
    with pytest.raises(ValidationError, match="diffuse_attenuation"):
        WaterOptics(attenuation=0.1, diffuse_attenuation=0.2)
    s = CameraSettings(hfov=1.0, navigation=ImageNavSettings(min_area=7))
    assert CameraSettings.model_validate_json(s.model_dump_json()) == s


def test_projection_matches_opencv_pinhole() -> None:
    """The light's spot centre is where cv2.projectPoints puts the lamp."""
    settings = CameraSettings(mount_rotation=(0.02, -0.05, 0.03))
    g = camera_geometry(settings)
    R_body = rotation(0.1, -0.2, 2.5)
    cam = np.array([10.0, -4.0, 20.0])
    R_cam = R_body @ g.R_cam_to_body
    K = np.array([[g.fx, 0.0, g.cx], [0.0, g.fy, g.cy], [0.0, 0.0, 1.0]])
    # OpenCV's camera frame: x right, y down, z forward = our (y, z, x)
    to_cv = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    rng = np.random.default_rng(3)
    for _ in range(20):
        d_cam = np.array([1.0, *rng.uniform(-0.5, 0.5, 2)]) * rng.uniform(5.0, 60.0)
        light = cam + R_cam @ d_cam
        spot = light_spot(cam, R_body, light, cam - light, settings, OPTICS)
        assert spot is not None
        Rcv = to_cv @ R_cam.T
        rvec, _ = cv2.Rodrigues(Rcv)
        tvec = -Rcv @ cam
        (uv,), _ = cv2.projectPoints(light.reshape(1, 1, 3), rvec, tvec, K, None)
        assert (spot.u, spot.v) == pytest.approx(tuple(uv.ravel()), abs=1e-6)


def test_bearings_within_half_a_degree_at_40_m() -> None:
    """Eqs. 42-43 corrected: the centroid's bearings against the true camera-frame angles."""
    settings = CameraSettings(mount_rotation=(0.0, 0.03, -0.02))
    g = camera_geometry(settings)
    R_body = rotation(0.05, -0.1, 0.8)
    R_cam = R_body @ g.R_cam_to_body
    cam = np.array([100.0, 200.0, 24.0])
    worst = 0.0
    for h_deg, v_deg in [(0, 0), (15, 5), (-20, -10), (25, 18), (-27, 20), (8, -21)]:
        d = np.array([1.0, math.tan(math.radians(h_deg)), math.tan(math.radians(v_deg))])
        light = cam + R_cam @ (40.0 * d / np.linalg.norm(d))
        for seed in range(4):
            image = render(
                cam,
                R_body,
                light,
                cam - light,
                DEPTH,
                settings,
                OPTICS,
                np.random.default_rng(seed),
            )
            m = image_navigation(image, settings, t=1.5)
            assert m[VALID] == 1.0 and m[0] == 1.5
            err = max(
                abs(math.degrees(m[BEARING_H]) - h_deg), abs(math.degrees(m[BEARING_V]) - v_deg)
            )
            worst = max(worst, err)
    assert worst < 0.5
    print(f"worst bearing error at 40 m: {worst:.3f} deg")


def test_bearing_formula_uses_the_half_field_of_view() -> None:
    """A bright square centred near the right edge reads nearly hfov/2; the printed eq. 42
    with the full viewing angle would read nearly hfov."""
    image = np.full((480, 640), 30, np.uint8)
    image[95:106, 628:639] = 250  # centre (u, v) = (633, 100)
    m = image_navigation(image, CAM)
    assert m[VALID] == 1.0
    assert (m[U], m[V]) == pytest.approx((633.0, 100.0), abs=1e-9)
    expected = math.atan((633.0 - 319.5) / 320.0 * math.tan(math.radians(30.0)))
    assert m[BEARING_H] == pytest.approx(expected, abs=1e-12)
    assert m[BEARING_H] == pytest.approx(math.atan((633.0 - 319.5) / camera_geometry(CAM).fx))
    assert math.degrees(m[BEARING_H]) == pytest.approx(29.5, abs=0.1)  # printed: 59.3°
    assert m[BEARING_V] == pytest.approx(math.atan((100 - 239.5) / camera_geometry(CAM).fy))


def test_detection_follows_the_physics_of_range_and_turbidity() -> None:
    """Default water: seen out to 45 m, never from 60 m, because the spot sinks into the
    noise; murkier water (larger c) pulls the limit in, clearer water pushes it out."""
    seeds = range(12)
    probability = {r: _detections(r, seeds) for r in (20, 30, 40, 45, 60, 70)}
    assert all(probability[r] == 1.0 for r in (20, 30, 40, 45)), probability
    assert probability[60] == 0.0 and probability[70] == 0.0, probability

    murky = compile_optics(WaterOptics(attenuation=0.2), DockLight())
    clear = compile_optics(WaterOptics(attenuation=0.1), DockLight())
    assert _detections(45, seeds, murky) == 0.0
    assert _detections(40, seeds, murky) == 1.0
    assert _detections(60, seeds, clear) == 1.0
    # a weaker lamp in the same water: the same physics, a shorter range
    dim = compile_optics(WaterOptics(), DockLight(intensity=5.0))
    assert _detections(45, seeds, dim) == 0.0


def test_marine_snow_alone_is_never_the_light() -> None:
    """200 frames of snow and noise, the light behind the camera: never valid. Without the
    area filter the same frames 'detect' the specks, so the filter is what rejects them."""
    behind = np.array([-50.0, 0.0, DEPTH])  # the camera at the origin looks north, away
    no_filter = CAM.model_copy(update={"navigation": ImageNavSettings(min_area=1)})
    detected = 0
    specks = 0
    for seed in range(200):
        image = render(
            np.array([0.0, 0.0, DEPTH]),
            R_NORTH,
            behind,
            AXIS_WEST,
            DEPTH,
            CAM,
            OPTICS,
            np.random.default_rng(seed),
        )
        detected += int(image_navigation(image, CAM)[VALID])
        specks += int(image_navigation(image, no_filter)[VALID])
    assert detected == 0
    assert specks >= 190


def test_no_light_in_view_is_invalid() -> None:
    rng = np.random.default_rng(1)
    # behind the camera, 20 m: bright, but not in the picture
    behind = render(
        _on_axis(20.0), rotation(0.0, 0.0, math.pi), LIGHT, AXIS_WEST, DEPTH, CAM, OPTICS, rng
    )
    assert (
        light_spot(_on_axis(20.0), rotation(0.0, 0.0, math.pi), LIGHT, AXIS_WEST, CAM, OPTICS)
        is None
    )
    assert image_navigation(behind, CAM)[VALID] == 0.0
    # 30 m away but 45° off the light's axis (its cone is 30°), looking straight at it
    off = LIGHT + 30.0 * np.array([-math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0])
    facing = rotation(0.0, 0.0, -math.pi / 4)
    assert light_spot(off, facing, LIGHT, AXIS_WEST, CAM, OPTICS) is None
    assert (
        image_navigation(render(off, facing, LIGHT, AXIS_WEST, DEPTH, CAM, OPTICS, rng), CAM)[VALID]
        == 0.0
    )
    # the same place with a 60° cone: seen, on the image centre
    wide = compile_optics(WaterOptics(), DockLight(half_angle=math.radians(60.0)))
    m = image_navigation(render(off, facing, LIGHT, AXIS_WEST, DEPTH, CAM, wide, rng), CAM)
    assert m[VALID] == 1.0
    assert abs(m[BEARING_H]) < 1e-3 and abs(m[BEARING_V]) < 1e-3


def test_ambient_darkens_with_depth() -> None:
    """Daylight decays as e^(-K_d z) and the picture with it, to the closed-form level."""
    water = WaterOptics()
    depths = [0.0, 10.0, 25.0, 50.0, 100.0]
    radiance = [ambient_radiance(z, OPTICS) for z in depths]
    for z, value in zip(depths, radiance, strict=True):
        assert value == pytest.approx(
            water.backscatter_ratio
            * water.surface_irradiance
            * math.exp(-water.diffuse_attenuation * z)
        )
    assert np.all(np.diff(radiance) < 0.0)
    means = []
    for z in depths:
        image = render(
            np.zeros(3),
            R_NORTH,
            np.array([100.0, 0, 0]),
            np.array([1.0, 0, 0]),
            z,
            CAM,
            OPTICS,
            np.random.default_rng(2),
        )
        level = min(
            CAM.dark_level + CAM.gain * min(background_electrons(z, CAM, OPTICS), CAM.full_well),
            255.0,
        )
        assert float(np.median(image)) == pytest.approx(level, abs=1.0)
        means.append(float(image.mean()))
    assert np.all(np.diff(means) < 0.0)


def test_background_noise_is_shot_plus_read() -> None:
    """The background's DN follow N(dark + g·S, g²(S + σ_read²)) rounded: its histogram
    matches that distribution, and the pipeline's noise estimate recovers σ."""
    settings = CAM.model_copy(update={"snow_per_frame": 0.0})
    image = render(
        np.zeros(3),
        R_NORTH,
        np.array([-100.0, 0, 0]),
        AXIS_WEST,
        DEPTH,
        settings,
        OPTICS,
        np.random.default_rng(4),
    )
    bg = background_electrons(DEPTH, settings, OPTICS)
    mean = settings.dark_level + settings.gain * bg
    sigma = settings.gain * math.sqrt(bg + settings.read_noise**2)
    k = np.arange(256)
    p = norm.cdf((k + 0.5 - mean) / sigma) - norm.cdf((k - 0.5 - mean) / sigma)
    observed = np.bincount(image.ravel(), minlength=256)
    used = p * image.size > 5
    chi2 = float(np.sum((observed[used] - p[used] * image.size) ** 2 / (p[used] * image.size)))
    assert chi2 < 30.0  # a handful of bins: far below any mismatch
    assert observed[~used].sum() < 20
    estimated_mean, estimated_sigma = background_statistics(image)
    assert estimated_mean == pytest.approx(mean, abs=0.02)
    assert estimated_sigma == pytest.approx(sigma, rel=0.03)


@pytest.mark.parametrize(
    ("position", "attitude"),
    [
        (_on_axis(5.0), (0.0, 0.0, 0.0)),  # close: saturated core and a wide glow
        (_on_axis(40.0), (0.0, 0.0, 0.0)),
        (_on_axis(15.0), (0.1, 0.0, math.radians(29.0))),  # the light at the frame's edge
    ],
)
def test_region_of_interest_renders_the_full_frame_image(
    position: np.ndarray, attitude: tuple[float, float, float]
) -> None:
    R = rotation(*attitude)
    rng = np.random.default_rng(0)
    roi = render(position, R, LIGHT, AXIS_WEST, DEPTH, CAM, OPTICS, rng, noise=False)
    full = render(
        position,
        R,
        LIGHT,
        AXIS_WEST,
        DEPTH,
        CAM,
        OPTICS,
        rng,
        noise=False,
        region_of_interest=False,
    )
    assert np.abs(roi.astype(int) - full.astype(int)).max() <= 1
    assert full.max() > full.min() + 5  # the light is in both


def test_otsu_alone_splits_pure_noise() -> None:
    """Why the threshold has a noise floor: on a frame of noise Otsu cuts the noise itself."""
    settings = CAM.model_copy(update={"snow_per_frame": 0.0})
    image = render(
        np.zeros(3),
        R_NORTH,
        np.array([-100.0, 0, 0]),
        AXIS_WEST,
        DEPTH,
        settings,
        OPTICS,
        np.random.default_rng(5),
    )
    otsu, binary = cv2.threshold(image, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    assert np.count_nonzero(binary) > 0.1 * image.size  # a tenth of the frame "bright"
    m = image_navigation(image, settings)
    assert m[VALID] == 0.0
    assert m[THRESHOLD] > otsu
    assert m[THRESHOLD] == pytest.approx(m[BACKGROUND] + settings.navigation.noise_k * m[NOISE])


def test_threshold_is_opencv_s_otsu() -> None:
    """The pipeline counts its own histogram and runs Otsu's search itself: the threshold is
    still the one cv2.threshold finds, on smoothed frames and on raw images of any spread."""
    w = cv2.getGaussianKernel(7, CAM.navigation.smoothing_sigma).ravel()
    for range_m in (3.0, 10.0, 20.0, 30.0, 45.0):
        image = _on_axis_frame(range_m, 1)
        smooth = cv2.sepFilter2D(image, cv2.CV_32F, w, w, borderType=cv2.BORDER_REPLICATE)
        otsu, _ = cv2.threshold(
            cv2.convertScaleAbs(smooth), 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU
        )
        m = image_navigation(image, CAM)
        floor = m[BACKGROUND] + CAM.navigation.noise_k * m[NOISE]
        assert m[THRESHOLD] == max(otsu, floor)
        if range_m <= 20.0:
            assert otsu > floor  # the light's own level, not the floor's
    raw = CAM.model_copy(update={"navigation": ImageNavSettings(smoothing_sigma=0.0)})
    rng = np.random.default_rng(2)
    for _ in range(100):
        noise = rng.normal(rng.uniform(0.0, 255.0), rng.uniform(0.1, 60.0), (480, 640))
        image = np.clip(np.rint(noise), 0, 255).astype(np.uint8)
        image[rng.random(image.shape) < rng.uniform(0.0, 0.3)] = rng.integers(0, 256)
        otsu, _ = cv2.threshold(image, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        m = image_navigation(image, raw)
        assert m[THRESHOLD] == max(otsu, m[BACKGROUND] + raw.navigation.noise_k * m[NOISE])


def test_background_lookup_is_the_inverse_cdf_table() -> None:
    """The background's DN, looked up by counting the CDF's steps (high byte first, low byte
    for the pixels that need it), are those of the whole 2¹⁶-entry inverse-CDF table indexed
    by the pixel's 16-bit draw, built the straightforward way; for spreads from none to wide."""
    n = 1 << 16
    for mean, sigma in ((39.9, 0.64), (8.0, 0.02), (250.3, 3.0), (128.0, 40.0), (20.0, 0.0)):
        if sigma > 0.0:
            cdf = np.rint(norm.cdf((np.arange(255) + 0.5 - mean) / sigma) * n).astype(int)
            table = np.repeat(np.arange(256), np.diff(np.concatenate(([0], cdf, [n]))))
        else:
            table = np.full(n, round(mean))
        steps = camera_module._background_steps(mean, sigma)
        rng = np.random.default_rng(8)
        high = rng.integers(0, 256, 50_000, dtype=np.uint8)
        image = np.empty(high.size, dtype=np.uint8)
        at = np.empty(high.size, dtype=np.int64)
        m = camera_module._lookup_cells(high, steps, image, at)
        low = rng.integers(0, 256, m, dtype=np.uint8)
        camera_module._resolve_cells(image, high, at[:m], low, steps)
        draws = high.astype(int) << 8
        draws[at[:m]] |= low
        assert np.array_equal(image, table[draws]), (mean, sigma)
        settled = np.ones(high.size, dtype=bool)
        settled[at[:m]] = False  # the pixels the high byte settles: any low byte, same DN
        assert np.array_equal(image[settled], table[draws[settled] | 0xFF])


def test_one_pass_scan_is_opencv_s_rounding_and_numpy_s_comparison() -> None:
    """The navigation's single pass: its histogram is np.bincount of cv2.convertScaleAbs (ties
    to even, saturated) and its occupied rows and columns those of numpy's ``smooth > floor``,
    with the floor a Python float (compared in float32) that is not a float32."""
    rng = np.random.default_rng(6)
    smooth = np.abs(rng.normal(40.0, 30.0, (48, 64))).astype(np.float32)
    smooth[0, :8] = [0.5, 1.5, 2.5, 254.5, 255.5, 300.0, 0.0, 41.0]  # ties, saturation
    smooth[5, 9] = np.float32(70.1)
    eight_bit = cv2.convertScaleAbs(smooth)
    for floor in (70.1, 41.0, 40.999999, 1e9):
        counts, rows, cols = image_nav_module._scan(smooth, np.float32(floor))
        assert np.array_equal(counts, np.bincount(eight_bit.ravel(), minlength=256))
        above = smooth > floor
        assert np.array_equal(rows, above.any(axis=1)) and np.array_equal(cols, above.any(axis=0))
    raw = rng.integers(0, 256, (30, 50)).astype(np.uint8)
    counts, rows, cols = image_nav_module._scan(raw, 200.5)
    assert np.array_equal(counts, np.bincount(raw.ravel(), minlength=256))
    assert np.array_equal(rows, (raw > 200.5).any(axis=1))


def test_background_lookup_by_comparisons_over_one_group_two_and_the_table() -> None:
    """Spreads whose DN steps take no cell bound, one group of eight, two, or more than two
    (then the per-pixel table): each pixel's DN is the 256-cell table's (numpy's
    searchsorted of the steps at the cell's first draw), the listed pixels are exactly those
    whose cell holds a step inside it, in order, over a pixel count not a multiple of 8."""
    rng = np.random.default_rng(12)
    high = rng.integers(0, 256, 100_003, dtype=np.uint8)
    cells = np.arange(256) << 8
    for mean, sigma, groups in (
        (40.0, 0.05, 0),
        (39.9, 0.64, 1),
        (200.0, 1.77, 2),
        (128.0, 9.0, 8),
    ):
        steps = camera_module._background_steps(mean, sigma)
        first = np.searchsorted(steps, cells, side="right")
        last = np.searchsorted(steps, cells | 0xFF, side="right")
        assert -(-(first[255] - first[0]) // 8) == groups, (mean, sigma)
        image = np.empty(high.size, dtype=np.uint8)
        at = np.empty(high.size, dtype=np.int64)
        m = camera_module._lookup_cells(high, steps, image, at)
        assert np.array_equal(image, first[high]), (mean, sigma)
        assert np.array_equal(at[:m], np.flatnonzero(first[high] != last[high])), (mean, sigma)


def test_scan_counts_the_background_s_window_and_the_rest() -> None:
    """The scan's histogram on frames whose background sits in the window of bins around the
    first row's most common one, over more rows than its 8-bit counters hold (600), with a
    bright patch and dark pixels outside the window, the window against bin 0 and bin 255:
    np.bincount of cv2.convertScaleAbs's, row and column maxima numpy's."""
    rng = np.random.default_rng(13)
    for level in (0.3, 40.2, 254.6):
        smooth = np.clip(rng.normal(level, 0.4, (600, 48)), 0.0, 300.0).astype(np.float32)
        smooth[100:140, 5:20] = 180.0  # a light
        smooth[400, 30] = 0.0 if level > 100.0 else 250.0  # a lone pixel outside the window
        floor = np.float32(level + 3.0)
        counts, rows, cols = image_nav_module._scan(smooth, floor)
        eight_bit = cv2.convertScaleAbs(smooth)
        assert np.array_equal(counts, np.bincount(eight_bit.ravel(), minlength=256)), level
        above = smooth > floor
        assert np.array_equal(rows, above.any(axis=1)) and np.array_equal(cols, above.any(axis=0))


def test_a_seed_reproduces_the_frame() -> None:
    a = _on_axis_frame(30.0, 9)
    b = _on_axis_frame(30.0, 9)
    c = _on_axis_frame(30.0, 10)
    assert a.dtype == np.uint8 and a.shape == (480, 640)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
    assert image_navigation(a, CAM)[AREA] > CAM.navigation.min_area


def test_labelling_the_occupied_lines_finds_the_whole_frame_areas() -> None:
    """The bright areas are labelled on the occupied rows and columns only: the same largest
    area and centroid as labelling the whole frame, with areas touching diagonally (one
    area), one empty column or row apart (two) and at the frame's edges."""
    settings = CAM.model_copy(update={"navigation": ImageNavSettings(smoothing_sigma=0.0)})
    shape = np.zeros((480, 640), bool)
    shape[100:105, 200:205] = True  # 25 px
    shape[105:110, 205:210] = True  # 25 px, touching the first at one corner
    shape[100:106, 211:217] = True  # 36 px, one empty column away
    shape[107:113, 211:217] = True  # 36 px, one empty row below that
    shape[0:7, 633:640] = True  # 49 px in the corner
    rng = np.random.default_rng(7)
    for k in range(10):
        specks = rng.random(shape.shape) < 0.002 * k
        image = np.where(shape | specks, 250, 30).astype(np.uint8)
        m = image_navigation(image, settings)
        floor = m[BACKGROUND] + settings.navigation.noise_k * m[NOISE]
        _, _, stats, centroids = cv2.connectedComponentsWithStats(
            (image > floor).view(np.uint8), connectivity=8
        )
        best = int(np.argmax(stats[1:, cv2.CC_STAT_AREA])) + 1
        assert m[VALID] == 1.0
        assert m[AREA] == stats[best, cv2.CC_STAT_AREA]
        assert (m[U], m[V]) == pytest.approx(tuple(centroids[best]), abs=1e-9)
        if k == 0:
            assert m[AREA] == 50 and (m[U], m[V]) == (204.5, 104.5)


_TWIN = """
import hashlib, json
import numpy as np
from uuvtwin.core.sensors.camera import CameraSettings, render
from uuvtwin.core.sensors.image_nav import image_navigation
from uuvtwin.core.sensors.optics import DockLight, WaterOptics, compile_optics
settings = CameraSettings(width=160, height=120)
optics = compile_optics(WaterOptics(), DockLight())
rng = np.random.default_rng(3)
out = []
for r, depth in ((5.0, 25.0), (20.0, 5.0), (30.0, 60.0)):
    frame = render(np.array([-r, 0.0, 25.0]), np.eye(3), np.array([0.0, 0.0, 25.0]),
                   np.array([-1.0, 0.0, 0.0]), depth, settings, optics, rng)
    out.append([hashlib.sha256(frame.tobytes()).hexdigest()]
               + [float(v).hex() for v in image_navigation(frame, settings)])
print(json.dumps(out))
"""


def test_compiled_and_plain_cameras_are_identical() -> None:
    compiled = run_plain(_TWIN, compiled=True)
    assert compiled == run_plain(_TWIN)
    assert [float.fromhex(row[1 + VALID]) for row in compiled] == [1.0, 1.0, 1.0]
