"""The whole-body law (control/whole_body.py): its Jacobians against finite differences, its
gravity against the potential energy's gradient, its geometry and its solve on hand-computed
cases, and the controller on the standing character."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial import ConvexHull
from tests.control.test_jacobian import STEP_RAD, perturbed, random_pose

from styleteleop.control.controller import ControllerConfig
from styleteleop.control.damping import character_link_jacobians
from styleteleop.control.force_distribution import SoleGeometry, sole_points_in_world_m
from styleteleop.control.whole_body import (
    WholeBodyConfig,
    com_row_acceleration_m_per_s2,
    convex_hull_2d,
    distance_outside_polygon_2d,
    friction_pyramid_edges,
    generalized_gravity_forces_n,
    point_jacobian_on_link,
    point_within_polygon_2d,
    solve_whole_body,
    standing_com_weight_kg,
    support_polygon_2d,
    walking_release_weight,
)
from styleteleop.control.whole_body_controller import WholeBodyController, controller_for
from styleteleop.motion.interpolation import low_passed
from styleteleop.sim.character import FOOT_LINKS, Character
from styleteleop.sim.world import World, WorldConfig
from styleteleop.teleop import start_pose_targets

GRAVITY = np.array([0.0, 0.0, -9.8])


@pytest.fixture(scope="module")
def posed_character():
    with World(WorldConfig(gravity_m_per_s2=0.0)) as world:
        character = Character(world, (0.3, -0.2, 1.5), fixed_base=True)
        character.set_pose(random_pose(character, 3))
        yield character


def _central_differences(character, pose, measure, step_rad: float) -> np.ndarray:
    """(..., dofs): d measure / d q per DoF of ``pose``, by central differences."""
    columns = {}
    for spec in character.model.actuated_joints:
        for component in range(spec.dof_count):
            values = []
            for sign in (+1, -1):
                character.set_pose(perturbed(pose, spec, component, sign * step_rad))
                values.append(np.asarray(measure(character.read_state())))
            columns[spec.dof_start + component] = (values[0] - values[1]) / (2 * step_rad)
    character.set_pose(pose)
    return np.stack([columns[d] for d in range(character.model.dof_count)], axis=-1)


def _pose_state_and_jacobians(character):
    """The character's pose (joint name -> position), state and link Jacobians."""
    state = character.read_state()
    pose = {name: np.asarray(value) for name, value in state.joint_positions.items()}
    return pose, state, character_link_jacobians(state, character.model)


def _sole_corners(state, model, side):
    link = model.link_index(FOOT_LINKS[side])
    corners, *_ = sole_points_in_world_m(
        SoleGeometry(),
        state.link_frame_positions_in_world_m[link],
        state.link_orientations_in_world_xyzw[link],
    )
    return corners


def test_sole_corner_jacobian_matches_finite_differences_and_the_root_columns(posed_character):
    character, model = posed_character, posed_character.model
    pose, state, (linear, angular) = _pose_state_and_jacobians(character)
    link = model.link_index("left_ankle")
    corner = _sole_corners(state, model, "left")[1]  # the toe on the sole's negative side
    jacobian = point_jacobian_on_link(
        linear[link], angular[link], state.link_com_positions_in_world_m[link], corner
    )
    # PyBullet's link frames come in single precision (~1e-7 m): a step of 1e-4 rad keeps
    # their rounding under 1e-3 of a column, where STEP_RAD (for the COMs) would not.
    numeric = _central_differences(
        character, pose, lambda moved: _sole_corners(moved, model, "left")[1], 1e-4
    )
    np.testing.assert_allclose(jacobian[:, 6:], numeric, atol=1e-3)
    assert np.abs(numeric).max() > 0.1  # the corner moves: the check can fail
    # The root's columns: a translation moves it one for one, a spin w by w x (p - x_0).
    np.testing.assert_allclose(jacobian[:, :3], np.eye(3))
    spin = np.array([0.3, -0.5, 0.7])
    lever = corner - state.link_com_positions_in_world_m[0]
    np.testing.assert_allclose(jacobian[:, 3:6] @ spin, np.cross(spin, lever), atol=1e-12)


