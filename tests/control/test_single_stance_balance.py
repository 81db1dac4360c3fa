"""The double-stance leg PID scale and the sole-bounded ankle torque, against hand-computed cases."""

import dataclasses

import numpy as np
import pytest

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.bounds import sole_bounded_ankle_torque_in_world
from styleteleop.control.controller import (
    BalanceController,
    ControllerConfig,
    double_stance_leg_pid_scale,
)
from styleteleop.motion.stance import StanceState
from styleteleop.sim.character import Character
from styleteleop.sim.world import World

WEIGHT_N = 45.0 * 9.8  # 441 N
ANKLE = np.array([0.0, 0.085, 0.05])
SOLE_CENTRE = np.array([0.045, 0.085, 0.0])  # 0.045 m ahead of the ankle, as on the character
FORWARD = np.array([1.0, 0.0, 0.0])
HALF_LENGTH, HALF_WIDTH = 0.0885, 0.045


def bounded(torque, forward=FORWARD, centre=SOLE_CENTRE, normal_n=WEIGHT_N):
    return sole_bounded_ankle_torque_in_world(
        np.asarray(torque, dtype=float), ANKLE, centre, forward, HALF_LENGTH, HALF_WIDTH, normal_n
    )


def test_pid_scale_is_share_over_full_share_capped_at_one():
    assert double_stance_leg_pid_scale(0.1, 0.25) == pytest.approx(0.4)
    assert double_stance_leg_pid_scale(0.0, 0.25) == 0.0
    assert double_stance_leg_pid_scale(0.25, 0.25) == 1.0
    assert double_stance_leg_pid_scale(0.9, 0.25) == 1.0


@pytest.mark.parametrize("share, full", [(-0.1, 0.25), (1.1, 0.25), (0.5, 0.0), (0.5, 1.5)])
def test_pid_scale_rejects_out_of_range(share, full):
    with pytest.raises(ValueError):
        double_stance_leg_pid_scale(share, full)


def test_config_validates_the_new_fields():
    with pytest.raises(ValueError, match="double_stance_full_pid_share"):
        ControllerConfig(double_stance_full_pid_share=1.5)
    with pytest.raises(ValueError, match="sole_cop_fraction"):
        ControllerConfig(sole_cop_fraction=0.0)
    ControllerConfig(double_stance_full_pid_share=0.0)  # 0 switches the scaling off


def test_roll_torque_inside_the_sole_passes_unchanged():
    # -10 N m about world x on the foot puts the CoP 10 / 441 = 0.023 m outward (+y): inside.
    torque, clamped = bounded([-10.0, 0.0, 1.5])
    assert not clamped
    np.testing.assert_allclose(torque, [-10.0, 0.0, 1.5])


def test_roll_torque_beyond_the_edge_is_cut_to_weight_times_half_width():
    # -30 N m asks a CoP 0.068 m outward; the edge is 0.045 m: 441 * 0.045 = 19.845 N m.
    torque, clamped = bounded([-30.0, 0.0, 2.0])
    assert clamped
    np.testing.assert_allclose(torque, [-19.845, 0.0, 2.0], atol=1e-9)


def test_pitch_is_bounded_by_the_heel_and_the_toe_separately():
    # Heel 0.0885 - 0.045 = 0.0435 m behind the ankle, toe 0.1335 m ahead. A +y torque on
    # the foot turns its toes down and moves the CoP forward: tau_y = N r_x.
    inside, clamped = bounded([0.0, 30.0, 0.0])  # r_x = +0.068: inside
    assert not clamped
    toe, clamped = bounded([0.0, 70.0, 0.0])  # r_x = +0.159: beyond the toe
    assert clamped
    np.testing.assert_allclose(toe, [0.0, WEIGHT_N * 0.1335, 0.0], atol=1e-9)
    heel, clamped = bounded([0.0, -30.0, 0.0])  # r_x = -0.068: beyond the heel
    assert clamped
    np.testing.assert_allclose(heel, [0.0, -WEIGHT_N * 0.0435, 0.0], atol=1e-9)


