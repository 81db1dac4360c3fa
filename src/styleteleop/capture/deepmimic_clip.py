"""The DeepMimic clips shipped with PyBullet, played by a virtual human operator.

A clip (``pybullet_data/data/motions/humanoid3d_NAME.txt``) is a list of frames
``[duration, root xyz, root quat wxyz, chest, neck, r hip, r knee angle, r ankle, r shoulder,
r elbow angle, l hip, l knee, l ankle, l shoulder, l elbow]`` for the 1.62 m humanoid, Y up,
joint rotations relative to the parent link. The layout follows the URDF's non-fixed joints
in order (spherical: 4 numbers w-first, revolute: 1 angle [rad]), so it is derived from there.

The virtual operator (`read_deepmimic_clip`) plays the clip on a `VirtualHumanBody`:
- Y-up data are converted to the Z-up world once, when the clip is loaded (`DEEPMIMIC_TO_WORLD`).
- The root trajectory is scaled by operator hip height / character hip height (standing), so
  steps lengthen with the legs, then shifted vertically by one constant per clip so that the
  lowest point of the body over a cycle touches z = 0 (feet on the floor, flight phases kept).
- Looping (clips marked ``"Loop": "wrap"``) follows DeepMimic's wrap mode: each cycle is
  shifted by the horizontal root offset last frame - first frame, accumulated. Heading is not
  accumulated (DeepMimic does not either): the shipped walk's root yaw jumps by ~7 degrees in
  mid-cycle and at its end, so accumulating last-minus-first yaw would bend the straight walk
  into a ~10 m circle. Clips marked ``"none"`` (kick, punch, get-ups) hold their last pose.
- Frames are sampled at the capture rate by interpolating the clip (linear for the root
  position, slerp for rotations), then passed through the seeded sensor noise model.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pybullet_data
from scipy.spatial.transform import Rotation

from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT
from styleteleop.capture.sensor_noise import SensorNoiseConfig, apply_sensor_noise
from styleteleop.capture.virtual_body import (
    DEEPMIMIC_TO_WORLD,
    LinkPoses,
    VirtualHumanBody,
    humanoid_skeleton,
)
from styleteleop.errors import InputError

MOTIONS_DIR = Path(pybullet_data.getDataPath()) / "data" / "motions"
CLIP_FILE_PREFIX = "humanoid3d_"
CLIP_FORMAT = "deepmimic-clip"
LOOP_MODES = ("wrap", "none")


# The scripted virtual operators (`capture.scripted_operators`), named here for the error.
SCRIPTED_NAMES = ("stand", "one-leg", "march")


def clip_names(motions_dir: Path = MOTIONS_DIR) -> tuple[str, ...]:
    """Names of the humanoid clips present (``walk``, ``run``...), sorted."""
    return tuple(
        sorted(
            path.stem.removeprefix(CLIP_FILE_PREFIX)
            for path in motions_dir.glob(f"{CLIP_FILE_PREFIX}*.txt")
        )
    )


@dataclass(frozen=True)
class DeepMimicClip:
    """One clip for the 1.62 m humanoid, converted to the Z-up world basis.

    Attributes:
        name: clip name (``walk``).
        loop_mode: ``wrap`` (cyclic) or ``none`` (played once).
        frame_times_s: (F,) time of each frame from the clip start [s].
        root_positions_in_world_m: (F, 3) root (hip centre) positions of the character [m].
        root_rotations_in_world: F root link rotations.
        joint_rotations_in_parent: per non-fixed URDF joint, F rotations relative to the parent.
    """

    name: str
    loop_mode: str
    frame_times_s: np.ndarray
    root_positions_in_world_m: np.ndarray
    root_rotations_in_world: Rotation
    joint_rotations_in_parent: dict[str, Rotation]

    @property
    def cycle_duration_s(self) -> float:
        return float(self.frame_times_s[-1])

    @property
    def cycle_offset_in_world_m(self) -> np.ndarray:
        """Horizontal root displacement [m] over one cycle (DeepMimic's wrap offset)."""
        offset = self.root_positions_in_world_m[-1] - self.root_positions_in_world_m[0]
        return np.array([offset[0], offset[1], 0.0])


def _clip_error(name: str, place: str, problem: str) -> InputError:
    return InputError(f"clip:{name}", place, problem)


@cache
def load_deepmimic_clip(name: str) -> DeepMimicClip:
    """Read and validate one shipped clip; an unknown name lists the valid ones."""
    names = clip_names()
    if name not in names:
        raise _clip_error(
            name,
            "",
            f"unknown clip; valid clips: {', '.join(names)}; scripted: {', '.join(SCRIPTED_NAMES)}",
        )
    path = MOTIONS_DIR / f"{CLIP_FILE_PREFIX}{name}.txt"
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise InputError(str(path), "", f"cannot read the clip as JSON: {error}") from error
    if not isinstance(data, dict) or "Frames" not in data:
        raise InputError(str(path), "", "no 'Frames' list")
    loop_mode = data.get("Loop", "wrap")
    if loop_mode not in LOOP_MODES:
        raise InputError(
            str(path), "Loop", f"unknown loop mode {loop_mode!r}; expected {LOOP_MODES}"
        )

    moving_joints = [joint for joint in humanoid_skeleton().joints if joint.kind != "fixed"]
    frame_width = 1 + 3 + 4 + sum(4 if joint.kind == "spherical" else 1 for joint in moving_joints)
    frames = data["Frames"]
    if not isinstance(frames, list) or len(frames) < 2:
        raise InputError(str(path), "Frames", "a clip needs at least 2 frames")
    for index, frame in enumerate(frames):
        if not (isinstance(frame, list) and len(frame) == frame_width):
            raise InputError(str(path), f"frame {index}", f"expected {frame_width} numbers")
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in frame):
            raise InputError(str(path), f"frame {index}", "values must be finite numbers")
        if index < len(frames) - 1 and not frame[0] > 0:
            raise InputError(str(path), f"frame {index}", f"duration must be > 0, got {frame[0]}")
    table = np.array(frames, dtype=np.float64)

    # The last frame's duration is unused: it closes the cycle.
    frame_times_s = np.concatenate([[0.0], np.cumsum(table[:-1, 0])])
    to_world = DEEPMIMIC_TO_WORLD

    def rotations(column: int) -> Rotation:
        # DeepMimic quaternions are [w, x, y, z]; scipy's are [x, y, z, w]. A rotation given in
        # the Y-up basis is the conjugate C q C^-1 in the Z-up basis.
        wxyz = table[:, column : column + 4]
        return to_world * Rotation.from_quat(np.roll(wxyz, -1, axis=1)) * to_world.inv()

    joint_rotations = {}
    column = 8
    for joint in moving_joints:
        if joint.kind == "spherical":
            joint_rotations[joint.name] = rotations(column)
            column += 4
        else:
            axis = joint.axis_in_parent  # already in the Z-up basis
            joint_rotations[joint.name] = Rotation.from_rotvec(table[:, column, None] * axis)
            column += 1
    return DeepMimicClip(
        name=name,
        loop_mode=loop_mode,
        frame_times_s=frame_times_s,
        root_positions_in_world_m=to_world.apply(table[:, 1:4]),
        root_rotations_in_world=rotations(4),
        joint_rotations_in_parent=joint_rotations,
    )


