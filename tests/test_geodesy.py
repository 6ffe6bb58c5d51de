"""WGS84 geodesy against pymap3d, numerical curvature and closed forms."""

import math

import numba
import numpy as np
import pymap3d as pm
import pymap3d.latitude
import pymap3d.lox
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from uuvtwin.core.geodesy import (
    DEFAULT_ORIGIN,
    E2,
    GAMMA_E,
    GAMMA_P,
    GM,
    OMEGA_IE,
    A,
    B,
    F,
    Origin,
    ecef_to_geodetic,
    geodetic_to_ecef,
    geodetic_to_ned,
    geodetic_to_ned_many,
    gravity,
    isometric_latitude,
    local_to_tangent_rotation,
    mercator,
    ned_to_geodetic,
    ned_to_geodetic_many,
    radii,
)

WGS84 = pm.Ellipsoid.from_name("wgs84")

origins = st.builds(
    Origin,
    lat=st.floats(math.radians(-80), math.radians(80)),
    lon=st.floats(-math.pi, math.pi),
    h=st.floats(-500.0, 500.0),
)
offsets = st.floats(-5000.0, 5000.0)


def metres_apart(lat1, lon1, h1, lat2, lon2, h2):
    """North, east and up separation of two nearby geodetic points, m."""
    R_M, R_N = radii(lat1)
    return (
        (lat2 - lat1) * (R_M + h1),
        (lon2 - lon1) * (R_N + h1) * math.cos(lat1),
        h2 - h1,
    )


def test_wgs84_constants_match_pymap3d():
    assert pytest.approx(WGS84.semimajor_axis, abs=0) == A
    assert pytest.approx(WGS84.eccentricity**2, rel=1e-15) == E2


def test_default_origin_is_off_zhoushan():
    o = DEFAULT_ORIGIN
    assert (math.degrees(o.lat), math.degrees(o.lon), o.h) == pytest.approx((30.0, 122.2, 0.0))


@settings(max_examples=300, deadline=None)
@given(origins, offsets, offsets, offsets)
def test_ned_to_geodetic_matches_pymap3d_within_a_millimetre(o, n, e, d):
    lat, lon, h = ned_to_geodetic(o, n, e, d)
    ref = pm.ned2geodetic(n, e, d, o.lat, o.lon, o.h, ell=WGS84, deg=False)
    sep = metres_apart(*ref, lat, lon, h)
    assert max(abs(x) for x in sep) < 1e-3


@settings(max_examples=300, deadline=None)
@given(origins, offsets, offsets, offsets)
def test_geodetic_to_ned_matches_pymap3d_and_inverts(o, n, e, d):
    lat, lon, h = pm.ned2geodetic(n, e, d, o.lat, o.lon, o.h, ell=WGS84, deg=False)
    got = geodetic_to_ned(o, lat, lon, h)
    ref = pm.geodetic2ned(lat, lon, h, o.lat, o.lon, o.h, ell=WGS84, deg=False)
    assert np.abs(np.subtract(got, ref)).max() < 1e-3
    back = geodetic_to_ned(o, *ned_to_geodetic(o, n, e, d))
    assert np.abs(np.subtract(back, (n, e, d))).max() < 1e-6


def test_flat_earth_would_be_centimetres_off_at_a_kilometre():
    # why the mapping goes through ECEF: 1 km north at constant NED depth is 8 cm higher
    _, _, h = ned_to_geodetic(DEFAULT_ORIGIN, 1000.0, 0.0, 0.0)
    R_M, _ = radii(DEFAULT_ORIGIN.lat)
    assert h == pytest.approx(1000.0**2 / (2 * R_M), rel=0.01)
    assert h > 0.07


@pytest.mark.parametrize("lat_deg", [-89.9999, -60.0, -1e-7, 0.0, 12.5, 30.0, 45.0, 89.9999])
@pytest.mark.parametrize("h", [-11000.0, -25.0, 0.0, 8848.0, 400e3, 20e6])
def test_ecef_round_trip_against_pymap3d(lat_deg, h):
    lat, lon = math.radians(lat_deg), math.radians(122.2)
    x, y, z = geodetic_to_ecef(lat, lon, h)
    assert np.allclose((x, y, z), pm.geodetic2ecef(lat, lon, h, ell=WGS84, deg=False), atol=1e-6)
    lat2, lon2, h2 = ecef_to_geodetic(x, y, z)
    assert abs(lat2 - lat) * (A + h) < 1e-6
    assert abs(h2 - h) < 1e-6
    assert abs(lon2 - lon) * (A + h) * math.cos(lat) < 1e-6


