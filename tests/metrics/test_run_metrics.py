"""The run metrics and the shared fall rule against hand-built cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.metrics.run_metrics import (
    METRIC_KEYS,
    MPJPE_LINKS,
    compute_run_metrics,
    heading_of_root_rad,
)
from styleteleop.sim.character import Character
from styleteleop.sim.fall import detect_fall
from styleteleop.sim.world import World
from styleteleop.teleop import contact_state


def test_heading_of_the_character_root() -> None:
    up = Rotation.from_euler("x", 90, degrees=True)  # the standing root link: URDF Y-up turned up
    headings = np.radians([0.0, 30.0, -120.0])
    roots = [(Rotation.from_euler("z", h) * up).as_quat() for h in headings]
    np.testing.assert_allclose(heading_of_root_rad(np.array(roots)), headings, atol=1e-12)


def test_fall_rule_and_contact_state_on_the_real_character() -> None:
    with World() as world:
        character = Character(world)
        for _ in range(60):  # let it settle onto its feet, no torques: still standing at 0.1 s
            world.step()
        state = character.read_state()
        assert contact_state(state) == "DS"
        assert not detect_fall(state)
        assert detect_fall(state, min_root_height_m=2.0)  # the root-height arm of the rule
        for _ in range(1200):  # unpowered, it collapses: a non-foot link touches the ground
            world.step()
        fallen = character.read_state()
        assert detect_fall(fallen)
        assert fallen.links_touching_ground - {"right_ankle", "left_ankle"}


def _tick(time_s: float, operator: str, contact: str, velocity: float) -> dict:
    links = np.zeros((15, 3))
    links[:, 0] = np.arange(15) * 0.01
    return {
        "time_s": time_s,
        "operator_stance": operator,
        "contact": contact,
        "com_velocity_m_per_s": [velocity, 0.0, 0.0],
        "target_com_velocity_m_per_s": [velocity, 0.0, 0.0],
        "link_positions_m": links.tolist(),
        "root_orientation_xyzw": Rotation.from_euler("x", 90, degrees=True).as_quat().tolist(),
        "target_root_orientation_xyzw": Rotation.from_euler("x", 90, degrees=True)
        .as_quat()
        .tolist(),
        "target_root_position_m": [0.0, 0.0, 0.9],
    }


def test_compute_run_metrics_by_hand(character_model) -> None:
    dt = 1.0 / 133.0
    operator = ["DS"] * 40 + ["RS"] * 40 + ["DS"] * 40
    contact = ["DS"] * 50 + ["RS"] * 40 + ["DS"] * 30  # follows 10 ticks late both times
    velocity = np.sin(np.arange(120) * 0.1)
    ticks = [_tick(k * dt, operator[k], contact[k], velocity[k]) for k in range(120)]
    reference = np.array([tick["link_positions_m"] for tick in ticks])
    reference[:, :, 2] += 0.02  # every reference link 20 mm higher
    metrics = compute_run_metrics(
        ticks,
        fall_times_s=(),
        simulated_s=120 * dt,
        loop_wall_s=120 * dt / 2.0,
        physics_realtime_factor=8.0,
        control_period_s=dt,
        reference_link_positions_m=reference,
        link_names=character_model.link_names,
    )
    for key in METRIC_KEYS:
        assert key in metrics
    assert metrics["fell"] is False
    assert metrics["fall_time_s"] is None
    assert metrics["fall_count"] == 0 and metrics["fall_times_s"] == []
    assert metrics["sync_delay_max_s"] == pytest.approx(10 * dt)
    assert metrics["unmatched_transitions"] == 0
    assert metrics["com_lag_s"] == pytest.approx(0.0)
    assert metrics["mpjpe_global_mm"] == pytest.approx(20.0)
    assert metrics["mpjpe_local_mm"] == pytest.approx(0.0, abs=1e-9)  # root-aligned: same shape
    assert metrics["realtime_factor"] == pytest.approx(2.0)
    assert metrics["realtime_ratio"] == pytest.approx(0.25)
    assert len(MPJPE_LINKS) == 13


def _walking_character_ticks(names: tuple[str, ...], count: int = 80) -> list[dict]:
    """Ticks of a character whose legs swing, feet twist, COM sways and heading turns (only
    the links the style features read are placed)."""
    index = {name: names.index(name) for name in names}
    up = Rotation.from_euler("x", 90, degrees=True)  # a foot link standing: URDF Y-up turned up
    ticks = []
    for k in range(count):
        heading = 0.3 * np.sin(0.1 * k)
        turn = Rotation.from_euler("z", heading)
        links = np.zeros((len(names), 3))
        feet = {}
        for side, y, phase in (("left", 0.085, 0.0), ("right", -0.085, 1.0)):
            bend = 0.3 + 0.25 * np.sin(0.2 * k + phase)
            splay = 0.1 * np.cos(0.15 * k + phase)
            hip = np.array([0.01 * k, y, 0.9])
            knee = hip + [0.4 * np.sin(bend), 0.4 * splay, -0.4 * np.cos(bend)]
            ankle = knee + [0.0, 0.0, -0.4 + 0.05 * np.sin(0.2 * k + phase)]
            centre = np.array([0.01 * k, 0.0, 0.0])
            links[index[f"{side}_hip"]] = centre + turn.apply(hip - centre)
            links[index[f"{side}_knee"]] = centre + turn.apply(knee - centre)
            links[index[f"{side}_ankle"]] = centre + turn.apply(ankle - centre)
            twist = Rotation.from_euler("z", heading + 0.2 * np.sin(0.12 * k + phase))
            feet[side] = (twist * up).as_quat().tolist()
        ticks.append(
            {
                "time_s": k / 133.0,
                "link_positions_m": links.tolist(),
                "foot_orientations_xyzw": feet,
                "com_position_m": [0.01 * k, 0.04 * np.sin(0.2 * k), 0.85 + 0.01 * np.cos(0.3 * k)],
            }
        )
    return ticks


def _operator_as(
    ticks: list[dict], names: tuple[str, ...], scale: float, com_shift_m: np.ndarray
) -> None:
    """Give each tick the operator features of the character's own pose at operator size
    (lengths / ``scale``, the COM shifted by ``com_shift_m``): what a perfect follower sees."""
    from styleteleop.metrics.style_fidelity import character_style_series

    series = character_style_series([{**tick, "features": {}} for tick in ticks], names)
    for k, tick in enumerate(ticks):
        com = np.asarray(tick["com_position_m"]) / scale + com_shift_m
        tick["features"] = {
            "heading_rad": series["H"][k],
            "ankle_twist_left_rad": series["T_l"][k],
            "ankle_twist_right_rad": series["T_r"][k],
            "leg_plane_normal_left": [series["N_l_x"][k], series["N_l_y"][k], 0.0],
            "leg_plane_normal_right": [series["N_r_x"][k], series["N_r_y"][k], 0.0],
            "com_to_left_ankle_m": [series[f"P_cl_{a}"][k] / scale for a in "xyz"],
            "com_to_right_ankle_m": [series[f"P_cr_{a}"][k] / scale for a in "xyz"],
        }
        tick["operator_com_position_m"] = com.tolist()


def test_style_fidelity_is_one_when_the_character_moves_as_the_operator(character_model) -> None:
    """Every feature of section 5.2 and the ankles: a character that is the operator scaled by
    H_C / H_H (and shifted) has correlation 1 and amplitude ratio 1 on each."""
    from styleteleop.metrics.style_fidelity import FEATURE_NAMES, style_fidelity

    names = character_model.link_names
    scale = 0.9
    ticks = _walking_character_ticks(names)
    _operator_as(ticks, names, scale, com_shift_m=np.array([3.0, -1.0, 0.2]))
    fidelity = style_fidelity(ticks, names, scale)
    assert set(fidelity) == set(FEATURE_NAMES)
    assert len(FEATURE_NAMES) == 17
    for feature, values in fidelity.items():
        assert values["correlation"] == pytest.approx(1.0), feature
        assert values["amplitude_ratio"] == pytest.approx(1.0), feature
        assert values["delayed_correlation"] == pytest.approx(1.0), feature
        assert values["delay_s"] == 0.0, feature
    # Scaled by the wrong factor, the lengths' amplitudes are off by exactly its ratio.
    wrong = style_fidelity(ticks, names, 2 * scale)
    assert wrong["P_cl_x"]["amplitude_ratio"] == pytest.approx(0.5)
    assert wrong["ankle_speed_r"]["amplitude_ratio"] == pytest.approx(0.5)
    assert wrong["N_r_y"]["amplitude_ratio"] == pytest.approx(1.0)  # unitless: not scaled


def test_style_fidelity_finds_the_characters_delay(character_model) -> None:
    """The character moving as the operator did 10 ticks (0.075 s) before (holding its first
    pose until then): the delayed correlation is 1 at that delay on every feature (the ankle
    speeds within 0.01: their central differences see the held start end), while at zero lag
    some fall below 0.8."""
    from styleteleop.metrics.style_fidelity import style_fidelity

    names = character_model.link_names
    ticks = _walking_character_ticks(names)
    _operator_as(ticks, names, 1.0, com_shift_m=np.zeros(3))
    character_keys = ("link_positions_m", "foot_orientations_xyzw", "com_position_m")
    late = [
        {**tick, **{key: ticks[max(k - 10, 0)][key] for key in character_keys}}
        for k, tick in enumerate(ticks)
    ]
    fidelity = style_fidelity(late, names, 1.0)
    for feature, values in fidelity.items():
        assert values["delayed_correlation"] == pytest.approx(1.0, abs=0.01), feature
        assert values["delay_s"] == pytest.approx(10 / 133.0), feature
    assert min(values["correlation"] for values in fidelity.values()) < 0.8


def test_style_fidelity_of_a_character_that_holds_still(character_model) -> None:
    """The operator sways while the character keeps its first pose: no amplitude."""
    from styleteleop.metrics.style_fidelity import style_fidelity

    names = character_model.link_names
    ticks = _walking_character_ticks(names)
    _operator_as(ticks, names, 1.0, com_shift_m=np.zeros(3))
    still = [
        {**tick, **{key: ticks[0][key] for key in ("link_positions_m", "foot_orientations_xyzw")}}
        for tick in ticks
    ]
    fidelity = style_fidelity(still, names, 1.0)
    for feature in ("N_l_x", "T_r", "H", "ankle_height_l", "ankle_speed_r"):
        assert fidelity[feature]["amplitude_ratio"] == pytest.approx(0.0, abs=1e-9), feature


def test_com_lag_uses_the_operator_velocity_not_the_target(character_model) -> None:
    """DESIGN.md: the lag of the character's COM velocity behind the operator's (scaled); the
    controller's target (blended, clamped) must not stand in for it when both are recorded."""
    dt = 1.0 / 133.0
    velocity = np.sin(np.arange(200) * 0.08)
    lead = 12  # the operator moves 12 ticks before the character
    ticks = []
    for k in range(200):
        tick = _tick(k * dt, "DS", "DS", velocity[k])
        tick["operator_com_velocity_m_per_s"] = [velocity[min(k + lead, 199)], 0.0, 0.0]
        ticks.append(tick)
    metrics = compute_run_metrics(
        ticks,
        fall_times_s=(),
        simulated_s=200 * dt,
        loop_wall_s=1.0,
        physics_realtime_factor=8.0,
        control_period_s=dt,
    )
    assert metrics["com_lag_s"] == pytest.approx(lead * dt)


