"""End-to-end pipelines that read inputs, run the stages and return a semantic map.

Each reads like its table of contents; the stages themselves live in their modules.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .core.building import Building
from .core.errors import MapValueError
from .core.grid import DEFAULT_RESOLUTION, OccupancyGrid
from .core.recording import Recording, Trajectory
from .core.semantic_map import DEFAULT_ROBOT_RADIUS, ObjectInstance, SemanticMap
from .graph import build_graph
from .importers.building import BuildingLayers, read_building_layers
from .importers.dsg import DEFAULT_SLICE_HEIGHT, DsgReport, import_dsg_file
from .importers.floorplan import FloorplanReport
from .importers.house import HouseReport, import_house_file
from .importers.r2v import WallplanReport
from .importers.registry import FLOORPLAN_FORMATS, importer_for
from .io.mapserver import load_map
from .io.recording import read_recording
from .objects.furnish import furnish
from .rooms import DEFAULT_METHOD, room_layer, segment_rooms
from .slam.occupancy import OccupancyConfig, integrate_scans
from .slam.pose_graph import EdgeKind
from .slam.slam import SlamConfig, SlamStats, run_slam

if TYPE_CHECKING:
    from .evaluation.detections import Simulation
    from .io.detections import DetectionLog
    from .objects.mapper import MapEvent, MapperConfig
    from .places.rankers import RoomRanker



def floorplan_format(path: str | os.PathLike) -> str:
    """``"house"``, ``"r2v"`` or ``"xml"``: a Matterport3D house for the ``.house`` suffix or
    an ``ASCII 1.x`` first line; R2V when the content has R2V rows (or the suffix is ``.txt``
    and the content is not XML), else the office/school XML (see
    :func:`intellimove.importers.registry.importer_for`)."""
    return importer_for(path, formats=FLOORPLAN_FORMATS).format


def import_floorplan(
    path: str | os.PathLike,
    *,
    resolution: float = DEFAULT_RESOLUTION,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    furnished: bool = False,
    seed: int = 0,
    categorize: bool = True,
    pixels_per_metre: float | None = None,
) -> tuple[SemanticMap, FloorplanReport | WallplanReport]:
    """Floor plan (office/school XML, R2V text or Matterport3D ``.house``, told apart by
    content) -> semantic map with graph; also returns the importer's report
    (:class:`~intellimove.importers.house.HouseReport` for a house, a kind of
    :class:`~intellimove.importers.floorplan.FloorplanReport`).

    ``furnished`` adds synthetic furniture (``source="synthetic"``) placed with ``seed``.
    ``categorize`` gives rooms without a known category (``room``) one from
    :func:`intellimove.places.categorize_rooms`. ``pixels_per_metre`` overrides the scale
    estimated for R2V plans (the other formats have their own scale and ignore it).
    """
    importer = importer_for(path, formats=FLOORPLAN_FORMATS)
    if importer.format == "house" and furnished:
        raise MapValueError(f"{path}: a Matterport3D house has its real objects; --furnish is for floor plans")
    scale = {"pixels_per_metre": pixels_per_metre} if importer.format == "r2v" else {}
    result = importer(path, resolution=resolution, **scale)
    smap = _compose(result.map, categorize=categorize, robot_radius=robot_radius,
                    furniture_seed=seed if furnished else None)
    return smap, result.report


def import_house(
    path: str | os.PathLike,
    *,
    resolution: float = DEFAULT_RESOLUTION,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    level: int | None = None,
    categorize: bool = True,
) -> tuple[SemanticMap, HouseReport]:
    """Matterport3D ``.house`` -> semantic map with graph (see ``docs/interop.md`` and
    :mod:`intellimove.importers.house`); also returns the importer's report."""
    result = import_house_file(path, resolution=resolution, level=level)
    return _compose(result.map, categorize=categorize, robot_radius=robot_radius), result.report


def import_dsg(
    path: str | os.PathLike,
    *,
    resolution: float = DEFAULT_RESOLUTION,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    slice_height: float | None = None,
    floor_z: float | None = None,
    labels: dict[int, str] | None = None,
    categorize: bool = True,
) -> tuple[SemanticMap, DsgReport]:
    """Spark-DSG scene graph (Hydra; ``.json``, or ``.sparkdsg``/``.bson`` with the ``dsg``
    extra) -> semantic map with graph; also returns the :class:`~intellimove.importers.dsg.DsgReport`.
    Places become the metric layer cut at ``slice_height`` metres above the floor
    (``floor_z``, estimated when ``None``); see :mod:`intellimove.importers.dsg`."""
    result = import_dsg_file(path, resolution=resolution,
                             slice_height=DEFAULT_SLICE_HEIGHT if slice_height is None else slice_height,
                             floor_z=floor_z, labels=labels, robot_radius=robot_radius)
    return _compose(result.map, categorize=categorize, robot_radius=robot_radius), result.report


