"""Character.command_torques: the actuators' saturation (sim/character.py) on hand cases."""

import math

import numpy as np
import pytest

from styleteleop.sim.character import TORQUE_LIMITS_NM, Character
from styleteleop.sim.world import World


@pytest.fixture(scope="module")
def character():
    with World() as world:
        yield Character(world)


def test_torques_over_the_limit_are_scaled_to_it_and_the_others_kept(character):
    """chest (200 N m): (300, 400, 0) has norm 500, held as (120, 160, 0); neck (50 N m):
    (30, 30, 30) has |sum| 90 over the limit but norm 51.96, scaled to 50 along it; hip
    (200 N m): (100, 100, 100), norm 173.2, sum 300: kept as given; knee (150 N m): -170
    clipped to -150; an unnamed joint gets zero."""
    held = character.command_torques(
        {
            "chest": np.array([300.0, 400.0, 0.0]),
            "neck": np.array([30.0, 30.0, 30.0]),
            "right_hip": np.array([100.0, 100.0, 100.0]),
            "right_knee": np.array([-170.0]),
        }
    )
    assert held["chest"] == pytest.approx([120.0, 160.0, 0.0], abs=1e-12)
    assert held["neck"] == pytest.approx([50.0 / math.sqrt(3)] * 3, abs=1e-12)
    assert np.array_equal(held["right_hip"], [100.0, 100.0, 100.0])
    assert held["right_knee"] == pytest.approx([-TORQUE_LIMITS_NM["right_knee"]])
    assert np.array_equal(held["left_hip"], np.zeros(3))
    # What is re-sent every physics step is what was returned.
    for spec, sent in zip(character.model.actuated_joints, character._held_torques, strict=True):
        assert sent == held[spec.name].tolist(), spec.name
