"""`kick-ball` (paper §7.4.4, Figure 15): walk to a ball placed ahead and kick it, per style.

The paper's operator walked to a football in each of the three walking styles and kicked it.
Here each operator is a recorded walk (the styled BVH walks, style from the file name as in
`scenarios.styles`, or ``clip:walk``) cut to its first `WALK_S` seconds (a few steps), then
DeepMimic's ``clip:kick``, chained into one recording (`scenarios.recording_chain.chain_recordings`:
the kick placed where the walk ends, heading aligned, a `BLEND_S` blend), then the operator
standing still for `STILL_AFTER_S` so the ball can be watched. The kick clip is read at the
walk's stature and frame rate. Which leg kicks and when is read from the clip (`kick_of`).

Where the ball goes (the spec's "had the character tracked the operator"): the chained
recording is played through the processing stage exactly as a run does (`process_recording`)
and mapped into the character's world as the motion stage maps it (its alignment of the
operator's start to the character's start, displacements scaled by H_C / H_H): that is the
kicking toe's path the character is asked to follow. The strike is where that toe, rising
towards its peak speed, crosses the ball's centre height (`strike_on_path`); the ball is put on
the ground one radius beyond that point along the toe's horizontal motion
(`ball_centre_for_strike`), so the toe meets the back of the ball at its equator.

The ball is pybullet_data's soccer ball at 0.11 m and 0.43 kg, with its URDF's rolling and
spinning friction (0.03): rolling from 2 m/s it stops after 1.1 m, from 3 m/s after 2.1 m
(measured, PyBullet 3.2.7), so the 1 m target asks for a kick that sends it off at ~2 m/s.

Targets (issue 6): the ball moves at least `MIN_BALL_TRAVEL_M` horizontally by the run's end,
for every style; and (Figure 15b's "reaches the feasible kicking area") the character is still
standing at the predicted strike. A run stops at its first fall, so a fall before the strike
leaves the ball where it was placed, and the checks say so.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from styleteleop.capture.frame import Recording
from styleteleop.capture.joints import Joint
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.capture.summary import operator_stature
from styleteleop.metrics.locomotion import horizontal_travel_m
from styleteleop.report.plots import (
    KickTrack,
    character_link_names,
    draw_ball_distance,
    draw_kick_paths,
)
from styleteleop.report.run_data import read_run_folder
from styleteleop.report.run_report import figure_png
from styleteleop.scenarios.base import Check, Progress, ScenarioResult, run_one
from styleteleop.scenarios.recording_chain import chain_recordings, hold_last_frame
from styleteleop.scenarios.styles import DEFAULT_WALKS, DEFAULT_WALKS_DIR, styles_of_files
from styleteleop.sim.world import SOCCER_BALL_MASS_KG, SOCCER_BALL_RADIUS_M
from styleteleop.teleop import TeleopConfig

KICK_CLIP = "clip:kick"
FALLBACK_WALK = "clip:walk"  # when no walks are given and the shared ones are absent
WALK_S = 2.0  # about four steps: the character falls within ~2-3.4 s of a walk today
QUICK_WALK_S = 1.0
BLEND_S = 0.3
STILL_AFTER_S = 1.0
QUICK_STILL_AFTER_S = 0.3
MIN_BALL_TRAVEL_M = 1.0
PEAK_SEARCH_S = 0.2  # the processed toe's speed peak is looked for this close to the clip's
FOOT_JOINTS = {"left": Joint.FOOT_LEFT, "right": Joint.FOOT_RIGHT}
CHARACTER_FEET = {"left": "left_ankle", "right": "right_ankle"}


@dataclass(frozen=True)
class Kick:
    """The kick a recording performs: the kicking side (``left``/``right``), the time of its
    toe's peak horizontal speed [s from the first frame] and that speed [m/s]."""

    side: str
    peak_time_s: float
    peak_speed_m_per_s: float


@dataclass(frozen=True)
class Strike:
    """Where the kicking toe meets the ball, in the character's world: time [s of the run],
    toe point [m], the toe's horizontal direction of motion (unit, world XY)."""

    time_s: float
    toe_in_world_m: np.ndarray
    direction_in_world_xy: np.ndarray


