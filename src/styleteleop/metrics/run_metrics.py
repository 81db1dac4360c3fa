"""The metrics of one teleoperation run (DESIGN.md, "Metrics"), from its recorded ticks.

Every figure is recomputable from the run folder's trajectory.jsonl: `compute_run_metrics`
takes the same records the loop wrote.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.control.force_distribution import SoleGeometry
from styleteleop.metrics.anomalies import (
    anomaly_summary,
    detect_anomalies,
)
from styleteleop.metrics.com_lag import com_lag_s
from styleteleop.metrics.locomotion import (
    com_travel_direction_error_deg,
    com_travel_ratio,
    single_stances_entered,
)
from styleteleop.metrics.mpjpe import mpjpe_global_mm, mpjpe_local_mm
from styleteleop.metrics.style_fidelity import style_fidelity
from styleteleop.metrics.sync import sync_delays

# The 13 body origins of MPJPE: every link with a joint that moves, not the fixed wrists.
MPJPE_LINKS = (
    "root",
    "chest",
    "neck",
    "right_hip",
    "right_knee",
    "right_ankle",
    "right_shoulder",
    "right_elbow",
    "left_hip",
    "left_knee",
    "left_ankle",
    "left_shoulder",
    "left_elbow",
)
METRIC_KEYS = (
    "fell",
    "fall_time_s",
    "fall_count",
    "fall_times_s",
    "sync_delay_max_s",
    "sync_delay_mean_s",
    "unmatched_transitions",
    "com_lag_s",
    "mpjpe_local_mm",
    "mpjpe_global_mm",
    "realtime_factor",
    "physics_realtime_factor",
    "duration_s",
)


def heading_of_root_rad(root_orientation_xyzw: np.ndarray) -> np.ndarray:
    """Yaw [rad] of the character's root link, (T,) from (T, 4) orientations.

    The root link's frame is the URDF's Y-up frame turned up by +90 deg about x, so its
    forward axis is its local +x.
    """
    forward = Rotation.from_quat(np.asarray(root_orientation_xyzw)).apply([1.0, 0.0, 0.0])
    return np.arctan2(forward[:, 1], forward[:, 0])


def compute_run_metrics(
    ticks: Sequence[dict[str, Any]],
    *,
    fall_times_s: Sequence[float],
    simulated_s: float,
    loop_wall_s: float,
    physics_realtime_factor: float,
    control_period_s: float,
    reference_link_positions_m: np.ndarray | None = None,
    link_names: Sequence[str] | None = None,
    operator_to_character_scale: float | None = None,
    events: Sequence[dict[str, Any]] = (),
) -> dict[str, Any]:
    """The run's metrics dict (keys `METRIC_KEYS` and a few more), SI units.

    ``fall_times_s`` are the times [s] the fall condition began (one, or more when the run
    resets after each fall); ``fell`` is whether there was any, ``fall_time_s`` the first.

    ``reference_link_positions_m`` (T, links, 3) are the retargeted reference pose's link
    origins at each tick (from `reference_link_positions`), in ``link_names`` order; without
    them MPJPE is NaN. ``operator_to_character_scale`` is the motion stage's H_C / H_H; with it
    and ``link_names``, ``style_fidelity`` (`metrics.style_fidelity`) is filled in.

    With ``link_names``, ``anomalies`` (`metrics.anomalies.anomaly_summary`) summarises what
    went wrong, from the ticks and the run's ``events`` (the ankle flip bound's).
    """
    driven = [tick for tick in ticks if "operator_stance" in tick]
    metrics: dict[str, Any] = {
        "fell": bool(fall_times_s),
        "fall_time_s": float(fall_times_s[0]) if fall_times_s else None,
        "fall_count": len(fall_times_s),
        "fall_times_s": [float(t) for t in fall_times_s],
        "duration_s": float(simulated_s),
        "realtime_factor": simulated_s / loop_wall_s if loop_wall_s > 0 else float("nan"),
        "physics_realtime_factor": float(physics_realtime_factor),
        "control_ticks": len(ticks),
    }
    metrics["realtime_ratio"] = metrics["realtime_factor"] / metrics["physics_realtime_factor"]
    if len(driven) >= 2:
        times = np.array([tick["time_s"] for tick in driven])
        delays = sync_delays(
            times,
            [tick["operator_stance"] for tick in driven],
            [tick["contact"] for tick in driven],
        )
        metrics.update(
            sync_delay_max_s=delays.max_s,
            sync_delay_mean_s=delays.mean_s,
            unmatched_transitions=delays.unmatched,
            operator_transitions=int(len(delays.delays_s)),
        )
        # DESIGN.md: the operator's scaled COM velocity (older runs recorded only the target).
        operator_key = (
            "operator_com_velocity_m_per_s"
            if all("operator_com_velocity_m_per_s" in tick for tick in driven)
            else "target_com_velocity_m_per_s"
        )
        operator_velocity = np.array([tick[operator_key] for tick in driven])
        character_velocity = np.array([tick["com_velocity_m_per_s"] for tick in driven])
        metrics["com_lag_s"] = com_lag_s(operator_velocity, character_velocity, control_period_s)
        metrics["character_steps"] = (
            single_stances_entered([tick["stance"] for tick in driven])
            if all("stance" in tick for tick in driven)
            else None
        )
        metrics["operator_steps"] = single_stances_entered(
            [tick["operator_stance"] for tick in driven]
        )
    else:
        metrics.update(
            sync_delay_max_s=float("nan"),
            sync_delay_mean_s=float("nan"),
            unmatched_transitions=0,
            operator_transitions=0,
            com_lag_s=float("nan"),
            character_steps=0,
            operator_steps=0,
        )
    if link_names is not None and operator_to_character_scale is not None:
        metrics["operator_to_character_scale"] = float(operator_to_character_scale)
        metrics["style_fidelity"] = style_fidelity(ticks, link_names, operator_to_character_scale)
        with_operator = [tick for tick in driven if "operator_com_position_m" in tick]
        metrics["com_travel_ratio"] = metrics["com_travel_direction_error_deg"] = float("nan")
        if len(with_operator) >= 2:
            character_com = np.array([tick["com_position_m"] for tick in with_operator])
            operator_com = np.array([tick["operator_com_position_m"] for tick in with_operator])
            metrics["com_travel_ratio"] = com_travel_ratio(
                character_com, operator_com, operator_to_character_scale
            )
            metrics["com_travel_direction_error_deg"] = com_travel_direction_error_deg(
                character_com, operator_com
            )
    if link_names is not None and ticks:
        anomalies = detect_anomalies(ticks, events, link_names=link_names, sole=SoleGeometry())
        metrics["anomalies"] = anomaly_summary(anomalies, metrics["fall_time_s"])
    metrics["mpjpe_local_mm"] = float("nan")
    metrics["mpjpe_global_mm"] = float("nan")
    if reference_link_positions_m is not None and link_names is not None and len(ticks):
        index = [list(link_names).index(name) for name in MPJPE_LINKS]
        with_reference = [k for k, tick in enumerate(ticks) if "target_root_position_m" in tick]
        if with_reference:
            character = np.array([ticks[k]["link_positions_m"] for k in with_reference])[:, index]
            reference = np.asarray(reference_link_positions_m)[with_reference][:, index]
            character_heading = heading_of_root_rad(
                np.array([ticks[k]["root_orientation_xyzw"] for k in with_reference])
            )
            reference_heading = heading_of_root_rad(
                np.array([ticks[k]["target_root_orientation_xyzw"] for k in with_reference])
            )
            metrics["mpjpe_global_mm"] = mpjpe_global_mm(character, reference)
            metrics["mpjpe_local_mm"] = mpjpe_local_mm(
                character, reference, character_heading, reference_heading
            )
    return metrics
