"""Read and write the Azure Kinect Body Tracking SDK's ``offline_processor`` JSON.

Schema (the SDK sample's output): top level ``joint_names`` (32, SDK order), ``bone_list`` and
``frames[]``; a frame has ``timestamp_usec``, ``frame_id``, ``num_bodies`` and ``bodies[]``; a
body has ``body_id``, ``joint_positions`` (32 x [x, y, z] mm, depth-camera frame) and
``joint_orientations`` (32 x [w, x, y, z], or null/absent for positions-only sources). A null
joint is untracked. The schema carries no confidence and no camera pose.

This module adds one extension key, ``"styleteleop"``, that other readers ignore:
``{"version": 1, "camera": {height_m, pitch_deg, roll_deg}, "body_id": id,
"confidence": [[32 levels] per entry of frames[]]}``, so a file the project wrote reads back
exactly. Places in error messages are ``frames[i]``: the 0-based index into ``frames``.
"""

from __future__ import annotations

import json
import math
import os
import reprlib
import tempfile
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from styleteleop import __version__
from styleteleop.capture.camera import (
    CameraPose,
    camera_orientations_wxyz_to_world_xyzw,
    camera_positions_to_world,
    estimate_camera_pose_from_feet,
    world_orientations_xyzw_to_camera_wxyz,
    world_positions_to_camera,
)
from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import BONES, JOINT_COUNT, JOINT_NAMES, REQUIRED_JOINTS
from styleteleop.errors import InputError

FORMAT = "azure-kinect-json"
EXTENSION_KEY = "styleteleop"
EXTENSION_VERSION = 1
# The camera the writer assumes for a recording that names none (BVH, clips): level, 1.0 m
# above the floor, so written positions are the world positions seen from the world origin.
DEFAULT_WRITE_CAMERA = CameraPose(height_m=1.0, pitch_deg=0.0, roll_deg=0.0)
# The SDK gives no per-joint confidence in this schema; MEDIUM is its usual level for a
# tracked joint.
TRACKED_CONFIDENCE = JointConfidence.MEDIUM

_MM_PER_M = 1000.0
# The SDK's timestamps are uint64 microseconds; a magnitude past 2**63 is no timestamp, and
# keeping within it keeps every difference of two timestamps exact enough in seconds.
MAX_ABS_TIMESTAMP_USEC = 2**63
# The Azure Kinect's deepest depth mode reaches 5.46 m; a joint coordinate beyond 1 km from the
# camera is a corrupt value, not a measurement (and would overflow later squared lengths).
MAX_ABS_COORDINATE_MM = 1e6
_REQUIRED_INDICES = np.array([int(joint) for joint in REQUIRED_JOINTS])


@dataclass(frozen=True)
class _Body:
    """One body of one frame as the file has it (depth-camera frame, SDK units)."""

    positions_in_camera_mm: np.ndarray  # (32, 3), NaN rows untracked
    orientations_in_camera_wxyz: np.ndarray | None  # (32, 4), NaN rows untracked


@dataclass(frozen=True)
class _Frame:
    timestamp_usec: int | float
    bodies: dict[int, _Body]


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _as_finite_float(value: Any) -> float | None:
    """The value as a finite float; None when it is no number, not finite, or an integer too
    large for a float (JSON integers have no size limit)."""
    if not _is_number(value):
        return None
    try:
        number = float(value)
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


def _load_document(path: Path) -> dict[str, Any]:
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError(source, "", "file not found") from None
    except IsADirectoryError:
        raise InputError(source, "", "is a folder, not a file") from None
    except OSError as error:
        raise InputError(source, "", f"cannot read the file: {error.strerror}") from None
    try:
        text = raw.decode("utf-8-sig")  # offline_processor output has no BOM; tolerate one
    except UnicodeDecodeError as error:
        raise InputError(
            source, f"byte {error.start}", "not UTF-8 text (not a JSON file?)"
        ) from None
    if not text.strip():
        raise InputError(source, "", "file is empty")
    try:
        document = json.loads(text)
    except RecursionError:
        raise InputError(source, "", "the JSON is nested too deeply to be this schema") from None
    except json.JSONDecodeError as error:
        truncated = error.pos >= len(text.rstrip())
        problem = "the JSON ends early (truncated file?)" if truncated else "malformed JSON"
        raise InputError(
            source, f"line {error.lineno}, column {error.colno}", f"{problem}: {error.msg}"
        ) from None
    if not isinstance(document, dict):
        raise InputError(
            source, "", f"expected a JSON object at the top, got {type(document).__name__}"
        )
    return document


