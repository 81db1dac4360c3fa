"""The stand bench: its bisection, its table, and short real runs (no timing)."""

from __future__ import annotations

import pytest

from styleteleop.benchmarks.stand import (
    DIRECTIONS_IN_WORLD,
    bisect_largest_survived,
    format_stand_table,
    run_standing,
)
from styleteleop.control.controller import TERM_NAMES, ControllerConfig


def test_bisection_brackets_the_threshold():
    tried = []

    def survives(impulse):
        tried.append(impulse)
        return impulse <= 7.3

    found = bisect_largest_survived(survives, 0.0, 40.0, 8)
    assert 7.3 - 40.0 / 2**8 <= found <= 7.3
    assert len(tried) == 9  # the top of the range, then 8 halvings


def test_bisection_ends_of_the_range():
    assert bisect_largest_survived(lambda _: True, 0.0, 40.0, 8) == 40.0
    assert bisect_largest_survived(lambda _: False, 0.0, 40.0, 8) == 0.0


def test_table_lists_every_controller_and_direction():
    rms = {name: 1.0 for name in TERM_NAMES}
    result = {
        "full": {
            "stands_30s": True,
            "fall_time_s": None,
            "torque_rms_nm": rms,
            "bound_events": 0,
            "max_impulse_ns": dict.fromkeys(DIRECTIONS_IN_WORLD, 8.75),
        },
        "pid_only": {
            "stands_30s": False,
            "fall_time_s": 1.25,
            "torque_rms_nm": rms,
            "bound_events": 0,
        },
        "crvc_raises_impulse_everywhere": False,
    }
    table = format_stand_table(result)
    assert "full" in table and "pid_only" in table
    assert table.count("8.75") == 4 and "1.25 s" in table
    assert "every direction: no" in table


def test_default_controller_stands_and_table3_as_printed_falls():
    """2 s each: the defaults stand; Table 3 (uncapped Kd, root Kd 1000) does not."""
    standing = run_standing(ControllerConfig(), 2.0)
    assert not standing.fell
    assert set(standing.term_rms_nm) == set(TERM_NAMES)
    assert standing.term_rms_nm["gravity"] > 1.0
    paper = run_standing(ControllerConfig.paper_table3(), 2.0)
    assert paper.fell and paper.fall_time_s < 2.0


@pytest.mark.parametrize("duration_s", [0.5])
def test_disturbed_run_records_the_ball(duration_s):
    from styleteleop.benchmarks.stand import ball_thrower

    run = run_standing(ControllerConfig(), duration_s, ball_thrower("front", 2.0), disturb_at_s=0.2)
    assert run.duration_s == duration_s and not run.fell
