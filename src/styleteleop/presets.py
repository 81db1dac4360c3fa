"""The loop's two methods, by name (`--preset NAME`): which balance law and which legs.

- ``whole-body-walker``, the default of every run (`teleop.TeleopConfig`): section 5's
  motion stage with the reference walker's legs (`motion.walker_legs`: the operator sets
  when a foot lifts and lands, the heading and the whole upper body; the swing foot lands at
  the linear inverted pendulum's capture-point placement) under the whole-body law
  (`control.whole_body`: one bounded least squares per tick over the joint accelerations,
  contact forces and torques) instead of section 6's. Sessions 11-13 (docs/walk-investigation.md):
  the walker's settings are scripts/walker_search.py's candidate 253, plus the lift-off gate,
  no weight shift and the 6 cm support margin of session 13, session 14's stance knee,
  session 16's swing with the operator's foot heights and kicks, session 17's looser
  sideways COM row in single stance, and session 19's steps timed by the operator's rhythm
  once it walks steadily (the time-synchronising compensation; off with `--no-compensation`)
  and its faster steady walk (session 17's walking release and session 18's ramped speed
  scale, both after 3 steady steps).
- ``paper``: the paper's method as written, section 5.3's legs from the operator and section
  6's PID, gravity compensation and CR-VC (`ControllerConfig()`, `MotionConfig()`). In
  PyBullet it falls within 1-4 steps of every moving source (README, "Deviations from the
  paper"); kept runnable for comparison, as DESIGN.md asks.

Everything else (capture, processing, the features, the FSM of the operator's stance, the
upper body) is the same in both. The presets are whole configs, not lists of options:
`benchmarks.overrides.presets_as_options` writes each as the ``--set`` options that set every
field in which the two differ.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, TypeVar

from styleteleop.control.controller import ControllerConfig
from styleteleop.control.whole_body import WholeBodyConfig
from styleteleop.motion.stage import MotionConfig
from styleteleop.motion.walker_legs import WalkerLegsConfig

WHOLE_BODY_WALKER = "whole-body-walker"
PAPER = "paper"
DEFAULT_PRESET = WHOLE_BODY_WALKER
Config = TypeVar("Config", bound=Any)


@dataclass(frozen=True)
class Method:
    """A preset: the controller and motion configs of a run."""

    controller: ControllerConfig
    motion: MotionConfig


def whole_body_walker() -> Method:
    """The default method: the walker's legs under the whole-body law (module docstring)."""
    motion = MotionConfig()
    return Method(
        controller=ControllerConfig(
            law="whole_body",
            whole_body=WholeBodyConfig(
                support_margin_m=0.06,
                # Session 15: near the double stance's edge the root row loosens from 5 to 2
                # (the hip strategy). Seeds 0-2 x 3 heights: punch 9 of 9 up (8 without), jump
                # 6 (7), walk, kick and stand 9 (9); the walk's 30 mm jitter 5 of 6 noise
                # seeds (4); push-wave recovers (it fell). A root weight of 2 throughout fell
                # the walk under 20 mm jitter and 2 s out of view (docs/walk-investigation.md).
                hip_strategy_root_weight_kg_m2=2.0,
                # Session 17: in single stance a quarter of the COM row's sideways pull. Whole,
                # it held the COM over the stance sole, the next step's width limit clipped, and
                # the character side-stepped away from the operator's path (the normal BVH walk
                # at 52 deg to its path); at 0 the steps widened to the 0.4 m limit and the
                # not-confident walk stood still in a wide double stance (7 of 13 steps)
                # (docs/walk-investigation.md, "Session 17").
                single_stance_lateral_com_kp_scale=0.25,
                # Session 19: once the operator has taken 3 steady steps the row along the
                # heading lets the COM run at the walker's gait velocity instead of holding it
                # over the stance sole (low-passed over 1 s between 0.15 and 0.3 m/s), and the
                # walker asks 0.3 of the operator's speed (`steady_walk_speed_scale` below):
                # clip:walk travels 0.22 of the operator's distance instead of 0.14, every grid
                # run (seeds 0-2 x 3 heights x walk, kick, punch, jump, stand) and dev file
                # still stands (docs/walk-investigation.md, "Session 19").
                walking_release_from_m_per_s=0.15,
                walking_release_full_m_per_s=0.3,
                walking_release_after_steps=3,
            ),
        ),
        motion=dataclasses.replace(
            motion,
            leg_targets="walker",
            # Section 5.1's weight shift swung the COM target 0.15 m in 0.1 s on each lift-off
            # the FSM read in a noisy wide stance; the walker has its own timing.
            stance=dataclasses.replace(motion.stance, max_weight_shift_s=0.0),
            walker_legs=WalkerLegsConfig(
                # scripts/walker_search.py's candidate 253 (session 11), but its stance knee.
                step_width_m=0.146689,
                speed_scale=0.114417,
                clearance_m=0.0793437,
                # Session 14: 0.4 rad (23 deg) of bend instead of the search's 0.047: the walk's
                # max sync delay 0.105-0.173 s instead of 0.135-0.195 s (3 heights x 9 seeds),
                # local MPJPE 21-26 mm instead of 28-37; seeds 0-2: punch 8, jump 7, kick 9 of 9
                # instead of 7, 6, 8 (but the seed-0 punch at 1.95 m falls); the walk up under
                # 30 mm jitter in 4 of 6 noise seeds instead of 3 (docs/walk-investigation.md).
                stance_knee_rad=-0.4,
                min_step_width_m=0.0782406,
                time_constant_scale=1.1565,
                heading_time_constant_s=3.80357,
                # Session 12: a frozen operator (an input dropout) does not hold it on one leg.
                max_single_stance_s=0.6,
                # Session 13: no lift-off with the capture point far off the stance foot. Not
                # hips_from_operator_heading: with it the walk fell under 20 mm jitter.
                max_lift_off_capture_offset_m=0.12,
                # Session 16: the operator's foot heights and kicks in the swing. Seeds 0-2 x 3
                # heights: kick 9 of 9 up with max sync 0.060-0.083 s (the walker's own path:
                # 9, 0.112-0.435 s, and no kick), jump 8 (6), punch, stand 9 (9); the walk 27
                # of 27 over seeds 0-8, max sync 0.090-0.165 s (0.105-0.173). Its cost: the
                # walk under 30 mm jitter up in 3 of 6 noise seeds (5), 20 mm jitter and 2 s
                # out of view 5 (6) (docs/walk-investigation.md, "Session 16").
                swing_path="operator",
                # Session 19: section 6.3's time synchronisation where this walker sets the
                # rhythm: once the operator has taken 3 steady steps the swing is timed by its
                # single and double stances, not the walker's 0.5 / 0.14 s (off with
                # --no-compensation).
                timing_from_operator=True,
                timing_from_operator_after_steps=3,
                # Session 19: 0.3 of the operator's speed, ramped in over 1 s, once the operator
                # has taken 3 steady steps (with the walking release above).
                steady_walk_speed_scale=0.3,
                steady_walk_after_steps=3,
            ),
        ),
    )


def papers_method() -> Method:
    """Sections 5.3 and 6 as the paper writes them: the configs' own defaults."""
    return Method(controller=ControllerConfig(), motion=MotionConfig())


METHODS = {WHOLE_BODY_WALKER: whole_body_walker, PAPER: papers_method}


def with_method(config: Config, method: Method) -> Config:
    """A run config (`teleop.TeleopConfig`) with ``method``'s controller and motion configs."""
    return dataclasses.replace(config, controller=method.controller, motion=method.motion)
