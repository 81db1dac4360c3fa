"""Eq 1, 2, 6, the body measurement, Table 2, the PLY reader, and real Kinect frames."""

from __future__ import annotations

import json

import numpy as np
import pytest

from styleteleop.body.links import (
    LINK_NAMES,
    anthropometric_volume_proportions,
    com_position_in_world_m,
    link_lengths_m,
    link_masses_kg,
    measure_link_lengths_m,
    volume_proportions,
)
from styleteleop.body.measurement import PAPER_TABLE2_HUMAN, compare_with_paper_table2, measure_body
from styleteleop.body.ply import read_ply_points
from styleteleop.body.point_cloud import virtual_depth_camera_clouds
from styleteleop.capture.frame import JointConfidence, OperatorFrame
from styleteleop.capture.joints import JOINT_COUNT, Joint
from styleteleop.errors import InputError


def _frame(positions: np.ndarray, t_s: float = 0.0) -> OperatorFrame:
    return OperatorFrame(t_s, positions, np.full(JOINT_COUNT, JointConfidence.HIGH))


def test_eq1_link_length_by_hand() -> None:
    positions = np.zeros((JOINT_COUNT, 3))
    positions[Joint.KNEE_RIGHT] = (0.0, 0.3, -0.4)
    assert link_lengths_m(_frame(positions))["right_hip"] == pytest.approx(0.5)


def test_lengths_are_the_median_of_the_first_second(tpose: OperatorFrame) -> None:
    rng = np.random.default_rng(2)
    frames = [
        _frame(tpose.positions_in_world_m + rng.normal(0, 0.005, (JOINT_COUNT, 3)), t / 30)
        for t in range(60)
    ]
    outlier = tpose.positions_in_world_m.copy()
    outlier[Joint.KNEE_LEFT] += (0.0, 0.0, -0.5)  # one wild frame inside the window
    frames[5] = _frame(outlier, 5 / 30)
    late = tpose.positions_in_world_m.copy()
    late[Joint.KNEE_RIGHT] += (0.0, 0.0, -0.3)
    frames[50] = _frame(late, 50 / 30)  # after the first second: ignored
    lengths = measure_link_lengths_m(frames)
    exact = link_lengths_m(tpose)
    for name in ("left_hip", "left_knee", "right_hip", "right_knee"):
        assert lengths[name] == pytest.approx(exact[name], abs=0.005)


def test_untracked_required_link_is_an_input_error_and_hands_are_optional(
    tpose: OperatorFrame,
) -> None:
    positions = tpose.positions_in_world_m.copy()
    positions[[Joint.HAND_LEFT, Joint.HAND_RIGHT]] = np.nan
    assert measure_link_lengths_m([_frame(positions)])["left_wrist"] is None
    positions[Joint.KNEE_RIGHT] = np.nan
    with pytest.raises(InputError, match="right_hip .*never tracked"):
        measure_link_lengths_m([_frame(positions)], source="take.json")


def test_eq2_masses_sum_to_the_total_in_proportion_to_volume() -> None:
    proportions = volume_proportions({"a": 1.0, "b": 3.0})
    assert proportions == {"a": 0.25, "b": 0.75}
    masses = link_masses_kg(80.0, proportions)
    assert masses == {"a": 20.0, "b": 60.0}
    fallback = link_masses_kg(62.5, anthropometric_volume_proportions())
    assert sum(fallback.values()) == pytest.approx(62.5)


def test_eq6_com_by_hand() -> None:
    # All joints at the origin but the right knee at x = 1: the right thigh's COM point is at
    # 0.433 (Winter), the right shank's at 1 - 0.433; weights 0.100 and 0.0465.
    positions = np.zeros((JOINT_COUNT, 3))
    positions[Joint.KNEE_RIGHT] = (1.0, 0.0, 0.0)
    com = com_position_in_world_m(_frame(positions), anthropometric_volume_proportions())
    np.testing.assert_allclose(com, [0.100 * 0.433 + 0.0465 * 0.567, 0.0, 0.0], atol=1e-12)
    shifted = com_position_in_world_m(
        _frame(positions + (0.2, -1.0, 3.0)), {n: 1.0 for n in LINK_NAMES}
    )
    unshifted = com_position_in_world_m(_frame(positions), {n: 1.0 for n in LINK_NAMES})
    np.testing.assert_allclose(shifted - unshifted, [0.2, -1.0, 3.0], atol=1e-12)


