"""Section 5.4: level root with heading H, eq 11 stance-hip slerp, eq 12 swing-hip feedback."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.motion.balance import (
    BalanceStrategyConfig,
    capture_point_step_shift_m,
    com_on_support_in_world_m,
    com_support_point_in_world_m,
    com_target_inside_sole_in_world_m,
    root_orientation_from_heading_xyzw,
    stance_hip_blend_xyzw,
    swing_hip_angle_rad,
)


def test_root_is_level_with_the_heading_as_yaw():
    root = Rotation.from_quat(root_orientation_from_heading_xyzw(2.5))
    np.testing.assert_allclose(root.apply([0, 0, 1]), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(root.apply([1, 0, 0]), [np.cos(2.5), np.sin(2.5), 0], atol=1e-12)


def test_root_orientation_repeats_scipys_yaw_quaternion():
    # Written as scipy's from_euler("z") arithmetic (bit-identical with scipy 1.17).
    for heading_rad in np.random.default_rng(5).uniform(-7.0, 7.0, 500):
        np.testing.assert_allclose(
            root_orientation_from_heading_xyzw(heading_rad),
            Rotation.from_euler("z", heading_rad).as_quat(),
            rtol=0,
            atol=1e-15,
        )


def test_eq11_endpoints_and_hand_computed_midpoint():
    current = Rotation.from_rotvec([0.2, 0, 0]).as_quat()
    reference = Rotation.from_rotvec([0.8, 0, 0]).as_quat()
    for w0, angle in ((0.0, 0.2), (1.0, 0.8), (0.5, 0.5), (0.25, 0.35)):
        blended = Rotation.from_quat(stance_hip_blend_xyzw(reference, current, w0))
        np.testing.assert_allclose(blended.as_rotvec(), [angle, 0, 0], atol=1e-12)


def test_eq11_is_the_weighted_product_on_the_sphere_and_takes_the_short_arc():
    rng = np.random.default_rng(5)
    for _ in range(20):
        current = Rotation.random(random_state=rng.integers(1 << 31))
        reference = Rotation.random(random_state=rng.integers(1 << 31))
        w0 = rng.uniform()
        # q_r^w0 q_c^(1-w0) read as q_c (q_c^-1 q_r)^w0: the geodesic from q_c to q_r.
        relative = (current.inv() * reference).as_rotvec()
        expected = current * Rotation.from_rotvec(w0 * relative)
        blended = stance_hip_blend_xyzw(reference.as_quat(), current.as_quat(), w0)
        assert np.linalg.norm(blended) == pytest.approx(1.0)
        assert Rotation.from_quat(blended).approx_equal(expected, atol=1e-9)
        # The same rotation given as -q must not send the blend the long way round.
        flipped = stance_hip_blend_xyzw(-reference.as_quat(), current.as_quat(), w0)
        assert Rotation.from_quat(flipped).approx_equal(expected, atol=1e-9)


def test_eq12_hand_computed_and_zero_gains_keep_the_reference():
    # 0.1 + 0.5 * (0.3 - 0.1) + 0.2 * (1.0 - 0.5) = 0.3
    assert swing_hip_angle_rad(0.1, 0.3, 0.1, 1.0, 0.5, 0.5, 0.2) == pytest.approx(0.3)
    config = BalanceStrategyConfig()
    angles = swing_hip_angle_rad(
        np.array([0.1, -0.2]), [0.3, 0.0], [0.1, 0.2], [1.0, 0.1], [0.5, 0.0],
        config.swing_position_gain_cd, config.swing_velocity_gain_cv,
    )  # fmt: skip
    np.testing.assert_allclose(angles, [0.1, -0.2])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"stance_hip_weight_w0": 1.5},
        {"stance_hip_weight_w0": -0.1},
        {"swing_position_gain_cd": np.nan},
    ],
)
def test_config_rejects_bad_values(kwargs):
    with pytest.raises(ValueError):
        BalanceStrategyConfig(**kwargs)


def test_com_on_support_hand_computed():
    # Single stance: the right ankle at (1.0, -0.1, 0.05); the operator's COM is 0.9 m above
    # and 0.05 m behind their ankle (P_c = ankle - COM = (0.05, 0, -0.9)); h_C / h_H = 0.9.
    com = com_on_support_in_world_m(
        [np.array([1.0, -0.1, 0.05])], [np.array([0.05, 0.0, -0.9])], 0.9
    )
    np.testing.assert_allclose(com, [1.0 - 0.045, -0.1, 0.05 + 0.81], atol=1e-12)
    # DS: the mean of the two ankle-based points.
    com = com_on_support_in_world_m(
        [np.array([0.0, 0.1, 0.05]), np.array([0.2, -0.1, 0.05])],
        [np.array([0.0, 0.1, -0.8]), np.array([0.2, -0.1, -0.8])],
        0.5,
    )
    np.testing.assert_allclose(com, [0.05, 0.0, 0.45], atol=1e-12)
    with pytest.raises(ValueError):
        com_on_support_in_world_m([np.zeros(3)], [np.zeros(3)], 0.0)


def test_com_on_support_stays_over_feet_that_have_not_stepped():
    """The operator walks 1 m ahead, the character has not stepped: the target stays over
    the character's feet (an offset from the start pose would lead it by 1 m)."""
    operator_ankles = [np.array([1.0, 0.1, 0.06]), np.array([1.0, -0.1, 0.06])]
    operator_com = np.array([1.02, 0.0, 0.96])
    character_ankles = [np.array([0.0, 0.09, 0.05]), np.array([0.0, -0.09, 0.05])]
    com = com_on_support_in_world_m(
        character_ankles, [ankle - operator_com for ankle in operator_ankles], 0.93
    )
    assert abs(com[0] - 0.93 * 0.02) < 1e-12


