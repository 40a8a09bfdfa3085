"""Graph SLAM for a planar laser with odometry: front end, loop closure, pose graph.

:class:`GraphSlam` takes scans one at a time (points in the robot's base frame, the odometry
pose at the scan, the time) and keeps a pose graph with one node per *keyframe* (a scan
taken after the robot moved ``min_travel`` metres or turned ``min_turn`` radians):

1. **Front end.** The odometry increment predicts the new keyframe's pose; a correlative
   search within a window sized by the odometry noise model, then point-to-line ICP, match
   the scan to the *local map* (the last ``local_map_scans`` keyframes at their current
   estimates). Along directions the scan does not constrain (a featureless corridor) the
   pose follows the odometry prediction (:func:`fuse`).
   The graph gets an odometry edge and a scan-matching edge to the previous keyframe.
2. **Loop closure** (:mod:`.loop_closure`). Earlier keyframes near the new one are tried; a
   verified closure adds a robust edge and the graph is re-optimised incrementally (iSAM2),
   so later searches start from corrected poses.
3. **Finish.** A batch Levenberg-Marquardt solve; then ``refine_passes`` rounds that match
   every keyframe once more against the submaps of the visits near it at the optimised
   poses (small windows now that drift is gone) and solve again.

Non-keyframe scans get the pose of the keyframe before them composed with the odometry
increment since. Poses are of the base in the map frame, which is the odometry frame of the
first scan. Units: metres, radians, seconds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from ..core.errors import SlamError
from ..core.recording import Recording, Trajectory
from ..core.se2 import between, compose, transform_points
from .loop_closure import Closure, LoopClosureConfig, candidate_visits, submap_points, verify_closure
from .pose_graph import Edge, EdgeKind, PoseGraph
from .scan_matching import LikelihoodField, PointMap, align, correlative_search


@dataclass(frozen=True)
class SlamConfig:
    """Parameters of :class:`GraphSlam` (metres, radians).

    Odometry noise model: the standard deviation of an odometry increment of ``d`` metres
    and ``dθ`` radians is ``odometry_translation * d`` (+ ``odometry_floor`` metres) in x and
    y, and ``sqrt((odometry_rotation * d)² + (odometry_turn * dθ)²)`` (+ ``odometry_angle_floor``)
    in θ. It weighs the odometry edges and sizes the front end's search window (``search_sigmas``
    standard deviations plus ``search_margin`` / ``search_angle_margin``).
    """

    max_range: float = 30.0
    min_travel: float = 0.2
    min_turn: float = math.radians(10.0)
    odometry_translation: float = 0.1
    odometry_rotation: float = math.radians(5.0)
    odometry_turn: float = 0.1
    odometry_floor: float = 0.01
    odometry_angle_floor: float = math.radians(0.5)
    local_map_scans: int = 10
    search_sigmas: float = 3.0
    search_margin: float = 0.1
    search_angle_margin: float = math.radians(3.0)
    angular_step: float = math.radians(1.0)
    field_resolution: float = 0.05
    field_sigma: float = 0.08
    motion_prior_weight: float = 0.02
    fuse_prediction: bool = True
    min_match_inliers: float = 0.3
    icp_sigma_floor: float = 0.02
    loop_closure: bool = True
    loop: LoopClosureConfig = field(default_factory=LoopClosureConfig)
    loop_kernel: str | None = "huber"
    loop_kernel_width: float = 3.0
    refine_passes: int = 1
    refine_distance: float = 1.5
    refine_window: float = 0.2
    refine_angle: float = math.radians(3.0)
    refine_angular_step: float = math.radians(0.5)
    refine_min_inliers: float = 0.7

    def to_dict(self) -> dict:
        """Plain-value form (radians as given), for provenance next to outputs."""
        return asdict(self)


@dataclass
class SlamStats:
    """What the run did, with wall-clock seconds per phase."""

    scans: int = 0
    keyframes: int = 0
    failed_matches: int = 0
    loop_closures: int = 0
    loop_attempts: int = 0
    refine_closures: int = 0
    seconds: dict[str, float] = field(default_factory=lambda: {"front end": 0.0, "loop closure": 0.0,
                                                                "optimisation": 0.0, "refinement": 0.0})


class GraphSlam:
    """Incremental graph SLAM; see the module docstring.

    >>> slam = GraphSlam(SlamConfig(loop_closure=False))
    >>> slam.keyframe_count
    0
    """

    def __init__(self, config: SlamConfig | None = None) -> None:
        self.config = config or SlamConfig()
        self.graph = PoseGraph(loop_kernel=self.config.loop_kernel, loop_kernel_width=self.config.loop_kernel_width)
        self.stats = SlamStats()
        self.closures: list[Closure] = []
        self._points: list[np.ndarray] = []      # per keyframe, base frame
        self._odom: list[np.ndarray] = []        # per keyframe, odometry pose
        self._path: list[float] = []             # distance travelled (odometry) at each keyframe
        self._scan_kf: list[int] = []            # per scan: index of the keyframe at or before it
        self._scan_odom: list[np.ndarray] = []
        self._scan_time: list[float] = []
        self._last_closure_path = 0.0

    @property
    def keyframe_count(self) -> int:
        return len(self._points)

    # ------------------------------------------------------------------ front end
    def _odometry_sigmas(self, inc: np.ndarray) -> np.ndarray:
        c = self.config
        d = math.hypot(inc[0], inc[1])
        st = c.odometry_translation * d + c.odometry_floor
        sr = math.hypot(c.odometry_rotation * d, c.odometry_turn * inc[2]) + c.odometry_angle_floor
        return np.array([st, st, sr])

    def add_scan(self, points: np.ndarray, odometry: np.ndarray, timestamp: float) -> bool:
        """Add a scan: ``points`` ``(M, 2)`` in the base frame (returns within ``max_range``),
        ``odometry`` the base's odometry pose at the scan. Returns whether it became a keyframe."""
        c = self.config
        odometry = np.asarray(odometry, dtype=np.float64)
        self._scan_odom.append(odometry)
        self._scan_time.append(float(timestamp))
        self.stats.scans += 1
        if self._points:
            inc = between(self._odom[-1], odometry)
            if math.hypot(inc[0], inc[1]) < c.min_travel and abs(inc[2]) < c.min_turn:
                self._scan_kf.append(len(self._points) - 1)
                return False
        self._add_keyframe(points, odometry)
        self._scan_kf.append(len(self._points) - 1)
        return True

    def _add_keyframe(self, points: np.ndarray, odometry: np.ndarray) -> None:
        c = self.config
        t0 = time.perf_counter()
        if not self._points:
            self.graph.add_node(odometry)
            self._points.append(points)
            self._odom.append(odometry)
            self._path.append(0.0)
            self.stats.keyframes = 1
            return
        k = len(self._points)
        inc = between(self._odom[-1], odometry)
        prev = self.graph.poses[-1]
        predicted = compose(prev, inc)
        sig = self._odometry_sigmas(inc)
        pose = predicted
        match = None
        if len(points) >= 10:
            lo = max(0, k - c.local_map_scans)
            ref = np.vstack([transform_points(self.graph.poses[i], self._points[i]) for i in range(lo, k)])
            if len(ref) >= 10:
                lin = c.search_sigmas * sig[0] + c.search_margin
                ang = c.search_sigmas * sig[2] + c.search_angle_margin
                field_ = LikelihoodField.from_points(ref, resolution=c.field_resolution, sigma=c.field_sigma,
                                                     margin=lin + 1.0)
                found = correlative_search(field_, points, predicted, linear_window=lin, angular_window=ang,
                                           angular_step=c.angular_step, prior=(sig[0], sig[2]),
                                           prior_weight=c.motion_prior_weight)
                result = align(PointMap.from_points(ref), points, found.pose, sigma_floor=c.icp_sigma_floor)
                if result.inlier_fraction >= c.min_match_inliers:
                    match = result
                    pose = (fuse(result.pose, result.information, predicted, np.diag(1.0 / sig ** 2))
                            if c.fuse_prediction else result.pose)
        self.graph.add_node(pose)
        self.graph.add_edge(Edge(k - 1, k, inc, np.diag(1.0 / sig ** 2), EdgeKind.ODOMETRY))
        if match is not None:
            self.graph.add_edge(Edge(k - 1, k, between(prev, match.pose), match.information, EdgeKind.SCAN))
        else:
            self.stats.failed_matches += 1
        self._points.append(points)
        self._odom.append(odometry)
        self._path.append(self._path[-1] + math.hypot(inc[0], inc[1]))
        self.stats.keyframes = len(self._points)
        t1 = time.perf_counter()
        self.stats.seconds["front end"] += t1 - t0
        if c.loop_closure:
            closed = self._close_loops(k)
            t2 = time.perf_counter()
            self.stats.seconds["loop closure"] += t2 - t1
            if closed:
                self.graph.update()
                self.stats.seconds["optimisation"] += time.perf_counter() - t2

    # ------------------------------------------------------------------ loop closure
    def _close_loops(self, k: int) -> bool:
        lc = self.config.loop
        poses = self.graph.array
        path = np.array(self._path)
        d = path[k] - self._last_closure_path
        window = min(lc.base_window + lc.drift * d, lc.max_window)
        angle = min(lc.base_angle + lc.angle_drift * d, lc.max_angle)
        visits = candidate_visits(poses[:, :2], path, k, search_distance=lc.search_distance + window,
                                  min_separation=lc.min_separation, max_visits=lc.max_visits)
        closed = False
        for j in visits:
            self.stats.loop_attempts += 1
            sub = submap_points(self._points, poses, j, lc.submap_half_width, last=k - 1)
            ok = verify_closure(self._points[k], sub, poses[k], linear_window=window, angular_window=angle,
                                config=lc)
            if ok is None:
                continue
            result, score = ok
            self.graph.add_edge(Edge(j, k, between(poses[j], result.pose), result.information, EdgeKind.LOOP))
            self.closures.append(Closure(j, k, result, score))
            self.stats.loop_closures += 1
            closed = True
        if closed:
            self._last_closure_path = path[k]
        return closed

    # ------------------------------------------------------------------ finish
    def _refine(self, progress: Callable[[int, int], None] | None = None) -> int:
        """Match every keyframe against nearby visits at the optimised poses; returns edges added."""
        c, lc = self.config, self.config.loop
        poses = self.graph.array
        path = np.array(self._path)
        cache: dict[int, tuple[PointMap, LikelihoodField]] = {}
        added = 0
        for k in range(len(poses)):
            if progress is not None:
                progress(k, len(poses))
            visits = candidate_visits(poses[:, :2], path, k, search_distance=c.refine_distance,
                                      min_separation=lc.min_separation, max_visits=lc.max_visits + 1)
            for j in visits:
                if j not in cache:
                    sub = submap_points(self._points, poses, j, lc.submap_half_width, last=len(poses) - 1)
                    cache[j] = (PointMap.from_points(sub),
                                LikelihoodField.from_points(sub, resolution=lc.field_resolution,
                                                            sigma=lc.field_sigma, margin=1.0))
                pm, fld = cache[j]
                pts = self._points[k]
                if len(pts) < 20:
                    continue
                found = correlative_search(fld, pts, poses[k], linear_window=c.refine_window,
                                           angular_window=c.refine_angle, angular_step=c.refine_angular_step)
                result = align(pm, pts, found.pose, sigma_floor=c.icp_sigma_floor)
                if result.inlier_fraction < c.refine_min_inliers or found.score < lc.min_score:
                    continue
                self.graph.add_edge(Edge(j, k, between(poses[j], result.pose), result.information, EdgeKind.LOOP))
                added += 1
        if progress is not None:
            progress(len(poses), len(poses))
        return added

    def finish(self, progress: Callable[[int, int], None] | None = None) -> np.ndarray:
        """Final optimisation (and refinement); returns the ``(K, 3)`` keyframe poses.

        ``progress(done, total)`` is called per keyframe during the refinement passes."""
        if not self._points:
            raise SlamError("no scans were given to the mapper")
        c = self.config
        t0 = time.perf_counter()
        if c.loop_closure and len(self._points) > 1:
            self.graph.optimize()
            t1 = time.perf_counter()
            self.stats.seconds["optimisation"] += t1 - t0
            for _ in range(c.refine_passes):
                t1 = time.perf_counter()
                self.stats.refine_closures += self._refine(progress)
                self.graph.optimize()
                self.stats.seconds["refinement"] += time.perf_counter() - t1
        return self.graph.array

    def trajectory(self) -> Trajectory:
        """Poses of every scan added (keyframes from the graph, others by odometry from theirs)."""
        kf = self.graph.array
        kf_odom = np.array(self._odom)
        idx = np.array(self._scan_kf)
        inc = between(kf_odom[idx], np.array(self._scan_odom))
        return Trajectory(np.array(self._scan_time), compose(kf[idx], inc))