def test_the_sole_turns_with_the_foot():
    # Foot turned 90 deg (forward = +y): its width now lies along x, centre 0.045 m along +y.
    centre = ANKLE + np.array([0.0, 0.045, -0.05])
    torque, clamped = bounded([0.0, 30.0, 0.0], forward=np.array([0.0, 1.0, 0.0]), centre=centre)
    # +30 about y asks r_x = +0.068, across this foot (its left is -x): the edge is 0.045 m.
    assert clamped
    np.testing.assert_allclose(torque, [0.0, WEIGHT_N * 0.045, 0.0], atol=1e-9)


def test_unloaded_foot_keeps_only_its_yaw():
    torque, clamped = bounded([5.0, -3.0, 0.7], normal_n=0.0)
    assert clamped
    np.testing.assert_allclose(torque, [0.0, 0.0, 0.7])


def test_bounded_torque_puts_the_cop_on_the_edge():
    # Round trip: the CoP implied by the bounded torque, r = (tau x z) / N, is on the sole edge.
    torque, _ = bounded([-25.0, -40.0, 0.0])  # asks r = (-0.091, +0.057): off heel and edge
    cop = ANKLE[:2] + np.cross(torque, [0.0, 0.0, 1.0])[:2] / WEIGHT_N
    assert cop[1] - SOLE_CENTRE[1] == pytest.approx(HALF_WIDTH)
    assert SOLE_CENTRE[0] - cop[0] == pytest.approx(HALF_LENGTH)


def pid_terms_with_com_over_left_ankle(config: ControllerConfig, stance) -> np.ndarray:
    """The PID term of one step, the state's COM moved over the left ankle, knees bent 0.2 rad
    in the desired pose (so the PID has an error to act on)."""
    with World() as world:
        character = Character(world)
        state = character.read_state()
        left_ankle = state.link_frame_positions_in_world_m[character.model.link_index("left_ankle")]
        com = np.array([left_ankle[0], left_ankle[1], state.com_position_in_world_m[2]])
        state = dataclasses.replace(state, com_position_in_world_m=com)
        targets = standing_targets(character, state)
        pose = dict(
            targets.joint_positions, right_knee=np.array([-0.2]), left_knee=np.array([-0.2])
        )
        targets = dataclasses.replace(targets, joint_positions=pose, stance=stance)
        controller = BalanceController(character.model, config)
        controller.update(state, targets)
        return controller.torques(character.read_joint_positions(), 0.0).terms["pid"], character


def test_double_stance_pid_of_the_unloaded_leg_is_scaled_by_its_share():
    scaled, character = pid_terms_with_com_over_left_ankle(
        ControllerConfig(double_stance_full_pid_share=0.25), StanceState.DOUBLE_STANCE
    )
    plain, _ = pid_terms_with_com_over_left_ankle(
        ControllerConfig(double_stance_full_pid_share=0.0), StanceState.DOUBLE_STANCE
    )
    model = character.model
    right_knee, left_knee = model.dof_slice("right_knee"), model.dof_slice("left_knee")
    assert abs(plain[right_knee][0]) > 10.0  # Kp 360 on a 0.2 rad error
    # The COM over the left ankle: the right leg's share is 0, the left's 1.
    np.testing.assert_allclose(scaled[right_knee], 0.0, atol=1e-12)
    np.testing.assert_allclose(scaled[left_knee], plain[left_knee])
    right_leg = model.dof_mask(("right_hip", "right_knee", "right_ankle"))
    np.testing.assert_allclose(scaled[~right_leg], plain[~right_leg])


def test_single_stance_pid_is_not_scaled():
    on, _ = pid_terms_with_com_over_left_ankle(
        ControllerConfig(double_stance_full_pid_share=0.25), StanceState.LEFT_STANCE
    )
    off, _ = pid_terms_with_com_over_left_ankle(
        ControllerConfig(double_stance_full_pid_share=0.0), StanceState.LEFT_STANCE
    )
    np.testing.assert_allclose(on, off)
