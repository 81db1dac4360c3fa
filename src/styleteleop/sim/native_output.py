"""Silence what PyBullet's C code prints (its build time at import, URDF parser warnings).

Those lines go straight to the process's stdout and stderr file descriptors, below Python,
so `styleteleop inspect --json | jq` would read them as output. Redirecting the two
descriptors to /dev/null around the noisy calls, and flushing C's buffers before restoring
them, keeps the command's output to what it prints itself.
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

_LIBC = ctypes.CDLL(None)


@contextmanager
def native_output_silenced() -> Iterator[None]:
    """Within the block, anything written to file descriptors 1 and 2 is discarded."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = [os.dup(1), os.dup(2)]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        _LIBC.fflush(None)  # C's buffered output goes to /dev/null, not to the restored fds
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for descriptor in (*saved, devnull):
            os.close(descriptor)
