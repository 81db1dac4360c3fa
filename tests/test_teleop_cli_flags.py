"""`styleteleop run --reset-on-fall` reaches the run's config, and the summary counts falls."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from styleteleop.cli import main


@pytest.mark.parametrize("flag, expected", [([], False), (["--reset-on-fall"], True)])
def test_reset_on_fall_flag(tmp_path: Path, capsys, flag: list[str], expected: bool) -> None:
    out = tmp_path / "run"
    assert main(["run", "clip:stand", "--duration", "0.2", "--out", str(out), *flag]) == 0
    config = json.loads((out / "config.json").read_text())["teleop"]
    assert config["reset_on_fall"] is expected
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fall_count"] == 0 and metrics["fall_times_s"] == []
    summary = capsys.readouterr().out
    assert any(line.split() == ["falls", "0"] for line in summary.splitlines())


def test_set_reaches_the_runs_config_and_wins_over_no_compensation(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["run", "clip:stand", "--duration", "0.2", "--out", str(out), "--no-compensation"]
    sets = ["--set", "controller.use_compensation=true", "--set", "motion.stance.hysteresis_m=0.02"]
    assert main([*args, *sets]) == 0
    config = json.loads((out / "config.json").read_text())["teleop"]
    assert config["controller"]["use_compensation"] is True
    assert config["motion"]["stance"]["hysteresis_m"] == 0.02


def test_a_preset_reaches_the_runs_config_and_a_set_wins_over_it(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["run", "clip:stand", "--duration", "0.2", "--out", str(out)]
    sets = ["--preset", "whole-body-walker", "--set", "controller.whole_body.support_margin_m=0.03"]
    assert main([*args, *sets]) == 0
    config = json.loads((out / "config.json").read_text())["teleop"]
    assert config["controller"]["law"] == "whole_body"
    assert config["motion"]["leg_targets"] == "walker"
    assert config["motion"]["walker_legs"]["max_lift_off_capture_offset_m"] == 0.12
    assert config["controller"]["whole_body"]["support_margin_m"] == 0.03


def test_every_preset_is_a_valid_set_of_overrides() -> None:
    from styleteleop.benchmarks.overrides import PRESETS, parse_overrides

    for name, options in PRESETS.items():
        assert options, name
        parse_overrides(options)  # raises InputError on a bad one


def test_a_bad_set_is_one_error_line_and_writes_no_run(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert main(["run", "clip:stand", "--out", str(out), "--set", "controller.nope=1"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "controller.nope=1" in error[0] and "unknown field" in error[0]
    assert not out.exists()


def test_bench_falls_refuses_to_set_the_compensation_it_compares(capsys) -> None:
    assert main(["bench", "falls", "--set", "controller.use_compensation=false"]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "controller.use_compensation=false" in error[0]
    assert "not settable here" in error[0]
