"""The speed bench: its stage timer, its percentiles, its schema on a short run (no timing)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from styleteleop.benchmarks.speed import (
    NON_PHYSICS,
    STAGES,
    format_speed_table,
    ratio_without_stages,
    run_speed_bench,
    stage_percentiles_ms,
)
from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control import loop as loop_module
from styleteleop.control.controller import BalanceController
from styleteleop.control.loop import ControlLoop, StageTimer
from styleteleop.sim.character import Character
from styleteleop.sim.world import World


class FakeClock:
    """perf_counter stand-in: each call returns the next of the given times [s]."""

    def __init__(self, times_s: list[float]) -> None:
        self._times_s = iter(times_s)

    def __call__(self) -> float:
        return next(self._times_s)


def test_timer_charges_each_lap_to_its_stage_in_the_running_tick(monkeypatch):
    monkeypatch.setattr(
        loop_module.time, "perf_counter", FakeClock([0.0, 1.0, 1.5, 2.0, 4.0, 4.5, 7.0, 7.25])
    )
    timer = StageTimer()  # mark at 0.0
    timer.lap("physics")  # 1.0: before any tick, charged to none
    timer.begin_tick()
    timer.lap("control")  # 1.5: 0.5 s
    timer.lap("control")  # 2.0: 0.5 s more
    timer.lap("physics")  # 4.0: 2.0 s
    timer.mark()  # 4.5: the 0.5 s since 4.0 is charged to none
    timer.begin_tick()
    timer.lap("physics")  # 7.0: 2.5 s
    assert timer.ticks == [{"control": 1.0, "physics": 2.0}, {"physics": 2.5}]


def test_percentiles_by_hand():
    ticks = [
        {"physics": 0.001, "control_pid": 0.002, "motion": 0.001},
        {"physics": 0.003},  # every other stage took 0 s in this tick
    ]
    stages = stage_percentiles_ms(ticks)
    assert set(stages) == {*STAGES, NON_PHYSICS, "total"}
    assert stages[NON_PHYSICS]["p50_ms"] == pytest.approx(1.5)  # median of 3 ms and 0 ms
    assert stages[NON_PHYSICS]["p99_ms"] == pytest.approx(2.97)  # 0 + 0.99 (3 - 0), linear
    assert stages["physics"]["mean_ms"] == pytest.approx(2.0)
    assert stages["total"]["p50_ms"] == pytest.approx(3.5)  # median of 4 ms and 3 ms
    assert stages["recording"] == {"p50_ms": 0.0, "p99_ms": 0.0, "mean_ms": 0.0}


def test_a_timed_loop_steps_exactly_as_an_untimed_one():
    def trajectory(timer: StageTimer | None) -> list[np.ndarray]:
        with World() as world:
            character = Character(world)
            loop = ControlLoop(world, character, BalanceController(character.model), timer=timer)
            targets = standing_targets(character, character.read_state())
            states = [loop.step(targets) for _ in range(40)]
            return [s.link_com_positions_in_world_m for s in states if s is not None]

    timer = StageTimer()
    timed = trajectory(timer)
    untimed = trajectory(None)
    assert len(timed) == len(untimed) == len(timer.ticks) == 9  # ticks on steps 0, 5, ..., 37
    assert all(np.array_equal(a, b) for a, b in zip(timed, untimed, strict=True))
    assert all(
        {"state_read", "control_slow", "control_pid", "physics"} <= set(tick)
        for tick in timer.ticks
    )


def test_bench_schema_on_a_short_walk(tmp_path):
    result = run_speed_bench("clip:walk", duration_s=0.5, out_dir=tmp_path / "run")
    # The run ends at the clip's last frame before 0.5 s, whatever the clip's rate.
    assert 0.4 < result["simulated_s"] <= 0.5
    assert result["fell"] is False and result["fall_time_s"] is None
    steps = round(result["simulated_s"] * 600)
    assert result["control_ticks"] == (steps - 1) * 133 // 600 + 1  # ticks on steps 0..n-1
    assert result["physics_realtime_factor"] > 0 and result["loop_realtime_factor"] > 0
    assert result["ratio"] == pytest.approx(
        result["loop_realtime_factor"] / result["physics_realtime_factor"]
    )
    assert set(result["stages"]) == {*STAGES, NON_PHYSICS, "total"}
    for name, row in result["stages"].items():
        assert 0.0 <= row["p50_ms"] <= row["p99_ms"], name
    # The clip drives the character from its first tick: every stage ran.
    assert all(result["stages"][stage]["mean_ms"] > 0 for stage in STAGES)
    assert (tmp_path / "run" / "trajectory.jsonl").exists()
    assert set(result["ratio_without"]) == {*STAGES, NON_PHYSICS} - {"physics"}
    # Removing any stage's time can only raise the ratio, removing all of them the most.
    assert all(value > result["ratio"] for value in result["ratio_without"].values())
    assert result["ratio_without"][NON_PHYSICS] == max(result["ratio_without"].values())
    table = format_speed_table(result)
    assert all(name in table for name in result["stages"])
    assert "fell" not in table


def test_ratio_without_a_stage_by_hand():
    # 1 s simulated in 4 s of wall time (loop factor 0.25) beside physics at 2: ratio 0.125.
    ticks = [{"motion": 1.0, "physics": 0.5, "recording": 0.25}, {"motion": 0.5, "physics": 0.5}]
    without = ratio_without_stages(
        ticks, simulated_s=1.0, loop_realtime_factor=0.25, physics_realtime_factor=2.0
    )
    assert without["motion"] == pytest.approx(1.0 / (4.0 - 1.5) / 2.0)
    assert without["recording"] == pytest.approx(1.0 / (4.0 - 0.25) / 2.0)
    assert without["control_pid"] == pytest.approx(0.125)  # a stage that took no time
    assert without[NON_PHYSICS] == pytest.approx(1.0 / (4.0 - 1.75) / 2.0)
    assert "physics" not in without


def test_table_says_when_the_run_fell():
    result = {
        "source": "clip:walk",
        "duration_s": 20.0,
        "simulated_s": 1.17,
        "fell": True,
        "fall_time_s": 1.17,
        "control_ticks": 156,
        "physics_realtime_factor": 10.0,
        "loop_realtime_factor": 2.0,
        "ratio": 0.2,
        "stages": stage_percentiles_ms([{"physics": 0.001}]),
    }
    assert "1.17 of 20.00 s simulated (fell at 1.17 s" in format_speed_table(result)


def test_the_raw_physics_probe_replays_a_controlled_stand():
    """The probe's torques, replayed in a fresh world with no control, give the very stand
    they were recorded from (PyBullet is deterministic): the physics timed is that of the
    standing character, not of a collapsing one."""
    from styleteleop.control.controller import ControllerConfig
    from styleteleop.sim.world import WorldConfig
    from styleteleop.teleop import replay_torques, standing_torque_sequence, start_pose_targets

    torques = standing_torque_sequence(WorldConfig(), ControllerConfig(), 0.5)
    assert len(torques) == 300
    with World() as world:
        character = Character(world)
        loop = ControlLoop(world, character, BalanceController(character.model))
        targets = start_pose_targets(character.read_state())
        for _ in torques:
            loop.step(targets)
        controlled = character.read_state()
    with World() as world:
        character = Character(world)
        replay_torques(world, character, torques)
        replayed = character.read_state()
    assert np.array_equal(replayed.root_position_in_world_m, controlled.root_position_in_world_m)
    assert replayed.feet_in_contact == {"left": True, "right": True}
    assert replayed.root_position_in_world_m[2] > 0.9  # standing, not a heap


def test_bench_speed_takes_the_runs_set_options(tmp_path, monkeypatch, capsys):
    from styleteleop import cli
    from styleteleop.benchmarks import speed

    seen = []

    def recording_bench(source, duration_s, config=None, out_dir=None):
        seen.append(config)
        return run_speed_bench(source, duration_s, config, out_dir)

    monkeypatch.setattr(speed, "run_speed_bench", recording_bench)
    out = tmp_path / "speed.json"
    args = ["bench", "speed", "--duration", "0.3", "--set", "controller.law=whole_body"]
    assert cli.main([*args, "--json", str(out)]) == 0
    assert seen[0].controller.law == "whole_body"
    assert json.loads(out.read_text())["simulated_s"] > 0.2
