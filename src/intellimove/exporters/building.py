"""Pictures of a building: one per floor with its connectors, and an overview with the floors
side by side and a cross-floor plan's legs drawn on them.

Each floor is drawn in its own map frame (metres, x right, y up): grid, rooms tinted by
category, doors, the connector stops (lifts as squares, stairs as triangles, named), and the
plan's leg on that floor (start circle, end star). Files are written under a temporary name and
renamed into place.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.building import Building, Floor
from ..core.semantic_map import DoorKind
from ..io.atomic import atomic_file
from .render import _metric_axes, category_colours

if TYPE_CHECKING:
    from matplotlib.axes import Axes

_LEG = "#d6336c"


def _draw_floor(ax: Axes, building: Building, floor: Floor, legs: Sequence[np.ndarray], *, labels: bool) -> None:
    smap = floor.map
    grid = smap.grid
    xmin, xmax, ymin, ymax = grid.extent
    base = np.full((*grid.shape, 3), 0.82)
    base[grid.free] = 1.0
    base[grid.occupied] = 0.12
    colours = category_colours()
    lut = np.zeros((int(smap.room_labels.max(initial=0)) + 1, 3))
    for r in smap.rooms.values():
        lut[r.id] = colours.get(r.category, (0.6, 0.6, 0.6))
    tint = lut[smap.room_labels]
    sel = (smap.room_labels > 0) & grid.free
    img = base.copy()
    img[sel] = 0.55 * base[sel] + 0.45 * tint[sel]
    ax.imshow(img, extent=(xmin, xmax, ymin, ymax), interpolation="nearest", origin="upper")
    for d in smap.doors.values():
        (x0, y0), (x1, y1) = d.endpoints
        ax.plot([x0, x1], [y0, y1], "--" if d.kind is DoorKind.OPENING else "-", color="#e8590c",
                lw=1.6 if d.kind is DoorKind.DOOR else 0.8, solid_capstyle="butt", zorder=5)
    span = max(xmax - xmin, ymax - ymin, 1.0)
    fs = float(np.clip(4.0 + 100.0 / span, 4.0, 8.0))
    if labels:
        for r in smap.rooms.values():
            if r.name.startswith("room ") or r.area < 4.0:
                continue
            ax.text(r.anchor[0], r.anchor[1], r.name, fontsize=fs * 0.8, ha="center", va="center", zorder=6,
                    bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.6})
    for c in building.connectors_on(floor.name):
        s = c.stop_on(floor.name)
        assert s is not None
        ax.plot(s.x, s.y, "s" if c.kind == "lift" else "^", ms=8, color="#1971c2" if c.kind == "lift" else "#2f9e44",
                mec="black", mew=0.7, zorder=8)
        ax.text(s.x, s.y + 0.03 * span, c.name, fontsize=fs, ha="center", va="bottom", zorder=9, color="#0b3d91",
                bbox={"boxstyle": "round,pad=0.12", "fc": "white", "ec": "#1971c2", "alpha": 0.85})
    for poly in legs:
        poly = np.asarray(poly)
        ax.plot(poly[:, 0], poly[:, 1], "-", color=_LEG, lw=2.0, zorder=10)
        ax.plot(poly[0, 0], poly[0, 1], "o", color=_LEG, ms=6, mec="black", mew=0.6, zorder=11)
        ax.plot(poly[-1, 0], poly[-1, 1], "*", color=_LEG, ms=11, mec="black", mew=0.6, zorder=11)
    _metric_axes(ax, (xmin, xmax, ymin, ymax))


def _legs_by_floor(plan: Any) -> dict[str, list[np.ndarray]]:
    out: dict[str, list[np.ndarray]] = {}
    if plan is not None:
        for leg in plan.legs:
            out.setdefault(leg.floor, []).append(np.asarray(leg.plan.waypoints))
    return out


def _save(fig: Any, path: Path) -> Path:
    import matplotlib.pyplot as plt

    with atomic_file(path) as handle:
        fig.savefig(handle, format="png")
    plt.close(fig)
    return path


def render_building(building: Building, path: str | os.PathLike, *, plan: Any = None, title: str | None = None,
                    dpi: int = 110, floor_width: float = 5.0) -> Path:
    """The overview: every floor side by side (lowest on the left) with the connectors and, when
    ``plan`` (a :class:`~intellimove.planning.building.BuildingPlan`) is given, its legs and
    transitions in the title. Returns the PNG written."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = len(building.floors)
    ratios = []
    for f in building.floors:
        xmin, xmax, ymin, ymax = f.map.grid.extent
        ratios.append((ymax - ymin) / max(xmax - xmin, 1e-9))
    h = floor_width * float(np.clip(max(ratios), 0.3, 2.0))
    fig, axes = plt.subplots(1, n, figsize=(floor_width * n, h + 1.0), dpi=dpi, squeeze=False)
    legs = _legs_by_floor(plan)
    for ax, f in zip(axes[0], building.floors, strict=True):
        _draw_floor(ax, building, f, legs.get(f.name, []), labels=True)
        ax.set_title(f"{f.name} (elevation {f.elevation:g} m)", fontsize=9)
    head = title or building.name
    if plan is not None:
        steps = "; ".join(t.describe() for t in plan.transitions) or "no change of floor"
        head += f" — {plan.goal}: {steps}; cost {plan.cost:.1f} m"
    fig.suptitle(head, fontsize=10)
    fig.tight_layout()
    return _save(fig, Path(path))


def render_floor(building: Building, floor: str, path: str | os.PathLike, *, plan: Any = None,
                 dpi: int = 130) -> Path:
    """One floor with its connectors (and the plan's leg on it, when given)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    f = building.floor(floor)
    xmin, xmax, ymin, ymax = f.map.grid.extent
    w = 8.0
    h = w * float(np.clip((ymax - ymin) / max(xmax - xmin, 1e-9), 0.3, 2.0))
    fig, ax = plt.subplots(figsize=(w, h + 0.6), dpi=dpi)
    _draw_floor(ax, building, f, _legs_by_floor(plan).get(f.name, []), labels=True)
    ax.set_title(f"{building.name} — floor {f.name}: {len(f.map.rooms)} rooms, "
                 f"{len(building.connectors_on(f.name))} connectors", fontsize=9)
    fig.tight_layout()
    return _save(fig, Path(path))


def floor_picture_path(path: str | os.PathLike, floor: str) -> Path:
    """Where :func:`render_floor` output goes beside an overview ``path``: ``NAME_<floor>.png``."""
    p = Path(path)
    safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in floor)
    return p.with_name(f"{p.stem}_{safe}{p.suffix or '.png'}")
