"""Open-RMF ``*.building.yaml`` (traffic-editor format) -> one floor per level plus its lifts.

Each level is rasterised into the metric layer of its own floor, in that level's map frame:

* the level's scale (metres per drawing pixel) is the mean of its ``measurements``
  (``distance`` in metres over the pixel length of the pair of vertices); a level without
  measurements takes the scale of the reference level;
* drawing pixels become metres as ``x = px * s``, ``y = -py * s`` (the drawing's y axis points
  down; ``coordinate_system: reference_image``), so the map frame has x right and y up;
* cells outside every ``floors`` polygon (or inside a level's ``holes``) are unknown, inside
  are free; ``walls`` are drawn as occupied segments :data:`WALL_THICKNESS` thick; ``doors``
  are cut open across the wall; each lift cabin that stops on the level is drawn (free inside,
  walls around, open on the side of its door for that level);
* rooms follow the drawing: they are the free components of the level with every drawn door
  shut, each segmented on its own (:func:`intellimove.rooms.segment_rooms`), so only space the
  drawing leaves open is split by the segmentation; each drawn door whose two sides are two
  rooms is a ``Door`` between them at the drawn door's middle, with its width (``source_id``
  its name); a cabin is one room (category ``elevator``, named after the lift);
* free pockets under :data:`POCKET_AREA` with no door (inside a column's walls, between a lift
  shaft and its cabin) are drawn occupied: they are not rooms;
* named vertices name the room they stand in (the level prefix ``L2_`` and underscores
  dropped: ``L2_master_suite`` -> ``master suite``); a second name in one room, and every
  charger or parking spot, becomes a place (an object labelled with its name) inside the room.

Levels are registered through their ``fiducials`` (points of the same name on several levels):
a similarity transform from each level's frame to the reference level's frame (the lift's
``reference_floor_name``, else the first level) places each lift cabin, given on the reference
level, on every level it stops at (a level is a stop when one of the cabin's doors opens on it,
``level_doors``). Floors keep their own frames; the stops carry the cabin's pose in each.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from ..core.errors import MapFormatError, brief
from ..core.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from ..core.semantic_map import Door, DoorKind, ObjectInstance, SemanticMap
from ..core.vocabulary import normalise_label
from ..io.building import read_yaml
from ..rooms import (
    DEFAULT_METHOD,
    RoomSegmentation,
    find_doors,
    grow,
    relabel,
    room_anchor_area,
    room_layer,
    segment_rooms,
)
from .limits import check_raster, check_resolution

#: Wall thickness drawn on the grid (m).
WALL_THICKNESS = 0.15
#: Free margin kept around the level's geometry (m).
MARGIN = 1.0
#: Default grid resolution (m/cell) of RMF levels: building-scale maps whose open halls reach
#: 2000 m² (the clinic), where the per-room geodesic fields of 0.05 m cells take minutes to build
#: (robot radius 0.2 m = 2 cells, RMF doors >= 0.9 m = 9 cells).
RMF_RESOLUTION = 0.1
#: Largest building file read (bytes).
MAX_BYTES = 16 * 1024 * 1024
_PLACE_WORDS = ("charger", "parking", "patrol", "dock", "spawn")


@dataclass(frozen=True)
class RmfLift:
    """A lift read from the file: ``name`` and one stop per level it serves, each
    ``(level, room id, x, y, yaw)`` in that level's map frame (m, radians)."""

    name: str
    stops: tuple[tuple[str, int, float, float, float], ...]


@dataclass(frozen=True)
class RmfLevel:
    """One level: ``name``, ``elevation`` (m), its map (layers only, no graph edges) and its
    transform to the reference level (``scale``, ``rotation`` radians, ``offset`` metres)."""

    name: str
    elevation: float
    map: SemanticMap
    scale: float
    to_reference: tuple[float, float, float, float]  # (scale, rotation, tx, ty)


@dataclass(frozen=True)
class RmfBuilding:
    """What :func:`read_rmf_building` made of one file."""

    name: str
    source: str
    levels: tuple[RmfLevel, ...]
    lifts: tuple[RmfLift, ...]
    warnings: tuple[str, ...] = field(default_factory=tuple)


def looks_like_rmf(path: Path) -> bool:
    """Whether ``path`` is named ``*.building.yaml`` (never raises)."""
    return path.name.endswith(".building.yaml")


