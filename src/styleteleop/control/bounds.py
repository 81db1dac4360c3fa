"""Movement bounds of the CR-VC, paper §6.4, eq 24-28."""

from __future__ import annotations

import math

import numpy as np


def footplate_distance_m(foot_length_m: float, foot_width_m: float) -> float:
    """d_f = min(L_f, W_f) (eq 27), also eq 24's bound on the IPM tilt distance d_C [m]."""
    return min(foot_length_m, foot_width_m)


def foot_flip_torque_nm(
    total_mass_kg: float, gravity_m_per_s2: float, foot_length_m: float, foot_width_m: float
) -> float:
    """tau_flip = m_C g d_f (eq 27) [N m]: an ankle torque beyond it flips the footplate."""
    return total_mass_kg * gravity_m_per_s2 * footplate_distance_m(foot_length_m, foot_width_m)


def loaded_foot_roll_torque_nm(
    load_share: float,
    total_mass_kg: float,
    gravity_m_per_s2: float,
    foot_length_m: float,
    foot_width_m: float,
) -> float:
    """The ankle torque [N m] that tips a foot carrying ``load_share`` of the body's weight
    onto the edge of its sole: load_share m_C g d_f / 2, the ankle over the middle of the plate.

    Eq 27's m_C g d_f assumes the whole weight on the foot and a lever of the whole plate; a
    foot in double stance carries its share only, and from the ankle to the nearer edge is
    half the plate (deviation, opt-in: ``ControllerConfig.ankle_flip_bound = "load_share"``).
    """
    if not 0.0 <= load_share <= 1.0:
        raise ValueError(f"load_share must be in [0, 1], got {load_share}")
    return (
        0.5
        * load_share
        * foot_flip_torque_nm(total_mass_kg, gravity_m_per_s2, foot_length_m, foot_width_m)
    )


def lipm_walking_distance_bound_m(
    footplate_distance: float, character_com_height_m: float, human_com_height_m: float
) -> float:
    """d_dC < d_f / (h_C / h_H - 1) (eq 28) [m].

    Eq 28 assumes a character taller than the operator; for a smaller one h_C/h_H - 1 < 0
    and the same derivation (|tau_ca| < tau_flip) gives d_f / |h_C/h_H - 1|. Equal heights
    need no synchronising force, hence no bound (inf).
    """
    excess = abs(character_com_height_m / human_com_height_m - 1.0)
    return math.inf if excess < 1e-12 else footplate_distance / excess


def clamp_norm(vector: np.ndarray, limit: float) -> tuple[np.ndarray, bool]:
    """The (n,) vector scaled down to norm ``limit`` if longer, and whether it was."""
    vector = np.asarray(vector, dtype=float)
    # np.linalg.norm's own arithmetic for a 1-D vector, sqrt(v . v), without its overhead
    # (this runs on every stance ankle at 600 Hz).
    norm = math.sqrt(vector.dot(vector))
    if norm <= limit:
        return vector, False
    return vector * (limit / norm), True
