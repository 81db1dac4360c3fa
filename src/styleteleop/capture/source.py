"""One entry point for every operator source: a file path or ``clip:NAME``.

`load_recording` picks the reader from the spec (``clip:`` prefix, or the file's extension)
and hands it only the options that reader understands.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from styleteleop.capture.frame import Recording
from styleteleop.errors import InputError

CLIP_PREFIX = "clip:"
KINECT_SUFFIXES = (".json",)
BVH_SUFFIXES = (".bvh",)
NOISE_LEVELS = ("default", "none")


@dataclass(frozen=True)
class SourceOptions:
    """How to read a source. Fields that do not apply to a source are ignored by it.

    Attributes:
        body_id: Azure Kinect JSON: the body to follow (default: the one in most frames).
        camera_height_m, camera_pitch_deg, camera_roll_deg: Azure Kinect JSON: the camera
            pose, overriding the estimate from the feet (height given = pose given).
        scale_m_per_unit: BVH: metres per file unit (default: detected from the skeleton).
        up_axis: BVH: ``"y"`` or ``"z"`` (default: detected).
        operator_height_m: clips: the virtual operator's stature.
        capture_rate_hz: clips: the virtual camera's frame rate.
        duration_s: clips: how long to loop (None: one pass); files: keep the first seconds.
        noise: clips: ``"default"`` sensor model or ``"none"``.
        seed: clips: the sensor model's random seed.
    """

    body_id: int | None = None
    camera_height_m: float | None = None
    camera_pitch_deg: float = 0.0
    camera_roll_deg: float = 0.0
    scale_m_per_unit: float | None = None
    up_axis: str | None = None
    operator_height_m: float = 1.75
    capture_rate_hz: float = 16.0
    duration_s: float | None = None
    noise: str = "default"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.noise not in NOISE_LEVELS:
            raise ValueError(f"noise must be one of {NOISE_LEVELS}, got {self.noise!r}")
        if self.up_axis is not None and self.up_axis not in ("y", "z"):
            raise ValueError(f"up_axis must be 'y' or 'z', got {self.up_axis!r}")
        for name in ("operator_height_m", "capture_rate_hz"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ValueError(f"duration_s must be positive, got {self.duration_s}")
        if self.scale_m_per_unit is not None and not self.scale_m_per_unit > 0:
            raise ValueError(f"scale_m_per_unit must be positive, got {self.scale_m_per_unit}")
        if self.camera_height_m is not None and not self.camera_height_m > 0:
            raise ValueError(f"camera_height_m must be positive, got {self.camera_height_m}")


def source_format(spec: str) -> str:
    """The reader a spec goes to: ``deepmimic-clip``, ``azure-kinect-json`` or ``bvh``."""
    if spec.startswith(CLIP_PREFIX):
        return "deepmimic-clip"
    suffix = Path(spec).suffix.lower()
    if suffix in KINECT_SUFFIXES:
        return "azure-kinect-json"
    if suffix in BVH_SUFFIXES:
        return "bvh"
    raise InputError(
        spec, "", "unknown source: expected an Azure Kinect .json file, a .bvh file or clip:NAME"
    )


def load_recording(spec: str, options: SourceOptions | None = None) -> Recording:
    """Read every frame of a source into a `Recording` (InputError on bad input)."""
    options = options or SourceOptions()
    kind = source_format(spec)
    if kind == "deepmimic-clip":
        from styleteleop.capture.deepmimic_clip import read_deepmimic_clip
        from styleteleop.capture.scripted_operators import (
            SCRIPTED_OPERATORS,
            read_scripted_operator,
        )
        from styleteleop.capture.sensor_noise import SensorNoiseConfig

        noise = SensorNoiseConfig() if options.noise == "default" else SensorNoiseConfig.off()
        name = spec[len(CLIP_PREFIX) :]
        reader = read_scripted_operator if name in SCRIPTED_OPERATORS else read_deepmimic_clip
        return reader(
            name,
            operator_height_m=options.operator_height_m,
            capture_rate_hz=options.capture_rate_hz,
            duration_s=options.duration_s,
            noise=noise,
            seed=options.seed,
        )
    path = Path(spec)
    if not path.is_file():
        raise InputError(spec, "", "no such file")
    if kind == "azure-kinect-json":
        from styleteleop.capture.azure_kinect_json import read_azure_kinect_json
        from styleteleop.capture.camera import CameraPose

        camera = None
        if options.camera_height_m is not None:
            camera = CameraPose(
                height_m=options.camera_height_m,
                pitch_deg=options.camera_pitch_deg,
                roll_deg=options.camera_roll_deg,
            )
        recording = read_azure_kinect_json(path, body_id=options.body_id, camera=camera)
    else:
        from styleteleop.capture.bvh import read_bvh

        recording = read_bvh(
            path, scale_m_per_unit=options.scale_m_per_unit, up_axis=options.up_axis
        )
    if options.duration_s is not None:
        recording = first_seconds(recording, options.duration_s)
    return recording


def first_seconds(recording: Recording, duration_s: float) -> Recording:
    """The frames within ``duration_s`` of the first one (a file is never looped)."""
    start_s = recording.frames[0].timestamp_s
    kept = tuple(f for f in recording.frames if f.timestamp_s - start_s <= duration_s + 1e-9)
    return Recording(
        source=recording.source,
        format=recording.format,
        frames=kept,
        body_id=recording.body_id,
        body_ids=recording.body_ids,
        metadata=dict(recording.metadata),
    )