def _param(params: Any, key: str, default: Any = None) -> Any:
    if isinstance(params, dict) and isinstance(params.get(key), list) and len(params[key]) == 2:
        return params[key][1]
    return default


class _Level:
    """One level's geometry in its own map frame (metres)."""

    def __init__(self, where: str, name: str, node: Any, flip: float) -> None:
        self.where = f"{where}: level {name!r}"
        self.name = name
        if not isinstance(node, dict):
            raise MapFormatError(f"{self.where}: expected a mapping, got {brief(node)}")
        self.node = node
        self.flip = flip
        elevation = node.get("elevation", 0.0)
        if isinstance(elevation, bool) or not isinstance(elevation, int | float) or not math.isfinite(elevation):
            raise MapFormatError(f"{self.where}: elevation must be a finite number of metres, got {brief(elevation)}")
        self.elevation = float(elevation)
        verts = node.get("vertices", [])
        if not isinstance(verts, list):
            raise MapFormatError(f"{self.where}: vertices must be a list, got {brief(verts)}")
        px = []
        self.names: list[tuple[int, str, Any]] = []
        for i, v in enumerate(verts):
            if not isinstance(v, list) or len(v) < 2 or not all(
                    isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c) for c in v[:2]):
                raise MapFormatError(f"{self.where}: vertex {i} must be [x, y, ...] with finite pixel coordinates, "
                                     f"got {brief(v)}")
            px.append((float(v[0]), float(v[1])))
            if len(v) > 3 and isinstance(v[3], str) and v[3].strip():
                self.names.append((i, v[3].strip(), v[4] if len(v) > 4 else {}))
        self.px = np.array(px, dtype=float).reshape(-1, 2)
        self.scale = self._measured_scale()

    def _index(self, i: Any, what: str) -> int:
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(self.px):
            raise MapFormatError(f"{self.where}: {what} names vertex {brief(i)}; the level has {len(self.px)} vertices")
        return i

    def _measured_scale(self) -> float | None:
        ratios = []
        for k, m in enumerate(self.node.get("measurements") or []):
            if not isinstance(m, list) or len(m) < 3:
                raise MapFormatError(f"{self.where}: measurement {k} must be [v1, v2, {{distance: [3, metres]}}]")
            a, b = self._index(m[0], f"measurement {k}"), self._index(m[1], f"measurement {k}")
            dist = _param(m[2], "distance")
            pix = float(np.hypot(*(self.px[a] - self.px[b])))
            if not isinstance(dist, int | float) or isinstance(dist, bool) or not 0 < dist < math.inf or pix <= 0:
                raise MapFormatError(f"{self.where}: measurement {k} needs a distance > 0 m between two distinct "
                                     f"vertices, got {brief(dist)} over {pix:.1f} px")
            ratios.append(float(dist) / pix)
        return float(np.mean(ratios)) if ratios else None

    def metres(self, px: np.ndarray) -> np.ndarray:
        assert self.scale is not None
        return np.stack([px[..., 0] * self.scale, px[..., 1] * self.flip * self.scale], axis=-1)

    @property
    def xy(self) -> np.ndarray:
        return self.metres(self.px)

    def fiducials(self) -> dict[str, np.ndarray]:
        out = {}
        for k, f in enumerate(self.node.get("fiducials") or []):
            if not isinstance(f, list) or len(f) < 3 or not all(
                    isinstance(c, int | float) and not isinstance(c, bool) and math.isfinite(c) for c in f[:2]):
                raise MapFormatError(f"{self.where}: fiducial {k} must be [x, y, name], got {brief(f)}")
            out[str(f[2])] = self.metres(np.array([float(f[0]), float(f[1])]))
        return out

    def pairs(self, key: str) -> list[tuple[int, int, Any]]:
        items = self.node.get(key) or []
        if not isinstance(items, list):
            raise MapFormatError(f"{self.where}: {key} must be a list, got {brief(items)}")
        out = []
        for k, it in enumerate(items):
            if not isinstance(it, list) or len(it) < 2:
                raise MapFormatError(f"{self.where}: {key} {k} must be [v1, v2, {{params}}], got {brief(it)}")
            out.append((self._index(it[0], f"{key} {k}"), self._index(it[1], f"{key} {k}"),
                        it[2] if len(it) > 2 else {}))
        return out

    def polygons(self, key: str = "floors") -> list[np.ndarray]:
        """The level's ``floors`` (or ``holes``) polygons, map frame (m)."""
        what = key.removesuffix("s")
        items = self.node.get(key) or []
        if not isinstance(items, list):
            raise MapFormatError(f"{self.where}: {key} must be a list, got {brief(items)}")
        out = []
        for k, fl in enumerate(items):
            idx = fl.get("vertices") if isinstance(fl, dict) else None
            if not isinstance(idx, list) or len(idx) < 3:
                raise MapFormatError(f"{self.where}: {what} {k} needs a list of at least 3 vertex indices")
            out.append(self.xy[[self._index(i, f"{what} {k}") for i in idx]])
        return out

    def holes(self) -> list[np.ndarray]:
        """The level's ``holes`` polygons (cut out of every floor), map frame (m)."""
        return self.polygons("holes")


