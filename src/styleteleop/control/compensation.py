"""Model-based torque compensation for the CR-VC, paper §6.3: IPM (eq 20) and LIPM (eq 21-23),
and the LIPM's capture point (used by the walker's legs and the whole-body law)."""

from __future__ import annotations

import math

import numpy as np

from styleteleop.processing import quaternion

UP_IN_WORLD = np.array([0.0, 0.0, 1.0])


def ipm_ankle_torque_nm(
    total_mass_kg: float, gravity_m_per_s2: float, horizontal_offset_m: float
) -> float:
    """tau_am = m_C g cos(theta) L_C = m_C g d_C (eq 20) [N m]; d_C the COM's horizontal offset."""
    return total_mass_kg * gravity_m_per_s2 * horizontal_offset_m


def ipm_ankle_torque_in_world(
    total_mass_kg: float, gravity_m_per_s2: float, com_minus_ankle_in_world_m: np.ndarray
) -> np.ndarray:
    """Eq 20 as the ankle joint torque vector in world [N m]: m_C g (z x d_C).

    The torque the ankle puts on the foot so the body above holds its lean against the
    gravity moment r x (-m g z) about the ankle; its norm is eq 20's m_C g d_C.
    """
    horizontal = np.array([com_minus_ankle_in_world_m[0], com_minus_ankle_in_world_m[1], 0.0])
    return total_mass_kg * gravity_m_per_s2 * quaternion.cross(UP_IN_WORLD, horizontal)


def lipm_cop(
    com_horizontal_m: np.ndarray,
    com_acceleration_horizontal_m_per_s2: np.ndarray,
    com_height_m: float,
    gravity_m_per_s2: float,
) -> np.ndarray:
    """p_a = p_C - p_C'' / w^2, w^2 = g / h (eq 21): the LIPM's centre of pressure [m]."""
    return com_horizontal_m - com_acceleration_horizontal_m_per_s2 * com_height_m / gravity_m_per_s2


def lipm_sync_force_n(
    total_mass_kg: float,
    gravity_m_per_s2: float,
    human_com_minus_cop_m: np.ndarray,
    human_com_height_m: float,
    character_com_minus_cop_m: np.ndarray,
    character_com_height_m: float,
) -> np.ndarray:
    """f_crv = m_C g ((d_dH / h_H)(h_C / h_H) - d_dC / h_C) (eq 23), horizontal [N].

    The force that gives the character the operator's acceleration scaled by h_C / h_H
    (eq 22), so both LIPMs keep one rhythm despite their different natural frequencies.
    """
    human = np.asarray(human_com_minus_cop_m, dtype=float)[:2]
    character = np.asarray(character_com_minus_cop_m, dtype=float)[:2]
    ratio = character_com_height_m / human_com_height_m
    return (
        total_mass_kg
        * gravity_m_per_s2
        * (human / human_com_height_m * ratio - character / character_com_height_m)
    )


def lipm_ankle_torque_nm(sync_force_n: float, character_com_height_m: float) -> float:
    """tau_ca = f_crv h_C (eq 25) [N m]: the ankle torque the synchronising force amounts to."""
    return sync_force_n * character_com_height_m


def lipm_omega_per_s(com_height_m: float, gravity_m_per_s2: float) -> float:
    """The linear inverted pendulum's natural frequency sqrt(g / z) [1/s], z the COM height
    above the ground; a COM at or below the ground (a fallen character) is held 1 mm up."""
    return math.sqrt(gravity_m_per_s2 / max(float(com_height_m), 1e-3))


def capture_point_in_world_m(
    com_position_in_world_m: np.ndarray,
    com_velocity_in_world_m_per_s: np.ndarray,
    gravity_m_per_s2: float,
) -> np.ndarray:
    """The linear inverted pendulum's instantaneous capture point on the ground [m, world]:
    p + v / omega horizontally (`lipm_omega_per_s`)."""
    omega_per_s = lipm_omega_per_s(com_position_in_world_m[2], gravity_m_per_s2)
    point = np.asarray(com_position_in_world_m, dtype=np.float64).copy()
    point[:2] += np.asarray(com_velocity_in_world_m_per_s)[:2] / omega_per_s
    point[2] = 0.0
    return point
