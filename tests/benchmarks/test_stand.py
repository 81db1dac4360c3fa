"""The stand bench: its bisection, its table, and short real runs (no timing)."""

from __future__ import annotations

import pytest

from styleteleop.benchmarks.stand import (
    DIRECTIONS_IN_WORLD,
    bisect_largest_survived,
    format_stand_table,
    run_standing,
    survival_bracket,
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


def test_set_overrides_reach_the_full_controller_and_its_variants(monkeypatch):
    """`bench stand --set`: full, pid_only and no_crvc carry the override; paper_table3 stays
    Table 3 as printed; the result and its table name the overrides. The stand runs and the
    bisection are replaced by recorders (the real ones are tested above)."""
    from styleteleop.benchmarks import stand
    from styleteleop.benchmarks.overrides import parse_overrides

    stood, bisected = [], []

    def fake_standing(config, duration_s):
        stood.append(config)
        return stand.StandResult(False, None, duration_s, dict.fromkeys(TERM_NAMES, 0.0), 0)

    def fake_bisection(config, direction, iterations):
        bisected.append(config)
        return 1.0

    monkeypatch.setattr(stand, "run_standing", fake_standing)
    monkeypatch.setattr(stand, "max_survived_impulse_n_s", fake_bisection)
    overrides = parse_overrides(["controller.com_kp_n_per_m=700", "controller.pid.ankle=300:10"])
    result = stand.run_stand_bench(1.0, progress=lambda _: None, overrides=overrides)
    full, pid_only, no_crvc, table3 = stood
    for config in (full, pid_only, no_crvc):
        assert config.com_kp_n_per_m == 700.0
        assert config.pid_gains["ankle"].kp_nm_per_rad == 300.0
    assert not pid_only.use_crvc and not no_crvc.use_crvc and full.use_crvc
    assert table3 == ControllerConfig.paper_table3()
    assert bisected == [full] * 4 + [no_crvc] * 4
    assert result["overrides"] == list(overrides.options)
    assert format_stand_table(result).splitlines()[0] == (
        "full controller: the defaults with controller.com_kp_n_per_m=700 "
        "controller.pid.ankle=300:10"
    )


def test_cli_stand_refuses_motion_overrides(capsys):
    from styleteleop.cli import EXIT_BAD_INPUT, main

    assert main(["bench", "stand", "--set", "motion.engage_s=0"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "--set: motion.engage_s=0: not used here: only controller overrides apply" in err


def test_the_survival_bracket_narrows_around_the_threshold_without_asking_its_ends():
    tried = []

    def survives(impulse):
        tried.append(impulse)
        return impulse <= 7.3

    low, high = survival_bracket(survives, 0.0, 40.0, 6)
    assert (low, high) == (6.875, 7.5)  # 20, 10, 5, 7.5, 6.25, 6.875: 40 / 2**6 wide
    assert tried == [20.0, 10.0, 5.0, 7.5, 6.25, 6.875]
