"""Discovery benchmark: rankings on objects no source holds, and closed-loop discovery.

    python benchmarks/discovery.py [--data ../shared/data] [--tune] [--skip-loop] [--floors 12] [--queries 10]

**Protocol (held out from every source at once).** The objects of the ProcTHOR and Housekeep
tables are split in two halves by a hash of their normal form (:func:`half`, the same name
on the same side in both tables): the *tuning* half, on which the priors ranker's weights were
chosen (``--tune`` reruns that search), and the *report* half, never used to choose anything.
An object is scored with tables from which it and its near-duplicates (:func:`near_duplicates`:
its synonyms, labels with the same first WordNet sense, the same letters without spaces, or a
string ratio >= 0.9) are removed from every source at once -- ProcTHOR, Housekeep, R2V and the
furnishing table -- and every table the ranker derives (its neighbour indexes) is rebuilt from
what is left. Report half: all of its objects are removed together (as for a user's new
objects); tuning half: five folds, each removed together along with the whole report half.

Figures: top-1 / top-2 on ProcTHOR's four room types (ties: any room with the largest weight;
objects whose weights are all 0 skipped), Housekeep plausibility of the top room (share of 10
annotators who called it a correct place, over one room of each covered category), how many
objects no source knows, LVIS coverage (every name and synonym answered; function words and
non-words refused), load and ranking time, and the Matterport house and closed-loop discovery
(``--skip-loop`` leaves those out; see :func:`closed_loop`).
"""

from __future__ import annotations

import argparse
import csv
import difflib
import hashlib
import itertools
import math
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from intellimove.core.semantic_map import Room
from intellimove.core.vocabulary import normal_form, synonym_table
from intellimove.places.build import HOUSEKEEP_ROOMS, PROCTHOR_ROOMS
from intellimove.places.priors import PriorTables, shipped_tables
from intellimove.places.rankers import DEFAULT_WEIGHTS, SOURCE_STRENGTH, PriorsRanker, combine
from intellimove.places.wordnet import shipped_wordnet

sys.path.insert(0, str(Path(__file__).resolve().parent))
from places import read_truth

ROOMS4 = list(PROCTHOR_ROOMS.values())
SALT = "intellimove-discovery-split-v1:"


def half(key: str) -> str:
    """``"tune"`` or ``"report"``: the first hex digit of sha256(salt + key), even or odd."""
    return "tune" if int(hashlib.sha256((SALT + key).encode()).hexdigest()[:8], 16) % 2 == 0 else "report"


def _rooms(categories):
    return [Room(i + 1, c, c, (0.0, 0.0), 10.0) for i, c in enumerate(categories)]


def near_duplicates(keys: Iterable[str], labels: Iterable[str]) -> set[str]:
    """``keys``, their synonyms and every table label that is a near-duplicate of one of them:
    the same normal form, the same letters without spaces, the same first WordNet sense, or a
    difflib ratio >= 0.9."""
    wn = shipped_wordnet()
    syn = synonym_table()
    labels = sorted(set(labels))
    out: set[str] = set()
    first = {lab: (wn.senses(lab)[:1] if wn else []) for lab in labels}
    for key in keys:
        k = normal_form(key)
        group = {key, k} | {s for s, c in syn.items() if c == k or normal_form(s) == k}
        if k in syn:
            group.add(syn[k])
        sense = wn.senses(k)[:1] if wn else []
        for lab in labels:
            if (lab.replace(" ", "") == k.replace(" ", "") or (sense and first[lab] == sense)
                    or difflib.SequenceMatcher(None, lab, k).ratio() >= 0.9):
                group.add(lab)
        out |= group
    return out


