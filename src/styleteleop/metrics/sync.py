"""Sync delay (paper §7.4.1): how late the character's contacts follow the operator's stance.

For each stance transition of the operator (from the stance FSM on the operator's feet), the
delay is the time until the character's actual contact state reaches the same new state. The
paper reports the maximum (0.172 s with compensation, 0.798 s without).
"""

from __future__ import annotations

import itertools
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np

# A character transition up to this long before the operator's counts as early contact (the
# order of a human reaction time: the paper cites 200-250 ms).
EARLY_MATCH_S = 0.25


@dataclass(frozen=True)
class SyncDelays:
    """Per-transition delays [s] and the transitions the character never matched.

    Attributes:
        transition_times_s: when the operator changed state.
        delays_s: delay of each matched transition (same order, NaN where unmatched).
        unmatched: how many operator transitions the character never followed in time.
    """

    transition_times_s: np.ndarray
    delays_s: np.ndarray
    unmatched: int

    @property
    def max_s(self) -> float:
        matched = self.delays_s[np.isfinite(self.delays_s)]
        return float(matched.max()) if matched.size else float("nan")

    @property
    def mean_s(self) -> float:
        matched = self.delays_s[np.isfinite(self.delays_s)]
        return float(matched.mean()) if matched.size else float("nan")


def state_transitions(
    times_s: np.ndarray, states: Sequence[Hashable]
) -> list[tuple[float, Hashable]]:
    """(time, new state) for every change of state along a sampled timeline."""
    return [
        (float(times_s[k]), states[k]) for k in range(1, len(states)) if states[k] != states[k - 1]
    ]


def whole_stance_durations_s(
    times_s: np.ndarray, states: Sequence[Hashable]
) -> dict[Hashable, list[float]]:
    """How long [s] each whole stretch of a state lasted along a sampled timeline, per state:
    from the sample at which it began to the one at which the next began. The first and the
    last stretch are seen only in part and are left out."""
    changes = state_transitions(np.asarray(times_s, dtype=float), states)
    durations: dict[Hashable, list[float]] = {}
    for (start_s, state), (end_s, _) in itertools.pairwise(changes):
        durations.setdefault(state, []).append(end_s - start_s)
    return durations


def sync_delays(
    times_s: np.ndarray,
    operator_states: Sequence[Hashable],
    character_states: Sequence[Hashable],
    max_delay_s: float = 1.0,
    early_s: float = EARLY_MATCH_S,
) -> SyncDelays:
    """Sync delay of every operator stance transition, both timelines on the same time grid.

    An operator transition into state S at time t is matched by the character's first own
    transition into S within [t - ``early_s``, t + ``max_delay_s``] not already matched by an
    earlier operator transition; the delay is its time minus t, 0 when the character was early
    (the paper's early contact). A character that never makes the transition (it was in S all
    along, or gets there too late) leaves it unmatched: being in S without following the
    operator there is not synchrony.
    """
    times_s = np.asarray(times_s, dtype=float)
    if not (len(times_s) == len(operator_states) == len(character_states)):
        raise ValueError("times and both state timelines must have the same length")
    operator_transitions = state_transitions(times_s, operator_states)
    character_transitions = state_transitions(times_s, character_states)
    used = [False] * len(character_transitions)
    delays = np.full(len(operator_transitions), np.nan)
    for index, (time_s, new_state) in enumerate(operator_transitions):
        for candidate, (character_time_s, character_state) in enumerate(character_transitions):
            if used[candidate] or character_state != new_state:
                continue
            if time_s - early_s <= character_time_s <= time_s + max_delay_s:
                used[candidate] = True
                delays[index] = max(0.0, character_time_s - time_s)
                break
    return SyncDelays(
        transition_times_s=np.array([time for time, _ in operator_transitions]),
        delays_s=delays,
        unmatched=int(np.isnan(delays).sum()),
    )
