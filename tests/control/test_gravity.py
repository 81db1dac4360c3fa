"""Gravity compensation alone (eq 14-15) holds a fixed-base character still."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.control.gravity import gravity_compensation_torques
from styleteleop.sim.character import SPHERICAL, Character
from styleteleop.sim.clock import RateClock
from styleteleop.sim.world import World


def pose_of(character: Character, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        spec.name: Rotation.from_rotvec(rng.normal(0.0, 0.35, 3)).as_quat()
        if spec.kind == SPHERICAL
        else np.array([0.5 * (spec.lower_rad + spec.upper_rad)])
        for spec in character.model.actuated_joints
    }


def joint_drift_deg(start, end, joints) -> float:
    drift = 0.0
    for spec in joints:
        if spec.kind == SPHERICAL:
            angle = (
                Rotation.from_quat(start[spec.name]).inv() * Rotation.from_quat(end[spec.name])
            ).magnitude()
        else:
            angle = abs(float(end[spec.name][0] - start[spec.name][0]))
        drift = max(drift, np.degrees(angle))
    return drift


def hold(seed: int, compensate: bool, duration_s: float = 2.0) -> float:
    clock = RateClock()
    with World() as world:
        character = Character(world, (0.0, 0.0, 1.5), fixed_base=True)
        model = character.model
        character.set_pose(pose_of(character, seed))
        start = character.read_state().joint_positions
        gravity = np.array([0.0, 0.0, -world.config.gravity_m_per_s2])
        for step in range(int(duration_s * clock.physics_hz)):
            if clock.is_control_step(step):
                state = character.read_state()
                torques = (
                    gravity_compensation_torques(
                        state.link_com_positions_in_world_m,
                        model.link_masses_kg,
                        gravity,
                        state.dof_axes_in_world,
                        state.dof_origins_in_world_m,
                        model.link_ancestor_dofs,
                    )
                    * compensate
                )
                character.command_torques(
                    {s.name: torques[model.dof_slice(s.name)] for s in model.actuated_joints}
                )
            character.send_held_torques()
            world.step()
        return joint_drift_deg(start, character.read_state().joint_positions, model.actuated_joints)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gravity_compensation_alone_holds_fixed_base_pose(seed):
    assert hold(seed, compensate=True) < 1.0


def test_without_compensation_the_same_pose_sags():
    # The check above can fail: without the torques the limbs fall by far more than 1 degree.
    assert hold(0, compensate=False, duration_s=0.5) > 10.0
