"""`push-step` and `push-wave` (paper §7.4.2, Figure 12): a ball hits the standing character
and the operator recovers it, by a step or by waving the arms.

The operator is the reactive virtual operator (`capture.reactive_operator`): it watches the
character, reacts after a human reaction time and moves its own body; its frames go through
the sensor model and the whole pipeline. Each scenario runs it twice with the same ball: the
reacting operator, and the same operator standing still (``strategy="none"``), which says
whether this hit needs a recovery at all.

Success (the paper's): no fall in the 5 s after the hit. The paper gives no impulse and names
the direction only for the wave (a ball from the front: the character "tends to fall back").
Both scenarios use that ball, at an impulse the standing-still operator's character does not
survive, so the two recoveries and standing still are compared under a hit that needs one:
each run finds it (`ball_that_fells_standing_still`, by bisection over standing-still runs
under the run's own method and overrides), since what a character survives standing depends
on its method (`bench robust`: 4.4 N s from the front under the paper's, 7.5 N s under the
default). The quick form uses a fixed `BALL_IMPULSE_N_S`.
"""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from styleteleop.benchmarks.stand import survival_bracket
from styleteleop.capture.reactive_operator import (
    Reaction,
    ReactiveOperator,
    ReactiveOperatorConfig,
)
from styleteleop.report.plots import (
    FEET_ON_GROUND,
    FOOTSTEP_MIN_DOWN_S,
    STATE_COLOURS,
    character_link_names,
    footsteps_in_world_m,
    state_intervals,
)
from styleteleop.report.run_data import RunData, read_run_folder
from styleteleop.report.run_report import figure_png
from styleteleop.run_folder import write_json_atomic
from styleteleop.scenarios.base import Check, Progress, ScenarioResult, run_config, run_one
from styleteleop.sim.character import FOOT_LINKS
from styleteleop.sim.pushes import BallHit
from styleteleop.teleop import TeleopConfig, TeleopRun

OBSERVE_AFTER_HIT_S = 5.0  # the paper's success window
# The quick form checks the pipeline and the report, not the outcome: with the session-3
# defaults the standing-still run falls 3 s after the hit (5.99 s), after its 2 s.
QUICK_OBSERVE_AFTER_HIT_S = 2.0
HIT_TIME_S = 3.0  # after the 1 s engage blend and the operator's watch start (2 s)
# How soon after the hit the operator must be moving: its reaction time plus what seeing
# takes. It sees the jolt in the control tick the ball's impulse reaches the COM; the ball
# touches the chest about 0.035 s before HIT_TIME_S (the time it would reach its aim point,
# the chest's COM), so "seen at" reads about -0.03 s.
SEEING_ALLOWANCE_S = 0.15
WAVE_SHOULDER_MIN_DEG = 90.0  # the character's arm swung at least this far from hanging
# The quick form's ball. Measured, hit at 3 s from the front (seed 0, session-3 defaults):
# standing still falls at 5.99 s; in the tick of the hit the COM velocity jumps by ~0.1 m/s
# (13-15 m/s^2, over the reactive operator's 11 m/s^2 jolt threshold); its speed peaks at
# 0.17 m/s then, under what the operator sees as a fall by speed alone (0.25 m/s).
BALL_IMPULSE_N_S = 5.0
# The full form's search for the ball the standing-still character does not survive: the
# range and the halvings of `bench robust`'s pushes (0.625 N s apart at the end).
BALL_SEARCH_RANGE_N_S = (0.0, 40.0)
BALL_SEARCH_HALVINGS = 6


@dataclass(frozen=True)
class PushScenario:
    """One push scenario: the operator's strategy and where the ball comes from."""

    name: str
    strategy: str
    comes_from: str
    paper: str


SCENARIOS = {
    "push-step": PushScenario(
        "push-step", "step", "front", "recovers by a left step, then a right one (Fig. 12a,b)"
    ),
    "push-wave": PushScenario(
        "push-wave", "wave", "front", "recovers by waving the hands (Fig. 12c,d)"
    ),
}


def _standing_still_config(
    operator_config: ReactiveOperatorConfig,
) -> ReactiveOperatorConfig:
    return dataclasses.replace(operator_config, strategy="none")


