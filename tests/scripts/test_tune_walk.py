"""scripts/tune_walk.py: the search starts at the defaults, its scale maps and its score."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from styleteleop.benchmarks.overrides import parse_overrides
from styleteleop.presets import papers_method, with_method
from styleteleop.teleop import TeleopConfig

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "tune_walk.py"


@pytest.fixture(scope="module")
def tune_walk(load_script):
    return load_script("tune_walk")


def test_the_defaults_candidate_is_the_papers_method(tune_walk) -> None:
    """The search starts from the paper's method (`presets.papers_method`), whose gains it
    tunes."""
    values = [tune_walk.default_value(p) for p in tune_walk.PARAMETERS]
    options = tune_walk.candidate_options(tune_walk.PARAMETERS, values)
    base = with_method(TeleopConfig(source="clip:walk"), papers_method())
    assert parse_overrides(options).teleop(base) == base
    # Every searched option is set by the candidate (PID gains two to an option).
    assert len(options) == len(tune_walk.PARAMETERS) - 3


def test_a_changed_value_reaches_its_field(tune_walk) -> None:
    values = [tune_walk.default_value(p) for p in tune_walk.PARAMETERS]
    names = [p.option for p in tune_walk.PARAMETERS]
    values[names.index("controller.pid.knee.kd")] = 33.0
    values[names.index("motion.stance.max_weight_shift_s")] = 0.55
    config = parse_overrides(tune_walk.candidate_options(tune_walk.PARAMETERS, values)).teleop(
        TeleopConfig(source="clip:walk")
    )
    assert config.controller.pid_gains["knee"].kd_nm_s_per_rad == 33.0
    assert config.controller.pid_gains["knee"].kp_nm_per_rad == 360.0
    assert config.motion.stance.max_weight_shift_s == 0.55


def test_every_default_lies_inside_its_bounds(tune_walk) -> None:
    for parameter in tune_walk.PARAMETERS:
        unit = parameter.to_unit(tune_walk.default_value(parameter))
        assert 0.0 < unit < 1.0, parameter.option


def test_unit_scale_round_trips_and_log_scale_is_geometric(tune_walk) -> None:
    gain = tune_walk.Parameter("x", 10.0, 1000.0, log=True)
    assert gain.from_unit(0.5) == pytest.approx(100.0)
    assert gain.to_unit(100.0) == pytest.approx(0.5)
    linear = tune_walk.Parameter("y", -0.5, 1.5)
    assert linear.from_unit(0.25) == pytest.approx(0.0)
    assert linear.from_unit(1.7) == 1.5  # clipped to the bounds
    assert math.isclose(linear.to_unit(linear.from_unit(0.3)), 0.3)


def test_score_weights_the_groups_time_up_times_what_was_followed(tune_walk) -> None:
    runs = (
        ("walk", "clip:walk", 6.0, 1.75, 10),
        ("walk", "clip:walk", 6.0, 1.55, 10),
        ("stand", "clip:stand", 8.0, 1.75, 10),
    )
    rows = [
        # Up half the time, 3 of 4 steps, 0.8 of the travel: 0.5 * 0.75 * 0.8 = 0.3.
        {"fall_time_s": 3.0, "character_steps": 3, "operator_steps": 4, "com_travel_ratio": 0.8},
        # Stood, but never stepped while the operator walked: 0.
        {"fall_time_s": None, "character_steps": 0, "operator_steps": 8, "com_travel_ratio": 0.05},
        # A standing operator (no steps, no travel): a quarter of the time up, 0.25.
        {
            "fall_time_s": 2.0,
            "character_steps": 0,
            "operator_steps": 0,
            "com_travel_ratio": float("nan"),
        },
    ]
    expected = tune_walk.GROUP_WEIGHTS["walk"] * 0.15 + tune_walk.GROUP_WEIGHTS["stand"] * 0.25
    assert tune_walk.score(rows, runs) == pytest.approx(expected)


def test_following_caps_steps_and_travel_at_the_operators(tune_walk) -> None:
    row = {"character_steps": 9, "operator_steps": 6, "com_travel_ratio": 1.4}
    assert tune_walk.following(row) == 1.0
    assert tune_walk.following({**row, "com_travel_ratio": -0.2}) == 0.0
    # An operator that kicks in place: no travel to compare, the steps alone.
    assert tune_walk.following({**row, "character_steps": 1, "com_travel_ratio": math.nan}) == (
        pytest.approx(1 / 6)
    )


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--generations", "-1"], "--generations must be >= 0"),
        (["--popsize", "1"], "--popsize must be >= 2"),
        (["--jobs", "0"], "--jobs must be >= 1"),
        (["--sigma", "0"], "--sigma must be a positive number"),
        (["--seed", "0"], "--seed must be >= 1"),
        (["--set", "controller.com_kp_n_per_m=777"], "is searched; it cannot be fixed too"),
        (["--set", "controller.pid.hip=100:5"], "is searched; it cannot be fixed too"),
        (["--set", "controller.no_such_field=1"], "no_such_field"),
    ],
)
def test_a_bad_command_line_is_one_error_line_and_exit_2(arguments, message) -> None:
    # Checked before cma is imported: this holds where the tune extra is not installed too.
    result = subprocess.run(
        [sys.executable, str(SCRIPT), *arguments],
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(SCRIPT.parents[1] / "src")},
        timeout=60,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tune_walk: error: ")
    assert message in lines[0]
    assert "Traceback" not in result.stderr


def test_a_fixed_option_that_is_not_searched_is_accepted(tune_walk) -> None:
    import argparse

    args = argparse.Namespace(
        generations=1,
        popsize=4,
        jobs=1,
        sigma=0.1,
        seed=1,
        set=["controller.stance_ankle_cop_on_sole=true"],
    )
    assert tune_walk.argument_error(args) is None


def test_a_run_that_raises_scores_zero_and_says_why(tune_walk, monkeypatch) -> None:
    def broken(cell):
        raise ValueError("a bad gain")

    monkeypatch.setattr(tune_walk, "run_cell", broken)
    row = tune_walk.run_or_failure(None)
    assert row["error"] == "ValueError: a bad gain"
    runs = (("walk", "clip:walk", 6.0, 1.75, 10),)
    assert tune_walk.score([row], runs) == 0.0
