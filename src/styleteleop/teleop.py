"""The teleoperation loop: capture -> processing -> motion -> control -> sim, at three rates.

Rates (DESIGN.md): operator frames arrive at the capture rate (16-30 Hz); the processing,
motion and slow control terms run at the 133 Hz control rate; physics and the PID run at
600 Hz. A control tick falls on physics step n when floor(n * 133 / 600) increments
(`sim.clock.RateClock`), so ticks are 4 or 5 steps apart and exactly 133 fall in a second.
A frame with timestamp t is available to the first control tick at or after t.

Nothing in the loop reads the wall clock except the optional real-time pacing (and the
timing it reports): a paced run and a headless run give the same results.
"""

from __future__ import annotations

import dataclasses
import gc
import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from styleteleop.body.measurement import BodyMeasurement
from styleteleop.capture.frame import Recording
from styleteleop.capture.online import OperatorSource, RecordingSource
from styleteleop.capture.source import SourceOptions, load_recording
from styleteleop.control.controller import ControllerConfig
from styleteleop.control.loop import ControlLoop, StageTimer
from styleteleop.control.targets import ControlTargets
from styleteleop.control.whole_body_controller import Controller, controller_for
from styleteleop.metrics.anomalies import torque_over_limit
from styleteleop.motion.input_watch import InputFallback, InputStatus, InputWatchConfig
from styleteleop.motion.stage import MotionConfig, MotionOutput, MotionStage
from styleteleop.presets import DEFAULT_PRESET, METHODS
from styleteleop.processing.quaternion import vector_norm
from styleteleop.processing.stage import ProcessingConfig, stage_for_recording
from styleteleop.run_folder import RunFolder, to_jsonable
from styleteleop.sim.character import Character, CharacterState
from styleteleop.sim.clock import RateClock
from styleteleop.sim.fall import detect_fall
from styleteleop.sim.pushes import BallHit, BallSchedule, launch_ball
from styleteleop.sim.reset import StandingReset
from styleteleop.sim.world import World, WorldConfig

DEFAULT_SOURCE = "clip:walk"
DEFAULT_DURATION_S = 20.0
RAW_PHYSICS_PROBE_S = 3.0  # simulated seconds of the standing character, for the RTF ratio


@dataclass(frozen=True)
class TeleopConfig:
    """The root configuration of one run; written to the run folder as config.json."""

    source: str = DEFAULT_SOURCE
    source_options: SourceOptions = field(default_factory=SourceOptions)
    duration_s: float | None = DEFAULT_DURATION_S
    world: WorldConfig = field(default_factory=WorldConfig)
    # The default method (`presets`): the walker's legs under the whole-body law.
    controller: ControllerConfig = field(
        default_factory=lambda: METHODS[DEFAULT_PRESET]().controller
    )
    processing: ProcessingConfig = field(default_factory=ProcessingConfig)
    motion: MotionConfig = field(default_factory=lambda: METHODS[DEFAULT_PRESET]().motion)
    input_watch: InputWatchConfig = field(default_factory=InputWatchConfig)
    control_rate_hz: float = 133.0
    realtime: bool = False
    stop_at_fall: bool = True  # without reset_on_fall: stop at the first fall or run on fallen
    reset_on_fall: bool = False  # after each fall: a reset to standing, then on (`sim.reset`)
    operator_height_m: float | None = None  # None: the source's (clips) or the estimate
    # A ball resting on the ground from the start (its centre [m, world]), recorded per tick.
    ball_position_in_world_m: tuple[float, float, float] | None = None
    balls: tuple[BallHit, ...] = ()  # balls thrown at the character during the run

    def __post_init__(self) -> None:
        if self.duration_s is not None and not self.duration_s > 0:
            raise ValueError(f"duration_s must be positive, got {self.duration_s}")
        if not self.control_rate_hz > 0:
            raise ValueError(f"control_rate_hz must be positive, got {self.control_rate_hz}")
        if self.operator_height_m is not None and not self.operator_height_m > 0:
            raise ValueError(f"operator_height_m must be positive, got {self.operator_height_m}")
        ball = self.ball_position_in_world_m
        if ball is not None and not (len(ball) == 3 and np.isfinite(ball).all()):
            raise ValueError(f"ball_position_in_world_m must be 3 finite numbers, got {ball}")

    def to_dict(self) -> dict[str, Any]:
        return to_jsonable(dataclasses.asdict(self))


