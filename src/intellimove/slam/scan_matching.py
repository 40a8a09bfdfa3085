"""Scan-to-map matching: a correlative search for robustness, then point-to-line ICP for precision.

A *reference map* is a cloud of 2D points in the map frame (the end points of earlier scans
placed at their estimated poses). Matching a new scan, given as points in the robot's base
frame, finds the base pose in the map frame that lays the scan onto the reference:

1. :func:`correlative_search` (Olson, "Real-time correlative scan matching", ICRA 2009)
   scores every pose on a grid of translations (one cell apart) and rotations within a
   window by the sum of a likelihood field (a Gaussian of the distance to the nearest
   reference point) at the scan's points. Two resolutions, the coarse one holding the
   maximum of each block of fine cells, make it an exact branch and bound: a block is only
   refined when its upper bound beats the best fine score so far.
2. :func:`align` refines the pose by iteratively reweighted Gauss-Newton on point-to-line
   distances (Censi, "An ICP variant using a point-to-line metric", ICRA 2008), with normals
   from a local principal-component fit of the reference points, Huber weights, and point-to-
   point distances where the reference is not locally straight. Its Gauss-Newton Hessian,
   scaled by the residual variance, is the information matrix of the result: small along a
   featureless corridor, large across it.

Units: metres and radians throughout. Arrays of poses are ``(x, y, theta)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial import cKDTree

from ..core.grid import distance_to_zero
from ..core.se2 import wrap

UNUSED, LINE, POINT = 0, 1, 2


@dataclass(frozen=True, eq=False)
class PointMap:
    """Reference points in the map frame with unit normals and a KD-tree.

    ``kind[i]`` says how point ``i`` is used by :func:`align`: :data:`LINE` when its
    neighbourhood (``neighbours`` nearest points within ``radius``) is straight (smallest over
    largest spread at most ``planarity``, or a spread across the line of at most
    ``line_tolerance`` metres: a wall seen with range noise), so its normal is usable;
    :data:`POINT` when it is not straight but dense (``min_dense`` neighbours within ``dense_radius``: a corner or
    clutter), matched point to point; :data:`UNUSED` otherwise (a sparse point, e.g. far along
    a wall, whose neighbourhood says nothing reliable and which, matched point to point, would
    invent a constraint along the wall).
    """

    points: np.ndarray
    normals: np.ndarray
    kind: np.ndarray
    tree: cKDTree = field(repr=False)

    @classmethod
    def from_points(cls, points: np.ndarray, *, voxel: float = 0.02, neighbours: int = 10,
                    radius: float = 1.0, planarity: float = 0.08, line_tolerance: float = 0.015,
                    dense_radius: float = 0.12, min_dense: int = 3) -> PointMap:
        """Build from ``(M, 2)`` map-frame points (merged per ``voxel`` metres first)."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if voxel > 0 and len(pts):
            keys = np.floor(pts / voxel).astype(np.int64)
            keys -= keys.min(axis=0)
            # one int64 key per voxel, in the (x, y) lexicographic order np.unique(axis=0) gives
            # (a 1-D sort: several times faster than sorting rows)
            flat = keys[:, 0] * (int(keys[:, 1].max()) + 1) + keys[:, 1]
            _, inv, counts = np.unique(flat, return_inverse=True, return_counts=True)
            inv = inv.reshape(-1)
            merged = np.zeros((counts.size, 2))
            np.add.at(merged, inv, pts)
            pts = merged / counts[:, None]
        tree = cKDTree(pts)
        normals = np.zeros_like(pts)
        kind = np.full(len(pts), UNUSED, dtype=np.int8)
        k = min(neighbours + 1, len(pts))
        if k >= 3:
            dist, idx = tree.query(pts, k=k, distance_upper_bound=radius)
            ok = np.isfinite(dist)
            idx = np.where(ok, idx, 0)
            cnt = ok.sum(axis=1)
            nb = pts[idx]                                      # (M, k, 2)
            w = ok[..., None].astype(np.float64)
            mean = (nb * w).sum(axis=1) / np.maximum(cnt, 1)[:, None]
            d = (nb - mean[:, None, :]) * w
            a = (d[..., 0] ** 2).sum(axis=1)
            b = (d[..., 0] * d[..., 1]).sum(axis=1)
            c = (d[..., 1] ** 2).sum(axis=1)
            phi = 0.5 * np.arctan2(2.0 * b, a - c)             # direction of largest spread
            normals = np.column_stack([-np.sin(phi), np.cos(phi)])
            half = 0.5 * (a + c)
            rad = np.sqrt((0.5 * (a - c)) ** 2 + b ** 2)
            lam_max, lam_min = half + rad, half - rad
            across = np.sqrt(np.maximum(lam_min, 0.0) / np.maximum(cnt, 1))
            line = (cnt >= 3) & ((lam_min <= planarity * np.maximum(lam_max, 1e-12)) | (across <= line_tolerance))
            dense = (dist <= dense_radius).sum(axis=1) - 1 >= min_dense
            kind[dense] = POINT
            kind[line] = LINE
        return cls(pts, normals, kind, tree)

    def __len__(self) -> int:
        return int(self.points.shape[0])


