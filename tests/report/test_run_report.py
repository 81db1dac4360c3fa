"""`styleteleop report RUN_DIR`: the HTML report, its plots and its GIF, from a real run."""

from __future__ import annotations

import base64
import dataclasses
import io
import json
import re
import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from styleteleop.errors import InputError
from styleteleop.metrics.anomalies import ANOMALY_KINDS, Anomaly
from styleteleop.report.anomaly_report import run_anomalies
from styleteleop.report.plots import (
    character_leg_plane_normals_in_world,
    character_link_names,
    draw_anomaly_timeline,
    footsteps_in_world_m,
    state_intervals,
    vertical_speed_m_per_s,
)
from styleteleop.report.run_data import read_run_folder
from styleteleop.report.run_report import build_report, format_metric
from styleteleop.report.video import (
    VideoConfig,
    camera_matrices,
    project_to_pixels,
    render_video_gif,
)
from styleteleop.sim.world import pybullet
from styleteleop.teleop import TeleopConfig, TeleopRun

OPERATOR_FIELDS = (
    "operator_stance",
    "stance",
    "holding_reference",
    "target_com_position_m",
    "target_root_position_m",
    "target_com_velocity_m_per_s",
    "target_root_orientation_xyzw",
    "target_joint_positions",
    "features",
)
# Grey-level standard deviation below which an image counts as blank (a flat colour is 0;
# a plot's thin lines on white are well above 10).
BLANK_STD = 5.0


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A real 1 s clip:walk run folder."""
    folder = tmp_path_factory.mktemp("run")
    TeleopRun(TeleopConfig(source="clip:walk", duration_s=1.0), folder).run()
    return folder


@pytest.fixture(scope="module")
def report(run_dir) -> tuple[Path, list[tuple[float, float]]]:
    calls: list[tuple[float, float]] = []
    path = build_report(run_dir, progress=lambda done, total: calls.append((done, total)))
    return path, calls


def _copy_run(run_dir: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / "report.html").unlink(missing_ok=True)
    return copy


def _rewrite_ticks(folder: Path, change) -> None:
    path = folder / "trajectory.jsonl"
    ticks = [json.loads(line) for line in path.read_text().splitlines()]
    path.write_text("".join(json.dumps(change(k, tick)) + "\n" for k, tick in enumerate(ticks)))


def _embedded_images(html: str) -> list[tuple[str, Image.Image]]:
    images = []
    for mime, payload in re.findall(r'<img src="data:image/(png|gif);base64,([^"]+)"', html):
        images.append((mime, Image.open(io.BytesIO(base64.b64decode(payload, validate=True)))))
    return images


def _grey_std(image: Image.Image) -> float:
    return float(np.asarray(image.convert("L"), dtype=float).std())


def _gif_frames(image: Image.Image) -> list[np.ndarray]:
    frames = []
    for index in range(image.n_frames):
        image.seek(index)
        frames.append(np.asarray(image.convert("RGB"), dtype=np.int16))
    return frames


def test_report_is_self_contained_html(report) -> None:
    path, _ = report
    html = path.read_text(encoding="utf-8")
    assert path.name == "report.html" and html.startswith("<!DOCTYPE html>")
    sources = re.findall(r'<img\s[^>]*src="([^"]*)"', html)
    # The GIF, the anomaly timeline, six plots (every field recorded); no ball, no input loss.
    assert len(sources) == 8
    assert all(
        src.startswith(("data:image/png;base64,", "data:image/gif;base64,")) for src in sources
    )
    # Nothing else is fetched: no other src/href, stylesheet, script or CSS url().
    assert re.findall(r'(?:src|href)="(?!data:)', html) == []
    assert not re.search(r"<link|<script|url\(|@import", html)
    assert "sync delay, max" in html and "contact state makes the same transition" in html
    assert "<details><summary>config.json</summary>" in html and "ground_stiffness_n_per_m" in html


def test_every_embedded_image_decodes_and_is_not_blank(report) -> None:
    images = _embedded_images(report[0].read_text(encoding="utf-8"))
    assert [mime for mime, _ in images] == ["gif"] + ["png"] * 7
    for mime, image in images:
        image.load()
        frames = (
            [image]
            if mime == "png"
            else [Image.fromarray(f.astype(np.uint8)) for f in _gif_frames(image)]
        )
        for frame in frames:
            assert _grey_std(frame) > BLANK_STD


def test_gif_has_frames_that_differ_at_10_fps(report) -> None:
    (_, gif), *_ = _embedded_images(report[0].read_text(encoding="utf-8"))
    frames = _gif_frames(gif)
    assert len(frames) == 11  # 0.0, 0.1, ..., 0.9 s and the last tick
    assert gif.info["duration"] == 100
    changed = [np.abs(a - b).mean() for a, b in zip(frames, frames[1:], strict=False)]
    assert sum(change > 0.5 for change in changed) >= 5  # the time stamp alone changes ~0.1


def test_progress_counts_plots_and_frames_to_the_end(report) -> None:
    _, calls = report
    # 11 frames, the anomaly timeline, 8 plots (two of them skipped)
    assert [done for done, _ in calls] == list(range(1, 21))
    assert {total for _, total in calls} == {20.0}


def test_a_run_without_ball_or_input_loss_says_so(report) -> None:
    html = report[0].read_text(encoding="utf-8")
    assert "plot skipped: the run has no ball (no ball_position_m recorded)" in html
    assert "plot skipped: the input was never lost" in html


def test_a_fall_marks_the_frames_from_it_on(run_dir, tmp_path) -> None:
    run = read_run_folder(run_dir)
    fallen = dataclasses.replace(run, events=({"time_s": 0.5, "kind": "fall", "links": ["chest"]},))
    gif = Image.open(io.BytesIO(render_video_gif(fallen, frame_times_s=np.array([0.2, 0.8]))))
    before, after = _gif_frames(gif)
    red = np.array([200, 0, 0])
    assert np.abs(after[1, 1] - red).max() <= 8  # the red border
    assert np.abs(before[1, 1] - red).max() > 100


def test_a_folder_without_trajectory_is_an_input_error(run_dir, tmp_path) -> None:
    copy = _copy_run(run_dir, tmp_path)
    (copy / "trajectory.jsonl").unlink()
    with pytest.raises(InputError, match="not a run folder: no trajectory.jsonl"):
        build_report(copy)
    with pytest.raises(InputError, match="no such run folder"):
        build_report(tmp_path / "absent")


def test_a_malformed_field_names_its_line(run_dir, tmp_path) -> None:
    copy = _copy_run(run_dir, tmp_path)
    _rewrite_ticks(copy, lambda k, t: {**t, "com_position_m": [1, 2]} if k == 4 else t)
    with pytest.raises(
        InputError, match=r"line 5: com_position_m: expected numbers of shape \(3,\)"
    ):
        build_report(copy, video=False)


def test_without_operator_fields_the_report_renders_with_notes(run_dir, tmp_path) -> None:
    copy = _copy_run(run_dir, tmp_path)
    (copy / "operator.k4a.json").unlink()

    def strip(_: int, tick: dict) -> dict:
        kept = {key: value for key, value in tick.items() if key not in OPERATOR_FIELDS}
        kept.pop("torque_terms_norm_nm", None)
        return kept

    _rewrite_ticks(copy, strip)
    html = build_report(copy).read_text(encoding="utf-8")
    assert "plot skipped: no torque_terms_norm_nm recorded" in html
    assert "operator stance: not recorded (operator_stance)" in html
    assert "target COM: not recorded (target_com_position_m)" in html
    assert "operator ankles: no operator.k4a.json" in html
    images = _embedded_images(html)
    assert len(images) == 7  # the GIF, the anomaly timeline and five plots
    assert all(_grey_std(image) > BLANK_STD for _, image in images)


def test_without_character_poses_the_video_is_left_out_with_a_note(run_dir, tmp_path) -> None:
    copy = _copy_run(run_dir, tmp_path)
    _rewrite_ticks(copy, lambda _, tick: {k: v for k, v in tick.items() if k != "joint_positions"})
    html = build_report(copy).read_text(encoding="utf-8")
    assert "Note: no video: the ticks do not all record the character" in html
    assert [mime for mime, _ in _embedded_images(html)] == ["png"] * 7


def test_state_intervals_by_hand() -> None:
    times_s = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    spans = state_intervals(times_s, ["DS", "DS", "LS", "DS", "DS"], period_s=0.1)
    assert spans["LS"] == [(0.2, pytest.approx(0.1))]
    starts, lengths = zip(*spans["DS"], strict=True)
    assert starts == (0.0, 0.3)
    np.testing.assert_allclose(lengths, [0.2, 0.2])


def test_footsteps_are_landings_that_last() -> None:
    contacts = ["DS", "RS", "FL", "LS", "LS", "LS", "RS", "DS", "DS"]
    ankle = np.arange(27, dtype=float).reshape(9, 3)  # row k holds 3k, 3k+1, 3k+2
    steps = footsteps_in_world_m(contacts, {"left": ankle, "right": ankle}, min_down_ticks=2)
    # Left: down at 0 (1 tick, dropped), lands at 3 (3 ticks), at 7 (2 ticks to the end).
    np.testing.assert_array_equal(steps["left"], ankle[[3, 7]])
    # Right: down 0-1 (2 ticks), lands at 6 (3 ticks to the end).
    np.testing.assert_array_equal(steps["right"], ankle[[0, 6]])
    every = footsteps_in_world_m(contacts, {"left": ankle}, min_down_ticks=1)
    np.testing.assert_array_equal(every["left"], ankle[[0, 3, 7]])


def test_character_leg_plane_normal_of_a_forward_bent_knee_points_left() -> None:
    names = character_link_names()
    links = np.zeros((1, len(names), 3))
    links[0, names.index("left_hip")] = [0.0, 0.1, 0.9]
    links[0, names.index("right_hip")] = [0.0, -0.1, 0.9]
    links[0, names.index("right_knee")] = [0.2, -0.1, 0.5]
    links[0, names.index("right_ankle")] = [0.0, -0.1, 0.1]
    # thigh (0.2, 0, -0.4) x shank (-0.2, 0, -0.4) = (0, 0.16, 0): the body's left, +Y.
    normal = character_leg_plane_normals_in_world(links, "right")
    np.testing.assert_allclose(normal[0], [0.0, 1.0, 0.0], atol=1e-12)


def test_vertical_speed_of_a_linear_rise() -> None:
    times_s = np.array([0.0, 0.1, 0.3, 0.4])
    np.testing.assert_allclose(vertical_speed_m_per_s(times_s, 0.5 * times_s + 1.0), 0.5)


def test_projection_puts_the_target_at_the_centre_and_up_above_it() -> None:
    config = VideoConfig()
    target = np.array([1.0, 2.0, 0.9])
    view, projection = camera_matrices(pybullet, target, config)
    centre, above = project_to_pixels(
        np.array([target, target + [0, 0, 0.5]]), view, projection, 320, 240
    )
    np.testing.assert_allclose(centre, [160.0, 120.0], atol=1e-6)
    assert above[1] < centre[1] - 20  # image y grows downwards
    beyond = project_to_pixels(
        np.array([target + 10 * (target - _eye(view))]), view, projection, 320, 240
    )
    assert np.isfinite(beyond).all()  # in front of the camera, beyond the target: projected
    assert np.isnan(
        project_to_pixels(np.array([2 * _eye(view) - target]), view, projection, 320, 240)
    ).all()


def _eye(view: list[float]) -> np.ndarray:
    """Camera position in world from a column-major view matrix: -R^T t."""
    matrix = np.reshape(view, (4, 4)).T
    return -matrix[:3, :3].T @ matrix[:3, 3]


def test_metric_formatting() -> None:
    assert format_metric(0.12345, "{:.3f} s") == "0.123 s"
    assert format_metric(None, "{:.3f} s") == "–"
    assert format_metric(float("nan"), "{:.1f} mm") == "–"
    assert format_metric(True, "{}") == "yes"


def test_style_fidelity_of_the_run_is_tabled(report, run_dir) -> None:
    import json

    path, _ = report
    fidelity = json.loads((run_dir / "metrics.json").read_text())["style_fidelity"]
    assert fidelity, "a driven run has style fidelity"
    page = path.read_text()
    assert "Style fidelity" in page
    for feature in fidelity:
        assert f"<th>{feature}</th>" in page


def _image_with_alt(html: str, alt: str) -> Image.Image:
    (payload,) = re.findall(rf'<img src="data:image/png;base64,([^"]+)" alt="{alt}"', html)
    return Image.open(io.BytesIO(base64.b64decode(payload, validate=True)))


def test_the_anomaly_section_lists_what_the_detectors_find(report, run_dir) -> None:
    html = report[0].read_text(encoding="utf-8")
    assert "<h2>What went wrong: anomalies</h2>" in html
    assert _grey_std(_image_with_alt(html, "anomaly timeline")) > BLANK_STD
    section = html[html.index("What went wrong") : html.index("<h2>Plots</h2>")]
    for kind in ANOMALY_KINDS:  # every kind has its row, found or not
        assert f"<tr><th>{kind}</th>" in section
    anomalies = run_anomalies(read_run_folder(run_dir))
    if anomalies:
        assert f"All {len(anomalies)} episodes" in section
        first = anomalies[0]
        assert f"{first.start_s:.3f} s</td><th>{first.kind}</th>" in section
    else:
        assert "No anomaly before" in section


def test_the_timeline_draws_each_episode_on_its_row() -> None:
    """A left-foot slide (blue, upper half of its row) and a root error (grey) on a 1 s axis:
    the blue appears only over the slide's time span."""
    anomalies = [
        Anomaly("foot_slide", "left", 0.2, 0.4, 0.05, 0.3),
        Anomaly("root_orientation_error", "root", 0.6, 0.9, 0.5, 0.7),
    ]
    figure = draw_anomaly_timeline(anomalies, fall_time_s=0.95, end_s=1.0)
    axis = figure.axes[0]
    figure.canvas.draw()
    pixels = np.asarray(figure.canvas.buffer_rgba())[:, :, :3].astype(int)
    blue = np.array([31, 119, 180])  # tab:blue
    near_blue = np.abs(pixels - blue).max(axis=2) < 40
    columns = np.flatnonzero(near_blue.any(axis=0))
    to_data = axis.transData.inverted()
    height = pixels.shape[0]
    legend = axis.get_legend().get_window_extent()
    in_plot = columns[columns < legend.x0]  # the legend's own blue patch is right of the axes
    left_s = to_data.transform((in_plot.min(), height / 2))[0]
    right_s = to_data.transform((in_plot.max(), height / 2))[0]
    assert left_s == pytest.approx(0.2, abs=0.01) and right_s == pytest.approx(0.4, abs=0.01)
    plt.close(figure)


