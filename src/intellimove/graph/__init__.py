"""The graphs over a semantic map, built once per map and robot radius.

* :mod:`.spaces` — where a robot can stand in each room and how points enter those cells;
* :mod:`.navgraph` — the navigation graph the planner plans on (:func:`navgraph`): geodesic
  fields per room, portals between rooms, targets, the portal graph per cost model;
* :mod:`.edges` — the map's semantic graph read off it (:func:`build_graph`);
* :mod:`.editor` — :class:`MapEditor`, the one owner of changes to a map;
* :mod:`.costs` — what a plan minimises (:class:`CostModel`); :mod:`.metric` — straight-line
  geometry of metric paths on the costmap.
"""

from .costs import DEFAULT_SPEEDS, CostModel
from .edges import build_graph, object_edges, semantic_edges
from .editor import ChangeKind, MapChange, MapEditor
from .navgraph import NavGraph, build_navgraph, navgraph
from .spaces import OBJECT_REACH, door_reach, object_reach

__all__ = ["DEFAULT_SPEEDS", "OBJECT_REACH", "ChangeKind", "CostModel", "MapChange", "MapEditor", "NavGraph",
           "build_graph", "build_navgraph", "door_reach", "navgraph", "object_edges", "object_reach",
           "semantic_edges"]
