"""The body balance and synchronization controller, paper §6 (eq 13-28).

tau_d = tau_PID + tau_g + tau_r + tau_fr (eq 18), plus the model-based compensation of §6.3,
every term computed by its own function and returned by name, and the stance ankles kept
within the foot-flip bound of §6.4. The controller sees the character only through the
CharacterState and CharacterModel it is given: it never calls PyBullet.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.control.bounds import clamp_norm, foot_flip_torque_nm, footplate_distance_m
from styleteleop.control.compensation import ipm_ankle_torque_in_world, lipm_sync_force_n
from styleteleop.control.crvc import (
    com_force_through_stance_leg,
    com_virtual_force_n,
    orientation_error_in_world,
    root_torque_as_hip_torque_in_child,
    root_virtual_torque_nm,
    stance_leg_weights,
)
from styleteleop.control.gravity import gravity_compensation_torques
from styleteleop.control.pid import JointPid, PidGains, joint_errors
from styleteleop.control.targets import ControlTargets, Stance
from styleteleop.sim.character import FOOT_LINKS, LEG_JOINTS, CharacterModel, CharacterState

# Table 3 of the paper, per joint kind (both sides share a kind's gains).
TABLE3_PID_GAINS: dict[str, PidGains] = {
    "chest": PidGains(2500.0, 40.0, 36.0),
    "neck": PidGains(30.0, 5.0, 3.0),
    "hip": PidGains(500.0, 100.0, 20.0),
    "knee": PidGains(360.0, 72.0, 20.0),
    "ankle": PidGains(60.0, 15.0, 2.0),
    "shoulder": PidGains(60.0, 15.0, 7.0),
    "elbow": PidGains(60.0, 15.0, 1.0),
}
TERM_NAMES = ("pid", "gravity", "crvc_force", "crvc_torque", "compensation")


def joint_kind(joint_name: str) -> str:
    """'right_hip' -> 'hip': the key of a joint in a per-kind gain table."""
    return joint_name.removeprefix("right_").removeprefix("left_")


@dataclass(frozen=True)
class ControllerConfig:
    """Every gain of §6 (Table 3 defaults) and a switch per term."""

    pid_gains: Mapping[str, PidGains] = field(default_factory=lambda: dict(TABLE3_PID_GAINS))
    com_kp_n_per_m: float = 50.0
    com_kd_n_s_per_m: float = 30.0
    root_kp_nm_per_rad: float = 5000.0
    root_kd_nm_s_per_rad: float = 1000.0
    gravity_m_per_s2: float = 9.8
    use_pid: bool = True
    use_gravity: bool = True
    use_crvc: bool = True
    use_compensation: bool = True
    use_bounds: bool = True

    def __post_init__(self) -> None:
        missing = set(TABLE3_PID_GAINS) - set(self.pid_gains)
        if missing:
            raise ValueError(f"ControllerConfig.pid_gains lacks {sorted(missing)}")
        for name in (
            "com_kp_n_per_m",
            "com_kd_n_s_per_m",
            "root_kp_nm_per_rad",
            "root_kd_nm_s_per_rad",
            "gravity_m_per_s2",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"ControllerConfig.{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class BoundEvent:
    """The reference asked for more than a §6.4 bound allowed."""

    time_s: float
    kind: str  # "ankle_flip" (eq 26-27) or "ipm_tilt" (eq 24)
    where: str
    requested: float
    limit: float


@dataclass(frozen=True)
class ControlOutput:
    """One tick's torques: the total per joint (child frame) and each term over the DoF vector."""

    torques_by_joint: Mapping[str, np.ndarray]
    terms: Mapping[str, np.ndarray]
    total: np.ndarray
    events: tuple[BoundEvent, ...]


