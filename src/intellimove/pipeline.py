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
from .io.floorplan_xml import read_floorplan_xml
from .objects.furnish import furnish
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


def example_office_path() -> Path:
    """The floor-plan XML of the example office shipped with the package."""
    return Path(str(resources.files("intellimove") / "data" / "example_office" / "floor.xml"))
