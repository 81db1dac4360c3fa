"""``styleteleop bench stand``: standing 30 s, ball impulses survived, RMS of each torque term.

The standing target is the character's own standing pose (every joint at identity / 0 rad),
the root orientation it was loaded with, and the COM held over the middle of the two feet at
its initial height; double stance throughout.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from styleteleop.benchmarks.overrides import NO_OVERRIDES, ConfigOverrides
from styleteleop.control.controller import TERM_NAMES, ControllerConfig
from styleteleop.control.loop import ControlLoop
from styleteleop.control.targets import ControlTargets
from styleteleop.control.whole_body_controller import controller_for
from styleteleop.motion.stance import StanceState
from styleteleop.sim.character import FOOT_LINKS, Character, CharacterState
from styleteleop.sim.clock import RateClock
from styleteleop.sim.fall import detect_fall
from styleteleop.sim.world import World, WorldConfig

DIRECTIONS_IN_WORLD = {
    # "from the front" = the ball comes from in front of the character (it faces +X).
    "front": np.array([-1.0, 0.0, 0.0]),
    "back": np.array([1.0, 0.0, 0.0]),
    "left": np.array([0.0, -1.0, 0.0]),
    "right": np.array([0.0, 1.0, 0.0]),
}
BALL_MASS_KG = 2.0
BALL_TARGET_LINK = "chest"


@dataclass(frozen=True)
class StandResult:
    """One standing run."""

    fell: bool
    fall_time_s: float | None
    duration_s: float
    term_rms_nm: dict[str, float]
    bound_events: int


def standing_targets(character: Character, state: CharacterState) -> ControlTargets:
    """The character's own standing pose, its COM over the middle of its feet."""
    model = character.model
    pose = {
        spec.name: np.array([0.0, 0.0, 0.0, 1.0]) if spec.dof_count == 3 else np.zeros(1)
        for spec in model.actuated_joints
    }
    feet = [
        state.link_com_positions_in_world_m[model.link_index(link)] for link in FOOT_LINKS.values()
    ]
    com = np.array([*(0.5 * (feet[0][:2] + feet[1][:2])), state.com_position_in_world_m[2]])
    return ControlTargets(
        joint_positions=pose,
        root_orientation_in_world_xyzw=np.array(state.root_orientation_in_world_xyzw),
        com_position_in_world_m=com,
        com_velocity_in_world_m_per_s=np.zeros(3),
        stance=StanceState.DOUBLE_STANCE,
    )


def run_standing(
    controller_config: ControllerConfig,
    duration_s: float,
    disturb: Callable[[World, Character], None] | None = None,
    disturb_at_s: float = 1.0,
    world_config: WorldConfig | None = None,
    clock: RateClock | None = None,
) -> StandResult:
    """Stand under the controller; optionally disturb once at ``disturb_at_s``; stop at a fall.

    The fall check runs on the state read at every control tick.
    """
    with World(world_config) as world:
        character = Character(world)
        loop = ControlLoop(
            world, character, controller_for(character.model, controller_config), clock
        )
        targets = standing_targets(character, character.read_state())
        squares = {name: 0.0 for name in TERM_NAMES}
        pid_steps, events = 0, 0
        steps = int(round(duration_s * loop.clock.physics_hz))
        disturb_step = int(round(disturb_at_s * loop.clock.physics_hz))
        for step in range(steps):
            if disturb is not None and step == disturb_step:
                disturb(world, character)
            previous_output = loop.last_output
            state = loop.step(targets)
            if state is not None:
                events += len(loop.last_slow.events)
                if detect_fall(state):
                    return StandResult(
                        True, state.time_s, duration_s, _rms(squares, pid_steps), events
                    )
            if loop.last_output is not previous_output:
                for name in TERM_NAMES:
                    squares[name] += float(
                        loop.last_output.terms[name] @ loop.last_output.terms[name]
                    )
                pid_steps += 1
                events += len(loop.last_output.events)
        fell = detect_fall(character.read_state())
        return StandResult(
            fell, world.time_s if fell else None, duration_s, _rms(squares, pid_steps), events
        )


def _rms(squares: dict[str, float], ticks: int) -> dict[str, float]:
    """RMS over PID steps of each term's torque-vector norm [N m]."""
    return {name: float(np.sqrt(total / max(ticks, 1))) for name, total in squares.items()}


def ball_thrower(direction: str, impulse_n_s: float) -> Callable[[World, Character], None]:
    """A disturbance: the soccer ball of BALL_MASS_KG at the chest with the given impulse."""

    def throw(world: World, character: Character) -> None:
        state = character.read_state()
        target = state.link_com_positions_in_world_m[character.model.link_index(BALL_TARGET_LINK)]
        world.throw_ball(
            target, DIRECTIONS_IN_WORLD[direction], impulse_n_s / BALL_MASS_KG, BALL_MASS_KG
        )

    return throw


def bisect_largest_survived(
    survives: Callable[[float], bool], low: float, high: float, iterations: int
) -> float:
    """The largest value in [low, high] for which ``survives`` holds, by bisection.

    Assumes survival is monotone (survives below a threshold, fails above): returns ``high``
    if it survives, else ``low`` after narrowing [low, high] ``iterations`` times.
    """
    if survives(high):
        return high
    return survival_bracket(survives, low, high, iterations)[0]


