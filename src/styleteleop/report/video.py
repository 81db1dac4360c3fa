"""An animated GIF of the character beside the operator's skeleton, rendered headless.

Left panel: a kinematic copy of the humanoid in its own DIRECT world (never stepped: the run
is over and the simulated character is not touched), posed at each frame from the recorded
root pose and joint positions, rendered by PyBullet's software TinyRenderer. Right panel: the
operator's 32-joint skeleton (the latest operator frame at that instant, as the controller
saw it) drawn with matplotlib through the same camera matrices. Both cameras look from the
same direction and each follows its own body (character root, operator pelvis).
"""

from __future__ import annotations

import io
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402

from styleteleop.capture.joints import BONES, Joint  # noqa: E402
from styleteleop.errors import InputError  # noqa: E402
from styleteleop.report.run_data import RunData  # noqa: E402
from styleteleop.sim.character import Character  # noqa: E402
from styleteleop.sim.world import World, WorldConfig  # noqa: E402

FALL_COLOUR = (200, 0, 0)
POSE_FIELDS = ("root_position_m", "root_orientation_xyzw", "joint_positions")


@dataclass(frozen=True)
class VideoConfig:
    """Frame rate, panel size and camera of the video."""

    frames_per_s: float = 10.0
    panel_width_px: int = 320
    panel_height_px: int = 240
    camera_distance_m: float = 2.6
    camera_yaw_deg: float = 50.0  # PyBullet's yaw about world Z
    camera_pitch_deg: float = -15.0
    field_of_view_deg: float = 50.0

    def __post_init__(self) -> None:
        if not 0 < self.frames_per_s <= 60:
            raise ValueError(
                f"VideoConfig.frames_per_s must be in (0, 60], got {self.frames_per_s}"
            )
        for name in ("panel_width_px", "panel_height_px"):
            if not 16 <= getattr(self, name) <= 2048:
                raise ValueError(
                    f"VideoConfig.{name} must be in [16, 2048], got {getattr(self, name)}"
                )
        if not self.camera_distance_m > 0:
            raise ValueError(
                f"VideoConfig.camera_distance_m must be > 0, got {self.camera_distance_m}"
            )
        if not 1 <= self.field_of_view_deg <= 150:
            raise ValueError(
                f"VideoConfig.field_of_view_deg must be in [1, 150], got {self.field_of_view_deg}"
            )


def has_character_poses(run: RunData) -> bool:
    """Every tick records the character's pose (root pose and joint positions)."""
    return all(all(field in tick for field in POSE_FIELDS) for tick in run.ticks)


def video_frame_times_s(run: RunData, config: VideoConfig = VideoConfig()) -> np.ndarray:
    """The instants [s] shown: every 1/fps from the first tick, and the last tick (a fall);
    none when the ticks lack the character's pose."""
    if not has_character_poses(run):
        return np.zeros(0)
    first_s, last_s = run.ticks[0]["time_s"], run.ticks[-1]["time_s"]
    times_s = np.arange(first_s, last_s, 1.0 / config.frames_per_s)
    return np.append(times_s, last_s)


def camera_matrices(
    bullet, target_in_world_m: np.ndarray, config: VideoConfig
) -> tuple[list[float], list[float]]:
    """PyBullet's view and projection matrices (column-major 4x4 as 16 floats) of a camera
    looking at ``target_in_world_m`` from the configured direction, Z up."""
    view = bullet.computeViewMatrixFromYawPitchRoll(
        cameraTargetPosition=[float(v) for v in target_in_world_m],
        distance=config.camera_distance_m,
        yaw=config.camera_yaw_deg,
        pitch=config.camera_pitch_deg,
        roll=0.0,
        upAxisIndex=2,
    )
    projection = bullet.computeProjectionMatrixFOV(
        fov=config.field_of_view_deg,
        aspect=config.panel_width_px / config.panel_height_px,
        nearVal=0.05,
        farVal=30.0,
    )
    return list(view), list(projection)


def project_to_pixels(
    points_in_world_m: np.ndarray,
    view: list[float],
    projection: list[float],
    width_px: int,
    height_px: int,
) -> np.ndarray:
    """(n, 2) pixel coordinates (x right, y down) of world points through OpenGL-style
    matrices as PyBullet gives them (column-major); NaN for points behind the camera."""
    # Column-major 16 floats -> row-major 4x4 by transposing.
    clip_from_world = np.reshape(projection, (4, 4)).T @ np.reshape(view, (4, 4)).T
    homogeneous = np.c_[np.asarray(points_in_world_m, dtype=float), np.ones(len(points_in_world_m))]
    clip = homogeneous @ clip_from_world.T
    w = clip[:, 3]
    with np.errstate(invalid="ignore", divide="ignore"):
        ndc = clip[:, :2] / w[:, None]
    ndc[~(w > 0)] = np.nan
    return np.c_[(ndc[:, 0] + 1.0) * 0.5 * width_px, (1.0 - ndc[:, 1]) * 0.5 * height_px]


