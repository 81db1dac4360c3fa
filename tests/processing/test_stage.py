"""The section 4 stage end to end: the virtual operator's walk and the real Kinect squat."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from styleteleop.capture.deepmimic_clip import clip_pose_at, load_deepmimic_clip
from styleteleop.capture.frame import JointConfidence
from styleteleop.capture.joints import Joint
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.capture.virtual_body import humanoid_skeleton
from styleteleop.processing.joint_map import JointMapConfig
from styleteleop.processing.stage import (
    ProcessingConfig,
    ProcessingStage,
    process_recording,
    stage_for_recording,
)

WALK_S = 4.0


@pytest.fixture(scope="module")
def walk_run(character_model):
    recording = load_recording("clip:walk", SourceOptions(duration_s=WALK_S, seed=1))
    return recording, process_recording(recording, character_model)


def test_walk_reference_comes_at_the_control_rate(walk_run) -> None:
    recording, run = walk_run
    times_s = np.array([sample.time_s for sample in run.samples])
    np.testing.assert_allclose(np.diff(times_s), 1.0 / 133.0, rtol=1e-9)
    assert len(times_s) == math.floor(recording.duration_s * 133.0 + 1e-9) + 1
    assert len(run.mapped) == len(recording.frames)


def test_walk_joint_angles_track_the_clean_clip(walk_run) -> None:
    """Noise on (1 cm jitter, drops, low-confidence joints) at 16 Hz: knees and elbows follow
    the clip's own angles with an RMS error under 6 deg once shifted by the stage's lag, and
    that lag is between 40 and 150 ms (interpolation: one capture period, 62.5 ms; plus the
    1-euro filter's)."""
    _, run = walk_run
    times_s = np.array([sample.time_s for sample in run.samples])
    truth = clip_pose_at(load_deepmimic_clip("walk"), times_s)
    tick_s = 1.0 / 133.0
    for name in ("right_knee", "left_knee", "right_elbow", "left_elbow"):
        axis = humanoid_skeleton().joint(name).axis_in_parent
        true_rad = truth.joint_rotations_in_parent[name].as_rotvec() @ axis
        mapped_rad = np.array([sample.pose.joint_angles_rad[name] for sample in run.samples])
        rms_by_lag = [
            np.sqrt(np.mean((mapped_rad[lag:] - true_rad[: len(true_rad) - lag]) ** 2))
            for lag in range(40)
        ]
        lag = int(np.argmin(rms_by_lag))
        assert 0.040 <= lag * tick_s <= 0.150, (name, lag)
        assert math.degrees(rms_by_lag[lag]) < 6.0, (name, math.degrees(rms_by_lag[lag]))
        # Without the lag shift the error is larger: the lag is real, not an artefact.
        assert rms_by_lag[0] > rms_by_lag[lag]


def test_the_stage_is_causal(character_model) -> None:
    """A tick's output depends only on the frames pushed by then: the first half of a run is
    the same whether the recording goes on or stops there."""
    long = load_recording("clip:walk", SourceOptions(duration_s=2.0, seed=2))
    short = dataclasses.replace(long, frames=long.frames[: len(long.frames) // 2])
    long_run = process_recording(long, character_model)
    short_run = process_recording(short, character_model)
    for a, b in zip(short_run.samples, long_run.samples, strict=False):
        assert a.time_s == b.time_s
        np.testing.assert_array_equal(a.joint_positions_in_world_m, b.joint_positions_in_world_m)
        np.testing.assert_array_equal(a.com_position_in_world_m, b.com_position_in_world_m)
        assert a.pose.joint_angles_rad == b.pose.joint_angles_rad


def test_virtual_operator_body_is_measured_by_point_cloud(walk_run) -> None:
    _, run = walk_run
    assert run.body.method == "point-cloud"
    # Eq 1 on the virtual body: Table 2's 0.40 m thigh at 1.75 m, through 1 cm jitter.
    assert run.body.link_lengths_m["right_hip"] == pytest.approx(0.40, abs=0.01)
    assert sum(run.body.link_masses_kg.values()) == pytest.approx(run.body.total_mass_kg)


def test_kinect_squat_com_drops_and_comes_back(character_model, dev_kinect_files) -> None:
    """The real squat (UI-PRMD via Kinect v2): the operator's COM, eq 6 floor-filtered and
    interpolated, sinks by well over 0.3 m at the bottom of the squat (the pelvis reaches
    ~0.25 m above the floor) and rises back to within 0.1 m of where it started."""
    recording = load_recording(str(dev_kinect_files[0]), SourceOptions())
    run = process_recording(recording, character_model)
    com_z_m = np.array([sample.com_position_in_world_m[2] for sample in run.samples])
    assert np.isfinite(com_z_m).all()
    assert com_z_m[0] - com_z_m.min() > 0.3
    assert abs(com_z_m[-1] - com_z_m[0]) < 0.1
    bottom = int(np.argmin(com_z_m))
    assert 0.2 * len(com_z_m) < bottom < 0.8 * len(com_z_m)
    # The knees bend with it, deeply, within the URDF's limits.
    knee_rad = np.array([s.pose.joint_angles_rad["right_knee"] for s in run.samples])
    assert knee_rad.min() < math.radians(-80) and knee_rad.max() <= 0.0
    assert run.body.method == "anthropometric"


def test_a_low_confidence_joint_in_the_first_frame_is_measured_not_a_crash(
    character_model,
) -> None:
    """The first frame segments the virtual depth cameras' clouds (section 4.2); a joint
    reported at low confidence there (the sensor noise model does that) used to leave a NaN
    in the held pose and crash the cloud grid. With nothing held yet, its reading is used."""
    clean = load_recording("clip:walk", SourceOptions(duration_s=1.0, noise="none"))
    first = clean.frames[0]
    confidence = first.confidence.copy()
    confidence[Joint.ELBOW_RIGHT] = JointConfidence.LOW
    frames = (dataclasses.replace(first, confidence=confidence), *clean.frames[1:])
    recording = dataclasses.replace(clean, frames=frames)
    stage = stage_for_recording(recording, character_model)
    for frame in recording.frames:
        stage.push(frame)
    sample = stage.sample(recording.frames[-1].timestamp_s)
    assert stage.body.method == "point-cloud"
    assert np.isfinite(sample.joint_positions_in_world_m).all()
    # The low-confidence reading is the clean elbow itself here: it is measured as such.
    reference = process_recording(clean, character_model)
    assert stage.body.link_lengths_m == pytest.approx(reference.body.link_lengths_m)


def test_calibration_window_buffers_then_maps_everything(character_model) -> None:
    """Without a given calibration, nothing comes out before the neutral window closes; then
    every buffered frame is mapped."""
    recording = load_recording("clip:walk", SourceOptions(duration_s=1.0, noise="none"))
    config = ProcessingConfig(joint_map=JointMapConfig(calibration_window_s=0.3))
    stage = ProcessingStage(character_model, config)
    frames = recording.frames
    window = [f for f in frames if f.timestamp_s <= frames[0].timestamp_s + 0.3]
    for frame in window:
        assert stage.push(frame) == ()
        assert stage.sample(frame.timestamp_s) is None
    mapped = stage.push(frames[len(window)])
    assert [m.timestamp_s for m in mapped] == [f.timestamp_s for f in frames[: len(window) + 1]]
    assert stage.calibration is not None and stage.calibration.frame_count == len(window)
    assert stage.sample(frames[len(window)].timestamp_s) is not None


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="control_rate_hz"):
        ProcessingConfig(control_rate_hz=0.0)
    with pytest.raises(ValueError, match="body_mass_kg"):
        ProcessingConfig(body_mass_kg=-70.0)


def test_a_joint_below_the_confidence_threshold_moves_on_with_its_parent() -> None:
    """A body walking +x at 1 m/s: a knee that goes untrusted for one frame is held where its
    hip is now plus the hip-to-knee offset it last had (not where it was), a child whose
    parent is also untrusted follows the held parent, and a joint never seen stays NaN."""
    from styleteleop.capture.joints import JOINT_COUNT, Joint
    from styleteleop.processing.stage import held_joint_positions_m, offsets_from_parent_m

    rng = np.random.default_rng(0)
    first = rng.normal(size=(JOINT_COUNT, 3))
    good = np.ones(JOINT_COUNT, dtype=bool)
    good[Joint.EAR_RIGHT] = False  # never seen
    held = held_joint_positions_m(
        np.full((JOINT_COUNT, 3), np.nan), np.full((JOINT_COUNT, 3), np.nan), first, good
    )
    offsets = offsets_from_parent_m(held, np.full((JOINT_COUNT, 3), np.nan), good)
    second = first + [0.0625, 0.0, 0.0]
    good = np.ones(JOINT_COUNT, dtype=bool)
    good[[Joint.KNEE_LEFT, Joint.ANKLE_LEFT, Joint.EAR_RIGHT]] = False
    moved = held_joint_positions_m(held, offsets, second, good)
    np.testing.assert_allclose(moved[Joint.KNEE_LEFT], first[Joint.KNEE_LEFT] + [0.0625, 0, 0])
    np.testing.assert_allclose(moved[Joint.ANKLE_LEFT], first[Joint.ANKLE_LEFT] + [0.0625, 0, 0])
    np.testing.assert_array_equal(moved[Joint.HIP_LEFT], second[Joint.HIP_LEFT])
    assert np.isnan(moved[Joint.EAR_RIGHT]).all()
    # The untrusted joints keep their offsets; the trusted ones take the new ones.
    kept = offsets_from_parent_m(moved, offsets, good)
    np.testing.assert_array_equal(kept[Joint.KNEE_LEFT], offsets[Joint.KNEE_LEFT])
