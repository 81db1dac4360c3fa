"""The CR-VC COM force realised by sole ground forces (control/force_distribution.py):
statics checked on hand-computed cases, the soles' centres of pressure inside the soles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from styleteleop.control.force_distribution import (
    SoleGeometry,
    bilinear_corner_loads_n,
    centre_of_pressure_shift_m,
    friction_boxes_n,
    load_change_damping,
    sole_force_blend,
    sole_forces_as_leg_torques,
    sole_forces_for_com_force,
    sole_points_in_world_m,
    sole_torque_share,
)
from styleteleop.sim.character import FOOT_LINKS, Character
from styleteleop.sim.world import World, WorldConfig

WEIGHT_N = 45.0 * 9.8
COM_HEIGHT_M = 0.9
HALF_STANCE_M = 0.085  # the standing character's ankles are at y = +-0.0849 m
# A sole whose link frame is the world's (x forward, z up, y sideways), centred on the ankle.
WORLD_SOLE = SoleGeometry(
    centre_in_foot_m=(0.0, 0.0, 0.0),
    forward_axis_in_foot=(1.0, 0.0, 0.0),
    lateral_axis_in_foot=(0.0, 1.0, 0.0),
)
IDENTITY_XYZW = np.array([0.0, 0.0, 0.0, 1.0])


def flat_soles(
    sole: SoleGeometry, centres: list[tuple[float, float]], loads_n: list[float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(corners, centres, baseline loads) of level soles on z = 0, each load at its centre."""
    points = [sole_points_in_world_m(sole, np.array([*c, 0.0]), IDENTITY_XYZW) for c in centres]
    corners = np.array([p[0] for p in points])
    middles = np.array([p[1] for p in points])
    baseline = np.array([bilinear_corner_loads_n(n, np.zeros(2), sole) for n in loads_n])
    return corners, middles, baseline


def centre_of_pressure(corners: np.ndarray, loads: np.ndarray) -> np.ndarray:
    return (loads[:, None] * corners).sum(axis=0) / loads.sum()


def test_bilinear_corner_loads_reproduce_load_and_centre_of_pressure() -> None:
    sole = SoleGeometry()
    cop = np.array([0.03, -0.02])
    loads = bilinear_corner_loads_n(200.0, cop, sole)
    assert (loads >= 0).all()
    assert loads.sum() == pytest.approx(200.0)
    offsets = sole.corner_offsets_in_sole_m
    assert (loads[:, None] * offsets).sum(axis=0) / 200.0 == pytest.approx(cop)
    # Outside the sole it clips to the edge: all the load on the two toe corners.
    clipped = bilinear_corner_loads_n(100.0, np.array([0.5, 0.0]), sole)
    assert clipped == pytest.approx([0.0, 50.0, 50.0, 0.0])


def test_point_feet_carry_a_sideways_force_by_the_load_difference() -> None:
    """Hand computation: feet at y = +-d/2, COM at height h. The moment about the COM's x
    axis of the friction f_y at the ground (h f_y) is balanced by the load change
    (d/2)(dN_left - dN_right) with dN_left = -dN_right: dN_right = h f_y / d."""
    point_sole = SoleGeometry(
        centre_in_foot_m=(0.0, 0.0, 0.0),
        forward_axis_in_foot=(1.0, 0.0, 0.0),
        lateral_axis_in_foot=(0.0, 1.0, 0.0),
        half_length_m=1e-6,
        half_width_m=1e-6,
    )
    corners, centres, baseline = flat_soles(
        point_sole, [(0.0, -HALF_STANCE_M), (0.0, HALF_STANCE_M)], [WEIGHT_N / 2] * 2
    )
    force = np.array([0.0, 20.0, 0.0])
    split = sole_forces_for_com_force(
        force, np.array([0.0, 0.0, COM_HEIGHT_M]), corners, centres, baseline
    )
    expected_n = COM_HEIGHT_M * 20.0 / (2 * HALF_STANCE_M)  # 105.9 N
    load_changes = split.corner_load_changes_n.sum(axis=1)
    assert load_changes == pytest.approx([expected_n, -expected_n], abs=0.05)
    # Equal loads: the friction is shared equally.
    assert split.horizontal_forces_in_world_n[:, 1] == pytest.approx([10.0, 10.0], abs=0.01)
    assert split.delivered_force_in_world_n == pytest.approx(force, abs=0.01)
    assert split.delivered_moment_about_com_nm == pytest.approx(np.zeros(3), abs=0.01)