def _similarity(src: np.ndarray, dst: np.ndarray) -> tuple[float, float, float, float]:
    """Least-squares similarity ``dst ~ s R(theta) src + t`` (Umeyama): ``(s, theta, tx, ty)``."""
    mu_s, mu_d = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - mu_s, dst - mu_d
    cov = b.T @ a / len(src)
    u, d, vt = np.linalg.svd(cov)
    sign = np.eye(2)
    if np.linalg.det(u @ vt) < 0:
        sign[1, 1] = -1
    rot = u @ sign @ vt
    var = (a**2).sum() / len(src)
    s = float(np.trace(np.diag(d) @ sign) / var) if var > 0 else 1.0
    t = mu_d - s * rot @ mu_s
    return s, math.atan2(rot[1, 0], rot[0, 0]), float(t[0]), float(t[1])


def _apply_inverse(tf: tuple[float, float, float, float], p: np.ndarray) -> np.ndarray:
    s, th, tx, ty = tf
    c, sn = math.cos(th), math.sin(th)
    q = (p - np.array([tx, ty])) / s
    return np.array([c * q[0] + sn * q[1], -sn * q[0] + c * q[1]])


@dataclass
class _Cabin:
    name: str
    center: np.ndarray  # level frame (m)
    yaw: float
    width: float
    depth: float
    doors: list[tuple[float, float, float]]  # (x, y, width) in the cabin frame (m)

    def corners(self, grow: float = 0.0) -> np.ndarray:
        w, d = self.width / 2 + grow, self.depth / 2 + grow
        local = np.array([[-w, -d], [w, -d], [w, d], [-w, d]])
        return self.to_level(local)

    def to_level(self, local: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s], [s, c]])
        return local @ rot.T + self.center

    def door_segments(self) -> list[np.ndarray]:
        """Each door as its two ends on the cabin wall (level frame), side chosen as RMF does."""
        out = []
        for x, y, width in self.doors:
            if abs(abs(x) - self.width / 2) <= abs(abs(y) - self.depth / 2):
                wx = math.copysign(self.width / 2, x)
                ends = np.array([[wx, y - width / 2], [wx, y + width / 2]])
            else:
                wy = math.copysign(self.depth / 2, y)
                ends = np.array([[x - width / 2, wy], [x + width / 2, wy]])
            out.append(self.to_level(ends))
        return out


def _number(where: str, node: dict, key: str, *, positive: bool = False) -> float:
    v = node.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or (positive and v <= 0):
        raise MapFormatError(f"{where}: {key} must be a finite number{' > 0' if positive else ''}, got {brief(v)}")
    return float(v)


def _read_yaml(path: Path) -> dict[str, Any]:
    doc = read_yaml(path, max_bytes=MAX_BYTES, what="building file")
    if not isinstance(doc, dict) or not isinstance(doc.get("levels"), dict) or not doc["levels"]:
        raise MapFormatError(f"{path}: expected a traffic-editor building with a non-empty 'levels' mapping")
    return doc


