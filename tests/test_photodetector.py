"""The four-quadrant photodetector: quadrant currents, offsets, bearings, range and validity."""

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.special import erf

from plain_python import run_plain
from uuvtwin.core.sensors.optics import (
    ELEMENTARY_CHARGE,
    DockLight,
    OpticsParams,
    WaterOptics,
    compile_optics,
)
from uuvtwin.core.sensors.photodetector import (
    BEARING_H,
    BEARING_V,
    CURRENT_A,
    CURRENT_D,
    DX,
    DY,
    FIELDS,
    SNR,
    SUM,
    VALID,
    PhotodetectorSettings,
    ambient_current,
    compile_photodetector,
    invert_offset,
    light_currents,
    offset_response,
    photodetector_measure,
)
from uuvtwin.core.vehicle.dynamics import rotation

DEPTH = 25.0
LIGHT = np.array([0.0, 0.0, DEPTH])
AXIS_WEST = np.array([-1.0, 0.0, 0.0])
R_NORTH = np.eye(3)
SETTINGS = PhotodetectorSettings()
PARAMS = compile_photodetector(SETTINGS)
OPTICS = compile_optics(WaterOptics(), DockLight())


def _valid_share(range_m: float, optics: OpticsParams = OPTICS, n: int = 40) -> float:
    rng = np.random.default_rng(int(range_m * 10))
    out = np.empty(len(FIELDS))
    hits = 0
    for _ in range(n):
        photodetector_measure(
            0.0,
            np.array([-range_m, 0.0, DEPTH]),
            R_NORTH,
            LIGHT,
            AXIS_WEST,
            optics,
            PARAMS,
            rng,
            out,
        )
        hits += int(out[VALID])
    return hits / n


def test_fields_layout() -> None:
    assert FIELDS[:2] == ("t", "valid")
    assert FIELDS[CURRENT_A : CURRENT_D + 1] == ("current_a", "current_b", "current_c", "current_d")
    assert len(set(FIELDS)) == len(FIELDS)


def test_settings_validation() -> None:
    with pytest.raises(ValidationError, match="images beyond the diode"):
        PhotodetectorSettings(fov_half_angle=math.radians(20.0))
    with pytest.raises(ValidationError, match="gap"):
        PhotodetectorSettings(gap=0.02, detector_size=0.01)
    with pytest.raises(ValidationError, match="Extra inputs"):
        PhotodetectorSettings.model_validate({"lens": "convex"})
    s = PhotodetectorSettings(bandwidth=5e3)
    assert PhotodetectorSettings.model_validate_json(s.model_dump_json()) == s


def test_offset_response_is_the_erf_of_a_gaussian_spot() -> None:
    """No gap and a wide diode: Δ = erf(ξ/(√2 σ)), the textbook quadrant response."""
    ideal = compile_photodetector(
        PhotodetectorSettings(gap=0.0, detector_size=0.2, focal_length=0.02)
    )
    sigma = ideal.spot_sigma
    for xi in np.linspace(-3e-3, 3e-3, 13):
        assert offset_response(xi, sigma, ideal) == pytest.approx(
            erf(xi / (math.sqrt(2.0) * sigma)), abs=1e-12
        )


def test_calibration_inverts_the_response_over_the_field_of_view() -> None:
    edge = PARAMS.focal_length * PARAMS.tan_fov
    xs = np.linspace(-edge, edge, 41)
    deltas = [offset_response(x, PARAMS.spot_sigma, PARAMS) for x in xs]
    assert np.all(np.diff(deltas) > 0.0)  # monotone
    for x, d in zip(xs[1:-1], deltas[1:-1], strict=True):
        xi, inside = invert_offset(d, PARAMS)
        assert inside
        assert xi == pytest.approx(x, abs=1e-12)
    assert not invert_offset(0.999, PARAMS)[1]  # beyond the field of view's response