def test_one_sole_carries_a_forward_force_by_moving_its_centre_of_pressure_back() -> None:
    """Hand computation, one foot under the COM: f_x at the ground has the moment -h f_x
    about the COM's y axis; the vertical load N moved by dx gives -N dx: dx = -h f_x / N."""
    sole = SoleGeometry(
        centre_in_foot_m=(0.0, 0.0, 0.0),
        forward_axis_in_foot=(1.0, 0.0, 0.0),
        lateral_axis_in_foot=(0.0, 1.0, 0.0),
    )
    corners, centres, baseline = flat_soles(sole, [(0.0, 0.0)], [WEIGHT_N])
    com = np.array([0.0, 0.0, COM_HEIGHT_M])
    split = sole_forces_for_com_force(np.array([10.0, 0.0, 0.0]), com, corners, centres, baseline)
    total = baseline[0] + split.corner_load_changes_n[0]
    assert total.sum() == pytest.approx(WEIGHT_N, abs=0.01)
    cop = centre_of_pressure(corners[0], total)
    assert cop[0] == pytest.approx(-COM_HEIGHT_M * 10.0 / WEIGHT_N, abs=1e-4)  # -0.0204 m
    assert cop[1] == pytest.approx(0.0, abs=1e-6)
    assert split.horizontal_forces_in_world_n[0] == pytest.approx([10.0, 0.0, 0.0], abs=0.01)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_feasible_requests_are_delivered_exactly_with_the_pressure_inside_the_soles(
    seed: int,
) -> None:
    """Staggered, turned double stance on the real sole: a request of up to 15 N horizontal
    and 40 N vertical is feasible (lateral limit ~(d/2 + w/2) W / h ~ 60 N), and the split
    delivers it with no moment about the COM, every corner load >= 0."""
    rng = np.random.default_rng(seed)
    sole = SoleGeometry()
    feet = []
    for ankle_y in (-HALF_STANCE_M, HALF_STANCE_M):
        ankle = np.array([rng.uniform(-0.05, 0.05), ankle_y, 0.05])
        yaw = rng.uniform(-0.3, 0.3)
        # Foot link axes x forward, y up, z sideways (the character's): world z is link y.
        orientation = (
            Rotation.from_euler("z", yaw) * Rotation.from_euler("x", np.pi / 2)
        ).as_quat()
        feet.append(sole_points_in_world_m(sole, ankle, orientation))
    corners = np.array([f[0] for f in feet])
    centres = np.array([f[1] for f in feet])
    assert corners[..., 2] == pytest.approx(np.zeros((2, 4)), abs=1e-12)  # the soles lie flat
    baseline = np.array([bilinear_corner_loads_n(WEIGHT_N / 2, np.zeros(2), sole)] * 2)
    com = np.array([rng.uniform(-0.02, 0.02), rng.uniform(-0.03, 0.03), COM_HEIGHT_M])
    force = np.array([*rng.uniform(-15.0, 15.0, 2), rng.uniform(-40.0, 40.0)])
    split = sole_forces_for_com_force(force, com, corners, centres, baseline)
    assert split.delivered_force_in_world_n == pytest.approx(force, abs=0.05)
    assert split.delivered_moment_about_com_nm == pytest.approx(np.zeros(3), abs=0.05)
    assert (baseline + split.corner_load_changes_n >= -1e-9).all()
    # The delivered figures are the statics of the returned forces, recomputed here.
    moment = np.zeros(3)
    for foot in range(2):
        for corner, load in zip(corners[foot], split.corner_load_changes_n[foot], strict=True):
            moment += np.cross(corner - com, [0.0, 0.0, load])
        moment += np.cross(centres[foot] - com, split.horizontal_forces_in_world_n[foot])
    assert moment == pytest.approx(split.delivered_moment_about_com_nm, abs=1e-9)


