"""The post-fall reset (`TeleopConfig.reset_on_fall`): the one place a run resets state.

DESIGN.md, physics honesty: the character moves only by its joint torques, gravity and
contacts, "except an explicit reset after a detected fall, which is recorded as an event and
counted as a fall". `StandingReset` is that reset: the character put back in its start pose,
at rest, at its current horizontal position. The test of physics honesty
(`tests/test_teleop_physics_honesty.py`) accepts these calls only right after a fall event.

The heading goes back to the start's (+x), not the fallen one: the motion stage maps the
operator's heading onto the character's start heading when it aligns (`MotionStage._align`
turns the operator to +x), so a re-created stage and a turned character would disagree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from styleteleop.sim.character import Character


@dataclass(frozen=True)
class StandingReset:
    """The start pose to return to, captured before the first physics step.

    Attributes:
        base_position_in_world_m: (3,) PyBullet's base position at the start [m].
        base_orientation_in_world_xyzw: (4,) its orientation at the start.
        root_position_in_world_m: (3,) the root link's position at the start [m] (what the
            current horizontal position is measured on).
        joint_positions: the start pose (PyBullet joint positions by joint name).
    """

    base_position_in_world_m: np.ndarray
    base_orientation_in_world_xyzw: np.ndarray
    root_position_in_world_m: np.ndarray
    joint_positions: dict[str, np.ndarray]

    @classmethod
    def capture(cls, character: Character) -> StandingReset:
        """The character's pose now; call it before the world first steps."""
        p = character.world.bullet
        position, orientation = p.getBasePositionAndOrientation(
            character.body_id, physicsClientId=character.world.client_id
        )
        state = character.read_state()
        return cls(
            base_position_in_world_m=np.array(position),
            base_orientation_in_world_xyzw=np.array(orientation),
            root_position_in_world_m=np.array(state.root_position_in_world_m),
            joint_positions={name: np.array(q) for name, q in state.joint_positions.items()},
        )

    def base_position_for(self, root_position_in_world_m: np.ndarray) -> np.ndarray:
        """The base position [m, world] that puts the start pose's root at the horizontal
        position of ``root_position_in_world_m``, at the start's height (feet on the ground:
        the start pose was placed so its lowest point touches it)."""
        shift = np.asarray(root_position_in_world_m, dtype=float) - self.root_position_in_world_m
        shift[2] = 0.0
        return self.base_position_in_world_m + shift

    def apply(self, character: Character, root_position_in_world_m: np.ndarray) -> None:
        """Put the character in the start pose, at rest, under ``root_position_in_world_m``."""
        p, cid, body = character.world.bullet, character.world.client_id, character.body_id
        p.resetBasePositionAndOrientation(
            body,
            self.base_position_for(root_position_in_world_m).tolist(),
            self.base_orientation_in_world_xyzw.tolist(),
            physicsClientId=cid,
        )
        p.resetBaseVelocity(body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=cid)
        names = list(self.joint_positions)
        positions = [np.atleast_1d(self.joint_positions[name]).tolist() for name in names]
        # A spherical joint's velocity has 3 components, a revolute one's 1.
        velocities = [[0.0] * (3 if len(q) == 4 else len(q)) for q in positions]
        p.resetJointStatesMultiDof(
            body,
            [character.model.joint(name).link_index for name in names],
            positions,
            targetVelocities=velocities,
            physicsClientId=cid,
        )
