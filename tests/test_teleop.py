"""The whole loop on a standing virtual operator: the motion stage's targets hold it up."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT
from styleteleop.capture.scripted_operators import read_standing_operator
from styleteleop.capture.sensor_noise import SensorNoiseConfig, apply_sensor_noise
from styleteleop.capture.virtual_body import VirtualHumanBody, humanoid_skeleton
from styleteleop.control.controller import ANKLE_FLIP_BOUNDS, ControllerConfig
from styleteleop.control.force_distribution import SoleGeometry, sole_torque_share
from styleteleop.presets import papers_method
from styleteleop.sim.character import Character
from styleteleop.teleop import TeleopConfig, TeleopRun

SHIFT_SETTLE_S, SHIFT_PERIOD_S, SHIFT_AMPLITUDE_M = 1.5, 4.0, 0.06
_COMMAND_TORQUES = Character.command_torques


def standing_recording(stature_m: float, duration_s: float, rate_hz: float = 16.0) -> Recording:
    """The virtual body's rest pose held still, as a clean 16 Hz sensor reports it."""
    return read_standing_operator(
        operator_height_m=stature_m,
        capture_rate_hz=rate_hz,
        duration_s=duration_s,
        noise=SensorNoiseConfig.off(),
    )


def weight_shift_recording(stature_m: float, duration_s: float, rate_hz: float = 16.0) -> Recording:
    """The virtual body standing still for SHIFT_SETTLE_S, then swaying its pelvis sideways,
    SHIFT_AMPLITUDE_M * sin(2 pi t / SHIFT_PERIOD_S) along +y (left first), feet flat and
    fixed: both legs roll about the forward axis by asin(shift / leg), the ankles undo it."""
    body = VirtualHumanBody(stature_m)
    rest = body.rest_link_poses().positions_in_world_m
    leg_m = float(rest["left_hip"][0, 2] - rest["left_ankle"][0, 2])
    times_s = np.arange(int(duration_s * rate_hz) + 1) / rate_hz
    phase = 2 * np.pi * np.maximum(times_s - SHIFT_SETTLE_S, 0.0) / SHIFT_PERIOD_S
    shift_m = SHIFT_AMPLITUDE_M * np.sin(phase)
    roll_rad = -np.arcsin(shift_m / leg_m)
    root_m = np.zeros((len(times_s), 3))
    root_m[:, 1] = shift_m
    root_m[:, 2] = body.hip_height_m - leg_m * (1 - np.cos(roll_rad))
    count = len(times_s)
    joints = {
        j.name: Rotation.identity(count) for j in humanoid_skeleton().joints if j.kind != "fixed"
    }
    for side in ("left", "right"):
        joints[f"{side}_hip"] = Rotation.from_rotvec(np.outer(roll_rad, [1.0, 0.0, 0.0]))
        joints[f"{side}_ankle"] = joints[f"{side}_hip"].inv()
    poses = body.link_poses(root_m, Rotation.identity(count), joints)
    positions_m, orientations_xyzw = body.azure_joints_in_world(poses)
    confidence = np.full(JOINT_COUNT, JointConfidence.HIGH, dtype=np.uint8)
    frames = tuple(
        OperatorFrame(float(times_s[k]), positions_m[k], confidence, orientations_xyzw[k])
        for k in range(count)
    )
    return Recording(
        source="test:weight-shift",
        format="deepmimic-clip",
        frames=frames,
        metadata={"operator_height_m": stature_m},
    )


def _com_sway(tmp_path, controller: ControllerConfig) -> tuple[bool, float, float]:
    """(fell, amplitude [m], correlation) of the character's lateral COM against the sway."""
    duration_s = SHIFT_SETTLE_S + SHIFT_PERIOD_S
    config = TeleopConfig(  # section 6's ankle bounds: the paper's method's legs with them
        duration_s=duration_s,
        operator_height_m=1.75,
        controller=controller,
        motion=papers_method().motion,
    )
    run = TeleopRun(config, tmp_path, recording=weight_shift_recording(1.75, duration_s + 0.5))
    metrics = run.run()
    ticks = [json.loads(line) for line in (tmp_path / "trajectory.jsonl").read_text().splitlines()]
    times_s = np.array([tick["time_s"] for tick in ticks])
    com_y_m = np.array([tick["com_position_m"][1] for tick in ticks])
    swaying = times_s > SHIFT_SETTLE_S
    sway = np.sin(2 * np.pi * (times_s[swaying] - SHIFT_SETTLE_S) / SHIFT_PERIOD_S)
    centred = com_y_m[swaying] - com_y_m[swaying].mean()
    amplitude_m = float(sway @ centred / (sway @ sway))
    return metrics["fell"], amplitude_m, float(np.corrcoef(sway, centred)[0, 1])


