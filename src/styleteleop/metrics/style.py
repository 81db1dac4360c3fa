"""Style fidelity: how well a character's style-feature series follows the operator's."""

from __future__ import annotations

import numpy as np


def correlation(operator_series: np.ndarray, character_series: np.ndarray) -> float:
    """Pearson correlation of two equally sampled 1-D series (NaN samples dropped)."""
    a, b = np.asarray(operator_series, float), np.asarray(character_series, float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep] - a[keep].mean(), b[keep] - b[keep].mean()
    denominator = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / denominator) if denominator > 0 else float("nan")


def amplitude_ratio(operator_series: np.ndarray, character_series: np.ndarray) -> float:
    """Standard deviation of the character's series over the operator's (1 = same amplitude)."""
    a, b = np.asarray(operator_series, float), np.asarray(character_series, float)
    keep = np.isfinite(a) & np.isfinite(b)
    operator_std = a[keep].std()
    return float(b[keep].std() / operator_std) if operator_std > 0 else float("nan")
