"""The CR-VC COM force (eq 16-17) realised by ground forces the stance soles can deliver.

Eq 17 realises the COM force f_r by tau = -J_c^T f_r on each stance leg, the Jacobian of
the COM on the chain from the root to a foot that is taken as welded to the ground
(`crvc.com_force_through_stance_leg`). Its ankle part is the moment of f_r, applied at the
COM, about the ankle, (c - a) x f_r: with the COM 0.85 m above the ankle a 30 N sideways
force asks 25 N m of ankle roll, while a foot carrying F newtons holds +-0.045 F of roll
before its centre of pressure (CoP) leaves the sole and it tips (issue 5, round 12).

Here f_r is delivered instead by ground forces a sole can produce: vertical loads at its
four corners (each >= 0, so every CoP stays inside its sole) and a horizontal friction force
at its centre. The statics of the body on its stance feet (a free body: ground forces at
the soles, weight, the requested virtual force f_r with no moment about the COM c):

    sum_k sum_i dn_ki z + sum_k h_k                           = f_r        (net force)
    sum_k sum_i (x_ki - c) x dn_ki z + sum_k (o_k - c) x h_k  = 0          (moment about c)

with x_ki the corners of sole k, o_k its centre, dn_ki the change of corner load the
virtual force adds to the baseline load n0_ki (the foot's share of the weight at the CoP
the rest of the controller already asks for), and h_k the horizontal force. A lateral f_r
has a moment about the COM (height h above the soles) of h |f_r|: it is carried by moving
load from one foot to the other (lever: the half distance between the feet) and by moving
each CoP within its sole (lever: the half width); a sagittal f_r by moving the CoPs towards
the toes or heels. The loads must stay >= 0 at every corner (n0 + dn >= 0): a least squares
with these bounds on the total corner loads, the moment rows divided by h so that both count
in newtons, the friction forces within the friction pyramid of each foot's load, and a small
Tikhonov term that picks, among the exact solutions, the smallest load changes and
horizontal forces in proportion to each foot's load. When the request is feasible the
delivered force and moment equal it; when not, the part the soles cannot carry is dropped
(the least-squares remainder). The moment about c may also be requested (eq 16's root
torque, when the soles carry it).

Each foot's ground forces then become joint torques of its leg with the Jacobian transpose
of the point where each acts, on the chain root -> foot: tau = -J_x^T F (the sign as in
`gravity.stance_leg_weight_support_torques`). The ankle torque so obtained is the moment of
the foot's own ground forces about the ankle, which the sole can hold.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgels as gels

from styleteleop.control.jacobian import jacobian_transpose_torques_of_points
from styleteleop.processing import quaternion

UP_IN_WORLD = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class SoleGeometry:
    """The sole rectangle of a foot, in the foot link's frame [m].

    The default is the DeepMimic humanoid's foot (sim/character.py): a 0.177 x 0.055 x 0.09 m
    collision box centred 0.045 m ahead of and 0.0225 m below the ankle, in link axes x
    forward, y up, z sideways; its bottom face, 0.05 m below the ankle, is the sole
    (tests/control/test_force_distribution.py reads these from PyBullet).
    """

    centre_in_foot_m: tuple[float, float, float] = (0.045, -0.05, 0.0)
    forward_axis_in_foot: tuple[float, float, float] = (1.0, 0.0, 0.0)
    lateral_axis_in_foot: tuple[float, float, float] = (0.0, 0.0, 1.0)
    half_length_m: float = 0.0885
    half_width_m: float = 0.045

    def __post_init__(self) -> None:
        if not (self.half_length_m > 0 and self.half_width_m > 0):
            raise ValueError(
                "SoleGeometry half_length_m and half_width_m must be > 0, got "
                f"{self.half_length_m}, {self.half_width_m}"
            )
        forward, lateral = (
            np.asarray(self.forward_axis_in_foot),
            np.asarray(self.lateral_axis_in_foot),
        )
        if abs(np.linalg.norm(forward) - 1) > 1e-9 or abs(np.linalg.norm(lateral) - 1) > 1e-9:
            raise ValueError("SoleGeometry axes must be unit vectors")
        if abs(forward @ lateral) > 1e-9:
            raise ValueError("SoleGeometry forward and lateral axes must be orthogonal")

    @property
    def corner_offsets_in_sole_m(self) -> np.ndarray:
        """(4, 2) corners as (forward, lateral) offsets from the centre: heel and toe on the
        lateral axis's negative side, then toe and heel on its positive side."""
        length, width = self.half_length_m, self.half_width_m
        return np.array([[-length, -width], [length, -width], [length, width], [-length, width]])

    @functools.cached_property
    def _arrays_in_foot(self) -> tuple[np.ndarray, ...]:
        """The centre, the two axes and the corners' forward and lateral offsets as read-only
        arrays, made once per geometry (the sole points are asked for every control tick)."""
        offsets = self.corner_offsets_in_sole_m
        arrays = (
            np.asarray(self.centre_in_foot_m, dtype=float),
            np.asarray(self.forward_axis_in_foot, dtype=float),
            np.asarray(self.lateral_axis_in_foot, dtype=float),
            offsets[:, :1].copy(),
            offsets[:, 1:].copy(),
        )
        for array in arrays:
            array.setflags(write=False)
        return arrays

    def corners_in_foot_m(self) -> np.ndarray:
        """(4, 3) the corners in the foot link's frame [m], in `corner_offsets_in_sole_m`'s
        order."""
        offsets = self.corner_offsets_in_sole_m
        return (
            np.asarray(self.centre_in_foot_m)
            + offsets[:, :1] * np.asarray(self.forward_axis_in_foot)
            + offsets[:, 1:] * np.asarray(self.lateral_axis_in_foot)
        )


