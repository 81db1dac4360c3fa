"""The controller alone on a DeepMimic clip's own motion: can it track the character's own walk?

Run: ``PYTHONPATH=src python scripts/track_clip.py [--clip walk] [--duration 10]
[--lead S] [--set controller.FIELD=VALUE ...]`` (a few seconds).

No capture, processing or motion stage: each 133 Hz control tick hands the controller the
clip's joint rotations at that instant (the clip is this character's own motion, so nothing
needs retargeting), the clip's root orientation (eq 16's angular velocity target is zero, so
its damping also works against the clip's own root rotation), a COM target equal to the
measured COM and velocity (no COM force, whatever the gains) and the stance from the
character's contacts (both feet or neither: double stance, as the controller takes it). The
character starts in the clip's first pose, moving with the clip's root and joint velocities
(an initial condition set before the first step; nothing is reset afterwards). It prints the
fall time and, for every swing foot that lands, where it landed against where the clip's foot
is at that instant and the pelvis heading against the clip's, which shows whether the tracking
itself keeps up with the motion (README, "Session 5").
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.benchmarks.overrides import parse_overrides
from styleteleop.capture.deepmimic_clip import DEEPMIMIC_TO_WORLD, clip_pose_at, load_deepmimic_clip
from styleteleop.control.controller import BalanceController, ControllerConfig
from styleteleop.control.loop import ControlLoop
from styleteleop.control.targets import ControlTargets
from styleteleop.errors import InputError
from styleteleop.motion.stance import StanceState
from styleteleop.processing.joint_map import character_root_orientation, to_pybullet_joint_frame
from styleteleop.sim.character import Character
from styleteleop.sim.fall import detect_fall
from styleteleop.sim.world import World, WorldConfig

FEET = ("left", "right")


def clip_targets(
    clip, time_s: float, revolute_axes: dict[str, np.ndarray]
) -> tuple[np.ndarray, np.ndarray, dict]:
    """The clip at ``time_s``: root position [m], root link orientation (xyzw, PyBullet's
    world) and the joint positions in the character's convention (URDF child frames; a
    revolute joint's angle about its axis)."""
    pose = clip_pose_at(clip, np.array([max(time_s, 0.0)]))
    joints = {}
    for name, rotation in pose.joint_rotations_in_parent.items():
        in_urdf = to_pybullet_joint_frame(rotation[0])
        joints[name] = (
            np.array([in_urdf.as_rotvec() @ revolute_axes[name]])
            if name in revolute_axes
            else in_urdf.as_quat()
        )
    root_orientation = character_root_orientation(pose.root_rotations_in_world[0]).as_quat()
    return pose.root_positions_in_world_m[0], root_orientation, joints


def heading_deg(root_orientation_in_world_xyzw) -> float:
    """The root link's heading [deg]: the yaw of its rotation from the rest pose's (the URDF's
    Y-up root frame turned up by `DEEPMIMIC_TO_WORLD`)."""
    in_rest_frame = Rotation.from_quat(root_orientation_in_world_xyzw) * DEEPMIMIC_TO_WORLD.inv()
    return float(np.degrees(in_rest_frame.as_euler("ZYX")[0]))


