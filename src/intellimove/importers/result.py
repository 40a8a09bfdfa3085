"""What every importer returns.

An importer turns one file format into the three layers of a :class:`SemanticMap` (metric,
rooms with doors, objects) and stops there: it never builds the navigation graph. The
pipeline composes the rest (categorise unknown rooms, furnish, robot radius, graph).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

from ..core.errors import MapValueError
from ..core.semantic_map import SemanticMap

ReportT = TypeVar("ReportT")


@dataclass(frozen=True, eq=False)
class ImportResult(Generic[ReportT]):
    """The layers one importer read from one file.

    ``map`` holds the metric, room and object layers (map frame, metres) and no graph edges;
    ``source`` is the file as the reader named it (also the provenance's ``source``),
    ``format`` the importer's format name (``"xml"``, ``"r2v"``, ``"house"``, ``"dsg"``),
    ``warnings`` what the importer noticed (the map's warnings when it was made) and
    ``report`` the format's own numbers (:class:`~intellimove.importers.floorplan.FloorplanReport`,
    :class:`~intellimove.importers.r2v.WallplanReport`,
    :class:`~intellimove.importers.house.HouseReport`, :class:`~intellimove.importers.dsg.DsgReport`).
    """

    map: SemanticMap
    source: str
    format: str
    report: ReportT
    warnings: tuple[str, ...]

    def __post_init__(self) -> None:
        if self.map.edges:
            raise MapValueError(f"{self.source}: the {self.format} importer returned {len(self.map.edges)} graph "
                                "edges; importers return layers only (the pipeline builds the graph)")
