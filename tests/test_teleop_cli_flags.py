"""`styleteleop run --reset-on-fall` reaches the run's config, and the summary counts falls."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from styleteleop.cli import main


@pytest.mark.parametrize("flag, expected", [([], False), (["--reset-on-fall"], True)])
def test_reset_on_fall_flag(tmp_path: Path, capsys, flag: list[str], expected: bool) -> None:
    out = tmp_path / "run"
    assert main(["run", "clip:stand", "--duration", "0.2", "--out", str(out), *flag]) == 0
    config = json.loads((out / "config.json").read_text())["teleop"]
    assert config["reset_on_fall"] is expected
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["fall_count"] == 0 and metrics["fall_times_s"] == []
    summary = capsys.readouterr().out
    assert any(line.split() == ["falls", "0"] for line in summary.splitlines())
