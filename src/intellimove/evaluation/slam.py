"""The relative-pose metric of Kümmerle et al. 2009 ("On measuring the accuracy of SLAM algorithms").

A *relation* ``(t1, t2, δ*)`` says that the pose at time ``t2`` seen from the pose at ``t1`` is
``δ*`` (metres, radians), checked by hand. For an estimated trajectory the relative pose is
``δ = x(t1)⁻¹ ⊕ x(t2)`` and the error is ``δ*⁻¹ ⊕ δ``; the *translational error* of a relation is
the length of its translation (equal to ``|t(δ) - t(δ*)|``) and the *rotational error* the
absolute value of its angle. The score is the mean and standard deviation of each over the
relations, as the paper's tables report them.

A relation is scored when both its times match a trajectory time within ``tolerance`` seconds
(the nearest one). If both times match the *same* trajectory entry the relation measures
nothing about the trajectory (its estimate is the identity, whatever the trajectory); such
relations are flagged in :attr:`RelationScore.same_pose` so a report can leave them out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.recording import Relations, Trajectory
from ..core.se2 import between, wrap


@dataclass(frozen=True, eq=False)
class RelationScore:
    """Per-relation errors of the relations that could be matched to the trajectory.

    ``index`` are the scored relations' rows in the :class:`Relations`, ``translational`` (m)
    and ``rotational`` (rad) their errors, ``same_pose`` whether both ends matched one entry.
    """

    index: np.ndarray
    translational: np.ndarray
    rotational: np.ndarray
    same_pose: np.ndarray

    def __len__(self) -> int:
        return int(self.index.shape[0])

    def subset(self, mask: np.ndarray) -> RelationScore:
        """The scores of the relations selected by boolean ``mask``."""
        return RelationScore(self.index[mask], self.translational[mask], self.rotational[mask], self.same_pose[mask])

    def distinct(self) -> RelationScore:
        """Only the relations whose two ends matched two different trajectory entries."""
        return self.subset(~self.same_pose)

    @property
    def translational_mean(self) -> float:
        return float(self.translational.mean()) if len(self) else float("nan")

    @property
    def translational_std(self) -> float:
        return float(self.translational.std()) if len(self) else float("nan")

    @property
    def rotational_mean_deg(self) -> float:
        return float(np.degrees(self.rotational.mean())) if len(self) else float("nan")

    @property
    def rotational_std_deg(self) -> float:
        return float(np.degrees(self.rotational.std())) if len(self) else float("nan")


def match_times(times: np.ndarray, query: np.ndarray, tolerance: float) -> np.ndarray:
    """Index of the nearest entry of sorted ``times`` for each ``query`` time, or -1 when the
    nearest is more than ``tolerance`` seconds away."""
    times = np.asarray(times, dtype=np.float64)
    query = np.asarray(query, dtype=np.float64)
    if times.size == 0:
        return np.full(query.shape, -1, dtype=np.int64)
    hi = np.clip(np.searchsorted(times, query), 0, len(times) - 1)
    lo = np.clip(hi - 1, 0, len(times) - 1)
    pick = np.where(np.abs(times[lo] - query) <= np.abs(times[hi] - query), lo, hi)
    return np.where(np.abs(times[pick] - query) <= tolerance, pick, -1).astype(np.int64)


def score_relations(trajectory: Trajectory, relations: Relations, *, time_offset: float = 0.0,
                    tolerance: float = 0.01) -> RelationScore:
    """Errors of ``trajectory`` on ``relations``.

    ``time_offset`` (s) is added to the trajectory's times before matching (to bring a log's
    clock onto the relations' clock); ``tolerance`` (s) is the largest accepted time difference.

    >>> traj = Trajectory(np.array([0.0, 1.0]), np.array([[0, 0, 0], [1.0, 0, 0.1]]))
    >>> rel = Relations(np.array([0.0]), np.array([1.0]), np.array([[1.1, 0.0, 0.0]]))
    >>> s = score_relations(traj, rel)
    >>> round(s.translational_mean, 6), round(s.rotational_mean_deg, 3)
    (0.1, 5.73)
    """
    t = np.asarray(trajectory.timestamps) + time_offset
    order = np.argsort(t, kind="stable")
    ts = t[order]
    a = match_times(ts, relations.t1, tolerance)
    b = match_times(ts, relations.t2, tolerance)
    ok = (a >= 0) & (b >= 0)
    ia, ib = order[a[ok]], order[b[ok]]
    est = between(trajectory.poses[ia], trajectory.poses[ib])
    err = between(relations.delta[ok], est)
    return RelationScore(np.flatnonzero(ok), np.hypot(err[:, 0], err[:, 1]), np.abs(wrap(err[:, 2])), ia == ib)
