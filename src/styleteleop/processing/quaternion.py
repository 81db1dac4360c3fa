"""Unit quaternions ``[x, y, z, w]`` for the processing stage's hot paths, bit-identical to
`scipy.spatial.transform.Rotation`.

Why not `Rotation` itself: each call constructs an object and validates its input, which
costs 10-40 us per call whatever the number of rotations (measured: one composition 12.9 us
in scipy, 0.4 us as Python floats; 13 at once 16.8 us). The joint map composes single
rotations along a chain that is sequential (a child needs its parent's world rotation). The
filters and interpolators hold 9-13 rotations, too few for array arithmetic to pay: one
composition of 13 rows as NumPy column operations took 16-25 us (about 28 ufunc calls of
~0.7 us each), the same as scipy's batched call, against ~5 us for a loop over the rows in
Python floats; so they loop over the rows with these functions.

Every function repeats the arithmetic of scipy 1.17's Cython backend (``_rotation_cy.pyx``)
operation for operation, including the renormalisation scipy does on every construction
(``Rotation(q)``, ``p * q``), so results are the same to the bit; `tests/processing/
test_quaternion.py` checks that against scipy. Transcendental functions are the C library's
(`math`), as in scipy's Cython code (NumPy's own ``arctan2`` differs from it in the last bit).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Quaternion = tuple[float, float, float, float]
IDENTITY: Quaternion = (0.0, 0.0, 0.0, 1.0)
# Below this angle [rad] scipy switches sin(a/2)/a and a/sin(a/2) to their Taylor series.
_SMALL_ANGLE_RAD = 1e-3


def normalized(q: Quaternion) -> Quaternion:
    """``q / |q|``, as `Rotation.from_quat` normalises (``|q|^2 = (x^2 + y^2 + z^2) + w^2``)."""
    x, y, z, w = q
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    return (x / norm, y / norm, z / norm, w / norm)


def compose(p: Quaternion, q: Quaternion) -> Quaternion:
    """The rotation ``p q`` (apply q, then p), normalised: scipy's ``p * q``."""
    px, py, pz, pw = p
    qx, qy, qz, qw = q
    return normalized(
        (
            pw * qx + qw * px + (py * qz - pz * qy),
            pw * qy + qw * py + (pz * qx - px * qz),
            pw * qz + qw * pz + (px * qy - py * qx),
            pw * qw - px * qx - py * qy - pz * qz,
        )
    )


def inverse(q: Quaternion) -> Quaternion:
    """The inverse rotation (conjugate): scipy's ``inv()``."""
    return (-q[0], -q[1], -q[2], q[3])


def from_rotvec(rotvec: np.ndarray | Sequence[float]) -> Quaternion:
    """The rotation by ``|rotvec|`` [rad] about ``rotvec``: scipy's ``from_rotvec``."""
    # A list or tuple (the hot callers' rows of Python floats) is unpacked as it is; an
    # array (or NumPy scalars) is converted, as float() does it exactly.
    x, y, z = rotvec if type(rotvec) in (list, tuple) else (float(v) for v in rotvec)
    x, y, z = float(x), float(y), float(z)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle <= _SMALL_ANGLE_RAD:
        angle2 = angle * angle
        scale = 0.5 - angle2 / 48 + angle2 * angle2 / 3840
    else:
        scale = math.sin(angle / 2) / angle
    return (scale * x, scale * y, scale * z, math.cos(angle / 2))


def as_rotvec(q: Quaternion) -> tuple[float, float, float]:
    """The rotation vector [rad] of a unit quaternion, angle in [0, pi]: scipy's
    ``as_rotvec`` (q first made canonical: w > 0, ties broken on x, then y, then z)."""
    x, y, z, w = q
    if w < 0 or (w == 0 and (x < 0 or (x == 0 and (y < 0 or (y == 0 and z < 0))))):
        x, y, z, w = -x, -y, -z, -w
    angle = 2 * math.atan2(math.sqrt(x * x + y * y + z * z), w)
    if angle <= _SMALL_ANGLE_RAD:
        angle2 = angle * angle
        scale = 2 + angle2 / 12 + 7 * angle2 * angle2 / 2880
    else:
        scale = angle / math.sin(angle / 2)
    return (scale * x, scale * y, scale * z)


def as_matrix(q: Quaternion) -> np.ndarray:
    """The (3, 3) rotation matrix of a unit quaternion: scipy's ``as_matrix``."""
    x, y, z, w = q
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array(
        [
            [x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
            [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
            [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2],
        ]
    )


def apply(q: Quaternion, vector: np.ndarray) -> np.ndarray:
    """The (3,) vector rotated by q: scipy's ``apply`` (its matrix times the vector, by the
    same `np.matmul`, so the same BLAS rounding)."""
    return np.matmul(as_matrix(q), vector)


def from_matrix(matrix: np.ndarray) -> Quaternion:
    """The quaternion of a proper orthonormal (3, 3) matrix (Shepperd's method, largest of the
    four candidate components first): scipy's ``from_matrix`` for a matrix that passes its
    orthogonality check (Gram matrix within 1e-12 of identity), which callers guarantee by
    building the matrix from orthonormal columns."""
    return _from_matrix_rows(matrix.tolist())


def from_columns(x_axis: np.ndarray, y_axis: np.ndarray, z_axis: np.ndarray) -> Quaternion:
    """`from_matrix` of the matrix whose columns are these (3,) axes, without building it
    (np.column_stack alone costs ~4 us)."""
    rows = tuple(zip(x_axis.tolist(), y_axis.tolist(), z_axis.tolist(), strict=True))
    return _from_matrix_rows(rows)


def _from_matrix_rows(m: Sequence[Sequence[float]]) -> Quaternion:
    trace = m[0][0] + m[1][1] + m[2][2]
    decision = (m[0][0], m[1][1], m[2][2], trace)
    choice = 0
    for index in (1, 2, 3):
        if decision[index] > decision[choice]:
            choice = index
    q = [0.0, 0.0, 0.0, 0.0]
    if choice != 3:
        i = choice
        j = (i + 1) % 3
        k = (j + 1) % 3
        q[i] = 1 - trace + 2 * m[i][i]
        q[j] = m[j][i] + m[i][j]
        q[k] = m[k][i] + m[i][k]
        q[3] = m[k][j] - m[j][k]
    else:
        q[0] = m[2][1] - m[1][2]
        q[1] = m[0][2] - m[2][0]
        q[2] = m[1][0] - m[0][1]
        q[3] = 1 + trace
    return normalized((q[0], q[1], q[2], q[3]))


def apply_inverse(q_xyzw: np.ndarray | Sequence[float], vector: np.ndarray) -> np.ndarray:
    """The (3,) vector rotated by the inverse of q (any norm): scipy's
    ``Rotation.from_quat(q).inv().apply(vector)``, which normalises q first."""
    return apply(inverse(normalized(floats(q_xyzw))), vector)


def floats(values: np.ndarray | Sequence[float]) -> tuple[float, ...]:
    """The components of a quaternion (or any flat array) as a tuple of Python floats."""
    return tuple(np.asarray(values, dtype=float).ravel().tolist())


def vector_norm(vector: np.ndarray) -> float:
    """|v| of a flat vector (a 3-vector, a torque term over the DoFs) as ``np.linalg.norm``
    computes it (sqrt of the dot), without its per-call overhead."""
    return math.sqrt(vector.dot(vector))


def unit_vector(vector: np.ndarray) -> np.ndarray:
    return vector / vector_norm(vector)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors, ``np.cross``'s formula without its axis handling."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
