"""The 1-euro filter (eq 8) against the reference implementation's ground truth, and its effect."""

from __future__ import annotations

import io

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.processing.one_euro import (
    OneEuroConfig,
    OneEuroFilter,
    RotationOneEuroFilter,
    one_euro_init,
    one_euro_step,
    smoothing_factor,
)

# First 49 rows of groundTruth.csv from Casiez's reference implementation,
# https://github.com/casiez/OneEuroFilter (commit 56126d8, file groundTruth.csv), produced by
# python/OneEuroFilterTest.py with freq=120 Hz, mincutoff=1.0, beta=0.1, dcutoff=1.0 and the
# timestamps below. Columns: timestamp [s], noisy input, filtered output (6 significant digits).
GROUND_TRUTH_CSV = """\
0,-0.0385099,-0.0385099
0.00833333,-0.0280664,-0.0379872
0.0166667,0.048622,-0.0334427
0.025,0.111498,-0.0252696
0.0333333,0.053026,-0.0207099
0.0416667,0.120548,-0.0119912
0.05,0.00972308,-0.0106507
0.0583333,0.074193,-0.00526521
0.0666667,-0.0236801,-0.00641239
0.075,0.0462396,-0.00308863
0.0833333,0.0892027,0.00291027
0.0916667,0.158329,0.0135545
0.1,0.0423086,0.01552
0.108333,0.0887203,0.0206024
0.116667,0.039102,0.0218784
0.125,0.140277,0.030313
0.133333,0.156938,0.0396331
0.141667,0.0961089,0.0438101
0.15,0.216881,0.0572083
0.158333,0.067538,0.057997
0.166667,0.0737634,0.0591871
0.175,0.0989231,0.0621793
0.183333,0.148209,0.0687489
0.191667,0.0959887,0.0708137
0.2,0.225627,0.0829925
0.208333,0.292078,0.100305
0.216667,0.185221,0.107391
0.225,0.133595,0.109553
0.233333,0.216387,0.118501
0.241667,0.316189,0.135759
0.25,0.156782,0.137568
0.258333,0.164811,0.139884
0.266667,0.167903,0.142239
0.275,0.273214,0.153484
0.283333,0.305514,0.166876
0.291667,0.342528,0.182828
0.3,0.334796,0.196929
0.308333,0.210729,0.198186
0.316667,0.401551,0.217377
0.325,0.267666,0.222081
0.333333,0.365411,0.235717
0.341667,0.429558,0.254702
0.35,0.400613,0.269202
0.358333,0.377235,0.279981
0.366667,0.290475,0.281006
0.375,0.3709,0.289789
0.383333,0.343945,0.295032
0.391667,0.409876,0.306231
0.4,0.449394,0.320391
"""


def test_reproduces_reference_implementation_ground_truth() -> None:
    table = np.loadtxt(io.StringIO(GROUND_TRUTH_CSV), delimiter=",")
    times_s, noisy, expected = table.T
    config = OneEuroConfig(min_cutoff_hz=1.0, beta=0.1, derivative_cutoff_hz=1.0)
    # The reference keeps its nominal 1/120 s for the second sample (its first timestamp, 0.0,
    # is falsy there) and uses timestamp differences from the third sample on.
    dts_s = np.diff(times_s)
    dts_s[0] = 1.0 / 120.0
    state = one_euro_init(noisy[0])
    outputs = [float(state.value)]
    for value, dt_s in zip(noisy[1:], dts_s, strict=True):
        state = one_euro_step(state, value, float(dt_s), config)
        outputs.append(float(state.value))
    # The file prints 6 significant digits: compare at that resolution.
    np.testing.assert_allclose(outputs, expected, rtol=2e-5, atol=2e-6)


def test_smoothing_factor_matches_hand_computation() -> None:
    # fc = 1 Hz, Te = 1/133 s: tau = 1/(2 pi) = 0.159155 s, alpha = 1/(1 + 0.159155*133).
    assert smoothing_factor(1.0, 1.0 / 133.0) == pytest.approx(1.0 / (1.0 + 133.0 / (2 * np.pi)))


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="min_cutoff_hz"):
        OneEuroConfig(min_cutoff_hz=0.0)
    with pytest.raises(ValueError, match="beta"):
        OneEuroConfig(beta=-1.0)
    with pytest.raises(ValueError, match="derivative_cutoff_hz"):
        OneEuroConfig(derivative_cutoff_hz=float("nan"))


