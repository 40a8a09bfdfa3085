"""End-to-end pipelines that read inputs, run the stages and return a semantic map.

Each reads like its table of contents; the stages themselves live in their modules.
"""

from __future__ import annotations

import os
from dataclasses import replace
from importlib import resources
from pathlib import Path

from .floorplan import FloorplanRaster, rasterise_floorplan
from .graph import build_graph
from .grid import OccupancyGrid
from .io.floorplan_xml import read_floorplan_xml
from .io.mapserver import load_map
from .objects.furnish import furnish
from .rooms import DEFAULT_METHOD, room_layer, segment_rooms
from .semantic_map import SemanticMap

DEFAULT_RESOLUTION = 0.05
DEFAULT_ROBOT_RADIUS = 0.2


def import_floorplan(
    path: str | os.PathLike,
    *,
    resolution: float = DEFAULT_RESOLUTION,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    furnished: bool = False,
    seed: int = 0,
) -> tuple[SemanticMap, FloorplanRaster]:
    """Floor-plan XML -> semantic map with graph; also returns the rasterisation report.

    ``furnished`` adds synthetic furniture (``source="synthetic"``) placed with ``seed``.
    """
    plan = read_floorplan_xml(path)
    raster = rasterise_floorplan(plan, resolution=resolution)
    smap = raster.map
    if furnished:
        smap = smap.with_objects(furnish(smap, seed=seed))
        smap.provenance = {**smap.provenance, "furniture": {"synthetic": True, "seed": seed}}
    smap = replace(smap, robot_radius=robot_radius)
    return build_graph(smap), raster


def build_from_grid(
    grid: OccupancyGrid,
    *,
    method: str = DEFAULT_METHOD,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    params: dict[str, float] | None = None,
    provenance: dict | None = None,
) -> SemanticMap:
    """Occupancy grid -> rooms and doors (``method``, see ``intellimove.rooms``) -> semantic
    map with its graph, weighted for a robot of ``robot_radius`` metres."""
    segmentation = segment_rooms(grid, method, **(params or {}))
    smap = room_layer(grid, segmentation, robot_radius=robot_radius, provenance=provenance)
    return build_graph(smap, robot_radius=robot_radius)


def build_from_map(
    path: str | os.PathLike,
    *,
    method: str = DEFAULT_METHOD,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    params: dict[str, float] | None = None,
) -> SemanticMap:
    """A map_server ``map.yaml`` (any SLAM's output) -> semantic map with rooms, doors and graph."""
    grid = load_map(path)
    return build_from_grid(grid, method=method, robot_radius=robot_radius, params=params,
                           provenance={"source": str(path)})


def example_office_path() -> Path:
    """The floor-plan XML of the example office shipped with the package."""
    return Path(str(resources.files("intellimove") / "data" / "example_office" / "floor.xml"))
