"""The joint map of section 4.1 (Figure 3a): from the 32 Azure Kinect joints to the character.

The character (DeepMimic's humanoid) is driven by the root link's position and orientation in
the world, a rotation per spherical joint (chest, neck, hips, ankles, shoulders) relative to
its parent link, and an angle per revolute joint (knees, elbows) about the URDF's axis. The
ankles are a reference only: section 5.3 replaces them by its own foot orientation.

How a link's world rotation is measured (the operator's link frames are the character's,
world basis: +x forward, +y left, +z up when standing in the neutral pose):
- swing from a *bone direction* between two Kinect joints riding on that link (root: PELVIS
  -> SPINE_NAVEL, chest: SPINE_NAVEL -> NECK, head: NECK -> HEAD, thigh: HIP -> KNEE, upper
  arm: SHOULDER -> ELBOW, foot: ANKLE -> FOOT);
- twist about that bone, in order of preference: from the source's joint orientation when the
  frame has one; from a *second direction* of the link (root: the hip line, chest: the
  shoulder line, head: the ear or eye line, thigh and upper arm: the normal of the knee's or
  elbow's bending plane, which is the revolute joint's axis, on the side nearer the previous
  twist so that a hyperextended knee does not read as a half-turned thigh); else (a straight limb, a foot,
  untracked face points) the previous twist is kept: the link's previous rotation relative
  to its parent, swung onto the new bone direction.
- knee and elbow: the signed angle, about the URDF axis carried by the parent link, from the
  calibrated rest direction of the lower bone to its measured direction, clamped to the
  URDF limits.

Calibration (`calibrate_joint_map`): in the neutral pose (standing straight, arms hanging)
every joint rotation is identity and every link's world rotation is the pelvis's heading
(a yaw). The calibration frames give each link's bone and second direction in its own frame,
so the operator's rest offsets (a slightly bent knee, a sloping shoulder line, the source's
joint-frame convention) map to the character's neutral pose. Only the bending-plane normals
cannot be seen in a neutral pose (the limbs are straight): they come from the URDF axis.

Holding: a joint whose bone joints (and, for knees and elbows, the parent's bone joints) are
untracked or below `JointMapConfig.min_confidence` keeps its last good rotation or angle;
`ReferencePose.hold_s` says for how long [s] (0 when fresh).

Conventions, converted once, at the output (`to_pybullet_joint_frame`): the map works in the
world (Z-up) basis, the basis of the virtual body and of the DeepMimic clips once loaded; the
character's joint positions are PyBullet's, in the URDF's Y-up joint frames, which the base
turns by ``C = DEEPMIMIC_TO_WORLD`` (+90 deg about x): a joint rotation ``q_world`` is
``q_pybullet = C^-1 q_world C`` and the root link's orientation is ``R_root_world C``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.capture.frame import JointConfidence, OperatorFrame
from styleteleop.capture.joints import Joint
from styleteleop.capture.virtual_body import DEEPMIMIC_TO_WORLD
from styleteleop.errors import InputError
from styleteleop.processing import quaternion
from styleteleop.processing.quaternion import Quaternion
from styleteleop.sim.character import REVOLUTE, SPHERICAL, CharacterModel

ROOT = "root"
WORLD_UP = np.array([0.0, 0.0, 1.0])
TWIST_FROM_ORIENTATION = "orientation"
TWIST_FROM_DIRECTIONS = "directions"
TWIST_KEPT = "kept"


def _rotation(quaternion: Quaternion) -> Rotation:
    """A `Rotation` holding exactly these quaternion bits (no renormalisation)."""
    return Rotation(np.array(quaternion), normalize=False)


def _quaternion(rotation: Rotation) -> Quaternion:
    return tuple(rotation.as_quat().tolist())


_C = _quaternion(DEEPMIMIC_TO_WORLD)
_C_INVERSE = quaternion.inverse(_C)


def to_pybullet_joint_quaternion(q_world: Quaternion) -> Quaternion:
    """`to_pybullet_joint_frame` on float quaternions: ``C^-1 q C``."""
    return quaternion.compose(quaternion.compose(_C_INVERSE, q_world), _C)


def character_root_quaternion(root_in_world_basis: Quaternion) -> Quaternion:
    """`character_root_orientation` on float quaternions: ``R C``."""
    return quaternion.compose(root_in_world_basis, _C)


def to_pybullet_joint_frame(rotation_in_world_basis: Rotation) -> Rotation:
    """A joint rotation in the world basis as PyBullet's spherical joint position:
    ``C^-1 q C`` (URDF Y-up joint frame; ``C`` = `DEEPMIMIC_TO_WORLD`)."""
    return _rotation(to_pybullet_joint_quaternion(_quaternion(rotation_in_world_basis)))


def from_pybullet_joint_frame(rotation_in_joint_frame: Rotation) -> Rotation:
    """Inverse of `to_pybullet_joint_frame`: ``C q C^-1``."""
    return DEEPMIMIC_TO_WORLD * rotation_in_joint_frame * DEEPMIMIC_TO_WORLD.inv()


def character_root_orientation(root_rotation_in_world_basis: Rotation) -> Rotation:
    """The character's root link orientation for a root link frame in the world basis:
    ``R C`` (the URDF's Y-up root frame turned up by ``C``)."""
    return _rotation(character_root_quaternion(_quaternion(root_rotation_in_world_basis)))


# The joint map's vector helpers on (3,) arrays. `np.linalg.norm(v)` is ``sqrt(v.dot(v))``
# and `np.cross` is the product formula below: the same arithmetic without their per-call
# overhead (the dot product stays NumPy's, whose BLAS rounding the results carry).
def _frame_quaternion(primary: np.ndarray, secondary: np.ndarray) -> Quaternion:
    x_axis = quaternion.unit_vector(primary)
    y_axis = quaternion.unit_vector(secondary - secondary.dot(x_axis) * x_axis)
    # Orthonormal columns by construction: scipy's orthogonality repair would not fire.
    return quaternion.from_columns(x_axis, y_axis, quaternion.cross(x_axis, y_axis))


def frame_from_directions(primary: np.ndarray, secondary: np.ndarray) -> Rotation:
    """The orthonormal frame with x along ``primary`` and ``secondary`` in its x-y half-plane
    (TRIAD): columns ``a``, ``b - (b.a) a`` normalised, ``a x b``."""
    return _rotation(_frame_quaternion(np.asarray(primary, float), np.asarray(secondary, float)))


def _two_directions_quaternion(
    primary_in_link: np.ndarray,
    secondary_in_link: np.ndarray,
    primary_in_world: np.ndarray,
    secondary_in_world: np.ndarray,
) -> Quaternion:
    return quaternion.compose(
        _frame_quaternion(primary_in_world, secondary_in_world),
        quaternion.inverse(_frame_quaternion(primary_in_link, secondary_in_link)),
    )


def rotation_from_two_directions(
    primary_in_link: np.ndarray,
    secondary_in_link: np.ndarray,
    primary_in_world: np.ndarray,
    secondary_in_world: np.ndarray,
) -> Rotation:
    """The link's world rotation R with ``R primary_in_link`` along ``primary_in_world``
    exactly and ``R secondary_in_link`` as close to ``secondary_in_world`` as that allows:
    ``F(world) F(link)^-1`` with `frame_from_directions`."""
    vectors = (primary_in_link, secondary_in_link, primary_in_world, secondary_in_world)
    return _rotation(_two_directions_quaternion(*(np.asarray(v, float) for v in vectors)))


def _swing_quaternion(from_direction: np.ndarray, to_direction: np.ndarray) -> Quaternion:
    a, b = quaternion.unit_vector(from_direction), quaternion.unit_vector(to_direction)
    axis = quaternion.cross(a, b)
    sine, cosine = quaternion.vector_norm(axis), float(a.dot(b))
    if sine < 1e-12:
        if cosine > 0:
            return quaternion.IDENTITY
        perpendicular = quaternion.cross(a, np.array([1.0, 0.0, 0.0]))
        if quaternion.vector_norm(perpendicular) < 1e-6:
            perpendicular = quaternion.cross(a, np.array([0.0, 1.0, 0.0]))
        return quaternion.from_rotvec(math.pi * quaternion.unit_vector(perpendicular))
    return quaternion.from_rotvec(axis / sine * math.atan2(sine, cosine))


def swing_rotation(from_direction: np.ndarray, to_direction: np.ndarray) -> Rotation:
    """The smallest rotation taking ``from_direction`` onto ``to_direction`` (no twist about
    either); a half turn about any perpendicular axis when they are opposite."""
    return _rotation(
        _swing_quaternion(np.asarray(from_direction, float), np.asarray(to_direction, float))
    )


def signed_angle_about_axis_rad(
    from_direction: np.ndarray, to_direction: np.ndarray, axis: np.ndarray
) -> float:
    """The angle [rad] turning ``from_direction`` to ``to_direction`` about ``axis`` (right
    hand), both projected on the plane normal to the axis: ``atan2(n.(r x f), r.f)``."""
    n = quaternion.unit_vector(np.asarray(axis, float))
    r = from_direction - np.dot(from_direction, n) * n
    f = to_direction - np.dot(to_direction, n) * n
    return float(math.atan2(n.dot(quaternion.cross(r, f)), r.dot(f)))


def heading_rotation(hip_right_m: np.ndarray, hip_left_m: np.ndarray) -> Rotation:
    """The yaw-only rotation of a body whose hip line runs from ``hip_right_m`` to
    ``hip_left_m``: its +y along the horizontal hip line, +z up, +x = y x z forward."""
    left = hip_left_m - hip_right_m
    left = np.array([left[0], left[1], 0.0])
    if not np.linalg.norm(left) > 1e-6:
        raise ValueError("the hips coincide in the ground plane: no heading")
    left = quaternion.unit_vector(left)
    forward = np.cross(left, WORLD_UP)
    return Rotation.from_matrix(np.column_stack([forward, left, WORLD_UP]))


@dataclass(frozen=True)
class LinkSpec:
    """How one character joint's child link is seen by the Kinect.

    Attributes:
        joint: the character joint (URDF name; ``root`` for the root link).
        parent: the parent joint's name (None for the root).
        kind: ``spherical`` (the root counts as one: a free rotation) or ``revolute``.
        bone: (from, to) Kinect joints of the link's bone direction.
        second_pairs: (from, to) pairs giving the link's second direction, first tracked one
            used (spherical links); empty when there is none.
        bend_child: the joint beyond the revolute child whose bending plane gives the second
            direction (thigh: ANKLE, upper arm: WRIST), else None.
        orientation_joint: the Kinect joint whose orientation rides on this link.
    """

    joint: str
    parent: str | None
    kind: str
    bone: tuple[Joint, Joint]
    second_pairs: tuple[tuple[Joint, Joint], ...] = ()
    bend_child: Joint | None = None
    orientation_joint: Joint | None = None


def _side_specs(side: str) -> tuple[LinkSpec, ...]:
    s = side.upper()

    def j(name: str) -> Joint:
        return Joint[f"{name}_{s}"]

    return (
        LinkSpec(f"{side}_hip", ROOT, SPHERICAL, (j("HIP"), j("KNEE")), (), j("ANKLE"), j("HIP")),
        LinkSpec(f"{side}_knee", f"{side}_hip", REVOLUTE, (j("KNEE"), j("ANKLE"))),
        LinkSpec(
            f"{side}_ankle",
            f"{side}_knee",
            SPHERICAL,
            (j("ANKLE"), j("FOOT")),
            (),
            None,
            j("ANKLE"),
        ),
        LinkSpec(
            f"{side}_shoulder",
            "chest",
            SPHERICAL,
            (j("SHOULDER"), j("ELBOW")),
            (),
            j("WRIST"),
            j("SHOULDER"),
        ),
        LinkSpec(f"{side}_elbow", f"{side}_shoulder", REVOLUTE, (j("ELBOW"), j("WRIST"))),
    )


# Parents before children. Pairs run right to left so the second direction is the link's +y.
LINK_SPECS: tuple[LinkSpec, ...] = (
    LinkSpec(
        ROOT,
        None,
        SPHERICAL,
        (Joint.PELVIS, Joint.SPINE_NAVEL),
        ((Joint.HIP_RIGHT, Joint.HIP_LEFT),),
        None,
        Joint.PELVIS,
    ),
    LinkSpec(
        "chest",
        ROOT,
        SPHERICAL,
        (Joint.SPINE_NAVEL, Joint.NECK),
        ((Joint.SHOULDER_RIGHT, Joint.SHOULDER_LEFT), (Joint.CLAVICLE_RIGHT, Joint.CLAVICLE_LEFT)),
        None,
        Joint.SPINE_CHEST,
    ),
    LinkSpec(
        "neck",
        "chest",
        SPHERICAL,
        (Joint.NECK, Joint.HEAD),
        ((Joint.EAR_RIGHT, Joint.EAR_LEFT), (Joint.EYE_RIGHT, Joint.EYE_LEFT)),
        None,
        Joint.HEAD,
    ),
    *_side_specs("right"),
    *_side_specs("left"),
)
_SPECS_BY_JOINT = {spec.joint: spec for spec in LINK_SPECS}


@dataclass(frozen=True)
class JointMapConfig:
    """Attributes:
    min_confidence: joints below this `JointConfidence` count as missing (held).
    min_bend_sine: a knee or elbow bent less than asin(this) gives no bending plane (the
        thigh's or upper arm's twist is kept). 0.2 (11.5 deg): 1 cm of jitter on a 0.3-0.4 m
        bone turns a bone by ~2 deg, which tilts the plane normal by ~2 deg * sqrt(2) / sine,
        about 14 deg at the threshold and less above it.
    calibration_window_s: the neutral pose is the frames of the first this many seconds.
    """

    min_confidence: JointConfidence = JointConfidence.MEDIUM
    min_bend_sine: float = 0.2
    calibration_window_s: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.min_confidence, JointConfidence):
            raise ValueError(f"min_confidence must be a JointConfidence, got {self.min_confidence}")
        if not (math.isfinite(self.min_bend_sine) and 0 < self.min_bend_sine < 1):
            raise ValueError(f"min_bend_sine must be in (0, 1), got {self.min_bend_sine}")
        if not (math.isfinite(self.calibration_window_s) and self.calibration_window_s >= 0):
            raise ValueError(f"calibration_window_s must be >= 0, got {self.calibration_window_s}")


