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
from .io.floorplan_r2v import looks_like_r2v, read_r2v
from .io.floorplan_xml import read_floorplan_xml
from .objects.furnish import furnish
from .semantic_map import SemanticMap
from .wallplan import WallplanReport, rasterise_wallplan

DEFAULT_RESOLUTION = 0.05
DEFAULT_ROBOT_RADIUS = 0.2


def floorplan_format(path: str | os.PathLike) -> str:
    """``"r2v"`` or ``"xml"``: R2V when the content has R2V rows (or the suffix is ``.txt``
    and the content is not XML), else the office/school XML."""
    p = Path(path)
    if looks_like_r2v(p):
        return "r2v"
    if p.suffix.lower() == ".txt" and p.is_file():
        with p.open("rb") as f:
            if not f.read(64).lstrip().startswith(b"<"):
                return "r2v"
    return "xml"


def import_floorplan(
    path: str | os.PathLike,
    *,
    resolution: float = DEFAULT_RESOLUTION,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    furnished: bool = False,
    seed: int = 0,
    categorize: bool = True,
    pixels_per_metre: float | None = None,
) -> tuple[SemanticMap, FloorplanRaster | WallplanReport]:
    """Floor plan (office/school XML or R2V text, told apart by content) -> semantic map with
    graph; also returns the rasterisation report.

    ``furnished`` adds synthetic furniture (``source="synthetic"``) placed with ``seed``.
    ``categorize`` gives rooms without a known category (``room``) one from
    :func:`intellimove.places.categorize_rooms`. ``pixels_per_metre`` overrides the scale
    estimated for R2V plans.
    """
    report: FloorplanRaster | WallplanReport
    if floorplan_format(path) == "r2v":
        smap, report = rasterise_wallplan(read_r2v(path, pixels_per_metre=pixels_per_metre),
                                          resolution=resolution)
    else:
        report = rasterise_floorplan(read_floorplan_xml(path), resolution=resolution)
        smap = report.map
    if categorize and any(r.category == "room" for r in smap.rooms.values()):
        from .places.categorise import categorize_rooms

        smap = categorize_rooms(smap)
    if furnished:
        smap = smap.with_objects(furnish(smap, seed=seed))
        smap.provenance = {**smap.provenance, "furniture": {"synthetic": True, "seed": seed}}
    smap = replace(smap, robot_radius=robot_radius)
    return build_graph(smap), report


def example_office_path() -> Path:
    """The floor-plan XML of the example office shipped with the package."""
    return Path(str(resources.files("intellimove") / "data" / "example_office" / "floor.xml"))
