"""Import every shared office/school floor: portal connectivity and time per floor.

    python benchmarks/import_floorplans.py [--data ../shared/data] [--render OUT_DIR]

Prints one row per floor (rooms, doors, portals that connect their rooms in the grid, how
many doors a 0.2 m robot cannot pass, parse + rasterise time, graph time) and the totals.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from intellimove.graph import build_graph
from intellimove.importers.floorplan import rasterise_floorplan
from intellimove.io.floorplan_xml import read_floorplan_xml
from intellimove.objects.furnish import furnish


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1] / ".." / "shared" / "data")
    ap.add_argument("--render", type=Path, help="also draw every furnished floor into this folder")
    args = ap.parse_args()
    floors = sorted((args.data / "floorplans" / "offices").glob("*.xml"))
    if not floors:
        print(f"no floors under {args.data / 'floorplans' / 'offices'}", file=sys.stderr)
        return 1
    rows, t_import, t_graph = [], [], []
    total = connected = closed_total = 0
    print(f"{'floor':44s} {'rooms':>5s} {'doors':>5s} {'portals':>9s} {'closed':>6s} {'import s':>8s} {'graph s':>7s}")
    for path in floors:
        t0 = time.perf_counter()
        raster = rasterise_floorplan(read_floorplan_xml(path))
        t1 = time.perf_counter()
        smap = build_graph(raster.map.with_objects(furnish(raster.map)))
        t2 = time.perf_counter()
        n, ok = len(raster.report.portals), sum(p.connected for p in raster.report.portals)
        closed = sum("too narrow" in w for w in smap.warnings)
        total, connected, closed_total = total + n, connected + ok, closed_total + closed
        t_import.append(t1 - t0)
        t_graph.append(t2 - t1)
        rows.append((path.stem, raster))
        print(f"{path.stem[:44]:44s} {len(smap.rooms):5d} {len(smap.doors):5d} {ok:4d}/{n:<4d} {closed:6d} "
              f"{t1 - t0:8.2f} {t2 - t1:7.2f}")
        if args.render:
            from intellimove.exporters.render import render_map

            args.render.mkdir(parents=True, exist_ok=True)
            render_map(smap, args.render / f"{path.stem}.png", title=path.stem)
    print()
    print(f"floors: {len(floors)}; portals connecting their two rooms: {connected}/{total} "
          f"({100.0 * connected / total:.2f} %); doors too narrow for a 0.2 m robot: {closed_total}")
    print(f"parse + rasterise per floor: median {statistics.median(t_import):.2f} s, max {max(t_import):.2f} s; "
          f"furnish + graph: median {statistics.median(t_graph):.2f} s, max {max(t_graph):.2f} s")
    for name, raster in rows:
        for p in raster.report.portals:
            if not p.connected:
                print(f"not connected: {name} portal {p.portal_id} rooms {p.rooms} ({p.method})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
