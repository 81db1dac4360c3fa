"""The reference walker's legs in the loop: capture-point foot placement for the swing leg.

An opt-in alternative to section 5.3's leg pose (`MotionConfig.leg_targets` = "walker"). The
operator still sets when a foot lifts and lands (`WalkerStanceTiming`, from the operator's
stance of 5.1 and the character's contacts), the heading, the asked speed and the whole upper
body. In single stance the swing ankle follows a path from where it lifted to the linear
inverted pendulum's foot placement (the capture point predicted at the touchdown plus the
offsets of a steady gait), as the reference walker of `scripts/reference_walk.py` does,
through a two-link leg IK in the walking direction's plane; the swing foot is held level, the
stance knee at a fixed bend and the stance ankle at rest, optionally moving the centre of
pressure after the capture point's error (the ankle strategy); in double stance both knees are
bent and both ankles at rest. The operator's gait has no such feedback: replayed on the
character, their steps do not catch its falls (docs/walk-investigation.md, session 11).

Everything here but `WalkerStanceTiming` (a small state machine) is a pure function of the
character's state; frames are the world's (z up) unless a name says otherwise, and "gait
frame" is the world turned by the heading about z (x forward, y to the character's left).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.motion.geometry import Side
from styleteleop.motion.interpolation import low_passed, smoothstep
from styleteleop.motion.stance import StanceState
from styleteleop.sim.character import URDF_TO_WORLD_XYZW

URDF_TO_WORLD = Rotation.from_quat(URDF_TO_WORLD_XYZW)
# Hip to knee, knee to ankle: the rest pose's link-frame distances (0.4215, 0.4099 m), rounded.
THIGH_M, SHANK_M = 0.421, 0.41
ANKLE_HEIGHT_M = 0.05  # over the ground, standing
# The pendulum's height: the standing COM is 0.842 m over the ankles.
COM_HEIGHT_OVER_ANKLE_M = 0.82
LEFT_SIGN = {"left": 1.0, "right": -1.0}  # the character's left is the gait frame's +y
# How far the ankle strategy moves the centre of pressure from the ankle [m, gait frame]:
# (back, right), (forward, left). The sole reaches 0.0435 m behind the ankle, 0.1335 m ahead
# and 0.045 m to each side (`control.force_distribution.SoleGeometry`): about 0.7 of that.
ANKLE_COP_LIMITS_M = ((-0.03, -0.03), (0.09, 0.03))
SWING_PATHS = ("walker", "operator")
# swing_path="operator": the operator's swing ankle (scaled, over its stance ankle) adds its
# path off the step line only as it rises from the first height to the second [m], by a
# smoothstep. Its steps stay under it: clip:walk's at most 0.18 m, clip:punch's lunge of
# 1.1 m to the other side at 0.11 m (added, it felled the punch at every height), while
# clip:kick's kick rises to 1.15 m (without its path the leg kicked straight up and fell;
# handed over to the walker's landing on the path's time, it fell 4 of 9 runs backwards).
KICK_LIFT_M = (0.15, 0.3)


@dataclass(frozen=True)
class WalkerLegsConfig:
    """The walker's swing settings (`MotionConfig.walker_legs`).

    Attributes:
        single_stance_s: the swing's path is timed over this long [s] (the operator's single
            stances on the walk clip last 0.45-0.53 s); the FSM still ends the swing.
        double_stance_s: the double stance counted in the steady gait's step period [s].
        step_width_m: the steady gait's step width [m].
        min_step_width_m, max_step_width_m: the swing ankle lands at least / at most this far
            out from the stance ankle, sideways [m] (no crossing under the stance foot).
        max_step_length_m: at most this far ahead of or behind the stance ankle [m].
        clearance_m: the swing ankle's lift at mid-swing [m].
        landing_depth_m: once the path's time is up the ankle is aimed this far into the
            ground [m], so that a late foot comes down.
        stance_knee_rad: the stance knee's target [rad] (<= 0: bent forward).
        time_constant_scale: on the pendulum's sqrt(z / g).
        speed_scale: the steady gait is built for this fraction of the operator's forward
            speed (scaled to the character), within [0, ``max_speed_m_per_s``]: the walker
            does not reach the speed it is asked for (docs/walk-investigation.md, session 10).
        max_speed_m_per_s: see ``speed_scale`` [m/s].
        min_single_stance_s: a swing foot's touch ends its single stance only after this
            long [s] (the first loads of a lift-off are not a landing).
        max_single_stance_s: after this long [s] a swing foot's touch ends its single stance
            even while the operator is still on one leg (`WalkerStanceTiming`); 0: never.
        max_lift_off_capture_offset_m: a foot lifts only while the capture point is at most
            this far [m] from being over the stance foot (`stage.capture_point_off_foot_m`:
            sideways, or behind its ankle); otherwise the walker stays in double stance while
            the operator is on one leg (a lift-off with the weight far out over the other foot
            falls: the punch clip's noisy standing, the jump's uneven take-off); 0: off.
        hips_from_operator_heading: the hips the walker leaves to the operator (both in double
            stance, the stance hip in single stance) are solved (section 5.3) for a pelvis at
            the operator's heading H rather than at the walker's slow one. Relative to the slow
            pelvis they turn with the operator: clip:dance_a spins through 360 deg in about a
            second, and its hip targets twisted the planted legs by up to 172 deg about the
            thighs (docs/walk-investigation.md, session 13).
        heading_time_constant_s: the gait's heading (and the root's target heading) is the
            operator's H low-passed with this time constant [s] (`MotionStage.
            _root_heading_rad`).
        timing_from_operator: the swing's path and the steady gait are timed by the
            operator's own single and double stances (`OperatorStepTiming`) instead of
            ``single_stance_s`` and ``double_stance_s``, which then only start it off: the
            walker keeps the operator's rhythm, not its own pendulum's (section 6.3's time
            synchronisation, done where this walker sets the rhythm; a run without
            compensation, `ControllerConfig.use_compensation` false, leaves it off).
        operator_timing_gain: each whole stance of the operator's moves that timing this
            fraction of the way (a sensor's noisy stance edges then do not jerk the swing).
        timing_from_operator_after_steps: that timing is used only once the operator's last
            this many single stances were a steady walk's (`SteadyOperatorSteps`), else the
            configured one; 0: always. A punch's shuffle is no rhythm to keep (session 19:
            timed by it, clip:punch at 1.95 m, seed 2, fell at 5.39 s).
        ankle_cop_gain: in single stance the stance ankle moves the centre of pressure by this
            times the capture point's error from the steady gait's
            (`nominal_capture_point_from_stance_ankle_m`), within `ANKLE_COP_LIMITS_M`
            (`ankle_cop_torque_on_foot_in_world_nm`): the ankle strategy; 0: off.
        swing_path: "walker", the swing ankle's path is the walker's own (a smoothstep to the
            foot placement under a sine of ``clearance_m``); "operator", the operator's swing
            ankle's height (scaled, over its stance ankle) is followed, and its kicks (the
            ankle lifted above a step's height) are added to the path until the operator's
            foot comes down; through the first ``operator_swing_until`` of the path's time,
            then handed over to the walker's landing by a smoothstep over the rest
            (`operator_swing_weight`, `swing_ankle_target_in_world_m`).
        operator_swing_until: see ``swing_path``, in [0, 1).
        swing_style_from_operator: the swing leg is solved in the operator's leg plane (its
            N, section 5.3's plane, `leg_forward_from_plane_normal`) and its foot twisted by the
            operator's T from that plane's forward, instead of the heading's plane with the
            foot facing the heading (`walker_leg_joint_targets`).
    """

    single_stance_s: float = 0.5
    double_stance_s: float = 0.14
    step_width_m: float = 0.18
    min_step_width_m: float = 0.1
    max_step_width_m: float = 0.4
    max_step_length_m: float = 0.45
    clearance_m: float = 0.05
    landing_depth_m: float = 0.02
    stance_knee_rad: float = -0.1
    time_constant_scale: float = 1.0
    speed_scale: float = 1.0
    max_speed_m_per_s: float = 1.2
    min_single_stance_s: float = 0.2
    max_single_stance_s: float = 0.0
    max_lift_off_capture_offset_m: float = 0.0
    hips_from_operator_heading: bool = False
    heading_time_constant_s: float = 1.0
    ankle_cop_gain: float = 0.0
    timing_from_operator: bool = False
    operator_timing_gain: float = 0.5
    timing_from_operator_after_steps: int = 0
    swing_path: str = "walker"
    operator_swing_until: float = 0.5
    swing_style_from_operator: bool = False
    root_heading_from_operator_within_rad: float = 0.0
    steady_walk_speed_scale: float = 0.0
    steady_walk_after_steps: int = 3
    steady_walk_time_constant_s: float = 1.0

    def __post_init__(self) -> None:
        if self.swing_path not in SWING_PATHS:
            raise ValueError(
                f"WalkerLegsConfig.swing_path must be one of {SWING_PATHS}, got {self.swing_path!r}"
            )
        if not 0 <= self.operator_swing_until < 1:
            raise ValueError(
                "WalkerLegsConfig.operator_swing_until must be in [0, 1), got "
                f"{self.operator_swing_until}"
            )
        for name in (
            "single_stance_s",
            "step_width_m",
            "max_step_length_m",
            "time_constant_scale",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"WalkerLegsConfig.{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "double_stance_s",
            "clearance_m",
            "landing_depth_m",
            "speed_scale",
            "max_speed_m_per_s",
            "min_single_stance_s",
            "max_single_stance_s",
            "max_lift_off_capture_offset_m",
            "heading_time_constant_s",
            "ankle_cop_gain",
            "root_heading_from_operator_within_rad",
            "steady_walk_speed_scale",
            "steady_walk_after_steps",
            "steady_walk_time_constant_s",
            "timing_from_operator_after_steps",
        ):
            if not getattr(self, name) >= 0:
                raise ValueError(f"WalkerLegsConfig.{name} must be >= 0, got {getattr(self, name)}")
        if not 0 <= self.min_step_width_m <= self.max_step_width_m:
            raise ValueError(
                "WalkerLegsConfig needs 0 <= min_step_width_m <= max_step_width_m, got "
                f"{self.min_step_width_m}, {self.max_step_width_m}"
            )
        if not -2.5 < self.stance_knee_rad <= 0:
            raise ValueError(
                f"WalkerLegsConfig.stance_knee_rad must be in (-2.5, 0], got {self.stance_knee_rad}"
            )
        if not 0 < self.operator_timing_gain <= 1:
            raise ValueError(
                "WalkerLegsConfig.operator_timing_gain must be in (0, 1], got "
                f"{self.operator_timing_gain}"
            )

    def time_constant_s(self, gravity_m_per_s2: float) -> float:
        """`pendulum_time_constant_s` at ``time_constant_scale``."""
        return pendulum_time_constant_s(self.time_constant_scale, gravity_m_per_s2)


def pendulum_time_constant_s(scale: float, gravity_m_per_s2: float) -> float:
    """The linear inverted pendulum's T_c = scale sqrt(z / g) [s], z `COM_HEIGHT_OVER_ANKLE_M`."""
    return scale * math.sqrt(COM_HEIGHT_OVER_ANKLE_M / gravity_m_per_s2)


def predicted_capture_point_m(
    com_from_ankle_m: np.ndarray,
    com_velocity_m_per_s: np.ndarray,
    horizon_s: float,
    time_constant_s: float,
) -> np.ndarray:
    """The linear inverted pendulum's capture point, x + T_c v, ``horizon_s`` from now, about
    the ankle it stands on [m, horizontal, from that ankle]: x(t) = x cosh(t / T_c) + T_c v
    sinh(t / T_c), v(t) = x / T_c sinh(t / T_c) + v cosh(t / T_c), so the capture point grows
    as x + T_c v times exp(t / T_c)."""
    x, v = np.asarray(com_from_ankle_m), np.asarray(com_velocity_m_per_s)
    return (x + time_constant_s * v) * math.exp(horizon_s / time_constant_s)


def steady_foot_offset_from_capture_point_m(
    side: str,
    step_period_s: float,
    time_constant_s: float,
    step_width_m: float,
    speed_m_per_s: float,
) -> np.ndarray:
    """Where a foot lands from the capture point in a steady gait [m, gait frame] (the
    divergent component of motion's step-to-step map, capture-point walking). The capture
    point runs away from its stance foot by exp(T / T_c) over a step of period T: a step of
    length L = speed x T repeats when the foot lands L / (exp(T / T_c) - 1) behind it, and
    alternating steps of width w when it lands w / (exp(T / T_c) + 1) out to ``side``."""
    growth = math.exp(step_period_s / time_constant_s)
    return np.array(
        [
            -speed_m_per_s * step_period_s / (growth - 1.0),
            LEFT_SIGN[side] * step_width_m / (growth + 1.0),
        ]
    )


def dcm_foot_placement_m(
    capture_point_at_touchdown_m: np.ndarray,
    swing_side: str,
    step_period_s: float,
    time_constant_s: float,
    step_width_m: float,
    speed_m_per_s: float,
) -> np.ndarray:
    """Where the swing ankle lands [m, gait frame, from the stance ankle] for a steady gait:
    the capture point at the touchdown plus `steady_foot_offset_from_capture_point_m`."""
    return np.asarray(capture_point_at_touchdown_m) + steady_foot_offset_from_capture_point_m(
        swing_side, step_period_s, time_constant_s, step_width_m, speed_m_per_s
    )


def nominal_capture_point_from_stance_ankle_m(
    config: WalkerLegsConfig,
    stance_side: str,
    swing_time_s: float,
    speed_m_per_s: float,
    gravity_m_per_s2: float,
) -> np.ndarray:
    """Where the capture point is in the steady gait ``swing_time_s`` into a single stance on
    ``stance_side`` [m, gait frame, from its ankle]: ahead of and inside the ankle by minus
    the steady landing offset (`steady_foot_offset_from_capture_point_m`), growing by
    exp(t / T_c) up to ``single_stance_s``."""
    time_constant_s = config.time_constant_s(gravity_m_per_s2)
    start = -steady_foot_offset_from_capture_point_m(
        stance_side,
        config.single_stance_s + config.double_stance_s,
        time_constant_s,
        config.step_width_m,
        speed_m_per_s,
    )
    return start * math.exp(min(swing_time_s, config.single_stance_s) / time_constant_s)


def ankle_cop_torque_on_foot_in_world_nm(
    cop_offset_in_world_m: np.ndarray, normal_force_n: float
) -> np.ndarray:
    """The ankle's torque on its foot [N m, world] that puts the centre of pressure of a
    normal force N at the horizontal offset d from the ankle: the foot's moments about the
    ankle balance, tau + d x (0, 0, N) = 0, so tau = (-d_y N, d_x N, 0)."""
    d = np.asarray(cop_offset_in_world_m)
    return np.array([-d[1] * normal_force_n, d[0] * normal_force_n, 0.0])


def ankle_strategy_torque_in_world_nm(
    config: WalkerLegsConfig,
    stance_side: str,
    swing_time_s: float,
    stance_ankle_in_world_m: np.ndarray,
    com_in_world_m: np.ndarray,
    com_velocity_in_world_m_per_s: np.ndarray,
    heading_rad: float,
    speed_m_per_s: float,
    weight_n: float,
    gravity_m_per_s2: float,
) -> np.ndarray:
    """``ankle_cop_gain``'s torque on the stance foot [N m, world]: the centre of pressure
    moved by the gain times the capture point's (x + T_c v) error from the steady gait's, in
    the gait frame, within `ANKLE_COP_LIMITS_M`, under the body's weight. A capture point
    ahead of its nominal one moves the pressure forward, which slows it: on the pendulum
    xi' = (xi - p) / T_c."""
    time_constant_s = config.time_constant_s(gravity_m_per_s2)
    to_world = gait_to_world(heading_rad)
    capture_point = (
        np.asarray(com_in_world_m)[:2]
        + time_constant_s * np.asarray(com_velocity_in_world_m_per_s)[:2]
        - np.asarray(stance_ankle_in_world_m)[:2]
    )
    nominal = nominal_capture_point_from_stance_ankle_m(
        config,
        stance_side,
        swing_time_s,
        _asked_speed_m_per_s(config, speed_m_per_s),
        gravity_m_per_s2,
    )
    error_in_gait = to_world.T @ capture_point - nominal
    low, high = ANKLE_COP_LIMITS_M
    offset_in_gait = np.clip(config.ankle_cop_gain * error_in_gait, low, high)
    return ankle_cop_torque_on_foot_in_world_nm(to_world @ offset_in_gait, weight_n)


def _asked_speed_m_per_s(config: WalkerLegsConfig, operator_speed_m_per_s: float) -> float:
    """The steady gait's speed [m/s]: ``speed_scale`` times the operator's forward speed,
    within [0, ``max_speed_m_per_s``]."""
    return float(
        np.clip(config.speed_scale * operator_speed_m_per_s, 0.0, config.max_speed_m_per_s)
    )


def forward_speed_m_per_s(heading_rad: float, velocity_in_world_m_per_s: np.ndarray) -> float:
    """The horizontal velocity's component along the heading [m/s]."""
    forward = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    return float(forward @ np.asarray(velocity_in_world_m_per_s)[:2])


def walker_gait_velocity_in_world_m_per_s(
    config: WalkerLegsConfig, heading_rad: float, operator_velocity_in_world_m_per_s: np.ndarray
) -> np.ndarray:
    """The steady gait's COM velocity [m/s, world]: `_asked_speed_m_per_s` of the operator's
    forward speed, along the heading (the COM target's velocity in walker mode, so that the
    controller does not ask for the operator's speed while the steps are built for less)."""
    forward = np.array([math.cos(heading_rad), math.sin(heading_rad), 0.0])
    operator_speed = forward_speed_m_per_s(heading_rad, operator_velocity_in_world_m_per_s)
    return _asked_speed_m_per_s(config, operator_speed) * forward


def leg_ik(
    hip_in_world_m: np.ndarray,
    ankle_in_world_m: np.ndarray,
    forward_in_world: np.ndarray | tuple[float, float, float] = (1.0, 0.0, 0.0),
) -> tuple[Rotation, float]:
    """(thigh link orientation in the world, knee angle [rad, <= 0]) that put the ankle at
    ``ankle_in_world_m`` (or as far towards it as the leg reaches), the leg in the plane
    through the hip-ankle line and ``forward_in_world`` (horizontal, unit), the knee bent
    forward."""
    reach = np.asarray(ankle_in_world_m, dtype=float) - np.asarray(hip_in_world_m, dtype=float)
    along = reach / np.linalg.norm(reach)
    distance = min(float(np.linalg.norm(reach)), THIGH_M + SHANK_M - 1e-4)
    cos_knee = (THIGH_M**2 + SHANK_M**2 - distance**2) / (2 * THIGH_M * SHANK_M)
    knee_rad = -(math.pi - math.acos(np.clip(cos_knee, -1.0, 1.0)))
    cos_hip = (THIGH_M**2 + distance**2 - SHANK_M**2) / (2 * THIGH_M * distance)
    opening_rad = math.acos(np.clip(cos_hip, -1.0, 1.0))
    axis = np.cross(along, forward_in_world)  # undefined for a hip-ankle line along forward
    axis /= np.linalg.norm(axis)
    # Turning the hip-ankle line about (line x forward) by a positive angle turns it
    # forward: the thigh opens forward, so the knee bends forward.
    thigh_down = Rotation.from_rotvec(opening_rad * axis).apply(along)
    # The knee turns about the thigh's z axis: the leg's plane's normal, near the left axis.
    y_axis, z_axis = -thigh_down, axis
    return Rotation.from_matrix(
        np.column_stack([np.cross(y_axis, z_axis), y_axis, z_axis])
    ), knee_rad


def low_passed_heading_rad(
    previous_rad: float, operator_rad: float, timestep_s: float, time_constant_s: float
) -> float:
    """One step of a first-order low-pass of the heading [rad], along the shorter way round:
    previous + dt / (tau + dt) x wrap(operator - previous)."""
    turn = math.remainder(operator_rad - previous_rad, math.tau)
    return previous_rad + timestep_s / (time_constant_s + timestep_s) * turn


def root_heading_within_rad(
    gait_heading_rad: float, operator_heading_rad: float, within_rad: float
) -> float:
    """The operator's heading [rad] moved to within ``within_rad`` of the gait's (along the
    shorter way round)."""
    offset = math.remainder(operator_heading_rad - gait_heading_rad, math.tau)
    return gait_heading_rad + min(max(offset, -within_rad), within_rad)


def steady_walk_speed_scale_now(
    config: WalkerLegsConfig,
    previous_scale: float,
    steady_steps: int,
    timestep_s: float,
) -> float:
    """The asked speed's scale after one more tick of ``timestep_s`` [s]: a first-order
    low-pass (time constant ``steady_walk_time_constant_s``) from ``previous_scale`` towards
    ``steady_walk_speed_scale`` once ``steady_steps`` reaches ``steady_walk_after_steps``, else
    towards ``speed_scale``."""
    target = (
        config.steady_walk_speed_scale
        if steady_steps >= config.steady_walk_after_steps
        else config.speed_scale
    )
    return low_passed(previous_scale, target, timestep_s, config.steady_walk_time_constant_s)


def walker_uses_operator_timing(
    config: WalkerLegsConfig, steady_steps: int, synchronised: bool
) -> bool:
    """Whether the walker is timed by the operator's stances now: ``timing_from_operator``,
    ``synchronised`` (the run's compensation on) and ``steady_steps`` at least
    ``timing_from_operator_after_steps``."""
    return (
        config.timing_from_operator
        and synchronised
        and steady_steps >= config.timing_from_operator_after_steps
    )


def walker_step_timing_s(
    config: WalkerLegsConfig, operator_estimate_s: tuple[float, float], in_use: bool
) -> tuple[float, float]:
    """The (single, double) stance durations [s] the walker times its swing and steady gait
    by: with ``in_use`` (`walker_uses_operator_timing`) the operator's (``operator_estimate_s``,
    `OperatorStepTiming`), else the configured ``single_stance_s`` and ``double_stance_s``."""
    return operator_estimate_s if in_use else (config.single_stance_s, config.double_stance_s)


def gait_to_world(heading_rad: float) -> np.ndarray:
    """The (2, 2) rotation of horizontal gait-frame vectors into the world."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return np.array([[c, -s], [s, c]])


def swing_ankle_target_in_world_m(
    config: WalkerLegsConfig,
    swing: Side,
    swing_time_s: float,
    lift_off_ankle_in_world_m: np.ndarray,
    stance_ankle_in_world_m: np.ndarray,
    com_in_world_m: np.ndarray,
    com_velocity_in_world_m_per_s: np.ndarray,
    heading_rad: float,
    speed_m_per_s: float,
    gravity_m_per_s2: float,
    operator_swing_m: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """The swing ankle's target now [m, world] (``speed_m_per_s``: the operator's forward
    speed, scaled to the character): on a smoothstep path from the lift-off to the
    foot placement (`dcm_foot_placement_m`, re-aimed every tick, within the step limits),
    lifted by a sine of ``clearance_m`` and aimed ``landing_depth_m`` down once
    ``single_stance_s`` is up.

    With ``swing_path="operator"``, ``operator_swing_m`` is the operator's swing ankle from
    its stance ankle, scaled to the character [m, world axes], now and at the lift-off. The
    height goes w of the way to the operator's (its height over its stance ankle over the
    standing ankle height), w the weight of `operator_swing_weight`. Once that ankle is
    lifted above a step's height (k, a smoothstep over `KICK_LIFT_M`), k w times its offset
    from its step line (`operator_step_line_m`) is added to the horizontal target, and w is
    held up to k past the path's time, so that a kick is followed until the operator's foot
    comes down. The walker still places the steps."""
    time_constant_s = config.time_constant_s(gravity_m_per_s2)
    to_world = gait_to_world(heading_rad)
    stance_xy = np.asarray(stance_ankle_in_world_m)[:2]
    capture_point_in_gait = to_world.T @ predicted_capture_point_m(
        np.asarray(com_in_world_m)[:2] - stance_xy,
        np.asarray(com_velocity_in_world_m_per_s)[:2],
        max(config.single_stance_s - swing_time_s, 0.0),
        time_constant_s,
    )
    placement = dcm_foot_placement_m(
        capture_point_in_gait,
        swing.value,
        config.single_stance_s + config.double_stance_s,
        time_constant_s,
        config.step_width_m,
        _asked_speed_m_per_s(config, speed_m_per_s),
    )
    sign = LEFT_SIGN[swing.value]
    placement[1] = sign * np.clip(
        sign * placement[1], config.min_step_width_m, config.max_step_width_m
    )
    placement[0] = np.clip(placement[0], -config.max_step_length_m, config.max_step_length_m)
    progress = min(swing_time_s / config.single_stance_s, 1.0)
    eased = smoothstep(progress)
    lift_off = np.asarray(lift_off_ankle_in_world_m)[:2]
    landing = stance_xy + to_world @ placement
    horizontal = lift_off + eased * (landing - lift_off)
    height = ANKLE_HEIGHT_M + config.clearance_m * math.sin(math.pi * progress)
    if config.swing_path == "operator":
        if operator_swing_m is None:
            raise ValueError('swing_path="operator" needs operator_swing_m')
        now, at_lift_off = (np.asarray(offset, dtype=float) for offset in operator_swing_m)
        step = operator_step_line_m(at_lift_off[:2], eased, to_world[:, 0])
        kicking = smoothstep((now[2] - KICK_LIFT_M[0]) / (KICK_LIFT_M[1] - KICK_LIFT_M[0]))
        # A kick is followed until the operator's foot comes down, past the path's time.
        follow = max(operator_swing_weight(progress, config.operator_swing_until), kicking)
        horizontal = horizontal + follow * kicking * (now[:2] - step)
        height += follow * (ANKLE_HEIGHT_M + now[2] - height)
    if progress >= 1.0:
        height -= config.landing_depth_m
    return np.array([horizontal[0], horizontal[1], height])


def operator_step_line_m(
    swing_at_lift_off_m: np.ndarray, eased: float, forward_in_world: np.ndarray
) -> np.ndarray:
    """The operator's swing ankle, from its stance ankle [m, horizontal], as a plain step
    would move it: ``eased`` of the way from where it lifted to that point mirrored through
    the stance ankle's lateral line (a walking step lands about as far ahead as it lifted
    behind; a kick from standing lifts and lands beside the stance foot, so its whole path
    is off this line)."""
    lifted = np.asarray(swing_at_lift_off_m, dtype=float)
    forward = np.asarray(forward_in_world, dtype=float)[:2]
    mirrored = lifted - 2.0 * float(lifted @ forward) * forward
    return lifted + eased * (mirrored - lifted)


def operator_swing_weight(progress: float, until: float) -> float:
    """How much of the swing ankle's target is the operator's (``swing_path="operator"``)
    at ``progress`` in [0, 1] of the swing path's time: 1 through ``until``, then down by a
    smoothstep to 0 at the path's end."""
    return 1.0 - smoothstep((progress - until) / (1.0 - until))


def leg_forward_from_plane_normal(
    hip_in_world_m: np.ndarray, ankle_in_world_m: np.ndarray, leg_plane_normal: np.ndarray
) -> np.ndarray | None:
    """The unit direction [world] that, with the hip-ankle line, spans the plane whose normal
    is nearest ``leg_plane_normal`` (N of section 5.2, to the body's left for a knee bent
    forward): (hip-ankle line) x N, the knee's side of the line; None when N lies along the
    line (no such plane)."""
    along = np.asarray(ankle_in_world_m, dtype=float) - np.asarray(hip_in_world_m, dtype=float)
    forward = np.cross(along / np.linalg.norm(along), np.asarray(leg_plane_normal, dtype=float))
    norm = float(np.linalg.norm(forward))
    return forward / norm if norm > 1e-6 else None


def walker_leg_joint_targets(
    config: WalkerLegsConfig,
    swing: Side,
    ankle_target_in_world_m: np.ndarray,
    swing_hip_in_world_m: np.ndarray,
    pelvis_in_world: Rotation,
    swing_shank_in_world: Rotation,
    heading_rad: float,
    operator_leg_plane_normal: np.ndarray | None = None,
    operator_ankle_twist_rad: float = 0.0,
) -> dict[str, np.ndarray]:
    """The legs' joint targets (xyzw for the spherical joints, (1,) angles [rad] for the
    knees) of a single stance: the swing hip and knee from `leg_ik` (the hip relative to the
    pelvis as it is now), the swing foot level (relative to its shank as it is now), the
    stance knee at ``stance_knee_rad``, the stance ankle at rest. The swing leg's plane is the
    heading's and its foot faces the heading; given the operator's swing-leg N
    (``swing_style_from_operator``), the plane is N's (`leg_forward_from_plane_normal`) and
    the foot faces that plane's forward turned by the operator's T (section 5.3)."""
    forward = np.array([math.cos(heading_rad), math.sin(heading_rad), 0.0])
    foot_yaw_rad = heading_rad
    plane_forward = (
        None
        if operator_leg_plane_normal is None
        else leg_forward_from_plane_normal(
            swing_hip_in_world_m, ankle_target_in_world_m, operator_leg_plane_normal
        )
    )
    if plane_forward is not None:
        forward = plane_forward
        foot_yaw_rad = math.atan2(plane_forward[1], plane_forward[0]) + operator_ankle_twist_rad
    thigh_in_world, knee_rad = leg_ik(swing_hip_in_world_m, ankle_target_in_world_m, forward)
    level_foot = Rotation.from_rotvec([0.0, 0.0, foot_yaw_rad]) * URDF_TO_WORLD
    stance = swing.other.value
    return {
        f"{swing.value}_hip": (pelvis_in_world.inv() * thigh_in_world).as_quat(),
        f"{swing.value}_knee": np.array([knee_rad]),
        f"{swing.value}_ankle": (swing_shank_in_world.inv() * level_foot).as_quat(),
        f"{stance}_knee": np.array([config.stance_knee_rad]),
        f"{stance}_ankle": np.array([0.0, 0.0, 0.0, 1.0]),
    }


# The operator's stance durations `OperatorStepTiming` accepts [s]: outside, a detection
# glitch or a pause, not a step.
OPERATOR_SINGLE_STANCE_RANGE_S = (0.25, 0.8)
OPERATOR_DOUBLE_STANCE_RANGE_S = (0.04, 0.4)


def lasted_within(range_s: tuple[float, float], lasted_s: float) -> bool:
    """Whether a stance's ``lasted_s`` [s] lies in ``range_s`` (bounds included)."""
    return range_s[0] <= lasted_s <= range_s[1]


class OperatorStanceClock:
    """How long the operator's stance states last, per control tick: on each change of state,
    the state that ended and how long it lasted [s]. The first state is seen from its middle
    (the first tick is not its start), so its stretch is reported as not whole."""

    def __init__(self) -> None:
        self.state: StanceState | None = None
        self._since_s: float | None = None
        self._whole = False

    def lasted_s(self, time_s: float) -> float:
        """How long the current state has lasted by ``time_s`` (since the first tick for the
        first state)."""
        return time_s - self._since_s

    def update(
        self, operator_state: StanceState, time_s: float
    ) -> tuple[StanceState, float, bool] | None:
        """(the state that ended, how long it lasted [s], whether it was seen whole) when this
        tick's state is a new one after an earlier one; else None."""
        ended = None
        if operator_state is not self.state:
            if self.state is not None:
                ended = (self.state, self.lasted_s(time_s), self._whole)
            self._whole = self.state is not None
            self.state, self._since_s = operator_state, time_s
        return ended


class SteadyOperatorSteps:
    """How many of the operator's single stances in a row were a steady walk's, per control
    tick: each lasting within `OPERATOR_SINGLE_STANCE_RANGE_S` on the other foot than the one
    before, after a double stance within `OPERATOR_DOUBLE_STANCE_RANGE_S` (or none). A stance
    outside its range, the same foot twice, or a double stance outlasting its range counts
    from 0 again. (A jump's take-off and landing, a punch's shuffle or a pause are not a walk:
    `WholeBodyConfig.walking_release_after_steps`.) The first state counts from the first tick
    it is seen."""

    def __init__(self) -> None:
        self.count = 0
        self._clock = OperatorStanceClock()
        self._last_single: StanceState | None = None

    def update(self, operator_state: StanceState, time_s: float) -> int:
        """The count after this tick's operator state."""
        ended = self._clock.update(operator_state, time_s)
        if ended is None:
            if (
                operator_state is StanceState.DOUBLE_STANCE
                and self._clock.lasted_s(time_s) > OPERATOR_DOUBLE_STANCE_RANGE_S[1]
            ):
                self.count = 0
            return self.count
        state, lasted, _ = ended
        if state is StanceState.DOUBLE_STANCE:
            if not lasted_within(OPERATOR_DOUBLE_STANCE_RANGE_S, lasted):
                self.count = 0
        else:
            steady = lasted_within(OPERATOR_SINGLE_STANCE_RANGE_S, lasted)
            alternating = self._last_single is not state
            self.count = self.count + 1 if steady and alternating else 0
            self._last_single = state
        return self.count


class OperatorStepTiming:
    """The operator's step timing, per control tick: estimates [s] of its single and double
    stances, each moved ``gain`` of the way to every whole stance of the
    operator's within the accepted ranges, starting from the configured ones
    (``WalkerLegsConfig.timing_from_operator``). A walker built for 0.5 s single stances
    lands late after a 0.35 s step and steps too wide to catch its COM."""

    def __init__(self, single_stance_s: float, double_stance_s: float, gain: float) -> None:
        self.gain = float(gain)
        self.single_stance_s = float(single_stance_s)
        self.double_stance_s = float(double_stance_s)
        self._clock = OperatorStanceClock()

    def update(self, operator_state: StanceState, time_s: float) -> tuple[float, float]:
        """(single stance, double stance) [s] after this tick's operator state."""
        ended = self._clock.update(operator_state, time_s)
        if ended is not None and ended[2]:  # only whole stances are timed
            state, duration, _ = ended
            if state is StanceState.DOUBLE_STANCE:
                if lasted_within(OPERATOR_DOUBLE_STANCE_RANGE_S, duration):
                    self.double_stance_s += self.gain * (duration - self.double_stance_s)
            elif operator_state is StanceState.DOUBLE_STANCE:
                if lasted_within(OPERATOR_SINGLE_STANCE_RANGE_S, duration):
                    self.single_stance_s += self.gain * (duration - self.single_stance_s)
        return self.single_stance_s, self.double_stance_s


class WalkerStanceTiming:
    """The walker's stance state, per control tick: a foot lifts on the tick the operator's
    does (no weight shift first: the walker's balance is where its foot lands, not where its
    weight is), and lands at its first touch once it has swung ``min_single_stance_s`` and the
    operator's single stance it lifted with has ended, even if the operator is on one leg
    again by then (a kick lifted 0.08 s after a step's landing), or, with
    ``max_single_stance_s`` > 0, once it has swung that long: a frozen operator, as in an input
    dropout, then does not keep it on one leg. The double stance then lasts until the
    operator's next lift-off, or the next tick when the operator is already in a new single
    stance (session 17: the walker stood through that kick). With
    ``max_lift_off_capture_offset_m`` > 0 a lift-off also waits, while the operator stays on
    one leg, until the capture point is that near to being over the stance foot. The paper's
    rules (`stance.StanceStateMachine`) held this walker in double stance for 0.4-0.6 s while
    the operator stood on one leg, and it fell backwards (docs/walk-investigation.md, session
    11)."""

    def __init__(
        self,
        min_single_stance_s: float,
        max_single_stance_s: float = 0.0,
        max_lift_off_capture_offset_m: float = 0.0,
    ) -> None:
        self.min_single_stance_s = float(min_single_stance_s)
        self.max_single_stance_s = float(max_single_stance_s)
        self.max_lift_off_capture_offset_m = float(max_lift_off_capture_offset_m)
        self.state = StanceState.DOUBLE_STANCE
        self._lifted_s = 0.0
        # After a landing on ``max_single_stance_s``: the operator's single stance it cut
        # short, which must end before the walker lifts a foot again.
        self._cut_short: StanceState | None = None
        # The operator's single stance the swing follows has ended (it left it since the
        # lift-off): a single stance the operator is in at the landing is a new one.
        self._followed_ended = False

    def update(
        self,
        operator_state: StanceState,
        feet_in_contact: dict[str, bool],
        time_s: float,
        capture_point_off_feet_m: Callable[[], dict[Side, float]] | None = None,
    ) -> StanceState:
        """The state after this tick, from the operator's state and the character's contacts;
        ``capture_point_off_feet_m`` (asked only for a lift-off) gives each foot's
        `stage.capture_point_off_foot_m`, needed when ``max_lift_off_capture_offset_m`` > 0."""
        swing = self.state.swing_side
        if operator_state is not self._cut_short:
            self._cut_short = None
        if swing is None:
            lifting = operator_state.swing_side
            if (
                lifting is not None
                and self._cut_short is None
                and self._balanced_for(lifting.other, capture_point_off_feet_m)
            ):
                self.state, self._lifted_s = operator_state, time_s
                self._followed_ended = False
        else:
            self._followed_ended = self._followed_ended or operator_state is not self.state
            if feet_in_contact[swing.value]:
                swung_s = time_s - self._lifted_s
                overdue = 0 < self.max_single_stance_s <= swung_s
                if swung_s >= self.min_single_stance_s and (self._followed_ended or overdue):
                    if not self._followed_ended:
                        self._cut_short = operator_state
                    self.state = StanceState.DOUBLE_STANCE
        return self.state

    def _balanced_for(
        self,
        stance_side: Side,
        capture_point_off_feet_m: Callable[[], dict[Side, float]] | None,
    ) -> bool:
        if self.max_lift_off_capture_offset_m == 0:
            return True
        if capture_point_off_feet_m is None:
            raise ValueError("max_lift_off_capture_offset_m > 0 needs capture_point_off_feet_m")
        return capture_point_off_feet_m()[stance_side] <= self.max_lift_off_capture_offset_m


def walker_double_stance_joint_targets(config: WalkerLegsConfig) -> dict[str, np.ndarray]:
    """The legs' joint targets of a double stance: both knees at ``stance_knee_rad``, both
    ankles at rest (the hips are left to the torso rule: `ControllerConfig.stance_hip_law`)."""
    bend, rest = np.array([config.stance_knee_rad]), np.array([0.0, 0.0, 0.0, 1.0])
    return {
        name: value
        for side in ("left", "right")
        for name, value in ((f"{side}_knee", bend), (f"{side}_ankle", rest))
    }
