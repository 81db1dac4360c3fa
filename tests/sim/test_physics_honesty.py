"""Nothing but joint torques, gravity and contacts moves the character."""

from __future__ import annotations

import numpy as np
import pybullet

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.controller import BalanceController
from styleteleop.sim.character import Character
from styleteleop.sim.clock import RateClock
from styleteleop.sim.world import World, WorldConfig

FORBIDDEN = (
    "applyExternalForce",
    "applyExternalTorque",
    "createConstraint",
    "resetBasePositionAndOrientation",
    "resetJointState",
    "resetJointStateMultiDof",
    "resetBaseVelocity",
    "changeConstraint",
)


class RecordingBullet:
    """pybullet, with every call recorded as (name, args)."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, tuple]] = []

    def __getattr__(self, name):
        target = getattr(pybullet, name)
        if not callable(target):
            return target

        def record(*args, **kwargs):
            self.calls.append((name, args))
            return target(*args, **kwargs)

        return record


def test_controlled_run_uses_only_torques_and_the_controller_never_calls_pybullet():
    bullet = RecordingBullet()
    clock = RateClock()
    with World(WorldConfig(gravity_m_per_s2=0.0), bullet=bullet) as world:
        character = Character(world, (0.0, 0.0, 2.0))  # floating: no contacts at all
        controller = BalanceController(character.model)
        targets = standing_targets(character, character.read_state())
        targets = type(targets)(
            {
                name: np.array([0.0, 0.3, 0.0, 0.954]) / np.linalg.norm([0.3, 0.954])
                if q.size == 4
                else q - 0.4
                for name, q in targets.joint_positions.items()
            },
            targets.root_orientation_in_world_xyzw,
            targets.com_position_in_world_m + 0.1,
            targets.com_velocity_in_world_m_per_s,
            targets.stance,
        )
        bullet.calls.clear()
        for step in range(300):
            if clock.is_control_step(step):
                state = character.read_state()
                before = len(bullet.calls)
                output = controller.compute(state, targets)
                assert len(bullet.calls) == before  # the controller itself never touches PyBullet
                character.command_torques(output.torques_by_joint)
            character.send_held_torques()
            world.step()
        final = character.read_state()
    names = {name for name, _ in bullet.calls}
    assert not names & set(FORBIDDEN)
    # The torques really moved the joints.
    assert abs(final.joint_positions["right_knee"][0]) > 0.05
