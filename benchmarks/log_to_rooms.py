"""From a robot's own log to its rooms: simulated tours of the 48 floors, `intellimove build LOG`, scored.

    python benchmarks/log_to_rooms.py                      # every floor, plain and furnished, 3 noise levels
    python benchmarks/log_to_rooms.py --floors 6 --levels middle --per-floor   # a quick look
    python benchmarks/log_to_rooms.py --reuse /tmp/tours   # develop: SLAM trajectories cached (see below)

For each of the 48 shared office and school floors (``../shared/data/floorplans/offices``), plain
and furnished (the furnishing table, seed 0; furniture that would stand in a doorway left out),
and each odometry noise level, the simulator (``intellimove.evaluation.tours``) drives a robot
along the planner's paths through every room it can reach, logs a planar laser (360°, a beam per
degree, 30 m, 1 cm range noise, 1 % dropouts, no return written as the range limit; 30 % of the
outer walls' pieces are windows and 5 % of the inner walls' pieces glass, each returning a beam
with probability 0.3) and wheel odometry (``OdometryNoise.level``: low 1 %, 0.5°/m; middle 2 %,
1°/m; high 5 %, 3°/m), and writes a CARMEN log (``ROBOTLASER1``). A few floors (those whose hash
falls in ``--bags``) are logged instead as a ROS 2 bag with a 270° laser, a beam every 0.5°, which
turns on the spot at each room. Then it runs the user's command, ``python -m intellimove build LOG
-o B`` (a subprocess; wall-clock and CPU seconds are its own), and scores B:

* **rooms** against the importer's rooms (``evaluation.rooms.importer_truth``: spaces joined by
  an opening are one room, door cells left out, as the room benchmark scores its floors), on the
  floor's free cells the robot could see (furniture footprints left out) after laying B's frame
  onto the floor's by the simulated first pose; rooms the tour never entered (doors too narrow
  for the robot) are left out. *As warped*: B's room at each such cell, cells B has in no room
  count as missed; *laid*: B's rooms grown over the floor's free cells through free space (each
  takes the nearest room), as the room benchmark's prediction covers a plan. Recall / precision
  as ``evaluation.rooms.score`` defines them (parts of <= 100 px left out), mean over rooms, then
  over floors. These means do not see small rooms merged into one large room (each is wholly in
  it), so **matched** gives the share of ground-truth rooms that one room of B covers one to one
  (as warped, intersection over union above 0.5), over all rooms of the rows.
* **doors**: drawn doors (between two counted ground-truth rooms) with a door of B within 0.5 m
  (found); B's doors with no drawn door within 0.5 m (false), and of those the ones at least 1 m
  inside one ground-truth room (mid-room).

**Splits**, fixed by a hash before any result was looked at: a floor is in the *tuning* split
when sha256("log_to_rooms:" + file stem) is even (23 floors), else *untuned* (25). Parameters are
only ever chosen on the tuning split; the summary gives both.

``--reuse DIR`` (development only) runs the same pipeline functions the CLI calls in this
process instead of the CLI, and keeps each log's SLAM trajectory in DIR (keyed by the log and the
SLAM source), so that a change to the occupancy grid or the segmentation is re-measured in
seconds per floor. The tables in docs/rooms.md are from the CLI runs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = (REPO / ".." / "shared" / "data").resolve()
FLOORS = DATA / "floorplans" / "offices"
LEVELS = {"low": (0.01, 0.5), "middle": (0.02, 1.0), "high": (0.05, 3.0)}
VARIANTS = ("plain", "furnished")
SLAM_SOURCES = ("slam.py", "scan_matching.py", "loop_closure.py", "pose_graph.py")


def split_of(stem: str) -> str:
    """``"tune"`` or ``"untuned"``, fixed by a hash of the floor's file stem."""
    return "tune" if int(hashlib.sha256(f"log_to_rooms:{stem}".encode()).hexdigest(), 16) % 2 == 0 else "untuned"


def seed_of(*parts: str) -> int:
    return int(hashlib.sha256(":".join(parts).encode()).hexdigest()[:8], 16)


def is_bag_floor(stem: str, bags: int) -> bool:
    """The floors logged as ROS 2 bags: ``bags`` in 48 by a hash of the name."""
    return bags > 0 and seed_of("bag", stem) % 48 < bags


@dataclass
class Row:
    floor: str
    split: str
    variant: str
    level: str
    log: str
    scans: int
    metres: float
    rooms_truth: int
    rooms_found: int
    rooms_matched: int
    skipped: int
    warped_r: float
    warped_p: float
    laid_r: float
    laid_p: float
    coverage: float
    doors_drawn: int
    doors_found: int
    doors: int
    doors_false: int
    doors_mid: int
    wall_s: float
    cpu_s: float
    sim_s: float
    error: str = ""


