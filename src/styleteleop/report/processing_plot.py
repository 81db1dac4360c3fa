"""`inspect --processed`: the measured body as JSON and the paper's Figure 5 as a PNG.

Figure 5a: one joint angle (default the right elbow) as joint-mapped at the capture rate,
interpolated to the control rate, and 1-euro filtered. Figure 5b: the COM on one world axis,
eq 6 at the capture rate, floor-filtered, and floor-filtered then interpolated.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from styleteleop.body.measurement import compare_with_paper_table2  # noqa: E402
from styleteleop.errors import InputError  # noqa: E402
from styleteleop.processing.stage import ProcessingRun  # noqa: E402

AXES = {"x": 0, "y": 1, "z": 2}


def write_processing_plot(
    run: ProcessingRun,
    path: str | Path,
    joint: str = "right_elbow",
    com_axis: str = "x",
    title: str = "",
) -> Path:
    """Write Figure 5 (a: ``joint``'s angle [deg], b: the COM on ``com_axis`` [m]) as PNG.

    Raises:
        InputError: an unknown revolute joint or axis, or a file that cannot be written.
    """
    path = Path(path)
    angles = run.mapped[0].pose.joint_angles_rad if run.mapped else {}
    if joint not in angles:
        raise InputError(
            str(path), "joint", f"unknown revolute joint {joint!r}; valid: {list(angles)}"
        )
    if com_axis not in AXES:
        raise InputError(str(path), "com axis", f"must be one of {list(AXES)}, got {com_axis!r}")
    axis = AXES[com_axis]
    frame_s = np.array([m.timestamp_s for m in run.mapped])
    tick_s = np.array([s.time_s for s in run.samples])
    raw_deg = np.degrees([m.pose.joint_angles_rad[joint] for m in run.mapped])
    interpolated_deg = np.degrees(
        [s.interpolated_pose.joint_angles_rad[joint] for s in run.samples]
    )
    filtered_deg = np.degrees([s.pose.joint_angles_rad[joint] for s in run.samples])
    com_raw_m = np.array([m.com_in_world_m[axis] for m in run.mapped])
    com_floor_m = np.array([m.com_floor_filtered_in_world_m[axis] for m in run.mapped])
    com_out_m = np.array([s.com_position_in_world_m[axis] for s in run.samples])

    figure, (top, bottom) = plt.subplots(2, 1, figsize=(10, 7), constrained_layout=True)
    top.plot(frame_s, raw_deg, "o-", color="tab:blue", ms=3, lw=1, label="joint map (capture)")
    top.plot(tick_s, interpolated_deg, color="tab:green", lw=1.2, label="interpolated (133 Hz)")
    top.plot(tick_s, filtered_deg, color="tab:red", lw=1.5, label="1€ filtered")
    top.set(xlabel="time [s]", ylabel=f"{joint} angle [deg]", title=f"(a) {joint}")
    top.legend(loc="best")
    top.grid(alpha=0.3)
    bottom.plot(frame_s, com_raw_m, "o", color="tab:blue", ms=3, label="eq 6 COM (capture)")
    bottom.step(
        frame_s, com_floor_m, where="post", color="tab:green", lw=1.2, label="floor filtered"
    )
    bottom.plot(tick_s, com_out_m, color="tab:red", lw=1.5, label="floor filtered + interpolated")
    bottom.set(xlabel="time [s]", ylabel=f"COM {com_axis} [m]", title=f"(b) COM {com_axis}")
    bottom.legend(loc="best")
    bottom.grid(alpha=0.3)
    if title:
        figure.suptitle(title)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(path, dpi=100)
    except OSError as error:
        raise InputError(str(path), "", f"cannot write: {error.strerror or error}") from None
    finally:
        plt.close(figure)
    return path


def processed_summary(run: ProcessingRun, plot_path: str | Path | None = None) -> dict[str, Any]:
    """The `inspect --processed --json` dict: ``body`` (``link_lengths_m``,
    ``link_masses_kg``, ``total_mass_kg``, keyed by character link name), the Table 2
    comparison, the calibration and hold statistics, the rates and the plot path."""
    comparison = compare_with_paper_table2(run.body)
    hold_fraction = {}
    for name in run.mapped[0].pose.hold_s if run.mapped else ():
        held = [m.pose.hold_s[name] > 0 for m in run.mapped]
        hold_fraction[name] = round(float(np.mean(held)), 4)
    com_m = np.array([s.com_position_in_world_m for s in run.samples])
    return {
        "body": comparison["body"],
        "paper_table2_comparison": comparison["rows"],
        "frames_mapped": len(run.mapped),
        "control_rate_hz": run.control_rate_hz,
        "control_ticks": len(run.samples),
        "joint_hold_fraction": hold_fraction,
        "com_range_in_world_m": {
            axis: [float(np.nanmin(com_m[:, i])), float(np.nanmax(com_m[:, i]))]
            for axis, i in AXES.items()
        }
        if len(com_m)
        else {},
        "plot": None if plot_path is None else str(plot_path),
    }


def format_processed_summary(summary: dict[str, Any]) -> str:
    """The measured body as aligned lines for a terminal: per link length and mass."""
    body = summary["body"]
    lines = [f"body ({body['method']}), total {body['total_mass_kg']:.1f} kg"]
    width = max(len(name) for name in body["link_masses_kg"])
    for name, mass_kg in body["link_masses_kg"].items():
        length_m = body["link_lengths_m"][name]
        length = "   -   " if length_m is None else f"{length_m:.3f} m"
        lines.append(f"  {name:<{width}}  {length}  {mass_kg:6.2f} kg")
    lines.append(
        f"frames mapped {summary['frames_mapped']}, "
        f"{summary['control_ticks']} ticks at {summary['control_rate_hz']:g} Hz"
    )
    if summary["plot"]:
        lines.append(f"plot: {summary['plot']}")
    return "\n".join(lines)
