"""Hydra / Spark-DSG scene graphs turned into the metric, room and object layers.

:func:`dsg_to_map` turns a :class:`~intellimove.io.dsg.DsgGraph` into the three layers:

* **Metric layer.** Hydra's places are free-space spheres: ``position`` (m) and ``distance``,
  the distance to the nearest obstacle. The floor is at ``floor_z`` (given, the graph's
  ``metadata.intellimove.floor_z``, or the 10th percentile of ``z - distance`` over the places:
  places that rest on the floor have ``z - distance`` = floor height). The horizontal plane
  ``floor_z + slice_height`` cuts each sphere that reaches it in a free disk of radius
  ``sqrt(distance² - (z - slice)²)``; each place–place edge between two such places adds a
  free capsule (the segment, with the smaller of the two disk radii, at least one cell). Those
  cells are free, a one-cell ring around them is occupied (the spheres touch obstacles), and
  every other cell is unknown. The report counts the place edges whose two ends ended up in
  different connected pieces (0 by construction, checked).
* **Rooms.** A place's room is its parent room node (room–place edge); a place with none takes
  the room of the nearest place along place–place edges that has one. Free cells take the room
  of the disk covering them (the smaller disk where two overlap), other free cells the room of
  the nearest disk. A graph with no room nodes (or none reached by any place) falls back to
  segmenting the metric layer (``intellimove.rooms``, ``constriction``), with a warning.
  Room names come from the room layer's label space, else an informative ``name`` attribute;
  categories from :func:`~intellimove.core.vocabulary.normalise_label` (``room`` when unknown).
* **Doors.** A place named ``door:N`` (what the exporter writes) is that door. Other
  place–place edges whose two places lie in different rooms are grouped per room pair and
  chained within 1 m; each group is one door at its widest crossing (width = twice the smaller
  disk radius there, yaw across the edge).
* **Objects.** Label = the object layer's label space entry for ``semantic_label`` (or an
  override table), else an informative ``name``, else ``label <id>`` with a warning. Position
  = ``position`` (or the bounding-box centre); size and yaw from the bounding box. The room is
  the room of its parent place, else the room under it.

:func:`import_dsg_file` reads a graph file and does the above: the registry's ``"dsg"``
importer (:data:`IMPORTER`). The way back, a map as a Spark-DSG document, is
:func:`intellimove.exporters.dsg.map_to_dsg`; the fields it keeps in each node's
``metadata.intellimove`` (door width, object id/size/source/confidence, room category) are
read back here.
"""

from __future__ import annotations

import math
import os
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from scipy import ndimage
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial.distance import pdist, squareform

from ..core.errors import MapFormatError, MapValueError, brief
from ..core.grid import FREE, OCCUPIED, UNKNOWN, OccupancyGrid
from ..core.semantic_map import Door, DoorKind, ObjectInstance, Room, SemanticMap
from ..core.vocabulary import VOCABULARY, canonical_object_label, normalise_label
from ..io.dsg import (
    BINARY_SUFFIXES,
    OBJECTS_LAYER,
    PLACES_LAYER,
    ROOMS_LAYER,
    DsgGraph,
    DsgNode,
    box_of,
    is_int,
    number,
    read_dsg,
    vector,
)
from ..rooms import room_anchor_area
from .limits import MAX_CELLS
from .result import Importer, ImportResult

#: Default height (m) above the floor of the plane that cuts the places' spheres.
DEFAULT_SLICE_HEIGHT = 0.5
#: Place–place edges across two rooms within this distance (m) of each other are one door.
DOOR_CHAIN = 1.0


@dataclass(frozen=True)
class DsgReport:
    """What :func:`dsg_to_map` noticed: the floor and slice heights (m, graph frame), how many
    places reach the slice of how many, the place edges the raster split (0 by construction)
    and where the rooms came from (``"graph"`` or ``"segmentation"``)."""

    floor_z: float
    slice_z: float
    places_used: int
    places_total: int
    disconnected_edges: int
    rooms_from: str


