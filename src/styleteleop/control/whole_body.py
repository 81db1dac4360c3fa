"""Whole-body balance as one bounded least squares per control tick (issue 5, an experiment).

Not the paper's law: section 6 adds a PID (eq 13), gravity compensation and virtual forces
(eq 14-17) and leaves the ground to accept whatever the feet push. Here the joint torques come
from the free body's equations of motion instead, solved together with the ground's forces:

    M qdd = S^T tau + g(q) + sum_k J_k^T f_k        (Coriolis terms left out)

with qdd the root's and the joints' accelerations and f_k the ground's force at each corner of
each stance sole, inside a friction pyramid and pushing only (f_k = B lambda_k, lambda_k >= 0).
The unknowns (qdd, lambda) minimise, with weights, the errors of: the root's six rows of the
equation (which tau cannot act on), the stance feet held still, the COM's acceleration
towards its target, the root's orientation and the joints' targets (PD accelerations); tau is
then the joints' rows. The ground cannot pull or slip in the solution, so no sole is asked
more than it can give (the paper's law's ``sole_overload``, README "Failure analysis").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from styleteleop.control.crvc import orientation_error_in_world
from styleteleop.control.damping import free_body_link_jacobians, generalized_mass_matrix
from styleteleop.control.force_distribution import (
    SoleGeometry,
    regularised_bounded_least_squares,
    sole_points_in_world_m,
)
from styleteleop.control.controller import SLOW_TERM_NAMES, ControlOutput, SlowTerms
from styleteleop.control.jacobian import cross_3d
from styleteleop.control.pid import DesiredJointPose
from styleteleop.control.targets import ControlTargets
from styleteleop.motion.geometry import Side
from styleteleop.sim.character import FOOT_LINKS, CharacterModel, CharacterState


def generalized_gravity_forces_n(
    linear_jacobians: np.ndarray, link_masses_kg: np.ndarray, gravity_in_world_m_per_s2: np.ndarray
) -> np.ndarray:
    """g(q) (6 + dofs,) [N, N m]: sum over links of J_v,i^T m_i g, gravity as generalized forces."""
    return np.einsum("ikn,i,k->n", linear_jacobians, link_masses_kg, gravity_in_world_m_per_s2)


def point_jacobian_on_link(
    link_linear_jacobian: np.ndarray,
    link_angular_jacobian: np.ndarray,
    link_com_in_world_m: np.ndarray,
    point_in_world_m: np.ndarray,
) -> np.ndarray:
    """(3, 6 + dofs) linear Jacobian of a point fixed on a link: v_p = v_i + w_i x (p - x_i)."""
    lever = np.asarray(point_in_world_m) - np.asarray(link_com_in_world_m)
    return link_linear_jacobian + cross_3d(link_angular_jacobian.T, lever).T


def friction_pyramid_edges(friction_coefficient: float) -> np.ndarray:
    """(3, 4) the edges of the friction pyramid on level ground, world z up: a force is
    inside the pyramid iff it is a non-negative combination of the columns."""
    mu = friction_coefficient
    return np.array([[mu, -mu, 0.0, 0.0], [0.0, 0.0, mu, -mu], [1.0, 1.0, 1.0, 1.0]])


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """(k, 2) the convex hull's vertices of (n, 2) points, counter-clockwise (Andrew's
    monotone chain; a dozen points per tick, where scipy's Qhull costs more to call)."""
    ordered = sorted(map(tuple, np.asarray(points, dtype=float)))

    def turn(o, a, b) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for point in ordered:
        while len(lower) >= 2 and turn(lower[-2], lower[-1], point) <= 0:
            lower.pop()
        lower.append(point)
    upper: list = []
    for point in reversed(ordered):
        while len(upper) >= 2 and turn(upper[-2], upper[-1], point) <= 0:
            upper.pop()
        upper.append(point)
    return np.array(lower[:-1] + upper[:-1])


