"""Chaining two recordings: placement, heading, blend, orientations; a real walk + kick."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT, Joint
from styleteleop.motion.features import heading_rad
from styleteleop.scenarios.recording_chain import (
    chain_recordings,
    frames_within,
    hold_last_frame,
    mean_heading_rad,
    travel_heading_rad,
)

PERIOD_S = 0.1


def body_at(pelvis_xy: tuple[float, float], heading: float, t: float, quats: bool) -> OperatorFrame:
    """A body facing ``heading``: hips 0.1 m either side of the pelvis, every other joint
    0.5 m ahead of it, identity orientations when ``quats``."""
    forward = np.array([np.cos(heading), np.sin(heading), 0.0])
    left = np.array([-np.sin(heading), np.cos(heading), 0.0])
    pelvis = np.array([pelvis_xy[0], pelvis_xy[1], 0.9])
    positions = np.tile(pelvis + 0.5 * forward, (JOINT_COUNT, 1))
    positions[Joint.PELVIS] = pelvis
    positions[Joint.HIP_LEFT] = pelvis + 0.1 * left
    positions[Joint.HIP_RIGHT] = pelvis - 0.1 * left
    orientations = np.tile([0.0, 0.0, 0.0, 1.0], (JOINT_COUNT, 1)) if quats else None
    confidence = np.full(JOINT_COUNT, JointConfidence.HIGH)
    return OperatorFrame(t, positions, confidence, orientations)


def recording(frames: list[OperatorFrame], fmt: str = "bvh") -> Recording:
    return Recording(source=f"test-{fmt}", format=fmt, frames=tuple(frames))


def walk_along_y(count: int = 10, quats: bool = False, fmt: str = "bvh") -> Recording:
    """Walking +Y (heading pi/2) at 1 m/s from (0, 0)."""
    return recording(
        [body_at((0.0, k * PERIOD_S), np.pi / 2, k * PERIOD_S, quats) for k in range(count)], fmt
    )


def standing_facing_x(count: int = 10, quats: bool = False, fmt: str = "bvh") -> Recording:
    """Standing at (5, 5) facing +X, from t = 3 s."""
    return recording(
        [body_at((5.0, 5.0), 0.0, 3.0 + k * PERIOD_S, quats) for k in range(count)], fmt
    )


def test_the_second_starts_where_the_first_ends_facing_its_way() -> None:
    first, second = walk_along_y(), standing_facing_x()
    chained = chain_recordings(first, second, blend_s=0.0)
    assert len(chained.frames) == 20
    placed = chained.frames[10]
    assert placed.timestamp_s == pytest.approx(0.9 + PERIOD_S)  # one period after the last
    np.testing.assert_allclose(placed.position(Joint.PELVIS), [0.0, 0.9, 0.9], atol=1e-12)
    assert heading_rad(placed.positions_in_world_m) == pytest.approx(np.pi / 2)
    # The point 0.5 m ahead (+X before) is 0.5 m ahead along +Y now.
    np.testing.assert_allclose(placed.position(Joint.HEAD), [0.0, 1.4, 0.9], atol=1e-12)
    assert chained.metadata["chain"]["yaw_rad"] == pytest.approx(np.pi / 2)
    assert np.all(np.diff(chained.timestamps_s) > 0)


def test_a_turned_second_faces_that_much_further() -> None:
    """Turned 30 deg further: heading 120 deg, the head 0.5 m ahead along it."""
    turned = chain_recordings(walk_along_y(), standing_facing_x(), 0.0, turn_rad=np.pi / 6)
    placed = turned.frames[10]
    np.testing.assert_allclose(placed.position(Joint.PELVIS), [0.0, 0.9, 0.9], atol=1e-12)
    assert heading_rad(placed.positions_in_world_m) == pytest.approx(2 * np.pi / 3)
    ahead = 0.5 * np.array([np.cos(2 * np.pi / 3), np.sin(2 * np.pi / 3), 0.0])
    np.testing.assert_allclose(placed.position(Joint.HEAD), [0.0, 0.9, 0.9] + ahead, atol=1e-12)
    assert turned.metadata["chain"]["yaw_rad"] == pytest.approx(2 * np.pi / 3)


def test_the_blend_starts_on_the_held_last_pose_and_ends_on_the_second() -> None:
    first, second = walk_along_y(), standing_facing_x()
    unblended = chain_recordings(first, second, blend_s=0.0)
    chained = chain_recordings(first, second, blend_s=0.4)
    last = first.frames[-1].positions_in_world_m
    np.testing.assert_allclose(chained.frames[10].positions_in_world_m, last)  # weight 0
    # 0.2 s into a 0.4 s blend: smoothstep(0.5) = 0.5, the midpoint of the two poses.
    np.testing.assert_allclose(
        chained.frames[12].positions_in_world_m,
        0.5 * (last + unblended.frames[12].positions_in_world_m),
    )
    for k in range(14, 20):  # from 0.4 s on: the second as placed
        np.testing.assert_allclose(
            chained.frames[k].positions_in_world_m, unblended.frames[k].positions_in_world_m
        )


def test_orientations_turn_with_the_yaw_only_between_recordings_of_one_reader() -> None:
    same = chain_recordings(walk_along_y(quats=True), standing_facing_x(quats=True), 0.0)
    turned = Rotation.from_quat(same.frames[15].orientations_in_world_xyzw[Joint.PELVIS])
    assert turned.magnitude() == pytest.approx(np.pi / 2)
    np.testing.assert_allclose(turned.as_rotvec(), [0.0, 0.0, np.pi / 2], atol=1e-12)
    mixed = chain_recordings(
        walk_along_y(quats=True), standing_facing_x(quats=True, fmt="deepmimic-clip"), 0.0
    )
    assert all(frame.orientations_in_world_xyzw is None for frame in mixed.frames)
    assert mixed.metadata["chain"]["orientations_kept"] is False


def test_headings_are_averaged_on_the_circle() -> None:
    frames = [body_at((0.0, 0.0), h, k, False) for k, h in enumerate((np.pi - 0.1, -np.pi + 0.1))]
    assert abs(mean_heading_rad(frames)) == pytest.approx(np.pi)  # not 0, the naive mean
    assert len(frames_within(tuple(frames), 0.5, 1.0)) == 1


def test_the_travel_heading_is_where_the_pelvis_went_else_where_it_faces() -> None:
    # Walking +Y while facing 0.3 rad off (a hip sway): the walk's way is +Y.
    walking = [body_at((0.0, 0.5 * k), np.pi / 2 + 0.3, k, False) for k in range(3)]
    assert travel_heading_rad(walking) == pytest.approx(np.pi / 2)
    standing = [body_at((0.0, 0.01 * k), 0.3, k, False) for k in range(3)]
    assert travel_heading_rad(standing) == pytest.approx(0.3)


def test_holding_the_last_frame() -> None:
    held = hold_last_frame(walk_along_y(), 0.35)
    assert len(held.frames) == 13
    np.testing.assert_allclose(held.timestamps_s[-3:], [1.0, 1.1, 1.2])
    np.testing.assert_allclose(
        held.frames[-1].positions_in_world_m, held.frames[9].positions_in_world_m
    )


def test_bad_arguments_are_value_errors() -> None:
    with pytest.raises(ValueError, match="blend_s"):
        chain_recordings(walk_along_y(), standing_facing_x(), -0.1)
    with pytest.raises(ValueError, match="hold_s"):
        hold_last_frame(walk_along_y(), -1.0)


def largest_joint_step_m(rec: Recording, start_s: float, end_s: float) -> float:
    """The largest distance a joint moves between two consecutive frames in the window."""
    positions = np.stack(
        [f.positions_in_world_m for f in frames_within(rec.frames, start_s, end_s)]
    )
    return float(np.nanmax(np.linalg.norm(np.diff(positions, axis=0), axis=2)))


def test_a_real_walk_then_the_kick_clip(dev_bvh_files: list[Path]) -> None:
    """The shared normal walk's first 2 s, then clip:kick at the walk's stature and rate: the
    kick goes the way the operator walked, and the seam moves no joint further per frame than
    the kick itself does (without the blend it jumps further)."""
    from styleteleop.capture.source import SourceOptions, load_recording
    from styleteleop.capture.summary import operator_stature

    walk_file = next(p for p in dev_bvh_files if "walk_normal" in p.name)
    walk = load_recording(str(walk_file), SourceOptions(duration_s=2.0))
    kick = load_recording(
        "clip:kick",
        SourceOptions(
            operator_height_m=operator_stature(walk)[0], capture_rate_hz=walk.rate_hz, noise="none"
        ),
    )
    chained = chain_recordings(walk, kick, blend_s=0.3)
    start_s = chained.metadata["chain"]["second_start_s"]
    walked = walk.frames[-1].position(Joint.PELVIS) - walk.frames[-31].position(Joint.PELVIS)
    toe = [f.position(Joint.FOOT_RIGHT) for f in frames_within(chained.frames, start_s, end_s=9)]
    kicked = toe[19] - toe[12]  # 0.4 s (lift-off) to 0.63 s (peak speed) into the clip
    cosine = walked[:2] @ kicked[:2] / np.linalg.norm(walked[:2]) / np.linalg.norm(kicked[:2])
    assert cosine > np.cos(np.radians(15.0))
    kick_step = largest_joint_step_m(kick, 0.0, kick.duration_s)
    assert largest_joint_step_m(chained, 1.9, start_s + 0.4) < kick_step
    jump = chain_recordings(walk, kick, blend_s=0.0)
    assert largest_joint_step_m(jump, 1.9, start_s + 0.4) > largest_joint_step_m(
        chained, 1.9, start_s + 0.4
    )
