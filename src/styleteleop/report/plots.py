"""The report's plots (matplotlib, Agg), each a function of a `RunData` returning a Figure.

A plot draws what the run recorded: a missing optional series is left out and named in
``notes``; a plot with nothing to draw raises `PlotSkipped`, which the report turns into a
note. Character series come from the simulated state, "target" series from the motion stage
(the retargeted reference), "operator" series from the operator frames the run consumed.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from styleteleop.capture.joints import Joint  # noqa: E402
from styleteleop.control.force_distribution import SoleGeometry  # noqa: E402
from styleteleop.metrics.anomalies import ANOMALY_KINDS, SIDES, Anomaly, sole_torque_shares  # noqa: E402
from styleteleop.metrics.locomotion import horizontal_travel_m  # noqa: E402
from styleteleop.metrics.style_fidelity import StyleSeries  # noqa: E402
from styleteleop.motion.features import leg_plane_normal_in_world  # noqa: E402
from styleteleop.report.run_data import RunData, Series  # noqa: E402


@functools.cache
def character_link_names() -> tuple[str, ...]:
    """`CharacterModel.link_names`: the order of trajectory.jsonl's link_positions_m."""
    from styleteleop.sim.character import load_character_model

    return load_character_model().link_names


def _link_index(name: str) -> int:
    return character_link_names().index(name)


STATE_COLOURS = {"DS": "tab:green", "LS": "tab:blue", "RS": "tab:orange", "FL": "tab:red"}
SIDE_COLOURS = {"left": "tab:blue", "right": "tab:red"}
BALL_KEY = ("ball_position_m",)  # the resting ball's centre [m, world], per tick
FALLBACK_WEIGHT_KEY = "input_fallback_weight"
INPUT_LOST, INPUT_RESUMED = "input_lost", "input_resumed"
FEET_ON_GROUND = {"DS": ("left", "right"), "LS": ("left",), "RS": ("right",), "FL": ()}
FIGURE_SIZE_IN = (9.0, 4.0)
# A foot that touches down for less than this is chattering, not stepping: in a 1.2 s clip:walk
# run the left foot's touches last 7-45 ms while it skims the ground, its plants 80-100 ms.
FOOTSTEP_MIN_DOWN_S = 0.05


class PlotSkipped(Exception):
    """The run recorded nothing this plot draws; the message says what is missing."""


@dataclass(frozen=True)
class PlotSpec:
    """One plot of the report: its title, what it shows, and the function drawing it."""

    title: str
    caption: str
    draw: Callable[[RunData, list[str]], Figure]


def _mark_fall(run: RunData, axes: Sequence[plt.Axes]) -> None:
    fall_s = run.fall_time_s
    if fall_s is None:
        return
    for axis in axes:
        axis.axvline(fall_s, color="black", ls=":", lw=1.2)
    axes[0].annotate(
        "fall",
        (fall_s, 1.0),
        xycoords=("data", "axes fraction"),
        ha="right",
        va="bottom",
        fontsize=8,
    )


def state_intervals(
    times_s: np.ndarray, states: Sequence[str], period_s: float
) -> dict[str, list[tuple[float, float]]]:
    """(start [s], length [s]) of each run of one state along a sampled timeline; the last
    sample lasts ``period_s``. Keys: the states that occur."""
    intervals: dict[str, list[tuple[float, float]]] = {}
    if len(states) == 0:
        return intervals
    ends = np.append(times_s[1:], times_s[-1] + period_s)
    start = 0
    for k in range(1, len(states) + 1):
        if k == len(states) or states[k] != states[start]:
            intervals.setdefault(states[start], []).append(
                (float(times_s[start]), float(ends[k - 1] - times_s[start]))
            )
            start = k
    return intervals


def _tick_period_s(times_s: np.ndarray) -> float:
    return float(np.median(np.diff(times_s))) if len(times_s) > 1 else 1.0 / 133.0


