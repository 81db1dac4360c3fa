"""Where the stance legs' shares of the weight are taken (issue 5): hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.control.controller import ControllerConfig
from styleteleop.control.crvc import stance_leg_weights
from styleteleop.control.gravity import (
    double_stance_support_points_in_world_m,
    stance_leg_weight_support_torques,
)
from styleteleop.motion.stance import StanceState

GRAVITY_IN_WORLD_M_PER_S2 = np.array([0.0, 0.0, -9.8])
ANKLES_IN_WORLD_M = {"right": np.array([0.0, -0.085, 0.05]), "left": np.array([0.0, 0.085, 0.05])}


def test_double_stance_points_are_the_ankles_shifted_by_the_fore_aft_residual():
    """COM (0.03, 0.017): lever rule w_left = (0.017 + 0.085) / 0.17 = 0.6, s = (0, 0.017),
    so c - s = (0.03, 0) and each point is its ankle moved 0.03 m forward."""
    com = np.array([0.03, 0.017, 0.9])
    weights = stance_leg_weights(StanceState.DOUBLE_STANCE, com, ANKLES_IN_WORLD_M)
    assert weights["left"] == pytest.approx(0.6)
    points = double_stance_support_points_in_world_m(com, ANKLES_IN_WORLD_M, weights)
    np.testing.assert_allclose(points["right"], [0.03, -0.085, 0.05], atol=1e-12)
    np.testing.assert_allclose(points["left"], [0.03, 0.085, 0.05], atol=1e-12)
    # The two pushes have no net moment about the COM: sum_k w_k p_k = c horizontally.
    centre = sum(weights[side] * points[side] for side in weights)
    np.testing.assert_allclose(centre[:2], com[:2], atol=1e-12)


def test_single_stance_point_is_below_the_com():
    """w = 1 on one leg: p = c horizontally, so the support equals the COM-point support."""
    com = np.array([0.04, -0.05, 0.9])
    weights = stance_leg_weights(StanceState.RIGHT_STANCE, com, ANKLES_IN_WORLD_M)
    points = double_stance_support_points_in_world_m(com, ANKLES_IN_WORLD_M, weights)
    np.testing.assert_allclose(points["right"], [0.04, -0.05, 0.05], atol=1e-12)
    axes = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    origins = np.array([[0.0, -0.085, 0.9], [0.0, -0.085, 0.9]])
    mask = np.array([True, True])
    at_point = stance_leg_weight_support_torques(
        points["right"], 45.0, GRAVITY_IN_WORLD_M_PER_S2, axes, origins, mask
    )
    at_com = stance_leg_weight_support_torques(
        com, 45.0, GRAVITY_IN_WORLD_M_PER_S2, axes, origins, mask
    )
    np.testing.assert_allclose(at_point, at_com, atol=1e-12)


def test_hip_above_its_ankle_carries_no_roll_moment_in_double_stance():
    """COM centred, right hip straight above the right ankle, hip roll axis +X.

    At the COM the right leg's half of 45 kg has lever +0.085 m in y about the hip: the roll
    torque is -0.5 * 45 * 9.8 * 0.085 = -18.74 N m (-a . (r x m g z) = -r_y m g). At its own
    foot the lever is zero, so is the torque.
    """
    com = np.array([0.0, 0.0, 0.9])
    weights = stance_leg_weights(StanceState.DOUBLE_STANCE, com, ANKLES_IN_WORLD_M)
    points = double_stance_support_points_in_world_m(com, ANKLES_IN_WORLD_M, weights)
    axes, origins, mask = np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, -0.085, 0.9]]), [True]
    at_com = weights["right"] * stance_leg_weight_support_torques(
        com, 45.0, GRAVITY_IN_WORLD_M_PER_S2, axes, origins, np.array(mask)
    )
    at_foot = weights["right"] * stance_leg_weight_support_torques(
        points["right"], 45.0, GRAVITY_IN_WORLD_M_PER_S2, axes, origins, np.array(mask)
    )
    assert at_com[0] == pytest.approx(-0.5 * 45.0 * 9.8 * 0.085)
    assert at_foot[0] == pytest.approx(0.0, abs=1e-12)


def test_config_rejects_an_unknown_support_point():
    with pytest.raises(ValueError, match="stance_weight_support_at"):
        ControllerConfig(stance_weight_support_at="pelvis")
