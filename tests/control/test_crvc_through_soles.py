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

from styleteleop.control.controller import ControllerConfig


@pytest.mark.parametrize("through", ["double_stance_soles", "stance_soles"])
def test_through_the_soles_the_com_shifts_sideways_with_the_feet_flat(
    through: str, double_stance_shift
) -> None:
    """Measured: COM -0.046 m at 1 s (target -0.06 m), ankles up 0.6 mm at most; welded
    feet: +0.044 m and an ankle 21 mm up. Asserted: at least half way, ankles below 5 mm."""
    com, target, rise_m = double_stance_shift(ControllerConfig(crvc_force_through=through))
    com_y_m = com[1]
    assert com_y_m < 0.5 * -0.06, f"COM y {com_y_m:+.3f} m (target {target[1]:+.3f} m)"
    assert rise_m < 0.005, f"an ankle rose {rise_m * 1000:.1f} mm"


def test_welded_feet_tip_on_the_same_shift(double_stance_shift) -> None:
    """The finding this option answers (eq 17 as printed: the feet welded)."""
    com, _, rise_m = double_stance_shift(ControllerConfig(crvc_force_through="welded_feet"))
    assert com[1] > 0.0 and rise_m > 0.01, (com[1], rise_m)


def test_config_rejects_unknown_realisations_and_negative_friction() -> None:
    with pytest.raises(ValueError, match="crvc_force_through"):
        ControllerConfig(crvc_force_through="welded")
    with pytest.raises(ValueError, match="sole_friction_coefficient"):
        ControllerConfig(sole_friction_coefficient=-0.1)


def standing_with_an_offset_com_target(world):
    """The standing character in ``world``, its state, and standing targets whose COM target
    is 3 cm ahead and 2 cm to the left of the standing COM."""
    from styleteleop.benchmarks.stand import standing_targets
    from styleteleop.sim.character import Character

    character = Character(world)
    state = character.read_state()
    targets = standing_targets(character, state)
    targets = dataclasses.replace(
        targets, com_position_in_world_m=targets.com_position_in_world_m + [0.03, 0.02, 0.0]
    )
    return character, state, targets


def with_com_over(state, point_in_world_m: np.ndarray):
    """``state`` with its COM moved horizontally over ``point_in_world_m``, height kept."""
    return dataclasses.replace(
        state,
        com_position_in_world_m=np.array(
            [point_in_world_m[0], point_in_world_m[1], state.com_position_in_world_m[2]]
        ),
    )


def test_a_nearly_unloaded_foot_keeps_the_welded_realisation() -> None:
    """With the COM over the left ankle (lever-rule share of the right foot 0 < 0.1), the
    default double-stance realisation is the welded one; between the feet it is not."""
    from styleteleop.control.controller import BalanceController
    from styleteleop.sim.world import World

    with World() as world:
        character, state, targets = standing_with_an_offset_com_target(world)
        left_ankle = state.link_frame_positions_in_world_m[character.model.link_index("left_ankle")]
        over_left = with_com_over(state, left_ankle)

        def crvc_force(config: ControllerConfig, at) -> np.ndarray:
            return (
                BalanceController(character.model, config).update(at, targets).terms["crvc_force"]
            )

        welded = ControllerConfig(crvc_force_through="welded_feet")
        default = ControllerConfig()
        assert default.sole_forces_min_share == 0.1
        np.testing.assert_array_equal(crvc_force(default, over_left), crvc_force(welded, over_left))
        assert not np.allclose(crvc_force(default, state), crvc_force(welded, state))


def test_between_the_two_shares_the_realisations_are_blended() -> None:
    """With the COM at 0.8 of the way to the left ankle (lever-rule shares 0.2 / 0.8) and
    the soles handing over between shares 0.1 and 0.3, the CR-VC force torques are the
    smoothstep blend (1/2 at 0.2) of the sole forces' and the welded feet's."""
    from styleteleop.control.controller import BalanceController
    from styleteleop.control.crvc import stance_leg_weights
    from styleteleop.sim.world import World

    with World() as world:
        character, state, targets = standing_with_an_offset_com_target(world)
        model = character.model
        ankles = {
            side: state.link_frame_positions_in_world_m[model.link_index(f"{side}_ankle")]
            for side in ("left", "right")
        }
        com = ankles["right"] + 0.8 * (ankles["left"] - ankles["right"])
        shifted = with_com_over(state, com)
        weights = stance_leg_weights(targets.stance, shifted.com_position_in_world_m, ankles)
        assert weights["right"] == pytest.approx(0.2)

        def crvc_force(config: ControllerConfig) -> np.ndarray:
            return BalanceController(model, config).update(shifted, targets).terms["crvc_force"]

        blended = crvc_force(
            ControllerConfig(sole_forces_min_share=0.1, sole_forces_full_share=0.3)
        )
        soles = crvc_force(ControllerConfig(sole_forces_min_share=0.0, sole_forces_full_share=0.0))
        welded = crvc_force(ControllerConfig(crvc_force_through="welded_feet"))
        assert not np.allclose(soles, welded)
        np.testing.assert_allclose(blended, 0.5 * soles + 0.5 * welded, atol=1e-9)