def _bone_colour(child: Joint) -> str:
    if "LEFT" in child.name:
        return "tab:blue"
    if "RIGHT" in child.name:
        return "tab:red"
    return "black"


class _SkeletonPanel:
    """The operator's skeleton as a matplotlib figure of one panel's size, redrawn per frame."""

    def __init__(self, config: VideoConfig) -> None:
        self.config = config
        width, height = config.panel_width_px, config.panel_height_px
        dpi = 100
        self.figure = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor="white")
        self.axes = self.figure.add_axes((0.0, 0.0, 1.0, 1.0))
        self.axes.set_xlim(0, width)
        self.axes.set_ylim(height, 0)
        self.axes.axis("off")
        self.grid = LineCollection([], colors="0.8", linewidths=0.8)
        self.bones = LineCollection(
            [], colors=[_bone_colour(child) for _, child in BONES], linewidths=2.0
        )
        self.axes.add_collection(self.grid)
        self.axes.add_collection(self.bones)
        self.message = self.axes.text(
            width / 2, height / 2, "", ha="center", va="center", fontsize=9, color="0.4"
        )

    def draw(self, bullet, positions_in_world_m: np.ndarray | None) -> np.ndarray:
        """(H, W, 3) uint8 of the skeleton (None: no operator frame yet, said in words)."""
        config = self.config
        width, height = config.panel_width_px, config.panel_height_px
        if (
            positions_in_world_m is None
            or not np.isfinite(positions_in_world_m[Joint.PELVIS]).all()
        ):
            self.grid.set_segments([])
            self.bones.set_segments([])
            self.message.set_text("no operator frame")
        else:
            pelvis = positions_in_world_m[Joint.PELVIS]
            view, projection = camera_matrices(bullet, pelvis, config)
            self.grid.set_segments(
                _pixel_segments(_floor_grid_in_world_m(pelvis), view, projection, width, height)
            )
            bones = np.array(
                [
                    [positions_in_world_m[parent], positions_in_world_m[child]]
                    for parent, child in BONES
                ]
            )
            segments = project_to_pixels(bones.reshape(-1, 3), view, projection, width, height)
            # A NaN (untracked joint) end leaves its bone undrawn.
            self.bones.set_segments(list(segments.reshape(-1, 2, 2)))
            self.message.set_text("")
        self.figure.canvas.draw()
        return np.asarray(self.figure.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        plt.close(self.figure)


def _floor_grid_in_world_m(centre_in_world_m: np.ndarray, half_extent_m: int = 2) -> np.ndarray:
    """(n, 2, 3) floor lines (z = 0) every metre around the centre's ground point."""
    x0, y0 = np.floor(centre_in_world_m[:2])
    offsets = np.arange(-half_extent_m, half_extent_m + 1)
    lines = []
    for offset in offsets:
        lines.append([[x0 + offset, y0 - half_extent_m, 0], [x0 + offset, y0 + half_extent_m, 0]])
        lines.append([[x0 - half_extent_m, y0 + offset, 0], [x0 + half_extent_m, y0 + offset, 0]])
    return np.array(lines, dtype=float)


def _pixel_segments(segments_in_world_m, view, projection, width_px, height_px) -> list:
    pixels = project_to_pixels(
        segments_in_world_m.reshape(-1, 3), view, projection, width_px, height_px
    )
    return [segment for segment in pixels.reshape(-1, 2, 2) if np.isfinite(segment).all()]


class _CharacterPanel:
    """A never-stepped copy of the humanoid, posed and rendered by TinyRenderer."""

    def __init__(self, config: VideoConfig) -> None:
        self.config = config
        self.world = World(WorldConfig(gravity_m_per_s2=0.0))
        self.body = Character(self.world, (0.0, 0.0, 1.0), fixed_base=True)
        self.root_link = self.body.model.link_index("root")

    def draw(
        self,
        root_position_in_world_m: np.ndarray,
        root_orientation_in_world_xyzw: np.ndarray,
        joint_positions: Mapping[str, np.ndarray],
    ) -> np.ndarray:
        """(H, W, 3) uint8: the character in this pose, its root link COM at the root position
        (the point trajectory.jsonl's root_position_m names)."""
        p, cid, body = self.world.bullet, self.world.client_id, self.body.body_id
        orientation = [float(v) for v in root_orientation_in_world_xyzw]
        p.resetBasePositionAndOrientation(body, [0.0, 0.0, 0.0], orientation, physicsClientId=cid)
        self.body.set_pose(joint_positions)
        root_com = np.array(p.getLinkState(body, self.root_link, physicsClientId=cid)[0])
        base = np.asarray(root_position_in_world_m) - root_com
        p.resetBasePositionAndOrientation(body, base.tolist(), orientation, physicsClientId=cid)
        config = self.config
        view, projection = camera_matrices(p, root_position_in_world_m, config)
        image = p.getCameraImage(
            config.panel_width_px,
            config.panel_height_px,
            view,
            projection,
            shadow=0,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=cid,
        )
        rgba = np.reshape(image[2], (config.panel_height_px, config.panel_width_px, 4))
        return np.asarray(rgba[:, :, :3], dtype=np.uint8)

    def close(self) -> None:
        self.world.close()


def _font(size_px: int) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size_px)
    except (TypeError, OSError):  # an old Pillow or one without FreeType: the bitmap font
        return ImageFont.load_default()


