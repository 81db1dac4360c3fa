"""Ball hits scheduled during a run: what hits the character, when, from where, how hard.

A ball is an outside body: it is thrown by `World.throw_ball` (the only bodies the run ever
resets are balls, at their launch) and moves the character through contact only.

Directions name where the ball *goes* (its velocity), either in the world or in the
character's heading frame (x forward, y left, z up, turned with the root's yaw at launch).
The named directions say where the ball comes *from*, as `benchmarks/stand.py` does: "front"
is a ball coming from in front of the character, moving backwards along its heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.sim.character import Character, root_heading_rad
from styleteleop.sim.world import World

BALL_MASS_KG = 2.0
BALL_TARGET_LINK = "chest"
BALL_START_DISTANCE_M = 0.8  # World.throw_ball's default: the ball flies 0.8 m to the target
# ... or less for a slow ball: it is thrown from where it reaches the target within this long
# [s] (a 0.3 m/s ball from 0.8 m would fly 2.7 s, longer than a walk lasts before the hit).
MAX_FLIGHT_S = 0.5
DIRECTION_FRAMES = ("heading", "world")
# Where the ball comes from -> its velocity direction in the heading frame.
NAMED_DIRECTIONS_IN_HEADING = {
    "front": (-1.0, 0.0, 0.0),
    "back": (1.0, 0.0, 0.0),
    "left": (0.0, -1.0, 0.0),
    "right": (0.0, 1.0, 0.0),
}


@dataclass(frozen=True)
class BallHit:
    """One ball thrown at the character.

    Attributes:
        hit_time_s: run time [s] at which the ball nominally reaches its target; it is launched
            `start_distance_m / speed` earlier.
        direction: the ball's velocity direction (normalised here), in ``direction_frame``.
        direction_frame: ``"heading"`` (the character's yaw at launch) or ``"world"``.
        impulse_n_s: nominal impulse mass * speed [N s]; give this or ``speed_m_per_s``.
        speed_m_per_s: ball speed [m/s] at the target; give this or ``impulse_n_s``.
        mass_kg: ball mass [kg].
        target_link: the character link whose COM the ball is aimed at.
    """

    hit_time_s: float
    direction: tuple[float, float, float]
    direction_frame: str = "heading"
    impulse_n_s: float | None = None
    speed_m_per_s: float | None = None
    mass_kg: float = BALL_MASS_KG
    target_link: str = BALL_TARGET_LINK

    def __post_init__(self) -> None:
        direction = np.asarray(self.direction, dtype=float)
        if direction.shape != (3,) or not np.isfinite(direction).all():
            raise ValueError(f"BallHit.direction must be 3 finite numbers, got {self.direction}")
        norm = float(np.linalg.norm(direction))
        if norm == 0:
            raise ValueError("BallHit.direction must not be zero")
        object.__setattr__(self, "direction", tuple(float(v) for v in direction / norm))
        if self.direction_frame not in DIRECTION_FRAMES:
            raise ValueError(
                f"BallHit.direction_frame must be one of {DIRECTION_FRAMES}, "
                f"got {self.direction_frame!r}"
            )
        if (self.impulse_n_s is None) == (self.speed_m_per_s is None):
            raise ValueError("BallHit needs exactly one of impulse_n_s and speed_m_per_s")
        for name in ("impulse_n_s", "speed_m_per_s", "mass_kg"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"BallHit.{name} must be a finite number > 0, got {value}")
        if self.launch_time_s < 0:
            raise ValueError(
                f"BallHit at {self.hit_time_s} s: a {self.ball_speed_m_per_s:.2f} m/s ball is "
                f"launched {self.flight_time_s:.2f} s before its hit, before the run starts"
            )

    @classmethod
    def from_named(
        cls, hit_time_s: float, comes_from: str, impulse_n_s: float, **options: object
    ) -> BallHit:
        """A ball coming from ``front``/``back``/``left``/``right`` of the character."""
        if comes_from not in NAMED_DIRECTIONS_IN_HEADING:
            raise ValueError(
                f"unknown ball direction {comes_from!r}; the directions are: "
                f"{', '.join(NAMED_DIRECTIONS_IN_HEADING)}"
            )
        return cls(
            hit_time_s,
            NAMED_DIRECTIONS_IN_HEADING[comes_from],
            "heading",
            impulse_n_s=impulse_n_s,
            **options,
        )

    @property
    def ball_speed_m_per_s(self) -> float:
        if self.speed_m_per_s is not None:
            return self.speed_m_per_s
        return self.impulse_n_s / self.mass_kg

    @property
    def start_distance_m(self) -> float:
        """How far before the target the ball starts [m]: `BALL_START_DISTANCE_M`, or less
        for a ball that would fly longer than `MAX_FLIGHT_S`."""
        return min(BALL_START_DISTANCE_M, self.ball_speed_m_per_s * MAX_FLIGHT_S)

    @property
    def flight_time_s(self) -> float:
        return self.start_distance_m / self.ball_speed_m_per_s

    @property
    def launch_time_s(self) -> float:
        return self.hit_time_s - self.flight_time_s


def direction_in_world(hit: BallHit, root_orientation_in_world_xyzw: np.ndarray) -> np.ndarray:
    """The ball's velocity direction in the world: a heading-frame one turned by the yaw."""
    direction = np.asarray(hit.direction)
    if hit.direction_frame == "world":
        return direction
    yaw = root_heading_rad(root_orientation_in_world_xyzw)
    return Rotation.from_euler("z", yaw).apply(direction)


def aim_point_in_world_m(
    target_position_in_world_m: np.ndarray,
    target_velocity_in_world_m_per_s: np.ndarray,
    flight_time_s: float,
) -> np.ndarray:
    """Where the target link will be at the hit if it keeps its horizontal velocity."""
    lead = np.asarray(target_velocity_in_world_m_per_s, dtype=float) * flight_time_s
    lead[2] = 0.0  # aim at the current height: a walking chest bobs, it does not drift up
    return np.asarray(target_position_in_world_m, dtype=float) + lead


class BallSchedule:
    """The hits of a run not launched yet, in launch order."""

    def __init__(self, hits: tuple[BallHit, ...]) -> None:
        self._pending = sorted(hits, key=lambda hit: hit.launch_time_s)

    def due(self, time_s: float, timestep_s: float) -> list[BallHit]:
        """The hits to launch before the physics step starting at ``time_s``: those whose
        launch time is before the middle of that step (each is returned once)."""
        launched = []
        while self._pending and self._pending[0].launch_time_s < time_s + 0.5 * timestep_s:
            launched.append(self._pending.pop(0))
        return launched


def launch_ball(world: World, hit: BallHit, character: Character) -> dict[str, Any]:
    """Throw the ball of ``hit`` at the character as it is now; the event to record (the
    World's ``ball`` event plus the schedule's fields). Reads the character, never moves it."""
    state = character.read_state()
    target = character.model.link_index(hit.target_link)
    aim = aim_point_in_world_m(
        state.link_com_positions_in_world_m[target],
        state.link_com_velocities_in_world_m_per_s[target],
        hit.flight_time_s,
    )
    world.throw_ball(
        aim,
        direction_in_world(hit, state.root_orientation_in_world_xyzw),
        hit.ball_speed_m_per_s,
        hit.mass_kg,
        hit.start_distance_m,
    )
    event = world.events[-1]
    return {
        "time_s": event.time_s,
        "kind": event.kind,
        **event.details,
        "hit_time_s": hit.hit_time_s,
        "target_link": hit.target_link,
        "direction": list(hit.direction),
        "direction_frame": hit.direction_frame,
    }
