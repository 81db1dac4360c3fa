"""Unit quaternions ``[x, y, z, w]`` for the processing stage's hot paths, bit-identical to
`scipy.spatial.transform.Rotation`.

Why not `Rotation` itself: each call constructs an object and validates its input, which
costs 10-40 us per call whatever the number of rotations (measured: one composition 12.9 us
in scipy, 0.4 us as Python floats; 13 at once 16.8 us). The joint map composes single
rotations along a chain that is sequential (a child needs its parent's world rotation), so
it uses the scalar functions (tuples of Python floats); the filters and interpolators act on
all joints at once with the row functions ((N, 4) arrays, one array operation per term).

Every function repeats the arithmetic of scipy 1.17's Cython backend (``_rotation_cy.pyx``)
operation for operation, including the renormalisation scipy does on every construction
(``Rotation(q)``, ``p * q``), so results are the same to the bit; `tests/processing/
test_quaternion.py` checks that against scipy. Transcendental functions are the C library's
(`math`), as in scipy's Cython code; NumPy's own ``arctan2`` differs from it in the last bit.
"""

from __future__ import annotations

import math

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


def from_rotvec(rotvec: np.ndarray) -> Quaternion:
    """The rotation by ``|rotvec|`` [rad] about ``rotvec``: scipy's ``from_rotvec``."""
    x, y, z = (float(v) for v in rotvec)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle <= _SMALL_ANGLE_RAD:
        angle2 = angle * angle
        scale = 0.5 - angle2 / 48 + angle2 * angle2 / 3840
    else:
        scale = math.sin(angle / 2) / angle
    return (scale * x, scale * y, scale * z, math.cos(angle / 2))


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
    m = matrix.tolist()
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


# (N, 4) rows: one array operation per term for all rows.


def _elementwise(function, *arrays: np.ndarray) -> np.ndarray:
    """A C-library `math` function element by element (bit-identical to scipy's Cython)."""
    return np.fromiter(map(function, *(a.tolist() for a in arrays)), np.float64, len(arrays[0]))


def normalized_rows(q: np.ndarray) -> np.ndarray:
    """(N, 4) rows divided by their norms: `normalized` on every row."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    norm = np.sqrt(x * x + y * y + z * z + w * w)
    return q / norm[:, None]


def compose_rows(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Row by row ``p q``, normalised: `compose` on (N, 4) arrays."""
    px, py, pz, pw = p[:, 0], p[:, 1], p[:, 2], p[:, 3]
    qx, qy, qz, qw = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    product = np.stack(
        [
            pw * qx + qw * px + (py * qz - pz * qy),
            pw * qy + qw * py + (pz * qx - px * qz),
            pw * qz + qw * pz + (px * qy - py * qx),
            pw * qw - px * qx - py * qy - pz * qz,
        ],
        axis=1,
    )
    return normalized_rows(product)


def inverse_rows(q: np.ndarray) -> np.ndarray:
    """`inverse` on (N, 4) rows."""
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def from_rotvec_rows(rotvec: np.ndarray) -> np.ndarray:
    """`from_rotvec` on (N, 3) rotation vectors [rad]; returns (N, 4)."""
    x, y, z = rotvec[:, 0], rotvec[:, 1], rotvec[:, 2]
    angle = np.sqrt(x * x + y * y + z * z)
    angle2 = angle * angle
    small = angle <= _SMALL_ANGLE_RAD
    with np.errstate(divide="ignore", invalid="ignore"):
        large_scale = _elementwise(math.sin, angle / 2) / angle
    scale = np.where(small, 0.5 - angle2 / 48 + angle2 * angle2 / 3840, large_scale)
    return np.stack(
        [scale * x, scale * y, scale * z, _elementwise(math.cos, angle / 2)], axis=1
    )


def as_rotvec_rows(q: np.ndarray) -> np.ndarray:
    """(N, 3) rotation vectors [rad] of (N, 4) unit rows, angle in [0, pi]: scipy's
    ``as_rotvec`` (the row first made canonical: w > 0, ties broken on x, then y, then z)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    flip = (w < 0) | ((w == 0) & ((x < 0) | ((x == 0) & ((y < 0) | ((y == 0) & (z < 0))))))
    q = np.where(flip[:, None], -q, q)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    angle = 2 * _elementwise(math.atan2, np.sqrt(x * x + y * y + z * z), w)
    angle2 = angle * angle
    small = angle <= _SMALL_ANGLE_RAD
    with np.errstate(divide="ignore", invalid="ignore"):
        large_scale = angle / _elementwise(math.sin, angle / 2)
    scale = np.where(small, 2 + angle2 / 12 + 7 * angle2 * angle2 / 2880, large_scale)
    return q[:, :3] * scale[:, None]
