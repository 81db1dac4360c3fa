"""The body balance and synchronization controller, paper §6 (eq 13-28).

tau_d = tau_PID + tau_g + tau_r + tau_fr (eq 18), plus the model-based compensation of §6.3,
every term computed by its own function and returned by name, and the stance ankles kept
within the foot-flip bound of §6.4. The controller sees the character only through the
CharacterState / joint positions and the CharacterModel it is given: it never calls PyBullet.

Two rates (§6.1: eq 13 runs "for each joint DOF at each timestep of simulation"):
``update`` runs once per control tick (133 Hz) and computes the slow terms (gravity,
CR-VC, compensation), which are then held; ``torques`` runs at the PID's rate
(``pid_rate_hz``, the physics rate by default) on the latest desired pose and the joint
positions read at that step, and adds the held terms.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.control.bounds import (
    clamp_norm,
    foot_flip_torque_nm,
    footplate_distance_m,
    loaded_foot_roll_torque_nm,
    sole_bounded_ankle_torque_in_world,
)
from styleteleop.control.compensation import ipm_ankle_torque_in_world, lipm_sync_force_n
from styleteleop.control.crvc import (
    com_force_through_stance_leg,
    com_virtual_force_n,
    orientation_error_in_world,
    root_gains_per_world_axis,
    root_torque_as_hip_torque_in_child,
    root_virtual_torque_nm,
    stance_leg_weights,
)
from styleteleop.control.damping import (
    TWIST_SUFFIX,
    capped_derivative_gains,
    character_free_body_dof_inertias_kg_m2,
    damping_caps_per_dof,
)
from styleteleop.control.force_distribution import (
    SoleGeometry,
    bilinear_corner_loads_n,
    centre_of_pressure_shift_m,
    sole_force_blend,
    sole_forces_as_legs_torques,
    sole_forces_for_com_force,
    sole_points_in_world_m,
)
from styleteleop.control.gravity import (
    double_stance_support_points_in_world_m,
    gravity_compensation_torques,
    stance_leg_weight_support_torques,
)
from styleteleop.control.pid import DesiredJointPose, JointPid, PidGains
from styleteleop.control.targets import ControlTargets
from styleteleop.control.whole_body import WholeBodyConfig
from styleteleop.motion.stance import StanceState
from styleteleop.processing import quaternion
from styleteleop.sim.character import (
    FOOT_FORWARD_IN_FOOT,
    FOOT_LINKS,
    LEG_JOINTS,
    CharacterModel,
    CharacterState,
)

# Table 3 of the paper, per joint kind (both sides share a kind's gains): Kp, Ki, Kd.
TABLE3_PID_GAINS: dict[str, PidGains] = {
    "chest": PidGains(2500.0, 40.0, 36.0),
    "neck": PidGains(30.0, 5.0, 3.0),
    "hip": PidGains(500.0, 100.0, 20.0),
    "knee": PidGains(360.0, 72.0, 20.0),
    "ankle": PidGains(60.0, 15.0, 2.0),
    "shoulder": PidGains(60.0, 15.0, 7.0),
    "elbow": PidGains(60.0, 15.0, 1.0),
}
# The defaults: Table 3 except where scripts/tune_stand.py measured that it cannot hold this
# character (README, "Deviations from the paper"): with the root free, chest Kd 36 (and 30, 20,
# 15) falls within 3.3-5.4 s under PID + gravity compensation, Kd 10 stands (part B).
DEFAULT_PID_GAINS: dict[str, PidGains] = {**TABLE3_PID_GAINS, "chest": PidGains(2500.0, 40.0, 10.0)}
# The hip twist (I ~ 0.02 kg m^2 about the thigh) is where eq 13's difference term buzzed on
# the noisy standing operator: capped at 0.2 there, 0.5 on every other DoF (README,
# "Deviations"; ControllerConfig documents the measurement).
DEFAULT_DAMPING_CAP_OVERRIDES: dict[str, float] = {"hip.twist": 0.2}
SLOW_TERM_NAMES = (
    "gravity",
    "crvc_force",
    "crvc_torque",
    "compensation",
    "ankle_cop",
    "whole_body",
)
TERM_NAMES = ("pid", *SLOW_TERM_NAMES)
IPM_OFFSET_SOURCES = ("measured", "desired")
ANKLE_FLIP_BOUNDS = ("whole_body", "load_share")
WEIGHT_SUPPORT_POINTS = ("com", "feet")
CRVC_FORCE_REALISATIONS = ("welded_feet", "double_stance_soles", "stance_soles")
STANCE_HIP_LAWS = ("pid", "torso_rule")
# "paper": section 6's law (this class); "whole_body": `control.whole_body_controller`.
CONTROLLER_LAWS = ("paper", "whole_body")


def supporting_stance(stance: StanceState, feet_in_contact: Mapping[str, bool]) -> StanceState:
    """The feet of ``stance`` that touch the ground, as a stance: a double stance with one
    foot lifted is that other foot's single stance. A stance none of whose feet touch (a
    landing not yet made, a hop) is kept as it is."""
    touching = [side for side in ("left", "right") if feet_in_contact[side]]
    if stance is StanceState.DOUBLE_STANCE and len(touching) == 1:
        return StanceState.LEFT_STANCE if touching[0] == "left" else StanceState.RIGHT_STANCE
    return stance


def double_stance_leg_pid_scale(load_share: float, full_pid_share: float) -> float:
    """The factor on a leg's PID torque in double stance: min(1, w / w_full), w its share.

    The paper is silent. A leg's PID holds its foot where the reference puts it; when the
    COM has moved over the other foot (the weight shift before a lift, section 5.1), a
    stiff leg that still tracks its pose keeps pressing its foot down, and the ground's push
    there pulls the centre of pressure away from the COM: the COM accelerates towards the
    other side and past its foot (measured on the clean one-leg operator, 1.75 m: 60-140 N
    still on the unloaded foot while the COM is over the other ankle). Scaling the PID with
    the lever-rule share lets that leg yield; at w >= w_full the leg tracks as before.
    """
    if not 0.0 <= load_share <= 1.0:
        raise ValueError(f"load_share must be in [0, 1], got {load_share}")
    if not 0.0 < full_pid_share <= 1.0:
        raise ValueError(f"full_pid_share must be in (0, 1], got {full_pid_share}")
    return min(1.0, load_share / full_pid_share)


def root_share_on_hip_in_child(
    weight: float,
    stiffness_torque_in_world_nm: np.ndarray,
    kd_per_world_axis: np.ndarray,
    root_angular_velocity_in_world_rad_per_s: np.ndarray,
    thigh_to_world: np.ndarray,
    max_kd_per_hip_dof: np.ndarray | None,
) -> np.ndarray:
    """A stance hip's share of eq 16's tau_r = Kp e - Kd omega, as its joint torque in the
    thigh frame [N m] (the hip acts -tau on the pelvis: `crvc.root_torque_as_hip_torque_in_
    child`).

    The damping is taken in the thigh frame: per hip DoF the gain sum_j R_ji^2 Kd_j (the
    world-axis gains seen along that DoF; Kd itself when the gains are equal), capped at
    ``max_kd_per_hip_dof`` / weight so the share's damping never exceeds the hip's own cap.
    """
    if weight <= 0:
        return np.zeros(3)
    velocity_in_thigh = thigh_to_world.T @ root_angular_velocity_in_world_rad_per_s
    kd_in_thigh = (thigh_to_world**2).T @ kd_per_world_axis
    if max_kd_per_hip_dof is not None:
        kd_in_thigh = np.minimum(kd_in_thigh, max_kd_per_hip_dof / weight)
    share_in_thigh = weight * (
        thigh_to_world.T @ stiffness_torque_in_world_nm - kd_in_thigh * velocity_in_thigh
    )
    return -share_in_thigh


def joint_kind(joint_name: str) -> str:
    """'right_hip' -> 'hip': the key of a joint in a per-kind gain table."""
    return joint_name.removeprefix("right_").removeprefix("left_")


@dataclass(frozen=True)
class ControllerConfig:
    """Every gain of §6 and a switch per term.

    ``use_compensation`` is the run's switch for section 6.3's compensation (`--no-compensation`):
    eq 20-23 under this law; under the whole-body law eq 23 with ``whole_body.lipm_sync``, and
    the walker's steps timed by the operator's rhythm (`WalkerLegsConfig.timing_from_operator`,
    which the loop's `MotionStage` honours only with this on).

    ``max_damping_per_step`` caps each DoF's Kd dt / I (control/damping.py), I its inertia
    in the free-floating body; inf keeps Table 3's Kd everywhere.
    ``max_damping_per_step_overrides`` sets another cap on a joint kind ("ankle") or only on
    its twist DoF ("hip.twist", `damping.damping_caps_per_dof`). Measured in session 9 with
    the free-body inertia (`styleteleop bench walk-grid`, clip:walk 5 s, 1.55/1.75/1.95 m x
    seeds 0/1/2): the hip twist at 0.2 (the default) walks a mean 2.02 s, at 0.5 1.80 s.
    Measured before, when I was the DoF's child subtree (tele_round6, default noise; stand:
    clip:stand 20 s): cap 0.2 everywhere stood 9/9 and walked 1.33 s; 0.5 everywhere stood
    3/9 and walked 1.63 s; 0.5 with the hip twist at 0.2 stood 9/9 and walked 1.43 s.
    ``ControllerConfig.paper_table3()`` is Table 3 as printed; the defaults differ only
    where a measurement showed Table 3 does not hold this character (README, "Deviations").
    ``gravity_through_stance_legs`` carries the body's weight from the stance foot (eq 14
    after GENBICON) instead of eq 14's root chains alone; ``stance_weight_support_at`` says
    where each stance leg's share of the weight is taken: "com" (the whole share at the
    body COM) or "feet" (at its own foot, `gravity.double_stance_support_points_in_world_m`;
    identical in single stance, in double stance it drops the ~19 N m opposite hip moments
    that drove the COM away from a sideways target, issue 5). Measured (tele_round10,
    default noise): the 6 cm sideways target is reached (-0.050 m at 1 s, "com": +0.044 m),
    clip:stand 20 s stands 9/9, but clip:walk 5 s falls at mean 2.04 s against 2.12 s:
    opt-in until the walk gains too. ``ipm_offset_from`` says whether
    eq 20's d_C is the measured or the desired COM's horizontal offset from the support.
    ``ankle_flip_bound``: "whole_body" is eq 27 (m_C g d_f on every stance ankle);
    "load_share" bounds each stance ankle by the torque that tips it under its share of the
    weight (`bounds.loaded_foot_roll_torque_nm`). Measured (tele_round3, 1.75 m, 8 s): the
    clean synthetic weight shift's COM follows the operator's (amplitude 0.022 -> 0.046 m of
    ~0.05, correlation 0.69 -> 0.88) and the clean march in place lasts 3.26 -> 4.60 s, but
    with the default sensor noise the shift falls at 4.75 s (5.87 s) and clip:walk at 1.09 s
    (1.48 s): not the default until the noisy cases gain too.
    ``root_kp_nm_per_rad`` (roll, pitch) stays Table 3's 5000. Measured in session 3 with
    300: `clip:one-leg` 20 s (3 heights x seeds 0-1) stands 5 of 6 against 2 of 6, the walk
    grid is unchanged (1.90 / 1.89 s), `bench stand` 10.00/11.88/16.41/16.41 N s against
    10.16/12.19/40.00/14.69 with far less torque (PID RMS 16 vs 55 N m); but the static
    double-stance shift (`tests/control/test_crvc_through_soles.py`) then moves the COM only
    -0.019 m of a -0.060 m target in 1 s: the root gain is part of what shifts the weight.
    ``root_yaw_*``: eq 16's root gains about the world vertical (the paper has one gain;
    Table 3's 5000 N m/rad turned a +-0.05 rad heading jitter into several hundred N m that
    the feet's friction cannot hold, and the stance feet spun). Measured (tele_round4,
    1.75 m, 8 s, default noise): yaw Kp 5000 / 1000 / 300 / 100: weight shift falls at
    6.90 / 5.42 / none / none s, march in place at 3.30 / 3.07 / 6.86 / 4.61 s; clean march
    4.02 -> 5.44 s at 300; clip:walk 1.30 -> 1.45 s; `bench stand` still stands with CR-VC
    raising the survivable impulse in every direction.
    ``pid_differentiates_target_steps``: eq 13's difference term on e = q_d - q_f also
    differentiates the step of q_d at each control tick (True, the paper read literally);
    False rebases the previous error on the new q_d, so the term is -Kd dq_f/dt on every
    step (between ticks the two are identical). A desired pose that moves by dq_d in one
    tick gives a one-step kick of (Kd / dt) dq_d: with the default sensor noise the
    standing operator's hip-twist target moves 0.009 rad rms per tick, a ~100 N m kick
    at 600 Hz (measured: mean |hip twist torque| 230 N m against 26 N m of P term), and
    the feet slid, spun and spread until it fell.
    ``double_stance_full_pid_share``: in double stance each leg's PID torque is scaled by
    min(1, w / this), w the leg's lever-rule share (`double_stance_leg_pid_scale`); 0 turns
    it off. Measured (round 11, /tmp/oneleg/oneleg.py: a synthetic operator shifts onto the
    left leg at 1.5-2.5 s and holds the right leg up from 3.4 s to 8 s, 1.55/1.75/1.95 m):
    off, the right foot still carried 60-140 N while the COM was over the left ankle, the
    COM ran outward and the clean shift fell at 5.39/4.81/5.75 s; with 0.5, 0.25 or 0.1 it
    stands all 8 s at every height; with the default sensor noise (seed 0) 0.25 falls at
    none/7.75/6.05 s against 5.61/6.60/none s off. clip:walk 5 s (3 heights x seeds 0-2):
    mean fall 2.06 s off, 1.69 s at 0.5, 2.26 s at 0.25, 2.02 s at 0.1; clip:stand 20 s
    stands 9/9 at 0.25.
    ``stance_ankle_cop_on_sole`` (opt-in) bounds the slow terms of each stance ankle so its
    centre of pressure stays within ``sole_cop_fraction`` of the sole under the foot's share
    of the weight (`bounds.sole_bounded_ankle_torque_in_world`); the PID stays outside the
    bound. Measured on the same one-leg operator (clean, PID scaling off): falls at
    3.66/3.87/4.87 s (fraction 0.9), 3.69/3.93/6.66 s (1.0), against 5.39/4.81/5.75 s: the
    unbounded ankle rolled its foot but was also what pushed the COM back; with the PID
    scaling on (0.5) 5.11/none/7.10 s against none/none/none. Not the default.
    ``crvc_force_through``: how eq 17 realises the COM force f_r (issue 5, round 12).
    "welded_feet" is eq 17 as printed, -J^T f_r on each stance leg from the COM, the foot
    taken as welded: its ankle part asks 20-30 N m of roll that a foot holds only up to
    +-0.045 F, and the feet tip. "stance_soles" (in every stance) and "double_stance_soles"
    (welded in single stance) deliver f_r by ground forces the soles can produce
    (`force_distribution`: corner loads >= 0, friction within the pyramid of
    ``sole_friction_coefficient``, no moment about the COM), eq 23's sync force with it in
    single stance. Measured (/tmp/dsforce grid, clip:walk 5 s, 1.55/1.75/1.95 m x seeds
    0-2 / 3-5, mean fall): welded 2.06 / 1.86 s, stance_soles 2.18 / 2.11 s,
    double_stance_soles 1.56 s (seeds 0-2); clip:stand 20 s 9/9 up with stance_soles;
    `bench stand` stands 30 s with CR-VC raising every impulse; a 6 cm sideways COM target in
    double stance is reached to -0.046 m with flat feet (welded: +0.044 m, ankles 21 mm up).
    The default since session 2, with the slower weight shift (`StanceConfig.max_weight_shift_s`
    0.8 s, `MotionConfig.weight_shift_ramp_s` 0.5 s): clip:walk 5 s, 3 heights x seeds 0-2 /
    3-5, fall times welded + 0.4/0.25 s shift: mean 2.22 s / ~1.9 s; welded + 0.8/0.5: 2.15 s;
    welded + 1.0/0.7: 2.71 s; double_stance_soles + 0.8/0.5: 2.55-4.46 s with one run up 5 s
    / 2.02-3.41 s with one up; stance_soles + 0.8/0.5: the same but a clean one-leg stand
    falls (soles in single stance); clip:stand 20 s 9/9. Known regression: the clean
    `clip:one-leg` (20 s) now falls at 4.3/5.3 s at 1.55/1.75 m (stands at 1.95 m): in its
    double stance the unloaded foot, given no force by the soles, slides 15 cm. Caveat
    (session 3): these walk fall times were measured while the weight shift waited for the
    COM over the ankle, when the character rarely lifted a foot (1 step of the operator's 7
    on the walk; `MotionConfig.lift_off_criterion`): they compare double-stance balance, not
    walking.
    ``sole_forces_min_share``: with "double_stance_soles", the soles carry f_r only while
    each foot carries at least this lever-rule share of the weight (welded feet otherwise):
    a nearly unloaded foot gets no sole force and was dragged 15 cm by its leg (clean
    `clip:one-leg`, 20 s: 0 -> falls at 4.30/5.32 s at 1.55/1.75 m; 0.1 -> stands at all three
    heights, 0.2 -> 1.55 m falls at 4.83 s); clip:walk 5 s (3 heights x seeds 0-2 / 3-5) with
    0.1: 2.53-4.46 s with one run up 5 s / 2.02-3.41 s with one up (0: 2.55-4.46 / 2.02-3.41).
    ``sole_forces_full_share`` (session 3, issue 5's march and push regressions): the soles
    hand f_r over to the welded feet gradually, a smoothstep of the least share from
    ``sole_forces_min_share`` (all welded) to this (all soles), `force_distribution.
    sole_force_blend`; equal to the min share it is the plain switch of before, which changed
    the legs' CR-VC torques in one tick at every crossing (on clip:march the share crossed
    0.1 back and forth at the end of each weight shift). Measured with the sole solver's
    load-weighted damping and friction from the solved loads (`force_distribution`), the
    march 12 s clean at 1.55/1.75/1.95 m, the walk 5 s at 3 heights x seeds 0-2 / 3-5:
    switch at 0.1 (before this session): march falls at 3.60/4.27/4.62 s, walk 2.53-4.46 s
    with one run up all 5 s / 2.02-3.41 s with one up; the new solver with the switch
    (a first form, without the 1 % floor in the second solve): march 4.14/3.90/4.95 s,
    walk 2.26-4.14 s, none up (worse); new solver, blend 0.1-0.3
    (the default): march 3.99/3.77/7.08 s, walk 2.72-4.82 s with two up / 2.46-3.94 s with
    two up; the old solver, blend 0.1-0.3: march 3.90/4.16/5.88 s; welded feet: march
    10.51/5.22/5.12 s (the march regression is narrowed at 1.95 m only).
    ``root_torque_through_soles`` also puts eq 16's root roll and pitch torque on the soles
    (yaw stays at the hips): walk 2.46 / 2.08 s, but clip:stand falls 9/9 (3.6-14 s).
    ``stance_from_contacts`` (opt-in, session 4): the controller's stance is the FSM's with
    the feet that do not touch the ground taken out (`supporting_stance`), so a double stance
    whose rear foot has lifted puts no weight support, root torque or COM force through that
    leg: with eq 16's 5000 N m/rad root gain on a lifted leg's hip the foot was kicked up to
    1.4 m (clip:walk 1.75 m, seed 0, 2.0-2.2 s). Measured with the ground's 0.9 friction
    (`bench walk-grid`, clip:walk 5 s, 3 heights x seeds 0-5, mean fall): defaults 2.03 s, this
    alone 1.82 s, with ``crvc_force_through="stance_soles"`` 2.47 s (stance_soles alone 2.37 s),
    with both and ``stance_ankle_cop_on_sole`` 2.79 s; but with stance_soles the clean
    clip:one-leg 20 s stands 2 of 9 (defaults 5 of 9), clip:kick falls at 1.32 s (1.50 s), and
    with the sole-bounded ankle too `bench stand`'s clean standing falls at 17.7 s. clip:punch
    2.26 s (1.26 s), clip:dance_a 1.53 s (1.28 s), clip:jump 1.53 s (1.50 s) with stance_soles
    and this; `bench stand` stands with either, impulses within 0.3 N s of the defaults'.
    """

    pid_gains: Mapping[str, PidGains] = field(default_factory=lambda: dict(DEFAULT_PID_GAINS))
    pid_rate_hz: float = 600.0
    max_damping_per_step: float = 0.5
    max_damping_per_step_overrides: Mapping[str, float] = field(
        default_factory=lambda: dict(DEFAULT_DAMPING_CAP_OVERRIDES)
    )
    # CR-VC: §7.2's procedure (scripts/tune_stand.py, part C); Table 3 is 50, 30, 5000, 1000.
    com_kp_n_per_m: float = 1000.0
    com_kd_n_s_per_m: float = 200.0
    root_kp_nm_per_rad: float = 5000.0
    root_kd_nm_s_per_rad: float = 20.0
    root_yaw_kp_nm_per_rad: float = 300.0
    root_yaw_kd_nm_s_per_rad: float = 20.0
    gravity_m_per_s2: float = 9.8
    gravity_through_stance_legs: bool = True
    stance_weight_support_at: str = "com"
    ipm_offset_from: str = "measured"
    ankle_flip_bound: str = "whole_body"
    pid_differentiates_target_steps: bool = False
    double_stance_full_pid_share: float = 0.25
    stance_ankle_cop_on_sole: bool = False
    sole_cop_fraction: float = 0.9
    crvc_force_through: str = "double_stance_soles"
    root_torque_through_soles: bool = False
    sole_friction_coefficient: float = 0.9  # the ground's (sim/world.py, DESIGN.md)
    sole_forces_min_share: float = 0.1
    sole_forces_full_share: float = 0.3
    use_pid: bool = True
    use_gravity: bool = True
    use_crvc: bool = True
    use_compensation: bool = True
    use_bounds: bool = True
    stance_from_contacts: bool = False
    stance_hip_law: str = "pid"
    root_torque_at_pid_rate: bool = False
    com_force_in_single_stance: bool = True
    law: str = "paper"
    whole_body: WholeBodyConfig = field(default_factory=WholeBodyConfig)

    def __post_init__(self) -> None:
        missing = set(TABLE3_PID_GAINS) - set(self.pid_gains)
        if missing:
            raise ValueError(f"ControllerConfig.pid_gains lacks {sorted(missing)}")
        if not self.pid_rate_hz > 0:
            raise ValueError(f"ControllerConfig.pid_rate_hz must be > 0, got {self.pid_rate_hz}")
        if not self.max_damping_per_step > 0:
            raise ValueError(
                "ControllerConfig.max_damping_per_step must be > 0 (inf: no cap), "
                f"got {self.max_damping_per_step}"
            )
        for key, cap in self.max_damping_per_step_overrides.items():
            if key.removesuffix(TWIST_SUFFIX) not in TABLE3_PID_GAINS:
                raise ValueError(
                    "ControllerConfig.max_damping_per_step_overrides: unknown key "
                    f"{key!r} (a joint kind of {sorted(TABLE3_PID_GAINS)}, "
                    f"optionally with {TWIST_SUFFIX!r})"
                )
            if not cap > 0:
                raise ValueError(
                    f"ControllerConfig.max_damping_per_step_overrides[{key!r}] must be > 0 "
                    f"(inf: no cap), got {cap}"
                )
        for name in (
            "com_kp_n_per_m",
            "com_kd_n_s_per_m",
            "root_kp_nm_per_rad",
            "root_kd_nm_s_per_rad",
            "root_yaw_kp_nm_per_rad",
            "root_yaw_kd_nm_s_per_rad",
            "gravity_m_per_s2",
            "sole_friction_coefficient",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"ControllerConfig.{name} must be >= 0, got {getattr(self, name)}")
        if self.ankle_flip_bound not in ANKLE_FLIP_BOUNDS:
            raise ValueError(
                f"ControllerConfig.ankle_flip_bound must be one of {ANKLE_FLIP_BOUNDS}, "
                f"got {self.ankle_flip_bound!r}"
            )
        if self.stance_weight_support_at not in WEIGHT_SUPPORT_POINTS:
            raise ValueError(
                f"ControllerConfig.stance_weight_support_at must be one of "
                f"{WEIGHT_SUPPORT_POINTS}, got {self.stance_weight_support_at!r}"
            )
        if not 0.0 <= self.double_stance_full_pid_share <= 1.0:
            raise ValueError(
                "ControllerConfig.double_stance_full_pid_share must be in [0, 1] (0: off), "
                f"got {self.double_stance_full_pid_share}"
            )
        if not 0.0 < self.sole_cop_fraction <= 1.0:
            raise ValueError(
                f"ControllerConfig.sole_cop_fraction must be in (0, 1], got {self.sole_cop_fraction}"
            )
        if not 0.0 <= self.sole_forces_min_share <= 0.5:
            raise ValueError(
                "ControllerConfig.sole_forces_min_share must be in [0, 0.5], "
                f"got {self.sole_forces_min_share}"
            )
        if not self.sole_forces_min_share <= self.sole_forces_full_share <= 0.5:
            raise ValueError(
                "ControllerConfig.sole_forces_full_share must be in "
                f"[sole_forces_min_share={self.sole_forces_min_share}, 0.5], "
                f"got {self.sole_forces_full_share}"
            )
        if self.crvc_force_through not in CRVC_FORCE_REALISATIONS:
            raise ValueError(
                f"ControllerConfig.crvc_force_through must be one of {CRVC_FORCE_REALISATIONS}, "
                f"got {self.crvc_force_through!r}"
            )
        if self.root_torque_at_pid_rate and self.root_torque_through_soles:
            raise ValueError(
                "ControllerConfig.root_torque_at_pid_rate puts tau_r on the hips at the PID's "
                "rate: it cannot be combined with root_torque_through_soles"
            )
        if self.law not in CONTROLLER_LAWS:
            raise ValueError(
                f"ControllerConfig.law must be one of {CONTROLLER_LAWS}, got {self.law!r}"
            )
        if self.stance_hip_law not in STANCE_HIP_LAWS:
            raise ValueError(
                f"ControllerConfig.stance_hip_law must be one of {STANCE_HIP_LAWS}, "
                f"got {self.stance_hip_law!r}"
            )
        if self.ipm_offset_from not in IPM_OFFSET_SOURCES:
            raise ValueError(
                f"ControllerConfig.ipm_offset_from must be one of {IPM_OFFSET_SOURCES}, "
                f"got {self.ipm_offset_from!r}"
            )

    @classmethod
    def paper_table3(cls, **overrides: object) -> ControllerConfig:
        """Table 3's PID and CR-VC gains (PID read as continuous gains at 600 Hz)."""
        table3 = dict(
            pid_gains=dict(TABLE3_PID_GAINS),
            max_damping_per_step=math.inf,
            max_damping_per_step_overrides={},
            com_kp_n_per_m=50.0,
            com_kd_n_s_per_m=30.0,
            root_kp_nm_per_rad=5000.0,
            root_kd_nm_s_per_rad=1000.0,
            root_yaw_kp_nm_per_rad=5000.0,
            root_yaw_kd_nm_s_per_rad=1000.0,
        )
        return dataclasses.replace(cls(), **{**table3, **overrides})


