"""The motion stage on the real character: section 5.3's legs land where they were asked."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.body.links import link_lengths_m
from styleteleop.capture.frame import Recording
from styleteleop.capture.joints import Joint
from styleteleop.capture.virtual_body import VirtualHumanBody
from styleteleop.motion.balance import BalanceStrategyConfig, root_orientation_from_heading_xyzw
from styleteleop.motion.features import extract_style_features
from styleteleop.motion.geometry import Side
from styleteleop.motion.interpolation import smoothstep
from styleteleop.motion.lower_body import LegTarget, LowerBodyPose, optimise_lower_body_pose
from styleteleop.motion.pose import hip_position_in_world_m, solve_leg_ik
from styleteleop.motion.stage import (
    LEG_JOINT_NAMES,
    MotionConfig,
    MotionStage,
    character_lower_body_geometry,
    com_over_ankle_in_world_m,
    held_while_planted,
    lift_off_offset_remaining_m,
    lower_body_joint_positions,
    rotate_points,
    velocity_over_window_m_per_s,
)
from styleteleop.motion.stance import StanceState
from styleteleop.motion.walker_legs import (
    ANKLE_HEIGHT_M,
    WalkerLegsConfig,
    steady_walk_speed_scale_now,
    walker_leg_joint_targets,
)
from styleteleop.processing.joint_map import character_root_orientation
from styleteleop.processing.stage import stage_for_recording, virtual_operator_neutral_frame
from styleteleop.sim.character import Character, root_heading_rad
from styleteleop.sim.clock import RateClock
from styleteleop.sim.kinematics import posed_link_positions_m
from styleteleop.sim.world import World


@pytest.fixture(scope="module")
def rest_state():
    with World() as world:
        character = Character(world)
        return character.model, character.read_state()


def test_leg_geometry_is_measured_on_the_character(rest_state) -> None:
    model, state = rest_state
    geometry = character_lower_body_geometry(state, model)
    for side in Side:
        leg = geometry.leg(side)
        assert 0.35 < leg.thigh_length_m < 0.50
        assert 0.35 < leg.shank_length_m < 0.50
        assert 0.03 < leg.ankle_height_m < 0.15
    # Left is +y in the pelvis frame, right is -y.
    assert geometry.left.hip_offset_in_pelvis_m[1] > 0 > geometry.right.hip_offset_in_pelvis_m[1]


@pytest.mark.parametrize("heading_deg", [0.0, 35.0])
def test_leg_ik_targets_reach_the_character_ankles(rest_state, heading_deg: float) -> None:
    """IK in the motion conventions, converted to PyBullet joints, FK on the real URDF."""
    model, state = rest_state
    geometry = character_lower_body_geometry(state, model)
    pelvis_position = np.array([0.2, -0.1, 0.85])
    pelvis = Rotation.from_rotvec([0.0, 0.0, np.radians(heading_deg)])
    forward, left = pelvis.apply([1.0, 0.0, 0.0]), pelvis.apply([0.0, 1.0, 0.0])
    targets = {}
    legs = {}
    for side, ahead_m in ((Side.LEFT, 0.15), (Side.RIGHT, -0.10)):
        hip = hip_position_in_world_m(pelvis_position, pelvis.as_quat(), geometry.leg(side))
        target = hip + ahead_m * forward + np.array([0.0, 0.0, -0.72])
        solution = solve_leg_ik(
            hip,
            target,
            pelvis.as_quat(),
            left,
            geometry.leg(side).thigh_length_m,
            geometry.leg(side).shank_length_m,
        )
        assert solution.reached
        targets[side] = target
        legs[side] = LegTarget(
            hip_rotation_in_pelvis_xyzw=solution.hip_rotation_in_pelvis_xyzw,
            knee_flexion_rad=solution.knee_flexion_rad,
            ankle_rotation_xyzw=np.array([0.0, 0.0, 0.0, 1.0]),
            ankle_target_in_world_m=target,
            reached=True,
        )
    lower = LowerBodyPose(pelvis_position, pelvis.as_quat(), legs[Side.LEFT], legs[Side.RIGHT])
    joints = lower_body_joint_positions(lower)
    assert joints["left_knee"][0] < 0, "the URDF knee bends forward with a negative angle"
    root_com = pelvis_position  # the geometry's pelvis point is the root link's COM
    posed, names = posed_link_positions_m(
        [root_com], [character_root_orientation(pelvis).as_quat()], [joints]
    )
    for side in Side:
        ankle = posed[0, names.index(LEG_JOINT_NAMES[side][2])]
        np.testing.assert_allclose(ankle, targets[side], atol=1e-6)


@pytest.mark.parametrize("stature_m", [1.55, 1.75, 1.95])
def test_a_standing_operator_maps_to_the_standing_character(rest_state, stature_m: float) -> None:
    """Eq 9 on leg lengths: a straight-legged operator of any stature gives the character's own
    standing pelvis height and straight legs (on statures, 1.75 m gave 8.5 cm lower and 60 deg
    knees, and the character sank until it fell)."""
    model, state = rest_state
    geometry = character_lower_body_geometry(state, model)
    frame = virtual_operator_neutral_frame(VirtualHumanBody(stature_m))
    lengths = link_lengths_m(frame)
    operator_leg_m = 0.5 * sum(
        lengths[f"{s}_hip"] + lengths[f"{s}_knee"] for s in ("left", "right")
    )
    positions = frame.positions_in_world_m
    features = extract_style_features(positions, positions[Joint.PELVIS])
    ankles = {
        side: state.link_frame_positions_in_world_m[model.link_index(names[2])]
        for side, names in LEG_JOINT_NAMES.items()
    }
    lower = optimise_lower_body_pose(
        StanceState.DOUBLE_STANCE,
        positions,
        features,
        operator_leg_m,
        geometry,
        ankles,
        0.0,
        root_orientation_from_heading_xyzw(features.heading_rad),
    )
    assert lower.pelvis_position_in_world_m[2] == pytest.approx(
        state.root_position_in_world_m[2], abs=1e-3
    )
    for side in Side:
        assert lower.leg(side).knee_flexion_rad < np.radians(3.0)


def test_a_planted_foot_keeps_its_ankle_and_a_swing_foot_is_read_afresh() -> None:
    planted = {Side.LEFT: np.array([0.0, 0.09, 0.05]), Side.RIGHT: np.array([0.0, -0.09, 0.05])}
    slipped = {Side.LEFT: np.array([0.02, 0.15, 0.05]), Side.RIGHT: np.array([0.3, -0.1, 0.2])}
    # Left stance: the left foot stays where it was planted, the swing right foot is current.
    ankles = held_while_planted(planted, slipped, StanceState.LEFT_STANCE)
    np.testing.assert_array_equal(ankles[Side.LEFT], planted[Side.LEFT])
    np.testing.assert_array_equal(ankles[Side.RIGHT], slipped[Side.RIGHT])
    # A foot landing this tick (nothing planted yet) is planted where it is.
    ankles = held_while_planted(
        {Side.LEFT: planted[Side.LEFT], Side.RIGHT: None}, slipped, StanceState.DOUBLE_STANCE
    )
    np.testing.assert_array_equal(ankles[Side.LEFT], planted[Side.LEFT])
    np.testing.assert_array_equal(ankles[Side.RIGHT], slipped[Side.RIGHT])


def test_velocity_over_window_uses_the_actual_sample_times() -> None:
    times = np.array([0.0, 0.0075, 0.0150, 0.0233])  # uneven, as ticks 4 or 5 steps apart
    positions = np.outer(times, [0.4, -0.2, 0.0]) + [1.0, 2.0, 0.9]
    np.testing.assert_allclose(velocity_over_window_m_per_s(times, positions), [0.4, -0.2, 0.0])
    np.testing.assert_array_equal(velocity_over_window_m_per_s(times[:1], positions[:1]), 0.0)


def neutral_reference(model):
    """The processed reference of the 1.75 m virtual operator standing in its neutral pose."""
    frame = virtual_operator_neutral_frame(VirtualHumanBody(1.75))
    recording = Recording(
        "test:neutral", "deepmimic-clip", (frame,), metadata={"operator_height_m": 1.75}
    )
    processing = stage_for_recording(recording, model)
    processing.push(frame)
    return processing.sample(0.0)


def left_foot_lifting(model, state):
    """The neutral operator with the left foot 0.2 m up, and the character moving its COM
    towards the right ankle just fast enough for its capture point to be over it (so the
    capture-point lift-off lets the left foot lift at once): (reference, moving state)."""
    reference = neutral_reference(model)
    positions = np.array(reference.joint_positions_in_world_m)
    positions[Joint.ANKLE_LEFT, 2] += 0.2
    right_ankle = state.link_frame_positions_in_world_m[model.link_index("right_ankle")]
    com = state.com_position_in_world_m
    velocity = np.array([0.0, (right_ankle[1] - com[1]) * np.sqrt(9.8 / com[2]), 0.0])
    moving = dataclasses.replace(state, com_velocity_in_world_m_per_s=velocity)
    return dataclasses.replace(reference, joint_positions_in_world_m=positions), moving


def test_the_com_velocity_target_is_the_operator_velocity_on_uneven_ticks(rest_state) -> None:
    """A COM moving at a constant 0.3 m/s, sampled on the loop's real tick times (4 or 5
    physics steps apart), gives a constant target h_C/h_H * 0.3 m/s on every tick once the
    window is full (a fixed 1/133 s period gave 0.3 * 600/133/4 or /5: 13 % high or 10 % low)."""
    model, state = rest_state
    reference = neutral_reference(model)
    config = MotionConfig(engage_s=0.0)
    stage = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config)
    clock = RateClock(physics_hz=600, control_hz=133.0)
    speed = np.array([0.3, 0.0, 0.0])
    gaps = set()
    previous_s = None
    for tick in range(40):
        time_s = clock.step_of_tick(tick) / 600.0
        if previous_s is not None:
            gaps.add(round((time_s - previous_s) * 600))
        previous_s = time_s
        moved = dataclasses.replace(
            reference,
            time_s=time_s,
            com_position_in_world_m=reference.com_position_in_world_m + speed * time_s,
        )
        output = stage.update(moved, state)
        if time_s >= config.com_velocity_window_s:
            np.testing.assert_allclose(
                output.targets.com_velocity_in_world_m_per_s,
                stage._com_height_ratio * speed,
                atol=1e-9,
            )
    assert gaps == {4, 5}


def _stage_with_support_offset(model, state, ahead_m: float):
    """(stage, output) after one update on the neutral operator (the operator's features the
    COM target reads), with `com_support_ahead_of_ankle_m` = ``ahead_m``."""
    config = MotionConfig(
        engage_s=0.0, balance=BalanceStrategyConfig(com_support_ahead_of_ankle_m=ahead_m)
    )
    stage = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config)
    return stage, stage.update(neutral_reference(model), state)


def test_the_com_target_moves_ahead_of_the_ankles_by_the_support_offset(rest_state) -> None:
    """With `com_support_ahead_of_ankle_m` the double-stance COM target is the same map on
    points 0.03 m ahead of the ankles: at rest the feet face +x, so it moves 0.03 m along x."""
    model, state = rest_state
    targets = {}
    for ahead_m in (0.0, 0.03):
        _, output = _stage_with_support_offset(model, state, ahead_m)
        assert output.stance is StanceState.DOUBLE_STANCE
        targets[ahead_m] = output.targets.com_position_in_world_m
    np.testing.assert_allclose(targets[0.03] - targets[0.0], [0.03, 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize(
    ("stance", "turn_deg", "expected_shift_m"),
    [
        (StanceState.DOUBLE_STANCE, 90.0, [0.0, 0.03, 0.0]),
        (StanceState.RIGHT_STANCE, 0.0, [0.03, 0.0, 0.0]),
    ],
)
def test_the_support_offset_follows_each_foots_own_direction(
    rest_state, stance, turn_deg, expected_shift_m
) -> None:
    """The offset is taken along each support foot's own toes: both feet turned 90 deg to the
    left (their orientations only) move the double-stance target along +y. In single stance
    the shifted target still passes the sole margin along the foot (the neutral operator's
    target lies 0.015 m behind the sole's centre there, 0.045 m before the shift), so the
    shift survives the bound along x (across the foot both are held at the margin)."""
    model, state = rest_state
    turned = np.array(state.link_orientations_in_world_xyzw)
    for side in ("left", "right"):
        link = model.link_index(f"{side}_ankle")
        turned[link] = (
            Rotation.from_euler("z", turn_deg, degrees=True) * Rotation.from_quat(turned[link])
        ).as_quat()
    turned_state = dataclasses.replace(state, link_orientations_in_world_xyzw=turned)
    targets = {}
    for ahead_m in (0.0, 0.03):
        stage, _ = _stage_with_support_offset(model, state, ahead_m)
        targets[ahead_m] = stage._com_on_support(stance, turned_state)
    np.testing.assert_allclose(targets[0.03] - targets[0.0], expected_shift_m, atol=1e-9)


@pytest.mark.parametrize("count", [1, 32])
def test_rotate_points_is_scipys_apply(count):
    # Written as scipy 1.17's apply (bit-identical with it); 1e-14 for another scipy's rounding.
    rng = np.random.default_rng(count)
    for rotation in Rotation.random(50, random_state=count):
        points = rng.normal(size=(count, 3))
        np.testing.assert_allclose(
            rotate_points(rotation.as_matrix()[np.newaxis], points).reshape(count, 3),
            rotation.apply(points),
            rtol=0,
            atol=1e-14,
        )


def test_the_weight_shift_target_is_over_the_ankle_at_the_target_height() -> None:
    np.testing.assert_array_equal(
        com_over_ankle_in_world_m(np.array([0.1, 0.2, 0.9]), np.array([0.3, -0.08, 0.05])),
        [0.3, -0.08, 0.9],
    )


def test_motion_config_rejects_a_negative_weight_shift_ramp() -> None:
    with pytest.raises(ValueError, match="weight_shift_ramp_s"):
        MotionConfig(weight_shift_ramp_s=-0.1)


def test_a_lifted_operator_foot_first_ramps_the_com_target_onto_the_stance_ankle(
    rest_state,
) -> None:
    """The operator lifts the left foot; the character (standing, COM between its feet) stays
    in DS and its COM target slides by smoothstep(t / ramp) onto the right ankle."""
    model, state = rest_state
    reference = neutral_reference(model)
    positions = np.array(reference.joint_positions_in_world_m)
    positions[Joint.ANKLE_LEFT, 2] += 0.2
    period_s = 1.0 / 133.0
    config = MotionConfig(engage_s=0.0, weight_shift_ramp_s=0.1)
    stage = MotionStage(model, state, 1.75, 0.85, period_s, config)
    right_ankle = state.link_frame_positions_in_world_m[model.link_index("right_ankle")]
    start = None
    for tick in range(20):
        lifted = dataclasses.replace(
            reference, time_s=tick * period_s, joint_positions_in_world_m=positions
        )
        output = stage.update(lifted, state)
        assert output.stance is StanceState.DOUBLE_STANCE
        assert output.operator_stance is StanceState.RIGHT_STANCE
        assert output.shifting_weight_to is StanceState.RIGHT_STANCE
        target = output.targets.com_position_in_world_m
        ramp = smoothstep((tick + 1) * period_s / 0.1)  # the shift's first tick counts
        if start is None:  # target = start + ramp (ankle - start), solved for start
            start = (target - ramp * right_ankle) / (1 - ramp)
            assert abs(start[1] - right_ankle[1]) > 0.05  # it starts between the feet
        np.testing.assert_allclose(
            target[:2], start[:2] + ramp * (right_ankle[:2] - start[:2]), atol=1e-12
        )
        np.testing.assert_array_equal(output.targets.com_velocity_in_world_m_per_s, 0.0)
    np.testing.assert_allclose(target[:2], right_ankle[:2], atol=1e-12)


@pytest.mark.parametrize(
    ("criterion", "lifts"), [("capture_point_over_foot", True), ("com_near_ankle", False)]
)
def test_the_lift_off_criterion_decides_when_the_swing_foot_lifts(
    rest_state, criterion: str, lifts: bool
) -> None:
    """The operator lifts the left foot; the character's COM is still between its feet but
    moves towards the right ankle just fast enough for its capture point to be over it: the
    capture-point criterion lets the left foot lift at once, the COM criterion waits."""
    model, state = rest_state
    reference = neutral_reference(model)
    positions = np.array(reference.joint_positions_in_world_m)
    positions[Joint.ANKLE_LEFT, 2] += 0.2
    right_ankle = state.link_frame_positions_in_world_m[model.link_index("right_ankle")]
    com = state.com_position_in_world_m
    omega_per_s = np.sqrt(9.8 / com[2])
    velocity = np.zeros(3)
    velocity[1] = (right_ankle[1] - com[1]) * omega_per_s
    assert abs(right_ankle[1] - com[1]) > 0.05  # the COM itself is far from the ankle
    moving = dataclasses.replace(state, com_velocity_in_world_m_per_s=velocity)
    stage = MotionStage(
        model,
        state,
        1.75,
        0.85,
        1.0 / 133.0,
        MotionConfig(engage_s=0.0, lift_off_criterion=criterion),
    )
    lifted = dataclasses.replace(reference, joint_positions_in_world_m=positions)
    output = stage.update(lifted, moving)
    assert output.operator_stance is StanceState.RIGHT_STANCE
    expected = StanceState.RIGHT_STANCE if lifts else StanceState.DOUBLE_STANCE
    assert output.stance is expected


def test_the_swing_hip_from_the_reference_replaces_only_the_swing_hip(rest_state) -> None:
    """In single stance (the lift-off set-up above) the option gives the swing hip the
    reference's own hip rotation; every other joint target is the IK's, as without it."""
    model, state = rest_state
    reference = neutral_reference(model)
    lifted, moving = left_foot_lifting(model, state)
    targets = {}
    for option in (False, True):
        config = MotionConfig(engage_s=0.0, swing_hip_from_reference=option)
        stage = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config)
        output = stage.update(lifted, moving)
        assert output.stance is StanceState.RIGHT_STANCE
        targets[option] = output.targets.joint_positions
    np.testing.assert_array_equal(
        targets[True]["left_hip"], reference.pose.joint_rotations_xyzw["left_hip"]
    )
    ik_to_reference = Rotation.from_quat(targets[False]["left_hip"]).inv() * Rotation.from_quat(
        targets[True]["left_hip"]
    )
    assert ik_to_reference.magnitude() > 1e-3  # the IK's hip differs: the option changes it
    for name in set(targets[False]) - {"left_hip"}:
        np.testing.assert_array_equal(targets[True][name], targets[False][name])


def test_a_late_swing_foot_is_landed_by_the_ik_even_with_the_swing_hip_option(rest_state) -> None:
    """The operator puts the lifted foot down while the character's is still in the air (a
    late contact, landed by `late_contact="land"`): the legs are the landing's double-stance
    IK, the option's reference hip is not used."""
    model, state = rest_state
    reference = neutral_reference(model)
    lifted, moving = left_foot_lifting(model, state)
    lifted_state = dataclasses.replace(moving, feet_in_contact={"left": False, "right": True})
    hips = {}
    for option in (False, True):
        config = MotionConfig(engage_s=0.0, swing_hip_from_reference=option)
        stage = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config)
        assert stage.update(lifted, lifted_state).stance is StanceState.RIGHT_STANCE
        down = dataclasses.replace(reference, time_s=1.0 / 133.0)  # the operator's foot down
        output = stage.update(down, lifted_state)
        assert output.holding_reference  # late: the character's left foot is still up
        hips[option] = output.targets.joint_positions["left_hip"]
    np.testing.assert_array_equal(hips[True], hips[False])
    assert (
        Rotation.from_quat(hips[True]).inv()
        * Rotation.from_quat(reference.pose.joint_rotations_xyzw["left_hip"])
    ).magnitude() > 1e-3  # and it is not the reference's hip


