"""The anomaly detectors on hand-built tick sequences: one case each that must fire (with its
hand-computed peak) and one that must not."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.control.force_distribution import SoleGeometry
from styleteleop.metrics.anomalies import (
    ANOMALY_KINDS,
    Anomaly,
    AnomalyConfig,
    active_intervals,
    anomaly_summary,
    detect_anomalies,
    distance_outside_convex_hull_m,
    foot_yaw_rate_rad_per_s,
    slide_from_plant_m,
    sole_corners_in_world_m,
    sole_tilt_rad,
    torque_over_limit,
)
from styleteleop.sim.character import JointSpec

DT_S = 0.0075
LINKS = ("left_ankle", "right_ankle")
# A 0.177 x 0.09 m sole 0.05 m below the ankle, its centre 0.045 m ahead (the humanoid's).
SOLE = SoleGeometry((0.045, -0.05, 0.0), half_length_m=0.0885, half_width_m=0.045)
LEVEL_FOOT = Rotation.from_euler("x", 90, degrees=True)  # URDF Y up -> world Z up
ANKLE_Y_M = {"left": 0.085, "right": -0.085}


def _t(k: int) -> float:
    """Tick k's time [s]: the first at one period (the loop's tick at t = 0 has no contacts)."""
    return (k + 1) * DT_S


def _ticks(count: int, **overrides) -> list[dict]:
    """A character standing still, level feet 0.05 m above the ground at y = +-0.085 m, COM
    between them, tracking its targets exactly; ``overrides[key](k, tick)`` edits tick k."""
    ticks = []
    for k in range(count):
        root = LEVEL_FOOT.as_quat().tolist()
        tick = {
            "time_s": _t(k),
            "contact": "DS",
            "stance": "DS",
            "link_positions_m": [[0.0, ANKLE_Y_M[side], 0.05] for side in ("left", "right")],
            "foot_orientations_xyzw": {"left": list(root), "right": list(root)},
            "com_position_m": [0.03, 0.0, 0.85],
            "root_position_m": [0.0, 0.0, 0.9],
            "root_orientation_xyzw": list(root),
            "target_root_position_m": [0.0, 0.0, 0.9],
            "target_root_orientation_xyzw": list(root),
        }
        for change in overrides.values():
            change(k, tick)
        ticks.append(tick)
    return ticks


def _detect(ticks, events=()) -> list[Anomaly]:
    return detect_anomalies(ticks, events, link_names=LINKS, sole=SOLE)


def _kinds(anomalies: list[Anomaly]) -> set[str]:
    return {a.kind for a in anomalies}


def test_standing_still_has_no_anomaly() -> None:
    assert _detect(_ticks(50)) == []


def _slide_left(distance_m: float, stance: str = "DS"):
    def change(k, tick):
        tick["stance"] = stance
        tick["link_positions_m"][0][0] = distance_m * k / 39

    return change


def test_foot_slide_from_its_plant_point() -> None:
    anomalies = _detect(_ticks(40, slide=_slide_left(0.03)))
    assert [(a.kind, a.where) for a in anomalies] == [("foot_slide", "left")]
    slide = anomalies[0]
    assert slide.peak == pytest.approx(0.03)
    # Active from the first tick beyond 2 cm: k / 39 * 0.03 > 0.02, k >= 27.
    assert slide.start_s == pytest.approx(_t(27))
    assert slide.end_s == pytest.approx(_t(40))  # one tick period after the last tick
    assert _detect(_ticks(40, slide=_slide_left(0.015))) == []
    # The same 3 cm while the stance machine has the left foot in swing is not a slide.
    assert "foot_slide" not in _kinds(_detect(_ticks(40, slide=_slide_left(0.03, stance="RS"))))

    def airborne(k, tick):
        tick["contact"] = "RS"  # the stance machine says DS, the left foot is in the air

    in_the_air = _kinds(_detect(_ticks(40, slide=_slide_left(0.03), lift=airborne)))
    assert "foot_slide" not in in_the_air and "stance_foot_off_ground" in in_the_air


def test_slide_is_measured_from_where_each_stance_began() -> None:
    stance = [True, True, False, True, True]
    xy = np.array([[0, 0], [0.03, 0], [0.1, 0], [0.2, 0], [0.2, 0.04]], dtype=float)
    slide = slide_from_plant_m(stance, xy)
    np.testing.assert_allclose(slide, [0.0, 0.03, np.nan, 0.0, 0.04])


def _tilt(side: int, axis: str, degrees: float, contact: str = "DS"):
    """Tilt a foot about the world axis (its forward x or its sideways y)."""

    def change(k, tick):
        tick["contact"] = tick["stance"] = contact
        tilted = Rotation.from_euler(axis, degrees, degrees=True) * LEVEL_FOOT
        tick["foot_orientations_xyzw"][("left", "right")[side]] = tilted.as_quat().tolist()

    return change


def test_sole_tilt_roll_and_pitch_by_hand() -> None:
    quats = [
        (Rotation.from_euler("x", 15, degrees=True) * LEVEL_FOOT).as_quat(),  # left edge up
        (Rotation.from_euler("y", -15, degrees=True) * LEVEL_FOOT).as_quat(),  # toe up
    ]
    roll, pitch = sole_tilt_rad(np.array(quats))
    np.testing.assert_allclose(np.degrees(roll), [15.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(np.degrees(pitch), [0.0, 15.0], atol=1e-9)


def test_foot_roll_and_pitch_in_contact() -> None:
    rolled = _detect(_ticks(10, tilt=_tilt(1, "x", -15.0)))
    assert [(a.kind, a.where) for a in rolled] == [("foot_roll", "right")]
    assert rolled[0].peak == pytest.approx(math.radians(15.0))
    pitched = _detect(_ticks(10, tilt=_tilt(0, "y", 12.0)))  # toe down 12 deg
    assert [(a.kind, a.where) for a in pitched] == [("foot_pitch", "left")]
    assert pitched[0].peak == pytest.approx(math.radians(12.0))
    assert _detect(_ticks(10, tilt=_tilt(1, "x", 8.0))) == []
    # 15 deg on a foot in the air (the left one only on the ground) is a swing, not a tip.
    swinging = _kinds(_detect(_ticks(10, tilt=_tilt(1, "x", 15.0, contact="LS"))))
    assert not swinging & {"foot_roll", "foot_pitch"}


def test_stance_foot_off_the_ground() -> None:
    def lifted(k, tick):
        tick["stance"], tick["contact"] = "LS", "RS"
        tick["link_positions_m"][0][2] = 0.08  # the sole 3 cm up

    anomalies = _detect(_ticks(10, lift=lifted))
    off = [a for a in anomalies if a.kind == "stance_foot_off_ground"]
    assert [(a.where, a.start_s) for a in off] == [("left", _t(0))]
    assert off[0].peak == pytest.approx(0.03)

    def swinging(k, tick):
        tick["stance"], tick["contact"] = "RS", "RS"

    assert "stance_foot_off_ground" not in _kinds(_detect(_ticks(10, lift=swinging)))


def test_flight() -> None:
    def jump(k, tick):
        if 3 <= k < 8:
            tick["contact"] = "FL"
            for link in tick["link_positions_m"]:
                link[2] = 0.05 + 0.01 * k

    anomalies = _detect(_ticks(12, jump=jump))
    flights = [a for a in anomalies if a.kind == "flight"]
    assert [(f.start_s, f.end_s) for f in flights] == [
        pytest.approx((_t(3), _t(8)))  # ends at the first tick back on the ground
    ]
    assert flights[0].peak == pytest.approx(0.07)  # the sole at k = 7
    assert "flight" not in _kinds(_detect(_ticks(12)))


def _spin(rate_rad_per_s: float, contact: str = "DS"):
    def change(k, tick):
        tick["contact"] = tick["stance"] = contact
        turned = Rotation.from_euler("z", rate_rad_per_s * k * DT_S) * LEVEL_FOOT
        tick["foot_orientations_xyzw"]["right"] = turned.as_quat().tolist()

    return change


def test_foot_spin() -> None:
    anomalies = _detect(_ticks(20, spin=_spin(-2.0)))
    spins = [a for a in anomalies if a.kind == "foot_spin"]
    assert [(a.where, a.start_s) for a in spins] == [("right", pytest.approx(_t(1)))]
    assert spins[0].peak == pytest.approx(2.0)
    assert _detect(_ticks(20, spin=_spin(0.5))) == []
    # The right foot in swing may turn.
    assert "foot_spin" not in _kinds(_detect(_ticks(20, spin=_spin(2.0, contact="LS"))))


def test_a_rolled_foot_pitching_is_not_spinning() -> None:
    """Toe down 10 deg per tick about the foot's own side axis, the foot rolled 15 deg: its
    side axis has a vertical component, its spin about the sole normal is zero."""
    rolled = Rotation.from_euler("x", 15, degrees=True) * LEVEL_FOOT
    pitching = [
        (rolled * Rotation.from_euler("z", -10 * k, degrees=True)).as_quat() for k in (0, 1)
    ]
    times = np.array([0.0, DT_S])
    np.testing.assert_allclose(foot_yaw_rate_rad_per_s(times, np.array(pitching)), 0, atol=1e-9)
    spinning = [(rolled * Rotation.from_euler("y", 2 * k, degrees=True)).as_quat() for k in (0, 1)]
    rate = foot_yaw_rate_rad_per_s(times, np.array(spinning))
    assert rate[1] == pytest.approx(math.radians(2) / DT_S)


def test_distance_outside_a_convex_hull_by_hand() -> None:
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], dtype=float)
    assert distance_outside_convex_hull_m([0.5, 0.5], square) == 0.0
    assert distance_outside_convex_hull_m([2.0, 0.5], square) == pytest.approx(1.0)
    assert distance_outside_convex_hull_m([2.0, 2.0], square) == pytest.approx(math.sqrt(2))


def test_com_outside_the_support_polygon() -> None:
    def lean(k, tick):
        tick["com_position_m"] = [0.03, 0.3, 0.85]

    anomalies = _detect(_ticks(5, lean=lean))
    assert [(a.kind, a.where) for a in anomalies] == [("com_outside_support", "com")]
    # The left sole's outer edge is at 0.085 + 0.045 m: 0.17 m beyond it.
    assert anomalies[0].peak == pytest.approx(0.3 - 0.13)

    def single_stance_over_left(k, tick):
        tick["contact"] = tick["stance"] = "LS"
        tick["com_position_m"] = [0.05, 0.09, 0.85]

    assert _detect(_ticks(5, lean=single_stance_over_left)) == []

    def single_stance_between_feet(k, tick):
        tick["contact"] = tick["stance"] = (
            "LS"  # the COM midway: 0.085 - 0.045 = 0.04 m off the left sole
        )

    outside = _detect(_ticks(5, lean=single_stance_between_feet))
    assert [a.kind for a in outside] == ["com_outside_support"]
    assert outside[0].peak == pytest.approx(0.04)


def test_torque_over_limit_by_hand() -> None:
    def spec(name, start, count, limit):
        return JointSpec(name, 0, -1, "spherical", (0, 0, 0), 0, 0, limit, start, count)

    model = type("Model", (), {})()
    model.actuated_joints = (spec("left_ankle", 0, 3, 90.0), spec("left_knee", 3, 1, 150.0))
    total = np.array([50.0, 80.0, 0.0, -140.0])
    assert torque_over_limit(total, model) == {"left_ankle": pytest.approx(math.hypot(50, 80) / 90)}
    assert torque_over_limit(np.array([50.0, 70.0, 0.0, -149.0]), model) == {}


def test_torque_saturation_from_the_tick_records() -> None:
    def saturate(k, tick):
        if k in (2, 3):
            tick["torque_over_limit"] = {"right_hip": 1.2 + 0.1 * k}

    anomalies = _detect(_ticks(8, sat=saturate))
    assert [(a.kind, a.where, a.start_s) for a in anomalies] == [
        ("torque_saturation", "right_hip", _t(2))
    ]
    assert anomalies[0].peak == pytest.approx(1.5)
    assert anomalies[0].end_s == pytest.approx(_t(4))


def test_sole_overload_when_the_ankle_torque_needs_more_sole_than_there_is() -> None:
    """400 N on each foot; the left ankle's toe-up torque grows 0.5 N m a tick from 15 N m: it
    needs more than the heel (400 N x 0.0435 m = 17.4 N m) from tick 5 (17.5 N m) on; the
    right one's roll of 9 N m needs half its sole and never fires. Peak 24.5 / 17.4."""

    def loads_and_torques(k, tick):
        tick["foot_normal_forces_n"] = {"left": 400.0, "right": 400.0}
        tick["ankle_torques_in_foot_nm"] = {
            "left": [0.0, 0.0, 15.0 + 0.5 * k],
            "right": [9.0, 0.0, 0.0],
        }

    found = [a for a in _detect(_ticks(20, loads=loads_and_torques)) if a.kind == "sole_overload"]
    assert [(a.where, a.start_s) for a in found] == [("left", pytest.approx(_t(5)))]
    assert found[0].peak == pytest.approx(24.5 / 17.4)
    assert found[0].peak_time_s == pytest.approx(_t(19))


