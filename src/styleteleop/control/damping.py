"""Derivative gains the explicit 600 Hz PID can carry (a deviation from Table 3, README).

An explicit damping term Kd on a DoF of effective inertia I, evaluated every dt, updates the
velocity as v <- (1 - Kd dt / I) v: it overshoots for Kd dt / I > 1 and diverges past 2.
Table 3's Kd read as continuous gains gives 1.7 on the hip twist, 2.3 on the ankle roll and
3.3 on the shoulder twist (the limbs' long axes, I ~ 0.001-0.02 kg m^2): those DoFs blow up
with the root fixed (scripts/tune_stand.py). Each DoF's Kd is therefore capped at
``max_damping_per_step * I_d / dt``, I_d the inertia of the DoF's child subtree about the
DoF axis at the current pose; every other DoF keeps Table 3's value. The cap ``c`` may
differ per DoF (``damping_caps_per_dof``): a joint kind's every DoF, or only its twist DoF.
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


def dof_subtree_inertias_kg_m2(
    link_com_positions_in_world_m: np.ndarray,
    link_rotations_in_world: np.ndarray,
    link_inertias_in_link_kg_m2: np.ndarray,
    link_masses_kg: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    link_ancestor_dofs: np.ndarray,
) -> np.ndarray:
    """I_d = sum over links i beyond DoF d of a_d^T I_i a_d + m_i |a_d x (x_i - o_d)|^2, (dofs,).

    The rigid-body inertia [kg m^2] that DoF d turns when the rest of the body holds still
    (parallel-axis theorem on each link of its child subtree), vectorised over DoFs and links.
    ``link_rotations_in_world`` (links, 3, 3) are the links' orientations as matrices.
    """
    rotations = link_rotations_in_world
    inertias_in_world = rotations @ link_inertias_in_link_kg_m2 @ rotations.transpose(0, 2, 1)
    about_axis = np.einsum("di,lij,dj->dl", dof_axes_in_world, inertias_in_world, dof_axes_in_world)
    levers = link_com_positions_in_world_m[None, :, :] - dof_origins_in_world_m[:, None, :]
    offsets = cross_3d(dof_axes_in_world[:, None, :], levers)
    point_masses = link_masses_kg[None, :] * np.einsum("dlj,dlj->dl", offsets, offsets)
    return ((about_axis + point_masses) * link_ancestor_dofs.T).sum(axis=1)


def character_dof_subtree_inertias_kg_m2(
    state: CharacterState, model: CharacterModel
) -> np.ndarray:
    """`dof_subtree_inertias_kg_m2` of the character in ``state`` (its links and DoF axes)."""
    return dof_subtree_inertias_kg_m2(
        state.link_com_positions_in_world_m,
        state.link_rotations_in_world,
        model.link_inertias_in_link_kg_m2,
        model.link_masses_kg,
        state.dof_axes_in_world,
        state.dof_origins_in_world_m,
        model.link_ancestor_dofs,
    )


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
