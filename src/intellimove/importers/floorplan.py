"""Floor plans (room polygons and portals) turned into the metric and room layers.

:func:`rasterise_floorplan` draws a :class:`FloorPlan` on an occupancy grid:

* each space polygon is filled with its room id (larger spaces first, so a small room that
  overlaps a large one keeps its cells);
* every cell whose 3x3 neighbourhood holds another room id (or no room) is a wall, so walls
  run along the polygon edges, one cell thick on each side (two between rooms);
* at each portal the shared wall of its two rooms is opened over the door width, centred on
  the wall cell nearest the portal point; where the two polygons share no wall near the
  point, a straight door-wide passage is cut between their nearest cells (a *bridge*);
* an implicit portal between two spaces of one open area (both corridor/lobby) opens their
  whole shared wall: an *opening*, not a door;
* cells outside every polygon are unknown.

Each portal's result is checked on the grid (free cells of the two rooms around the door
form one 8-connected piece that reaches both rooms) and reported.

:func:`import_xml_file` reads an office/school XML plan and rasterises it: the registry's
``"xml"`` importer (:data:`IMPORTER`).
"""

from __future__ import annotations

import math
import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from ..core.errors import MapFormatError, MapValueError, brief
from ..core.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid, distance_to_zero
from ..core.semantic_map import Door, DoorKind, Room, SemanticMap
from ..core.vocabulary import OPEN_AREA, normalise_label
from ..io.floorplan import FloorPlan, PlanPortal, PlanSpace
from ..io.floorplan_xml import read_floorplan_xml
from .limits import check_raster, check_resolution
from .result import Importer, ImportResult


@dataclass(frozen=True)
class PortalReport:
    """What became of one portal: the door made for it and whether it connects its rooms."""

    portal_id: str
    rooms: tuple[int, int]
    door_id: int | None
    method: str  # "shared wall", "bridge", "opening", or "none"
    connected: bool


@dataclass(frozen=True)
class FloorplanReport:
    """What :func:`rasterise_floorplan` made of the plan's portals, in the plan's order."""

    portals: tuple[PortalReport, ...]

    @property
    def connected_fraction(self) -> float:
        """The fraction of portals that connect their two rooms on the grid (1.0 with none)."""
        return sum(p.connected for p in self.portals) / len(self.portals) if self.portals else 1.0


def _polygon_area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


