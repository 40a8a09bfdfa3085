"""Room segmentation of occupancy grids, and the doors between the rooms found.

:func:`segment_rooms` is the one entry point; ``method`` picks the algorithm, each in its own
module with the same signature ``segment(free, resolution, **params) -> labels``:

* ``morphological`` — erode until parts fall apart (:mod:`.morphological`);
* ``distance`` — the best single threshold of the clearance map (:mod:`.distance`);
* ``voronoi`` — critical points on the free-space skeleton (:mod:`.voronoi`);
* ``constriction`` — ours: clearance basins merged unless a door-like constriction
  separates them, furniture-aware (:mod:`.constriction`).

Before the method, the raw-map stage (:mod:`.raw`, on by default for ``constriction``, optional
for the others) fills noise specks and takes the exterior — free space seen through windows and
doors, outside the building — out of the rooms. All parameters are metres or square metres,
so they carry across resolutions. See ``docs/rooms.md``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.errors import MapValueError
from ..core.grid import MAX_CELLS as GRID_MAX_CELLS
from ..core.grid import OccupancyGrid
from ..core.semantic_map import Door, Room, SemanticMap
from . import constriction, distance, morphological, raw, voronoi
from ._common import clearance, grow, relabel
from .doors import find_doors
from .stable import keep_ids, previous_offset, translation_offset

#: Method name -> segmentation function ``(free, resolution, **params) -> int32 labels``.
METHODS: dict[str, Callable[..., np.ndarray]] = {
    "morphological": morphological.segment,
    "distance": distance.segment,
    "voronoi": voronoi.segment,
    "constriction": constriction.segment,
}
DEFAULT_METHOD = "constriction"
#: Methods that run the raw-map stage (:mod:`.raw`) unless told otherwise.
PREPARED_BY_DEFAULT = frozenset({"constriction"})
#: Largest grid segmented (cells): the project's one grid limit (50 M cells); the methods keep
#: ~20 bytes of working arrays per cell and ``build`` adds the navigation graph.
MAX_CELLS = GRID_MAX_CELLS
#: Coarsest resolution (m/cell) at which doors (>= ~0.7 m) still span a few cells.
MAX_RESOLUTION = 0.2


@dataclass(frozen=True, eq=False)
class RoomSegmentation:
    """The result of :func:`segment_rooms`.

    ``labels`` is a ``uint16`` ``(row, col)`` image of the grid's shape: the room id of each
    cell, 1..``n_rooms``, 0 = not a room (obstacles, unknown cells, isolated free specks).
    ``doors`` join adjacent rooms (map frame, metres). ``params`` are the parameters used
    (defaults included); ``seconds`` is the time taken. ``exterior`` is the boolean ``(row,
    col)`` mask of free cells found outside the building (label 0, no room, no door), or
    ``None`` when the raw-map stage did not run.
    """

    labels: np.ndarray
    doors: tuple[Door, ...]
    method: str
    params: dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0
    exterior: np.ndarray | None = None

    def exterior_area(self, resolution: float) -> float:
        """Area (m²) of the free space found outside the building (0 when none or not looked for)."""
        return 0.0 if self.exterior is None else float(self.exterior.sum()) * resolution**2

    @property
    def n_rooms(self) -> int:
        """The number of rooms (ids are 1..N, or with gaps when kept from a previous map)."""
        return int(np.count_nonzero(np.bincount(self.labels.ravel())[1:]))

    def areas(self, resolution: float) -> np.ndarray:
        """Area (m²) of rooms 1..max id as an array indexed by ``id - 1`` (0 for unused ids)."""
        return np.bincount(self.labels.ravel(), minlength=int(self.labels.max(initial=0)) + 1)[1:] * resolution**2


def method_parameters(method: str) -> dict[str, float]:
    """The parameters of ``method`` and their defaults (metres, square metres or factors)."""
    import inspect

    if method not in METHODS:
        raise MapValueError(f"unknown segmentation method {method!r}; expected one of {', '.join(METHODS)}")
    sig = inspect.signature(METHODS[method])
    return {k: p.default for k, p in sig.parameters.items() if k not in ("free", "resolution")}


def _check(grid: OccupancyGrid, method: str, params: dict[str, Any],
           source: str | None = None) -> Callable[..., np.ndarray]:
    if method not in METHODS:
        raise MapValueError(f"unknown segmentation method {method!r}; expected one of {', '.join(METHODS)}")
    at = f"{source}: " if source else ""
    if grid.data.size > MAX_CELLS:
        gb = grid.data.size * 20 / 1e9
        raise MapValueError(
            f"{at}grid of {grid.height} x {grid.width} cells is too large to segment (> {MAX_CELLS:,} cells, "
            f"~{gb:.0f} GB of working memory); use a coarser resolution than {grid.resolution} m")
    if grid.resolution > MAX_RESOLUTION:
        raise MapValueError(f"{at}resolution {grid.resolution} m/cell is too coarse for room segmentation "
                            f"(doors would span less than 4 cells); need <= {MAX_RESOLUTION} m/cell")
    fn = METHODS[method]
    allowed = set(method_parameters(method))
    for key, value in params.items():
        if key not in allowed:
            raise MapValueError(f"method {method!r} has no parameter {key!r}; expected one of "
                                f"{', '.join(sorted(allowed))}")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
            raise MapValueError(f"parameter {key!r} must be a finite number >= 0, got {value!r}")
    return fn


def segment_rooms(grid: OccupancyGrid, method: str = DEFAULT_METHOD, *, source: str | None = None,
                  prepare: bool | None = None, prepare_params: dict[str, float] | None = None,
                  previous: np.ndarray | None = None, previous_grid: OccupancyGrid | None = None,
                  previous_offset: tuple[int, int] | None = None, **params: float) -> RoomSegmentation:
    """Segment the free space of ``grid`` into rooms and find the doors between them.

    Parameters
    ----------
    grid : OccupancyGrid
        Free cells are those known and below the obstacle threshold; unknown cells are not
        free. Only free cells are labelled.
    method : str
        One of :data:`METHODS` (default ``constriction``).
    source : str, optional
        The file the grid came from, named in the errors about its size and resolution.
    prepare : bool, optional
        Run the raw-map stage (:func:`.raw.prepare`: noise specks filled, exterior free space
        left out as label 0 and returned as ``exterior``); default: on for the methods in
        :data:`PREPARED_BY_DEFAULT`.
    prepare_params : dict, optional
        Parameters of that stage (:data:`.raw.DEFAULTS`, metres / m² / fractions).
    previous : (h, w) int array, optional
        The room ids of an earlier segmentation of the same map (a smaller map of an
        exploration in progress): rooms that overlap a previous room keep its id, new rooms
        get fresh ids (:func:`.stable.keep_ids`), so ids may then have gaps.
    previous_grid : OccupancyGrid, optional
        The grid ``previous`` belongs to, to align the two through the map frame; without it
        the shift that best lays the previous rooms onto this grid's free cells is used
        (:func:`.stable.previous_offset`: FFT cross-correlation, so a map that grew to the left
        or downwards is aligned; ties go to the shared bottom-left cell).
    previous_offset : (row, col), optional
        The previous image's cell (0, 0) in this grid's cells, when known (overrides both).
    **params
        The method's parameters, in metres / square metres (see ``docs/rooms.md``).

    Returns
    -------
    RoomSegmentation
        Every free cell is in a room, except isolated free specks of at most
        ``speck_area`` (0.25 m²). A map with no free cell gives no room; a map that is one
        room gives one label and no door.

    Examples
    --------
    >>> data = np.full((12, 25), 100, np.int8)
    >>> data[1:11, 1:12] = 0; data[1:11, 13:24] = 0; data[4:9, 12] = 0   # two rooms, a 0.5 m door
    >>> seg = segment_rooms(OccupancyGrid(data, 0.1), "constriction")
    >>> seg.n_rooms, len(seg.doors), seg.doors[0].rooms
    (2, 1, (1, 2))
    """
    fn = _check(grid, method, params, source)
    pp = dict(raw.DEFAULTS)
    for key, value in (prepare_params or {}).items():
        if key not in pp:
            raise MapValueError(f"the raw-map stage has no parameter {key!r}; expected one of {', '.join(pp)}")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
            raise MapValueError(f"raw-map parameter {key!r} must be a finite number >= 0, got {value!r}")
        pp[key] = float(value)
    use_prepare = method in PREPARED_BY_DEFAULT if prepare is None else bool(prepare)
    t0 = time.perf_counter()
    free = grid.free
    exterior: np.ndarray | None = None
    if not free.any():
        labels = np.zeros(grid.shape, np.int32)
    elif use_prepare:
        after = ("join", "wide_contact")  # the repairs after the segmentation
        prep = raw.prepare(free, grid.resolution, grid.unknown, **{k: v for k, v in pp.items() if k not in after})
        exterior = prep.exterior
        labels = fn(prep.space, grid.resolution, **params) if prep.space.any() else np.zeros(grid.shape, np.int32)
        if prep.raw:
            labels = raw.join_passages(labels, prep.space, grid.resolution, pp["join"])
        inside = free & ~exterior
        if (inside & ~prep.space & (labels == 0)).any():  # free cells under closed wall gaps
            labels = grow(labels, inside)
        labels = relabel(np.where(inside, labels, 0))
        if prep.raw:
            labels = raw.join_wide_contacts(labels, ~free & ~grid.unknown, grid.resolution, pp["wide_contact"])
    else:
        labels = fn(free, grid.resolution, **params)
    if int(labels.max(initial=0)) > 65535:
        raise MapValueError(f"{int(labels.max())} segments found; room ids must fit in 16 bits")
    labels16 = labels.astype(np.uint16)
    if previous is not None:
        labels16 = keep_ids(labels16, previous, grid=grid if previous_grid is not None else None,
                            previous_grid=previous_grid, offset=previous_offset, free=free)
    doors = tuple(find_doors(labels16, grid))
    used: dict[str, Any] = {**method_parameters(method), **params}
    if use_prepare:
        used["prepare"] = pp
    return RoomSegmentation(labels16, doors, method, used, time.perf_counter() - t0, exterior)


def room_anchor_area(grid: OccupancyGrid, inside: np.ndarray,
                     offset: tuple[int, int] = (0, 0)) -> tuple[tuple[float, float], float]:
    """``(anchor, area)`` of a room whose cells are ``inside`` (a boolean window of the grid
    whose top-left cell is ``offset`` = (row, col)): the anchor is the centre of its cell
    farthest from the room's border (map frame, m, rounded to 0.1 mm), the area its cells in
    m² (rounded to 0.001 m²)."""
    dist = clearance(inside)
    r, c = np.unravel_index(int(np.argmax(dist)), dist.shape)
    x, y = grid.cell_to_world(r + offset[0], c + offset[1])
    return (round(float(x), 4), round(float(y), 4)), round(float(inside.sum()) * grid.resolution**2, 3)


def room_layer(grid: OccupancyGrid, seg: RoomSegmentation, *, robot_radius: float = 0.2,
               provenance: dict[str, Any] | None = None) -> SemanticMap:
    """A :class:`SemanticMap` (no objects, no graph edges yet) of ``grid`` and its segmentation.

    Room ``k`` is label ``k``: named ``"room k"``, category ``"room"`` (nothing in a bare
    grid tells a kitchen from an office), ``area`` = its cells in m², ``anchor`` = the centre
    of its cell farthest from the room's border (map frame, metres), so the anchor stands
    well inside the room on a free cell. Doors are ``seg.doors``.
    """
    from scipy import ndimage

    if seg.labels.shape != grid.shape:
        raise MapValueError(f"segmentation has shape {seg.labels.shape} but the grid has {grid.shape}")
    labels = seg.labels
    rooms: dict[int, Room] = {}
    for rid, box in enumerate(ndimage.find_objects(labels.astype(np.int32)), start=1):
        if box is None:
            continue
        anchor, area = room_anchor_area(grid, labels[box] == rid, (box[0].start, box[1].start))
        rooms[rid] = Room(id=rid, name=f"room {rid}", category="room", anchor=anchor, area=area)
    doors = {d.id: d for d in seg.doors}
    prov = {"importer": "segment_rooms", "method": seg.method, "params": dict(seg.params),
            "resolution": grid.resolution, **(provenance or {})}
    return SemanticMap(grid, labels, rooms, doors, robot_radius=robot_radius, provenance=prov)


__all__ = ["DEFAULT_METHOD", "METHODS", "PREPARED_BY_DEFAULT", "RoomSegmentation", "clearance", "find_doors", "grow",
           "keep_ids", "method_parameters", "previous_offset", "relabel", "room_anchor_area", "room_layer",
           "segment_rooms", "translation_offset"]
