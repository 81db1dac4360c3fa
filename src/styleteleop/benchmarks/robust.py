"""``styleteleop bench robust``: does the loop survive a bad sensor? (issue 7)

Sensor faults (`capture.faults`) injected into the walk (`clip:walk`) and the standing
operator (`clip:stand`), each run through the whole loop: fell?, when, and MPJPE. The fault
starts at ``FAULT_AT_S``, after the engage blend. Dropouts, untracked joints and the swap are
applied on top of the default sensor model; the jitter sweep starts from clean frames so the
named jitter is the only noise. Plus the bad-file fuzz pass (`benchmarks.fuzz`).
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from styleteleop.capture.faults import (
    add_position_jitter,
    drop_frames,
    swap_left_right,
    untrack_joints,
)
from styleteleop.capture.frame import Recording
from styleteleop.capture.joints import Joint
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.teleop import TeleopConfig, TeleopRun

FAULT_AT_S = 3.0
SOURCES = ("clip:walk", "clip:stand")
Fault = Callable[[Recording, np.random.Generator], Recording]


def _jitter(std_m: float) -> Fault:
    return lambda recording, rng: add_position_jitter(recording, std_m, rng)


# name -> (fault, whether it starts from the default sensor model (True) or clean frames)
FAULTS: dict[str, tuple[Fault, bool]] = {
    "none": (lambda recording, rng: recording, True),
    "dropout_0.25s": (lambda r, rng: drop_frames(r, FAULT_AT_S, 0.25), True),
    "dropout_0.5s": (lambda r, rng: drop_frames(r, FAULT_AT_S, 0.5), True),
    "dropout_1s": (lambda r, rng: drop_frames(r, FAULT_AT_S, 1.0), True),
    "nan_joints_1s": (
        lambda r, rng: untrack_joints(
            r, (Joint.KNEE_LEFT, Joint.ELBOW_RIGHT, Joint.WRIST_RIGHT), FAULT_AT_S, 1.0
        ),
        True,
    ),
    "jitter_10mm": (_jitter(0.010), False),
    "jitter_20mm": (_jitter(0.020), False),
    "jitter_30mm": (_jitter(0.030), False),
    "swap_one_frame": (lambda r, rng: swap_left_right(r, FAULT_AT_S), True),
    "out_of_view_2s": (lambda r, rng: drop_frames(r, FAULT_AT_S, 2.0), True),
}


def run_sensor_faults(
    duration_s: float = 10.0,
    seed: int = 0,
    sources: tuple[str, ...] = SOURCES,
    faults: tuple[str, ...] = tuple(FAULTS),
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """``{source: {fault: {"fell", "fall_time_s", "mpjpe_local_mm", "duration_s"}}}``."""
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="styleteleop-robust-") as scratch:
        for source in sources:
            base = {
                noisy: load_recording(
                    source,
                    SourceOptions(
                        duration_s=duration_s, noise="default" if noisy else "none", seed=seed
                    ),
                )
                for noisy in (True, False)
            }
            results[source] = {}
            for name in faults:
                fault, noisy = FAULTS[name]
                if progress is not None:
                    progress(f"{source}: {name}")
                recording = fault(base[noisy], np.random.default_rng(seed))
                config = TeleopConfig(source=source, duration_s=duration_s)
                metrics = TeleopRun(
                    config, Path(scratch) / f"{source.replace(':', '_')}-{name}", recording
                ).run()
                results[source][name] = {
                    "fell": metrics["fell"],
                    "fall_time_s": metrics["fall_time_s"],
                    "mpjpe_local_mm": metrics["mpjpe_local_mm"],
                    "duration_s": metrics["duration_s"],
                }
    return results


def run_robust_bench(
    duration_s: float = 10.0,
    seed: int = 0,
    fuzz_cases: int = 1000,
    fuzz_seeds_dir: Path | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Sensor faults and the fuzz pass; JSON keys ``sensor_faults.<source>.<fault>.*`` and
    ``fuzz.cases``, ``fuzz.crashes``."""
    from styleteleop.benchmarks.fuzz import run_fuzz

    result: dict[str, Any] = {
        "duration_s": duration_s,
        "fault_at_s": FAULT_AT_S,
        "sensor_faults": run_sensor_faults(duration_s, seed, progress=progress),
    }
    result.update(run_fuzz(cases=fuzz_cases, seed=seed, seeds_dir=fuzz_seeds_dir))
    return result


def format_robust_table(result: dict[str, Any]) -> str:
    """Sensor faults as one row per fault, a column pair per source; then the fuzz line."""
    faults = result["sensor_faults"]
    sources = list(faults)
    header = f"{'fault':<16}" + "".join(f"{source:>28}" for source in sources)
    lines = [
        f"sensor faults at {result['fault_at_s']:g} s, runs of {result['duration_s']:g} s: "
        "fall time (or 'stands') and local MPJPE",
        header,
    ]
    for name in next(iter(faults.values())):
        cells = []
        for source in sources:
            row = faults[source][name]
            fell = f"falls {row['fall_time_s']:.2f} s" if row["fell"] else "stands"
            mpjpe = row["mpjpe_local_mm"]
            shown = "-" if mpjpe is None or not np.isfinite(mpjpe) else f"{mpjpe:.0f} mm"
            cells.append(f"{fell + ', ' + shown:>28}")
        lines.append(f"{name:<16}" + "".join(cells))
    fuzz = result.get("fuzz")
    if fuzz is not None:
        lines.append(f"fuzz: {fuzz['cases']} cases, {fuzz['crashes']} crashes")
    return "\n".join(lines)
