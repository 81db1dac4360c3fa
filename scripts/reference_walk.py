"""Reference walking controllers on this character, with no operator: can it walk at all?

Run: ``PYTHONPATH=src python scripts/reference_walk.py --controller simbicon --candidate 155``
(a few seconds), or ``--search 300 [--jobs 2] [--fix NAME=VALUE ...]`` (about 10 minutes on
two cores).

No capture, processing or motion stage and none of section 6's terms: a textbook balance
controller alone, to measure whether this character, on the paper's ground, walks under plain
joint torques, and at which cadence (docs/walk-investigation.md, "Session 8"). Per physics step
(600 Hz), both controllers:
- hold the pelvis upright, facing +x, by a world-frame PD whose torque the stance hip
  delivers in single stance (tau_stance = -tau_pelvis - tau_swing: SIMBICON's torso rule)
  and both hips, half each, in double stance;
- hold every other joint by a PD in its own child frame, the swing foot level in the world.

They differ in where the swing foot goes:
- ``simbicon`` (Yin, Loken, van de Panne 2007): two states per step (four per stride), the
  swing leg lifting for ``swing_s`` (hip flexed, knee bent), then reaching until its foot
  touches (at least `SIMBICON_MIN_REACH_S`); the swing thigh's world angle is its nominal
  angle plus c_d d + c_v v, sagittal and lateral, with d the COM's offset from the stance
  ankle and v its velocity (the paper's eq 12 without the operator's terms); no double stance;
- ``dcm``: each single stance lasts at least ``single_stance_s`` (and
  `DCM_MIN_SINGLE_STANCE_S`) and ends when the swing foot touches, then ``double_stance_s``
  of double stance, passive or with a COM force (``double_stance_gain``,
  `double_stance_com_force_n`), ended sooner by the rear foot's unloading when
  ``double_stance_end_load_share`` is set; the swing ankle follows a path from where it
  lifted to the linear inverted pendulum's foot placement (`dcm_foot_placement_m`: the capture point
  predicted at the touchdown, plus the offsets of a steady gait of the given width and speed,
  kept within `DCM_MAX_STEP_WIDTH_M` and `DCM_MAX_STEP_LENGTH_M` and at least
  ``min_step_width_m`` out of the stance ankle), lifted by ``clearance_m`` and aimed
  `DCM_LANDING_DEPTH_M` into the ground once its time is up, through a two-link leg IK
  (`leg_ik`).

The character starts standing, moving sideways at ``lateral_speed0`` (an initial condition
set before the first step, towards the first stance foot; nothing is reset afterwards). A
search draws candidate parameter sets uniformly from the controller's `RANGES`, candidate k
with its own seed k, so a controller and a candidate number name one set on every machine.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing
import sys
from collections.abc import Callable
from typing import NoReturn

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.control.crvc import com_force_through_stance_leg
from styleteleop.control.damping import (
    capped_derivative_gains,
    character_free_body_dof_inertias_kg_m2,
)
from styleteleop.control.force_distribution import (
    SoleGeometry,
    bilinear_corner_loads_n,
    sole_forces_as_legs_torques,
    sole_forces_for_com_force,
    sole_points_in_world_m,
)
from styleteleop.motion.walker_legs import (
    ANKLE_HEIGHT_M,
    LEFT_SIGN,
    dcm_foot_placement_m,
    leg_ik,
    pendulum_time_constant_s,
    predicted_capture_point_m,
    steady_foot_offset_from_capture_point_m,
)
from styleteleop.sim.character import (
    FOOT_FORWARD_IN_FOOT,
    FOOT_LINKS,
    LEG_JOINTS,
    URDF_TO_WORLD_XYZW,
    Character,
    CharacterState,
)
from styleteleop.sim.fall import detect_fall
from styleteleop.sim.world import World, WorldConfig

URDF_TO_WORLD = Rotation.from_quat(URDF_TO_WORLD_XYZW)
# (low, high) of each searched parameter; the order is the draw order of a candidate's
# generator. Gains: Kp [N m/rad], Kd [N m s/rad]; the stance ankle's Kp is 3 times ankle_kp.
RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "simbicon": {
        "cd_sagittal": (0.0, 1.0),  # c_d [rad/m]
        "cv_sagittal": (0.0, 0.6),  # c_v [rad s/m]
        "cd_lateral": (0.0, 1.0),
        "cv_lateral": (0.0, 0.6),
        "swing_s": (0.2, 0.4),  # the lifting state's length [s]
        "swing_hip_rad": (0.2, 0.7),  # its thigh flexion from the vertical
        "swing_knee_rad": (-1.4, -0.5),
        "reach_hip_rad": (-0.3, 0.2),  # the reaching state's
        "stance_knee_rad": (-0.3, 0.0),
        "pelvis_lean_rad": (-0.05, 0.15),  # forward
        "pelvis_kp": (500.0, 3000.0),
        "pelvis_kd": (50.0, 300.0),
        "hip_kp": (300.0, 1200.0),
        "hip_kd": (10.0, 60.0),
        "knee_kp": (300.0, 1000.0),
        "knee_kd": (10.0, 50.0),
        "ankle_kp": (10.0, 100.0),
        "lateral_speed0": (0.1, 0.35),  # [m/s]
    },
    "dcm": {
        "step_width_m": (0.1, 0.25),
        "speed_m_per_s": (0.0, 0.5),
        "clearance_m": (0.03, 0.1),
        "pelvis_kp": (500.0, 3000.0),
        "pelvis_kd": (50.0, 300.0),
        "hip_kp": (200.0, 1000.0),
        "hip_kd": (5.0, 40.0),
        "knee_kp": (300.0, 1000.0),
        "knee_kd": (10.0, 40.0),
        "ankle_kp": (10.0, 100.0),
        "stance_knee_rad": (-0.3, 0.0),
        "lateral_speed0": (0.1, 0.3),
        "pelvis_lean_rad": (-0.05, 0.1),
        "min_step_width_m": (0.05, 0.15),  # the swing ankle at least this far out of the stance
        "time_constant_scale": (0.8, 1.3),  # on the pendulum's sqrt(z / g)
    },
}
# Parameters a search holds (``--fix`` may change them).
HELD: dict[str, dict[str, float]] = {
    # damping_cap c > 0: each joint PD's Kd at most c I_d / dt per DoF, I_d the DoF's
    # free-body inertia (control.damping, the loop's cap); 0: the PDs' Kd as drawn. The
    # pelvis PD (world frame, delivered by the hips) keeps its pelvis_kd, unless
    # pelvis_damping_capped is 1: then the cap holds on each delivering hip's DoFs too
    # (`_Pose.pelvis_torque_shares_in_world`; 0 reproduces the session-8 and -9 runs).
    "simbicon": {"damping_cap": 0.0, "pelvis_damping_capped": 0.0},
    "dcm": {
        "damping_cap": 0.0,
        "pelvis_damping_capped": 0.0,
        "single_stance_s": 0.45,
        "double_stance_s": 0.0,
        "double_stance_gain": 0.0,  # 0: a passive double stance
        "double_stance_max_force_n": 100.0,
        # 1: that force delivered by sole loads and friction (control.force_distribution)
        # over each foot's half of the weight at its sole's centre; 0: through welded feet
        "double_stance_through_soles": 0.0,
        # s > 0: the double stance also ends, after DCM_MIN_DOUBLE_STANCE_S, once the rear
        # foot carries less than this share of the two feet's measured normal force.
        "double_stance_end_load_share": 0.0,
        # d: the pendulum pivots at a point this far ahead of the stance ankle, along its
        # foot, and each swing foot lands with that point (not its ankle) on the placement;
        # 0: on the ankle (the session-8 runs). The measured centre of pressure of candidate
        # 253's single stances sits 0.041 m ahead of the ankle on average (sd 0.008 m).
        "pivot_ahead_of_ankle_m": 0.0,
        # g > 0: the gait's offsets are built for speed_m_per_s + g x (speed_m_per_s - the
        # COM's speed over the last step) (`_Dcm._gait_speed_m_per_s`); 0: speed_m_per_s.
        "speed_feedback_gain": 0.0,
    },
}
REACH_KNEE_RAD = -0.05
ANKLE_KD = 0.3  # the foot's inertia is ~0.0009 kg m^2: Kd dt / I = 0.56 at 600 Hz
UPPER_BODY_GAINS = {  # (Kp, Kd), each joint held at its rest rotation
    "chest": (600.0, 10.0),
    "neck": (30.0, 0.5),
    "right_shoulder": (60.0, 1.0),
    "left_shoulder": (60.0, 1.0),
}
ELBOW_TARGET_RAD, ELBOW_KP, ELBOW_KD = 0.2, 30.0, 0.5
OTHER_SIDE = {"left": "right", "right": "left"}
# The pendulum's height (walker_legs.COM_HEIGHT_OVER_ANKLE_M, 0.82 m): the standing COM is
# 0.842 m over the ankles; the search scales the time constant by 0.8-1.3
# (``time_constant_scale``), which covers the difference.
GRAVITY_M_PER_S2 = WorldConfig().gravity_m_per_s2
SIMBICON_MIN_REACH_S = 0.02  # a touch sooner after the lift ends does not end the step
DCM_MAX_STEP_WIDTH_M, DCM_MAX_STEP_LENGTH_M = 0.4, 0.45
DCM_MIN_SINGLE_STANCE_S = 0.2  # a touch before this does not end the single stance
DCM_MIN_DOUBLE_STANCE_S = 0.05  # the landing's first loads do not end the double stance
SOLE = SoleGeometry()  # this character's foot (its defaults, checked against PyBullet)
DCM_LANDING_DEPTH_M = 0.02  # after single_stance_s the swing ankle is aimed this far down
DCM_MAX_SPEED_CORRECTION_M_PER_S = 0.5  # speed_feedback_gain's correction at most this


def candidate(controller: str, number: int) -> dict[str, float]:
    """The search's parameter set ``number``: each value uniform in its range, then the held
    ones."""
    rng = np.random.default_rng(number)
    drawn = {
        name: float(rng.uniform(low, high)) for name, (low, high) in RANGES[controller].items()
    }
    return {**drawn, **HELD[controller]}


def swing_thigh_in_world(
    flexion_rad: float,
    com_offset_from_stance_ankle_m: np.ndarray,
    com_velocity_m_per_s: np.ndarray,
    params: dict[str, float],
) -> Rotation:
    """SIMBICON's swing thigh target in the world (facing +x): flexed forward by
    ``flexion_rad`` + c_d d_x + c_v v_x, swung sideways (towards +y) by c_d d_y + c_v v_y."""
    d, v = com_offset_from_stance_ankle_m, com_velocity_m_per_s
    sagittal = flexion_rad + params["cd_sagittal"] * d[0] + params["cv_sagittal"] * v[0]
    lateral = params["cd_lateral"] * d[1] + params["cv_lateral"] * v[1]
    # A rotation about world -y moves the foot forward, about +x towards +y.
    swing = Rotation.from_rotvec([lateral, 0.0, 0.0]) * Rotation.from_rotvec([0.0, -sagittal, 0.0])
    return swing * URDF_TO_WORLD


def double_stance_capture_point_target_m(
    stance_ankle_m: np.ndarray,
    stance_side: str,
    single_stance_s: float,
    time_constant_s: float,
    step_width_m: float,
    speed_m_per_s: float,
) -> np.ndarray:
    """Where the capture point is when a steady single stance on ``stance_side`` starts [m,
    horizontal, world]: that foot landed at the steady offset from it
    (`steady_foot_offset_from_capture_point_m`), so it lies ahead of and inside the ankle."""
    return np.asarray(stance_ankle_m) - steady_foot_offset_from_capture_point_m(
        stance_side, single_stance_s, time_constant_s, step_width_m, speed_m_per_s
    )


def double_stance_com_force_n(
    capture_point_m: np.ndarray,
    capture_point_target_m: np.ndarray,
    mass_kg: float,
    time_constant_s: float,
    gain: float,
    max_force_n: float,
) -> np.ndarray:
    """The horizontal virtual force on the COM during a double stance [N, world]: gain x
    m / T_c^2 x (target - capture point), cut to at most ``max_force_n``. On the pendulum
    x'' = (x - r) / T_c^2 + F / m the capture point xi = x + T_c x' moves as
    xi' = (xi - r) / T_c + F T_c / m: this force moves it as a centre of pressure moved from
    r by ``gain`` x (xi - target), away from the target, would."""
    force = (
        gain
        * mass_kg
        / time_constant_s**2
        * (np.asarray(capture_point_target_m) - np.asarray(capture_point_m))
    )
    norm = float(np.linalg.norm(force))
    return force * (max_force_n / norm) if norm > max_force_n else force


def stance_hip_torque_in_world(
    pelvis_torque_in_world: np.ndarray, swing_hip_torque_in_world: np.ndarray
) -> np.ndarray:
    """SIMBICON's torso rule: a hip's torque acts as -tau on the pelvis, so the stance hip's
    -tau_pelvis - tau_swing makes the two hips together put tau_pelvis on it [N m, world]."""
    return -np.asarray(pelvis_torque_in_world) - np.asarray(swing_hip_torque_in_world)


def spherical_pd_torque_in_child(
    rotation_xyzw, target: Rotation, velocity_in_child, kp: float, kd: float
) -> np.ndarray:
    """Kp log(q^-1 q_target) - Kd omega, in the joint's child frame [N m]: the error of
    `pid.spherical_joint_errors_in_child`, on a target that is already a Rotation (passing it
    there as a quaternion changes the last bits, and these runs are chaotic in them)."""
    error_in_child = (Rotation.from_quat(rotation_xyzw).inv() * target).as_rotvec()
    return kp * error_in_child - kd * np.asarray(velocity_in_child)


class _Pose:
    """One physics step's reads of the character, and the PD helpers on them."""

    def __init__(self, state, model, max_kd_per_dof: np.ndarray | None = None) -> None:
        self.state, self.model = state, model
        self.joints = state.joint_positions
        self.velocities = state.joint_velocities_in_child_rad_per_s
        self.max_kd_per_dof = max_kd_per_dof  # (dofs,) [N m s/rad]; None: uncapped

    def _kd(self, name: str, kd: float) -> np.ndarray:
        """The joint's Kd per DoF [N m s/rad], within ``max_kd_per_dof`` when there is one."""
        dofs = self.model.dof_slice(name)
        if self.max_kd_per_dof is None:
            return np.full(dofs.stop - dofs.start, kd)
        return np.minimum(kd, self.max_kd_per_dof[dofs])

    def link_in_world(self, name: str) -> Rotation:
        return Rotation.from_quat(
            self.state.link_orientations_in_world_xyzw[self.model.link_index(name)]
        )

    def link_position_m(self, name: str) -> np.ndarray:
        return self.state.link_frame_positions_in_world_m[self.model.link_index(name)]

    def pd(self, name: str, target: Rotation, kp: float, kd: float) -> np.ndarray:
        return spherical_pd_torque_in_child(
            self.joints[name], target, self.velocities[name], kp, self._kd(name, kd)
        )

    def revolute_pd(self, name: str, target_rad: float, kp: float, kd: float) -> np.ndarray:
        return np.array(
            [
                kp * (target_rad - self.joints[name][0])
                - self._kd(name, kd)[0] * self.velocities[name][0]
            ]
        )

    def knees(self, swing: str, swing_knee_rad: float, params) -> dict[str, np.ndarray]:
        """Both knees' PDs: the swing knee to its target, the stance knee to its bend."""
        stance = OTHER_SIDE[swing]
        return {
            f"{side}_knee": self.revolute_pd(
                f"{side}_knee", target, params["knee_kp"], params["knee_kd"]
            )
            for side, target in ((swing, swing_knee_rad), (stance, params["stance_knee_rad"]))
        }

    def pelvis_torque_shares_in_world(
        self, params: dict[str, float], delivering_hips: tuple[str, ...]
    ) -> dict[str, np.ndarray]:
        """Each delivering hip's (by side) equal share of the pelvis PD [N m, world]: to
        upright, facing +x, leaning forward by ``pelvis_lean_rad``.

        With a Kd cap and ``pelvis_damping_capped``, each share's damping is capped per DoF
        of its own hip, in the hip's child frame: the torque acts across that joint, on the
        pelvis and its thigh, and an uncapped pelvis_kd of 50-300 N m s/rad, against the
        hips' free-body inertias of 0.01-0.19 kg m^2, buzzed the feet's loads at 300 Hz
        (90 <-> 850 N, session 10)."""
        target = Rotation.from_rotvec([0.0, params["pelvis_lean_rad"], 0.0]) * URDF_TO_WORLD
        pelvis = Rotation.from_quat(self.state.root_orientation_in_world_xyzw)
        error = (target * pelvis.inv()).as_rotvec()
        angular_velocity = np.array(self.state.root_angular_velocity_in_world_rad_per_s)
        kd = params["pelvis_kd"]
        if self.max_kd_per_dof is None or params["pelvis_damping_capped"] <= 0:
            whole = params["pelvis_kp"] * error - kd * angular_velocity
            return {side: whole / len(delivering_hips) for side in delivering_hips}
        share = 1.0 / len(delivering_hips)
        shares = {}
        for side in delivering_hips:
            hip_frame = self.link_in_world(f"{side}_hip")
            max_kd = self.max_kd_per_dof[self.model.dof_slice(f"{side}_hip")] / share
            velocity_in_hip = hip_frame.inv().apply(angular_velocity)
            shares[side] = share * (
                params["pelvis_kp"] * error
                - hip_frame.apply(np.minimum(kd, max_kd) * velocity_in_hip)
            )
        return shares

    def upper_body_torques(self) -> dict[str, np.ndarray]:
        torques = {
            name: self.pd(name, Rotation.identity(), kp, kd)
            for name, (kp, kd) in UPPER_BODY_GAINS.items()
        }
        for name in ("right_elbow", "left_elbow"):
            torques[name] = self.revolute_pd(name, ELBOW_TARGET_RAD, ELBOW_KP, ELBOW_KD)
        return torques

    def stance_and_swing_hips(
        self, stance: str, swing_thigh_in_world: Rotation, pelvis_torque, params
    ) -> dict[str, np.ndarray]:
        """The swing hip's PD to its world-frame thigh target, the stance hip's torso rule."""
        swing = OTHER_SIDE[stance]
        pelvis = Rotation.from_quat(self.state.root_orientation_in_world_xyzw)
        swing_hip = self.pd(
            f"{swing}_hip", pelvis.inv() * swing_thigh_in_world, params["hip_kp"], params["hip_kd"]
        )
        swing_hip_in_world = self.link_in_world(f"{swing}_hip").apply(swing_hip)
        stance_hip = (
            self.link_in_world(f"{stance}_hip")
            .inv()
            .apply(stance_hip_torque_in_world(pelvis_torque, swing_hip_in_world))
        )
        return {f"{swing}_hip": swing_hip, f"{stance}_hip": stance_hip}

    def level_swing_ankle(self, swing: str, params) -> np.ndarray:
        level_foot_in_shank = self.link_in_world(f"{swing}_knee").inv() * URDF_TO_WORLD
        return self.pd(f"{swing}_ankle", level_foot_in_shank, params["ankle_kp"], ANKLE_KD)

    def stance_ankle(self, side: str, params) -> np.ndarray:
        return self.pd(f"{side}_ankle", Rotation.identity(), 3.0 * params["ankle_kp"], ANKLE_KD)


