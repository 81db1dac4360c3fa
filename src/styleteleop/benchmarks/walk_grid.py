"""``styleteleop bench walk-grid``: fall times of one source over operator heights x noise seeds.

Fall times move by 1-2 s with the noise seed (README, "Paper section 5 and the loop"), so a
change is judged over a grid: by default `clip:walk` for 5 s at the 1.55, 1.75 and 1.95 m
virtual operators x seeds 0, 1, 2. Each variant (a name and `--set` overrides,
`benchmarks.overrides`) runs the same cells; the cells are interleaved across variants
(height, seed, then variant) so that variants share the machine's load when run side by side
in ``jobs`` worker processes. Results in simulated time are deterministic; wall times are not.

Each run is `styleteleop run` with the source, the duration, ``--operator-height H`` and
``--seed N`` (so `clip:stand` is the standing operator for the run's duration, as `run` reads it).
The summary per variant: the mean fall time with a run that stood counted as the grid's
duration, the minimum (the same way), and how many runs stood.
"""

from __future__ import annotations

import multiprocessing
import re
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from styleteleop.benchmarks.falls import run_row
from styleteleop.benchmarks.overrides import NO_OVERRIDES, ConfigOverrides, parse_overrides
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.errors import InputError
from styleteleop.teleop import TeleopConfig, TeleopRun

DEFAULT_SOURCE = "clip:walk"
DEFAULT_DURATION_S = 5.0
DEFAULT_HEIGHTS_M = (1.55, 1.75, 1.95)
DEFAULT_SEEDS = (0, 1, 2)
BASE_VARIANT = "base"  # the name of the only variant when none is given
VARIANT_OPTION = "--variant"
VARIANT_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class Variant:
    """One configuration of the grid: its name and its overrides (on the default configs)."""

    name: str
    overrides: ConfigOverrides = NO_OVERRIDES


@dataclass(frozen=True)
class GridCell:
    """One run of the grid (picklable: sent to a worker process)."""

    variant: Variant
    source: str
    duration_s: float
    height_m: float
    seed: int
    run_dir: Path

    def config(self) -> TeleopConfig:
        """The run's config, as `styleteleop run SOURCE --duration --operator-height --seed`."""
        base = TeleopConfig(
            source=self.source,
            duration_s=self.duration_s,
            source_options=SourceOptions(operator_height_m=self.height_m, seed=self.seed),
            operator_height_m=self.height_m,
        )
        return self.variant.overrides.teleop(base)


def parse_variants(common: Sequence[str], variants: Sequence[str]) -> list[Variant]:
    """The variants of the grid: each ``NAME:SET,SET...`` of ``variants`` with the ``common``
    ``--set`` options first; without variants, one variant (`BASE_VARIANT`) of ``common``.

    Raises:
        InputError: a bad ``--set`` option, a variant without a name (or one that is not a
            folder name), a name given twice, or a bad option of a variant (named as
            ``--variant NAME``).
    """
    base = parse_overrides(common)  # a bad common option is named as --set
    if not variants:
        return [Variant(BASE_VARIANT, base)]
    parsed: list[Variant] = []
    for text in variants:
        name, _, sets = text.partition(":")
        name = name.strip()
        if not VARIANT_NAME.fullmatch(name):
            raise InputError(
                VARIANT_OPTION,
                text,
                "expected NAME:SECTION.FIELD=VALUE,..., NAME of letters, digits, '-', '_', '.' "
                "(it names the variant's folder under --runs-dir)",
            )
        if any(variant.name == name for variant in parsed):
            raise InputError(VARIANT_OPTION, text, f"variant {name!r} given twice")
        options = [item.strip() for item in sets.split(",") if item.strip()]
        overrides = parse_overrides([*common, *options], f"{VARIANT_OPTION} {name}")
        parsed.append(Variant(name, overrides))
    return parsed


def check_source(source: str, duration_s: float, heights_m: Sequence[float], seed: int) -> None:
    """Load the source once per height, here, so that bad input (an unknown clip, a height
    out of a clip's range, a bad file) is an InputError before any worker starts, not one
    per cell after the grid has begun."""
    for height in heights_m:
        load_recording(
            source, SourceOptions(operator_height_m=height, seed=seed, duration_s=duration_s)
        )


def grid_cells(
    variants: Sequence[Variant],
    source: str,
    duration_s: float,
    heights_m: Sequence[float],
    seeds: Sequence[int],
    runs_dir: Path,
) -> list[GridCell]:
    """Every (variant, height, seed), interleaved: height, then seed, then variant."""
    return [
        GridCell(
            variant,
            source,
            duration_s,
            height,
            seed,
            runs_dir / variant.name / f"h{height:g}_seed{seed}",
        )
        for height in heights_m
        for seed in seeds
        for variant in variants
    ]


def run_cell(cell: GridCell) -> dict[str, Any]:
    """Run one cell (in this process): fell?, fall time, simulated time, max sync delay,
    local MPJPE, the steps taken and the COM travel and its direction (`falls.run_row`), with its variant,
    height, seed and wall time."""
    start = time.perf_counter()
    row = run_row(TeleopRun(cell.config(), cell.run_dir).run())
    return {
        "variant": cell.variant.name,
        "height_m": cell.height_m,
        "seed": cell.seed,
        "fell": row["fell"],
        "fall_time_s": row["fall_time_s"],
        # What was simulated: up to the fall, or to the source's last frame (a 16 Hz clip
        # of 0.3 s ends at its frame at 0.25 s, as `styleteleop run` does).
        "simulated_s": row["duration_s"],
        "sync_delay_max_s": row["sync_delay_max_s"],
        "mpjpe_local_mm": row["mpjpe_local_mm"],
        "character_steps": row["character_steps"],
        "operator_steps": row["operator_steps"],
        "com_travel_ratio": row["com_travel_ratio"],
        "com_travel_direction_error_deg": row["com_travel_direction_error_deg"],
        "wall_s": time.perf_counter() - start,
    }


