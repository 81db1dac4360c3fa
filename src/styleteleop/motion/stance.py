"""Section 5.1: motion states (LS, RS, DS) and the transitions between them.

The operator's state comes from the difference of the two foot heights (a threshold); the
character's state follows it with the paper's contact rules, against the character's real
foot contacts:
- early contact: the character's swing foot lands while the operator is still in single
  stance: go to DS at once;
- late contact: the operator's swing foot has landed but the character's has not: stay in the
  single stance and keep the current reference pose until the character's foot touches down.

Where the paper is silent (stated here and in the README):
- Release of a kept reference: on the character's contact (the paper's rule), or after
  `max_reference_hold_s`, when the FSM gives up waiting and goes to DS so the character
  follows the operator again (a foot that cannot reach the ground must not freeze the pose).
- Early contact counts only once the swing foot has left the ground in this single stance:
  at the instant of lift-off the foot is still down, which is not a landing.
- After an early landing the FSM stays in DS until the operator starts a new single stance
  (an operator state change), instead of lifting the landed foot again.
- Hysteresis: the operator enters single stance when the height difference exceeds the
  threshold (the paper's rule) and returns to DS only below threshold - hysteresis, so a
  difference hovering at the threshold does not chatter.
- One transition per update: from a held single stance to the other one passes through DS
  for one control tick.
- Weight shift before lift-off: from DS the character enters the operator's single stance
  only once its weight has shifted onto the coming stance foot, a distance the motion stage
  measures (`MotionConfig.lift_off_criterion`: by default how far the capture point is from
  being over that foot) within `weight_shift_tolerance_m`, or after `max_weight_shift_s`. Until then it stays in DS (both feet carry it)
  and `shifting_to` names the coming stance, so the motion stage can move the COM target onto
  that ankle. The paper lifts the swing foot at once; a human shifts their weight first, and
  a character lifted off a foot with its COM between the feet falls sideways (measured: the
  walk clip starts in right stance with the COM 0.085 m from the right ankle; the left foot
  lifts, the right one slides 0.19 m in 0.42 s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

import numpy as np

from styleteleop.motion.geometry import Side


class StanceState(Enum):
    """Section 5.1's three states, named by the foot (or feet) on the ground."""

    LEFT_STANCE = "LS"
    RIGHT_STANCE = "RS"
    DOUBLE_STANCE = "DS"

    @property
    def swing_side(self) -> Side | None:
        """The foot in the air in single stance; None in DS."""
        if self is StanceState.LEFT_STANCE:
            return Side.RIGHT
        if self is StanceState.RIGHT_STANCE:
            return Side.LEFT
        return None

    def in_contact(self, side: Side) -> bool:
        """Whether this state puts the `side` foot on the ground."""
        return self.swing_side is not side


