"""Benchmark relation files (``.relations``, Kümmerle et al. 2009): ``t1 t2 x y z roll pitch yaw``.

One relation per line: the pose at time ``t2`` (s) seen from the frame of the pose at ``t1``,
translation ``x y z`` in metres, rotation ``roll pitch yaw`` in radians. For 2D data sets
``z``, ``roll`` and ``pitch`` are 0 and are ignored. Blank lines and ``#`` comments are skipped.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..core.errors import RecordingFormatError, brief
from ..core.recording import Relations

FIELDS = ("t1", "t2", "x", "y", "z", "roll", "pitch", "yaw")


def read_relations(path: str | os.PathLike) -> Relations:
    """Read a relations file; raises :class:`RecordingFormatError` naming the line and field."""
    path = Path(path)
    if not path.is_file():
        raise RecordingFormatError(f"{path}: relations file does not exist")
    rows = []
    with path.open("r", encoding="utf-8", errors="replace") as handle:
        for lineno, text in enumerate(handle, start=1):
            fields = text.split()
            if not fields or fields[0].startswith("#"):
                continue
            if len(fields) != len(FIELDS):
                raise RecordingFormatError(
                    f"{path}:{lineno}: expected {len(FIELDS)} fields ({' '.join(FIELDS)}), got {len(fields)}"
                )
            row = []
            for name, value in zip(FIELDS, fields, strict=True):
                try:
                    v = float(value)
                except ValueError:
                    raise RecordingFormatError(
                        f"{path}:{lineno}: field '{name}' is {brief(value)}, expected a number"
                    ) from None
                if not math.isfinite(v):
                    raise RecordingFormatError(f"{path}:{lineno}: field '{name}' is {value}, expected a finite number")
                row.append(v)
            rows.append(row)
    if not rows:
        raise RecordingFormatError(f"{path}: no relations found")
    a = np.array(rows)
    return Relations(a[:, 0], a[:, 1], a[:, [2, 3, 7]])
