"""BVH (Biovision Hierarchy) motion capture reader: any common skeleton -> Azure Kinect joints.

Why a small parser of our own and not a library: of the maintained BVH packages on PyPI,
``bvhio`` 1.5.4 parses the four shared development files (including Bandai's position channels
on every joint) but reports malformed input with wrong line numbers (an OFFSET with two values
on line 4 is "line 2") or a bare ``IndexError`` (a motion line one value short), keeps one
pyglm object per joint per frame instead of arrays, and brings two dependencies (pyglm,
spatial-transform); ``bvh`` 0.3 (2017, unmaintained) only tokenises and has no forward
kinematics. The format is small; this module parses it in one pass with line numbers for every
error, and runs forward kinematics for all frames at once with NumPy and scipy.

Conventions handled here, once:
- Lengths: file units times ``scale_m_per_unit`` (detected from the skeleton's size, see
  `detect_scale_m_per_unit`, or given).
- Axes: BVH files are Y-up (most) or Z-up. A Y-up file is turned into the project's Z-up world
  by the proper rotation of +90 deg about X: file (x, y, z) -> world (x, -z, y).
- Rotation channels: BVH lists them in the order they compose, intrinsically: channels
  ``Zrotation Xrotation Yrotation`` mean ``R = Rz(a) Rx(b) Ry(c)``, applied to column vectors,
  which is scipy's ``from_euler("ZXY", [a, b, c])`` (upper case = intrinsic). Degrees.
- Position channels, on any joint, replace that axis of the joint's OFFSET (Bandai: every joint
  has six channels; the root's channels are its trajectory).
- Floor: kept as in the file; the lowest foot height over the clip is in the metadata.

Joint mapping: `styleteleop.capture.bvh_skeletons`.
"""

from __future__ import annotations

import math
import re
import reprlib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from styleteleop.capture.bvh_skeletons import JointMapping, map_skeleton
from styleteleop.capture.frame import JointConfidence, OperatorFrame, Recording
from styleteleop.capture.joints import JOINT_COUNT, REQUIRED_JOINTS, Joint
from styleteleop.conventions import Y_UP_TO_Z_UP
from styleteleop.errors import InputError

CHANNEL_NAMES: dict[str, str] = {
    f"{axis}{kind}".lower(): f"{axis}{kind}" for axis in "XYZ" for kind in ("position", "rotation")
}

# Candidate length units [m per file unit]. CMU's ASF ``length 0.45`` makes one unit
# 1/0.45 inch; cgspeed's BVH conversions keep it.
LENGTH_UNITS_M: dict[str, float] = {
    "m": 1.0,
    "cm": 0.01,
    "mm": 0.001,
    "inch": 0.0254,
    "cmu": 0.0254 / 0.45,
    "ft": 0.3048,
}
TYPICAL_STATURE_M = 1.7
# Human skeletons nest about 15 joints deep (root, spine, arm, hand, three finger bones); a
# deeper chain is not a body, and the recursive parser must not exhaust Python's stack.
MAX_JOINT_DEPTH = 64
# A length (OFFSET, position channel) beyond 1e9 file units is 1000 km even in millimetres:
# corrupt, and large enough to overflow forward kinematics.
MAX_ABS_LENGTH_UNITS = 1e9
# No capture volume is a kilometre wide: a joint that far from the origin is corrupt data.
MAX_ABS_POSITION_M = 1e3
# A frame time under a microsecond (a 1 MHz capture) is no motion capture.
MIN_FRAME_TIME_S = 1e-6
_COUNT = re.compile(r"[0-9]+")  # ASCII digits: str.isdigit() also takes "²", which int() refuses
# Drillis & Contini body proportions: thigh 0.245 + shank 0.246 of stature.
LEG_LENGTH_PER_STATURE = 0.491

# Y-up file -> Z-up world: +90 deg about X takes file +Y to world +Z (and file +Z to world -Y).
_FILE_TO_WORLD: dict[str, Rotation] = {
    "y": Y_UP_TO_Z_UP,
    "z": Rotation.identity(),
}


