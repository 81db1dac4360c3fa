"""The kick-ball operator: its aim, its predicted strike and trigger on hand-computed cases, and
the source itself on hand-made recordings and character states."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from tests.scenarios.test_recording_chain import PERIOD_S, body_at, recording, walk_along_y

from styleteleop.capture.joints import Joint
from styleteleop.scenarios.approaching_kicker import (
    MAX_AIM_RAD,
    ApproachingKicker,
    KickReach,
    aim_turn_rad,
    com_after_reaction_in_world_m,
    predicted_strike_in_world_m,
    strike_reaches_ball,
)
from styleteleop.scenarios.recording_chain import repeated_recording
from styleteleop.sim.character import Character
from styleteleop.sim.world import World

REACH = KickReach((0.3, -0.1), 0.6)


def same_frames(a, b) -> bool:
    return len(a) == len(b) and all(
        x.timestamp_s == y.timestamp_s
        and np.array_equal(x.positions_in_world_m, y.positions_in_world_m)
        for x, y in zip(a, b, strict=True)
    )


def test_the_aim_puts_the_reachs_strike_on_the_balls_line() -> None:
    straight = KickReach((0.3, 0.0), 0.6)
    assert aim_turn_rad(straight, 0.1) == pytest.approx(math.asin(1 / 3))  # 19.47 deg
    assert aim_turn_rad(straight, -0.1) == pytest.approx(-math.asin(1 / 3))
    assert aim_turn_rad(straight, 0.15) == pytest.approx(MAX_AIM_RAD)  # asin 0.5 = 30 deg, held
    assert aim_turn_rad(straight, 0.25, max_turn_rad=math.pi) == pytest.approx(
        math.asin(0.25 / 0.3)
    )
    # Already on the line: (0.3, -0.1) reaches 0.1 m right, the ball is there.
    assert aim_turn_rad(REACH, -0.1) == pytest.approx(0.0, abs=1e-12)
    turned = aim_turn_rad(REACH, 0.0, max_turn_rad=math.pi)
    assert turned == pytest.approx(math.atan2(0.1, 0.3))  # (0.3, -0.1) turned onto the x axis


def test_the_predicted_strike_moves_the_com_on_and_turns_the_reach() -> None:
    """COM (1, 2) at (0.5, 0) m/s, heading 90 deg, reaction 0.2 s: COM then (1.1, 2); the reach
    (0.3, -0.1) turned by 90 deg is (0.1, 0.3); aimed 90 deg more it is (-0.3, 0.1)."""
    com, velocity = np.array([1.0, 2.0, 0.9]), np.array([0.5, 0.0, 0.0])
    com_then = com_after_reaction_in_world_m(com, velocity, 0.2)
    np.testing.assert_allclose(com_then, [1.1, 2.0])
    np.testing.assert_allclose(
        predicted_strike_in_world_m(com_then, math.pi / 2, REACH), [1.2, 2.3]
    )
    np.testing.assert_allclose(
        predicted_strike_in_world_m(com_then, math.pi / 2, REACH, math.pi / 2), [0.8, 2.1]
    )


def test_a_strike_reaches_the_ball_at_its_back_along_the_heading() -> None:
    ball = np.array([1.0, 0.5, 0.11])
    assert not strike_reaches_ball(np.array([0.88, 0.0]), ball, 0.0, 0.11)
    assert strike_reaches_ball(np.array([0.89, 0.0]), ball, 0.0, 0.11)  # sideways does not count
    assert strike_reaches_ball(np.array([2.0, 0.0]), ball, 0.0, 0.11)  # past it
    # Facing -x the ball's back is at x = 1.11.
    assert not strike_reaches_ball(np.array([1.2, 0.0]), ball, math.pi, 0.11)
    assert strike_reaches_ball(np.array([1.1, 0.0]), ball, math.pi, 0.11)


def test_a_recording_repeated_goes_on_from_where_it_ended() -> None:
    walk = walk_along_y(count=10)  # 0-0.9 s, +Y at 1 m/s
    repeated = repeated_recording(walk, 2.5, blend_s=0.0)
    assert same_frames(repeated.frames[:10], walk.frames)
    assert repeated.frames[-1].timestamp_s >= 2.5
    assert np.all(np.diff(repeated.timestamps_s) > 0)
    pelvis_y = [frame.position(Joint.PELVIS)[1] for frame in repeated.frames]
    assert pelvis_y[-1] > 2.0  # walked on along +Y, not back to the start
    with pytest.raises(ValueError):
        repeated_recording(walk, 0.0, blend_s=0.0)


@pytest.fixture(scope="module")
def rest_state():
    with World() as world:
        return Character(world).read_state()


def test_the_kicker_walks_until_in_reach_then_chains_the_kick(rest_state) -> None:
    """Walking +X from the origin; a standing 'kick' recording facing +Y. The character stands
    at the origin facing +x (its rest), the ball 1 m ahead: no decision. With its COM moved
    0.5 m ahead the strike (0.5 + 0.3 ahead, reaction 0.2 s at rest) is 0.09 m behind the ball's
    back (0.89 m): none either; at 0.6 m it is past it, so the kick starts 0.2 s later, the walk
    cut before then, the kick placed where the walk stops, the last frame held to the end."""
    walk = recording([body_at((k * PERIOD_S, 0.0), 0.0, k * PERIOD_S, False) for k in range(40)])
    kick = recording([body_at((0.0, 0.0), math.pi / 2, 10 + k * PERIOD_S, False) for k in range(5)])
    ball = np.array([1.0, -0.1, 0.11])  # on the reach's line: no aim
    kicker = ApproachingKicker(walk, kick, ball, 0.11, REACH, 0.2, 0.0, end_s=5.0)
    assert same_frames(kicker.recording.frames, walk.frames[:1])
    assert kicker.end_time_s is None

    def at(com_x: float):
        com = np.array([com_x, 0.0, rest_state.com_position_in_world_m[2]])
        return dataclasses.replace(rest_state, com_position_in_world_m=com)

    handed = kicker.frames_until(1.0, at(0.0)) + kicker.frames_until(1.25, at(0.5))
    assert kicker.decision is None and same_frames(handed, walk.frames[:13])
    handed += kicker.frames_until(1.3, at(0.6))
    decision = kicker.decision
    assert (decision.seen_at_s, decision.reason) == (1.3, "in reach")
    assert decision.starts_at_s == pytest.approx(1.5) and decision.turn_rad == pytest.approx(0.0)
    handed += kicker.frames_until(6.0, at(0.6))
    assert same_frames(handed[:14], walk.frames[:14])  # what was handed over stays
    times = np.array([frame.timestamp_s for frame in handed])
    assert np.all(np.diff(times) > 0) and times[-1] == pytest.approx(5.0, abs=PERIOD_S)
    first_kick = next(frame for frame in handed if frame.timestamp_s > 1.45)
    assert first_kick.timestamp_s == pytest.approx(1.5)  # the walk's frames before 1.5 s, then
    np.testing.assert_allclose(first_kick.position(Joint.PELVIS)[:2], [1.4, 0.0], atol=1e-9)
    assert kicker.recording.metadata["kick_decision"]["reason"] == "in reach"
    assert kicker.recording.metadata["chain"]["yaw_rad"] == pytest.approx(-math.pi / 2)


def test_a_walk_that_ends_first_kicks_at_its_end(rest_state) -> None:
    walk = recording([body_at((k * PERIOD_S, 0.0), 0.0, k * PERIOD_S, False) for k in range(10)])
    kick = recording([body_at((0.0, 0.0), 0.0, k * PERIOD_S, False) for k in range(5)])
    kicker = ApproachingKicker(walk, kick, np.array([5.0, 0.0, 0.11]), 0.11, REACH, 0.2, 0.0, 3.0)
    kicker.frames_until(0.5, rest_state)
    assert kicker.decision is None
    kicker.frames_until(0.7, rest_state)  # 0.7 + 0.2 s reaches the walk's last frame, 0.9 s
    assert kicker.decision.reason == "walk ended"
    assert kicker.decision.starts_at_s == pytest.approx(0.9)