def test_currents_follow_inverse_square_and_beer_lambert() -> None:
    """Without the aureole the sum scales as e^(-c r)/r² between two ranges, and equals
    I·e^(-c r)/r²·A·T·R·(share on the diode) on the axis."""
    optics = compile_optics(
        WaterOptics(glow_fraction=0.0, blur_rate=0.0), DockLight(source_diameter=0.0)
    )
    c = WaterOptics().attenuation
    sums = {}
    for r in (10.0, 20.0):
        sums[r] = light_currents(
            np.array([-r, 0.0, DEPTH]), R_NORTH, LIGHT, AXIS_WEST, optics, PARAMS
        ).sum()
    assert sums[20.0] / sums[10.0] == pytest.approx(math.exp(-c * 10.0) / 4.0, rel=1e-12)
    share = (
        erf(PARAMS.half_size / (math.sqrt(2) * PARAMS.spot_sigma))
        - erf(PARAMS.half_gap / (math.sqrt(2) * PARAMS.spot_sigma))
    ) ** 2
    expected = (
        DockLight().intensity
        * math.exp(-c * 10.0)
        / 100.0
        * PARAMS.aperture_area
        * SETTINGS.filter_transmission
        * SETTINGS.responsivity
        * share
    )
    assert sums[10.0] == pytest.approx(expected, rel=1e-12)


def test_quadrant_signs_follow_the_inverted_image() -> None:
    """A light to the right and below lands left and up on the diode: Δx < 0, Δy > 0."""
    sensor = np.array([-15.0, -0.5, DEPTH - 0.4])  # the light is right (east) and below
    I = light_currents(sensor, R_NORTH, LIGHT, AXIS_WEST, OPTICS, PARAMS)
    a, b, c, d = I
    assert (a + d) < (b + c)
    assert (a + b) > (c + d)
    out = np.empty(len(FIELDS))
    photodetector_measure(
        0.0, sensor, R_NORTH, LIGHT, AXIS_WEST, OPTICS, PARAMS, np.random.default_rng(0), out
    )
    assert out[DX] < 0.0 < out[DY]
    assert out[BEARING_H] > 0.0 and out[BEARING_V] > 0.0


def test_bearings_within_a_fifth_of_a_degree_at_20_m() -> None:
    R_body = rotation(0.08, -0.05, 1.2)
    sensor = np.array([300.0, -40.0, 22.0])
    rng = np.random.default_rng(7)
    out = np.empty(len(FIELDS))
    worst = 0.0
    for h_deg in (-3.0, -1.5, 0.0, 2.0, 3.0):
        for v_deg in (-3.0, 0.0, 1.0, 3.0):
            d = np.array([1.0, math.tan(math.radians(h_deg)), math.tan(math.radians(v_deg))])
            light = sensor + R_body @ (20.0 * d / np.linalg.norm(d))
            for _ in range(10):
                photodetector_measure(
                    1.0, sensor, R_body, light, sensor - light, OPTICS, PARAMS, rng, out
                )
                assert out[VALID] == 1.0 and out[0] == 1.0
                worst = max(
                    worst,
                    abs(math.degrees(out[BEARING_H]) - h_deg),
                    abs(math.degrees(out[BEARING_V]) - v_deg),
                )
    assert worst < 0.2
    print(f"worst photodetector bearing error at 20 m: {worst:.3f} deg")


def test_range_is_set_by_the_noise_and_moves_with_turbidity() -> None:
    assert _valid_share(25.0) == 1.0
    assert _valid_share(30.0) == 1.0  # the paper's hand-over
    assert _valid_share(40.0) == 0.0
    # murkier water: both attenuations doubled (more scattering feeds the aureole, so c alone
    # would trade direct light for glow)
    murky = compile_optics(WaterOptics(attenuation=0.3, diffuse_attenuation=0.16), DockLight())
    clear = compile_optics(WaterOptics(attenuation=0.1), DockLight())
    assert _valid_share(25.0, murky) == 0.0
    assert _valid_share(40.0, clear) == 1.0


def test_outside_the_cone_or_the_field_of_view_is_invalid() -> None:
    rng = np.random.default_rng(3)
    out = np.empty(len(FIELDS))
    # 15 m away, 45° off the light's 30° cone, pointing straight at the light
    off = LIGHT + 15.0 * np.array([-math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0])
    facing = rotation(0.0, 0.0, -math.pi / 4)
    assert not light_currents(off, facing, LIGHT, AXIS_WEST, OPTICS, PARAMS).any()
    photodetector_measure(0.0, off, facing, LIGHT, AXIS_WEST, OPTICS, PARAMS, rng, out)
    assert out[VALID] == 0.0
    wide = compile_optics(WaterOptics(), DockLight(half_angle=math.radians(60.0)))
    photodetector_measure(0.0, off, facing, LIGHT, AXIS_WEST, wide, PARAMS, rng, out)
    assert out[VALID] == 1.0 and abs(out[BEARING_H]) < math.radians(0.2)
    # on the axis at 15 m but the vehicle yawed 8°: the light is outside the 5° baffle
    photodetector_measure(
        0.0,
        np.array([-15.0, 0, DEPTH]),
        rotation(0, 0, math.radians(8)),
        LIGHT,
        AXIS_WEST,
        OPTICS,
        PARAMS,
        rng,
        out,
    )
    assert out[VALID] == 0.0
    # and behind
    photodetector_measure(
        0.0,
        np.array([-15.0, 0, DEPTH]),
        rotation(0, 0, math.pi),
        LIGHT,
        AXIS_WEST,
        OPTICS,
        PARAMS,
        rng,
        out,
    )
    assert out[VALID] == 0.0


