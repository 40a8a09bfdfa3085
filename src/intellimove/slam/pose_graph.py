"""2D pose-graph optimisation with GTSAM.

Nodes are robot poses ``(x, y, theta)`` in the map frame; an edge ``(i, j, z, Ω)`` says pose
``j`` seen from pose ``i`` is ``z`` (metres, radians) with information ``Ω`` for an error in
``j``'s frame (GTSAM ``BetweenFactorPose2``: ``Log(z⁻¹ ⊕ xᵢ⁻¹ ⊕ xⱼ)``, order ``x, y, θ``).
Loop-closure edges can get a robust kernel (``huber`` or ``cauchy``, width in standard
deviations of the edge) so that a wrong closure that slipped through the checks bends the map
less. Huber is convex: a right closure far from the current estimate (drift) still pulls the
graph all the way, with a bounded force; Cauchy ignores large errors, right or wrong.

GTSAM (``pip install 'intellimove[slam]'``) is imported only here, inside the functions that
need it; without it they raise :class:`~intellimove.core.errors.MissingExtraError`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from ..core.errors import MissingExtraError

if TYPE_CHECKING:
    import gtsam


class EdgeKind(enum.Enum):
    """Where a constraint came from."""

    ODOMETRY = "odometry"
    SCAN = "scan"          # scan-to-map matching between consecutive poses
    LOOP = "loop"          # loop closure


@dataclass(frozen=True)
class Edge:
    """Relative pose ``measurement`` of node ``j`` in the frame of node ``i`` with ``information``."""

    i: int
    j: int
    measurement: np.ndarray
    information: np.ndarray
    kind: EdgeKind


def _gtsam() -> ModuleType:
    try:
        import gtsam
    except ImportError as err:  # pragma: no cover - exercised when the extra is missing
        raise MissingExtraError(
            "pose-graph optimisation needs GTSAM: install the 'slam' extra (pip install 'intellimove[slam]')"
        ) from err
    return gtsam


def gtsam_available() -> bool:
    """Whether the ``slam`` extra (GTSAM) is installed."""
    try:
        _gtsam()
    except MissingExtraError:
        return False
    return True


@dataclass
class PoseGraph:
    """Poses and relative constraints, optimised by Levenberg-Marquardt (batch) or iSAM2.

    ``loop_kernel`` is ``"huber"``, ``"cauchy"`` or ``None`` (plain least squares) for loop
    edges, ``loop_kernel_width`` its width in units of the edge's standard deviation (whitened
    error).
    """

    poses: list[np.ndarray] = field(default_factory=list)
    edges: list[Edge] = field(default_factory=list)
    loop_kernel: str | None = "huber"
    loop_kernel_width: float = 3.0
    _isam: gtsam.ISAM2 | None = field(default=None, repr=False)
    _pending_factors: list[Edge] = field(default_factory=list, repr=False)
    _pending_values: list[int] = field(default_factory=list, repr=False)

    def add_node(self, pose: np.ndarray) -> int:
        """Append a node with initial ``pose``; returns its index."""
        self.poses.append(np.asarray(pose, dtype=np.float64).copy())
        self._pending_values.append(len(self.poses) - 1)
        return len(self.poses) - 1

    def add_edge(self, edge: Edge) -> None:
        """Add a constraint between existing nodes."""
        if not (0 <= edge.i < len(self.poses) and 0 <= edge.j < len(self.poses)) or edge.i == edge.j:
            raise ValueError(
                f"edge {edge.i}->{edge.j} must join two different existing nodes (0..{len(self.poses) - 1})"
            )
        self.edges.append(edge)
        self._pending_factors.append(edge)

    @property
    def array(self) -> np.ndarray:
        """``(N, 3)`` current pose estimates."""
        return np.array(self.poses).reshape(-1, 3)

    def _factor(self, gtsam: ModuleType, edge: Edge) -> gtsam.BetweenFactorPose2:
        info = np.asarray(edge.information, dtype=np.float64)
        model = gtsam.noiseModel.Gaussian.Information(0.5 * (info + info.T))
        if edge.kind is EdgeKind.LOOP and self.loop_kernel is not None:
            kernels = {"huber": gtsam.noiseModel.mEstimator.Huber, "cauchy": gtsam.noiseModel.mEstimator.Cauchy}
            if self.loop_kernel not in kernels:
                raise ValueError(f"loop_kernel must be 'huber', 'cauchy' or None, got {self.loop_kernel!r}")
            model = gtsam.noiseModel.Robust.Create(kernels[self.loop_kernel].Create(self.loop_kernel_width), model)
        z = edge.measurement
        return gtsam.BetweenFactorPose2(edge.i, edge.j, gtsam.Pose2(float(z[0]), float(z[1]), float(z[2])), model)

    def _prior(self, gtsam: ModuleType) -> gtsam.PriorFactorPose2:
        p = self.poses[0]
        model = gtsam.noiseModel.Diagonal.Sigmas(np.array([1e-4, 1e-4, 1e-5]))
        return gtsam.PriorFactorPose2(0, gtsam.Pose2(float(p[0]), float(p[1]), float(p[2])), model)

    def optimize(self, *, max_iterations: int = 100) -> np.ndarray:
        """Batch Levenberg-Marquardt over the whole graph from the current estimates.

        Node 0 is held fixed. Updates and returns the ``(N, 3)`` poses. Also resets the
        incremental solver so that :meth:`update` continues from this solution.
        """
        gtsam = _gtsam()
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        if not self.poses:
            return self.array
        graph.add(self._prior(gtsam))
        for k, p in enumerate(self.poses):
            values.insert(k, gtsam.Pose2(float(p[0]), float(p[1]), float(p[2])))
        for e in self.edges:
            graph.add(self._factor(gtsam, e))
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(max_iterations)
        params.setRelativeErrorTol(1e-7)
        params.setAbsoluteErrorTol(1e-9)
        result = gtsam.LevenbergMarquardtOptimizer(graph, values, params).optimize()
        self._store(result)
        self._isam = None
        self._pending_values = list(range(len(self.poses)))
        self._pending_factors = list(self.edges)
        return self.array

    def update(self) -> np.ndarray:
        """Incremental optimisation (iSAM2) with the nodes and edges added since the last call."""
        gtsam = _gtsam()
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        if self._isam is None:
            params = gtsam.ISAM2Params()
            params.setRelinearizeThreshold(0.01)
            self._isam = gtsam.ISAM2(params)
            if self.poses:
                graph.add(self._prior(gtsam))
        for k in self._pending_values:
            p = self.poses[k]
            values.insert(k, gtsam.Pose2(float(p[0]), float(p[1]), float(p[2])))
        for e in self._pending_factors:
            graph.add(self._factor(gtsam, e))
        self._pending_values, self._pending_factors = [], []
        self._isam.update(graph, values)
        self._store(self._isam.calculateEstimate())
        return self.array

    def _store(self, result: gtsam.Values) -> None:
        for k in range(len(self.poses)):
            p = result.atPose2(k)
            self.poses[k] = np.array([p.x(), p.y(), p.theta()])

    def residuals(self, kind: EdgeKind | None = None) -> np.ndarray:
        """Whitened error norm (Mahalanobis distance) of every edge (of ``kind``) at the current poses."""
        from ..core.se2 import between, wrap

        out = []
        for e in self.edges:
            if kind is not None and e.kind is not kind:
                continue
            est = between(self.poses[e.i], self.poses[e.j])
            err = between(e.measurement, est)
            err[2] = wrap(err[2])
            out.append(float(np.sqrt(err @ e.information @ err)))
        return np.array(out)
