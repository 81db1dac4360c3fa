"""Missing operator input (issue 7): hold a safe standing reference until the operator returns.

While frames stop (a dropout, the body out of view) the processing stage keeps returning its
last sample (`processing.interpolation`: "a late or dropped frame makes the output wait at the
last sample"), so the motion stage sees an operator frozen mid-motion. When no fresh frame has
arrived for `InputWatchConfig.lost_after_s`, `InputWatch` reports the input lost and its
fallback weight rises smoothly from 0 (the operator's targets) to 1 (`standing_fallback_targets`:
double stance on the feet where they are, the COM over the middle of the feet at standing
height, the rest pose's upper body, the heading kept); on the first fresh frame it reports the
input resumed and the weight falls back to 0.

The motion stage keeps being fed through the loss (the frozen reference): its stance FSM, its
planted feet and its operator-to-character alignment stay continuous, so on return its targets
are the operator's at once and only the weight moves. Re-engaging it instead would re-align the
operator's new position onto the character's, losing the walk's accumulated offset.
`InputFallback` is the whole policy for one run, as `teleop.TeleopRun` wires it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from styleteleop.control.targets import ControlTargets
from styleteleop.motion.balance import root_orientation_from_heading_xyzw
from styleteleop.motion.geometry import LowerBodyGeometry, Side
from styleteleop.motion.lower_body import LegTarget, LowerBodyPose
from styleteleop.motion.pose import (
    ankle_rotation_xyzw,
    flat_foot_orientation_in_world_xyzw,
    hip_position_in_world_m,
    solve_leg_ik,
)
from styleteleop.motion.stage import (
    LEG_JOINT_NAMES,
    blend_joint_positions,
    character_lower_body_geometry,
    lower_body_joint_positions,
    smoothstep,
    toes_in_world,
)
from styleteleop.motion.stance import StanceState
from styleteleop.processing.joint_map import character_root_quaternion
from styleteleop.sim.character import CharacterModel, CharacterState, root_heading_rad

# A leg asked to reach further than this fraction of thigh + shank lowers the pelvis instead:
# a straight knee is a singular target (no knee torque raises the pelvis). 0.995 bends the
# knees 0.2 rad at the rest height less 4 mm; the operator-driven stand asks for 0.29 rad.
MAX_LEG_REACH_FRACTION = 0.995


@dataclass(frozen=True)
class InputWatchConfig:
    """When the operator counts as lost and how fast the character changes over.

    Attributes:
        lost_after_s: no fresh frame for longer than this [s] and the input is lost. 0.3 s is
            4.8 frame periods at the paper's 16 Hz (9 at 30 Hz): the default sensor model's
            2 % random drops never leave a gap over 0.125 s in 20 s of `clip:walk` or
            `clip:stand`, and the interpolator already holds the last sample that long, so a
            shorter timeout would react to ordinary drops and a longer one leaves a walking
            character on a frozen mid-step reference for longer.
        blend_to_fallback_s: the targets move from the operator's to the fallback over this
            long [s] (smoothstep), half the engage blend: the fallback is near the pose the
            character is in.
        blend_to_operator_s: and back over this long [s] once frames return; the returning
            operator may be anywhere, so as long as the start of a run's engage blend
            (`MotionConfig.engage_s`, 1 s).
    """

    lost_after_s: float = 0.3
    blend_to_fallback_s: float = 0.5
    blend_to_operator_s: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lost_after_s) and self.lost_after_s > 0):
            raise ValueError(
                f"InputWatchConfig.lost_after_s must be finite and > 0, got {self.lost_after_s}"
            )
        for name in ("blend_to_fallback_s", "blend_to_operator_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"InputWatchConfig.{name} must be finite and >= 0, got {value}")


@dataclass(frozen=True)
class InputStatus:
    """One tick of the watch.

    Attributes:
        lost: no fresh frame for longer than `lost_after_s`.
        fallback_weight: 0 = the operator's targets, 1 = the standing fallback's.
        event: ``input_lost`` or ``input_resumed`` on the tick the state changes, else None
            (an events.jsonl record: ``time_s``, ``kind``, and the frame age or the outage).
    """

    lost: bool
    fallback_weight: float
    event: dict[str, Any] | None = None


def ramp_progress(progress: float, dt_s: float, ramp_s: float, towards_one: bool) -> float:
    """A linear ramp variable in [0, 1] moved by ``dt_s / ramp_s`` up or down (0 s: jumps)."""
    if ramp_s == 0:
        return 1.0 if towards_one else 0.0
    step = dt_s / ramp_s
    return min(1.0, progress + step) if towards_one else max(0.0, progress - step)


class InputWatch:
    """Stateful: lost or not, and where the blend is. `update` once per control tick."""

    def __init__(self, config: InputWatchConfig | None = None) -> None:
        self.config = config or InputWatchConfig()
        self._lost = False
        self._lost_since_s: float | None = None
        self._progress = 0.0  # linear; the weight is its smoothstep, so reversals stay C0
        self._last_time_s: float | None = None

    def update(self, time_s: float, frame_age_s: float) -> InputStatus:
        """The status at tick ``time_s`` [s], the newest frame being ``frame_age_s`` old [s]."""
        config = self.config
        dt_s = 0.0 if self._last_time_s is None else time_s - self._last_time_s
        self._last_time_s = time_s
        event = None
        lost = frame_age_s > config.lost_after_s
        if lost and not self._lost:
            self._lost_since_s = time_s - frame_age_s  # when the newest frame arrived
            event = {"time_s": time_s, "kind": "input_lost", "frame_age_s": frame_age_s}
        elif self._lost and not lost:
            event = {
                "time_s": time_s,
                "kind": "input_resumed",
                "without_frames_s": time_s - frame_age_s - self._lost_since_s,
            }
        self._lost = lost
        ramp_s = config.blend_to_fallback_s if lost else config.blend_to_operator_s
        self._progress = ramp_progress(self._progress, dt_s, ramp_s, towards_one=lost)
        return InputStatus(lost, smoothstep(self._progress), event)


def feet_middle_xy(state: CharacterState, model: CharacterModel) -> np.ndarray:
    """The middle of the feet [m, world, horizontal]: the midpoint of the two ankles.

    The ankles, not the foot boxes' centres: those lie 4.5 cm ahead of the rest pose's COM,
    and a COM target there leaned the standing character 4.4 cm forward against its rest-pose
    legs during a 1 s dropout (measured); the motion stage's COM targets are on the ankles too.
    """
    positions = state.link_frame_positions_in_world_m
    return 0.5 * sum(
        positions[model.link_index(names[2])][:2] for names in LEG_JOINT_NAMES.values()
    )


@dataclass(frozen=True)
class StandingReference:
    """What the fallback keeps of the character's rest pose (measured once, at the start).

    Attributes:
        joint_positions: the rest pose's joint positions (its upper body is the fallback's).
        com_height_m: the standing COM height above the ground [m].
        root_height_m: the standing root (pelvis) height above the ground [m].
        root_from_feet_middle_m: (2,) the root's horizontal offset from the middle of the feet
            [m], in the heading frame (x forward, y left).
        geometry: the legs, for the IK.
    """

    joint_positions: dict[str, np.ndarray]
    com_height_m: float
    root_height_m: float
    root_from_feet_middle_m: np.ndarray
    geometry: LowerBodyGeometry

    @classmethod
    def from_rest(
        cls, rest: CharacterState, model: CharacterModel, geometry: LowerBodyGeometry
    ) -> StandingReference:
        """From the character standing in its start pose (heading +x, on the ground)."""
        offset = rest.root_position_in_world_m[:2] - feet_middle_xy(rest, model)
        heading = root_heading_rad(rest.root_orientation_in_world_xyzw)
        c, s = math.cos(heading), math.sin(heading)
        return cls(
            joint_positions=dict(rest.joint_positions),
            com_height_m=float(rest.com_position_in_world_m[2]),
            root_height_m=float(rest.root_position_in_world_m[2]),
            root_from_feet_middle_m=np.array(
                [c * offset[0] + s * offset[1], -s * offset[0] + c * offset[1]]
            ),
            geometry=geometry,
        )


def reachable_pelvis_height_m(
    pelvis_xy_m: np.ndarray,
    pelvis_orientation_in_world_xyzw: np.ndarray,
    ankles_in_world_m: dict[Side, np.ndarray],
    geometry: LowerBodyGeometry,
    max_reach_fraction: float = MAX_LEG_REACH_FRACTION,
) -> float:
    """The highest pelvis z [m] at which both ankles are within ``max_reach_fraction`` of
    their leg's length from their hips (the hip's horizontal offset does not change with z)."""
    heights = []
    for side in Side:
        leg = geometry.leg(side)
        at_zero = hip_position_in_world_m(
            np.array([pelvis_xy_m[0], pelvis_xy_m[1], 0.0]), pelvis_orientation_in_world_xyzw, leg
        )
        horizontal_m = float(np.hypot(*(at_zero[:2] - ankles_in_world_m[side][:2])))
        reach_m = max_reach_fraction * (leg.thigh_length_m + leg.shank_length_m)
        vertical_m = math.sqrt(max(reach_m**2 - horizontal_m**2, 0.0))
        heights.append(float(ankles_in_world_m[side][2]) + vertical_m - float(at_zero[2]))
    return min(heights)


def fallback_lower_body_pose(
    state: CharacterState, model: CharacterModel, standing: StandingReference
) -> LowerBodyPose:
    """The fallback's legs on the character as it is now (section 5.3's IK, no operator).

    Each foot laid flat where it is (ankle x, y kept, at its flat-foot height; toes kept); the
    pelvis at the character's current heading, at the rest pose's offset from the middle of
    the feet and at its standing height (lowered where a leg could not reach); each leg in the
    plane normal to the pelvis's left axis (knees forward).
    """
    heading = root_heading_rad(state.root_orientation_in_world_xyzw)
    pelvis_in_world_basis = root_orientation_from_heading_xyzw(heading)
    c, s = math.cos(heading), math.sin(heading)
    offset = standing.root_from_feet_middle_m
    pelvis_xy = feet_middle_xy(state, model) + np.array(
        [c * offset[0] - s * offset[1], s * offset[0] + c * offset[1]]
    )
    geometry = standing.geometry
    positions = state.link_frame_positions_in_world_m
    ankles = {}
    for side, names in LEG_JOINT_NAMES.items():
        ankle = positions[model.link_index(names[2])]
        ankles[side] = np.array([ankle[0], ankle[1], geometry.leg(side).ankle_height_m])
    pelvis_z = min(
        standing.root_height_m,
        reachable_pelvis_height_m(pelvis_xy, pelvis_in_world_basis, ankles, geometry),
    )
    pelvis = np.array([pelvis_xy[0], pelvis_xy[1], pelvis_z])
    left_axis = np.array([-s, c, 0.0])
    legs = {}
    for side, names in LEG_JOINT_NAMES.items():
        leg = geometry.leg(side)
        solution = solve_leg_ik(
            hip_position_in_world_m(pelvis, pelvis_in_world_basis, leg),
            ankles[side],
            pelvis_in_world_basis,
            left_axis,
            leg.thigh_length_m,
            leg.shank_length_m,
        )
        toes = toes_in_world(state.link_orientations_in_world_xyzw[model.link_index(names[2])])
        legs[side] = LegTarget(
            hip_rotation_in_pelvis_xyzw=solution.hip_rotation_in_pelvis_xyzw,
            knee_flexion_rad=solution.knee_flexion_rad,
            ankle_rotation_xyzw=ankle_rotation_xyzw(
                solution.chain.shank_orientation_in_world_xyzw,
                flat_foot_orientation_in_world_xyzw(toes),
            ),
            ankle_target_in_world_m=ankles[side],
            reached=solution.reached,
        )
    return LowerBodyPose(pelvis, pelvis_in_world_basis, legs[Side.LEFT], legs[Side.RIGHT])


def standing_fallback_targets(
    state: CharacterState, model: CharacterModel, standing: StandingReference
) -> ControlTargets:
    """The safe standing reference on the character as it is now: double stance on the legs
    of `fallback_lower_body_pose`, the rest pose's upper body, the root level at the current
    heading, and the COM target at rest over the middle of the feet at its standing height
    (lowered as far as the pelvis was)."""
    lower = fallback_lower_body_pose(state, model, standing)
    joints = dict(standing.joint_positions)
    joints.update(lower_body_joint_positions(lower))
    pelvis_z = float(lower.pelvis_position_in_world_m[2])
    com_z = standing.com_height_m - (standing.root_height_m - pelvis_z)
    feet_middle = feet_middle_xy(state, model)
    return ControlTargets(
        joint_positions=joints,
        root_orientation_in_world_xyzw=np.array(
            character_root_quaternion(
                tuple(float(v) for v in lower.pelvis_orientation_in_world_xyzw)
            )
        ),
        com_position_in_world_m=np.array([feet_middle[0], feet_middle[1], com_z]),
        com_velocity_in_world_m_per_s=np.zeros(3),
        stance=StanceState.DOUBLE_STANCE,
    )


def blend_targets(
    operator: ControlTargets, fallback: ControlTargets, fallback_weight: float
) -> ControlTargets:
    """The operator's targets moved ``fallback_weight`` of the way to the fallback's.

    Joints and the root orientation by slerp (angles linearly), the COM and its velocity
    linearly. The stance and the operator's LIPM (eq 21-23) are discrete: the operator's
    below weight 0.5, the fallback's (double stance, no LIPM) from 0.5 on.
    """
    if not 0.0 <= fallback_weight <= 1.0:
        raise ValueError(f"fallback_weight must be in [0, 1], got {fallback_weight}")
    w = fallback_weight
    root = blend_joint_positions(
        {"root": operator.root_orientation_in_world_xyzw},
        {"root": fallback.root_orientation_in_world_xyzw},
        w,
    )["root"]
    on_fallback = w >= 0.5
    return ControlTargets(
        joint_positions=blend_joint_positions(
            operator.joint_positions, fallback.joint_positions, w
        ),
        root_orientation_in_world_xyzw=root,
        com_position_in_world_m=(1 - w) * np.asarray(operator.com_position_in_world_m)
        + w * np.asarray(fallback.com_position_in_world_m),
        com_velocity_in_world_m_per_s=(1 - w) * np.asarray(operator.com_velocity_in_world_m_per_s)
        + w * np.asarray(fallback.com_velocity_in_world_m_per_s),
        stance=fallback.stance if on_fallback else operator.stance,
        human=fallback.human if on_fallback else operator.human,
    )


class InputFallback:
    """One run's missing-input policy: the watch, and the fallback it blends toward (placed on
    the feet where they are when a blend toward it begins, kept until the weight is 0 again)."""

    def __init__(
        self, model: CharacterModel, rest: CharacterState, config: InputWatchConfig | None = None
    ) -> None:
        self.model = model
        self.standing = StandingReference.from_rest(
            rest, model, character_lower_body_geometry(rest, model)
        )
        self.watch = InputWatch(config)
        self._fallback: ControlTargets | None = None

    def targets(
        self, state: CharacterState, operator: ControlTargets, frame_age_s: float
    ) -> tuple[ControlTargets, InputStatus]:
        """The controller's targets at this tick and the watch's status."""
        status = self.watch.update(state.time_s, frame_age_s)
        if status.fallback_weight == 0.0:
            self._fallback = None
            return operator, status
        if self._fallback is None:
            self._fallback = standing_fallback_targets(state, self.model, self.standing)
        return blend_targets(operator, self._fallback, status.fallback_weight), status

    def forget_pose(self) -> None:
        """The character was moved (a reset): place the fallback afresh at the next tick."""
        self._fallback = None
