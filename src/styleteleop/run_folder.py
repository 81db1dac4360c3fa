"""A run folder: everything one run produced, written as the run goes.

Layout (all JSON, SI units):
  config.json        the configuration the run used (written first)
  events.jsonl       one event per line (falls, pushes, bound hits, resets), flushed as they come
  trajectory.jsonl   the character's (and reference's) state, one control tick per line,
                     flushed every `flush_every` lines
  metrics.json       the run's metrics, written when the run closes
  operator.k4a.json  the operator frames the run consumed (Azure Kinect JSON), at close

Whole files are written to a temporary name and renamed, so a file is complete or absent;
the line files survive any interruption up to their last flushed line.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from enum import Enum
from pathlib import Path
from typing import IO, Any

import numpy as np


def to_jsonable(value: Any) -> Any:
    """Plain JSON types for arrays, NumPy scalars, enums (their value) and non-finite floats
    (null: JSON has no NaN), recursively through dicts, lists and tuples."""
    # The types a trajectory record is made of, tested first by exact type: this runs on
    # every control tick (the general checks below cost ~1 us per value).
    kind = type(value)
    if kind is float:
        return value if math.isfinite(value) else None  # JSON has no NaN/inf: "not available"
    if kind is np.ndarray:
        return value.tolist()
    if kind is str or kind is bool or kind is int or value is None:
        return value
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(key): to_jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_json_atomic(path: Path, payload: Any) -> None:
    """Write JSON to a temporary file beside ``path`` and rename it into place."""
    path = Path(path)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            json.dump(to_jsonable(payload), stream, indent=2, allow_nan=False)
            stream.write("\n")
        os.chmod(temporary, 0o666 & ~_umask())  # mkstemp makes it 0600; files follow the umask
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


# json.dumps(record, allow_nan=False) builds this encoder on every call; one serves every line.
_LINE_ENCODER = json.JSONEncoder(allow_nan=False)


class JsonLines:
    """A JSON-lines file written from the start, flushed every ``flush_every`` records."""

    def __init__(self, path: Path, flush_every: int = 1) -> None:
        self.path = Path(path)
        self._stream: IO[str] = self.path.open("w", encoding="utf-8")
        self._flush_every = flush_every
        self._pending = 0
        self.count = 0  # records appended

    def append(self, record: dict[str, Any]) -> None:
        self._stream.write(_LINE_ENCODER.encode(to_jsonable(record)) + "\n")
        self.count += 1
        self._pending += 1
        if self._pending >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        self._stream.flush()
        self._pending = 0

    def close(self) -> None:
        if not self._stream.closed:
            self._stream.close()


class RunFolder:
    """Creates the folder and its line files; `close` writes the final files."""

    def __init__(self, path: Path, config: dict[str, Any], flush_every: int = 133) -> None:
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        write_json_atomic(self.path / "config.json", config)
        self.events = JsonLines(self.path / "events.jsonl", flush_every=1)
        self.trajectory = JsonLines(self.path / "trajectory.jsonl", flush_every=flush_every)

    def close(self, metrics: dict[str, Any]) -> None:
        self.events.close()
        self.trajectory.close()
        write_json_atomic(self.path / "metrics.json", metrics)


def read_json_lines(path: Path) -> list[dict[str, Any]]:
    """Every complete line of a JSON-lines file (a cut-off last line is ignored)."""
    records = []
    with Path(path).open(encoding="utf-8") as stream:
        for line in stream:
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                break
    return records
