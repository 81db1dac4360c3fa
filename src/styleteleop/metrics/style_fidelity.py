"""Style fidelity of a run (DESIGN.md, "Metrics"): does the character keep the operator's style?

For each style feature the run records on both sides, the correlation and amplitude ratio
(`metrics.style`) of the operator's series (in the character's world, as the motion stage
computed it) and the character's (computed the same way from its links): the leg-plane
normals N_l, N_r (their horizontal components, the ones Figure 14a shows) and the heading H.
The ankle twist T and the COM-to-ankle vectors P are not in the trajectory yet (T needs the
feet's orientations): they are left out, not guessed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from styleteleop.metrics.style import amplitude_ratio, correlation
from styleteleop.motion.features import leg_plane_normal_in_world

_LEGS = {
    "left": ("left_hip", "left_knee", "left_ankle"),
    "right": ("right_hip", "right_knee", "right_ankle"),
}


def character_leg_plane_normals(
    link_positions_m: np.ndarray, link_names: Sequence[str]
) -> dict[str, np.ndarray]:
    """(T, 3) N_l and N_r of the character from its link origins (T, links, 3)."""
    index = {name: list(link_names).index(name) for names in _LEGS.values() for name in names}
    normals: dict[str, np.ndarray] = {}
    for side, (hip, knee, ankle) in _LEGS.items():
        rows = []
        for frame in link_positions_m:
            hip_line = frame[index["left_hip"]] - frame[index["right_hip"]]
            left = np.array([hip_line[0], hip_line[1], 0.0])
            left /= np.linalg.norm(left)
            rows.append(
                leg_plane_normal_in_world(
                    frame[index[hip]], frame[index[knee]], frame[index[ankle]], left
                )
            )
        normals[side] = np.array(rows)
    return normals


def _fidelity(operator: np.ndarray, character: np.ndarray) -> dict[str, float]:
    return {
        "correlation": correlation(operator, character),
        "amplitude_ratio": amplitude_ratio(operator, character),
    }


def style_fidelity(
    ticks: Sequence[dict[str, Any]],
    link_names: Sequence[str],
    character_heading_rad: np.ndarray,
) -> dict[str, dict[str, float]]:
    """``{feature: {"correlation", "amplitude_ratio"}}`` over the ticks the operator drove."""
    driven = [k for k, tick in enumerate(ticks) if "features" in tick]
    if len(driven) < 3:
        return {}
    features = [ticks[k]["features"] for k in driven]
    links = np.array([ticks[k]["link_positions_m"] for k in driven])
    character_normals = character_leg_plane_normals(links, link_names)
    result: dict[str, dict[str, float]] = {}
    for side in ("left", "right"):
        operator = np.array([f[f"leg_plane_normal_{side}"] for f in features])
        for axis, component in (("x", 0), ("y", 1)):
            result[f"N_{side[0]}_{axis}"] = _fidelity(
                operator[:, component], character_normals[side][:, component]
            )
    operator_heading = np.unwrap([f["heading_rad"] for f in features])
    result["H"] = _fidelity(operator_heading, np.unwrap(character_heading_rad[driven]))
    return result
