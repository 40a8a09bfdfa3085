"""Buildings from a manifest (floors of any readable type) or an Open-RMF building file.

:func:`read_building_layers` returns the floors' layers (no graph edges; the pipeline composes
the rest) and the connectors, from either

* an Open-RMF ``*.building.yaml`` (:mod:`.rmf`: levels -> floors, lifts -> lift connectors), or
* a manifest (:mod:`intellimove.io.building`) whose floors are floor-plan XML, R2V, Matterport
  ``.house``, a SLAM ``map.yaml`` (rooms by segmentation) or a bundle folder, and whose
  connectors are listed or ``auto``.

``connectors: auto`` pairs the stairs rooms and the lift (elevator) rooms of each two adjacent
floors: same kind first, then by relative position in the floor's outline (each floor's known
cells' bounding box mapped to the unit square, since floors differ in scale and offset), with
an optimal assignment (:func:`scipy.optimize.linear_sum_assignment`) that accepts pairs closer
than :data:`AUTO_MAX_OFFSET` of the outline. Pairs chain across floors into one connector
(a lift stopping on 1, 2 and 3). The report says what was paired and what was not.
"""

from __future__ import annotations

import itertools
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.building import Connector, Floor, Stop, stop_pose_problem
from ..core.errors import MapFormatError, MapValueError
from ..core.semantic_map import SemanticMap
from ..io.building import ConnectorSpec, Manifest, StopSpec, read_manifest
from .rmf import RMF_RESOLUTION, looks_like_rmf, read_rmf_building

#: Largest offset (fraction of the floor outline's size) between two rooms auto-paired.
AUTO_MAX_OFFSET = 0.2
#: Default resolution (m/cell) of a manifest's floors (the floor-plan importers' own).
FLOOR_RESOLUTION = 0.05
#: Room categories that are connector ends, by connector kind.
KIND_CATEGORY = {"lift": "elevator", "stairs": "stairs"}


@dataclass
class BuildingLayers:
    """What :func:`read_building_layers` read: the building's name, its floors (maps without
    graph edges, except floors read from bundles), connectors, and report lines."""

    name: str
    source: str
    format: str  # "rmf" or "manifest"
    floors: list[Floor]
    connectors: list[Connector]
    report: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    unpaired: list[str] = field(default_factory=list)


def read_building_layers(path: str | os.PathLike, *, resolution: float | None = None) -> BuildingLayers:
    """An RMF building file or a building manifest -> :class:`BuildingLayers` (see the module
    docstring). ``resolution`` (m/cell) defaults to :data:`~.rmf.RMF_RESOLUTION` for RMF files
    and to :data:`FLOOR_RESOLUTION` for a manifest's floors. Raises :class:`MapFormatError`
    naming the file and field on bad input."""
    p = Path(path)
    if p.is_dir():
        raise MapFormatError(f"{p}: is a folder; expected a *.building.yaml file or a building manifest (YAML)")
    if looks_like_rmf(p):
        return _from_rmf(p, RMF_RESOLUTION if resolution is None else resolution)
    return _from_manifest(read_manifest(p), FLOOR_RESOLUTION if resolution is None else resolution)


def _from_rmf(path: Path, resolution: float) -> BuildingLayers:
    rb = read_rmf_building(path, resolution=resolution)
    floors = [Floor(lv.name, lv.elevation, lv.map, f"{path}#{lv.name}") for lv in rb.levels]
    connectors = [Connector("lift", lift.name, tuple(Stop(f, r, x, y, yaw) for f, r, x, y, yaw in lift.stops))
                  for lift in rb.lifts]
    report = [f"lift {c.name}: stops on {', '.join(c.floors)}" for c in connectors]
    return BuildingLayers(rb.name, str(path), "rmf", floors, connectors, report, list(rb.warnings))


