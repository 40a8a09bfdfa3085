"""Cross-floor planning benchmark: buildings with several floors, lifts and stairs.

    python benchmarks/buildings.py [--queries 40] [--repeats 3] [--seed 0] [--data ../shared/data]

Buildings: the Open-RMF hotel (3 levels, 2 lifts) and clinic (2 levels, 4 lifts) from
``buildings/rmf/``, the four two-floor schools of ``floorplans/offices/`` (manifests with
``connectors: auto``), and a synthetic 10-floor stack: ten copies of the shared floor
``school__Valleceppi_P1_updated.xml`` 4 m apart, connectors ``auto`` (its lift and both
stairways span all ten floors). Robot radius 0.2 m, 0.05 m cells, stairs allowed (the schools
have no lift between their floors), default connector costs (:class:`BuildingCosts`).

Per building, ``--queries`` known-target queries with a fixed seed: a start at a random room's
anchor on a random floor and, as goal, a random room of another floor (``room:N on FLOOR``;
every third query by its name, ``NAME on FLOOR``, when that name is unique on its floor).

* **valid**: every leg's polyline, sampled every 1 cm, keeps the robot's centre off the
  inscribed and lethal cells of that floor's inflated costmap (closer to an obstacle than
  the robot radius), each leg starts where the previous transition put the robot, and the
  last leg ends in the goal room.
* **optimal**: the plan's cost (metres of its legs' polylines plus its connectors' costs)
  over the brute-force optimum: every sequence of up to 3 connector rides (2 on the 10-floor
  stack) — a ride is one lift trip or one stairway walk between any two of its stops — each
  leg planned independently by the per-floor planner to measure its real polyline.
* **time**: the full plan (search and every leg's metric path), CPU milliseconds of the
  planning thread, garbage collector paused, best of ``--repeats`` rounds each as a first plan
  to its goal (``forget_goals``), as ``benchmarks/planning.py`` times; wall p99 beside it.
* **build**: import (rasterise, rooms, graph) and planner build, seconds per floor.

Targets: every plan valid and within 2 % of the optimum; p99 <= 2 ms on the hotel, the clinic
and the stack; build <= 10 s per floor. The hotel is the building the code was developed on;
the others were not tuned on (no parameter was fitted to any of them).
"""

from __future__ import annotations

import argparse
import gc
import itertools
import math
import random
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from intellimove.core.building import Building
from intellimove.core.errors import NoPathError
from intellimove.core.grid import COST_INSCRIBED
from intellimove.pipeline import import_building
from intellimove.planning.building import BuildingCosts, BuildingPlan, BuildingPlanner

SCHOOLS = [("Valleceppi", "school__Valleceppi_P0_updated.xml", "school__Valleceppi_P1_updated.xml"),
           ("Sabadell", "school__Sabadell1_updated.xml", "school__Sabadell2_updated.xml"),
           ("RomainRolland", "school__RomainRolland1_updated.xml", "school__RomainRoland2_updated.xml"),
           ("scuolasconosciuta", "school__scuolasconosciuta_updated.xml", "school__scuolasconosciuta2_updated.xml")]
STACK_FLOOR = "school__Valleceppi_P1_updated.xml"
DEVELOPED_ON = {"hotel"}


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else math.nan


def manifest(folder: Path, name: str, sources: list[Path]) -> Path:
    lines = [f"name: {name}", "floors:"]
    lines += [f'  - {{name: "{k + 1}", elevation: {4.0 * k}, source: "{s}"}}' for k, s in enumerate(sources)]
    lines.append("connectors: auto")
    path = folder / f"{name}.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path


