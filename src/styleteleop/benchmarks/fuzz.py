"""``styleteleop bench fuzz``: a seeded fuzz pass over mutated Azure Kinect JSON and BVH files.

Issue 7, "bad files": every case is a valid seed file, mutated (byte-level or aware of the
format's structure), written to a temporary folder and read through
`styleteleop.capture.source.load_recording`, the entry point the CLI uses. A case ends in one of:

- ``accepted``: the reader returned a `Recording` that keeps its invariants (a harmless
  mutation);
- ``input_error``: the reader raised the foundation's clear error, an `InputError` naming the
  file, on one line;
- a crash: any other exception (by its type name), ``invariant`` (a `Recording` that breaks one:
  non-finite or non-increasing timestamps, wrong shapes, infinite positions...), ``bad_message``
  (an `InputError` that does not name the file or spans several lines) or ``timeout`` (the
  case took longer than ``case_timeout_s``: a hang).

Everything random comes from one `numpy.random.Generator` seeded by ``seed``, so a pass is
reproducible: the same seed and seed files give the same cases.
"""

from __future__ import annotations

import json
import math
import signal
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from styleteleop.capture.frame import JointConfidence, Recording
from styleteleop.capture.joints import JOINT_COUNT, REQUIRED_JOINTS
from styleteleop.errors import InputError

CASE_TIMEOUT_S = 10.0
NOT_CRASHES = ("accepted", "input_error")
EXAMPLE_COUNT = 5
# A clear error is one line a person can read; longer means it dumps part of the file (a
# skeleton's 32 joint names, the longest useful message, take about 600).
MAX_MESSAGE_CHARS = 1000
# Values a field may wrongly hold: every JSON type, and numbers no reader expects.
WRONG_VALUES: tuple[Any, ...] = (
    "text",
    "",
    None,
    True,
    [],
    [1, 2],
    {},
    {"a": 1},
    0,
    -1,
    -1e9,
    0.5,
    1e308,
    10**400,
    2**63,
    float("nan"),
    float("inf"),
    float("-inf"),
)
EXTREME_NUMBERS: tuple[Any, ...] = (
    1e308,
    -1e308,
    1e200,
    1e-200,
    1e-320,
    10**400,
    -(10**400),
    2**64,
    -0.0,
    0.0,
)
# Unicode digits that str.isdigit() accepts and int() rejects (superscript) or reads (Arabic).
UNICODE_DIGITS = ("\u00b2", "\u0663", "\uff13")
BAD_NUMBER_TOKENS = (
    "abc",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e400",
    "-1e400",
    "0x10",
    "1,5",
    "--1",
    "",
)
CHANNEL_NAME_TOKENS = ("Wrotation", "xrotation", "Xposition", "Xrotation", "rotation", "X", "Zrot")
SCHEMA_KEYS = (
    "joint_names",
    "bone_list",
    "frames",
    "frame_id",
    "timestamp_usec",
    "num_bodies",
    "bodies",
    "body_id",
    "joint_positions",
    "joint_orientations",
    "styleteleop",
    "version",
    "camera",
    "height_m",
    "pitch_deg",
    "roll_deg",
    "confidence",
    "operator_height_m",
)


@dataclass(frozen=True)
class SeedFile:
    """A valid file the mutations start from.

    Attributes:
        name: where it came from (``built-in kinect`` or the file name).
        suffix: ``.json`` or ``.bvh``: picks the reader through `load_recording`.
        data: the file's bytes.
    """

    name: str
    suffix: str
    data: bytes


@dataclass(frozen=True)
class Mutant:
    """One fuzz case: the mutated bytes and what was done to the seed."""

    seed_name: str
    suffix: str
    mutator: str
    description: str
    data: bytes


@dataclass(frozen=True)
class CaseOutcome:
    """How reading one mutant ended: ``kind`` (see the module doc) and a one-line detail."""

    kind: str
    detail: str
    seconds: float

    @property
    def crashed(self) -> bool:
        return self.kind not in NOT_CRASHES


# --- seed files built in code -------------------------------------------------------------


def kinect_seed_files() -> list[SeedFile]:
    """Two small valid Azure Kinect JSON files from the virtual operator playing ``clip:walk``:
    one as the project writes it (orientations, ``styleteleop`` extension, 1 s), one as the
    SDK writes a positions-only file (no extension: the camera is estimated from the feet,
    1.5 s, the shortest walk that gives the estimator enough stance samples)."""
    from styleteleop.capture.azure_kinect_json import EXTENSION_KEY, write_azure_kinect_json
    from styleteleop.capture.source import SourceOptions, load_recording

    seeds = []
    with tempfile.TemporaryDirectory(prefix="styleteleop-fuzz-seed-") as folder:
        for name, duration_s, sdk_only in (("full", 1.0, False), ("positions-only", 1.5, True)):
            path = Path(folder) / f"{name}.json"
            recording = load_recording("clip:walk", SourceOptions(duration_s=duration_s))
            write_azure_kinect_json(recording, path)
            data = path.read_bytes()
            if sdk_only:
                document = json.loads(data)
                del document[EXTENSION_KEY]
                for frame in document["frames"]:
                    for body in frame["bodies"]:
                        body["joint_orientations"] = None
                data = json.dumps(document, indent=1).encode()
            seeds.append(SeedFile(f"built-in kinect {name}", ".json", data))
    return seeds