class _Simbicon:
    def __init__(self, params: dict[str, float]) -> None:
        self.params = params
        self.stance, self.lifting, self.state_time_s, self.steps = "left", True, 0.0, 0

    def step(self, pose: _Pose, dt: float) -> dict[str, np.ndarray]:
        params, swing = self.params, OTHER_SIDE[self.stance]
        self.state_time_s += dt
        if self.lifting and self.state_time_s >= params["swing_s"]:
            self.lifting = False
        elif (
            not self.lifting
            and pose.state.feet_in_contact[swing]
            and self.state_time_s > params["swing_s"] + SIMBICON_MIN_REACH_S
        ):
            self.stance, swing = swing, self.stance
            self.lifting, self.state_time_s, self.steps = True, 0.0, self.steps + 1
        stance, state = self.stance, pose.state
        pelvis_torque = pose.pelvis_torque_shares_in_world(params, (stance,))[stance]
        stance_ankle = pose.link_position_m(f"{stance}_ankle")
        thigh = swing_thigh_in_world(
            params["swing_hip_rad"] if self.lifting else params["reach_hip_rad"],
            state.com_position_in_world_m[:2] - stance_ankle[:2],
            state.com_velocity_in_world_m_per_s[:2],
            params,
        )
        torques = pose.stance_and_swing_hips(stance, thigh, pelvis_torque, params)
        swing_knee_rad = params["swing_knee_rad"] if self.lifting else REACH_KNEE_RAD
        torques.update(pose.knees(swing, swing_knee_rad, params))
        torques[f"{swing}_ankle"] = pose.level_swing_ankle(swing, params)
        torques[f"{stance}_ankle"] = pose.stance_ankle(stance, params)
        return {**torques, **pose.upper_body_torques()}


