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


@pytest.fixture(scope="session")
def dev_bvh_files(dev_data_dir: Path) -> list[Path]:
    files = sorted((dev_data_dir / "bvh").glob("*.bvh"))
    if not files:
        pytest.skip(f"no BVH files in {dev_data_dir / 'bvh'}")
    return files


@pytest.fixture(scope="session")
def dev_kinect_files(dev_data_dir: Path) -> list[Path]:
    files = sorted((dev_data_dir / "kinect").glob("*.json"))
    if not files:
        pytest.skip(f"no Kinect JSON files in {dev_data_dir / 'kinect'}")
    return files


@pytest.fixture(scope="session")
def character_model():
    """The simulated character's model (joint axes, limits, masses), loaded once."""
    from styleteleop.sim.character import load_character_model

    return load_character_model()


@pytest.fixture(scope="session")
def standing_recording():
    """A function (stature_m, duration_s, rate_hz=16) -> the virtual body's rest pose held
    still, as a clean 16 Hz sensor reports it, calibrated like a clip."""
    import numpy as np

    from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
    from styleteleop.capture.joints import JOINT_COUNT
    from styleteleop.capture.virtual_body import VirtualHumanBody

    def make(stature_m: float, duration_s: float, rate_hz: float = 16.0) -> Recording:
        body = VirtualHumanBody(stature_m)
        positions_m, orientations_xyzw = body.azure_joints_in_world(body.rest_link_poses())
        confidence = np.full(JOINT_COUNT, JointConfidence.HIGH, dtype=np.uint8)
        frames = tuple(
            OperatorFrame(k / rate_hz, positions_m[0], confidence, orientations_xyzw[0])
            for k in range(int(duration_s * rate_hz) + 1)
        )
        return Recording(
            source="test:standing",
            format="deepmimic-clip",
            frames=frames,
            metadata={"operator_height_m": stature_m},
        )

    return make
