"""`sync` (paper §7.4.1, Figure 11): the same walk with and without the compensation
(`ControllerConfig.use_compensation`: section 6.3's torques under the paper's law; under the
default method the walker keeping the operator's rhythm, README "The operator's rhythm").

The paper: with compensation the largest stance-transition delay is under 0.172 s; without,
up to 0.798 s and the character falls within 3 steps.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.errors import InputError
from styleteleop.metrics.sync import whole_stance_durations_s
from styleteleop.report.plots import draw_stance_timelines
from styleteleop.report.run_data import read_run_folder
from styleteleop.report.run_report import figure_png
from styleteleop.scenarios.base import (
    Check,
    Progress,
    ScenarioResult,
    format_seconds,
    run_config,
    run_one,
)
from styleteleop.teleop import TeleopConfig

DEFAULT_WALK = "clip:walk"
PAPER_MAX_DELAY_WITH_S = 0.172
PAPER_MAX_DELAY_WITHOUT_S = 0.798
# "Clearly worse": a max delay at least this many times the compensated run's. At the walk's
# 0.1 s a tick or two (7.5 ms each) is no clear difference, and the noise seed alone moves the
# compensated walk's max delay by 0.03 s (clip:walk, seeds 0-2; session 19).
CLEARLY_WORSE_DELAY_RATIO = 1.25


def run_sync(
    out_dir: Path,
    quick: bool = False,
    progress: Progress | None = None,
    seed: int = 0,
    bvh_files: Sequence[Path] | None = None,
) -> ScenarioResult:
    """The walk with and without compensation: `DEFAULT_WALK` for 20 s (4 s quick), its
    virtual sensor's noise seeded ``seed``, or the one recorded walk in ``bvh_files`` over its
    whole length (at most 4 s quick)."""
    if bvh_files is not None and len(bvh_files) != 1:
        raise InputError("--bvh", "", f"the sync scenario takes one walk, got {len(bvh_files)}")
    source = DEFAULT_WALK if bvh_files is None else str(bvh_files[0])
    duration_s = 4.0 if quick else (20.0 if bvh_files is None else None)
    # A recorded walk is read once, for both runs: a bad file fails before any run.
    recording = None if bvh_files is None else load_recording(source)
    result = ScenarioResult(
        "sync", parameters={"source": source, "duration_s": duration_s, "seed": seed}
    )
    base = TeleopConfig(
        source=source, duration_s=duration_s, source_options=SourceOptions(seed=seed)
    )
    runs = {
        "with_compensation": base,
        "without_compensation": dataclasses.replace(
            base, controller=dataclasses.replace(base.controller, use_compensation=False)
        ),
    }
    for name, config in runs.items():
        run_one(result, out_dir, name, config, recording, video=not quick, progress=progress)
        notes: list[str] = []
        run_data = read_run_folder(out_dir / name)
        figure = draw_stance_timelines(run_data, notes)
        figure.suptitle(f"stance timelines, {name.replace('_', ' ')}")
        result.figures.append((f"Figure 11 style: {name.replace('_', ' ')}", figure_png(figure)))
        plt.close(figure)
        result.notes.extend(f"{name}: {note}" for note in notes)
    # The operator's rhythm, from the last run's folder (both runs see the same operator).
    motion = run_config(base).motion
    result.notes.append(
        operator_rhythm_note(
            whole_stance_durations_s(*run_data.labels("operator_stance")),
            (motion.walker_legs.single_stance_s, motion.walker_legs.double_stance_s)
            if motion.leg_targets == "walker"
            else None,
        )
    )
    with_, without = result.runs["with_compensation"], result.runs["without_compensation"]
    delay_with, delay_without = with_.get("sync_delay_max_s"), without.get("sync_delay_max_s")
    result.checks.append(
        Check(
            "the walk with compensation does not fall",
            "no fall" + (" over the walk" if duration_s is None else f" in {duration_s:g} s"),
            "no fall" if not with_["fell"] else f"falls at {with_['fall_time_s']:.2f} s",
            not with_["fell"],
            "no fall",
        )
    )
    result.checks.append(
        Check(
            "max sync delay with compensation",
            f"<= {PAPER_MAX_DELAY_WITH_S} s",
            format_seconds(delay_with),
            delay_with is not None and not with_["fell"] and delay_with <= PAPER_MAX_DELAY_WITH_S,
            f"< {PAPER_MAX_DELAY_WITH_S} s",
        )
    )
    result.checks.append(
        Check(
            "without compensation it is clearly worse",
            f"max delay >= {CLEARLY_WORSE_DELAY_RATIO:g} x the compensated run's, or a fall it "
            "avoids",
            f"{format_seconds(delay_without)}"
            + (f", falls at {without['fall_time_s']:.2f} s" if without["fell"] else ", no fall"),
            clearly_worse_without(delay_with, with_["fell"], delay_without, without["fell"]),
            f"{PAPER_MAX_DELAY_WITHOUT_S} s, falls within 3 steps",
        )
    )
    return result


def operator_rhythm_note(
    durations_s: dict[str, list[float]], walker_timing_s: tuple[float, float] | None
) -> str:
    """The operator's rhythm (the mean and spread of its whole single and double stances) next
    to the walker's own timing (single, double stance [s]; None: no walker). Compensation
    keeps the operator's rhythm: on a walk whose rhythm is the walker's own it has nothing to
    mend (README, "The operator's rhythm")."""
    single = durations_s.get("LS", []) + durations_s.get("RS", [])
    double = durations_s.get("DS", [])

    def spread(values: list[float]) -> str:
        if not values:
            return "none whole"
        return f"{np.mean(values):.3f} s (sd {np.std(values):.3f} s, {len(values)} of them)"

    note = f"the operator's single stances {spread(single)}, double stances {spread(double)}"
    if walker_timing_s is not None:
        note += (
            f"; the walker's own timing (without compensation) {walker_timing_s[0]:.2f} / "
            f"{walker_timing_s[1]:.2f} s"
        )
    return note


def clearly_worse_without(
    delay_with_s: float | None,
    fell_with: bool,
    delay_without_s: float | None,
    fell_without: bool,
) -> bool:
    """Whether the walk without compensation is clearly worse than with it: the compensated
    walk stays up and the other falls, or its max sync delay [s] is at least
    `CLEARLY_WORSE_DELAY_RATIO` times the compensated one's."""
    if fell_with or delay_with_s is None:
        return False
    if fell_without:
        return True
    return delay_without_s is not None and (
        delay_without_s >= CLEARLY_WORSE_DELAY_RATIO * delay_with_s
    )
