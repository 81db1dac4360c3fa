"""The robustness bench's schema and table on a reduced run (timing is never tested)."""

from __future__ import annotations

import pytest

from styleteleop.benchmarks.robust import FAULT_AT_S, format_robust_table, run_sensor_faults
from styleteleop.presets import papers_method, with_method
from styleteleop.teleop import TeleopConfig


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


def test_pushes_bisect_the_walk_and_report_its_baseline() -> None:
    from styleteleop.benchmarks.robust import (
        BASELINE_FALL_MARGIN_S,
        PUSH_PROTOCOLS,
        format_pushes_table,
        run_pushes,
    )

    # The paper's method, which falls on the walk by itself (the default walks it: README).
    paper = with_method(TeleopConfig(), papers_method())
    pushes = run_pushes(
        iterations=1, sources=("clip:walk",), directions=("back",), base_config=paper
    )
    walk = pushes["clip:walk"]
    protocol = PUSH_PROTOCOLS["clip:walk"]
    assert walk["hit_time_s"] == protocol.hit_time_s
    # The walk falls by itself: the window ends just before that fall.
    assert walk["baseline"]["fell"]
    assert walk["window_end_s"] == pytest.approx(
        walk["baseline"]["fall_time_s"] - BASELINE_FALL_MARGIN_S
    )
    # One bisection step in 0-40 N s: 40 if survived, else 20 or 0 by the middle run; then
    # the probes at 1/4, 1/2, 3/4 of it say whether survival held below.
    largest, monotone = walk["max_impulse_n_s"]["back"], walk["monotone_below"]["back"]
    assert largest in (0.0, 20.0, 40.0)
    assert isinstance(monotone, bool)
    table = format_pushes_table(pushes)
    assert f"falls {walk['baseline']['fall_time_s']:.2f} s" in table
    cells = table.splitlines()[-1].split()[-4:]  # front, back, left, right
    assert cells == ["-", f"{largest:.2f}" + ("" if monotone else "*"), "-", "-"]


@pytest.mark.parametrize(
    "protocol, baseline_fall_s, expected_s",
    [
        ((3.0, 3.0, False), None, 6.0),  # stands: the whole window
        ((3.0, 3.0, False), 5.0, None),  # falls by itself inside the window: nothing to measure
        ((3.0, 3.0, False), 7.0, 6.0),  # falls by itself after it
        ((0.8, 3.0, True), 2.0, 1.95),  # the walk: until just before its own fall
        ((0.8, 3.0, True), 1.0, None),  # less than MIN_WINDOW_S left
    ],
)
def test_push_window(protocol, baseline_fall_s, expected_s) -> None:
    from styleteleop.benchmarks.robust import PushProtocol, push_window_end_s

    end_s = push_window_end_s(PushProtocol(*protocol), baseline_fall_s)
    assert end_s == (None if expected_s is None else pytest.approx(expected_s))


def test_every_run_takes_the_base_config(monkeypatch) -> None:
    """The command's ``--set`` options reach every sensor-fault and push run."""
    from styleteleop.benchmarks import robust

    seen = []

    class RecordingRun:
        def __init__(self, config, out, recording) -> None:
            seen.append(config)

        def run(self) -> dict:
            return {"fell": False, "fall_time_s": None, "mpjpe_local_mm": 1.0, "duration_s": 1.0}

    monkeypatch.setattr(robust, "TeleopRun", RecordingRun)
    base = with_method(TeleopConfig(), papers_method())  # not the default law
    run_sensor_faults(
        duration_s=FAULT_AT_S + 0.5,
        sources=("clip:stand",),
        faults=("dropout_0.25s", "jitter_20mm"),
        base_config=base,
    )
    robust.run_pushes(iterations=2, sources=("clip:stand",), directions=("back",), base_config=base)
    assert len(seen) > 4
    assert all(config.controller.law == "paper" for config in seen)
    assert {config.source for config in seen} == {"clip:stand"}
    assert any(config.balls for config in seen) and not all(config.balls for config in seen)
