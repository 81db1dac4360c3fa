"""The scenarios by name, and the one entry point the CLI calls."""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import Any

from styleteleop.benchmarks.overrides import NO_OVERRIDES, ConfigOverrides
from styleteleop.errors import InputError
from styleteleop.scenarios.base import RUN_OVERRIDES, Progress, write_scenario
from styleteleop.scenarios.kick_ball import run_kick_ball
from styleteleop.scenarios.operators import run_operators
from styleteleop.scenarios.push import run_push
from styleteleop.scenarios.styles import run_styles
from styleteleop.scenarios.sync import run_sync

SCENARIOS = {
    "sync": run_sync,
    "operators": run_operators,
    "styles": run_styles,
    "kick-ball": run_kick_ball,
    "push-step": partial(run_push, "push-step"),
    "push-wave": partial(run_push, "push-wave"),
}


def run_scenario(
    name: str,
    out_dir: Path,
    quick: bool = False,
    progress: Progress | None = None,
    overrides: ConfigOverrides = NO_OVERRIDES,
    **options: Any,
) -> dict[str, Any]:
    """Run a scenario into ``out_dir``, every run with ``overrides`` (``--set``); its
    scenario.json content."""
    if name not in SCENARIOS:
        raise InputError(name, "", f"unknown scenario; the scenarios are: {', '.join(SCENARIOS)}")
    out_dir.mkdir(parents=True, exist_ok=True)
    token = RUN_OVERRIDES.set(overrides)
    try:
        result = SCENARIOS[name](out_dir, quick=quick, progress=progress, **options)
    finally:
        RUN_OVERRIDES.reset(token)
    result.parameters.setdefault("quick", quick)
    result.parameters["set"] = list(overrides.options)
    write_scenario(result, out_dir)
    return result.to_dict()
