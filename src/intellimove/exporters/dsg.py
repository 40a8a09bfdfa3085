"""Semantic maps written as Hydra / Spark-DSG scene graphs.

:func:`map_to_dsg` writes a map as a Spark-DSG v1.1 JSON document: rooms (layer 4), places
sampled on a 0.3 m lattice of each room's free cells with their clearance as ``distance``
(layer 3, at ``slice_height`` above a floor at z = 0), one place per door named
``door:N`` joined to places on both sides, objects (layer 2) under the nearest place of their
room, and label spaces for objects and room categories. A map keeps no object heights, so
each object node stands on the floor: centre z = half its height (0 when unknown).
IntelliMove's own fields (door width, object id/size/source/confidence, room category) ride in
each node's ``metadata.intellimove`` so a round trip keeps them; other tools ignore them.
:func:`intellimove.importers.dsg.dsg_to_map` reads such a document back;
:func:`intellimove.io.dsg.write_dsg_json` writes it to disk.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..core.grid import OccupancyGrid
from ..core.semantic_map import SemanticMap
from ..core.vocabulary import VOCABULARY
from ..importers.dsg import DEFAULT_SLICE_HEIGHT
from ..io.dsg import OBJECTS_LAYER, PLACES_LAYER, ROOMS_LAYER, WRITE_VERSION, symbol_value
from ..io.quaternion import yaw_quaternion
from ..rooms import clearance

#: Lattice spacing (m) of the places :func:`map_to_dsg` writes.
PLACE_SPACING = 0.3


def _quat(yaw: float) -> dict[str, float]:
    return dict(zip("wxyz", yaw_quaternion(yaw), strict=True))


def _box(center: tuple[float, float, float] | None, dims: tuple[float, float, float] | None,
         yaw: float = 0.0) -> dict:
    if center is None or dims is None or not all(v > 0 for v in dims):
        return {"dimensions": [0.0, 0.0, 0.0], "type": "INVALID", "world_P_center": [0.0, 0.0, 0.0],
                "world_R_center": _quat(0.0)}
    return {"dimensions": [float(v) for v in dims], "type": "OBB" if yaw else "AABB",
            "world_P_center": [float(v) for v in center], "world_R_center": _quat(yaw)}


def _color(rgb: tuple[int, int, int]) -> dict[str, int]:
    return {"a": 255, "b": rgb[2], "g": rgb[1], "r": rgb[0]}


def _common(name: str, position: tuple[float, float, float], label: int, meta: dict, kind: str, box: dict,
            rgb: tuple[int, int, int] = (0, 0, 0)) -> dict:
    return {"bounding_box": box, "color": _color(rgb), "is_active": False, "is_predicted": False,
            "last_update_time_ns": 0, "metadata": {"intellimove": meta}, "name": name,
            "position": [float(v) for v in position],
            "semantic_feature": {"cols": 0, "data": None, "rows": 0}, "semantic_label": label, "type": kind}


def _place(name: str, position: tuple[float, float, float], distance: float, meta: dict) -> dict:
    a = _common(name, position, 0, meta, "PlaceNodeAttributes", _box(None, None))
    a.update({"active_frontier": False, "anti_frontier": False, "deformation_connections": [],
              "distance": float(distance), "frontier_scale": [0.0, 0.0, 0.0], "mesh_vertex_labels": [],
              "need_cleanup": False, "num_basis_points": 0, "num_frontier_voxels": 0,
              "orientation": _quat(0.0), "pcl_mesh_connections": [], "real_place": True,
              "voxblox_mesh_connections": []})
    return a


def map_to_dsg(smap: SemanticMap, *, slice_height: float = DEFAULT_SLICE_HEIGHT,
               spacing: float = PLACE_SPACING) -> dict[str, Any]:
    """``smap`` as a Spark-DSG v1.1 JSON document (see the module docstring).

    Places sit at z = ``slice_height`` above a floor at z = 0 (``metadata.intellimove.floor_z``),
    so :func:`~intellimove.importers.dsg.dsg_to_map` with the same slice height cuts them at their full radius.
    """
    g = smap.grid
    res = g.resolution
    free = g.free
    clear = clearance(free) * res - res / 2  # centre of the cell to the edge of the nearest non-free cell
    step = max(1, round(spacing / res))
    nodes: list[dict] = []
    edges: list[tuple[int, int]] = []
    obj_labels = sorted({o.label for o in smap.objects.values()})
    obj_label_id = {lab: k for k, lab in enumerate(obj_labels)}
    cats = [c for c in VOCABULARY]
    for c in sorted({r.category for r in smap.rooms.values()} - set(cats)):
        cats.append(c)
    cat_id = {c: k for k, c in enumerate(cats)}

    def node(symbol: int, layer: int, attrs: dict) -> int:
        nodes.append({"attributes": attrs, "id": symbol, "layer": layer, "partition": 0})
        return symbol

    place_index = 0
    room_places: dict[int, list[tuple[int, float, float]]] = {}
    lattice: dict[tuple[int, int], int] = {}
    for r in smap.rooms.values():
        z = slice_height
        rows, cols = np.nonzero(smap.room_labels == r.id)
        xs, ys = g.cell_to_world(rows, cols)
        box = _box((float(xs.mean()), float(ys.mean()), 0.0),
                   (float(np.ptp(xs)) + res, float(np.ptp(ys)) + res, 0.0)) if len(rows) else _box(None, None)
        meta = {"id": r.id, "name": r.name, "category": r.category, "label": r.label, "area": r.area}
        node(symbol_value("R", r.id), ROOMS_LAYER, _common(r.name, (*r.anchor, z), cat_id[r.category], meta,
                                                           "RoomNodeAttributes", box) |
             {"semantic_class_probabilities": {}})
        keep = (rows % step == 0) & (cols % step == 0) & free[rows, cols] & (clear[rows, cols] >= res)
        for row, col, x, y in zip(rows[keep], cols[keep], xs[keep], ys[keep], strict=True):
            place_index += 1
            sym = node(symbol_value("p", place_index), PLACES_LAYER,
                       _place("", (float(x), float(y), z), float(clear[row, col]), {}))
            lattice[(int(row), int(col))] = sym
            room_places.setdefault(r.id, []).append((sym, float(x), float(y)))
            edges.append((symbol_value("R", r.id), sym))
    room_at = smap.room_labels
    for (row, col), sym in lattice.items():  # 8-neighbours of one room along free cells
        for dr, dc in ((0, step), (step, 0), (step, step), (step, -step)):
            other = lattice.get((row + dr, col + dc))
            if other is None or room_at[row, col] != room_at[row + dr, col + dc]:
                continue
            n = step + 1
            rr = np.linspace(row, row + dr, n).round().astype(int)
            cc = np.linspace(col, col + dc, n).round().astype(int)
            if free[rr, cc].all():
                edges.append((sym, other))
    for d in smap.doors.values():
        place_index += 1
        row, col = (int(v) for v in g.world_to_cell(*d.center))
        inside = g.in_bounds(row, col) and free[row, col]
        radius = min(d.width / 2, float(clear[row, col])) if inside else d.width / 2
        meta = {"id": d.id, "width": d.width, "yaw": d.yaw, "kind": d.kind.value, "open": d.is_open,
                "rooms": list(d.rooms)}
        sym = node(symbol_value("p", place_index), PLACES_LAYER,
                   _place(f"door:{d.id}", (d.center[0], d.center[1], slice_height), max(radius, res), meta))
        edges.append((symbol_value("R", d.rooms[0]), sym))
        for rid in d.rooms:  # the nearest places of each side that the door sees along free cells
            cand = sorted(room_places.get(rid, []), key=lambda t: math.dist((t[1], t[2]), d.center))
            joined = 0
            for other, x, y in cand[:12]:
                if math.dist((x, y), d.center) > 1.5 or joined >= 2:
                    break
                if _free_segment(g, free, d.center, (x, y)):
                    edges.append((sym, other))
                    joined += 1
    for o in smap.objects.values():
        z = o.size[2] / 2 if o.size[2] > 0 else 0.0
        dims = o.size if all(v > 0 for v in o.size) else None
        meta = {"id": o.id, "label": o.label, "yaw": o.yaw, "size": list(o.size), "room": o.room,
                "confidence": o.confidence, "source": o.source}
        place_index += 1
        sym = node(symbol_value("O", place_index), OBJECTS_LAYER,
                   _common(o.label, (o.x, o.y, z), obj_label_id[o.label], meta, "ObjectNodeAttributes",
                           _box((o.x, o.y, z), dims, o.yaw)) |
                   {"mesh_connections": [], "registered": False, "world_R_object": _quat(o.yaw)})
        cand = room_places.get(o.room, []) if o.room is not None else []
        if not cand:
            cand = [t for ts in room_places.values() for t in ts]
        if cand:
            nearest = min(cand, key=lambda t: math.dist((t[1], t[2]), (o.x, o.y)))
            edges.append((nearest[0], sym))
    seen: set[tuple[int, int]] = set()
    edge_docs = []
    for a, b in edges:
        key = (min(a, b), max(a, b))
        if key in seen or a == b:
            continue
        seen.add(key)
        edge_docs.append({"info": {"metadata": {}, "type": "EdgeAttributes", "weight": 1.0, "weighted": False},
                          "source": a, "target": b})
    major, minor, patch = WRITE_VERSION
    keys = [{"layer": layer, "partition": 0} for layer in (2, 3, 4, 5)]
    return {
        "SPARK_DSG_header": {"project_name": "main", "version": {"major": major, "minor": minor, "patch": patch}},
        "directed": False,
        "edges": edge_docs,
        "layer_keys": keys,
        "layer_names": {"AGENTS": {"layer": 2, "partition": 0}, "BUILDINGS": {"layer": 5, "partition": 0},
                        "OBJECTS": {"layer": 2, "partition": 0}, "PLACES": {"layer": 3, "partition": 0},
                        "ROOMS": {"layer": 4, "partition": 0}},
        "metadata": {"labelspaces": {f"_l{OBJECTS_LAYER}p0": [[k, lab] for lab, k in obj_label_id.items()],
                                     f"_l{ROOMS_LAYER}p0": [[k, c] for c, k in cat_id.items()]},
                     "intellimove": {"floor_z": 0.0, "slice_height": slice_height, "resolution": res,
                                     "robot_radius": smap.robot_radius}},
        "multigraph": False,
        "nodes": nodes,
    }


def _free_segment(grid: OccupancyGrid, free: np.ndarray, a: tuple[float, float], b: tuple[float, float]) -> bool:
    n = max(2, math.ceil(math.dist(a, b) / (grid.resolution / 2)) + 1)
    t = np.linspace(0.0, 1.0, n)
    rows, cols = grid.world_to_cell(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
    ok = grid.in_bounds(rows, cols)
    return bool(ok.all() and free[rows, cols].all())
