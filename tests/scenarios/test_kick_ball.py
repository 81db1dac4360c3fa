"""The kick-ball scenario: which foot kicks, where the ball goes, and the quick form's run."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT, Joint
from styleteleop.metrics.locomotion import horizontal_travel_m
from styleteleop.report.run_data import RunData
from styleteleop.scenarios import kick_ball
from styleteleop.scenarios.kick_ball import (
    ball_centre_ahead_m,
    kick_of,
    measured_practice,
    strike_on_path,
    walk_specs,
)


def feet_recording(left_x: np.ndarray, right_x: np.ndarray, period_s: float) -> Recording:
    frames = []
    for k, (lx, rx) in enumerate(zip(left_x, right_x, strict=True)):
        positions = np.zeros((JOINT_COUNT, 3))
        positions[Joint.FOOT_LEFT] = [lx, 0.1, 0.0]
        positions[Joint.FOOT_RIGHT] = [rx, -0.1, 0.0]
        confidence = np.full(JOINT_COUNT, JointConfidence.HIGH)
        frames.append(OperatorFrame(k * period_s, positions, confidence))
    return Recording("test", "bvh", tuple(frames))


def test_the_faster_foot_kicks_at_its_peak_speed() -> None:
    times = np.arange(11) * 0.1
    left = 1.0 * times  # 1 m/s throughout
    right = np.cumsum([0, 0, 0, 0, 0.1, 0.5, 0.2, 0, 0, 0, 0])  # 0.1, 0.6, 0.8 m at 0.4-0.6 s
    kick = kick_of(feet_recording(left, right, 0.1))
    assert kick.side == "right"
    assert kick.peak_time_s == pytest.approx(0.5)
    assert kick.peak_speed_m_per_s == pytest.approx(3.5)  # central difference (0.8 - 0.1) / 0.2


def test_deepmimics_kick_clip_kicks_with_the_right_foot() -> None:
    from styleteleop.capture.source import SourceOptions, load_recording

    kick = kick_of(load_recording("clip:kick", SourceOptions(noise="none", capture_rate_hz=30)))
    assert kick.side == "right"
    assert 0.5 < kick.peak_time_s < 0.8  # the clip is 1.53 s; the strike is in its middle
    assert kick.peak_speed_m_per_s > 5.0


def test_the_strike_is_where_the_rising_toe_crosses_the_balls_centre_height() -> None:
    times = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    toe = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0.05], [0.3, 0, 0.15], [0.4, 0, 0.3]])
    strike = strike_on_path(times, toe, peak_index=4, ball_radius_m=0.11)
    # Between samples 2 and 3: (0.11 - 0.05) / (0.15 - 0.05) = 0.6 of the way.
    assert strike.time_s == pytest.approx(0.26)
    np.testing.assert_allclose(strike.toe_in_world_m, [0.26, 0.0, 0.11])
    np.testing.assert_allclose(strike.direction_in_world_xy, [1.0, 0.0])
    with pytest.raises(ValueError, match="never below"):
        strike_on_path(times, toe + [0, 0, 0.2], peak_index=4, ball_radius_m=0.11)


def test_the_ball_goes_beyond_the_strike_along_the_forward() -> None:
    """Strike (1, 2), forward (0.6, -0.8), 0.5 m beyond, radius 0.1: centre 0.6 m along it."""
    centre = ball_centre_ahead_m(np.array([1.0, 2.0]), np.array([0.6, -0.8]), 0.5, 0.1)
    np.testing.assert_allclose(centre, [1.36, 1.52, 0.1])


def practice_run(heading_rad: float) -> RunData:
    """A hand-made practice run at 0.1 s ticks: the COM still at (1, 2), the root facing
    ``heading_rad``, the right foot flat and facing it, its ankle 0.05 m up, 5 (t - 0.3)^2 m
    along the heading from 0.3 s (speeding up) and rising 0.1 m per tick from 0.4 s."""
    from scipy.spatial.transform import Rotation

    from styleteleop.conventions import Y_UP_TO_Z_UP
    from styleteleop.report.plots import character_link_names

    names = character_link_names()
    facing = (Rotation.from_euler("z", heading_rad) * Y_UP_TO_Z_UP).as_quat().tolist()
    forward = np.array([np.cos(heading_rad), np.sin(heading_rad), 0.0])
    ticks = []
    for k in range(10):
        t = 0.1 * k
        ankle = np.array([1.0, 2.0, 0.05]) + 5.0 * max(t - 0.3, 0.0) ** 2 * forward
        ankle[2] += 0.1 * max(k - 4, 0)
        links = np.zeros((len(names), 3))
        links[names.index("right_ankle")] = ankle
        ticks.append(
            {
                "time_s": t,
                "com_position_m": [1.0, 2.0, 0.9],
                "root_orientation_xyzw": facing,
                "link_positions_m": links.tolist(),
                "foot_orientations_xyzw": {"right": facing, "left": facing},
            }
        )
    return RunData(Path("practice"), {}, None, (), tuple(ticks), None)


@pytest.mark.parametrize("heading_rad", [0.0, np.pi / 2])
def test_the_practice_reach_is_the_toes_strike_from_the_com_in_the_heading_frame(heading_rad):
    """The toe is 0.1335 m ahead of the ankle, 0.05 m below it (the sole's front): 0.1 m up at
    0.5 s, 0.2 m at 0.6 s, so it crosses 0.11 m a tenth of the way, at 0.51 s and (linearly
    between 0.2 and 0.45 m) 0.225 m ahead: the reach is (0.1335 + 0.225, 0) m, 0.51 s after a
    kick started at 0."""
    practice = measured_practice(practice_run(heading_rad), "right", 0.0, 0.9)
    x, y = practice.reach.strike_from_com_in_heading_m
    assert (x, y) == (pytest.approx(0.1335 + 0.225), pytest.approx(0.0, abs=1e-12))
    assert practice.reach.delay_s == pytest.approx(0.51)
    forward = np.array([np.cos(heading_rad), np.sin(heading_rad)])
    np.testing.assert_allclose(practice.forward_in_world, forward, atol=1e-12)
    np.testing.assert_allclose(practice.strike_in_world_m, [1.0, 2.0] + x * forward, atol=1e-12)
    with pytest.raises(ValueError, match="ends before"):
        measured_practice(practice_run(heading_rad), "right", 2.0, 0.9)
    with pytest.raises(ValueError, match="before the kick's start"):
        measured_practice(practice_run(heading_rad), "right", 0.55, 0.9)
    fell = dataclasses.replace(practice_run(heading_rad), events=({"kind": "fall", "time_s": 0.5},))
    with pytest.raises(ValueError, match="fell at 0.50 s"):
        measured_practice(fell, "right", 0.0, 0.9)


def test_horizontal_displacement_ignores_height() -> None:
    track = np.array([[1.0, 1.0, 0.11], [4.0, 5.0, 0.11], [1.0, 1.0, 2.0]])
    np.testing.assert_allclose(horizontal_travel_m(track), [0.0, 5.0, 0.0])


def test_walks_default_to_the_shared_ones_else_clip_walk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    given = walk_specs([Path("x/dataset-1_walk_proud_001.bvh")])
    assert given == {"swagger": str(Path("x/dataset-1_walk_proud_001.bvh"))}
    monkeypatch.setattr(kick_ball, "DEFAULT_WALKS_DIR", tmp_path)  # no shared walks there
    assert walk_specs(None) == {"clip-walk": "clip:walk"}


@pytest.fixture(scope="module")
def quick_kick(tmp_path_factory: pytest.TempPathFactory, dev_bvh_files: list[Path]):
    from styleteleop.scenarios.registry import run_scenario

    out = tmp_path_factory.mktemp("kick")
    walk = next(path for path in dev_bvh_files if "walk_normal" in path.name)
    return run_scenario("kick-ball", out, quick=True, bvh_files=[walk]), out, walk


def test_quick_kick_ball_report(quick_kick) -> None:
    import base64
    import io
    import re

    from PIL import Image

    result, out, _ = quick_kick
    assert [c["description"] for c in result["checks"]] == [
        "normal: the character reaches the ball standing",
        "normal: the kick moves the ball",
    ]
    assert json.loads((out / "scenario.json").read_text())["scenario"] == "kick-ball"
    page = (out / "report.html").read_text()
    assert "http" not in page.replace("http-equiv", "")
    sources = re.findall(r"""<img[^>]*\bsrc=['"]([^'"]+)['"]""", page)
    assert len(sources) == 2
    for source in sources:
        assert source.startswith("data:image/png;base64,")
        image = Image.open(io.BytesIO(base64.b64decode(source.split(",", 1)[1])))
        assert np.asarray(image.convert("L"), dtype=float).std() > 5, "a blank image"
    assert (out / "normal" / "report.html").is_file()


def test_the_ball_is_recorded_every_tick_from_where_it_was_placed(quick_kick) -> None:
    result, out, _ = quick_kick
    ticks = [json.loads(line) for line in (out / "normal" / "trajectory.jsonl").open()]
    assert all("ball_position_m" in tick for tick in ticks)
    placed = result["parameters"]["normal_ball_in_world_m"]
    np.testing.assert_allclose(ticks[0]["ball_position_m"], placed, atol=2e-3)
    config = json.loads((out / "normal" / "config.json").read_text())
    assert config["teleop"]["ball_position_in_world_m"] == pytest.approx(placed)


def test_the_prediction_maps_the_operator_as_the_run_did(quick_kick) -> None:
    """The predicted path's mapping is the motion stage's: the operator's scaled pelvis it
    predicts is the practice run's recorded ``target_root_position_m`` (horizontally; ticks fall on
    physics steps, so the times differ by under one step). The practice's walk is cut 1 s in,
    in the double stance the normal walk enters at 0.733 s from a left stance (its ankle
    heights, as `operator_stance_changes` reads them)."""
    from styleteleop.motion.stance import StanceState
    from styleteleop.scenarios.kick_ball import (
        QUICK_STILL_AFTER_S,
        QUICK_WALK_S,
        kick_recording,
        predicted_joint_path,
    )

    _, out, walk = quick_kick
    practice = kick_recording(str(walk), QUICK_WALK_S, QUICK_STILL_AFTER_S)
    assert (practice.cut_at.previous, practice.cut_at.state) == (
        StanceState.LEFT_STANCE,
        StanceState.DOUBLE_STANCE,
    )
    assert practice.cut_at.since_entry_s == pytest.approx(QUICK_WALK_S - 0.733, abs=0.02)
    recording = practice.recording
    times, pelvis = predicted_joint_path(recording, Joint.PELVIS)
    ticks = [json.loads(line) for line in (out / "normal-practice" / "trajectory.jsonl").open()]
    driven = [tick for tick in ticks if "target_root_position_m" in tick]
    assert len(driven) > 100
    run_times = np.array([tick["time_s"] for tick in driven])
    run_xy = np.array([tick["target_root_position_m"][:2] for tick in driven])
    predicted_xy = np.column_stack([np.interp(run_times, times, pelvis[:, k]) for k in (0, 1)])
    assert np.abs(predicted_xy - run_xy).max() < 0.01
    assert np.ptp(run_xy[:, 0]) > 0.1  # the pelvis moved: the comparison means something


def test_a_missing_walk_is_one_line_and_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from styleteleop.cli import EXIT_BAD_INPUT, main

    argv = ["scenario", "kick-ball", "--bvh", "no_such_walk.bvh", "--out", str(tmp_path)]
    assert main(argv) == EXIT_BAD_INPUT
    error = capsys.readouterr().err
    assert error.count("\n") == 1, error
    assert "no_such_walk.bvh" in error and "Traceback" not in error


@pytest.mark.parametrize("failures", [1, kick_ball.PRACTICE_TRIES])
def test_a_practice_that_does_not_strike_is_tried_again_walking_longer(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, failures: int
) -> None:
    """The runs and their measure stubbed: the first ``failures`` practices raise as a fall
    does; each retry's operator walks `PRACTICE_RETRY_S` longer; after the last, one failed
    check names every try."""
    from styleteleop.scenarios.base import ScenarioResult

    built: list[float] = []
    ran: list[str] = []

    def operator(walk_s: float) -> kick_ball.PracticeOperator:
        built.append(walk_s)
        frames = tuple(
            OperatorFrame(t, np.zeros((JOINT_COUNT, 3)), np.full(JOINT_COUNT, JointConfidence.HIGH))
            for t in (0.0, 1.0)
        )
        clip = Recording("kick", "bvh", frames)
        practice = Recording("walk", "bvh", frames, metadata={"chain": {"second_start_s": 0.5}})
        return kick_ball.PracticeOperator(practice, clip, kick_ball.Kick("right", 0.5, 4.0), None)

    def measured(run, side, kick_start_s, kick_length_s):
        if len(ran) <= failures:
            raise ValueError(f"fell ({len(ran)})")
        return "the practice"

    monkeypatch.setattr(kick_ball, "kick_recording", lambda walk, walk_s, *_: operator(walk_s))
    monkeypatch.setattr(kick_ball, "operator_stature", lambda recording: (1.7, None))
    monkeypatch.setattr(kick_ball, "run_one", lambda result, out, name, *a, **k: ran.append(name))
    monkeypatch.setattr(kick_ball, "read_run_folder", lambda path: path)
    monkeypatch.setattr(kick_ball, "measured_practice", measured)
    result = ScenarioResult("kick-ball")
    first = operator(2.0)
    practised = kick_ball._practised(
        result, tmp_path, "sneaky", "walk.bvh", first, 2.0, 1.0, 0, None
    )
    tries = min(failures + 1, kick_ball.PRACTICE_TRIES)
    names = ["sneaky-practice"] + [f"sneaky-practice-{k}" for k in range(2, tries + 1)]
    assert ran == names
    assert built == pytest.approx([2.0 + k * kick_ball.PRACTICE_RETRY_S for k in range(tries)])
    if failures < kick_ball.PRACTICE_TRIES:
        assert practised[1] == "the practice" and not result.checks
        assert result.parameters["sneaky_practice_run"] == names[-1]
    else:
        assert practised is None
        (check,) = result.checks
        assert not check.passed
        assert all(f"{name}: fell" in check.measured for name in names)
