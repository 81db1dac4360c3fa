"""Whole-recording transforms: the person changes (stature), or stands still at the end."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from styleteleop.capture.transforms import held_at_end


@pytest.fixture(scope="module")
def standing(standing_recording):
    """1 s at 16 Hz, its last frame moved 0.1 m up so that it differs from every other."""
    recording = standing_recording(1.75, 1.0)
    last = recording.frames[-1]
    moved = dataclasses.replace(last, positions_in_world_m=last.positions_in_world_m + 0.1)
    return dataclasses.replace(recording, frames=recording.frames[:-1] + (moved,))


def test_held_at_end_repeats_the_last_pose_at_the_frame_rate(standing) -> None:
    held = held_at_end(standing, 0.5)
    added = held.frames[len(standing.frames) :]
    assert len(added) == 8  # 0.5 s at 16 Hz
    last = standing.frames[-1]
    np.testing.assert_allclose(
        [frame.timestamp_s for frame in added], last.timestamp_s + np.arange(1, 9) / 16.0
    )
    for frame in added:
        np.testing.assert_array_equal(frame.positions_in_world_m, last.positions_in_world_m)
        np.testing.assert_array_equal(frame.confidence, last.confidence)
    assert held.frames[: len(standing.frames)] == standing.frames
    assert held.metadata["held_at_end_s"] == pytest.approx(0.5)
    assert held_at_end(standing, 0.0).frames == standing.frames
    assert len(held_at_end(standing, 0.2).frames) == len(standing.frames) + 3  # whole frames


def test_held_at_end_refuses_a_negative_hold_or_a_single_frame(standing) -> None:
    for bad in (-0.1, float("inf"), float("nan")):
        with pytest.raises(ValueError, match="hold_s"):
            held_at_end(standing, bad)
    single = type(standing)(standing.source, standing.format, standing.frames[:1])
    with pytest.raises(ValueError, match="two frames"):
        held_at_end(single, 1.0)
