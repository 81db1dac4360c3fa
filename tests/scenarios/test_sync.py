"""The sync scenario's "clearly worse without compensation", on hand-picked delays, and its
note of the operator's rhythm."""

from __future__ import annotations

from styleteleop.scenarios.sync import clearly_worse_without, operator_rhythm_note


def test_clearly_worse_needs_a_quarter_more_delay_or_a_fall_the_compensated_walk_avoids() -> None:
    assert clearly_worse_without(0.1, False, 0.125, False)  # 1.25 x
    assert not clearly_worse_without(0.098, False, 0.113, False)  # 1.15 x: two ticks
    assert not clearly_worse_without(0.1, False, 0.09, False)  # better without
    assert clearly_worse_without(0.1, False, 0.05, True)  # falls: worse whatever the delay
    assert clearly_worse_without(0.1, False, None, True)  # fell before its first transition
    assert not clearly_worse_without(0.1, True, 0.8, True)  # the compensated walk fell too
    assert not clearly_worse_without(None, False, 0.8, False)  # nothing to compare with
    assert not clearly_worse_without(0.1, False, None, False)  # no transition without, no fall


def test_the_rhythm_note_pools_both_single_stances_beside_the_walkers_timing() -> None:
    durations = {"LS": [0.4, 0.6], "RS": [0.5], "DS": [0.1, 0.2]}
    note = operator_rhythm_note(durations, (0.5, 0.14))
    # single: mean 0.5, sd sqrt(((0.1)^2 + 0 + (0.1)^2) / 3) = 0.0816; double: 0.15, sd 0.05
    assert note == (
        "the operator's single stances 0.500 s (sd 0.082 s, 3 of them), double stances "
        "0.150 s (sd 0.050 s, 2 of them); the walker's own timing (without compensation) "
        "0.50 / 0.14 s"
    )
    assert operator_rhythm_note({"DS": [0.1]}, None) == (
        "the operator's single stances none whole, double stances 0.100 s (sd 0.000 s, 1 of them)"
    )