def _check_top_level(document: dict[str, Any], source: str) -> list[Any]:
    missing = [key for key in ("joint_names", "frames") if key not in document]
    if missing:
        raise InputError(
            source,
            "top level",
            f"missing key(s) {', '.join(missing)}: not an offline_processor file",
        )
    names = document["joint_names"]
    if not isinstance(names, list) or len(names) != JOINT_COUNT:
        count = len(names) if isinstance(names, list) else type(names).__name__
        raise InputError(
            source, "joint_names", f"expected the SDK's {JOINT_COUNT} names, got {count}"
        )
    for index, (name, expected) in enumerate(zip(names, JOINT_NAMES, strict=True)):
        if name != expected:
            raise InputError(
                source,
                f"joint_names[{index}]",
                f"expected {expected!r} (SDK order), got {reprlib.repr(name)}",
            )
    frames = document["frames"]
    if not isinstance(frames, list):
        raise InputError(source, "frames", f"expected a list, got {type(frames).__name__}")
    return frames


def _read_joint_rows(
    rows: Any, width: int, key: str, source: str, place: str, max_abs: float
) -> np.ndarray:
    """(32, width) float rows from a list of 32 entries, each null or ``width`` numbers; null or
    non-finite entries become NaN rows (untracked). A finite number beyond ``max_abs``, or an
    integer too large for a float, is corrupt input."""
    if not isinstance(rows, list):
        raise InputError(source, place, f"{key} must be a list, got {type(rows).__name__}")
    if len(rows) != JOINT_COUNT:
        raise InputError(source, place, f"{key} has {len(rows)} joints, expected {JOINT_COUNT}")
    values = np.full((JOINT_COUNT, width), np.nan)
    for index, row in enumerate(rows):
        if row is None:
            continue
        joint_place = f"{place}, {key}[{index}] ({JOINT_NAMES[index]})"
        if not (isinstance(row, list) and len(row) == width and all(map(_is_number, row))):
            raise InputError(
                source, joint_place, f"expected null or {width} numbers, got {reprlib.repr(row)}"
            )
        try:
            values[index] = [float(number) for number in row]
        except OverflowError:
            raise InputError(
                source, joint_place, f"a number too large: {reprlib.repr(row)}"
            ) from None
        finite = values[index][np.isfinite(values[index])]  # non-finite: untracked, below
        if np.any(np.abs(finite) > max_abs):
            raise InputError(
                source, joint_place, f"a value beyond {max_abs:g} in magnitude: {reprlib.repr(row)}"
            )
    values[~np.isfinite(values).all(axis=1)] = np.nan
    return values


def _read_body(body: Any, source: str, place: str) -> tuple[int, _Body]:
    if not isinstance(body, dict):
        raise InputError(source, place, f"a body must be an object, got {type(body).__name__}")
    body_id = body.get("body_id")
    if not isinstance(body_id, int) or isinstance(body_id, bool):
        raise InputError(source, place, f"body_id must be an integer, got {reprlib.repr(body_id)}")
    place = f"{place} (body_id {body_id})"
    if body.get("joint_positions") is None:
        raise InputError(source, place, "the body has no joint_positions")
    positions_mm = _read_joint_rows(
        body["joint_positions"], 3, "joint_positions", source, place, MAX_ABS_COORDINATE_MM
    )
    orientations = body.get("joint_orientations")
    if orientations is not None:
        # Any finite quaternion is normalised downstream (camera.py), whatever its scale.
        orientations = _read_joint_rows(
            orientations, 4, "joint_orientations", source, place, math.inf
        )
        orientations[np.max(np.abs(orientations), axis=1) == 0.0] = np.nan  # no underflow
        orientations[np.isnan(positions_mm).any(axis=1)] = np.nan
    return body_id, _Body(positions_mm, orientations)


