"""``styleteleop bench falls``: issue 5's targets, measured with the project's own loop.

The five DeepMimic clips of the issue (20 s each, looped) with the 1.55, 1.75 and 1.95 m
virtual operators at default noise; every recording under a folder (BVH walks, the Kinect
squat) over its whole length; and the walk's max sync delay with and without the torque
compensation. One row per run: fell?, when, max sync delay, local MPJPE.
"""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from styleteleop.benchmarks.overrides import NO_OVERRIDES, ConfigOverrides
from styleteleop.capture.source import SourceOptions
from styleteleop.teleop import TeleopConfig, TeleopRun

CLIPS = ("walk", "kick", "punch", "jump", "dance_a")
HEIGHTS_M = (1.55, 1.75, 1.95)
CLIP_DURATION_S = 20.0
PAPER_MAX_SYNC_DELAY_S = 0.172
NO_COMPENSATION = "no compensation"
WALK_WITHOUT = f"clip:walk 1.75 m, {NO_COMPENSATION}"


RUN_ROW_KEYS = (
    "fell",
    "fall_time_s",
    "duration_s",
    "sync_delay_max_s",
    "mpjpe_local_mm",
    "character_steps",
    "operator_steps",
    "com_travel_ratio",
    "com_travel_direction_error_deg",
)


def run_row(metrics: dict[str, Any]) -> dict[str, Any]:
    """One run's row of a bench: fell?, the first fall, simulated time, max sync delay, MPJPE,
    the steps the character and the operator took, how far the character went and how far
    off the operator's direction (`metrics.locomotion`: a character that stands still while the operator walks does not
    fall either)."""
    return {key: metrics.get(key) for key in RUN_ROW_KEYS}


def run_falls_bench(
    clip_duration_s: float = CLIP_DURATION_S,
    recordings_dir: Path | None = None,
    clips: tuple[str, ...] = CLIPS,
    heights_m: tuple[float, ...] = HEIGHTS_M,
    progress: Callable[[str], None] | None = None,
    overrides: ConfigOverrides = NO_OVERRIDES,
) -> dict[str, Any]:
    """``{"runs": {name: row}, "walk_sync": {...}, "targets_met": bool, "overrides": [...]}``.

    ``overrides`` (``--set``) apply to every run; the walk without compensation switches it
    off on top of them."""
    runs: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="styleteleop-falls-") as scratch:

        def run(name: str, config: TeleopConfig) -> dict[str, Any]:
            if progress is not None:
                progress(name)
            metrics = TeleopRun(
                config, Path(scratch) / name.replace(":", "_").replace("/", "_")
            ).run()
            runs[name] = run_row(metrics)
            return metrics

        walk_with = None
        for clip in clips:
            for height in heights_m:
                config = overrides.teleop(
                    TeleopConfig(
                        source=f"clip:{clip}",
                        duration_s=clip_duration_s,
                        source_options=SourceOptions(operator_height_m=height),
                    )
                )
                metrics = run(f"clip:{clip} {height:.2f} m", config)
                if clip == "walk" and height == 1.75:
                    walk_with = (config, metrics)
        files = sorted(
            path
            for pattern in ("*.bvh", "*.json")
            for path in (recordings_dir.rglob(pattern) if recordings_dir else ())
        )
        for path in files:
            run(path.name, overrides.teleop(TeleopConfig(source=str(path), duration_s=None)))
        walk_sync: dict[str, Any] = {}
        if walk_with is not None:
            config, metrics = walk_with
            without = run(
                WALK_WITHOUT,
                dataclasses.replace(
                    config,
                    controller=dataclasses.replace(config.controller, use_compensation=False),
                ),
            )
            walk_sync = {
                "with_compensation_s": metrics.get("sync_delay_max_s"),
                "without_compensation_s": without.get("sync_delay_max_s"),
            }
    with_s = walk_sync.get("with_compensation_s")
    without_s = walk_sync.get("without_compensation_s")
    no_fall = all(not row["fell"] for name, row in runs.items() if NO_COMPENSATION not in name)
    # Issue 5 asks the walk without compensation to be "measurably worse": any larger max
    # delay or a fall (the sync scenario's "clearly worse" asks more: `clearly_worse_without`).
    targets_met = (
        no_fall
        and with_s is not None
        and with_s <= PAPER_MAX_SYNC_DELAY_S
        and (without_s is None or without_s > with_s or runs[WALK_WITHOUT]["fell"])
    )
    return {
        "runs": runs,
        "walk_sync": walk_sync,
        "targets_met": bool(targets_met),
        "overrides": list(overrides.options),
    }


def format_falls_table(result: dict[str, Any]) -> str:
    """A markdown table of the runs, then the sync delays and the verdict."""
    lines = [
        "| run | fell | fall time | simulated | max sync delay | MPJPE local | steps (character / "
        "operator) | COM travel | travel direction off the operator's |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def shown(value: Any, pattern: str) -> str:
        if value is None or (isinstance(value, float) and not np.isfinite(value)):
            return "-"
        return pattern.format(value)

    for name, row in result["runs"].items():
        lines.append(
            f"| {name} | {'yes' if row['fell'] else 'no'} | {shown(row['fall_time_s'], '{:.2f} s')} "
            f"| {shown(row['duration_s'], '{:.2f} s')} | {shown(row['sync_delay_max_s'], '{:.3f} s')} "
            f"| {shown(row['mpjpe_local_mm'], '{:.0f} mm')} "
            f"| {shown(row.get('character_steps'), '{}')} / {shown(row.get('operator_steps'), '{}')} "
            f"| {shown(row.get('com_travel_ratio'), '{:.2f}')} "
            f"| {shown(row.get('com_travel_direction_error_deg'), '{:+.0f} deg')} |"
        )
    sync = result["walk_sync"]
    if sync:
        lines.append(
            f"walk max sync delay: {shown(sync['with_compensation_s'], '{:.3f} s')} with "
            f"compensation, {shown(sync['without_compensation_s'], '{:.3f} s')} without "
            f"(paper: < {PAPER_MAX_SYNC_DELAY_S} s with, 0.798 s without)"
        )
    if result.get("overrides"):
        lines.append("overrides: " + " ".join(result["overrides"]))
    lines.append(f"issue 5's fall and sync targets met: {'yes' if result['targets_met'] else 'no'}")
    return "\n".join(lines)
