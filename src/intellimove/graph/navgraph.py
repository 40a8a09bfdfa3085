"""Build-time precomputation that makes every plan a handful of look-ups.

For a map and a robot radius:

* **Portals** are the places where a path may cross from one room into another: along a
  doorway or an *opening* (an open cut between spaces of one open area), both ends of the
  walkable stretch where the rooms meet and one every ``opening_spacing`` metres between, so
  that paths round a door jamb or cross a wide opening where they should instead of detouring
  through its middle.
* **Fields**: per room, one exact 8-connected geodesic distance field (with predecessors)
  over the room's walkable cells from each *source*: the room's portals, its anchor and its
  reflex corners (inner corners of the walkable area, where shortest paths bend). Distances
  from a start anywhere in a room to every source are then array look-ups, and so are
  source-to-object distances.
* **Targets**: objects and room anchors, each with the distance from every source of its room
  and the cell that distance is measured to.
* **Portal graph**: portal-portal distances inside each room. Per cost model (distance, time,
  avoided/forbidden rooms, closed doors) its all-pairs shortest paths are computed once (a few
  ms) and cached; a plan then reads the best door sequence off the matrix.
* **Semantic-graph sources**: per room, the fields from the room's anchor and its door centres
  that weigh the semantic graph's edges (:func:`~intellimove.graph.edges.semantic_edges`), so
  the map's graph and the planner's are read off one computation.

:func:`navgraph` builds a :class:`NavGraph` once per map and robot radius and keeps it while the
map is unchanged; :class:`~intellimove.graph.editor.MapEditor` keeps it current under edits.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Hashable, Iterator
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path

from ..core.errors import MapValueError
from ..core.geodesic import RegionGraph, distance_fields, field_blocks, steps_of, trace_steps
from ..core.grid import COST_INSCRIBED, Costmap, distance_to_zero, inflate
from ..core.semantic_map import DoorKind, ObjectInstance, SemanticMap, object_node, room_node
from . import parallel
from .cache import ByteCache, nbytes_of
from .costs import CostModel
from .metric import grid_point, segments_clear, simplify
from .spaces import RoomSpace, door_passable, door_reach, object_reach, room_spaces

_SQRT2 = math.sqrt(2.0)
#: Grid moves a traced path skips at once where the room is open enough for each
#: (:func:`_skip_classes`): fewer kept cells make tracing and simplifying long paths cheaper.
TRACE_STRIDES = (4, 16)


@dataclass(frozen=True)
class Portal:
    """A crossing point between two rooms: door ``door`` at map point ``point`` (m)."""

    index: int
    door: int
    point: tuple[float, float]
    rooms: tuple[int, int]
    reach: float


@dataclass(eq=False)
class EdgeSources:
    """The semantic graph's sources of one room: node ids (the room's anchor, then its doors
    that the robot fits through) and their seeds (empty: unreachable). Their fields
    (:meth:`dist`) are made when asked for and kept in ``cache`` (bounded in bytes): the
    map's edges are read off them once, and again only for an object added to the room."""

    room: int
    space: RoomSpace
    nodes: list[str]
    seeds: list[tuple[np.ndarray, np.ndarray]]
    cache: ByteCache[np.ndarray] | None = None

    def live(self) -> list[tuple[str, tuple[np.ndarray, np.ndarray]]]:
        """The sources that have seeds, ``(node, seeds)``; the k-th is row k of :meth:`dist`."""
        return [(n, s) for n, s in zip(self.nodes, self.seeds, strict=True) if len(s[0])]

    def dist(self) -> np.ndarray:
        """``(live sources, N)`` float64 metres from each live source to every node of the room."""
        def make() -> np.ndarray:
            out = distance_fields(self.space.graph, [s for _, s in self.live()])
            assert isinstance(out, np.ndarray)
            return out
        return make() if self.cache is None else self.cache.get_or_make(self, make)


class FieldStore:
    """Room fields kept within ``max_bytes`` (least recently used go first); a field asked for
    after it went is made again (:attr:`remade` counts those). A :class:`NavGraph` built with a
    ``field_bytes`` budget keeps its fields here: plans in the rooms kept are as fast as ever, a
    plan that starts or ends in a room whose fields went first pays for one room's searches."""

    def __init__(self, max_bytes: int) -> None:
        self.cache: ByteCache[tuple[np.ndarray, np.ndarray]] = ByteCache(max_bytes, "fields")
        self.remade = 0

    def get(self, rf: RoomField) -> tuple[np.ndarray, np.ndarray]:
        hit = self.cache.get(rf)
        if hit is None:
            self.remade += 1
            hit = self.cache.put(rf, _room_fields(rf.space.graph, rf.seeds))
        return hit


