"""Analytic Jacobians of points on the character w.r.t. its joint DoFs (DESIGN.md).

PyBullet's calculateJacobian refuses spherical joints, so the Jacobian is built from the
link states: every DoF d is a rotation about a world axis ``a_d`` through a point ``o_d``
(spherical: the child frame's three axes, the columns of R_c; revolute: R_c * axis), and a
point x moved by DoF d has the linear Jacobian column ``a_d x (x - o_d)``. Spherical joint
velocities and torques in PyBullet are in the child frame, which is what these columns use.
"""

from __future__ import annotations

import numpy as np


def cross_3d(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (length 3), broadcast: np.cross's own formula and rounding
    (a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0) without its axis handling, which costs more
    than the product on the controller's small arrays."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def point_jacobian_in_world(
    point_in_world_m: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    dof_mask: np.ndarray,
) -> np.ndarray:
    """Linear Jacobian (3, dofs) [m/rad] of a point w.r.t. the DoFs selected by ``dof_mask``."""
    columns = cross_3d(dof_axes_in_world, point_in_world_m - dof_origins_in_world_m)
    return (columns * dof_mask[:, None]).T


def jacobian_transpose_torques(
    point_in_world_m: np.ndarray,
    force_in_world_n: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    dof_mask: np.ndarray,
) -> np.ndarray:
    """J^T F (dofs,) [N m]: the joint torques equivalent to force F at the point (eq 14).

    Per DoF, a_d . ((x - o_d) x F), the moment of F about the DoF's axis; zero off the mask.
    """
    lever = point_in_world_m - dof_origins_in_world_m
    return np.einsum("dj,dj->d", dof_axes_in_world, cross_3d(lever, force_in_world_n)) * dof_mask


def jacobian_transpose_torques_of_points(
    points_in_world_m: np.ndarray,
    forces_in_world_n: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    dof_mask: np.ndarray,
) -> np.ndarray:
    """`jacobian_transpose_torques` of several point forces at once, (points, dofs) [N m]:
    row k is J_k^T F_k for force ``forces_in_world_n[k]`` at ``points_in_world_m[k]``, with
    the same arithmetic (to the bit) and one product instead of one per point."""
    levers = points_in_world_m[:, None, :] - dof_origins_in_world_m[None, :, :]
    moments = cross_3d(levers, forces_in_world_n[:, None, :])
    return np.einsum("dj,pdj->pd", dof_axes_in_world, moments) * dof_mask
