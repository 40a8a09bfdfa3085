"""The room-segmentation benchmark's score (Bormann et al. 2016).

* Recall of a ground-truth room = its largest overlap with one predicted segment / its size.
* Precision of a segment = its largest overlap with one ground-truth room / its size.
* Both are averaged over rooms (segments) of a map; maps are then averaged by the caller.
  Rooms and segments of at most ``min_pixels`` cells (100: the reference evaluation's
  threshold, 0.25 m² at 0.05 m) are left out.

Ground truth images mark room boundaries as dark lines on the map: a room is an 8-connected
component of pixels brighter than 250 (:func:`rooms_from_ground_truth`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..core.errors import MapValueError

if TYPE_CHECKING:
    from ..core.semantic_map import SemanticMap


@dataclass(frozen=True)
class Score:
    """Recall and precision of one segmentation, in [0, 1], with the counts behind them.

    ``matched``: ground-truth rooms whose best segment covers them one to one (intersection over
    union above 0.5, so no two rooms share a segment). Recall and precision are means over rooms and
    segments, blind to several small rooms merged into one large segment (each small room is
    wholly inside it: recall 1; one segment of many loses precision); ``matched`` is not."""

    recall: float
    precision: float
    n_rooms: int
    n_segments: int
    matched: int = 0


def rooms_from_ground_truth(grey: np.ndarray, *, threshold: int = 250) -> np.ndarray:
    """Ground-truth room labels (int32) of a benchmark GT image: 8-connected components of
    pixels with grey > ``threshold``; 0 elsewhere."""
    if grey.ndim != 2:
        raise MapValueError(f"ground truth must be a 2D grey image, got shape {grey.shape}")
    _, labels = cv2.connectedComponents((grey > threshold).astype(np.uint8), connectivity=8, ltype=cv2.CV_32S)
    return labels


def score(predicted: np.ndarray, truth: np.ndarray, *, min_pixels: int = 100) -> Score:
    """Benchmark recall and precision of ``predicted`` against ``truth`` (label images of one
    shape, 0 = no room). Parts of at most ``min_pixels`` cells are ignored on both sides.

    Examples
    --------
    >>> t = np.zeros((20, 20), int); t[:, :10] = 1; t[:, 10:] = 2
    >>> p = np.ones((20, 20), int)            # one segment for both rooms
    >>> s = score(p, t); (s.recall, s.precision, s.matched)
    (1.0, 0.5, 0)
    """
    if predicted.shape != truth.shape:
        raise MapValueError(f"prediction has shape {predicted.shape}, ground truth {truth.shape}")
    p = predicted.astype(np.int64).ravel()
    t = truth.astype(np.int64).ravel()
    if p.min(initial=0) < 0 or t.min(initial=0) < 0:
        raise MapValueError("labels must be >= 0")
    np_, nt = int(p.max(initial=0)) + 1, int(t.max(initial=0)) + 1
    p_size = np.bincount(p, minlength=np_)
    t_size = np.bincount(t, minlength=nt)
    keep_p = p_size > min_pixels
    keep_t = t_size > min_pixels
    keep_p[0] = keep_t[0] = False
    both = keep_p[p] & keep_t[t]
    pairs = np.bincount(t[both] * np_ + p[both], minlength=nt * np_).reshape(nt, np_)
    rooms = np.flatnonzero(keep_t)
    segs = np.flatnonzero(keep_p)
    recall = float(np.mean(pairs[rooms].max(axis=1) / t_size[rooms])) if len(rooms) else 1.0
    precision = float(np.mean(pairs[:, segs].max(axis=0) / p_size[segs])) if len(segs) else (
        1.0 if not len(rooms) else 0.0)
    if not len(rooms) and len(segs):
        precision = 0.0
    matched = 0
    if len(rooms) and len(segs):
        inter = pairs[rooms][:, segs]
        best = inter.argmax(axis=1)
        top = inter[np.arange(len(rooms)), best]
        matched = int((top > 0.5 * (t_size[rooms] + p_size[segs][best] - top)).sum())
    return Score(recall, precision, len(rooms), len(segs), matched)


def importer_truth(smap: SemanticMap) -> np.ndarray:
    """Ground-truth room labels (int32, ``(row, col)``) of a floor plan the importer rasterised,
    as the room benchmark scores its floors: the importer's room ids, with the spaces the plan
    joins by an *opening* (an implicit portal drawn with no wall) as one room, since nothing in
    the grid separates them, and the cells of opened walls (free cells next to another room's
    cell: door cells, which belong to both rooms) and non-free cells left out (0)."""
    from ..core.semantic_map import DoorKind

    truth = smap.room_labels.astype(np.int32)
    parent = {r: r for r in smap.rooms}

    def find(r: int) -> int:
        while parent[r] != r:
            r = parent[r]
        return r

    for d in smap.doors.values():
        if d.kind is DoorKind.OPENING and d.rooms[0] in parent and d.rooms[1] in parent:
            a, b = find(d.rooms[0]), find(d.rooms[1])
            parent[max(a, b)] = min(a, b)
    lut = np.zeros(int(truth.max(initial=0)) + 1, np.int32)
    for r in smap.rooms:
        if r < len(lut):
            lut[r] = find(r)
    truth = lut[truth]
    k = np.ones((3, 3), np.uint8)
    t32 = truth.astype(np.float32)
    mixed = (cv2.dilate(t32, k) != t32) | (cv2.erode(t32, k) != t32)
    return np.where(smap.grid.free & ~mixed, truth, 0)


def rooms_from_colour_ground_truth(rgb: np.ndarray) -> np.ndarray:
    """Ground-truth room labels (int32) of a colour GT image (ROSE²'s raw-map set): every
    colour is one room, black (0, 0, 0) is no room. Labels follow the colours' sorted order."""
    if rgb.ndim != 3 or rgb.shape[2] < 3:
        raise MapValueError(f"colour ground truth must be an (H, W, 3) image, got shape {rgb.shape}")
    a = rgb[..., :3].astype(np.int64)
    key = (a[..., 0] << 16) | (a[..., 1] << 8) | a[..., 2]
    colours, inv = np.unique(key, return_inverse=True)
    labels = inv.reshape(key.shape).astype(np.int32)
    return labels if colours[0] == 0 else labels + 1


def _dense(labels: np.ndarray) -> np.ndarray:
    """``labels`` renumbered 0..n-1 in id order (int64), 0 staying 0 ("no room")."""
    _ids, inv = np.unique(np.concatenate(([0], np.asarray(labels).ravel().astype(np.int64))), return_inverse=True)
    return inv[1:].reshape(np.shape(labels)).astype(np.int64)


def _major(ids: np.ndarray) -> int:
    """The most common value of ``ids`` (the smallest of ties), 0 when empty."""
    if ids.size == 0:
        return 0
    values, counts = np.unique(ids, return_counts=True)
    return int(values[int(np.argmax(counts))])


def id_stability(truth: list[np.ndarray], predicted: list[np.ndarray], *, min_pixels: int = 200,
                 min_share: float = 0.5, offsets: list[tuple[int, int]] | None = None) -> tuple[int, int]:
    """``(kept, total)`` over consecutive maps of a growing map: the ground-truth rooms found in
    both maps ``k`` and ``k + 1`` (matched one to one by overlap, sharing at least ``min_share``
    of the smaller, both larger than ``min_pixels``) whose predicted id — the id covering most
    of the room — is the same in both. ``offsets[k]`` is the ``(row, col)`` of map ``k``'s cell
    (0, 0) in map ``k + 1``; by default the images share their bottom-left cell.
    """
    from scipy.optimize import linear_sum_assignment

    kept = total = 0
    for k, (t0, t1, p0, p1) in enumerate(zip(truth[:-1], truth[1:], predicted[:-1], predicted[1:], strict=True)):
        r0, c0 = offsets[k] if offsets is not None else (t1.shape[0] - t0.shape[0], 0)
        rs, cs = max(0, r0), max(0, c0)
        re, ce = min(t1.shape[0], r0 + t0.shape[0]), min(t1.shape[1], c0 + t0.shape[1])
        if re <= rs or ce <= cs:
            continue
        # ids renumbered densely (0 stays 0): the matrices are sized by the number of rooms,
        # not by the largest id (16-bit ids may reach 65535)
        ta, tb = _dense(t0), _dense(t1)
        a, b = ta[rs - r0:re - r0, cs - c0:ce - c0], tb[rs:re, cs:ce]
        qa = p0[rs - r0:re - r0, cs - c0:ce - c0]
        qb = p1[rs:re, cs:ce]
        na, nb = int(ta.max(initial=0)) + 1, int(tb.max(initial=0)) + 1
        both = (a > 0) & (b > 0)
        inter = np.bincount(a[both] * nb + b[both], minlength=na * nb).reshape(na, nb)
        size_a = np.bincount(ta.ravel(), minlength=na)
        size_b = np.bincount(tb.ravel(), minlength=nb)
        rows, cols = linear_sum_assignment(inter, maximize=True)
        for i, j in zip(rows.tolist(), cols.tolist(), strict=True):
            if not (i and j) or size_a[i] <= min_pixels or size_b[j] <= min_pixels:
                continue
            if inter[i, j] < min_share * min(size_a[i], size_b[j]):
                continue
            total += 1
            kept += int(_major(qa[a == i]) > 0 and _major(qa[a == i]) == _major(qb[b == j]))
    return kept, total
