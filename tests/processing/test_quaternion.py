"""processing.quaternion repeats scipy Rotation's arithmetic: every function is checked
against scipy on random rotations, small angles and sign edge cases.

With scipy 1.17 (what it was written against) the results are bit-identical, which is how the
processing stage's speed-up was shown to change nothing; the tests allow 1e-14 so that another
scipy's rounding cannot fail them while the maths is right."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.processing import quaternion

COUNT = 2000


@pytest.fixture(scope="module")
def rotations() -> list[Rotation]:
    # Rotations as scipy stores them (already normalised by its constructor), plus the
    # identity, a half turn (w = 0) and a negative-w quaternion.
    quats = Rotation.random(COUNT, random_state=7).as_quat()
    quats = np.vstack([quats, [[0, 0, 0, 1.0], [0, 1.0, 0, 0], [0.1, 0.2, 0.3, -0.9]]])
    return [Rotation.from_quat(q) for q in quats]


def assert_same(actual, expected) -> None:
    np.testing.assert_allclose(np.asarray(actual), np.asarray(expected), rtol=0, atol=1e-14)


def _bits(rotation: Rotation) -> tuple[float, float, float, float]:
    return tuple(rotation.as_quat().tolist())


def test_compose_inverse_normalized_match_scipy(rotations):
    for p, q in zip(rotations, rotations[1:] + rotations[:1], strict=True):
        assert_same(quaternion.compose(_bits(p), _bits(q)), _bits(p * q))
        assert_same(quaternion.inverse(_bits(p)), _bits(p.inv()))
        scaled = tuple(1.7 * v for v in _bits(p))
        assert_same(quaternion.normalized(scaled), _bits(Rotation.from_quat(scaled)))


def test_rotvec_both_ways_match_scipy(rotations):
    rng = np.random.default_rng(3)
    # Large angles and angles under scipy's 1e-3 rad Taylor threshold.
    vectors = np.vstack(
        [rng.normal(size=(COUNT, 3)), rng.normal(size=(COUNT, 3)) * 1e-4, np.zeros((1, 3))]
    )
    for vector in vectors:
        assert_same(quaternion.from_rotvec(vector), _bits(Rotation.from_rotvec(vector)))
    small = [Rotation.from_rotvec(v) for v in vectors[COUNT:]]
    for rotation in rotations + small:
        expected = rotation.as_rotvec().tolist()
        assert_same(list(quaternion.as_rotvec(_bits(rotation))), expected)
        flipped = tuple(-v for v in _bits(rotation))
        assert_same(list(quaternion.as_rotvec(flipped)), expected)


def test_matrix_apply_match_scipy(rotations):
    vectors = np.random.default_rng(4).normal(size=(len(rotations), 3))
    for rotation, vector in zip(rotations, vectors, strict=True):
        q = _bits(rotation)
        matrix = quaternion.as_matrix(q)
        assert_same(matrix, rotation.as_matrix())
        assert_same(quaternion.apply(q, vector), rotation.apply(vector))
        assert_same(quaternion.from_matrix(matrix), _bits(Rotation.from_matrix(matrix)))
        # The same quaternion, to the bit, from the matrix's columns.
        assert quaternion.from_columns(*matrix.T) == quaternion.from_matrix(matrix)


def test_from_matrix_covers_every_shepperd_branch():
    # The largest of (m00, m11, m22, trace) picks the branch: half turns about x, y, z and
    # the identity take one each.
    for rotvec in ([np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [0, 0, 0]):
        matrix = Rotation.from_rotvec(rotvec).as_matrix()
        assert_same(quaternion.from_matrix(matrix), _bits(Rotation.from_matrix(matrix)))
