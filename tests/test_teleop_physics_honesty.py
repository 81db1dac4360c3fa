"""Physics honesty through the real loop (DESIGN.md): once a teleoperation run (with no
deliberate push or ball) steps, the character is moved only by torque commands, gravity and
contacts; with `reset_on_fall`, the character's state is reset only right after a fall
(DESIGN.md: the one allowed reset, recorded as an event).

Every PyBullet call that could move a body otherwise is recorded when it is made on a world
that has started stepping (client ids are reused after a disconnect, so a new connection
starts fresh); the motor calls are recorded with their control mode. Placing the character
before the first step is allowed, and so are the resets of the kinematic copy the metrics pose
after the run, in a world that never steps.
"""

from __future__ import annotations

import json
from pathlib import Path

import pybullet
import pytest

from styleteleop.presets import papers_method, with_method
from styleteleop.sim.honesty import NON_PHYSICAL_CALLS, Call, PyBulletCallLog
from styleteleop.teleop import TeleopConfig, TeleopRun

PHYSICS_HZ = 600

# What `sim.reset.StandingReset` calls: allowed only in the step of a reset after a fall.
RESET_CALLS = ("resetBasePositionAndOrientation", "resetBaseVelocity", "resetJointStatesMultiDof")
MOTORS = (
    "setJointMotorControl2",
    "setJointMotorControlArray",
    "setJointMotorControlMultiDof",
    "setJointMotorControlMultiDofArray",
)


def record_a_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, config: TeleopConfig | None = None
) -> tuple[dict, int, dict[str, list[Call]]]:
    """Run ``config`` (1.5 s of clip:walk); (metrics, physics steps, calls on stepping worlds
    by name)."""
    log = PyBulletCallLog(monkeypatch.setattr, (*NON_PHYSICAL_CALLS, *MOTORS))
    config = config or TeleopConfig(source="clip:walk", duration_s=1.5)
    metrics = TeleopRun(config, tmp_path / "run").run()
    return metrics, log.steps, log.on_stepping_world


def unexplained_state_changes(calls: dict[str, list], events: list[dict]) -> list[str]:
    """Every forbidden call on a stepping world that is not part of a reset right after a
    fall: a reset call at physics step n needs a ``reset`` event at n / 600 s and a ``fall``
    event in the control tick just before (the tick reads the state, then steps once)."""
    resets = {round(e["time_s"] * PHYSICS_HZ) for e in events if e["kind"] == "reset"}
    falls = {round(e["time_s"] * PHYSICS_HZ) for e in events if e["kind"] == "fall"}
    explained = {n for n in resets if n - 1 in falls}
    return [
        f"{name} at step {steps}"
        for name in NON_PHYSICAL_CALLS
        for steps, *_ in calls[name]
        if not (name in RESET_CALLS and steps in explained)
    ]


def read_events(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]


def test_a_teleoperation_run_moves_the_character_by_torques_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    metrics, steps, calls = record_a_run(tmp_path, monkeypatch)
    assert metrics["control_ticks"] > 100
    assert steps > 600 * metrics["duration_s"], "the run never stepped its world"
    for name in NON_PHYSICAL_CALLS:
        assert not calls[name], f"{name} called on a stepping world"
    motor_calls = [call for name in MOTORS for call in calls[name]]
    assert len(motor_calls) >= 0.9 * 600 * metrics["duration_s"]  # torques re-sent every step
    for _, args, kwargs, _ in motor_calls:
        mode = kwargs.get("controlMode", args[2] if len(args) > 2 else None)
        assert mode == pybullet.TORQUE_CONTROL


def test_the_check_sees_a_push_on_the_character(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same check fails when something pushes the character mid-run: it can fail."""
    from styleteleop.control.loop import ControlLoop

    original_step = ControlLoop.step

    def step_with_a_push(self, targets):
        if self.step_index == 300:
            self.world.push(self.character.body_id, 0, [5.0, 0.0, 0.0])
        return original_step(self, targets)

    monkeypatch.setattr(ControlLoop, "step", step_with_a_push)
    _, _, calls = record_a_run(tmp_path, monkeypatch)
    assert len(calls["applyExternalForce"]) == 1


@pytest.fixture(scope="module")
def walk_with_resets(tmp_path_factory: pytest.TempPathFactory):
    """5 s of clip:walk with reset_on_fall under the paper's method (which falls on it),
    recorded: (metrics, calls, events, run folder)."""
    out = tmp_path_factory.mktemp("resets")
    with pytest.MonkeyPatch.context() as monkeypatch:
        config = with_method(
            TeleopConfig(source="clip:walk", duration_s=5.0, reset_on_fall=True), papers_method()
        )
        metrics, _, calls = record_a_run(out, monkeypatch, config)
    return metrics, calls, read_events(out / "run"), out / "run"


def test_reset_on_fall_runs_to_its_duration_counting_each_fall(walk_with_resets) -> None:
    """The walk falls within about 2 s (README): with the flag it is put back standing and
    runs the whole 5 s; each fall is followed by a reset, and metrics.json counts them."""
    metrics, _, events, run_dir = walk_with_resets
    falls = [e["time_s"] for e in events if e["kind"] == "fall"]
    resets = [e["time_s"] for e in events if e["kind"] == "reset"]
    assert len(falls) >= 1
    assert len(resets) == len(falls)
    for fall_s, reset_s in zip(falls, resets, strict=True):
        assert reset_s == pytest.approx(fall_s + 1 / PHYSICS_HZ)
    assert metrics["duration_s"] == pytest.approx(5.0)
    assert metrics["fell"] is True
    assert metrics["fall_count"] == len(falls)
    assert metrics["fall_times_s"] == pytest.approx(falls)
    assert metrics["fall_time_s"] == pytest.approx(falls[0])
    assert json.loads((run_dir / "config.json").read_text())["teleop"]["reset_on_fall"] is True
    # After each reset the character stands again: the next tick is not a fall.
    ticks = [json.loads(line) for line in (run_dir / "trajectory.jsonl").read_text().splitlines()]
    times = [tick["time_s"] for tick in ticks]
    for reset_s in resets:
        after = next(tick for tick, t in zip(ticks, times, strict=True) if t > reset_s)
        assert after["root_position_m"][2] > 0.9 and after["contact"] == "DS"


def test_resets_happen_only_right_after_a_fall(walk_with_resets) -> None:
    _, calls, events, _ = walk_with_resets
    assert calls["resetBasePositionAndOrientation"], "the run never reset: nothing was checked"
    assert unexplained_state_changes(calls, events) == []


def test_the_check_rejects_a_reset_without_a_fall(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same reset, done mid-run with no fall before it, is caught."""
    from styleteleop.control.loop import ControlLoop
    from styleteleop.sim.reset import StandingReset

    original_step = ControlLoop.step
    captured: dict[str, StandingReset] = {}

    def step_with_a_reset(self, targets):
        if self.step_index == 0:
            captured["start"] = StandingReset.capture(self.character)
        if self.step_index == 300:
            state = self.character.read_state()
            captured["start"].apply(self.character, state.root_position_in_world_m)
        return original_step(self, targets)

    monkeypatch.setattr(ControlLoop, "step", step_with_a_reset)
    _, _, calls = record_a_run(tmp_path, monkeypatch)
    unexplained = unexplained_state_changes(calls, read_events(tmp_path / "run"))
    assert {text.split()[0] for text in unexplained} == set(RESET_CALLS)
    assert all(text.endswith("at step 300") for text in unexplained)
