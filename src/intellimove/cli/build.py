"""Verbs that make maps from sensor data: ``slam`` (a grid from a recording), ``build`` (a bundle
from a grid or a recording)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

import click

from ..core.errors import IntelliMoveError
from ..core.grid import DEFAULT_RESOLUTION
from ..core.semantic_map import DEFAULT_ROBOT_RADIUS
from ..slam.occupancy import OccupancyConfig
from ..slam.slam import SlamConfig
from ._output import PATH, out, print_summary, progress_bar
from .rooms import method_option

if TYPE_CHECKING:
    from rich.progress import TaskID

_OCCUPANCY, _SLAM = OccupancyConfig(), SlamConfig()


@click.command("build")
@click.argument("source", metavar="MAP.yaml|RECORDING", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Bundle directory to write.")
@method_option
@click.option("--robot-radius", default=DEFAULT_ROBOT_RADIUS, show_default=True,
              help="Robot radius (m) for graph weights.")
@click.option("--resolution", default=DEFAULT_RESOLUTION, show_default=True,
              help="Grid cell size (m) when SOURCE is a recording.")
def build(source: Path, output: Path, method: str, robot_radius: float, resolution: float) -> None:
    """Turn a bare SLAM map (map_server MAP.yaml) or a RECORDING (CARMEN log, ROS bag: SLAM
    first) into a bundle: rooms, doors and graph."""
    from ..io.bundle import check_bundle_path, save_bundle
    from ..pipeline import build_from_map, build_from_recording

    check_bundle_path(output)
    if not (robot_radius >= 0):
        raise IntelliMoveError(f"--robot-radius must be >= 0 metres, got {robot_radius}")
    t0 = time.perf_counter()
    if source.suffix.lower() in (".yaml", ".yml"):
        smap = build_from_map(source, method=method, robot_radius=robot_radius)
    else:
        if not (resolution > 0):
            raise IntelliMoveError(f"--resolution must be > 0 metres, got {resolution}")
        _need_gtsam()
        with _slam_progress() as progress:
            smap, result = build_from_recording(source, method=method, robot_radius=robot_radius,
                                                resolution=resolution, progress=progress)
        out.print(f"  slam         : {result.stats.scans} scans, "
                  f"{result.stats.loop_closures + result.stats.refine_closures} loop closures, {result.seconds:.1f} s")
    save_bundle(smap, output)
    print_summary(smap, title=f"{source.name} -> {output}/ ({method})")
    if smap.warnings:
        out.print(f"  warnings     : {len(smap.warnings)} (see `intellimove info {output}`)")
    out.print(f"  done in {time.perf_counter() - t0:.2f} s")


@click.command("slam")
@click.argument("recording", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="map_server YAML to write (image written next to it).")
@click.option("--trajectory", "trajectory_path", type=PATH, default=None,
              help="Trajectory file (timestamp x y theta per scan) [default: <output>_trajectory.txt].")
@click.option("--picture", type=PATH, default=None, help="Also draw the map and trajectory to this PNG.")
@click.option("--resolution", default=_OCCUPANCY.resolution, show_default=True, help="Grid cell size in metres.")
@click.option("--max-range", default=_SLAM.max_range, show_default=True,
              help="Laser returns beyond this (m) are not used.")
@click.option("--loop-closure/--no-loop-closure", default=_SLAM.loop_closure, show_default=True,
              help="Detect loop closures and optimise the pose graph (needs the 'slam' extra).")
@click.option("--probabilities", is_flag=True, help="Write occupancy probabilities (PNG, scale mode) instead of "
              "free/occupied/unknown.")
@click.option("--scan-topic", default=None, help="Bags: the sensor_msgs/LaserScan topic.")
@click.option("--odom-topic", default=None, help="Bags: the nav_msgs/Odometry topic.")
@click.option("--base-frame", default=None, help="Bags: the robot's base frame (for odometry from /tf).")
def slam(recording: Path, output: Path, trajectory_path: Path | None, picture: Path | None, resolution: float,
         max_range: float, loop_closure: bool, probabilities: bool, scan_topic: str | None,
         odom_topic: str | None, base_frame: str | None) -> None:
    """Build an occupancy grid and trajectory from RECORDING (CARMEN log or ROS 1/2 bag)."""
    from ..io.atomic import check_output_path
    from ..io.mapserver import save_map
    from ..io.recording import read_recording
    from ..io.trajectory import write_trajectory
    from ..pipeline import map_recording

    if not (resolution > 0):
        raise IntelliMoveError(f"--resolution must be > 0 metres, got {resolution}")
    if not (max_range > 0):
        raise IntelliMoveError(f"--max-range must be > 0 metres, got {max_range}")
    if loop_closure:
        _need_gtsam()
    if output.suffix.lower() not in (".yaml", ".yml"):
        raise IntelliMoveError(f"-o/--output must name a map_server .yaml file, got {output}")
    if trajectory_path is None:
        trajectory_path = output.with_name(f"{output.stem}_trajectory.txt")
    outputs = {"-o/--output": output, "the map image": output.with_suffix(".pgm"),
               "the map image (scale mode)": output.with_suffix(".png"), "--trajectory": trajectory_path,
               "--picture": picture}
    for what, target in outputs.items():
        if target is not None:
            check_output_path(target, what, make_parents=True)
    given = [p.resolve() for p in outputs.values() if p is not None]
    if len(set(given)) != len(given):
        raise IntelliMoveError(f"{output}: -o/--output, its image (.pgm/.png), --trajectory and --picture "
                               "must all be different files")
    t0 = time.perf_counter()
    rec = read_recording(recording, scan_topic=scan_topic, odom_topic=odom_topic, base_frame=base_frame)
    config = SlamConfig(max_range=max_range, loop_closure=loop_closure)
    occ = OccupancyConfig(resolution=resolution, max_range=max_range)
    with _slam_progress() as progress:
        result = map_recording(rec, config=config, occupancy=occ, trinary=not probabilities, progress=progress)
    output.parent.mkdir(parents=True, exist_ok=True)
    trajectory_path.parent.mkdir(parents=True, exist_ok=True)
    image = save_map(result.grid, output)
    s = result.stats
    write_trajectory(trajectory_path, result.trajectory, comments=[
        f"intellimove slam {recording}: {s.scans} scans, {s.keyframes} keyframes, "
        f"{s.loop_closures + s.refine_closures} loop-closure edges",
        f"config: {json.dumps(result.config.to_dict())}",
    ])
    dt = time.perf_counter() - t0
    g = result.grid
    out.print(f"[bold]{recording.name} -> {output} + {image.name}[/bold]")
    out.print(f"  scans        : {s.scans} over {rec.duration:.1f} s, {s.keyframes} keyframes, "
              f"{result.trajectory.path_length:.1f} m travelled")
    if loop_closure:
        out.print(f"  loop closure : {s.loop_closures} online ({s.loop_attempts} tried), "
                  f"{s.refine_closures} in refinement")
    if s.failed_matches:
        out.print(f"  scan matching: {s.failed_matches} keyframe(s) kept their odometry pose (no match)")
    out.print(f"  grid         : {g.width} x {g.height} cells at {g.resolution} m, "
              f"{int(g.free.sum()) * g.resolution ** 2:.0f} m^2 free")
    out.print(f"  trajectory   : {trajectory_path}")
    if picture is not None:
        from ..exporters.render import render_occupancy

        picture.parent.mkdir(parents=True, exist_ok=True)
        n_links = s.loop_closures + s.refine_closures
        render_occupancy(result.grid, picture, trajectory=result.trajectory.poses, links=result.loop_closures,
                         title=f"{recording.name}: {s.scans} scans, {n_links} loop closures")
        out.print(f"  picture      : {picture}")
    for w in rec.warnings:
        out.print(f"  warning      : {w}")
    rt = rec.duration / dt if dt > 0 else float("inf")
    out.print(f"  done in {dt:.1f} s ({rt:.0f}x faster than the recording)" if rec.duration > 0
              else f"  done in {dt:.1f} s")


def _need_gtsam() -> None:
    from ..core.errors import MissingExtraError
    from ..slam.pose_graph import gtsam_available

    if not gtsam_available():
        raise MissingExtraError("loop closure needs GTSAM: install the 'slam' extra (pip install 'intellimove[slam]'), "
                                "or run with --no-loop-closure for scan matching alone")


@contextmanager
def _slam_progress() -> Iterator[Callable[[str, int, int], None]]:
    """A ``progress(stage, done, total)`` for :func:`intellimove.pipeline.map_recording` that
    shows a bar per stage on stderr."""
    names = {"scans": "matching scans, closing loops", "refine": "refining loop closures",
             "grid": "ray casting the grid"}
    with progress_bar() as bar:
        tasks: dict[str, TaskID] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(names.get(stage, stage), total=total)
            bar.update(tasks[stage], completed=done, total=total)

        yield progress
