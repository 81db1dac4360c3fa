"""scripts/reference_walk.py: SIMBICON's swing feedback and torso rule, the double stance's
capture-point target and force, against hand-computed cases; the seeded candidates; a short
walk of each controller; the bad-input line. (The pendulum's capture point, the foot placement
and the leg IK it shares with the loop are tested in tests/motion/test_walker_legs.py.)"""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.sim.character import Character
from styleteleop.sim.world import World

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "reference_walk.py"
HIPS, KNEES, ANKLES = (
    tuple(f"{side}_{joint}" for side in ("left", "right")) for joint in ("hip", "knee", "ankle")
)
NO_FEEDBACK = {"cd_sagittal": 0.0, "cv_sagittal": 0.0, "cd_lateral": 0.0, "cv_lateral": 0.0}


@pytest.fixture(scope="module")
def walk(load_script):
    return load_script("reference_walk")


def _thigh_down_in_world(rotation) -> np.ndarray:
    """The direction from hip to knee: the thigh link's -y axis (URDF Y up)."""
    return rotation.apply([0.0, -1.0, 0.0])


def test_a_flexed_swing_thigh_points_its_knee_forward(walk) -> None:
    thigh = walk.swing_thigh_in_world(0.5, np.zeros(2), np.zeros(2), NO_FEEDBACK)
    np.testing.assert_allclose(
        _thigh_down_in_world(thigh), [math.sin(0.5), 0.0, -math.cos(0.5)], atol=1e-12
    )


def test_the_feedback_adds_c_d_d_plus_c_v_v_each_way(walk) -> None:
    gains = {"cd_sagittal": 0.5, "cv_sagittal": 0.2, "cd_lateral": 1.0, "cv_lateral": 0.4}
    # sagittal: 0.1 + 0.5 * 0.2 + 0.2 * 0.5 = 0.3 rad forward
    forward = walk.swing_thigh_in_world(0.1, np.array([0.2, 0.0]), np.array([0.5, 0.0]), gains)
    np.testing.assert_allclose(
        _thigh_down_in_world(forward), [math.sin(0.3), 0.0, -math.cos(0.3)], atol=1e-12
    )
    # lateral: 1.0 * 0.05 + 0.4 * 0.25 = 0.15 rad towards +y (the COM moving left, the foot
    # goes left to catch it)
    sideways = walk.swing_thigh_in_world(0.0, np.array([0.0, 0.05]), np.array([0.0, 0.25]), gains)
    np.testing.assert_allclose(
        _thigh_down_in_world(sideways), [0.0, math.sin(0.15), -math.cos(0.15)], atol=1e-12
    )


def test_the_two_hips_put_the_pelvis_torque_on_the_pelvis(walk) -> None:
    pelvis, swing = np.array([10.0, -4.0, 2.0]), np.array([3.0, 5.0, -1.0])
    stance = walk.stance_hip_torque_in_world(pelvis, swing)
    np.testing.assert_allclose(stance, [-13.0, -1.0, -1.0])


def test_the_double_stance_target_lies_ahead_of_and_inside_the_new_stance_foot(walk) -> None:
    # T 0.45 s, T_c 0.3 s: growth e^1.5 = 4.4817; step 0.3 x 0.45 = 0.135 m, width 0.15 m
    ankle = np.array([1.0, 0.1])
    left = walk.double_stance_capture_point_target_m(ankle, "left", 0.45, 0.3, 0.15, 0.3)
    np.testing.assert_allclose(left, [1.0 + 0.135 / 3.481689, 0.1 - 0.15 / 5.481689], rtol=1e-6)
    right = walk.double_stance_capture_point_target_m(ankle, "right", 0.45, 0.3, 0.15, 0.3)
    np.testing.assert_allclose(right, [left[0], 0.1 + 0.15 / 5.481689], rtol=1e-6)


def test_the_double_stance_force_pulls_the_capture_point_to_its_target(walk) -> None:
    # 45 kg, T_c 0.3 s: m / T_c^2 = 500 N/m; gain 2, 3 cm short: 30 N towards the target
    force = walk.double_stance_com_force_n(
        np.array([0.10, 0.0]), np.array([0.13, 0.0]), 45.0, 0.3, 2.0, 100.0
    )
    np.testing.assert_allclose(force, [30.0, 0.0])
    capped = walk.double_stance_com_force_n(
        np.array([0.0, 0.0]), np.array([0.3, 0.4]), 45.0, 0.3, 2.0, 100.0
    )
    np.testing.assert_allclose(capped, [60.0, 80.0])  # 500 N along (0.6, 0.8), cut to 100 N


