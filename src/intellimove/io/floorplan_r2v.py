"""Reader for R2V vector floor plans (Liu et al., "Raster-to-Vector", ICCV 2017).

One element per line, tab-separated: ``x1 y1 x2 y2 category a b`` in pixels of the original
raster (x right, y **down**); see ``docs/floorplans.md``. ``wall`` and ``door`` rows are line
segments (a door lies on a wall and covers the opening), room-type rows (``bedroom``,
``kitchen``, ...) are small label boxes somewhere inside their room, icon rows (``toilet``,
``bathtub``, ...) are fixture boxes, and ``point`` rows are ignored.

The files store no scale. :func:`estimate_scale` estimates pixels per metre from objects of
known size: ordinary doors (types 1, 2, 4 and 5, one leaf, taken as 0.8 m wide), toilets
(0.8 m long side), bathtubs (1.33 m) and washing basins (0.7 m); the estimate is the median
of those per-object ratios, which is robust to a few odd ones.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import MapFormatError, brief

#: Room-label categories of the R2V vocabulary (the original loader's list).
ROOM_LABELS: frozenset[str] = frozenset({
    "living_room", "kitchen", "bedroom", "bathroom", "restroom", "washing_room", "office", "closet",
    "balcony", "corridor", "dining_room", "laundry_room", "PS",
})
#: Fixture icons.
ICONS: frozenset[str] = frozenset({
    "bathtub", "cooking_counter", "toilet", "entrance", "washing_basin", "special", "stairs",
})
#: Door symbol types that are one ordinary leaf wide (observed: median ~0.8 m).
ORDINARY_DOOR_TYPES: frozenset[int] = frozenset({1, 2, 4, 5})
#: Known sizes (m) used by :func:`estimate_scale`: door width, icon long side.
KNOWN_SIZES_M: dict[str, float] = {"door": 0.8, "toilet": 0.8, "bathtub": 1.33, "washing_basin": 0.7}


@dataclass(frozen=True)
class R2VSegment:
    """A wall or door: pixel end points, symbol type ``a`` and variant ``b``; ``line`` is
    the 1-based line of the file."""

    x1: float
    y1: float
    x2: float
    y2: float
    kind: str
    a: int
    b: int
    line: int

    @property
    def length(self) -> float:
        return math.hypot(self.x2 - self.x1, self.y2 - self.y1)


@dataclass(frozen=True)
class R2VBox:
    """A room label box or fixture icon box in pixels (``x1 <= x2``, ``y1 <= y2``)."""

    x1: float
    y1: float
    x2: float
    y2: float
    kind: str
    a: int
    b: int
    line: int

    @property
    def center(self) -> tuple[float, float]:
        return ((self.x1 + self.x2) / 2.0, (self.y1 + self.y2) / 2.0)

    @property
    def long_side(self) -> float:
        return max(self.x2 - self.x1, self.y2 - self.y1)


@dataclass(frozen=True)
class R2VPlan:
    """A parsed R2V file (pixels, y down) and its estimated scale."""

    name: str
    source: str
    walls: tuple[R2VSegment, ...]
    doors: tuple[R2VSegment, ...]
    labels: tuple[R2VBox, ...]
    icons: tuple[R2VBox, ...]
    pixels_per_metre: float
    scale_method: str
    warnings: tuple[str, ...] = ()


#: Largest coordinate (image pixels) a plan row may hold: R2V plans are drawn on images of a few
#: thousand pixels; a million is already absurd, and refusing it keeps every span finite.
MAX_COORDINATE = 1e6


def _num(text: str, where: str, field: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise MapFormatError(f"{where}: {field} must be a number, got {brief(text)}") from None
    if not math.isfinite(v):
        raise MapFormatError(f"{where}: {field} must be finite, got {brief(text)}")
    return v


def _int(text: str, where: str, field: str) -> int:
    v = _num(text, where, field)
    if v != int(v):
        raise MapFormatError(f"{where}: {field} must be an integer, got {brief(text)}")
    return int(v)


def looks_like_r2v(path: str | os.PathLike) -> bool:
    """Whether ``path`` holds R2V rows (checks the first non-empty lines, not the suffix)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            head = [ln for ln in (f.readline() for _ in range(20)) if ln.strip()]
    except OSError:
        return False
    if not head:
        return False
    known = ROOM_LABELS | ICONS | {"wall", "door", "point"}
    for ln in head[:5]:
        parts = ln.rstrip("\r\n").split("\t")
        if len(parts) < 7 or parts[4] not in known:
            return False
    return True