def test_the_character_follows_a_weight_shift_under_either_ankle_bound(tmp_path) -> None:
    """The first rung before stepping. The operator's COM sways ~0.05 m (scaled). With the COM
    velocity target a one-tick difference over a nominal 1/133 s, eq 27's whole-body flip bound
    let the feet roll onto their edges and slide: the COM swayed 0.013 m (correlation 0.68);
    with the target over a 0.1 s window of the actual tick times it sways 0.040 m (0.83), and
    with each stance ankle bounded by its own foot's tipping torque 0.051 m (0.88). Round 5's
    damping cap 0.2 (for the noisy stand) lowers the whole-body case to 0.034 m (0.80): the
    bar is 0.03 m / 0.75, still far above the 0.013 m of a character that does not follow."""
    for bound in ANKLE_FLIP_BOUNDS:
        fell, amplitude_m, correlation = _com_sway(
            tmp_path / bound, ControllerConfig(ankle_flip_bound=bound)
        )
        assert not fell, bound
        assert amplitude_m > 0.03 and correlation > 0.75, (bound, amplitude_m, correlation)


def test_a_standing_operator_keeps_the_character_standing(tmp_path) -> None:
    """Before eq 9 was read on leg lengths this fell at 1.1-1.6 s (the legs sank to 60 deg).
    Its ankles' recorded torques (in the foot frames) stay well within what the soles hold
    under the feet's loads (measured, the default method: at most 0.46 of it, in the first
    ticks on the ground, median 0.11; the paper's method: 0.24, median 0.10)."""
    config = TeleopConfig(duration_s=3.0, operator_height_m=1.75)
    metrics = TeleopRun(config, tmp_path, recording=standing_recording(1.75, 3.5)).run()
    assert not metrics["fell"]
    assert metrics["duration_s"] >= 2.99
    ticks = [json.loads(line) for line in (tmp_path / "trajectory.jsonl").read_text().splitlines()]
    shares = [
        sole_torque_share(
            np.array(tick["ankle_torques_in_foot_nm"][side]),
            tick["foot_normal_forces_n"][side],
            SoleGeometry(),
        )
        for tick in ticks
        if tick["time_s"] >= 0.1  # at 0 s the character is put on the ground, unloaded
        for side in ("left", "right")
    ]
    assert all(share is not None for share in shares)  # both feet carry load throughout
    assert max(shares) < 0.5


def test_a_noisy_standing_operator_keeps_the_character_standing(tmp_path) -> None:
    """With the default sensor noise this fell at 1.7 s: the straight legs' plane normals N
    pointed anywhere (fixed by the pull toward the pelvis axis: alone, a fall at 1.96 s) and
    the feet, re-targeted where they slipped, spread apart (fixed by the planted ankles: alone,
    a fall at 1.39 s)."""
    clean = standing_recording(1.75, 3.5)
    noisy = apply_sensor_noise(clean.frames, SensorNoiseConfig(), np.random.default_rng(0))
    recording = dataclasses.replace(clean, frames=noisy)
    config = TeleopConfig(duration_s=3.0, operator_height_m=1.75)
    metrics = TeleopRun(config, tmp_path, recording=recording).run()
    assert not metrics["fell"]
    assert metrics["duration_s"] >= 2.99


def test_the_shared_kinect_squat_does_not_fall_over_its_length(dev_kinect_files, tmp_path) -> None:
    """The deep squat fell at 1.75 s standing back up (a foot rolled onto its edge) until
    the planted feet and the pulled leg-plane normals."""
    for path in dev_kinect_files:
        metrics = TeleopRun(TeleopConfig(source=str(path), duration_s=None), tmp_path).run()
        assert not metrics["fell"], path.name
        assert metrics["duration_s"] > 2.0


