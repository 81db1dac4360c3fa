"""The `styleteleop` command.

Bad input (a file, a source spec, an option) prints one line naming the file, the place and
the problem, and exits with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from styleteleop import __version__
from styleteleop.capture.source import NOISE_LEVELS, SourceOptions, load_recording
from styleteleop.errors import InputError

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text}")
    return value


def _add_source_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("source options (each applies to the sources named)")
    group.add_argument(
        "--body-id", type=int, help="Kinect JSON: body to follow (default: most frames)"
    )
    group.add_argument(
        "--camera-height",
        type=_positive_float,
        metavar="M",
        help="Kinect JSON: camera height above the floor [m], instead of estimating it from the feet",
    )
    group.add_argument(
        "--camera-pitch",
        type=float,
        default=0.0,
        metavar="DEG",
        help="Kinect JSON, with --camera-height: camera pitch [deg] (default 0, level)",
    )
    group.add_argument(
        "--camera-roll",
        type=float,
        default=0.0,
        metavar="DEG",
        help="Kinect JSON, with --camera-height: camera roll [deg] (default 0)",
    )
    group.add_argument(
        "--scale",
        type=_positive_float,
        metavar="M_PER_UNIT",
        help="BVH: metres per file unit (default: detected from the skeleton's height)",
    )
    group.add_argument(
        "--up-axis", choices=("y", "z"), help="BVH: the file's up axis (default: detected)"
    )
    group.add_argument(
        "--operator-height",
        type=_positive_float,
        default=None,
        metavar="M",
        help="the operator's height [m]: a clip's virtual operator (presets 1.55, 1.75, 1.95; "
        "default 1.75); for a file it replaces the height estimated from the recording",
    )
    group.add_argument(
        "--rate",
        type=_positive_float,
        default=16.0,
        metavar="HZ",
        help="clip: the virtual camera's frame rate [Hz] (default 16, as in the paper; 30 also common)",
    )
    group.add_argument(
        "--noise",
        choices=NOISE_LEVELS,
        default="default",
        help="clip: sensor noise model (default: ~10 mm jitter, drops, low-confidence joints)",
    )
    group.add_argument(
        "--seed", type=int, default=0, help="clip: the sensor noise seed (default 0)"
    )


def _source_options(args: argparse.Namespace, duration_s: float | None) -> SourceOptions:
    return SourceOptions(
        body_id=args.body_id,
        camera_height_m=args.camera_height,
        camera_pitch_deg=args.camera_pitch,
        camera_roll_deg=args.camera_roll,
        scale_m_per_unit=args.scale,
        up_axis=args.up_axis,
        operator_height_m=args.operator_height or SourceOptions().operator_height_m,
        capture_rate_hz=args.rate,
        duration_s=duration_s,
        noise=args.noise,
        seed=args.seed,
    )


def _cmd_inspect(args: argparse.Namespace) -> int:
    from styleteleop.capture.summary import format_summary, summarize_recording

    recording = load_recording(args.source, _source_options(args, args.duration))
    summary = summarize_recording(recording)
    text = format_summary(summary)
    if args.processed:
        processed = _processed_inspection(recording, args)
        summary["processed"] = processed
        from styleteleop.report.processing_plot import format_processed_summary

        text += "\n\n" + format_processed_summary(processed)
        # The body is keyed at the top level too, as the JSON schema names it.
        summary["body"] = processed["body"]
    print(json.dumps(summary, indent=2) if args.json else text)
    return 0


def _processed_inspection(recording, args: argparse.Namespace) -> dict:
    """Section 4 on the recording: measured body, and the Figure 5 plot written to disk."""
    from styleteleop.processing.stage import ProcessingConfig, process_recording
    from styleteleop.report.processing_plot import processed_summary, write_processing_plot
    from styleteleop.sim.character import load_character_model

    config = ProcessingConfig()
    if args.body_mass_kg is not None:
        config = dataclasses.replace(config, body_mass_kg=args.body_mass_kg)
    run = process_recording(recording, load_character_model(), config)
    plot = Path(args.plot) if args.plot else _default_plot_path(recording.source)
    plot.parent.mkdir(parents=True, exist_ok=True)
    write_processing_plot(run, plot, joint=args.plot_joint, com_axis=args.com_axis)
    return processed_summary(run, plot)


def _default_plot_path(source: str) -> Path:
    stem = source.split(":", 1)[1] if source.startswith("clip:") else Path(source).stem
    return Path("runs") / "inspect" / f"{stem}-processed.png"


def _cmd_record(args: argparse.Namespace) -> int:
    from styleteleop.capture.azure_kinect_json import write_azure_kinect_json

    recording = load_recording(args.source, _source_options(args, args.duration))
    out = Path(args.out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        write_azure_kinect_json(recording, out)
    except OSError as error:
        raise InputError(str(out), "", f"cannot write: {error.strerror or error}") from None
    print(
        f"wrote {len(recording.frames)} frames ({recording.duration_s:.2f} s, "
        f"{recording.rate_hz:.1f} Hz) of {recording.source} to {out}"
    )
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from styleteleop.benchmarks.overrides import parse_overrides
    from styleteleop.teleop import TeleopConfig, TeleopRun, format_run_summary

    overrides = parse_overrides(args.set)
    config = TeleopConfig(
        source=args.source,
        source_options=_source_options(args, None),
        duration_s=args.duration,
        world=dataclasses.replace(TeleopConfig().world, gui=args.gui),
        controller=dataclasses.replace(
            TeleopConfig().controller, use_compensation=not args.no_compensation
        ),
        realtime=args.realtime or args.gui,
        reset_on_fall=args.reset_on_fall,
        operator_height_m=args.operator_height,
    )
    # --no-compensation and --gui are applied first, so a --set of the same field wins.
    config = overrides.teleop(config)
    out = Path(args.out) if args.out else _default_run_dir(args.source)
    run = TeleopRun(config, out)
    # Ctrl-C and SIGTERM stop the loop at the next step; the run folder is closed whole.
    metrics = run.run(progress=_progress_printer() if sys.stderr.isatty() else None)
    print(format_run_summary(metrics))
    print(f"run folder: {out}")
    if metrics.get("interrupted"):
        print(
            "styleteleop: interrupted; the run folder holds everything up to then", file=sys.stderr
        )
        return EXIT_INTERRUPTED
    return 0


def _default_run_dir(source: str) -> Path:
    stem = source.split(":", 1)[1] if source.startswith("clip:") else Path(source).stem
    return Path("runs") / f"{time.strftime('%Y%m%d-%H%M%S')}-{stem}"


def _progress_printer(unit: str = " s"):
    """A one-line progress bar on stderr: ``show(done, total)``, ``unit`` after the counts."""

    def show(done: float, total: float) -> None:
        fraction = min(1.0, done / total) if total > 0 else 1.0
        bar = "#" * int(30 * fraction)
        print(f"\r[{bar:<30}] {done:5.1f}/{total:.1f}{unit}", end="", file=sys.stderr)
        if fraction >= 1.0:
            print(file=sys.stderr)

    return show


def _cmd_report(args: argparse.Namespace) -> int:
    from styleteleop.report.run_report import build_report

    progress = _progress_printer(unit=" steps") if sys.stderr.isatty() else None
    path = build_report(Path(args.run_dir), video=not args.no_video, progress=progress)
    print(f"report: {path}")
    return 0


def _cmd_inspect_run(args: argparse.Namespace) -> int:
    if args.timeline:
        from styleteleop.report.run_data import read_run_folder
        from styleteleop.report.timeline import format_timeline, timeline_rows

        rows = timeline_rows(read_run_folder(args.run_dir), args.start, args.end, args.every)
        print(format_timeline(rows))
        return 0
    from styleteleop.report.anomaly_report import inspect_run_text

    print(inspect_run_text(Path(args.run_dir)))
    return 0


def _cmd_scenario_results(args: argparse.Namespace) -> int:
    from styleteleop.scenarios.results import read_scenario_results, results_table_markdown

    print(results_table_markdown(read_scenario_results(Path(args.root))))
    return 0


def _cmd_scenario(args: argparse.Namespace) -> int:
    from styleteleop.benchmarks.overrides import parse_overrides
    from styleteleop.scenarios.registry import run_scenario

    refused = (
        {"controller.use_compensation": "the sync scenario runs the walk with and without it"}
        if args.name == "sync"
        else None
    )
    options = {"overrides": parse_overrides(args.set, refused=refused)}
    if args.squat:
        if args.name != "operators":
            raise InputError("--squat", "", "only the operators scenario takes a squat recording")
        options["squat_file"] = Path(args.squat)
    if args.bvh:
        if args.name not in ("sync", "styles", "kick-ball"):
            raise InputError(
                "--bvh", "", "only the sync, styles and kick-ball scenarios take walks"
            )
        options["bvh_files"] = [Path(path) for path in args.bvh]
    if args.seed is not None:
        if args.name == "styles":
            raise InputError("--seed", "", "the styles scenario plays noiseless mocap walks")
        options["seed"] = args.seed
    if args.heights is not None:
        if args.name != "operators":
            raise InputError("--heights", "", "only the operators scenario takes heights")
        from styleteleop.capture.virtual_body import STATURE_RANGE_M

        low, high = STATURE_RANGE_M  # the virtual operator's (the jump runs on it)
        if not all(low <= height <= high for height in args.heights):
            raise InputError("--heights", "", f"operator heights must be within {low}-{high} m")
        options["heights_m"] = tuple(args.heights)
    out = Path(args.out) if args.out else Path("runs") / "scenarios" / args.name
    result = run_scenario(
        args.name,
        out,
        quick=args.quick,
        progress=lambda message: print(message, file=sys.stderr),
        **options,
    )
    for check in result["checks"]:
        mark = "met" if check["passed"] else "NOT met"
        print(f"{mark:<8} {check['description']}: {check['measured']} (target {check['target']})")
    print(
        f"scenario {args.name}: {'passed' if result['passed'] else 'not passed'}; report: {out / 'report.html'}"
    )
    return 0


def _cmd_bench_stand(args: argparse.Namespace) -> int:
    from styleteleop.benchmarks.overrides import parse_overrides
    from styleteleop.benchmarks.stand import format_stand_table, run_stand_bench

    result = run_stand_bench(
        stand_duration_s=args.duration,
        progress=lambda message: print(message, file=sys.stderr),
        overrides=parse_overrides(args.set, sections=("controller",)),
    )
    print(format_stand_table(result))
    _write_bench_json(args.json, result)
    return 0


def _cmd_bench_walk_grid(args: argparse.Namespace) -> int:
    from styleteleop.benchmarks.walk_grid import (
        format_walk_grid_table,
        parse_variants,
        run_walk_grid,
    )

    result = run_walk_grid(
        parse_variants(args.set, args.variant),
        source=args.source,
        duration_s=args.duration,
        heights_m=args.heights,
        seeds=args.seeds,
        jobs=args.jobs,
        runs_dir=Path(args.runs_dir) if args.runs_dir else None,
        progress=lambda message: print(message, file=sys.stderr),
    )
    print(format_walk_grid_table(result))
    _write_bench_json(args.json, result)
    return 0


def _distinct_list(item_type: type, what: str):
    """An argparse type: comma-separated distinct values of ``item_type`` (``1.55,1.75``)."""

    def parse(text: str) -> tuple:
        try:
            values = tuple(item_type(item) for item in text.split(",") if item.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected comma-separated {what}: {text!r}") from None
        if not values or len(set(values)) != len(values):
            raise argparse.ArgumentTypeError(f"expected distinct comma-separated {what}: {text!r}")
        return values

    return parse


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text}")
    return value


# The --set sections every teleoperation run takes (benchmarks.overrides.SECTIONS).
ALL_SET_SECTIONS = (
    "controller[.whole_body].FIELD, motion[.stance|.balance|.walker_legs].FIELD, "
    "processing[.joint_filter|.position_filter|.side_swap].FIELD, world.FIELD"
)


def _add_set_option(
    parser: argparse.ArgumentParser, sections: str, method_presets: bool = True
) -> None:
    from styleteleop.benchmarks.overrides import PRESETS

    if method_presets:
        parser.add_argument(
            "--preset",
            choices=sorted(PRESETS),
            help="the loop's method, as --set overrides applied before the --set options: "
            "whole-body-walker (the default: the walker's legs under the whole-body law) or "
            'paper (sections 5.3 and 6 as the paper writes them; README, "The two methods")',
        )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.FIELD=VALUE",
        help=f"override a config field ({sections}; repeatable), e.g. "
        "controller.com_kp_n_per_m=500, controller.use_crvc=false, controller.pid.ankle=300:10 "
        "(KP:KD or KP:KI:KD); a bad name lists the valid ones",
    )


def _cmd_bench_fuzz(args: argparse.Namespace) -> int:
    from styleteleop.benchmarks.fuzz import format_fuzz_table, run_fuzz

    result = run_fuzz(cases=args.cases, seed=args.seed, seeds_dir=_seeds_dir(args))
    print(format_fuzz_table(result))
    _write_bench_json(args.json, result)
    return 0


def _cmd_bench_speed(args: argparse.Namespace) -> int:
    from styleteleop.benchmarks.overrides import parse_overrides
    from styleteleop.benchmarks.speed import format_speed_table, run_speed_bench
    from styleteleop.teleop import TeleopConfig

    config = parse_overrides(args.set).teleop(TeleopConfig())
    result = run_speed_bench(args.source, args.duration, config)
    print(format_speed_table(result))
    _write_bench_json(args.json, result)
    return 0


def _cmd_bench_falls(args: argparse.Namespace) -> int:
    from styleteleop.benchmarks.falls import format_falls_table, run_falls_bench
    from styleteleop.benchmarks.overrides import parse_overrides

    recordings = Path(args.recordings) if args.recordings else None
    if recordings is not None and not recordings.is_dir():
        raise InputError(str(recordings), "", "no such folder (--recordings)")
    overrides = parse_overrides(
        args.set,
        refused={
            "controller.use_compensation": "the bench runs the walk with and without the "
            "compensation itself"
        },
    )
    result = run_falls_bench(
        clip_duration_s=args.duration,
        recordings_dir=recordings,
        progress=lambda message: print(message, file=sys.stderr),
        overrides=overrides,
    )
    print(format_falls_table(result))
    _write_bench_json(args.json, result)
    return 0


def _cmd_bench_robust(args: argparse.Namespace) -> int:
    from styleteleop.benchmarks.overrides import parse_overrides
    from styleteleop.benchmarks.robust import format_robust_table, run_robust_bench
    from styleteleop.teleop import TeleopConfig

    seeds_dir = _seeds_dir(args)
    result = run_robust_bench(
        duration_s=args.duration,
        seed=args.seed,
        fuzz_cases=args.cases,
        fuzz_seeds_dir=seeds_dir,
        progress=lambda message: print(message, file=sys.stderr),
        push_iterations=args.push_iterations,
        base_config=parse_overrides(args.set).teleop(TeleopConfig()),
    )
    print(format_robust_table(result))
    _write_bench_json(args.json, result)
    return 0


def _write_bench_json(path: str | None, result: dict) -> None:
    if not path:
        return
    from styleteleop.run_folder import write_json_atomic

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(out, result)
    print(f"wrote {out}")


def _add_fuzz_options(parser: argparse.ArgumentParser, bench: str) -> None:
    """The options the fuzz pass takes, alone (`bench fuzz`) or within `bench robust`."""
    parser.add_argument("--seed", type=int, default=0, help="noise and mutation seed (default 0)")
    parser.add_argument("--cases", type=int, default=1000, help="fuzz cases (default 1000)")
    parser.add_argument(
        "--seeds-dir",
        metavar="DIR",
        help="also mutate the .json and .bvh files under DIR (e.g. ../shared/eval/dev)",
    )
    _add_json_option(parser, bench)


def _add_json_option(parser: argparse.ArgumentParser, bench: str) -> None:
    parser.add_argument(
        "--json",
        nargs="?",
        const=f"runs/bench/{bench}.json",
        metavar="FILE",
        help=f"also write the result as JSON (default runs/bench/{bench}.json)",
    )


def _seeds_dir(args: argparse.Namespace) -> Path | None:
    seeds_dir = Path(args.seeds_dir) if args.seeds_dir else None
    if seeds_dir is not None and not seeds_dir.is_dir():
        raise InputError(str(seeds_dir), "", "no such folder (--seeds-dir)")
    return seeds_dir


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="styleteleop",
        description="Real-time style-based teleoperation of a physically simulated humanoid.",
    )
    parser.add_argument("--version", action="version", version=f"styleteleop {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    inspect = commands.add_parser(
        "inspect",
        help="describe a recording or clip: frames, rate, duration, bodies, operator height, gaps",
        description="Describe a source: an Azure Kinect JSON file, a BVH file or clip:NAME.",
    )
    inspect.add_argument(
        "source",
        metavar="FILE_OR_SOURCE",
        help="a .json or .bvh file, or clip:NAME (e.g. clip:walk)",
    )
    inspect.add_argument("--json", action="store_true", help="print the summary as JSON")
    inspect.add_argument(
        "--duration",
        type=_positive_float,
        metavar="S",
        help="clip: seconds to loop (default one pass); file: first seconds only",
    )
    processed = inspect.add_argument_group("processing (paper section 4)")
    processed.add_argument(
        "--processed",
        action="store_true",
        help="also run section 4: print the measured body, plot raw/interpolated/filtered signals",
    )
    processed.add_argument(
        "--plot",
        metavar="FILE",
        help="with --processed: where to write the PNG (default runs/inspect/NAME-processed.png)",
    )
    processed.add_argument(
        "--plot-joint",
        default="right_elbow",
        metavar="JOINT",
        help="with --processed: the revolute joint to plot (default right_elbow)",
    )
    processed.add_argument(
        "--com-axis",
        choices=("x", "y", "z"),
        default="x",
        help="with --processed: the COM axis to plot (default x)",
    )
    processed.add_argument(
        "--body-mass-kg",
        type=_positive_float,
        metavar="KG",
        help="with --processed: the operator's mass for eq 2 (clips weigh the virtual body)",
    )
    _add_source_options(inspect)
    inspect.set_defaults(handler=_cmd_inspect)

    record = commands.add_parser(
        "record",
        help="save any source as Azure Kinect Body Tracking JSON (replayable by every command)",
        description="Save a source's operator frames as Azure Kinect offline_processor JSON.",
    )
    record.add_argument(
        "source", metavar="SOURCE", help="a .json or .bvh file, or clip:NAME (e.g. clip:walk)"
    )
    record.add_argument(
        "--duration",
        type=_positive_float,
        required=True,
        metavar="S",
        help="seconds to record (a clip loops; a file is cut)",
    )
    record.add_argument("--out", required=True, metavar="FILE", help="the JSON file to write")
    _add_source_options(record)
    record.set_defaults(handler=_cmd_record)

    run = commands.add_parser(
        "run",
        help="teleoperate the simulated character from a source (default: clip:walk, 20 s)",
        description="Drive the simulated humanoid from a source and write a run folder "
        "(config.json, metrics.json, trajectory.jsonl, events.jsonl, operator.k4a.json).",
    )
    run.add_argument(
        "source",
        nargs="?",
        default="clip:walk",
        metavar="SOURCE",
        help="a .json or .bvh file, or clip:NAME (default clip:walk)",
    )
    run.add_argument(
        "--duration",
        type=_positive_float,
        default=20.0,
        metavar="S",
        help="seconds to run (default 20; a clip loops, a file ends where it ends)",
    )
    run.add_argument("--out", metavar="DIR", help="the run folder (default runs/DATE-TIME-NAME)")
    run.add_argument(
        "--gui", action="store_true", help="open PyBullet's window (paced to real time)"
    )
    run.add_argument(
        "--realtime",
        action="store_true",
        help="pace the loop to real time (results are the same as headless)",
    )
    run.add_argument(
        "--reset-on-fall",
        action="store_true",
        help="after a fall, put the character back standing where it is and run on "
        "(a 'reset' event; metrics count every fall); default: stop at the first fall",
    )
    run.add_argument(
        "--no-compensation",
        action="store_true",
        help="switch off section 6.3's compensation: the paper's law's model-based torques; "
        "under the default method the walker's steps timed by the operator's rhythm "
        "(motion.walker_legs.timing_from_operator) and eq 23 with "
        "controller.whole_body.lipm_sync=true",
    )
    _add_set_option(
        run,
        f"{ALL_SET_SECTIONS}; written to config.json",
    )
    _add_source_options(run)
    run.set_defaults(handler=_cmd_run)

    scenario = commands.add_parser(
        "scenario",
        help="run one of the paper's experiments (section 7.4) and report it",
        description="Run a scenario of the paper's section 7.4 into a folder with one run "
        "folder (and report) per run, scenario.json and a report.html comparing each target "
        "with the measurement and the paper's figure.",
    )
    scenario.add_argument(
        "name",
        choices=("sync", "push-step", "push-wave", "styles", "kick-ball", "operators"),
        help="the scenario",
    )
    scenario.add_argument(
        "--out", metavar="DIR", help="the scenario folder (default runs/scenarios/NAME)"
    )
    scenario.add_argument(
        "--quick",
        action="store_true",
        help="the reduced form the tests use (short runs, one operator, no videos)",
    )
    scenario.add_argument(
        "--squat",
        metavar="FILE",
        help="operators: a squat recording to rescale to each height "
        "(e.g. ../shared/eval/dev/kinect/uiprmd_m01_deep_squat.k4a.json)",
    )
    scenario.add_argument(
        "--bvh",
        metavar="FILE",
        nargs="+",
        help="styles, kick-ball: the walks, each file's style from its name (normal/neutral, "
        "sneaky/not-confident, swagger/proud; else its own name; default: ../shared/eval/dev/"
        "bvh's three Bandai walks; kick-ball falls back to clip:walk without them); sync: one "
        "walk (a .bvh or .json file) over its whole length instead of clip:walk for 20 s",
    )
    scenario.add_argument(
        "--heights",
        type=_distinct_list(float, "heights [m]"),
        default=None,
        metavar="M,M,...",
        help="operators: the operator heights [m] (default 1.55,1.75,1.95; --quick 1.75)",
    )
    scenario.add_argument(
        "--seed",
        type=int,
        default=None,
        metavar="N",
        help="the virtual sensor's noise seed (default 0) of the clips and the reactive "
        "operator: sync, push-step, push-wave, operators (the jump), kick-ball (clip:walk and "
        "the kick after it); recorded in scenario.json",
    )
    _add_set_option(
        scenario,
        f"{ALL_SET_SECTIONS}: every run of the scenario, recorded in scenario.json",
    )
    scenario.set_defaults(handler=_cmd_scenario)

    results = commands.add_parser(
        "scenario-results",
        help="print the scenarios' results table (Markdown)",
        description="Print one Markdown table of every scenario's checks (target, measured, "
        "the paper's figure, met) from the scenario.json files under DIR.",
    )
    results.add_argument(
        "root", nargs="?", default="runs/scenarios", metavar="DIR",
        help="the folder holding one folder per scenario (default runs/scenarios)",
    )  # fmt: skip
    results.set_defaults(handler=_cmd_scenario_results)

    report = commands.add_parser(
        "report",
        help="build RUN_DIR/report.html from any run folder (plots, metrics, a GIF of the run)",
        description="Rebuild a run folder's self-contained report.html: metrics with their "
        "definitions, events, an animated GIF of the character beside the operator's skeleton, "
        "stance timelines, COM top view with footsteps, COM against its target, torque terms, "
        "the input fallback (when the input was lost), the resting ball (when the run has "
        "one), style features.",
    )
    report.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by `styleteleop run`")
    report.add_argument("--no-video", action="store_true", help="leave out the animated GIF")
    report.set_defaults(handler=_cmd_report)

    inspect_run = commands.add_parser(
        "inspect-run",
        help="what went wrong in a run folder: anomalies per kind, the first ones before the fall",
        description="Detect the anomalies of a run folder (planted feet sliding, tipping or "
        "spinning, stance feet off the ground, flight, the COM outside the support, torque "
        "saturation, tracking errors, the ankle flip bound) and print the first of each kind "
        "before the fall, in time order.",
    )
    inspect_run.add_argument("run_dir", metavar="RUN_DIR", help="a folder written by a run")
    inspect_run.add_argument(
        "--timeline",
        action="store_true",
        help="print the ticks instead, one line each: stances, contact, COM and capture "
        "point, velocities, ankles, heading, torque-term norms",
    )
    inspect_run.add_argument(
        "--from", dest="start", type=float, default=0.0, metavar="S", help="timeline: from S s"
    )
    inspect_run.add_argument(
        "--to", dest="end", type=float, default=math.inf, metavar="S", help="timeline: to S s"
    )
    inspect_run.add_argument(
        "--every",
        type=_positive_int,
        default=1,
        metavar="N",
        help="timeline: every N-th tick (default 1)",
    )
    inspect_run.set_defaults(handler=_cmd_inspect_run)

    bench = commands.add_parser(
        "bench",
        help="benchmarks (speed, robustness, standing): measured, never timed tests",
        description="Benchmarks. Each prints a table; --json FILE also writes it as JSON.",
    )
    benches = bench.add_subparsers(dest="bench", metavar="BENCH", required=True)
    stand = benches.add_parser(
        "stand",
        help="standing 30 s under the full controller and plain PID; survivable ball impulses",
        description="Standing under each controller variant (full, plain PID, no CR-VC, the "
        "paper's Table 3 gains) and the largest ball impulse survived from the front, back, "
        "left and right, with and without CR-VC, by bisection.",
    )
    stand.add_argument(
        "--duration",
        type=_positive_float,
        default=30.0,
        metavar="S",
        help="seconds of standing per controller (default 30)",
    )
    # Section 6's controller standing: the loop's methods (motion and law) do not apply.
    _add_set_option(
        stand,
        "controller.FIELD: the full controller, and pid_only and no_crvc",
        method_presets=False,
    )
    _add_json_option(stand, "stand")
    stand.set_defaults(handler=_cmd_bench_stand)
    walk_grid = benches.add_parser(
        "walk-grid",
        help="fall times of a source over operator heights x noise seeds, per config variant",
        description="Runs SOURCE for --duration at each operator height x noise seed (as "
        "`styleteleop run SOURCE --operator-height H --seed N`), for each --variant (or once "
        "with the --set overrides), the variants interleaved so they share the machine's "
        "load; prints the fall times and per variant the mean (a run that stood counted as "
        "the duration), the minimum and how many stood.",
    )
    walk_grid.add_argument(
        "source",
        nargs="?",
        default="clip:walk",
        metavar="SOURCE",
        help="the source to run (default clip:walk)",
    )
    walk_grid.add_argument(
        "--duration",
        type=_positive_float,
        default=5.0,
        metavar="S",
        help="seconds per run (default 5)",
    )
    walk_grid.add_argument(
        "--heights",
        type=_distinct_list(float, "heights [m]"),
        default=(1.55, 1.75, 1.95),
        metavar="M,M,...",
        help="operator heights [m] (default 1.55,1.75,1.95)",
    )
    walk_grid.add_argument(
        "--seeds",
        type=_distinct_list(int, "integer seeds"),
        default=(0, 1, 2),
        metavar="N,N,...",
        help="sensor noise seeds (default 0,1,2)",
    )
    walk_grid.add_argument(
        "--jobs",
        type=_positive_int,
        default=1,
        metavar="N",
        help="worker processes (default 1); results do not depend on it, wall times do",
    )
    _add_set_option(
        walk_grid,
        f"{ALL_SET_SECTIONS}; applied to every variant",
    )
    walk_grid.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="NAME:SET,SET",
        help="a variant: a name and its overrides (as --set, comma-separated) on top of "
        "the --set ones (repeatable), e.g. stiff:controller.pid.ankle=300:10",
    )
    walk_grid.add_argument(
        "--runs-dir",
        metavar="DIR",
        help="keep every run folder under DIR/VARIANT/hH_seedN (default: a temporary folder)",
    )
    _add_json_option(walk_grid, "walk-grid")
    walk_grid.set_defaults(handler=_cmd_bench_walk_grid)
    speed = benches.add_parser(
        "speed",
        help="real-time factor of the whole loop next to raw physics; per-stage time per tick",
        description="In one process: the raw-physics real-time factor of the standing "
        "character, the whole loop's (headless), their ratio, and each stage's time per "
        "control tick (p50, p99): capture and processing, motion, state read, control, "
        "physics, recording.",
    )
    speed.add_argument(
        "source",
        nargs="?",
        default="clip:walk",
        metavar="SOURCE",
        help="the source to run (default clip:walk)",
    )
    speed.add_argument(
        "--duration",
        type=_positive_float,
        default=20.0,
        metavar="S",
        help="seconds to run (default 20; a run that falls is measured up to the fall)",
    )
    _add_set_option(speed, ALL_SET_SECTIONS)
    _add_json_option(speed, "speed")
    speed.set_defaults(handler=_cmd_bench_speed)
    falls = benches.add_parser(
        "falls",
        help="issue 5's targets: the clips at three operator heights, recordings, walk sync delay",
        description="Runs clip:walk, kick, punch, jump and dance_a for --duration at 1.55, "
        "1.75 and 1.95 m (default noise), every .bvh and .json under --recordings over its "
        "whole length, and the 1.75 m walk without compensation; prints fell?, fall time, "
        "max sync delay and MPJPE per run.",
    )
    falls.add_argument(
        "--duration",
        type=_positive_float,
        default=20.0,
        metavar="S",
        help="seconds per clip run (default 20)",
    )
    falls.add_argument(
        "--recordings",
        metavar="DIR",
        help="also run every .bvh and .json under DIR (e.g. ../shared/eval/dev)",
    )
    _add_set_option(
        falls,
        f"{ALL_SET_SECTIONS}: every run (the walk without compensation still switches it "
        "off); the JSON gets an overrides key",
    )
    _add_json_option(falls, "falls")
    falls.set_defaults(handler=_cmd_bench_falls)
    robust = benches.add_parser(
        "robust",
        help="sensor faults and ball pushes on the walk and the standing operator, and the "
        "fuzz pass",
        description="Dropouts of 0.25, 0.5 and 1 s, untracked joints, jitter of 10, 20 and "
        "30 mm, a one-frame left/right swap and the body out of view for 2 s, each on "
        "clip:walk and clip:stand through the whole loop; the largest ball impulse survived "
        "from the front, back, left and right (standing: hit at 3 s, no fall in the 3 s after; "
        "walking: hit at 0.8 s, no fall before the walk falls without a ball); then the "
        "bad-file fuzz pass.",
    )
    robust.add_argument(
        "--push-iterations",
        type=int,
        default=6,
        metavar="N",
        help="bisection steps per push direction in 0-40 N s (default 6)",
    )
    robust.add_argument(
        "--duration",
        type=_positive_float,
        default=10.0,
        metavar="S",
        help="seconds per run (default 10; the fault starts at 3 s)",
    )
    _add_set_option(robust, f"{ALL_SET_SECTIONS}; applied to every run")
    _add_fuzz_options(robust, "robust")
    robust.set_defaults(handler=_cmd_bench_robust)
    fuzz = benches.add_parser(
        "fuzz",
        help="seeded fuzz pass over mutated Azure Kinect JSON and BVH files: counts crashes",
        description="Mutates valid Azure Kinect JSON and BVH files (byte-level and structure-"
        "aware), reads each through the same entry point as the CLI, and counts crashes: any "
        "error other than the one-line InputError, a recording breaking its invariants, or a "
        "case over 10 s.",
    )
    _add_fuzz_options(fuzz, "fuzz")
    fuzz.set_defaults(handler=_cmd_bench_fuzz)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "preset", None) is not None:
        from styleteleop.benchmarks.overrides import PRESETS

        args.set = [*PRESETS[args.preset], *args.set]
    try:
        return args.handler(args)
    except InputError as error:
        print(f"styleteleop: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("styleteleop: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader of our output went away (`styleteleop ... | head`): not an error of ours.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
