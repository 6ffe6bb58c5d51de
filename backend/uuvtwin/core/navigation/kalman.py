"""The Kalman filter's two moves, for any small measurement: propagate and update.

Written out in loops: the matrices are 15x15 and the measurements one to three rows, where
numpy's BLAS calls cost more than the arithmetic.
"""

import numpy as np

from uuvtwin.core._jit import jit


@jit
def propagate(P: np.ndarray, Phi: np.ndarray, Q: np.ndarray, work: np.ndarray) -> None:
    """P <- Phi P Phi^T + Q in place (work: scratch of P's shape)."""
    n = P.shape[0]
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += Phi[i, k] * P[k, j]
            work[i, j] = acc
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for k in range(n):
                acc += work[i, k] * Phi[j, k]
            acc += Q[i, j]
            P[i, j] = acc
            P[j, i] = acc


@jit
def update(
    P: np.ndarray,
    dx: np.ndarray,
    H: np.ndarray,
    innovation: np.ndarray,
    R: np.ndarray,
    gate: float,
) -> float:
    """Fuse one measurement into the error state dx and its covariance P, in place.

    H (m, n), innovation (m,) = measured - predicted, R (m, m). Joseph form, so P stays
    symmetric and positive. Returns the normalised innovation squared (NIS); a measurement
    whose NIS exceeds ``gate`` (chi-square) is an outlier and is not fused (returns -NIS).
    """
    m, n = H.shape
    PHt = np.zeros((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for k in range(n):
                acc += P[i, k] * H[j, k]
            PHt[i, j] = acc
    S = R.copy()
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for k in range(n):
                acc += H[i, k] * PHt[k, j]
            S[i, j] += acc
    S_inv = np.linalg.inv(S)
    nis = 0.0
    for i in range(m):
        for j in range(m):
            nis += innovation[i] * S_inv[i, j] * innovation[j]
    if nis > gate:
        return -nis
    K = PHt @ S_inv
    for i in range(n):
        for j in range(m):
            dx[i] += K[i, j] * innovation[j]
    # Joseph form: P = (I - K H) P (I - K H)^T + K R K^T
    A = np.eye(n) - K @ H
    P[:, :] = A @ P @ A.T + K @ R @ K.T
    for i in range(n):
        for j in range(i + 1, n):
            s = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = s
            P[j, i] = s
    return nis
