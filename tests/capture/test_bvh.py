"""BVH reader: real files, synthetic skeletons of every naming, FK by hand, bad input by line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from styleteleop.capture.bvh import (
    LENGTH_UNITS_M,
    forward_kinematics,
    parse_bvh,
    read_bvh,
)
from styleteleop.capture.bvh_skeletons import normalised_joint_name
from styleteleop.capture.frame import JointConfidence
from styleteleop.capture.joints import REQUIRED_JOINTS, Joint
from styleteleop.errors import InputError

# --- hand-written rotation matrices (column vectors), independent of scipy ---------------


def _matrix(axis: str, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    return {
        "X": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "Y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "Z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis]


def _chain_bvh(order: str, angles: tuple[float, float, float], child_channels: str = "") -> str:
    """Root at (1, 2, 3) rotated by `angles` in channel `order`; child at OFFSET (1, 0, 0)."""
    rotation_channels = " ".join(f"{axis}rotation" for axis in order)
    child = f"CHANNELS {len(child_channels.split())} {child_channels}" if child_channels else ""
    child_values = " 0 2 0" if child_channels else ""
    return f"""HIERARCHY
ROOT a
{{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition {rotation_channels}
  JOINT b
  {{
    OFFSET 1 0 0
    {child}
    End Site
    {{
      OFFSET 0 0 1
    }}
  }}
}}
MOTION
Frames: 1
Frame Time: 0.1
1 2 3 {" ".join(str(a) for a in angles)}{child_values}
"""


@pytest.mark.parametrize(
    ("order", "angles", "expected_child"),
    [
        # Rz(90) Rx(90) (1,0,0): Rx leaves x alone, Rz takes x to y -> (0, 1, 0).
        ("ZXY", (90, 90, 0), (0, 1, 0)),
        # Rx(90) Ry(90) (1,0,0): Ry takes x to -z, Rx takes -z to +y -> (0, 1, 0).
        ("XYZ", (90, 90, 0), (0, 1, 0)),
        # Ry(90) Rx(90) (1,0,0): Rx leaves x alone, Ry takes x to -z -> (0, 0, -1).
        ("YXZ", (90, 90, 0), (0, 0, -1)),
    ],
)
def test_rotation_channels_compose_intrinsically_in_file_order(order, angles, expected_child):
    clip = parse_bvh(_chain_bvh(order, angles), "chain.bvh")
    pose = forward_kinematics(clip.joints, clip.motion)
    np.testing.assert_allclose(pose.positions[0, 0], [1, 2, 3])
    np.testing.assert_allclose(pose.positions[0, 1], np.add([1, 2, 3], expected_child), atol=1e-12)


@pytest.mark.parametrize("order", ["ZXY", "XYZ", "YXZ", "ZYX"])
def test_forward_kinematics_matches_matrix_product(order):
    angles = (30.0, -50.0, 70.0)
    clip = parse_bvh(_chain_bvh(order, angles), "chain.bvh")
    pose = forward_kinematics(clip.joints, clip.motion)
    rotation = np.linalg.multi_dot(
        [_matrix(axis, a) for axis, a in zip(order, angles, strict=True)]
    )
    np.testing.assert_allclose(pose.positions[0, 1], [1, 2, 3] + rotation @ [1, 0, 0], atol=1e-12)
    # End Site (0, 0, 1) in b's frame, which has a's rotation (b has no channels).
    np.testing.assert_allclose(
        pose.end_site_positions[0, 1], pose.positions[0, 1] + rotation @ [0, 0, 1], atol=1e-12
    )


def test_position_channels_on_a_child_replace_its_offset():
    text = _chain_bvh("ZXY", (90, 0, 0), "Xposition Yposition Zposition")
    clip = parse_bvh(text, "chain.bvh")
    pose = forward_kinematics(clip.joints, clip.motion)
    # Child translation (0, 2, 0) instead of OFFSET (1, 0, 0); Rz(90) takes it to (-2, 0, 0).
    np.testing.assert_allclose(pose.positions[0, 1], [1 - 2, 2, 3], atol=1e-12)


# --- synthetic human skeletons -----------------------------------------------------------

# Rest pose of a 1.7 m person, metres, Y up, facing +Z, left = +X: (role, offset, children).
_LEFT_ARM = (
    "clav",
    (0.05, 0.15, 0),
    [("shoulder", (0.12, 0, 0), [("elbow", (0.28, 0, 0), [("wrist", (0.25, 0, 0), [])])])],
)
_LEFT_LEG = (
    "hip",
    (0.09, -0.05, 0),
    [("knee", (0, -0.42, 0), [("ankle", (0, -0.42, 0), [("toe", (0, -0.04, 0.12), [])])])],
)


def _sided(node, side: str):
    role, (x, y, z), children = node
    sign = 1 if side == "L" else -1
    return (role + side, (sign * x, y, z), [_sided(child, side) for child in children])


_TEMPLATE = (
    "pelvis",
    (0, 0.95, 0),
    [
        ("navel", (0, 0.10, 0), [
            ("chest", (0, 0.20, 0), [
                ("neck", (0, 0.20, 0), [("head", (0, 0.12, 0), [])]),
                _sided(_LEFT_ARM, "L"),
                _sided(_LEFT_ARM, "R"),
            ]),
        ]),
        _sided(_LEFT_LEG, "L"),
        _sided(_LEFT_LEG, "R"),
    ],
)  # fmt: skip

_ROLE_OF_JOINT = {
    Joint.PELVIS: "pelvis", Joint.SPINE_NAVEL: "navel", Joint.SPINE_CHEST: "chest",
    Joint.NECK: "neck", Joint.HEAD: "head",
    **{Joint[f"{part}_{side}"]: f"{role}{side[0]}"
       for side in ("LEFT", "RIGHT")
       for part, role in (("CLAVICLE", "clav"), ("SHOULDER", "shoulder"), ("ELBOW", "elbow"),
                          ("WRIST", "wrist"), ("HIP", "hip"), ("KNEE", "knee"),
                          ("ANKLE", "ankle"), ("FOOT", "toe"))},
}  # fmt: skip


def _names(pelvis, navel, chest, neck, head, clav, shoulder, elbow, wrist, hip, knee, ankle, toe):
    """Role -> BVH name; sided names given with '{s}' for the side letter/word."""
    centre = {"pelvis": pelvis, "navel": navel, "chest": chest, "neck": neck, "head": head}
    sided = {"clav": clav, "shoulder": shoulder, "elbow": elbow, "wrist": wrist, "hip": hip,
             "knee": knee, "ankle": ankle, "toe": toe}  # fmt: skip
    names = dict(centre)
    for role, pattern in sided.items():
        for side, (letter, word) in {"L": ("l", "Left"), "R": ("r", "Right")}.items():
            names[role + side] = pattern.format(s=letter, S=word, u=letter.upper())
    return names


NAMINGS = {
    "daz": _names("hip", "abdomen", "chest", "neck", "head", "{s}Collar", "{s}Shldr",
                  "{s}ForeArm", "{s}Hand", "{s}Thigh", "{s}Shin", "{s}Foot", "{s}Toe"),
    "asf": _names("root", "lowerback", "thorax", "lowerneck", "head", "{s}clavicle", "{s}humerus",
                  "{s}radius", "{s}wrist", "{s}femur", "{s}tibia", "{s}foot", "{s}toes"),
    "mixamo": _names("mixamorig:Hips", "mixamorig:Spine1", "mixamorig:Spine2", "mixamorig:Neck",
                     "mixamorig:Head", "mixamorig:{S}Shoulder", "mixamorig:{S}Arm",
                     "mixamorig:{S}ForeArm", "mixamorig:{S}Hand", "mixamorig:{S}UpLeg",
                     "mixamorig:{S}Leg", "mixamorig:{S}Foot", "mixamorig:{S}ToeBase"),
    "bandai": _names("Hips", "Spine", "Chest", "Neck", "Head", "Shoulder_{u}", "UpperArm_{u}",
                     "LowerArm_{u}", "Hand_{u}", "UpperLeg_{u}", "LowerLeg_{u}", "Foot_{u}",
                     "Toes_{u}"),
}  # fmt: skip

_ORDERS = ("ZXY", "XYZ", "YXZ")


def _yup_to_zup_file(offset):
    """Same rest pose written by a Z-up tool: (x, y, z) Y-up -> (x, -z, y) Z-up."""
    x, y, z = offset
    return (x, -z, y)


def _file_offset(offset_yup_m, up: str, units_per_m: float) -> np.ndarray:
    offset = offset_yup_m if up == "y" else _yup_to_zup_file(offset_yup_m)
    return np.array(offset, dtype=float) * units_per_m


def human_bvh(
    names, *, units_per_m=100.0, up="y", yaw_deg=(0.0, 90.0), six_channels=False, end_sites_m=None
):
    """A BVH of the template skeleton: one frame per root yaw (about the up axis), other joints
    at zero rotation; each joint's rotation channels in a different order (ZXY, XYZ, YXZ).
    End Sites are at zero offset unless `end_sites_m` (role -> Y-up offset [m]) says otherwise."""
    end_sites_m = end_sites_m or {}
    lines, columns, values = ["HIERARCHY"], [], []

    def write(node, depth, offset_so_far):
        role, offset, children = node
        offset = np.add(offset_so_far, offset)
        name = names.get(role)
        if name is None:  # skeleton without this joint: its children hang from the parent
            for child in children:
                write(child, depth, offset)
            return
        file_offset = _file_offset(offset, up, units_per_m)
        pad = "  " * depth
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {' '.join(f'{v:.6f}' for v in file_offset)}")
        order = _ORDERS[len(columns) % 3]
        has_position = depth == 0 or six_channels
        channels = (["Xposition", "Yposition", "Zposition"] if has_position else []) + [
            f"{axis}rotation" for axis in order
        ]
        lines.append(f"{pad}  CHANNELS {len(channels)} {' '.join(channels)}")
        columns.append((depth == 0, has_position, order, file_offset))
        line_count = len(lines)
        for child in children:
            write(child, depth + 1, (0, 0, 0))
        if len(lines) == line_count:  # no child joint written: the chain ends here
            end = _file_offset(end_sites_m.get(role, (0, 0, 0)), up, units_per_m)
            end_line = f"{pad}    OFFSET {' '.join(f'{v:.6f}' for v in end)}"
            lines.extend([f"{pad}  End Site", pad + "  {", end_line, pad + "  }"])
        lines.append(pad + "}")

    write(_TEMPLATE, 0, (0, 0, 0))
    up_axis = "Y" if up == "y" else "Z"
    for yaw in yaw_deg:
        row = []
        for is_root, has_position, order, file_offset in columns:
            if has_position:
                row += list(file_offset)
            row += [yaw if (is_root and axis == up_axis) else 0.0 for axis in order]
        values.append(" ".join(f"{v:.6f}" for v in row))
    lines += ["MOTION", f"Frames: {len(values)}", "Frame Time: 0.0333333", *values]
    return "\n".join(lines) + "\n"


def _write(tmp_path: Path, text: str, name: str = "clip.bvh") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# Hand-computed world positions [m] (Z up; Y-up file (x, y, z) -> world (x, -z, y)).
# Frame 0, rest: cumulative template offsets. Frame 1, root yaw +90 deg about up: a file-Y-up
# vector (x, y, z) turns to (z, y, -x), i.e. world (x, y) -> (-y, x).
EXPECTED_REST_M = {
    Joint.PELVIS: (0, 0, 0.95),
    Joint.HEAD: (0, 0, 1.57),
    Joint.WRIST_LEFT: (0.70, 0, 1.40),
    Joint.WRIST_RIGHT: (-0.70, 0, 1.40),
    Joint.ANKLE_LEFT: (0.09, 0, 0.06),
    Joint.FOOT_LEFT: (0.09, -0.12, 0.02),
}
EXPECTED_YAWED_M = {
    Joint.PELVIS: (0, 0, 0.95),
    Joint.HEAD: (0, 0, 1.57),
    Joint.WRIST_LEFT: (0, 0.70, 1.40),
    Joint.WRIST_RIGHT: (0, -0.70, 1.40),
    Joint.ANKLE_LEFT: (0, 0.09, 0.06),
    Joint.FOOT_LEFT: (0.12, 0.09, 0.02),
}


def _assert_expected_positions(recording):
    for frame, expected in zip(recording.frames, (EXPECTED_REST_M, EXPECTED_YAWED_M), strict=True):
        for joint, position in expected.items():
            np.testing.assert_allclose(
                frame.position(joint), position, atol=1e-6, err_msg=joint.name
            )


@pytest.mark.parametrize("naming", sorted(NAMINGS))
def test_every_naming_maps_every_body_joint_and_gives_hand_computed_positions(tmp_path, naming):
    names = NAMINGS[naming]
    recording = read_bvh(_write(tmp_path, human_bvh(names)))
    expected_map = {joint.name: names[role] for joint, role in _ROLE_OF_JOINT.items()}
    assert recording.metadata["joint_map"] == expected_map
    assert recording.metadata["derived_joints"] == {}
    assert recording.metadata["length_unit"] == "cm"
    assert recording.metadata["up_axis"] == "y"
    _assert_expected_positions(recording)
    frame = recording.frames[0]
    tracked = {Joint(i) for i in np.flatnonzero(frame.tracked)}
    assert tracked == set(_ROLE_OF_JOINT)
    assert np.all(frame.confidence[list(tracked)] == JointConfidence.MEDIUM)
    untracked = sorted(set(Joint) - tracked)
    assert np.all(frame.confidence[untracked] == JointConfidence.NONE)
    assert np.all(np.isnan(frame.positions_in_world_m[untracked]))
    assert np.all(np.isnan(frame.orientations_in_world_xyzw[untracked]))


def test_orientations_are_joint_frames_in_the_z_up_world(tmp_path):
    recording = read_bvh(_write(tmp_path, human_bvh(NAMINGS["daz"])))
    # Rest: every BVH joint frame is the file frame; in the Z-up world that is Rx(+90 deg).
    half = np.sqrt(0.5)
    np.testing.assert_allclose(
        recording.frames[0].orientations_in_world_xyzw[Joint.PELVIS], [half, 0, 0, half]
    )
    # Yawed: Rx(90) Ry(90); its x axis is file (0, 0, -1) = world (0, 1, 0).
    from scipy.spatial.transform import Rotation

    pelvis = Rotation.from_quat(recording.frames[1].orientations_in_world_xyzw[Joint.PELVIS])
    np.testing.assert_allclose(pelvis.apply([1, 0, 0]), [0, 1, 0], atol=1e-9)


def test_z_up_millimetres_and_position_channels_everywhere_read_the_same(tmp_path):
    names = NAMINGS["asf"]
    recording = read_bvh(
        _write(tmp_path, human_bvh(names, units_per_m=1000.0, up="z", six_channels=True))
    )
    assert recording.metadata["length_unit"] == "mm"
    assert recording.metadata["scale_m_per_unit"] == pytest.approx(0.001)
    assert recording.metadata["up_axis"] == "z"
    _assert_expected_positions(recording)


def test_unit_and_up_axis_overrides(tmp_path):
    path = _write(tmp_path, human_bvh(NAMINGS["mixamo"], units_per_m=1.0))
    assert read_bvh(path).metadata["length_unit"] == "m"
    recording = read_bvh(path, scale_m_per_unit=2.0, up_axis="Y")
    assert recording.metadata["scale_source"] == "option"
    assert recording.metadata["up_axis_source"] == "option"
    np.testing.assert_allclose(
        recording.frames[0].position(Joint.HEAD), (0, 0, 2 * 1.57), atol=1e-12
    )
    with pytest.raises(InputError, match="up_axis"):
        read_bvh(path, up_axis="x")
    with pytest.raises(InputError, match="scale_m_per_unit"):
        read_bvh(path, scale_m_per_unit=0.0)


@pytest.mark.parametrize(("unit", "units_per_m"), [("inch", 1 / 0.0254), ("cmu", 0.45 / 0.0254)])
def test_inch_and_cmu_units_are_told_apart(tmp_path, unit, units_per_m):
    path = _write(tmp_path, human_bvh(NAMINGS["bandai"], units_per_m=units_per_m))
    recording = read_bvh(path)
    assert recording.metadata["length_unit"] == unit
    assert recording.metadata["scale_m_per_unit"] == pytest.approx(LENGTH_UNITS_M[unit])
    _assert_expected_positions(recording)


def test_one_spine_bone_derives_the_navel_and_no_collar_derives_the_clavicles(tmp_path):
    names = {**NAMINGS["daz"], "navel": None, "clavL": None, "clavR": None}
    recording = read_bvh(_write(tmp_path, human_bvh(names)))
    derived = recording.metadata["derived_joints"]
    assert derived == {
        "SPINE_NAVEL": "midpoint of PELVIS and SPINE_CHEST",
        "CLAVICLE_LEFT": "midpoint of NECK and SHOULDER_LEFT",
        "CLAVICLE_RIGHT": "midpoint of NECK and SHOULDER_RIGHT",
    }
    frame = recording.frames[1]
    np.testing.assert_allclose(
        frame.position(Joint.SPINE_NAVEL), (0, 0, (0.95 + 1.25) / 2), atol=1e-12
    )
    # Neck (0, 0, 1.45), left shoulder yawed to (0, 0.17, 1.40).
    np.testing.assert_allclose(frame.position(Joint.CLAVICLE_LEFT), (0, 0.085, 1.425), atol=1e-9)
    assert frame.confidence[Joint.SPINE_NAVEL] == JointConfidence.MEDIUM


def test_skeleton_without_toes_takes_the_foot_from_the_ankles_end_site(tmp_path):
    toe_m = (0, -0.04, 0.12)
    names = {**NAMINGS["daz"], "toeL": None, "toeR": None}
    text = human_bvh(names, end_sites_m={"ankleL": toe_m, "ankleR": toe_m})
    recording = read_bvh(_write(tmp_path, text))
    assert recording.metadata["derived_joints"]["FOOT_LEFT"] == "End Site of ANKLE_LEFT"
    np.testing.assert_allclose(recording.frames[0].position(Joint.FOOT_LEFT), (0.09, -0.12, 0.02), atol=1e-9)  # fmt: skip


@pytest.mark.parametrize(
    ("name", "key"),
    [
        ("mixamorig:LeftUpLeg", "leftupleg"),
        ("mixamorig_Hips", "hips"),
        ("UpperLeg_L", "upperlegl"),
        ("Bip01 L Thigh", "lthigh"),
        ("joint_Root", "root"),
        ("Left-Fore.Arm", "leftforearm"),
    ],
)
def test_names_normalise_over_case_prefixes_and_separators(name, key):
    assert normalised_joint_name(name) == key


def test_unmappable_skeleton_names_missing_and_found_joints(tmp_path):
    names = {**NAMINGS["daz"], "kneeL": "foo", "kneeR": "bar"}
    with pytest.raises(InputError) as error:
        read_bvh(_write(tmp_path, human_bvh(names)))
    message = str(error.value)
    assert "line 2" in message
    assert "KNEE_LEFT, KNEE_RIGHT" in message
    assert "foo" in message and "lThigh" in message


# --- bad input, by line ------------------------------------------------------------------

VALID = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.1
0 0 0 0 0 0 0 0 0
0 0 0 0 0 0 0 0 0
"""