def _compose(smap: SemanticMap, *, categorize: bool, robot_radius: float,
             furniture_seed: int | None = None) -> SemanticMap:
    """An importer's layers (no graph) -> categories for rooms still ``room`` (when
    ``categorize``; names an RMF drawing gave its rooms stay) -> synthetic furniture placed
    with ``furniture_seed`` (when given) -> a robot of ``robot_radius`` metres -> the graph."""
    if categorize:
        smap = _categorize_unknown(smap)
    if furniture_seed is not None:
        smap = smap.with_objects(furnish(smap, seed=furniture_seed))
        smap.provenance = {**smap.provenance, "furniture": {"synthetic": True, "seed": furniture_seed}}
    return build_graph(replace(smap, robot_radius=robot_radius))


def _categorize_unknown(smap: SemanticMap) -> SemanticMap:
    """``smap`` with categories from :func:`intellimove.places.categorize_rooms` when any room
    is still ``room`` (unknown); unchanged otherwise."""
    if not any(r.category == "room" for r in smap.rooms.values()):
        return smap
    from .places.categorize import categorize_rooms

    named = [r.id for r in smap.rooms.values() if smap.provenance.get("importer") == "rmf" and r.source_id]
    return categorize_rooms(smap, keep_names=named)


def build_from_grid(
    grid: OccupancyGrid,
    *,
    method: str = DEFAULT_METHOD,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    params: dict[str, float] | None = None,
    provenance: dict | None = None,
    categorize: bool = True,
) -> SemanticMap:
    """Occupancy grid -> rooms and doors (``method``, see ``intellimove.rooms``) -> semantic
    map with its graph, weighted for a robot of ``robot_radius`` metres. ``categorize`` runs
    :func:`intellimove.places.categorize_rooms`: with no objects a room becomes ``corridor``
    when its shape says so, else keeps the generic ``room``, named ``room 3``, ``corridor 2``
    (see ``docs/places.md``); otherwise they stay ``room k`` with ``k`` their id."""
    method_params: dict[str, Any] = dict(params or {})  # the method's own parameters (metres)
    segmentation = segment_rooms(grid, method, source=(provenance or {}).get("source"), **method_params)
    smap = room_layer(grid, segmentation, robot_radius=robot_radius, provenance=provenance)
    if categorize:
        from .places.categorize import categorize_rooms

        smap = categorize_rooms(smap)
    return build_graph(smap, robot_radius=robot_radius)


def build_from_map(
    path: str | os.PathLike,
    *,
    method: str = DEFAULT_METHOD,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    params: dict[str, float] | None = None,
    categorize: bool = True,
) -> SemanticMap:
    """A map_server ``map.yaml`` (any SLAM's output) -> semantic map with rooms, doors and graph."""
    grid = load_map(path)
    return build_from_grid(grid, method=method, robot_radius=robot_radius, params=params,
                           provenance={"source": str(path)}, categorize=categorize)


def import_building(
    path: str | os.PathLike,
    *,
    resolution: float | None = None,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    categorize: bool = True,
) -> tuple[Building, BuildingLayers]:
    """An Open-RMF ``*.building.yaml`` or a building manifest -> :class:`~intellimove.core.building.Building`
    whose floors each have their graph for a robot of ``robot_radius`` metres (rooms still
    ``room`` categorised when ``categorize``); also returns what the importer read and reported
    (:class:`~intellimove.importers.building.BuildingLayers`). Floors read from bundles keep theirs.
    ``resolution`` (m/cell): default 0.1 for RMF levels, 0.05 for a manifest's floors."""
    layers = read_building_layers(path, resolution=resolution)
    floors = []
    for f in layers.floors:
        smap = f.map if f.map.edges else _compose(f.map, categorize=categorize, robot_radius=robot_radius)
        floors.append(replace(f, map=smap))
    building = Building(layers.name, floors, layers.connectors,
                        provenance={"source": str(path), "format": layers.format, "robot_radius": robot_radius},
                        warnings=[*layers.warnings, *layers.unpaired])
    return building, layers


def example_office_path() -> Path:
    """The floor-plan XML of the example office shipped with the package."""
    return Path(str(resources.files("intellimove") / "data" / "example_office" / "floor.xml"))