# Rest pose of a 1.7 m person [m], Y up, facing +Z, left = +X: role -> (parent, offset).
_SKELETON_M: dict[str, tuple[str | None, tuple[float, float, float]]] = {
    "pelvis": (None, (0.0, 0.95, 0.0)),
    "navel": ("pelvis", (0.0, 0.10, 0.0)),
    "chest": ("navel", (0.0, 0.20, 0.0)),
    "neck": ("chest", (0.0, 0.20, 0.0)),
    "head": ("neck", (0.0, 0.12, 0.0)),
    **{
        f"{role}{side}": (parent if parent in ("chest", "pelvis") else f"{parent}{side}", offset)
        for side, sign in (("L", 1.0), ("R", -1.0))
        for role, parent, offset in (
            ("clav", "chest", (sign * 0.05, 0.15, 0.0)),
            ("shoulder", "clav", (sign * 0.12, 0.0, 0.0)),
            ("elbow", "shoulder", (sign * 0.28, 0.0, 0.0)),
            ("wrist", "elbow", (sign * 0.25, 0.0, 0.0)),
            ("hip", "pelvis", (sign * 0.09, -0.05, 0.0)),
            ("knee", "hip", (0.0, -0.42, 0.0)),
            ("ankle", "knee", (0.0, -0.42, 0.0)),
            ("toe", "ankle", (0.0, -0.04, 0.12)),
        )
    },
}

# Role -> name, per naming scheme; "{s}" is the side letter, "{S}" the side word, "{u}" the
# upper-case letter.
_NAMINGS: dict[str, dict[str, str]] = {
    "cmu": {"pelvis": "Hips", "navel": "Spine", "chest": "Spine1", "neck": "Neck",
            "head": "Head", "clav": "{S}Shoulder", "shoulder": "{S}Arm", "elbow": "{S}ForeArm",
            "wrist": "{S}Hand", "hip": "{S}UpLeg", "knee": "{S}Leg", "ankle": "{S}Foot",
            "toe": "{S}ToeBase"},
    "daz": {"pelvis": "hip", "navel": "abdomen", "chest": "chest", "neck": "neck",
            "head": "head", "clav": "{s}Collar", "shoulder": "{s}Shldr", "elbow": "{s}ForeArm",
            "wrist": "{s}Hand", "hip": "{s}Thigh", "knee": "{s}Shin", "ankle": "{s}Foot",
            "toe": "{s}Toe"},
    "bandai": {"pelvis": "Hips", "navel": "Spine", "chest": "Chest", "neck": "Neck",
               "head": "Head", "clav": "Shoulder_{u}", "shoulder": "UpperArm_{u}",
               "elbow": "LowerArm_{u}", "wrist": "Hand_{u}", "hip": "UpperLeg_{u}",
               "knee": "LowerLeg_{u}", "ankle": "Foot_{u}", "toe": "Toes_{u}"},
}  # fmt: skip


def _joint_name(naming: dict[str, str], role: str) -> str:
    if role[-1] in "LR" and role[:-1] in naming:
        side = role[-1]
        word = "Left" if side == "L" else "Right"
        return naming[role[:-1]].format(s=side.lower(), S=word, u=side)
    return naming[role]


def human_bvh_text(
    naming: str, *, units_per_m: float, six_channels: bool, frame_count: int = 12
) -> str:
    """A small valid BVH of a 1.7 m person (Y up), joints named after ``naming`` (``cmu``,
    ``daz``, ``bandai``), the root walking forward and every joint swinging a few degrees.

    ``six_channels`` gives every joint position channels (Bandai's layout); rotation channel
    orders cycle through ZXY, XYZ, YXZ so each order is exercised.
    """
    names = _NAMINGS[naming]
    children: dict[str | None, list[str]] = {}
    for role, (parent, _) in _SKELETON_M.items():
        children.setdefault(parent, []).append(role)
    lines = ["HIERARCHY"]
    layout: list[tuple[str, bool, str]] = []  # (role, has position channels, rotation order)

    def write(role: str, depth: int) -> None:
        pad = "\t" * depth
        offset = np.array(_SKELETON_M[role][1]) * units_per_m
        lines.append(f"{pad}{'ROOT' if depth == 0 else 'JOINT'} {_joint_name(names, role)}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}\tOFFSET {' '.join(f'{value:.4f}' for value in offset)}")
        order = ("ZXY", "XYZ", "YXZ")[len(layout) % 3]
        positions = depth == 0 or six_channels
        channels = (["Xposition", "Yposition", "Zposition"] if positions else []) + [
            f"{axis}rotation" for axis in order
        ]
        lines.append(f"{pad}\tCHANNELS {len(channels)} {' '.join(channels)}")
        layout.append((role, positions, order))
        for child in children.get(role, []):
            write(child, depth + 1)
        if role not in children:
            lines.extend([f"{pad}\tEnd Site", f"{pad}\t{{", f"{pad}\t\tOFFSET 0 0 0", f"{pad}\t}}"])
        lines.append(f"{pad}}}")

    write("pelvis", 0)
    lines += ["MOTION", f"Frames: {frame_count}", "Frame Time: 0.0333333"]
    for frame in range(frame_count):
        phase = 2 * math.pi * frame / frame_count
        row: list[float] = []
        for index, (role, positions, order) in enumerate(layout):
            if positions:
                offset = np.array(_SKELETON_M[role][1]) * units_per_m
                if _SKELETON_M[role][0] is None:  # the root walks forward at 1 m/s
                    offset = offset + [0.0, 0.0, frame / 30.0 * units_per_m]
                row += list(offset)
            row += [5.0 * math.sin(phase + index + axis) for axis in range(len(order))]
        lines.append(" ".join(f"{value:.4f}" for value in row))
    return "\n".join(lines) + "\n"


def bvh_seed_files() -> list[SeedFile]:
    """Three small valid BVH files: CMU names in inches, DAZ names in centimetres, Bandai
    names with six channels on every joint in metres."""
    return [
        SeedFile(
            f"built-in bvh {naming}",
            ".bvh",
            human_bvh_text(naming, units_per_m=units, six_channels=six).encode(),
        )
        for naming, units, six in (("cmu", 1 / 0.0254, False), ("daz", 100.0, False),
                                   ("bandai", 1.0, True))
    ]  # fmt: skip