def _edit(line_number: int, new: str | None) -> str:
    lines = VALID.splitlines()
    if new is None:
        del lines[line_number - 1]
    else:
        lines[line_number - 1] = new
    return "\n".join(lines) + "\n"


def test_valid_minimal_file_parses():
    clip = parse_bvh(VALID, "ok.bvh")
    assert [joint.name for joint in clip.joints] == ["Hips", "Spine"]
    assert clip.motion.shape == (2, 9)
    assert clip.frame_time_s == 0.1


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("", 1, "empty"),
        ("\n  \n", 1, "empty"),
        (_edit(1, "HIERARCHIE"), 1, "expected HIERARCHY"),
        (VALID.split("MOTION")[0], 15, "no MOTION"),
        (_edit(8, "    OFFSET 0 10"), 8, "OFFSET needs 3"),
        (_edit(8, "    OFFSET 0 ten 0"), 8, "OFFSET needs numbers"),
        (_edit(9, "    CHANNELS 3 Zrotation Xrotation"), 9, "says 3 channels but names 2"),
        (_edit(9, "    CHANNELS three"), 9, "CHANNELS needs a count"),
        (
            _edit(9, "    CHANNELS 3 Zrotation Wrotation Yrotation"),
            9,
            "unknown channel 'Wrotation'",
        ),
        (_edit(7, None), 7, "expected '{' to open joint 'Spine'"),
        (_edit(14, None), 14, "ends inside joint 'Hips'"),
        (_edit(10, "    Bone Site"), 10, "unexpected 'Bone'"),
        (_edit(17, "Frames: 3"), 17, "Frames says 3 but 2 motion lines follow"),
        (_edit(17, "Frames: 1"), 17, "Frames says 1 but 2 motion lines follow"),
        (_edit(17, "Frames: many"), 17, "expected 'Frames: <count>'"),
        (_edit(18, "Frame Time: -1"), 18, "Frame Time"),
        (_edit(20, "0 0 0 0 0 0 0 0"), 20, "expected 9 values, got 8"),
        (_edit(20, "0 0 0 0 0 0 0 0 0 0"), 20, "expected 9 values, got 10"),
        (_edit(19, "0 0 0 0 x 0 0 0 0"), 19, "'x' is not a finite number"),
        (_edit(20, "0 0 0 0 nan 0 0 0 0"), 20, "'nan' is not a finite number"),
    ],
)
def test_bad_input_names_file_and_line(tmp_path, text, line, words):
    path = _write(tmp_path, text, "bad.bvh")
    with pytest.raises(InputError) as error:
        read_bvh(path)
    assert error.value.source == str(path)
    assert error.value.place == f"line {line}"
    assert words in error.value.problem


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="cannot read"):
        read_bvh(tmp_path / "absent.bvh")


