"""Place benchmark: discovery (leave-one-object-out) and room categorization.

    python benchmarks/places.py [--data ../shared/data] [--backends priors,embedding,llm] [--folds 5]

(a) Discovery. For every object of the ProcTHOR table (weights not all 0) the object is
first removed from *every* shipped table (so the figure is what happens for an object the
tables have never seen), then the backend ranks one room of each ProcTHOR type. Top-1 is
correct when the best room has the object's largest weight (ties: any room with it), top-2
when one of the two best does. On Housekeep, the same leave-one-out ranking over one room of
each category Housekeep covers; "plausible@1" is the share of annotators (of 10) who called
the chosen room a correct place, and "≥5/10" how often at least half did. Time = one rank()
call for an unseen label, three cold calls per object (no cached vector or answer; embedding:
the label is encoded afresh each time); median and 95th percentile over all calls.

(b) Categorization, k-fold cross-validated by plan (trained on the other folds): the R2V
rooms from fixtures + geometry + neighbours (vocabulary categories and the R2V labels), and
the office/school floors from geometry and topology alone and with synthetic furniture.

(c) Corridor or room from geometry alone (what a room without objects becomes, see
``intellimove.places.categorize.is_corridor``): the office/school floors split in two by a hash
of the file name; the rule's thresholds are the best grid point on the *tuned* half
(``--tune-corridor`` prints the grid) and are measured on both halves, the *held-out* half
never having been looked at for tuning.

The llm backend runs only when INTELLIMOVE_LLM_BASE_URL and INTELLIMOVE_LLM_MODEL are set.
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from intellimove.core.semantic_map import Room
from intellimove.core.vocabulary import normal_form
from intellimove.places.build import HOUSEKEEP_ROOMS, PROCTHOR_ROOMS, r2v_maps
from intellimove.places.categorize import (
    CORRIDOR_MIN_AREA,
    CORRIDOR_MIN_SLENDERNESS,
    is_corridor,
    labelled_rooms,
    labelled_rooms_r2v,
    office_maps,
    room_features,
    train_categorizer,
)
from intellimove.places.priors import shipped_tables
from intellimove.places.rankers import CATEGORY_PHRASE, EmbeddingRanker, PriorsRanker


def _rooms(categories):
    return [Room(i + 1, c, c, (0.0, 0.0), 10.0) for i, c in enumerate(categories)]


def read_truth(path: Path, room_map: dict[str, str]) -> dict[str, dict[str, float]]:
    votes: dict[str, dict[str, float]] = defaultdict(dict)
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            cat = room_map[row["room"]]
            key = normal_form(row["object"])
            votes[key][cat] = max(votes[key].get(cat, 0.0), float(row["count"]))
    return {o: v for o, v in votes.items() if max(v.values()) > 0}


def make(backend: str, tables):
    if backend == "priors":
        return PriorsRanker(tables)
    if backend == "embedding":
        return EmbeddingRanker(tables, cache_queries=False)
    from intellimove.places.llm import LLMRanker

    return LLMRanker(fallback=PriorsRanker(tables))


def discovery(backend: str, tables, procthor, housekeep) -> dict:
    rooms4 = _rooms(list(PROCTHOR_ROOMS.values()))
    t1 = t2 = 0
    times = []
    unknown = 0
    for obj, w in procthor.items():
        ranker = make(backend, tables.without([obj]))
        unknown += not ranker.knows(obj)
        for _ in range(3):  # three cold queries: no cached vector or answer for the label
            if getattr(ranker, "vectors", None) is not None:
                ranker.vectors.forget(obj)
            if hasattr(ranker, "_cache"):
                ranker._cache.pop(obj, None)
            t0 = time.perf_counter()
            ranked = ranker.rank(obj, rooms4)
            times.append(time.perf_counter() - t0)
        best = {r.id for r in rooms4 if w.get(r.category, 0) == max(w.values())}
        t1 += ranked[0][0] in best
        t2 += bool(best & {ranked[0][0], ranked[1][0]})
    cats = sorted(set(HOUSEKEEP_ROOMS.values()))
    rooms_h = _rooms(cats)
    plaus, half = [], 0
    for obj, v in housekeep.items():
        ranked = make(backend, tables.without([obj])).rank(obj, rooms_h)
        got = v.get(rooms_h[ranked[0][0] - 1].category, 0.0) / 10.0
        plaus.append(got)
        half += got >= 0.5
    n = len(procthor)
    return {"n": n, "top1": t1 / n, "top2": t2 / n, "unknown": unknown, "hk_n": len(housekeep),
            "plaus": float(np.mean(plaus)), "half": half / len(housekeep),
            "ms": 1000 * statistics.median(times), "p95": 1000 * float(np.percentile(times, 95))}


def name_similarity_baseline(procthor, phrase: str = "{}") -> tuple[float, float]:
    """Top-1/top-2 of plain MiniLM similarity of object name to ``phrase`` of the room name."""
    from intellimove.places.minilm import load_encoder

    enc = load_encoder()
    cats = list(PROCTHOR_ROOMS.values())
    rv = enc.encode([phrase.format(c) for c in cats])
    t1 = t2 = 0
    for obj, w in procthor.items():
        order = np.argsort(-(rv @ enc.encode([obj])[0]))
        best = {c for c in cats if w.get(c, 0) == max(w.values())}
        t1 += cats[order[0]] in best
        t2 += bool(best & {cats[order[0]], cats[order[1]]})
    return t1 / len(procthor), t2 / len(procthor)


# --- categorization ---------------------------------------------------------------------------

def cross_validate(maps, labels, folds: int, domain: str, fallback):
    """Predictions for every labelled room, each from a model trained on the other folds."""
    preds = []  # (map index, room id, truth, prediction, prediction without neighbours)
    times = []
    for f in range(folds):
        train = [(m, lab) for i, (m, lab) in enumerate(zip(maps, labels, strict=True)) if i % folds != f]
        model = train_categorizer(train, domain=domain, fallback=fallback)
        for i, (m, lab) in enumerate(zip(maps, labels, strict=True)):
            if i % folds != f:
                continue
            t0 = time.perf_counter()
            feats = room_features(m)
            p = model.predict_proba(feats, fallback)
            times.append(time.perf_counter() - t0)
            p1 = model.predict_proba(feats, fallback, neighbours=False)
            for r, c in lab.items():
                preds.append((i, r, c, model.classes[int(np.argmax(p[r]))], model.classes[int(np.argmax(p1[r]))]))
    return preds, times


def print_confusion(preds, classes, title):
    print(f"\n{title} (rows: truth, columns: prediction)")
    short = [c[:8] for c in classes]
    print(f"{'':14s}" + "".join(f"{s:>9s}" for s in short) + f"{'acc':>7s}")
    conf = Counter((t, p) for *_, t, p, _ in preds)
    for c in classes:
        n = sum(conf[(c, d)] for d in classes) + sum(v for (t, d), v in conf.items() if t == c and d not in classes)
        row = "".join(f"{conf[(c, d)]:9d}" for d in classes)
        print(f"{c[:14]:14s}{row}{(conf[(c, c)] / n if n else 0):7.1%}")


def per_category(preds, title):
    n, ok = Counter(), Counter()
    for *_, t, p, _ in preds:
        n[t] += 1
        ok[t] += t == p
    total = sum(ok.values()) / max(1, sum(n.values()))
    print(f"\n{title}: {total:.1%} of {sum(n.values())} rooms")
    print("  " + ", ".join(f"{c} {ok[c] / n[c]:.0%} ({n[c]})" for c, _ in n.most_common()))


def categorization(data: Path, folds: int) -> None:
    fallback = PriorsRanker().category_scores
    t0 = time.perf_counter()
    maps = r2v_maps(data / "floorplans" / "r2v")
    print(f"\n## Categorization, R2V: {len(maps)} plans, {folds}-fold cross-validation by plan "
          f"(loaded in {time.perf_counter() - t0:.1f} s)")
    prov = [m.provenance for m in maps]
    n_labels = sum(len(labelled_rooms_r2v(m)) for m in maps)
    print(f"import: {n_labels} labelled rooms + {sum(p['unlabelled_rooms'] for p in prov)} unlabelled regions, "
          f"{sum(p['labels_lost'] for p in prov)} labels lost; doors: "
          + ", ".join(f"{sum(p['doors'][k] for p in prov)} {k}" for k in ("interior", "openings",
                                                                         "exterior_closed", "unresolved"))
          + f"; scale median {statistics.median(p['pixels_per_metre'] for p in prov):.0f} px/m")
    top10 = [c for c, _ in Counter(r.label for m in maps for r in m.rooms.values() if r.label).most_common(10)]
    print(f"{'labels':12s} {'fixture rooms':>14s} {'no fixture':>11s} {'top-10 labels':>14s} "
          f"{'no neighbours':>14s} {'ms/plan':>8s}")
    results = {}
    for name, labeller in (("vocabulary", labelled_rooms_r2v),
                           ("R2V labels", lambda m: {r.id: r.label for r in m.rooms.values() if r.label})):
        labels = [labeller(m) for m in maps]
        preds, times = cross_validate(maps, labels, folds, "residential", fallback)
        keep = [p for p in preds if maps[p[0]].rooms[p[1]].label in top10]
        fix = [p for p in keep if maps[p[0]].objects_in(p[1])]
        nofix = [p for p in keep if not maps[p[0]].objects_in(p[1])]

        def acc(ps, k=3):
            return sum(p[2] == p[k] for p in ps) / max(1, len(ps))

        print(f"{name:12s} {acc(fix):8.1%} ({len(fix)}) {acc(nofix):6.1%} ({len(nofix)}) "
              f"{acc(keep):8.1%} ({len(keep)}) {acc(keep, 4):13.1%} {1000 * statistics.median(times):8.1f}")
        results[name] = keep
    print_confusion(results["R2V labels"], top10, "R2V labels, confusion over the ten most common labels")

    t0 = time.perf_counter()
    offices = office_maps(data)
    print(f"\n## Categorization, office/school floors: {len(offices)} floors, {folds}-fold cross-validation "
          f"by floor (loaded in {time.perf_counter() - t0:.1f} s)")
    labels = [labelled_rooms(m) for m in offices]
    preds, _ = cross_validate(offices, labels, folds, "office", fallback)
    per_category(preds, "geometry + topology alone")
    two = sum((t == "corridor") == (p == "corridor") for _, _, t, p, _ in preds) / len(preds)
    print(f"  corridor or not, from this model's category: {two:.1%} (the geometry rule: part (c))")
    print(f"  (without the neighbour pass: {sum(p[2] == p[4] for p in preds) / len(preds):.1%}; "
          f"majority class alone: {Counter(p[2] for p in preds).most_common(1)[0][1] / len(preds):.1%})")
    from intellimove.objects.furnish import furnish

    furnished = [m.with_objects(furnish(m, seed=0)) for m in offices]
    preds, _ = cross_validate(furnished, labels, folds, "office", fallback)
    per_category(preds, "with synthetic furniture (furnish seed 0; object counts learned on the training folds)")


def corridor_split(name: str) -> str:
    """``"tuned"`` or ``"held-out"`` for an office/school floor file name (a fixed hash split)."""
    import hashlib

    return "tuned" if int(hashlib.sha256(name.encode()).hexdigest(), 16) % 2 == 0 else "held-out"


def corridor_rule(data: Path, tune: bool) -> None:
    """Corridor vs everything else on the office/school floors, by the geometry rule."""
    import math

    names = sorted(p.name for p in (data / "floorplans" / "offices").glob("*.xml"))
    offices = office_maps(data)
    rows = []  # (split, geometry, is corridor)
    for name, m in zip(names, offices, strict=True):
        feats = room_features(m)
        for r, c in labelled_rooms(m).items():
            rows.append((corridor_split(name), feats[r].geometry, c == "corridor"))

    def score(rs, rule):
        tp = sum(y and rule(g) for _, g, y in rs)
        fp = sum(not y and rule(g) for _, g, y in rs)
        pos = sum(y for *_, y in rs)
        acc = sum(y == rule(g) for _, g, y in rs) / len(rs)
        return acc, tp / max(1, tp + fp), tp / max(1, pos)

    parts = {k: [r for r in rows if r[0] == k] for k in ("tuned", "held-out")}
    print(f"\n## Corridor or room from geometry alone, office/school floors: tuned on {len(parts['tuned'])} rooms "
          f"({sum(corridor_split(n) == 'tuned' for n in names)} floors), held out {len(parts['held-out'])} rooms "
          f"({sum(corridor_split(n) == 'held-out' for n in names)} floors)")
    if tune:
        grid = []
        for a in np.arange(1.5, 5.01, 0.25):
            for e in (0.0, 0.2, 0.3, 0.4, 0.5, 0.6):
                for amin in (0.0, 4.0, 8.0, 12.0):
                    def rule(g, a=a, e=e, amin=amin):
                        return (g["slenderness"] >= a and g["elongation"] >= e
                                and math.exp(g["log_area"]) >= amin)
                    grid.append((score(parts["tuned"], rule)[0], a, e, amin))
        grid.sort(key=lambda t: -t[0])
        print("best grid points on the tuned half (accuracy, slenderness >=, elongation >=, area >=):")
        for acc, a, e, amin in grid[:8]:
            print(f"  {acc:.1%}  {a:.2f}  {e:.1f}  {amin:.0f}")
    print(f"rule: slenderness >= {CORRIDOR_MIN_SLENDERNESS}, area >= {CORRIDOR_MIN_AREA} m^2 "
          "(slenderness = area / widest inscribed diameter^2, holes filled)")
    print(f"{'split':10s} {'rooms':>6s} {'corridors':>10s} {'accuracy':>9s} {'precision':>10s} {'recall':>7s} "
          f"{'majority':>9s}")
    for k, rs in parts.items():
        acc, prec, rec = score(rs, is_corridor)
        pos = sum(y for *_, y in rs)
        print(f"{k:10s} {len(rs):6d} {pos:10d} {acc:9.1%} {prec:10.1%} {rec:7.1%} {1 - pos / len(rs):9.1%}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1] / ".." / "shared" / "data")
    ap.add_argument("--backends", default="priors,embedding,llm")
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--skip-categorization", action="store_true")
    ap.add_argument("--only-corridors", action="store_true", help="Only part (c), the corridor rule.")
    ap.add_argument("--tune-corridor", action="store_true", help="Also print the grid the corridor rule was tuned on.")
    args = ap.parse_args()
    if args.only_corridors:
        if not (args.data / "floorplans" / "offices").is_dir():
            print(f"no office/school floors under {args.data / 'floorplans' / 'offices'}", file=sys.stderr)
            return 1
        corridor_rule(args.data, args.tune_corridor)
        return 0
    disc = args.data / "discovery"
    if not (disc / "procthor_object_room.csv").is_file():
        print(f"no discovery data under {disc}", file=sys.stderr)
        return 1
    procthor = read_truth(disc / "procthor_object_room.csv", PROCTHOR_ROOMS)
    housekeep = read_truth(disc / "housekeep_object_room.csv", HOUSEKEEP_ROOMS)
    tables = shipped_tables()
    print(f"## Discovery, leave-one-object-out: ProcTHOR {len(procthor)} objects x 4 rooms, "
          f"Housekeep {len(housekeep)} objects x {len(set(HOUSEKEEP_ROOMS.values()))} categories")
    print(f"{'backend':12s} {'top-1':>7s} {'top-2':>7s} {'unknown':>8s} {'HK plaus@1':>11s} {'HK >=5/10':>10s} "
          f"{'median ms':>9s} {'p95 ms':>7s}")
    for backend in args.backends.split(","):
        if backend == "llm" and not (os.environ.get("INTELLIMOVE_LLM_BASE_URL") and
                                     os.environ.get("INTELLIMOVE_LLM_MODEL")):
            print(f"{backend:12s} skipped: INTELLIMOVE_LLM_BASE_URL / INTELLIMOVE_LLM_MODEL not set")
            continue
        try:
            r = discovery(backend, tables, procthor, housekeep)
        except Exception as err:  # a missing extra: say so and go on
            print(f"{backend:12s} skipped: {err}")
            continue
        print(f"{backend:12s} {r['top1']:7.1%} {r['top2']:7.1%} {r['unknown']:8d} {r['plaus']:11.2f} "
              f"{r['half']:10.1%} {r['ms']:9.3f} {r['p95']:7.3f}")
        if backend == "embedding":
            b1, b2 = name_similarity_baseline(procthor)
            print(f"{'(name sim)':12s} {b1:7.1%} {b2:7.1%}   plain MiniLM similarity of object and room names")
            b1, b2 = name_similarity_baseline(procthor, CATEGORY_PHRASE)
            print(f"{'(phrase sim)':12s} {b1:7.1%} {b2:7.1%}   the same against {CATEGORY_PHRASE.format('<room>')!r}")
    if not args.skip_categorization:
        categorization(args.data, args.folds)
        corridor_rule(args.data, args.tune_corridor)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