def _push_run_config(source: ReactiveOperator, ball: BallHit, observe_s: float) -> TeleopConfig:
    return TeleopConfig(
        source=f"reactive:{source.config.strategy}",
        duration_s=ball.hit_time_s + observe_s,
        balls=(ball,),
    )


def ball_that_fells_standing_still(
    scenario: PushScenario,
    operator_config: ReactiveOperatorConfig,
    hit_s: float,
    observe_s: float,
    scratch: Path,
) -> tuple[BallHit, tuple[float, float]]:
    """The ball from ``scenario.comes_from`` the standing-still operator's character does not
    survive (a fall within ``observe_s`` of the hit), its impulse the top of the bisection's
    last bracket in `BALL_SEARCH_RANGE_N_S` (`benchmarks.stand.survival_bracket`), and that
    bracket [N s]: the largest impulse found survived, the smallest found to fell (the range's
    top twice when even that is survived: the scenario's check then says the hit needed no
    recovery). Each probe is a run under the scenario's method and overrides
    (`scenarios.base.run_config`)."""

    def ball(impulse_n_s: float) -> BallHit:
        return BallHit.from_named(hit_s, scenario.comes_from, impulse_n_s)

    def survives(impulse_n_s: float) -> bool:
        source = ReactiveOperator(_standing_still_config(operator_config))
        config = run_config(_push_run_config(source, ball(impulse_n_s), observe_s))
        return not TeleopRun(config, scratch / f"{impulse_n_s:.4f}", source).run()["fell"]

    low, high = BALL_SEARCH_RANGE_N_S
    bracket = (
        (high, high)
        if survives(high)
        else survival_bracket(survives, low, high, BALL_SEARCH_HALVINGS)
    )
    return ball(bracket[1]), bracket


def run_push_scenario(
    scenario: PushScenario,
    out_dir: Path,
    quick: bool = False,
    progress: Progress | None = None,
    operator: ReactiveOperatorConfig | None = None,
) -> ScenarioResult:
    """Run the reacting and the standing-still operator under the same ball; check them."""
    hit_s = HIT_TIME_S
    observe_s = QUICK_OBSERVE_AFTER_HIT_S if quick else OBSERVE_AFTER_HIT_S
    operator_config = dataclasses.replace(
        operator or ReactiveOperatorConfig(), strategy=scenario.strategy
    )
    if quick:
        ball, search = BallHit.from_named(hit_s, scenario.comes_from, BALL_IMPULSE_N_S), None
    else:
        if progress is not None:
            progress(f"{scenario.name}: finding the ball that fells standing still")
        with tempfile.TemporaryDirectory(prefix="styleteleop-ball-") as scratch:
            ball, bracket = ball_that_fells_standing_still(
                scenario, operator_config, hit_s, observe_s, Path(scratch)
            )
        search = {
            "range_n_s": list(BALL_SEARCH_RANGE_N_S),
            "halvings": BALL_SEARCH_HALVINGS,
            "largest_survived_n_s": bracket[0],
            "smallest_felling_n_s": bracket[1],
        }
    result = ScenarioResult(
        scenario.name,
        parameters={
            "ball": dataclasses.asdict(ball),
            "ball_search": search,
            "observe_after_hit_s": observe_s,
            "operator": dataclasses.asdict(operator_config),
        },
    )
    operators = {
        scenario.strategy: ReactiveOperator(operator_config),
        "standing_still": ReactiveOperator(_standing_still_config(operator_config)),
    }
    for run_name, source in operators.items():
        config = _push_run_config(source, ball, observe_s)
        run_one(result, out_dir, run_name, config, source, video=not quick, progress=progress)
        write_json_atomic(
            out_dir / run_name / "reactive_operator.json",
            {
                "reactions": [reaction.to_dict() for reaction in source.reactions],
                "timeline": source.timeline,
            },
        )
    reacting = operators[scenario.strategy]
    run = read_run_folder(out_dir / scenario.strategy)
    figure = draw_push_recovery(run, reacting, ball)
    result.figures.append((f"Figure 12 style: {scenario.name}", figure_png(figure)))
    plt.close(figure)
    result.checks.extend(
        push_checks(scenario, result.runs, reacting, run, ball, observe_s, operator_config)
    )
    reacted, still = result.runs[scenario.strategy], result.runs["standing_still"]
    if reacted["fell"] and still["fell"]:
        result.notes.append(
            f"both fall: the {scenario.strategy} reaction moves the fall by "
            f"{reacted['fall_time_s'] - still['fall_time_s']:+.2f} s against standing still"
        )
    if quick:
        result.notes.append(
            f"quick form: {observe_s:g} s observed after the hit (the paper's window is "
            f"{OBSERVE_AFTER_HIT_S:g} s), a fixed {BALL_IMPULSE_N_S:g} N s ball"
        )
    else:
        result.notes.append(
            f"the ball: {ball.impulse_n_s:g} N s from the {scenario.comes_from}, the smallest "
            f"found to fell the standing-still character (it survived "
            f"{search['largest_survived_n_s']:g} N s)"
        )
    return result