def point_within_polygon_2d(point: np.ndarray, polygon: np.ndarray, margin_m: float) -> np.ndarray:
    """The point [m] if it lies at least ``margin_m`` inside the convex, counter-clockwise
    polygon (k, 2); else the nearest point of the polygon moved ``margin_m`` towards its
    vertices' mean (or that mean, if nearer)."""
    point = np.asarray(point, dtype=float)
    following = np.roll(polygon, -1, axis=0)
    edges = following - polygon
    normals_out = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals_out /= np.linalg.norm(normals_out, axis=1, keepdims=True)
    distances_out = np.einsum("kj,kj->k", point - polygon, normals_out)
    if np.all(distances_out <= -margin_m):
        return point
    fractions = np.clip(
        np.einsum("kj,kj->k", point - polygon, edges) / np.einsum("kj,kj->k", edges, edges), 0, 1
    )
    nearest_on_edges = polygon + fractions[:, None] * edges
    nearest = nearest_on_edges[np.argmin(np.linalg.norm(nearest_on_edges - point, axis=1))]
    centre = polygon.mean(axis=0)
    inward = centre - nearest
    length = float(np.linalg.norm(inward))
    return centre if length <= margin_m else nearest + inward * (margin_m / length)


@dataclass(frozen=True)
class WholeBodyConfig:
    """Gains [1/s^2, 1/s] of the PD accelerations and weights of the least squares.

    Weights are per row: the dynamics rows in 1/N, the accelerations' in kg (COM, feet) or
    kg m^2 (root, joints), so that a row's cost is about a force's or a torque's."""

    joint_kp_per_s2: float = 400.0
    joint_kd_per_s: float = 40.0
    root_kp_per_s2: float = 400.0
    root_kd_per_s: float = 40.0
    com_kp_per_s2: float = 60.0
    com_kd_per_s: float = 15.0
    foot_kd_per_s: float = 20.0
    dynamics_weight: float = 10.0
    foot_weight_kg: float = 100.0
    com_weight_kg: float = 45.0
    root_weight_kg_m2: float = 2.0
    leg_weight_kg_m2: float = 0.2
    upper_body_weight_kg_m2: float = 0.5
    friction_coefficient: float = 0.6
    support_margin_m: float = 0.02
    contact_height_m: float = 0.07
    swing_leg_weight_kg_m2: float = 2.0
    force_regularisation: float = 1e-3
    acceleration_regularisation: float = 1e-3

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (isinstance(value, float) and value >= 0):
                raise ValueError(f"WholeBodyConfig.{name} must be a float >= 0, got {value!r}")


@dataclass(frozen=True)
class WholeBodySolution:
    """One tick's solve: joint torques over the DoFs [N m, child frames], the accelerations
    (6 + dofs,), the ground forces per stance side (corners, 3) [N, world]."""

    torques_nm: np.ndarray
    accelerations: np.ndarray
    ground_forces_n: dict[str, np.ndarray]


