"""Scale benchmark: what a floor of 1 to 50 M cells, and a 10-floor building, cost to serve.

    python benchmarks/scale.py [--quick] [--queries 40] [--cases NAME ...] [--data ../shared/data]

Cases (each in its own process, so that its peak RSS is its own):

* ``magenta N M``: the shared floor ``office__magenta.xml`` (furnished, seed 0) imported at the
  resolution that gives about N M cells (0.046 m for 1 M ... 0.0103 m for 20 M; the floor-plan
  importer refuses more than 25 M cells, so 50 M are the synthetic floors only);
* ``wings N M``: shared floors at 0.05 m tiled along double-loaded corridors joined by a spine
  (``_synthetic.wings``: a hospital's or office park's wings);
* ``warehouse N M``: aisles 3 m wide between racks, cross aisles, pallets and shelves
  (``_synthetic.warehouse``, 0.05 m cells);
* ``stack 10 x N M``: ten copies of ``school__Valleceppi_P1_updated.xml`` 4 m apart with
  ``connectors: auto`` (its lift and stairways), imported at the resolution that gives N M cells
  per floor, planned across floors by a ``BuildingPlanner`` (floors built in parallel); with
  ``, X GB fields`` the floors' fields are kept within X GB together (``field_bytes``: a plan
  into a room whose fields went makes them again).

Columns: **import** (s: reading, rasterising, categorising, furnishing and the map's graph; for
the synthetic floors the tiling plus the graph), **build** (s: the planner's build from the
imported map; wall clock, and CPU seconds of the process and its workers per M cells), **first**
(ms: the first plan after the build, wall clock), **plan p50/p99** (ms: CPU time of the planning
thread, best of 3 rounds each as a first plan to its goal, as ``benchmarks/planning.py`` times;
random walkable starts and goals), **RSS** (MB: the process's peak), **B/cell** (the bytes the
planner holds per grid cell: ``NavGraph.memory()`` plus the map's layers, and in brackets the
peak RSS growth over the import per cell), **A\\*** (ms: the median of pyastar2d, an optimal C++
grid A*, on the same costmap between the same endpoints, 8-connected, walkable cells weighing 1
-- the planner's own problem -- and weighing 1 + their cost; ``x`` the ratio of its median to
the plan's). pyastar2d is the ``bench`` extra; without it the column says so.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import gc
import json
import math
import os
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

MAGENTA_CELLS_AT_005 = 635 * 1345  # cells of office__magenta.xml at 0.05 m
WING_TILES = ["office__magenta.xml", "school__Sicurezza_1_updated.xml", "school__southmountainschool_2_updated.xml",
              "school__RomainRoland2_updated.xml", "school__bluefieldschoolfirstfloor_updated.xml",
              "office__Off-2.xml", "office__130604_Floor_Plan_with_Furniture_small.xml",
              "school__VarzeaPaulistaFDE2_updated.xml"]
STACK_FLOOR = "school__Valleceppi_P1_updated.xml"
CASES = {
    "magenta 1 M": ("magenta", 1.0), "magenta 5 M": ("magenta", 5.0), "magenta 20 M": ("magenta", 20.0),
    "wings 20 M": ("wings", 20.0), "wings 50 M": ("wings", 50.0),
    "warehouse 20 M": ("warehouse", 20.0), "warehouse 50 M": ("warehouse", 50.0),
    "stack 10 x 5 M": ("stack", 5.0), "stack 10 x 5 M, 1.2 GB fields": ("stack", 5.0),
}
QUICK = ["magenta 1 M", "magenta 5 M", "warehouse 5 M", "stack 3 x 1 M"]


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def cpu() -> float:
    """CPU seconds of this process and its finished children (the build's workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def _floor(kind: str, mcells: float, data: Path):
    """The imported map of a floor case and the import's wall-clock seconds."""
    from intellimove.importers.floorplan import import_xml_file
    from intellimove.objects.furnish import furnish
    from intellimove.pipeline import _compose, import_floorplan

    offices = data / "floorplans" / "offices"
    t0 = time.perf_counter()
    if kind == "magenta":
        res = 0.05 * math.sqrt(MAGENTA_CELLS_AT_005 / (mcells * 1e6))
        smap, _ = import_floorplan(offices / "office__magenta.xml", furnished=True, seed=0, resolution=res)
        return smap, time.perf_counter() - t0
    from _synthetic import warehouse, wings, wings_cells

    if kind == "warehouse":
        side = math.sqrt(mcells * 1e6 * 0.05 ** 2 / 1.25)  # 5 : 4
        raw = warehouse(1.25 * side, side)
        return _compose(raw, categorize=False, robot_radius=0.2), time.perf_counter() - t0
    tiles: list = []
    per_wing = 6
    while not tiles or wings_cells(tiles, per_wing) < mcells * 1e6:
        t = import_xml_file(offices / WING_TILES[len(tiles) % len(WING_TILES)], resolution=0.05).map
        trial = [*tiles, t]
        if tiles and wings_cells(trial, per_wing) > 1.15 * mcells * 1e6:
            break  # one more floor would overshoot
        tiles.append(t.with_objects(furnish(t, seed=len(tiles))))
    raw = wings(tiles, per_wing)
    return _compose(raw, categorize=True, robot_radius=0.2), time.perf_counter() - t0


def _queries(planner, smap, n: int, seed: int) -> list:
    from planning import random_goal

    rng = random.Random(seed)
    nav = planner.navgraph
    free = np.argwhere(nav.costmap.traversable & (smap.room_labels > 0))

    def start():
        r, c = free[rng.randrange(len(free))]
        x, y = smap.grid.cell_to_world(r, c)
        return (float(x), float(y))

    return [(start(), random_goal(rng, smap)) for _ in range(n)]


def _time_plans(planner, queries: list, repeats: int = 3) -> list:
    from intellimove.core.errors import NoPathError

    best: list = [None] * len(queries)
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeats):
            for k, (s, g) in enumerate(queries):
                planner.forget_goals()
                try:
                    plan = planner.plan(s, g)
                except NoPathError:
                    continue
                if best[k] is None or plan.timing_ms["total_cpu"] < best[k].timing_ms["total_cpu"]:
                    best[k] = plan
    finally:
        gc.enable()
    return best


