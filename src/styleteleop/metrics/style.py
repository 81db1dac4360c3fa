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


def delayed_correlation(
    operator_series: np.ndarray, character_series: np.ndarray, max_delay_samples: int
) -> tuple[float, int]:
    """The largest `correlation` of the operator's series with the character's delayed by d
    samples, 0 <= d <= ``max_delay_samples`` (operator[t] against character[t + d]): (that
    correlation, d). (NaN, 0) when no delay gives one."""
    a, b = np.asarray(operator_series, float), np.asarray(character_series, float)
    best, best_delay = float("nan"), 0
    for delay in range(min(max(max_delay_samples, 0), len(a) - 2) + 1):
        value = correlation(a[: len(a) - delay], b[delay:])
        if value > best or (np.isnan(best) and np.isfinite(value)):
            best, best_delay = value, delay
    return best, best_delay


def amplitude_ratio(operator_series: np.ndarray, character_series: np.ndarray) -> float:
    """Standard deviation of the character's series over the operator's (1 = same amplitude)."""
    a, b = np.asarray(operator_series, float), np.asarray(character_series, float)
    keep = np.isfinite(a) & np.isfinite(b)
    operator_std = a[keep].std()
    return float(b[keep].std() / operator_std) if operator_std > 0 else float("nan")


def separation(samples_a: np.ndarray, samples_b: np.ndarray) -> float:
    """|mean_a - mean_b| / sqrt((var_a + var_b) / 2): the difference of two series' means in
    units of their pooled within-series standard deviation (Cohen's d; NaN samples dropped).

    Infinite when the means differ and neither series varies; NaN when either is empty.
    """
    a, b = (np.asarray(s, float) for s in (samples_a, samples_b))
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size == 0 or b.size == 0:
        return float("nan")
    difference = abs(a.mean() - b.mean())
    spread = np.sqrt(0.5 * (a.var() + b.var()))
    if spread == 0:
        return 0.0 if difference == 0 else float("inf")
    return float(difference / spread)
