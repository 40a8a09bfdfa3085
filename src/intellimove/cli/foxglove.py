"""``export-mcap``: a bundle or a building (and a plan) as an MCAP recording for Foxglove."""

from __future__ import annotations

from pathlib import Path

import click

from ..core.errors import IntelliMoveError
from ._output import PATH, out


@click.command("export-mcap")
@click.argument("path", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="MCAP file to write.")
@click.option("--plan", "goal", help="Also record a plan to this goal (needs --from or --from-xy).")
@click.option("--from", "start", help="The plan's start: anything a goal names.")
@click.option("--from-xy", "start_xy", nargs=2, type=float, help="The plan's start: a map-frame point (m).")
@click.option("--from-floor", "start_floor", help="Building: the floor the start is on.")
def export_mcap(path: Path, output: Path, goal: str | None, start: str | None, start_xy: tuple[float, float] | None,
                start_floor: str | None) -> None:
    """Write PATH (a bundle or a building folder) as MCAP with Foxglove's schemas: the grid and
    costmap, rooms, doors, objects, lifts and stairs, the floors' frames, and a plan if asked."""
    from ..exporters.foxglove import write_mcap
    from ..io.atomic import check_output_path
    from ..io.building import is_building, load_building
    from ..io.bundle import load_bundle

    check_output_path(output, "-o/--output")
    if goal is None and (start or start_xy or start_floor):
        raise IntelliMoveError("--from, --from-xy and --from-floor go with --plan GOAL")
    if goal is not None and (start is None) == (not start_xy):
        raise IntelliMoveError("--plan needs exactly one of --from and --from-xy")
    origin: tuple[float, float] | str | None = start_xy if start_xy else start
    name = path.resolve().name
    plan = None
    if is_building(path):
        from ..planning.building import BuildingPlanner

        building = load_building(path)
        if goal is not None and origin is not None:
            if start_xy and start_floor is None:
                raise IntelliMoveError(f"{path}: --from-xy on a building needs --from-floor (floors: "
                                       f"{', '.join(f.name for f in building.floors)})")
            plan = BuildingPlanner(building).plan(start_floor, origin, goal).to_json()
        write_mcap(output, name, building=building, plan=plan)
        what = f"building {name!r}: {len(building.floors)} floor(s)"
    else:
        if start_floor is not None:
            raise IntelliMoveError(f"{path}: --from-floor is for a building folder")
        smap = load_bundle(path)
        if goal is not None and origin is not None:
            from ..planning import SemanticPlanner

            plan = SemanticPlanner(smap).plan(origin, goal).to_json()
        write_mcap(output, name, smap=smap, plan=plan)
        what = f"{len(smap.rooms)} rooms, {len(smap.doors)} doors, {len(smap.objects)} objects"
    out.print(f"wrote {output} ({what}{', a plan to ' + repr(goal) if plan else ''})")
