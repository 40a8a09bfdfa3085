"""The map bundle: a directory ROS tools read as-is, plus the semantic layers.

::

    BUNDLE/
      map.yaml       map_server metadata (see intellimove.io.mapserver)
      map.pgm        the metric layer
      rooms.png      16-bit grey PNG: the room id of each cell, 0 = no room
      semantic.json  schema_version, grid, rooms, doors, objects, categories, edges,
                     robot_radius, provenance, warnings

``docs/bundle.md`` documents every field. Saving writes a temporary directory and renames
it into place; loading validates every field and the agreement of the three files, and
raises :class:`MapFormatError` naming the file and field at fault.
"""

from __future__ import annotations

import io
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from ..core.errors import MapFormatError, MapValueError
from ..core.grid import OccupancyGrid
from ..core.semantic_map import Door, Edge, ObjectInstance, Room, SemanticMap
from ..core.vocabulary import VOCABULARY
from .atomic import (
    atomic_directory,
    check_output_path,
    clean_leftovers,
    replace_files,
    version_name,
    version_token,
    write_file,
)
from .imagefile import IMAGE_ERRORS, open_image
from .jsontext import JsonProblem, is_finite_number, parse_json, show_json
from .mapserver import committed_image, default_image_name, encode_map, load_map, map_yaml_text

SCHEMA_VERSION = 1
FORMAT = "intellimove-bundle"
MAP_YAML, ROOMS_PNG, SEMANTIC_JSON = "map.yaml", "rooms.png", "semantic.json"


# --- writing ---------------------------------------------------------------------------
def room_json(r: Room) -> dict[str, Any]:
    """A room as ``semantic.json`` holds it."""
    return {"id": r.id, "name": r.name, "category": r.category, "label": r.label,
            "anchor": list(r.anchor), "area": r.area,
            "polygon": None if r.polygon is None else [list(p) for p in r.polygon],
            "source_id": r.source_id}


def door_json(d: Door) -> dict[str, Any]:
    """A door as ``semantic.json`` holds it."""
    return {"id": d.id, "rooms": list(d.rooms), "center": list(d.center), "width": d.width,
            "yaw": d.yaw, "kind": d.kind.value, "open": d.is_open, "source_id": d.source_id}


def object_json(o: ObjectInstance) -> dict[str, Any]:
    """An object as ``semantic.json`` holds it."""
    out = {"id": o.id, "label": o.label, "x": o.x, "y": o.y, "yaw": o.yaw, "size": list(o.size),
           "confidence": o.confidence, "room": o.room, "source": o.source}
    if o.covariance is not None:
        out["covariance"] = list(o.covariance)
    if o.label_counts:
        out["labels"] = dict(o.label_counts)
    return out


def edge_json(e: Edge) -> dict[str, Any]:
    """An edge as ``semantic.json`` holds it."""
    return {"u": e.u, "v": e.v, "kind": e.kind.value, "weight": e.weight}


def semantic_document(smap: SemanticMap) -> dict[str, Any]:
    """The ``semantic.json`` content of a map."""
    used = {r.category for r in smap.rooms.values()}
    g = smap.grid
    return {
        "schema_version": SCHEMA_VERSION,
        "format": FORMAT,
        "grid": {"width": g.width, "height": g.height, "resolution": g.resolution,
                 "origin": list(g.origin), "map": MAP_YAML, "rooms": ROOMS_PNG},
        "robot_radius": smap.robot_radius,
        "categories": [c for c in VOCABULARY if c in used] + sorted(used - set(VOCABULARY)),
        "rooms": [room_json(r) for r in smap.rooms.values()],
        "doors": [door_json(d) for d in smap.doors.values()],
        "objects": [object_json(o) for o in smap.objects.values()],
        "edges": [edge_json(e) for e in smap.edges],
        "provenance": smap.provenance,
        "warnings": list(smap.warnings),
    }


def check_bundle_path(path: str | os.PathLike, what: str = "-o/--output") -> Path:
    """Check, before any work, that a bundle can be written at ``path``: a new directory
    (its nearest existing ancestor a folder), an empty directory or an existing bundle.
    Raises :class:`MapFormatError` (or :class:`~intellimove.io.atomic.OutputPathError`)
    naming the path (and the option ``what``) otherwise."""
    path = check_output_path(path, f"{what} (a bundle)", directory=True, make_parents=True)
    if path.is_dir() and any(path.iterdir()) and not (path / SEMANTIC_JSON).exists():
        raise MapFormatError(f"{path}: exists and is not a bundle; refusing to replace it")
    return path


