"""Whole-recording transforms of an operator (not sensor faults: the person changes)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from styleteleop.capture.frame import Recording
from styleteleop.capture.joints import Joint


def scaled_operator(recording: Recording, stature_m: float, from_stature_m: float) -> Recording:
    """The same motion by a person of ``stature_m``: every position scaled by the statures'
    ratio about the floor point below the first frame's pelvis (orientations unchanged)."""
    if not (stature_m > 0 and from_stature_m > 0):
        raise ValueError("statures must be positive")
    factor = stature_m / from_stature_m
    pelvis = recording.frames[0].positions_in_world_m[Joint.PELVIS]
    origin = np.array([pelvis[0], pelvis[1], 0.0])
    frames = tuple(
        dataclasses.replace(
            frame, positions_in_world_m=origin + factor * (frame.positions_in_world_m - origin)
        )
        for frame in recording.frames
    )
    metadata = {**recording.metadata, "operator_height_m": float(stature_m)}
    metadata["scaled_from_stature_m"] = float(from_stature_m)
    return dataclasses.replace(recording, frames=frames, metadata=metadata)


def held_at_end(recording: Recording, hold_s: float) -> Recording:
    """The same recording followed by the person standing still in its last pose for
    ``hold_s`` [s]: the last frame repeated as it is (its untracked joints and confidences
    too; a sensor's noise stops) at the recording's median frame rate, so the loop's input
    watch sees no gap; ``metadata["held_at_end_s"]`` says how long (whole frames)."""
    if not (math.isfinite(hold_s) and hold_s >= 0):
        raise ValueError(f"hold_s must be finite and >= 0, got {hold_s}")
    if len(recording.frames) < 2:
        raise ValueError("holding the end needs at least two frames (a frame rate)")
    last = recording.frames[-1]
    period_s = 1.0 / recording.rate_hz
    # Whole frames; the 1e-9 keeps a hold of an exact number of periods from losing one.
    count = int(math.floor(hold_s / period_s + 1e-9))
    held = tuple(
        dataclasses.replace(last, timestamp_s=last.timestamp_s + (index + 1) * period_s)
        for index in range(count)
    )
    metadata = {**recording.metadata, "held_at_end_s": count * period_s}
    return dataclasses.replace(recording, frames=recording.frames + held, metadata=metadata)