def test_root_orientation_and_pelvis_height_errors() -> None:
    def turn(degrees):
        def change(k, tick):
            tick["root_orientation_xyzw"] = (
                (Rotation.from_euler("z", degrees, degrees=True) * LEVEL_FOOT).as_quat().tolist()
            )

        return change

    turned = _detect(_ticks(5, turn=turn(30.0)))
    assert [(a.kind, a.where) for a in turned] == [("root_orientation_error", "root")]
    assert turned[0].peak == pytest.approx(math.radians(30.0))
    assert _detect(_ticks(5, turn=turn(10.0))) == []

    def sag(drop_m):
        def change(k, tick):
            tick["root_position_m"] = [0.0, 0.0, 0.9 - drop_m]

        return change

    sagged = _detect(_ticks(5, sag=sag(0.1)))
    assert [a.kind for a in sagged] == ["pelvis_height_error"]
    assert sagged[0].peak == pytest.approx(0.1)
    assert _detect(_ticks(5, sag=sag(0.03))) == []


def test_ankle_flip_bound_from_events() -> None:
    events = [
        {"time_s": _t(k), "kind": "ankle_flip", "where": "left_ankle", "requested": 60.0,
         "limit": 40.0}
        for k in (4, 5, 6)
    ]  # fmt: skip
    anomalies = _detect(_ticks(10), events)
    assert [(a.kind, a.where, a.start_s, a.end_s) for a in anomalies] == [
        ("ankle_flip_bound", "left_ankle", pytest.approx(_t(4)), pytest.approx(_t(7)))
    ]
    assert anomalies[0].peak == pytest.approx(1.5)
    other = [{**event, "kind": "ipm_tilt", "where": "com"} for event in events]
    assert _detect(_ticks(10), other) == []


