"""Gravity compensation by Jacobian transpose, paper eq 14-15."""

from __future__ import annotations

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
    com_position_in_world_m: np.ndarray,
    total_mass_kg: float,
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
    leg's own links below d) minus the moment of the whole weight at the body COM:
    -a_d . ((p_com - o_d) x (-m g)). This function returns that second part; DoFs off the
    mask get zero.
    """
    weight_up_n = -total_mass_kg * np.asarray(gravity_in_world_m_per_s2, dtype=float)
    return -jacobian_transpose_torques(
        com_position_in_world_m,
        weight_up_n,
        dof_axes_in_world,
        dof_origins_in_world_m,
        leg_dof_mask,
    )
