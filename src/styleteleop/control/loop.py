"""The control loop at the rate contract: slow terms per control tick, PID per PID step.

Per physics step ``n``: if a control tick falls on it (RateClock), the full state is read
and the controller's slow terms updated; if the PID steps on it (every physics step when
``pid_rate_hz`` equals the physics rate, every control tick when it equals the control
rate), the joint positions are read and the torques recomputed and held; the held torques
are re-sent and the world stepped. The loop drives the character only through its torque
commands.
"""

from __future__ import annotations

from collections.abc import Callable

from styleteleop.control.controller import BalanceController, ControlOutput, SlowTerms
from styleteleop.control.targets import ControlTargets
from styleteleop.sim.character import Character, CharacterState
from styleteleop.sim.clock import RateClock
from styleteleop.sim.world import World


class ControlLoop:
    """One controller driving one character in one world, one physics step per ``step``."""

    def __init__(
        self,
        world: World,
        character: Character,
        controller: BalanceController,
        clock: RateClock | None = None,
    ) -> None:
        self.world, self.character, self.controller = world, character, controller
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
        state = None
        if self.clock.is_control_step(self.step_index):
            state = self.character.read_state()
            tick_targets = targets(state) if callable(targets) else targets
            self.last_slow = self.controller.update(state, tick_targets)
        if self._pid_every_step or state is not None:
            self.last_output = self.controller.torques(
                self.character.read_joint_positions(), self.world.time_s
            )
            self.character.command_torques(self.last_output.torques_by_joint)
        self.character.send_held_torques()
        self.world.step()
        self.step_index += 1
        return state
