"""Section 5.3: style-based pose optimisation of the lower body.

The human lower body is two inverted pendulums (IPM) from the ankles to the pelvis; the
character's pelvis is placed on its own ankles by the same proportions (eq 9, 10), then each
leg is solved by a 2-D IK in the plane of the operator's leg normal N, and the feet are set
level (in contact) and twisted by the operator's ankle twist T.

Rotations are computed on Python-float quaternion tuples (`processing.quaternion`), which
repeat scipy's `Rotation` arithmetic to the bit at a fraction of its per-call cost; every
``Rotation.from_quat`` the maths implies is kept as a `quaternion.normalized` call, so the
results are those of the scipy formulation. Public functions still take and return arrays.

Joint conventions (see `motion.geometry` for the pelvis frame and rest pose):
- hip rotation: thigh frame relative to the pelvis frame, quaternion [x, y, z, w]; in the rest
  pose (identity) the thigh points along -Z and the knee axis is +Y.
- knee: revolute about the thigh frame's +Y axis, which is the leg-plane normal N (pointing to
  the body's left for a knee bent forward). Positive knee flexion rotates the shank about +N,
  which swings the ankle backward: flexion is in [0, pi], 0 is the straight leg.
- shank (lower-leg) frame: thigh frame rotated by the knee flexion about +Y; +Z runs from the
  ankle up to the knee, +X is the knee's forward direction.
- foot frame: +X toward the toes, +Z up from the sole; equal to the shank frame in the rest
  pose, so the ankle rotation is the foot frame relative to the shank frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from styleteleop.motion.geometry import LegGeometry
from styleteleop.processing import quaternion
from styleteleop.processing.quaternion import Quaternion, cross, unit_vector, vector_norm

# `cross`, `vector_norm`, `unit_vector` repeat np.cross's and np.linalg.norm's arithmetic on
# (3,) ndarrays without their per-call overhead (~15 us for one np.cross): bit-identical.
WORLD_UP = np.array([0.0, 0.0, 1.0])
_DOWN = np.array([0.0, 0.0, -1.0])
_FOOT_TOES = np.array([1.0, 0.0, 0.0])  # the foot frame's +X
_FOOT_LEFT = np.array([0.0, 1.0, 0.0])  # the foot frame's +Y
# Below this length a direction is not defined (1 µm, or a sine of 1e-6 for unit vectors).
DEGENERATE_LENGTH = 1e-6


def read_only_vector(vector: np.ndarray) -> np.ndarray:
    """A float64 copy that cannot be written to (values handed between stages are immutable)."""
    vector = np.array(vector, dtype=np.float64, copy=True)
    vector.flags.writeable = False
    return vector


def _horizontal(vector: np.ndarray) -> np.ndarray:
    return np.array([vector[0], vector[1], 0.0])


def _from_quat(q: np.ndarray) -> Quaternion:
    """``Rotation.from_quat(q)`` as a float tuple (it normalises)."""
    return quaternion.normalized(tuple(q.tolist()))


def _frame_from_x_and_z(x_axis: np.ndarray, z_axis: np.ndarray) -> Quaternion:
    """Right-handed frame with the given +Z and +X re-orthogonalised against it."""
    z_axis = unit_vector(z_axis)
    x_axis = unit_vector(x_axis - np.dot(x_axis, z_axis) * z_axis)
    # Orthonormal columns by construction: scipy's orthogonality repair would not fire.
    return quaternion.from_columns(x_axis, cross(z_axis, x_axis), z_axis)


def character_pelvis_height_m(
    operator_pelvis_height_m: float, character_leg_length_m: float, operator_leg_length_m: float
) -> float:
    """Eq 9: the character's pelvis height over its support, h_C = (H_C / H_H) * h_H.

    The paper calls h_C, h_H "the height of character's and human's lower-body" and H_C, H_H
    "the given height of character and human model". This project reads H as the lower
    body's size, the leg length (hip to knee to ankle), and h as the hip line's height over
    the support ankles: the two IPMs of section 5.3 run from the ankles to the pelvis. Read as
    statures (1.62 / 1.75), eq 9 put a standing 1.75 m operator's character 8.5 cm below its
    own standing hip height: the operator's legs are 49 % of their stature, the character's
    54 %, and the legs had to bend 60 degrees to reach the target (README, "Deviations").

    Args:
        operator_pelvis_height_m: h_H, the operator's hip line above their support ankles [m].
        character_leg_length_m: H_C, the character's thigh + shank [m].
        operator_leg_length_m: H_H, the operator's thigh + shank [m].
    """
    if not (character_leg_length_m > 0 and operator_leg_length_m > 0):
        raise ValueError("leg lengths must be positive")
    return float(character_leg_length_m / operator_leg_length_m * operator_pelvis_height_m)


def pelvis_fraction_between_ankles(
    operator_pelvis_in_world_m: np.ndarray,
    operator_left_ankle_in_world_m: np.ndarray,
    operator_right_ankle_in_world_m: np.ndarray,
) -> float:
    """Eq 10's ratio: where the operator's pelvis sits between the ankles, 0 = left, 1 = right.

    d_l and d_r are the horizontal lengths of the two IPMs (pelvis to left / right ankle, in
    the ground plane) and the ratio is d_l / (d_l + d_r). The paper prints d_l / d_r, which
    puts the pelvis on the right ankle in a symmetric stance (d_l = d_r) and beyond it when
    d_l > d_r. d_l / (d_l + d_r) keeps the pelvis between the ankles at the human's
    proportion; it is the printed formula with d_rH read as the left-to-right ankle distance
    when the pelvis lies on the ankle line. The pelvis's offset off that line is not kept.
    Lengths rather than per-axis components make it independent of the heading and finite
    when the ankles share an x or y coordinate. Both ankles under the pelvis give 0.5.
    """
    distance_left_m = vector_norm(
        _horizontal(operator_pelvis_in_world_m - operator_left_ankle_in_world_m)
    )
    distance_right_m = vector_norm(
        _horizontal(operator_pelvis_in_world_m - operator_right_ankle_in_world_m)
    )
    total_m = distance_left_m + distance_right_m
    if total_m < DEGENERATE_LENGTH:
        return 0.5
    return float(distance_left_m / total_m)


def character_pelvis_horizontal_position_m(
    character_left_ankle_in_world_m: np.ndarray,
    character_right_ankle_in_world_m: np.ndarray,
    pelvis_fraction: float,
) -> np.ndarray:
    """Eq 10: the character's pelvis (x, y) [m, world] on its ankles at the operator's fraction.

    p_p = p_al + (p_ar - p_al) * d_l / (d_l + d_r), the same fraction on x and y; see
    `pelvis_fraction_between_ankles` for the fraction and why it deviates from the print.
    """
    left_xy = np.asarray(character_left_ankle_in_world_m, dtype=np.float64)[:2]
    right_xy = np.asarray(character_right_ankle_in_world_m, dtype=np.float64)[:2]
    return left_xy + (right_xy - left_xy) * pelvis_fraction


def single_stance_pelvis_horizontal_position_m(
    character_stance_ankle_in_world_m: np.ndarray,
    operator_pelvis_in_world_m: np.ndarray,
    operator_stance_ankle_in_world_m: np.ndarray,
    character_per_operator_scale: float,
) -> np.ndarray:
    """The character's pelvis (x, y) [m, world] in single stance: the stance IPM, scaled.

    The paper gives eq 10 for two fixed ankles. In single stance the swing ankle is not fixed
    and passes under the pelvis (d_swing -> 0), which would drag eq 10's pelvis over the swing
    foot; instead the stance leg's IPM is retargeted alone: the operator's pelvis-from-stance-
    ankle offset, scaled by H_C / H_H (eq 9's ratio), from the character's stance ankle.
    """
    offset_m = _horizontal(operator_pelvis_in_world_m - operator_stance_ankle_in_world_m)[:2]
    stance_xy = np.asarray(character_stance_ankle_in_world_m, dtype=np.float64)[:2]
    return stance_xy + character_per_operator_scale * offset_m


class LegChain(NamedTuple):
    """Forward kinematics of one leg, all in the world frame."""

    knee_position_in_world_m: np.ndarray
    ankle_position_in_world_m: np.ndarray
    thigh_orientation_in_world_xyzw: np.ndarray
    shank_orientation_in_world_xyzw: np.ndarray


def leg_forward_kinematics(
    hip_position_in_world_m: np.ndarray,
    pelvis_orientation_in_world_xyzw: np.ndarray,
    hip_rotation_in_pelvis_xyzw: np.ndarray,
    knee_flexion_rad: float,
    thigh_length_m: float,
    shank_length_m: float,
) -> LegChain:
    """Knee and ankle positions and the thigh and shank orientations (module conventions)."""
    thigh = quaternion.compose(
        _from_quat(np.asarray(pelvis_orientation_in_world_xyzw, dtype=np.float64)),
        _from_quat(np.asarray(hip_rotation_in_pelvis_xyzw, dtype=np.float64)),
    )
    shank = quaternion.compose(thigh, quaternion.from_rotvec((0.0, knee_flexion_rad, 0.0)))
    knee = np.asarray(
        hip_position_in_world_m, dtype=np.float64
    ) + thigh_length_m * quaternion.apply(thigh, _DOWN)
    ankle = knee + shank_length_m * quaternion.apply(shank, _DOWN)
    return LegChain(knee, ankle, np.array(thigh), np.array(shank))


@dataclass(frozen=True)
class LegIkSolution:
    """A 2-D leg IK solution.

    Attributes:
        hip_rotation_in_pelvis_xyzw: (4,) thigh frame relative to the pelvis frame.
        knee_flexion_rad: knee angle about the leg normal, 0 straight, positive bends forward.
        reached: False when the target was out of reach and the leg was clamped straight
            (too far) or fully folded (too close).
        plane_normal_in_world: (3,) the unit normal actually used: N made perpendicular to
            the hip-to-ankle line.
        chain: the forward kinematics of the solution.
    """

    hip_rotation_in_pelvis_xyzw: np.ndarray
    knee_flexion_rad: float
    reached: bool
    plane_normal_in_world: np.ndarray
    chain: LegChain

    def __post_init__(self) -> None:
        for name in ("hip_rotation_in_pelvis_xyzw", "plane_normal_in_world"):
            object.__setattr__(self, name, read_only_vector(getattr(self, name)))


def solve_leg_ik(
    hip_position_in_world_m: np.ndarray,
    target_ankle_in_world_m: np.ndarray,
    pelvis_orientation_in_world_xyzw: np.ndarray,
    plane_normal_in_world: np.ndarray,
    thigh_length_m: float,
    shank_length_m: float,
) -> LegIkSolution:
    """Section 5.3: the leg IK reduced to 2-D in the plane whose normal is N (after [8]).

    The leg plane contains the hip-to-ankle line and is normal to N (N made perpendicular to
    that line); within it the knee goes to the side N selects: thigh x shank points along +N,
    so with N toward the body's left the knee bends forward. That makes the solution unique.
    An unreachable target is clamped along the hip-to-target line to the straight (or fully
    folded) leg and `reached` is False.

    Raises:
        ValueError: N is parallel to the hip-to-ankle line (no plane is defined).
    """
    pelvis = _from_quat(np.asarray(pelvis_orientation_in_world_xyzw, dtype=np.float64))
    hip = np.asarray(hip_position_in_world_m, dtype=np.float64)
    to_target = np.asarray(target_ankle_in_world_m, dtype=np.float64) - hip
    distance_m = float(vector_norm(to_target))
    # A target on the hip centre has no direction: reach straight down the pelvis.
    direction = (
        to_target / distance_m
        if distance_m > DEGENERATE_LENGTH
        else quaternion.apply(pelvis, -WORLD_UP)
    )
    normal = np.asarray(plane_normal_in_world, dtype=np.float64)
    normal = normal - np.dot(normal, direction) * direction
    if vector_norm(normal) < DEGENERATE_LENGTH:
        raise ValueError("leg plane normal is parallel to the hip-to-ankle line")
    normal = unit_vector(normal)

    longest_m = thigh_length_m + shank_length_m
    shortest_m = abs(thigh_length_m - shank_length_m)
    reach_m = min(max(distance_m, shortest_m), longest_m)
    reached = abs(reach_m - distance_m) <= 1e-12

    # Law of cosines: interior knee angle, and the thigh's angle off the hip-to-ankle line.
    cos_interior = (thigh_length_m**2 + shank_length_m**2 - reach_m**2) / (
        2.0 * thigh_length_m * shank_length_m
    )
    # np.clip's value (max, then min) on a scalar, without its array dispatch (~4 us a call).
    knee_flexion_rad = float(np.pi - np.arccos(min(max(cos_interior, -1.0), 1.0)))
    if reach_m > DEGENERATE_LENGTH:
        cos_thigh = (thigh_length_m**2 + reach_m**2 - shank_length_m**2) / (
            2.0 * thigh_length_m * reach_m
        )
        thigh_angle_rad = float(np.arccos(min(max(cos_thigh, -1.0), 1.0)))
    else:  # equal segments folded onto the hip: the thigh is perpendicular to the line
        thigh_angle_rad = np.pi / 2.0
    knee_forward = cross(direction, normal)
    thigh_direction = np.cos(thigh_angle_rad) * direction + np.sin(thigh_angle_rad) * knee_forward
    # Orthonormal columns (normal is a unit vector normal to the unit thigh direction).
    thigh = quaternion.from_columns(cross(normal, -thigh_direction), normal, -thigh_direction)
    hip_rotation = np.array(quaternion.compose(quaternion.inverse(pelvis), thigh))
    chain = leg_forward_kinematics(
        hip, np.array(pelvis), hip_rotation, knee_flexion_rad, thigh_length_m, shank_length_m
    )
    return LegIkSolution(hip_rotation, knee_flexion_rad, reached, normal, chain)


def foot_orientation_in_world_xyzw(
    shank_orientation_in_world_xyzw: np.ndarray, ankle_twist_rad: float, level_with_ground: bool
) -> np.ndarray:
    """Section 5.3: the foot orientation from the ankle twist T, level when in contact.

    The foot is the shank frame twisted by T about the lower-leg axis (+Z of the shank frame,
    ankle to knee; positive T turns the toes to the body's left, the sign of
    `features.ankle_twist_rad`). In contact the foot is then laid flat: its +Z is the world
    up and its +X the twisted toe direction projected on the ground.
    """
    twisted = quaternion.compose(
        _from_quat(np.asarray(shank_orientation_in_world_xyzw, dtype=np.float64)),
        quaternion.from_rotvec((0.0, 0.0, ankle_twist_rad)),
    )
    if not level_with_ground:
        return np.array(twisted)
    toes = _horizontal(quaternion.apply(twisted, _FOOT_TOES))
    if vector_norm(toes) < DEGENERATE_LENGTH:
        # Toes straight up or down: the foot's left axis still gives the heading.
        toes = cross(quaternion.apply(twisted, _FOOT_LEFT), WORLD_UP)
    return flat_foot_orientation_in_world_xyzw(toes)


def flat_foot_orientation_in_world_xyzw(toes_in_world: np.ndarray) -> np.ndarray:
    """A foot flat on the ground (+Z the world up) with its +X along the horizontal part of
    ``toes_in_world`` (any length, not vertical)."""
    toes = _horizontal(np.asarray(toes_in_world, dtype=np.float64))
    if vector_norm(toes) < DEGENERATE_LENGTH:
        raise ValueError(f"toe direction {toes_in_world} has no horizontal part")
    return np.array(_frame_from_x_and_z(toes, WORLD_UP))


def ankle_rotation_xyzw(
    shank_orientation_in_world_xyzw: np.ndarray, foot_orientation_in_world_xyzw: np.ndarray
) -> np.ndarray:
    """Section 5.3: the ankle joint rotation, the quaternion difference shank^-1 * foot."""
    shank = _from_quat(np.asarray(shank_orientation_in_world_xyzw, dtype=np.float64))
    foot = _from_quat(np.asarray(foot_orientation_in_world_xyzw, dtype=np.float64))
    return np.array(quaternion.compose(quaternion.inverse(shank), foot))


def pelvis_height_reaching_ankles_m(
    pelvis_xy_in_world_m: np.ndarray,
    pelvis_orientation_in_world_xyzw: np.ndarray,
    legs_and_ankles: list[tuple[LegGeometry, np.ndarray]],
    max_extension: float,
) -> float:
    """The highest pelvis z [m, world] at which every given planted ankle is within reach.

    Section 5.3 asks for a pose the character can reach: a planted foot whose hip is further
    than the leg's length cannot be reached, its knee is locked straight and the foot hangs
    off the ground. Each leg may stretch to ``max_extension`` x (thigh + shank); the hip is
    the pelvis pose's (`hip_position_in_world_m`). A leg whose ankle is further than that
    horizontally bounds nothing (-inf would bury the pelvis): the caller's minimum applies.
    """
    highest = math.inf
    for leg, ankle in legs_and_ankles:
        hip_at_zero = hip_position_in_world_m(
            np.array([pelvis_xy_in_world_m[0], pelvis_xy_in_world_m[1], 0.0]),
            pelvis_orientation_in_world_xyzw,
            leg,
        )
        reach = max_extension * (leg.thigh_length_m + leg.shank_length_m)
        horizontal = math.hypot(ankle[0] - hip_at_zero[0], ankle[1] - hip_at_zero[1])
        if horizontal < reach:
            highest = min(
                highest, float(ankle[2]) + math.sqrt(reach**2 - horizontal**2) - hip_at_zero[2]
            )
    return highest


def hip_position_in_world_m(
    pelvis_position_in_world_m: np.ndarray,
    pelvis_orientation_in_world_xyzw: np.ndarray,
    leg: LegGeometry,
) -> np.ndarray:
    """The hip joint centre [m, world] from the pelvis pose and the leg's hip offset."""
    offset = quaternion.apply(
        _from_quat(np.asarray(pelvis_orientation_in_world_xyzw, dtype=np.float64)),
        np.array(leg.hip_offset_in_pelvis_m),
    )
    return np.asarray(pelvis_position_in_world_m, dtype=np.float64) + offset
