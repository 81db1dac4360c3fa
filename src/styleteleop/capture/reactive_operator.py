"""A virtual operator who watches the character and reacts to a push (paper §7.4.2, Fig. 12).

No human is in the loop of the tests and benches, so this operator stands in for one: it
watches the character as a person watching the screen would (the character's horizontal COM
motion and its root tilt, nothing the screen does not show: no contact forces), and when
what it sees leaves its threshold it reacts, after a human reaction time, with one of the
paper's two patterns, on its own human-sized body (`VirtualHumanBody`, Table 2):

- ``step``: a recovery step towards the fall direction, then the other foot brought alongside
  (the paper's operator "lifts his left leg ... then lifts his right leg to achieve a more
  stable standing pose"); the pelvis moves over the new support as the feet do;
- ``wave``: both arms windmill in the sagittal plane, the hands going over the top towards
  the fall (the reaction torque on the trunk tilts it back against the fall).

Then it stands again, and watches again. Its frames are sampled at the capture rate, passed
through the sensor model (`sensor_noise`) and handed to the loop like any other source's.

What it sees as a fall (`character_looks_falling`): a jolt, the horizontal COM velocity
changing faster than ``com_jolt_threshold_m_per_s2`` between two watched ticks (a hit: the
velocity jumps at once), or a COM moving faster than ``com_speed_threshold_m_per_s``, or a
root tilted more than ``tilt_threshold_deg`` (a fall that builds up without a jolt). The
standing character sways by itself (the operator's sensor noise goes through the pipeline):
its horizontal COM speed reaches 0.21 m/s, more than the 0.17 m/s a 5 N s ball gives, so a
speed threshold sees that hit only once the fall is under way (0.58 s late at 0.18 m/s,
issue 6); the jolt sees it in the tick of the hit (see ``com_jolt_threshold_m_per_s2``).

Frames: the operator stands at the origin of its own world facing +x. The fall direction is
taken in the character's heading frame (its root yaw removed) and used in the operator's,
so the operator steps the way the character falls whatever the two headings are.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.capture.deepmimic_clip import CLIP_FORMAT, sensed_virtual_frames
from styleteleop.capture.frame import OperatorFrame, Recording
from styleteleop.capture.online import TICK_TOLERANCE_S
from styleteleop.capture.sensor_noise import SensorNoiseConfig
from styleteleop.capture.virtual_body import VirtualHumanBody, humanoid_skeleton
from styleteleop.conventions import Y_UP_TO_Z_UP
from styleteleop.sim.character import CharacterState

STRATEGIES = ("step", "wave", "none")
LEGS = ("left", "right")
# A fall more than 30 degrees off the sagittal plane is met with a side step of the leg on
# that side (the loaded-leg side step of lateral perturbations); a sagittal one with the
# preferred leg.
SIDE_STEP_MIN_LATERAL = math.sin(math.radians(30.0))
FORWARD_IN_HEADING = np.array([1.0, 0.0, 0.0])
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class ReactiveOperatorConfig:
    """The reactive operator: what it watches, how fast it reacts, how it moves.

    Attributes:
        strategy: ``step``, ``wave`` or ``none`` (watches, never reacts: the baseline).
        operator_height_m: stature of the operator's body [m].
        capture_rate_hz: the virtual camera's frame rate [Hz].
        reaction_time_s: from seeing the fall to starting to move [s] (humans: 0.2-0.25 s).
        watch_from_s: the operator starts watching at this time [s] (after the engage blend,
            whose own motion is not a fall).
        com_speed_threshold_m_per_s: horizontal COM speed of the character seen as a fall
            [m/s]. Standing still (as above, seeds 0-5) the COM peaks at 0.09-0.21 m/s:
            0.18 m/s saw a fall at 1.55 m, seed 2 (6.5 s), and the operator stepped.
        com_jolt_threshold_m_per_s2: horizontal COM acceleration, the velocity change
            between two watched ticks over their interval, seen as a hit [m/s^2]. Measured
            on the loop's 133 Hz control ticks, default noise, from 2 s on: this operator
            standing still (20 s, no ball, 1.55/1.75/1.95 m x seeds 0-2) peaks at 8.0 m/s^2
            (8.7 under an earlier controller default; `clip:stand`'s operator at 6.1); the
            5 N s ball of `scenarios.push` gives 13.3-15.5 m/s^2 in the tick of the hit; 11
            is about their geometric mean. Checked on seeds 3-5 (not used to choose it):
            peak 8.4 m/s^2, no reaction in 9 runs.
        tilt_threshold_deg: root tilt from vertical seen as a fall [deg].
        preferred_leg: the leg that steps for a fall in the sagittal plane.
        step_length_m: how far the stepping foot moves along the fall direction [m].
        step_height_m: foot clearance at mid-swing [m].
        step_s: duration of the recovery step, lift to touch-down [s].
        transfer_s: the pelvis comes over the new support during this time after the lift [s].
        close_s: duration of the step bringing the other foot alongside [s].
        wave_s: duration of the arm windmill [s].
        wave_cycles: whole arm circles in ``wave_s``. One quick circle (0.8 s, as fast at its
            peak as each of the two circles in 1.6 s that this operator made before session
            21): its arms speed up while the hit's backward drift is still being taken out
            and have slowed again before the COM is back over the feet. The second of two
            circles spun the arms down and up again over a COM already back, unloading a
            foot: of push-wave's 15 noise seeds (0-14) the two circles kept 3 up, their feet
            sliding 8-25 cm, and the one circle 12, the feet of 10 of them within 3.5 cm
            (docs/walk-investigation.md, "Session 21"). The operator circles again if it
            still sees a fall after ``settle_s``.
        settle_s: standing still after a reaction before watching again [s].
        noise: the sensor model the frames go through.
        seed: the sensor model's seed.
    """

    strategy: str = "step"
    operator_height_m: float = 1.75
    capture_rate_hz: float = 16.0
    reaction_time_s: float = 0.22
    watch_from_s: float = 2.0
    com_speed_threshold_m_per_s: float = 0.25
    com_jolt_threshold_m_per_s2: float = 11.0
    tilt_threshold_deg: float = 5.0
    preferred_leg: str = "right"
    step_length_m: float = 0.30
    step_height_m: float = 0.08
    step_s: float = 0.35
    transfer_s: float = 0.6
    close_s: float = 0.5
    wave_s: float = 0.8
    wave_cycles: int = 1
    settle_s: float = 1.0
    noise: SensorNoiseConfig = field(default_factory=SensorNoiseConfig)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValueError(f"strategy must be one of {STRATEGIES}, got {self.strategy!r}")
        if self.preferred_leg not in LEGS:
            raise ValueError(f"preferred_leg must be one of {LEGS}, got {self.preferred_leg!r}")
        positive = (
            "capture_rate_hz",
            "com_speed_threshold_m_per_s",
            "com_jolt_threshold_m_per_s2",
            "tilt_threshold_deg",
            "step_length_m",
            "step_s",
            "transfer_s",
            "close_s",
            "wave_s",
        )
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value}")
        for name in ("reaction_time_s", "watch_from_s", "step_height_m", "settle_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        if not (isinstance(self.wave_cycles, int) and self.wave_cycles >= 1):
            raise ValueError(f"wave_cycles must be an integer >= 1, got {self.wave_cycles}")
        VirtualHumanBody(self.operator_height_m)  # raises on a stature out of range

    @property
    def reaction_duration_s(self) -> float:
        """How long the reaction's movement lasts [s], from its start."""
        if self.strategy == "step":
            return max(self.step_s + self.close_s, self.transfer_s + self.close_s)
        return self.wave_s


def min_jerk(u: float) -> float:
    """Minimum-jerk progress 10u^3 - 15u^4 + 6u^5 on [0, 1] (clamped): the profile of human
    point-to-point movements (Flash and Hogan 1985), zero speed and acceleration at both ends."""
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


def root_up_in_world(root_orientation_in_world_xyzw: np.ndarray) -> np.ndarray:
    """The character's up axis: its root link is authored Y-up, loaded turned by
    `Y_UP_TO_Z_UP`, so the root's rotation relative to that load turns world z."""
    upright = Rotation.from_quat(root_orientation_in_world_xyzw) * Y_UP_TO_Z_UP.inv()
    return upright.apply(UP)


def fall_direction_in_heading(
    state: CharacterState, motion_in_world: np.ndarray | None = None
) -> np.ndarray:
    """The unit horizontal direction the character falls towards, in its heading frame.

    ``motion_in_world`` (a jolt's velocity change) when given, else the COM's horizontal
    velocity when it is moving; else the direction the root's up axis leans to. The heading
    frame is the world turned by the root's yaw (x forward, z up).
    """
    root = Rotation.from_quat(state.root_orientation_in_world_xyzw)
    forward = root.apply(FORWARD_IN_HEADING)
    to_heading = Rotation.from_euler("z", -math.atan2(forward[1], forward[0]))
    velocity = np.array(
        state.com_velocity_in_world_m_per_s if motion_in_world is None else motion_in_world,
        dtype=float,
    )
    velocity[2] = 0.0
    lean = root_up_in_world(state.root_orientation_in_world_xyzw)
    lean[2] = 0.0
    horizontal = velocity if np.linalg.norm(velocity) > 1e-6 else lean
    direction = to_heading.apply(horizontal)
    norm = np.linalg.norm(direction[:2])
    return np.array([1.0, 0.0, 0.0]) if norm < 1e-9 else np.array([*direction[:2] / norm, 0.0])


def horizontal_com_jolt_m_per_s2(
    previous_velocity_in_world_m_per_s: np.ndarray,
    velocity_in_world_m_per_s: np.ndarray,
    interval_s: float,
) -> float:
    """|v_xy(t) - v_xy(t - dt)| / dt [m/s^2]: how fast the horizontal COM velocity changed
    between two views of the character ``interval_s`` apart."""
    if not interval_s > 0:
        raise ValueError(f"interval_s must be > 0, got {interval_s}")
    change = (
        np.asarray(velocity_in_world_m_per_s)[:2]
        - np.asarray(previous_velocity_in_world_m_per_s)[:2]
    )
    return float(np.linalg.norm(change)) / interval_s


def character_looks_falling(
    state: CharacterState, config: ReactiveOperatorConfig, jolt_m_per_s2: float = 0.0
) -> bool:
    """What the operator sees: a COM jolt (`horizontal_com_jolt_m_per_s2` since its last
    view), horizontal COM speed or root tilt beyond its thresholds."""
    speed = float(np.linalg.norm(np.asarray(state.com_velocity_in_world_m_per_s)[:2]))
    up = root_up_in_world(state.root_orientation_in_world_xyzw)
    tilt_deg = math.degrees(math.acos(min(max(float(up[2]), -1.0), 1.0)))
    return (
        jolt_m_per_s2 > config.com_jolt_threshold_m_per_s2
        or speed > config.com_speed_threshold_m_per_s
        or tilt_deg > config.tilt_threshold_deg
    )


def stepping_leg(direction_in_heading: np.ndarray, preferred_leg: str) -> str:
    """The leg a person steps with: the one on the fall's side for a fall mostly sideways
    (y > 0 is left), else the preferred leg."""
    lateral = float(direction_in_heading[1])
    if lateral > SIDE_STEP_MIN_LATERAL:
        return "left"
    if lateral < -SIDE_STEP_MIN_LATERAL:
        return "right"
    return preferred_leg


def two_link_leg_rotations(
    hip_in_world_m: np.ndarray,
    ankle_in_world_m: np.ndarray,
    thigh_m: float,
    shank_m: float,
    forward_in_world: np.ndarray,
) -> tuple[Rotation, float]:
    """Hip rotation (thigh link in world, the pelvis upright) and knee angle [rad] placing the
    ankle at ``ankle_in_world_m``, the knee bending forward (analytic two-link IK).

    The thigh's rest direction is -z and the knee axis the thigh's -y (the humanoid's); the
    knee angle is about that axis, negative when the shank folds back behind the thigh.
    """
    hip_to_ankle = np.asarray(ankle_in_world_m, dtype=float) - hip_in_world_m
    reach_m = min(float(np.linalg.norm(hip_to_ankle)), thigh_m + shank_m)  # out of reach: straight
    along = hip_to_ankle / np.linalg.norm(hip_to_ankle)
    ahead = forward_in_world - along * float(forward_in_world @ along)
    ahead /= np.linalg.norm(ahead)
    # Law of cosines: the thigh's angle off the hip-ankle line.
    cos_hip = (thigh_m**2 + reach_m**2 - shank_m**2) / (2.0 * thigh_m * reach_m)
    hip_angle = math.acos(min(max(cos_hip, -1.0), 1.0))
    thigh = math.cos(hip_angle) * along + math.sin(hip_angle) * ahead
    knee_in_world_m = hip_in_world_m + thigh_m * thigh
    shank = along * reach_m + hip_in_world_m - knee_in_world_m
    shank /= np.linalg.norm(shank)
    # The thigh link's axes: z opposite the thigh, -y the knee axis, normal to the leg plane.
    link_y = -np.cross(along, ahead)
    link_y /= np.linalg.norm(link_y)
    link_z = -thigh
    link_x = np.cross(link_y, link_z)
    hip = Rotation.from_matrix(np.column_stack([link_x, link_y, link_z]))
    shank_in_thigh = hip.inv().apply(shank)
    knee_angle = math.atan2(shank_in_thigh[0], -shank_in_thigh[2])
    return hip, knee_angle


@dataclass(frozen=True)
class OperatorPose:
    """The operator's body at one instant, the inputs of its forward kinematics: pelvis
    position [m], ankle positions [m] (feet flat, facing +x) and shoulder rotations, all in
    the operator's world."""

    pelvis_in_world_m: np.ndarray
    ankles_in_world_m: dict[str, np.ndarray]
    shoulder_rotations: dict[str, Rotation]


@dataclass(frozen=True)
class Reaction:
    """One reaction: when the fall was seen, when the movement starts, what it is."""

    seen_at_s: float
    starts_at_s: float
    strategy: str
    direction_in_heading: tuple[float, float, float]
    leg: str | None

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


class ReactiveOperator:
    """An online operator source (`capture.online.OperatorSource`) that reacts to falls."""

    def __init__(self, config: ReactiveOperatorConfig | None = None) -> None:
        self.config = config or ReactiveOperatorConfig()
        self.body = VirtualHumanBody(self.config.operator_height_m)
        rest = self.body.rest_link_poses()
        self._rest_pelvis_m = rest.positions_in_world_m["root"][0]
        self._rest_ankles_m = {side: rest.positions_in_world_m[f"{side}_ankle"][0] for side in LEGS}
        offsets = self.body.joint_offsets_in_parent_m
        self._thigh_m = float(np.linalg.norm(offsets["right_knee"]))
        self._shank_m = float(np.linalg.norm(offsets["right_ankle"]))
        self._moving_joints = [j.name for j in humanoid_skeleton().joints if j.kind != "fixed"]
        self._rng = np.random.default_rng(self.config.seed)
        self._sensor = dataclasses.replace(self.config.noise, dropped_frame_probability=0.0)
        # Where the operator stands between reactions (a step moves it).
        self._stand_offset_m = np.zeros(3)
        self.reactions: list[Reaction] = []
        self.timeline: list[dict[str, Any]] = []  # per captured frame, the clean pose
        self._frames: list[OperatorFrame] = []
        self._handed_over = 0  # frames already returned by frames_until
        # The previous view of the character: (time [s], COM velocity [m/s, world]).
        self._last_view: tuple[float, np.ndarray] | None = None
        self._next_index = 0
        self._emit(0)  # the first frame exists before the loop starts (the stage needs one)

    @property
    def recording(self) -> Recording:
        config = self.config
        return Recording(
            source=f"reactive:{config.strategy}",
            format=CLIP_FORMAT,  # the virtual body: calibrated on its exact neutral pose
            frames=tuple(self._frames),
            metadata={
                "operator_height_m": float(config.operator_height_m),
                "capture_rate_hz": float(config.capture_rate_hz),
                "noise": config.noise.as_dict(),
                "seed": int(config.seed),
                "reactions": [reaction.to_dict() for reaction in self.reactions],
            },
        )

    @property
    def end_time_s(self) -> None:
        return None

    def frames_until(self, time_s: float, state: CharacterState) -> tuple[OperatorFrame, ...]:
        """Watch the character at ``time_s``, then capture the frames due by then."""
        self._watch(time_s, state)
        period_s = 1.0 / self.config.capture_rate_hz
        while self._next_index * period_s <= time_s + TICK_TOLERANCE_S:
            self._emit(self._next_index)
        first, self._handed_over = self._handed_over, len(self._frames)
        return tuple(self._frames[first:])

    def _watch(self, time_s: float, state: CharacterState) -> None:
        config = self.config
        velocity = np.array(state.com_velocity_in_world_m_per_s, dtype=float)
        last_view, self._last_view = self._last_view, (time_s, velocity)
        change, jolt = None, 0.0
        if last_view is not None and time_s > last_view[0]:
            change = velocity - last_view[1]
            jolt = horizontal_com_jolt_m_per_s2(last_view[1], velocity, time_s - last_view[0])
        if config.strategy == "none" or time_s < config.watch_from_s:
            return
        if self.reactions:
            last = self.reactions[-1]
            if time_s < last.starts_at_s + config.reaction_duration_s + config.settle_s:
                return
        if not character_looks_falling(state, config, jolt):
            return
        if self.reactions:  # the previous reaction's stance is the new standing place
            self._stand_offset_m = self._offset_after(self.reactions[-1])
        # A jolt falls the way the velocity jumped (a sway's velocity may point elsewhere).
        jolted = jolt > config.com_jolt_threshold_m_per_s2
        direction = fall_direction_in_heading(state, change if jolted else None)
        leg = stepping_leg(direction, config.preferred_leg) if config.strategy == "step" else None
        self.reactions.append(
            Reaction(
                time_s,
                time_s + config.reaction_time_s,
                config.strategy,
                tuple(float(v) for v in direction),
                leg,
            )
        )

    def _offset_after(self, reaction: Reaction) -> np.ndarray:
        if reaction.strategy != "step":
            return self._stand_offset_m
        return self._stand_offset_m + self.config.step_length_m * np.array(
            reaction.direction_in_heading
        )

    def pose_at(self, time_s: float) -> OperatorPose:
        """The operator's pose at ``time_s`` given the reactions so far."""
        identity = Rotation.identity()
        base = self._stand_offset_m
        pelvis = self._rest_pelvis_m + base
        ankles = {side: self._rest_ankles_m[side] + base for side in LEGS}
        shoulders = {side: identity for side in LEGS}
        reaction = self.reactions[-1] if self.reactions else None
        if reaction is None or time_s < reaction.starts_at_s:
            return OperatorPose(pelvis, ankles, shoulders)
        t_s = time_s - reaction.starts_at_s
        direction = np.array(reaction.direction_in_heading)
        if reaction.strategy == "wave":
            return OperatorPose(pelvis, ankles, self._windmill(t_s, direction))
        config = self.config
        step_m = config.step_length_m * direction
        lead, trail = reaction.leg, next(side for side in LEGS if side != reaction.leg)
        ankles[lead] = self._swing(ankles[lead], step_m, t_s / config.step_s)
        close_u = (t_s - config.step_s) / config.close_s
        ankles[trail] = self._swing(ankles[trail], step_m, close_u)
        # Over the new support (half a step) during the transfer, then over both feet again.
        pelvis = pelvis + step_m * 0.5 * (min_jerk(t_s / config.transfer_s) + min_jerk(close_u))
        return OperatorPose(pelvis, ankles, shoulders)

    def _swing(self, start_m: np.ndarray, step_m: np.ndarray, u: float) -> np.ndarray:
        progress = min_jerk(u)
        lift_m = self.config.step_height_m * math.sin(math.pi * min(max(u, 0.0), 1.0))
        return start_m + step_m * progress + UP * lift_m

    def _windmill(self, t_s: float, direction: np.ndarray) -> dict[str, Rotation]:
        config = self.config
        u = min(max(t_s / config.wave_s, 0.0), 1.0)
        # Whole circles with zero angular speed at both ends: 2 pi N (u - sin(2 pi u) / 2 pi).
        angle_rad = (
            2.0 * math.pi * config.wave_cycles * (u - math.sin(2.0 * math.pi * u) / (2.0 * math.pi))
        )
        # The sagittal component of the fall sets the sense: over the top towards the fall.
        sense = 1.0 if direction[0] >= 0.0 else -1.0
        rotation = Rotation.from_rotvec(np.array([0.0, sense * angle_rad, 0.0]))
        return {side: rotation for side in LEGS}

    def _joint_rotations(self, pose: OperatorPose) -> dict[str, Rotation]:
        rotations = {name: Rotation.identity() for name in self._moving_joints}
        hip_offsets = self.body.joint_offsets_in_parent_m
        for side in LEGS:
            hip_m = pose.pelvis_in_world_m + hip_offsets[f"{side}_hip"]
            hip, knee_rad = two_link_leg_rotations(
                hip_m,
                pose.ankles_in_world_m[side],
                self._thigh_m,
                self._shank_m,
                FORWARD_IN_HEADING,
            )
            knee = Rotation.from_rotvec(np.array([0.0, -knee_rad, 0.0]))  # about the thigh's -y
            rotations[f"{side}_hip"] = hip
            rotations[f"{side}_knee"] = knee
            rotations[f"{side}_ankle"] = (hip * knee).inv()  # the foot flat, facing +x
            rotations[f"{side}_shoulder"] = pose.shoulder_rotations[side]
        return rotations

    def _pelvis_height_for(self, pose: OperatorPose) -> OperatorPose:
        """Lower the pelvis as far as both legs need to reach their ankles (never raise it)."""
        reach_m = self._thigh_m + self._shank_m
        height_m = float(pose.pelvis_in_world_m[2])
        for side in LEGS:
            hip_m = pose.pelvis_in_world_m + self.body.joint_offsets_in_parent_m[f"{side}_hip"]
            ankle_m = pose.ankles_in_world_m[side]
            horizontal_m = float(np.linalg.norm((hip_m - ankle_m)[:2]))
            height_m = min(height_m, ankle_m[2] + math.sqrt(reach_m**2 - horizontal_m**2))
        pelvis = np.array([*pose.pelvis_in_world_m[:2], height_m])
        return dataclasses.replace(pose, pelvis_in_world_m=pelvis)

    def _emit(self, index: int) -> None:
        """Capture frame ``index``: pose, forward kinematics, sensor model (maybe lost)."""
        self._next_index = index + 1
        time_s = index / self.config.capture_rate_hz
        pose = self._pelvis_height_for(self.pose_at(time_s))
        poses = self.body.link_poses(
            pose.pelvis_in_world_m[None, :],
            Rotation.identity(1),
            {name: Rotation.concatenate([r]) for name, r in self._joint_rotations(pose).items()},
        )
        self.timeline.append(
            {
                "time_s": time_s,
                "pelvis_m": pose.pelvis_in_world_m.tolist(),
                "left_ankle_m": pose.ankles_in_world_m["left"].tolist(),
                "right_ankle_m": pose.ankles_in_world_m["right"].tolist(),
                "left_hand_m": poses.positions_in_world_m["left_wrist"][0].tolist(),
                "right_hand_m": poses.positions_in_world_m["right_wrist"][0].tolist(),
            }
        )
        # The first frame is never lost (as in `apply_sensor_noise`); the loss is drawn here
        # because the sensor model sees one frame at a time.
        if index > 0 and self._rng.random() < self.config.noise.dropped_frame_probability:
            return
        positions_m, orientations_xyzw = self.body.azure_joints_in_world(poses)
        self._frames.extend(
            sensed_virtual_frames([time_s], positions_m, orientations_xyzw, self._sensor, self._rng)
        )
