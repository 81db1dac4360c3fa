"""`clip:stand`: the virtual operator standing still in its neutral pose, seen by the sensor.

A person in front of the camera before they move, and the baseline of the robustness bench
(issue 7's "standing clip"): the virtual body of the DeepMimic clips (`VirtualHumanBody`) in
its rest pose, sampled at the capture rate and passed through the same sensor model.
"""

from __future__ import annotations

import numpy as np

from styleteleop.capture.deepmimic_clip import CLIP_FORMAT, virtual_operator_sampling
from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT
from styleteleop.capture.sensor_noise import SensorNoiseConfig, apply_sensor_noise

STAND_CLIP_NAME = "stand"
DEFAULT_STAND_DURATION_S = 20.0


def read_standing_operator(
    *,
    operator_height_m: float = 1.75,
    capture_rate_hz: float = 16.0,
    duration_s: float | None = None,
    noise: SensorNoiseConfig = SensorNoiseConfig(),  # noqa: B008 (frozen, immutable default)
    seed: int = 0,
) -> Recording:
    """The standing virtual operator for ``duration_s`` (default 20 s), as `clip:stand`."""
    source = f"clip:{STAND_CLIP_NAME}"
    duration_s = DEFAULT_STAND_DURATION_S if duration_s is None else duration_s
    body, frame_count = virtual_operator_sampling(
        source, operator_height_m, capture_rate_hz, duration_s
    )
    positions_m, orientations_xyzw = body.azure_joints_in_world(body.rest_link_poses())
    high = np.full(JOINT_COUNT, JointConfidence.HIGH, dtype=np.uint8)
    clean = tuple(
        OperatorFrame(k / capture_rate_hz, positions_m[0], high, orientations_xyzw[0])
        for k in range(frame_count)
    )
    return Recording(
        source=source,
        format=CLIP_FORMAT,
        frames=apply_sensor_noise(clean, noise, np.random.default_rng(seed)),
        metadata={
            "clip": STAND_CLIP_NAME,
            "operator_height_m": float(operator_height_m),
            "capture_rate_hz": float(capture_rate_hz),
            "duration_s": float(duration_s),
            "noise": noise.as_dict(),
            "seed": int(seed),
        },
    )