@dataclass(frozen=True)
class StanceConfig:
    """Section 5.1 parameters.

    Attributes:
        height_threshold_m: the ankle-height difference [m] above which the operator is in
            single stance. 0.03 m, measured on the three shared Bandai walks
            (tests/motion/measure_foot_heights.py): with the 0.01 m hysteresis it gives one
            state change per lift-off and landing (28, 30, 31 changes for 13, 13, 15 swings)
            and 32-38 % DS; 0.02 m gives 23 % DS (nearer human gait) on clean mocap but
            leaves only ~1 cm above Kinect ankle jitter; 0.05 m gives 45-52 % DS, i.e. late
            lift-offs and early landings.
        hysteresis_m: the operator returns to DS only when the difference falls below
            height_threshold_m - hysteresis_m [m]; 0 is the paper's plain threshold (at
            0.02 m it chatters on the proud walk: 40 changes for 13 swings, 30 with 0.01 m).
        max_reference_hold_s: the longest a late contact keeps the reference pose [s] before
            the FSM goes to DS anyway. 0.15 s (session 3; 0.5 s before): a swing foot that
            has not landed by then hovers a few centimetres up and is put down by
            `MotionConfig.late_contact`, and a longer hold let the operator's next single
            stance start before the character's double stance (clip:walk 5 s, 3 heights x
            seeds 0-2, measured with an earlier capture-point criterion and the sole-bounded
            ankle: mean fall 2.05 s with 0.15 s, 1.92 s with 0.5 s; within the seed scatter).
        weight_shift_tolerance_m: the distance [m] of the weight from the coming stance foot
            (`MotionConfig.lift_off_criterion`) under which the weight shift is done and the
            swing foot may lift.
        max_weight_shift_s: the longest a weight shift may delay a lift-off [s]; 0 lifts
            the swing foot at once (the paper). 0.4 s, with the capture-point lift-off
            (`MotionConfig.lift_off_criterion`) that ends most shifts well before it: a
            walking single stance lasts 0.4-0.6 s, and session 2's 0.8 s (chosen when the
            shift waited for the COM itself over the ankle) outlasted it, so the character
            stayed in double stance while the operator walked.
    """

    height_threshold_m: float = 0.03
    hysteresis_m: float = 0.01
    max_reference_hold_s: float = 0.15
    weight_shift_tolerance_m: float = 0.03
    max_weight_shift_s: float = 0.4

    def __post_init__(self) -> None:
        if not (np.isfinite(self.height_threshold_m) and self.height_threshold_m > 0):
            raise ValueError(f"height_threshold_m must be positive, got {self.height_threshold_m}")
        if not (0 <= self.hysteresis_m < self.height_threshold_m):
            raise ValueError(
                f"hysteresis_m must be in [0, height_threshold_m={self.height_threshold_m}), "
                f"got {self.hysteresis_m}"
            )
        if not (np.isfinite(self.max_reference_hold_s) and self.max_reference_hold_s > 0):
            raise ValueError(
                f"max_reference_hold_s must be positive, got {self.max_reference_hold_s}"
            )
        if not (np.isfinite(self.weight_shift_tolerance_m) and self.weight_shift_tolerance_m > 0):
            raise ValueError(
                f"weight_shift_tolerance_m must be positive, got {self.weight_shift_tolerance_m}"
            )
        if not (np.isfinite(self.max_weight_shift_s) and self.max_weight_shift_s >= 0):
            raise ValueError(f"max_weight_shift_s must be >= 0, got {self.max_weight_shift_s}")


def operator_stance_state(
    left_foot_height_m: float, right_foot_height_m: float, height_threshold_m: float
) -> StanceState:
    """Section 5.1's annotation: DS within the threshold, else the lower foot is the stance."""
    left_minus_right_m = left_foot_height_m - right_foot_height_m
    if abs(left_minus_right_m) <= height_threshold_m:
        return StanceState.DOUBLE_STANCE
    if left_minus_right_m > 0:
        return StanceState.RIGHT_STANCE
    return StanceState.LEFT_STANCE


def operator_stance_state_with_hysteresis(
    left_foot_height_m: float,
    right_foot_height_m: float,
    previous: StanceState,
    config: StanceConfig,
) -> StanceState:
    """`operator_stance_state`, except a single stance lasts until the difference falls
    below height_threshold_m - hysteresis_m (or crosses the threshold the other way)."""
    plain = operator_stance_state(
        left_foot_height_m, right_foot_height_m, config.height_threshold_m
    )
    if plain is not StanceState.DOUBLE_STANCE or previous is StanceState.DOUBLE_STANCE:
        return plain
    release_m = config.height_threshold_m - config.hysteresis_m
    left_minus_right_m = left_foot_height_m - right_foot_height_m
    still_raised = (
        left_minus_right_m > release_m
        if previous is StanceState.RIGHT_STANCE
        else -left_minus_right_m > release_m
    )
    return previous if still_raised else StanceState.DOUBLE_STANCE


