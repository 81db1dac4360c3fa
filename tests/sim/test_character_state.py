"""Character.read_state's layout (built from flat arrays and index arrays for speed) checked
against the PyBullet calls it summarises, and read_joint_positions against read_state."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.sim.character import SPHERICAL, Character
from styleteleop.sim.world import World


@pytest.fixture(scope="module")
def moved_character():
    """The character after 60 steps under small joint torques (nothing at rest, no symmetry)."""
    with World() as world:
        character = Character(world)
        rng = np.random.default_rng(1)
        character.command_torques(
            {j.name: rng.normal(size=j.dof_count) * 5.0 for j in character.model.actuated_joints}
        )
        for _ in range(60):
            character.send_held_torques()
            world.step()
        yield world, character


def test_state_matches_pybullet_link_and_joint_states(moved_character):
    world, character = moved_character
    p, body, model = world.bullet, character.body_id, character.model
    state = character.read_state()
    for index, name in enumerate(model.link_names):
        link = p.getLinkState(
            body,
            index,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=world.client_id,
        )
        assert state.link_com_positions_in_world_m[index].tolist() == list(link[0]), name
        assert state.link_frame_positions_in_world_m[index].tolist() == list(link[4]), name
        assert state.link_orientations_in_world_xyzw[index].tolist() == list(link[5]), name
        assert state.link_com_velocities_in_world_m_per_s[index].tolist() == list(link[6]), name
    for spec in model.actuated_joints:
        position, velocity = p.getJointStateMultiDof(
            body, spec.link_index, physicsClientId=world.client_id
        )[:2]
        assert state.joint_positions[spec.name].tolist() == list(position), spec.name
        assert state.joint_velocities_in_child_rad_per_s[spec.name].tolist() == list(velocity)
        assert not state.joint_positions[spec.name].flags.writeable


def test_dof_axes_and_origins_by_joint(moved_character):
    _, character = moved_character
    state = character.read_state()
    for spec in character.model.actuated_joints:
        dofs = slice(spec.dof_start, spec.dof_start + spec.dof_count)
        rotation = Rotation.from_quat(state.link_orientations_in_world_xyzw[spec.link_index])
        expected = (
            rotation.as_matrix().T  # the child frame's axes, one per row
            if spec.kind == SPHERICAL
            else rotation.apply(spec.axis_in_child)[None, :]
        )
        np.testing.assert_allclose(state.dof_axes_in_world[dofs], expected, atol=1e-15)
        origin = state.link_frame_positions_in_world_m[spec.link_index]
        assert (state.dof_origins_in_world_m[dofs] == origin).all(), spec.name


def test_joint_positions_alone_equal_the_full_states(moved_character):
    _, character = moved_character
    alone = character.read_joint_positions()
    state = character.read_state()
    assert set(alone) == set(state.joint_positions)
    for name, values in alone.items():
        assert type(values) is tuple and list(values) == state.joint_positions[name].tolist()


def test_link_rotations_are_the_orientations_as_matrices(moved_character):
    """The state's rotation matrices (shared by its users instead of recomputed) are scipy's
    matrices of its quaternions, to the bit, and read-only like every state array."""
    _, character = moved_character
    state = character.read_state()
    expected = Rotation.from_quat(state.link_orientations_in_world_xyzw).as_matrix()
    assert np.array_equal(state.link_rotations_in_world, expected)
    assert not state.link_rotations_in_world.flags.writeable


def test_the_feet_carry_the_standing_characters_weight():
    """Standing still under the controller for 1 s, the ground's normal forces on the two feet
    (`CharacterState.foot_normal_forces_n`) add up to m g, shared about evenly, and nothing
    else touches the ground; a foot in the air carries nothing."""
    from styleteleop.benchmarks.stand import standing_targets
    from styleteleop.control.controller import BalanceController
    from styleteleop.control.loop import ControlLoop

    with World() as world:
        character = Character(world)
        loop = ControlLoop(world, character, BalanceController(character.model))
        targets = standing_targets(character, character.read_state())
        for _ in range(600):
            loop.step(targets)
        state = character.read_state()
        weight_n = character.model.total_mass_kg * world.config.gravity_m_per_s2
        forces = state.foot_normal_forces_n
        assert forces["left"] + forces["right"] == pytest.approx(weight_n, rel=0.03)
        assert 0.35 < forces["left"] / weight_n < 0.65
        assert state.links_touching_ground == {"left_ankle", "right_ankle"}
    with World() as world:  # the first read: no physics step, no contact yet
        assert Character(world).read_state().foot_normal_forces_n == {"right": 0.0, "left": 0.0}