@numba.njit
def _four_passes(x, y, z):
    """ecef_to_geodetic's latitude as it was: always four passes."""
    p = math.hypot(x, y)
    beta = math.atan2(z, p * (1.0 - F))
    lat = 0.0
    for _ in range(4):
        sb, cb = math.sin(beta), math.cos(beta)
        lat = math.atan2(z + E2 / (1.0 - E2) * B * sb**3, p - E2 * A * cb**3)
        beta = math.atan2((1.0 - F) * math.sin(lat), math.cos(lat))
    return lat


def test_the_iteration_ends_at_its_fixed_point_with_the_four_passes_bits():
    rng = np.random.default_rng(11)
    for h_span in (100.0, 1e4, 1e7):  # near the ellipsoid, and far above it
        for _ in range(2000):
            lat, lon = rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)
            x, y, z = geodetic_to_ecef(lat, lon, rng.uniform(-h_span, h_span))
            assert ecef_to_geodetic(x, y, z)[0] == _four_passes(x, y, z)


def test_many_variants_agree_with_the_scalar_kernels():
    rng = np.random.default_rng(5)
    ned = rng.uniform(-3000, 3000, (50, 3))
    llh = ned_to_geodetic_many(DEFAULT_ORIGIN, ned)
    for k in range(50):
        assert tuple(llh[k]) == ned_to_geodetic(DEFAULT_ORIGIN, *ned[k])
    assert np.abs(geodetic_to_ned_many(DEFAULT_ORIGIN, llh) - ned).max() < 1e-6


@pytest.mark.parametrize("lat_deg", [0.0, 15.0, 30.0, 45.0, 60.0, 80.0])
def test_radii_are_the_curvature_of_pymap3d_ellipsoid(lat_deg):
    lat = math.radians(lat_deg)
    meridian, prime_vertical = radii(lat)
    # meridian radius: rate of the meridian arc length with latitude
    step = 1e-4
    arc = pymap3d.lox.meridian_arc(lat - step, lat + step, ell=WGS84, deg=False)
    assert meridian == pytest.approx(arc / (2 * step), rel=1e-8)
    # prime-vertical radius: the distance from the polar axis of a point on the
    # ellipsoid is R_N cos(lat)
    x, _, _ = pm.geodetic2ecef(lat, 0.0, 0.0, ell=WGS84, deg=False)
    assert prime_vertical == pytest.approx(x / math.cos(lat), rel=1e-12)


def test_the_papers_radii_as_printed_are_wrong():
    lat = DEFAULT_ORIGIN.lat
    R_M, R_N = radii(lat)
    s2 = math.sin(lat) ** 2
    paper_R_M = A * (1 - E2) / (1 - E2 * s2)  # eq. 18 without the 3/2 power
    paper_R_N = A / math.sqrt((1 - E2) * s2)  # eq. 18 as printed
    assert abs(paper_R_M - R_M) > 5e3  # m of radius: 0.8 m on every km of northing
    assert paper_R_N > 2 * R_N


def test_normal_gravity_matches_the_defining_values_and_the_series():
    assert gravity(0.0, 0.0) == pytest.approx(GAMMA_E, abs=1e-12)
    assert gravity(math.pi / 2, 0.0) == pytest.approx(GAMMA_P, abs=1e-12)
    # GRS80 series of Somigliana's formula (Moritz 1980, Geodetic Reference System 1980)
    for lat_deg in range(0, 91, 5):
        s2 = math.sin(math.radians(lat_deg)) ** 2
        series = GAMMA_E * (
            1 + 0.0052790414 * s2 + 0.0000232718 * s2**2 + 0.0000001262 * s2**3 + 7e-10 * s2**4
        )
        assert gravity(math.radians(lat_deg), 0.0) == pytest.approx(series, abs=2e-6)


def test_free_air_gradient_is_that_of_a_point_mass_within_a_percent():
    lat = DEFAULT_ORIGIN.lat
    R_M, R_N = radii(lat)
    r = math.sqrt(R_M * R_N)
    gradient = (gravity(lat, 50.0) - gravity(lat, -50.0)) / 100.0
    point_mass = -2 * GM / r**3
    assert gradient == pytest.approx(point_mass, rel=0.01)
    assert gradient == pytest.approx(-3.086e-6, rel=0.005)  # the textbook free-air value