def shared_seed_files(seeds_dir: Path) -> list[SeedFile]:
    """The real recordings under ``seeds_dir`` (``eval/dev``: ``bvh/*.bvh``, ``kinect/*.json``)."""
    files = sorted(seeds_dir.glob("bvh/*.bvh")) + sorted(seeds_dir.glob("kinect/*.json"))
    return [SeedFile(path.name, path.suffix.lower(), path.read_bytes()) for path in files]


# --- byte-level mutations ------------------------------------------------------------------

Rng = np.random.Generator


def _position(rng: Rng, data: bytes) -> int:
    return int(rng.integers(0, len(data) + 1))


def truncate(data: bytes, rng: Rng) -> tuple[bytes, str]:
    """Cut the file at a random byte."""
    cut = _position(rng, data)
    return data[:cut], f"truncate at byte {cut} of {len(data)}"


def flip_bits(data: bytes, rng: Rng) -> tuple[bytes, str]:
    """Flip one bit in each of 1-8 random bytes."""
    mutated = bytearray(data)
    places = rng.integers(0, max(len(data), 1), size=int(rng.integers(1, 9)))
    for place in places:
        if place < len(mutated):
            mutated[place] ^= 1 << int(rng.integers(0, 8))
    return bytes(mutated), f"flip a bit at bytes {sorted(places.tolist())}"


def insert_bytes(data: bytes, rng: Rng) -> tuple[bytes, str]:
    """Insert 1-16 random bytes at a random place."""
    place = _position(rng, data)
    inserted = rng.integers(0, 256, size=int(rng.integers(1, 17)), dtype=np.uint8).tobytes()
    return data[:place] + inserted + data[place:], f"insert {inserted!r} at byte {place}"


def delete_bytes(data: bytes, rng: Rng) -> tuple[bytes, str]:
    """Delete a span of 1-64 bytes."""
    start = _position(rng, data)
    stop = min(len(data), start + int(rng.integers(1, 65)))
    return data[:start] + data[stop:], f"delete bytes {start}-{stop}"


def duplicate_span(data: bytes, rng: Rng) -> tuple[bytes, str]:
    """Copy a span of up to 256 bytes to another place."""
    start = _position(rng, data)
    stop = min(len(data), start + int(rng.integers(1, 257)))
    place = _position(rng, data)
    span = data[start:stop]
    return data[:place] + span + data[place:], f"copy bytes {start}-{stop} to byte {place}"


def insert_non_utf8(data: bytes, rng: Rng) -> tuple[bytes, str]:
    """Insert a byte sequence that is not UTF-8 (or a NUL)."""
    place = _position(rng, data)
    inserted = (b"\xff", b"\xfe\xff", b"\xc3\x28", b"\x80", b"\xed\xa0\x80", b"\x00")[
        int(rng.integers(0, 6))
    ]
    return data[:place] + inserted + data[place:], f"insert non-UTF-8 {inserted!r} at byte {place}"


BYTE_MUTATORS: dict[str, Callable[[bytes, Rng], tuple[bytes, str]]] = {
    "truncate": truncate,
    "flip_bits": flip_bits,
    "insert_bytes": insert_bytes,
    "delete_bytes": delete_bytes,
    "duplicate_span": duplicate_span,
    "insert_non_utf8": insert_non_utf8,
}


# --- JSON mutations (on the parsed document) ---------------------------------------------

JsonPath = tuple[Any, ...]


def _choice(rng: Rng, items: list[Any] | tuple[Any, ...]) -> Any:
    return items[int(rng.integers(0, len(items)))]


def _node(document: Any, path: JsonPath) -> Any:
    for step in path:
        document = document[step]
    return document


def _set_node(document: Any, path: JsonPath, value: Any) -> Any:
    if not path:
        return value
    _node(document, path[:-1])[path[-1]] = value
    return document


def _random_path(document: Any, rng: Rng, want: Callable[[Any], bool] = lambda _: True) -> JsonPath:
    """A node reached by a random walk from the top (stopping at each level with probability
    0.3), so top-level keys are hit as often as the leaves of one joint; the last node on the
    walk that satisfies ``want`` (the top when none does)."""
    path: JsonPath = ()
    chosen: JsonPath = ()
    node = document
    while True:
        if want(node):
            chosen = path
        children = (
            list(node)
            if isinstance(node, dict)
            else range(len(node))
            if isinstance(node, list)
            else []
        )
        if not children or (path and rng.random() < 0.3):
            return chosen
        step = _choice(rng, list(children))
        path, node = (*path, step), node[step]


def _paths_of_key(document: Any, key: str, path: JsonPath = ()) -> list[JsonPath]:
    """Every path whose last step is the dict key ``key``."""
    found: list[JsonPath] = []
    if isinstance(document, dict):
        for name, value in document.items():
            if name == key:
                found.append((*path, name))
            found += _paths_of_key(value, key, (*path, name))
    elif isinstance(document, list):
        for index, value in enumerate(document):
            found += _paths_of_key(value, key, (*path, index))
    return found


def _path_text(path: JsonPath) -> str:
    return "".join(f"[{step}]" if isinstance(step, int) else f".{step}" for step in path) or "top"


def _schema_path(document: Any, rng: Rng) -> JsonPath | None:
    """The path of one occurrence of a random schema key, or None when the key is absent."""
    paths = _paths_of_key(document, _choice(rng, SCHEMA_KEYS))
    return _choice(rng, paths) if paths else None


