"""Section 5.3 pieces: eq 9, eq 10, the 2-D leg IK against forward kinematics, feet and ankles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.motion.pose import (
    ankle_rotation_xyzw,
    character_pelvis_height_m,
    character_pelvis_horizontal_position_m,
    flat_foot_orientation_in_world_xyzw,
    foot_orientation_in_world_xyzw,
    leg_forward_kinematics,
    pelvis_fraction_between_ankles,
    single_stance_pelvis_horizontal_position_m,
    solve_leg_ik,
)

IDENTITY_XYZW = np.array([0.0, 0.0, 0.0, 1.0])
LEFT = np.array([0.0, 1.0, 0.0])


def test_eq9_pelvis_height_scales_by_leg_length_ratio():
    # h_C = H_C / H_H * h_H = 0.83 / 0.80 * 0.78
    assert character_pelvis_height_m(0.78, 0.83, 0.80) == pytest.approx(0.80925, abs=1e-12)
    with pytest.raises(ValueError):
        character_pelvis_height_m(0.9, 1.62, 0.0)


def test_eq10_hand_computed_fraction_and_position():
    # Operator ankles 0.2 m apart on y, pelvis 0.05 m from the left one: d_l = 0.05,
    # d_r = 0.15 (the 0.3 m forward offset of the pelvis is vertical here, not horizontal).
    fraction = pelvis_fraction_between_ankles(
        np.array([0.0, 0.10, 0.9]), np.array([0.0, 0.15, 0.08]), np.array([0.0, -0.05, 0.08])
    )
    assert fraction == pytest.approx(0.25, abs=1e-12)
    # Character ankles (1, 0.1) and (1.2, -0.1): p = p_al + (p_ar - p_al) * 0.25.
    pelvis_xy = character_pelvis_horizontal_position_m(
        np.array([1.0, 0.1, 0.07]), np.array([1.2, -0.1, 0.07]), fraction
    )
    np.testing.assert_allclose(pelvis_xy, [1.05, 0.05], atol=1e-12)


def test_eq10_symmetric_stance_puts_pelvis_midway_where_the_printed_ratio_would_not():
    pelvis = np.array([0.3, 0.0, 0.9])
    left, right = np.array([0.3, 0.12, 0.08]), np.array([0.3, -0.12, 0.08])
    fraction = pelvis_fraction_between_ankles(pelvis, left, right)
    assert fraction == pytest.approx(0.5)
    printed_ratio = 0.12 / 0.12  # d_l / d_r as printed: the pelvis would sit on the right ankle
    assert printed_ratio == 1.0
    np.testing.assert_allclose(
        character_pelvis_horizontal_position_m([0, 0.1, 0], [0, -0.1, 0], fraction), [0, 0]
    )


def test_eq10_degenerate_feet_together_and_one_foot_under_pelvis():
    pelvis = np.array([0.0, 0.0, 0.9])
    together = np.array([0.0, 0.0, 0.08])
    assert pelvis_fraction_between_ankles(pelvis, together, together) == 0.5
    # Left ankle right under the pelvis: the pelvis goes on the character's left ankle.
    assert pelvis_fraction_between_ankles(pelvis, together, np.array([0.2, -0.2, 0.1])) == 0.0
    assert pelvis_fraction_between_ankles(pelvis, np.array([0.1, 0.2, 0.1]), together) == 1.0
    # Ankles sharing an x coordinate (per-axis ratios would divide by zero): still finite.
    fraction = pelvis_fraction_between_ankles(
        np.array([0.05, 0.0, 0.9]), np.array([0.0, 0.1, 0.08]), np.array([0.0, -0.1, 0.08])
    )
    assert fraction == pytest.approx(0.5)


def test_eq10_fraction_does_not_depend_on_heading():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(3, 3))
    yaw = Rotation.from_euler("z", 1.1)
    assert pelvis_fraction_between_ankles(*points) == pytest.approx(
        pelvis_fraction_between_ankles(*yaw.apply(points))
    )


def test_single_stance_pelvis_keeps_scaled_offset_from_stance_ankle():
    pelvis_xy = single_stance_pelvis_horizontal_position_m(
        np.array([2.0, 1.0, 0.07]), np.array([0.1, 0.3, 0.95]), np.array([0.0, 0.4, 0.08]), 0.9
    )
    np.testing.assert_allclose(pelvis_xy, [2.0 + 0.09, 1.0 - 0.09], atol=1e-12)


def test_ik_hand_computed_bent_leg():
    # L1 = L2 = 0.4, target 0.6 below the hip: cos(interior) = (0.16 + 0.16 - 0.36) / 0.32,
    # cos(thigh angle) = (0.16 + 0.36 - 0.16) / 0.48 = 0.75; N = +Y bends the knee forward (+X).
    solution = solve_leg_ik([0, 0, 1], [0, 0, 0.4], IDENTITY_XYZW, LEFT, 0.4, 0.4)
    assert solution.reached
    assert solution.knee_flexion_rad == pytest.approx(np.pi - np.arccos(-0.125), abs=1e-12)
    np.testing.assert_allclose(
        solution.chain.knee_position_in_world_m, [0.4 * np.sqrt(1 - 0.75**2), 0, 0.7], atol=1e-12
    )
    # The hip pitches the thigh forward: a rotation about +Y by -acos(0.75).
    np.testing.assert_allclose(
        Rotation.from_quat(solution.hip_rotation_in_pelvis_xyzw).as_rotvec(),
        [0, -np.arccos(0.75), 0],
        atol=1e-12,
    )


def test_ik_straight_down_is_the_rest_pose():
    solution = solve_leg_ik([0, 0.1, 0.9], [0, 0.1, 0.1], IDENTITY_XYZW, LEFT, 0.4, 0.4)
    assert solution.reached and solution.knee_flexion_rad == pytest.approx(0.0, abs=1e-7)
    np.testing.assert_allclose(
        Rotation.from_quat(solution.hip_rotation_in_pelvis_xyzw).magnitude(), 0.0, atol=1e-7
    )


@pytest.mark.parametrize("seed", range(5))
def test_ik_round_trip_random_reachable_targets(seed):
    rng = np.random.default_rng(seed)
    for _ in range(200):
        thigh_m, shank_m = rng.uniform(0.2, 0.5, size=2)
        pelvis = Rotation.random(random_state=rng.integers(1 << 31)).as_quat()
        hip = rng.normal(size=3)
        distance_m = rng.uniform(abs(thigh_m - shank_m) + 1e-3, thigh_m + shank_m - 1e-3)
        direction = rng.normal(size=3)
        target = hip + distance_m * direction / np.linalg.norm(direction)
        normal = rng.normal(size=3)  # any N not along the leg: projected by the IK
        solution = solve_leg_ik(hip, target, pelvis, normal, thigh_m, shank_m)
        assert solution.reached
        chain = leg_forward_kinematics(
            hip, pelvis, solution.hip_rotation_in_pelvis_xyzw, solution.knee_flexion_rad,
            thigh_m, shank_m,
        )  # fmt: skip
        np.testing.assert_allclose(chain.ankle_position_in_world_m, target, atol=1e-9)
        knee = chain.knee_position_in_world_m
        used = solution.plane_normal_in_world
        # The knee lies in the plane through the hip with normal N, on the side N selects.
        assert abs(np.dot(knee - hip, used)) < 1e-9
        bend = np.cross(knee - hip, target - knee)
        assert np.dot(bend, normal) > 0
        assert np.dot(used, normal) > 0
        assert 0.0 < solution.knee_flexion_rad < np.pi


def test_ik_unreachable_targets_are_clamped_and_reported():
    far = solve_leg_ik([0, 0, 1], [0.3, 0, -1.0], IDENTITY_XYZW, LEFT, 0.4, 0.35)
    assert not far.reached and far.knee_flexion_rad == pytest.approx(0.0, abs=1e-7)
    direction = np.array([0.3, 0, -2.0]) / np.linalg.norm([0.3, 0, -2.0])
    np.testing.assert_allclose(
        far.chain.ankle_position_in_world_m, np.array([0, 0, 1]) + 0.75 * direction, atol=1e-7
    )
    near = solve_leg_ik([0, 0, 1], [0, 0, 0.99], IDENTITY_XYZW, LEFT, 0.4, 0.35)
    assert not near.reached and near.knee_flexion_rad == pytest.approx(np.pi)
    assert np.linalg.norm(near.chain.ankle_position_in_world_m - [0, 0, 1]) == pytest.approx(0.05)


def test_ik_refuses_normal_along_the_leg():
    with pytest.raises(ValueError, match="parallel"):
        solve_leg_ik([0, 0, 1], [0, 0, 0.4], IDENTITY_XYZW, [0, 0, 1], 0.4, 0.4)


def test_contact_foot_is_level_with_toes_at_knee_forward_plus_twist():
    # A tilted shank whose knee-forward direction has yaw 0.4: the level foot's yaw is 0.4 + T
    # only for a vertical shank, so check the definition: level, and toes along the ground
    # projection of the shank's forward axis turned by T about the shank.
    shank = Rotation.from_euler("zy", [0.4, 0.3])
    twist_rad = 0.25
    foot = Rotation.from_quat(foot_orientation_in_world_xyzw(shank.as_quat(), twist_rad, True))
    np.testing.assert_allclose(foot.apply([0, 0, 1]), [0, 0, 1], atol=1e-12)
    toes = (shank * Rotation.from_rotvec([0, 0, twist_rad])).apply([1, 0, 0])
    toes[2] = 0
    np.testing.assert_allclose(foot.apply([1, 0, 0]), toes / np.linalg.norm(toes), atol=1e-12)
    vertical = Rotation.from_euler("z", 0.4).as_quat()
    level = Rotation.from_quat(foot_orientation_in_world_xyzw(vertical, twist_rad, True))
    assert level.as_euler("zyx")[0] == pytest.approx(0.4 + twist_rad)


def test_ankle_rotation_is_the_quaternion_difference():
    rng = np.random.default_rng(7)
    shank = Rotation.random(random_state=1)
    for twist_rad in rng.uniform(-1, 1, size=5):
        swing_foot = foot_orientation_in_world_xyzw(shank.as_quat(), twist_rad, False)
        ankle = Rotation.from_quat(ankle_rotation_xyzw(shank.as_quat(), swing_foot))
        # A swing foot is the shank twisted by T: the ankle is a pure twist about +Z.
        np.testing.assert_allclose(ankle.as_rotvec(), [0, 0, twist_rad], atol=1e-12)
        level_foot = foot_orientation_in_world_xyzw(shank.as_quat(), twist_rad, True)
        ankle = Rotation.from_quat(ankle_rotation_xyzw(shank.as_quat(), level_foot))
        assert (shank * ankle).approx_equal(Rotation.from_quat(level_foot), atol=1e-12)


def test_a_flat_foot_lies_along_the_horizontal_toes_and_refuses_vertical_ones() -> None:
    foot = Rotation.from_quat(flat_foot_orientation_in_world_xyzw(np.array([0.0, 2.0, -1.0])))
    np.testing.assert_allclose(foot.apply([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(foot.apply([0.0, 0.0, 1.0]), [0.0, 0.0, 1.0], atol=1e-12)
    with pytest.raises(ValueError, match="horizontal"):
        flat_foot_orientation_in_world_xyzw(np.array([0.0, 0.0, 1.0]))


def test_pelvis_height_reaching_ankles_hand_computed():
    """A hip 0.1 m left of the pelvis point and 0.05 m below it, leg 0.8 m, extension 0.9:
    an ankle 0.4 m ahead on the ground (z 0.07) allows the hip at 0.07 + sqrt(0.72^2 - 0.4^2),
    the pelvis 0.05 m higher; an ankle out of reach horizontally bounds nothing."""
    from styleteleop.motion.geometry import LegGeometry
    from styleteleop.motion.pose import pelvis_height_reaching_ankles_m

    leg = LegGeometry((0.0, 0.1, -0.05), 0.4, 0.4, 0.07)
    level = np.array([0.0, 0.0, 0.0, 1.0])
    ankle = np.array([0.4, 0.1, 0.07])
    expected = 0.07 + np.sqrt(0.72**2 - 0.4**2) + 0.05
    assert pelvis_height_reaching_ankles_m(
        np.zeros(2), level, [(leg, ankle)], 0.9
    ) == pytest.approx(expected)
    far = np.array([1.0, 0.1, 0.07])
    assert pelvis_height_reaching_ankles_m(
        np.zeros(2), level, [(leg, ankle), (leg, far)], 0.9
    ) == pytest.approx(expected)
    assert pelvis_height_reaching_ankles_m(np.zeros(2), level, [(leg, far)], 0.9) == np.inf