def draw_stance_timelines(run: RunData, notes: list[str]) -> Figure:
    """Figure 11 style: the operator's stance (FSM on the operator's feet), the character's
    stance (the FSM driving its control) and its actual foot contacts, on one time axis; below
    them, when recorded, the single and double stance durations the walker times its swing by
    (``walker_timing_s``)."""
    rows = [
        ("operator stance", "operator_stance"),
        ("character stance (FSM)", "stance"),
        ("character contact", "contact"),
    ]
    timelines = []
    for label, key in rows:
        times_s, states = run.labels(key)
        if states:
            timelines.append((label, times_s, states))
        else:
            notes.append(f"{label}: not recorded ({key})")
    if not timelines:
        raise PlotSkipped("no stance or contact recorded")
    timing = run.series("walker_timing_s", shape=(2,))
    height = 0.7 * len(timelines) + 1.4
    if timing is None:
        figure, axis = plt.subplots(figsize=(9.0, height), layout="constrained")
    else:
        figure, (axis, timing_axis) = plt.subplots(
            2,
            1,
            figsize=(9.0, height + 1.6),
            sharex=True,
            height_ratios=(height, 1.6),
            layout="constrained",
        )
    seen = set()
    for row, (_, times_s, states) in enumerate(reversed(timelines)):
        for state, spans in state_intervals(times_s, states, _tick_period_s(times_s)).items():
            axis.broken_barh(
                spans,
                (row - 0.35, 0.7),
                color=STATE_COLOURS[state],
                label=None if state in seen else state,
            )
            seen.add(state)
    axis.set_yticks(range(len(timelines)), [label for label, _, _ in reversed(timelines)])
    axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, title="state")
    axis.grid(axis="x", alpha=0.3)
    if timing is None:
        axis.set_xlabel("time [s]")
        _mark_fall(run, [axis])
        return figure
    # The walker's swing timing: its own until the operator walks steadily, then the
    # operator's rhythm (the default method's compensation, README "The operator's rhythm").
    for column, label in enumerate(("single stance", "double stance")):
        timing_axis.step(timing.times_s, timing.values[:, column], where="post", label=label)
    timing_axis.set_ylabel("walker's\ntiming [s]")
    timing_axis.set_xlabel("time [s]")
    timing_axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    timing_axis.grid(alpha=0.3)
    _mark_fall(run, [axis, timing_axis])
    return figure


def footsteps_in_world_m(
    contacts: Sequence[str],
    ankle_positions_in_world_m: dict[str, np.ndarray],
    min_down_ticks: int = 1,
) -> dict[str, np.ndarray]:
    """Where each foot was planted: per side, (n, 3) ankle positions [m] at the ticks where
    that foot comes onto the ground (or is down at the first tick) and then stays down for
    at least ``min_down_ticks`` ticks (shorter touches are contact chatter, not steps)."""
    steps: dict[str, np.ndarray] = {}
    for side, ankle in ankle_positions_in_world_m.items():
        down = np.array([side in FEET_ON_GROUND[contact] for contact in contacts], dtype=bool)
        landings = []
        for k in np.flatnonzero(down & ~np.concatenate(([False], down[:-1]))):
            lifted = np.flatnonzero(~down[k:])
            down_ticks = int(lifted[0]) if lifted.size else len(down) - k
            if down_ticks >= min_down_ticks:
                landings.append(k)
        steps[side] = np.asarray(ankle, dtype=float)[landings].reshape(-1, 3)
    return steps


def _link_series(run: RunData) -> Series | None:
    return run.series("link_positions_m", shape=(len(character_link_names()), 3))


def draw_com_top_view(run: RunData, notes: list[str]) -> Figure:
    """Figure 13 style: the character's COM and the target COM seen from above (world X, Y),
    with the footsteps (ankle positions where each foot was planted for at least
    `FOOTSTEP_MIN_DOWN_S`)."""
    com = run.series("com_position_m", shape=(3,))
    if com is None:
        raise PlotSkipped("no com_position_m recorded")
    figure, axis = plt.subplots(figsize=(7.0, 5.5), layout="constrained")
    axis.plot(com.values[:, 0], com.values[:, 1], color="black", lw=1.6, label="character COM")
    axis.plot(*com.values[0, :2], "k^", ms=7, label="start")
    target = run.series("target_com_position_m", shape=(3,))
    if target is None:
        notes.append("target COM: not recorded (target_com_position_m)")
    else:
        axis.plot(
            target.values[:, 0],
            target.values[:, 1],
            color="tab:purple",
            ls="--",
            label="target COM",
        )
    _draw_footsteps(axis, run, notes)
    ball = run.series(*BALL_KEY, shape=(3,))
    if ball is not None:
        axis.plot(*ball.values[0, :2], "o", color="tab:red", mfc="none", ms=9, label="ball start")
        axis.plot(ball.values[:, 0], ball.values[:, 1], color="tab:red", lw=1.6, label="ball")
    _finish_top_view(axis, legend_outside=False)
    return figure


def _finish_top_view(axis: plt.Axes, legend_outside: bool = True) -> None:
    """Labels, equal scales, grid and legend of a view from above (world X, Y)."""
    axis.set(xlabel="world X [m]", ylabel="world Y [m]")
    axis.set_aspect("equal", adjustable="datalim")
    axis.grid(alpha=0.3)
    if legend_outside:
        axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    else:
        axis.legend(loc="best", fontsize=8)