def test_the_lift_off_offset_is_handed_over_by_smoothstep() -> None:
    offset = np.array([0.2, -0.1])
    np.testing.assert_allclose(lift_off_offset_remaining_m(offset, 0.0, 0.3), offset)
    # smoothstep(0.5) = 0.5, smoothstep(0.25) = 0.15625: 1 - that of the offset is kept.
    np.testing.assert_allclose(lift_off_offset_remaining_m(offset, 0.15, 0.3), 0.5 * offset)
    np.testing.assert_allclose(lift_off_offset_remaining_m(offset, 0.075, 0.3), 0.84375 * offset)
    np.testing.assert_array_equal(lift_off_offset_remaining_m(offset, 0.3, 0.3), [0.0, 0.0])
    np.testing.assert_array_equal(lift_off_offset_remaining_m(offset, 1.0, 0.3), [0.0, 0.0])


def test_the_lift_off_blend_needs_a_positive_time() -> None:
    with pytest.raises(ValueError, match="blend_s"):
        lift_off_offset_remaining_m(np.zeros(2), 0.1, 0.0)
    for bad in (-0.1, math.inf, math.nan):
        with pytest.raises(ValueError, match="swing_lift_off_blend_s"):
            MotionConfig(swing_lift_off_blend_s=bad)


