"""Style fidelity of a run (DESIGN.md, "Metrics"): does the character keep the operator's style?

For every style feature of section 5.2 and the ankles' heights and vertical speeds, the
correlation and amplitude ratio (`metrics.style`) of the operator's series and the character's,
over the ticks the operator drove (up to the fall, where the loop stops), at zero lag, and at the
character's delay (up to `MAX_DELAY_S`) that correlates best:

- operator: the features the motion stage computed per tick (in the character's world, at the
  operator's scale), as trajectory.jsonl records them; lengths (P, ankle heights and speeds)
  scaled by H_C / H_H, the stage's displacement scale (``operator_to_character_scale``); the
  ankles are the operator's COM plus P_c.
- character: the same functions (`motion.features.character_style_features`) on its link
  poses: the hip, knee and ankle joint origins, the feet's toe directions, its COM.

Series (`FEATURE_NAMES`): N_l, N_r horizontal components (x, y; Figure 14a), T_l, T_r [rad],
P_cl, P_cr (x, y, z) [m], H [rad], ankle heights [m] and ankle vertical speeds [m/s] (Figure
14b: the Z components of the ankle positions and velocities). Angles are unwrapped.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from styleteleop.metrics.style import amplitude_ratio, correlation, delayed_correlation
from styleteleop.motion.features import CHARACTER_LEG_LINKS, StyleFeatures, character_style_features
from styleteleop.motion.geometry import Side
from styleteleop.motion.stage import toes_in_world

_LETTER = {Side.LEFT: "l", Side.RIGHT: "r"}
FEATURE_NAMES = (
    *(f"N_{_LETTER[s]}_{axis}" for s in Side for axis in "xy"),
    *(f"T_{_LETTER[s]}" for s in Side),
    *(f"P_c{_LETTER[s]}_{axis}" for s in Side for axis in "xyz"),
    "H",
    *(f"ankle_height_{_LETTER[s]}" for s in Side),
    *(f"ankle_speed_{_LETTER[s]}" for s in Side),
)
_ANGLES = ("H",)
# The longest delay of the character's series searched for its best correlation [s]: the
# character follows the operator's stance changes late (sync delay; the paper's maximum with
# compensation is 0.172 s, the walk's here 0.10-0.17 s), so a feature it keeps can still
# correlate poorly at zero lag. About twice the paper's maximum, and a quarter of a ~1.1 s
# stride, so that the search does not reach the next step.
MAX_DELAY_S = 0.3


def _unwrapped(angles_rad: np.ndarray) -> np.ndarray:
    """np.unwrap over the finite samples only (np.unwrap spreads one NaN to every later one)."""
    angles = np.array(angles_rad, dtype=float)
    finite = np.isfinite(angles)
    angles[finite] = np.unwrap(angles[finite])
    return angles


def feature_series(
    times_s: np.ndarray,
    features: Sequence[StyleFeatures | None],
    ankle_heights_m: dict[Side, np.ndarray],
    length_scale: float = 1.0,
) -> dict[str, np.ndarray]:
    """``{name: (T,) series}`` of `FEATURE_NAMES` from per-tick features (None: undefined at
    that tick, NaN) and ankle heights [m], lengths multiplied by ``length_scale``. Ankle
    speeds are d(height)/dt by central differences (one-sided at the ends)."""

    def column(value: Callable[[StyleFeatures], Any], width: int) -> np.ndarray:
        rows = [np.full(width, np.nan) if f is None else np.atleast_1d(value(f)) for f in features]
        return np.array(rows, dtype=float).reshape(len(features), width)

    series: dict[str, np.ndarray] = {}
    for side in Side:
        letter = _LETTER[side]
        normal = column(lambda f, s=side: f.leg_plane_normal(s), 3)
        series[f"N_{letter}_x"], series[f"N_{letter}_y"] = normal[:, 0], normal[:, 1]
        series[f"T_{letter}"] = column(lambda f, s=side: f.ankle_twist_rad(s), 1)[:, 0]
        to_ankle = length_scale * column(
            lambda f, s=side: f.com_to_left_ankle_m if s is Side.LEFT else f.com_to_right_ankle_m,
            3,
        )
        for k, axis in enumerate("xyz"):
            series[f"P_c{letter}_{axis}"] = to_ankle[:, k]
    series["H"] = column(lambda f: f.heading_rad, 1)[:, 0]
    for name in _ANGLES:
        series[name] = _unwrapped(series[name])
    for side in Side:
        height = length_scale * np.asarray(ankle_heights_m[side], dtype=float)
        series[f"ankle_height_{_LETTER[side]}"] = height
        series[f"ankle_speed_{_LETTER[side]}"] = (
            np.gradient(height, times_s) if len(times_s) > 1 else np.full(len(height), np.nan)
        )
    return {name: series[name] for name in FEATURE_NAMES}


def recorded_operator_features(record: dict[str, Any]) -> StyleFeatures:
    """The operator's F as a tick's ``features`` record holds it (teleop `_tick_record`)."""
    return StyleFeatures(
        ankle_twist_left_rad=float(record["ankle_twist_left_rad"]),
        ankle_twist_right_rad=float(record["ankle_twist_right_rad"]),
        leg_plane_normal_left=np.asarray(record["leg_plane_normal_left"], dtype=float),
        leg_plane_normal_right=np.asarray(record["leg_plane_normal_right"], dtype=float),
        com_to_left_ankle_m=np.asarray(record["com_to_left_ankle_m"], dtype=float),
        com_to_right_ankle_m=np.asarray(record["com_to_right_ankle_m"], dtype=float),
        heading_rad=float(record["heading_rad"]),
    )


def driven_ticks(ticks: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The ticks the operator drove (the motion stage ran and recorded its features)."""
    return [tick for tick in ticks if "features" in tick]


