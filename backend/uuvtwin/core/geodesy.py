"""WGS84 geodesy for the twin: a session's local NED frame, the earth, and the map.

The simulation lives in a *local tangent frame*: NED axes fixed at the session's origin
(ARCHITECTURE.md: 30.0 N, 122.2 E, off Zhoushan), a flat frame that turns with the earth.
The inertial navigation system and the GPS live on the ellipsoid (latitude, longitude,
height). The two are tied *exactly*, through earth-centred earth-fixed (ECEF) coordinates,
not by a flat-earth scale: 1 km from the origin a flat-earth map is already ~8 cm off in
height, and the INS sees that curvature as a tilt of the local vertical.

The paper's eqs. 18-24 misprint the radii of curvature (R_M lacks the 3/2 power, R_N is
garbled) and the Mercator scale; the forms here are the standard ones (Groves 2013, eqs.
2.105-2.106; EPSG Guidance Note 7-2, method 9804/9805 "Mercator"), each held to pymap3d or
to a numerical integral by tests/test_geodesy.py.

Every function is a scalar ``@jit`` kernel, so compiled sensors and the INS can call it;
``*_many`` variants convert whole (N, 3) arrays for traces.
"""

import math
from typing import NamedTuple

import numpy as np

from uuvtwin.core._jit import jit

A = 6378137.0
"""m, WGS84 semi-major axis (NIMA TR8350.2, Table 3.1)."""
F = 1.0 / 298.257223563
"""WGS84 flattening (NIMA TR8350.2, Table 3.1)."""
E2 = F * (2.0 - F)
"""first eccentricity squared."""
E = math.sqrt(E2)
B = A * (1.0 - F)
"""m, semi-minor axis."""
OMEGA_IE = 7.292115e-5
"""rad/s, earth rotation rate (NIMA TR8350.2, Table 3.1)."""
GM = 3.986004418e14
"""m^3/s^2, earth's gravitational constant incl. the atmosphere (NIMA TR8350.2, Table 3.1)."""
GAMMA_E = 9.7803253359
"""m/s^2, normal gravity at the equator (NIMA TR8350.2, Table 3.4)."""
GAMMA_P = 9.8321849378
"""m/s^2, normal gravity at the poles (NIMA TR8350.2, Table 3.4)."""
_SOMIGLIANA_K = (B * GAMMA_P) / (A * GAMMA_E) - 1.0
_M = OMEGA_IE**2 * A**2 * B / GM
"""the ratio of centrifugal to gravitational acceleration at the equator, ω²a²b/GM."""


class Origin(NamedTuple):
    """Geodetic origin of a session's local NED frame."""

    lat: float
    """rad, geodetic latitude."""
    lon: float
    """rad, longitude, east positive."""
    h: float
    """m, height above the WGS84 ellipsoid."""


DEFAULT_ORIGIN = Origin(math.radians(30.0), math.radians(122.2), 0.0)
"""30.0 N, 122.2 E, on the ellipsoid: off Zhoushan, where the paper's seabed came from."""


@jit
def radii(lat: float) -> tuple[float, float]:
    """(R_M, R_N), m: meridian and prime-vertical radii of curvature at latitude lat (rad).

    R_M = a(1−e²)/(1−e² sin²φ)^(3/2) is the radius of the north-south section, so a step of
    dφ moves (R_M + h) dφ north; R_N = a/√(1−e² sin²φ) that of the east-west section, so a
    step of dλ moves (R_N + h) cos φ dλ east.
    """
    s = math.sin(lat)
    w2 = 1.0 - E2 * s * s
    R_N = A / math.sqrt(w2)
    R_M = R_N * (1.0 - E2) / w2
    return R_M, R_N


@jit
def gravity(lat: float, h: float) -> float:
    """m/s², magnitude of normal gravity (gravitation + centrifugal) at lat (rad), height h (m).

    Somigliana's closed form on the ellipsoid, with the second-order free-air correction of
    NIMA TR8350.2 eq. 4-3 (good to < 1e-6 relative within a few km of the ellipsoid, which
    covers every depth a UUV reaches).
    """
    s2 = math.sin(lat) ** 2
    g0 = GAMMA_E * (1.0 + _SOMIGLIANA_K * s2) / math.sqrt(1.0 - E2 * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + _M - 2.0 * F * s2) * h + 3.0 * h * h / (A * A))


@jit
def geodetic_to_ecef(lat: float, lon: float, h: float) -> tuple[float, float, float]:
    """ECEF (x, y, z), m, of a geodetic point (rad, rad, m)."""
    _, R_N = radii(lat)
    cl = math.cos(lat)
    return (
        (R_N + h) * cl * math.cos(lon),
        (R_N + h) * cl * math.sin(lon),
        (R_N * (1.0 - E2) + h) * math.sin(lat),
    )


