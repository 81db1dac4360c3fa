"""DeepMimic's humanoid from pybullet_data (45 kg, 1.62 m): its model, its state, its torques.

The URDF is authored Y up at 4x size. It is loaded with ``globalScaling=0.25`` (mass stays
45 kg) and ``URDF_MAINTAIN_LINK_ORDER``, and its base is turned +90 deg about X, which maps
the URDF's Y-up axes to the world's Z up (URDF x forward -> world +X, URDF z -> world -Y, so
the character faces +X with its left side towards +Y). Joint and link names are the URDF's.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.conventions import Y_UP_TO_Z_UP
from styleteleop.sim.native_output import native_output_silenced
from styleteleop.sim.world import World

HUMANOID_URDF = "humanoid/humanoid.urdf"
HUMANOID_SCALE = 0.25
# URDF Y up -> world Z up, stated once.
URDF_TO_WORLD_XYZW = tuple(Y_UP_TO_Z_UP.as_quat())

# Per-joint torque limits [N m]: DeepMimic's humanoid3d character file, as used by pybullet's
# deep_mimic port (humanoid_stable_pd.py, ``maxForces``). Fixed joints (root, wrists) carry none.
TORQUE_LIMITS_NM: dict[str, float] = {
    "chest": 200.0,
    "neck": 50.0,
    "right_hip": 200.0,
    "right_knee": 150.0,
    "right_ankle": 90.0,
    "right_shoulder": 100.0,
    "right_elbow": 60.0,
    "left_hip": 200.0,
    "left_knee": 150.0,
    "left_ankle": 90.0,
    "left_shoulder": 100.0,
    "left_elbow": 60.0,
}
FOOT_LINKS = {"right": "right_ankle", "left": "left_ankle"}
# Foot link axes (the URDF is authored Y up): x forward (the toes), y up (the sole's
# normal), z towards the character's right.
FOOT_FORWARD_IN_FOOT = np.array([1.0, 0.0, 0.0])
FOOT_UP_IN_FOOT = np.array([0.0, 1.0, 0.0])
FOOT_LEFT_IN_FOOT = np.array([0.0, 0.0, -1.0])
LEG_JOINTS = {
    "right": ("right_hip", "right_knee", "right_ankle"),
    "left": ("left_hip", "left_knee", "left_ankle"),
}
SPHERICAL, REVOLUTE, FIXED = "spherical", "revolute", "fixed"


@dataclass(frozen=True)
class JointSpec:
    """One URDF joint; its child link has the same name and index."""

    name: str
    link_index: int
    parent_link_index: int  # -1 is the (massless) base
    kind: str  # spherical, revolute or fixed
    axis_in_child: tuple[float, float, float]  # revolute only; zeros otherwise
    lower_rad: float
    upper_rad: float
    torque_limit_nm: float
    dof_start: int  # first index in the controller's DoF vector
    dof_count: int  # 3 spherical, 1 revolute, 0 fixed


@dataclass(frozen=True)
class CharacterModel:
    """The static model the controller needs: joints, DoF layout, link masses, feet.

    DoF vector: the joints in URDF link order, 3 per spherical joint (child-frame axes), 1 per
    revolute joint. ``link_ancestor_dofs[i, d]`` is True when DoF ``d`` lies on the chain from
    the root link to link ``i`` (link ``i``'s own joint included).
    """

    joints: tuple[JointSpec, ...]
    link_names: tuple[str, ...]
    link_masses_kg: np.ndarray
    link_inertias_in_link_kg_m2: np.ndarray  # (links, 3, 3) about the link COM, link frame axes
    link_ancestor_dofs: np.ndarray
    dof_count: int
    total_mass_kg: float
    foot_length_m: float
    foot_width_m: float

    def joint(self, name: str) -> JointSpec:
        """The joint of this name; a ValueError lists the valid names otherwise."""
        for spec in self.joints:
            if spec.name == name:
                return spec
        raise ValueError(f"no joint {name!r}; joints are {[j.name for j in self.joints]}")

    @property
    def actuated_joints(self) -> tuple[JointSpec, ...]:
        return tuple(j for j in self.joints if j.kind != FIXED)

    def link_index(self, name: str) -> int:
        return self.link_names.index(name)

    def dof_slice(self, name: str) -> slice:
        spec = self.joint(name)
        return slice(spec.dof_start, spec.dof_start + spec.dof_count)

    def dof_mask(self, joint_names: tuple[str, ...]) -> np.ndarray:
        """Boolean DoF mask selecting the given joints."""
        mask = np.zeros(self.dof_count, dtype=bool)
        for name in joint_names:
            mask[self.dof_slice(name)] = True
        return mask


@dataclass(frozen=True)
class CharacterState:
    """The character at one instant, everything in the world frame unless named otherwise.

    Joint positions: unit quaternion xyzw of the child relative to the parent (spherical) or
    an angle [rad] (revolute); joint velocities [rad/s] in the child link frame. ``dof_axes``
    and ``dof_origins`` give, per DoF, its rotation axis and a point on it, in world.
    """

    time_s: float
    root_position_in_world_m: np.ndarray
    root_orientation_in_world_xyzw: np.ndarray
    root_linear_velocity_in_world_m_per_s: np.ndarray
    root_angular_velocity_in_world_rad_per_s: np.ndarray
    link_com_positions_in_world_m: np.ndarray  # (links, 3)
    link_frame_positions_in_world_m: np.ndarray  # (links, 3), the joint origins
    link_orientations_in_world_xyzw: np.ndarray  # (links, 4)
    link_com_velocities_in_world_m_per_s: np.ndarray  # (links, 3)
    joint_positions: Mapping[str, np.ndarray]
    joint_velocities_in_child_rad_per_s: Mapping[str, np.ndarray]
    dof_axes_in_world: np.ndarray  # (dofs, 3)
    dof_origins_in_world_m: np.ndarray  # (dofs, 3)
    com_position_in_world_m: np.ndarray
    com_velocity_in_world_m_per_s: np.ndarray
    feet_in_contact: Mapping[str, bool]  # "right"/"left" -> touches the ground
    links_touching_ground: frozenset[str]
    link_rotations_in_world: np.ndarray  # (links, 3, 3) the link orientations as matrices
    # "right"/"left" -> the ground's normal force on that foot [N], summed over its contact
    # points at the last physics step (0 off the ground): how the weight is shared.
    foot_normal_forces_n: Mapping[str, float]


def root_heading_rad(root_orientation_in_world_xyzw: np.ndarray) -> float:
    """Yaw [rad] of the character's root: its local +x (forward) in the world, projected on
    the ground."""
    forward = Rotation.from_quat(root_orientation_in_world_xyzw).apply([1.0, 0.0, 0.0])
    return float(math.atan2(forward[1], forward[0]))


def _read_only(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


class Character:
    """The humanoid in a World: loads it, reads its state, applies its joint torques."""

    def __init__(
        self,
        world: World,
        root_position_in_world_m: tuple[float, float, float] | None = None,
        fixed_base: bool = False,
    ) -> None:
        self.world = world
        p, cid = world.bullet, world.client_id
        self._p, self._cid = p, cid
        start = root_position_in_world_m or (0.0, 0.0, 1.0)
        with native_output_silenced():  # the URDF's spherical joints have no axis: warnings
            self.body_id: int = p.loadURDF(
                HUMANOID_URDF,
                list(start),
                list(URDF_TO_WORLD_XYZW),
                globalScaling=HUMANOID_SCALE,
                useFixedBase=fixed_base,
                flags=p.URDF_MAINTAIN_LINK_ORDER,
                physicsClientId=cid,
            )
        world.use_ground_friction(self.body_id)
        self.model = self._build_model()
        self._actuated = self.model.actuated_joints
        self._actuated_names = frozenset(j.name for j in self._actuated)
        self._actuated_names_in_order = tuple(j.name for j in self._actuated)
        self._disable_default_motors()
        if root_position_in_world_m is None:
            self._place_on_ground()
        self._held_torques: list[list[float]] = [[0.0] * j.dof_count for j in self._actuated]
        self._link_indices = list(range(len(self.model.link_names)))
        self._actuated_link_indices = [j.link_index for j in self._actuated]
        self._state_layout = _StateLayout(self.model)

    # --- model -----------------------------------------------------------------------------

    def _build_model(self) -> CharacterModel:
        p, cid, body = self._p, self._cid, self.body_id
        joints, names, masses, inertias, dof = [], [], [], [], 0
        kinds = {p.JOINT_SPHERICAL: SPHERICAL, p.JOINT_REVOLUTE: REVOLUTE, p.JOINT_FIXED: FIXED}
        for index in range(p.getNumJoints(body, physicsClientId=cid)):
            info = p.getJointInfo(body, index, physicsClientId=cid)
            name = info[1].decode()
            kind = kinds[info[2]]
            count = {SPHERICAL: 3, REVOLUTE: 1, FIXED: 0}[kind]
            joints.append(
                JointSpec(
                    name=name,
                    link_index=index,
                    parent_link_index=info[16],
                    kind=kind,
                    axis_in_child=tuple(float(a) for a in info[13])
                    if kind == REVOLUTE
                    else (0.0,) * 3,
                    lower_rad=float(info[8]),
                    upper_rad=float(info[9]),
                    torque_limit_nm=TORQUE_LIMITS_NM.get(name, 0.0),
                    dof_start=dof,
                    dof_count=count,
                )
            )
            dof += count
            names.append(info[12].decode())
            dynamics = p.getDynamicsInfo(body, index, physicsClientId=cid)
            masses.append(dynamics[0])
            # Principal inertia in the inertial frame, turned into the link frame's axes.
            inertial_in_link = Rotation.from_quat(dynamics[4]).as_matrix()
            inertias.append(inertial_in_link @ np.diag(dynamics[2]) @ inertial_in_link.T)
        ancestors = np.zeros((len(joints), dof), dtype=bool)
        for spec in joints:
            link = spec.link_index
            while link >= 0:
                chain_joint = joints[link]
                ancestors[
                    spec.link_index,
                    chain_joint.dof_start : chain_joint.dof_start + chain_joint.dof_count,
                ] = True
                link = chain_joint.parent_link_index
        foot = names.index(FOOT_LINKS["right"])
        shape = p.getCollisionShapeData(body, foot, physicsClientId=cid)[0]
        # Box extents in the foot frame (URDF axes: x forward, y up, z sideways), scaled.
        extents = np.asarray(shape[3], dtype=float)
        base_mass = p.getDynamicsInfo(body, -1, physicsClientId=cid)[0]
        return CharacterModel(
            joints=tuple(joints),
            link_names=tuple(names),
            link_masses_kg=_read_only(masses),
            link_inertias_in_link_kg_m2=_read_only(inertias),
            link_ancestor_dofs=ancestors,
            dof_count=dof,
            total_mass_kg=float(sum(masses) + base_mass),
            foot_length_m=float(extents[0]),
            foot_width_m=float(extents[2]),
        )

    def _disable_default_motors(self) -> None:
        p, cid = self._p, self._cid
        for spec in self._actuated:
            if spec.kind == SPHERICAL:
                p.setJointMotorControlMultiDof(
                    self.body_id,
                    spec.link_index,
                    p.POSITION_CONTROL,
                    targetPosition=[0, 0, 0, 1],
                    positionGain=0,
                    velocityGain=0,
                    force=[0, 0, 0],
                    physicsClientId=cid,
                )
            else:
                p.setJointMotorControl2(
                    self.body_id, spec.link_index, p.VELOCITY_CONTROL, force=0, physicsClientId=cid
                )

    def _place_on_ground(self) -> None:
        """Initial placement (before any run): lower the standing character onto the ground."""
        p, cid = self._p, self._cid
        lowest = min(
            p.getAABB(self.body_id, link, physicsClientId=cid)[0][2]
            for link in range(len(self.model.link_names))
        )
        position, orientation = p.getBasePositionAndOrientation(self.body_id, physicsClientId=cid)
        p.resetBasePositionAndOrientation(
            self.body_id,
            [position[0], position[1], position[2] - lowest],
            orientation,
            physicsClientId=cid,
        )

    def set_pose(self, joint_positions: Mapping[str, np.ndarray]) -> None:
        """Set joint positions before a run (initial pose); never call it during one."""
        for name, value in joint_positions.items():
            spec = self.model.joint(name)
            target = [float(v) for v in np.atleast_1d(value)]
            self._p.resetJointStateMultiDof(
                self.body_id, spec.link_index, target, physicsClientId=self._cid
            )

    # --- actuation -------------------------------------------------------------------------

    def command_torques(self, torques_by_joint: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Hold new joint torques [N m, child frame] until the next command.

        The character's actuators saturate: a spherical joint's torque vector is scaled down
        to its limit norm, a revolute torque clipped. Joints not named get zero torque.
        Returns the torques actually held.
        """
        unknown = set(torques_by_joint) - self._actuated_names
        if unknown:
            raise ValueError(
                f"no actuated joint {sorted(unknown)}; joints are {[j.name for j in self._actuated]}"
            )
        held: dict[str, np.ndarray] = {}
        for position, spec in enumerate(self._actuated):
            torque = torques_by_joint.get(spec.name)
            torque = np.zeros(spec.dof_count) if torque is None else np.asarray(torque, dtype=float)
            if torque.shape != (spec.dof_count,):
                raise ValueError(
                    f"torque for {spec.name} has shape {torque.shape}, expected ({spec.dof_count},)"
                )
            values = torque.tolist()
            # The sum of |components| bounds the norm: clearly under the limit, the exact norm
            # (and its BLAS dot) is not needed; otherwise it decides as before.
            if sum(map(abs, values)) >= spec.torque_limit_nm * (1.0 - 1e-9):
                norm = math.sqrt(torque.dot(torque))  # np.linalg.norm's own sum, no overhead
                if norm > spec.torque_limit_nm:
                    torque = torque * (spec.torque_limit_nm / norm)
                    values = torque.tolist()
            held[spec.name] = torque
            self._held_torques[position] = values
        return held

    def send_held_torques(self) -> None:
        """Re-send the held torques: PyBullet clears them after every physics step."""
        self._p.setJointMotorControlMultiDofArray(
            self.body_id,
            self._actuated_link_indices,
            self._p.TORQUE_CONTROL,
            forces=self._held_torques,
            physicsClientId=self._cid,
        )

    # --- state -----------------------------------------------------------------------------

    def read_joint_positions(self) -> dict[str, tuple[float, ...]]:
        """The joint positions alone, the PID's feedback every physics step: per actuated
        joint the values of CharacterState.joint_positions (a quaternion xyzw or an angle
        [rad]), as PyBullet's tuples of floats.

        One PyBullet call, so the 600 Hz PID does not pay for the full state (link poses,
        contacts) that the 133 Hz control tick reads; tuples, not arrays, because the PID
        reads them as Python floats (12 array constructions cost half of this call).
        """
        joint_states = self._p.getJointStatesMultiDof(
            self.body_id, self._actuated_link_indices, physicsClientId=self._cid
        )
        return {
            name: s[0] for name, s in zip(self._actuated_names_in_order, joint_states, strict=True)
        }

    def read_root_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """The root's orientation (xyzw) and angular velocity [rad/s] in the world now: what
        a PD on the root needs each physics step, without the full state."""
        _, orientation = self._p.getBasePositionAndOrientation(
            self.body_id, physicsClientId=self._cid
        )
        _, angular_velocity = self._p.getBaseVelocity(self.body_id, physicsClientId=self._cid)
        return np.array(orientation), np.array(angular_velocity)

    def read_state(self) -> CharacterState:
        """The character's state now (one call per control tick)."""
        p, cid, body, model = self._p, self._cid, self.body_id, self.model
        layout = self._state_layout
        links = p.getLinkStates(
            body,
            self._link_indices,
            computeLinkVelocity=1,
            computeForwardKinematics=1,
            physicsClientId=cid,
        )
        # The five per-link fields (COM, frame origin, orientation, linear and angular
        # velocity: 3 + 3 + 4 + 3 + 3 columns) read as one array, then copied apart: the
        # products below must see contiguous arrays (a strided one sums in another order).
        per_link = np.array([s[0] + s[4] + s[5] + s[6] + s[7] for s in links])
        com, frame_pos = _read_only(per_link[:, 0:3]), _read_only(per_link[:, 3:6])
        orientation = _read_only(per_link[:, 6:10])
        com_velocity = _read_only(per_link[:, 10:13])
        angular_velocity = _read_only(per_link[:, 13:16])
        joint_states = p.getJointStatesMultiDof(
            body, self._actuated_link_indices, physicsClientId=cid
        )
        # Every joint's position (and velocity) in one read-only array, a view per joint.
        flat_positions = _read_only([v for s in joint_states for v in s[0]])
        flat_velocities = _read_only([v for s in joint_states for v in s[1]])
        positions = {name: flat_positions[span] for name, span in layout.position_spans}
        velocities = {name: flat_velocities[span] for name, span in layout.velocity_spans}

        rotations = _read_only(Rotation.from_quat(orientation).as_matrix())
        axes = np.empty((model.dof_count, 3))
        # Spherical DoFs turn about the child frame's axes; a revolute one about R_c * axis.
        axes[layout.spherical_dofs] = (
            rotations[layout.spherical_links].transpose(0, 2, 1).reshape(-1, 3)
        )
        axes[layout.revolute_dofs] = (
            rotations[layout.revolute_links] @ layout.revolute_axes_in_child
        )[:, :, 0]
        axes.setflags(write=False)
        origins = frame_pos[layout.dof_links]
        origins.setflags(write=False)

        masses = model.link_masses_kg
        contacts = p.getContactPoints(bodyA=body, bodyB=self.world.ground_id, physicsClientId=cid)
        touching = {model.link_names[c[3]] for c in contacts if c[3] >= 0}
        # The ground's push on each foot: the normal forces (item 9) of its contact points.
        foot_forces = dict.fromkeys(FOOT_LINKS, 0.0)
        for c in contacts:
            side = layout.foot_sides.get(c[3])
            if side is not None:
                foot_forces[side] += c[9]
        root = layout.root_link
        return CharacterState(
            time_s=self.world.time_s,
            root_position_in_world_m=com[root],
            root_orientation_in_world_xyzw=orientation[root],
            root_linear_velocity_in_world_m_per_s=com_velocity[root],
            root_angular_velocity_in_world_rad_per_s=angular_velocity[root],
            link_com_positions_in_world_m=com,
            link_frame_positions_in_world_m=frame_pos,
            link_orientations_in_world_xyzw=orientation,
            link_com_velocities_in_world_m_per_s=com_velocity,
            joint_positions=positions,
            joint_velocities_in_child_rad_per_s=velocities,
            dof_axes_in_world=axes,
            dof_origins_in_world_m=origins,
            com_position_in_world_m=_read_only(masses @ com / layout.total_link_mass_kg),
            com_velocity_in_world_m_per_s=_read_only(
                masses @ com_velocity / layout.total_link_mass_kg
            ),
            feet_in_contact={side: link in touching for side, link in FOOT_LINKS.items()},
            links_touching_ground=frozenset(touching),
            foot_normal_forces_n=foot_forces,
            link_rotations_in_world=rotations,
        )


class _StateLayout:
    """Index arrays `Character.read_state` uses to lay PyBullet's per-link and per-joint
    tuples into the state's arrays without a Python loop per joint (constant per model)."""

    def __init__(self, model: CharacterModel) -> None:
        actuated = model.actuated_joints
        position_sizes = [4 if j.kind == SPHERICAL else 1 for j in actuated]
        self.position_spans = _spans(actuated, position_sizes)
        self.velocity_spans = _spans(actuated, [j.dof_count for j in actuated])
        spherical = [j for j in actuated if j.kind == SPHERICAL]
        revolute = [j for j in actuated if j.kind == REVOLUTE]
        self.spherical_links = np.array([j.link_index for j in spherical], dtype=int)
        self.spherical_dofs = np.array(
            [j.dof_start + k for j in spherical for k in range(3)], dtype=int
        )
        self.revolute_links = np.array([j.link_index for j in revolute], dtype=int)
        self.revolute_dofs = np.array([j.dof_start for j in revolute], dtype=int)
        self.revolute_axes_in_child = np.array([j.axis_in_child for j in revolute])[:, :, None]
        self.dof_links = np.array(
            [j.link_index for j in actuated for _ in range(j.dof_count)], dtype=int
        )
        self.root_link = model.link_index("root")
        self.total_link_mass_kg = model.link_masses_kg.sum()
        # Foot link index -> "right"/"left": whose normal force a contact point adds to.
        self.foot_sides = {model.link_index(link): side for side, link in FOOT_LINKS.items()}


def _spans(joints: tuple[JointSpec, ...], sizes: list[int]) -> tuple[tuple[str, slice], ...]:
    """(name, slice) of each joint's values in the joints' values laid end to end."""
    ends = np.cumsum(sizes)
    return tuple(
        (joint.name, slice(int(end - size), int(end)))
        for joint, size, end in zip(joints, sizes, ends, strict=True)
    )


def load_character_model() -> CharacterModel:
    """The character's static model (joint axes, limits, masses), from a throwaway DIRECT world."""
    with World() as world:
        return Character(world).model
