"""`styleteleop report RUN_DIR`: one self-contained report.html from a run folder.

Self-contained: every image is a ``data:`` URI (PNG plots, the GIF video), the CSS is inline,
nothing is fetched; the file can be mailed or opened offline. Rebuilding it from the folder
alone is the point: any run folder, old or new, gives the same report.
"""

from __future__ import annotations

import base64
import html
import io
import json
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from styleteleop.errors import InputError  # noqa: E402
from styleteleop.metrics.style_fidelity import MAX_DELAY_S  # noqa: E402
from styleteleop.report.anomaly_report import anomaly_section_html, run_anomalies  # noqa: E402
from styleteleop.report.plots import PLOTS, PlotSkipped, draw_anomaly_timeline  # noqa: E402
from styleteleop.report.run_data import RunData, read_run_folder  # noqa: E402

REPORT_NAME = "report.html"
EVENTS_LISTED = 8  # the first few of each kind; the rest are counted
# metrics.json key -> (label, value format with unit, definition: DESIGN.md "Metrics").
METRIC_ROWS: tuple[tuple[str, str, str, str], ...] = (
    (
        "fell",
        "fell",
        "{}",
        "a character link other than the two feet touches the ground, or the root height "
        "drops below 0.4 m",
    ),
    ("fall_time_s", "fall time", "{:.3f} s", "the first time the fall condition holds"),
    (
        "fall_count",
        "falls",
        "{}",
        "falls in the run (more than one only with --reset-on-fall, which stands the "
        "character up again after each)",
    ),
    (
        "sync_delay_max_s",
        "sync delay, max",
        "{:.3f} s",
        "for each stance transition of the operator, the time until the character's actual "
        "contact state makes the same transition (paper §7.4.1; one up to 0.25 s early counts "
        "as 0); the largest",
    ),
    ("sync_delay_mean_s", "sync delay, mean", "{:.3f} s", "the mean of those delays"),
    (
        "unmatched_transitions",
        "unmatched transitions",
        "{}",
        "operator stance transitions the character never matched",
    ),
    ("operator_transitions", "operator transitions", "{}", "operator stance transitions"),
    (
        "com_lag_s",
        "COM lag",
        "{:.3f} s",
        "the time shift maximising the cross-correlation of the operator's scaled horizontal "
        "COM velocity and the character's",
    ),
    (
        "mpjpe_local_mm",
        "MPJPE, local",
        "{:.1f} mm",
        "mean distance between the character's 13 body origins and the same points of the "
        "retargeted reference pose, root-aligned",
    ),
    ("mpjpe_global_mm", "MPJPE, global", "{:.1f} mm", "the same, in the world frame"),
    (
        "realtime_factor",
        "real-time factor",
        "{:.2f}",
        "simulated seconds per wall second of the whole loop, headless",
    ),
    (
        "physics_realtime_factor",
        "raw physics factor",
        "{:.2f}",
        "the same for bare physics of the standing character, measured in the same process",
    ),
    (
        "realtime_ratio",
        "real-time ratio",
        "{:.3f}",
        "real-time factor / raw physics factor",
    ),
    ("duration_s", "simulated", "{:.3f} s", "simulated time of the run"),
    ("control_ticks", "control ticks", "{}", "control ticks recorded (133 Hz)"),
)
CSS = """
body { font-family: sans-serif; max-width: 1000px; margin: 2em auto; padding: 0 1em;
       color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; }
td, th { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: left; vertical-align: top; }
td.value { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
td.definition { color: #555; font-size: 0.9em; }
img { max-width: 100%; border: 1px solid #eee; }
.note { color: #8a5a00; font-size: 0.9em; }
pre { background: #f6f6f6; padding: 0.8em; overflow-x: auto; font-size: 0.85em; }
"""

Progress = Callable[[float, float], None]


def data_uri(payload: bytes, mime: str) -> str:
    """``data:MIME;base64,...`` for an embedded image."""
    return f"data:{mime};base64,{base64.b64encode(payload).decode('ascii')}"


def figure_png(figure: plt.Figure, dpi: int = 90) -> bytes:
    """A matplotlib figure as PNG bytes (the figure is closed)."""
    buffer = io.BytesIO()
    try:
        figure.savefig(buffer, format="png", dpi=dpi)
    finally:
        plt.close(figure)
    return buffer.getvalue()