def stance_from_contacts(feet_in_contact) -> StanceState:
    left, right = feet_in_contact["left"], feet_in_contact["right"]
    if left and not right:
        return StanceState.LEFT_STANCE
    if right and not left:
        return StanceState.RIGHT_STANCE
    return StanceState.DOUBLE_STANCE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clip", default="walk")
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument(
        "--lead", type=float, default=0.0, help="hand the controller the clip this far ahead [s]"
    )
    parser.add_argument("--set", action="append", default=[], metavar="controller.FIELD=VALUE")
    args = parser.parse_args()
    try:
        clip = load_deepmimic_clip(args.clip)
        overrides = parse_overrides(args.set, sections=("controller",))
    except InputError as error:
        print(f"track_clip: error: {error}", file=sys.stderr)
        sys.exit(2)
    config = overrides.controller(ControllerConfig())
    with World(WorldConfig(gravity_m_per_s2=0.0)) as reference_world, World() as world:
        reference = Character(reference_world, (0.0, 0.0, 1.0), fixed_base=True)
        character = Character(world)
        model = character.model
        # Each revolute joint's axis in its URDF frame, as PyBullet reads its angle.
        revolute = {
            spec.name: np.array(spec.axis_in_child)
            for spec in model.actuated_joints
            if spec.dof_count == 1
        }
        ankles = {side: model.link_index(f"{side}_ankle") for side in FEET}

        def clip_ankles(time_s: float) -> dict[str, np.ndarray]:
            position, orientation, joints = clip_targets(clip, time_s, revolute)
            reference.set_pose(joints)
            reference_world.bullet.resetBasePositionAndOrientation(
                reference.body_id,
                position.tolist(),
                orientation.tolist(),
                physicsClientId=reference_world.client_id,
            )
            state = reference.read_state()
            return {side: state.link_frame_positions_in_world_m[ankles[side]] for side in FEET}

        bullet, client, body = world.bullet, world.client_id, character.body_id
        step_s = world.config.timestep_s
        position, orientation, joints = clip_targets(clip, 0.0, revolute)
        next_position, next_orientation, next_joints = clip_targets(clip, step_s, revolute)
        for name, value in joints.items():
            if name in revolute:
                velocity = [(float(next_joints[name][0]) - float(value[0])) / step_s]
            else:  # the child frame's angular velocity, as PyBullet reads spherical joints
                change = Rotation.from_quat(value).inv() * Rotation.from_quat(next_joints[name])
                velocity = (change.as_rotvec() / step_s).tolist()
            bullet.resetJointStateMultiDof(
                body,
                model.joint(name).link_index,
                [float(v) for v in value],
                targetVelocity=velocity,
                physicsClientId=client,
            )
        bullet.resetBasePositionAndOrientation(
            body, position.tolist(), orientation.tolist(), physicsClientId=client
        )
        angular = (
            Rotation.from_quat(next_orientation) * Rotation.from_quat(orientation).inv()
        ).as_rotvec() / step_s
        linear = (next_position - position) / step_s
        bullet.resetBaseVelocity(body, linear.tolist(), angular.tolist(), physicsClientId=client)
        loop = ControlLoop(world, character, BalanceController(model, config))

        def targets(state):
            _, root_orientation, joint_targets = clip_targets(
                clip, state.time_s + args.lead, revolute
            )
            return ControlTargets(
                joint_targets,
                root_orientation,
                state.com_position_in_world_m.copy(),
                state.com_velocity_in_world_m_per_s.copy(),
                stance_from_contacts(state.feet_in_contact),
            )

        # A landing: a foot touching after at least 0.05 s off the ground (not a flicker).
        lifted_at: dict[str, float | None] = dict.fromkeys(FEET, None)
        fall_s = None
        while world.time_s < args.duration:
            state = loop.step(targets)
            if state is None:
                continue
            if detect_fall(state):
                fall_s = world.time_s
                break
            for side in FEET:
                touching = state.feet_in_contact[side]
                if not touching:
                    if lifted_at[side] is None:
                        lifted_at[side] = state.time_s
                    continue
                if lifted_at[side] is not None and state.time_s - lifted_at[side] >= 0.05:
                    landed = state.link_frame_positions_in_world_m[ankles[side]]
                    wanted = clip_ankles(state.time_s)[side]
                    _, clip_root, _ = clip_targets(clip, state.time_s, revolute)
                    yaws = [
                        heading_deg(orientation)
                        for orientation in (state.root_orientation_in_world_xyzw, clip_root)
                    ]
                    print(
                        f"{state.time_s:6.3f} s  {side:5} foot lands at x {landed[0]:+.3f} "
                        f"y {landed[1]:+.3f} m; the clip's is at x {wanted[0]:+.3f} "
                        f"y {wanted[1]:+.3f} z {wanted[2]:+.3f} m; pelvis heading "
                        f"{yaws[0]:+.0f} deg, the clip's {yaws[1]:+.0f} deg"
                    )
                lifted_at[side] = None
        print(f"fall at {fall_s:.2f} s" if fall_s is not None else f"stood {args.duration} s")


if __name__ == "__main__":
    main()
