"""A reference walking controller on this character: SIMBICON (Yin, Loken, van de Panne 2007).

Run: ``PYTHONPATH=src python scripts/simbicon_walk.py --candidate 155`` (a few seconds), or
``--search 200 [--jobs 2] [--fix swing_s=0.45]`` (about 10 minutes on two cores).

No operator, no capture, no motion stage, none of section 6's terms: only the textbook
balance controller, to answer whether this character, on the paper's ground, can walk at all
under plain joint torques, and at which cadence (README, "Why the walk falls"). Per physics
step (600 Hz):
- a four-state machine per step: the swing leg lifts for ``swing_s`` (state 0: hip flexed,
  knee bent), then reaches until its foot touches the ground (state 1, at least 0.02 s),
  then the legs swap;
- the pelvis is held upright, facing +x, by a world-frame PD whose torque the stance hip
  alone delivers (tau_stance = -tau_pelvis - tau_swing, SIMBICON's torso rule);
- the swing thigh's world angle, sagittal and lateral, is its nominal angle plus
  c_d d + c_v v, with d the COM's horizontal offset from the stance ankle and v its velocity
  (SIMBICON's balance feedback; the paper's eq 12 with the operator's terms left out);
- every other joint: a PD in its own child frame (the swing foot kept level in the world).

The character starts standing, moving sideways at ``lateral_speed0`` (an initial condition set
before the first step, towards the first stance foot; nothing is reset afterwards). The search
draws candidate parameter sets uniformly from `RANGES` with candidate k's own seed k, so a
candidate number names one set on every machine.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.sim.character import URDF_TO_WORLD_XYZW, Character
from styleteleop.sim.fall import detect_fall
from styleteleop.sim.world import World

URDF_TO_WORLD = Rotation.from_quat(URDF_TO_WORLD_XYZW)
# (low, high) of each parameter; the order is the draw order of a candidate's generator.
RANGES: dict[str, tuple[float, float]] = {
    "cd_sagittal": (0.0, 1.0),  # c_d [rad/m]
    "cv_sagittal": (0.0, 0.6),  # c_v [rad s/m]
    "cd_lateral": (0.0, 1.0),
    "cv_lateral": (0.0, 0.6),
    "swing_s": (0.2, 0.4),  # state 0's length [s]
    "swing_hip_rad": (0.2, 0.7),  # state 0's thigh flexion from the vertical
    "swing_knee_rad": (-1.4, -0.5),
    "reach_hip_rad": (-0.3, 0.2),  # state 1's
    "stance_knee_rad": (-0.3, 0.0),
    "pelvis_lean_rad": (-0.05, 0.15),  # forward
    "pelvis_kp": (500.0, 3000.0),  # [N m/rad]
    "pelvis_kd": (50.0, 300.0),  # [N m s/rad]
    "hip_kp": (300.0, 1200.0),
    "hip_kd": (10.0, 60.0),
    "knee_kp": (300.0, 1000.0),
    "knee_kd": (10.0, 50.0),
    "ankle_kp": (10.0, 100.0),  # the swing ankle's; the stance ankle's is 3 times it
    "lateral_speed0": (0.1, 0.35),  # [m/s]
}
REACH_KNEE_RAD = -0.05
ANKLE_KD = 0.3  # the foot's inertia is ~0.0009 kg m^2: Kd dt / I = 0.56 at 600 Hz
UPPER_BODY_GAINS = {  # (Kp [N m/rad], Kd [N m s/rad]), each joint held at its rest rotation
    "chest": (600.0, 10.0),
    "neck": (30.0, 0.5),
    "right_shoulder": (60.0, 1.0),
    "left_shoulder": (60.0, 1.0),
}
ELBOW_TARGET_RAD, ELBOW_KP, ELBOW_KD = 0.2, 30.0, 0.5
OTHER_SIDE = {"left": "right", "right": "left"}


def candidate(number: int) -> dict[str, float]:
    """The search's parameter set ``number``: each value uniform in its range."""
    rng = np.random.default_rng(number)
    return {name: float(rng.uniform(low, high)) for name, (low, high) in RANGES.items()}