@dataclass(frozen=True)
class Alignment:
    """Result of :func:`align`.

    ``pose`` is the base pose in the map frame; ``information`` is the inverse covariance of
    that pose for a perturbation in the *base* frame (``pose ⊕ δ``, δ = (dx, dy, dθ)), in
    1/m², 1/(m·rad), 1/rad². ``inlier_fraction`` is the share of the scan's points within
    ``inlier_distance`` of a reference point after alignment; ``rms`` their RMS point-to-line
    residual in metres.
    """

    pose: np.ndarray
    information: np.ndarray
    inlier_fraction: float
    inliers: int
    rms: float
    iterations: int


def _pose_matrix(pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([[c, s], [-s, c]]), np.array([pose[0], pose[1]])


def align(reference: PointMap, points: np.ndarray, initial: np.ndarray, *,
          distances: tuple[float, ...] = (0.5, 0.25, 0.12), max_iterations: int = 25,
          huber: float = 0.04, inlier_distance: float = 0.1, sigma_floor: float = 0.02) -> Alignment:
    """Point-to-line ICP of ``points`` (``(N, 2)``, base frame) onto ``reference`` from ``initial``.

    ``distances`` is the schedule of correspondence gates (metres): up to ``max_iterations``
    Gauss-Newton steps are taken at each gate, stopping early when the step is below 0.1 mm
    and 0.001°. Residuals are weighted by a Huber kernel of width ``huber`` metres. The
    residual standard deviation used to scale the information is at least ``sigma_floor``
    metres (a Hessian-based covariance is otherwise overconfident).
    """
    pose = np.asarray(initial, dtype=np.float64).copy()
    pts = np.asarray(points, dtype=np.float64)
    n = len(pts)
    H = np.zeros((3, 3))
    it_total = 0
    sse = 0.0
    dof = 1
    for gate in distances:
        for _ in range(max_iterations):
            it_total += 1
            rt, t = _pose_matrix(pose)
            world = pts @ rt + t
            dist, idx = reference.tree.query(world, k=1, distance_upper_bound=gate)
            ok = np.isfinite(dist)
            if ok.sum() < 3:
                break
            w_pts, q_idx = world[ok], idx[ok]
            kind = reference.kind[q_idx]
            used = kind != UNUSED
            w_pts, q_idx, kind = w_pts[used], q_idx[used], kind[used]
            if len(q_idx) < 3:
                break
            rel = w_pts - pose[:2]
            dth = np.column_stack([-rel[:, 1], rel[:, 0]])  # d(world)/d(theta)
            planar = kind == LINE
            # point-to-line rows for planar references
            nrm = reference.normals[q_idx[planar]]
            r1 = np.einsum("ij,ij->i", nrm, w_pts[planar] - reference.points[q_idx[planar]])
            J1 = np.column_stack([nrm, np.einsum("ij,ij->i", nrm, dth[planar])])
            # point-to-point rows (x and y) elsewhere
            d2 = w_pts[~planar] - reference.points[q_idx[~planar]]
            r2 = d2.reshape(-1)
            J2 = np.zeros((2 * len(d2), 3))
            J2[0::2, 0] = 1.0
            J2[1::2, 1] = 1.0
            J2[0::2, 2] = dth[~planar][:, 0]
            J2[1::2, 2] = dth[~planar][:, 1]
            r = np.concatenate([r1, r2])
            J = np.vstack([J1, J2])
            a = np.abs(r)
            w = np.where(a <= huber, 1.0, huber / np.maximum(a, 1e-12))
            w[len(r1):] *= 0.5  # point-to-point rows come in pairs; keep each point's weight comparable
            Jw = J * w[:, None]
            H = J.T @ Jw
            g = Jw.T @ r
            sse = float(np.sum(w * r * r))
            dof = max(len(r) - 3, 1)
            damp = 1e-6 * max(np.trace(H), 1e-9)
            step = -np.linalg.solve(H + damp * np.eye(3), g)
            pose[:2] += step[:2]
            pose[2] = float(wrap(pose[2] + step[2]))
            if np.hypot(step[0], step[1]) < 1e-4 and abs(step[2]) < 1.7e-5:
                break
    rt, t = _pose_matrix(pose)
    dist, _ = reference.tree.query(pts @ rt + t, k=1, distance_upper_bound=inlier_distance)
    inliers = int(np.isfinite(dist).sum())
    sigma2 = max(sse / dof, sigma_floor ** 2)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    Jb = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # base-frame perturbation -> world
    info = Jb.T @ H @ Jb / sigma2
    info = 0.5 * (info + info.T)
    return Alignment(pose, info, inliers / max(n, 1), inliers, math.sqrt(sse / dof), it_total)


@dataclass(frozen=True, eq=False)
class LikelihoodField:
    """Likelihood of a scan point at each cell, and its block maxima for branch and bound.

    Internal arrays are indexed ``[ix, iy]`` (x first, then y), cell ``(ix, iy)`` covering
    ``x in [x0 + ix*res, x0 + (ix+1)*res)``; the outermost ring of cells is always zero so
    clipped indices score nothing.
    """

    fine: np.ndarray
    coarse: np.ndarray
    resolution: float
    x0: float
    y0: float
    block: int

    @classmethod
    def from_points(cls, points: np.ndarray, *, resolution: float = 0.05, sigma: float = 0.08,
                    margin: float = 1.0, block: int = 4) -> LikelihoodField:
        """Field of ``(M, 2)`` map-frame points; ``sigma`` is the Gaussian's width in metres."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        lo = pts.min(axis=0) - margin
        hi = pts.max(axis=0) + margin
        nx, ny = (np.ceil((hi - lo) / resolution).astype(int) + 2).tolist()
        ix = np.floor((pts[:, 0] - lo[0]) / resolution).astype(np.int64) + 1
        iy = np.floor((pts[:, 1] - lo[1]) / resolution).astype(np.int64) + 1
        img = np.full((nx, ny), 255, np.uint8)
        img[ix, iy] = 0
        dist = distance_to_zero(img) * resolution
        fine = np.exp(-0.5 * (dist / sigma) ** 2).astype(np.float32)
        fine[fine < 1e-3] = 0.0
        fine[[0, -1], :] = 0.0
        fine[:, [0, -1]] = 0.0
        kernel = np.ones((block, block), np.uint8)
        coarse = cv2.dilate(fine, kernel, anchor=(0, 0), borderType=cv2.BORDER_CONSTANT, borderValue=0)
        coarse[[0, -1], :] = 0.0
        coarse[:, [0, -1]] = 0.0
        return cls(fine, coarse, float(resolution), float(lo[0] - resolution), float(lo[1] - resolution), block)

    def score(self, points: np.ndarray, pose: np.ndarray) -> float:
        """Mean likelihood (0..1) of ``points`` (base frame) placed at ``pose``."""
        rt, t = _pose_matrix(np.asarray(pose, dtype=np.float64))
        w = points @ rt + t
        ix, iy = self._cells(w)
        return float(self.fine[ix, iy].mean()) if len(points) else 0.0

    def _cells(self, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        nx, ny = self.fine.shape
        ix = np.clip(np.floor((world[:, 0] - self.x0) / self.resolution).astype(np.int64), 0, nx - 1)
        iy = np.clip(np.floor((world[:, 1] - self.y0) / self.resolution).astype(np.int64), 0, ny - 1)
        return ix, iy


@dataclass(frozen=True)
class SearchResult:
    """Best pose of :func:`correlative_search` and its mean likelihood (0..1)."""

    pose: np.ndarray
    score: float
    evaluated_blocks: int


def correlative_search(field: LikelihoodField, points: np.ndarray, center: np.ndarray, *,
                       linear_window: float, angular_window: float, angular_step: float,
                       prior: tuple[float, float] | None = None, prior_weight: float = 0.02) -> SearchResult:
    """Best pose within ``±linear_window`` metres (in x and y) and ``±angular_window`` radians
    of ``center`` on a grid of one field cell and ``angular_step`` radians.

    ``points`` are ``(N, 2)`` in the base frame. The objective is the mean likelihood of the
    points, minus, with ``prior = (sigma_linear, sigma_angular)``, ``prior_weight`` times half
    the squared Mahalanobis distance from ``center`` (Olson's motion prior, weak: it decides
    between poses the scan cannot tell apart, such as positions along a featureless corridor).
    Exact over the grid (branch and bound on block maxima, with the smallest penalty in each
    block); translations are quantised to the field's cells. The result's ``score`` is the
    mean likelihood at the chosen pose, without the penalty.
    """
    pts = np.asarray(points, dtype=np.float64)
    center = np.asarray(center, dtype=np.float64)
    n = max(len(pts), 1)
    res, b = field.resolution, field.block
    nx, ny = field.fine.shape
    W = max(math.ceil(linear_window / res), 0)
    starts = np.arange(-W, W + 1, b)                       # block starts (fine offsets, cells)
    n_ang = max(math.floor(angular_window / angular_step + 1e-9), 0)
    steps = np.arange(-n_ang, n_ang + 1)
    angles = center[2] + angular_step * steps
    offs = np.arange(b)
    pen_ang: np.ndarray
    if prior is None:
        pen_lin = lambda d: np.zeros(np.shape(d))  # noqa: E731
        pen_ang = np.zeros(len(angles))
    else:
        k_lin = n * prior_weight * 0.5 * (res / prior[0]) ** 2
        pen_lin = lambda d: k_lin * np.square(d, dtype=np.float64)  # noqa: E731
        pen_ang = n * prior_weight * 0.5 * (angular_step * steps / prior[1]) ** 2
    # smallest penalty over each block's offsets start .. start + b - 1 (cells)
    nearest = np.where((starts <= 0) & (starts + b - 1 >= 0), 0, np.minimum(np.abs(starts), np.abs(starts + b - 1)))
    block_pen = pen_lin(nearest)
    base_cells = []
    bounds = np.empty((len(angles), len(starts), len(starts)), np.float64)
    for a_i, th in enumerate(angles):
        c, s = math.cos(th), math.sin(th)
        wx = c * pts[:, 0] - s * pts[:, 1] + center[0]
        wy = s * pts[:, 0] + c * pts[:, 1] + center[1]
        fx = np.floor((wx - field.x0) / res).astype(np.int64)
        fy = np.floor((wy - field.y0) / res).astype(np.int64)
        base_cells.append((fx, fy))
        ix = np.clip(fx[:, None] + starts[None, :], 0, nx - 1)
        iy = np.clip(fy[:, None] + starts[None, :], 0, ny - 1)
        coarse = field.coarse[ix[:, :, None], iy[:, None, :]].sum(axis=0, dtype=np.float64)
        bounds[a_i] = coarse - block_pen[:, None] - block_pen[None, :] - pen_ang[a_i]
    order = np.argsort(bounds, axis=None)[::-1]
    flat = bounds.reshape(-1)
    best, best_pose, best_score = -np.inf, center.copy(), 0.0
    evaluated = 0
    for k in order:
        if flat[k] <= best:
            break
        a_i, mx, my = np.unravel_index(k, bounds.shape)
        fx, fy = base_cells[a_i]
        ix = np.clip(fx[:, None] + starts[mx] + offs[None, :], 0, nx - 1)
        iy = np.clip(fy[:, None] + starts[my] + offs[None, :], 0, ny - 1)
        like = field.fine[ix[:, :, None], iy[:, None, :]].sum(axis=0, dtype=np.float64)
        obj = like - pen_lin(starts[mx] + offs)[:, None] - pen_lin(starts[my] + offs)[None, :] - pen_ang[a_i]
        evaluated += 1
        j = int(np.argmax(obj))
        if obj.flat[j] > best:
            best = float(obj.flat[j])
            best_score = float(like.flat[j])
            dx, dy = np.unravel_index(j, obj.shape)
            best_pose = np.array([center[0] + (starts[mx] + dx) * res, center[1] + (starts[my] + dy) * res,
                                  float(wrap(angles[a_i]))])
    return SearchResult(best_pose, best_score / n, evaluated)
