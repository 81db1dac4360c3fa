"""The control loop at the rate contract: slow terms per control tick, PID per PID step.

Per physics step ``n``: if a control tick falls on it (RateClock), the full state is read
and the controller's slow terms updated; if the PID steps on it (every physics step when
``pid_rate_hz`` equals the physics rate, every control tick when it equals the control
rate), the joint positions are read and the torques recomputed and held; the held torques
are re-sent and the world stepped. The loop drives the character only through its torque
commands.

An optional ``StageTimer`` (the speed bench's) splits each control tick's wall time by
stage; without one the loop pays one ``is None`` test per stage.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from styleteleop.control.controller import BalanceController, ControlOutput, SlowTerms
from styleteleop.control.targets import ControlTargets
from styleteleop.sim.character import Character, CharacterState
from styleteleop.sim.clock import RateClock
from styleteleop.sim.world import World


class StageTimer:
    """Wall time [s] per stage per control tick, by laps of ``time.perf_counter``.

    ``lap(stage)`` charges the time since the previous lap (or ``mark``) to ``stage``;
    ``begin_tick`` closes the running control tick. A tick spans its control step and the
    physics steps up to the next one, so its PID and physics times sum over 4 or 5 steps.
    """

    def __init__(self) -> None:
        self._closed_ticks: list[dict[str, float]] = []
        self._tick: dict[str, float] | None = None
        self._mark_s = time.perf_counter()

    def mark(self) -> None:
        """Start timing here: what ran since the last lap is charged to no stage."""
        self._mark_s = time.perf_counter()

    def lap(self, stage: str) -> None:
        """Charge the time since the last lap or mark to ``stage`` in the running tick."""
        now_s = time.perf_counter()
        if self._tick is not None:
            self._tick[stage] = self._tick.get(stage, 0.0) + (now_s - self._mark_s)
        self._mark_s = now_s

    def begin_tick(self) -> None:
        """Close the running control tick (if any) and open the next one."""
        if self._tick is not None:
            self._closed_ticks.append(self._tick)
        self._tick = {}

    @property
    def ticks(self) -> list[dict[str, float]]:
        """Every control tick so far, the running one last: stage name -> wall time [s]."""
        return self._closed_ticks + ([self._tick] if self._tick is not None else [])


class ControlLoop:
    """One controller driving one character in one world, one physics step per ``step``."""

    def __init__(
        self,
        world: World,
        character: Character,
        controller: BalanceController,
        clock: RateClock | None = None,
        timer: StageTimer | None = None,
    ) -> None:
        self.world, self.character, self.controller = world, character, controller
        self.timer = timer
        self.clock = clock or RateClock()
        if abs(world.config.timestep_s * self.clock.physics_hz - 1.0) > 1e-9:
            raise ValueError(
                f"world timestep {world.config.timestep_s} s is not 1/{self.clock.physics_hz} Hz"
            )
        pid_hz = controller.config.pid_rate_hz
        if pid_hz not in (self.clock.physics_hz, self.clock.control_hz):
            raise ValueError(
                f"pid_rate_hz {pid_hz} must be the physics rate {self.clock.physics_hz} Hz "
                f"or the control rate {self.clock.control_hz} Hz"
            )
        self._pid_every_step = pid_hz == self.clock.physics_hz
        self._root_motion_every_step = controller.needs_root_motion
        self.step_index = 0
        self.last_slow: SlowTerms | None = None
        self.last_output: ControlOutput | None = None

    def step(
        self, targets: ControlTargets | Callable[[CharacterState], ControlTargets]
    ) -> CharacterState | None:
        """One physics step; returns the state read when a control tick fell on it.

        ``targets`` is either fixed targets or a function of the tick's state (the motion
        stage), called once per control tick with the state just read.
        """
        timer = self.timer
        if timer is not None:
            timer.mark()
        state = None
        if self.clock.is_control_step(self.step_index):
            if timer is not None:
                timer.begin_tick()
            state = self.character.read_state()
            if timer is not None:
                timer.lap("state_read")
            tick_targets = targets(state) if callable(targets) else targets
            if timer is not None:
                timer.lap("motion")  # a callable's own laps take its earlier stages
            self.last_slow = self.controller.update(state, tick_targets)
            if timer is not None:
                timer.lap("control_slow")
        if self._pid_every_step or state is not None:
            self.last_output = self.controller.torques(
                self.character.read_joint_positions(),
                self.world.time_s,
                self.character.read_root_motion() if self._root_motion_every_step else None,
            )
            self.character.command_torques(self.last_output.torques_by_joint)
        self.character.send_held_torques()
        if timer is not None:
            timer.lap("control_pid")
        self.world.step()
        if timer is not None:
            timer.lap("physics")
        self.step_index += 1
        return state