def score(rank_scores: Callable[[str], dict[str, float]], procthor: dict, housekeep: dict,
          objects: Iterable[str]) -> dict:
    """Top-1/top-2 on ProcTHOR and Housekeep plausibility for ``objects`` (the ones in each table)."""
    rooms4 = _rooms(ROOMS4)
    hk_cats = sorted(set(HOUSEKEEP_ROOMS.values()))
    t1 = t2 = n = unknown = 0
    plaus: list[float] = []
    wrong: list[str] = []
    for obj in objects:
        cs = rank_scores(obj)
        unknown += not cs
        if obj in procthor:
            w = procthor[obj]
            order = sorted(ROOMS4, key=lambda c: (-cs.get(c, 0.0), ROOMS4.index(c)))
            best = {c for c in ROOMS4 if w.get(c, 0) == max(w.values())}
            n += 1
            t1 += order[0] in best
            t2 += bool(best & set(order[:2]))
            if order[0] not in best:
                wrong.append(f"{obj} -> {order[0]}")
        if obj in housekeep:
            order = sorted(hk_cats, key=lambda c: (-cs.get(c, 0.0), hk_cats.index(c)))
            plaus.append(housekeep[obj].get(order[0], 0.0) / 10.0)
    del rooms4
    return {"n": n, "t1": t1, "t2": t2, "hk_n": len(plaus), "plaus": float(np.mean(plaus)) if plaus else 0.0,
            "half": float(np.mean([p >= 0.5 for p in plaus])) if plaus else 0.0, "unknown": unknown,
            "wrong": wrong}


def report_split(tables: PriorTables, procthor, housekeep, make: Callable[[PriorTables], PriorsRanker]) -> dict:
    """The report half, all held out at once (with near-duplicates) from every source."""
    objs = sorted(o for o in set(procthor) | set(housekeep) if half(o) == "report")
    drop = near_duplicates(objs, tables.labels())
    ranker = make(tables.without(drop))
    return score(ranker.category_scores, procthor, housekeep, objs)


def tune_folds(tables: PriorTables, procthor, housekeep, folds: int = 5) -> list[tuple[list[str], PriorTables]]:
    objs = sorted(o for o in set(procthor) | set(housekeep) if half(o) == "tune")
    rep = sorted(o for o in set(procthor) | set(housekeep) if half(o) == "report")
    rep_drop = near_duplicates(rep, tables.labels())
    out = []
    for f in range(folds):
        fold = [o for i, o in enumerate(objs) if i % folds == f]
        out.append((fold, tables.without(rep_drop | near_duplicates(fold, tables.labels()))))
    return out


def tune_split(folds, procthor, housekeep, make) -> dict:
    parts = [score(make(t).category_scores, procthor, housekeep, objs) for objs, t in folds]
    return _sum(parts)


def _sum(parts: list[dict]) -> dict:
    out = {k: sum(p[k] for p in parts) for k in ("n", "t1", "t2", "unknown")}
    hk = sum(p["hk_n"] for p in parts)
    out["hk_n"] = hk
    out["plaus"] = sum(p["plaus"] * p["hk_n"] for p in parts) / max(1, hk)
    out["half"] = sum(p["half"] * p["hk_n"] for p in parts) / max(1, hk)
    out["wrong"] = [w for p in parts for w in p["wrong"]]
    return out


def tune(folds, procthor, housekeep) -> None:
    """Grid search on the tuning half alone: neighbour parameters, then the pool's weights
    (sources are computed once per neighbour setting and pooled for every weight choice)."""
    results = []
    for sharpen, beta_ph, hk in itertools.product((1.0, 3.0, 6.0), (0.0, 0.02, 0.05), (0.3, 1.0)):
        strength = {**SOURCE_STRENGTH, "housekeep": hk, "furnishing": hk}
        per_fold = []
        for objs, t in folds:
            r = PriorsRanker(t, strength=strength, sharpen=sharpen, beta_ph=beta_ph,
                             weights={"lexical": 1.0, "wordnet": 1.0, "vectors": 1.0, "minilm": 1.0})
            per_fold.append((objs, {o: r.sources(o) for o in objs}, r.categories))
        for wl, ww, wv, wm in itertools.product((1.0, 2.0), (0.0, 0.5), (0.0, 0.5, 1.0), (0.0, 1.0, 2.0, 4.0)):
            weights = {"lexical": wl, "wordnet": ww, "vectors": wv, "minilm": wm}

            def pooled(src, cats, weights=weights):
                if list(src) == ["table"]:
                    return src["table"]
                if not ({"lexical", "wordnet", "minilm"} & set(src)):
                    return {}
                return combine([(weights.get(k, 3.0), v) for k, v in src.items()], cats)

            parts = [score(lambda o, s=s, c=c: pooled(s[o], c), procthor, housekeep, objs) for objs, s, c in per_fold]
            tot = _sum(parts)
            results.append((tot["t1"] / tot["n"] + tot["t2"] / tot["n"] / 2 + tot["plaus"] / 2,
                            tot, dict(sharpen=sharpen, beta_ph=beta_ph, housekeep=hk, **weights)))
    results.sort(key=lambda r: -r[0])
    for obj, tot, params in results[:10]:
        print(f"  {obj:.3f} top-1 {tot['t1']}/{tot['n']} top-2 {tot['t2']}/{tot['n']} HK {tot['plaus']:.2f} {params}")


