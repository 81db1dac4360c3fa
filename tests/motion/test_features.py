"""Section 5.2: style features against a synthetic operator built with known N, T, P and H."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.joints import JOINT_COUNT, Joint
from styleteleop.motion.features import (
    ankle_twist_rad,
    character_joint_positions_in_world_m,
    character_style_features,
    extract_style_features,
    heading_rad,
    leg_plane_normal_in_world,
)
from styleteleop.motion.geometry import Side

UP = np.array([0.0, 0.0, 1.0])


def synthetic_operator(
    heading: float, twist_left: float, twist_right: float, knee_bend_rad: float = 0.5
) -> np.ndarray:
    """(32, 3) positions of a body facing `heading`, knees bent forward by `knee_bend_rad`,
    toes turned by the given twists about each shank (only the leg joints and pelvis set)."""
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left = np.cross(UP, forward)
    positions = np.full((JOINT_COUNT, 3), np.nan)
    pelvis = np.array([0.4, -0.2, 0.9])
    positions[Joint.PELVIS] = pelvis
    legs = (
        (Joint.HIP_LEFT, Joint.KNEE_LEFT, Joint.ANKLE_LEFT, Joint.FOOT_LEFT, 1.0, twist_left),
        (Joint.HIP_RIGHT, Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT, Joint.FOOT_RIGHT, -1.0, twist_right),
    )
    for hip, knee, ankle, foot, side, twist in legs:
        half = knee_bend_rad / 2
        positions[hip] = pelvis + 0.1 * side * left
        positions[knee] = positions[hip] + 0.42 * (-np.cos(half) * UP + np.sin(half) * forward)
        shank = -np.cos(half) * UP - np.sin(half) * forward
        positions[ankle] = positions[knee] + 0.40 * shank
        knee_forward = np.cross(shank, left)  # shank x N, N = left for a forward knee
        # The toes also point partly along the shank: the twist must ignore that part.
        toes = np.cos(twist) * knee_forward + np.sin(twist) * left - 0.3 * shank
        positions[foot] = positions[ankle] + 0.15 * toes
    return positions


def test_features_recover_the_built_twists_normals_heading_and_com_vectors():
    heading, twist_left, twist_right = 0.7, 0.3, -0.2
    positions = synthetic_operator(heading, twist_left, twist_right)
    com = np.array([0.45, -0.18, 0.85])
    features = extract_style_features(positions, com)
    left = np.array([-np.sin(heading), np.cos(heading), 0.0])
    assert features.heading_rad == pytest.approx(heading, abs=1e-12)
    np.testing.assert_allclose(features.leg_plane_normal_left, left, atol=1e-12)
    np.testing.assert_allclose(features.leg_plane_normal_right, left, atol=1e-12)
    assert features.ankle_twist_left_rad == pytest.approx(twist_left, abs=1e-12)
    assert features.ankle_twist_right_rad == pytest.approx(twist_right, abs=1e-12)
    np.testing.assert_allclose(features.com_to_left_ankle_m, positions[Joint.ANKLE_LEFT] - com)
    np.testing.assert_allclose(features.com_to_right_ankle_m, positions[Joint.ANKLE_RIGHT] - com)
    assert not features.leg_plane_normal_left.flags.writeable


def test_heading_wraps_to_minus_pi_pi():
    assert heading_rad(synthetic_operator(3.0, 0, 0)) == pytest.approx(3.0)
    assert heading_rad(synthetic_operator(-2.5, 0, 0)) == pytest.approx(-2.5)


def test_normal_points_left_for_a_forward_knee_and_right_for_a_hyperextended_one():
    hip, ankle, pelvis_left = np.array([0, 0, 1.0]), np.array([0, 0, 0.2]), [0, 1.0, 0]
    forward_knee = leg_plane_normal_in_world(hip, [0.1, 0, 0.6], ankle, pelvis_left)
    backward_knee = leg_plane_normal_in_world(hip, [-0.1, 0, 0.6], ankle, pelvis_left)
    np.testing.assert_allclose(forward_knee, [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(backward_knee, [0, -1, 0], atol=1e-12)


def test_normal_is_pulled_toward_the_pelvis_left_axis_by_the_squared_sines():
    # thigh (0.1, 0, -0.4), shank (-0.1, 0, -0.4): thigh x shank = (0, 0.08, 0), |.|^2 = 0.17
    # each, sin = 0.08 / 0.17; the pull s0^2 along L = +x.
    hip, knee, ankle = np.array([0, 0, 1.0]), np.array([0.1, 0, 0.6]), np.array([0, 0, 0.2])
    sine = 0.08 / 0.17
    expected_angle_from_plane = np.arctan2(0.15**2, sine**2)
    normal = leg_plane_normal_in_world(hip, knee, ankle, [2.0, 0, 0], pull_sine=0.15)
    assert np.linalg.norm(normal) == pytest.approx(1.0)
    assert normal[2] == pytest.approx(0.0, abs=1e-12)
    assert np.arctan2(normal[0], normal[1]) == pytest.approx(expected_angle_from_plane, abs=1e-12)
    # At sin = s0 the plane and the pelvis axis weigh the same: N halfway (45 deg).
    at_s0 = leg_plane_normal_in_world(hip, knee, ankle, [1.0, 0, 0], pull_sine=sine)
    np.testing.assert_allclose(at_s0, [np.sqrt(0.5), np.sqrt(0.5), 0], atol=1e-12)


def test_straight_leg_takes_the_pelvis_axis_and_sensor_noise_barely_turns_it():
    positions = synthetic_operator(0.0, 0.0, 0.0, knee_bend_rad=0.0)
    features = extract_style_features(positions, np.zeros(3))
    np.testing.assert_allclose(features.leg_plane_normal_left, [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(features.leg_plane_normal_right, [0, 1, 0], atol=1e-12)
    # The knee 1.5 cm sideways on a straight leg (sin 0.074, the p90 of a noisy standing
    # operator's): thigh x shank alone points forward (90 deg off); the pulled N stays within
    # atan(0.074^2 / 0.15^2) = 13.6 deg of the pelvis axis.
    hip, ankle = np.array([0, 0.1, 0.9]), np.array([0, 0.1, 0.08])
    knee = np.array([0, 0.1 + 0.015, 0.48])
    raw = np.cross(knee - hip, ankle - knee)
    assert abs(raw[1]) < 1e-12  # the leg's own plane normal is horizontal and forward
    normal = leg_plane_normal_in_world(hip, knee, ankle, [0, 1.0, 0])
    assert np.degrees(np.arccos(normal[1])) < 14.0


def test_twist_of_a_foot_along_the_shank_is_refused():
    with pytest.raises(ValueError, match="parallel"):
        ankle_twist_rad(np.array([0, 0, 0.5]), np.zeros(3), np.array([0, 0, -0.1]), [0, 1, 0])


def test_untracked_leg_joint_is_named():
    positions = synthetic_operator(0.0, 0.0, 0.0)
    positions[Joint.KNEE_RIGHT] = np.nan
    with pytest.raises(ValueError, match="KNEE_RIGHT"):
        extract_style_features(positions, np.zeros(3))


def character_legs(yaw_rad: float) -> dict[Side, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Hand-built character legs, then turned by ``yaw_rad`` about world z: hips at y = +-0.1,
    z 0.9; knees 0.1 m forward at z 0.5 (thigh (0.1, 0, -0.4)); shanks vertical to z 0.1."""
    turn = Rotation.from_euler("z", yaw_rad)
    legs = {}
    for side, y in ((Side.LEFT, 0.1), (Side.RIGHT, -0.1)):
        points = np.array([[0.0, y, 0.9], [0.1, y, 0.5], [0.1, y, 0.1]])
        legs[side] = tuple(turn.apply(points))
    return legs