def summarise_fall_times(fall_times_s: Sequence[float | None], duration_s: float) -> dict:
    """Mean and min fall time [s], a run that stood (None) counted as ``duration_s``; how
    many stood of how many."""
    counted = np.array([duration_s if t is None else t for t in fall_times_s], dtype=float)
    return {
        "mean_fall_time_s": float(counted.mean()) if counted.size else None,
        "min_fall_time_s": float(counted.min()) if counted.size else None,
        "stood": sum(t is None for t in fall_times_s),
        "runs": len(fall_times_s),
    }


def run_walk_grid(
    variants: Sequence[Variant],
    source: str = DEFAULT_SOURCE,
    duration_s: float = DEFAULT_DURATION_S,
    heights_m: Sequence[float] = DEFAULT_HEIGHTS_M,
    seeds: Sequence[int] = DEFAULT_SEEDS,
    jobs: int = 1,
    runs_dir: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the grid; a JSON-ready dict (the schema: README, ``bench walk-grid``).

    ``jobs`` > 1 runs the cells in that many worker processes (multiprocessing, spawn).
    ``runs_dir`` keeps each run folder (VARIANT/hH_seedN) for `report` and `inspect-run`;
    None writes them to a temporary folder removed at the end.
    """
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    if not duration_s > 0:
        raise ValueError(f"duration_s must be positive, got {duration_s}")
    for name, values in (("heights_m", heights_m), ("seeds", seeds)):
        if not values or len(set(values)) != len(values):
            raise ValueError(f"{name} must be distinct and not empty, got {list(values)}")
    check_source(source, duration_s, heights_m, seeds[0])
    with tempfile.TemporaryDirectory(prefix="styleteleop-walk-grid-") as scratch:
        cells = grid_cells(
            variants, source, duration_s, heights_m, seeds, runs_dir or Path(scratch)
        )
        rows = _run_cells(cells, jobs, progress)
    result: dict[str, Any] = {
        "source": source,
        "duration_s": duration_s,
        "heights_m": list(heights_m),
        "seeds": list(seeds),
        "jobs": jobs,
        "variants": {},
    }
    for variant in variants:
        runs = [
            {key: value for key, value in row.items() if key != "variant"}
            for row in rows
            if row["variant"] == variant.name
        ]
        runs.sort(key=lambda run: (heights_m.index(run["height_m"]), seeds.index(run["seed"])))
        result["variants"][variant.name] = {
            "overrides": list(variant.overrides.options),
            "runs": runs,
            "summary": summarise_fall_times([run["fall_time_s"] for run in runs], duration_s),
        }
    return result


def _run_cells(
    cells: list[GridCell], jobs: int, progress: Callable[[str], None] | None
) -> list[dict[str, Any]]:
    def report(row: dict[str, Any]) -> None:
        if progress is not None:
            fall = row["fall_time_s"]
            outcome = "stood" if fall is None else f"fell at {fall:.2f} s"
            progress(
                f"{row['variant']} {row['height_m']:.2f} m seed {row['seed']}: {outcome} "
                f"({row['wall_s']:.0f} s wall)"
            )

    rows = []
    if jobs == 1:
        for cell in cells:
            rows.append(run_cell(cell))
            report(rows[-1])
        return rows
    # spawn: a fresh interpreter per worker (no forked PyBullet or matplotlib state).
    with multiprocessing.get_context("spawn").Pool(min(jobs, len(cells))) as pool:
        for row in pool.imap_unordered(run_cell, cells):
            rows.append(row)
            report(row)
    return rows


def format_walk_grid_table(result: dict[str, Any]) -> str:
    """The fall times per variant, height (rows) and seed (columns), then one summary line per
    variant."""
    seeds, duration_s = result["seeds"], result["duration_s"]
    heights = "/".join(f"{h:.2f}" for h in result["heights_m"])
    lines = [
        f"{result['source']}, {duration_s:g} s, operator heights {heights} m x noise seeds "
        f"{'/'.join(str(s) for s in seeds)}: fall time [s], - = stood",
        f"{'variant':<16} {'height':>7} " + " ".join(f"{'seed ' + str(s):>8}" for s in seeds),
    ]
    for name, variant in result["variants"].items():
        for height in result["heights_m"]:
            cells = []
            for seed in seeds:
                (run,) = [
                    r for r in variant["runs"] if r["height_m"] == height and r["seed"] == seed
                ]
                fall = run["fall_time_s"]
                cells.append(f"{'-' if fall is None else f'{fall:.2f}':>8}")
            lines.append(f"{name:<16} {height:>5.2f} m " + " ".join(cells))
    lines.append(f"summary (a run that stood counted as {duration_s:g} s):")
    for name, variant in result["variants"].items():
        summary = variant["summary"]
        overrides = " ".join(variant["overrides"]) or "defaults"
        steps = [(run.get("character_steps"), run.get("operator_steps")) for run in variant["runs"]]
        stepped = (
            f"  steps {sum(c for c, _ in steps)}/{sum(o for _, o in steps)}"
            if all(c is not None and o is not None for c, o in steps)
            else ""
        )
        lines.append(
            f"{name:<16} mean {summary['mean_fall_time_s']:5.2f} s  min "
            f"{summary['min_fall_time_s']:5.2f} s  stood {summary['stood']}/{summary['runs']}"
            f"{stepped}  ({overrides})"
        )
    return "\n".join(lines)
