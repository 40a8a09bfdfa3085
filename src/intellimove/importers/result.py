"""What every importer returns, and how an importer presents itself to the registry.

An importer turns one file format into the three layers of a :class:`SemanticMap` (metric,
rooms with doors, objects) and stops there: it never builds the navigation graph. The
pipeline composes the rest (categorize unknown rooms, furnish, robot radius, graph).
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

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


@dataclass(frozen=True)
class Importer:
    """One file format: its ``format`` name, ``looks_like(path)`` (whether a file holds this
    format, judged by its content or suffix, never raising) and ``load(path, *, options...)``
    (the file -> :class:`ImportResult`). The options are ``load``'s keyword-only parameters."""

    format: str
    looks_like: Callable[[Path], bool]
    load: Callable[..., ImportResult[Any]]

    @property
    def options(self) -> tuple[str, ...]:
        """The names of the keyword options ``load`` takes."""
        params = inspect.signature(self.load).parameters.values()
        return tuple(p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY)

    def __call__(self, path: str | os.PathLike, **options: Any) -> ImportResult[Any]:
        """Import ``path`` with ``options``; an option this format does not take is a
        :class:`MapValueError` naming it and the options it does take."""
        unknown = [name for name in options if name not in self.options]
        if unknown:
            raise MapValueError(f"{path}: the {self.format} importer takes no option "
                                f"{', '.join(repr(n) for n in unknown)} (it takes {', '.join(self.options)})")
        return self.load(path, **options)
