"""COM lag: the time shift that best aligns the operator's and the character's COM velocity."""

from __future__ import annotations

import numpy as np


def com_lag_s(
    operator_com_velocity_in_world_m_per_s: np.ndarray,
    character_com_velocity_in_world_m_per_s: np.ndarray,
    sample_period_s: float,
    max_lag_s: float = 1.0,
) -> float:
    """The shift [s] maximising the cross-correlation of the horizontal COM velocities.

    Both series are (N, 2) or (N, 3) on the same time grid (only x and y are used); the
    operator's is already scaled to the character's size. Positive: the character lags.
    The correlation at each shift is normalised by the overlap, so long shifts are not
    favoured or penalised by the number of samples they keep.
    """
    operator = np.asarray(operator_com_velocity_in_world_m_per_s, dtype=float)[:, :2]
    character = np.asarray(character_com_velocity_in_world_m_per_s, dtype=float)[:, :2]
    if operator.shape != character.shape:
        raise ValueError("both velocity series must have the same shape")
    operator = operator - operator.mean(axis=0)
    character = character - character.mean(axis=0)
    max_shift = min(int(round(max_lag_s / sample_period_s)), len(operator) - 2)
    best_shift, best_score = 0, -np.inf
    for shift in range(-max_shift, max_shift + 1):
        if shift >= 0:
            a, b = operator[: len(operator) - shift], character[shift:]
        else:
            a, b = operator[-shift:], character[: len(character) + shift]
        denominator = np.sqrt((a * a).sum() * (b * b).sum())
        score = (a * b).sum() / denominator if denominator > 0 else -np.inf
        if score > best_score:
            best_shift, best_score = shift, score
    return best_shift * sample_period_s