@pytest.mark.parametrize("yaw_deg", [0.0, 35.0, -150.0])
def test_character_features_of_a_hand_built_pose(yaw_deg: float) -> None:
    """By hand at yaw 0: thigh x shank = (0.1, 0, -0.4) x (0, 0, -0.4) = (0, 0.04, 0), so
    N = +y on both legs (the pull toward L = +y only lengthens it); the shank is vertical and
    the knee's forward axis (shank x N) is +x, so toes at yaw +20 deg (left) and -10 deg give
    T_l = +20 deg, T_r = -10 deg; P = ankle - COM; H = 0 (forward = L x up = +x). Turning
    the whole pose by a yaw turns N and P with it and adds the yaw to H only."""
    yaw = np.radians(yaw_deg)
    turn = Rotation.from_euler("z", yaw)
    toes = {
        Side.LEFT: turn.apply([np.cos(np.radians(20)), np.sin(np.radians(20)), 0.0]),
        Side.RIGHT: turn.apply([np.cos(np.radians(-10)), np.sin(np.radians(-10)), 0.0]),
    }
    com = turn.apply([0.03, 0.0, 0.8])
    legs = character_legs(yaw)
    features = character_style_features(legs, toes, com)
    left_axis = turn.apply([0.0, 1.0, 0.0])
    np.testing.assert_allclose(features.leg_plane_normal_left, left_axis, atol=1e-12)
    np.testing.assert_allclose(features.leg_plane_normal_right, left_axis, atol=1e-12)
    assert features.ankle_twist_left_rad == pytest.approx(np.radians(20))
    assert features.ankle_twist_right_rad == pytest.approx(np.radians(-10))
    np.testing.assert_allclose(features.com_to_left_ankle_m, legs[Side.LEFT][2] - com, atol=1e-12)
    np.testing.assert_allclose(features.com_to_right_ankle_m, legs[Side.RIGHT][2] - com, atol=1e-12)
    assert features.heading_rad == pytest.approx(yaw)


def test_character_joints_fill_only_the_leg_joints_and_the_foot_direction() -> None:
    legs = character_legs(0.0)
    toes = {Side.LEFT: np.array([2.0, 0.0, 0.0]), Side.RIGHT: np.array([0.0, -0.5, 0.0])}
    positions = character_joint_positions_in_world_m(legs, toes)
    np.testing.assert_allclose(positions[Joint.KNEE_LEFT], [0.1, 0.1, 0.5])
    np.testing.assert_allclose(positions[Joint.FOOT_LEFT], [1.1, 0.1, 0.1])  # a unit step
    np.testing.assert_allclose(positions[Joint.FOOT_RIGHT], [0.1, -1.1, 0.1])
    filled = {Joint.HIP_LEFT, Joint.KNEE_LEFT, Joint.ANKLE_LEFT, Joint.FOOT_LEFT}
    filled |= {Joint.HIP_RIGHT, Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT, Joint.FOOT_RIGHT}
    others = [joint for joint in Joint if joint not in filled]
    assert np.isnan(positions[others]).all()


def test_character_foot_along_its_shank_is_refused() -> None:
    legs = character_legs(0.0)
    toes = {Side.LEFT: np.array([0.0, 0.0, -1.0]), Side.RIGHT: np.array([1.0, 0.0, 0.0])}
    with pytest.raises(ValueError, match="foot direction"):
        character_style_features(legs, toes, np.array([0.0, 0.0, 0.8]))
