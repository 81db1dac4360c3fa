"""scripts/simbicon_walk.py: the swing thigh's feedback against hand-computed directions, the
seeded candidates, a short walk, and its bad-input line."""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "simbicon_walk.py"
NO_FEEDBACK = {"cd_sagittal": 0.0, "cv_sagittal": 0.0, "cd_lateral": 0.0, "cv_lateral": 0.0}


@pytest.fixture(scope="module")
def simbicon():
    spec = importlib.util.spec_from_file_location("simbicon_walk", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _thigh_down_in_world(rotation) -> np.ndarray:
    """The direction from hip to knee: the thigh link's -y axis (URDF Y up)."""
    return rotation.apply([0.0, -1.0, 0.0])


def test_a_flexed_swing_thigh_points_its_knee_forward(simbicon) -> None:
    thigh = simbicon.swing_thigh_in_world(0.5, np.zeros(2), np.zeros(2), NO_FEEDBACK)
    np.testing.assert_allclose(
        _thigh_down_in_world(thigh), [math.sin(0.5), 0.0, -math.cos(0.5)], atol=1e-12
    )


def test_the_feedback_adds_c_d_d_plus_c_v_v_each_way(simbicon) -> None:
    gains = {"cd_sagittal": 0.5, "cv_sagittal": 0.2, "cd_lateral": 1.0, "cv_lateral": 0.4}
    # sagittal: 0.1 + 0.5 * 0.2 + 0.2 * 0.5 = 0.3 rad forward
    forward = simbicon.swing_thigh_in_world(0.1, np.array([0.2, 0.0]), np.array([0.5, 0.0]), gains)
    np.testing.assert_allclose(
        _thigh_down_in_world(forward), [math.sin(0.3), 0.0, -math.cos(0.3)], atol=1e-12
    )
    # lateral: 1.0 * 0.05 + 0.4 * 0.25 = 0.15 rad towards +y (the COM moving left, the foot
    # goes left to catch it)
    sideways = simbicon.swing_thigh_in_world(
        0.0, np.array([0.0, 0.05]), np.array([0.0, 0.25]), gains
    )
    np.testing.assert_allclose(
        _thigh_down_in_world(sideways), [0.0, math.sin(0.15), -math.cos(0.15)], atol=1e-12
    )


def test_the_two_hips_put_the_pelvis_torque_on_the_pelvis(simbicon) -> None:
    pelvis, swing = np.array([10.0, -4.0, 2.0]), np.array([3.0, 5.0, -1.0])
    stance = simbicon.stance_hip_torque_in_world(pelvis, swing)
    np.testing.assert_allclose(stance, [-13.0, -1.0, -1.0])
    np.testing.assert_allclose(-(stance + swing), pelvis)  # each hip acts as -tau on the pelvis


def test_candidates_are_seeded_and_inside_their_ranges(simbicon) -> None:
    first, again, other = simbicon.candidate(7), simbicon.candidate(7), simbicon.candidate(8)
    assert first == again and first != other
    for name, (low, high) in simbicon.RANGES.items():
        assert low <= first[name] <= high


def test_the_searched_walker_steps_without_falling(simbicon) -> None:
    # 5 s: with the knees' targets dropped (straight legs) it falls at 2.0 s
    result = simbicon.simulate(simbicon.candidate(155), duration_s=5.0)
    assert result["fall_time_s"] is None
    assert result["steps"] >= 15  # a step every ~0.3 s


def test_a_bad_fix_is_one_line_and_exit_2() -> None:
    env = {**os.environ, "PYTHONPATH": str(SCRIPT.parents[1] / "src")}
    done = subprocess.run(
        [sys.executable, str(SCRIPT), "--candidate", "1", "--fix", "swing_s=fast"],
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "simbicon_walk: --fix 'swing_s=fast': the value is not a number"
    ]
