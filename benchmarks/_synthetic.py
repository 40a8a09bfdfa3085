"""Large synthetic floors for the scale benchmark, tiled from the shared floors.

:func:`wings` lays imported floors (``SemanticMap`` layers, 0.05 m cells, no graph) along
double-loaded corridors — a hospital's or an office park's wings: per wing, floors above a
corridor 3 m wide and floors below it (turned upside down, so that each faces the corridor),
each joined to the corridor by a door 1 m wide cut through its outer wall from its room
nearest the corridor; the corridor is one room per floor it passes, joined by openings; a
spine corridor on the left joins the wings. :func:`warehouse` draws a warehouse: racks 1.2 m
deep between aisles 3 m wide (each aisle a room), cross aisles at both ends and in the middle
(one room per aisle they pass), and pallets and shelves in the aisles.

Everything is map frame (m, x right, y up); grids are ``(row, col)``, row 0 at the top.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from intellimove.core.grid import OccupancyGrid
from intellimove.core.semantic_map import Door, DoorKind, ObjectInstance, Room, SemanticMap

FREE, WALL, UNKNOWN = 0, 100, -1


@dataclass
class _Canvas:
    """A floor drawn cell by cell: grid values, room labels, rooms, doors, objects."""

    h: int
    w: int
    res: float
    grid: np.ndarray = field(init=False)
    labels: np.ndarray = field(init=False)
    rooms: dict[int, Room] = field(default_factory=dict)
    doors: list[Door] = field(default_factory=list)
    objects: list[ObjectInstance] = field(default_factory=list)
    counts: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.grid = np.full((self.h, self.w), UNKNOWN, np.int8)
        self.labels = np.zeros((self.h, self.w), np.uint16)

    def xy(self, row: float, col: float) -> tuple[float, float]:
        """Map point (m) of continuous cell ``(row, col)`` (origin (0, 0) at the bottom-left)."""
        return (col + 0.5) * self.res, (self.h - 1 - row + 0.5) * self.res

    def room(self, name: str, category: str, rows: slice, cols: slice) -> int:
        """A free rectangle of cells as a new room, walled where it borders unknown cells."""
        rid = len(self.rooms) + 1
        self.grid[rows, cols] = FREE
        self.labels[rows, cols] = rid
        r0, r1, c0, c1 = rows.start, rows.stop, cols.start, cols.stop
        for rr, cc in ((slice(max(0, r0 - 1), r0), slice(max(0, c0 - 1), c1 + 1)),
                       (slice(r1, r1 + 1), slice(max(0, c0 - 1), c1 + 1)),
                       (slice(r0, r1), slice(max(0, c0 - 1), c0)), (slice(r0, r1), slice(c1, c1 + 1))):
            block = self.grid[rr, cc]
            block[block == UNKNOWN] = WALL
        self.add_room(rid, name, category, self.xy((r0 + r1 - 1) / 2, (c0 + c1 - 1) / 2),
                      (r1 - r0) * (c1 - c0) * self.res ** 2)
        return rid

    def add_room(self, rid: int, name: str, category: str, anchor: tuple[float, float], area: float,
                 label: str = "") -> None:
        self.rooms[rid] = Room(rid, name, category, anchor, area, label=label)

    def door(self, a: int, b: int, row: float, col: float, width: float, kind: DoorKind, yaw: float) -> None:
        self.doors.append(Door(len(self.doors) + 1, (a, b), self.xy(row, col), width, yaw, kind))

    def obj(self, label: str, x: float, y: float, size: tuple[float, float, float]) -> None:
        n = self.counts[label] = self.counts.get(label, 0) + 1
        oid = f"{label.replace(' ', '_')}#{n}"
        self.objects.append(ObjectInstance(oid, label, x, y, size=size, source="synthetic"))

    def semantic_map(self, name: str) -> SemanticMap:
        grid = OccupancyGrid(self.grid, self.res, (0.0, 0.0, 0.0))
        smap = SemanticMap(grid, self.labels, self.rooms, {d.id: d for d in self.doors}, provenance={
            "source": f"synthetic:{name}", "importer": "synthetic"})
        placed = []
        for o in self.objects:
            r, c = (int(v) for v in grid.world_to_cell(o.x, o.y))
            rid = int(self.labels[r, c])
            if rid:
                placed.append(ObjectInstance(o.id, o.label, o.x, o.y, size=o.size, source=o.source, room=rid))
        return smap.with_objects(placed)


def _paste(canvas: _Canvas, tile: SemanticMap, r0: int, c0: int, flip: bool, tag: str) -> dict[int, int]:
    """Copy ``tile``'s layers into the canvas with its top-left cell at ``(r0, c0)`` (upside
    down when ``flip``); returns the tile's room ids -> the canvas's."""
    g, lab = tile.grid.data, tile.room_labels
    if flip:
        g, lab = g[::-1], lab[::-1]
    h, w = g.shape
    ids = {rid: len(canvas.rooms) + k + 1 for k, rid in enumerate(sorted(tile.rooms))}
    lut = np.zeros(int(lab.max(initial=0)) + 1, np.uint16)
    for rid, new in ids.items():
        if rid < len(lut):
            lut[rid] = new
    canvas.grid[r0:r0 + h, c0:c0 + w] = g
    canvas.labels[r0:r0 + h, c0:c0 + w] = lut[lab]

    def move(x: float, y: float) -> tuple[float, float]:
        r, c = tile.grid.world_to_grid_metres(x, y)  # metres from the tile's bottom-left corner
        row = tile.grid.height - float(c) / tile.grid.resolution if not flip else float(c) / tile.grid.resolution
        col = float(r) / tile.grid.resolution
        return canvas.xy(r0 + row - 0.5, c0 + col - 0.5)

    for rid, room in tile.rooms.items():
        canvas.add_room(ids[rid], f"{room.name} {tag}", room.category, move(*room.anchor), room.area, room.label)
    for d in tile.doors.values():
        cx, cy = move(*d.center)
        canvas.doors.append(Door(len(canvas.doors) + 1, (ids[d.rooms[0]], ids[d.rooms[1]]), (cx, cy), d.width,
                                 -d.yaw if flip else d.yaw, d.kind))
    for o in tile.objects.values():
        x, y = move(o.x, o.y)
        canvas.obj(o.label, x, y, o.size)
    return ids


def _cut_door(canvas: _Canvas, r0: int, c0: int, h: int, w: int, flip: bool, corridor: int,
              rooms: list[int]) -> bool:
    """A passage 1 m wide from the cell of ``rooms`` nearest the tile's corridor side (bottom,
    or top when ``flip``) to the corridor, labelled as the corridor, and a door where it meets
    the room."""
    lab = canvas.labels[r0:r0 + h, c0:c0 + w]
    free = (canvas.grid[r0:r0 + h, c0:c0 + w] == FREE) & np.isin(lab, rooms)
    rows = np.arange(h)[:, None]
    if flip:
        edge = np.where(free, rows, h).min(axis=0)  # first room cell from the top, per column
        score = -edge
    else:
        edge = np.where(free, rows, -1).max(axis=0)  # last room cell from the top, per column
        score = edge
    hw = max(1, round(0.5 / canvas.res))
    for c in np.argsort(-score, kind="stable"):
        if c - hw - 1 < 0 or c + hw + 2 > w or not (0 <= edge[c] < h):
            continue
        band = np.arange(c - hw, c + hw + 1)
        if not ((edge[band] >= 0) & (edge[band] < h)).all():
            continue
        room = lab[edge[c], c]
        if not (lab[edge[band], band] == room).all():
            continue
        for cc in band:
            rr = slice(edge[cc] + 1, h) if not flip else slice(0, edge[cc])
            canvas.grid[r0 + rr.start:r0 + rr.stop, c0 + cc] = FREE
            canvas.labels[r0 + rr.start:r0 + rr.stop, c0 + cc] = corridor
        for cc in (c - hw - 1, c + hw + 1):  # walls beside the passage
            rr = slice(edge[c] + 1, h) if not flip else slice(0, edge[c])
            side = canvas.labels[r0 + rr.start:r0 + rr.stop, c0 + cc]
            canvas.grid[r0 + rr.start:r0 + rr.stop, c0 + cc][side == 0] = WALL
        row = r0 + edge[c] + (0.5 if not flip else -0.5)
        canvas.door(int(room), corridor, row, c0 + c, 2 * hw * canvas.res, DoorKind.DOOR, 0.0)
        return True
    return False


def _wing_layout(tiles: list[SemanticMap], per_wing: int, cw: int) -> tuple[list, int, int]:
    """Per wing ``(above, below, height of the row above, of the row below)``, and the canvas's
    height and width in cells."""
    groups = [tiles[i:i + per_wing] for i in range(0, len(tiles), per_wing)]
    layout = []
    width = 0
    for g in groups:
        above, below = g[0::2], g[1::2]
        layout.append((above, below, max(t.grid.height for t in above), max((t.grid.height for t in below), default=0)))
        width = max(width, sum(t.grid.width + 4 for t in above), sum(t.grid.width + 4 for t in below))
    height = sum(ha + hb + cw + 5 for _, _, ha, hb in layout)
    return layout, height + 2, (cw + 2) + width + 2


def wings_cells(tiles: list[SemanticMap], per_wing: int, *, corridor_m: float = 3.0) -> int:
    """Cells of the floor :func:`wings` would lay out."""
    _, h, w = _wing_layout(tiles, per_wing, round(corridor_m / tiles[0].grid.resolution))
    return h * w


def wings(tiles: list[SemanticMap], per_wing: int, *, corridor_m: float = 3.0) -> SemanticMap:
    """Floors ``tiles`` (one resolution) along double-loaded corridors, ``per_wing`` per wing
    (module docstring)."""
    res = tiles[0].grid.resolution
    cw = round(corridor_m / res)
    layout, h, w = _wing_layout(tiles, per_wing, cw)
    width = w - (cw + 2) - 2
    spine = cw + 2
    canvas = _Canvas(h, w, res)
    top, k, spine_top = 1, 0, 1
    spine_rooms: list[int] = []
    for wing, (above, below, ha, hb) in enumerate(layout):
        cr = top + ha + 1  # first corridor row
        segs, c = [], spine + 1
        placed = []
        for row_tiles, flip in ((above, False), (below, True)):
            c = spine + 1
            for t in row_tiles:
                r0 = cr - t.grid.height - 1 if not flip else cr + cw + 1
                placed.append((t, r0, c, flip))
                c += t.grid.width + 4
        ends = sorted({c0 for _, _, c0, _ in placed} | {spine + 1 + width})
        for a, b in itertools.pairwise(ends):
            segs.append((canvas.room(f"corridor w{wing}-{len(segs) + 1}", "corridor", slice(cr, cr + cw),
                                     slice(a, b)), a, b))
        for (ra, _, b), (rb, _, _) in itertools.pairwise(segs):
            canvas.door(ra, rb, cr + (cw - 1) / 2, b - 0.5, corridor_m, DoorKind.OPENING, math.pi / 2)
        sp = canvas.room(f"spine {wing + 1}", "corridor", slice(spine_top, cr + cw), slice(1, spine - 1))
        canvas.grid[cr:cr + cw, spine - 1:spine + 1] = FREE  # the spine opens onto the wing's corridor
        canvas.labels[cr:cr + cw, spine - 1:spine + 1] = sp
        canvas.door(sp, segs[0][0], cr + (cw - 1) / 2, spine + 0.5, corridor_m, DoorKind.OPENING, math.pi / 2)
        if spine_rooms:
            canvas.door(spine_rooms[-1], sp, spine_top - 0.5, (spine - 1) / 2, (spine - 2) * res, DoorKind.OPENING, 0.0)
        spine_rooms.append(sp)
        spine_top = cr + cw
        for t, r0, c0, flip in placed:
            seg = next(s for s, a, b in segs if a <= c0 < b)
            ids = _paste(canvas, t, r0, c0, flip, f"t{k + 1}")
            k += 1
            for part in t.room_components():  # each connected part of the floor gets its door
                if len(part) >= 2:
                    _cut_door(canvas, r0, c0, t.grid.height, t.grid.width, flip, seg, [ids[r] for r in part])
        top = cr + cw + 1 + hb + 3
    return canvas.semantic_map(f"wings of {len(tiles)} floors")


def warehouse(width_m: float, length_m: float, *, res: float = 0.05, aisle_m: float = 3.0, rack_m: float = 1.2,
              cross_m: float = 4.0, seed: int = 0) -> SemanticMap:
    """A warehouse ``width_m`` x ``length_m`` metres (module docstring): aisles along y in two
    blocks, cross aisles along x at both ends and between the blocks."""
    rng = np.random.default_rng(seed)
    aw, rw, cw = round(aisle_m / res), round(rack_m / res), round(cross_m / res)
    n_aisles = int((width_m / res - rw) // (aw + rw))
    h = round(length_m / res)
    w = n_aisles * (aw + rw) + rw + 2
    canvas = _Canvas(h + 2, w, res)
    block = (h - 3 * cw) // 2
    bands = [(1, 1 + cw), (1 + cw + block, 1 + 2 * cw + block), (h + 1 - cw, h + 1)]
    cross: list[list[int]] = [[] for _ in bands]
    aisles = []
    for i in range(n_aisles):
        c0 = 1 + rw + i * (aw + rw)
        for j, (r0, r1) in enumerate(bands):  # one cross-aisle room per aisle pitch
            a = 1 if i == 0 else c0 - rw
            b = c0 + aw if i < n_aisles - 1 else w - 1
            cross[j].append(canvas.room(f"cross aisle {j + 1}-{i + 1}", "corridor", slice(r0, r1), slice(a, b)))
        for k in range(2):
            r0, r1 = bands[k][1], bands[k + 1][0]
            aisles.append((canvas.room(f"aisle {k + 1}-{i + 1}", "storage", slice(r0, r1), slice(c0, c0 + aw)),
                           r0, r1, c0, k))
    for j in range(len(bands)):
        for i in range(1, n_aisles):
            canvas.door(cross[j][i - 1], cross[j][i], (bands[j][0] + bands[j][1] - 1) / 2,
                        1 + rw + i * (aw + rw) - rw - 0.5, cross_m, DoorKind.OPENING, math.pi / 2)
    for rid, r0, r1, c0, k in aisles:
        i = (c0 - 1 - rw) // (aw + rw)
        for j, row in ((k, r0 - 0.5), (k + 1, r1 - 0.5)):
            canvas.door(rid, cross[j][i], row, c0 + (aw - 1) / 2, aisle_m, DoorKind.OPENING, 0.0)
        for _ in range(max(1, int((r1 - r0) * res // 12))):  # a pallet or a shelf every ~12 m
            r = rng.uniform(r0 + 10, r1 - 10)
            label = "pallet" if rng.random() < 0.5 else "shelf"
            x, y = canvas.xy(r, c0 + (1 if rng.random() < 0.5 else aw - 2))
            canvas.obj(label, x, y, (0.8, 0.8, 1.0) if label == "pallet" else (1.0, 0.4, 2.0))
    canvas.grid[canvas.grid == UNKNOWN] = WALL  # racks
    return canvas.semantic_map(f"warehouse {width_m:.0f} x {length_m:.0f} m")