def format_metric(value: Any, pattern: str) -> str:
    """A metric for the table: ``pattern`` filled in, or "–" when not available (null/NaN)."""
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    try:
        return pattern.format(value)
    except (ValueError, TypeError):  # a value of another type than expected: show it as is
        return str(value)


def _escape(value: Any) -> str:
    return html.escape(str(value))


def _metrics_section(run: RunData) -> str:
    if run.metrics is None:
        return (
            '<p class="note">No metrics.json: the run did not close (interrupted or crashed).</p>'
        )
    rows = []
    known = set()
    for key, label, pattern, definition in METRIC_ROWS:
        known.add(key)
        if key not in run.metrics:
            continue
        rows.append(
            f"<tr><th>{_escape(label)}</th>"
            f'<td class="value">{_escape(format_metric(run.metrics[key], pattern))}</td>'
            f'<td class="definition">{_escape(definition)}</td></tr>'
        )
    fidelity = run.metrics.get("style_fidelity") or {}
    known.add("style_fidelity")
    for key in sorted(set(run.metrics) - known):
        rows.append(
            f"<tr><th>{_escape(key)}</th>"
            f'<td class="value">{_escape(format_metric(run.metrics[key], "{}"))}</td><td></td></tr>'
        )
    return (
        "<table><tr><th>metric</th><th>value</th><th>definition</th></tr>"
        + "".join(rows)
        + "</table>"
        + _style_fidelity_table(fidelity)
    )


def _style_fidelity_table(fidelity: dict[str, Any]) -> str:
    """Style fidelity per feature: how the character's series follows the operator's."""
    if not fidelity:
        return ""
    rows = "".join(
        f"<tr><th>{_escape(feature)}</th>"
        f'<td class="value">{_escape(format_metric(values.get("correlation"), "{:.2f}"))}</td>'
        f'<td class="value">{_escape(format_metric(values.get("amplitude_ratio"), "{:.2f}"))}</td>'
        f'<td class="value">{_escape(format_metric(values.get("delayed_correlation"), "{:.2f}"))}</td>'
        f'<td class="value">{_escape(format_metric(values.get("delay_s"), "{:.3f} s"))}</td></tr>'
        for feature, values in fidelity.items()
    )
    return (
        "<h3>Style fidelity</h3><p>Correlation and amplitude ratio (character / operator) of "
        "each style feature's series, the operator's scaled by H_C/H_H: N_l, N_r the leg-plane "
        "normals' horizontal components, T_l, T_r the ankle twists, P_cl, P_cr the COM-to-ankle "
        "vectors, H the heading, and each ankle's height and vertical speed. The delayed "
        "correlation is the largest with the character's series delayed by up to "
        f"{MAX_DELAY_S:.1f} s (it follows late), at that delay.</p><table><tr><th>feature</th>"
        "<th>correlation</th><th>amplitude ratio</th><th>delayed correlation</th>"
        "<th>delay</th></tr>" + rows + "</table>"
    )


def _event_value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_event_value(item) for item in value)
    return str(value)


def _event_details(event: dict[str, Any]) -> str:
    return "; ".join(
        f"{key} {_event_value(value)}"
        for key, value in event.items()
        if key not in ("time_s", "kind")
    )


def _events_section(run: RunData) -> str:
    if not run.events:
        return "<p>No events recorded.</p>"
    counts = Counter(str(event.get("kind", "?")) for event in run.events)
    parts = ["<table><tr><th>kind</th><th>count</th><th>first</th></tr>"]
    for kind, count in sorted(counts.items()):
        first = min(e["time_s"] for e in run.events if str(e.get("kind", "?")) == kind)
        parts.append(
            f'<tr><th>{_escape(kind)}</th><td class="value">{count}</td>'
            f'<td class="value">{first:.3f} s</td></tr>'
        )
    parts.append("</table>")
    for kind in sorted(counts):
        listed = [e for e in run.events if str(e.get("kind", "?")) == kind][:EVENTS_LISTED]
        parts.append(f"<p><b>{_escape(kind)}</b> (first {len(listed)} of {counts[kind]}):</p><ul>")
        parts += [
            f"<li>{event['time_s']:.3f} s: {_escape(_event_details(event))}</li>"
            for event in listed
        ]
        parts.append("</ul>")
    return "".join(parts)