def contact_state(state: CharacterState) -> str:
    """The character's actual support: DS, LS, RS, or FL (no foot on the ground)."""
    left, right = state.feet_in_contact["left"], state.feet_in_contact["right"]
    return {(True, True): "DS", (True, False): "LS", (False, True): "RS"}.get((left, right), "FL")


def measure_raw_physics_realtime_factor(
    world_config: WorldConfig,
    controller_config: ControllerConfig | None = None,
    simulated_s: float = RAW_PHYSICS_PROBE_S,
) -> float:
    """Simulated seconds per wall second of the physics alone of the standing character.

    The character first stands ``simulated_s`` under the balance controller on its own
    standing pose, every physics step's joint torques kept (`standing_torque_sequence`);
    a fresh world then replays them with no control, and only that replay is timed: the
    same contacts and the same torque commands as a controlled stand, none of the control
    (PyBullet is deterministic, so the replay is that stand). An uncontrolled character
    (the probe of sessions 1-3) collapses into a heap of ~20 contacts; one held by PyBullet's
    own position motors pays for the engine's costly multi-DoF motors: neither is the physics
    of a standing character. The stand is the run's own controller's: one that cannot stand
    gives the physics of its fall.
    """
    torques = standing_torque_sequence(
        dataclasses.replace(world_config, gui=False),
        controller_config or ControllerConfig(),
        simulated_s,
    )
    with World(dataclasses.replace(world_config, gui=False)) as world:
        character = Character(world)
        start = time.perf_counter()
        replay_torques(world, character, torques)
        return len(torques) * world_config.timestep_s / (time.perf_counter() - start)


def replay_torques(
    world: World, character: Character, torques: Sequence[Mapping[str, np.ndarray]]
) -> None:
    """Step ``world`` once per entry of ``torques``, the character commanded with it [N m]."""
    for step_torques in torques:
        character.command_torques(step_torques)
        character.send_held_torques()
        world.step()


def standing_torque_sequence(
    world_config: WorldConfig, controller_config: ControllerConfig, simulated_s: float
) -> tuple[dict[str, np.ndarray], ...]:
    """The joint torques [N m, child frame] of each physics step of the character standing
    ``simulated_s`` under the balance controller on its own start pose (deterministic, so
    computed once per process and configuration: the configs hold dicts, hence the repr key)."""
    key = (repr(world_config), repr(controller_config), simulated_s)
    if key not in _STANDING_TORQUES:
        if len(_STANDING_TORQUES) >= _STANDING_TORQUES_KEPT:  # ~2 MB each: the oldest goes
            del _STANDING_TORQUES[next(iter(_STANDING_TORQUES))]
        _STANDING_TORQUES[key] = _record_standing_torques(
            world_config, controller_config, simulated_s
        )
    return _STANDING_TORQUES[key]


_STANDING_TORQUES: dict[tuple[str, str, float], tuple[dict[str, np.ndarray], ...]] = {}
_STANDING_TORQUES_KEPT = 8


def _record_standing_torques(
    world_config: WorldConfig, controller_config: ControllerConfig, simulated_s: float
) -> tuple[dict[str, np.ndarray], ...]:
    with World(world_config) as world:
        character = Character(world)
        controller = controller_for(character.model, controller_config)
        loop = ControlLoop(world, character, controller)
        targets = start_pose_targets(character.read_state())
        sequence = []
        for _ in range(int(round(simulated_s / world_config.timestep_s))):
            loop.step(targets)  # the PID runs every physics step: a new output each time
            sequence.append(dict(loop.last_output.torques_by_joint))
        return tuple(sequence)


