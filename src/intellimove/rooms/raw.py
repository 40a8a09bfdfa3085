"""Preparing a raw SLAM map for room segmentation: specks, the exterior, gaps in walls.

A map a robot builds with a laser is not a clean floor plan. Inside the rooms, sensor noise and
clutter leave specks of non-free cells; walls are seen in part, with gaps; through open doors and
windows the laser sees free space *outside* the building, which the map records as fans of thin
free rays in unknown space. This stage runs before any segmentation method (:func:`prepare`):

* ``space`` — the free cells plus the small non-free specks they enclose (at most
  ``speck_fill`` m² each), so that noise does not narrow passages or split rooms, minus the
  virtual walls that close gaps in the wall lines (raw maps only, below); the segmentation runs
  on this mask, and its labels are then cut back to the free cells and grown over the cells
  under the virtual walls;
* ``exterior`` — free cells recognised as outside the building envelope, left out of the rooms
  (label 0, no door) and reported as exterior.

**Envelope and exterior** (after ROSE², Luperto et al., RA-L 2022: the building is what its
walls enclose; laser rays are not rooms):

1. *Envelope.* The obstacle cells (seen, not unknown) are dilated by a disk of diameter
   ``envelope_gap`` — bridging windows, doors and unseen stretches of the outer walls up to that
   width — their holes filled, and eroded back (:func:`envelope`): the building's footprint.
2. *Rays.* The solid free space is what survives a morphological opening of ``space`` with a
   disk of diameter ``ray_width`` (a laser ray is narrower; a room, a corridor or a doorway is
   wider). Free cells outside the envelope more than ``ray_reach`` from the solid space are rays
   seen through an opening: exterior, if the solid part nearest them lies mostly inside the
   envelope (or is small). Rays *inside* the envelope (into a room not yet explored) stay: they
   are that room, seen in part; so do rays next to a large solid part outside it (the envelope
   did not close there: a building seen in part).
3. *Fans.* Solid parts outside the envelope of at most ``fan_area`` m² (the dense start of a fan
   of rays outside a window) are exterior too; larger ones stay rooms, so an envelope that does
   not close costs no room.

**Repairs of a raw map**, applied when the map shows a SLAM map's traces — at least
``raw_frontier`` of its free space's border touches unknown cells (:func:`frontier_share`; a plan's
free space ends at walls):

4. *Specks*, now up to ``raw_speck_fill`` m² (a SLAM map's noise is coarser than a plan's).
5. *Wall lines* (ROSE²'s dominant directions): straight wall pieces found by the Hough transform
   along the dominant direction and its perpendicular are grouped into lines; gaps of at most
   ``line_gap`` m between the pieces of a well supported line are closed, unless the free space
   runs on for ``passage`` m on both sides across the gap (a corridor, not an opening in a wall):
   :func:`wall_lines`. Rooms seen through a wide opening, or with a wall seen only in part, stay
   apart from the corridor.
6. *Cut corridors* (after the segmentation): two segments whose contact is at least ``join``
   times the widest disk that fits in the narrower of the two are one space cut by noise, not two
   rooms behind a door (a door is narrower than the spaces beside it): :func:`join_passages`.
7. *Furniture cuts* (after the segmentation): two segments that touch along a stretch longer than
   ``wide_contact`` m (wider than a door) are one room, unless seen wall continues that stretch's
   line beyond both of its ends (a wall seen in pieces between two rooms): a furnished room that
   the segmentation cut from a desk to a wall is one room again (:func:`join_wide_contacts`).

Without unknown cells (a clean plan, an image read with every non-free grey an obstacle) none of
this changes anything but the specks. All lengths are metres, areas square metres, masks
``(row, col)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..core.grid import distance_to_zero
from ._common import cells, cells2, disk


@dataclass(frozen=True, eq=False)
class Prepared:
    """The result of :func:`prepare`: ``space`` (bool, the mask to segment) and ``exterior``
    (bool, free cells outside the building), both ``(row, col)`` of the grid's shape, and
    ``raw``: whether the map shows a SLAM map's traces (unknown space inside the building), so
    that the repairs of wall gaps and cut corridors apply."""

    space: np.ndarray
    exterior: np.ndarray
    raw: bool


#: Defaults of :func:`prepare` (metres / square metres / fractions), reported with the segmentation.
DEFAULTS: dict[str, float] = {"speck_fill": 0.05, "raw_speck_fill": 0.25, "ray_width": 0.4, "ray_reach": 0.4,
                              "fan_area": 4.0, "envelope_gap": 4.0, "line_gap": 5.0, "passage": 3.0,
                              "raw_frontier": 0.02, "join": 0.7, "wide_contact": 1.4}


def fill_specks(free: np.ndarray, max_cells: float) -> np.ndarray:
    """``free`` plus every non-free 8-connected part of at most ``max_cells`` cells that does not
    touch the image border (noise and clutter specks enclosed by free space)."""
    if max_cells <= 0:
        return free
    blocked = np.pad(~free, 1, constant_values=True).astype(np.uint8)
    _n, labels, stats, _ = cv2.connectedComponentsWithStats(blocked, connectivity=8, ltype=cv2.CV_32S)
    comp = np.asarray(labels, np.int32)  # (no copy) the integer type cv2's stubs do not promise
    small = stats[:, cv2.CC_STAT_AREA] <= max_cells
    small[0] = False
    small[comp[0, 0]] = False
    if not small.any():
        return free
    return free | small[comp[1:-1, 1:-1]]


def _reach(space: np.ndarray, p: np.ndarray, d: np.ndarray, steps: int) -> np.ndarray:
    """For points ``p`` ((k, 2) x, y cells) and unit directions ``d`` ((k, 2)), the number of
    cells of ``space`` passed before the first cell that is not (at most ``steps``)."""
    t = np.arange(1, steps + 1)
    xs = np.round(p[:, None, 0] + d[:, None, 0] * t).astype(int)
    ys = np.round(p[:, None, 1] + d[:, None, 1] * t).astype(int)
    h, w = space.shape
    ok = (xs >= 0) & (xs < w) & (ys >= 0) & (ys < h)
    inside = np.zeros(xs.shape, bool)
    inside[ok] = space[ys[ok], xs[ok]]
    blocked = ~inside
    return np.where(blocked.any(axis=1), blocked.argmax(axis=1), steps)


def _passage(space: np.ndarray, p0: tuple[float, float], p1: tuple[float, float], normal: tuple[float, float],
             depth: float) -> bool:
    """Whether the free space runs on for ``depth`` cells on both sides of the segment
    ``p0``-``p1`` (x, y cells), across it (median over three points along it)."""
    f = np.array([0.25, 0.5, 0.75])
    pts = np.stack([p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1])], axis=1)
    n = np.array(normal, float)
    steps = int(math.ceil(depth)) + 1
    plus = _reach(space, pts, np.tile(n, (3, 1)), steps)
    minus = _reach(space, pts, np.tile(-n, (3, 1)), steps)
    return bool(np.median(np.minimum(plus, minus)) >= depth)


def wall_lines(obstacle: np.ndarray, resolution: float, *, gap: float, support: float = 2.0,
               piece: float = 0.5, tolerance_deg: float = 5.0, space: np.ndarray | None = None,
               passage: float = 3.0) -> np.ndarray:
    """Virtual walls across the gaps of the building's wall lines (after ROSE²).

    Straight wall pieces of at least ``piece`` m are found with the probabilistic Hough
    transform; the dominant wall direction (the length-weighted mode of their angles modulo
    90 degrees) and its perpendicular keep the pieces within ``tolerance_deg`` of them. Pieces
    on one line (offsets within 0.15 m) form a wall line; on a line whose pieces add up to
    ``support`` m or more, each gap of at most ``gap`` m between consecutive pieces is drawn
    closed — unless, given ``space``, the free space runs on for ``passage`` m or more on
    both sides of the gap, across it (the gap is then a passage along a corridor, not an
    opening in a wall). Returns the mask of the drawn cells.
    """
    out = np.zeros(obstacle.shape, np.uint8)
    px = cells(piece, resolution)
    segs = cv2.HoughLinesP(obstacle.astype(np.uint8), 1, math.pi / 180, max(5, int(px * 0.6)),
                           minLineLength=max(3, int(px)), maxLineGap=max(1, int(cells(0.2, resolution))))
    if segs is None or not len(segs):
        return out.astype(bool)
    segs = np.asarray(segs).reshape(-1, 4).astype(np.float64)
    x0, y0, x1, y1 = segs[:, 0], segs[:, 1], segs[:, 2], segs[:, 3]
    ang = np.arctan2(y1 - y0, x1 - x0) % math.pi
    length = np.hypot(x1 - x0, y1 - y0)
    folded = np.degrees(ang) % 90.0
    hist = np.bincount(np.round(folded).astype(int) % 90, weights=length, minlength=90)
    smooth = hist + np.roll(hist, 1) + np.roll(hist, -1)
    dom = math.radians(float(np.argmax(smooth)))
    tol = math.radians(tolerance_deg)
    for theta in (dom, dom + math.pi / 2):
        diff = np.abs((ang - theta + math.pi / 2) % math.pi - math.pi / 2)
        sel = diff <= tol
        if not sel.any():
            continue
        c, s_ = math.cos(theta), math.sin(theta)
        t0 = x0[sel] * c + y0[sel] * s_
        t1 = x1[sel] * c + y1[sel] * s_
        rho = (-(x0[sel] + x1[sel]) * s_ + (y0[sel] + y1[sel]) * c) / 2.0
        lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
        order = np.argsort(rho)
        rho, lo, hi = rho[order], lo[order], hi[order]
        breaks = np.flatnonzero(np.diff(rho) > cells(0.15, resolution)) + 1
        for idx in np.split(np.arange(len(rho)), breaks):
            if (hi[idx] - lo[idx]).sum() < cells(support, resolution) or len(idx) < 2:
                continue
            r = float(np.median(rho[idx]))
            iv = sorted(zip(lo[idx].tolist(), hi[idx].tolist(), strict=True))
            end = iv[0][1]
            for a, b in iv[1:]:
                if a > end and a - end <= cells(gap, resolution):
                    p0 = (end * c - r * s_, end * s_ + r * c)
                    p1 = (a * c - r * s_, a * s_ + r * c)
                    if space is None or not _passage(space, p0, p1, (-s_, c), cells(passage, resolution)):
                        cv2.line(out, (int(round(p0[0])), int(round(p0[1]))), (int(round(p1[0])), int(round(p1[1]))),
                                 1, 2)
                end = max(end, b)
    return out.astype(bool)


def frontier_share(free: np.ndarray, unknown: np.ndarray) -> float:
    """The share of the free space's border cells (free cells with a non-free 8-neighbour)
    that touch an unknown cell: near 0 for a plan, whose free space ends at walls; large for
    a SLAM map, whose free space also ends where the sensor stopped seeing."""
    k = np.ones((3, 3), np.uint8)
    border = free & (cv2.erode(free.astype(np.uint8), k, borderType=cv2.BORDER_CONSTANT, borderValue=0) == 0)
    front = border & (cv2.dilate(unknown.astype(np.uint8), k) > 0)
    return float(front.sum()) / max(int(border.sum()), 1)


def _max_pool(mask: np.ndarray, f: int) -> np.ndarray:
    """``mask`` as uint8 on cells ``f`` times larger: a coarse cell is set if any of its cells is."""
    if f <= 1:
        return mask.astype(np.uint8)
    h, w = mask.shape
    hp, wp = -(-h // f) * f, -(-w // f) * f
    padded = np.zeros((hp, wp), np.uint8)
    padded[:h, :w] = mask
    grown = cv2.dilate(padded, np.ones((f, f), np.uint8), anchor=(f - 1, f - 1), borderType=cv2.BORDER_CONSTANT,
                       borderValue=0)
    return np.ascontiguousarray(grown[f - 1::f, f - 1::f])


def envelope(obstacle: np.ndarray, resolution: float, gap: float) -> np.ndarray:
    """The building's footprint: ``obstacle`` dilated by a disk of diameter ``gap`` (m), so
    that gaps up to that width close, its holes filled (flood fill from outside the image),
    then eroded by the same disk. Worked out at about 0.1 m per cell (a coarse cell is an
    obstacle if any of its cells is)."""
    f = max(1, int(0.1 / resolution + 1e-9))
    h, w = obstacle.shape
    coarse = _max_pool(obstacle, f)
    r = cells(gap, resolution * f) / 2.0
    margin = int(np.ceil(r)) + 2
    big = np.pad(coarse, margin)
    kernel = disk(r)
    flood = cv2.dilate(big, kernel) if r >= 1 else big.copy()
    mask = np.zeros((flood.shape[0] + 2, flood.shape[1] + 2), np.uint8)
    cv2.floodFill(flood, mask, (0, 0), 2)
    filled = (flood != 2).astype(np.uint8)
    if r >= 1:
        filled = cv2.erode(filled, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    inside = filled[margin:-margin, margin:-margin].astype(bool)
    if f > 1:
        inside = np.repeat(np.repeat(inside, f, axis=0), f, axis=1)[:h, :w]
    return inside


def prepare(free: np.ndarray, resolution: float, unknown: np.ndarray | None = None, *,
            speck_fill: float = DEFAULTS["speck_fill"], ray_width: float = DEFAULTS["ray_width"],
            ray_reach: float = DEFAULTS["ray_reach"], fan_area: float = DEFAULTS["fan_area"],
            envelope_gap: float = DEFAULTS["envelope_gap"], line_gap: float = DEFAULTS["line_gap"],
            raw_frontier: float = DEFAULTS["raw_frontier"], raw_speck_fill: float = DEFAULTS["raw_speck_fill"],
            passage: float = DEFAULTS["passage"]) -> Prepared:
    """The space to segment and the exterior of a raw map (module docstring).

    Parameters
    ----------
    free : (H, W) bool array
        Free cells.
    resolution : float
        Cell size in metres.
    unknown : (H, W) bool array, optional
        Unknown cells (neither free nor seen occupied); without them nothing is exterior.
    speck_fill : float
        Enclosed non-free specks of at most this area (m²) count as free space (0: none).
    ray_width : float
        Free parts narrower than this (m) are rays, not rooms (0: no exterior at all).
    ray_reach : float
        Ray cells outside the envelope farther than this (m) from the solid free space are exterior.
    fan_area : float
        Solid free parts outside the envelope of at most this area (m²) are exterior.
    envelope_gap : float
        The widest opening (m) in the outer walls that the envelope bridges.
    line_gap, passage : float
        Gaps of at most ``line_gap`` (m) in the building's wall lines are closed while
        segmenting, except where the free space runs on for ``passage`` m on both sides
        (:func:`wall_lines`; ``line_gap`` 0: none). The free cells under them join a room after.
    raw_speck_fill : float
        On a raw SLAM map, specks up to this area (m²; the benchmark's own speck size, 100 px
        at 0.05 m) count as free space instead of ``speck_fill``.
    raw_frontier : float
        The map is a raw SLAM map — and its wall gaps are closed — when at least this share
        of the free space's border cells touch unknown cells (:func:`frontier_share`; at most
        0.5 % on the 48 rasterised office floors, 36-83 % on the Intel and Bremen SLAM maps).
    """
    space = fill_specks(free, cells2(speck_fill, resolution))
    exterior = np.zeros(free.shape, bool)
    if unknown is None or not unknown.any() or not free.any():
        return Prepared(space, exterior, False)
    inside_env = envelope(~free & ~unknown, resolution, envelope_gap)
    raw = frontier_share(free, unknown) >= raw_frontier
    if raw and raw_speck_fill > speck_fill:  # a SLAM map's noise specks are larger
        space = fill_specks(free, cells2(raw_speck_fill, resolution))
    if raw and line_gap > 0:
        space = space & ~wall_lines(~space & ~unknown, resolution, gap=line_gap, space=space, passage=passage)
    outside = ~inside_env
    r = cells(ray_width, resolution) / 2.0
    if ray_width <= 0 or r < 1.0 or not (outside & free).any():
        return Prepared(space, exterior, raw)
    solid = cv2.morphologyEx(space.astype(np.uint8), cv2.MORPH_OPEN, disk(r)).astype(bool)
    if not solid.any():
        return Prepared(space, exterior, raw)
    # every cell's distance (cells) to the solid free space, and which solid part is nearest
    far, labels = cv2.distanceTransformWithLabels((~solid).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5,
                                                  labelType=cv2.DIST_LABEL_CCOMP)
    part = np.asarray(labels, np.int32)
    n = int(part.max()) + 1
    size = np.bincount(part[solid], minlength=n)
    inside = np.bincount(part[solid & ~outside], minlength=n)
    # a solid part mostly inside the envelope anchors it: rays from it that leave the envelope
    # went through an opening of the outer walls. Rays nearest a large part outside the
    # envelope mean the envelope did not close there (a building seen in part): they stay.
    anchored = inside * 2 >= size
    small = size <= cells2(fan_area, resolution)
    exterior = free & outside & (far > cells(ray_reach, resolution)) & (anchored | small)[part]
    if fan_area > 0:
        fans = solid & outside & (small & ~anchored)[part]
        if fans.any():  # with the thin cells next to them (the rays' roots)
            fans = cv2.dilate(fans.astype(np.uint8), disk(cells(ray_reach, resolution))).astype(bool)
            exterior |= free & outside & fans
    return Prepared(space & ~exterior, exterior, raw)


def join_passages(labels: np.ndarray, space: np.ndarray, resolution: float, ratio: float) -> np.ndarray:
    """Merge adjacent segments whose contact is at least ``ratio`` times the widest disk that
    fits in the narrower of the two (a corridor cut into pieces, not a door: a door is
    narrower than the spaces on both of its sides). ``labels`` ``(row, col)`` int32 on
    ``space``, renumbered 1..N."""
    from ._common import adjacency

    top = int(labels.max(initial=0))
    if top < 2 or ratio <= 0:
        return labels
    dist = distance_to_zero(space, border_is_zero=True)
    widest = np.zeros(top + 1, np.float64)  # on every other cell: the maximum to a cell
    np.maximum.at(widest, labels[::2, ::2].ravel(), dist[::2, ::2].ravel().astype(np.float64))
    widest *= 2.0
    return _join(labels, [(a, b) for (a, b), c in adjacency(labels).items() if c >= ratio * min(widest[a], widest[b])])


def _join(labels: np.ndarray, pairs: list[tuple[int, int]]) -> np.ndarray:
    """``labels`` with each pair's two segments one (the smallest id of a group names it),
    renumbered 1..N."""
    from ._common import relabel

    parent = np.arange(int(labels.max(initial=0)) + 1, dtype=np.int64)

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = int(parent[i])
        return i

    for a, b in pairs:
        ra, rb = find(a), find(b)
        if ra != rb:
            parent[max(ra, rb)] = min(ra, rb)
    roots = np.array([find(i) for i in range(len(parent))], np.int64)
    return relabel(roots[labels])


def join_wide_contacts(labels: np.ndarray, wall: np.ndarray, resolution: float, width: float, *,
                       reach: float = 0.6, band: float = 0.15, share: float = 0.5) -> np.ndarray:
    """Merge adjacent segments that touch along a stretch longer than ``width`` m (its ends
    farther apart than that) that is not a gap in a wall: a room cut across by its furniture,
    not two rooms. A stretch is a gap in a wall when seen ``wall`` cells continue its line
    beyond both of its ends (within ``band`` m of the line on at least ``share`` of the first
    ``reach`` m): a wall seen in pieces between two rooms keeps them apart; a cut from a piece
    of furniture to a wall has the wall across its line and the furniture's unseen inside
    beyond its other end. ``labels`` ``(row, col)`` int32, renumbered 1..N."""
    top = int(labels.max(initial=0))
    if top < 2 or width <= 0:
        return labels
    limit = width / resolution
    n_reach = max(2, round(reach / resolution))
    offsets = np.arange(-round(band / resolution), round(band / resolution) + 1)
    pairs = []
    for (a, b), p in _contacts(labels).items():
        lo, hi = p.min(axis=0), p.max(axis=0)
        if math.hypot(*(hi - lo)) <= limit:
            continue  # no stretch of it can be that long
        img = np.zeros(tuple(hi - lo + 1), np.uint8)
        img[p[:, 0] - lo[0], p[:, 1] - lo[1]] = 1
        _n, comp, stats, _ = cv2.connectedComponentsWithStats(img, connectivity=8)
        which = comp[p[:, 0] - lo[0], p[:, 1] - lo[1]]
        long = np.flatnonzero(np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]) > limit)
        if any(min(line_sides(p[which == k].astype(np.float64), wall, n_reach, offsets)) < share
               for k in long if k > 0):
            pairs.append((a, b))
    return _join(labels, pairs)


def line_sides(points: np.ndarray, wall: np.ndarray, n_reach: int, offsets: np.ndarray) -> tuple[float, float]:
    """The share of the ``n_reach`` cells beyond each end of the line through ``points``
    (``(n, 2)`` ``(row, col)``, along their principal axis) that have a ``wall`` cell within
    ``offsets`` (cells) across the line."""
    h, w = wall.shape
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    u = vt[0]
    v = np.array([-u[1], u[0]])
    along = (points - centre) @ u
    out = []
    for sign, end in ((1.0, float(along.max())), (-1.0, float(-along.min()))):
        t = centre + sign * u * (end + 1.0 + np.arange(n_reach))[:, None]
        pts = t[:, None, :] + offsets[None, :, None] * v[None, None, :]
        r = np.clip(np.rint(pts[..., 0]).astype(np.intp), 0, h - 1)
        c = np.clip(np.rint(pts[..., 1]).astype(np.intp), 0, w - 1)
        out.append(float(wall[r, c].any(axis=1).mean()))
    return out[0], out[1]


def _contacts(labels: np.ndarray) -> dict[tuple[int, int], np.ndarray]:
    """The cells (``(n, 2)`` int, ``(row, col)``) of segment ``a`` that touch segment ``b``
    (4-neighbours) and of ``b`` that touch ``a``, per pair ``(a < b)``."""
    out: dict[tuple[int, int], list[np.ndarray]] = {}
    for a, b, dr, dc in ((labels[:, :-1], labels[:, 1:], 0, 1), (labels[:-1, :], labels[1:, :], 1, 0)):
        m = (a != b) & (a > 0) & (b > 0)
        rr, cc = np.nonzero(m)
        if not len(rr):
            continue
        x, y = a[m].astype(np.int64), b[m].astype(np.int64)
        keys = np.minimum(x, y) << 32 | np.maximum(x, y)
        order = np.argsort(keys, kind="stable")
        keys, rr, cc = keys[order], rr[order], cc[order]
        starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
        for s, e in zip(starts, np.r_[starts[1:], len(keys)], strict=True):
            k = int(keys[s])
            both = np.concatenate([np.column_stack([rr[s:e], cc[s:e]]), np.column_stack([rr[s:e] + dr, cc[s:e] + dc])])
            out.setdefault((k >> 32, k & 0xFFFFFFFF), []).append(both)
    return {k: np.unique(np.concatenate(v), axis=0) for k, v in out.items()}
