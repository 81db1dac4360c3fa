"""Azure Kinect offline_processor JSON: round trip, the real squat, body choice, bad input."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.azure_kinect_json import (
    DEFAULT_WRITE_CAMERA,
    read_azure_kinect_json,
    write_azure_kinect_json,
)
from styleteleop.capture.camera import CameraPose
from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT, JOINT_NAMES, Joint
from styleteleop.errors import InputError


def synthetic_recording(frame_count=6, seed=0, camera=None) -> Recording:
    rng = np.random.default_rng(seed)
    frames = []
    for index in range(frame_count):
        positions_m = rng.normal([2.5, 0.0, 1.0], 0.3, size=(JOINT_COUNT, 3))
        confidence = rng.choice([1, 2, 3], size=JOINT_COUNT)
        confidence[Joint.HAND_LEFT] = JointConfidence.NONE
        orientations = Rotation.random(JOINT_COUNT, random_state=seed + index).as_quat()
        frames.append(
            OperatorFrame(
                0.0331 * index + 0.000001 * index**2, positions_m, confidence, orientations
            )
        )
    metadata = {} if camera is None else {"camera": camera.to_dict()}
    return Recording("synthetic", "test", tuple(frames), metadata=metadata)


def test_write_then_read_is_a_round_trip(tmp_path):
    recording = synthetic_recording()
    camera = CameraPose(height_m=1.3, pitch_deg=15.0, roll_deg=5.0)
    path = tmp_path / "round.k4a.json"
    write_azure_kinect_json(recording, path, camera=camera)
    back = read_azure_kinect_json(path)

    assert back.metadata["camera_source"] == "file"
    assert CameraPose.from_dict(back.metadata["camera"]) == camera
    assert len(back.frames) == len(recording.frames)
    np.testing.assert_allclose(back.timestamps_s, recording.timestamps_s, atol=1e-6)
    original = recording.positions_m()
    read = back.positions_m()
    assert np.array_equal(np.isnan(read), np.isnan(original))
    assert np.nanmax(np.abs(read - original)) < 1e-6
    for written, reread in zip(recording.frames, back.frames, strict=True):
        assert np.array_equal(reread.confidence, written.confidence)
        valid = written.tracked
        dots = np.sum(
            reread.orientations_in_world_xyzw[valid] * written.orientations_in_world_xyzw[valid],
            axis=1,
        )
        np.testing.assert_allclose(np.abs(dots), 1.0, atol=1e-9)
        assert np.isnan(reread.orientations_in_world_xyzw[~valid]).all()


def test_writer_uses_the_sdk_conventions_and_the_default_camera(tmp_path):
    recording = synthetic_recording(frame_count=2)
    path = tmp_path / "plain.json"
    write_azure_kinect_json(recording, path)
    document = json.loads(path.read_text())
    assert document["joint_names"] == list(JOINT_NAMES)
    assert document["styleteleop"]["camera"] == DEFAULT_WRITE_CAMERA.to_dict()
    body = document["frames"][1]["bodies"][0]
    assert document["frames"][1]["timestamp_usec"] == 33101
    world_x, world_y, world_z = recording.frames[1].position(Joint.PELVIS)
    # Level camera 1.0 m up: camera (x right, y down, z forward) = (-y, 1 - z, x), in mm.
    expected_mm = [-world_y * 1000, (1.0 - world_z) * 1000, world_x * 1000]
    np.testing.assert_allclose(body["joint_positions"][Joint.PELVIS], expected_mm, atol=1e-9)
    assert body["joint_positions"][Joint.HAND_LEFT] is None
    x, y, z, w = recording.frames[1].orientations_in_world_xyzw[Joint.PELVIS]
    in_camera = Rotation.from_matrix([[0, -1, 0], [0, 0, -1], [1, 0, 0]]) * Rotation.from_quat(
        [x, y, z, w]
    )
    wxyz = body["joint_orientations"][Joint.PELVIS]
    assert abs(np.dot(wxyz, np.roll(in_camera.as_quat(), 1))) == pytest.approx(1.0)


def test_positions_only_recording_writes_null_orientations(tmp_path):
    frame = OperatorFrame(0.0, np.ones((JOINT_COUNT, 3)), np.full(JOINT_COUNT, 2))
    path = tmp_path / "positions.json"
    write_azure_kinect_json(Recording("p", "test", (frame,)), path)
    assert json.loads(path.read_text())["frames"][0]["bodies"][0]["joint_orientations"] is None
    assert read_azure_kinect_json(path).frames[0].orientations_in_world_xyzw is None


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    path = tmp_path / "keep.json"
    path.write_text("old")

    def refuse(source, target):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(InputError, match="No space left"):
        write_azure_kinect_json(synthetic_recording(2), path)
    assert path.read_text() == "old"
    assert [entry.name for entry in tmp_path.iterdir()] == ["keep.json"]


def test_writing_into_a_missing_folder_is_an_input_error(tmp_path):
    target = tmp_path / "absent" / "out.json"
    with pytest.raises(InputError, match="absent"):
        write_azure_kinect_json(synthetic_recording(2), target)


def test_real_squat_is_a_plausible_person_on_the_floor(dev_kinect_files):
    recording = read_azure_kinect_json(dev_kinect_files[0])
    assert recording.format == "azure-kinect-json"
    assert len(recording.frames) == 73
    assert recording.rate_hz == pytest.approx(30.0, rel=1e-3)
    assert recording.metadata["camera_source"] == "estimated"
    camera = CameraPose.from_dict(recording.metadata["camera"])
    assert abs(camera.pitch_deg) < 2.0 and abs(camera.roll_deg) < 2.0
    assert camera.height_m == pytest.approx(1.0, abs=0.03)

    positions_m = recording.positions_m()
    stature_m = np.nanmax(positions_m[:, Joint.HEAD, 2]) / 0.92  # HEAD ~ 0.92 of stature
    assert 1.4 < stature_m < 2.0
    feet_m = positions_m[:, [Joint.FOOT_LEFT, Joint.FOOT_RIGHT]]
    speed_m_per_s = np.linalg.norm(np.gradient(feet_m, recording.timestamps_s, axis=0), axis=2)
    assert abs(np.median(feet_m[..., 2][speed_m_per_s < 0.25])) < 0.05
    # The operator stands in front of the camera, facing it.
    assert 2.0 < np.nanmedian(positions_m[:, Joint.PELVIS, 0]) < 3.0

    first = recording.frames[0]
    assert first.orientations_in_world_xyzw is None
    assert first.confidence[Joint.HAND_LEFT] == JointConfidence.NONE
    assert first.confidence[Joint.PELVIS] == JointConfidence.MEDIUM


def test_a_given_camera_overrides_the_estimate(dev_kinect_files):
    given = CameraPose(height_m=1.0)
    recording = read_azure_kinect_json(dev_kinect_files[0], camera=given)
    assert recording.metadata["camera_source"] == "given"
    assert recording.metadata["camera"] == given.to_dict()


def _body(body_id, value=1000.0):
    return {
        "body_id": body_id,
        "joint_positions": [[value, value, value + 2000.0]] * JOINT_COUNT,
        "joint_orientations": None,
    }


def _document(bodies_per_frame, start_usec=5_000_000):
    return {
        "joint_names": list(JOINT_NAMES),
        "bone_list": [],
        "frames": [
            {
                "frame_id": index,
                "num_bodies": len(bodies),
                "timestamp_usec": start_usec + 33_333 * index,
                "bodies": bodies,
            }
            for index, bodies in enumerate(bodies_per_frame)
        ],
    }


def _write(tmp_path, document, name="bad.json"):
    path = tmp_path / name
    path.write_text(json.dumps(document) if not isinstance(document, str) else document)
    return path


LEVEL = CameraPose(height_m=1.0)


def test_body_present_in_most_frames_wins_ties_go_to_the_lowest_id(tmp_path):
    frames = [[_body(3), _body(2)]] * 4 + [[_body(7)]] * 3 + [[_body(3)], [_body(2)]]
    path = _write(tmp_path, _document(frames), "bodies.json")
    recording = read_azure_kinect_json(path, camera=LEVEL)
    assert recording.body_id == 2 and recording.body_ids == (2, 3, 7)
    assert len(recording.frames) == 5
    assert recording.metadata["frames_without_body_count"] == 4
    assert len(read_azure_kinect_json(path, body_id=7, camera=LEVEL).frames) == 3
    with pytest.raises(InputError, match="body ids present: 2, 3, 7"):
        read_azure_kinect_json(path, body_id=9, camera=LEVEL)


def test_empty_frames_are_gaps_and_time_starts_at_the_first_kept_frame(tmp_path):
    path = _write(tmp_path, _document([[], [_body(1)], [], [_body(1)]]), "gaps.json")
    recording = read_azure_kinect_json(path, camera=LEVEL)
    assert recording.metadata["empty_frame_count"] == 2
    assert recording.metadata["first_timestamp_usec"] == 5_033_333
    np.testing.assert_allclose(recording.timestamps_s, [0.0, 0.066666], atol=1e-9)
    np.testing.assert_allclose(recording.frames[0].position(Joint.PELVIS), [3.0, -1.0, 0.0])


def test_null_and_nan_joints_are_untracked_not_errors(tmp_path):
    body = _body(1)
    body["joint_positions"] = list(body["joint_positions"])
    body["joint_positions"][Joint.ELBOW_LEFT] = None
    body["joint_positions"][Joint.KNEE_RIGHT] = [float("nan"), 0.0, 2000.0]
    path = _write(tmp_path, _document([[body]]), "untracked.json")
    frame = read_azure_kinect_json(path, camera=LEVEL).frames[0]
    assert frame.missing_joints == (Joint.ELBOW_LEFT, Joint.KNEE_RIGHT)
    assert np.isnan(frame.position(Joint.KNEE_RIGHT)).all()


def _with(document, change):
    change(document)
    return document


def _bad_body(change):
    return _with(_document([[_body(1)], [_body(1)]]), lambda d: change(d["frames"][1]["bodies"][0]))


def _set_joint(body, index, value):
    body["joint_positions"] = list(body["joint_positions"])
    body["joint_positions"][index] = value


BAD_DOCUMENTS = {
    "missing frames": ({"joint_names": list(JOINT_NAMES)}, "top level", "frames"),
    "frames not a list": (
        {"joint_names": list(JOINT_NAMES), "frames": {}},
        "frames",
        "expected a list",
    ),
    "wrong joint count": (
        _bad_body(lambda b: b.update(joint_positions=b["joint_positions"][:31])),
        "frames[1], bodies[0] (body_id 1)",
        "31 joints, expected 32",
    ),
    "bodies missing": (
        _with(_document([[_body(1)], [_body(1)]]), lambda d: d["frames"][1].pop("bodies")),
        "frames[1]",
        "a frame with no body",
    ),
    "bodies disagree with num_bodies": (
        _with(_document([[_body(1)], [_body(1)]]), lambda d: d["frames"][1].update(num_bodies=2)),
        "frames[1]",
        "num_bodies is 2 but it has 1 bodies",
    ),
    "body without joint_positions": (
        _bad_body(lambda b: b.pop("joint_positions")),
        "frames[1], bodies[0] (body_id 1)",
        "no joint_positions",
    ),
    "non-numeric coordinate": (
        _bad_body(lambda b: _set_joint(b, 3, [1.0, "x", 2.0])),
        "frames[1], bodies[0] (body_id 1), joint_positions[3] (NECK)",
        "expected null or 3 numbers",
    ),
    "timestamp backwards": (
        _with(_document([[_body(1)]] * 3), lambda d: d["frames"][2].update(timestamp_usec=1)),
        "frames[2]",
        "goes backwards",
    ),
    "timestamp repeats": (
        _with(
            _document([[_body(1)]] * 3),
            lambda d: d["frames"][1].update(timestamp_usec=d["frames"][0]["timestamp_usec"]),
        ),
        "frames[1]",
        "repeats",
    ),
    "every frame empty": (_document([[], []]), "frames", "no usable frame"),
    "no required joint tracked": (
        _with(
            _document([[_body(1)]]),
            lambda d: d["frames"][0]["bodies"][0].update(joint_positions=[None] * JOINT_COUNT),
        ),
        "frames",
        "1 with no required joint tracked",
    ),
    "joint names out of order": (
        _with(_document([[_body(1)]]), lambda d: d["joint_names"].reverse()),
        "joint_names[0]",
        "expected 'PELVIS'",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_DOCUMENTS))
def test_bad_documents_name_the_file_the_place_and_the_problem(tmp_path, case):
    document, place, problem = BAD_DOCUMENTS[case]
    path = _write(tmp_path, document)
    with pytest.raises(InputError) as raised:
        read_azure_kinect_json(path, camera=LEVEL)
    message = str(raised.value)
    assert message.startswith(f"{path}: "), message
    assert place in raised.value.place, message
    assert problem in raised.value.problem, message


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(InputError, match="file not found") as raised:
        read_azure_kinect_json(tmp_path / "nowhere.json")
    assert str(tmp_path / "nowhere.json") in str(raised.value)
    with pytest.raises(InputError, match="empty"):
        read_azure_kinect_json(_write(tmp_path, "  \n"))
    with pytest.raises(InputError, match="folder"):
        read_azure_kinect_json(tmp_path)


def test_malformed_json_gives_line_and_column(tmp_path):
    path = _write(tmp_path, '{\n  "frames": [1,, 2]\n}')
    with pytest.raises(InputError, match="malformed JSON") as raised:
        read_azure_kinect_json(path)
    assert raised.value.place == "line 2, column 16"  # the second comma


def test_truncated_real_file_is_reported_as_truncated(tmp_path, dev_kinect_files):
    text = dev_kinect_files[0].read_text()
    path = _write(tmp_path, text[: len(text) // 2], "truncated.json")
    with pytest.raises(InputError, match="truncated") as raised:
        read_azure_kinect_json(path)
    assert str(path) in str(raised.value)
    assert raised.value.place.startswith("line 1, column ")
