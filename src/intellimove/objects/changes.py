"""The edits the object mapper makes to a semantic map, as values.

The mapper changes the map's object layer in two ways only: it *puts* an instance (adds it, or
replaces the instance of its id: an update of its fused values, or a move) and it *removes*
one. :meth:`~.mapper.ObjectMapper._publish` applies each :data:`MapChange` through the map's
:class:`~intellimove.graph.editor.MapEditor`, which the planner that plans on it
(:class:`ObjectPlanner`) follows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from ..core.semantic_map import ObjectInstance, SemanticMap
from ..graph.editor import MapEditor


@dataclass(frozen=True)
class PutObject:
    """Add ``instance`` to the object layer, or replace the instance with its id."""

    instance: ObjectInstance


@dataclass(frozen=True)
class RemoveObject:
    """Remove the instance ``id`` from the object layer."""

    id: str


#: One edit of the object layer.
MapChange = PutObject | RemoveObject


class ObjectPlanner(Protocol):
    """What the mapper needs of a planner that must follow its edits (e.g.
    :class:`intellimove.planning.SemanticPlanner`): the map it plans on and the editor that owns
    the map's changes, which the planner follows."""

    smap: SemanticMap
    editor: MapEditor
