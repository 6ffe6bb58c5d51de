"""GPS (a fix only at the surface) and the pressure depth sensor."""

import math

import numpy as np
import pymap3d as pm
import pytest

from plain_python import run_plain
from uuvtwin.core.geodesy import DEFAULT_ORIGIN, ned_to_geodetic
from uuvtwin.core.sensors import depth as depth_module
from uuvtwin.core.sensors import gps as gps_module
from uuvtwin.core.sensors.depth import DepthSettings, compile_depth, depth_measure
from uuvtwin.core.sensors.gps import GpsSettings, compile_gps, gps_measure

WGS84 = pm.Ellipsoid.from_name("wgs84")
LAT, LON, H = ned_to_geodetic(DEFAULT_ORIGIN, 800.0, 600.0, 0.2)


def fixes(n: int, depth: float, seed: int = 1, **settings: float) -> np.ndarray:
    p = compile_gps(GpsSettings(**settings))
    rng = np.random.default_rng(seed)
    out = np.empty((n, gps_module.SIZE))
    for k in range(n):
        gps_measure(k * p.period, LAT, LON, H, depth, p, rng, out[k])
    return out


def readings(n: int, z: float, seed: int = 1, **settings: float) -> np.ndarray:
    p = compile_depth(DepthSettings(**settings))
    rng = np.random.default_rng(seed)
    out = np.empty((n, depth_module.SIZE))
    for k in range(n):
        depth_measure(k * p.period, z, p, rng, out[k])
    return out


def test_message_layouts():
    assert gps_module.FIELDS[:2] == ("t", "valid") == depth_module.FIELDS[:2]
    assert gps_module.FIELDS == ("t", "valid", "lat", "lon", "h", "sigma_h")
    assert depth_module.FIELDS == ("t", "valid", "depth")
    assert gps_module.FIELDS[gps_module.SIGMA_H] == "sigma_h"
    assert depth_module.FIELDS[depth_module.DEPTH] == "depth"


@pytest.mark.parametrize("depth", [0.5, 0.51, 2.0, 25.0])
def test_no_fix_below_half_a_metre(depth):
    out = fixes(5, depth)
    assert np.all(out[:, gps_module.VALID] == 0.0)
    assert np.all(np.isnan(out[:, gps_module.LAT :]))
    assert np.array_equal(out[:, gps_module.T], np.arange(5.0))


@pytest.mark.parametrize("depth", [-0.4, 0.0, 0.49])
def test_fix_at_the_surface(depth):
    out = fixes(5, depth)
    assert np.all(out[:, gps_module.VALID] == 1.0)
    assert np.all(out[:, gps_module.SIGMA_H] == 1.5)


def test_the_noise_stream_does_not_depend_on_the_fix():
    # the generator advances the same with or without a fix: what follows is unchanged
    a = fixes(3, 0.0, seed=4)
    b = fixes(3, 10.0, seed=4)
    assert np.isnan(b[0, gps_module.LAT]) and not np.isnan(a[0, gps_module.LAT])
    mixed = np.empty((2, gps_module.SIZE))
    p = compile_gps(GpsSettings())
    rng = np.random.default_rng(4)
    gps_measure(0.0, LAT, LON, H, 10.0, p, rng, mixed[0])
    gps_measure(1.0, LAT, LON, H, 0.0, p, rng, mixed[1])
    assert np.array_equal(mixed[1, 1:], a[1, 1:])


def test_gps_noise_in_metres_has_the_set_spread():
    n = 20000
    out = fixes(n, 0.0, seed=9)
    ned = np.array(
        pm.geodetic2ned(
            out[:, gps_module.LAT],
            out[:, gps_module.LON],
            out[:, gps_module.H],
            LAT,
            LON,
            H,
            ell=WGS84,
            deg=False,
        )
    ).T
    std = ned.std(axis=0)
    assert std[0] == pytest.approx(1.5, rel=0.03)
    assert std[1] == pytest.approx(1.5, rel=0.03)
    assert std[2] == pytest.approx(3.0, rel=0.03)
    assert np.abs(ned.mean(axis=0)).max() < 4 * 3.0 / math.sqrt(n)
    assert abs(np.corrcoef(ned[:, 0], ned[:, 1])[0, 1]) < 0.03


def test_gps_settings_are_validated():
    with pytest.raises(ValueError, match="greater than or equal to 0"):
        GpsSettings(sigma_horizontal=-1.0)
    with pytest.raises(ValueError, match="Extra inputs"):
        GpsSettings(hdop=1.0)
    assert compile_gps(GpsSettings(rate=5.0)).period == pytest.approx(0.2)


def test_depth_noise_and_quantisation():
    n = 20000
    z = 12.3456
    out = readings(n, z, seed=2)
    assert np.all(out[:, depth_module.VALID] == 1.0)
    d = out[:, depth_module.DEPTH]
    steps = d / 0.01
    assert np.abs(steps - np.round(steps)).max() < 1e-6  # on the 1 cm grid
    # white noise of 2 cm, plus the rounding's uniform 1 cm² / 12
    assert d.std() == pytest.approx(math.sqrt(0.02**2 + 0.01**2 / 12), rel=0.03)
    assert d.mean() == pytest.approx(z, abs=4 * 0.02 / math.sqrt(n))
    # a quiet sensor shows the rounding alone: the nearest step, within half of it
    quiet = readings(50, z, sigma=0.0)[:, depth_module.DEPTH]
    assert np.all(quiet == quiet[0]) and abs(quiet[0] - z) <= 0.005
    assert quiet[0] == pytest.approx(12.35)


def test_depth_without_rounding():
    d = readings(1000, 3.21, resolution=0.0)[:, depth_module.DEPTH]
    steps = d / 0.01
    assert np.abs(steps - np.round(steps)).max() > 0.1


@pytest.mark.parametrize("z", [-0.01, 300.01, 1000.0, math.nan])
def test_depth_out_of_range_is_invalid(z):
    out = readings(3, z)
    assert np.all(out[:, depth_module.VALID] == 0.0)
    assert np.all(np.isnan(out[:, depth_module.DEPTH]))


@pytest.mark.parametrize("z", [0.0, 300.0])
def test_depth_range_is_inclusive(z):
    out = readings(3, z)
    assert np.all(out[:, depth_module.VALID] == 1.0)


def test_depth_settings_are_validated():
    with pytest.raises(ValueError, match="range_min"):
        DepthSettings(range_min=10.0, range_max=5.0)
    with pytest.raises(ValueError, match="Extra inputs"):
        DepthSettings(offset=1.0)
    p = compile_depth(DepthSettings())
    assert (p.period, p.sigma, p.resolution, p.range_max) == (0.1, 0.02, 0.01, 300.0)


def short_run() -> list[float]:
    values = list(fixes(20, 0.1, seed=5).ravel()) + list(fixes(3, 1.0, seed=5).ravel())
    values += list(readings(20, 7.5, seed=6).ravel()) + list(readings(3, -1.0).ravel())
    return [float(v) for v in values]


PLAIN_SCRIPT = """
import json
from tests.test_gps_depth import short_run
print(json.dumps(short_run()))
"""


def test_compiled_and_plain_python_paths_agree():
    plain = np.array(run_plain(PLAIN_SCRIPT))
    compiled = np.array(short_run())
    # the same bits, NaNs where there is no fix or reading
    assert np.array_equal(plain, compiled, equal_nan=True)