def delete_key(document: Any, rng: Rng) -> str:
    """Delete a schema key (or any node) from the document."""
    path = _schema_path(document, rng) or _random_path(document, rng, lambda n: bool(n))
    if not path:
        return "nothing to delete"
    del _node(document, path[:-1])[path[-1]]
    return f"delete {_path_text(path)}"


def rename_key(document: Any, rng: Rng) -> str:
    """Rename a schema key: upper case, a suffix, empty, another name."""
    path = _schema_path(document, rng)
    if path is None:
        return "nothing to rename"
    parent = _node(document, path[:-1])
    new_name = _choice(rng, (path[-1].upper(), path[-1] + "_", "", "x"))
    parent[new_name] = parent.pop(path[-1])
    return f"rename {_path_text(path)} to {new_name!r}"


def wrong_type(document: Any, rng: Rng) -> str:
    """Give a field (a schema key or any node) a value of a wrong type or range."""
    path = _schema_path(document, rng) if rng.random() < 0.6 else _random_path(document, rng)
    path = path if path is not None else _random_path(document, rng)
    value = _choice(rng, WRONG_VALUES)
    _set_node(document, path, value)
    return f"set {_path_text(path)} to {value if not isinstance(value, int) else str(value)[:20]!r}"


def resize_list(document: Any, rng: Rng) -> str:
    """Shorten a list, or lengthen it with copies, nulls or zeros."""
    path = _random_path(document, rng, lambda node: isinstance(node, list) and len(node) > 0)
    items = _node(document, path)
    if not isinstance(items, list) or not items:
        return "no list to resize"
    length = len(items)
    if rng.random() < 0.5:
        new_length = int(rng.integers(0, length))
        del items[new_length:]
    else:
        extra = int(rng.integers(1, 4))
        filler = _choice(rng, (None, items[-1], 0, [0, 0, 0]))
        items.extend([json.loads(json.dumps(filler)) for _ in range(extra)])
        new_length = length + extra
    return f"resize {_path_text(path)} from {length} to {new_length}"


def reorder_frames(document: Any, rng: Rng) -> str:
    """Shuffle, duplicate, reverse or drop the frames."""
    frames = document.get("frames") if isinstance(document, dict) else None
    if not isinstance(frames, list) or len(frames) < 2:
        return "no frames to reorder"
    how = _choice(rng, ("shuffle", "duplicate", "reverse", "drop all"))
    if how == "shuffle":
        order = rng.permutation(len(frames))
        frames[:] = [frames[index] for index in order]
    elif how == "duplicate":
        index = int(rng.integers(0, len(frames)))
        frames.insert(index, json.loads(json.dumps(frames[index])))
    elif how == "reverse":
        frames.reverse()
    else:
        frames.clear()
    return f"{how} frames"


def bend_timestamps(document: Any, rng: Rng) -> str:
    """Make one timestamp go backwards, repeat, jump huge or negative, or step by a fraction."""
    paths = _paths_of_key(document, "timestamp_usec")
    if len(paths) < 2:
        return "no timestamps to bend"
    index = int(rng.integers(1, len(paths)))
    previous = _node(document, paths[index - 1])
    previous = previous if isinstance(previous, (int, float)) else 0
    how = _choice(rng, ("backwards", "equal", "huge", "huge int", "negative", "fraction", "tiny"))
    value = {
        "backwards": previous - 1000,
        "equal": previous,
        "huge": 1e300,
        "huge int": 10**30,
        "negative": -(10**12),
        "fraction": previous + 0.5,
        "tiny": previous + 1e-9,
    }[how]
    _set_node(document, paths[index], value)
    return f"timestamp of {_path_text(paths[index])} {how}"


def extreme_number(document: Any, rng: Rng) -> str:
    """A number where the readers compute (a joint coordinate or quaternion component, a
    timestamp, a camera value) becomes one at the edge of floating point."""
    key = _choice(rng, ("joint_positions", "joint_orientations", "timestamp_usec", "camera"))
    paths = _paths_of_key(document, key)
    if not paths:
        return f"no {key}"
    path = _choice(rng, paths)
    leaves = _number_paths(_node(document, path), path)
    if not leaves:
        return f"no number under {_path_text(path)}"
    leaf = _choice(rng, leaves)
    value = _choice(rng, EXTREME_NUMBERS)
    if rng.random() < 0.5 and len(leaf) > 1 and isinstance(leaf[-1], int):
        row = _node(document, leaf[:-1])  # the whole row: a quaternion or position all tiny/huge
        row[:] = [value] * len(row)
        return f"set every number of {_path_text(leaf[:-1])} to {str(value)[:20]}"
    _set_node(document, leaf, value)
    return f"set {_path_text(leaf)} to {str(value)[:20]}"


def _number_paths(node: Any, path: JsonPath) -> list[JsonPath]:
    if isinstance(node, (int, float)) and not isinstance(node, bool):
        return [path]
    items = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else ()
    )
    return [leaf for step, child in items for leaf in _number_paths(child, (*path, step))]


def mismatch_num_bodies(document: Any, rng: Rng) -> str:
    """Make one frame's num_bodies disagree with its bodies."""
    paths = _paths_of_key(document, "num_bodies")
    if not paths:
        return "no num_bodies"
    path = _choice(rng, paths)
    value = _choice(rng, (0, 2, 5, -1, 10**6))
    _set_node(document, path, value)
    return f"set {_path_text(path)} to {value}"


def duplicate_body(document: Any, rng: Rng) -> str:
    """Add a copy of a body to a frame, with the same or another body_id."""
    paths = [p for p in _paths_of_key(document, "bodies") if _node(document, p)]
    if not paths:
        return "no body to duplicate"
    path = _choice(rng, paths)
    bodies = _node(document, path)
    copy = json.loads(json.dumps(bodies[0], allow_nan=True))
    if rng.random() < 0.5 and isinstance(copy, dict):
        copy["body_id"] = int(rng.integers(2, 5))
    bodies.append(copy)
    return f"add a body to {_path_text(path)}"


