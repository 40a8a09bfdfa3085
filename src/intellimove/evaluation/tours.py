"""A robot's own log of a floor plan: planned tours, a planar laser, noisy odometry, and scores.

For the log-to-rooms benchmark (``benchmarks/log_to_rooms.py``) and tests. A floor plan gives
the truth (walls, rooms, doors); the robot tours it and writes what it would have logged:

* **World** (:class:`World`): the importer's rasterised floor (obstacle cells: its walls) plus,
  for a furnished floor, every object's footprint (a ``length x width`` box at its pose, the
  width along its yaw as :mod:`intellimove.objects.furnish` places them) as an obstacle, and
  *see-through panes* (:class:`PaneModel`): a seeded share of the wall cells is glass —
  windows on the outer walls (wall cells within two cells of the unknown space joined to the
  grid's edge), glass partitions inside. The wall is cut into pieces of
  ``length`` metres along a square lattice of that size; each piece is glass with its share's
  probability. Outside the building there is nothing (beams that leave it return nothing).
* **Route**: the planner's paths through every room it can reach
  (:func:`intellimove.evaluation.detections.plan_route`), on the world's grid (furniture
  included, so the robot drives round it).
* **Laser** (:class:`LaserModel`, :meth:`World.cast`): beams every ``step`` radians over
  ``fov`` (360° or less, centred on the heading), cast from the laser's pose over the grid by
  sphere tracing on the clearance map (each step as long as the distance to the nearest
  obstacle cell allows, the last quarter-cell ones refined by bisection), so a scan costs
  microseconds per beam. A beam meeting a pane returns from it with probability
  ``pane_return`` and otherwise passes through it; then Gaussian range noise, dropouts (a
  beam returns nothing with probability ``dropout``) and no return beyond ``max_range``.
* **Odometry**: :func:`~intellimove.evaluation.odometry.noisy_odometry` with an
  :class:`~intellimove.evaluation.odometry.OdometryNoise`, expressed in an odometry frame
  that starts at ``(0, 0, 0)``, as a robot's wheel odometry does: the log's map frame is the
  robot's first pose, ``first_pose`` in the floor's frame.

:func:`simulate_tour` returns a :class:`Tour` (the :class:`~intellimove.core.recording.Recording`,
the true and odometry poses); :func:`intellimove.io.carmen.write_carmen` and
:func:`intellimove.io.rosbag.write_bag` write it. :func:`score_map` scores a map built from the
log against the floor (rooms as the room benchmark does, doors found and doors in the middle
of a room). Everything is drawn from seeded generators: a seed gives the same tour.
Units: metres, radians, seconds; grids ``(row, col)``; the floor's map frame unless said.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..core.errors import MapValueError
from ..core.grid import OCCUPIED, OccupancyGrid, distance_to_zero
from ..core.recording import LaserScan, Recording
from ..core.se2 import between, compose, inverse
from ..core.semantic_map import DoorKind, ObjectInstance, SemanticMap
from .detections import RouteModel, plan_route
from .odometry import OdometryNoise, noisy_odometry
from .rooms import Score, importer_truth, score

if TYPE_CHECKING:
    from ..planning import SemanticPlanner

#: Sphere-tracing safety margin (cells): a point in a cell whose centre is ``d`` cells from
#: the nearest obstacle cell's centre is at least ``d - sqrt(2)`` cells from that cell's square.
_SAFE = 1.5
_FINE = 0.25  # cells: the step near obstacles and through panes


@dataclass(frozen=True)
class LaserModel:
    """A planar laser: ``fov`` (rad, up to 2π, centred on the heading), a beam every ``step``
    rad, returns up to ``max_range`` m, Gaussian ``range_noise`` (m, standard deviation),
    ``dropout`` (probability a beam returns nothing), ``pane_return`` (probability a beam
    meeting a pane returns from it) and the laser's mounting pose ``offset`` in the base frame
    (x, y m, yaw rad)."""

    fov: float = 2 * math.pi
    step: float = math.radians(0.5)
    max_range: float = 30.0
    range_noise: float = 0.01
    dropout: float = 0.01
    pane_return: float = 0.3
    offset: tuple[float, float, float] = (0.1, 0.0, 0.0)

    def __post_init__(self) -> None:
        if not (0 < self.fov <= 2 * math.pi + 1e-9):
            raise MapValueError(f"laser field of view must lie in (0, 2 pi] rad, got {self.fov}")
        if not (0 < self.step <= self.fov):
            raise MapValueError(f"laser step must lie in (0, fov] rad, got {self.step}")
        if not (math.isfinite(self.max_range) and self.max_range > 0):
            raise MapValueError(f"laser range must be a finite number > 0 (m), got {self.max_range}")
        if not (math.isfinite(self.range_noise) and self.range_noise >= 0):
            raise MapValueError(f"range noise must be a finite number >= 0 (m), got {self.range_noise}")
        for name in ("dropout", "pane_return"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise MapValueError(f"laser {name} must lie in [0, 1], got {v}")

    @property
    def full_circle(self) -> bool:
        return self.fov >= 2 * math.pi - 1e-9

    @property
    def angle_min(self) -> float:
        """Angle (rad, sensor frame) of the first beam."""
        return -math.pi if self.full_circle else -self.fov / 2.0

    @property
    def beams(self) -> int:
        """Beams per scan: a full circle does not repeat its first beam."""
        n = self.fov / self.step
        return max(1, round(n)) if self.full_circle else round(n) + 1

    @property
    def angles(self) -> np.ndarray:
        """Beam angles (rad, sensor frame)."""
        return self.angle_min + self.step * np.arange(self.beams)


@dataclass(frozen=True)
class PaneModel:
    """See-through panes: the share of the outer walls' pieces that are windows
    (``window_share``) and of the inner walls' pieces that are glass (``glass_share``), in
    pieces of ``length`` m (module docstring). A beam meeting a pane returns from it with the
    laser's ``pane_return``."""

    window_share: float = 0.3
    glass_share: float = 0.05
    length: float = 1.5

    def __post_init__(self) -> None:
        for name in ("window_share", "glass_share"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise MapValueError(f"pane {name} must lie in [0, 1], got {v}")
        if not (math.isfinite(self.length) and self.length > 0):
            raise MapValueError(f"pane length must be a finite number > 0 (m), got {self.length}")


def object_footprints(shape: tuple[int, int], resolution: float, origin: tuple[float, float, float],
                      objects: list[ObjectInstance] | tuple[ObjectInstance, ...]) -> np.ndarray:
    """Boolean ``(row, col)`` mask of the objects' footprints on a grid of ``shape``: each a box of
    ``size[0]`` (across its yaw) by ``size[1]`` (along its yaw) metres centred at its pose
    (objects without a size: 0.3 m)."""
    mask = np.zeros(shape, np.uint8)
    h = shape[0]
    ox, oy = origin[0], origin[1]
    polys = []
    for o in objects:
        length = o.size[0] if o.size[0] > 0 else 0.3
        width = o.size[1] if o.size[1] > 0 else 0.3
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        across, along = np.array([-s, c]) * length / 2.0, np.array([c, s]) * width / 2.0
        centre = np.array([o.x, o.y])
        corners = np.array([centre + a * across + b * along for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        u = (corners[:, 0] - ox) / resolution - 0.5
        v = h - (corners[:, 1] - oy) / resolution - 0.5
        polys.append(np.rint(np.column_stack([u, v]) * 16).astype(np.int32))
    if polys:
        cv2.fillPoly(mask, polys, 1, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool)


_FREE_CELL, _WALL_CELL, _PANE_CELL, _EDGE_CELL = 0, 1, 2, 3


def _outside(grid: OccupancyGrid) -> np.ndarray:
    """The unknown cells joined to the grid's edge: outside the building (not the unknown slivers
    the importer leaves between two rooms' polygons)."""
    unknown = np.pad(grid.unknown, 1, constant_values=True).astype(np.uint8)
    _n, comp = cv2.connectedComponents(unknown, connectivity=4, ltype=cv2.CV_32S)
    comp = np.asarray(comp, np.int32)
    return (comp == comp[0, 0])[1:-1, 1:-1]


@dataclass(frozen=True, eq=False)
class World:
    """What the laser sees: ``obstacle`` and ``pane`` cells (``(row, col)`` bool; panes are
    obstacles a beam may pass), ``resolution`` (m) and ``origin`` (map-frame x, y of the
    lower-left corner of the grid; no yaw). ``kind`` and ``step`` are the ray caster's padded
    copies (a one-cell frame of edge cells round the grid; the step a beam may take from each
    cell, in cells: its clearance less :data:`_SAFE`, at least :data:`_FINE`)."""

    obstacle: np.ndarray
    pane: np.ndarray
    resolution: float
    origin: tuple[float, float]
    kind: np.ndarray = field(repr=False)
    step: np.ndarray = field(repr=False)

    @classmethod
    def from_grid(cls, grid: OccupancyGrid, *, objects: list[ObjectInstance] | tuple[ObjectInstance, ...] = (),
                  panes: PaneModel | None = None, seed: int = 0) -> World:
        """The world of a rasterised floor ``grid`` (its occupied cells are walls; unknown cells
        are outside the building: nothing there), with ``objects`` as obstacles and glass
        ``panes`` drawn with ``seed`` (module docstring)."""
        if grid.origin[2] != 0.0:
            raise MapValueError("a world grid must be axis-aligned (origin yaw 0)")
        walls = grid.occupied
        obstacle = walls | object_footprints(grid.shape, grid.resolution, grid.origin, list(objects))
        pane = np.zeros(grid.shape, bool)
        panes = panes or PaneModel(0.0, 0.0)
        if panes.window_share > 0 or panes.glass_share > 0:
            outer = walls & (cv2.dilate(_outside(grid).astype(np.uint8), np.ones((5, 5), np.uint8)) > 0)
            block = max(1, round(panes.length / grid.resolution))
            rows, cols = np.indices(grid.shape)
            bid = (rows // block) * (-(-grid.shape[1] // block)) + cols // block
            rng = np.random.default_rng([seed, 7])
            draw = rng.random((int(bid.max()) + 1, 2))
            pane = walls & np.where(outer, draw[bid, 0] < panes.window_share, draw[bid, 1] < panes.glass_share)
        kind = np.full((grid.shape[0] + 2, grid.shape[1] + 2), _EDGE_CELL, np.uint8)
        kind[1:-1, 1:-1] = np.where(pane, _PANE_CELL, np.where(obstacle, _WALL_CELL, _FREE_CELL))
        clearance = cv2.distanceTransform((kind == _FREE_CELL).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        step = np.maximum(clearance - _SAFE, _FINE).astype(np.float32)
        return cls(obstacle, pane, float(grid.resolution), (float(grid.origin[0]), float(grid.origin[1])), kind, step)

    def cast(self, origins: np.ndarray, angles: np.ndarray, max_range: float, *, pane_return: float = 1.0,
             rng: np.random.Generator | None = None, chunk: int = 500_000) -> np.ndarray:
        """Ranges (m) of beams from ``origins`` (``(N, 2)``, map frame) at ``angles`` (``(N, B)``
        rad, map frame) to the first obstacle cell: ``inf`` for no obstacle within ``max_range``
        (or when the beam leaves the grid). A beam meeting a pane returns from it with
        probability ``pane_return`` (drawn from ``rng``), else passes it. Accurate to about
        1/30 cell."""
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
        angles = np.asarray(angles, dtype=np.float64).reshape(len(origins), -1)
        rng = rng or np.random.default_rng(0)
        n, b = angles.shape
        res = self.resolution
        # padded cell coordinates: u right, v up, cell (row, col) covers u in [col, col + 1)
        u0 = np.repeat((origins[:, 0] - self.origin[0]) / res + 1.0, b)
        v0 = np.repeat((origins[:, 1] - self.origin[1]) / res + 1.0, b)
        du, dv = np.cos(angles).ravel(), np.sin(angles).ravel()
        out = np.full(n * b, np.inf)
        for lo in range(0, n * b, chunk):
            sl = slice(lo, min(lo + chunk, n * b))
            out[sl] = self._march(u0[sl], v0[sl], du[sl], dv[sl], max_range / res, pane_return, rng) * res
        return out.reshape(n, b)

    def _cell(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Flat index into the padded arrays of the cells holding points ``(u, v)`` (clipped)."""
        h, w = self.kind.shape
        c = np.clip(u.astype(np.int64), 0, w - 1)
        r = np.clip(h - 1 - v.astype(np.int64), 0, h - 1)
        return r * w + c

    def _march(self, u0: np.ndarray, v0: np.ndarray, du: np.ndarray, dv: np.ndarray, tmax: float,
               pane_return: float, rng: np.random.Generator) -> np.ndarray:
        """Distances (cells, ``inf`` = none) along rays from ``(u0, v0)`` (padded cells, v up)
        in directions ``(du, dv)``."""
        kind, step = self.kind.ravel(), self.step.ravel()
        m = len(u0)
        result = np.full(m, np.inf)
        idx = np.arange(m)
        u, v, du, dv = u0.copy(), v0.copy(), du.copy(), dv.copy()
        t = np.zeros(m)
        last = np.zeros(m)  # the last step's length
        passing = np.zeros(m, bool)  # inside a pane the beam passes
        while len(idx):
            cell = self._cell(u, v)
            k = kind[cell]
            stop = k == _EDGE_CELL
            if _PANE_CELL in k:
                pn = k == _PANE_CELL
                passing &= pn
                meet = np.flatnonzero(pn & ~passing)
                if len(meet):
                    passing[meet[rng.random(len(meet)) >= pane_return]] = True
                hit = ((k == _WALL_CELL) | pn) & ~passing
            else:
                passing[:] = False
                hit = k == _WALL_CELL
            if hit.any():
                j = np.flatnonzero(hit)
                result[idx[j]] = self._refine(u0[idx[j]], v0[idx[j]], du[j], dv[j], t[j] - last[j], t[j])
                stop |= hit
            s = np.where(passing, _FINE, step[cell])
            t += s
            stop |= t > tmax
            if stop.any():
                keep = np.flatnonzero(~stop)
                idx, passing = idx[keep], passing[keep]
                u, v, du, dv, t, s = u[keep], v[keep], du[keep], dv[keep], t[keep], s[keep]
            last = s
            u += s * du
            v += s * dv
        return result

    def _refine(self, u0: np.ndarray, v0: np.ndarray, du: np.ndarray, dv: np.ndarray, lo: np.ndarray,
                hi: np.ndarray) -> np.ndarray:
        """Bisection between a free distance ``lo`` and an obstacle distance ``hi`` (cells)."""
        kind = self.kind.ravel()
        for _ in range(3):
            mid = 0.5 * (lo + hi)
            occ = kind[self._cell(u0 + mid * du, v0 + mid * dv)] != _FREE_CELL
            hi = np.where(occ, mid, hi)
            lo = np.where(occ, lo, mid)
        return hi


@dataclass(frozen=True, eq=False)
class Tour:
    """A simulated run: ``recording`` (scans with odometry in a frame starting at (0, 0, 0)),
    ``truth`` and ``odometry`` ``(N, 3)`` base poses per scan (floor frame; odometry frame),
    ``first_pose`` (the floor-frame pose of the log's map frame), the rooms visited and
    skipped, and the settings."""

    recording: Recording
    truth: np.ndarray
    odometry: np.ndarray
    rooms_visited: list[int]
    rooms_skipped: list[int]
    settings: dict

    @property
    def first_pose(self) -> np.ndarray:
        return self.truth[0]

    @property
    def length(self) -> float:
        """Metres driven."""
        d = np.diff(self.truth[:, :2], axis=0)
        return float(np.hypot(d[:, 0], d[:, 1]).sum())


def clear_doorways(objects: list[ObjectInstance] | tuple[ObjectInstance, ...], smap: SemanticMap, *,
                   margin: float = 0.5) -> list[ObjectInstance]:
    """``objects`` without those that would stand in a doorway of ``smap``: an object whose disc
    (half its footprint's diagonal) comes within ``margin`` m of a door's opening (a disc of
    half the door's width round its centre) is left out. Doorways are kept clear in a building
    the robot can tour."""
    doors = [(d.center[0], d.center[1], d.width / 2.0) for d in smap.doors.values()]
    out = []
    for o in objects:
        r = math.hypot(o.size[0], o.size[1]) / 2.0
        if all(math.hypot(o.x - x, o.y - y) > r + half + margin for x, y, half in doors):
            out.append(o)
    return out


def tour_map(smap: SemanticMap, objects: list[ObjectInstance] | tuple[ObjectInstance, ...] = ()) -> SemanticMap:
    """``smap`` with ``objects``' footprints drawn into its grid as obstacles and no object layer
    (the map a tour is planned on: the robot drives round the furniture), with its graph."""
    from ..graph import build_graph

    grid = smap.grid
    if objects:
        data = np.array(grid.data)
        data[object_footprints(grid.shape, grid.resolution, grid.origin, list(objects))] = OCCUPIED
        grid = grid.with_data(data)
    return build_graph(replace(smap, grid=grid, objects={}, edges=[], warnings=list(smap.warnings)))


def simulate_tour(smap: SemanticMap, *, objects: list[ObjectInstance] | tuple[ObjectInstance, ...] = (),
                  laser: LaserModel | None = None, noise: OdometryNoise | None = None,
                  route: RouteModel | None = None, panes: PaneModel | None = None, seed: int = 0,
                  planner: SemanticPlanner | None = None) -> Tour:
    """Tour ``smap`` (a floor plan's map; ``objects`` as obstacles) and log it (module docstring).

    ``route`` defaults to 0.5 m/s, 5 scans a second, no turn on the spot at each room (a full
    circle laser sees round itself); ``planner`` (on :func:`tour_map` of ``smap`` and
    ``objects``) is built when not given. ``seed`` draws the panes, the beams and the odometry.
    """
    from ..planning import SemanticPlanner

    laser = laser or LaserModel()
    noise = noise if noise is not None else OdometryNoise.level(0.02, 1.0)
    route = route or RouteModel(speed=0.5, rate=5.0, look_around=not laser.full_circle)
    if planner is None:
        planner = SemanticPlanner(tour_map(smap, objects))
    world = World.from_grid(smap.grid, objects=objects, panes=panes or PaneModel(), seed=seed)
    poses, visited, _ = plan_route(planner, route)
    skipped = sorted(set(smap.rooms) - set(visited))  # unreachable, or in another part of the floor
    times = np.array([p.time for p in poses])
    truth = np.array([(p.x, p.y, p.yaw) for p in poses])
    odo = noisy_odometry(truth, noise, seed)
    odo = between(odo[0], odo)  # the robot's odometry frame starts at its first pose
    offset = np.asarray(laser.offset, dtype=np.float64)
    mount = (float(offset[0]), float(offset[1]), float(offset[2]))
    sensor = compose(truth, offset)
    rng = np.random.default_rng([seed, 11])
    angles = sensor[:, 2:3] + laser.angles[None, :]
    ranges = world.cast(sensor[:, :2], angles, laser.max_range, pane_return=laser.pane_return, rng=rng)
    hit = np.isfinite(ranges)
    noisy = ranges + rng.normal(0.0, laser.range_noise, ranges.shape) if laser.range_noise > 0 else ranges
    noisy = np.where(hit, np.maximum(noisy, 0.01), laser.max_range)
    noisy[rng.random(ranges.shape) < laser.dropout] = laser.max_range
    noisy[noisy >= laser.max_range] = laser.max_range  # no return: the range limit, as loggers write it
    scans = tuple(LaserScan(float(t), np.round(r, 3), laser.angle_min, laser.step, 0.0, laser.max_range,
                            (float(o[0]), float(o[1]), float(o[2])), mount, f"tour:{k}")
                  for k, (t, r, o) in enumerate(zip(times, noisy, odo, strict=True)))
    settings = {"seed": seed, "laser": vars(laser), "noise": vars(noise), "route": vars(route),
                "panes": vars(panes or PaneModel()), "objects": len(objects)}
    return Tour(Recording(scans, (), (), "tour"), truth, odo, visited, skipped, settings)


# --- scoring a map built from the log ------------------------------------------------------------
@dataclass(frozen=True)
class TourScore:
    """A map built from a tour, scored against the floor.

    ``warped``: the map's rooms on the floor's free cells (cells the map has in no room count
    as missed); ``laid``: the same labels grown over the floor's free space through free cells
    (each free cell takes the nearest room), as the room benchmark's prediction covers the
    plan. ``doors_drawn`` the floor's doors between two ground-truth rooms, ``doors_found``
    those with a door of the map within ``tolerance`` m; ``doors`` the map's doors,
    ``doors_false`` those with no drawn door within ``tolerance`` m, ``doors_mid_room`` those
    of them standing at least ``mid_room`` m inside one ground-truth room.
    """

    warped: Score
    laid: Score
    doors_drawn: int
    doors_found: int
    doors: int
    doors_false: int
    doors_mid_room: int
    coverage: float  # share of the ground truth's cells the map has in a room


def map_to_floor(built: OccupancyGrid, labels: np.ndarray, floor: OccupancyGrid,
                 first_pose: np.ndarray) -> np.ndarray:
    """``labels`` (``(row, col)`` of ``built``, whose map frame is the floor-frame pose
    ``first_pose``) sampled at the centres of ``floor``'s cells (0 outside ``built``)."""
    rows, cols = np.indices(floor.shape)
    x, y = floor.cell_to_world(rows.ravel(), cols.ravel())
    pts = compose(inverse(np.asarray(first_pose, dtype=np.float64))[None, :],
                  np.column_stack([x, y, np.zeros_like(x)]))
    r, c = built.world_to_cell(pts[:, 0], pts[:, 1])
    ok = built.in_bounds(r, c)
    out = np.zeros(floor.data.size, np.int64)
    out[ok] = np.asarray(labels)[r[ok], c[ok]]
    return out.reshape(floor.shape)


def score_map(floor: SemanticMap, built: SemanticMap, first_pose: np.ndarray, *,
              objects: list[ObjectInstance] | tuple[ObjectInstance, ...] = (), rooms: list[int] | None = None,
              tolerance: float = 0.5, mid_room: float = 1.0) -> TourScore:
    """Score ``built`` (rooms and doors of a map made from a tour of ``floor``; its map frame is
    the floor-frame pose ``first_pose``) against ``floor``'s rooms and doors (class docstring).

    The ground truth is :func:`~intellimove.evaluation.rooms.importer_truth` of ``floor`` on the
    cells the robot could see as free (``objects``' footprints left out). With ``rooms`` (the
    importer rooms the tour visited) a ground-truth room none of whose parts was visited is left
    out, with its doors and the map's cells and doors on it.
    """
    from ..rooms import grow

    truth_all = importer_truth(floor)
    n_truth = int(truth_all.max(initial=0)) + 1
    lab = floor.room_labels.astype(np.int64)
    sel = truth_all > 0
    pairs = np.bincount(lab[sel] * n_truth + truth_all[sel], minlength=(int(lab.max()) + 1) * n_truth)
    group_of = pairs.reshape(int(lab.max()) + 1, n_truth).argmax(axis=1)  # each importer room's truth room
    group = {rid: int(group_of[rid]) if rid < len(group_of) else 0 for rid in floor.rooms}
    counted_groups = np.ones(n_truth, bool)
    if rooms is not None:
        counted_groups[:] = False
        counted_groups[[group[r] for r in rooms if r in group]] = True
    counted_groups[0] = False
    world_free = floor.grid.free
    if objects:
        world_free = world_free & ~object_footprints(floor.grid.shape, floor.grid.resolution, floor.grid.origin,
                                                     list(objects))
    excluded = (truth_all > 0) & ~counted_groups[truth_all]
    truth = np.where(world_free & ~excluded, truth_all, 0)
    pred = map_to_floor(built.grid, built.room_labels, floor.grid, first_pose)
    pred = np.where(world_free, pred, 0)
    counted = truth > 0
    warped = score(np.where(counted, pred, 0), truth)
    laid_labels = grow(pred.astype(np.int32), world_free)
    laid = score(np.where(counted, laid_labels, 0), truth)
    coverage = float((counted & (pred > 0)).sum()) / max(int(counted.sum()), 1)
    # doors drawn: between two different counted ground-truth rooms (an opening joins one room)
    drawn = np.array([d.center for d in floor.doors.values() if d.kind is DoorKind.DOOR
                      and group.get(d.rooms[0], 0) != group.get(d.rooms[1], 0)
                      and counted_groups[group.get(d.rooms[0], 0)] and counted_groups[group.get(d.rooms[1], 0)]],
                     dtype=np.float64).reshape(-1, 2)
    mine_b = np.array([d.center for d in built.doors.values()], dtype=np.float64).reshape(-1, 2)
    mine = compose(np.asarray(first_pose, np.float64)[None, :],
                   np.column_stack([mine_b, np.zeros(len(mine_b))]))[:, :2] if len(mine_b) else mine_b
    if len(mine):  # the map's doors on a room left out do not count
        r, c = floor.grid.world_to_cell(mine[:, 0], mine[:, 1])
        ok = floor.grid.in_bounds(r, c)
        out = np.zeros(len(mine), bool)
        out[ok] = excluded[r[ok], c[ok]]
        mine = mine[~out]
    if len(drawn) and len(mine):
        dist = np.hypot(drawn[:, None, 0] - mine[None, :, 0], drawn[:, None, 1] - mine[None, :, 1])
        found = int((dist.min(axis=1) <= tolerance).sum())
        false = dist.min(axis=0) > tolerance
    else:
        found, false = 0, np.ones(len(mine), bool)
    # a false door stands in the middle of a room when the room holds it at least mid_room m deep
    mid = 0
    if false.any():
        r, c = floor.grid.world_to_cell(mine[false, 0], mine[false, 1])
        ok = floor.grid.in_bounds(r, c)
        depth: dict[int, np.ndarray] = {}
        for rr, cc in zip(r[ok].tolist(), c[ok].tolist(), strict=True):
            g = int(truth_all[rr, cc])
            if g == 0:
                continue
            if g not in depth:
                depth[g] = distance_to_zero(truth_all == g) * floor.grid.resolution
            mid += int(depth[g][rr, cc] >= mid_room)
    return TourScore(warped, laid, len(drawn), found, len(mine), int(false.sum()), mid, coverage)