def test_an_infeasible_sideways_request_is_cut_and_the_soles_stay_loaded() -> None:
    """300 N sideways cannot be held (the ground force through the COM would have to meet
    the ground 0.6 m to the side): the part delivered is less, every corner load stays
    >= 0, and the weight stays on the feet (the vertical request is met)."""
    corners, centres, baseline = flat_soles(
        WORLD_SOLE, [(0.0, -HALF_STANCE_M), (0.0, HALF_STANCE_M)], [WEIGHT_N / 2] * 2
    )
    force = np.array([0.0, 300.0, 0.0])
    com = np.array([0.0, 0.0, COM_HEIGHT_M])
    split = sole_forces_for_com_force(force, com, corners, centres, baseline)
    totals = baseline + split.corner_load_changes_n
    assert (totals >= -1e-9).all()
    assert split.delivered_force_in_world_n[1] < 300.0
    # The whole weight can at best sit on the outer edge of the right sole: y >= -0.13 m.
    cop = centre_of_pressure(corners.reshape(-1, 3), totals.ravel())
    assert cop[1] >= -HALF_STANCE_M - WORLD_SOLE.half_width_m - 1e-9
    assert totals.sum() == pytest.approx(WEIGHT_N, rel=0.05)


def test_friction_bounds_each_feet_horizontal_force() -> None:
    """500 N forward is beyond friction: each foot's force stays within mu N0 / sqrt(2)
    per axis (0.9 * 220.5 / 1.414 = 140.3 N), so 280.6 N at most is delivered."""
    corners, centres, baseline = flat_soles(
        WORLD_SOLE, [(0.0, -HALF_STANCE_M), (0.0, HALF_STANCE_M)], [WEIGHT_N / 2] * 2
    )
    split = sole_forces_for_com_force(
        np.array([500.0, 0.0, 0.0]), np.array([0.0, 0.0, COM_HEIGHT_M]), corners, centres, baseline
    )
    bound_n = 0.9 * WEIGHT_N / 2 / np.sqrt(2.0)
    assert np.abs(split.horizontal_forces_in_world_n[:, 0]).max() <= bound_n + 1e-9
    assert split.delivered_force_in_world_n[0] <= 2 * bound_n + 1e-9


def test_leg_torques_are_the_moments_of_the_ground_forces_about_the_joint_axis() -> None:
    """One revolute DoF about world x at the origin. A 10 N load change at the corner
    (0.1, 0.045, -0.05): tau = -x . (p x F) = -(0.045 * 10) = -0.45 N m; 5 N sideways at
    the centre (0.045, 0, -0.05): -(p_y F_z - p_z F_y) = -(0.05 * 5) = -0.25 N m."""
    corners = np.array(
        [[0.1, 0.045, -0.05], [0.1, -0.045, -0.05], [-0.01, -0.045, -0.05], [-0.01, 0.045, -0.05]]
    )
    torques = sole_forces_as_leg_torques(
        np.array([10.0, 0.0, 0.0, 0.0]),
        np.array([0.0, 5.0, 0.0]),
        corners,
        np.array([0.045, 0.0, -0.05]),
        np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
        np.zeros((2, 3)),
        np.array([True, False]),
    )
    assert torques == pytest.approx([-0.70, 0.0])


def test_the_default_sole_is_the_characters_foot_box() -> None:
    """The sole's centre and size against PyBullet's collision box of each foot."""
    with World(WorldConfig()) as world:
        character = Character(world)
        p, cid = world.bullet, world.client_id
        for link_name in FOOT_LINKS.values():
            link = character.model.link_index(link_name)
            shape = p.getCollisionShapeData(character.body_id, link, physicsClientId=cid)[0]
            extents = np.asarray(shape[3])
            # The collision box sits at the link's inertial frame (its COM), not the joint.
            box_centre_in_foot = np.asarray(
                p.getDynamicsInfo(character.body_id, link, physicsClientId=cid)[3]
            )
            sole = SoleGeometry()
            up = np.cross(sole.lateral_axis_in_foot, sole.forward_axis_in_foot)
            assert up == pytest.approx([0.0, 1.0, 0.0])  # link y is up (the URDF's Y-up)
            assert np.asarray(sole.centre_in_foot_m) == pytest.approx(
                box_centre_in_foot - 0.5 * extents[1] * up
            )
            assert 2 * sole.half_length_m == pytest.approx(extents[0])
            assert 2 * sole.half_width_m == pytest.approx(extents[2])
            state = character.read_state()
            corners, _, _, _ = sole_points_in_world_m(
                sole,
                state.link_frame_positions_in_world_m[link],
                state.link_orientations_in_world_xyzw[link],
            )
            # Placed on the ground, the sole's corners are at the ground's height.
            assert corners[:, 2] == pytest.approx(np.zeros(4), abs=2e-3)


