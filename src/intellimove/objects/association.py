"""Data association: which detection of a frame belongs to which mapped instance.

Per frame, one global assignment (:func:`scipy.optimize.linear_sum_assignment`) over a cost
matrix of detections x instances, augmented with one "new instance" column per detection:

* position: the squared Mahalanobis distance ``d2 = (z - m)^T (P + R)^-1 (z - m)`` between
  detection ``z`` (covariance ``R``) and instance mean ``m`` (covariance ``P``), map frame;
  a pair with ``d2 > gate`` is not allowed (default: the 99 % quantile of chi^2 with two
  degrees of freedom, 9.21);
* label: ``label_cost * (1 - share)``, where ``share`` is the fraction of the instance's
  detections that carried the detection's label. A detection of the instance's own label
  pays nothing; another label pays up to ``label_cost``, so it joins the instance only when
  it lies well inside the gate (a detector that calls a chair a sofa now and then), and
  within a frame each detection's own label wins;
* a detection left without an instance, or whose best pair costs more than ``new_cost``,
  starts a new instance.

Every detection and every instance is used at most once per frame: two detections of one
label in one frame are two objects.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

#: 99 % quantile of the chi-square distribution with 2 degrees of freedom.
CHI2_2_99 = 9.2103
#: 95 % quantile of the chi-square distribution with 2 degrees of freedom.
CHI2_2_95 = 5.9915


def inverse2(m: np.ndarray) -> np.ndarray:
    """Inverses of a stack of symmetric 2x2 matrices (``(..., 2, 2)``)."""
    a, b, d = m[..., 0, 0], m[..., 0, 1], m[..., 1, 1]
    det = a * d - b * b
    out = np.empty_like(m)
    out[..., 0, 0] = d / det
    out[..., 1, 1] = a / det
    out[..., 0, 1] = out[..., 1, 0] = -b / det
    return out


def mahalanobis2(z: np.ndarray, r: np.ndarray, m: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``(D, T)`` squared Mahalanobis distances between detections ``z`` (``(D, 2)``, m) with
    covariances ``r`` (``(D, 2, 2)``, m^2) and instances ``m`` (``(T, 2)``) with ``p``.

    Examples
    --------
    >>> z = np.array([[1.0, 0.0]]); r = np.eye(2)[None] * 0.5
    >>> mahalanobis2(z, r, np.zeros((1, 2)), np.eye(2)[None] * 0.5).tolist()
    [[1.0]]
    """
    dx = z[:, None, :] - m[None, :, :]
    s = r[:, None, :, :] + p[None, :, :, :]
    a, b, d = s[..., 0, 0], s[..., 0, 1], s[..., 1, 1]
    det = a * d - b * b
    x, y = dx[..., 0], dx[..., 1]
    return (d * x * x - 2 * b * x * y + a * y * y) / det


def assign(cost: np.ndarray, new_cost: float) -> tuple[list[tuple[int, int]], list[int]]:
    """Globally cheapest assignment of rows (detections) to columns (instances) of ``cost``
    (``inf`` = not allowed), where leaving a row unassigned costs ``new_cost``.

    Returns ``(pairs, unassigned rows)``.

    Examples
    --------
    >>> assign(np.array([[1.0, 2.0], [1.5, np.inf]]), 5.0)
    ([(0, 1), (1, 0)], [])
    >>> assign(np.array([[6.0]]), 5.0)
    ([], [0])
    """
    n_rows, n_cols = cost.shape
    if n_rows == 0:
        return [], []
    if n_cols == 0:
        return [], list(range(n_rows))
    # a huge finite cost instead of inf keeps every problem feasible; such pairs are dropped
    big = 1e9
    aug = np.full((n_rows, n_cols + n_rows), big)
    aug[:, :n_cols] = np.where(np.isfinite(cost), cost, big)
    aug[np.arange(n_rows), n_cols + np.arange(n_rows)] = new_cost
    rows, cols = linear_sum_assignment(aug)
    pairs, unassigned = [], []
    for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
        if c < n_cols and aug[r, c] < big and aug[r, c] <= new_cost:
            pairs.append((r, c))
        else:
            unassigned.append(r)
    return pairs, sorted(unassigned)


def association_costs(z: np.ndarray, r: np.ndarray, labels: np.ndarray, m: np.ndarray, p: np.ndarray,
                      label_share: np.ndarray, *, gate: float = CHI2_2_99, label_cost: float = 6.0) -> np.ndarray:
    """The ``(D, T)`` cost matrix of the module docstring; ``labels`` are the detections'
    label numbers and ``label_share[t, k]`` the fraction of instance t's detections with
    label k. Pairs outside the gate are ``inf``."""
    d2 = mahalanobis2(z, r, m, p)
    share = label_share[:, labels].T  # (D, T)
    cost = d2 + label_cost * (1.0 - share)
    cost[d2 > gate] = np.inf
    return cost
