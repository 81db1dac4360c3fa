"""Section 5.4: the balance strategy (SIMBICON-style modulation of the root and hips)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from styleteleop.motion.interpolation import slerp


@dataclass(frozen=True)
class BalanceStrategyConfig:
    """Section 5.4 parameters.

    Attributes:
        stance_hip_weight_w0: eq 11's w_0 in [0, 1]: 1 tracks the reference stance hip,
            0 keeps the current one. The paper gives no value; 0.5 (halfway on the sphere)
            is this project's default until a measurement says otherwise.
        swing_position_gain_cd: eq 12's c_d [rad/m]; 0 as in the paper's experiments (§7.2).
        swing_velocity_gain_cv: eq 12's c_v [rad s/m]; 0 as in the paper's experiments.
        single_stance_com_margin_m: in single stance the COM target is kept at least this far
            inside the stance sole (`com_target_inside_sole_in_world_m`); 0 turns it off.
            The sole is 0.09 m wide, so 0.03 m keeps the target within 0.015 m of the
            sole's centre line. Measured (round 11, the synthetic one-leg operator: weight
            shift at 1.5-2.5 s, right leg up from 3.4 s; 1.55/1.75/1.95 m): held 20 s clean,
            margin 0 / 0.01 / 0.02 / 0.03 falls only at 1.95 m, at 12.0 / 11.5 / 16.8 s /
            never (the target sat ~0.03 m inside the ankle, ~0.015 m from the inner edge,
            and the COM crept over that edge); 8 s with the default noise, seeds 0-2: 7/9,
            8/9 (0.02), 8/9 (0.03) stand; clip:walk 5 s mean fall 2.26 / 1.97 / 2.15 s.
        capture_point_step_gain: in [0, 1]; above 0 it replaces eq 12 by
            `capture_point_step_shift_m` times this gain (the swing foot put where the
            operator's lands relative to their capture point). Opt-in, measured worse (session
            3, clip:walk 5 s, 3 heights x seeds 0-2, with the stepping settings of
            `MotionConfig.lift_off_criterion`): mean fall 2.09 s without, 1.82 s at 0.5,
            1.58 s at 1; eq 12's c_d/c_v 0.5/0.3 and 0/0.5 gave 1.88/1.85 s against 2.45 s.
        step_length_scale: in (0, 1]; below 1 the swing ankle lands this fraction of the
            operator's scaled step from the stance ankle (a shorter step than the operator's:
            a style change, for a character that walks slower than its operator). Opt-in;
            measured (session 3, `styleteleop bench walk-grid`, clip:walk 5 s, 3 heights x
            seeds 0-2 / 3-5, mean fall): 1.0 1.74 / 1.43 s, 0.8 1.76 s, 0.7 2.16 / 1.71 s,
            0.6 2.04 s, 0.5 1.88 s: about 0.3 s longer at 0.6-0.7, not enough to make it the
            default at the cost of the operator's step.
        com_support_ahead_of_ankle_m: opt-in (0, the paper's map: the ankle). The motion
            stage's COM target (section 6.3's IPM/LIPM map, `com_on_support_in_world_m`; the
            input fallback's standing target stays between the feet) is built on a point this
            far ahead of each support ankle along its foot (`com_support_point_in_world_m`)
            instead of on the ankle, in [0, 0.1] m. The virtual operators stand with their COM
            over their ankles, and this character's heel is only 4.35 cm behind its ankle (the
            sole's centre 4.5 cm ahead): a small backward drift tips its feet onto their heels.
            The weight shift before a lift-off still aims over the ankle. Measured at 0.03 m
            against 0 (session 7; `styleteleop bench walk-grid SOURCE --variant
            ahead:motion.balance.com_support_ahead_of_ankle_m=0.03`, 3 heights x seeds 0-2):
            clip:walk 5 s 2.30 / 1.98 s, clip:one-leg 20 s 16.79 / 14.79 s (5 of 9 stand
            both), clip:stand 20 s 9 / 8 of 9 stand, clip:march 12 s 4.82 / 4.59 s; the
            operators scenario's 7-height squat sweep 6 / 5 of 7. But `styleteleop bench falls
            --recordings ../shared/eval/dev --set ...` gives clip:kick 0.84-1.19 s against
            1.47-1.81 s and the walk's max sync delay 0.452 s against 0.053 s: not the default.
    """

    stance_hip_weight_w0: float = 0.5
    swing_position_gain_cd: float = 0.0
    swing_velocity_gain_cv: float = 0.0
    single_stance_com_margin_m: float = 0.03
    capture_point_step_gain: float = 0.0
    step_length_scale: float = 1.0
    com_support_ahead_of_ankle_m: float = 0.0

    def __post_init__(self) -> None:
        if not (0.0 <= self.stance_hip_weight_w0 <= 1.0):
            raise ValueError(
                f"stance_hip_weight_w0 must be in [0, 1], got {self.stance_hip_weight_w0}"
            )
        if not 0.0 <= self.single_stance_com_margin_m < 0.045:
            raise ValueError(
                "single_stance_com_margin_m must be in [0, 0.045) (half the sole's width), "
                f"got {self.single_stance_com_margin_m}"
            )
        if not 0.0 < self.step_length_scale <= 1.0:
            raise ValueError(f"step_length_scale must be in (0, 1], got {self.step_length_scale}")
        if not 0.0 <= self.capture_point_step_gain <= 1.0:
            raise ValueError(
                f"capture_point_step_gain must be in [0, 1], got {self.capture_point_step_gain}"
            )
        if not 0.0 <= self.com_support_ahead_of_ankle_m <= 0.1:
            raise ValueError(
                "com_support_ahead_of_ankle_m must be in [0, 0.1] m (the sole reaches 0.13 m "
                f"ahead of the ankle), got {self.com_support_ahead_of_ankle_m}"
            )
        for name in ("swing_position_gain_cd", "swing_velocity_gain_cv"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite, got {getattr(self, name)}")


def root_orientation_from_heading_xyzw(heading_rad: float) -> np.ndarray:
    """Section 5.4: the desired root orientation, level (roll = pitch = 0) with yaw H."""
    # scipy 1.17's Rotation.from_euler("z", H), operation for operation (its elementary
    # quaternion: cos and sin of H / 2 from the C library, no renormalisation).
    half_rad = heading_rad / 2
    return np.array([0.0, 0.0, math.sin(half_rad), math.cos(half_rad)])


def stance_hip_blend_xyzw(
    reference_hip_xyzw: np.ndarray, current_hip_xyzw: np.ndarray, stance_hip_weight_w0: float
) -> np.ndarray:
    """Eq 11: q_d = q_r^w0 * q_c^(1 - w0), the weighted blend on the unit sphere (slerp).

    Computed as slerp from the current to the reference hip rotation at w0 (both relative
    to the pelvis), along the shorter arc: w0 = 1 gives the reference, 0 the current.
    """
    if not (0.0 <= stance_hip_weight_w0 <= 1.0):
        raise ValueError(f"stance_hip_weight_w0 must be in [0, 1], got {stance_hip_weight_w0}")
    return np.array(slerp(current_hip_xyzw, reference_hip_xyzw, stance_hip_weight_w0))


def swing_hip_angle_rad(
    reference_angle_rad: float | np.ndarray,
    desired_distance_m: float | np.ndarray,
    feedback_distance_m: float | np.ndarray,
    desired_velocity_m_per_s: float | np.ndarray,
    feedback_velocity_m_per_s: float | np.ndarray,
    swing_position_gain_cd: float,
    swing_velocity_gain_cv: float,
) -> np.ndarray:
    """Eq 12: theta_d = theta_r + c_d (d_d - d_f) + c_v (v_d - v_f), per swing hip DOF.

    d are the horizontal COM distances (desired from the reference, feedback from the
    simulation) and v the horizontal COM velocities along that DOF's direction, as in
    SIMBICON [2]. Arrays broadcast, so the sagittal and coronal DOFs go in one call.
    """
    return (
        np.asarray(reference_angle_rad, dtype=np.float64)
        + swing_position_gain_cd
        * (np.asarray(desired_distance_m) - np.asarray(feedback_distance_m))
        + swing_velocity_gain_cv
        * (np.asarray(desired_velocity_m_per_s) - np.asarray(feedback_velocity_m_per_s))
    )


def swing_ankle_offset_m(
    leg_length_m: float,
    desired_com_from_stance_ankle_m: np.ndarray,
    com_from_stance_ankle_m: np.ndarray,
    desired_com_velocity_m_per_s: np.ndarray,
    com_velocity_m_per_s: np.ndarray,
    swing_position_gain_cd: float,
    swing_velocity_gain_cv: float,
) -> np.ndarray:
    """Eq 12 realised through the leg IK: the swing ankle's horizontal shift [m, world].

    Eq 12's change of the swing hip angle, theta_d - theta_r = c_d (d_d - d_f) + c_v (v_d -
    v_f) per horizontal world axis, with theta positive when the swing leg turns backward
    (so that positive gains step towards where the COM runs: SIMBICON's foot placement), moves
    the ankle by -leg_length * (theta_d - theta_r) for a small angle.
    """
    angle_rad = swing_hip_angle_rad(
        0.0,
        np.asarray(desired_com_from_stance_ankle_m)[:2],
        np.asarray(com_from_stance_ankle_m)[:2],
        np.asarray(desired_com_velocity_m_per_s)[:2],
        np.asarray(com_velocity_m_per_s)[:2],
        swing_position_gain_cd,
        swing_velocity_gain_cv,
    )
    return -leg_length_m * angle_rad


def capture_point_step_shift_m(
    character_capture_point_from_stance_ankle_m: np.ndarray,
    operator_com_from_stance_ankle_m: np.ndarray,
    operator_com_velocity_scaled_m_per_s: np.ndarray,
    operator_to_character_scale: float,
    omega_per_s: float,
) -> np.ndarray:
    """The swing ankle's horizontal shift [m, world] that puts it where the operator's is
    relative to the operator's capture point, on the character's capture point.

    The operator's step from its stance ankle, scaled, lands the character's swing foot as far
    from the stance ankle as the operator's; measured from the capture points instead (LIPM:
    p + v / omega) it lands as far from where the character's COM is heading as the operator's
    lands from where theirs is: the shift is the character's capture point minus the
    operator's (scaled), both from their stance ankles. A character slower than the operator
    then takes a shorter step, one pushed sideways a wider one (SIMBICON's foot placement [2]
    with the operator's gait as the desired one; eq 12 with c_d = 1/L, c_v = 1/(omega L)).
    """
    operator_capture_point_m = (
        operator_to_character_scale * np.asarray(operator_com_from_stance_ankle_m)[:2]
        + np.asarray(operator_com_velocity_scaled_m_per_s)[:2] / omega_per_s
    )
    return np.asarray(character_capture_point_from_stance_ankle_m)[:2] - operator_capture_point_m


def com_on_support_in_world_m(
    character_support_ankles_in_world_m: list[np.ndarray],
    operator_com_to_support_ankles_m: list[np.ndarray],
    com_height_ratio: float,
) -> np.ndarray:
    """Section 6.3's IPM / LIPM map: the desired COM p_CC [m, world] on the character's feet.

    Each support ankle carries the operator's segment P_c (COM to that ankle, section 5.2)
    scaled by h_C / h_H: p_CC = p_aC - (h_C / h_H) P_c, the mean over the support ankles (the
    stance ankle, or both in DS). The mass segment of Figure 9 is this P_c; eq 23 scales the
    horizontal offset the same way. Built on the character's own ankles, the target stays over
    its feet when it has not (yet) stepped where the operator did; an offset from the start
    pose would run ahead of a character that has not matched the operator's steps.
    """
    if not com_height_ratio > 0:
        raise ValueError(f"com_height_ratio must be positive, got {com_height_ratio}")
    points = [
        np.asarray(ankle, dtype=np.float64) - com_height_ratio * np.asarray(segment)
        for ankle, segment in zip(
            character_support_ankles_in_world_m, operator_com_to_support_ankles_m, strict=True
        )
    ]
    # np.mean's value over the one or two ankles (its sum in order, over the count), without
    # its ~5 us of Python-level dispatch.
    return sum(points[1:], start=points[0]) / len(points)


def com_support_point_in_world_m(
    ankle_in_world_m: np.ndarray, toes_in_world: np.ndarray, ahead_of_ankle_m: float
) -> np.ndarray:
    """The point a support foot carries the COM target on [m, world]: ``ahead_of_ankle_m``
    ahead of its ankle along the foot's toe direction, level (the toes' horizontal part), at
    the ankle's height (`BalanceStrategyConfig.com_support_ahead_of_ankle_m`; 0: the ankle)."""
    forward = np.array([toes_in_world[0], toes_in_world[1], 0.0])
    return np.asarray(ankle_in_world_m, dtype=np.float64) + ahead_of_ankle_m * forward / (
        np.linalg.norm(forward)
    )


def com_target_inside_sole_in_world_m(
    com_target_in_world_m: np.ndarray,
    sole_centre_in_world_m: np.ndarray,
    foot_forward_in_world: np.ndarray,
    sole_half_length_m: float,
    sole_half_width_m: float,
    margin_m: float,
) -> np.ndarray:
    """The single-stance COM target [m, world] moved, if needed, to lie horizontally at least
    ``margin_m`` inside the stance sole's rectangle (centre, forward axis, half extents).

    Section 6.4 bounds the COM's lean by the footplate (eq 24, d_C <= d_f) but the target
    itself, the operator's COM-to-ankle segment scaled onto the character (section 6.3), can
    sit at the edge of this character's narrow sole: held there, the centre of pressure has
    no room left to correct a drift toward that edge. The height is kept.
    """
    if margin_m < 0 or margin_m >= min(sole_half_length_m, sole_half_width_m):
        raise ValueError(
            f"margin_m must be in [0, {min(sole_half_length_m, sole_half_width_m)}), got {margin_m}"
        )
    target = np.asarray(com_target_in_world_m, dtype=np.float64)
    centre = np.asarray(sole_centre_in_world_m, dtype=np.float64)
    forward = np.array([foot_forward_in_world[0], foot_forward_in_world[1], 0.0])
    forward /= np.linalg.norm(forward)
    left = np.array([-forward[1], forward[0], 0.0])
    offset = target - centre
    # np.clip's value (max, then min) on scalars, without its array dispatch.
    along = min(max(offset @ forward, margin_m - sole_half_length_m), sole_half_length_m - margin_m)
    across = min(max(offset @ left, margin_m - sole_half_width_m), sole_half_width_m - margin_m)
    inside = centre + along * forward + across * left
    return np.array([inside[0], inside[1], target[2]])
