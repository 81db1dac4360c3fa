"""Sync delay (paper §7.4.1): how late the character's contacts follow the operator's stance.

For each stance transition of the operator (from the stance FSM on the operator's feet), the
delay is the time until the character's actual contact state reaches the same new state. The
paper reports the maximum (0.172 s with compensation, 0.798 s without).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import numpy as np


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


def sync_delays(
    times_s: np.ndarray,
    operator_states: Sequence[Hashable],
    character_states: Sequence[Hashable],
    max_delay_s: float = 1.0,
) -> SyncDelays:
    """Sync delay of every operator stance transition, both timelines on the same time grid.

    A transition of the operator to state S at time t is matched at the first sample at or
    after t where the character is in S (0 when it already was: early contact), searched
    until ``max_delay_s`` after t; later than that it counts as unmatched.
    """
    times_s = np.asarray(times_s, dtype=float)
    if not (len(times_s) == len(operator_states) == len(character_states)):
        raise ValueError("times and both state timelines must have the same length")
    character = np.asarray([str(state) for state in character_states])
    transitions = state_transitions(times_s, operator_states)
    delays = np.full(len(transitions), np.nan)
    for index, (time_s, new_state) in enumerate(transitions):
        window = (times_s >= time_s) & (times_s <= time_s + max_delay_s)
        hits = np.flatnonzero(window & (character == str(new_state)))
        if hits.size:
            delays[index] = times_s[hits[0]] - time_s
    return SyncDelays(
        transition_times_s=np.array([time for time, _ in transitions]),
        delays_s=delays,
        unmatched=int(np.isnan(delays).sum()),
    )
