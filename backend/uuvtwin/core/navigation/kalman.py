"""The Kalman filter's two moves, for any small measurement: propagate and update.

Written out in loops: the matrices are 15x15 and the measurements one to three rows, where
numpy's BLAS calls cost more than the arithmetic; their scratch is on the stack, where an
allocation would cost as much as a product.
"""

import math

import numpy as np

from uuvtwin.core._jit import jit
from uuvtwin.core.borrowed import stack_array

MAX_STATES = 32
"""The largest state the two moves take: their scratch lives on the stack (no allocation)."""
MAX_MEASUREMENTS = 4
_MATRIX = MAX_STATES * MAX_STATES
_COLUMNS = MAX_STATES * MAX_MEASUREMENTS
_SMALL = MAX_MEASUREMENTS * MAX_MEASUREMENTS


@jit
def propagate(P: np.ndarray, Phi: np.ndarray, Q: np.ndarray, work: np.ndarray) -> None:
    """P <- Phi P Phi^T + Q in place (work: scratch of P's shape).

    The transition of one short step is mostly zeros (the identity and a few blocks, 42 of
    225 entries in the navigation filter's), so both products run over the nonzero entries
    of Phi's rows only, in the order of the dense sums: what is left out are exact zeros
    (times a finite P), so the result has the dense product's bits at a fifth of the work.
    """
    n = P.shape[0]
    if n > MAX_STATES:
        raise ValueError("propagate: more states than kalman.MAX_STATES")
    cols = stack_array(_MATRIX, np.int64)[: n * n].reshape((n, n))  # row i's nonzero columns
    count = stack_array(MAX_STATES, np.int64)
    for i in range(n):
        count[i] = 0
    for i in range(n):
        for k in range(n):
            if Phi[i, k] != 0.0:
                cols[i, count[i]] = k
                count[i] += 1
    for i in range(n):
        for j in range(n):
            work[i, j] = 0.0
        for q in range(count[i]):
            k = cols[i, q]
            a = Phi[i, k]
            for j in range(n):
                work[i, j] += a * P[k, j]
    for i in range(n):
        for j in range(i, n):
            acc = 0.0
            for q in range(count[j]):
                k = cols[j, q]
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

    H (m, n), innovation (m,) = measured - predicted, R (m, m); P symmetric (as both moves
    keep it). Joseph form, so P stays symmetric and positive. Returns the normalised
    innovation squared (NIS); a measurement whose NIS exceeds ``gate`` (chi-square) is an
    outlier and is not fused (returns -NIS), nor one whose S = H P H^T + R round-off left
    without a positive pivot (returns -inf).

    S is factored by Cholesky and solved, not inverted; the Joseph form is taken as
    B = (I - K H) P = P - K (P H^T)^T, then B (I - K H)^T = B - (B H^T) K^T: all in loops
    of n^2 m, where LAPACK's inverse and four 15 x 15 BLAS products cost their dispatch and
    n^3 (and BLAS would not promise the same bits on every CPU).
    """
    m, n = H.shape
    if n > MAX_STATES or m > MAX_MEASUREMENTS:
        raise ValueError("update: more states or measurements than kalman's MAX_*")
    PHt = stack_array(_COLUMNS, np.float64)[: n * m].reshape((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            for k in range(n):
                acc += P[i, k] * H[j, k]
            PHt[i, j] = acc
    L = stack_array(_SMALL, np.float64)[: m * m].reshape((m, m))  # S's lower Cholesky factor
    for i in range(m):
        for j in range(i + 1):
            acc = 0.0
            for k in range(n):
                acc += H[i, k] * PHt[k, j]
            L[i, j] = R[i, j] + acc
    for j in range(m):
        d = L[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return -math.inf
        d = math.sqrt(d)
        L[j, j] = d
        for i in range(j + 1, m):
            acc = L[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / d
    nis = 0.0  # |L^-1 innovation|^2
    z = stack_array(MAX_MEASUREMENTS, np.float64)
    for j in range(m):
        acc = innovation[j]
        for k in range(j):
            acc -= L[j, k] * z[k]
        z[j] = acc / L[j, j]
        nis += z[j] * z[j]
    if nis > gate:
        return -nis
    # K = P H^T S^-1: row i solves S k = (P H^T)[i]
    K = stack_array(_COLUMNS, np.float64)[: n * m].reshape((n, m))
    for i in range(n):
        for j in range(m):
            acc = PHt[i, j]
            for k in range(j):
                acc -= L[j, k] * K[i, k]
            K[i, j] = acc / L[j, j]
        for j in range(m - 1, -1, -1):
            acc = K[i, j]
            for k in range(j + 1, m):
                acc -= L[k, j] * K[i, k]
            K[i, j] = acc / L[j, j]
    for i in range(n):
        for j in range(m):
            dx[i] += K[i, j] * innovation[j]
    B = stack_array(_MATRIX, np.float64)[: n * n].reshape((n, n))
    for i in range(n):
        for k in range(n):
            acc = P[i, k]
            for j in range(m):
                acc -= K[i, j] * PHt[k, j]
            B[i, k] = acc
    BHt = stack_array(_COLUMNS, np.float64)[: n * m].reshape((n, m))
    KR = stack_array(_COLUMNS, np.float64)[: n * m].reshape((n, m))
    for i in range(n):
        for j in range(m):
            acc = 0.0
            rk = 0.0
            for k in range(n):
                acc += B[i, k] * H[j, k]
            for k in range(m):
                rk += K[i, k] * R[k, j]
            BHt[i, j] = acc
            KR[i, j] = rk
    # P = B (I - K H)^T + K R K^T, its upper triangle mirrored: symmetric to the bit
    for i in range(n):
        for k in range(i, n):
            acc = B[i, k]
            for j in range(m):
                acc += KR[i, j] * K[k, j] - BHt[i, j] * K[k, j]
            P[i, k] = acc
            P[k, i] = acc
    return nis
