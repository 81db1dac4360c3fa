"""The whole-body law as the loop's controller (``controller.law="whole_body"``, issue 5).

Per control tick it builds `control.whole_body.solve_whole_body`'s problem from the character's
state and the motion stage's targets, and holds the solved joint torques until the next tick.
The targets are the paper's law's: the joints' poses, the root's orientation, the COM and its
velocity, the stance. A foot counts as a contact when the stance puts it on the ground and its
ankle is within ``contact_height_m`` of it (whether or not PyBullet reports a touch that
step); a target COM outside the contacts' support polygon is moved inside it, with a zero
velocity target there. Section 6's terms (eq 13-23) are not used, but for eq 23's
synchronising force with ``whole_body.lipm_sync``: ``controller.*`` fields other than ``law``,
``use_compensation``, ``gravity_m_per_s2`` and ``whole_body.*`` have no effect under this law.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from styleteleop.control.compensation import capture_point_in_world_m, lipm_sync_force_n
from styleteleop.control.controller import (
    SLOW_TERM_NAMES,
    BalanceController,
    ControllerConfig,
    ControlOutput,
    SlowTerms,
)
from styleteleop.control.crvc import orientation_error_in_world
from styleteleop.control.damping import character_generalized_mass_matrix, character_link_jacobians
from styleteleop.control.force_distribution import SoleGeometry, sole_points_in_world_m
from styleteleop.control.pid import DesiredJointPose
from styleteleop.control.targets import ControlTargets
from styleteleop.control.whole_body import (
    WholeBodySolution,
    com_row_acceleration_m_per_s2,
    distance_outside_polygon_2d,
    generalized_gravity_forces_n,
    hip_strategy_root_weight_kg_m2,
    point_jacobian_on_link,
    point_within_polygon_2d,
    solve_whole_body,
    standing_com_weight_kg,
    support_polygon_2d,
    walking_release_weight,
)
from styleteleop.motion.geometry import Side
from styleteleop.motion.interpolation import low_passed
from styleteleop.sim.character import FOOT_LINKS, CharacterModel, CharacterState, root_heading_rad

LEG_JOINTS = ("hip", "knee", "ankle")
TERM = "whole_body"


def controller_for(model: CharacterModel, config: ControllerConfig) -> Controller:
    """The controller of ``config.law``: the paper's (section 6) or the whole-body law."""
    if config.law == "whole_body":
        return WholeBodyController(model, config)
    return BalanceController(model, config)


