"""motion.walker_legs: the pendulum's capture point and foot placement against hand-computed
cases, the leg IK and the legs' joint targets against forward kinematics on the character,
the walker's stance timing on scripted contacts, the heading's low-pass. (The motion stage's
``leg_targets="walker"`` is tested in tests/motion/test_stage.py.)"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.motion.geometry import Side
from styleteleop.motion.stage import MotionConfig
from styleteleop.motion.stance import StanceState
from styleteleop.motion.walker_legs import (
    ANKLE_HEIGHT_M,
    SHANK_M,
    THIGH_M,
    URDF_TO_WORLD,
    OperatorStanceClock,
    OperatorStepTiming,
    SteadyOperatorSteps,
    WalkerLegsConfig,
    WalkerStanceTiming,
    ankle_cop_torque_on_foot_in_world_nm,
    ankle_strategy_torque_in_world_nm,
    dcm_foot_placement_m,
    forward_speed_m_per_s,
    gait_to_world,
    leg_forward_from_plane_normal,
    leg_ik,
    low_passed_heading_rad,
    nominal_capture_point_from_stance_ankle_m,
    operator_step_line_m,
    operator_swing_weight,
    predicted_capture_point_m,
    root_heading_within_rad,
    steady_foot_offset_from_capture_point_m,
    steady_walk_speed_scale_now,
    swing_ankle_target_in_world_m,
    walker_double_stance_joint_targets,
    walker_gait_velocity_in_world_m_per_s,
    walker_leg_joint_targets,
    walker_step_timing_s,
    walker_uses_operator_timing,
)
from styleteleop.sim.character import Character
from styleteleop.sim.kinematics import posed_link_positions_m
from styleteleop.sim.world import World

LS, RS, DS = StanceState.LEFT_STANCE, StanceState.RIGHT_STANCE, StanceState.DOUBLE_STANCE


@pytest.fixture(scope="module")
def rest_state():
    with World() as world:
        character = Character(world)
        return character.model, character.read_state()


def test_the_capture_point_grows_by_exp_t_over_tc() -> None:
    x, v, tc = np.array([0.05, -0.02]), np.array([0.3, 0.1]), 0.29
    np.testing.assert_allclose(predicted_capture_point_m(x, v, 0.0, tc), x + tc * v)
    # against the pendulum's closed form, x(t) + T_c v(t), at t = 0.2 s
    t = 0.2
    x_t = x * math.cosh(t / tc) + tc * v * math.sinh(t / tc)
    v_t = x / tc * math.sinh(t / tc) + v * math.cosh(t / tc)
    np.testing.assert_allclose(predicted_capture_point_m(x, v, t, tc), x_t + tc * v_t)


def test_a_steady_gait_lands_behind_and_outside_the_capture_point() -> None:
    # period 0.5 s, T_c 0.25 s: growth e^2 = 7.389; step 0.4 m (0.8 m/s), width 0.2 m
    placement = dcm_foot_placement_m(np.array([1.0, 0.0]), "left", 0.5, 0.25, 0.2, 0.8)
    np.testing.assert_allclose(placement, [1.0 - 0.4 / 6.389056, 0.2 / 8.389056], rtol=1e-6)
    right = dcm_foot_placement_m(np.array([1.0, 0.0]), "right", 0.5, 0.25, 0.2, 0.8)
    assert right[1] == pytest.approx(-placement[1])


def test_the_steady_offsets_repeat_step_after_step() -> None:
    # The capture point starts b ahead of (in from) its foot, runs to b e^(T/Tc) by the
    # touchdown, and the next foot lands b behind (out from) it: steady when the step length
    # L (the width w) is what lies between the two feet.
    growth = math.exp(0.5 / 0.25)
    offset = steady_foot_offset_from_capture_point_m("left", 0.5, 0.25, 0.2, 0.8)
    behind, out = -offset[0], offset[1]
    assert behind > 0 and out > 0
    assert behind * growth - behind == pytest.approx(0.4)  # feet 0.4 m apart along x
    assert out * growth + out == pytest.approx(0.2)  # and 0.2 m apart across


def _reached_ankle(hip, thigh, knee_rad):
    knee = hip + thigh.apply([0.0, -THIGH_M, 0.0])
    shank = thigh * Rotation.from_rotvec([0.0, 0.0, knee_rad])
    return knee, knee + shank.apply([0.0, -SHANK_M, 0.0])


@pytest.mark.parametrize("heading_deg", [0.0, 90.0, -30.0])
@pytest.mark.parametrize(
    "ankle_in_gait", [[0.1, 0.2, 0.1], [-0.2, 0.0, 0.1], [0.0, 0.085, 0.3], [0.25, 0.1, 0.2]]
)
def test_the_leg_ik_reaches_the_ankle_with_the_knee_forward(heading_deg, ankle_in_gait) -> None:
    heading = math.radians(heading_deg)
    turn = Rotation.from_rotvec([0.0, 0.0, heading])
    forward = turn.apply([1.0, 0.0, 0.0])
    hip = turn.apply([0.0, 0.085, 0.88])
    ankle = turn.apply(ankle_in_gait)
    thigh, knee_rad = leg_ik(hip, ankle, forward)
    knee, reached = _reached_ankle(hip, thigh, knee_rad)
    np.testing.assert_allclose(reached, ankle, atol=1e-9)
    np.testing.assert_allclose(thigh.as_matrix().T @ thigh.as_matrix(), np.eye(3), atol=1e-12)
    assert knee_rad <= 0.0
    # the knee lies ahead of the hip-ankle line, along the walking direction
    assert (knee - hip) @ forward >= (ankle - hip) @ forward * THIGH_M / np.linalg.norm(
        ankle - hip
    ) - 1e-12


def test_the_leg_ik_stretches_towards_an_ankle_out_of_reach() -> None:
    hip, far = np.array([0.0, 0.085, 0.88]), np.array([0.3, 0.085, -0.5])
    thigh, knee_rad = leg_ik(hip, far)
    _, reached = _reached_ankle(hip, thigh, knee_rad)
    along = (far - hip) / np.linalg.norm(far - hip)
    np.testing.assert_allclose(reached, hip + (THIGH_M + SHANK_M - 1e-4) * along, atol=1e-6)


def test_the_root_heading_stays_within_its_limit_of_the_gaits() -> None:
    assert root_heading_within_rad(0.0, 0.3, 0.1) == pytest.approx(0.1)
    assert root_heading_within_rad(0.0, -0.05, 0.1) == pytest.approx(-0.05)
    # the shorter way round: from 179 deg, -179 deg is 2 deg on
    turned = root_heading_within_rad(math.radians(179), math.radians(-179), math.radians(10))
    assert turned == pytest.approx(math.radians(181))
    assert root_heading_within_rad(0.2, 1.0, 0.0) == 0.2


def test_the_steady_walk_speed_scale_is_low_passed_towards_its_target() -> None:
    """speed_scale 0.1, steady 0.3 after 3 steps, 1 s time constant, 0.25 s ticks: a fifth of
    the way per tick, towards 0.3 at 3 steady steps and back towards 0.1 below."""
    config = WalkerLegsConfig(
        speed_scale=0.1, steady_walk_speed_scale=0.3, steady_walk_time_constant_s=1.0
    )
    assert steady_walk_speed_scale_now(config, 0.1, 2, 0.25) == pytest.approx(0.1)
    assert steady_walk_speed_scale_now(config, 0.1, 3, 0.25) == pytest.approx(0.14)
    assert steady_walk_speed_scale_now(config, 0.3, 0, 0.25) == pytest.approx(0.26)
    instant = dataclasses.replace(config, steady_walk_time_constant_s=0.0)
    assert steady_walk_speed_scale_now(instant, 0.1, 5, 0.25) == pytest.approx(0.3)


def test_the_walker_keeps_the_operators_timing_only_in_a_steady_walk_with_compensation() -> None:
    """Configured 0.5 / 0.14 s, the operator's estimate 0.42 / 0.1 s, after 3 steady steps: the
    estimate from the third steady step on, and never with the compensation off or the option
    off; with 0 steps asked, from the start."""
    config = WalkerLegsConfig(timing_from_operator=True, timing_from_operator_after_steps=3)
    assert not walker_uses_operator_timing(config, 2, True)
    assert walker_uses_operator_timing(config, 3, True)
    assert not walker_uses_operator_timing(config, 7, False)
    assert not walker_uses_operator_timing(
        dataclasses.replace(config, timing_from_operator=False), 7, True
    )
    assert walker_uses_operator_timing(
        dataclasses.replace(config, timing_from_operator_after_steps=0), 0, True
    )
    operator = (0.42, 0.1)
    assert walker_step_timing_s(config, operator, False) == (0.5, 0.14)
    assert walker_step_timing_s(config, operator, True) == operator


def test_the_gait_frame_turns_by_the_heading() -> None:
    np.testing.assert_allclose(gait_to_world(math.pi / 2) @ [1.0, 0.0], [0.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(gait_to_world(0.3).T @ gait_to_world(0.3), np.eye(2), atol=1e-15)


def test_the_heading_low_pass_goes_the_short_way_round() -> None:
    # dt 0.01 s, tau 0.09 s: a tenth of the way per step
    assert low_passed_heading_rad(0.0, 0.5, 0.01, 0.09) == pytest.approx(0.05)
    # from 179 deg to -179 deg is 2 deg forward, not 358 back
    step = low_passed_heading_rad(math.radians(179), math.radians(-179), 0.01, 0.09)
    assert step == pytest.approx(math.radians(179.2))


def _swing_target(
    config, t_s, heading=0.0, com_velocity=(0.0, 0.0, 0.0), speed=0.0, operator_swing=None
):
    return swing_ankle_target_in_world_m(
        config,
        Side.LEFT,
        t_s,
        np.array([0.0, 0.1, 0.05]),  # the lift-off ankle
        np.array([0.0, -0.1, 0.05]),  # the stance (right) ankle
        np.array([0.0, -0.1, 0.87]),  # the COM over it
        np.array(com_velocity),
        heading,
        speed,
        9.8,
        operator_swing,
    )


def test_the_operator_swing_weight_holds_then_hands_over_by_a_smoothstep() -> None:
    assert operator_swing_weight(0.0, 0.5) == 1.0
    assert operator_swing_weight(0.5, 0.5) == 1.0
    assert operator_swing_weight(0.75, 0.5) == pytest.approx(0.5)  # smoothstep(1/2)
    assert operator_swing_weight(0.625, 0.5) == pytest.approx(1 - 0.25**2 * (3 - 0.5))
    assert operator_swing_weight(1.0, 0.5) == 0.0
    assert operator_swing_weight(0.5, 0.0) == pytest.approx(0.5)


def test_the_operator_swing_path_adds_a_kick_to_the_walkers_path() -> None:
    """swing_path="operator" (until 0.5) against hand-computed targets: the swing
    ankle (the operator's) 0.1 m to the left of its stance ankle at the lift-off, then 0.4 m ahead
    of it and 0.3 m up, as in a kick from standing. Its step line stays at the lift-off (mirrored
    through the stance ankle's lateral line, a point on that line is itself), so the whole
    kick is added to the walker's path, and the height is the operator's."""
    walker = WalkerLegsConfig(single_stance_s=0.5, double_stance_s=0.1, step_width_m=0.2)
    config = dataclasses.replace(walker, swing_path="operator")
    at_lift_off = np.array([0.0, 0.1, 0.0])
    kick = np.array([0.4, 0.1, 0.3])
    np.testing.assert_allclose(
        _swing_target(config, 0.0, operator_swing=(at_lift_off, at_lift_off)),
        _swing_target(walker, 0.0),
    )
    # Half-way (weight 1): the walker's (0, 0.05) plus the kick's (0.4, 0) off the line.
    np.testing.assert_allclose(
        _swing_target(config, 0.25, operator_swing=(kick, at_lift_off)),
        [0.4, 0.05, ANKLE_HEIGHT_M + 0.3],
        atol=1e-12,
    )
    # Three-quarters: the path's weight is 1/2, but a kick at or over 0.3 m is followed
    # whole; an ankle at a step's height (0.1 m) pulls only the height half-way to its own.
    own = _swing_target(walker, 0.375)
    np.testing.assert_allclose(
        _swing_target(config, 0.375, operator_swing=(kick, at_lift_off)),
        [own[0] + 0.4, own[1], ANKLE_HEIGHT_M + 0.3],
        atol=1e-12,
    )
    low = np.array([0.4, 0.1, 0.1])
    np.testing.assert_allclose(
        _swing_target(config, 0.375, operator_swing=(low, at_lift_off)),
        [own[0], own[1], own[2] + 0.5 * (ANKLE_HEIGHT_M + 0.1 - own[2])],
        atol=1e-12,
    )
    # The path's time is up but the kick is still high (at or over 0.3 m): still followed,
    # the landing's depth aside; once the operator's foot is down, the walker's landing.
    landing = _swing_target(walker, 0.5)
    np.testing.assert_allclose(
        _swing_target(config, 0.5, operator_swing=(kick, at_lift_off)),
        [landing[0] + 0.4, landing[1], ANKLE_HEIGHT_M + 0.3 - walker.landing_depth_m],
        atol=1e-12,
    )
    down = np.array([0.3, 0.1, 0.0])
    np.testing.assert_allclose(
        _swing_target(config, 0.5, operator_swing=(down, at_lift_off)), landing, atol=1e-12
    )
    with pytest.raises(ValueError, match="operator_swing_m"):
        _swing_target(config, 0.1)


def test_a_shuffling_operator_foot_brings_the_swing_height_down_to_its_own() -> None:
    """Half-way, the walker's ankle is at its full clearance; a shuffling operator's 2 cm
    brings it down to 2 cm over the standing height, its path unchanged."""
    walker = WalkerLegsConfig(single_stance_s=0.5, double_stance_s=0.1, step_width_m=0.2)
    shuffle = np.array([0.05, 0.12, 0.02])
    lifted = np.array([0.0, 0.1, 0.0])
    own = _swing_target(walker, 0.25)
    assert own[2] == pytest.approx(ANKLE_HEIGHT_M + walker.clearance_m)
    following = dataclasses.replace(walker, swing_path="operator")
    np.testing.assert_allclose(
        _swing_target(following, 0.25, operator_swing=(shuffle, lifted)),
        [own[0], own[1], ANKLE_HEIGHT_M + 0.02],
        atol=1e-12,
    )


@pytest.mark.parametrize(("height_m", "kicking"), [(0.1, 0.0), (0.15, 0.0), (0.225, 0.5)])
def test_an_operator_ankle_off_its_step_line_but_low_is_a_step_not_a_kick(
    height_m, kicking
) -> None:
    """The same 0.4 m off the step line at the half-way point, with the operator's ankle at
    a step's height (the punch clip's lunge across: 0.11 m) adds nothing; half-way up the
    kick band (`KICK_LIFT_M`, 0.15-0.3 m) adds smoothstep(1/2) = 1/2 of it."""
    walker = WalkerLegsConfig(single_stance_s=0.5, double_stance_s=0.1, step_width_m=0.2)
    at_lift_off = np.array([0.0, 0.1, 0.0])
    now = np.array([0.4, 0.1, height_m])
    target = _swing_target(
        dataclasses.replace(walker, swing_path="operator"), 0.25, operator_swing=(now, at_lift_off)
    )
    np.testing.assert_allclose(target, [kicking * 0.4, 0.05, ANKLE_HEIGHT_M + height_m], atol=1e-12)


@pytest.mark.parametrize("heading", [0.0, 0.7])
def test_a_plain_operator_step_leaves_the_walkers_placement_alone(heading) -> None:
    """An operator's ankle that lifts 0.3 m behind and moves (eased as the path is) to 0.3 m
    ahead, in the heading's direction, is on its step line: only its height reaches the
    target. The step line of a lift-off behind and to the side, by hand: (-0.3, 0.2) to
    (0.3, 0.2) in the gait frame."""
    forward = gait_to_world(heading)[:, 0]
    side = gait_to_world(heading)[:, 1]
    lifted = -0.3 * forward + 0.2 * side
    np.testing.assert_allclose(operator_step_line_m(lifted, 0.5, forward), 0.2 * side, atol=1e-12)
    np.testing.assert_allclose(
        operator_step_line_m(lifted, 1.0, forward), 0.3 * forward + 0.2 * side, atol=1e-12
    )
    walker = WalkerLegsConfig(single_stance_s=0.5, double_stance_s=0.1, step_width_m=0.2)
    config = dataclasses.replace(walker, swing_path="operator")
    for t_s in (0.1, 0.25, 0.4):
        eased = (t_s / 0.5) ** 2 * (3 - 2 * t_s / 0.5)
        on_line = operator_step_line_m(lifted, eased, forward)
        now = np.array([on_line[0], on_line[1], 0.12])
        target = _swing_target(config, t_s, heading, operator_swing=(now, np.r_[lifted, 0.0]))
        own = _swing_target(walker, t_s, heading)
        np.testing.assert_allclose(target[:2], own[:2], atol=1e-12)
        follow = operator_swing_weight(t_s / 0.5, 0.5)
        assert target[2] == pytest.approx(own[2] + follow * (ANKLE_HEIGHT_M + 0.12 - own[2]))


@pytest.mark.parametrize(
    "fields",
    [{"swing_path": "kick"}, {"operator_swing_until": 1.0}, {"operator_swing_until": -0.1}],
)
def test_the_swing_path_settings_are_checked(fields) -> None:
    with pytest.raises(ValueError, match="WalkerLegsConfig"):
        WalkerLegsConfig(**fields)


def test_the_swing_starts_where_it_lifted_and_lands_on_the_placement() -> None:
    config = WalkerLegsConfig(single_stance_s=0.5, double_stance_s=0.1, step_width_m=0.2)
    np.testing.assert_allclose(_swing_target(config, 0.0), [0.0, 0.1, ANKLE_HEIGHT_M])
    mid = _swing_target(config, 0.25)
    assert mid[2] == pytest.approx(ANKLE_HEIGHT_M + config.clearance_m)
    # The COM at rest over the stance ankle: the capture point is the ankle, so the foot
    # lands w / (e^(T/Tc) + 1) out from it, T = 0.6 s, Tc = sqrt(0.82 / 9.8), within the
    # minimum width of 0.1 m.
    growth = math.exp(0.6 / math.sqrt(0.82 / 9.8))
    out = max(0.2 / (growth + 1.0), config.min_step_width_m)
    landing = _swing_target(config, 0.5)
    np.testing.assert_allclose(
        landing, [0.0, -0.1 + out, ANKLE_HEIGHT_M - config.landing_depth_m], atol=1e-12
    )


def test_the_placement_runs_with_the_com_and_turns_with_the_heading() -> None:
    config = WalkerLegsConfig(single_stance_s=0.5, max_step_length_m=0.45)
    ahead = _swing_target(config, 0.5, com_velocity=(0.1, 0.0, 0.0))
    assert 0.0 < ahead[0] <= 0.45  # the capture point ahead: a step forward, within reach
    far = _swing_target(config, 0.5, com_velocity=(3.0, 0.0, 0.0))
    assert far[0] == pytest.approx(0.45)
    # the same gait turned by 90 degrees about the stance ankle
    turned = _swing_target(config, 0.5, heading=math.pi / 2, com_velocity=(0.0, 0.1, 0.0))
    stance = np.array([0.0, -0.1])
    np.testing.assert_allclose(
        turned[:2] - stance, gait_to_world(math.pi / 2) @ (ahead[:2] - stance), atol=1e-12
    )


def test_a_faster_operator_puts_the_foot_further_behind_the_capture_point() -> None:
    slow = _swing_target(WalkerLegsConfig(), 0.5, com_velocity=(0.3, 0.0, 0.0), speed=0.0)
    fast = _swing_target(WalkerLegsConfig(), 0.5, com_velocity=(0.3, 0.0, 0.0), speed=1.0)
    half = _swing_target(
        WalkerLegsConfig(speed_scale=0.5), 0.5, com_velocity=(0.3, 0.0, 0.0), speed=2.0
    )
    assert fast[0] < slow[0]
    np.testing.assert_allclose(half, fast, atol=1e-12)  # 0.5 x 2 m/s is 1 m/s


@pytest.mark.parametrize("swing", [Side.LEFT, Side.RIGHT])
def test_the_legs_targets_put_the_swing_ankle_where_asked(rest_state, swing) -> None:
    """Forward kinematics of the targets on the character: the swing ankle lands on the IK's
    target (to the rounding of the link lengths) and the swing foot is level."""
    model, state = rest_state
    hip = state.link_frame_positions_in_world_m[model.link_index(f"{swing.value}_hip")]
    target = hip + np.array([0.15, 0.05 if swing is Side.LEFT else -0.05, -0.75])
    pelvis = Rotation.from_quat(state.root_orientation_in_world_xyzw)
    # the shank as the targets will put it: the IK's thigh turned by its knee
    thigh, knee_rad = leg_ik(hip, target)
    shank = thigh * Rotation.from_rotvec([0.0, 0.0, knee_rad])
    joints = walker_leg_joint_targets(
        WalkerLegsConfig(), swing, target, hip, pelvis, shank, heading_rad=0.0
    )
    pose = {**state.joint_positions, **joints}
    positions, names = posed_link_positions_m(
        [state.root_position_in_world_m], [state.root_orientation_in_world_xyzw], [pose]
    )
    ankle = positions[0, names.index(f"{swing.value}_ankle")]
    np.testing.assert_allclose(ankle, target, atol=2e-3)
    foot = pelvis * Rotation.from_quat(joints[f"{swing.value}_hip"])
    foot = foot * Rotation.from_rotvec([0.0, 0.0, knee_rad])
    foot = foot * Rotation.from_quat(joints[f"{swing.value}_ankle"])
    assert (foot * URDF_TO_WORLD.inv()).magnitude() == pytest.approx(0.0, abs=1e-9)
    stance = swing.other.value
    np.testing.assert_allclose(joints[f"{stance}_knee"], [WalkerLegsConfig().stance_knee_rad])
    np.testing.assert_allclose(joints[f"{stance}_ankle"], [0.0, 0.0, 0.0, 1.0])
    assert set(joints) == {
        f"{swing.value}_hip",
        f"{swing.value}_knee",
        f"{swing.value}_ankle",
        f"{stance}_knee",
        f"{stance}_ankle",
    }


def test_the_leg_forward_of_a_plane_normal_by_hand() -> None:
    hip, ankle = np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, 0.2])
    np.testing.assert_allclose(
        leg_forward_from_plane_normal(hip, ankle, [0.0, 1.0, 0.0]), [1, 0, 0]
    )
    # N turned 11.3 deg clockwise (0.2, 1, 0): (0, 0, -1) x N is (1, -0.2, 0), normalised.
    tilted = np.array([0.2, 1.0, 0.0]) / math.hypot(0.2, 1.0)
    np.testing.assert_allclose(
        leg_forward_from_plane_normal(hip, ankle, tilted), np.array([1.0, -0.2, 0.0]) / 1.0198039
    )
    assert leg_forward_from_plane_normal(hip, ankle, [0.0, 0.0, 1.0]) is None  # along the leg


@pytest.mark.parametrize("swing", [Side.LEFT, Side.RIGHT])
def test_the_swing_leg_takes_the_operators_plane_and_twist(rest_state, swing) -> None:
    """With the operator's N turned 20 deg to the right of the heading's left axis and T 0.3
    rad: forward kinematics of the targets put the knee in the plane of the hip-ankle line and
    N's forward, the ankle on its target, and the foot level, its toes 0.3 rad left of that
    forward."""
    model, state = rest_state
    hip = state.link_frame_positions_in_world_m[model.link_index(f"{swing.value}_hip")]
    target = hip + np.array([0.15, 0.05 if swing is Side.LEFT else -0.05, -0.75])
    normal = Rotation.from_rotvec([0.0, 0.0, math.radians(-20)]).apply([0.0, 1.0, 0.0])
    forward = leg_forward_from_plane_normal(hip, target, normal)
    pelvis = Rotation.from_quat(state.root_orientation_in_world_xyzw)
    thigh, knee_rad = leg_ik(hip, target, forward)
    shank = thigh * Rotation.from_rotvec([0.0, 0.0, knee_rad])
    joints = walker_leg_joint_targets(
        WalkerLegsConfig(), swing, target, hip, pelvis, shank, 0.0, normal, 0.3
    )
    pose = {**state.joint_positions, **joints}
    positions, names = posed_link_positions_m(
        [state.root_position_in_world_m], [state.root_orientation_in_world_xyzw], [pose]
    )
    knee = positions[0, names.index(f"{swing.value}_knee")]
    ankle = positions[0, names.index(f"{swing.value}_ankle")]
    np.testing.assert_allclose(ankle, target, atol=2e-3)
    plane_normal = np.cross(target - hip, forward)
    plane_normal /= np.linalg.norm(plane_normal)
    assert abs((knee - hip) @ plane_normal) < 2e-3
    assert (knee - hip) @ forward > 0  # bent towards the plane's forward
    foot = pelvis * Rotation.from_quat(joints[f"{swing.value}_hip"])
    foot = foot * Rotation.from_rotvec([0.0, 0.0, knee_rad])
    foot = foot * Rotation.from_quat(joints[f"{swing.value}_ankle"])
    expected = Rotation.from_rotvec([0.0, 0.0, math.atan2(forward[1], forward[0]) + 0.3])
    assert (foot * URDF_TO_WORLD.inv() * expected.inv()).magnitude() == pytest.approx(0.0, abs=1e-9)


def test_the_stance_clock_reports_each_ended_state_and_whether_it_was_seen_whole() -> None:
    clock = OperatorStanceClock()
    assert clock.update(LS, 1.0) is None  # the first state, seen from its middle
    assert clock.lasted_s(1.25) == pytest.approx(0.25)
    assert clock.update(LS, 1.3) is None
    assert clock.update(DS, 1.5) == (LS, pytest.approx(0.5), False)
    assert clock.update(RS, 1.6) == (DS, pytest.approx(0.1), True)
    assert clock.update(DS, 2.05) == (RS, pytest.approx(0.45), True)
    assert clock.state is DS and clock.lasted_s(2.1) == pytest.approx(0.05)


def test_steady_steps_count_alternating_walking_stances() -> None:
    """DS, then LS 0.5 s, DS 0.1 s, RS 0.5 s, DS 0.1 s, LS 0.5 s: three steady steps, each
    counted when it ends; then the same foot again, a too-short single stance, and a double
    stance past 0.4 s each start the count again."""
    steps = SteadyOperatorSteps()
    timeline = [(0.0, DS), (1.0, LS), (1.5, DS), (1.6, RS), (2.1, DS), (2.2, LS), (2.7, DS)]
    counts = [steps.update(state, t) for t, state in timeline]
    assert counts == [0, 0, 1, 1, 2, 2, 3]
    assert steps.update(DS, 2.8) == 3  # 0.1 s into the double stance
    assert steps.update(LS, 2.8) == 3
    assert steps.update(DS, 3.3) == 0  # the left foot again
    assert [steps.update(RS, 3.4), steps.update(DS, 3.9)] == [0, 1]
    assert steps.update(DS, 4.35) == 0  # that double stance outlasted 0.4 s
    assert [steps.update(LS, 4.5), steps.update(DS, 4.6)] == [0, 0]  # 0.1 s: not a step


def test_a_double_stance_bends_both_knees_and_rests_both_ankles() -> None:
    joints = walker_double_stance_joint_targets(WalkerLegsConfig(stance_knee_rad=-0.2))
    assert set(joints) == {"left_knee", "right_knee", "left_ankle", "right_ankle"}
    np.testing.assert_allclose(joints["left_knee"], [-0.2])
    np.testing.assert_allclose(joints["right_ankle"], [0.0, 0.0, 0.0, 1.0])


def test_the_walker_lifts_with_the_operator_and_lands_on_its_first_late_touch() -> None:
    timing = WalkerStanceTiming(min_single_stance_s=0.2)
    down = {"left": True, "right": True}
    up_left = {"left": False, "right": True}
    assert timing.update(DS, down, 0.0) is DS
    assert timing.update(RS, down, 0.1) is RS  # the operator lifts the left foot: at once
    assert timing.update(RS, up_left, 0.2) is RS
    assert timing.update(DS, down, 0.25) is RS  # touched 0.15 s after lifting: too soon
    assert timing.update(DS, up_left, 0.35) is RS
    assert timing.update(DS, down, 0.4) is DS  # landed
    assert timing.update(DS, down, 0.5) is DS  # until the operator's next lift-off
    assert timing.update(LS, down, 0.6) is LS
    # the operator already on the other foot: the walker's swing still ends by its touch
    assert timing.update(RS, {"left": True, "right": False}, 0.7) is LS
    assert timing.update(RS, down, 0.9) is DS
    assert timing.update(RS, down, 0.92) is RS


def test_a_walker_on_one_leg_too_long_lands_and_waits_for_the_operators_next_step() -> None:
    """With max_single_stance_s (0.6 s) a frozen operator (an input dropout keeps the last
    frame) no longer keeps the walker on one leg; it lifts again only on the operator's next
    lift-off, not on the stance it cut short."""
    timing = WalkerStanceTiming(min_single_stance_s=0.2, max_single_stance_s=0.6)
    down = {"left": True, "right": True}
    up_left = {"left": False, "right": True}
    assert timing.update(RS, up_left, 0.0) is RS
    assert timing.update(RS, up_left, 0.55) is RS
    assert timing.update(RS, down, 0.58) is RS  # touched before 0.6 s: still swinging
    assert timing.update(RS, down, 0.61) is DS  # the operator still on one leg: landed
    assert timing.update(RS, down, 0.9) is DS  # no lift on the same single stance
    assert timing.update(DS, down, 1.0) is DS
    assert timing.update(RS, down, 1.1) is RS  # the operator's next lift-off
    never = WalkerStanceTiming(min_single_stance_s=0.2)  # 0: waits for the operator
    never.update(RS, up_left, 0.0)
    assert never.update(RS, down, 5.0) is RS


def test_a_walker_landing_in_the_operators_next_single_stance_lifts_again_for_it() -> None:
    """The operator lands (DS at 0.3 s) and lifts the same foot again (RS at 0.35 s, a kick
    right after a step) while the walker's foot is still in the air: its touch at 0.5 s lands
    it, although the operator is on one leg, and the next tick lifts it for that new single
    stance. Without the operator's landing the same touch would not end the swing (above)."""
    timing = WalkerStanceTiming(min_single_stance_s=0.2, max_single_stance_s=0.6)
    down = {"left": True, "right": True}
    up_left = {"left": False, "right": True}
    assert timing.update(RS, up_left, 0.0) is RS
    assert timing.update(DS, up_left, 0.3) is RS  # the operator lands; the walker's foot is up
    assert timing.update(RS, up_left, 0.35) is RS  # and lifts again
    assert timing.update(RS, down, 0.5) is DS  # the touch lands the walker's step
    assert timing.update(RS, down, 0.51) is RS  # and the new single stance lifts it again


def test_a_walker_lifts_only_with_its_capture_point_near_the_stance_foot() -> None:
    """With max_lift_off_capture_offset_m (0.12 m) the operator's lift-off lifts the walker's
    foot only while the capture point is that near to being over the coming stance foot:
    until then it stays in double stance, and it lifts later in the same single stance once
    the capture point comes over. The offsets are asked for only at a lift-off."""
    timing = WalkerStanceTiming(min_single_stance_s=0.2, max_lift_off_capture_offset_m=0.12)
    down = {"left": True, "right": True}
    asked: list[float] = []

    def offsets(left_m: float, right_m: float):
        def off_feet() -> dict[Side, float]:
            asked.append(left_m)
            return {Side.LEFT: left_m, Side.RIGHT: right_m}

        return off_feet

    assert timing.update(DS, down, 0.0, offsets(0.3, 0.3)) is DS
    assert asked == []  # no lift-off asked for
    # LS: the right foot would lift with the left one as the stance, 0.28 m off: wait
    assert timing.update(LS, down, 0.1, offsets(0.28, 0.01)) is DS
    assert timing.update(LS, down, 0.2, offsets(0.121, 0.01)) is DS
    assert timing.update(LS, down, 0.3, offsets(0.12, 0.01)) is LS  # at the limit: lifts
    assert asked == [0.28, 0.121, 0.12]
    gateless = WalkerStanceTiming(min_single_stance_s=0.2)
    assert gateless.update(LS, down, 0.0) is LS  # off: no offsets needed
    with pytest.raises(ValueError, match="capture_point_off_feet_m"):
        WalkerStanceTiming(0.2, max_lift_off_capture_offset_m=0.1).update(LS, down, 0.0)


def test_the_forward_speed_is_the_velocity_along_the_heading() -> None:
    # heading 90 deg: forward is +y; (0.3, 0.8, -0.5) m/s has 0.8 m/s along it
    assert forward_speed_m_per_s(np.pi / 2, np.array([0.3, 0.8, -0.5])) == pytest.approx(0.8)
    # heading 180 deg: forward is -x
    assert forward_speed_m_per_s(np.pi, np.array([0.3, 0.8, 0.0])) == pytest.approx(-0.3)


def test_walker_legs_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="single_stance_s"):
        WalkerLegsConfig(single_stance_s=0.0)
    with pytest.raises(ValueError, match="min_step_width_m"):
        WalkerLegsConfig(min_step_width_m=0.5, max_step_width_m=0.4)
    with pytest.raises(ValueError, match="stance_knee_rad"):
        WalkerLegsConfig(stance_knee_rad=0.1)
    with pytest.raises(ValueError, match="speed_scale"):
        WalkerLegsConfig(speed_scale=-1.0)
    with pytest.raises(ValueError, match="max_lift_off_capture_offset_m"):
        WalkerLegsConfig(max_lift_off_capture_offset_m=-0.1)
    with pytest.raises(ValueError, match="leg_targets"):
        MotionConfig(leg_targets="robot")


