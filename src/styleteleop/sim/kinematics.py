"""Forward kinematics of poses on a kinematic copy of the character (never simulated).

Used to place the *reference* pose's links for MPJPE: a separate PyBullet world holds a
fixed-base copy of the humanoid that is posed, never stepped, so the simulated character is
untouched (physics honesty concerns the simulated one only).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from styleteleop.sim.character import Character
from styleteleop.sim.world import World, WorldConfig


def posed_link_positions_m(
    root_positions_in_world_m: Sequence[np.ndarray],
    root_orientations_in_world_xyzw: Sequence[np.ndarray],
    joint_positions: Sequence[Mapping[str, np.ndarray]],
) -> tuple[np.ndarray, tuple[str, ...]]:
    """(T, links, 3) link frame origins [m] of each pose, and the link names.

    A pose is placed so that its root link's COM is at the given root position (the same
    point `CharacterState.root_position_in_world_m` names).
    """
    with World(WorldConfig(gravity_m_per_s2=0.0)) as world:
        body = Character(world, (0.0, 0.0, 1.0), fixed_base=True)
        p, cid = world.bullet, world.client_id
        links = list(range(len(body.model.link_names)))
        root = body.model.link_index("root")
        out = np.zeros((len(joint_positions), len(links), 3))
        for k, (root_position, root_orientation, joints) in enumerate(
            zip(
                root_positions_in_world_m,
                root_orientations_in_world_xyzw,
                joint_positions,
                strict=True,
            )
        ):
            p.resetBasePositionAndOrientation(
                body.body_id, [0.0, 0.0, 0.0], list(root_orientation), physicsClientId=cid
            )
            body.set_pose(joints)
            states = p.getLinkStates(
                body.body_id, links, computeForwardKinematics=1, physicsClientId=cid
            )
            frames = np.array([s[4] for s in states])
            root_com = np.array(states[root][0])
            out[k] = frames - root_com + np.asarray(root_position)
        return out, body.model.link_names
