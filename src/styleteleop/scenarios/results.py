"""The results table of every scenario next to the paper's numbers, from their scenario.json.

`styleteleop scenario-results [DIR]` prints it (Markdown) for the scenario folders under DIR
(default runs/scenarios, where `make scenarios` writes them); the README's table is its output.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from styleteleop.errors import InputError
from styleteleop.scenarios.registry import SCENARIOS


def read_scenario_results(root: Path) -> dict[str, dict[str, Any]]:
    """scenario name -> its scenario.json, for each scenario folder found under ``root``."""
    if not root.is_dir():
        raise InputError(str(root), "", "no such folder (run `make scenarios` first)")
    results = {}
    for name in SCENARIOS:
        path = root / name / "scenario.json"
        if path.is_file():
            try:
                results[name] = json.loads(path.read_text())
            except (OSError, ValueError) as error:
                raise InputError(str(path), "", f"unreadable scenario.json: {error}") from None
    if not results:
        raise InputError(str(root), "", f"no scenario.json in any of {', '.join(SCENARIOS)}")
    return results


def _cell(text: Any) -> str:
    return str(text).replace("|", "/").replace("\n", " ")


def results_table_markdown(results: dict[str, dict[str, Any]]) -> str:
    """One row per check: scenario, check, target, measured, paper, met."""
    lines = [
        "| scenario | check | target | measured | paper | met |",
        "|---|---|---|---|---|---|",
    ]
    for name, result in results.items():
        quick = " (quick)" if result.get("parameters", {}).get("quick") else ""
        for check in result.get("checks", []):
            lines.append(
                "| "
                + " | ".join(
                    _cell(value)
                    for value in (
                        name + quick,
                        check["description"],
                        check["target"],
                        check["measured"],
                        check.get("paper", "-"),
                        "yes" if check["passed"] else "**no**",
                    )
                )
                + " |"
            )
    return "\n".join(lines)