def test_the_ankle_torque_that_puts_the_pressure_at_an_offset_balances_the_foot() -> None:
    # d = (0.02, -0.01) m under 400 N: tau = (-d_y N, d_x N, 0) = (4, 8, 0) N m, and the
    # foot's moment about its ankle, tau + d x (0, 0, N), is zero.
    torque = ankle_cop_torque_on_foot_in_world_nm(np.array([0.02, -0.01]), 400.0)
    np.testing.assert_allclose(torque, [4.0, 8.0, 0.0])
    np.testing.assert_allclose(torque + np.cross([0.02, -0.01, 0.0], [0.0, 0.0, 400.0]), 0.0)


def test_the_nominal_capture_point_starts_ahead_and_inside_and_grows() -> None:
    config = WalkerLegsConfig(single_stance_s=0.5, double_stance_s=0.1, step_width_m=0.2)
    tc = config.time_constant_s(9.8)
    start = nominal_capture_point_from_stance_ankle_m(config, "right", 0.0, 0.6, 9.8)
    np.testing.assert_allclose(
        start, -steady_foot_offset_from_capture_point_m("right", 0.6, tc, 0.2, 0.6)
    )
    assert start[0] > 0 and start[1] > 0  # ahead of the right ankle, and to its left (inside)
    later = nominal_capture_point_from_stance_ankle_m(config, "right", 0.3, 0.6, 9.8)
    np.testing.assert_allclose(later, start * math.exp(0.3 / tc))
    capped = nominal_capture_point_from_stance_ankle_m(config, "right", 0.9, 0.6, 9.8)
    np.testing.assert_allclose(capped, start * math.exp(0.5 / tc))


