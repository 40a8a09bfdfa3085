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

import cv2
import numpy as np

from ..core.errors import MapValueError


@dataclass(frozen=True)
class Score:
    """Recall and precision of one segmentation, in [0, 1], with the counts behind them."""

    recall: float
    precision: float
    n_rooms: int
    n_segments: int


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
    >>> s = score(p, t); (s.recall, s.precision)
    (1.0, 0.5)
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
    return Score(recall, precision, len(rooms), len(segs))
