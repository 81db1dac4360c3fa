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


def test_a_run_is_the_whole_body_walker_unless_the_paper_preset_is_asked(tmp_path: Path) -> None:
    base = ["run", "clip:stand", "--duration", "0.2"]
    assert main([*base, "--out", str(tmp_path / "default")]) == 0
    default = json.loads((tmp_path / "default" / "config.json").read_text())["teleop"]
    assert default["controller"]["law"] == "whole_body"
    assert default["motion"]["leg_targets"] == "walker"
    assert default["motion"]["walker_legs"]["max_lift_off_capture_offset_m"] == 0.12
    sets = ["--preset", "paper", "--set", "motion.stance.max_weight_shift_s=0.3"]
    assert main([*base, "--out", str(tmp_path / "paper"), *sets]) == 0
    paper = json.loads((tmp_path / "paper" / "config.json").read_text())["teleop"]
    assert paper["controller"]["law"] == "paper"
    assert paper["motion"]["leg_targets"] == "operator"
    assert paper["controller"]["whole_body"]["support_margin_m"] == 0.02
    assert paper["motion"]["stance"]["max_weight_shift_s"] == 0.3  # the later --set wins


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


def test_the_sync_scenario_refuses_to_set_the_compensation_it_compares(tmp_path, capsys) -> None:
    out = tmp_path / "sync"
    args = ["scenario", "sync", "--quick", "--set", "controller.use_compensation=false"]
    assert main([*args, "--out", str(out)]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and "controller.use_compensation=false" in error[0]
    assert "not settable here" in error[0]
    assert not out.exists()