def read_rmf_building(path: str | os.PathLike, *, resolution: float = RMF_RESOLUTION,
                      method: str = DEFAULT_METHOD) -> RmfBuilding:
    """Read and rasterise an Open-RMF building file (see the module docstring). Returns the
    levels (lowest first) with their maps (no graph edges) and the lifts with their stops.
    Raises :class:`MapFormatError` naming the file and field on bad input (a lift that serves
    no level of the file, a level without scale, a vertex index out of range...)."""
    path = Path(path)
    where = str(path)
    resolution = check_resolution(resolution, where)
    doc = _read_yaml(path)
    system = doc.get("coordinate_system", "reference_image")
    if system not in ("reference_image", "cartesian_meters"):
        raise MapFormatError(f"{where}: coordinate_system {brief(system)} is not supported "
                             "(expected reference_image or cartesian_meters)")
    flip = -1.0 if system == "reference_image" else 1.0
    levels = {str(n): _Level(where, str(n), node, flip) for n, node in doc["levels"].items()}
    if system == "cartesian_meters":
        for lv in levels.values():
            lv.scale = 1.0
    lifts_doc = doc.get("lifts") or {}
    if not isinstance(lifts_doc, dict):
        raise MapFormatError(f"{where}: lifts must be a mapping of lift names, got {brief(lifts_doc)}")
    ref_names = {str(lf.get("reference_floor_name")) for lf in lifts_doc.values()
                 if isinstance(lf, dict) and str(lf.get("reference_floor_name")) in levels}
    ref = sorted(ref_names)[0] if ref_names else min(levels, key=lambda n: levels[n].elevation)
    if levels[ref].scale is None:
        scaled = [lv for lv in levels.values() if lv.scale is not None]
        if not scaled:
            raise MapFormatError(f"{where}: no level has measurements, so the drawing's scale is unknown "
                                 "(expected a measurement with a distance in metres)")
        levels[ref].scale = scaled[0].scale
    for lv in levels.values():
        if lv.scale is None:
            lv.scale = levels[ref].scale
    transforms = {name: _registration(lv, levels[ref]) for name, lv in levels.items()}
    cabins = _cabins(where, lifts_doc, levels, ref, transforms)
    out_levels = []
    lifts: dict[str, list[tuple[str, int, float, float, float]]] = {}
    warnings: list[str] = []
    for name, lv in sorted(levels.items(), key=lambda kv: kv[1].elevation):
        smap, stops = _level_map(lv, cabins.get(name, []), resolution, method, where)
        warnings += smap.warnings
        out_levels.append(RmfLevel(name, lv.elevation, smap, float(lv.scale or 1.0), transforms[name]))
        for cab_name, room, x, y, yaw in stops:
            lifts.setdefault(cab_name, []).append((name, room, x, y, yaw))
    out_lifts = []
    for lift_name in lifts_doc:
        stops = lifts.get(str(lift_name), [])
        if len(stops) < 2:
            raise MapFormatError(f"{where}: lift {str(lift_name)!r} opens on {len(stops)} level(s) "
                                 f"({', '.join(s[0] for s in stops) or 'none'}); a lift must serve at least two")
        out_lifts.append(RmfLift(str(lift_name), tuple(stops)))
    return RmfBuilding(str(doc.get("name") or path.name.removesuffix(".building.yaml")), where,
                       tuple(out_levels), tuple(out_lifts), tuple(warnings))


def _registration(lv: _Level, ref: _Level) -> tuple[float, float, float, float]:
    """The similarity from ``lv``'s frame to ``ref``'s through their shared fiducials
    (identity for the reference itself or with fewer than two shared)."""
    if lv is ref:
        return (1.0, 0.0, 0.0, 0.0)
    a, b = lv.fiducials(), ref.fiducials()
    shared = sorted(set(a) & set(b))
    if len(shared) < 2:
        return (1.0, 0.0, 0.0, 0.0)
    return _similarity(np.array([a[k] for k in shared]), np.array([b[k] for k in shared]))


