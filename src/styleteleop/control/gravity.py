"""Gravity compensation by Jacobian transpose, paper eq 14-15."""

from __future__ import annotations

import numpy as np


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
    moments = np.cross(levers, forces[None, :, :])  # (dofs, links, 3)
    per_link = np.einsum("dj,dlj->dl", dof_axes_in_world, moments)
    return (per_link * link_ancestor_dofs.T).sum(axis=1)