def swing_thigh_in_world(
    flexion_rad: float,
    com_offset_from_stance_ankle_m: np.ndarray,
    com_velocity_m_per_s: np.ndarray,
    params: dict[str, float],
) -> Rotation:
    """The swing thigh's target orientation in the world (facing +x): flexed forward by
    ``flexion_rad`` + c_d d_x + c_v v_x, swung sideways (towards +y) by c_d d_y + c_v v_y."""
    d, v = com_offset_from_stance_ankle_m, com_velocity_m_per_s
    sagittal = flexion_rad + params["cd_sagittal"] * d[0] + params["cv_sagittal"] * v[0]
    lateral = params["cd_lateral"] * d[1] + params["cv_lateral"] * v[1]
    # A rotation about world -y moves the foot forward, about +x towards +y.
    swing = Rotation.from_rotvec([lateral, 0.0, 0.0]) * Rotation.from_rotvec([0.0, -sagittal, 0.0])
    return swing * URDF_TO_WORLD


def stance_hip_torque_in_world(
    pelvis_torque_in_world: np.ndarray, swing_hip_torque_in_world: np.ndarray
) -> np.ndarray:
    """SIMBICON's torso rule: a hip's torque acts as -tau on the pelvis, so the stance hip's
    -tau_pelvis - tau_swing makes the two hips together put tau_pelvis on it [N m, world]."""
    return -np.asarray(pelvis_torque_in_world) - np.asarray(swing_hip_torque_in_world)


def spherical_pd_torque_in_child(
    rotation_xyzw, target: Rotation, velocity_in_child, kp: float, kd: float
) -> np.ndarray:
    """Kp log(q^-1 q_target) - Kd omega, in the joint's child frame [N m]."""
    error_in_child = (Rotation.from_quat(rotation_xyzw).inv() * target).as_rotvec()
    return kp * error_in_child - kd * np.asarray(velocity_in_child)


def simulate(params: dict[str, float], duration_s: float) -> dict[str, float]:
    """Walk for up to ``duration_s``: the fall time (None if it stood), steps, COM travel."""
    with World() as world:
        character = Character(world)
        links = {name: i for i, name in enumerate(character.model.link_names)}
        stance, state, state_time_s, steps = "left", 0, 0.0, 0
        world.bullet.resetBaseVelocity(
            character.body_id,
            [0.0, params["lateral_speed0"], 0.0],
            [0.0, 0.0, 0.0],
            physicsClientId=world.client_id,
        )
        start = character.read_state().com_position_in_world_m.copy()
        pelvis_target = Rotation.from_rotvec([0.0, params["pelvis_lean_rad"], 0.0]) * URDF_TO_WORLD
        fall_time_s = None
        dt = world.config.timestep_s
        for _ in range(round(duration_s / dt)):
            state_now = character.read_state()
            if detect_fall(state_now):
                fall_time_s = state_now.time_s
                break
            swing = OTHER_SIDE[stance]
            state_time_s += dt
            if state == 0 and state_time_s >= params["swing_s"]:
                state = 1
            elif (
                state == 1
                and state_now.feet_in_contact[swing]
                and state_time_s > params["swing_s"] + 0.02
            ):
                stance, swing, state, state_time_s, steps = swing, stance, 0, 0.0, steps + 1
            character.command_torques(
                _torques(state_now, links, stance, state, params, pelvis_target)
            )
            character.send_held_torques()
            world.step()
        travel = state_now.com_position_in_world_m[:2] - start[:2]
    return {
        "fall_time_s": fall_time_s,
        "steps": steps,
        "travel_x_m": float(travel[0]),
        "travel_y_m": float(travel[1]),
    }


