"""Sensor faults: each does exactly the fault it names, and nothing else."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.capture.faults import (
    add_position_jitter,
    drop_frames,
    swap_left_right,
    untrack_joints,
)
from styleteleop.capture.joints import Joint


@pytest.fixture(scope="module")
def standing(standing_recording):
    return standing_recording(1.75, 3.0)


def test_drop_frames_removes_the_window_only(standing) -> None:
    dropped = drop_frames(standing, 1.0, 0.5)
    times = dropped.timestamps_s
    assert not np.any((times >= 1.0) & (times < 1.5))
    assert len(dropped.frames) == len(standing.frames) - 8  # 0.5 s at 16 Hz
    assert dropped.metadata["faults"] == ["drop 0.5 s at 1 s"]
    with pytest.raises(ValueError):
        drop_frames(standing, 0.0, 10.0)


def test_untrack_joints_in_the_window(standing) -> None:
    faulty = untrack_joints(standing, [Joint.KNEE_LEFT, Joint.WRIST_RIGHT], 0.5, 1.0)
    for original, frame in zip(standing.frames, faulty.frames, strict=True):
        inside = 0.5 <= frame.timestamp_s < 1.5
        for joint in (Joint.KNEE_LEFT, Joint.WRIST_RIGHT):
            assert frame.tracked[joint] == (not inside)
        np.testing.assert_array_equal(
            frame.positions_in_world_m[Joint.HEAD], original.positions_in_world_m[Joint.HEAD]
        )


def test_jitter_has_the_asked_standard_deviation(standing) -> None:
    noisy = add_position_jitter(standing, 0.02, np.random.default_rng(4))
    error = noisy.positions_m() - standing.positions_m()
    assert np.nanstd(error) == pytest.approx(0.02, rel=0.05)


def test_swap_exchanges_left_and_right_in_one_frame(standing) -> None:
    swapped = swap_left_right(standing, 1.0)
    changed = [
        k
        for k, (a, b) in enumerate(zip(standing.frames, swapped.frames, strict=True))
        if not np.array_equal(a.positions_in_world_m, b.positions_in_world_m)
    ]
    assert changed == [16]  # the frame at 1.0 s
    frame, original = swapped.frames[16], standing.frames[16]
    np.testing.assert_array_equal(
        frame.positions_in_world_m[Joint.HIP_LEFT], original.positions_in_world_m[Joint.HIP_RIGHT]
    )
    np.testing.assert_array_equal(
        frame.positions_in_world_m[Joint.PELVIS], original.positions_in_world_m[Joint.PELVIS]
    )


def test_clip_stand_is_the_virtual_body_at_rest() -> None:
    from styleteleop.capture.source import SourceOptions, load_recording

    clean = load_recording("clip:stand", SourceOptions(duration_s=2.0, noise="none"))
    assert clean.metadata["operator_height_m"] == 1.75
    assert len(clean.frames) == 33
    positions = clean.positions_m()
    np.testing.assert_array_equal(positions[0], positions[-1])
    assert positions[:, Joint.HEAD, 2].min() > 1.5
    noisy = load_recording("clip:stand", SourceOptions(duration_s=2.0, seed=3))
    assert len(noisy.frames) <= len(clean.frames)