@pytest.mark.parametrize(
    "balance",
    [
        BalanceStrategyConfig(),
        BalanceStrategyConfig(swing_position_gain_cd=1.0, swing_velocity_gain_cv=0.5),
    ],
    ids=["no feedback", "eq 12 feedback"],
)
def test_a_swing_starts_where_the_foot_lifted_and_reaches_the_step_target(
    rest_state, balance
) -> None:
    """The operator lifts the left foot 0.3 m behind (after standing for a few ticks): 5.3's
    step target for the character's swing ankle is that far behind its stance ankle, so
    without the blend the first swing tick aims the foot well away from where it stands; with
    it the first tick aims it where it is, also when the stance foot has slipped since it was
    planted and with eq 12's shift on the target; halfway through the blend it aims halfway;
    once the blend is over the legs are the same as without it; after a double stance the
    next swing starts from where its foot is again."""
    model, state = rest_state
    reference = neutral_reference(model)
    lifted, moving = left_foot_lifting(model, state)
    positions = np.array(lifted.joint_positions_in_world_m)
    positions[Joint.ANKLE_LEFT, 0] -= 0.3
    behind = dataclasses.replace(lifted, joint_positions_in_world_m=positions)
    # The stance (right) foot 4 cm from where the standing ticks planted it.
    links = np.array(moving.link_frame_positions_in_world_m)
    links[model.link_index("right_ankle"), 0] -= 0.04
    slipped = dataclasses.replace(moving, link_frame_positions_in_world_m=links)
    standing = dataclasses.replace(state, feet_in_contact={"left": True, "right": True})
    ankle = state.link_frame_positions_in_world_m[model.link_index("left_ankle")]
    blend_s, tick_s, standing_ticks = 0.2, 1.0 / 133.0, 5
    swing_ticks = int(blend_s / tick_s) + 3

    def aimed_ankle(output):
        posed, names = posed_link_positions_m(
            [moving.root_position_in_world_m],
            [output.targets.root_orientation_in_world_xyzw],
            [output.targets.joint_positions],
        )
        return posed[0, names.index("left_ankle")]

    outputs = {}
    for blend in (0.0, blend_s):
        config = MotionConfig(engage_s=0.0, swing_lift_off_blend_s=blend, balance=balance)
        stage = MotionStage(model, state, 1.75, 0.85, tick_s, config)
        ticks, tick = [], 0
        for _ in range(2):  # two swings, each after standing
            for _ in range(standing_ticks):
                stood = stage.update(dataclasses.replace(reference, time_s=tick * tick_s), standing)
                assert stood.stance is StanceState.DOUBLE_STANCE
                tick += 1
            for swing_tick in range(swing_ticks):
                output = stage.update(
                    dataclasses.replace(behind, time_s=tick * tick_s),
                    slipped if swing_tick == 0 else moving,
                )
                assert output.stance is StanceState.RIGHT_STANCE
                ticks.append(output)
                tick += 1
        outputs[blend] = ticks
    for first in (0, swing_ticks):
        without = aimed_ankle(outputs[0.0][first])
        assert np.linalg.norm((without - ankle)[:2]) > 0.15
        np.testing.assert_allclose(aimed_ankle(outputs[blend_s][first])[:2], ankle[:2], atol=0.005)
    half = round(0.5 * blend_s / tick_s)  # smoothstep(0.5) = 0.5: halfway between the two
    np.testing.assert_allclose(
        aimed_ankle(outputs[blend_s][half])[:2],
        0.5 * (ankle[:2] + aimed_ankle(outputs[0.0][half])[:2]),
        atol=0.01,
    )
    for name, value in outputs[0.0][swing_ticks - 1].targets.joint_positions.items():
        np.testing.assert_allclose(
            outputs[blend_s][swing_ticks - 1].targets.joint_positions[name], value, atol=1e-12
        )


