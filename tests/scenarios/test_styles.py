"""The styles scenario's pieces: which style a walk is, and the distinguishability criterion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from styleteleop.errors import InputError
from styleteleop.scenarios.styles import (
    DEFAULT_WALKS,
    curve_samples,
    default_walks,
    ordered_as_paper,
    pairwise_separations,
    style_of_file,
    styles_of_files,
)


def test_the_shared_walks_map_to_the_papers_styles() -> None:
    styles = {style_of_file(Path(name)) for name in DEFAULT_WALKS}
    assert styles == {"normal", "sneaky", "swagger"}
    assert style_of_file(Path("dataset-1_walk_not-confident_002.bvh")) == "sneaky"
    assert style_of_file(Path("dataset-1_walk_proud_001.bvh")) == "swagger"
    assert style_of_file(Path("/x/neutral_01_000.bvh")) == "normal"
    assert style_of_file(Path("/x/zombie_walk.bvh")) == "zombie_walk"  # its own name


def test_a_repeated_style_is_numbered() -> None:
    walks = styles_of_files([Path("a_normal.bvh"), Path("b_neutral.bvh"), Path("c_proud.bvh")])
    assert list(walks) == ["normal", "normal-2", "swagger"]
    assert walks["normal-2"] == Path("b_neutral.bvh")


def test_missing_shared_walks_are_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="--bvh"):
        default_walks(tmp_path)


def test_pairwise_separations_by_hand() -> None:
    samples = {"a": np.array([0.0, 2.0]), "b": np.array([4.0, 6.0]), "c": np.array([0.0, 2.0])}
    separations = pairwise_separations(samples)
    assert list(separations) == [("a", "b"), ("a", "c"), ("b", "c")]
    assert separations[("a", "b")] == pytest.approx(4.0)  # |5 - 1| / 1
    assert separations[("a", "c")] == pytest.approx(0.0)
    assert separations[("b", "c")] == pytest.approx(4.0)


def test_ankle_speed_is_compared_by_magnitude_and_the_normal_as_it_is() -> None:
    # Up and down at the same speed is one speed; a normal's sign is its direction.
    np.testing.assert_allclose(curve_samples(np.array([-0.5, 0.5]), "ankle_speed_r"), [0.5, 0.5])
    np.testing.assert_allclose(curve_samples(np.array([-0.5, 0.5]), "N_r_y"), [-0.5, 0.5])


def test_order_as_in_figure_14() -> None:
    assert ordered_as_paper({"sneaky": 0.1, "normal": 0.2, "swagger": 0.3})
    assert not ordered_as_paper({"sneaky": 0.1, "normal": 0.4, "swagger": 0.3})
    assert not ordered_as_paper({"sneaky": float("nan"), "normal": 0.2, "swagger": 0.3})


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["scenario", "push-step", "--bvh", "walk.bvh"], "--bvh"),  # push takes no walks
        (["scenario", "sync", "--bvh", "no_such_walk.bvh"], "no_such_walk.bvh"),
        (["scenario", "styles", "--bvh", "no_such_walk.bvh"], "no_such_walk.bvh"),
    ],
)
def test_bad_walk_options_are_one_line_and_exit_2(
    argv: list[str], named: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from styleteleop.cli import EXIT_BAD_INPUT, main

    assert main([*argv, "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    error = capsys.readouterr().err
    assert error.count("\n") == 1, error
    assert named in error
    assert "Traceback" not in error
