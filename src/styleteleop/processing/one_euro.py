"""The joint filter of section 4.3: the 1-euro filter (eq 8; Casiez, Roussel, Vogel, CHI 2012).

Pure step functions with explicit state and ``dt`` for values (angles, positions: any array,
filtered element by element) and for rotations (quaternions ``[x, y, z, w]``, filtered in
the tangent space at the previous output), and two thin stateful wrappers.

Deviation from eq 8 as printed: the paper's cutoff ``f_C = f_cmin + beta |(q_flt_{i+1} -
q_flt_i) / T_e|`` uses the *new* filtered value, which makes the equation implicit, and it
does not low-pass the speed. We implement the published algorithm of [35] (Casiez et al.
2012, and its reference implementation https://github.com/casiez/OneEuroFilter): the speed
is ``(x_{i+1} - x_flt_i) / T_e`` smoothed by a first-order low-pass at ``derivative_cutoff_hz``,
and each low-pass uses ``alpha = 1 / (1 + tau / T_e)``, ``tau = 1 / (2 pi f_C)``, which is
eq 8's ``(x + tau/T_e q_flt) / (1 + tau/T_e)`` rearranged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from styleteleop.processing import quaternion


@dataclass(frozen=True)
class OneEuroConfig:
    """Tuning of the 1-euro filter; defaults are the paper's Figure 5a {beta = 1, f_cmin = 1}.

    Attributes:
        min_cutoff_hz: cutoff [Hz] at zero speed (``f_cmin``): lower removes more jitter.
        beta: cutoff slope [Hz per (unit/s)] with speed: higher removes more lag.
        derivative_cutoff_hz: cutoff [Hz] of the low-pass on the speed (``d_cutoff`` in [35]).
    """

    min_cutoff_hz: float = 1.0
    beta: float = 1.0
    derivative_cutoff_hz: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.min_cutoff_hz) and self.min_cutoff_hz > 0):
            raise ValueError(f"min_cutoff_hz must be > 0, got {self.min_cutoff_hz}")
        if not (math.isfinite(self.beta) and self.beta >= 0):
            raise ValueError(f"beta must be >= 0, got {self.beta}")
        if not (math.isfinite(self.derivative_cutoff_hz) and self.derivative_cutoff_hz > 0):
            raise ValueError(f"derivative_cutoff_hz must be > 0, got {self.derivative_cutoff_hz}")


def smoothing_factor(cutoff_hz: np.ndarray | float, dt_s: float) -> np.ndarray:
    """Eq 8's first-order low-pass weight ``alpha = 1 / (1 + tau / T_e)``, ``tau = 1/(2 pi f_C)``.

    ``q_flt_{i+1} = alpha x_{i+1} + (1 - alpha) q_flt_i`` is eq 8 with this alpha.
    """
    tau_s = 1.0 / (2.0 * np.pi * np.asarray(cutoff_hz, dtype=np.float64))
    return 1.0 / (1.0 + tau_s / dt_s)


def adaptive_cutoff_hz(speed: np.ndarray, config: OneEuroConfig) -> np.ndarray:
    """Eq 8's ``f_C = f_cmin + beta |speed|`` (speed in units per second)."""
    return config.min_cutoff_hz + config.beta * np.abs(speed)


@dataclass(frozen=True)
class OneEuroState:
    """State of a 1-euro filter on values.

    Attributes:
        value: the last filtered value (same shape as the input; NaN where never seen).
        speed_per_s: the low-passed speed [units/s], same shape.
    """

    value: np.ndarray
    speed_per_s: np.ndarray


def one_euro_init(value: np.ndarray | float) -> OneEuroState:
    """State after the first sample: output equals input, speed zero (as in [35])."""
    value = np.array(value, dtype=np.float64)
    return OneEuroState(value=value, speed_per_s=np.zeros_like(value))


def one_euro_step(
    state: OneEuroState, value: np.ndarray | float, dt_s: float, config: OneEuroConfig
) -> OneEuroState:
    """One 1-euro update (eq 8) of every element of ``value`` after ``dt_s`` seconds.

    An element that is NaN in the input keeps its state (an untracked joint holds); an element
    seen for the first time (NaN state, finite input) starts at the input.
    """
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    value = np.asarray(value, dtype=np.float64)
    speed_raw = (value - state.value) / dt_s
    speed = state.speed_per_s + smoothing_factor(config.derivative_cutoff_hz, dt_s) * (
        speed_raw - state.speed_per_s
    )
    alpha = smoothing_factor(adaptive_cutoff_hz(speed, config), dt_s)
    filtered = state.value + alpha * (value - state.value)
    seen = np.isfinite(value)
    first = seen & ~np.isfinite(state.value)
    if seen.all() and not first.any():  # the usual case: nothing to hold or start
        return OneEuroState(value=filtered, speed_per_s=speed)
    filtered = np.where(first, value, np.where(seen, filtered, state.value))
    speed = np.where(first, 0.0, np.where(seen, speed, state.speed_per_s))
    return OneEuroState(value=filtered, speed_per_s=speed)


@dataclass(frozen=True)
class RotationOneEuroState:
    """State of a 1-euro filter on N rotations.

    Attributes:
        rotation_xyzw: (N, 4) last filtered unit quaternions [x, y, z, w], sign continuous
            from step to step; NaN rows for rotations never seen.
        angular_speed_in_world_rad_per_s: (N, 3) low-passed angular velocity [rad/s], world
            frame (the tangent space at the previous output, ``log(q_new q_prev^-1) / dt``).
    """

    rotation_xyzw: np.ndarray
    angular_speed_in_world_rad_per_s: np.ndarray


