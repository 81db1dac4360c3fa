"""`styleteleop run` writes the run folder DESIGN.md and issue 5 name, with SI metrics."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from styleteleop.capture.azure_kinect_json import read_azure_kinect_json
from styleteleop.cli import main
from styleteleop.metrics.run_metrics import METRIC_KEYS
from styleteleop.run_folder import read_json_lines


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "walk"
    assert main(["run", "clip:walk", "--duration", "1.0", "--out", str(out)]) == 0
    return out


def test_run_folder_has_every_file(run_dir: Path) -> None:
    for name in (
        "config.json",
        "metrics.json",
        "trajectory.jsonl",
        "events.jsonl",
        "operator.k4a.json",
    ):
        assert (run_dir / name).is_file(), name


def test_metrics_json_schema(run_dir: Path) -> None:
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for key in METRIC_KEYS:
        assert key in metrics, key
    assert isinstance(metrics["fell"], bool)
    assert metrics["fall_time_s"] is None or 0 <= metrics["fall_time_s"] <= metrics["duration_s"]
    assert isinstance(metrics["unmatched_transitions"], int)
    for key in ("realtime_factor", "physics_realtime_factor", "duration_s"):
        assert metrics[key] > 0, key
    for key in (
        "sync_delay_max_s",
        "sync_delay_mean_s",
        "com_lag_s",
        "mpjpe_local_mm",
        "mpjpe_global_mm",
    ):
        assert metrics[key] is None or math.isfinite(metrics[key]), key


def test_trajectory_has_one_line_per_control_tick(run_dir: Path) -> None:
    ticks = read_json_lines(run_dir / "trajectory.jsonl")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert len(ticks) == metrics["control_ticks"]
    # 133 ticks per simulated second (the rate contract), to within the tick in progress.
    assert abs(len(ticks) - 133 * metrics["duration_s"]) <= 1
    times = [tick["time_s"] for tick in ticks]
    assert times == sorted(times)
    assert {"root_position_m", "com_position_m", "link_positions_m", "contact"} <= set(ticks[0])


def test_config_and_operator_frames_replay(run_dir: Path) -> None:
    config = json.loads((run_dir / "config.json").read_text())
    assert config["teleop"]["source"] == "clip:walk"
    assert config["teleop"]["controller"]["pid_rate_hz"] == 600.0
    operator = read_azure_kinect_json(run_dir / "operator.k4a.json")
    assert len(operator.frames) > 10
    assert operator.metadata["operator_height_m"] == 1.75


@pytest.mark.parametrize("signal_name", ["SIGTERM", "SIGINT"])
def test_a_stopped_run_closes_its_folder_with_what_it_had(
    tmp_path: Path, standing_recording, signal_name: str
) -> None:
    """A run stopped by SIGTERM or Ctrl-C (SIGINT) exits 130 and leaves a complete
    metrics.json and a trajectory with exactly the ticks the metrics counted."""
    import signal
    import subprocess
    import sys
    import time

    from styleteleop.capture.azure_kinect_json import write_azure_kinect_json

    source = tmp_path / "standing.k4a.json"
    write_azure_kinect_json(standing_recording(1.75, 30.0), source)
    out = tmp_path / "run"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "styleteleop",
            "run",
            str(source),
            "--duration",
            "30",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while (
        not (out / "trajectory.jsonl").exists()
        or (out / "trajectory.jsonl").stat().st_size < 100_000
    ):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.2)
    process.send_signal(getattr(signal, signal_name))
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["interrupted"] is True
    assert 0 < metrics["duration_s"] < 30
    assert len(read_json_lines(out / "trajectory.jsonl")) == metrics["control_ticks"]
    assert (out / "operator.k4a.json").is_file()


@pytest.fixture(scope="module")
def paper_run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "walk_paper"
    command = ["run", "clip:walk", "--duration", "1.0", "--preset", "paper", "--out", str(out)]
    assert main(command) == 0
    return out


@pytest.mark.parametrize("method_run_dir", ["run_dir", "paper_run_dir"])
def test_events_name_their_kind_and_time(method_run_dir: str, request) -> None:
    run_dir = request.getfixturevalue(method_run_dir)
    events = read_json_lines(run_dir / "events.jsonl")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    for event in events:
        assert event["kind"] in {"ipm_tilt", "ankle_flip", "fall"}, event
        assert 0 <= event["time_s"] <= metrics["duration_s"] + 1e-9


def test_the_papers_ankle_flip_bound_reaches_the_events(paper_run_dir: Path) -> None:
    """The ankle flip bound (eq 26-27) acts in section 6's PID path: its events reach the
    folder too."""
    kinds = {event["kind"] for event in read_json_lines(paper_run_dir / "events.jsonl")}
    assert "ankle_flip" in kinds
