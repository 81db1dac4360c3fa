"""What went wrong, tick by tick: a failure analysis of a recorded run (issue 5).

Each detector reads the run's trajectory.jsonl records (and the §6.4 bound events of
events.jsonl) and marks the ticks where one thing is outside what a balanced character does:

- ``foot_slide``: a foot the stance machine keeps on the ground, and touching it, has its
  ankle more than ``slide_limit_m`` horizontally from where it was when the machine put it
  down (the point the motion stage keeps its target on); peak [m].
- ``foot_roll`` / ``foot_pitch``: the sole of a foot touching the ground tilted from level by
  more than ``tilt_limit_rad`` about the foot's forward axis (roll, left edge up positive) or
  its sideways axis (pitch, toe up positive); peak |angle| [rad].
- ``stance_foot_off_ground``: the stance machine says stance, the foot touches nothing; peak:
  the height of the sole's lowest corner [m].
- ``flight``: neither foot touches the ground; peak: the lower foot's lowest sole corner [m].
- ``foot_spin``: a foot touching the ground turns about its sole's normal faster than
  ``yaw_rate_limit_rad_per_s``; peak |yaw rate| [rad/s].
- ``com_outside_support``: the COM's ground projection lies outside the convex hull of the
  soles touching the ground by more than ``com_outside_limit_m``; peak distance [m].
- ``torque_saturation``: a joint's requested torque norm above its limit (the tick's
  ``torque_over_limit`` record, requested / limit); peak ratio.
- ``root_orientation_error``: the root's angle from its target orientation [rad].
- ``pelvis_height_error``: |root height - the reference pelvis height| [m].
- ``ankle_flip_bound``: the §6.4 ankle flip bound binding (events ``ankle_flip``); peak
  requested / limit.
- ``sole_overload``: a foot touching the ground whose ankle torque needs more of its sole
  than there is under the foot's load (`control.force_distribution.sole_torque_share`
  above 1: the foot must tip about an edge); peak share.

Active ticks become anomalies (one per kind and place): runs of active ticks, with gaps up to
``merge_gap_s`` bridged so that contact chatter reads as one episode; an anomaly ends at the
first inactive tick after it (or one tick period after the last tick).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from styleteleop.control.force_distribution import SoleGeometry, sole_torque_share
from styleteleop.processing.quaternion import vector_norm
from styleteleop.sim.character import FOOT_FORWARD_IN_FOOT, FOOT_LEFT_IN_FOOT, FOOT_UP_IN_FOOT

SIDES = ("left", "right")
ANKLE_LINKS = {"left": "left_ankle", "right": "right_ankle"}
FEET_ON_GROUND = {"DS": SIDES, "LS": ("left",), "RS": ("right",), "FL": ()}
# kind -> (unit of its peak, what the peak is): the report's table and legend.
ANOMALY_KINDS: dict[str, tuple[str, str]] = {
    "foot_slide": ("m", "ankle distance from its plant point"),
    "foot_roll": ("rad", "sole roll from level"),
    "foot_pitch": ("rad", "sole pitch from level"),
    "stance_foot_off_ground": ("m", "lowest sole corner height"),
    "flight": ("m", "lowest sole corner height of the lower foot"),
    "foot_spin": ("rad/s", "foot yaw rate about its sole normal"),
    "com_outside_support": ("m", "COM projection's distance outside the support polygon"),
    "torque_saturation": ("", "requested torque norm / limit"),
    "root_orientation_error": ("rad", "root angle from its target"),
    "pelvis_height_error": ("m", "|root height - reference pelvis height|"),
    "ankle_flip_bound": ("", "requested ankle torque norm / flip bound"),
    "sole_overload": ("", "ankle torque / what the sole holds under the foot's load"),
}


@dataclass(frozen=True)
class AnomalyConfig:
    """Thresholds of the detectors. Defaults: issue 5's 2 cm slide and 10 deg tilt; round
    values for the rest (1 rad/s of spin, 1 cm outside the support, 20 deg of root error,
    5 cm of pelvis height error). A standing run is not free of them: on clip:stand (20 s,
    3 heights x 3 seeds) the grounded feet turn 5-37 deg in 20-30 ms bursts of up to
    100-400 deg/s and slide 2-10 cm (README, "Failure analysis")."""

    slide_limit_m: float = 0.02
    tilt_limit_rad: float = math.radians(10.0)
    yaw_rate_limit_rad_per_s: float = 1.0
    com_outside_limit_m: float = 0.01
    root_orientation_error_limit_rad: float = math.radians(20.0)
    pelvis_height_error_limit_m: float = 0.05
    merge_gap_s: float = 0.03

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(
                    f"AnomalyConfig.{field.name} must be a finite number >= 0, got {value}"
                )


@functools.cache
@dataclass(frozen=True)
class Anomaly:
    """One episode of one kind at one place (a foot, a joint, the COM, the root): from
    ``start_s`` to ``end_s`` [s]; ``peak`` in the kind's unit (`ANOMALY_KINDS`) at
    ``peak_time_s``."""

    kind: str
    where: str
    start_s: float
    end_s: float
    peak: float
    peak_time_s: float

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


# --- the equations, on arrays ---------------------------------------------------------------


def sole_tilt_rad(foot_orientations_in_world_xyzw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(roll, pitch) [rad], each (T,): the elevation of the foot's left axis (roll, left edge
    up positive) and of its forward axis (pitch, toe up positive) above the ground plane."""
    rotation = Rotation.from_quat(np.asarray(foot_orientations_in_world_xyzw, dtype=float))
    left_z = rotation.apply(FOOT_LEFT_IN_FOOT)[:, 2]
    forward_z = rotation.apply(FOOT_FORWARD_IN_FOOT)[:, 2]
    return np.arcsin(np.clip(left_z, -1, 1)), np.arcsin(np.clip(forward_z, -1, 1))


