"""The micro-cuboid volume method of section 4.2 (eq 3-5) and the point clouds it runs on.

A front and a back depth camera each see one surface of the body. Both clouds are resampled
on one grid in the body's coronal plane (cells ``cell_size_m`` square, lateral x vertical);
each cell with a front and a back point is a micro cuboid: cross-section from its grid
neighbours (eq 4), height the body thickness along the sagittal axis (eq 3). Cells are
assigned to the link whose segment (between its two Kinect joints) is nearest to the cell's
mid-thickness point, giving per-link volumes.

Body frame (one per measurement, from the operator frame): origin at PELVIS, ``up`` = world
Z, ``left`` = from the right hip to the left hip in the horizontal plane, ``forward`` =
``left x up``. Coordinates in it are ``(forward, left, up)`` [m].

The virtual operator has no depth camera: `virtual_depth_camera_clouds` ray-casts the grid
from a camera in front and one behind against capsules around its link segments. The rays are
orthographic (along ``forward``): an idealised camera that sees every point of its side, as a
far camera nearly does; a real, perspective camera also sees the flanks at a slant, which this
method (like the paper's) ignores. Measure in a pose where the limbs do not hide the trunk
(arms abducted, legs apart): a ray through an arm and the trunk counts the gap between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from styleteleop.body.links import LINK_DISTAL_JOINTS, LINK_NAMES, LINK_PROXIMAL_JOINTS
from styleteleop.capture.frame import OperatorFrame
from styleteleop.capture.joints import Joint


@dataclass(frozen=True)
class BodyAxes:
    """The body frame of a measurement.

    Attributes:
        origin_in_world_m: (3,) PELVIS position [m].
        rotation_body_to_world: (3, 3) columns are ``forward``, ``left``, ``up`` in the world.
    """

    origin_in_world_m: np.ndarray
    rotation_body_to_world: np.ndarray

    @classmethod
    def from_frame(cls, frame: OperatorFrame) -> BodyAxes:
        up = np.array([0.0, 0.0, 1.0])
        left = frame.position(Joint.HIP_LEFT) - frame.position(Joint.HIP_RIGHT)
        left = left - left.dot(up) * up
        norm = np.linalg.norm(left)
        if not (np.isfinite(norm) and norm > 1e-6):
            raise ValueError("the hips must be tracked and apart to define the body frame")
        left /= norm
        forward = np.cross(left, up)
        return cls(frame.position(Joint.PELVIS).copy(), np.stack([forward, left, up], axis=1))

    def to_body(self, points_in_world_m: np.ndarray) -> np.ndarray:
        return (
            np.asarray(points_in_world_m) - self.origin_in_world_m
        ) @ self.rotation_body_to_world

    def to_world(self, points_in_body_m: np.ndarray) -> np.ndarray:
        return np.asarray(points_in_body_m) @ self.rotation_body_to_world.T + self.origin_in_world_m


@dataclass(frozen=True)
class CoronalDepthGrid:
    """Front and back surfaces on a grid in the coronal plane, in the body frame.

    Attributes:
        lateral_m: (rows, cols) ``left`` coordinate [m] of each grid point.
        vertical_m: (rows, cols) ``up`` coordinate [m] of each grid point.
        front_forward_m: (rows, cols) ``forward`` coordinate [m] of the front surface
            (NaN where the front camera saw nothing).
        back_forward_m: (rows, cols) same for the back surface.
    """

    lateral_m: np.ndarray
    vertical_m: np.ndarray
    front_forward_m: np.ndarray
    back_forward_m: np.ndarray


def body_thickness_m(front_points_m: np.ndarray, back_points_m: np.ndarray) -> np.ndarray:
    """Eq 3, ``t_pc = |p_cf - p_cb|``: distance [m] between matched front and back points
    (arrays (..., 3)); NaN where either is missing."""
    return np.linalg.norm(np.asarray(front_points_m) - np.asarray(back_points_m), axis=-1)


def _forward_difference(coordinates: np.ndarray, axis: int) -> np.ndarray:
    # Eq 4 takes the step to the (x+1) or (y+1) neighbour; the last row or column has none
    # and reuses its predecessor's step (exact on the regular grids used here).
    steps = np.diff(coordinates, axis=axis)
    last = np.take(steps, [-1], axis=axis)
    return np.abs(np.concatenate([steps, last], axis=axis))


def micro_cuboid_volumes_m3(
    lateral_m: np.ndarray, vertical_m: np.ndarray, thickness_m: np.ndarray
) -> np.ndarray:
    """Eq 4, ``v_cub = (p_{x+1,y}.x - p_{x,y}.x) (p_{x,y+1}.y - p_{x,y}.y) t_pc`` per grid
    point [m^3]; NaN thickness (no body) gives 0. Arrays (rows, cols); columns run along
    ``lateral_m``, rows along ``vertical_m``."""
    width_m = _forward_difference(lateral_m, axis=1)
    height_m = _forward_difference(vertical_m, axis=0)
    return np.nan_to_num(width_m * height_m * thickness_m, nan=0.0)


def total_volume_m3(cuboid_volumes_m3: np.ndarray) -> float:
    """Eq 5, ``v_total = sum_{x,y} v_cub_{x,y}`` [m^3]."""
    return float(np.sum(cuboid_volumes_m3))


def grid_cuboid_volumes_m3(grid: CoronalDepthGrid) -> np.ndarray:
    """Eq 3 then eq 4 on a depth grid: (rows, cols) micro-cuboid volumes [m^3]."""
    front = np.stack([grid.front_forward_m, grid.lateral_m, grid.vertical_m], axis=-1)
    back = np.stack([grid.back_forward_m, grid.lateral_m, grid.vertical_m], axis=-1)
    thickness_m = body_thickness_m(front, back)
    # A cell where the surfaces cross (noise) holds no body.
    thickness_m = np.where(grid.front_forward_m >= grid.back_forward_m, thickness_m, np.nan)
    return micro_cuboid_volumes_m3(grid.lateral_m, grid.vertical_m, thickness_m)


def grid_from_point_clouds(
    front_points_in_world_m: np.ndarray,
    back_points_in_world_m: np.ndarray,
    axes: BodyAxes,
    cell_size_m: float = 0.01,
) -> CoronalDepthGrid:
    """Resample two unorganised clouds (N, 3) on one coronal grid of ``cell_size_m`` cells.

    In each cell the front surface is the most forward front point, the back surface the most
    backward back point (what each camera sees first).
    """
    if not cell_size_m > 0:
        raise ValueError(f"cell_size_m must be > 0, got {cell_size_m}")
    front = axes.to_body(np.asarray(front_points_in_world_m, dtype=np.float64).reshape(-1, 3))
    back = axes.to_body(np.asarray(back_points_in_world_m, dtype=np.float64).reshape(-1, 3))
    front = front[np.isfinite(front).all(axis=1)]
    back = back[np.isfinite(back).all(axis=1)]
    both = np.concatenate([front, back])
    if len(front) == 0 or len(back) == 0:
        raise ValueError("both the front and the back cloud need points")
    low = np.floor(both[:, 1:].min(axis=0) / cell_size_m).astype(int)
    high = np.floor(both[:, 1:].max(axis=0) / cell_size_m).astype(int)
    cols, rows = high - low + 1

    def surface(points: np.ndarray, reduce: np.ufunc, empty: float) -> np.ndarray:
        cell = np.floor(points[:, 1:] / cell_size_m).astype(int) - low
        flat = cell[:, 1] * cols + cell[:, 0]
        depth = np.full(rows * cols, empty)
        reduce.at(depth, flat, points[:, 0])
        depth[depth == empty] = np.nan
        return depth.reshape(rows, cols)

    lateral_m, vertical_m = np.meshgrid(
        (np.arange(cols) + low[0] + 0.5) * cell_size_m,
        (np.arange(rows) + low[1] + 0.5) * cell_size_m,
    )
    return CoronalDepthGrid(
        lateral_m=lateral_m,
        vertical_m=vertical_m,
        front_forward_m=surface(front, np.maximum, -np.inf),
        back_forward_m=surface(back, np.minimum, np.inf),
    )


_POINT_BLOCK = 512  # grid points per block of the link segmentation (`link_volumes_m3`)


def _distance_to_segments_m(points: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(N, L) distance [m] from each point (N, 3) to each segment (L, 3)-(L, 3)."""
    axis = ends - starts
    length_sq = np.maximum(np.sum(axis**2, axis=1), 1e-12)
    relative = points[:, None, :] - starts[None, :, :]
    along = np.clip(_sum_over_xyz(relative * axis[None]) / length_sq, 0.0, 1.0)
    closest = starts[None] + along[..., None] * axis[None]
    offset = points[:, None, :] - closest
    return np.sqrt(_sum_over_xyz(offset * offset))  # np.linalg.norm(offset, axis=2)


