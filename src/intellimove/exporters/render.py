"""Pictures of the semantic map: grid, rooms by category, doors, objects and the room graph.

Drawn in the map frame (metres, x right, y up) with matplotlib's Agg backend; the file is
written under a temporary name and renamed into place.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..core.grid import OccupancyGrid
from ..core.semantic_map import DoorKind, SemanticMap
from ..core.vocabulary import VOCABULARY
from ..io.atomic import atomic_file

if TYPE_CHECKING:
    from matplotlib.axes import Axes

_MARKERS = "osD^vP*Xph<>8d"
_PATH_COLOURS = ("#d6336c", "#1971c2", "#2f9e44", "#f08c00", "#7048e8")


_PALETTE = {
    "office": "#4e79a7", "conference room": "#f28e2b", "classroom": "#59a14f", "lab": "#17becf",
    "library": "#9c755f", "kitchen": "#e15759", "dining room": "#ff9da7", "bathroom": "#b07aa1",
    "corridor": "#edc948", "lobby": "#bcbd22", "stairs": "#7f7f7f", "elevator": "#4d4d4d",
    "storage": "#d37295", "utility room": "#fabfd2", "gym": "#86bcb6", "shop": "#f1ce63",
    "bedroom": "#8cd17d", "living room": "#ffbe7d", "balcony": "#a0cbe8", "room": "#cccccc",
}


def _metric_axes(ax: Axes, extent: tuple[float, float, float, float]) -> None:
    """Equal-aspect axes over ``(xmin, xmax, ymin, ymax)`` metres, labelled."""
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.tick_params(labelsize=7)
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)


def category_colours() -> dict[str, tuple[float, float, float]]:
    """A fixed colour per room category (stable across maps)."""
    from matplotlib.colors import to_rgb

    return {c: to_rgb(_PALETTE.get(c, "#cccccc")) for c in VOCABULARY}


def render_map(
    smap: SemanticMap,
    path: str | os.PathLike,
    *,
    title: str | None = None,
    show_objects: bool = True,
    show_graph: bool = True,
    paths: Sequence[tuple[np.ndarray, str]] = (),
    dpi: int = 150,
) -> Path:
    """Draw ``smap`` to a PNG at ``path``.

    ``paths`` are optional ``(polyline, label)`` pairs — ``(N, 2)`` map-frame metres, e.g. the
    metric path of a plan — drawn on top with a legend. Returns the file written.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    grid = smap.grid
    xmin, xmax, ymin, ymax = grid.extent
    width_m, height_m = xmax - xmin, ymax - ymin
    scale = min(24.0 / width_m, 24.0 / height_m, 0.5)
    bottom = 0.5 if paths else 0.0
    fig_w, fig_h = max(6.0, width_m * scale) + 3.2, max(4.0, height_m * scale) + 0.6 + bottom
    fig, ax = plt.subplots(figsize=(fig_w, fig_h), dpi=dpi)
    fig.subplots_adjust(left=0.03, right=1 - 3.0 / fig_w, top=1 - 0.45 / fig_h, bottom=0.03 + bottom / fig_h)

    base = np.full((*grid.shape, 3), 0.82)
    base[grid.free] = 1.0
    base[grid.occupied] = 0.12
    colours = category_colours()
    tint = np.zeros((*grid.shape, 3))
    has_room = smap.room_labels > 0
    lut = np.zeros((int(smap.room_labels.max(initial=0)) + 1, 3))
    for r in smap.rooms.values():
        lut[r.id] = colours.get(r.category, (0.6, 0.6, 0.6))
    tint = lut[smap.room_labels]
    img = base.copy()
    free_room = has_room & grid.free
    img[free_room] = 0.55 * base[free_room] + 0.45 * tint[free_room]
    ax.imshow(img, extent=(xmin, xmax, ymin, ymax), interpolation="nearest", origin="upper")

    fs = float(np.clip(5.0 + 120.0 / max(width_m, height_m), 4.5, 9.0))
    if show_graph:
        for d in smap.doors.values():
            a, b = (smap.rooms[i].anchor for i in d.rooms)
            ax.plot([a[0], d.center[0], b[0]], [a[1], d.center[1], b[1]], "-", color="#1f3b73",
                    lw=0.8, alpha=0.7, zorder=3)
        anchors = np.array([r.anchor for r in smap.rooms.values()]).reshape(-1, 2)
        ax.plot(anchors[:, 0], anchors[:, 1], "o", ms=2.5, color="#1f3b73", zorder=4)
    for d in smap.doors.values():
        (x0, y0), (x1, y1) = d.endpoints
        style = "--" if d.kind is DoorKind.OPENING else "-"
        ax.plot([x0, x1], [y0, y1], style, color="#e8590c" if d.is_open else "#c92a2a",
                lw=2.2 if d.kind is DoorKind.DOOR else 1.2, solid_capstyle="butt", zorder=5)

    handles = []
    if show_objects and smap.objects:
        labels = sorted({o.label for o in smap.objects.values()})
        cmap = matplotlib.colormaps["tab10"]
        for k, label in enumerate(labels):
            pts = np.array([(o.x, o.y) for o in smap.objects.values() if o.label == label])
            look: dict[str, Any] = {"marker": _MARKERS[k % len(_MARKERS)], "color": cmap(k % 10), "ms": 3.2,
                                    "mec": "black", "mew": 0.3, "ls": "none"}
            ax.plot(pts[:, 0], pts[:, 1], zorder=6, **look)
            handles.append(Line2D([], [], label=label, **look))

    for r in smap.rooms.values():
        small = r.area < 12.0
        ax.text(r.anchor[0], r.anchor[1], r.name, fontsize=fs * (0.75 if small else 1.0), ha="center",
                va="center", zorder=7, bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none",
                                             "alpha": 0.75})
    path_handles = []
    for k, (poly, label) in enumerate(paths):
        poly = np.asarray(poly)
        colour = _PATH_COLOURS[k % len(_PATH_COLOURS)]
        ax.plot(poly[:, 0], poly[:, 1], "-", color=colour, lw=2.2, zorder=8)
        ax.plot(poly[0, 0], poly[0, 1], "o", color=colour, ms=7, mec="black", mew=0.6, zorder=9)
        ax.plot(poly[-1, 0], poly[-1, 1], "*", color=colour, ms=12, mec="black", mew=0.6, zorder=9)
        path_handles.append(Line2D([], [], color=colour, lw=2.2, marker="*", ms=8, label=label))

    used = [c for c in VOCABULARY if any(r.category == c for r in smap.rooms.values())]
    cat_handles = [Patch(color=colours[c], alpha=0.6, label=c) for c in used]
    door_handles = [Line2D([], [], color="#e8590c", lw=2.2, label="door"),
                    Line2D([], [], color="#e8590c", lw=1.2, ls="--", label="opening")]
    if show_graph:
        door_handles.append(Line2D([], [], color="#1f3b73", lw=0.8, marker="o", ms=2.5, label="room graph"))
    if path_handles:
        fig.legend(handles=path_handles, loc="lower center", ncol=min(3, len(path_handles)), fontsize=8,
                   frameon=False, bbox_to_anchor=(0.45, 0.0))
    leg1 = ax.legend(handles=cat_handles + door_handles, title="rooms", loc="upper left",
                     bbox_to_anchor=(1.01, 1.0), fontsize=7, title_fontsize=8, frameon=False)
    ax.add_artist(leg1)
    if handles:
        ax.legend(handles=handles, title="objects", loc="lower left", bbox_to_anchor=(1.01, 0.0),
                  fontsize=6.5, title_fontsize=8, frameon=False, ncol=1 if len(handles) <= 24 else 2)
    _metric_axes(ax, (xmin, xmax, ymin, ymax))
    summary = f"{len(smap.rooms)} rooms, {len(smap.doors)} doors, {len(smap.objects)} objects"
    ax.set_title(f"{title} — {summary}" if title else summary, fontsize=10)
    path = Path(path)
    with atomic_file(path) as handle:
        fig.savefig(handle, format="png")
    plt.close(fig)
    return path