def _read_frames(frames: list[Any], source: str) -> list[_Frame]:
    parsed: list[_Frame] = []
    previous_usec: float | None = None
    for index, frame in enumerate(frames):
        place = f"frames[{index}]"
        if not isinstance(frame, dict):
            raise InputError(
                source, place, f"a frame must be an object, got {type(frame).__name__}"
            )
        timestamp_usec = frame.get("timestamp_usec")
        if not _is_number(timestamp_usec):
            raise InputError(
                source,
                place,
                f"timestamp_usec must be a number, got {reprlib.repr(timestamp_usec)}",
            )
        if not abs(timestamp_usec) < MAX_ABS_TIMESTAMP_USEC:  # also NaN and infinities
            raise InputError(
                source,
                place,
                f"timestamp_usec {reprlib.repr(timestamp_usec)} is not a finite number within "
                "2^63 microseconds",
            )
        if previous_usec is not None and timestamp_usec <= previous_usec:
            problem = "repeats" if timestamp_usec == previous_usec else "goes backwards from"
            raise InputError(
                source,
                place,
                f"timestamp_usec {timestamp_usec} {problem} the previous frame's {previous_usec}",
            )
        if previous_usec is not None and timestamp_usec - previous_usec < 1:
            raise InputError(
                source,
                place,
                f"timestamp_usec {timestamp_usec} is less than the format's 1 microsecond after "
                f"the previous frame's {previous_usec}",
            )
        previous_usec = timestamp_usec
        num_bodies = frame.get("num_bodies")
        if not isinstance(num_bodies, int) or isinstance(num_bodies, bool) or num_bodies < 0:
            raise InputError(
                source, place, f"num_bodies must be a count, got {reprlib.repr(num_bodies)}"
            )
        bodies = frame.get("bodies")
        if num_bodies == 0 and not bodies:
            parsed.append(_Frame(timestamp_usec, {}))  # nobody in view: a legitimate gap
            continue
        if not isinstance(bodies, list) or len(bodies) != num_bodies:
            got = (
                f"{len(bodies)} bodies"
                if isinstance(bodies, list)
                else f"bodies {reprlib.repr(bodies)}"
            )
            raise InputError(
                source, place, f"a frame with no body: num_bodies is {num_bodies} but it has {got}"
            )
        by_id: dict[int, _Body] = {}
        for body_index, body in enumerate(bodies):
            body_id, parsed_body = _read_body(body, source, f"{place}, bodies[{body_index}]")
            if body_id in by_id:
                raise InputError(source, place, f"body_id {body_id} appears twice")
            by_id[body_id] = parsed_body
        parsed.append(_Frame(timestamp_usec, by_id))
    return parsed


def _choose_body(frames: list[_Frame], body_id: int | None, source: str) -> tuple[int, list[int]]:
    """The requested body, else the one present in the most frames (ties: the lowest id)."""
    counts = Counter(body for frame in frames for body in frame.bodies)
    present = sorted(counts)
    if body_id is not None:
        if body_id not in counts:
            listed = ", ".join(map(str, present)) or "none"
            raise InputError(source, "bodies", f"no body_id {body_id}; body ids present: {listed}")
        return body_id, present
    if not counts:
        raise InputError(source, "frames", f"no usable frame: all {len(frames)} frames are empty")
    return min(counts, key=lambda body: (-counts[body], body)), present


def _read_extension(
    document: dict[str, Any], frame_count: int, body_id: int, source: str
) -> tuple[CameraPose | None, np.ndarray | None]:
    """Camera pose and (frames, 32) confidences from the ``styleteleop`` key, when present; the
    confidences only if they are those of ``body_id``."""
    extension = document.get(EXTENSION_KEY)
    if extension is None:
        return None, None
    if not isinstance(extension, dict) or extension.get("version") != EXTENSION_VERSION:
        raise InputError(
            source, EXTENSION_KEY, f"expected an object with version {EXTENSION_VERSION}"
        )
    try:
        camera = CameraPose.from_dict(extension.get("camera"))
    except (TypeError, ValueError) as error:
        raise InputError(source, f"{EXTENSION_KEY}.camera", str(error)) from None
    confidence = extension.get("confidence")
    valid_levels = {int(level) for level in JointConfidence}
    if not isinstance(confidence, list) or len(confidence) != frame_count:
        raise InputError(
            source, f"{EXTENSION_KEY}.confidence", f"expected one list per frame ({frame_count})"
        )
    for index, levels in enumerate(confidence):
        if not (
            isinstance(levels, list)
            and len(levels) == JOINT_COUNT
            and all(isinstance(level, int) and level in valid_levels for level in levels)
        ):
            raise InputError(
                source,
                f"{EXTENSION_KEY}.confidence[{index}]",
                f"expected {JOINT_COUNT} levels among {sorted(valid_levels)}",
            )
    if extension.get("body_id") != body_id:
        return camera, None
    return camera, np.array(confidence, dtype=np.uint8).reshape(frame_count, JOINT_COUNT)


def _extension_operator_height_m(document: dict[str, Any], source: str) -> float | None:
    """The stature the ``styleteleop`` key carries (None: absent, or not known to the writer)."""
    extension = document.get(EXTENSION_KEY)
    value = extension.get("operator_height_m") if isinstance(extension, dict) else None
    if value is None:
        return None
    height_m = _as_finite_float(value)
    if height_m is None or not height_m > 0:
        raise InputError(
            source,
            f"{EXTENSION_KEY}.operator_height_m",
            f"expected a positive finite number, got {reprlib.repr(value)}",
        )
    return height_m


