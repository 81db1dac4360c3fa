"""The robustness bench's schema and table on a reduced run (timing is never tested)."""

from __future__ import annotations

from styleteleop.benchmarks.robust import FAULT_AT_S, format_robust_table, run_sensor_faults


def test_sensor_fault_runs_report_falls_and_mpjpe() -> None:
    faults = run_sensor_faults(
        duration_s=FAULT_AT_S + 0.5, sources=("clip:stand",), faults=("dropout_0.25s",)
    )
    row = faults["clip:stand"]["dropout_0.25s"]
    assert set(row) == {"fell", "fall_time_s", "mpjpe_local_mm", "duration_s"}
    assert isinstance(row["fell"], bool)
    assert (row["fall_time_s"] is None) == (not row["fell"])
    assert 0 < row["duration_s"] <= FAULT_AT_S + 0.5 + 1e-9
    table = format_robust_table(
        {
            "sensor_faults": faults,
            "fault_at_s": FAULT_AT_S,
            "duration_s": FAULT_AT_S + 0.5,
            "fuzz": {"cases": 3, "crashes": 0},
        }
    )
    assert "dropout_0.25s" in table and "fuzz: 3 cases, 0 crashes" in table