def fuse(measured: np.ndarray, information: np.ndarray, predicted: np.ndarray,
         prior_information: np.ndarray) -> np.ndarray:
    """Replace a scan-matched pose by the odometry prediction along the directions the scan
    does not constrain.

    Both informations are for perturbations in the base frame (3x3, x y θ; the prior's is
    diagonal). In coordinates whitened by the prior, the directions where the match's
    information is below the prior's (eigenvalue < 1: e.g. along a featureless corridor) take
    the information-weighted blend of match and prediction; all other directions keep the
    match untouched (degeneracy-aware "solution remapping", Zhang et al., ICRA 2016), so a
    well-constrained match is never pulled towards drifting odometry.
    """
    s = 1.0 / np.sqrt(np.diag(prior_information))          # prior standard deviations
    white = information * s[:, None] * s[None, :]
    lam, U = np.linalg.eigh(0.5 * (white + white.T))
    weak = lam < 1.0
    if not weak.any():
        return np.asarray(measured, dtype=np.float64)
    z = between(measured, predicted) / s
    Ud = U[:, weak]
    step_white = Ud @ ((Ud.T @ z) / (lam[weak] + 1.0))
    return compose(measured, step_white * s)


def run_slam(recording: Recording, config: SlamConfig | None = None, *,
             progress: Callable[[str, int, int], None] | None = None) -> tuple[GraphSlam, Trajectory]:
    """Map ``recording``: returns the finished :class:`GraphSlam` and the trajectory of every scan.

    ``progress(stage, done, total)`` is called after each scan (stage ``"scans"``) and per
    keyframe of each refinement pass (stage ``"refine"``). Raises :class:`SlamError` when no scan
    has a usable return.
    """
    config = config or SlamConfig()
    slam = GraphSlam(config)
    odom = recording.scan_odometry()
    n = len(recording.scans)
    usable = 0
    for i, scan in enumerate(recording.scans):
        pts = scan.points(config.max_range)
        usable += len(pts) > 0
        slam.add_scan(pts, odom[i], scan.timestamp)
        if progress is not None:
            progress("scans", i + 1, n)
    if usable == 0:
        raise SlamError(f"{recording.source}: no scan has a return within {config.max_range} m")
    slam.finish(None if progress is None else (lambda d, k: progress("refine", d, k)))
    return slam, slam.trajectory()
