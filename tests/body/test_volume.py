"""Eq 3-5 (micro cuboids) on known shapes, and the virtual depth cameras."""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.body.point_cloud import (
    BodyAxes,
    body_thickness_m,
    grid_cuboid_volumes_m3,
    grid_from_point_clouds,
    link_volumes_m3,
    micro_cuboid_volumes_m3,
    total_volume_m3,
    virtual_depth_camera_clouds,
)
from styleteleop.capture.frame import OperatorFrame
from styleteleop.capture.joints import Joint

IDENTITY_AXES = BodyAxes(np.zeros(3), np.eye(3))  # body frame = world: forward X, left Y, up Z


def test_eq3_thickness_and_eq4_cuboid_by_hand() -> None:
    assert body_thickness_m(np.array([0.1, 0.2, 0.3]), np.array([-0.1, 0.2, 0.3])) == pytest.approx(
        0.2
    )
    lateral = np.array([[0.0, 0.1, 0.3], [0.0, 0.1, 0.3]])
    vertical = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]])
    thickness = np.array([[1.0, 2.0, np.nan], [1.0, 1.0, 1.0]])
    # widths 0.1, 0.2, 0.2 (last repeats); heights 0.5, 0.5 (last row repeats).
    expected = np.array([[0.05, 0.2, 0.0], [0.05, 0.1, 0.1]])
    np.testing.assert_allclose(micro_cuboid_volumes_m3(lateral, vertical, thickness), expected)
    assert total_volume_m3(expected) == pytest.approx(0.5)


def _camera_samples(cell_m, lateral_range, vertical_range, depth_of):
    """Front and back points of a shape seen by two depth cameras along X: an organised grid
    of rays (one per pixel, as a depth camera gives), offset from the shape's edges."""
    lateral, vertical = np.meshgrid(
        np.arange(lateral_range[0] - 0.0037, lateral_range[1] + cell_m, cell_m),
        np.arange(vertical_range[0] - 0.0061, vertical_range[1] + cell_m, cell_m),
    )
    inside = (
        (lateral >= lateral_range[0]) & (lateral <= lateral_range[1])
        & (vertical >= vertical_range[0]) & (vertical <= vertical_range[1])
    )  # fmt: skip
    front_depth, back_depth = depth_of(lateral[inside])
    hit = np.isfinite(front_depth)
    lateral, vertical = lateral[inside][hit], vertical[inside][hit]
    front = np.stack([front_depth[hit], lateral, vertical], 1)
    back = np.stack([back_depth[hit], lateral, vertical], 1)
    return front, back


def test_recovers_volume_of_a_box_within_2_percent() -> None:
    # 0.23 x 0.31 x 0.57 m box (lateral, sagittal, vertical); the cameras see its faces.
    front, back = _camera_samples(
        0.01, (-0.113, 0.117), (0.404, 0.974),
        lambda y: (np.full_like(y, 0.2), np.full_like(y, 0.2 - 0.31)),
    )  # fmt: skip
    grid = grid_from_point_clouds(front, back, IDENTITY_AXES, cell_size_m=0.01)
    volume = total_volume_m3(grid_cuboid_volumes_m3(grid))
    assert volume == pytest.approx(0.23 * 0.31 * 0.57, rel=0.02)


def test_recovers_volume_of_a_cylinder_within_2_percent() -> None:
    radius, height = 0.12, 0.6  # standing cylinder, axis vertical

    def depth(y):
        half = np.sqrt(np.where(np.abs(y) <= radius, radius**2 - y**2, np.nan))
        return half, -half

    front, back = _camera_samples(0.01, (-radius, radius), (0.0, height), depth)
    grid = grid_from_point_clouds(front, back, IDENTITY_AXES, cell_size_m=0.01)
    volume = total_volume_m3(grid_cuboid_volumes_m3(grid))
    assert volume == pytest.approx(np.pi * radius**2 * height, rel=0.02)


def test_virtual_cameras_recover_capsule_volumes_and_split_them_at_the_joints(
    tpose: OperatorFrame,
) -> None:
    # Only the two forearms drawn, in a T-pose: the cuboids sum to the two capsules, and the
    # nearest-segment rule gives the forearm link its cylinder, the end caps going to the
    # collinear upper arm and hand (their segments are nearer); up to one cell per boundary.
    cell_m, radius_m = 0.005, 0.04
    radii = {"right_elbow": radius_m, "left_elbow": radius_m}
    front, back = virtual_depth_camera_clouds(tpose, radii, cell_size_m=cell_m)
    axes = BodyAxes.from_frame(tpose)
    grid = grid_from_point_clouds(front, back, axes, cell_m)
    positions = tpose.positions_in_world_m
    length_m = np.linalg.norm(positions[Joint.WRIST_RIGHT] - positions[Joint.ELBOW_RIGHT])
    cylinder_m3 = np.pi * radius_m**2 * length_m
    capsule_m3 = cylinder_m3 + 4.0 / 3.0 * np.pi * radius_m**3
    assert total_volume_m3(grid_cuboid_volumes_m3(grid)) == pytest.approx(2 * capsule_m3, rel=0.02)
    volumes = link_volumes_m3(grid, tpose, axes)
    for name in radii:
        assert volumes[name] == pytest.approx(cylinder_m3, rel=2 * cell_m / length_m)
    assert volumes["root"] == 0.0 and volumes["right_hip"] == 0.0


def test_front_cloud_is_in_front_of_back_cloud_in_a_turned_body(
    tpose: OperatorFrame, capsule_radii_m: dict[str, float]
) -> None:
    # Turn the T-pose 90 degrees about Z: the cameras follow the body frame.
    frame = tpose
    turned = frame.positions_in_world_m @ np.array(
        [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    )
    turned_frame = OperatorFrame(0.0, turned, frame.confidence)
    front, back = virtual_depth_camera_clouds(turned_frame, capsule_radii_m)
    front_plain, back_plain = virtual_depth_camera_clouds(frame, capsule_radii_m)
    axes = BodyAxes.from_frame(turned_frame)
    assert np.all(axes.to_body(front)[:, 0] >= axes.to_body(back)[:, 0])
    # Same body, same volume whichever way it faces.
    v_turned = total_volume_m3(grid_cuboid_volumes_m3(grid_from_point_clouds(front, back, axes)))
    plain_axes = BodyAxes.from_frame(frame)
    v_plain = total_volume_m3(
        grid_cuboid_volumes_m3(grid_from_point_clouds(front_plain, back_plain, plain_axes))
    )
    assert v_turned == pytest.approx(v_plain, rel=1e-6)


def test_unknown_link_radius_is_refused(tpose: OperatorFrame) -> None:
    with pytest.raises(ValueError, match="valid names"):
        virtual_depth_camera_clouds(tpose, {"pelvis": 0.1})
