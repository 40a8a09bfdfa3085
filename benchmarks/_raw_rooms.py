"""The raw SLAM map part of ``benchmarks/room_segmentation.py`` (issue 17).

* **Raw maps** (``../shared/data/room_segmentation_raw``, ROSE²'s data): the 8 full maps and the
  partial maps 3..16 of the Bremen exploration (map 17 is the full ``map17``): 22 maps. Each is
  read as ``intellimove segment map.png`` reads an image without flags (``read_image_map``: the
  greys found in the image; the table says which, and on how many maps that is the data README's
  reading: grey > 230 free, the background grey +-3 unknown, the rest obstacles), segmented with
  the default method, and scored as ROSE² scores it (Bormann's recall
  and precision, mean over rooms then maps, GT regions and segments of <= 200 px ignored).
  Resolution: the documented one (0.05 m, Freiburg 101 0.1 m; 0.05 m assumed for the two maps of
  unknown origin); the table also prints the estimate of ``intellimove.rooms.resolution`` and the
  scores at 0.8x and 1.2x the resolution.
  **Split:** the parameters were chosen on the Intel and Bremen maps (tuned); the Freiburg maps and
  the two maps of unknown origin were never looked at while choosing them (untuned).
* **ROSE²** figures on the same maps: ``prec micro`` / ``rec micro`` of ROSE² ("geometrical") in
  its repository's evaluation tables (goldleaf3i/declutter-reconstruct @ 599e1ed,
  ``RESULTS/FULL MAPS/average_evaluation.txt`` table ``tab:new_sample`` and
  ``RESULTS/INCREMENTAL PARTIAL MAPS/ubremen_cartesium/average_evaluation.txt`` table
  ``tab:ubremen-cartesium``, per-map rows "All results of run").
* **Room ids while exploring**: maps 3..17 segmented in order, each with the previous one's rooms
  given (``segment_rooms(previous=...)``); the fraction of ground-truth rooms present in two
  consecutive maps whose predicted id is the same in both (``evaluation.rooms.id_stability``),
  beside the same without ``previous``, and with each previous map given as labels alone (no grid,
  as ``segment --previous rooms.png`` gives it: aligned by ``rooms.stable.previous_offset``).
* **End to end**: the map ``intellimove slam`` builds from ``../shared/data/slam/intel.gfs.log``
  (cached in the temp folder), segmented, its labels laid onto ``room_segmentation/lab_intel.png``
  by the similarity transform that matches the two maps' free space
  (``evaluation.registration``), scored against ``lab_intel_gt_segmentation.png`` (parts of
  <= 100 px ignored, as in the clean benchmark) in two ways: *as warped* (the GT area the SLAM
  map never saw as free — under furniture, behind glass — counts as missed, the warped labels
  that land on the drawing's walls as wrong) and *laid onto the drawing's free space* (each free
  pixel of ``lab_intel.png`` takes the nearest warped room through free space, as the clean
  benchmark's prediction covers the drawing's free space). Each beside its ceiling: the GT itself
  pulled onto the SLAM map's free cells (grown over them) and pushed back by the same warps.
"""

from __future__ import annotations

import hashlib
import statistics
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from intellimove.core.grid import OccupancyGrid
from intellimove.evaluation.rooms import id_stability, rooms_from_colour_ground_truth, rooms_from_ground_truth, score
from intellimove.io.image_map import ImageLevels, load_image_map, read_grey_image, read_image_map
from intellimove.rooms import segment_rooms
from intellimove.rooms._common import grow
from intellimove.rooms.resolution import estimate_resolution

#: The reading the data README documents: grey > 230 free (the GT was thresholded there), the
#: background +- 3 unknown. The maps are read as ``segment`` reads an image without flags
#: (``read_image_map``); the table says on how many that is this reading.
FREE_ABOVE = 231
UNKNOWN_TOLERANCE = 3

