"""The semantic planner: targeted, multi-target and discovery plans with metric paths.

:class:`SemanticPlanner` plans on the map's navigation graph
(:func:`intellimove.graph.navgraph`, built once per map and robot radius); a plan is then:
resolve the goal (:mod:`.goals`), read the start's distance to every source of its room off
the fields, combine with the cached all-pairs portal distances to pick the cheapest target and
door sequence, and read the metric path off the same fields. Edits of the map go through its
:class:`~intellimove.graph.editor.MapEditor`, which the planner follows.

Modes, chosen from the resolution as the reference system does:

* *targeted* — the goal names one node: the best path to it;
* *multi-target* — several nodes (a label, a category, ``X in Y``): the one with the lowest
  path cost, all candidates scored in one pass from the start;
* *discovery* — an object label the map does not hold: rooms ranked by a
  :class:`~.discovery.RoomRanker`, the plan goes to the best room and lists the ranking and a
  visiting order.

Costs (:class:`~.costs.CostModel`) are 8-connected walking metres (or seconds) on the
costmap inflated by the robot radius; ``Plan.cost`` is the length of the returned polyline.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal, TypeVar

import numpy as np

from ..core.errors import GoalNotFound, MapValueError, NoPathError
from ..core.semantic_map import NodeKind, ObjectInstance, Room, SemanticMap, door_node, parse_node, room_node
from ..graph.costs import CostModel
from ..graph.editor import ChangeKind, MapChange, MapEditor
from ..graph.metric import first_in_sight, grid_point, line_of_sight, polyline_length, simplify, traced_cells
from ..graph.navgraph import NavGraph, Routing, Target
from ..places.rankers import PriorsRanker, RoomRanker
from .discovery import visiting_order
from .goals import Goal, GoalResolver, ResolvedGoal

Point = tuple[float, float]
SNAP_RADIUS = 0.5  # metres a start may lie off walkable cells


@dataclass(frozen=True)
class RankedRoom:
    room: int
    name: str
    category: str
    score: float


@dataclass
class Plan:
    """A plan: see the module docstring. Positions are map frame (m)."""

    mode: str
    goal: ResolvedGoal
    target: str
    start: Point
    start_node: str | None
    semantic_path: list[str]
    rooms: list[int]
    room_names: list[str]
    waypoints: np.ndarray
    cost: float
    objective: dict[str, Any]
    ranked_rooms: list[RankedRoom] = field(default_factory=list)
    visiting_order: list[int] = field(default_factory=list)
    timing_ms: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """A JSON-serialisable dict of the plan."""
        return {
            "mode": self.mode,
            "goal": {"text": self.goal.text, "kind": self.goal.kind, "label": self.goal.label,
                     "candidates": list(self.goal.nodes)},
            "target": self.target,
            "start": {"x": self.start[0], "y": self.start[1], "node": self.start_node},
            "semantic_path": self.semantic_path,
            "rooms": [{"id": r, "name": n} for r, n in zip(self.rooms, self.room_names, strict=True)],
            "waypoints": [[round(float(x), 4), round(float(y), 4)] for x, y in self.waypoints],
            "cost_m": round(self.cost, 4),
            "objective": self.objective,
            "ranked_rooms": [{"room": r.room, "name": r.name, "category": r.category, "score": round(r.score, 6)}
                             for r in self.ranked_rooms],
            "visiting_order": self.visiting_order,
            "timing_ms": {k: round(v, 4) for k, v in self.timing_ms.items()},
            "notes": self.notes,
        }


@dataclass
class _Start:
    point: Point
    room: int
    node: int
    offset: float
    dist: np.ndarray  # metres from each source row of the start room


@dataclass
class _RoomTable:
    """The targets of one room: distances from the room's sources and a sample of their
    reach cells for straight approaches."""

    cols: np.ndarray  # their columns in the global target list
    via: np.ndarray  # (sources, targets)
    points: np.ndarray  # sampled reach cells, map frame
    offsets: np.ndarray
    owner: np.ndarray  # which of this room's targets each sampled cell belongs to
    which: np.ndarray  # the cell's index in its target's seeds


@dataclass
class _Tables:
    """Every target as sparse portal entries (``portal``, ``val``, ``col``: the distance from
    a portal of the target's room to target ``col``) plus per-room tables."""

    targets: list[Target]
    column: dict[str, int]
    rooms: np.ndarray
    portal: np.ndarray
    val: np.ndarray
    col: np.ndarray
    by_room: dict[int, _RoomTable]

    def add(self, target: Target, data: NavGraph) -> None:
        """Append a target: one new column, its portal entries, its room's table."""
        c = len(self.targets)
        self.targets.append(target)
        self.column[target.node] = c
        self.rooms = np.append(self.rooms, target.room)
        rows = data.fields[target.room].portal_rows
        self.portal = np.concatenate([self.portal, np.fromiter(rows, dtype=np.int64, count=len(rows))])
        self.val = np.concatenate([self.val, target.via[list(rows.values())] if rows else np.zeros(0)])
        self.col = np.concatenate([self.col, np.full(len(rows), c, np.int64)])
        self.by_room[target.room] = _room_table(self.targets, np.flatnonzero(self.rooms == target.room))


def _room_table(targets: list[Target], cols: np.ndarray) -> _RoomTable:
    ts = [targets[i] for i in cols]
    return _RoomTable(
        cols, np.stack([t.via for t in ts], axis=1),
        np.concatenate([t.sample_points for t in ts]), np.concatenate([t.sample_offsets for t in ts]),
        np.repeat(np.arange(len(ts)), [len(t.sample) for t in ts]), np.concatenate([t.sample for t in ts]))


def _tables(data: NavGraph) -> _Tables:
    targets = list(data.targets.values())
    portal, val, col = [], [], []
    for c, t in enumerate(targets):
        rows = data.fields[t.room].portal_rows
        portal.append(np.fromiter(rows, dtype=np.int64, count=len(rows)))
        val.append(t.via[list(rows.values())] if rows else np.zeros(0))
        col.append(np.full(len(rows), c, np.int64))
    rooms = np.array([t.room for t in targets], dtype=np.int64)
    by_room = {int(room): _room_table(targets, np.flatnonzero(rooms == room)) for room in np.unique(rooms)}
    def cat(parts: list[np.ndarray], dtype: type) -> np.ndarray:
        return np.concatenate(parts) if parts else np.zeros(0, dtype)

    return _Tables(targets, {t.node: c for c, t in enumerate(targets)}, rooms, cat(portal, np.int64),
                   cat(val, np.float64), cat(col, np.int64), by_room)


_PLAIN = CostModel().key()


def _octile_many(p: Point, q: np.ndarray) -> np.ndarray:
    dx, dy = np.abs(q[:, 0] - p[0]), np.abs(q[:, 1] - p[1])
    return np.maximum(dx, dy) + (math.sqrt(2.0) - 1.0) * np.minimum(dx, dy)


K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class _Bounded(dict[K, V]):
    """A cache that empties itself when full, before it takes a new key."""

    def __init__(self, size: int) -> None:
        super().__init__()
        self.size = size

    def put(self, key: K, value: V) -> V:
        if key not in self and len(self) >= self.size:
            self.clear()
        self[key] = value
        return value


#: A goal a plan may end at: a target (object or room anchor) or a door id.
Spec = Target | int


@dataclass
class _Route:
    """The cheapest way found to a spec: ``via`` portals (leaving the start room by portal
    ``ps``, entering the goal's by ``pg``), ``direct`` along the start room's field row
    ``row``, a straight ``los`` step to reach cell ``row`` of the target, or to a ``door``."""

    cost: float
    spec: Spec
    kind: Literal["via", "direct", "los", "door"]
    ps: int = -1
    pg: int = -1
    row: int = -1


class SemanticPlanner:
    """Plans on one semantic map for one robot radius (metres, default the map's).

    ``smap`` is the map, or the :class:`~intellimove.graph.editor.MapEditor` that owns its
    changes (the planner then plans on the editor's navigation graph and follows its edits);
    for a map, the planner makes its own editor (:attr:`editor`). ``field_bytes`` keeps the
    rooms' fields within that many bytes when the planner builds the navigation graph (those
    that go are made again when a plan starts or ends in their room); default: keep them all.
    """

    def __init__(self, smap: SemanticMap | MapEditor, *, robot_radius: float | None = None,
                 ranker: RoomRanker | None = None, opening_spacing: float = 0.5,
                 field_bytes: int | None = None) -> None:
        t0 = time.perf_counter()
        if isinstance(smap, MapEditor):
            if robot_radius is not None and float(robot_radius) != smap.robot_radius:
                raise MapValueError(f"robot radius {robot_radius} m differs from the editor's {smap.robot_radius} m")
            self.editor = smap
        else:
            self.editor = MapEditor(smap, robot_radius=robot_radius, opening_spacing=opening_spacing,
                                    field_bytes=field_bytes)
        self.smap = self.editor.smap
        self.nav: NavGraph = self.editor.navgraph
        self.ranker: RoomRanker = ranker or PriorsRanker()
        self.resolver = GoalResolver(self.smap, self.ranker.knows)
        self.closed = {d.id for d in self.smap.doors.values() if not d.is_open}
        self._default_costs: CostModel | None = None
        self._all: _Tables | None = None
        self._anchor_cache: _Bounded[tuple, np.ndarray] = _Bounded(9)
        self._cand_cache: _Bounded[tuple, tuple[np.ndarray, list[int]]] = _Bounded(512)
        self._resolve_cache: _Bounded[str, ResolvedGoal] = _Bounded(1024)
        # a start's snapped cell and field pass, and its costs to every portal: a building plan
        # asks for both up to three times from one point (connector costs, goal cost, the leg)
        self._start_cache: _Bounded[Point, _Start] = _Bounded(8)
        self._portal_cache: _Bounded[tuple, tuple[np.ndarray, np.ndarray]] = _Bounded(8)
        self.editor.subscribe(self._follow)
        # the default cost model's tables, ready before the first plan
        default = CostModel(closed_doors=frozenset(self.closed))
        self._candidates([])
        self._anchor_costs(default, self.nav.routing(default))
        # the portal-to-portal paths plans under it can use (others: traced on first use)
        self.nav.trace_routes(self.nav.routing(default))
        self.build_seconds = time.perf_counter() - t0

    @property
    def navgraph(self) -> NavGraph:
        """The navigation graph plans are read off (shared with :attr:`editor`)."""
        return self.nav

    @property
    def robot_radius(self) -> float:
        return self.nav.robot_radius

    @property
    def closed_by_radius(self) -> list[int]:
        """Doors too narrow for this robot (a property of the map, not a planner failure)."""
        return list(self.nav.closed_by_radius)

    # --- requests ---------------------------------------------------------------------------
    def rooms_matching(self, phrase: str) -> list[int]:
        """Room ids a room name or category names (for avoid/forbid preferences)."""
        from .goals import normalise

        named = self.resolver.rooms_named(normalise(phrase))
        if named is None:
            raise GoalNotFound(f"{phrase!r} is neither a room name nor a room category of this map")
        return named[1]

    def cost_model(self, kind: str = "distance", *, avoid: Iterable[str | int] = (),
                   forbid: Iterable[str | int] = (), closed_doors: Iterable[int] = (),
                   speeds: dict[str, float] | None = None) -> CostModel:
        """A :class:`CostModel` from names: rooms/categories (or ids) to avoid or forbid."""
        def ids(items: Iterable[str | int]) -> frozenset[int]:
            out: set[int] = set()
            for it in items:
                out.update([it] if isinstance(it, int) else self.rooms_matching(it))
            return frozenset(out)

        kwargs: dict[str, Any] = {}
        if speeds:
            kwargs["speeds"] = speeds
        for d in closed_doors:
            if d not in self.smap.doors:
                raise MapValueError(f"no door {d} to close")
        return CostModel(kind=kind, avoid=ids(avoid), forbid=ids(forbid), closed_doors=frozenset(closed_doors),
                         **kwargs)

    def resolve(self, goal: str | Goal) -> ResolvedGoal:
        """What ``goal`` names in this map (cached per text until objects change)."""
        if not isinstance(goal, str):
            return self.resolver.resolve(goal)
        resolved = self._resolve_cache.get(goal)
        if resolved is None:
            resolved = self._resolve_cache.put(goal, self.resolver.resolve(goal))
        return resolved

    def plan(self, start: Point | str | Goal, goal: str | Goal, *, costs: CostModel | None = None) -> Plan:
        """Plan from ``start`` (a map-frame ``(x, y)`` in metres, or anything a goal can
        name) to ``goal``. Raises :class:`GoalNotFound` or :class:`NoPathError`."""
        t0, c0 = time.perf_counter(), time.thread_time()
        costs = self._with_closed(costs)
        resolved = self.resolve(goal)
        starts = self._starts(start)
        ranked: list[RankedRoom] = []
        notes: list[str] = []
        routing = self.nav.routing(costs)
        specs: list[Spec]
        if resolved.is_discovery:
            mode, ranked = "discovery", self._rank(resolved)
            anchors = self._discovery_specs(resolved)
            score = {room_node(r.room): r.score for r in ranked}
            levels = sorted({r.score for r in ranked if r.score > 0}, reverse=True)
            if not levels:
                raise NoPathError(f"goal {resolved.text!r}: no room may hold a {resolved.label}")
            # the best-scoring rooms (the nearest of them); lower scores only if those are unreachable
            for rank, level in enumerate(levels):
                specs = [t for t in anchors if score.get(t.node, 0.0) == level]
                best = self._best_start(starts, specs, costs, routing)
                if best is not None:
                    if rank:
                        notes.append("the best-ranked room(s) cannot be reached; planned to the next best")
                    break
        else:
            specs = self._specs(resolved)
            mode = "targeted" if len(resolved.nodes) == 1 else "multi-target"
            best = self._best_start(starts, specs, costs, routing)
        if best is None:
            raise NoPathError(self._why_unreachable(resolved, starts[0][0], costs))
        route, st, st_node = best
        if len(starts) > 1:
            notes.append(f"start named {len(starts)} places; planned from the one with the cheapest plan")
        t1, c1 = time.perf_counter(), time.thread_time()
        target = route.spec.node if isinstance(route.spec, Target) else door_node(route.spec)
        chain = self._chain(route, routing)
        rooms = self._room_sequence(st.room, chain, route, routing)
        semantic = self._semantic_path(st_node, rooms, chain, route, target)
        waypoints = self._metric_path(st, route, chain, routing)
        order: list[int] = []
        if mode == "discovery":
            order = self._visiting_order(st, ranked, costs, routing)
        t2, c2 = time.perf_counter(), time.thread_time()
        return Plan(
            mode=mode, goal=resolved, target=target, start=st.point, start_node=st_node,
            semantic_path=semantic, rooms=rooms, room_names=[self.smap.rooms[r].name for r in rooms],
            waypoints=waypoints, cost=polyline_length(waypoints),
            objective={**costs.describe(), "value": round(route.cost, 4)},
            ranked_rooms=ranked, visiting_order=order,
            timing_ms={"semantic": (t1 - t0) * 1e3, "total": (t2 - t0) * 1e3,
                       "semantic_cpu": (c1 - c0) * 1e3, "total_cpu": (c2 - c0) * 1e3}, notes=notes,
        )

    def _with_closed(self, costs: CostModel | None) -> CostModel:
        """``costs`` (default: distance) with the map's closed doors closed too; the default
        one is made once per set of closed doors."""
        if costs is None:
            closed = frozenset(self.closed)
            if self._default_costs is None or self._default_costs.closed_doors != closed:
                self._default_costs = CostModel(closed_doors=closed)
            return self._default_costs
        if self.closed <= costs.closed_doors:
            return costs
        return replace(costs, closed_doors=frozenset(costs.closed_doors | self.closed))

    # --- costs without a metric path (the building planner combines floors with these) ------
    def start_point(self, start: Point | str | Goal) -> Point:
        """The map-frame point (m) a plan from ``start`` leaves from: the point itself, or the
        standing cell of the first place a start text names (the cheapest is not chosen)."""
        return self._starts(start)[0][0].point

    def route_costs(self, start: Point, nodes: Sequence[str], *, costs: CostModel | None = None) -> np.ndarray:
        """What a plan from map point ``start`` to each of ``nodes`` (room or object node ids)
        would minimise (metres, or seconds for a time model), ``inf`` where one cannot be
        reached or is no target; one pass over the cached fields, no metric path."""
        costs = self._with_closed(costs)
        st = self._start_at((float(start[0]), float(start[1])))
        known = [n for n in nodes if n in self._table.column]
        out = np.full(len(nodes), np.inf)
        if known:
            vals = dict(zip(known, self._target_costs(st, known, costs, self.nav.routing(costs)), strict=True))
            out[:] = [vals.get(n, np.inf) for n in nodes]
        return out

    def exit_costs(self, start: Point) -> tuple[int, dict[int, float]]:
        """The room map point ``start`` (m) stands in, and the metres a plan from it walks to
        each crossing point of that room (index into ``navgraph.portals`` -> metres, closed
        doors' included): the start's field pass that :meth:`plan` reads."""
        st = self._start_at((float(start[0]), float(start[1])))
        rows = self.nav.fields[st.room].portal_rows
        return st.room, {p: float(st.dist[row]) for p, row in rows.items()}

    def goal_cost(self, start: Point, goal: str | Goal | Sequence[str], *, costs: CostModel | None = None) -> float:
        """The cost :meth:`plan` would minimise from map point ``start`` to ``goal`` (a goal, or
        a list of node ids), without the metric path; ``inf`` when it cannot be reached.
        Discovery goals go to the best-ranked rooms, as :meth:`plan` does."""
        costs = self._with_closed(costs)
        routing = self.nav.routing(costs)
        st = self._start_at((float(start[0]), float(start[1])))
        if isinstance(goal, str | Goal):
            resolved = self.resolve(goal)
            if resolved.is_discovery:
                ranked = self._rank(resolved)
                top = max((r.score for r in ranked), default=0.0)
                nodes = tuple(room_node(r.room) for r in ranked if r.score == top and top > 0)
            else:
                nodes = resolved.nodes
        else:
            nodes = tuple(goal)
        specs: list[Spec] = [int(n[5:]) if n.startswith("door:") else self.nav.targets[n] for n in nodes
                             if n.startswith("door:") or n in self.nav.targets]
        if not specs:
            return math.inf
        route = self._best(st, specs, costs, routing)
        return math.inf if route is None else float(route.cost)

    def _best_start(self, starts: list[tuple[_Start, str | None]], specs: Sequence[Spec], costs: CostModel,
                    routing: Routing) -> tuple[_Route, _Start, str | None] | None:
        best = None
        for st, st_node in starts:
            route = self._best(st, specs, costs, routing)
            if route is not None and (best is None or route.cost < best[0].cost):
                best = (route, st, st_node)
        return best

    # --- a changing world: edits go through the editor, which tells the planner ---------------
    def close_door(self, door_id: int) -> None:
        """Close a door: plans stop using it until :meth:`open_door`."""
        self.editor.close_door(door_id)

    def open_door(self, door_id: int) -> None:
        self.editor.open_door(door_id)

    def add_object(self, obj: ObjectInstance) -> ObjectInstance:
        """Add (or replace) an object; its room is found from its position when not given."""
        return self.editor.add_object(obj)

    def move_object(self, object_id: str, x: float, y: float, yaw: float | None = None) -> ObjectInstance:
        """Move an object to map point ``(x, y)`` (m); it changes room if it crossed one."""
        return self.editor.move_object(object_id, x, y, yaw)

    def remove_object(self, object_id: str) -> None:
        self.editor.remove_object(object_id)

    def update_room(self, room_id: int, *, name: str | None = None, category: str | None = None) -> Room:
        """Rename a room and/or set its category; the next plan resolves goals by the new ones."""
        return self.editor.update_room(room_id, name=name, category=category)

    def _follow(self, change: MapChange) -> None:
        """Bring the planner's tables up to date after an edit of the map."""
        if change.kind is ChangeKind.DOOR:
            door = self.smap.door(int(change.node.removeprefix("door:")))
            (self.closed.discard if door.is_open else self.closed.add)(door.id)
            return
        if change.kind is ChangeKind.ROOM:  # names and categories: goals, speeds per category
            self.resolver.refresh()
            self.forget_goals()
            self._anchor_cache.clear()
            return
        self._drop_column(change.node)
        if change.target is not None and self._all is not None:
            self._all.add(change.target, self.nav)
        self.resolver.refresh()

    def _drop_column(self, node: str) -> None:
        """Forget a target's column (the tables keep it, which no goal can name any more, until
        stale columns outnumber live ones)."""
        if self._all is not None:
            self._all.column.pop(node, None)
            if len(self._all.targets) > 2 * len(self._all.column) + 64:
                self._all = None
        self.forget_goals()

    def forget_goals(self) -> None:
        """Drop the per-goal caches (resolved goal texts, candidate sets): the next plan to any
        goal costs what a first plan to it costs (the benchmark times plans this way); the
        recent starts too, so a repeated query is no cheaper than its first plan."""
        self._cand_cache.clear()
        self._resolve_cache.clear()
        self._start_cache.clear()
        self._portal_cache.clear()

    # --- starts and goals -------------------------------------------------------------------
    def _starts(self, start: Point | str | Goal) -> list[tuple[_Start, str | None]]:
        if isinstance(start, tuple | list) and len(start) == 2 and all(isinstance(v, int | float) for v in start):
            if not all(math.isfinite(float(v)) for v in start):
                raise NoPathError(f"start {tuple(start)} is not a finite map point")
            return [(self._start_at((float(start[0]), float(start[1]))), None)]
        resolved = self.resolve(start)  # type: ignore[arg-type]
        if resolved.is_discovery or not resolved.nodes:
            raise GoalNotFound(f"start {resolved.text!r} names nothing in this map")
        out: list[tuple[_Start, str | None]] = []
        for node in resolved.nodes:
            kind, key = parse_node(node)
            if kind is NodeKind.DOOR:
                point = self.smap.door(int(key)).center
            else:
                t = self.nav.targets.get(node)
                if t is None:
                    continue
                point = self._cell_point(t.room, t.approach)
            out.append((self._start_at(point), node))
        if not out:
            raise NoPathError(f"start {resolved.text!r}: none of its places can be reached by the robot")
        return out

    def _cell_point(self, room: int, node: int) -> Point:
        rf = self.nav.fields[room]
        r, c = rf.space.graph.cells[node]
        x, y = self.nav.costmap.cell_to_world(r + rf.space.window[0].start, c + rf.space.window[1].start)
        return (float(x), float(y))

    def _start_at(self, point: Point) -> _Start:
        hit = self._start_cache.get(point)
        if hit is not None:
            return hit
        cm = self.nav.costmap
        row, col = (int(v) for v in cm.world_to_cell(*point))
        if not cm.in_bounds(row, col):
            raise NoPathError(f"start ({point[0]:.2f}, {point[1]:.2f}) lies outside the map")
        # the 3 x 3 cells around it first: a cell farther in index is at least 1.5 cells away,
        # so a walkable one nearer than that is the one the whole snapping window would give
        found = self._snap(point, row, col, 1, 1.5 * cm.resolution)
        if found is None:
            found = self._snap(point, row, col, math.ceil(SNAP_RADIUS / cm.resolution), math.inf)
        if found is not None:
            return self._start_cache.put(point, found)
        raise NoPathError(f"start ({point[0]:.2f}, {point[1]:.2f}) is not on free space: no cell a robot of "
                          f"radius {self.robot_radius} m can stand on within {SNAP_RADIUS} m")

    def _snap(self, point: Point, row: int, col: int, k: int, bound: float) -> _Start | None:
        """The start on the walkable room cell nearest map ``point`` (m) among those within
        ``k`` cells of ``(row, col)`` (ties: the first in row-major order) and ``SNAP_RADIUS``
        of it, if nearer than ``bound`` metres; else ``None``."""
        cm = self.nav.costmap
        r0, c0 = max(0, row - k), max(0, col - k)
        labels = self.smap.room_labels[r0:row + k + 1, c0:col + k + 1]
        walk = (cm.data[r0:row + k + 1, c0:col + k + 1] < 253) & (labels > 0)
        rr, cc = np.nonzero(walk)
        if len(rr):
            x, y = cm.cell_to_world(rr + r0, cc + c0)
            d = np.hypot(x - point[0], y - point[1])
            for i in np.argsort(d, kind="stable"):
                if d[i] > SNAP_RADIUS or d[i] >= bound:
                    break
                room = int(labels[rr[i], cc[i]])
                rf = self.nav.fields.get(room)
                if rf is None:
                    continue
                node = int(rf.space.graph.index[rr[i] + r0 - rf.space.window[0].start,
                                                cc[i] + c0 - rf.space.window[1].start])
                if node >= 0:
                    return _Start(point, room, node, float(d[i]), rf.dist[:, node].astype(np.float64) + float(d[i]))
        return None

    def _specs(self, resolved: ResolvedGoal) -> list[Spec]:
        targets = self.nav.targets
        specs: list[Spec] = [int(n[5:]) if n.startswith("door:") else targets[n] for n in resolved.nodes
                            if n.startswith("door:") or n in targets]
        if not specs:
            raise NoPathError(f"goal {resolved.text!r}: none of its {len(resolved.nodes)} place(s) can be reached "
                              f"by a robot of radius {self.robot_radius} m")
        return specs

    def _rank(self, resolved: ResolvedGoal) -> list[RankedRoom]:
        rooms = [self.smap.rooms[r] for r in resolved.rooms]
        return [RankedRoom(r, self.smap.rooms[r].name, self.smap.rooms[r].category, s)
                for r, s in self.ranker.rank(resolved.label or "", rooms)]

    def _discovery_specs(self, resolved: ResolvedGoal) -> list[Target]:
        return [self.nav.targets[room_node(r)] for r in resolved.rooms if room_node(r) in self.nav.targets]

    # --- search -------------------------------------------------------------------------
    def _factor(self, costs: CostModel, room: int, *, leaving: bool = False) -> float:
        cat = self.smap.rooms[room].category
        if leaving and room in costs.forbid:
            costs = replace(costs, forbid=costs.forbid - {room})
        return costs.factor(room, cat)

    @property
    def _table(self) -> _Tables:
        if self._all is None:
            self._all = _tables(self.nav)
        return self._all

    def _candidates(self, specs: Sequence[Spec]) -> tuple[np.ndarray, list[int]]:
        """Target specs as a boolean mask over all targets, and the door specs (cached per
        target set until objects change)."""
        key = tuple(s.node if isinstance(s, Target) else s for s in specs)
        cached = self._cand_cache.get(key)
        if cached is None:
            table = self._table
            mask = np.zeros(len(table.targets), bool)
            mask[[table.column[s.node] for s in specs if isinstance(s, Target)]] = True
            cached = self._cand_cache.put(key, (mask, [s for s in specs if isinstance(s, int)]))
        return cached

    def _portal_costs(self, st: _Start, costs: CostModel, routing: Routing) -> tuple[np.ndarray, np.ndarray]:
        """Cost from the start to every portal, and the start room's portal each leaves by
        (cached per start point and cost model: callers only read them)."""
        key = (st.point, costs.key())
        hit = self._portal_cache.get(key)
        if hit is None:
            hit = self._portal_cache.put(key, self._portal_pass(st, costs, routing))
        return hit

    def _portal_pass(self, st: _Start, costs: CostModel, routing: Routing) -> tuple[np.ndarray, np.ndarray]:
        data = self.nav
        rf_s = data.fields[st.room]
        f_s = self._factor(costs, st.room, leaving=True)
        pidx = np.array([i for i in rf_s.portal_rows if data.portals[i].door not in costs.closed_doors],
                        dtype=np.int64)
        n_portals = len(data.portals)
        if not (len(pidx) and n_portals):
            return np.full(n_portals, np.inf), np.full(n_portals, -1)
        rows = np.array([rf_s.portal_rows[i] for i in pidx], dtype=np.int64)
        m = f_s * st.dist[rows][:, None] + routing.dist[pidx, :]
        arg = np.argmin(m, axis=0)
        return m[arg, np.arange(n_portals)], pidx[arg]

    def _target_costs(self, st: _Start, nodes: Sequence[str], costs: CostModel, routing: Routing) -> np.ndarray:
        """Cost from the start to each target node (field routes; ``inf`` if unreachable)."""
        table = self._table
        d_p, _ = self._portal_costs(st, costs, routing)
        cols = np.array([table.column[n] for n in nodes], dtype=np.int64)
        out = np.full(len(table.targets), np.inf)
        wanted = np.zeros(len(table.targets), bool)
        wanted[cols] = True
        sel = np.flatnonzero(wanted[table.col])
        if len(sel):
            val = table.val[sel]
            if costs.key() != _PLAIN:
                f = np.array([self._factor(costs, int(r)) for r in table.rooms[table.col[sel]]])
                val = np.where(np.isfinite(f), val * np.where(np.isfinite(f), f, 1.0), np.inf)
            np.minimum.at(out, table.col[sel], d_p[table.portal[sel]] + val)
        room = table.by_room.get(st.room)
        if room is not None:
            direct = self._factor(costs, st.room, leaving=True) * (st.dist[:, None] + room.via).min(axis=0)
            np.minimum.at(out, room.cols, direct)
        return out[cols]

    def _best(self, st: _Start, specs: Sequence[Spec], costs: CostModel, routing: Routing) -> _Route | None:
        data = self.nav
        rf_s = data.fields[st.room]
        f_s = self._factor(costs, st.room, leaving=True)
        d_p, from_p = self._portal_costs(st, costs, routing)
        best: _Route | None = None

        def offer(route: _Route) -> None:
            nonlocal best
            if math.isfinite(route.cost) and (best is None or route.cost < best.cost):
                best = route

        mask, doors = self._candidates(specs)
        for door in doors:  # a door: walk to the nearest of its portals
            for p in data.door_portals(door):
                if p in rf_s.portal_rows:
                    offer(_Route(f_s * float(st.dist[rf_s.portal_rows[p]]), door, "door", pg=p, ps=p))
                elif math.isfinite(d_p[p]):
                    offer(_Route(float(d_p[p]), door, "door", ps=int(from_p[p]), pg=p))
        if not mask.any():
            return best
        table = self._table
        sel = np.flatnonzero(mask[table.col])
        if len(sel):
            cols = table.col[sel]
            val = table.val[sel]
            if costs.key() != _PLAIN:
                f = np.array([self._factor(costs, int(r)) for r in table.rooms[cols]])
                val = np.where(np.isfinite(f), val * np.where(np.isfinite(f), f, 1.0), np.inf)
            c = d_p[table.portal[sel]] + val
            i = int(np.argmin(c))
            offer(_Route(float(c[i]), table.targets[int(cols[i])], "via", ps=int(from_p[table.portal[sel[i]]]),
                         pg=int(table.portal[sel[i]])))
        room = table.by_room.get(st.room)
        here = mask[room.cols] if room is not None else None
        if room is not None and here is not None and here.any():
            local = np.flatnonzero(here)
            c = st.dist[:, None] + room.via[:, local]
            k, j = np.unravel_index(int(np.argmin(c)), c.shape)
            offer(_Route(f_s * float(c[k, j]), table.targets[int(room.cols[local[j]])], "direct", row=int(k)))
            # a straight approach can beat the field route: try the sampled reach cells of the
            # targets here whose straight-line bound could still win, cheapest first
            cells = np.flatnonzero(here[room.owner])
            bound = f_s * (_octile_many(st.point, room.points[cells]) + room.offsets[cells])
            order = np.flatnonzero(bound < best.cost) if best is not None else np.arange(len(bound))
            if len(order) > 16:
                order = order[np.argpartition(bound[order], 16)[:16]]
            order = order[np.argsort(bound[order])]
            if len(order):
                seen = first_in_sight(data.costmap, st.point, room.points[cells[order]])
                if seen is not None:
                    o = int(order[seen])
                    i = int(cells[o])
                    offer(_Route(float(bound[o]), table.targets[int(room.cols[room.owner[i]])], "los",
                                 row=int(room.which[i])))
        return best

    def _chain(self, route: _Route, routing: Routing) -> list[int]:
        if route.kind in ("direct", "los"):
            return []
        if route.ps == route.pg:
            return [route.pg]
        chain = [route.pg]
        j = route.pg
        while j != route.ps:
            j = int(routing.pred[route.ps, j])
            if j < 0:
                raise NoPathError("internal: broken portal chain")
            chain.append(j)
        return chain[::-1]

    def _room_sequence(self, start_room: int, chain: list[int], route: _Route, routing: Routing) -> list[int]:
        rooms = [start_room]
        end_room = route.spec.room if isinstance(route.spec, Target) else None
        for k, p in enumerate(chain):
            if k + 1 < len(chain):
                nxt = routing.hop_room[(p, chain[k + 1])]
            elif end_room is not None:
                nxt = end_room
            else:
                break
            if nxt != rooms[-1]:
                rooms.append(nxt)
        return rooms

    def _semantic_path(self, start_node: str | None, rooms: list[int], chain: list[int], route: _Route,
                       target: str) -> list[str]:
        path: list[str] = []
        if start_node and start_node != room_node(rooms[0]):
            path.append(start_node)
        path.append(room_node(rooms[0]))
        portals = self.nav.portals
        current = rooms[0]
        k = 1
        for p in chain:
            if k < len(rooms) and current in portals[p].rooms and rooms[k] in portals[p].rooms:
                path += [door_node(portals[p].door), room_node(rooms[k])]
                current = rooms[k]
                k += 1
        if target != path[-1]:
            path.append(target)
        return path

    # --- metric path --------------------------------------------------------------------------
    def _metric_path(self, st: _Start, route: _Route, chain: list[int], routing: Routing) -> np.ndarray:
        """Waypoints (map frame, m) of the route: pieced together and simplified in continuous
        ``(row, col)`` cell coordinates, where the fields' cells already are."""
        data, cm = self.nav, self.nav.costmap

        def cell(p) -> np.ndarray:
            return np.array([grid_point(cm, (float(p[0]), float(p[1])))])

        pieces: list[np.ndarray] = [cell(st.point)]
        add = pieces.append
        rf_s = data.fields[st.room]
        spec = route.spec
        if route.kind == "los":
            assert isinstance(spec, Target)
            add(cell(spec.sample_points[int(np.flatnonzero(spec.sample == route.row)[0])]))
        elif route.kind == "direct":
            assert isinstance(spec, Target)
            there = traced_cells(rf_s, route.row, st.node)
            back = traced_cells(rf_s, route.row, int(spec.seed_of[route.row]))[::-1]
            add(np.concatenate([there, back]).astype(float))
        else:
            first = data.portals[chain[0]]
            if line_of_sight(cm, st.point, first.point):
                add(cell(first.point))
            else:
                cells = traced_cells(rf_s, rf_s.portal_rows[chain[0]], st.node, costmap=cm, sees=first.point)
                add(np.vstack([cells, cell(first.point)]))
            for i, j in itertools.pairwise(chain):
                add(self.nav.hop_path(i, j, routing.hop_room[(i, j)]))
            if isinstance(spec, Target):
                rf_g = data.fields[spec.room]
                row = rf_g.portal_rows[chain[-1]]
                cells = traced_cells(rf_g, row, int(spec.seed_of[row]), costmap=cm,
                                     sees=data.portals[chain[-1]].point)[::-1]
                add(cells.astype(float))
        grid = simplify(cm, np.concatenate(pieces))
        x, y = cm.cell_to_world(grid[:, 0], grid[:, 1])
        waypoints = np.stack([x, y], axis=1)
        waypoints[0] = st.point  # exactly, not through cell coordinates and back
        return waypoints

    # --- discovery ---------------------------------------------------------------------------
    def _anchor_costs(self, costs: CostModel, routing: Routing) -> tuple[list[int], np.ndarray]:
        """Cost from every room anchor to every other under ``costs`` (cached per model)."""
        key = costs.key()
        rooms = [r for r in self.smap.rooms if room_node(r) in self.nav.targets]
        if key not in self._anchor_cache:
            data = self.nav
            exits = []
            for r in rooms:
                via = data.targets[room_node(r)].via
                rf = data.fields[r]
                idx = np.array([i for i in rf.portal_rows if data.portals[i].door not in costs.closed_doors],
                               dtype=np.int64)
                dist = via[[rf.portal_rows[i] for i in idx]] if len(idx) else np.zeros(0)
                exits.append((idx, dist, self._factor(costs, r, leaving=True), self._factor(costs, r)))
            out = np.full((len(rooms), len(rooms)), np.inf)
            for a, (ia, da, leave, _) in enumerate(exits):
                out[a, a] = 0.0
                if not len(ia):
                    continue
                reach = (leave * da[:, None] + routing.dist[ia, :]).min(axis=0)
                for b, (ib, db, _, enter) in enumerate(exits):
                    if a != b and len(ib) and math.isfinite(enter):
                        out[a, b] = float((reach[ib] + enter * db).min())
            self._anchor_cache.put(key, out)
        return rooms, self._anchor_cache[key]

    def _visiting_order(self, st: _Start, ranked: list[RankedRoom], costs: CostModel, routing: Routing) -> list[int]:
        rooms, between = self._anchor_costs(costs, routing)
        index = {r: i for i, r in enumerate(rooms)}
        scored = [r for r in ranked if r.score > 0 and r.room in index]
        idx = np.array([index[r.room] for r in scored], dtype=np.intp)
        start_cost = self._target_costs(st, [room_node(r.room) for r in scored], costs, routing)
        return visiting_order([r.room for r in scored], np.array([r.score for r in scored]), start_cost,
                              between[np.ix_(idx, idx)])

    # --- errors ------------------------------------------------------------------------------
    def _why_unreachable(self, resolved: ResolvedGoal, st: _Start, costs: CostModel) -> str:
        where = {self.smap.rooms[st.room].name}
        reasons = []
        if costs.closed_doors:
            reasons.append(f"closed doors {sorted(costs.closed_doors)}")
        if costs.forbid:
            reasons.append("forbidden rooms " + ", ".join(self.smap.rooms[r].name for r in sorted(costs.forbid)))
        if self.nav.closed_by_radius:
            reasons.append(f"doors too narrow for radius {self.robot_radius} m: {sorted(self.nav.closed_by_radius)}")
        why = "; ".join(reasons) if reasons else "no walkable connection"
        return f"goal {resolved.text!r} cannot be reached from {', '.join(where)} ({why})"

