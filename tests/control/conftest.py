"""Fixtures of the controller tests."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.controller import BalanceController, ControllerConfig
from styleteleop.control.loop import ControlLoop
from styleteleop.sim.character import FOOT_LINKS, Character
from styleteleop.sim.world import World

# The static double-stance check of issue 5: 6 cm toward the right ankle (world -Y; the
# ankles are at y = -+0.085 m).
SHIFT_TOWARD_RIGHT_ANKLE_IN_WORLD_M = np.array([0.0, -0.06, 0.0])


def lateral_shift_in_double_stance(
    config: ControllerConfig,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The character stands 1 s on its own standing targets, then the COM target moves
    `SHIFT_TOWARD_RIGHT_ANKLE_IN_WORLD_M` with every other target fixed: (COM [m, world] 1 s
    later, the COM target, the largest rise of an ankle [m] during that second)."""
    with World() as world:
        character = Character(world)
        loop = ControlLoop(world, character, BalanceController(character.model, config))
        standing = standing_targets(character, character.read_state())
        steps_per_s = int(round(loop.clock.physics_hz))
        for _ in range(steps_per_s):
            loop.step(standing)
        state = character.read_state()
        ankle_links = [character.model.link_index(link) for link in FOOT_LINKS.values()]
        standing_heights_m = state.link_frame_positions_in_world_m[ankle_links, 2]
        shifted = dataclasses.replace(
            standing,
            com_position_in_world_m=state.com_position_in_world_m
            + SHIFT_TOWARD_RIGHT_ANKLE_IN_WORLD_M,
        )
        rise_m = 0.0
        for _ in range(steps_per_s):
            loop.step(shifted)
            heights = character.read_state().link_frame_positions_in_world_m[ankle_links, 2]
            rise_m = max(rise_m, float((heights - standing_heights_m).max()))
        return (
            np.array(character.read_state().com_position_in_world_m),
            np.array(shifted.com_position_in_world_m),
            rise_m,
        )


@pytest.fixture(scope="session")
def double_stance_shift() -> Callable[[ControllerConfig], tuple[np.ndarray, np.ndarray, float]]:
    """`lateral_shift_in_double_stance` (the test modules cannot import one another)."""
    return lateral_shift_in_double_stance
