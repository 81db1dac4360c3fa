"""Section 5 as one stage: processed operator reference + character state -> control targets.

Per control tick: the stance FSM (5.1) on the operator's feet and the character's contacts,
the style features F (5.2), the style-based lower-body pose (5.3), the balance strategy (5.4),
and the COM / root targets the controller's CR-VC tracks (section 6.2), all in the
character's world.

The operator lives in their own world (a camera's, a mocap studio's). At the first tick the
stage aligns it to the character: the operator's start pelvis is put on the character's start
root and the operator's start heading on the character's (a yaw). Displacements are then
scaled by H_C / H_H (the heights of character and operator, as eq 9 does for the pelvis).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.capture.joints import Joint
from styleteleop.control.compensation import capture_point_in_world_m, lipm_omega_per_s
from styleteleop.control.targets import ControlTargets, HumanLipm
from styleteleop.motion.balance import (
    BalanceStrategyConfig,
    capture_point_step_shift_m,
    com_on_support_in_world_m,
    com_support_point_in_world_m,
    com_target_inside_sole_in_world_m,
    root_orientation_from_heading_xyzw,
    stance_hip_blend_xyzw,
    swing_ankle_offset_m,
)
from styleteleop.motion.features import StyleFeatures, extract_style_features, heading_rad
from styleteleop.motion.geometry import LegGeometry, LowerBodyGeometry, Side
from styleteleop.motion.interpolation import slerp, smoothstep
from styleteleop.motion.lower_body import LowerBodyPose, optimise_lower_body_pose
from styleteleop.motion.stance import StanceConfig, StanceState, StanceStateMachine
from styleteleop.motion.walker_legs import (
    OperatorStepTiming,
    SteadyOperatorSteps,
    WalkerLegsConfig,
    WalkerStanceTiming,
    ankle_strategy_torque_in_world_nm,
    forward_speed_m_per_s,
    low_passed_heading_rad,
    root_heading_within_rad,
    steady_walk_speed_scale_now,
    swing_ankle_target_in_world_m,
    walker_double_stance_joint_targets,
    walker_gait_velocity_in_world_m_per_s,
    walker_leg_joint_targets,
    walker_step_timing_s,
    walker_uses_operator_timing,
)
from styleteleop.processing import quaternion
from styleteleop.processing.joint_map import (
    character_root_quaternion,
    to_pybullet_joint_quaternion,
)
from styleteleop.processing.quaternion import Quaternion
from styleteleop.processing.stage import ProcessedReference
from styleteleop.sim.character import (
    FOOT_FORWARD_IN_FOOT,
    URDF_TO_WORLD_XYZW,
    CharacterModel,
    CharacterState,
)
from styleteleop.sim.world import WorldConfig

CHARACTER_HEIGHT_M = 1.62  # DeepMimic's humanoid (DESIGN.md), H_C of eq 9
LEG_JOINT_NAMES = {
    Side.LEFT: ("left_hip", "left_knee", "left_ankle"),
    Side.RIGHT: ("right_hip", "right_knee", "right_ankle"),
}
LIFT_OFF_CRITERIA = ("com_near_ankle", "capture_point_over_foot")
SINGLE_STANCE_PELVIS = ("operator", "character")
LATE_CONTACT_POLICIES = ("land", "hold")
LEG_TARGETS = ("operator", "walker")
# A link orientation (Y-up URDF axes -> world) times this is the link in motion.pose's frames.
_URDF_AXES_TO_MOTION = quaternion.inverse(quaternion.normalized(tuple(URDF_TO_WORLD_XYZW)))
_OPERATOR_ANKLE = {Side.LEFT: Joint.ANKLE_LEFT, Side.RIGHT: Joint.ANKLE_RIGHT}


@dataclass(frozen=True)
class MotionConfig:
    """Section 5's settings.

    Attributes:
        stance: the FSM's threshold, hysteresis and maximum reference hold (5.1).
        balance: w_0 of eq 11 and c_d, c_v of eq 12 (5.4).
        optimise_lower_body: use 5.3's style-based pose for the legs; False feeds the joint
            map's leg rotations straight through (for comparison).
        character_height_m: H_C of eq 9.
        engage_s: at the start the character blends from its standing pose to the
            operator's over this long [s] (the paper is silent: a reference applied at once
            is a step the controller cannot follow).
        min_pelvis_height_m: the lowest pelvis (root) the legs are asked for [m], and the
            COM target is kept as far above its standing height as the pelvis is; a deeper
            squat is held at this depth (the paper is silent; the fall rule is 0.4 m, and
            0.7 m leaves the knees at about 75 degrees, within what the PID holds).
        com_velocity_window_s: the operator's COM velocity (the target of eq 16's velocity
            term) is its displacement over the last this many seconds of ticks divided by
            the time they span [s]. The paper is silent; the floor-filtered COM moves in
            steps, so a one-tick difference is zero on most ticks and a spike on the rest
            (measured on the slow synthetic weight shift: 75 % of ticks zero).
        hold_planted_toes: a foot in contact keeps the toe direction it was planted with
            (section 5.3 keeps its ankle; the operator's ankle twist T then steers only
            swing feet). False twists stance feet by T every tick, as the paper reads.
        weight_shift_ramp_s: during a weight shift (`StanceConfig.max_weight_shift_s`) the COM
            target moves from where it was onto the coming stance ankle over this long [s]
            (smoothstep). The paper has no weight shift; a step of the target (0 s) kicks the
            feet from under the character (measured on the walk clip's start: both feet slid
            0.06 m and left the ground within 0.05 s). 0.25 s with the 0.4 s timeout
            (`StanceConfig.max_weight_shift_s`); session 2's 0.5 s / 0.8 s outlasted most of
            the walk's single stances (0.4-0.6 s), so the character never lifted a foot.
        swing_hip_from_reference: opt-in: in single stance (not while a late swing foot is
            being landed) the swing hip takes the operator's hip joint rotation, the joint
            map's, relative to the pelvis as every upper-body joint is copied, instead of
            5.3's leg IK; the swing knee and ankle stay the IK's, so the foot goes neither
            exactly where the IK aimed nor where the operator's is, and eq 12's swing shift
            reaches the knee and ankle only. Measured in the README ("Session 5"), also
            against aiming the thigh in the world from the level target root.
        flat_stance_feet: opt-in, a stance foot's ankle target keeps the current shank
            (measured no better, README).
        late_contact: "land" puts a late swing foot down where it hovers; "hold" keeps the
            reference (the paper's literal rule).
        max_leg_extension: the pelvis is lowered until every planted ankle is within this
            fraction of its leg's length (None: no limit).
        lift_off_criterion: when a weight shift is done and the swing foot may lift (the
            distance compared with `StanceConfig.weight_shift_tolerance_m`):
            "capture_point_over_foot" (default) when the LIPM capture point p + v / omega is
            over the coming stance foot: within the tolerance sideways, not behind its ankle
            (`capture_point_off_foot_m`; ahead is free: the swing foot catches it);
            "com_near_ankle" when the COM itself is within the tolerance of the ankle (the
            default until session 3). Measured (session 3, clip:walk 5 s, 1.55/1.75/1.95 m x
            seeds 0-2): with "com_near_ankle" the character took 1 step of the operator's 7
            in 4.3 s and none on the shared BVH walks (a COM brought over an ankle from rest
            takes longer than a walking single stance: it stood in double stance until it
            fell, 3-5 s); with the capture point it takes the operator's steps (2-4 of 2-4)
            and falls at a mean of 1.89 s.
        single_stance_pelvis: "character" (default): in single stance the legs reach from
            the character's own pelvis (horizontally), the swing ankle still going where the
            operator's step from the stance ankle puts it; "operator": the pelvis target is
            the operator's offset from the stance ankle (section 5.3 as printed), which the
            stance leg tried to reach by pushing its planted foot back (measured: at the
            walk's first lift-off the stance foot was kicked 0.35 m back and off the ground
            within 0.15 s).
        swing_lift_off_blend_s: opt-in (0: off): a swing starts from where the foot lifted
            and is handed over to its target (5.3's step with the balance feedback's shift)
            over this long [s] (`lift_off_offset_remaining_m`). Measured no better on the walk
            grid (README, "Session 6").
    """

    stance: StanceConfig = field(default_factory=StanceConfig)
    balance: BalanceStrategyConfig = field(default_factory=BalanceStrategyConfig)
    optimise_lower_body: bool = True
    character_height_m: float = CHARACTER_HEIGHT_M
    engage_s: float = 1.0
    min_pelvis_height_m: float = 0.7
    com_velocity_window_s: float = 0.1
    hold_planted_toes: bool = True
    weight_shift_ramp_s: float = 0.25
    swing_hip_from_reference: bool = False
    flat_stance_feet: bool = False
    late_contact: str = "land"
    max_leg_extension: float | None = 0.98
    lift_off_criterion: str = "capture_point_over_foot"
    single_stance_pelvis: str = "character"
    swing_lift_off_blend_s: float = 0.0
    leg_targets: str = "operator"
    walker_legs: WalkerLegsConfig = field(default_factory=WalkerLegsConfig)

    def __post_init__(self) -> None:
        if self.leg_targets not in LEG_TARGETS:
            raise ValueError(f"leg_targets must be one of {LEG_TARGETS}, got {self.leg_targets!r}")
        if self.lift_off_criterion not in LIFT_OFF_CRITERIA:
            raise ValueError(
                f"lift_off_criterion must be one of {LIFT_OFF_CRITERIA}, "
                f"got {self.lift_off_criterion!r}"
            )
        if self.single_stance_pelvis not in SINGLE_STANCE_PELVIS:
            raise ValueError(
                f"single_stance_pelvis must be one of {SINGLE_STANCE_PELVIS}, "
                f"got {self.single_stance_pelvis!r}"
            )
        if self.late_contact not in LATE_CONTACT_POLICIES:
            raise ValueError(
                f"late_contact must be one of {LATE_CONTACT_POLICIES}, got {self.late_contact!r}"
            )
        if not (math.isfinite(self.swing_lift_off_blend_s) and self.swing_lift_off_blend_s >= 0):
            raise ValueError(
                f"swing_lift_off_blend_s must be finite and >= 0, got {self.swing_lift_off_blend_s}"
            )
        if not self.weight_shift_ramp_s >= 0:
            raise ValueError(f"weight_shift_ramp_s must be >= 0, got {self.weight_shift_ramp_s}")
        if not self.com_velocity_window_s > 0:
            raise ValueError(
                f"com_velocity_window_s must be positive, got {self.com_velocity_window_s}"
            )
        if not self.min_pelvis_height_m > 0:
            raise ValueError(
                f"min_pelvis_height_m must be positive, got {self.min_pelvis_height_m}"
            )
        if not self.engage_s >= 0:
            raise ValueError(f"engage_s must be >= 0, got {self.engage_s}")
        if not self.character_height_m > 0:
            raise ValueError(f"character_height_m must be positive, got {self.character_height_m}")


@dataclass(frozen=True)
class MotionOutput:
    """One tick of section 5: the controller's targets and what led to them (for logging)."""

    targets: ControlTargets
    stance: StanceState
    operator_stance: StanceState
    holding_reference: bool
    shifting_weight_to: StanceState | None  # section 5.1's FSM, see `StanceStateMachine`
    features: StyleFeatures
    # The operator's COM velocity [m/s] scaled to the character (eq 19's p_CC rate), before
    # the depth limit, the engage blend and the weight shift shape the controller's target.
    operator_com_velocity_in_world_m_per_s: np.ndarray
    reference_root_position_in_world_m: np.ndarray  # the operator's pelvis, scaled likewise
    # The operator's COM [m] in the character's world at the operator's scale (the frame of
    # `features`), for style fidelity.
    operator_com_in_world_m: np.ndarray
    # With the walker's legs: the (single, double) stance durations [s] it times its swing by
    # (`MotionStage.walker_timing_s`: its own, or the operator's rhythm); None otherwise.
    walker_timing_s: tuple[float, float] | None = None


def character_lower_body_geometry(
    rest_state: CharacterState, model: CharacterModel
) -> LowerBodyGeometry:
    """The character's legs measured on its rest pose (standing, heading +x, feet flat)."""
    positions = rest_state.link_frame_positions_in_world_m
    root = rest_state.root_position_in_world_m
    legs = {}
    for side, (hip, knee, ankle) in LEG_JOINT_NAMES.items():
        hip_m, knee_m, ankle_m = (positions[model.link_index(name)] for name in (hip, knee, ankle))
        legs[side] = LegGeometry(
            hip_offset_in_pelvis_m=tuple(hip_m - root),
            thigh_length_m=float(np.linalg.norm(knee_m - hip_m)),
            shank_length_m=float(np.linalg.norm(ankle_m - knee_m)),
            ankle_height_m=float(ankle_m[2]),
        )
    return LowerBodyGeometry(left=legs[Side.LEFT], right=legs[Side.RIGHT])


def lower_body_joint_positions(lower: LowerBodyPose) -> dict[str, np.ndarray]:
    """Section 5.3's legs as the character's joint positions (PyBullet's joint frames)."""
    joints = {}
    for side, (hip, knee, ankle) in LEG_JOINT_NAMES.items():
        leg = lower.leg(side)
        joints[hip] = _joint_frame_xyzw(leg.hip_rotation_in_pelvis_xyzw)
        # motion.pose bends the knee by +flexion about the pelvis-left axis; the URDF knee
        # axis is +z of the Y-up joint frame, which points right: the angle is -flexion.
        joints[knee] = np.atleast_1d(-leg.knee_flexion_rad)
        joints[ankle] = _joint_frame_xyzw(leg.ankle_rotation_xyzw)
    return joints


def _from_quat(q: np.ndarray) -> Quaternion:
    """``Rotation.from_quat(q)`` as a float tuple (it normalises)."""
    return quaternion.normalized(tuple(np.asarray(q, dtype=np.float64).tolist()))


def _joint_frame_xyzw(rotation_in_world_basis_xyzw: np.ndarray) -> np.ndarray:
    """`joint_map.to_pybullet_joint_frame` of ``Rotation.from_quat(q)``, on float tuples."""
    return np.array(to_pybullet_joint_quaternion(_from_quat(rotation_in_world_basis_xyzw)))


def held_while_planted(
    planted: dict[Side, np.ndarray | None],
    current: dict[Side, np.ndarray],
    stance: StanceState,
) -> dict[Side, np.ndarray]:
    """Per side, a foot quantity section 5.3 keeps "fixed by the current pose" (the ankle
    [m, world], the toe direction [world]).

    A foot the FSM puts in contact keeps the value it had when it was planted (the tick it
    entered contact); a swinging foot, or one just planted, gives its current value. The
    paper's "current pose" read afresh every tick is a neutral equilibrium: a foot that slips
    is re-targeted where it slipped to and nothing brings it back (measured: a standing
    operator with sensor noise spread the character's feet from 0.17 m to 0.47 m apart in
    1.1 s, and it fell at 1.4 s).
    """
    return {
        side: np.array(
            value if stance.in_contact(side) and value is not None else current[side],
            dtype=np.float64,
        )
        for side, value in planted.items()
    }


def toes_in_world(foot_orientation_in_world_xyzw: np.ndarray) -> np.ndarray:
    """The toe direction of a character foot link [world]: its +X (the URDF foot frame is
    x forward, y up, z sideways; PyBullet gives the link orientation in our Z-up world)."""
    return quaternion.apply(_from_quat(foot_orientation_in_world_xyzw), FOOT_FORWARD_IN_FOOT)


def velocity_over_window_m_per_s(times_s: np.ndarray, positions_m: np.ndarray) -> np.ndarray:
    """(p_last - p_first) / (t_last - t_first) over samples (N,) and (N, 3) [m/s].

    The mean velocity over the window (the actual times, not a nominal tick period); zero
    with fewer than two samples.
    """
    positions_m = np.asarray(positions_m, dtype=np.float64)
    if len(times_s) < 2:
        return np.zeros(positions_m.shape[1:])
    return (positions_m[-1] - positions_m[0]) / (float(times_s[-1]) - float(times_s[0]))


def _yaw_matrix(angle_rad: float) -> np.ndarray:
    """(1, 3, 3): the rotation by ``angle_rad`` about world Z, as scipy's `Rotation.apply`
    builds its matrix (a stack of one)."""
    return Rotation.from_rotvec([0.0, 0.0, angle_rad]).as_matrix()[np.newaxis]


def rotate_points(matrix: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N, 3) points rotated by a (1, 3, 3) rotation matrix: scipy 1.17's `Rotation.apply`
    for one rotation, by the same `np.matmul` calls as its Cython backend (so the same
    rounding) without the per-call cost of building a `Rotation` and validating its input."""
    if len(points) == 1:
        return np.matmul(matrix, points[0])
    return np.matmul(matrix, points, axes=[(-2, -1), (-1, -2), (-1, -2)])[0]


def operator_foot_heights_m(positions_in_world_m: np.ndarray) -> tuple[float, float]:
    """(left, right) ankle heights [m]: the FSM compares them (section 5.1)."""
    return (
        float(positions_in_world_m[Joint.ANKLE_LEFT, 2]),
        float(positions_in_world_m[Joint.ANKLE_RIGHT, 2]),
    )


def com_over_ankle_in_world_m(
    com_target_in_world_m: np.ndarray, ankle_in_world_m: np.ndarray
) -> np.ndarray:
    """The weight-shift COM target [m, world]: over the coming stance ankle horizontally, at
    ``com_target_in_world_m``'s height (the paper is silent: section 5.1 lifts the foot at once)."""
    return np.array([ankle_in_world_m[0], ankle_in_world_m[1], com_target_in_world_m[2]])


def capture_point_off_foot_m(
    point_in_world_m: np.ndarray, ankle_in_world_m: np.ndarray, toes_in_world: np.ndarray
) -> float:
    """How far [m] a horizontal point is from being over the foot for a lift-off: its
    sideways offset from the ankle (either way) and how far it lies behind the ankle, along
    the foot's toe direction; ahead of the ankle is free (walking, the swing foot catches a
    capture point that runs ahead; sideways only the stance foot can)."""
    toes = np.asarray(toes_in_world, dtype=np.float64)[:2]
    offset = np.asarray(point_in_world_m, dtype=np.float64)[:2] - np.asarray(ankle_in_world_m)[:2]
    length = float(np.hypot(*toes))
    if length < 1e-6:  # a foot on its toes or heel has no heading: the plain distance
        return float(np.hypot(*offset))
    toes = toes / length
    forward_m = float(offset @ toes)
    sideways_m = float(offset[0] * toes[1] - offset[1] * toes[0])
    return float(np.hypot(sideways_m, min(0.0, forward_m)))


def operator_swing_ankle_from_stance_m(
    operator_positions_in_world_m: np.ndarray, swing: Side
) -> np.ndarray:
    """The operator's swing ankle from their stance ankle [m, world x, y, z]."""
    positions = operator_positions_in_world_m
    return positions[_OPERATOR_ANKLE[swing]] - positions[_OPERATOR_ANKLE[swing.other]]


def operator_step_m(operator_positions_in_world_m: np.ndarray, swing: Side) -> np.ndarray:
    """The operator's swing ankle from their stance ankle [m, world x, y]: the step 5.3 scales
    onto the character's stance ankle (`lower_body.optimise_lower_body_pose`)."""
    return operator_swing_ankle_from_stance_m(operator_positions_in_world_m, swing)[:2]


def lift_off_offset_remaining_m(
    offset_at_lift_off_m: np.ndarray, elapsed_s: float, blend_s: float
) -> np.ndarray:
    """The part of the swing ankle's horizontal offset from its target at lift-off that is
    still kept ``elapsed_s`` into the swing: (1 - smoothstep(elapsed / blend)) of it [m, world
    x, y]; ``blend_s`` > 0.

    The target is 5.3's step (the operator's swing ankle from their stance ankle, scaled, put
    at the character's planted stance ankle) with the balance feedback's shift on it. At the
    operator's lift-off their foot is a whole step behind; a character whose last step was
    shorter (or that lifts later) has its foot elsewhere, and aiming the swing at that target
    first swings the foot back, where it touches down behind (an early contact ends the
    step). Starting the swing from where the foot lifted and handing it over to the target
    over ``blend_s`` keeps the landing the operator's (the paper is silent;
    MotionConfig.swing_lift_off_blend_s)."""
    if not blend_s > 0:
        raise ValueError(f"blend_s must be > 0, got {blend_s}")
    return (1.0 - smoothstep(elapsed_s / blend_s)) * np.asarray(offset_at_lift_off_m, float)


def blend_joint_positions(
    start: dict[str, np.ndarray], end: dict[str, np.ndarray], weight: float
) -> dict[str, np.ndarray]:
    """Per joint: slerp for quaternions (xyzw), linear for angles; weight 0 = start."""
    blended = {}
    for name, target in end.items():
        target = np.asarray(target, dtype=float)
        origin = np.asarray(start.get(name, target), dtype=float)
        if target.shape == (4,):
            blended[name] = np.array(slerp(origin, target, weight))
        else:
            blended[name] = origin + weight * (target - origin)
    return blended


class MotionStage:
    """Stateful (the FSM, the alignment, the previous targets); `update` once per tick."""

    def __init__(
        self,
        model: CharacterModel,
        rest_state: CharacterState,
        operator_height_m: float,
        operator_leg_length_m: float,
        control_period_s: float,
        config: MotionConfig | None = None,
        gravity_m_per_s2: float = WorldConfig.gravity_m_per_s2,
        use_compensation: bool = True,
    ) -> None:
        self.model = model
        self.config = config or MotionConfig()
        # The run's compensation switch (`ControllerConfig.use_compensation`): off, the walker
        # keeps its own timing even with `WalkerLegsConfig.timing_from_operator`.
        self.use_compensation = bool(use_compensation)
        if not gravity_m_per_s2 > 0:
            raise ValueError(f"gravity_m_per_s2 must be positive, got {gravity_m_per_s2}")
        self.gravity_m_per_s2 = float(gravity_m_per_s2)  # the world's, for the capture point
        if not operator_height_m > 0:
            raise ValueError(f"operator_height_m must be positive, got {operator_height_m}")
        if not operator_leg_length_m > 0:
            raise ValueError(f"operator_leg_length_m must be positive, got {operator_leg_length_m}")
        self.operator_height_m = float(operator_height_m)
        self.operator_leg_length_m = float(operator_leg_length_m)
        self.scale = self.config.character_height_m / self.operator_height_m
        self.geometry = character_lower_body_geometry(rest_state, model)
        # H_C / H_H of eq 9, as 5.3's leg IK scales the operator's steps (lower_body.py).
        self._leg_scale = self.geometry.leg_length_m / self.operator_leg_length_m
        self.fsm = StanceStateMachine(self.config.stance, control_period_s)
        # The operator's start COM is put on the character's (horizontally).
        self._character_start_xy = np.array(rest_state.com_position_in_world_m[:2])
        self._rest_joints = dict(rest_state.joint_positions)
        self._rest_com = np.array(rest_state.com_position_in_world_m)
        self._first_time_s: float | None = None
        self._character_start_root_z = float(rest_state.root_position_in_world_m[2])
        # (operator start COM x, y; operator-to-character yaw as a (1, 3, 3) matrix; operator
        # start COM z; operator start pelvis z), set on the first tick.
        self._alignment: tuple[np.ndarray, np.ndarray, float, float] | None = None
        self._ankle_links = {
            side: model.link_index(names[2]) for side, names in LEG_JOINT_NAMES.items()
        }
        self._knee_links = {
            side: model.link_index(names[1]) for side, names in LEG_JOINT_NAMES.items()
        }
        rest_ankles_z = [
            rest_state.link_frame_positions_in_world_m[link][2]
            for link in self._ankle_links.values()
        ]
        self._character_com_height_m = float(self._rest_com[2] - np.mean(rest_ankles_z))
        self._com_height_ratio: float | None = None
        # The COM may sink as far below its standing height as the pelvis may.
        self._min_com_height_m = self.config.min_pelvis_height_m - (
            self._character_start_root_z - float(self._rest_com[2])
        )
        # The operator's recent COM samples (time [s], position [m]) for its velocity.
        self._com_history: deque[tuple[float, np.ndarray]] = deque()
        self._features: StyleFeatures | None = None
        self._steady_steps = SteadyOperatorSteps()
        # The COM target [m, world] when the current weight shift began (None when not shifting).
        self._shift_start_com: np.ndarray | None = None
        self._held_legs: dict[str, np.ndarray] | None = None
        # The current swing: (side, lift-off time [s], the swing ankle's offset from its target
        # at lift-off [m, world x, y]); None in DS.
        self._swing_lift_off: tuple[Side, float, np.ndarray] | None = None
        self._was_landing = False
        self._walker_timing = (
            WalkerStanceTiming(
                self.config.walker_legs.min_single_stance_s,
                self.config.walker_legs.max_single_stance_s,
                self.config.walker_legs.max_lift_off_capture_offset_m,
            )
            if self.config.leg_targets == "walker"
            else None
        )
        walker = self.config.walker_legs
        # The walker's settings with the operator's step timing when that is on.
        self._walker_config = walker
        self._operator_step_timing = (
            OperatorStepTiming(
                walker.single_stance_s, walker.double_stance_s, walker.operator_timing_gain
            )
            if self.config.leg_targets == "walker" and walker.timing_from_operator
            else None
        )
        self._control_period_s = float(control_period_s)
        self._walker_heading_rad: float | None = None  # `_root_heading_rad`'s filter state
        # ``leg_targets="walker"``: (swing side, lift-off time [s], lift-off ankle [m, world],
        # with ``swing_path="operator"`` the operator's swing ankle from its stance ankle
        # then, scaled [m, world axes]).
        self._walker_swing: tuple[Side, float, np.ndarray, np.ndarray | None] | None = None
        # Where each foot the FSM puts on the ground was planted (ankle [m, world]); None while
        # it swings. Both feet stand at the start.
        self._planted_ankles: dict[Side, np.ndarray | None] = {
            side: np.array(rest_state.link_frame_positions_in_world_m[link])
            for side, link in self._ankle_links.items()
        }
        self._planted_toes: dict[Side, np.ndarray | None] = {
            side: toes_in_world(rest_state.link_orientations_in_world_xyzw[link])
            for side, link in self._ankle_links.items()
        }

    def to_character_world(self, points_in_operator_world_m: np.ndarray) -> np.ndarray:
        """Operator points (..., 3) moved into the character's world, at operator scale."""
        origin, yaw, _, _ = self._alignment
        points = np.asarray(points_in_operator_world_m, dtype=float)
        shifted = points - np.array([origin[0], origin[1], 0.0])
        moved = rotate_points(yaw, shifted.reshape(-1, 3)).reshape(points.shape)
        moved[..., :2] += self._character_start_xy
        return moved

    def _align(self, reference: ProcessedReference) -> None:
        positions = reference.joint_positions_in_world_m
        operator_heading = heading_rad(positions)
        self._alignment = (
            np.array(reference.com_position_in_world_m[:2]),
            _yaw_matrix(-operator_heading),
            float(reference.com_position_in_world_m[2]),
            float(positions[Joint.PELVIS][2]),
        )
        # h_C / h_H of the IPM (section 6.3): the COM heights over the ankles at the start.
        operator_ankles_z = np.min(positions[[Joint.ANKLE_LEFT, Joint.ANKLE_RIGHT], 2])
        operator_com_height_m = float(reference.com_position_in_world_m[2] - operator_ankles_z)
        if not operator_com_height_m > 0:
            raise ValueError(f"operator COM {operator_com_height_m} m over the ankles at the start")
        self._com_height_ratio = self._character_com_height_m / operator_com_height_m

    def _scaled(
        self,
        operator_point_in_character_world_m: np.ndarray,
        operator_start_z_m: float,
        character_start_z_m: float,
    ) -> np.ndarray:
        """An operator point's displacement from the start, scaled by H_C / H_H, added to
        the character's start (horizontally from its root, vertically from ``character_start_z_m``)."""
        xy = self._character_start_xy + self.scale * (
            operator_point_in_character_world_m[:2] - self._character_start_xy
        )
        z = character_start_z_m + self.scale * (
            operator_point_in_character_world_m[2] - operator_start_z_m
        )
        return np.array([xy[0], xy[1], z])

    @property
    def walker_timing_s(self) -> tuple[float, float]:
        """The (single, double) stance durations [s] the walker times its swing and steady
        gait by now (`walker_step_timing_s`)."""
        return self._walker_config.single_stance_s, self._walker_config.double_stance_s

    def update(self, reference: ProcessedReference, state: CharacterState) -> MotionOutput:
        if self._alignment is None:
            self._align(reference)
        positions = self.to_character_world(reference.joint_positions_in_world_m)
        com = self.to_character_world(reference.com_position_in_world_m)
        left_height, right_height = operator_foot_heights_m(positions)
        stance = self.fsm.update(
            left_height,
            right_height,
            state.feet_in_contact["left"],
            state.feet_in_contact["right"],
            lambda: self._weight_still_to_shift_m(state),
        )
        if self._walker_timing is not None:
            stance = self._walker_timing.update(
                self.fsm.operator_state,
                state.feet_in_contact,
                state.time_s,
                lambda: self._capture_point_off_feet_m(state),
            )
        steady_steps = self._steady_steps.update(self.fsm.operator_state, state.time_s)
        walker = self.config.walker_legs
        if self._operator_step_timing is not None:
            timing = walker_step_timing_s(
                walker,
                self._operator_step_timing.update(self.fsm.operator_state, state.time_s),
                walker_uses_operator_timing(walker, steady_steps, self.use_compensation),
            )
            if timing != (self._walker_config.single_stance_s, self._walker_config.double_stance_s):
                # Rebuilt (and validated) only when the timing moved.
                self._walker_config = dataclasses.replace(
                    self._walker_config, single_stance_s=timing[0], double_stance_s=timing[1]
                )
        if walker.steady_walk_speed_scale > 0 and self._walker_timing is not None:
            scale = steady_walk_speed_scale_now(
                walker, self._walker_config.speed_scale, steady_steps, self._control_period_s
            )
            if scale != self._walker_config.speed_scale:  # rebuilt (validated) only on a change
                self._walker_config = dataclasses.replace(self._walker_config, speed_scale=scale)
        self._features = extract_style_features(positions, com)
        root_heading = self._root_heading_rad(self._features.heading_rad)
        if self._walker_timing is not None:
            root_heading = root_heading_within_rad(
                root_heading,
                self._features.heading_rad,
                walker.root_heading_from_operator_within_rad,
            )
        root_in_world_basis = _from_quat(root_orientation_from_heading_xyzw(root_heading))
        _, _, _, operator_start_pelvis_z = self._alignment
        desired_com = self._com_on_support(stance, state)
        # The operator's COM velocity mapped like its position (the ankles are still).
        velocity = self._com_height_ratio * self._operator_com_velocity(reference.time_s, com)
        operator_velocity = velocity.copy()
        if desired_com[2] < self._min_com_height_m:  # held at the depth limit: no sinking
            desired_com[2], velocity[2] = self._min_com_height_m, 0.0
        reference_root = self._scaled(
            positions[Joint.PELVIS], operator_start_pelvis_z, self._character_start_root_z
        )
        if self._first_time_s is None:
            self._first_time_s = reference.time_s
        engage = (
            1.0
            if self.config.engage_s == 0
            else smoothstep((reference.time_s - self._first_time_s) / self.config.engage_s)
        )
        control_stance, human = stance, self._human_lipm(stance, positions, com)
        if engage < 1.0:
            desired_com = self._rest_com + engage * (desired_com - self._rest_com)
            velocity = engage * velocity
        shifting_to = self.fsm.shifting_to
        pelvis_shift = None
        if shifting_to is None:
            self._shift_start_com = None
        else:
            if self._shift_start_com is None:
                self._shift_start_com = desired_com
            # Not scaled by the engage ramp: a lift-off waits for this shift, even at the start.
            over_ankle = com_over_ankle_in_world_m(
                desired_com, self._ankle(state, shifting_to.swing_side.other)
            )
            ramp = (
                1.0
                if self.config.weight_shift_ramp_s == 0
                else smoothstep(self.fsm.weight_shift_s / self.config.weight_shift_ramp_s)
            )
            shifted_com = self._shift_start_com + ramp * (over_ankle - self._shift_start_com)
            pelvis_shift = (shifted_com - desired_com)[:2]
            desired_com = shifted_com
            velocity = np.zeros(3)
        swing_shift = self._swing_ankle_shift(
            stance, state, desired_com, velocity, positions, com, operator_velocity
        )
        lift_off_shift = self._lift_off_shift(
            stance, state, positions, reference.time_s, swing_shift
        )
        if lift_off_shift is not None:
            swing_shift = lift_off_shift if swing_shift is None else swing_shift + lift_off_shift
        legs_root = root_in_world_basis
        if self._walker_timing is not None and self.config.walker_legs.hips_from_operator_heading:
            legs_root = _from_quat(root_orientation_from_heading_xyzw(self._features.heading_rad))
        joints = self._joint_targets(
            reference, state, stance, positions, legs_root, pelvis_shift, swing_shift
        )
        if engage < 1.0:
            joints = blend_joint_positions(self._rest_joints, joints, engage)
        ankle_torques = None
        if self.config.leg_targets == "walker":
            walker_joints, ankle_torques = self._walker_legs(
                stance, state, operator_velocity, positions
            )
            # A double stance's bent knees are blended in from the rest pose (a 0.4 rad step
            # at the start jolted the ankles to 0.8 of what their soles hold); a swing is not:
            # a swing foot's targets scaled towards the rest pose do not lift it.
            if engage < 1.0 and stance.swing_side is None:
                walker_joints = blend_joint_positions(self._rest_joints, walker_joints, engage)
            joints.update(walker_joints)
            velocity = engage * walker_gait_velocity_in_world_m_per_s(
                self._walker_config, self._walker_heading_rad, operator_velocity
            )
        targets = ControlTargets(
            joint_positions=joints,
            root_orientation_in_world_xyzw=np.array(character_root_quaternion(root_in_world_basis)),
            com_position_in_world_m=desired_com,
            com_velocity_in_world_m_per_s=velocity,
            stance=control_stance,
            human=human,
            stance_ankle_torques_in_world_nm=ankle_torques,
            steady_operator_steps=steady_steps,
        )
        return MotionOutput(
            targets=targets,
            stance=stance,
            operator_stance=self.fsm.operator_state,
            holding_reference=self.fsm.holding_reference,
            shifting_weight_to=shifting_to,
            features=self._features,
            operator_com_velocity_in_world_m_per_s=operator_velocity,
            reference_root_position_in_world_m=reference_root,
            operator_com_in_world_m=com,
            walker_timing_s=self.walker_timing_s if self._walker_timing is not None else None,
        )

    def _root_heading_rad(self, operator_heading_rad: float) -> float:
        """The root's target heading [rad]: the operator's H, or with ``leg_targets="walker"``
        H low-passed over ``walker_legs.heading_time_constant_s`` (the walker's gait frame).
        H swings by +-5 deg within a walking stride (clip:walk), and the walker, turning its
        steps and pelvis with it, fell within 2 s where a fixed heading walked 10 s."""
        if self._walker_timing is None:
            return operator_heading_rad
        if self._walker_heading_rad is None:
            self._walker_heading_rad = operator_heading_rad
        else:
            self._walker_heading_rad = low_passed_heading_rad(
                self._walker_heading_rad,
                operator_heading_rad,
                self._control_period_s,
                self.config.walker_legs.heading_time_constant_s,
            )
        return self._walker_heading_rad

    def _walker_legs(
        self,
        stance: StanceState,
        state: CharacterState,
        operator_velocity_m_per_s: np.ndarray,
        operator_positions_m: np.ndarray,
    ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray] | None]:
        """``leg_targets="walker"``: the legs' targets of `walker_legs` (in single stance the
        swing timed from the tick it lifted), and the stance ankle's torque of the ankle
        strategy (None when off or in double stance)."""
        swing = stance.swing_side
        if swing is None:
            self._walker_swing = None
            return walker_double_stance_joint_targets(self.config.walker_legs), None
        config = self._walker_config
        operator_swing = (
            self._leg_scale * operator_swing_ankle_from_stance_m(operator_positions_m, swing)
            if config.swing_path == "operator"
            else None
        )
        if self._walker_swing is None or self._walker_swing[0] is not swing:
            self._walker_swing = (
                swing,
                state.time_s,
                self._ankle(state, swing).copy(),
                operator_swing,
            )
        _, lifted_s, lift_off_ankle, operator_swing_at_lift_off = self._walker_swing
        heading = self._walker_heading_rad
        operator_speed_m_per_s = forward_speed_m_per_s(heading, operator_velocity_m_per_s)
        ankle_target = swing_ankle_target_in_world_m(
            config,
            swing,
            state.time_s - lifted_s,
            lift_off_ankle,
            self._ankle(state, swing.other),
            state.com_position_in_world_m,
            state.com_velocity_in_world_m_per_s,
            heading,
            operator_speed_m_per_s,
            self.gravity_m_per_s2,
            None if operator_swing is None else (operator_swing, operator_swing_at_lift_off),
        )
        links = state.link_orientations_in_world_xyzw
        features = self._features
        style = config.swing_style_from_operator and features is not None
        joints = walker_leg_joint_targets(
            config,
            swing,
            ankle_target,
            state.link_frame_positions_in_world_m[self.model.link_index(f"{swing.value}_hip")],
            Rotation.from_quat(state.root_orientation_in_world_xyzw),
            Rotation.from_quat(links[self._knee_links[swing]]),
            heading,
            features.leg_plane_normal(swing) if style else None,
            features.ankle_twist_rad(swing) if style else 0.0,
        )
        if config.ankle_cop_gain == 0:
            return joints, None
        stance_side = swing.other
        torque = ankle_strategy_torque_in_world_nm(
            config,
            stance_side.value,
            state.time_s - lifted_s,
            self._ankle(state, stance_side),
            state.com_position_in_world_m,
            state.com_velocity_in_world_m_per_s,
            heading,
            operator_speed_m_per_s,
            self.model.total_mass_kg * self.gravity_m_per_s2,
            self.gravity_m_per_s2,
        )
        return joints, {stance_side.value: torque}

    def _swing_ankle_shift(
        self,
        stance: StanceState,
        state: CharacterState,
        desired_com_m: np.ndarray,
        desired_velocity_m_per_s: np.ndarray,
        operator_positions_m: np.ndarray,
        operator_com_m: np.ndarray,
        operator_velocity_scaled_m_per_s: np.ndarray,
    ) -> np.ndarray | None:
        """The swing-foot feedback in single stance: eq 12, or the capture-point step
        (`BalanceStrategyConfig.capture_point_step_gain`); None in DS or with zero gains."""
        balance = self.config.balance
        if stance.swing_side is None:
            return None
        stance_side = stance.swing_side.other
        ankle = self._ankle(state, stance_side)
        leg_scale = self._leg_scale
        if balance.capture_point_step_gain > 0:
            com = state.com_position_in_world_m
            omega_per_s = lipm_omega_per_s(com[2], self.gravity_m_per_s2)
            capture_point = capture_point_in_world_m(
                com, state.com_velocity_in_world_m_per_s, self.gravity_m_per_s2
            )
            return balance.capture_point_step_gain * capture_point_step_shift_m(
                capture_point[:2] - ankle[:2],
                operator_com_m[:2] - operator_positions_m[_OPERATOR_ANKLE[stance_side]][:2],
                operator_velocity_scaled_m_per_s,
                leg_scale,
                omega_per_s,
            )
        if balance.step_length_scale != 1.0:
            step = operator_step_m(operator_positions_m, stance.swing_side)
            return (balance.step_length_scale - 1.0) * leg_scale * step
        if balance.swing_position_gain_cd == 0 and balance.swing_velocity_gain_cv == 0:
            return None
        return swing_ankle_offset_m(
            self.geometry.leg_length_m,
            desired_com_m - ankle,
            state.com_position_in_world_m - ankle,
            desired_velocity_m_per_s,
            state.com_velocity_in_world_m_per_s,
            balance.swing_position_gain_cd,
            balance.swing_velocity_gain_cv,
        )

    def _lift_off_shift(
        self,
        stance: StanceState,
        state: CharacterState,
        positions: np.ndarray,
        time_s: float,
        feedback_shift_m: np.ndarray | None,
    ) -> np.ndarray | None:
        """`lift_off_offset_remaining_m` of this swing [m, world x, y] (None in DS or when it
        is off). The offset is taken on the swing's first tick against the target the legs
        are then given: the step from the stance ankle as it was planted (what
        `_optimised_legs` holds it at) plus ``feedback_shift_m`` (`_swing_ankle_shift`)."""
        blend_s = self.config.swing_lift_off_blend_s
        if blend_s == 0 or stance.swing_side is None:
            self._swing_lift_off = None
            return None
        swing = stance.swing_side
        if self._swing_lift_off is None or self._swing_lift_off[0] is not swing:
            planted = self._planted_ankles[swing.other]
            stance_ankle = self._ankle(state, swing.other) if planted is None else planted
            target = stance_ankle[:2] + self._leg_scale * operator_step_m(positions, swing)
            if feedback_shift_m is not None:
                target = target + feedback_shift_m
            self._swing_lift_off = (swing, time_s, self._ankle(state, swing)[:2] - target)
        _, lifted_s, offset = self._swing_lift_off
        return lift_off_offset_remaining_m(offset, time_s - lifted_s, blend_s)

    def _shank_in_motion_frames(self, state: CharacterState, side: Side) -> np.ndarray:
        """The character's shank orientation now in `motion.pose`'s frames: a PyBullet link
        orientation maps the Y-up URDF axes to the world, motion's frames are those axes
        turned back to Z up (identity on the rest pose)."""
        link = state.link_orientations_in_world_xyzw[self._knee_links[side]]
        return np.array(quaternion.compose(_from_quat(link), _URDF_AXES_TO_MOTION))

    def _ankle(self, state: CharacterState, side: Side) -> np.ndarray:
        return state.link_frame_positions_in_world_m[self._ankle_links[side]]

    def _weight_still_to_shift_m(self, state: CharacterState) -> tuple[float, float]:
        """(left, right): how far [m] the weight still is from each foot for a lift-off
        (`MotionConfig.lift_off_criterion`): "com_near_ankle", the horizontal distance from
        the COM to the ankle; "capture_point_over_foot", how far the capture point is from
        being over the foot (`capture_point_off_foot_m`)."""
        if self.config.lift_off_criterion == "com_near_ankle":
            com_xy = state.com_position_in_world_m[:2]
            return tuple(
                float(np.hypot(*(self._ankle(state, side)[:2] - com_xy)))
                for side in (Side.LEFT, Side.RIGHT)
            )
        off_feet = self._capture_point_off_feet_m(state)
        return off_feet[Side.LEFT], off_feet[Side.RIGHT]

    def _capture_point_off_feet_m(self, state: CharacterState) -> dict[Side, float]:
        """Each foot's `capture_point_off_foot_m` for the character's capture point [m]."""
        capture_point = capture_point_in_world_m(
            state.com_position_in_world_m,
            state.com_velocity_in_world_m_per_s,
            self.gravity_m_per_s2,
        )
        return {
            side: capture_point_off_foot_m(
                capture_point,
                self._ankle(state, side),
                toes_in_world(state.link_orientations_in_world_xyzw[self._ankle_links[side]]),
            )
            for side in Side
        }

    def _operator_com_velocity(self, time_s: float, com_m: np.ndarray) -> np.ndarray:
        history = self._com_history
        history.append((time_s, com_m))
        while history[0][0] < time_s - self.config.com_velocity_window_s - 1e-9:
            history.popleft()
        # Only the window's ends enter the velocity: no array of the whole history per tick.
        ends = (history[0], history[-1]) if len(history) > 1 else (history[0],)
        times, positions = zip(*ends, strict=True)
        return velocity_over_window_m_per_s(np.array(times), np.array(positions))

    def _com_on_support(self, stance: StanceState, state: CharacterState) -> np.ndarray:
        """The desired COM on the character's support ankles (`com_on_support_in_world_m`), or
        on points ahead of them (`BalanceStrategyConfig.com_support_ahead_of_ankle_m`)."""
        support = [stance.swing_side.other] if stance.swing_side is not None else list(Side)
        features = self._features
        segments = {
            Side.LEFT: features.com_to_left_ankle_m,
            Side.RIGHT: features.com_to_right_ankle_m,
        }
        ahead_m = self.config.balance.com_support_ahead_of_ankle_m
        ankles = []
        for side in support:  # on the ground, as section 5.3 puts a foot in contact
            link = self._ankle_links[side]
            ankle = state.link_frame_positions_in_world_m[link]
            point = np.array([ankle[0], ankle[1], self.geometry.leg(side).ankle_height_m])
            if ahead_m > 0.0:
                point = com_support_point_in_world_m(
                    point, toes_in_world(state.link_orientations_in_world_xyzw[link]), ahead_m
                )
            ankles.append(point)
        target = com_on_support_in_world_m(
            ankles, [segments[side] for side in support], self._com_height_ratio
        )
        margin_m = self.config.balance.single_stance_com_margin_m
        if stance.swing_side is None or margin_m == 0:
            return target
        foot = self._ankle_links[support[0]]
        return com_target_inside_sole_in_world_m(
            target,
            state.link_com_positions_in_world_m[foot],
            toes_in_world(state.link_orientations_in_world_xyzw[foot]),
            self.model.foot_length_m / 2,
            self.model.foot_width_m / 2,
            margin_m,
        )

    def _joint_targets(
        self,
        reference: ProcessedReference,
        state: CharacterState,
        stance: StanceState,
        positions: np.ndarray,
        root_in_world_basis: Quaternion,
        pelvis_shift_in_world_m: np.ndarray | None,
        swing_ankle_shift_in_world_m: np.ndarray | None,
    ) -> dict[str, np.ndarray]:
        pose = reference.pose
        joints: dict[str, np.ndarray] = {
            name: np.asarray(q) for name, q in pose.joint_rotations_xyzw.items()
        }
        joints.update({name: np.asarray(a) for name, a in pose.joint_angles_rad.items()})
        landing = (
            self.fsm.holding_reference
            and self.config.late_contact == "land"
            and self.config.optimise_lower_body
        )
        if self.config.optimise_lower_body:
            # Landing a late swing foot: the legs of a double stance with the swing foot put
            # down where it hovers (it is planted there until it touches the ground).
            joints.update(
                self._optimised_legs(
                    state,
                    StanceState.DOUBLE_STANCE if landing else stance,
                    positions,
                    root_in_world_basis,
                    pelvis_shift_in_world_m,
                    swing_ankle_shift_in_world_m,
                )
            )
        if self.config.swing_hip_from_reference and stance.swing_side is not None and not landing:
            hip = LEG_JOINT_NAMES[stance.swing_side][0]
            joints[hip] = np.asarray(pose.joint_rotations_xyzw[hip])
        if self._was_landing and not landing and stance.swing_side is None:
            # Landed: both feet are planted where they are now, not where the landing aimed.
            self._planted_ankles = dict.fromkeys(Side)
            self._planted_toes = dict.fromkeys(Side)
        self._was_landing = landing
        leg_names = [name for names in LEG_JOINT_NAMES.values() for name in names]
        if self.fsm.holding_reference and not landing and self._held_legs is not None:
            # Late contact (5.1): keep the legs' reference until the swing foot lands.
            joints.update(self._held_legs)
        else:
            self._held_legs = {name: joints[name] for name in leg_names}
        swing = stance.swing_side
        for side in Side:
            hip = LEG_JOINT_NAMES[side][0]
            if swing is not None and side is not swing:
                joints[hip] = stance_hip_blend_xyzw(
                    joints[hip],
                    state.joint_positions[hip],
                    self.config.balance.stance_hip_weight_w0,
                )
        return joints

    def _optimised_legs(
        self,
        state: CharacterState,
        stance: StanceState,
        positions: np.ndarray,
        root_in_world_basis: Quaternion,
        pelvis_shift_in_world_m: np.ndarray | None,
        swing_ankle_shift_in_world_m: np.ndarray | None,
    ) -> dict[str, np.ndarray]:
        ankles = held_while_planted(
            self._planted_ankles,
            {
                side: state.link_frame_positions_in_world_m[link]
                for side, link in self._ankle_links.items()
            },
            stance,
        )
        toes = held_while_planted(
            self._planted_toes,
            {
                side: toes_in_world(state.link_orientations_in_world_xyzw[link])
                for side, link in self._ankle_links.items()
            },
            stance,
        )
        self._planted_ankles = {
            side: ankles[side] if stance.in_contact(side) else None for side in Side
        }
        self._planted_toes = {
            side: toes[side] if stance.in_contact(side) else None for side in Side
        }
        lower = optimise_lower_body_pose(
            stance,
            positions,
            self._features,
            operator_leg_length_m=self.operator_leg_length_m,
            character=self.geometry,
            character_ankles_in_world_m=ankles,
            character_ground_height_m=0.0,
            pelvis_orientation_in_world_xyzw=np.array(root_in_world_basis),
            min_pelvis_height_m=self.config.min_pelvis_height_m,
            planted_toes_in_world=toes if self.config.hold_planted_toes else None,
            pelvis_shift_in_world_m=pelvis_shift_in_world_m,
            swing_ankle_shift_in_world_m=swing_ankle_shift_in_world_m,
            max_leg_extension=self.config.max_leg_extension,
            current_shank_orientations_in_world_xyzw=(
                {side: self._shank_in_motion_frames(state, side) for side in Side}
                if self.config.flat_stance_feet
                else None
            ),
            single_stance_pelvis_xy_in_world_m=(
                state.root_position_in_world_m[:2]
                if self.config.single_stance_pelvis == "character"
                else None
            ),
        )
        return lower_body_joint_positions(lower)

    def _human_lipm(
        self, stance: StanceState, positions: np.ndarray, com: np.ndarray
    ) -> HumanLipm | None:
        """The operator's LIPM of eq 21-23 in single stance (CoP at the stance ankle)."""
        swing = stance.swing_side
        if swing is None:
            return None
        ankle = positions[_OPERATOR_ANKLE[swing.other]]
        height = float(com[2] - ankle[2])
        if not height > 0:
            return None
        return HumanLipm(com_minus_cop_horizontal_m=(com - ankle)[:2], com_height_m=height)
