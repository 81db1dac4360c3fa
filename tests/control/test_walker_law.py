"""The reference walker's law in the controller: SIMBICON's torso rule on the stance hips
(``stance_hip_law="torso_rule"``) and eq 16's root PD at the PID's rate
(``root_torque_at_pid_rate``), against hand-computed cases and the control-rate form."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.benchmarks.stand import standing_targets
from styleteleop.control.controller import (
    BalanceController,
    ControllerConfig,
    root_share_on_hip_in_child,
)
from styleteleop.control.pid import JointPid
from styleteleop.motion.stance import StanceState
from styleteleop.sim.character import Character
from styleteleop.sim.world import World


def test_a_hips_share_of_the_root_pd_is_minus_the_share_in_its_frame() -> None:
    # Thigh frame = world, weight 1: share = Kp e - Kd w = (10, 0, 0) - 5 (1, 2, 3)
    hip = root_share_on_hip_in_child(
        1.0, np.array([10.0, 0.0, 0.0]), np.full(3, 5.0), np.array([1.0, 2.0, 3.0]), np.eye(3), None
    )
    np.testing.assert_allclose(hip, [-5.0, 10.0, 15.0])
    # Weight 0.5, the hip's damping cap (2, 10, 10): the share's gain at most cap / weight
    capped = root_share_on_hip_in_child(
        0.5,
        np.array([10.0, 0.0, 0.0]),
        np.full(3, 5.0),
        np.array([1.0, 2.0, 3.0]),
        np.eye(3),
        np.array([2.0, 10.0, 10.0]),
    )
    np.testing.assert_allclose(capped, -0.5 * np.array([10.0 - 4.0, -10.0, -15.0]))
    assert not root_share_on_hip_in_child(
        0.0, np.ones(3), np.ones(3), np.ones(3), np.eye(3), None
    ).any()


def test_the_damping_gain_along_a_turned_hip_is_the_world_axis_its_dof_lies_on() -> None:
    # The thigh turned 90 deg about z: its x axis is the world's y, its y the world's -x.
    thigh = Rotation.from_rotvec([0.0, 0.0, math.pi / 2]).as_matrix()
    gains = np.array([1.0, 2.0, 3.0])  # per world axis
    omega = np.array([0.0, 0.0, 0.0])
    stiffness = np.array([0.0, 4.0, 0.0])  # along world y: the thigh's x
    np.testing.assert_allclose(
        root_share_on_hip_in_child(1.0, stiffness, gains, omega, thigh, None),
        [-4.0, 0.0, 0.0],
        atol=1e-12,
    )
    # spinning about world x (the thigh's -y) at 1 rad/s: damped with world x's gain, 1
    spin = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(
        root_share_on_hip_in_child(1.0, np.zeros(3), gains, spin, thigh, None),
        [0.0, -1.0, 0.0],
        atol=1e-12,
    )


def test_the_pid_clears_the_masked_error_sums_only() -> None:
    pid = JointPid(np.zeros(2), np.ones(2), np.zeros(2), np.full(2, 100.0), 0.5)
    pid.step(np.array([1.0, 1.0]))
    pid.clear_error_sums(np.array([True, False]))
    np.testing.assert_allclose(pid.step(np.array([0.0, 0.0])), [0.0, 0.5])  # Ki dt sum


@pytest.fixture(scope="module")
def posed():
    """A standing state whose joints are turned a little, and standing targets with the pelvis
    to be pitched 5 deg: every hip has a PID error and a share of a root torque."""
    with World() as world:
        character = Character(world)
        rest = character.read_state()
        turned = {
            name: (Rotation.from_quat(q) * Rotation.from_rotvec([0.05, -0.03, 0.04])).as_quat()
            if len(q) == 4
            else np.asarray(q) - 0.05
            for name, q in rest.joint_positions.items()
        }
        character.set_pose(turned)
        state = character.read_state()
        pitched = Rotation.from_euler("y", 5, degrees=True) * Rotation.from_quat(
            rest.root_orientation_in_world_xyzw
        )
        targets = dataclasses.replace(
            standing_targets(character, rest), root_orientation_in_world_xyzw=pitched.as_quat()
        )
        return character.model, state, targets


def _torques(model, state, targets, stance, **config):
    controller = BalanceController(model, ControllerConfig(**config))
    controller.update(state, dataclasses.replace(targets, stance=stance))
    root = (state.root_orientation_in_world_xyzw, state.root_angular_velocity_in_world_rad_per_s)
    return controller.torques(state.joint_positions, state.time_s, root)


def _in_world(model, state, side, torque):
    thigh = state.link_orientations_in_world_xyzw[model.link_index(f"{side}_hip")]
    return Rotation.from_quat(thigh).apply(torque)


def test_in_single_stance_the_stance_hip_relays_minus_the_swing_hips_pid(posed) -> None:
    """Left stance: the hips' PID torques cancel on the pelvis (the stance hip puts minus the
    swing hip's torque on it); without the rule the stance hip has its own PID."""
    model, state, targets = posed
    left, right = model.dof_slice("left_hip"), model.dof_slice("right_hip")
    ruled = _torques(model, state, targets, StanceState.LEFT_STANCE, stance_hip_law="torso_rule")
    plain = _torques(model, state, targets, StanceState.LEFT_STANCE)
    pid = ruled.terms["pid"]
    np.testing.assert_allclose(pid[right], plain.terms["pid"][right])  # the swing hip's own
    assert np.linalg.norm(pid[right]) > 1.0
    np.testing.assert_allclose(
        _in_world(model, state, "left", pid[left]),
        -_in_world(model, state, "right", pid[right]),
        atol=1e-9,
    )
    assert not np.allclose(plain.terms["pid"][left], pid[left])
    # every other joint keeps its PID
    others = np.ones(model.dof_count, dtype=bool)
    others[left] = False
    np.testing.assert_allclose(pid[others], plain.terms["pid"][others])