def horizontal_speeds_m_per_s(times_s: np.ndarray, positions_m: np.ndarray) -> np.ndarray:
    """|d(x, y)/dt| of (n, 3) positions [m] at (n,) times [s] (central differences)."""
    velocity = np.gradient(np.asarray(positions_m, dtype=float)[:, :2], times_s, axis=0)
    return np.linalg.norm(velocity, axis=1)


def kick_of(recording: Recording) -> Kick:
    """The foot (Azure Kinect FOOT joint, the toes) whose horizontal speed peaks highest kicks;
    the peak's time and speed. NaN samples (untracked) are ignored."""
    times = recording.timestamps_s
    positions = recording.positions_m()
    best: Kick | None = None
    for side, joint in FOOT_JOINTS.items():
        speeds = np.nan_to_num(horizontal_speeds_m_per_s(times, positions[:, joint]), nan=0.0)
        peak = int(np.argmax(speeds))
        if best is None or speeds[peak] > best.peak_speed_m_per_s:
            best = Kick(side, float(times[peak] - times[0]), float(speeds[peak]))
    return best


def strike_on_path(
    times_s: np.ndarray, toe_in_world_m: np.ndarray, peak_index: int, ball_radius_m: float
) -> Strike:
    """The last crossing, before ``peak_index``, of the toe's height up through the ball's
    centre height (``ball_radius_m``), linearly interpolated between the two samples around
    it; the direction is the toe's horizontal velocity there.

    Raises:
        ValueError: the toe is never at or below that height before the peak.
    """
    heights = toe_in_world_m[: peak_index + 1, 2]
    below = np.flatnonzero(heights <= ball_radius_m)
    if below.size == 0 or below[-1] >= peak_index:
        raise ValueError(
            f"the kicking toe is never below {ball_radius_m:.3f} m before its peak speed, "
            "or still is at it: no strike point on its path"
        )
    k = int(below[-1])
    fraction = (ball_radius_m - heights[k]) / (heights[k + 1] - heights[k])
    point = toe_in_world_m[k] + fraction * (toe_in_world_m[k + 1] - toe_in_world_m[k])
    time_s = float(times_s[k] + fraction * (times_s[k + 1] - times_s[k]))
    motion = toe_in_world_m[k + 1, :2] - toe_in_world_m[k, :2]
    if not np.linalg.norm(motion) > 0:
        raise ValueError("the kicking toe does not move horizontally at the strike")
    return Strike(time_s, point, motion / np.linalg.norm(motion))


def ball_centre_for_strike(strike: Strike, ball_radius_m: float) -> np.ndarray:
    """The resting ball's centre [m, world] whose back, at its equator, is the strike point:
    one radius ahead of the toe along its motion, on the ground (z = radius)."""
    xy = strike.toe_in_world_m[:2] + ball_radius_m * strike.direction_in_world_xy
    return np.array([xy[0], xy[1], ball_radius_m])


def kick_recording(
    walk: str, walk_s: float, still_after_s: float, seed: int = 0
) -> tuple[Recording, Kick]:
    """The operator: ``walk`` (a file or ``clip:walk``) for ``walk_s``, then the kick clip at
    the walk's stature and frame rate, then standing still; and the clip's kick. ``seed``: a
    clip's sensor noise."""
    is_clip = walk.startswith("clip:")
    walking = load_recording(walk, SourceOptions(duration_s=walk_s, seed=seed))
    # Mocap walks are noiseless: the kick that follows them is too; a clip walk's is not.
    kick = load_recording(
        KICK_CLIP,
        SourceOptions(
            operator_height_m=operator_stature(walking)[0],
            capture_rate_hz=walking.rate_hz,
            noise="default" if is_clip else "none",
            seed=seed,
        ),
    )
    chained = chain_recordings(walking, kick, BLEND_S)
    return hold_last_frame(chained, still_after_s), kick_of(kick)


