"""PID joint control, paper eq 13, per DoF, with integral anti-windup.

Gain units (a deviation, see ``PidGains``): Table 3's gains are read as continuous-time gains,
tau = Kp e + Ki int(e) dt + Kd de/dt, discretised at the PID's own rate with step ``dt``, so
eq 13's per-step error sum and error difference are weighted by ``Ki dt`` and ``Kd / dt``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.processing import quaternion


@dataclass(frozen=True)
class PidGains:
    """Continuous-time gains of eq 13 for one joint, applied to every DoF of it.

    ``kp_nm_per_rad`` multiplies the error, ``ki_nm_per_rad_s`` its time integral and
    ``kd_nm_s_per_rad`` its rate. Read per step (eq 13 taken literally at 133 Hz), Table 3's
    Kd = 2 on a foot of 0.003 kg m^2 is an effective damping of 266 N m s/rad: far past the
    explicit-damping limit (the character falls in 0.4-0.7 s); read as continuous gains at
    600 Hz it is Kd dt / I ~ 1, and the character stands (scripts/tune_stand.py).
    """

    kp_nm_per_rad: float
    ki_nm_per_rad_s: float
    kd_nm_s_per_rad: float

    def __post_init__(self) -> None:
        for name in ("kp_nm_per_rad", "ki_nm_per_rad_s", "kd_nm_s_per_rad"):
            if getattr(self, name) < 0:
                raise ValueError(f"PidGains.{name} must be >= 0, got {getattr(self, name)}")


def spherical_joint_errors_in_child(
    desired_xyzw: np.ndarray, actual_xyzw: np.ndarray
) -> np.ndarray:
    """Rotation vectors [rad] of q_f^-1 * q_d, (n, 3): actual to desired, in each child frame.

    Equal to R_f^T rotvec(q_d * q_f^-1); the child frame is where PyBullet applies spherical
    joint torques. The scipy reference of `DesiredJointPose.errors`, which the PID uses.
    """
    return (Rotation.from_quat(actual_xyzw).inv() * Rotation.from_quat(desired_xyzw)).as_rotvec()


class JointPid:
    """Eq 13 over the DoF vector at step ``timestep_s``, e = q_d - q_f:

    tau = Kp e + Ki dt sum(e) + (Kd / dt)(e - e_prev).

    Anti-windup: the error sum of each DoF is clamped so that |Ki dt sum| never exceeds that
    DoF's torque limit. The first step has no previous error: its difference term is zero.
    """

    def __init__(
        self,
        kp: np.ndarray,
        ki: np.ndarray,
        kd: np.ndarray,
        limits_nm: np.ndarray,
        timestep_s: float,
    ) -> None:
        if not timestep_s > 0:
            raise ValueError(f"JointPid timestep_s must be > 0, got {timestep_s}")
        self.timestep_s = float(timestep_s)
        self.kp = np.asarray(kp, dtype=float)
        self.ki_per_step = np.asarray(ki, dtype=float) * self.timestep_s
        self.kd_per_step = np.asarray(kd, dtype=float) / self.timestep_s
        self._sum_limit = np.where(
            self.ki_per_step > 0,
            np.asarray(limits_nm, dtype=float) / np.maximum(self.ki_per_step, 1e-12),
            0.0,
        )
        self._negative_sum_limit = -self._sum_limit
        self._error_sum = np.zeros_like(self.kp)
        self._previous_error: np.ndarray | None = None

    def set_derivative_gains(self, kd: np.ndarray) -> None:
        """New continuous derivative gains [N m s/rad] from the next step on."""
        self.kd_per_step = np.asarray(kd, dtype=float) / self.timestep_s

    def reset(self) -> None:
        self._error_sum[:] = 0.0
        self._previous_error = None

    def clear_error_sums(self, mask: np.ndarray) -> None:
        """Zero the error sums of the DoFs where ``mask`` (dofs,) is True."""
        self._error_sum[mask] = 0.0

    def rebase_previous_error(self, previous_error: np.ndarray) -> None:
        """Replace the previous step's error by ``previous_error`` [rad] (the previous step's
        joint positions measured against a new desired pose), so the next difference term
        sees only the joints' motion and not the step of the desired pose (no derivative
        kick). No effect before the first step."""
        if self._previous_error is not None:
            self._previous_error = np.asarray(previous_error, dtype=float).copy()

    def step(self, error: np.ndarray) -> np.ndarray:
        """One PID step: the torque (dofs,) [N m] for this step's error [rad]."""
        error = np.asarray(error, dtype=float)
        # np.clip's own arithmetic (max, then min) without its Python-level dispatch.
        self._error_sum = np.minimum(
            np.maximum(self._error_sum + error, self._negative_sum_limit), self._sum_limit
        )
        previous = error if self._previous_error is None else self._previous_error
        self._previous_error = error.copy()
        return (
            self.kp * error
            + self.ki_per_step * self._error_sum
            + self.kd_per_step * (error - previous)
        )