def test_in_double_stance_the_hips_deliver_the_root_torque_alone(posed) -> None:
    model, state, targets = posed
    ruled = _torques(model, state, targets, StanceState.DOUBLE_STANCE, stance_hip_law="torso_rule")
    for side in ("left", "right"):
        assert not ruled.terms["pid"][model.dof_slice(f"{side}_hip")].any()
        assert np.linalg.norm(ruled.terms["crvc_torque"][model.dof_slice(f"{side}_hip")]) > 0


@pytest.mark.parametrize("stance", [StanceState.LEFT_STANCE, StanceState.DOUBLE_STANCE])
def test_the_root_pd_at_the_pid_rate_is_the_ticks_on_the_ticks_state(posed, stance) -> None:
    """Uncapped, on the tick's own root motion, the per-step root torque is the control-rate
    term (to rounding: the damping is taken in the thigh frames)."""
    model, state, targets = posed
    uncapped = dict(max_damping_per_step=math.inf, max_damping_per_step_overrides={})
    fast = _torques(model, state, targets, stance, root_torque_at_pid_rate=True, **uncapped)
    held = _torques(model, state, targets, stance, **uncapped)
    np.testing.assert_allclose(fast.terms["crvc_torque"], held.terms["crvc_torque"], atol=1e-9)
    np.testing.assert_allclose(fast.total, held.total, atol=1e-9)
    assert np.linalg.norm(held.terms["crvc_torque"]) > 1.0


