"""The reactive virtual operator: its leg IK, what it sees, when and how it moves."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.reactive_operator import (
    ReactiveOperator,
    ReactiveOperatorConfig,
    character_looks_falling,
    fall_direction_in_heading,
    horizontal_com_jolt_m_per_s2,
    min_jerk,
    stepping_leg,
    two_link_leg_rotations,
)
from styleteleop.capture.sensor_noise import SensorNoiseConfig
from styleteleop.capture.virtual_body import VirtualHumanBody
from styleteleop.conventions import Y_UP_TO_Z_UP
from styleteleop.sim.character import Character, CharacterState
from styleteleop.sim.world import World

CLEAN = ReactiveOperatorConfig(noise=SensorNoiseConfig.off())
FORWARD = np.array([1.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def standing_state() -> CharacterState:
    with World() as world:
        return Character(world).read_state()


def moving(state: CharacterState, velocity_m_per_s, yaw_deg: float = 0.0) -> CharacterState:
    root = Rotation.from_euler("z", yaw_deg, degrees=True) * Y_UP_TO_Z_UP
    return dataclasses.replace(
        state,
        com_velocity_in_world_m_per_s=np.asarray(velocity_m_per_s, dtype=float),
        root_orientation_in_world_xyzw=root.as_quat(),
    )


@pytest.mark.parametrize(
    "ankle", [[0.1, -0.1, 0.15], [-0.2, -0.05, 0.2], [0.0, -0.3, 0.1], [0.25, -0.1, 0.3]]
)
def test_leg_ik_puts_the_ankle_on_target_with_the_knee_forward(ankle) -> None:
    hip, thigh_m, shank_m = np.array([0.0, -0.1, 0.86]), 0.4, 0.4
    hip_rotation, knee_rad = two_link_leg_rotations(hip, np.array(ankle), thigh_m, shank_m, FORWARD)
    knee_rotation = Rotation.from_rotvec([0.0, -knee_rad, 0.0])  # about the thigh's -y
    knee = hip + hip_rotation.apply([0.0, 0.0, -thigh_m])
    reached = knee + (hip_rotation * knee_rotation).apply([0.0, 0.0, -shank_m])
    np.testing.assert_allclose(reached, ankle, atol=1e-9)
    line = np.array(ankle) - hip
    off_line = (knee - hip) - line * ((knee - hip) @ line) / (line @ line)
    assert off_line[0] > 0, "the knee bends backwards"
    assert knee_rad < 0


def test_leg_ik_of_the_straight_leg_is_the_rest_pose() -> None:
    hip = np.array([0.0, -0.1, 0.86])
    rotation, knee_rad = two_link_leg_rotations(hip, hip - [0, 0, 0.8], 0.4, 0.4, FORWARD)
    assert rotation.magnitude() == pytest.approx(0.0, abs=1e-9)
    assert knee_rad == pytest.approx(0.0, abs=1e-9)


def test_standing_frames_are_the_exact_neutral_pose(standing_state) -> None:
    operator = ReactiveOperator(CLEAN)
    frames = operator.frames_until(1.0, standing_state)
    body = VirtualHumanBody(CLEAN.operator_height_m)
    neutral_m, _ = body.azure_joints_in_world(body.rest_link_poses())
    assert [frame.timestamp_s for frame in frames] == [k / 16.0 for k in range(17)]
    assert operator.frames_until(1.0, standing_state) == ()  # each frame is handed over once
    for frame in frames:
        np.testing.assert_allclose(frame.positions_in_world_m, neutral_m[0], atol=1e-12)


def test_min_jerk_profile() -> None:
    assert [min_jerk(u) for u in (-1.0, 0.0, 0.5, 1.0, 2.0)] == [0.0, 0.0, 0.5, 1.0, 1.0]
    assert min_jerk(0.25) == pytest.approx(10 / 64 - 15 / 256 + 6 / 1024)


def test_fall_direction_is_in_the_characters_heading_frame(standing_state) -> None:
    # Facing +y (yaw 90 deg), a COM moving along world +x falls to the character's right.
    state = moving(standing_state, [0.4, 0.0, 0.0], yaw_deg=90.0)
    np.testing.assert_allclose(fall_direction_in_heading(state), [0, -1, 0], atol=1e-12)


def test_what_the_operator_sees(standing_state) -> None:
    assert not character_looks_falling(moving(standing_state, [0.15, 0.15, 0.0]), CLEAN)
    assert character_looks_falling(moving(standing_state, [0.0, 0.26, 0.0]), CLEAN)
    tilted = dataclasses.replace(
        standing_state,
        root_orientation_in_world_xyzw=(
            Rotation.from_euler("y", 7.0, degrees=True) * Y_UP_TO_Z_UP
        ).as_quat(),
    )
    assert character_looks_falling(tilted, CLEAN)


def test_the_com_jolt_is_the_horizontal_velocity_change_over_the_interval() -> None:
    # (0.03, 0.04) m/s of horizontal change in 7.5 ms: 0.05 / 0.0075 = 6.67 m/s^2; z ignored.
    jolt = horizontal_com_jolt_m_per_s2(
        np.array([0.1, -0.2, 0.3]), np.array([0.13, -0.16, -0.5]), 0.0075
    )
    assert jolt == pytest.approx(0.05 / 0.0075)
    with pytest.raises(ValueError, match="interval_s"):
        horizontal_com_jolt_m_per_s2(np.zeros(3), np.zeros(3), 0.0)


def test_a_jolt_is_seen_when_speed_and_tilt_are_not(standing_state) -> None:
    slow = moving(standing_state, [0.1, 0.0, 0.0])  # under the 0.25 m/s speed threshold
    assert not character_looks_falling(slow, CLEAN, jolt_m_per_s2=10.9)
    assert character_looks_falling(slow, CLEAN, jolt_m_per_s2=11.1)


def test_a_hit_is_seen_in_the_tick_of_its_velocity_jump_and_stepped_along_it(
    standing_state,
) -> None:
    """A sway to the left at 0.1 m/s, then in one 133 Hz tick the COM velocity jumps by
    0.1 m/s backwards (13.3 m/s^2, as a 5 N s ball from the front measured): the operator
    sees it in that tick, and steps back (along the jump, not along the total velocity)."""
    operator = ReactiveOperator(CLEAN)
    tick_s = 1.0 / 133.0
    sway = [0.0, 0.1, 0.0]
    for k in range(400):  # 3 s of a steady sway: no speed, tilt or jolt over threshold
        operator.frames_until(k * tick_s, moving(standing_state, sway))
    assert not operator.reactions
    hit_s = 400 * tick_s
    operator.frames_until(hit_s, moving(standing_state, [-0.1, 0.1, 0.0]))
    assert len(operator.reactions) == 1
    reaction = operator.reactions[0]
    assert reaction.seen_at_s == hit_s
    np.testing.assert_allclose(reaction.direction_in_heading, [-1.0, 0.0, 0.0], atol=1e-12)
    assert reaction.leg == CLEAN.preferred_leg


def test_the_stepping_leg() -> None:
    assert stepping_leg(np.array([0.0, 1.0, 0.0]), "right") == "left"
    assert stepping_leg(np.array([0.3, -0.95, 0.0]), "left") == "right"
    assert stepping_leg(np.array([-1.0, 0.1, 0.0]), "left") == "left"  # sagittal: preferred


def ankles_and_pelvis(operator: ReactiveOperator) -> tuple[np.ndarray, dict, np.ndarray]:
    times_s = np.array([entry["time_s"] for entry in operator.timeline])
    ankles = {
        side: np.array([entry[f"{side}_ankle_m"] for entry in operator.timeline])
        for side in ("left", "right")
    }
    return times_s, ankles, np.array([entry["pelvis_m"] for entry in operator.timeline])


def test_a_fall_to_the_left_gets_a_left_step_after_the_reaction_time(standing_state) -> None:
    operator = ReactiveOperator(CLEAN)
    operator.frames_until(1.0, moving(standing_state, [0.0, 0.5, 0.0]))
    assert not operator.reactions, "reacted before it started watching"
    operator.frames_until(2.5, moving(standing_state, [0.0, 0.5, 0.0]))
    operator.frames_until(6.0, standing_state)
    assert len(operator.reactions) == 1
    reaction = operator.reactions[0]
    assert (reaction.seen_at_s, reaction.leg) == (2.5, "left")
    assert reaction.starts_at_s == pytest.approx(2.5 + CLEAN.reaction_time_s)
    times_s, ankles, pelvis = ankles_and_pelvis(operator)
    rest = {side: ankle[0] for side, ankle in ankles.items()}
    before = times_s <= reaction.starts_at_s
    for side in ("left", "right"):
        np.testing.assert_allclose(ankles[side][before], np.tile(rest[side], (before.sum(), 1)))
    step_m = np.array([0.0, CLEAN.step_length_m, 0.0])
    for side in ("left", "right"):  # both feet end one step to the left, on the floor
        np.testing.assert_allclose(ankles[side][-1], rest[side] + step_m, atol=1e-12)
    np.testing.assert_allclose(pelvis[-1, :2], pelvis[0, :2] + step_m[:2], atol=1e-12)
    left_up = times_s[ankles["left"][:, 2] > rest["left"][2] + 0.01]
    right_up = times_s[ankles["right"][:, 2] > rest["right"][2] + 0.01]
    assert left_up.min() > reaction.starts_at_s
    assert left_up.max() < reaction.starts_at_s + CLEAN.step_s
    assert right_up.min() > left_up.max(), "the closing step starts before the first lands"
    lift_m = ankles["left"][:, 2].max() - rest["left"][2]
    assert lift_m == pytest.approx(CLEAN.step_height_m, rel=0.1)


def test_waving_arms_go_over_the_top_towards_the_fall(standing_state) -> None:
    config = dataclasses.replace(CLEAN, strategy="wave", capture_rate_hz=120.0)
    operator = ReactiveOperator(config)
    operator.frames_until(2.5, moving(standing_state, [-0.5, 0.0, 0.0]))  # falling back
    operator.frames_until(2.5 + config.reaction_time_s + config.wave_s + 0.1, standing_state)
    times_s = np.array([entry["time_s"] for entry in operator.timeline])
    hand = np.array([entry["right_hand_m"] for entry in operator.timeline])
    top = int(np.argmax(hand[:, 2]))
    assert hand[top, 2] > 1.8  # the wrist overhead: shoulder 1.44 m + a 0.4 m arm
    velocity_x = (hand[top + 1, 0] - hand[top - 1, 0]) / (times_s[top + 1] - times_s[top - 1])
    assert velocity_x < 0, "the hands must go over the top backwards, towards the fall"
    tops = np.flatnonzero(
        (hand[1:-1, 2] > hand[:-2, 2]) & (hand[1:-1, 2] >= hand[2:, 2]) & (hand[1:-1, 2] > 1.5)
    )
    assert len(tops) == config.wave_cycles
    np.testing.assert_allclose(hand[-1], hand[0], atol=1e-9)  # back to hanging


def test_the_sensor_model_is_seeded_and_drops_frames(standing_state) -> None:
    noisy = dataclasses.replace(
        CLEAN, noise=SensorNoiseConfig(dropped_frame_probability=0.5), seed=3
    )
    runs = [ReactiveOperator(noisy) for _ in range(2)]
    for operator in runs:
        operator.frames_until(10.0, standing_state)
    first, second = (operator.recording.frames for operator in runs)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a.positions_in_world_m, b.positions_in_world_m)
    assert first[0].timestamp_s == 0.0
    assert 0.35 < len(first) / 161 < 0.65


@pytest.mark.parametrize(
    "field, value",
    [
        ("strategy", "jump"),
        ("reaction_time_s", -0.1),
        ("step_length_m", 0.0),
        ("wave_cycles", 0),
        ("com_jolt_threshold_m_per_s2", 0.0),
        ("operator_height_m", 3.0),
        ("preferred_leg", "middle"),
    ],
)
def test_bad_configs_are_refused(field: str, value) -> None:
    with pytest.raises(ValueError):
        ReactiveOperatorConfig(**{field: value})
