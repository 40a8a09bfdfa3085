"""Closed-loop discovery, as the reference system measures it: search until the object is seen.

:func:`search` runs a discovery plan to the end on a map that does not hold the object: the
robot takes the planner's visiting order (``Plan.visiting_order``: rooms ranked by the
planner's :class:`~intellimove.planning.discovery.RoomRanker`, traded against travel), drives
the planned metric path to each room in turn, and in each room visits viewpoints --
the room's anchor, plus more spread over the room when one view cannot cover it
(:func:`viewpoints`) -- turning a full circle at each. All along, the camera of the
detection simulator (:class:`~intellimove.evaluation.detections.CameraModel`: field of view,
range, and line of sight on the occupancy grid, :class:`~intellimove.objects.visibility.LineOfSight`)
looks for the hidden instances; the run stops at the first pose that sees one, or after
``budget`` rooms.

Metrics (:class:`SearchResult`): success within the budget, the path length travelled
(metres, up to the pose that saw the object), the rooms entered, and SPL (Anderson et al.
2018, "On Evaluation of Embodied Navigation Agents"): ``S * l / max(p, l)`` with ``l`` the
shortest path from the start to the nearest instance (the planner's path to that object's
reach) and ``p`` the path travelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..core.detections import Sensor
from ..core.errors import GoalNotFound, NoPathError
from ..core.grid import FREE
from ..core.semantic_map import ObjectInstance, SemanticMap, room_node
from ..objects.visibility import LineOfSight
from .detections import CameraModel

if TYPE_CHECKING:
    from ..planning import SemanticPlanner

Point = tuple[float, float]


@dataclass(frozen=True)
class SearchResult:
    """One closed-loop search: ``found`` within the budget, ``path_m`` travelled (m),
    ``rooms`` entered in order, ``shortest_m`` the shortest path to the nearest instance
    (``inf``: none reachable), ``spl`` (0 on failure), ``first_room`` the top-ranked room (the
    ranker's best, which the visiting order may put later when it is far)."""

    found: bool
    path_m: float
    rooms: list[int] = field(default_factory=list)
    shortest_m: float = math.inf
    first_room: int | None = None

    @property
    def spl(self) -> float:
        if not self.found or not math.isfinite(self.shortest_m):
            return 0.0
        return self.shortest_m / max(self.path_m, self.shortest_m, 1e-9)


def path_length(waypoints: np.ndarray) -> float:
    """Length (m) of a polyline of ``(n, 2)`` map-frame points."""
    w = np.asarray(waypoints, dtype=float)
    return float(np.hypot(*np.diff(w, axis=0).T).sum()) if len(w) > 1 else 0.0


def viewpoints(smap: SemanticMap, room: int, camera: CameraModel, *, max_points: int = 6) -> list[Point]:
    """Where to look from in ``room``: its anchor, then the centres of a k-means split of its
    free cells, ``k = ceil(area / (0.5 pi range^2))`` (one view covers about half a disc of
    the camera's range once walls are counted), at most ``max_points``; each centre is moved
    to the nearest free cell of the room. Map frame, metres."""
    from scipy.cluster.vq import kmeans2

    r = smap.rooms[room]
    pts: list[Point] = [(float(r.anchor[0]), float(r.anchor[1]))]
    k = min(max_points, math.ceil(r.area / (0.5 * math.pi * camera.range ** 2)))
    if k <= 1:
        return pts
    rows, cols = np.nonzero((smap.room_labels == room) & (smap.grid.data == FREE))
    if len(rows) < k:
        return pts
    xs, ys = smap.grid.cell_to_world(rows, cols)
    cells = np.column_stack([xs, ys]).astype(float)
    centres, _ = kmeans2(cells, k, seed=np.random.default_rng(room), minit="++")
    for c in centres:
        i = int(np.argmin(np.hypot(*(cells - c).T)))
        pts.append((float(cells[i, 0]), float(cells[i, 1])))
    return pts


class _Walker:
    """The robot: position, heading, distance travelled; looks every ``step`` metres."""

    def __init__(self, start: Point, targets: list[ObjectInstance], sight: LineOfSight, camera: CameraModel,
                 step: float) -> None:
        self.here = (float(start[0]), float(start[1]))
        self.yaw = 0.0
        self.travelled = 0.0
        self.sight, self.camera, self.step = sight, camera, step
        self.points = np.array([[o.x, o.y] for o in targets], dtype=float)
        self.radii = np.array([max(o.size[0], o.size[1]) / 2.0 for o in targets])

    def sees(self) -> bool:
        c = self.camera
        sensor = Sensor(self.here[0], self.here[1], self.yaw, c.fov, c.range, c.min_range)
        d = self.points - np.array(self.here)
        dist = np.hypot(d[:, 0], d[:, 1])
        bearing = np.arctan2(d[:, 1], d[:, 0]) - sensor.yaw
        bearing = np.abs(np.arctan2(np.sin(bearing), np.cos(bearing)))
        cand = (dist <= c.range) & (dist >= c.min_range) & (bearing <= c.fov / 2.0)
        if not cand.any():
            return False
        clear = self.sight.clear(self.here, self.points[cand], stop_short=self.radii[cand])
        return bool(clear.any())

    def drive(self, waypoints: np.ndarray) -> bool:
        """Follow ``waypoints``, looking every ``step`` m; True (and stop there) once it sees."""
        for q in np.asarray(waypoints, dtype=float)[1:]:
            seg = q - np.array(self.here)
            length = float(np.hypot(*seg))
            if length < 1e-9:
                continue
            self.yaw = math.atan2(seg[1], seg[0])
            n = max(1, math.ceil(length / self.step))
            start = np.array(self.here)
            for i in range(1, n + 1):
                p = start + seg * (i / n)
                self.travelled += length / n
                self.here = (float(p[0]), float(p[1]))
                if self.sees():
                    return True
        return False

    def look_around(self) -> bool:
        """Turn a full circle in steps of half the field of view; True once it sees."""
        turns = math.ceil(2 * math.pi / (self.camera.fov / 2.0))
        for _ in range(turns + 1):
            if self.sees():
                return True
            self.yaw += self.camera.fov / 2.0
        return False


def search(planner: SemanticPlanner, start: Point, label: str, targets: list[ObjectInstance], *,
           budget: int = 3, camera: CameraModel | None = None, step: float = 0.25,
           shortest_m: float = math.inf) -> SearchResult:
    """Search ``planner``'s map (which must not hold ``targets``) for ``label`` from ``start``
    (map frame, m), visiting at most ``budget`` rooms of the discovery plan's visiting order;
    ``targets`` are the hidden instances the camera can see (see the module docstring).
    ``shortest_m`` is the shortest path to the nearest instance (see :func:`shortest_to`)."""
    camera = camera or CameraModel()
    smap = planner.smap
    plan = planner.plan(start, label)
    order = list(plan.visiting_order)
    walker = _Walker(start, targets, LineOfSight(smap.grid), camera, step)
    first = plan.ranked_rooms[0].room if plan.ranked_rooms else None
    if walker.look_around():  # what the robot sees before it moves
        return SearchResult(True, 0.0, [], shortest_m, first)
    entered: list[int] = []
    for room in order[:budget]:
        entered.append(room)
        for i, vp in enumerate(viewpoints(smap, room, camera)):
            # to the room's target (its anchor), then out to a further viewpoint and back: the
            # planner plans to nodes, so a viewpoint's leg is its path to the room, reversed
            try:
                legs = [planner.plan(walker.here, room_node(room)).waypoints]
                if i > 0:
                    legs.append(planner.plan(vp, room_node(room)).waypoints[::-1])
            except (NoPathError, GoalNotFound):
                continue
            for leg in legs:
                if walker.drive(np.vstack([walker.here, leg])):
                    return SearchResult(True, walker.travelled, entered, shortest_m, first)
            if walker.look_around():
                return SearchResult(True, walker.travelled, entered, shortest_m, first)
    return SearchResult(False, walker.travelled, entered, shortest_m, first)


def shortest_to(planner: SemanticPlanner, start: Point, targets: list[ObjectInstance]) -> float:
    """Shortest path (m) from ``start`` to the reach of the nearest of ``targets``, planned
    while they are on the map (``inf`` when none is reachable)."""
    from ..core.semantic_map import object_node

    best = math.inf
    for o in targets:
        try:
            best = min(best, path_length(planner.plan(start, object_node(o.id)).waypoints))
        except (NoPathError, GoalNotFound):
            continue
    return best


def discovery_labels(planner: SemanticPlanner) -> list[str]:
    """The object labels of the planner's map a discovery query can ask for: those its ranker
    knows and that no room of the map is called by (its name or its source's label: a
    Matterport region labelled ``toilet`` is a goal of its own once the toilets are hidden)."""
    from ..core.vocabulary import name_key

    rooms = {name_key(n) for r in planner.smap.rooms.values() for n in (r.name, r.label) if n}
    return sorted({o.label for o in planner.smap.objects.values()
                   if planner.ranker.knows(o.label) and name_key(o.label) not in rooms})


def hide_label(planner: SemanticPlanner, label: str) -> list[ObjectInstance]:
    """Remove from the planner's map every object ``label`` names (then the compounds it names
    next: ``chair`` names office chairs once the chairs are gone); the objects removed."""
    from ..core.semantic_map import NodeKind, parse_node

    hidden: list[ObjectInstance] = []
    while True:
        nodes = [n for n in planner.resolve(label).nodes if parse_node(n)[0] is NodeKind.OBJECT]
        if not nodes:
            return hidden
        for n in nodes:
            hidden.append(planner.smap.objects[parse_node(n)[1]])
            planner.remove_object(hidden[-1].id)
