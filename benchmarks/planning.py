"""Semantic planning benchmark: the reference system's protocol and more.

    python benchmarks/planning.py [--floors N] [--queries 50] [--repeats 3] [--seed 0] [--data ../shared/data]

On the bundled example office and every shared office/school floor (synthetic furniture,
seed 0, robot radius 0.2 m, 0.05 m cells), and on the shared Matterport3D house
(``scene_graphs/example_mp3d_scene.house``: real rooms and real annotated objects, no synthetic
furniture; skipped with a note when absent):

* ``--queries`` known-target queries: a random walkable start and a random goal, equally
  often an object label, an object instance, a room name, a room category and ``X in Y``.
  Success = a valid plan whenever the plain grid search can reach the goal (and a clean
  ``NoPathError`` when it cannot). Valid = starts at the start, ends within the goal's reach,
  never puts the robot's centre on an inscribed or lethal cell of the inflated costmap (cost
  >= 253: closer to an obstacle than the robot radius; checked every centimetre).
* ``--queries`` discovery queries: all instances of a random label are removed from the map
  before planning; success = the top-ranked room held one of them. The furniture is synthetic,
  placed by the furnishing table: with the furnishing-table ranker this only checks the
  plumbing; with the default priors ranker (real object-room statistics) it measures how well
  real-world priors agree with that table.
* In the same run, the plain optimal grid search (``_baseline.GridBaseline``: one Dijkstra
  over every walkable cell, same move model) for every known-target query: its time, and the
  ratio of our plan's cost to its optimum (same 8-connected metric). All plans of a map run
  first (after one untimed warm-up plan), then all grid searches, so neither evicts the other's
  data from the CPU caches.

Prints one row per map and a summary. Plan and grid-search times are CPU milliseconds of the
planning thread (``time.thread_time``); the summary also gives wall-clock times. ``semantic``
is goal resolution plus the choice of target and doors, ``plan`` adds the metric path. Plans are
timed with Python's garbage collector paused, and each query is planned ``--repeats`` times
(3), in rounds over all the map's queries (so a slow spell of the machine, which can last
seconds, hits only one of them), each time as a first plan to its goal
(``planner.forget_goals()``), keeping the fastest, as ``timeit`` advises: the slower runs
measure other work on a shared machine (in a virtual machine even the thread's CPU time
includes time the host gave to other guests).
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import math
import random
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _baseline import GridBaseline
from intellimove.core.errors import GoalNotFound, NoPathError
from intellimove.core.grid import COST_INSCRIBED
from intellimove.core.semantic_map import parse_node
from intellimove.evaluation.discovery import discovery_labels, hide_label
from intellimove.graph import object_reach
from intellimove.pipeline import example_office_path, import_floorplan
from intellimove.places.rankers import FurnishingRanker
from intellimove.planning import SemanticPlanner


def pct(values, q):
    return float(np.percentile(values, q)) if len(values) else math.nan


def valid(planner: SemanticPlanner, plan, start) -> bool:
    wp = plan.waypoints
    if not np.allclose(wp[0], start):
        return False
    cm = planner.navgraph.costmap
    seg = np.diff(wp, axis=0)
    pts = [wp[:1]]
    for a, s in zip(wp[:-1], seg, strict=True):
        n = int(np.hypot(*s) / 0.01) + 2
        pts.append(a + np.linspace(0.0, 1.0, n)[:, None] * s)
    pts = np.concatenate(pts)
    rows, cols = cm.world_to_cell(pts[:, 0], pts[:, 1])
    if (cm.data[rows, cols] >= COST_INSCRIBED).any():
        return False
    kind, key = parse_node(plan.target)
    end = wp[-1]
    if kind.value == "object":
        obj = planner.smap.objects[key]
        return math.dist(end, (obj.x, obj.y)) <= object_reach(obj.size) + 1e-6
    if kind.value == "room":
        return math.dist(end, planner.smap.rooms[int(key)].anchor) <= 1.5 + 1e-6
    return math.dist(end, planner.smap.doors[int(key)].center) <= 1e-6


def goal_cells(planner: SemanticPlanner, node: str):
    t = planner.navgraph.targets[node]
    rf = planner.navgraph.fields[t.room]
    cells = rf.space.graph.cells[t.seeds] + [rf.space.window[0].start, rf.space.window[1].start]
    return cells[:, 0], cells[:, 1], t.offsets


def random_goal(rng: random.Random, smap) -> str:
    objects = list(smap.objects.values())
    kind = rng.randrange(5)
    if kind == 0:
        return rng.choice(sorted({o.label for o in objects}))
    if kind == 1:
        return rng.choice(objects).id
    if kind == 2:
        return rng.choice(list(smap.rooms.values())).name
    if kind == 3:
        return rng.choice(sorted({r.category for r in smap.rooms.values()}))
    o = rng.choice([o for o in objects if o.room is not None])
    where = smap.rooms[o.room]
    return f"{o.label} in {where.name if rng.random() < 0.5 else 'a ' + where.category}"


def run_map(name: str, path: Path, queries: int, seed: int, furnished: bool = True, repeats: int = 3) -> dict:
    imported, _ = import_floorplan(path, furnished=furnished, seed=0)
    # a copy of the map object, so that the build is timed whole: the import's own navigation
    # graph (kept for the imported map) is not reused
    planner = SemanticPlanner(dataclasses.replace(imported))
    smap = planner.smap
    baseline = GridBaseline(planner.navgraph.costmap, smap.room_labels)
    rng = random.Random(seed)
    free = np.argwhere(planner.navgraph.costmap.traversable & (smap.room_labels > 0))

    def start_point():
        r, c = free[rng.randrange(len(free))]
        x, y = smap.grid.cell_to_world(r, c)
        return (float(x), float(y))

    queries_ = [(start_point(), random_goal(rng, smap)) for _ in range(queries)]
    # all plans first, then the grid searches: neither evicts the other's data from the caches
    planner.plan(*queries_[0])  # one untimed warm-up: Python's first-call costs are not a plan's
    plans: list = [None] * len(queries_)
    unreachable = set()
    gc.collect()
    gc.disable()  # as timeit does: the benchmark's own garbage is not the planner's time
    try:
        for _ in range(repeats):  # rounds over all queries: a slow spell of the machine hits one round
            for k, (start, goal) in enumerate(queries_):
                if k in unreachable:
                    continue
                planner.forget_goals()  # each one a first plan to its goal: no cached resolution
                try:
                    plan = planner.plan(start, goal)
                except NoPathError:
                    unreachable.add(k)
                    continue
                if plans[k] is None or plan.timing_ms["total_cpu"] < plans[k].timing_ms["total_cpu"]:
                    plans[k] = plan
    finally:
        gc.enable()
    done = [p for p in plans if p is not None]
    sem = [p.timing_ms["semantic_cpu"] for p in done]
    full = [p.timing_ms["total_cpu"] for p in done]
    wall = [p.timing_ms["total"] for p in done]
    base_ms, ratios = [], []
    ok = reachable = invalid = wrong_unreachable = 0
    for (start, goal), plan in zip(queries_, plans, strict=True):
        nodes = [n for n in planner.resolve(goal).nodes if n in planner.navgraph.targets]
        cells = [goal_cells(planner, n) for n in nodes]
        t0 = time.thread_time()
        best, _ = baseline.solve(start, cells)
        base_ms.append((time.thread_time() - t0) * 1e3)
        if math.isfinite(best):
            reachable += 1
            if plan is not None and valid(planner, plan, start):
                ok += 1
                ratios.append(plan.objective["value"] / best if best > 0 else 1.0)
            elif plan is not None:
                invalid += 1
        elif plan is not None:
            wrong_unreachable += 1

    hits = {"priors": 0, "furnishing": 0}
    n_disc = 0
    disc_ms = []
    rankers = {"priors": planner.ranker, "furnishing": FurnishingRanker()}
    # labels the default ranker knows (all furnishing labels; most of a real house's annotations)
    labels = discovery_labels(planner)
    for _ in range(queries):
        label = rng.choice(labels)
        hidden = hide_label(planner, label)  # every object the label names (then the compounds it names)
        start = start_point()
        n_disc += 1
        for name, ranker in rankers.items():
            planner.ranker = ranker
            try:
                plan = planner.plan(start, label)
            except (NoPathError, GoalNotFound):  # GoalNotFound: the table ranker does not know a real label
                continue
            hits[name] += int(int(parse_node(plan.target)[1]) in {o.room for o in hidden})
            if name == "priors":
                disc_ms.append(plan.timing_ms["total_cpu"])
        planner.ranker = rankers["priors"]
        for o in hidden:
            planner.add_object(o)

    return {
        "name": name, "rooms": len(smap.rooms), "portals": len(planner.navgraph.portals),
        "build_s": planner.build_seconds, "reachable": reachable, "ok": ok, "invalid": invalid,
        "wrong_unreachable": wrong_unreachable, "sem": sem, "full": full, "wall": wall, "base": base_ms,
        "ratios": ratios,
        "disc_hits": hits, "disc_n": n_disc, "disc_ms": disc_ms,
        "closed": len(planner.closed_by_radius),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1] / ".." / "shared" / "data")
    ap.add_argument("--floors", type=int, default=None, help="only the first N shared floors")
    ap.add_argument("--queries", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per plan query; the fastest counts")
    args = ap.parse_args()
    maps = [("example office", example_office_path(), True)]
    floors = sorted((args.data / "floorplans" / "offices").glob("*.xml"))
    if not floors:
        print(f"note: no shared floors under {args.data}; example office only", file=sys.stderr)
    maps += [(p.stem, p, True) for p in floors[: args.floors]]
    house = args.data / "scene_graphs" / "example_mp3d_scene.house"
    if house.is_file():
        maps.append(("mp3d house (real objects)", house, False))
    else:
        print(f"note: no Matterport3D house at {house}; skipped", file=sys.stderr)
    head = (f"{'map':34s} {'rooms':>5s} {'build s':>7s} {'known ok':>9s} {'sem ms med/p99':>15s} "
            f"{'plan ms med/p99/max':>20s} {'grid ms med':>11s} {'x faster':>8s} {'len ratio med/p99':>17s} "
            f"{'disc top1 priors / table':>24s}")
    print(head)
    rows = []
    for name, path, furnished in maps:
        r = run_map(name, path, args.queries, args.seed, furnished, args.repeats)
        r["name"], r["real"] = name, not furnished
        rows.append(r)
        speed = statistics.median(r["base"]) / statistics.median(r["full"]) if r["full"] else math.nan
        print(f"{name[:34]:34s} {r['rooms']:5d} {r['build_s']:7.2f} {r['ok']:4d}/{r['reachable']:<4d} "
              f"{statistics.median(r['sem']):6.3f}/{pct(r['sem'], 99):6.3f}  "
              f"{statistics.median(r['full']):6.3f}/{pct(r['full'], 99):6.3f}/{max(r['full']):6.3f} "
              f"{statistics.median(r['base']):11.1f} {speed:8.0f} "
              f"{statistics.median(r['ratios']):8.4f}/{pct(r['ratios'], 99):7.4f} "
              f"{r['disc_hits']['priors']:4d}/{r['disc_n']:<4d} {r['disc_hits']['furnishing']:4d}/{r['disc_n']:<4d}",
              flush=True)
    allf = [v for r in rows for v in r["full"]]
    alls = [v for r in rows for v in r["sem"]]
    allb = [v for r in rows for v in r["base"]]
    allr = [v for r in rows for v in r["ratios"]]
    ok = sum(r["ok"] for r in rows)
    reach = sum(r["reachable"] for r in rows)
    print()
    print(f"maps: {len(rows)}; known targets: {ok}/{reach} reachable goals planned with a valid path "
          f"({100.0 * ok / max(reach, 1):.1f} %), invalid paths: {sum(r['invalid'] for r in rows)}, "
          f"plans to goals the grid search cannot reach: {sum(r['wrong_unreachable'] for r in rows)}")
    print(f"semantic search (CPU): median {statistics.median(alls):.3f} ms, p99 {pct(alls, 99):.3f} ms, "
          f"max {max(alls):.3f} ms")
    p99 = {r["name"]: pct(r["full"], 99) for r in rows}
    over = [(n, v) for n, v in p99.items() if v > 1.0]
    print(f"full plan with metric path (CPU): median {statistics.median(allf):.3f} ms, p99 {pct(allf, 99):.3f} ms, "
          f"max {max(allf):.3f} ms; worst per-map p99 {max(p99.values()):.3f} ms; "
          f"p99 <= 1 ms on {len(rows) - len(over)} of {len(rows)} maps"
          + (" (over: " + ", ".join(f"{n} {v:.3f}" for n, v in over) + ")" if over else ""))
    allw = [v for r in rows for v in r["wall"]]
    print(f"full plan with metric path (wall clock): median {statistics.median(allw):.3f} ms, "
          f"p99 {pct(allw, 99):.3f} ms, max {max(allw):.3f} ms")
    speed = statistics.median(allb) / statistics.median(allf)
    ratios = [(statistics.median(r["base"]) / statistics.median(r["full"]), r["real"]) for r in rows]
    print(f"plain grid search (CPU): median {statistics.median(allb):.1f} ms -> {speed:.0f}x "
          f"slower than a full plan at the median; min per-map ratio of medians "
          f"{min(x for x, _ in ratios):.0f}x, on the office/school floors and the example office "
          f"{min(x for x, real in ratios if not real):.0f}x")
    print(f"plan cost / grid optimum: median {statistics.median(allr):.4f}, p99 {pct(allr, 99):.4f}, "
          f"max {max(allr):.4f}")
    builds = [r["build_s"] for r in rows]
    print(f"build: median {statistics.median(builds):.2f} s, max {max(builds):.2f} s")
    dn = sum(r["disc_n"] for r in rows)
    dm = [v for r in rows for v in r["disc_ms"]]
    for name, what in (("priors", "the default priors ranker (real object-room data)"),
                       ("furnishing", "the furnishing-table ranker (plumbing check)")):
        dh = sum(r["disc_hits"][name] for r in rows)
        print(f"discovery with {what}: top-ranked room held the hidden object in {dh}/{dn} "
              f"({100.0 * dh / max(dn, 1):.1f} %)")
    print(f"discovery plan (CPU, priors): median {statistics.median(dm):.3f} ms, p99 {pct(dm, 99):.3f} ms")
    for r in (r for r in rows if r["real"]):
        print(f"{r['name']}: known targets {r['ok']}/{r['reachable']} valid, invalid {r['invalid']}; discovery "
              f"top-ranked room held the hidden object: priors {r['disc_hits']['priors']}/{r['disc_n']}, "
              f"furnishing table {r['disc_hits']['furnishing']}/{r['disc_n']} (real objects, not placed by "
              f"the table)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
