"""The rate contract and the ground the paper asks for."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.sim.clock import RateClock
from styleteleop.sim.world import World, WorldConfig


def test_133_ticks_per_600_steps_4_or_5_apart():
    clock = RateClock()
    ticks = [n for n in range(1200) if clock.is_control_step(n)]
    assert len(ticks) == 266 and ticks[0] == 0
    assert set(np.diff(ticks)) == {4, 5}
    assert all(clock.step_of_tick(k) == n for k, n in enumerate(ticks))
    assert clock.tick_of_step(599) == 132


def test_clock_rejects_control_faster_than_physics():
    with pytest.raises(ValueError, match="exceeds physics"):
        RateClock(physics_hz=100, control_hz=133)


def test_world_config_validates():
    with pytest.raises(ValueError, match="timestep_s"):
        WorldConfig(timestep_s=0.0)


def test_ground_is_a_spring_of_30000_n_per_m_per_contact_point():
    """A 45 kg box resting on its 4 corners sinks m g / (4 k) = 3.675 mm."""
    with World() as world:
        p, cid = world.bullet, world.client_id
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.1, 0.1, 0.1], physicsClientId=cid)
        box = p.createMultiBody(45.0, shape, basePosition=[0, 0, 0.1], physicsClientId=cid)
        for _ in range(1500):
            world.step()
        depth_m = 0.1 - p.getBasePositionAndOrientation(box, physicsClientId=cid)[0][2]
    assert depth_m == pytest.approx(45.0 * 9.8 / (4 * 30000.0), rel=0.02)