def foot_yaw_rate_rad_per_s(
    times_s: np.ndarray, foot_orientations_in_world_xyzw: np.ndarray
) -> np.ndarray:
    """(T,) the foot's rate of turn about its sole's normal [rad/s] (the vertical for a level
    foot): the mean angular velocity since the previous tick (the rotation vector of
    R_k R_{k-1}^T over the time between them, world frame) along the sole normal at tick k;
    0 at the first tick. A foot tipping about its own edge is no spin, even tilted."""
    rotation = Rotation.from_quat(np.asarray(foot_orientations_in_world_xyzw, dtype=float))
    rate = np.zeros(len(rotation))
    if len(rotation) > 1:
        turn_in_world = (rotation[1:] * rotation[:-1].inv()).as_rotvec()
        normal_in_world = rotation[1:].apply(FOOT_UP_IN_FOOT)
        rate[1:] = np.einsum("ij,ij->i", turn_in_world, normal_in_world) / np.diff(
            np.asarray(times_s, dtype=float)
        )
    return rate


def sole_corners_in_world_m(
    ankle_positions_in_world_m: np.ndarray,
    foot_orientations_in_world_xyzw: np.ndarray,
    sole: SoleGeometry,
) -> np.ndarray:
    """(T, 4, 3) the sole's corners [m, world] from the ankle link's poses (T, 3), (T, 4)."""
    rotation = Rotation.from_quat(np.asarray(foot_orientations_in_world_xyzw, dtype=float))
    corners = sole.corners_in_foot_m()
    in_world = [rotation.apply(corner) for corner in corners]  # 4 x (T, 3)
    return np.asarray(ankle_positions_in_world_m, dtype=float)[:, None, :] + np.stack(in_world, 1)


def distance_outside_convex_hull_m(point_xy: np.ndarray, points_xy: np.ndarray) -> float:
    """How far [m] the 2-D point lies outside the convex hull of ``points_xy`` (n >= 3, not all
    on a line); 0 inside or on it."""
    hull = ConvexHull(np.asarray(points_xy, dtype=float))
    point = np.asarray(point_xy, dtype=float)
    # Facet equations [a, b, c]: a x + b y + c <= 0 inside, (a, b) a unit outward normal.
    if np.max(hull.equations[:, :2] @ point + hull.equations[:, 2]) <= 0:
        return 0.0
    vertices = hull.points[hull.vertices]
    starts, ends = vertices, np.roll(vertices, -1, axis=0)
    edges = ends - starts
    along = np.clip(np.einsum("ij,ij->i", point - starts, edges) / np.sum(edges**2, 1), 0, 1)
    nearest = starts + along[:, None] * edges
    return float(np.min(np.linalg.norm(nearest - point, axis=1)))


def slide_from_plant_m(stance: Sequence[bool], ankle_xy_in_world_m: np.ndarray) -> np.ndarray:
    """(T,) the ankle's horizontal distance [m] from its plant point: where it was at the first
    tick of each stretch of ``stance`` ticks (the stance machine putting the foot down); NaN
    outside stance."""
    slide = np.full(len(stance), np.nan)
    plant = None
    for k, planted in enumerate(stance):
        if not planted:
            plant = None
            continue
        if plant is None:
            plant = ankle_xy_in_world_m[k]
        slide[k] = float(np.linalg.norm(ankle_xy_in_world_m[k] - plant))
    return slide