def rotation_one_euro_init(rotation_xyzw: np.ndarray) -> RotationOneEuroState:
    """State after the first sample of (N, 4) quaternions [x, y, z, w]."""
    rotation_xyzw = np.array(rotation_xyzw, dtype=np.float64).reshape(-1, 4)
    return RotationOneEuroState(
        rotation_xyzw=rotation_xyzw,
        angular_speed_in_world_rad_per_s=np.zeros((len(rotation_xyzw), 3)),
    )


def _normalized_or_identity(quaternions_xyzw: np.ndarray, finite_rows: np.ndarray) -> np.ndarray:
    """Unit quaternions with NaN rows (``~finite_rows``) replaced by identity (scipy refuses
    NaN rows)."""
    if finite_rows.all():  # the usual case: the same division without the masking
        return quaternions_xyzw / np.linalg.norm(quaternions_xyzw, axis=1, keepdims=True)
    safe = np.where(finite_rows[:, None], quaternions_xyzw, 0)
    safe[~finite_rows, 3] = 1.0
    return safe / np.linalg.norm(safe, axis=1, keepdims=True)


def rotation_one_euro_step(
    state: RotationOneEuroState, rotation_xyzw: np.ndarray, dt_s: float, config: OneEuroConfig
) -> RotationOneEuroState:
    """One 1-euro update (eq 8) of N rotations in the tangent space at the previous output.

    The increment ``log(q_new q_prev^-1)`` is the shortest rotation, so ``q`` and ``-q`` give
    the same result (continuous across sign flips). The speed is the norm of the angular
    velocity; the output moves by ``alpha`` of the increment: ``exp(alpha log(...)) q_prev``.
    NaN rows hold their state; rows seen for the first time start at the input.
    """
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    rotation_xyzw = np.asarray(rotation_xyzw, dtype=np.float64).reshape(-1, 4)
    seen = np.isfinite(rotation_xyzw).all(axis=1)
    seen_before = np.isfinite(state.rotation_xyzw).all(axis=1)
    # Row by row in Python floats: faster than array arithmetic for ~10 rows (see
    # processing.quaternion), with scipy Rotation's arithmetic.
    previous = [
        quaternion.normalized(q)
        for q in _normalized_or_identity(state.rotation_xyzw, seen_before).tolist()
    ]
    new = [quaternion.normalized(q) for q in _normalized_or_identity(rotation_xyzw, seen).tolist()]
    increment_rotvec = np.array(
        [
            quaternion.as_rotvec(quaternion.compose(q_new, quaternion.inverse(q_previous)))
            for q_new, q_previous in zip(new, previous, strict=True)
        ]
    )
    velocity_raw = increment_rotvec / dt_s
    velocity = state.angular_speed_in_world_rad_per_s + smoothing_factor(
        config.derivative_cutoff_hz, dt_s
    ) * (velocity_raw - state.angular_speed_in_world_rad_per_s)
    speed = np.linalg.norm(velocity, axis=1)
    alpha = smoothing_factor(adaptive_cutoff_hz(speed, config), dt_s)
    filtered = np.array(
        [
            quaternion.compose(quaternion.from_rotvec(step), q_previous)
            for step, q_previous in zip(
                (alpha[:, None] * increment_rotvec).tolist(), previous, strict=True
            )
        ]
    )
    # Keep the sign of the previous output so consumers see a continuous quaternion path.
    filtered *= np.where(np.sum(filtered * state.rotation_xyzw, axis=1) < 0, -1.0, 1.0)[:, None]

    first = seen & ~seen_before
    held = ~seen
    if first.any():
        filtered[first] = (
            rotation_xyzw[first] / np.linalg.norm(rotation_xyzw[first], axis=1)[:, None]
        )
        velocity[first] = 0.0
    if held.any():
        filtered[held] = state.rotation_xyzw[held]
        velocity[held] = state.angular_speed_in_world_rad_per_s[held]
    return RotationOneEuroState(rotation_xyzw=filtered, angular_speed_in_world_rad_per_s=velocity)


class OneEuroFilter:
    """Stateful 1-euro filter on values of a fixed shape (a thin wrapper of `one_euro_step`)."""

    def __init__(self, config: OneEuroConfig | None = None) -> None:
        self.config = config or OneEuroConfig()
        self.state: OneEuroState | None = None

    def __call__(self, value: np.ndarray | float, dt_s: float) -> np.ndarray:
        """Filter one sample taken ``dt_s`` seconds after the previous one; returns a copy."""
        if self.state is None:
            self.state = one_euro_init(value)
        else:
            self.state = one_euro_step(self.state, value, dt_s, self.config)
        return self.state.value.copy()

    def reset(self) -> None:
        self.state = None


class RotationOneEuroFilter:
    """Stateful 1-euro filter on (N, 4) quaternions [x, y, z, w]."""

    def __init__(self, config: OneEuroConfig | None = None) -> None:
        self.config = config or OneEuroConfig()
        self.state: RotationOneEuroState | None = None

    def __call__(self, rotation_xyzw: np.ndarray, dt_s: float) -> np.ndarray:
        """Filter one sample taken ``dt_s`` seconds after the previous one; returns (N, 4)."""
        if self.state is None:
            self.state = rotation_one_euro_init(rotation_xyzw)
        else:
            self.state = rotation_one_euro_step(self.state, rotation_xyzw, dt_s, self.config)
        return self.state.rotation_xyzw.copy()

    def reset(self) -> None:
        self.state = None