def _anomaly_section(run: RunData) -> str:
    anomalies = run_anomalies(run)
    end_s = float(run.ticks[-1]["time_s"]) + 1.0 / 133.0
    png = figure_png(draw_anomaly_timeline(anomalies, run.fall_time_s, end_s))
    return anomaly_section_html(anomalies, run.fall_time_s, data_uri(png, "image/png"))


def _image(uri: str, alt: str) -> str:
    return f'<img src="{uri}" alt="{_escape(alt)}">'


def _notes(notes: list[str]) -> str:
    return "".join(f'<p class="note">Note: {_escape(note)}</p>' for note in notes)


def build_report(
    run_dir: str | Path, *, video: bool = True, progress: Progress | None = None
) -> Path:
    """Write RUN_DIR/report.html from a run folder and return its path.

    Args:
        run_dir: a run folder (`styleteleop run`'s or a scenario's).
        video: include the GIF of the character beside the operator's skeleton.
        progress: called as ``progress(done, total)`` (steps: one per plot, one per video
            frame) while the report is built.

    Raises:
        InputError: a missing folder, a folder that is not a run folder, a malformed file, or
            a report that cannot be written.
    """
    run = read_run_folder(run_dir)
    frame_times_s = np.zeros(0)
    if video:
        from styleteleop.report.video import video_frame_times_s

        frame_times_s = video_frame_times_s(run)
    total = len(PLOTS) + 1 + len(frame_times_s)  # + 1: the anomaly timeline
    done = 0

    def step(count: int = 1) -> None:
        nonlocal done
        done += count
        if progress is not None:
            progress(float(done), float(total))

    source = (run.metrics or {}).get("source") or run.config.get("source") or "unknown source"
    body = [
        f"<h1>styleteleop run report</h1><p>Source: <code>{_escape(source)}</code><br>"
        f"Run folder: <code>{_escape(run.path.resolve())}</code><br>"
        f"{len(run.ticks)} control ticks, {run.ticks[0]['time_s']:.2f}–"
        f"{run.ticks[-1]['time_s']:.2f} s"
        + (
            f", {len(run.operator.frames)} operator frames"
            if run.operator
            else ", no operator frames"
        )
        + "</p>",
        "<h2>Metrics</h2>",
        _metrics_section(run),
        "<h2>Events</h2>",
        _events_section(run),
    ]
    if video:
        from styleteleop.report.video import render_video_gif

        body.append("<h2>Character and operator</h2>")
        gif = render_video_gif(run, frame_times_s=frame_times_s, on_frame=step)
        if gif is None:
            body.append(
                '<p class="note">Note: no video: the ticks do not all record the character\'s '
                "pose (root_position_m, root_orientation_xyzw, joint_positions).</p>"
            )
        else:
            body.append(
                "<p>Left: the character (PyBullet TinyRenderer, posed from the recorded joint "
                "positions); right: the operator's skeleton (latest frame at that instant), "
                "same camera direction, each view following its body.</p>"
                + _image(data_uri(gif, "image/gif"), "character beside the operator")
            )
    body += ["<h2>What went wrong: anomalies</h2>", _anomaly_section(run)]
    step()
    body.append("<h2>Plots</h2>")
    for plot in PLOTS:
        body.append(f"<h3>{_escape(plot.title)}</h3><p>{_escape(plot.caption)}</p>")
        notes: list[str] = []
        try:
            png = figure_png(plot.draw(run, notes))
        except PlotSkipped as skipped:
            notes.append(f"plot skipped: {skipped}")
        else:
            body.append(_image(data_uri(png, "image/png"), plot.title))
        body.append(_notes(notes))
        step()
    body.append(
        "<h2>Configuration</h2><details><summary>config.json</summary><pre>"
        + _escape(json.dumps(run.config, indent=2))
        + "</pre></details>"
    )
    document = (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>styleteleop report: {_escape(source)}</title><style>{CSS}</style></head>"
        "<body>\n" + "\n".join(body) + "\n</body></html>\n"
    )
    path = run.path / REPORT_NAME
    try:
        path.write_text(document, encoding="utf-8")
    except OSError as error:
        raise InputError(str(path), "", f"cannot write: {error.strerror or error}") from None
    return path
