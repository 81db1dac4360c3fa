"""The rate contract between the physics (600 Hz) and the controller (133 Hz), paper §7.1.

600/133 is not an integer. A control tick falls on physics step ``n`` (n = 0, 1, ...) when
``floor(n * control_hz / physics_hz)`` increments, i.e. tick ``k`` falls on step
``ceil(k * physics_hz / control_hz)``: ticks are 4 or 5 steps apart and exactly 133 fall in
every 600 steps (one simulated second). Torques computed at a tick are held and re-sent on
every physics step until the next tick. No wall-clock time is involved.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class RateClock:
    """Maps physics steps to control ticks (both counted from 0)."""

    physics_hz: int = 600
    control_hz: int = 133

    def __post_init__(self) -> None:
        if self.physics_hz <= 0 or self.control_hz <= 0:
            raise ValueError(
                f"rates must be positive, got physics {self.physics_hz} Hz, "
                f"control {self.control_hz} Hz"
            )
        if self.control_hz > self.physics_hz:
            raise ValueError(
                f"control rate {self.control_hz} Hz exceeds physics rate {self.physics_hz} Hz: "
                "a control tick must fall on a physics step"
            )
        # The contract: every simulated second holds exactly control_hz ticks.
        ticks = sum(self.is_control_step(n) for n in range(self.physics_hz))
        if ticks != self.control_hz:
            raise ValueError(
                f"{ticks} control ticks per {self.physics_hz} physics steps, "
                f"expected {self.control_hz}"
            )

    @property
    def physics_timestep_s(self) -> float:
        """Duration of one physics step [s]."""
        return 1.0 / self.physics_hz

    def is_control_step(self, physics_step: int) -> bool:
        """True when a control tick falls on this physics step."""
        return (physics_step * self.control_hz) // self.physics_hz > (
            (physics_step - 1) * self.control_hz
        ) // self.physics_hz

    def tick_of_step(self, physics_step: int) -> int:
        """Index of the latest control tick at or before this physics step."""
        return (physics_step * self.control_hz) // self.physics_hz

    def step_of_tick(self, tick: int) -> int:
        """Physics step on which control tick ``tick`` falls: ceil(tick * physics / control)."""
        return -((-tick * self.physics_hz) // self.control_hz)