def test_point_cloud_measurement_of_the_virtual_body(
    tpose: OperatorFrame, capsule_radii_m: dict[str, float]
) -> None:
    front, back = virtual_depth_camera_clouds(tpose, capsule_radii_m)
    body = measure_body([tpose], 75.8, front, back)
    assert body.method == "point-cloud"
    assert sum(body.link_masses_kg.values()) == pytest.approx(75.8)
    assert all(mass > 0 for mass in body.link_masses_kg.values())
    assert body.link_masses_kg["right_hip"] == pytest.approx(
        body.link_masses_kg["left_hip"], rel=1e-6
    )
    report = compare_with_paper_table2(body)
    json.dumps(report)  # the CLI emits it as JSON
    assert [row["link"] for row in report["rows"]] == list(LINK_NAMES)
    with pytest.raises(InputError, match="both"):
        measure_body([tpose], 75.8, front, None)


def test_table2_transcription_matches_the_papers_own_figures() -> None:
    # The paper: torso 13.6 % of the human's mass; 13 links; our total 75.8 kg.
    total = sum(mass for mass, _ in PAPER_TABLE2_HUMAN.values())
    assert total == pytest.approx(75.8)
    assert PAPER_TABLE2_HUMAN["chest"][0] / total == pytest.approx(0.136, abs=5e-4)
    assert len(PAPER_TABLE2_HUMAN) == 13


def test_real_kinect_frames_give_plausible_symmetric_lengths_and_a_squatting_com(
    dev_kinect_files,
) -> None:
    document = json.loads(dev_kinect_files[0].read_text())
    # Azure depth-camera frame (X right, Y down, Z forward, mm) to the world (Z up, m):
    # world = (z, -x, -y) / 1000, a proper rotation; camera 1.0 m above the floor.
    frames = []
    for record in document["frames"]:
        raw = np.array(
            [p if p is not None else [np.nan] * 3 for p in record["bodies"][0]["joint_positions"]],
            dtype=np.float64,
        )
        world = np.stack([raw[:, 2], -raw[:, 0], -raw[:, 1]], axis=1) / 1000.0 + (0, 0, 1.0)
        frames.append(_frame(world, record["timestamp_usec"] * 1e-6))
    lengths = measure_link_lengths_m(frames, source=str(dev_kinect_files[0]))
    assert lengths["right_wrist"] is None  # no hand joints in this source
    for limb in ("hip", "knee", "shoulder", "elbow"):
        right, left = lengths[f"right_{limb}"], lengths[f"left_{limb}"]
        assert 0.15 < right < 0.6 and abs(right - left) < 0.03, (limb, right, left)
    coms = np.array(
        [com_position_in_world_m(f, anthropometric_volume_proportions()) for f in frames]
    )
    assert np.all(np.isfinite(coms))
    assert coms[0, 2] - coms[:, 2].min() > 0.2  # the deep squat lowers the COM


def _write(tmp_path, name, header, body: bytes):
    path = tmp_path / name
    path.write_bytes(header.encode("ascii") + body)
    return path


def test_ply_ascii_and_binary_vertices(tmp_path) -> None:
    points = np.array([[0.1, 0.2, 0.3], [-1.0, 2.5, 1e-3]])
    ascii_header = (
        "ply\nformat ascii 1.0\ncomment made by a test\nelement vertex 2\nproperty float x\n"
        "property float y\nproperty float z\nproperty uchar red\nelement face 0\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    ascii_body = "".join(f"{x} {y} {z} 7\n" for x, y, z in points).encode()
    np.testing.assert_allclose(
        read_ply_points(_write(tmp_path, "a.ply", ascii_header, ascii_body)), points
    )
    for order, tag in (("<", "binary_little_endian"), (">", "binary_big_endian")):
        header = (
            f"ply\nformat {tag} 1.0\nelement camera 1\nproperty double fx\n"
            "element vertex 2\nproperty double z\nproperty float y\nproperty float x\nend_header\n"
        )
        dtype = np.dtype([("z", order + "f8"), ("y", order + "f4"), ("x", order + "f4")])
        table = np.zeros(2, dtype)
        table["x"], table["y"], table["z"] = points.T
        body = np.array([500.0], order + "f8").tobytes() + table.tobytes()
        read = read_ply_points(_write(tmp_path, f"{tag}.ply", header, body))
        np.testing.assert_allclose(read, points, rtol=1e-6)


@pytest.mark.parametrize(
    ("header", "body", "message"),
    [
        ("not a ply\n", b"", "not a PLY"),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n",
            b"1\n",
            "no property y, z",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n",
            b"1 2 3\n",
            "1 of 2 vertices",
        ),
        (
            "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\n"
            "property float y\nproperty float z\nend_header\n",
            b"\x00" * 13,
            "ends before",
        ),
        (
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n",
            b"1 two 3\n",
            "not numbers",
        ),
    ],
)
def test_bad_ply_is_an_input_error(tmp_path, header, body, message) -> None:
    with pytest.raises(InputError, match=message) as caught:
        read_ply_points(_write(tmp_path, "bad.ply", header, body))
    assert "bad.ply" in str(caught.value)
