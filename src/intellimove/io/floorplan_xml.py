"""Reader for the office/school floor-plan XML (KTH/MIT space-portal schema).

The format is described in ``docs/floorplans.md`` (and in the shared data's README): one
``<building>`` with a ``<scale>`` (``N pixel = 90 cm``), spaces with a label and a
``bounding_polygon`` in image pixels (y down), and portals naming a PORTAL line segment and
the two spaces it joins. The reader returns a :class:`~intellimove.io.floorplan.FloorPlan` in
the map frame: metres, x right, y up, with the plan's lower-left corner at (0, 0).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..core.errors import MapFormatError, brief
from .floorplan import FloorPlan, PlanPortal, PlanSpace

_UNITS_M = {"m": 1.0, "cm": 0.01, "mm": 0.001, "dm": 0.1, "in": 0.0254, "ft": 0.3048}


def _text(node: ET.Element | None, path: str) -> str | None:
    if node is None:
        return None
    found = node.find(path)
    if found is None or found.text is None:
        return None
    return found.text.strip()


def _scale(root: ET.Element, where: str) -> float:
    """Metres per image pixel from ``<scale>``."""
    scale = root.find("scale")
    if scale is None:
        raise MapFormatError(f"{where}: <scale> is missing (expected 'N pixel = D cm')")
    px = _text(scale, "represented_distance/value")
    px_um = (_text(scale, "represented_distance/um") or "").lower()
    real = _text(scale, "real_distance/value")
    real_um = (_text(scale, "real_distance/um") or "").lower()
    try:
        px_v, real_v = float(px or ""), float(real or "")  # a missing value fails like a bad one
    except ValueError:
        raise MapFormatError(
            f"{where}: <scale> needs numeric represented_distance/value and real_distance/value, "
            f"got {brief(px)} and {brief(real)}"
        ) from None
    if px_um not in ("pixel", "px", "pixels"):
        raise MapFormatError(f"{where}: <scale> represented_distance/um must be 'pixel', got {brief(px_um)}")
    if real_um not in _UNITS_M:
        raise MapFormatError(
            f"{where}: <scale> real_distance/um must be one of {', '.join(_UNITS_M)}, got {brief(real_um)}"
        )
    if not (np.isfinite(px_v) and np.isfinite(real_v) and px_v > 0 and real_v > 0):
        raise MapFormatError(f"{where}: <scale> values must be > 0, got {px_v} pixel = {real_v} {real_um}")
    return real_v * _UNITS_M[real_um] / px_v


def _point(p: ET.Element, where: str) -> tuple[float, float]:
    try:
        x, y = float(p.get("x", "")), float(p.get("y", ""))  # a missing attribute fails like a bad one
    except ValueError:
        raise MapFormatError(f"{where}: <point> needs numeric x and y, got {brief(p.attrib)}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise MapFormatError(f"{where}: <point> has a non-finite coordinate {brief(p.attrib)}")
    return x, y


def read_floorplan_xml(path: str | os.PathLike) -> FloorPlan:
    """Parse one floor-plan XML file; raises :class:`MapFormatError` naming file and field."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise MapFormatError(f"{where}: floor-plan file does not exist")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise MapFormatError(f"{where}: not well-formed XML ({err})") from err
    if root.tag != "building":
        raise MapFormatError(f"{where}: root element must be <building>, got <{root.tag}>")
    metres_per_px = _scale(root, where)
    space_nodes = root.findall("floor/spaces/space")
    if not space_nodes:
        raise MapFormatError(f"{where}: no <floor>/<spaces>/<space> elements")

    warnings: list[str] = []
    raw_spaces: list[tuple[str, str, str, list[tuple[float, float]]]] = []
    segments: dict[str, list[tuple[float, float]]] = {}
    portal_refs: dict[str, tuple[str, tuple[str, ...], str]] = {}
    all_ids: set[str] = set()
    for k, s in enumerate(space_nodes):
        sid = s.get("id")
        if not sid:
            raise MapFormatError(f"{where}: space #{k} has no id attribute")
        if sid in all_ids:
            raise MapFormatError(f"{where}: space id {sid} appears twice")
        all_ids.add(sid)
        label = _text(s, "labels/label") or ""
        pts = [_point(p, f"{where}: space {sid} bounding_polygon") for p in s.findall("bounding_polygon/point")]
        raw_spaces.append((sid, label, _text(s, "labels/type") or "", pts))
        for seg in s.findall("space_representation/linesegment"):
            seg_key = seg.get("id")
            seg_pts = [_point(p, f"{where}: linesegment {seg_key}") for p in seg.findall("point")]
            if seg_key and seg_pts:
                segments[seg_key] = seg_pts
        for portal in s.findall("portals/portal"):
            seg_id = _text(portal, "linesegment")
            targets = tuple(t.text.strip() for t in portal.findall("target/id") if t.text)
            if not seg_id:
                raise MapFormatError(f"{where}: a portal of space {sid} has no <linesegment>")
            if len(targets) != 2:
                raise MapFormatError(
                    f"{where}: portal {seg_id} of space {sid} must name 2 target spaces, got {len(targets)}"
                )
            portal_refs.setdefault(seg_id, (sid, targets, _text(portal, "type") or ""))

    all_pts = [p for *_, pts in raw_spaces for p in pts]
    if not all_pts:
        raise MapFormatError(f"{where}: no space has a bounding_polygon")
    xs = np.array([p[0] for p in all_pts])
    ys = np.array([p[1] for p in all_pts])
    minx, maxy = float(xs.min()), float(ys.max())

    def to_map(p: tuple[float, float]) -> tuple[float, float]:
        return ((p[0] - minx) * metres_per_px, (maxy - p[1]) * metres_per_px)

    spaces: list[PlanSpace] = []
    for sid, label, kind, pts in raw_spaces:
        poly = np.array([to_map(p) for p in pts], dtype=float)
        if len(poly) >= 3:
            x, y = poly[:, 0], poly[:, 1]
            area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
        else:
            area = 0.0
        if area <= 0.0:
            warnings.append(f"space {sid} ({label or 'no label'}): degenerate polygon with "
                            f"{len(pts)} point(s), skipped")
            continue
        spaces.append(PlanSpace(sid, label, tuple(map(tuple, poly)), kind))
    if not spaces:
        raise MapFormatError(f"{where}: every space polygon is degenerate (fewer than 3 points or no area; "
                             f"{len(raw_spaces)} space(s)); expected at least one space with an area")
    kept = {s.id for s in spaces}

    portals: list[PlanPortal] = []
    for seg_id, (owner, targets, ptype) in portal_refs.items():
        for t in targets:
            if t not in all_ids:
                raise MapFormatError(
                    f"{where}: portal {seg_id} (in space {owner}) targets space {t}, which does not exist"
                )
        if targets[0] == targets[1]:
            warnings.append(f"portal {seg_id} joins space {targets[0]} to itself, skipped")
            continue
        if not set(targets) <= kept:
            warnings.append(f"portal {seg_id}: joins a skipped space, skipped")
            continue
        line_pts = segments.get(seg_id)
        point = None
        if line_pts is None:
            warnings.append(f"portal {seg_id}: its linesegment is missing; placed on the shared wall")
        else:
            mx = sum(p[0] for p in line_pts) / len(line_pts)
            my = sum(p[1] for p in line_pts) / len(line_pts)
            point = to_map((mx, my))
        portals.append(PlanPortal(seg_id, (targets[0], targets[1]), point, ptype.upper() == "IMPLICIT"))

    return FloorPlan(
        name=path.stem,
        building_type=(_text(root, "building_type/main_type") or "").upper(),
        spaces=tuple(spaces),
        portals=tuple(portals),
        metres_per_source_unit=metres_per_px,
        source=str(path),
        warnings=tuple(warnings),
    )
