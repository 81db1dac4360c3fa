"""Where the body-tracking camera stands, and conversions between its frame and the world frame.

Two conventions meet here, and only here:

- **Depth-camera frame** (Azure Kinect Sensor SDK, ``K4A_CALIBRATION_TYPE_DEPTH``): origin at the
  depth camera's focal point, +X right as seen from the camera, +Y down, +Z forward (the optical
  axis). The SDK's files give positions in millimetres and orientations as ``[w, x, y, z]``; the
  functions below take and return metres, and convert the quaternion order at this edge.
- **World frame** (the project's, DESIGN.md): +Z up, metres, quaternions ``[x, y, z, w]``. It is
  defined from the camera, once: origin on the floor directly below the camera, +X the camera's
  forward axis projected on the floor, +Y left as seen from the camera, +Z up. A level camera
  ``h`` metres above the floor therefore gives ``world = (z_c, -x_c, h - y_c)``.

The camera's attitude relative to level is a pitch about the world Y axis followed by a roll
about the camera's own forward axis; its heading is zero by the definition of world +X.
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from styleteleop.capture.joints import Joint

# Columns are the depth-camera axes (right, down, forward) written in the world axes of a level
# camera: right = -Y, down = -Z, forward = +X. A proper rotation (det = +1).
_WORLD_FROM_LEVEL_CAMERA = np.array(
    [
        [0.0, 0.0, 1.0],
        [-1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
    ]
)


@dataclass(frozen=True)
class CameraPose:
    """The depth camera's place relative to the floor (its heading defines world +X).

    Attributes:
        height_m: height [m] of the depth camera's focal point above the floor, > 0.
        pitch_deg: tilt [deg] of the optical axis below the horizon (positive looks down),
            in (-90, 90).
        roll_deg: rotation [deg] about the optical axis, positive when the camera's right side
            goes down (clockwise as seen from behind the camera), in [-180, 180].
    """

    height_m: float = 1.0
    pitch_deg: float = 0.0
    roll_deg: float = 0.0

    def __post_init__(self) -> None:
        for name in ("height_m", "pitch_deg", "roll_deg"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f"CameraPose.{name} must be a number, got {reprlib.repr(value)}")
            try:
                number = float(value)
            except OverflowError:  # an integer too large for a float (JSON has no limit)
                number = math.inf
            if not math.isfinite(number):
                raise ValueError(f"CameraPose.{name} must be finite, got {reprlib.repr(value)}")
            object.__setattr__(self, name, number)
        if self.height_m <= 0.0:
            raise ValueError(
                f"CameraPose.height_m must be > 0 (above the floor), got {self.height_m}"
            )
        if not -90.0 < self.pitch_deg < 90.0:
            # At +-90 deg the optical axis is vertical and world +X (its floor projection) is
            # undefined.
            raise ValueError(f"CameraPose.pitch_deg must be in (-90, 90), got {self.pitch_deg}")
        if not -180.0 <= self.roll_deg <= 180.0:
            raise ValueError(f"CameraPose.roll_deg must be in [-180, 180], got {self.roll_deg}")

    def to_dict(self) -> dict[str, float]:
        """JSON-serialisable form (recording metadata, the JSON extension key)."""
        return {"height_m": self.height_m, "pitch_deg": self.pitch_deg, "roll_deg": self.roll_deg}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> CameraPose:
        """Inverse of `to_dict`; raises ValueError on missing or unknown keys or bad values."""
        if not isinstance(values, dict):
            raise ValueError(f"a camera pose must be an object, got {type(values).__name__}")
        expected = {"height_m", "pitch_deg", "roll_deg"}
        if set(values) != expected:
            raise ValueError(
                f"a camera pose needs exactly the keys {sorted(expected)}, "
                f"got {reprlib.repr(sorted(values))}"
            )
        return cls(**values)


def _world_from_camera_tilted(pitch_rad: float, roll_rad: float) -> Rotation:
    tilt = Rotation.from_euler("YX", [pitch_rad, roll_rad])
    return tilt * Rotation.from_matrix(_WORLD_FROM_LEVEL_CAMERA)


def world_from_camera_rotation(camera: CameraPose) -> Rotation:
    """Rotation taking depth-camera axes to world axes for a camera with this attitude.

    ``R = R_y(pitch) · R_x(roll) · R_level``: roll about the forward axis of a level camera,
    then pitch about world +Y (positive turns forward towards -Z, i.e. looks down).
    """
    return _world_from_camera_tilted(math.radians(camera.pitch_deg), math.radians(camera.roll_deg))


def camera_positions_to_world(positions_in_camera_m: np.ndarray, camera: CameraPose) -> np.ndarray:
    """(..., 3) depth-camera positions [m] -> world positions [m]; NaN rows stay NaN."""
    positions = np.asarray(positions_in_camera_m, dtype=np.float64)
    world_from_camera = world_from_camera_rotation(camera).as_matrix()
    camera_in_world_m = np.array([0.0, 0.0, camera.height_m])
    return positions @ world_from_camera.T + camera_in_world_m


def world_positions_to_camera(positions_in_world_m: np.ndarray, camera: CameraPose) -> np.ndarray:
    """(..., 3) world positions [m] -> depth-camera positions [m]; inverse of the above."""
    positions = np.asarray(positions_in_world_m, dtype=np.float64)
    world_from_camera = world_from_camera_rotation(camera).as_matrix()
    camera_in_world_m = np.array([0.0, 0.0, camera.height_m])
    return (positions - camera_in_world_m) @ world_from_camera


def _map_finite_quaternions(quaternions: np.ndarray, convert) -> np.ndarray:
    """Apply ``convert`` to the finite, non-zero rows of (..., 4), normalised; the others
    become NaN.

    Rows are scaled by their largest component before normalising, so a quaternion of tiny
    or huge components (1e-200, 1e308) is a rotation like any other: its squared norm would
    underflow to zero or overflow to infinity.
    """
    quaternions = np.asarray(quaternions, dtype=np.float64)
    flat = quaternions.reshape(-1, 4)
    result = np.full_like(flat, np.nan)
    largest = np.max(np.abs(flat), axis=1)
    valid = np.isfinite(flat).all(axis=1) & (largest > 0.0)
    if valid.any():
        scaled = flat[valid] / largest[valid, None]
        result[valid] = convert(scaled / np.linalg.norm(scaled, axis=1, keepdims=True))
    return result.reshape(quaternions.shape)


def camera_orientations_wxyz_to_world_xyzw(
    orientations_in_camera_wxyz: np.ndarray, camera: CameraPose
) -> np.ndarray:
    """(..., 4) joint orientations in the depth-camera frame, SDK order ``[w, x, y, z]`` ->
    world orientations ``[x, y, z, w]`` (scipy/PyBullet order), normalised.

    A change of basis of the reference frame only: ``R_world_joint = R_world_camera ·
    R_camera_joint``. The joint's own local axes keep the SDK's convention (see frame.py).
    Non-finite or zero rows (untracked joints) come back NaN.
    """
    world_from_camera = world_from_camera_rotation(camera)

    def convert(wxyz: np.ndarray) -> np.ndarray:
        camera_from_joint = Rotation.from_quat(wxyz[:, [1, 2, 3, 0]])  # wxyz -> xyzw
        return (world_from_camera * camera_from_joint).as_quat()

    return _map_finite_quaternions(orientations_in_camera_wxyz, convert)


def world_orientations_xyzw_to_camera_wxyz(
    orientations_in_world_xyzw: np.ndarray, camera: CameraPose
) -> np.ndarray:
    """(..., 4) world orientations ``[x, y, z, w]`` -> depth-camera orientations in the SDK's
    ``[w, x, y, z]`` order; inverse of `camera_orientations_wxyz_to_world_xyzw`."""
    camera_from_world = world_from_camera_rotation(camera).inv()

    def convert(xyzw: np.ndarray) -> np.ndarray:
        camera_from_joint = camera_from_world * Rotation.from_quat(xyzw)
        return camera_from_joint.as_quat()[:, [3, 0, 1, 2]]  # xyzw -> wxyz

    return _map_finite_quaternions(orientations_in_world_xyzw, convert)


@dataclass(frozen=True)
class FloorFitConfig:
    """Assumptions and thresholds of `estimate_camera_pose_from_feet`.

    Attributes:
        foot_joint_height_m: height [m] of the FOOT_LEFT/FOOT_RIGHT joint above the floor when
            the foot is in stance: the point assumed to touch the floor is the sole directly
            below the FOOT joint, this far down. Measured on the real squat recording
            (eval/dev/kinect, level camera 1.0 m high): median stance FOOT height 0.034 m
            (the raw samples scatter from -0.02 to 0.11 m); tests/capture/test_camera.py
            re-measures it there.
        max_stance_speed_m_per_s: a foot joint slower than this [m/s] may be in stance.
        stance_height_band_m: and it must be within this height [m] of the lowest foot joint of
            its frame (a slow swing foot at the top of its arc is not in stance).
        contact_cell_m: stance samples are pooled into floor cells of this size [m]; each cell
            counts once (its median), because a foot standing still repeats one biased point,
            not independent evidence about the floor.
        contact_sigma_m: expected scatter [m] of a cell's foot joint about its floor height.
        upright_length_fraction: frames whose ankle-to-neck distance is at least this fraction
            of the recording's longest are the operator standing upright.
        posture_sigma_deg: expected tilt [deg] of an upright operator's ankle-to-neck axis from
            the vertical; a prior that settles the tilt the feet cannot (see the estimator).
        min_stance_samples: fewer stance samples than this is too little to fit a floor.
    """

    foot_joint_height_m: float = 0.034
    max_stance_speed_m_per_s: float = 0.25
    stance_height_band_m: float = 0.05
    contact_cell_m: float = 0.1
    contact_sigma_m: float = 0.02
    upright_length_fraction: float = 0.97
    posture_sigma_deg: float = 3.0
    min_stance_samples: int = 10

    def __post_init__(self) -> None:
        positive = (
            "max_stance_speed_m_per_s",
            "stance_height_band_m",
            "contact_cell_m",
            "contact_sigma_m",
            "posture_sigma_deg",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"FloorFitConfig.{name} must be > 0, got {getattr(self, name)}")
        if not self.foot_joint_height_m >= 0:
            raise ValueError(
                f"FloorFitConfig.foot_joint_height_m must be >= 0, got {self.foot_joint_height_m}"
            )
        if not 0 < self.upright_length_fraction <= 1:
            raise ValueError(
                "FloorFitConfig.upright_length_fraction must be in (0, 1], "
                f"got {self.upright_length_fraction}"
            )
        if self.min_stance_samples < 1:
            raise ValueError(
                f"FloorFitConfig.min_stance_samples must be >= 1, got {self.min_stance_samples}"
            )


_FEET = (Joint.FOOT_LEFT, Joint.FOOT_RIGHT)
_UP = np.array([0.0, 0.0, 1.0])


def _unit(vectors: np.ndarray) -> np.ndarray:
    return vectors / np.linalg.norm(vectors, axis=-1, keepdims=True)


def upright_body_axis_in_camera(
    positions_in_camera_m: np.ndarray, upright_length_fraction: float
) -> np.ndarray:
    """Mean unit vector [camera frame] from the mid-ankle point to NECK over the frames where the
    operator stands tallest (ankle-to-neck distance within the given fraction of the longest).

    The distance does not depend on the camera, so the frames are chosen before any floor is
    known. Raises ValueError when no frame has both ankles and the neck.
    """
    mid_ankle = 0.5 * (
        positions_in_camera_m[:, Joint.ANKLE_LEFT] + positions_in_camera_m[:, Joint.ANKLE_RIGHT]
    )
    axis = positions_in_camera_m[:, Joint.NECK] - mid_ankle
    length_m = np.linalg.norm(axis, axis=1)
    if not np.isfinite(length_m).any():
        raise ValueError("no frame has both ankles and the neck tracked")
    with np.errstate(invalid="ignore"):
        upright = length_m >= upright_length_fraction * np.nanmax(length_m)
    return _unit(_unit(axis[upright]).mean(axis=0))


def stance_foot_positions_in_camera(
    positions_in_camera_m: np.ndarray,
    timestamps_s: np.ndarray,
    up_in_camera: np.ndarray,
    config: FloorFitConfig,
) -> np.ndarray:
    """(N, 3) FOOT_LEFT/FOOT_RIGHT positions [m, camera frame] judged in stance: slower than
    ``max_stance_speed_m_per_s`` (central differences) and within ``stance_height_band_m`` of the
    lowest foot joint of the frame, heights measured along ``up_in_camera``."""
    feet = positions_in_camera_m[:, list(_FEET)]  # (F, 2, 3)
    velocity = np.gradient(feet, timestamps_s, axis=0)
    speed_m_per_s = np.linalg.norm(velocity, axis=2)
    height_m = feet @ up_in_camera
    lowest_m = np.min(np.where(np.isfinite(height_m), height_m, np.inf), axis=1, keepdims=True)
    with np.errstate(invalid="ignore"):  # NaN (untracked) compares False: not in stance
        stance = (speed_m_per_s < config.max_stance_speed_m_per_s) & (
            height_m <= lowest_m + config.stance_height_band_m
        )
    return feet[stance]


def floor_contact_cells(
    points_in_camera_m: np.ndarray, up_in_camera: np.ndarray, cell_m: float
) -> np.ndarray:
    """(C, 3) per-cell median of the points, cells of ``cell_m`` on the plane normal to
    ``up_in_camera`` (two axes spanning it, any orientation)."""
    across = np.cross(up_in_camera, [1.0, 0.0, 0.0])
    if np.linalg.norm(across) < 0.1:  # up nearly along camera X: any other axis will do
        across = np.cross(up_in_camera, [0.0, 0.0, 1.0])
    across = _unit(across)
    along = np.cross(across, up_in_camera)
    cells = np.floor(points_in_camera_m @ np.stack([across, along], axis=1) / cell_m)
    _, cell_of_point = np.unique(cells, axis=0, return_inverse=True)
    cell_of_point = cell_of_point.reshape(-1)
    return np.stack(
        [
            np.median(points_in_camera_m[cell_of_point == cell], axis=0)
            for cell in range(cell_of_point.max() + 1)
        ]
    )


def estimate_camera_pose_from_feet(
    positions_in_camera_m: np.ndarray,
    timestamps_s: np.ndarray,
    config: FloorFitConfig | None = None,
) -> CameraPose:
    """Estimate the camera's height, pitch and roll from where the operator's feet stand.

    The floor is the plane on which the stance FOOT joints sit ``foot_joint_height_m`` high.
    Stance samples are pooled into floor cells (median per cell, ``contact_cell_m``), then a
    maximum a posteriori fit over (height, pitch, roll) minimises

        sum_cells ((z_world(cell) - foot_joint_height_m) / contact_sigma_m)^2
        + |axis_world - (0, 0, 1)|^2 / sin(posture_sigma_deg)^2,

    with ``axis_world`` the upright operator's mean ankle-to-neck direction in the world.

    Why the second term: feet that never move give two cells, a line, and the tilt about that
    line (mostly pitch) is then unobservable from the feet; the prior that an upright
    operator's ankle-to-neck axis is vertical settles it. When the feet cover an area (the
    operator steps about) the cells outnumber it and the floor comes from the feet.

    Args:
        positions_in_camera_m: (F, 32, 3) joint positions [m] in the depth-camera frame, NaN
            for untracked joints.
        timestamps_s: (F,) strictly increasing times [s].
        config: assumptions and thresholds; `FloorFitConfig()` by default.

    Raises:
        ValueError: too few frames or stance samples to fit a floor.
    """
    config = config or FloorFitConfig()
    positions = np.asarray(positions_in_camera_m, dtype=np.float64)
    times_s = np.asarray(timestamps_s, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[1:] != (len(Joint), 3):
        raise ValueError(f"positions must be (frames, {len(Joint)}, 3), got {positions.shape}")
    if len(positions) < 2 or times_s.shape != (len(positions),):
        raise ValueError("need at least 2 frames with one timestamp each to find feet in stance")

    body_axis_in_camera = upright_body_axis_in_camera(positions, config.upright_length_fraction)
    stance_feet_in_camera_m = stance_foot_positions_in_camera(
        positions, times_s, body_axis_in_camera, config
    )
    if len(stance_feet_in_camera_m) < config.min_stance_samples:
        raise ValueError(
            f"only {len(stance_feet_in_camera_m)} foot samples in stance "
            f"(need {config.min_stance_samples}): the feet are untracked or never still"
        )
    contacts_in_camera_m = floor_contact_cells(
        stance_feet_in_camera_m, body_axis_in_camera, config.contact_cell_m
    )
    posture_scale = math.sin(math.radians(config.posture_sigma_deg))

    def residuals(parameters: np.ndarray) -> np.ndarray:
        height_m, pitch_rad, roll_rad = parameters
        world_from_camera = _world_from_camera_tilted(pitch_rad, roll_rad)
        contact_height_m = world_from_camera.apply(contacts_in_camera_m)[:, 2] + height_m
        body_axis_in_world = world_from_camera.apply(body_axis_in_camera)
        return np.concatenate(
            [
                (contact_height_m - config.foot_joint_height_m) / config.contact_sigma_m,
                (body_axis_in_world - _UP) / posture_scale,
            ]
        )

    # Start from the camera whose up axis is the body axis, (-cos p sin r, -cos p cos r, -sin p)
    # in camera coordinates, and whose floor passes through the median contact:
    # z_world(p) = height + p . up.
    start_pitch_rad = math.asin(-body_axis_in_camera[2])
    start_roll_rad = math.atan2(-body_axis_in_camera[0], -body_axis_in_camera[1])
    start_height_m = config.foot_joint_height_m - float(
        np.median(contacts_in_camera_m @ body_axis_in_camera)
    )
    fit = least_squares(
        residuals, x0=[start_height_m, start_pitch_rad, start_roll_rad], loss="soft_l1"
    )
    height_m, pitch_rad, roll_rad = fit.x
    if not height_m > 0:
        raise ValueError(f"the floor fitted to the feet is above the camera ({height_m:.3f} m)")
    roll_deg = (math.degrees(roll_rad) + 180.0) % 360.0 - 180.0
    return CameraPose(height_m, math.degrees(pitch_rad), roll_deg)
