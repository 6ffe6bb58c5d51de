"""The hull as the dynamics see it, for the front end to draw: Myring's profile and the fins.

Myring (1976), with Prestero's parameters (P-Tab. 2.1): a rounded nose of length a (cut by
a_offset), a cylinder of length b, a cubic tail of length c (cut by c_offset) whose slope at
its end is the tail semi-angle theta.
"""

import math
from typing import Any

import numpy as np

from uuvtwin.core.vehicle.remus100 import VehicleSettings


def myring_radius(s: VehicleSettings, xi: np.ndarray) -> np.ndarray:
    """Hull radius (m) at distances xi (m) aft of the nose tip; 0 outside the hull."""
    xi = np.asarray(xi, dtype=float)
    d, a, c = s.diameter, s.myring_a, s.myring_c
    nose_end = a - s.myring_a_offset
    tail_start = nose_end + s.myring_b
    tan_t = math.tan(s.myring_theta)
    nose = (
        0.5
        * d
        * np.clip(1.0 - ((xi + s.myring_a_offset - a) / a) ** 2, 0.0, 1.0) ** (1.0 / s.myring_n)
    )
    xt = xi - tail_start
    tail = (
        0.5 * d - (3.0 * d / (2.0 * c**2) - tan_t / c) * xt**2 + (d / c**3 - tan_t / c**2) * xt**3
    )
    r = np.where(xi < nose_end, nose, np.where(xi <= tail_start, 0.5 * d, tail))
    return np.where((xi < 0.0) | (xi > s.length), 0.0, np.maximum(r, 0.0))


def hull_geometry(s: VehicleSettings, n_points: int = 96) -> dict[str, Any]:
    """Hull profile, fins and propeller in body coordinates (x forward from the CB, m)."""
    xi = np.linspace(0.0, s.length, n_points)
    radius = myring_radius(s, xi)
    x_body = s.x_cb_from_nose - xi
    x_tail = s.x_cb_from_nose - s.length
    return {
        "length": s.length,
        "diameter": s.diameter,
        "profile": [[float(x), float(r)] for x, r in zip(x_body, radius, strict=True)],
        "fins": {
            "x": s.x_fin,
            "span": s.fin_span,
            "chord": s.fin_chord,
            "root_radius": float(myring_radius(s, np.array([s.x_cb_from_nose - s.x_fin]))[0]),
            "max_angle": s.fin_max,
        },
        "propeller": {"x": x_tail, "diameter": 0.7 * s.diameter},
    }
