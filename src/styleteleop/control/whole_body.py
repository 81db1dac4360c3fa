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

import math
from dataclasses import dataclass

import numpy as np

from styleteleop.control.force_distribution import regularised_bounded_least_squares
from styleteleop.control.jacobian import cross_3d
from styleteleop.motion.interpolation import smoothstep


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


def support_polygon_2d(sole_corners_in_world_m: dict[str, np.ndarray]) -> np.ndarray:
    """(k, 2) the support polygon [m, world x, y] of the soles' corners (each (4, 3)):
    `convex_hull_2d` of their horizontal positions."""
    return convex_hull_2d(np.concatenate([c[:, :2] for c in sole_corners_in_world_m.values()]))


def distance_outside_polygon_2d(point: np.ndarray, polygon: np.ndarray) -> float:
    """How far [m] a point lies outside the convex, counter-clockwise polygon (k, 2): the
    largest of its distances beyond the edges' lines (<= 0 inside: minus the distance to the
    nearest edge)."""
    following = np.roll(polygon, -1, axis=0)
    edges = following - polygon
    normals_out = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
    normals_out /= np.linalg.norm(normals_out, axis=1, keepdims=True)
    offsets = np.asarray(point, dtype=float)[:2] - polygon
    return float(np.max(np.einsum("kj,kj->k", offsets, normals_out)))