class _Dcm:
    def __init__(self, params: dict[str, float]) -> None:
        self.params = params
        self.stance, self.phase_time_s, self.steps = "left", 0.0, 0
        self.double_stance_left_s: float | None = None
        self.lift_off_ankle_m: np.ndarray | None = None
        self.last_touchdown: tuple[float, float] | None = None  # (time [s], COM x [m])
        self.last_step_speed_m_per_s: float | None = None  # the COM's, touchdown to touchdown

    def step(self, pose: _Pose, dt: float) -> dict[str, np.ndarray]:
        params, swing, state = self.params, OTHER_SIDE[self.stance], pose.state
        single_stance_s = params["single_stance_s"]
        if self.lift_off_ankle_m is None:
            self.lift_off_ankle_m = pose.link_position_m(f"{swing}_ankle").copy()
        self.phase_time_s += dt
        if (
            self.double_stance_left_s is None
            and self.phase_time_s > DCM_MIN_SINGLE_STANCE_S
            and self.phase_time_s >= single_stance_s
            and state.feet_in_contact[swing]
        ):
            self.stance, swing = swing, self.stance
            self.phase_time_s, self.steps = 0.0, self.steps + 1
            self.double_stance_left_s = params["double_stance_s"]
            self._note_touchdown(state.time_s, float(state.com_position_in_world_m[0]))
        if self.double_stance_left_s is not None:
            self.double_stance_left_s -= dt
            if self.double_stance_left_s <= 0 or self._rear_foot_unloaded(state, swing):
                self.double_stance_left_s, self.phase_time_s = None, 0.0
                self.lift_off_ankle_m = pose.link_position_m(f"{swing}_ankle").copy()
        stance = self.stance
        double_stance = self.double_stance_left_s is not None
        pelvis_shares = pose.pelvis_torque_shares_in_world(
            params, (stance, swing) if double_stance else (stance,)
        )
        if double_stance:
            # Each hip puts its half of the pelvis torque on it (as crvc.root_torque_as_hip_
            # torque_in_child, here in scipy's rotations, in which the session-8 runs were
            # measured).
            torques = {
                f"{side}_hip": pose.link_in_world(f"{side}_hip").inv().apply(-share)
                for side, share in pelvis_shares.items()
            }
            swing_knee_rad = params["stance_knee_rad"]
            torques[f"{swing}_ankle"] = pose.stance_ankle(swing, params)
            weight_shift = self._double_stance_torques(pose, stance)
        else:
            weight_shift = {}
            thigh, swing_knee_rad = leg_ik(
                pose.link_position_m(f"{swing}_hip"), self._swing_ankle_target_m(pose, swing)
            )
            torques = pose.stance_and_swing_hips(stance, thigh, pelvis_shares[stance], params)
            torques[f"{swing}_ankle"] = pose.level_swing_ankle(swing, params)
        torques.update(pose.knees(swing, swing_knee_rad, params))
        torques[f"{stance}_ankle"] = pose.stance_ankle(stance, params)
        for name, extra in weight_shift.items():
            torques[name] = torques[name] + extra
        return {**torques, **pose.upper_body_torques()}

    def _rear_foot_unloaded(self, state, rear: str) -> bool:
        """The double stance's load rule (``double_stance_end_load_share``), once it has
        lasted `DCM_MIN_DOUBLE_STANCE_S`."""
        share = self.params["double_stance_end_load_share"]
        elapsed_s = self.params["double_stance_s"] - self.double_stance_left_s
        if share <= 0 or elapsed_s < DCM_MIN_DOUBLE_STANCE_S:
            return False
        loads = state.foot_normal_forces_n
        total = loads["left"] + loads["right"]
        return total > 0 and loads[rear] / total < share

    def _note_touchdown(self, time_s: float, com_x_m: float) -> None:
        if self.last_touchdown is not None and time_s > self.last_touchdown[0]:
            last_time_s, last_com_x_m = self.last_touchdown
            self.last_step_speed_m_per_s = (com_x_m - last_com_x_m) / (time_s - last_time_s)
        self.last_touchdown = (time_s, com_x_m)

    def _gait_speed_m_per_s(self) -> float:
        """The speed the steady offsets are built for [m/s]: ``speed_m_per_s``, plus
        ``speed_feedback_gain`` times its shortfall over the last step (within
        `DCM_MAX_SPEED_CORRECTION_M_PER_S`): the pendulum's model is not the body, so the
        offsets alone leave the walker at another speed than the one asked."""
        speed, gain = self.params["speed_m_per_s"], self.params["speed_feedback_gain"]
        if gain <= 0 or self.last_step_speed_m_per_s is None:
            return speed
        correction = gain * (speed - self.last_step_speed_m_per_s)
        limit = DCM_MAX_SPEED_CORRECTION_M_PER_S
        return speed + float(np.clip(correction, -limit, limit))

    def _time_constant_s(self) -> float:
        return pendulum_time_constant_s(self.params["time_constant_scale"], GRAVITY_M_PER_S2)

    def _double_stance_is_passive(self) -> bool:
        return self.params["double_stance_gain"] <= 0

    def _placement_period_s(self) -> float:
        """A passive double stance counts in the step's period; a controlled one hands the
        single stance its steady start, so the period is the single stance's."""
        params = self.params
        passive = self._double_stance_is_passive()
        return params["single_stance_s"] + (params["double_stance_s"] if passive else 0.0)

    def _double_stance_torques(self, pose: _Pose, stance: str) -> dict[str, np.ndarray]:
        """`double_stance_com_force_n` through the legs (`com_force_as_leg_torques`), its
        target `double_stance_capture_point_target_m` on the new stance foot."""
        params, state = self.params, pose.state
        if self._double_stance_is_passive():
            return {}
        time_constant_s = self._time_constant_s()
        target = double_stance_capture_point_target_m(
            self._pivot_m(pose, stance),
            stance,
            params["single_stance_s"],
            time_constant_s,
            params["step_width_m"],
            self._gait_speed_m_per_s(),
        )
        capture_point = (
            state.com_position_in_world_m[:2]
            + time_constant_s * state.com_velocity_in_world_m_per_s[:2]
        )
        force = double_stance_com_force_n(
            capture_point,
            target,
            pose.model.total_mass_kg,
            time_constant_s,
            params["double_stance_gain"],
            params["double_stance_max_force_n"],
        )
        force = np.array([force[0], force[1], 0.0])
        return com_force_as_leg_torques(pose, force, params["double_stance_through_soles"] > 0)

    def _pivot_offset_m(self, pose: _Pose, side: str) -> np.ndarray:
        """``pivot_ahead_of_ankle_m`` along that foot's horizontal forward axis [m, world]."""
        forward = pose.link_in_world(FOOT_LINKS[side]).apply(FOOT_FORWARD_IN_FOOT)[:2]
        length = float(np.linalg.norm(forward))
        if length < 1e-6:  # a foot standing on its toes or heel: straight ahead
            return np.array([self.params["pivot_ahead_of_ankle_m"], 0.0])
        return self.params["pivot_ahead_of_ankle_m"] * forward / length

    def _pivot_m(self, pose: _Pose, side: str) -> np.ndarray:
        """Where the pendulum on that foot pivots [m, horizontal, world]."""
        return pose.link_position_m(f"{side}_ankle")[:2] + self._pivot_offset_m(pose, side)

    def _swing_ankle_target_m(self, pose: _Pose, swing: str) -> np.ndarray:
        """On the path from the lift-off to the foot placement, which is re-aimed every step."""
        params, state = self.params, pose.state
        single_stance_s = params["single_stance_s"]
        time_constant_s = self._time_constant_s()
        pivot = self._pivot_m(pose, OTHER_SIDE[swing])
        capture_point = predicted_capture_point_m(
            state.com_position_in_world_m[:2] - pivot,
            state.com_velocity_in_world_m_per_s[:2],
            max(single_stance_s - self.phase_time_s, 0.0),
            time_constant_s,
        )
        placement = dcm_foot_placement_m(
            capture_point,
            swing,
            self._placement_period_s(),
            time_constant_s,
            params["step_width_m"],
            self._gait_speed_m_per_s(),
        )
        # No crossing under the stance foot, no step longer than the leg.
        outward_m = LEFT_SIGN[swing] * placement[1]
        placement[1] = LEFT_SIGN[swing] * np.clip(
            outward_m, params["min_step_width_m"], DCM_MAX_STEP_WIDTH_M
        )
        placement[0] = np.clip(placement[0], -DCM_MAX_STEP_LENGTH_M, DCM_MAX_STEP_LENGTH_M)
        progress = min(self.phase_time_s / single_stance_s, 1.0)
        eased = progress * progress * (3.0 - 2.0 * progress)
        lift_off = self.lift_off_ankle_m[:2]
        landing_ankle = pivot + placement - self._pivot_offset_m(pose, swing)
        horizontal = lift_off + eased * (landing_ankle - lift_off)
        height = ANKLE_HEIGHT_M + params["clearance_m"] * math.sin(math.pi * progress)
        if progress >= 1.0:
            height -= DCM_LANDING_DEPTH_M
        return np.array([horizontal[0], horizontal[1], height])


