"""The operator's links, keyed by the character's URDF link names, and the per-link equations
of section 4.2: link length (eq 1), link mass (eq 2), body COM (eq 6).

Each link is bounded by two Azure Kinect joints (one table, `LINK_SEGMENTS`). The "COM position
of link i recognized by Kinect" of eq 6 is a point at a fixed fraction of the way from the
proximal to the distal joint, and the anthropometric fallback's mass fractions are those of
the same table.

Source of the fractions: D. A. Winter, *Biomechanics and Motor Control of Human Movement*,
4th ed., Wiley 2009, Table 4.1 (after Dempster 1955): segment mass / total body mass and the
COM position from the proximal end / segment length. The paper's 13 character links plus the
two hands (the URDF's wrist links) use Winter's hand, forearm, upper arm, foot, leg, thigh,
head-and-neck, thorax and abdomen-plus-pelvis rows, whose fractions sum to 1.000.
The Kinect joints only approximate Winter's landmarks: SPINE_NAVEL stands for T12-L1,
PELVIS for the greater trochanters' level, NECK for C7-T1, HEAD for the ear canal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from styleteleop.capture.frame import OperatorFrame
from styleteleop.capture.joints import REQUIRED_JOINTS, Joint
from styleteleop.errors import InputError


@dataclass(frozen=True)
class LinkSegment:
    """One link of the operator.

    Attributes:
        proximal: the joint the link hangs from.
        distal: the joint at its other end.
        mass_fraction: segment mass / body mass (Winter 2009, Table 4.1).
        com_fraction_from_proximal: COM distance from the proximal joint / segment length.
    """

    proximal: Joint
    distal: Joint
    mass_fraction: float
    com_fraction_from_proximal: float


def _sides(
    name: str, proximal: str, distal: str, mass_fraction: float, com_fraction: float
) -> dict[str, LinkSegment]:
    return {
        f"{side}_{name}": LinkSegment(
            Joint[f"{proximal}_{side.upper()}"],
            Joint[f"{distal}_{side.upper()}"],
            mass_fraction,
            com_fraction,
        )
        for side in ("right", "left")
    }


LINK_SEGMENTS: dict[str, LinkSegment] = {
    # Winter's abdomen + pelvis (T12-L1 to greater trochanter): 0.281, COM 0.27 from T12-L1.
    "root": LinkSegment(Joint.SPINE_NAVEL, Joint.PELVIS, 0.281, 0.27),
    # Thorax (C7-T1 to T12-L1): 0.216, COM 0.82 from C7-T1.
    "chest": LinkSegment(Joint.NECK, Joint.SPINE_NAVEL, 0.216, 0.82),
    # Head and neck (C7-T1 to ear canal): 0.081, COM at the ear canal.
    "neck": LinkSegment(Joint.NECK, Joint.HEAD, 0.081, 1.0),
    **_sides("hip", "HIP", "KNEE", 0.100, 0.433),  # thigh
    **_sides("knee", "KNEE", "ANKLE", 0.0465, 0.433),  # leg (shank)
    **_sides("ankle", "ANKLE", "FOOT", 0.0145, 0.50),  # foot
    **_sides("shoulder", "SHOULDER", "ELBOW", 0.028, 0.436),  # upper arm
    **_sides("elbow", "ELBOW", "WRIST", 0.016, 0.430),  # forearm
    **_sides("wrist", "WRIST", "HAND", 0.006, 0.506),  # hand
}

LINK_NAMES: tuple[str, ...] = tuple(LINK_SEGMENTS)
# Joint indices bounding each link and the COM fractions, in `LINK_NAMES` order.
LINK_PROXIMAL_JOINTS = np.array([segment.proximal for segment in LINK_SEGMENTS.values()])
LINK_DISTAL_JOINTS = np.array([segment.distal for segment in LINK_SEGMENTS.values()])
_COM_FRACTION = np.array([s.com_fraction_from_proximal for s in LINK_SEGMENTS.values()])
# The links whose distal joint may be untracked (the hands): a constant, not per frame.
_OPTIONAL_DISTAL = ~np.isin(LINK_DISTAL_JOINTS, np.array(REQUIRED_JOINTS))


def anthropometric_volume_proportions() -> dict[str, float]:
    """The fallback when no point cloud is given: Winter's mass fractions as the ``v_p_i`` of
    eq 2 (under eq 2's uniform density, mass and volume proportions are the same)."""
    return {name: segment.mass_fraction for name, segment in LINK_SEGMENTS.items()}


def link_lengths_m(frame: OperatorFrame) -> dict[str, float]:
    """Eq 1, ``L_i = |p_i^J - p_{i-1}^J|``: each link's length [m] in one frame (NaN when an
    end is untracked)."""
    positions = frame.positions_in_world_m
    lengths = np.linalg.norm(
        positions[LINK_DISTAL_JOINTS] - positions[LINK_PROXIMAL_JOINTS], axis=1
    )
    return dict(zip(LINK_NAMES, lengths.tolist(), strict=True))


def measure_link_lengths_m(
    frames: tuple[OperatorFrame, ...] | list[OperatorFrame],
    window_s: float = 1.0,
    source: str = "operator",
) -> dict[str, float | None]:
    """Eq 1 made robust: the median over the frames of the first ``window_s`` seconds.

    A link ending at an optional joint (a hand) that is never tracked has length None.

    Raises:
        InputError: no frames, or a link between required joints never tracked in the window.
    """
    if not frames:
        raise InputError(source, "", "no frames to measure the body from")
    start_s = frames[0].timestamp_s
    window = [frame for frame in frames if frame.timestamp_s <= start_s + window_s]
    per_frame = np.array([list(link_lengths_m(frame).values()) for frame in window])
    lengths: dict[str, float | None] = {}
    for index, name in enumerate(LINK_NAMES):
        valid = per_frame[:, index][np.isfinite(per_frame[:, index])]
        segment = LINK_SEGMENTS[name]
        if valid.size == 0 and segment.distal not in REQUIRED_JOINTS:
            lengths[name] = None
        elif valid.size == 0:
            raise InputError(
                source,
                f"first {window_s:g} s",
                f"link {name} ({segment.proximal.name}-{segment.distal.name}) is never tracked",
            )
        else:
            lengths[name] = float(np.median(valid))
    return lengths


def link_com_points_in_world_m(frame: OperatorFrame) -> np.ndarray:
    """(15, 3) the COM point [m] of each link (order `LINK_NAMES`): the anthropometric fraction
    of the way from its proximal to its distal joint.

    A distal joint outside `REQUIRED_JOINTS` (the hands) may be untracked: that link's COM
    point falls back to its proximal joint (for a hand, 0.6 % of the mass moved by ~5 cm).
    """
    positions = frame.positions_in_world_m
    proximal, distal = positions[LINK_PROXIMAL_JOINTS], positions[LINK_DISTAL_JOINTS]
    distal = np.where(_OPTIONAL_DISTAL[:, None] & ~np.isfinite(distal), proximal, distal)
    return proximal + _COM_FRACTION[:, None] * (distal - proximal)


def volume_proportions(link_volumes_m3: dict[str, float]) -> dict[str, float]:
    """``v_p_i = v_i / v_total`` (section 4.2, after eq 5)."""
    total_m3 = sum(link_volumes_m3.values())
    if not total_m3 > 0:
        raise ValueError(f"total volume must be > 0, got {total_m3}")
    return {name: volume / total_m3 for name, volume in link_volumes_m3.items()}


def link_masses_kg(total_mass_kg: float, proportions: dict[str, float]) -> dict[str, float]:
    """Eq 2, ``m_i = m_total v_p_i``."""
    if not total_mass_kg > 0:
        raise ValueError(f"total_mass_kg must be > 0, got {total_mass_kg}")
    return {name: total_mass_kg * proportion for name, proportion in proportions.items()}


def com_position_in_world_m(frame: OperatorFrame, proportions: dict[str, float]) -> np.ndarray:
    """Eq 6, ``p_COM = sum_i v_p_i p_i^L``: the body COM [m] in the world frame for one frame.

    NaN when a required joint is untracked (the floor filter and interpolator then hold).
    """
    weights = np.array([proportions[name] for name in LINK_NAMES])
    return weights @ link_com_points_in_world_m(frame) / weights.sum()