def push_checks(
    scenario: PushScenario,
    runs: dict[str, dict[str, Any]],
    reacting: ReactiveOperator,
    run: RunData,
    ball: BallHit,
    observe_s: float,
    operator: ReactiveOperatorConfig,
) -> list[Check]:
    """The scenario's checks: recovered, reacted in time, performed the pattern, and whether
    the hit needed a recovery at all (the standing-still run)."""
    reacted, still = runs[scenario.strategy], runs["standing_still"]

    def outcome(metrics: dict[str, Any]) -> str:
        return "no fall" if not metrics["fell"] else f"falls at {metrics['fall_time_s']:.2f} s"

    first = reacting.reactions[0] if reacting.reactions else None
    latest_start_s = ball.hit_time_s + operator.reaction_time_s + SEEING_ALLOWANCE_S
    in_time = first is not None and first.starts_at_s <= latest_start_s
    checks = [
        Check(
            f"{scenario.strategy}: no fall after the hit",
            f"no fall in the {observe_s:g} s after the hit ({ball.impulse_n_s:g} N s from the "
            f"{scenario.comes_from})",
            outcome(reacted),
            not reacted["fell"],
            scenario.paper,
        ),
        Check(
            "the operator sees the fall and starts moving in time",
            f"moving by {latest_start_s - ball.hit_time_s:.2f} s after the hit "
            f"(reaction time {operator.reaction_time_s:g} s)",
            "never reacted"
            if first is None
            else f"moving {first.starts_at_s - ball.hit_time_s:.3f} s after the hit "
            f"(seen at {first.seen_at_s - ball.hit_time_s:+.3f} s)",
            in_time,
            "the operator reacts in real time",
        ),
        pattern_check(scenario, run, first),
        Check(
            "standing still, the same ball is a fall (the hit needs a recovery)",
            "the standing-still operator's character falls",
            outcome(still),
            bool(still["fell"]),
            "the character tends to fall",
        ),
    ]
    return checks


def pattern_check(scenario: PushScenario, run: RunData, first: Reaction | None) -> Check:
    """Did the character do what the operator did: lift the stepping foot / swing its arms."""
    start_s = first.starts_at_s if first is not None else np.inf
    if scenario.strategy == "step":
        leg = first.leg if first is not None else "left"
        times_s, contacts = run.labels("contact")
        after = [c for t, c in zip(times_s, contacts, strict=True) if t >= start_s]
        lifted = any(leg not in FEET_ON_GROUND[c] for c in after)
        relanded = lifted and leg in FEET_ON_GROUND[after[-1]]
        return Check(
            f"the character steps: its {leg} foot lifts and lands again",
            f"{leg} foot off the ground after the reaction starts, down at the end",
            "steps" if relanded else ("lifts, does not land" if lifted else "never lifts"),
            relanded,
            "the stance state follows the operator (LS/RS)",
        )
    swing_deg = max_shoulder_swing_deg(run, start_s)
    return Check(
        "the character's arms windmill",
        f"shoulder swings >= {WAVE_SHOULDER_MIN_DEG:g} deg from hanging",
        f"{swing_deg:.0f} deg",
        swing_deg >= WAVE_SHOULDER_MIN_DEG,
        "the character follows the waving hands",
    )


def max_shoulder_swing_deg(run: RunData, from_s: float) -> float:
    """Largest rotation [deg] of either shoulder joint from its rest (identity) after ``from_s``."""
    largest = 0.0
    for side in ("left", "right"):
        series = run.series("joint_positions", f"{side}_shoulder", shape=(4,))
        if series is None:
            continue
        quaternions = series.values[series.times_s >= from_s]
        if len(quaternions):
            angles = 2.0 * np.degrees(np.arccos(np.clip(np.abs(quaternions[:, 3]), 0.0, 1.0)))
            largest = max(largest, float(angles.max()))
    return largest