@dataclass(frozen=True)
class BvhJoint:
    """One joint of a BVH hierarchy, as written.

    Attributes:
        name: the joint's name in the file.
        parent: index of the parent joint, None for the root.
        offset_in_parent: (3,) OFFSET [file units] in the parent joint's frame, file axes.
        channels: channel names (``Xposition``...``Zrotation``) in file order.
        first_channel: column of this joint's first channel in a motion line.
        end_site_offset: (3,) End Site OFFSET [file units] in this joint's frame, or None.
        line: line number of the joint's ROOT/JOINT statement.
    """

    name: str
    parent: int | None
    offset_in_parent: np.ndarray
    channels: tuple[str, ...]
    first_channel: int
    end_site_offset: np.ndarray | None
    line: int


@dataclass(frozen=True)
class BvhClip:
    """A parsed BVH file.

    Attributes:
        source: the file it came from.
        joints: joints in file order (every parent before its children).
        frame_time_s: time between frames [s].
        motion: (frames, channels) channel values as written [file units, degrees].
        root_line, motion_line: line numbers of the ROOT and MOTION statements.
        first_frame_line: line number of the first motion line (frame 0).
    """

    source: str
    joints: tuple[BvhJoint, ...]
    frame_time_s: float
    motion: np.ndarray
    root_line: int
    motion_line: int
    first_frame_line: int


@dataclass(frozen=True)
class BvhPose:
    """Forward kinematics of every BVH joint over frames, in the file's axes and units.

    Attributes:
        positions: (frames, joints, 3) joint positions [file units].
        orientations_xyzw: (frames, joints, 4) joint frame orientations in the file's world.
        end_site_positions: (frames, joints, 3) End Site positions, NaN for joints without one.
    """

    positions: np.ndarray
    orientations_xyzw: np.ndarray
    end_site_positions: np.ndarray


class _Lines:
    """Non-blank lines of the hierarchy as (line number, tokens), with a cursor."""

    def __init__(self, text_lines: Sequence[str], source: str) -> None:
        self.source = source
        self.items = [
            (number, line.split())
            for number, line in enumerate(text_lines, start=1)
            if line.strip()
        ]
        self.position = 0
        self.last_line = len(text_lines)

    def next(self, inside: str) -> tuple[int, list[str]]:
        if self.position >= len(self.items):
            raise InputError(self.source, f"line {self.last_line}", f"the hierarchy ends {inside}")
        item = self.items[self.position]
        self.position += 1
        return item

    def error(self, line: int, problem: str) -> InputError:
        return InputError(self.source, f"line {line}", problem)


def _parse_numbers(lines: _Lines, line: int, tokens: Sequence[str], what: str) -> np.ndarray:
    try:
        values = np.array([float(token) for token in tokens])
    except ValueError:
        raise lines.error(
            line, f"{what} needs numbers, got {reprlib.repr(' '.join(tokens))}"
        ) from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise lines.error(
            line, f"{what} needs 3 finite numbers, got {reprlib.repr(' '.join(tokens))}"
        )
    if np.any(np.abs(values) > MAX_ABS_LENGTH_UNITS):
        raise lines.error(line, f"{what} has a value beyond {MAX_ABS_LENGTH_UNITS:g} units")
    return values


def _parse_channels(lines: _Lines, line: int, tokens: Sequence[str]) -> tuple[str, ...]:
    if not tokens or not _COUNT.fullmatch(tokens[0]):
        raise lines.error(line, "CHANNELS needs a count then the channel names")
    count, names = int(tokens[0]), tokens[1:]
    if len(names) != count:
        raise lines.error(line, f"CHANNELS says {count} channels but names {len(names)}")
    channels = []
    for name in names:
        if name.lower() not in CHANNEL_NAMES:
            valid = ", ".join(CHANNEL_NAMES.values())
            raise lines.error(line, f"unknown channel {reprlib.repr(name)} (valid: {valid})")
        channels.append(CHANNEL_NAMES[name.lower()])
    if len(set(channels)) != len(channels):
        raise lines.error(line, f"CHANNELS lists a channel twice: {reprlib.repr(' '.join(names))}")
    return tuple(channels)


