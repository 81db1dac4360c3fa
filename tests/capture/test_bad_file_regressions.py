"""Regressions of the fuzz pass (benchmarks/fuzz.py): for each crash class it found, the
smallest input that triggered it now raises an InputError naming the place and the problem."""

from __future__ import annotations

import json

import numpy as np
import pytest

from styleteleop.benchmarks.fuzz import human_bvh_text
from styleteleop.capture.azure_kinect_json import read_azure_kinect_json
from styleteleop.capture.bvh import parse_bvh, read_bvh
from styleteleop.capture.camera import CameraPose
from styleteleop.capture.joints import JOINT_COUNT, JOINT_NAMES, Joint
from styleteleop.errors import InputError

LEVEL = CameraPose(height_m=1.0)


def _body(orientation=None):
    return {
        "body_id": 1,
        "joint_positions": [[0.0, 0.0, 2000.0]] * JOINT_COUNT,
        "joint_orientations": None if orientation is None else [orientation] * JOINT_COUNT,
    }


def _document(timestamps_usec=(0, 33_333), body=None):
    return {
        "joint_names": list(JOINT_NAMES),
        "frames": [
            {"num_bodies": 1, "timestamp_usec": stamp, "bodies": [body or _body()]}
            for stamp in timestamps_usec
        ],
    }


def _extension(document, **changes):
    extension = {
        "version": 1,
        "camera": LEVEL.to_dict(),
        "body_id": 1,
        "confidence": [[2] * JOINT_COUNT for _ in document["frames"]],
    }
    extension.update(changes)
    document["styleteleop"] = extension
    return document


def _read_json(tmp_path, document, **options):
    path = tmp_path / "case.json"
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    return read_azure_kinect_json(path, **options), path


def _json_error(tmp_path, document, **options) -> InputError:
    with pytest.raises(InputError) as raised:
        _read_json(tmp_path, document, **options)
    assert raised.value.source == str(tmp_path / "case.json")
    assert "\n" not in str(raised.value)
    return raised.value


def test_deep_nesting_is_an_input_error_not_a_recursion_error(tmp_path):
    error = _json_error(tmp_path, '{"joint_names": ' + "[" * 100_000 + "]" * 100_000 + "}")
    assert "nested too deeply" in error.problem


def test_an_integer_too_large_for_a_float_is_named_with_its_joint(tmp_path):
    body = _body()
    body["joint_positions"] = [[10**400, 0, 0]] + body["joint_positions"][1:]
    error = _json_error(tmp_path, _document(body=body), camera=LEVEL)
    assert "joint_positions[0] (PELVIS)" in error.place and "too large" in error.problem


def test_a_coordinate_beyond_a_kilometre_is_corrupt(tmp_path):
    body = _body()
    body["joint_positions"] = [[2e6, 0.0, 2000.0]] + body["joint_positions"][1:]
    error = _json_error(tmp_path, _document(body=body), camera=LEVEL)
    assert "joint_positions[0]" in error.place and "beyond 1e+06" in error.problem


@pytest.mark.parametrize(
    "stamp",
    [10**400, 2**63, -(2**63), float("inf"), float("nan")],
    ids=["10^400", "2^63", "-2^63", "inf", "nan"],
)
def test_timestamps_beyond_two_to_the_63_are_refused(tmp_path, stamp):
    error = _json_error(tmp_path, _document((-(2**63) + 1, stamp)), camera=LEVEL)
    assert error.place == "frames[1]" and "within 2^63 microseconds" in error.problem


def test_steps_under_a_microsecond_are_refused(tmp_path):
    error = _json_error(tmp_path, _document((0, 0.5)), camera=LEVEL)
    assert error.place == "frames[1]" and "1 microsecond" in error.problem


def test_microseconds_that_collapse_to_one_time_in_seconds_are_refused(tmp_path):
    # 2^62 us from the first frame is 4.6e12 s, where a float's step is ~1e-3 s: 1 us vanishes.
    error = _json_error(tmp_path, _document((0, 2**62, 2**62 + 1)), camera=LEVEL)
    assert error.place == "frames[2]" and "tell apart" in error.problem


def test_a_sdk_version_that_is_not_text_is_refused(tmp_path):
    document = _document()
    document["k4abt_sdk_version"] = float("inf")  # metadata must stay JSON
    error = _json_error(tmp_path, document, camera=LEVEL)
    assert error.place == "k4abt_sdk_version"


@pytest.mark.parametrize("height", [float("inf"), 10**400, -1.0])
def test_operator_height_must_be_positive_and_finite(tmp_path, height):
    error = _json_error(tmp_path, _extension(_document(), operator_height_m=height))
    assert error.place == "styleteleop.operator_height_m"


def test_camera_values_too_large_for_a_float_are_a_value_error():
    with pytest.raises(ValueError, match="must be finite"):
        CameraPose(height_m=10**400)


def test_extension_camera_too_large_for_a_float_is_named(tmp_path):
    camera = {"height_m": 10**400, "pitch_deg": 0, "roll_deg": 0}
    error = _json_error(tmp_path, _extension(_document(), camera=camera))
    assert error.place == "styleteleop.camera" and "height_m must be finite" in error.problem


