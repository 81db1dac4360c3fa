"""The locomotion figures: steps entered, COM travel and its direction, on hand-made series."""

import math

import numpy as np

from styleteleop.metrics.locomotion import (
    com_travel_direction_error_deg,
    com_travel_ratio,
    single_stances_entered,
)


def test_single_stances_entered_counts_lift_offs_from_double_stance():
    # DS -> LS is one step, LS -> DS -> RS another; RS held does not count again, and a
    # jump from LS straight to RS (no DS between) is not a lift-off from double stance.
    assert single_stances_entered(["DS", "LS", "LS", "DS", "RS", "RS", "LS", "DS"]) == 2
    assert single_stances_entered(["DS", "DS"]) == 0
    # A sequence that starts mid-step counts that step.
    assert single_stances_entered(["LS"]) == 1
    assert single_stances_entered(["RS", "RS", "DS", "LS"]) == 2


def test_com_travel_ratio_scales_the_operator_path():
    character = np.array([[0.0, 0.0, 0.9], [0.3, 0.4, 0.9]])  # 0.5 m
    operator = np.array([[1.0, 1.0, 1.0], [1.0, 2.0, 1.1]])  # 1 m, 0.8 m scaled
    assert math.isclose(com_travel_ratio(character, operator, 0.8), 0.5 / 0.8)


def test_com_travel_ratio_is_nan_when_the_operator_stays_in_place():
    still = np.zeros((3, 3))
    assert math.isnan(com_travel_ratio(still + 1.0, still, 0.9))
    marching = np.array([[0.0, 0.0, 1.0], [0.05, 0.0, 1.0]])  # 0.045 m scaled: in place
    assert math.isnan(com_travel_ratio(marching, marching, 0.9))


def test_com_travel_direction_error_is_the_signed_angle_from_the_operators_displacement():
    operator = np.array([[1.0, 1.0, 1.0], [1.5, 1.2, 1.0], [3.0, 1.0, 1.1]])  # along +x
    # The session-16 side-step: 0.84 m forward, 1.7 m left: atan2(1.7, 0.84) = 63.7 deg.
    sidestep = np.array([[0.0, 0.0, 0.9], [0.84, 1.7, 0.9]])
    assert math.isclose(com_travel_direction_error_deg(sidestep, operator), 63.7055, abs_tol=1e-3)
    right = np.array([[0.0, 0.0, 0.9], [0.0, -0.2, 0.9]])
    assert math.isclose(com_travel_direction_error_deg(right, operator), -90.0)
    back = np.array([[0.0, 0.0, 0.9], [-0.3, 0.0, 0.9]])
    assert math.isclose(com_travel_direction_error_deg(back, operator), 180.0)


def test_com_travel_direction_error_is_nan_when_either_stays_in_place():
    ahead = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]])
    in_place = np.array([[0.0, 0.0, 1.0], [0.05, 0.05, 1.0]])  # 0.07 m
    assert math.isnan(com_travel_direction_error_deg(in_place, ahead))
    assert math.isnan(com_travel_direction_error_deg(ahead, in_place))