def lvis_coverage(ranker: PriorsRanker, path: Path) -> tuple[int, int, list[str]]:
    names: list[str] = []
    with path.open(newline="", encoding="utf-8") as f:
        for row in csv.DictReader(f):
            names.extend(dict.fromkeys([row["name"], *row["synonyms"].split(";")]))
    names = [n for n in dict.fromkeys(n.strip() for n in names) if n]
    missed = [n for n in names if not ranker.knows(n)]
    return len(names) - len(missed), len(names), missed


NON_OBJECTS = ("in", "a", "the", "an", "of the", "find a", "xqzv", "qwrtp", "zzkx", "blorf", "asdfgh", "")


def loop_map(name: str, path: Path, queries: int, seed: int, furnished: bool, budget: int,
             held_out: bool = False) -> dict:
    """Closed-loop discovery queries on one map: a random label the ranker knows, all its
    instances hidden, a random walkable start; search with the whole visiting order, success =
    seen within ``budget`` rooms. ``held_out``: each query's label (with near-duplicates) is
    also removed from every table the ranker uses."""
    import random

    from intellimove.core.errors import GoalNotFound, NoPathError
    from intellimove.evaluation.discovery import discovery_labels, hide_label, search, shortest_to
    from intellimove.pipeline import import_floorplan
    from intellimove.planning import SemanticPlanner

    smap, _ = import_floorplan(path, furnished=furnished, seed=0)
    planner = SemanticPlanner(smap)
    smap = planner.smap
    rng = random.Random(seed)
    free = np.argwhere(planner.navgraph.costmap.traversable & (smap.room_labels > 0))
    default = planner.ranker
    labels = discovery_labels(planner)
    tables = shipped_tables()
    rows = []
    for _ in range(queries):
        label = rng.choice(labels)
        r, c = free[rng.randrange(len(free))]
        x, y = smap.grid.cell_to_world(r, c)
        start = (float(x), float(y))
        targets = [smap.objects[i] for i in sorted(smap.objects) if i in
                   {n.partition(":")[2] for n in planner.resolve(label).nodes}]
        shortest = shortest_to(planner, start, targets)
        hidden = hide_label(planner, label)
        if held_out:
            planner.ranker = PriorsRanker(tables.without(near_duplicates([label], tables.labels())))
        try:
            res = search(planner, start, label, hidden, budget=len(smap.rooms), shortest_m=shortest)
        except (NoPathError, GoalNotFound):
            res = None
        planner.ranker = default
        for o in hidden:
            planner.add_object(o)
        if res is None or not math.isfinite(shortest):
            continue
        holding = {o.room for o in hidden}
        ok = res.found and len(res.rooms) <= budget
        rows.append({"label": label, "ok": ok, "found": res.found, "rooms": len(res.rooms),
                     "top": res.first_room in holding, "path": res.path_m, "short": shortest,
                     "spl": res.spl if ok else 0.0})
    return {"name": name, "rows": rows, "n_rooms": len(smap.rooms)}


