"""The missing-input policy: when the watch says lost, the blend, and the standing fallback."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.control.targets import ControlTargets, HumanLipm
from styleteleop.motion.geometry import Side
from styleteleop.motion.input_watch import (
    InputWatch,
    InputWatchConfig,
    StandingReference,
    blend_targets,
    fallback_lower_body_pose,
    feet_middle_xy,
    ramp_progress,
    standing_fallback_targets,
)
from styleteleop.motion.interpolation import smoothstep
from styleteleop.motion.stage import LEG_JOINT_NAMES, character_lower_body_geometry
from styleteleop.motion.stance import StanceState
from styleteleop.sim.character import Character, root_heading_rad
from styleteleop.sim.world import World, WorldConfig

UPPER_BODY = ("chest", "neck", "right_shoulder", "right_elbow", "left_shoulder", "left_elbow")


@pytest.mark.parametrize(
    "field, value",
    [
        ("lost_after_s", 0.0),
        ("lost_after_s", math.inf),
        ("lost_after_s", math.nan),
        ("blend_to_fallback_s", -0.1),
        ("blend_to_operator_s", math.nan),
    ],
)
def test_config_refuses_bad_values(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        InputWatchConfig(**{field: value})


def test_the_watch_by_hand() -> None:
    """Ticks 0.01 s apart; a frame every 0.05 s until 1.0 s, none until 2.0 s, then again.
    Lost at the first tick the newest frame is over 0.305 s old (1.31 s); the weight is the
    smoothstep of a ramp at 1 / 0.5 s up and 1 / 1.0 s down."""
    watch = InputWatch(InputWatchConfig(0.305, 0.5, 1.0))  # off the 0.30 tick: no rounding tie
    statuses = {}
    for k in range(400):
        t = round(k * 0.01, 10)
        newest = math.floor(t / 0.05 + 1e-9) * 0.05 if not 1.0 < t < 2.0 else 1.0
        statuses[k] = watch.update(t, t - newest)
    events = {k: s.event for k, s in statuses.items() if s.event is not None}
    assert list(events) == [131, 200]
    assert events[131]["kind"] == "input_lost"
    assert events[131]["frame_age_s"] == pytest.approx(0.31)
    assert events[200] == {
        "time_s": 2.0,
        "kind": "input_resumed",
        "without_frames_s": pytest.approx(1.0),
    }
    assert all(statuses[k].fallback_weight == 0.0 for k in range(131))
    assert all(statuses[k].lost for k in range(131, 200))
    # The lost tick moves the ramp by one tick: half way 25 ticks on, 1 after 50.
    assert statuses[130 + 25].fallback_weight == pytest.approx(0.5)
    assert statuses[130 + 50].fallback_weight == pytest.approx(1.0)
    # Back over 1 s, the resume tick moving it too: half way 50 ticks on, 0 after 100.
    assert statuses[249].fallback_weight == pytest.approx(0.5)
    assert statuses[299].fallback_weight == pytest.approx(0.0, abs=1e-12)
    weights = np.array([statuses[k].fallback_weight for k in range(400)])
    assert np.abs(np.diff(weights)).max() <= 1.5 * 0.01 / 0.5 + 1e-12  # smoothstep's slope


def test_a_ramp_reversed_midway_stays_continuous() -> None:
    progress = 0.0
    for _ in range(3):
        progress = ramp_progress(progress, 0.1, 0.5, towards_one=True)
    assert progress == pytest.approx(0.6)
    progress = ramp_progress(progress, 0.1, 1.0, towards_one=False)
    assert progress == pytest.approx(0.5)
    assert smoothstep(progress) == pytest.approx(0.5)
    assert ramp_progress(0.3, 0.1, 0.0, towards_one=True) == 1.0  # a 0 s ramp jumps
    assert ramp_progress(0.3, 0.1, 0.0, towards_one=False) == 0.0


def _targets(angle_rad: float, com: list[float], stance: StanceState, human) -> ControlTargets:
    q = Rotation.from_rotvec([0.0, 0.0, angle_rad]).as_quat()
    return ControlTargets(
        joint_positions={"chest": q, "right_knee": np.array([angle_rad])},
        root_orientation_in_world_xyzw=q,
        com_position_in_world_m=np.array(com),
        com_velocity_in_world_m_per_s=np.array([1.0, 0.0, 0.0]) * angle_rad,
        stance=stance,
        human=human,
    )


def test_blend_targets_by_hand() -> None:
    lipm = HumanLipm(np.array([0.05, 0.0]), 0.9)
    operator = _targets(0.0, [0.0, 0.0, 0.9], StanceState.LEFT_STANCE, lipm)
    fallback = _targets(0.8, [0.2, 0.0, 0.8], StanceState.DOUBLE_STANCE, None)
    assert blend_targets(operator, fallback, 0.0).stance is StanceState.LEFT_STANCE
    for weight, stance, human in (
        (0.25, StanceState.LEFT_STANCE, lipm),
        (0.5, StanceState.DOUBLE_STANCE, None),
        (1.0, StanceState.DOUBLE_STANCE, None),
    ):
        blended = blend_targets(operator, fallback, weight)
        angle = Rotation.from_quat(blended.joint_positions["chest"]).magnitude()
        assert angle == pytest.approx(0.8 * weight)  # slerp: the angle moves linearly
        root = Rotation.from_quat(blended.root_orientation_in_world_xyzw).magnitude()
        assert root == pytest.approx(0.8 * weight)
        assert blended.joint_positions["right_knee"][0] == pytest.approx(0.8 * weight)
        np.testing.assert_allclose(
            blended.com_position_in_world_m, [0.2 * weight, 0, 0.9 - 0.1 * weight]
        )
        np.testing.assert_allclose(blended.com_velocity_in_world_m_per_s, [0.8 * weight, 0, 0])
        assert blended.stance is stance and blended.human is human
    with pytest.raises(ValueError, match="fallback_weight"):
        blend_targets(operator, fallback, 1.5)


def posed_links(root_position_m, root_orientation_xyzw, joints):
    """(link frame positions [m], orientations xyzw) of the URDF posed kinematically, its root
    link's COM at ``root_position_m`` (`CharacterState.root_position_in_world_m`'s point)."""
    with World(WorldConfig(gravity_m_per_s2=0.0)) as world:
        body = Character(world, (0.0, 0.0, 1.0), fixed_base=True)
        p = world.bullet
        p.resetBasePositionAndOrientation(body.body_id, [0, 0, 0], list(root_orientation_xyzw))
        body.set_pose(joints)
        state = body.read_state()
        shift = np.asarray(root_position_m) - state.root_position_in_world_m
        return state.link_frame_positions_in_world_m + shift, state.link_orientations_in_world_xyzw


@pytest.fixture(scope="module")
def standing():
    with World() as world:
        character = Character(world)
        rest = character.read_state()
        model = character.model
        reference = StandingReference.from_rest(
            rest, model, character_lower_body_geometry(rest, model)
        )
        # The same character turned 30 deg with its legs spread and one foot forward.
        turned = Rotation.from_euler("z", 30, degrees=True)
        p = world.bullet
        base, orientation = p.getBasePositionAndOrientation(character.body_id)
        p.resetBasePositionAndOrientation(
            character.body_id,
            [0.4, -0.3, base[2]],
            (turned * Rotation.from_quat(orientation)).as_quat().tolist(),
        )
        # Hip rotations about the URDF joint frame's axes: x forward-ish roll, z flexion.
        character.set_pose(
            {
                "right_hip": Rotation.from_euler("xz", [-0.12, 0.15]).as_quat(),
                "left_hip": Rotation.from_euler("xz", [0.08, -0.1]).as_quat(),
            }
        )
        moved = character.read_state()
    return model, rest, reference, moved


def test_the_fallback_of_the_rest_pose_is_the_rest_pose(standing) -> None:
    model, rest, reference, _ = standing
    targets = standing_fallback_targets(rest, model, reference)
    assert targets.stance is StanceState.DOUBLE_STANCE and targets.human is None
    for name in UPPER_BODY:
        np.testing.assert_allclose(targets.joint_positions[name], rest.joint_positions[name])
    np.testing.assert_allclose(
        targets.root_orientation_in_world_xyzw, rest.root_orientation_in_world_xyzw, atol=1e-7
    )
    np.testing.assert_allclose(targets.com_position_in_world_m[:2], feet_middle_xy(rest, model))
    # Standing height less the 4 mm that bend the knees 0.2 rad (MAX_LEG_REACH_FRACTION).
    assert rest.com_position_in_world_m[2] - targets.com_position_in_world_m[2] == pytest.approx(
        0.004, abs=0.002
    )
    for side in ("left", "right"):
        assert targets.joint_positions[f"{side}_knee"][0] == pytest.approx(-0.2, abs=0.02)
    np.testing.assert_allclose(targets.com_velocity_in_world_m_per_s, 0.0)


def test_the_fallback_legs_put_the_urdf_feet_flat_where_they_are(standing) -> None:
    """The fallback's joints posed on the real URDF (forward kinematics): each ankle lands on
    the ground where the moved character's is, its foot flat with the toes it had, and the
    root keeps the moved character's heading."""
    model, _, reference, moved = standing
    targets = standing_fallback_targets(moved, model, reference)
    lower = fallback_lower_body_pose(moved, model, reference)
    assert lower.left.reached and lower.right.reached
    positions, orientations = posed_links(
        lower.pelvis_position_in_world_m,
        targets.root_orientation_in_world_xyzw,
        targets.joint_positions,
    )
    for side in Side:
        ankle = model.link_index(LEG_JOINT_NAMES[side][2])
        expected = moved.link_frame_positions_in_world_m[ankle]
        np.testing.assert_allclose(positions[ankle, :2], expected[:2], atol=1e-6)
        assert positions[ankle, 2] == pytest.approx(reference.geometry.leg(side).ankle_height_m)
        # Flat: the foot frame's +y (URDF up) is the world's up; toes as they were.
        foot = Rotation.from_quat(orientations[ankle])
        np.testing.assert_allclose(foot.apply([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0], atol=1e-6)
        toes = Rotation.from_quat(moved.link_orientations_in_world_xyzw[ankle]).apply([1, 0, 0])
        posed_toes = foot.apply([1.0, 0.0, 0.0])
        assert math.atan2(posed_toes[1], posed_toes[0]) == pytest.approx(
            math.atan2(toes[1], toes[0]), abs=1e-6
        )
    assert root_heading_rad(targets.root_orientation_in_world_xyzw) == pytest.approx(
        root_heading_rad(moved.root_orientation_in_world_xyzw)
    )
    assert root_heading_rad(moved.root_orientation_in_world_xyzw) == pytest.approx(
        math.radians(30), abs=0.02
    )
    np.testing.assert_allclose(targets.com_position_in_world_m[:2], feet_middle_xy(moved, model))
