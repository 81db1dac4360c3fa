"""Measurements behind the controller's defaults (README, "Deviations from the paper").

Run once: ``PYTHONPATH=src python scripts/tune_stand.py [--out results.json]`` (~3 min).

A. §7.2's PID procedure with the root fixed: ramp responses of every joint DoF, summed
   absolute tracking error, for four readings of Table 3's gains (eq 13 per 133 Hz tick as
   printed; continuous gains at 133 Hz; continuous at 600 Hz; continuous at 600 Hz with the
   Kd cap of control/damping.py). A reading that diverges shows the fastest joint at
   Bullet's 100 rad/s clamp.
B. The same gains with the root free, standing on the ground under PID + gravity
   compensation: fall time for chest Kd from Table 3's 36 down (the light pelvis, 6 kg and
   0.02 kg m^2, sits between the chest and both hips and takes all three dampers).
C. §7.2's CR-VC procedure: "tuned to minimize the COM difference between the operator and
   the character when they double-stand". The operator is a synthetic sway (COM +-2 cm
   forward at 0.25 Hz, +-2 cm sideways at 0.2 Hz, about the middle of the feet); each gain
   set runs 6 s and scores the RMS horizontal COM error; a fall disqualifies it.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.controller import (
    DEFAULT_PID_GAINS,
    TABLE3_PID_GAINS,
    BalanceController,
    ControllerConfig,
)
from styleteleop.control.loop import ControlLoop
from styleteleop.control.pid import PidGains
from styleteleop.sim.character import SPHERICAL, Character
from styleteleop.sim.clock import RateClock
from styleteleop.sim.fall import detect_fall
from styleteleop.sim.world import World

RAMP_SLOPE_RAD_PER_S = 1.0  # no reference trajectories yet: a brisk 1 rad/s for every DoF
RAMP_DURATION_S = 0.5
RAMP_HOLD_S = 0.5


def per_tick_gains(gains: dict[str, PidGains], control_hz: float) -> dict[str, PidGains]:
    """Eq 13 as printed, run once per control tick: Ki per summed error, Kd per difference.

    Expressed as the continuous gains the PID takes at dt = 1/control_hz.
    """
    return {
        kind: PidGains(
            g.kp_nm_per_rad, g.ki_nm_per_rad_s * control_hz, g.kd_nm_s_per_rad / control_hz
        )
        for kind, g in gains.items()
    }


def readings() -> dict[str, ControllerConfig]:
    fixed_root = dict(use_crvc=False, use_compensation=False, gravity_through_stance_legs=False)
    return {
        "per_tick_133hz": ControllerConfig.paper_table3(
            pid_gains=per_tick_gains(TABLE3_PID_GAINS, 133), pid_rate_hz=133, **fixed_root
        ),
        "continuous_133hz": ControllerConfig.paper_table3(pid_rate_hz=133, **fixed_root),
        "continuous_600hz": ControllerConfig.paper_table3(**fixed_root),
        "continuous_600hz_kd_cap": dataclasses.replace(
            ControllerConfig.paper_table3(**fixed_root), max_damping_per_step=0.5
        ),
    }


def ramp_response(config: ControllerConfig, joint: str, axis: int) -> tuple[float, float]:
    """Summed |error| [rad s] of one DoF's ramp, and the fastest joint speed [rad/s] seen."""
    clock = RateClock()
    with World() as world:
        character = Character(world, (0.0, 0.0, 1.5), fixed_base=True)
        loop = ControlLoop(world, character, BalanceController(character.model, config), clock)
        base = standing_targets(character, character.read_state())
        spec = character.model.joint(joint)
        error_sum, fastest = 0.0, 0.0
        steps = int((RAMP_DURATION_S + RAMP_HOLD_S) * clock.physics_hz)
        for step in range(steps):
            angle = RAMP_SLOPE_RAD_PER_S * min(step / clock.physics_hz, RAMP_DURATION_S)
            if spec.kind == SPHERICAL:
                rotvec = np.zeros(3)
                rotvec[axis] = angle
                desired = Rotation.from_rotvec(rotvec).as_quat()
            else:  # knees and elbows bend negative
                desired = np.array([-angle])
            targets = dataclasses.replace(
                base, joint_positions={**base.joint_positions, joint: desired}
            )
            state = loop.step(targets)
            if state is None:
                continue
            actual = state.joint_positions[joint]
            if spec.kind == SPHERICAL:
                error = (Rotation.from_quat(actual).inv() * Rotation.from_quat(desired)).magnitude()
            else:
                error = abs(float(desired[0] - actual[0]))
            error_sum += error / clock.control_hz
            fastest = max(
                fastest,
                *(np.abs(v).max() for v in state.joint_velocities_in_child_rad_per_s.values()),
            )
        return error_sum, fastest


