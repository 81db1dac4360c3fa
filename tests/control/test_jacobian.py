"""Jacobians against finite differences of PyBullet's own link COM positions (one checker)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.control.jacobian import (
    cross_3d,
    jacobian_transpose_torques,
    jacobian_transpose_torques_of_points,
    point_jacobian_in_world,
)
from styleteleop.sim.character import SPHERICAL, Character
from styleteleop.sim.world import World, WorldConfig

STEP_RAD = 1e-6


def random_pose(character: Character, seed: int) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    pose = {}
    for spec in character.model.actuated_joints:
        if spec.kind == SPHERICAL:
            pose[spec.name] = Rotation.from_rotvec(rng.normal(0.0, 0.4, 3)).as_quat()
        else:
            pose[spec.name] = np.array([rng.uniform(spec.lower_rad, spec.upper_rad) * 0.5])
    return pose


def perturbed(
    pose: dict[str, np.ndarray], spec, component: int, step: float
) -> dict[str, np.ndarray]:
    """The pose with one DoF moved: a revolute angle, or a spherical joint turned about a child axis."""
    moved = dict(pose)
    if spec.kind == SPHERICAL:
        delta = np.zeros(3)
        delta[component] = step
        moved[spec.name] = (
            Rotation.from_quat(pose[spec.name]) * Rotation.from_rotvec(delta)
        ).as_quat()
    else:
        moved[spec.name] = pose[spec.name] + step
    return moved


def assert_jacobian_matches_finite_differences(character, pose, link_name, jacobian, mask) -> None:
    """The one checker: column d of ``jacobian`` vs the central difference of the link COM."""
    model = character.model
    link = model.link_index(link_name)
    numeric = np.zeros((3, model.dof_count))
    for spec in model.actuated_joints:
        for component in range(spec.dof_count):
            dof = spec.dof_start + component
            positions = []
            for sign in (+1, -1):
                character.set_pose(perturbed(pose, spec, component, sign * STEP_RAD))
                positions.append(character.read_state().link_com_positions_in_world_m[link])
            numeric[:, dof] = (positions[0] - positions[1]) / (2 * STEP_RAD)
    character.set_pose(pose)
    # DoFs off the chain must not move the point at all: the mask is part of what is checked.
    assert np.allclose(numeric[:, ~mask], 0.0, atol=1e-6)
    np.testing.assert_allclose(jacobian, numeric, atol=2e-5)


@pytest.fixture(scope="module")
def fixed_character():
    with World(WorldConfig(gravity_m_per_s2=0.0)) as world:
        yield Character(world, (0.3, -0.2, 1.5), fixed_base=True)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("link_name", ["right_ankle", "left_wrist", "neck", "left_knee"])
def test_link_com_jacobian_matches_finite_differences(fixed_character, seed, link_name):
    pose = random_pose(fixed_character, seed)
    fixed_character.set_pose(pose)
    state = fixed_character.read_state()
    model = fixed_character.model
    link = model.link_index(link_name)
    mask = model.link_ancestor_dofs[link]
    jacobian = point_jacobian_in_world(
        state.link_com_positions_in_world_m[link],
        state.dof_axes_in_world,
        state.dof_origins_in_world_m,
        mask,
    )
    assert_jacobian_matches_finite_differences(fixed_character, pose, link_name, jacobian, mask)


def test_jacobian_transpose_torques_equal_transposed_jacobian_times_force(fixed_character):
    pose = random_pose(fixed_character, 3)
    fixed_character.set_pose(pose)
    state = fixed_character.read_state()
    model = fixed_character.model
    link = model.link_index("right_wrist")
    mask = model.link_ancestor_dofs[link]
    point = state.link_com_positions_in_world_m[link]
    force = np.array([3.0, -7.0, 11.0])
    jacobian = point_jacobian_in_world(
        point, state.dof_axes_in_world, state.dof_origins_in_world_m, mask
    )
    torques = jacobian_transpose_torques(
        point, force, state.dof_axes_in_world, state.dof_origins_in_world_m, mask
    )
    np.testing.assert_allclose(torques, jacobian.T @ force, atol=1e-12)
    assert np.count_nonzero(torques) == np.count_nonzero(mask)


def test_torques_of_several_points_are_each_points_torques_to_the_bit(fixed_character):
    """The batched J^T F of five forces on the right foot equals five single products
    bit for bit (the sole forces' leg torques rely on it to keep runs byte-identical)."""
    pose = random_pose(fixed_character, 5)
    fixed_character.set_pose(pose)
    state = fixed_character.read_state()
    model = fixed_character.model
    foot = model.link_index("right_ankle")
    mask = model.link_ancestor_dofs[foot]
    axes, origins = state.dof_axes_in_world, state.dof_origins_in_world_m
    rng = np.random.default_rng(11)
    points = state.link_frame_positions_in_world_m[foot] + rng.normal(scale=0.1, size=(5, 3))
    forces = rng.normal(scale=50.0, size=(5, 3))
    batched = jacobian_transpose_torques_of_points(points, forces, axes, origins, mask)
    for point, force, row in zip(points, forces, batched, strict=True):
        assert np.array_equal(row, jacobian_transpose_torques(point, force, axes, origins, mask))


def test_cross_3d_is_np_cross_to_the_bit_when_broadcast():
    rng = np.random.default_rng(3)
    axes = rng.normal(size=(30, 1, 3))
    levers = rng.normal(size=(30, 15, 3))
    force = rng.normal(size=3)
    assert np.array_equal(cross_3d(axes, levers), np.cross(axes, levers))
    assert np.array_equal(cross_3d(levers, force), np.cross(levers, force))
    assert np.array_equal(cross_3d(np.eye(3)[0], np.eye(3)[1]), [0.0, 0.0, 1.0])