def com_force_as_leg_torques(
    pose: _Pose, force_in_world_n: np.ndarray, through_soles: bool
) -> dict[str, np.ndarray]:
    """Each leg joint's torque [N m, child frame] that pushes the COM with the force: half of
    it through each leg as eq 17's -J^T f on a leg taken as welded to the ground, or, with
    ``through_soles``, by the soles' loads and friction (`_sole_force_leg_torques`)."""
    state = pose.state
    if through_soles:
        legs = _sole_force_leg_torques(pose, force_in_world_n)
    else:
        legs = {
            side: com_force_through_stance_leg(
                0.5 * force_in_world_n,
                state.com_position_in_world_m,
                state.dof_axes_in_world,
                state.dof_origins_in_world_m,
                pose.model.dof_mask(names),
            )
            for side, names in LEG_JOINTS.items()
        }
    return {
        name: legs[side][pose.model.dof_slice(name)]
        for side, names in LEG_JOINTS.items()
        for name in names
    }


def _sole_force_leg_torques(pose: _Pose, force_in_world_n: np.ndarray) -> dict[str, np.ndarray]:
    """Each leg's (dofs,) torques that deliver the COM force by its sole's loads and friction
    (`force_distribution.sole_forces_for_com_force`), each foot's baseline half the weight at
    its sole's centre."""
    state, sole = pose.state, SOLE
    half_weight_n = 0.5 * pose.model.total_mass_kg * GRAVITY_M_PER_S2
    soles = {
        side: sole_points_in_world_m(
            sole,
            pose.link_position_m(FOOT_LINKS[side]),
            state.link_orientations_in_world_xyzw[pose.model.link_index(FOOT_LINKS[side])],
        )[:2]
        for side in LEG_JOINTS
    }
    split = sole_forces_for_com_force(
        force_in_world_n,
        state.com_position_in_world_m,
        np.array([corners for corners, _ in soles.values()]),
        np.array([centre for _, centre in soles.values()]),
        np.array([bilinear_corner_loads_n(half_weight_n, np.zeros(2), sole) for _ in soles]),
    )
    legs = sole_forces_as_legs_torques(
        split,
        list(soles.values()),
        state.dof_axes_in_world,
        state.dof_origins_in_world_m,
        [pose.model.dof_mask(LEG_JOINTS[side]) for side in soles],
    )
    return dict(zip(soles, legs, strict=True))