def _slam_key(log: Path) -> str:
    h = hashlib.sha256()
    for part in sorted(p for p in log.rglob("*") if p.is_file()) if log.is_dir() else [log]:
        if log.is_dir():  # a bag folder: its files' names (the folder's own name aside) and contents
            h.update(str(part.relative_to(log)).replace(log.name, "").encode())
        h.update(part.read_bytes())
    for name in SLAM_SOURCES:
        h.update((REPO / "src" / "intellimove" / "slam" / name).read_bytes())
    return h.hexdigest()[:20]


def _build_in_process(log: Path, reuse: Path) -> tuple[object, float, float]:
    """The pipeline functions ``build LOG`` calls, with the SLAM trajectory cached in ``reuse``."""
    from intellimove.core.recording import Trajectory
    from intellimove.io.recording import read_recording
    from intellimove.pipeline import build_from_grid, map_recording, occupancy_grid
    from intellimove.slam.occupancy import OccupancyConfig
    from intellimove.slam.slam import SlamConfig

    t0, c0 = time.perf_counter(), time.process_time()
    rec = read_recording(log)
    config = SlamConfig()
    occ = OccupancyConfig(max_range=config.max_range)
    cache = reuse / f"{_slam_key(log)}.npz"
    if cache.is_file():
        z = np.load(cache)
        grid = occupancy_grid(rec, Trajectory(z["t"], z["poses"]), occ)
    else:
        result = map_recording(rec, config=config, occupancy=occ)
        np.savez(cache, t=result.trajectory.timestamps, poses=result.trajectory.poses)
        grid = result.grid
    smap = build_from_grid(grid, provenance={"source": str(log)})
    return smap, time.perf_counter() - t0, time.process_time() - c0