def test_sole_geometry_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="half_length_m"):
        SoleGeometry(half_length_m=0.0)
    with pytest.raises(ValueError, match="orthogonal"):
        SoleGeometry(lateral_axis_in_foot=(1.0, 0.0, 0.0))


def test_a_foot_without_baseline_load_can_take_load() -> None:
    """Double stance with the COM over the right foot (lever-rule share 1, 0): a sideways
    request towards the left is met by loading the left foot."""
    corners, centres, baseline = flat_soles(
        WORLD_SOLE, [(0.0, -HALF_STANCE_M), (0.0, HALF_STANCE_M)], [WEIGHT_N, 0.0]
    )
    com = np.array([0.0, -HALF_STANCE_M, COM_HEIGHT_M])
    force = np.array([0.0, 10.0, 0.0])
    split = sole_forces_for_com_force(force, com, corners, centres, baseline)
    assert split.delivered_force_in_world_n == pytest.approx(force, abs=0.05)
    assert (baseline + split.corner_load_changes_n >= -1e-9).all()


def test_an_ankle_torque_shifts_the_centre_of_pressure_as_eq_20_says() -> None:
    """Eq 20's ankle torque N (z x d) holds the load at d from the ankle: the shift is d.
    By hand: 10 N m about world +y on a 200 N foot moves the CoP 0.05 m forward (+x)."""
    offset_m = np.array([0.03, -0.02, 0.0])
    torque = 220.0 * np.cross([0.0, 0.0, 1.0], offset_m)
    assert centre_of_pressure_shift_m(torque, 220.0) == pytest.approx(offset_m)
    assert centre_of_pressure_shift_m(np.array([0.0, 10.0, 0.0]), 200.0) == pytest.approx(
        [0.05, 0.0, 0.0]
    )
    assert centre_of_pressure_shift_m(np.array([0.0, 10.0, 0.0]), 0.0) == pytest.approx(np.zeros(3))


def random_bounded_problem(rng: np.random.Generator, feet: int) -> tuple[np.ndarray, ...]:
    """A problem shaped like the sole solve: 6 rows, 6 unknowns per foot (4 loads >= 0, 2
    friction forces in a box), loads of hundreds of newtons, a small damping towards a
    prior, and a request large enough that many bounds bind."""
    count = 6 * feet
    system = rng.normal(size=(6, count)) * rng.choice([0.05, 1.0, 3.0], size=(1, count))
    prior = np.concatenate([rng.uniform(0.0, 150.0, 4 * feet), np.zeros(2 * feet)])
    target = system @ prior + rng.normal(size=6) * rng.choice([1.0, 30.0, 300.0])
    damping = rng.choice([1e-3, 1e-2, 0.3], size=count)
    friction = rng.uniform(5.0, 200.0, 2 * feet)
    lower = np.concatenate([np.zeros(4 * feet), -friction])
    upper = np.concatenate([np.full(4 * feet, np.inf), friction])
    return system, target, damping, prior, lower, upper


