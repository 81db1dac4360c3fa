"""Discrete PID joint control, paper eq 13, per DoF, with integral anti-windup."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class PidGains:
    """Gains of eq 13 for one joint, applied to every DoF of it.

    Eq 13 is per control tick: the D term multiplies the error *difference* between two
    ticks (not a rate) and the I term the *sum* of errors (not an integral over time), so
    ``kd_nm_per_rad`` and ``ki_nm_per_rad`` are per tick, like ``kp_nm_per_rad``.
    """

    kp_nm_per_rad: float
    ki_nm_per_rad: float
    kd_nm_per_rad: float

    def __post_init__(self) -> None:
        for name in ("kp_nm_per_rad", "ki_nm_per_rad", "kd_nm_per_rad"):
            if getattr(self, name) < 0:
                raise ValueError(f"PidGains.{name} must be >= 0, got {getattr(self, name)}")


def spherical_joint_error_in_child(desired_xyzw: np.ndarray, actual_xyzw: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of q_f^-1 * q_d: the rotation from actual to desired, in the child frame.

    Equal to R_f^T rotvec(q_d * q_f^-1); the child frame is where PyBullet applies spherical
    joint torques.
    """
    return (Rotation.from_quat(actual_xyzw).inv() * Rotation.from_quat(desired_xyzw)).as_rotvec()


class JointPid:
    """Eq 13 over the DoF vector: tau = Kp e + Ki sum(e) + Kd (e - e_prev), e = q_d - q_f.

    Anti-windup: the error sum of each DoF is clamped so that |Ki * sum| never exceeds that
    DoF's torque limit.
    """

    def __init__(
        self, kp: np.ndarray, ki: np.ndarray, kd: np.ndarray, limits_nm: np.ndarray
    ) -> None:
        self.kp, self.ki, self.kd = (np.asarray(g, dtype=float) for g in (kp, ki, kd))
        self._sum_limit = np.where(
            self.ki > 0, np.asarray(limits_nm) / np.maximum(self.ki, 1e-12), 0.0
        )
        self._error_sum = np.zeros_like(self.kp)
        self._previous_error: np.ndarray | None = None

    def reset(self) -> None:
        self._error_sum[:] = 0.0
        self._previous_error = None

    def step(self, error: np.ndarray) -> np.ndarray:
        """One control tick: the PID torque (dofs,) [N m] for this tick's error [rad]."""
        error = np.asarray(error, dtype=float)
        self._error_sum = np.clip(self._error_sum + error, -self._sum_limit, self._sum_limit)
        difference = error - (error if self._previous_error is None else self._previous_error)
        self._previous_error = error.copy()
        return self.kp * error + self.ki * self._error_sum + self.kd * difference


def joint_errors(
    desired: Mapping[str, np.ndarray],
    actual: Mapping[str, np.ndarray],
    joints: tuple,
    dof_count: int,
) -> np.ndarray:
    """Eq 13's error q_d - q_f over the DoF vector; joints without a target have zero error."""
    error = np.zeros(dof_count)
    for spec in joints:
        if spec.name not in desired:
            continue
        dofs = slice(spec.dof_start, spec.dof_start + spec.dof_count)
        if spec.dof_count == 3:
            error[dofs] = spherical_joint_error_in_child(desired[spec.name], actual[spec.name])
        else:
            error[dofs] = np.asarray(desired[spec.name], dtype=float) - actual[spec.name]
    return error