def _cabins(where: str, lifts: dict, levels: dict[str, _Level], ref: str,
            transforms: dict[str, tuple[float, float, float, float]]) -> dict[str, list[_Cabin]]:
    out: dict[str, list[_Cabin]] = {}
    for name, lf in lifts.items():
        at = f"{where}: lift {str(name)!r}"
        if not isinstance(lf, dict):
            raise MapFormatError(f"{at}: expected a mapping, got {brief(lf)}")
        width, depth = _number(at, lf, "width", positive=True), _number(at, lf, "depth", positive=True)
        x, y, yaw = _number(at, lf, "x"), _number(at, lf, "y"), _number(at, lf, "yaw")
        lref = str(lf.get("reference_floor_name", ref))
        if lref not in levels:
            raise MapFormatError(f"{at}: reference_floor_name {lref!r} is not a level of the file "
                                 f"(levels: {', '.join(levels)})")
        doors = lf.get("doors") or {}
        if not isinstance(doors, dict):
            raise MapFormatError(f"{at}: doors must be a mapping of door names")
        level_doors = lf.get("level_doors") or {}
        if not isinstance(level_doors, dict) or not level_doors:
            raise MapFormatError(f"{at}: serves no level (level_doors is empty); expected the doors that open "
                                 "on each level it stops at")
        unknown = [str(k) for k in level_doors if str(k) not in levels]
        if unknown:
            raise MapFormatError(f"{at}: level_doors names level(s) {', '.join(map(repr, unknown))}, which the "
                                 f"file does not have (levels: {', '.join(levels)})")
        center_ref = levels[lref].metres(np.array([x, y]))
        # the reference level's frame -> the lift's own reference level, then to each level
        to_ref = transforms[lref]
        s, th, tx, ty = to_ref
        c, sn = math.cos(th), math.sin(th)
        center_b = np.array([s * (c * center_ref[0] - sn * center_ref[1]) + tx,
                             s * (sn * center_ref[0] + c * center_ref[1]) + ty])
        yaw_b = yaw + th
        for level, names in level_doors.items():
            names = names if isinstance(names, list) else [names]
            opened = []
            for dn in names:
                d = doors.get(dn) if isinstance(dn, str) else None
                if not isinstance(d, dict):
                    raise MapFormatError(f"{at}: level_doors of {level!r} names door {brief(dn)}, which the lift "
                                         f"does not have (doors: {', '.join(map(str, doors)) or 'none'})")
                opened.append((_number(at, d, "x"), _number(at, d, "y"), _number(at, d, "width", positive=True)))
            if not opened:
                continue
            tf = transforms[str(level)]
            center = _apply_inverse(tf, center_b)
            out.setdefault(str(level), []).append(
                _Cabin(str(name), center, yaw_b - tf[1], width, depth, opened))
    return out