def test_mercator_axes_and_scale():
    lon0 = math.radians(122.2)
    assert mercator(0.0, lon0 + 0.3, lon0)[1] == 0.0
    for d_lon in (-0.2, 0.0, 0.1, 0.4):
        assert mercator(0.5, lon0 + d_lon, lon0)[0] == pytest.approx(A * d_lon, abs=1e-6)
    # across the antimeridian the easting stays small
    assert mercator(0.5, -math.pi + 0.01, math.pi - 0.01)[0] == pytest.approx(A * 0.02, abs=1e-6)
    # conformal: the same scale north-south as east-west
    lat, step = math.radians(30.0), 1e-6
    R_M, R_N = radii(lat)
    k_north = (mercator(lat + step, lon0, lon0)[1] - mercator(lat - step, lon0, lon0)[1]) / (
        2 * step * R_M
    )
    k_east = A / (R_N * math.cos(lat))
    assert k_north == pytest.approx(k_east, rel=1e-8)


def test_mercator_true_scale_parallel():
    lat_ts = DEFAULT_ORIGIN.lat
    _, R_N = radii(lat_ts)
    step = 1e-6
    x1, _ = mercator(lat_ts, step, 0.0, lat_ts)
    assert x1 / (step * R_N * math.cos(lat_ts)) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("lat_deg", [-70.0, -10.0, 5.0, 30.0, 60.0, 84.0])
def test_isometric_latitude_is_the_integral_of_the_mercator_integrand(lat_deg):
    lat = math.radians(lat_deg)

    def integrand(p):
        return (1 - E2) / ((1 - E2 * math.sin(p) ** 2) * math.cos(p))

    value, _ = quad(integrand, 0.0, lat, epsabs=1e-13, epsrel=1e-13, limit=200)
    assert isometric_latitude(lat) == pytest.approx(value, abs=1e-12)
    assert isometric_latitude(lat) == pytest.approx(
        pymap3d.latitude.geodetic2isometric(lat, ell=WGS84, deg=False), abs=1e-12
    )


def test_the_papers_mercator_as_printed_is_wrong():
    lat = DEFAULT_ORIGIN.lat
    e = math.sqrt(E2)
    # eq. 22 as printed: (1 - e² sin)/(1 + e² sin) to the power e²/2
    printed = math.log(
        math.tan(math.pi / 4 + lat / 2)
        * ((1 - E2 * math.sin(lat)) / (1 + E2 * math.sin(lat))) ** (E2 / 2)
    )
    standard = math.log(
        math.tan(math.pi / 4 + lat / 2)
        * ((1 - e * math.sin(lat)) / (1 + e * math.sin(lat))) ** (e / 2)
    )
    assert isometric_latitude(lat) == pytest.approx(standard, abs=1e-14)
    assert A * abs(printed - standard) > 10e3  # m of northing


def test_local_to_tangent_rotation_against_pymap3d():
    o = DEFAULT_ORIGIN
    lat, lon, h = ned_to_geodetic(o, 900.0, -700.0, 25.0)
    C = local_to_tangent_rotation(o, lat, lon)
    assert np.allclose(C @ C.T, np.eye(3), atol=1e-14)
    assert np.allclose(local_to_tangent_rotation(o, o.lat, o.lon), np.eye(3), atol=1e-15)
    # a small displacement in the local NED frame at the point, seen from the origin
    delta = np.array([3.0, -4.0, 2.0])
    moved = pm.ned2geodetic(*delta, lat, lon, h, ell=WGS84, deg=False)
    a = np.array(pm.geodetic2ned(*moved, o.lat, o.lon, o.h, ell=WGS84, deg=False))
    b = np.array(pm.geodetic2ned(lat, lon, h, o.lat, o.lon, o.h, ell=WGS84, deg=False))
    assert np.abs(C @ delta - (a - b)).max() < 1e-6
    # 1.1 km from the origin the local vertical leans by distance / radius
    tilt = math.acos(C[2, 2])
    assert tilt == pytest.approx(math.hypot(900.0, 700.0) / radii(o.lat)[0], rel=0.01)


def test_earth_rate():
    sidereal_day = 86164.0905  # s
    assert sidereal_day == pytest.approx(2 * math.pi / OMEGA_IE, rel=1e-6)
