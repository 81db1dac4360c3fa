"""Issue 5, sessions 12-14: the whole-body law (``controller.law="whole_body"``) with the
walker's legs walks clip:walk where the paper's law falls, and with the lift-off gate of the
``whole-body-walker`` preset stands through clip:punch."""

from __future__ import annotations

import dataclasses

import numpy as np

from styleteleop.benchmarks.overrides import PRESETS, parse_overrides
from styleteleop.capture.source import SourceOptions
from styleteleop.control.controller import ControllerConfig
from styleteleop.presets import whole_body_walker
from styleteleop.report.plots import character_link_names
from styleteleop.report.run_data import read_run_folder
from styleteleop.teleop import TeleopConfig, TeleopRun

# scripts/walker_search.py's candidate 253 (session 11), its motion.walker_legs settings: the
# default's, with its own stance knee and swing, without sessions 12-13's single-stance limits.
CANDIDATE_253_WALKER_LEGS = dataclasses.replace(
    whole_body_walker().motion.walker_legs,
    stance_knee_rad=-0.0467966,
    max_single_stance_s=0.0,
    max_lift_off_capture_offset_m=0.0,
    swing_path="walker",
)


def test_the_whole_body_law_walks_the_walk_clip_where_the_papers_falls(
    tmp_path, papers_clip_config
) -> None:
    """clip:walk at 1.75 m, seed 0, 6 s: the paper's law falls at ~2 s (README); the
    whole-body law with the walker's legs stands, takes all but at most one of the operator's
    steps, within the paper's sync delay (measured over 20 s: up, 32 of 32 steps, 0.135 s)."""
    paper = papers_clip_config("clip:walk", 6.0)
    whole_body = dataclasses.replace(
        paper,
        controller=ControllerConfig(law="whole_body"),
        motion=dataclasses.replace(
            paper.motion, leg_targets="walker", walker_legs=CANDIDATE_253_WALKER_LEGS
        ),
    )
    metrics = TeleopRun(whole_body, tmp_path / "whole_body").run()
    assert not metrics["fell"], metrics["fall_time_s"]
    assert metrics["operator_steps"] >= 8
    assert metrics["character_steps"] >= metrics["operator_steps"] - 1
    assert metrics["sync_delay_max_s"] <= 0.172
    assert TeleopRun(paper, tmp_path / "paper").run()["fell"]


def test_the_lift_off_gate_keeps_the_walker_up_through_the_punch_clip(tmp_path) -> None:
    """clip:punch at 1.75 m, seed 0, 7 s: the operator ends in a wide stance that the FSM
    reads, through the sensor noise, as lift-offs; without the gate
    (``max_lift_off_capture_offset_m=0``) the walker lifts a foot with its weight far out
    over the other (0.28 m in session 13) and falls (at 5.24 s), with the default it stays on
    both feet (up over 20 s, README)."""
    base = TeleopConfig(
        source="clip:punch", duration_s=7.0, source_options=SourceOptions(operator_height_m=1.75)
    )
    preset = parse_overrides(PRESETS["whole-body-walker"]).teleop(base)
    gateless = dataclasses.replace(
        preset,
        motion=dataclasses.replace(
            preset.motion,
            walker_legs=dataclasses.replace(
                preset.motion.walker_legs, max_lift_off_capture_offset_m=0.0
            ),
        ),
    )
    assert not TeleopRun(preset, tmp_path / "gate").run()["fell"]
    assert TeleopRun(gateless, tmp_path / "gateless").run()["fell"]


def test_the_default_character_kicks_when_the_operator_kicks(tmp_path) -> None:
    """clip:kick at 1.75 m, seed 0, the first 1.6 s (the kick peaks at ~0.7 s): with the
    operator's swing (session 16, the default) the kicking ankle goes up 1.17 m at 4.9 m/s
    (README, "The operator's swing"); with the walker's own swing it stays under 0.12 m
    and 0.6 m/s."""
    base = TeleopConfig(
        source="clip:kick", duration_s=1.6, source_options=SourceOptions(operator_height_m=1.75)
    )
    own_swing = dataclasses.replace(
        base,
        motion=dataclasses.replace(
            base.motion,
            walker_legs=dataclasses.replace(base.motion.walker_legs, swing_path="walker"),
        ),
    )
    ankle = character_link_names().index("right_ankle")
    peaks = {}
    for name, config in (("operator", base), ("walker", own_swing)):
        metrics = TeleopRun(config, tmp_path / name).run()
        assert not metrics["fell"], (name, metrics["fall_time_s"])
        links = read_run_folder(tmp_path / name).series(
            "link_positions_m", shape=(len(character_link_names()), 3)
        )
        heights = links.values[:, ankle, 2]
        speeds = np.linalg.norm(
            np.gradient(links.values[:, ankle, :2], links.times_s, axis=0), axis=1
        )
        peaks[name] = (heights.max(), speeds.max())
    assert peaks["operator"][0] > 0.5 and peaks["operator"][1] > 2.5, peaks
    assert peaks["walker"][0] < 0.2 and peaks["walker"][1] < 1.0, peaks
