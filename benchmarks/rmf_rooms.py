"""How well the rooms of the Open-RMF import follow the drawing (walls, doors, named vertices).

    python benchmarks/rmf_rooms.py [--data ../shared/data]

For every level of the shared RMF buildings (hotel, clinic, office in ``buildings/rmf/``):

* **rooms / doors**: rooms and doors of the imported floor (lift cabins included);
* **names alone / shared**: named vertices that are no place (no charger, parking spot...:
  :func:`intellimove.importers.rmf.is_place`) standing
  in a room no other such name stands in, vs in a room shared with another name;
* **portals joined**: drawn ``doors`` whose two sides (0.5 m either side of the door's middle,
  across it) are two different rooms joined by a Door of the floor within 1 m of the drawn
  door's middle, out of the drawn doors with free space on both sides;
* **build**: seconds to read and rasterise the level.

Not tuned on: the figures are a count over whole files; the clinic and the office were never
looked at while writing the importer (the hotel was), so they are the untuned split.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from intellimove.importers.rmf import _Level, _pretty, _read_yaml, is_place, read_rmf_building  # noqa: E402

SIDE = 0.5  # m either side of a drawn door's middle
NEAR = 1.0  # m from the drawn door's middle to the Door


def level_figures(path: Path) -> list[dict]:
    t0 = time.perf_counter()
    rb = read_rmf_building(path)
    seconds = (time.perf_counter() - t0) / len(rb.levels)
    doc = _read_yaml(path)
    flip = -1.0 if doc.get("coordinate_system", "reference_image") == "reference_image" else 1.0
    out = []
    for lvl in rb.levels:
        lv = _Level(str(path), lvl.name, doc["levels"][lvl.name], flip)
        lv.scale = lvl.scale
        smap = lvl.map
        xy = lv.xy
        rooms_of: dict[int, int] = {}
        names = 0
        for i, raw, params in lv.names:
            if is_place(_pretty(lv.name, raw), params):
                continue
            rid = smap.room_at(float(xy[i, 0]), float(xy[i, 1]))
            names += 1
            if rid is not None:
                rooms_of[rid] = rooms_of.get(rid, 0) + 1
        alone = sum(1 for n in rooms_of.values() if n == 1)
        shared = sum(n for n in rooms_of.values() if n > 1)
        drawn = joined = 0
        for a, b, _ in lv.pairs("doors"):
            p, q = xy[a], xy[b]
            d = q - p
            n = float(np.hypot(*d))
            if n <= 0:
                continue
            mid, nrm = (p + q) / 2, np.array([-d[1], d[0]]) / n
            ra = smap.room_at(*(mid + SIDE * nrm))
            rb_ = smap.room_at(*(mid - SIDE * nrm))
            if ra is None or rb_ is None:
                continue
            drawn += 1
            pair = (min(ra, rb_), max(ra, rb_))
            if ra != rb_ and any(dd.rooms == pair and math.dist(dd.center, mid) <= NEAR for dd in smap.doors.values()):
                joined += 1
        out.append({"building": path.name.removesuffix(".building.yaml"), "level": lvl.name,
                    "rooms": len(smap.rooms), "doors": len(smap.doors), "names": names, "alone": alone,
                    "shared": shared, "unplaced": names - alone - shared, "drawn": drawn, "joined": joined,
                    "build_s": seconds})
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=ROOT / ".." / "shared" / "data")
    args = ap.parse_args(argv)
    rmf = args.data / "buildings" / "rmf"
    if not rmf.is_dir():
        print(f"no shared RMF buildings at {rmf}: nothing to measure", file=sys.stderr)
        return 0
    rows = []
    for b in ("hotel", "clinic", "office"):
        p = rmf / b / f"{b}.building.yaml"
        if p.is_file():
            rows += level_figures(p)
    print("| building | level | rooms | doors | names alone | names shared | names in no room "
          "| drawn doors joined | build s/level |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['building']} | {r['level']} | {r['rooms']} | {r['doors']} | {r['alone']}/{r['names']} "
              f"| {r['shared']}/{r['names']} | {r['unplaced']} | {r['joined']}/{r['drawn']} | {r['build_s']:.2f} |")
    for split, bs in (("tuned (hotel)", {"hotel"}), ("untuned (clinic, office)", {"clinic", "office"})):
        sel = [r for r in rows if r["building"] in bs]
        if sel:
            tot = {k: sum(r[k] for r in sel) for k in ("names", "alone", "shared", "drawn", "joined")}
            print(f"{split}: names alone {tot['alone']}/{tot['names']}, shared {tot['shared']}/{tot['names']}, "
                  f"drawn doors joined {tot['joined']}/{tot['drawn']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
