"""Operator sources the loop asks for frames, tick by tick: the interface and its trivial case.

A recording is known in advance; an online source (a live camera, or the reactive virtual
operator of `capture.reactive_operator`) produces its next frames only when the loop gets
there, and may look at the character as a person watching the screen would. The loop calls
``frames_until(time_s, state)`` once per control tick with the state it just read; the source
returns the frames captured since the last call, timestamps <= ``time_s``, in order.
"""

from __future__ import annotations

from typing import Protocol

from styleteleop.capture.frame import OperatorFrame, Recording
from styleteleop.sim.character import CharacterState

# A frame stamped t is available at the first tick at or after t (teleop.py's contract);
# the tolerance keeps a frame stamped exactly on a tick from slipping to the next one.
TICK_TOLERANCE_S = 1e-9


class OperatorSource(Protocol):
    """What the loop needs from an operator source."""

    @property
    def recording(self) -> Recording:
        """The frames produced so far (at least the first), with the source's name, format
        and metadata: what the processing stage is set up for and what the run folder keeps."""
        ...

    @property
    def end_time_s(self) -> float | None:
        """Timestamp [s] of the last frame the source will ever give; None when open-ended."""
        ...

    def frames_until(self, time_s: float, state: CharacterState) -> tuple[OperatorFrame, ...]:
        """The frames stamped <= ``time_s`` not returned yet, given the character's state."""
        ...


class RecordingSource:
    """A recording played as a source: its frames by timestamp, blind to the character."""

    def __init__(self, recording: Recording) -> None:
        if not recording.frames:
            raise ValueError(f"{recording.source}: a recording without frames")
        self._recording = recording
        self._next = 0

    @property
    def recording(self) -> Recording:
        return self._recording

    @property
    def end_time_s(self) -> float:
        return self._recording.frames[-1].timestamp_s

    def frames_until(self, time_s: float, state: CharacterState) -> tuple[OperatorFrame, ...]:
        frames = self._recording.frames
        first = self._next
        while (
            self._next < len(frames) and frames[self._next].timestamp_s <= time_s + TICK_TOLERANCE_S
        ):
            self._next += 1
        return frames[first : self._next]
