"""The command line: help for every command, record/inspect round trip, bad input -> exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from styleteleop.cli import EXIT_BAD_INPUT, build_parser, main

COMMANDS = (
    "inspect",
    "record",
    "run",
    "scenario",
    "scenario-results",
    "report",
    "inspect-run",
    "bench",
)
BENCHES = ("stand", "speed", "falls", "robust", "fuzz", "walk-grid")


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main([command, "--help"])
    assert exit_info.value.code == 0
    assert command in capsys.readouterr().out


def test_parser_lists_every_command() -> None:
    help_text = build_parser().format_help()
    for command in COMMANDS:
        assert command in help_text


def test_record_then_inspect_round_trip(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "walk.k4a.json"
    assert main(["record", "clip:walk", "--duration", "3", "--out", str(out)]) == 0
    assert out.is_file()
    assert not list(tmp_path.glob("*.tmp*")), "no temporary file left behind"
    capsys.readouterr()

    assert main(["inspect", "clip:walk", "--duration", "3", "--json"]) == 0
    clip_summary = json.loads(capsys.readouterr().out)
    assert main(["inspect", str(out), "--json"]) == 0
    file_summary = json.loads(capsys.readouterr().out)

    assert file_summary["format"] == "azure-kinect-json"
    assert file_summary["frames"] == clip_summary["frames"]
    assert file_summary["rate_hz"] == pytest.approx(clip_summary["rate_hz"], rel=1e-6)
    assert file_summary["duration_s"] == pytest.approx(clip_summary["duration_s"], abs=1e-6)
    assert file_summary["operator_height_m"] == pytest.approx(
        clip_summary["operator_height_m"], abs=1e-3
    )
    assert 1.6 < file_summary["operator_height_m"] < 1.9


def test_inspect_prints_a_readable_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["inspect", "clip:walk", "--noise", "none"]) == 0
    text = capsys.readouterr().out
    for label in ("frames", "rate", "duration", "operator height", "never tracked"):
        assert label in text


def _bad_json_file(tmp_path: Path) -> Path:
    path = tmp_path / "truncated.json"
    path.write_text('{"joint_names": ["PELVIS"], "frames": [{"timestamp_usec": 0, ')
    return path


def _empty_bvh(tmp_path: Path) -> Path:
    path = tmp_path / "empty.bvh"
    path.write_text("")
    return path


def _unmappable_bvh(tmp_path: Path) -> Path:
    path = tmp_path / "robot.bvh"
    path.write_text(
        "HIERARCHY\nROOT Base\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition"
        " Zrotation Xrotation Yrotation\n JOINT Arm\n {\n  OFFSET 0 10 0\n"
        "  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n"
        " }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n0 0 0 0 0 0 0 0 0\n"
    )
    return path


BAD_SOURCES = {
    "truncated json": (_bad_json_file, "truncated.json"),
    "empty bvh": (_empty_bvh, "empty.bvh"),
    "unmappable bvh": (_unmappable_bvh, "robot.bvh"),
    "missing file": (lambda tmp: tmp / "nowhere.json", "nowhere.json"),
    "unknown extension": (lambda tmp: tmp / "motion.c3d", "motion.c3d"),
    "unknown clip": (lambda tmp: "clip:moonwalk", "clip:moonwalk"),
}


@pytest.mark.parametrize("case", sorted(BAD_SOURCES))
def test_bad_input_is_one_line_and_exit_2(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    make, name = BAD_SOURCES[case]
    source = str(make(tmp_path))
    out = tmp_path / "out" / "never.json"
    assert main(["record", source, "--duration", "1", "--out", str(out)]) == EXIT_BAD_INPUT
    error = capsys.readouterr().err
    assert error.count("\n") == 1, error
    assert name in error
    assert "Traceback" not in error
    assert not out.exists(), "nothing half-written"


def test_installed_entry_point_prints_no_traceback(tmp_path: Path) -> None:
    source = _bad_json_file(tmp_path)
    completed = subprocess.run(
        [sys.executable, "-m", "styleteleop", "inspect", str(source)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert completed.returncode == EXIT_BAD_INPUT
    assert "Traceback" not in completed.stderr
    assert "truncated.json" in completed.stderr
    assert completed.stdout == ""


def test_inspect_processed_json_has_the_body_by_link(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plot = tmp_path / "fig5.png"
    argv = ["inspect", "clip:walk", "--duration", "3", "--processed", "--json", "--plot", str(plot)]
    assert main(argv) == 0
    summary = json.loads(capsys.readouterr().out)
    body = summary["body"]
    for link in ("root", "chest", "neck", "right_hip", "left_knee", "right_ankle", "left_elbow"):
        assert body["link_lengths_m"][link] > 0
        assert body["link_masses_kg"][link] > 0
    assert sum(body["link_masses_kg"].values()) == pytest.approx(body["total_mass_kg"], rel=1e-6)
    assert plot.is_file() and plot.stat().st_size > 10_000


def test_json_output_is_only_json_even_with_pybullet_loaded(tmp_path: Path) -> None:
    """PyBullet's C code prints at import and on URDF load: none of it may reach stdout."""
    completed = subprocess.run(
        [
            sys.executable,
            "-m",
            "styleteleop",
            "inspect",
            "clip:walk",
            "--duration",
            "2",
            "--processed",
            "--json",
            "--plot",
            str(tmp_path / "fig5.png"),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stderr
    assert json.loads(completed.stdout)["frames"] > 0


@pytest.mark.parametrize("bench", BENCHES)
def test_every_bench_has_help(bench: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["bench", bench, "--help"])
    assert exit_info.value.code == 0
    assert bench in capsys.readouterr().out


def test_bench_fuzz_small_pass_writes_its_json(tmp_path: Path, capsys) -> None:
    out = tmp_path / "fuzz.json"
    assert main(["bench", "fuzz", "--cases", "40", "--json", str(out)]) == 0
    result = json.loads(out.read_text())["fuzz"]
    assert result["cases"] == 40
    assert result["crashes"] == 0
    assert "0 crashes" in capsys.readouterr().out