def _draw_footsteps(axis: plt.Axes, run: RunData, notes: list[str]) -> None:
    """The ankle positions where each foot was planted for at least `FOOTSTEP_MIN_DOWN_S`."""
    links = _link_series(run)
    times_s, contacts = run.labels("contact")
    if links is None or len(contacts) != len(links.lines):
        notes.append("footsteps: need contact and link_positions_m on every tick")
        return
    ankles = {side: links.values[:, _link_index(f"{side}_ankle")] for side in SIDE_COLOURS}
    min_down_ticks = max(1, round(FOOTSTEP_MIN_DOWN_S / _tick_period_s(times_s)))
    for side, steps in footsteps_in_world_m(contacts, ankles, min_down_ticks).items():
        axis.plot(
            steps[:, 0],
            steps[:, 1],
            "s",
            ms=9,
            mfc="none",
            mew=2,
            color=SIDE_COLOURS[side],
            label=f"{side} footstep ({len(steps)})",
        )


def _horizontal_speed_m_per_s(velocity: np.ndarray) -> np.ndarray:
    return np.linalg.norm(velocity[:, :2], axis=1)


def draw_com_height_and_speed(run: RunData, notes: list[str]) -> Figure:
    """COM height [m] and horizontal COM speed [m/s] of the character against the target."""
    com = run.series("com_position_m", shape=(3,))
    velocity = run.series("com_velocity_m_per_s", shape=(3,))
    if com is None and velocity is None:
        raise PlotSkipped("no com_position_m or com_velocity_m_per_s recorded")
    figure, (top, bottom) = plt.subplots(
        2, 1, figsize=(9.0, 5.5), sharex=True, layout="constrained"
    )
    pairs = [
        (top, com, "target_com_position_m", lambda v: v[:, 2], "COM height [m]"),
        (
            bottom,
            velocity,
            "target_com_velocity_m_per_s",
            _horizontal_speed_m_per_s,
            "horizontal COM speed [m/s]",
        ),
    ]
    for axis, actual, target_key, of, ylabel in pairs:
        if actual is not None:
            axis.plot(actual.times_s, of(actual.values), color="black", lw=1.5, label="character")
        target = run.series(target_key, shape=(3,))
        if target is None:
            notes.append(f"{ylabel}: no target recorded ({target_key})")
        else:
            axis.plot(
                target.times_s, of(target.values), color="tab:purple", ls="--", label="target"
            )
        axis.set_ylabel(ylabel)
        axis.grid(alpha=0.3)
        axis.legend(loc="best", fontsize=8)
    bottom.set_xlabel("time [s]")
    _mark_fall(run, [top, bottom])
    return figure


def draw_torque_terms(run: RunData, notes: list[str]) -> Figure:
    """The norm [N m] of each controller torque term over time (symlog: terms differ by
    orders of magnitude)."""
    names = sorted(
        {
            name
            for tick in run.ticks
            if isinstance(tick.get("torque_terms_norm_nm"), dict)
            for name in tick["torque_terms_norm_nm"]
        }
    )
    if not names:
        raise PlotSkipped("no torque_terms_norm_nm recorded")
    figure, axis = plt.subplots(figsize=FIGURE_SIZE_IN, layout="constrained")
    for name in names:
        term = run.series("torque_terms_norm_nm", name)
        axis.plot(term.times_s, term.values, lw=1.2, label=name)
    axis.set_yscale("symlog", linthresh=1.0)
    axis.set(xlabel="time [s]", ylabel="|torque term| [N m]")
    axis.grid(alpha=0.3)
    axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    _mark_fall(run, [axis])
    return figure