@dataclass(frozen=True)
class BoundEvent:
    """The reference asked for more than a §6.4 bound allowed."""

    time_s: float
    kind: str  # "ankle_flip" (eq 26-27) or "ipm_tilt" (eq 24)
    where: str
    requested: float
    limit: float


@dataclass(frozen=True)
class SlowTerms:
    """One control tick's held terms over the DoF vector [N m] and the bounds it hit."""

    terms: Mapping[str, np.ndarray]
    events: tuple[BoundEvent, ...]


@dataclass(frozen=True)
class ControlOutput:
    """One PID step's torques: the total per joint (child frame) and each term over the DoFs."""

    torques_by_joint: Mapping[str, np.ndarray]
    terms: Mapping[str, np.ndarray]
    total: np.ndarray
    events: tuple[BoundEvent, ...]


class BalanceController:
    """Stateful (the PID sums, the held terms); ``update`` per control tick, ``torques`` per
    PID step."""

    def __init__(self, model: CharacterModel, config: ControllerConfig | None = None) -> None:
        self.model = model
        self.config = config or ControllerConfig()
        gains = {"kp": np.zeros(model.dof_count), "ki": np.zeros(model.dof_count)}
        gains["kd"] = np.zeros(model.dof_count)
        limits = np.zeros(model.dof_count)
        for spec in model.actuated_joints:
            joint_gains = self.config.pid_gains[joint_kind(spec.name)]
            dofs = model.dof_slice(spec.name)
            gains["kp"][dofs] = joint_gains.kp_nm_per_rad
            gains["ki"][dofs] = joint_gains.ki_nm_per_rad_s
            gains["kd"][dofs] = joint_gains.kd_nm_s_per_rad
            limits[dofs] = spec.torque_limit_nm
        self._kd_nm_s_per_rad = gains["kd"]
        self._damping_caps = damping_caps_per_dof(
            model.actuated_joints,
            joint_kind,
            self.config.max_damping_per_step,
            self.config.max_damping_per_step_overrides,
        )
        # Per-run constants the control tick reads, made once here.
        self._damping_capped = bool(np.isfinite(self._damping_caps).any())
        self._actuated_joints = model.actuated_joints
        self._root_kp_per_world_axis = root_gains_per_world_axis(
            self.config.root_kp_nm_per_rad, self.config.root_yaw_kp_nm_per_rad
        )
        self._root_kd_per_world_axis = root_gains_per_world_axis(
            self.config.root_kd_nm_s_per_rad, self.config.root_yaw_kd_nm_s_per_rad
        )
        self._pid = JointPid(
            gains["kp"], gains["ki"], gains["kd"], limits, 1.0 / self.config.pid_rate_hz
        )
        self._leg_masks = {side: model.dof_mask(names) for side, names in LEG_JOINTS.items()}
        # The stance ankles get eq 20 (compensation); hips and knees carry the weight.
        self._weight_masks = {side: model.dof_mask(names[:2]) for side, names in LEG_JOINTS.items()}
        self._ankle_slices = {side: model.dof_slice(f"{side}_ankle") for side in LEG_JOINTS}
        self._gravity = np.array([0.0, 0.0, -self.config.gravity_m_per_s2])
        self._flip_limit_nm = foot_flip_torque_nm(
            model.total_mass_kg,
            self.config.gravity_m_per_s2,
            model.foot_length_m,
            model.foot_width_m,
        )
        self._tilt_limit_m = footplate_distance_m(model.foot_length_m, model.foot_width_m)
        self._sole = SoleGeometry(
            half_length_m=0.5 * model.foot_length_m, half_width_m=0.5 * model.foot_width_m
        )
        self._held: dict[str, np.ndarray] = {
            name: np.zeros(model.dof_count) for name in SLOW_TERM_NAMES
        }
        self._held_sum = np.zeros(model.dof_count)
        self._desired: Mapping[str, np.ndarray] | None = None
        self._desired_pose: DesiredJointPose | None = None
        self._joint_dofs = {spec.name: model.dof_slice(spec.name) for spec in model.actuated_joints}
        self._stance_sides: tuple[str, ...] = ()
        # Per-DoF factor on the PID torque in double stance (None: no scaling this tick).
        self._double_stance_pid_scales: np.ndarray | None = None
        self._ankle_flip_limits_nm: dict[str, float] = {}
        # The joint positions of the latest PID step (to rebase its error on a new q_d).
        self._last_pid_positions: Mapping[str, np.ndarray] | None = None
        # The latest PID step's torques: the sole forces' baseline CoP reads its ankles.
        self._last_pid_torques = np.zeros(model.dof_count)
        self._hip_slices = {side: model.dof_slice(f"{side}_hip") for side in LEG_JOINTS}
        # ``stance_hip_law="torso_rule"``, per tick: the stance hips' DoF mask (their PID is
        # replaced) and, in single stance, (stance hip dofs, swing hip dofs, the swing thigh's
        # frame to the stance thigh's) to relay the swing hip's PID torque.
        self._torso_rule_mask: np.ndarray | None = None
        # ``root_torque_at_pid_rate``: the tick's root target and, per stance hip, (dofs,
        # weight, thigh orientation in the world): eq 16 is then evaluated per PID step.
        self._root_at_pid_rate: tuple[np.ndarray, list] | None = None
        # The tick's damping cap c I / dt per DoF [N m s/rad] (None: no cap).
        self._max_kd_per_dof: np.ndarray | None = None
        self._torso_rule_relay: tuple[slice, slice, np.ndarray] | None = None

    def reset(self) -> None:
        self._pid.reset()
        self._last_pid_positions = None
        self._last_pid_torques = np.zeros(self.model.dof_count)

    @property
    def pid_timestep_s(self) -> float:
        return self._pid.timestep_s

    @property
    def derivative_gains_nm_s_per_rad(self) -> np.ndarray:
        """The Kd of every DoF in use (after the latest tick's cap), (dofs,) [N m s/rad]."""
        return self._pid.kd_per_step * self._pid.timestep_s

    def update(self, state: CharacterState, targets: ControlTargets) -> SlowTerms:
        """One control tick: the slow terms of eq 14-17 and §6.3, held until the next tick."""
        model, config = self.model, self.config
        if config.stance_from_contacts:
            targets = dataclasses.replace(
                targets, stance=supporting_stance(targets.stance, state.feet_in_contact)
            )
        terms = {name: np.zeros(model.dof_count) for name in SLOW_TERM_NAMES}
        events: list[BoundEvent] = []
        ankles = {
            side: state.link_frame_positions_in_world_m[model.link_index(link)]
            for side, link in FOOT_LINKS.items()
        }
        weights = stance_leg_weights(targets.stance, state.com_position_in_world_m, ankles)
        self._stance_sides = tuple(side for side, weight in weights.items() if weight > 0)
        self._double_stance_pid_scales = None
        if targets.stance is StanceState.DOUBLE_STANCE and config.double_stance_full_pid_share > 0:
            self._double_stance_pid_scales = np.ones(model.dof_count)
            for side, weight in weights.items():
                self._double_stance_pid_scales[self._leg_masks[side]] = double_stance_leg_pid_scale(
                    weight, config.double_stance_full_pid_share
                )
        # The thighs' frames (thigh to world), for the torso rule and the root PD per step.
        thighs = (
            {
                side: Rotation.from_quat(
                    state.link_orientations_in_world_xyzw[model.link_index(f"{side}_hip")]
                ).as_matrix()
                for side in LEG_JOINTS
            }
            if config.stance_hip_law == "torso_rule" or config.root_torque_at_pid_rate
            else {}
        )
        if config.stance_hip_law == "torso_rule":
            self._torso_rule_tick(thighs, targets.stance)
        self._ankle_flip_limits_nm = {
            side: self._flip_limit_nm
            if config.ankle_flip_bound == "whole_body"
            else loaded_foot_roll_torque_nm(
                weight,
                model.total_mass_kg,
                config.gravity_m_per_s2,
                model.foot_length_m,
                model.foot_width_m,
            )
            for side, weight in weights.items()
        }
        self._desired = targets.joint_positions
        self._desired_pose = DesiredJointPose(
            targets.joint_positions, self._actuated_joints, model.dof_count
        )
        if not config.pid_differentiates_target_steps and self._last_pid_positions is not None:
            self._pid.rebase_previous_error(self._desired_pose.errors(self._last_pid_positions))
        self._max_kd_per_dof = None
        if self._damping_capped:
            self._max_kd_per_dof = capped_derivative_gains(
                np.inf,
                character_free_body_dof_inertias_kg_m2(state, model),
                self._pid.timestep_s,
                self._damping_caps,
            )
            self._pid.set_derivative_gains(np.minimum(self._kd_nm_s_per_rad, self._max_kd_per_dof))

        if config.use_gravity:
            terms["gravity"] = gravity_compensation_torques(
                state.link_com_positions_in_world_m,
                model.link_masses_kg,
                self._gravity,
                state.dof_axes_in_world,
                state.dof_origins_in_world_m,
                model.link_ancestor_dofs,
            )
            if config.gravity_through_stance_legs:
                support_points = (
                    double_stance_support_points_in_world_m(
                        state.com_position_in_world_m, ankles, weights
                    )
                    if config.stance_weight_support_at == "feet"
                    else dict.fromkeys(weights, state.com_position_in_world_m)
                )
                for side, weight in weights.items():
                    terms["gravity"] += weight * stance_leg_weight_support_torques(
                        support_points[side],
                        model.total_mass_kg,
                        self._gravity,
                        state.dof_axes_in_world,
                        state.dof_origins_in_world_m,
                        self._weight_masks[side],
                    )
        force = np.zeros(3)
        sole_moment = None  # tau_r when the soles carry it
        if config.use_crvc:
            force = com_virtual_force_n(
                config.com_kp_n_per_m,
                config.com_kd_n_s_per_m,
                targets.com_position_in_world_m - state.com_position_in_world_m,
                targets.com_velocity_in_world_m_per_s - state.com_velocity_in_world_m_per_s,
            )
            if not config.com_force_in_single_stance and targets.stance.swing_side is not None:
                force = np.zeros(3)
            terms["crvc_force"] = self._crvc_force_torques(force, state, targets, weights, ankles)
            root_torque = root_virtual_torque_nm(
                self._root_kp_per_world_axis,
                self._root_kd_per_world_axis,
                orientation_error_in_world(
                    targets.root_orientation_in_world_xyzw, state.root_orientation_in_world_xyzw
                ),
                -state.root_angular_velocity_in_world_rad_per_s,
            )
            hip_torque = root_torque
            if config.root_torque_through_soles and self._through_soles(targets.stance, weights):
                # Roll and pitch of tau_r through the soles (the normal forces hold them): their
                # share is what they add to the sole solution for f_r alone. Yaw stays at the
                # hips: the ground resists it by friction only (`root_gains_per_world_axis`);
                # measured: through the soles, clip:stand slid backwards and fell (9/9).
                sole_moment = np.array([root_torque[0], root_torque[1], 0.0])
                # The soles carry the blend's part of it (`_sole_blend`), the hips the rest.
                hip_torque = root_torque - self._sole_blend(targets.stance, weights) * sole_moment
                terms["crvc_torque"] = (
                    self._crvc_force_torques(force, state, targets, weights, ankles, sole_moment)
                    - terms["crvc_force"]
                )
            if config.root_torque_at_pid_rate:
                self._root_at_pid_rate = (
                    np.asarray(targets.root_orientation_in_world_xyzw),
                    [
                        (
                            self._hip_slices[side],
                            weights[side],
                            thighs[side],
                            None
                            if self._max_kd_per_dof is None
                            else self._max_kd_per_dof[self._hip_slices[side]],
                        )
                        for side in self._stance_sides
                    ],
                )
            else:
                for side in self._stance_sides:
                    hip = f"{side}_hip"
                    thigh = state.link_orientations_in_world_xyzw[model.link_index(hip)]
                    terms["crvc_torque"][model.dof_slice(hip)] += weights[
                        side
                    ] * root_torque_as_hip_torque_in_child(hip_torque, thigh)
        if config.use_compensation:
            terms["compensation"] = self._compensation(
                state, targets, weights, ankles, force, sole_moment, events
            )
        if config.use_bounds and config.stance_ankle_cop_on_sole:
            terms["compensation"] += self._sole_bound_correction(terms, state, weights, events)
        for side, torque in (targets.stance_ankle_torques_in_world_nm or {}).items():
            foot = state.link_orientations_in_world_xyzw[model.link_index(FOOT_LINKS[side])]
            terms["ankle_cop"][self._ankle_slices[side]] = quaternion.apply_inverse(foot, torque)

        for name, value in terms.items():
            self._held[name] = value
        self._held_sum = sum(terms.values())
        return SlowTerms(terms, tuple(events))

    @property
    def needs_root_motion(self) -> bool:
        """Whether `torques` needs the root's orientation and angular velocity each step."""
        return self.config.use_crvc and self.config.root_torque_at_pid_rate

    def torques(
        self,
        joint_positions: Mapping[str, np.ndarray | tuple[float, ...]],
        time_s: float,
        root_motion: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> ControlOutput:
        """One PID step (eq 13) on the latest desired pose, plus the held terms, within §6.4."""
        if self._desired is None:
            raise RuntimeError("BalanceController.torques before the first update")
        model, config = self.model, self.config
        pid = np.zeros(model.dof_count)
        if config.use_pid:
            pid = self._pid.step(self._desired_pose.errors(joint_positions))
            self._last_pid_positions = joint_positions
            if self._double_stance_pid_scales is not None:
                pid *= self._double_stance_pid_scales
            if self._torso_rule_mask is not None:
                pid = self._torso_rule_pid(pid)
            self._last_pid_torques = pid
        total = pid + self._held_sum
        held = self._held
        if self._root_at_pid_rate is not None and self.needs_root_motion:
            if root_motion is None:
                raise RuntimeError("root_torque_at_pid_rate: torques needs root_motion")
            fast = self._root_torque_on_hips(*root_motion)
            total = total + fast
            held = {**held, "crvc_torque": held["crvc_torque"] + fast}
        events: list[BoundEvent] = []
        if config.use_bounds:
            for side in self._stance_sides:
                dofs = self._ankle_slices[side]
                limit = self._ankle_flip_limits_nm[side]
                bounded, clamped = clamp_norm(total[dofs], limit)
                if clamped:
                    requested = float(np.linalg.norm(total[dofs]))
                    events.append(
                        BoundEvent(time_s, "ankle_flip", f"{side}_ankle", requested, limit)
                    )
                    total[dofs] = bounded
        torques = {name: total[dofs] for name, dofs in self._joint_dofs.items()}
        return ControlOutput(torques, {"pid": pid, **held}, total, tuple(events))

    def _root_torque_on_hips(
        self, root_orientation_in_world_xyzw: np.ndarray, root_angular_velocity_in_world: np.ndarray
    ) -> np.ndarray:
        """Eq 16's tau_r on the root's current orientation and spin, put on the stance hips
        by their weights as in `update` [N m, over the DoF vector]; the thighs' frames are
        the tick's.

        With the damping cap, each hip's share of the damping is capped per DoF of that hip
        (`root_share_on_hip_in_child`): at the PID's rate the damping acts across the hip
        like the PID's own, and the reference walker's uncapped pelvis damping buzzed its
        feet at 300 Hz (docs/walk-investigation.md, session 10)."""
        target, hips = self._root_at_pid_rate
        error = orientation_error_in_world(target, root_orientation_in_world_xyzw)
        torques = np.zeros(self.model.dof_count)
        for dofs, weight, thigh_to_world, max_kd in hips:
            torques[dofs] += root_share_on_hip_in_child(
                weight,
                self._root_kp_per_world_axis * error,
                self._root_kd_per_world_axis,
                np.asarray(root_angular_velocity_in_world),
                thigh_to_world,
                max_kd,
            )
        return torques

    def _torso_rule_tick(self, thighs: dict[str, np.ndarray], stance: StanceState) -> None:
        """The tick's part of SIMBICON's torso rule (``stance_hip_law="torso_rule"``): which
        hips it takes from the PID, and the frame change (from the thighs' frames, thigh to
        world) that relays the swing hip's torque."""
        model = self.model
        self._torso_rule_mask = np.zeros(model.dof_count, dtype=bool)
        for side in self._stance_sides:
            self._torso_rule_mask[self._hip_slices[side]] = True
        # Their PID sums restart at zero, so a stance hip lifts without a wound-up integral.
        self._pid.clear_error_sums(self._torso_rule_mask)
        self._torso_rule_relay = None
        if stance.swing_side is not None:
            swing = stance.swing_side.value
            stance_side = stance.swing_side.other.value
            self._torso_rule_relay = (
                self._hip_slices[stance_side],
                self._hip_slices[swing],
                thighs[stance_side].T @ thighs[swing],
            )

    def _torso_rule_pid(self, pid: np.ndarray) -> np.ndarray:
        """The PID torques with each stance hip's own PID replaced by SIMBICON's torso rule
        [N m, child frames]: in single stance the stance hip delivers minus the swing hip's
        torque (with eq 16's share of tau_r, a slow term, the two hips then put tau_r on the
        pelvis), in double stance the hips deliver tau_r alone."""
        pid = np.where(self._torso_rule_mask, 0.0, pid)
        if self._torso_rule_relay is not None:
            stance_dofs, swing_dofs, swing_to_stance = self._torso_rule_relay
            pid[stance_dofs] = -(swing_to_stance @ pid[swing_dofs])
        return pid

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

    def _sole_bound_correction(
        self,
        terms: Mapping[str, np.ndarray],
        state: CharacterState,
        weights: dict[str, float],
        events: list[BoundEvent],
    ) -> np.ndarray:
        """What to add to the slow terms so each stance ankle's sum keeps the centre of
        pressure on its sole under the foot's share of the weight (`bounds.
        sole_bounded_ankle_torque_in_world`), over the DoF vector [N m]."""
        model, config = self.model, self.config
        correction = np.zeros(model.dof_count)
        fraction = config.sole_cop_fraction
        for side in self._stance_sides:
            foot = model.link_index(FOOT_LINKS[side])
            dofs = self._ankle_slices[side]
            to_world = Rotation.from_quat(state.link_orientations_in_world_xyzw[foot])
            requested = to_world.apply(sum(term[dofs] for term in terms.values()))
            bounded, clamped = sole_bounded_ankle_torque_in_world(
                requested,
                state.link_frame_positions_in_world_m[foot],
                state.link_com_positions_in_world_m[foot],
                to_world.apply(FOOT_FORWARD_IN_FOOT),
                fraction * model.foot_length_m / 2,
                fraction * model.foot_width_m / 2,
                weights[side] * model.total_mass_kg * config.gravity_m_per_s2,
            )
            if clamped:
                correction[dofs] = to_world.inv().apply(bounded - requested)
                events.append(
                    BoundEvent(
                        state.time_s,
                        "ankle_cop",
                        f"{side}_ankle",
                        float(np.linalg.norm(requested[:2])),
                        float(np.linalg.norm(bounded[:2])),
                    )
                )
        return correction

    def _ipm_offset_m(
        self,
        state: CharacterState,
        targets: ControlTargets,
        weights: dict[str, float],
        ankles: dict[str, np.ndarray],
    ) -> tuple[np.ndarray, float | None]:
        """Eq 20's d_C, the COM minus the weighted ankles [m, world], within eq 24's bound,
        and its horizontal norm before the bound when the bound cut it (None otherwise)."""
        support = sum(weight * ankles[side] for side, weight in weights.items())
        com = (
            state.com_position_in_world_m
            if self.config.ipm_offset_from == "measured"
            else targets.com_position_in_world_m
        )
        offset = com - support
        if not self.config.use_bounds:
            return offset, None
        horizontal, clamped = clamp_norm(offset[:2], self._tilt_limit_m)
        requested_m = float(np.linalg.norm(offset[:2])) if clamped else None
        return np.array([horizontal[0], horizontal[1], offset[2]]), requested_m

    def _sole_blend(self, stance: StanceState, weights: Mapping[str, float]) -> float:
        """How much of a COM force in this stance, with these lever-rule shares of the
        weight, goes through the soles' ground forces (the rest through welded feet), [0, 1]."""
        config = self.config
        if config.crvc_force_through == "stance_soles":
            return 1.0
        if config.crvc_force_through == "welded_feet" or stance is not StanceState.DOUBLE_STANCE:
            return 0.0
        return sole_force_blend(
            min(weights.values()), config.sole_forces_min_share, config.sole_forces_full_share
        )

    def _through_soles(self, stance: StanceState, weights: Mapping[str, float]) -> bool:
        """Whether a COM force in this stance, with these lever-rule shares of the weight,
        goes through the soles' ground forces at all."""
        return self._sole_blend(stance, weights) > 0.0

    def _crvc_force_torques(
        self,
        force: np.ndarray,
        state: CharacterState,
        targets: ControlTargets,
        weights: dict[str, float],
        ankles: dict[str, np.ndarray],
        moment_about_com_nm: np.ndarray | None = None,
    ) -> np.ndarray:
        """Eq 17's torques for the COM force: through welded feet (the paper's J_r^T f_r), or
        by ground forces the stance soles can deliver (`force_distribution`), in double stance
        only or in every stance, as ``crvc_force_through`` says; the soles' forces can carry
        a moment about the COM as well (eq 16's tau_r, ``root_torque_through_soles``)."""
        blend = self._sole_blend(targets.stance, weights)
        if blend == 0.0:
            return self._through_stance_legs(force, state, weights)
        soles = self._sole_force_torques(
            force, state, targets, weights, ankles, moment_about_com_nm
        )
        if blend == 1.0:
            return soles
        return blend * soles + (1.0 - blend) * self._through_stance_legs(force, state, weights)

    def _sole_force_torques(
        self,
        force: np.ndarray,
        state: CharacterState,
        targets: ControlTargets,
        weights: dict[str, float],
        ankles: dict[str, np.ndarray],
        moment_about_com_nm: np.ndarray | None,
    ) -> np.ndarray:
        """The COM force (and moment) delivered by the stance soles' ground forces alone."""
        double = targets.stance is StanceState.DOUBLE_STANCE
        model = self.model
        # Only a sole on the ground can push: the FSM's stance feet that touch it.
        sides = tuple(
            side
            for side in (tuple(weights) if double else self._stance_sides)
            if state.feet_in_contact[side]
        )
        if not sides:
            return np.zeros(model.dof_count)
        weight_sum = sum(weights[side] for side in sides)
        shares = {
            side: weights[side] / weight_sum if weight_sum > 0 else 1.0 / len(sides)
            for side in sides
        }
        # The loads the rest of the controller asks for: each foot's share of the weight,
        # centred where eq 20's ankle torque (the ankle moved by d_C) and the PID's put it.
        offset = (
            self._ipm_offset_m(state, targets, weights, ankles)[0]
            if self.config.use_compensation
            else np.zeros(3)
        )
        weight_n = model.total_mass_kg * self.config.gravity_m_per_s2
        soles, baseline = [], []
        for side in sides:
            link = model.link_index(FOOT_LINKS[side])
            corners, centre, forward, lateral = sole_points_in_world_m(
                self._sole,
                state.link_frame_positions_in_world_m[link],
                state.link_orientations_in_world_xyzw[link],
            )
            load_n = shares[side] * weight_n
            # The latest PID ankle torque moves the CoP too (measured: without it the
            # bench-stand pose falls at 23.4 s, the solver taking the CoP at the heel edge).
            pid_ankle_torque = quaternion.apply(
                quaternion.floats(state.link_orientations_in_world_xyzw[link]),
                self._last_pid_torques[self._ankle_slices[side]],
            )
            cop = (
                ankles[side]
                + offset
                + centre_of_pressure_shift_m(pid_ankle_torque, load_n)
                - centre
            )
            soles.append((corners, centre))
            baseline.append(
                bilinear_corner_loads_n(
                    load_n, np.array([cop @ forward, cop @ lateral]), self._sole
                )
            )
        split = sole_forces_for_com_force(
            force,
            state.com_position_in_world_m,
            np.array([corners for corners, _ in soles]),
            np.array([centre for _, centre in soles]),
            np.array(baseline),
            moment_about_com_nm,
            self.config.sole_friction_coefficient,
        )
        return sum(
            sole_forces_as_legs_torques(
                split,
                soles,
                state.dof_axes_in_world,
                state.dof_origins_in_world_m,
                [self._leg_masks[side] for side in sides],
            )
        )

    def _compensation(
        self,
        state: CharacterState,
        targets: ControlTargets,
        weights: dict[str, float],
        ankles: dict[str, np.ndarray],
        com_force: np.ndarray,
        com_moment: np.ndarray | None,
        events: list[BoundEvent],
    ) -> np.ndarray:
        """§6.3: the IPM ankle torque (eq 20) and, in single stance, the LIPM force (eq 23)."""
        model, config = self.model, self.config
        torque = np.zeros(model.dof_count)
        offset, requested_m = self._ipm_offset_m(state, targets, weights, ankles)
        if requested_m is not None:
            events.append(
                BoundEvent(state.time_s, "ipm_tilt", "com", requested_m, self._tilt_limit_m)
            )
        ankle_torque_in_world = ipm_ankle_torque_in_world(
            model.total_mass_kg, config.gravity_m_per_s2, offset
        )
        for side, weight in weights.items():
            foot = state.link_orientations_in_world_xyzw[model.link_index(FOOT_LINKS[side])]
            torque[self._ankle_slices[side]] += weight * quaternion.apply_inverse(
                foot, ankle_torque_in_world
            )
        if targets.human is not None and targets.stance is not StanceState.DOUBLE_STANCE:
            side = "right" if targets.stance is StanceState.RIGHT_STANCE else "left"
            com_minus_cop = state.com_position_in_world_m - ankles[side]
            sync = lipm_sync_force_n(
                model.total_mass_kg,
                config.gravity_m_per_s2,
                targets.human.com_minus_cop_horizontal_m,
                targets.human.com_height_m,
                com_minus_cop,
                float(com_minus_cop[2]),
            )
            sync_force = np.array([sync[0], sync[1], 0.0])
            if self._through_soles(targets.stance, weights):
                # One sole carries both forces: the sync force's share is what it adds to the
                # sole solution of the CR-VC force alone (the bounds make it nonlinear).
                torque += self._crvc_force_torques(
                    com_force + sync_force, state, targets, weights, ankles, com_moment
                ) - self._crvc_force_torques(com_force, state, targets, weights, ankles, com_moment)
            else:
                torque += self._through_stance_legs(sync_force, state, {side: 1.0})
        return torque
