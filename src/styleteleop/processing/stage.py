"""The processing stage of section 4: operator frames in, the character's reference at the
control rate out.

Per capture frame (`ProcessingStage.push`): joints below the confidence threshold hold their
last good position; the joint map (section 4.1) gives the reference pose; eq 6 with the
measured body (section 4.2) gives the operator's COM, floor-filtered at once (Figure 5b:
floor filter first, interpolation second).
Per control tick (`ProcessingStage.sample`, 133 Hz): every signal interpolated causally to
the tick (section 4.3; `StreamingInterpolator`, rotations on the sphere), then the pose and
the joint positions 1-euro filtered (eq 8; rotations in the tangent space). The COM is not
1-euro filtered: the paper smooths it by the floor filter and the interpolation only.

Calibration: the neutral pose is the first `JointMapConfig.calibration_window_s` of frames
(the operator stands in neutral at the start of a run) unless a calibration is given; until
the window has passed, `push` buffers and `sample` returns None. The virtual operator's
neutral pose is known exactly (`virtual_operator_neutral_frame`): `stage_for_recording` uses
it, since the clips start in mid-motion.

Body (section 4.2): link lengths (eq 1) are the median over the first `body_window_s`;
volume proportions come from the first frame (eq 3-5 on virtual depth clouds when link radii
are given, else the anthropometric fallback), so the COM is available from the first frame.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from styleteleop.body.links import LINK_NAMES, com_position_in_world_m, measure_link_lengths_m
from styleteleop.body.measurement import BodyMeasurement, measure_body
from styleteleop.body.point_cloud import virtual_depth_camera_clouds
from styleteleop.capture.deepmimic_clip import CLIP_FORMAT
from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT, JOINT_PARENT
from styleteleop.capture.virtual_body import Box, Capsule, Sphere, VirtualHumanBody
from styleteleop.processing.floor_filter import FloorFilter, FloorFilterConfig
from styleteleop.processing.interpolation import (
    InterpolationConfig,
    StreamingInterpolator,
    StreamingRotationInterpolator,
)
from styleteleop.processing.joint_map import (
    JointMap,
    JointMapCalibration,
    JointMapConfig,
    ReferencePose,
    calibrate_joint_map,
)
from styleteleop.processing.one_euro import OneEuroConfig, OneEuroFilter, RotationOneEuroFilter
from styleteleop.processing.side_swap import SideSwapConfig, SideSwapGuard
from styleteleop.sim.character import CharacterModel

CONTROL_RATE_HZ = 133.0
# The paper's operator (Table 2, human column): the mass used when a source does not know it.
DEFAULT_BODY_MASS_KG = 75.8


@dataclass(frozen=True)
class ProcessingConfig:
    """Attributes:
    joint_map: the joint map and its calibration window.
    joint_filter: eq 8 on joint rotations and angles (the paper's {beta 1, f_cmin 1}).
    position_filter: eq 8 on the operator's joint positions and the root position [m].
    floor_filter: the COM floor filter (0.01 m).
    interpolation: capture-to-control interpolation.
    control_rate_hz: the rate `sample` is called at [Hz] (the paper's 133 Hz).
    body_window_s: link lengths are the median over the first this many seconds.
    body_mass_kg: the operator's mass [kg] when the source does not give one.
    side_swap: undoing a tracker's left/right swap of a limb (`processing.side_swap`).
    """

    joint_map: JointMapConfig = field(default_factory=JointMapConfig)
    joint_filter: OneEuroConfig = field(default_factory=OneEuroConfig)
    position_filter: OneEuroConfig = field(default_factory=OneEuroConfig)
    floor_filter: FloorFilterConfig = field(default_factory=FloorFilterConfig)
    interpolation: InterpolationConfig = field(default_factory=InterpolationConfig)
    control_rate_hz: float = CONTROL_RATE_HZ
    body_window_s: float = 1.0
    body_mass_kg: float = DEFAULT_BODY_MASS_KG
    side_swap: SideSwapConfig = field(default_factory=SideSwapConfig)

    def __post_init__(self) -> None:
        for name in ("control_rate_hz", "body_window_s", "body_mass_kg"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"ProcessingConfig.{name} must be > 0, got {value}")


@dataclass(frozen=True)
class MappedFrame:
    """One capture frame after the joint map and eq 6 (capture rate).

    Attributes:
        pose: the joint-mapped reference pose (unfiltered).
        joint_positions_in_world_m: (32, 3) positions [m], weak joints held at their last good
            position (NaN: never seen).
        com_in_world_m: (3,) eq 6 COM [m] of those positions.
        com_floor_filtered_in_world_m: (3,) the same after the floor filter.
    """

    pose: ReferencePose
    joint_positions_in_world_m: np.ndarray
    com_in_world_m: np.ndarray
    com_floor_filtered_in_world_m: np.ndarray

    @property
    def timestamp_s(self) -> float:
        return self.pose.timestamp_s


@dataclass(frozen=True)
class ProcessedReference:
    """What the motion stage consumes at one control tick.

    Attributes:
        time_s: the tick [s].
        pose: the reference pose, interpolated and 1-euro filtered; its ``hold_s`` is the hold
            duration at this tick.
        interpolated_pose: the same before the 1-euro filter.
        com_position_in_world_m: (3,) operator COM [m], floor-filtered and interpolated.
        joint_positions_in_world_m: (32, 3) operator joint positions [m], interpolated and
            filtered (NaN: never seen).
        frame_age_s: time since the last frame arrived [s].
    """

    time_s: float
    pose: ReferencePose
    interpolated_pose: ReferencePose
    com_position_in_world_m: np.ndarray
    joint_positions_in_world_m: np.ndarray
    frame_age_s: float


def virtual_operator_neutral_frame(body: VirtualHumanBody) -> OperatorFrame:
    """The virtual operator standing in the neutral pose (every joint rotation identity)."""
    positions_m, orientations_xyzw = body.azure_joints_in_world(body.rest_link_poses())
    confidence = np.full(JOINT_COUNT, JointConfidence.HIGH, dtype=np.uint8)
    return OperatorFrame(0.0, positions_m[0], confidence, orientations_xyzw[0])


def virtual_operator_link_radii_m(body: VirtualHumanBody) -> dict[str, float]:
    """Capsule radius [m] per link for the virtual depth cameras: the body's own shapes
    (spheres and capsules as they are; a foot box as the radius of a circle of the box's
    cross-section area). The hands have no shape: they get the forearm's radius at the
    wrist scale of Table 2's arm (half the forearm radius)."""
    radii: dict[str, float] = {}
    for shape in body.shapes:
        if isinstance(shape, Sphere | Capsule):
            radii[shape.link] = shape.radius_m
        elif isinstance(shape, Box):
            half = shape.half_extents_m
            radii[shape.link] = float(math.sqrt(4.0 * half[1] * half[2] / math.pi))
    for side in ("right", "left"):
        radii.setdefault(f"{side}_wrist", radii[f"{side}_elbow"] / 2)
    return {name: radii[name] for name in LINK_NAMES}


def _rotation_rows(pose: ReferencePose) -> np.ndarray:
    return np.stack([pose.root_orientation_in_world_xyzw, *pose.joint_rotations_xyzw.values()])


def held_joint_positions_m(
    held_m: np.ndarray, offsets_from_parent_m: np.ndarray, positions_m: np.ndarray, good: np.ndarray
) -> np.ndarray:
    """(32, 3) joint positions [m]: the good ones read, the others held where their parent
    is now plus the offset from it they had when last good (in the Azure hierarchy, parents
    before children), or, with no such offset, where they were.

    Holding a world position instead leaves a joint behind a body that moves on: a hip held
    for one 16 Hz frame of a 1 m/s walk lags 6 cm, which turned the hip line, and so the
    heading H of section 5.2, by up to 28 degrees (measured on clip:walk with the default
    sensor noise, whose 1 % of low-confidence joints are not used).
    """
    held = np.array(held_m, dtype=np.float64)
    held[good] = positions_m[good]
    for joint, parent in JOINT_PARENT.items():
        if not good[joint] and parent is not None:
            carried = held[parent] + offsets_from_parent_m[joint]
            if np.isfinite(carried).all():
                held[joint] = carried
    return held


def offsets_from_parent_m(
    held_m: np.ndarray, previous_offsets_m: np.ndarray, good: np.ndarray
) -> np.ndarray:
    """(32, 3): each good joint's offset from its parent's position [m]; the others keep theirs."""
    offsets = np.array(previous_offsets_m, dtype=np.float64)
    for joint, parent in JOINT_PARENT.items():
        if good[joint] and parent is not None:
            offsets[joint] = held_m[joint] - held_m[parent]
    return offsets


class ProcessingStage:
    """Operator frames in (`push`), the control-rate reference out (`sample`). Causal: a
    sample uses only the frames pushed before it."""

    def __init__(
        self,
        model: CharacterModel,
        config: ProcessingConfig | None = None,
        *,
        calibration: JointMapCalibration | None = None,
        body_mass_kg: float | None = None,
        link_radii_m: Mapping[str, float] | None = None,
        source: str = "operator",
    ) -> None:
        self.config = config or ProcessingConfig()
        self.model = model
        self.source = source
        self._body_mass_kg = body_mass_kg or self.config.body_mass_kg
        self._link_radii_m = dict(link_radii_m) if link_radii_m is not None else None
        self._joint_map = (
            None if calibration is None else JointMap(model, calibration, self.config.joint_map)
        )
        self._calibration_buffer: list[OperatorFrame] = []
        self._body_frames: list[OperatorFrame] = []
        self._body: BodyMeasurement | None = None
        self._body_final = False
        self._held_positions_m = np.full((JOINT_COUNT, 3), np.nan)
        # Each joint's offset from its parent when it was last good [m, world].
        self._offsets_from_parent_m = np.full((JOINT_COUNT, 3), np.nan)
        self._floor = FloorFilter(self.config.floor_filter)
        interpolation = self.config.interpolation
        self._rotations = StreamingRotationInterpolator(interpolation)
        self._angles = StreamingInterpolator(interpolation)
        self._points = StreamingInterpolator(interpolation)  # joints, root, COM
        self._rotation_filter = RotationOneEuroFilter(self.config.joint_filter)
        self._angle_filter = OneEuroFilter(self.config.joint_filter)
        self._point_filter = OneEuroFilter(self.config.position_filter)
        self._last: MappedFrame | None = None
        self._last_sample_s: float | None = None
        self._side_swap = SideSwapGuard(self.config.side_swap)

    @property
    def calibration(self) -> JointMapCalibration | None:
        return None if self._joint_map is None else self._joint_map.calibration

    @property
    def body(self) -> BodyMeasurement | None:
        """The body measurement: provisional lengths until `body_window_s` has passed."""
        return self._body

    @property
    def body_is_final(self) -> bool:
        return self._body_final

    @property
    def side_swaps(self) -> list[tuple[float, tuple[str, ...]]]:
        """(capture time [s], limb pairs) of every frame whose sides were exchanged back."""
        return self._side_swap.corrections

    def push(self, frame: OperatorFrame) -> tuple[MappedFrame, ...]:
        """A capture frame has arrived; returns the frames mapped now (none while the
        calibration window is open, all buffered ones when it closes)."""
        if self._joint_map is None:
            buffer = self._calibration_buffer
            window_s = self.config.joint_map.calibration_window_s
            if not buffer or frame.timestamp_s <= buffer[0].timestamp_s + window_s:
                buffer.append(frame)
                return ()
            return (*self.calibrate_now(), self._process(frame))
        return (self._process(frame),)

    def calibrate_now(self) -> tuple[MappedFrame, ...]:
        """Close the calibration window on the frames buffered so far (a recording shorter
        than the window); returns them mapped."""
        if self._joint_map is not None:
            return ()
        calibration = calibrate_joint_map(
            self._calibration_buffer, self.model, self.config.joint_map, self.source
        )
        self._joint_map = JointMap(self.model, calibration, self.config.joint_map)
        return self._replay_buffer()

    def _replay_buffer(self) -> tuple[MappedFrame, ...]:
        frames, self._calibration_buffer = self._calibration_buffer, []
        return tuple(self._process(frame) for frame in frames)

    def _measure_body(self, frame: OperatorFrame) -> None:
        if self._body_final:
            return
        self._body_frames.append(frame)
        window_end_s = self._body_frames[0].timestamp_s + self.config.body_window_s
        final = frame.timestamp_s >= window_end_s
        if self._body is None:
            self._body = self._first_frame_measurement()
        elif final:
            # The volumes (eq 3-5) are the first frame's, as the provisional measurement took
            # them: only the lengths (eq 1) change at the window's end (no second volume pass).
            self._body = dataclasses.replace(
                self._body,
                link_lengths_m=measure_link_lengths_m(
                    self._body_frames, window_s=self.config.body_window_s, source=self.source
                ),
            )
        if final:
            self._body_final = True
            self._body_frames = []

    def _first_frame_measurement(self) -> BodyMeasurement:
        """The provisional body: lengths and volumes (on virtual depth clouds when link
        radii are given) of the first frame."""
        clouds: tuple[np.ndarray | None, np.ndarray | None] = (None, None)
        if self._link_radii_m is not None:
            clouds = virtual_depth_camera_clouds(self._body_frames[0], self._link_radii_m)
        return measure_body(
            self._body_frames,
            self._body_mass_kg,
            *clouds,
            window_s=self.config.body_window_s,
            source=self.source,
        )

    def _process(self, frame: OperatorFrame) -> MappedFrame:
        frame = self._side_swap(frame, self._held_positions_m)
        good = (frame.confidence >= self.config.joint_map.min_confidence) & frame.tracked
        # Before anything is held, a low-confidence joint is the best estimate there is: the
        # body measurement (and its virtual depth cameras) needs every joint of the first frame.
        good |= frame.tracked & ~np.isfinite(self._held_positions_m).all(axis=1)
        self._held_positions_m = held_joint_positions_m(
            self._held_positions_m, self._offsets_from_parent_m, frame.positions_in_world_m, good
        )
        self._offsets_from_parent_m = offsets_from_parent_m(
            self._held_positions_m, self._offsets_from_parent_m, good
        )
        held = OperatorFrame(
            frame.timestamp_s,
            self._held_positions_m,
            np.where(np.isfinite(self._held_positions_m).all(axis=1), JointConfidence.MEDIUM, 0),
        )
        self._measure_body(held)
        pose = self._joint_map.map(frame)
        com_m = com_position_in_world_m(held, self._body.volume_proportions)
        com_floor_m = self._floor(com_m)
        mapped = MappedFrame(pose, self._held_positions_m.copy(), com_m, com_floor_m)
        t_s = frame.timestamp_s
        self._rotations.push(t_s, _rotation_rows(pose))
        self._angles.push(t_s, np.array(list(pose.joint_angles_rad.values())))
        self._points.push(
            t_s,
            np.vstack([self._held_positions_m, pose.root_position_in_world_m, com_floor_m]),
        )
        self._last = mapped
        return mapped

    def _pose_at(
        self, t_s: float, rotations: np.ndarray, angles: np.ndarray, root_m: np.ndarray
    ) -> ReferencePose:
        last = self._last.pose
        # One read-only copy whose rows the pose keeps as they are (not one copy per joint).
        rotations = np.array(rotations, dtype=np.float64)
        rotations.flags.writeable = False
        hold_s = {
            name: (t_s - (last.timestamp_s - held_s)) if held_s > 0 else 0.0
            for name, held_s in last.hold_s.items()
        }
        return ReferencePose(
            timestamp_s=t_s,
            root_position_in_world_m=root_m,
            root_orientation_in_world_xyzw=rotations[0],
            joint_rotations_xyzw=dict(zip(last.joint_rotations_xyzw, rotations[1:], strict=True)),
            joint_angles_rad=dict(zip(last.joint_angles_rad, angles, strict=True)),
            hold_s=hold_s,
        )

    def sample(self, t_s: float) -> ProcessedReference | None:
        """The reference at control tick ``t_s`` [s] (ticks strictly increasing); None before
        the first frame has been mapped."""
        if self._last is None:
            return None
        if self._last_sample_s is not None and not t_s > self._last_sample_s:
            raise ValueError(f"sample times must increase: {t_s} after {self._last_sample_s}")
        # The filters start at their first sample, whatever dt says.
        dt_s = (
            1.0 / self.config.control_rate_hz
            if self._last_sample_s is None
            else t_s - self._last_sample_s
        )
        self._last_sample_s = t_s
        rotations = self._rotations.sample(t_s)
        angles = self._angles.sample(t_s)
        points = self._points.sample(t_s)
        interpolated = self._pose_at(t_s, rotations, angles, points[JOINT_COUNT])
        filtered_points = self._point_filter(points[: JOINT_COUNT + 1], dt_s)
        filtered = self._pose_at(
            t_s,
            self._rotation_filter(rotations, dt_s),
            self._angle_filter(angles, dt_s),
            filtered_points[JOINT_COUNT],
        )
        return ProcessedReference(
            time_s=t_s,
            pose=filtered,
            interpolated_pose=interpolated,
            com_position_in_world_m=points[JOINT_COUNT + 1].copy(),
            joint_positions_in_world_m=filtered_points[:JOINT_COUNT].copy(),
            frame_age_s=t_s - self._last.timestamp_s,
        )


@dataclass(frozen=True)
class ProcessingRun:
    """A recording run through the stage: the mapped capture frames and the control ticks."""

    mapped: tuple[MappedFrame, ...]
    samples: tuple[ProcessedReference, ...]
    body: BodyMeasurement
    control_rate_hz: float


def stage_for_recording(
    recording: Recording, model: CharacterModel, config: ProcessingConfig | None = None
) -> ProcessingStage:
    """A stage set up for this source: the virtual operator (DeepMimic clips) is calibrated
    on its exact neutral pose, weighed at its body's mass and measured by virtual depth
    cameras; any other source calibrates on its first frames and uses the anthropometric
    fallback at `ProcessingConfig.body_mass_kg`."""
    config = config or ProcessingConfig()
    if recording.format != CLIP_FORMAT:
        return ProcessingStage(model, config, source=recording.source)
    body = VirtualHumanBody(recording.metadata["operator_height_m"])
    calibration = calibrate_joint_map(
        [virtual_operator_neutral_frame(body)], model, config.joint_map, recording.source
    )
    return ProcessingStage(
        model,
        config,
        calibration=calibration,
        body_mass_kg=body.total_mass_kg,
        link_radii_m=virtual_operator_link_radii_m(body),
        source=recording.source,
    )


def process_recording(
    recording: Recording, model: CharacterModel, config: ProcessingConfig | None = None
) -> ProcessingRun:
    """Play a recording through `stage_for_recording`'s stage as a live loop would: at each
    control tick ``t_k = t_0 + k / control_rate``, push the frames captured by then, sample.
    Ticks run from the first frame to the last."""
    config = config or ProcessingConfig()
    stage = stage_for_recording(recording, model, config)
    frames = recording.frames
    start_s, end_s = frames[0].timestamp_s, frames[-1].timestamp_s
    tick_count = int(math.floor((end_s - start_s) * config.control_rate_hz + 1e-9)) + 1
    mapped: list[MappedFrame] = []
    samples: list[ProcessedReference] = []
    next_frame = 0
    for k in range(tick_count):
        t_s = start_s + k / config.control_rate_hz
        while next_frame < len(frames) and frames[next_frame].timestamp_s <= t_s + 1e-12:
            mapped.extend(stage.push(frames[next_frame]))
            next_frame += 1
        if k == tick_count - 1:
            mapped.extend(stage.calibrate_now())
        sample = stage.sample(t_s)
        if sample is not None:
            samples.append(sample)
    return ProcessingRun(tuple(mapped), tuple(samples), stage.body, config.control_rate_hz)
