"""`styles` (paper §7.4.3, Figures 13-14): normal, sneaky and swagger walks.

The paper's operator walked three styles in front of the camera; here each style is a recorded
walk (BVH) driving the character. A file's style comes from its name (`style_of_file`): the
shared Bandai walks map "normal" -> normal, "not-confident" (timid, small careful steps) ->
sneaky and "proud" (a strut) -> swagger; any other file keeps its own name as its style.

Targets (issue 6):
- Figure 14's curves tell the styles apart. Criterion (this project's; the paper shows the
  curves only): for the Y component of N_r and the right ankle's vertical speed magnitude
  |v_z|, the character's per-tick values of every two styles have a separation (difference
  of means over the pooled within-style standard deviation, `metrics.style.separation`) of
  at least `MIN_SEPARATION`, Cohen's "large" effect size (0.8), chosen before measuring.
- As in Figure 14: N_r's Y component varies most in the swagger walk and least in the sneaky
  one, and so does the ankle's vertical speed (standard deviations, character).
- Style fidelity: every feature's correlation (operator vs character) >= `MIN_CORRELATION`.

Everything is computed over each run's driven ticks up to its end: the loop stops at the
first fall, so a run that falls is measured up to its fall (its toppling included).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from styleteleop.capture.source import load_recording
from styleteleop.errors import InputError
from styleteleop.metrics.style import separation
from styleteleop.metrics.style_fidelity import MAX_DELAY_S, StyleSeries, run_style_series
from styleteleop.report.plots import (
    character_link_names,
    draw_style_com_trajectories,
    draw_style_curves,
    draw_style_fidelity_table,
)
from styleteleop.report.run_data import RunData, read_run_folder
from styleteleop.report.run_report import figure_png
from styleteleop.scenarios.base import Check, Progress, ScenarioResult, run_one
from styleteleop.teleop import TeleopConfig

MIN_SEPARATION = 0.8
MIN_CORRELATION = 0.8
QUICK_DURATION_S = 2.5
PAPER_STYLES = ("sneaky", "normal", "swagger")  # in Figure 14's order of increasing variation
# Words in a file name -> the paper's style (checked in this order).
STYLE_WORDS = (
    ("sneaky", ("sneaky", "not-confident", "not_confident", "notconfident", "timid")),
    ("swagger", ("swagger", "proud", "strut")),
    ("normal", ("normal", "neutral")),
)
# The shared development walks (../shared/eval/dev/bvh), used when no --bvh is given.
DEFAULT_WALKS_DIR = Path("..") / "shared" / "eval" / "dev" / "bvh"
DEFAULT_WALKS = (
    "dataset-2_walk_normal_001.bvh",
    "dataset-1_walk_not-confident_002.bvh",
    "dataset-1_walk_proud_001.bvh",
)
# Figure 14's curves the styles must be told apart by: (series, how its samples are taken).
DISTINGUISHING_CURVES = (("N_r_y", "N_r Y component"), ("ankle_speed_r", "right ankle |v_z|"))


def style_of_file(path: Path) -> str:
    """The paper's style a walk's file name says (`STYLE_WORDS`), else the file's stem."""
    name = path.name.lower()
    for style, words in STYLE_WORDS:
        if any(word in name for word in words):
            return style
    return path.stem


def styles_of_files(paths: Sequence[Path]) -> dict[str, Path]:
    """``{style: file}``, in the order given; a style that repeats gets ``-2``, ``-3``..."""
    styles: dict[str, Path] = {}
    for path in paths:
        style = style_of_file(path)
        label, count = style, 1
        while label in styles:
            count += 1
            label = f"{style}-{count}"
        styles[label] = path
    return styles


def default_walks(walks_dir: Path = DEFAULT_WALKS_DIR) -> list[Path]:
    """The shared development walks, or InputError naming what to give instead."""
    paths = [walks_dir / name for name in DEFAULT_WALKS]
    missing = [path.name for path in paths if not path.is_file()]
    if missing:
        raise InputError(
            str(walks_dir),
            "",
            f"no walks given (--bvh FILE ...) and the shared walks are missing: {', '.join(missing)}",
        )
    return paths


def curve_samples(values: np.ndarray, name: str) -> np.ndarray:
    """The samples of a distinguishing curve: N_r's Y component as it is, an ankle's vertical
    speed as its magnitude (its sign only says up or down)."""
    return np.abs(values) if name.startswith("ankle_speed") else np.asarray(values)


def pairwise_separations(samples: dict[str, np.ndarray]) -> dict[tuple[str, str], float]:
    """`separation` of every two styles' samples, keyed (style_a, style_b) in the given order."""
    return {
        (a, b): separation(samples[a], samples[b]) for a, b in itertools.combinations(samples, 2)
    }


def ordered_as_paper(spreads: dict[str, float]) -> bool:
    """sneaky < normal < swagger, as Figure 14 shows its curves' variation."""
    values = [spreads[style] for style in PAPER_STYLES]
    return bool(all(np.isfinite(values)) and values[0] < values[1] < values[2])


def _format_pairs(separations: dict[tuple[str, str], float]) -> str:
    return ", ".join(f"{a}/{b} {d:.2f}" for (a, b), d in separations.items())


