"""Plans across the floors of a building: one :class:`SemanticPlanner` per floor, joined by
the building's lifts and stairs.

The search is exact over connector choices: the connector ends (stops) are the nodes of a small
graph whose edges are

* walking between two ends on one floor: the per-floor planner's cost between them in the
  plan's per-floor cost model (one field pass per end, cached per model; the default model's
  when the planner is built);
* riding a lift between two of its stops: :attr:`BuildingCosts.lift_wait` plus
  :attr:`BuildingCosts.lift_per_floor` for each floor passed (floors counted in the building's
  order, lowest first);
* walking a stairway between consecutive ends: :attr:`BuildingCosts.stairs_per_floor` per
  floor; stairs are off unless :attr:`BuildingCosts.stairs` (a wheeled robot takes lifts).

All-pairs shortest paths over that graph are computed once per setting (closed connectors,
stairs on/off, per-floor cost model). A plan then costs the start's field pass to the ends of its floor, one
goal-cost pass from each end of each floor the goal may be on (best-first, stopped as soon as
a floor's lower bound cannot win), and the metric legs of the chosen route. Costs are walking
metres (the per-floor cost model's unit); the connector costs are metre equivalents (with a
``time`` per-floor model they are added as seconds: price them with :class:`BuildingCosts`).

Goals may name their floor: ``kitchen on L2``, ``desk in office 3 on floor 2``, ``printer on
the second floor``; without one, the whole building is searched (the nearest printer may be
one floor up), and a goal the building does not hold is a discovery over the rooms of every
floor, ranked together.
"""

from __future__ import annotations

import itertools
import math
import re
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..core.building import LIFT_PER_FLOOR, LIFT_WAIT, STAIRS_PER_FLOOR, Building, Connector, Stop
from ..core.errors import GoalNotFound, IntelliMoveError, MapValueError, NoPathError, brief
from ..core.semantic_map import Room
from ..graph.costs import CostModel
from ..graph.editor import ChangeKind, MapChange
from ..graph.navgraph import build_navgraphs
from ..places.rankers import RoomRanker
from .goals import Goal, ResolvedGoal
from .planner import Plan, SemanticPlanner

Point = tuple[float, float]

_ORDINALS = {"first": "1", "second": "2", "third": "3", "fourth": "4", "fifth": "5",
             "sixth": "6", "seventh": "7", "eighth": "8", "ninth": "9", "tenth": "10"}