def _astar(planner, queries: list, plans: list, costs: bool = False) -> list[float] | None:
    """pyastar2d's CPU ms per query on the planner's costmap, 8-connected, from the start cell
    to the cell of the plan's last waypoint: walkable cells (cost < 253) weigh 1, or with
    ``costs`` 1 + their cost (the costmap as pyastar2d users feed it); others are impassable."""
    try:
        import pyastar2d
    except ImportError:
        return None
    cm = planner.navgraph.costmap
    walk = 1.0 + cm.data.astype(np.float32) if costs else np.float32(1.0)
    weights = np.where(cm.traversable, walk, np.float32(np.inf)).astype(np.float32)
    out = []
    for (s, _), plan in zip(queries, plans, strict=True):
        if plan is None:
            continue
        a = tuple(int(v) for v in cm.world_to_cell(*s))
        b = tuple(int(v) for v in cm.world_to_cell(*plan.waypoints[-1]))
        t0 = time.thread_time()
        pyastar2d.astar_path(weights, a, b, allow_diagonal=True)
        out.append((time.thread_time() - t0) * 1e3)
    return out


def _memory(planner, smap) -> int | None:
    memory = getattr(planner.navgraph, "memory", None)
    if memory is None:
        return None
    layers = smap.grid.data.nbytes + smap.room_labels.nbytes
    return int(sum(memory().values()) + layers)


