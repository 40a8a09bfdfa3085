"""Gaussian fusion of positions (map frame, metres; covariances in m²), on stacks of 2-vectors
``(n, 2)`` and 2x2 matrices ``(n, 2, 2)``."""

from __future__ import annotations

import numpy as np

from .association import inverse2

_I2 = np.eye(2)


def predict_covariance(p: np.ndarray, last_update: np.ndarray, t: float, process_noise: float) -> np.ndarray:
    """Covariances ``p`` grown by a random walk of ``process_noise`` m per sqrt(s) from
    ``last_update`` to ``t`` (s); a ``last_update`` of ``-inf`` (never updated) adds nothing."""
    q = process_noise ** 2 * np.where(np.isfinite(last_update), np.maximum(t - last_update, 0.0), 0.0)
    return p + q[:, None, None] * _I2


def kalman_update(mu: np.ndarray, p: np.ndarray, z: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Static Kalman update of means ``mu`` with covariances ``p`` by measurements ``z`` with
    covariances ``r`` (the Joseph form, which keeps ``p`` symmetric): the new means and
    covariances.

    Examples
    --------
    >>> mu, p = kalman_update(np.zeros((1, 2)), np.eye(2)[None], np.ones((1, 2)), np.eye(2)[None])
    >>> mu.tolist(), p[0].tolist()
    ([[0.5, 0.5]], [[0.5, 0.0], [0.0, 0.5]])
    """
    k = p @ inverse2(p + r)
    new_mu = mu + np.einsum("nij,nj->ni", k, z - mu)
    ik = _I2 - k
    return new_mu, ik @ p @ ik.transpose(0, 2, 1) + k @ r @ k.transpose(0, 2, 1)


def fuse_two(mu_a: np.ndarray, p_a: np.ndarray, mu_b: np.ndarray, p_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The product of two Gaussians (mean ``(2,)``, covariance ``(2, 2)``) in information form:
    the mean and covariance of one object estimated twice independently."""
    info = inverse2(np.stack([p_a, p_b]))
    p = inverse2((info[0] + info[1])[None])[0]
    return p @ (info[0] @ mu_a + info[1] @ mu_b), p
