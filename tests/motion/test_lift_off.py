"""The lift-off criterion after a weight shift: the capture point (LIPM) and how far it is from
the stance foot, against hand-computed cases."""

import math

import numpy as np
import pytest

from styleteleop.control.compensation import capture_point_in_world_m
from styleteleop.motion.stage import MotionConfig, capture_point_off_foot_m


def test_capture_point_is_com_plus_velocity_over_omega():
    # z = 0.98 m, g = 9.8: omega = sqrt(10) 1/s; v = (0.316, -0.632) m/s moves it by
    # (0.1, -0.2) m (0.316 / 3.1623 = 0.1).
    omega = math.sqrt(10.0)
    point = capture_point_in_world_m(
        np.array([1.0, 2.0, 0.98]), np.array([0.1 * omega, -0.2 * omega, 0.5]), 9.8
    )
    assert point == pytest.approx([1.1, 1.8, 0.0])


def test_capture_point_of_a_still_com_is_below_it():
    point = capture_point_in_world_m(np.array([0.3, -0.1, 0.9]), np.zeros(3), 9.8)
    assert point == pytest.approx([0.3, -0.1, 0.0])


def test_motion_config_rejects_unknown_choices():
    with pytest.raises(ValueError, match="lift_off_criterion"):
        MotionConfig(lift_off_criterion="pelvis")
    with pytest.raises(ValueError, match="single_stance_pelvis"):
        MotionConfig(single_stance_pelvis="both")


def test_capture_point_off_foot_counts_sideways_and_behind_not_ahead():
    ankle = np.array([1.0, 0.0])
    toes = np.array([0.0, 2.0, 0.0])  # the foot points along +y (any length)
    # 0.3 m ahead of the ankle, 0.04 m to its side: only the side counts.
    assert capture_point_off_foot_m(np.array([1.04, 0.3]), ankle, toes) == pytest.approx(0.04)
    # Behind the ankle by 0.03 m and 0.04 m to the other side: both count (3-4-5).
    assert capture_point_off_foot_m(np.array([0.96, -0.03]), ankle, toes) == pytest.approx(0.05)
    assert capture_point_off_foot_m(np.array([1.0, 0.0]), ankle, toes) == 0.0
