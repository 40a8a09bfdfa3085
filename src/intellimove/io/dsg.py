"""Spark-DSG (Hydra) scene graphs on disk: JSON read directly, binaries through ``spark_dsg``.

Spark-DSG (MIT-SPARK, BSD) serialises a ``DynamicSceneGraph`` as JSON with ``nodes`` (``id``,
``layer``, optional ``partition``, ``attributes``) and ``edges`` (``source``, ``target``,
``info.weight``). Two encodings exist and both are read:

* v1.0 ("outdated" to spark_dsg 1.1): top-level ``layer_ids``; bounding boxes as ``min`` /
  ``max``; colours as ``[r, g, b]``;
* v1.1 (``SPARK_DSG_header``): ``layer_keys`` / ``layer_names``; bounding boxes as
  ``dimensions`` + ``world_P_center`` + ``world_R_center``; label spaces in
  ``metadata.labelspaces["_l<layer>p<partition>"]`` as ``[[id, name], ...]``.

Node ids are 64-bit ``NodeSymbol`` values: ``ord(prefix) << 56 | index`` (``O`` object, ``p``
place, ``R`` room, ``B`` building, ``a`` agent), shown as ``O(12)``. Positions are metres in
the graph's world frame (x, y horizontal, z up), which becomes the map frame.

``.sparkdsg`` and ``.bson`` files need the ``dsg`` extra: they are loaded with
``spark_dsg.DynamicSceneGraph.load`` and re-serialised to JSON in memory, so one parser reads
every format. :func:`write_dsg_json` writes the v1.1 encoding atomically.
"""

from __future__ import annotations

import json
import math
import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any, Literal, TypeGuard, overload

from ..core.errors import MapFormatError, MissingExtraError, brief
from .atomic import atomic_file
from .jsontext import is_finite_number, json_problem
from .quaternion import quaternion_yaw

#: Spark-DSG's fixed layer ids (``spark_dsg.DsgLayers``).
OBJECTS_LAYER, PLACES_LAYER, ROOMS_LAYER = 2, 3, 4
#: The encoding :func:`write_dsg_json` writes (what spark_dsg 1.1.3 itself saves).
WRITE_VERSION = (1, 1, 3)
BINARY_SUFFIXES = (".sparkdsg", ".bson")


def node_symbol(value: int) -> str:
    """``"O(12)"`` for the NodeSymbol of prefix ``O`` and index 12 (the plain number when the
    top byte is not a printable character)."""
    prefix = (value >> 56) & 0xFF
    if 33 <= prefix < 127:
        return f"{chr(prefix)}({value & ((1 << 56) - 1)})"
    return str(value)


def symbol_value(prefix: str, index: int) -> int:
    """The NodeSymbol value of ``prefix`` (one character) and ``index``."""
    return (ord(prefix) << 56) | index


@dataclass(frozen=True)
class DsgNode:
    """One node: its NodeSymbol ``id``, ``layer`` (and ``partition``), the raw
    ``attributes`` and ``index`` in the file's node list (for messages)."""

    id: int
    layer: int
    partition: int
    attributes: dict[str, Any]
    index: int

    @property
    def symbol(self) -> str:
        return node_symbol(self.id)

    @property
    def type(self) -> str:
        t = self.attributes.get("type")
        return t if isinstance(t, str) else ""


@dataclass(frozen=True)
class DsgEdge:
    source: int
    target: int
    weight: float
    index: int


@dataclass(frozen=True, eq=False)
class DsgGraph:
    """A parsed scene graph. ``labelspaces[(layer, partition)]`` maps label ids to names;
    ``metadata`` is the graph's free-form metadata; ``version`` the encoding read."""

    nodes: dict[int, DsgNode]
    edges: tuple[DsgEdge, ...]
    labelspaces: dict[tuple[int, int], dict[int, str]] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)
    version: str = ""
    source: str = ""


def is_int(v: Any) -> TypeGuard[int]:
    """Whether ``v`` is a JSON integer (not a boolean: ``isinstance(True, int)``)."""
    return isinstance(v, int) and not isinstance(v, bool)


def number(v: Any) -> float | None:
    """``v`` as a float when it is a finite JSON number (not a boolean), else ``None``."""
    return float(v) if is_finite_number(v) else None


