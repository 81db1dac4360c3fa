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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from styleteleop.benchmarks.stand import bisect_largest_survived
from styleteleop.capture.faults import (
    add_position_jitter,
    drop_frames,
    swap_left_right,
    untrack_joints,
)
from styleteleop.capture.frame import Recording
from styleteleop.capture.joints import Joint
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.sim.pushes import NAMED_DIRECTIONS_IN_HEADING, BallHit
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


@dataclass(frozen=True)
class PushProtocol:
    """When the ball hits a source's operator and how long the character must then stand."""

    hit_time_s: float
    observe_s: float


PUSH_PROTOCOLS = {
    "clip:stand": PushProtocol(hit_time_s=3.0, observe_s=3.0),
    "clip:walk": PushProtocol(hit_time_s=1.0, observe_s=0.4),
}
PUSH_IMPULSE_RANGE_N_S = (0.0, 40.0)


def _run_with_balls(
    source: str, recording: Recording, duration_s: float, balls: tuple[BallHit, ...], out: Path
) -> dict[str, Any]:
    config = TeleopConfig(source=source, duration_s=duration_s, balls=balls)
    return TeleopRun(config, out, recording).run()


def max_survived_push_n_s(
    source: str,
    recording: Recording,
    protocol: PushProtocol,
    comes_from: str,
    iterations: int,
    scratch: Path,
) -> float:
    """The largest ball impulse [N s] from ``comes_from`` the loop survives on ``recording``
    (no fall until ``observe_s`` after the hit), by bisection in PUSH_IMPULSE_RANGE_N_S."""
    end_s = protocol.hit_time_s + protocol.observe_s

    def survives(impulse_n_s: float) -> bool:
        ball = BallHit.from_named(protocol.hit_time_s, comes_from, impulse_n_s)
        out = scratch / f"{source.replace(':', '_')}-{comes_from}-{impulse_n_s:.3f}"
        return not _run_with_balls(source, recording, end_s, (ball,), out)["fell"]

    return bisect_largest_survived(survives, *PUSH_IMPULSE_RANGE_N_S, iterations)


def run_pushes(
    seed: int = 0,
    iterations: int = 6,
    sources: tuple[str, ...] = tuple(PUSH_PROTOCOLS),
    directions: tuple[str, ...] = tuple(NAMED_DIRECTIONS_IN_HEADING),
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """``{source: {"hit_time_s", "observe_s", "baseline": {"fell", "fall_time_s"},
    "max_impulse_n_s": {direction: N s or None}}}``: None when the no-push baseline itself
    falls within the window (nothing to measure). The baseline runs twice the window, to
    show when the source falls by itself."""
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="styleteleop-pushes-") as scratch:
        for source in sources:
            protocol = PUSH_PROTOCOLS[source]
            end_s = protocol.hit_time_s + protocol.observe_s
            recording = load_recording(source, SourceOptions(duration_s=2.0 * end_s, seed=seed))
            baseline = _run_with_balls(
                source, recording, 2.0 * end_s, (), Path(scratch) / f"{source}-baseline"
            )
            measurable = not (baseline["fell"] and baseline["fall_time_s"] <= end_s)
            section: dict[str, Any] = {
                "hit_time_s": protocol.hit_time_s,
                "observe_s": protocol.observe_s,
                "baseline": {"fell": baseline["fell"], "fall_time_s": baseline["fall_time_s"]},
                "max_impulse_n_s": {},
            }
            for direction in directions:
                if progress is not None:
                    progress(f"pushes: {source}, ball from the {direction}")
                section["max_impulse_n_s"][direction] = (
                    max_survived_push_n_s(
                        source, recording, protocol, direction, iterations, Path(scratch)
                    )
                    if measurable
                    else None
                )
            results[source] = section
    return results


def run_robust_bench(
    duration_s: float = 10.0,
    seed: int = 0,
    fuzz_cases: int = 1000,
    fuzz_seeds_dir: Path | None = None,
    progress: Callable[[str], None] | None = None,
    push_iterations: int = 6,
) -> dict[str, Any]:
    """Sensor faults, pushes and the fuzz pass; JSON keys ``sensor_faults.<source>.<fault>.*``,
    ``pushes.<source>.*`` (`run_pushes`), ``fuzz.cases``, ``fuzz.crashes``."""
    from styleteleop.benchmarks.fuzz import run_fuzz

    result: dict[str, Any] = {
        "duration_s": duration_s,
        "fault_at_s": FAULT_AT_S,
        "sensor_faults": run_sensor_faults(duration_s, seed, progress=progress),
        "pushes": run_pushes(seed, push_iterations, progress=progress),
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
    pushes = result.get("pushes")
    if pushes is not None:
        lines.append(format_pushes_table(pushes))
    fuzz = result.get("fuzz")
    if fuzz is not None:
        lines.append(f"fuzz: {fuzz['cases']} cases, {fuzz['crashes']} crashes")
    return "\n".join(lines)


def format_pushes_table(pushes: dict[str, Any]) -> str:
    """One row per source: hit time, window, baseline, the largest impulse per direction."""
    directions = list(NAMED_DIRECTIONS_IN_HEADING)
    lines = [
        "pushes: largest 2 kg ball impulse at the chest survived [N s], ball from the ...",
        f"{'source':<12}{'hit':>7}{'window':>8}{'no-push baseline':>20}"
        + "".join(f"{d:>8}" for d in directions),
    ]
    for source, section in pushes.items():
        baseline = section["baseline"]
        fall = f"falls {baseline['fall_time_s']:.2f} s" if baseline["fell"] else "stands"
        cells = "".join(
            f"{'-' if section['max_impulse_n_s'].get(d) is None else format(section['max_impulse_n_s'][d], '.2f'):>8}"
            for d in directions
        )
        lines.append(
            f"{source:<12}{section['hit_time_s']:>6g}s{section['observe_s']:>7g}s{fall:>20}{cells}"
        )
    return "\n".join(lines)
