"""The raster-size limit every importer that sizes its grid from the data checks."""

from __future__ import annotations

import math

from ..core.errors import MapFormatError, MapValueError, brief

#: Largest grid (cells) an importer allocates. A dwelling at 0.05 m needs well under 1 M cells
#: and the largest shared office floor about 3 M; more means a wrong scale, an outlier
#: coordinate or a tiny resolution, refused before the grid is allocated.
MAX_CELLS = 25_000_000


def check_resolution(resolution: object, where: str) -> float:
    """``resolution`` (metres per cell) as a float, or :class:`MapValueError` naming ``where``
    unless it is a finite number > 0."""
    if isinstance(resolution, bool) or not isinstance(resolution, int | float) or not (
            math.isfinite(resolution) and resolution > 0):
        raise MapValueError(f"{where}: resolution must be a finite number > 0 (metres per cell), "
                            f"got {brief(resolution)}")
    return float(resolution)


def check_raster(width_m: float, height_m: float, resolution: float, where: str, hint: str = "") -> None:
    """Refuse, before anything is allocated, a grid of ``width_m`` x ``height_m`` metres at
    ``resolution`` m/cell that would exceed :data:`MAX_CELLS` (or whose size is not finite, as
    from a coordinate of 1e308); ``hint`` says what to check (the scale, an outlier vertex)."""
    w, h = width_m / resolution, height_m / resolution
    if not (math.isfinite(w) and math.isfinite(h)) or (w + 1) * (h + 1) > MAX_CELLS:
        size = (f"{width_m:.4g} m x {height_m:.4g} m" if math.isfinite(width_m) and math.isfinite(height_m)
                else "a non-finite extent")
        raise MapFormatError(
            f"{where}: the plan spans {size} ({w:.4g} x {h:.4g} cells at {resolution} m): more than the limit of "
            f"{MAX_CELLS:,} cells; {hint or 'check the scale, the coordinates or the resolution'}")