_FLOOR_SUFFIX = re.compile(
    r"^(?P<goal>.+?)\s+(?:on|at)\s+(?:the\s+)?(?:(?:floor|level|storey|story)\s+)?(?P<floor>[\w.-]+)"
    r"(?:\s+(?:floor|level|storey|story))?\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class BuildingCosts:
    """What changing floors costs, in walking-metre equivalents, and which connectors may be used.

    ``lift_wait`` is paid once per lift ride, ``lift_per_floor`` per floor travelled,
    ``stairs_per_floor`` per floor walked on stairs; ``stairs`` allows stairs (off: a wheeled
    robot); ``closed`` names lifts or stairways out of use (case-insensitive)."""

    lift_wait: float = LIFT_WAIT
    lift_per_floor: float = LIFT_PER_FLOOR
    stairs_per_floor: float = STAIRS_PER_FLOOR
    stairs: bool = False
    closed: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        for name in ("lift_wait", "lift_per_floor", "stairs_per_floor"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
                raise MapValueError(f"{name} must be a finite number >= 0, got {brief(v)}")
        object.__setattr__(self, "closed", frozenset(c.strip().casefold() for c in self.closed))

    def key(self) -> tuple:
        return (self.lift_wait, self.lift_per_floor, self.stairs_per_floor, self.stairs, tuple(sorted(self.closed)))


@dataclass(frozen=True)
class Transition:
    """A change of floor: ``type`` lift/stairs, the connector's ``name``, floors and its cost."""

    type: str
    name: str
    from_floor: str
    to_floor: str
    cost: float

    def describe(self) -> str:
        verb = "take" if self.type == "lift" else "walk"
        return f"{verb} {self.type} {self.name} from {self.from_floor} to {self.to_floor}"


@dataclass(frozen=True)
class Leg:
    """One floor's part of a building plan: the floor's name and the per-floor plan (its
    semantic path and metric waypoints in that floor's map frame)."""

    floor: str
    plan: Plan


@dataclass
class BuildingPlan:
    """A plan across floors: ``legs`` in order (one per floor walked), the ``transitions``
    between them, the goal's floor and node, and the cost: walking metres of the legs' polylines
    plus the connectors' costs (``cost``); ``objective`` is what the search minimised."""

    goal: str
    goal_floor: str
    target: str
    mode: str
    legs: list[Leg]
    transitions: list[Transition]
    cost: float
    objective: float
    timing_ms: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {
            "goal": self.goal, "goal_floor": self.goal_floor, "target": self.target, "mode": self.mode,
            "legs": [{"floor": leg.floor, "semantic_path": leg.plan.semantic_path,
                      "rooms": leg.plan.room_names,
                      "waypoints": [[round(float(x), 4), round(float(y), 4)] for x, y in leg.plan.waypoints],
                      "cost_m": round(leg.plan.cost, 4)} for leg in self.legs],
            "transitions": [{"type": t.type, "name": t.name, "from_floor": t.from_floor, "to_floor": t.to_floor,
                             "cost": round(t.cost, 4)} for t in self.transitions],
            "cost": round(self.cost, 4), "objective": round(self.objective, 4),
            "timing_ms": {k: round(v, 4) for k, v in self.timing_ms.items()}, "notes": self.notes,
        }


def split_floor(building: Building, goal: str) -> tuple[str, str | None]:
    """``"kitchen on L2"`` -> ``("kitchen", "L2")`` when the suffix names a floor of
    ``building``; ``"book on shelf"`` -> ``(goal, None)`` (the suffix is no floor: the whole text
    is the goal). A suffix in the floor grammar (a floor/level word, an ordinal, ``L3``, a
    number) that names no floor of the building raises :class:`GoalNotFound`. ``ground``
    is the floor called ground/G/GF/0 if any, else the lowest (by elevation); ``top`` the
    highest."""
    text = goal.strip()
    m = _FLOOR_SUFFIX.match(text)
    if not m:
        return goal, None
    raw = m.group("floor")
    word = raw.casefold()
    spelled = re.search(r"\b(?:floor|level|storey|story)\b", text[m.end("goal"):], re.IGNORECASE) is not None
    floors = building.floors  # sorted by elevation, lowest first
    floor = None
    if word in ("ground", "top"):
        if not spelled:  # "ball on the ground", "book on top": not floors
            return goal, None
        if word == "top":
            floor = floors[-1] if floors else None
        else:
            floor = next((f for n in ("ground", "g", "gf", "0") if (f := building.find_floor(n)) is not None),
                         floors[0] if floors else None)
    else:
        floor = building.find_floor(_ORDINALS.get(word, re.sub(r"(?<=\d)(st|nd|rd|th)$", "", raw,
                                                               flags=re.IGNORECASE)))
    if floor is None:
        if spelled or word in _ORDINALS or re.fullmatch(r"l?-?\d+(?:st|nd|rd|th)?", word):
            raise GoalNotFound(f"goal {goal!r}: building {building.name!r} has no floor {raw!r} "
                               f"(floors: {', '.join(f.name for f in floors)})")
        return goal, None
    return m.group("goal").strip(), floor.name


@dataclass(frozen=True)
class _End:
    connector: int
    stop: Stop
    floor_idx: int


#: Cells of all floors from which a building's floors are built in worker processes
#: (:func:`~intellimove.graph.navgraph.build_navgraphs`); smaller buildings build in the process.
PARALLEL_CELLS = 2_000_000


class BuildingPlanner:
    """Plans across the floors of ``building`` for one robot radius (m; default each floor
    map's). Builds one :class:`SemanticPlanner` per floor (``build_seconds`` per floor); the
    floors' navigation graphs are built side by side in worker processes when the building is
    large (:data:`PARALLEL_CELLS`). ``field_bytes`` bounds the fields of all floors together
    (shared by their cells; :class:`SemanticPlanner`)."""

    def __init__(self, building: Building, *, robot_radius: float | None = None,
                 ranker: RoomRanker | None = None, costs: BuildingCosts | None = None,
                 field_bytes: int | None = None) -> None:
        t0 = time.perf_counter()
        self.building = building
        self.costs = costs or BuildingCosts()
        self._check_closed(self.costs)  # before the (slow) per-floor planners
        self.planners: dict[str, SemanticPlanner] = {}
        self.build_seconds: dict[str, float] = {}
        cells = sum(f.map.grid.data.size for f in building.floors)
        if cells >= PARALLEL_CELLS:
            # the floors' navigation graphs side by side, one worker process per floor
            build_navgraphs([f.map for f in building.floors], robot_radius=robot_radius, field_bytes=field_bytes)
        for f in building.floors:
            t = time.perf_counter()
            share = None if field_bytes is None else int(field_bytes * f.map.grid.data.size / cells)
            self.planners[f.name] = SemanticPlanner(f.map, robot_radius=robot_radius, ranker=ranker,
                                                    field_bytes=share)
            self.build_seconds[f.name] = time.perf_counter() - t
        order = building.floor_index
        self.ends: list[_End] = [_End(i, s, order[s.floor]) for i, c in enumerate(building.connectors)
                                 for s in c.stops]
        self.on_floor: dict[str, np.ndarray] = {
            f.name: np.array([k for k, e in enumerate(self.ends) if e.stop.floor == f.name], dtype=np.int64)
            for f in building.floors}
        self._walk_cache: dict[tuple, np.ndarray] = {}
        self._apsp_cache: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._goal_cache: dict[tuple, float] = {}
        for p in self.planners.values():
            p.editor.subscribe(self._follow)
        self._apsp(self.costs, CostModel())  # the default model's walks, computed at build
        self.total_build_seconds = time.perf_counter() - t0

    def _follow(self, change: MapChange) -> None:
        """After an edit of a floor: a door opened or closed changes the walks between connector
        ends; any edit may change what a goal costs from them."""
        if change.kind is ChangeKind.DOOR:
            self._walk_cache.clear()
            self._apsp_cache.clear()
        self._goal_cache.clear()

    # --- the connector graph --------------------------------------------------------------
    def _check_closed(self, costs: BuildingCosts) -> None:
        """A closed name that is no connector is a :class:`MapValueError`, not a silent no-op."""
        for name in costs.closed:
            self.building.connector(name)

    def _open(self, c: Connector, costs: BuildingCosts) -> bool:
        return c.name.casefold() not in costs.closed and (c.kind == "lift" or costs.stairs)

    def _walk(self, fc: CostModel) -> np.ndarray:
        """Costs (in ``fc``'s unit) of walking between every two connector ends of one floor
        (``inf`` between floors or when unreachable), one field pass per end; cached per
        ``fc.key()``."""
        key = fc.key()
        hit = self._walk_cache.get(key)
        if hit is not None:
            return hit
        n = len(self.ends)
        walk = np.full((n, n), np.inf)
        for idx in self.on_floor.values():
            for k in idx:
                e = self.ends[k]
                try:
                    walk[k, idx] = self.planners[e.stop.floor].route_costs(
                        e.stop.point, [self.ends[j].stop.node for j in idx], costs=fc)
                except IntelliMoveError:
                    walk[k, idx] = np.inf  # this end cannot be left (e.g. the robot does not fit)
                walk[k, k] = 0.0
        self._walk_cache[key] = walk
        return walk

    def _apsp(self, costs: BuildingCosts, fc: CostModel) -> tuple[np.ndarray, np.ndarray]:
        key = (costs.key(), fc.key())
        hit = self._apsp_cache.get(key)
        if hit is not None:
            return hit
        from scipy.sparse.csgraph import shortest_path

        w = self._walk(fc).copy()
        for a, ea in enumerate(self.ends):
            for b, eb in enumerate(self.ends):
                if a == b or ea.connector != eb.connector:
                    continue
                c = self.building.connectors[ea.connector]
                if not self._open(c, costs):
                    continue
                floors = abs(ea.floor_idx - eb.floor_idx)
                if c.kind == "lift":
                    w[a, b] = min(w[a, b], costs.lift_wait + costs.lift_per_floor * floors)
                else:
                    idx = sorted(self.building.floor_index[s.floor] for s in c.stops)
                    if abs(idx.index(ea.floor_idx) - idx.index(eb.floor_idx)) == 1:
                        w[a, b] = min(w[a, b], costs.stairs_per_floor * floors)
        if len(w):
            dense = np.where(np.isfinite(w), w, 0.0)
            np.fill_diagonal(dense, 0.0)
            # zero-cost edges would read as missing: use a tiny positive weight for them
            dense = np.where(np.isfinite(w) & (w == 0) & ~np.eye(len(w), dtype=bool), 1e-12, dense)
            dist, pred = shortest_path(dense, method="D", directed=True, return_predecessors=True)
        else:
            dist, pred = np.zeros((0, 0)), np.zeros((0, 0), np.int64)
        self._apsp_cache[key] = (dist, pred)
        return dist, pred

    def transition_cost(self, a: int, b: int, costs: BuildingCosts) -> float:
        ea, eb = self.ends[a], self.ends[b]
        c = self.building.connectors[ea.connector]
        floors = abs(ea.floor_idx - eb.floor_idx)
        return (costs.lift_wait + costs.lift_per_floor * floors) if c.kind == "lift" \
            else costs.stairs_per_floor * floors

    # --- goals ----------------------------------------------------------------------------
    def _goal_floors(self, text: str, floor: str | None) -> tuple[list[dict[str, str | tuple[str, ...]]], str]:
        """What to plan to on each floor the goal may be on, as alternatives tried in order
        (one for a goal the building holds; for a discovery, the rooms of each score level of
        the whole building's ranking, best first), and the mode."""
        names = [floor] if floor is not None else [f.name for f in self.building.floors]
        resolved, errors = self._resolve_on(names, text)
        found: dict[str, str | tuple[str, ...]] = {n: text for n, r in resolved.items() if r.nodes}
        discovery = {n: r for n, r in resolved.items() if r.is_discovery}
        if found:
            return [found], "targeted"
        if discovery:
            # one ranking over the rooms of every floor (scores sum to 1 over the building, not
            # per floor): the rooms renumbered building-wide for the ranker, then mapped back
            rooms: list[Room] = []
            where: list[tuple[str, int]] = []
            for name, r in discovery.items():
                for i in r.rooms:
                    rooms.append(replace(self.building.floor(name).map.rooms[i], id=len(rooms) + 1))
                    where.append((name, i))
            label = next(iter(discovery.values())).label or ""
            scored: dict[float, dict[str, list[str]]] = {}
            for k, score in self.planners[next(iter(discovery))].ranker.rank(label, rooms):
                if score > 0:
                    name, room = where[k - 1]
                    scored.setdefault(score, {}).setdefault(name, []).append(f"room:{room}")
            if not scored:
                raise NoPathError(f"goal {text!r}: no room of the building may hold it")
            levels: list[dict[str, str | tuple[str, ...]]] = [
                {k: tuple(v) for k, v in scored[s].items()} for s in sorted(scored, reverse=True)]
            return levels, "discovery"
        scope = f"floor {floor}" if floor is not None else f"building {self.building.name!r}"
        raise GoalNotFound(str(errors[0]) if errors and floor is not None else
                           f"goal {text!r} names nothing on any floor of {scope}"
                           + (f" ({errors[0]})" if errors else ""))

    def _goal_cost(self, end: int, floor: str, goal: str | tuple[str, ...], costs: CostModel) -> float:
        key = (end, goal, costs.key())
        v = self._goal_cache.get(key)
        if v is None:
            if len(self._goal_cache) > 4096:
                self._goal_cache.clear()
            v = self.planners[floor].goal_cost(self.ends[end].stop.point, list(goal) if isinstance(goal, tuple)
                                               else goal, costs=costs)
            self._goal_cache[key] = v
        return v

    def _resolve_on(self, floors: list[str], goal: str | Goal) -> tuple[dict[str, ResolvedGoal], list[GoalNotFound]]:
        """What ``goal`` names on each of ``floors`` (those where it names something), and the
        messages of the floors where it names nothing."""
        resolved: dict[str, ResolvedGoal] = {}
        errors: list[GoalNotFound] = []
        for name in floors:
            try:
                resolved[name] = self.planners[name].resolve(goal)
            except GoalNotFound as e:
                errors.append(e)  # its message (the closest names: milliseconds) made only if read
        return resolved, errors

    def start_floor(self, start: str | Goal) -> str:
        """The one floor a start given by name (``lobby``, ``desk#2``) is on, or
        :class:`GoalNotFound` when it names nothing on any floor or something on several (the
        message lists them: give the floor)."""
        resolved, errors = self._resolve_on(list(self.planners), start)
        floors = [n for n, r in resolved.items() if r.nodes]
        text = start if isinstance(start, str) else start.text()
        if not floors:
            raise GoalNotFound(f"start {text!r} names nothing on any floor of building {self.building.name!r}"
                               + (f" ({errors[0]})" if errors else ""))
        if len(floors) > 1:
            raise GoalNotFound(f"start {text!r} is on {len(floors)} floors of building {self.building.name!r} "
                               f"({', '.join(floors)}): say which floor it is on")
        return floors[0]

    # --- planning ---------------------------------------------------------------------------
    def plan(self, start_floor: str | None, start: Point | str | Goal, goal: str, *,
             costs: BuildingCosts | None = None, floor_costs: CostModel | None = None) -> BuildingPlan:
        """Plan from ``start`` on ``start_floor`` (a map-frame point of that floor in metres,
        or anything a goal names there; ``start_floor`` ``None`` for a name on exactly one floor,
        :meth:`start_floor`) to ``goal`` (optionally ``... on FLOOR``). ``costs``
        prices and closes connectors (default: the planner's); ``floor_costs`` is the per-floor
        cost model of every leg (the walks between connector ends in that model too: computed
        once per model, the default one at build). Raises :class:`GoalNotFound` or :class:`NoPathError`."""
        t0, c0_cpu = time.perf_counter(), time.thread_time()
        notes: list[str] = []
        costs = costs or self.costs
        fc = floor_costs or CostModel()
        b = self.building
        if start_floor is None:
            if not isinstance(start, str | Goal):
                raise GoalNotFound(f"a start point {start} needs its floor (floors: "
                                   f"{', '.join(f.name for f in b.floors)})")
            start_floor = self.start_floor(start)
        sf = b.floor(start_floor).name
        self._check_closed(costs)
        ps = self.planners[sf]
        point = ps.start_point(start) if isinstance(start, str | Goal) else (float(start[0]), float(start[1]))
        text, floor = split_floor(b, goal)
        levels, mode = self._goal_floors(text, floor)
        dist, pred = self._apsp(costs, fc)
        s_idx = self.on_floor[sf]
        c0 = ps.route_costs(point, [self.ends[k].stop.node for k in s_idx], costs=fc) if len(s_idx) else np.zeros(0)
        # lower bound to each end of the building: start -> an end of the start floor -> ... -> end
        if len(s_idx):
            reach = (c0[:, None] + dist[s_idx, :])
            arg = np.argmin(reach, axis=0)
            lb = reach[arg, np.arange(reach.shape[1])]
        else:
            lb = np.full(len(self.ends), np.inf)
            arg = np.zeros(len(self.ends), np.int64)
        chosen = levels[0]
        best = (math.inf, -1, -1, sf)  # cost, start end, goal end (-1: same floor), goal floor
        for rank, targets in enumerate(levels):
            if sf in targets:
                best = (ps.goal_cost(point, _nodes_or_text(targets[sf]), costs=fc), -1, -1, sf)
            cand = sorted((float(lb[k]), int(k), f) for f in targets if f != sf for k in self.on_floor[f]
                          if math.isfinite(lb[k]))
            for bound, k, f in cand:
                if bound >= best[0]:
                    break
                g = self._goal_cost(k, f, targets[f], fc)
                if bound + g < best[0]:
                    best = (bound + g, int(s_idx[arg[k]]), k, f)
            if math.isfinite(best[0]):
                chosen = targets
                if rank:
                    notes.append("the best-ranked rooms of the building cannot be reached; planned to the next best")
                break
        t1, c1_cpu = time.perf_counter(), time.thread_time()
        if not math.isfinite(best[0]):
            raise NoPathError(self._why_unreachable(goal, sf, point, levels, costs, fc, c0, lb))
        objective, s_end, g_end, gf = best
        targets = chosen
        legs: list[Leg] = []
        transitions: list[Transition] = []
        if s_end < 0:
            legs.append(Leg(sf, ps.plan(point, self._leg_goal(sf, point, targets[sf], fc), costs=fc)))
        else:
            chain = [g_end]
            while chain[-1] != s_end:
                j = int(pred[s_end, chain[-1]])
                if j < 0:
                    raise NoPathError("internal: broken connector chain")
                chain.append(j)
            chain.reverse()
            here: Point = point
            floor_name = sf
            for a, c in itertools.pairwise(chain):
                ea, ec = self.ends[a], self.ends[c]
                if ea.stop.floor == ec.stop.floor:
                    continue  # a walk between two ends: planned with the next leg's start
                legs.append(Leg(floor_name, self.planners[floor_name].plan(here, ea.stop.node, costs=fc)))
                conn = b.connectors[ea.connector]
                transitions.append(Transition(conn.kind, conn.name, ea.stop.floor, ec.stop.floor,
                                              self.transition_cost(a, c, costs)))
                here, floor_name = ec.stop.point, ec.stop.floor
            legs.append(Leg(floor_name, self.planners[floor_name].plan(
                here, self._leg_goal(floor_name, here, targets[gf], fc), costs=fc)))
        target = legs[-1].plan.target
        cost = sum(leg.plan.cost for leg in legs) + sum(t.cost for t in transitions)
        t2, c2_cpu = time.perf_counter(), time.thread_time()
        return BuildingPlan(goal, gf, target, mode if mode == "discovery" else legs[-1].plan.mode, legs, transitions,
                            cost, objective, {"search": (t1 - t0) * 1e3, "total": (t2 - t0) * 1e3,
                                              "search_cpu": (c1_cpu - c0_cpu) * 1e3,
                                              "total_cpu": (c2_cpu - c0_cpu) * 1e3}, notes)

    def _why_unreachable(self, goal: str, sf: str, point: Point, levels: list[dict[str, str | tuple[str, ...]]],
                         costs: BuildingCosts, fc: CostModel, c0: np.ndarray, lb: np.ndarray) -> str:
        """The message of a plan no route satisfies: what actually stops it, per cause (the goal
        unreachable on the start floor itself, the start reaching no connector end, the
        connectors closed or stairs off, the goal unreachable from the connector ends of its
        floors)."""
        b = self.building
        floors = sorted({f for t in levels for f in t}, key=b.floor_index.__getitem__)
        reasons: list[str] = []
        if sf in floors:
            target = next(t[sf] for t in levels if sf in t)
            why = "no walkable connection"
            try:
                self.planners[sf].plan(point, target if isinstance(target, str) else target[0],
                                       costs=fc)
            except IntelliMoveError as e:
                why = str(e)
            reasons.append(f"on {sf} itself: {why}")
        others = [f for f in floors if f != sf]
        if others:
            s_idx = self.on_floor[sf]
            open_ends = [k for k in s_idx if self._open(b.connectors[self.ends[k].connector], costs)]
            stairs = "" if costs.stairs else "; stairs are off (a wheeled robot)"
            closed = f"; closed: {', '.join(sorted(b.connector(n).name for n in costs.closed))}" \
                if costs.closed else ""
            if not len(s_idx):
                reasons.append(f"floor {sf} has no lift or stairway")
            elif not open_ends:
                reasons.append(f"no lift or stairway of floor {sf} is open{stairs}{closed}")
            elif not np.isfinite(c0[[list(s_idx).index(k) for k in open_ends]]).any():
                names = sorted({b.connectors[self.ends[k].connector].name for k in open_ends})
                reasons.append(f"the start reaches none of floor {sf}'s open connectors ({', '.join(names)}) "
                               f"for a robot of radius {self.planners[sf].robot_radius} m")
            elif not any(math.isfinite(lb[k]) for f in others for k in self.on_floor[f]):
                reasons.append(f"no open lift or stairway leads from {sf} to {', '.join(others)}{stairs}{closed}")
            else:
                reasons.append(f"on {', '.join(others)} no lift or stairway end reaches it for a robot of radius "
                               f"{self.planners[others[0]].robot_radius} m")
        verb = "holds" if len(floors) == 1 else "hold"
        return (f"goal {goal!r} cannot be reached from floor {sf} ({', '.join(floors)} {verb} it): "
                + "; ".join(reasons))

    def _leg_goal(self, floor: str, here: Point, target: str | tuple[str, ...], fc: CostModel) -> str:
        """What the last leg plans to: the goal text, or of several discovery rooms the cheapest."""
        if isinstance(target, str):
            return target
        p = self.planners[floor]
        return min(target, key=lambda n: p.goal_cost(here, [n], costs=fc))

    def forget_goals(self) -> None:
        """Drop the per-goal caches (here and in every floor's planner): the next plan to any goal
        costs what a first plan to it costs (the benchmark times plans this way)."""
        self._goal_cache.clear()
        for p in self.planners.values():
            p.forget_goals()


def _nodes_or_text(target: str | tuple[str, ...]) -> str | list[str]:
    return target if isinstance(target, str) else list(target)
