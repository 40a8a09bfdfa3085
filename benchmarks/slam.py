"""2D laser SLAM on the Intel Research Lab log, scored with the metric of Kümmerle et al. 2009.

    python benchmarks/slam.py [--data ../shared/data] [--levels 1:0.5,2:1,5:3] [--seeds 1]
                              [--picture intel_map.png] [--quick]

The shared ``intel.gfs.log`` holds GMapping-corrected poses and no raw odometry, so for each
noise level ``T:R`` (T % translation, R degrees per metre rotation; see
``intellimove.evaluation.odometry.OdometryNoise.level`` and docs/slam.md) odometry is derived
from consecutive stored poses with seeded noise and drift, then three trajectories are scored
on ``intel.relations``:

* **odometry** — the noisy odometry alone;
* **scan matching** — the front end (scan-to-local-map matching) without loop closure;
* **full pipeline** — front end, loop closure, pose-graph optimisation, refinement.

The stored GMapping poses are scored too, as the reference. Relation times are matched to
scan times within 0.01 s after adding the Intel clock offset (see the data README). Columns:
*146* = every matched relation; *118* = those whose two ends matched two different scans (a
relation whose two times match the same scan scores ``|δ*|`` whatever the trajectory, so the
146-relation mean cannot fall below the floor printed in the header). Times are wall-clock
seconds of ``map_recording`` (matching, loop closure, optimisation, ray casting) on this
machine; "x real time" is the log's duration over that.

A diagnostic follows the table: the relations among the 118 that their own two scans
contradict (ICP of the second scan onto the first, started at the relation's relative pose,
settles more than 0.1 m or 2° away: the matched scans are not the ones the relation was
made from), and every trajectory's score on the rest.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from intellimove.core.recording import Recording, Trajectory
from intellimove.evaluation.odometry import OdometryNoise, noisy_odometry
from intellimove.evaluation.slam import RelationScore, match_times, score_relations
from intellimove.io.carmen import read_carmen
from intellimove.io.relations import read_relations
from intellimove.pipeline import map_recording
from intellimove.slam.scan_matching import PointMap, align
from intellimove.slam.slam import SlamConfig

INTEL_CLOCK_OFFSET = 976052857.337284   # acquisition - logger time for every Intel record (data README)
TOLERANCE = 0.01


def with_odometry(rec: Recording, odometry: np.ndarray) -> Recording:
    """The recording with each scan's odometry replaced."""
    scans = tuple(dataclasses.replace(s, odometry=tuple(float(v) for v in o))
                  for s, o in zip(rec.scans, odometry, strict=True))
    return Recording(scans, (), rec.warnings, rec.source)


def fmt(score: RelationScore, *, rot: bool = False) -> str:
    if rot:
        return f"{score.rotational_mean_deg:5.2f} ± {score.rotational_std_deg:5.2f}"
    return f"{score.translational_mean:6.3f} ± {score.translational_std:5.3f}"


