"""Whether the character actually walked: its own steps and how far it went.

A character that stays in double stance while the operator walks can go on standing for
seconds: fall time and sync delay alone do not show it (the contact-based sync delay even
matches the stumbles of a shuffling character). These figures do: the steps, how far the
character went and in which direction, against the operator.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

SINGLE_STANCES = ("LS", "RS")
MIN_TRAVEL_M = 0.1  # less than this [m] is marching or standing in place


def single_stances_entered(stances: Sequence[str]) -> int:
    """How many single stances a stance sequence ("LS", "RS", "DS" per tick) enters from
    double stance (a step: one lift-off); one it starts in counts too (a recording that begins
    mid-step, as the walk clip does in right stance)."""
    padded = ["DS", *stances]
    return sum(
        1
        for previous, current in zip(padded[:-1], padded[1:], strict=True)
        if previous == "DS" and current in SINGLE_STANCES
    )


def horizontal_travel_m(positions_in_world_m: np.ndarray) -> np.ndarray:
    """|(x, y) - (x0, y0)| [m] of (n, 3) world positions from the first one."""
    positions = np.asarray(positions_in_world_m, dtype=float)
    return np.linalg.norm(positions[:, :2] - positions[0, :2], axis=1)


def com_travel_ratio(
    character_com_in_world_m: np.ndarray,
    operator_com_in_world_m: np.ndarray,
    operator_to_character_scale: float,
) -> float:
    """The character's horizontal COM displacement (first to last sample) over the operator's
    scaled to the character's size (H_C / H_H): 1 went as far as the operator, 0 stayed put.

    NaN when the operator went less than `MIN_TRAVEL_M` (scaled): marching or standing in
    place, where a ratio of two small displacements says nothing.
    """
    operator_travel_m = operator_to_character_scale * float(
        horizontal_travel_m(operator_com_in_world_m)[-1]
    )
    if operator_travel_m < MIN_TRAVEL_M:
        return float("nan")
    return float(horizontal_travel_m(character_com_in_world_m)[-1]) / operator_travel_m


def com_travel_direction_error_deg(
    character_com_in_world_m: np.ndarray, operator_com_in_world_m: np.ndarray
) -> float:
    """The angle [deg, in (-180, 180], counter-clockwise seen from above] from the operator's
    horizontal COM displacement (first to last sample, in the character's world) to the
    character's: 0 went the operator's way, 90 side-stepped to its left.

    NaN when either went less than `MIN_TRAVEL_M` (unscaled): no direction to speak of.
    """
    displacements = [
        np.asarray(positions, dtype=float)[-1, :2] - np.asarray(positions, dtype=float)[0, :2]
        for positions in (operator_com_in_world_m, character_com_in_world_m)
    ]
    if min(float(np.linalg.norm(d)) for d in displacements) < MIN_TRAVEL_M:
        return float("nan")
    operator, character = displacements
    cross = operator[0] * character[1] - operator[1] * character[0]
    return math.degrees(math.atan2(cross, float(operator @ character)))