def save_bundle(smap: SemanticMap, path: str | os.PathLike) -> Path:
    """Write ``smap`` as a bundle directory at ``path`` (replacing an existing bundle).

    A new bundle is built in a hidden directory next to ``path`` and renamed into place. An
    existing one is replaced file by file with ``map.yaml`` as the one commit point (see
    :func:`intellimove.io.atomic.replace_files` and ``docs/errors.md``): its image name
    selects the ``rooms.png`` and ``semantic.json`` that go with it, so that at every moment
    the path loads as the complete old or the complete new map.
    """
    path = check_bundle_path(path)
    if int(smap.room_labels.max(initial=0)) > 65535:
        raise MapValueError("room ids must fit in 16 bits")
    image_name = default_image_name(MAP_YAML, smap.grid)
    image, meta = encode_map(smap.grid, image_name=image_name)
    rooms = io.BytesIO()
    Image.fromarray(smap.room_labels.astype(np.uint16)).save(rooms, format="PNG")
    files = {image_name: image, ROOMS_PNG: rooms.getvalue(),
             SEMANTIC_JSON: _dumps(semantic_document(smap)).encode("utf-8")}
    if path.is_dir():
        _replace(path, files, meta, image_name)
    else:
        with atomic_directory(path) as tmp:
            for name, data in files.items():
                write_file(tmp / name, data)
            write_file(tmp / MAP_YAML, map_yaml_text(meta, image_name))
    return path


def update_semantic(path: str | os.PathLike, grid: OccupancyGrid, document: dict[str, Any]) -> Path:
    """Replace the ``semantic.json`` of the existing bundle at ``path`` by ``document`` (a
    :func:`semantic_document`), its grid and room ids unchanged (``rooms.png`` is kept as it is
    on disk), by :func:`save_bundle`'s commit protocol: what a service saving its edits writes."""
    path = Path(path)
    _, rooms_name = committed_files(path)
    image_name = default_image_name(MAP_YAML, grid)
    image, meta = encode_map(grid, image_name=image_name)
    files = {image_name: image, ROOMS_PNG: (path / rooms_name).read_bytes(),
             SEMANTIC_JSON: _dumps(document).encode("utf-8")}
    _replace(path, files, meta, image_name)
    return path


def _replace(path: Path, files: dict[str, bytes], meta: dict, image_name: str) -> None:
    """Replace an existing bundle's files, ``map.yaml`` the one commit point."""
    old_image = committed_image(path / MAP_YAML)
    drop = [old_image] if old_image is not None and os.path.basename(old_image) == old_image else []
    replace_files(path, MAP_YAML, files, lambda names: map_yaml_text(meta, names[image_name]), drop=drop)
    clean_leftovers(path.parent, [path.name])  # of killed runs that wrote a new directory


def _dumps(doc: dict[str, Any]) -> str:
    """JSON with one top-level key per line and one record per line (diff-friendly)."""
    parts = []
    for key, value in doc.items():
        if isinstance(value, list) and value and isinstance(value[0], dict):
            inner = ",\n".join("  " + json.dumps(v, allow_nan=False) for v in value)
            parts.append(f" {json.dumps(key)}: [\n{inner}\n ]")
        else:
            parts.append(f" {json.dumps(key)}: {json.dumps(value, allow_nan=False)}")
    return "{\n" + ",\n".join(parts) + "\n}\n"


# --- reading ---------------------------------------------------------------------------
class FieldReader:
    """Typed access to a JSON document with error messages that name the field."""

    def __init__(self, where: str) -> None:
        self.where = where

    def fail(self, field: str, expected: str, got: Any) -> MapFormatError:
        shown = show_json(got) if not isinstance(got, _Missing) else "nothing"
        return MapFormatError(f"{self.where}: {field}: expected {expected}, got {shown}")

    def get(self, obj: Any, key: str) -> Any:
        return obj.get(key, _MISSING) if isinstance(obj, dict) else _MISSING

    def number(self, obj: dict, key: str, field: str, *, minimum: float | None = None) -> float:
        v = self.get(obj, key)
        if not is_finite_number(v):
            raise self.fail(f"{field}.{key}", "a finite number", v)
        if minimum is not None and v < minimum:
            raise self.fail(f"{field}.{key}", f"a number >= {minimum}", v)
        return float(v)

    def integer(self, obj: dict, key: str, field: str) -> int:
        v = self.get(obj, key)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(f"{field}.{key}", "an integer", v)
        return v

    def string(self, obj: dict, key: str, field: str, *, default: str | None = None) -> str:
        v = self.get(obj, key)
        if isinstance(v, _Missing) and default is not None:
            return default
        if not isinstance(v, str):
            raise self.fail(f"{field}.{key}", "a string", v)
        return v

    def point(self, obj: dict, key: str, field: str, n: int = 2) -> tuple[float, ...]:
        v = self.get(obj, key)
        if (not isinstance(v, list) or len(v) != n
                or any(not is_finite_number(x) for x in v)):
            raise self.fail(f"{field}.{key}", f"a list of {n} finite numbers", v)
        return tuple(float(x) for x in v)

    def items(self, obj: dict, key: str) -> list:
        v = self.get(obj, key)
        if not isinstance(v, list):
            raise self.fail(key, "a list", v)
        for i, item in enumerate(v):
            if not isinstance(item, dict):
                raise self.fail(f"{key}[{i}]", "an object", item)
        return v


