"""`kick-ball` (paper §7.4.4, Figure 15): walk to a ball placed ahead and kick it, per style.

The paper's operator walked to a football in each of the three walking styles and kicked it.
Here each operator is a recorded walk (the styled BVH walks, style from the file name as in
`scenarios.styles`, or ``clip:walk``) followed by DeepMimic's ``clip:kick``, chained into one
recording (`scenarios.recording_chain.chain_recordings`: the kick placed where the walk stops,
heading aligned, a `BLEND_S` blend), then standing still for `STILL_AFTER_S` so the ball can be
watched. The kick clip is read at the walk's stature and frame rate. Which leg kicks and when
is read from the clip (`kick_of`).

Where the ball goes, and when the kick comes. The character walks at a fraction of the
operator's pace, so a kick timed by the recording alone comes 1-2 m short of a ball put where
the operator's own toe would strike (sessions 6-16). The operator is therefore the reactive
one of `scenarios.approaching_kicker`, as the paper's watched the screen: first a practice
kick without a ball (the walk for `WALK_S`, then the kick: `kick_recording`) measures the
character's reach (`measured_practice`: its kicking toe's strike point, where the toe rising
towards its peak speed crosses the ball's centre height, from its COM at the kick's start, in
its heading frame). The ball is then put on the ground `BALL_BEYOND_REACH_M` beyond that
strike, along the character's heading there: the approach plays the same walk, so its first
steps are the practice's. The operator walks (the recorded walk, walked again from its start
when it ends, up to `APPROACH_S`) until it sees the character in reach at a point of its
stride where the practice kicked (`PracticeOperator.cut_at`), then kicks, aimed at the ball
(`scenarios.approaching_kicker`).

The ball is pybullet_data's soccer ball at 0.11 m and 0.43 kg, with its URDF's rolling and
spinning friction (0.03): rolling from 2 m/s it stops after 1.1 m, from 3 m/s after 2.1 m
(measured, PyBullet 3.2.7), so the 1 m target asks for a kick that sends it off at ~2 m/s.

Targets (issue 6): the ball moves at least `MIN_BALL_TRAVEL_M` horizontally by the run's end,
for every style; and (Figure 15b's "reaches the feasible kicking area") the operator saw the
character in reach before its walk ended and the character is still standing at the expected
strike. A run stops at its first fall, so a fall before the strike leaves the ball where it was
placed, and the checks say so.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.capture.frame import Recording
from styleteleop.capture.joints import Joint
from styleteleop.capture.reactive_operator import ReactiveOperatorConfig
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.capture.summary import operator_stature
from styleteleop.control.force_distribution import SoleGeometry
from styleteleop.metrics.locomotion import horizontal_travel_m
from styleteleop.report.plots import (
    KickTrack,
    character_link_names,
    draw_ball_distance,
    draw_kick_paths,
)
from styleteleop.report.run_data import RunData, read_run_folder
from styleteleop.report.run_report import figure_png
from styleteleop.scenarios.approaching_kicker import (
    ApproachingKicker,
    KickDecision,
    KickReach,
    StridePoint,
    heading_rotation_2d,
    operator_stance_changes,
    stride_point_at,
    times_at_stride_point,
)
from styleteleop.scenarios.base import Check, Progress, ScenarioResult, run_one
from styleteleop.scenarios.recording_chain import (
    chain_recordings,
    hold_last_frame,
    repeated_recording,
)
from styleteleop.scenarios.styles import DEFAULT_WALKS, DEFAULT_WALKS_DIR, styles_of_files
from styleteleop.sim.character import Character, root_heading_rad
from styleteleop.sim.world import SOCCER_BALL_MASS_KG, SOCCER_BALL_RADIUS_M, World
from styleteleop.teleop import TeleopConfig

KICK_CLIP = "clip:kick"
FALLBACK_WALK = "clip:walk"  # when no walks are given and the shared ones are absent
# The practice's walk before its kick [s]: about eight steps, so that it kicks, as the approach
# does, from the steady walk the walker settles into after the operator's first 3 steady
# steps (the operator's timing, the walking release, the speed scale ramped in over 1 s:
# `WalkerLegsConfig.timing_from_operator_after_steps`, `steady_walk_speed_scale`). Session
# 19, the ball's travel (normal / sneaky / swagger) with a 2 / 3 / 5 s practice: 1.05 / 1.26
# / 2.12, 1.38 / 1.19 / 1.48, 1.99 / 1.01 / 1.95 m with the operator's timing alone; 0.13 /
# 0.13 / 1.94 m (3 s) and 1.80 / 2.13 / 2.01 m (5 s) with the faster steady walk too.
WALK_S = 5.0
QUICK_WALK_S = 1.0
# A practice that falls before its kick's end, or whose toe does not strike, is tried again,
# walked this much longer [s] (about one step: a kick's outcome depends on where in its stride
# it starts), at most `PRACTICE_TRIES` times in all.
PRACTICE_RETRY_S = 0.5
PRACTICE_TRIES = 3
BLEND_S = 0.3
STILL_AFTER_S = 1.0
QUICK_STILL_AFTER_S = 0.3
MIN_BALL_TRAVEL_M = 1.0
# The ball's back this far beyond the practice kick's strike [m]: some steps to walk at the
# character's pace (clip:walk ~0.14 m/s, session 17), a first choice.
BALL_BEYOND_REACH_M = 0.5
QUICK_BALL_BEYOND_REACH_M = 0.05
# The approach walks this long at most [s]: a clip loops, a shorter file is walked again from
# its start (`repeated_recording`). The character's pace on the not-confident walk is ~0.05
# of the operator's (`bench falls`, session 17): ~0.06 m/s.
APPROACH_S = 20.0
QUICK_APPROACH_S = 1.5
REACTION_TIME_S = ReactiveOperatorConfig().reaction_time_s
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


def ball_centre_ahead_m(
    strike_in_world_m: np.ndarray,
    forward_in_world: np.ndarray,
    beyond_m: float,
    ball_radius_m: float,
) -> np.ndarray:
    """The resting ball's centre [m, world]: its back ``beyond_m`` ahead of a strike point along
    the horizontal unit vector ``forward_in_world``, on the ground (z = radius)."""
    xy = np.asarray(strike_in_world_m)[:2] + (beyond_m + ball_radius_m) * np.asarray(
        forward_in_world
    )
    return np.array([xy[0], xy[1], ball_radius_m])


@dataclass(frozen=True)
class PracticeOperator:
    """The practice run's operator (`kick_recording`): its recording, the kick clip as read,
    that clip's kick, and where in its stride the walk was cut for the kick."""

    recording: Recording
    kick_clip: Recording
    kick: Kick
    cut_at: StridePoint


