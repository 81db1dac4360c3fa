"""Physics honesty through the real loop (DESIGN.md): once a teleoperation run (with no
deliberate push or ball) steps, the character is moved only by torque commands, gravity and
contacts.

Every PyBullet call that could move a body otherwise is recorded when it is made on a world
that has started stepping (client ids are reused after a disconnect, so a new connection
starts fresh); the motor calls are recorded with their control mode. Placing the character
before the first step is allowed, and so are the resets of the kinematic copy the metrics pose
after the run, in a world that never steps.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import pybullet
import pytest

from styleteleop.teleop import TeleopConfig, TeleopRun

FORBIDDEN = (
    "applyExternalForce",
    "applyExternalTorque",
    "createConstraint",
    "changeConstraint",
    "resetBasePositionAndOrientation",
    "resetBaseVelocity",
    "resetJointState",
    "resetJointStateMultiDof",
    "resetJointStatesMultiDof",
    "changeDynamics",
)
MOTORS = (
    "setJointMotorControl2",
    "setJointMotorControlArray",
    "setJointMotorControlMultiDof",
    "setJointMotorControlMultiDofArray",
)


def record_a_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> tuple[dict, int, dict[str, list]]:
    """Run 1.5 s of clip:walk; (metrics, physics steps, calls on stepping worlds by name)."""
    stepping: set[int] = set()  # clients that have stepped since they connected
    steps = 0
    on_stepping_world: dict[str, list] = defaultdict(list)

    def wrap(name: str):
        original = getattr(pybullet, name)

        def recorder(*args, **kwargs):
            nonlocal steps
            result = original(*args, **kwargs)
            client = kwargs.get("physicsClientId", 0)
            if name == "connect":
                stepping.discard(result)
            elif name == "stepSimulation":
                stepping.add(client)
                steps += 1
            elif client in stepping:
                on_stepping_world[name].append((args, kwargs))
            return result

        monkeypatch.setattr(pybullet, name, recorder)

    for name in (*FORBIDDEN, *MOTORS, "stepSimulation", "connect"):
        wrap(name)
    metrics = TeleopRun(TeleopConfig(source="clip:walk", duration_s=1.5), tmp_path / "run").run()
    return metrics, steps, on_stepping_world


def test_a_teleoperation_run_moves_the_character_by_torques_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    metrics, steps, calls = record_a_run(tmp_path, monkeypatch)
    assert metrics["control_ticks"] > 100
    assert steps > 600 * metrics["duration_s"], "the run never stepped its world"
    for name in FORBIDDEN:
        assert not calls[name], f"{name} called on a stepping world"
    motor_calls = [call for name in MOTORS for call in calls[name]]
    assert len(motor_calls) >= 0.9 * 600 * metrics["duration_s"]  # torques re-sent every step
    for args, kwargs in motor_calls:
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