# --- the shared real recordings ----------------------------------------------------------


@pytest.fixture(scope="module")
def dev_recordings(dev_bvh_files):
    return {path.name: read_bvh(path) for path in dev_bvh_files}


def test_dev_files_have_their_documented_rate_unit_and_axis(dev_recordings):
    for name, recording in dev_recordings.items():
        bandai = name.startswith("dataset-")
        assert recording.format == "bvh"
        assert recording.rate_hz == pytest.approx(30.0 if bandai else 120.0, rel=1e-3), name
        assert recording.metadata["length_unit"] == ("cm" if bandai else "cmu"), name
        assert recording.metadata["up_axis"] == "y", name
        assert recording.timestamps_s[0] == 0.0
        tracked = recording.frames[0].tracked
        assert all(tracked[joint] for joint in REQUIRED_JOINTS), name


def _median_length(positions, a, b):
    return np.linalg.norm(positions[:, a] - positions[:, b], axis=1)


LIMB_BONES = [
    (hip, knee) for hip, knee in ((Joint.HIP_LEFT, Joint.KNEE_LEFT), (Joint.HIP_RIGHT, Joint.KNEE_RIGHT))
] + [
    (Joint.KNEE_LEFT, Joint.ANKLE_LEFT), (Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT),
    (Joint.SHOULDER_LEFT, Joint.ELBOW_LEFT), (Joint.SHOULDER_RIGHT, Joint.ELBOW_RIGHT),
    (Joint.ELBOW_LEFT, Joint.WRIST_LEFT), (Joint.ELBOW_RIGHT, Joint.WRIST_RIGHT),
]  # fmt: skip


