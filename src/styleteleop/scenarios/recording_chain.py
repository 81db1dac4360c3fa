"""Chaining operator recordings: one motion, then another, as one operator would do them.

`chain_recordings` puts the second recording where the first ends: turned about the vertical
so its start facing (the pelvis heading H of section 5.2) points where the first was going at
its end (`travel_heading_rad`: a walk's hips sway by up to ~8 degrees within a stride on the
shared Bandai walks, so the pelvis's path over the last second says better where the operator
was heading), moved so its start pelvis stands on the
first's last pelvis (horizontally; both readers put the floor at z = 0), and started one of
its own frame periods after the first's last frame. Over its first ``blend_s`` its positions
are blended from the first's last pose (held) to its own, with a smoothstep weight, and so
are its orientations (slerp), so the operator's joints never jump.

Orientations are kept only when both recordings have them and come from the same reader:
each reader's joint frames follow its own convention (`capture.frame`), and a blend between
two conventions means nothing. Otherwise the chain has positions only, as a depth camera
without orientations gives.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from styleteleop.capture.frame import OperatorFrame, Recording
from styleteleop.capture.joints import Joint
from styleteleop.metrics.locomotion import MIN_TRAVEL_M

# The motion stage's own heading and blend weight, so the chain aligns what the stage reads.
from styleteleop.motion.features import heading_rad
from styleteleop.motion.interpolation import smoothstep

HEADING_WINDOW_S = 1.0  # about one stride of the shared walks


def mean_heading_rad(frames: tuple[OperatorFrame, ...] | list[OperatorFrame]) -> float:
    """The circular mean of the frames' pelvis headings H (section 5.2's yaw) [rad], over the
    frames where it is defined (a gait sways the hips: one frame's heading is not the walk's).

    Raises:
        ValueError: no frame has a heading.
    """
    headings = np.array([heading_rad(frame.positions_in_world_m) for frame in frames])
    headings = headings[np.isfinite(headings)]
    if headings.size == 0:
        raise ValueError("no frame has a pelvis heading (hips untracked)")
    return float(np.arctan2(np.sin(headings).mean(), np.cos(headings).mean()))


def travel_heading_rad(
    frames: tuple[OperatorFrame, ...] | list[OperatorFrame], min_travel_m: float = MIN_TRAVEL_M
) -> float:
    """The yaw [rad] of the pelvis's horizontal displacement from the first frame to the last;
    the frames' `mean_heading_rad` when it moved less than ``min_travel_m`` (standing)."""
    displacement = frames[-1].position(Joint.PELVIS)[:2] - frames[0].position(Joint.PELVIS)[:2]
    if not np.linalg.norm(displacement) >= min_travel_m:  # NaN (untracked) counts as short
        return mean_heading_rad(frames)
    return float(np.arctan2(displacement[1], displacement[0]))


def frames_within(
    frames: tuple[OperatorFrame, ...], start_s: float, end_s: float
) -> list[OperatorFrame]:
    """The frames with ``start_s <= timestamp <= end_s``."""
    return [f for f in frames if start_s - 1e-9 <= f.timestamp_s <= end_s + 1e-9]


def frame_period_s(recording: Recording) -> float:
    """The median time between frames [s]."""
    if len(recording.frames) < 2:
        raise ValueError("a recording of one frame has no frame period")
    return float(np.median(np.diff(recording.timestamps_s)))


def placed_frame(
    frame: OperatorFrame,
    yaw: Rotation,
    pivot_in_world_m: np.ndarray,
    target_in_world_m: np.ndarray,
    timestamp_s: float,
    keep_orientations: bool,
) -> OperatorFrame:
    """``frame`` turned by ``yaw`` about the vertical through ``pivot`` (only x, y used), the
    pivot moved onto ``target`` (x, y), at ``timestamp_s``."""
    pivot = np.array([pivot_in_world_m[0], pivot_in_world_m[1], 0.0])
    target = np.array([target_in_world_m[0], target_in_world_m[1], 0.0])
    positions = yaw.apply(frame.positions_in_world_m - pivot) + target
    orientations = None
    if keep_orientations and frame.orientations_in_world_xyzw is not None:
        quats = frame.orientations_in_world_xyzw
        orientations = np.full_like(quats, np.nan)
        finite = np.isfinite(quats).all(axis=1)
        if finite.any():
            # World orientations: the yaw acts on the world side (R_new = R_yaw R).
            orientations[finite] = (yaw * Rotation.from_quat(quats[finite])).as_quat()
    return OperatorFrame(timestamp_s, positions, frame.confidence, orientations)


def blended_frame(held: OperatorFrame, moving: OperatorFrame, weight: float) -> OperatorFrame:
    """``(1 - weight) * held + weight * moving`` per joint (positions linear, orientations
    slerp) at ``moving``'s time; a joint missing in one frame takes the other's value, and
    its confidence is the lower of the two where both have it."""
    a, b = held.positions_in_world_m, moving.positions_in_world_m
    positions = np.where(np.isnan(a), b, np.where(np.isnan(b), a, (1.0 - weight) * a + weight * b))
    both = held.tracked & moving.tracked
    confidence = np.where(both, np.minimum(held.confidence, moving.confidence), 0)
    confidence = np.where(held.tracked & ~moving.tracked, held.confidence, confidence)
    confidence = np.where(moving.tracked & ~held.tracked, moving.confidence, confidence)
    orientations = None
    if (
        held.orientations_in_world_xyzw is not None
        and moving.orientations_in_world_xyzw is not None
    ):
        qa, qb = held.orientations_in_world_xyzw, moving.orientations_in_world_xyzw
        orientations = np.where(np.isnan(qa), qb, qa)
        finite = np.isfinite(qa).all(axis=1) & np.isfinite(qb).all(axis=1)
        for joint in np.flatnonzero(finite):
            pair = Rotation.from_quat(np.stack([qa[joint], qb[joint]]))
            orientations[joint] = Slerp([0.0, 1.0], pair)(weight).as_quat()
    return OperatorFrame(moving.timestamp_s, positions, confidence, orientations)


