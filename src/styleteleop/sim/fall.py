"""The project's fall definition (DESIGN.md, metrics)."""

from __future__ import annotations

from styleteleop.sim.character import FOOT_LINKS, CharacterState

FALL_ROOT_HEIGHT_M = 0.4


def detect_fall(state: CharacterState, min_root_height_m: float = FALL_ROOT_HEIGHT_M) -> bool:
    """True when a link other than the two feet touches the ground, or the root is below 0.4 m."""
    non_feet = state.links_touching_ground - set(FOOT_LINKS.values())
    return bool(non_feet) or float(state.root_position_in_world_m[2]) < min_root_height_m