class DesiredJointPose:
    """Eq 13's q_d laid out once per control tick, so each PID step only reads q_f.

    The spherical targets are normalised once here (as `Rotation.from_quat` does); each
    PID step then composes them with the actual pose in Python floats
    (`processing.quaternion`, scipy's arithmetic to the bit: the same errors as
    `spherical_joint_errors_in_child` without scipy's ~35 us of per-call overhead at 600 Hz).
    Joints without a target have zero error.
    """

    def __init__(self, desired: Mapping[str, np.ndarray], joints: tuple, dof_count: int) -> None:
        spherical = [spec for spec in joints if spec.dof_count == 3 and spec.name in desired]
        revolute = [spec for spec in joints if spec.dof_count == 1 and spec.name in desired]
        self.dof_count = dof_count
        self._spherical = [
            (
                spec.name,
                spec.dof_start,
                quaternion.normalized(quaternion.floats(desired[spec.name])),
            )
            for spec in spherical
        ]
        self._revolute = [
            (spec.name, spec.dof_start, float(np.asarray(desired[spec.name]).ravel()[0]))
            for spec in revolute
        ]

    def errors(self, actual: Mapping[str, np.ndarray | tuple[float, ...]]) -> np.ndarray:
        """q_d - q_f over the DoF vector [rad]: spherical joints as child-frame rotation
        vectors (``spherical_joint_errors_in_child``), revolute joints as angle differences."""
        error = [0.0] * self.dof_count
        as_rotvec = quaternion.as_rotvec
        for name, start, (qx, qy, qz, qw) in self._spherical:
            # quaternion.compose(quaternion.inverse(quaternion.normalized(q_f)), q_d) written
            # out: the same operations in the same order (the same bits), without three
            # calls and their tuples per joint at 600 Hz.
            ax, ay, az, aw = _as_floats(actual[name])
            norm = math.sqrt(ax * ax + ay * ay + az * az + aw * aw)
            px, py, pz, pw = -(ax / norm), -(ay / norm), -(az / norm), aw / norm
            x = pw * qx + qw * px + (py * qz - pz * qy)
            y = pw * qy + qw * py + (pz * qx - px * qz)
            z = pw * qz + qw * pz + (px * qy - py * qx)
            w = pw * qw - px * qx - py * qy - pz * qz
            norm = math.sqrt(x * x + y * y + z * z + w * w)
            error[start : start + 3] = as_rotvec((x / norm, y / norm, z / norm, w / norm))
        for name, start, desired_rad in self._revolute:
            error[start] = desired_rad - _as_floats(actual[name])[0]
        return np.array(error)


def _as_floats(value: np.ndarray | tuple[float, ...]) -> tuple[float, ...]:
    """A joint position as Python floats: `Character.read_joint_positions`' tuples as they
    are, arrays (CharacterState's) converted."""
    return value if type(value) is tuple else quaternion.floats(value)


def joint_errors(
    desired: Mapping[str, np.ndarray],
    actual: Mapping[str, np.ndarray],
    joints: tuple,
    dof_count: int,
) -> np.ndarray:
    """Eq 13's error q_d - q_f over the DoF vector; joints without a target have zero error."""
    return DesiredJointPose(desired, joints, dof_count).errors(actual)
