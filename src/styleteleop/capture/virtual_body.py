"""A human-sized body on the DeepMimic humanoid's skeleton: the body of the virtual operator.

The skeleton (topology, joint types, bone directions at rest) is read from
``pybullet_data/humanoid/humanoid.urdf``, the character the DeepMimic clips were made for, so
a clip's joint rotations mean the same thing on this body as on the character. The sizes are a
human's: the limb lengths of the paper's Table 2 (human column, a ~1.75 m person) scaled by
stature / 1.75 m, and every other offset (hip width, spine, neck, shoulders) the humanoid's own,
scaled so that the standing height, floor to top of head, equals the stature exactly.

Frames: all offsets and rotations here are in the project's Z-up basis (x forward, y left,
z up at rest); the URDF's Y-up values are converted once, by `DEEPMIMIC_TO_WORLD`. At rest
(all joint rotations identity) every link frame is aligned with the world axes, the body
stands straight facing +x with its arms hanging, soles on z = 0.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import numpy as np
import pybullet_data
from scipy.spatial.transform import Rotation

from styleteleop.capture.joints import JOINT_COUNT, Joint
from styleteleop.conventions import Y_UP_TO_Z_UP

# DeepMimic and its URDF are Y-up (x forward, y up, z to the character's right); the project's
# world is Z-up (x forward, y left, z up). A +90 degree turn about x maps one onto the other:
# (x, y, z)_deepmimic -> (x, -z, y)_world. Proper rotation (det +1), so handedness is kept.
DEEPMIMIC_TO_WORLD = Y_UP_TO_Z_UP

HUMANOID_URDF_PATH = Path(pybullet_data.getDataPath()) / "humanoid" / "humanoid.urdf"
# DeepMimic loads the humanoid URDF, authored at 4x size, with globalScaling=0.25.
HUMANOID_URDF_SCALE = 0.25

REFERENCE_STATURE_M = 1.75  # the person the paper's Table 2 human column was measured on
STATURE_RANGE_M = (1.2, 2.2)
OPERATOR_HEIGHT_PRESETS_M = (1.55, 1.75, 1.95)
# The Azure Kinect HEAD joint sits at ear level; stature estimates elsewhere divide the standing
# HEAD height by this ratio (anthropometric tragion height / stature, about 0.92).
HEAD_JOINT_HEIGHT_PER_STATURE = 0.92

# Table 2, human column (1.75 m person): link sizes [m] and masses [kg].
# Lower-leg radius: Table 2 prints 0.40 (its length, repeated); 0.051 m is the radius of a
# 0.40 m cylinder of 3.3 kg at 1000 kg/m^3, the density the table's thigh (r 0.09, 11.5 kg) implies.
TABLE2_PELVIS_RADIUS_M, TABLE2_PELVIS_MASS_KG = 0.17, 19.8
TABLE2_TORSO_RADIUS_M, TABLE2_TORSO_MASS_KG = 0.15, 10.3
TABLE2_HEAD_RADIUS_M, TABLE2_HEAD_MASS_KG = 0.09, 5.7
TABLE2_UPPER_ARM_LENGTH_M, TABLE2_UPPER_ARM_RADIUS_M, TABLE2_UPPER_ARM_MASS_KG = 0.20, 0.08, 2.0
TABLE2_LOWER_ARM_LENGTH_M, TABLE2_LOWER_ARM_RADIUS_M, TABLE2_LOWER_ARM_MASS_KG = 0.20, 0.10, 1.2
TABLE2_UPPER_LEG_LENGTH_M, TABLE2_UPPER_LEG_RADIUS_M, TABLE2_UPPER_LEG_MASS_KG = 0.40, 0.09, 11.5
TABLE2_LOWER_LEG_LENGTH_M, TABLE2_LOWER_LEG_RADIUS_M, TABLE2_LOWER_LEG_MASS_KG = 0.40, 0.051, 3.3
TABLE2_FOOT_LENGTH_M, TABLE2_FOOT_WIDTH_M, TABLE2_FOOT_HEIGHT_M = 0.30, 0.10, 0.06
TABLE2_FOOT_MASS_KG = 2.0

# Hand and face points (not in Table 2): anthropometric fractions of stature (Drillis and
# Contini): hand length 0.108; eye height 0.936, nose tip 0.91, ear (= HEAD) 0.92.
HAND_LENGTH_PER_STATURE = 0.108
EYE_HEIGHT_PER_STATURE = 0.936
NOSE_HEIGHT_PER_STATURE = 0.91
EYE_FORWARD_M, EYE_HALF_SPACING_M, NOSE_FORWARD_M, EAR_HALF_SPACING_M = 0.08, 0.032, 0.10, 0.075
# The toes flex: the rigid sole that must stay above the floor runs from the heel to the ball of
# the foot, at about 0.73 of foot length from the heel (anthropometric ball-of-foot length).
BALL_OF_FOOT_PER_FOOT_LENGTH = 0.73
THUMB_FORWARD_M = 0.03  # at rest the palms face the thighs, so the thumbs point forward


@dataclass(frozen=True)
class UrdfJoint:
    """One joint of the humanoid URDF, at DeepMimic scale, in the world (Z-up) basis."""

    name: str
    kind: str  # "spherical", "revolute" or "fixed"
    parent: str
    child: str
    origin_in_parent_m: np.ndarray
    axis_in_parent: np.ndarray | None  # revolute joints only


@dataclass(frozen=True)
class HumanoidSkeleton:
    """The DeepMimic humanoid (1.62 m) as read from its URDF, converted to the world basis.

    Attributes:
        joints: in URDF order (parents before children); the root joint is fixed to `base`.
        head_center_in_neck_m, head_radius_m: the neck link's collision sphere (the head).
        foot_center_in_ankle_m, foot_size_m: the ankle link's collision box (the foot).
    """

    joints: tuple[UrdfJoint, ...]
    head_center_in_neck_m: np.ndarray
    head_radius_m: float
    foot_center_in_ankle_m: np.ndarray
    foot_size_m: np.ndarray

    def joint(self, name: str) -> UrdfJoint:
        return next(joint for joint in self.joints if joint.name == name)

    @property
    def hip_height_m(self) -> float:
        """Hip joint height [m] above the soles, standing straight."""
        knee = self.joint("right_knee").origin_in_parent_m
        ankle = self.joint("right_ankle").origin_in_parent_m
        sole_below_ankle_m = self.foot_size_m[2] / 2 - self.foot_center_in_ankle_m[2]
        return float(-knee[2] - ankle[2] + sole_below_ankle_m)

    @property
    def hip_to_head_top_m(self) -> float:
        """Height [m] of the top of the head above the hip joints, standing straight."""
        chest = self.joint("chest").origin_in_parent_m
        neck = self.joint("neck").origin_in_parent_m
        return float(chest[2] + neck[2] + self.head_center_in_neck_m[2] + self.head_radius_m)


def _vector(text: str) -> np.ndarray:
    return np.array([float(value) for value in text.split()])


@cache
def humanoid_skeleton(urdf_path: Path = HUMANOID_URDF_PATH) -> HumanoidSkeleton:
    """Read the DeepMimic humanoid URDF: joints, head sphere and foot box, world basis, metres."""
    # The shipped file ends with a NUL byte, which XML parsers refuse.
    root = ElementTree.fromstring(urdf_path.read_bytes().rstrip(b"\0"))
    to_world = DEEPMIMIC_TO_WORLD.as_matrix()

    def to_world_m(text: str) -> np.ndarray:
        return to_world @ _vector(text) * HUMANOID_URDF_SCALE

    joints = []
    for element in root.findall("joint"):
        axis = element.find("axis")
        joints.append(
            UrdfJoint(
                name=element.get("name"),
                kind=element.get("type"),
                parent=element.find("parent").get("link"),
                child=element.find("child").get("link"),
                origin_in_parent_m=to_world_m(element.find("origin").get("xyz")),
                axis_in_parent=None if axis is None else to_world @ _vector(axis.get("xyz")),
            )
        )
    links = {link.get("name"): link for link in root.findall("link")}
    head = links["neck"].find("collision")
    foot = links["right_ankle"].find("collision")
    return HumanoidSkeleton(
        joints=tuple(joints),
        head_center_in_neck_m=to_world_m(head.find("origin").get("xyz")),
        head_radius_m=float(head.find("geometry/sphere").get("radius")) * HUMANOID_URDF_SCALE,
        foot_center_in_ankle_m=to_world_m(foot.find("origin").get("xyz")),
        # A box's size is a set of extents, not a vector: only the axes are permuted.
        foot_size_m=np.abs(to_world_m(foot.find("geometry/box").get("size"))),
    )


@dataclass(frozen=True)
class Sphere:
    """A sphere fixed to a link: centre in the link frame [m], radius [m], mass [kg]."""

    link: str
    center_in_link_m: np.ndarray
    radius_m: float
    mass_kg: float


@dataclass(frozen=True)
class Capsule:
    """A capsule fixed to a link, from `start` to `end` in the link frame [m]."""

    link: str
    start_in_link_m: np.ndarray
    end_in_link_m: np.ndarray
    radius_m: float
    mass_kg: float


@dataclass(frozen=True)
class Box:
    """A box fixed to a link, axis-aligned in the link frame: centre and half extents [m]."""

    link: str
    center_in_link_m: np.ndarray
    half_extents_m: np.ndarray
    mass_kg: float


Shape = Sphere | Capsule | Box


@dataclass(frozen=True)
class LinkPoses:
    """World poses of every link for N instants: positions (N, 3) [m] and rotations (N)."""

    positions_in_world_m: Mapping[str, np.ndarray]
    rotations_in_world: Mapping[str, Rotation]


def _unit(vector: np.ndarray) -> np.ndarray:
    return vector / np.linalg.norm(vector)


@dataclass(frozen=True)
class VirtualHumanBody:
    """A human body of a given stature on the DeepMimic humanoid's skeleton.

    Attributes:
        stature_m: standing height [m], floor to top of head (1.2-2.2 m).
    Derived (read-only) attributes, all in link frames, world basis, metres:
        joint_offsets_in_parent_m: each URDF joint's origin in its parent link.
        azure_joints_in_link: each Azure Kinect joint as (link, offset in that link).
        shapes: spheres, capsules and boxes with Table 2 radii and masses, masses scaled by
            (stature / 1.75 m)^3 (geometric similarity: 75.8 kg at 1.75 m).
        foot_sole_corners_in_ankle_m: (4, 3) the sole's corners in either ankle link.
    """

    stature_m: float = REFERENCE_STATURE_M
    joint_offsets_in_parent_m: Mapping[str, np.ndarray] = field(init=False, repr=False)
    azure_joints_in_link: Mapping[Joint, tuple[str, np.ndarray]] = field(init=False, repr=False)
    shapes: tuple[Shape, ...] = field(init=False, repr=False)
    foot_sole_corners_in_ankle_m: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        low, high = STATURE_RANGE_M
        if not (math.isfinite(self.stature_m) and low <= self.stature_m <= high):
            raise ValueError(f"stature_m must be in [{low}, {high}] m, got {self.stature_m}")
        skeleton = humanoid_skeleton()
        offsets = self._joint_offsets(skeleton)
        object.__setattr__(self, "joint_offsets_in_parent_m", offsets)
        object.__setattr__(self, "azure_joints_in_link", self._azure_joints(offsets))
        object.__setattr__(self, "shapes", self._shapes(offsets))
        object.__setattr__(self, "foot_sole_corners_in_ankle_m", self._sole_corners())

    @property
    def table2_scale(self) -> float:
        """Stature / 1.75 m: the factor on every Table 2 length."""
        return self.stature_m / REFERENCE_STATURE_M

    @property
    def foot_height_m(self) -> float:
        """Ankle joint height [m] above the sole (Table 2 foot height)."""
        return TABLE2_FOOT_HEIGHT_M * self.table2_scale

    @property
    def hip_height_m(self) -> float:
        """Hip joint height [m] above the floor, standing straight."""
        legs = TABLE2_UPPER_LEG_LENGTH_M + TABLE2_LOWER_LEG_LENGTH_M
        return legs * self.table2_scale + self.foot_height_m

    @property
    def trunk_scale(self) -> float:
        """Factor on the humanoid's trunk offsets so the top of the head is at the stature."""
        return (self.stature_m - self.hip_height_m) / humanoid_skeleton().hip_to_head_top_m

    @property
    def head_radius_m(self) -> float:
        return TABLE2_HEAD_RADIUS_M * self.table2_scale

    @property
    def total_mass_kg(self) -> float:
        return float(sum(shape.mass_kg for shape in self.shapes))

    def _joint_offsets(self, skeleton: HumanoidSkeleton) -> dict[str, np.ndarray]:
        # Limbs: Table 2 lengths along the humanoid's bone directions. Trunk: the humanoid's.
        # Keyed by the kind of the joint at the far end of the bone (URDF names: right_knee...).
        limb_lengths_m = {
            "knee": TABLE2_UPPER_LEG_LENGTH_M,
            "ankle": TABLE2_LOWER_LEG_LENGTH_M,
            "elbow": TABLE2_UPPER_ARM_LENGTH_M,
            "wrist": TABLE2_LOWER_ARM_LENGTH_M,
        }
        offsets = {}
        for joint in skeleton.joints:
            if joint.name == "root":
                continue
            joint_kind = joint.name.removeprefix("left_").removeprefix("right_")
            if joint_kind in limb_lengths_m:
                length_m = limb_lengths_m[joint_kind] * self.table2_scale
                offsets[joint.name] = _unit(joint.origin_in_parent_m) * length_m
            else:
                offsets[joint.name] = joint.origin_in_parent_m * self.trunk_scale
        return offsets

    def _foot_heel_toe_x_m(self) -> tuple[float, float]:
        # The humanoid's foot box sets where along the foot the ankle sits.
        skeleton = humanoid_skeleton()
        heel_fraction = (
            skeleton.foot_size_m[0] / 2 - skeleton.foot_center_in_ankle_m[0]
        ) / skeleton.foot_size_m[0]
        length_m = TABLE2_FOOT_LENGTH_M * self.table2_scale
        return -heel_fraction * length_m, (1.0 - heel_fraction) * length_m

    def _sole_corners(self) -> np.ndarray:
        heel_x, toe_x = self._foot_heel_toe_x_m()
        ball_x = heel_x + BALL_OF_FOOT_PER_FOOT_LENGTH * (toe_x - heel_x)
        half_width = TABLE2_FOOT_WIDTH_M * self.table2_scale / 2
        return np.array(
            [
                [x, y, -self.foot_height_m]
                for x in (heel_x, ball_x)
                for y in (-half_width, half_width)
            ]
        )

    def _azure_joints(
        self, offsets: Mapping[str, np.ndarray]
    ) -> dict[Joint, tuple[str, np.ndarray]]:
        zero = np.zeros(3)
        s = self.table2_scale
        neck_height_m = self.hip_height_m + offsets["chest"][2] + offsets["neck"][2]

        def on_head(forward_m: float, left_m: float, height_m: float) -> tuple[str, np.ndarray]:
            return "neck", np.array([forward_m * s, left_m * s, height_m - neck_height_m])

        head_height_m = HEAD_JOINT_HEIGHT_PER_STATURE * self.stature_m
        eye_height_m = EYE_HEIGHT_PER_STATURE * self.stature_m
        hand_length_m = HAND_LENGTH_PER_STATURE * self.stature_m
        _, toe_x = self._foot_heel_toe_x_m()
        joints: dict[Joint, tuple[str, np.ndarray]] = {
            Joint.PELVIS: ("root", zero),
            Joint.SPINE_NAVEL: ("chest", zero),  # the humanoid's one spine joint, lumbar level
            Joint.SPINE_CHEST: ("chest", offsets["neck"] / 2),
            Joint.NECK: ("neck", zero),
            Joint.HEAD: on_head(0.0, 0.0, head_height_m),
            Joint.NOSE: on_head(NOSE_FORWARD_M, 0.0, NOSE_HEIGHT_PER_STATURE * self.stature_m),
            Joint.EYE_LEFT: on_head(EYE_FORWARD_M, EYE_HALF_SPACING_M, eye_height_m),
            Joint.EYE_RIGHT: on_head(EYE_FORWARD_M, -EYE_HALF_SPACING_M, eye_height_m),
            Joint.EAR_LEFT: on_head(0.0, EAR_HALF_SPACING_M, head_height_m),
            Joint.EAR_RIGHT: on_head(0.0, -EAR_HALF_SPACING_M, head_height_m),
        }
        for side in ("left", "right"):
            upper = side.upper()
            wrist_m = offsets[f"{side}_wrist"]
            hand_direction = _unit(wrist_m)  # the hand continues the forearm
            joints |= {
                Joint[f"CLAVICLE_{upper}"]: (
                    "chest",
                    (offsets["neck"] + offsets[f"{side}_shoulder"]) / 2,
                ),
                Joint[f"SHOULDER_{upper}"]: (f"{side}_shoulder", zero),
                Joint[f"ELBOW_{upper}"]: (f"{side}_elbow", zero),
                Joint[f"WRIST_{upper}"]: (f"{side}_wrist", zero),
                Joint[f"HAND_{upper}"]: (f"{side}_wrist", hand_direction * hand_length_m / 2),
                Joint[f"HANDTIP_{upper}"]: (f"{side}_wrist", hand_direction * hand_length_m),
                Joint[f"THUMB_{upper}"]: (
                    f"{side}_wrist",
                    hand_direction * hand_length_m / 2 + np.array([THUMB_FORWARD_M * s, 0.0, 0.0]),
                ),
                Joint[f"HIP_{upper}"]: (f"{side}_hip", zero),
                Joint[f"KNEE_{upper}"]: (f"{side}_knee", zero),
                Joint[f"ANKLE_{upper}"]: (f"{side}_ankle", zero),
                Joint[f"FOOT_{upper}"]: (
                    f"{side}_ankle",
                    np.array([toe_x, 0.0, -self.foot_height_m]),
                ),
            }
        assert len(joints) == JOINT_COUNT
        return joints

    def _shapes(self, offsets: Mapping[str, np.ndarray]) -> tuple[Shape, ...]:
        s = self.table2_scale
        mass_scale = s**3
        neck_height_m = self.hip_height_m + offsets["chest"][2] + offsets["neck"][2]
        head_center_m = np.array([0.0, 0.0, self.stature_m - self.head_radius_m - neck_height_m])
        shapes: list[Shape] = [
            Sphere(
                "root", np.zeros(3), TABLE2_PELVIS_RADIUS_M * s, TABLE2_PELVIS_MASS_KG * mass_scale
            ),
            Sphere(
                "chest",
                offsets["neck"] / 2,
                TABLE2_TORSO_RADIUS_M * s,
                TABLE2_TORSO_MASS_KG * mass_scale,
            ),
            Sphere("neck", head_center_m, self.head_radius_m, TABLE2_HEAD_MASS_KG * mass_scale),
        ]
        heel_x, toe_x = self._foot_heel_toe_x_m()
        foot_half_extents = np.array(
            [(toe_x - heel_x) / 2, TABLE2_FOOT_WIDTH_M * s / 2, self.foot_height_m / 2]
        )
        for side in ("left", "right"):
            limbs = (
                (
                    f"{side}_shoulder",
                    f"{side}_elbow",
                    TABLE2_UPPER_ARM_RADIUS_M,
                    TABLE2_UPPER_ARM_MASS_KG,
                ),
                (
                    f"{side}_elbow",
                    f"{side}_wrist",
                    TABLE2_LOWER_ARM_RADIUS_M,
                    TABLE2_LOWER_ARM_MASS_KG,
                ),
                (
                    f"{side}_hip",
                    f"{side}_knee",
                    TABLE2_UPPER_LEG_RADIUS_M,
                    TABLE2_UPPER_LEG_MASS_KG,
                ),
                (
                    f"{side}_knee",
                    f"{side}_ankle",
                    TABLE2_LOWER_LEG_RADIUS_M,
                    TABLE2_LOWER_LEG_MASS_KG,
                ),
            )
            for link, child_joint, radius_m, mass_kg in limbs:
                shapes.append(
                    Capsule(
                        link, np.zeros(3), offsets[child_joint], radius_m * s, mass_kg * mass_scale
                    )
                )
            shapes.append(
                Box(
                    f"{side}_ankle",
                    np.array([(toe_x + heel_x) / 2, 0.0, -self.foot_height_m / 2]),
                    foot_half_extents,
                    TABLE2_FOOT_MASS_KG * mass_scale,
                )
            )
        return tuple(shapes)

    def link_poses(
        self,
        root_position_in_world_m: np.ndarray,
        root_rotation_in_world: Rotation,
        joint_rotations_in_parent: Mapping[str, Rotation],
    ) -> LinkPoses:
        """Forward kinematics for N instants.

        Args:
            root_position_in_world_m: (N, 3) root (hip centre) positions [m].
            root_rotation_in_world: N root link rotations.
            joint_rotations_in_parent: for every non-fixed URDF joint, N rotations of the child
                link relative to its parent link (world basis, identity at rest).
        """
        root_position_in_world_m = np.atleast_2d(root_position_in_world_m)
        positions = {"root": root_position_in_world_m}
        rotations = {"root": root_rotation_in_world}
        for joint in humanoid_skeleton().joints:
            if joint.name == "root":
                continue
            parent_rotation = rotations[joint.parent]
            offset_in_world_m = parent_rotation.apply(self.joint_offsets_in_parent_m[joint.name])
            positions[joint.child] = positions[joint.parent] + offset_in_world_m
            if joint.kind == "fixed":
                rotations[joint.child] = parent_rotation
            else:
                rotations[joint.child] = parent_rotation * joint_rotations_in_parent[joint.name]
        return LinkPoses(positions, rotations)

    def rest_link_poses(self) -> LinkPoses:
        """Link poses standing straight at the origin, facing +x, soles on z = 0."""
        identity = Rotation.identity(1)
        moving = [joint.name for joint in humanoid_skeleton().joints if joint.kind != "fixed"]
        return self.link_poses(
            np.array([[0.0, 0.0, self.hip_height_m]]), identity, dict.fromkeys(moving, identity)
        )

    def azure_joints_in_world(self, poses: LinkPoses) -> tuple[np.ndarray, np.ndarray]:
        """The 32 Azure Kinect joints for N instants.

        Returns:
            positions (N, 32, 3) [m] and orientations (N, 32, 4) [x, y, z, w]: each joint's
            orientation is the world rotation of the link it rides on (identity at rest).
        """
        count = len(next(iter(poses.positions_in_world_m.values())))
        positions = np.empty((count, JOINT_COUNT, 3))
        orientations = np.empty((count, JOINT_COUNT, 4))
        for joint, (link, offset_in_link_m) in self.azure_joints_in_link.items():
            rotation = poses.rotations_in_world[link]
            positions[:, joint] = poses.positions_in_world_m[link] + rotation.apply(
                offset_in_link_m
            )
            orientations[:, joint] = rotation.as_quat()
        return positions, orientations

    def lowest_sole_height_m(self, poses: LinkPoses) -> np.ndarray:
        """(N, 2) height [m] of the lowest heel-to-ball sole corner of the (left, right) foot."""
        heights = []
        for link in ("left_ankle", "right_ankle"):
            corners_m = [
                poses.positions_in_world_m[link] + poses.rotations_in_world[link].apply(corner)
                for corner in self.foot_sole_corners_in_ankle_m
            ]
            heights.append(np.min([corner[:, 2] for corner in corners_m], axis=0))
        return np.stack(heights, axis=1)

    def lowest_surface_height_m(self, poses: LinkPoses) -> np.ndarray:
        """(N,) height [m] of the body's lowest point: spheres, capsules and the rigid soles."""
        lowest = [self.lowest_sole_height_m(poses).min(axis=1)]
        for shape in self.shapes:
            rotation = poses.rotations_in_world[shape.link]
            origin_m = poses.positions_in_world_m[shape.link]
            if isinstance(shape, Sphere):
                center_m = origin_m + rotation.apply(shape.center_in_link_m)
                lowest.append(center_m[:, 2] - shape.radius_m)
            elif isinstance(shape, Capsule):
                start_m = origin_m + rotation.apply(shape.start_in_link_m)
                end_m = origin_m + rotation.apply(shape.end_in_link_m)
                lowest.append(np.minimum(start_m[:, 2], end_m[:, 2]) - shape.radius_m)
        return np.min(lowest, axis=0)