def _expect_open_brace(lines: _Lines, tokens: list[str], what: str) -> None:
    """Consume the '{' that opens `what`: at the end of its own line or on the next line."""
    if tokens and tokens[-1] == "{":
        tokens.pop()
        return
    line, brace = lines.next(f"before the '{{' of {what}")
    if brace != ["{"]:
        raise lines.error(
            line, f"expected '{{' to open {what}, got {reprlib.repr(' '.join(brace))}"
        )


def _parse_end_site(lines: _Lines, tokens: list[str], owner: str) -> np.ndarray:
    what = f"the End Site of {reprlib.repr(owner)}"
    _expect_open_brace(lines, tokens, what)
    offset_line, offset_tokens = lines.next(f"inside {what}")
    if offset_tokens[0].upper() != "OFFSET":
        raise lines.error(
            offset_line, f"expected OFFSET in {what}, got {reprlib.repr(offset_tokens[0])}"
        )
    offset = _parse_numbers(lines, offset_line, offset_tokens[1:], "OFFSET")
    close_line, close = lines.next(f"inside {what} (missing '}}')")
    if close != ["}"]:
        raise lines.error(
            close_line, f"expected '}}' to close {what}, got {reprlib.repr(' '.join(close))}"
        )
    return offset


def _parse_joint(
    lines: _Lines,
    line: int,
    tokens: list[str],
    parent: int | None,
    joints: list[BvhJoint],
    next_channel: int,
    depth: int = 0,
) -> int:
    """Parse one ROOT/JOINT block (header `tokens` on `line`, `depth` joints below the root)
    and its children into `joints`.

    Returns the motion column after the last channel of this block.
    """
    if depth > MAX_JOINT_DEPTH:
        raise lines.error(line, f"joints nested more than {MAX_JOINT_DEPTH} deep: not a skeleton")
    name_tokens = tokens[1:]
    brace = ["{"] if name_tokens and name_tokens[-1] == "{" else []
    name_tokens = name_tokens[: len(name_tokens) - len(brace)]
    if not name_tokens:
        raise lines.error(line, f"{tokens[0].upper()} without a name")
    name = " ".join(name_tokens)
    _expect_open_brace(lines, brace, f"joint {reprlib.repr(name)}")
    offset: np.ndarray | None = None
    channels: tuple[str, ...] = ()
    end_site: np.ndarray | None = None
    index: int | None = None
    inside = f"inside joint {reprlib.repr(name)} (missing '}}')"
    while True:
        item_line, item = lines.next(inside)
        word = item[0].upper()
        if word in ("OFFSET", "CHANNELS"):
            if index is not None:
                raise lines.error(
                    item_line, f"{word} of joint {reprlib.repr(name)} after its children"
                )
            if word == "OFFSET":
                offset = _parse_numbers(lines, item_line, item[1:], "OFFSET")
            else:
                channels = _parse_channels(lines, item_line, item[1:])
            continue
        if index is None:
            # The joint's channels precede its children's in a motion line: register it now.
            if offset is None:
                raise lines.error(line, f"joint {reprlib.repr(name)} has no OFFSET")
            index = len(joints)
            joints.append(BvhJoint(name, parent, offset, channels, next_channel, None, line))
            next_channel += len(channels)
        if word == "}":
            if len(item) != 1:
                raise lines.error(
                    item_line, f"unexpected {reprlib.repr(' '.join(item[1:]))} after '}}'"
                )
            break
        if word == "JOINT":
            next_channel = _parse_joint(
                lines, item_line, item, index, joints, next_channel, depth + 1
            )
        elif word == "END" and len(item) >= 2 and item[1].upper() == "SITE":
            if end_site is not None:
                raise lines.error(item_line, f"joint {reprlib.repr(name)} has a second End Site")
            end_site = _parse_end_site(lines, item[2:], name)
        else:
            raise lines.error(
                item_line, f"unexpected {reprlib.repr(item[0])} in joint {reprlib.repr(name)}"
            )
    if end_site is not None:
        joints[index] = replace(joints[index], end_site_offset=end_site)
    return next_channel