def _sum_over_xyz(values: np.ndarray) -> np.ndarray:
    """``np.sum(values, axis=-1)`` of (..., 3) values: NumPy's additions in its order,
    (x + y) + z, without its reduction along a length-3 axis (10x slower on (N, L, 3))."""
    return (values[..., 0] + values[..., 1]) + values[..., 2]


def _link_ends_in_body_m(frame: OperatorFrame, axes: BodyAxes) -> tuple[np.ndarray, np.ndarray]:
    positions = frame.positions_in_world_m
    proximal, distal = positions[LINK_PROXIMAL_JOINTS], positions[LINK_DISTAL_JOINTS]
    # An untracked hand collapses to its wrist (see links.link_com_points_in_world_m).
    distal = np.where(np.isfinite(distal), distal, proximal)
    return axes.to_body(proximal), axes.to_body(distal)


def link_volumes_m3(
    grid: CoronalDepthGrid, frame: OperatorFrame, axes: BodyAxes
) -> dict[str, float]:
    """Per-link volume [m^3]: the eq 4 cuboids of the cells nearest to each link's segment,
    summed as in eq 5."""
    volumes_m3 = grid_cuboid_volumes_m3(grid)
    body = volumes_m3 > 0
    mid_m = np.stack(
        [
            0.5 * (grid.front_forward_m[body] + grid.back_forward_m[body]),
            grid.lateral_m[body],
            grid.vertical_m[body],
        ],
        axis=1,
    )
    starts, ends = _link_ends_in_body_m(frame, axes)
    # In blocks of points: each block's (points, links, 3) temporaries stay in the CPU cache
    # (the whole grid's, ~2.4 MB each, took twice as long); a point's nearest link is its own.
    blocks = np.array_split(mid_m, max(1, math.ceil(len(mid_m) / _POINT_BLOCK)))
    nearest = np.concatenate(
        [np.argmin(_distance_to_segments_m(block, starts, ends), axis=1) for block in blocks]
    )
    per_link = np.bincount(nearest, weights=volumes_m3[body], minlength=len(LINK_NAMES))
    return dict(zip(LINK_NAMES, per_link.tolist(), strict=True))