def test_character_features_of_the_real_standing_character() -> None:
    """On the URDF's rest pose (straight vertical legs, feet forward, facing +x), turned by a
    yaw of 40 deg about the world origin, the left foot turned 25 deg further (toes left):
    N = the turned left axis on both legs, T_l = +25 deg, T_r = 0, H = 40 deg, P = ankle - COM,
    the same yaw the root's orientation gives."""
    from styleteleop.metrics.style_fidelity import character_style_series

    with World() as world:
        character = Character(world)
        state = character.read_state()
    model = character.model
    turn = Rotation.from_euler("z", 40, degrees=True)
    feet = {
        side: turn
        * Rotation.from_quat(
            state.link_orientations_in_world_xyzw[model.link_index(f"{side}_ankle")]
        )
        for side in ("left", "right")
    }
    feet["left"] = Rotation.from_euler("z", 25, degrees=True) * feet["left"]
    tick = {
        "time_s": 0.0,
        "features": {},
        "link_positions_m": turn.apply(np.array(state.link_frame_positions_in_world_m)),
        "com_position_m": turn.apply(np.array(state.com_position_in_world_m)),
        "foot_orientations_xyzw": {side: rotation.as_quat() for side, rotation in feet.items()},
    }
    series = {
        name: values[0] for name, values in character_style_series([tick], model.link_names).items()
    }
    left_axis = turn.apply([0.0, 1.0, 0.0])
    for letter in "lr":
        assert [series[f"N_{letter}_x"], series[f"N_{letter}_y"]] == pytest.approx(left_axis[:2])
    assert series["T_l"] == pytest.approx(np.radians(25.0))
    assert series["T_r"] == pytest.approx(0.0, abs=1e-9)
    assert series["H"] == pytest.approx(np.radians(40.0))
    root = (turn * Rotation.from_quat(np.array(state.root_orientation_in_world_xyzw))).as_quat()
    assert heading_of_root_rad(np.array([root]))[0] == pytest.approx(series["H"])
    ankle = turn.apply(
        np.array(state.link_frame_positions_in_world_m[model.link_index("right_ankle")])
    )
    com = turn.apply(np.array(state.com_position_in_world_m))
    assert [series[f"P_cr_{axis}"] for axis in "xyz"] == pytest.approx(ankle - com)
    assert series["ankle_height_r"] == pytest.approx(ankle[2])


def test_fall_counts_of_a_run_that_reset_after_each_fall() -> None:
    """`fell` is any fall, `fall_time_s` the first, and every one is counted and listed."""
    dt = 1.0 / 133.0
    ticks = [{"time_s": k * dt, "contact": "DS"} for k in range(10)]
    metrics = compute_run_metrics(
        ticks,
        fall_times_s=[1.25, 3.5],
        simulated_s=5.0,
        loop_wall_s=1.0,
        physics_realtime_factor=8.0,
        control_period_s=dt,
    )
    assert metrics["fell"] is True
    assert metrics["fall_time_s"] == 1.25
    assert metrics["fall_count"] == 2
    assert metrics["fall_times_s"] == [1.25, 3.5]