def test_the_noisy_standing_operator_stays_up_past_its_old_fall(tmp_path) -> None:
    """`clip:stand` (seed 0, 1.75 m, an 11 s recording) fell at 3.15 s before round 5: eq
    13's difference term chattered at 300 Hz on the hip and chest twists (mean |hip twist
    torque| 230 N m for a 26 N m P term) and the feet slid and spun. Fixed by the lower
    damping cap (alone: 8 of 9 20 s stands), planted toes and no derivative kick (together:
    9 of 9)."""
    recording = read_standing_operator(operator_height_m=1.75, duration_s=11.0, seed=0)
    config = TeleopConfig(source="clip:stand", duration_s=5.0, operator_height_m=1.75)
    metrics = TeleopRun(config, tmp_path, recording=recording).run()
    assert not metrics["fell"], metrics["fall_time_s"]
    assert metrics["duration_s"] >= 4.99


def test_the_walking_character_steps_when_the_operator_does(tmp_path, papers_clip_config) -> None:
    """Issue 5, session 3: with session 2's weight shift (the COM within 0.03 m of the ankle,
    a 0.8 s timeout) the walk character stood in double stance while the operator walked (1
    step of 7 in 4.3 s). Over the walk clip's first 1.5 s (before its fall) the character
    takes every step of the operator's but at most one, and session 2's settings do not (the
    paper's method, whose FSM these are)."""
    from styleteleop.motion.stance import StanceConfig

    config = papers_clip_config("clip:walk", 1.5)
    metrics = TeleopRun(config, tmp_path / "walk").run()
    assert not metrics["fell"]
    assert metrics["operator_steps"] >= 2
    assert metrics["character_steps"] >= metrics["operator_steps"] - 1
    session_2 = dataclasses.replace(
        config,
        motion=dataclasses.replace(
            config.motion,
            lift_off_criterion="com_near_ankle",
            single_stance_pelvis="operator",
            weight_shift_ramp_s=0.5,
            stance=StanceConfig(max_weight_shift_s=0.8, max_reference_hold_s=0.5),
        ),
    )
    old = TeleopRun(session_2, tmp_path / "session_2").run()
    assert old["character_steps"] < old["operator_steps"] - 1


def _torque_buzz_rms_nm(tmp_path, monkeypatch, papers_clip_config) -> float:
    """clip:punch (1.75 m) for 0.7 s through the loop: the rms [N m] over 0.45-0.7 s of the
    torques' alternating part from one physics step to the next, (t[n+1] - 2 t[n] + t[n-1])/4
    (a +-A buzz at 300 Hz gives A)."""

    log: list[tuple[int, float, np.ndarray]] = []

    def recording_command(self, torques):
        flat = np.concatenate([np.atleast_1d(np.asarray(v, dtype=float)) for v in torques.values()])
        log.append((id(self.world), self.world.time_s, flat))
        return _COMMAND_TORQUES(self, torques)  # the unpatched method: calls never nest

    monkeypatch.setattr(Character, "command_torques", recording_command)
    config = papers_clip_config("clip:punch", 0.7)  # section 6's PID, whose damping cap this is
    TeleopRun(config, tmp_path).run()
    loop_world = log[-1][0]  # the run's own world, not its standing-torque recording's
    torques = np.array(
        [flat for world, time_s, flat in log if world == loop_world and 0.45 <= time_s <= 0.7]
    )
    alternating = (torques[2:] - 2.0 * torques[1:-1] + torques[:-2]) / 4.0
    return float(np.sqrt((alternating**2).mean()))


def test_the_pid_does_not_buzz_at_300_hz(tmp_path, monkeypatch, papers_clip_config) -> None:
    """Session 9: with Kd capped on the child subtree's inertia the pelvis yaw mode went
    unstable on clip:punch from 0.505 s (measured: 80 N m rms over 0.45-0.7 s); capped on
    the free body's inertia, 2 N m."""
    from styleteleop.control import controller
    from styleteleop.control.damping import character_generalized_mass_matrix

    assert _torque_buzz_rms_nm(tmp_path / "free_body", monkeypatch, papers_clip_config) < 10.0
    monkeypatch.setattr(
        controller,
        "character_free_body_dof_inertias_kg_m2",
        lambda state, model: character_generalized_mass_matrix(state, model).diagonal()[6:],
    )
    assert _torque_buzz_rms_nm(tmp_path / "subtree", monkeypatch, papers_clip_config) > 40.0