def _ray_capsule_interval(
    lateral_m: np.ndarray,
    vertical_m: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    radius_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Entry and exit ``forward`` coordinates of rays along ``forward`` through (lateral,
    vertical) with one capsule (body frame); NaN where a ray misses. A capsule is convex, so
    its chord is the hull of the chords of its two end spheres and its finite cylinder."""
    entries, exits = [], []
    for centre in (start, end):
        radial_sq = radius_m**2 - (lateral_m - centre[1]) ** 2 - (vertical_m - centre[2]) ** 2
        half = np.sqrt(np.where(radial_sq >= 0, radial_sq, np.nan))
        entries.append(centre[0] - half)
        exits.append(centre[0] + half)
    length_m = np.linalg.norm(end - start)
    if length_m > 1e-9:
        w = (end - start) / length_m
        c1, c2 = lateral_m - start[1], vertical_m - start[2]
        h = c1 * w[1] + c2 * w[2]
        a = 1.0 - w[0] ** 2  # g = forward - start_forward; m.w = g w_f + h
        if a > 1e-9:
            b = -2.0 * w[0] * h
            c = c1**2 + c2**2 - h**2 - radius_m**2
            disc = b**2 - 4 * a * c
            root = np.sqrt(np.where(disc >= 0, disc, np.nan))
            g_low, g_high = (-b - root) / (2 * a), (-b + root) / (2 * a)
            if abs(w[0]) > 1e-12:  # the cylinder's slab 0 <= m.w <= L along the ray
                slab = np.sort(np.stack([(0.0 - h) / w[0], (length_m - h) / w[0]]), axis=0)
                g_low, g_high = np.maximum(g_low, slab[0]), np.minimum(g_high, slab[1])
            else:
                inside = (h >= 0) & (h <= length_m)
                g_low, g_high = np.where(inside, g_low, np.nan), np.where(inside, g_high, np.nan)
            valid = g_low <= g_high
            entries.append(np.where(valid, start[0] + g_low, np.nan))
            exits.append(np.where(valid, start[0] + g_high, np.nan))
    return np.fmin.reduce(entries), np.fmax.reduce(exits)


def _ray_capsule_interval_on_grid(
    lateral_m: np.ndarray,
    vertical_m: np.ndarray,
    start: np.ndarray,
    end: np.ndarray,
    radius_m: float,
    cell_size_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """`_ray_capsule_interval` on a (rows, cols) meshgrid, cast only on the block of rays
    that can meet the capsule (its bounding box, one cell wider): every other ray misses
    (NaN). The same values, cell by cell, for a fraction of the rays (a limb covers a few
    percent of the body's grid; casting all of them cost ~20 ms in the first control tick)."""
    low = np.minimum(start, end) - radius_m - cell_size_m
    high = np.maximum(start, end) + radius_m + cell_size_m
    columns = (lateral_m[0] >= low[1]) & (lateral_m[0] <= high[1])
    rows = (vertical_m[:, 0] >= low[2]) & (vertical_m[:, 0] <= high[2])
    block = np.ix_(rows, columns)
    entry, exit_ = np.full(lateral_m.shape, np.nan), np.full(lateral_m.shape, np.nan)
    entry[block], exit_[block] = _ray_capsule_interval(
        lateral_m[block], vertical_m[block], start, end, radius_m
    )
    return entry, exit_


def virtual_depth_camera_clouds(
    frame: OperatorFrame,
    link_radii_m: dict[str, float],
    cell_size_m: float = 0.01,
) -> tuple[np.ndarray, np.ndarray]:
    """What a depth camera in front and one behind see of a body made of capsules.

    Args:
        frame: the joint positions (a pose with limbs clear of the trunk, see module doc).
        link_radii_m: capsule radius [m] around each link's segment, by link name; links
            absent from the mapping are not drawn.
        cell_size_m: ray spacing [m] in the coronal plane.

    Returns:
        (front_points_in_world_m, back_points_in_world_m), each (N, 3).
    """
    unknown = sorted(set(link_radii_m) - set(LINK_NAMES))
    if unknown:
        raise ValueError(f"unknown links {unknown}; valid names: {', '.join(LINK_NAMES)}")
    axes = BodyAxes.from_frame(frame)
    starts, ends = _link_ends_in_body_m(frame, axes)
    index = {name: i for i, name in enumerate(LINK_NAMES)}
    drawn = [(index[name], radius) for name, radius in link_radii_m.items() if radius > 0]
    low = np.min([np.minimum(starts[i], ends[i]) - r for i, r in drawn], axis=0)
    high = np.max([np.maximum(starts[i], ends[i]) + r for i, r in drawn], axis=0)
    lateral_m, vertical_m = np.meshgrid(
        np.arange(np.floor(low[1] / cell_size_m), np.ceil(high[1] / cell_size_m)) * cell_size_m
        + 0.5 * cell_size_m,
        np.arange(np.floor(low[2] / cell_size_m), np.ceil(high[2] / cell_size_m)) * cell_size_m
        + 0.5 * cell_size_m,
    )
    intervals = [
        _ray_capsule_interval_on_grid(lateral_m, vertical_m, starts[i], ends[i], r, cell_size_m)
        for i, r in drawn
    ]
    back_m = np.fmin.reduce([entry for entry, _ in intervals])
    front_m = np.fmax.reduce([exit_ for _, exit_ in intervals])
    hit = np.isfinite(front_m) & np.isfinite(back_m)

    def cloud(depth_m: np.ndarray) -> np.ndarray:
        body = np.stack([depth_m[hit], lateral_m[hit], vertical_m[hit]], axis=1)
        return axes.to_world(body)

    return cloud(front_m), cloud(back_m)