@dataclass(frozen=True)
class RevoluteSpec:
    """A revolute joint of the character: axis in its parent link (world basis), limits."""

    axis_in_parent: np.ndarray
    lower_rad: float
    upper_rad: float

    @property
    def bend_sign(self) -> float:
        """+1 when the joint bends to positive angles (elbows), -1 otherwise (knees)."""
        return 1.0 if self.upper_rad + self.lower_rad > 0 else -1.0


def revolute_specs(model: CharacterModel) -> dict[str, RevoluteSpec]:
    """The character's knees and elbows: PyBullet's axis (URDF Y-up joint frame) turned into
    the world basis by ``C``, and the URDF limits."""
    return {
        spec.name: RevoluteSpec(
            DEEPMIMIC_TO_WORLD.apply(np.asarray(spec.axis_in_child, dtype=float)),
            spec.lower_rad,
            spec.upper_rad,
        )
        for spec in model.joints
        if spec.kind == REVOLUTE
    }


@dataclass(frozen=True)
class LinkCalibration:
    """One link's rest directions in its own frame (world basis at the neutral pose).

    Attributes:
        bone_in_link: unit bone direction (revolute links: in the parent frame, which at
            rest is the same).
        second_in_link: unit second direction, or None (a foot has none).
        orientation_offset: ``M`` with ``O = R M`` for the source's joint orientation O of
            this link, or None when the calibration frames have no orientations.
    """

    bone_in_link: np.ndarray
    second_in_link: np.ndarray | None
    orientation_offset: Rotation | None