def read_dsg(path: str | os.PathLike) -> DsgGraph:
    """Read a Spark-DSG scene graph: ``.json`` directly, ``.sparkdsg`` / ``.bson`` through
    the ``spark_dsg`` package (the ``dsg`` extra). Raises :class:`MapFormatError` naming the
    file and the node, edge or field at fault."""
    path = Path(path)
    if not path.is_file():
        raise MapFormatError(f"{path}: scene graph file does not exist")
    if path.suffix.lower() in BINARY_SUFFIXES:
        return parse_dsg_json(_binary_to_json(path), str(path))
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise MapFormatError(f"{path}: not a JSON scene graph (not UTF-8 text; binary graphs need the "
                             f".sparkdsg or .bson suffix)") from err
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        if path.suffix.lower() != ".json":
            house = " (Matterport .house files are floor plans: import-floorplan)" if text.startswith("ASCII 1.") \
                else ""
            raise MapFormatError(f"{path}: not a JSON scene graph ({err}); expected a .json, "
                                 f"{' or '.join(BINARY_SUFFIXES)} file{house}") from err
        hint = " (truncated file?)" if _cut_at(text, err) else ""
        raise MapFormatError(f"{path}: not valid JSON{hint}: {err}") from err
    except (ValueError, RecursionError) as err:
        raise MapFormatError(f"{path}: not valid JSON: {json_problem(err, text).message}") from None
    return parse_dsg_json(doc, str(path))


def _cut_at(text: str, err: json.JSONDecodeError) -> bool:
    """Whether the decoding error is the end of the text: nothing after it but the rest of one
    token (``tru``, ``1.5e``) or an unterminated string."""
    rest = text[err.pos:].rstrip()
    unclosed = err.msg.startswith("Unterminated string") and '"' not in text[err.pos + 1:]
    return unclosed or re.fullmatch(r"[\w.+-]*", rest) is not None


def _binary_to_json(path: Path) -> Any:
    sdsg = import_spark_dsg(f"reading {path.suffix} scene graphs")
    try:
        graph = sdsg.DynamicSceneGraph.load(str(path))
    except Exception as err:  # spark_dsg raises plain RuntimeErrors on bad files
        raise MapFormatError(f"{path}: spark_dsg cannot read it ({err})") from err
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "graph.json"
        graph.save(str(out), include_mesh=False)
        text = out.read_text(encoding="utf-8")
        try:
            return json.loads(text)
        except (ValueError, RecursionError) as err:
            raise MapFormatError(f"{path}: spark_dsg wrote unreadable JSON ({json_problem(err, text).message})") \
                from None


def import_spark_dsg(what: str) -> ModuleType:
    """The ``spark_dsg`` module, or :class:`MissingExtraError` saying which extra to install."""
    try:
        import spark_dsg
    except ImportError as err:
        raise MissingExtraError(f"{what} needs the 'dsg' extra: pip install 'intellimove[dsg]'") from err
    return spark_dsg


def parse_dsg_json(doc: Any, where: str = "<graph>") -> DsgGraph:
    """A :class:`DsgGraph` from a decoded Spark-DSG JSON document (either encoding)."""
    if not isinstance(doc, dict):
        raise MapFormatError(f"{where}: expected a JSON object with 'nodes' and 'edges', got {type(doc).__name__}")
    for key in ("nodes", "edges"):
        if not isinstance(doc.get(key), list):
            raise MapFormatError(f"{where}: '{key}': expected a list; not a Spark-DSG scene graph")
    header = doc.get("SPARK_DSG_header")
    version = "1.0"
    if isinstance(header, dict) and isinstance(header.get("version"), dict):
        v = header["version"]
        version = f"{v.get('major', '?')}.{v.get('minor', '?')}.{v.get('patch', '?')}"
    nodes: dict[int, DsgNode] = {}
    for i, n in enumerate(doc["nodes"]):
        if not isinstance(n, dict):
            raise MapFormatError(f"{where}: nodes[{i}]: expected an object")
        nid, layer, attrs = n.get("id"), n.get("layer"), n.get("attributes")
        if not is_int(nid) or nid < 0:
            raise MapFormatError(f"{where}: nodes[{i}].id: expected a non-negative integer, got {brief(nid)}")
        if not is_int(layer):
            raise MapFormatError(
                f"{where}: nodes[{i}] ({node_symbol(nid)}).layer: expected an integer, got {brief(layer)}")
        if not isinstance(attrs, dict):
            raise MapFormatError(f"{where}: nodes[{i}] ({node_symbol(nid)}).attributes: expected an object")
        if nid in nodes:
            raise MapFormatError(f"{where}: nodes[{i}]: id {nid} ({node_symbol(nid)}) collides with "
                                 f"nodes[{nodes[nid].index}]; node ids must be unique")
        part = n.get("partition", n.get("prefix", 0))
        nodes[nid] = DsgNode(nid, layer, part if is_int(part) else 0, attrs, i)
    edges = []
    for i, e in enumerate(doc["edges"]):
        if not isinstance(e, dict):
            raise MapFormatError(f"{where}: edges[{i}]: expected an object")
        s, t = (_edge_end(e, name, nodes, f"{where}: edges[{i}]") for name in ("source", "target"))
        info = e.get("info")
        if not isinstance(info, dict):
            info = {}
        w = number(info.get("weight", 1.0))
        edges.append(DsgEdge(s, t, w if w is not None else 1.0, i))
    metadata = doc.get("metadata")
    if not isinstance(metadata, dict):
        metadata = {}
    return DsgGraph(nodes, tuple(edges), _labelspaces(metadata, where), metadata, version, where)


