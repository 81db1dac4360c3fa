"""CR-VC (eq 16-17): the virtual force through a stance leg changes the ground reaction by f_r."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.control.crvc import (
    com_force_through_stance_leg,
    com_virtual_force_n,
    orientation_error_in_world,
    root_gains_per_world_axis,
    root_torque_as_hip_torque_in_child,
    root_virtual_torque_nm,
    stance_leg_weights,
)
from styleteleop.control.pid import JointPid, joint_errors
from styleteleop.motion.stance import StanceState
from styleteleop.sim.character import FOOT_LINKS, LEG_JOINTS, Character
from styleteleop.sim.world import World, WorldConfig

HOLD_KP_NM_PER_RAD = 500.0
HOLD_KD_NM_S_PER_RAD = 5.0
STIFF_GROUND_N_PER_M = 1e6


def foot_ground_reaction_n(character: Character, world: World, foot: str) -> np.ndarray:
    """Sum of the normal and friction forces the ground puts on the foot, world frame [N]."""
    p, link = world.bullet, character.model.link_index(foot)
    total = np.zeros(3)
    for c in p.getContactPoints(
        character.body_id, world.ground_id, link, -1, physicsClientId=world.client_id
    ):
        # The normal points from the ground (B) to the foot (A); PyBullet reports the friction
        # forces along their directions as applied to B (measured: a box pushed by +20 N x
        # reads +20 N), so on the foot they count negative.
        total += c[9] * np.asarray(c[7]) - c[10] * np.asarray(c[11]) - c[12] * np.asarray(c[13])
    return total


def mean_reaction_with_virtual_force(force_in_world_n: np.ndarray) -> np.ndarray:
    """Static check: pelvis fixed, gravity off, right sole resting on a stiff ground.

    The first draft's ground reaction never changed because (1) its straight, unheld leg was
    a mechanism that folded until the foot left the ground, and a straight leg is a strut
    whose vertical load no joint torque changes; (2) friction forces were summed with the
    wrong sign. Here the crouched right leg is held by a PD and the virtual force's torques
    (eq 17) are added on top. The ground is 1e6 N/m per contact point instead of 30000, so
    the foot barely moves and the PD's share of the load is negligible (on the soft ground
    the foot rises 4 mm against a 500 N m/rad hold, and the PD takes part of f). Returns
    the foot's ground reaction averaged over the last 0.25 s of 1 s.
    """
    with World(
        WorldConfig(gravity_m_per_s2=0.0, ground_stiffness_n_per_m=STIFF_GROUND_N_PER_M)
    ) as world:
        p, cid = world.bullet, world.client_id
        character = Character(world, (0.0, 0.0, 1.5), fixed_base=True)
        model = character.model
        # A crouch (hip +0.4, knee -0.8, ankle +0.4 rad about the same axis: the sole stays
        # flat): a straight leg is a strut, whose vertical load no joint torque can change.
        # The left foot is lifted out of the way.
        bend = {
            "right_hip": Rotation.from_euler("z", 0.4).as_quat(),
            "right_knee": np.array([-0.8]),
            "right_ankle": Rotation.from_euler("z", 0.4).as_quat(),
            "left_hip": Rotation.from_euler("z", 0.6).as_quat(),
        }
        character.set_pose(bend)
        sole_m = p.getAABB(character.body_id, model.link_index("right_ankle"), physicsClientId=cid)[
            0
        ][2]
        # Setup before the run: lower the fixed pelvis until the sole just touches the ground.
        base, orientation = p.getBasePositionAndOrientation(character.body_id, physicsClientId=cid)
        p.resetBasePositionAndOrientation(
            character.body_id,
            [base[0], base[1], base[2] - sole_m],
            orientation,
            physicsClientId=cid,
        )
        leg = LEG_JOINTS["right"]
        mask = model.dof_mask(leg)
        hold_pose = {name: np.array(character.read_state().joint_positions[name]) for name in leg}
        leg_specs = tuple(model.joint(name) for name in leg)
        hold = JointPid(
            np.full(model.dof_count, HOLD_KP_NM_PER_RAD) * mask,
            np.zeros(model.dof_count),
            np.full(model.dof_count, HOLD_KD_NM_S_PER_RAD) * mask,
            np.full(model.dof_count, 1e3),
            world.config.timestep_s,
        )
        # The virtual force acts at the COM height right above the sole's centre, as it does
        # when the COM stands over a single stance foot. (With the pelvis fixed the body COM
        # stays 8 cm beside the foot, and f_z's moment about it would tip the foot.)
        start = character.read_state()
        sole_centre_m = start.link_com_positions_in_world_m[model.link_index("right_ankle")]
        above_sole_m = np.array([*sole_centre_m[:2], start.com_position_in_world_m[2]])
        reactions = []
        for step in range(600):
            state = character.read_state()
            torques = hold.step(
                joint_errors(hold_pose, state.joint_positions, leg_specs, model.dof_count)
            ) + com_force_through_stance_leg(
                force_in_world_n,
                above_sole_m,
                state.dof_axes_in_world,
                state.dof_origins_in_world_m,
                mask,
            )
            character.command_torques({n: torques[model.dof_slice(n)] for n in leg})
            character.send_held_torques()
            world.step()
            if step >= 450:
                reactions.append(foot_ground_reaction_n(character, world, FOOT_LINKS["right"]))
        return np.mean(reactions, axis=0)


@pytest.mark.parametrize(
    # Pushes only (a resting sole cannot pull), with horizontal parts small enough that their
    # moment at the COM height stays inside the sole (beyond it the foot tips: 5 N at 0.85 m
    # against a 30 N load does).
    "force_in_world_n",
    [np.array([2.0, -1.0, 60.0]), np.array([-2.0, 1.5, 40.0])],
)
def test_virtual_force_through_stance_leg_is_the_change_of_ground_reaction(force_in_world_n):
    # Without the virtual force the resting sole carries nothing (gravity is off).
    np.testing.assert_allclose(mean_reaction_with_virtual_force(np.zeros(3)), 0.0, atol=0.05)
    reaction = mean_reaction_with_virtual_force(force_in_world_n)
    np.testing.assert_allclose(reaction, force_in_world_n, rtol=0.03, atol=0.2)


def test_com_virtual_force_is_pd_of_the_errors():
    np.testing.assert_allclose(
        com_virtual_force_n(50.0, 30.0, np.array([0.1, 0, -0.2]), np.array([0, 1.0, 0])),
        [5.0, 30.0, -10.0],
    )


def test_orientation_error_is_rotation_from_actual_to_desired_in_world():
    actual = Rotation.from_euler("z", 0.3)
    desired = Rotation.from_euler("x", 0.2) * actual
    np.testing.assert_allclose(
        orientation_error_in_world(desired.as_quat(), actual.as_quat()), [0.2, 0, 0], atol=1e-12
    )


def test_root_torque_on_hip_is_opposite_and_in_thigh_frame():
    thigh = Rotation.from_euler("y", np.pi / 2)
    hip = root_torque_as_hip_torque_in_child(np.array([1.0, 0.0, 0.0]), thigh.as_quat())
    np.testing.assert_allclose(thigh.apply(hip), [-1.0, 0.0, 0.0], atol=1e-12)


def test_double_stance_split_is_the_lever_rule():
    ankles = {"right": np.array([0.0, -0.1, 0.05]), "left": np.array([0.0, 0.1, 0.05])}
    weights = stance_leg_weights(StanceState.DOUBLE_STANCE, np.array([0.0, 0.05, 0.9]), ankles)
    assert weights == {"right": 0.25, "left": 0.75}
    assert stance_leg_weights(StanceState.RIGHT_STANCE, np.zeros(3), ankles) == {
        "right": 1.0,
        "left": 0.0,
    }


def test_root_torque_takes_the_yaw_gain_about_world_z_only():
    """Hand-computed: a 0.05 rad roll and a 0.05 rad yaw error, 0.1 rad/s of each, with
    5000 / 20 on roll-pitch and 300 / 20 on yaw: 250 + 2 and 15 + 2 N m."""
    error = np.array([0.05, 0.0, 0.05])
    rate = np.array([0.1, 0.0, 0.1])
    torque = root_virtual_torque_nm(
        root_gains_per_world_axis(5000.0, 300.0), root_gains_per_world_axis(20.0, 20.0), error, rate
    )
    np.testing.assert_allclose(torque, [252.0, 0.0, 17.0])
    # Equal gains are eq 16 with one scalar gain.
    np.testing.assert_allclose(
        root_virtual_torque_nm(root_gains_per_world_axis(7.0, 7.0), 3.0, error, rate),
        root_virtual_torque_nm(7.0, 3.0, error, rate),
    )
