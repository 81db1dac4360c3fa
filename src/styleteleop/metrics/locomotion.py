"""Whether the character actually walked: its own steps and how far it went.

A character that stays in double stance while the operator walks can go on standing for
seconds: fall time and sync delay alone do not show it (the contact-based sync delay even
matches the stumbles of a shuffling character). These two figures do.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

SINGLE_STANCES = ("LS", "RS")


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


def com_travel_ratio(
    character_com_in_world_m: np.ndarray,
    operator_com_in_world_m: np.ndarray,
    operator_to_character_scale: float,
) -> float:
    """The character's horizontal COM displacement (first to last sample) over the operator's
    scaled to the character's size (H_C / H_H): 1 went as far as the operator, 0 stayed put.

    NaN when the operator went less than 0.1 m (scaled): marching or standing in place, where
    a ratio of two small displacements says nothing.
    """
    character = np.asarray(character_com_in_world_m, dtype=float)[:, :2]
    operator = np.asarray(operator_com_in_world_m, dtype=float)[:, :2]
    operator_travel_m = operator_to_character_scale * float(
        np.linalg.norm(operator[-1] - operator[0])
    )
    if operator_travel_m < 0.1:
        return float("nan")
    return float(np.linalg.norm(character[-1] - character[0])) / operator_travel_m