def orientation_error_rad(
    orientations_xyzw: np.ndarray, target_orientations_xyzw: np.ndarray
) -> np.ndarray:
    """(T,) the angle [rad] of the rotation from each target orientation to the actual one."""
    actual = Rotation.from_quat(np.asarray(orientations_xyzw, dtype=float))
    target = Rotation.from_quat(np.asarray(target_orientations_xyzw, dtype=float))
    return (target.inv() * actual).magnitude()


def torque_over_limit(total_nm: np.ndarray, model: Any) -> dict[str, float]:
    """The joints whose requested torque norm [N m] (``total_nm``: a `ControlOutput.total`,
    over the DoF vector) exceeds the joint's `JointSpec.torque_limit_nm`: name -> requested /
    limit. Empty when none does (the usual case, so a tick record stays short)."""
    over = {}
    for spec in model.actuated_joints:
        limit = spec.torque_limit_nm
        # np.linalg.norm's own arithmetic without its ~2 us of dispatch (once per joint per tick).
        requested = vector_norm(total_nm[spec.dof_start : spec.dof_start + spec.dof_count])
        if limit > 0 and requested > limit:
            over[spec.name] = requested / limit
    return over


def active_intervals(
    times_s: np.ndarray, active: np.ndarray, values: np.ndarray, merge_gap_s: float
) -> list[tuple[float, float, float, float]]:
    """(start [s], end [s], peak, peak time [s]) of each run of active ticks, runs whose gap
    (from one run's end to the next one's start) is at most ``merge_gap_s`` joined. A run ends
    at the first inactive tick after it, or one tick period after the last tick. The peak is
    the largest of ``values`` over the run's active ticks."""
    times_s = np.asarray(times_s, dtype=float)
    active = np.asarray(active, dtype=bool)
    if not active.any():
        return []
    period_s = float(np.median(np.diff(times_s))) if len(times_s) > 1 else 1.0 / 133.0
    ends_at = np.append(times_s[1:], times_s[-1] + period_s)
    flags = np.concatenate([[False], active, [False]]).astype(int)
    starts = np.flatnonzero(np.diff(flags) == 1)
    stops = np.flatnonzero(np.diff(flags) == -1)  # exclusive
    runs: list[list[int]] = []
    for start, stop in zip(starts, stops, strict=True):
        if runs and times_s[start] - ends_at[runs[-1][1] - 1] <= merge_gap_s + 1e-9:
            runs[-1][1] = stop
        else:
            runs.append([start, stop])
    intervals = []
    for start, stop in runs:
        ticks = np.flatnonzero(active[start:stop]) + start
        peak = ticks[int(np.argmax(values[ticks]))]
        intervals.append(
            (
                float(times_s[start]),
                float(ends_at[stop - 1]),
                float(values[peak]),
                float(times_s[peak]),
            )
        )
    return intervals


# --- from recorded ticks ------------------------------------------------------------------------