def test_a_malformed_torque_over_limit_names_its_line(run_dir, tmp_path) -> None:
    copy = _copy_run(run_dir, tmp_path)
    _rewrite_ticks(copy, lambda k, t: {**t, "torque_over_limit": [1.2]} if k == 2 else t)
    with pytest.raises(InputError, match=r"line 3: torque_over_limit: expected a joint"):
        build_report(copy, video=False)


def test_the_feet_plot_notes_a_run_without_ankle_torques(run_dir, tmp_path) -> None:
    """A run recorded before the ankle torques were: the loads are drawn, the sole use is
    named as not recorded."""
    copy = _copy_run(run_dir, tmp_path)
    _rewrite_ticks(
        copy, lambda _, tick: {k: v for k, v in tick.items() if k != "ankle_torques_in_foot_nm"}
    )
    html = build_report(copy, video=False).read_text(encoding="utf-8")
    assert "sole use: no ankle_torques_in_foot_nm recorded" in html


def test_the_stance_timelines_show_the_walkers_timing_when_recorded(run_dir: Path) -> None:
    """The default method's run records the walker's (single, double) stance timing on every
    driven tick (its own 0.5 / 0.14 s in this 1 s walk: the operator's rhythm needs 3 steady
    steps first), and the Figure 11 plot gets a second panel for it; a run without the field
    gets one panel."""
    from styleteleop.report.plots import draw_stance_timelines

    run = read_run_folder(run_dir)
    timing = run.series("walker_timing_s", shape=(2,))
    assert timing is not None and len(timing.times_s) > 100
    np.testing.assert_allclose(timing.values, [[0.5, 0.14]] * len(timing.times_s))
    assert len(draw_stance_timelines(run, []).axes) == 2
    ticks = [{k: v for k, v in tick.items() if k != "walker_timing_s"} for tick in run.ticks]
    figure = draw_stance_timelines(dataclasses.replace(run, ticks=ticks), [])
    assert len(figure.axes) == 1
    plt.close("all")
