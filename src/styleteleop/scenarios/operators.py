"""`operators` (paper §7.4.5, Figure 16): squat and jump with operators of several heights.

Success for each run: no fall, and the character ends back in double stance (both feet on
the ground over its last half second). The squat is a real recording (the shared Kinect squat,
or any given file) rescaled to each height; the jump is DeepMimic's jump clip on the virtual
operator of each height.
"""

from __future__ import annotations

from pathlib import Path

from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.capture.summary import operator_stature
from styleteleop.capture.transforms import scaled_operator
from styleteleop.run_folder import read_json_lines
from styleteleop.scenarios.base import Check, Progress, ScenarioResult, run_one
from styleteleop.teleop import TeleopConfig

HEIGHTS_M = (1.55, 1.75, 1.95)
ENDS_IN_DOUBLE_STANCE_S = 0.5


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
) -> ScenarioResult:
    heights = (1.75,) if quick else HEIGHTS_M
    result = ScenarioResult(
        "operators",
        parameters={"heights_m": heights, "squat_file": str(squat_file) if squat_file else None},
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
                recording,
            )
        jump_s = 2.0 if quick else None
        jump = load_recording(
            "clip:jump", SourceOptions(operator_height_m=height, duration_s=jump_s)
        )
        runs[f"jump_{height:.2f}m"] = (TeleopConfig(source="clip:jump", duration_s=None), jump)
        for name, (config, recording) in runs.items():
            metrics = run_one(
                result, out_dir, name, config, recording, video=not quick, progress=progress
            )
            in_ds = not metrics["fell"] and ended_in_double_stance(out_dir / name)
            result.checks.append(
                Check(
                    f"{name.replace('_', ' ')}: no fall, ends in double stance",
                    "no fall; both feet down for the last 0.5 s",
                    ("falls at " + f"{metrics['fall_time_s']:.2f} s")
                    if metrics["fell"]
                    else ("ends in double stance" if in_ds else "does not end in double stance"),
                    in_ds,
                    "succeeds for every operator",
                )
            )
    return result