@pytest.mark.parametrize("swing_path", ["walker", "operator"])
def test_the_stage_gives_the_walkers_legs_in_single_stance(rest_state, swing_path) -> None:
    """`leg_targets="walker"` on the lift-off set-up of tests/motion/test_stage.py: the walker's
    timing lifts the left foot on the operator's lift-off, and the legs' targets are
    `walker_leg_joint_targets` of its first tick (the swing at its lift-off ankle). With
    ``swing_path="operator"`` that ankle is aimed higher by the operator's left ankle's 0.2 m
    lift times H_C / H_H (the legs' ratio, `MotionStage.geometry`'s leg over the operator's
    0.85 m): on the first tick the operator's weight is 1."""
    model, state = rest_state
    lifted, moving = left_foot_lifting(model, state)
    config = MotionConfig(
        engage_s=0.0, leg_targets="walker", walker_legs=WalkerLegsConfig(swing_path=swing_path)
    )
    stage = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config)
    output = stage.update(lifted, moving)
    assert output.stance is StanceState.RIGHT_STANCE
    assert output.targets.stance is StanceState.RIGHT_STANCE
    joints = output.targets.joint_positions
    ankle = moving.link_frame_positions_in_world_m[model.link_index("left_ankle")]
    heading = output.features.heading_rad  # the filter starts at the operator's H
    positions = lifted.joint_positions_in_world_m
    lift_m = positions[Joint.ANKLE_LEFT][2] - positions[Joint.ANKLE_RIGHT][2]
    assert lift_m == pytest.approx(0.2)
    height = ANKLE_HEIGHT_M
    if swing_path == "operator":
        height += stage.geometry.leg_length_m / 0.85 * lift_m
    expected = walker_leg_joint_targets(
        config.walker_legs,
        Side.LEFT,
        np.array([ankle[0], ankle[1], height]),
        moving.link_frame_positions_in_world_m[model.link_index("left_hip")],
        Rotation.from_quat(moving.root_orientation_in_world_xyzw),
        Rotation.from_quat(moving.link_orientations_in_world_xyzw[model.link_index("left_knee")]),
        heading,
    )
    for name, value in expected.items():
        np.testing.assert_allclose(joints[name], value, atol=1e-12)