def draw_push_recovery(run: RunData, operator: ReactiveOperator, ball: BallHit) -> Figure:
    """Figure 12 style: (a) the character's COM from above with its footsteps and hands;
    (b) COM and operator pelvis displacement, with the hit, the reaction and any fall;
    (c) the character's contacts and the operator's ankle (step) or hand (wave) heights."""
    names = character_link_names()
    links = run.series("link_positions_m", shape=(len(names), 3))
    com = run.series("com_position_m", shape=(3,))
    times_s, contacts = run.labels("contact")
    figure, (top, shift, timeline) = plt.subplots(
        1, 3, figsize=(14.0, 4.2), layout="constrained", width_ratios=(1.0, 1.3, 1.3)
    )
    window = com.times_s >= ball.hit_time_s - 0.5
    top.plot(com.values[window, 0], com.values[window, 1], color="tab:blue", label="COM")
    ankles = {side: links.values[:, names.index(link)] for side, link in FOOT_LINKS.items()}
    min_down_ticks = int(round(FOOTSTEP_MIN_DOWN_S * 133.0))
    for side, steps in footsteps_in_world_m(contacts, ankles, min_down_ticks).items():
        top.scatter(steps[:, 0], steps[:, 1], marker="s", s=60, alpha=0.6, label=f"{side} foot")
    if operator.config.strategy == "wave":
        for side in ("left", "right"):
            hand = links.values[window, names.index(f"{side}_wrist")]
            top.plot(hand[:, 0], hand[:, 1], linewidth=0.8, label=f"{side} hand")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title("(a) from above")
    top.legend(fontsize=7)

    start_m = com.values[np.argmin(np.abs(com.times_s - ball.hit_time_s))]
    displacement_m = np.linalg.norm(com.values[:, :2] - start_m[:2], axis=1)
    shift.plot(com.times_s, displacement_m, label="character COM")
    timeline_s = np.array([entry["time_s"] for entry in operator.timeline])
    pelvis_m = np.array([entry["pelvis_m"] for entry in operator.timeline])
    shift.plot(
        timeline_s,
        np.linalg.norm(pelvis_m[:, :2] - pelvis_m[0, :2], axis=1),
        label="operator pelvis",
        linestyle="--",
    )
    shift.set_xlabel("time [s]")
    shift.set_ylabel("horizontal displacement [m]")
    shift.set_title("(b) COM and operator")

    key = "ankle" if operator.config.strategy == "step" else "hand"
    for side in ("left", "right"):
        heights_m = [entry[f"{side}_{key}_m"][2] for entry in operator.timeline]
        timeline.plot(timeline_s, heights_m, label=f"operator {side} {key}")
    top_m = timeline.get_ylim()[1]
    for state, spans in state_intervals(times_s, contacts, 1.0 / 133.0).items():
        timeline.broken_barh(
            spans, (top_m, 0.05 * top_m + 0.02), color=STATE_COLOURS[state], label=state
        )
    timeline.set_xlabel("time [s]")
    timeline.set_ylabel(f"operator {key} height [m]")
    timeline.set_title("(c) character contact (top bar) and operator")
    for axis in (shift, timeline):
        axis.axvline(ball.hit_time_s, color="k", linestyle=":", label="hit")
        for k, reaction in enumerate(operator.reactions):
            axis.axvline(
                reaction.starts_at_s,
                color="tab:green",
                linestyle="-.",
                label="operator moves" if k == 0 else None,
            )
        if run.fall_time_s is not None:
            axis.axvline(run.fall_time_s, color="tab:red", label="fall")
        axis.set_xlim(ball.hit_time_s - 0.5, com.times_s[-1])
    shift.legend(fontsize=7)
    timeline.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    return figure


def run_push(
    name: str,
    out_dir: Path,
    quick: bool = False,
    progress: Progress | None = None,
    seed: int = 0,
) -> ScenarioResult:
    """The push scenario ``name`` (push-step, push-wave) with the reactive operator's sensor
    noise seeded ``seed``."""
    return run_push_scenario(
        SCENARIOS[name], out_dir, quick, progress, ReactiveOperatorConfig(seed=seed)
    )