class _Canvas:
    """Grid geometry and the working arrays of one rasterisation."""

    def __init__(self, plan: FloorPlan, resolution: float, margin: float) -> None:
        where = plan.source or f"floor plan {plan.name!r}"
        pts = np.array([p for s in plan.spaces for p in s.polygon], dtype=float).reshape(-1, 2)
        if len(pts) == 0:
            raise MapFormatError(f"{where}: the plan has no space polygon to draw; expected at least one space")
        if not np.isfinite(pts).all():
            raise MapFormatError(f"{where}: a space polygon has a coordinate too large to draw (not finite in "
                                 "metres); check the scale and the coordinates")
        lo = pts.min(axis=0) - margin
        hi = pts.max(axis=0) + margin
        far = int(np.argmax(np.abs(pts - np.median(pts, axis=0)).max(axis=1)))
        check_raster(float(hi[0] - lo[0]), float(hi[1] - lo[1]), resolution, where,
                     f"the vertex furthest out is at ({pts[far, 0]:.4g}, {pts[far, 1]:.4g}) m; check the scale, "
                     "the coordinates or the resolution")
        self.res = resolution
        self.w = math.ceil((hi[0] - lo[0]) / resolution)
        self.h = math.ceil((hi[1] - lo[1]) / resolution)
        self.origin = (float(lo[0]), float(lo[1]), 0.0)
        self.labels = np.zeros((self.h, self.w), np.uint16)
        self.occ = np.full((self.h, self.w), UNKNOWN, np.int8)

    def to_cell_f(self, xy: np.ndarray) -> np.ndarray:
        """Map-frame points (m) -> continuous ``(col, row)`` image coordinates."""
        xy = np.asarray(xy, dtype=float)
        col = (xy[..., 0] - self.origin[0]) / self.res - 0.5
        row = self.h - 1 - ((xy[..., 1] - self.origin[1]) / self.res - 0.5)
        return np.stack([col, row], axis=-1)

    def to_world(self, row: np.ndarray, col: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = self.origin[0] + (np.asarray(col) + 0.5) * self.res
        y = self.origin[1] + (self.h - 1 - np.asarray(row) + 0.5) * self.res
        return x, y

    def window(self, center_rc: tuple[float, float], radius_cells: float) -> tuple[slice, slice]:
        r, c = center_rc
        k = math.ceil(radius_cells) + 2
        return (slice(max(0, int(r) - k), min(self.h, int(r) + k + 1)),
                slice(max(0, int(c) - k), min(self.w, int(c) + k + 1)))


_K3 = np.ones((3, 3), np.uint8)


def _near(mask: np.ndarray) -> np.ndarray:
    """Cells whose 3x3 neighbourhood touches ``mask``."""
    return cv2.dilate(mask.astype(np.uint8), _K3).astype(bool)


def _shared_wall(labels: np.ndarray, a: int, b: int) -> np.ndarray:
    """Cells of room a or b that touch both rooms and no third one: the wall a and b share
    (closed or already opened). Keeping clear of third rooms means two doors at one corner
    never join rooms that no portal joins."""
    la, lb = labels == a, labels == b
    third = (labels > 0) & ~la & ~lb
    return (la | lb) & _near(la) & _near(lb) & ~_near(third)


def _nearest(mask: np.ndarray, rc: tuple[float, float]) -> tuple[int, int, float] | None:
    rows, cols = np.nonzero(mask)
    if len(rows) == 0:
        return None
    d2 = (rows - rc[0]) ** 2 + (cols - rc[1]) ** 2
    i = int(np.argmin(d2))
    return int(rows[i]), int(cols[i]), float(math.sqrt(d2[i]))


def rasterise_floorplan(
    plan: FloorPlan,
    *,
    resolution: float = 0.05,
    door_width: float = 0.9,
    margin: float = 0.5,
    search_radius: float = 1.5,
) -> ImportResult[FloorplanReport]:
    """Occupancy grid, room layer and doors of ``plan`` (no objects, no graph edges), with
    what became of each portal.

    Parameters
    ----------
    plan : FloorPlan
    resolution : float
        Cell size in metres.
    door_width : float
        Width in metres of the gap opened at each portal (0.9 m: the plans' scale reference).
    margin : float
        Unknown border around the plan, metres.
    search_radius : float
        How far (m) from a portal point its shared wall or its rooms may be.
    """
    where = plan.source or f"floor plan {plan.name!r}"
    resolution = check_resolution(resolution, where)
    for name, value in (("door_width", door_width), ("margin", margin), ("search_radius", search_radius)):
        if isinstance(value, bool) or not isinstance(value, int | float) or not (math.isfinite(value) and value >= 0):
            raise MapValueError(f"{where}: {name} must be a finite number >= 0 (metres), got {brief(value)}")
    cv = _Canvas(plan, resolution, margin)
    warnings = list(plan.warnings)
    spaces = list(plan.spaces)
    order = sorted(range(len(spaces)), key=lambda i: -_polygon_area(np.array(spaces[i].polygon)))
    for i in order:
        pts = np.round(cv.to_cell_f(np.array(spaces[i].polygon)) * 16).astype(np.int32)
        cv2.fillPoly(cv.labels, [pts], int(i + 1), lineType=cv2.LINE_8, shift=4)
    # slivers thinner than 3 cells (polygon overlaps, needle tips) belong to no room
    lab = cv.labels
    interior = (cv2.dilate(lab, _K3) == lab) & (cv2.erode(lab, _K3) == lab)
    lab[cv2.dilate(np.where(interior, lab, 0).astype(np.uint16), _K3) != lab] = 0
    present = set(np.unique(lab).tolist()) - {0}
    if not present:
        raise MapFormatError(f"{where}: no space covers a cell at {resolution} m (all {len(spaces)} space polygon(s) "
                             "are degenerate or thinner than 3 cells); expected at least one room")
    for i, s in enumerate(spaces):
        if i + 1 not in present:
            warnings.append(f"space {s.id} ({s.label}): no cells at {resolution} m, dropped")

    boundary = (cv2.dilate(lab, _K3) != lab) | (cv2.erode(lab, _K3) != lab)
    cv.occ[lab > 0] = FREE
    cv.occ[(lab > 0) & boundary] = OCCUPIED

    categories: dict[int, str] = {}
    for i, s in enumerate(spaces):
        cat = s.category or normalise_label(s.label)
        if cat is None:
            if i + 1 in present:
                warnings.append(f"space {s.id}: unknown label {s.label!r}, category 'room'")
            cat = "room"
        categories[i + 1] = cat
    space_index = {s.id: i + 1 for i, s in enumerate(spaces)}
    boxes = ndimage.find_objects(lab.astype(np.int32))

    gaps: list[tuple[PlanPortal, int, int, np.ndarray, str, bool, float]] = []
    nominal = door_width
    for portal in plan.portals:
        door_width = portal.width or nominal
        a, b = space_index[portal.spaces[0]], space_index[portal.spaces[1]]
        if a not in present or b not in present:
            warnings.append(f"portal {portal.id}: joins a space with no cells, skipped")
            continue
        opening = portal.implicit and categories[a] in OPEN_AREA and categories[b] in OPEN_AREA
        cells, method = _open_shared_wall(cv, portal, a, b, boxes, opening, door_width, search_radius)
        connected = len(cells) > 0 and _connects(cv, a, b, cells, door_width)
        narrow = method == "shared wall" and _span(cells) < 0.8 * door_width / resolution
        if (not connected or narrow) and portal.point is not None:
            bridge = _bridge(cv, portal, a, b, door_width, search_radius)
            if len(bridge):
                cells = np.concatenate([cells, bridge]) if len(cells) else bridge
                method = "bridge"
                connected = _connects(cv, a, b, cells, door_width)
        gaps.append((portal, a, b, cells, method if len(cells) else "none", connected, door_width))

    doors: dict[int, Door] = {}
    reports: list[PortalReport] = []
    for portal, a, b, cells, method, connected, door_width in gaps:
        door_id = None
        if len(cells):
            door = _door_from_cells(cv, len(doors) + 1, a, b, cells, door_width,
                                    DoorKind.OPENING if method == "opening" else DoorKind.DOOR, portal.id)
            same = next((d for d in doors.values() if d.rooms == door.rooms and
                         math.dist(d.center, door.center) < door_width), None)
            if same is not None:
                door_id = same.id
                doors[same.id] = Door(same.id, same.rooms, same.center, same.width, same.yaw, same.kind,
                                      True, f"{same.source_id},{portal.id}")
            else:
                door_id = door.id
                doors[door.id] = door
        reports.append(PortalReport(portal.id, (a, b), door_id, method, connected))
    for r in reports:
        if not r.connected:
            na, nb = (spaces[i - 1] for i in r.rooms)
            warnings.append(f"portal {r.portal_id} ({na.label} {na.id} - {nb.label} {nb.id}) does "
                            f"not connect its rooms ({r.method})")

    rooms = _rooms(cv, spaces, categories)
    grid = OccupancyGrid(cv.occ, resolution, cv.origin)
    methods = Counter(r.method for r in reports)
    provenance = {
        "source": plan.source,
        "importer": "floorplan-xml",
        "plan": plan.name,
        "building_type": plan.building_type,
        "metres_per_source_unit": plan.metres_per_source_unit,
        "resolution": resolution,
        "door_width": nominal,
        "portals": {"total": len(reports), "connected": sum(r.connected for r in reports),
                    "methods": dict(methods)},
    }
    smap = SemanticMap(grid, cv.labels, rooms, doors, provenance=provenance, warnings=warnings)
    return ImportResult(smap, plan.source, "xml", FloorplanReport(tuple(reports)), tuple(warnings))


def looks_like_floorplan_xml(path: Path) -> bool:
    """Whether ``path`` is a file whose first bytes (after white space) open an XML tag."""
    try:
        with path.open("rb") as f:
            return f.read(64).lstrip().startswith(b"<")
    except OSError:
        return False


def import_xml_file(path: str | os.PathLike, *, resolution: float = 0.05) -> ImportResult[FloorplanReport]:
    """An office/school floor-plan XML file (:func:`~intellimove.io.floorplan_xml.read_floorplan_xml`)
    rasterised at ``resolution`` metres per cell (:func:`rasterise_floorplan`)."""
    return rasterise_floorplan(read_floorplan_xml(path), resolution=resolution)


#: The office/school XML importer; the registry also takes it for files no importer recognises.
IMPORTER = Importer("xml", looks_like_floorplan_xml, import_xml_file)


def _union_box(cv: _Canvas, boxes: list, a: int, b: int, *, intersect: bool) -> tuple[slice, slice] | None:
    ba, bb = boxes[a - 1], boxes[b - 1]
    pick_lo, pick_hi = (max, min) if intersect else (min, max)
    rows = slice(max(0, pick_lo(ba[0].start, bb[0].start) - 3), min(cv.h, pick_hi(ba[0].stop, bb[0].stop) + 3))
    cols = slice(max(0, pick_lo(ba[1].start, bb[1].start) - 3), min(cv.w, pick_hi(ba[1].stop, bb[1].stop) + 3))
    if rows.start >= rows.stop or cols.start >= cols.stop:
        return None
    return rows, cols


def _open_shared_wall(cv: _Canvas, portal: PlanPortal, a: int, b: int, boxes: list, opening: bool,
                      door_width: float, search_radius: float) -> tuple[np.ndarray, str]:
    """Open the wall rooms a and b share at the portal; returns the opened cells (row, col)."""
    radius = search_radius / cv.res
    half = door_width / cv.res / 2.0
    if opening:  # the whole shared wall: search both rooms' boxes, not just near the point
        win = _union_box(cv, boxes, a, b, intersect=False)
    elif portal.point is not None:
        p_rc = tuple(cv.to_cell_f(np.array(portal.point))[::-1])
        win = cv.window(p_rc, radius + half)
    else:
        win = _union_box(cv, boxes, a, b, intersect=True)
    if win is None:
        return np.zeros((0, 2), int), "none"
    if portal.point is not None:
        p_rc = tuple(cv.to_cell_f(np.array(portal.point))[::-1])
    else:  # no position: the middle of the shared wall
        p_rc = ((win[0].start + win[0].stop) / 2.0, (win[1].start + win[1].stop) / 2.0)
    lw, ow = cv.labels[win], cv.occ[win]
    local = (p_rc[0] - win[0].start, p_rc[1] - win[1].start)
    shared = _shared_wall(lw, a, b)
    if portal.point is None and shared.any():
        local = tuple(np.argwhere(shared).mean(axis=0))
    hit = _nearest(shared, local)
    if hit is None or not (hit[2] <= radius or opening or portal.point is None):
        return np.zeros((0, 2), int), "none"
    if opening:
        _, comp = cv2.connectedComponents(shared.astype(np.uint8), connectivity=8)
        gap = comp == comp[hit[0], hit[1]]
    else:
        rr, cc = np.ogrid[: shared.shape[0], : shared.shape[1]]
        gap = shared & ((rr - hit[0]) ** 2 + (cc - hit[1]) ** 2 <= half**2)
    ow[gap] = FREE
    return np.argwhere(gap) + [win[0].start, win[1].start], "opening" if opening else "shared wall"


def _bridge(cv: _Canvas, portal: PlanPortal, a: int, b: int, door_width: float,
            search_radius: float) -> np.ndarray:
    """Cut a door-wide straight passage between the free cells of a and b nearest the portal.

    Only cells of a, b or of no room are opened (a third room's walls stay), and opened
    cells of no room join the nearer of the two rooms.
    """
    radius = search_radius / cv.res
    half = door_width / cv.res / 2.0
    p_rc = tuple(cv.to_cell_f(np.array(portal.point))[::-1])
    win = cv.window(p_rc, radius + half)
    lw, ow = cv.labels[win], cv.occ[win]
    local = (p_rc[0] - win[0].start, p_rc[1] - win[1].start)
    ha = _nearest((lw == a) & (ow == FREE), local)
    hb = _nearest((lw == b) & (ow == FREE), local)
    if ha is None or hb is None or ha[2] > radius or hb[2] > radius:
        return np.zeros((0, 2), int)
    line = np.zeros(lw.shape, np.uint8)
    cv2.line(line, (ha[1], ha[0]), (hb[1], hb[0]), 1, thickness=max(1, round(2 * half)))
    cut = line.astype(bool) & ((lw == 0) | (lw == a) | (lw == b)) & (ow != FREE)
    rr, cc = np.nonzero(cut & (lw == 0))
    closer_a = (rr - ha[0]) ** 2 + (cc - ha[1]) ** 2 <= (rr - hb[0]) ** 2 + (cc - hb[1]) ** 2
    lw[rr, cc] = np.where(closer_a, a, b)
    ow[cut] = FREE
    return np.argwhere(cut) + [win[0].start, win[1].start]


def _span(cells: np.ndarray) -> float:
    """Largest extent, in cells, of a set of cells along its main direction."""
    if len(cells) < 2:
        return float(len(cells))
    centred = cells - cells.mean(axis=0)
    axis = np.linalg.eigh(np.cov(centred.T))[1][:, -1]
    proj = centred @ axis
    return float(proj.max() - proj.min()) + 1.0


def _door_from_cells(cv: _Canvas, door_id: int, a: int, b: int, cells: np.ndarray,
                     nominal_width: float, kind: DoorKind, source_id: str) -> Door:
    x, y = cv.to_world(cells[:, 0], cells[:, 1])
    pts = np.stack([x, y], axis=1)
    mean = pts.mean(axis=0)
    if len(pts) >= 2:
        cov = np.cov((pts - mean).T)
        evals, evecs = np.linalg.eigh(cov)
        axis = evecs[:, int(np.argmax(evals))]
    else:
        axis = np.array([1.0, 0.0])
    proj = (pts - mean) @ axis
    width = float(proj.max() - proj.min()) + cv.res
    if kind is DoorKind.DOOR:
        width = min(width, nominal_width)
    # centre on the nearest opened cell, so the door node stands on a free cell
    i = int(np.argmin(((pts - mean) ** 2).sum(axis=1)))
    yaw = math.atan2(axis[1], axis[0])
    if yaw <= -math.pi / 2 or yaw > math.pi / 2:
        yaw = yaw - math.copysign(math.pi, yaw)
    return Door(door_id, (a, b), (float(pts[i, 0]), float(pts[i, 1])), width, yaw, kind, True, source_id)


def _connects(cv: _Canvas, a: int, b: int, cells: np.ndarray, door_width: float) -> bool:
    """Whether the free cells of rooms a and b around the gap join both rooms."""
    center = cells.mean(axis=0)
    span = float(np.ptp(cells, axis=0).max()) / 2.0 if len(cells) > 1 else 0.0
    win = cv.window((center[0], center[1]), span + (door_width + 0.5) / cv.res)
    lw, ow = cv.labels[win], cv.occ[win]
    free = (ow == FREE) & ((lw == a) | (lw == b))
    _, comp = cv2.connectedComponents(free.astype(np.uint8), connectivity=8)
    local = cells - [win[0].start, win[1].start]
    ids = set(comp[local[:, 0], local[:, 1]].tolist()) - {0}
    gap = np.zeros(free.shape, bool)
    gap[local[:, 0], local[:, 1]] = True
    for k in ids:
        piece = (comp == k) & ~gap
        if (piece & (lw == a)).any() and (piece & (lw == b)).any():
            return True
    return False


def _rooms(cv: _Canvas, spaces: list[PlanSpace], categories: dict[int, str]) -> dict[int, Room]:
    boxes = ndimage.find_objects(cv.labels.astype(np.int32))
    counters: Counter[str] = Counter()
    rooms: dict[int, Room] = {}
    for i, s in enumerate(spaces):
        rid = i + 1
        if rid > len(boxes) or boxes[rid - 1] is None:
            continue
        sl = boxes[rid - 1]
        inside = cv.labels[sl] == rid
        area = float(inside.sum()) * cv.res**2
        free_inside = inside & (cv.occ[sl] == FREE)
        target = free_inside if free_inside.any() else inside
        dist = distance_to_zero(target, border_is_zero=True)
        r, c = np.unravel_index(int(np.argmax(dist)), dist.shape)
        x, y = cv.to_world(r + sl[0].start, c + sl[1].start)
        counters[categories[rid]] += 1
        rooms[rid] = Room(
            id=rid,
            name=f"{categories[rid]} {counters[categories[rid]]}",
            category=categories[rid],
            anchor=(round(float(x), 4), round(float(y), 4)),
            area=round(area, 3),
            label=s.label,
            polygon=tuple((round(px, 4), round(py, 4)) for px, py in s.polygon),
            source_id=s.id,
        )
    return rooms