def _tick_pose(run: RunData, index: int) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    tick = run.ticks[index]
    line = index + 1
    try:
        position = np.array(tick["root_position_m"], dtype=float).reshape(3)
        orientation = np.array(tick["root_orientation_xyzw"], dtype=float).reshape(4)
        joints = {
            name: np.array(q, dtype=float).ravel() for name, q in tick["joint_positions"].items()
        }
    except (KeyError, TypeError, ValueError, AttributeError) as error:
        raise InputError(
            str(run.trajectory_path),
            f"line {line}",
            f"no usable character pose (root_position_m, root_orientation_xyzw, "
            f"joint_positions): {error}",
        ) from None
    if not (np.isfinite(position).all() and np.isfinite(orientation).all()):
        raise InputError(str(run.trajectory_path), f"line {line}", "root pose is not finite")
    return position, orientation, joints


def render_video_gif(
    run: RunData,
    *,
    frame_times_s: np.ndarray | None = None,
    config: VideoConfig = VideoConfig(),
    on_frame: Callable[[], None] | None = None,
) -> bytes | None:
    """GIF bytes of the character (left) beside the operator's skeleton (right) at each of
    ``frame_times_s`` (default `video_frame_times_s`), with a time stamp and, from the fall
    on, a red frame and "FALL"; None when there is no instant to show (no times, or ticks
    without the character's pose: `has_character_poses`).

    Raises:
        InputError: a tick without a usable pose (root pose and joint positions).
    """
    times_s = video_frame_times_s(run, config) if frame_times_s is None else frame_times_s
    if len(times_s) == 0 or not has_character_poses(run):
        return None
    tick_times_s = np.array([tick["time_s"] for tick in run.ticks])
    operator = run.operator
    operator_times_s = operator.timestamps_s if operator is not None else np.zeros(0)
    fall_s = run.fall_time_s
    width, height = config.panel_width_px, config.panel_height_px
    font = _font(14)
    character = _CharacterPanel(config)
    skeleton = _SkeletonPanel(config)
    frames = []
    try:
        for time_s in times_s:
            # The latest tick and operator frame at or before this instant (what was seen).
            tick = max(0, int(np.searchsorted(tick_times_s, time_s, side="right")) - 1)
            try:
                left = character.draw(*_tick_pose(run, tick))
            except ValueError as error:  # an unknown joint name or a wrong-sized joint value
                raise InputError(
                    str(run.trajectory_path), f"line {tick + 1}: joint_positions", str(error)
                ) from None
            frame_index = int(np.searchsorted(operator_times_s, time_s, side="right")) - 1
            positions = (
                operator.frames[frame_index].positions_in_world_m if frame_index >= 0 else None
            )
            right = skeleton.draw(character.world.bullet, positions)
            image = Image.fromarray(np.concatenate([left, right], axis=1))
            draw = ImageDraw.Draw(image)
            draw.line([(width, 0), (width, height)], fill=(120, 120, 120), width=1)
            draw.text((6, 4), f"t = {time_s:5.2f} s", fill=(0, 0, 0), font=font)
            draw.text((6, height - 20), "character", fill=(40, 40, 40), font=font)
            draw.text((width + 6, height - 20), "operator", fill=(40, 40, 40), font=font)
            if fall_s is not None and time_s >= fall_s - 1e-9:
                draw.rectangle([(0, 0), (2 * width - 1, height - 1)], outline=FALL_COLOUR, width=4)
                draw.text((width - 110, 4), f"FALL {fall_s:.2f} s", fill=FALL_COLOUR, font=font)
            # Fast octree palette per frame: Pillow's default (median cut) is ~3x slower here.
            frames.append(image.quantize(colors=128, method=Image.Quantize.FASTOCTREE))
            if on_frame is not None:
                on_frame()
    finally:
        character.close()
        skeleton.close()
    buffer = io.BytesIO()
    frames[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=int(round(1000.0 / config.frames_per_s)),
        loop=0,
    )
    return buffer.getvalue()
