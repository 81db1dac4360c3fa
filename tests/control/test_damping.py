"""The Kd cap's inertias (control/damping.py) against PyBullet's own kinematics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.controller import (
    DEFAULT_PID_GAINS,
    BalanceController,
    ControllerConfig,
    joint_kind,
)
from styleteleop.control.damping import (
    TWIST_AXIS_IN_CHILD,
    capped_derivative_gains,
    character_dof_subtree_inertias_kg_m2,
    damping_caps_per_dof,
)
from styleteleop.sim.character import SPHERICAL, Character, load_character_model
from styleteleop.sim.world import World, WorldConfig


def kinetic_energy_j(character: Character, world: World) -> float:
    """sum 1/2 m v^2 + 1/2 w^T I w over the links, from PyBullet's link velocities."""
    p, cid, model = world.bullet, world.client_id, character.model
    links = p.getLinkStates(
        character.body_id,
        list(range(len(model.link_names))),
        computeLinkVelocity=1,
        computeForwardKinematics=1,
        physicsClientId=cid,
    )
    energy = 0.0
    for index, link in enumerate(links):
        rotation = Rotation.from_quat(link[5]).as_matrix()
        inertia = rotation @ model.link_inertias_in_link_kg_m2[index] @ rotation.T
        velocity, spin = np.asarray(link[6]), np.asarray(link[7])
        energy += 0.5 * model.link_masses_kg[index] * velocity @ velocity
        energy += 0.5 * spin @ inertia @ spin
    return energy


@pytest.mark.parametrize(
    "joint, component",
    [("chest", 0), ("right_hip", 1), ("left_knee", 0), ("right_shoulder", 2), ("neck", 1)],
)
def test_subtree_inertia_is_twice_the_kinetic_energy_of_a_unit_joint_speed(joint, component):
    """Spin one DoF at 1 rad/s with the root fixed and the rest at rest: 2 KE = I_d."""
    with World(WorldConfig(gravity_m_per_s2=0.0)) as world:
        character = Character(world, (0.0, 0.0, 1.5), fixed_base=True)
        model = character.model
        rng = np.random.default_rng(4)
        pose = {
            spec.name: Rotation.from_rotvec(rng.normal(0.0, 0.4, 3)).as_quat()
            if spec.kind == SPHERICAL
            else np.array([-0.6])
            for spec in model.actuated_joints
        }
        character.set_pose(pose)
        state = character.read_state()
        inertias = character_dof_subtree_inertias_kg_m2(state, model)
        spec = model.joint(joint)
        speed = np.zeros(spec.dof_count)
        speed[component] = 1.0
        world.bullet.resetJointStateMultiDof(
            character.body_id,
            spec.link_index,
            list(pose[joint]),
            targetVelocity=speed.tolist(),
            physicsClientId=world.client_id,
        )
        energy = kinetic_energy_j(character, world)
    assert inertias[spec.dof_start + component] == pytest.approx(2.0 * energy, rel=1e-6)


def test_kd_cap_keeps_table3_where_it_is_stable_and_caps_it_elsewhere():
    # dt = 1/600 s, cap 0.5: a DoF of 0.0036 kg m^2 carries at most 0.5 * 0.0036 * 600 = 1.08.
    capped = capped_derivative_gains(np.array([7.0, 7.0]), np.array([0.0036, 0.34]), 1 / 600, 0.5)
    np.testing.assert_allclose(capped, [1.08, 7.0])


def test_damping_caps_name_a_kind_or_only_its_twist():
    model = load_character_model()
    caps = damping_caps_per_dof(
        model.actuated_joints,
        joint_kind,
        0.5,
        {"hip.twist": 0.2, "ankle": 0.3, "shoulder": 0.4, "shoulder.twist": 0.1},
    )
    expected = np.full(model.dof_count, 0.5)
    for side in ("right", "left"):
        hip, ankle = model.joint(f"{side}_hip"), model.joint(f"{side}_ankle")
        shoulder = model.joint(f"{side}_shoulder")
        expected[hip.dof_start + TWIST_AXIS_IN_CHILD] = 0.2
        expected[model.dof_slice(ankle.name)] = 0.3
        expected[model.dof_slice(shoulder.name)] = 0.4
        expected[shoulder.dof_start + TWIST_AXIS_IN_CHILD] = 0.1  # the twist wins over its kind
    np.testing.assert_array_equal(caps, expected)
    with pytest.raises(ValueError, match="knee.twist: right_knee is not a spherical joint"):
        damping_caps_per_dof(model.actuated_joints, joint_kind, 0.5, {"knee.twist": 0.2})


def test_twist_dof_is_the_thighs_long_axis():
    """Standing, the hip's twist DoF turns about the vertical (the thigh's long axis)."""
    with World() as world:
        character = Character(world)
        state = character.read_state()
        hip = character.model.joint("right_hip")
        axis = state.dof_axes_in_world[hip.dof_start + TWIST_AXIS_IN_CHILD]
    np.testing.assert_allclose(np.abs(axis), [0.0, 0.0, 1.0], atol=1e-6)


def test_controller_caps_the_hip_twist_at_its_override_and_the_rest_at_the_default():
    """Kd in use after one tick = min(Kd, c I / dt) with c = 0.2 on the hip twist, 0.5 else."""
    with World() as world:
        character = Character(world)
        model = character.model
        state = character.read_state()
        controller = BalanceController(
            model, ControllerConfig(max_damping_per_step_overrides={"hip.twist": 0.2})
        )
        controller.update(state, standing_targets(character, state))
        inertias = character_dof_subtree_inertias_kg_m2(state, model)
        kd_in_use = controller.derivative_gains_nm_s_per_rad
        dt = controller.pid_timestep_s
    hip = model.joint("right_hip")
    twist = hip.dof_start + TWIST_AXIS_IN_CHILD
    ankle_roll = model.joint("right_ankle").dof_start
    assert kd_in_use[twist] == pytest.approx(0.2 * inertias[twist] / dt)
    assert kd_in_use[twist] < DEFAULT_PID_GAINS["hip"].kd_nm_s_per_rad
    assert kd_in_use[ankle_roll] == pytest.approx(0.5 * inertias[ankle_roll] / dt)
    assert kd_in_use[hip.dof_start] == DEFAULT_PID_GAINS["hip"].kd_nm_s_per_rad  # not capped