def leg_valid(planner, waypoints: np.ndarray) -> bool:
    cm = planner.nav.costmap
    pts = [waypoints[0]]
    for a, b in itertools.pairwise(waypoints):
        n = max(1, int(math.ceil(float(np.hypot(*(b - a))) / 0.01)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        pts.extend(a + t * (b - a))
    p = np.asarray(pts)
    r, c = cm.world_to_cell(p[:, 0], p[:, 1])
    inside = cm.in_bounds(r, c)
    return bool(inside.all() and (cm.data[r, c] < COST_INSCRIBED).all())


def plan_valid(bp: BuildingPlanner, plan: BuildingPlan, start: tuple[float, float], goal_room: int) -> bool:
    here = np.asarray(start)
    for k, leg in enumerate(plan.legs):
        wp = np.asarray(leg.plan.waypoints)
        if np.hypot(*(wp[0] - here)) > 1e-6 or not leg_valid(bp.planners[leg.floor], wp):
            return False
        if k < len(plan.transitions):
            t = plan.transitions[k]
            stop = bp.building.connector(t.name).stop_on(t.to_floor)
            assert stop is not None
            end = bp.building.connector(t.name).stop_on(t.from_floor)
            assert end is not None
            if bp.building.floor(leg.floor).map.room_at(*wp[-1]) != end.room:
                return False
            here = np.asarray(stop.point)
    last = plan.legs[-1]
    return bp.building.floor(last.floor).map.room_at(*last.plan.waypoints[-1]) == goal_room


class BruteForce:
    """The optimum over every sequence of up to ``max_rides`` connector rides, legs planned
    independently (polyline metres) and cached."""

    def __init__(self, bp: BuildingPlanner, costs: BuildingCosts, max_rides: int) -> None:
        self.bp, self.costs, self.max_rides = bp, costs, max_rides
        b = bp.building
        order = b.floor_index
        self.rides = []  # (connector, from stop, to stop, cost)
        for c in b.connectors:
            if c.name.casefold() in costs.closed or (c.kind == "stairs" and not costs.stairs):
                continue
            for s in c.stops:
                for t in c.stops:
                    if s is not t:
                        n = abs(order[s.floor] - order[t.floor])
                        cost = (costs.lift_wait + costs.lift_per_floor * n) if c.kind == "lift" \
                            else costs.stairs_per_floor * n
                        self.rides.append((c, s, t, cost))
        self.legs: dict[tuple, float] = {}

    def leg(self, floor: str, a: tuple[float, float], goal: str) -> float:
        key = (floor, a, goal)
        if key not in self.legs:
            try:
                self.legs[key] = self.bp.planners[floor].plan(a, goal).cost
            except NoPathError:
                self.legs[key] = math.inf
        return self.legs[key]

    def optimum(self, sf: str, start: tuple[float, float], gf: str, goal: str) -> float:
        best = self.leg(sf, start, goal) if sf == gf else math.inf

        def extend(floor: str, here: tuple[float, float], acc: float, depth: int) -> None:
            nonlocal best
            if acc >= best:
                return
            if floor == gf and depth:
                best = min(best, acc + self.leg(floor, here, goal))
            if depth == self.max_rides:
                return
            for _c, s, t, cost in self.rides:
                if s.floor != floor:
                    continue
                walk = self.leg(floor, here, s.node)
                if math.isfinite(walk):
                    extend(t.floor, t.point, acc + walk + cost, depth + 1)

        extend(sf, start, 0.0, 0)
        return best


def run(name: str, building: Building, import_s: float, args, rng: random.Random) -> dict:
    costs = BuildingCosts(stairs=True)
    t0 = time.perf_counter()
    bp = BuildingPlanner(building, costs=costs)
    build_s = time.perf_counter() - t0
    brute = BruteForce(bp, costs, 2 if len(building.floors) > 3 else 3)
    queries = []
    floors = building.floors
    while len(queries) < args.queries and len(floors) > 1:
        sf, gf = rng.sample(floors, 2)
        sr = rng.choice(sorted(r for r in sf.map.rooms if f"room:{r}" in bp.planners[sf.name].nav.targets))
        gr = rng.choice(sorted(gf.map.rooms))
        name_g = gf.map.rooms[gr].name
        unique = sum(r.name == name_g for r in gf.map.rooms.values()) == 1
        text = f"{name_g} on {gf.name}" if unique and len(queries) % 3 == 0 else f"room:{gr} on {gf.name}"
        queries.append((sf.name, sf.map.rooms[sr].anchor, gf.name, gr, text))
    best_cpu: list[float] = [math.inf] * len(queries)
    walls: list[float] = []
    plans: list[BuildingPlan | None] = [None] * len(queries)
    gc.collect()
    gc.disable()
    try:
        for _ in range(args.repeats):
            for k, (sf, start, _gf, _gr, text) in enumerate(queries):
                bp.forget_goals()
                w0 = time.perf_counter()
                try:
                    plan = bp.plan(sf, start, text)
                except NoPathError:
                    continue
                walls.append((time.perf_counter() - w0) * 1e3)
                plans[k] = plan
                best_cpu[k] = min(best_cpu[k], plan.timing_ms["total_cpu"])
    finally:
        gc.enable()
    valid = ok = unreachable = agree = 0
    ratios = []
    for (sf, start, gf, gr, text), plan in zip(queries, plans, strict=True):
        goal = text.rsplit(" on ", 1)[0]
        opt = brute.optimum(sf, start, gf, goal)
        if plan is None:
            unreachable += 1
            agree += not math.isfinite(opt)
            continue
        ok += 1
        valid += plan_valid(bp, plan, start, gr)
        if math.isfinite(opt) and opt > 0:
            ratios.append(plan.cost / opt)
    cpu = [v for v in best_cpu if math.isfinite(v)]
    n = len(floors)
    return {"name": name, "floors": n, "connectors": len(building.connectors), "queries": len(queries), "ok": ok,
            "valid": valid, "unreachable": unreachable, "agree": agree, "ratios": ratios, "cpu": cpu, "wall": walls,
            "import_s": import_s / n, "build_s": build_s / n,
            "max_floor_s": import_s / n + max(bp.build_seconds.values())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--queries", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    args = ap.parse_args()
    rmf = args.data / "buildings" / "rmf"
    offices = args.data / "floorplans" / "offices"
    if not rmf.is_dir() and not offices.is_dir():
        print(f"no shared data at {args.data} (buildings/rmf, floorplans/offices): nothing to measure", file=sys.stderr)
        sys.exit(1)
    sources: list[tuple[str, Path]] = []
    tmp = Path(tempfile.mkdtemp(prefix="im-buildings-"))
    for b in ("hotel", "clinic"):
        p = rmf / b / f"{b}.building.yaml"
        if p.is_file():
            sources.append((b, p))
        else:
            print(f"note: {p} missing; skipped", file=sys.stderr)
    for name, a, b in SCHOOLS:
        if (offices / a).is_file() and (offices / b).is_file():
            sources.append((name, manifest(tmp, name, [(offices / a).resolve(), (offices / b).resolve()])))
    if (offices / STACK_FLOOR).is_file():
        sources.append(("stack x10", manifest(tmp, "stack10", [(offices / STACK_FLOOR).resolve()] * 10)))
    rows = []
    for k, (name, path) in enumerate(sources):
        t0 = time.perf_counter()
        building, _ = import_building(path)
        rows.append(run(name, building, time.perf_counter() - t0, args, random.Random(args.seed * 1000 + k)))
        r = rows[-1]
        print(f"  {name}: {r['ok']}/{r['queries']} planned", file=sys.stderr)
    head = (f"{'building':18s} {'floors':>6s} {'conn':>4s} {'plans':>7s} {'valid':>6s} {'cost/opt med/max':>17s} "
            f"{'<=2%':>5s} {'plan ms CPU med/p99':>20s} {'wall p99':>8s} {'build s/floor':>13s} {'max floor s':>11s}")
    print(head)
    print("-" * len(head))
    for r in rows:
        ratios = r["ratios"]
        within = sum(x <= 1.02 for x in ratios)
        mark = " (dev)" if r["name"] in DEVELOPED_ON else ""
        print(f"{(r['name'] + mark):18s} {r['floors']:6d} {r['connectors']:4d} {r['ok']:3d}/{r['queries']:<3d} "
              f"{r['valid']:6d} {statistics.median(ratios) if ratios else math.nan:8.4f}/"
              f"{max(ratios) if ratios else math.nan:<8.4f} {within:5d} "
              f"{statistics.median(r['cpu']) if r['cpu'] else math.nan:9.3f}/{pct(r['cpu'], 99):<9.3f} "
              f"{pct(r['wall'], 99):8.3f} {r['import_s'] + r['build_s']:13.2f} {r['max_floor_s']:11.2f}")
    allr = [x for r in rows for x in r["ratios"]]
    tested = [r for r in rows if r["name"] not in DEVELOPED_ON]
    for label, group in (("all", rows), ("not developed on", tested)):
        rr = [x for r in group for x in r["ratios"]]
        cpu = [x for r in group for x in r["cpu"]]
        nplans = sum(r["ok"] for r in group)
        print(f"{label}: {sum(r['valid'] for r in group)}/{nplans} plans valid; cost/optimum median "
              f"{statistics.median(rr) if rr else math.nan:.4f}, max {max(rr) if rr else math.nan:.4f}, "
              f"{sum(x <= 1.02 for x in rr)}/{len(rr)} within 2 %; plan CPU p99 {pct(cpu, 99):.3f} ms; "
              f"unreachable {sum(r['unreachable'] for r in group)} (brute force agrees on "
              f"{sum(r['agree'] for r in group)})")
    target = [r for r in rows if r["name"] in ("hotel", "clinic", "stack x10")]
    p99 = {r["name"]: pct(r["cpu"], 99) for r in target}
    print("p99 full plan (CPU) on hotel/clinic/stack: " + ", ".join(f"{k} {v:.3f} ms" for k, v in p99.items())
          + f"; target <= 2 ms: {'met' if all(v <= 2.0 for v in p99.values()) else 'NOT met'}")
    worst = max(r["max_floor_s"] for r in rows)
    print(f"build per floor (import + planner): worst {worst:.2f} s; target <= 10 s: "
          f"{'met' if worst <= 10.0 else 'NOT met'}")
    print(f"(all ratios: {len(allr)})")


if __name__ == "__main__":
    main()
