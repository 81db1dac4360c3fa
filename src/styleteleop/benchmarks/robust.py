"""``styleteleop bench robust``: does the loop survive a bad sensor? (issue 7)

Sensor faults (`capture.faults`) injected into the walk (`clip:walk`) and the standing
operator (`clip:stand`), each run through the whole loop: fell?, when, and MPJPE. The fault
starts at ``FAULT_AT_S``, after the engage blend. Dropouts, untracked joints and the swap are
applied on top of the default sensor model; the jitter sweep starts from clean frames so the
named jitter is the only noise. Plus the bad-file fuzz pass (`benchmarks.fuzz`).

Pushes: the largest ball impulse survived per direction (ball from the front, back, left,
right of the character's heading), through the whole loop, by bisection as `bench stand`
does for the bare controller: standing (`clip:stand`, hit at 3 s, no fall in the 3 s after)
and walking (`clip:walk`, hit at 0.8 s; the walk falls by itself at 1.6-2.4 s depending on
the noise, so its window ends 0.05 s before its no-push baseline falls: "survived" there means
"did not fall any sooner than without the ball"; the baseline is reported beside). Bisection assumes that survival is monotone in the impulse; each answer is
re-checked at 1/4, 1/2 and 3/4 of itself and ``monotone_below`` says whether all of those
survived too (on the walk they often do not: a push can delay its own fall or hasten it).
"""

from __future__ import annotations

import dataclasses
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
    base_config: TeleopConfig | None = None,
) -> dict[str, Any]:
    """``{source: {fault: {"fell", "fall_time_s", "mpjpe_local_mm", "duration_s"}}}``;
    ``base_config`` the runs' configuration (its source and duration set here)."""
    base_config = base_config or TeleopConfig()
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
                config = dataclasses.replace(base_config, source=source, duration_s=duration_s)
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
    """When the ball hits a source's operator and how long the character must then stay up.

    Attributes:
        hit_time_s: the ball's nominal hit time [s].
        observe_s: the character must not fall in this long after the hit [s].
        until_baseline_fall: for a source that falls by itself (the walk): the window ends a
            margin before the no-push run falls, so "survived" means "the push did not make it
            fall any sooner than it does anyway".
    """

    hit_time_s: float
    observe_s: float
    until_baseline_fall: bool = False


PUSH_PROTOCOLS = {
    "clip:stand": PushProtocol(hit_time_s=3.0, observe_s=3.0),
    "clip:walk": PushProtocol(hit_time_s=0.8, observe_s=3.0, until_baseline_fall=True),
}
PUSH_IMPULSE_RANGE_N_S = (0.0, 40.0)
MONOTONY_PROBES = (0.25, 0.5, 0.75)  # fractions of the bisected impulse re-checked
# A pushed run may fall in the same tick as its baseline for other reasons than the push.
BASELINE_FALL_MARGIN_S = 0.05
MIN_WINDOW_S = 0.3  # a shorter window cannot see a push's fall (falling takes ~0.5-1 s)


def _run_with_balls(
    source: str,
    recording: Recording,
    duration_s: float,
    balls: tuple[BallHit, ...],
    out: Path,
    base_config: TeleopConfig,
) -> dict[str, Any]:
    config = dataclasses.replace(base_config, source=source, duration_s=duration_s, balls=balls)
    return TeleopRun(config, out, recording).run()


def push_window_end_s(protocol: PushProtocol, baseline_fall_time_s: float | None) -> float | None:
    """The time [s] the pushed character must stay up until; None when there is no window
    of MIN_WINDOW_S after the hit before the no-push baseline falls."""
    end_s = protocol.hit_time_s + protocol.observe_s
    if baseline_fall_time_s is not None:
        if not protocol.until_baseline_fall and baseline_fall_time_s <= end_s:
            return None
        end_s = min(end_s, baseline_fall_time_s - BASELINE_FALL_MARGIN_S)
    return end_s if end_s - protocol.hit_time_s >= MIN_WINDOW_S else None


def max_survived_push_n_s(
    source: str,
    recording: Recording,
    hit_time_s: float,
    window_end_s: float,
    comes_from: str,
    iterations: int,
    scratch: Path,
    base_config: TeleopConfig,
) -> tuple[float, bool]:
    """The largest ball impulse [N s] from ``comes_from`` the loop survives on ``recording``
    (no fall until ``window_end_s``), by bisection in PUSH_IMPULSE_RANGE_N_S; and whether
    the impulses at MONOTONY_PROBES of it are survived too (bisection's assumption; probes
    too slow to be thrown before the run starts are skipped). ``base_config``: the runs'
    configuration (`run_pushes`)."""

    def ball(impulse_n_s: float) -> BallHit:
        return BallHit.from_named(hit_time_s, comes_from, impulse_n_s)

    def survives(impulse_n_s: float) -> bool:
        out = scratch / f"{source.replace(':', '_')}-{comes_from}-{impulse_n_s:.3f}"
        run = _run_with_balls(
            source, recording, window_end_s, (ball(impulse_n_s),), out, base_config
        )
        return not run["fell"]

    largest = bisect_largest_survived(survives, *PUSH_IMPULSE_RANGE_N_S, iterations)
    probes = [fraction * largest for fraction in MONOTONY_PROBES]
    return largest, all(survives(p) for p in probes if p > 0 and _throwable(ball, p))