def _ankle_strategy(config, com_velocity, heading=0.0):
    return ankle_strategy_torque_in_world_nm(
        config,
        "right",
        0.0,
        np.array([0.0, -0.1, 0.05]),
        np.array([0.0, -0.1, 0.87]),
        np.array(com_velocity),
        heading,
        0.0,
        441.0,
        9.8,
    )


def test_the_ankle_strategy_moves_the_pressure_after_the_capture_points_error() -> None:
    config = WalkerLegsConfig(step_width_m=0.2, ankle_cop_gain=0.5)
    tc = config.time_constant_s(9.8)
    nominal = nominal_capture_point_from_stance_ankle_m(config, "right", 0.0, 0.0, 9.8)
    # the COM moving so that the capture point is on its nominal place: no torque
    on_plan = np.array([nominal[0], nominal[1], 0.0]) / tc
    np.testing.assert_allclose(_ankle_strategy(config, on_plan), 0.0, atol=1e-12)
    # 4 cm further ahead: the pressure 2 cm forward, tau_y = 0.02 x 441 N
    ahead = on_plan + np.array([0.04, 0.0, 0.0]) / tc
    np.testing.assert_allclose(_ankle_strategy(config, ahead), [0.0, 0.02 * 441.0, 0.0], atol=1e-9)
    # far ahead and to the left: held at the limits, 9 cm forward and 3 cm to the left
    far = on_plan + np.array([1.0, 1.0, 0.0]) / tc
    np.testing.assert_allclose(
        _ankle_strategy(config, far), [-0.03 * 441.0, 0.09 * 441.0, 0.0], atol=1e-9
    )
    # off: no torque
    assert not _ankle_strategy(WalkerLegsConfig(step_width_m=0.2), far).any()