def _level_map(lv: _Level, cabins: Sequence[_Cabin], resolution: float, method: str,
               where: str) -> tuple[SemanticMap, list[tuple[str, int, float, float, float]]]:
    polys = lv.polygons()
    walls = lv.pairs("walls")
    doors = lv.pairs("doors")
    if not polys:
        raise MapFormatError(f"{lv.where}: no floors polygon; expected at least one floor to rasterise")
    pts = np.vstack([*polys, *(c.corners(0.5) for c in cabins)])
    lo, hi = pts.min(axis=0) - MARGIN, pts.max(axis=0) + MARGIN
    check_raster(float(hi[0] - lo[0]), float(hi[1] - lo[1]), resolution, lv.where, "check the measurements (scale)")
    w, h = int(math.ceil((hi[0] - lo[0]) / resolution)), int(math.ceil((hi[1] - lo[1]) / resolution))
    origin = (float(lo[0]), float(lo[1]), 0.0)
    data = np.full((h, w), UNKNOWN, np.int8)

    def cells(xy: np.ndarray) -> np.ndarray:
        col = (xy[..., 0] - lo[0]) / resolution - 0.5
        row = h - 1 - ((xy[..., 1] - lo[1]) / resolution - 0.5)
        return np.round(np.stack([col, row], axis=-1) * 16).astype(np.int32)

    for poly in polys:
        cv2.fillPoly(data, [cells(poly)], int(FREE), lineType=cv2.LINE_8, shift=4)
    for hole in lv.holes():  # level holes are cut out of every floor (as the RMF tools do)
        cv2.fillPoly(data, [cells(hole)], int(UNKNOWN), lineType=cv2.LINE_8, shift=4)
    thick = max(2, int(round(WALL_THICKNESS / resolution)))
    xy = lv.xy
    for a, b, _ in walls:
        cv2.line(data, tuple(cells(xy[a])), tuple(cells(xy[b])), int(OCCUPIED), thick, cv2.LINE_8, shift=4)
    cab_masks = []
    for cab in cabins:
        inside = np.zeros((h, w), np.uint8)
        cv2.fillPoly(inside, [cells(cab.corners())], 1, lineType=cv2.LINE_8, shift=4)
        data[inside > 0] = FREE
        corners = cells(cab.corners())
        for k in range(4):
            cv2.line(data, tuple(corners[k]), tuple(corners[(k + 1) % 4]), int(OCCUPIED), thick, cv2.LINE_8, shift=4)
        cab_masks.append(inside)
    # the drawn doors (building doors, then the cabin doors of this level): (ends, name)
    cuts = [(xy[a], xy[b], str(_param(prm, "name", "") or f"door {k + 1}")) for k, (a, b, prm) in enumerate(doors)]
    for cab in cabins:
        cuts += [(seg[0], seg[1], f"{cab.name} door") for seg in cab.door_segments()]
    cuts = [c for c in cuts if float(np.hypot(*(c[1] - c[0]))) > 0]
    # closed: every door shut (drawn as a wall); its free components are the walled rooms
    closed = data.copy()
    for p, q, _ in cuts:
        cv2.line(closed, tuple(cells(p)), tuple(cells(q)), int(OCCUPIED), thick, cv2.LINE_8, shift=4)
    # doors last on the open grid: cut across the wall
    for p, q, _ in cuts:
        d = q - p
        n = float(np.hypot(*d))
        inset = d / n * min(WALL_THICKNESS, 0.25 * n)
        cv2.line(data, tuple(cells(p + inset)), tuple(cells(q - inset)), int(FREE), thick * 3, cv2.LINE_8, shift=4)
    grid = OccupancyGrid(data, resolution, origin)
    closed_grid = OccupancyGrid(closed, resolution, origin)
    labels, seg = _closed_door_rooms(grid, closed_grid, method, f"{where} level {lv.name}", thick)
    free = grid.free
    nxt = int(labels.max(initial=0)) + 1
    sizes = np.bincount(labels.ravel())
    for mask in cab_masks:
        # the cabin is one room: its inner cells, and every room lying mostly inside the cabin
        # (the free rim between its inner cells and a slanted cabin wall)
        inner = cv2.erode(mask, np.ones((3, 3), np.uint8), iterations=thick) > 0
        inner &= free
        if not inner.any():
            continue
        ids, counts = np.unique(labels[(mask > 0) & (labels > 0)], return_counts=True)
        rim = [int(i) for i, n in zip(ids.tolist(), counts.tolist(), strict=True) if 2 * n > sizes[i]]
        labels[inner | np.isin(labels, rim)] = nxt
        nxt += 1
    labels = relabel(labels)
    labels16 = labels.astype(np.uint16)
    doors_found = _doors(labels16, grid, cuts, thick)
    # enclosed free pockets (inside a column's walls, between a lift shaft and its cabin) are no rooms
    joined = {r for d in doors_found for r in d.rooms}
    cabins_now = set(np.unique(labels16[np.logical_or.reduce([m > 0 for m in cab_masks])]).tolist()) \
        if cab_masks else set()
    areas = np.bincount(labels16.ravel()) * resolution**2
    pockets = [r for r in range(1, len(areas)) if areas[r] > 0 and r not in joined and r not in cabins_now
               and areas[r] < POCKET_AREA]
    if pockets:
        pocket = np.isin(labels16, pockets)
        data = grid.data.copy()
        data[pocket] = OCCUPIED
        grid = OccupancyGrid(data, resolution, origin)
        labels16 = relabel(np.where(pocket, 0, labels16).astype(np.int32)).astype(np.uint16)
        doors_found = _doors(labels16, grid, cuts, thick)
    seg2 = RoomSegmentation(labels16, tuple(doors_found), seg.method, seg.params, seg.seconds)
    smap = room_layer(grid, seg2, provenance={"source": where, "level": lv.name, "importer": "rmf",
                                              "door_crossing": "centre", "scale_m_per_px": lv.scale})
    return _annotate(smap, lv, cabins, labels16, cab_masks)


