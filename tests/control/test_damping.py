"""The Kd cap's inertias (control/damping.py) against PyBullet's own kinematics, a hand-computed
case and the stability of the 600 Hz PD map they are for."""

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
    character_free_body_dof_inertias_kg_m2,
    character_generalized_mass_matrix,
    damping_caps_per_dof,
    free_body_dof_inertias_kg_m2,
    generalized_mass_matrix,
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


def random_pose(model, seed: int) -> dict[str, np.ndarray]:
    """Spherical joints turned at random; knees and elbows bent 0.6 rad, inside their limits
    (a joint on its limit would not answer a torque freely)."""
    rng = np.random.default_rng(seed)
    return {
        spec.name: Rotation.from_rotvec(rng.normal(0.0, 0.4, 3)).as_quat()
        if spec.kind == SPHERICAL
        else np.array([-0.6 if spec.upper_rad <= 0.0 else 0.6])
        for spec in model.actuated_joints
    }


@pytest.mark.parametrize("seed", [4, 11])
def test_mass_matrix_gives_pybullets_kinetic_energy_for_any_velocity(seed):
    """Random root and joint velocities set in PyBullet: qdot^T M qdot = 2 KE of its links."""
    with World(WorldConfig(gravity_m_per_s2=0.0)) as world:
        character = Character(world, (0.0, 0.0, 1.5))
        model, p, cid, body = character.model, world.bullet, world.client_id, character.body_id
        character.set_pose(random_pose(model, seed))
        state = character.read_state()
        rng = np.random.default_rng(seed + 1)
        p.resetBaseVelocity(
            body, rng.normal(size=3).tolist(), rng.normal(size=3).tolist(), physicsClientId=cid
        )
        rates = rng.normal(size=model.dof_count)
        for spec in model.actuated_joints:
            p.resetJointStateMultiDof(
                body,
                spec.link_index,
                list(np.atleast_1d(character.read_joint_positions()[spec.name])),
                targetVelocity=rates[model.dof_slice(spec.name)].tolist(),
                physicsClientId=cid,
            )
        root = p.getLinkState(body, 0, computeLinkVelocity=1, physicsClientId=cid)
        qdot = np.concatenate([root[6], root[7], rates])  # link 0's COM velocity, its spin
        energy = kinetic_energy_j(character, world)
    mass_matrix = character_generalized_mass_matrix(state, model)
    assert qdot @ mass_matrix @ qdot == pytest.approx(2.0 * energy, rel=1e-6)


@pytest.mark.parametrize("joint, component", [("right_hip", 1), ("chest", 0), ("left_knee", 0)])
def test_inverse_mass_matrix_is_pybullets_response_to_a_unit_torque(joint, component):
    """At rest, floating, gravity off: one physics step of 1 N m on one DoF changes the joint
    rates by dt M^-1 e_d (semi-implicit Euler; no velocity, so no Coriolis term). This checks
    M, masses and inertias included, against the simulator's own dynamics."""
    with World(WorldConfig(gravity_m_per_s2=0.0)) as world:
        character = Character(world, (0.0, 0.0, 1.5))
        model = character.model
        character.set_pose(random_pose(model, 7))
        state = character.read_state()
        spec = model.joint(joint)
        dof = spec.dof_start + component
        torques = {s.name: np.zeros(s.dof_count) for s in model.actuated_joints}
        torques[joint][component] = 1.0
        character.command_torques(torques)
        character.send_held_torques()
        world.step()
        after = character.read_state().joint_velocities_in_child_rad_per_s
    rates = np.concatenate([np.atleast_1d(after[s.name]) for s in model.actuated_joints])
    inverse_column = np.linalg.inv(character_generalized_mass_matrix(state, model))[6:, 6 + dof]
    dt = world.config.timestep_s
    np.testing.assert_allclose(
        rates / dt, inverse_column, rtol=0.0, atol=0.01 * np.abs(inverse_column).max()
    )