#: name -> (folder, building, documented resolution or None, tuned?)
RAW_MAPS: dict[str, tuple[str, str, float | None, bool]] = {
    "map23": ("full", "Intel Research Lab", 0.05, True),
    "NOGT-intel_map": ("full", "Intel Research Lab", 0.05, True),
    "freiburg_building52": ("full", "Freiburg 52", 0.05, False),
    "freiburg_building101": ("full", "Freiburg 101", 0.1, False),
    "ubremen-cartesium-demo4": ("full", "Bremen Cartesium", 0.05, True),
    "map17": ("full", "Bremen Cartesium", 0.05, True),
    "map_with_clutter": ("full", "unknown", None, False),
    "photo_2020-01-08_09-53-31": ("full", "unknown", None, False),
    **{f"map{k}": ("incremental_bremen", "Bremen Cartesium (partial)", 0.05, True) for k in range(3, 17)},
}

#: ROSE² ("geometrical") (recall micro, precision micro) %, from its repository's tables (module docstring).
ROSE2: dict[str, tuple[float, float]] = {
    "map23": (97.720, 88.792), "NOGT-intel_map": (92.601, 86.611), "freiburg_building52": (96.740, 95.306),
    "freiburg_building101": (90.846, 99.071), "ubremen-cartesium-demo4": (89.594, 87.796),
    "map17": (91.271, 79.782), "map_with_clutter": (85.264, 67.871), "photo_2020-01-08_09-53-31": (98.274, 91.583),
    "map3": (94.549, 77.810), "map4": (94.942, 74.393), "map5": (93.976, 82.522), "map6": (97.160, 75.504),
    "map7": (97.991, 77.888), "map8": (97.099, 77.437), "map9": (94.704, 84.267), "map10": (94.262, 82.358),
    "map11": (90.489, 80.525), "map12": (93.281, 80.176), "map13": (89.278, 82.940), "map14": (95.450, 83.469),
    "map15": (95.290, 83.913), "map16": (94.863, 82.486),
}


def readme_levels(path: Path) -> ImageLevels:
    """How the data README reads raw map ``path``: grey > 230 free, the most common grey below
    that +- 3 unknown."""
    grey = read_grey_image(path)
    background = int(np.argmax(np.bincount(grey[grey < FREE_ABOVE], minlength=256)))
    return ImageLevels(FREE_ABOVE, background, UNKNOWN_TOLERANCE)


def raw_path(raw_dir: Path, name: str) -> Path:
    return raw_dir / (RAW_MAPS[name][0] if name in RAW_MAPS else "incremental_bremen") / f"{name}.png"


def read_raw(raw_dir: Path, name: str, resolution: float) -> tuple[OccupancyGrid, np.ndarray, ImageLevels]:
    """The grid (read as ``segment`` reads an image without flags), GT labels and the grey levels
    of one raw map (the map cropped to the GT where they differ by a pixel)."""
    from PIL import Image

    path = raw_path(raw_dir, name)
    with Image.open(path.with_name(f"{name}_gt.png")) as img:
        truth = rooms_from_colour_ground_truth(np.asarray(img.convert("RGB")))
    grid, levels = read_image_map(path, resolution)
    if grid.shape != truth.shape:
        h, w = min(grid.shape[0], truth.shape[0]), min(grid.shape[1], truth.shape[1])
        grid = OccupancyGrid(grid.data[:h, :w], grid.resolution)
        truth = truth[:h, :w]
    return grid, truth, levels


def _timed(grid: OccupancyGrid, repeat: int):
    runs, seg = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        seg = segment_rooms(grid)
        runs.append(time.perf_counter() - t0)
    return seg, statistics.median(runs)


