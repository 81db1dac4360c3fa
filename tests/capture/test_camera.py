"""Camera pose, depth-camera <-> world conversions and the floor fit from the feet."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.capture.camera import (
    CameraPose,
    FloorFitConfig,
    camera_orientations_wxyz_to_world_xyzw,
    camera_positions_to_world,
    estimate_camera_pose_from_feet,
    stance_foot_positions_in_camera,
    world_from_camera_rotation,
    world_orientations_xyzw_to_camera_wxyz,
    world_positions_to_camera,
)
from styleteleop.capture.joints import JOINT_COUNT, Joint

# Body-frame offsets [m] of the joints the floor fit uses (x forward, y left, z up, origin on
# the floor between the feet); every other joint sits at the pelvis.
_STANDING_OFFSETS_M = {
    Joint.PELVIS: (0.0, 0.0, 0.95),
    Joint.NECK: (0.0, 0.0, 1.45),
    Joint.HEAD: (0.0, 0.0, 1.60),
    Joint.ANKLE_LEFT: (0.0, 0.12, 0.09),
    Joint.ANKLE_RIGHT: (0.0, -0.12, 0.09),
    Joint.FOOT_LEFT: (0.13, 0.13, FloorFitConfig().foot_joint_height_m),
    Joint.FOOT_RIGHT: (0.13, -0.13, FloorFitConfig().foot_joint_height_m),
}


def standing_skeleton_in_world(feet_at_m, heading_rad, lean_deg=0.0) -> np.ndarray:
    """(32, 3) world positions of an operator standing at ``feet_at_m`` (x, y), facing
    ``heading_rad``, the body above the ankles leaning ``lean_deg`` forward."""
    skeleton = np.tile(_STANDING_OFFSETS_M[Joint.PELVIS], (JOINT_COUNT, 1)).astype(float)
    for joint, offset in _STANDING_OFFSETS_M.items():
        skeleton[joint] = offset
    above_ankles = np.ones(JOINT_COUNT, bool)
    above_ankles[[Joint.ANKLE_LEFT, Joint.ANKLE_RIGHT, Joint.FOOT_LEFT, Joint.FOOT_RIGHT]] = False
    lean = Rotation.from_euler("y", lean_deg, degrees=True)
    skeleton[above_ankles] = lean.apply(skeleton[above_ankles])
    heading = Rotation.from_euler("z", heading_rad)
    return heading.apply(skeleton) + [feet_at_m[0], feet_at_m[1], 0.0]


def test_level_camera_maps_axes_as_documented():
    camera = CameraPose(height_m=1.2)
    right_down_forward_in_camera = np.array(
        [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.3, -0.2, 2.5]]
    )
    expected = np.array([[0, -1.0, 1.2], [0, 0, 0.2], [1.0, 0, 1.2], [2.5, -0.3, 1.4]])
    np.testing.assert_allclose(
        camera_positions_to_world(right_down_forward_in_camera, camera), expected, atol=1e-12
    )


def test_pitch_looks_down_and_roll_lowers_the_right_side():
    pitched = CameraPose(height_m=1.5, pitch_deg=30.0)
    on_axis = camera_positions_to_world(np.array([0.0, 0.0, 2.0]), pitched)
    np.testing.assert_allclose(on_axis, [2.0 * np.cos(np.pi / 6), 0.0, 1.5 - 1.0], atol=1e-12)
    rolled = CameraPose(height_m=1.0, roll_deg=90.0)
    right_of_camera = camera_positions_to_world(np.array([1.0, 0.0, 0.0]), rolled)
    np.testing.assert_allclose(right_of_camera, [0.0, 0.0, 0.0], atol=1e-12)


def test_position_and_orientation_round_trips_keep_untracked_rows():
    camera = CameraPose(height_m=1.3, pitch_deg=15.0, roll_deg=-7.0)
    rng = np.random.default_rng(3)
    positions_in_world_m = rng.normal(size=(5, 3))
    positions_in_world_m[2] = np.nan
    back = camera_positions_to_world(
        world_positions_to_camera(positions_in_world_m, camera), camera
    )
    np.testing.assert_allclose(back, positions_in_world_m, atol=1e-12)
    assert np.isnan(back[2]).all()

    orientations_in_world_xyzw = Rotation.random(5, random_state=4).as_quat()
    orientations_in_world_xyzw[1] = np.nan
    in_camera_wxyz = world_orientations_xyzw_to_camera_wxyz(orientations_in_world_xyzw, camera)
    back = camera_orientations_wxyz_to_world_xyzw(in_camera_wxyz, camera)
    assert np.isnan(back[1]).all() and np.isnan(in_camera_wxyz[1]).all()
    valid = [0, 2, 3, 4]
    dots = np.abs(np.sum(back[valid] * orientations_in_world_xyzw[valid], axis=1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-12)


def test_orientation_is_a_change_of_basis_with_wxyz_reordered():
    camera = CameraPose(height_m=1.0, pitch_deg=20.0, roll_deg=10.0)
    # A joint frame 90 deg about the camera's Y (down) axis, in the SDK's [w, x, y, z].
    half = np.sqrt(0.5)
    joint_in_camera_wxyz = np.array([[half, 0.0, half, 0.0]])
    world = camera_orientations_wxyz_to_world_xyzw(joint_in_camera_wxyz, camera)[0]
    expected = world_from_camera_rotation(camera) * Rotation.from_euler("y", 90, degrees=True)
    np.testing.assert_allclose(
        Rotation.from_quat(world).as_matrix(), expected.as_matrix(), atol=1e-12
    )


@pytest.mark.parametrize(
    "fields",
    [
        {"height_m": 0.0},
        {"height_m": -1.0},
        {"pitch_deg": 90.0},
        {"roll_deg": 181.0},
        {"height_m": float("nan")},
        {"pitch_deg": "5"},
    ],
)
def test_camera_pose_rejects_bad_values(fields):
    with pytest.raises(ValueError, match="CameraPose"):
        CameraPose(**fields)


def test_camera_pose_dict_round_trip_and_rejects_unknown_keys():
    camera = CameraPose(1.1, 3.0, -2.0)
    assert CameraPose.from_dict(json.loads(json.dumps(camera.to_dict()))) == camera
    with pytest.raises(ValueError, match="keys"):
        CameraPose.from_dict({"height_m": 1.0, "pitch_deg": 0.0, "yaw_deg": 0.0})


def _seen_by(camera, skeletons_in_world_m, noise_m, seed):
    rng = np.random.default_rng(seed)
    in_camera = world_positions_to_camera(np.asarray(skeletons_in_world_m), camera)
    return in_camera + rng.normal(scale=noise_m, size=in_camera.shape)


def test_floor_fit_recovers_a_tilted_camera_from_a_still_operator():
    truth = CameraPose(height_m=1.3, pitch_deg=15.0, roll_deg=5.0)
    still = [standing_skeleton_in_world((2.6, 0.2), np.pi)] * 60
    positions_in_camera_m = _seen_by(truth, still, noise_m=0.005, seed=1)
    estimate = estimate_camera_pose_from_feet(positions_in_camera_m, np.arange(60) / 30.0)
    assert estimate.pitch_deg == pytest.approx(truth.pitch_deg, abs=1.0)
    assert estimate.roll_deg == pytest.approx(truth.roll_deg, abs=1.0)
    assert estimate.height_m == pytest.approx(truth.height_m, abs=0.02)


def test_floor_fit_trusts_feet_that_cover_an_area_over_a_leaning_posture():
    """A leaning operator who steps about: the feet span the floor and outweigh the posture
    prior (a 6 deg lean would otherwise read as 6 deg of pitch)."""
    truth = CameraPose(height_m=1.3, pitch_deg=15.0, roll_deg=5.0)
    spots = [(x, y) for x in (2.0, 2.6, 3.2) for y in (-0.6, 0.0, 0.6)]
    skeletons = [
        standing_skeleton_in_world(spot, np.pi, lean_deg=6.0) for spot in spots for _ in range(20)
    ]
    times_s = np.arange(len(skeletons)) / 30.0
    positions_in_camera_m = _seen_by(truth, skeletons, noise_m=0.005, seed=2)
    estimate = estimate_camera_pose_from_feet(positions_in_camera_m, times_s)
    assert estimate.pitch_deg == pytest.approx(truth.pitch_deg, abs=1.0)
    assert estimate.roll_deg == pytest.approx(truth.roll_deg, abs=1.0)
    assert estimate.height_m == pytest.approx(truth.height_m, abs=0.02)


def test_floor_fit_refuses_feet_that_never_stand_still():
    truth = CameraPose(height_m=1.0)
    skeletons = [standing_skeleton_in_world((2.0 + 0.05 * i, 0.0), np.pi) for i in range(30)]
    positions_in_camera_m = _seen_by(truth, skeletons, noise_m=0.0, seed=0)
    with pytest.raises(ValueError, match="stance"):
        estimate_camera_pose_from_feet(positions_in_camera_m, np.arange(30) / 30.0)  # 1.5 m/s


def _real_squat_in_camera(path):
    document = json.loads(path.read_text())
    rows = [
        [
            [np.nan] * 3 if joint is None else joint
            for joint in frame["bodies"][0]["joint_positions"]
        ]
        for frame in document["frames"]
    ]
    times_s = np.array([frame["timestamp_usec"] for frame in document["frames"]]) / 1e6
    return np.array(rows, dtype=float) / 1000.0, times_s


def test_foot_joint_height_assumption_matches_the_real_squat(dev_kinect_files):
    """The FOOT joint's stance height above the floor, measured where the camera is known
    (level, 1.0 m): the median of the stance samples the estimator itself selects."""
    known = CameraPose(height_m=1.0)
    positions_in_camera_m, times_s = _real_squat_in_camera(dev_kinect_files[0])
    up_in_camera = world_from_camera_rotation(known).inv().apply([0.0, 0.0, 1.0])
    stance = stance_foot_positions_in_camera(
        positions_in_camera_m, times_s, up_in_camera, FloorFitConfig()
    )
    measured_m = np.median(camera_positions_to_world(stance, known)[:, 2])
    assert len(stance) >= 40
    assert measured_m == pytest.approx(FloorFitConfig().foot_joint_height_m, abs=0.005)


def test_floor_fit_finds_the_real_squat_camera_level_at_one_metre(dev_kinect_files):
    positions_in_camera_m, times_s = _real_squat_in_camera(dev_kinect_files[0])
    estimate = estimate_camera_pose_from_feet(positions_in_camera_m, times_s)
    assert abs(estimate.pitch_deg) < 2.0
    assert abs(estimate.roll_deg) < 2.0
    assert estimate.height_m == pytest.approx(1.0, abs=0.03)
