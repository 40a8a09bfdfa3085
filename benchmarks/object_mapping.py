"""Object-mapping benchmark: simulated detector streams on the shared floors, mapped from scratch.

    python benchmarks/object_mapping.py [--floors N] [--levels all|target] [--moves 6] [--seed 0]
                                        [--data ../shared/data]

For every shared office/school floor (synthetic furniture, seed 0, 0.05 m cells) and every
noise level, ``intellimove.evaluation.detections`` drives the robot twice through every room it can
reach (planner paths, 0.5 m/s, a 4 Hz camera with a 90 degree field of view and 4 m range,
a full turn at every room anchor, the second pass back the other way). At the start of the
second pass ``--moves`` objects change: half are moved to a free place in a room that may hold
them, half are removed. The mapper starts from an empty object layer.

Figures per level (sums over floors):

* **precision**: confirmed instances matched to a truth object of their label within 0.5 m
  (one optimal assignment per label) / confirmed instances, at the end of the run, against the
  objects where they are at the end;
* **recall**: matched truth objects / truth objects the camera had in view (inside the field
  of view and range, in line of sight) in at least 3 frames after they last changed;
  ``coverage`` is that number over all objects of the floors (what the route could see);
* **RMSE**: position error of the matched instances; **room**: matched instances whose room is
  the truth's;
* **changes**: of the changed objects the map held when they changed, how many the mapper
  corrected (no confirmed instance of their label within 0.25 m of the old place) within the
  first pass that *looks* at the old place: a pass in which the camera had it in view (as for
  recall: inside the field of view and range, in line of sight) in at least 3 frames. A pass
  with the old place in view in 1 or 2 frames only is a *glimpse*: with a 10 % miss rate no
  mapper can tell a removal from a miss there, and a mapper that removed objects on so little
  would remove present ones too. Changes whose old place was only ever glimpsed are counted
  apart (``+n glimpsed only``). Also, as before, **in first view pass**: corrected within the
  first pass with the old place in view at all, in even one frame, of all the changes viewed
  (``+n`` changes whose old place was not in view again while the map still held them: ones
  corrected otherwise, e.g. merged, or never looked at again); and the frames from that first
  view to the correction (median / max), at 4 frames per second. Under the table, each change
  of the target level not corrected in its first look, with the frames it was in view and how
  far inside the range and field of view (m) its old place came (a place a few cm inside the
  range limit is within the mapper's own position error of it);
* **false removals**: of the ``removed`` events, those after which an unchanged truth object
  of the instance's label within 0.5 m of it had no confirmed instance of its label within
  0.5 m left in the map (a present object taken for a vanished one; not the removal of a
  duplicate track of an object another instance holds);
* **once**: confirmed instances made from fewer than 2 detections (must be 0);
* **det/s**, **frames/s**: mapping throughput (wall clock, this machine); for the target level
  also with reading the JSON Lines file (every level's run is simulated; the target level's is
  written to a file and read back, the others are mapped from memory).
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from intellimove.evaluation.detections import Changes, NoiseModel, RouteModel, plan_route, simulate
from intellimove.evaluation.objects import MATCH_RADIUS, match_objects
from intellimove.io.detections import read_detections, write_detections
from intellimove.objects.mapper import EventKind, ObjectMapper
from intellimove.pipeline import import_floorplan
from intellimove.planning import SemanticPlanner

#: (name, position sigma m, miss rate, false positives per object in view, label confusion)
LEVELS = [
    ("low", 0.05, 0.05, 0.02, 0.0),
    ("target", 0.10, 0.10, 0.05, 0.0),
    ("target+confusion", 0.10, 0.10, 0.05, 0.05),
    ("high", 0.20, 0.20, 0.10, 0.05),
    ("very high", 0.30, 0.30, 0.20, 0.10),
]
MIN_VIEWS = 3
CORRECTED_RADIUS = 0.25


@dataclass
class Tally:
    mapped: int = 0
    matched: int = 0
    observable: int = 0
    observable_matched: int = 0
    objects: int = 0
    sq_err: list[float] = field(default_factory=list)
    room_ok: int = 0
    once: int = 0
    changes: int = 0
    held: int = 0
    corrected_in_pass: int = 0
    looked: int = 0
    corrected_in_look: int = 0
    removals: int = 0
    false_removals: int = 0
    corrected_frames: list[int] = field(default_factory=list)
    not_viewed: int = 0
    detections: int = 0
    frames: int = 0
    seconds: float = 0.0
    read_seconds: float = 0.0
    missed_looks: list[str] = field(default_factory=list)  # one line per change not corrected in its first look


def inside_view(sensor, point) -> float:
    """How far (m) a map point lies inside ``sensor``'s range and field of view (negative: outside)."""
    r, b = sensor.range_bearing(np.array([point[0]]), np.array([point[1]]))
    r, b = float(r[0]), abs(float(b[0]))
    margin = min(sensor.range - r, r - sensor.min_range)
    if sensor.fov < 2 * math.pi - 1e-9:
        margin = min(margin, r * math.sin(sensor.fov / 2 - b))
    return margin