def _closed_door_rooms(grid: OccupancyGrid, closed: OccupancyGrid, method: str, source: str,
                       thick: int) -> tuple[np.ndarray, RoomSegmentation]:
    """Room labels (``(row, col)`` int32, 0 = no room) of the open ``grid``: the free components
    of ``closed`` (the same level with every drawn door shut, 4-connected) are the rooms the
    walls and doors enclose; each is segmented on its own (:func:`segment_rooms`, ``method``)
    so only the space a drawing leaves open (no wall, no door between) is split by the
    segmentation. Cells free only with the doors open (the door cuts) take the room of the
    nearest labelled cell, within ``2 * thick + 2`` cells. Also returns the segmentation of the
    largest component (its method and parameters are the import's)."""
    free_closed = closed.free.astype(np.uint8)
    n, comp, stats, _ = cv2.connectedComponentsWithStats(free_closed, connectivity=4, ltype=cv2.CV_32S)
    labels = np.zeros(grid.shape, np.int32)
    nxt = 1
    pad = 2
    h, w = grid.shape
    best: RoomSegmentation | None = None
    best_area = -1
    min_cells = max(1, int(round(SPECK_AREA / grid.resolution**2)))
    for k in range(1, n):
        x, y, bw, bh, area = (int(v) for v in stats[k])
        r0, c0, r1, c1 = max(0, y - pad), max(0, x - pad), min(h, y + bh + pad), min(w, x + bw + pad)
        mine = comp[r0:r1, c0:c1] == k
        if area < min_cells:
            continue
        sub = closed.data[r0:r1, c0:c1].copy()
        sub[~mine & (sub != UNKNOWN)] = OCCUPIED  # the other rooms are walls here
        gx, gy = grid.origin[0], grid.origin[1]
        sub_grid = OccupancyGrid(sub, grid.resolution, (gx + c0 * grid.resolution, gy + (h - r1) * grid.resolution,
                                                        0.0))
        seg = segment_rooms(sub_grid, method, source=source)
        lab = seg.labels.astype(np.int32)
        if not (lab > 0).any():
            lab = mine.astype(np.int32)
        elif (mine & (lab == 0)).any():  # the segmentation's leftovers (specks) join their neighbour
            lab = grow(lab, mine)
            lab[mine & (lab == 0)] = 0
        lab = np.where(mine, lab, 0)
        if area > best_area:
            best, best_area = seg, area
        ids = np.unique(lab[lab > 0])
        lut = np.zeros(int(lab.max()) + 1, np.int32)
        lut[ids] = np.arange(nxt, nxt + len(ids))
        nxt += len(ids)
        view = labels[r0:r1, c0:c1]
        view[mine] = lut[lab[mine]]
    labels = grow(labels, grid.free, 2 * thick + 2)
    if best is None:
        best = segment_rooms(OccupancyGrid(np.full((2, 2), OCCUPIED, np.int8), grid.resolution), method)
    return labels, best


def _doors(labels: np.ndarray, grid: OccupancyGrid, cuts: Sequence[tuple[np.ndarray, np.ndarray, str]],
           thick: int) -> list[Door]:
    """The doors of ``labels``: one per drawn door whose two sides are two rooms (at the drawn
    door's middle, with its width and direction, named after it), then the other contacts
    :func:`find_doors` sees (the openings the segmentation cut), minus those of a drawn door."""
    out: list[Door] = []
    step = grid.resolution
    reach = 3 * thick + 3
    free_lab = labels
    for p, q, name in cuts:
        d = q - p
        width = float(np.hypot(*d))
        mid = (p + q) / 2
        nrm = np.array([-d[1], d[0]]) / width
        sides = []
        for sign in (1.0, -1.0):
            rid = 0
            for k in range(1, reach + 1):
                x, y = mid + sign * k * step * nrm
                r, c = (int(v) for v in grid.world_to_cell(float(x), float(y)))
                if 0 <= r < labels.shape[0] and 0 <= c < labels.shape[1] and free_lab[r, c] > 0:
                    rid = int(free_lab[r, c])
                    break
            sides.append(rid)
        a, b = sides
        if a == 0 or b == 0 or a == b:
            continue
        yaw = math.atan2(float(d[1]), float(d[0]))
        if yaw <= -math.pi / 2 or yaw > math.pi / 2:
            yaw = yaw + math.pi if yaw <= -math.pi / 2 else yaw - math.pi
        out.append(Door(id=len(out) + 1, rooms=(a, b), center=(round(float(mid[0]), 4), round(float(mid[1]), 4)),
                        width=round(width, 4), yaw=round(yaw, 6), kind=DoorKind.DOOR, source_id=name))
    drawn = [(dd.rooms, np.array(dd.center), dd.width) for dd in out]
    for dd in find_doors(labels, grid):
        if any(rooms == dd.rooms and math.dist(dd.center, c) <= wd / 2 + 0.5 for rooms, c, wd in drawn):
            continue
        out.append(replace(dd, id=len(out) + 1))
    return out


#: Isolated free specks smaller than this (m²) after the doors are shut are no room.
SPECK_AREA = 0.25
#: Free pockets smaller than this (m²) with no door are drawn occupied: the inside of a column's
#: walls, the gap between a lift shaft and its cabin; nothing can reach them.
POCKET_AREA = 4.0