def load_floor_layers(source: Path, *, resolution: float, where: str) -> SemanticMap:
    """One floor's layers from any source the project reads (see the module docstring); a
    :class:`MapFormatError` reading it is prefixed with ``where`` (the manifest's field)."""
    from ..io.bundle import load_bundle
    from ..io.mapserver import load_map
    from ..rooms import room_layer, segment_rooms
    from .registry import importer_for

    try:
        if source.is_dir():
            return load_bundle(source)
        if source.suffix.lower() in (".yaml", ".yml"):
            grid = load_map(source)
            seg = segment_rooms(grid, source=str(source))
            return room_layer(grid, seg, provenance={"source": str(source)})
        importer = importer_for(source)
        options = {"resolution": resolution} if "resolution" in importer.options else {}
        return importer(source, **options).map
    except MapFormatError as e:  # the manifest's field first: which floor's source is bad
        raise MapFormatError(f"{where}: {e}") from None


def _from_manifest(m: Manifest, resolution: float) -> BuildingLayers:
    floors = [Floor(f.name, f.elevation, load_floor_layers(f.source, resolution=resolution,
                                                           where=f"{m.path}: {f.field}.source"), str(f.source))
              for f in m.floors]
    report: list[str] = []
    unpaired: list[str] = []
    warnings: list[str] = []
    for a, b in itertools.combinations(m.floors, 2):
        if a.elevation == b.elevation:
            warnings.append(f"{m.path}: floors {a.name!r} and {b.name!r} have the same elevation "
                            f"({a.elevation:g} m; 0 when none is given): their order is the manifest's")
    if isinstance(m.connectors, str):
        connectors = auto_connectors(floors, report, unpaired)
    else:
        connectors = [_explicit(m.path, i, c, floors) for i, c in enumerate(m.connectors)]
        report += [f"{c.kind} {c.name}: stops on {', '.join(c.floors)}" for c in connectors]
    return BuildingLayers(m.name, str(m.path), "manifest", floors, connectors, report, warnings, unpaired)


def _explicit(path: Path, i: int, spec: ConnectorSpec, floors: list[Floor]) -> Connector:
    by_name = {f.name: f for f in floors}
    stops = []
    for k, s in enumerate(spec.stops):
        at = f"{path}: connectors[{i}].stops[{k}]"
        stops.append(_stop(at, s, by_name[s.floor], spec.kind))
    try:
        return Connector(spec.kind, spec.name, tuple(stops))  # type: ignore[arg-type]
    except MapValueError as e:
        raise MapFormatError(f"{path}: connectors[{i}]: {e}") from None


def _stop(at: str, s: StopSpec, floor: Floor, kind: str) -> Stop:
    smap = floor.map
    room: int | None
    if isinstance(s.room, int):
        if s.room not in smap.rooms:
            raise MapFormatError(f"{at}.room {s.room} is not a room id of floor {floor.name!r}")
        room = s.room
    elif s.room is not None:
        want = " ".join(s.room.split()).casefold()
        hits = [r.id for r in smap.rooms.values() if r.name.casefold() == want]
        if not hits:
            cat = KIND_CATEGORY.get(kind, "")
            near = [r.name for r in smap.rooms.values() if r.category == cat][:8]
            raise MapFormatError(f"{at}.room {s.room!r} is not a room of floor {floor.name!r}"
                                 f"{' (its ' + cat + ' rooms: ' + ', '.join(near) + ')' if near else ''}")
        room = hits[0]
    else:
        assert s.x is not None and s.y is not None
        room = smap.room_at(s.x, s.y)
        if room is None:
            raise MapFormatError(f"{at}: pose ({s.x}, {s.y}) is in no room of floor {floor.name!r}")
    wrong = {"lift": "stairs", "stairs": "elevator"}.get(kind)
    if smap.rooms[room].category == wrong:
        article = "an" if wrong[0] in "aeiou" else "a"
        raise MapFormatError(f"{at}: room {smap.rooms[room].name!r} of floor {floor.name!r} is {article} {wrong} room; "
                             f"a {kind} stops in {KIND_CATEGORY[kind]} rooms (or rooms of no such category)")
    x, y = (s.x, s.y) if s.x is not None and s.y is not None else smap.rooms[room].anchor
    problem = stop_pose_problem(smap, room, float(x), float(y))
    if problem:
        raise MapFormatError(f"{at} (floor {floor.name!r}): {problem}")
    return Stop(floor.name, room, float(x), float(y), float(s.yaw))


