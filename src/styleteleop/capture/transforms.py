"""Whole-recording transforms of an operator (not sensor faults: the person changes)."""

from __future__ import annotations

import dataclasses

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
