"""What every scenario shares: its runs, its checks, its folder and page."""

from __future__ import annotations

import html
import json
from collections.abc import Callable
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from styleteleop.benchmarks.overrides import NO_OVERRIDES, ConfigOverrides
from styleteleop.capture.frame import Recording
from styleteleop.capture.online import OperatorSource
from styleteleop.report.run_report import build_report, data_uri
from styleteleop.run_folder import write_json_atomic
from styleteleop.teleop import TeleopConfig, TeleopRun

Progress = Callable[[str], None]
# ``scenario --set``: applied by `run_one` to every run of the scenario (set by
# `registry.run_scenario` for the duration of one scenario).
RUN_OVERRIDES: ContextVar[ConfigOverrides] = ContextVar("RUN_OVERRIDES", default=NO_OVERRIDES)


@dataclass(frozen=True)
class Check:
    """One target of the scenario: what is asked, what was measured, the paper's figure."""

    description: str
    target: str
    measured: str
    passed: bool
    paper: str = "-"


@dataclass
class ScenarioResult:
    """The scenario's runs (name -> metrics) and checks; `passed` when every check is."""

    name: str
    runs: dict[str, dict[str, Any]] = field(default_factory=dict)
    checks: list[Check] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    figures: list[tuple[str, bytes]] = field(default_factory=list)  # (caption, PNG)
    parameters: dict[str, Any] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(check.passed for check in self.checks)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scenario": self.name,
            "passed": self.passed,
            "checks": [check.__dict__ for check in self.checks],
            "runs": self.runs,
            "notes": self.notes,
            "parameters": self.parameters,
        }


def run_config(config: TeleopConfig) -> TeleopConfig:
    """``config`` with the scenario's ``--preset`` and ``--set`` overrides (`RUN_OVERRIDES`)."""
    return RUN_OVERRIDES.get().teleop(config)


def run_one(
    result: ScenarioResult,
    out_dir: Path,
    run_name: str,
    config: TeleopConfig,
    recording: Recording | OperatorSource | None = None,
    *,
    video: bool,
    progress: Progress | None,
) -> dict[str, Any]:
    """One teleoperation run into ``out_dir/run_name`` with its report; its metrics. The
    scenario's overrides apply to ``config`` (`run_config`)."""
    if progress is not None:
        progress(f"{result.name}: {run_name}")
    run_dir = out_dir / run_name
    metrics = TeleopRun(run_config(config), run_dir, recording).run()
    build_report(run_dir, video=video)
    result.runs[run_name] = metrics
    return metrics


def format_seconds(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f} s"


def write_scenario(result: ScenarioResult, out_dir: Path) -> Path:
    """scenario.json and a self-contained report.html in ``out_dir``; the page's path."""
    write_json_atomic(out_dir / "scenario.json", result.to_dict())
    rows = "".join(
        f"<tr><td>{html.escape(c.description)}</td><td>{html.escape(c.target)}</td>"
        f"<td>{html.escape(c.measured)}</td><td>{html.escape(c.paper)}</td>"
        f"<td class={'pass' if c.passed else 'fail'}>{'yes' if c.passed else 'no'}</td></tr>"
        for c in result.checks
    )
    runs = "".join(
        f"<tr><td><a href='{html.escape(name)}/report.html'>{html.escape(name)}</a></td>"
        f"<td>{'yes' if m.get('fell') else 'no'}</td><td>{format_seconds(m.get('fall_time_s'))}</td>"
        f"<td>{format_seconds(m.get('sync_delay_max_s'))}</td>"
        f"<td>{m.get('duration_s', 0):.2f} s</td></tr>"
        for name, m in result.runs.items()
    )
    notes = "".join(f"<li>{html.escape(note)}</li>" for note in result.notes)
    figures = "".join(
        f"<figure><img alt='{html.escape(caption)}' src='{data_uri(png, 'image/png')}'>"
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        for caption, png in result.figures
    )
    parameters = html.escape(json.dumps(result.parameters, indent=2, default=str))
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>styleteleop scenario {html.escape(result.name)}</title>
<style>body {{ font-family: sans-serif; max-width: 1000px; margin: 2em auto; color: #222; }}
table {{ border-collapse: collapse; }} td, th {{ border: 1px solid #ccc; padding: 0.2em 0.6em; }}
td.pass {{ color: #176617; }} td.fail {{ color: #a11; font-weight: bold; }}
img {{ max-width: 100%; }}</style></head><body>
<h1>Scenario {html.escape(result.name)}: {"passed" if result.passed else "not passed"}</h1>
<h2>Checks</h2><table><tr><th>check</th><th>target</th><th>measured</th><th>paper</th><th>met</th></tr>{rows}</table>
<h2>Runs</h2><p>Each run folder has its own report (plots, metrics, a video).</p>
<table><tr><th>run</th><th>fell</th><th>fall time</th><th>sync delay max</th><th>simulated</th></tr>{runs}</table>
{f"<h2>Figures</h2>{figures}" if figures else ""}
{f"<h2>Notes</h2><ul>{notes}</ul>" if notes else ""}
<details><summary>Scenario parameters</summary><pre>{parameters}</pre></details>
</body></html>
"""
    path = out_dir / "report.html"
    path.write_text(page, encoding="utf-8")
    return path