def detect_anomalies(
    ticks: Sequence[Mapping[str, Any]],
    events: Sequence[Mapping[str, Any]] = (),
    *,
    link_names: Sequence[str],
    sole: SoleGeometry,
    config: AnomalyConfig | None = None,
) -> list[Anomaly]:
    """Every anomaly of a run, sorted by start time: ``ticks`` are trajectory.jsonl records
    (`teleop._tick_record`), ``events`` events.jsonl's, ``link_names`` the order of
    ``link_positions_m``. A detector whose fields no tick records finds nothing."""
    config = config or AnomalyConfig()
    found: list[Anomaly] = []
    if not ticks:
        return found
    times_s = np.array([tick["time_s"] for tick in ticks], dtype=float)

    def add(kind: str, where: str, active: np.ndarray, values: np.ndarray) -> None:
        for start, end, peak, peak_time in active_intervals(
            times_s, active, values, config.merge_gap_s
        ):
            found.append(Anomaly(kind, where, start, end, peak, peak_time))

    contacts = [tick.get("contact") for tick in ticks]
    # PyBullet reports contact points only after a physics step: the tick at t = 0 has none.
    has_contact = np.array([c in FEET_ON_GROUND for c in contacts]) & (times_s > 0)
    on_ground = {
        side: np.array([side in FEET_ON_GROUND.get(c, ()) for c in contacts]) & has_contact
        for side in SIDES
    }
    stances = [tick.get("stance") for tick in ticks]
    in_stance = {
        side: np.array([s in FEET_ON_GROUND and side in FEET_ON_GROUND[s] for s in stances])
        for side in SIDES
    }
    feet = _foot_poses(ticks, link_names)
    lowest_m: dict[str, np.ndarray] = {}
    corners: dict[str, np.ndarray] = {}
    for side, (ankle, orientation) in feet.items():
        corners[side] = sole_corners_in_world_m(ankle, orientation, sole)
        lowest_m[side] = corners[side][:, :, 2].min(axis=1)
        # Only while the foot touches the ground: one in the air is stance_foot_off_ground.
        slide = np.nan_to_num(slide_from_plant_m(in_stance[side], ankle[:, :2]), nan=0.0)
        add("foot_slide", side, on_ground[side] & (slide > config.slide_limit_m), slide)
        roll, pitch = sole_tilt_rad(orientation)
        for kind, angle in (("foot_roll", roll), ("foot_pitch", pitch)):
            add(
                kind, side, on_ground[side] & (np.abs(angle) > config.tilt_limit_rad), np.abs(angle)
            )
        spin = np.abs(foot_yaw_rate_rad_per_s(times_s, orientation))
        spinning = on_ground[side] & (spin > config.yaw_rate_limit_rad_per_s)
        add("foot_spin", side, spinning, spin)
        add(
            "stance_foot_off_ground",
            side,
            in_stance[side] & has_contact & ~on_ground[side],
            lowest_m[side],
        )
    flight = has_contact & ~on_ground["left"] & ~on_ground["right"]
    if len(lowest_m) == 2:
        add("flight", "both feet", flight, np.minimum(lowest_m["left"], lowest_m["right"]))
    else:
        add("flight", "both feet", flight, np.zeros(len(ticks)))
    if len(corners) == 2:
        add(
            "com_outside_support",
            "com",
            *_over(_com_outside_support_m(ticks, on_ground, corners), config.com_outside_limit_m),
        )
    _add_torque_saturation(ticks, add)
    for side in SIDES:
        share = np.nan_to_num(sole_torque_shares(ticks, side, sole), nan=0.0)
        add("sole_overload", side, on_ground[side] & (share > 1.0), share)
    _add_tracking_errors(ticks, config, add)
    _add_bound_events(times_s, events, add)
    order = list(ANOMALY_KINDS)
    found.sort(key=lambda a: (a.start_s, order.index(a.kind), a.where))
    return found


def _over(values: np.ndarray, limit: float) -> tuple[np.ndarray, np.ndarray]:
    """(active where values > limit (NaN never is), the values with NaN as 0)."""
    clean = np.nan_to_num(values, nan=0.0)
    return clean > limit, clean


