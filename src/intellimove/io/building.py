"""The building manifest (``*.yaml`` grouping floors) and the building bundle on disk.

A **manifest** names a building's floors and how they connect::

    name: Sabadell school
    floors:
      - {name: "1", elevation: 0.0, source: school__Sabadell1_updated.xml}
      - {name: "2", elevation: 4.0, source: school__Sabadell2_updated.xml}
    connectors: auto          # or a list:
    # - {type: lift, name: lift A, stops: [{floor: "1", room: "elevator 1"}, {floor: "2", room: "elevator 1"}]}

``source`` paths are relative to the manifest's folder; a source is any floor the project reads
(floor-plan XML, R2V, Matterport ``.house``, a SLAM ``map.yaml``, a bundle folder). A stop names
its floor and a room of that floor (by name, or by id as an integer); it may add its pose
``x``, ``y`` (m) and ``yaw`` (radians) in the floor's map frame.

A **building bundle** is a folder holding ``building.yaml`` (the same schema, each floor's
``source`` a bundle folder beside it, each stop with its room id and pose) and one ordinary
bundle per floor (``map.yaml`` + ``map.pgm`` for ROS ``map_server``/Nav2, ``rooms.png``,
``semantic.json``). It is written in a hidden folder and renamed into place in one step.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..core.building import KINDS, Building, Connector, Floor, Stop
from ..core.errors import MapFormatError, brief
from .atomic import atomic_directory, check_output_path, write_file
from .bundle import load_bundle, save_bundle
from .mapserver import read_yaml_file

BUILDING_YAML = "building.yaml"
SCHEMA_VERSION = 1
MAX_BYTES = 1 << 20
MAX_FLOORS = 200


@dataclass(frozen=True)
class StopSpec:
    """A stop as written: its floor, a room (name or id) and, optionally, its pose."""

    floor: str
    room: str | int | None
    x: float | None = None
    y: float | None = None
    yaw: float = 0.0


@dataclass(frozen=True)
class ConnectorSpec:
    kind: str
    name: str
    stops: tuple[StopSpec, ...]


@dataclass(frozen=True)
class FloorSpec:
    name: str
    elevation: float
    source: Path
    field: str  # where it was written ("floors[1]") for messages


@dataclass(frozen=True)
class Manifest:
    """A parsed manifest. ``connectors`` is ``"auto"`` or the explicit list."""

    path: Path
    name: str
    floors: tuple[FloorSpec, ...]
    connectors: str | tuple[ConnectorSpec, ...]
    provenance: dict[str, Any] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()


def looks_like_manifest(path: Path) -> bool:
    """Whether ``path`` is a YAML file with a top-level ``floors`` list (never raises)."""
    try:
        if path.suffix.lower() not in (".yaml", ".yml") or path.name.endswith(".building.yaml"):
            return False
        head = path.read_text(encoding="utf-8", errors="replace")[:65536]
        return re.search(r"^floors\s*:", head, re.MULTILINE) is not None
    except OSError:
        return False


def read_yaml(path: Path, *, max_bytes: int = MAX_BYTES, what: str = "building manifest") -> Any:
    """``path`` parsed as YAML with the size and nesting checks of
    :func:`~intellimove.io.mapserver.read_yaml_file`; :class:`MapFormatError` otherwise."""
    return read_yaml_file(path, max_bytes=max_bytes, what=what)


def _text(where: str, value: Any, field: str) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int | float) or str(value).strip() == "":
        raise MapFormatError(f"{where}: {field} must be a non-empty name, got {brief(value)}")
    return str(value).strip()


def _float(where: str, value: Any, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise MapFormatError(f"{where}: {field} must be a finite number, got {brief(value)}")
    return float(value)


def read_manifest(path: str | os.PathLike, *, bundle: bool = False) -> Manifest:
    """Parse a building manifest (or, with ``bundle``, a bundle's ``building.yaml``); sources
    are resolved against the manifest's folder and must exist. Raises :class:`MapFormatError`
    naming the file and field (``floors[1].source``) on bad input."""
    path = Path(path)
    where = str(path)
    doc = read_yaml(path)
    if not isinstance(doc, dict):
        raise MapFormatError(f"{where}: expected a mapping with name, floors and connectors, got {brief(doc)}")
    name = _text(where, doc.get("name", path.stem), "name")
    floors_doc = doc.get("floors")
    if not isinstance(floors_doc, list) or not floors_doc:
        raise MapFormatError(f"{where}: floors must be a non-empty list of {{name, elevation, source}}")
    if len(floors_doc) > MAX_FLOORS:
        raise MapFormatError(f"{where}: {len(floors_doc)} floors; at most {MAX_FLOORS}")
    floors: list[FloorSpec] = []
    for i, f in enumerate(floors_doc):
        at = f"floors[{i}]"
        if not isinstance(f, dict):
            raise MapFormatError(f"{where}: {at} must be a mapping {{name, elevation, source}}, got {brief(f)}")
        fname = _text(where, f.get("name"), f"{at}.name")
        elevation = _float(where, f.get("elevation", 0.0), f"{at}.elevation")
        src = _text(where, f.get("source"), f"{at}.source")
        if bundle and (src in (".", "..") or Path(src).name != src or "\\" in src):
            raise MapFormatError(f"{where}: {at}.source {src!r} must be the name of a floor folder beside "
                                 f"{BUILDING_YAML} (no path) in a building bundle")
        source = Path(src) if Path(src).is_absolute() else path.parent / src
        if not source.exists():
            raise MapFormatError(f"{where}: {at}.source {src!r} does not exist (looked for {source})")
        if any(g.name == fname for g in floors):
            raise MapFormatError(f"{where}: {at}.name {fname!r} is already the name of another floor")
        floors.append(FloorSpec(fname, elevation, source, at))
    known = {f.name for f in floors}
    conn = doc.get("connectors", "auto" if not bundle else [])
    connectors: str | tuple[ConnectorSpec, ...]
    if conn == "auto":
        connectors = "auto"
    elif conn is None:
        connectors = ()
    elif isinstance(conn, list):
        connectors = tuple(_connector(where, i, c, known) for i, c in enumerate(conn))
    else:
        raise MapFormatError(f"{where}: connectors must be 'auto' or a list of {{type, name, stops}}, "
                             f"got {brief(conn)}")
    if not isinstance(connectors, str):
        seen: dict[str, int] = {}
        for i, c in enumerate(connectors):
            j = seen.setdefault(c.name.casefold(), i)
            if j != i:
                raise MapFormatError(f"{where}: connectors[{i}].name {c.name!r} is already the name of "
                                     f"connectors[{j}] (connector names are unique, case-insensitive)")
    prov = doc.get("provenance", {})
    if not isinstance(prov, dict):
        raise MapFormatError(f"{where}: provenance must be a mapping, got {brief(prov)}")
    warn = doc.get("warnings") or []
    if not isinstance(warn, list) or not all(isinstance(w, str) for w in warn):
        raise MapFormatError(f"{where}: warnings must be a list of texts, got {brief(warn)}")
    return Manifest(path, name, tuple(floors), connectors, prov, tuple(warn))


def _connector(where: str, i: int, c: Any, known: set[str]) -> ConnectorSpec:
    at = f"connectors[{i}]"
    if not isinstance(c, dict):
        raise MapFormatError(f"{where}: {at} must be a mapping {{type, name, stops}}, got {brief(c)}")
    kind = c.get("type")
    if kind == "elevator":
        kind = "lift"
    if kind not in KINDS:
        raise MapFormatError(f"{where}: {at}.type must be one of {', '.join(KINDS)}, got {brief(kind)}")
    name = _text(where, c.get("name"), f"{at}.name")
    stops_doc = c.get("stops")
    if not isinstance(stops_doc, list) or len(stops_doc) < 2:
        raise MapFormatError(f"{where}: {at}.stops must list at least two stops {{floor, room}}, got "
                             f"{brief(stops_doc)}")
    stops = []
    for k, s in enumerate(stops_doc):
        sat = f"{at}.stops[{k}]"
        if not isinstance(s, dict):
            raise MapFormatError(f"{where}: {sat} must be a mapping {{floor, room}}, got {brief(s)}")
        floor = _text(where, s.get("floor"), f"{sat}.floor")
        if floor not in known:
            raise MapFormatError(f"{where}: {sat}.floor {floor!r} is not one of the floors "
                                 f"({', '.join(sorted(known))})")
        room = s.get("room")
        if room is not None and not (isinstance(room, int) and not isinstance(room, bool)):
            room = _text(where, room, f"{sat}.room")
        x = _float(where, s["x"], f"{sat}.x") if "x" in s else None
        y = _float(where, s["y"], f"{sat}.y") if "y" in s else None
        if (x is None) != (y is None):
            raise MapFormatError(f"{where}: {sat} gives one of x and y; give both or neither")
        if room is None and x is None:
            raise MapFormatError(f"{where}: {sat} needs a room (name or id) or a pose x, y")
        stops.append(StopSpec(floor, room, x, y, _float(where, s.get("yaw", 0.0), f"{sat}.yaw")))
    return ConnectorSpec(str(kind), name, tuple(stops))


def floor_file_name(name: str, taken: set[str], prefix: str = "floor_") -> str:
    """A file-system-safe name for floor ``name`` (``prefix`` + its letters, digits, ``._-``;
    other runs of characters become ``_``) that ``taken`` (casefolded names) does not hold yet;
    it is added to ``taken``."""
    base = prefix + (re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "x")
    out, k = base, 1
    while out.casefold() in taken:
        k += 1
        out = f"{base}_{k}"
    taken.add(out.casefold())
    return out


def building_document(building: Building, folders: dict[str, str]) -> dict[str, Any]:
    """The ``building.yaml`` of a bundle (floors' sources are their bundle folders)."""
    return {
        "schema_version": SCHEMA_VERSION,
        "name": building.name,
        "floors": [{"name": f.name, "elevation": float(f.elevation), "source": folders[f.name]}
                   for f in building.floors],
        "connectors": [{"type": c.kind, "name": c.name,
                        "stops": [{"floor": s.floor, "room": s.room, "x": round(float(s.x), 4),
                                   "y": round(float(s.y), 4), "yaw": round(float(s.yaw), 6)} for s in c.stops]}
                       for c in building.connectors],
        "provenance": building.provenance,
        "warnings": list(building.warnings),
    }


def check_building_path(path: str | os.PathLike, what: str = "-o/--output") -> Path:
    """Refuse, before any work, an output that exists and is not an empty folder."""
    p = check_output_path(path, what, directory=True)
    if p.exists() and not (p.is_dir() and not any(p.iterdir())):
        raise MapFormatError(f"{p}: exists; a building bundle is written to a new (or empty) folder ({what})")
    return p


def save_building(building: Building, path: str | os.PathLike) -> Path:
    """Write ``building`` as a building bundle folder at ``path`` (which must not exist or be
    empty): every floor's bundle and ``building.yaml`` in a hidden folder, renamed into place."""
    path = check_building_path(path)
    taken: set[str] = {BUILDING_YAML.casefold()}
    folders = {f.name: floor_file_name(f.name, taken) for f in building.floors}
    with atomic_directory(path) as tmp:
        for f in building.floors:
            save_bundle(f.map, tmp / folders[f.name])
        text = yaml.safe_dump(building_document(building, folders), sort_keys=False, allow_unicode=True)
        write_file(tmp / BUILDING_YAML, text.encode("utf-8"))
    return path


def is_building(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a building bundle folder (holds ``building.yaml``)."""
    return (Path(path) / BUILDING_YAML).is_file()


def load_building(path: str | os.PathLike) -> Building:
    """Read a building bundle folder: ``building.yaml`` and each floor's bundle. Raises
    :class:`MapFormatError` naming the file and field on bad input."""
    path = Path(path)
    manifest = read_manifest(path / BUILDING_YAML, bundle=True)
    where = str(path / BUILDING_YAML)
    floors = [Floor(f.name, f.elevation, load_bundle(f.source), str(f.source)) for f in manifest.floors]
    if isinstance(manifest.connectors, str):
        raise MapFormatError(f"{where}: connectors must be the explicit list in a building bundle, not 'auto'")
    connectors = []
    for i, c in enumerate(manifest.connectors):
        stops = []
        for k, s in enumerate(c.stops):
            if not isinstance(s.room, int) or s.x is None or s.y is None:
                raise MapFormatError(f"{where}: connectors[{i}].stops[{k}] needs a room id and x, y in a bundle")
            stops.append(Stop(s.floor, s.room, s.x, s.y, s.yaw))
        connectors.append(Connector(c.kind, c.name, tuple(stops)))  # type: ignore[arg-type]
    try:
        return Building(manifest.name, floors, connectors, provenance=dict(manifest.provenance),
                        warnings=list(manifest.warnings))
    except Exception as e:
        if isinstance(e, MapFormatError):
            raise
        raise MapFormatError(f"{where}: {e}") from None