JSON_MUTATORS: dict[str, Callable[[Any, Rng], str]] = {
    "delete_key": delete_key,
    "rename_key": rename_key,
    "wrong_type": wrong_type,
    "resize_list": resize_list,
    "reorder_frames": reorder_frames,
    "bend_timestamps": bend_timestamps,
    "extreme_number": extreme_number,
    "mismatch_num_bodies": mismatch_num_bodies,
    "duplicate_body": duplicate_body,
}
_NESTING_MARK = "__styleteleop_fuzz_nesting__"


def mutate_json(data: bytes, rng: Rng) -> tuple[str, str, bytes]:
    """One to three structure-aware mutations of a JSON document, or a deep nesting of one node
    (written as text: the standard library cannot serialise it). Returns (mutator, what was
    done, bytes)."""
    document = json.loads(data)
    if rng.random() < 0.06:
        path = _random_path(document, rng)
        depth = int(rng.choice([50, 5000, 200000]))
        document = _set_node(document, path, _NESTING_MARK)
        text = json.dumps(document).replace(f'"{_NESTING_MARK}"', "[" * depth + "]" * depth, 1)
        return "deep_nesting", f"nest {_path_text(path)} {depth} lists deep", text.encode()
    names, descriptions = [], []
    for _ in range(int(rng.integers(1, 4))):
        name = _choice(rng, list(JSON_MUTATORS))
        names.append(name)
        descriptions.append(JSON_MUTATORS[name](document, rng))
    # Python's json writes NaN and Infinity tokens (and reads them): kept, a reader meets them.
    text = json.dumps(document, allow_nan=True)
    return "+".join(names), "; ".join(descriptions), text.encode()


# --- BVH mutations (on the lines) ----------------------------------------------------------


def _line_indices(lines: list[str], test: Callable[[str], bool]) -> list[int]:
    return [index for index, line in enumerate(lines) if test(line.strip())]


def _motion_index(lines: list[str]) -> int:
    found = _line_indices(lines, lambda line: line.upper() == "MOTION")
    return found[0] if found else len(lines)


def _replace_token(line: str, rng: Rng, token: str, first: int = 0) -> str:
    tokens = line.split()
    if len(tokens) <= first:
        return line
    tokens[int(rng.integers(first, len(tokens)))] = token
    return " ".join(tokens)


def delete_lines(lines: list[str], rng: Rng) -> str:
    """Delete 1-5 lines."""
    start = int(rng.integers(0, len(lines)))
    count = int(rng.choice([1, 1, 2, 5]))
    del lines[start : start + count]
    return f"delete lines {start + 1}-{start + count}"


def duplicate_lines(lines: list[str], rng: Rng) -> str:
    """Repeat 1-8 lines in place."""
    start = int(rng.integers(0, len(lines)))
    count = int(rng.choice([1, 1, 3, 8]))
    lines[start:start] = lines[start : start + count]
    return f"duplicate lines {start + 1}-{start + count}"


def break_braces(lines: list[str], rng: Rng) -> str:
    """Delete, double, flip or extend a brace line."""
    braces = _line_indices(lines, lambda line: line in ("{", "}"))
    if not braces:
        return "no braces"
    index = _choice(rng, braces)
    how = _choice(rng, ("delete", "double", "flip", "append"))
    if how == "delete":
        del lines[index]
    elif how == "double":
        lines.insert(index, lines[index])
    elif how == "flip":
        lines[index] = "}" if lines[index].strip() == "{" else "{"
    else:
        lines[index] += " } {"
    return f"{how} the brace on line {index + 1}"


def bend_channels(lines: list[str], rng: Rng) -> str:
    """Change a CHANNELS count or one of its channel names."""
    found = _line_indices(lines, lambda line: line.upper().startswith("CHANNELS"))
    if not found:
        return "no CHANNELS"
    index = _choice(rng, found)
    if rng.random() < 0.5:
        count = _choice(
            rng, ("0", "-3", "7", "2", "99999999999999999999", "three", "3.0", *UNICODE_DIGITS)
        )
        lines[index] = _replace_token(lines[index], rng, count, first=1)
        lines[index] = " ".join(["CHANNELS", count, *lines[index].split()[2:]])
        return f"CHANNELS count on line {index + 1} to {count}"
    name = _choice(rng, CHANNEL_NAME_TOKENS)
    lines[index] = _replace_token(lines[index], rng, name, first=2)
    return f"a channel name on line {index + 1} to {name}"


def unknown_keyword(lines: list[str], rng: Rng) -> str:
    """Insert an unknown or incomplete statement into the hierarchy."""
    index = int(rng.integers(0, _motion_index(lines) + 1))
    keyword = _choice(rng, ("FOO bar", "ROTATION 1 2 3", "OFFSET", "CHANNELS", "JOINT", "End"))
    lines.insert(index, keyword)
    return f"insert {keyword!r} at line {index + 1}"


def bend_frames_line(lines: list[str], rng: Rng) -> str:
    """Give 'Frames:' a wrong, huge or non-numeric count."""
    found = _line_indices(lines, lambda line: line.lower().startswith("frames"))
    if not found:
        return "no Frames line"
    value = _choice(
        rng, ("0", "-1", "1", "3", "1000000000000", "abc", "", "2.5", "9" * 30, *UNICODE_DIGITS)
    )
    lines[found[0]] = f"Frames: {value}"
    return f"Frames: {value}"


