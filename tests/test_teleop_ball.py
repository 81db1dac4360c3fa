"""A run with a resting ball (the kick-ball scenario's): the ball is recorded every tick and
the character is still moved only by torques, gravity and contacts (DESIGN.md's honesty)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from styleteleop.sim.honesty import NON_PHYSICAL_CALLS, PyBulletCallLog
from styleteleop.sim.world import SOCCER_BALL_RADIUS_M
from styleteleop.teleop import TeleopConfig, TeleopRun


def test_a_run_with_a_ball_records_it_and_moves_nothing_by_hand(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    log = PyBulletCallLog(monkeypatch.setattr, NON_PHYSICAL_CALLS)
    ball = (0.3, -0.1, SOCCER_BALL_RADIUS_M)  # just ahead of the right foot
    config = TeleopConfig(source="clip:walk", duration_s=1.0, ball_position_in_world_m=ball)
    metrics = TeleopRun(config, tmp_path / "run").run()
    assert metrics["control_ticks"] > 100
    assert log.bodies_touched() == {}
    ticks = [json.loads(line) for line in (tmp_path / "run" / "trajectory.jsonl").open()]
    assert len(ticks) == metrics["control_ticks"]
    track = np.array([tick["ball_position_m"] for tick in ticks])
    np.testing.assert_allclose(track[0], ball, atol=2e-3)
    assert np.all(track[:, 2] > SOCCER_BALL_RADIUS_M - 0.01)  # never sinks through the ground


def test_a_bad_ball_position_is_refused() -> None:
    with pytest.raises(ValueError, match="ball_position_in_world_m"):
        TeleopConfig(ball_position_in_world_m=(0.0, float("nan"), 0.1))