def _loop_line(name: str, rows: list[dict]) -> str:
    n = len(rows)
    if not n:
        return f"{name[:34]:34s} no queries"
    ok = sum(r["ok"] for r in rows)
    top = sum(r["top"] for r in rows)
    found = [r["rooms"] for r in rows if r["found"]]
    path = [r["path"] for r in rows if r["ok"]]
    return (f"{name[:34]:34s} {n:4d} {ok / n:8.1%} {np.mean([r['spl'] for r in rows]):6.3f} "
            f"{top / n:9.1%} {statistics.median(found) if found else math.nan:8.1f} "
            f"{statistics.median(path) if path else math.nan:9.1f} "
            f"{statistics.median(r['short'] for r in rows):9.1f}")


def run_loop(args) -> None:
    """Closed-loop discovery on the furnished shared floors and the Matterport house."""
    floors = sorted((args.data / "floorplans" / "offices").glob("*.xml"))
    if args.floors and args.floors < len(floors):  # evenly spread over the sorted list
        floors = [floors[round(i * len(floors) / args.floors)] for i in range(args.floors)]
    house = args.data / "scene_graphs" / "example_mp3d_scene.house"
    print(f"\n## Closed-loop discovery: visit rooms in the planned order, the simulated camera "
          f"(90 deg, 4 m, line of sight) looks, stop when seen; success = seen within {args.budget} rooms")
    head = (f"{'map':34s} {'n':>4s} {'success':>8s} {'SPL':>6s} {'top room':>9s} {'rooms med':>8s} "
            f"{'path m med':>9s} {'short m':>9s}")
    print(head)
    t0 = time.perf_counter()
    allrows: list[dict] = []
    for p in floors:
        r = loop_map(p.stem, p, args.queries, args.seed, True, args.budget)
        allrows += r["rows"]
    print(_loop_line(f"furnished floors ({len(floors)})", allrows) + f"   ({time.perf_counter() - t0:.0f} s)")
    if house.is_file():
        for held, what in ((False, "mp3d house (real objects)"), (True, "mp3d house, label held out")):
            r = loop_map(what, house, 50, args.seed, False, args.budget, held_out=held)
            print(_loop_line(what, r["rows"]))
            if not held:
                hrows = r["rows"]
        print(f"house: top-ranked room held the hidden object in {sum(x['top'] for x in hrows)}/{len(hrows)}; "
              f"rooms entered until seen (found runs): "
              f"mean {np.mean([x['rooms'] for x in hrows if x['found']]):.2f}; "
              f"found at all (any number of rooms): {sum(x['found'] for x in hrows)}/{len(hrows)}")
    else:
        print(f"note: no Matterport3D house at {house}; skipped")
    print("paper (discovery mode, real robot): 55 % success")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1] / ".." / "shared" / "data")
    ap.add_argument("--tune", action="store_true", help="rerun the grid search on the tuning half")
    ap.add_argument("--skip-loop", action="store_true", help="rankings only (no house, no closed loop)")
    ap.add_argument("--queries", type=int, default=10, help="closed-loop queries per furnished floor")
    ap.add_argument("--floors", type=int, default=12,
                    help="furnished floors, evenly spread over the 48 (0: all; ~20 s a floor, mostly the import)")
    ap.add_argument("--budget", type=int, default=3, help="rooms the search may enter")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    disc = args.data / "discovery"
    if not (disc / "procthor_object_room.csv").is_file():
        print(f"no discovery data under {disc}", file=sys.stderr)
        return 1
    procthor = read_truth(disc / "procthor_object_room.csv", PROCTHOR_ROOMS)
    housekeep = read_truth(disc / "housekeep_object_room.csv", HOUSEKEEP_ROOMS)
    tables = shipped_tables()
    halves = {h: sum(half(o) == h for o in procthor) for h in ("tune", "report")}
    print(f"## Discovery rankings, objects held out of every source (with near-duplicates): ProcTHOR "
          f"{len(procthor)} objects ({halves['tune']} tuning / {halves['report']} report), Housekeep "
          f"{len(housekeep)}")
    folds = tune_folds(tables, procthor, housekeep)
    if args.tune:
        tune(folds, procthor, housekeep)
    print(f"{'ranker':22s} {'split':7s} {'top-1':>12s} {'top-2':>12s} {'HK plaus@1':>11s} {'HK >=5/10':>10s} "
          f"{'unknown':>8s}")
    variants: list[tuple[str, Callable[[PriorTables], Any]]] = [
        ("priors (default)", lambda t: PriorsRanker(t)),
        ("  tables+lexical only", lambda t: PriorsRanker(t, wordnet=None, vectors=None, phrases=None)),
        ("  without MiniLM phrases", lambda t: PriorsRanker(t, phrases=None,
                                                            weights={**DEFAULT_WEIGHTS, "vectors": 1.0})),
        ("  without WordNet", lambda t: PriorsRanker(t, weights={**DEFAULT_WEIGHTS, "wordnet": 0.0})),
        ("  with static vectors", lambda t: PriorsRanker(t, weights={**DEFAULT_WEIGHTS, "vectors": 1.0})),
    ]
    try:
        from intellimove.places.minilm import load_encoder
        from intellimove.places.rankers import EmbeddingRanker

        load_encoder()
        variants.append(("embedding ([embed])", lambda t: EmbeddingRanker(t)))
    except Exception as err:  # the extra is not installed: say so and go on
        print(f"embedding backend skipped: {err}")
    wrong: list[str] = []
    for name, make in variants:
        for split, r in (("tune", tune_split(folds, procthor, housekeep, make)),
                         ("report", report_split(tables, procthor, housekeep, make))):
            print(f"{name:22s} {split:7s} {r['t1'] / r['n']:6.1%} {r['t1']:2d}/{r['n']:2d} "
                  f"{r['t2'] / r['n']:6.1%} {r['t2']:2d}/{r['n']:2d} {r['plaus']:11.2f} {r['half']:10.1%} "
                  f"{r['unknown']:8d}")
            if name.startswith("priors") and split == "report":
                wrong = r["wrong"]
    print(f"report half, wrong first rooms: {', '.join(wrong) or 'none'}")

    import subprocess

    code = ("import time; t0 = time.perf_counter(); from intellimove.places.rankers import PriorsRanker; "
            "t1 = time.perf_counter(); PriorsRanker().rank; print(t1 - t0, time.perf_counter() - t1)")
    imp, load = (float(v) for v in subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                                  check=True).stdout.split())
    ranker = PriorsRanker()
    lvis = disc / "lvis_v1_categories.csv"
    if lvis.is_file():
        ok, n, missed = lvis_coverage(ranker, lvis)
        print(f"LVIS names and synonyms answered: {ok}/{n} ({ok / n:.1%})"
              + (f"; not: {', '.join(missed[:10])}" if missed else ""))
    accepted = [p for p in NON_OBJECTS if ranker.knows(p)]
    print(f"non-objects accepted: {len(accepted)}/{len(NON_OBJECTS)} {accepted if accepted else ''}")
    # cold rankings of labels no table holds: the report half's ranker, caches cleared
    rep = sorted(o for o in set(procthor) | set(housekeep) if half(o) == "report")
    cold = PriorsRanker(tables.without(near_duplicates(rep, tables.labels())))
    rooms4 = _rooms(ROOMS4)
    times = []
    for obj in rep:
        cold._cache.pop(obj, None)
        if cold.vectors is not None:
            cold.vectors.forget(obj)
        t0 = time.perf_counter()
        cold.rank(obj, rooms4)
        times.append(time.perf_counter() - t0)
    print(f"load (fresh process): import {imp * 1000:.0f} ms, tables + WordNet + vectors + phrases + indexes "
          f"{load * 1000:.0f} ms; "
          f"cold rank of an unseen label: median {1000 * statistics.median(times):.2f} ms, "
          f"max {1000 * max(times):.2f} ms over {len(times)} labels")
    if not args.skip_loop:
        run_loop(args)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