@dataclass(eq=False)
class RoomField:
    """Distance fields of one room: ``dist[k, node]`` metres (float32) from source k and
    ``step[k, node]`` the move back towards source k (:func:`~intellimove.core.geodesic.steps_of`:
    the predecessor's node number minus the node's, 0 at the source's seeds; int16 where the
    room allows); ``open[node]`` how far a trace may skip there (0: one move, 1: four, 2:
    sixteen: :func:`_skip_classes`). ``seeds`` are
    the sources' seeds; with a ``store`` (a budget in bytes: :class:`FieldStore`) the fields
    live there and are made again from them when asked for after they went."""

    room: int
    space: RoomSpace
    kinds: list[str]  # "anchor" | "portal" | "corner", per row
    points: np.ndarray  # (k, 2) source positions, map frame
    _dist: np.ndarray | None  # (k, N) float32, when kept here
    _step: np.ndarray | None  # (k, N) int16 or int32, when kept here
    open: np.ndarray  # (N,) uint8
    portal_rows: dict[int, int]  # portal index -> row
    anchor_row: int | None
    edges: EdgeSources | None = None
    seeds: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    store: FieldStore | None = None

    @property
    def dist(self) -> np.ndarray:
        """``(k, N)`` float32 metres from each source."""
        if self._dist is not None:
            return self._dist
        assert self.store is not None
        return self.store.get(self)[0]

    @property
    def step(self) -> np.ndarray:
        """``(k, N)`` int16 (or int32) moves back towards each source."""
        if self._step is not None:
            return self._step
        assert self.store is not None
        return self.store.get(self)[1]

    @property
    def edge_nodes(self) -> list[str]:
        return self.edges.nodes if self.edges is not None else []

    @property
    def edge_seeds(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return self.edges.seeds if self.edges is not None else []

    @property
    def edge_dist(self) -> np.ndarray:
        """The semantic graph's fields of this room (:meth:`EdgeSources.dist`, made on demand)."""
        return self.edges.dist() if self.edges is not None else np.zeros((0, self.space.graph.n))

@dataclass(eq=False)
class Target:
    """A place to plan to: an object or a room anchor. ``via[k]`` is the distance (m) from
    source row k of the target's room; ``seed_of[k]`` the node it is measured to. ``seeds``
    (int32 node numbers) are the cells within its reach; their distances to ``point``
    (``offsets``) and positions (``points``, map frame) are computed when asked for, except
    for the ``sample`` (<= 64 spread-out seeds and the closest one, for straight approaches),
    whose are kept."""

    node: str
    room: int
    point: tuple[float, float]
    seeds: np.ndarray
    via: np.ndarray
    seed_of: np.ndarray
    sample: np.ndarray
    sample_points: np.ndarray  # (len(sample), 2) map frame
    sample_offsets: np.ndarray
    approach: int  # the seed closest to the point (where a straight approach ends)
    space: RoomSpace
    costmap: Costmap

    @property
    def offsets(self) -> np.ndarray:
        """Octile metres from each seed to :attr:`point` (as :func:`~.spaces.reachable_cells` measures)."""
        x, y = self._xy(self.seeds)
        dx, dy = np.abs(x - self.point[0]), np.abs(y - self.point[1])
        return np.maximum(dx, dy) + (math.sqrt(2.0) - 1.0) * np.minimum(dx, dy)

    @property
    def points(self) -> np.ndarray:
        """``(len(seeds), 2)`` map-frame positions (m) of the seeds."""
        return np.stack(self._xy(self.seeds), axis=1)

    def _xy(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cells = self.space.graph.cells[nodes]
        return self.costmap.cell_to_world(cells[:, 0] + self.space.window[0].start,
                                          cells[:, 1] + self.space.window[1].start)

    @property
    def nbytes(self) -> int:
        return int(self.seeds.nbytes + self.via.nbytes + self.seed_of.nbytes + self.sample.nbytes
                   + self.sample_points.nbytes + self.sample_offsets.nbytes)


@dataclass(eq=False)
class Routing:
    """All-pairs portal distances and predecessors for one cost model."""

    dist: np.ndarray
    pred: np.ndarray
    hop_room: dict[tuple[int, int], int]


#: Bytes the routing matrices of cost models other than the latest few may hold together
#: (each is portals x portals float64 + int32); at least three of the current size are kept.
ROUTING_BYTES = 64 << 20
#: Bytes the semantic graph's fields made on demand (:meth:`EdgeSources.dist`) may hold together.
EDGE_FIELD_BYTES = 64 << 20


@dataclass(eq=False)
class EdgeLayer:
    """What the semantic graph's edges are read off (:func:`~.edges.semantic_edges`): the
    costmap, the doors too narrow for the robot, each room's :class:`EdgeSources`, and the
    seeds of each object; :func:`edge_layer` makes one without the planner's fields, and a
    :class:`NavGraph` is one too."""

    map_ref: weakref.ReferenceType[SemanticMap]
    costmap: Costmap
    robot_radius: float
    closed_by_radius: list[int]
    edge_sources: dict[int, EdgeSources]

    def __getstate__(self) -> dict:
        """Pickles without its map (a worker process hands it back: :func:`build_navgraphs`)."""
        state = self.__dict__.copy()
        state["map_ref"] = None
        return state

    @property
    def smap(self) -> SemanticMap:
        """The map this graph is of."""
        smap = self.map_ref() if self.map_ref is not None else None
        if smap is None:
            raise MapValueError("the map of this navigation graph no longer exists")
        return smap

    def object_seeds(self, obj: ObjectInstance) -> tuple[np.ndarray, np.ndarray] | None:
        """``(nodes, offsets)`` where ``obj`` enters its room's walkable cells (``None``: nowhere)."""
        src = self.edge_sources.get(obj.room) if obj.room is not None else None
        if src is None:
            return None
        seeds = src.space.seeds(self.costmap, self.smap.room_labels, obj.x, obj.y, object_reach(obj.size))
        return seeds if len(seeds[0]) else None


@dataclass(eq=False)
class NavGraph(EdgeLayer):
    """Everything a query needs (see module docstring). Positions are map frame (m); ``hops``
    are portal-to-portal metres inside one room; ``closed_by_radius`` the doors too narrow
    for the robot."""

    portals: list[Portal] = field(default_factory=list)
    fields: dict[int, RoomField] = field(default_factory=dict)
    targets: dict[str, Target] = field(default_factory=dict)
    hops: dict[tuple[int, int, int], tuple[float, int]] = field(default_factory=dict)  # (i, j, room) -> (m, seed of i)
    warnings: list[str] = field(default_factory=list)
    _routing: ByteCache[Routing] = field(default_factory=lambda: ByteCache(ROUTING_BYTES, "routing"))
    _hop_paths: dict[tuple[int, int, int], np.ndarray] = field(default_factory=dict)

    def object_seeds(self, obj: ObjectInstance) -> tuple[np.ndarray, np.ndarray] | None:
        t = self.targets.get(obj.node_id)
        return None if t is None else (t.seeds, t.offsets)

    # --- look-ups -----------------------------------------------------------------------
    def hop_path(self, i: int, j: int, room: int) -> np.ndarray:
        """``(row, col)`` cell coordinates (continuous, simplified) of the path from portal ``i``
        to portal ``j`` inside ``room`` (traced on first use, then kept)."""
        if (i, j, room) not in self.hops:
            return self.hop_path(j, i, room)[::-1]
        path = self._hop_paths.get((i, j, room))
        if path is None:
            rf = self.fields[room]
            row = rf.portal_rows[j]
            nodes = trace_steps(rf.step[row], self.hops[(i, j, room)][1], open_=rf.open)
            cells = rf.space.graph.cells[nodes] + [rf.space.window[0].start, rf.space.window[1].start]
            ends = [grid_point(self.costmap, self.portals[k].point) for k in (i, j)]
            path = self._hop_paths[(i, j, room)] = simplify(self.costmap, np.vstack([[ends[0]], cells, [ends[1]]]))
        return path

    def trace_all(self) -> None:
        """Make every portal-to-portal path now, so no plan pays for them."""
        for i, j, room in self.hops:
            self.hop_path(i, j, room)

    def trace_routes(self, routing: Routing) -> int:
        """Make now the portal-to-portal paths plans under ``routing``'s cost model can use
        (consecutive portals of its shortest paths: ``(pred[s, j], j)`` in the room of that
        hop), so that no plan under it pays for them; others are traced on first use. Returns
        how many there are."""
        pred = routing.pred
        j = np.broadcast_to(np.arange(pred.shape[1]), pred.shape)
        ok = pred >= 0
        pairs = np.unique(np.stack([pred[ok], j[ok]], axis=1), axis=0).tolist()
        # room by room: with a field budget each room's fields are made again at most once
        for a, b in sorted(pairs, key=lambda ab: routing.hop_room[(ab[0], ab[1])]):
            self.hop_path(a, b, routing.hop_room[(a, b)])
        return len(pairs)

    def door_portals(self, door_id: int) -> list[int]:
        return [p.index for p in self.portals if p.door == door_id]

    def routing(self, costs: CostModel) -> Routing:
        """All-pairs shortest portal paths under ``costs`` (cached per cost model, bounded in
        bytes: :data:`ROUTING_BYTES`, and at least the latest three)."""
        key = costs.key()
        hit = self._routing.get(key)
        if hit is None:
            hit = self._solve(costs)
            size = nbytes_of(hit)
            self._routing.max_bytes = max(self._routing.max_bytes, 3 * size)
            self._routing.put(key, hit, size)
        return hit

    def memory(self) -> dict[str, int]:
        """Bytes held, by part: fields (distances, steps, skip classes), the rooms' cell indices,
        targets, portal-to-portal paths, routing matrices and semantic-graph fields (the two
        caches: bounded) and the costmap."""
        spaces = {id(rf.space): rf.space for rf in self.fields.values()}
        spaces.update({id(s.space): s.space for s in self.edge_sources.values()})
        edge_caches = {id(s.cache): s.cache for s in self.edge_sources.values() if s.cache is not None}
        kept = [rf for rf in self.fields.values() if rf._dist is not None and rf._step is not None]
        stores = {id(rf.store): rf.store for rf in self.fields.values() if rf.store is not None}
        return {
            "field distances": sum(int(rf._dist.nbytes) for rf in kept if rf._dist is not None),
            "field steps": sum(int(rf._step.nbytes) for rf in kept if rf._step is not None),
            "field store (bounded)": sum(st.cache.nbytes for st in stores.values()),
            "field skip classes": sum(int(rf.open.nbytes) for rf in self.fields.values()),
            "room cells": sum(s.graph.nbytes for s in spaces.values()),
            "targets": sum(t.nbytes for t in self.targets.values()),
            "portal paths": sum(int(p.nbytes) for p in self._hop_paths.values()),
            "routing cache": self._routing.nbytes,
            "edge field cache": sum(c.nbytes for c in edge_caches.values()),
            "costmap": int(self.costmap.data.nbytes),
        }

    def _solve(self, costs: CostModel) -> Routing:
        n = len(self.portals)
        best: dict[tuple[int, int], tuple[float, int]] = {}
        closed = {p.index for p in self.portals if p.door in costs.closed_doors}
        for (i, j, room), (d, _) in self.hops.items():
            if i in closed or j in closed:
                continue
            w = d * costs.factor(room, self.smap.rooms[room].category)
            if not math.isfinite(w):
                continue
            key = (i, j) if i < j else (j, i)
            if key not in best or w < best[key][0]:
                best[key] = (w, room)
        if n == 0:
            return Routing(np.zeros((0, 0)), np.zeros((0, 0), np.int32), {})
        rows = [k[0] for k in best]
        cols = [k[1] for k in best]
        vals = [max(v[0], 1e-9) for v in best.values()]  # stored zeros would read as no edge
        graph = csr_matrix((vals, (rows, cols)), shape=(n, n))
        dist, pred = shortest_path(graph, method="D", directed=False, return_predecessors=True)
        hop_room = {}
        for (i, j), (_, room) in best.items():
            hop_room[(i, j)] = hop_room[(j, i)] = room
        return Routing(dist, pred.astype(np.int32), hop_room)

    # --- dynamic objects ------------------------------------------------------------------
    def target_for_object(self, obj: ObjectInstance) -> Target | None:
        """A target for ``obj`` read off the existing fields (None if it is in no field)."""
        if obj.room is None or obj.room not in self.fields:
            return None
        return _target(self.fields[obj.room], self.costmap, self.smap.room_labels, obj.node_id, obj.room,
                       (obj.x, obj.y), object_reach(obj.size))


def _target(rf: RoomField, costmap: Costmap, labels: np.ndarray, node: str, room: int,
            point: tuple[float, float], reach: float, rooms: tuple[int, ...] | None = None, *,
            sight: bool = False) -> Target | None:
    """The target at map ``point`` (m) in ``rf``'s room: its seeds within ``reach`` (with
    ``sight``, only those a straight step to the point joins: :func:`_in_sight`)."""
    seeds, offsets = rf.space.seeds(costmap, labels, point[0], point[1], reach, rooms)
    if sight:
        seeds, offsets = _in_sight(costmap, rf.space, point, (seeds, offsets))
    if len(seeds) == 0:
        return None
    d = rf.dist[:, seeds] + offsets[None, :]
    k = np.argmin(d, axis=1)
    via = d[np.arange(len(d)), k].astype(np.float64)
    sample = np.union1d(np.arange(0, len(seeds), max(1, len(seeds) // 64)), [int(np.argmin(offsets))])
    cells = rf.space.graph.cells[seeds[sample]]
    x, y = costmap.cell_to_world(cells[:, 0] + rf.space.window[0].start, cells[:, 1] + rf.space.window[1].start)
    return Target(node, room, point, seeds.astype(np.int32), via, seeds[k].astype(np.int32), sample,
                  np.stack([x, y], axis=1), offsets[sample], int(seeds[int(np.argmin(offsets))]), rf.space, costmap)


def _in_sight(costmap: Costmap, space: RoomSpace, point: tuple[float, float],
              seeds: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The seeds (node indices, distances) whose straight step to map ``point`` touches only
    walkable cells (:func:`~.metric.segments_clear`); all of them when none does."""
    nodes, _ = seeds
    cells = (space.graph.cells[nodes] + [space.window[0].start, space.window[1].start]).astype(float)
    ok = segments_clear(costmap.data, np.broadcast_to(grid_point(costmap, point), cells.shape), cells)
    return (seeds[0][ok], seeds[1][ok]) if ok.any() else seeds


#: ``provenance`` key of a map whose doorways are leaves drawn in its source, each crossed at its
#: centre whatever its width (the RMF importer sets it: a building's halls meet ~90 drawn doors).
DOOR_CROSSING = "door_crossing"


def _portal_points(door, costmap: Costmap, labels: np.ndarray, spacing: float,
                   drawn: bool = False) -> list[tuple[tuple[float, float], float]]:
    """Crossing points of a door (doorway or opening) as ``(point, reach)``: the walkable
    cells where one room meets the other — both ends of each stretch of them (where paths
    round a door jamb or wall end) and points every ``spacing`` metres between; for a door
    narrower than 1.5 ``spacing``, or a doorway of a map whose doors are ``drawn`` leaves (kind
    ``door``; provenance ``door_crossing: centre``), its centre, or the meeting cell nearest it
    when the centre is not walkable (or the centre where no such cells are found)."""
    res = costmap.resolution
    centre = [(door.center, door_reach(door.width, res))]
    row, col = (int(v) for v in costmap.world_to_cell(*door.center))
    narrow = door.width <= 1.5 * spacing or (drawn and door.kind == DoorKind.DOOR)
    if narrow and costmap.in_bounds(row, col) and costmap.data[row, col] < COST_INSCRIBED:
        return centre
    k = math.ceil((door.width / 2.0 + 0.6) / res)
    r0, c0 = max(0, row - k), max(0, col - k)
    r1, c1 = min(costmap.height, row + k + 1), min(costmap.width, col + k + 1)
    lab = labels[r0:r1, c0:c1]
    walk = costmap.data[r0:r1, c0:c1] < COST_INSCRIBED
    a, b = door.rooms
    cross4 = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)
    meets = walk & (lab == a) & (cv2.dilate((walk & (lab == b)).astype(np.uint8), cross4) > 0)
    if narrow:
        rr, cc = np.nonzero(meets)
        if len(rr) == 0:
            return centre
        x, y = costmap.cell_to_world(rr + r0, cc + c0)
        i = int(np.argmin(np.hypot(x - door.center[0], y - door.center[1])))
        return [((float(x[i]), float(y[i])), centre[0][1])]
    n, comp = cv2.connectedComponents(meets.astype(np.uint8), connectivity=8)
    reach = spacing / 2.0 + 2 * res
    out: list[tuple[tuple[float, float], float]] = []
    for piece in range(1, n):
        rr, cc = np.nonzero(comp == piece)
        x, y = costmap.cell_to_world(rr + r0, cc + c0)
        pts = np.stack([x, y], axis=1)
        centred = pts - pts.mean(axis=0)
        axis = np.linalg.eigh(np.cov(centred.T))[1][:, -1] if len(pts) > 2 else np.array([1.0, 0.0])
        t = centred @ axis
        order = np.argsort(t)
        n_pts = max(1, math.ceil((t[order[-1]] - t[order[0]]) / spacing))
        wanted = np.linspace(t[order[0]], t[order[-1]], n_pts + 1)
        picks = sorted({int(order[np.searchsorted(t[order], w).clip(0, len(t) - 1)]) for w in wanted})
        out += [((float(pts[i, 0]), float(pts[i, 1])), reach) for i in picks]
    return out or centre


def reflex_corners(mask: np.ndarray, resolution: float, *, window: float = 0.35,
                   threshold: float = 0.64, merge: float = 0.5) -> np.ndarray:
    """Inner corners of a walkable area: ``(row, col)`` cells (of ``mask``'s crop) where the
    boundary turns into the free space — where shortest paths bend.

    A boundary cell is a corner when more than ``threshold`` of the cells in a
    ``window``-metre square around it are walkable (a straight wall gives about 0.57, an
    inner corner about 0.75); corners closer than ``merge`` metres are merged and each is
    moved to the most open cell next to it.
    """
    if not mask.any():
        return np.zeros((0, 2), np.int64)
    m = mask.astype(np.uint8)
    k = max(3, int(round(window / resolution)) | 1)
    frac = cv2.boxFilter(m.astype(np.float32), -1, (k, k), normalize=True, borderType=cv2.BORDER_CONSTANT)
    boundary = (m > 0) & (cv2.erode(m, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT) == 0)
    cand = boundary & (frac > threshold)
    if not cand.any():
        return np.zeros((0, 2), np.int64)
    clearance = distance_to_zero(m, border_is_zero=True)
    rad = max(1, int(round(merge / resolution / 2)))
    grown = cv2.dilate(cand.astype(np.uint8), cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * rad + 1,) * 2))
    n, comp = cv2.connectedComponents(grown, connectivity=8)
    out = []
    h, w = m.shape
    for c in range(1, n):
        rr, cc = np.nonzero((comp == c) & cand)
        r0, c0 = int(round(rr.mean())), int(round(cc.mean()))
        i = int(np.argmin((rr - r0) ** 2 + (cc - c0) ** 2))
        r0, c0 = int(rr[i]), int(cc[i])
        win = clearance[max(0, r0 - 2):min(h, r0 + 3), max(0, c0 - 2):min(w, c0 + 3)]
        dr, dc = np.unravel_index(int(np.argmax(win)), win.shape)
        out.append((max(0, r0 - 2) + dr, max(0, c0 - 2) + dc))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


def _passable(smap: SemanticMap, costmap: Costmap) -> tuple[list, list[int]]:
    """The doors the robot fits through, and the ids of those it does not."""
    open_doors, closed = [], []
    for door in smap.doors.values():
        if door_passable(costmap, smap.room_labels, door.center, door.width, door.rooms):
            open_doors.append(door)
        else:
            closed.append(door.id)
    return open_doors, closed


def _edge_sources(smap: SemanticMap, costmap: Costmap, space: RoomSpace, closed: list[int],
                  anchor: tuple[np.ndarray, np.ndarray], cache: ByteCache[np.ndarray] | None) -> EdgeSources:
    """The semantic graph's sources of ``space``'s room: its anchor (seeds ``anchor``: two
    cells' reach, no fall-back) and the centres of its doors the robot fits through."""
    res = costmap.resolution
    doors = [d for d in smap.doors_of(space.room) if d.id not in closed]
    return EdgeSources(space.room, space, [smap.rooms[space.room].node_id] + [d.node_id for d in doors],
                       [anchor] + [space.seeds(costmap, smap.room_labels, *d.center, door_reach(d.width, res), d.rooms)
                                   for d in doors], cache)


def edge_layer(smap: SemanticMap, *, robot_radius: float | None = None) -> EdgeLayer:
    """What the semantic graph's edges of ``smap`` are read off for a robot of ``robot_radius``
    metres (default: the map's), without the planner's fields (:class:`EdgeLayer`): the
    import's graph step."""
    radius = smap.robot_radius if robot_radius is None else float(robot_radius)
    costmap = inflate(smap.grid, radius)
    res = costmap.resolution
    spaces = room_spaces(smap, costmap)
    _, closed = _passable(smap, costmap)
    sources = {}
    for rid, room in smap.rooms.items():
        space = spaces.get(rid)
        if space is None or space.graph.n == 0:
            continue
        anchor = space.seeds(costmap, smap.room_labels, room.anchor[0], room.anchor[1], 2 * res, None)
        sources[rid] = _edge_sources(smap, costmap, space, closed, anchor, None)
    return EdgeLayer(weakref.ref(smap), costmap, radius, closed, sources)


def _skip_classes(space: RoomSpace) -> np.ndarray:
    """Per node of ``space``: 2 where every cell within ``16 sqrt(2) + 1`` cells is walkable
    room, 1 where that holds within ``4 sqrt(2) + 1``, else 0: how far a trace may skip there."""
    graph = space.graph
    clearance = distance_to_zero(graph.mask.astype(np.uint8), border_is_zero=True)[graph.cells[:, 0], graph.cells[:, 1]]
    out = np.zeros(graph.n, np.uint8)
    for k, stride in enumerate(TRACE_STRIDES, start=1):
        out[clearance > stride * _SQRT2 + 1.0] = k
    return out


def _room_fields(graph: RegionGraph, seeds: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """``(dist, step)`` of ``seeds`` over ``graph``: float32 metres and the moves back
    (:func:`~intellimove.core.geodesic.steps_of`), a few sources at a time."""
    n = graph.n
    dist = np.empty((len(seeds), n), np.float32)
    # a move's step in node numbers is at most a window row (plus one) long
    step = np.empty((len(seeds), n), np.int16 if graph.index.shape[1] + 1 < 2**15 else np.int32)
    for first, block, pred in field_blocks(graph, seeds, return_predecessors=True):
        assert pred is not None
        dist[first:first + len(block)] = block
        step[first:first + len(block)] = steps_of(pred)
    return dist, step


def _all_room_fields(rooms: list[tuple[RegionGraph, list]],
                     workers: int | None) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """:func:`_room_fields` of every room, in order, over worker processes (:mod:`.parallel`)
    when the work is large enough and ``workers`` (default: the cores) allows: large rooms are
    split into groups of sources so that the workers share them evenly."""
    total = sum(g.n * len(s) for g, s in rooms)
    w = parallel.default_workers() if workers is None else max(1, workers)
    if w <= 1 or total < parallel.MIN_PARALLEL_WORK:
        yield from (_room_fields(g, s) for g, s in rooms)
        return
    share = max(1, total // (4 * w))  # entries per task: about four tasks per worker
    tasks, owner = [], []
    for k, (g, s) in enumerate(rooms):
        per = max(1, share // max(1, g.n))
        for a in range(0, max(1, len(s)), per):
            tasks.append((g, s[a:a + per]))
            owner.append(k)
    parts = [0] * len(rooms)
    for k in owner:
        parts[k] += 1
    done: list[tuple[np.ndarray, np.ndarray]] = []
    for k, part in zip(owner, parallel.pmap(_room_fields_task, tasks, workers=w), strict=True):
        done.append(part)  # a room's tasks are consecutive: its parts arrive together, in order
        if len(done) == parts[k]:
            yield done[0] if len(done) == 1 else (np.concatenate([d for d, _ in done]),
                                                  np.concatenate([st for _, st in done]))
            done = []


def _room_fields_task(task: tuple[RegionGraph, list]) -> tuple[np.ndarray, np.ndarray]:
    return _room_fields(*task)


def build_navgraph(smap: SemanticMap, *, robot_radius: float | None = None, opening_spacing: float = 0.5,
                   corners: bool = True, workers: int | None = None, field_bytes: int | None = None) -> NavGraph:
    """Portals, fields, targets and the portal graph for ``smap`` (see module docstring);
    :func:`navgraph` is the same, kept while the map does not change.

    ``robot_radius`` (m) defaults to the map's; ``opening_spacing`` (m) is the distance between
    crossing points along doorways and openings; ``corners`` adds reflex corners as field sources.
    ``workers``: processes the rooms' fields may be computed in (default: one per core, when
    the floor is large enough: :mod:`.parallel`); the graph is the same either way.
    ``field_bytes``: keep the rooms' fields within this many bytes (:class:`FieldStore`: those
    that go are made again when a plan needs them); default: keep them all.
    """
    radius = smap.robot_radius if robot_radius is None else float(robot_radius)
    costmap = inflate(smap.grid, radius)
    res = costmap.resolution
    spaces = room_spaces(smap, costmap)
    warnings: list[str] = []
    portals: list[Portal] = []
    drawn = smap.provenance.get(DOOR_CROSSING) == "centre"
    open_doors, closed = _passable(smap, costmap)
    for door in open_doors:
        for point, reach in _portal_points(door, costmap, smap.room_labels, opening_spacing, drawn):
            portals.append(Portal(len(portals), door.id, point, door.rooms, reach))

    edge_cache: ByteCache[np.ndarray] = ByteCache(EDGE_FIELD_BYTES, "edge fields")
    fields: dict[int, RoomField] = {}
    sources: dict[int, EdgeSources] = {}
    pending: list[tuple] = []  # per room: what its fields are made of
    for rid, room in smap.rooms.items():
        space = spaces.get(rid)
        if space is None or space.graph.n == 0:
            warnings.append(f"{room.name} (room:{rid}) has no cell a robot of radius {radius} m can stand on")
            continue
        # sources: (kind, point, reach, rooms the point joins, portal index)
        wanted: list[tuple[str, tuple[float, float], float, tuple[int, ...] | None, int]] = [
            ("anchor", room.anchor, 2 * res, None, -1), ("anchor", room.anchor, 1.5, None, -1)]
        wanted += [("portal", p.point, p.reach, p.rooms, p.index) for p in portals if rid in p.rooms]
        if corners:
            r0, c0 = space.window[0].start, space.window[1].start
            for r, c in reflex_corners(space.graph.mask, res):
                x, y = costmap.cell_to_world(r + r0, c + c0)
                if all(math.dist((x, y), p.point) > 1.0 for p in portals if rid in p.rooms):
                    wanted.append(("corner", (float(x), float(y)), 0.5 * res, None, -1))
        kinds: list[str] = []
        points: list[tuple[float, float]] = []
        seeds = []
        portal_rows: dict[int, int] = {}
        narrow_anchor: tuple[np.ndarray, np.ndarray] | None = None
        for kind, point, reach, joins, index in wanted:
            if kind == "anchor" and "anchor" in kinds:
                continue  # the wider anchor reach is only a fall-back
            s = space.seeds(costmap, smap.room_labels, point[0], point[1], reach, joins)
            if narrow_anchor is None and kind == "anchor":
                narrow_anchor = s  # the semantic graph's anchor: two cells' reach, no fall-back
            if kind == "portal":  # a path steps straight from a seed to the crossing point
                s = _in_sight(costmap, space, point, s)
            if len(s[0]) == 0:
                continue
            if kind == "portal":
                portal_rows[index] = len(kinds)
            kinds.append(kind)
            points.append(point)
            seeds.append(s)
        anchor_row = 0 if kinds and kinds[0] == "anchor" else None
        assert narrow_anchor is not None  # the first source wanted is the anchor
        pending.append((rid, space, kinds, points, seeds, portal_rows, anchor_row, narrow_anchor))
    # per room: its fields, then what is read off them (its targets, its portal-to-portal hops),
    # so that a field budget (``field_bytes``) holds at most the fields kept and one room's
    store = FieldStore(field_bytes) if field_bytes is not None else None
    in_room: dict[int | None, list[ObjectInstance]] = {}
    for obj in smap.objects.values():
        in_room.setdefault(obj.room, []).append(obj)
    room_targets: dict[int, Target | None] = {}
    object_targets: dict[str, Target | None] = {}
    hops: dict[tuple[int, int, int], tuple[float, int]] = {}
    labels = smap.room_labels
    for (rid, space, kinds, points, seeds, portal_rows, anchor_row, narrow_anchor), (dist, step) in zip(
            pending, _all_room_fields([(p[1].graph, p[4]) for p in pending], workers), strict=True):
        sources[rid] = _edge_sources(smap, costmap, space, closed, narrow_anchor, edge_cache)
        rf = fields[rid] = RoomField(rid, space, kinds, np.array(points).reshape(-1, 2), dist, step,
                                     _skip_classes(space), portal_rows, anchor_row, sources[rid],
                                     seeds if store is not None else [])
        room = smap.rooms[rid]
        room_targets[rid] = _target(rf, costmap, labels, room_node(rid), rid, room.anchor, 2 * res) or \
            _target(rf, costmap, labels, room_node(rid), rid, room.anchor, 1.5)
        for obj in in_room.get(rid, []):
            object_targets[obj.id] = _target(rf, costmap, labels, object_node(obj.id), rid, (obj.x, obj.y),
                                             object_reach(obj.size))
        idx = list(rf.portal_rows.items())
        for a, (i, _) in enumerate(idx):
            t = _target(rf, costmap, labels, "", rid, portals[i].point, portals[i].reach, portals[i].rooms, sight=True)
            if t is None:
                continue
            for j, row_j in idx[a + 1:]:
                d = float(t.via[row_j])
                if math.isfinite(d):
                    hops[(i, j, rid)] = (d, int(t.seed_of[row_j]))
        if store is not None:
            store.cache.put(rf, (dist, step))
            rf._dist, rf._step, rf.store = None, None, store
        del dist, step

    targets: dict[str, Target] = {}
    for rid in fields:
        t = room_targets[rid]
        if t is not None:
            targets[t.node] = t
    for obj in smap.objects.values():
        t = object_targets.get(obj.id) if obj.room in fields else None
        if t:
            targets[t.node] = t
        else:
            warnings.append(f"object:{obj.id} cannot be reached by a robot of radius {radius} m")
    return NavGraph(weakref.ref(smap), costmap, radius, closed, sources, portals, fields, targets, hops, warnings)


#: Where a map keeps its navigation graphs: an attribute of the map object itself (like its
#: rustworkx graph), so they live exactly as long as the map; ``(radius, spacing) -> (signature, graph)``.
_CACHE_ATTRIBUTE = "_navgraphs"


def _cache(smap: SemanticMap) -> dict[tuple[float, float], tuple[Hashable, NavGraph]]:
    cache: dict[tuple[float, float], tuple[Hashable, NavGraph]] = smap.__dict__.setdefault(_CACHE_ATTRIBUTE, {})
    return cache


class _Same:
    """An object compared by identity: holds it (an id() could be a later object's)."""

    __slots__ = ("obj",)

    def __init__(self, obj: object) -> None:
        self.obj = obj

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Same) and other.obj is self.obj

    def __hash__(self) -> int:
        return id(self.obj)


def layers_signature(smap: SemanticMap) -> Hashable:
    """What a :class:`NavGraph` depends on: the grid and room layer (by identity), the doors'
    geometry and the objects' places (not the graph's edges, nor whether doors are open)."""
    return (_Same(smap.grid), _Same(smap.room_labels), tuple(sorted(smap.rooms)),
            tuple((d.id, d.center, d.width, d.rooms) for d in smap.doors.values()),
            tuple((o.id, o.x, o.y, o.size, o.room) for o in smap.objects.values()))


def navgraph(smap: SemanticMap, *, robot_radius: float | None = None, opening_spacing: float = 0.5,
             field_bytes: int | None = None) -> NavGraph:
    """The :class:`NavGraph` of ``smap`` for ``robot_radius`` metres (default: the map's),
    built on first use (its fields within ``field_bytes``, if given: :func:`build_navgraph`)
    and kept, per map object, while :func:`layers_signature` stays the same."""
    radius = smap.robot_radius if robot_radius is None else float(robot_radius)
    per_map = _cache(smap)
    signature = layers_signature(smap)
    hit = per_map.get((radius, opening_spacing))
    if hit is None or hit[0] != signature:
        hit = (signature, build_navgraph(smap, robot_radius=radius, opening_spacing=opening_spacing,
                                         field_bytes=field_bytes))
        per_map[(radius, opening_spacing)] = hit
    elif hit[1].map_ref() is None:  # kept for a copy with the same layers that is gone
        hit[1].map_ref = weakref.ref(smap)
    return hit[1]


def _planner_ready(smap: SemanticMap, radius: float | None, spacing: float, field_bytes: int | None) -> NavGraph:
    """A worker's part of :func:`build_navgraphs`: the navigation graph of ``smap`` with the
    routing and the portal-to-portal paths of its default cost model (its closed doors closed)."""
    nav = build_navgraph(smap, robot_radius=radius, opening_spacing=spacing, workers=1, field_bytes=field_bytes)
    nav.trace_routes(nav.routing(CostModel(closed_doors=frozenset(d.id for d in smap.doors.values()
                                                                  if not d.is_open))))
    return nav


def build_navgraphs(maps: list[SemanticMap], *, robot_radius: float | None = None, opening_spacing: float = 0.5,
                    workers: int | None = None, field_bytes: int | None = None) -> list[NavGraph]:
    """The navigation graphs of several maps (a building's floors), one worker process per
    map (up to ``workers``, default the cores: :mod:`.parallel`), each with its default cost
    model's routing and portal paths made; each map keeps its own (:func:`navgraph` finds it).
    The graphs are those :func:`navgraph` builds one by one. ``field_bytes``: the budget of
    all their fields together, shared in proportion to the maps' cells (:func:`build_navgraph`)."""
    w = parallel.default_workers() if workers is None else max(1, workers)
    todo = [m for m in maps if kept_navgraph(m, robot_radius=robot_radius, opening_spacing=opening_spacing) is None]
    cells = sum(m.grid.data.size for m in maps)
    budget = {id(m): None if field_bytes is None else int(field_bytes * m.grid.data.size / cells) for m in maps}
    if w > 1 and len(todo) > 1:
        # plain copies go to the workers: a map's own caches (graphs, rustworkx) stay here
        built = parallel.run_many([(_planner_ready, (replace(m), robot_radius, opening_spacing, budget[id(m)]))
                                   for m in todo], workers=min(w, len(todo)))
        for m, nav in zip(todo, built, strict=True):
            remember(nav, m, opening_spacing)
    return [navgraph(m, robot_radius=robot_radius, opening_spacing=opening_spacing, field_bytes=budget[id(m)])
            for m in maps]


def kept_navgraph(smap: SemanticMap, *, robot_radius: float | None = None,
                  opening_spacing: float = 0.5) -> NavGraph | None:
    """The :class:`NavGraph` ``smap`` keeps for ``robot_radius`` (default: the map's), if it
    has one for its layers as they are now; none is built."""
    radius = smap.robot_radius if robot_radius is None else float(robot_radius)
    hit = _cache(smap).get((radius, opening_spacing))
    if hit is None or hit[0] != layers_signature(smap):
        return None
    if hit[1].map_ref() is None:
        hit[1].map_ref = weakref.ref(smap)
    return hit[1]


def remember(nav: NavGraph, smap: SemanticMap, opening_spacing: float = 0.5) -> None:
    """Keep ``nav`` as the :class:`NavGraph` of ``smap`` (a map with the same layers as the one
    it was built for, e.g. a copy with new edges, or the same map after an edit that ``nav``
    already reflects)."""
    nav.map_ref = weakref.ref(smap)
    _cache(smap)[(nav.robot_radius, opening_spacing)] = (layers_signature(smap), nav)