def test_free_body_inertia_of_two_coaxial_bodies_is_their_reduced_inertia():
    """Two bodies spinning about one shared axis through both COMs, joined by a revolute DoF
    and floating free: the DoF turns I_0 I_1 / (I_0 + I_1) = 0.02 * 0.06 / 0.08 = 0.015."""
    mass_matrix = generalized_mass_matrix(
        np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.3]]),
        np.stack([np.eye(3), np.eye(3)]),
        np.stack([np.diag([0.5, 0.5, 0.02]), np.diag([0.7, 0.7, 0.06])]),
        np.array([3.0, 2.0]),
        np.array([[0.0, 0.0, 1.0]]),
        np.array([[0.0, 0.0, 1.15]]),
        np.array([[False], [True]]),
    )
    assert mass_matrix[6, 6] == pytest.approx(0.06)  # the child held alone: the old cap's I
    np.testing.assert_allclose(free_body_dof_inertias_kg_m2(mass_matrix), [0.015])


def explicit_pd_spectral_radius(inverse_mass_joint_block, kp, kd, dt) -> float:
    """max |eigenvalue| of one 600 Hz step of the free body under tau = -Kp q - Kd qdot
    (v' = v + dt M^-1 tau, q' = q + dt v'): above 1, the PD diverges by itself."""
    n = len(kp)
    dv_dq = -dt * inverse_mass_joint_block * kp[None, :]
    dv_dv = np.eye(n) - dt * inverse_mass_joint_block * kd[None, :]
    step = np.block([[np.eye(n) + dt * dv_dq, dt * dv_dv], [dv_dq, dv_dv]])
    return float(np.abs(np.linalg.eigvals(step)).max())


def test_free_body_cap_keeps_the_pd_stable_where_the_subtree_cap_did_not():
    """Knees bent 0.6 rad, hips flexed 0.3: with Kd capped on the subtree inertias M_dd (the
    cap until session 9) the free body's PD map diverges (the pelvis yaw mode, 300 Hz); on
    the free-body inertias it does not. Table 3's uncapped Kd diverges either way."""
    with World() as world:
        character = Character(world)
        model = character.model
        pose = {
            spec.name: Rotation.from_euler("z", 0.3).as_quat()
            if spec.name.endswith("_hip")
            else (np.array([0.0, 0.0, 0.0, 1.0]) if spec.kind == SPHERICAL else np.array([0.0]))
            for spec in model.actuated_joints
        }
        pose["right_knee"] = pose["left_knee"] = np.array([-0.6])
        character.set_pose(pose)
        state = character.read_state()
        controller = BalanceController(model, ControllerConfig())
        controller.update(state, standing_targets(character, state))
    mass_matrix = character_generalized_mass_matrix(state, model)
    inverse_joint_block = np.linalg.inv(mass_matrix)[6:, 6:]
    kp, dt = controller._pid.kp, controller.pid_timestep_s
    table3 = controller._kd_nm_s_per_rad
    caps = controller._damping_caps
    subtree_capped = capped_derivative_gains(table3, mass_matrix.diagonal()[6:], dt, caps)
    in_use = controller.derivative_gains_nm_s_per_rad
    np.testing.assert_allclose(
        in_use, capped_derivative_gains(table3, free_body_dof_inertias_kg_m2(mass_matrix), dt, caps)
    )
    assert explicit_pd_spectral_radius(inverse_joint_block, kp, table3, dt) > 2.0
    assert explicit_pd_spectral_radius(inverse_joint_block, kp, subtree_capped, dt) > 1.1
    assert explicit_pd_spectral_radius(inverse_joint_block, kp, in_use, dt) < 1.0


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
        inertias = character_free_body_dof_inertias_kg_m2(state, model)
        kd_in_use = controller.derivative_gains_nm_s_per_rad
        dt = controller.pid_timestep_s
    hip = model.joint("right_hip")
    twist = hip.dof_start + TWIST_AXIS_IN_CHILD
    ankle_roll = model.joint("right_ankle").dof_start
    assert kd_in_use[twist] == pytest.approx(0.2 * inertias[twist] / dt)
    assert kd_in_use[twist] < DEFAULT_PID_GAINS["hip"].kd_nm_s_per_rad
    assert kd_in_use[ankle_roll] == pytest.approx(0.5 * inertias[ankle_roll] / dt)
    assert kd_in_use[hip.dof_start] == DEFAULT_PID_GAINS["hip"].kd_nm_s_per_rad  # not capped