def test_the_root_pd_at_the_pid_rate_follows_the_roots_motion_between_ticks(posed) -> None:
    model, state, targets = posed
    controller = BalanceController(model, ControllerConfig(root_torque_at_pid_rate=True))
    assert controller.needs_root_motion
    assert not BalanceController(model, ControllerConfig()).needs_root_motion
    controller.update(state, targets)
    tipped = (
        Rotation.from_rotvec([0.1, 0.0, 0.0])
        * Rotation.from_quat(state.root_orientation_in_world_xyzw)
    ).as_quat()
    still = np.zeros(3)
    upright = controller.torques(
        state.joint_positions, 0.0, (state.root_orientation_in_world_xyzw, still)
    )
    leaning = controller.torques(state.joint_positions, 0.0, (tipped, still))
    hips = [model.dof_slice(f"{side}_hip") for side in ("left", "right")]
    change = sum(
        np.linalg.norm(leaning.terms["crvc_torque"][dofs] - upright.terms["crvc_torque"][dofs])
        for dofs in hips
    )
    assert change > 100.0  # 0.1 rad at Kp 5000 N m/rad, over the two hips
    with pytest.raises(RuntimeError, match="root_motion"):
        controller.torques(state.joint_positions, 0.0)


def test_the_walker_law_options_are_validated() -> None:
    with pytest.raises(ValueError, match="stance_hip_law"):
        ControllerConfig(stance_hip_law="simbicon")
    with pytest.raises(ValueError, match="root_torque_through_soles"):
        ControllerConfig(root_torque_at_pid_rate=True, root_torque_through_soles=True)


def test_the_roots_motion_read_alone_is_the_states() -> None:
    with World() as world:
        character = Character(world)
        world.bullet.resetBaseVelocity(
            character.body_id, [0.0, 0.0, 0.0], [0.3, -0.2, 0.5], physicsClientId=world.client_id
        )
        world.step()
        state = character.read_state()
        orientation, angular_velocity = character.read_root_motion()
    np.testing.assert_allclose(orientation, state.root_orientation_in_world_xyzw, atol=1e-6)
    np.testing.assert_allclose(
        angular_velocity, state.root_angular_velocity_in_world_rad_per_s, atol=1e-9
    )


def test_the_com_force_can_be_kept_to_the_double_stance() -> None:
    """A COM target 3 cm ahead of the standing character (feet on the ground): the force's
    torques are there in both stances by default, in double stance only with the option."""
    with World() as world:
        character = Character(world)
        for _ in range(10):  # a few steps on the ground: the feet's contacts are there
            world.step()
        state = character.read_state()
        targets = dataclasses.replace(
            standing_targets(character, state),
            com_position_in_world_m=state.com_position_in_world_m + [0.03, 0.0, 0.0],
        )
        model = character.model
    assert all(state.feet_in_contact.values())
    for stance in (StanceState.LEFT_STANCE, StanceState.DOUBLE_STANCE):
        on = _torques(model, state, targets, stance)
        off = _torques(model, state, targets, stance, com_force_in_single_stance=False)
        assert np.linalg.norm(on.terms["crvc_force"]) > 1.0, stance
        if stance is StanceState.DOUBLE_STANCE:
            np.testing.assert_array_equal(off.terms["crvc_force"], on.terms["crvc_force"])
        else:
            assert not off.terms["crvc_force"].any()


def test_a_stance_ankles_extra_torque_is_put_on_its_foot(posed) -> None:
    model, state, targets = posed
    torque_in_world = np.array([4.0, 8.0, 0.0])
    with_torque = dataclasses.replace(
        targets, stance_ankle_torques_in_world_nm={"left": torque_in_world}
    )
    # (without the flip bound, which would clamp the ankle's sum)
    out = _torques(model, state, with_torque, StanceState.LEFT_STANCE, use_bounds=False)
    plain = _torques(model, state, targets, StanceState.LEFT_STANCE, use_bounds=False)
    ankle = model.dof_slice("left_ankle")
    foot = Rotation.from_quat(state.link_orientations_in_world_xyzw[model.link_index("left_ankle")])
    np.testing.assert_allclose(
        foot.apply(out.terms["ankle_cop"][ankle]), torque_in_world, atol=1e-12
    )
    others = np.ones(model.dof_count, dtype=bool)
    others[ankle] = False
    assert not out.terms["ankle_cop"][others].any()
    assert not plain.terms["ankle_cop"].any()
    np.testing.assert_allclose(out.total - plain.total, out.terms["ankle_cop"], atol=1e-9)
