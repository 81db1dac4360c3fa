"""Derivative gains the explicit 600 Hz PID can carry (a deviation from Table 3, README).

An explicit damping term Kd on a DoF of effective inertia I, evaluated every dt, updates the
velocity as v <- (1 - Kd dt / I) v: it overshoots for Kd dt / I > 1 and diverges past 2.
Standing, Table 3's Kd read as continuous gains gives 3.2 on the hip twist, 2.9 on the ankle
roll, 3.4 on the shoulder twist and 2.2 on the chest twist (on the I below; 1.7/2.3/3.3/0.2 on
the child subtree's). Each DoF's Kd is therefore capped at ``max_damping_per_step * I_d / dt``;
a DoF under its cap keeps Table 3's value (standing, the default cap binds on the twists, the
ankles, the knees, 20 -> 14.2, and the hips' third axis, 20 -> 15.4). The cap ``c`` may differ
per DoF (``damping_caps_per_dof``): a joint kind's every DoF, or only its twist DoF.

I_d is the DoF's inertia in the free-floating body, 1 / (M^-1)_dd with M the generalized mass
matrix (`generalized_mass_matrix`): what DoF d turns when every other DoF and the root
are free. The inertia of the DoF's child subtree with the rest of the body held still (M_dd,
the cap until session 9) is too large where the parent is light: the pelvis (6 kg,
0.019 kg m^2) sits between the chest's and both hips' twist dampers, and with bent knees the
hips' subtree inertias allowed Kd = 20 on both twists. The 600 Hz PD map of the free body
then had an eigenvalue below -1 (measured: -1.19 at 0.52 s of clip:punch), and the pelvis
yaw mode chattered at 300 Hz with hip-twist D terms of +-250 N m (docs/walk-investigation.md,
"Session 9").
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from styleteleop.control.jacobian import cross_3d
from styleteleop.sim.character import CharacterModel, CharacterState

# A spherical joint's twist DoF: child-frame axis 1, the URDF's Y (authored Y up), which is a
# limb's long axis, the spine's for the chest and the foot's vertical for an ankle.
TWIST_AXIS_IN_CHILD = 1
TWIST_SUFFIX = ".twist"


def free_body_link_jacobians(
    link_com_positions_in_world_m: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    link_ancestor_dofs: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(linear, angular) Jacobians (links, 3, 6 + dofs) of the links' COMs and spins in the
    free-floating body's coordinates: v_i = J_v,i qdot and w_i = J_w,i qdot.

    qdot is the root's linear velocity at link 0's COM x_0 and its angular velocity (both in
    world), then the DoF rates: v_i = v_0 + w_0 x (x_i - x_0) + sum_d qdot_d a_d x (x_i - o_d)
    and w_i = w_0 + sum_d qdot_d a_d over the DoFs d on link i's chain."""
    if link_ancestor_dofs[0].any():
        raise ValueError("link 0 must be the root link, on no DoF")
    links, dofs = link_ancestor_dofs.shape
    size = 6 + dofs
    levers_from_root = link_com_positions_in_world_m - link_com_positions_in_world_m[0]
    linear_jacobians = np.zeros((links, 3, size))
    linear_jacobians[:, :, :3] = np.eye(3)
    # w_0 x r = -r x w_0: the skew matrix of -r, column k being e_k x r.
    linear_jacobians[:, :, 3:6] = cross_3d(
        np.eye(3)[None, :, :], levers_from_root[:, None, :]
    ).transpose(0, 2, 1)
    levers = link_com_positions_in_world_m[:, None, :] - dof_origins_in_world_m[None, :, :]
    dof_columns = cross_3d(dof_axes_in_world[None, :, :], levers) * link_ancestor_dofs[:, :, None]
    linear_jacobians[:, :, 6:] = dof_columns.transpose(0, 2, 1)
    angular_jacobians = np.zeros((links, 3, size))
    angular_jacobians[:, :, 3:6] = np.eye(3)
    angular_jacobians[:, :, 6:] = (
        dof_axes_in_world[None, :, :] * link_ancestor_dofs[:, :, None]
    ).transpose(0, 2, 1)
    return linear_jacobians, angular_jacobians