def test_the_gait_velocity_is_the_asked_speed_along_the_heading():
    """Heading 90 deg (world +y), the operator at (0.3, 1.0) m/s: its forward speed is 1.0 m/s,
    the gait's 0.25 of it along +y; backwards the speed is clipped at 0, fast at the max."""
    config = WalkerLegsConfig(speed_scale=0.25, max_speed_m_per_s=1.0)
    velocity = walker_gait_velocity_in_world_m_per_s(config, math.pi / 2, np.array([0.3, 1.0, 0.2]))
    np.testing.assert_allclose(velocity, [0.0, 0.25, 0.0], atol=1e-12)
    backwards = walker_gait_velocity_in_world_m_per_s(config, 0.0, np.array([-1.0, 0.0, 0.0]))
    np.testing.assert_array_equal(backwards, np.zeros(3))
    fast = walker_gait_velocity_in_world_m_per_s(config, 0.0, np.array([8.0, 0.0, 0.0]))
    np.testing.assert_allclose(fast, [1.0, 0.0, 0.0])


def test_the_operator_step_timing_follows_its_whole_stances_within_range():
    """Each accepted stance moves the estimate half way (gain 0.5)."""
    timing = OperatorStepTiming(0.5, 0.14, 0.5)
    schedule = [(0.0, LS), (0.3, DS), (0.42, RS), (0.82, DS), (0.83, LS), (1.9, DS), (1.95, RS)]
    seen = [timing.update(state, time_s) for time_s, state in schedule]
    assert seen[1] == (0.5, 0.14)  # the first single stance was seen from its middle
    assert seen[2] == pytest.approx((0.5, 0.13))  # a 0.12 s double stance
    assert seen[3] == pytest.approx((0.45, 0.13))  # a 0.40 s single stance
    assert seen[4] == pytest.approx((0.45, 0.13))  # a 0.01 s double stance: a glitch
    assert seen[5] == pytest.approx((0.45, 0.13))  # a 1.07 s single stance: not a step
    assert seen[6] == pytest.approx((0.45, 0.09))  # a 0.05 s double stance
    assert timing.update(RS, 2.2) == seen[6]  # no change without a transition