def test_the_stages_walker_lifts_only_with_the_capture_point_near_the_stance_foot(
    rest_state,
) -> None:
    """The lift-off set-up's character, held still, has its COM midway between the ankles:
    its capture point is the COM, 0.085 m sideways of the coming (right) stance ankle. With
    `max_lift_off_capture_offset_m` 0.07 the operator's lift-off leaves the walker in double
    stance; with 0.10 it lifts the left foot."""
    model, state = rest_state
    lifted, moving = left_foot_lifting(model, state)
    moving = dataclasses.replace(moving, com_velocity_in_world_m_per_s=np.zeros(3))
    com = moving.com_position_in_world_m
    ankle = moving.link_frame_positions_in_world_m[model.link_index("right_ankle")]
    assert abs(com[1] - ankle[1]) == pytest.approx(0.085, abs=0.003)
    for limit_m, expected in ((0.07, StanceState.DOUBLE_STANCE), (0.10, StanceState.RIGHT_STANCE)):
        config = MotionConfig(
            engage_s=0.0,
            leg_targets="walker",
            walker_legs=WalkerLegsConfig(max_lift_off_capture_offset_m=limit_m),
        )
        stage = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config)
        assert stage.update(lifted, moving).stance is expected


def turned_in_place(reference, angle_rad: float):
    """The reference turned ``angle_rad`` about the vertical through its pelvis, one tick on."""
    pelvis = np.array(reference.joint_positions_in_world_m[Joint.PELVIS])
    pelvis[2] = 0.0
    turn = Rotation.from_rotvec([0.0, 0.0, angle_rad])

    def turned(points: np.ndarray) -> np.ndarray:
        return turn.apply(np.asarray(points) - pelvis) + pelvis

    return dataclasses.replace(
        reference,
        joint_positions_in_world_m=turned(reference.joint_positions_in_world_m),
        com_position_in_world_m=turned(reference.com_position_in_world_m),
        time_s=reference.time_s + 1.0 / 133.0,
    )


