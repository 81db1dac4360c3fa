"""`operators` (paper §7.4.5, Figure 16): squat and jump with operators of several heights.

Success for each run: no fall, and the character ends back in double stance (both feet on
the ground over its last half second). The squat is a real recording (the shared Kinect squat,
or any given file) rescaled to each height; the jump is DeepMimic's jump clip on the virtual
operator of each height. Each motion is followed by the operator standing still in its last
pose for `SETTLE_S` (`capture.transforms.held_at_end`): "ends back in double stance" is read
once the movement is over. The shared squat ends while the subject is still rising (the COM
at 0.6 m/s): without the hold the check judged the rise's last half second, when the feet
flicker (session 4: 0 of 3), not where the character ends up.
"""

from __future__ import annotations

from pathlib import Path

from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.capture.summary import operator_stature
from styleteleop.capture.transforms import held_at_end, scaled_operator
from styleteleop.run_folder import read_json_lines
from styleteleop.scenarios.base import Check, Progress, ScenarioResult, run_one
from styleteleop.teleop import TeleopConfig

HEIGHTS_M = (1.55, 1.75, 1.95)
ENDS_IN_DOUBLE_STANCE_S = 0.5
# How long the operator stands still after the motion [s]: long enough for a character that
# is still tipping at the motion's end to fall within the run (measured, session 5: the
# 1.55 m squat's character, drifting backward after the rise, falls 1.48 s after the end).
SETTLE_S = 2.0


def ended_in_double_stance(run_dir: Path, last_s: float = ENDS_IN_DOUBLE_STANCE_S) -> bool:
    ticks = read_json_lines(run_dir / "trajectory.jsonl")
    if not ticks:
        return False
    end_s = ticks[-1]["time_s"]
    return all(tick["contact"] == "DS" for tick in ticks if tick["time_s"] >= end_s - last_s)


def run_operators(
    out_dir: Path,
    quick: bool = False,
    progress: Progress | None = None,
    squat_file: Path | None = None,
    heights_m: tuple[float, ...] | None = None,
    seed: int = 0,
) -> ScenarioResult:
    """The runs and checks; ``heights_m`` replaces `HEIGHTS_M` (``--quick``: 1.75 m); the
    jump clip's virtual sensor noise seeded ``seed`` (a squat file is played as recorded)."""
    heights = heights_m if heights_m is not None else ((1.75,) if quick else HEIGHTS_M)
    result = ScenarioResult(
        "operators",
        parameters={
            "heights_m": heights,
            "squat_file": str(squat_file) if squat_file else None,
            "settle_s": SETTLE_S,
            "seed": seed,
        },
    )
    squat = None
    if squat_file is not None:
        squat = load_recording(str(squat_file))
    else:
        result.notes.append("squat skipped: no squat recording given (--squat FILE)")
    for height in heights:
        runs = {}
        if squat is not None:
            recording = scaled_operator(squat, height, operator_stature(squat)[0])
            runs[f"squat_{height:.2f}m"] = (
                TeleopConfig(source=str(squat_file), duration_s=None),
                held_at_end(recording, SETTLE_S),
            )
        jump_s = 2.0 if quick else None
        jump = load_recording(
            "clip:jump", SourceOptions(operator_height_m=height, duration_s=jump_s, seed=seed)
        )
        runs[f"jump_{height:.2f}m"] = (
            TeleopConfig(source="clip:jump", duration_s=None),
            held_at_end(jump, SETTLE_S),
        )
        for name, (config, recording) in runs.items():
            metrics = run_one(
                result, out_dir, name, config, recording, video=not quick, progress=progress
            )
            in_ds = not metrics["fell"] and ended_in_double_stance(out_dir / name)
            result.checks.append(
                Check(
                    f"{name.replace('_', ' ')}: no fall, ends in double stance",
                    f"no fall; both feet down for the last 0.5 s of a {SETTLE_S:g} s stand "
                    "after the motion",
                    ("falls at " + f"{metrics['fall_time_s']:.2f} s")
                    if metrics["fell"]
                    else ("ends in double stance" if in_ds else "does not end in double stance"),
                    in_ds,
                    "succeeds for every operator",
                )
            )
    return result
