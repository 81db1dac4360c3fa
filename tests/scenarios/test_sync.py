"""The sync scenario's "clearly worse without compensation", on hand-picked delays."""

from __future__ import annotations

from styleteleop.scenarios.sync import clearly_worse_without


def test_clearly_worse_needs_a_quarter_more_delay_or_a_fall_the_compensated_walk_avoids() -> None:
    assert clearly_worse_without(0.1, False, 0.125, False)  # 1.25 x
    assert not clearly_worse_without(0.098, False, 0.113, False)  # 1.15 x: two ticks
    assert not clearly_worse_without(0.1, False, 0.09, False)  # better without
    assert clearly_worse_without(0.1, False, 0.05, True)  # falls: worse whatever the delay
    assert clearly_worse_without(0.1, False, None, True)  # fell before its first transition
    assert not clearly_worse_without(0.1, True, 0.8, True)  # the compensated walk fell too
    assert not clearly_worse_without(None, False, 0.8, False)  # nothing to compare with
    assert not clearly_worse_without(0.1, False, None, False)  # no transition without, no fall
