"""Gravity compensation by Jacobian transpose, paper eq 14-15."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from styleteleop.control.jacobian import cross_3d, jacobian_transpose_torques


def gravity_compensation_torques(
    link_com_positions_in_world_m: np.ndarray,
    link_masses_kg: np.ndarray,
    gravity_in_world_m_per_s2: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    link_ancestor_dofs: np.ndarray,
) -> np.ndarray:
    """tau_g = sum_i J_i^T f_i with f_i = -m_i g at link i's COM (eq 14-15), (dofs,) [N m].

    J_i is the Jacobian of link i's COM on the chain from the root link to link i
    (``link_ancestor_dofs[i]``). Vectorised over links and DoFs.
    """
    forces = -link_masses_kg[:, None] * gravity_in_world_m_per_s2[None, :]  # (links, 3)
    levers = link_com_positions_in_world_m[None, :, :] - dof_origins_in_world_m[:, None, :]
    moments = cross_3d(levers, forces[None, :, :])  # (dofs, links, 3)
    per_link = np.einsum("dj,dlj->dl", dof_axes_in_world, moments)
    return (per_link * link_ancestor_dofs.T).sum(axis=1)


def stance_leg_weight_support_torques(
    support_point_in_world_m: np.ndarray,
    supported_mass_kg: float,
    gravity_in_world_m_per_s2: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    leg_dof_mask: np.ndarray,
) -> np.ndarray:
    """The stance leg's share of eq 14-15 when the chain starts at the stance foot, (dofs,) [N m].

    Eq 14's Jacobians "from the root link to link i" hold each link up relative to the
    pelvis, but the pelvis is a floating base: the weight reaches the ground through the
    stance leg. With the chain of every link written from the stance foot (as in GENBICON,
    Coros et al. 2010, the paper's source for eq 14), a stance-leg DoF d carries the moment
    of every link on the pelvis side of it. Per DoF that is eq 14's root-chain torque (the
    leg's own links below d) minus the moment of the supported weight m g taken at the
    support point p: -a_d . ((p - o_d) x (-m g)). This function returns that second part;
    DoFs off the mask get zero. Single stance: p is the body COM and m the whole mass; in
    double stance see `double_stance_support_points_in_world_m`.
    """
    weight_up_n = -supported_mass_kg * np.asarray(gravity_in_world_m_per_s2, dtype=float)
    return -jacobian_transpose_torques(
        support_point_in_world_m,
        weight_up_n,
        dof_axes_in_world,
        dof_origins_in_world_m,
        leg_dof_mask,
    )


def double_stance_support_points_in_world_m(
    com_in_world_m: np.ndarray,
    ankles_in_world_m: Mapping[str, np.ndarray],
    weights: Mapping[str, float],
) -> dict[str, np.ndarray]:
    """Where each stance foot's share of the weight meets the ground, p_k [m, world].

    The ground pushes foot k up with w_k m g (w_k the lever-rule share, sum 1). Taken as the
    free body below a leg DoF d (its own links' weight is eq 14's root-chain part), the joint
    torque that balances that push is tau_d = -a_d . ((p_k - o_d) x w_k m g z): so the point
    p_k, not the COM, belongs in `stance_leg_weight_support_torques`. For the two pushes to
    hold the body without a net moment about its COM they must satisfy

        sum_k w_k (p_k - c) x m g z = 0   <=>   sum_k w_k p_k = c   (horizontally),

    while a foot's push sits at its ankle unless the ankle torque moves it: eq 20 gives
    ankle k w_k m g z x d_C with d_C = c - s, s = sum_k w_k a_k, which moves foot k's
    centre of pressure by d_C. Hence

        p_k = a_k + (c - s),  horizontal part; z of a_k (irrelevant for a vertical force),

    and sum_k w_k p_k = s + (c - s) = c. In single stance (w = 1) p equals the COM's
    horizontal position, the COM-point support; in double stance the lateral lever from
    hip to COM (~0.085 m, ~19 N m opposite on the two hips) that squeezed the legs
    is gone: the lever rule makes c - s perpendicular to the line between the ankles
    (unless the COM is beyond an ankle, where the share clamps to 1 and p is below c).
    """
    support = sum(weight * ankles_in_world_m[side] for side, weight in weights.items())
    residual = np.asarray(com_in_world_m, dtype=float) - support
    residual[2] = 0.0
    return {side: ankles_in_world_m[side] + residual for side in weights}
