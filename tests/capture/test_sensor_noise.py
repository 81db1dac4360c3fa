"""The sensor noise model: its measured error and rates match its settings; it is seeded."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.deepmimic_clip import read_deepmimic_clip
from styleteleop.capture.frame import JointConfidence, OperatorFrame
from styleteleop.capture.joints import JOINT_COUNT
from styleteleop.capture.sensor_noise import SensorNoiseConfig, apply_sensor_noise


def synthetic_frames(count: int, with_orientations: bool = False) -> tuple[OperatorFrame, ...]:
    rng = np.random.default_rng(123)
    positions_m = rng.uniform(-1.0, 1.0, (count, JOINT_COUNT, 3))
    orientations = Rotation.random(count * JOINT_COUNT, random_state=5).as_quat()
    orientations = orientations.reshape(count, JOINT_COUNT, 4)
    high = np.full(JOINT_COUNT, JointConfidence.HIGH)
    return tuple(
        OperatorFrame(
            k / 30.0, positions_m[k], high, orientations[k] if with_orientations else None
        )
        for k in range(count)
    )


def only(**settings: float) -> SensorNoiseConfig:
    return SensorNoiseConfig(**(SensorNoiseConfig.off().as_dict() | settings))


@pytest.mark.parametrize(
    "settings",
    [
        {"position_jitter_std_m": -0.01},
        {"orientation_jitter_std_deg": math.nan},
        {"dropped_frame_probability": 1.0},
        {"low_confidence_probability": 1.5},
        {"low_confidence_extra_position_std_m": math.inf},
    ],
)
def test_invalid_settings_are_refused(settings: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=next(iter(settings))):
        SensorNoiseConfig(**settings)


def test_off_returns_the_frames_unchanged() -> None:
    frames = synthetic_frames(10, with_orientations=True)
    assert SensorNoiseConfig.off().is_off and not SensorNoiseConfig().is_off
    passed = apply_sensor_noise(frames, SensorNoiseConfig.off(), np.random.default_rng(0))
    assert len(passed) == len(frames) and all(a is b for a, b in zip(passed, frames, strict=True))


@pytest.mark.parametrize("jitter_std_m", [0.005, 0.02])
def test_measured_position_jitter_matches_the_setting(jitter_std_m: float) -> None:
    clean = read_deepmimic_clip("walk", duration_s=20.0, noise=SensorNoiseConfig.off())
    noisy = read_deepmimic_clip(
        "walk", duration_s=20.0, noise=only(position_jitter_std_m=jitter_std_m)
    )
    error_m = noisy.positions_m() - clean.positions_m()
    assert np.std(error_m) == pytest.approx(jitter_std_m, rel=0.10)
    assert abs(np.mean(error_m)) < 0.05 * jitter_std_m
    assert all((frame.confidence == JointConfidence.MEDIUM).all() for frame in noisy.frames)


@pytest.mark.parametrize("jitter_std_deg", [1.0, 5.0])
def test_measured_orientation_jitter_matches_the_setting(jitter_std_deg: float) -> None:
    frames = synthetic_frames(400, with_orientations=True)
    noisy = apply_sensor_noise(
        frames, only(orientation_jitter_std_deg=jitter_std_deg), np.random.default_rng(1)
    )
    clean = Rotation.from_quat(np.concatenate([f.orientations_in_world_xyzw for f in frames]))
    jittered = Rotation.from_quat(np.concatenate([f.orientations_in_world_xyzw for f in noisy]))
    angle_rad = (jittered * clean.inv()).magnitude()
    # Three independent axes of std sigma: the rotation angle's RMS is sigma * sqrt(3).
    rms_per_axis_deg = math.degrees(np.sqrt(np.mean(angle_rad**2) / 3))
    assert rms_per_axis_deg == pytest.approx(jitter_std_deg, rel=0.10)
    np.testing.assert_array_equal(noisy[0].positions_in_world_m, frames[0].positions_in_world_m)


def test_dropped_frame_rate_matches_its_probability() -> None:
    probability = 0.1
    frames = synthetic_frames(4000)
    noisy = apply_sensor_noise(
        frames, only(dropped_frame_probability=probability), np.random.default_rng(2)
    )
    assert noisy[0].timestamp_s == frames[0].timestamp_s  # the first frame is always kept
    candidates = len(frames) - 1
    dropped = len(frames) - len(noisy)
    assert abs(dropped - probability * candidates) < 4 * math.sqrt(
        candidates * probability * (1 - probability)
    )
    kept_times_s = np.array([frame.timestamp_s for frame in noisy])
    assert set(kept_times_s) <= {frame.timestamp_s for frame in frames}
    assert np.diff(kept_times_s).max() > 1.5 / 30.0  # gaps where frames were lost
    by_time = {frame.timestamp_s: frame for frame in frames}
    for frame in noisy[:50]:  # kept frames are untouched when only drops are on
        np.testing.assert_array_equal(
            frame.positions_in_world_m, by_time[frame.timestamp_s].positions_in_world_m
        )


def test_low_confidence_rate_and_extra_error_match_their_settings() -> None:
    probability, jitter_m, extra_m = 0.05, 0.01, 0.05
    frames = synthetic_frames(1000)
    config = only(
        position_jitter_std_m=jitter_m,
        low_confidence_probability=probability,
        low_confidence_extra_position_std_m=extra_m,
    )
    noisy = apply_sensor_noise(frames, config, np.random.default_rng(3))
    confidence = np.stack([frame.confidence for frame in noisy])
    low = confidence == JointConfidence.LOW
    trials = low.size
    assert abs(low.sum() - probability * trials) < 4 * math.sqrt(
        trials * probability * (1 - probability)
    )
    assert set(np.unique(confidence[~low])) == {JointConfidence.MEDIUM}
    error_m = np.stack(
        [
            n.positions_in_world_m - c.positions_in_world_m
            for n, c in zip(noisy, frames, strict=True)
        ]
    )
    assert np.std(error_m[low]) == pytest.approx(math.hypot(jitter_m, extra_m), rel=0.10)
    assert np.std(error_m[~low]) == pytest.approx(jitter_m, rel=0.10)


def test_untracked_joints_stay_untracked() -> None:
    frames = synthetic_frames(200)
    positions_m = frames[0].positions_in_world_m.copy()
    positions_m[[3, 9]] = np.nan
    holed = tuple(OperatorFrame(f.timestamp_s, positions_m, f.confidence) for f in frames)
    config = only(position_jitter_std_m=0.01, low_confidence_probability=0.5)
    for frame in apply_sensor_noise(holed, config, np.random.default_rng(4)):
        assert (frame.confidence[[3, 9]] == JointConfidence.NONE).all()
        assert np.isnan(frame.positions_in_world_m[[3, 9]]).all()


def test_same_seed_same_frames_different_seed_different_frames() -> None:
    frames = synthetic_frames(200, with_orientations=True)
    config = SensorNoiseConfig()
    first = apply_sensor_noise(frames, config, np.random.default_rng(11))
    again = apply_sensor_noise(frames, config, np.random.default_rng(11))
    other = apply_sensor_noise(frames, config, np.random.default_rng(12))

    def stacked(result: tuple[OperatorFrame, ...]) -> tuple[np.ndarray, ...]:
        return tuple(
            np.stack([getattr(frame, name) for frame in result])
            for name in ("positions_in_world_m", "confidence", "orientations_in_world_xyzw")
        )

    assert [f.timestamp_s for f in first] == [f.timestamp_s for f in again]
    for a, b in zip(stacked(first), stacked(again), strict=True):
        np.testing.assert_array_equal(a, b)
    assert len(first) != len(other) or not np.array_equal(stacked(first)[0], stacked(other)[0])


def test_a_shorter_recording_gets_the_same_noise_on_its_frames():
    """The noise of frame k does not depend on how many frames follow: a 3 s clip recording
    is the start of a 20 s one (dropped frames included), so a short run is the start of a
    long one with the same seed."""
    short = read_deepmimic_clip("walk", duration_s=3.0, seed=6).frames
    long = read_deepmimic_clip("walk", duration_s=20.0, seed=6).frames
    assert len(long) > len(short) > 40
    assert [f.timestamp_s for f in short] == [f.timestamp_s for f in long[: len(short)]]
    assert len(short) < 3.0 * 16 + 1  # some frames were dropped: the draw order is exercised
    for a, b in zip(short, long, strict=False):
        np.testing.assert_array_equal(a.positions_in_world_m, b.positions_in_world_m)
        np.testing.assert_array_equal(a.confidence, b.confidence)
        np.testing.assert_array_equal(a.orientations_in_world_xyzw, b.orientations_in_world_xyzw)