def test_gravity_forces_are_minus_the_potential_energys_gradient(posed_character):
    character, model = posed_character, posed_character.model
    pose, state, (linear, _) = _pose_state_and_jacobians(character)
    forces = generalized_gravity_forces_n(linear, model.link_masses_kg, GRAVITY)

    def potential_energy_j(moved) -> float:
        return float(model.link_masses_kg @ moved.link_com_positions_in_world_m[:, 2] * 9.8)

    gradient = _central_differences(character, pose, potential_energy_j, STEP_RAD)
    np.testing.assert_allclose(forces[6:], -gradient, atol=1e-4)
    assert np.abs(gradient).max() > 1.0
    # The root's rows: the whole weight, and its moment about link 0's COM.
    np.testing.assert_allclose(forces[:3], model.link_masses_kg.sum() * GRAVITY)
    levers = state.link_com_positions_in_world_m - state.link_com_positions_in_world_m[0]
    moment = np.cross(levers, model.link_masses_kg[:, None] * GRAVITY).sum(axis=0)
    np.testing.assert_allclose(forces[3:6], moment, atol=1e-9)


def test_friction_pyramid_edges_lie_on_the_cone_at_the_coefficient():
    edges = friction_pyramid_edges(0.6)
    np.testing.assert_allclose(np.linalg.norm(edges[:2], axis=0) / edges[2], 0.6)
    np.testing.assert_allclose(edges.sum(axis=1), [0.0, 0.0, 4.0])


def test_convex_hull_is_scipys_and_counter_clockwise():
    points = np.random.default_rng(0).normal(size=(12, 2))
    hull = convex_hull_2d(points)
    assert {tuple(p) for p in hull} == {tuple(points[i]) for i in ConvexHull(points).vertices}
    edges = np.roll(hull, -1, axis=0) - hull
    following = np.roll(edges, -1, axis=0)
    assert np.all(edges[:, 0] * following[:, 1] - edges[:, 1] * following[:, 0] > 0)
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5], [1.0, 0.5]])
    assert len(convex_hull_2d(square)) == 4  # the inner and the collinear points dropped


def test_a_point_is_moved_inside_the_polygon_by_the_margin():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    np.testing.assert_array_equal(point_within_polygon_2d([0.5, 0.3], square, 0.1), [0.5, 0.3])
    # Inside but nearer the edge than the margin: moved towards the centre.
    inside = point_within_polygon_2d([0.5, 0.05], square, 0.1)
    np.testing.assert_allclose(inside, [0.5, 0.1])
    # Outside beyond an edge: the nearest point (0.5, 1), then 0.1 towards (0.5, 0.5).
    np.testing.assert_allclose(point_within_polygon_2d([0.5, 3.0], square, 0.1), [0.5, 0.9])
    # Beyond a corner: the corner, then 0.1 along the diagonal.
    corner = point_within_polygon_2d([2.0, 2.0], square, 0.1)
    np.testing.assert_allclose(corner, [1.0, 1.0] - 0.1 / np.sqrt(2))


def test_a_points_distance_outside_a_polygon_is_signed():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert distance_outside_polygon_2d([0.5, 0.3], square) == pytest.approx(-0.3)
    assert distance_outside_polygon_2d([0.5, 1.25], square) == pytest.approx(0.25)
    # Beyond a corner: the larger of the two edges' distances, not the Euclidean one.
    assert distance_outside_polygon_2d([1.3, 1.4], square) == pytest.approx(0.4)