def _pretty(level: str, name: str) -> str:
    low = name
    for prefix in (f"{level}_", f"{level} ", f"{level.lower()}_"):
        if low.startswith(prefix):
            low = low[len(prefix):]
    return " ".join(low.replace("_", " ").split())


def is_place(name: str, params: Any) -> bool:
    """Whether a named vertex is a place inside a room rather than the room's name: a charger,
    parking, patrol, dock or spawn point by its name, or flagged ``is_charger`` /
    ``is_parking_spot`` in its parameters."""
    return any(w in name.lower() for w in _PLACE_WORDS) or bool(_param(params, "is_charger", False)) or bool(
        _param(params, "is_parking_spot", False))


def _annotate(smap: SemanticMap, lv: _Level, cabins: Sequence[_Cabin], labels: np.ndarray,
              cab_masks: list[np.ndarray]) -> tuple[SemanticMap, list[tuple[str, int, float, float, float]]]:
    grid = smap.grid
    rooms = dict(smap.rooms)
    stops = []
    warnings = list(smap.warnings)
    for cab, mask in zip(cabins, cab_masks, strict=True):
        ids, counts = np.unique(labels[(mask > 0) & (labels > 0)], return_counts=True)
        if not len(ids):
            warnings.append(f"level {lv.name}: the cabin of lift {cab.name!r} has no free cell; it is no stop here")
            continue
        rid = int(ids[np.argmax(counts)])
        rooms[rid] = replace(rooms[rid], name=cab.name, category="elevator", label="LIFT", source_id=cab.name)
        stops.append((cab.name, rid, float(cab.center[0]), float(cab.center[1]), float(cab.yaw)))
    cabin_rooms = {s[1] for s in stops}
    objects: list[ObjectInstance] = []
    named: set[int] = set(cabin_rooms)
    xy = lv.xy
    used: dict[str, int] = {}
    for i, raw, params in lv.names:
        x, y = float(xy[i, 0]), float(xy[i, 1])
        near = _room_near(grid, labels, x, y)
        if near is None:
            warnings.append(f"level {lv.name}: named vertex {raw!r} at ({x:.2f}, {y:.2f}) is in no room")
            continue
        rid = near
        name = _pretty(lv.name, raw)
        place = is_place(name, params)
        if not place and rid not in named:
            cat = normalise_label(name) or rooms[rid].category
            rooms[rid] = replace(rooms[rid], name=name, category=cat, label=raw, source_id=raw)
            named.add(rid)
            continue
        label = name or raw
        k = used.get(label, 0)
        used[label] = k + 1
        objects.append(ObjectInstance(id=f"{label.replace(' ', '_')}#{k}", label=label, x=x, y=y, room=rid,
                                      source="rmf"))
    # names stay unique per floor: a repeated name gets a number
    seen: dict[str, int] = {}
    for rid in sorted(rooms):
        r = rooms[rid]
        key = r.name.casefold()
        if key in seen:
            rooms[rid] = replace(r, name=f"{r.name} {seen[key] + 1}")
        seen[key] = seen.get(key, 0) + 1
    for rid in cabin_rooms:  # the anchor of a cabin room at the cabin centre's free cell
        r = rooms[rid]
        box = np.argwhere(labels == rid)
        (r0, c0), (r1, c1) = box.min(axis=0), box.max(axis=0) + 1
        anchor, area = room_anchor_area(grid, labels[r0:r1, c0:c1] == rid, (int(r0), int(c0)))
        rooms[rid] = replace(r, anchor=anchor, area=area)
    stops = [(n, rid, *rooms[rid].anchor, yaw) for n, rid, _, _, yaw in stops]
    out = SemanticMap(grid, labels, rooms, smap.doors, objects, robot_radius=smap.robot_radius,
                      provenance=smap.provenance, warnings=warnings)
    return out, stops


def _room_near(grid: OccupancyGrid, labels: np.ndarray, x: float, y: float, search: float = 0.6) -> int | None:
    r, c = (int(v) for v in grid.world_to_cell(x, y))
    k = int(math.ceil(search / grid.resolution))
    r0, c0 = max(0, r - k), max(0, c - k)
    win = labels[r0:r + k + 1, c0:c + k + 1]
    rr, cc = np.nonzero(win)
    if not len(rr):
        return None
    i = int(np.argmin((rr + r0 - r) ** 2 + (cc + c0 - c) ** 2))
    return int(win[rr[i], cc[i]])