def _foot_poses(
    ticks: Sequence[Mapping[str, Any]], link_names: Sequence[str]
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """side -> (ankle positions (T, 3) [m, world], orientations (T, 4) xyzw), when every tick
    records both (the loop records them on every tick)."""
    if not all("link_positions_m" in t and "foot_orientations_xyzw" in t for t in ticks):
        return {}
    links = np.array([tick["link_positions_m"] for tick in ticks], dtype=float)
    return {
        side: (
            links[:, list(link_names).index(ANKLE_LINKS[side])],
            np.array([tick["foot_orientations_xyzw"][side] for tick in ticks], dtype=float),
        )
        for side in SIDES
    }


def _com_outside_support_m(
    ticks: Sequence[Mapping[str, Any]],
    on_ground: Mapping[str, np.ndarray],
    corners: Mapping[str, np.ndarray],
) -> np.ndarray:
    """(T,) the COM projection's distance [m] outside the hull of the grounded soles' corners
    (NaN with no foot down: flight is its own anomaly)."""
    outside = np.full(len(ticks), np.nan)
    for k, tick in enumerate(ticks):
        down = [corners[side][k, :, :2] for side in SIDES if on_ground[side][k]]
        if down and "com_position_m" in tick:
            outside[k] = distance_outside_convex_hull_m(
                np.asarray(tick["com_position_m"][:2], dtype=float), np.concatenate(down)
            )
    return outside


def sole_torque_shares(
    ticks: Sequence[Mapping[str, Any]], side: str, sole: SoleGeometry
) -> np.ndarray:
    """(T,) `sole_torque_share` of one foot per tick record (the recorded ankle torque in the
    foot's frame and the foot's normal force); NaN where the foot is unloaded or the tick
    lacks either field (runs recorded before session 7)."""
    shares = np.full(len(ticks), np.nan)
    for k, tick in enumerate(ticks):
        torques = tick.get("ankle_torques_in_foot_nm") or {}
        loads = tick.get("foot_normal_forces_n") or {}
        if side in torques and side in loads:
            share = sole_torque_share(np.asarray(torques[side], dtype=float), loads[side], sole)
            if share is not None:
                shares[k] = share
    return shares


def _add_torque_saturation(ticks: Sequence[Mapping[str, Any]], add: Any) -> None:
    joints = sorted({name for tick in ticks for name in tick.get("torque_over_limit", {})})
    for joint in joints:
        ratio = np.array([tick.get("torque_over_limit", {}).get(joint, 0.0) for tick in ticks])
        add("torque_saturation", joint, ratio > 1.0, ratio)


def _add_tracking_errors(
    ticks: Sequence[Mapping[str, Any]], config: AnomalyConfig, add: Any
) -> None:
    driven = [
        k
        for k, tick in enumerate(ticks)
        if all(
            key in tick
            for key in (
                "root_orientation_xyzw",
                "root_position_m",
                "target_root_orientation_xyzw",
                "target_root_position_m",
            )
        )
    ]
    if not driven:
        return
    angle = np.zeros(len(ticks))
    height = np.zeros(len(ticks))
    angle[driven] = orientation_error_rad(
        np.array([ticks[k]["root_orientation_xyzw"] for k in driven], dtype=float),
        np.array([ticks[k]["target_root_orientation_xyzw"] for k in driven], dtype=float),
    )
    height[driven] = np.abs(
        np.array([ticks[k]["root_position_m"][2] for k in driven], dtype=float)
        - np.array([ticks[k]["target_root_position_m"][2] for k in driven], dtype=float)
    )
    add("root_orientation_error", "root", angle > config.root_orientation_error_limit_rad, angle)
    add("pelvis_height_error", "root", height > config.pelvis_height_error_limit_m, height)


def _add_bound_events(times_s: np.ndarray, events: Sequence[Mapping[str, Any]], add: Any) -> None:
    """The ankle flip bound's events (one per tick while it binds) onto the tick timeline."""
    flips: dict[str, np.ndarray] = {}
    for event in events:
        if event.get("kind") != "ankle_flip":
            continue
        tick = int(np.clip(np.searchsorted(times_s, event["time_s"] - 1e-9), 0, len(times_s) - 1))
        ratio = flips.setdefault(str(event.get("where")), np.zeros(len(times_s)))
        ratio[tick] = max(ratio[tick], float(event["requested"]) / float(event["limit"]))
    for where in sorted(flips):
        add("ankle_flip_bound", where, flips[where] > 0, flips[where])


def anomaly_summary(anomalies: Sequence[Anomaly], fall_time_s: float | None) -> dict[str, Any]:
    """metrics.json's ``anomalies``: counts per kind, the first anomaly of each kind, the first
    one that began before the fall (before the run's end if it did not fall), and the first of
    each kind before it, in time order (the sequence leading to the fall)."""
    before = [a for a in anomalies if fall_time_s is None or a.start_s < fall_time_s]
    first: dict[str, Anomaly] = {}
    for anomaly in anomalies:
        first.setdefault(anomaly.kind, anomaly)
    sequence: dict[str, Anomaly] = {}
    for anomaly in before:
        sequence.setdefault(anomaly.kind, anomaly)
    return {
        "counts": {kind: sum(a.kind == kind for a in anomalies) for kind in ANOMALY_KINDS},
        "first": {kind: a.to_dict() for kind, a in first.items()},
        "first_before_fall": before[0].to_dict() if before else None,
        "sequence_before_fall": [a.to_dict() for a in sequence.values()],
    }


def format_peak(peak: float, unit: str) -> str:
    """A peak for people: angles in degrees, the rest in their SI unit."""
    if unit == "rad":
        return f"{math.degrees(peak):.1f} deg"
    if unit == "rad/s":
        return f"{math.degrees(peak):.0f} deg/s"
    return f"{peak:.3g} {unit}".strip()


def format_anomaly_sequence(summary: Mapping[str, Any], fall_time_s: float | None) -> str:
    """The summary's sequence of first anomalies as text lines: time, kind, where, peak."""
    lines = []
    for item in summary["sequence_before_fall"]:
        unit = ANOMALY_KINDS[item["kind"]][0]
        peak = item["peak"]
        shown = format_peak(peak, unit)
        lines.append(
            f"{item['start_s']:7.3f} s  {item['kind']:<24} {item['where']:<14} peak {shown}"
        )
    lines.append("   fall: " + ("none" if fall_time_s is None else f"{fall_time_s:.3f} s"))
    return "\n".join(lines)
