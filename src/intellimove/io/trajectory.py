"""Trajectory files: one pose per line, ``timestamp x y theta`` (s, m, m, rad; map frame).

Lines starting with ``#`` are comments (the writer puts what made the file there); numbers
are separated by white space. ``numpy.loadtxt(path)`` reads the file as it is.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.errors import RecordingFormatError
from ..core.recording import Trajectory
from .atomic import atomic_file


def write_trajectory(path: str | os.PathLike, trajectory: Trajectory, *, comments: Sequence[str] = ()) -> Path:
    """Write ``trajectory`` (atomically) with ``comments`` as ``#`` lines at the top."""
    path = Path(path)
    lines = [f"# {c}" for c in comments]
    lines.append("# timestamp x y theta  (s, m, m, rad; pose of the robot base in the map frame)")
    for t, (x, y, th) in zip(trajectory.timestamps, trajectory.poses, strict=True):
        lines.append(f"{t:.6f} {x:.6f} {y:.6f} {th:.6f}")
    with atomic_file(path, "w") as handle:
        handle.write("\n".join(lines) + "\n")
    return path


def read_trajectory(path: str | os.PathLike) -> Trajectory:
    """Read a trajectory file; raises :class:`RecordingFormatError` naming the bad line."""
    path = Path(path)
    if not path.is_file():
        raise RecordingFormatError(f"{path}: trajectory file does not exist")
    rows = []
    for lineno, text in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), start=1):
        fields = text.split()
        if not fields or fields[0].startswith("#"):
            continue
        if len(fields) != 4:
            raise RecordingFormatError(f"{path}:{lineno}: expected 4 fields (timestamp x y theta), got {len(fields)}")
        try:
            row = [float(v) for v in fields]
        except ValueError:
            raise RecordingFormatError(f"{path}:{lineno}: expected numbers (timestamp x y theta)") from None
        if not all(math.isfinite(v) for v in row):
            raise RecordingFormatError(f"{path}:{lineno}: expected finite numbers")
        rows.append(row)
    a = np.array(rows).reshape(-1, 4)
    return Trajectory(a[:, 0], a[:, 1:])