def chain_recordings(
    first: Recording,
    second: Recording,
    blend_s: float,
    heading_window_s: float = HEADING_WINDOW_S,
    turn_rad: float = 0.0,
) -> Recording:
    """``first`` then ``second``, placed and blended as the module says, the second turned
    ``turn_rad`` further (counter-clockwise from above: an operator aiming it).

    The headings matched: the first's `travel_heading_rad` over its last ``heading_window_s``
    and the second's `mean_heading_rad` over its first ``blend_s`` (at least one frame each). The chain keeps the first's format,
    body and metadata (its body is measured and calibrated on the first's frames) and adds
    ``metadata["chain"]``: where the second starts [s], the yaw [rad] and the blend [s].

    Raises:
        ValueError: ``blend_s`` < 0, an empty recording, or no heading to align.
    """
    if not blend_s >= 0:
        raise ValueError(f"blend_s must be >= 0, got {blend_s}")
    if not heading_window_s >= 0:
        raise ValueError(f"heading_window_s must be >= 0, got {heading_window_s}")
    if not first.frames or not second.frames:
        raise ValueError("both recordings need frames to be chained")
    last = first.frames[-1]
    end_s = last.timestamp_s
    start_s = second.frames[0].timestamp_s
    first_heading = travel_heading_rad(frames_within(first.frames, end_s - heading_window_s, end_s))
    second_heading = mean_heading_rad(frames_within(second.frames, start_s, start_s + blend_s))
    yaw_rad = float(np.angle(np.exp(1j * (first_heading - second_heading + turn_rad))))
    yaw = Rotation.from_euler("z", yaw_rad)
    keep_orientations = (
        first.format == second.format
        and last.orientations_in_world_xyzw is not None
        and second.frames[0].orientations_in_world_xyzw is not None
    )
    period_s = frame_period_s(second) if len(second.frames) > 1 else frame_period_s(first)
    second_start_s = end_s + period_s
    pivot = second.frames[0].position(Joint.PELVIS)
    target = last.position(Joint.PELVIS)
    if not (np.isfinite(pivot[:2]).all() and np.isfinite(target[:2]).all()):
        raise ValueError("the pelvis is untracked where the recordings meet")
    held = last if keep_orientations else _without_orientations(last)
    chained = [f if keep_orientations else _without_orientations(f) for f in first.frames]
    for frame in second.frames:
        since_start_s = frame.timestamp_s - start_s
        placed = placed_frame(
            frame, yaw, pivot, target, second_start_s + since_start_s, keep_orientations
        )
        if since_start_s < blend_s:
            placed = blended_frame(held, placed, smoothstep(since_start_s / blend_s))
        chained.append(placed)
    metadata = dict(first.metadata)
    metadata["chain"] = {
        "second_source": second.source,
        "second_start_s": second_start_s,
        "yaw_rad": yaw_rad,
        "blend_s": blend_s,
        "orientations_kept": keep_orientations,
    }
    return Recording(
        source=f"{first.source} then {second.source}",
        format=first.format,
        frames=tuple(chained),
        body_id=first.body_id,
        body_ids=first.body_ids,
        metadata=metadata,
    )


def repeated_recording(recording: Recording, until_s: float, blend_s: float) -> Recording:
    """``recording`` chained onto itself (`chain_recordings`, ``blend_s``) until it lasts at
    least ``until_s`` [s]: an operator who goes on walking. Its metadata are the first's."""
    if not until_s > 0:
        raise ValueError(f"until_s must be > 0, got {until_s}")
    repeated = recording
    start_s = recording.frames[0].timestamp_s
    while repeated.frames[-1].timestamp_s - start_s < until_s:
        repeated = chain_recordings(repeated, recording, blend_s)
    return dataclasses.replace(repeated, source=recording.source, metadata=dict(recording.metadata))


def hold_last_frame(recording: Recording, hold_s: float) -> Recording:
    """``recording`` with its last frame repeated, one frame period apart, for ``hold_s``
    more seconds: an operator who stands still at the end."""
    if not hold_s >= 0:
        raise ValueError(f"hold_s must be >= 0, got {hold_s}")
    period_s = frame_period_s(recording)
    last = recording.frames[-1]
    count = int(np.floor(hold_s / period_s + 1e-9))
    held = tuple(
        OperatorFrame(
            last.timestamp_s + k * period_s,
            last.positions_in_world_m,
            last.confidence,
            last.orientations_in_world_xyzw,
        )
        for k in range(1, count + 1)
    )
    return Recording(
        source=recording.source,
        format=recording.format,
        frames=recording.frames + held,
        body_id=recording.body_id,
        body_ids=recording.body_ids,
        metadata=dict(recording.metadata),
    )


def _without_orientations(frame: OperatorFrame) -> OperatorFrame:
    return OperatorFrame(frame.timestamp_s, frame.positions_in_world_m, frame.confidence)
