"""The joint map of section 4.1 on the virtual body, whose joint rotations are known exactly."""

from __future__ import annotations

import math

import numpy as np
import pybullet
import pybullet_data
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.frame import JointConfidence, OperatorFrame
from styleteleop.capture.joints import JOINT_COUNT, Joint
from styleteleop.capture.virtual_body import VirtualHumanBody, humanoid_skeleton
from styleteleop.errors import InputError
from styleteleop.processing.joint_map import (
    TWIST_FROM_DIRECTIONS,
    TWIST_FROM_ORIENTATION,
    TWIST_KEPT,
    JointMap,
    JointMapConfig,
    calibrate_joint_map,
    character_root_orientation,
    rotation_from_two_directions,
    signed_angle_about_axis_rad,
    swing_rotation,
)
from styleteleop.processing.stage import virtual_operator_neutral_frame
from styleteleop.sim.character import HUMANOID_SCALE, HUMANOID_URDF

BODY = VirtualHumanBody(1.75)
SKELETON_JOINTS = {joint.name: joint for joint in humanoid_skeleton().joints}
SPHERICAL = [name for name, joint in SKELETON_JOINTS.items() if joint.kind == "spherical"]
REVOLUTE = [name for name, joint in SKELETON_JOINTS.items() if joint.kind == "revolute"]


def revolute_angle_rad(name: str, rotation: Rotation) -> float:
    return float(rotation.as_rotvec() @ SKELETON_JOINTS[name].axis_in_parent)


def random_pose(rng: np.random.Generator) -> tuple[np.ndarray, Rotation, dict[str, Rotation]]:
    """Human-like: spherical joints within ~35 deg, knees bent 25-90 deg, elbows 25-100 deg
    (their bending planes then fix the thigh and upper-arm twist)."""
    rotations = {
        name: Rotation.from_rotvec(rng.normal(size=3) * 0.35).as_rotvec() for name in SPHERICAL
    }
    rotations = {name: Rotation.from_rotvec(v) for name, v in rotations.items()}
    for name in REVOLUTE:
        bend_rad = -rng.uniform(0.45, 1.6) if "knee" in name else rng.uniform(0.45, 1.75)
        rotations[name] = Rotation.from_rotvec(bend_rad * SKELETON_JOINTS[name].axis_in_parent)
    root = Rotation.from_euler("z", rng.uniform(-math.pi, math.pi)) * Rotation.from_rotvec(
        rng.normal(size=3) * 0.15
    )
    return rng.normal(size=3) * [1.0, 1.0, 0.05] + [0, 0, 0.9], root, rotations


def posed_frame(
    root_m: np.ndarray,
    root: Rotation,
    rotations: dict[str, Rotation],
    t_s: float = 0.0,
    with_orientations: bool = True,
) -> OperatorFrame:
    poses = BODY.link_poses(
        np.atleast_2d(root_m),
        Rotation.concatenate([root]),
        {name: Rotation.concatenate([rotation]) for name, rotation in rotations.items()},
    )
    positions_m, orientations = BODY.azure_joints_in_world(poses)
    confidence = np.full(JOINT_COUNT, JointConfidence.HIGH)
    return OperatorFrame(
        t_s, positions_m[0], confidence, orientations[0] if with_orientations else None
    )


@pytest.fixture(scope="module")
def calibration(character_model):
    return calibrate_joint_map([virtual_operator_neutral_frame(BODY)], character_model)


def angle_deg(a: Rotation, b: Rotation) -> float:
    return math.degrees((a * b.inv()).magnitude())


def test_pure_geometry_by_hand() -> None:
    # Swing of +x onto +y is a quarter turn about +z; opposite directions: a half turn.
    swing = swing_rotation(np.array([2.0, 0, 0]), np.array([0, 3.0, 0]))
    np.testing.assert_allclose(swing.as_rotvec(), [0, 0, math.pi / 2], atol=1e-12)
    assert swing_rotation(np.array([1.0, 0, 0]), np.array([-1.0, 0, 0])).magnitude() == (
        pytest.approx(math.pi)
    )
    # 30 deg about z, with components along the axis ignored.
    to = np.array([math.cos(math.pi / 6), math.sin(math.pi / 6), 5.0])
    assert signed_angle_about_axis_rad(np.array([1.0, 0, -2]), to, np.array([0, 0, 2.0])) == (
        pytest.approx(math.pi / 6)
    )
    assert signed_angle_about_axis_rad(np.array([1.0, 0, 0]), to, np.array([0, 0, -1.0])) == (
        pytest.approx(-math.pi / 6)
    )
    # Two directions pin a rotation down: recover a known one, the second only roughly given.
    known = Rotation.from_rotvec([0.3, -0.7, 1.1])
    a, b = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])
    skewed = known.apply(b) + 0.4 * known.apply(a)  # same half-plane, not perpendicular
    found = rotation_from_two_directions(a, b, known.apply(a), skewed)
    assert angle_deg(found, known) < 1e-9


