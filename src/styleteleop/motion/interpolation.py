"""Interpolation: a smoothstep weight, a first-order low-pass step, and the spherical
interpolation of two rotations on float quaternions, bit-identical to scipy.

`scipy.spatial.transform.Slerp` costs ~150 us to build and call for one pair of rotations
(`slerp` ~3 us); the motion stage slerps up to ten pairs a tick (the engage blend, eq 11).
For two key times
0 and 1, scipy 1.17's Slerp is ``q0 * exp(w * log(q0^-1 q1))`` (its ``rotvecs`` are
``(q0.inv() * q1).as_rotvec()``, its alpha is ``(w - 0) / (1 - 0)``, exactly w), which
`slerp` repeats with `processing.quaternion`'s scipy-exact functions.
"""

from __future__ import annotations

import numpy as np

from styleteleop.processing import quaternion
from styleteleop.processing.quaternion import Quaternion


def slerp(start: np.ndarray, end: np.ndarray, weight: float) -> Quaternion:
    """The rotation a fraction ``weight`` in [0, 1] of the way from ``start`` to ``end``
    (xyzw, any length: both are normalised first) along the shorter arc: weight 0 gives
    start, 1 gives end. Equal to ``Slerp([0, 1], Rotation.from_quat([start, end]))(weight)``.

    Raises:
        ValueError: weight is outside [0, 1] (Slerp's own range check).
    """
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"slerp weight must be in [0, 1], got {weight}")
    origin = quaternion.normalized(tuple(np.asarray(start, dtype=np.float64).tolist()))
    target = quaternion.normalized(tuple(np.asarray(end, dtype=np.float64).tolist()))
    x, y, z = quaternion.as_rotvec(quaternion.compose(quaternion.inverse(origin), target))
    return quaternion.compose(origin, quaternion.from_rotvec((x * weight, y * weight, z * weight)))


def smoothstep(x: float) -> float:
    """0 below 0, 1 above 1, C1-smooth in between."""
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


def low_passed(previous: float, value: float, timestep_s: float, time_constant_s: float) -> float:
    """A first-order low-pass's next value: ``timestep_s / (time_constant_s + timestep_s)`` of
    the way from ``previous`` to ``value`` (the value itself at a time constant of 0)."""
    if timestep_s + time_constant_s == 0:
        return value
    return previous + timestep_s / (time_constant_s + timestep_s) * (value - previous)
