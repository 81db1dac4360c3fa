"""MPJPE [mm]: mean distance between the character's body origins and the reference's."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def mpjpe_global_mm(
    character_points_in_world_m: np.ndarray, reference_points_in_world_m: np.ndarray
) -> float:
    """Mean over frames and points of the world-frame distance, in mm. Arrays (T, P, 3)."""
    difference = np.asarray(character_points_in_world_m) - np.asarray(reference_points_in_world_m)
    return float(np.nanmean(np.linalg.norm(difference, axis=-1)) * 1000.0)


def mpjpe_local_mm(
    character_points_in_world_m: np.ndarray,
    reference_points_in_world_m: np.ndarray,
    character_heading_rad: np.ndarray,
    reference_heading_rad: np.ndarray,
    root_index: int = 0,
) -> float:
    """MPJPE after aligning each pose at its root: root position removed, heading (yaw) undone.

    What remains is the error of the pose itself, not of where the body went.
    """

    def root_aligned(points: np.ndarray, heading_rad: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=float)
        centred = points - points[:, root_index : root_index + 1, :]
        unyaw = Rotation.from_rotvec(
            np.outer(-np.asarray(heading_rad, dtype=float), [0.0, 0.0, 1.0])
        )
        return np.stack([unyaw[t].apply(centred[t]) for t in range(len(points))])

    return mpjpe_global_mm(
        root_aligned(character_points_in_world_m, character_heading_rad),
        root_aligned(reference_points_in_world_m, reference_heading_rad),
    )
