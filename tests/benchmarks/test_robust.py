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


def test_pushes_bisect_the_walk_and_report_its_baseline() -> None:
    from styleteleop.benchmarks.robust import PUSH_PROTOCOLS, format_pushes_table, run_pushes

    pushes = run_pushes(iterations=1, sources=("clip:walk",), directions=("back",))
    walk = pushes["clip:walk"]
    protocol = PUSH_PROTOCOLS["clip:walk"]
    assert (walk["hit_time_s"], walk["observe_s"]) == (protocol.hit_time_s, protocol.observe_s)
    # The walk falls by itself, but after the window: the window is measurable.
    assert walk["baseline"]["fell"]
    assert walk["baseline"]["fall_time_s"] > protocol.hit_time_s + protocol.observe_s
    # One bisection step in 0-40 N s: 40 if survived, else 20 or 0 by the middle run; then
    # the probes at 1/4, 1/2, 3/4 of it say whether survival held below.
    largest, monotone = walk["max_impulse_n_s"]["back"], walk["monotone_below"]["back"]
    assert largest in (0.0, 20.0, 40.0)
    assert isinstance(monotone, bool)
    table = format_pushes_table(pushes)
    assert f"falls {walk['baseline']['fall_time_s']:.2f} s" in table
    cells = table.splitlines()[-1].split()[-4:]  # front, back, left, right
    assert cells == ["-", f"{largest:.2f}" + ("" if monotone else "*"), "-", "-"]


def test_pushes_are_not_measured_when_the_baseline_falls_in_the_window(monkeypatch) -> None:
    from styleteleop.benchmarks import robust

    monkeypatch.setitem(robust.PUSH_PROTOCOLS, "clip:walk", robust.PushProtocol(1.0, 2.0))
    pushes = robust.run_pushes(iterations=1, sources=("clip:walk",), directions=("left",))
    assert pushes["clip:walk"]["max_impulse_n_s"] == {"left": None}
    assert " - " in robust.format_pushes_table(pushes).splitlines()[-1] + " "