def walker_turning_in_place(rest_state, angle_rad: float, **walker_legs):
    """A walker stage's outputs for the neutral operator, then for it turned ``angle_rad`` in
    place (`turned_in_place`), with these `WalkerLegsConfig` fields."""
    model, state = rest_state
    reference = neutral_reference(model)
    config = MotionConfig(
        engage_s=0.0, leg_targets="walker", walker_legs=WalkerLegsConfig(**walker_legs)
    )
    stage = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config)
    first = stage.update(reference, state)
    return first, stage.update(turned_in_place(reference, angle_rad), state)


def test_the_walkers_hips_can_follow_the_operators_heading(rest_state) -> None:
    """The neutral operator turns 90 deg in place, on both feet, after the first tick: the
    walker's heading filter (time constant 1 s) has hardly moved, and relative to its pelvis
    the hip targets twist each thigh by about 90 deg about its own (URDF y) axis. With
    `hips_from_operator_heading` the legs are solved for a pelvis at the operator's H and
    the twist stays under 5 deg."""
    twists = {}
    for follow in (False, True):
        _, output = walker_turning_in_place(
            rest_state, np.pi / 2, hips_from_operator_heading=follow
        )
        assert output.stance is StanceState.DOUBLE_STANCE
        assert output.features.heading_rad == pytest.approx(np.pi / 2, abs=0.01)
        twists[follow] = [
            abs(Rotation.from_quat(output.targets.joint_positions[hip]).as_rotvec()[1])
            for hip in ("left_hip", "right_hip")
        ]
    assert all(np.radians(80) < twist < np.radians(100) for twist in twists[False])
    assert all(twist < np.radians(5) for twist in twists[True])