def test_eq12_swing_ankle_offset_steps_towards_where_the_com_runs():
    """COM 0.04 m further ahead of the stance ankle than desired and 0.2 m/s faster sideways:
    with c_d = 0.5 rad/m and c_v = 0.25 rad s/m, eq 12 turns the swing hip by
    0.5 (0 - 0.04) = -0.02 rad (x) and 0.25 (0 - 0.2) = -0.05 rad (y); on a 0.8 m leg the
    ankle moves +0.016 m ahead and +0.04 m sideways (theta positive backward)."""
    from styleteleop.motion.balance import swing_ankle_offset_m

    offset = swing_ankle_offset_m(
        0.8,
        np.array([0.10, 0.0, 0.9]),
        np.array([0.14, 0.0, 0.9]),
        np.array([1.0, 0.0, 0.0]),
        np.array([1.0, 0.2, 0.0]),
        0.5,
        0.25,
    )
    np.testing.assert_allclose(offset, [0.016, 0.04])


def _inside(target, forward=(1.0, 0.0, 0.0), margin_m=0.03):
    return com_target_inside_sole_in_world_m(
        np.asarray(target, dtype=float),
        np.array([0.045, 0.085, 0.0]),  # sole centre: 0.045 m ahead of an ankle at y = 0.085
        np.asarray(forward, dtype=float),
        0.0885,
        0.045,
        margin_m,
    )


def test_com_target_inside_the_sole_is_kept():
    np.testing.assert_allclose(_inside([0.05, 0.09, 0.87]), [0.05, 0.09, 0.87])


def test_com_target_near_the_inner_edge_is_moved_to_the_margin():
    # 0.04 m inward of the sole centre; the margin leaves 0.045 - 0.03 = 0.015 m.
    np.testing.assert_allclose(_inside([0.045, 0.045, 0.87]), [0.045, 0.07, 0.87], atol=1e-12)
    # Behind the heel: 0.0885 - 0.03 = 0.0585 m behind the centre at most.
    np.testing.assert_allclose(_inside([-0.1, 0.085, 0.8]), [-0.0135, 0.085, 0.8], atol=1e-12)


def test_com_target_bound_turns_with_the_foot():
    # Foot pointing +y: its width lies along x, so x is bounded to 0.045 +- 0.015.
    np.testing.assert_allclose(
        _inside([0.0, 0.1, 0.9], forward=(0.0, 1.0, 0.0)), [0.03, 0.1, 0.9], atol=1e-12
    )


def test_com_target_margin_is_validated():
    with pytest.raises(ValueError):
        _inside([0.0, 0.0, 0.9], margin_m=0.05)
    with pytest.raises(ValueError):
        BalanceStrategyConfig(single_stance_com_margin_m=0.05)


def test_capture_point_step_shift_by_hand():
    # The operator's COM 0.1 m ahead of its stance ankle at 0.6 m/s (scaled), scale 0.8,
    # omega 3: its capture point is 0.08 + 0.2 = 0.28 m ahead (scaled). The character's capture
    # point is 0.18 m ahead and 0.02 m to the side: the swing foot moves 0.1 m back and
    # 0.02 m sideways (a slower character takes the shorter step).
    shift = capture_point_step_shift_m(
        np.array([0.18, 0.02]), np.array([0.1, 0.0, -0.9]), np.array([0.6, 0.0, 0.0]), 0.8, 3.0
    )
    np.testing.assert_allclose(shift, [-0.1, 0.02], atol=1e-12)


def test_capture_point_step_gain_is_a_fraction() -> None:
    with pytest.raises(ValueError, match="capture_point_step_gain"):
        BalanceStrategyConfig(capture_point_step_gain=1.5)


def test_step_length_scale_is_a_fraction_above_zero() -> None:
    for bad in (0.0, 1.2):
        with pytest.raises(ValueError, match="step_length_scale"):
            BalanceStrategyConfig(step_length_scale=bad)


def test_the_com_support_point_is_ahead_of_the_ankle_along_the_level_toes() -> None:
    # Toes turned 30 deg to the left and pitched 10 deg up: the point is 0.03 m ahead of the
    # ankle along (cos 30, sin 30, 0), at the ankle's height.
    toes = np.array([np.cos(np.radians(30)), np.sin(np.radians(30)), 0.0]) * np.cos(
        np.radians(10)
    ) + np.array([0.0, 0.0, np.sin(np.radians(10))])
    point = com_support_point_in_world_m(np.array([0.1, 0.2, 0.05]), toes, 0.03)
    np.testing.assert_allclose(point, [0.1 + 0.03 * 0.8660254037844386, 0.2 + 0.015, 0.05])


@pytest.mark.parametrize("bad", [-0.01, 0.2, np.nan])
def test_the_com_support_offset_stays_on_the_sole(bad: float) -> None:
    with pytest.raises(ValueError, match="com_support_ahead_of_ankle_m"):
        BalanceStrategyConfig(com_support_ahead_of_ankle_m=bad)
