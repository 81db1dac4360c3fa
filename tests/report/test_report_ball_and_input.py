"""The run report draws the resting ball and the input fallback, read from the run folder."""

from __future__ import annotations

import base64
import io
import json
import re
import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from styleteleop.capture.faults import drop_frames
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.report.plots import (
    character_link_names,
    draw_ball,
    draw_com_top_view,
    draw_input_fallback,
    input_outages_s,
)
from styleteleop.report.run_data import read_run_folder
from styleteleop.report.run_report import build_report
from styleteleop.teleop import TeleopConfig, TeleopRun

BLANK_STD = 5.0  # as tests/report/test_run_report.py: a flat image is 0
DURATION_S = 2.5
DROPOUT_AT_S, DROPOUT_S = 1.0, 0.8
BALL_DROPPED_FROM_M = (0.4, 0.0, 0.3)  # above the ground: it falls to rest at its radius


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A real run: the standing operator out of view 0.8 s from 1 s, a ball dropped in front."""
    folder = tmp_path_factory.mktemp("ball_input")
    recording = drop_frames(
        load_recording("clip:stand", SourceOptions(duration_s=DURATION_S)), DROPOUT_AT_S, DROPOUT_S
    )
    config = TeleopConfig(
        source="clip:stand", duration_s=DURATION_S, ball_position_in_world_m=BALL_DROPPED_FROM_M
    )
    TeleopRun(config, folder, recording=recording).run()
    return folder


@pytest.fixture(scope="module")
def html(run_dir) -> str:
    return build_report(run_dir, video=False).read_text(encoding="utf-8")


def _image(html: str, alt: str) -> Image.Image:
    (payload,) = re.findall(rf'<img src="data:image/png;base64,([^"]+)" alt="{alt}"', html)
    return Image.open(io.BytesIO(base64.b64decode(payload, validate=True)))


def _ticks(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "trajectory.jsonl").read_text().splitlines()]


@pytest.mark.parametrize("alt", ["Ball", "Input fallback"])
def test_the_report_shows_the_plot_and_it_is_not_blank(html, alt) -> None:
    image = _image(html, alt)
    assert float(np.asarray(image.convert("L"), dtype=float).std()) > BLANK_STD
    assert "plot skipped" not in html


def test_the_ball_plot_draws_the_recorded_ball(run_dir) -> None:
    ticks = _ticks(run_dir)
    ball = np.array([tick["ball_position_m"] for tick in ticks])
    times_s = np.array([tick["time_s"] for tick in ticks])
    figure = draw_ball(read_run_folder(run_dir), notes := [])
    travel, height = figure.axes[0].lines[:2]
    np.testing.assert_allclose(travel.get_xdata(), times_s)
    np.testing.assert_allclose(
        travel.get_ydata(), np.linalg.norm(ball[:, :2] - ball[0, :2], axis=1)
    )
    np.testing.assert_allclose(height.get_ydata(), ball[:, 2])
    # the real drop: from where it was put to resting on its 0.11 m radius
    assert height.get_ydata()[0] == pytest.approx(0.3, abs=0.01)
    assert height.get_ydata()[-1] == pytest.approx(0.11, abs=0.01)
    right_ankle = np.array(
        [tick["link_positions_m"][character_link_names().index("right_ankle")] for tick in ticks]
    )
    (left, right) = figure.axes[1].lines
    np.testing.assert_allclose(right.get_ydata(), np.linalg.norm(right_ankle - ball, axis=1))
    assert notes == []
    plt.close(figure)
    top_view = draw_com_top_view(read_run_folder(run_dir), [])
    (path,) = [line for line in top_view.axes[0].lines if line.get_label() == "ball"]
    np.testing.assert_allclose(path.get_xdata(), ball[:, 0])
    plt.close(top_view)


def test_the_input_plot_draws_the_recorded_weight_and_outage(run_dir) -> None:
    ticks = _ticks(run_dir)
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    lost = [e["time_s"] for e in events if e["kind"] == "input_lost"]
    resumed = [e["time_s"] for e in events if e["kind"] == "input_resumed"]
    # the dropout is seen once, 0.3 s without a frame after the last one before it
    assert len(lost) == 1 and len(resumed) == 1
    assert DROPOUT_AT_S < lost[0] < resumed[0] < DROPOUT_AT_S + DROPOUT_S + 0.1
    figure = draw_input_fallback(read_run_folder(run_dir), [])
    (weight,) = [line for line in figure.axes[0].lines if line.get_label() == "fallback weight"]
    expected = [tick.get("input_fallback_weight", 0.0) for tick in ticks]
    np.testing.assert_allclose(weight.get_ydata(), expected)
    assert max(expected) == pytest.approx(1.0)  # 0.57 s lost: the 0.5 s blend completes
    (span,) = figure.axes[0].patches  # axvspan: a rectangle, x in data coordinates
    assert (span.get_x(), span.get_x() + span.get_width()) == pytest.approx((lost[0], resumed[0]))
    plt.close(figure)


def test_without_ball_or_loss_the_plots_are_skipped_with_a_note(run_dir, tmp_path) -> None:
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    ticks = _ticks(copy)
    stripped = [
        {k: v for k, v in tick.items() if k not in ("ball_position_m", "input_fallback_weight")}
        for tick in ticks
    ]
    (copy / "trajectory.jsonl").write_text("".join(json.dumps(t) + "\n" for t in stripped))
    (copy / "events.jsonl").write_text("")
    page = build_report(copy, video=False).read_text(encoding="utf-8")
    assert "plot skipped: the run has no ball (no ball_position_m recorded)" in page
    assert "plot skipped: the input was never lost" in page
    assert 'alt="Ball"' not in page and 'alt="Input fallback"' not in page


def test_outages_pair_lost_with_resumed_and_run_to_the_end() -> None:
    events = [
        {"time_s": 1.0, "kind": "input_lost"},
        {"time_s": 1.5, "kind": "input_resumed"},
        {"time_s": 0.5, "kind": "fall"},
        {"time_s": 3.0, "kind": "input_lost"},
    ]
    assert input_outages_s(events, end_s=4.0) == [(1.0, 1.5), (3.0, 4.0)]
    assert input_outages_s([], end_s=4.0) == []