def test_noise_of_the_sum_matches_shot_and_amplifier_noise() -> None:
    rng = np.random.default_rng(11)
    out = np.empty(len(FIELDS))
    sensor = np.array([-20.0, 0.0, DEPTH])
    sums = []
    for _ in range(4000):
        photodetector_measure(0.0, sensor, R_NORTH, LIGHT, AXIS_WEST, OPTICS, PARAMS, rng, out)
        sums.append(out[SUM])
    I = light_currents(sensor, R_NORTH, LIGHT, AXIS_WEST, OPTICS, PARAMS)
    background = SETTINGS.dark_current + ambient_current(DEPTH, OPTICS, PARAMS) / 4.0
    var = sum(
        2 * ELEMENTARY_CHARGE * (i + background) * SETTINGS.bandwidth
        + SETTINGS.amplifier_noise**2 * SETTINGS.bandwidth
        for i in I
    )
    assert np.mean(sums) == pytest.approx(I.sum(), rel=0.01)
    assert np.std(sums) == pytest.approx(math.sqrt(var), rel=0.05)
    assert out[SNR] == pytest.approx(
        out[SUM]
        / (
            2
            * math.sqrt(
                2 * ELEMENTARY_CHARGE * background * SETTINGS.bandwidth
                + SETTINGS.amplifier_noise**2 * SETTINGS.bandwidth
            )
        )
    )


_SCRIPT = """
import json, sys
import numpy as np
from uuvtwin.core.sensors.optics import DockLight, WaterOptics, compile_optics
from uuvtwin.core.sensors.photodetector import (
    FIELDS, PhotodetectorSettings, compile_photodetector, photodetector_measure,
)
from uuvtwin.core.vehicle.dynamics import rotation
optics = compile_optics(WaterOptics(), DockLight())
params = compile_photodetector(PhotodetectorSettings())
rng = np.random.default_rng(5)
out = np.empty(len(FIELDS))
rows = []
for k in range(40):
    r = 5.0 + k
    sensor = np.array([-r, 0.02 * k, 25.0 - 0.01 * k])
    photodetector_measure(0.1 * k, sensor, rotation(0.01, 0.02 * (k % 3), -0.01 * (k % 5)),
                          np.array([0.0, 0.0, 25.0]), np.array([-1.0, 0.0, 0.0]),
                          optics, params, rng, out)
    rows.append([float(v).hex() for v in out])
print(json.dumps(rows))
"""


def _run(disable_jit: bool) -> list[list[str]]:
    rows: list[list[str]] = run_plain(_SCRIPT, compiled=not disable_jit)
    return rows


def test_compiled_and_plain_are_identical() -> None:
    compiled = _run(disable_jit=False)
    plain = _run(disable_jit=True)
    assert compiled == plain
    valid = [float.fromhex(row[VALID]) for row in compiled]
    assert 0 < sum(valid) < len(valid)  # both valid and invalid messages compared


def test_calibration_reads_a_little_small_at_long_range() -> None:
    """Noise free, the calibration (defocused spot only) meets the truth at short range and
    reads small as scatter and the aureole widen the spot: a scale error, 1.4 % at 20 m."""
    scale = {}
    for r in (5.0, 20.0, 30.0):
        d = np.array([1.0, math.tan(math.radians(3.0)), 0.0])
        sensor = LIGHT - r * d / np.linalg.norm(d)
        a, b, c, d_ = light_currents(sensor, R_NORTH, LIGHT, sensor - LIGHT, OPTICS, PARAMS)
        xi, inside = invert_offset(((a + d_) - (b + c)) / (a + b + c + d_), PARAMS)
        assert inside
        scale[r] = math.degrees(math.atan(-xi / PARAMS.focal_length)) / 3.0
    assert scale[5.0] == pytest.approx(1.0, abs=0.005)
    assert scale[20.0] == pytest.approx(0.986, abs=0.002)
    assert scale[30.0] < scale[20.0] < scale[5.0] < 1.0