class _Missing:
    pass


_MISSING = _Missing()


def _read_rooms_png(path: Path) -> np.ndarray:
    if not path.is_file():
        raise MapFormatError(f"{path}: room image is missing")
    try:
        with open_image(path) as img:
            img.load()
            if img.mode not in ("I;16", "I;16B", "I;16L", "I", "L"):
                raise MapFormatError(f"{path}: expected a 16-bit grey PNG of room ids, got mode {img.mode!r}")
            arr = np.asarray(img)
    except IMAGE_ERRORS as err:
        raise MapFormatError(f"{path}: not a readable image ({err})") from err
    if arr.min() < 0 or arr.max() > 65535:
        raise MapFormatError(f"{path}: room ids must lie in 0..65535")
    return arr.astype(np.uint16)


def read_room_ids(path: str | os.PathLike) -> np.ndarray:
    """The room ids (uint16, ``(row, col)``, 0 = none) of a 16-bit PNG such as ``segment`` writes."""
    return _read_rooms_png(Path(path))


def committed_files(path: str | os.PathLike) -> tuple[str, str]:
    """The names of the ``semantic.json`` and ``rooms.png`` that bundle ``path``'s
    ``map.yaml`` commits: the usual names, or the hidden versions of an interrupted save
    when the YAML names a hidden version image (``.map.v-<token>.pgm``)."""
    image = committed_image(Path(path) / MAP_YAML)
    token = None if image is None else version_token(image)
    if token is None:
        return SEMANTIC_JSON, ROOMS_PNG
    return version_name(SEMANTIC_JSON, token), version_name(ROOMS_PNG, token)


