"""Section 5.2: the style features F = {T_l, T_r, N_l, N_r, P_cl, P_cr, H} of one operator frame.

All from joint positions in the Z-up world frame (the 32 Azure Kinect joints). Orientations
are not used: frame.py keeps them in each source's own joint-frame convention, and some
sources have none, so the paper's "vertical axis of the ankle quaternion" and "orientation of
the root link" are rebuilt from positions (hip line for the heading, ANKLE->FOOT for the twist).

Sign conventions:
- N (leg-plane normal): the unit normal of the plane of thigh = KNEE - HIP and shank =
  ANKLE - KNEE, unit(sin^2 n + s0^2 L), n = unit(thigh x shank), sin the sine of the
  thigh-shank angle, L the pelvis's left axis. For a knee bent forward it points to the
  body's left, on both legs. The pull toward L (`LEG_PLANE_PULL_SINE`) is this project's: a
  straight leg has no plane, and with sensor noise its thigh x shank points anywhere
  (measured: (0.95, -0.3, 0) on a standing operator, twisting the thigh targets by -46 to
  -71 deg); the pull makes N fade continuously to L as the knee straightens.
- T (ankle twist): the angle of the foot direction ANKLE->FOOT, projected on the plane normal
  to the shank, from the knee's forward direction (shank x N), measured about the lower-leg
  axis pointing up (ankle to knee): positive turns the toes to the body's left (toe-out on
  the left foot, toe-in on the right).
- H (heading): yaw [rad] of the pelvis's forward axis, forward = (HIP_LEFT - HIP_RIGHT) x up,
  measured from world +X toward +Y.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from styleteleop.capture.joints import Joint
from styleteleop.motion.geometry import Side
from styleteleop.motion.pose import DEGENERATE_LENGTH, WORLD_UP, read_only_vector
from styleteleop.processing.quaternion import cross, unit_vector, vector_norm

# `cross`, `vector_norm`, `unit_vector` repeat np.cross's and np.linalg.norm's arithmetic on
# (3,) ndarrays without their per-call overhead (~15 us for one np.cross): bit-identical.
# s0: the sine of the thigh-shank angle at which the leg's own plane and the pelvis's left
# axis weigh the same in N. Measured on a standing operator with the default sensor noise
# after processing (/tmp scratch, 3.3 s): the straight legs' sine has median 0.037, p90 0.065,
# p99 0.15; 0.15 (8.6 deg of knee bend) keeps N within 3.5 deg of L at the median and 11 deg
# at p90, and a walking knee (sine 0.3-1) within 1-4 deg of its own plane.
LEG_PLANE_PULL_SINE = 0.15

_LEG_JOINTS = {
    Side.LEFT: (Joint.HIP_LEFT, Joint.KNEE_LEFT, Joint.ANKLE_LEFT, Joint.FOOT_LEFT),
    Side.RIGHT: (Joint.HIP_RIGHT, Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT, Joint.FOOT_RIGHT),
}
# The joints F reads (hip, knee, ankle, foot of each leg).
_NEEDED_JOINTS = [joint for joints in _LEG_JOINTS.values() for joint in joints]


def pelvis_left_axis_in_world(positions_in_world_m: np.ndarray) -> np.ndarray:
    """Unit horizontal axis from the right hip to the left hip (the pelvis's +Y)."""
    hip_line = positions_in_world_m[Joint.HIP_LEFT] - positions_in_world_m[Joint.HIP_RIGHT]
    hip_line = np.array([hip_line[0], hip_line[1], 0.0])
    if vector_norm(hip_line) < DEGENERATE_LENGTH:
        raise ValueError("hip joints coincide in the ground plane: no pelvis axis")
    return unit_vector(hip_line)


def heading_rad(positions_in_world_m: np.ndarray) -> float:
    """H: yaw of the pelvis [rad], from the hip line and the up axis (section 5.2)."""
    forward = cross(pelvis_left_axis_in_world(positions_in_world_m), WORLD_UP)
    return float(np.arctan2(forward[1], forward[0]))


def leg_plane_normal_in_world(
    hip_in_world_m: np.ndarray,
    knee_in_world_m: np.ndarray,
    ankle_in_world_m: np.ndarray,
    pelvis_left_in_world: np.ndarray,
    pull_sine: float = LEG_PLANE_PULL_SINE,
) -> np.ndarray:
    """N (section 5.2): unit(sin^2 n + s0^2 L), the plane normal n = unit(thigh x shank)
    weighted by the squared sine of the thigh-shank angle and pulled toward the pelvis's left
    axis L with weight s0^2 (`pull_sine`; module doc for why).

    A bent knee (sin >> s0) gives its own plane, a straight one (sin << s0) gives L.

    Raises:
        ValueError: the pulled normal vanishes (a hyperextended knee with sin = s0 whose
            plane normal is exactly -L).
    """
    thigh = np.asarray(knee_in_world_m, dtype=np.float64) - hip_in_world_m
    shank = np.asarray(ankle_in_world_m, dtype=np.float64) - knee_in_world_m
    # sin * (thigh x shank) / (|thigh| |shank|) = sin^2 n, with no division by a small sine.
    normal_times_sine = cross(thigh, shank) / (vector_norm(thigh) * vector_norm(shank))
    sine = vector_norm(normal_times_sine)
    pelvis_left = unit_vector(np.asarray(pelvis_left_in_world, dtype=np.float64))
    pulled = sine * normal_times_sine + pull_sine**2 * pelvis_left
    if vector_norm(pulled) < DEGENERATE_LENGTH:
        raise ValueError("leg plane normal vanishes: thigh x shank cancels the pelvis pull")
    return unit_vector(pulled)


def ankle_twist_rad(
    knee_in_world_m: np.ndarray,
    ankle_in_world_m: np.ndarray,
    foot_in_world_m: np.ndarray,
    leg_plane_normal: np.ndarray,
) -> float:
    """T: twist of the ankle about the lower-leg axis [rad] (section 5.2); signs in the module doc.

    Raises:
        ValueError: the foot, or the normal, points along the shank (no twist is defined).
    """
    knee, ankle, foot, normal = (
        np.asarray(vector, dtype=np.float64)
        for vector in (knee_in_world_m, ankle_in_world_m, foot_in_world_m, leg_plane_normal)
    )
    down_shank = unit_vector(ankle - knee)
    up_shank = -down_shank
    knee_forward = cross(down_shank, normal)  # normal to the shank by construction
    if vector_norm(knee_forward) < DEGENERATE_LENGTH:
        raise ValueError("leg plane normal is parallel to the shank: ankle twist undefined")
    knee_forward = unit_vector(knee_forward)
    toes = foot - ankle
    toes = toes - np.dot(toes, up_shank) * up_shank
    if vector_norm(toes) < DEGENERATE_LENGTH:
        raise ValueError("foot direction is parallel to the shank: ankle twist undefined")
    return float(
        np.arctan2(np.dot(cross(knee_forward, toes), up_shank), np.dot(knee_forward, toes))
    )


def com_to_ankle_in_world_m(com_in_world_m: np.ndarray, ankle_in_world_m: np.ndarray) -> np.ndarray:
    """P_c: the vector from the COM to an ankle [m, world] (section 5.2)."""
    return np.asarray(ankle_in_world_m, dtype=np.float64) - np.asarray(com_in_world_m)


@dataclass(frozen=True)
class StyleFeatures:
    """F of one frame (section 5.2). Vectors in the world frame.

    Attributes:
        ankle_twist_left_rad, ankle_twist_right_rad: T_l, T_r.
        leg_plane_normal_left, leg_plane_normal_right: N_l, N_r, unit (3,).
        com_to_left_ankle_m, com_to_right_ankle_m: P_cl, P_cr [m] (3,).
        heading_rad: H.
    """

    ankle_twist_left_rad: float
    ankle_twist_right_rad: float
    leg_plane_normal_left: np.ndarray
    leg_plane_normal_right: np.ndarray
    com_to_left_ankle_m: np.ndarray
    com_to_right_ankle_m: np.ndarray
    heading_rad: float

    def __post_init__(self) -> None:
        for name in (
            "leg_plane_normal_left",
            "leg_plane_normal_right",
            "com_to_left_ankle_m",
            "com_to_right_ankle_m",
        ):
            object.__setattr__(self, name, read_only_vector(getattr(self, name)))

    def ankle_twist_rad(self, side: Side) -> float:
        return self.ankle_twist_left_rad if side is Side.LEFT else self.ankle_twist_right_rad

    def leg_plane_normal(self, side: Side) -> np.ndarray:
        return self.leg_plane_normal_left if side is Side.LEFT else self.leg_plane_normal_right


def extract_style_features(
    positions_in_world_m: np.ndarray,
    com_in_world_m: np.ndarray,
) -> StyleFeatures:
    """F from one frame's (32, 3) joint positions [m, world] and the operator COM [m, world].

    Raises:
        ValueError: a joint the features need (hips, knees, ankles, feet) is untracked (NaN),
            or the COM is not finite; the processing stage fills untracked joints first.
    """
    positions = np.asarray(positions_in_world_m, dtype=np.float64)
    # One finiteness test over the needed rows (per joint: 8 NumPy calls on every tick).
    tracked = np.isfinite(positions[_NEEDED_JOINTS]).all(axis=1)
    if not tracked.all():
        missing = [joint.name for joint, ok in zip(_NEEDED_JOINTS, tracked, strict=True) if not ok]
        raise ValueError(f"style features need tracked joints, missing: {', '.join(missing)}")
    if not np.isfinite(com_in_world_m).all():
        raise ValueError("style features need a finite COM")
    pelvis_left = pelvis_left_axis_in_world(positions)
    normals = {}
    twists = {}
    for side, (hip, knee, ankle, foot) in _LEG_JOINTS.items():
        normals[side] = leg_plane_normal_in_world(
            positions[hip], positions[knee], positions[ankle], pelvis_left
        )
        twists[side] = ankle_twist_rad(
            positions[knee], positions[ankle], positions[foot], normals[side]
        )
    return StyleFeatures(
        ankle_twist_left_rad=twists[Side.LEFT],
        ankle_twist_right_rad=twists[Side.RIGHT],
        leg_plane_normal_left=normals[Side.LEFT],
        leg_plane_normal_right=normals[Side.RIGHT],
        com_to_left_ankle_m=com_to_ankle_in_world_m(com_in_world_m, positions[Joint.ANKLE_LEFT]),
        com_to_right_ankle_m=com_to_ankle_in_world_m(com_in_world_m, positions[Joint.ANKLE_RIGHT]),
        heading_rad=heading_rad(positions),
    )


# The character's links that stand for the Azure joints the style features read: its hip,
# knee and ankle joint origins (the link frames of the URDF's hip, knee and ankle links).
CHARACTER_LEG_LINKS = {
    Side.LEFT: ("left_hip", "left_knee", "left_ankle"),
    Side.RIGHT: ("right_hip", "right_knee", "right_ankle"),
}


def character_joint_positions_in_world_m(
    leg_link_positions_in_world_m: dict[Side, tuple[np.ndarray, np.ndarray, np.ndarray]],
    toes_in_world: dict[Side, np.ndarray],
) -> np.ndarray:
    """(32, 3) Azure Kinect joint positions [m, world] placed on the character, for
    `extract_style_features`: HIP, KNEE, ANKLE on each leg's (hip, knee, ankle) joint origins,
    FOOT one metre along the foot's toe direction from the ankle (the twist reads only the
    ANKLE->FOOT direction); every other joint untracked (NaN).
    """
    positions = np.full((len(Joint), 3), np.nan)
    for side, (hip, knee, ankle, foot) in _LEG_JOINTS.items():
        hip_m, knee_m, ankle_m = (
            np.asarray(point, dtype=np.float64) for point in leg_link_positions_in_world_m[side]
        )
        positions[hip], positions[knee], positions[ankle] = hip_m, knee_m, ankle_m
        positions[foot] = ankle_m + unit_vector(np.asarray(toes_in_world[side], dtype=np.float64))
    return positions


def character_style_features(
    leg_link_positions_in_world_m: dict[Side, tuple[np.ndarray, np.ndarray, np.ndarray]],
    toes_in_world: dict[Side, np.ndarray],
    com_in_world_m: np.ndarray,
) -> StyleFeatures:
    """F (section 5.2) of the character from its link poses, by the operator's own functions
    (`extract_style_features`): ``leg_link_positions_in_world_m`` the (hip, knee, ankle) joint
    origins per side [m], ``toes_in_world`` each foot link's toe direction, ``com_in_world_m``
    the character's COM [m]. The heading comes from the hip line, as the operator's does.

    Raises:
        ValueError: a degenerate leg or foot (as `leg_plane_normal_in_world`, `ankle_twist_rad`).
    """
    return extract_style_features(
        character_joint_positions_in_world_m(leg_link_positions_in_world_m, toes_in_world),
        com_in_world_m,
    )