@dataclass(frozen=True)
class JointMapCalibration:
    """The neutral pose of one operator: per joint (and ``root``), a `LinkCalibration`."""

    links: Mapping[str, LinkCalibration]
    frame_count: int


def _good(frame: OperatorFrame, config: JointMapConfig) -> np.ndarray:
    return (frame.confidence >= config.min_confidence) & np.isfinite(
        frame.positions_in_world_m
    ).all(axis=1)


def _direction(frame: OperatorFrame, pair: tuple[Joint, Joint]) -> np.ndarray:
    return frame.positions_in_world_m[pair[1]] - frame.positions_in_world_m[pair[0]]


def _bend_normal(frame: OperatorFrame, spec: LinkSpec, min_sine: float) -> np.ndarray | None:
    """Unit normal of the limb's bending plane, ``bone x lower bone``, or None if too straight."""
    upper = quaternion.unit_vector(_direction(frame, spec.bone))
    lower = quaternion.unit_vector(_direction(frame, (spec.bone[1], spec.bend_child)))
    normal = quaternion.cross(upper, lower)
    sine = quaternion.vector_norm(normal)
    return normal / sine if sine >= min_sine else None


def _unit_mean(vectors: list[np.ndarray]) -> np.ndarray:
    return quaternion.unit_vector(np.mean(vectors, axis=0))


