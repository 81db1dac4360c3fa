"""scripts/walker_search.py: its candidates are seeded, inside their ranges and valid loop
overrides; the walker law runs in the loop and takes the operator's steps; bad input is one
line and exit status 2."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from styleteleop.benchmarks.overrides import parse_overrides
from styleteleop.teleop import TeleopConfig, TeleopRun

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "walker_search.py"


@pytest.fixture(scope="module")
def search(load_script):
    return load_script("walker_search")


def test_candidates_are_seeded_and_inside_their_ranges(search) -> None:
    assert search.candidate(7) == search.candidate(7)
    assert search.candidate(7) != search.candidate(8)
    for name, value in search.candidate(7).items():
        low, high = search.RANGES[name]
        assert low <= value <= high, name


def test_a_candidate_is_the_walker_law_with_its_own_settings(search) -> None:
    values = search.candidate(3)
    config = parse_overrides(search.candidate_overrides(values)).teleop(TeleopConfig())
    assert config.motion.leg_targets == "walker"
    assert config.controller.stance_hip_law == "torso_rule"
    assert config.controller.root_torque_at_pid_rate
    assert not config.controller.use_gravity and not config.controller.use_compensation
    assert config.controller.root_kp_nm_per_rad == pytest.approx(values["root_kp"], rel=1e-5)
    assert config.controller.root_yaw_kd_nm_s_per_rad == pytest.approx(values["root_kd"], rel=1e-5)
    assert config.controller.pid_gains["knee"].kp_nm_per_rad == pytest.approx(
        values["knee_kp"], rel=1e-5
    )
    assert config.controller.pid_gains["knee"].ki_nm_per_rad_s == 0.0
    assert config.motion.walker_legs.speed_scale == pytest.approx(values["speed_scale"], rel=1e-5)


def test_the_walker_law_takes_the_operators_steps_in_the_loop(search, tmp_path) -> None:
    """Candidate 41 (the best of the first 60: clip:walk 10 s falls at 3.43/3.87/4.24 s at
    1.55/1.75/1.95 m) over the walk's first 2.5 s at 1.75 m: no fall, and it lifts its feet
    with the operator's (each single stance of the operator's matched by one of its own)."""
    overrides = parse_overrides(search.candidate_overrides(search.candidate(41)))
    config = overrides.teleop(
        TeleopConfig(source="clip:walk", duration_s=2.5, operator_height_m=1.75)
    )
    metrics = TeleopRun(config, tmp_path).run()
    assert not metrics["fell"]
    assert metrics["character_steps"] >= 3
    assert metrics["character_steps"] >= metrics["operator_steps"] - 1
    ticks = [json.loads(line) for line in (tmp_path / "trajectory.jsonl").read_text().splitlines()]
    lifts = [
        tick["time_s"]
        for before, tick in zip(ticks, ticks[1:], strict=False)
        if tick["stance"] != "DS" and before["stance"] == "DS"
    ]
    operator_lifts = [
        tick["time_s"]
        for before, tick in zip(ticks, ticks[1:], strict=False)
        if tick["operator_stance"] != "DS" and before["operator_stance"] == "DS"
    ]
    assert operator_lifts and lifts[-len(operator_lifts) :] == operator_lifts


@pytest.mark.parametrize(
    ("arguments", "line"),
    [
        ([], "give one of --candidate N or --search N"),
        (["--candidate", "-1"], "--candidate -1: must be >= 0"),
        (["--search", "2", "--jobs", "0"], "--jobs 0: must be >= 1"),
        (["--search", "2", "--duration", "0"], "--duration 0: must be > 0 s"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(arguments, line) -> None:
    env = {**os.environ, "PYTHONPATH": str(SCRIPT.parents[1] / "src")}
    done = subprocess.run(
        [sys.executable, str(SCRIPT), *arguments], capture_output=True, text=True, env=env
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [f"walker_search: {line}"]
