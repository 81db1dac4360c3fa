"""The scenarios' results table, from scenario.json files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from styleteleop.scenarios.results import read_scenario_results, results_table_markdown


def write(root: Path, name: str, checks: list[dict], quick: bool = False) -> None:
    (root / name).mkdir(parents=True)
    content = {"scenario": name, "checks": checks, "parameters": {"quick": quick}}
    (root / name / "scenario.json").write_text(json.dumps(content))


def test_one_row_per_check_in_registry_order(tmp_path: Path) -> None:
    check = {"description": "max delay", "target": "<= 0.172 s", "paper": "0.172 s"}
    write(tmp_path, "operators", [{**check, "measured": "a | b", "passed": True}], quick=True)
    write(tmp_path, "sync", [{**check, "measured": "0.5 s", "passed": False}])
    (tmp_path / "not-a-scenario").mkdir()
    table = results_table_markdown(read_scenario_results(tmp_path)).splitlines()
    assert table[2] == "| sync | max delay | <= 0.172 s | 0.5 s | 0.172 s | **no** |"
    assert table[3] == "| operators (quick) | max delay | <= 0.172 s | a / b | 0.172 s | yes |"
    assert len(table) == 4


def test_a_folder_without_results_is_one_clear_error(tmp_path: Path) -> None:
    run = subprocess.run(
        [sys.executable, "-m", "styleteleop", "scenario-results", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2
    assert len(run.stderr.strip().splitlines()) == 1
    assert str(tmp_path) in run.stderr and "Traceback" not in run.stderr