def bend_frame_time(lines: list[str], rng: Rng) -> str:
    """Give 'Frame Time:' a zero, negative, non-finite, tiny, huge or non-numeric value."""
    found = _line_indices(lines, lambda line: line.lower().startswith("frame time"))
    if not found:
        return "no Frame Time line"
    value = _choice(rng, ("0", "-0.03", "nan", "inf", "1e308", "1e-300", "x", "1e-9", "3600"))
    lines[found[0]] = f"Frame Time: {value}"
    return f"Frame Time: {value}"


def bend_number(lines: list[str], rng: Rng) -> str:
    """A number in an OFFSET or a motion line becomes a non-number, non-finite or huge value."""
    motion = _motion_index(lines)
    found = _line_indices(lines, lambda line: line.upper().startswith("OFFSET"))
    found += list(range(motion + 3, len(lines)))
    if not found:
        return "no numbers"
    index = _choice(rng, found)
    token = _choice(rng, (*BAD_NUMBER_TOKENS, "1e200", "1e308", "-1e308", "1e30", "1e-320"))
    first = 1 if index < motion else 0
    lines[index] = _replace_token(lines[index], rng, token, first=first)
    return f"a number on line {index + 1} to {token!r}"


def huge_offsets(lines: list[str], rng: Rng) -> str:
    """Scale every OFFSET by a huge factor, zero or -1."""
    scale = _choice(rng, ("1e150", "1e300", "0", "-1"))
    for index in _line_indices(lines, lambda line: line.upper().startswith("OFFSET")):
        values = lines[index].split()[1:]
        try:
            lines[index] = "OFFSET " + " ".join(f"{float(v) * float(scale):g}" for v in values)
        except ValueError:
            continue
    return f"every OFFSET times {scale}"


def empty_hierarchy(lines: list[str], rng: Rng) -> str:
    """Remove all but the first 1-3 hierarchy lines."""
    motion = _motion_index(lines)
    keep = _choice(rng, (1, 2, 3))
    del lines[keep:motion]
    return f"keep only the first {keep} hierarchy lines"


def nest_end_sites(lines: list[str], rng: Rng) -> str:
    """Put an End Site or a JOINT inside an End Site."""
    found = _line_indices(lines, lambda line: line.upper() == "END SITE")
    if not found:
        return "no End Site"
    index = _choice(rng, found)
    nested = _choice(
        rng,
        (["End Site", "{", "OFFSET 0 0 0", "}"], ["JOINT loop", "{", "OFFSET 0 0 0", "}"], []),
    )
    # Insert after the End Site's OFFSET: an End Site inside an End Site, or a child of one.
    lines[index + 3 : index + 3] = nested
    return f"nest {nested[:1] or 'nothing'} in the End Site on line {index + 1}"


def deep_joints(lines: list[str], rng: Rng) -> str:
    """A chain of JOINTs nested far deeper than any skeleton, inside the first joint."""
    roots = _line_indices(lines, lambda line: line.upper().startswith("ROOT"))
    if not roots:
        return "no ROOT"
    depth = int(rng.choice([40, 3000]))
    chain = [f"JOINT deep{level}\n{{\nOFFSET 0 1 0" for level in range(depth)]
    text = "\n".join(chain) + "\nEnd Site\n{\nOFFSET 0 1 0\n}\n" + "}\n" * depth
    lines[roots[0] + 4 : roots[0] + 4] = text.splitlines()  # after the root's CHANNELS
    return f"nest {depth} joints after line {roots[0] + 4}"


def extra_root(lines: list[str], rng: Rng) -> str:
    """Repeat part of the hierarchy after it, as a second ROOT."""
    motion = _motion_index(lines)
    roots = _line_indices(lines, lambda line: line.upper().startswith("ROOT"))
    if not roots:
        return "no ROOT"
    stop = int(rng.integers(roots[0] + 1, motion + 1))
    lines[motion:motion] = lines[roots[0] : stop]
    return f"repeat hierarchy lines {roots[0] + 1}-{stop} as a second root"


def rename_joints(lines: list[str], rng: Rng) -> str:
    """Give joints one shared name, a random name, swapped sides, no name or a tool prefix."""
    found = _line_indices(lines, lambda line: line.upper().startswith(("JOINT", "ROOT")))
    if not found:
        return "no joints"
    how = _choice(rng, ("same name", "random", "swap sides", "no name", "mixamo prefix"))
    index = _choice(rng, found)
    keyword, *name = lines[index].split()
    if how == "same name":
        for other in found:
            lines[other] = f"{lines[other].split()[0]} Hips"
    elif how == "random":
        lines[index] = f"{keyword} {rng.integers(0, 10**6)}"
    elif how == "swap sides":
        text = (
            "\n".join(lines).replace("Left", "\0").replace("Right", "Left").replace("\0", "Right")
        )
        lines[:] = text.split("\n")
    elif how == "no name":
        lines[index] = keyword
    else:
        lines[index] = f"{keyword} mixamorig:{' '.join(name)}"
    return f"{how} on line {index + 1}"


def bend_motion_lines(lines: list[str], rng: Rng) -> str:
    """Make a motion line one value short or long, drop, repeat or blank it."""
    motion = _motion_index(lines)
    rows = list(range(motion + 3, len(lines)))
    if not rows:
        return "no motion lines"
    index = _choice(rng, rows)
    how = _choice(rng, ("drop a value", "add a value", "drop the line", "add a line", "blank"))
    if how == "drop a value":
        lines[index] = " ".join(lines[index].split()[:-1])
    elif how == "add a value":
        lines[index] += " 0"
    elif how == "drop the line":
        del lines[index]
    elif how == "add a line":
        lines.insert(index, lines[index])
    else:
        lines[index] = ""
    return f"{how} on line {index + 1}"


