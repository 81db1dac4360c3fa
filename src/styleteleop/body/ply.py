"""A small PLY point-cloud reader: the vertex x, y, z of ASCII and binary PLY files.

Chosen over the `plyfile` package: the body measurement needs only vertex positions, and
these ~60 lines of NumPy avoid a dependency. Supported: ``ascii``, ``binary_little_endian``
and ``binary_big_endian``; the vertex element may come after other elements in ASCII, and in
binary after elements of fixed-size (non-list) properties. Units are the file's (depth
cameras write metres; say so to the caller).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from styleteleop.errors import InputError

_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}  # fmt: skip


def read_ply_points(path: str | Path) -> np.ndarray:
    """(N, 3) float64 vertex positions of a PLY file.

    Raises:
        InputError: not a PLY file, an unsupported layout, no x/y/z, or truncated data.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise InputError(str(path), "", f"cannot read: {error.strerror}") from None
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise InputError(str(path), "line 1", "not a PLY file (no 'ply' ... 'end_header')")
    body_start = data.index(b"\n", end) + 1
    header = data[:end].decode("ascii", errors="replace").splitlines()
    file_format = None
    elements: list[tuple[str, int, list[tuple[str, str | None]]]] = []
    for number, line in enumerate(header, start=1):
        words = line.split()
        if not words or words[0] in ("ply", "comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2:
            file_format = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements and len(words) >= 3:
            if words[1] == "list":
                elements[-1][2].append((words[-1], None))
            elif words[1] in _PLY_TYPES:
                elements[-1][2].append((words[2], _PLY_TYPES[words[1]]))
            else:
                raise InputError(str(path), f"line {number}", f"unknown type {words[1]!r}")
        else:
            raise InputError(str(path), f"line {number}", f"cannot parse header: {line!r}")
    if file_format not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise InputError(str(path), "header", f"unsupported format {file_format!r}")
    names = [name for name, _, _ in elements]
    if "vertex" not in names:
        raise InputError(str(path), "header", "no vertex element")
    vertex_index = names.index("vertex")
    count, properties = elements[vertex_index][1], elements[vertex_index][2]
    property_names = [name for name, _ in properties]
    missing = [axis for axis in "xyz" if axis not in property_names]
    if missing:
        raise InputError(str(path), "vertex", f"no property {', '.join(missing)}")
    columns = [property_names.index(axis) for axis in "xyz"]

    if file_format == "ascii":
        lines = data[body_start:].decode("ascii", errors="replace").splitlines()
        skip = sum(n for _, n, _ in elements[:vertex_index])
        rows = lines[skip : skip + count]
        if len(rows) < count:
            raise InputError(str(path), "vertex", f"{len(rows)} of {count} vertices present")
        try:
            table = np.array([row.split()[: len(properties)] for row in rows], dtype=np.float64)
        except ValueError:
            raise InputError(str(path), "vertex", "a vertex line is not numbers") from None
        if table.shape != (count, len(properties)):
            raise InputError(str(path), "vertex", "a vertex line has too few values")
        return table[:, columns]

    order = "<" if file_format == "binary_little_endian" else ">"
    offset = body_start
    for name, n, props in elements[:vertex_index]:
        if any(kind is None for _, kind in props):
            raise InputError(str(path), f"element {name}", "list properties before vertex")
        offset += n * np.dtype([(p, order + k) for p, k in props]).itemsize
    if any(kind is None for _, kind in properties):
        raise InputError(str(path), "vertex", "list properties in vertex are not supported")
    dtype = np.dtype([(p, order + k) for p, k in properties])
    if len(data) < offset + count * dtype.itemsize:
        raise InputError(str(path), "vertex", "file ends before the last vertex")
    table = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
    return np.stack([table[axis].astype(np.float64) for axis in "xyz"], axis=1)