def test_candidates_are_seeded_and_inside_their_ranges(walk) -> None:
    for controller in walk.CONTROLLERS:
        first = walk.candidate(controller, 7)
        assert first == walk.candidate(controller, 7) and first != walk.candidate(controller, 8)
        for name, (low, high) in walk.RANGES[controller].items():
            assert low <= first[name] <= high
        for name, value in walk.HELD[controller].items():
            assert first[name] == value


@pytest.mark.parametrize(
    ("controller", "number", "min_steps"),
    [("simbicon", 155, 15), ("dcm", 253, 9)],  # a step every ~0.3 s / ~0.47 s
)
def test_the_searched_walkers_step_without_falling(walk, controller, number, min_steps) -> None:
    # 5 s: simbicon 155 with its knees' targets dropped (straight legs) falls at 2.0 s
    result = walk.simulate(controller, walk.candidate(controller, number), duration_s=5.0)
    assert result["fall_time_s"] is None
    assert result["steps"] >= min_steps


def test_the_damping_cap_bounds_each_dofs_kd_and_leaves_the_rest(walk) -> None:
    """With a cap the PD damps each DoF by min(Kd, cap): the right hip turning at 1 rad/s on
    each axis against a cap of 2 on its twist axis only, and the knees at 1 rad/s, the left
    capped at 3 (pose at rest, no P term)."""
    with World() as world:
        character = Character(world)
        state = character.read_state()
        model = character.model
        hip = model.dof_slice("right_hip")
        caps = np.full(model.dof_count, np.inf)
        caps[hip.start + 1] = 2.0
        caps[model.dof_slice("left_knee")] = 3.0
        speeds = dict(state.joint_velocities_in_child_rad_per_s)
        speeds["right_hip"] = np.array([1.0, 1.0, 1.0])
        speeds["right_knee"] = speeds["left_knee"] = np.array([1.0])
        moving = dataclasses.replace(state, joint_velocities_in_child_rad_per_s=speeds)
        target = Rotation.from_quat(state.joint_positions["right_hip"])
        capped = walk._Pose(moving, model, caps)
        uncapped = walk._Pose(moving, model)
        np.testing.assert_allclose(capped.pd("right_hip", target, 0.0, 20.0), [-20.0, -2.0, -20.0])
        np.testing.assert_allclose(uncapped.pd("right_hip", target, 0.0, 20.0), [-20.0] * 3)
        for side, kd in (("right", 7.0), ("left", 3.0)):
            knee_rad = float(state.joint_positions[f"{side}_knee"][0])
            np.testing.assert_allclose(
                capped.revolute_pd(f"{side}_knee", knee_rad, 0.0, 7.0), [-kd]
            )


@pytest.mark.parametrize(
    ("delivering", "capped", "expected"),
    [
        # One hip: only its twist DoF (child y, the world's vertical at rest) is capped at
        # 2, so the vertical part is -2 x 3 instead of -20 x 3.
        (("right",), 1.0, {"right": [-20.0, -40.0, -6.0]}),
        # Two hips, half each: the right's share is capped at 2 / 0.5 = 4 on its twist,
        # 0.5 x (-4 x 3); the left's is not, 0.5 x (-20 x 3).
        (
            ("right", "left"),
            1.0,
            {"right": [-10.0, -20.0, -6.0], "left": [-10.0, -20.0, -30.0]},
        ),
        # pelvis_damping_capped 0: the pelvis keeps its pelvis_kd (the session 8-9 runs).
        (("right",), 0.0, {"right": [-20.0, -40.0, -60.0]}),
        (
            ("right", "left"),
            0.0,
            {"right": [-10.0, -20.0, -30.0], "left": [-10.0, -20.0, -30.0]},
        ),
    ],
)
def test_the_pelvis_damping_is_capped_on_each_delivering_hip(
    walk, delivering, capped, expected
) -> None:
    """The pelvis turning at (1, 2, 3) rad/s in the world, Kd 20, no P term, at rest (each
    thigh's child frame: x forward, y up, z to the right, so world z is the hip's twist)."""
    with World() as world:
        character = Character(world)
        state = character.read_state()
        model = character.model
        caps = np.full(model.dof_count, np.inf)
        caps[model.dof_slice("right_hip").start + 1] = 2.0
        turning = dataclasses.replace(
            state, root_angular_velocity_in_world_rad_per_s=np.array([1.0, 2.0, 3.0])
        )
        params = {
            "pelvis_kp": 0.0,
            "pelvis_kd": 20.0,
            "pelvis_lean_rad": 0.0,
            "pelvis_damping_capped": capped,
        }
        shares = walk._Pose(turning, model, caps).pelvis_torque_shares_in_world(params, delivering)
        assert set(shares) == set(expected)
        for side, torque in expected.items():
            np.testing.assert_allclose(shares[side], torque, atol=1e-9)


