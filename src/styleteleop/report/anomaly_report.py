"""The report's failure analysis: every anomaly of a run folder (`metrics.anomalies`), the
sequence of first anomalies leading to the fall, a timeline and a table per kind.

Recomputed from the folder's ticks and events, not read from metrics.json, so a run recorded
before the summary existed gets the same section (without what its ticks lack).
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from pathlib import Path

from styleteleop.control.force_distribution import SoleGeometry
from styleteleop.metrics.anomalies import (
    ANOMALY_KINDS,
    SIDES,
    Anomaly,
    AnomalyConfig,
    anomaly_summary,
    detect_anomalies,
    format_anomaly_sequence,
    format_peak,
)
from styleteleop.report.plots import character_link_names
from styleteleop.report.run_data import CONTACT_STATES, RunData, read_run_folder

# Tick fields the detectors read, with the shape each value must have.
CHECKED_FIELDS: tuple[tuple[tuple[str, ...], tuple[int, ...]], ...] = (
    (("com_position_m",), (3,)),
    (("root_position_m",), (3,)),
    (("root_orientation_xyzw",), (4,)),
    (("target_root_position_m",), (3,)),
    (("target_root_orientation_xyzw",), (4,)),
    *((("foot_orientations_xyzw", side), (4,)) for side in SIDES),
    *((("ankle_torques_in_foot_nm", side), (3,)) for side in SIDES),
)


def run_anomalies(run: RunData, config: AnomalyConfig | None = None) -> list[Anomaly]:
    """Every anomaly of the run folder, sorted by start time.

    Raises:
        InputError: a field the detectors read that has the wrong shape or value (the line
            named), as `RunData.series` and `RunData.labels` check them.
    """
    names = character_link_names()
    run.series("link_positions_m", shape=(len(names), 3))
    for key, shape in CHECKED_FIELDS:
        run.series(*key, shape=shape)
    for key in ("contact", "stance"):
        run.labels(key, CONTACT_STATES)
    run.check_number_maps("torque_over_limit", "expected a joint -> number object")
    run.check_number_maps("foot_normal_forces_n", "expected a map of feet to normal forces [N]")
    return detect_anomalies(
        run.ticks, run.events, link_names=names, sole=SoleGeometry(), config=config
    )


def _escape(value: object) -> str:
    return html.escape(str(value))


def _row(anomaly: Anomaly) -> str:
    unit = ANOMALY_KINDS[anomaly.kind][0]
    return (
        f'<tr><td class="value">{anomaly.start_s:.3f} s</td><th>{_escape(anomaly.kind)}</th>'
        f"<td>{_escape(anomaly.where)}</td>"
        f'<td class="value">{anomaly.end_s - anomaly.start_s:.3f} s</td>'
        f'<td class="value">{_escape(format_peak(anomaly.peak, unit))}</td></tr>'
    )


def anomaly_section_html(
    anomalies: Sequence[Anomaly],
    fall_time_s: float | None,
    timeline_uri: str,
    config: AnomalyConfig | None = None,
) -> str:
    """The report section: the thresholds, the first anomaly of each kind before the fall
    (in time order), the timeline image, and per kind its count, first start and largest
    peak."""
    config = config or AnomalyConfig()
    before = [a for a in anomalies if fall_time_s is None or a.start_s < fall_time_s]
    sequence: dict[str, Anomaly] = {}
    for anomaly in before:
        sequence.setdefault(anomaly.kind, anomaly)
    header = "<tr><th>start</th><th>kind</th><th>where</th><th>lasts</th><th>peak</th></tr>"
    until = "the fall" if fall_time_s is not None else "the end of the run"
    parts = [
        "<p>Per tick, from the recorded trajectory and the bound events: a planted foot "
        f"sliding more than {config.slide_limit_m * 100:.0f} cm from where the stance machine "
        f"put it down; a grounded sole rolled or pitched more than "
        f"{format_peak(config.tilt_limit_rad, 'rad')} from level, or turning faster than "
        f"{format_peak(config.yaw_rate_limit_rad_per_s, 'rad/s')}; a stance foot off the "
        f"ground; both feet off it; the COM's ground projection more than "
        f"{config.com_outside_limit_m * 100:.0f} cm outside the grounded soles; a joint "
        f"asking for more torque than its limit; the root more than "
        f"{format_peak(config.root_orientation_error_limit_rad, 'rad')} from its target "
        f"orientation or the pelvis more than {config.pelvis_height_error_limit_m * 100:.0f} "
        f"cm from its reference height; the ankle flip bound binding. Episodes closer than "
        f"{config.merge_gap_s * 1000:.0f} ms are one.</p>",
        f"<h3>First of each kind before {until}</h3>",
    ]
    if sequence:
        parts.append("<table>" + header + "".join(_row(a) for a in sequence.values()) + "</table>")
    else:
        parts.append(f"<p>No anomaly before {until}.</p>")
    parts.append(f'<img src="{timeline_uri}" alt="anomaly timeline">')
    rows = []
    for kind, (unit, meaning) in ANOMALY_KINDS.items():
        of_kind = [a for a in anomalies if a.kind == kind]
        if of_kind:
            largest = max(of_kind, key=lambda a: a.peak)
            cells = (
                f'<td class="value">{len(of_kind)}</td>'
                f'<td class="value">{of_kind[0].start_s:.3f} s</td>'
                f"<td>{_escape(of_kind[0].where)}</td>"
                f'<td class="value">{_escape(format_peak(largest.peak, unit))}</td>'
            )
        else:
            cells = '<td class="value">0</td><td></td><td></td><td></td>'
        rows.append(
            f"<tr><th>{_escape(kind)}</th>{cells}"
            f'<td class="definition">{_escape(meaning)}</td></tr>'
        )
    parts.append(
        "<h3>Per kind</h3><table><tr><th>kind</th><th>episodes</th><th>first</th><th>where</th>"
        "<th>largest peak</th><th>peak</th></tr>" + "".join(rows) + "</table>"
    )
    if anomalies:
        parts.append(
            f"<details><summary>All {len(anomalies)} episodes</summary><table>"
            + header
            + "".join(_row(a) for a in anomalies)
            + "</table></details>"
        )
    return "".join(parts)


def inspect_run_text(run_dir: str | Path) -> str:
    """`styleteleop inspect-run RUN_DIR`: the run's episodes per kind and the first anomaly of
    each kind before the fall, in time order, as text.

    Raises:
        InputError: not a run folder, or a malformed field (see `run_anomalies`).
    """
    run = read_run_folder(run_dir)
    anomalies = run_anomalies(run)
    summary = anomaly_summary(anomalies, run.fall_time_s)
    counts = ", ".join(f"{kind} {n}" for kind, n in summary["counts"].items() if n) or "none"
    return (
        f"{run.path}: {len(run.ticks)} ticks to {run.ticks[-1]['time_s']:.3f} s\n"
        f"episodes: {counts}\n"
        f"first of each kind before {'the fall' if run.fall_time_s is not None else 'the end'}:\n"
        + format_anomaly_sequence(summary, run.fall_time_s)
    )
