"""Matterport3D ``.house`` files turned into the metric, room and object layers.

:func:`house_to_map` draws the chosen level of a :class:`~intellimove.io.mp3d_house.HouseFile`
like a floor plan (:func:`~intellimove.importers.floorplan.rasterise_floorplan`): regions
become rooms (category from the region code), their floor polygons the free space
(boundaries are walls), portals (or, when the file has none, door objects between two
regions) doors of their own width, and the other non-structural objects the object layer
(``source="annotated"``, map frame, metres), in the room of their region. Openings the reader
inferred between regions have no door leaf: they become doors of kind ``opening``.

:func:`import_house_file` reads a ``.house`` file and does the above: the registry's
``"house"`` importer (:data:`IMPORTER`). See ``docs/interop.md``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, replace

from ..core.semantic_map import DoorKind, ObjectInstance
from ..core.vocabulary import canonical_object_label
from ..io.mp3d_house import HouseFile, looks_like_house, read_house
from .floorplan import FloorplanReport, rasterise_floorplan
from .result import Importer, ImportResult


@dataclass(frozen=True)
class HouseReport(FloorplanReport):
    """The portals' fate (as for a floor plan) and the house facts: the ``level`` drawn of the
    file's ``levels``, where the doors came from (``doors_from``: ``"portals"`` or ``"door
    objects"``) and the objects skipped per reason (``objects_skipped``)."""

    level: int
    levels: int
    doors_from: str
    objects_skipped: dict[str, int]


def house_to_map(house: HouseFile, *, resolution: float = 0.05) -> ImportResult[HouseReport]:
    """The layers of ``house`` (see the module docstring) at ``resolution`` metres per cell:
    a map without graph edges."""
    raster = rasterise_floorplan(house.plan, resolution=resolution)
    smap = raster.map
    room_of = {r.source_id: r.id for r in smap.rooms.values()}
    counters: dict[str, int] = {}
    objects = []
    for o in house.objects:
        room = room_of.get(f"region {o.region}")
        if room is None:
            room = smap.room_at(o.x, o.y)
        label = canonical_object_label(o.label)
        counters[label] = counters.get(label, 0) + 1
        objects.append(ObjectInstance(f"{label.replace(' ', '_')}#{counters[label]}", label, round(o.x, 4),
                                      round(o.y, 4), o.yaw, o.size, 1.0, room, "annotated"))
    # inferred openings have no door leaf: open cuts, crossed anywhere along them
    doors = {d.id: replace(d, kind=DoorKind.OPENING) if d.source_id.startswith("inferred opening") else d
             for d in smap.doors.values()}
    merged = [f"doors: door:{d.id} ({' - '.join(smap.rooms[r].name for r in d.rooms)}) is {len(ids)} door objects "
              f"(lines {', '.join(i.removeprefix('door object line ') for i in ids)}) close together between the "
              "same two rooms, merged (a door and its frame?)"
              for d in doors.values()
              if len(ids := d.source_id.split(",")) > 1 and all(i.startswith("door object line ") for i in ids)]
    smap = replace(smap, doors=doors, warnings=[*smap.warnings, *merged]).with_objects(objects)
    smap.provenance = {**smap.provenance, "importer": "mp3d-house", "level": house.level, "levels": house.levels,
                       "doors_from": house.portal_source, "objects_skipped": house.skipped}
    report = HouseReport(raster.report.portals, house.level, house.levels, house.portal_source, dict(house.skipped))
    return ImportResult(smap, house.plan.source, "house", report, tuple(smap.warnings))


def import_house_file(path: str | os.PathLike, *, resolution: float = 0.05,
                      level: int | None = None) -> ImportResult[HouseReport]:
    """A Matterport3D ``.house`` file (:func:`~intellimove.io.mp3d_house.read_house`: ``level``
    picks the level, the first when ``None``) at ``resolution`` metres per
    cell (:func:`house_to_map`)."""
    return house_to_map(read_house(path, level=level), resolution=resolution)


#: The Matterport3D ``.house`` importer.
IMPORTER = Importer("house", looks_like_house, import_house_file)