def test_the_walkers_root_can_follow_the_operators_heading(rest_state) -> None:
    """The operator turns 30 deg in place after the first tick: the root's target heading is
    the walker's low-passed one (1 s: 0.75 % of the way in a 7.5 ms tick), or with
    `root_heading_from_operator_within_rad` the operator's H within that of it."""
    heading = {}
    for within_deg in (0.0, 10.0, np.inf):
        first, output = walker_turning_in_place(
            rest_state, np.radians(30), root_heading_from_operator_within_rad=np.radians(within_deg)
        )
        start = first.features.heading_rad
        assert output.features.heading_rad - start == pytest.approx(np.radians(30), abs=1e-6)
        turned = root_heading_rad(output.targets.root_orientation_in_world_xyzw) - start
        heading[within_deg] = np.degrees(turned)
    gait_deg = 30 * (1.0 / 133.0) / (1.0 + 1.0 / 133.0)
    assert heading[0.0] == pytest.approx(gait_deg, abs=1e-3)
    assert heading[10.0] == pytest.approx(gait_deg + 10.0, abs=1e-3)
    assert heading[np.inf] == pytest.approx(30.0, abs=1e-3)


def test_the_walkers_ankle_strategy_reaches_the_targets_in_single_stance_only(rest_state) -> None:
    model, state = rest_state
    lifted, moving = left_foot_lifting(model, state)
    torques = {}
    for gain in (0.0, 0.5):
        config = MotionConfig(
            engage_s=0.0, leg_targets="walker", walker_legs=WalkerLegsConfig(ankle_cop_gain=gain)
        )
        stage = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config)
        torques[gain] = stage.update(lifted, moving).targets.stance_ankle_torques_in_world_nm
        # the operator standing on both feet: a double stance, no torque
        standing = MotionStage(model, state, 1.75, 0.85, 1.0 / 133.0, config).update(
            neutral_reference(model), state
        )
        assert standing.stance is StanceState.DOUBLE_STANCE
        assert standing.targets.stance_ankle_torques_in_world_nm is None
    assert torques[0.0] is None
    assert set(torques[0.5]) == {"right"}
    assert np.linalg.norm(torques[0.5]["right"]) > 0.1


