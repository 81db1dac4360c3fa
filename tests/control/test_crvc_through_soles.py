"""Issue 5, round 12: the CR-VC COM force through the soles' ground forces in double stance.

Static check, no operator (as tests/control/test_double_stance_shift.py): the character
stands 1 s on its own standing targets, then the COM target moves 0.06 m toward the right
ankle. Through welded feet the COM moves the other way and both ankles rise (the feet tip,
issue 5); through the soles it must move toward the target with the soles flat.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.controller import BalanceController, ControllerConfig
from styleteleop.control.loop import ControlLoop
from styleteleop.sim.character import FOOT_LINKS, Character
from styleteleop.sim.world import World

SHIFT_TOWARD_RIGHT_ANKLE_IN_WORLD_M = np.array([0.0, -0.06, 0.0])


def lateral_shift(config: ControllerConfig) -> tuple[float, float]:
    """(COM y [m] 1 s after the shift, the largest rise of an ankle [m] during that second)."""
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
        return float(character.read_state().com_position_in_world_m[1]), rise_m


@pytest.mark.parametrize("through", ["double_stance_soles", "stance_soles"])
def test_through_the_soles_the_com_shifts_sideways_with_the_feet_flat(through: str) -> None:
    """Measured: COM -0.046 m at 1 s (target -0.06 m), ankles up 0.6 mm at most; welded
    feet: +0.044 m and an ankle 21 mm up. Asserted: at least half way, ankles below 5 mm."""
    com_y_m, rise_m = lateral_shift(ControllerConfig(crvc_force_through=through))
    assert com_y_m < 0.5 * SHIFT_TOWARD_RIGHT_ANKLE_IN_WORLD_M[1], f"COM y {com_y_m:+.3f} m"
    assert rise_m < 0.005, f"an ankle rose {rise_m * 1000:.1f} mm"


def test_welded_feet_tip_on_the_same_shift() -> None:
    """The finding this option answers (eq 17 as printed: the feet welded)."""
    com_y_m, rise_m = lateral_shift(ControllerConfig(crvc_force_through="welded_feet"))
    assert com_y_m > 0.0 and rise_m > 0.01, (com_y_m, rise_m)


def test_config_rejects_unknown_realisations_and_negative_friction() -> None:
    with pytest.raises(ValueError, match="crvc_force_through"):
        ControllerConfig(crvc_force_through="welded")
    with pytest.raises(ValueError, match="sole_friction_coefficient"):
        ControllerConfig(sole_friction_coefficient=-0.1)
