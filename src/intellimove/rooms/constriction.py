"""Constriction segmentation (IntelliMove's own method).

A room is a basin of the clearance map (distance to the nearest obstacle) and a door is a
*constriction*: a passage clearly narrower than the spaces on both of its sides. The method
builds the merge tree of the clearance's upper level sets and cuts it at constrictions:

1. **Clutter.** Obstacle parts that stand free (not joined to the walls) and are small (at
   most ``clutter_area`` m² and ``clutter_length`` m across) are furniture or clutter, not
   structure: they count as free while the rooms are found (their cells stay unlabelled at
   the end). Longer free-standing parts, such as wall pieces between two doors, stay.
2. **Level sets.** The clearance is thresholded at levels from ``door_width / 2`` down to
   ``min_door_width / 2`` in steps of ``step`` metres. Every part above the top level is a
   space that no door-sized passage splits; a part that first appears at a lower level is a
   new space (a small room) with its peak clearance.
3. **Merging.** When, going down one level, a part of the level set joins several spaces,
   they are joined by a pass of clearance ``s`` (at least this level). A space stays apart
   from the widest space of the part (its *elder*) only if the pass is a door: its own peak
   clearance is at least ``s + margin`` and at least ``room_width / 2``, and the elder's peak
   is at least ``constriction`` times ``s``. Otherwise the space merges into the elder
   (union-find); where several rooms meet at once, it merges at the end into the neighbour it
   touches most.
4. **Labels.** Each cell rising above a level takes the space of its part if that part holds
   a single space; the rest of the free space is filled by a wavefront from these seeds, so
   the boundaries fall in the middle of the constrictions. Parts smaller than
   ``room_area_min`` then join the neighbour they touch most.

Steps 1-3 run at ``work_resolution`` (a coarse cell is free only if all its fine cells are),
the final labels at the grid's own resolution.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ._common import adjacency, cells, cells2, clearance, grow, label_unreached, merge_small, relabel


def declutter(free: np.ndarray, max_cells: float, max_length_cells: float) -> np.ndarray:
    """``free`` plus the obstacle parts that stand free (do not touch the image border, so
    they are not the outside or a wall joined to it), cover at most ``max_cells`` cells and
    whose bounding box's diagonal is at most ``max_length_cells`` (an upper bound on their
    length in any direction, so a wall piece of that length or more always stays)."""
    if max_cells <= 0 or max_length_cells <= 0:
        return free
    obstacle = np.pad(~free, 1, constant_values=True)
    _n, labels, stats, _ = cv2.connectedComponentsWithStats(obstacle.astype(np.uint8), connectivity=8,
                                                           ltype=cv2.CV_32S)
    comp = np.asarray(labels, np.int32)  # (no copy) the integer type cv2's stubs do not promise
    diagonal = np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
    clutter = (stats[:, cv2.CC_STAT_AREA] <= max_cells) & (diagonal <= max_length_cells)
    clutter[0] = False
    clutter[comp[0, 0]] = False  # the part that holds the border
    if not clutter.any():
        return free
    return free | clutter[comp[1:-1, 1:-1]]


def _pool(free: np.ndarray, f: int) -> np.ndarray:
    """Coarse free mask: a coarse cell is free only if all its ``f x f`` fine cells are."""
    if f == 1:
        return free
    h, w = free.shape
    padded = np.zeros((-(-h // f) * f, -(-w // f) * f), np.uint8)
    padded[:h, :w] = free
    eroded = cv2.erode(padded, np.ones((f, f), np.uint8), anchor=(0, 0), borderType=cv2.BORDER_CONSTANT,
                       borderValue=0)
    return eroded[::f, ::f].astype(bool)


def _upsample(coarse: np.ndarray, f: int, h: int, w: int) -> np.ndarray:
    """A coarse image repeated ``f x f`` times and cut to ``h x w``."""
    if f == 1:
        return coarse
    hc, wc = coarse.shape
    src = coarse.view(np.uint8) if coarse.dtype == bool else coarse
    out = cv2.resize(src, (wc * f, hc * f), interpolation=cv2.INTER_NEAREST)[:h, :w]
    return out.view(bool) if coarse.dtype == bool else out


def merge_tree_seeds(free: np.ndarray, dist: np.ndarray, levels: list[float], *, ratio: float,
                     margin: float, half_door: float, room_clearance: float) -> tuple[np.ndarray, list[int]]:
    """Seed labels of the spaces that constrictions keep apart (module docstring, 2-4).

    ``dist`` and every length are in cells; ``levels`` descend. Returns the seeds and the
    seed ids that are no room of their own but met several rooms at once: they are to merge
    into the neighbour they touch most once the labels are complete.
    """
    deferred: list[int] = []
    dead: set[int] = set()
    seeds = np.zeros(free.shape, np.int32)
    peak: list[float] = [0.0]
    rep_r: list[int] = [0]
    rep_c: list[int] = [0]
    parent: list[int] = [0]

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    # every part of a level set holds a local maximum of the clearance (its own peak):
    # the maxima, highest first, give each new part its peak and a cell inside it
    # one number type for every comparison with the levels (the clearance is float32), so
    # that a cell is above a level in the level set exactly when its band says so
    lv = np.asarray(levels, dtype=dist.dtype)
    peaks = free & (dist >= cv2.dilate(dist, np.ones((3, 3), np.uint8))) & (dist > lv[-1])
    pr, pc = np.nonzero(peaks)
    pv = dist[pr, pc]
    order = np.argsort(-pv, kind="stable")
    pr, pc, pv = pr[order], pc[order], pv[order]
    # the free cells in order of the first level they are above (a stable sort of small ints)
    flat_free = np.flatnonzero(free.ravel())
    band = len(lv) - np.searchsorted(lv[::-1], dist.ravel()[flat_free], side="left")
    by_band = flat_free[np.argsort(band.astype(np.int16), kind="stable")]
    band_end = np.searchsorted(np.sort(band), np.arange(1, len(levels) + 1), side="left")
    seeds_flat = seeds.ravel()
    for li, t in enumerate(lv.tolist()):
        n, comp = cv2.connectedComponents((dist > t).astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
        if n <= 1:
            continue
        # spaces already known, and the part of this level that holds each
        ids = np.arange(1, len(parent))
        part = comp[np.asarray(rep_r[1:], int), np.asarray(rep_c[1:], int)] if len(ids) else np.zeros(0, int)
        owned = np.zeros(n, bool)
        owned[part] = True
        owned[0] = True
        new = np.flatnonzero(~owned)
        if len(new):
            k = int(np.searchsorted(-pv, -t, side="left"))  # the maxima above t
            where = comp[pr[:k], pc[:k]]
            is_new = np.zeros(n, bool)
            is_new[new] = True
            first = np.unique(where[is_new[where]], return_index=True)[1]
            idx = np.flatnonzero(is_new[where])[first]  # highest maximum of each new part
            new = where[idx]
            for i in idx.tolist():
                parent.append(len(parent))
                peak.append(float(pv[i]))
                rep_r.append(int(pr[i]))
                rep_c.append(int(pc[i]))
            part = np.concatenate([part, new]).astype(int)
        # merge decisions inside each part that holds several spaces
        s = t  # the pass lies between this level and the one above: its lower bound
        by_part: dict[int, list[int]] = {}
        dead_in: dict[int, set[int]] = {}
        for sid, k in zip(range(1, len(parent)), part.tolist(), strict=True):
            root = find(sid)
            if root in dead:
                dead_in.setdefault(k, set()).add(root)
                continue
            lst = by_part.setdefault(k, [])
            if root not in lst:
                lst.append(root)
        lut = np.zeros(n, np.int32)
        for k, roots in by_part.items():
            if len(roots) > 1:
                roots.sort(key=lambda r: -peak[r])
                elder = roots[0]
                alive = [elder]
                absorbed: list[int] = []
                for r in roots[1:]:
                    door = (s <= half_door and peak[r] >= s + margin and peak[elder] >= ratio * s
                            and peak[r] >= room_clearance)
                    (alive if door else absorbed).append(r)
                if len(alive) > 1:  # which room an absorbed space joins is decided at the end
                    deferred.extend(absorbed)
                    dead.update(absorbed)
                    continue
                for r in absorbed:
                    parent[r] = elder
            if roots:
                lut[k] = roots[0]
                for d in dead_in.get(k, ()):  # the rooms it met are one now: it joins that one
                    parent[d] = roots[0]
                    dead.discard(d)
        lut[0] = 0
        # cells that rose above the level now: the space of their part, if it holds one
        cells_now = by_band[band_end[li - 1] if li else 0: band_end[li]]
        value = lut[comp.ravel()[cells_now]]
        keep = value > 0
        seeds_flat[cells_now[keep]] = value[keep]
    root_of = np.array([find(i) for i in range(len(parent))], np.int32)
    return root_of[seeds], sorted({int(root_of[d]) for d in deferred if d in dead})


def merge_into_neighbours(labels: np.ndarray, ids: list[int]) -> np.ndarray:
    """Merge each segment in ``ids`` into the neighbour it shares the most contact with
    (largest first, so chains resolve); segments with no neighbour stay."""
    if not ids:
        return labels
    contact = adjacency(labels)
    nbrs: dict[int, dict[int, int]] = {}
    for (a, b), c in contact.items():
        nbrs.setdefault(a, {})[b] = c
        nbrs.setdefault(b, {})[a] = c
    parent = np.arange(int(labels.max(initial=0)) + 1, dtype=np.int32)
    todo = set(ids)
    for s in ids:
        options = {t: c for t, c in nbrs.get(s, {}).items() if t not in todo} or nbrs.get(s, {})
        if not options:
            continue
        t = max(options.items(), key=lambda kv: kv[1])[0]
        parent[parent == s] = parent[t]
        todo.discard(s)
        for u, c in nbrs.pop(s).items():
            nbrs[u].pop(s, None)
            if u != t:
                nbrs[u][t] = nbrs[u].get(t, 0) + c
                nbrs.setdefault(t, {})[u] = nbrs[t].get(u, 0) + c
    return parent[labels]


def segment(free: np.ndarray, resolution: float, *, door_width: float = 1.4, min_door_width: float = 0.3,
            constriction: float = 1.5, margin: float = 0.1, step: float = 0.05, room_area_min: float = 1.0,
            clutter_area: float = 1.0, clutter_length: float = 1.2,
            room_width: float = 0.8, work_resolution: float = 0.1, speck_area: float = 0.25) -> np.ndarray:
    """Room labels (int32, 0 = no room) of the boolean ``(row, col)`` mask ``free``.

    Parameters
    ----------
    free : (H, W) bool array
        Free cells.
    resolution : float
        Cell size in metres.
    door_width, min_door_width : float
        Widest and narrowest passage (m) that can be a door between two rooms.
    constriction : float
        The wider of the two spaces beside a door is at least this many times wider than it.
    margin : float
        The narrower space beside a door is at least this much (m) wider, in clearance, than it.
    step : float
        Spacing (m) of the clearance levels.
    room_area_min : float
        Parts smaller than this (m²) join the neighbour they touch most.
    clutter_area, clutter_length : float
        Free-standing obstacle parts of at most this area (m²) and length (m) are furniture
        or clutter, ignored while segmenting (0: keep every obstacle).
    room_width : float
        A space narrower than this everywhere (m) is no room of its own.
    work_resolution : float
        Cell size (m) for the level sets; the grid's own if that is coarser.
    speck_area : float
        Free components of at most this area (m²) with no room are noise and stay 0.
    """
    f = max(1, int(work_resolution / resolution + 1e-9))
    h, w = free.shape
    res_c = resolution * f
    # clutter is found on the coarse grid (a coarse cell is an obstacle if any of its cells
    # is); the fine cells it covers count as free space too
    coarse_free = _pool(free, f)
    coarse = declutter(coarse_free, cells2(clutter_area, res_c), cells(clutter_length, res_c))
    clutter = coarse & ~coarse_free
    space = free | _upsample(clutter, f, h, w) if clutter.any() else free
    dist = clearance(coarse)
    top, bottom = door_width / 2.0, min_door_width / 2.0
    n_levels = max(1, math.floor((top - bottom) / step + 1e-9) + 1)
    levels = [cells(top - i * step, res_c) for i in range(n_levels)]
    seeds, deferred = merge_tree_seeds(coarse, dist, levels, ratio=constriction, margin=cells(margin, res_c),
                                       half_door=cells(top, res_c) + 1e-6,
                                       room_clearance=cells(room_width / 2.0, res_c))
    seeds = grow(seeds, coarse)  # the coarse free space, then up to the fine grid
    seeds = merge_into_neighbours(seeds, deferred)
    seeds = relabel(merge_small(seeds, cells2(room_area_min, res_c)))
    labels = grow(np.where(space, _upsample(seeds, f, h, w), 0), space)
    labels = np.where(free, labels, 0)
    if (free & (labels == 0)).any():  # cells that only furniture linked to a room
        labels = grow(labels, free)
    labels = label_unreached(labels, free, cells2(speck_area, resolution))
    return relabel(labels)