def test_a_box_at_rest_is_carried_by_its_four_corners_equally():
    """One rigid body (no joints), 4 kg, on four corners 0.1 m below its COM: at rest the
    ground carries a quarter of its weight at each corner and no friction."""
    mass, inertia = 4.0, 0.02
    mass_matrix = np.diag([mass] * 3 + [inertia] * 3)
    gravity = np.concatenate([mass * GRAVITY, np.zeros(3)])
    corners = [
        np.array([x, y, -0.1]) for x, y in ((-0.1, -0.05), (0.1, -0.05), (0.1, 0.05), (-0.1, 0.05))
    ]
    linear = np.concatenate([np.eye(3), np.zeros((3, 3))], axis=1)
    angular = np.concatenate([np.zeros((3, 3)), np.eye(3)], axis=1)
    jacobians = np.stack([point_jacobian_on_link(linear, angular, np.zeros(3), c) for c in corners])
    config = WholeBodyConfig()
    solution = solve_whole_body(
        mass_matrix,
        gravity,
        np.zeros(6),
        {"box": jacobians},
        {"box": np.concatenate([linear, angular])},
        linear,
        np.zeros(3),
        np.zeros(3),
        np.zeros(0),
        np.zeros(0),
        config.com_weight_kg,
        config.root_weight_kg_m2,
        config,
    )
    np.testing.assert_allclose(solution.ground_forces_n["box"][:, 2], mass * 9.8 / 4, rtol=1e-4)
    np.testing.assert_allclose(solution.ground_forces_n["box"][:, :2], 0.0, atol=1e-3)
    np.testing.assert_allclose(solution.accelerations, 0.0, atol=1e-4)
    assert solution.torques_nm.shape == (0,)


def test_controller_on_the_standing_character_balances_its_weight_within_friction():
    with World(WorldConfig()) as world:
        character = Character(world)
        config = ControllerConfig(law="whole_body")
        controller = controller_for(character.model, config)
        assert isinstance(controller, WholeBodyController)
        state = character.read_state()
        terms = controller.update(state, start_pose_targets(state))
        output = controller.torques(character.read_joint_positions(), 0.0)
    solution = controller.last_solution
    forces = np.concatenate(list(solution.ground_forces_n.values()))
    assert set(solution.ground_forces_n) == {"right", "left"}
    weight_n = character.model.link_masses_kg.sum() * 9.8
    assert forces[:, 2].sum() == pytest.approx(weight_n, rel=0.02)
    assert np.all(forces[:, 2] >= 0)
    assert np.all(np.abs(forces[:, :2]) <= 0.6 * forces[:, 2:3] + 1e-9)
    np.testing.assert_array_equal(terms.terms["whole_body"], solution.torques_nm)
    np.testing.assert_array_equal(output.total, solution.torques_nm)
    np.testing.assert_array_equal(
        output.torques_by_joint["left_knee"],
        solution.torques_nm[character.model.dof_slice("left_knee")],
    )


def test_law_and_whole_body_settings_are_validated():
    with pytest.raises(ValueError, match="law must be one of"):
        ControllerConfig(law="qp")
    with pytest.raises(ValueError, match="com_weight_kg"):
        WholeBodyConfig(com_weight_kg=-1.0)
    with pytest.raises(ValueError, match="support_margin_m"):
        WholeBodyConfig(support_margin_m=float("nan"))
    assert WholeBodyConfig(com_weight_kg=5).com_weight_kg == 5


def test_the_com_rows_weight_ramps_to_the_standing_weight_in_a_long_double_stance():
    config = WholeBodyConfig(
        com_weight_kg=5.0, standing_com_weight_kg=25.0, standing_after_s=0.3, standing_ramp_s=0.5
    )
    assert standing_com_weight_kg(config, None) == 5.0
    assert standing_com_weight_kg(config, 0.2) == 5.0
    assert standing_com_weight_kg(config, 0.55) == pytest.approx(15.0)
    assert standing_com_weight_kg(config, 2.0) == 25.0
    step = dataclasses.replace(config, standing_ramp_s=0.0)
    assert (standing_com_weight_kg(step, 0.29), standing_com_weight_kg(step, 0.3)) == (5.0, 25.0)