def solve_whole_body(
    mass_matrix: np.ndarray,
    gravity_forces_n: np.ndarray,
    velocities: np.ndarray,
    contact_jacobians: dict[str, tuple[np.ndarray, np.ndarray]],
    foot_jacobians: dict[str, np.ndarray],
    com_jacobian: np.ndarray,
    com_acceleration_m_per_s2: np.ndarray,
    root_angular_acceleration_rad_per_s2: np.ndarray,
    joint_accelerations_rad_per_s2: np.ndarray,
    joint_weights: np.ndarray,
    config: WholeBodyConfig,
) -> WholeBodySolution:
    """The weighted bounded least squares of the module's docstring.

    ``contact_jacobians[side]`` = (corner Jacobians (4, 3, n), pyramid edges (3, 4)) of each
    stance sole; ``foot_jacobians[side]`` (6, n) the foot's linear (at its origin) and
    angular Jacobian; ``com_jacobian`` (3, n). Velocities (n,) in the same coordinates."""
    size = mass_matrix.shape[0]
    sides = list(contact_jacobians)
    columns = []  # per side: (n, 4 corners x 4 edges), J^T B
    for side in sides:
        corners, edges = contact_jacobians[side]
        columns.append(np.concatenate([corner.T @ edges for corner in corners], axis=1))
    force_map = np.concatenate(columns, axis=1) if columns else np.zeros((size, 0))
    forces = force_map.shape[1]
    rows, targets = [], []

    def add(weight: float | np.ndarray, matrix_q: np.ndarray, matrix_f: np.ndarray | None, b):
        block = np.zeros((matrix_q.shape[0], size + forces))
        block[:, :size] = matrix_q
        if matrix_f is not None:
            block[:, size:] = matrix_f
        weight = np.broadcast_to(np.asarray(weight, dtype=float), (matrix_q.shape[0],))
        rows.append(weight[:, None] * block)
        targets.append(weight * b)

    # The root's rows of M qdd - J^T f = g: no joint torque acts on them.
    add(config.dynamics_weight, mass_matrix[:6], -force_map[:6], gravity_forces_n[:6])
    for side, jacobian in foot_jacobians.items():
        add(config.foot_weight_kg, jacobian, None, -config.foot_kd_per_s * (jacobian @ velocities))
    add(config.com_weight_kg, com_jacobian, None, com_acceleration_m_per_s2)
    selector = np.zeros((3, size))
    selector[:, 3:6] = np.eye(3)
    add(config.root_weight_kg_m2, selector, None, root_angular_acceleration_rad_per_s2)
    joints = np.zeros((size - 6, size))
    joints[:, 6:] = np.eye(size - 6)
    add(joint_weights, joints, None, joint_accelerations_rad_per_s2)
    system, target = np.concatenate(rows), np.concatenate(targets)
    damping = np.concatenate(
        [
            np.full(size, config.acceleration_regularisation),
            np.full(forces, config.force_regularisation),
        ]
    )
    lower = np.concatenate([np.full(size, -np.inf), np.zeros(forces)])
    upper = np.full(size + forces, np.inf)
    x = regularised_bounded_least_squares(
        system, target, damping, np.zeros(size + forces), lower, upper
    )
    accelerations, weights = x[:size], x[size:]
    generalized = mass_matrix @ accelerations - force_map @ weights - gravity_forces_n
    ground = {}
    offset = 0
    for side in sides:
        _, edges = contact_jacobians[side]
        ground[side] = (weights[offset : offset + 16].reshape(4, 4) @ edges.T)
        offset += 16
    return WholeBodySolution(generalized[6:], accelerations, ground)


LEG_JOINT_NAMES = tuple(
    f"{side}_{joint}" for side in ("right", "left") for joint in ("hip", "knee", "ankle")
)
GRAVITY_IN_WORLD_M_PER_S2 = np.array([0.0, 0.0, -9.8])


@dataclass(frozen=True)
class WholeBodyRate:
    """The loop's timing contract (`control.loop.ControlLoop` reads ``pid_rate_hz``)."""

    pid_rate_hz: float