def _build_cli(log: Path, bundle: Path) -> tuple[object, float, float]:
    from intellimove.io.bundle import load_bundle

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "src"), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run([sys.executable, "-m", "intellimove", "build", str(log), "-o", str(bundle)],
                         capture_output=True, text=True, env=env, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if run.returncode != 0:
        raise RuntimeError(f"build failed ({run.returncode}): {run.stderr.strip()[-400:]}")
    return load_bundle(bundle), wall, cpu


def run_case(args: tuple[str, str, str, int, str | None, str]) -> Row:
    """One floor, variant and noise level: simulate, log, build, score."""
    from intellimove.evaluation.odometry import OdometryNoise
    from intellimove.evaluation.tours import LaserModel, clear_doorways, score_map, simulate_tour
    from intellimove.io.carmen import write_carmen
    from intellimove.io.rosbag import write_bag
    from intellimove.pipeline import import_floorplan

    path, variant, level, bags, reuse, work = args
    stem = Path(path).stem
    seed = seed_of(stem, variant, level)
    t0 = time.perf_counter()
    smap, _ = import_floorplan(path, furnished=variant == "furnished", seed=0)
    floor = smap.with_objects([])
    objects = clear_doorways(list(smap.objects.values()), floor)
    bag = is_bag_floor(stem, bags)
    laser = LaserModel(fov=math.radians(270.0), step=math.radians(0.5)) if bag else LaserModel(step=math.radians(1.0))
    tour = simulate_tour(floor, objects=objects, laser=laser, noise=OdometryNoise.level(*LEVELS[level]), seed=seed)
    folder = Path(tempfile.mkdtemp(prefix=f"{stem[:30]}-{variant}-{level}-", dir=work))
    try:
        log = folder / "run_bag" if bag else folder / "run.log"
        (write_bag if bag else write_carmen)(log, tour.recording)
        sim = time.perf_counter() - t0
        try:
            built, wall, cpu = (_build_in_process(log, Path(reuse)) if reuse else _build_cli(log, folder / "B"))
        except Exception as err:  # a failed build is a row, not the end of the benchmark
            return Row(stem, split_of(stem), variant, level, "bag" if bag else "carmen", len(tour.recording.scans),
                       tour.length, 0, 0, 0, len(tour.rooms_skipped), 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, sim, str(err))
        s = score_map(floor, built, tour.first_pose, objects=objects, rooms=tour.rooms_visited)  # type: ignore[arg-type]
        return Row(stem, split_of(stem), variant, level, "bag" if bag else "carmen", len(tour.recording.scans),
                   round(tour.length, 1), s.warped.n_rooms, len(built.rooms), s.warped.matched, len(tour.rooms_skipped),  # type: ignore[attr-defined]
                   s.warped.recall, s.warped.precision, s.laid.recall, s.laid.precision, s.coverage,
                   s.doors_drawn, s.doors_found, s.doors, s.doors_false, s.doors_mid_room, round(wall, 1),
                   round(cpu, 1), round(sim, 1))
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def summary(rows: list[Row]) -> None:
    ok = [r for r in rows if not r.error]
    print()
    print("| split | variant | noise | floors | rooms as warped R / P % | rooms laid R / P % | doors found % "
          "| false doors (mid-room) | rooms matched % (IoU > 0.5) | rooms built / true "
          "| build s: median (max), CPU median |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for split in ("tune", "untuned", "all"):
        for variant in (*VARIANTS, "both"):
            for level in LEVELS:
                sel = [r for r in ok if (split == "all" or r.split == split)
                       and (variant == "both" or r.variant == variant) and r.level == level]
                if not sel:
                    continue
                drawn = sum(r.doors_drawn for r in sel)
                wr, wp = (100 * np.mean([getattr(r, k) for r in sel]) for k in ("warped_r", "warped_p"))
                lr, lp = (100 * np.mean([getattr(r, k) for r in sel]) for k in ("laid_r", "laid_p"))
                print(f"| {split} | {variant} | {level} | {len(sel)} | {wr:.1f} / {wp:.1f} | {lr:.1f} / {lp:.1f} | "
                      f"{100 * sum(r.doors_found for r in sel) / max(drawn, 1):.1f} ({sum(r.doors_found for r in sel)}"
                      f" / {drawn}) | {sum(r.doors_false for r in sel)} ({sum(r.doors_mid for r in sel)}) | "
                      f"{100 * sum(r.rooms_matched for r in sel) / max(sum(r.rooms_truth for r in sel), 1):.1f} | "
                      f"{sum(r.rooms_found for r in sel)} / {sum(r.rooms_truth for r in sel)} | "
                      f"{statistics.median(r.wall_s for r in sel):.0f} ({max(r.wall_s for r in sel):.0f}), "
                      f"{statistics.median(r.cpu_s for r in sel):.0f} |")
    failed = [r for r in rows if r.error]
    scans = [r.scans for r in ok]
    if scans:
        print(f"\nlogs: {len(ok)} ({sum(r.log == 'bag' for r in ok)} ROS 2 bags), scans per log median "
              f"{statistics.median(scans):.0f} (max {max(scans)}), tour median "
              f"{statistics.median(r.metres for r in ok):.0f} m; "
              f"rooms the tours could not enter (left out): {sum(r.skipped for r in ok)}")
    for r in failed:
        print(f"FAILED {r.floor} {r.variant} {r.level}: {r.error}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--floors", type=int, default=None, help="only the first N floors (in file order)")
    ap.add_argument("--only", nargs="*", default=None, help="floor file stems (or parts of them) to run")
    ap.add_argument("--split", choices=["tune", "untuned", "all"], default="all")
    ap.add_argument("--levels", nargs="*", default=list(LEVELS), choices=list(LEVELS))
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--bags", type=int, default=4, help="floors (of 48, by hash) logged as ROS 2 bags")
    ap.add_argument("--jobs", type=int, default=1, help="cases run at once (each runs one build)")
    ap.add_argument("--per-floor", action="store_true", help="print one row per floor, variant and level")
    ap.add_argument("--json", type=Path, default=None, help="write every row as JSON here")
    ap.add_argument("--reuse", type=Path, default=None,
                    help="development: the pipeline in this process, SLAM trajectories cached in this folder")
    args = ap.parse_args(argv)
    if args.jobs < 1 or (args.floors is not None and args.floors < 1) or not 0 <= args.bags <= 48:
        print("--jobs and --floors must be >= 1, --bags in 0..48", file=sys.stderr)
        return 2
    if not FLOORS.is_dir():
        print(f"floors not found at {FLOORS}", file=sys.stderr)
        return 1
    paths = sorted(FLOORS.glob("*.xml"))[: args.floors]
    if args.only:
        paths = [p for p in paths if any(o in p.stem for o in args.only)]
    if args.split != "all":
        paths = [p for p in paths if split_of(p.stem) == args.split]
    if args.reuse:
        args.reuse.mkdir(parents=True, exist_ok=True)
    work = tempfile.mkdtemp(prefix="log_to_rooms-")
    cases = [(str(p), v, lv, args.bags, str(args.reuse) if args.reuse else None, work)
             for p in paths for v in args.variants for lv in args.levels]
    rows: list[Row] = []
    t0 = time.perf_counter()
    try:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            for row in pool.map(run_case, cases):
                rows.append(row)
                if args.per_floor:
                    if row.error:
                        print(f"{row.floor[:40]:40s} {row.variant:9s} {row.level:6s} FAILED {row.error}", flush=True)
                        continue
                    print(f"{row.floor[:40]:40s} {row.split:7s} {row.variant:9s} {row.level:6s} {row.log:6s} "
                          f"scans {row.scans:5d} warped {100 * row.warped_r:5.1f} / {100 * row.warped_p:5.1f} "
                          f"laid {100 * row.laid_r:5.1f} / {100 * row.laid_p:5.1f} matched {row.rooms_matched:3d} "
                          f"built {row.rooms_found:3d}/{row.rooms_truth:3d} doors {row.doors_found:3d}/"
                          f"{row.doors_drawn:3d} false "
                          f"{row.doors_false:3d} ({row.doors_mid:2d}) build {row.wall_s:5.0f} s cpu {row.cpu_s:5.0f} s",
                          flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    summary(rows)
    print(f"\n{len(cases)} cases in {time.perf_counter() - t0:.0f} s"
          + (" (development mode: --reuse, not the CLI)" if args.reuse else ""))
    if args.json:
        args.json.write_text(json.dumps([asdict(r) for r in rows], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
