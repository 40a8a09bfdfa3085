"""Wall-line floor plans (R2V) turned into the metric, room and object layers.

R2V plans (:mod:`intellimove.io.floorplan_r2v`) have wall centre lines, door segments lying
on the walls, a small label box inside each room and fixture icons, but no room outlines.
:func:`rasterise_wallplan` rebuilds the rooms:

1. walls are drawn as lines ``wall_thickness`` thick (end points extended by half that, so
   corners close); door segments are drawn across the wall a little thicker;
2. the cells that are neither wall nor door fall into 4-connected regions; regions touching
   the grid border are outside the dwelling (unknown);
3. a region holding one label box is that room; a region holding several (an open plan) is
   split between them by nearest label box, and the cut between two such rooms becomes an
   ``opening``; a closed region with no label larger than ``min_room_area`` becomes a room of
   category ``room`` (a warning says so);
4. each door joins the rooms found on its two sides; a door with one side outside is an
   exterior door: it is closed (walled) and counted in the provenance, since the grid holds
   nothing beyond it;
5. wall and door cells join the nearest room (so every door is a free strip between two
   rooms), walls are occupied, room interiors and interior doors free, the rest unknown;
6. fixture icons become objects (``source="annotated"``) in the room under their centre.

Coordinates: plan pixels are ``x`` right, ``y`` down; the map frame is metres, x right,
y up, with the plan's lower-left corner (plus ``margin``) at the origin.

:func:`import_r2v_file` reads an R2V text file and rasterises it: the registry's ``"r2v"``
importer (:data:`IMPORTER`).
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
from ..core.semantic_map import Door, DoorKind, ObjectInstance, Room, SemanticMap
from ..core.vocabulary import normalise_label
from ..io.floorplan_r2v import R2VBox, R2VPlan, R2VSegment, looks_like_r2v, read_r2v
from .limits import MAX_CELLS, check_resolution
from .result import Importer, ImportResult


@dataclass(frozen=True)
class WallplanReport:
    """What the rasterisation found: door sides, labels lost, regions without label."""

    interior_doors: int
    exterior_doors: int
    unresolved_doors: int
    openings: int
    labels_lost: int
    unlabelled_rooms: int


class _Frame:
    """Pixel <-> cell <-> map-frame transforms of one plan."""

    def __init__(self, plan: R2VPlan, resolution: float, margin: float) -> None:
        xs = [v for s in plan.walls for v in (s.x1, s.x2)]
        ys = [v for s in plan.walls for v in (s.y1, s.y2)]
        extents: list[R2VBox | R2VSegment] = [*plan.labels, *plan.icons, *plan.doors]
        for b in extents:
            xs += [b.x1, b.x2]
            ys += [b.y1, b.y2]
        self.ppm = plan.pixels_per_metre
        self.res = resolution
        self.minx, self.miny = min(xs), min(ys)
        self.pad = math.ceil(margin / resolution)
        span_x, span_y = (max(xs) - self.minx) / self.ppm, (max(ys) - self.miny) / self.ppm
        if not (math.isfinite(span_x / resolution) and math.isfinite(span_y / resolution)):
            raise MapFormatError(
                f"{plan.source}: the plan's coordinates span x {self.minx:.4g}..{max(xs):.4g}, y {self.miny:.4g}.."
                f"{max(ys):.4g} px: too far apart to draw at {resolution} m (more than {MAX_CELLS:,} cells); "
                "check the coordinates and the scale")
        self.w = math.ceil((max(xs) - self.minx) / self.ppm / resolution) + 2 * self.pad + 1
        self.h = math.ceil((max(ys) - self.miny) / self.ppm / resolution) + 2 * self.pad + 1
        if self.w * self.h > MAX_CELLS:
            raise MapFormatError(
                f"{plan.source}: the plan spans {(max(xs) - self.minx) / self.ppm:.0f} m x "
                f"{(max(ys) - self.miny) / self.ppm:.0f} m at {self.ppm:.3g} px/m ({self.w} x {self.h} cells at "
                f"{resolution} m): more than {MAX_CELLS:,} cells; check the scale or the resolution")

    def cell(self, x: float, y: float) -> tuple[float, float]:
        """Plan pixel -> continuous (col, row)."""
        return ((x - self.minx) / self.ppm / self.res + self.pad, (y - self.miny) / self.ppm / self.res + self.pad)

    def world(self, row: float, col: float) -> tuple[float, float]:
        return ((col + 0.5) * self.res, (self.h - 1 - row + 0.5) * self.res)


def _draw(mask: np.ndarray, fr: _Frame, x1: float, y1: float, x2: float, y2: float, thick: int,
          extend: float = 0.0) -> None:
    (c1, r1), (c2, r2) = fr.cell(x1, y1), fr.cell(x2, y2)
    length = math.hypot(c2 - c1, r2 - r1)
    if extend and length > 0:
        dc, dr = (c2 - c1) / length * extend, (r2 - r1) / length * extend
        c1, r1, c2, r2 = c1 - dc, r1 - dr, c2 + dc, r2 + dr
    p1 = (round(c1 * 16), round(r1 * 16))
    p2 = (round(c2 * 16), round(r2 * 16))
    cv2.line(mask, p1, p2, 1, thickness=thick, lineType=cv2.LINE_8, shift=4)


def _box_cells(fr: _Frame, box) -> tuple[slice, slice]:
    c1, r1 = fr.cell(box.x1, box.y1)
    c2, r2 = fr.cell(box.x2, box.y2)
    rs = slice(max(0, int(math.floor(r1))), min(fr.h, int(math.ceil(r2)) + 1))
    cs = slice(max(0, int(math.floor(c1))), min(fr.w, int(math.ceil(c2)) + 1))
    return rs, cs


def _region_of_box(regions: np.ndarray, fr: _Frame, box, outside: set[int]) -> int:
    c, r = fr.cell(*box.center)
    ri, ci = int(round(r)), int(round(c))
    if 0 <= ri < fr.h and 0 <= ci < fr.w and regions[ri, ci] > 0 and regions[ri, ci] not in outside:
        return int(regions[ri, ci])
    vals = regions[_box_cells(fr, box)].ravel()
    vals = vals[(vals > 0) & ~np.isin(vals, list(outside))]
    return int(Counter(vals.tolist()).most_common(1)[0][0]) if len(vals) else 0


def rasterise_wallplan(plan: R2VPlan, *, resolution: float = 0.05, wall_thickness: float = 0.15,
                       margin: float = 0.5, min_room_area: float = 0.5) -> ImportResult[WallplanReport]:
    """Occupancy grid, rooms, doors and fixture objects of ``plan`` (see module docstring; no
    graph edges), with the door and label counts.

    ``resolution`` is the cell size (m), ``wall_thickness`` the drawn wall width (m),
    ``margin`` the unknown border (m), ``min_room_area`` (m^2) the smallest unlabelled closed
    region kept as a room.
    """
    resolution = check_resolution(resolution, plan.source or "R2V plan")
    for name, value in (("wall_thickness", wall_thickness), ("margin", margin), ("min_room_area", min_room_area)):
        if isinstance(value, bool) or not isinstance(value, int | float) or not (math.isfinite(value) and value >= 0):
            raise MapValueError(f"{plan.source or 'R2V plan'}: {name} must be a finite number >= 0, got {brief(value)}")
    fr = _Frame(plan, resolution, margin)
    warnings = list(plan.warnings)
    thick = max(2, round(wall_thickness / resolution))
    wall = np.zeros((fr.h, fr.w), np.uint8)
    for s in plan.walls:
        _draw(wall, fr, s.x1, s.y1, s.x2, s.y2, thick, extend=thick / 2.0)
    door_masks = []
    doorm = np.zeros_like(wall)
    for d in plan.doors:
        m = np.zeros_like(wall)
        _draw(m, fr, d.x1, d.y1, d.x2, d.y2, thick + 2)
        door_masks.append(m.astype(bool))
        doorm |= m
    barrier = (wall | doorm).astype(bool)
    n_reg, regions = cv2.connectedComponents((~barrier).astype(np.uint8), connectivity=4)
    border = np.concatenate([regions[0], regions[-1], regions[:, 0], regions[:, -1]])
    outside = set(np.unique(border).tolist()) - {0}

    # --- rooms: regions with their label boxes --------------------------------------------
    by_region: dict[int, list] = {}
    lost = 0
    for box in plan.labels:
        reg = _region_of_box(regions, fr, box, outside)
        if reg == 0:
            lost += 1
            warnings.append(f"line {box.line}: {box.kind} label lies outside the closed walls, dropped")
            continue
        by_region.setdefault(reg, []).append(box)
    labels = np.zeros((fr.h, fr.w), np.uint16)
    room_defs: list[tuple[str, str]] = []  # (source label, source id) per room id - 1
    shared: list[list[int]] = []
    cell_area = resolution ** 2
    areas = np.bincount(regions.ravel(), minlength=n_reg)
    unlabelled = 0
    for reg in range(1, n_reg):
        if reg in outside:
            continue
        boxes = by_region.get(reg, [])
        if not boxes:
            if areas[reg] * cell_area >= min_room_area:
                room_defs.append(("", f"region {reg}"))
                labels[regions == reg] = len(room_defs)
                unlabelled += 1
            continue
        if len(boxes) == 1:
            room_defs.append((boxes[0].kind, f"line {boxes[0].line}"))
            labels[regions == reg] = len(room_defs)
            continue
        rr, cc = np.nonzero(regions == reg)
        dist = np.empty((len(boxes), len(rr)))
        for k, b in enumerate(boxes):
            (c1, r1), (c2, r2) = fr.cell(b.x1, b.y1), fr.cell(b.x2, b.y2)
            dc = np.maximum(np.maximum(c1 - cc, 0), cc - c2)
            dr = np.maximum(np.maximum(r1 - rr, 0), rr - r2)
            dist[k] = np.hypot(dc, dr)
        owner = np.argmin(dist, axis=0)
        ids = []
        for k, b in enumerate(boxes):
            sel = owner == k
            if not sel.any():
                lost += 1
                warnings.append(f"line {b.line}: {b.kind} label gets no cells in its shared space, dropped")
                continue
            room_defs.append((b.kind, f"line {b.line}"))
            labels[rr[sel], cc[sel]] = len(room_defs)
            ids.append(len(room_defs))
        if len(ids) > 1:
            shared.append(ids)
    if unlabelled:
        warnings.append(f"{unlabelled} closed region(s) with no label became rooms of category 'room'")
    interior = labels.copy()  # room cells before walls join them

    # --- doors ---------------------------------------------------------------------------
    doors: list[Door] = []
    exterior_cells = np.zeros_like(barrier)
    n_ext = n_unres = 0
    for d, m in zip(plan.doors, door_masks, strict=True):
        sides = _door_sides(interior, regions, outside, fr, d, thick)
        (c1, r1), (c2, r2) = fr.cell(d.x1, d.y1), fr.cell(d.x2, d.y2)
        if sides is None:
            n_unres += 1
            warnings.append(f"line {d.line}: door has no room on either side, ignored")
            exterior_cells |= m
            continue
        a, b = sides
        if a == b:
            n_unres += 1
            warnings.append(f"line {d.line}: door has the same room on both sides, ignored")
            continue
        if a < 0 or b < 0:
            n_ext += 1
            exterior_cells |= m
            continue
        x, y = fr.world((r1 + r2) / 2.0, (c1 + c2) / 2.0)
        yaw = math.atan2(-(r2 - r1), c2 - c1)
        if yaw <= -math.pi / 2 or yaw > math.pi / 2:
            yaw -= math.copysign(math.pi, yaw)
        width = d.length / fr.ppm
        doors.append(Door(len(doors) + 1, (a, b), (round(x, 4), round(y, 4)), round(width, 4), round(yaw, 6),
                          DoorKind.DOOR, True, f"line {d.line}"))

    # --- every cell of the dwelling joins the nearest room; occupancy ----------------------
    dwelling = barrier | (labels > 0)
    _, (ir, ic) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    near = labels[ir, ic]
    reach = ndimage.distance_transform_edt(labels == 0) <= thick + 2
    fill = dwelling & (labels == 0) & reach
    labels[fill] = near[fill]
    occ = np.full((fr.h, fr.w), UNKNOWN, np.int8)
    occ[labels > 0] = FREE
    occ[(labels > 0) & wall.astype(bool) & ~doorm.astype(bool)] = OCCUPIED
    occ[(labels > 0) & exterior_cells] = OCCUPIED
    # a one-cell wall on the grid border of the dwelling keeps rooms closed where walls were thin
    edge = (labels > 0) & (cv2.dilate((labels == 0).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    occ[edge] = OCCUPIED

    # --- openings between rooms of one shared space -------------------------------------
    n_open = 0
    for ids in shared:
        for i, a in enumerate(ids):
            for b in ids[i + 1:]:
                cut = _cut_cells(interior, a, b)
                if len(cut) == 0:
                    continue
                pts = np.array([fr.world(r, c) for r, c in cut])
                centre = pts[np.argmin(((pts - pts.mean(0)) ** 2).sum(1))]
                ext = pts.max(0) - pts.min(0)
                width = float(np.hypot(*ext)) + resolution
                yaw = 0.0 if ext[0] >= ext[1] else math.pi / 2
                doors.append(Door(len(doors) + 1, (a, b), (round(float(centre[0]), 4), round(float(centre[1]), 4)),
                                  round(width, 4), yaw, DoorKind.OPENING, True, "shared space"))
                n_open += 1

    rooms = _rooms(labels, occ, fr, room_defs, shared)
    objects = _objects(plan, fr, labels, interior)
    grid = OccupancyGrid(occ, resolution, (0.0, 0.0, 0.0))
    report = WallplanReport(len(doors) - n_open, n_ext, n_unres, n_open, lost, unlabelled)
    provenance = {
        "source": plan.source,
        "importer": "floorplan-r2v",
        "plan": plan.name,
        "building_type": "RESIDENTIAL",
        "pixels_per_metre": round(plan.pixels_per_metre, 4),
        "scale_method": plan.scale_method,
        "resolution": resolution,
        "wall_thickness": wall_thickness,
        "doors": {"interior": report.interior_doors, "exterior_closed": n_ext, "unresolved": n_unres,
                  "openings": n_open},
        "labels_lost": lost,
        "unlabelled_rooms": unlabelled,
    }
    smap = SemanticMap(grid, labels, rooms, {d.id: d for d in doors}, {o.id: o for o in objects},
                       provenance=provenance, warnings=warnings)
    return ImportResult(smap, plan.source, "r2v", report, tuple(warnings))


def looks_like_r2v_plan(path: Path) -> bool:
    """Whether ``path`` is an R2V plan: its first lines are R2V rows
    (:func:`~intellimove.io.floorplan_r2v.looks_like_r2v`), or its suffix is ``.txt`` and its
    content does not open an XML tag."""
    if looks_like_r2v(path):
        return True
    if path.suffix.lower() == ".txt" and path.is_file():
        with path.open("rb") as f:
            return not f.read(64).lstrip().startswith(b"<")
    return False


def import_r2v_file(path: str | os.PathLike, *, resolution: float = 0.05,
                    pixels_per_metre: float | None = None) -> ImportResult[WallplanReport]:
    """An R2V text file (:func:`~intellimove.io.floorplan_r2v.read_r2v`; ``pixels_per_metre``
    overrides the estimated scale) rasterised at ``resolution`` metres per cell
    (:func:`rasterise_wallplan`)."""
    return rasterise_wallplan(read_r2v(path, pixels_per_metre=pixels_per_metre), resolution=resolution)


#: The R2V wall-plan importer.
IMPORTER = Importer("r2v", looks_like_r2v_plan, import_r2v_file)


def _door_sides(interior: np.ndarray, regions: np.ndarray, outside: set[int], fr: _Frame, d,
                thick: int) -> tuple[int, int] | None:
    """Room ids on the two sides of door ``d`` (-1 = outside), by votes of sample points
    off the door's middle part; ``None`` when neither side has a room."""
    (c1, r1), (c2, r2) = fr.cell(d.x1, d.y1), fr.cell(d.x2, d.y2)
    length = math.hypot(c2 - c1, r2 - r1)
    uc, ur = (c2 - c1) / length, (r2 - r1) / length
    nc, nr = -ur, uc
    votes: list[Counter] = [Counter(), Counter()]
    for t in (0.3, 0.5, 0.7):
        pc, pr = c1 + (c2 - c1) * t, r1 + (r2 - r1) * t
        for k, sign in enumerate((1, -1)):
            for off in range(thick // 2 + 2, thick // 2 + 8):
                c, r = int(round(pc + sign * nc * off)), int(round(pr + sign * nr * off))
                if not (0 <= r < fr.h and 0 <= c < fr.w):
                    votes[k][-1] += 1
                    break
                if interior[r, c] > 0:
                    votes[k][int(interior[r, c])] += 1
                    break
                if regions[r, c] > 0:  # a free cell that is no room: outside or a dropped sliver
                    votes[k][-1] += 1
                    break
    sides = [v.most_common(1)[0][0] if v else -1 for v in votes]
    if sides[0] < 0 and sides[1] < 0:
        return None
    return sides[0], sides[1]


def _cut_cells(interior: np.ndarray, a: int, b: int) -> np.ndarray:
    """Cells of room a that touch room b (4-neighbourhood): the cut between split rooms."""
    la, lb = interior == a, interior == b
    near_b = cv2.dilate(lb.astype(np.uint8), np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)) > 0
    return np.argwhere(la & near_b)