@dataclass
class _Slice:
    """The graph's places cut by the plane ``z = slice_z`` (graph frame, metres) and the
    metric layer drawn from them: what rooms, doors and objects are built from."""

    graph: DsgGraph
    kinds: dict[int, str]  # node id -> "place", "room", "object", "agent" or "other"
    places: list[DsgNode]
    index: dict[int, int]  # place node id -> its row in P, D, R, on
    P: np.ndarray  # (N, 3) place positions (m)
    D: np.ndarray  # (N,) distance to the nearest obstacle (m)
    R: np.ndarray  # (N,) radius (m) of the free disk the plane cuts (0 off the plane)
    on: np.ndarray  # (N,) bool: the place reaches the plane
    pp_edges: list[tuple[int, int]]  # place-place edges as rows
    live_edges: int  # place-place edges with both ends on the plane
    disconnected: int  # of those, the ones whose ends lie in different free pieces
    grid: OccupancyGrid
    floor_z: float
    slice_z: float
    robot_radius: float
    warnings: list[str]

    def report(self, rooms: dict[int, Room], room_labels: np.ndarray, doors: dict[int, Door],
               objects: list[ObjectInstance], rooms_from: str,
               extra: dict | None = None) -> ImportResult[DsgReport]:
        """The import of a map of these layers; ``rooms_from`` is ``graph`` or ``segmentation``."""
        used = int(self.on.sum())
        prov = {"source": self.graph.source, "importer": "spark-dsg", "encoding": self.graph.version,
                "resolution": self.grid.resolution, "floor_z": round(self.floor_z, 4),
                "slice_z": round(self.slice_z, 4), "places": {"total": len(self.places), "used": used},
                "place_edges": {"on_slice": self.live_edges, "disconnected": self.disconnected},
                "rooms_from": rooms_from, **(extra or {})}
        smap = SemanticMap(self.grid, room_labels, rooms, doors, {o.id: o for o in objects},
                           robot_radius=self.robot_radius, provenance=prov, warnings=self.warnings)
        report = DsgReport(self.floor_z, self.slice_z, used, len(self.places), self.disconnected, rooms_from)
        return ImportResult(smap, self.graph.source, "dsg", report, tuple(self.warnings))


def _is_generic_name(name: Any) -> bool:
    """Hydra's default names (``O(3)``, ``R(0)``) say nothing."""
    return not isinstance(name, str) or not name.strip() or (len(name) >= 4 and name[1] == "(" and name[-1] == ")")


def _meta(node: DsgNode) -> dict:
    m = node.attributes.get("metadata")
    m = m.get("intellimove") if isinstance(m, dict) else None
    return m if isinstance(m, dict) else {}


def _kind(node: DsgNode) -> str:
    t = node.type
    if t.startswith("Object"):
        return "object"
    if t.startswith("Place"):
        return "place"
    if t.startswith("Room"):
        return "room"
    if t.startswith("Agent"):
        return "agent"
    if not t:  # no type: Spark-DSG's fixed layers
        return {OBJECTS_LAYER: "object", PLACES_LAYER: "place", ROOMS_LAYER: "room"}.get(node.layer, "other")
    return "other"