@dataclass(frozen=True)
class ClipPose:
    """The clip's pose at N instants (character scale): root and joint rotations."""

    root_positions_in_world_m: np.ndarray
    root_rotations_in_world: Rotation
    joint_rotations_in_parent: dict[str, Rotation]
    cycle_index: np.ndarray  # (N,) which loop of the clip each instant falls in


def _slerp(rotations: Rotation, index: np.ndarray, fraction: np.ndarray) -> Rotation:
    """Spherical interpolation between rotations[index] and rotations[index + 1]."""
    start = rotations[index]
    step = (start.inv() * rotations[index + 1]).as_rotvec()
    return start * Rotation.from_rotvec(step * fraction[:, None])


def clip_pose_at(clip: DeepMimicClip, times_s: np.ndarray) -> ClipPose:
    """Interpolate the clip at `times_s` [s] (>= 0), looping as its loop mode says.

    A wrap clip's cycle k is shifted by k times `cycle_offset_in_world_m`; a clip played once
    holds its last frame after the end.
    """
    times_s = np.asarray(times_s, dtype=np.float64)
    period_s = clip.cycle_duration_s
    if clip.loop_mode == "wrap":
        cycle_index = np.floor(times_s / period_s).astype(int)
        clip_time_s = times_s - cycle_index * period_s
    else:
        cycle_index = np.zeros(len(times_s), dtype=int)
        clip_time_s = np.minimum(times_s, period_s)
    frame_times_s = clip.frame_times_s
    index = np.clip(
        np.searchsorted(frame_times_s, clip_time_s, side="right") - 1, 0, len(frame_times_s) - 2
    )
    fraction = (clip_time_s - frame_times_s[index]) / (
        frame_times_s[index + 1] - frame_times_s[index]
    )
    fraction = np.clip(fraction, 0.0, 1.0)

    positions = clip.root_positions_in_world_m
    root_positions_m = (
        positions[index] + (positions[index + 1] - positions[index]) * fraction[:, None]
    )
    root_positions_m = root_positions_m + cycle_index[:, None] * clip.cycle_offset_in_world_m
    return ClipPose(
        root_positions_in_world_m=root_positions_m,
        root_rotations_in_world=_slerp(clip.root_rotations_in_world, index, fraction),
        joint_rotations_in_parent={
            name: _slerp(rotations, index, fraction)
            for name, rotations in clip.joint_rotations_in_parent.items()
        },
        cycle_index=cycle_index,
    )


def root_scale_for(body: VirtualHumanBody) -> float:
    """Operator / character standing hip height: the factor on the clip's root trajectory."""
    return body.hip_height_m / humanoid_skeleton().hip_height_m