def predicted_joint_path(recording: Recording, joint: Joint) -> tuple[np.ndarray, np.ndarray]:
    """An operator joint as the character is asked to follow it: (times [s of the run], (n, 3)
    positions [m, character world]) -- the recording through the processing stage as a run
    plays it, mapped as the motion stage maps it (`MotionStage.to_character_world`), then
    scaled by H_C / H_H: horizontally from the character's start, vertically from the floor."""
    from styleteleop.motion.stage import MotionStage
    from styleteleop.processing.stage import process_recording
    from styleteleop.sim.character import Character
    from styleteleop.sim.world import World
    from styleteleop.teleop import operator_leg_length_m

    with World() as world:
        character = Character(world)
        model, rest = character.model, character.read_state()
    processed = process_recording(recording, model)
    samples = processed.samples
    stage = MotionStage(
        model,
        rest,
        operator_stature(recording)[0],
        operator_leg_length_m(processed.body),
        1.0 / processed.control_rate_hz,
    )
    stage.update(samples[0], rest)  # aligns the operator's start to the character's
    points = stage.to_character_world(
        np.stack([s.joint_positions_in_world_m[joint] for s in samples])
    )
    start_xy = np.asarray(rest.com_position_in_world_m[:2])
    scaled = np.column_stack(
        [start_xy + stage.scale * (points[:, :2] - start_xy), stage.scale * points[:, 2]]
    )
    times = np.array([s.time_s for s in samples]) - recording.frames[0].timestamp_s
    return times, scaled


def predicted_strike(recording: Recording, kick: Kick) -> tuple[Strike, np.ndarray, np.ndarray]:
    """The strike on the predicted toe path near the clip's peak (`PEAK_SEARCH_S`), with the
    path (times [s], positions [m])."""
    times, toes = predicted_joint_path(recording, FOOT_JOINTS[kick.side])
    clip_peak_s = recording.metadata["chain"]["second_start_s"] + kick.peak_time_s
    window = np.flatnonzero(np.abs(times - clip_peak_s) <= PEAK_SEARCH_S)
    if window.size == 0:
        raise ValueError(f"the recording ends before the kick's peak at {clip_peak_s:.2f} s")
    speeds = horizontal_speeds_m_per_s(times, toes)
    peak = int(window[np.argmax(speeds[window])])
    return strike_on_path(times, toes, peak, SOCCER_BALL_RADIUS_M), times, toes


def walk_specs(bvh_files: Sequence[Path] | None) -> dict[str, str]:
    """``{style: source}``: the given walks, else the shared ones, else ``clip:walk``."""
    if bvh_files:
        return {style: str(path) for style, path in styles_of_files(list(bvh_files)).items()}
    shared = [DEFAULT_WALKS_DIR / name for name in DEFAULT_WALKS]
    if all(path.is_file() for path in shared):
        return {style: str(path) for style, path in styles_of_files(shared).items()}
    return {"clip-walk": FALLBACK_WALK}


def _track(run_dir: Path, strike: Strike, side: str, toes: np.ndarray) -> KickTrack:
    run = read_run_folder(run_dir)
    com = run.series("com_position_m", shape=(3,))
    ball = run.series("ball_position_m", shape=(3,))
    links = run.series("link_positions_m", shape=(len(character_link_names()), 3))
    foot = character_link_names().index(CHARACTER_FEET[side])
    return KickTrack(
        kicking_side=side,
        times_s=ball.times_s,
        com_in_world_m=com.values,
        kicking_foot_in_world_m=links.values[:, foot],
        ball_in_world_m=ball.values,
        predicted_toe_in_world_m=toes,
        strike_time_s=strike.time_s,
        strike_in_world_m=strike.toe_in_world_m,
        fall_time_s=run.fall_time_s,
    )