def _feet_load_buzz_n(walk, params: dict[str, float]) -> float:
    """The median |N_k - (N_k-1 + N_k+1) / 2| of the feet's summed normal force over 1.5 s
    [N]: a period-2 (300 Hz) oscillation's size, 0 for a smooth load."""
    loads: list[float] = []
    walk.simulate(
        "dcm",
        params,
        duration_s=1.5,
        on_step=lambda state: loads.append(sum(state.foot_normal_forces_n.values())),
    )
    n = np.array(loads)
    return float(np.median(np.abs(n[1:-1] - 0.5 * (n[:-2] + n[2:]))))


def test_capping_the_pelvis_damping_stops_the_feet_loads_buzzing(walk) -> None:
    """Candidate 253 with the joints' cap at 0.5: its pelvis_kd of 53 N m s/rad buzzes the
    feet's loads (measured: a median of 135 N against 441 N of weight, alternating between
    ~90 and ~850 N on other candidates); capped on the hips, 0 N."""
    params = {**walk.candidate("dcm", 253), "damping_cap": 0.5}
    assert _feet_load_buzz_n(walk, {**params, "pelvis_damping_capped": 1.0}) < 10.0
    assert _feet_load_buzz_n(walk, {**params, "pelvis_damping_capped": 0.0}) > 60.0


def test_the_pendulum_pivots_ahead_of_the_ankle_along_the_foot(walk) -> None:
    """0.04 m ahead along the foot's horizontal forward axis: +x at rest, +y for a foot
    turned 90 deg to the left."""
    params = {**walk.candidate("dcm", 253), "pivot_ahead_of_ankle_m": 0.04}
    walker = walk._Dcm(params)
    with World() as world:
        character = Character(world)
        state = character.read_state()
        model = character.model
        ankle = state.link_frame_positions_in_world_m[model.link_index("left_ankle")][:2]
        pose = walk._Pose(state, model)
        np.testing.assert_allclose(walker._pivot_m(pose, "left"), ankle + [0.04, 0.0], atol=1e-9)
        orientations = np.array(state.link_orientations_in_world_xyzw)
        foot = model.link_index("left_ankle")
        turned = Rotation.from_euler("z", 90.0, degrees=True) * Rotation.from_quat(
            orientations[foot]
        )
        orientations[foot] = turned.as_quat()
        pose = walk._Pose(
            dataclasses.replace(state, link_orientations_in_world_xyzw=orientations), model
        )
        np.testing.assert_allclose(walker._pivot_m(pose, "left"), ankle + [0.0, 0.04], atol=1e-9)


def test_the_speed_feedback_adds_the_last_steps_shortfall(walk) -> None:
    """Asked 0.8 m/s at gain 1: 0.8 before two touchdowns; after a step at 0.5 m/s (0.25 m in
    0.5 s), 0.8 + 0.3; after one at -0.2 m/s the correction, 1.0, is held at 0.5; gain 0
    keeps 0.8."""
    params = {**walk.candidate("dcm", 253), "speed_m_per_s": 0.8}
    walker = walk._Dcm({**params, "speed_feedback_gain": 1.0})
    off = walk._Dcm({**params, "speed_feedback_gain": 0.0})
    walker._note_touchdown(1.0, 0.2)
    assert walker._gait_speed_m_per_s() == 0.8
    for each in (walker, off):
        each._note_touchdown(1.0, 0.2)
        each._note_touchdown(1.5, 0.45)
    assert walker._gait_speed_m_per_s() == pytest.approx(1.1)
    assert off._gait_speed_m_per_s() == 0.8
    walker._note_touchdown(2.0, 0.35)
    assert walker._gait_speed_m_per_s() == pytest.approx(1.3)