def kick_recording(
    walk: str, walk_s: float, still_after_s: float, seed: int = 0
) -> PracticeOperator:
    """The practice operator: ``walk`` (a file or ``clip:walk``) for ``walk_s``, then the kick
    clip at the walk's stature and frame rate, then standing still. ``seed``: a clip's sensor
    noise."""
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
    return PracticeOperator(
        hold_last_frame(chained, still_after_s),
        kick,
        kick_of(kick),
        stride_point_at(operator_stance_changes(walking), walking.frames[-1].timestamp_s),
    )


def predicted_joint_path(recording: Recording, joint: Joint) -> tuple[np.ndarray, np.ndarray]:
    """An operator joint as the character is asked to follow it: (times [s of the run], (n, 3)
    positions [m, character world]) -- the recording through the processing stage as a run
    plays it, mapped as the motion stage maps it (`MotionStage.to_character_world`), then
    scaled by H_C / H_H: horizontally from the character's start, vertically from the floor."""
    from styleteleop.motion.stage import MotionStage
    from styleteleop.processing.stage import process_recording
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


def character_toe_path(run: RunData, side: str) -> tuple[np.ndarray, np.ndarray]:
    """A run's kicking toe: (times [s of the run], (n, 3) positions [m, world]), the front of
    the ``side`` foot's sole (`SoleGeometry`) at every tick."""
    links = run.series("link_positions_m", shape=(len(character_link_names()), 3))
    ankle = links.values[:, character_link_names().index(CHARACTER_FEET[side])]
    feet = run.series("foot_orientations_xyzw", side, shape=(4,))
    sole = SoleGeometry()
    toe_in_foot = np.asarray(sole.centre_in_foot_m) + sole.half_length_m * np.asarray(
        sole.forward_axis_in_foot
    )
    return links.times_s, ankle + Rotation.from_quat(feet.values).apply(toe_in_foot)