def part_a() -> dict:
    results = {}
    for name, config in readings().items():
        total, fastest = 0.0, 0.0
        for spec in actuated_joints():
            for axis in range(spec.dof_count):
                error, speed = ramp_response(config, spec.name, axis)
                total += error
                fastest = max(fastest, speed)
        results[name] = {"summed_error_rad_s": total, "fastest_joint_rad_per_s": fastest}
        print(f"A {name:26s} summed error {total:8.3f} rad s, fastest joint {fastest:6.1f} rad/s")
    return results


def actuated_joints() -> tuple:
    """The character's actuated joints (from a throwaway world)."""
    with World() as world:
        return Character(world, (0.0, 0.0, 1.5), fixed_base=True).model.actuated_joints


def stand(config: ControllerConfig, duration_s: float, sway: bool = False) -> dict:
    """Stand (optionally following the synthetic operator sway): fall time and RMS COM error."""
    clock = RateClock()
    with World() as world:
        character = Character(world)
        loop = ControlLoop(world, character, BalanceController(character.model, config), clock)
        base = standing_targets(character, character.read_state())
        squares, ticks = 0.0, 0
        for step in range(int(duration_s * clock.physics_hz)):
            t = step / clock.physics_hz
            targets = base
            if sway:
                w_x, w_y = 2 * math.pi * 0.25, 2 * math.pi * 0.2
                offset = np.array([0.02 * math.sin(w_x * t), 0.02 * math.sin(w_y * t), 0.0])
                velocity = np.array(
                    [0.02 * w_x * math.cos(w_x * t), 0.02 * w_y * math.cos(w_y * t), 0]
                )
                targets = dataclasses.replace(
                    base,
                    com_position_in_world_m=base.com_position_in_world_m + offset,
                    com_velocity_in_world_m_per_s=velocity,
                )
            state = loop.step(targets)
            if state is None:
                continue
            if detect_fall(state):
                return {"fall_time_s": state.time_s, "rms_com_error_m": None}
            error = targets.com_position_in_world_m[:2] - state.com_position_in_world_m[:2]
            squares += float(error @ error)
            ticks += 1
        return {"fall_time_s": None, "rms_com_error_m": math.sqrt(squares / max(ticks, 1))}


def part_b() -> dict:
    results = {}
    for chest_kd in (36.0, 30.0, 20.0, 15.0, 10.0, 5.0):
        gains = {**TABLE3_PID_GAINS, "chest": PidGains(2500.0, 40.0, chest_kd)}
        config = ControllerConfig(pid_gains=gains, use_crvc=False)
        results[str(chest_kd)] = stand(config, 10.0)
        print(f"B chest Kd {chest_kd:5.1f}: fall time {results[str(chest_kd)]['fall_time_s']}")
    return results


def part_c() -> dict:
    results = {}
    table3 = ControllerConfig.paper_table3(
        pid_gains=dict(DEFAULT_PID_GAINS), max_damping_per_step=0.5
    )
    grid = itertools.product(
        (50.0, 200.0, 500.0, 1000.0, 2000.0, 4000.0),
        (30.0, 100.0, 200.0, 400.0),
        (5000.0,),
        (20.0,),
    )
    # Root Kd beyond 20 is held for a whole 133 Hz tick on the light pelvis: the last rows show
    # where it starts to chatter.
    root_kd_sweep = [(1000.0, 200.0, 5000.0, kd) for kd in (10.0, 50.0, 100.0)]
    candidates = [(50.0, 30.0, 5000.0, 1000.0), *grid, *root_kd_sweep]
    for com_kp, com_kd, root_kp, root_kd in candidates:
        config = dataclasses.replace(
            table3,
            com_kp_n_per_m=com_kp,
            com_kd_n_s_per_m=com_kd,
            root_kp_nm_per_rad=root_kp,
            root_kd_nm_s_per_rad=root_kd,
        )
        key = f"com {com_kp:g}/{com_kd:g} root {root_kp:g}/{root_kd:g}"
        results[key] = stand(config, 6.0, sway=True)
        print(f"C {key:34s} {results[key]}")
    standing = {k: v for k, v in results.items() if v["fall_time_s"] is None}
    best = min(standing, key=lambda k: standing[k]["rms_com_error_m"]) if standing else None
    print(f"C best: {best}")
    return {"runs": results, "best": best}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="write the results as JSON here")
    parser.add_argument("--parts", default="abc", help="which parts to run, e.g. 'c'")
    args = parser.parse_args()
    results = {}
    for part, run in (("a", part_a), ("b", part_b), ("c", part_c)):
        if part in args.parts:
            results[part] = run()
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(results, handle, indent=2)


if __name__ == "__main__":
    main()
