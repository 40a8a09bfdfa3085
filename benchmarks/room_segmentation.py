"""Room segmentation on the shared benchmark maps and on our importer's floors: one table.

    python benchmarks/room_segmentation.py            # every method, every map (a few minutes)
    python benchmarks/room_segmentation.py --methods constriction --no-floors
    python benchmarks/room_segmentation.py --no-clean        # only the raw SLAM maps (issue 17)
    python benchmarks/room_segmentation.py --methods constriction --no-raw --no-e2e --no-floors --image-levels auto

Benchmark maps (``../shared/data/room_segmentation``, Bormann et al. 2016): each map and its
``_furnitures`` variant is read with the benchmark's convention (grey >= 250 free, 0.05 m),
segmented, and scored against ``<map>_gt_segmentation.png`` exactly as the data README says
(recall / precision per room / segment, parts of <= 100 px dropped, mean over rooms then over
maps); with ``--image-levels auto`` each image is read instead as ``intellimove segment map.png``
reads it without flags (the greys found in it: most of these drawings have a dominant grey
outside the building, which becomes unknown). Time is the segmentation alone (grid in memory ->
labels and doors), median of ``--repeat`` runs.

Importer floors (``../shared/data/floorplans/offices/*.xml``): each floor is rasterised by
``intellimove.importers.floorplan.rasterise_floorplan`` at 0.05 m; the occupancy grid is segmented and
scored against the importer's room labels, with two choices made for fairness: (1) the cells of
opened walls (door cells: free cells next to another room's cell) are left out of both the
ground truth and the prediction, because they belong to both rooms; (2) spaces the plan joins by
an *opening* (an implicit portal between corridor/lobby spaces, drawn with no wall at all) are one
ground-truth room, since nothing in the grid separates them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from intellimove.core.grid import OccupancyGrid
from intellimove.evaluation.rooms import importer_truth, rooms_from_ground_truth, score
from intellimove.importers.floorplan import rasterise_floorplan
from intellimove.io.floorplan_xml import read_floorplan_xml
from intellimove.io.image_map import load_image_map, read_grey_image, read_image_map
from intellimove.rooms import METHODS, segment_rooms

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _raw_rooms import end_to_end, raw_table, stability

REPO = Path(__file__).resolve().parents[1]
DATA = (REPO / ".." / "shared" / "data").resolve()
BENCH = DATA / "room_segmentation"
RAW = DATA / "room_segmentation_raw"
FLOORS = DATA / "floorplans" / "offices"
RESOLUTION = 0.05


def benchmark_maps() -> list[str]:
    return sorted(p.name[: -len("_gt_segmentation.png")] for p in BENCH.glob("*_gt_segmentation.png"))


def timed(grid: OccupancyGrid, method: str, repeat: int, params: dict[str, float]):
    runs, seg = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        seg = segment_rooms(grid, method, **params)
        runs.append(time.perf_counter() - t0)
    return seg, statistics.median(runs)


def floor_case(path: Path) -> tuple[OccupancyGrid, np.ndarray]:
    smap = rasterise_floorplan(read_floorplan_xml(path), resolution=RESOLUTION).map
    return smap.grid, importer_truth(smap)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", nargs="*", default=list(METHODS), choices=list(METHODS))
    ap.add_argument("--maps", nargs="*", default=None, help="benchmark map names (default: all)")
    ap.add_argument("--variants", nargs="*", default=["plain", "furnished"], choices=["plain", "furnished"])
    ap.add_argument("--no-floors", action="store_true", help="skip the importer floors")
    ap.add_argument("--floors", type=int, default=None, help="only the first N importer floors")
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs per benchmark map for its time (median; importer floors run once)")
    ap.add_argument("--per-map", action="store_true", help="print one row per map too")
    ap.add_argument("--image-levels", choices=["benchmark", "auto"], default="benchmark",
                    help="clean maps: the benchmark's reading (grey >= 250 free, the rest obstacles) or the greys "
                         "found in each image, as `segment map.png` reads it without flags")
    ap.add_argument("--no-clean", action="store_true", help="skip the clean benchmark maps and the floors")
    ap.add_argument("--no-raw", action="store_true", help="skip the raw SLAM maps and the id stability")
    ap.add_argument("--no-e2e", action="store_true", help="skip the Intel lab from its log")
    ap.add_argument("--picture", type=Path, default=None, help="write the Intel lab's rooms as a PNG here")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="a parameter for the (single) method given with --methods")
    args = ap.parse_args(argv)
    params = {k: float(v) for k, v in (p.split("=", 1) for p in args.param)}
    if params and len(args.methods) != 1:
        ap.error("--param needs exactly one method in --methods")
    if not args.no_raw:
        if RAW.is_dir():
            raw_table(RAW, args.repeat)
            stability(RAW)
        else:
            print(f"raw maps not found at {RAW}; skipped", file=sys.stderr)
    if not args.no_e2e:
        end_to_end(DATA, args.picture)
    if args.no_clean:
        return 0
    if not BENCH.is_dir():
        print(f"benchmark maps not found at {BENCH}; nothing to do", file=sys.stderr)
        return 1
    maps = args.maps or benchmark_maps()
    rows: list[tuple] = []  # (set, method, map, recall, precision, n_seg, n_rooms, seconds)
    for name in maps:
        truth = rooms_from_ground_truth(read_grey_image(BENCH / f"{name}_gt_segmentation.png"))
        for variant in args.variants:
            file = BENCH / (f"{name}.png" if variant == "plain" else f"{name}_furnitures.png")
            grid = (load_image_map(file, RESOLUTION) if args.image_levels == "benchmark"
                    else read_image_map(file, RESOLUTION)[0])
            for method in args.methods:
                seg, dt = timed(grid, method, args.repeat, params)
                s = score(seg.labels, truth)
                rows.append((variant, method, name, s.recall, s.precision, s.n_segments, s.n_rooms, dt))
                if args.per_map:
                    print(f"{variant:9s} {method:13s} {name:18s} R {100 * s.recall:5.1f} P {100 * s.precision:5.1f} "
                          f"seg {s.n_segments:3d}/{s.n_rooms:3d} {dt:6.2f} s", flush=True)
    floors = [] if args.no_floors or not FLOORS.is_dir() else sorted(FLOORS.glob("*.xml"))[: args.floors]
    for path in floors:
        grid, truth = floor_case(path)
        for method in args.methods:
            seg, dt = timed(grid, method, 1, params)
            pred = np.where(_door_cells(grid, truth), 0, seg.labels.astype(np.int32))
            s = score(pred, truth)
            rows.append(("floors", method, path.stem, s.recall, s.precision, s.n_segments, s.n_rooms, dt))
            if args.per_map:
                print(f"floors    {method:13s} {path.stem[:18]:18s} R {100 * s.recall:5.1f} P {100 * s.precision:5.1f} "
                      f"seg {s.n_segments:3d}/{s.n_rooms:3d} {dt:6.2f} s", flush=True)
    print_table(rows)
    return 0


def _door_cells(grid: OccupancyGrid, truth: np.ndarray) -> np.ndarray:
    """Free cells left out of the ground truth (opened walls): also left out of the prediction."""
    return grid.free & (truth == 0)


def print_table(rows: list[tuple]) -> None:
    sets = [s for s in ("plain", "furnished", "floors") if any(r[0] == s for r in rows)]
    methods = list(dict.fromkeys(r[1] for r in rows))
    head = ("| method | " + " | ".join(f"{s} R / P %" for s in sets) + " | segments / rooms ("
            + ", ".join(sets) + ") | s per benchmark map: median (max) |")
    if "floors" in sets:
        head += " s per floor: median (max) |"
    print()
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for m in methods:
        cells, counts = [], []
        for s in sets:
            sel = [r for r in rows if r[0] == s and r[1] == m]
            cells.append(f"{100 * np.mean([r[3] for r in sel]):.1f} / {100 * np.mean([r[4] for r in sel]):.1f}")
            counts.append(f"{sum(r[5] for r in sel)} / {sum(r[6] for r in sel)}")
        line = f"| {m} | " + " | ".join(cells) + " | " + ", ".join(counts) + " |"
        bench = [r[7] for r in rows if r[1] == m and r[0] != "floors"]
        line += f" {statistics.median(bench):.2f} ({max(bench):.2f}) |" if bench else " |"
        if "floors" in sets:
            fl = [r[7] for r in rows if r[1] == m and r[0] == "floors"]
            line += f" {statistics.median(fl):.2f} ({max(fl):.2f}) |"
        print(line)
    n = {s: len({r[2] for r in rows if r[0] == s}) for s in sets}
    print()
    print("maps: " + ", ".join(f"{s} {n[s]}" for s in sets) + "; R = recall, P = precision (benchmark definitions)")


if __name__ == "__main__":
    sys.exit(main())
