"""Eq 7 as printed, and the streaming interpolator the pipeline uses."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.processing.interpolation import (
    InterpolationConfig,
    StreamingInterpolator,
    StreamingRotationInterpolator,
    eq7_interpolate,
    eq7_interpolation_step,
)

CONTROL_RATE_HZ = 133.0


def test_eq7_step_matches_hand_computation() -> None:
    # From 0 towards 1 with k = 1/4: gains k i = 0.25, 0.5, 0.75, 1.
    values = [0.0]
    for i in range(1, 5):
        values.append(float(eq7_interpolation_step(values[-1], 1.0, 0.25, i)))
    assert values == pytest.approx([0.0, 0.25, 0.625, 0.90625, 1.0], abs=1e-15)


def test_eq7_passes_through_every_reference_and_is_continuous_at_integer_ratio() -> None:
    references = np.array([0.0, 0.4, -0.2, -0.1, 0.5, 0.5, 0.0])
    outputs = eq7_interpolate(references, capture_rate_hz=16.625, control_rate_hz=133.0)  # N=8
    assert len(outputs) == 8 * (len(references) - 1) + 1
    np.testing.assert_allclose(outputs[::8], references, atol=1e-12)
    # Continuous: no step is larger than the reference step it belongs to, and every value
    # stays between the two references of its period.
    for n in range(len(references) - 1):
        segment = outputs[8 * n : 8 * n + 9]
        low, high = sorted(references[n : n + 2])
        assert np.all((segment >= low - 1e-12) & (segment <= high + 1e-12))
        assert np.max(np.abs(np.diff(segment))) <= abs(references[n + 1] - references[n]) + 1e-12


def test_eq7_misses_references_slightly_at_the_papers_non_integer_ratio() -> None:
    # 16 Hz into 133 Hz: N = 8.3125; the first period has 9 steps (times 0..8/133 < 1/16),
    # so the gains are k, 2k, ..., 9k with 9k > 1, and the residual is prod(1 - i k).
    k = 16.0 / 133.0
    outputs = eq7_interpolate(np.array([0.0, 1.0, 1.0]), 16.0, 133.0)
    expected_residual = np.prod(1.0 - k * np.arange(1, 10))
    assert 1.0 - outputs[9] == pytest.approx(expected_residual, rel=1e-9)
    assert expected_residual != 0.0
    assert abs(expected_residual) < 1e-3


def _run(interpolator, frames, control_times_s):
    """Push every frame whose time has come, then sample; as the real-time loop does."""
    outputs, next_frame = [], 0
    for t_s in control_times_s:
        while next_frame < len(frames) and frames[next_frame][0] <= t_s + 1e-12:
            interpolator.push(*frames[next_frame])
            next_frame += 1
        outputs.append(interpolator.sample(t_s))
    return np.array(outputs)


def test_streaming_passes_through_samples_one_period_late_on_regular_frames() -> None:
    capture_rate_hz = 16.0
    frame_times_s = np.arange(0.0, 2.0, 1.0 / capture_rate_hz)
    values = np.sin(3.0 * frame_times_s)[:, None]
    frames = list(zip(frame_times_s, values, strict=True))
    interpolator = StreamingInterpolator(InterpolationConfig(initial_capture_rate_hz=16.0))
    # Sample exactly one period after each frame: the output is that frame's value.
    check_times_s = frame_times_s[:-1] + 1.0 / capture_rate_hz
    outputs = _run(interpolator, frames, check_times_s)
    np.testing.assert_allclose(outputs[:, 0], values[:-1, 0], atol=1e-12)
    assert interpolator.capture_period_s == pytest.approx(1.0 / capture_rate_hz)


def test_streaming_is_a_pure_delay_of_a_ramp() -> None:
    capture_rate_hz = 25.0
    frame_times_s = np.arange(0.0, 1.0, 1.0 / capture_rate_hz)
    frames = [(t, np.array([2.0 * t, -t])) for t in frame_times_s]
    interpolator = StreamingInterpolator(InterpolationConfig(initial_capture_rate_hz=25.0))
    control_times_s = np.arange(0.05, 0.95, 1.0 / CONTROL_RATE_HZ)
    outputs = _run(interpolator, frames, control_times_s)
    delayed_s = control_times_s - 1.0 / capture_rate_hz
    np.testing.assert_allclose(outputs, np.stack([2.0 * delayed_s, -delayed_s], 1), atol=1e-12)


def test_streaming_stays_continuous_with_jitter_and_dropped_frames() -> None:
    rng = np.random.default_rng(11)
    nominal_s = 1.0 / 20.0
    frame_times_s = np.arange(0.0, 4.0, nominal_s) + rng.uniform(-0.3, 0.3, 80) * nominal_s
    keep = rng.uniform(size=len(frame_times_s)) > 0.15  # about 15 % of the frames dropped
    keep[:3] = True
    frame_times_s = frame_times_s[keep]
    values = np.sin(2 * np.pi * 0.7 * frame_times_s)
    frames = [(t, np.array([v])) for t, v in zip(frame_times_s, values, strict=True)]
    interpolator = StreamingInterpolator()
    control_times_s = np.arange(0.0, 4.0, 1.0 / CONTROL_RATE_HZ)
    outputs = _run(interpolator, frames, control_times_s)[:, 0]
    # Continuity: the output never moves faster than the largest sample-to-sample change
    # spread over the shortest period the interpolator can estimate (half the nominal here).
    max_speed = np.max(np.abs(np.diff(values))) / (0.5 * nominal_s)
    assert np.max(np.abs(np.diff(outputs))) <= max_speed / CONTROL_RATE_HZ
    # It stays within the samples' range and tracks the signal within one sample step.
    assert np.all(np.abs(outputs) <= 1.0 + 1e-12)
    late = control_times_s > 0.5
    truth = np.sin(2 * np.pi * 0.7 * (control_times_s[late] - nominal_s))
    assert np.max(np.abs(outputs[late] - truth)) < 0.5


def test_streaming_missing_joint_holds_while_others_go_on() -> None:
    frame_times_s = np.arange(0.0, 1.0, 1.0 / 30.0)
    full = [(t, np.array([[t, 0.0, 0.0], [0.0, 2.0 * t, 0.0]])) for t in frame_times_s]
    gappy = []
    for index, (t, value) in enumerate(full):
        value = value.copy()
        if 10 <= index < 15:
            value[1] = np.nan  # joint 1 untracked for five frames
        gappy.append((t, value))
    control_times_s = np.arange(0.0, 1.0, 1.0 / CONTROL_RATE_HZ)
    reference = _run(StreamingInterpolator(), full, control_times_s)
    outputs = _run(StreamingInterpolator(), gappy, control_times_s)
    np.testing.assert_allclose(outputs[:, 0], reference[:, 0], atol=1e-12)
    # During the gap joint 1 reaches its last sample (frame 9) and holds there.
    in_gap = (control_times_s > frame_times_s[10] + 1 / 30.0) & (
        control_times_s < frame_times_s[15]
    )
    np.testing.assert_allclose(outputs[in_gap, 1, 1], 2.0 * frame_times_s[9], atol=1e-12)
    assert np.all(np.isfinite(outputs))
    assert np.max(np.abs(np.diff(outputs[:, 1, 1]))) < 0.1  # no jump when it comes back
    np.testing.assert_allclose(outputs[-1], reference[-1], atol=1e-12)  # and it catches up


def test_streaming_rotation_passes_through_samples_and_ignores_quaternion_sign() -> None:
    capture_rate_hz = 16.0
    frame_times_s = np.arange(0.0, 1.5, 1.0 / capture_rate_hz)
    rotvecs = np.stack([np.sin(2 * frame_times_s), 0.5 * frame_times_s, 0 * frame_times_s], 1)
    quats = Rotation.from_rotvec(rotvecs).as_quat()
    signs = np.where(np.arange(len(quats)) % 3 == 1, -1.0, 1.0)[:, None]
    config = InterpolationConfig(initial_capture_rate_hz=capture_rate_hz)
    plain = StreamingRotationInterpolator(config)
    flipped = StreamingRotationInterpolator(config)
    control_times_s = np.arange(0.0, 1.5, 1.0 / CONTROL_RATE_HZ)
    out_plain = _run(
        plain, [(t, q[None]) for t, q in zip(frame_times_s, quats, strict=True)], control_times_s
    )[:, 0]
    out_flipped = _run(
        flipped,
        [(t, q[None]) for t, q in zip(frame_times_s, quats * signs, strict=True)],
        control_times_s,
    )[:, 0]
    np.testing.assert_allclose(out_flipped, out_plain, atol=1e-12)
    # Continuous quaternion path: consecutive outputs close and in the same hemisphere.
    assert np.all(np.sum(out_plain[1:] * out_plain[:-1], axis=1) > 0.999)
    check = StreamingRotationInterpolator(config)
    at_samples = _run(
        check,
        [(t, q[None]) for t, q in zip(frame_times_s, quats, strict=True)],
        frame_times_s[:-1] + 1.0 / capture_rate_hz,
    )[:, 0]
    angle_error = (
        Rotation.from_quat(at_samples).inv() * Rotation.from_quat(quats[:-1])
    ).magnitude()
    assert np.max(angle_error) < 1e-9


def test_frame_times_must_increase_and_config_is_validated() -> None:
    interpolator = StreamingInterpolator()
    interpolator.push(0.1, np.zeros(2))
    with pytest.raises(ValueError, match="increase"):
        interpolator.push(0.1, np.zeros(2))
    with pytest.raises(ValueError, match="initial_capture_rate_hz"):
        InterpolationConfig(initial_capture_rate_hz=0.0)
    with pytest.raises(RuntimeError):
        StreamingInterpolator().sample(0.0)


def test_capture_period_is_the_median_of_the_recent_intervals():
    # Jittered frame times: the period must equal np.median of the last 9 intervals exactly,
    # for every count of intervals (odd and even) while the window fills and after.
    rng = np.random.default_rng(21)
    times_s = np.cumsum(rng.uniform(0.02, 0.05, size=15))
    interpolator = StreamingInterpolator(InterpolationConfig(rate_window_frames=9))
    for count, t_s in enumerate(times_s):
        interpolator.push(float(t_s), np.zeros(2))
        intervals = np.diff(times_s[: count + 1])[-9:]
        expected = float(np.median(intervals)) if len(intervals) else 1.0 / 30.0
        assert interpolator.capture_period_s == expected
