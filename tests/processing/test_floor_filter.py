"""The floor filter: holds within its threshold, follows beyond it."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.processing.floor_filter import FloorFilter, FloorFilterConfig, floor_filter_step


def test_holds_within_threshold_and_follows_beyond() -> None:
    held = np.array([0.0, 1.0, 2.0])
    value = np.array([0.009, 1.0 - 0.011, 2.5])
    np.testing.assert_array_equal(floor_filter_step(held, value, 0.01), [0.0, 0.989, 2.5])


def test_noise_below_threshold_is_removed_and_ramp_is_followed_within_threshold() -> None:
    rng = np.random.default_rng(1)
    filt = FloorFilter(FloorFilterConfig(threshold_m=0.01))
    still = 0.3 + rng.uniform(-0.004, 0.004, 200)  # jitter of +-4 mm: never 10 mm apart
    outputs = np.array([filt(np.array([x])) for x in still])[:, 0]
    assert np.all(outputs == still[0])
    ramp = 0.3 + np.linspace(0.0, 0.2, 400)  # 0.5 mm per sample
    followed = np.array([filt(np.array([x])) for x in ramp])[:, 0]
    error = np.abs(followed - ramp)
    assert np.max(error) <= 0.01 + 1e-12
    assert followed[-1] > 0.3 + 0.2 - 0.0105
    assert len(np.unique(followed)) > 15  # it stepped along, about every 10 mm


def test_nan_holds_and_config_validated() -> None:
    filt = FloorFilter()
    filt(np.array([0.1, np.nan]))
    np.testing.assert_array_equal(filt(np.array([np.nan, 0.2])), [0.1, 0.2])
    with pytest.raises(ValueError, match="threshold_m"):
        FloorFilterConfig(threshold_m=-0.01)
