"""A sensor simulator: a robot drives through the building and a camera reports objects.

For tests and benchmarks, with the map's objects (e.g. synthetic furniture) as the truth:

* **Route** (:func:`plan_route`): from a start room, the robot visits every room it can
  reach — nearest unvisited room next, by walking distance on the semantic graph — along
  the planner's metric paths, turning in place at corners (``turn_rate``) and driving at
  ``speed``; with ``look_around`` it turns a full circle at each room's anchor. Further
  passes run the tour back and forth.
* **Camera** (:class:`CameraModel`): looking along the robot's heading, it sees an object
  when the object's centre lies within ``fov`` and ``[min_range, range]`` and the straight
  line to it crosses no occupied or unknown cell (:class:`~.visibility.LineOfSight`).
  Objects do not hide each other.
* **Noise** (:class:`NoiseModel`): each object in view is missed with ``miss_rate``;
  otherwise its position gets isotropic Gaussian noise of ``position_sigma`` metres per axis
  and, with ``label_confusion``, a label of a similar kind (:data:`CONFUSABLE`). Each frame
  adds Poisson(``false_positive_rate`` x max(1, objects in view)) false positives at random
  visible places, with random labels of the map.
* **Changes** (:class:`Changes`): at ``at`` (a fraction of the frames) some objects are moved
  to a free place in a room that may hold them, or removed.

Everything is drawn from one seeded generator: a seed gives the same run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..core.detections import Detection, Frame, Sensor
from ..core.errors import MapValueError, NoPathError
from ..core.grid import FREE, distance_to_zero
from ..core.semantic_map import ObjectInstance, SemanticMap, room_node
from ..objects.furnish import GAP, categories_holding
from ..objects.visibility import LineOfSight

if TYPE_CHECKING:
    from ..planning import SemanticPlanner

_FP_TRIES = 50

#: Groups of labels a detector may take for one another (used for ``label_confusion``).
CONFUSABLE: tuple[frozenset[str], ...] = (
    frozenset({"chair", "office chair", "armchair", "stool", "sofa", "bench"}),
    frozenset({"desk", "table", "student desk", "teacher desk", "dining table", "conference table",
               "coffee table", "lab bench", "counter", "reception desk", "nightstand"}),
    frozenset({"monitor", "television", "screen", "computer", "whiteboard"}),
    frozenset({"bookcase", "shelf", "cabinet", "wardrobe", "refrigerator", "vending machine"}),
    frozenset({"trash can", "box", "plant", "fire extinguisher", "lamp"}),
    frozenset({"sink", "toilet", "water fountain", "hand dryer"}),
    frozenset({"microwave", "coffee machine", "projector", "cash register"}),
)


@dataclass(frozen=True)
class CameraModel:
    """Horizontal field of view ``fov`` (rad) and range limits (m) of the camera."""

    fov: float = math.radians(90.0)
    range: float = 4.0
    min_range: float = 0.3

    def __post_init__(self) -> None:
        Sensor(0.0, 0.0, 0.0, self.fov, self.range, self.min_range)  # validates


@dataclass(frozen=True)
class NoiseModel:
    """Detector errors (see the module docstring); rates are probabilities in [0, 1]."""

    position_sigma: float = 0.1
    miss_rate: float = 0.1
    false_positive_rate: float = 0.05
    label_confusion: float = 0.0
    report_covariance: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.position_sigma) and self.position_sigma >= 0):
            raise MapValueError(f"position noise must be a finite number >= 0 (m), got {self.position_sigma}")
        for name in ("miss_rate", "label_confusion"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise MapValueError(f"{name} must lie in [0, 1], got {v}")
        if not (math.isfinite(self.false_positive_rate) and self.false_positive_rate >= 0):
            raise MapValueError(f"false_positive_rate must be a finite number >= 0, got {self.false_positive_rate}")


@dataclass(frozen=True)
class RouteModel:
    """How the robot moves: ``speed`` (m/s), frame ``rate`` (Hz), ``turn_rate`` (rad/s)."""

    speed: float = 0.5
    rate: float = 4.0
    turn_rate: float = 0.8
    look_around: bool = True
    passes: int = 1
    start: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("speed", "rate", "turn_rate"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise MapValueError(f"route {name} must be a finite number > 0, got {v}")
        if not isinstance(self.passes, int) or self.passes < 1:
            raise MapValueError(f"route passes must be a whole number >= 1, got {self.passes!r}")


@dataclass(frozen=True)
class Changes:
    """Objects that change part-way through: ``count`` random ones (a ``remove_share`` of
    them removed, the rest moved) plus the named ``move`` and ``remove`` ids, at the frame
    ``at`` x number of frames."""

    count: int = 0
    at: float = 0.5
    remove_share: float = 0.5
    move: tuple[str, ...] = ()
    remove: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.count < 0:
            raise MapValueError(f"the number of objects to change must be >= 0, got {self.count}")
        if not 0.0 <= self.at <= 1.0:
            raise MapValueError(f"changes happen at a fraction of the run in [0, 1], got {self.at}")
        if not 0.0 <= self.remove_share <= 1.0:
            raise MapValueError(f"remove_share must lie in [0, 1], got {self.remove_share}")

    @property
    def any(self) -> bool:
        return bool(self.count or self.move or self.remove)


@dataclass(frozen=True)
class Change:
    """What the simulator changed: object ``id`` left ``origin`` (map frame, m) at ``frame``
    for ``target`` (``None``: removed)."""

    frame: int
    time: float
    id: str
    label: str
    origin: tuple[float, float]
    target: tuple[float, float] | None
    room_from: int | None
    room_to: int | None


@dataclass(frozen=True)
class Pose:
    time: float
    x: float
    y: float
    yaw: float
    passage: int  # the pass (0-based) the pose belongs to


@dataclass
class Simulation:
    """A simulated run: the frames a detector would give, and the truth behind them.

    ``visible[k]`` holds the ids of the objects in view in frame ``k`` (before misses);
    ``rooms_visited`` the tour's rooms in order, ``rooms_skipped`` every other room;
    ``passes[k]`` the pass of frame ``k``; ``truth_before`` / ``truth_after`` the objects at
    the start and the end; ``changes`` what moved or vanished and when.
    """

    frames: list[Frame]
    passes: list[int]
    visible: list[tuple[str, ...]]
    truth_before: dict[str, ObjectInstance]
    truth_after: dict[str, ObjectInstance]
    changes: list[Change]
    rooms_visited: list[int]
    rooms_skipped: list[int]
    sight: LineOfSight
    camera: CameraModel
    settings: dict = field(default_factory=dict)

    @property
    def n_detections(self) -> int:
        return sum(len(f.detections) for f in self.frames)

    def sees(self, k: int, points: np.ndarray) -> np.ndarray:
        """Whether the camera of frame ``k`` has map points ``points`` (``(n, 2)``) in view."""
        return self.sight.visible(self.frames[k].sensor, points)


# --- the route -----------------------------------------------------------------------------
def _tour(smap: SemanticMap, start_room: int, rooms: list[int]) -> list[int]:
    """Rooms in greedy nearest-next order by walking distance on the semantic graph."""
    import rustworkx as rx

    graph, index = smap.graph, smap.graph_index
    order, todo, here = [start_room], set(rooms) - {start_room}, start_room
    while todo:
        dist = rx.dijkstra_shortest_path_lengths(graph, index[room_node(here)], lambda e: e.weight)
        known = [(dist[index[room_node(r)]], r) for r in todo if index[room_node(r)] in dist]
        nxt = min(known)[1] if known else min(todo)
        order.append(nxt)
        todo.discard(nxt)
        here = nxt
    return order


def plan_route(planner: SemanticPlanner, route: RouteModel) -> tuple[list[Pose], list[int], list[int]]:
    """Poses of the robot, one per frame, touring every room it can reach (module
    docstring); returns ``(poses, rooms visited in order, rooms skipped)``."""
    smap = planner.smap
    comps = smap.room_components()
    if route.start is not None:
        start_xy = route.start
        start_room = smap.room_at(*start_xy)
        if start_room is None:
            raise MapValueError(f"route start ({start_xy[0]:.2f}, {start_xy[1]:.2f}) is in no room")
        comp = next(c for c in comps if start_room in c)
    else:
        comp = comps[0]
        start_room = max(comp, key=lambda r: (len(smap.doors_of(r)), smap.rooms[r].area))
        start_xy = smap.rooms[start_room].anchor
    order = _tour(smap, start_room, comp)
    # legs: anchor to anchor along planned paths
    legs: list[tuple[int, np.ndarray]] = []
    here = (float(start_xy[0]), float(start_xy[1]))
    skipped: list[int] = []
    visited = [start_room]
    for p in range(route.passes):
        stops = order[1:] if p == 0 else (order[::-1][1:] if p % 2 else order[1:])
        if p == 0:
            legs.append((0, np.array([here])))
        for rid in stops:
            try:
                plan = planner.plan(here, room_node(rid))
            except NoPathError:
                if p == 0:
                    skipped.append(rid)
                continue
            legs.append((p, plan.waypoints))
            here = (float(plan.waypoints[-1][0]), float(plan.waypoints[-1][1]))
            if p == 0:
                visited.append(rid)
    # key poses (time, x, y, unwrapped yaw, pass); then sample at the frame rate
    keys: list[tuple[float, float, float, float, int]] = []
    t, yaw = 0.0, 0.0
    x, y = here if not legs else (float(legs[0][1][0][0]), float(legs[0][1][0][1]))
    keys.append((t, x, y, yaw, 0))
    for p, pts in legs:
        for qx, qy in pts[1:]:
            qx, qy = float(qx), float(qy)
            length = math.hypot(qx - x, qy - y)
            if length < 1e-6:
                continue
            heading = math.atan2(qy - y, qx - x)
            turn = math.atan2(math.sin(heading - yaw), math.cos(heading - yaw))
            if abs(turn) > 1e-9:
                t += abs(turn) / route.turn_rate
                yaw += turn
                keys.append((t, x, y, yaw, p))
            t += length / route.speed
            x, y = qx, qy
            keys.append((t, x, y, yaw, p))
        if route.look_around:
            t += 2 * math.pi / route.turn_rate
            yaw += 2 * math.pi
            keys.append((t, x, y, yaw, p))
    kt = np.array([k[0] for k in keys])
    times = np.arange(0.0, kt[-1] + 1e-9, 1.0 / route.rate)
    i = np.clip(np.searchsorted(kt, times, side="right") - 1, 0, len(keys) - 1)
    poses = []
    for tt, a in zip(times.tolist(), i.tolist(), strict=True):
        k0 = keys[a]
        k1 = keys[min(a + 1, len(keys) - 1)]
        span = k1[0] - k0[0]
        f = (tt - k0[0]) / span if span > 0 else 0.0
        yaw_ = k0[3] + f * (k1[3] - k0[3])
        poses.append(Pose(tt, k0[1] + f * (k1[1] - k0[1]), k0[2] + f * (k1[2] - k0[2]),
                          math.atan2(math.sin(yaw_), math.cos(yaw_)), k1[4]))
    return poses, visited, skipped


# --- changes ---------------------------------------------------------------------------------
def _free_place(smap: SemanticMap, obj: ObjectInstance, rooms: list[int], others: list[ObjectInstance],
                rng: np.random.Generator) -> tuple[float, float, int] | None:
    """A random free spot (map frame) for ``obj`` in one of ``rooms``, clear of walls by its
    radius, of other objects by their radii plus GAP, and 1.5 m away from where it is."""
    radius = max(obj.size[0], obj.size[1]) / 2.0 if any(obj.size[:2]) else 0.25
    res = smap.grid.resolution
    for rid in rng.permutation(rooms).tolist():
        inside = (smap.room_labels == rid) & (smap.grid.data == FREE)
        if not inside.any():
            continue
        clear = distance_to_zero(inside, border_is_zero=True) * res
        rr, cc = np.nonzero(clear >= radius + res)
        if not len(rr):
            continue
        for k in rng.permutation(len(rr))[:300].tolist():
            x, y = (float(v) for v in smap.grid.cell_to_world(rr[k], cc[k]))
            if math.hypot(x - obj.x, y - obj.y) < 1.5:
                continue
            ok = all(math.hypot(x - o.x, y - o.y) >= radius + max(o.size[0], o.size[1]) / 2.0 + GAP
                     for o in others if o.id != obj.id)
            if ok:
                return round(x, 3), round(y, 3), int(rid)
    return None


def _apply_changes(smap: SemanticMap, world: dict[str, ObjectInstance], changes: Changes, rooms: list[int],
                   frame: int, time: float, rng: np.random.Generator) -> list[Change]:
    for oid in changes.move + changes.remove:
        if oid not in world:
            raise MapValueError(f"cannot change object {oid!r}: the map holds no such object")
    named = set(changes.move) | set(changes.remove)
    stacked = {(o.x, o.y) for o in world.values() for p in world.values() if p.id != o.id and (p.x, p.y) == (o.x, o.y)}
    pool = sorted(oid for oid, o in world.items() if oid not in named and o.room in rooms and (o.x, o.y) not in stacked)
    picks = [pool[i] for i in rng.choice(len(pool), size=min(changes.count, len(pool)), replace=False)] \
        if changes.count and pool else []
    n_remove = round(changes.remove_share * len(picks))
    plan = [(oid, True) for oid in changes.remove] + [(oid, False) for oid in changes.move]
    plan += [(oid, k < n_remove) for k, oid in enumerate(picks)]
    out = []
    for oid, remove in plan:
        obj = world[oid]
        target = None
        if not remove:
            homes = [r for r in rooms if smap.rooms[r].category in categories_holding(obj.label)] or rooms
            target = _free_place(smap, obj, homes, list(world.values()), rng)
            if target is None and homes is not rooms:
                target = _free_place(smap, obj, rooms, list(world.values()), rng)
        if target is None:
            del world[oid]
            out.append(Change(frame, time, oid, obj.label, (obj.x, obj.y), None, obj.room, None))
        else:
            world[oid] = ObjectInstance(obj.id, obj.label, target[0], target[1], obj.yaw, obj.size, obj.confidence,
                                        target[2], obj.source)
            out.append(Change(frame, time, oid, obj.label, (obj.x, obj.y), target[:2], obj.room, target[2]))
    return out


# --- the camera --------------------------------------------------------------------------------
def _confusions(labels: list[str]) -> dict[str, list[str]]:
    out = {}
    for lab in labels:
        group = next((g for g in CONFUSABLE if lab in g), None)
        alts = sorted(group - {lab}) if group else []
        out[lab] = alts or sorted(set(labels) - {lab}) or [lab]
    return out


def simulate(smap: SemanticMap, *, camera: CameraModel | None = None, noise: NoiseModel | None = None,
             route: RouteModel | None = None, changes: Changes | None = None, seed: int = 0,
             planner: SemanticPlanner | None = None, tour: tuple[list[Pose], list[int], list[int]] | None = None,
             progress: Callable[[int, int], None] | None = None) -> Simulation:
    """Simulate a run through ``smap`` with its objects as the truth (see module docstring).

    ``planner`` (a :class:`~intellimove.planning.SemanticPlanner` on ``smap``) is built when
    not given. ``tour``, the result of :func:`plan_route`, reuses one route for several runs
    (``route`` is then ignored). ``progress`` is called with ``(frames done, frames)``.
    """
    from ..planning import SemanticPlanner

    camera, noise = camera or CameraModel(), noise or NoiseModel()
    route, changes = route or RouteModel(), changes or Changes()
    if not smap.objects:
        raise MapValueError("the map holds no objects to detect (import the floor plan with --furnish)")
    rng = np.random.default_rng(seed)
    if tour is None:
        tour = plan_route(planner or SemanticPlanner(smap), route)
    poses, visited, _ = tour
    sight = LineOfSight(smap.grid)
    world = dict(smap.objects)
    before = dict(world)
    all_labels = sorted({o.label for o in world.values()})
    confusions = _confusions(all_labels)
    typical = {o.label: o.size for o in world.values()}
    change_frame = min(len(poses) - 1, int(changes.at * len(poses))) if changes.any else -1
    made: list[Change] = []
    frames: list[Frame] = []
    visible_ids: list[tuple[str, ...]] = []
    ids, xy = list(world), np.array([(o.x, o.y) for o in world.values()])
    sigma = noise.position_sigma
    cov = (sigma ** 2, 0.0, sigma ** 2) if noise.report_covariance and sigma > 0 else None
    for k, pose in enumerate(poses):
        if k == change_frame:
            made = _apply_changes(smap, world, changes, visited, k, pose.time, rng)
            ids = list(world)
            xy = np.array([(o.x, o.y) for o in world.values()]).reshape(-1, 2)
        sensor = Sensor(pose.x, pose.y, pose.yaw, camera.fov, camera.range, camera.min_range)
        seen = np.flatnonzero(sight.visible(sensor, xy)) if len(xy) else np.zeros(0, np.int64)
        visible_ids.append(tuple(ids[i] for i in seen))
        dets: list[Detection] = []
        for i in seen.tolist():
            if rng.random() < noise.miss_rate:
                continue
            obj = world[ids[i]]
            label = obj.label
            if noise.label_confusion and rng.random() < noise.label_confusion:
                alts = confusions.get(label) or [label]
                label = alts[int(rng.integers(len(alts)))]
            dx, dy = rng.normal(0.0, sigma, 2) if sigma > 0 else (0.0, 0.0)
            dets.append(Detection(label, obj.x + float(dx), obj.y + float(dy), cov,
                                  round(float(rng.uniform(0.5, 1.0)), 3), obj.size))
        for _ in range(int(rng.poisson(noise.false_positive_rate * max(1, len(seen))))):
            for _ in range(_FP_TRIES):  # a uniform place in the visible part of the view
                b = rng.uniform(-camera.fov / 2, camera.fov / 2)
                r = math.sqrt(rng.uniform(camera.min_range ** 2, camera.range ** 2))
                px, py = sensor.x + r * math.cos(sensor.yaw + b), sensor.y + r * math.sin(sensor.yaw + b)
                if sight.clear((sensor.x, sensor.y), np.array([[px, py]]))[0]:
                    break
            else:
                continue  # (almost) nothing of the view is visible: facing a wall
            label = all_labels[int(rng.integers(len(all_labels)))]
            dets.append(Detection(label, px, py, cov, round(float(rng.uniform(0.3, 0.9)), 3), typical.get(label)))
        order = rng.permutation(len(dets)).tolist()  # detectors report in no particular order
        frames.append(Frame(k, round(pose.time, 6), sensor, tuple(dets[j] for j in order)))
        if progress is not None and (k % 200 == 0 or k == len(poses) - 1):
            progress(k + 1, len(poses))
    settings = {"seed": seed, "camera": vars(camera), "noise": vars(noise),
                "route": {k: v for k, v in vars(route).items()},
                "changes": {"count": changes.count, "at": changes.at, "remove_share": changes.remove_share,
                            "move": list(changes.move), "remove": list(changes.remove)}}
    unvisited = sorted(set(smap.rooms) - set(visited))  # unreachable, or in another part of the building
    return Simulation(frames, [p.passage for p in poses], visible_ids, before, dict(world), made, visited,
                      unvisited, sight, camera, settings)
