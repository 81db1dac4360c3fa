"""COM and root virtual control (CR-VC), paper eq 16-17, realised by joint torques only."""

from __future__ import annotations

import numpy as np

from styleteleop.control.jacobian import jacobian_transpose_torques
from styleteleop.motion.stance import StanceState
from styleteleop.processing import quaternion


def com_virtual_force_n(
    kp_n_per_m: float,
    kd_n_s_per_m: float,
    com_position_error_m: np.ndarray,
    com_velocity_error_m_per_s: np.ndarray,
) -> np.ndarray:
    """f_r = Kp e_p + Kd e_v (eq 16, first line), world frame [N]."""
    return kp_n_per_m * com_position_error_m + kd_n_s_per_m * com_velocity_error_m_per_s


def orientation_error_in_world(desired_xyzw: np.ndarray, actual_xyzw: np.ndarray) -> np.ndarray:
    """Rotation vector [rad] of q_d * q_a^-1: the world-frame rotation from actual to desired.

    In Python-float quaternions, scipy's ``(Rotation(q_d) * Rotation(q_a).inv()).as_rotvec()``
    to the bit (`processing.quaternion`) without its per-call overhead (45 -> ~4 us)."""
    error = quaternion.compose(
        quaternion.normalized(quaternion.floats(desired_xyzw)),
        quaternion.inverse(quaternion.normalized(quaternion.floats(actual_xyzw))),
    )
    return np.array(quaternion.as_rotvec(error))


def root_virtual_torque_nm(
    kp_nm_per_rad: float,
    kd_nm_s_per_rad: float,
    orientation_error_rad: np.ndarray,
    angular_velocity_error_rad_per_s: np.ndarray,
) -> np.ndarray:
    """tau_r = Kp e_q + Kd e_w (eq 16, second line), world frame [N m].

    A gain is a scalar or (3,) per world axis (x, y, z), so yaw (about z) can differ from
    roll and pitch (`root_gains_per_world_axis`).
    """
    return (
        kp_nm_per_rad * orientation_error_rad + kd_nm_s_per_rad * angular_velocity_error_rad_per_s
    )


def root_gains_per_world_axis(roll_pitch_gain: float, yaw_gain: float) -> np.ndarray:
    """(3,) gains on the world x, y (roll, pitch) and z (yaw) axes of the root error.

    The paper uses one gain. Yaw is set apart because the feet resist a turn about the
    vertical only by friction (~10 N m per loaded foot), while roll and pitch are held by the
    ground's normal forces: 5000 N m/rad on a +-0.05 rad heading jitter asks 250 N m of
    yaw, and the stance feet spin.
    """
    return np.array([roll_pitch_gain, roll_pitch_gain, yaw_gain], dtype=np.float64)


def stance_leg_weights(
    stance: StanceState, com_in_world_m: np.ndarray, ankles_in_world_m: dict[str, np.ndarray]
) -> dict[str, float]:
    """Share of the virtual force/torque each stance leg carries.

    Single stance: all on the stance leg. Double stance (the paper is silent): the lever
    rule on the horizontal plane, the leg whose ankle is nearer the COM carries more,
    w_right = d_left / (d_left + d_right), clamped to [0, 1].
    """
    if stance is StanceState.RIGHT_STANCE:
        return {"right": 1.0, "left": 0.0}
    if stance is StanceState.LEFT_STANCE:
        return {"right": 0.0, "left": 1.0}
    right, left = ankles_in_world_m["right"][:2], ankles_in_world_m["left"][:2]
    foot_axis = left - right
    length2 = float(foot_axis @ foot_axis)
    # Project the COM on the line between the ankles: 0 at the right ankle, 1 at the left.
    along = 0.5 if length2 < 1e-12 else float((com_in_world_m[:2] - right) @ foot_axis / length2)
    left_share = min(max(along, 0.0), 1.0)  # np.clip's value without its array dispatch
    return {"right": 1.0 - left_share, "left": left_share}


def com_force_through_stance_leg(
    force_in_world_n: np.ndarray,
    com_in_world_m: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    leg_dof_mask: np.ndarray,
) -> np.ndarray:
    """tau = -J^T f_r on the stance leg (eq 17), (dofs,) [N m].

    J is the COM Jacobian on the leg chain written root -> foot (the DoF axes as in the
    state). With the foot fixed on the ground, turning a leg joint by +dq turns the body
    above it by -dq, so the COM moves by -J dq; by virtual work the torques that push the
    COM with f_r are -J^T f_r.
    """
    return -jacobian_transpose_torques(
        com_in_world_m, force_in_world_n, dof_axes_in_world, dof_origins_in_world_m, leg_dof_mask
    )


def root_torque_as_hip_torque_in_child(
    root_torque_in_world_nm: np.ndarray, thigh_orientation_in_world_xyzw: np.ndarray
) -> np.ndarray:
    """The stance-hip joint torque (thigh frame) that applies tau_r to the pelvis [N m].

    A joint torque acts +tau on its child (thigh) and -tau on its parent (pelvis): the hip
    torque is -tau_r, expressed in the thigh frame where PyBullet applies it.
    """
    return quaternion.apply_inverse(thigh_orientation_in_world_xyzw, -root_torque_in_world_nm)
