"""The DeepMimic clips as a virtual operator: kinematics, looping, sampling, options."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.capture.deepmimic_clip import (
    clip_names,
    clip_pose_at,
    floor_offset_for,
    load_deepmimic_clip,
    operator_link_poses,
    read_deepmimic_clip,
)
from styleteleop.capture.frame import JointConfidence
from styleteleop.capture.joints import BONES, JOINT_COUNT, Joint
from styleteleop.capture.sensor_noise import SensorNoiseConfig
from styleteleop.capture.virtual_body import OPERATOR_HEIGHT_PRESETS_M, VirtualHumanBody
from styleteleop.errors import InputError

OFF = SensorNoiseConfig.off()
SHIPPED_HUMANOID_CLIPS = (
    "backflip", "cartwheel", "crawl", "dance_a", "dance_b", "getup_facedown", "getup_faceup",
    "jump", "kick", "punch", "roll", "run", "spin", "spinkick", "walk",
)  # fmt: skip


def bone_lengths_m(positions_m: np.ndarray) -> np.ndarray:
    """(frames, bones) length [m] of every Azure Kinect bone."""
    parents = [parent for parent, _ in BONES]
    children = [child for _, child in BONES]
    return np.linalg.norm(positions_m[:, children] - positions_m[:, parents], axis=-1)


@pytest.fixture(scope="module")
def walk_20s():
    return read_deepmimic_clip("walk", duration_s=20.0, noise=OFF)


def test_clip_names_are_the_shipped_humanoid_clips() -> None:
    assert set(SHIPPED_HUMANOID_CLIPS) <= set(clip_names())


@pytest.mark.parametrize("name", clip_names())
def test_every_shipped_clip_loads(name: str) -> None:
    recording = read_deepmimic_clip(name, noise=OFF)
    clip = load_deepmimic_clip(name)
    assert recording.format == "deepmimic-clip" and recording.source == f"clip:{name}"
    assert recording.metadata["cycle_duration_s"] == pytest.approx(clip.cycle_duration_s)
    assert recording.timestamps_s[-1] <= clip.cycle_duration_s < recording.timestamps_s[-1] + 1 / 16
    positions_m = recording.positions_m()
    assert positions_m.shape == (len(recording.frames), JOINT_COUNT, 3)
    assert np.isfinite(positions_m).all()
    assert all(np.isfinite(frame.orientations_in_world_xyzw).all() for frame in recording.frames)
    # On the floor, never below it (interpolation between clip frames may dip a millimetre or two).
    body = VirtualHumanBody(1.75)
    lowest_m = body.lowest_surface_height_m(
        operator_link_poses(
            body, clip_pose_at(clip, clip.frame_times_s), floor_offset_for(body, clip)
        )
    )
    assert lowest_m.min() == pytest.approx(0.0, abs=1e-9)


def test_unknown_clip_lists_the_valid_names() -> None:
    with pytest.raises(InputError) as error:
        read_deepmimic_clip("moonwalk")
    assert error.value.source == "clip:moonwalk"
    assert "walk" in error.value.problem and "backflip" in error.value.problem


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("operator_height_m", 3.0),
        ("capture_rate_hz", 0.0),
        ("duration_s", -1.0),
        ("duration_s", np.nan),
    ],
)
def test_bad_options_are_input_errors_naming_the_option(option: str, value: float) -> None:
    with pytest.raises(InputError) as error:
        read_deepmimic_clip("walk", **{option: value})
    assert error.value.place == option


def test_y_up_clip_becomes_z_up_walking_along_x(walk_20s) -> None:
    first = walk_20s.frames[0]
    assert first.position(Joint.HEAD)[2] > first.position(Joint.PELVIS)[2] + 0.5
    # Proper rotation: left stays left (+y when facing +x), no mirror image.
    assert first.position(Joint.HIP_LEFT)[1] > first.position(Joint.HIP_RIGHT)[1]
    travel_m = walk_20s.frames[-1].position(Joint.PELVIS) - first.position(Joint.PELVIS)
    assert travel_m[0] > 0.9 * np.linalg.norm(travel_m[:2])


@pytest.mark.parametrize("stature_m", OPERATOR_HEIGHT_PRESETS_M)
def test_bone_lengths_are_constant_and_match_the_body(stature_m: float) -> None:
    recording = read_deepmimic_clip("walk", operator_height_m=stature_m, duration_s=20.0, noise=OFF)
    lengths_m = bone_lengths_m(recording.positions_m())
    body = VirtualHumanBody(stature_m)
    rest_m, _ = body.azure_joints_in_world(body.rest_link_poses())
    np.testing.assert_allclose(
        lengths_m, np.broadcast_to(bone_lengths_m(rest_m), lengths_m.shape), atol=1e-9
    )
    thigh = BONES.index((Joint.HIP_LEFT, Joint.KNEE_LEFT))
    assert lengths_m[:, thigh] == pytest.approx(0.40 * stature_m / 1.75, abs=1e-9)


def test_feet_touch_the_floor_every_cycle_and_never_sink() -> None:
    body = VirtualHumanBody(1.75)
    clip = load_deepmimic_clip("walk")
    times_s = np.arange(0.0, 3 * clip.cycle_duration_s, 1 / 600)
    poses = operator_link_poses(body, clip_pose_at(clip, times_s), floor_offset_for(body, clip))
    sole_m = body.lowest_sole_height_m(poses)  # (N, left/right)
    assert sole_m.min() > -0.003  # interpolation between clip frames only
    for cycle in range(3):
        in_cycle = (times_s >= cycle * clip.cycle_duration_s) & (
            times_s < (cycle + 1) * clip.cycle_duration_s
        )
        np.testing.assert_array_less(sole_m[in_cycle].min(axis=0), 0.003)  # each foot lands


def test_walk_loop_accumulates_root_translation_without_seam_jumps(walk_20s) -> None:
    cycle_s = walk_20s.metadata["cycle_duration_s"]
    assert walk_20s.metadata["loop_count"] == int(np.ceil(20.0 / cycle_s))
    pelvis_m = walk_20s.positions_m()[:, Joint.PELVIS]
    travel_m = pelvis_m[-1, :2] - pelvis_m[0, :2]
    assert 0.5 < np.linalg.norm(travel_m) / walk_20s.duration_s < 2.0
    progress_m = pelvis_m[:, :2] @ (travel_m / np.linalg.norm(travel_m))
    assert np.all(np.diff(progress_m) > 0)
    steps_m = np.linalg.norm(np.diff(pelvis_m, axis=0), axis=1)
    cycle_of_frame = np.floor(walk_20s.timestamps_s / cycle_s)
    at_seam = np.diff(cycle_of_frame) > 0
    assert at_seam.sum() >= 15
    assert steps_m[at_seam].max() <= steps_m[~at_seam].max()


def test_sampling_lands_on_the_capture_clock() -> None:
    for rate_hz, count in ((16.0, 33), (30.0, 61)):
        recording = read_deepmimic_clip("run", capture_rate_hz=rate_hz, duration_s=2.0, noise=OFF)
        np.testing.assert_array_equal(recording.timestamps_s, np.arange(count) / rate_hz)
        assert recording.metadata["capture_rate_hz"] == rate_hz


def test_interpolation_reproduces_clip_frames_and_slerps_between_them() -> None:
    clip = load_deepmimic_clip("walk")
    at_frames = clip_pose_at(clip, clip.frame_times_s[:-1])
    np.testing.assert_allclose(
        at_frames.root_positions_in_world_m, clip.root_positions_in_world_m[:-1], atol=1e-12
    )
    hip = clip.joint_rotations_in_parent["right_hip"]
    midpoints_s = (clip.frame_times_s[:-1] + clip.frame_times_s[1:]) / 2
    middle = clip_pose_at(clip, midpoints_s).joint_rotations_in_parent["right_hip"]
    to_middle_rad = (hip[:-1].inv() * middle).magnitude()
    np.testing.assert_allclose(to_middle_rad, (middle.inv() * hip[1:]).magnitude(), atol=1e-9)
    np.testing.assert_allclose(2 * to_middle_rad, (hip[:-1].inv() * hip[1:]).magnitude(), atol=1e-9)


def test_clip_played_once_holds_its_last_pose() -> None:
    clip = load_deepmimic_clip("kick")
    assert clip.loop_mode == "none"
    recording = read_deepmimic_clip("kick", duration_s=2 * clip.cycle_duration_s, noise=OFF)
    after_end = recording.timestamps_s >= clip.cycle_duration_s
    positions_m = recording.positions_m()[after_end]
    np.testing.assert_allclose(
        positions_m, np.broadcast_to(positions_m[0], positions_m.shape), atol=1e-12
    )
    assert recording.metadata["loop_count"] == 1


def test_noise_none_gives_the_exact_clean_frames() -> None:
    body = VirtualHumanBody(1.75)
    clip = load_deepmimic_clip("walk")
    recording = read_deepmimic_clip("walk", duration_s=5.0, noise=OFF, seed=3)
    times_s = np.arange(81) / 16.0
    clean_m, clean_xyzw = body.azure_joints_in_world(
        operator_link_poses(body, clip_pose_at(clip, times_s), floor_offset_for(body, clip))
    )
    np.testing.assert_array_equal(recording.timestamps_s, times_s)
    np.testing.assert_array_equal(recording.positions_m(), clean_m)
    np.testing.assert_array_equal(
        np.stack([f.orientations_in_world_xyzw for f in recording.frames]), clean_xyzw
    )
    assert all((frame.confidence == JointConfidence.HIGH).all() for frame in recording.frames)
    assert recording.metadata["noise"] == SensorNoiseConfig.off().as_dict()


def test_same_seed_same_frames_different_seed_different_frames() -> None:
    first = read_deepmimic_clip("walk", duration_s=5.0, seed=7)
    again = read_deepmimic_clip("walk", duration_s=5.0, seed=7)
    other = read_deepmimic_clip("walk", duration_s=5.0, seed=8)
    np.testing.assert_array_equal(first.timestamps_s, again.timestamps_s)
    np.testing.assert_array_equal(first.positions_m(), again.positions_m())
    assert first.metadata["seed"] == 7
    assert first.timestamps_s.shape != other.timestamps_s.shape or not np.array_equal(
        first.positions_m(), other.positions_m()
    )
