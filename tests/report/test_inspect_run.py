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
                "foot_normal_forces_n": {"left": 200.0 + k, "right": 241.0 - k},
                "ankle_torques_in_foot_nm": {"left": [4.5, 0.0, 0.0], "right": [0.0, 0.0, 5.22]},
            }
        )
    folder.mkdir()
    (folder / "config.json").write_text("{}")
    (folder / "trajectory.jsonl").write_text("".join(json.dumps(t) + "\n" for t in ticks))
    return folder


def _set_tick_field(folder: Path, index: int, field: str, value) -> None:
    """Set one field of tick ``index`` (0-based) in the folder's trajectory.jsonl."""
    path = folder / "trajectory.jsonl"
    lines = path.read_text().splitlines()
    tick = json.loads(lines[index])
    tick[field] = value
    lines[index] = json.dumps(tick)
    path.write_text("\n".join(lines) + "\n")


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


@pytest.mark.parametrize(
    ("field", "value", "place"),
    [
        ("ankle_torques_in_foot_nm", {"left": "x", "right": [0.0, 0.0, 0.0]}, "ankle_torques"),
        ("foot_normal_forces_n", {"left": None, "right": 2.0}, "foot_normal_forces_n"),
    ],
)
def test_the_anomalies_refuse_a_malformed_sole_field(tmp_path, capsys, field, value, place) -> None:
    folder = _run_folder(tmp_path / "run")
    _set_tick_field(folder, 4, field, value)
    assert main(["inspect-run", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "line 5" in err and place in err and "Traceback" not in err


def test_the_timeline_prints_every_nth_tick_with_the_capture_point(tmp_path, capsys) -> None:
    folder = _run_folder(tmp_path / "run")
    _set_tick_field(folder, 0, "com_velocity_m_per_s", [0.3, -0.1, 0.0])
    assert main(["inspect-run", str(folder), "--timeline", "--every", "10"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("t [s] | op | char | contact")
    assert len(out) == 1 + 4  # ticks 1, 11, 21, 31 of 40
    first = [cell.strip() for cell in out[1].split("|")]
    # p + v / omega, omega = sqrt(9.8 / 0.85): 0.03 + 0.3 * 0.2945 = 0.1184, -0.0294
    omega = (9.8 / 0.85) ** 0.5
    assert first[7] == f"{0.03 + 0.3 / omega:+.3f} {-0.1 / omega:+.3f}"
    assert first[1] == "-" and first[3] == "DS"  # no operator stance recorded
    assert first[4] == "201  240"  # the feet's normal forces, left then right
    # Of each sole: left 4.5 N m of roll on 201 N, a CoP 0.0224 m to the side, ~half of 0.045 m;
    # right 5.22 N m toe-up on 240 N, 0.02175 m behind the ankle, half the heel.
    assert first[5] == "0.50 0.50"
    assert first[10] == "+0.000 -0.085 +0.050"
    second = [cell.strip() for cell in out[2].split("|")]
    assert second[7] == "-" and second[8] == "-"  # no velocity, so no capture point


def test_the_timeline_names_a_malformed_field_and_its_line(tmp_path, capsys) -> None:
    folder = _run_folder(tmp_path / "run")
    _set_tick_field(folder, 3, "com_velocity_m_per_s", [1.0, 2.0])
    assert main(["inspect-run", str(folder), "--timeline"]) == 2
    err = capsys.readouterr().err
    assert "line 4" in err and "com_velocity_m_per_s" in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("field", "value", "place"),
    [
        ("contact", ["DS"], "contact"),
        ("stance", "XS", "stance"),
        ("torque_terms_norm_nm", [1.0, 2.0], "torque_terms_norm_nm"),
        ("torque_terms_norm_nm", {"pid": "x"}, "torque_terms_norm_nm"),
        ("foot_normal_forces_n", {"left": "heavy", "right": 2.0}, "foot_normal_forces_n"),
        (
            "ankle_torques_in_foot_nm",
            {"left": [1.0, 2.0], "right": [0.0, 0.0, 0.0]},
            "ankle_torques_in_foot_nm.left",
        ),
        ("root_orientation_xyzw", [0.0, 0.0, 1.0], "root_orientation_xyzw"),
    ],
)
def test_the_timeline_refuses_malformed_text_and_term_fields(
    tmp_path, capsys, field, value, place
) -> None:
    folder = _run_folder(tmp_path / "run")
    _set_tick_field(folder, 2, field, value)
    (folder / "config.json").write_text('{"teleop": []}')  # a config without a world: 9.8
    assert main(["inspect-run", str(folder), "--timeline"]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and place in err and "Traceback" not in err


def test_a_zero_root_quaternion_has_no_heading(tmp_path, capsys) -> None:
    folder = _run_folder(tmp_path / "run")
    _set_tick_field(folder, 0, "root_orientation_xyzw", [0.0, 0.0, 0.0, 0.0])
    assert main(["inspect-run", str(folder), "--timeline", "--to", "0.01"]) == 0
    row = [cell.strip() for cell in capsys.readouterr().out.splitlines()[1].split("|")]
    assert row[12] == "- / -"