def draw_feet_load_and_sole_use(run: RunData, notes: list[str]) -> Figure:
    """Each foot's normal force [N] and how much of its sole its ankle's torque needs under
    that load (`metrics.anomalies.sole_torque_shares`; above 1 the foot must tip)."""
    loaded = [tick for tick in run.ticks if isinstance(tick.get("foot_normal_forces_n"), dict)]
    if not loaded:
        raise PlotSkipped("no foot_normal_forces_n recorded")
    times_s = np.array([tick["time_s"] for tick in loaded], dtype=float)
    figure, (top, bottom) = plt.subplots(
        2, 1, figsize=(9.0, 5.5), sharex=True, layout="constrained"
    )
    for side, colour in zip(SIDES, ("tab:blue", "tab:orange"), strict=True):
        load = [float(tick["foot_normal_forces_n"].get(side, np.nan)) for tick in loaded]
        top.plot(times_s, load, color=colour, lw=1.0, label=f"{side} foot")
        share = sole_torque_shares(loaded, side, SoleGeometry())
        bottom.plot(times_s, share, color=colour, lw=1.0, label=f"{side} foot")
    if not any("ankle_torques_in_foot_nm" in tick for tick in loaded):
        notes.append("sole use: no ankle_torques_in_foot_nm recorded")
    bottom.axhline(1.0, color="red", lw=1.0, ls="--", label="the sole's edge")
    bottom.set_yscale("symlog", linthresh=1.0)
    top.set_ylabel("normal force [N]")
    bottom.set(xlabel="time [s]", ylabel="sole use")
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
        axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    _mark_fall(run, [top, bottom])
    return figure


def draw_ball(run: RunData, notes: list[str]) -> Figure:
    """The ball resting on the ground from the start (kick-ball; `TeleopConfig.
    ball_position_in_world_m`) over time: (a) its horizontal travel from where it was placed
    and its centre's height [m]; (b) each ankle's distance to its centre [m]."""
    ball = run.series(*BALL_KEY, shape=(3,))
    if ball is None:
        raise PlotSkipped("the run has no ball (no ball_position_m recorded)")
    figure, (top, bottom) = plt.subplots(
        2, 1, figsize=(9.0, 5.0), sharex=True, layout="constrained"
    )
    top.plot(
        ball.times_s,
        horizontal_travel_m(ball.values),
        color="tab:red",
        lw=1.6,
        label="horizontal travel",
    )
    top.plot(ball.times_s, ball.values[:, 2], color="tab:red", ls="--", label="centre height")
    top.set_ylabel("ball [m]")
    top.set_title(
        "(a) the ball: travel from where it was placed, centre height (world)", fontsize=9
    )
    links = _link_series(run)
    if links is None or links.lines != ball.lines:
        notes.append("ankle-to-ball distance: needs link_positions_m on every tick with the ball")
    else:
        for side, colour in SIDE_COLOURS.items():
            ankle = links.values[:, _link_index(f"{side}_ankle")]
            bottom.plot(
                links.times_s,
                np.linalg.norm(ankle - ball.values, axis=1),
                color=colour,
                label=f"{side} ankle",
            )
    bottom.set_ylabel("distance [m]")
    bottom.set_title("(b) ankle to ball centre", fontsize=9)
    bottom.set_xlabel("time [s]")
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
        if axis.lines:
            axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    _mark_fall(run, [top, bottom])
    return figure


