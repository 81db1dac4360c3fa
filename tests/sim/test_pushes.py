"""Ball hits: the schedule's maths (directions, aim, launch step) and its validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.conventions import Y_UP_TO_Z_UP
from styleteleop.sim.character import root_heading_rad
from styleteleop.sim.pushes import (
    BALL_START_DISTANCE_M,
    BallHit,
    BallSchedule,
    aim_point_in_world_m,
    direction_in_world,
)

# The character as loaded (root authored Y-up), then turned to face +y (yaw +90 deg).
LOADED_XYZW = Y_UP_TO_Z_UP.as_quat()
FACING_LEFT_XYZW = (Rotation.from_euler("z", 90.0, degrees=True) * Y_UP_TO_Z_UP).as_quat()


def test_root_heading_of_the_loaded_and_the_turned_character() -> None:
    assert root_heading_rad(LOADED_XYZW) == pytest.approx(0.0, abs=1e-12)
    assert root_heading_rad(FACING_LEFT_XYZW) == pytest.approx(math.pi / 2)


def test_a_ball_from_the_front_moves_against_the_heading() -> None:
    hit = BallHit.from_named(1.0, "front", 4.0)
    np.testing.assert_allclose(direction_in_world(hit, LOADED_XYZW), [-1, 0, 0], atol=1e-12)
    # Facing +y its right is +x: "from the front" moves along -y, "from the right" along -x.
    np.testing.assert_allclose(direction_in_world(hit, FACING_LEFT_XYZW), [0, -1, 0], atol=1e-12)
    right = BallHit.from_named(1.0, "right", 4.0)
    np.testing.assert_allclose(direction_in_world(right, FACING_LEFT_XYZW), [-1, 0, 0], atol=1e-12)


def test_a_world_direction_ignores_the_heading() -> None:
    hit = BallHit(1.0, (0.0, 3.0, 0.0), "world", speed_m_per_s=5.0)
    assert hit.direction == (0.0, 1.0, 0.0)  # normalised
    np.testing.assert_allclose(direction_in_world(hit, FACING_LEFT_XYZW), [0, 1, 0])


def test_impulse_speed_and_launch_time() -> None:
    hit = BallHit.from_named(2.0, "back", 10.0, mass_kg=2.0)
    assert hit.ball_speed_m_per_s == 5.0
    assert hit.flight_time_s == pytest.approx(BALL_START_DISTANCE_M / 5.0)
    assert hit.launch_time_s == pytest.approx(2.0 - 0.16)


def test_aim_leads_the_target_horizontally_only() -> None:
    aim = aim_point_in_world_m(np.array([1.0, 2.0, 1.2]), np.array([0.5, -1.0, 0.3]), 0.2)
    np.testing.assert_allclose(aim, [1.1, 1.8, 1.2])


def test_schedule_launches_each_ball_once_at_the_nearest_step() -> None:
    dt = 1.0 / 600.0
    hit = BallHit(1.0, (1.0, 0.0, 0.0), "world", speed_m_per_s=4.0)  # launch at 0.8 s
    schedule = BallSchedule((hit,))
    launched = {step: schedule.due(step * dt, dt) for step in range(600)}
    steps = [step for step, hits in launched.items() if hits]
    assert steps == [480]  # 0.8 s * 600 Hz


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"direction": (0.0, 0.0, 0.0), "impulse_n_s": 1.0}, "zero"),
        ({"direction": (1.0, 0.0, 0.0)}, "exactly one"),
        ({"direction": (1.0, 0.0, 0.0), "impulse_n_s": 1.0, "speed_m_per_s": 1.0}, "exactly one"),
        ({"direction": (1.0, 0.0, 0.0), "impulse_n_s": -1.0}, "impulse_n_s"),
        ({"direction": (1.0, 0.0, 0.0), "impulse_n_s": 1.0, "direction_frame": "body"}, "frame"),
        (
            {"hit_time_s": 0.3, "direction": (1.0, 0.0, 0.0), "impulse_n_s": 0.2},
            "before the run starts",
        ),
    ],
)
def test_bad_ball_hits_are_refused(kwargs: dict, message: str) -> None:
    kwargs = dict(kwargs)
    with pytest.raises(ValueError, match=message):
        BallHit(kwargs.pop("hit_time_s", 1.0), **kwargs)


def test_unknown_named_direction_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="front, back, left, right"):
        BallHit.from_named(1.0, "above", 5.0)


def test_a_slow_ball_starts_closer_so_it_flies_at_most_max_flight_s() -> None:
    from styleteleop.sim.pushes import MAX_FLIGHT_S

    slow = BallHit.from_named(0.8, "front", 0.625)  # 2 kg: 0.3125 m/s
    assert slow.start_distance_m == pytest.approx(0.3125 * MAX_FLIGHT_S)
    assert slow.flight_time_s == pytest.approx(MAX_FLIGHT_S)
    assert slow.launch_time_s == pytest.approx(0.3)
    fast = BallHit.from_named(0.8, "front", 10.0)  # 5 m/s
    assert fast.start_distance_m == BALL_START_DISTANCE_M
