"""The floor filter of section 4.3 for the operator's COM (threshold 0.01 m in the paper).

The paper gives no equation: "a threshold value is set for the floor range of the filter"
and Figure 5b shows a stepped COM that the interpolation then smooths (floor filter first,
interpolation second). We read it as a per-axis dead band: the output holds its value while
the input stays within ``threshold_m`` of it and jumps to the input once it leaves that
range. Per axis, because Figure 5b filters the COM's X coordinate on its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FloorFilterConfig:
    """Attributes:
    threshold_m: half-width [m] of the range around the held value the input may move in
        without changing the output (the paper's 0.01 m).
    """

    threshold_m: float = 0.01

    def __post_init__(self) -> None:
        if not (math.isfinite(self.threshold_m) and self.threshold_m >= 0):
            raise ValueError(f"threshold_m must be >= 0, got {self.threshold_m}")


def floor_filter_step(held_m: np.ndarray, value_m: np.ndarray, threshold_m: float) -> np.ndarray:
    """The floor filter's output: ``held`` where ``|value - held| <= threshold``, else ``value``.

    Element by element. A NaN input holds; a NaN held value (never seen) takes the input.
    """
    held_m = np.asarray(held_m, dtype=np.float64)
    value_m = np.asarray(value_m, dtype=np.float64)
    follow = np.abs(value_m - held_m) > threshold_m
    follow |= ~np.isfinite(held_m)
    follow &= np.isfinite(value_m)
    return np.where(follow, value_m, held_m)


class FloorFilter:
    """Stateful floor filter (a thin wrapper of `floor_filter_step`)."""

    def __init__(self, config: FloorFilterConfig | None = None) -> None:
        self.config = config or FloorFilterConfig()
        self.held_m: np.ndarray | None = None

    def __call__(self, value_m: np.ndarray) -> np.ndarray:
        """Filter one sample (e.g. the COM position [m] in the world frame); returns a copy."""
        value_m = np.asarray(value_m, dtype=np.float64)
        if self.held_m is None:
            self.held_m = value_m.copy()
        else:
            self.held_m = floor_filter_step(self.held_m, value_m, self.config.threshold_m)
        return self.held_m.copy()

    def reset(self) -> None:
        self.held_m = None