def dsg_to_map(
    graph: DsgGraph,
    *,
    resolution: float = 0.05,
    slice_height: float = DEFAULT_SLICE_HEIGHT,
    floor_z: float | None = None,
    labels: dict[int, str] | None = None,
    robot_radius: float = 0.2,
) -> ImportResult[DsgReport]:
    """The layers of ``graph`` (see the module docstring): a map without graph edges.

    ``resolution`` is the cell size (m), ``slice_height`` the height (m) above the floor of
    the cutting plane, ``floor_z`` the floor's z (m, estimated when ``None``), ``labels`` an
    object label table ``{semantic_label: name}`` used before the graph's own label space,
    ``robot_radius`` (m) the map's robot radius (also used when the rooms are segmented).
    """
    where = graph.source
    if not (math.isfinite(resolution) and resolution > 0 and math.isfinite(slice_height)
            and (floor_z is None or math.isfinite(floor_z))):
        raise MapValueError(f"resolution must be a finite number > 0, slice_height and floor_z finite (metres); "
                            f"got {resolution}, {slice_height}, {floor_z}")
    kinds = {nid: _kind(n) for nid, n in graph.nodes.items()}
    places = [n for n in graph.nodes.values() if kinds[n.id] == "place"]
    if not places:
        raise MapFormatError(f"{where}: the graph has no places (layer {PLACES_LAYER}): there is no free-space "
                             "information to draw the metric layer from")
    pos, dist = [], []
    for p in places:
        xyz, given = vector(p.attributes, "position"), p.attributes.get("distance")
        if xyz is None:
            raise MapFormatError(f"{where}: nodes[{p.index}] (place {p.symbol}): attributes.position: expected "
                                 "[x, y, z] in metres")
        d = number(given)
        if d is None or d < 0:
            raise MapFormatError(f"{where}: nodes[{p.index}] (place {p.symbol}): attributes.distance: expected "
                                 f"a finite number >= 0 (metres to the nearest obstacle), got {brief(given)}")
        pos.append(xyz)
        dist.append(d)
    P, D = np.array(pos), np.array(dist)
    bound = 1e100  # metres: beyond it squares and spans overflow; the cell limit below catches the rest
    if (np.abs(P) > bound).any() or (bound < D).any():
        worst = int(np.argmax(np.maximum(np.abs(P).max(axis=1), D)))
        place = places[worst]
        raise MapFormatError(f"{where}: nodes[{place.index}] (place {place.symbol}): position or distance "
                             f"beyond {bound:.0e} m (x = {P[worst, 0]:.4g}, y = {P[worst, 1]:.4g}, "
                             f"z = {P[worst, 2]:.4g}, distance = {D[worst]:.4g}); check that place")
    warnings: list[str] = []
    if floor_z is None:
        meta = graph.metadata.get("intellimove")
        fz = number(meta.get("floor_z")) if isinstance(meta, dict) else None
        floor_z = fz if fz is not None else float(np.percentile(P[:, 2] - D, 10))
    slice_z = floor_z + slice_height
    r2 = D**2 - (P[:, 2] - slice_z) ** 2
    on = r2 > 0
    if not on.any():
        raise MapFormatError(f"{where}: no place reaches the plane z = {slice_z:.2f} m (floor {floor_z:.2f} m + "
                             f"{slice_height} m); choose another --slice-height or --floor-z")
    R = np.sqrt(np.maximum(r2, 0.0))
    index = {p.id: i for i, p in enumerate(places)}
    pp_edges = [(index[e.source], index[e.target]) for e in graph.edges
                if e.source in index and e.target in index and e.source != e.target]

    # --- metric layer
    lo = (P[on, :2] - R[on, None]).min(axis=0) - 0.5
    hi = (P[on, :2] + R[on, None]).max(axis=0) + 0.5
    w, h = math.ceil((hi[0] - lo[0]) / resolution), math.ceil((hi[1] - lo[1]) / resolution)
    if w * h > MAX_CELLS:  # before allocating: one outlier place would exhaust memory
        mid = np.median(P[on, :2], axis=0)
        far = int(np.flatnonzero(on)[np.argmax(np.abs(P[on, :2] - mid).max(axis=1) + R[on])])
        raise MapFormatError(
            f"{where}: the places span {hi[0] - lo[0]:.4g} m x {hi[1] - lo[1]:.4g} m ({w} x {h} cells at "
            f"{resolution} m): more than {MAX_CELLS:,} cells; the place furthest out is nodes[{places[far].index}] "
            f"(place {places[far].symbol}) at x = {P[far, 0]:.4g} m, y = {P[far, 1]:.4g} m with distance "
            f"{D[far]:.4g} m; check that place or --resolution")
    origin = (float(lo[0]), float(lo[1]), 0.0)

    def cell_f(xy: np.ndarray) -> np.ndarray:  # map frame (m) -> continuous (col, row)
        return np.stack([(xy[..., 0] - lo[0]) / resolution - 0.5,
                         h - 1 - ((xy[..., 1] - lo[1]) / resolution - 0.5)], axis=-1)

    S = 16  # sub-pixel shift for OpenCV drawing
    C = np.round(cell_f(P[:, :2]) * S).astype(np.int64)
    free = np.zeros((h, w), np.uint8)
    for i in np.flatnonzero(on):
        cv2.circle(free, (int(C[i, 0]), int(C[i, 1])), max(1, round(R[i] / resolution * S)), 1, -1, cv2.LINE_8, 4)
    live = [(a, b) for a, b in pp_edges if on[a] and on[b]]
    for a, b in live:
        thick = max(1, round(2 * min(R[a], R[b]) / resolution))
        pa, pb = C[a] / S, C[b] / S
        cv2.line(free, (round(pa[0]), round(pa[1])), (round(pb[0]), round(pb[1])), 1, thick, cv2.LINE_8)
    free_b = free.astype(bool)
    occ = np.full((h, w), UNKNOWN, np.int8)
    occ[cv2.dilate(free, np.ones((3, 3), np.uint8)).astype(bool)] = OCCUPIED
    occ[free_b] = FREE
    grid = OccupancyGrid(occ, resolution, origin)
    _, comp = cv2.connectedComponents(free, connectivity=8)
    rc = np.clip(np.round(C / S).astype(np.int64), 0, [w - 1, h - 1])
    disconnected = sum(int(comp[rc[a, 1], rc[a, 0]] != comp[rc[b, 1], rc[b, 0]]) for a, b in live)

    # --- rooms of places
    room_nodes = sorted((n for n in graph.nodes.values() if kinds[n.id] == "room"), key=lambda n: n.id)
    room_of_node = {n.id: k + 1 for k, n in enumerate(room_nodes)}
    place_room = np.zeros(len(places), np.int64)
    for e in graph.edges:
        for a, b in ((e.source, e.target), (e.target, e.source)):
            if a in room_of_node and b in index:
                if place_room[index[b]] and place_room[index[b]] != room_of_node[a]:
                    warnings.append(f"place {places[index[b]].symbol} has two rooms; kept the first")
                    continue
                place_room[index[b]] = room_of_node[a]
    neighbours: dict[int, list[int]] = {}
    for a, b in pp_edges:
        neighbours.setdefault(a, []).append(b)
        neighbours.setdefault(b, []).append(a)
    queue = deque(int(i) for i in np.flatnonzero(place_room))
    while queue:  # rooms spread to room-less places along place edges (nearest by hops)
        here = queue.popleft()
        for j in neighbours.get(here, []):
            if not place_room[j]:
                place_room[j] = place_room[here]
                queue.append(j)

    cut = _Slice(graph=graph, kinds=kinds, places=places, index=index, P=P, D=D, R=R, on=on, pp_edges=pp_edges,
                 live_edges=len(live), disconnected=disconnected, grid=grid, floor_z=floor_z, slice_z=slice_z,
                 robot_radius=robot_radius, warnings=warnings)
    label_space = {k: v for (layer, _), t in graph.labelspaces.items() if layer == ROOMS_LAYER for k, v in t.items()}
    if not room_nodes or not place_room[on].any():
        return _segmented_rooms(cut, labels)

    seeds = np.zeros((h, w), np.uint16)
    for i in sorted(np.flatnonzero(on & (place_room > 0)), key=lambda i: -R[i]):  # smaller disks win overlaps
        cv2.circle(seeds, (int(C[i, 0]), int(C[i, 1])), max(1, round(R[i] / resolution * S)),
                   int(place_room[i]), -1, cv2.LINE_8, 4)
    seeds[~free_b] = 0
    if seeds.any():
        _, (ir, ic) = ndimage.distance_transform_edt(seeds == 0, return_indices=True)
        room_labels = np.where(free_b, seeds[ir, ic], 0).astype(np.uint16)
    else:
        room_labels = seeds
    rooms: dict[int, Room] = {}
    counters: Counter[str] = Counter()
    present = set(np.unique(room_labels).tolist()) - {0}
    for node in room_nodes:
        rid = room_of_node[node.id]
        if rid not in present:
            warnings.append(f"room {node.symbol}: none of its places reaches the floor slice; dropped")
            continue
        meta = _meta(node)
        label = meta.get("label") if isinstance(meta.get("label"), str) else None
        sem = node.attributes.get("semantic_label")
        if label is None and is_int(sem) and sem in label_space:
            label = label_space[sem]
        if label is None and not _is_generic_name(node.attributes.get("name")):
            label = node.attributes["name"]
        category = meta.get("category") if meta.get("category") in VOCABULARY else None
        category = category or (normalise_label(label) if label else None) or "room"
        counters[category] += 1
        given_name = meta.get("name")
        name = given_name if isinstance(given_name, str) and given_name else f"{category} {counters[category]}"
        anchor, area = _anchor_area(grid, room_labels, rid)
        rooms[rid] = Room(rid, name, category, anchor, area, label=label or "", source_id=node.symbol)
    room_labels[~np.isin(room_labels, list(rooms))] = 0

    # --- doors
    doors = _doors(cut, place_room, rooms, room_labels)
    objects = _objects(cut, place_room, SemanticMap(grid, room_labels, rooms, doors), labels)
    return cut.report(rooms, room_labels, doors, objects, "graph")


