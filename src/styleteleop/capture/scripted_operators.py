"""Scripted virtual operators on the clips' human body: `clip:stand`, `clip:one-leg`, `clip:march`.

`clip:stand` is a person in front of the camera before they move, and the baseline of the
robustness bench (issue 7's "standing clip"): the rest pose. The other two are balance
exercises a rehabilitation user asks for, and the simplest cases of what walking needs
(issue 5): the operator shifts the pelvis sideways over one foot and lifts the other leg.
`clip:one-leg` shifts onto the left leg over 1 s from 1.5 s, lifts the right leg from 3 s
(hip and knee bent, shank kept vertical) and holds it up; `clip:march` marches in place, each
cycle a 0.5 s shift onto one leg, the other lifted and put down over 0.6 s, then the same
on the other side. The body is `VirtualHumanBody` (Table 2, scaled to the stature); the frames
go through the same sensor model as every clip.

The pose: the pelvis moves sideways by s, both legs tilted by asin(s / leg) so that the feet
stay where they stood (the pelvis drops by leg (1 - cos)); a lifted leg's hip flexes by phi and
its knee by 2 phi, the foot kept level.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.capture.deepmimic_clip import (
    CLIP_FORMAT,
    SCRIPTED_NAMES,
    sensed_virtual_frames,
    virtual_operator_sampling,
)
from styleteleop.capture.frame import Recording
from styleteleop.capture.sensor_noise import SensorNoiseConfig
from styleteleop.capture.virtual_body import LinkPoses, VirtualHumanBody, humanoid_skeleton

PELVIS_SHIFT_M = 0.09  # onto the standing foot (the virtual body's ankles are 0.17 m apart)
LIFT_RAD = 0.5  # a lifted leg's hip flexion (the knee bends twice as much)
ONE_LEG_SHIFT_START_S, ONE_LEG_SHIFT_S = 1.5, 1.0
ONE_LEG_LIFT_START_S, ONE_LEG_LIFT_S = 3.0, 0.4
MARCH_SETTLE_S, MARCH_SHIFT_S, MARCH_LIFT_S = 1.5, 0.5, 0.6
# Sideways pelvis shift [m] (+ left) and hip flexion of the left and right legs [rad], per time.
Schedule = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def smoothstep_array(x: np.ndarray) -> np.ndarray:
    """0 below 0, 1 above 1, 3x^2 - 2x^3 between (C1-smooth ramps of the scripts)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def one_leg_schedule(times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`clip:one-leg`: shift onto the left leg, then lift the right one and hold it."""
    shift = PELVIS_SHIFT_M * smoothstep_array((times_s - ONE_LEG_SHIFT_START_S) / ONE_LEG_SHIFT_S)
    right = LIFT_RAD * smoothstep_array((times_s - ONE_LEG_LIFT_START_S) / ONE_LEG_LIFT_S)
    return shift, np.zeros_like(times_s), right


def march_schedule(times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`clip:march`: per half cycle, shift onto a leg (0.5 s) and lift the other (0.6 s,
    up and down as sin^2); left stance first, the first shift starting from the middle."""
    half_s = MARCH_SHIFT_S + MARCH_LIFT_S
    since_s = np.maximum(times_s - MARCH_SETTLE_S, 0.0)
    half = np.floor(since_s / half_s).astype(int)
    within_s = since_s - half * half_s
    onto = np.where(half % 2 == 0, 1.0, -1.0)  # +1: onto the left leg
    start = np.where(half == 0, 0.0, -onto)
    shift = PELVIS_SHIFT_M * (start + (onto - start) * smoothstep_array(within_s / MARCH_SHIFT_S))
    bump = LIFT_RAD * np.sin(np.pi * np.clip((within_s - MARCH_SHIFT_S) / MARCH_LIFT_S, 0, 1)) ** 2
    active = times_s > MARCH_SETTLE_S
    shift = np.where(active, shift, 0.0)
    left = np.where(active & (onto < 0), bump, 0.0)
    right = np.where(active & (onto > 0), bump, 0.0)
    return shift, left, right


def stand_schedule(times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`clip:stand`: the rest pose throughout."""
    return np.zeros_like(times_s), np.zeros_like(times_s), np.zeros_like(times_s)


STAND_CLIP_NAME = "stand"
SCRIPTED_OPERATORS: dict[str, Schedule] = {
    STAND_CLIP_NAME: stand_schedule,
    "one-leg": one_leg_schedule,
    "march": march_schedule,
}
DEFAULT_DURATION_S = {STAND_CLIP_NAME: 20.0, "one-leg": 12.0, "march": 12.0}
assert tuple(SCRIPTED_OPERATORS) == SCRIPTED_NAMES  # one list of names for the clip reader


def scripted_link_poses(
    body: VirtualHumanBody,
    pelvis_shift_m: np.ndarray,
    hip_flexion_rad: dict[str, np.ndarray],
) -> LinkPoses:
    """The body's link poses for N instants of a sideways pelvis shift and leg lifts."""
    rest = body.rest_link_poses()
    leg_m = float(
        rest.positions_in_world_m["left_hip"][0, 2] - rest.positions_in_world_m["left_ankle"][0, 2]
    )
    count = len(pelvis_shift_m)
    tilt_rad = -np.arcsin(pelvis_shift_m / leg_m)
    root = np.zeros((count, 3))
    root[:, 1] = pelvis_shift_m
    root[:, 2] = body.hip_height_m - leg_m * (1.0 - np.cos(tilt_rad))
    joints = {
        joint.name: Rotation.identity(count)
        for joint in humanoid_skeleton().joints
        if joint.kind != "fixed"
    }
    for side, flexion in hip_flexion_rad.items():
        hip = Rotation.from_rotvec(np.outer(tilt_rad, [1.0, 0.0, 0.0])) * Rotation.from_rotvec(
            np.outer(-flexion, [0.0, 1.0, 0.0])
        )
        knee = Rotation.from_rotvec(np.outer(2.0 * flexion, [0.0, 1.0, 0.0]))
        joints[f"{side}_hip"], joints[f"{side}_knee"] = hip, knee
        joints[f"{side}_ankle"] = (hip * knee).inv()
    return body.link_poses(root, Rotation.identity(count), joints)


def read_scripted_operator(
    name: str,
    *,
    operator_height_m: float = 1.75,
    capture_rate_hz: float = 16.0,
    duration_s: float | None = None,
    noise: SensorNoiseConfig = SensorNoiseConfig(),  # noqa: B008 (frozen, immutable default)
    seed: int = 0,
) -> Recording:
    """`clip:NAME` for NAME in `SCRIPTED_OPERATORS` (`DEFAULT_DURATION_S` by default)."""
    source = f"clip:{name}"
    duration_s = DEFAULT_DURATION_S[name] if duration_s is None else duration_s
    body, frame_count = virtual_operator_sampling(
        source, operator_height_m, capture_rate_hz, duration_s
    )
    times_s = np.arange(frame_count) / capture_rate_hz
    shift, left, right = SCRIPTED_OPERATORS[name](times_s)
    poses = scripted_link_poses(body, shift, {"left": left, "right": right})
    positions_m, orientations_xyzw = body.azure_joints_in_world(poses)
    return Recording(
        source=source,
        format=CLIP_FORMAT,
        frames=sensed_virtual_frames(
            times_s, positions_m, orientations_xyzw, noise, np.random.default_rng(seed)
        ),
        metadata={
            "clip": name,
            "operator_height_m": float(operator_height_m),
            "capture_rate_hz": float(capture_rate_hz),
            "duration_s": float(duration_s),
            "noise": noise.as_dict(),
            "seed": int(seed),
        },
    )


def read_standing_operator(**options: object) -> Recording:
    """`clip:stand` (`read_scripted_operator`'s options; 20 s by default)."""
    return read_scripted_operator(STAND_CLIP_NAME, **options)