def sole_points_in_world_m(
    sole: SoleGeometry,
    foot_position_in_world_m: np.ndarray,
    foot_orientation_in_world_xyzw: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(corners (4, 3), centre (3,), forward axis (3,), lateral axis (3,)) of the sole, world."""
    rotation = quaternion.as_matrix(quaternion.floats(foot_orientation_in_world_xyzw))
    centre_in_foot, forward_in_foot, lateral_in_foot, along, across = sole._arrays_in_foot
    centre = np.asarray(foot_position_in_world_m, dtype=float) + rotation @ centre_in_foot
    forward = rotation @ forward_in_foot
    lateral = rotation @ lateral_in_foot
    corners = centre + along * forward + across * lateral
    return corners, centre, forward, lateral


def bilinear_corner_loads_n(
    load_n: float, cop_in_sole_m: np.ndarray, sole: SoleGeometry
) -> np.ndarray:
    """(4,) corner loads [N] >= 0 whose sum is ``load_n`` and whose CoP is ``cop_in_sole_m``.

    The CoP, (forward, lateral) from the sole centre, is clipped into the sole first; the
    loads are its bilinear weights on the corners (`SoleGeometry.corner_offsets_in_sole_m`'s
    order), so sum_i n_i x_i = load * cop.
    """
    # np.clip's value (max, then min) on two scalars, without its array dispatch.
    forward = min(max(float(cop_in_sole_m[0]), -sole.half_length_m), sole.half_length_m)
    lateral = min(max(float(cop_in_sole_m[1]), -sole.half_width_m), sole.half_width_m)
    s = 0.5 * (forward / sole.half_length_m + 1.0)
    t = 0.5 * (lateral / sole.half_width_m + 1.0)
    return load_n * np.array([(1 - s) * (1 - t), s * (1 - t), s * t, (1 - s) * t])


def centre_of_pressure_shift_m(ankle_torque_in_world_nm: np.ndarray, load_n: float) -> np.ndarray:
    """(3,) horizontal shift [m, world] of a foot's CoP from its ankle caused by a joint
    torque tau on the foot: the foot's moment balance about the ankle, tau + r x (N z) = 0,
    gives r = (tau_y, -tau_x) / N (eq 20's tau = N z x d_C moves it by d_C)."""
    if not load_n > 0:
        return np.zeros(3)
    return np.array([ankle_torque_in_world_nm[1], -ankle_torque_in_world_nm[0], 0.0]) / load_n


def sole_torque_share(
    ankle_torque_in_foot_nm: np.ndarray, normal_force_n: float, sole: SoleGeometry
) -> float | None:
    """How much of its sole a stance ankle's torque uses under the foot's load: the centre of
    pressure that holds the torque, r = (tau x n) / N from the ankle (n the sole's normal, the
    moment balance of `centre_of_pressure_shift_m` in the foot frame), over the sole's reach
    from the ankle that way, the larger of the lengthwise and the sideways fraction. Above 1 no
    ground force under this foot can hold the torque and the foot tips about an edge (sooner
    with shear, which this leaves out; the twist is held by friction and not counted). None
    for an unloaded foot."""
    if not normal_force_n > 0:
        return None
    forward, lateral = (
        np.asarray(axis) for axis in (sole.forward_axis_in_foot, sole.lateral_axis_in_foot)
    )
    normal = np.cross(lateral, forward)
    offset = np.cross(np.asarray(ankle_torque_in_foot_nm, dtype=float), normal) / normal_force_n
    centre = np.asarray(sole.centre_in_foot_m)
    share = 0.0
    for axis, half_m in ((forward, sole.half_length_m), (lateral, sole.half_width_m)):
        along_m, centre_m = float(offset @ axis), float(centre @ axis)
        reach_m = centre_m + half_m if along_m >= 0 else half_m - centre_m
        share = max(share, abs(along_m) / reach_m)
    return share


def sole_force_blend(least_share: float, zero_share: float, full_share: float) -> float:
    """The weight in [0, 1] of the sole-force realisation of f_r against the welded-feet one
    (eq 17 as printed), from the least lever-rule share of the weight on a stance foot.

    0 up to ``zero_share``, 1 from ``full_share``, a smoothstep between (a plain switch
    when the two are equal). The paper has welded feet only. A foot with almost no load
    can deliver almost no sole force, so the soles hand f_r over to the welded feet as a
    foot unloads; a hard switch at one share changed the stance legs' CR-VC torques in one
    control tick (measured on `clip:march`: the CR-VC force term's norm jumps at each
    switch, the loaded foot's normal force swings 150-650 N afterwards).
    """
    if not 0.0 <= zero_share <= full_share <= 1.0:
        raise ValueError(f"need 0 <= zero_share <= full_share <= 1, got {zero_share}, {full_share}")
    if least_share >= full_share:
        return 1.0
    if least_share < zero_share or full_share == zero_share:
        return 0.0
    u = (least_share - zero_share) / (full_share - zero_share)
    return u * u * (3.0 - 2.0 * u)


@dataclass(frozen=True)
class SoleForces:
    """The ground-force change on each stance sole that realises a COM force."""

    corner_load_changes_n: np.ndarray  # (feet, 4) along world z, at the sole corners
    horizontal_forces_in_world_n: np.ndarray  # (feet, 3), z = 0, at the sole centres
    delivered_force_in_world_n: np.ndarray  # (3,) the net force of those changes
    delivered_moment_about_com_nm: np.ndarray  # (3,) their net moment about the COM


def load_change_damping(baseline_corner_loads_n: np.ndarray, regularisation: float) -> np.ndarray:
    """The Tikhonov weights of `sole_forces_for_com_force`'s unknowns, (feet*4 + feet*2,):
    the corner loads' in 1 / sqrt(4 c_i), c_i the corner's share of the total baseline load
    (at least 1/400), then each foot's h_x, h_y in 1 / sqrt(s_k), s_k the foot's share (at
    least 1/100); both times ``regularisation``.

    A least squares weighted so keeps each corner's change in proportion to its load: a foot
    that sheds load sheds it where it bears it, so its centre of pressure stays. With equal
    weights the change went to the sole centre, 0.045 m ahead of the ankle, and an unloading
    foot's CoP moved towards the heel: a 10-35 N m pitch torque on its ankle in the first
    weight shift of `clip:march`, the foot pitched 22 deg (issue 5).
    """
    baseline = np.asarray(baseline_corner_loads_n, dtype=float)
    total_n = max(float(baseline.sum()), 1.0)
    corner_share = np.maximum(baseline.ravel(), 0.0025 * total_n) / total_n
    foot_share = np.maximum(baseline.sum(axis=1), 0.01 * total_n) / total_n
    return regularisation * np.concatenate(
        [1.0 / np.sqrt(4.0 * corner_share), np.repeat(1.0 / np.sqrt(foot_share), 2)]
    )


def friction_boxes_n(
    baseline_corner_loads_n: np.ndarray,
    friction_coefficient: float,
    foot_loads_n: np.ndarray | None = None,
) -> np.ndarray:
    """(feet,) the bound mu N / sqrt(2) on each world axis of a foot's friction force [N]:
    the pyramid inscribed in the friction cone of its load N, ``foot_loads_n`` (default: the
    baseline's), at least 1 % of the total baseline load (so the box is never empty)."""
    baseline = np.asarray(baseline_corner_loads_n, dtype=float)
    total_n = max(float(baseline.sum()), 1.0)
    loads = baseline.sum(axis=1) if foot_loads_n is None else np.asarray(foot_loads_n, float)
    return friction_coefficient * np.maximum(loads, 0.01 * total_n) / np.sqrt(2.0)


def sole_forces_for_com_force(
    force_in_world_n: np.ndarray,
    com_in_world_m: np.ndarray,
    corners_in_world_m: np.ndarray,
    centres_in_world_m: np.ndarray,
    baseline_corner_loads_n: np.ndarray,
    moment_about_com_in_world_nm: np.ndarray | None = None,
    friction_coefficient: float = 0.9,
    moment_weight: float = 1.0,
    regularisation: float = 1e-3,
) -> SoleForces:
    """The sole ground forces that deliver f_r at the COM with no moment about it, or with
    ``moment_about_com_in_world_nm`` (eq 16's root torque tau_r, when the soles carry it too)
    (module docstring: the statics of eq 16-17's virtual force on the stance feet).

    ``corners_in_world_m`` (feet, 4, 3), ``centres_in_world_m`` (feet, 3),
    ``baseline_corner_loads_n`` (feet, 4) >= 0: the loads the rest of the controller already
    puts on each corner (their sum per foot is the foot's share of the weight). Solved as a
    bounded least squares (`regularised_bounded_least_squares`) on the total corner loads n0 + dn >= 0 and on the
    horizontal forces, each world axis within the friction pyramid inscribed in the cone of
    the foot's load, |h_x|, |h_y| <= mu N / sqrt(2). N is the foot's load after the change,
    which makes the bound depend on the unknowns; to keep a box, the problem is solved twice:
    first with N = N0, the baseline load (at least 1 % of the total, so an unloaded foot's box
    is not empty), then with N the load the first solve gave (`friction_boxes_n`). Measured
    (issue 5, clip:march): with the baseline bound alone, a foot the solution had unloaded to
    ~0 N still got 100-160 N of friction force and slid 8 cm.
    ``regularisation`` (dimensionless) weighs the load changes and the horizontal forces
    against the residual in newtons, each scaled by the load it acts on (the corner's baseline
    load, the foot's), so load changes and friction go where the load is: a foot that unloads
    keeps its centre of pressure (`load_change_damping`); ``moment_weight``
    weighs the moment rows against the force rows when the request is infeasible (1: a
    newton of force counts as much as h newton metres of moment; smaller gives up the
    zero moment about the COM before the force).
    """
    force = np.asarray(force_in_world_n, dtype=float)
    com = np.asarray(com_in_world_m, dtype=float)
    corners = np.asarray(corners_in_world_m, dtype=float)
    centres = np.asarray(centres_in_world_m, dtype=float)
    baseline = np.asarray(baseline_corner_loads_n, dtype=float)
    feet = corners.shape[0]
    if baseline.shape != (feet, 4) or (baseline < 0).any():
        raise ValueError(f"baseline corner loads must be (feet, 4) >= 0, got {baseline}")
    # Moments in newtons: divided by the COM's mean height over the soles (np.mean's value,
    # the sum over the count, without its Python-level wrapper).
    height_m = max(float(com[2] - corners[..., 2].sum() / (4 * feet)), 1e-3)

    # Columns: (feet*4) vertical corner loads, then per foot h_x, h_y; rows: the net force,
    # then the net moment about the COM / height. A vertical unit load at lever l = x - c
    # has the moment l x z = (l_y, -l_x, 0); a unit h_x at the centre (0, l_z, -l_y), a
    # unit h_y (-l_z, 0, l_x).
    corner_levers = (corners - com).reshape(-1, 3) / height_m
    centre_levers = (centres - com) / height_m
    system = np.zeros((6, feet * 6))
    system[2, : feet * 4] = 1.0
    system[3, : feet * 4] = corner_levers[:, 1]
    system[4, : feet * 4] = -corner_levers[:, 0]
    x_columns = np.arange(feet * 4, feet * 6, 2)
    system[0, x_columns] = 1.0
    system[4, x_columns] = centre_levers[:, 2]
    system[5, x_columns] = -centre_levers[:, 1]
    system[1, x_columns + 1] = 1.0
    system[3, x_columns + 1] = -centre_levers[:, 2]
    system[5, x_columns + 1] = centre_levers[:, 0]
    # The request on the total loads: delta = total - baseline.
    moment = (
        np.zeros(3)
        if moment_about_com_in_world_nm is None
        else np.asarray(moment_about_com_in_world_nm, dtype=float)
    )
    prior = np.concatenate([baseline.ravel(), np.zeros(feet * 2)])
    target = np.concatenate([force, moment / height_m]) + system @ prior
    row_weights = np.array([1.0, 1.0, 1.0, moment_weight, moment_weight, moment_weight])

    damping = load_change_damping(baseline, regularisation)

    def solve(friction_n: np.ndarray) -> np.ndarray:
        per_axis_n = np.repeat(friction_n, 2)
        lower = np.concatenate([np.zeros(feet * 4), -per_axis_n])
        upper = np.concatenate([np.full(feet * 4, np.inf), per_axis_n])
        return regularised_bounded_least_squares(
            row_weights[:, None] * system, row_weights * target, damping, prior, lower, upper
        )

    first = solve(friction_boxes_n(baseline, friction_coefficient))
    first_loads_n = first[: feet * 4].reshape(feet, 4).sum(axis=1)
    solution = solve(friction_boxes_n(baseline, friction_coefficient, first_loads_n))

    load_changes = solution[: feet * 4].reshape(feet, 4) - baseline
    horizontal = np.zeros((feet, 3))
    horizontal[:, :2] = solution[feet * 4 :].reshape(feet, 2)
    delivered = system @ (solution - prior)
    return SoleForces(
        corner_load_changes_n=load_changes,
        horizontal_forces_in_world_n=horizontal,
        delivered_force_in_world_n=delivered[:3],
        delivered_moment_about_com_nm=delivered[3:] * height_m,
    )


def regularised_bounded_least_squares(
    system: np.ndarray,
    target: np.ndarray,
    damping: np.ndarray,
    prior: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    tolerance: float = 1e-10,
) -> np.ndarray:
    """argmin ||S x - t||^2 + ||D (x - p)||^2 subject to lower <= x <= upper, D = diag(damping).

    ``system`` S (rows, n), ``damping`` > 0 (n,), so the problem is strictly convex and its
    solution unique. The active-set method of BVLS (Stark and Parker 1995; the algorithm of
    scipy's ``lsq_linear(method="bvls")``, which it replaces in the sole solve at a fraction
    of its per-call overhead): variables are free or held at a bound; the free ones minimise
    the cost with the others held, a least squares on the stacked [S; D] solved by QR
    (LAPACK gels: backward stable, as the SVD lsq_linear uses, unlike normal equations,
    which square the condition number); a free solve that leaves the box moves only to the
    first bound it meets, and a held variable whose gradient points into the box (by more
    than ``tolerance``) is freed. Stops after 3 n freeings at the latest (scipy's after n;
    the iterate is feasible then; it never happened on the sole solves measured).
    """
    count = system.shape[1]
    rows = system.shape[0]
    stacked = np.zeros((rows + count, count))
    stacked[:rows] = system
    stacked[rows + np.arange(count), np.arange(count)] = damping  # [S; diag(D)]
    stacked_target = np.concatenate([target, damping * prior])
    x = np.zeros(count)  # every variable starts free: the first solve sets it
    on_bound = np.zeros(count)  # -1 at the lower bound, +1 at the upper, 0 free

    def free_minimiser(free: np.ndarray) -> np.ndarray:
        """Every variable: the free ones at their minimiser, the held ones as in x."""
        held = np.where(free, 0.0, x)
        minimiser = held.copy()
        # gels returns the solution in the first (free count) entries of its right side.
        solution = gels(stacked[:, free], stacked_target - stacked @ held)[1]
        minimiser[free] = solution[: np.count_nonzero(free)]
        return minimiser

    # Start as BVLS does: hold each free solve's violators at their bounds until feasible.
    free = np.ones(count, dtype=bool)
    while True:
        z = free_minimiser(free)
        below, above = free & (z < lower), free & (z > upper)
        x = np.where(free, np.minimum(np.maximum(z, lower), upper), x)
        if not (below | above).any():
            break
        on_bound[below], on_bound[above] = -1.0, 1.0
        free = on_bound == 0
        if not free.any():
            break
    for _ in range(3 * count):
        gradient = stacked.T @ (stacked @ x - stacked_target)
        violation = gradient * on_bound  # > 0: the cost falls by leaving the bound
        freed = int(violation.argmax())
        if not violation[freed] > tolerance:
            break
        on_bound[freed] = 0.0
        while True:
            free = on_bound == 0
            z = free_minimiser(free)
            below, above = free & (z < lower), free & (z > upper)
            if not (below | above).any():
                x = z
                break
            # Move towards z until the first variable meets its bound; hold it there.
            with np.errstate(divide="ignore", invalid="ignore"):
                fractions = np.where(
                    below, (lower - x) / (z - x), np.where(above, (upper - x) / (z - x), np.inf)
                )
            first = int(fractions.argmin())
            x = np.where(free, x + fractions[first] * (z - x), x)
            x[first] = lower[first] if below[first] else upper[first]
            on_bound[first] = -1.0 if below[first] else 1.0
    return x


def sole_forces_as_leg_torques(
    corner_load_changes_n: np.ndarray,
    horizontal_force_in_world_n: np.ndarray,
    corners_in_world_m: np.ndarray,
    centre_in_world_m: np.ndarray,
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    leg_dof_mask: np.ndarray,
) -> np.ndarray:
    """tau = -sum_x J_x^T F_x on one stance leg (eq 17 with the ground forces' own points),
    (dofs,) [N m]: the torques that pass one sole's ground-force change to the body.

    The chain is written root -> foot as in `crvc.com_force_through_stance_leg`; a ground
    force F at the point x of the (fixed) foot needs tau_d = -a_d . ((x - o_d) x F) on every
    leg DoF d, the moment balance of the part of the leg below d.
    """
    # The friction force at the centre, then each corner's load: one product for the five,
    # summed in the order the five single products were.
    points = np.vstack([centre_in_world_m, corners_in_world_m])
    forces = np.vstack(
        [horizontal_force_in_world_n, np.asarray(corner_load_changes_n)[:, None] * UP_IN_WORLD]
    )
    per_point = jacobian_transpose_torques_of_points(
        points, forces, dof_axes_in_world, dof_origins_in_world_m, leg_dof_mask
    )
    torques = -per_point[0]
    for point_torques in per_point[1:]:
        torques -= point_torques
    return torques


def sole_forces_as_legs_torques(
    split: SoleForces,
    soles: list[tuple[np.ndarray, np.ndarray]],
    dof_axes_in_world: np.ndarray,
    dof_origins_in_world_m: np.ndarray,
    leg_dof_masks: list[np.ndarray],
) -> list[np.ndarray]:
    """`sole_forces_as_leg_torques` for each stance foot of ``split``, in its order: the
    (corners, centre) of each sole and the DoF mask of its leg, (dofs,) [N m] per leg."""
    return [
        sole_forces_as_leg_torques(
            split.corner_load_changes_n[index],
            split.horizontal_forces_in_world_n[index],
            corners,
            centre,
            dof_axes_in_world,
            dof_origins_in_world_m,
            mask,
        )
        for index, ((corners, centre), mask) in enumerate(zip(soles, leg_dof_masks, strict=True))
    ]