class BalanceController:
    """Stateful (the PID sums); call ``compute`` once per control tick."""

    def __init__(self, model: CharacterModel, config: ControllerConfig | None = None) -> None:
        self.model = model
        self.config = config or ControllerConfig()
        joints = model.actuated_joints
        per_dof = {
            "kp": np.zeros(model.dof_count),
            "ki": np.zeros(model.dof_count),
            "kd": np.zeros(model.dof_count),
        }
        limits = np.zeros(model.dof_count)
        for spec in joints:
            gains = self.config.pid_gains[joint_kind(spec.name)]
            dofs = model.dof_slice(spec.name)
            per_dof["kp"][dofs] = gains.kp_nm_per_rad
            per_dof["ki"][dofs] = gains.ki_nm_per_rad
            per_dof["kd"][dofs] = gains.kd_nm_per_rad
            limits[dofs] = spec.torque_limit_nm
        self._pid = JointPid(per_dof["kp"], per_dof["ki"], per_dof["kd"], limits)
        self._leg_masks = {side: model.dof_mask(names) for side, names in LEG_JOINTS.items()}
        self._gravity = np.array([0.0, 0.0, -self.config.gravity_m_per_s2])
        self._flip_limit_nm = foot_flip_torque_nm(
            model.total_mass_kg,
            self.config.gravity_m_per_s2,
            model.foot_length_m,
            model.foot_width_m,
        )
        self._tilt_limit_m = footplate_distance_m(model.foot_length_m, model.foot_width_m)

    def reset(self) -> None:
        self._pid.reset()

    def compute(self, state: CharacterState, targets: ControlTargets) -> ControlOutput:
        """The joint torques of eq 18 plus §6.3's compensation, within §6.4's bounds."""
        model, config = self.model, self.config
        zeros = np.zeros(model.dof_count)
        terms = {name: zeros.copy() for name in TERM_NAMES}
        events: list[BoundEvent] = []
        ankles = {
            side: state.link_frame_positions_in_world_m[model.link_index(link)]
            for side, link in FOOT_LINKS.items()
        }
        weights = stance_leg_weights(targets.stance, state.com_position_in_world_m, ankles)
        stance_sides = [side for side, weight in weights.items() if weight > 0]

        if config.use_pid:
            errors = joint_errors(
                targets.joint_positions,
                state.joint_positions,
                model.actuated_joints,
                model.dof_count,
            )
            terms["pid"] = self._pid.step(errors)
        if config.use_gravity:
            terms["gravity"] = gravity_compensation_torques(
                state.link_com_positions_in_world_m,
                model.link_masses_kg,
                self._gravity,
                state.dof_axes_in_world,
                state.dof_origins_in_world_m,
                model.link_ancestor_dofs,
            )
        if config.use_crvc:
            force = com_virtual_force_n(
                config.com_kp_n_per_m,
                config.com_kd_n_s_per_m,
                targets.com_position_in_world_m - state.com_position_in_world_m,
                targets.com_velocity_in_world_m_per_s - state.com_velocity_in_world_m_per_s,
            )
            terms["crvc_force"] = self._through_stance_legs(force, state, weights)
            root_torque = root_virtual_torque_nm(
                config.root_kp_nm_per_rad,
                config.root_kd_nm_s_per_rad,
                orientation_error_in_world(
                    targets.root_orientation_in_world_xyzw, state.root_orientation_in_world_xyzw
                ),
                -state.root_angular_velocity_in_world_rad_per_s,
            )
            for side in stance_sides:
                hip = f"{side}_hip"
                thigh = state.link_orientations_in_world_xyzw[model.link_index(hip)]
                terms["crvc_torque"][model.dof_slice(hip)] += weights[
                    side
                ] * root_torque_as_hip_torque_in_child(root_torque, thigh)
        if config.use_compensation:
            terms["compensation"] = self._compensation(state, targets, weights, ankles, events)

        total = sum(terms.values())
        if config.use_bounds:
            for side in stance_sides:
                ankle = f"{side}_ankle"
                dofs = model.dof_slice(ankle)
                total[dofs], clamped = clamp_norm(total[dofs], self._flip_limit_nm)
                if clamped:
                    requested = float(np.linalg.norm(sum(t[dofs] for t in terms.values())))
                    events.append(
                        BoundEvent(
                            state.time_s, "ankle_flip", ankle, requested, self._flip_limit_nm
                        )
                    )
        torques = {
            spec.name: total[model.dof_slice(spec.name)].copy() for spec in model.actuated_joints
        }
        return ControlOutput(torques, terms, total, tuple(events))

    def _through_stance_legs(
        self, force: np.ndarray, state: CharacterState, weights: dict[str, float]
    ) -> np.ndarray:
        return sum(
            weight
            * com_force_through_stance_leg(
                force,
                state.com_position_in_world_m,
                state.dof_axes_in_world,
                state.dof_origins_in_world_m,
                self._leg_masks[side],
            )
            for side, weight in weights.items()
        )

    def _compensation(
        self,
        state: CharacterState,
        targets: ControlTargets,
        weights: dict[str, float],
        ankles: dict[str, np.ndarray],
        events: list[BoundEvent],
    ) -> np.ndarray:
        """§6.3: the IPM ankle torque (eq 20) and, in single stance, the LIPM force (eq 23)."""
        model, config = self.model, self.config
        torque = np.zeros(model.dof_count)
        support = sum(weight * ankles[side] for side, weight in weights.items())
        offset = targets.com_position_in_world_m - support
        if config.use_bounds:
            horizontal, clamped = clamp_norm(offset[:2], self._tilt_limit_m)
            if clamped:
                events.append(
                    BoundEvent(
                        state.time_s,
                        "ipm_tilt",
                        "com",
                        float(np.linalg.norm(offset[:2])),
                        self._tilt_limit_m,
                    )
                )
            offset = np.array([horizontal[0], horizontal[1], offset[2]])
        ankle_torque_in_world = ipm_ankle_torque_in_world(
            model.total_mass_kg, config.gravity_m_per_s2, offset
        )
        for side, weight in weights.items():
            foot = FOOT_LINKS[side]
            to_foot = Rotation.from_quat(
                state.link_orientations_in_world_xyzw[model.link_index(foot)]
            ).inv()
            torque[model.dof_slice(f"{side}_ankle")] += weight * to_foot.apply(
                ankle_torque_in_world
            )
        if targets.human is not None and targets.stance is not Stance.DOUBLE:
            side = "right" if targets.stance is Stance.RIGHT else "left"
            com_minus_cop = state.com_position_in_world_m - ankles[side]
            sync = lipm_sync_force_n(
                model.total_mass_kg,
                config.gravity_m_per_s2,
                targets.human.com_minus_cop_horizontal_m,
                targets.human.com_height_m,
                com_minus_cop,
                float(com_minus_cop[2]),
            )
            torque += self._through_stance_legs(
                np.array([sync[0], sync[1], 0.0]), state, {side: 1.0}
            )
        return torque
