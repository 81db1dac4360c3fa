"""The resting ball: where it is put, that it stays there, that it is a 0.43 kg football."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.sim.world import (
    SOCCER_BALL_MASS_KG,
    SOCCER_BALL_RADIUS_M,
    World,
)


def test_a_placed_ball_rests_on_the_ground_where_it_was_put() -> None:
    with World() as world:
        where = np.array([1.0, -0.5, SOCCER_BALL_RADIUS_M])
        ball = world.place_ball(where)
        for _ in range(600):  # 1 s
            world.step()
        # The ground spring (30000 N/m) sinks it by m g / k = 0.14 mm.
        np.testing.assert_allclose(world.body_position_in_world_m(ball), where, atol=1e-3)
        mass_kg = world.bullet.getDynamicsInfo(ball, -1, physicsClientId=world.client_id)[0]
        assert mass_kg == pytest.approx(SOCCER_BALL_MASS_KG)
        assert [event.kind for event in world.events] == ["ball_placed"]
        assert world.events[0].details["position_in_world_m"] == pytest.approx(where.tolist())


def test_a_ball_put_in_the_air_falls_to_the_ground() -> None:
    with World() as world:
        ball = world.place_ball(np.array([0.0, 0.0, 0.5]))
        for _ in range(1200):
            world.step()
        assert world.body_position_in_world_m(ball)[2] == pytest.approx(
            SOCCER_BALL_RADIUS_M, abs=2e-3
        )


def test_a_bad_ball_is_a_value_error() -> None:
    with World() as world:
        with pytest.raises(ValueError, match="3 finite"):
            world.place_ball(np.array([0.0, np.nan, 0.1]))
        with pytest.raises(ValueError, match="mass"):
            world.place_ball(np.array([0.0, 0.0, 0.1]), mass_kg=0.0)
