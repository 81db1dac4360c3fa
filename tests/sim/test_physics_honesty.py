"""Nothing but joint torques, gravity and contacts moves the character."""

from __future__ import annotations

import numpy as np
import pybullet

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.controller import BalanceController, ControllerConfig
from styleteleop.sim.character import Character
from styleteleop.sim.clock import RateClock
from styleteleop.sim.honesty import NON_PHYSICAL_CALLS
from styleteleop.sim.world import World, WorldConfig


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


def run_floating(bullet: RecordingBullet, config: ControllerConfig) -> dict:
    """0.5 s of the controller on the character floating with gravity off (no contacts).

    The targets bend every joint (0.3 rad, knees and elbows -0.4 rad) and ask for the COM
    0.1 m away. Returns the recorded run.
    """
    clock = RateClock()
    with World(WorldConfig(gravity_m_per_s2=0.0), bullet=bullet) as world:
        character = Character(world, (0.0, 0.0, 2.0))
        controller = BalanceController(character.model, config)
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
        start = character.read_state()
        bullet.calls.clear()
        controller_calls = 0
        fastest_joint_rad_per_s = 0.0
        for step in range(300):
            if clock.is_control_step(step):
                state = character.read_state()
                fastest_joint_rad_per_s = max(
                    fastest_joint_rad_per_s,
                    *(np.abs(v).max() for v in state.joint_velocities_in_child_rad_per_s.values()),
                )
                before = len(bullet.calls)
                controller.update(state, targets)
                controller_calls += len(bullet.calls) - before
            joints = character.read_joint_positions()
            before = len(bullet.calls)
            output = controller.torques(joints, world.time_s)
            controller_calls += len(bullet.calls) - before
            character.command_torques(output.torques_by_joint)
            character.send_held_torques()
            world.step()
        final = character.read_state()
    return {
        "names": {name for name, _ in bullet.calls},
        "controller_calls": controller_calls,
        "start": start,
        "final": final,
        "fastest_joint_rad_per_s": fastest_joint_rad_per_s,
    }


def test_controlled_run_uses_only_torques_and_the_controller_never_calls_pybullet():
    run = run_floating(RecordingBullet(), ControllerConfig())
    assert run["controller_calls"] == 0  # update() and torques() never touch PyBullet
    assert not run["names"] & set(NON_PHYSICAL_CALLS)
    # The torques really moved the joints.
    assert abs(run["final"].joint_positions["right_knee"][0]) > 0.05


def test_internal_torques_do_not_move_the_com_of_a_floating_body():
    """Momentum conservation, and so a check of read_state's COM and of the PID's stability.

    The COM of a floating body cannot move under internal torques, as long as its joints stay
    below Bullet's 100 rad/s joint-speed clamp (not physical: an unstable per-tick PID hit it
    and the COM then drifted 0.5 m in 0.5 s). CR-VC is off: it pushes through stance feet,
    and in the air it only spins the legs.
    """
    run = run_floating(RecordingBullet(), ControllerConfig(use_crvc=False))
    assert run["fastest_joint_rad_per_s"] < 80.0
    start, final = run["start"], run["final"]
    assert abs(final.joint_positions["right_knee"][0]) > 0.05  # the body did move
    drift_m = np.linalg.norm(final.com_position_in_world_m - start.com_position_in_world_m)
    assert drift_m < 0.003
    assert np.linalg.norm(final.com_velocity_in_world_m_per_s) < 0.01