_FRAMES = re.compile(r"^\s*frames\s*:\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME = re.compile(r"^\s*frame\s+time\s*:\s*(\S*)\s*$", re.IGNORECASE)


def _is_finite_number(token: str) -> bool:
    try:
        return math.isfinite(float(token))
    except ValueError:
        return False


def _motion_values(source: str, rows: list[list[str]], first_line: int) -> np.ndarray:
    """(frames, channels) values of the motion lines (the first on line `first_line`, all of
    the same length); InputError at the first token that is no finite number."""
    values = []
    for number, row in enumerate(rows, start=first_line):
        try:
            parsed = [float(token) for token in row]
        except ValueError:
            parsed = []
        if len(parsed) != len(row) or not all(map(math.isfinite, parsed)):
            bad = next(token for token in row if not _is_finite_number(token))
            raise InputError(
                source, f"line {number}", f"{reprlib.repr(bad)} is not a finite number"
            )
        values.append(parsed)
    return np.array(values, dtype=np.float64)


def _parse_motion(
    source: str, text_lines: Sequence[str], motion_index: int, channel_count: int
) -> tuple[float, np.ndarray, int]:
    """Parse the lines after MOTION: Frames, Frame Time, one line of values per frame.

    Returns the frame time [s], the (frames, channels) values and the line number of the first
    motion line.
    """
    header = [i for i in range(motion_index + 1, len(text_lines)) if text_lines[i].strip()][:2]
    if len(header) < 2:
        raise InputError(
            source, f"line {motion_index + 1}", "MOTION needs 'Frames:' and 'Frame Time:' lines"
        )
    frames_match = _FRAMES.match(text_lines[header[0]])
    if frames_match is None or not _COUNT.fullmatch(frames_match.group(1)):
        raise InputError(source, f"line {header[0] + 1}", "expected 'Frames: <count>'")
    frame_count = int(frames_match.group(1))
    if frame_count == 0:
        raise InputError(source, f"line {header[0] + 1}", "the file has no frames (Frames: 0)")
    time_match = _FRAME_TIME.match(text_lines[header[1]])
    try:
        frame_time_s = float(time_match.group(1)) if time_match else float("nan")
    except ValueError:
        frame_time_s = float("nan")
    if not (np.isfinite(frame_time_s) and frame_time_s > 0):
        raise InputError(
            source, f"line {header[1] + 1}", "expected 'Frame Time: <seconds>', a positive number"
        )
    if frame_time_s < MIN_FRAME_TIME_S:
        raise InputError(
            source,
            f"line {header[1] + 1}",
            f"Frame Time {frame_time_s:g} s is under {MIN_FRAME_TIME_S:g} s: not a capture rate",
        )
    if not math.isfinite(frame_time_s * frame_count):
        raise InputError(
            source,
            f"line {header[1] + 1}",
            f"Frame Time {frame_time_s:g} s times {frame_count} frames is no finite duration",
        )
    first = header[1] + 1
    last = len(text_lines)
    while last > first and not text_lines[last - 1].strip():
        last -= 1
    rows = [line.split() for line in text_lines[first:last]]
    if len(rows) != frame_count:
        raise InputError(
            source,
            f"line {header[0] + 1}",
            f"Frames says {frame_count} but {len(rows)} motion lines follow "
            f"(lines {first + 1}-{last})",
        )
    for number, row in enumerate(rows, start=first + 1):
        if len(row) != channel_count:
            raise InputError(
                source, f"line {number}", f"expected {channel_count} values, got {len(row)}"
            )
    return frame_time_s, _motion_values(source, rows, first + 1), first + 1


def _check_position_channels(
    source: str, joints: Sequence[BvhJoint], motion: np.ndarray, first_frame_line: int
) -> None:
    """Position channels replace OFFSETs: the same bound on lengths applies to them."""
    columns = [
        joint.first_channel + column
        for joint in joints
        for column, channel in enumerate(joint.channels)
        if channel.endswith("position")
    ]
    too_far = np.abs(motion[:, columns]) > MAX_ABS_LENGTH_UNITS
    if too_far.any():
        frame = int(np.flatnonzero(too_far.any(axis=1))[0])
        raise InputError(
            source,
            f"line {first_frame_line + frame}",
            f"a position channel beyond {MAX_ABS_LENGTH_UNITS:g} units",
        )


def parse_bvh(text: str, source: str) -> BvhClip:
    """Parse BVH text: the hierarchy and the channel values, as written (no units, no axes).

    Raises:
        InputError: naming `source` and the line, for any malformed part.
    """
    text_lines = text.splitlines()
    if not text.strip():
        raise InputError(source, "line 1", "the file is empty")
    motion_index = next(
        (i for i, line in enumerate(text_lines) if line.strip().upper() == "MOTION"), None
    )
    if motion_index is None:
        raise InputError(source, f"line {len(text_lines)}", "no MOTION section")
    lines = _Lines(text_lines[:motion_index], source)
    line, tokens = lines.next("before HIERARCHY")
    if [token.upper() for token in tokens] != ["HIERARCHY"]:
        raise lines.error(line, f"expected HIERARCHY, got {reprlib.repr(' '.join(tokens))}")
    root_line, root = lines.next("before ROOT (no skeleton)")
    if root[0].upper() != "ROOT":
        raise lines.error(root_line, f"expected ROOT, got {reprlib.repr(' '.join(root))}")
    joints: list[BvhJoint] = []
    channel_count = _parse_joint(lines, root_line, root, None, joints, 0)
    if lines.position < len(lines.items):
        extra_line, extra = lines.items[lines.position]
        raise lines.error(
            extra_line,
            f"unexpected {reprlib.repr(' '.join(extra))} after the skeleton (one ROOT per file)",
        )
    if channel_count == 0:
        raise lines.error(root_line, "the skeleton has no CHANNELS")
    frame_time_s, motion, first_frame_line = _parse_motion(
        source, text_lines, motion_index, channel_count
    )
    _check_position_channels(source, joints, motion, first_frame_line)
    return BvhClip(
        source, tuple(joints), frame_time_s, motion, root_line, motion_index + 1, first_frame_line
    )


def euler_channels_to_rotation(angles_deg: np.ndarray, axes: str) -> Rotation:
    """Local rotation of BVH rotation channels: intrinsic, composed in the order written.

    ``axes="ZXY"`` with angles (a, b, c) is ``Rz(a) Rx(b) Ry(c)`` (column vectors, child to
    parent); scipy's upper-case sequence is exactly this intrinsic convention.

    Args:
        angles_deg: (frames, len(axes)) angles [deg].
        axes: the rotation channels' axes in file order, e.g. ``"ZXY"``.
    """
    return Rotation.from_euler(axes.upper(), angles_deg, degrees=True)


def forward_kinematics(joints: Sequence[BvhJoint], motion: np.ndarray) -> BvhPose:
    """World pose of every joint for every motion row, vectorised over frames.

    ``p_j = p_parent + R_parent t_j`` and ``R_j = R_parent R_local_j``, where ``t_j`` is the
    OFFSET with any position channels substituted and ``R_local_j`` comes from the rotation
    channels (`euler_channels_to_rotation`).

    Args:
        joints: the hierarchy, parents first.
        motion: (frames, channels) channel values [file units, deg].
    """
    frame_count = motion.shape[0]
    positions = np.empty((frame_count, len(joints), 3))
    orientations = np.empty((frame_count, len(joints), 4))
    end_sites = np.full((frame_count, len(joints), 3), np.nan)
    world_rotations: list[Rotation] = []
    for index, joint in enumerate(joints):
        values = motion[:, joint.first_channel : joint.first_channel + len(joint.channels)]
        translation = np.tile(joint.offset_in_parent, (frame_count, 1))
        rotation_columns, axes = [], ""
        for column, channel in enumerate(joint.channels):
            axis = "XYZ".index(channel[0])
            if channel.endswith("position"):
                translation[:, axis] = values[:, column]
            else:
                rotation_columns.append(column)
                axes += channel[0]
        local = (
            euler_channels_to_rotation(values[:, rotation_columns], axes)
            if axes
            else Rotation.identity(frame_count)
        )
        if joint.parent is None:
            positions[:, index] = translation
            world = local
        else:
            parent_rotation = world_rotations[joint.parent]
            positions[:, index] = positions[:, joint.parent] + parent_rotation.apply(translation)
            world = parent_rotation * local
        world_rotations.append(world)
        orientations[:, index] = world.as_quat()
        if joint.end_site_offset is not None:
            end_sites[:, index] = positions[:, index] + world.apply(
                np.tile(joint.end_site_offset, (frame_count, 1))
            )
    return BvhPose(positions, orientations, end_sites)


def rest_pose_motion(clip: BvhClip) -> np.ndarray:
    """(1, channels) motion row of the rest pose: rotations zero, positions of the first frame.

    Position channels are kept because on skeletons like Bandai's they replace the OFFSETs.
    """
    row = clip.motion[:1].copy()
    for joint in clip.joints:
        for column, channel in enumerate(joint.channels, start=joint.first_channel):
            if channel.endswith("rotation"):
                row[0, column] = 0.0
    return row


def azure_joints_from_pose(
    pose: BvhPose, mapping: JointMapping
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 32 Azure joints from a BVH pose: mapped joints copied, derived ones computed.

    Returns:
        positions: (frames, 32, 3) [file units, file axes], NaN rows for untracked joints.
        orientations_xyzw: (frames, 32, 4), NaN rows for untracked joints.
        tracked: (32,) bool.
    """
    frame_count = pose.positions.shape[0]
    positions = np.full((frame_count, JOINT_COUNT, 3), np.nan)
    orientations = np.full((frame_count, JOINT_COUNT, 4), np.nan)
    for joint, index in mapping.mapped.items():
        positions[:, joint] = pose.positions[:, index]
        orientations[:, joint] = pose.orientations_xyzw[:, index]
    for joint, derivation in mapping.derived.items():
        if derivation.kind == "midpoint":
            positions[:, joint] = positions[:, list(derivation.sources)].mean(axis=1)
        else:
            positions[:, joint] = pose.end_site_positions[:, mapping.mapped[derivation.sources[0]]]
        sources = [Rotation.from_quat(orientations[:, s]) for s in derivation.orientation_from]
        if len(sources) == 1:
            orientations[:, joint] = sources[0].as_quat()
        else:
            # Halfway rotation: first * (first^-1 second)^(1/2).
            halfway = sources[0] * Rotation.from_rotvec(
                0.5 * (sources[0].inv() * sources[1]).as_rotvec()
            )
            orientations[:, joint] = halfway.as_quat()
    tracked = np.zeros(JOINT_COUNT, dtype=bool)
    tracked[list(mapping.mapped) + list(mapping.derived)] = True
    return positions, orientations, tracked


def stature_from_leg_length(rest_positions: np.ndarray) -> float:
    """Stature [same units as the input] from the thigh and shank bone lengths.

    Drillis & Contini proportions: thigh 0.245 and shank 0.246 of stature. Legs are used, not
    the spine, because skeletons disagree on where their spine and head joints sit (Bandai's
    Head is at the skull base) but agree on hip, knee and ankle.

    Args:
        rest_positions: (32, 3) Azure joint positions of one pose (any pose: bone lengths).
    """
    legs = [
        np.linalg.norm(rest_positions[hip] - rest_positions[knee])
        + np.linalg.norm(rest_positions[knee] - rest_positions[ankle])
        for hip, knee, ankle in (
            (Joint.HIP_LEFT, Joint.KNEE_LEFT, Joint.ANKLE_LEFT),
            (Joint.HIP_RIGHT, Joint.KNEE_RIGHT, Joint.ANKLE_RIGHT),
        )
    ]
    return float(np.mean(legs)) / LEG_LENGTH_PER_STATURE


def detect_length_unit(stature_in_file_units: float) -> str:
    """The unit of `LENGTH_UNITS_M` that makes the skeleton's stature closest to a typical
    adult's (`TYPICAL_STATURE_M`), by ratio. Neighbouring units differ by a factor of 2.2 or
    more, so any stature within a factor of 1.49 of 1.7 m (1.14-2.5 m) is read in the right unit.
    """
    return min(
        LENGTH_UNITS_M,
        key=lambda unit: abs(
            np.log(stature_in_file_units * LENGTH_UNITS_M[unit] / TYPICAL_STATURE_M)
        ),
    )


def detect_up_axis(azure_positions: np.ndarray) -> str | None:
    """``"y"`` or ``"z"``: the file axis along which the head is above the ankles, on average
    over the clip (not the rest pose, which need not stand: Bandai's lies along X); None when
    that direction is another axis or points down.

    Args:
        azure_positions: (frames, 32, 3) Azure joint positions in the file's axes.
    """
    ankles = azure_positions[:, [Joint.ANKLE_LEFT, Joint.ANKLE_RIGHT]].mean(axis=1)
    head_above_ankles = (azure_positions[:, Joint.HEAD] - ankles).mean(axis=0)
    axis = int(np.argmax(np.abs(head_above_ankles)))
    if head_above_ankles[axis] <= 0 or axis == 0:
        return None
    return "xyz"[axis]


def _listed(names: Sequence[str], limit: int = 32) -> str:
    """``a, b, c`` for an error message; past `limit` names, the first ones and the count."""
    if len(names) <= limit:
        return ", ".join(names)
    return f"{', '.join(names[:limit])}... ({len(names)} in all)"


def _check_options(source: str, scale_m_per_unit: float | None, up_axis: str | None) -> None:
    if scale_m_per_unit is not None and not (
        np.isfinite(scale_m_per_unit) and scale_m_per_unit > 0
    ):
        raise InputError(source, "scale_m_per_unit", f"must be > 0, got {scale_m_per_unit}")
    if up_axis is not None and up_axis.lower() not in _FILE_TO_WORLD:
        raise InputError(source, "up_axis", f"must be 'y' or 'z', got {up_axis!r}")


def read_bvh(
    path: str | Path, *, scale_m_per_unit: float | None = None, up_axis: str | None = None
) -> Recording:
    """Read a BVH file as a `Recording` of the 32 Azure Kinect joints in the Z-up world [m].

    Frames are at the file's Frame Time, timestamps from 0. Mapped and derived joints have
    confidence MEDIUM and the world orientation of their BVH joint frame (xyzw, Z-up basis);
    the others are untracked (NaN, NONE). The metadata holds the unit scale, the up axis (and
    whether each was detected), the joint map, the derived joints and the lowest foot height.

    Args:
        path: the BVH file.
        scale_m_per_unit: metres per file length unit; detected from the skeleton when None.
        up_axis: ``"y"`` or ``"z"``, the file's up axis; detected from the motion when None.

    Raises:
        InputError: the file cannot be read or parsed, or its skeleton lacks a required joint.
    """
    source = str(path)
    _check_options(source, scale_m_per_unit, up_axis)
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except OSError as error:
        raise InputError(source, "", f"cannot read the file: {error.strerror}") from None
    clip = parse_bvh(text, source)
    names = [joint.name for joint in clip.joints]
    rest = forward_kinematics(clip.joints, rest_pose_motion(clip))
    extent = float(np.ptp(rest.positions[0], axis=0).max())
    with_end_site = [
        index
        for index, joint in enumerate(clip.joints)
        if joint.end_site_offset is not None and np.linalg.norm(joint.end_site_offset) > 0
    ]
    mapping = map_skeleton(
        names, rest.positions[0], with_end_site, REQUIRED_JOINTS, 1e-3 * max(extent, 1e-12)
    )
    if mapping.missing_required:
        missing = _listed([joint.name for joint in mapping.missing_required])
        raise InputError(
            source,
            f"line {clip.root_line}",
            f"cannot map required joints {missing} to this skeleton; its joints are "
            f"{_listed(names)}",
        )
    rest_azure, _, _ = azure_joints_from_pose(rest, mapping)
    # > 0 and finite: a mapped knee never coincides with its hip, and lengths are bounded.
    stature_units = stature_from_leg_length(rest_azure[0])
    unit = "option" if scale_m_per_unit is not None else detect_length_unit(stature_units)
    scale = scale_m_per_unit if scale_m_per_unit is not None else LENGTH_UNITS_M[unit]

    positions, orientations, tracked = azure_joints_from_pose(
        forward_kinematics(clip.joints, clip.motion), mapping
    )
    axis = up_axis.lower() if up_axis is not None else detect_up_axis(positions)
    if axis is None:
        raise InputError(
            source,
            f"line {clip.motion_line}",
            "cannot tell the up axis (the head is not above the feet along +Y or +Z); "
            "give up_axis 'y' or 'z'",
        )
    to_world = _FILE_TO_WORLD[axis]
    frame_count = positions.shape[0]
    world_positions = to_world.apply(positions.reshape(-1, 3) * scale).reshape(positions.shape)
    too_far = ~(np.abs(world_positions[:, tracked]) <= MAX_ABS_POSITION_M).all(axis=(1, 2))
    if too_far.any():
        frame = int(np.flatnonzero(too_far)[0])
        raise InputError(
            source,
            f"line {clip.first_frame_line + frame}",
            f"frame {frame} puts a joint beyond {MAX_ABS_POSITION_M:g} m from the origin "
            f"(at {scale:g} m per unit)",
        )
    world_orientations = np.full_like(orientations, np.nan)
    world_orientations[:, tracked] = (
        (to_world * Rotation.from_quat(orientations[:, tracked].reshape(-1, 4)))
        .as_quat()
        .reshape(frame_count, -1, 4)
    )
    confidence = np.where(tracked, JointConfidence.MEDIUM, JointConfidence.NONE).astype(np.uint8)
    frames = tuple(
        OperatorFrame(
            timestamp_s=index * clip.frame_time_s,
            positions_in_world_m=world_positions[index],
            confidence=confidence,
            orientations_in_world_xyzw=world_orientations[index],
        )
        for index in range(frame_count)
    )
    feet = world_positions[
        :, [Joint.ANKLE_LEFT, Joint.FOOT_LEFT, Joint.ANKLE_RIGHT, Joint.FOOT_RIGHT]
    ]
    metadata = {
        "bvh_joints": names,
        "frame_time_s": clip.frame_time_s,
        "scale_m_per_unit": float(scale),
        "length_unit": unit,
        "scale_source": "option" if scale_m_per_unit is not None else "detected",
        "up_axis": axis,
        "up_axis_source": "option" if up_axis is not None else "detected",
        "joint_map": {joint.name: names[index] for joint, index in mapping.mapped.items()},
        "derived_joints": {joint.name: d.describe() for joint, d in mapping.derived.items()},
        "stature_from_leg_length_m": float(stature_units * scale),
        "lowest_foot_height_m": float(np.nanmin(feet[..., 2])),
    }
    return Recording(source=source, format="bvh", frames=frames, metadata=metadata)
