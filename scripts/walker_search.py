"""A seeded search for the walker legs' settings, on the teleoperation loop itself.

Run: ``PYTHONPATH=src python scripts/walker_search.py --search 60 --jobs 2`` (about 5 minutes
on two cores; ``--first K`` starts at candidate K, ``--set SECTION.FIELD=VALUE`` adds an
override to every candidate), or ``--candidate N [--set ...]`` to print candidate N's
``--set`` options for ``styleteleop run`` / ``bench walk-grid``.

Each candidate is the loop with ``motion.leg_targets=walker`` (the reference walker's legs and
timing, `motion.walker_legs`), SIMBICON's torso rule on the stance hips and eq 16's root PD at
the PID's rate (`WALKER_LAW`), and its gains and gait settings drawn uniformly from `RANGES`
(candidate k with its own seed k, so a candidate number names one set on every machine).
Each is run as ``styleteleop run SOURCE --duration D --operator-height H --seed 0`` for the
three operator heights (`bench walk-grid`'s cells) and ranked by its mean fall time (a run
that stood counts as D). The ranges are the reference walker's (`scripts/reference_walk.py`,
``--controller dcm``), whose search found walkers there (docs/walk-investigation.md, session 11).
"""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

import numpy as np

from styleteleop.benchmarks.overrides import PRESETS
from styleteleop.benchmarks.walk_grid import Variant, parse_variants, run_walk_grid
from styleteleop.errors import InputError
from styleteleop.presets import PAPER

# The law every candidate shares: section 6's controller (the paper's method, `presets`) with
# the walker's legs and timing, the torso rule, the root PD at the PID's rate, and none of
# section 6's model terms (the reference walker has none).
WALKER_LAW = (
    *PRESETS[PAPER],
    "motion.leg_targets=walker",
    "controller.stance_hip_law=torso_rule",
    "controller.root_torque_at_pid_rate=true",
    "controller.use_gravity=false",
    "controller.use_compensation=false",
    "controller.com_kp_n_per_m=0",
    "controller.com_kd_n_s_per_m=0",
    "controller.use_bounds=false",
    "controller.double_stance_full_pid_share=0",
)
# (low, high) per drawn setting, in draw order; "pid.KIND.kp"/"kd" are a joint kind's gains
# (Ki 0), the root's gains are shared by its yaw.
RANGES: dict[str, tuple[float, float]] = {
    "root_kp": (500.0, 3000.0),  # N m/rad
    "root_kd": (50.0, 300.0),  # N m s/rad
    "hip_kp": (200.0, 1000.0),
    "hip_kd": (5.0, 40.0),
    "knee_kp": (300.0, 1000.0),
    "knee_kd": (10.0, 40.0),
    "ankle_kp": (30.0, 300.0),
    "step_width_m": (0.1, 0.25),
    "speed_scale": (0.0, 0.6),
    "clearance_m": (0.03, 0.1),
    "stance_knee_rad": (-0.3, 0.0),
    "min_step_width_m": (0.05, 0.15),
    "time_constant_scale": (0.8, 1.3),
    "heading_time_constant_s": (0.5, 5.0),
}
ANKLE_KD = 0.3  # N m s/rad; the damping cap holds it near the foot's limit (I ~ 0.0009 kg m^2)
WALKER_LEGS_FIELDS = (
    "step_width_m",
    "speed_scale",
    "clearance_m",
    "stance_knee_rad",
    "min_step_width_m",
    "time_constant_scale",
    "heading_time_constant_s",
)


def candidate(number: int) -> dict[str, float]:
    """The search's parameter set ``number``: each value uniform in its range."""
    rng = np.random.default_rng(number)
    return {name: float(rng.uniform(low, high)) for name, (low, high) in RANGES.items()}


def candidate_overrides(values: dict[str, float]) -> list[str]:
    """The ``--set`` options of a parameter set, `WALKER_LAW` first."""
    sets = [
        *WALKER_LAW,
        f"controller.root_kp_nm_per_rad={values['root_kp']:.6g}",
        f"controller.root_kd_nm_s_per_rad={values['root_kd']:.6g}",
        f"controller.root_yaw_kp_nm_per_rad={values['root_kp']:.6g}",
        f"controller.root_yaw_kd_nm_s_per_rad={values['root_kd']:.6g}",
        f"controller.pid.hip={values['hip_kp']:.6g}:0:{values['hip_kd']:.6g}",
        f"controller.pid.knee={values['knee_kp']:.6g}:0:{values['knee_kd']:.6g}",
        f"controller.pid.ankle={values['ankle_kp']:.6g}:0:{ANKLE_KD}",
    ]
    sets += [f"motion.walker_legs.{name}={values[name]:.6g}" for name in WALKER_LEGS_FIELDS]
    return sets


def _fail(message: str) -> NoReturn:
    print(f"walker_search: {message}", file=sys.stderr)
    sys.exit(2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidate", type=int, help="print candidate N's --set options")
    parser.add_argument("--search", type=int, metavar="N", help="run candidates 0..N-1")
    parser.add_argument("--first", type=int, default=0, help="the first candidate (default 0)")
    parser.add_argument("--source", default="clip:walk", help="default clip:walk")
    parser.add_argument("--duration", type=float, default=10.0, help="seconds (default 10)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.FIELD=VALUE",
        help="an override added to every candidate, after its own (repeatable)",
    )
    args = parser.parse_args()
    if (args.candidate is None) == (args.search is None):
        _fail("give one of --candidate N or --search N")
    if args.candidate is not None:
        if args.candidate < 0:
            _fail(f"--candidate {args.candidate}: must be >= 0")
        options = [*candidate_overrides(candidate(args.candidate)), *args.set]
        print(" ".join(f"--set {option}" for option in options))
        return
    for name, value, ok, rule in (
        ("--search", args.search, args.search >= 1, ">= 1"),
        ("--first", args.first, args.first >= 0, ">= 0"),
        ("--jobs", args.jobs, args.jobs >= 1, ">= 1"),
        ("--duration", args.duration, args.duration > 0, "> 0 s"),
    ):
        if not ok:
            _fail(f"{name} {value:g}: must be {rule}")
    numbers = range(args.first, args.first + args.search)
    try:
        variants: list[Variant] = parse_variants(
            [],
            [
                f"c{number}:" + ",".join([*candidate_overrides(candidate(number)), *args.set])
                for number in numbers
            ],
        )
        result = run_walk_grid(variants, args.source, args.duration, seeds=(0,), jobs=args.jobs)
    except InputError as error:
        _fail(str(error))
    ranked = sorted(
        result["variants"].items(),
        key=lambda item: item[1]["summary"]["mean_fall_time_s"],
        reverse=True,
    )
    runs = len(result["heights_m"])
    with_sets = f" with {' '.join(args.set)}" if args.set else ""
    print(
        f"{args.source}, {args.duration:g} s, {args.search} candidates from {args.first}"
        f"{with_sets}, heights {'/'.join(f'{h:.2f}' for h in result['heights_m'])} m, seed 0:"
    )
    for name, variant in ranked[:10]:
        summary = variant["summary"]
        falls = " ".join(
            "-" if run["fall_time_s"] is None else f"{run['fall_time_s']:.2f}"
            for run in variant["runs"]
        )
        print(
            f"  candidate {name[1:]}: mean {summary['mean_fall_time_s']:.2f} s, stood "
            f"{summary['stood']}/{runs} ({falls})"
        )


if __name__ == "__main__":
    main()
