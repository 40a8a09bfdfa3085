"""Open a recording by its kind: ROS bags (``.bag``, ``.db3``, ``.mcap``, a ROS 2 bag folder)
through :mod:`.rosbag`, anything else as a CARMEN log through :mod:`.carmen`."""

from __future__ import annotations

import os
from pathlib import Path

from ..core.errors import RecordingFormatError
from ..core.recording import Recording
from .carmen import read_carmen
from .rosbag import BAG_SUFFIXES, read_bag


def is_bag(path: str | os.PathLike) -> bool:
    """Whether ``path`` names a ROS bag (by suffix, or a folder holding ``metadata.yaml``)."""
    path = Path(path)
    return path.suffix in BAG_SUFFIXES or (path.is_dir() and (path / "metadata.yaml").is_file())


def read_recording(path: str | os.PathLike, *, scan_topic: str | None = None, odom_topic: str | None = None,
                   base_frame: str | None = None, gap_seconds: float | None = None) -> Recording:
    """Read a CARMEN log or a ROS bag (the topic and frame options apply to bags only)."""
    path = Path(path)
    if not path.exists():
        raise RecordingFormatError(f"{path}: recording does not exist")
    if is_bag(path):
        return read_bag(path, scan_topic=scan_topic, odom_topic=odom_topic, base_frame=base_frame,
                        gap_seconds=gap_seconds)
    if path.is_dir():
        raise RecordingFormatError(f"{path}: a folder but not a ROS 2 bag (no metadata.yaml)")
    return read_carmen(path, gap_seconds=gap_seconds)