def test_active_intervals_bridge_short_gaps() -> None:
    times = np.arange(10) * 0.01
    active = np.array([1, 1, 0, 1, 0, 0, 0, 0, 1, 0], dtype=bool)
    values = np.arange(10.0)
    # Gap 0.02 -> 0.03 is 0.01 s (bridged at 0.015 s); 0.04 -> 0.08 is not.
    assert active_intervals(times, active, values, merge_gap_s=0.015) == [
        pytest.approx((0.0, 0.04, 3.0, 0.03)),
        pytest.approx((0.08, 0.09, 8.0, 0.08)),
    ]
    assert len(active_intervals(times, active, values, merge_gap_s=0.0)) == 3
    assert active_intervals(times, np.zeros(10, dtype=bool), values, 0.1) == []


def test_summary_names_the_first_anomaly_before_the_fall() -> None:
    anomalies = [
        Anomaly("foot_roll", "left", 0.5, 0.6, 0.3, 0.55),
        Anomaly("foot_slide", "left", 0.7, 0.9, 0.05, 0.8),
        Anomaly("foot_roll", "right", 0.8, 0.9, 0.2, 0.85),
        Anomaly("flight", "both feet", 1.6, 1.7, 0.1, 1.65),
    ]
    summary = anomaly_summary(anomalies, fall_time_s=1.5)
    assert summary["counts"]["foot_roll"] == 2 and summary["counts"]["flight"] == 1
    assert set(summary["counts"]) == set(ANOMALY_KINDS)
    assert summary["first_before_fall"]["kind"] == "foot_roll"
    assert [(a["kind"], a["start_s"]) for a in summary["sequence_before_fall"]] == [
        ("foot_roll", 0.5),
        ("foot_slide", 0.7),
    ]
    assert summary["first"]["flight"]["start_s"] == 1.6  # after the fall: counted, not in the chain
    assert anomaly_summary([], None)["first_before_fall"] is None


