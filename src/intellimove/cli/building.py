"""Buildings: ``import-building``, and what ``plan``, ``info`` and ``render`` do with a building folder."""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from ..core.errors import IntelliMoveError
from ._output import PATH, out, xy


@click.command("import-building")
@click.argument("source", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Building bundle folder to write (new or empty).")
@click.option("--resolution", type=float, default=None,
              help="Grid resolution in m/cell (default: 0.1 for RMF levels, 0.05 for a manifest's floors).")
@click.option("--robot-radius", type=float, default=None, help="Robot radius in metres (default: 0.2).")
def import_building_cmd(source: Path, output: Path, resolution: float | None, robot_radius: float | None) -> None:
    """Import an Open-RMF *.building.yaml or a building manifest (floors + connectors) into a
    building bundle: building.yaml and one ordinary bundle per floor."""
    from ..io.building import check_building_path, save_building
    from ..pipeline import DEFAULT_ROBOT_RADIUS, import_building

    if robot_radius is not None and not (math.isfinite(robot_radius) and robot_radius >= 0):
        raise IntelliMoveError(f"--robot-radius must be a finite number of metres >= 0, got {robot_radius}")
    check_building_path(output)
    building, layers = import_building(source, resolution=resolution,
                                       robot_radius=DEFAULT_ROBOT_RADIUS if robot_radius is None else robot_radius)
    save_building(building, output)
    out.print(f"[bold]{building.name}[/bold] ({layers.format}): {len(building.floors)} floor(s), "
              f"{len(building.connectors)} connector(s) -> {output}")
    for f in building.floors:
        out.print(f"  floor {f.name:<6} elevation {f.elevation:6.2f} m  {len(f.map.rooms):3d} rooms "
                  f"{len(f.map.doors):3d} doors {len(f.map.objects):3d} places/objects")
    for line in layers.report:
        out.print(f"  paired   : {line}")
    for line in layers.unpaired:
        out.print(f"  unpaired : {line}")
    if 0 < len(layers.warnings) <= 5:
        for line in layers.warnings:
            out.print(f"  warning  : {line}")
    elif layers.warnings:
        out.print(f"  warnings : {len(layers.warnings)} (see `intellimove info {output}`)")


def plan_building(folder: Path, *, start: str | None, start_xy: tuple[float, float] | None, start_floor: str | None,
                  goal: str, closed: tuple[str, ...], stairs: bool, robot_radius: float | None, as_json: bool,
                  picture: Path | None, ranker_name: str) -> None:
    """``plan`` on a building folder (see :mod:`intellimove.planning.building`)."""
    from ..io.atomic import check_output_path
    from ..io.building import load_building
    from ..places.backends import make_ranker
    from ..planning.building import BuildingCosts, BuildingPlanner

    if picture is not None:
        check_output_path(picture, "--render")
    building = load_building(folder)
    if start_floor is None and start_xy:
        raise IntelliMoveError(f"{folder}: --from-xy on a building needs --from-floor (floors: "
                               f"{', '.join(f.name for f in building.floors)})")
    if start_floor is not None:
        building.floor(start_floor)  # a floor the building lacks fails before the planners are built
    if (start is None) == (not start_xy):
        raise IntelliMoveError("give exactly one of --from and --from-xy as the start")
    origin: tuple[float, float] | str = start_xy if start_xy else str(start)
    planner = BuildingPlanner(building, robot_radius=robot_radius, ranker=make_ranker(ranker_name),
                              costs=BuildingCosts(stairs=stairs, closed=frozenset(closed)))
    floor = building.floor(start_floor).name if start_floor is not None else planner.start_floor(str(start))
    result = planner.plan(floor, origin, goal)
    if picture is not None:
        from ..exporters.building import render_building

        render_building(building, picture, plan=result)
    if as_json:
        out.print_json(json.dumps({**result.to_json(), "build_s": round(planner.total_build_seconds, 3)}))
        return
    out.print(f"[bold]{floor}: {origin} -> {goal}[/bold] (planner built in {planner.total_build_seconds:.2f} s)")
    for k, leg in enumerate(result.legs):
        p = leg.plan
        out.print(f"  leg {k + 1} on {leg.floor}: {' -> '.join(p.room_names)}  ({p.cost:.1f} m, "
                  f"{len(p.waypoints)} waypoints, {xy(*p.waypoints[0])} -> {xy(*p.waypoints[-1])})")
        if k < len(result.transitions):
            t = result.transitions[k]
            out.print(f"  then       : {t.describe()} ({t.cost:.1f} m equivalent)")
    out.print(f"  goal       : {result.target} on {result.goal_floor} ({result.mode})")
    out.print(f"  cost       : {result.cost:.2f} (walking m + connector m equivalents)")
    out.print(f"  time       : {result.timing_ms['total']:.2f} ms")
    for n in result.notes:
        out.print(f"  note       : {n}")
    if picture is not None:
        out.print(f"  picture    : {picture}")


def info_building(folder: Path, as_json: bool) -> None:
    """``info`` on a building folder."""
    from ..io.building import load_building

    building = load_building(folder)
    doc = building.describe()
    if as_json:
        out.print_json(json.dumps(doc))
        return
    out.print(f"[bold]{folder}[/bold]: building {building.name!r}, {len(building.floors)} floor(s), "
              f"{len(building.connectors)} connector(s)")
    for f in doc["floors"]:
        out.print(f"  floor {f['name']:<6} elevation {f['elevation_m']:6.2f} m  {f['rooms']:3d} rooms "
                  f"{f['doors']:3d} doors {f['objects']:3d} objects  connectors: {', '.join(f['connectors']) or '-'}")
    for c in doc["connectors"]:
        stops = ", ".join(f"{s['floor']} ({s['room_name']} at {xy(s['x'], s['y'])})" for s in c["stops"])
        out.print(f"  {c['type']:<6} {c['name']}: {stops}")
    if building.warnings:
        out.print(f"[bold]warnings ({len(building.warnings)})[/bold]")
        for w in building.warnings:
            out.print(f"  - {w}")


def render_building_cmd(folder: Path, output: Path) -> None:
    """``render`` on a building folder: the overview at OUTPUT and one picture per floor beside it."""
    from ..exporters.building import floor_picture_path, render_building, render_floor
    from ..io.atomic import check_output_path
    from ..io.building import load_building

    check_output_path(output, "-o/--output")
    building = load_building(folder)
    render_building(building, output)
    out.print(f"wrote {output}")
    for f in building.floors:
        p = render_floor(building, f.name, floor_picture_path(output, f.name))
        out.print(f"wrote {p}")


__all__ = ["import_building_cmd", "info_building", "plan_building", "render_building_cmd"]