def test_neutral_pose_maps_to_identity_and_root_keeps_heading(calibration, character_model):
    heading = Rotation.from_euler("z", 2.0)
    frame = posed_frame(
        np.array([1.0, -2.0, 0.9]),
        heading,
        {n: Rotation.identity() for n in SKELETON_JOINTS if n in SPHERICAL + REVOLUTE},
    )
    for with_orientations in (False, True):
        pose = JointMap(character_model, calibration).map(
            posed_frame(
                np.array([1.0, -2.0, 0.9]),
                heading,
                {n: Rotation.identity() for n in SPHERICAL + REVOLUTE},
                with_orientations=with_orientations,
            )
        )
        for name in SPHERICAL:
            assert pose.joint_rotation_in_world_basis(name).magnitude() < 1e-9
        assert all(abs(angle) < 1e-9 for angle in pose.joint_angles_rad.values())
        assert angle_deg(pose.root_rotation_in_world_basis(), heading) < 1e-9
        np.testing.assert_allclose(pose.root_position_in_world_m, frame.position(Joint.PELVIS))


@pytest.mark.parametrize("with_orientations", [False, True], ids=["positions", "orientations"])
def test_known_joint_rotations_are_recovered_within_2_degrees(
    calibration, character_model, with_orientations: bool
) -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        root_m, root, rotations = random_pose(rng)
        joint_map = JointMap(character_model, calibration)
        pose = joint_map.map(posed_frame(root_m, root, rotations, 0.0, with_orientations))
        assert angle_deg(pose.root_rotation_in_world_basis(), root) < 2.0
        for name in REVOLUTE:
            assert (
                math.degrees(
                    abs(pose.joint_angles_rad[name] - revolute_angle_rad(name, rotations[name]))
                )
                < 2.0
            ), name
        for name in SPHERICAL:
            mapped = pose.joint_rotation_in_world_basis(name)
            if "ankle" in name and not with_orientations:
                # A foot seen as ANKLE->FOOT only: its roll is unobservable, its swing is not.
                foot_in_shank = BODY.azure_joints_in_link[Joint.FOOT_LEFT][1]
                error = np.degrees(
                    np.arccos(
                        np.clip(
                            np.dot(
                                mapped.apply(foot_in_shank), rotations[name].apply(foot_in_shank)
                            )
                            / np.linalg.norm(foot_in_shank) ** 2,
                            -1,
                            1,
                        )
                    )
                )
                assert pose.twist_sources[name] == TWIST_KEPT
            else:
                error = angle_deg(mapped, rotations[name])
                expected = TWIST_FROM_ORIENTATION if with_orientations else TWIST_FROM_DIRECTIONS
                assert pose.twist_sources[name] == expected, name
            assert error < 2.0, (name, error)


def test_reference_pose_poses_the_pybullet_character_like_the_virtual_body(
    calibration, character_model
) -> None:
    """The output convention (PyBullet joint frames, base turned by C): set the character to
    a mapped pose; every link's world orientation is the virtual body's link rotation * C."""
    rng = np.random.default_rng(3)
    root_m, root, rotations = random_pose(rng)
    pose = JointMap(character_model, calibration).map(posed_frame(root_m, root, rotations))
    expected = BODY.link_poses(
        np.atleast_2d(root_m),
        Rotation.concatenate([root]),
        {n: Rotation.concatenate([r]) for n, r in rotations.items()},
    ).rotations_in_world
    client = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client)
        body = pybullet.loadURDF(
            HUMANOID_URDF,
            list(pose.root_position_in_world_m),
            list(pose.root_orientation_in_world_xyzw),
            globalScaling=HUMANOID_SCALE,
            flags=pybullet.URDF_MAINTAIN_LINK_ORDER,
            physicsClientId=client,
        )
        for name, value in pose.joint_positions.items():
            index = character_model.joint(name).link_index
            pybullet.resetJointStateMultiDof(body, index, list(value), physicsClientId=client)
        for index, name in enumerate(character_model.link_names):
            state = pybullet.getLinkState(
                body, index, computeForwardKinematics=1, physicsClientId=client
            )
            want = character_root_orientation(expected[name][0])
            assert angle_deg(Rotation.from_quat(state[5]), want) < 1e-4, name
    finally:
        pybullet.disconnect(client)