def test_the_double_stance_ends_when_the_rear_foot_is_unloaded(walk) -> None:
    """Share 0.2: 50 N of 450 (0.11) on the rear foot ends it, 200 of 400 does not; nor does
    the landing's first 0.05 s, nor a share of 0 (the rule off)."""
    params = {**walk.candidate("dcm", 253), "double_stance_s": 0.3}
    walker = walk._Dcm({**params, "double_stance_end_load_share": 0.2})

    def state(rear_n: float, front_n: float) -> types.SimpleNamespace:
        return types.SimpleNamespace(foot_normal_forces_n={"right": rear_n, "left": front_n})

    walker.double_stance_left_s = 0.2  # 0.1 s into it
    assert walker._rear_foot_unloaded(state(50.0, 400.0), "right")
    assert not walker._rear_foot_unloaded(state(200.0, 200.0), "right")
    assert not walker._rear_foot_unloaded(state(0.0, 0.0), "right")  # both off the ground
    walker.double_stance_left_s = 0.28  # 0.02 s into it
    assert not walker._rear_foot_unloaded(state(50.0, 400.0), "right")
    walker_off = walk._Dcm({**params, "double_stance_end_load_share": 0.0})
    walker_off.double_stance_left_s = 0.2
    assert not walker_off._rear_foot_unloaded(state(50.0, 400.0), "right")


def _com_shift_under_force_m(walk, force_in_world_n, through_soles: bool) -> np.ndarray:
    """The COM's move [m] over 0.25 s of standing, every joint held by a PD, with the force's
    leg torques (`com_force_as_leg_torques`) added."""
    with World() as world:
        character = Character(world)
        start = character.read_state().com_position_in_world_m.copy()
        for _ in range(150):
            pose = walk._Pose(character.read_state(), character.model)
            torques = {
                **{name: pose.pd(name, Rotation.identity(), 300.0, 10.0) for name in HIPS},
                **{name: pose.pd(name, Rotation.identity(), 200.0, 0.3) for name in ANKLES},
                **{name: pose.revolute_pd(name, 0.0, 300.0, 10.0) for name in KNEES},
                **pose.upper_body_torques(),
            }
            force = np.asarray(force_in_world_n, dtype=float)
            for name, extra in walk.com_force_as_leg_torques(pose, force, through_soles).items():
                torques[name] = torques[name] + extra
            character.command_torques(torques)
            character.send_held_torques()
            world.step()
        return character.read_state().com_position_in_world_m - start


@pytest.mark.parametrize("through_soles", [False, True])
def test_the_double_stance_force_moves_the_com_its_way(walk, through_soles) -> None:
    # Measured: 14-23 mm along 40 N in 0.25 s beyond the held stance's own drift (~1 mm),
    # under 3 mm across it, either way of delivering it.
    held = _com_shift_under_force_m(walk, [0.0, 0.0, 0.0], through_soles)
    for direction in ([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]):
        direction = np.array(direction)
        shift = _com_shift_under_force_m(walk, 40.0 * direction, through_soles) - held
        assert shift @ direction > 0.007
        assert np.linalg.norm(shift[:2] - (shift @ direction) * direction[:2]) < 0.005


@pytest.mark.parametrize("through_soles", [0.0, 1.0])
def test_a_controlled_double_stance_runs_between_the_steps(walk, through_soles) -> None:
    params = {
        **walk.candidate("dcm", 253),
        "double_stance_s": 0.15,
        "double_stance_gain": 2.0,
        "double_stance_through_soles": through_soles,
    }
    result = walk.simulate("dcm", params, duration_s=2.0)
    assert result["fall_time_s"] is None
    assert 2 <= result["steps"] <= 4  # 0.45 s single stances, each followed by 0.15 s


@pytest.mark.parametrize(
    ("arguments", "line"),
    [
        (
            ["--fix", "swing_s=fast"],
            "reference_walk: --fix 'swing_s=fast': the value is not a number",
        ),
        (["--duration", "0"], "reference_walk: --duration 0: must be > 0 s"),
        (["--candidate", "-1"], "reference_walk: --candidate -1: must be >= 0"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(arguments, line) -> None:
    env = {**os.environ, "PYTHONPATH": str(SCRIPT.parents[1] / "src")}
    command = [
        sys.executable,
        str(SCRIPT),
        *(["--candidate", "1"] if "--candidate" not in arguments else []),
        *arguments,
    ]
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [line]
