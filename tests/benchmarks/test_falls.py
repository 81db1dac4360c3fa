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
        }
        assert 0 < row["duration_s"] <= 1.0 + 1e-9
        assert row["character_steps"] >= 0 and row["operator_steps"] >= 0
    assert set(result["walk_sync"]) == {"with_compensation_s", "without_compensation_s"}
    table = format_falls_table(result)
    assert "clip:walk 1.75 m" in table and "issue 5's fall and sync targets met" in table