def operator_link_poses(body: VirtualHumanBody, pose: ClipPose, floor_offset_m: float) -> LinkPoses:
    """Forward kinematics of a clip pose on the operator's body, root scaled and floored."""
    root_positions_m = pose.root_positions_in_world_m * root_scale_for(body)
    root_positions_m = root_positions_m + np.array([0.0, 0.0, floor_offset_m])
    return body.link_poses(
        root_positions_m, pose.root_rotations_in_world, pose.joint_rotations_in_parent
    )


def floor_offset_for(body: VirtualHumanBody, clip: DeepMimicClip) -> float:
    """Vertical shift [m] putting the body's lowest point over one clip pass at z = 0."""
    pose = clip_pose_at(clip, clip.frame_times_s)
    lowest_m = body.lowest_surface_height_m(operator_link_poses(body, pose, 0.0))
    return float(-lowest_m.min())


def virtual_operator_sampling(
    source: str, operator_height_m: float, capture_rate_hz: float, duration_s: float
) -> tuple[VirtualHumanBody, int]:
    """The virtual body and the frame count of a virtual-operator recording, its options
    checked (an InputError names the bad one)."""
    try:
        body = VirtualHumanBody(operator_height_m)
    except ValueError as error:
        raise InputError(source, "operator_height_m", str(error)) from error
    if not (math.isfinite(capture_rate_hz) and capture_rate_hz > 0):
        raise InputError(
            source, "capture_rate_hz", f"must be a positive rate, got {capture_rate_hz}"
        )
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise InputError(source, "duration_s", f"must be a positive duration, got {duration_s}")
    # Tolerance so that a duration that is a whole number of frames keeps its last frame.
    return body, int(math.floor(duration_s * capture_rate_hz + 1e-9)) + 1


def sensed_virtual_frames(
    times_s: np.ndarray,
    positions_m: np.ndarray,
    orientations_xyzw: np.ndarray,
    noise: SensorNoiseConfig,
    rng: np.random.Generator,
) -> tuple[OperatorFrame, ...]:
    """A virtual operator's exact poses (N, 32, 3) and (N, 32, 4) at ``times_s`` as the sensor
    model reports them: every joint tracked with HIGH confidence, then `apply_sensor_noise`."""
    high = np.full(JOINT_COUNT, JointConfidence.HIGH, dtype=np.uint8)
    clean = tuple(
        OperatorFrame(float(times_s[k]), positions_m[k], high, orientations_xyzw[k])
        for k in range(len(times_s))
    )
    return apply_sensor_noise(clean, noise, rng)


def read_deepmimic_clip(
    name: str,
    *,
    operator_height_m: float = 1.75,
    capture_rate_hz: float = 16.0,
    duration_s: float | None = None,
    noise: SensorNoiseConfig = SensorNoiseConfig(),  # noqa: B008 (frozen, immutable default)
    seed: int = 0,
) -> Recording:
    """A virtual operator playing clip `name`, as a sensor at `capture_rate_hz` reports it.

    Args:
        name: clip name, one of `clip_names()`.
        operator_height_m: the operator's stature [m].
        capture_rate_hz: sensor frame rate [Hz] (the paper's Kinect: 16 Hz).
        duration_s: recording length [s]; None plays one pass of the clip.
        noise: sensor error model; `SensorNoiseConfig.off()` gives the exact clean frames.
        seed: seed of the noise generator.

    Returns:
        A `Recording` (format ``deepmimic-clip``, source ``clip:NAME``) with frames at
        t = k / capture_rate_hz for 0 <= t <= duration (minus dropped frames), all 32 joints
        with positions and orientations (world rotation of the link each joint rides on).
    """
    source = f"clip:{name}"
    clip = load_deepmimic_clip(name)
    if duration_s is None:
        duration_s = clip.cycle_duration_s
    body, frame_count = virtual_operator_sampling(
        source, operator_height_m, capture_rate_hz, duration_s
    )
    times_s = np.arange(frame_count) / capture_rate_hz
    pose = clip_pose_at(clip, times_s)
    floor_offset_m = floor_offset_for(body, clip)
    positions_m, orientations_xyzw = body.azure_joints_in_world(
        operator_link_poses(body, pose, floor_offset_m)
    )
    frames = sensed_virtual_frames(
        times_s, positions_m, orientations_xyzw, noise, np.random.default_rng(seed)
    )
    # Cycles begun; a frame exactly at the end of a pass does not start another one.
    loop_count = 1
    if clip.loop_mode == "wrap":
        loop_count = max(1, math.ceil(duration_s / clip.cycle_duration_s - 1e-9))
    return Recording(
        source=source,
        format=CLIP_FORMAT,
        frames=frames,
        metadata={
            "clip": name,
            "clip_file": str(MOTIONS_DIR / f"{CLIP_FILE_PREFIX}{name}.txt"),
            "loop_mode": clip.loop_mode,
            "cycle_duration_s": clip.cycle_duration_s,
            "loop_count": loop_count,
            "operator_height_m": float(operator_height_m),
            "capture_rate_hz": float(capture_rate_hz),
            "duration_s": float(duration_s),
            "root_scale": root_scale_for(body),
            "floor_offset_m": floor_offset_m,
            "noise": noise.as_dict(),
            "seed": int(seed),
        },
    )