class TeleopRun:
    """One run: builds the stages, steps them, records into a run folder.

    The operator is ``config.source`` loaded as a recording, or the given recording, or an
    online source (`capture.online.OperatorSource`) whose frames may depend on the character.
    """

    def __init__(
        self,
        config: TeleopConfig,
        out_dir: Path,
        recording: Recording | OperatorSource | None = None,
    ):
        self.config = config
        options = config.source_options
        if recording is None:
            if config.source.startswith("clip:"):
                options = dataclasses.replace(options, duration_s=config.duration_s)
            recording = load_recording(config.source, options)
        self._operator = recording
        if self._new_source().end_time_s is None and config.duration_s is None:
            raise ValueError("an open-ended operator source needs TeleopConfig.duration_s")
        self.out_dir = Path(out_dir)

    @property
    def recording(self) -> Recording:
        """The operator's frames so far (all of them for a recording)."""
        operator = self._operator
        return operator if isinstance(operator, Recording) else operator.recording

    def _new_source(self) -> OperatorSource:
        """A recording is played from its start by every run; an online source is what it is."""
        operator = self._operator
        return RecordingSource(operator) if isinstance(operator, Recording) else operator

    def run(
        self,
        progress: Callable[[float, float], None] | None = None,
        timer: StageTimer | None = None,
    ) -> dict[str, Any]:
        """Run to the end (or the first fall, unless ``reset_on_fall``), write the folder,
        return the metrics.

        ``timer`` (the speed bench's) gets each tick's stage laps: capture_processing,
        motion, state_read, control_slow, control_pid, physics (ControlLoop), and recording
        (records, events, fall check).
        """
        from styleteleop.capture.summary import operator_stature
        from styleteleop.metrics.run_metrics import compute_run_metrics

        config = self.config
        physics_rtf = measure_raw_physics_realtime_factor(config.world, config.controller)
        source = self._new_source()
        start_s = source.recording.frames[0].timestamp_s
        end_s = None if source.end_time_s is None else source.end_time_s - start_s
        duration_s = min(d for d in (config.duration_s, end_s) if d is not None)
        folder = RunFolder(
            self.out_dir, {"teleop": config.to_dict(), "source": self.recording.source}
        )
        ticks: list[dict[str, Any]] = []
        events: list[dict[str, Any]] = []
        fall_times_s: list[float] = []
        down = False  # the fall condition held at the previous tick
        interrupted = False
        wall_start = time.perf_counter()
        with World(config.world) as world:
            character = Character(world)
            model = character.model
            rest = character.read_state()
            start_pose = StandingReset.capture(character)
            ball = (
                None
                if config.ball_position_in_world_m is None
                else world.place_ball(np.array(config.ball_position_in_world_m))
            )
            clock = RateClock(
                physics_hz=round(1.0 / config.world.timestep_s), control_hz=config.control_rate_hz
            )
            controller = controller_for(model, config.controller)
            loop = ControlLoop(world, character, controller, clock, timer)
            processing = stage_for_recording(self.recording, model, config.processing)
            operator_height_m = (
                config.operator_height_m
                if config.operator_height_m is not None
                else operator_stature(self.recording)[0]
            )
            motion: MotionStage | None = None
            standing = start_pose_targets(rest)
            input_fallback = InputFallback(model, rest, config.input_watch)
            balls = BallSchedule(config.balls)
            last: dict[str, Any] = {}

            swap_events: list[dict[str, Any]] = []  # side swaps undone, for the next record

            def targets_for(state: CharacterState) -> ControlTargets:
                nonlocal motion
                now_s = start_s + state.time_s
                undone = len(processing.side_swaps)
                for frame in source.frames_until(now_s, state):
                    processing.push(frame)
                swap_events.extend(
                    {
                        "time_s": state.time_s,
                        "kind": "side_swap_undone",
                        "capture_time_s": capture_s - start_s,
                        "limb_pairs": list(pairs),
                    }
                    for capture_s, pairs in processing.side_swaps[undone:]
                )
                reference = processing.sample(now_s)
                if timer is not None:
                    timer.lap("capture_processing")
                if reference is None:  # still calibrating: stand still
                    last["motion"] = last["input"] = last["targets"] = None
                    return standing
                if motion is None:  # the body is measured from the first frame on (4.2)
                    motion = MotionStage(
                        model,
                        rest,
                        operator_height_m,
                        operator_leg_length_m(processing.body),
                        1.0 / config.control_rate_hz,
                        config.motion,
                        gravity_m_per_s2=config.world.gravity_m_per_s2,
                        use_compensation=config.controller.use_compensation,
                    )
                # Fed through an outage too (a frozen reference): its FSM and alignment go on.
                output = motion.update(reference, state)
                last["motion"] = output
                last["targets"], last["input"] = input_fallback.targets(
                    state, output.targets, reference.frame_age_s
                )
                return last["targets"]

            steps = int(round(duration_s * clock.physics_hz))
            try:
                with _stop_requests() as stop, _setup_out_of_collections():
                    for _ in range(steps):
                        if stop.requested:  # Ctrl-C or SIGTERM: end between physics steps
                            interrupted = True
                            break
                        for hit in balls.due(world.time_s, config.world.timestep_s):
                            event = launch_ball(world, hit, character)
                            events.append(event)
                            folder.events.append(event)
                        state = loop.step(targets_for)
                        if state is None:
                            continue
                        status = last.get("input")
                        record = _tick_record(
                            state,
                            last.get("motion"),
                            loop,
                            status,
                            last.get("targets"),
                        )
                        if ball is not None:
                            record["ball_position_m"] = world.body_position_in_world_m(ball)
                        ticks.append(record)
                        folder.trajectory.append(record)
                        tick_events = [*_bound_events(loop), *swap_events]
                        swap_events.clear()
                        if status is not None and status.event is not None:
                            tick_events.append(status.event)
                        is_down = detect_fall(state)
                        fell_now, down = is_down and not down, is_down
                        if fell_now:
                            fall_times_s.append(state.time_s)
                            tick_events.append(
                                {
                                    "time_s": state.time_s,
                                    "kind": "fall",
                                    "links": sorted(state.links_touching_ground),
                                }
                            )
                        if fell_now and config.reset_on_fall:
                            # DESIGN.md's one allowed state reset: right after a fall event.
                            start_pose.apply(character, state.root_position_in_world_m)
                            rest = character.read_state()
                            _restart_controller(controller, character, start_pose_targets(rest))
                            motion, down = None, False  # a new stage re-aligns next tick
                            input_fallback.forget_pose()
                            tick_events.append(
                                {
                                    "time_s": world.time_s,
                                    "kind": "reset",
                                    "root_position_m": rest.root_position_in_world_m,
                                }
                            )
                        for event in tick_events:
                            events.append(event)
                            folder.events.append(event)
                        if fell_now and config.stop_at_fall and not config.reset_on_fall:
                            break
                        if timer is not None:
                            timer.lap("recording")
                        if config.realtime:
                            _pace(wall_start, state.time_s)
                        if progress is not None and len(ticks) % 133 == 0:
                            progress(state.time_s, duration_s)
            except KeyboardInterrupt:  # a signal outside the main thread's handlers
                interrupted = True
            # An interruption between the two appends must not leave a tick unrecorded.
            del ticks[folder.trajectory.count :]
            simulated_s = world.time_s
        wall_s = time.perf_counter() - wall_start
        reference_links, link_names = _reference_link_positions(ticks)
        metrics = compute_run_metrics(
            ticks,
            fall_times_s=fall_times_s,
            simulated_s=simulated_s,
            loop_wall_s=wall_s,
            physics_realtime_factor=physics_rtf,
            control_period_s=1.0 / config.control_rate_hz,
            reference_link_positions_m=reference_links,
            link_names=link_names,
            operator_to_character_scale=config.motion.character_height_m / operator_height_m,
            events=events,
        )
        metrics["interrupted"] = interrupted
        metrics["source"] = self.recording.source
        metrics["operator_height_m"] = operator_height_m
        _write_operator_frames(self.recording, self.out_dir, start_s + simulated_s)
        folder.close(metrics)
        return metrics