def input_fallback_weights(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    """(times [s], weight) at every tick: the input watch's fallback weight (0 the operator's
    targets, 1 the standing fallback's); a tick without the field has weight 0 (the run
    records it only while it is above 0)."""
    times_s = np.array([tick["time_s"] for tick in run.ticks], dtype=float)
    weights = np.zeros(len(times_s))
    recorded = run.series(FALLBACK_WEIGHT_KEY)
    if recorded is not None:
        weights[np.array(recorded.lines) - 1] = recorded.values
    return times_s, weights


def input_outages_s(events: Sequence[dict], end_s: float) -> list[tuple[float, float]]:
    """(start [s], end [s]) of each outage: an ``input_lost`` event to the next
    ``input_resumed`` (or ``end_s``, the run's end, if the input never came back)."""
    outages, lost_at = [], None
    for event in sorted(events, key=lambda e: e["time_s"]):
        if event.get("kind") == INPUT_LOST and lost_at is None:
            lost_at = float(event["time_s"])
        elif event.get("kind") == INPUT_RESUMED and lost_at is not None:
            outages.append((lost_at, float(event["time_s"])))
            lost_at = None
    if lost_at is not None:
        outages.append((lost_at, end_s))
    return outages


def draw_input_fallback(run: RunData, notes: list[str]) -> Figure:
    """The input watch (`motion.input_watch`): its fallback weight per tick, and shaded from
    each ``input_lost`` event to its ``input_resumed``."""
    times_s, weights = input_fallback_weights(run)
    end_s = float(times_s[-1])
    outages = input_outages_s(run.events, end_s)
    if not outages and not weights.any():
        raise PlotSkipped("the input was never lost (no input_lost event, fallback weight 0)")
    figure, axis = plt.subplots(figsize=(9.0, 3.0), layout="constrained")
    for k, (start, end) in enumerate(outages):
        axis.axvspan(start, end, color="0.85", label=None if k else "input lost (no fresh frame)")
    axis.plot(times_s, weights, color="tab:purple", lw=1.6, label="fallback weight")
    axis.set(xlabel="time [s]", ylabel="fallback weight", ylim=(-0.05, 1.05))
    axis.set_title("0: the operator's targets, 1: the standing fallback's", fontsize=9)
    axis.grid(alpha=0.3)
    axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    if outages and outages[-1][1] == end_s:
        notes.append(f"the input was still lost at the run's end ({end_s:.2f} s)")
    _mark_fall(run, [axis])
    return figure


def draw_anomaly_timeline(
    anomalies: Sequence[Anomaly], fall_time_s: float | None, end_s: float
) -> Figure:
    """One row per anomaly kind (`metrics.anomalies.ANOMALY_KINDS`, every kind shown so an
    empty row says "never"), a bar where each episode is active, coloured by the foot (left,
    right: the upper and lower half of the row) or grey for anything else; the first episode
    before the fall outlined; the fall a dotted line."""
    kinds = list(ANOMALY_KINDS)
    figure, axis = plt.subplots(figsize=(9.0, 0.32 * len(kinds) + 1.3), layout="constrained")
    before = [a for a in anomalies if fall_time_s is None or a.start_s < fall_time_s]
    seen = set()
    for anomaly in anomalies:
        side = next((s for s in SIDE_COLOURS if anomaly.where.startswith(s)), None)
        label = side or "other"
        row = len(kinds) - 1 - kinds.index(anomaly.kind)
        # A foot's episodes on its half of the row (left above), so the two feet never hide
        # each other; anything else spans the row.
        bottom, height = {"left": (row, 0.35), "right": (row - 0.35, 0.35)}.get(
            side, (row - 0.35, 0.7)
        )
        axis.broken_barh(
            [(anomaly.start_s, anomaly.end_s - anomaly.start_s)],
            (bottom, height),
            color=SIDE_COLOURS.get(side, "tab:gray"),
            alpha=0.8,
            label=None if label in seen else label,
        )
        seen.add(label)
    if before:
        first = before[0]
        row = len(kinds) - 1 - kinds.index(first.kind)
        axis.add_patch(
            plt.Rectangle(
                (first.start_s, row - 0.45),
                max(first.end_s - first.start_s, 0.01),
                0.9,
                fill=False,
                edgecolor="black",
                lw=1.5,
                label="first before the fall",
            )
        )
    axis.set_yticks(range(len(kinds)), list(reversed(kinds)), fontsize=8)
    axis.set_ylim(-0.6, len(kinds) - 0.4)
    axis.set_xlim(0.0, end_s)
    axis.set_xlabel("time [s]")
    axis.grid(axis="x", alpha=0.3)
    if fall_time_s is not None:
        axis.axvline(fall_time_s, color="black", ls=":", lw=1.2, label="fall")
    if seen or before or fall_time_s is not None:
        axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    return figure


def character_leg_plane_normals_in_world(
    link_positions_in_world_m: np.ndarray, side: str
) -> np.ndarray:
    """(T, 3) N of section 5.2 on the character: the plane of its hip, knee and ankle joint
    origins, with the pelvis's left axis from its right to its left hip joint (as the
    operator's N is computed, `leg_plane_normal_in_world`)."""
    index = {name: _link_index(f"{side}_{name}") for name in ("hip", "knee", "ankle")}
    normals = np.full((len(link_positions_in_world_m), 3), np.nan)
    for k, links in enumerate(link_positions_in_world_m):
        left = links[_link_index("left_hip")] - links[_link_index("right_hip")]
        left = np.array([left[0], left[1], 0.0])
        norm = np.linalg.norm(left)
        if not np.isfinite(norm) or norm == 0.0:
            continue
        try:
            normals[k] = leg_plane_normal_in_world(
                links[index["hip"]], links[index["knee"]], links[index["ankle"]], left / norm
            )
        except ValueError:  # a degenerate leg (see leg_plane_normal_in_world): no plane here
            continue
    return normals


def vertical_speed_m_per_s(times_s: np.ndarray, heights_m: np.ndarray) -> np.ndarray:
    """d(height)/dt [m/s] by central differences (one-sided at the ends); NaN for < 2 samples."""
    if len(times_s) < 2:
        return np.full(len(times_s), np.nan)
    return np.gradient(heights_m, times_s)


def draw_style_features(run: RunData, notes: list[str]) -> Figure:
    """Figure 14 style: (a) the horizontal (world X, Y) components of the right leg's plane
    normal N_r, operator and character; (b) ankle heights [m]; (c) ankle vertical speeds."""
    operator_normal = run.series("features", "leg_plane_normal_right", shape=(3,))
    links = _link_series(run)
    if links is None and operator_normal is None:
        raise PlotSkipped("no link_positions_m or features recorded")
    figure, (top, middle, bottom) = plt.subplots(
        3, 1, figsize=(9.0, 8.0), sharex=True, layout="constrained"
    )
    if operator_normal is None:
        notes.append("operator N_r: not recorded (features.leg_plane_normal_right)")
    for axis_index, (axis_name, style) in enumerate((("X", "tab:cyan"), ("Y", "tab:olive"))):
        if operator_normal is not None:
            top.plot(
                operator_normal.times_s,
                operator_normal.values[:, axis_index],
                color=style,
                ls="--",
                label=f"operator N_r {axis_name}",
            )
        if links is not None:
            normal = character_leg_plane_normals_in_world(links.values, "right")
            top.plot(
                links.times_s,
                normal[:, axis_index],
                color=style,
                label=f"character N_r {axis_name}",
            )
    top.set_ylabel("N_r component")
    top.set_title("(a) right leg-plane normal, horizontal components (world)", fontsize=9)
    operator = run.operator
    if operator is None:
        notes.append("operator ankles: no operator.k4a.json")
    for side, joint in (("left", Joint.ANKLE_LEFT), ("right", Joint.ANKLE_RIGHT)):
        colour = SIDE_COLOURS[side]
        if links is not None:
            height_m = links.values[:, _link_index(f"{side}_ankle"), 2]
            middle.plot(links.times_s, height_m, color=colour, label=f"character {side}")
            bottom.plot(
                links.times_s,
                vertical_speed_m_per_s(links.times_s, height_m),
                color=colour,
                label=f"character {side}",
            )
        if operator is not None:
            times_s = operator.timestamps_s
            height_m = operator.positions_m()[:, joint, 2]
            middle.plot(times_s, height_m, color=colour, ls="--", label=f"operator {side}")
            bottom.plot(
                times_s,
                vertical_speed_m_per_s(times_s, height_m),
                color=colour,
                ls="--",
                label=f"operator {side}",
            )
    middle.set_ylabel("ankle height [m]")
    middle.set_title("(b) ankle heights (world Z)", fontsize=9)
    bottom.set_ylabel("ankle vertical speed [m/s]")
    bottom.set_title("(c) ankle vertical speeds", fontsize=9)
    bottom.set_xlabel("time [s]")
    for axis in (top, middle, bottom):
        axis.grid(alpha=0.3)
        axis.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    _mark_fall(run, [top, middle, bottom])
    return figure


def draw_style_com_trajectories(runs: dict[str, RunData], notes: list[str]) -> Figure:
    """Figure 13 (b, d, f): per style, the character's COM seen from above (world X, Y) with
    its footsteps, up to the end of the run (its fall, if it fell)."""
    if not runs:
        raise PlotSkipped("no style runs")
    figure, axes = plt.subplots(
        len(runs), 1, figsize=(8.0, 2.6 * len(runs)), layout="constrained", squeeze=False
    )
    for axis, (style, run) in zip(axes[:, 0], runs.items(), strict=True):
        com = run.series("com_position_m", shape=(3,))
        if com is None:
            notes.append(f"{style}: no com_position_m recorded")
            continue
        axis.plot(com.values[:, 0], com.values[:, 1], color="black", lw=1.6, label="COM")
        axis.plot(*com.values[0, :2], "k^", ms=7, label="start")
        style_notes: list[str] = []
        _draw_footsteps(axis, run, style_notes)
        notes.extend(f"{style}: {note}" for note in style_notes)
        fall = "" if run.fall_time_s is None else f", falls at {run.fall_time_s:.2f} s"
        axis.set_title(f"{style}{fall}", fontsize=9)
        _finish_top_view(axis)
    return figure


# Figure 14's curves: (series name, axis label, panel title).
STYLE_CURVES = (
    ("N_r_y", "N_r Y component", "(a) right leg-plane normal, Y component (world)"),
    ("ankle_height_r", "ankle height [m]", "(b) right ankle height (world Z)"),
    ("ankle_speed_r", "ankle vertical speed [m/s]", "(c) right ankle vertical speed"),
)


def draw_style_curves(
    styles: dict[str, StyleSeries], fall_times_s: dict[str, float | None]
) -> Figure:
    """Figure 14: per style (one colour each), the Y component of N_r, the right ankle's
    height and vertical speed, operator (dashed, lengths scaled by H_C / H_H) and character
    (solid), on the time axis of each run; a dotted line marks each run's fall."""
    if not styles:
        raise PlotSkipped("no style runs")
    figure, axes = plt.subplots(
        len(STYLE_CURVES), 1, figsize=(9.0, 8.0), sharex=True, layout="constrained"
    )
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, (style, series) in enumerate(styles.items()):
        colour = colours[k % len(colours)]
        for axis, (name, _, _) in zip(axes, STYLE_CURVES, strict=True):
            axis.plot(series.times_s, series.operator[name], color=colour, ls="--", lw=1.0)
            axis.plot(series.times_s, series.character[name], color=colour, lw=1.4, label=style)
            if fall_times_s.get(style) is not None:
                axis.axvline(fall_times_s[style], color=colour, ls=":", lw=1.0)
    for axis, (_, ylabel, title) in zip(axes, STYLE_CURVES, strict=True):
        axis.set_ylabel(ylabel)
        axis.set_title(title + "; dashed: operator, solid: character", fontsize=9)
        axis.grid(alpha=0.3)
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, title="style")
    axes[-1].set_xlabel("time [s]")
    return figure


