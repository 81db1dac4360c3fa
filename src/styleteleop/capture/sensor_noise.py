"""A seeded model of body-tracking sensor error, applied to clean operator frames.

The model (each part independent, drawn per frame and per joint):
- position jitter: isotropic Gaussian, `position_jitter_std_m` per axis, white in time;
- orientation jitter: a rotation vector with `orientation_jitter_std_deg` per axis, applied
  in the world frame (noisy = noise * clean);
- dropped frames: each frame is lost with `dropped_frame_probability` (removed, leaving a gap
  in the timestamps), except the first, so a recording keeps its start and is never empty;
- low-confidence joints: each tracked joint of a kept frame is, with
  `low_confidence_probability`, marked `JointConfidence.LOW` and carries extra isotropic
  Gaussian position error of `low_confidence_extra_position_std_m` per axis on top of the jitter.
Tracked joints that were perturbed are reported MEDIUM (the best level the Azure Kinect SDK
reports for tracked joints) unless low; untracked joints stay untracked.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.capture.frame import JointConfidence, OperatorFrame


@dataclass(frozen=True)
class SensorNoiseConfig:
    """Sensor error settings; the defaults are a plausible Azure Kinect at 2-3 m.

    Attributes:
        position_jitter_std_m: per-axis standard deviation of joint position jitter [m].
        orientation_jitter_std_deg: per-axis standard deviation of joint orientation jitter,
            as a rotation vector [deg].
        dropped_frame_probability: probability that a frame is lost, in [0, 1).
        low_confidence_probability: probability that a tracked joint is low-confidence, [0, 1].
        low_confidence_extra_position_std_m: per-axis standard deviation of the extra position
            error of a low-confidence joint [m].
    """

    position_jitter_std_m: float = 0.010
    orientation_jitter_std_deg: float = 3.0
    dropped_frame_probability: float = 0.02
    low_confidence_probability: float = 0.01
    low_confidence_extra_position_std_m: float = 0.05

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{item.name} must be a finite number >= 0, got {value!r}")
        if self.dropped_frame_probability >= 1:
            raise ValueError(
                f"dropped_frame_probability must be < 1, got {self.dropped_frame_probability}"
            )
        if self.low_confidence_probability > 1:
            raise ValueError(
                f"low_confidence_probability must be <= 1, got {self.low_confidence_probability}"
            )

    @classmethod
    def off(cls) -> SensorNoiseConfig:
        """No sensor error at all (``--noise none``): frames pass through unchanged."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def is_off(self) -> bool:
        return self == SensorNoiseConfig.off()

    def as_dict(self) -> dict[str, float]:
        """JSON-serialisable form, for recording metadata."""
        return {item.name: float(getattr(self, item.name)) for item in fields(self)}


def apply_sensor_noise(
    frames: Sequence[OperatorFrame], config: SensorNoiseConfig, rng: np.random.Generator
) -> tuple[OperatorFrame, ...]:
    """Frames as the sensor would report them: jittered, some lost, some joints low-confidence.

    Pure apart from drawing from `rng`: the same frames, config and generator state give the
    same result. With `config.is_off` the input frames are returned unchanged.
    """
    frames = tuple(frames)
    if config.is_off or not frames:
        return frames
    perturbed = config.position_jitter_std_m > 0 or config.orientation_jitter_std_deg > 0
    orientation_std_rad = math.radians(config.orientation_jitter_std_deg)
    noisy = []
    # Frame by frame, each frame's draws in a fixed order: a recording's first frames get the
    # same noise whatever its length (a 3 s run is the start of a 20 s one).
    for index, frame in enumerate(frames):
        shape = frame.positions_in_world_m.shape
        keep = rng.random() >= config.dropped_frame_probability
        low_draw = rng.random(shape[0])
        jitter_m = rng.normal(0.0, config.position_jitter_std_m, shape)
        extra_m = rng.normal(0.0, config.low_confidence_extra_position_std_m, shape)
        orientation_noise_rad = rng.normal(0.0, orientation_std_rad, shape)
        if not keep and index > 0:  # the first frame is always kept
            continue
        tracked = frame.confidence > JointConfidence.NONE
        low = (low_draw < config.low_confidence_probability) & tracked
        confidence = frame.confidence
        if perturbed:
            confidence = np.where(
                tracked, np.minimum(confidence, JointConfidence.MEDIUM), confidence
            )
        confidence = np.where(low, JointConfidence.LOW, confidence)
        orientations = frame.orientations_in_world_xyzw
        if orientations is not None:
            orientations = _rotate_finite(orientations, orientation_noise_rad)
        noisy.append(
            OperatorFrame(
                timestamp_s=frame.timestamp_s,
                positions_in_world_m=frame.positions_in_world_m + jitter_m + extra_m * low[:, None],
                confidence=confidence.astype(frame.confidence.dtype),
                orientations_in_world_xyzw=orientations,
            )
        )
    return tuple(noisy)


def _rotate_finite(orientations_xyzw: np.ndarray, rotvecs_in_world_rad: np.ndarray) -> np.ndarray:
    """Left-multiply each finite quaternion by the rotation of its rotation vector (world frame)."""
    result = np.array(orientations_xyzw, dtype=np.float64)
    finite = np.isfinite(result).all(axis=1)
    if finite.any():
        noise = Rotation.from_rotvec(rotvecs_in_world_rad[finite])
        result[finite] = (noise * Rotation.from_quat(result[finite])).as_quat()
    return result
