"""CMA-ES over the paper's method's balance gains: how long can its structure walk if tuned?

Run: ``make tune-walk`` or ``PYTHONPATH=src python scripts/tune_walk.py [--generations 30]
[--popsize 12] [--jobs 2] [--out runs/tune_walk] [--set SECTION.FIELD=VALUE ...]``
(needs the ``tune`` extra, `cma`; 1-2 min per generation of 10-12 on 2 cores).

§7.2 tunes the paper's gains by a procedure (ramp responses, the COM difference while
standing); this is the same idea for walking, done offline and written down as a script, not
a part of the method: the run itself stays a fixed controller. Each candidate is a set of
``--set`` overrides (`benchmarks.overrides`, the same options `styleteleop run` takes) drawn
from `PARAMETERS` on top of ``--preset paper``, each searched between its bounds (gains on a
log scale) from the paper's method's values. A candidate's score is the fraction of the
simulated time it stayed up times how much of the operator's motion it followed (steps and
COM travel, `following`) over the training runs (`TRAINING_RUNS`), weighted by group:
walking, then the one-leg and standing operators (so a walk bought by falling while standing
scores low, and standing still while the operator walks scores nothing). The training runs use
noise seeds (10, 11) that no bench uses, so `styleteleop bench walk-grid` and `bench falls`
(seeds 0-2 and 0) measure the result on other noise (the clips and heights are the same;
the one-leg and standing runs are shorter than the benches' 20 s).

Writes OUT/tune_walk.json after every generation (each candidate's overrides and score, the
best so far) and prints the best candidate's ``--set`` options at the end.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from styleteleop.benchmarks.overrides import PRESETS, parse_overrides
from styleteleop.benchmarks.walk_grid import GridCell, Variant, run_cell
from styleteleop.control.controller import ControllerConfig
from styleteleop.errors import InputError
from styleteleop.presets import PAPER, papers_method, with_method
from styleteleop.teleop import TeleopConfig

PID_PREFIX = "controller.pid."


@dataclass(frozen=True)
class Parameter:
    """One searched value: its ``--set`` option (``controller.pid.KIND.kp`` and ``.kd`` are
    joined into one ``controller.pid.KIND=KP:KD``), its bounds and scale. Its start is the
    default config's value (`default_value`)."""

    option: str
    low: float
    high: float
    log: bool = False

    @property
    def pid_gain(self) -> tuple[str, str] | None:
        """(KIND, "kp" or "kd") of a PID gain (``controller.pid.KIND.GAIN``), else None."""
        if not self.option.startswith(PID_PREFIX):
            return None
        kind, gain = self.option.removeprefix(PID_PREFIX).split(".")
        return kind, gain

    @property
    def set_key(self) -> str:
        """The ``--set`` key that sets it: the option, or ``controller.pid.KIND`` for a gain."""
        pid = self.pid_gain
        return self.option if pid is None else PID_PREFIX + pid[0]

    def to_unit(self, value: float) -> float:
        """``value`` on the search's [0, 1] scale (0 at ``low``, 1 at ``high``)."""
        if self.log:
            return math.log(value / self.low) / math.log(self.high / self.low)
        return (value - self.low) / (self.high - self.low)

    def from_unit(self, unit: float) -> float:
        """The value at ``unit`` of the search's scale, clipped to [low, high]."""
        unit = min(max(unit, 0.0), 1.0)
        if self.log:
            return self.low * (self.high / self.low) ** unit
        return self.low + unit * (self.high - self.low)


def default_value(parameter: Parameter) -> float:
    """The paper's method's value of a searched parameter (`presets.papers_method`; a PID
    gain read from ``ControllerConfig().pid_gains``)."""
    pid = parameter.pid_gain
    if pid is not None:
        gains = ControllerConfig().pid_gains[pid[0]]
        return {"kp": gains.kp_nm_per_rad, "kd": gains.kd_nm_s_per_rad}[pid[1]]
    section, _, name = parameter.option.rpartition(".")
    config: object = with_method(TeleopConfig(source="clip:walk"), papers_method())
    for part in section.split("."):
        config = getattr(config, part)
    return float(getattr(config, name))


def _pid(kind: str, low: tuple[float, float], high: tuple[float, float]) -> list[Parameter]:
    """A PID kind's Kp and Kd as two log-scaled parameters ((Kp, Kd) bounds)."""
    return [
        Parameter(f"{PID_PREFIX}{kind}.kp", low[0], high[0], log=True),
        Parameter(f"{PID_PREFIX}{kind}.kd", low[1], high[1], log=True),
    ]