CONTROLLERS = {"simbicon": _Simbicon, "dcm": _Dcm}


def simulate(
    controller: str,
    params: dict[str, float],
    duration_s: float,
    on_step: Callable[[CharacterState], None] | None = None,
) -> dict:
    """Walk for up to ``duration_s``: the fall time (None if it stood), steps, COM travel.
    ``on_step`` sees each physics step's state before its torques are computed."""
    with World() as world:
        character = Character(world)
        walker = CONTROLLERS[controller](params)
        world.bullet.resetBaseVelocity(
            character.body_id,
            [0.0, params["lateral_speed0"], 0.0],
            [0.0, 0.0, 0.0],
            physicsClientId=world.client_id,
        )
        start = character.read_state().com_position_in_world_m.copy()
        fall_time_s = None
        dt = world.config.timestep_s
        for _ in range(round(duration_s / dt)):
            state = character.read_state()
            if detect_fall(state):
                fall_time_s = state.time_s
                break
            if on_step is not None:
                on_step(state)
            max_kd = (
                capped_derivative_gains(
                    np.inf,
                    character_free_body_dof_inertias_kg_m2(state, character.model),
                    dt,
                    params["damping_cap"],
                )
                if params["damping_cap"] > 0
                else None
            )
            character.command_torques(walker.step(_Pose(state, character.model, max_kd), dt))
            character.send_held_torques()
            world.step()
        travel = state.com_position_in_world_m[:2] - start[:2]
    return {
        "fall_time_s": fall_time_s,
        "steps": walker.steps,
        "travel_x_m": float(travel[0]),
        "travel_y_m": float(travel[1]),
    }