def run_floor(smap, tour, level, moves: int, seed: int, tmp: Path, tally: Tally, *, via_file: bool,
              name: str) -> dict:
    _, sigma, miss, fp, confusion = level
    sim = simulate(smap, tour=tour, noise=NoiseModel(sigma, miss, fp, confusion),
                   changes=Changes(count=moves, at=0.5), seed=seed)
    t_read = 0.0
    frames = sim.frames
    if via_file:
        path = tmp / "run.jsonl"
        write_detections(path, sim.frames, position="sensor-polar")
        t0 = time.perf_counter()
        frames = read_detections(path).frames
        t_read = time.perf_counter() - t0
        tally.read_seconds += t_read
    mapper = ObjectMapper(replace(smap, objects={}, edges=[], warnings=[]), keep_objects=False)
    change_frame = sim.changes[0].frame if sim.changes else len(frames)
    watch: list[dict] = []
    changed = {c.id for c in sim.changes}
    unchanged = [o for oid, o in sim.truth_after.items() if oid not in changed]
    t_map = 0.0
    for k, frame in enumerate(frames):
        if k == change_frame:
            for c in sim.changes:
                if mapper.near(*c.origin, CORRECTED_RADIUS, label=c.label):
                    watch.append({"change": c, "first_view": None, "done": None, "views": {}, "depth": {}})
        t0 = time.perf_counter()
        events = mapper.process(frame)
        t_map += time.perf_counter() - t0
        for e in events:
            if e.kind is EventKind.REMOVED:
                tally.removals += 1
                tally.false_removals += any(
                    o.label == e.label and math.hypot(o.x - e.x, o.y - e.y) <= MATCH_RADIUS
                    and not mapper.near(o.x, o.y, MATCH_RADIUS, label=o.label) for o in unchanged)
        sensor = frame.sensor
        for w in watch:
            c = w["change"]
            if math.dist((sensor.x, sensor.y), c.origin) > sensor.range + 1.0 or (
                    w["done"] is not None and w["first_view"] is None):
                continue  # the mapper changes nothing out of range; corrected before it was looked at
            if sim.sees(k, np.array([c.origin]))[0]:
                p = sim.passes[k]
                w["views"][p] = w["views"].get(p, 0) + 1
                w["depth"][p] = max(w["depth"].get(p, -math.inf), inside_view(sensor, c.origin))
                if w["first_view"] is None:
                    w["first_view"] = k
            if w["done"] is None and not mapper.near(*c.origin, CORRECTED_RADIUS, label=c.label):
                w["done"] = k
    t0 = time.perf_counter()
    mapper.flush()
    t_map += time.perf_counter() - t0
    tally.seconds += t_map
    tally.detections += sum(len(f.detections) for f in frames)
    tally.frames += len(frames)

    # what the camera could see of each object where it ended up
    since = {c.id: c.frame for c in sim.changes}
    views = {oid: 0 for oid in sim.truth_after}
    for k, ids in enumerate(sim.visible):
        for oid in ids:
            if oid in views and k >= since.get(oid, 0):
                views[oid] += 1
    observable = [o for oid, o in sim.truth_after.items() if views[oid] >= MIN_VIEWS]
    instances = mapper.instances()
    m = match_objects(instances, sim.truth_after.values())
    obs_ids = {o.id for o in observable}
    tally.mapped += len(instances)
    tally.matched += len(m.pairs)
    tally.observable += len(observable)
    tally.observable_matched += sum(t.id in obs_ids for _, t, _ in m.pairs)
    tally.objects += len(sim.truth_after)
    tally.sq_err += [d * d for _, _, d in m.pairs]
    tally.room_ok += sum(a.room == t.room for a, t, _ in m.pairs)
    tally.once += sum(t.hits < 2 for t in mapper.tracks())
    tally.changes += len(sim.changes)
    tally.held += len(watch)
    passes = np.array(sim.passes)
    end_of = {p: int(np.flatnonzero(passes == p).max()) for p in np.unique(passes).tolist()}  # a pass's last frame
    for w in watch:
        if w["first_view"] is None:
            tally.not_viewed += 1
            continue
        done = w["done"] if w["done"] is not None else math.inf
        tally.corrected_in_pass += done <= end_of[passes[w["first_view"]]]
        looks = [p for p, n in sorted(w["views"].items()) if n >= MIN_VIEWS]
        if looks:
            tally.looked += 1
            tally.corrected_in_look += done <= end_of[looks[0]]
            if done > end_of[looks[0]]:
                c = w["change"]
                tally.missed_looks.append(
                    f"{name[:40]} {c.label} ({'moved' if c.target else 'removed'}): {w['views'][looks[0]]} frames "
                    f"in view, at most {w['depth'][looks[0]]:.2f} m inside the range and field of view")
        if w["done"] is not None:
            tally.corrected_frames.append(max(0, w["done"] - w["first_view"]))

    return {"frames": len(frames), "precision": m.precision, "recall": m.recall}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1] / ".." / "shared" / "data")
    ap.add_argument("--floors", type=int, default=None, help="only the first N shared floors")
    ap.add_argument("--levels", choices=["all", "target"], default="all")
    ap.add_argument("--moves", type=int, default=6, help="objects changed per floor at the second pass")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    floors = sorted((args.data / "floorplans" / "offices").glob("*.xml"))[: args.floors]
    if not floors:
        print(f"no shared floors under {args.data}: nothing to measure (see the data README)", file=sys.stderr)
        return 1
    levels = LEVELS if args.levels == "all" else [lv for lv in LEVELS if lv[0] == "target"]
    tallies = {lv[0]: Tally() for lv in levels}
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, path in enumerate(floors):
            smap, _ = import_floorplan(path, furnished=True, seed=0)
            tour = plan_route(SemanticPlanner(smap), RouteModel(passes=2))
            line = []
            for lv in levels:
                r = run_floor(smap, tour, lv, args.moves, args.seed + i, Path(tmp), tallies[lv[0]],
                              via_file=lv[0] == "target", name=path.stem)
                line.append(f"{lv[0]} P {r['precision']:.3f} R {r['recall']:.3f}")
            print(f"[{i + 1}/{len(floors)}] {path.stem[:40]:40s} {len(smap.objects):5d} objects, "
                  f"{r['frames']:6d} frames: " + "; ".join(line), file=sys.stderr, flush=True)
    print(f"{len(floors)} floors, {args.moves} objects changed per floor at the second pass; "
          f"run in {time.perf_counter() - t_start:.0f} s")
    print()
    head = ("| level | noise m | miss | FP | confusion | precision | recall | coverage | RMSE m | room | "
            "changes corrected in first look pass | in first view pass | frames to correct med/max | "
            "false removals | once | det/s | frames/s |")
    print(head)
    print("|" + "|".join(["---"] * (head.count("|") - 1)) + "|")
    for name, sigma, miss, fp, confusion in levels:
        t = tallies[name]
        prec = t.matched / max(t.mapped, 1)
        rec = t.observable_matched / max(t.observable, 1)
        rmse = math.sqrt(statistics.fmean(t.sq_err)) if t.sq_err else math.nan
        room = t.room_ok / max(t.matched, 1)
        fr = t.corrected_frames
        frames = f"{statistics.median(fr):.0f} / {max(fr)}" if fr else "-"
        print(f"| {name} | {sigma:.2f} | {miss:.0%} | {fp:.0%} | {confusion:.0%} | {prec:.2%} ({t.matched}/{t.mapped}) "
              f"| {rec:.2%} ({t.observable_matched}/{t.observable}) | {t.observable / max(t.objects, 1):.0%} "
              f"| {rmse:.3f} | {room:.2%} | {t.corrected_in_look}/{t.looked}"
              f"{f' (+{t.held - t.not_viewed - t.looked} glimpsed only)' if t.held - t.not_viewed > t.looked else ''} "
              f"| {t.corrected_in_pass}/{t.held - t.not_viewed}"
              f"{f' (+{t.not_viewed} old places not in view again while mapped)' if t.not_viewed else ''} "
              f"| {frames} | {t.false_removals}/{t.removals} | {t.once} | {t.detections / t.seconds:,.0f} "
              f"| {t.frames / t.seconds:,.0f} |")
    t = tallies["target"]
    if t.missed_looks:
        print(f"\ntarget level, changes not corrected in their first look pass ({len(t.missed_looks)}):")
        print("\n".join(f"  {line}" for line in t.missed_looks))
    print()
    print(f"target level, read from the JSON Lines file and mapped: {t.detections / (t.seconds + t.read_seconds):,.0f} "
          f"detections/s, {t.frames / (t.seconds + t.read_seconds):,.0f} frames/s ({t.detections} detections, "
          f"{t.frames} frames; reading {t.read_seconds:.1f} s, mapping {t.seconds:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
