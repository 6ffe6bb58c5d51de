"""The Kalman filter's moves against plain numpy, and the mode hand-over."""

import numpy as np
import pytest

from uuvtwin.core.navigation.kalman import MAX_MEASUREMENTS, MAX_STATES, propagate, update
from uuvtwin.core.navigation.modes import (
    FINAL,
    MEDIUM_LONG,
    MEDIUM_SHORT,
    REMOTE,
    ModeSettings,
    mode_for,
)


def random_spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


@pytest.mark.parametrize("m", [1, 2, 3])
def test_update_is_the_textbook_kalman_update(m):
    rng = np.random.default_rng(m)
    n = 15
    P, R = random_spd(rng, n), random_spd(rng, m) * 0.1
    H, y, dx = rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=n)
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    dx_ref = dx + K @ y
    A = np.eye(n) - K @ H
    P_ref = A @ P @ A.T + K @ R @ K.T  # Joseph form; (I - K H) P for this optimal K
    P1, dx1 = P.copy(), dx.copy()
    nis = update(P1, dx1, H, y, R, 1e9)
    assert nis == pytest.approx(y @ np.linalg.solve(S, y), rel=1e-14)
    assert np.allclose(dx1, dx_ref, rtol=1e-13, atol=0.0)
    # the Cholesky solve and the n^2 m form of Joseph's agree with numpy's dense one to
    # round-off (2e-16 to 5e-16 of the largest entry here; 300 random cases: <= 8.5e-16)
    assert np.max(np.abs(P1 - P_ref)) <= 2e-15 * np.max(np.abs(P_ref))
    assert np.allclose(P1, (np.eye(n) - K @ H) @ P, rtol=0.0, atol=1e-12)
    assert np.array_equal(P1, P1.T)


def test_a_measurement_without_a_positive_innovation_covariance_is_not_fused():
    P, dx = np.zeros((15, 15)), np.zeros(15)  # nothing uncertain, a noiseless measurement
    H = np.zeros((1, 15))
    H[0, 2] = 1.0
    nis = update(P, dx, H, np.array([1.0]), np.zeros((1, 1)), 16.0)
    assert nis == -np.inf and np.all(dx == 0) and np.all(P == 0)


def test_an_outlier_beyond_the_gate_is_not_fused():
    P, dx = np.eye(15), np.zeros(15)
    H = np.zeros((1, 15))
    H[0, 0] = 1.0
    nis = update(P, dx, H, np.array([100.0]), np.eye(1), 16.0)
    assert nis < -16.0 and np.all(dx == 0) and np.array_equal(P, np.eye(15))


def test_propagate_is_phi_p_phi_t_plus_q():
    rng = np.random.default_rng(0)
    P, Q, Phi = random_spd(rng, 15), random_spd(rng, 15), rng.normal(size=(15, 15))
    P1 = P.copy()
    propagate(P1, Phi, Q, np.empty((15, 15)))
    assert np.allclose(P1, Phi @ P @ Phi.T + Q)


def test_modes_hand_over_in_order_with_hysteresis():
    s = ModeSettings()
    th = (s.usbl_distance, s.camera_distance, s.light_distance)
    mode, changes = 0, []
    for d in np.linspace(1400, 0, 14001):
        new = mode_for(d, mode, th, s.hysteresis)
        if new != mode:
            changes.append((new, d))
        mode = new
    assert [c[0] for c in changes] == [REMOTE, MEDIUM_LONG, MEDIUM_SHORT, FINAL]
    for (_, d), edge in zip(changes[1:], th, strict=True):
        assert edge * 0.95 <= d <= edge
    # wavering around 50 m by less than the hysteresis does not flicker
    mode = MEDIUM_SHORT
    for d in 50 + 0.4 * np.sin(np.linspace(0, 20, 200)):
        mode = mode_for(d, mode, th, s.hysteresis)
        assert mode == MEDIUM_SHORT


def test_thresholds_must_be_ordered():
    with pytest.raises(ValueError, match="ordered"):
        ModeSettings(camera_distance=20.0)


def test_sizes_beyond_the_stack_scratch_are_refused():
    n = MAX_STATES + 1
    with pytest.raises(ValueError, match="MAX_STATES"):
        propagate(np.eye(n), np.eye(n), np.eye(n), np.empty((n, n)))
    m = MAX_MEASUREMENTS + 1
    with pytest.raises(ValueError, match="MAX_"):
        update(np.eye(3), np.zeros(3), np.ones((m, 3)), np.zeros(m), np.eye(m), 10.0)