def load_bundle(path: str | os.PathLike) -> SemanticMap:
    """Load and validate a bundle directory."""
    path = Path(path)
    if not path.is_dir():
        raise MapFormatError(f"{path}: bundle directory does not exist")
    sem, rooms_png = (path / name for name in committed_files(path))
    if not sem.is_file():
        raise MapFormatError(f"{sem}: missing; {path} is not a bundle")
    try:
        text = sem.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise MapFormatError(f"{sem}: not valid JSON ({err})") from err
    try:
        doc = parse_json(text)
    except JsonProblem as err:
        raise MapFormatError(f"{sem}: not valid JSON ({err.message})") from None
    rd = FieldReader(str(sem))
    if not isinstance(doc, dict):
        raise rd.fail("(top level)", "a JSON object", doc)
    version = rd.get(doc, "schema_version")
    if version != SCHEMA_VERSION:
        raise rd.fail("schema_version", f"{SCHEMA_VERSION} (this IntelliMove reads version {SCHEMA_VERSION})", version)

    grid = load_map(path / MAP_YAML)
    labels = _read_rooms_png(rooms_png)
    gdoc = rd.get(doc, "grid")
    if not isinstance(gdoc, dict):
        raise rd.fail("grid", "an object", gdoc)
    width, height = rd.integer(gdoc, "width", "grid"), rd.integer(gdoc, "height", "grid")
    if (height, width) != grid.shape:
        raise MapFormatError(f"{sem}: grid is {width}x{height} cells but {path / MAP_YAML} holds "
                             f"{grid.width}x{grid.height}")
    resolution = rd.number(gdoc, "resolution", "grid")
    origin = rd.point(gdoc, "origin", "grid", 3)
    moved = any(abs(a - b) > 1e-6 for a, b in zip(origin, grid.origin, strict=True))
    if abs(resolution - grid.resolution) > 1e-9 or moved:
        raise MapFormatError(f"{sem}: grid resolution/origin ({resolution}, {list(origin)}) disagree with "
                             f"{path / MAP_YAML} ({grid.resolution}, {list(grid.origin)})")
    if labels.shape != grid.shape:
        raise MapFormatError(f"{rooms_png}: image is {labels.shape[1]}x{labels.shape[0]} but the map "
                             f"is {grid.width}x{grid.height}")

    rooms = []
    for i, r in enumerate(rd.items(doc, "rooms")):
        f = f"rooms[{i}]"
        poly = rd.get(r, "polygon")
        if poly is not None and not isinstance(poly, _Missing):
            if not isinstance(poly, list):
                raise rd.fail(f"{f}.polygon", "a list of [x, y] points or null", poly)
            poly = tuple(rd.point({"p": p}, "p", f"{f}.polygon[{k}]") for k, p in enumerate(poly))
        else:
            poly = None
        rooms.append(_build(sem, f, Room, id=rd.integer(r, "id", f), name=rd.string(r, "name", f),
                            category=rd.string(r, "category", f), anchor=rd.point(r, "anchor", f),
                            area=rd.number(r, "area", f, minimum=0), label=rd.string(r, "label", f, default=""),
                            polygon=poly, source_id=rd.string(r, "source_id", f, default="")))
    doors = []
    for i, d in enumerate(rd.items(doc, "doors")):
        f = f"doors[{i}]"
        pair = rd.get(d, "rooms")
        ints = isinstance(pair, list) and all(isinstance(x, int) and not isinstance(x, bool) for x in pair)
        if not (ints and len(pair) == 2):
            raise rd.fail(f"{f}.rooms", "two room ids", pair)
        kind = rd.string(d, "kind", f, default="door")
        if kind not in ("door", "opening"):
            raise rd.fail(f"{f}.kind", "'door' or 'opening'", kind)
        is_open = rd.get(d, "open")
        if not isinstance(is_open, bool):
            raise rd.fail(f"{f}.open", "true or false", is_open)
        doors.append(_build(sem, f, Door, id=rd.integer(d, "id", f), rooms=(pair[0], pair[1]),
                            center=rd.point(d, "center", f), width=rd.number(d, "width", f),
                            yaw=rd.number(d, "yaw", f), kind=kind, is_open=is_open,
                            source_id=rd.string(d, "source_id", f, default="")))
    objects = [parse_object(rd, o, f"objects[{i}]") for i, o in enumerate(rd.items(doc, "objects"))]
    edges = [parse_edge(rd, e, f"edges[{i}]") for i, e in enumerate(rd.items(doc, "edges"))]
    provenance = rd.get(doc, "provenance")
    if not isinstance(provenance, dict):
        raise rd.fail("provenance", "an object", provenance)
    warnings = rd.get(doc, "warnings")
    if not isinstance(warnings, list) or not all(isinstance(w, str) for w in warnings):
        raise rd.fail("warnings", "a list of strings", warnings)
    robot_radius = rd.number(doc, "robot_radius", "(top level)", minimum=0)
    try:
        smap = SemanticMap(grid, labels, rooms, doors, objects, edges, robot_radius, provenance, warnings)
    except MapValueError as err:
        raise MapFormatError(f"{path}: semantic.json disagrees with its grid or itself: {err}") from err
    from .journal import replay_journal

    replay_journal(smap, path)
    return smap


def parse_object(rd: FieldReader, o: dict, f: str) -> ObjectInstance:
    """An object of ``semantic.json`` (or of a journal record) at field ``f``, validated."""
    room = rd.get(o, "room")
    if room is not None and (isinstance(room, bool) or not isinstance(room, int)):
        raise rd.fail(f"{f}.room", "a room id or null", room)
    cov = None if isinstance(rd.get(o, "covariance"), _Missing) else rd.point(o, "covariance", f, 3)
    counts = rd.get(o, "labels")
    if isinstance(counts, _Missing):
        counts = {}
    if not (isinstance(counts, dict) and all(isinstance(n, int) and not isinstance(n, bool) and n >= 0
                                             for n in counts.values())):
        raise rd.fail(f"{f}.labels", "an object of label: detection count (integers >= 0)", counts)
    return _build(rd.where, f, ObjectInstance, id=rd.string(o, "id", f), label=rd.string(o, "label", f),
                  x=rd.number(o, "x", f), y=rd.number(o, "y", f), yaw=rd.number(o, "yaw", f),
                  size=rd.point(o, "size", f, 3), confidence=rd.number(o, "confidence", f),
                  room=room, source=rd.string(o, "source", f, default="annotated"),
                  covariance=cov, label_counts=tuple(counts.items()))


def parse_edge(rd: FieldReader, e: dict, f: str) -> Edge:
    """An edge of ``semantic.json`` (or of a journal record) at field ``f``, validated."""
    kind = rd.string(e, "kind", f)
    if kind not in ("connects", "contains", "traverse"):
        raise rd.fail(f"{f}.kind", "'connects', 'contains' or 'traverse'", kind)
    return _build(rd.where, f, Edge, u=rd.string(e, "u", f), v=rd.string(e, "v", f), kind=kind,
                  weight=rd.number(e, "weight", f, minimum=0))


def _build(where: str | Path, field: str, cls: type, **kwargs: Any) -> Any:
    try:
        return cls(**kwargs)
    except MapValueError as err:
        raise MapFormatError(f"{where}: {field}: {err}") from err
