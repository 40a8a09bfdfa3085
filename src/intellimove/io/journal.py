"""The journal of a bundle: the changes made to it since its ``semantic.json`` was written.

A service that edits a map (``intellimove serve``) appends each change to ``journal.jsonl`` in
the bundle's folder and fsyncs it before it acknowledges the change, so that a crash loses no
acknowledged change; now and then it writes the whole bundle (whose provenance then records
the ``map_version`` it holds) and drops the records that bundle holds. :func:`load_bundle
<intellimove.io.bundle.load_bundle>` replays the records newer than the bundle, so a folder
being served always loads as the map the service holds. One JSON object per line::

    {"v": 12, "kind": "object_moved", "time": 1766400000.5, "floor": null,
     "object": {...as semantic.json holds it...}, "edges": [{"u": ..., "v": ..., ...}, ...]}
    {"v": 13, "kind": "object_removed", "time": ..., "floor": null, "id": "chair#2"}
    {"v": 14, "kind": "door", "time": ..., "floor": null, "id": 7, "open": false}
    {"v": 15, "kind": "room", "time": ..., "floor": null, "id": 3, "name": "lab 1", "category": "lab"}

``v`` is the map's version after the change (consecutive across the records of a map; a
building's floors share one sequence). An object record carries the object's edges as they
were computed when the change was made, so replaying is pure data: no navigation graph is
needed to load a served folder. A last line cut short (the process killed while writing it,
before the change was acknowledged) is dropped; any other malformed line is a
:class:`~intellimove.core.errors.MapFormatError` naming the file and line.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from ..core.errors import MapFormatError, MapValueError
from ..core.semantic_map import SemanticMap, object_node
from .atomic import atomic_file, fsync_directory
from .bundle import FieldReader, parse_edge, parse_object
from .jsontext import JsonProblem, parse_json

JOURNAL = "journal.jsonl"
#: The kinds of change a journal records.
KINDS = ("object_added", "object_moved", "object_removed", "door", "room")
#: The provenance key of the map version a bundle's ``semantic.json`` holds.
VERSION_KEY = "map_version"


def map_version(smap: SemanticMap) -> int:
    """The version of the map as loaded: what its bundle held plus the journal replayed (0 for a
    map never served)."""
    v = smap.provenance.get(VERSION_KEY, 0)
    return v if isinstance(v, int) and not isinstance(v, bool) and v >= 0 else 0


def read_journal(folder: str | os.PathLike) -> list[dict[str, Any]]:
    """The validated records of ``folder``'s journal, oldest first (none when it has no journal)."""
    path = Path(folder) / JOURNAL
    if not path.is_file():
        return []
    try:
        data = path.read_bytes()
    except OSError as err:
        raise MapFormatError(f"{path}: cannot read ({err.strerror})") from err
    lines = data.split(b"\n")
    lines.pop()  # after the last newline: empty, or a record cut short by a crash (never acknowledged)
    records: list[dict[str, Any]] = []
    for n, raw in enumerate(lines, start=1):
        if not raw.strip():
            continue
        try:
            rec = parse_json(raw.decode("utf-8"))
        except (JsonProblem, UnicodeDecodeError) as err:
            raise MapFormatError(f"{path}:{n}: not a JSON record ({getattr(err, 'message', err)})") from None
        records.append(check_record(rec, f"{path}:{n}"))
        if len(records) > 1 and records[-1]["v"] <= records[-2]["v"]:
            raise MapFormatError(f"{path}:{n}: v: expected a version above {records[-2]['v']}, "
                                 f"got {records[-1]['v']}")
    return records


