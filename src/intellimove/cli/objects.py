"""Verbs of the object layer: ``simulate-detections`` (a detector's view of a bundle's objects)
and ``map-objects`` (detections fused into a bundle's object layer)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import click

from ..core.errors import IntelliMoveError
from ..evaluation.detections import CameraModel, Changes, NoiseModel, RouteModel, simulate
from ..io.detections import POSITION_MODES, write_detections
from ..objects.existence import ExistenceModel
from ..objects.mapper import MapperConfig
from ._output import PATH, keyword_default, out, progress_bar, room_name, xy

#: The library's defaults, which the options show.
_CAMERA, _NOISE, _ROUTE, _CHANGES, _MAPPER = CameraModel(), NoiseModel(), RouteModel(), Changes(), MapperConfig()


@click.command("simulate-detections")
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Detections file (JSON Lines) to write.")
@click.option("--fov", default=math.degrees(_CAMERA.fov), show_default=True, help="Camera field of view in degrees.")
@click.option("--range", "max_range", default=_CAMERA.range, show_default=True, help="Camera range in metres.")
@click.option("--min-range", default=_CAMERA.min_range, show_default=True,
              help="Closest detectable distance in metres.")
@click.option("--noise", default=_NOISE.position_sigma, show_default=True,
              help="Position noise, standard deviation per axis (m).")
@click.option("--miss", default=_NOISE.miss_rate, show_default=True,
              help="Probability that an object in view is missed.")
@click.option("--false-positives", default=_NOISE.false_positive_rate, show_default=True,
              help="False positives per frame, per object in view (at least one object's worth).")
@click.option("--confusion", default=_NOISE.label_confusion, show_default=True,
              help="Probability of a similar but wrong label.")
@click.option("--no-covariance", is_flag=True, help="Do not write a covariance with each detection.")
@click.option("--speed", default=_ROUTE.speed, show_default=True, help="Robot speed in m/s.")
@click.option("--rate", default=_ROUTE.rate, show_default=True, help="Camera frames per second.")
@click.option("--turn-rate", default=_ROUTE.turn_rate, show_default=True, help="Turning speed in rad/s.")
@click.option("--no-look-around", is_flag=True, help="Do not turn a full circle at each room.")
@click.option("--passes", default=_ROUTE.passes, show_default=True, help="Tours of the building (back and forth).")
@click.option("--start", type=float, nargs=2, help="Start at map-frame X Y (m); default: the best-connected room.")
@click.option("--move", "n_move", default=_CHANGES.count, show_default=True,
              help="Number of random objects to change part-way (some moved, some removed).")
@click.option("--move-at", default=_CHANGES.at, show_default=True,
              help="When they change, as a fraction of the run.")
@click.option("--remove-share", default=_CHANGES.remove_share, show_default=True,
              help="Share of the --move objects removed.")
@click.option("--move-object", "move_ids", multiple=True, help="Object id to move part-way (repeatable).")
@click.option("--remove-object", "remove_ids", multiple=True, help="Object id to remove part-way (repeatable).")
@click.option("--frame", "position", type=click.Choice(POSITION_MODES),
              default=keyword_default(write_detections, "position"), show_default=True,
              help="How positions are written.")
@click.option("--seed", default=keyword_default(simulate, "seed"), show_default=True,
              help="Seed of every random draw.")
@click.option("--truth", type=PATH, help="Also write what really happened (JSON): route, changes, objects.")
def simulate_detections(bundle: Path, output: Path, fov: float, max_range: float, min_range: float, noise: float,
                        miss: float, false_positives: float, confusion: float, no_covariance: bool, speed: float,
                        rate: float, turn_rate: float, no_look_around: bool, passes: int,
                        start: tuple[float, float] | None, n_move: int, move_at: float, remove_share: float,
                        move_ids: tuple[str, ...], remove_ids: tuple[str, ...], position: str, seed: int,
                        truth: Path | None) -> None:
    """Drive a simulated robot through BUNDLE and write what its camera detects (BUNDLE's objects
    are the truth) to a detections file."""
    from ..io.atomic import check_output_path
    from ..io.bundle import load_bundle
    from ..pipeline import write_simulation_truth
    from ..planning import SemanticPlanner

    check_output_path(output, "-o/--output")
    if truth is not None:
        check_output_path(truth, "--truth")
        if truth.resolve() == output.resolve():
            raise IntelliMoveError(f"{truth}: --truth and -o/--output must be two different files")
    smap = load_bundle(bundle)
    camera = CameraModel(math.radians(fov), max_range, min_range)
    noise_model = NoiseModel(noise, miss, false_positives, confusion, report_covariance=not no_covariance)
    route = RouteModel(speed, rate, turn_rate, not no_look_around, passes, start if start else None)
    changes = Changes(n_move, move_at, remove_share, tuple(move_ids), tuple(remove_ids))
    t0 = time.perf_counter()
    planner = SemanticPlanner(smap)
    with progress_bar() as bar:
        task = bar.add_task("simulating", total=None)
        sim = simulate(smap, camera=camera, noise=noise_model, route=route, changes=changes, seed=seed,
                       planner=planner, progress=lambda done, total: bar.update(task, completed=done, total=total))
    settings = {**sim.settings, "bundle": str(bundle)}
    n_lines = write_detections(output, sim.frames, position=position,
                               header={"source": "intellimove simulate-detections", "settings": settings})
    n_true = sum(len(v) for v in sim.visible)
    out.print(f"[bold]{bundle} -> {output}[/bold] ({n_lines} lines, in {time.perf_counter() - t0:.1f} s)")
    out.print(f"  route        : {len(sim.rooms_visited)} rooms, {passes} pass(es), {len(sim.frames)} frames "
              f"({sim.frames[-1].time:.0f} s at {rate:g} Hz)")
    if sim.rooms_skipped:
        out.print(f"  not reached  : {', '.join(room_name(smap, r) for r in sim.rooms_skipped)}")
    out.print(f"  detections   : {sim.n_detections} ({n_true} objects in view over all frames; noise {noise} m, "
              f"miss {miss:.0%}, false positives {false_positives:.0%}, confusion {confusion:.0%}, seed {seed})")
    for c in sim.changes:
        where = (f"moved to {room_name(smap, c.room_to)} {xy(*c.target)}" if c.target is not None else "removed")
        out.print(f"  change       : frame {c.frame} ({c.time:.0f} s): {c.id} in {room_name(smap, c.room_from)} "
                  f"{xy(*c.origin)} {where}")
    if truth is not None:
        write_simulation_truth(truth, sim, detections=output, settings=settings)
        out.print(f"  truth        : {truth}")


@click.command("map-objects")
@click.argument("bundle", type=PATH)
@click.argument("detections", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Bundle directory to write.")
@click.option("--fresh", is_flag=True, help="Ignore BUNDLE's objects: map the object layer from scratch.")
@click.option("--skip-invalid", is_flag=True, help="Skip malformed lines (each is reported) instead of stopping.")
@click.option("--p-detect", default=_MAPPER.existence.p_detect, show_default=True,
              help="Probability that the detector sees an object in view.")
@click.option("--min-hits", default=_MAPPER.existence.min_hits, show_default=True,
              help="Detections before an instance is confirmed (>= 2).")
@click.option("--default-sigma", default=_MAPPER.default_sigma, show_default=True,
              help="Position std (m) for detections without covariance.")
@click.option("--min-confidence", default=_MAPPER.min_confidence, show_default=True,
              help="Ignore detections below this confidence.")
@click.option("--list", "listed", default=12, show_default=True, help="How many changes of each kind to list.")
def map_objects(bundle: Path, detections: Path, output: Path, fresh: bool, skip_invalid: bool, p_detect: float,
                min_hits: int, default_sigma: float, min_confidence: float, listed: int) -> None:
    """Fuse DETECTIONS (JSON Lines) into BUNDLE's object layer and write the result to a new bundle,
    printing what was added, merged, moved and removed."""
    from ..core.errors import DetectionFormatError
    from ..io.bundle import check_bundle_path, load_bundle, save_bundle
    from ..io.detections import read_detections
    from ..pipeline import map_detections

    check_bundle_path(output)
    smap = load_bundle(bundle)
    config = MapperConfig(default_sigma=default_sigma, min_confidence=min_confidence,
                          existence=ExistenceModel(p_detect=p_detect, min_hits=min_hits))
    size = detections.stat().st_size if detections.is_file() else 0
    t0 = time.perf_counter()
    with progress_bar() as bar:
        task = bar.add_task("reading", total=size or None)
        try:
            log = read_detections(detections, skip_invalid=skip_invalid,
                                  progress=lambda done: bar.update(task, completed=done))
        except DetectionFormatError as e:
            raise DetectionFormatError(f"{e} (nothing was written; --skip-invalid skips malformed lines)") from e
        t1 = time.perf_counter()
        if not log.frames:
            raise DetectionFormatError(f"{detections}: no frames (an empty file, or a header line alone): "
                                       "nothing to map, nothing was written")
        task = bar.add_task("mapping", total=len(log.frames))
        run = map_detections(smap, log, config=config, fresh=fresh,
                             progress=lambda n: bar.update(task, completed=n) if n % 100 == 0 else None)
    save_bundle(run.map, output)
    mapped, before, after, changes = run.map, run.before, run.after, run.changes
    out.print(f"[bold]{bundle} + {detections} -> {output}/[/bold]")
    out.print(f"  read         : {log.lines} lines, {len(log.frames)} frames, {log.n_detections} detections "
              f"in {t1 - t0:.2f} s")
    if log.skipped:
        out.print(f"  skipped      : {len(log.skipped)} malformed line(s):")
        for skipped in log.skipped[:listed]:
            out.print(f"    {detections}:{skipped.line}: {skipped.message}", markup=False)
        if len(log.skipped) > listed:
            out.print(f"    ... and {len(log.skipped) - listed} more")
    rate = log.n_detections / run.seconds if run.seconds > 0 else float("inf")
    out.print(f"  mapped       : {len(after)} objects in {run.seconds:.2f} s ({rate:,.0f} detections/s); "
              f"{len(changes['added'])} added, {len(changes['merged'])} merged, {len(changes['moved'])} moved, "
              f"{len(changes['removed'])} removed, {len(changes['updated'])} re-observed, "
              f"{len(changes['unchanged'])} not seen")
    s = run.stats
    out.print(f"  detections   : {s['associated']} fused into instances, {s['started']} started a candidate, "
              f"{s['ignored']} below --min-confidence; {s['misses']} expected sightings missed")
    kinds = [e.kind.value for e in run.events]
    out.print("  during run   : " + ", ".join(f"{kinds.count(k)} {k}" for k in ("added", "moved", "removed", "merged"))
              + " (events as they happened; the lines above compare the result with the input)")
    _listing("added", [f"{o.id} ({o.label}) in {room_name(mapped, o.room)} {xy(o.x, o.y)}, "
                       f"{sum(n for _, n in o.label_counts)} detections" for o in (after[i] for i in changes["added"])],
             listed)
    _listing("merged", [f"{kept} <- {gone} (one object seen as two)" for kept, gone in changes["merged"]], listed)
    _listing("moved", [f"{oid} ({b.label}) {room_name(mapped, a.room)} {xy(a.x, a.y)} -> {room_name(mapped, b.room)} "
                       f"{xy(b.x, b.y)}, {math.hypot(b.x - a.x, b.y - a.y):.2f} m" for oid, a, b in changes["moved"]],
             listed)
    _listing("removed", [f"{oid} ({before[oid].label}) in {room_name(mapped, before[oid].room)} "
                         f"{xy(before[oid].x, before[oid].y)}: expected in view, not seen"
                         for oid in changes["removed"]], listed)
    if changes["updated"]:
        shifts = sorted(math.hypot(after[i].x - before[i].x, after[i].y - before[i].y) for i in changes["updated"])
        out.print(f"  re-observed  : {len(shifts)} objects, position shift median {shifts[len(shifts) // 2]:.3f} m, "
                  f"max {shifts[-1]:.3f} m")


def _listing(title: str, rows: list[str], listed: int) -> None:
    """The first ``listed`` of ``rows`` under ``title``, and how many more there are."""
    for i, row in enumerate(rows[:listed]):
        out.print(f"  {title if i == 0 else '':13s}: {row}", markup=False)
    if len(rows) > listed:
        out.print(f"  {'':13s}  ... and {len(rows) - listed} more")
