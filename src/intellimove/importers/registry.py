"""The importers by format, and the choice of one by a file's content.

Each importer module declares its :class:`~intellimove.importers.result.Importer` (format
name, content sniffer, import function) as ``IMPORTER``; :data:`IMPORTERS` lists them in the
order their sniffers are asked. :func:`import_any` imports a file with the first importer
that recognises it, passing it the options it takes.
"""

from __future__ import annotations

import os
from collections.abc import Collection
from pathlib import Path
from typing import Any

from ..core.errors import MapFormatError, MapValueError
from . import dsg, floorplan, house, r2v
from .result import Importer, ImportResult

#: Every importer, in the order their sniffers are asked: a ``.house`` suffix or ``ASCII 1.``
#: first line, then a DSG suffix or JSON object, then R2V rows (or a ``.txt`` not XML), then
#: an XML tag. The XML importer is also the fallback when no sniffer recognises a file: its
#: reader says what is wrong with it.
IMPORTERS: tuple[Importer, ...] = (house.IMPORTER, dsg.IMPORTER, r2v.IMPORTER, floorplan.IMPORTER)
#: Importers by format name.
BY_FORMAT: dict[str, Importer] = {i.format: i for i in IMPORTERS}
#: The importer taken when no sniffer recognises a file.
FALLBACK = floorplan.IMPORTER
#: The floor-plan formats (the ones ``import-floorplan`` takes).
FLOORPLAN_FORMATS = ("house", "r2v", "xml")


def importer_for(path: str | os.PathLike, *, formats: Collection[str] | None = None) -> Importer:
    """The importer for ``path``: the first of :data:`IMPORTERS` (only those of ``formats``
    when given) whose sniffer recognises the file, else the XML importer when ``formats``
    allows it. Raises :class:`MapFormatError` when none may take the file and
    :class:`MapValueError` for a format in ``formats`` that no importer has."""
    unknown = [f for f in formats or () if f not in BY_FORMAT]
    if unknown:
        raise MapValueError(f"no importer for format(s) {', '.join(map(repr, unknown))}; "
                            f"the formats are {', '.join(BY_FORMAT)}")
    p = Path(path)
    allowed = [i for i in IMPORTERS if formats is None or i.format in formats]
    found = next((i for i in allowed if i.looks_like(p)), None)
    if found is not None:
        return found
    if FALLBACK in allowed:
        return FALLBACK
    raise MapFormatError(f"{path}: not a {' or '.join(i.format for i in allowed)} file")


def import_any(path: str | os.PathLike, **options: Any) -> ImportResult[Any]:
    """``path`` imported by the importer its content calls for (:func:`importer_for`) with
    ``options`` (keyword options of that importer's import function; one it does not take is
    a :class:`~intellimove.core.errors.MapValueError` naming it). Returns the layers without
    graph edges."""
    return importer_for(path)(path, **options)
