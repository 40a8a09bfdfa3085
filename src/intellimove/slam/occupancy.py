"""Occupancy-grid mapping by ray casting: hit counts or log-odds (Moravec & Elfes; Thrun et al. 9.2).

Every beam is a ray from the laser's position (map frame) to its end point, traced cell by
cell with Bresenham's algorithm (OpenCV's ``polylines`` on a per-scan mask, sub-cell
precise). Per scan, each cell a ray passed through gets ``logit(p_miss)`` added to its
log-odds and each cell holding a return gets ``logit(p_hit)`` (a cell that is both within one
scan counts as a hit; a cell is updated at most once per scan, so cells near the sensor,
crossed by many beams, are not over-counted). Log-odds are clamped to ``±clamp``. A beam
without a return (or with one beyond ``max_range``) marks nothing and clears the cells up to
``no_return_range`` metres (0 turns that off; Cartographer's ``missing_data_ray_length`` is the
same idea, with the same default of 5 m): the space in front of the laser was free, but an
arbitrarily long ray through a window would open the map to the outside.

Each cell also counts the scans that had a return in it (*hits*) and those whose rays only
passed through it (*misses*). The default model (``model="count"``) is the maximum-likelihood
reflection map (the counting model GMapping uses): a cell is occupied when at least
``hit_fraction`` (5 %) of the scans that saw it had a return in it, else free. The log-odds sum
(``model="log_odds"``) lets misses outvote hits: a thin wall crossed by grazing beams, or seen
from both sides with poses a few centimetres apart, is crossed by more rays than end in it, and
it erodes into a dotted line the room segmentation looks through (offices merged with their
corridor); the counts keep it (``benchmarks/log_to_rooms.py``, docs/rooms.md).

The result converts to an :class:`~intellimove.core.grid.OccupancyGrid` either as probabilities
(0..100, the log-odds probability for either model; −1 where no ray passed) or *trinary* like
ROS ``map_saver``: by counts, 100 where the hit share reaches ``hit_fraction`` and 0 elsewhere; by
log-odds, 100 where ``p >= occupied_threshold``, 0 where ``p <= free_threshold``, −1 otherwise.
The grid's origin is the lower-left corner of its lower-left cell (``map_server`` convention)
and its axes are aligned with the map frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from ..core.grid import OccupancyGrid
from ..core.recording import LaserScan
from ..core.se2 import compose

_SHIFT = 4  # OpenCV sub-pixel bits: coordinates in 1/16 cell


def logit(p: float) -> float:
    """``log(p / (1 - p))``."""
    return math.log(p / (1.0 - p))


@dataclass(frozen=True)
class OccupancyConfig:
    """Parameters of :func:`integrate_scans` (metres, probabilities)."""

    resolution: float = 0.05
    max_range: float = 30.0
    p_hit: float = 0.7
    p_miss: float = 0.4
    clamp: float = 6.0
    no_return_range: float = 5.0
    occupied_threshold: float = 0.65
    free_threshold: float = 0.4
    margin: float = 0.5
    hit_margin: float = 0.0
    line_gap: float = 0.0
    model: Literal["count", "log_odds"] = "count"
    hit_fraction: float = 0.05

    def __post_init__(self) -> None:
        if self.model not in ("log_odds", "count"):
            raise ValueError(f"model must be 'log_odds' or 'count', got {self.model!r}")
        if not 0.0 < self.hit_fraction <= 1.0:
            raise ValueError(f"hit_fraction must lie in (0, 1], got {self.hit_fraction}")
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise ValueError(f"resolution must be a finite number > 0 (metres), got {self.resolution}")
        if not (0.5 < self.p_hit < 1.0 and 0.0 < self.p_miss < 0.5):
            raise ValueError(f"need 0.5 < p_hit < 1 and 0 < p_miss < 0.5, got {self.p_hit}, {self.p_miss}")
        if not (0.0 <= self.free_threshold < self.occupied_threshold <= 1.0):
            raise ValueError("need 0 <= free_threshold < occupied_threshold <= 1")


@dataclass(frozen=True, eq=False)
class LogOddsGrid:
    """Log-odds per cell (``(H, W)`` float32, row 0 = top = largest y) and whether any ray
    reached the cell; ``origin`` is the map-frame ``(x, y, 0)`` of the lower-left corner."""

    log_odds: np.ndarray
    observed: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    hits: np.ndarray | None = None
    misses: np.ndarray | None = None

    @property
    def reflection(self) -> np.ndarray:
        """Share of the scans that saw a cell which had a return in it (``hits / (hits +
        misses)``; 0 where unobserved): the maximum-likelihood reflection map."""
        if self.hits is None or self.misses is None:
            raise ValueError("this grid keeps no hit counts")
        seen = self.hits + self.misses
        return np.divide(self.hits, seen, out=np.zeros(seen.shape, np.float32), where=seen > 0)

    def to_grid(self, config: OccupancyConfig, *, trinary: bool = True) -> OccupancyGrid:
        """As an :class:`OccupancyGrid` by ``config.model``: trinary, :meth:`to_reflection_occupancy`
        with ``config.hit_fraction`` or :meth:`to_occupancy` with its thresholds; probabilities
        (``trinary=False``) are the log-odds ones for both models, since a hit share of 5 % is
        no probability a ``map_server`` reader could threshold."""
        if config.model == "count" and trinary:
            return self.to_reflection_occupancy(config.hit_fraction)
        return self.to_occupancy(trinary=trinary, occupied_threshold=config.occupied_threshold,
                                 free_threshold=config.free_threshold)

    def to_reflection_occupancy(self, hit_fraction: float) -> OccupancyGrid:
        """As a trinary :class:`OccupancyGrid` from the counts: occupied where at least
        ``hit_fraction`` of the scans that saw the cell had a return in it, else free;
        unobserved cells unknown."""
        data = np.where(self.reflection >= hit_fraction - 1e-6, 100, 0).astype(np.int8)
        data[~self.observed] = -1
        return OccupancyGrid(data, self.resolution, self.origin)

    @property
    def probability(self) -> np.ndarray:
        """Occupancy probability per cell (0.5 where unobserved)."""
        return 1.0 / (1.0 + np.exp(-self.log_odds.astype(np.float64)))

    def to_occupancy(self, *, trinary: bool = True, occupied_threshold: float = 0.65,
                     free_threshold: float = 0.4) -> OccupancyGrid:
        """As an :class:`OccupancyGrid` (see the module docstring)."""
        p = self.probability
        if trinary:
            data = np.full(p.shape, -1, np.int8)
            data[p <= free_threshold + 1e-6] = 0  # log-odds are float32
            data[p >= occupied_threshold - 1e-6] = 100
        else:
            data = np.rint(p * 100.0).astype(np.int8)
        data[~self.observed] = -1
        return OccupancyGrid(data, self.resolution, self.origin)


@dataclass(frozen=True, eq=False)
class _Rays:
    """One scan's rays in the map frame: the laser's position, the ends of the free-space
    updates (``free_ends``), the returns (``hits``, in beam order) and the pairs of consecutive
    returns to join by a line of hits (``joins``, ``(J, 2, 2)``)."""

    origin: np.ndarray
    free_ends: np.ndarray
    hits: np.ndarray
    joins: np.ndarray


def _beam_ends(scan: LaserScan, pose: np.ndarray, max_range: float, clear: float, margin: float = 0.0,
               line_gap: float = 0.0) -> _Rays:
    """The rays of ``scan`` taken with the base at ``pose`` (map frame, m, rad): a ray of no
    return is ``min(clear, max_range)`` metres long, or left out when ``clear`` is 0; readings
    below ``range_min`` are left out. A ray with a return updates free space up to ``margin``
    metres before it (:class:`OccupancyConfig`); consecutive returns (neighbouring beams, the
    last and first of a full circle) at most ``line_gap`` metres apart are joined."""
    sensor = compose(pose, np.asarray(scan.sensor_offset, dtype=np.float64))
    r = scan.ranges
    a = scan.angles + sensor[2]
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(r) & (r >= scan.range_min)
        hit = finite & (r < scan.range_max) & (r < max_range)
    if clear > 0:
        too_close = np.isfinite(r) & (r < scan.range_min)
        ray = ~too_close  # NaN/inf is "no return" in ROS; it still clears
        length = np.where(hit, r - margin, min(clear, max_range))
    else:
        ray = hit
        length = np.where(hit, r - margin, 0.0)
    ray &= length > 0
    direction = np.column_stack([np.cos(a), np.sin(a)])
    free_ends = sensor[:2] + length[:, None] * direction
    points = sensor[:2] + np.where(hit, r, 0.0)[:, None] * direction
    joins = np.zeros((0, 2, 2))
    if line_gap > 0 and hit.sum() > 1:
        nxt = np.arange(1, len(r) + 1)
        if abs(scan.angle_increment * len(r)) >= 2 * math.pi - 1e-6:
            nxt[-1] = 0  # a full circle: the last beam neighbours the first
        else:
            nxt = nxt[:-1]
        i = np.arange(len(nxt))
        pair = hit[i] & hit[nxt]
        gap = np.hypot(*(points[nxt] - points[i]).T)
        keep = pair & (gap <= line_gap)
        joins = np.stack([points[i[keep]], points[nxt[keep]]], axis=1)
    return _Rays(sensor[:2], free_ends[ray], points[hit], joins)


def integrate_scans(scans: Sequence[LaserScan], poses: np.ndarray,
                    config: OccupancyConfig | None = None) -> LogOddsGrid:
    """Log-odds grid of ``scans`` taken with the robot base at ``poses`` (``(N, 3)``, map frame).

    The grid covers every ray end plus ``config.margin`` metres.
    """
    config = config or OccupancyConfig()
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    if len(scans) != len(poses):
        raise ValueError(f"{len(scans)} scans but {len(poses)} poses")
    res = config.resolution
    rays = [_beam_ends(s, p, config.max_range, config.no_return_range, config.hit_margin, config.line_gap)
            for s, p in zip(scans, poses, strict=True)]
    allpts = np.vstack([np.vstack([o.origin[None, :], o.free_ends, o.hits]) for o in rays]) if rays \
        else np.zeros((1, 2))
    lo = np.round(np.floor((allpts.min(axis=0) - config.margin) / res) * res, 9)
    hi = allpts.max(axis=0) + config.margin
    W = math.ceil((hi[0] - lo[0]) / res)
    H = math.ceil((hi[1] - lo[1]) / res)
    L = np.zeros((H, W), np.float32)
    observed = np.zeros((H, W), bool)
    n_hits = np.zeros((H, W), np.float32)
    n_misses = np.zeros((H, W), np.float32)
    l_hit, l_miss = logit(config.p_hit), logit(config.p_miss)
    scale = float(1 << _SHIFT)

    def to_px(xy: np.ndarray) -> np.ndarray:  # (col, row) in cells, pixel centres at integers
        return np.column_stack([(xy[:, 0] - lo[0]) / res - 0.5, H - (xy[:, 1] - lo[1]) / res - 0.5])

    for rs in rays:
        if len(rs.free_ends) == 0 and len(rs.hits) == 0:
            continue
        pix = to_px(np.vstack([rs.origin[None, :], rs.free_ends, rs.hits]))
        c0, r0 = np.floor(pix.min(axis=0)).astype(int) - 1
        c1, r1 = np.ceil(pix.max(axis=0)).astype(int) + 2
        c0, r0 = max(c0, 0), max(r0, 0)
        c1, r1 = min(c1, W), min(r1, H)
        local = pix - (c0, r0)
        n_free = len(rs.free_ends)
        fixed = np.rint(local * scale).astype(np.int32)
        mask = np.zeros((r1 - r0, c1 - c0), np.uint8)
        if n_free:
            lines = np.stack([np.repeat(fixed[:1], n_free, axis=0), fixed[1:1 + n_free]], axis=1)   # (B, 2, 2)
            cv2.polylines(mask, list(lines), False, 1, lineType=cv2.LINE_8, shift=_SHIFT)
        hits = np.zeros_like(mask, dtype=bool)
        hc = np.floor(local[1 + n_free:] + 0.5).astype(np.int64)
        inside = (hc[:, 0] >= 0) & (hc[:, 0] < mask.shape[1]) & (hc[:, 1] >= 0) & (hc[:, 1] < mask.shape[0])
        hits[hc[inside, 1], hc[inside, 0]] = True
        if len(rs.joins):
            jp = to_px(rs.joins.reshape(-1, 2)) - (c0, r0)
            joined = np.zeros_like(mask)
            cv2.polylines(joined, list(np.rint(jp * scale).astype(np.int32).reshape(-1, 2, 2)), False, 1,
                          lineType=cv2.LINE_8, shift=_SHIFT)
            hits |= joined > 0
        free = (mask > 0) & ~hits
        roi = L[r0:r1, c0:c1]
        roi[free] += l_miss
        roi[hits] += l_hit
        np.clip(roi, -config.clamp, config.clamp, out=roi)
        n_hits[r0:r1, c0:c1][hits] += 1.0
        n_misses[r0:r1, c0:c1][free] += 1.0
        observed[r0:r1, c0:c1] |= free | hits
    return LogOddsGrid(L, observed, res, (float(lo[0]), float(lo[1]), 0.0), n_hits, n_misses)
