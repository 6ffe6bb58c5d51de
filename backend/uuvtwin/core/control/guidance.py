"""Guidance: a 3-D path (a polyline, optionally continued by a helix) and what to steer for.

The path is parametrised by arc length s. Guidance finds the vehicle's own place on it
(the projection s*), steers for a carrot a lookahead distance ahead along the tangent at s*
(line-of-sight guidance; on a curve this has no steady offset, unlike a carrot on the curve
itself), and regulates the along-path distance to a rabbit s_r(t) that moves by the mission's
time law. The docking approach is a polyline that ends on the dock's axis; the spiral is a
straight lead-in along the helix's tangent, then the helix of eqs. 44-46.
"""

import math
from typing import NamedTuple

import numpy as np

from uuvtwin.core._jit import jit_inline


class Path(NamedTuple):
    points: np.ndarray
    """(K, 3) polyline vertices in NED (m), K >= 2."""
    s_points: np.ndarray
    """(K,) arc length at each vertex (m)."""
    helix: bool
    """Whether a helix continues the polyline from its last vertex."""
    center: tuple[float, float]
    """Helix axis, north and east (m)."""
    radius: float
    angle0: float
    """Polar angle of the helix start about the axis (rad, from north towards east)."""
    angle_rate: float
    """d(angle)/ds (rad/m); positive turns clockwise seen from above."""
    depth_rate: float
    """dz/ds of the helix (m/m), positive descending."""


def polyline_path(points: np.ndarray) -> Path:
    """A path along straight legs through ``points`` (K, 3), extended beyond the last one."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
        raise ValueError(f"a path needs at least two 3-D points, got shape {pts.shape}")
    legs = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if np.any(legs <= 0.0):
        raise ValueError("path points must be distinct (a leg of zero length)")
    s = np.concatenate([[0.0], np.cumsum(legs)])
    return Path(pts, s, False, (0.0, 0.0), 0.0, 0.0, 0.0, 0.0)


def helix_path(
    lead_in: float,
    center: tuple[float, float],
    radius: float,
    depth0: float,
    angular_rate: float,
    descent_rate: float,
) -> Path:
    """A straight, level lead-in of length ``lead_in`` along the helix's horizontal
    tangent, then the helix. (Continuing the helix's descent backwards would put the
    lead-in's start above the sea surface.)

    The helix is p(tau) = center + radius [cos(w tau), sin(w tau)], z = depth0 + v_z tau:
    eqs. 44-46 with w = angular_rate (rad/s) and v_z = descent_rate (m/s, NED, down).
    """
    speed = math.hypot(radius * angular_rate, descent_rate)
    start = np.array([center[0] + radius, center[1], depth0])
    level = np.array([0.0, math.copysign(1.0, angular_rate), 0.0])
    base = polyline_path(np.stack([start - lead_in * level, start]))
    return base._replace(
        helix=True,
        center=(float(center[0]), float(center[1])),
        radius=radius,
        angle0=0.0,
        angle_rate=angular_rate / speed,
        depth_rate=descent_rate / speed,
    )


Point = tuple[float, float, float]


@jit_inline
def _leg(path: Path, s: float) -> int:
    """Index of the polyline leg that holds arc length s (the last one past the end)."""
    i = 0
    K = path.points.shape[0]
    while i < K - 2 and s > path.s_points[i + 1]:
        i += 1
    return i


@jit_inline
def path_point(path: Path, s: float) -> Point:
    """Point at arc length s (straight extrapolation past the ends of a polyline)."""
    K = path.points.shape[0]
    s_end = path.s_points[K - 1]
    if path.helix and s > s_end:
        a = path.angle0 + path.angle_rate * (s - s_end)
        return (
            path.center[0] + path.radius * math.cos(a),
            path.center[1] + path.radius * math.sin(a),
            path.points[K - 1, 2] + path.depth_rate * (s - s_end),
        )
    i = _leg(path, s)
    f = (s - path.s_points[i]) / (path.s_points[i + 1] - path.s_points[i])
    p0, p1 = path.points[i], path.points[i + 1]
    return (p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1]), p0[2] + f * (p1[2] - p0[2]))


@jit_inline
def path_tangent(path: Path, s: float) -> Point:
    """Unit tangent at arc length s."""
    K = path.points.shape[0]
    s_end = path.s_points[K - 1]
    if path.helix and s > s_end:
        a = path.angle0 + path.angle_rate * (s - s_end)
        rate = path.radius * path.angle_rate
        return (-rate * math.sin(a), rate * math.cos(a), path.depth_rate)
    i = _leg(path, s)
    leg = path.s_points[i + 1] - path.s_points[i]
    p0, p1 = path.points[i], path.points[i + 1]
    return ((p1[0] - p0[0]) / leg, (p1[1] - p0[1]) / leg, (p1[2] - p0[2]) / leg)


@jit_inline
def _project_on_helix(path: Path, p: np.ndarray, s_prev: float) -> float:
    s_end = path.s_points[path.points.shape[0] - 1]
    a_prev = path.angle0 + path.angle_rate * (s_prev - s_end)
    a = math.atan2(p[1] - path.center[1], p[0] - path.center[0])
    da = (a - a_prev + math.pi) % (2.0 * math.pi) - math.pi
    return max(s_end, s_prev + da / path.angle_rate)


@jit_inline
def project(path: Path, p: np.ndarray, s_prev: float) -> float:
    """The vehicle's place s* on the path, searched near its previous place s_prev.

    Searching near s_prev keeps s* continuous where the path comes back near itself (the
    helix's turns lie above each other).
    """
    K = path.points.shape[0]
    s_end = path.s_points[K - 1]
    if path.helix and s_prev >= s_end:
        return _project_on_helix(path, p, s_prev)
    best_s = 0.0
    best_d = math.inf
    for i in range(K - 1):
        a = path.points[i]
        b = path.points[i + 1]
        d = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
        leg = path.s_points[i + 1] - path.s_points[i]
        f = ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1] + (p[2] - a[2]) * d[2]) / (leg * leg)
        f = max(f, 0.0)
        if i < K - 2 or path.helix:
            f = min(f, 1.0)
        dist = math.sqrt(
            (p[0] - a[0] - f * d[0]) ** 2
            + (p[1] - a[1] - f * d[1]) ** 2
            + (p[2] - a[2] - f * d[2]) ** 2
        )
        if dist < best_d:
            best_d = dist
            best_s = path.s_points[i] + f * leg
    if path.helix and best_s >= s_end:
        # Past the lead-in: continue on the helix from its start.
        return _project_on_helix(path, p, s_end)
    return best_s


@jit_inline
def carrot(path: Path, s: float, lookahead: float) -> Point:
    """Line-of-sight point: lookahead (m) along the tangent at s."""
    p = path_point(path, s)
    d = path_tangent(path, s)
    return (p[0] + lookahead * d[0], p[1] + lookahead * d[1], p[2] + lookahead * d[2])