def test_the_lipm_sync_acceleration_is_eq_23_over_the_mass_in_single_stance():
    from styleteleop.control.targets import HumanLipm
    from styleteleop.motion.stance import StanceState

    with World(WorldConfig()) as world:
        character = Character(world)
        model = character.model
        controller = WholeBodyController(model, ControllerConfig(law="whole_body"))
        state = character.read_state()
    human = HumanLipm(np.array([0.05, 0.02, 0.0]), 0.9)
    left_stance = dataclasses.replace(
        start_pose_targets(state), stance=StanceState.LEFT_STANCE, human=human
    )
    ankle = state.link_frame_positions_in_world_m[model.link_index(FOOT_LINKS["left"])]
    d_c = state.com_position_in_world_m - ankle
    h_c = d_c[2]
    # eq 22-23 by hand: g ((d_H / h_H)(h_C / h_H) - d_C / h_C)
    expected = 9.8 * (np.array([0.05, 0.02]) / 0.9 * (h_c / 0.9) - d_c[:2] / h_c)
    np.testing.assert_allclose(
        controller._lipm_sync_acceleration_m_per_s2(state, left_stance), expected, rtol=1e-12
    )
    assert np.abs(expected).max() > 0.1
    double = dataclasses.replace(left_stance, stance=StanceState.DOUBLE_STANCE)
    np.testing.assert_array_equal(controller._lipm_sync_acceleration_m_per_s2(state, double), 0.0)


def test_the_root_rows_weight_falls_to_the_hip_strategys_as_the_capture_point_nears_the_edge():
    """Two soles making the unit square; COM 0.981 m up, so omega = sqrt(9.81 / 0.981) = sqrt 10
    and the capture point is p + v / sqrt(10). The weight is the root's well inside, the hip
    strategy's at or beyond the edge, and linear in the last ``hip_strategy_margin_m``."""
    with World(WorldConfig()) as world:
        character = Character(world)
        rest = character.read_state()
    config = ControllerConfig(
        law="whole_body",
        gravity_m_per_s2=9.81,
        whole_body=WholeBodyConfig(
            root_weight_kg_m2=5.0, hip_strategy_root_weight_kg_m2=2.0, hip_strategy_margin_m=0.02
        ),
    )
    controller = WholeBodyController(character.model, config)
    soles = {
        "left": np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.4, 0.0], [0.0, 0.4, 0.0]]),
        "right": np.array([[0.0, 0.6, 0.0], [1.0, 0.6, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]]),
    }
    omega = np.sqrt(10.0)

    square = support_polygon_2d(soles)
    np.testing.assert_allclose(square, [[0, 0], [1, 0], [1, 1], [0, 1]])

    def weight(com_xy, velocity_xy, polygon=square):
        state = dataclasses.replace(
            rest,
            com_position_in_world_m=np.array([*com_xy, 0.981]),
            com_velocity_in_world_m_per_s=np.array([*velocity_xy, 0.0]),
        )
        return controller._root_weight_kg_m2(state, polygon)

    assert weight((0.5, 0.5), (0.0, 0.0)) == pytest.approx(5.0)
    assert weight((0.5, 0.99), (0.0, 0.0)) == pytest.approx(3.5)  # 1 cm in: half way
    assert weight((0.5, 0.9), (0.0, 0.2 * omega)) == pytest.approx(2.0)  # the point at y = 1.1
    assert weight((0.5, 0.97), (0.0, -0.1 * omega)) == pytest.approx(5.0)  # moving inwards
    assert weight((0.5, 1.1), (0.0, 0.0), None) == pytest.approx(5.0)  # not a double stance
    off = WholeBodyController(
        character.model,
        dataclasses.replace(
            config,
            whole_body=dataclasses.replace(config.whole_body, hip_strategy_root_weight_kg_m2=0.0),
        ),
    )
    state = dataclasses.replace(rest, com_position_in_world_m=np.array([0.5, 1.1, 0.981]))
    assert off._root_weight_kg_m2(state, square) == pytest.approx(5.0)