def estimate_scale(doors: list[R2VSegment] | tuple[R2VSegment, ...],
                   icons: list[R2VBox] | tuple[R2VBox, ...]) -> tuple[float, str]:
    """``(pixels per metre, how)`` from ordinary doors and fixtures of known size (see the
    module docstring); raises :class:`MapFormatError` when the plan holds none of them."""
    ratios = [d.length / KNOWN_SIZES_M["door"] for d in doors if d.a in ORDINARY_DOOR_TYPES and d.length > 0]
    n_doors = len(ratios)
    ratios += [i.long_side / KNOWN_SIZES_M[i.kind] for i in icons if i.kind in KNOWN_SIZES_M and i.long_side > 0]
    if not ratios:
        raise MapFormatError("no ordinary door (type 1, 2, 4, 5) and no toilet, bathtub or washing basin "
                             "to estimate the scale from; give --pixels-per-metre")
    ppm = float(np.median(ratios))
    return ppm, (f"median of {len(ratios)} size ratios ({n_doors} ordinary doors at 0.8 m, "
                 f"{len(ratios) - n_doors} fixtures of known size)")


def read_r2v(path: str | os.PathLike, *, pixels_per_metre: float | None = None) -> R2VPlan:
    """Parse one R2V file; raises :class:`MapFormatError` naming the file, line and field.

    ``pixels_per_metre`` overrides the estimated scale.
    """
    path = Path(path)
    if not path.is_file():
        raise MapFormatError(f"{path}: floor-plan file does not exist")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise MapFormatError(f"{path}: not UTF-8 text ({err})") from None
    walls: list[R2VSegment] = []
    doors: list[R2VSegment] = []
    labels: list[R2VBox] = []
    icons: list[R2VBox] = []
    warnings: list[str] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip():
            continue
        where = f"{path}:{n}"
        parts = raw.rstrip("\r\n").split("\t")
        while parts and parts[-1] == "":
            parts.pop()
        if len(parts) == 6 and parts[4].strip() in ROOM_LABELS | ICONS:  # a real file drops an icon's b
            warnings.append(f"line {n}: 6 fields, the variant b is missing; taken as 1")
            parts.append("1")
        if len(parts) != 7:
            raise MapFormatError(f"{where}: expected 7 tab-separated fields (x1 y1 x2 y2 category a b), "
                                 f"got {len(parts)}")
        x1, y1, x2, y2 = (_num(parts[i], where, name) for i, name in enumerate(("x1", "y1", "x2", "y2")))
        for name, v in (("x1", x1), ("y1", y1), ("x2", x2), ("y2", y2)):
            if abs(v) > MAX_COORDINATE:
                raise MapFormatError(f"{where}: {name} is {v:.4g} px, beyond the +-{MAX_COORDINATE:.0e} px of any "
                                     "plan image; expected image pixel coordinates")
        kind = parts[4].strip()
        a, b = _int(parts[5], where, "a"), _int(parts[6], where, "b")
        if kind in ("wall", "door"):
            seg = R2VSegment(x1, y1, x2, y2, kind, a, b, n)
            if seg.length == 0:
                warnings.append(f"line {n}: zero-length {kind}, ignored")
                continue
            (walls if kind == "wall" else doors).append(seg)
        elif kind in ROOM_LABELS or kind in ICONS:
            box = R2VBox(min(x1, x2), min(y1, y2), max(x1, x2), max(y1, y2), kind, a, b, n)
            (labels if kind in ROOM_LABELS else icons).append(box)
        elif kind == "point":
            continue
        else:
            raise MapFormatError(f"{where}: unknown category {brief(kind)} (expected wall, door, point, a room "
                                 f"label such as bedroom or an icon such as toilet)")
    if not walls:
        raise MapFormatError(f"{path}: no wall rows")
    if pixels_per_metre is not None:
        if not (math.isfinite(pixels_per_metre) and pixels_per_metre > 0):
            raise MapFormatError(f"{path}: pixels per metre must be > 0, got {pixels_per_metre}")
        ppm, how = float(pixels_per_metre), "given"
    else:
        try:
            ppm, how = estimate_scale(doors, icons)
        except MapFormatError as err:
            raise MapFormatError(f"{path}: {err}") from None
    return R2VPlan(path.stem, str(path), tuple(walls), tuple(doors), tuple(labels), tuple(icons), ppm, how,
                   tuple(warnings))
