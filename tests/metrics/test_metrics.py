"""Metrics against hand-computed cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.metrics.com_lag import com_lag_s
from styleteleop.metrics.mpjpe import mpjpe_global_mm, mpjpe_local_mm
from styleteleop.metrics.style import (
    amplitude_ratio,
    correlation,
    delayed_correlation,
    separation,
)
from styleteleop.metrics.sync import state_transitions, sync_delays, whole_stance_durations_s


def test_state_transitions_lists_each_change() -> None:
    times = np.arange(6) * 0.1
    states = ["DS", "DS", "RS", "RS", "DS", "LS"]
    assert state_transitions(times, states) == [(0.2, "RS"), (0.4, "DS"), (0.5, "LS")]


def test_whole_stance_durations_leave_out_the_partial_ends() -> None:
    # DS from the start (partial), RS 0.2-0.5, DS 0.5-0.6, LS 0.6-0.9, DS 0.9-1.1, RS to the end.
    times = np.round(np.arange(13) * 0.1, 10)
    states = ["DS"] * 2 + ["RS"] * 3 + ["DS"] + ["LS"] * 3 + ["DS"] * 2 + ["RS"] * 2
    durations = whole_stance_durations_s(times, states)
    assert sorted(durations) == ["DS", "LS", "RS"]
    np.testing.assert_allclose(durations["RS"], [0.3])
    np.testing.assert_allclose(durations["DS"], [0.1, 0.2])
    np.testing.assert_allclose(durations["LS"], [0.3])
    assert whole_stance_durations_s(times[:3], ["DS", "RS", "RS"]) == {}


def test_sync_delays_hand_computed() -> None:
    dt = 0.1
    times = np.arange(12) * dt
    operator = ["DS", "DS", "RS", "RS", "RS", "RS", "DS", "DS", "DS", "DS", "DS", "DS"]
    # Character leaves DS 0.2 s late, comes back to DS 0.3 s late.
    character = ["DS", "DS", "DS", "DS", "RS", "RS", "RS", "RS", "RS", "DS", "DS", "DS"]
    delays = sync_delays(times, operator, character)
    np.testing.assert_allclose(delays.transition_times_s, [0.2, 0.6])
    np.testing.assert_allclose(delays.delays_s, [0.2, 0.3], atol=1e-12)
    assert delays.max_s == pytest.approx(0.3)
    assert delays.mean_s == pytest.approx(0.25)
    assert delays.unmatched == 0


def test_sync_early_contact_is_zero_and_never_following_is_unmatched() -> None:
    times = np.arange(10) * 0.1
    operator = ["RS"] * 3 + ["DS"] * 3 + ["LS"] * 4
    character = ["RS"] * 2 + ["DS"] * 7 + ["RS"]  # lands 0.1 s early; never goes to LS
    delays = sync_delays(times, operator, character, max_delay_s=0.5)
    assert delays.delays_s[0] == 0.0
    assert np.isnan(delays.delays_s[1])
    assert delays.unmatched == 1
    assert delays.max_s == 0.0


def test_sync_a_character_that_stays_put_matches_nothing() -> None:
    """Being in the operator's new state all along is not following the operator into it."""
    times = np.arange(12) * 0.1
    operator = ["DS"] * 3 + ["RS"] * 3 + ["DS"] * 3 + ["LS"] * 3
    delays = sync_delays(times, operator, ["DS"] * 12)
    assert delays.unmatched == 3


def test_sync_each_character_transition_matches_one_operator_transition() -> None:
    times = np.arange(8) * 0.1
    operator = ["DS", "RS", "DS", "RS", "RS", "RS", "RS", "RS"]
    character = ["DS", "DS", "DS", "DS", "RS", "RS", "RS", "RS"]
    delays = sync_delays(times, operator, character)
    # The character's one RS transition (0.4 s) follows the first operator RS (0.1 s) and
    # cannot also count for the second (0.3 s); the operator's return to DS is never followed.
    np.testing.assert_allclose(delays.delays_s[[0]], [0.3])
    assert delays.unmatched == 2


