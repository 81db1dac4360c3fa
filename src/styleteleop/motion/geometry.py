"""Leg geometry of a body (character or operator), as explicit inputs to section 5.

The integrator fills these from the real character model (and the operator's body
measurement); section 5 never reads the simulator itself.

Pelvis frame (the rest pose every joint rotation of `motion` is relative to): +X forward,
+Y to the body's left, +Z up; in the rest pose each leg hangs straight down along -Z and the
foot points along +X.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np


class Side(Enum):
    """A body side."""

    LEFT = "left"
    RIGHT = "right"

    @property
    def other(self) -> Side:
        return Side.RIGHT if self is Side.LEFT else Side.LEFT


def _positive(name: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value}")


@dataclass(frozen=True)
class LegGeometry:
    """One leg.

    Attributes:
        hip_offset_in_pelvis_m: (3,) hip joint centre relative to the pelvis (root) origin,
            in the pelvis frame [m].
        thigh_length_m: hip joint centre to knee joint centre [m].
        shank_length_m: knee joint centre to ankle joint centre [m].
        ankle_height_m: ankle joint centre above the ground when the foot is flat on it [m].
    """

    hip_offset_in_pelvis_m: tuple[float, float, float]
    thigh_length_m: float
    shank_length_m: float
    ankle_height_m: float

    def __post_init__(self) -> None:
        offset = np.asarray(self.hip_offset_in_pelvis_m, dtype=np.float64)
        if offset.shape != (3,) or not np.isfinite(offset).all():
            raise ValueError(f"hip_offset_in_pelvis_m must be 3 finite numbers, got {offset}")
        object.__setattr__(self, "hip_offset_in_pelvis_m", tuple(float(v) for v in offset))
        _positive("thigh_length_m", self.thigh_length_m)
        _positive("shank_length_m", self.shank_length_m)
        _positive("ankle_height_m", self.ankle_height_m)


@dataclass(frozen=True)
class LowerBodyGeometry:
    """Both legs.

    Attributes:
        left, right: the legs.
    """

    left: LegGeometry
    right: LegGeometry

    def leg(self, side: Side) -> LegGeometry:
        return self.left if side is Side.LEFT else self.right

    @property
    def leg_length_m(self) -> float:
        """H of eq 9 as this project reads it: thigh + shank, the mean of the two legs [m]."""
        return 0.5 * sum(leg.thigh_length_m + leg.shank_length_m for leg in (self.left, self.right))

    @property
    def hip_line_below_pelvis_m(self) -> float:
        """How far the hip joint centres sit below the pelvis point, the mean of both [m]."""
        return -0.5 * (self.left.hip_offset_in_pelvis_m[2] + self.right.hip_offset_in_pelvis_m[2])
