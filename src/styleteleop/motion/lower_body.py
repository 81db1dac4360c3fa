"""Section 5.3 assembled: the optimised lower-body pose for one control tick.

Pelvis from eq 9 (height over the support ankles) and eq 10 (horizontal, in DS) on the
character's current ankles;
each leg by the 2-D IK in the operator's leg plane N; each foot twisted by T and level with
the ground when its state puts it in contact. The pelvis orientation is an input: section
5.4 sets it (`balance.root_orientation_from_heading_xyzw`), and the hip angles are relative
to it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from styleteleop.capture.joints import Joint
from styleteleop.motion.features import StyleFeatures
from styleteleop.motion.geometry import LowerBodyGeometry, Side
from styleteleop.motion.pose import (
    ankle_rotation_xyzw,
    character_pelvis_height_m,
    character_pelvis_horizontal_position_m,
    flat_foot_orientation_in_world_xyzw,
    foot_orientation_in_world_xyzw,
    hip_position_in_world_m,
    pelvis_fraction_between_ankles,
    pelvis_height_reaching_ankles_m,
    read_only_vector,
    single_stance_pelvis_horizontal_position_m,
    solve_leg_ik,
)
from styleteleop.motion.stance import StanceState

_ANKLE = {Side.LEFT: Joint.ANKLE_LEFT, Side.RIGHT: Joint.ANKLE_RIGHT}


@dataclass(frozen=True)
class LegTarget:
    """The optimised joint targets of one leg.

    Attributes:
        hip_rotation_in_pelvis_xyzw: (4,) thigh relative to the pelvis frame.
        knee_flexion_rad: knee angle, positive bends the knee forward (`motion.pose`).
        ankle_rotation_xyzw: (4,) foot relative to the shank frame.
        ankle_target_in_world_m: (3,) where the IK was asked to put the ankle [m].
        reached: the IK reached the target (False: clamped straight or folded).
    """

    hip_rotation_in_pelvis_xyzw: np.ndarray
    knee_flexion_rad: float
    ankle_rotation_xyzw: np.ndarray
    ankle_target_in_world_m: np.ndarray
    reached: bool

    def __post_init__(self) -> None:
        for name in (
            "hip_rotation_in_pelvis_xyzw",
            "ankle_rotation_xyzw",
            "ankle_target_in_world_m",
        ):
            object.__setattr__(self, name, read_only_vector(getattr(self, name)))


@dataclass(frozen=True)
class LowerBodyPose:
    """The optimised lower body: pelvis pose [m, world] and both legs."""

    pelvis_position_in_world_m: np.ndarray
    pelvis_orientation_in_world_xyzw: np.ndarray
    left: LegTarget
    right: LegTarget

    def __post_init__(self) -> None:
        for name in ("pelvis_position_in_world_m", "pelvis_orientation_in_world_xyzw"):
            object.__setattr__(self, name, read_only_vector(getattr(self, name)))

    def leg(self, side: Side) -> LegTarget:
        return self.left if side is Side.LEFT else self.right


def optimise_lower_body_pose(
    stance: StanceState,
    operator_positions_in_world_m: np.ndarray,
    operator_features: StyleFeatures,
    operator_leg_length_m: float,
    character: LowerBodyGeometry,
    character_ankles_in_world_m: dict[Side, np.ndarray],
    character_ground_height_m: float,
    pelvis_orientation_in_world_xyzw: np.ndarray,
    min_pelvis_height_m: float = 0.0,
    planted_toes_in_world: dict[Side, np.ndarray] | None = None,
    pelvis_shift_in_world_m: np.ndarray | None = None,
    swing_ankle_shift_in_world_m: np.ndarray | None = None,
    max_leg_extension: float | None = None,
    current_shank_orientations_in_world_xyzw: dict[Side, np.ndarray] | None = None,
    single_stance_pelvis_xy_in_world_m: np.ndarray | None = None,
) -> LowerBodyPose:
    """Section 5.3: a lower-body pose the character can reach that keeps the operator's style.

    Feet in contact (by `stance`) keep the character's current ankle x, y at the height of a
    flat foot on the ground; a swing
    ankle goes where the operator's is relative to the pelvis, scaled by H_C / H_H (the leg
    lengths) and kept at least `ankle_height_m` above the ground. In single stance the pelvis
    follows the stance leg's IPM (`single_stance_pelvis_horizontal_position_m`), in DS eq 10.
    Its height is eq 9 on the IPMs: the operator's hip line over their support ankles (the
    stance ankle, or the mean of both in DS), scaled, over the character's support ankles.

    Args:
        stance: the character's state from the stance FSM.
        operator_positions_in_world_m: (32, 3) operator joints [m, operator world, Z up].
        operator_features: F of the same frame.
        operator_leg_length_m: H_H, the operator's thigh + shank [m] (section 4.2, eq 1).
        character: the character's leg geometry (H_C is its `leg_length_m`).
        character_ankles_in_world_m: the character's current ankle positions [m, world].
        character_ground_height_m: the character's ground z [m].
        pelvis_orientation_in_world_xyzw: the desired root orientation (section 5.4).
        min_pelvis_height_m: the pelvis is not put lower than this over the ground [m].
        planted_toes_in_world: per side, the toe direction [world] a foot in contact was
            planted with; such a foot is laid flat along it instead of twisted by T (a foot
            on the ground turns only by sliding, so the operator's T steers only a swing
            foot, as 5.3 keeps a planted ankle where it stands).
    """
    operator = np.asarray(operator_positions_in_world_m, dtype=np.float64)
    scale = character.leg_length_m / operator_leg_length_m
    operator_pelvis = operator[Joint.PELVIS]
    support = [stance.swing_side.other] if stance.swing_side is not None else list(Side)
    # The operator's lower body stands on their lowest ankle: in DS both ankles are down (the
    # mean of the two, the paper's), but while the character still has both feet down during
    # a weight shift the operator may already lift one, which must not sink the pelvis.
    operator_support_z = (
        min(operator[_ANKLE[side], 2] for side in support)
        if stance is StanceState.DOUBLE_STANCE
        else operator[_ANKLE[support[0]], 2]
    )
    # A foot in contact belongs on the ground: its ankle keeps its x, y (the paper's "fixed by
    # the current pose") at the height of a flat foot, so a foot the FSM puts down but that
    # hovers is brought down rather than held in the air.
    grounded = {
        side: np.array(
            [
                character_ankles_in_world_m[side][0],
                character_ankles_in_world_m[side][1],
                character_ground_height_m + character.leg(side).ankle_height_m,
            ]
        )
        for side in Side
    }
    # np.mean's value (the sum in order over the count) without its dispatch.
    character_support_z = sum(grounded[side][2] for side in support) / len(support)
    operator_hip_line_z = 0.5 * (operator[Joint.HIP_LEFT, 2] + operator[Joint.HIP_RIGHT, 2])
    pelvis_z = (
        character_support_z
        + character_pelvis_height_m(
            operator_hip_line_z - operator_support_z,
            character.leg_length_m,
            operator_leg_length_m,
        )
        + character.hip_line_below_pelvis_m
    )
    pelvis_z = max(pelvis_z, character_ground_height_m + min_pelvis_height_m)
    if stance is StanceState.DOUBLE_STANCE:
        fraction = pelvis_fraction_between_ankles(
            operator_pelvis, operator[Joint.ANKLE_LEFT], operator[Joint.ANKLE_RIGHT]
        )
        pelvis_xy = character_pelvis_horizontal_position_m(
            character_ankles_in_world_m[Side.LEFT],
            character_ankles_in_world_m[Side.RIGHT],
            fraction,
        )
    else:
        stance_side = stance.swing_side.other
        pelvis_xy = single_stance_pelvis_horizontal_position_m(
            character_ankles_in_world_m[stance_side],
            operator_pelvis,
            operator[_ANKLE[stance_side]],
            scale,
        )
    if pelvis_shift_in_world_m is not None:
        pelvis_xy = np.asarray(pelvis_xy) + np.asarray(pelvis_shift_in_world_m)[:2]
    # The swing ankle goes where the operator's is from this pelvis (so from the stance
    # ankle, by the operator's scaled step), also when the legs reach from another pelvis.
    swing_reference_pelvis_xy = np.array(pelvis_xy, dtype=np.float64)
    if stance is not StanceState.DOUBLE_STANCE and single_stance_pelvis_xy_in_world_m is not None:
        pelvis_xy = np.asarray(single_stance_pelvis_xy_in_world_m, dtype=np.float64)[:2]
    if max_leg_extension is not None:
        planted = [
            (character.leg(side), grounded[side]) for side in Side if stance.in_contact(side)
        ]
        reachable_z = pelvis_height_reaching_ankles_m(
            pelvis_xy, pelvis_orientation_in_world_xyzw, planted, max_leg_extension
        )
        pelvis_z = max(min(pelvis_z, reachable_z), character_ground_height_m + min_pelvis_height_m)
    pelvis_position = np.array([pelvis_xy[0], pelvis_xy[1], pelvis_z])

    legs = {}
    for side in Side:
        leg = character.leg(side)
        in_contact = stance.in_contact(side)
        if in_contact:
            ankle_target = grounded[side]
        else:
            ankle_target = pelvis_position + scale * (operator[_ANKLE[side]] - operator_pelvis)
            ankle_target[:2] += swing_reference_pelvis_xy - pelvis_position[:2]
            if swing_ankle_shift_in_world_m is not None:
                ankle_target[:2] += np.asarray(swing_ankle_shift_in_world_m)[:2]
            ankle_target[2] = max(ankle_target[2], character_ground_height_m + leg.ankle_height_m)
        solution = solve_leg_ik(
            hip_position_in_world_m(pelvis_position, pelvis_orientation_in_world_xyzw, leg),
            ankle_target,
            pelvis_orientation_in_world_xyzw,
            operator_features.leg_plane_normal(side),
            leg.thigh_length_m,
            leg.shank_length_m,
        )
        shank = solution.chain.shank_orientation_in_world_xyzw
        planted_toes = (planted_toes_in_world or {}).get(side)
        if in_contact and planted_toes is not None:
            foot = flat_foot_orientation_in_world_xyzw(planted_toes)
        else:
            foot = foot_orientation_in_world_xyzw(
                shank, operator_features.ankle_twist_rad(side), level_with_ground=in_contact
            )
        if in_contact and current_shank_orientations_in_world_xyzw is not None:
            shank = current_shank_orientations_in_world_xyzw[side]
        legs[side] = LegTarget(
            hip_rotation_in_pelvis_xyzw=solution.hip_rotation_in_pelvis_xyzw,
            knee_flexion_rad=solution.knee_flexion_rad,
            ankle_rotation_xyzw=ankle_rotation_xyzw(shank, foot),
            ankle_target_in_world_m=ankle_target,
            reached=solution.reached,
        )
    return LowerBodyPose(
        pelvis_position, pelvis_orientation_in_world_xyzw, legs[Side.LEFT], legs[Side.RIGHT]
    )