def test_calibration_removes_a_known_rest_offset(character_model) -> None:
    """An operator whose neutral has a turned chest R0: a later chest R1 maps to R1 R0^-1.
    One whose neutral has a bent right elbow (15 deg) and left knee (-10 deg): later angles
    map to the angle minus the rest angle."""
    axis = {name: SKELETON_JOINTS[name].axis_in_parent for name in REVOLUTE}
    identity = {name: Rotation.identity() for name in SPHERICAL + REVOLUTE}
    origin = np.array([0.0, 0.0, 0.9])

    def map_after_calibration(neutral: dict, later: dict):
        calibration = calibrate_joint_map(
            [posed_frame(origin, Rotation.identity(), neutral, with_orientations=False)],
            character_model,
        )
        joint_map = JointMap(character_model, calibration)
        at_rest = joint_map.map(posed_frame(origin, Rotation.identity(), neutral, 0.0, False))
        return at_rest, joint_map.map(posed_frame(origin, Rotation.identity(), later, 0.1, False))

    chest_rest, chest_now = (
        Rotation.from_rotvec([0.05, 0.1, 0.2]),
        Rotation.from_rotvec([-0.2, 0.3, 0.1]),
    )
    at_rest, pose = map_after_calibration(
        identity | {"chest": chest_rest}, identity | {"chest": chest_now}
    )
    assert at_rest.joint_rotation_in_world_basis("chest").magnitude() < 1e-9
    mapped = pose.joint_rotation_in_world_basis("chest")
    assert angle_deg(mapped, chest_now * chest_rest.inv()) < 1e-6

    def bent(elbow_deg: float, knee_deg: float) -> dict:
        return identity | {
            "right_elbow": Rotation.from_rotvec(math.radians(elbow_deg) * axis["right_elbow"]),
            "left_knee": Rotation.from_rotvec(math.radians(knee_deg) * axis["left_knee"]),
        }

    at_rest, pose = map_after_calibration(bent(15, -10), bent(60, -70))
    assert at_rest.joint_angles_rad["right_elbow"] == pytest.approx(0.0, abs=1e-12)
    assert math.degrees(pose.joint_angles_rad["right_elbow"]) == pytest.approx(45.0)
    assert math.degrees(pose.joint_angles_rad["left_knee"]) == pytest.approx(-60.0)


def with_joint(frame: OperatorFrame, joint: Joint, confidence: int, t_s: float) -> OperatorFrame:
    levels = frame.confidence.copy()
    levels[joint] = confidence
    return OperatorFrame(t_s, frame.positions_in_world_m, levels, frame.orientations_in_world_xyzw)


@pytest.mark.parametrize("weak", [JointConfidence.LOW, JointConfidence.NONE])
def test_weak_joints_hold_their_last_good_value_and_say_for_how_long(
    calibration, character_model, weak: JointConfidence
) -> None:
    rng = np.random.default_rng(11)
    first, second = random_pose(rng), random_pose(rng)
    joint_map = JointMap(character_model, calibration)
    good = joint_map.map(posed_frame(*first, 0.0))
    assert all(value == 0.0 for value in good.hold_s.values())
    moved = posed_frame(*second, 0.0)
    for k, t_s in enumerate((0.1, 0.25)):
        pose = joint_map.map(with_joint(moved, Joint.ELBOW_RIGHT, weak, t_s))
        # ELBOW_RIGHT ends the upper arm's bone and starts the forearm's: both hold.
        for name in ("right_shoulder", "right_elbow"):
            assert pose.hold_s[name] == pytest.approx(t_s), (name, k)
        np.testing.assert_array_equal(
            pose.joint_rotations_xyzw["right_shoulder"], good.joint_rotations_xyzw["right_shoulder"]
        )
        assert pose.joint_angles_rad["right_elbow"] == good.joint_angles_rad["right_elbow"]
        # Everything else is fresh and follows the new pose.
        assert pose.hold_s["left_elbow"] == 0.0 and pose.hold_s["chest"] == 0.0
        assert angle_deg(pose.joint_rotation_in_world_basis("chest"), second[2]["chest"]) < 1e-6
    back = joint_map.map(posed_frame(*second, 0.4))
    assert back.hold_s["right_elbow"] == 0.0
    expected = revolute_angle_rad("right_elbow", second[2]["right_elbow"])
    assert back.joint_angles_rad["right_elbow"] == pytest.approx(expected)


