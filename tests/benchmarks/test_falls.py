"""The issue-5 targets bench on a reduced run: its rows, the sync pair and the table."""

from __future__ import annotations

from styleteleop.benchmarks.falls import WALK_WITHOUT, format_falls_table, run_falls_bench


def test_reduced_falls_bench() -> None:
    result = run_falls_bench(clip_duration_s=1.0, clips=("walk",), heights_m=(1.75,))
    assert set(result["runs"]) == {"clip:walk 1.75 m", WALK_WITHOUT}
    for row in result["runs"].values():
        assert set(row) == {
            "fell",
            "fall_time_s",
            "duration_s",
            "sync_delay_max_s",
            "mpjpe_local_mm",
            "character_steps",
            "operator_steps",
            "com_travel_ratio",
            "com_travel_direction_error_deg",
        }
        assert 0 < row["duration_s"] <= 1.0 + 1e-9
        assert row["character_steps"] >= 0 and row["operator_steps"] >= 0
    assert set(result["walk_sync"]) == {"with_compensation_s", "without_compensation_s"}
    table = format_falls_table(result)
    assert "clip:walk 1.75 m" in table and "issue 5's fall and sync targets met" in table


def test_overrides_reach_every_run_and_the_result(monkeypatch, tmp_path) -> None:
    import styleteleop.benchmarks.falls as falls
    from styleteleop.benchmarks.overrides import parse_overrides

    configs = {}
    real_run = falls.TeleopRun

    class RecordingRun(real_run):
        def __init__(self, config, out_dir, *args, **kwargs):
            configs[out_dir.name] = config
            super().__init__(config, out_dir, *args, **kwargs)

    from styleteleop.cli import main

    recordings = tmp_path / "recordings"
    recordings.mkdir()
    assert (
        main(["record", "clip:stand", "--duration", "0.3", "--out", str(recordings / "a.json")])
        == 0
    )
    monkeypatch.setattr(falls, "TeleopRun", RecordingRun)
    overrides = parse_overrides(["controller.com_kp_n_per_m=900", "motion.engage_s=0.5"])
    result = run_falls_bench(
        clip_duration_s=0.3,
        recordings_dir=recordings,
        clips=("walk",),
        heights_m=(1.75,),
        overrides=overrides,
    )
    assert len(configs) == 3 and "a.json" in configs  # the clip, the recording, no compensation
    for name, config in configs.items():
        assert config.controller.com_kp_n_per_m == 900.0 and config.motion.engage_s == 0.5
        # The walk without compensation keeps the overrides and switches compensation off.
        assert config.controller.use_compensation is ("no compensation" not in name)
    assert result["overrides"] == ["controller.com_kp_n_per_m=900", "motion.engage_s=0.5"]
    assert "overrides: controller.com_kp_n_per_m=900 motion.engage_s=0.5" in format_falls_table(
        result
    )