def draw_style_fidelity_table(
    fidelity: dict[str, dict[str, dict[str, float]]], min_correlation: float
) -> Figure:
    """The style-fidelity table as a figure: one row per feature, one column per style; each
    cell the correlation and amplitude ratio (character / operator), then the delayed
    correlation and its delay, coloured by the correlation, outlined in red below
    ``min_correlation``."""
    styles = list(fidelity)
    features = list(dict.fromkeys(name for table in fidelity.values() for name in table))
    if not features:
        raise PlotSkipped("no style fidelity computed")
    correlations = np.array(
        [[fidelity[s].get(f, {}).get("correlation", np.nan) for s in styles] for f in features],
        dtype=float,
    )
    figure, axis = plt.subplots(
        figsize=(2.0 + 3.0 * len(styles), 0.8 + 0.32 * len(features)), layout="constrained"
    )
    image = axis.imshow(
        np.ma.masked_invalid(correlations), cmap="RdYlGn", vmin=-1.0, vmax=1.0, aspect="auto"
    )
    for row, feature in enumerate(features):
        for column, style in enumerate(styles):
            values = fidelity[style].get(feature, {})
            corr, ratio = values.get("correlation", np.nan), values.get("amplitude_ratio", np.nan)
            delayed, delay = (
                values.get("delayed_correlation", np.nan),
                values.get("delay_s", np.nan),
            )
            axis.text(
                column,
                row,
                f"{corr:.2f} / {ratio:.2f}   {delayed:.2f} @ {delay:.2f} s",
                ha="center",
                va="center",
                fontsize=6,
            )
            if not corr >= min_correlation:  # NaN counts as below
                axis.add_patch(
                    plt.Rectangle(
                        (column - 0.5, row - 0.5), 1, 1, fill=False, edgecolor="red", lw=1.2
                    )
                )
    axis.set_xticks(range(len(styles)), styles)
    axis.set_yticks(range(len(features)), features, fontsize=8)
    axis.xaxis.tick_top()
    figure.colorbar(image, ax=axis, label="correlation", shrink=0.6)
    axis.set_title("correlation / amplitude ratio   delayed correlation @ its delay", fontsize=9)
    return figure