def raw_table(raw_dir: Path, repeat: int = 1) -> list[dict]:
    """One row per raw map (module docstring); prints the table and the means."""
    rows = []
    as_documented = 0
    print("\nRaw SLAM maps (ROSE² data): recall / precision %, Bormann's averages, parts <= 200 px ignored; "
          "each map read as `segment` reads an image without flags (free from / unknown grey +- 3)")
    head = ("| map | building | split | read as | res. used (m) | res. estimated (m) | R / P % | time (s) "
            "| R / P at 0.8x res. | R / P at 1.2x res. | ROSE² R / P % |")
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for name, (_folder, building, documented, tuned) in RAW_MAPS.items():
        res = documented or 0.05
        grid, truth, levels = read_raw(raw_dir, name, res)
        as_documented += levels == readme_levels(raw_path(raw_dir, name))
        seg, dt = _timed(grid, repeat)
        s = score(seg.labels, truth, min_pixels=200)
        est, _n = estimate_resolution(grid)
        off = []
        for f in (0.8, 1.2):
            g2 = OccupancyGrid(grid.data, res * f, grid.origin)
            s2 = score(segment_rooms(g2).labels, truth, min_pixels=200)
            off.append((s2.recall, s2.precision))
        rr, rp = ROSE2[name]
        row = {"map": name, "tuned": tuned, "R": s.recall, "P": s.precision, "t": dt, "est": est,
               "R08": off[0][0], "P08": off[0][1], "R12": off[1][0], "P12": off[1][1], "roseR": rr, "roseP": rp}
        rows.append(row)
        used = f"{res:.2f}" if documented else f"{res:.2f} (assumed)"
        read = f"{levels.free_threshold} / {'-' if levels.unknown is None else levels.unknown}"
        print(f"| {name} | {building} | {'tuned' if tuned else 'untuned'} | {read} | {used} | {est:.3f} | "
              f"{100 * s.recall:.1f} / {100 * s.precision:.1f} | {dt:.2f} | "
              f"{100 * off[0][0]:.1f} / {100 * off[0][1]:.1f} | {100 * off[1][0]:.1f} / {100 * off[1][1]:.1f} "
              f"| {rr:.1f} / {rp:.1f} |", flush=True)
    for label, sel in (("tuned (Intel, Bremen)", [r for r in rows if r["tuned"]]),
                       ("untuned (Freiburg 52 and 101, 2 of unknown origin)", [r for r in rows if not r["tuned"]]),
                       ("all", rows)):
        def m(k: str, sel: list[dict] = sel) -> float:
            return 100 * float(np.mean([r[k] for r in sel]))

        times = [r["t"] for r in sel]
        print(f"| **mean, {label}: {len(sel)} maps** | | | | | | **{m('R'):.1f} / {m('P'):.1f}** | "
              f"median {statistics.median(times):.2f}, max {max(times):.2f} | {m('R08'):.1f} / {m('P08'):.1f} | "
              f"{m('R12'):.1f} / {m('P12'):.1f} | {m('roseR') / 100:.1f} / {m('roseP') / 100:.1f} |")
    print(f"read without flags as the data README documents (grey > 230 free, the background +- 3 unknown): "
          f"{as_documented} of {len(rows)} maps")
    return rows


