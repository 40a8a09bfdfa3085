"""Floor-plan records: what the floor-plan readers (office/school XML, Matterport3D houses)
return and :func:`intellimove.importers.floorplan.rasterise_floorplan` turns into layers.
All coordinates are in the map frame (metres, x right, y up)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PlanSpace:
    """A space of a floor plan: its polygon in the map frame (metres, y up). ``category``,
    when given, is used instead of the category normalised from ``label``."""

    id: str
    label: str
    polygon: tuple[tuple[float, float], ...]
    kind: str = ""
    category: str | None = None


@dataclass(frozen=True)
class PlanPortal:
    """A passage between two spaces; ``point`` (map frame, m) is ``None`` when unknown;
    ``width`` (m), when given, replaces the rasteriser's ``door_width`` for this portal."""

    id: str
    spaces: tuple[str, str]
    point: tuple[float, float] | None
    implicit: bool = False
    width: float | None = None


@dataclass(frozen=True)
class FloorPlan:
    """A parsed floor plan in the map frame (metres, x right, y up)."""

    name: str
    building_type: str
    spaces: tuple[PlanSpace, ...]
    portals: tuple[PlanPortal, ...]
    metres_per_source_unit: float
    source: str = ""
    warnings: tuple[str, ...] = ()
