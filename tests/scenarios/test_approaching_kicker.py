"""The kick-ball operator: its aim, its predicted strike, its trigger and its stride points on
hand-computed cases, and the source itself on hand-made recordings and character states."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from tests.scenarios.test_recording_chain import PERIOD_S, body_at, recording, walk_along_y

from styleteleop.capture.joints import Joint
from styleteleop.motion.stance import StanceState
from styleteleop.scenarios.approaching_kicker import (
    MAX_AIM_RAD,
    ApproachingKicker,
    KickReach,
    StridePoint,
    aim_turn_rad,
    com_after_reaction_in_world_m,
    gap_to_ball_m,
    kicks_at_this_chance,
    operator_stance_changes,
    predicted_strike_in_world_m,
    stride_point_at,
    times_at_stride_point,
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


def test_the_gap_to_the_ball_is_along_the_heading() -> None:
    ball = np.array([1.0, 0.5, 0.11])
    assert gap_to_ball_m(np.array([0.88, 0.0]), ball, 0.0) == pytest.approx(0.12)  # sideways: no
    assert gap_to_ball_m(np.array([2.0, 0.0]), ball, 0.0) == pytest.approx(-1.0)  # past it
    assert gap_to_ball_m(np.array([1.2, 0.0]), ball, math.pi) == pytest.approx(0.2)  # facing -x
    assert gap_to_ball_m(np.array([0.0, 0.0]), ball, math.pi / 2) == pytest.approx(0.5)


def test_the_kick_comes_at_the_chance_whose_strike_is_nearest_the_balls_centre() -> None:
    """0.25 m on to the next chance: a gap of 0.12 m leaves 0.13 m past the centre there."""
    assert kicks_at_this_chance(0.12, 0.25)
    assert not kicks_at_this_chance(0.13, 0.25)  # next time 0.12 past: nearer
    assert kicks_at_this_chance(-0.05, 0.25)  # already past
    assert not kicks_at_this_chance(0.01, 0.0)  # no next chance: only at or past the centre
    assert kicks_at_this_chance(0.0, 0.0)
    assert not kicks_at_this_chance(0.01, -0.3)  # walking away: no nearer chance either


def with_ankles(frame, left_z: float, right_z: float):
    positions = frame.positions_in_world_m.copy()
    positions[Joint.ANKLE_LEFT, 2], positions[Joint.ANKLE_RIGHT, 2] = left_z, right_z
    return dataclasses.replace(frame, positions_in_world_m=positions)


def test_stride_points_are_found_on_the_operators_stance_changes() -> None:
    """Ankle heights (left, right) [m] every 0.1 s: DS, the right foot up (left stance), DS,
    the left up (right stance), DS, the right up again. The threshold is 0.03 m with 0.01 m of
    hysteresis: 0.025 m keeps a single stance, 0.015 m ends it."""
    heights = [(0.1, 0.1), (0.1, 0.15), (0.1, 0.125), (0.1, 0.115), (0.1, 0.1), (0.15, 0.1)]
    heights += [(0.15, 0.1), (0.1, 0.1), (0.1, 0.15), (0.1, 0.15), (0.1, 0.15)]
    walk = recording(
        [
            with_ankles(body_at((0.0, 0.0), 0.0, k * PERIOD_S, False), *h)
            for k, h in enumerate(heights)
        ]
    )
    ds, ls, rs = StanceState.DOUBLE_STANCE, StanceState.LEFT_STANCE, StanceState.RIGHT_STANCE
    changes = operator_stance_changes(walk)
    assert [state for _, state in changes] == [ds, ls, ds, rs, ds, ls]
    np.testing.assert_allclose([t for t, _ in changes], [0.0, 0.1, 0.3, 0.5, 0.7, 0.8])
    point = stride_point_at(changes, 0.15)
    assert (point.previous, point.state) == (ds, ls)
    assert point.since_entry_s == pytest.approx(0.05)
    assert stride_point_at(changes, 0.0) == StridePoint(None, ds, 0.0)
    # 0.05 s into a left stance after DS: at 0.15 s and 0.85 s (the last state lasts).
    np.testing.assert_allclose(times_at_stride_point(changes, point), [0.15, 0.85])
    # 0.15 s into a DS after a left stance: the one at 0.3 s lasts 0.2 s, so it has one.
    np.testing.assert_allclose(times_at_stride_point(changes, StridePoint(ls, ds, 0.15)), [0.45])
    assert times_at_stride_point(changes, StridePoint(ls, ds, 0.25)).size == 0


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
    """Walking +X from the origin; a standing 'kick' recording facing +Y; kick chances at 1.5,
    2.0 and 3.0 s, a 0.2 s reaction. The character faces +x (its rest) at 0.5 m/s, so its COM
    moves 0.1 m on in the reaction time and the strike lands 0.4 m ahead of it, and 0.25 m (0.5
    m) on to the chance after 1.5 s (2.0 s). At 1.3 s (COM at 0.3 m) the strike is 0.3 m short
    of the ball's centre, more than half of 0.25 m: no kick. At 1.4 s (COM at 0.55 m) there is
    no chance. At 1.8 s (COM at 0.5 m), 0.1 m short, less than half of 0.5 m: the kick starts at
    2.0 s, the walk cut before then, the kick placed where the walk stops, the last frame held
    to the end."""
    walk = recording([body_at((k * PERIOD_S, 0.0), 0.0, k * PERIOD_S, False) for k in range(40)])
    kick = recording([body_at((0.0, 0.0), math.pi / 2, 10 + k * PERIOD_S, False) for k in range(5)])
    ball = np.array([1.0, -0.1, 0.11])  # on the reach's line: no aim
    chances = np.array([2.0, 1.5, 3.0])  # in any order
    kicker = ApproachingKicker(walk, kick, ball, REACH, chances, 0.2, 0.0, end_s=5.0)
    assert same_frames(kicker.recording.frames, walk.frames[:1])
    assert kicker.end_time_s is None

    def at(com_x: float):
        com = np.array([com_x, 0.0, rest_state.com_position_in_world_m[2]])
        velocity = np.array([0.5, 0.0, 0.0])
        return dataclasses.replace(
            rest_state, com_position_in_world_m=com, com_velocity_in_world_m_per_s=velocity
        )

    handed = kicker.frames_until(1.0, at(0.0)) + kicker.frames_until(1.3, at(0.3))
    handed += kicker.frames_until(1.4, at(0.55))
    assert kicker.decision is None and same_frames(handed, walk.frames[:15])
    handed += kicker.frames_until(1.8, at(0.5))
    decision = kicker.decision
    assert (decision.seen_at_s, decision.reason) == (1.8, "in reach")
    assert decision.starts_at_s == pytest.approx(2.0) and decision.turn_rad == pytest.approx(0.0)
    handed += kicker.frames_until(6.0, at(0.6))
    assert same_frames(handed[:19], walk.frames[:19])  # what was handed over stays
    times = np.array([frame.timestamp_s for frame in handed])
    assert np.all(np.diff(times) > 0) and times[-1] == pytest.approx(5.0, abs=PERIOD_S)
    first_kick = next(frame for frame in handed if frame.timestamp_s > 1.95)
    assert first_kick.timestamp_s == pytest.approx(2.0)  # the walk's frames before 2.0 s, then
    np.testing.assert_allclose(first_kick.position(Joint.PELVIS)[:2], [1.9, 0.0], atol=1e-9)
    assert kicker.recording.metadata["kick_decision"]["reason"] == "in reach"
    assert kicker.recording.metadata["chain"]["yaw_rad"] == pytest.approx(-math.pi / 2)


def test_at_the_last_chance_the_kicker_waits_for_a_strike_past_the_centre(rest_state) -> None:
    """One chance at 1.0 s, standing still: a strike 0.01 m short of the ball's centre waits
    (on to the walk's end); at the centre it kicks."""
    walk = recording([body_at((k * PERIOD_S, 0.0), 0.0, k * PERIOD_S, False) for k in range(20)])
    kick = recording([body_at((0.0, 0.0), 0.0, k * PERIOD_S, False) for k in range(5)])
    reach = KickReach((0.3, 0.0), 0.6)
    com_x = float(rest_state.com_position_in_world_m[0])
    for ball_x, decided in ((com_x + 0.31, False), (com_x + 0.3, True)):
        ball = np.array([ball_x, float(rest_state.com_position_in_world_m[1]), 0.11])
        kicker = ApproachingKicker(walk, kick, ball, reach, np.array([1.0]), 0.2, 0.0, 3.0)
        kicker.frames_until(0.8, rest_state)
        assert (kicker.decision is not None) is decided


def test_a_walk_that_ends_first_kicks_at_its_end(rest_state) -> None:
    walk = recording([body_at((k * PERIOD_S, 0.0), 0.0, k * PERIOD_S, False) for k in range(10)])
    kick = recording([body_at((0.0, 0.0), 0.0, k * PERIOD_S, False) for k in range(5)])
    ball = np.array([5.0, 0.0, 0.11])
    kicker = ApproachingKicker(walk, kick, ball, REACH, np.array([0.6]), 0.2, 0.0, 3.0)
    kicker.frames_until(0.5, rest_state)  # the chance at 0.6 s: far from the ball
    assert kicker.decision is None
    kicker.frames_until(0.7, rest_state)  # 0.7 + 0.2 s reaches the walk's last frame, 0.9 s
    assert kicker.decision.reason == "walk ended"
    assert kicker.decision.starts_at_s == pytest.approx(0.9)