class StanceStateMachine:
    """The character's stance state (section 5.1), updated once per control tick.

    Attributes (read after `update`):
        state: the character's current state.
        operator_state: the operator's state (with hysteresis).
        holding_reference: a late contact is keeping the reference pose: the caller must
            keep feeding the reference pose it used on the tick before the hold began.
        reference_hold_s: how long the current hold has lasted [s] (0 when not holding).
        released_by_timeout: this update ended a hold because it reached
            `max_reference_hold_s` (not because the character's foot landed).
        shifting_to: the single stance the character, still in DS, is shifting its weight
            towards (None when not shifting).
        weight_shift_timed_out: this update ended a weight shift because it reached
            `max_weight_shift_s` (not because the COM got over the stance ankle).
    """

    def __init__(
        self,
        config: StanceConfig,
        control_period_s: float,
        initial_state: StanceState = StanceState.DOUBLE_STANCE,
    ) -> None:
        if not (np.isfinite(control_period_s) and control_period_s > 0):
            raise ValueError(f"control_period_s must be positive, got {control_period_s}")
        self._config = config
        self._control_period_s = float(control_period_s)
        self.state = initial_state
        self.operator_state = StanceState.DOUBLE_STANCE
        self.holding_reference = False
        self.released_by_timeout = False
        self._hold_ticks = 0
        # An operator single stance not yet followed (it began while the character was busy).
        self._pending: StanceState | None = None
        self._swing_foot_lifted = False
        self.shifting_to: StanceState | None = None
        self.weight_shift_timed_out = False
        self._shift_ticks = 0

    @property
    def reference_hold_s(self) -> float:
        return self._hold_ticks * self._control_period_s

    @property
    def weight_shift_s(self) -> float:
        """How long the current weight shift has lasted [s] (0 when not shifting)."""
        return self._shift_ticks * self._control_period_s

    def update(
        self,
        operator_left_foot_height_m: float,
        operator_right_foot_height_m: float,
        character_left_contact: bool,
        character_right_contact: bool,
        weight_to_ankles_m: Callable[[], tuple[float, float]] | None = None,
    ) -> StanceState:
        """Advance one control tick; returns the character's state.

        ``weight_to_ankles_m``: gives how far [m] the character's weight still is from its
        (left, right) feet (`MotionConfig.lift_off_criterion`), for the weight shift; called
        only while a lift-off waits on it (most ticks need no such measure); None skips it.
        """
        operator_state = operator_stance_state_with_hysteresis(
            operator_left_foot_height_m,
            operator_right_foot_height_m,
            self.operator_state,
            self._config,
        )
        if operator_state is not self.operator_state:
            is_single = operator_state is not StanceState.DOUBLE_STANCE
            self._pending = operator_state if is_single else None
            self.operator_state = operator_state
        self.released_by_timeout = False
        self.weight_shift_timed_out = False

        swing_side = self.state.swing_side
        if swing_side is None:
            if self._pending is None:
                self._end_weight_shift()
            elif self._weight_shifted(self._pending, weight_to_ankles_m):
                self._enter_single_stance(self._pending)
            return self.state

        swing_contact = (
            character_left_contact if swing_side is Side.LEFT else character_right_contact
        )
        if not swing_contact:
            self._swing_foot_lifted = True
        if operator_state is self.state:
            # The operator is (again) in this stance: any hold is over and nothing is pending.
            self._pending = None
            self._end_hold()
            if swing_contact and self._swing_foot_lifted:  # early contact
                self._enter_double_stance()
        elif swing_contact:  # the operator landed and so has the character
            self._enter_double_stance()
        else:  # late contact: keep the reference until the foot lands, or give up
            self._hold_ticks += 1
            self.holding_reference = True
            if self.reference_hold_s > self._config.max_reference_hold_s:
                self._enter_double_stance()
                self.released_by_timeout = True
        return self.state

    def _weight_shifted(
        self, coming: StanceState, weight_to_ankles_m: Callable[[], tuple[float, float]] | None
    ) -> bool:
        """Whether the character may lift off into ``coming`` now; counts the shift's ticks."""
        if self._config.max_weight_shift_s == 0 or weight_to_ankles_m is None:
            return True
        if self.shifting_to is not coming:  # a new shift (or towards the other foot)
            self.shifting_to, self._shift_ticks = coming, 0
        left_m, right_m = weight_to_ankles_m()
        stance_distance_m = left_m if coming is StanceState.LEFT_STANCE else right_m
        if stance_distance_m <= self._config.weight_shift_tolerance_m:
            return True
        self._shift_ticks += 1
        if self.weight_shift_s > self._config.max_weight_shift_s:
            self.weight_shift_timed_out = True
            return True
        return False

    def _end_weight_shift(self) -> None:
        self.shifting_to = None
        self._shift_ticks = 0

    def _enter_single_stance(self, state: StanceState) -> None:
        self.state = state
        self._pending = None
        self._swing_foot_lifted = False
        self._end_weight_shift()

    def _enter_double_stance(self) -> None:
        self.state = StanceState.DOUBLE_STANCE
        self._end_hold()

    def _end_hold(self) -> None:
        self.holding_reference = False
        self._hold_ticks = 0