@jit
def ecef_to_geodetic(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Geodetic (lat, lon, h), rad, rad, m, of an ECEF point (not at the earth's centre).

    Bowring's parametric-latitude iteration: near the ellipsoid each pass gains about the
    factor e⁴ (~1e-5), so three passes reach rounding; a fourth covers heights of thousands
    of km. A pass that gives back the β it started from is a fixed point, whose every later
    pass would give the same latitude: it ends there (near the ellipsoid after two passes,
    three times in four), with the four passes' bits. The height comes from the form that
    has no cancellation at the poles or the equator.
    """
    lon = math.atan2(y, x)
    p = math.hypot(x, y)
    ep2 = E2 / (1.0 - E2)
    beta = math.atan2(z, p * (1.0 - F))
    lat = 0.0
    for _ in range(4):
        sb, cb = math.sin(beta), math.cos(beta)
        lat = math.atan2(z + ep2 * B * sb**3, p - E2 * A * cb**3)
        nxt = math.atan2((1.0 - F) * math.sin(lat), math.cos(lat))
        if nxt == beta:
            break
        beta = nxt
    s = math.sin(lat)
    h = p * math.cos(lat) + z * s - A * math.sqrt(1.0 - E2 * s * s)
    return lat, lon, h


@jit
def ned_to_ecef_rotation(lat: float, lon: float) -> np.ndarray:
    """C_en (3, 3): rotates NED components at (lat, lon) into ECEF; its columns are the N,
    E and D unit vectors in ECEF."""
    sl, cl = math.sin(lat), math.cos(lat)
    so, co = math.sin(lon), math.cos(lon)
    C = np.empty((3, 3))
    C[0, 0], C[0, 1], C[0, 2] = -sl * co, -so, -cl * co
    C[1, 0], C[1, 1], C[1, 2] = -sl * so, co, -cl * so
    C[2, 0], C[2, 1], C[2, 2] = cl, 0.0, -sl
    return C


@jit
def ned_to_geodetic(origin: Origin, n: float, e: float, d: float) -> tuple[float, float, float]:
    """Geodetic (lat, lon, h) of the point (n, e, d), m, of the origin's local NED frame."""
    x0, y0, z0 = geodetic_to_ecef(origin.lat, origin.lon, origin.h)
    sl, cl = math.sin(origin.lat), math.cos(origin.lat)
    so, co = math.sin(origin.lon), math.cos(origin.lon)
    x = x0 - sl * co * n - so * e - cl * co * d
    y = y0 - sl * so * n + co * e - cl * so * d
    z = z0 + cl * n - sl * d
    return ecef_to_geodetic(x, y, z)


@jit
def geodetic_to_ned(origin: Origin, lat: float, lon: float, h: float) -> tuple[float, float, float]:
    """(n, e, d), m, in the origin's local NED frame, of a geodetic point (rad, rad, m)."""
    x0, y0, z0 = geodetic_to_ecef(origin.lat, origin.lon, origin.h)
    x, y, z = geodetic_to_ecef(lat, lon, h)
    dx, dy, dz = x - x0, y - y0, z - z0
    sl, cl = math.sin(origin.lat), math.cos(origin.lat)
    so, co = math.sin(origin.lon), math.cos(origin.lon)
    return (
        -sl * co * dx - sl * so * dy + cl * dz,
        -so * dx + co * dy,
        -cl * co * dx - cl * so * dy - sl * dz,
    )


@jit
def local_to_tangent_rotation(origin: Origin, lat: float, lon: float) -> np.ndarray:
    """C_Tn (3, 3): rotates NED components at (lat, lon) into the origin's NED frame T.

    The simulation's attitude and velocity are relative to T; the INS's to the local level
    at the vehicle. 1 km from the origin the two differ by ~1.6e-4 rad (0.009°).
    """
    C_eT = ned_to_ecef_rotation(origin.lat, origin.lon)
    C_en = ned_to_ecef_rotation(lat, lon)
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            # a fixed summation order: the same bits compiled and plain
            C[i, j] = C_eT[0, i] * C_en[0, j] + C_eT[1, i] * C_en[1, j] + C_eT[2, i] * C_en[2, j]
    return C


@jit
def ned_to_geodetic_many(origin: Origin, ned: np.ndarray) -> np.ndarray:
    """(N, 3) lat, lon, h of (N, 3) NED points of the origin's frame."""
    out = np.empty((ned.shape[0], 3))
    for k in range(ned.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = ned_to_geodetic(origin, ned[k, 0], ned[k, 1], ned[k, 2])
    return out


@jit
def geodetic_to_ned_many(origin: Origin, llh: np.ndarray) -> np.ndarray:
    """(N, 3) NED points of the origin's frame of (N, 3) lat, lon, h."""
    out = np.empty((llh.shape[0], 3))
    for k in range(llh.shape[0]):
        out[k, 0], out[k, 1], out[k, 2] = geodetic_to_ned(origin, llh[k, 0], llh[k, 1], llh[k, 2])
    return out


@jit
def isometric_latitude(lat: float) -> float:
    """ψ(φ) = ∫₀^φ R_M/(R_N cos φ') dφ': the ellipsoid's isometric latitude, rad."""
    # asinh(tan φ) = ln tan(π/4 + φ/2), exact at the equator; atanh(e sin φ) =
    # ½ ln((1 + e sin φ)/(1 − e sin φ))
    return math.asinh(math.tan(lat)) - E * math.atanh(E * math.sin(lat))


@jit
def mercator(lat: float, lon: float, lon0: float, lat_ts: float = 0.0) -> tuple[float, float]:
    """(x, y) = (easting, northing), m, on the ellipsoidal Mercator projection.

    EPSG method 9804/9805: x = a k0 (λ − λ0), y = a k0 ψ(φ) with ψ the isometric latitude
    and k0 = cos φ_ts / √(1 − e² sin² φ_ts). With lat_ts = 0 (k0 = 1) this is World
    Mercator, EPSG:3395. The paper's eqs. 22-23 meant the variant with the true-scale
    parallel at the origin (their K_m with cos X0): pass lat_ts = origin.lat for that.
    The axes are the map's (x east, y north), as EPSG orders them, not the NED frame's.
    """
    s = math.sin(lat_ts)
    k0 = math.cos(lat_ts) / math.sqrt(1.0 - E2 * s * s)
    d_lon = lon - lon0
    if abs(d_lon) > math.pi:  # across the antimeridian; the fold would cost digits otherwise
        d_lon = (d_lon + math.pi) % (2.0 * math.pi) - math.pi
    return A * k0 * d_lon, A * k0 * isometric_latitude(lat)
