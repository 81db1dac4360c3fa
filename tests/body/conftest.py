"""Body-test fixtures: a T-posed operator frame of a given stature (not the project's virtual
body, which lives in capture/virtual_body.py on another branch).

Joint heights and segment lengths as fractions of stature H: Drillis and Contini (1966), as
drawn in Winter (2009), Figure 4.1 (shoulder 0.818 H, hip 0.530 H, knee 0.285 H, ankle 0.039 H;
upper arm 0.186 H, forearm 0.146 H, hand 0.108 H, shoulder width 0.259 H, foot 0.152 H). The
facing direction is world +X, left +Y, up +Z.
"""

from __future__ import annotations

import numpy as np
import pytest

from styleteleop.capture.frame import JointConfidence, OperatorFrame
from styleteleop.capture.joints import JOINT_COUNT, Joint

# Capsule radii [m] for a 1.75 m body: round numbers of human girths, for tests only.
TEST_RADII_M = {
    "root": 0.13,
    "chest": 0.13,
    "neck": 0.09,
    **{f"{side}_hip": 0.08 for side in ("right", "left")},
    **{f"{side}_knee": 0.05 for side in ("right", "left")},
    **{f"{side}_ankle": 0.04 for side in ("right", "left")},
    **{f"{side}_shoulder": 0.05 for side in ("right", "left")},
    **{f"{side}_elbow": 0.04 for side in ("right", "left")},
    **{f"{side}_wrist": 0.035 for side in ("right", "left")},
}


def tpose_frame(stature_m: float = 1.75, timestamp_s: float = 0.0) -> OperatorFrame:
    h = stature_m
    positions = np.zeros((JOINT_COUNT, 3))

    def put(joint: Joint, x: float, y: float, z: float) -> None:
        positions[joint] = (x, y, z)

    put(Joint.PELVIS, 0.0, 0.0, 0.53 * h)
    put(Joint.SPINE_NAVEL, 0.0, 0.0, 0.60 * h)
    put(Joint.SPINE_CHEST, 0.0, 0.0, 0.72 * h)
    put(Joint.NECK, 0.0, 0.0, 0.83 * h)
    put(Joint.HEAD, 0.0, 0.0, 0.935 * h)
    put(Joint.NOSE, 0.05 * h, 0.0, 0.935 * h)
    for side, sign in (("LEFT", 1.0), ("RIGHT", -1.0)):
        joint = {
            name: Joint[f"{name}_{side}"]
            for name in (
                "CLAVICLE",
                "SHOULDER",
                "ELBOW",
                "WRIST",
                "HAND",
                "HANDTIP",
                "THUMB",
                "HIP",
                "KNEE",
                "ANKLE",
                "FOOT",
                "EYE",
                "EAR",
            )
        }
        shoulder_y = 0.1295 * h
        put(joint["CLAVICLE"], 0.0, sign * 0.05 * h, 0.81 * h)
        put(joint["SHOULDER"], 0.0, sign * shoulder_y, 0.818 * h)
        put(joint["ELBOW"], 0.0, sign * (shoulder_y + 0.186 * h), 0.818 * h)
        wrist_y = shoulder_y + (0.186 + 0.146) * h
        put(joint["WRIST"], 0.0, sign * wrist_y, 0.818 * h)
        put(joint["HAND"], 0.0, sign * (wrist_y + 0.05 * h), 0.818 * h)
        put(joint["HANDTIP"], 0.0, sign * (wrist_y + 0.108 * h), 0.818 * h)
        put(joint["THUMB"], 0.02 * h, sign * (wrist_y + 0.04 * h), 0.818 * h)
        put(joint["HIP"], 0.0, sign * 0.055 * h, 0.53 * h)
        put(joint["KNEE"], 0.0, sign * 0.06 * h, 0.285 * h)
        put(joint["ANKLE"], 0.0, sign * 0.065 * h, 0.039 * h)
        put(joint["FOOT"], 0.11 * h, sign * 0.07 * h, 0.012 * h)
        put(joint["EYE"], 0.05 * h, sign * 0.02 * h, 0.945 * h)
        put(joint["EAR"], 0.0, sign * 0.045 * h, 0.935 * h)
    confidence = np.full(JOINT_COUNT, JointConfidence.HIGH)
    return OperatorFrame(timestamp_s, positions, confidence)


@pytest.fixture
def tpose() -> OperatorFrame:
    """A 1.75 m operator in a T-pose."""
    return tpose_frame(1.75)


@pytest.fixture
def capsule_radii_m() -> dict[str, float]:
    return dict(TEST_RADII_M)