class WholeBodyController:
    """`solve_whole_body` once per control tick, its torques held until the next; the
    interface of `BalanceController` (``update`` per tick, ``torques`` per PID step)."""

    needs_root_motion = False

    def __init__(self, model: CharacterModel, config: ControllerConfig) -> None:
        self.model, self.config = model, config
        self._actuated = model.actuated_joints
        self._joint_dofs = {spec.name: model.dof_slice(spec.name) for spec in self._actuated}
        self._leg_masks = {
            side: model.dof_mask(tuple(f"{side}_{joint}" for joint in LEG_JOINTS))
            for side in FOOT_LINKS
        }
        legs = self._leg_masks["right"] | self._leg_masks["left"]
        self._upper_body_weights = np.where(legs, 0.0, config.whole_body.upper_body_weight_kg_m2)
        self._sole = SoleGeometry()
        self._gravity_in_world = np.array([0.0, 0.0, -config.gravity_m_per_s2])
        self._held: np.ndarray | None = None
        self.last_solution: WholeBodySolution | None = None
        self._double_stance_since_s: float | None = None
        # The COM velocity target's speed, low-passed [m/s], and when it was [s].
        self._target_speed: tuple[float, float] | None = None

    def reset(self) -> None:
        self._held = None
        self.last_solution = None
        self._double_stance_since_s = None
        self._target_speed = None

    def _low_passed_target_speed_m_per_s(self, time_s: float, targets: ControlTargets) -> float:
        """`walking_release_weight`'s input: the horizontal COM velocity target's speed (0
        until the operator walks steadily: ``walking_release_after_steps``), low-passed over
        ``walking_release_time_constant_s``."""
        walking = (
            targets.steady_operator_steps >= self.config.whole_body.walking_release_after_steps
        )
        speed = (
            float(np.hypot(*np.asarray(targets.com_velocity_in_world_m_per_s)[:2]))
            if walking
            else 0.0
        )
        if self._target_speed is not None:
            last_s, filtered = self._target_speed
            speed = low_passed(
                filtered,
                speed,
                max(time_s - last_s, 0.0),
                self.config.whole_body.walking_release_time_constant_s,
            )
        self._target_speed = (time_s, speed)
        return speed

    def _double_stance_s(self, time_s: float, in_double_stance: bool) -> float | None:
        """How long both feet have been contacts [s] (None: they are not)."""
        if not in_double_stance:
            self._double_stance_since_s = None
            return None
        if self._double_stance_since_s is None:
            self._double_stance_since_s = time_s
        return time_s - self._double_stance_since_s

    def update(self, state: CharacterState, targets: ControlTargets) -> SlowTerms:
        """One control tick: the solve on this state, its torques held."""
        model, config = self.model, self.config.whole_body
        linear, angular = character_link_jacobians(state, model)
        mass_matrix = character_generalized_mass_matrix(state, model, (linear, angular))
        gravity = generalized_gravity_forces_n(linear, model.link_masses_kg, self._gravity_in_world)
        dof_velocities = self._dof_velocities(state.joint_velocities_in_child_rad_per_s)
        velocities = np.concatenate(
            [
                state.link_com_velocities_in_world_m_per_s[0],
                state.root_angular_velocity_in_world_rad_per_s,
                dof_velocities,
            ]
        )
        contacts, feet, sole_corners = self._stance_soles(state, targets, linear, angular)
        com_jacobian = (
            np.einsum("ikn,i->kn", linear, model.link_masses_kg) / model.link_masses_kg.sum()
        )
        # The contacts' support polygon (k, 2) [m, world x, y], None with no foot down.
        polygon = support_polygon_2d(sole_corners) if sole_corners else None
        release = 0.0
        if config.walking_release_full_m_per_s > 0:
            release = walking_release_weight(
                config, self._low_passed_target_speed_m_per_s(state.time_s, targets)
            )
        com_acceleration = self._com_acceleration_m_per_s2(state, targets, polygon, release)
        root_acceleration = config.root_kp_per_s2 * orientation_error_in_world(
            targets.root_orientation_in_world_xyzw, state.root_orientation_in_world_xyzw
        ) - config.root_kd_per_s * np.asarray(state.root_angular_velocity_in_world_rad_per_s)
        errors = DesiredJointPose(targets.joint_positions, self._actuated, model.dof_count).errors(
            state.joint_positions
        )
        joint_acceleration = (
            config.joint_kp_per_s2 * errors - config.joint_kd_per_s * dof_velocities
        )
        # A leg on the ground gives way to the contact and balance rows; a free leg tracks.
        joint_weights = self._upper_body_weights.copy()
        for side, mask in self._leg_masks.items():
            joint_weights[mask] = (
                config.stance_leg_weight_kg_m2
                if side in contacts
                else config.swing_leg_weight_kg_m2
            )
        solution = solve_whole_body(
            mass_matrix,
            gravity,
            velocities,
            contacts,
            feet,
            com_jacobian,
            com_acceleration,
            root_acceleration,
            joint_acceleration,
            joint_weights,
            standing_com_weight_kg(config, self._double_stance_s(state.time_s, len(contacts) == 2)),
            self._root_weight_kg_m2(state, polygon if len(contacts) == 2 else None),
            config,
        )
        self.last_solution = solution
        self._held = solution.torques_nm
        return SlowTerms(self._terms(solution.torques_nm), ())

    def torques(
        self,
        joint_positions: Mapping[str, np.ndarray | tuple[float, ...]],
        time_s: float,
        root_motion: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> ControlOutput:
        """The tick's held torques (the law has no per-step term)."""
        if self._held is None:
            raise RuntimeError("WholeBodyController.torques before the first update")
        total = self._held
        torques = {name: total[dofs] for name, dofs in self._joint_dofs.items()}
        return ControlOutput(
            torques, {"pid": np.zeros(self.model.dof_count), **self._terms(total)}, total, ()
        )

    def _stance_soles(
        self,
        state: CharacterState,
        targets: ControlTargets,
        linear: np.ndarray,
        angular: np.ndarray,
    ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Per contact side (the stance puts it down, its ankle under ``contact_height_m``):
        the sole corners' Jacobians (4, 3, n), the foot's (6, n) and the corners (4, 3) [m]."""
        model, config = self.model, self.config.whole_body
        contacts, feet, sole_corners = {}, {}, {}
        for side, link_name in FOOT_LINKS.items():
            link = model.link_index(link_name)
            ankle = state.link_frame_positions_in_world_m[link]
            if not (targets.stance.in_contact(Side(side)) and ankle[2] < config.contact_height_m):
                continue
            corners, *_ = sole_points_in_world_m(
                self._sole, ankle, state.link_orientations_in_world_xyzw[link]
            )
            sole_corners[side] = corners
            com = state.link_com_positions_in_world_m[link]
            contacts[side] = np.stack(
                [point_jacobian_on_link(linear[link], angular[link], com, p) for p in corners]
            )
            feet[side] = np.concatenate([linear[link], angular[link]])
        return contacts, feet, sole_corners

    def _root_weight_kg_m2(
        self, state: CharacterState, double_stance_polygon: np.ndarray | None
    ) -> float:
        """`hip_strategy_root_weight_kg_m2` for the character's capture point and the double
        stance's support polygon (None: not in a double stance)."""
        if double_stance_polygon is None:
            return hip_strategy_root_weight_kg_m2(self.config.whole_body, None)
        capture_point = capture_point_in_world_m(
            state.com_position_in_world_m,
            state.com_velocity_in_world_m_per_s,
            self.config.gravity_m_per_s2,
        )
        return hip_strategy_root_weight_kg_m2(
            self.config.whole_body,
            distance_outside_polygon_2d(capture_point, double_stance_polygon),
        )

    def _com_acceleration_m_per_s2(
        self,
        state: CharacterState,
        targets: ControlTargets,
        polygon: np.ndarray | None,
        walking_release: float = 0.0,
    ) -> np.ndarray:
        """The COM row's target [m/s^2, world]: a PD towards the COM target moved inside the
        contacts' support polygon (its velocity target zero when moved; None: no contact),
        plus eq 23's synchronising acceleration with ``lipm_sync``; in single stance the
        position gain across the root's target heading is scaled by
        ``single_stance_lateral_com_kp_scale``, and along it the row is released by
        ``walking_release`` (`walking_release_weight`) to a damping towards the velocity target
        as given."""
        config = self.config.whole_body
        com_target = np.array(targets.com_position_in_world_m, dtype=float)
        given_velocity_target = np.array(targets.com_velocity_in_world_m_per_s, dtype=float)
        com_velocity_target = given_velocity_target.copy()
        if polygon is not None:
            within = point_within_polygon_2d(com_target[:2], polygon, config.support_margin_m)
            if not np.array_equal(within, com_target[:2]):
                com_target[:2] = within
                com_velocity_target[:2] = 0.0
        lateral_axis = forward_axis = None
        single_stance = targets.stance.swing_side is not None
        if single_stance and (
            config.single_stance_lateral_com_kp_scale != 1 or walking_release > 0
        ):
            heading = root_heading_rad(targets.root_orientation_in_world_xyzw)
            forward_axis = np.array([math.cos(heading), math.sin(heading), 0.0])
            lateral_axis = np.array([-math.sin(heading), math.cos(heading), 0.0])
        com_velocity = state.com_velocity_in_world_m_per_s
        com_acceleration = com_row_acceleration_m_per_s2(
            config.com_kp_per_s2,
            config.com_kd_per_s,
            com_target - state.com_position_in_world_m,
            com_velocity_target - com_velocity,
            lateral_axis,
            config.single_stance_lateral_com_kp_scale,
            forward_axis,
            walking_release,
            given_velocity_target - com_velocity,
        )
        if config.lipm_sync and self.config.use_compensation:
            com_acceleration[:2] += self._lipm_sync_acceleration_m_per_s2(state, targets)
        return com_acceleration

    def _lipm_sync_acceleration_m_per_s2(
        self, state: CharacterState, targets: ControlTargets
    ) -> np.ndarray:
        """Eq 23's synchronising force over the body's mass [m/s^2, world x, y] in single
        stance, the stance ankle as the character's centre of pressure (as the paper's law
        takes it); zero in double stance or without an operator model."""
        if targets.human is None or targets.stance.swing_side is None:
            return np.zeros(2)
        stance = targets.stance.swing_side.other.value
        ankle = state.link_frame_positions_in_world_m[self.model.link_index(FOOT_LINKS[stance])]
        com_minus_cop = state.com_position_in_world_m - ankle
        force = lipm_sync_force_n(
            self.model.total_mass_kg,
            self.config.gravity_m_per_s2,
            targets.human.com_minus_cop_horizontal_m,
            targets.human.com_height_m,
            com_minus_cop,
            float(com_minus_cop[2]),
        )
        return force / self.model.total_mass_kg

    def _terms(self, torques_nm: np.ndarray) -> dict[str, np.ndarray]:
        terms = {name: np.zeros(self.model.dof_count) for name in SLOW_TERM_NAMES}
        terms[TERM] = torques_nm
        return terms

    def _dof_velocities(self, velocities: Mapping[str, np.ndarray]) -> np.ndarray:
        result = np.zeros(self.model.dof_count)
        for name, dofs in self._joint_dofs.items():
            result[dofs] = velocities[name]
        return result


# Either law's controller: what `control.loop.ControlLoop` and the teleop loop drive.
Controller = BalanceController | WholeBodyController