def check_record(rec: Any, where: str) -> dict[str, Any]:
    """``rec`` if it is a well-formed journal record, else :class:`MapFormatError` naming ``where``."""
    rd = FieldReader(where)
    if not isinstance(rec, dict):
        raise rd.fail("(record)", "a JSON object", rec)
    v = rd.integer(rec, "v", "(record)")
    if v < 1:
        raise rd.fail("(record).v", "a version >= 1", v)
    kind = rd.string(rec, "kind", "(record)")
    if kind not in KINDS:
        raise rd.fail("(record).kind", " or ".join(repr(k) for k in KINDS), kind)
    if kind in ("object_added", "object_moved"):
        obj = rd.get(rec, "object")
        if not isinstance(obj, dict):
            raise rd.fail("object", "an object", obj)
        parse_object(rd, obj, "object")
        for i, e in enumerate(rd.items(rec, "edges")):
            parse_edge(rd, e, f"edges[{i}]")
    elif kind == "object_removed":
        rd.string(rec, "id", "(record)")
    elif kind == "door":
        rd.integer(rec, "id", "(record)")
        if not isinstance(rec.get("open"), bool):
            raise rd.fail("(record).open", "true or false", rec.get("open"))
    else:
        rd.integer(rec, "id", "(record)")
        rd.string(rec, "name", "(record)")
        rd.string(rec, "category", "(record)")
    return rec


def apply_record(smap: SemanticMap, rec: dict[str, Any], where: str = JOURNAL) -> None:
    """Make the change ``rec`` records to ``smap`` (in place; the map's version becomes ``rec["v"]``)."""
    kind = rec["kind"]
    rd = FieldReader(where)
    try:
        if kind in ("object_added", "object_moved"):
            obj = parse_object(rd, rec["object"], "object")
            node = object_node(obj.id)
            smap.edges = [e for e in smap.edges if e.u != node and e.v != node]
            smap.objects[obj.id] = obj
            smap.edges.extend(parse_edge(rd, e, f"edges[{i}]") for i, e in enumerate(rec["edges"]))
        elif kind == "object_removed":
            smap.object(rec["id"])
            node = object_node(rec["id"])
            del smap.objects[rec["id"]]
            smap.edges = [e for e in smap.edges if e.u != node and e.v != node]
        elif kind == "door":
            door = smap.door(rec["id"])
            smap.doors[door.id] = replace(door, is_open=rec["open"])  # its edges stay: plans skip closed doors
        else:
            room = smap.room(rec["id"])
            smap.rooms[room.id] = replace(room, name=rec["name"], category=rec["category"])
    except MapValueError as err:
        raise MapFormatError(f"{where}: record v {rec['v']} ({kind}): {err}") from None
    smap.provenance = {**smap.provenance, VERSION_KEY: rec["v"]}
    smap.invalidate_graph()


def replay_journal(smap: SemanticMap, folder: str | os.PathLike) -> int:
    """Apply the records of ``folder``'s journal that are newer than ``smap`` (its
    :func:`map_version`); the number applied."""
    base = map_version(smap)
    path = Path(folder) / JOURNAL
    todo = [r for r in read_journal(folder) if r["v"] > base]
    for rec in todo:
        apply_record(smap, rec, str(path))
    return len(todo)


class JournalWriter:
    """Appends records to a folder's journal; :meth:`append` returns once they are on disk."""

    def __init__(self, folder: str | os.PathLike) -> None:
        self.path = Path(folder) / JOURNAL
        new = not self.path.exists()
        self._handle = self.path.open("ab")
        if new:
            fsync_directory(self.path.parent)

    def append(self, records: Iterable[dict[str, Any]]) -> None:
        """Write ``records`` (one line each) and fsync the file."""
        data = b"".join(json.dumps(r, allow_nan=False, separators=(",", ":")).encode("utf-8") + b"\n"
                        for r in records)
        if data:
            self._handle.write(data)
            self._handle.flush()
            os.fsync(self._handle.fileno())

    def keep(self, records: Sequence[dict[str, Any]]) -> None:
        """Replace the journal by ``records`` (those a freshly written bundle does not hold yet),
        atomically: at every moment the file holds either the old or the new records."""
        self._handle.close()
        with atomic_file(self.path) as f:
            f.write(b"".join(json.dumps(r, allow_nan=False, separators=(",", ":")).encode("utf-8") + b"\n"
                             for r in records))
        self._handle = self.path.open("ab")

    def close(self) -> None:
        self._handle.close()