def _anchor_area(grid: OccupancyGrid, labels: np.ndarray, rid: int) -> tuple[tuple[float, float], float]:
    rows, cols = np.nonzero(labels == rid)
    r0, c0 = int(rows.min()), int(cols.min())
    return room_anchor_area(grid, labels[r0:rows.max() + 1, c0:cols.max() + 1] == rid, (r0, c0))


def _segmented_rooms(cut: _Slice, labels: dict[int, str] | None) -> ImportResult[DsgReport]:
    """Rooms and doors segmented from the metric layer (no room node holds a place on the
    slice); objects in the room under their parent place or themselves."""
    from ..rooms import room_layer, segment_rooms

    cut.warnings.append("rooms: no room node holds a place on the floor slice; rooms were segmented from the "
                        "metric layer (constriction)")
    seg = segment_rooms(cut.grid)
    if seg.n_rooms == 0:
        raise MapFormatError(f"{cut.graph.source}: no rooms in the graph and none found in the free space of its "
                             "places")
    base = room_layer(cut.grid, seg, robot_radius=cut.robot_radius)
    place_room = np.array([base.room_at(float(x), float(y)) or 0 for x, y in cut.P[:, :2]], np.int64)
    objects = _objects(cut, place_room, base, labels)
    return cut.report(base.rooms, base.room_labels, base.doors, objects, "segmentation", {"method": seg.method})


