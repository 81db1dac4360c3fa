"""The measurement behind `StanceConfig`'s defaults, on any BVH or Kinect recordings.

Per recording: percentiles of the left-right ankle and foot height differences, the number of
swings (ankle-height peaks), and how the paper's FSM annotation (section 5.1) splits the
frames for a few thresholds, with and without hysteresis.

    .venv/bin/python bench/measure_foot_heights.py ../shared/eval/dev/bvh/*.bvh
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.signal import find_peaks

from styleteleop.capture.joints import Joint
from styleteleop.capture.source import load_recording
from styleteleop.motion.stance import (
    StanceConfig,
    StanceState,
    operator_stance_state_with_hysteresis,
)

# A swing raises the ankle by 10-20 cm; 5 cm of prominence counts each swing once.
SWING_PROMINENCE_M = 0.05


def main(paths: list[str]) -> None:
    for path in paths:
        positions = load_recording(path).positions_m()
        heights = {
            name: positions[:, joint, 2]
            for name, joint in (
                ("ankle_left", Joint.ANKLE_LEFT),
                ("ankle_right", Joint.ANKLE_RIGHT),
                ("foot_left", Joint.FOOT_LEFT),
                ("foot_right", Joint.FOOT_RIGHT),
            )
        }
        print(path)
        for part in ("ankle", "foot"):
            difference = np.abs(heights[f"{part}_left"] - heights[f"{part}_right"])
            percentiles = np.nanpercentile(difference, [10, 25, 50, 75, 90, 99])
            print(f"  |{part} L - R| [m] p10..p99: " + " ".join(f"{v:.3f}" for v in percentiles))
        swings = sum(
            len(find_peaks(heights[f"ankle_{side}"], prominence=SWING_PROMINENCE_M)[0])
            for side in ("left", "right")
        )
        print(f"  swings (ankle peaks): {swings}, so about {2 * swings} state changes")
        for threshold_m in (0.02, 0.03, 0.05, 0.08):
            for hysteresis_m in (0.0, 0.01):
                config = StanceConfig(height_threshold_m=threshold_m, hysteresis_m=hysteresis_m)
                states = [StanceState.DOUBLE_STANCE]
                for left, right in zip(heights["ankle_left"], heights["ankle_right"], strict=True):
                    states.append(
                        operator_stance_state_with_hysteresis(left, right, states[-1], config)
                    )
                states = states[1:]
                changes = sum(a is not b for a, b in zip(states, states[1:], strict=False))
                share = {s.value: np.mean([x is s for x in states]) for s in StanceState}
                print(
                    f"  threshold {threshold_m:.2f} m, hysteresis {hysteresis_m:.2f} m: "
                    + " ".join(f"{k} {v:.2f}" for k, v in share.items())
                    + f", {changes} state changes"
                )


if __name__ == "__main__":
    main(sys.argv[1:])
