"""Issue 5: in double stance a COM target 6 cm toward the right ankle must be reached.

Static check, no operator: the character stands 1 s on its own standing targets, then the
COM target moves 0.06 m toward the right ankle (world -Y; the ankles are at y = -+0.085 m)
with every other target fixed. After 1 s the COM must be within 0.015 m of the target.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.controller import BalanceController, ControllerConfig
from styleteleop.control.loop import ControlLoop
from styleteleop.sim.character import Character
from styleteleop.sim.world import World

SHIFT_TOWARD_RIGHT_ANKLE_IN_WORLD_M = np.array([0.0, -0.06, 0.0])


def com_after_lateral_shift_in_world_m(config: ControllerConfig) -> tuple[np.ndarray, np.ndarray]:
    """(COM, COM target) in world [m], 1 s after the target moved sideways in double stance."""
    with World() as world:
        character = Character(world)
        loop = ControlLoop(world, character, BalanceController(character.model, config))
        standing = standing_targets(character, character.read_state())
        steps_per_s = int(round(loop.clock.physics_hz))
        for _ in range(steps_per_s):
            loop.step(standing)
        shifted = dataclasses.replace(
            standing,
            com_position_in_world_m=character.read_state().com_position_in_world_m
            + SHIFT_TOWARD_RIGHT_ANKLE_IN_WORLD_M,
        )
        for _ in range(steps_per_s):
            loop.step(shifted)
        return character.read_state().com_position_in_world_m, shifted.com_position_in_world_m


@pytest.mark.parametrize(
    "config",
    [
        pytest.param(ControllerConfig(), id="default (the COM force through the soles)"),
        pytest.param(
            ControllerConfig(crvc_force_through="welded_feet"),
            marks=pytest.mark.xfail(
                strict=True,
                reason="issue 5: eq 17 through welded feet, with the lever-rule weight support"
                " (gravity_through_stance_legs): the COM moves to +0.055 m, away from the"
                " target at -0.06 m",
            ),
            id="welded_feet",
        ),
        pytest.param(
            ControllerConfig(crvc_force_through="welded_feet", gravity_through_stance_legs=False),
            id="welded_feet_eq14_root_chains_only",
        ),
        pytest.param(
            ControllerConfig(crvc_force_through="welded_feet", stance_weight_support_at="feet"),
            id="welded_feet_weight_support_at_the_feet",
        ),
    ],
)
def test_double_stance_com_reaches_a_target_6cm_to_the_side_within_1s(config):
    com, target = com_after_lateral_shift_in_world_m(config)
    assert abs(com[1] - target[1]) < 0.015, f"COM y {com[1]:+.3f} m, target {target[1]:+.3f} m"