def _sdk_version(document: dict[str, Any], source: str) -> str | None:
    """The ``k4abt_sdk_version`` string (None when absent), kept in the metadata."""
    version = document.get("k4abt_sdk_version")
    if version is not None and not isinstance(version, str):
        raise InputError(
            source, "k4abt_sdk_version", f"expected a string, got {reprlib.repr(version)}"
        )
    return version


def _seconds_from_first(frames: list[_Frame], kept_indices: list[int], source: str) -> np.ndarray:
    """Timestamps [s] of the kept frames from the first, checked still strictly increasing:
    microseconds far from zero can round to one value in seconds."""
    first_usec = frames[kept_indices[0]].timestamp_usec
    timestamps_s = np.array([(frames[i].timestamp_usec - first_usec) / 1e6 for i in kept_indices])
    for previous, index, step_s in zip(
        kept_indices, kept_indices[1:], np.diff(timestamps_s), strict=False
    ):
        if not step_s > 0:
            raise InputError(
                source,
                f"frames[{index}]",
                f"timestamp_usec {frames[index].timestamp_usec} is too close to frames[{previous}]'s "
                f"{frames[previous].timestamp_usec} to tell apart in seconds",
            )
    return timestamps_s


def read_azure_kinect_json(
    path: str | os.PathLike[str],
    *,
    body_id: int | None = None,
    camera: CameraPose | None = None,
) -> Recording:
    """Read one body of an Azure Kinect ``offline_processor`` JSON file into world frames.

    Args:
        path: the JSON file.
        body_id: the body to read; by default the one present in the most frames (ties: the
            lowest id).
        camera: the camera pose; by default the file's ``styleteleop`` extension, else an
            estimate from the feet (`estimate_camera_pose_from_feet`).

    Returns:
        A `Recording` of format ``azure-kinect-json``: timestamps [s] from the first kept
        frame; frames where the body is absent (nobody in view, or only other bodies) or has
        no required joint tracked are left out and counted in ``metadata``.

    Raises:
        InputError: the file is missing, unreadable, not this schema, or has no usable frame.
    """
    path = Path(path)
    source = str(path)
    document = _load_document(path)
    frames = _read_frames(_check_top_level(document, source), source)
    chosen_id, present_ids = _choose_body(frames, body_id, source)
    file_camera, file_confidence = _read_extension(document, len(frames), chosen_id, source)

    kept: list[tuple[int, _Body]] = []
    empty_frames = without_body = without_required = 0
    for index, frame in enumerate(frames):
        body = frame.bodies.get(chosen_id)
        if not frame.bodies:
            empty_frames += 1
        elif body is None:
            without_body += 1
        elif np.isnan(body.positions_in_camera_mm[_REQUIRED_INDICES]).any(axis=1).all():
            without_required += 1
        else:
            kept.append((index, body))
    if not kept:
        raise InputError(
            source,
            "frames",
            f"no usable frame for body_id {chosen_id}: of {len(frames)} frames, {empty_frames} "
            f"empty, {without_body} without this body, {without_required} with no required "
            "joint tracked",
        )

    first_usec = frames[kept[0][0]].timestamp_usec
    timestamps_s = _seconds_from_first(frames, [index for index, _ in kept], source)
    # SDK convention (mm, depth-camera frame) -> project convention (m, Z-up world), here only.
    positions_in_camera_m = np.stack([body.positions_in_camera_mm for _, body in kept]) / _MM_PER_M

    if camera is not None:
        camera_source = "given"
    elif file_camera is not None:
        camera, camera_source = file_camera, "file"
    else:
        try:
            camera = estimate_camera_pose_from_feet(positions_in_camera_m, timestamps_s)
        except ValueError as error:
            raise InputError(
                source,
                "frames",
                f"cannot estimate the camera pose from the feet ({error}); give it explicitly",
            ) from None
        camera_source = "estimated"

    positions_in_world_m = camera_positions_to_world(positions_in_camera_m, camera)
    operator_frames = []
    for (index, body), timestamp_s, positions_m in zip(
        kept, timestamps_s, positions_in_world_m, strict=True
    ):
        tracked = np.isfinite(positions_m).all(axis=1)
        if file_confidence is not None:
            confidence = file_confidence[index]
        else:
            confidence = np.where(tracked, TRACKED_CONFIDENCE, JointConfidence.NONE)
        orientations = None
        if body.orientations_in_camera_wxyz is not None:
            orientations = camera_orientations_wxyz_to_world_xyzw(
                body.orientations_in_camera_wxyz, camera
            )
        operator_frames.append(OperatorFrame(timestamp_s, positions_m, confidence, orientations))

    metadata = {
        "camera": camera.to_dict(),
        "camera_source": camera_source,
        "first_timestamp_usec": first_usec,
        "file_frame_count": len(frames),
        "empty_frame_count": empty_frames,
        "frames_without_body_count": without_body,
        "frames_without_required_joints_count": without_required,
        "k4abt_sdk_version": _sdk_version(document, source),
        "operator_height_m": _extension_operator_height_m(document, source),
    }
    return Recording(
        source=source,
        format=FORMAT,
        frames=tuple(operator_frames),
        body_id=chosen_id,
        body_ids=tuple(present_ids),
        metadata=metadata,
    )


