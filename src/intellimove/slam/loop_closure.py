"""Loop-closure detection: find earlier poses near the current one and verify by scan matching.

A *candidate* for node ``k`` is an earlier node ``j`` whose estimated position lies within
``search_distance`` metres of ``k``'s and that the robot left at least ``min_separation``
metres of travel ago (so it is a revisit, not the recent past the front end already
matched). Candidates come in *visits* (runs of consecutive node indices); the nearest node of
each visit is tried, nearest visit first.

Verification matches ``k``'s scan against the *submap* of ``j`` (the scans of nodes
``j - h .. j + h`` at their estimated poses) with a correlative search over a window as large
as the drift that can have built up since the last closure, then ICP. A closure is accepted
when enough of the scan's points land on the submap (``min_inlier_fraction``), the
correlative score is high (``min_score``) and ICP stayed near the correlative optimum
(``max_icp_shift``); otherwise it is rejected. Accepted closures become
robust (Cauchy) edges of the pose graph.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.se2 import transform_points
from .scan_matching import Alignment, LikelihoodField, PointMap, align, correlative_search


@dataclass(frozen=True)
class LoopClosureConfig:
    """Parameters of loop-closure search and verification (metres, radians).

    The linear search window is ``base_window + drift * d`` (at most ``max_window``), the
    angular one ``base_angle + angle_drift * d`` (at most ``max_angle``), where ``d`` is the
    distance travelled since the last accepted closure: the front end's drift bounds how far
    off the estimate can be.
    """

    min_separation: float = 10.0
    search_distance: float = 2.5
    max_visits: int = 2
    submap_half_width: int = 5
    base_window: float = 0.5
    drift: float = 0.03
    max_window: float = 3.0
    base_angle: float = np.radians(6.0)
    angle_drift: float = np.radians(0.3)
    max_angle: float = np.radians(30.0)
    angular_step: float = np.radians(1.0)
    min_inlier_fraction: float = 0.6
    min_score: float = 0.45
    max_icp_shift: float = 0.3
    field_resolution: float = 0.05
    field_sigma: float = 0.08


def candidate_visits(positions: np.ndarray, path_length: np.ndarray, k: int, *, search_distance: float,
                     min_separation: float, max_visits: int) -> list[int]:
    """Earlier nodes to try for node ``k``: the nearest node of each nearby visit, nearest first.

    ``positions`` is ``(N, 2)`` estimated positions (m) of nodes ``0..N-1`` (N > k) and
    ``path_length`` the distance travelled (m) up to each node.
    """
    old = np.flatnonzero(path_length[:k] <= path_length[k] - min_separation)
    if old.size == 0:
        return []
    d = np.hypot(*(positions[old] - positions[k]).T)
    near = old[d <= search_distance]
    if near.size == 0:
        return []
    dn = d[d <= search_distance]
    runs = np.split(np.arange(near.size), np.flatnonzero(np.diff(near) > 2) + 1)
    best = sorted((float(dn[r].min()), int(near[r[np.argmin(dn[r])]])) for r in runs)
    return [j for _, j in best[:max_visits]]


def submap_points(points: list[np.ndarray], poses: np.ndarray, center: int, half_width: int,
                  last: int) -> np.ndarray:
    """Map-frame points of the scans of nodes ``center - half_width .. center + half_width``
    (not beyond node ``last``); ``points[i]`` is node ``i``'s scan in its base frame."""
    lo, hi = max(center - half_width, 0), min(center + half_width, last)
    return np.vstack([transform_points(poses[i], points[i]) for i in range(lo, hi + 1)])


@dataclass(frozen=True)
class Closure:
    """A verified loop closure: node ``k``'s base pose in the map frame, matched to ``j``'s submap."""

    j: int
    k: int
    alignment: Alignment
    score: float


def verify_closure(points_k: np.ndarray, submap: np.ndarray, guess: np.ndarray, *, linear_window: float,
                   angular_window: float, config: LoopClosureConfig) -> tuple[Alignment, float] | None:
    """Match a scan (base-frame points) against ``submap`` (map-frame points) around ``guess``.

    Returns the alignment and correlative score when the match passes the checks of
    ``config``, else ``None``.
    """
    if len(points_k) < 20 or len(submap) < 20:
        return None
    field = LikelihoodField.from_points(submap, resolution=config.field_resolution, sigma=config.field_sigma,
                                        margin=linear_window + 1.0)
    found = correlative_search(field, points_k, guess, linear_window=linear_window,
                               angular_window=angular_window, angular_step=config.angular_step)
    if found.score < config.min_score:
        return None
    result = align(PointMap.from_points(submap), points_k, found.pose)
    if result.inlier_fraction < config.min_inlier_fraction:
        return None
    moved = np.hypot(*(result.pose[:2] - found.pose[:2]))
    if moved > config.max_icp_shift:   # ICP wandered far from the correlative optimum: not a clear match
        return None
    return result, found.score
