"""The controller's rotations in Python-float quaternions equal scipy's formulas they replaced.

The PID error (eq 13), the root orientation error (eq 16), the root torque in the hip frame
(eq 17) and the IPM ankle torque's foot frame (eq 20) were computed with scipy Rotation; they
now use `processing.quaternion`. Each is checked here against the scipy expression on random
rotations, unnormalised inputs (PyBullet's quaternions are unit only to ~1e-7), negative w
and angles under scipy's 1e-3 rad Taylor threshold. As in tests/processing/test_quaternion.py
the tolerance is 1e-14 (bit-identical with scipy 1.17; another scipy may round differently).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.control.crvc import (
    orientation_error_in_world,
    root_torque_as_hip_torque_in_child,
)
from styleteleop.control.pid import DesiredJointPose, spherical_joint_errors_in_child
from styleteleop.processing import quaternion
from styleteleop.sim.character import load_character_model

COUNT = 500


def assert_same(actual, expected) -> None:
    np.testing.assert_allclose(np.asarray(actual), np.asarray(expected), rtol=0, atol=1e-14)


@pytest.fixture(scope="module")
def quaternion_pairs() -> tuple[np.ndarray, np.ndarray]:
    """(COUNT + extras, 4) desired and actual quaternions, the actual ones off unit norm."""
    rng = np.random.default_rng(11)
    desired = Rotation.random(COUNT, random_state=5).as_quat()
    # Small differences (under the Taylor threshold) and large ones.
    small = Rotation.from_rotvec(rng.normal(size=(COUNT // 2, 3)) * 1e-4)
    near = (Rotation.from_quat(desired[: COUNT // 2]) * small).as_quat()
    far = Rotation.random(COUNT - COUNT // 2, random_state=6).as_quat()
    actual = np.vstack([near, far]) * (1.0 + rng.normal(size=(COUNT, 1)) * 1e-7)
    actual[::7] *= -1.0  # negative w: the same rotation
    return desired, actual


def test_pid_errors_equal_scipy_rotvecs(quaternion_pairs):
    model = load_character_model()
    spherical = [j for j in model.actuated_joints if j.dof_count == 3]
    revolute = [j for j in model.actuated_joints if j.dof_count == 1]
    desired, actual = quaternion_pairs
    rng = np.random.default_rng(12)
    for start in range(0, COUNT - len(spherical), len(spherical)):
        rows = slice(start, start + len(spherical))
        angles = rng.uniform(-2.0, 2.0, size=(2, len(revolute)))
        desired_pose = {j.name: q for j, q in zip(spherical, desired[rows], strict=True)}
        desired_pose.update(
            {j.name: np.array([a]) for j, a in zip(revolute, angles[0], strict=True)}
        )
        actual_pose = {j.name: q for j, q in zip(spherical, actual[rows], strict=True)}
        actual_pose.update(
            {j.name: np.array([a]) for j, a in zip(revolute, angles[1], strict=True)}
        )

        errors = DesiredJointPose(desired_pose, model.actuated_joints, model.dof_count).errors(
            actual_pose
        )

        expected = spherical_joint_errors_in_child(desired[rows], actual[rows])
        for joint, rotvec in zip(spherical, expected, strict=True):
            assert_same(errors[joint.dof_start : joint.dof_start + 3], rotvec)
        for joint, want, have in zip(revolute, angles[0], angles[1], strict=True):
            assert errors[joint.dof_start] == want - have


def test_pid_errors_are_zero_for_joints_without_a_target():
    model = load_character_model()
    chest = model.joint("chest")
    pose = DesiredJointPose({"chest": np.array([0.0, 0.0, 0.1, 1.0])}, model.actuated_joints, 28)
    errors = pose.errors({"chest": np.array([0.0, 0.0, 0.0, 1.0])})
    assert errors[chest.dof_start + 2] == pytest.approx(2 * np.arctan(0.1))
    assert np.count_nonzero(errors) == 1


def test_root_orientation_error_equals_scipy(quaternion_pairs):
    for desired, actual in zip(*quaternion_pairs, strict=True):
        expected = (Rotation.from_quat(desired) * Rotation.from_quat(actual).inv()).as_rotvec()
        assert_same(orientation_error_in_world(desired, actual), expected)


def test_rotations_into_a_link_frame_equal_scipy(quaternion_pairs):
    vectors = np.random.default_rng(13).normal(size=(COUNT, 3)) * 100.0
    for orientation, vector in zip(quaternion_pairs[1], vectors, strict=True):
        expected = Rotation.from_quat(orientation).inv().apply(vector)
        assert_same(quaternion.apply_inverse(orientation, vector), expected)
        assert_same(root_torque_as_hip_torque_in_child(vector, orientation), -expected)
