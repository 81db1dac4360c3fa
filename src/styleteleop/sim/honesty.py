"""Auditing physics honesty (DESIGN.md): which PyBullet calls moved a body other than by the
simulation's own forces, on which world, after how many steps, on which body.

The tests wrap PyBullet's functions with `PyBulletCallLog` around a run and then read what
was called on a world that had already stepped (a world being built may place its bodies).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Iterable
from typing import Any, NamedTuple

import pybullet

# Calls that move or hold a body by hand rather than by joint torques, gravity and contacts.
NON_PHYSICAL_CALLS = (
    "applyExternalForce",
    "applyExternalTorque",
    "createConstraint",
    "changeConstraint",
    "resetBasePositionAndOrientation",
    "resetBaseVelocity",
    "resetJointState",
    "resetJointStateMultiDof",
    "resetJointStatesMultiDof",
    "changeDynamics",
)
_BOOKKEEPING = ("connect", "stepSimulation", "loadURDF")


class Call(NamedTuple):
    """One recorded call: the physics steps its world had done, its arguments, and the URDF
    file of the body named by its first argument (None when that is not a loaded body)."""

    steps: int
    args: tuple
    kwargs: dict[str, Any]
    body_file: str | None


class PyBulletCallLog:
    """Wraps ``names`` of the ``pybullet`` module with ``patch(module, name, wrapper)`` (a
    pytest ``monkeypatch.setattr``) and logs their calls on worlds that have stepped since
    they connected, by name (`on_stepping_world`); ``steps`` counts every physics step."""

    def __init__(self, patch: Callable[[Any, str, Any], None], names: Iterable[str]) -> None:
        self.steps = 0
        self.on_stepping_world: dict[str, list[Call]] = defaultdict(list)
        self._client_steps: dict[int, int] = {}
        self._loaded: dict[tuple[int, int], str] = {}
        for name in dict.fromkeys((*names, *_BOOKKEEPING)):
            patch(pybullet, name, self._wrapped(name, getattr(pybullet, name)))

    def bodies_touched(self) -> dict[str, set[str | None]]:
        """Per name called on a stepping world, the URDF files of the bodies it named."""
        return {
            name: {call.body_file for call in calls}
            for name, calls in self.on_stepping_world.items()
            if calls
        }

    def _wrapped(self, name: str, original: Callable[..., Any]) -> Callable[..., Any]:
        def recorder(*args: Any, **kwargs: Any) -> Any:
            result = original(*args, **kwargs)
            client = kwargs.get("physicsClientId", 0)
            if name == "connect":
                self._client_steps[result] = 0
            elif name == "stepSimulation":
                self.steps += 1
                self._client_steps[client] = self._client_steps.get(client, 0) + 1
            elif name == "loadURDF":
                self._loaded[(client, result)] = args[0]
            elif self._client_steps.get(client, 0) > 0:
                body = (
                    self._loaded.get((client, args[0]))
                    if args and isinstance(args[0], int)
                    else None
                )
                self.on_stepping_world[name].append(
                    Call(self._client_steps[client], args, kwargs, body)
                )
            return result

        return recorder