def calibrate_joint_map(
    frames: Sequence[OperatorFrame],
    model: CharacterModel,
    config: JointMapConfig | None = None,
    source: str = "operator",
) -> JointMapCalibration:
    """Calibrate the joint map on frames of the operator standing in the neutral pose.

    Every link's world rotation in those frames is taken to be the pelvis heading (a yaw
    from the hip line), so each bone and second direction, turned back by it, is that link's
    rest direction; directions are averaged over the frames. The thigh's and upper arm's
    second direction is the knee's or elbow's URDF axis, oriented to the side the joint bends
    to, made perpendicular to the calibrated bone.

    Raises:
        InputError: no frames, or a bone never tracked with enough confidence in them.
    """
    config = config or JointMapConfig()
    if not frames:
        raise InputError(source, "calibration", "no frames to calibrate the neutral pose on")
    revolute = revolute_specs(model)
    bones: dict[str, list[np.ndarray]] = {spec.joint: [] for spec in LINK_SPECS}
    seconds: dict[str, list[np.ndarray]] = {spec.joint: [] for spec in LINK_SPECS}
    offsets: dict[str, list[Rotation]] = {spec.joint: [] for spec in LINK_SPECS}
    for frame in frames:
        good = _good(frame, config)
        if not (good[Joint.HIP_LEFT] and good[Joint.HIP_RIGHT]):
            continue
        rest = heading_rotation(
            frame.positions_in_world_m[Joint.HIP_RIGHT], frame.positions_in_world_m[Joint.HIP_LEFT]
        )
        for spec in LINK_SPECS:
            if not good[list(spec.bone)].all():
                continue
            bones[spec.joint].append(
                quaternion.unit_vector(rest.inv().apply(_direction(frame, spec.bone)))
            )
            pair = next((p for p in spec.second_pairs if good[list(p)].all()), None)
            if pair is not None:
                seconds[spec.joint].append(
                    quaternion.unit_vector(rest.inv().apply(_direction(frame, pair)))
                )
            orientations = frame.orientations_in_world_xyzw
            if spec.orientation_joint is not None and orientations is not None:
                quat = orientations[spec.orientation_joint]
                if good[spec.orientation_joint] and np.isfinite(quat).all():
                    offsets[spec.joint].append(rest.inv() * Rotation.from_quat(quat))
    links = {}
    for spec in LINK_SPECS:
        if not bones[spec.joint]:
            raise InputError(
                source,
                "calibration",
                f"{spec.joint}: {spec.bone[0].name}-{spec.bone[1].name} never tracked with "
                f"confidence >= {config.min_confidence.name} in the {len(frames)} neutral frames",
            )
        bone = _unit_mean(bones[spec.joint])
        second = None
        if spec.bend_child is not None:
            child = next(s for s in LINK_SPECS if s.parent == spec.joint and s.kind == REVOLUTE)
            joint = revolute[child.joint]
            # bone x lower bone = bend_sign * axis for a bend within the limits.
            axis = joint.bend_sign * joint.axis_in_parent
            second = quaternion.unit_vector(axis - np.dot(axis, bone) * bone)
        elif seconds[spec.joint]:
            second = _unit_mean(seconds[spec.joint])
        offset = Rotation.concatenate(offsets[spec.joint]).mean() if offsets[spec.joint] else None
        links[spec.joint] = LinkCalibration(bone, second, offset)
    return JointMapCalibration(MappingProxyType(links), len(frames))


