"""The post-fall reset: the start pose, at rest, where the character is."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.sim.character import Character
from styleteleop.sim.fall import detect_fall
from styleteleop.sim.reset import StandingReset
from styleteleop.sim.world import World


def test_a_collapsed_character_is_put_back_standing_where_it_lies() -> None:
    with World() as world:
        character = Character(world)
        start = character.read_state()
        reset = StandingReset.capture(character)
        for _ in range(900):  # 1.5 s with no torques: it collapses
            character.send_held_torques()
            world.step()
        fallen = character.read_state()
        assert detect_fall(fallen)
        reset.apply(character, fallen.root_position_in_world_m)
        now = character.read_state()
        np.testing.assert_allclose(
            now.root_position_in_world_m[:2], fallen.root_position_in_world_m[:2], atol=1e-9
        )
        assert now.root_position_in_world_m[2] == pytest.approx(start.root_position_in_world_m[2])
        np.testing.assert_allclose(
            now.root_orientation_in_world_xyzw, start.root_orientation_in_world_xyzw, atol=1e-9
        )
        for name, q in start.joint_positions.items():
            np.testing.assert_allclose(now.joint_positions[name], q, atol=1e-9)
            np.testing.assert_allclose(now.joint_velocities_in_child_rad_per_s[name], 0.0)
        np.testing.assert_allclose(now.com_velocity_in_world_m_per_s, 0.0, atol=1e-9)
        # The same pose shifted: every link is where the start pose had it, moved in x, y.
        shift = now.root_position_in_world_m - start.root_position_in_world_m
        np.testing.assert_allclose(
            now.link_frame_positions_in_world_m,
            start.link_frame_positions_in_world_m + shift,
            atol=1e-9,
        )
        for _ in range(4):  # contacts are those of the next step: feet on the ground only
            character.send_held_torques()
            world.step()
        after = character.read_state()
        assert not detect_fall(after)
        assert after.feet_in_contact == {"left": True, "right": True}