def operator_style_series(
    ticks: Sequence[dict[str, Any]], operator_to_character_scale: float
) -> dict[str, np.ndarray]:
    """The operator's `FEATURE_NAMES` series over the driven ticks, lengths scaled by H_C/H_H."""
    driven = driven_ticks(ticks)
    features = [recorded_operator_features(tick["features"]) for tick in driven]
    com_z = np.array([tick["operator_com_position_m"][2] for tick in driven], dtype=float)
    heights = {
        Side.LEFT: com_z + np.array([f.com_to_left_ankle_m[2] for f in features]),
        Side.RIGHT: com_z + np.array([f.com_to_right_ankle_m[2] for f in features]),
    }
    times_s = np.array([tick["time_s"] for tick in driven], dtype=float)
    return feature_series(times_s, features, heights, operator_to_character_scale)


def character_style_series(
    ticks: Sequence[dict[str, Any]], link_names: Sequence[str]
) -> dict[str, np.ndarray]:
    """The character's `FEATURE_NAMES` series over the driven ticks, from its link poses
    (``link_positions_m`` in ``link_names`` order, ``foot_orientations_xyzw``,
    ``com_position_m``); a tick whose leg or foot is degenerate gives NaN there."""
    names = list(link_names)
    index = {
        side: [names.index(link) for link in links] for side, links in CHARACTER_LEG_LINKS.items()
    }
    driven = driven_ticks(ticks)
    features: list[StyleFeatures | None] = []
    heights: dict[Side, list[float]] = {side: [] for side in Side}
    for tick in driven:
        links = np.asarray(tick["link_positions_m"], dtype=float)
        legs = {side: tuple(links[k] for k in index[side]) for side in Side}
        toes = {
            side: toes_in_world(np.asarray(tick["foot_orientations_xyzw"][side.value], dtype=float))
            for side in Side
        }
        try:
            features.append(
                character_style_features(legs, toes, np.asarray(tick["com_position_m"], float))
            )
        except ValueError:  # a straight-and-cancelling leg or a foot along its shank
            features.append(None)
        for side in Side:
            heights[side].append(float(links[index[side][2], 2]))
    times_s = np.array([tick["time_s"] for tick in driven], dtype=float)
    return feature_series(
        times_s, features, {side: np.array(values) for side, values in heights.items()}
    )


def fidelity_of_series(
    operator: dict[str, np.ndarray], character: dict[str, np.ndarray], sample_period_s: float
) -> dict[str, dict[str, float]]:
    """``{feature: {"correlation", "amplitude_ratio", "delayed_correlation", "delay_s"}}`` of
    two `feature_series` results sampled every ``sample_period_s`` [s]: the correlation at zero
    lag, and the largest one with the character's series delayed by up to `MAX_DELAY_S`
    (`delayed_correlation`) and that delay [s]."""
    max_delay = int(round(MAX_DELAY_S / sample_period_s))
    table = {}
    for name in FEATURE_NAMES:
        delayed, delay = delayed_correlation(operator[name], character[name], max_delay)
        table[name] = {
            "correlation": correlation(operator[name], character[name]),
            "amplitude_ratio": amplitude_ratio(operator[name], character[name]),
            "delayed_correlation": delayed,
            "delay_s": delay * sample_period_s if np.isfinite(delayed) else float("nan"),
        }
    return table


@dataclass(frozen=True)
class StyleSeries:
    """A run's `FEATURE_NAMES` series over its driven ticks (``times_s`` [s]), the operator's
    (lengths scaled by H_C / H_H) and the character's."""

    times_s: np.ndarray
    operator: dict[str, np.ndarray]
    character: dict[str, np.ndarray]


def run_style_series(
    ticks: Sequence[dict[str, Any]],
    link_names: Sequence[str],
    operator_to_character_scale: float,
) -> StyleSeries:
    """Both sides' style series of a run's ticks (`operator_style_series`,
    `character_style_series`)."""
    return StyleSeries(
        times_s=np.array([tick["time_s"] for tick in driven_ticks(ticks)], dtype=float),
        operator=operator_style_series(ticks, operator_to_character_scale),
        character=character_style_series(ticks, link_names),
    )


def style_fidelity(
    ticks: Sequence[dict[str, Any]],
    link_names: Sequence[str],
    operator_to_character_scale: float,
) -> dict[str, dict[str, float]]:
    """``{feature: {"correlation", "amplitude_ratio"}}`` over the ticks the operator drove
    (empty with fewer than 3)."""
    if len(driven_ticks(ticks)) < 3:
        return {}
    series = run_style_series(ticks, link_names, operator_to_character_scale)
    return fidelity_of_series(
        series.operator, series.character, float(np.median(np.diff(series.times_s)))
    )
