"""`bench walk-grid`: variants, the summary by hand, and a tiny real grid through the CLI."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from styleteleop.benchmarks.walk_grid import (
    BASE_VARIANT,
    Variant,
    format_walk_grid_table,
    grid_cells,
    parse_variants,
    run_walk_grid,
    summarise_fall_times,
)
from styleteleop.cli import EXIT_BAD_INPUT, main
from styleteleop.errors import InputError

RUN_KEYS = {
    "height_m",
    "seed",
    "fell",
    "fall_time_s",
    "simulated_s",
    "sync_delay_max_s",
    "mpjpe_local_mm",
    "character_steps",
    "operator_steps",
    "com_travel_ratio",
    "com_travel_direction_error_deg",
    "wall_s",
}
SUMMARY_KEYS = {"mean_fall_time_s", "min_fall_time_s", "stood", "runs"}


def test_summary_counts_a_run_that_stood_as_the_duration() -> None:
    summary = summarise_fall_times([2.0, None, 3.0], duration_s=5.0)
    assert summary == {
        "mean_fall_time_s": pytest.approx(10.0 / 3.0),
        "min_fall_time_s": 2.0,
        "stood": 1,
        "runs": 3,
    }
    assert summarise_fall_times([None, None], 5.0)["min_fall_time_s"] == 5.0


def test_variants_add_their_options_to_the_common_ones() -> None:
    (only,) = parse_variants(["controller.use_crvc=false"], [])
    assert only.name == BASE_VARIANT and only.overrides.options == ("controller.use_crvc=false",)
    base, stiff = parse_variants(
        ["motion.engage_s=0.5"],
        ["base:", "stiff:controller.pid.ankle=300:10, motion.stance.max_weight_shift_s=1"],
    )
    assert base.overrides.options == ("motion.engage_s=0.5",)
    assert stiff.overrides.options == (
        "motion.engage_s=0.5",
        "controller.pid.ankle=300:10",
        "motion.stance.max_weight_shift_s=1",
    )
    from styleteleop.teleop import TeleopConfig

    config = stiff.overrides.teleop(TeleopConfig())
    assert config.controller.pid_gains["ankle"].kd_nm_s_per_rad == 10.0
    assert config.motion.engage_s == 0.5 and config.motion.stance.max_weight_shift_s == 1.0


@pytest.mark.parametrize(
    ("common", "variants", "source", "place", "message"),
    [
        (["controller.kp=1"], [], "--set", "controller.kp=1", "unknown field 'kp'"),
        ([], [":controller.use_crvc=false"], "--variant", ":controller.use_crvc=false", "NAME"),
        ([], ["a:", "a:motion.engage_s=0"], "--variant", "a:motion.engage_s=0", "given twice"),
        ([], ["../up:"], "--variant", "../up:", "names the variant's folder"),
        ([], ["soft:controller.pid.ankle=x:1"], "--variant soft", "controller.pid.ankle=x:1", ""),
    ],
)
def test_bad_variants_are_input_errors(common, variants, source, place, message) -> None:
    with pytest.raises(InputError) as error:
        parse_variants(common, variants)
    assert (error.value.source, error.value.place) == (source, place)
    assert message in error.value.problem


def test_cells_interleave_the_variants_and_set_height_and_seed(tmp_path: Path) -> None:
    variants = parse_variants([], ["a:", "b:controller.use_crvc=false"])
    cells = grid_cells(variants, "clip:walk", 5.0, (1.55, 1.95), (0, 1), tmp_path)
    assert [(c.height_m, c.seed, c.variant.name) for c in cells[:3]] == [
        (1.55, 0, "a"),
        (1.55, 0, "b"),
        (1.55, 1, "a"),
    ]
    assert len({c.run_dir for c in cells}) == 8
    config = cells[-1].config()  # 1.95 m, seed 1, variant b: as `run --operator-height --seed`
    assert config.source_options.operator_height_m == 1.95 == config.operator_height_m
    assert config.source_options.seed == 1 and config.duration_s == 5.0
    assert config.controller.use_crvc is False and cells[0].config().controller.use_crvc


def test_bad_source_or_grid_fails_before_running(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="unknown clip"):
        run_walk_grid([Variant("a")], source="clip:nope", duration_s=0.3)
    with pytest.raises(InputError, match=r"stature_m must be in \[1.2, 2.2\] m"):
        run_walk_grid([Variant("a")], source="clip:stand", duration_s=0.3, heights_m=(2.5,))
    with pytest.raises(ValueError, match="seeds must be distinct"):
        run_walk_grid([Variant("a")], source="clip:stand", duration_s=0.3, seeds=(1, 1))


def test_tiny_real_grid_prints_the_table_and_writes_the_json(tmp_path: Path, capsys) -> None:
    out = tmp_path / "grid.json"
    runs = tmp_path / "runs"
    argv = ["bench", "walk-grid", "clip:stand", "--duration", "0.3", "--heights", "1.75"]
    argv += ["--seeds", "0", "--set", "controller.pid.ankle=300:10", "--runs-dir", str(runs)]
    assert main([*argv, "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    result = json.loads(out.read_text())
    assert set(result) == {"source", "duration_s", "heights_m", "seeds", "jobs", "variants"}
    assert (result["source"], result["duration_s"], result["jobs"]) == ("clip:stand", 0.3, 1)
    assert result["heights_m"] == [1.75] and result["seeds"] == [0]
    (variant,) = result["variants"].values()
    assert variant["overrides"] == ["controller.pid.ankle=300:10"]
    (run,) = variant["runs"]
    assert set(run) == RUN_KEYS and (run["height_m"], run["seed"]) == (1.75, 0)
    assert run["fell"] is False and run["fall_time_s"] is None  # 0.3 s of standing
    assert 0.2 < run["simulated_s"] <= 0.3
    assert set(variant["summary"]) == SUMMARY_KEYS
    assert variant["summary"]["stood"] == 1 and variant["summary"]["mean_fall_time_s"] == 0.3
    # the run folder was kept, with the override in its config
    config = json.loads((runs / BASE_VARIANT / "h1.75_seed0" / "config.json").read_text())
    assert config["teleop"]["controller"]["pid_gains"]["ankle"]["kp_nm_per_rad"] == 300.0
    assert format_walk_grid_table(result) in printed
    assert re.search(r"^base +1\.75 m +-$", printed, re.MULTILINE)
    assert "stood 1/1  steps 0/0  (controller.pid.ankle=300:10)" in printed


def test_worker_processes_give_the_same_results_as_one(tmp_path: Path) -> None:
    variants = parse_variants([], ["a:", "margin:controller.whole_body.support_margin_m=0.02"])
    cells = dict(source="clip:stand", duration_s=0.3, heights_m=(1.55,), seeds=(0,))
    one = run_walk_grid(variants, jobs=1, **cells)
    two = run_walk_grid(variants, jobs=2, **cells)
    assert two["jobs"] == 2
    for name in ("a", "margin"):  # compared as JSON text: NaN (no sync delay) is not == NaN
        runs = [
            json.dumps(
                [
                    {k: v for k, v in r.items() if k != "wall_s"}
                    for r in grid["variants"][name]["runs"]
                ]
            )
            for grid in (one, two)
        ]
        assert runs[0] == runs[1]
    # the variants really differ (the override reached the run)
    assert one["variants"]["a"]["runs"][0]["mpjpe_local_mm"] != pytest.approx(
        one["variants"]["margin"]["runs"][0]["mpjpe_local_mm"], rel=1e-9
    )


def test_cli_bad_set_is_one_line_and_exit_2(capsys) -> None:
    assert main(["bench", "walk-grid", "--set", "motion.stance.lag=1"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.startswith("styleteleop: error: --set: motion.stance.lag=1: unknown field 'lag'")
    assert "\n" not in err