@dataclass(frozen=True)
class Practice:
    """What a practice kick showed: the character's reach, where its toe struck [m, world,
    horizontal] and its root's forward then (the heading at the kick's start, a horizontal unit
    vector)."""

    reach: KickReach
    strike_in_world_m: np.ndarray
    forward_in_world: np.ndarray


def measured_practice(
    run: RunData, side: str, kick_start_s: float, kick_length_s: float
) -> Practice:
    """The character's kick in a practice run (module docstring): the strike (`strike_on_path`)
    before its kicking toe's peak horizontal speed within the kick (``kick_start_s`` to
    ``kick_start_s + kick_length_s`` [s of the run]); the reach from the COM at the kick's
    start, turned into the root's heading there.

    Raises:
        ValueError: the run fell before the kick's end or ended before the kick, or its toe
            does not strike within it.
    """
    fall_s = run.fall_time_s
    if fall_s is not None and fall_s <= kick_start_s + kick_length_s:
        raise ValueError(f"the character fell at {fall_s:.2f} s, before its kick's end")
    times, toes = character_toe_path(run, side)
    window = np.flatnonzero((times >= kick_start_s) & (times <= kick_start_s + kick_length_s))
    if window.size == 0:
        raise ValueError(f"the practice run ends before its kick at {kick_start_s:.2f} s")
    speeds = horizontal_speeds_m_per_s(times, toes)
    strike = strike_on_path(
        times, toes, int(window[np.argmax(speeds[window])]), SOCCER_BALL_RADIUS_M
    )
    if strike.time_s < kick_start_s:
        raise ValueError("the toe last rose through the ball's height before the kick's start")
    start = int(window[0])
    com = run.series("com_position_m", shape=(3,)).values
    heading = root_heading_rad(run.series("root_orientation_xyzw", shape=(4,)).values[start])
    reach = heading_rotation_2d(heading).T @ (strike.toe_in_world_m[:2] - com[start, :2])
    return Practice(
        KickReach((float(reach[0]), float(reach[1])), float(strike.time_s - times[start])),
        strike.toe_in_world_m[:2].copy(),
        heading_rotation_2d(heading)[:, 0],
    )


def walk_specs(bvh_files: Sequence[Path] | None) -> dict[str, str]:
    """``{style: source}``: the given walks, else the shared ones, else ``clip:walk``."""
    if bvh_files:
        return {style: str(path) for style, path in styles_of_files(list(bvh_files)).items()}
    shared = [DEFAULT_WALKS_DIR / name for name in DEFAULT_WALKS]
    if all(path.is_file() for path in shared):
        return {style: str(path) for style, path in styles_of_files(shared).items()}
    return {"clip-walk": FALLBACK_WALK}


def _track(
    run_dir: Path, strike_time_s: float, strike: np.ndarray, side: str, toes: np.ndarray
) -> KickTrack:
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
        strike_time_s=strike_time_s,
        strike_in_world_m=strike,
        fall_time_s=run.fall_time_s,
    )