def _doors(cut: _Slice, place_room: np.ndarray, rooms: dict[int, Room],
           room_labels: np.ndarray) -> dict[int, Door]:
    """Doors: the ``door:N`` places, then one per chain of place edges across two rooms."""
    places, P, R, on, pp_edges, grid, warnings = cut.places, cut.P, cut.R, cut.on, cut.pp_edges, cut.grid, cut.warnings
    doors: dict[int, Door] = {}
    used: set[int] = set()
    neighbours: dict[int, set[int]] = {}
    for a, b in pp_edges:
        neighbours.setdefault(a, set()).add(b)
        neighbours.setdefault(b, set()).add(a)
    for i, p in enumerate(places):  # explicit door places (what the exporter writes)
        name = p.attributes.get("name")
        if not (isinstance(name, str) and name.startswith("door:")):
            continue
        used.add(i)
        meta = _meta(p)
        sides = sorted({int(place_room[j]) for j in neighbours.get(i, ()) if place_room[j] in rooms}
                       | ({int(place_room[i])} if place_room[i] in rooms else set()))
        if len(sides) != 2:
            warnings.append(f"place {p.symbol} ({name}) joins {len(sides)} room(s), not 2; no door made")
            continue
        given_width = number(meta.get("width"))
        width = given_width if given_width is not None and given_width > 0 else max(2 * float(R[i]), grid.resolution)
        yaw = number(meta.get("yaw")) or 0.0
        key = name.removeprefix("door:")
        did = int(key) if key.isdigit() and int(key) not in doors else len(doors) + 1
        while did in doors:
            did += 1
        doors[did] = Door(did, (sides[0], sides[1]), (float(P[i, 0]), float(P[i, 1])), width, yaw,
                          DoorKind(meta["kind"]) if meta.get("kind") in ("door", "opening") else DoorKind.DOOR,
                          bool(meta.get("open", True)), p.symbol)
    crossings: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for a, b in pp_edges:
        ra, rb = int(place_room[a]), int(place_room[b])
        if a in used or b in used or ra == rb or ra not in rooms or rb not in rooms or not (on[a] and on[b]):
            continue
        crossings.setdefault((min(ra, rb), max(ra, rb)), []).append((a, b))
    for pair, edges in sorted(crossings.items()):
        mids = np.array([(P[a, :2] + P[b, :2]) / 2 for a, b in edges])
        group = _chains(mids, DOOR_CHAIN)
        for g in range(int(group.max()) + 1):
            members = np.flatnonzero(group == g).tolist()
            k = max(members, key=lambda m: min(R[edges[m][0]], R[edges[m][1]]))
            a, b = edges[k]
            d = P[b, :2] - P[a, :2]
            yaw = math.atan2(d[1], d[0]) + math.pi / 2
            yaw = math.atan2(math.sin(yaw), math.cos(yaw))
            if yaw <= -math.pi / 2 or yaw > math.pi / 2:
                yaw -= math.copysign(math.pi, yaw)
            did = len(doors) + 1
            while did in doors:
                did += 1
            width = max(2 * float(min(R[a], R[b])), 2 * grid.resolution)
            center = _snap(grid, room_labels, mids[k], pair)
            doors[did] = Door(did, pair, center, round(width, 4), round(yaw, 6),
                              source_id=f"{places[a].symbol}-{places[b].symbol}")
    return doors