def generalized_mass_matrix(
    link_com_positions_in_world_m: np.ndarray,
    link_rotations_in_world: np.ndarray,
    link_inertias_in_link_kg_m2: np.ndarray,
    link_masses_kg: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    link_ancestor_dofs: np.ndarray,
    link_jacobians: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """M (6 + dofs, 6 + dofs) of the free-floating body, in kg (root translation), kg m
    (couplings) and kg m^2 (rotations): the kinetic energy is 1/2 qdot^T M qdot = sum over
    links of 1/2 m_i v_i^2 + 1/2 w_i^T I_i w_i, with the coordinates of
    `free_body_link_jacobians` (``link_jacobians``, when the caller has them already). The
    joint block's diagonal M_dd is DoF d's child-subtree inertia about its axis
    (parallel-axis theorem). ``link_rotations_in_world`` (links, 3, 3) are the links'
    orientations as matrices.
    """
    linear_jacobians, angular_jacobians = link_jacobians or free_body_link_jacobians(
        link_com_positions_in_world_m, dof_axes_in_world, dof_origins_in_world_m, link_ancestor_dofs
    )
    size = linear_jacobians.shape[2]
    rotations = link_rotations_in_world
    inertias_in_world = rotations @ link_inertias_in_link_kg_m2 @ rotations.transpose(0, 2, 1)
    # sum_i m_i J_v,i^T J_v,i + J_w,i^T I_i J_w,i as two stacked products: with einsums over
    # the links the function took 306 us, now 69 (docs/speed-history.md).
    momenta_linear = linear_jacobians * link_masses_kg[:, None, None]
    momenta_angular = inertias_in_world @ angular_jacobians
    return linear_jacobians.reshape(-1, size).T @ momenta_linear.reshape(
        -1, size
    ) + angular_jacobians.reshape(-1, size).T @ momenta_angular.reshape(-1, size)


def free_body_dof_inertias_kg_m2(mass_matrix: np.ndarray) -> np.ndarray:
    """I_d = 1 / (M^-1)_dd over the DoFs (dofs,) [kg m^2]: the inertia a torque on DoF d alone
    turns when the root and every other DoF are free, at most M_dd. Kd dt / I_d < 2 keeps DoF d
    stable alone; DoFs on one light link add up (the cap's c leaves room for that, measured in
    tests/control/test_damping.py)."""
    return 1.0 / np.linalg.inv(mass_matrix).diagonal()[6:]


def character_link_jacobians(
    state: CharacterState, model: CharacterModel
) -> tuple[np.ndarray, np.ndarray]:
    """`free_body_link_jacobians` of the character in ``state``."""
    return free_body_link_jacobians(
        state.link_com_positions_in_world_m,
        state.dof_axes_in_world,
        state.dof_origins_in_world_m,
        model.link_ancestor_dofs,
    )


def character_generalized_mass_matrix(
    state: CharacterState,
    model: CharacterModel,
    link_jacobians: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """`generalized_mass_matrix` of the character in ``state`` (its links and DoF axes;
    ``link_jacobians`` its `character_link_jacobians`, when the caller has them)."""
    return generalized_mass_matrix(
        state.link_com_positions_in_world_m,
        state.link_rotations_in_world,
        model.link_inertias_in_link_kg_m2,
        model.link_masses_kg,
        state.dof_axes_in_world,
        state.dof_origins_in_world_m,
        model.link_ancestor_dofs,
        link_jacobians=link_jacobians,
    )


def character_free_body_dof_inertias_kg_m2(
    state: CharacterState, model: CharacterModel
) -> np.ndarray:
    """`free_body_dof_inertias_kg_m2` of the character in ``state``."""
    return free_body_dof_inertias_kg_m2(character_generalized_mass_matrix(state, model))


def capped_derivative_gains(
    kd_nm_s_per_rad: np.ndarray,
    dof_inertias_kg_m2: np.ndarray,
    timestep_s: float,
    max_damping_per_step: float | np.ndarray,
) -> np.ndarray:
    """min(Kd, c I / dt) per DoF [N m s/rad]: explicit damping kept at Kd dt / I <= c (c one
    value or one per DoF)."""
    return np.minimum(kd_nm_s_per_rad, max_damping_per_step * dof_inertias_kg_m2 / timestep_s)


def damping_caps_per_dof(
    joints: Sequence,
    kind_of: Callable[[str], str],
    default_cap: float,
    overrides: Mapping[str, float],
) -> np.ndarray:
    """The cap c of every DoF (dofs,): ``default_cap`` except where ``overrides`` names it.

    An override key is a joint kind ("ankle": every DoF of both ankles) or a kind's twist
    ("hip.twist": axis ``TWIST_AXIS_IN_CHILD`` of both hips; spherical joints only). A twist
    override wins over its kind's. ``joints`` are the actuated JointSpecs (``dof_start``,
    ``dof_count``, ``name``) covering DoFs 0..dof_count-1; ``kind_of`` maps a joint name to
    its kind.
    """
    caps = np.full(sum(joint.dof_count for joint in joints), float(default_cap))
    for joint in joints:
        kind = kind_of(joint.name)
        dofs = slice(joint.dof_start, joint.dof_start + joint.dof_count)
        if kind in overrides:
            caps[dofs] = overrides[kind]
        if kind + TWIST_SUFFIX in overrides:
            if joint.dof_count != 3:
                raise ValueError(f"{kind}{TWIST_SUFFIX}: {joint.name} is not a spherical joint")
            caps[joint.dof_start + TWIST_AXIS_IN_CHILD] = overrides[kind + TWIST_SUFFIX]
    return caps
