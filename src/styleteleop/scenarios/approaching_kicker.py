"""The kick-ball scenario's operator: walks towards the ball while watching the character, and
kicks when the character's foot will meet it (paper §7.4.4, Figure 15).

The paper's operator watched the screen: they walked until the character was at the ball,
then kicked. The character walks at a fraction of the operator's pace (README, "The two
methods"), so a recording that kicks where the operator's own walk would have brought it
kicks the air 1-2 m short. This operator plays a recorded walk and, at each of its chances,
predicts where the character's kicking toe would meet the ground-level ball if the kick started
after a human reaction time: the character's COM then (its COM now plus its velocity over the
reaction time) plus the character's own reach, the toe's strike point from the COM at a kick's
start (`KickReach`, in the character's heading frame), measured on a practice kick without a
ball, as a person learns it by trying.

The chances are the points of the walk's strides where the practice cut its walk for the kick
(`StridePoint`, `times_at_stride_point`): the same time after the same change of the
operator's stance. A kick started elsewhere in the stride is another kick: in session 18 the
not-confident walk's practice kick, cut at 1.6, 1.8, 2.0, ... 3.0 s, fell before its end at
two of those cuts and did not strike at one; in session 17 an approach that could kick at any
tick sent its toe 0.34 m from the ball's centre it was aimed at. The operator kicks at the
chance whose predicted strike is nearest the ball's centre (`kicks_at_this_chance`: the toe
rises at about 45 degrees, so its path still meets a 0.11 m ball when it crosses the centre's
height up to about 0.16 m short of it), else takes another stride.

The kick is aimed: turned (at most `MAX_AIM_RAD`) so that the reach's strike lies on the ball's
line (`aim_turn_rad`); a recorded walk cannot steer the character, whose sideways position its
own steps set. The walk is cut where the kick starts and the kick recording is chained on,
turned by the aim (`chain_recordings`), then held still. A walk that ends first kicks where it
ends.

What it sees is the screen's: the character's COM, its velocity and its root's heading.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from styleteleop.capture.frame import OperatorFrame, Recording
from styleteleop.capture.online import TICK_TOLERANCE_S
from styleteleop.motion.stage import operator_foot_heights_m
from styleteleop.motion.stance import (
    StanceConfig,
    StanceState,
    operator_stance_state_with_hysteresis,
)
from styleteleop.motion.walker_legs import forward_speed_m_per_s
from styleteleop.scenarios.recording_chain import chain_recordings, hold_last_frame
from styleteleop.sim.character import CharacterState, root_heading_rad

# How far a person turns a kick towards a ball off its line [rad]: a first choice (30 deg).
MAX_AIM_RAD = math.radians(30.0)


@dataclass(frozen=True)
class KickReach:
    """The character's kick, seen from its COM at the kick's start: the kicking toe's strike
    point [m, the heading frame then: x forward, y left] and how long after the start it comes
    [s]."""

    strike_from_com_in_heading_m: tuple[float, float]
    delay_s: float


@dataclass(frozen=True)
class KickDecision:
    """When the operator saw the character in reach [s of the recording], when its kick starts
    [s], why (``"in reach"`` or ``"walk ended"``) and the aim [rad, counter-clockwise]."""

    seen_at_s: float
    starts_at_s: float
    reason: str
    turn_rad: float

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class StridePoint:
    """A point of an operator's stride: ``since_entry_s`` [s] after it went from ``previous``
    into ``state`` (section 5.1's annotation; ``previous`` None: the recording began in it)."""

    previous: StanceState | None
    state: StanceState
    since_entry_s: float


def operator_stance_changes(
    recording: Recording, config: StanceConfig | None = None
) -> list[tuple[float, StanceState]]:
    """(time [s], state) at the first frame and at every change of the operator's stance
    state: the motion stage's annotation (`operator_stance_state_with_hysteresis` on the ankle
    heights, ``config`` or the default `StanceConfig`), on the recording's own frames."""
    config = config or StanceConfig()
    changes: list[tuple[float, StanceState]] = []
    state = StanceState.DOUBLE_STANCE
    for frame in recording.frames:
        state = operator_stance_state_with_hysteresis(
            *operator_foot_heights_m(frame.positions_in_world_m), state, config
        )
        if not changes or state is not changes[-1][1]:
            changes.append((frame.timestamp_s, state))
    return changes


def stride_point_at(changes: list[tuple[float, StanceState]], time_s: float) -> StridePoint:
    """Where in its stride the operator of `operator_stance_changes` is at ``time_s``."""
    k = max(i for i, (t, _) in enumerate(changes) if t <= time_s + TICK_TOLERANCE_S)
    previous = changes[k - 1][1] if k > 0 else None
    return StridePoint(previous, changes[k][1], max(time_s - changes[k][0], 0.0))


def times_at_stride_point(
    changes: list[tuple[float, StanceState]], point: StridePoint
) -> np.ndarray:
    """Every time [s] the operator is at ``point`` of its stride: each entry into its state
    from its previous one, plus its time since entry, if that state lasts that long (a
    recording's last state is taken to last)."""
    times = []
    for k, (entered_s, state) in enumerate(changes):
        previous = changes[k - 1][1] if k > 0 else None
        lasts_s = changes[k + 1][0] - entered_s if k + 1 < len(changes) else math.inf
        if (previous, state) == (point.previous, point.state) and (point.since_entry_s <= lasts_s):
            times.append(entered_s + point.since_entry_s)
    return np.array(times)


def heading_rotation_2d(heading_rad: float) -> np.ndarray:
    """The 2x2 rotation from a heading frame (x along ``heading_rad``) to the world's."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return np.array([[c, -s], [s, c]])


def aim_turn_rad(
    reach: KickReach, ball_sideways_from_com_m: float, max_turn_rad: float = MAX_AIM_RAD
) -> float:
    """The turn theta [rad, within +-``max_turn_rad``] of the reach (x, y) = rho (cos phi,
    sin phi) about the COM that puts its strike ``ball_sideways_from_com_m`` to the left:
    rho sin(theta + phi) = that offset (clipped to +-rho)."""
    x, y = reach.strike_from_com_in_heading_m
    rho, phi = math.hypot(x, y), math.atan2(y, x)
    if rho == 0:
        return 0.0
    theta = math.asin(min(max(ball_sideways_from_com_m / rho, -1.0), 1.0)) - phi
    return min(max(theta, -max_turn_rad), max_turn_rad)


def com_after_reaction_in_world_m(
    com_in_world_m: np.ndarray, com_velocity_in_world_m_per_s: np.ndarray, reaction_time_s: float
) -> np.ndarray:
    """The character's COM [m, world, horizontal] once the operator's reaction time is over:
    moved on at its velocity."""
    return (
        np.asarray(com_in_world_m)[:2]
        + reaction_time_s * np.asarray(com_velocity_in_world_m_per_s)[:2]
    )


def predicted_strike_in_world_m(
    com_in_world_m: np.ndarray, heading_rad: float, reach: KickReach, turn_rad: float = 0.0
) -> np.ndarray:
    """Where the character's toe would strike [m, world, horizontal] in a kick started with its
    COM at ``com_in_world_m``: the reach turned by its heading and the aim ``turn_rad``."""
    return np.asarray(com_in_world_m)[:2] + heading_rotation_2d(
        heading_rad + turn_rad
    ) @ np.asarray(reach.strike_from_com_in_heading_m)


def gap_to_ball_m(
    strike_in_world_m: np.ndarray, ball_centre_in_world_m: np.ndarray, heading_rad: float
) -> float:
    """How far [m] the ball's centre is beyond the strike point along the heading (negative:
    the strike is past it)."""
    forward = heading_rotation_2d(heading_rad)[:, 0]
    return float((np.asarray(ball_centre_in_world_m)[:2] - np.asarray(strike_in_world_m)) @ forward)


def kicks_at_this_chance(gap_m: float, travel_to_next_chance_m: float) -> bool:
    """Whether a kick now strikes nearer the ball's centre than one at the next chance: the
    ``gap_m`` left (`gap_to_ball_m`) is at most half the way [m] the character goes on before
    that chance (0 when there is none: then only a strike at or past the centre)."""
    return gap_m <= 0.5 * max(travel_to_next_chance_m, 0.0)


class ApproachingKicker:
    """An online operator source (`capture.online.OperatorSource`): a walk, then a kick when
    the character is in reach of the ball at one of the chances ``kick_starts_s`` [s of the
    walk] (module docstring), then standing still until ``end_s``."""

    def __init__(
        self,
        walk: Recording,
        kick: Recording,
        ball_centre_in_world_m: np.ndarray,
        reach: KickReach,
        kick_starts_s: np.ndarray,
        reaction_time_s: float,
        blend_s: float,
        end_s: float,
    ) -> None:
        self._kick, self._blend_s, self._end_s = kick, blend_s, end_s
        self._starts_s = np.sort(np.asarray(kick_starts_s, dtype=float))
        self._next_start = 0
        self._ball = np.asarray(ball_centre_in_world_m, dtype=float)
        self._reach, self._reaction_s = reach, reaction_time_s
        # The walk as every chain of it carries it (orientations kept only if the kick's
        # reader is the walk's), so cutting it later changes no frame already handed over.
        full = chain_recordings(walk, kick, blend_s)
        self._walk = Recording(
            walk.source,
            full.format,
            full.frames[: len(walk.frames)],
            walk.body_id,
            walk.body_ids,
            dict(walk.metadata),
        )
        self._frames: tuple[OperatorFrame, ...] = self._walk.frames
        self._chain_metadata: dict[str, Any] = {}
        self.decision: KickDecision | None = None
        self._handed_over = 0

    @property
    def recording(self) -> Recording:
        metadata = dict(self._walk.metadata)
        metadata.update(self._chain_metadata)
        if self.decision is not None:
            metadata["kick_decision"] = self.decision.to_dict()
        return Recording(
            f"{self._walk.source} then {self._kick.source}, when in reach",
            self._walk.format,
            self._frames[: max(self._handed_over, 1)],
            self._walk.body_id,
            self._walk.body_ids,
            metadata,
        )

    @property
    def end_time_s(self) -> None:
        return None

    def frames_until(self, time_s: float, state: CharacterState) -> tuple[OperatorFrame, ...]:
        """Watch the character at ``time_s`` (until the kick is decided), then hand over the
        frames due by then."""
        if self.decision is None:
            self._watch(time_s, state)
        first = self._handed_over
        frames = self._frames
        while (
            self._handed_over < len(frames)
            and frames[self._handed_over].timestamp_s <= time_s + TICK_TOLERANCE_S
        ):
            self._handed_over += 1
        return frames[first : self._handed_over]

    def _watch(self, time_s: float, state: CharacterState) -> None:
        start_s = time_s + self._reaction_s
        due = self._starts_s[self._next_start :]
        if due.size and start_s >= due[0] - TICK_TOLERANCE_S:
            # This stride's chance: kick after the reaction time, or step on to the next.
            self._next_start += int(np.sum(due <= start_s + TICK_TOLERANCE_S))
            turn, strike, heading = self._aim(state)
            later = self._starts_s[self._next_start :]
            forward_speed = forward_speed_m_per_s(heading, state.com_velocity_in_world_m_per_s)
            travel_m = forward_speed * (later[0] - start_s) if later.size else 0.0
            if kicks_at_this_chance(gap_to_ball_m(strike, self._ball, heading), travel_m):
                self._decide(KickDecision(time_s, start_s, "in reach", turn))
                return
        walk_end_s = self._walk.frames[-1].timestamp_s
        if start_s >= walk_end_s - TICK_TOLERANCE_S:
            self._decide(KickDecision(time_s, walk_end_s, "walk ended", self._aim(state)[0]))

    def _aim(self, state: CharacterState) -> tuple[float, np.ndarray, float]:
        """The aim [rad], the strike it predicts [m, world] and the character's heading [rad]
        for a kick started after the reaction time."""
        heading = root_heading_rad(state.root_orientation_in_world_xyzw)
        com_then = com_after_reaction_in_world_m(
            state.com_position_in_world_m, state.com_velocity_in_world_m_per_s, self._reaction_s
        )
        sideways = float((heading_rotation_2d(heading).T @ (self._ball[:2] - com_then))[1])
        turn = aim_turn_rad(self._reach, sideways)
        return turn, predicted_strike_in_world_m(com_then, heading, self._reach, turn), heading

    def _decide(self, decision: KickDecision) -> None:
        """The walk cut before the kick's start, the kick chained on, the last frame held up to
        ``end_s``; frames already handed over are the walk's and stay as they were."""
        self.decision = decision
        walk = self._walk.frames
        cut = max(
            sum(frame.timestamp_s < decision.starts_at_s for frame in walk), self._handed_over, 1
        )
        walked = Recording(
            self._walk.source, self._walk.format, walk[:cut], metadata=dict(self._walk.metadata)
        )
        chained = chain_recordings(walked, self._kick, self._blend_s, turn_rad=decision.turn_rad)
        held = hold_last_frame(chained, max(self._end_s - chained.frames[-1].timestamp_s, 0.0))
        self._frames = held.frames
        self._chain_metadata = {"chain": chained.metadata["chain"]}