def point_within_polygon_2d(point: np.ndarray, polygon: np.ndarray, margin_m: float) -> np.ndarray:
    """The point [m] if it lies at least ``margin_m`` inside the convex, counter-clockwise
    polygon (k, 2); else the nearest point of the polygon moved ``margin_m`` towards its
    vertices' mean (or that mean, if nearer)."""
    point = np.asarray(point, dtype=float)
    if distance_outside_polygon_2d(point, polygon) <= -margin_m:
        return point
    edges = np.roll(polygon, -1, axis=0) - polygon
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
    kg m^2 (root, joints), so that a row's cost is about a force's or a torque's.

    ``com_weight_kg`` 5, not the body's 45 kg: with the walker's legs (clip:walk 20 s, 1.75 m,
    seed 0) 45 falls at 1.06 s, 5 and 0 stand (the step, not the COM row, balances a walk);
    In a double stance that has lasted ``standing_after_s`` the COM row's weight ramps to
    ``standing_com_weight_kg`` over ``standing_ramp_s``: standing (clip:stand 20 s, 3 heights)
    5 kg kept 2 of 3 up and 20 kg 3 of 3, but 20 kg in every double stance fell the walk's grid
    at 4.0 s (9 of 9 up with 5). ``root_weight_kg_m2`` 5 (2 at first): the walk grid 9 of 9 up
    20 s against 7 of 9 (10 also 9 of 9, 1 fell the two 1.55 m runs at 4.0 and 6.9 s). The
    rest are first choices (session 12). ``lipm_sync`` (with ``ControllerConfig.
    use_compensation``): in single stance eq 23's synchronising force over the body's mass is
    added to the COM row's target acceleration, as the paper adds it to the COM force.
    ``hip_strategy_root_weight_kg_m2`` (0: off) and ``hip_strategy_margin_m``: the root row's
    weight in a double stance whose capture point nears the support polygon's edge
    (`hip_strategy_root_weight_kg_m2`, the function; session 15).
    ``single_stance_lateral_com_kp_scale``: in single stance the COM row's position gain
    across the root's heading is ``com_kp_per_s2`` times this (`com_row_acceleration_m_per_s2`;
    1: as along it; 0: the sideways velocity damped only). A foot-placing walker carries the
    COM sideways by its steps, as the pendulum it plans with; the pull over the stance sole
    stops that sway inside the foot (session 17). ``walking_release_from_m_per_s`` and
    ``walking_release_full_m_per_s`` (0: off) with ``walking_release_time_constant_s``: in single
    stance the row along the heading goes over from that pull to a damping towards the COM
    velocity target (not zeroed by the support polygon) as the target's speed, low-passed,
    rises between the two (`walking_release_weight`): a walker whose COM is held over each
    stance foot cannot let its capture point run ahead, and its steps shrink as it is asked
    to go faster (session 17). ``walking_release_after_steps`` (0: always): that speed counts
    only once the operator's last this many single stances were a steady walk's
    (`ControlTargets.steady_operator_steps`), else 0 goes into the low-pass (session 18)."""

    joint_kp_per_s2: float = 400.0
    joint_kd_per_s: float = 40.0
    root_kp_per_s2: float = 400.0
    root_kd_per_s: float = 40.0
    com_kp_per_s2: float = 60.0
    com_kd_per_s: float = 15.0
    foot_kd_per_s: float = 20.0
    dynamics_weight: float = 10.0
    foot_weight_kg: float = 100.0
    com_weight_kg: float = 5.0
    standing_com_weight_kg: float = 20.0
    standing_after_s: float = 0.3
    standing_ramp_s: float = 0.5
    root_weight_kg_m2: float = 5.0
    hip_strategy_root_weight_kg_m2: float = 0.0
    hip_strategy_margin_m: float = 0.02
    stance_leg_weight_kg_m2: float = 0.2
    swing_leg_weight_kg_m2: float = 2.0
    upper_body_weight_kg_m2: float = 0.5
    friction_coefficient: float = 0.6
    support_margin_m: float = 0.02
    contact_height_m: float = 0.07
    lipm_sync: bool = False
    single_stance_lateral_com_kp_scale: float = 1.0
    walking_release_from_m_per_s: float = 0.0
    walking_release_full_m_per_s: float = 0.0
    walking_release_time_constant_s: float = 1.0
    walking_release_after_steps: int = 0
    force_regularisation: float = 1e-3
    acceleration_regularisation: float = 1e-3

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"WholeBodyConfig.{name} must be a finite number >= 0, got {value!r}"
                )
        if self.walking_release_full_m_per_s > 0 and not (
            self.walking_release_from_m_per_s < self.walking_release_full_m_per_s
        ):
            raise ValueError(
                "WholeBodyConfig needs walking_release_from_m_per_s < walking_release_full_m_per_s"
                f", got {self.walking_release_from_m_per_s}, {self.walking_release_full_m_per_s}"
            )


@dataclass(frozen=True)
class WholeBodySolution:
    """One tick's solve: joint torques over the DoFs [N m, child frames], the accelerations
    (6 + dofs,), the ground forces per stance side (corners, 3) [N, world]."""

    torques_nm: np.ndarray
    accelerations: np.ndarray
    ground_forces_n: dict[str, np.ndarray]


def com_row_acceleration_m_per_s2(
    kp_per_s2: float,
    kd_per_s: float,
    position_error_m: np.ndarray,
    velocity_error_m_per_s: np.ndarray,
    lateral_axis: np.ndarray | None = None,
    lateral_kp_scale: float = 1.0,
    forward_axis: np.ndarray | None = None,
    forward_release: float = 0.0,
    free_velocity_error_m_per_s: np.ndarray | None = None,
) -> np.ndarray:
    """The COM row's PD acceleration [m/s^2, world]: kp e + kd e', the position term's
    component along ``lateral_axis`` (a horizontal unit vector; None: none) scaled by
    ``lateral_kp_scale``; along ``forward_axis`` (None: none) the result goes
    ``forward_release`` of the way to kd times ``free_velocity_error_m_per_s`` (a damping
    alone)."""
    position_term = kp_per_s2 * np.asarray(position_error_m, dtype=float)
    if lateral_axis is not None:
        axis = np.asarray(lateral_axis, dtype=float)
        position_term -= (1.0 - lateral_kp_scale) * float(position_term @ axis) * axis
    acceleration = position_term + kd_per_s * np.asarray(velocity_error_m_per_s, dtype=float)
    if forward_axis is not None and forward_release > 0:
        axis = np.asarray(forward_axis, dtype=float)
        damping = kd_per_s * float(np.asarray(free_velocity_error_m_per_s, dtype=float) @ axis)
        acceleration += forward_release * (damping - float(acceleration @ axis)) * axis
    return acceleration


def walking_release_weight(config: WholeBodyConfig, speed_m_per_s: float) -> float:
    """How far the single-stance row along the heading is released (0 held, 1 free): a
    smoothstep of the low-passed COM velocity target's speed from
    ``walking_release_from_m_per_s`` to ``walking_release_full_m_per_s``; 0 when off."""
    full = config.walking_release_full_m_per_s
    if full == 0:
        return 0.0
    low = config.walking_release_from_m_per_s
    return smoothstep((speed_m_per_s - low) / (full - low))


def standing_com_weight_kg(config: WholeBodyConfig, double_stance_s: float | None) -> float:
    """The COM row's weight [kg] after ``double_stance_s`` of double stance (None: not in
    one): ``com_weight_kg``, ramped linearly to ``standing_com_weight_kg`` from
    ``standing_after_s`` over ``standing_ramp_s``."""
    if double_stance_s is None:
        return config.com_weight_kg
    ramp = config.standing_ramp_s
    progress = (
        min(max((double_stance_s - config.standing_after_s) / ramp, 0.0), 1.0)
        if ramp > 0
        else float(double_stance_s >= config.standing_after_s)
    )
    return config.com_weight_kg + progress * (config.standing_com_weight_kg - config.com_weight_kg)


def hip_strategy_root_weight_kg_m2(
    config: WholeBodyConfig, capture_point_beyond_support_m: float | None
) -> float:
    """The root row's weight [kg m^2] for a double stance whose capture point lies this far
    [m] outside the soles' support polygon (`distance_outside_polygon_2d`; None: not in a
    double stance): ``root_weight_kg_m2``, going linearly to ``hip_strategy_root_weight_kg_m2``
    over the last ``hip_strategy_margin_m`` before the edge and staying there beyond it (0:
    off). Near the edge the centre of pressure has no room left to push the COM back (the
    LIPM's g / z times the distance from the edge); a looser root row lets the solve tilt the
    trunk and take the arms' reaction instead, the hip strategy of standing balance."""
    if config.hip_strategy_root_weight_kg_m2 == 0 or capture_point_beyond_support_m is None:
        return config.root_weight_kg_m2
    margin = config.hip_strategy_margin_m
    progress = (
        min(max((capture_point_beyond_support_m + margin) / margin, 0.0), 1.0)
        if margin > 0
        else float(capture_point_beyond_support_m >= 0)
    )
    return config.root_weight_kg_m2 + progress * (
        config.hip_strategy_root_weight_kg_m2 - config.root_weight_kg_m2
    )


def solve_whole_body(
    mass_matrix: np.ndarray,
    gravity_forces_n: np.ndarray,
    velocities: np.ndarray,
    contact_jacobians: dict[str, np.ndarray],
    foot_jacobians: dict[str, np.ndarray],
    com_jacobian: np.ndarray,
    com_acceleration_m_per_s2: np.ndarray,
    root_angular_acceleration_rad_per_s2: np.ndarray,
    joint_accelerations_rad_per_s2: np.ndarray,
    joint_weights: np.ndarray,
    com_weight_kg: float,
    root_weight_kg_m2: float,
    config: WholeBodyConfig,
) -> WholeBodySolution:
    """The weighted bounded least squares of the module's docstring.

    ``contact_jacobians[side]`` (4, 3, n): the corner Jacobians of each stance sole; ``foot_jacobians[side]`` (6, n) the foot's linear (at its COM) and angular
    Jacobian; ``com_jacobian`` (3, n). Velocities (n,) in the same coordinates."""
    size = mass_matrix.shape[0]
    sides = list(contact_jacobians)
    edges = friction_pyramid_edges(config.friction_coefficient)
    # per side (n, 4 corners x 4 edges): J^T B, the generalized force of each edge's unit
    columns = [
        np.concatenate([corner.T @ edges for corner in contact_jacobians[side]], axis=1)
        for side in sides
    ]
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
    for jacobian in foot_jacobians.values():
        add(config.foot_weight_kg, jacobian, None, -config.foot_kd_per_s * (jacobian @ velocities))
    add(com_weight_kg, com_jacobian, None, com_acceleration_m_per_s2)
    selector = np.zeros((3, size))
    selector[:, 3:6] = np.eye(3)
    add(root_weight_kg_m2, selector, None, root_angular_acceleration_rad_per_s2)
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
        ground[side] = weights[offset : offset + 16].reshape(4, 4) @ edges.T
        offset += 16
    return WholeBodySolution(generalized[6:], accelerations, ground)