def render_occupancy(
    grid: OccupancyGrid,
    path: str | os.PathLike,
    *,
    trajectory: np.ndarray | None = None,
    links: Sequence[tuple[Sequence[float], Sequence[float]]] = (),
    title: str | None = None,
    dpi: int = 150,
) -> Path:
    """Draw an :class:`~intellimove.core.grid.OccupancyGrid` (black occupied, white free, grey
    unknown) with an optional trajectory (``(N, 2+)`` map-frame metres) and line segments
    ``links`` (pairs of map-frame points, e.g. loop closures). Returns the path written."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    xmin, xmax, ymin, ymax = grid.extent
    width_m, height_m = xmax - xmin, ymax - ymin
    scale = min(14.0 / max(width_m, 1e-9), 14.0 / max(height_m, 1e-9))
    fig, ax = plt.subplots(figsize=(max(4.0, width_m * scale) + 0.8, max(4.0, height_m * scale) + 0.8), dpi=dpi)
    img = np.full(grid.shape, 0.78)
    known = ~grid.unknown
    img[known] = 1.0 - grid.data[known].astype(float) / 100.0
    ax.imshow(img, cmap="gray", vmin=0.0, vmax=1.0, extent=(xmin, xmax, ymin, ymax), interpolation="nearest",
              origin="upper")
    for a, b in links:
        ax.plot([a[0], b[0]], [a[1], b[1]], "-", color="#2b8a3e", lw=0.4, alpha=0.5, zorder=3)
    if trajectory is not None and len(trajectory):
        traj = np.asarray(trajectory)
        ax.plot(traj[:, 0], traj[:, 1], "-", color="#d6336c", lw=0.6, alpha=0.8, zorder=4)
        ax.plot(traj[0, 0], traj[0, 1], "o", color="#1971c2", ms=4, zorder=5)
    _metric_axes(ax, (xmin, xmax, ymin, ymax))
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = Path(path)
    with atomic_file(path) as handle:
        fig.savefig(handle, format="png")
    plt.close(fig)
    return path