@pytest.mark.parametrize(
    "scaled_wxyz",
    [[1e-200] * 4, [1e308, 0.0, 0.0, 1e308], [1e-320, 0.0, 1e-320, 0.0], [1e-160, 0.0, 0.0, 0.0]],
)
def test_quaternions_of_tiny_or_huge_components_are_the_same_rotation(tmp_path, scaled_wxyz):
    """Scipy cannot normalise these itself (squared norm underflows or overflows)."""
    unit_wxyz = np.array(scaled_wxyz) / np.max(np.abs(scaled_wxyz))
    unit_wxyz /= np.linalg.norm(unit_wxyz)
    scaled, _ = _read_json(tmp_path, _document(body=_body(scaled_wxyz)), camera=LEVEL)
    unit, _ = _read_json(tmp_path, _document(body=_body(unit_wxyz.tolist())), camera=LEVEL)
    got = scaled.frames[0].orientations_in_world_xyzw[Joint.PELVIS]
    np.testing.assert_allclose(np.linalg.norm(got), 1.0, atol=1e-12)
    np.testing.assert_allclose(got, unit.frames[0].orientations_in_world_xyzw[Joint.PELVIS])


def test_a_value_dumped_into_a_message_is_shortened(tmp_path):
    document = _document()
    document["frames"][1]["timestamp_usec"] = list(range(100_000))
    error = _json_error(tmp_path, document, camera=LEVEL)
    assert error.place == "frames[1]" and len(str(error)) < 200


# --- BVH -----------------------------------------------------------------------------------

MINIMAL_BVH = """HIERARCHY
ROOT a
{
OFFSET 0 0 0
CHANNELS 3 Xposition Yposition Zposition
End Site
{
OFFSET 0 1 0
}
}
MOTION
Frames: 2
Frame Time: 0.1
0 0 0
0 0 0
"""


def _bvh_error(text: str) -> InputError:
    with pytest.raises(InputError) as raised:
        parse_bvh(text, "case.bvh")
    assert raised.value.source == "case.bvh" and "\n" not in str(raised.value)
    return raised.value


def test_the_minimal_bvh_parses():
    assert parse_bvh(MINIMAL_BVH, "case.bvh").motion.shape == (2, 3)


@pytest.mark.parametrize("digit", ["\u00b2", "\u0663"])  # superscript two, Arabic-Indic three
def test_unicode_digits_are_not_a_channel_count(digit):
    error = _bvh_error(MINIMAL_BVH.replace("CHANNELS 3", f"CHANNELS {digit}"))
    assert error.place == "line 5" and "needs a count" in error.problem


def test_unicode_digits_are_not_a_frame_count():
    error = _bvh_error(MINIMAL_BVH.replace("Frames: 2", "Frames: \u00b2"))
    assert error.place == "line 12" and "Frames: <count>" in error.problem


def test_joints_nested_past_the_limit_are_refused_not_a_recursion_error():
    depth = 3000
    chain = "".join(f"JOINT j{level}\n{{\nOFFSET 0 1 0\n" for level in range(depth))
    text = MINIMAL_BVH.replace("End Site", chain + "End Site", 1).replace(
        "}\n}\nMOTION", "}\n}\n" + "}\n" * depth + "MOTION"
    )
    error = _bvh_error(text)
    assert "nested more than 64 deep" in error.problem


@pytest.mark.parametrize(
    ("frame_time", "words"), [("1e308", "no finite duration"), ("1e-9", "under 1e-06")]
)
def test_frame_times_giving_infinite_times_or_rates_are_refused(frame_time, words):
    error = _bvh_error(MINIMAL_BVH.replace("Frame Time: 0.1", f"Frame Time: {frame_time}"))
    assert error.place == "line 13" and words in error.problem


def test_an_offset_that_would_overflow_forward_kinematics_is_refused():
    error = _bvh_error(MINIMAL_BVH.replace("OFFSET 0 1 0", "OFFSET 0 1e300 0"))
    assert error.place == "line 8" and "beyond 1e+09 units" in error.problem


def test_a_position_channel_that_would_overflow_is_refused_on_its_line():
    error = _bvh_error(MINIMAL_BVH[: -len("0 0 0\n")] + "0 1e300 0\n")
    assert error.place == "line 15" and "position channel" in error.problem


def test_a_skeleton_a_thousand_kilometres_away_is_refused_on_its_frame(tmp_path):
    text = human_bvh_text("daz", units_per_m=100.0, six_channels=False, frame_count=2)
    lines = text.splitlines()
    first_frame = lines.index("Frame Time: 0.0333333") + 1
    values = lines[first_frame + 1].split()
    values[0] = "1e8"  # root X: 1e8 cm = 1000 km, within the length bound, beyond 1 km
    lines[first_frame + 1] = " ".join(values)
    path = tmp_path / "far.bvh"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as raised:
        read_bvh(path)
    assert raised.value.place == f"line {first_frame + 2}"
    assert "frame 1 puts a joint beyond 1000 m" in raised.value.problem


def test_an_unmappable_skeleton_lists_at_most_32_of_its_names(tmp_path):
    names = [f"bone{index}" for index in range(40)]
    text = "HIERARCHY\n" + "".join(
        f"{'ROOT' if i == 0 else 'JOINT'} {name}\n{{\nOFFSET 0 {i} 0\nCHANNELS 1 Xrotation\n"
        for i, name in enumerate(names)
    )
    text += "End Site\n{\nOFFSET 0 1 0\n}\n" + "}\n" * len(names)
    text += "MOTION\nFrames: 1\nFrame Time: 0.1\n" + " ".join(["0"] * len(names)) + "\n"
    path = tmp_path / "bones.bvh"
    path.write_text(text)
    with pytest.raises(InputError) as raised:
        read_bvh(path)
    assert "bone31... (40 in all)" in raised.value.problem
    assert "bone32" not in raised.value.problem