def _rooms(labels: np.ndarray, occ: np.ndarray, fr: _Frame, defs: list[tuple[str, str]],
           shared: list[list[int]]) -> dict[int, Room]:
    boxes = ndimage.find_objects(labels.astype(np.int32))
    counters: Counter[str] = Counter()
    rooms: dict[int, Room] = {}
    for rid, (label, source_id) in enumerate(defs, start=1):
        sl = boxes[rid - 1] if rid - 1 < len(boxes) else None
        if sl is None:
            continue
        inside = labels[sl] == rid
        target = inside & (occ[sl] == FREE)
        if not target.any():
            target = inside
        dist = distance_to_zero(target, border_is_zero=True)
        r, c = np.unravel_index(int(np.argmax(dist)), dist.shape)
        x, y = fr.world(r + sl[0].start, c + sl[1].start)
        cat = (normalise_label(label) if label else None) or "room"
        counters[cat] += 1
        rooms[rid] = Room(rid, f"{cat} {counters[cat]}", cat, (round(x, 4), round(y, 4)),
                          round(float(inside.sum()) * fr.res ** 2, 3), label=label, source_id=source_id)
    return rooms


def _objects(plan: R2VPlan, fr: _Frame, labels: np.ndarray, interior: np.ndarray) -> list[ObjectInstance]:
    objects: list[ObjectInstance] = []
    counters: Counter[str] = Counter()
    for icon in plan.icons:
        c, r = fr.cell(*icon.center)
        ri, ci = min(max(int(round(r)), 0), fr.h - 1), min(max(int(round(c)), 0), fr.w - 1)
        room = int(interior[ri, ci]) or int(labels[ri, ci])
        if not room:
            vals = interior[_box_cells(fr, icon)].ravel()
            vals = vals[vals > 0]
            room = int(Counter(vals.tolist()).most_common(1)[0][0]) if len(vals) else 0
        label = icon.kind.replace("_", " ")
        counters[label] += 1
        x, y = fr.world(r, c)
        wpx, hpx = icon.x2 - icon.x1, icon.y2 - icon.y1
        yaw = 0.0 if wpx >= hpx else math.pi / 2
        objects.append(ObjectInstance(
            f"{label.replace(' ', '_')}#{counters[label]}", label, round(x, 4), round(y, 4), yaw,
            (round(max(wpx, hpx) / fr.ppm, 3), round(min(wpx, hpx) / fr.ppm, 3), 0.0), 1.0,
            room or None, "annotated"))
    return objects
