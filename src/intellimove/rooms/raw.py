"""Preparing a raw SLAM map for room segmentation: specks, and the exterior seen through windows.

A map a robot builds with a laser is not a clean floor plan. Inside the rooms, sensor noise and
clutter leave specks of non-free cells; through open doors and windows the laser sees free
space *outside* the building, which the map records as fans of thin free rays in unknown space.
This stage runs before any segmentation method (:func:`prepare`) and returns:

* ``space`` — the free cells plus the small non-free specks they enclose (at most
  ``speck_fill`` m² each), so that noise does not narrow passages or split rooms; the
  segmentation runs on this mask and its labels are then cut back to the free cells;
* ``exterior`` — free cells recognised as outside the building envelope, which are left out
  of the rooms (label 0) and reported as exterior.

The exterior is what lies outside the **building envelope**, after the idea of ROSE² (Luperto et
al., RA-L 2022) that the building is what its walls enclose and laser rays are not rooms:

1. **Envelope.** The obstacle cells (seen, not unknown) are closed with a disk of diameter
   ``envelope_gap`` — bridging windows, doors and unseen stretches of the outer walls up to that
   width — and the holes of the result are filled: the envelope is the building's footprint.
2. **Rays.** The solid free space is what survives a morphological opening of ``space`` with a
   disk of diameter ``ray_width`` (a laser ray is narrower; a room, a corridor or a doorway is
   wider). Free cells outside the envelope that are more than ``ray_reach`` from the solid
   space are rays seen through an opening: exterior, if the solid part nearest them lies
   mostly inside the envelope (or is small). Rays *inside* the envelope (into a room not yet
   explored) stay: they are the room, seen partly; so do rays next to a large solid part
   outside it (the envelope did not close there: a building seen in part).
3. **Fans.** Solid parts outside the envelope of at most ``fan_area`` m² (the dense start of a
   fan of rays outside a window) are exterior too. Larger ones stay rooms, so an envelope
   that does not close (an outer wall never seen) costs no room.

Without unknown cells (a clean plan, an image read with every non-free grey as an obstacle)
every non-free cell is an obstacle, the envelope covers the whole grid, and nothing is exterior.
All lengths are metres, areas square metres, masks ``(row, col)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ._common import cells, cells2, disk


@dataclass(frozen=True, eq=False)
class Prepared:
    """The result of :func:`prepare`: ``space`` (bool, the mask to segment) and ``exterior``
    (bool, free cells outside the building), both ``(row, col)`` of the grid's shape."""

    space: np.ndarray
    exterior: np.ndarray


#: Defaults of :func:`prepare` (metres / square metres / fractions), reported with the segmentation.
DEFAULTS: dict[str, float] = {"speck_fill": 0.05, "ray_width": 0.4, "ray_reach": 0.4, "fan_area": 4.0,
                              "envelope_gap": 4.0}


def fill_specks(free: np.ndarray, max_cells: float) -> np.ndarray:
    """``free`` plus every non-free 8-connected part of at most ``max_cells`` cells that does not
    touch the image border (noise and clutter specks enclosed by free space)."""
    if max_cells <= 0:
        return free
    blocked = np.pad(~free, 1, constant_values=True).astype(np.uint8)
    _n, comp, stats, _ = cv2.connectedComponentsWithStats(blocked, connectivity=8, ltype=cv2.CV_32S)
    small = stats[:, cv2.CC_STAT_AREA] <= max_cells
    small[0] = False
    small[comp[0, 0]] = False
    if not small.any():
        return free
    return free | small[comp[1:-1, 1:-1]]


def envelope(obstacle: np.ndarray, resolution: float, gap: float) -> np.ndarray:
    """The building's footprint: ``obstacle`` closed with a disk of diameter ``gap`` (m), its
    holes filled (flood fill from outside the image). Worked out at about 0.1 m per cell
    (a coarse cell is an obstacle if any of its cells is)."""
    f = max(1, int(0.1 / resolution + 1e-9))
    h, w = obstacle.shape
    if f > 1:
        hp, wp = -(-h // f) * f, -(-w // f) * f
        padded = np.zeros((hp, wp), np.uint8)
        padded[:h, :w] = obstacle
        coarse = padded.reshape(hp // f, f, wp // f, f).max(axis=(1, 3))
    else:
        coarse = obstacle.astype(np.uint8)
    r = cells(gap, resolution * f) / 2.0
    margin = int(np.ceil(r)) + 2
    big = np.pad(coarse, margin)
    closed = cv2.morphologyEx(big, cv2.MORPH_CLOSE, disk(r)) if r >= 1 else big
    flood = closed.copy()
    mask = np.zeros((flood.shape[0] + 2, flood.shape[1] + 2), np.uint8)
    cv2.floodFill(flood, mask, (0, 0), 2)
    inside = (flood != 2)[margin:-margin, margin:-margin]
    if f > 1:
        inside = np.repeat(np.repeat(inside, f, axis=0), f, axis=1)[:h, :w]
    return inside


def prepare(free: np.ndarray, resolution: float, unknown: np.ndarray | None = None, *,
            speck_fill: float = DEFAULTS["speck_fill"], ray_width: float = DEFAULTS["ray_width"],
            ray_reach: float = DEFAULTS["ray_reach"], fan_area: float = DEFAULTS["fan_area"],
            envelope_gap: float = DEFAULTS["envelope_gap"]) -> Prepared:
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
    """
    space = fill_specks(free, cells2(speck_fill, resolution))
    exterior = np.zeros(free.shape, bool)
    r = cells(ray_width, resolution) / 2.0
    if unknown is None or not unknown.any() or ray_width <= 0 or r < 1.0 or not free.any():
        return Prepared(space, exterior)
    outside = ~envelope(~free & ~unknown, resolution, envelope_gap)
    if not (outside & free).any():
        return Prepared(space, exterior)
    solid = cv2.morphologyEx(space.astype(np.uint8), cv2.MORPH_OPEN, disk(r)).astype(bool)
    if not solid.any():
        return Prepared(space, exterior)
    # every cell's distance (cells) to the solid free space, and which solid part is nearest
    far, part = cv2.distanceTransformWithLabels((~solid).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_5,
                                                labelType=cv2.DIST_LABEL_CCOMP)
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
    return Prepared(space & ~exterior, exterior)
