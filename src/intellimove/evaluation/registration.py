"""Registering one map image onto another by a similarity transform (rotation, scale, shift).

Used by the room benchmark's end-to-end check: the map SLAM builds from a log is laid onto the
benchmark's drawing of the same building, so the rooms found on the SLAM map can be scored
against the drawing's ground truth. The free space of both maps is matched: for every rotation
and scale of a coarse-to-fine search, the best shift is the peak of the FFT cross-correlation
of the two (blurred) free masks, scored as ``peak / sqrt(|moving| * |fixed|)`` (1 = the free
spaces coincide). Images are ``(row, col)`` boolean masks; transforms map the moving image's
pixel ``(x = col, y = row)`` to the fixed image's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..core.errors import MapValueError


@dataclass(frozen=True)
class Similarity:
    """``matrix`` (2 x 3, float64) maps moving ``(x, y)`` pixels to fixed ones; ``angle``
    (radians, counter-clockwise in the image as displayed), ``scale`` and ``score`` (0..1)."""

    matrix: np.ndarray
    angle: float
    scale: float
    score: float

    def warp(self, image: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
        """``image`` (moving frame; labels or a mask) resampled by nearest neighbour into the
        fixed frame of ``shape`` = (rows, cols); 0 where nothing maps."""
        src = image.astype(np.float32)
        out = cv2.warpAffine(src, self.matrix, (shape[1], shape[0]), flags=cv2.INTER_NEAREST,
                             borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        return out.astype(image.dtype)


def _rotated(mask: np.ndarray, angle_deg: float, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """``mask`` rotated by ``angle_deg`` and scaled about its centre into a canvas that holds
    it whole; returns the image and the 2 x 3 matrix from ``mask`` pixels to canvas pixels."""
    h, w = mask.shape
    m = cv2.getRotationMatrix2D((w / 2.0, h / 2.0), angle_deg, scale)
    corners = np.array([[0, 0, 1], [w, 0, 1], [0, h, 1], [w, h, 1]], float) @ m.T
    lo = corners.min(axis=0)
    hi = corners.max(axis=0)
    m[:, 2] -= lo
    size = np.ceil(hi - lo).astype(int) + 1
    out = cv2.warpAffine(mask, m, (int(size[0]), int(size[1])), flags=cv2.INTER_LINEAR)
    return out, m


def _best_shift(moving: np.ndarray, fixed_fft: np.ndarray, shape: tuple[int, int]) -> tuple[float, int, int]:
    """Peak of the cross-correlation of ``moving`` (placed at the origin of a canvas of
    ``shape``) with the fixed image whose FFT is ``fixed_fft``: ``(peak, dy, dx)``."""
    pad = np.zeros(shape, np.float32)
    pad[:moving.shape[0], :moving.shape[1]] = moving
    corr = np.fft.irfft2(fixed_fft * np.conj(np.fft.rfft2(pad)), s=shape)
    idx = int(np.argmax(corr))
    dy, dx = divmod(idx, shape[1])
    if dy > shape[0] // 2:
        dy -= shape[0]
    if dx > shape[1] // 2:
        dx -= shape[1]
    return float(corr.flat[idx]), dy, dx


def _search(moving: np.ndarray, fixed: np.ndarray, angles: np.ndarray, scales: np.ndarray
            ) -> tuple[float, float, float, np.ndarray]:
    """Best ``(score, angle_deg, scale, matrix)`` over the grid of angles and scales."""
    fh, fw = fixed.shape
    mh, mw = moving.shape
    diag = int(math.ceil(math.hypot(mh, mw) * float(scales.max()))) + 2
    shape = (cv2.getOptimalDFTSize(fh + diag), cv2.getOptimalDFTSize(fw + diag))
    pad = np.zeros(shape, np.float32)
    pad[:fh, :fw] = fixed
    fixed_fft = np.fft.rfft2(pad)
    norm_f = float(fixed.sum())
    best = (-1.0, 0.0, 1.0, np.eye(2, 3))
    for s in scales.tolist():
        for a in angles.tolist():
            rot, m = _rotated(moving, a, s)
            peak, dy, dx = _best_shift(rot, fixed_fft, shape)
            score = peak / math.sqrt(max(float(rot.sum()), 1e-9) * max(norm_f, 1e-9))
            if score > best[0]:
                m2 = m.copy()
                m2[:, 2] += (dx, dy)
                best = (score, a, s, m2)
    return best


def register_similarity(moving: np.ndarray, fixed: np.ndarray, *, scale_range: tuple[float, float] = (0.8, 1.25),
                        coarse: int = 4) -> Similarity:
    """The similarity transform that lays the free mask ``moving`` best onto ``fixed``.

    Coarse-to-fine: every 2 degrees and 4 % of scale on images ``coarse`` times smaller,
    then 0.5 degree / 1 % at half size, then 0.2 degree / 0.4 % at full size around the best.
    """
    if moving.ndim != 2 or fixed.ndim != 2 or not moving.any() or not fixed.any():
        raise MapValueError("registration needs two 2D masks with some free cells each")
    lo, hi = scale_range
    result: tuple[float, float, float, np.ndarray] | None = None
    a0, s0 = 0.0, 1.0
    for level, (f, da, ds, span_a, span_s) in enumerate(((coarse, 2.0, 0.04, 180.0, None),
                                                          (2, 0.5, 0.01, 3.0, 0.05),
                                                          (1, 0.2, 0.004, 0.6, 0.012))):
        m = cv2.resize(moving.astype(np.float32), None, fx=1 / f, fy=1 / f, interpolation=cv2.INTER_AREA)
        x = cv2.resize(fixed.astype(np.float32), None, fx=1 / f, fy=1 / f, interpolation=cv2.INTER_AREA)
        sigma = 1.0 if f > 1 else 2.0
        m = cv2.GaussianBlur(m, (0, 0), sigma)
        x = cv2.GaussianBlur(x, (0, 0), sigma)
        if level == 0:
            angles = np.arange(-180.0, 180.0, da)
            scales = np.exp(np.arange(math.log(lo), math.log(hi) + 1e-9, ds))
        else:
            angles = a0 + np.arange(-span_a, span_a + 1e-9, da)
            assert span_s is not None
            scales = s0 * np.exp(np.arange(-span_s, span_s + 1e-9, ds))
        result = _search(m, x, angles, scales)
        a0, s0 = result[1], result[2]
        if f > 1:  # the matrix at this level, in full-size pixels
            mat = result[3].copy()
            mat[:, 2] *= f
            result = (result[0], result[1], result[2], mat)
    assert result is not None
    score, a, s, mat = result
    return Similarity(mat, math.radians(a), s, score)