PLOTS: tuple[PlotSpec, ...] = (
    PlotSpec(
        "Stance timelines",
        "Operator stance vs the character's stance machine and its actual foot contacts "
        "(paper Figure 11). DS double, LS left, RS right stance, FL no foot on the ground.",
        draw_stance_timelines,
    ),
    PlotSpec(
        "COM trajectory, top view",
        "The character's COM and the target COM from above, with the footsteps: the ankle "
        "where each foot came onto the ground (paper Figure 13).",
        draw_com_top_view,
    ),
    PlotSpec(
        "COM height and horizontal speed",
        "The character's COM height and horizontal speed against the motion stage's target.",
        draw_com_height_and_speed,
    ),
    PlotSpec(
        "Torque terms",
        "Norm of each controller torque term per tick (PID, gravity compensation, CR-VC "
        "force and torque, model-based compensation).",
        draw_torque_terms,
    ),
    PlotSpec(
        "Feet: load and sole use",
        "The ground's normal force on each foot, and how much of each sole its ankle's torque "
        "needs under that load: the centre of pressure that would hold the torque over the "
        "sole's reach from the ankle that way. Above 1 (dashed) no ground force under the foot "
        "can hold it and the foot tips about an edge.",
        draw_feet_load_and_sole_use,
    ),
    PlotSpec(
        "Input fallback",
        "When the operator's frames stop (input_lost: no fresh frame for 0.3 s by default) "
        "the targets blend to a standing fallback, and back when frames return "
        "(input_resumed): the blend weight per tick, the outages shaded.",
        draw_input_fallback,
    ),
    PlotSpec(
        "Ball",
        "The ball resting on the ground from the start (the kick-ball scenario): how far it "
        "has moved from where it was placed, its height, and each ankle's distance to it.",
        draw_ball,
    ),
    PlotSpec(
        "Style features",
        "The right leg-plane normal N_r, ankle heights and vertical speeds, operator "
        "(dashed, unscaled) and character (solid) (paper Figure 14).",
        draw_style_features,
    ),
)