def test_straight_limb_keeps_the_previous_twist(calibration, character_model) -> None:
    """A straight elbow has no bending plane: the upper arm's twist about its bone stays what
    it was relative to the chest while its bone direction follows the frame."""
    axis = SKELETON_JOINTS["right_elbow"].axis_in_parent
    pose_a = {name: Rotation.identity() for name in SPHERICAL + REVOLUTE}
    shoulder_a = Rotation.from_rotvec([0.4, 0.2, 0.6])
    pose_a |= {"right_shoulder": shoulder_a, "right_elbow": Rotation.from_rotvec(1.0 * axis)}
    joint_map = JointMap(character_model, calibration)
    origin = np.array([0.0, 0.0, 0.9])
    joint_map.map(posed_frame(origin, Rotation.identity(), pose_a, 0.0, False))
    bone_in_link = np.array([0.0, 0.0, -1.0])  # the upper arm hangs along -z at rest
    swing = Rotation.from_rotvec([0.3, 0.0, 0.0])  # moves the bone, no twist about it
    pose_b = pose_a | {"right_shoulder": swing * shoulder_a, "right_elbow": Rotation.identity()}
    mapped = joint_map.map(posed_frame(origin, Rotation.identity(), pose_b, 0.1, False))
    assert mapped.twist_sources["right_shoulder"] == TWIST_KEPT
    shoulder_b = mapped.joint_rotation_in_world_basis("right_shoulder")
    # The bone goes where the frame says; the rotation is the old one swung onto it.
    target = (swing * shoulder_a).apply(bone_in_link)
    np.testing.assert_allclose(shoulder_b.apply(bone_in_link), target, atol=1e-9)
    expected = swing_rotation(shoulder_a.apply(bone_in_link), target) * shoulder_a
    assert angle_deg(shoulder_b, expected) < 1e-6


def test_knee_and_elbow_angles_stay_within_the_urdf_limits(calibration, character_model):
    axis = SKELETON_JOINTS["right_knee"].axis_in_parent
    hyperextended = {name: Rotation.identity() for name in SPHERICAL + REVOLUTE}
    hyperextended["right_knee"] = Rotation.from_rotvec(0.3 * axis)  # bent the wrong way
    pose = JointMap(character_model, calibration).map(
        posed_frame(np.array([0, 0, 0.9]), Rotation.identity(), hyperextended, 0.0, False)
    )
    spec = character_model.joint("right_knee")
    assert pose.joint_angles_rad["right_knee"] == spec.upper_rad == 0.0
    # ... and the backward bend is not read as a half-turned thigh bending forward.
    assert pose.joint_rotation_in_world_basis("right_hip").magnitude() < 1e-9


def test_bad_calibration_input(character_model) -> None:
    with pytest.raises(InputError, match="no frames"):
        calibrate_joint_map([], character_model, source="take.json")
    frame = virtual_operator_neutral_frame(BODY)
    untracked = with_joint(frame, Joint.KNEE_LEFT, JointConfidence.NONE, 0.0)
    with pytest.raises(InputError, match="take.json: calibration: left_hip: HIP_LEFT-KNEE_LEFT"):
        calibrate_joint_map([untracked], character_model, source="take.json")
    with pytest.raises(ValueError, match="min_bend_sine"):
        JointMapConfig(min_bend_sine=1.5)
    with pytest.raises(ValueError, match="calibration_window_s"):
        JointMapConfig(calibration_window_s=-1.0)
