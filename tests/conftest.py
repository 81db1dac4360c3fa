"""Shared fixtures. Tests that need ../shared (real recordings) skip with a message when absent."""

from __future__ import annotations

from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parents[1]
SHARED_DIR = PROJECT_ROOT.parent / "shared"
DEV_DATA_DIR = SHARED_DIR / "eval" / "dev"


@pytest.fixture(scope="session")
def dev_data_dir() -> Path:
    """../shared/eval/dev: real recorded motion (BVH walks, a Kinect squat)."""
    if not DEV_DATA_DIR.is_dir():
        pytest.skip(f"shared development data not found at {DEV_DATA_DIR} (../shared/eval/dev)")
    return DEV_DATA_DIR


def _dev_files(folder: Path, pattern: str, what: str) -> list[Path]:
    files = sorted(folder.glob(pattern))
    if not files:
        pytest.skip(f"no {what} files in {folder}")
    return files


@pytest.fixture(scope="session")
def dev_bvh_files(dev_data_dir: Path) -> list[Path]:
    return _dev_files(dev_data_dir / "bvh", "*.bvh", "BVH")


@pytest.fixture(scope="session")
def dev_kinect_files(dev_data_dir: Path) -> list[Path]:
    return _dev_files(dev_data_dir / "kinect", "*.json", "Kinect JSON")


@pytest.fixture(scope="session")
def character_model():
    """The simulated character's model (joint axes, limits, masses), loaded once."""
    from styleteleop.sim.character import load_character_model

    return load_character_model()


@pytest.fixture(scope="session")
def standing_recording():
    """A function (stature_m, duration_s, rate_hz=16) -> the virtual operator standing still
    as a clean sensor reports it (`clip:stand` with the noise off)."""
    from styleteleop.capture.scripted_operators import read_standing_operator
    from styleteleop.capture.sensor_noise import SensorNoiseConfig

    def make(stature_m: float, duration_s: float, rate_hz: float = 16.0):
        return read_standing_operator(
            operator_height_m=stature_m,
            capture_rate_hz=rate_hz,
            duration_s=duration_s,
            noise=SensorNoiseConfig.off(),
        )

    return make


@pytest.fixture(scope="session")
def papers_clip_config():
    """A function (source, duration_s) -> the run config of ``source`` with the 1.75 m virtual
    operator under the paper's method (`presets.papers_method`; the default is the walker's)."""
    from styleteleop.capture.source import SourceOptions
    from styleteleop.presets import papers_method, with_method
    from styleteleop.teleop import TeleopConfig

    def make(source: str, duration_s: float):
        config = TeleopConfig(
            source=source,
            duration_s=duration_s,
            source_options=SourceOptions(operator_height_m=1.75),
        )
        return with_method(config, papers_method())

    return make