def stability(raw_dir: Path) -> None:
    """Room ids kept across the Bremen exploration, maps 3..17 (module docstring). The partial
    maps are images of different sizes whose content shifts when they grow: each map's offset
    from the one before is found by FFT cross-correlation of the free masks
    (``rooms.stable.translation_offset``) and put into the grid's origin, so that ``previous``
    is aligned through the map frame. Then the same with each previous map given as the CLI's
    ``--previous rooms.png`` gives it: the labels alone, no grid, aligned by ``segment_rooms``
    itself (``rooms.stable.previous_offset``: the previous rooms laid onto the new free cells)."""
    from intellimove.rooms.stable import previous_offset, translation_offset

    truths, with_prev, without, offsets, as_png, png_offsets = [], [], [], [], [], []
    prev_seg = prev_grid = prev_png = None
    for k in range(3, 18):
        grid, truth = _read_incremental(raw_dir, k)
        if prev_grid is not None:
            r0, c0 = translation_offset(prev_grid.free, grid.free)
            offsets.append((r0, c0))
            x0 = prev_grid.origin[0] - c0 * grid.resolution
            y0 = prev_grid.origin[1] - (grid.height - r0 - prev_grid.height) * grid.resolution
            grid = OccupancyGrid(grid.data, grid.resolution, (x0, y0, 0.0))
        seg = segment_rooms(grid, previous=None if prev_seg is None else prev_seg.labels, previous_grid=prev_grid)
        if prev_png is not None:
            png_offsets.append(previous_offset(prev_png, grid.free))
        prev_png = segment_rooms(grid, previous=prev_png).labels
        as_png.append(prev_png)
        prev_seg, prev_grid = seg, grid
        truths.append(truth)
        with_prev.append(seg.labels)
        without.append(segment_rooms(grid).labels)
    kept, total = id_stability(truths, with_prev, offsets=offsets)
    kept0, total0 = id_stability(truths, without, offsets=offsets)
    kept_png, total_png = id_stability(truths, as_png, offsets=offsets)
    same = sum(a == b for a, b in zip(offsets, png_offsets, strict=True))
    sc = [score(p, t, min_pixels=200) for p, t in zip(with_prev, truths, strict=True)]
    sc0 = [score(p, t, min_pixels=200) for p, t in zip(without, truths, strict=True)]
    r1, p1 = 100 * np.mean([s.recall for s in sc]), 100 * np.mean([s.precision for s in sc])
    r0, p0 = 100 * np.mean([s.recall for s in sc0]), 100 * np.mean([s.precision for s in sc0])
    print(f"\nBremen 3..17 scores: with the previous map given R {r1:.1f} / P {p1:.1f} %; "
          f"afresh R {r0:.1f} / P {p0:.1f} %", end="")
    print(f"\nRoom ids kept between consecutive partial maps (Bremen 3..17, 14 steps): {kept} of {total} GT rooms "
          f"present in both ({100 * kept / max(total, 1):.1f} %) with the previous map given; "
          f"{kept0} of {total0} ({100 * kept0 / max(total0, 1):.1f} %) segmenting each map afresh; "
          f"{kept_png} of {total_png} ({100 * kept_png / max(total_png, 1):.1f} %) with the previous map given as a "
          f"room-id PNG (no grid: aligned by its rooms, the offset of the free masks' alignment found in {same} of "
          f"{len(offsets)} steps)")


def _read_incremental(raw_dir: Path, k: int) -> tuple[OccupancyGrid, np.ndarray]:
    from PIL import Image

    folder = raw_dir / "incremental_bremen"
    with Image.open(folder / f"map{k}_gt.png") as img:
        truth = rooms_from_colour_ground_truth(np.asarray(img.convert("RGB")))
    grid, _levels = read_image_map(folder / f"map{k}.png", 0.05)
    return grid, truth


