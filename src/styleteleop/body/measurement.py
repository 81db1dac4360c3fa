"""Body measurement of section 4.2, end to end, and its comparison with the paper's Table 2.

`measure_body` gives link lengths (eq 1, median over the first second), volume proportions
(eq 3-5 on a front and a back point cloud, or the anthropometric fallback) and link masses
(eq 2); `com_position_in_world_m` (eq 6, in `links`) then uses the proportions on every frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from styleteleop.body.links import (
    LINK_NAMES,
    anthropometric_volume_proportions,
    link_masses_kg,
    measure_link_lengths_m,
    volume_proportions,
)
from styleteleop.body.point_cloud import BodyAxes, grid_from_point_clouds, link_volumes_m3
from styleteleop.capture.frame import OperatorFrame
from styleteleop.errors import InputError

# The paper's Table 2, human column (measured on their operator): mass [kg] and, for the
# limbs, length [m]. The paper has no hand links. Its masses sum to 75.8 kg.
PAPER_TABLE2_HUMAN: dict[str, tuple[float, float | None]] = {
    "root": (19.8, None),  # pelvis, sphere radius 0.17 m
    "chest": (10.3, None),  # torso, radius 0.15 m
    "neck": (5.7, None),  # head, radius 0.09 m
    **{f"{side}_shoulder": (2.0, 0.20) for side in ("right", "left")},  # upper arm
    **{f"{side}_elbow": (1.2, 0.20) for side in ("right", "left")},  # lower arm
    **{f"{side}_hip": (11.5, 0.40) for side in ("right", "left")},  # upper leg
    **{f"{side}_knee": (3.3, 0.40) for side in ("right", "left")},  # lower leg
    **{f"{side}_ankle": (2.0, 0.30) for side in ("right", "left")},  # foot
}


@dataclass(frozen=True)
class BodyMeasurement:
    """The operator's body, keyed by the character's link names.

    Attributes:
        link_lengths_m: eq 1 length [m] of each link (None: a hand never tracked).
        volume_proportions: ``v_p_i`` of each link (sum 1): the weights of eq 2 and eq 6.
        link_masses_kg: eq 2 mass [kg] of each link.
        total_mass_kg: the given total mass [kg].
        method: ``point-cloud`` (eq 3-5) or ``anthropometric`` (Winter 2009, Table 4.1).
        total_volume_m3: eq 5 body volume [m^3] (None for the anthropometric fallback).
    """

    link_lengths_m: dict[str, float | None]
    volume_proportions: dict[str, float]
    link_masses_kg: dict[str, float]
    total_mass_kg: float
    method: str
    total_volume_m3: float | None = None

    def as_dict(self) -> dict[str, Any]:
        """The JSON form ``{"body": {...}}`` the CLI prints."""
        return {
            "body": {
                "method": self.method,
                "link_lengths_m": dict(self.link_lengths_m),
                "link_masses_kg": dict(self.link_masses_kg),
                "total_mass_kg": self.total_mass_kg,
                "total_volume_m3": self.total_volume_m3,
            }
        }


def measure_body(
    frames: tuple[OperatorFrame, ...] | list[OperatorFrame],
    total_mass_kg: float,
    front_points_in_world_m: np.ndarray | None = None,
    back_points_in_world_m: np.ndarray | None = None,
    *,
    cell_size_m: float = 0.01,
    window_s: float = 1.0,
    source: str = "operator",
) -> BodyMeasurement:
    """Measure the operator (section 4.2).

    Args:
        frames: the operator's frames; the first ``window_s`` seconds give the lengths, the
            first frame segments the clouds (take the clouds in that pose).
        total_mass_kg: the operator's mass [kg] (``m_total`` of eq 2).
        front_points_in_world_m, back_points_in_world_m: (N, 3) clouds of the front and back
            depth cameras, registered to the world frame; both or neither. Neither: the
            anthropometric fallback.
        cell_size_m: coronal grid cell [m] for eq 4.
        source: named in errors.

    Raises:
        InputError: frames missing joints, or a cloud that does not cover the body.
    """
    if not total_mass_kg > 0:
        raise InputError(source, "total mass", f"must be > 0 kg, got {total_mass_kg}")
    lengths_m = measure_link_lengths_m(frames, window_s=window_s, source=source)
    if (front_points_in_world_m is None) != (back_points_in_world_m is None):
        raise InputError(source, "point cloud", "give both the front and the back cloud")
    if front_points_in_world_m is None:
        proportions = anthropometric_volume_proportions()
        return BodyMeasurement(
            lengths_m,
            proportions,
            link_masses_kg(total_mass_kg, proportions),
            total_mass_kg,
            "anthropometric",
        )
    axes = BodyAxes.from_frame(frames[0])
    try:
        grid = grid_from_point_clouds(
            front_points_in_world_m, back_points_in_world_m, axes, cell_size_m
        )
    except ValueError as error:
        raise InputError(source, "point cloud", str(error)) from None
    volumes_m3 = link_volumes_m3(grid, frames[0], axes)
    empty = [name for name in LINK_NAMES if volumes_m3[name] <= 0]
    if empty:
        raise InputError(source, "point cloud", f"no points on links {', '.join(empty)}")
    proportions = volume_proportions(volumes_m3)
    return BodyMeasurement(
        lengths_m,
        proportions,
        link_masses_kg(total_mass_kg, proportions),
        total_mass_kg,
        "point-cloud",
        total_volume_m3=float(sum(volumes_m3.values())),
    )


def compare_with_paper_table2(measurement: BodyMeasurement) -> dict[str, Any]:
    """The measured lengths and masses next to the paper's Table 2 human column.

    Returns ``{"body": measurement.as_dict()["body"], "paper_table2_human": {link:
    {"mass_kg", "length_m"}}, "rows": [{"link", "length_m", "paper_length_m", "mass_kg",
    "paper_mass_kg", "mass_share", "paper_mass_share"}]}``; paper values are None where the
    table has none. Mass shares (mass / total) compare bodies of different weights.
    """
    paper_total_kg = sum(mass for mass, _ in PAPER_TABLE2_HUMAN.values())
    rows = []
    for name in LINK_NAMES:
        paper_mass_kg, paper_length_m = PAPER_TABLE2_HUMAN.get(name, (None, None))
        rows.append(
            {
                "link": name,
                "length_m": measurement.link_lengths_m[name],
                "paper_length_m": paper_length_m,
                "mass_kg": measurement.link_masses_kg[name],
                "paper_mass_kg": paper_mass_kg,
                "mass_share": measurement.link_masses_kg[name] / measurement.total_mass_kg,
                "paper_mass_share": None
                if paper_mass_kg is None
                else paper_mass_kg / paper_total_kg,
            }
        )
    return {
        **measurement.as_dict(),
        "paper_table2_human": {
            name: {"mass_kg": mass, "length_m": length}
            for name, (mass, length) in PAPER_TABLE2_HUMAN.items()
        },
        "rows": rows,
    }