PARAMETERS: tuple[Parameter, ...] = (
    Parameter("controller.com_kp_n_per_m", 50.0, 5000.0, log=True),
    Parameter("controller.com_kd_n_s_per_m", 10.0, 1000.0, log=True),
    Parameter("controller.root_kp_nm_per_rad", 200.0, 10000.0, log=True),
    Parameter("controller.root_kd_nm_s_per_rad", 2.0, 400.0, log=True),
    Parameter("controller.root_yaw_kp_nm_per_rad", 20.0, 3000.0, log=True),
    Parameter("controller.root_yaw_kd_nm_s_per_rad", 1.0, 200.0, log=True),
    *_pid("hip", (100.0, 5.0), (2000.0, 80.0)),
    *_pid("knee", (100.0, 5.0), (2000.0, 80.0)),
    *_pid("ankle", (10.0, 0.5), (400.0, 10.0)),
    Parameter("controller.double_stance_full_pid_share", 0.05, 1.0),
    Parameter("motion.balance.stance_hip_weight_w0", 0.0, 1.0),
    Parameter("motion.balance.swing_position_gain_cd", -0.5, 1.5),
    Parameter("motion.balance.swing_velocity_gain_cv", -0.5, 1.0),
    Parameter("motion.balance.single_stance_com_margin_m", 0.0, 0.044),
    Parameter("motion.weight_shift_ramp_s", 0.05, 0.6),
    Parameter("motion.stance.weight_shift_tolerance_m", 0.005, 0.08),
    Parameter("motion.stance.max_weight_shift_s", 0.1, 0.8),
    Parameter("motion.max_leg_extension", 0.9, 1.0),
)

# (group, source, duration [s], operator height [m], noise seed); the groups' weights below.
TRAINING_RUNS: tuple[tuple[str, str, float, float, int], ...] = (
    *(
        ("walk", "clip:walk", 6.0, height, seed)
        for height in (1.55, 1.75, 1.95)
        for seed in (10, 11)
    ),
    ("walk", "clip:kick", 6.0, 1.75, 10),
    ("stand", "clip:one-leg", 8.0, 1.75, 10),
    ("stand", "clip:one-leg", 8.0, 1.55, 11),
    ("stand", "clip:stand", 8.0, 1.95, 10),
)
GROUP_WEIGHTS = {"walk": 0.65, "stand": 0.35}
# What the log keeps of each training run (the score's inputs).
LOGGED_KEYS = ("fall_time_s", "character_steps", "operator_steps", "com_travel_ratio", "error")


def candidate_options(parameters: tuple[Parameter, ...], values: list[float]) -> list[str]:
    """The ``--set`` options of one candidate (PID gains as KIND=KP:KD)."""
    options, pid = [], {}
    for parameter, value in zip(parameters, values, strict=True):
        if parameter.pid_gain is None:
            options.append(f"{parameter.option}={value:.6g}")
        else:
            kind, gain = parameter.pid_gain
            pid.setdefault(kind, {})[gain] = value
    for kind, gains in pid.items():
        options.append(f"{PID_PREFIX}{kind}={gains['kp']:.6g}:{gains['kd']:.6g}")
    return options


def following(row: dict) -> float:
    """How much of the operator's motion a run followed up to its end (the fall or the
    duration), in [0, 1]: the character's steps over the operator's (capped at 1) times its
    COM travel over theirs (capped at 1). A character that stands still while the operator
    walks stays up and follows nothing (the first search found exactly that: 0 steps of 70).
    A factor the operator gives nothing to compare with by then (no step; under 0.1 m of
    travel, `metrics.locomotion.com_travel_ratio` NaN) is 1: the standing and one-leg
    operators, the kick in place. A walk that falls before its operator went 0.1 m (about
    0.1 s in) scores under 0.02 of a full run whatever this says."""
    steps = 1.0
    if row["operator_steps"]:
        steps = min(1.0, row["character_steps"] / row["operator_steps"])
    travel = row["com_travel_ratio"]
    if travel is None or math.isnan(travel):
        return steps
    return steps * min(1.0, max(0.0, travel))


def score(rows: list[dict], runs: tuple) -> float:
    """The weighted mean over the training runs of the fraction of the simulated time stood
    times `following`, in [0, 1] (higher is better)."""
    by_group: dict[str, list[float]] = {}
    for row, (group, _, duration_s, _, _) in zip(rows, runs, strict=True):
        up_s = duration_s if row["fall_time_s"] is None else row["fall_time_s"]
        by_group.setdefault(group, []).append(min(up_s, duration_s) / duration_s * following(row))
    return sum(GROUP_WEIGHTS[group] * float(np.mean(values)) for group, values in by_group.items())


def run_or_failure(cell: GridCell) -> dict:
    """`run_cell`, or, when the run raises, a row that scores 0 and names the error (one
    candidate's bad values must not end a search of hours; the log and the output say it)."""
    try:
        return run_cell(cell)
    except Exception as error:  # any failure of one run is that run's score
        return {
            "fall_time_s": 0.0,
            "character_steps": 0,
            "operator_steps": 0,
            "com_travel_ratio": math.nan,
            "error": f"{type(error).__name__}: {error}",
        }


def searched_key(option: str) -> str:
    """The part of a ``--set`` option a candidate sets: ``SECTION.FIELD`` (the PID's
    ``controller.pid.KIND``)."""
    return option.partition("=")[0].strip()


SEARCHED_KEYS = frozenset(parameter.set_key for parameter in PARAMETERS)