def _snap(grid: OccupancyGrid, labels: np.ndarray, xy: np.ndarray, pair: tuple[int, int]) -> tuple[float, float]:
    """The centre of the free cell of either room nearest map point ``xy`` (m)."""
    rows, cols = np.nonzero(np.isin(labels, pair))
    x, y = grid.cell_to_world(rows, cols)
    k = int(np.argmin((x - xy[0]) ** 2 + (y - xy[1]) ** 2))
    return round(float(x[k]), 4), round(float(y[k]), 4)


def _chains(points: np.ndarray, gap: float) -> np.ndarray:
    """Single-linkage groups of ``points`` (m) closer than ``gap``: a group id per point,
    groups numbered in order of their first point."""
    close = squareform(pdist(points)) < gap
    return connected_components(csr_matrix(close), directed=False)[1]


def _objects(cut: _Slice, place_room: np.ndarray, smap: SemanticMap,
             labels: dict[int, str] | None) -> list[ObjectInstance]:
    """The object nodes as objects. Label: ``metadata.intellimove.label``, else ``labels``, the
    label space or a ``name``, in the planner's canonical word; id, confidence and source from
    ``metadata.intellimove`` when present (what the exporter writes), else
    ``<label>#<k>``, 1.0 and ``detected``."""
    graph, kinds, index, warnings = cut.graph, cut.kinds, cut.index, cut.warnings
    parent: dict[int, int] = {}
    for e in graph.edges:
        for a, b in ((e.source, e.target), (e.target, e.source)):
            if a in index and kinds.get(b) == "object" and place_room[index[a]] in smap.rooms:
                parent.setdefault(b, int(place_room[index[a]]))
    found = []
    unknown: dict[int, list[str]] = {}
    for node in sorted((n for n in graph.nodes.values() if kinds[n.id] == "object"), key=lambda n: n.index):
        attrs = node.attributes
        meta = _meta(node)
        box = box_of(attrs)
        xyz = vector(attrs, "position")
        if xyz is None:
            if box is None:
                raise MapFormatError(f"{graph.source}: nodes[{node.index}] (object {node.symbol}): no position "
                                     "(attributes.position missing or not [x, y, z], and no valid bounding_box)")
            xyz = box[0]
            warnings.append(f"object {node.symbol}: no position; used its bounding-box centre")
        sem = attrs.get("semantic_label") if is_int(attrs.get("semantic_label")) else None
        space = graph.labelspaces.get((node.layer, node.partition), {})
        label = _text(meta.get("label"))
        if label is None and labels and sem in labels:
            label = labels[sem]
        if label is None and sem in space:
            label = space[sem]
        if label is None and not _is_generic_name(attrs.get("name")):
            label = attrs["name"].strip()
        if label is None:
            label = f"label {sem}" if sem is not None else "object"
            unknown.setdefault(-1 if sem is None else sem, []).append(node.symbol)
        label = canonical_object_label(label.replace("_", " ").strip().lower() or "object")
        size = meta.get("size")
        if isinstance(size, list) and len(size) == 3 and all(number(v) is not None for v in size):
            size = tuple(float(v) for v in size)
        elif box is not None:
            size = tuple(round(v, 4) for v in box[1])
        else:
            size = (0.0, 0.0, 0.0)
        yaw = number(meta.get("yaw"))
        confidence = number(meta.get("confidence"))
        found.append((label, _text(meta.get("id")), round(xyz[0], 4), round(xyz[1], 4),
                      yaw if yaw is not None else (box[2] if box else 0.0), size,
                      confidence if confidence is not None and 0.0 <= confidence <= 1.0 else 1.0,
                      parent.get(node.id) or smap.room_at(xyz[0], xyz[1]), _text(meta.get("source")) or "detected"))
    taken = {oid for _, oid, *_ in found if oid is not None}
    seen: set[str] = set()
    counters: Counter[str] = Counter()
    out = []
    for label, oid, x, y, yaw, size, confidence, room, source in found:
        if oid is None or oid in seen:  # ids from the label used: tv -> television#1
            while oid is None or oid in taken:
                counters[label] += 1
                oid = f"{label.replace(' ', '_')}#{counters[label]}"
            taken.add(oid)
        seen.add(oid)
        out.append(ObjectInstance(oid, label, x, y, float(yaw), size, confidence, room, source))
    for sem, nodes in sorted(unknown.items()):
        if sem < 0:
            warnings.append(f"objects {', '.join(nodes)}: no integer semantic_label and no name; labelled 'object'")
        else:
            warnings.append(f"objects {', '.join(nodes)}: semantic_label {sem} is not in the graph's label space; "
                            f"labelled 'label {sem}' (give names with --labels)")
    return out


