"""`styleteleop inspect-run RUN_DIR` on a hand-built run folder: a left foot sliding 3 cm."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from scipy.spatial.transform import Rotation

from styleteleop.cli import main
from styleteleop.report.plots import character_link_names

LEVEL_FOOT = Rotation.from_euler("x", 90, degrees=True).as_quat().tolist()


def _run_folder(folder: Path) -> Path:
    names = character_link_names()
    ticks = []
    for k in range(1, 41):
        links = [[0.0, 0.0, 0.9] for _ in names]
        links[names.index("left_ankle")] = [0.03 * (k - 1) / 39, 0.085, 0.05]
        links[names.index("right_ankle")] = [0.0, -0.085, 0.05]
        ticks.append(
            {
                "time_s": k / 133.0,
                "contact": "DS",
                "stance": "DS",
                "link_positions_m": links,
                "foot_orientations_xyzw": {"left": LEVEL_FOOT, "right": LEVEL_FOOT},
                "com_position_m": [0.03, 0.0, 0.85],
            }
        )
    folder.mkdir()
    (folder / "config.json").write_text("{}")
    (folder / "trajectory.jsonl").write_text("".join(json.dumps(t) + "\n" for t in ticks))
    return folder


def test_inspect_run_prints_the_first_anomalies(tmp_path, capsys) -> None:
    folder = _run_folder(tmp_path / "run")
    assert main(["inspect-run", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "episodes: foot_slide 1\n" in out
    # Beyond 2 cm from tick 27 of 39 on (k - 1 = 27, the 28th tick: 28/133 s).
    assert f"{28 / 133:7.3f} s  foot_slide               left" in out
    assert "peak 0.03 m" in out and "fall: none" in out


def test_inspect_run_on_a_missing_folder_is_one_line_and_status_2(tmp_path, capsys) -> None:
    assert main(["inspect-run", str(tmp_path / "absent")]) == 2
    err = capsys.readouterr().err
    assert "no such run folder" in err and "Traceback" not in err


@pytest.mark.parametrize("bad", [[1.0, 2.0], "x"])
def test_a_malformed_foot_orientation_names_its_line(tmp_path, capsys, bad) -> None:
    folder = _run_folder(tmp_path / "run")
    lines = (folder / "trajectory.jsonl").read_text().splitlines()
    tick = json.loads(lines[6])
    tick["foot_orientations_xyzw"]["left"] = bad
    lines[6] = json.dumps(tick)
    (folder / "trajectory.jsonl").write_text("\n".join(lines) + "\n")
    assert main(["inspect-run", str(folder)]) == 2
    assert "line 7: foot_orientations_xyzw.left" in capsys.readouterr().err