def test_the_com_rows_lateral_position_gain_is_scaled_along_the_axis_only():
    """kp 60, kd 15; error (0.1, 0.2, 0.05) m, (0.4, -0.2, 0) m/s; lateral axis y, scale 0.25:
    x 6 + 6, y 0.25 * 12 - 3, z 3."""
    error, rate = np.array([0.1, 0.2, 0.05]), np.array([0.4, -0.2, 0.0])
    np.testing.assert_allclose(
        com_row_acceleration_m_per_s2(60.0, 15.0, error, rate), [12.0, 9.0, 3.0]
    )
    np.testing.assert_allclose(
        com_row_acceleration_m_per_s2(60.0, 15.0, error, rate, np.array([0.0, 1.0, 0.0]), 0.25),
        [12.0, 0.0, 3.0],
    )
    # Along a diagonal axis only that part goes: the part along (1, -1) stays whole.
    diagonal = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    scaled = com_row_acceleration_m_per_s2(60.0, 15.0, error, np.zeros(3), diagonal, 0.0)
    np.testing.assert_allclose(scaled @ diagonal, 0.0, atol=1e-12)
    np.testing.assert_allclose(scaled[0] - scaled[1], 60.0 * (0.1 - 0.2))


def test_in_single_stance_the_sideways_pull_is_across_the_roots_target_heading():
    """The character's rest state, its COM target 0.1 m off in x and in y, the root's target
    turned to face +y (so the lateral axis is -x); at scale 0 the single stance's row keeps
    only the y pull (kp 0.1), the double stance's both."""
    from scipy.spatial.transform import Rotation

    from styleteleop.conventions import Y_UP_TO_Z_UP
    from styleteleop.motion.stance import StanceState

    with World(WorldConfig()) as world:
        character = Character(world)
        state = character.read_state()
    config = ControllerConfig(
        law="whole_body", whole_body=WholeBodyConfig(single_stance_lateral_com_kp_scale=0.0)
    )
    controller = WholeBodyController(character.model, config)
    facing_y = (Rotation.from_euler("z", 90.0, degrees=True) * Y_UP_TO_Z_UP).as_quat()
    targets = dataclasses.replace(
        start_pose_targets(state),
        root_orientation_in_world_xyzw=facing_y,
        com_position_in_world_m=state.com_position_in_world_m + np.array([0.1, 0.1, 0.0]),
        stance=StanceState.LEFT_STANCE,
    )
    still = dataclasses.replace(state, com_velocity_in_world_m_per_s=np.zeros(3))
    kp = config.whole_body.com_kp_per_s2
    single = controller._com_acceleration_m_per_s2(still, targets, None)
    np.testing.assert_allclose(single, [0.0, kp * 0.1, 0.0], atol=1e-9)
    double = dataclasses.replace(targets, stance=StanceState.DOUBLE_STANCE)
    np.testing.assert_allclose(
        controller._com_acceleration_m_per_s2(still, double, None), [kp * 0.1, kp * 0.1, 0.0]
    )


def test_the_forward_release_goes_over_to_a_damping_towards_the_given_velocity():
    """The case above (12, 9, 3) with x released half way to kd 0.6 = 9: 10.5; wholly: 9."""
    error, rate = np.array([0.1, 0.2, 0.05]), np.array([0.4, -0.2, 0.0])
    free, forward = np.array([0.6, -0.2, 0.0]), np.array([1.0, 0.0, 0.0])
    half = com_row_acceleration_m_per_s2(60.0, 15.0, error, rate, None, 1.0, forward, 0.5, free)
    np.testing.assert_allclose(half, [10.5, 9.0, 3.0])
    whole = com_row_acceleration_m_per_s2(60.0, 15.0, error, rate, None, 1.0, forward, 1.0, free)
    np.testing.assert_allclose(whole, [9.0, 9.0, 3.0])
    np.testing.assert_allclose(
        com_row_acceleration_m_per_s2(60.0, 15.0, error, rate, None, 1.0, forward, 0.0, free),
        [12.0, 9.0, 3.0],
    )