def test_the_walker_takes_the_operators_timing_only_with_the_compensation_on(rest_state) -> None:
    """The operator stands, lifts its left foot at 0.1 s, puts it down at 0.5 s and lifts its
    right foot at 0.6 s. With `timing_from_operator` after 1 steady step: at 0.1 s the walker
    keeps its own 0.5 / 0.14 s; the whole 0.4 s single stance, its first steady step, moves
    the single stance half way (`operator_timing_gain` 0.5) to 0.45 s at 0.5 s; the 0.1 s
    double stance moves the double one to 0.12 s at 0.6 s. The ramped speed scale (1 -> 0.3
    after 1 steady step) survives that second rebuild: two low-pass ticks, not one. With the
    compensation off the walker keeps 0.5 / 0.14 s."""
    model, state = rest_state
    left_up, _ = left_foot_lifting(model, state)
    standing = neutral_reference(model)
    right = np.array(standing.joint_positions_in_world_m)
    right[Joint.ANKLE_RIGHT, 2] += 0.2
    right_up = dataclasses.replace(standing, joint_positions_in_world_m=right)
    walker = WalkerLegsConfig(
        timing_from_operator=True,
        timing_from_operator_after_steps=1,
        steady_walk_speed_scale=0.3,
        steady_walk_after_steps=1,
    )
    config = MotionConfig(engage_s=0.0, leg_targets="walker", walker_legs=walker)
    period_s = 1.0 / 133.0
    for compensation in (True, False):
        stage = MotionStage(
            model, state, 1.75, 0.85, period_s, config, use_compensation=compensation
        )
        timing = {}
        for time_s, reference in (
            (0.0, standing),
            (0.1, left_up),
            (0.5, standing),
            (0.6, right_up),
        ):
            stage.update(
                dataclasses.replace(reference, time_s=time_s),
                dataclasses.replace(state, time_s=time_s),
            )
            timing[time_s] = stage.walker_timing_s
        assert stage.fsm.operator_state is StanceState.LEFT_STANCE
        if compensation:
            assert timing[0.1] == (0.5, 0.14)
            assert timing[0.5] == pytest.approx((0.45, 0.14))
            assert timing[0.6] == pytest.approx((0.45, 0.12))
            once = steady_walk_speed_scale_now(walker, 1.0, 1, period_s)
            twice = steady_walk_speed_scale_now(walker, once, 1, period_s)
            assert stage._walker_config.speed_scale == pytest.approx(twice)
        else:
            assert set(timing.values()) == {(0.5, 0.14)}