def _reference_link_positions(
    ticks: list[dict[str, Any]],
) -> tuple[np.ndarray | None, tuple[str, ...] | None]:
    """The retargeted reference pose's link origins at every driven tick (NaN elsewhere)."""
    from styleteleop.sim.kinematics import posed_link_positions_m

    driven = [k for k, tick in enumerate(ticks) if "target_root_position_m" in tick]
    if not driven:
        return None, None
    posed, names = posed_link_positions_m(
        [ticks[k]["target_root_position_m"] for k in driven],
        [ticks[k]["target_root_orientation_xyzw"] for k in driven],
        [ticks[k]["target_joint_positions"] for k in driven],
    )
    positions = np.full((len(ticks), *posed.shape[1:]), np.nan)
    positions[driven] = posed
    return positions, names


def operator_leg_length_m(body: BodyMeasurement) -> float:
    """H_H of eq 9: thigh + shank [m] (eq 1's lengths), the mean of the two legs."""
    lengths = body.link_lengths_m
    return 0.5 * sum(lengths[f"{side}_hip"] + lengths[f"{side}_knee"] for side in ("left", "right"))


@contextmanager
def _setup_out_of_collections() -> Iterator[None]:
    """The objects alive before the loop (modules, the world, the controller, the processing
    stage: ~50 000) are left out of the garbage collector's scans while it runs (`gc.freeze`),
    so a full collection in the loop scans only what the loop made: on clip:walk one took
    15 ms, two control ticks' budget (timed with gc.callbacks). Collection itself goes on as
    before."""
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