def drop_motion_keyword(lines: list[str], rng: Rng) -> str:
    """Misspell or remove the MOTION statement."""
    motion = _motion_index(lines)
    if motion < len(lines):
        lines[motion] = _choice(rng, ("", "MOTIONS", "motion", "MOTION extra"))
    return f"MOTION line {motion + 1} changed"


BVH_MUTATORS: dict[str, Callable[[list[str], Rng], str]] = {
    "delete_lines": delete_lines,
    "duplicate_lines": duplicate_lines,
    "break_braces": break_braces,
    "bend_channels": bend_channels,
    "unknown_keyword": unknown_keyword,
    "bend_frames_line": bend_frames_line,
    "bend_frame_time": bend_frame_time,
    "bend_number": bend_number,
    "huge_offsets": huge_offsets,
    "empty_hierarchy": empty_hierarchy,
    "nest_end_sites": nest_end_sites,
    "deep_joints": deep_joints,
    "extra_root": extra_root,
    "rename_joints": rename_joints,
    "bend_motion_lines": bend_motion_lines,
    "drop_motion_keyword": drop_motion_keyword,
}


def mutate_bvh(data: bytes, rng: Rng) -> tuple[str, str, bytes]:
    """One to three line-level mutations of a BVH file. Returns (mutator, what, bytes)."""
    lines = data.decode("utf-8").splitlines()
    names, descriptions = [], []
    for _ in range(int(rng.integers(1, 4))):
        if not lines:
            break
        name = _choice(rng, list(BVH_MUTATORS))
        names.append(name)
        descriptions.append(BVH_MUTATORS[name](lines, rng))
    return "+".join(names), "; ".join(descriptions), ("\n".join(lines) + "\n").encode()


def mutate(seed: SeedFile, rng: Rng) -> Mutant:
    """One case from one seed: byte-level with probability 0.35, else structure-aware."""
    if rng.random() < 0.35:
        name = _choice(rng, list(BYTE_MUTATORS))
        data, description = BYTE_MUTATORS[name](seed.data, rng)
        return Mutant(seed.name, seed.suffix, name, description, data)
    structured = mutate_json if seed.suffix == ".json" else mutate_bvh
    name, description, data = structured(seed.data, rng)
    return Mutant(seed.name, seed.suffix, name, description, data)


# --- reading a case ------------------------------------------------------------------------


class CaseTimeout(Exception):
    """A case ran longer than its time budget."""