def _checks(
    result: ScenarioResult, style: str, track: KickTrack, decision: KickDecision | None
) -> None:
    travel = float(horizontal_travel_m(track.ball_in_world_m)[-1])
    centre_distance = np.linalg.norm(track.kicking_foot_in_world_m - track.ball_in_world_m, axis=1)
    fall = track.fall_time_s
    in_reach = decision is not None and decision.reason == "in reach"
    standing = fall is None or fall > track.strike_time_s
    if decision is None:
        reached = f"falls at {fall:.2f} s, before the operator kicks"
    elif not in_reach:
        gap = np.linalg.norm(track.com_in_world_m[-1, :2] - track.ball_in_world_m[0, :2])
        reached = (
            f"the walk ended first: the kick came at its end, the COM {gap:.2f} m from the ball"
        )
    elif standing:
        reached = f"in reach at {decision.seen_at_s:.2f} s, standing at {track.strike_time_s:.2f} s"
    else:
        reached = f"in reach at {decision.seen_at_s:.2f} s, falls at {fall:.2f} s"
    result.checks.append(
        Check(
            f"{style}: the character reaches the ball standing",
            "the operator sees it in reach before its walk ends; no fall before the strike",
            reached,
            in_reach and standing,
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


def _practised(
    result: ScenarioResult,
    out_dir: Path,
    style: str,
    walk: str,
    first: PracticeOperator,
    walk_s: float,
    still_s: float,
    seed: int,
    progress: Progress | None,
) -> tuple[PracticeOperator, Practice] | None:
    """The practice runs of one walk, each walking `PRACTICE_RETRY_S` longer than the one
    before, until one strikes (`measured_practice`), at most `PRACTICE_TRIES`: that practice's
    operator and kick; None, with a failed check, when none does."""
    errors = []
    for attempt in range(PRACTICE_TRIES):
        operator = (
            first
            if attempt == 0
            else kick_recording(walk, walk_s + attempt * PRACTICE_RETRY_S, still_s, seed)
        )
        practice = operator.recording
        name = f"{style}-practice" + ("" if attempt == 0 else f"-{attempt + 1}")
        config = TeleopConfig(
            source=walk, duration_s=None, operator_height_m=operator_stature(practice)[0]
        )
        run_one(result, out_dir, name, config, practice, video=False, progress=progress)
        try:
            practice_kick = measured_practice(
                read_run_folder(out_dir / name),
                operator.kick.side,
                practice.metadata["chain"]["second_start_s"] - practice.frames[0].timestamp_s,
                operator.kick_clip.duration_s,
            )
        except ValueError as error:  # no reach to know from this one
            errors.append(f"{name}: {error}")
            continue
        result.parameters[f"{style}_practice_run"] = name
        return operator, practice_kick
    result.checks.append(
        Check(
            f"{style}: the practice kick strikes",
            f"the character kicks without a ball and stays up, in one of {PRACTICE_TRIES} tries",
            "no strike (" + "; ".join(errors) + ")",
            False,
            "Figure 15b: the character kicks the football in each walk",
        )
    )
    return None


def run_kick_ball(
    out_dir: Path,
    quick: bool = False,
    progress: Progress | None = None,
    bvh_files: Sequence[Path] | None = None,
    seed: int = 0,
) -> ScenarioResult:
    """Per walk (one in the quick form) into ``out_dir``: a practice kick, then the walk to the
    ball and the kick (module docstring); ``seed``: the clips' sensor noise (the mocap walks and
    the kick after them have none)."""
    walks = walk_specs(bvh_files)
    if quick:
        walks = dict(list(walks.items())[:1])
    walk_s = QUICK_WALK_S if quick else WALK_S
    still_s = QUICK_STILL_AFTER_S if quick else STILL_AFTER_S
    beyond_m = QUICK_BALL_BEYOND_REACH_M if quick else BALL_BEYOND_REACH_M
    approach_s = QUICK_APPROACH_S if quick else APPROACH_S
    result = ScenarioResult(
        "kick-ball",
        parameters={
            "walks": walks,
            "kick": KICK_CLIP,
            "practice_walk_s": walk_s,
            "practice_retry_s": PRACTICE_RETRY_S,
            "practice_tries": PRACTICE_TRIES,
            "approach_walk_s": approach_s,
            "ball_beyond_reach_m": beyond_m,
            "reaction_time_s": REACTION_TIME_S,
            "blend_s": BLEND_S,
            "still_after_s": still_s,
            "ball_radius_m": SOCCER_BALL_RADIUS_M,
            "ball_mass_kg": SOCCER_BALL_MASS_KG,
            "min_ball_travel_m": MIN_BALL_TRAVEL_M,
            "seed": seed,
        },
    )
    # Every operator built before the first run: bad input fails at once.
    practices = {
        style: kick_recording(walk, walk_s, still_s, seed) for style, walk in walks.items()
    }
    tracks: dict[str, KickTrack] = {}
    for style, first_practice in practices.items():
        practised = _practised(
            result, out_dir, style, walks[style], first_practice, walk_s, still_s, seed, progress
        )
        if practised is None:
            continue
        practice_operator, practice_kick = practised
        kick_clip, kick = practice_operator.kick_clip, practice_operator.kick
        stature = operator_stature(practice_operator.recording)[0]
        kick_length_s = kick_clip.duration_s
        reach, forward = practice_kick.reach, practice_kick.forward_in_world
        ball = ball_centre_ahead_m(
            practice_kick.strike_in_world_m, forward, beyond_m, SOCCER_BALL_RADIUS_M
        )
        walk = repeated_recording(
            load_recording(walks[style], SourceOptions(duration_s=approach_s, seed=seed)),
            approach_s,
            BLEND_S,
        )
        end_s = walk.frames[-1].timestamp_s + REACTION_TIME_S + BLEND_S + kick_length_s + still_s
        operator = ApproachingKicker(
            walk,
            kick_clip,
            ball,
            reach,
            times_at_stride_point(operator_stance_changes(walk), practice_operator.cut_at),
            REACTION_TIME_S,
            BLEND_S,
            end_s,
        )
        config = TeleopConfig(
            source=walks[style],
            duration_s=end_s - walk.frames[0].timestamp_s,
            operator_height_m=stature,
            ball_position_in_world_m=tuple(float(v) for v in ball),
        )
        run_one(result, out_dir, style, config, operator, video=not quick, progress=progress)
        decision = operator.decision
        strike_time_s = (
            float("inf")
            if decision is None
            else decision.starts_at_s - walk.frames[0].timestamp_s + reach.delay_s
        )
        result.parameters[f"{style}_reach_in_heading_m"] = list(reach.strike_from_com_in_heading_m)
        result.parameters[f"{style}_reach_delay_s"] = reach.delay_s
        result.parameters[f"{style}_ball_in_world_m"] = ball.tolist()
        result.parameters[f"{style}_kick_decision"] = (
            None if decision is None else decision.to_dict()
        )
        result.parameters[f"{style}_kicking_side"] = kick.side
        _, toes = predicted_joint_path(operator.recording, FOOT_JOINTS[kick.side])
        tracks[style] = _track(out_dir / style, strike_time_s, ball[:2], kick.side, toes)
        _checks(result, style, tracks[style], decision)
    result.notes.append(
        "A practice kick without a ball measures the character's reach (tried again, walked "
        f"{PRACTICE_RETRY_S:.1f} s longer, when it falls or does not strike, up to "
        f"{PRACTICE_TRIES} tries); the ball's back is "
        f"put {beyond_m:.2f} m beyond that kick's strike, along the character's heading there, "
        "and the operator walks until it sees the character in reach, then kicks after "
        f"{REACTION_TIME_S:.2f} s. The run stops at the character's first fall."
    )
    if not tracks:
        return result
    figures = (
        (
            "Figure 15b-like: from above, the character's COM and kicking ankle, the operator's "
            "scaled kicking toe, the ball's path; x marks the ball's centre, where the strike was aimed",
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