# ----------------------------------------------------------------------------- metric SLAM
@dataclass(frozen=True, eq=False)
class SlamResult:
    """What :func:`slam_recording` built.

    ``grid`` is the occupancy grid (map frame = odometry frame of the first scan),
    ``trajectory`` the base pose at every scan, ``loop_closures`` the pairs of map-frame
    positions ``((x_j, y_j), (x_k, y_k))`` joined by loop-closure edges, ``warnings`` what the
    reader noticed, ``stats`` counts and seconds per phase, ``config`` the parameters used.
    """

    grid: OccupancyGrid
    trajectory: Trajectory
    loop_closures: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    recording: Recording
    stats: SlamStats
    config: SlamConfig
    occupancy: OccupancyConfig
    seconds: float

    @property
    def warnings(self) -> tuple[str, ...]:
        return self.recording.warnings


def occupancy_grid(recording: Recording, trajectory: Trajectory, occupancy: OccupancyConfig | None = None, *,
                   trinary: bool = True) -> OccupancyGrid:
    """The occupancy grid of ``recording``'s scans taken at ``trajectory``'s base poses (map
    frame): ray casting (:func:`intellimove.slam.occupancy.integrate_scans`, its ``model``), as
    :func:`map_recording` makes it after SLAM."""
    occupancy = occupancy or OccupancyConfig()
    return integrate_scans(recording.scans, trajectory.poses, occupancy).to_grid(occupancy, trinary=trinary)


def map_recording(
    recording: Recording,
    *,
    config: SlamConfig | None = None,
    occupancy: OccupancyConfig | None = None,
    trinary: bool = True,
    progress: Callable[[str, int, int], None] | None = None,
) -> SlamResult:
    """Recording -> trajectory (graph SLAM) -> occupancy grid (log-odds ray casting).

    ``progress(stage, done, total)`` is called with stage ``"scans"`` while scans are matched,
    ``"refine"`` during the refinement pass and ``"grid"`` while scans are ray cast.
    ``trinary`` gives a free/occupied/unknown grid (like ``map_saver``) rather than
    probabilities.
    """
    config = config or SlamConfig()
    occupancy = occupancy or OccupancyConfig(max_range=config.max_range)
    t0 = time.perf_counter()
    slam, trajectory = run_slam(recording, config, progress=progress)
    if progress is not None:
        progress("grid", 0, 1)
    grid = occupancy_grid(recording, trajectory, occupancy, trinary=trinary)
    if progress is not None:
        progress("grid", 1, 1)
    poses = slam.graph.array
    links = tuple(((float(poses[e.i][0]), float(poses[e.i][1])), (float(poses[e.j][0]), float(poses[e.j][1])))
                  for e in slam.graph.edges if e.kind is EdgeKind.LOOP)
    return SlamResult(grid, trajectory, links, recording, slam.stats, config, occupancy, time.perf_counter() - t0)