class _StopRequest:
    requested = False


@contextmanager
def _stop_requests() -> Iterator[_StopRequest]:
    """SIGINT and SIGTERM ask the loop to stop at the next physics step instead of raising
    wherever it is, so the run folder closes with every tick it recorded (main thread only:
    elsewhere the default KeyboardInterrupt still ends the run)."""
    stop = _StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return

    def request(signum: int, frame: object) -> None:
        stop.requested = True

    previous = {sig: signal.signal(sig, request) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _restart_controller(
    controller: Controller, character: Character, targets: ControlTargets
) -> None:
    """After a reset: the PID's sums and errors cleared, the slow terms and the held torques
    recomputed on the reset pose (the fallen tick's would act until the next control tick)."""
    controller.reset()
    state = character.read_state()
    controller.update(state, targets)
    output = controller.torques(character.read_joint_positions(), state.time_s)
    character.command_torques(output.torques_by_joint)


def start_pose_targets(rest: CharacterState) -> ControlTargets:
    """Before the operator's first reference: hold the pose the character starts in."""
    from styleteleop.motion.stance import StanceState

    return ControlTargets(
        joint_positions=dict(rest.joint_positions),
        root_orientation_in_world_xyzw=np.array(rest.root_orientation_in_world_xyzw),
        com_position_in_world_m=np.array(rest.com_position_in_world_m),
        com_velocity_in_world_m_per_s=np.zeros(3),
        stance=StanceState.DOUBLE_STANCE,
    )


def _tick_record(
    state: CharacterState,
    motion: MotionOutput | None,
    loop: ControlLoop,
    input_status: InputStatus | None = None,
    targets: ControlTargets | None = None,
) -> dict[str, Any]:
    """One trajectory.jsonl line. The ``target_*`` fields are what the controller was given
    (``targets``: the motion stage's, blended toward the input watch's fallback while it is
    on), except ``target_root_position_m``, the operator's scaled pelvis."""
    model = loop.character.model
    record: dict[str, Any] = {
        "time_s": state.time_s,
        "root_position_m": state.root_position_in_world_m,
        "root_orientation_xyzw": state.root_orientation_in_world_xyzw,
        "com_position_m": state.com_position_in_world_m,
        "com_velocity_m_per_s": state.com_velocity_in_world_m_per_s,
        "link_positions_m": state.link_frame_positions_in_world_m,
        "contact": contact_state(state),
        "foot_normal_forces_n": dict(state.foot_normal_forces_n),
        # The feet's orientations (the other links' are not needed): the ankle twist T.
        "foot_orientations_xyzw": {
            side: state.link_orientations_in_world_xyzw[model.link_index(f"{side}_ankle")]
            for side in ("left", "right")
        },
        # Already one row per joint (revolute ones of length 1): no np.atleast_1d needed.
        "joint_positions": dict(state.joint_positions),
    }
    if motion is not None:
        targets = targets if targets is not None else motion.targets
        record.update(
            {
                "operator_stance": motion.operator_stance.value,
                "stance": motion.stance.value,
                "holding_reference": motion.holding_reference,
                "shifting_weight_to": (
                    None if motion.shifting_weight_to is None else motion.shifting_weight_to.value
                ),
                "target_com_position_m": targets.com_position_in_world_m,
                "target_root_position_m": motion.reference_root_position_in_world_m,
                "target_com_velocity_m_per_s": targets.com_velocity_in_world_m_per_s,
                "operator_com_velocity_m_per_s": motion.operator_com_velocity_in_world_m_per_s,
                "target_root_orientation_xyzw": targets.root_orientation_in_world_xyzw,
                "target_joint_positions": {
                    name: np.atleast_1d(q) for name, q in targets.joint_positions.items()
                },
                "features": {
                    "heading_rad": motion.features.heading_rad,
                    "leg_plane_normal_left": motion.features.leg_plane_normal_left,
                    "leg_plane_normal_right": motion.features.leg_plane_normal_right,
                    "ankle_twist_left_rad": motion.features.ankle_twist_left_rad,
                    "ankle_twist_right_rad": motion.features.ankle_twist_right_rad,
                    "com_to_left_ankle_m": motion.features.com_to_left_ankle_m,
                    "com_to_right_ankle_m": motion.features.com_to_right_ankle_m,
                },
                "operator_com_position_m": motion.operator_com_in_world_m,
            }
        )
        if motion.walker_timing_s is not None:
            # The walker's swing timing: its own, or the operator's rhythm (the compensation).
            record["walker_timing_s"] = motion.walker_timing_s
    if input_status is not None and input_status.fallback_weight > 0:
        # Absent on the operator (weight 0), so runs that never lose input are unchanged.
        record["input_fallback_weight"] = input_status.fallback_weight
    if loop.last_output is not None:
        record["torque_terms_norm_nm"] = {
            name: vector_norm(term) for name, term in loop.last_output.terms.items()
        }
        # Each ankle's joint torque, in its foot's frame (x forward, y up, z sideways): what
        # the timeline weighs against the sole under the foot's load.
        record["ankle_torques_in_foot_nm"] = {
            side: loop.last_output.torques_by_joint[f"{side}_ankle"] for side in ("left", "right")
        }
        # Only joints asking for more than their limit (requested / limit): usually none.
        over = torque_over_limit(loop.last_output.total, model)
        if over:
            record["torque_over_limit"] = over
    return record


def _bound_events(loop: ControlLoop) -> list[dict[str, Any]]:
    """The §6.4 bound events of this tick: the slow terms' (eq 24) and those of the PID step
    the tick fell on (the ankle flip bound, eq 26-27, is applied every PID step; sampling it
    at the tick keeps one record per tick while it binds)."""
    events = [*(loop.last_slow.events if loop.last_slow else ())]
    events += [*(loop.last_output.events if loop.last_output else ())]
    return [
        {
            "time_s": e.time_s,
            "kind": e.kind,
            "where": e.where,
            "requested": e.requested,
            "limit": e.limit,
        }
        for e in events
    ]


def _pace(wall_start_s: float, simulated_s: float) -> None:
    ahead_s = simulated_s - (time.perf_counter() - wall_start_s)
    if ahead_s > 0:
        time.sleep(ahead_s)


def _write_operator_frames(recording: Recording, out_dir: Path, until_s: float) -> None:
    from styleteleop.capture.azure_kinect_json import write_azure_kinect_json

    consumed = tuple(f for f in recording.frames if f.timestamp_s <= until_s + 1e-9)
    if consumed:
        write_azure_kinect_json(
            dataclasses.replace(recording, frames=consumed), out_dir / "operator.k4a.json"
        )


SUMMARY_ROWS = (
    ("fell", "fell", "{}"),
    ("fall_time_s", "fall time", "{:.2f} s"),
    ("fall_count", "falls", "{}"),
    ("sync_delay_max_s", "sync delay max", "{:.3f} s"),
    ("sync_delay_mean_s", "sync delay mean", "{:.3f} s"),
    ("unmatched_transitions", "unmatched transitions", "{}"),
    ("com_lag_s", "COM lag", "{:.3f} s"),
    ("mpjpe_local_mm", "MPJPE local", "{:.1f} mm"),
    ("mpjpe_global_mm", "MPJPE global", "{:.1f} mm"),
    ("realtime_factor", "real-time factor", "{:.2f}"),
    ("physics_realtime_factor", "raw physics factor", "{:.2f}"),
    ("duration_s", "simulated", "{:.2f} s"),
)


def format_run_summary(metrics: dict[str, Any]) -> str:
    """The short summary `styleteleop run` prints."""
    lines = []
    for key, label, pattern in SUMMARY_ROWS:
        value = metrics.get(key)
        shown = (
            "-"
            if value is None or (isinstance(value, float) and not np.isfinite(value))
            else pattern.format(value)
        )
        lines.append(f"{label:<22} {shown}")
    return "\n".join(lines)
