"""3-vectors and 3x3 matrices as tuples, for the hot path's kernels.

A (3,) array in a kernel is an allocation (and its reference counts); a tuple lives in
registers. The navigated loop's IMU truth and INS step were some seventy such arrays a
step. Each operation sums in the order numpy's elementwise form would, so a kernel moved
from arrays to these keeps its bits.
"""

import numpy as np

from uuvtwin.core._jit import jit_inline

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]
"""A 3x3 matrix by rows."""


@jit_inline
def vec(a: np.ndarray, i: int = 0) -> Vec3:
    """a[i:i + 3] as a tuple."""
    return (a[i], a[i + 1], a[i + 2])


@jit_inline
def rows(M: np.ndarray) -> Mat3:
    """A (3, 3) array's rows."""
    return ((M[0, 0], M[0, 1], M[0, 2]), (M[1, 0], M[1, 1], M[1, 2]), (M[2, 0], M[2, 1], M[2, 2]))


@jit_inline
def cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@jit_inline
def plus(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@jit_inline
def minus(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@jit_inline
def times(k: float, a: Vec3) -> Vec3:
    """k a (numpy's ``k * a``)."""
    return (k * a[0], k * a[1], k * a[2])


@jit_inline
def over(a: Vec3, k: float) -> Vec3:
    """a / k (numpy's ``a / k``: a division each, not a product by 1/k)."""
    return (a[0] / k, a[1] / k, a[2] / k)


@jit_inline
def mv(M: Mat3, v: Vec3) -> Vec3:
    """M v, each row summed left to right."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = M
    return (
        m00 * v[0] + m01 * v[1] + m02 * v[2],
        m10 * v[0] + m11 * v[1] + m12 * v[2],
        m20 * v[0] + m21 * v[1] + m22 * v[2],
    )


@jit_inline
def mtv(M: Mat3, v: Vec3) -> Vec3:
    """M^T v."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = M
    return (
        m00 * v[0] + m10 * v[1] + m20 * v[2],
        m01 * v[0] + m11 * v[1] + m21 * v[2],
        m02 * v[0] + m12 * v[1] + m22 * v[2],
    )
