"""Interpolation from the capture rate (16-30 Hz) to the control rate (133 Hz), section 4.3.

Two things live here:

* `eq7_interpolation_step` / `eq7_interpolate`: eq 7 exactly as printed,
  ``q_{n,i+1} = (q_ref_{n+1} - q_{n,i}) k i + q_{n,i}``, ``k = f_mcp / f_itp``.
  Read with ``i = 1 .. N`` control steps per capture period (``N = 1/k``; the text calls ``k``
  "the number of interpolations", but ``f_mcp / f_itp`` is its reciprocal), the gain ``k i``
  grows from ``k`` to ``N k = 1``, so the last step lands on ``q_ref_{n+1}`` exactly and the
  next period starts from it: the curve passes through every reference point, continuously,
  one capture period late. That holds only when ``N`` is an integer. At the paper's own rates
  (16 Hz into 133 Hz, ``N = 8.31``) a period of 8 steps stops short by ``prod(1 - i k)``
  (0.015 % of the step) and a period of 9 overshoots; with jittered or dropped frames ``N``
  changes from period to period and the recursion is not defined.

* `StreamingInterpolator` (values) and `StreamingRotationInterpolator` (quaternions): what the
  text describes ("reach the next mocap data from the past", "a smooth trajectory connecting
  all the reference points"), robust to jitter, drops and untracked joints. Deviation from
  eq 7, named: on each new frame the output starts from where it is and moves to the new
  sample over one capture period, at constant speed (slerp for rotations), i.e. with eq 7's
  endpoints (first gain ``k``, last gain 1) but the linear arrival schedule
  ``gain = dt / (time left)``, which is defined for any real interval. Properties:
  continuous in time always (each segment starts at the current output); passes through a
  sample when the next one comes one period later; lag = one capture period (the median of
  the recent frame intervals), the least a causal interpolator that reaches each sample can
  have. A late or dropped frame makes the output wait at the last sample; an early frame
  retargets from the current output.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from styleteleop.processing import quaternion


def eq7_interpolation_step(
    interpolated: np.ndarray, reference_next: np.ndarray, k: float, i: int
) -> np.ndarray:
    """Eq 7: ``q_{n,i+1} = (q_ref_{n+1} - q_{n,i}) k i + q_{n,i}``."""
    interpolated = np.asarray(interpolated, dtype=np.float64)
    return (np.asarray(reference_next, dtype=np.float64) - interpolated) * k * i + interpolated


def eq7_interpolate(
    references: np.ndarray, capture_rate_hz: float, control_rate_hz: float
) -> np.ndarray:
    """Eq 7 run over a whole reference series: the control-rate samples, literally.

    Args:
        references: (M, ...) reference values at the capture rate.
        capture_rate_hz: ``f_mcp``. control_rate_hz: ``f_itp``.

    Returns:
        (S, ...) values at the control rate, starting at ``references[0]``; capture period n
        takes the control steps whose times fall in it (``floor`` of the running time ratio),
        with ``i = 1, 2, ...`` restarting at each reference and ``k = f_mcp / f_itp``.
    """
    references = np.asarray(references, dtype=np.float64)
    k = capture_rate_hz / control_rate_hz
    step_count = int(math.floor((len(references) - 1) / k + 1e-9))
    # Control step s lies in capture period floor(s k); i counts steps within the period.
    period_of_step = np.floor(np.arange(step_count) * k + 1e-9).astype(int)
    outputs = [references[0]]
    value = references[0]
    i = 0
    for step in range(step_count):
        i = 1 if step == 0 or period_of_step[step] != period_of_step[step - 1] else i + 1
        value = eq7_interpolation_step(value, references[period_of_step[step] + 1], k, i)
        outputs.append(value)
    return np.array(outputs)


@dataclass(frozen=True)
class InterpolationConfig:
    """Attributes:
    initial_capture_rate_hz: capture rate [Hz] assumed until two frames have arrived.
    rate_window_frames: how many recent frame intervals the capture period is the median of
        (robust to one dropped or jittered frame).
    """

    initial_capture_rate_hz: float = 30.0
    rate_window_frames: int = 9

    def __post_init__(self) -> None:
        if not (math.isfinite(self.initial_capture_rate_hz) and self.initial_capture_rate_hz > 0):
            raise ValueError(
                f"initial_capture_rate_hz must be > 0, got {self.initial_capture_rate_hz}"
            )
        if self.rate_window_frames < 1:
            raise ValueError(f"rate_window_frames must be >= 1, got {self.rate_window_frames}")


class _CapturePeriod:
    """The capture period [s]: median of the last frame intervals."""

    def __init__(self, config: InterpolationConfig) -> None:
        self._intervals_s: deque[float] = deque(maxlen=config.rate_window_frames)
        self._initial_s = 1.0 / config.initial_capture_rate_hz
        self.last_frame_time_s: float | None = None

    def push(self, frame_time_s: float) -> float:
        if self.last_frame_time_s is not None:
            if not frame_time_s > self.last_frame_time_s:
                raise ValueError(
                    f"frame times must increase: {frame_time_s} after {self.last_frame_time_s}"
                )
            self._intervals_s.append(frame_time_s - self.last_frame_time_s)
        self.last_frame_time_s = float(frame_time_s)
        return self.period_s

    @property
    def period_s(self) -> float:
        if not self._intervals_s:
            return self._initial_s
        # np.median's value, without its ~20 us of array handling on <= 9 floats: the middle
        # interval, or the mean (a + b) / 2 of the two middle ones.
        ordered = sorted(self._intervals_s)
        middle = len(ordered) // 2
        if len(ordered) % 2:
            return ordered[middle]
        return (ordered[middle - 1] + ordered[middle]) / 2


class _ArrivalInterpolator:
    """The arrival schedule shared by values and rotations: per row, a segment from a start
    value to a target sample over one capture period; subclasses say how to blend."""

    def __init__(self, config: InterpolationConfig | None = None) -> None:
        self.config = config or InterpolationConfig()
        self._period = _CapturePeriod(self.config)
        self._start: np.ndarray | None = None  # per row: segment start value
        self._target: np.ndarray | None = None  # per row: segment end value (a sample)
        self._start_time_s: np.ndarray | None = None  # per row [s]
        self._duration_s: np.ndarray | None = None  # per row [s]

    @property
    def capture_period_s(self) -> float:
        """The current capture period [s]: the interpolator's lag behind the capture."""
        return self._period.period_s

    def _prepare(self, value: np.ndarray) -> np.ndarray:
        return np.array(value, dtype=np.float64)

    def _blend(self, start: np.ndarray, target: np.ndarray, fraction: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    @staticmethod
    def _rows_present(value: np.ndarray) -> np.ndarray:
        return np.isfinite(value.reshape(len(value), -1)).all(axis=1)

    def push(self, frame_time_s: float, value: np.ndarray) -> None:
        """A frame captured at ``frame_time_s`` [s] has arrived with ``value`` (NaN rows:
        missing in this frame)."""
        value = self._prepare(value)
        period_s = self._period.push(frame_time_s)
        if self._target is None:
            self._start = value.copy()
            self._target = value.copy()
            self._start_time_s = np.full(len(value), float(frame_time_s))
            self._duration_s = np.full(len(value), period_s)
            return
        current = self.sample(frame_time_s)
        present = self._rows_present(value)
        never_seen = ~self._rows_present(self._target)
        retarget = present & ~never_seen
        self._start[retarget] = current[retarget]
        self._start_time_s[retarget] = frame_time_s
        self._duration_s[retarget] = period_s
        # A row seen for the first time starts at its sample (nothing to move from).
        appear = present & never_seen
        self._start[appear] = value[appear]
        self._start_time_s[appear] = frame_time_s
        self._target[present] = value[present]

    def sample(self, t_s: float) -> np.ndarray:
        """The interpolated value at control time ``t_s`` [s] (NaN rows never seen yet)."""
        if self._target is None:
            raise RuntimeError("sample() before the first push()")
        # np.clip's arithmetic (max, then min) without its Python-level dispatch; equal to it
        # but for the sign of a zero fraction, which t_s - start (equal floats: +0.0) never gives.
        fraction = np.minimum(np.maximum((t_s - self._start_time_s) / self._duration_s, 0.0), 1.0)
        return self._blend(self._start, self._target, fraction)


class StreamingInterpolator(_ArrivalInterpolator):
    """Causal capture-to-control-rate interpolation of values of a fixed shape (N, ...).

    Row n (a joint position, an angle) is missing in a frame when any of its entries is NaN:
    that row finishes its segment and holds, while the other rows go on.
    """

    def _blend(self, start: np.ndarray, target: np.ndarray, fraction: np.ndarray) -> np.ndarray:
        return start + (target - start) * fraction.reshape((-1,) + (1,) * (start.ndim - 1))


class StreamingRotationInterpolator(_ArrivalInterpolator):
    """Causal capture-to-control-rate interpolation of (N, 4) quaternions [x, y, z, w].

    Same schedule as `StreamingInterpolator`, along the shortest great arc (slerp); a NaN row
    is a missing rotation. Output signs are kept continuous with the segment start.
    """

    def __init__(self, config: InterpolationConfig | None = None) -> None:
        super().__init__(config)
        # Per segment (start and target change only on a push): the rows present, each row's
        # unit start and its arc to the target; the 4-5 samples of a segment reuse them.
        self._segments: tuple[np.ndarray, list[tuple[tuple, tuple]]] | None = None

    def push(self, frame_time_s: float, value: np.ndarray) -> None:
        super().push(frame_time_s, value)
        self._segments = None

    def _prepare(self, value: np.ndarray) -> np.ndarray:
        quats = np.array(value, dtype=np.float64).reshape(-1, 4)
        present = self._rows_present(quats)
        quats[present] /= np.linalg.norm(quats[present], axis=1)[:, None]
        return quats

    def _arcs(self, start: np.ndarray, target: np.ndarray) -> list[tuple[tuple, tuple]]:
        """Per present row: the unit start and the rotation vector from start to target."""
        arcs = []
        for start_q, target_q in zip(start.tolist(), target.tolist(), strict=True):
            start_rotation = quaternion.normalized(start_q)
            # as_rotvec is the shortest rotation from start to target, whatever their signs.
            arc_rotvec = quaternion.as_rotvec(
                quaternion.compose(
                    quaternion.inverse(start_rotation), quaternion.normalized(target_q)
                )
            )
            arcs.append((start_rotation, arc_rotvec))
        return arcs

    def _blend(self, start: np.ndarray, target: np.ndarray, fraction: np.ndarray) -> np.ndarray:
        output = np.full_like(start, np.nan)
        # start and target are this interpolator's segment (`sample` passes them), which only
        # a push changes: its arcs are computed once per segment.
        if self._segments is None:
            rows = self._rows_present(target)
            self._segments = (rows, self._arcs(start[rows], target[rows]))
        rows, arcs = self._segments
        if not rows.any():
            return output
        # Row by row in Python floats: faster than array arithmetic for ~10 rows (see
        # processing.quaternion), with scipy Rotation's arithmetic.
        blended = [
            quaternion.compose(
                start_rotation, quaternion.from_rotvec([fraction_of_arc * v for v in arc_rotvec])
            )
            for (start_rotation, arc_rotvec), fraction_of_arc in zip(
                arcs, fraction[rows].tolist(), strict=True
            )
        ]
        quats = np.array(blended)
        quats *= np.where(np.sum(quats * start[rows], axis=1) < 0, -1.0, 1.0)[:, None]
        output[rows] = quats
        return output