def _rows_or_null(rows: np.ndarray) -> list[list[float] | None]:
    return [row.tolist() if np.isfinite(row).all() else None for row in rows]


def _writer_camera(recording: Recording, camera: CameraPose | None) -> CameraPose:
    if camera is not None:
        return camera
    if "camera" in recording.metadata:
        return CameraPose.from_dict(recording.metadata["camera"])
    return DEFAULT_WRITE_CAMERA


def write_azure_kinect_json(
    recording: Recording, path: str | os.PathLike[str], *, camera: CameraPose | None = None
) -> None:
    """Write a recording as offline_processor JSON, atomically (temporary file + rename).

    Positions go in mm in the depth-camera frame of ``camera`` (default: the recording's
    ``metadata["camera"]``, else `DEFAULT_WRITE_CAMERA`), orientations as ``[w, x, y, z]`` or
    null, untracked joints null. The ``styleteleop`` key keeps the camera and confidences, so
    `read_azure_kinect_json` gives the recording back.

    Raises:
        InputError: the file cannot be written (folder missing, no permission...).
        ValueError: two timestamps closer than the format's microsecond.
    """
    path = Path(path)
    camera = _writer_camera(recording, camera)
    first_usec = recording.metadata.get("first_timestamp_usec", 0)
    body_id = recording.body_id if recording.body_id is not None else 1  # SDK ids start at 1
    timestamps_usec = [first_usec + round(frame.timestamp_s * 1e6) for frame in recording.frames]
    if len(set(timestamps_usec)) != len(timestamps_usec):
        raise ValueError("two frames fall on the same microsecond: the format cannot hold them")

    frames_json = []
    for frame_id, (frame, timestamp_usec) in enumerate(
        zip(recording.frames, timestamps_usec, strict=True)
    ):
        # Project convention (m, Z-up world) -> SDK convention (mm, depth-camera frame).
        positions_mm = world_positions_to_camera(frame.positions_in_world_m, camera) * _MM_PER_M
        orientations = None
        if frame.orientations_in_world_xyzw is not None:
            orientations = _rows_or_null(
                world_orientations_xyzw_to_camera_wxyz(frame.orientations_in_world_xyzw, camera)
            )
        frames_json.append(
            {
                "frame_id": frame_id,
                "num_bodies": 1,
                "timestamp_usec": timestamp_usec,
                "bodies": [
                    {
                        "body_id": body_id,
                        "joint_positions": _rows_or_null(positions_mm),
                        "joint_orientations": orientations,
                    }
                ],
            }
        )
    document = {
        "k4abt_sdk_version": f"styleteleop {__version__}",
        "source_file": recording.source,
        "joint_names": list(JOINT_NAMES),
        "bone_list": [[parent.name, child.name] for parent, child in BONES],
        "frames": frames_json,
        EXTENSION_KEY: {
            "version": EXTENSION_VERSION,
            "camera": camera.to_dict(),
            "body_id": body_id,
            "confidence": [frame.confidence.tolist() for frame in recording.frames],
            # The stature the source knew (a clip's virtual operator), so a replay scales alike.
            "operator_height_m": recording.metadata.get("operator_height_m"),
        },
    }
    _write_atomically(path, json.dumps(document, allow_nan=False))


def _current_umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask


def _write_atomically(path: Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path`` and rename it over ``path``, so a
    failure leaves no half-written file."""
    try:
        descriptor, temporary = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"
        )
    except OSError as error:
        raise InputError(str(path), "", f"cannot write here: {error.strerror}") from None
    try:
        os.chmod(temporary, 0o666 & ~_current_umask())  # mkstemp makes it 0600
        with os.fdopen(descriptor, "w", encoding="utf-8") as file:
            file.write(text)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException as error:
        Path(temporary).unlink(missing_ok=True)
        if isinstance(error, OSError):
            raise InputError(str(path), "", f"cannot write the file: {error.strerror}") from None
        raise
