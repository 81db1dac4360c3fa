"""`inspect --processed`: the Figure 5 PNG and the JSON summary."""

from __future__ import annotations

import json

import matplotlib.image
import numpy as np
import pytest

from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.errors import InputError
from styleteleop.processing.stage import process_recording
from styleteleop.report.processing_plot import (
    format_processed_summary,
    processed_summary,
    write_processing_plot,
)


@pytest.fixture(scope="module")
def walk_run(character_model):
    return process_recording(
        load_recording("clip:walk", SourceOptions(duration_s=2.0)), character_model
    )


def test_plot_is_a_png_with_curves_on_it(walk_run, tmp_path) -> None:
    path = write_processing_plot(walk_run, tmp_path / "sub" / "figure5.png", title="clip:walk")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = matplotlib.image.imread(path)[..., :3]
    assert pixels.shape[0] > 400 and pixels.shape[1] > 600
    # Not blank: the three curve colours (blue, green, red of tab10) are drawn.
    for rgb in ((0.12, 0.47, 0.71), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16)):
        near = np.all(np.abs(pixels - rgb) < 0.08, axis=-1)
        assert near.sum() > 500, rgb


def test_plot_refuses_unknown_joint_and_axis(walk_run, tmp_path) -> None:
    with pytest.raises(InputError, match="joint: unknown revolute joint 'chest'"):
        write_processing_plot(walk_run, tmp_path / "a.png", joint="chest")
    with pytest.raises(InputError, match="com axis"):
        write_processing_plot(walk_run, tmp_path / "a.png", com_axis="w")


def test_summary_is_json_keyed_by_character_link(walk_run) -> None:
    summary = json.loads(json.dumps(processed_summary(walk_run, "figure5.png")))
    body = summary["body"]
    assert set(body["link_lengths_m"]) == set(body["link_masses_kg"])
    assert {"root", "chest", "neck", "right_knee", "left_elbow"} <= set(body["link_masses_kg"])
    assert sum(body["link_masses_kg"].values()) == pytest.approx(body["total_mass_kg"])
    assert summary["plot"] == "figure5.png"
    assert summary["control_ticks"] == len(walk_run.samples)
    rows = {row["link"]: row for row in summary["paper_table2_comparison"]}
    assert rows["right_hip"]["paper_mass_kg"] == 11.5
    # The walking operator's COM moves forward along x over 2 s.
    low, high = summary["com_range_in_world_m"]["x"]
    assert high - low > 1.0
    text = format_processed_summary(summary)
    assert "right_knee" in text and "kg" in text