def test_run_metrics_carry_the_summary() -> None:
    from styleteleop.metrics.run_metrics import compute_run_metrics

    ticks = _ticks(40, slide=_slide_left(0.03))
    metrics = compute_run_metrics(
        ticks,
        fall_times_s=[_t(35)],
        simulated_s=_t(39),
        loop_wall_s=1.0,
        physics_realtime_factor=8.0,
        control_period_s=DT_S,
        link_names=LINKS,
    )
    summary = metrics["anomalies"]
    assert summary["counts"]["foot_slide"] == 1
    assert summary["first_before_fall"]["kind"] == "foot_slide"
    assert summary["first_before_fall"]["start_s"] == pytest.approx(_t(27))


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="slide_limit_m"):
        AnomalyConfig(slide_limit_m=-0.01)
    with pytest.raises(ValueError, match="merge_gap_s"):
        AnomalyConfig(merge_gap_s=float("nan"))


def test_the_characters_sole_rests_on_the_ground() -> None:
    """The default sole (`SoleGeometry`, checked against PyBullet in test_force_distribution)
    against the model's foot box, and its corners on z = 0 as placed."""
    from styleteleop.sim.character import Character
    from styleteleop.sim.world import World

    sole = SoleGeometry()
    with World() as world:
        character = Character(world)
        state = character.read_state()
        model = character.model
        assert 2 * sole.half_length_m == pytest.approx(model.foot_length_m)
        assert 2 * sole.half_width_m == pytest.approx(model.foot_width_m)
        for side in ("left", "right"):
            foot = model.link_index(f"{side}_ankle")
            corners = sole_corners_in_world_m(
                state.link_frame_positions_in_world_m[foot][None],
                state.link_orientations_in_world_xyzw[foot][None],
                sole,
            )[0]
            np.testing.assert_allclose(corners[:, 2], 0.0, atol=1e-6)