def _outline(smap: SemanticMap) -> tuple[np.ndarray, np.ndarray]:
    """The floor's outline box (map frame, m): the bounding box of its room cells."""
    rows, cols = np.nonzero(smap.room_labels)
    if not len(rows):
        rows, cols = np.nonzero(~smap.grid.unknown)
    if not len(rows):
        raise MapFormatError("a floor without known cells has no outline to pair connectors in")
    x, y = smap.grid.cell_to_world(np.array([rows.max(), rows.min()]), np.array([cols.min(), cols.max()]))
    lo, hi = np.array([x[0], y[0]]), np.array([x[1], y[1]])
    return lo, np.maximum(hi - lo, 1e-6)


def _relative(smap: SemanticMap, rooms: list[int]) -> np.ndarray:
    lo, size = _outline(smap)
    pts = np.array([smap.rooms[r].anchor for r in rooms], dtype=float).reshape(-1, 2)
    return (pts - lo) / size


def auto_connectors(floors: list[Floor], report: list[str], unpaired: list[str],
                    max_offset: float = AUTO_MAX_OFFSET) -> list[Connector]:
    """Connectors from the stairs and elevator rooms of adjacent floors (module docstring);
    appends what was paired to ``report`` and what was not to ``unpaired``."""
    from scipy.optimize import linear_sum_assignment

    order = sorted(floors, key=lambda f: f.elevation)
    out: list[Connector] = []
    cats = set(KIND_CATEGORY.values())
    for f in order:
        if not any(r.category in cats for r in f.map.rooms.values()):
            unpaired.append(f"floor {f.name} has no stairs or elevator rooms (connectors: auto pairs only those; "
                            "list its connectors in the manifest)")
    for kind, cat in KIND_CATEGORY.items():
        ends = [[r.id for r in f.map.rooms.values() if r.category == cat] for f in order]
        nxt: list[dict[int, int]] = [{} for _ in order]  # floor i room -> floor i+1 room
        paired_up: list[set[int]] = [set() for _ in order]
        rejected: set[tuple[int, int]] = set()  # (floor index, room) already reported as too far apart
        for i in range(len(order) - 1):
            a, b = ends[i], ends[i + 1]
            if not a or not b:
                continue
            pa, pb = _relative(order[i].map, a), _relative(order[i + 1].map, b)
            cost = np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=2)
            ra, rb = linear_sum_assignment(cost)
            for u, v in zip(ra, rb, strict=True):
                if cost[u, v] <= max_offset:
                    nxt[i][a[u]] = b[v]
                    paired_up[i + 1].add(b[v])
                else:
                    rejected |= {(i, a[u]), (i + 1, b[v])}
                    unpaired.append(f"{cat} {order[i].map.rooms[a[u]].name!r} on {order[i].name} and "
                                    f"{order[i + 1].map.rooms[b[v]].name!r} on {order[i + 1].name}: "
                                    f"{cost[u, v]:.2f} of the outline apart (> {max_offset})")
        k = 0
        for i in range(len(order)):
            for r in ends[i]:
                if r in paired_up[i]:
                    continue  # continues a chain from below
                chain = [(i, r)]
                while chain[-1][1] in nxt[chain[-1][0]]:
                    j, room = chain[-1]
                    chain.append((j + 1, nxt[j][room]))
                if len(chain) < 2:
                    if (i, r) not in rejected:
                        unpaired.append(f"{cat} {order[i].map.rooms[r].name!r} on {order[i].name}: no {cat} room "
                                        "of an adjacent floor matches it")
                    continue
                k += 1
                name = f"{'lift' if kind == 'lift' else 'stairs'} {k}"
                stops = tuple(Stop(order[j].name, room, *order[j].map.rooms[room].anchor) for j, room in chain)
                out.append(Connector(kind, name, stops))  # type: ignore[arg-type]
                report.append(f"{kind} {name}: " + ", ".join(
                    f"{order[j].map.rooms[room].name!r} on {order[j].name}" for j, room in chain))
    return out
