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


def test_style_fidelity_is_one_when_the_character_moves_as_the_operator(character_model) -> None:
    from styleteleop.metrics.style_fidelity import character_leg_plane_normals, style_fidelity

    names = character_model.link_names
    index = {name: names.index(name) for name in names}
    ticks, headings = [], []
    for k in range(60):
        links = np.zeros((len(names), 3))
        for side, y in (("left", 0.085), ("right", -0.085)):
            bend = 0.3 + 0.25 * np.sin(0.2 * k + (0.0 if side == "left" else 1.0))
            splay = 0.1 * np.cos(0.15 * k)
            links[index[f"{side}_hip"]] = [0.0, y, 0.9]
            links[index[f"{side}_knee"]] = [
                0.4 * np.sin(bend),
                y + 0.4 * splay,
                0.9 - 0.4 * np.cos(bend),
            ]
            links[index[f"{side}_ankle"]] = links[index[f"{side}_knee"]] + [0.0, 0.0, -0.4]
        heading = 0.3 * np.sin(0.1 * k)
        headings.append(heading)
        ticks.append({"link_positions_m": links.tolist()})
    normals = character_leg_plane_normals(np.array([t["link_positions_m"] for t in ticks]), names)
    for k, tick in enumerate(ticks):
        tick["features"] = {
            "heading_rad": headings[k],
            "leg_plane_normal_left": normals["left"][k].tolist(),
            "leg_plane_normal_right": normals["right"][k].tolist(),
        }
    fidelity = style_fidelity(ticks, names, np.array(headings))
    assert set(fidelity) == {"N_l_x", "N_l_y", "N_r_x", "N_r_y", "H"}
    for feature in ("N_l_x", "N_r_x", "H"):
        assert fidelity[feature]["correlation"] == pytest.approx(1.0)
        assert fidelity[feature]["amplitude_ratio"] == pytest.approx(1.0)
    # A character that holds still while the operator sways: its heading has no amplitude.
    still = style_fidelity(ticks, names, np.zeros(len(ticks)))
    assert still["H"]["amplitude_ratio"] == pytest.approx(0.0)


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
