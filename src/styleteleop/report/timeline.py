"""``inspect-run RUN_DIR --timeline``: a run's ticks as text, one line per tick.

What to read first when a run falls: the operator's and the character's stance and actual
contact, how the ground's push is shared between the feet and how much of each sole its
ankle's torque needs (`sole_torque_share`: above 1 the foot tips), the COM and its capture point
against the ankles (sideways and forward), the COM
velocity against its target, the pelvis heading against its target and the size of each
torque term. Values a run did not record print as ``-``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from styleteleop.control.compensation import capture_point_in_world_m
from styleteleop.control.force_distribution import SoleGeometry
from styleteleop.metrics.anomalies import SIDES, sole_torque_shares
from styleteleop.metrics.run_metrics import heading_of_root_rad
from styleteleop.motion.stance import StanceState
from styleteleop.report.plots import character_link_names
from styleteleop.report.run_data import RunData
from styleteleop.sim.world import WorldConfig

# Tick fields the timeline reads, with the shape each value must have (checked up front, so a
# malformed run folder is one InputError naming its line).
CHECKED_FIELDS: tuple[tuple[tuple[str, ...], tuple[int, ...]], ...] = (
    (("com_position_m",), (3,)),
    (("com_velocity_m_per_s",), (3,)),
    (("target_com_velocity_m_per_s",), (3,)),
    (("root_orientation_xyzw",), (4,)),
    (("target_root_orientation_xyzw",), (4,)),
)

COLUMNS = (
    "t [s]",
    "op",
    "char",
    "contact",
    "load L R [N]",
    "sole use L R",
    "COM x y z [m]",
    "CP x y [m]",
    "v x y [m/s]",
    "target v x [m/s]",
    "R ankle x y z [m]",
    "L ankle x y z [m]",
    "yaw / target [deg]",
    "torque norms [N m]",
)


STANCES = tuple(state.value for state in StanceState)
SOLE = SoleGeometry()  # the character's sole (the controller's `SoleGeometry` default)


def heading_deg(root_orientation_in_world_xyzw: Sequence[float] | None) -> float | None:
    """The pelvis heading [deg], 0 at the start pose (`heading_of_root_rad`); None for a
    missing, non-finite or zero quaternion."""
    if root_orientation_in_world_xyzw is None:
        return None
    quaternion = np.asarray(root_orientation_in_world_xyzw, dtype=float)
    if not (np.isfinite(quaternion).all() and np.linalg.norm(quaternion) > 1e-9):
        return None
    return math.degrees(float(heading_of_root_rad(quaternion[None, :])[0]))


def timeline_rows(
    run: RunData, start_s: float = 0.0, end_s: float = math.inf, every: int = 1
) -> list[dict[str, Any]]:
    """One row per ``every``-th tick with ``start_s <= time_s <= end_s``: the tick's stance,
    contact, the feet's normal forces, COM, capture point (`capture_point_in_world_m`),
    velocities, ankles, heading and torque-term norms (None where the tick lacks the field).

    Raises:
        InputError: a tick field of the wrong shape or type (`RunData.series`).
    """
    for key, shape in CHECKED_FIELDS:
        run.series(*key, shape=shape)
    run.series("link_positions_m", shape=(len(character_link_names()), 3))
    run.labels("contact")
    for key in ("stance", "operator_stance"):
        run.labels(key, STANCES)
    run.check_number_maps("torque_terms_norm_nm", "expected a map of term names to numbers [N m]")
    run.check_number_maps("foot_normal_forces_n", "expected a map of feet to normal forces [N]")
    for side in SIDES:
        run.series("ankle_torques_in_foot_nm", side, shape=(3,))
    gravity_m_per_s2 = _world_gravity_m_per_s2(run.config)
    names = character_link_names()
    ankle = {side: names.index(f"{side}_ankle") for side in ("right", "left")}
    rows = []
    ticks = [t for t in run.ticks if start_s <= float(t["time_s"]) <= end_s][::every]
    shares = {side: sole_torque_shares(ticks, side, SOLE) for side in SIDES}
    for k, tick in enumerate(ticks):
        com = _vector(tick.get("com_position_m"))
        velocity = _vector(tick.get("com_velocity_m_per_s"))
        links = tick.get("link_positions_m")
        rows.append(
            {
                "time_s": float(tick["time_s"]),
                "operator_stance": tick.get("operator_stance"),
                "stance": tick.get("stance"),
                "contact": tick.get("contact"),
                "foot_normal_forces_n": tick.get("foot_normal_forces_n"),
                "sole_torque_share": tuple(
                    None if math.isnan(shares[side][k]) else float(shares[side][k])
                    for side in SIDES
                ),
                "com_m": com,
                "capture_point_m": None
                if com is None or velocity is None
                else capture_point_in_world_m(com, velocity, gravity_m_per_s2)[:2],
                "velocity_m_per_s": velocity,
                "target_velocity_x_m_per_s": _first(tick.get("target_com_velocity_m_per_s")),
                "right_ankle_m": None if links is None else _vector(links[ankle["right"]]),
                "left_ankle_m": None if links is None else _vector(links[ankle["left"]]),
                "heading_deg": heading_deg(_vector(tick.get("root_orientation_xyzw"))),
                "target_heading_deg": heading_deg(
                    _vector(tick.get("target_root_orientation_xyzw"))
                ),
                "torque_terms_norm_nm": tick.get("torque_terms_norm_nm"),
            }
        )
    return rows


def format_timeline(rows: Sequence[Mapping[str, Any]]) -> str:
    """The rows as aligned text, a header first."""
    lines = [" | ".join(COLUMNS)]
    for row in rows:
        terms = row["torque_terms_norm_nm"] or {}
        heading = "-" if row["heading_deg"] is None else f"{row['heading_deg']:+4.0f}"
        target = "-" if row["target_heading_deg"] is None else f"{row['target_heading_deg']:+4.0f}"
        lines.append(
            " | ".join(
                (
                    f"{row['time_s']:6.3f}",
                    f"{row['operator_stance'] or '-':2}",
                    f"{row['stance'] or '-':2}",
                    f"{row['contact'] or '-':2}",
                    _numbers(_feet(row["foot_normal_forces_n"]), "{:4.0f}"),
                    " ".join(
                        "-" if share is None else f"{share:4.2f}"
                        for share in row["sole_torque_share"]
                    ),
                    _numbers(row["com_m"], "{:+.3f}"),
                    _numbers(row["capture_point_m"], "{:+.3f}"),
                    _numbers(row["velocity_m_per_s"], "{:+.2f}", 2),
                    _numbers(
                        None
                        if row["target_velocity_x_m_per_s"] is None
                        else [row["target_velocity_x_m_per_s"]],
                        "{:+.2f}",
                    ),
                    _numbers(row["right_ankle_m"], "{:+.3f}"),
                    _numbers(row["left_ankle_m"], "{:+.3f}"),
                    f"{heading} / {target}",
                    " ".join(f"{name}={value:.0f}" for name, value in terms.items()),
                )
            )
        )
    return "\n".join(lines)


def _feet(forces_n: Mapping[str, float] | None) -> list[float] | None:
    """(left, right) of a per-foot map; None when the run did not record it (older runs)."""
    if forces_n is None or not {"left", "right"} <= set(forces_n):
        return None
    return [float(forces_n["left"]), float(forces_n["right"])]


def _first(value: Any) -> float | None:
    vector = _vector(value)
    return None if vector is None else float(vector[0])


def _world_gravity_m_per_s2(config: Mapping[str, Any]) -> float:
    """The run's gravity [m/s^2] from config.json (the world's default when not recorded)."""
    teleop = config.get("teleop") if isinstance(config, dict) else None
    world = teleop.get("world") if isinstance(teleop, dict) else None
    value = world.get("gravity_m_per_s2") if isinstance(world, dict) else None
    if isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0:
        return float(value)
    return WorldConfig().gravity_m_per_s2


def _vector(value: Any) -> np.ndarray | None:
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    return array if array.ndim == 1 else None


def _numbers(values: Sequence[float] | None, spec: str, count: int | None = None) -> str:
    if values is None:
        return "-"
    return " ".join(spec.format(float(v)) for v in list(values)[:count])
