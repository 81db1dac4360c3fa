"""The one error type for bad input: it names the file, the place in it, and the problem.

The CLI turns an `InputError` into a single line on stderr and exit status 2, with no
traceback. Everything else that goes wrong is a bug and is allowed to raise normally.
"""

from __future__ import annotations


class InputError(Exception):
    """Bad input from a user: a file, a source spec or an option.

    Attributes:
        source: the file path or source spec (``clip:walk``) that is wrong.
        place: where in it (``frame 12``, ``line 40``, ``joint_positions``); may be empty.
        problem: what is wrong, in words a user can act on.
    """

    def __init__(self, source: str, place: str, problem: str) -> None:
        self.source = str(source)
        self.place = place
        self.problem = problem
        super().__init__(str(self))

    def __reduce__(self) -> tuple[type[InputError], tuple[str, str, str]]:
        # Rebuilt from its three parts, so it crosses a process boundary (walk-grid workers).
        return (InputError, (self.source, self.place, self.problem))

    def __str__(self) -> str:
        if self.place:
            return f"{self.source}: {self.place}: {self.problem}"
        return f"{self.source}: {self.problem}"