def test_com_lag_recovers_a_known_shift() -> None:
    dt = 1.0 / 133.0
    t = np.arange(0, 10, dt)
    operator = np.stack([np.sin(2 * np.pi * 0.9 * t), 0.3 * np.cos(2 * np.pi * 0.45 * t)], axis=1)
    shift = 20  # the character does the same 20 samples later
    character = np.vstack([np.zeros((shift, 2)), operator[:-shift]])
    assert com_lag_s(operator, character, dt) == pytest.approx(shift * dt)
    assert com_lag_s(character, operator, dt) == pytest.approx(-shift * dt)


def test_mpjpe_global_and_local() -> None:
    reference = np.zeros((2, 3, 3))
    reference[:, 1] = [1.0, 0.0, 0.0]
    reference[:, 2] = [0.0, 1.0, 0.0]
    # Same pose, moved 0.5 m and turned 90 degrees: local error 0, global error known.
    turn = Rotation.from_euler("z", np.pi / 2)
    character = np.stack([turn.apply(frame) + [0.5, 0.0, 0.0] for frame in reference])
    expected_global = np.mean([np.linalg.norm(character[0, k] - reference[0, k]) for k in range(3)])
    assert mpjpe_global_mm(character, reference) == pytest.approx(expected_global * 1000)
    local = mpjpe_local_mm(character, reference, np.full(2, np.pi / 2), np.zeros(2))
    assert local == pytest.approx(0.0, abs=1e-9)
    # A 3 cm error on one point out of three, in every frame -> 10 mm.
    character[:, 2, 2] += 0.03
    local = mpjpe_local_mm(character, reference, np.full(2, np.pi / 2), np.zeros(2))
    assert local == pytest.approx(10.0)


def test_style_fidelity_correlation_and_amplitude() -> None:
    x = np.sin(np.linspace(0, 6 * np.pi, 400))
    assert correlation(x, 0.5 * x + 3.0) == pytest.approx(1.0)
    assert correlation(x, -x) == pytest.approx(-1.0)
    assert amplitude_ratio(x, 0.5 * x + 3.0) == pytest.approx(0.5)
    with_gaps = x.copy()
    with_gaps[::7] = np.nan
    assert correlation(with_gaps, x) == pytest.approx(1.0)


def test_the_delayed_correlation_finds_how_late_the_character_follows() -> None:
    """A sine every 0.01 s and the same sine 0.1 s (10 samples) later: at zero lag they
    correlate ~cos(36 deg) (a 1 s period); delayed by 10 samples exactly 1."""
    t = np.arange(0, 4, 0.01)
    operator, character = np.sin(2 * np.pi * t), np.sin(2 * np.pi * (t - 0.1))
    assert correlation(operator, character) == pytest.approx(np.cos(np.radians(36)), abs=0.01)
    best, delay = delayed_correlation(operator, character, 30)
    assert (best, delay) == (pytest.approx(1.0), 10)
    # Searched only up to 5 samples: the best there is the last one searched.
    assert delayed_correlation(operator, character, 5)[1] == 5
    # A character ahead of the operator is not found by delaying it.
    assert delayed_correlation(character, operator, 30)[1] == 0
    assert np.isnan(delayed_correlation(np.ones(50), character[:50], 10)[0])  # no variation


def test_separation_of_two_series_by_hand() -> None:
    # means 1 and 5, variances 1 and 1: |5 - 1| / sqrt((1 + 1) / 2) = 4.
    assert separation(np.array([0.0, 2.0]), np.array([4.0, 6.0])) == pytest.approx(4.0)
    # variances 1 and 9 pool to sqrt(5).
    assert separation([0.0, 2.0], [2.0, 8.0]) == pytest.approx(4.0 / np.sqrt(5.0))
    x = np.sin(np.linspace(0, 6 * np.pi, 400))
    assert separation(x, x) == pytest.approx(0.0)
    assert separation(x, x + 1.0) == pytest.approx(1.0 / x.std())
    assert separation([1.0, np.nan, 1.0], [2.0, 2.0]) == float("inf")
    assert np.isnan(separation([np.nan], [1.0]))
