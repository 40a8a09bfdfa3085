"""Nav2 route graphs (``export-route-graph``) against the planner, on every shared floor.

    python benchmarks/route_graph.py [--queries 50] [--seed 0] [--data ../shared/data]

For every shared office/school floor (``floorplans/offices/*.xml``, imported with the defaults:
0.05 m cells, robot radius 0.2 m) and every floor of the Open-RMF hotel
(``buildings/rmf/hotel``): export the route graph, check it with the rules of Nav2's GeoJSON
graph loader (``tests/interop/route_graph_rules.py``), then plan ``--queries`` random
room-to-room goals (ordered pairs of two rooms, fixed seed) with the planner and with a plain
Dijkstra on the exported graph. A goal agrees when both find no route, or both find one through
the same rooms with costs within 1 % (the planner's cost: what it minimised, its objective); it
is a tie when the graph's route names other rooms at the planner's cost (within 1 mm: along a
wide opening, whose crossing points lie on one line, the rooms named on a hop may differ).

Prints one row per floor (rooms, nodes, directed edges, problems the checker found, goals,
goals the planner reaches, goals that agree, ties, the largest relative cost difference, the export's
milliseconds) and a summary.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "interop"))
from route_graph_rules import agreement, check_route_graph, disagreements, room_pairs, ties  # noqa: E402

from intellimove.exporters.route_graph import route_graph  # noqa: E402
from intellimove.pipeline import import_building, import_floorplan  # noqa: E402
from intellimove.planning import SemanticPlanner  # noqa: E402


def row(name: str, smap, queries: int, seed: int, frame: str = "map") -> dict:
    planner = SemanticPlanner(smap)
    t0 = time.perf_counter()
    doc = route_graph(planner, name=name, frame=frame)
    ms = (time.perf_counter() - t0) * 1e3
    rows = agreement(planner, doc, room_pairs(doc, queries, seed))
    reach = [r for r in rows if math.isfinite(r["planner"])]
    err = max((abs(r["graph"] - r["planner"]) / r["planner"] for r in reach if r["planner"] > 0
               and math.isfinite(r["graph"])), default=0.0)
    points = sum(f["geometry"]["type"] == "Point" for f in doc["features"])
    return {"name": name, "rooms": len(smap.rooms), "nodes": points, "edges": len(doc["features"]) - points,
            "problems": len(check_route_graph(doc)), "goals": len(rows), "reached": len(reach),
            "ties": len(ties(rows)), "agree": len(rows) - len(disagreements(rows)) - len(ties(rows)), "err": err,
            "ms": ms}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--queries", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", type=Path, default=ROOT / ".." / "shared" / "data")
    args = ap.parse_args()
    out = []
    header = f"{'floor':<58} {'rooms':>5} {'nodes':>5} {'edges':>6} {'bad':>3} {'goals':>5} {'reach':>5} " \
             f"{'agree':>5} {'ties':>4} {'max err %':>9} {'export ms':>9}"
    print(header)
    sources = [(p.stem, lambda p=p: import_floorplan(p)[0])
               for p in sorted((args.data / "floorplans" / "offices").glob("*.xml"))]
    hotel = args.data / "buildings" / "rmf" / "hotel" / "hotel.building.yaml"
    if hotel.is_file():
        building = import_building(hotel)[0]
        sources += [(f"hotel {f.name}", lambda f=f: f.map) for f in building.floors]
    for name, load in sources:
        r = row(name, load(), args.queries, args.seed)
        out.append(r)
        print(f"{r['name'][:58]:<58} {r['rooms']:>5} {r['nodes']:>5} {r['edges']:>6} {r['problems']:>3} "
              f"{r['goals']:>5} {r['reached']:>5} {r['agree']:>5} {r['ties']:>4} {100 * r['err']:>9.5f} "
              f"{r['ms']:>9.1f}", flush=True)
    goals = sum(r["goals"] for r in out)
    print(f"\n{len(out)} floors, {goals} room-to-room goals ({sum(r['reached'] for r in out)} reachable): "
          f"{sum(r['agree'] for r in out)} agree (same rooms, cost within 1 %), {sum(r['ties'] for r in out)} ties "
          f"(other rooms at the same cost), {goals - sum(r['agree'] + r['ties'] for r in out)} disagree; "
          f"max cost difference {100 * max(r['err'] for r in out):.5f} %; "
          f"loader-rule problems {sum(r['problems'] for r in out)}; "
          f"export median {sorted(r['ms'] for r in out)[len(out) // 2]:.1f} ms")


if __name__ == "__main__":
    main()
