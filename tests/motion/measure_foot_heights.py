"""One-off measurement behind `StanceConfig`'s defaults (not a test: pytest does not collect it).

Reads the Bandai walks of ../shared/eval/dev/bvh with a minimal BVH forward kinematics (that
dataset only: 6 channels per joint, Z-X-Y Euler order, centimetres, Y up) and prints, per
walk, percentiles of the left-right height difference of the ankles (Foot_L/_R) and toes, and
how the paper's FSM annotation splits the frames for a few thresholds.

    PYTHONPATH=src /work/devenv/bin/python tests/motion/measure_foot_heights.py ../shared/eval/dev/bvh

Once the project's BVH reader is merged this belongs in bench/, on top of that reader.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from scipy.signal import find_peaks
from scipy.spatial.transform import Rotation

from styleteleop.motion.stance import (
    StanceConfig,
    StanceState,
    operator_stance_state_with_hysteresis,
)

CM_TO_M = 0.01
# A swing raises the ankle by 10-20 cm; 5 cm of prominence counts each swing once.
SWING_PROMINENCE_M = 0.05


def joint_heights_m(path: Path, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """Height [m] above the lowest foot point of the walk, per frame, of the named joints."""
    tokens = path.read_text().split()
    parents: list[int] = []
    joint_names: list[str] = []
    stack: list[int] = []
    index = 0
    while tokens[index] != "MOTION":
        token = tokens[index]
        if token in ("ROOT", "JOINT"):
            joint_names.append(tokens[index + 1])
            parents.append(stack[-1] if stack else -1)
            stack.append(len(joint_names) - 1)
        elif token == "End":
            stack.append(-2)  # end sites carry no channels here
        elif token == "}":
            stack.pop()
        index += 1
    frame_count = int(tokens[index + 2])
    values = np.array(tokens[index + 6 :], dtype=np.float64).reshape(frame_count, -1)
    channels = values.reshape(frame_count, len(joint_names), 6)
    world_rotation = [None] * len(joint_names)
    world_position = [None] * len(joint_names)
    for joint, parent in enumerate(parents):
        # Bandai: position channels replace OFFSET; rotations Zrotation Xrotation Yrotation.
        local = Rotation.from_euler("ZXY", channels[:, joint, 3:], degrees=True)
        offset = channels[:, joint, :3]
        if parent < 0:
            world_rotation[joint], world_position[joint] = local, offset
        else:
            world_position[joint] = world_position[parent] + world_rotation[parent].apply(offset)
            world_rotation[joint] = world_rotation[parent] * local
    heights = {name: world_position[joint_names.index(name)][:, 1] * CM_TO_M for name in names}
    floor_m = min(h.min() for h in heights.values())
    return {name: h - floor_m for name, h in heights.items()}


def main(bvh_dir: str) -> None:
    for path in sorted(Path(bvh_dir).glob("dataset-*.bvh")):
        heights = joint_heights_m(path, ("Foot_L", "Foot_R", "Toes_L", "Toes_R"))
        print(path.name)
        for part in ("Foot", "Toes"):
            difference = np.abs(heights[f"{part}_L"] - heights[f"{part}_R"])
            pct = np.percentile(difference, [10, 25, 50, 75, 90, 99])
            print(f"  |{part}_L - {part}_R| [m] p10..p99: " + " ".join(f"{v:.3f}" for v in pct))
        swings = sum(
            len(find_peaks(heights[f"Foot_{side}"], prominence=SWING_PROMINENCE_M)[0])
            for side in "LR"
        )
        print(f"  swings (ankle peaks): {swings}, so about {2 * swings} state changes")
        for threshold_m in (0.02, 0.03, 0.05, 0.08):
            for hysteresis_m in (0.0, 0.01):
                config = StanceConfig(height_threshold_m=threshold_m, hysteresis_m=hysteresis_m)
                states = [StanceState.DOUBLE_STANCE]
                for left, right in zip(heights["Foot_L"], heights["Foot_R"], strict=True):
                    states.append(
                        operator_stance_state_with_hysteresis(left, right, states[-1], config)
                    )
                states = states[1:]
                changes = sum(a is not b for a, b in zip(states, states[1:], strict=False))
                share = {s.value: np.mean([x is s for x in states]) for s in StanceState}
                print(
                    f"  ankle threshold {threshold_m:.2f} m, hysteresis {hysteresis_m:.2f} m: "
                    + " ".join(f"{k} {v:.2f}" for k, v in share.items())
                    + f", {changes} state changes"
                )


if __name__ == "__main__":
    main(sys.argv[1])