def run_floor(name: str, kind: str, mcells: float, data: Path, queries: int) -> dict:
    from intellimove.planning import SemanticPlanner

    smap, import_s = _floor(kind, mcells, data)
    cells = smap.grid.data.size
    gc.collect()
    rss0 = rss_mb()
    c0, t0 = cpu(), time.perf_counter()
    planner = SemanticPlanner(dataclasses.replace(smap))  # a copy: nothing of the import's is reused
    build_s, build_cpu = time.perf_counter() - t0, cpu() - c0
    rss1 = rss_mb()
    qs = _queries(planner, planner.smap, queries, 0)
    t0 = time.perf_counter()
    with contextlib.suppress(Exception):  # an unreachable first goal still times the first plan
        planner.plan(*qs[0])
    first_ms = (time.perf_counter() - t0) * 1e3
    plans = _time_plans(planner, qs)
    full = [p.timing_ms["total_cpu"] for p in plans if p is not None]
    astar = _astar(planner, qs, plans)
    astar_cost = _astar(planner, qs, plans, costs=True)
    held = _memory(planner, planner.smap)
    return {"name": name, "cells": cells, "import_s": import_s, "build_s": build_s, "build_cpu": build_cpu,
            "first_ms": first_ms, "p50": statistics.median(full), "p99": pct(full, 99), "plans": len(full),
            "rss": rss_mb(), "rss_import": rss0, "grow_b_cell": (rss1 - rss0) * 2**20 / cells,
            "held_b_cell": None if held is None else held / cells,
            "astar_ms": None if astar is None else statistics.median(astar),
            "astar_cost_ms": None if astar_cost is None else statistics.median(astar_cost)}


def run_stack(name: str, floors: int, mcells: float, data: Path, queries: int,
              field_bytes: int | None = None) -> dict:
    from intellimove.core.errors import NoPathError
    from intellimove.importers.floorplan import import_xml_file
    from intellimove.pipeline import import_building
    from intellimove.planning.building import BuildingPlanner

    src = data / "floorplans" / "offices" / STACK_FLOOR
    base = import_xml_file(src, resolution=0.05).map.grid.data.size
    res = 0.05 * math.sqrt(base / (mcells * 1e6))
    with tempfile.TemporaryDirectory() as tmp:
        lines = [f"name: stack of {floors}", "floors:"]
        lines += [f'  - {{name: "{k + 1}", elevation: {4.0 * k}, source: "{src}"}}' for k in range(floors)]
        lines.append("connectors: auto")
        manifest = Path(tmp) / "stack.yaml"
        manifest.write_text("\n".join(lines) + "\n")
        t0 = time.perf_counter()
        building, _ = import_building(manifest, resolution=res)
        import_s = time.perf_counter() - t0
    cells = sum(f.map.grid.data.size for f in building.floors)
    building = dataclasses.replace(building, floors=[dataclasses.replace(f, map=dataclasses.replace(f.map))
                                                     for f in building.floors])
    gc.collect()
    rss0 = rss_mb()
    c0, t0 = cpu(), time.perf_counter()
    planner = BuildingPlanner(building, **({} if field_bytes is None else {"field_bytes": field_bytes}))
    build_s, build_cpu = time.perf_counter() - t0, cpu() - c0
    rss1 = rss_mb()
    rng = random.Random(0)
    names = [f.name for f in building.floors]
    qs = []
    for _ in range(queries):
        a, b = rng.sample(names, 2)
        fa, fb = building.floor(a).map, building.floor(b).map
        qs.append((a, rng.choice(list(fa.rooms.values())).anchor, f"room:{rng.choice(sorted(fb.rooms))} on {b}"))
    t0 = time.perf_counter()
    with contextlib.suppress(NoPathError):
        planner.plan(*qs[0])
    first_ms = (time.perf_counter() - t0) * 1e3
    best: list = [None] * len(qs)
    gc.collect()
    gc.disable()
    try:
        for _ in range(3):
            for k, (f, s, g) in enumerate(qs):
                planner.forget_goals()
                try:
                    plan = planner.plan(f, s, g)
                except NoPathError:
                    continue
                if best[k] is None or plan.timing_ms["total_cpu"] < best[k]:
                    best[k] = plan.timing_ms["total_cpu"]
    finally:
        gc.enable()
    full = [v for v in best if v is not None]
    held = [_memory(p, p.smap) for p in planner.planners.values()]
    return {"name": name, "cells": cells, "import_s": import_s, "build_s": build_s, "build_cpu": build_cpu,
            "first_ms": first_ms, "p50": statistics.median(full), "p99": pct(full, 99), "plans": len(full),
            "rss": rss_mb(), "rss_import": rss0, "grow_b_cell": (rss1 - rss0) * 2**20 / cells,
            "held_b_cell": None if None in held else sum(held) / cells, "astar_ms": None}