def _text(v: Any) -> str | None:
    """``v`` when it is a non-empty string, else ``None``."""
    return v if isinstance(v, str) and v.strip() else None


def looks_like_dsg(path: Path) -> bool:
    """Whether ``path`` is a Spark-DSG scene graph: a ``.json``, ``.sparkdsg`` or ``.bson``
    suffix, or content that opens a JSON object."""
    if path.suffix.lower() in (".json", *BINARY_SUFFIXES):
        return True
    try:
        with path.open("rb") as f:
            return f.read(64).lstrip().startswith(b"{")
    except OSError:
        return False


def import_dsg_file(path: str | os.PathLike, *, resolution: float = 0.05, slice_height: float = DEFAULT_SLICE_HEIGHT,
                    floor_z: float | None = None, labels: dict[int, str] | None = None,
                    robot_radius: float = 0.2) -> ImportResult[DsgReport]:
    """A Spark-DSG scene graph file (:func:`~intellimove.io.dsg.read_dsg`: ``.json``, or
    ``.sparkdsg``/``.bson`` with the ``dsg`` extra) as layers (:func:`dsg_to_map`, which says
    what the options mean)."""
    return dsg_to_map(read_dsg(path), resolution=resolution, slice_height=slice_height, floor_z=floor_z,
                      labels=labels, robot_radius=robot_radius)


#: The Spark-DSG scene-graph importer.
IMPORTER = Importer("dsg", looks_like_dsg, import_dsg_file)