def calibration_frames(
    frames: Sequence[OperatorFrame], config: JointMapConfig | None = None
) -> tuple[OperatorFrame, ...]:
    """The frames of the first `calibration_window_s` seconds (at least the first frame)."""
    config = config or JointMapConfig()
    if not frames:
        return ()
    end_s = frames[0].timestamp_s + config.calibration_window_s
    return tuple(frame for frame in frames if frame.timestamp_s <= end_s)


def _read_only(array: np.ndarray) -> np.ndarray:
    """A read-only float64 copy; an array nothing can write to any more (read-only, and at
    most a view of a read-only array that owns its data) is already one and is kept."""
    if type(array) is np.ndarray and array.dtype == np.float64 and not array.flags.writeable:
        base = array.base
        if base is None or (
            type(base) is np.ndarray and not base.flags.writeable and base.base is None
        ):
            return array
    array = np.array(array, dtype=np.float64)
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class ReferencePose:
    """The character's reference pose from one operator frame (or interpolated/filtered).

    Attributes:
        timestamp_s: the operator frame's time [s].
        root_position_in_world_m: (3,) the operator's PELVIS [m], operator scale (section 5.3
            scales it to the character).
        root_orientation_in_world_xyzw: (4,) the character's root link orientation (PyBullet
            base convention, see the module docstring).
        joint_rotations_xyzw: spherical joint name -> (4,) child relative to parent, in
            PyBullet's joint frame (what `CharacterState.joint_positions` holds).
        joint_angles_rad: revolute joint name -> angle [rad] about the URDF axis, in limits.
        hold_s: ``root`` and every joint name -> how long [s] it has held its last good
            value (0 when fresh).
        twist_sources: ``root`` and spherical joint names -> where the twist came from:
            ``orientation``, ``directions`` or ``kept`` (empty for interpolated poses).
    """

    timestamp_s: float
    root_position_in_world_m: np.ndarray
    root_orientation_in_world_xyzw: np.ndarray
    joint_rotations_xyzw: Mapping[str, np.ndarray]
    joint_angles_rad: Mapping[str, float]
    hold_s: Mapping[str, float]
    twist_sources: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "root_position_in_world_m", _read_only(self.root_position_in_world_m)
        )
        object.__setattr__(
            self, "root_orientation_in_world_xyzw", _read_only(self.root_orientation_in_world_xyzw)
        )
        object.__setattr__(
            self,
            "joint_rotations_xyzw",
            MappingProxyType({k: _read_only(v) for k, v in self.joint_rotations_xyzw.items()}),
        )
        object.__setattr__(
            self,
            "joint_angles_rad",
            MappingProxyType({k: float(v) for k, v in self.joint_angles_rad.items()}),
        )
        object.__setattr__(
            self, "hold_s", MappingProxyType({k: float(v) for k, v in self.hold_s.items()})
        )
        object.__setattr__(self, "twist_sources", MappingProxyType(dict(self.twist_sources)))

    @property
    def joint_positions(self) -> dict[str, np.ndarray]:
        """Every actuated joint as `ControlTargets.joint_positions` wants it: quaternion
        xyzw (spherical) or a one-element angle array [rad] (revolute)."""
        positions = dict(self.joint_rotations_xyzw)
        positions |= {name: np.array([angle]) for name, angle in self.joint_angles_rad.items()}
        return positions

    def joint_rotation_in_world_basis(self, name: str) -> Rotation:
        """A joint's rotation relative to its parent in the world basis (any joint)."""
        if name in self.joint_angles_rad:
            raise ValueError(f"{name} is revolute: read joint_angles_rad")
        return from_pybullet_joint_frame(Rotation.from_quat(self.joint_rotations_xyzw[name]))

    def root_rotation_in_world_basis(self) -> Rotation:
        """The root link frame in the world basis (identity: standing facing +x)."""
        return Rotation.from_quat(self.root_orientation_in_world_xyzw) * DEEPMIMIC_TO_WORLD.inv()