def run_case(name: str, data: Path, queries: int) -> dict:
    kind, size = name.split(" ", 1)
    if kind == "stack":
        size, _, budget = size.partition(", ")
        floors, _, mcells, _ = size.split(" ")
        field_bytes = int(float(budget.split(" ")[0]) * 2**30) if budget else None
        return run_stack(name, int(floors), float(mcells), data, queries, field_bytes)
    return run_floor(name, kind, float(size.split(" ")[0]), data, queries)


def row(r: dict) -> str:
    mc = r["cells"] / 1e6
    held = f"{r['held_b_cell']:5.0f}" if r["held_b_cell"] is not None else "    -"
    if r["astar_ms"] is None:
        astar = f"{'(stack: n/a)' if r['name'].startswith('stack') else '(no pyastar2d)':>16s}"
    else:
        astar = (f"{r['astar_ms']:6.1f} {r['astar_ms'] / r['p50']:4.0f}x, {r['astar_cost_ms']:6.1f} "
                 f"{r['astar_cost_ms'] / r['p50']:4.0f}x")
    return (f"| {r['name']:29s} | {mc:6.2f} | {r['import_s']:6.1f} | {r['build_s']:6.1f} | "
            f"{r['build_cpu'] / mc:5.2f} | {r['first_ms']:6.1f} | {r['p50']:5.2f} / {r['p99']:5.2f} | "
            f"{r['rss']:6.0f} | {held} ({r['grow_b_cell']:4.0f}) | {astar} |")


HEAD = ("| case                          | M cells | import s | build s | CPU s/M | first ms | plan p50 / p99 ms "
        "| peak RSS MB | B/cell (RSS) | A* ms, ratio: unit / cost+1 weights |\n"
        "|---|---|---|---|---|---|---|---|---|---|")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=HERE.parents[0] / ".." / "shared" / "data")
    ap.add_argument("--queries", type=int, default=40)
    ap.add_argument("--quick", action="store_true", help="small cases only, 15 queries")
    ap.add_argument("--cases", nargs="*", help=f"case names (default: all of {', '.join(CASES)})")
    ap.add_argument("--json", type=Path, help="also write the rows to this JSON file")
    ap.add_argument("--plot", type=Path, help="also draw build seconds against M cells to this PNG")
    ap.add_argument("--case", help=argparse.SUPPRESS)  # run one case in this process, print JSON
    args = ap.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case, args.data, args.queries)))
        return 0
    names = args.cases or (QUICK if args.quick else list(CASES))
    queries = 15 if args.quick else args.queries
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores", flush=True)
    print(HEAD, flush=True)
    rows = []
    for name in names:
        proc = subprocess.run([sys.executable, __file__, "--case", name, "--queries", str(queries),
                               "--data", str(args.data)], capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            print(f"| {name:29s} | failed: {proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else '?'} |",
                  flush=True)
            continue
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
        print(row(rows[-1]), flush=True)
    print(f"load average {os.getloadavg()[0]:.1f}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")
    if args.plot:
        plot(rows, args.plot)
    return 0


def plot(rows: list[dict], path: Path) -> None:
    """Build seconds (wall clock, and CPU of the process and its workers) against M cells."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for kind, marker in (("magenta", "o"), ("wings", "s"), ("warehouse", "^"), ("stack", "D")):
        sel = sorted((r for r in rows if r["name"].startswith(kind)), key=lambda r: r["cells"])
        if sel:
            mc = [r["cells"] / 1e6 for r in sel]
            ax.plot(mc, [r["build_cpu"] for r in sel], marker=marker, label=f"{kind}: CPU s")
            ax.plot(mc, [r["build_s"] for r in sel], marker=marker, linestyle=":", label=f"{kind}: wall s")
    top = max(r["cells"] for r in rows) / 1e6
    ax.plot([0, top], [0, top], color="grey", linewidth=0.8, label="1 s per M cells")
    ax.set_xlabel("M cells")
    ax.set_ylabel("planner build (s)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
