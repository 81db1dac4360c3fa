"""The run folder keeps what was recorded, whole files are complete or absent."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from styleteleop.run_folder import RunFolder, read_json_lines, write_json_atomic


def test_run_folder_writes_config_first_and_metrics_at_close(tmp_path: Path) -> None:
    folder = RunFolder(tmp_path / "run", {"seed": 3, "gain": np.float64(2.5)}, flush_every=2)
    assert json.loads((tmp_path / "run" / "config.json").read_text()) == {"seed": 3, "gain": 2.5}
    for tick in range(3):
        folder.trajectory.append({"t": tick / 133, "q": np.arange(3) * tick})
    folder.events.append({"t": 0.5, "kind": "fall"})
    # Before close: flushed lines are on disk, events immediately.
    assert len(read_json_lines(tmp_path / "run" / "trajectory.jsonl")) == 2
    assert read_json_lines(tmp_path / "run" / "events.jsonl") == [{"t": 0.5, "kind": "fall"}]
    assert not (tmp_path / "run" / "metrics.json").exists()
    folder.close({"fell": True, "fall_time_s": 0.5, "com_lag_s": float("nan")})
    assert len(read_json_lines(tmp_path / "run" / "trajectory.jsonl")) == 3
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics == {"fell": True, "fall_time_s": 0.5, "com_lag_s": None}


def test_atomic_write_leaves_nothing_on_failure(tmp_path: Path) -> None:
    with pytest.raises(TypeError):
        write_json_atomic(tmp_path / "bad.json", {"x": object()})
    assert list(tmp_path.iterdir()) == []


def test_cut_off_last_line_is_ignored(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    path.write_text('{"t": 0}\n{"t": 1}\n{"t": 2, "q": [1, ')
    assert read_json_lines(path) == [{"t": 0}, {"t": 1}]