def _check_distinguishable(result: ScenarioResult, series: dict[str, StyleSeries]) -> None:
    for name, label in DISTINGUISHING_CURVES:
        character = pairwise_separations(
            {style: curve_samples(v.character[name], name) for style, v in series.items()}
        )
        operator = pairwise_separations(
            {style: curve_samples(v.operator[name], name) for style, v in series.items()}
        )
        worst = min(character.values(), default=float("nan"))
        result.checks.append(
            Check(
                f"the styles' {label} curves are distinguishable (character)",
                f"separation >= {MIN_SEPARATION} for every two styles",
                f"{_format_pairs(character)} (operator: {_format_pairs(operator)})",
                bool(len(character) > 0 and worst >= MIN_SEPARATION),
                "Figure 14: the styles' curves differ",
            )
        )


def _check_order(result: ScenarioResult, series: dict[str, StyleSeries]) -> None:
    if not set(PAPER_STYLES) <= set(series):
        result.notes.append("order check skipped: needs the sneaky, normal and swagger walks")
        return
    for name, label in DISTINGUISHING_CURVES:
        character = {s: float(np.nanstd(series[s].character[name])) for s in PAPER_STYLES}
        operator = {s: float(np.nanstd(series[s].operator[name])) for s in PAPER_STYLES}
        shown = ", ".join(f"{s} {character[s]:.3f}" for s in PAPER_STYLES)
        shown_operator = ", ".join(f"{s} {operator[s]:.3f}" for s in PAPER_STYLES)
        result.checks.append(
            Check(
                f"{label.replace('|v_z|', 'vertical speed')} varies least sneaking, most swaggering",
                "standard deviation: sneaky < normal < swagger (character)",
                f"{shown} (operator: {shown_operator})",
                ordered_as_paper(character),
                "swagger larger, sneaky lower (Figure 14)",
            )
        )


def _check_fidelity(result: ScenarioResult, fidelity: dict[str, dict[str, dict]]) -> None:
    for style, table in fidelity.items():
        below = {
            feature: values["correlation"]
            for feature, values in table.items()
            if not values["correlation"] >= MIN_CORRELATION  # NaN counts as below
        }
        worst = min(below, key=lambda f: np.nan_to_num(below[f], nan=-np.inf), default=None)
        # Shown, not checked: the target is the correlation as the character moves.
        delayed_below = [
            feature
            for feature, values in table.items()
            if not values.get("delayed_correlation", np.nan) >= MIN_CORRELATION
        ]
        result.checks.append(
            Check(
                f"{style}: style fidelity of every feature",
                f"correlation >= {MIN_CORRELATION} on each of {len(table)} features",
                "every feature"
                if not table or not below
                else f"{len(below)} of {len(table)} below; lowest {worst} {below[worst]:.2f} "
                f"(with the character delayed by up to {MAX_DELAY_S:.1f} s: "
                f"{len(delayed_below)} below: {', '.join(delayed_below) or 'none'})",
                bool(table) and not below,
                "styles mimicked (Figures 13-14)",
            )
        )


def run_styles(
    out_dir: Path,
    quick: bool = False,
    progress: Progress | None = None,
    bvh_files: Sequence[Path] | None = None,
) -> ScenarioResult:
    """The walks of every style into ``out_dir``, Figures 13 and 14, the fidelity table."""
    walks = styles_of_files(list(bvh_files) if bvh_files else default_walks())
    duration_s = QUICK_DURATION_S if quick else None
    result = ScenarioResult(
        "styles",
        parameters={
            "walks": {style: str(path) for style, path in walks.items()},
            "duration_s": duration_s,
            "min_separation": MIN_SEPARATION,
            "min_correlation": MIN_CORRELATION,
        },
    )
    runs: dict[str, RunData] = {}
    series: dict[str, StyleSeries] = {}
    # Every walk read before the first run: a bad file fails at once, not after the others ran.
    recordings = {style: load_recording(str(path)) for style, path in walks.items()}
    for style, path in walks.items():
        config = TeleopConfig(source=str(path), duration_s=duration_s)
        metrics = run_one(
            result, out_dir, style, config, recordings[style], video=not quick, progress=progress
        )
        runs[style] = read_run_folder(out_dir / style)
        series[style] = run_style_series(
            runs[style].ticks, character_link_names(), metrics["operator_to_character_scale"]
        )
        if metrics["fell"]:
            result.notes.append(
                f"{style}: the character falls at {metrics['fall_time_s']:.2f} s; its curves, "
                "separations and fidelity are over the run up to the fall, its toppling included"
            )
    fidelity = {style: result.runs[style].get("style_fidelity", {}) for style in walks}
    _check_distinguishable(result, series)
    _check_order(result, series)
    _check_fidelity(result, fidelity)
    notes: list[str] = []
    figures = (
        (
            "Figure 13: the character's COM with footsteps, per style",
            draw_style_com_trajectories(runs, notes),
        ),
        (
            "Figure 14: N_r's Y component, the right ankle's height and vertical speed",
            draw_style_curves(series, {style: run.fall_time_s for style, run in runs.items()}),
        ),
        (
            "Style fidelity: correlation / amplitude ratio (character / operator) per feature",
            draw_style_fidelity_table(fidelity, MIN_CORRELATION),
        ),
    )
    for caption, figure in figures:
        result.figures.append((caption, figure_png(figure)))
        plt.close(figure)
    result.notes.extend(notes)
    return result