def picture(grid: OccupancyGrid, labels: np.ndarray, exterior: np.ndarray | None, path: Path) -> None:
    """A small palette PNG of ``grid``'s rooms: one colour per room, the exterior red, obstacles
    black, unknown grey, with the room ids written at their anchors."""
    from PIL import Image

    rng = np.random.default_rng(7)
    top = int(labels.max(initial=0))
    colours = rng.integers(90, 230, (top + 1, 3)).astype(np.uint8)
    img = np.full(grid.shape + (3,), 150, np.uint8)
    img[grid.free] = 255
    img[labels > 0] = colours[labels[labels > 0]]
    img[grid.occupied] = 0
    if exterior is not None:
        img[exterior] = (220, 30, 30)
    ys, xs = np.nonzero(grid.data >= 0)
    img = img[max(0, ys.min() - 5): ys.max() + 6, max(0, xs.min() - 5): xs.max() + 6].copy()
    lab = labels[max(0, ys.min() - 5): ys.max() + 6, max(0, xs.min() - 5): xs.max() + 6]
    from intellimove.rooms import clearance

    for rid in range(1, top + 1):
        inside = lab == rid
        if inside.sum() < 400:
            continue
        d = clearance(inside)
        r, c = np.unravel_index(int(np.argmax(d)), d.shape)
        cv2.putText(img, str(rid), (int(c) - 8, int(r) + 6), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    Image.fromarray(img).quantize(colors=64, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)


def _lay_onto(warped: np.ndarray, free: np.ndarray) -> np.ndarray:
    """``warped`` labels (in the drawing's frame) kept on the drawing's ``free`` pixels and
    grown over the rest of them (a wavefront through free space: the nearest room), so that
    the score measures the rooms and not which parts of the drawing the SLAM map saw as free."""
    seeds = np.where(free, warped, 0).astype(np.int32)
    return np.where(free, grow(seeds, free), 0)


def end_to_end(data: Path, picture_path: Path | None = None) -> None:
    """The Intel lab from its log to rooms scored against the benchmark GT (module docstring)."""
    from intellimove.evaluation.registration import register_similarity
    from intellimove.io.mapserver import load_map, save_map
    from intellimove.pipeline import slam_recording

    log = data / "slam" / "intel.gfs.log"
    bench = data / "room_segmentation"
    if not log.is_file() or not (bench / "lab_intel.png").is_file():
        print("\nend to end: intel.gfs.log or lab_intel.png missing; skipped")
        return
    slam_code = sorted((Path(__file__).resolve().parents[1] / "src" / "intellimove" / "slam").glob("*.py"))
    code = hashlib.sha256(b"".join(f.read_bytes() for f in slam_code))  # the map of this code, not an older one
    cache = Path(tempfile.gettempdir()) / "intellimove-bench" / f"intel_slam-{code.hexdigest()[:12]}" / "map.yaml"
    t0 = time.perf_counter()
    if cache.is_file():
        grid = load_map(cache)
        how = f"cached {cache}"
    else:
        cache.parent.mkdir(parents=True, exist_ok=True)
        grid = slam_recording(log).grid
        save_map(grid, cache)
        how = f"built in {time.perf_counter() - t0:.0f} s, cached in {cache}"
    seg = segment_rooms(grid)
    fixed = load_image_map(bench / "lab_intel.png", 0.05)
    t1 = time.perf_counter()
    sim = register_similarity(grid.free, fixed.free)
    t_reg = time.perf_counter() - t1
    truth = rooms_from_ground_truth(read_grey_image(bench / "lab_intel_gt_segmentation.png"))
    warped = sim.warp(seg.labels.astype(np.int32), truth.shape)
    s = score(warped, truth)
    laid = _lay_onto(warped, fixed.free)
    s_laid = score(laid, truth)
    # the ceiling of both scores: the GT itself pulled onto the SLAM map's free cells and pushed back
    inv = cv2.invertAffineTransform(sim.matrix)
    pulled = cv2.warpAffine(truth.astype(np.float32), inv, (grid.width, grid.height), flags=cv2.INTER_NEAREST)
    oracle = np.where(grid.free, grow(np.where(grid.free, pulled.astype(np.int32), 0), grid.free), 0)
    o_warped = sim.warp(oracle.astype(np.int32), truth.shape)
    o_strict, o_laid = score(o_warped, truth), score(_lay_onto(o_warped, fixed.free), truth)
    print(f"\nEnd to end, Intel lab: intellimove slam intel.gfs.log ({how}): {grid.height} x {grid.width} cells at "
          f"{grid.resolution} m; {seg.n_rooms} rooms, {seg.exterior_area(grid.resolution):.1f} m^2 exterior, "
          f"{seg.seconds:.2f} s")
    print(f"  registered onto lab_intel.png: rotation {np.degrees(sim.angle):.1f} deg, scale {sim.scale:.3f}, "
          f"free-space match {sim.score:.3f} ({t_reg:.0f} s)")
    print(f"  vs lab_intel_gt_segmentation.png: recall {100 * s.recall:.1f} %, precision {100 * s.precision:.1f} % "
          f"({s.n_segments} segments / {s.n_rooms} rooms) as warped; the GT itself through the same two warps "
          f"(its ceiling) {100 * o_strict.recall:.1f} / {100 * o_strict.precision:.1f}")
    print(f"  laid onto lab_intel.png's free space (each free pixel of the drawing takes the nearest warped "
          f"room): recall {100 * s_laid.recall:.1f} %, precision {100 * s_laid.precision:.1f} %; "
          f"ceiling {100 * o_laid.recall:.1f} / {100 * o_laid.precision:.1f}")
    if picture_path is not None:
        picture(grid, seg.labels.astype(np.int32), seg.exterior, picture_path)
        print(f"  picture: {picture_path}")
