"""Balls during a teleoperation run: launched at their step, recorded, felt by the character
through contact only (physics honesty: every reset on a stepping world is the ball's)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from styleteleop.capture.online import RecordingSource
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.sim.honesty import NON_PHYSICAL_CALLS, PyBulletCallLog
from styleteleop.sim.pushes import BALL_START_DISTANCE_M, BallHit
from styleteleop.teleop import TeleopConfig, TeleopRun

HIT_S, IMPULSE_N_S = 1.5, 10.0


def test_a_ball_from_behind_pushes_the_character_forward_by_contact_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    log = PyBulletCallLog(monkeypatch.setattr, NON_PHYSICAL_CALLS)
    ball = BallHit.from_named(HIT_S, "back", IMPULSE_N_S)
    config = TeleopConfig(source="clip:stand", duration_s=HIT_S + 0.4, balls=(ball,))
    TeleopRun(config, tmp_path / "run").run()

    assert log.bodies_touched() == {
        "changeDynamics": {"soccerball.urdf"},
        "resetBaseVelocity": {"soccerball.urdf"},
    }
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").open()]
    balls = [event for event in events if event["kind"] == "ball"]
    assert len(balls) == 1
    launch_s = HIT_S - BALL_START_DISTANCE_M / (IMPULSE_N_S / ball.mass_kg)
    assert balls[0]["time_s"] == pytest.approx(launch_s, abs=1.0 / 600.0)
    assert balls[0]["impulse_n_s"] == pytest.approx(IMPULSE_N_S)
    assert balls[0]["hit_time_s"] == HIT_S

    ticks = [json.loads(line) for line in (tmp_path / "run" / "trajectory.jsonl").open()]
    times_s = np.array([tick["time_s"] for tick in ticks])
    vx = np.array([tick["com_velocity_m_per_s"][0] for tick in ticks])
    before = vx[(times_s > HIT_S - 0.3) & (times_s < HIT_S - 0.1)].mean()
    after = vx[(times_s > HIT_S) & (times_s < HIT_S + 0.1)].max()
    # The COM takes between none of the impulse and twice it (a full bounce): 0 .. 0.44 m/s.
    assert 0.05 < after - before < 2.0 * IMPULSE_N_S / 45.0


class StateWatchingSource(RecordingSource):
    """A recording that also notes what the loop showed it: the online interface's contract."""

    def __init__(self, recording) -> None:
        super().__init__(recording)
        self.seen: list[tuple[float, float]] = []

    def frames_until(self, time_s, state):
        self.seen.append((time_s, state.time_s))
        return super().frames_until(time_s, state)


def test_an_online_source_is_asked_every_tick_with_the_state_of_that_tick(
    tmp_path: Path,
) -> None:
    recording = load_recording("clip:stand", SourceOptions(duration_s=0.5))
    source = StateWatchingSource(recording)
    metrics = TeleopRun(TeleopConfig(source="clip:stand", duration_s=0.5), tmp_path, source).run()
    asked_s = np.array([time_s for time_s, _ in source.seen])
    state_s = np.array([state_time_s for _, state_time_s in source.seen])
    assert len(source.seen) == metrics["control_ticks"]
    np.testing.assert_allclose(asked_s, recording.frames[0].timestamp_s + state_s)
    assert np.all(np.diff(asked_s) > 0)


def test_an_open_ended_source_needs_a_duration(tmp_path: Path) -> None:
    from styleteleop.capture.reactive_operator import ReactiveOperator

    with pytest.raises(ValueError, match="duration_s"):
        TeleopRun(TeleopConfig(duration_s=None), tmp_path, ReactiveOperator())
