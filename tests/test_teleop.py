"""The whole loop on a standing virtual operator: the motion stage's targets hold it up."""

from __future__ import annotations

import dataclasses

import numpy as np

from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT
from styleteleop.capture.sensor_noise import SensorNoiseConfig, apply_sensor_noise
from styleteleop.capture.virtual_body import VirtualHumanBody
from styleteleop.teleop import TeleopConfig, TeleopRun


def standing_recording(stature_m: float, duration_s: float, rate_hz: float = 16.0) -> Recording:
    """The virtual body's rest pose held still, as a 16 Hz sensor reports it (no noise)."""
    body = VirtualHumanBody(stature_m)
    positions_m, orientations_xyzw = body.azure_joints_in_world(body.rest_link_poses())
    confidence = np.full(JOINT_COUNT, JointConfidence.HIGH, dtype=np.uint8)
    frames = tuple(
        OperatorFrame(k / rate_hz, positions_m[0], confidence, orientations_xyzw[0])
        for k in range(int(duration_s * rate_hz) + 1)
    )
    # The clip format: calibrated on the virtual body's exact neutral pose, like a clip.
    return Recording(
        source="test:standing",
        format="deepmimic-clip",
        frames=frames,
        metadata={"operator_height_m": stature_m},
    )


def test_a_standing_operator_keeps_the_character_standing(tmp_path) -> None:
    """Before eq 9 was read on leg lengths this fell at 1.1-1.6 s (the legs sank to 60 deg)."""
    config = TeleopConfig(duration_s=3.0, operator_height_m=1.75)
    metrics = TeleopRun(config, tmp_path, recording=standing_recording(1.75, 3.5)).run()
    assert not metrics["fell"]
    assert metrics["duration_s"] >= 2.99


def test_a_noisy_standing_operator_keeps_the_character_standing(tmp_path) -> None:
    """With the default sensor noise this fell at 1.7 s: the straight legs' plane normals N
    pointed anywhere (fixed by the pull toward the pelvis axis: alone, a fall at 1.96 s) and
    the feet, re-targeted where they slipped, spread apart (fixed by the planted ankles: alone,
    a fall at 1.39 s)."""
    clean = standing_recording(1.75, 3.5)
    noisy = apply_sensor_noise(clean.frames, SensorNoiseConfig(), np.random.default_rng(0))
    recording = dataclasses.replace(clean, frames=noisy)
    config = TeleopConfig(duration_s=3.0, operator_height_m=1.75)
    metrics = TeleopRun(config, tmp_path, recording=recording).run()
    assert not metrics["fell"]
    assert metrics["duration_s"] >= 2.99


def test_the_shared_kinect_squat_does_not_fall_over_its_length(dev_kinect_files, tmp_path) -> None:
    """The deep squat fell at 1.75 s standing back up (a foot rolled onto its edge) until
    the planted feet and the pulled leg-plane normals."""
    for path in dev_kinect_files:
        metrics = TeleopRun(TeleopConfig(source=str(path), duration_s=None), tmp_path).run()
        assert not metrics["fell"], path.name
        assert metrics["duration_s"] > 2.0