@dataclass(frozen=True)
class KickTrack:
    """One kick-ball run, for Figure 15's plots: the character's COM, its kicking foot (ankle
    link) and the ball at every tick ``times_s`` [s] (n, 3) [m, world]; the operator's kicking
    toe the character was asked to follow (m, 3) [m, character world]; the predicted strike
    (time [s], toe point [m]); the first fall [s] or None."""

    kicking_side: str
    times_s: np.ndarray
    com_in_world_m: np.ndarray
    kicking_foot_in_world_m: np.ndarray
    ball_in_world_m: np.ndarray
    predicted_toe_in_world_m: np.ndarray
    strike_time_s: float
    strike_in_world_m: np.ndarray
    fall_time_s: float | None


def draw_kick_paths(tracks: dict[str, KickTrack], ball_radius_m: float) -> Figure:
    """Figure 15 (b): per run, seen from above (world X, Y): the character's COM and kicking
    ankle, the operator's scaled kicking toe, the ball where it was placed and its path, the
    predicted strike (x) and the character's COM at its fall (if it fell)."""
    if not tracks:
        raise PlotSkipped("no kick runs")
    figure, axes = plt.subplots(
        len(tracks), 1, figsize=(8.0, 3.0 * len(tracks)), layout="constrained", squeeze=False
    )
    for axis, (name, track) in zip(axes[:, 0], tracks.items(), strict=True):
        com, ball = track.com_in_world_m, track.ball_in_world_m
        toe = track.predicted_toe_in_world_m
        axis.plot(toe[:, 0], toe[:, 1], color="0.6", lw=1.0, ls="--", label="operator toe (scaled)")
        axis.plot(com[:, 0], com[:, 1], color="black", lw=1.6, label="character COM")
        foot = track.kicking_foot_in_world_m
        axis.plot(foot[:, 0], foot[:, 1], color="tab:blue", lw=1.0, label="kicking ankle")
        axis.add_patch(
            plt.Circle(ball[0, :2], ball_radius_m, color="tab:red", alpha=0.3, label="ball")
        )
        axis.plot(ball[:, 0], ball[:, 1], color="tab:red", lw=2.0, label="ball path")
        axis.plot(*track.strike_in_world_m[:2], "x", color="tab:red", ms=9, label="strike")
        if track.fall_time_s is not None:
            axis.plot(*com[-1, :2], "kv", ms=7, label=f"fall {track.fall_time_s:.2f} s")
        axis.set_title(f"{name}: kicks with the {track.kicking_side} foot", fontsize=9)
        _finish_top_view(axis)
    return figure


def draw_ball_distance(tracks: dict[str, KickTrack], min_travel_m: float) -> Figure:
    """The ball's horizontal distance from where it was placed over time, per run, with the
    success distance, each run's predicted strike (dashed) and fall (triangle)."""
    if not tracks:
        raise PlotSkipped("no kick runs")
    figure, axis = plt.subplots(figsize=(8.0, 3.2), layout="constrained")
    for index, (name, track) in enumerate(tracks.items()):
        colour = f"C{index}"
        distance = horizontal_travel_m(track.ball_in_world_m)
        axis.plot(track.times_s, distance, color=colour, lw=1.6, label=name)
        axis.axvline(track.strike_time_s, color=colour, ls="--", lw=1.0)
        if track.fall_time_s is not None:
            axis.plot(track.fall_time_s, distance[-1], "v", color=colour, ms=7)
    axis.axhline(min_travel_m, color="tab:green", lw=1.0, label=f"success {min_travel_m:.1f} m")
    axis.set(
        xlabel="time [s]", ylabel="ball distance [m]", ylim=(-0.05, max(1.2, axis.get_ylim()[1]))
    )
    axis.set_title(
        "ball distance; dashed: predicted strike; triangle: the character falls", fontsize=9
    )
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    return figure
