"""Eq 13, 20, 23, 28 against hand-computed numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from styleteleop.control.bounds import (
    foot_flip_torque_nm,
    lipm_walking_distance_bound_m,
    loaded_foot_roll_torque_nm,
)
from styleteleop.control.compensation import (
    ipm_ankle_torque_in_world,
    ipm_ankle_torque_nm,
    lipm_sync_force_n,
)
from styleteleop.control.crvc import stance_leg_weights
from styleteleop.control.pid import JointPid
from styleteleop.motion.stance import StanceState


def test_eq20_ipm_ankle_torque():
    # 45 kg * 9.8 m/s^2 * 0.05 m = 22.05 N m
    assert ipm_ankle_torque_nm(45.0, 9.8, 0.05) == pytest.approx(22.05)
    # COM 5 cm ahead (+X) of the ankle: the ankle must pitch the foot toes-down, about +Y.
    np.testing.assert_allclose(
        ipm_ankle_torque_in_world(45.0, 9.8, np.array([0.05, 0.0, 0.9])), [0.0, 22.05, 0.0]
    )


def test_eq23_lipm_sync_force():
    # m g ((dH/hH)(hC/hH) - dC/hC) = 45*9.8*((0.1/1.0)*(0.8/1.0) - 0.06/0.8) = 441*(0.08 - 0.075) = 2.205 N
    force = lipm_sync_force_n(45.0, 9.8, np.array([0.1, 0.0]), 1.0, np.array([0.06, 0.0]), 0.8)
    np.testing.assert_allclose(force, [2.205, 0.0], atol=1e-12)
    # Dynamically similar operator and character: no force.
    np.testing.assert_allclose(
        lipm_sync_force_n(45.0, 9.8, np.array([0.1, 0.2]), 1.0, np.array([0.1, 0.2]), 1.0), 0.0
    )


def test_eq28_walking_distance_bound_and_eq27_flip_torque():
    # d_f / (hC/hH - 1) = 0.09 / (1.2 - 1) = 0.45 m; a smaller character uses |.|: 0.09/0.2
    assert lipm_walking_distance_bound_m(0.09, 1.2, 1.0) == pytest.approx(0.45)
    assert lipm_walking_distance_bound_m(0.09, 0.8, 1.0) == pytest.approx(0.45)
    assert math.isinf(lipm_walking_distance_bound_m(0.09, 1.0, 1.0))
    # m g min(L, W) = 45 * 9.8 * 0.09 = 39.69 N m
    assert foot_flip_torque_nm(45.0, 9.8, 0.177, 0.09) == pytest.approx(39.69)


def test_a_foot_tips_under_its_share_of_the_weight_at_half_the_plate():
    # 0.5 * share * m g min(L, W): half the weight on a 0.09 m wide foot, 0.045 m lever:
    # 0.5 * 0.5 * 45 * 9.8 * 0.09 = 9.9225 N m; the whole weight gives half of eq 27.
    assert loaded_foot_roll_torque_nm(0.5, 45.0, 9.8, 0.177, 0.09) == pytest.approx(9.9225)
    assert loaded_foot_roll_torque_nm(1.0, 45.0, 9.8, 0.177, 0.09) == pytest.approx(39.69 / 2)
    assert loaded_foot_roll_torque_nm(0.0, 45.0, 9.8, 0.177, 0.09) == 0.0
    with pytest.raises(ValueError, match="load_share"):
        loaded_foot_roll_torque_nm(1.5, 45.0, 9.8, 0.177, 0.09)


def test_eq13_pid_by_hand_with_continuous_gains():
    # dt = 0.01 s: Ki dt = 0.02 per summed error, Kd / dt = 500 per error difference.
    pid = JointPid(np.array([10.0]), np.array([2.0]), np.array([5.0]), np.array([100.0]), 0.01)
    # step 1: e=0.1, sum=0.1, no previous error -> 1 + 0.002 + 0
    assert pid.step(np.array([0.1]))[0] == pytest.approx(1.002)
    # step 2: e=0.3, sum=0.4, diff=0.2 -> 3 + 0.008 + 100
    assert pid.step(np.array([0.3]))[0] == pytest.approx(103.008)


def test_eq13_same_continuous_gains_give_the_same_damping_at_any_rate():
    # A constant error rate of 2 rad/s is a damping torque Kd * 2 whatever the step.
    for timestep_s in (1 / 600, 1 / 133):
        pid = JointPid(np.zeros(1), np.zeros(1), np.array([5.0]), np.array([100.0]), timestep_s)
        pid.step(np.array([0.0]))
        assert pid.step(np.array([2.0 * timestep_s]))[0] == pytest.approx(10.0)


def test_eq13_integral_anti_windup():
    pid = JointPid(np.array([0.0]), np.array([10.0]), np.array([0.0]), np.array([5.0]), 0.1)
    for _ in range(100):
        torque = pid.step(np.array([1.0]))
    assert torque[0] == pytest.approx(5.0)  # |Ki dt sum| clamped at the 5 N m limit
    # The sum sits at the clamp 5 (= 5 N m / (Ki dt)); one error of -1 takes it to 4.
    assert pid.step(np.array([-1.0]))[0] == pytest.approx(10.0 * 0.1 * 4.0)


def test_single_stance_weights():
    ankles = {"right": np.zeros(3), "left": np.ones(3)}
    assert stance_leg_weights(StanceState.LEFT_STANCE, np.zeros(3), ankles) == {
        "right": 0.0,
        "left": 1.0,
    }


def test_a_rebased_pid_differentiates_the_joint_motion_not_the_target_step() -> None:
    """Kp 10, Ki 0, Kd 2 at dt 0.01 s. Step 1: q_d 0, q_f 0 (e 0). Then q_d steps to 0.1
    while q_f moves to 0.01: literal eq 13 gives 10*0.09 + (2/0.01)*(0.09 - 0) = 18.9;
    rebased on the new q_d (previous error 0.1 - 0 = 0.1) the difference term is
    (2/0.01)*(0.09 - 0.1) = -2 = -Kd dq_f/dt, total 0.9 - 2 = -1.1."""
    for rebase, expected in ((False, 18.9), (True, -1.1)):
        pid = JointPid(np.array([10.0]), np.array([0.0]), np.array([2.0]), np.array([100.0]), 0.01)
        pid.step(np.array([0.0]))
        if rebase:
            pid.rebase_previous_error(np.array([0.1 - 0.0]))
        assert pid.step(np.array([0.1 - 0.01]))[0] == pytest.approx(expected)
    fresh = JointPid(np.array([10.0]), np.array([0.0]), np.array([2.0]), np.array([100.0]), 0.01)
    fresh.rebase_previous_error(np.array([5.0]))  # before any step: still no difference term
    assert fresh.step(np.array([0.1]))[0] == pytest.approx(1.0)
