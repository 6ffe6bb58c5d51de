"""Paths: the point, the tangent and the projection against closed forms."""

import math

import numpy as np
import pytest

from uuvtwin.core.control.guidance import (
    carrot,
    helix_path,
    path_point,
    path_tangent,
    polyline_path,
    project,
)


def test_polyline_point_tangent_and_projection():
    path = polyline_path(np.array([[0, 0, 0], [100, 0, 10], [100, 50, 10]], float))
    leg = math.hypot(100, 10)
    assert np.allclose(path_point(path, leg / 2), [50, 0, 5])
    assert np.allclose(path_tangent(path, 1.0), np.array([100, 0, 10]) / leg)
    assert np.allclose(path_point(path, leg + 20), [100, 20, 10])
    assert project(path, np.array([30.0, 7.0, 3.0]), 0.0) == pytest.approx(
        np.dot([30, 7, 3], [100, 0, 10]) / leg
    )
    # past the last vertex the path goes on straight (into the dock)
    assert project(path, np.array([100.0, 80.0, 10.0]), leg + 40) == pytest.approx(leg + 80)
    assert np.allclose(path_point(path, leg + 80), [100, 80, 10])


def test_zero_length_leg_is_refused():
    with pytest.raises(ValueError, match="zero length"):
        polyline_path(np.array([[0, 0, 0], [0, 0, 0]], float))


def test_helix_is_eqs_44_to_46_in_arc_length():
    w, vz, R = math.pi / 33, 13.5 / 66, 13.5
    path = helix_path(30.0, (48.0, 15.0), R, 0.0, w, vz)
    speed = math.hypot(R * w, vz)
    s0 = path.s_points[-1]
    for tau in (0.0, 10.0, 47.0, 130.0):
        expected = [R * math.cos(w * tau) + 48, R * math.sin(w * tau) + 15, vz * tau]
        assert np.allclose(path_point(path, s0 + speed * tau), expected, atol=1e-9)
        tangent = path_tangent(path, s0 + speed * tau)
        assert np.linalg.norm(tangent) == pytest.approx(1.0)
    # the lead-in is level and ends at the helix start along its horizontal tangent
    assert np.allclose(path_point(path, s0), [61.5, 15, 0])
    assert np.allclose(path_point(path, 0.0), [61.5, -15, 0])
    assert np.allclose(path_tangent(path, s0 - 1), [0, 1, 0])


def test_helix_projection_follows_the_turns_without_jumping():
    path = helix_path(30.0, (0.0, 0.0), 10.0, 0.0, 0.1, 0.05)
    speed = math.hypot(1.0, 0.05)
    s0 = path.s_points[-1]
    s = s0
    for tau in np.arange(0.0, 200.0, 0.5):  # three turns, each above the last
        s = project(path, np.array(path_point(path, s0 + speed * tau)) * 1.02, s)
        assert s == pytest.approx(s0 + speed * tau, abs=1e-6)


def test_carrot_on_a_circle_keeps_a_vehicle_on_the_circle_heading_tangent():
    path = helix_path(5.0, (0.0, 0.0), 10.0, 0.0, 0.1, 0.0)
    s = path.s_points[-1] + 7.0
    p = np.array(path_point(path, s))
    aim = np.array(carrot(path, s, 6.0))
    assert np.dot(aim - p, p * [1, 1, 0]) == pytest.approx(0.0, abs=1e-9)