def _torques(state, links, stance, phase, params, pelvis_target) -> dict[str, np.ndarray]:
    swing = OTHER_SIDE[stance]
    joints, velocities = state.joint_positions, state.joint_velocities_in_child_rad_per_s

    def link_in_world(name: str) -> Rotation:
        return Rotation.from_quat(state.link_orientations_in_world_xyzw[links[name]])

    def pd(name, target, kp, kd):
        return spherical_pd_torque_in_child(joints[name], target, velocities[name], kp, kd)

    pelvis = Rotation.from_quat(state.root_orientation_in_world_xyzw)
    pelvis_error = (pelvis_target * pelvis.inv()).as_rotvec()
    pelvis_torque_in_world = params["pelvis_kp"] * pelvis_error - params["pelvis_kd"] * np.asarray(
        state.root_angular_velocity_in_world_rad_per_s
    )
    stance_ankle = state.link_frame_positions_in_world_m[links[f"{stance}_ankle"]]
    thigh = swing_thigh_in_world(
        params["swing_hip_rad"] if phase == 0 else params["reach_hip_rad"],
        state.com_position_in_world_m[:2] - stance_ankle[:2],
        state.com_velocity_in_world_m_per_s[:2],
        params,
    )
    torques = {}
    torques[f"{swing}_hip"] = pd(
        f"{swing}_hip", pelvis.inv() * thigh, params["hip_kp"], params["hip_kd"]
    )
    swing_hip_in_world = link_in_world(f"{swing}_hip").apply(torques[f"{swing}_hip"])
    torques[f"{stance}_hip"] = (
        link_in_world(f"{stance}_hip")
        .inv()
        .apply(stance_hip_torque_in_world(pelvis_torque_in_world, swing_hip_in_world))
    )
    swing_knee = params["swing_knee_rad"] if phase == 0 else REACH_KNEE_RAD
    for side, target in ((swing, swing_knee), (stance, params["stance_knee_rad"])):
        name = f"{side}_knee"
        torques[name] = np.array(
            [
                params["knee_kp"] * (target - joints[name][0])
                - params["knee_kd"] * velocities[name][0]
            ]
        )
    level_foot_in_shank = link_in_world(f"{swing}_knee").inv() * URDF_TO_WORLD
    torques[f"{swing}_ankle"] = pd(
        f"{swing}_ankle", level_foot_in_shank, params["ankle_kp"], ANKLE_KD
    )
    torques[f"{stance}_ankle"] = pd(
        f"{stance}_ankle", Rotation.identity(), 3.0 * params["ankle_kp"], ANKLE_KD
    )
    for name, (kp, kd) in UPPER_BODY_GAINS.items():
        torques[name] = pd(name, Rotation.identity(), kp, kd)
    for name in ("right_elbow", "left_elbow"):
        torques[name] = np.array(
            [ELBOW_KP * (ELBOW_TARGET_RAD - joints[name][0]) - ELBOW_KD * velocities[name][0]]
        )
    return torques


def _run_candidate(job: tuple[int, dict[str, float], float]) -> tuple[int, dict[str, float]]:
    number, fixed, duration_s = job
    return number, simulate({**candidate(number), **fixed}, duration_s)


def _fail(message: str) -> None:
    print(f"simbicon_walk: {message}", file=sys.stderr)
    sys.exit(2)


def _parse_assignments(items: list[str]) -> dict[str, float]:
    values = {}
    for item in items:
        name, _, value = item.partition("=")
        if name not in RANGES:
            _fail(f"--fix {item!r}: unknown parameter {name!r}; parameters are {list(RANGES)}")
        try:
            values[name] = float(value)
        except ValueError:
            _fail(f"--fix {item!r}: the value is not a number")
    return values


def _describe(result: dict[str, float], duration_s: float) -> str:
    fall = result["fall_time_s"]
    up = f"fell at {fall:.2f} s" if fall is not None else f"up all {duration_s:g} s"
    return (
        f"{up}, {result['steps']} steps, COM travel x {result['travel_x_m']:+.2f} m "
        f"y {result['travel_y_m']:+.2f} m"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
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
    fixed = _parse_assignments(args.fix)
    if (args.candidate is None) == (args.search is None):
        _fail("give one of --candidate N or --search N")
    if args.candidate is not None:
        params = {**candidate(args.candidate), **fixed}
        print("parameters:", ", ".join(f"{k}={v:.3f}" for k, v in params.items()))
        print(
            f"candidate {args.candidate}:",
            _describe(simulate(params, args.duration), args.duration),
        )
        return
    jobs = [(number, fixed, args.duration) for number in range(args.search)]
    with multiprocessing.Pool(args.jobs) as pool:
        results = dict(pool.imap_unordered(_run_candidate, jobs))

    def time_up(number: int) -> float:
        fall = results[number]["fall_time_s"]
        return args.duration if fall is None else fall

    ranked = sorted(results, key=time_up, reverse=True)
    stood = sum(results[n]["fall_time_s"] is None for n in results)
    fixed_text = ", ".join(args.fix) or "nothing fixed"
    print(f"{args.search} candidates ({fixed_text}): {stood} up all {args.duration:g} s")
    for number in ranked[:5]:
        print(f"  candidate {number}:", _describe(results[number], args.duration))


if __name__ == "__main__":
    main()