def _noisy_sine(rate_hz: float, duration_s: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    times_s = np.arange(0.0, duration_s, 1.0 / rate_hz)
    clean = 0.5 * np.sin(2 * np.pi * 0.5 * times_s)  # an elbow-like 0.5 Hz swing [rad]
    noise = np.random.default_rng(seed).normal(0.0, 0.02, times_s.shape)
    return times_s, clean, clean + noise


def _lag_and_jitter_factor(
    times_s: np.ndarray, clean: np.ndarray, noisy: np.ndarray, filtered: np.ndarray
) -> tuple[float, float]:
    """Lag [s] that best aligns output and clean signal, and the step-to-step jitter of the
    output's residual from the lagged clean signal over that of the input's noise."""
    rate_hz = 1.0 / (times_s[1] - times_s[0])
    settled = np.flatnonzero(times_s > 1.0)
    shifts = np.arange(0, 60)
    errors = [np.mean((filtered[settled] - clean[settled - shift]) ** 2) for shift in shifts]
    shift = int(shifts[int(np.argmin(errors))])
    residual = filtered[settled] - clean[settled - shift]
    noise = noisy[settled] - clean[settled]
    return shift / rate_hz, float(np.std(np.diff(residual)) / np.std(np.diff(noise)))


def test_reduces_jitter_of_noisy_sine_at_small_lag() -> None:
    # Measured (seed 3): jitter factor 0.16 at 30 ms lag with the paper's {beta=1, f_cmin=1};
    # a plain 1 Hz low-pass (beta=0) removes more jitter (0.05) but lags 150 ms.
    rate_hz = 133.0
    times_s, clean, noisy = _noisy_sine(rate_hz, 8.0, seed=3)
    adaptive = OneEuroFilter(OneEuroConfig())
    lag_s, jitter_factor = _lag_and_jitter_factor(
        times_s, clean, noisy, np.array([adaptive(value, 1.0 / rate_hz) for value in noisy])
    )
    plain = OneEuroFilter(OneEuroConfig(beta=0.0))
    plain_lag_s, _ = _lag_and_jitter_factor(
        times_s, clean, noisy, np.array([plain(value, 1.0 / rate_hz) for value in noisy])
    )
    assert jitter_factor < 0.25, jitter_factor
    assert lag_s < 0.05, lag_s
    assert plain_lag_s > 3 * lag_s, (plain_lag_s, lag_s)


def test_nan_input_holds_and_new_element_starts_at_input() -> None:
    config = OneEuroConfig()
    state = one_euro_init(np.array([1.0, np.nan]))
    state = one_euro_step(state, np.array([np.nan, 2.0]), 0.01, config)
    np.testing.assert_array_equal(state.value, [1.0, 2.0])
    np.testing.assert_array_equal(state.speed_per_s, [0.0, 0.0])


def test_rotation_filter_matches_scalar_filter_about_one_axis() -> None:
    rate_hz = 133.0
    _, _, angles_rad = _noisy_sine(rate_hz, 2.0, seed=5)
    axis = np.array([0.0, 0.6, 0.8])
    scalar = OneEuroFilter()
    rotation = RotationOneEuroFilter()
    for angle in angles_rad:
        expected_angle = scalar(angle, 1.0 / rate_hz)
        quat = Rotation.from_rotvec(angle * axis).as_quat()
        got = Rotation.from_quat(rotation(quat[None], 1.0 / rate_hz)[0])
        np.testing.assert_allclose(got.as_rotvec(), expected_angle * axis, atol=1e-9)


def test_rotation_filter_is_continuous_across_quaternion_sign_flips() -> None:
    rate_hz = 133.0
    _, _, angles_rad = _noisy_sine(rate_hz, 2.0, seed=7)
    quats = Rotation.from_rotvec(angles_rad[:, None] * np.array([1.0, 0.0, 0.0])).as_quat()
    flipped = quats * np.where(np.arange(len(quats)) % 2 == 0, 1.0, -1.0)[:, None]
    plain = RotationOneEuroFilter()
    flipping = RotationOneEuroFilter()
    for quat, flipped_quat in zip(quats, flipped, strict=True):
        out = plain(quat[None], 1.0 / rate_hz)
        out_flipped = flipping(flipped_quat[None], 1.0 / rate_hz)
        np.testing.assert_allclose(out_flipped, out, atol=1e-9)
    # Successive outputs stay in one hemisphere: no jump of the quaternion itself.
    flipping.reset()
    outputs = np.array([flipping(q[None], 1.0 / rate_hz)[0] for q in flipped])
    assert np.all(np.sum(outputs[1:] * outputs[:-1], axis=1) > 0.99)