def argument_error(args: argparse.Namespace) -> str | None:
    """What is wrong with the command line (one line), or None."""
    if args.generations < 0:
        return f"--generations must be >= 0, got {args.generations}"
    if args.popsize < 2:
        return f"--popsize must be >= 2, got {args.popsize}"
    if args.jobs < 1:
        return f"--jobs must be >= 1, got {args.jobs}"
    if not (math.isfinite(args.sigma) and args.sigma > 0):
        return f"--sigma must be a positive number, got {args.sigma}"
    if args.seed < 1:  # cma takes 0 as "seed from the clock": not reproducible
        return f"--seed must be >= 1, got {args.seed}"
    for option in args.set:
        if searched_key(option) in SEARCHED_KEYS:
            return f"--set {option}: {searched_key(option)} is searched; it cannot be fixed too"
    try:
        parse_overrides(args.set)
        parse_overrides(
            [
                *args.set,
                *candidate_options(PARAMETERS, [default_value(p) for p in PARAMETERS]),
            ]
        )
    except InputError as error:
        return str(error)
    return None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=30)
    parser.add_argument("--popsize", type=int, default=12)
    parser.add_argument("--sigma", type=float, default=0.15, help="initial step, unit bounds")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--seed", type=int, default=1, help="the CMA-ES sampler's seed")
    parser.add_argument("--out", type=Path, default=Path("runs/tune_walk"))
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.FIELD=VALUE",
        help="fixed overrides under every candidate (not searched)",
    )
    args = parser.parse_args()
    error = argument_error(args)
    if error is not None:
        print(f"tune_walk: error: {error}", file=sys.stderr)
        sys.exit(2)
    try:
        import cma
    except ImportError:
        print(
            "tune_walk: error: needs the 'tune' extra (pip install -e '.[tune]')", file=sys.stderr
        )
        sys.exit(2)
    args.out.mkdir(parents=True, exist_ok=True)
    start = [p.to_unit(default_value(p)) for p in PARAMETERS]
    strategy = cma.CMAEvolutionStrategy(
        start,
        args.sigma,
        {"bounds": [0.0, 1.0], "popsize": args.popsize, "seed": args.seed, "verbose": -9},
    )
    log: dict = {
        "fixed": args.set,
        "runs": [list(run) for run in TRAINING_RUNS],
        "weights": GROUP_WEIGHTS,
        "generations": [],
        "best": None,
    }
    best = (-1.0, None)
    context = multiprocessing.get_context("spawn")
    with (
        tempfile.TemporaryDirectory(prefix="tune-walk-") as scratch,
        context.Pool(args.jobs) as pool,
    ):
        # Generation 0 scores the defaults alone, the baseline every candidate is read against.
        for generation in range(args.generations + 1):
            began = time.perf_counter()
            units = [start] if generation == 0 else strategy.ask()
            candidates = [
                [
                    *PRESETS[PAPER],
                    *args.set,
                    *candidate_options(
                        PARAMETERS, [p.from_unit(u) for p, u in zip(PARAMETERS, unit, strict=True)]
                    ),
                ]
                for unit in units
            ]
            cells = [
                GridCell(
                    Variant(f"g{generation}c{index}", parse_overrides(options)),
                    source,
                    duration_s,
                    height,
                    seed,
                    Path(scratch) / f"g{generation}c{index}_{run_index}",
                )
                for index, options in enumerate(candidates)
                for run_index, (_, source, duration_s, height, seed) in enumerate(TRAINING_RUNS)
            ]
            rows = pool.map(run_or_failure, cells)
            for cell, row in zip(cells, rows, strict=True):
                if "error" in row:
                    print(f"{cell.variant.name}: a run failed: {row['error']}", flush=True)
            per = len(TRAINING_RUNS)
            candidate_rows = [rows[i * per : (i + 1) * per] for i in range(len(candidates))]
            scores = [score(runs, TRAINING_RUNS) for runs in candidate_rows]
            if generation > 0:
                strategy.tell(units, [-s for s in scores])
            for candidate, value in zip(candidates, scores, strict=True):
                if value > best[0]:
                    best = (value, candidate)
            log["generations"].append(
                {
                    "generation": generation,
                    "wall_s": time.perf_counter() - began,
                    "candidates": [
                        {
                            "score": s,
                            "overrides": c,
                            # Per training run, in TRAINING_RUNS' order: what the score reads.
                            "runs": [
                                {key: row[key] for key in LOGGED_KEYS if key in row} for row in runs
                            ],
                        }
                        for s, c, runs in zip(scores, candidates, candidate_rows, strict=True)
                    ],
                }
            )
            log["best"] = {"score": best[0], "overrides": best[1]}
            (args.out / "tune_walk.json").write_text(json.dumps(log, indent=1))
            print(
                f"generation {generation}: best {max(scores):.3f} mean {np.mean(scores):.3f} "
                f"(so far {best[0]:.3f}) {time.perf_counter() - began:.0f} s",
                flush=True,
            )
    print("best:", " ".join(f"--set {option}" for option in best[1]))


if __name__ == "__main__":
    main()