def contradicted(rec: Recording, relations, score: RelationScore) -> np.ndarray:
    """Per scored relation: do its two matched scans contradict it? (see the module docstring)"""
    t = rec.timestamps + INTEL_CLOCK_OFFSET
    a = match_times(t, relations.t1[score.index], TOLERANCE)
    b = match_times(t, relations.t2[score.index], TOLERANCE)
    out = np.zeros(len(score), bool)
    for k in range(len(score)):
        truth = relations.delta[score.index[k]]
        fit = align(PointMap.from_points(rec.scans[a[k]].points(30.0)), rec.scans[b[k]].points(30.0), truth)
        out[k] = np.hypot(*(fit.pose[:2] - truth[:2])) > 0.1 or abs(fit.pose[2] - truth[2]) > np.radians(2.0)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[1] / ".." / "shared" / "data")
    ap.add_argument("--levels", default="1:0.5,2:1,5:3",
                    help="noise levels T:R (T %% translation, R deg/m rotation), comma separated")
    ap.add_argument("--seeds", type=int, default=1, help="noise seeds per level (0, 1, ...); figures are pooled")
    ap.add_argument("--picture", type=Path, help="draw the full pipeline's map at the last level to this PNG")
    ap.add_argument("--quick", action="store_true", help="first level only, full pipeline only")
    args = ap.parse_args()
    log = args.data / "slam" / "intel.gfs.log"
    rel_path = args.data / "slam" / "intel.relations"
    if not log.is_file() or not rel_path.is_file():
        print(f"Intel data not found under {args.data / 'slam'} (need intel.gfs.log and intel.relations)",
              file=sys.stderr)
        return 1
    levels = [tuple(float(v) for v in item.split(":")) for item in args.levels.split(",")]
    if args.quick:
        levels = levels[:1]
    rec = read_carmen(log)
    relations = read_relations(rel_path)
    stored = rec.scan_odometry()
    times = rec.timestamps

    def score(poses: np.ndarray) -> RelationScore:
        return score_relations(Trajectory(times, poses), relations, time_offset=INTEL_CLOCK_OFFSET,
                               tolerance=TOLERANCE)

    ref = score(stored)
    same = ref.subset(ref.same_pose)
    floor = float(same.translational.sum() / len(ref))
    print(f"Intel Research Lab: {len(rec.scans)} scans over {rec.duration:.1f} s; {len(relations)} relations, "
          f"{len(ref)} matched within {TOLERANCE} s, {len(ref.distinct())} of them join two different scans")
    print(f"({int(ref.same_pose.sum())} relations match one scan twice: floor of the 146-relation mean = "
          f"{floor:.3f} m for any trajectory)")
    print()
    header = (f"{'odometry noise':16s} {'trajectory':24s} {'trans. err, 146 (m)':>20s} {'trans. err, 118 (m)':>20s} "
              f"{'rot. err, 118 (deg)':>20s} {'time (s)':>9s} {'x real time':>11s}")
    print(header)
    print("-" * len(header))
    print(f"{'-':16s} {'GMapping (stored poses)':24s} {fmt(ref):>20s} {fmt(ref.distinct()):>20s} "
          f"{fmt(ref.distinct(), rot=True):>20s} {'-':>9s} {'-':>11s}", flush=True)
    methods = [("odometry", None), ("scan matching", SlamConfig(loop_closure=False)), ("full pipeline", SlamConfig())]
    if args.quick:
        methods = methods[-1:]
    last_result = None
    full_scores: list[tuple[str, RelationScore]] = []
    for t_pct, r_deg in levels:
        noise = OdometryNoise.level(t_pct / 100.0, r_deg)
        label = f"{t_pct:g} %, {r_deg:g} deg/m"
        for name, config in methods:
            scores, secs = [], []
            for seed in range(args.seeds):
                odo = noisy_odometry(stored, noise, seed)
                if config is None:
                    scores.append(score(odo))
                    continue
                t0 = time.perf_counter()
                result = map_recording(with_odometry(rec, odo), config=config)
                secs.append(time.perf_counter() - t0)
                scores.append(score(result.trajectory.poses))
                last_result = result
            pooled = RelationScore(np.concatenate([s.index for s in scores]),
                                   np.concatenate([s.translational for s in scores]),
                                   np.concatenate([s.rotational for s in scores]),
                                   np.concatenate([s.same_pose for s in scores]))
            t_txt = f"{statistics.mean(secs):9.1f}" if secs else f"{'-':>9s}"
            rt_txt = f"{rec.duration / statistics.mean(secs):10.0f}x" if secs else f"{'-':>11s}"
            print(f"{label:16s} {name:24s} {fmt(pooled):>20s} {fmt(pooled.distinct()):>20s} "
                  f"{fmt(pooled.distinct(), rot=True):>20s} {t_txt} {rt_txt}", flush=True)
            if name == "full pipeline":
                full_scores.append((f"full pipeline, {t_pct:g} %, {r_deg:g} deg/m", pooled.distinct()))
            label = ""
    if args.seeds > 1:
        print(f"(each row pools {args.seeds} noise seeds)")
    bad = contradicted(rec, relations, ref.distinct())
    print()
    print(f"diagnostic: {int(bad.sum())} of the {len(bad)} relations are contradicted by their own two scans; "
          f"on the other {int((~bad).sum())}:")
    distinct_index = ref.distinct().index
    for name, sc in [("GMapping (stored poses)", ref.distinct()), *full_scores]:
        keep = ~bad[np.searchsorted(distinct_index, sc.index)]
        good, rest = sc.subset(keep), sc.subset(~keep)
        print(f"  {name:40s} {fmt(good):>16s} m   (on the {int(bad.sum())} contradicted: {fmt(rest)} m)")
    if args.picture and last_result is not None:
        from intellimove.exporters.render import render_occupancy

        s = last_result.stats
        render_occupancy(last_result.grid, args.picture, trajectory=last_result.trajectory.poses,
                         links=last_result.loop_closures,
                         title=f"Intel Research Lab, odometry noise {levels[-1][0]:g} % / {levels[-1][1]:g} deg/m: "
                               f"{s.keyframes} keyframes, {s.loop_closures + s.refine_closures} loop closures")
        print(f"picture: {args.picture}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