def _run_candidate(job: tuple[str, int, dict[str, float], float]) -> tuple[int, dict]:
    controller, number, fixed, duration_s = job
    return number, simulate(controller, {**candidate(controller, number), **fixed}, duration_s)


def _fail(message: str) -> NoReturn:
    print(f"reference_walk: {message}", file=sys.stderr)
    sys.exit(2)


def _parse_assignments(controller: str, items: list[str]) -> dict[str, float]:
    names = [*RANGES[controller], *HELD[controller]]
    values = {}
    for item in items:
        name, _, value = item.partition("=")
        if name not in names:
            _fail(f"--fix {item!r}: {controller} has no parameter {name!r}; it has {names}")
        try:
            values[name] = float(value)
        except ValueError:
            _fail(f"--fix {item!r}: the value is not a number")
    return values


def _describe(result: dict, duration_s: float) -> str:
    fall = result["fall_time_s"]
    up = f"fell at {fall:.2f} s" if fall is not None else f"up all {duration_s:g} s"
    return (
        f"{up}, {result['steps']} steps, COM travel x {result['travel_x_m']:+.2f} m "
        f"y {result['travel_y_m']:+.2f} m"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", choices=sorted(CONTROLLERS), default="simbicon")
    parser.add_argument("--duration", type=float, default=20.0, help="seconds (default 20)")
    parser.add_argument("--candidate", type=int, help="run the search's parameter set N")
    parser.add_argument("--search", type=int, metavar="N", help="run candidates 0..N-1")
    parser.add_argument(
        "--fix",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="hold a parameter at a value (repeatable)",
    )
    parser.add_argument("--jobs", type=int, default=1, help="worker processes for --search")
    args = parser.parse_args()
    fixed = _parse_assignments(args.controller, args.fix)
    if (args.candidate is None) == (args.search is None):
        _fail("give one of --candidate N or --search N")
    if not args.duration > 0:
        _fail(f"--duration {args.duration:g}: must be > 0 s")
    if args.candidate is not None and args.candidate < 0:
        _fail(f"--candidate {args.candidate}: must be >= 0")
    if args.search is not None and args.search < 1:
        _fail(f"--search {args.search}: must be >= 1")
    if args.jobs < 1:
        _fail(f"--jobs {args.jobs}: must be >= 1")
    if args.candidate is not None:
        params = {**candidate(args.controller, args.candidate), **fixed}
        print("parameters:", ", ".join(f"{k}={v:.3f}" for k, v in params.items()))
        result = simulate(args.controller, params, args.duration)
        print(f"{args.controller} candidate {args.candidate}:", _describe(result, args.duration))
        return
    jobs = [(args.controller, number, fixed, args.duration) for number in range(args.search)]
    with multiprocessing.Pool(args.jobs) as pool:
        results = dict(pool.imap_unordered(_run_candidate, jobs))

    def time_up(number: int) -> float:
        fall = results[number]["fall_time_s"]
        return args.duration if fall is None else fall

    ranked = sorted(results, key=time_up, reverse=True)
    stood = sum(results[n]["fall_time_s"] is None for n in results)
    fixed_text = ", ".join(args.fix) or "nothing fixed"
    print(
        f"{args.controller}, {args.search} candidates ({fixed_text}): "
        f"{stood} up all {args.duration:g} s"
    )
    if stood:
        speeds = sorted(
            results[n]["travel_x_m"] / args.duration
            for n in results
            if results[n]["fall_time_s"] is None
        )
        print(
            f"  their mean speed along x [m/s]: min {speeds[0]:+.2f}, "
            f"median {speeds[len(speeds) // 2]:+.2f}, max {speeds[-1]:+.2f}"
        )
    for number in ranked[:5]:
        print(f"  candidate {number}:", _describe(results[number], args.duration))


if __name__ == "__main__":
    main()