def test_bounded_least_squares_matches_scipy_bvls_on_random_problems() -> None:
    """The sole solve's own active-set solver against scipy's lsq_linear (BVLS) on the same
    problem stacked as one least squares: 2000 random cases, one and two feet, agree to 1e-9
    of the solution's size (newtons), and the solution is feasible."""
    from scipy.optimize import lsq_linear

    from styleteleop.control.force_distribution import regularised_bounded_least_squares

    rng = np.random.default_rng(7)
    bound_cases = 0
    for case in range(2000):
        system, target, damping, prior, lower, upper = random_bounded_problem(rng, 1 + case % 2)
        stacked = np.vstack([system, np.diag(damping)])
        stacked_target = np.concatenate([target, damping * prior])
        reference = lsq_linear(stacked, stacked_target, bounds=(lower, upper), method="bvls")
        solution = regularised_bounded_least_squares(system, target, damping, prior, lower, upper)
        scale = max(1.0, np.abs(reference.x).max())
        assert np.abs(solution - reference.x).max() <= 1e-9 * scale, case
        assert (solution >= lower).all() and (solution <= upper).all()
        bound_cases += bool((reference.active_mask != 0).any())
    assert bound_cases > 1000  # the active set is exercised, not only the free solve


def test_bounded_least_squares_solves_a_hand_computed_case() -> None:
    """min (x0 + x1 - 4)^2 + (x0 - x1)^2 + eps (x - 0)^2 with x1 <= 1: the free solution
    (2, 2) breaks the bound; with x1 held at 1, x0 minimises (x0 - 3)^2 + (x0 - 1)^2: x0 = 2
    (to the damping's O(eps) shift)."""
    from styleteleop.control.force_distribution import regularised_bounded_least_squares

    system = np.array([[1.0, 1.0], [1.0, -1.0]])
    solution = regularised_bounded_least_squares(
        system,
        np.array([4.0, 0.0]),
        np.full(2, 1e-6),
        np.zeros(2),
        np.array([-np.inf, -np.inf]),
        np.array([np.inf, 1.0]),
    )
    assert solution == pytest.approx([2.0, 1.0], abs=1e-9)


def test_an_unloading_foot_keeps_its_centre_of_pressure() -> None:
    """The character's own soles (centre 0.045 m ahead of the ankle), each foot's load at its
    ankle, a 30 N sideways force: it is carried by moving load from the left foot to the
    right, and each foot's load change has no moment about its ankle's lateral axis (its
    CoP stays over the ankle; with equal weights per corner it moved the left one 0.05 m
    towards the heel: 5.4 N m of ankle pitch, issue 5)."""
    sole = SoleGeometry()
    upright_xyzw = Rotation.from_euler("x", 90, degrees=True).as_quat()  # the foot, Y-up
    ankles = [np.array([0.0, -HALF_STANCE_M, 0.05]), np.array([0.0, HALF_STANCE_M, 0.05])]
    points = [sole_points_in_world_m(sole, ankle, upright_xyzw) for ankle in ankles]
    corners = np.array([p[0] for p in points])
    centres = np.array([p[1] for p in points])
    baseline = np.array(
        [
            bilinear_corner_loads_n(WEIGHT_N / 2, np.array([(a - p[1]) @ p[2], 0.0]), sole)
            for a, p in zip(ankles, points, strict=True)
        ]
    )
    split = sole_forces_for_com_force(
        np.array([0.0, 30.0, 0.0]), np.array([0.0, 0.0, COM_HEIGHT_M]), corners, centres, baseline
    )
    assert split.delivered_force_in_world_n == pytest.approx([0.0, 30.0, 0.0], abs=0.01)
    shifted_n = split.corner_load_changes_n.sum(axis=1)
    assert shifted_n[0] > 20.0 and shifted_n[1] < -20.0  # right foot (-y) loaded
    for foot, ankle in enumerate(ankles):
        pitch_nm = ((corners[foot] - ankle)[:, 0] * split.corner_load_changes_n[foot]).sum()
        assert abs(pitch_nm) < 1e-3, (foot, pitch_nm)


def test_load_change_damping_scales_with_the_load_each_unknown_acts_on() -> None:
    """Corner loads 100, 100, 0, 300 N (total 500): corner shares 0.2, 0.2, 0.0025 (floor),
    0.6 -> 1e-3 / sqrt(4 c); the foot's share 1 -> 1e-3 on h_x, h_y."""
    damping = load_change_damping(np.array([[100.0, 100.0, 0.0, 300.0]]), 1e-3)
    expected = 1e-3 / np.sqrt(4.0 * np.array([0.2, 0.2, 0.0025, 0.6]))
    assert damping == pytest.approx([*expected, 1e-3, 1e-3])