@contextmanager
def time_limit(seconds: float):
    """Raise `CaseTimeout` in this thread after ``seconds`` of wall time (SIGALRM; only in the
    main thread, elsewhere the elapsed time alone is checked afterwards)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(signum, frame):
        raise CaseTimeout(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def recording_invariant_violations(recording: Any) -> list[str]:
    """What is wrong with a reader's result, by the promises of `Recording`/`OperatorFrame`
    and the readers (empty when nothing is)."""
    if not isinstance(recording, Recording):
        return [f"the reader returned a {type(recording).__name__}, not a Recording"]
    problems = []
    if not recording.frames:
        problems.append("no frames")
    times = np.array([frame.timestamp_s for frame in recording.frames], dtype=float)
    if not np.all(np.isfinite(times)):
        problems.append("a timestamp is not finite")
    elif len(times) > 1 and not np.all(np.diff(times) > 0):
        problems.append("timestamps are not strictly increasing")
    elif not np.isfinite(recording.rate_hz):
        problems.append(f"the frame rate is {recording.rate_hz} Hz")
    required = [int(joint) for joint in REQUIRED_JOINTS]
    for index, frame in enumerate(recording.frames):
        positions = np.asarray(frame.positions_in_world_m)
        confidence = np.asarray(frame.confidence)
        if positions.shape != (JOINT_COUNT, 3) or confidence.shape != (JOINT_COUNT,):
            problems.append(f"frame {index}: shapes {positions.shape}, {confidence.shape}")
            break
        if np.isinf(positions).any():
            problems.append(f"frame {index}: an infinite position")
        if not set(np.unique(confidence)) <= {int(level) for level in JointConfidence}:
            problems.append(f"frame {index}: confidence outside the levels")
        tracked = confidence > JointConfidence.NONE
        if not np.isfinite(positions[tracked]).all() or np.isfinite(positions[~tracked]).any():
            problems.append(f"frame {index}: tracked joints and finite positions disagree")
        if not tracked[required].any():
            problems.append(f"frame {index}: no required joint tracked")
        orientations = frame.orientations_in_world_xyzw
        if orientations is not None:
            orientations = np.asarray(orientations)
            finite = np.isfinite(orientations).all(axis=1)
            if orientations.shape != (JOINT_COUNT, 4):
                problems.append(f"frame {index}: orientations of shape {orientations.shape}")
            elif not np.allclose(np.linalg.norm(orientations[finite], axis=1), 1.0, atol=1e-6):
                problems.append(f"frame {index}: an orientation that is not a unit quaternion")
        if problems:
            break
    try:
        json.dumps(recording.metadata, allow_nan=False)
    except (TypeError, ValueError) as error:
        problems.append(f"metadata is not JSON: {error}")
    return problems


def read_case(
    path: Path, reader: Callable[[str], Any], timeout_s: float = CASE_TIMEOUT_S
) -> CaseOutcome:
    """Read one mutated file with ``reader`` and classify the ending (module doc)."""
    start = time.perf_counter()
    try:
        with time_limit(timeout_s):
            recording = reader(str(path))
    except CaseTimeout as error:
        return CaseOutcome("timeout", str(error), time.perf_counter() - start)
    except InputError as error:
        seconds = time.perf_counter() - start
        message = str(error)
        if (
            error.source != str(path)
            or "\n" in message
            or not error.problem
            or len(message) > MAX_MESSAGE_CHARS
        ):
            return CaseOutcome("bad_message", message[:300], seconds)
        return _timed(CaseOutcome("input_error", message[:300], seconds), timeout_s)
    except Exception as error:  # a crash is exactly what is being counted
        return CaseOutcome(type(error).__name__, str(error)[:300], time.perf_counter() - start)
    seconds = time.perf_counter() - start
    problems = recording_invariant_violations(recording)
    if problems:
        return CaseOutcome("invariant", "; ".join(problems)[:300], seconds)
    return _timed(CaseOutcome("accepted", f"{len(recording.frames)} frames", seconds), timeout_s)


def _timed(outcome: CaseOutcome, timeout_s: float) -> CaseOutcome:
    """A case that ended well but too late (stuck in C code, where no alarm lands) is a hang."""
    if outcome.seconds > timeout_s:
        return CaseOutcome("timeout", f"took {outcome.seconds:.1f} s", outcome.seconds)
    return outcome


def _default_reader(spec: str) -> Recording:
    from styleteleop.capture.source import load_recording

    return load_recording(spec)


def run_fuzz(
    cases: int = 1000,
    seed: int = 0,
    seeds_dir: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    *,
    reader: Callable[[str], Any] = _default_reader,
    case_timeout_s: float = CASE_TIMEOUT_S,
) -> dict:
    """Run ``cases`` seeded fuzz cases and count the crashes.

    Args:
        cases: how many mutated files to read.
        seed: the `numpy.random.Generator` seed; the same seed gives the same cases.
        seeds_dir: a folder laid out like ``eval/dev`` (``bvh/*.bvh``, ``kinect/*.json``)
            whose real files join the built-in seeds; None for the built-in seeds only.
        progress: called as ``progress(done, cases)`` after each case.
        reader: reads a file path into a `Recording` (default: `load_recording`, the CLI's
            entry point); a parameter so a test can prove that crashes are counted.
        case_timeout_s: a case that takes longer [s] is a hang.

    Returns:
        ``{"fuzz": {"cases", "crashes", "by_kind" (crash kind -> count), "outcomes" (every
        kind -> count), "by_mutator" (mutator -> [cases, crashes]), "seeds", "seed",
        "seconds", "max_case_seconds", "examples" (first crashes: seed file, mutator,
        mutation, exception type, message)}}``.
    """
    if cases < 1:
        raise ValueError(f"cases must be >= 1, got {cases}")
    if not case_timeout_s > 0:
        raise ValueError(f"case_timeout_s must be > 0, got {case_timeout_s}")
    seed_files = kinect_seed_files() + bvh_seed_files()
    if seeds_dir is not None:
        seed_files += shared_seed_files(Path(seeds_dir))
    rng = np.random.default_rng(seed)
    outcomes: Counter[str] = Counter()
    by_mutator: dict[str, list[int]] = {}
    examples: list[dict[str, str]] = []
    slowest_s = 0.0
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="styleteleop-fuzz-") as folder:
        for index in range(cases):
            mutant = mutate(seed_files[index % len(seed_files)], rng)
            path = Path(folder) / f"case{index:05d}{mutant.suffix}"
            path.write_bytes(mutant.data)
            outcome = read_case(path, reader, case_timeout_s)
            path.unlink()
            outcomes[outcome.kind] += 1
            slowest_s = max(slowest_s, outcome.seconds)
            for mutator in mutant.mutator.split("+"):
                counts = by_mutator.setdefault(mutator, [0, 0])
                counts[0] += 1
                counts[1] += int(outcome.crashed)
            if outcome.crashed and len(examples) < EXAMPLE_COUNT:
                examples.append(
                    {
                        "case": str(index),
                        "seed_file": mutant.seed_name,
                        "mutator": mutant.mutator,
                        "mutation": mutant.description[:300],
                        "exception": outcome.kind,
                        "message": outcome.detail,
                    }
                )
            if progress is not None:
                progress(index + 1, cases)
    crash_kinds = {
        kind: count for kind, count in sorted(outcomes.items()) if kind not in NOT_CRASHES
    }
    return {
        "fuzz": {
            "cases": cases,
            "crashes": sum(crash_kinds.values()),
            "by_kind": crash_kinds,
            "outcomes": dict(sorted(outcomes.items())),
            "by_mutator": dict(sorted(by_mutator.items())),
            "seeds": [seed_file.name for seed_file in seed_files],
            "seed": seed,
            "seconds": time.perf_counter() - start,
            "max_case_seconds": slowest_s,
            "examples": examples,
        }
    }


def format_fuzz_table(result: dict) -> str:
    """The fuzz result as a few aligned lines for a terminal."""
    fuzz = result["fuzz"]
    lines = [
        f"fuzz: {fuzz['cases']} cases from {len(fuzz['seeds'])} seed files (seed {fuzz['seed']}),"
        f" {fuzz['crashes']} crashes, {fuzz['seconds']:.1f} s"
        f" (slowest case {fuzz['max_case_seconds']:.2f} s)",
        "outcomes: " + ", ".join(f"{kind} {count}" for kind, count in fuzz["outcomes"].items()),
        f"{'mutator':<22}{'cases':>7}{'crashes':>9}",
    ]
    lines += [
        f"{mutator:<22}{cases:>7}{crashes:>9}"
        for mutator, (cases, crashes) in fuzz["by_mutator"].items()
    ]
    for example in fuzz["examples"]:
        lines.append(
            f"crash in case {example['case']} ({example['seed_file']}, {example['mutation']}): "
            f"{example['exception']}: {example['message']}"
        )
    return "\n".join(lines)