def _throwable(ball: Callable[[float], BallHit], impulse_n_s: float) -> bool:
    try:
        ball(impulse_n_s)
    except ValueError:  # launched before the run starts
        return False
    return True


def run_pushes(
    seed: int = 0,
    iterations: int = 6,
    sources: tuple[str, ...] = tuple(PUSH_PROTOCOLS),
    directions: tuple[str, ...] = tuple(NAMED_DIRECTIONS_IN_HEADING),
    progress: Callable[[str], None] | None = None,
    base_config: TeleopConfig | None = None,
) -> dict[str, Any]:
    """``{source: {"hit_time_s", "window_end_s", "baseline": {"fell", "fall_time_s"},
    "max_impulse_n_s": {direction: N s or None},
    "monotone_below": {direction: bool or None}}}``: None when there is no window to
    measure in (`push_window_end_s`). The baseline (no ball) runs the whole protocol.
    ``base_config``: the runs' configuration (source, duration and balls set here)."""
    base_config = base_config or TeleopConfig()
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="styleteleop-pushes-") as scratch:
        for source in sources:
            protocol = PUSH_PROTOCOLS[source]
            end_s = protocol.hit_time_s + protocol.observe_s
            recording = load_recording(source, SourceOptions(duration_s=end_s, seed=seed))
            baseline = _run_with_balls(
                source, recording, end_s, (), Path(scratch) / f"{source}-baseline", base_config
            )
            window_end_s = push_window_end_s(protocol, baseline["fall_time_s"])
            section: dict[str, Any] = {
                "hit_time_s": protocol.hit_time_s,
                "window_end_s": window_end_s,
                "baseline": {"fell": baseline["fell"], "fall_time_s": baseline["fall_time_s"]},
                "max_impulse_n_s": {},
                "monotone_below": {},
            }
            for direction in directions:
                if progress is not None:
                    progress(f"pushes: {source}, ball from the {direction}")
                largest, monotone = (
                    (None, None)
                    if window_end_s is None
                    else max_survived_push_n_s(
                        source,
                        recording,
                        protocol.hit_time_s,
                        window_end_s,
                        direction,
                        iterations,
                        Path(scratch),
                        base_config,
                    )
                )
                section["max_impulse_n_s"][direction] = largest
                section["monotone_below"][direction] = monotone
            results[source] = section
    return results


def run_robust_bench(
    duration_s: float = 10.0,
    seed: int = 0,
    fuzz_cases: int = 1000,
    fuzz_seeds_dir: Path | None = None,
    progress: Callable[[str], None] | None = None,
    push_iterations: int = 6,
    base_config: TeleopConfig | None = None,
) -> dict[str, Any]:
    """Sensor faults, pushes and the fuzz pass; JSON keys ``sensor_faults.<source>.<fault>.*``,
    ``pushes.<source>.*`` (`run_pushes`), ``fuzz.cases``, ``fuzz.crashes``; ``base_config``
    the runs' configuration (the command's ``--set`` options)."""
    from styleteleop.benchmarks.fuzz import run_fuzz

    result: dict[str, Any] = {
        "duration_s": duration_s,
        "fault_at_s": FAULT_AT_S,
        "sensor_faults": run_sensor_faults(
            duration_s, seed, progress=progress, base_config=base_config
        ),
        "pushes": run_pushes(seed, push_iterations, progress=progress, base_config=base_config),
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
    """One row per source: hit time, window, baseline, the largest impulse per direction
    (``*``: a smaller probed impulse was not survived, so survival is not monotone there)."""
    directions = list(NAMED_DIRECTIONS_IN_HEADING)
    lines = [
        "pushes: largest 2 kg ball impulse at the chest survived [N s], by where the ball "
        "comes from (* not monotone: a smaller one fell)",
        f"{'source':<12}{'hit':>7}{'window':>8}{'no-push baseline':>20}"
        + "".join(f"{d:>9}" for d in directions),
    ]
    for source, section in pushes.items():
        baseline = section["baseline"]
        fall = f"falls {baseline['fall_time_s']:.2f} s" if baseline["fell"] else "stands"
        end_s = section["window_end_s"]
        window = "-" if end_s is None else f"{end_s - section['hit_time_s']:.2f}s"
        cells = []
        for direction in directions:
            largest = section["max_impulse_n_s"].get(direction)
            monotone = section["monotone_below"].get(direction)
            shown = "-" if largest is None else f"{largest:.2f}" + ("" if monotone else "*")
            cells.append(f"{shown:>9}")
        lines.append(
            f"{source:<12}{section['hit_time_s']:>6g}s{window:>8}{fall:>20}" + "".join(cells)
        )
    return "\n".join(lines)