def test_low_pass_and_the_walking_release_weight_by_hand():
    assert low_passed(1.0, 3.0, 0.1, 0.9) == pytest.approx(1.2)
    assert low_passed(1.0, 3.0, 0.1, 0.0) == 3.0
    assert low_passed(1.0, 3.0, 0.0, 0.0) == 3.0
    config = WholeBodyConfig(walking_release_from_m_per_s=0.15, walking_release_full_m_per_s=0.3)
    weights = [walking_release_weight(config, v) for v in (0.1, 0.15, 0.225, 0.3, 0.5)]
    assert weights == [0.0, 0.0, pytest.approx(0.5), 1.0, 1.0]
    assert walking_release_weight(WholeBodyConfig(), 5.0) == 0.0  # off
    with pytest.raises(ValueError, match="walking_release_from_m_per_s <"):
        WholeBodyConfig(walking_release_from_m_per_s=0.3, walking_release_full_m_per_s=0.3)


def test_the_controller_low_passes_the_target_speed_and_releases_the_forward_row():
    """Targets at 0.3 then 0.5 m/s, 0.1 s apart, a 0.9 s time constant: 0.3, then 0.32. In
    single stance, facing +x, the COM still and 0.1 m behind its target in x and y, the target
    velocity (0.5, 0): released wholly, x is kd 0.5 = 7.5 and y stays kp 0.1; held, x is kp 0.1
    + kd 0.5."""
    from styleteleop.motion.stance import StanceState

    with World(WorldConfig()) as world:
        character = Character(world)
        state = character.read_state()
    config = ControllerConfig(
        law="whole_body",
        whole_body=WholeBodyConfig(
            walking_release_from_m_per_s=0.15,
            walking_release_full_m_per_s=0.3,
            walking_release_time_constant_s=0.9,
        ),
    )
    controller = WholeBodyController(character.model, config)
    still = dataclasses.replace(state, com_velocity_in_world_m_per_s=np.zeros(3))
    targets = dataclasses.replace(
        start_pose_targets(state),
        com_position_in_world_m=state.com_position_in_world_m + np.array([0.1, 0.1, 0.0]),
        com_velocity_in_world_m_per_s=np.array([0.3, 0.0, 0.0]),
        stance=StanceState.LEFT_STANCE,
    )
    assert controller._low_passed_target_speed_m_per_s(1.0, targets) == pytest.approx(0.3)
    faster = dataclasses.replace(targets, com_velocity_in_world_m_per_s=np.array([0.5, 0, 0]))
    assert controller._low_passed_target_speed_m_per_s(1.1, faster) == pytest.approx(0.32)
    kp, kd = config.whole_body.com_kp_per_s2, config.whole_body.com_kd_per_s
    released = controller._com_acceleration_m_per_s2(still, faster, None, 1.0)
    np.testing.assert_allclose(released, [kd * 0.5, kp * 0.1, 0.0], atol=1e-9)
    held = controller._com_acceleration_m_per_s2(still, faster, None, 0.0)
    np.testing.assert_allclose(held, [kp * 0.1 + kd * 0.5, kp * 0.1, 0.0], atol=1e-9)
    controller.reset()
    assert controller._low_passed_target_speed_m_per_s(2.0, faster) == pytest.approx(0.5)
    # Gated on the operator's steady steps: below 3 the speed going in is 0, from 0.5 to
    # 0.5 x 0.9 / (0.9 + 0.1) = 0.45; at 3 it counts again, 0.45 + 0.1 x 0.05 = 0.455.
    gated = WholeBodyController(
        character.model,
        dataclasses.replace(
            config,
            whole_body=dataclasses.replace(config.whole_body, walking_release_after_steps=3),
        ),
    )
    assert gated._low_passed_target_speed_m_per_s(
        1.0, dataclasses.replace(faster, steady_operator_steps=3)
    ) == pytest.approx(0.5)
    assert gated._low_passed_target_speed_m_per_s(
        1.1, dataclasses.replace(faster, steady_operator_steps=2)
    ) == pytest.approx(0.45)
    assert gated._low_passed_target_speed_m_per_s(
        1.2, dataclasses.replace(faster, steady_operator_steps=3)
    ) == pytest.approx(0.455)