class JointMap:
    """Maps operator frames to `ReferencePose`s, one frame at a time (state: the last good
    value of every joint, for holding and for kept twists)."""

    def __init__(
        self,
        model: CharacterModel,
        calibration: JointMapCalibration,
        config: JointMapConfig | None = None,
    ) -> None:
        self.config = config or JointMapConfig()
        self.calibration = calibration
        self._revolute = revolute_specs(model)
        self._orientation_offsets_inverse = {
            name: quaternion.inverse(_quaternion(link.orientation_offset))
            for name, link in calibration.links.items()
            if link.orientation_offset is not None
        }
        # Last good value per joint, world basis: rotations relative to the parent (root:
        # world rotation), angles [rad]; neutral until first seen.
        self._rotations: dict[str, Quaternion] = {
            s.joint: quaternion.IDENTITY for s in LINK_SPECS if s.kind == SPHERICAL
        }
        self._angles: dict[str, float] = {s.joint: 0.0 for s in LINK_SPECS if s.kind == REVOLUTE}
        self._root_position_m = np.full(3, np.nan)
        self._last_good_s: dict[str, float | None] = dict.fromkeys(_SPECS_BY_JOINT)
        self._first_frame_s: float | None = None

    def _link_rotation(
        self,
        frame: OperatorFrame,
        good: np.ndarray,
        spec: LinkSpec,
        parent_rotation: Quaternion,
    ) -> tuple[Quaternion, str]:
        """The link's world rotation (world basis) and where its twist came from."""
        calibration = self.calibration.links[spec.joint]
        bone = quaternion.unit_vector(_direction(frame, spec.bone))
        orientations = frame.orientations_in_world_xyzw
        orientation_joint = spec.orientation_joint
        if (
            calibration.orientation_offset is not None
            and orientations is not None
            and good[orientation_joint]
            and np.isfinite(orientations[orientation_joint]).all()
        ):
            # O = R M: the source's orientation, its convention removed by the calibration.
            reference = quaternion.compose(
                quaternion.normalized(tuple(orientations[orientation_joint].tolist())),
                self._orientation_offsets_inverse[spec.joint],
            )
            source = TWIST_FROM_ORIENTATION
        else:
            second = None
            if spec.bend_child is not None and good[spec.bend_child]:
                second = _bend_normal(frame, spec, self.config.min_bend_sine)
                # A limb bent against its joint (a hyperextended knee) flips the plane normal,
                # which would read as a half-turn of the thigh: keep the side nearer the
                # previous twist (hips and shoulders turn far less than 90 deg per frame).
                kept = quaternion.compose(parent_rotation, self._rotations[spec.joint])
                if (
                    second is not None
                    and second.dot(quaternion.apply(kept, calibration.second_in_link)) < 0
                ):
                    second = -second
            else:
                pair = next((p for p in spec.second_pairs if good[list(p)].all()), None)
                if pair is not None:
                    second = _direction(frame, pair)
                    if (
                        quaternion.vector_norm(
                            quaternion.cross(quaternion.unit_vector(second), bone)
                        )
                        < self.config.min_bend_sine
                    ):
                        second = None
            if second is not None and calibration.second_in_link is not None:
                return (
                    _two_directions_quaternion(
                        calibration.bone_in_link, calibration.second_in_link, bone, second
                    ),
                    TWIST_FROM_DIRECTIONS,
                )
            reference = quaternion.compose(parent_rotation, self._rotations[spec.joint])
            source = TWIST_KEPT
        swing = _swing_quaternion(quaternion.apply(reference, calibration.bone_in_link), bone)
        return quaternion.compose(swing, reference), source

    def map(self, frame: OperatorFrame) -> ReferencePose:
        """The reference pose for one operator frame (frames in time order)."""
        good = _good(frame, self.config)
        world: dict[str, Quaternion] = {}
        sources: dict[str, str] = {}
        hold_s: dict[str, float] = {}
        t_s = frame.timestamp_s
        if self._first_frame_s is None:
            self._first_frame_s = t_s
        if good[Joint.PELVIS]:
            self._root_position_m = frame.positions_in_world_m[Joint.PELVIS].copy()
        for spec in LINK_SPECS:
            parent = quaternion.IDENTITY if spec.parent is None else world[spec.parent]
            needed = list(spec.bone)
            if spec.kind == REVOLUTE:
                needed += list(_SPECS_BY_JOINT[spec.parent].bone)
            fresh = bool(good[needed].all())
            if fresh:
                self._last_good_s[spec.joint] = t_s
            if spec.kind == REVOLUTE:
                joint = self._revolute[spec.joint]
                if fresh:
                    angle = signed_angle_about_axis_rad(
                        quaternion.apply(parent, self.calibration.links[spec.joint].bone_in_link),
                        _direction(frame, spec.bone),
                        quaternion.apply(parent, joint.axis_in_parent),
                    )
                    # np.clip's value (max, then min) without its array dispatch.
                    self._angles[spec.joint] = float(
                        min(max(angle, joint.lower_rad), joint.upper_rad)
                    )
                world[spec.joint] = quaternion.compose(
                    parent, quaternion.from_rotvec(self._angles[spec.joint] * joint.axis_in_parent)
                )
            else:
                if fresh:
                    rotation, sources[spec.joint] = self._link_rotation(frame, good, spec, parent)
                    self._rotations[spec.joint] = quaternion.compose(
                        quaternion.inverse(parent), rotation
                    )
                else:
                    sources[spec.joint] = TWIST_KEPT
                world[spec.joint] = quaternion.compose(parent, self._rotations[spec.joint])
            # A joint never seen holds the neutral pose since the first frame.
            last_s = self._last_good_s[spec.joint]
            hold_s[spec.joint] = t_s - (self._first_frame_s if last_s is None else last_s)
        return ReferencePose(
            timestamp_s=t_s,
            root_position_in_world_m=self._root_position_m,
            root_orientation_in_world_xyzw=character_root_quaternion(world[ROOT]),
            joint_rotations_xyzw={
                name: to_pybullet_joint_quaternion(rotation)
                for name, rotation in self._rotations.items()
                if name != ROOT
            },
            joint_angles_rad=dict(self._angles),
            hold_s=hold_s,
            twist_sources=sources,
        )