def _edge_end(edge: dict[str, Any], name: str, nodes: dict[int, DsgNode], where: str) -> int:
    """``edge[name]`` (``"source"`` or ``"target"``), checked to be the id of one of ``nodes``."""
    v = edge.get(name)
    if not is_int(v):
        raise MapFormatError(f"{where}.{name}: expected a node id, got {brief(v)}")
    if v not in nodes:
        raise MapFormatError(f"{where}.{name}: {v} ({node_symbol(v)}) names no node")
    return v


def _labelspaces(metadata: dict, where: str) -> dict[tuple[int, int], dict[int, str]]:
    out: dict[tuple[int, int], dict[int, str]] = {}
    spaces = metadata.get("labelspaces")
    if not isinstance(spaces, dict):
        return out
    for key, value in spaces.items():
        layer, sep, part = str(key).removeprefix("_l").partition("p")
        if not (sep and layer.isdigit() and part.isdigit()):
            continue
        pairs = value.items() if isinstance(value, dict) else value if isinstance(value, list) else []
        table: dict[int, str] = {}
        for pair in pairs:
            if isinstance(pair, list | tuple) and len(pair) == 2:
                k, name = pair
                try:
                    table[int(k)] = str(name)
                except (TypeError, ValueError):
                    raise MapFormatError(f"{where}: metadata.labelspaces.{key}: label id {brief(k)} is not an "
                                         "integer") from None
        out[(int(layer), int(part))] = table
    return out


# --- attribute access ----------------------------------------------------------------
@overload
def vector(attrs: dict, key: str, n: Literal[3] = 3) -> tuple[float, float, float] | None: ...


@overload
def vector(attrs: dict, key: str, n: int) -> tuple[float, ...] | None: ...


def vector(attrs: dict, key: str, n: int = 3) -> tuple[float, ...] | None:
    """``attrs[key]`` as ``n`` finite floats, or ``None`` when absent or malformed."""
    v = attrs.get(key)
    if (isinstance(v, list) and len(v) == n
            and all(number(x) is not None for x in v)):
        return tuple(float(x) for x in v)
    return None


def yaw_of(q: Any) -> float:
    """Yaw (radians) of a ``{"w", "x", "y", "z"}`` quaternion; 0 when malformed."""
    if not isinstance(q, dict):
        return 0.0
    try:
        w, x, y, z = (float(q[k]) for k in "wxyz")
    except (KeyError, TypeError, ValueError):
        return 0.0
    yaw = quaternion_yaw(w, x, y, z)
    return yaw if math.isfinite(yaw) else 0.0


def box_of(attrs: dict) -> tuple[tuple[float, float, float], tuple[float, float, float], float] | None:
    """``(centre, dimensions, yaw)`` of a node's bounding box (metres), either encoding;
    ``None`` when the box is missing or ``INVALID``."""
    box = attrs.get("bounding_box")
    if not isinstance(box, dict) or box.get("type") in (None, "INVALID"):
        return None
    yaw = yaw_of(box.get("world_R_center"))
    dims, center = vector(box, "dimensions"), vector(box, "world_P_center")
    if dims is not None and center is not None:
        return center, dims, yaw
    lo, hi = vector(box, "min"), vector(box, "max")
    if lo is not None and hi is not None:
        (x0, y0, z0), (x1, y1, z1) = lo, hi
        return ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2), (abs(x1 - x0), abs(y1 - y0), abs(z1 - z0)), yaw
    return None


# --- writing -------------------------------------------------------------------------
def write_dsg_json(doc: dict[str, Any], path: str | os.PathLike) -> Path:
    """Write a Spark-DSG JSON document (see :func:`intellimove.importers.dsg.map_to_dsg`) to
    ``path`` atomically: a temporary file renamed into place."""
    path = Path(path)
    if path.is_dir():
        raise MapFormatError(f"{path}: is a directory; expected a .json file to write")
    if not path.parent.is_dir():
        raise MapFormatError(f"{path}: folder {path.parent} does not exist")
    with atomic_file(path, "w") as handle:
        json.dump(doc, handle, allow_nan=False, separators=(",", ":"))
    return path