def slam_recording(
    path: str | os.PathLike,
    *,
    config: SlamConfig | None = None,
    occupancy: OccupancyConfig | None = None,
    trinary: bool = True,
    scan_topic: str | None = None,
    odom_topic: str | None = None,
    base_frame: str | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> SlamResult:
    """CARMEN log or ROS bag at ``path`` -> :class:`SlamResult` (see :func:`map_recording`).

    The topic and frame options apply to bags (see :func:`intellimove.io.rosbag.read_bag`).
    """
    recording = read_recording(path, scan_topic=scan_topic, odom_topic=odom_topic, base_frame=base_frame)
    return map_recording(recording, config=config, occupancy=occupancy, trinary=trinary, progress=progress)


# ----------------------------------------------------------------------------- what the CLI verbs compose
# (the stages are imported inside the functions, like the optional stages above, so that
# importing the pipeline stays as cheap as it was)


def build_from_recording(
    path: str | os.PathLike,
    *,
    method: str = DEFAULT_METHOD,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    resolution: float = DEFAULT_RESOLUTION,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[SemanticMap, SlamResult]:
    """A recording (CARMEN log or ROS bag) -> graph SLAM with the default
    :class:`~intellimove.slam.slam.SlamConfig` -> occupancy grid of ``resolution`` metres
    (:func:`map_recording`, ``progress`` as there) -> semantic map (:func:`build_from_grid`)
    whose provenance names the recording and holds the SLAM statistics (the counts: the phases'
    wall-clock seconds are in ``result.stats``, not in the map, so a map is the same bytes every
    run)."""
    from dataclasses import asdict

    recording = read_recording(path)
    config = SlamConfig()
    result = map_recording(recording, config=config,
                           occupancy=OccupancyConfig(resolution=resolution, max_range=config.max_range),
                           progress=progress)
    smap = build_from_grid(result.grid, method=method, robot_radius=robot_radius,
                           provenance={"source": str(path),
                                       "slam": {k: v for k, v in asdict(result.stats).items() if k != "seconds"}})
    return smap, result


def rank_room_names(ranker: RoomRanker, label: str, names: Sequence[str]) -> list[tuple[str, float]]:
    """``names`` (room categories or names, e.g. ``"living room"``) ranked by ``ranker`` by how
    likely each holds an object ``label``, best first, as ``(name, score)``. Each name stands
    for a room of its category in the vocabulary (its lower case when the vocabulary lacks it).

    Raises :class:`~intellimove.core.errors.IntelliMoveError`, naming the closest known object
    names, when ``label`` names no object (only function words, only request verbs, a dangling
    relation: :func:`intellimove.planning.goals.why_names_nothing`) or ``ranker`` does not
    know it."""
    from .core.semantic_map import Room
    from .core.vocabulary import normalise_label
    from .planning.goals import object_label_error

    problem = object_label_error(label, ranker)
    if problem is not None:
        raise problem
    rooms = [Room(i + 1, n, normalise_label(n) or n.lower(), (0.0, 0.0), 1.0) for i, n in enumerate(names)]
    return [(names[r - 1], s) for r, s in ranker.rank(label, rooms)]


def write_simulation_truth(path: str | os.PathLike, sim: Simulation, *, detections: str | os.PathLike,
                           settings: dict[str, Any]) -> None:
    """Write what really happened in ``sim`` (whose detections went to ``detections``) as
    JSON, atomically: the format ``intellimove-simulation-truth`` version 1 with the
    simulation ``settings``, the rooms visited and skipped, the changes (frame, time in s,
    map-frame positions in m, rooms) and the objects at the end."""
    import json

    from .io.atomic import atomic_file

    doc = {"format": "intellimove-simulation-truth", "version": 1, "detections": str(detections),
           "settings": settings, "rooms_visited": sim.rooms_visited, "rooms_skipped": sim.rooms_skipped,
           "changes": [{"frame": c.frame, "time": c.time, "id": c.id, "label": c.label, "from": list(c.origin),
                        "to": None if c.target is None else list(c.target), "room_from": c.room_from,
                        "room_to": c.room_to} for c in sim.changes],
           "objects_after": [{"id": o.id, "label": o.label, "x": o.x, "y": o.y, "room": o.room}
                             for o in sim.truth_after.values()]}
    with atomic_file(path, "w") as handle:
        json.dump(doc, handle, indent=1)


@dataclass(frozen=True, eq=False)
class ObjectMapping:
    """What :func:`map_detections` did.

    ``map`` is the result (graph rebuilt, ``provenance["objects"]`` saying how it was made);
    ``before`` the object layer the run is compared with (empty for a fresh run), ``after``
    the one it left; ``events`` the changes as they happened; ``changes`` the comparison of
    ``after`` with ``before`` (:func:`intellimove.objects.mapper.summarise`); ``stats`` the
    mapper's counts; ``seconds`` the time the mapper ran (without the graph).
    """

    map: SemanticMap
    before: dict[str, ObjectInstance]
    after: dict[str, ObjectInstance]
    events: list[MapEvent]
    changes: dict[str, list[Any]]
    stats: dict[str, int]
    seconds: float


def map_detections(
    smap: SemanticMap,
    log: DetectionLog,
    *,
    config: MapperConfig | None = None,
    fresh: bool = False,
    progress: Callable[[int], None] | None = None,
) -> ObjectMapping:
    """Fuse the frames of ``log`` into the object layer of ``smap`` (from scratch when
    ``fresh``) with an :class:`~intellimove.objects.mapper.ObjectMapper`, then rebuild the
    graph. ``smap``'s own object layer is updated in place, as the mapper does;
    ``progress`` is called with the number of frames done."""
    from .objects.mapper import MapperConfig, ObjectMapper, summarise

    config = config or MapperConfig()
    before = {} if fresh else dict(smap.objects)
    t0 = time.perf_counter()
    mapper = ObjectMapper(smap, config=config, keep_objects=not fresh)
    events = mapper.run(log.frames, progress=progress)
    seconds = time.perf_counter() - t0
    after = dict(smap.objects)
    mapped = build_graph(smap)
    mapped.provenance = {**mapped.provenance, "objects": {
        "mapped_from": str(log.path), "frames": len(log.frames), "detections": log.n_detections,
        "skipped_lines": [e.line for e in log.skipped], "fresh": fresh,
        "config": {"p_detect": config.existence.p_detect, "min_hits": config.existence.min_hits,
                   "default_sigma": config.default_sigma, "min_confidence": config.min_confidence}}}
    return ObjectMapping(mapped, before, after, events, summarise(before, after, events), mapper.stats, seconds)