class WholeBodyController:
    """`solve_whole_body` once per control tick, its torques held until the next; the same
    interface as `control.controller.BalanceController` (``update``, ``torques``)."""

    needs_root_motion = False

    def __init__(self, model: CharacterModel, config: WholeBodyConfig, control_rate_hz: float):
        self.model, self.whole_body = model, config
        self.config = WholeBodyRate(control_rate_hz)
        self._actuated = model.actuated_joints
        self._joint_dofs = {spec.name: model.dof_slice(spec.name) for spec in self._actuated}
        self._leg_masks = {
            side: model.dof_mask(tuple(f"{side}_{joint}" for joint in ("hip", "knee", "ankle")))
            for side in FOOT_LINKS
        }
        legs = model.dof_mask(LEG_JOINT_NAMES)
        self._upper_body_weights = np.where(legs, 0.0, config.upper_body_weight_kg_m2)
        self._sole = SoleGeometry()
        self._edges = friction_pyramid_edges(config.friction_coefficient)
        self._held: np.ndarray | None = None
        self.last_solution: WholeBodySolution | None = None

    def reset(self) -> None:
        self._held = None

    def update(self, state: CharacterState, targets: ControlTargets) -> SlowTerms:
        model, config = self.model, self.whole_body
        linear, angular = free_body_link_jacobians(
            state.link_com_positions_in_world_m,
            state.dof_axes_in_world,
            state.dof_origins_in_world_m,
            model.link_ancestor_dofs,
        )
        mass_matrix = generalized_mass_matrix(
            state.link_com_positions_in_world_m,
            state.link_rotations_in_world,
            model.link_inertias_in_link_kg_m2,
            model.link_masses_kg,
            state.dof_axes_in_world,
            state.dof_origins_in_world_m,
            model.link_ancestor_dofs,
            link_jacobians=(linear, angular),
        )
        gravity = generalized_gravity_forces_n(linear, model.link_masses_kg, GRAVITY_IN_WORLD_M_PER_S2)
        dof_velocities = np.zeros(model.dof_count)
        for name, dofs in self._joint_dofs.items():
            dof_velocities[dofs] = state.joint_velocities_in_child_rad_per_s[name]
        velocities = np.concatenate(
            [
                state.link_com_velocities_in_world_m_per_s[0],
                state.root_angular_velocity_in_world_rad_per_s,
                dof_velocities,
            ]
        )
        contacts, feet, sole_corners = {}, {}, {}
        for side, link_name in FOOT_LINKS.items():
            link = model.link_index(link_name)
            height = state.link_frame_positions_in_world_m[link][2]
            if not (targets.stance.in_contact(Side(side)) and height < config.contact_height_m):
                continue
            corners, *_ = sole_points_in_world_m(
                self._sole,
                state.link_frame_positions_in_world_m[link],
                state.link_orientations_in_world_xyzw[link],
            )
            sole_corners[side] = corners
            com = state.link_com_positions_in_world_m[link]
            contacts[side] = (
                np.stack(
                    [point_jacobian_on_link(linear[link], angular[link], com, p) for p in corners]
                ),
                self._edges,
            )
            feet[side] = np.concatenate([linear[link], angular[link]])
        com_target = np.array(targets.com_position_in_world_m, dtype=float)
        com_velocity_target = np.array(targets.com_velocity_in_world_m_per_s, dtype=float)
        if contacts:
            polygon = convex_hull_2d(
                np.concatenate([sole_corners[side][:, :2] for side in contacts])
            )
            within = point_within_polygon_2d(com_target[:2], polygon, config.support_margin_m)
            if not np.array_equal(within, com_target[:2]):
                com_target[:2] = within
                com_velocity_target[:2] = 0.0
        com_jacobian = np.einsum("ikn,i->kn", linear, model.link_masses_kg) / model.link_masses_kg.sum()
        com_acceleration = config.com_kp_per_s2 * (
            com_target - state.com_position_in_world_m
        ) + config.com_kd_per_s * (com_velocity_target - state.com_velocity_in_world_m_per_s
        )
        root_acceleration = config.root_kp_per_s2 * orientation_error_in_world(
            targets.root_orientation_in_world_xyzw, state.root_orientation_in_world_xyzw
        ) - config.root_kd_per_s * np.asarray(state.root_angular_velocity_in_world_rad_per_s)
        errors = DesiredJointPose(targets.joint_positions, self._actuated, model.dof_count).errors(
            state.joint_positions
        )
        joint_weights = self._upper_body_weights.copy()
        for side, mask in self._leg_masks.items():
            joint_weights[mask] = (
                config.leg_weight_kg_m2 if side in contacts else config.swing_leg_weight_kg_m2
            )
        joint_acceleration = config.joint_kp_per_s2 * errors - config.joint_kd_per_s * dof_velocities
        solution = solve_whole_body(
            mass_matrix,
            gravity,
            velocities,
            contacts,
            feet,
            com_jacobian,
            com_acceleration,
            root_acceleration,
            joint_acceleration,
            joint_weights,
            config,
        )
        self.last_solution = solution
        self._held = solution.torques_nm
        terms = {name: np.zeros(model.dof_count) for name in SLOW_TERM_NAMES}
        terms["compensation"] = solution.torques_nm
        return SlowTerms(terms, ())

    def torques(self, joint_positions, time_s: float, root_motion=None) -> ControlOutput:
        if self._held is None:
            raise RuntimeError("WholeBodyController.torques before the first update")
        total = self._held
        torques = {name: total[dofs] for name, dofs in self._joint_dofs.items()}
        zero = np.zeros(self.model.dof_count)
        terms = {"pid": zero, **{name: zero for name in SLOW_TERM_NAMES}}
        terms["compensation"] = total
        return ControlOutput(torques, terms, total, ())