def survival_bracket(
    survives: Callable[[float], bool], low: float, high: float, iterations: int
) -> tuple[float, float]:
    """[low, high] narrowed ``iterations`` times by bisection around where ``survives``
    turns false, taking ``low`` as survived and ``high`` as not (neither is asked)."""
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        if survives(middle):
            low = middle
        else:
            high = middle
    return low, high


def max_survived_impulse_n_s(
    controller_config: ControllerConfig,
    direction: str,
    low_n_s: float = 0.0,
    high_n_s: float = 40.0,
    iterations: int = 8,
    observe_s: float = 3.0,
) -> float:
    """The largest ball impulse [N s] survived (standing ``observe_s`` after the hit at 1 s)."""

    def survives(impulse_n_s: float) -> bool:
        run = run_standing(controller_config, 1.0 + observe_s, ball_thrower(direction, impulse_n_s))
        return not run.fell

    return bisect_largest_survived(survives, low_n_s, high_n_s, iterations)


def bench_configs(full: ControllerConfig) -> dict[str, ControllerConfig]:
    """The bench's controllers: the full one, PID only, no CR-VC, and Table 3 as printed."""
    return {
        "full": full,
        "pid_only": dataclasses.replace(
            full, use_gravity=False, use_crvc=False, use_compensation=False, use_bounds=False
        ),
        "no_crvc": dataclasses.replace(full, use_crvc=False),
        "paper_table3": ControllerConfig.paper_table3(),
    }


def run_stand_bench(
    stand_duration_s: float = 30.0,
    controller_config: ControllerConfig | None = None,
    progress: Callable[[str], None] = print,
    impulse_iterations: int = 8,
    overrides: ConfigOverrides = NO_OVERRIDES,
) -> dict:
    """The bench: a JSON-ready dict, one section per controller of ``bench_configs``.

    The full controller is ``controller_config`` (default: the defaults) with ``overrides``
    (`bench stand --set controller.FIELD=VALUE`); pid_only and no_crvc are derived from it,
    paper_table3 stays Table 3 as printed. ``overrides`` lists the options. Every section has ``stands_30s`` (standing the whole ``stand_duration_s``), its
    ``fall_time_s``, the RMS of each torque term and the count of bound events; ``full`` and
    ``no_crvc`` also have ``max_impulse_ns`` per direction (ball from the front, back, left,
    right), found by bisection.
    """
    configs = bench_configs(overrides.controller(controller_config or ControllerConfig()))
    result: dict = {"overrides": list(overrides.options)}
    for name, config in configs.items():
        progress(f"stand {stand_duration_s:g} s: {name}")
        stand = run_standing(config, stand_duration_s)
        result[name] = {
            "stands_30s": not stand.fell,
            "fall_time_s": stand.fall_time_s,
            "torque_rms_nm": stand.term_rms_nm,
            "bound_events": stand.bound_events,
        }
    for name in ("full", "no_crvc"):
        result[name]["max_impulse_ns"] = {}
        for direction in DIRECTIONS_IN_WORLD:
            progress(f"impulse bisection: {name} {direction}")
            result[name]["max_impulse_ns"][direction] = max_survived_impulse_n_s(
                configs[name], direction, iterations=impulse_iterations
            )
    result["crvc_raises_impulse_everywhere"] = all(
        result["full"]["max_impulse_ns"][d] > result["no_crvc"]["max_impulse_ns"][d]
        for d in DIRECTIONS_IN_WORLD
    )
    return result


def format_stand_table(result: dict) -> str:
    """The bench as a plain-text table."""
    sections = {name: section for name, section in result.items() if isinstance(section, dict)}
    overrides = result.get("overrides")
    lines = [f"full controller: the defaults with {' '.join(overrides)}"] if overrides else []
    lines += [
        f"{'controller':<13} {'stands':<7} {'falls at':>9} "
        + " ".join(f"{d + ' [N s]':>12}" for d in DIRECTIONS_IN_WORLD)
    ]
    for name, section in sections.items():
        impulses = section.get("max_impulse_ns", {})
        cells = " ".join(
            f"{impulses[d]:>12.2f}" if d in impulses else f"{'-':>12}" for d in DIRECTIONS_IN_WORLD
        )
        fall = section["fall_time_s"]
        fall_cell = f"{fall:>7.2f} s" if fall is not None else f"{'-':>9}"
        lines.append(
            f"{name:<13} {'yes' if section['stands_30s'] else 'no':<7} {fall_cell} {cells}"
        )
    if "crvc_raises_impulse_everywhere" in result:
        verdict = "yes" if result["crvc_raises_impulse_everywhere"] else "no"
        lines.append(f"CR-VC raises the survivable impulse in every direction: {verdict}")
    lines.append("")
    lines.append(f"{'torque RMS [N m]':<18} " + " ".join(f"{t:>12}" for t in TERM_NAMES))
    for name, section in sections.items():
        rms = section["torque_rms_nm"]
        lines.append(f"{name:<18} " + " ".join(f"{rms[t]:>12.2f}" for t in TERM_NAMES))
    return "\n".join(lines)