def _checks(result: ScenarioResult, style: str, track: KickTrack) -> None:
    travel = float(horizontal_travel_m(track.ball_in_world_m)[-1])
    centre_distance = np.linalg.norm(track.kicking_foot_in_world_m - track.ball_in_world_m, axis=1)
    fall = track.fall_time_s
    standing = fall is None or fall > track.strike_time_s
    if standing:
        reached = f"standing at {track.strike_time_s:.2f} s"
    else:
        gap = np.linalg.norm(track.com_in_world_m[-1, :2] - track.ball_in_world_m[0, :2])
        reached = f"falls at {fall:.2f} s, its COM {gap:.2f} m from the ball"
    result.checks.append(
        Check(
            f"{style}: the character reaches the ball standing",
            f"no fall before the predicted strike at {track.strike_time_s:.2f} s",
            reached,
            standing,
            "Figure 15b: reaches the feasible kicking area",
        )
    )
    result.checks.append(
        Check(
            f"{style}: the kick moves the ball",
            f">= {MIN_BALL_TRAVEL_M:.2f} m horizontally by the run's end",
            f"{travel:.2f} m (kicking {track.kicking_side} ankle at least "
            f"{centre_distance.min():.2f} m from the ball's centre)",
            travel >= MIN_BALL_TRAVEL_M,
            "Figure 15b: the character kicks the football in each walk",
        )
    )


def run_kick_ball(
    out_dir: Path,
    quick: bool = False,
    progress: Progress | None = None,
    bvh_files: Sequence[Path] | None = None,
    seed: int = 0,
) -> ScenarioResult:
    """Walk to the ball and kick it, per walk (one in the quick form), into ``out_dir``;
    ``seed``: the clips' sensor noise (the mocap walks and the kick after them have none)."""
    walks = walk_specs(bvh_files)
    if quick:
        walks = dict(list(walks.items())[:1])
    walk_s = QUICK_WALK_S if quick else WALK_S
    still_s = QUICK_STILL_AFTER_S if quick else STILL_AFTER_S
    result = ScenarioResult(
        "kick-ball",
        parameters={
            "walks": walks,
            "kick": KICK_CLIP,
            "walk_s": walk_s,
            "blend_s": BLEND_S,
            "still_after_s": still_s,
            "ball_radius_m": SOCCER_BALL_RADIUS_M,
            "ball_mass_kg": SOCCER_BALL_MASS_KG,
            "min_ball_travel_m": MIN_BALL_TRAVEL_M,
            "seed": seed,
        },
    )
    # Every operator built (and its ball placed) before the first run: bad input fails at once.
    operators = {
        style: kick_recording(walk, walk_s, still_s, seed) for style, walk in walks.items()
    }
    tracks: dict[str, KickTrack] = {}
    for style, (recording, kick) in operators.items():
        strike, _, toes = predicted_strike(recording, kick)
        ball = ball_centre_for_strike(strike, SOCCER_BALL_RADIUS_M)
        config = TeleopConfig(
            source=walks[style],
            duration_s=None,
            operator_height_m=operator_stature(recording)[0],
            ball_position_in_world_m=tuple(float(v) for v in ball),
        )
        run_one(result, out_dir, style, config, recording, video=not quick, progress=progress)
        result.parameters[f"{style}_ball_in_world_m"] = ball.tolist()
        result.parameters[f"{style}_strike_time_s"] = strike.time_s
        result.parameters[f"{style}_kicking_side"] = kick.side
        tracks[style] = _track(out_dir / style, strike, kick.side, toes)
        _checks(result, style, tracks[style])
    result.notes.append(
        f"The ball sits where the operator's kicking toe, mapped and scaled to the character, "
        f"rises through the ball's centre height ({SOCCER_BALL_RADIUS_M:.2f} m) before its peak "
        "speed; the run stops at the character's first fall."
    )
    figures = (
        (
            "Figure 15b-like: from above, the character's COM and kicking ankle, the operator's "
            "scaled kicking toe, the ball's path; x marks the predicted strike",
            draw_kick_paths(tracks, SOCCER_BALL_RADIUS_M),
        ),
        (
            "The ball's horizontal distance from where it was placed",
            draw_ball_distance(tracks, MIN_BALL_TRAVEL_M),
        ),
    )
    for caption, figure in figures:
        result.figures.append((caption, figure_png(figure)))
        plt.close(figure)
    return result
