"""A tiny synthetic Open-RMF building: two (or three) levels of two rooms joined by a door,
one or two lifts, the upper levels' drawings shifted (registered through fiducials)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

S = 0.05  # metres per drawing pixel
SHIFT = (2.0, -1.0)  # metres the upper levels' drawings are shifted by


def _px(x: float, y: float, shift: tuple[float, float] = (0.0, 0.0)) -> list[float]:
    """A map-frame point (m) as drawing pixels (y down)."""
    return [round((x + shift[0]) / S, 3), round(-(y + shift[1]) / S, 3)]


def level(names: dict[str, tuple[float, float]], *, shift: tuple[float, float] = (0.0, 0.0),
          elevation: float = 0.0) -> dict[str, Any]:
    """12 m x 8 m, a wall at x = 6 m with a 1 m door at y = 3.5..4.5."""
    pts = [(0, 0), (12, 0), (12, 8), (0, 8), (6, 0), (6, 3.5), (6, 4.5), (6, 8)]
    verts = [[*_px(x, y, shift), 0.0, ""] for x, y in pts]
    for name, (x, y) in names.items():
        verts.append([*_px(x, y, shift), 0.0, name])
    fid = [[*_px(x, y, shift), name] for name, (x, y) in (("a", (0, 0)), ("b", (12, 0)), ("c", (12, 8)))]
    return {
        "elevation": elevation,
        "drawing": {"filename": "none.png"},
        "vertices": verts,
        "walls": [[0, 1, {}], [1, 2, {}], [2, 3, {}], [3, 0, {}], [4, 5, {}], [6, 7, {}]],
        "doors": [[5, 6, {"name": [1, "door1"], "type": [1, "hinged"]}]],
        "floors": [{"vertices": [0, 1, 2, 3], "parameters": {}}],
        "measurements": [[0, 1, {"distance": [3, 12.0]}]],
        "fiducials": fid,
    }


def lift(x: float, y: float, levels: list[str], *, door_y: float = -0.8) -> dict[str, Any]:
    """A 1.6 m cabin centred at map point (x, y) of the reference level, door on its -y side."""
    return {"width": 1.6, "depth": 1.6, "x": _px(x, y)[0], "y": _px(x, y)[1], "yaw": 0.0,
            "reference_floor_name": "L1", "doors": {"d": {"door_type": 2, "motion_axis_orientation": 0,
                                                           "width": 1.0, "x": 0.0, "y": door_y}},
            "level_doors": {lv: ["d"] for lv in levels}}


def building_doc(n_levels: int = 2, lifts: dict[str, dict] | None = None) -> dict[str, Any]:
    levels = {"L1": level({"lobby": (3.0, 3.0), "kitchen": (9.0, 4.0), "L1_charger": (10.0, 2.0)})}
    for k in range(2, n_levels + 1):
        levels[f"L{k}"] = level({f"L{k}_library": (9.0, 4.0)}, shift=SHIFT, elevation=4.0 * (k - 1))
    return {"coordinate_system": "reference_image", "name": "tiny", "levels": levels,
            "lifts": lifts if lifts is not None else {"lift A": lift(3.0, 6.0, list(levels))}}


def write(path: Path, doc: dict[str, Any]) -> Path:
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path
