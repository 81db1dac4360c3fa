"""The scripted virtual operators: clip:stand, clip:one-leg, clip:march."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.capture.joints import Joint
from styleteleop.capture.scripted_operators import (
    LIFT_RAD,
    PELVIS_SHIFT_M,
    march_schedule,
    one_leg_schedule,
    read_scripted_operator,
)
from styleteleop.capture.sensor_noise import SensorNoiseConfig
from styleteleop.capture.source import SourceOptions, load_recording


def test_one_leg_schedule_by_hand() -> None:
    shift, left, right = one_leg_schedule(np.array([0.0, 2.0, 2.5, 3.2, 5.0]))
    np.testing.assert_allclose(
        shift, [0.0, 0.5 * PELVIS_SHIFT_M, PELVIS_SHIFT_M, PELVIS_SHIFT_M, PELVIS_SHIFT_M]
    )
    np.testing.assert_allclose(right, [0.0, 0.0, 0.0, 0.5 * LIFT_RAD, LIFT_RAD])
    np.testing.assert_array_equal(left, 0.0)


def test_march_lifts_one_leg_at_a_time_over_its_stance_foot() -> None:
    times = np.arange(0.0, 12.0, 0.01)
    shift, left, right = march_schedule(times)
    assert not np.any((left > 0) & (right > 0))
    assert np.all(shift[right > 0] == pytest.approx(PELVIS_SHIFT_M))  # right lifts: on the left
    assert np.all(shift[left > 0] == pytest.approx(-PELVIS_SHIFT_M))
    assert left.max() == pytest.approx(LIFT_RAD, rel=1e-3)
    assert right.max() == pytest.approx(LIFT_RAD, rel=1e-3)


def test_the_one_leg_operator_keeps_its_standing_foot_and_lifts_the_other() -> None:
    recording = read_scripted_operator(
        "one-leg", operator_height_m=1.75, duration_s=5.0, noise=SensorNoiseConfig.off()
    )
    first, last = (
        recording.frames[0].positions_in_world_m,
        recording.frames[-1].positions_in_world_m,
    )
    np.testing.assert_allclose(last[Joint.ANKLE_LEFT], first[Joint.ANKLE_LEFT], atol=1e-9)
    assert last[Joint.ANKLE_RIGHT, 2] - first[Joint.ANKLE_RIGHT, 2] > 0.05
    assert last[Joint.PELVIS, 1] - first[Joint.PELVIS, 1] == pytest.approx(PELVIS_SHIFT_M, abs=1e-9)


def test_the_clip_reader_knows_the_scripted_operators() -> None:
    recording = load_recording("clip:march", SourceOptions(duration_s=2.0, noise="none"))
    assert recording.source == "clip:march" and len(recording.frames) == 33