def test_friction_is_bounded_by_the_load_the_solution_leaves_on_each_foot() -> None:
    """A request (40 N forward, 60 N towards -y) that moves all the weight onto the +y
    foot: the -y foot is left at ~0 N, and each foot's friction force stays within the
    pyramid of the load it is left with (1 % of the weight at least), not of the 220 N it
    had before (the baseline's bound gave it 36 N; on clip:march 100-160 N, and it slid)."""
    corners, centres, baseline = flat_soles(
        WORLD_SOLE, [(0.0, -HALF_STANCE_M), (0.0, HALF_STANCE_M)], [WEIGHT_N / 2] * 2
    )
    split = sole_forces_for_com_force(
        np.array([40.0, -60.0, 0.0]), np.array([0.0, 0.0, COM_HEIGHT_M]), corners, centres, baseline
    )
    loads_n = (baseline + split.corner_load_changes_n).sum(axis=1)
    floor_n = 0.01 * WEIGHT_N
    for foot in range(2):
        bound_n = 0.9 * max(loads_n[foot], floor_n) / np.sqrt(2.0)
        assert np.abs(split.horizontal_forces_in_world_n[foot, :2]).max() <= bound_n + 1e-6


def test_friction_boxes_use_the_given_loads_with_a_floor() -> None:
    baseline = np.array([[50.0] * 4, [0.0] * 4])  # 200 N and 0 N; floor 2 N
    assert friction_boxes_n(baseline, 0.9) == pytest.approx(
        0.9 * np.array([200.0, 2.0]) / np.sqrt(2.0)
    )
    assert friction_boxes_n(baseline, 0.9, np.array([10.0, 150.0])) == pytest.approx(
        0.9 * np.array([10.0, 150.0]) / np.sqrt(2.0)
    )


def test_sole_force_blend_is_a_smoothstep_between_the_two_shares() -> None:
    assert sole_force_blend(0.05, 0.1, 0.3) == 0.0
    assert sole_force_blend(0.3, 0.1, 0.3) == 1.0
    assert sole_force_blend(0.2, 0.1, 0.3) == pytest.approx(0.5)
    assert sole_force_blend(0.15, 0.1, 0.3) == pytest.approx(0.25**2 * (3 - 0.5))  # u = 1/4
    assert (sole_force_blend(0.0999, 0.1, 0.1), sole_force_blend(0.1, 0.1, 0.1)) == (0.0, 1.0)
    with pytest.raises(ValueError, match="zero_share"):
        sole_force_blend(0.2, 0.3, 0.1)


@pytest.mark.parametrize(
    ("torque_in_foot_nm", "share"),
    [
        # Roll about the foot's x: the centre of pressure 9 / 400 = 0.0225 m to the side, half
        # the sole's 0.045 m half width, either way.
        ((9.0, 0.0, 0.0), 0.5),
        ((-9.0, 0.0, 0.0), 0.5),
        # Toe-up torque (+z, the foot's sideways axis): the CoP 17.4 / 400 = 0.0435 m behind
        # the ankle, the whole heel (the sole's centre 0.045 m ahead, half length 0.0885 m).
        ((0.0, 0.0, 17.4), 1.0),
        # Toe-down: 26.7 / 400 = 0.06675 m ahead, half the 0.1335 m to the toe.
        ((0.0, 0.0, -26.7), 0.5),
        # The larger of the two fractions; the twist (y) is friction's and not counted.
        ((9.0, 5.0, -26.7 * 1.5), 0.75),
        ((0.0, 5.0, 0.0), 0.0),
    ],
)
def test_the_sole_torque_share_by_hand(torque_in_foot_nm, share) -> None:
    assert sole_torque_share(np.array(torque_in_foot_nm), 400.0, SoleGeometry()) == pytest.approx(
        share, abs=1e-12
    )


def test_an_unloaded_foot_has_no_sole_torque_share() -> None:
    assert sole_torque_share(np.array([1.0, 0.0, 0.0]), 0.0, SoleGeometry()) is None
