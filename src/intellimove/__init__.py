"""IntelliMove: hierarchical semantic topometric maps and semantic planning for robots.

The front door: ``import intellimove as im`` gives what a user needs, imported on first use
(so ``import intellimove`` itself is cheap)::

    smap = im.load_bundle("off2")                       # or im.import_any("floor.xml").map
    planner = im.SemanticPlanner(smap)                  # robot radius in metres: the map's
    plan = planner.plan((20.0, 10.0), "desk in office 3")
    plan.semantic_path, plan.waypoints, plan.cost       # node ids; (x, y) metres, map frame; metres

Frames and units everywhere: the map frame is metres, x right, y up, yaw in radians, as ROS
``map_server`` defines it; grid indices are ``(row, col)``. Every error the library raises on
bad input is an :class:`IntelliMoveError` whose message names the file, field or goal.
The layers and where each lives: ``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .core.building import Building, Connector, Floor, Stop
    from .core.errors import (
        GoalNotFound,
        IntelliMoveError,
        MapFormatError,
        MapValueError,
        MissingExtraError,
        NoPathError,
    )
    from .core.grid import Costmap, OccupancyGrid, inflate
    from .core.semantic_map import Door, Edge, ObjectInstance, Room, SemanticMap
    from .graph import CostModel, MapEditor, build_graph
    from .importers.registry import import_any
    from .importers.result import ImportResult
    from .io.building import load_building, save_building
    from .io.bundle import load_bundle, save_bundle
    from .io.mapserver import load_map, save_map
    from .pipeline import (
        build_from_grid,
        build_from_map,
        example_office_path,
        import_building,
        import_floorplan,
        slam_recording,
    )
    from .places.backends import make_ranker
    from .places.categorize import categorize_rooms
    from .planning import Goal, Plan, SemanticPlanner
    from .planning.building import BuildingCosts, BuildingPlan, BuildingPlanner
    from .rooms import segment_rooms

#: name -> the module that defines it
_EXPORTS = {
    # errors
    "IntelliMoveError": "core.errors", "MapFormatError": "core.errors", "MapValueError": "core.errors",
    "GoalNotFound": "core.errors", "NoPathError": "core.errors", "MissingExtraError": "core.errors",
    # the model
    "OccupancyGrid": "core.grid", "Costmap": "core.grid", "inflate": "core.grid",
    "SemanticMap": "core.semantic_map", "Room": "core.semantic_map", "Door": "core.semantic_map",
    "ObjectInstance": "core.semantic_map", "Edge": "core.semantic_map",
    # files
    "load_bundle": "io.bundle", "save_bundle": "io.bundle", "load_map": "io.mapserver", "save_map": "io.mapserver",
    "import_any": "importers.registry", "ImportResult": "importers.result",
    # building maps
    "build_from_grid": "pipeline", "build_from_map": "pipeline", "import_floorplan": "pipeline",
    "slam_recording": "pipeline", "example_office_path": "pipeline", "segment_rooms": "rooms",
    "categorize_rooms": "places.categorize",
    "build_graph": "graph", "MapEditor": "graph",
    # planning
    "SemanticPlanner": "planning", "Plan": "planning", "Goal": "planning", "CostModel": "graph",
    "make_ranker": "places.backends",
    # buildings
    "Building": "core.building", "Floor": "core.building", "Connector": "core.building", "Stop": "core.building",
    "load_building": "io.building", "save_building": "io.building", "import_building": "pipeline",
    "BuildingPlanner": "planning.building", "BuildingPlan": "planning.building", "BuildingCosts": "planning.building",
}
__all__ = ["Building", "BuildingCosts", "BuildingPlan", "BuildingPlanner", "Connector", "CostModel", "Costmap",
           "Door", "Edge", "Floor", "Goal", "GoalNotFound", "ImportResult", "IntelliMoveError", "MapEditor",
           "MapFormatError", "MapValueError", "MissingExtraError", "NoPathError", "ObjectInstance",
           "OccupancyGrid", "Plan", "Room", "SemanticMap", "SemanticPlanner", "Stop", "build_from_grid",
           "build_from_map", "build_graph", "categorize_rooms", "example_office_path", "import_any",
           "import_building", "import_floorplan", "inflate", "load_building", "load_bundle", "load_map",
           "make_ranker", "save_building", "save_bundle", "save_map", "segment_rooms", "slam_recording"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'intellimove' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *__all__])
