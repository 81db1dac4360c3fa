"""Section 5.3 assembled: the optimised pose reaches the character's feet and keeps F."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.joints import JOINT_COUNT, Joint
from styleteleop.motion.balance import root_orientation_from_heading_xyzw
from styleteleop.motion.features import extract_style_features
from styleteleop.motion.geometry import LegGeometry, LowerBodyGeometry, Side
from styleteleop.motion.lower_body import optimise_lower_body_pose
from styleteleop.motion.pose import hip_position_in_world_m, leg_forward_kinematics
from styleteleop.motion.stance import StanceState

# Test geometry (not the real character's): 0.38 m thigh, 0.37 m shank, hips 5 cm below the
# pelvis point, ankles 7 cm above the sole.
CHARACTER = LowerBodyGeometry(
    left=LegGeometry((0.0, 0.085, -0.05), 0.38, 0.37, 0.07),
    right=LegGeometry((0.0, -0.085, -0.05), 0.38, 0.37, 0.07),
)
# The operator of `operator_positions`: thigh and shank both run 0.41 m down, 0.06 m forward
# and 0.025 m out to the knee; knees bent, so the hip line is lower than the legs are long.
OPERATOR_LEG_LENGTH_M = 2.0 * float(np.sqrt(0.41**2 + 0.06**2 + 0.025**2))
LEG_SCALE = 0.75 / OPERATOR_LEG_LENGTH_M  # H_C / H_H of eq 9: the leg lengths


def operator_positions(left_ankle_raise_m: float = 0.0, twist_rad: float = 0.2) -> np.ndarray:
    """An operator facing +X, knees bent forward, feet 0.3 m apart, toes out by `twist_rad`."""
    positions = np.full((JOINT_COUNT, 3), np.nan)
    positions[Joint.PELVIS] = [0.0, 0.02, 0.92]
    for hip, knee, ankle, foot, side in (
        (Joint.HIP_LEFT, Joint.KNEE_LEFT, Joint.ANKLE_LEFT, Joint.FOOT_LEFT, 1.0),
        (Joint.HIP_RIGHT, Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT, Joint.FOOT_RIGHT, -1.0),
    ):
        raise_m = left_ankle_raise_m if side > 0 else 0.0
        positions[hip] = [0.0, 0.02 + 0.1 * side, 0.9]
        positions[ankle] = [0.0, 0.02 + 0.15 * side, 0.08 + raise_m]
        positions[knee] = (positions[hip] + positions[ankle]) / 2 + [0.06, 0.0, 0.0]
        positions[foot] = positions[ankle] + 0.15 * np.array(
            [np.cos(twist_rad), side * np.sin(twist_rad), -0.3]
        )
    return positions


def optimise(stance, operator, character_ankles):
    features = extract_style_features(operator, operator[Joint.PELVIS] - [0, 0, 0.05])
    root = root_orientation_from_heading_xyzw(features.heading_rad)
    pose = optimise_lower_body_pose(
        stance, operator, features, OPERATOR_LEG_LENGTH_M, CHARACTER, character_ankles, 0.0, root
    )
    return pose, features


def leg_chain(pose, side):
    leg = CHARACTER.leg(side)
    target = pose.leg(side)
    hip = hip_position_in_world_m(
        pose.pelvis_position_in_world_m, pose.pelvis_orientation_in_world_xyzw, leg
    )
    return leg_forward_kinematics(
        hip, pose.pelvis_orientation_in_world_xyzw, target.hip_rotation_in_pelvis_xyzw,
        target.knee_flexion_rad, leg.thigh_length_m, leg.shank_length_m,
    )  # fmt: skip


def test_double_stance_keeps_the_character_feet_and_lays_them_flat():
    ankles = {Side.LEFT: np.array([1.0, 0.6, 0.07]), Side.RIGHT: np.array([1.1, 0.4, 0.07])}
    pose, features = optimise(StanceState.DOUBLE_STANCE, operator_positions(), ankles)
    # Eq 9 on the IPMs: the operator's hip line is 0.9 - 0.08 m over their ankles; scaled, over
    # the character's ankles (0.07 m), plus the 0.05 m from the hip line up to the pelvis point.
    # Eq 10: the operator's pelvis is midway, so is the character's.
    expected_z = 0.07 + LEG_SCALE * (0.9 - 0.08) + 0.05
    np.testing.assert_allclose(pose.pelvis_position_in_world_m, [1.05, 0.5, expected_z])
    for side in Side:
        chain = leg_chain(pose, side)
        assert pose.leg(side).reached
        np.testing.assert_allclose(chain.ankle_position_in_world_m, ankles[side], atol=1e-9)
        foot = Rotation.from_quat(chain.shank_orientation_in_world_xyzw) * Rotation.from_quat(
            pose.leg(side).ankle_rotation_xyzw
        )
        np.testing.assert_allclose(foot.apply([0, 0, 1]), [0, 0, 1], atol=1e-12)
        # Knees bend forward: the character's knee is ahead of its hip-ankle line.
        hip = hip_position_in_world_m(
            pose.pelvis_position_in_world_m,
            pose.pelvis_orientation_in_world_xyzw,
            CHARACTER.leg(side),
        )
        knee_offset = chain.knee_position_in_world_m - (hip + ankles[side]) / 2
        assert knee_offset[0] > 0.01
    # The operator's toes turn out: the character's left toes point left of its heading.
    left_foot = Rotation.from_quat(leg_chain(pose, Side.LEFT).shank_orientation_in_world_xyzw)
    left_toes = (left_foot * Rotation.from_quat(pose.left.ankle_rotation_xyzw)).apply([1, 0, 0])
    assert np.arctan2(left_toes[1], left_toes[0]) > features.heading_rad


def test_single_stance_swing_ankle_follows_the_operator_scaled():
    ankles = {Side.LEFT: np.array([0.0, 0.15, 0.2]), Side.RIGHT: np.array([0.0, -0.13, 0.07])}
    operator = operator_positions(left_ankle_raise_m=0.12)
    pose, features = optimise(StanceState.RIGHT_STANCE, operator, ankles)
    scale = LEG_SCALE
    # The stance IPM: the operator's pelvis sits 0.15 m left of its right ankle; its hip line
    # 0.9 - 0.08 m over it, on the character's right ankle (the stance one) at 0.07 m.
    assert pose.pelvis_position_in_world_m[2] == pytest.approx(0.07 + scale * 0.82 + 0.05)
    np.testing.assert_allclose(pose.pelvis_position_in_world_m[:2], [0.0, -0.13 + scale * 0.15])
    expected_swing = pose.pelvis_position_in_world_m + scale * (
        operator[Joint.ANKLE_LEFT] - operator[Joint.PELVIS]
    )
    np.testing.assert_allclose(pose.left.ankle_target_in_world_m, expected_swing)
    np.testing.assert_allclose(pose.right.ankle_target_in_world_m, ankles[Side.RIGHT])
    # The swing foot is not levelled: its ankle is the pure twist T about the shank.
    np.testing.assert_allclose(
        Rotation.from_quat(pose.left.ankle_rotation_xyzw).as_rotvec(),
        [0, 0, features.ankle_twist_left_rad],
        atol=1e-12,
    )
    assert features.ankle_twist_left_rad == pytest.approx(0.2, abs=0.05)


def test_a_hovering_foot_in_contact_is_brought_down_to_the_ground():
    """DS with the character's left ankle 4 cm up: the IK targets it at the flat-foot height
    (its x, y kept), and eq 9 stands on the ground, not on the hovering ankle."""
    ankles = {Side.LEFT: np.array([1.0, 0.6, 0.11]), Side.RIGHT: np.array([1.1, 0.4, 0.07])}
    pose, _ = optimise(StanceState.DOUBLE_STANCE, operator_positions(), ankles)
    np.testing.assert_allclose(pose.left.ankle_target_in_world_m, [1.0, 0.6, 0.07])
    assert pose.pelvis_position_in_world_m[2] == pytest.approx(
        0.07 + LEG_SCALE * (0.9 - 0.08) + 0.05
    )
    np.testing.assert_allclose(
        leg_chain(pose, Side.LEFT).ankle_position_in_world_m, [1.0, 0.6, 0.07], atol=1e-9
    )


def test_a_squat_deeper_than_the_limit_is_held_at_the_lowest_pelvis():
    operator = operator_positions()
    operator[[Joint.PELVIS, Joint.HIP_LEFT, Joint.HIP_RIGHT], 2] -= 0.45  # a deep squat
    ankles = {Side.LEFT: np.array([0.0, 0.1, 0.07]), Side.RIGHT: np.array([0.0, -0.1, 0.07])}
    features = extract_style_features(operator, operator[Joint.PELVIS])
    root = root_orientation_from_heading_xyzw(features.heading_rad)
    args = (StanceState.DOUBLE_STANCE, operator, features, OPERATOR_LEG_LENGTH_M, CHARACTER)
    free = optimise_lower_body_pose(*args, ankles, 0.0, root)
    held = optimise_lower_body_pose(*args, ankles, 0.0, root, min_pelvis_height_m=0.6)
    assert free.pelvis_position_in_world_m[2] == pytest.approx(
        0.07 + LEG_SCALE * (0.45 - 0.08) + 0.05
    )
    assert held.pelvis_position_in_world_m[2] == pytest.approx(0.6)
    assert held.left.knee_flexion_rad < free.left.knee_flexion_rad


def test_a_planted_foot_keeps_its_toes_whatever_the_operator_twist():
    """In contact with planted toes, the foot (shank * ankle rotation) lies flat along them
    for any T; without them it follows T (the toes-out operator turns the left toes left)."""
    ankles = {Side.LEFT: np.array([0.0, 0.1, 0.07]), Side.RIGHT: np.array([0.0, -0.1, 0.07])}
    planted = {Side.LEFT: np.array([1.0, 0.1, 0.3]), Side.RIGHT: np.array([1.0, -0.2, 0.0])}

    def left_toes(twist_rad, planted_toes):
        operator = operator_positions(twist_rad=twist_rad)
        features = extract_style_features(operator, operator[Joint.PELVIS] - [0, 0, 0.05])
        root = root_orientation_from_heading_xyzw(features.heading_rad)
        pose = optimise_lower_body_pose(
            StanceState.DOUBLE_STANCE, operator, features, OPERATOR_LEG_LENGTH_M, CHARACTER,
            ankles, 0.0, root, planted_toes_in_world=planted_toes,
        )  # fmt: skip
        shank = Rotation.from_quat(leg_chain(pose, Side.LEFT).shank_orientation_in_world_xyzw)
        foot = shank * Rotation.from_quat(pose.left.ankle_rotation_xyzw)
        np.testing.assert_allclose(foot.apply([0.0, 0.0, 1.0]), [0.0, 0.0, 1.0], atol=1e-9)
        return foot.apply([1.0, 0.0, 0.0])

    along = np.array([1.0, 0.1, 0.0]) / np.linalg.norm([1.0, 0.1])
    for twist_rad in (0.0, 0.4):
        np.testing.assert_allclose(left_toes(twist_rad, planted), along, atol=1e-9)
    assert left_toes(0.4, None)[1] > left_toes(0.0, None)[1] + 0.2


def test_double_stance_pelvis_stands_on_the_operators_lowest_ankle():
    """The character still in DS while the operator lifts the left ankle 12 cm (a weight
    shift): eq 9 measures the operator's hip line over the right (lowest) ankle, so the
    pelvis does not sink by half the lift as the mean of the two ankles would make it."""
    ankles = {Side.LEFT: np.array([0.0, 0.15, 0.07]), Side.RIGHT: np.array([0.0, -0.15, 0.07])}
    pose, _ = optimise(
        StanceState.DOUBLE_STANCE, operator_positions(left_ankle_raise_m=0.12), ankles
    )
    assert pose.pelvis_position_in_world_m[2] == pytest.approx(
        0.07 + LEG_SCALE * (0.9 - 0.08) + 0.05
    )


def test_planted_feet_out_of_reach_lower_the_pelvis_until_both_reach():
    """Feet 0.9 m apart along x: eq 9's pelvis height leaves the hips further than the legs
    reach; with max_leg_extension the pelvis comes down until each hip is 0.98 x 0.75 m from
    its ankle, and both IK solutions reach."""
    ankles = {Side.LEFT: np.array([0.45, 0.15, 0.07]), Side.RIGHT: np.array([-0.45, -0.15, 0.07])}
    operator = operator_positions()
    features = extract_style_features(operator, operator[Joint.PELVIS] - [0, 0, 0.05])
    root = root_orientation_from_heading_xyzw(features.heading_rad)
    args = (StanceState.DOUBLE_STANCE, operator, features, OPERATOR_LEG_LENGTH_M, CHARACTER)
    free = optimise_lower_body_pose(*args, ankles, 0.0, root)
    assert not free.left.reached and not free.right.reached
    pose = optimise_lower_body_pose(*args, ankles, 0.0, root, max_leg_extension=0.98)
    assert pose.pelvis_position_in_world_m[2] < free.pelvis_position_in_world_m[2]
    reach = [
        np.linalg.norm(
            hip_position_in_world_m(pose.pelvis_position_in_world_m, root, CHARACTER.leg(side))
            - ankles[side]
        )
        for side in Side
    ]
    assert max(reach) == pytest.approx(0.98 * 0.75)
    assert pose.left.reached and pose.right.reached


def right_stance_case() -> tuple[dict[Side, np.ndarray], np.ndarray, tuple]:
    """The character in right stance with its left foot up, the operator's left ankle raised:
    (ankles, root orientation, the leading arguments of `optimise_lower_body_pose`)."""
    ankles = {Side.LEFT: np.array([0.0, 0.15, 0.2]), Side.RIGHT: np.array([0.0, -0.13, 0.07])}
    operator = operator_positions(left_ankle_raise_m=0.12)
    features = extract_style_features(operator, operator[Joint.PELVIS] - [0, 0, 0.05])
    root = root_orientation_from_heading_xyzw(features.heading_rad)
    args = (StanceState.RIGHT_STANCE, operator, features, OPERATOR_LEG_LENGTH_M, CHARACTER)
    return ankles, root, args


def test_pelvis_and_swing_ankle_shifts_move_their_targets():
    ankles, root, args = right_stance_case()
    plain = optimise_lower_body_pose(*args, ankles, 0.0, root)
    shifted = optimise_lower_body_pose(
        *args,
        ankles,
        0.0,
        root,
        pelvis_shift_in_world_m=np.array([0.02, -0.01]),
        swing_ankle_shift_in_world_m=np.array([0.05, 0.03]),
    )
    np.testing.assert_allclose(
        shifted.pelvis_position_in_world_m - plain.pelvis_position_in_world_m,
        [0.02, -0.01, 0.0],
        atol=1e-12,
    )
    # The swing ankle follows the pelvis and then gets its own shift.
    np.testing.assert_allclose(
        shifted.left.ankle_target_in_world_m - plain.left.ankle_target_in_world_m,
        [0.07, 0.02, 0.0],
        atol=1e-12,
    )
    np.testing.assert_allclose(shifted.right.ankle_target_in_world_m, ankles[Side.RIGHT])


def test_a_foot_in_contact_can_take_its_ankle_from_the_current_shank():
    """With the character's shank tilted 10 deg forward now, the contact foot's ankle is
    shank_now^-1 * flat foot (the foot stays flat whatever the leg does); the swing foot
    keeps the IK's shank."""
    ankles, root, args = right_stance_case()
    tilted = Rotation.from_euler("y", 10, degrees=True)
    shanks = {side: tilted.as_quat() for side in Side}
    plain = optimise_lower_body_pose(*args, ankles, 0.0, root)
    pose = optimise_lower_body_pose(
        *args, ankles, 0.0, root, current_shank_orientations_in_world_xyzw=shanks
    )
    foot = tilted * Rotation.from_quat(pose.right.ankle_rotation_xyzw)
    np.testing.assert_allclose(foot.apply([0, 0, 1]), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(pose.left.ankle_rotation_xyzw, plain.left.ankle_rotation_xyzw)


def test_single_stance_pelvis_from_the_character_keeps_the_operators_step():
    # The legs reach from the character's own pelvis; the swing ankle still lands where the
    # operator's step from the stance ankle puts it.
    ankles, root, args = right_stance_case()
    plain = optimise_lower_body_pose(*args, ankles, 0.0, root)
    own = optimise_lower_body_pose(
        *args, ankles, 0.0, root, single_stance_pelvis_xy_in_world_m=np.array([-0.04, -0.06])
    )
    np.testing.assert_allclose(own.pelvis_position_in_world_m[:2], [-0.04, -0.06])
    assert own.pelvis_position_in_world_m[2] == plain.pelvis_position_in_world_m[2]
    np.testing.assert_allclose(
        own.left.ankle_target_in_world_m, plain.left.ankle_target_in_world_m, atol=1e-12
    )
    np.testing.assert_allclose(own.right.ankle_target_in_world_m, ankles[Side.RIGHT])
    # From another pelvis the same stance ankle needs another leg pose.
    assert not np.allclose(
        own.right.hip_rotation_in_pelvis_xyzw, plain.right.hip_rotation_in_pelvis_xyzw
    )
