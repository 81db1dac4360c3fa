"""The virtual operator's body: sizes from Table 2, skeleton from the DeepMimic URDF."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.joints import Joint
from styleteleop.capture.virtual_body import (
    DEEPMIMIC_TO_WORLD,
    HEAD_JOINT_HEIGHT_PER_STATURE,
    OPERATOR_HEIGHT_PRESETS_M,
    Sphere,
    VirtualHumanBody,
    humanoid_skeleton,
)


def rest_joints_m(body: VirtualHumanBody) -> np.ndarray:
    positions_m, _ = body.azure_joints_in_world(body.rest_link_poses())
    return positions_m[0]


def test_deepmimic_to_world_is_a_proper_rotation_mapping_y_up_to_z_up() -> None:
    matrix = DEEPMIMIC_TO_WORLD.as_matrix()
    assert np.linalg.det(matrix) == pytest.approx(1.0)
    np.testing.assert_allclose(matrix @ [0, 1, 0], [0, 0, 1], atol=1e-15)  # up stays up
    np.testing.assert_allclose(matrix @ [1, 0, 0], [1, 0, 0], atol=1e-15)  # forward stays +x
    # DeepMimic +z is the character's right; facing +x in a Z-up world, right is -y.
    np.testing.assert_allclose(matrix @ [0, 0, 1], [0, -1, 0], atol=1e-15)


def test_skeleton_is_the_deepmimic_humanoid() -> None:
    skeleton = humanoid_skeleton()
    kinds = [joint.kind for joint in skeleton.joints]
    assert (kinds.count("spherical"), kinds.count("revolute"), kinds.count("fixed")) == (8, 4, 3)
    # DESIGN.md: the character is 1.62 m tall.
    assert skeleton.hip_height_m + skeleton.hip_to_head_top_m == pytest.approx(1.62, abs=0.005)
    # Right hip on the right (-y), shoulders above the hips.
    assert skeleton.joint("right_hip").origin_in_parent_m[1] < 0
    assert skeleton.joint("left_shoulder").origin_in_parent_m[2] > 0


@pytest.mark.parametrize("stature_m", [1.1, 2.3, math.nan])
def test_stature_out_of_range_is_refused(stature_m: float) -> None:
    with pytest.raises(ValueError, match="stature_m"):
        VirtualHumanBody(stature_m)


@pytest.mark.parametrize("stature_m", OPERATOR_HEIGHT_PRESETS_M)
def test_standing_height_equals_stature(stature_m: float) -> None:
    body = VirtualHumanBody(stature_m)
    poses = body.rest_link_poses()
    head = next(s for s in body.shapes if isinstance(s, Sphere) and s.link == "neck")
    head_center_m = poses.positions_in_world_m["neck"][0] + head.center_in_link_m
    assert head_center_m[2] + head.radius_m == pytest.approx(stature_m, abs=1e-12)
    assert body.lowest_surface_height_m(poses)[0] == pytest.approx(0.0, abs=1e-12)
    joints_m = rest_joints_m(body)
    assert joints_m[Joint.HEAD, 2] == pytest.approx(HEAD_JOINT_HEIGHT_PER_STATURE * stature_m)
    for foot, ankle in ((Joint.FOOT_LEFT, Joint.ANKLE_LEFT), (Joint.FOOT_RIGHT, Joint.ANKLE_RIGHT)):
        assert joints_m[foot, 2] == pytest.approx(0.0, abs=1e-12)  # toes on the floor
        assert joints_m[foot, 0] > joints_m[ankle, 0] + 0.1 * stature_m / 1.75  # ahead


@pytest.mark.parametrize("stature_m", OPERATOR_HEIGHT_PRESETS_M)
def test_limb_lengths_are_table2_scaled_by_stature(stature_m: float) -> None:
    joints_m = rest_joints_m(VirtualHumanBody(stature_m))
    scale = stature_m / 1.75
    for side in ("LEFT", "RIGHT"):
        for start, end, table2_m in (
            ("HIP", "KNEE", 0.40),
            ("KNEE", "ANKLE", 0.40),
            ("SHOULDER", "ELBOW", 0.20),
            ("ELBOW", "WRIST", 0.20),
        ):
            length_m = np.linalg.norm(
                joints_m[Joint[f"{end}_{side}"]] - joints_m[Joint[f"{start}_{side}"]]
            )
            assert length_m == pytest.approx(table2_m * scale, abs=1e-12)
        assert joints_m[Joint[f"ANKLE_{side}"], 2] == pytest.approx(0.06 * scale)  # foot height
    # Left joints on the left (+y) when facing +x.
    assert joints_m[Joint.HIP_LEFT, 1] > 0 > joints_m[Joint.HIP_RIGHT, 1]


def test_masses_are_table2_scaled_by_stature_cubed() -> None:
    # Table 2 human column: 19.8 + 10.3 + 5.7 + 2 * (2.0 + 1.2 + 11.5 + 3.3 + 2.0) = 75.8 kg.
    assert VirtualHumanBody(1.75).total_mass_kg == pytest.approx(75.8)
    assert VirtualHumanBody(1.95).total_mass_kg == pytest.approx(75.8 * (1.95 / 1.75) ** 3)


def test_forward_kinematics_matches_a_hand_computed_knee_bend() -> None:
    body = VirtualHumanBody(1.75)
    moving = [joint.name for joint in humanoid_skeleton().joints if joint.kind != "fixed"]
    rotations = dict.fromkeys(moving, Rotation.identity(1))
    knee_axis = humanoid_skeleton().joint("right_knee").axis_in_parent
    # DeepMimic knee angles are negative when bent: the shank swings backwards (-x).
    rotations["right_knee"] = Rotation.from_rotvec([-math.pi / 2 * knee_axis])
    root_m = np.array([[1.0, 2.0, 0.86]])
    poses = body.link_poses(root_m, Rotation.from_euler("z", [90], degrees=True), rotations)
    knee_m = poses.positions_in_world_m["right_knee"][0]
    ankle_m = poses.positions_in_world_m["right_ankle"][0]
    # Root turned to face +y: the right hip (at -y when facing +x) is now at +x; the knee is
    # 0.40 m below it and the bent shank points backwards, to -y.
    right_hip_half_width_m = -body.joint_offsets_in_parent_m["right_hip"][1]
    np.testing.assert_allclose(knee_m, [1.0 + right_hip_half_width_m, 2.0, 0.46], atol=1e-12)
    np.testing.assert_allclose(ankle_m - knee_m, [0.0, -0.40, 0.0], atol=1e-12)