def test_dev_files_are_a_plausible_walking_person(dev_recordings):
    for name, recording in dev_recordings.items():
        positions = recording.positions_m()
        # Stature from the recorded leg bones (thigh + shank = 0.491 of stature, Drillis &
        # Contini), over all frames: an independent check of scale and forward kinematics.
        legs = [
            _median_length(positions, hip, knee) + _median_length(positions, knee, ankle)
            for hip, knee, ankle in (
                (Joint.HIP_LEFT, Joint.KNEE_LEFT, Joint.ANKLE_LEFT),
                (Joint.HIP_RIGHT, Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT),
            )
        ]
        stature_m = float(np.median(legs)) / 0.491
        assert 1.4 <= stature_m <= 2.0, (name, stature_m)
        # The head is above the pelvis, which is above the knees, in every frame (Z up).
        z = positions[..., 2]
        assert np.all(z[:, Joint.HEAD] > z[:, Joint.PELVIS] + 0.2), name
        assert np.all(z[:, Joint.PELVIS] > z[:, [Joint.KNEE_LEFT, Joint.KNEE_RIGHT]].max(axis=1)), (
            name
        )
        # Feet on the floor: the lowest foot joint over the clip is within a few cm of z = 0.
        lowest_foot_m = z[:, [Joint.FOOT_LEFT, Joint.FOOT_RIGHT]].min()
        assert abs(lowest_foot_m) < 0.05, (name, lowest_foot_m)
        # Walking speed from the horizontal pelvis displacement.
        pelvis = positions[:, Joint.PELVIS, :2]
        speed_m_per_s = np.linalg.norm(pelvis[-1] - pelvis[0]) / recording.duration_s
        assert 0.3 <= speed_m_per_s <= 2.0, (name, speed_m_per_s)
        # Mocap bones are rigid.
        for a, b in LIMB_BONES:
            lengths = _median_length(positions, a, b)
            assert lengths.min() > 0.15 and np.ptp(lengths) < 1e-3, (name, a.name, b.name)
