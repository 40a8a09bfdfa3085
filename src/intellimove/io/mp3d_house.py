"""Reader for Matterport3D ``.house`` files (ASCII 1.1), the annotation of one MP3D house.

One record per line, fields separated by spaces; the first field says what it is:

* ``H`` header (name, label, then counts: images, panoramas, vertices, surfaces, segments,
  objects, categories, regions, portals, levels, ...); the V, S, O, C, R, P and L lines must
  number what it declares, so a file cut at a line boundary is an error;
* ``L index nregions label px py pz xlo ylo zlo xhi yhi zhi ...`` a level;
* ``R index level 0 0 label px py pz xlo ylo zlo xhi yhi zhi height ...`` a region (room);
  ``label`` is a one-letter category code (:data:`REGION_CODES`);
* ``S index region 0 label px py pz nx ny nz xlo ylo zlo xhi yhi zhi ...`` a surface
  (label ``F``: a floor) and ``V index surface label px py pz nx ny nz ...`` its vertices, in
  order: the floor polygon of the region;
* ``P index region0 region1 label xlo ylo zlo xhi yhi zhi ...`` a portal between two regions;
* ``C index mapping_index name mpcat40_index mpcat40_name ...`` an object category;
* ``O index region category px py pz a0x a0y a0z a1x a1y a1z r0 r1 r2 ...`` an object: an
  oriented box (centre, two unit axes, the third is their cross product, half-sizes);
* ``E`` segments, ``I`` images, ``A`` and the ``ASCII`` line: ignored.

Coordinates are metres, z up: x, y become the map frame. :func:`read_house` returns a
:class:`HouseFile` that :func:`intellimove.pipeline.import_house` turns into a bundle.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ..core.errors import MapFormatError, brief
from .floorplan import FloorPlan, PlanPortal, PlanSpace

#: Matterport3D region category codes -> (MP3D name, IntelliMove category).
REGION_CODES: dict[str, tuple[str, str]] = {
    "a": ("bathroom", "bathroom"),
    "b": ("bedroom", "bedroom"),
    "c": ("closet", "storage"),
    "d": ("dining room", "dining room"),
    "e": ("entryway/foyer/lobby", "lobby"),
    "f": ("family room", "living room"),
    "g": ("garage", "storage"),
    "h": ("hallway", "corridor"),
    "i": ("library", "library"),
    "j": ("laundry room", "utility room"),
    "k": ("kitchen", "kitchen"),
    "l": ("living room", "living room"),
    "m": ("meeting room", "conference room"),
    "n": ("lounge", "living room"),
    "o": ("office", "office"),
    "p": ("porch/terrace", "balcony"),
    "r": ("recreation room", "living room"),
    "s": ("stairs", "stairs"),
    "t": ("toilet", "bathroom"),
    "u": ("utility room", "utility room"),
    "v": ("tv room", "living room"),
    "w": ("gym", "gym"),
    "x": ("outdoor", "balcony"),
    "y": ("balcony", "balcony"),
    "z": ("other room", "room"),
    "B": ("bar", "room"),
    "C": ("classroom", "classroom"),
    "D": ("dining booth", "dining room"),
    "S": ("spa/sauna", "bathroom"),
    "Z": ("junk", "room"),
    "-": ("no label", "room"),
}
#: mpcat40 classes that are the building, not objects in it (doors become doors).
STRUCTURAL: frozenset[str] = frozenset({
    "void", "wall", "floor", "ceiling", "door", "window", "stairs", "column", "beam", "railing", "unlabeled",
})
#: Raw category names that mark an annotation as unusable.
UNUSABLE: frozenset[str] = frozenset({"unknown", "remove", "delete", "void", ""})

_MIN_FIELDS = {"H": 13, "R": 15, "S": 17, "V": 6, "P": 11, "C": 6, "O": 16, "L": 13}
#: Record kinds whose count the H line declares, by field index (images, panoramas and
#: segments are not read, and files often hold only some of them).
_DECLARED = {"V": (5, "vertices"), "S": (6, "surfaces"), "O": (8, "objects"), "C": (9, "categories"),
             "R": (10, "regions"), "P": (11, "portals"), "L": (12, "levels")}


@dataclass(frozen=True)
class HouseObject:
    """An annotated object: ``label`` (the raw category name with ``#`` as spaces), map-frame
    centre ``x, y`` (m), ``yaw`` (rad) of its longer horizontal axis, ``size`` (length, width,
    height; m) and its ``region`` index. The box's height above the floor is not kept: a
    semantic map's objects stand on the floor."""

    index: int
    label: str
    x: float
    y: float
    yaw: float
    size: tuple[float, float, float]
    region: int


@dataclass(frozen=True, eq=False)
class HouseFile:
    """A parsed house: the chosen level as a :class:`FloorPlan` (spaces = regions, ids
    ``region <k>``; portals from ``P`` lines, or from door objects when the file has none),
    the objects of that level and what was left out."""

    plan: FloorPlan
    objects: tuple[HouseObject, ...]
    level: int
    levels: int
    portal_source: str  # "portals" or "door objects"
    skipped: dict[str, int] = field(default_factory=dict)


def _floats(fields: list[str], start: int, n: int, where: str, what: str) -> list[float]:
    try:
        values = [float(v) for v in fields[start:start + n]]
    except ValueError:
        shown = brief(' '.join(fields[start:start + n]))
        raise MapFormatError(f"{where}: {what} must be numbers, got {shown}") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise MapFormatError(f"{where}: {what} must be {n} finite numbers")
    return values


def _int(value: str, where: str, what: str) -> int:
    try:
        return int(value)
    except ValueError:
        raise MapFormatError(f"{where}: {what} must be an integer, got {brief(value)}") from None


def looks_like_house(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a Matterport ``.house`` file (suffix, or the ``ASCII`` first line)."""
    p = Path(path)
    if p.suffix.lower() == ".house":
        return True
    if not p.is_file():
        return False
    with p.open("rb") as f:
        return f.read(8).startswith(b"ASCII 1.")


def _inside(poly: np.ndarray, x: float, y: float) -> bool:
    """Even-odd point-in-polygon test (map frame)."""
    xs, ys = poly[:, 0], poly[:, 1]
    xj, yj = np.roll(xs, 1), np.roll(ys, 1)
    cross = ((ys > y) != (yj > y)) & (x < (xj - xs) * (y - ys) / np.where(yj == ys, 1e-12, yj - ys) + xs)
    return bool(np.count_nonzero(cross) % 2)


def read_house(path: str | os.PathLike, *, level: int | None = None, infer_openings: bool = True) -> HouseFile:
    """Parse a ``.house`` file; ``level`` picks the level (default: the first, with a
    warning when there are more). Raises :class:`MapFormatError` naming the file and line.

    Without ``P`` lines, doors come from door objects (see :func:`_openings` for
    ``infer_openings``)."""
    path = Path(path)
    if not path.is_file():
        raise MapFormatError(f"{path}: house file does not exist")
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError as err:
        raise MapFormatError(f"{path}: not a Matterport .house text file") from err
    if not lines or not lines[0].startswith("ASCII 1."):
        raise MapFormatError(f"{path}:1: expected the 'ASCII 1.1' line of a Matterport .house file")
    regions: dict[int, tuple[int, str, tuple[float, float, float, float], int]] = {}
    surfaces: dict[int, tuple[int, int]] = {}  # surface -> (region, line)
    vertices: dict[int, list[tuple[float, float]]] = {}
    portals: list[tuple[int, int, int, list[float], int]] = []
    categories: dict[int, tuple[str, str]] = {}
    raw_objects: list[tuple[list[str], int]] = []
    levels: list[int] = []
    header: tuple[list[str], int] | None = None
    found = dict.fromkeys(_DECLARED, 0)
    for n, line in enumerate(lines[1:], start=2):
        f = line.split()
        if not f:
            continue
        kind, where = f[0], f"{path}:{n}"
        if kind in _MIN_FIELDS and len(f) < _MIN_FIELDS[kind]:
            raise MapFormatError(f"{where}: a {kind} line needs at least {_MIN_FIELDS[kind]} fields, got {len(f)} "
                                 "(truncated file?)")
        if kind in found:
            found[kind] += 1
        if kind == "H":
            header = (f, n)
        elif kind == "L":
            levels.append(_int(f[1], where, "level index"))
        elif kind == "R":
            idx, lev = _int(f[1], where, "region index"), _int(f[2], where, "region level")
            if idx in regions:
                raise MapFormatError(f"{where}: region {idx} is defined twice (first on line {regions[idx][3]})")
            box = _floats(f, 9, 6, where, "region box")
            regions[idx] = (lev, f[5], (box[0], box[1], box[3], box[4]), n)
        elif kind == "S" and f[4] == "F":  # floors only (Matterport labels other surfaces too)
            surfaces[_int(f[1], where, "surface index")] = (_int(f[2], where, "surface region"), n)
        elif kind == "V":
            s = _int(f[2], where, "vertex surface")
            x, y = _floats(f, 4, 2, where, "vertex position")
            vertices.setdefault(s, []).append((x, y))
        elif kind == "P":
            portals.append((_int(f[1], where, "portal index"), _int(f[2], where, "portal region0"),
                            _int(f[3], where, "portal region1"), _floats(f, 5, 6, where, "portal box"), n))
        elif kind == "C":
            categories[_int(f[1], where, "category index")] = (f[3], f[5])
        elif kind == "O":
            raw_objects.append((f, n))
    _check_counts(path, header, found)
    if not regions:
        raise MapFormatError(f"{path}: no R (region) lines: nothing to make rooms of")
    levels = sorted(set(levels) | {lev for lev, *_ in regions.values()})
    warnings: list[str] = []
    if level is None:
        level = levels[0]
        if len(levels) > 1:
            warnings.append(f"{len(levels)} levels ({', '.join(map(str, levels))}); imported level {level}")
    elif level not in levels:
        raise MapFormatError(f"{path}: no level {level} (levels: {', '.join(map(str, levels))})")

    floor_of: dict[int, list[tuple[float, float]]] = {}
    for s, (region, line_no) in sorted(surfaces.items()):
        poly = vertices.get(s, [])
        if region not in regions:
            raise MapFormatError(f"{path}:{line_no}: surface {s} names region {region}, which does not exist")
        if len(poly) >= 3 and (region not in floor_of or _area(poly) > _area(floor_of[region])):
            if region in floor_of:
                warnings.append(f"region {region}: several floor surfaces; used the largest")
            floor_of[region] = poly
    spaces = []
    for idx, (lev, code, bbox, _) in sorted(regions.items()):
        if lev != level:
            continue
        name, category = REGION_CODES.get(code, (code, "room"))
        if code not in REGION_CODES:
            warnings.append(f"region {idx}: unknown region code {brief(code)}, category 'room'")
        outline = floor_of.get(idx)
        if outline is None:
            warnings.append(f"region {idx} ({name}): no floor surface; used its bounding box")
            outline = [(bbox[0], bbox[1]), (bbox[2], bbox[1]), (bbox[2], bbox[3]), (bbox[0], bbox[3])]
        spaces.append(PlanSpace(f"region {idx}", name, tuple(outline), code, category))
    space_ids = {s.id for s in spaces}

    def obb(f: list[str], where: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        v = _floats(f, 4, 12, where, "object box (centre, axes, radii)")
        c, a0, a1, r = np.array(v[0:3]), np.array(v[3:6]), np.array(v[6:9]), np.array(v[9:12])
        axes = np.stack([a0, a1, np.cross(a0, a1)])
        return c, axes, np.abs(r)

    objects: list[HouseObject] = []
    doors: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]] = []
    skipped: dict[str, int] = {}
    for f, n in raw_objects:
        where = f"{path}:{n}"
        region, cat = _int(f[2], where, "object region"), _int(f[3], where, "object category")
        raw, mpcat = categories.get(cat, ("", "unlabeled"))
        if cat >= 0 and cat not in categories:
            raise MapFormatError(f"{where}: object {f[1]} names category {cat}, which no C line defines")
        if region in regions and regions[region][0] != level:
            continue
        c, axes, r = obb(f, where)
        if mpcat == "door":
            doors.append((c, axes, r, n))
            continue
        if mpcat in STRUCTURAL or raw.lower() in UNUSABLE:
            why = mpcat if mpcat in STRUCTURAL else raw or "no category"
            skipped[why] = skipped.get(why, 0) + 1
            continue
        up = int(np.argmax(np.abs(axes[:, 2])))
        flat = [k for k in range(3) if k != up]
        k_long = max(flat, key=lambda k: r[k])
        k_short = flat[0] if flat[1] == k_long else flat[1]
        yaw = math.atan2(axes[k_long, 1], axes[k_long, 0])
        if yaw <= -math.pi / 2 or yaw > math.pi / 2:
            yaw -= math.copysign(math.pi, yaw)
        objects.append(HouseObject(_int(f[1], where, "object index"), raw.replace("#", " ").strip().lower(),
                                   float(c[0]), float(c[1]), round(float(yaw), 6),
                                   (round(2 * float(r[k_long]), 4), round(2 * float(r[k_short]), 4),
                                    round(2 * float(r[up]), 4)),
                                   region))

    plan_portals: list[PlanPortal] = []
    if portals:
        source = "portals"
        for idx, r0, r1, box, n in portals:
            a, b = f"region {r0}", f"region {r1}"
            if r0 not in regions or r1 not in regions:
                raise MapFormatError(f"{path}:{n}: portal {idx} joins region {r0} and {r1}; one does not exist")
            if a not in space_ids or b not in space_ids or r0 == r1:
                continue
            width = max(abs(box[3] - box[0]), abs(box[4] - box[1]))
            point = ((box[0] + box[3]) / 2, (box[1] + box[4]) / 2)
            plan_portals.append(PlanPortal(f"portal {idx}", (a, b), point, width=width if width > 0.3 else None))
    else:
        source = "door objects"
        polys = [(s.id, np.array(s.polygon)) for s in spaces]
        outside = 0
        for c, axes, r, n in doors:
            up = int(np.argmax(np.abs(axes[:, 2])))
            flat = [k for k in range(3) if k != up]
            k_long = max(flat, key=lambda k: r[k])
            normal = axes[next(k for k in flat if k != k_long), :2]
            normal = normal / (np.linalg.norm(normal) or 1.0)
            hits = []  # (distance from the centre, region) along the door's normal, both ways
            for t in np.arange(-0.8, 0.81, 0.05):
                x, y = c[:2] + t * normal
                sid = next((sid for sid, poly in polys if _inside(poly, x, y)), None)
                if sid is not None:
                    hits.append((abs(t), sid))
            hits.sort()
            first = hits[0][1] if hits else None
            second = next((sid for _, sid in hits if sid != first), None)
            sides = [first, second]
            if sides[0] is None or sides[1] is None or sides[0] == sides[1]:
                outside += 1
                continue
            plan_portals.append(PlanPortal(f"door object line {n}", (sides[0], sides[1]),
                                           (float(c[0]), float(c[1])), width=round(2 * float(r[k_long]), 3)))
        if outside:
            skipped["doors to the outside or within one region"] = outside
        warnings.append(f"no P (portal) lines; {len(plan_portals)} portals from {len(doors)} door objects")
        if infer_openings:
            plan_portals += _openings(spaces, plan_portals, warnings)
    if not spaces:
        raise MapFormatError(f"{path}: level {level} has no regions")
    plan = FloorPlan(path.stem, "RESIDENTIAL", tuple(spaces), tuple(plan_portals), 1.0, str(path), tuple(warnings))
    return HouseFile(plan, tuple(objects), level, len(levels), source, skipped)


def _check_counts(path: Path, header: tuple[list[str], int] | None, found: dict[str, int]) -> None:
    """The H line's declared counts against the lines found: a cut file fails here."""
    if header is None:
        raise MapFormatError(f"{path}: no H (header) line: not a complete Matterport .house file")
    f, n = header
    for kind, (k, what) in _DECLARED.items():
        declared = _int(f[k], f"{path}:{n}", f"H line {what} count")
        if declared != found[kind]:
            hint = " (truncated file?)" if found[kind] < declared else ""
            raise MapFormatError(f"{path}: H line declares {declared} {what}, found {found[kind]}{hint}")


def _area(poly: list[tuple[float, float]]) -> float:
    p = np.array(poly)
    return 0.5 * abs(float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(p[:, 1], np.roll(p[:, 0], -1))))


#: Two floor polygons closer than this (m) along a stretch face each other across at most a
#: thin partition: candidates for an inferred opening.
CONTACT_GAP = 0.2
#: Shortest such stretch (m) that can be an opening.
CONTACT_LENGTH = 0.8


def _clip(p: np.ndarray, q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float] | None:
    """The parameter interval ``[t0, t1]`` of segment ``p + t (q - p)``, ``t`` in [0, 1], inside the
    box ``lo``..``hi`` (Liang-Barsky), or ``None`` when the segment misses the box."""
    t0, t1 = 0.0, 1.0
    for k in range(2):
        d = float(q[k] - p[k])
        if d == 0.0:
            if not lo[k] <= p[k] <= hi[k]:
                return None
            continue
        a, b = (float(lo[k] - p[k]) / d, float(hi[k] - p[k]) / d)
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        if t0 > t1:
            return None
    return t0, t1


def _contact(a: np.ndarray, b: np.ndarray, step: float = 0.02) -> tuple[np.ndarray, np.ndarray]:
    """Points along polygon ``a``'s boundary within :data:`CONTACT_GAP` of polygon ``b``'s,
    and their distances to it (m). Each edge of ``a`` is sampled every ``step`` metres, but only
    where it passes near ``b``'s bounding box: the work follows the contact, not the edges'
    length (a vertex a billion metres out costs nothing here; the raster check refuses it)."""
    lo, hi = b.min(axis=0) - (CONTACT_GAP + step), b.max(axis=0) + (CONTACT_GAP + step)
    pts = [np.zeros((0, 2))]
    for p, q in zip(a, np.roll(a, -1, axis=0), strict=True):
        span = _clip(p, q, lo, hi)
        if span is None:
            continue
        n = max(2, int(np.linalg.norm(q - p) / step))
        k = np.arange(math.ceil(span[0] * n), min(n - 1, math.floor(span[1] * n)) + 1)  # t = k / n, as before
        pts.append(p + (k * (1.0 / n))[:, None] * (q - p))  # the very samples np.linspace gave
    s = np.concatenate(pts)
    best = np.full(len(s), np.inf)
    with np.errstate(over="ignore", invalid="ignore"):  # an edge of 1e300 m: no contact (NaN), no warning
        for p, q in zip(b, np.roll(b, -1, axis=0), strict=True):
            pq = q - p
            t = np.clip(((s - p) @ pq) / max(float(pq @ pq), 1e-12), 0.0, 1.0)
            best = np.fmin(best, np.linalg.norm(s - (p + t[:, None] * pq), axis=1))
    keep = best <= CONTACT_GAP
    return s[keep], best[keep]


def _openings(spaces: list[PlanSpace], portals: list[PlanPortal], warnings: list[str]) -> list[PlanPortal]:
    """Openings between regions that door objects leave unconnected.

    Matterport annotates door *leaves*, not doorless openings, so open-plan rooms (living,
    dining, kitchen) often have no door object between them. While the regions fall into
    several connected parts, the pair of regions of two different parts whose floor polygons
    run within :data:`CONTACT_GAP` of each other over at least :data:`CONTACT_LENGTH`, with the
    smallest mean gap there (the thinnest partition), is joined by an implicit portal in the
    middle of that stretch, as wide as the stretch (at most 3 m). Each is reported in
    ``warnings``.
    """
    ids = [s.id for s in spaces]
    at = {sid: k for k, sid in enumerate(ids)}
    joined = [(at[p.spaces[0]], at[p.spaces[1]]) for p in portals]

    def parts() -> np.ndarray:  # connected part of each region over the portals so far
        a, b = np.array(joined, dtype=np.int64).reshape(-1, 2).T
        adjacency = csr_matrix((np.ones(len(a)), (a, b)), shape=(len(ids), len(ids)))
        return connected_components(adjacency, directed=False)[1]

    part = parts()
    polys = {s.id: np.array(s.polygon, dtype=float) for s in spaces}
    cands = []
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            pts, gaps = _contact(polys[a], polys[b])
            length = len(pts) * 0.02
            if length >= CONTACT_LENGTH:
                mid = pts[int(np.argmin(np.linalg.norm(pts - pts.mean(axis=0), axis=1)))]
                cands.append((float(gaps.mean()), length, a, b, mid))
    out = []
    for gap, length, a, b, mid in sorted(cands, key=lambda c: (c[0], -c[1])):
        if part[at[a]] == part[at[b]]:
            continue
        joined.append((at[a], at[b]))
        part = parts()
        out.append(PlanPortal(f"inferred opening {a} - {b}", (a, b), (float(mid[0]), float(mid[1])), True,
                              round(min(length, 3.0), 3)))
        warnings.append(f"inferred an opening between {a} and {b} ({length:.2f} m of floor edges "
                        f"{gap:.2f} m apart on average, no door object)")
    return out
