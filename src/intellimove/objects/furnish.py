"""Synthetic furniture for floor plans that carry none.

Floor plans give rooms but no objects. :func:`furnish` places, on request, the objects a
room of each category typically holds (:data:`FURNISHING`), on free cells of the room,
deterministically for a given seed. Every object it makes has ``source="synthetic"``, so
nothing downstream mistakes it for an observation.

The table gives, per category, ``(label, count rule, size, placement)``:

* count rule ``(fixed, per_m2, max)``: ``fixed + floor(area * per_m2)`` objects, at most
  ``max``;
* size ``(length, width, height)`` in metres;
* placement ``wall`` (against a wall, facing into the room), ``open`` (away from walls),
  ``on <label>`` (standing on an object of that label placed before it, e.g. a monitor on
  a desk) or ``at <label>`` (on the floor in front of one, e.g. a chair at a desk).

Sizes and counts are typical values for office and school furniture, chosen by hand; the
table is documented in ``docs/furnishing.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from ..core.grid import FREE, distance_to_zero
from ..core.semantic_map import ObjectInstance, SemanticMap


@dataclass(frozen=True)
class Furnishing:
    label: str
    fixed: int
    per_m2: float
    max_count: int
    size: tuple[float, float, float]
    placement: str  # "wall" | "open" | "on <label>" | "at <label>"


def _f(label: str, fixed: int, per_m2: float, max_count: int, size: tuple[float, float, float],
       placement: str) -> Furnishing:
    return Furnishing(label, fixed, per_m2, max_count, size, placement)


FURNISHING: dict[str, tuple[Furnishing, ...]] = {
    "office": (
        _f("desk", 1, 1 / 10, 12, (1.4, 0.7, 0.75), "wall"),
        _f("office chair", 1, 1 / 10, 12, (0.6, 0.6, 1.0), "at desk"),
        _f("monitor", 1, 1 / 10, 12, (0.6, 0.2, 0.45), "on desk"),
        _f("bookcase", 0, 1 / 15, 3, (0.9, 0.35, 1.9), "wall"),
        _f("trash can", 1, 0, 1, (0.3, 0.3, 0.4), "wall"),
        _f("plant", 0, 1 / 25, 2, (0.4, 0.4, 1.2), "wall"),
    ),
    "conference room": (
        _f("conference table", 1, 0, 1, (2.4, 1.2, 0.75), "open"),
        _f("chair", 4, 1 / 4, 14, (0.55, 0.55, 0.9), "open"),
        _f("projector", 1, 0, 1, (0.35, 0.3, 0.15), "on conference table"),
        _f("whiteboard", 1, 0, 1, (1.8, 0.1, 1.2), "wall"),
        _f("screen", 1, 0, 1, (2.0, 0.1, 1.5), "wall"),
    ),
    "classroom": (
        _f("student desk", 4, 1 / 3, 30, (0.7, 0.5, 0.75), "open"),
        _f("chair", 4, 1 / 3, 30, (0.45, 0.45, 0.85), "at student desk"),
        _f("teacher desk", 1, 0, 1, (1.4, 0.7, 0.75), "wall"),
        _f("whiteboard", 1, 0, 1, (3.0, 0.1, 1.2), "wall"),
        _f("projector", 1, 0, 1, (0.35, 0.3, 0.15), "on teacher desk"),
        _f("bookcase", 0, 1 / 40, 2, (0.9, 0.35, 1.9), "wall"),
    ),
    "lab": (
        _f("lab bench", 1, 1 / 12, 8, (2.0, 0.8, 0.9), "open"),
        _f("stool", 2, 1 / 6, 16, (0.4, 0.4, 0.7), "open"),
        _f("computer", 1, 1 / 15, 6, (0.5, 0.25, 0.45), "on lab bench"),
        _f("sink", 1, 0, 1, (0.6, 0.5, 0.9), "wall"),
        _f("cabinet", 1, 1 / 30, 4, (1.0, 0.5, 1.9), "wall"),
    ),
    "library": (
        _f("bookcase", 2, 1 / 6, 30, (0.9, 0.35, 2.0), "wall"),
        _f("table", 1, 1 / 20, 8, (1.6, 0.8, 0.75), "open"),
        _f("chair", 2, 1 / 8, 24, (0.5, 0.5, 0.9), "open"),
        _f("computer", 1, 1 / 40, 6, (0.5, 0.25, 0.45), "on table"),
    ),
    "kitchen": (
        _f("refrigerator", 1, 0, 1, (0.7, 0.7, 1.8), "wall"),
        _f("counter", 1, 0, 1, (1.8, 0.6, 0.9), "wall"),
        _f("microwave", 1, 0, 1, (0.5, 0.4, 0.3), "on counter"),
        _f("sink", 1, 0, 1, (0.8, 0.6, 0.9), "wall"),
        _f("coffee machine", 1, 0, 1, (0.3, 0.4, 0.4), "on counter"),
        _f("dining table", 0, 1 / 15, 2, (1.2, 0.8, 0.75), "open"),
        _f("chair", 0, 1 / 5, 8, (0.45, 0.45, 0.85), "open"),
        _f("trash can", 1, 0, 1, (0.35, 0.35, 0.6), "wall"),
    ),
    "dining room": (
        _f("dining table", 1, 1 / 12, 12, (1.6, 0.8, 0.75), "open"),
        _f("chair", 4, 1 / 3, 48, (0.45, 0.45, 0.85), "open"),
        _f("vending machine", 1, 0, 2, (0.9, 0.8, 1.8), "wall"),
        _f("trash can", 1, 1 / 60, 3, (0.35, 0.35, 0.6), "wall"),
    ),
    "bathroom": (
        _f("toilet", 1, 1 / 6, 6, (0.7, 0.4, 0.8), "wall"),
        _f("sink", 1, 1 / 8, 4, (0.6, 0.45, 0.85), "wall"),
        _f("hand dryer", 0, 1 / 10, 2, (0.3, 0.2, 0.3), "wall"),
        _f("trash can", 1, 0, 1, (0.3, 0.3, 0.5), "wall"),
    ),
    "corridor": (
        _f("fire extinguisher", 1, 1 / 60, 6, (0.2, 0.2, 0.6), "wall"),
        _f("trash can", 0, 1 / 80, 3, (0.35, 0.35, 0.6), "wall"),
        _f("bench", 0, 1 / 100, 3, (1.2, 0.4, 0.45), "wall"),
        _f("water fountain", 0, 1 / 150, 2, (0.4, 0.35, 1.0), "wall"),
    ),
    "lobby": (
        _f("sofa", 1, 1 / 40, 4, (1.9, 0.9, 0.8), "wall"),
        _f("armchair", 0, 1 / 30, 4, (0.8, 0.8, 0.9), "open"),
        _f("coffee table", 0, 1 / 60, 2, (1.0, 0.6, 0.45), "open"),
        _f("plant", 1, 1 / 50, 4, (0.5, 0.5, 1.4), "wall"),
        _f("reception desk", 0, 1 / 80, 1, (2.0, 0.8, 1.1), "open"),
    ),
    "storage": (
        _f("shelf", 1, 1 / 4, 8, (1.0, 0.45, 2.0), "wall"),
        _f("box", 0, 1 / 5, 6, (0.6, 0.4, 0.4), "open"),
    ),
    "utility room": (
        _f("shelf", 1, 1 / 8, 4, (1.0, 0.45, 2.0), "wall"),
        _f("cabinet", 0, 1 / 10, 3, (1.0, 0.5, 1.9), "wall"),
    ),
    "gym": (
        _f("bench", 2, 1 / 60, 8, (1.8, 0.4, 0.45), "wall"),
        _f("mat", 1, 1 / 40, 10, (2.0, 1.0, 0.05), "open"),
        _f("basketball hoop", 0, 1 / 150, 2, (1.8, 1.2, 3.0), "wall"),
    ),
    "shop": (
        _f("shelf", 2, 1 / 6, 12, (1.2, 0.5, 1.8), "wall"),
        _f("counter", 1, 0, 1, (1.8, 0.7, 1.0), "open"),
        _f("cash register", 1, 0, 1, (0.4, 0.4, 0.3), "on counter"),
        _f("refrigerator", 0, 1 / 20, 2, (0.8, 0.7, 1.9), "wall"),
    ),
    "bedroom": (
        _f("bed", 1, 0, 1, (2.0, 1.4, 0.5), "wall"),
        _f("wardrobe", 1, 0, 1, (1.2, 0.6, 2.0), "wall"),
        _f("nightstand", 1, 0, 2, (0.45, 0.4, 0.55), "wall"),
        _f("lamp", 1, 0, 1, (0.3, 0.3, 0.5), "on nightstand"),
    ),
    "living room": (
        _f("sofa", 1, 0, 1, (2.0, 0.9, 0.8), "wall"),
        _f("television", 1, 0, 1, (1.2, 0.3, 0.7), "wall"),
        _f("coffee table", 1, 0, 1, (1.0, 0.6, 0.45), "open"),
        _f("armchair", 0, 1 / 10, 2, (0.8, 0.8, 0.9), "open"),
    ),
    "balcony": (_f("plant", 1, 0, 2, (0.4, 0.4, 0.8), "wall"),),
}

#: Clearance in metres kept between the footprints of two placed objects.
GAP = 0.15


def object_labels() -> list[str]:
    """Every label the furnishing table can produce, sorted."""
    return sorted({f.label for items in FURNISHING.values() for f in items})


def categories_holding(label: str) -> list[str]:
    """Room categories whose furnishing includes ``label`` (the synthetic ground truth)."""
    return [cat for cat, items in FURNISHING.items() if any(f.label == label for f in items)]


def furnish(smap: SemanticMap, *, seed: int = 0) -> list[ObjectInstance]:
    """Synthetic objects for every room of ``smap``, from :data:`FURNISHING`.

    Objects stand on free cells of their room with their whole footprint (a disc of
    half their length) inside the room and clear of walls and of each other. Returns the
    objects; ids are ``<label with _>#<k>``, numbered per label in room order.
    """
    labels = smap.room_labels.astype(np.int32)
    boxes = ndimage.find_objects(labels)
    res = smap.grid.resolution
    counters: dict[str, int] = {}
    out: list[ObjectInstance] = []
    for rid, room in smap.rooms.items():
        items = FURNISHING.get(room.category, ())
        if not items or rid > len(boxes) or boxes[rid - 1] is None:
            continue
        sl = boxes[rid - 1]
        inside = (labels[sl] == rid) & (smap.grid.data[sl] == FREE)
        # distance (m) from each room cell to the nearest cell outside the room or wall
        clear = distance_to_zero(inside, border_is_zero=True) * res
        grad_r, grad_c = np.gradient(clear)
        rng = np.random.default_rng([seed, rid])
        taken: list[tuple[float, float, float]] = []  # (row, col, radius in cells)
        placed_by_label: dict[str, list[ObjectInstance]] = {}
        footprint: dict[str, int] = {}  # id of a placed floor object -> its entry in taken
        for item in items:
            n = min(item.max_count, item.fixed + math.floor(room.area * item.per_m2))
            mode, _, host = item.placement.partition(" ")
            poses: list[tuple[float, float, float]] = []
            if mode in ("on", "at"):
                for h in placed_by_label.get(host, [])[:n]:
                    if mode == "on":
                        poses.append((h.x, h.y, h.yaw))
                        continue
                    step = h.size[1] / 2.0 + item.size[1] / 2.0 + 0.1
                    x, y = h.x + step * math.cos(h.yaw), h.y + step * math.sin(h.yaw)
                    r, c = smap.grid.world_to_cell(x, y)
                    r, c = int(r) - sl[0].start, int(c) - sl[1].start
                    radius = max(item.size[0], item.size[1]) / 2.0
                    if not (0 <= r < clear.shape[0] and 0 <= c < clear.shape[1] and clear[r, c] >= radius):
                        continue
                    # clear of every floor object but its host, like any other floor object
                    rc, host_entry = radius / res, footprint.get(h.id, -1)
                    if any((r - tr) ** 2 + (c - tc) ** 2 < (rc + trad + GAP / res) ** 2
                           for k, (tr, tc, trad) in enumerate(taken) if k != host_entry):
                        continue
                    taken.append((float(r), float(c), rc))
                    poses.append((x, y, h.yaw + math.pi))
            else:
                spots = _free_spots(item, n, clear, grad_r, grad_c, taken, rng, res)
                for r, c, yaw in spots:
                    x, y = smap.grid.cell_to_world(r + sl[0].start, c + sl[1].start)
                    poses.append((float(x), float(y), yaw))
            first = len(taken) - len(poses)  # floor objects: pose k took entry first + k of taken
            for k, (x, y, yaw) in enumerate(poses):
                counters[item.label] = counters.get(item.label, 0) + 1
                yaw = math.atan2(math.sin(yaw), math.cos(yaw))
                obj = ObjectInstance(
                    id=f"{item.label.replace(' ', '_')}#{counters[item.label]}",
                    label=item.label, x=round(float(x), 3), y=round(float(y), 3),
                    yaw=round(yaw, 4), size=item.size, confidence=1.0, room=rid, source="synthetic",
                )
                placed_by_label.setdefault(item.label, []).append(obj)
                out.append(obj)
                if mode != "on":
                    footprint[obj.id] = first + k
    return out


def _free_spots(item: Furnishing, n: int, clear: np.ndarray, grad_r: np.ndarray, grad_c: np.ndarray,
                taken: list[tuple[float, float, float]], rng: np.random.Generator,
                res: float) -> list[tuple[int, int, float]]:
    """Up to ``n`` cells ``(row, col, yaw)`` of the room crop where ``item`` fits."""
    radius = max(item.size[0], item.size[1]) / 2.0
    ok = (clear >= radius) & (clear <= radius + 2.5 * res) if item.placement == "wall" else clear >= radius + 0.4
    cand = np.argwhere(ok)
    spots: list[tuple[int, int, float]] = []
    if len(cand) == 0 or n <= 0:
        return spots
    rc = radius / res
    for k in rng.permutation(len(cand))[: 200 * n]:  # bounded tries when a room is full
        r, c = (int(v) for v in cand[k])
        if any((r - tr) ** 2 + (c - tc) ** 2 < (rc + trad + GAP / res) ** 2 for tr, tc, trad in taken):
            continue
        taken.append((float(r), float(c), rc))
        if item.placement == "wall":  # face away from the wall, up the clearance gradient
            yaw = math.atan2(-grad_r[r, c], grad_c[r, c]) if (grad_r[r, c] or grad_c[r, c]) else 0.0
        else:
            yaw = float(rng.integers(4)) * math.pi / 2
        spots.append((r, c, yaw))
        if len(spots) >= n:
            break
    return spots
