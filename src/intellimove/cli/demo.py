"""The ``demo`` verb: the bundled example office, furnished, with one plan of each mode."""

from __future__ import annotations

import time
from pathlib import Path

import click

from ._output import PATH, out, print_plan, print_summary


@click.command("demo")
@click.option("-o", "--output", type=PATH, default=Path("intellimove-demo"), show_default=True,
              help="Folder for the demo's files.")
def demo(output: Path) -> None:
    """Import and furnish the bundled example office, plan one plan of each mode, draw it all."""
    from ..exporters.render import render_map
    from ..importers.floorplan import FloorplanReport
    from ..io.atomic import check_output_path
    from ..io.bundle import check_bundle_path, save_bundle
    from ..pipeline import example_office_path, import_floorplan
    from ..planning import SemanticPlanner

    check_output_path(output, "-o/--output", directory=True, make_parents=True)
    check_bundle_path(output / "example_office")
    check_output_path(output / "example_office.png", "the demo picture", make_parents=True)
    t0 = time.perf_counter()
    smap, raster = import_floorplan(example_office_path(), furnished=True, seed=0)
    assert isinstance(raster, FloorplanReport)  # the example office is a floor-plan XML
    bundle = output / "example_office"
    save_bundle(smap, bundle)
    t1 = time.perf_counter()
    print_summary(smap, title=f"IntelliMove demo: the example office -> {bundle}/")
    n_ok = sum(p.connected for p in raster.portals)
    out.print(f"  portals      : {n_ok}/{len(raster.portals)} connect their rooms in the grid")
    out.print(f"  import + furnish + graph + save: {t1 - t0:.2f} s")
    planner = SemanticPlanner(smap)
    out.print(f"  planner      : built in {planner.build_seconds:.2f} s")
    # discovery needs an object the map lacks: the robot has not seen the microwave yet
    for obj in [o for o in smap.objects.values() if o.label == "microwave"]:
        planner.remove_object(obj.id)
    start = planner.resolve("bookcase in office 1").nodes[0]  # one bookcase, the same start for every plan
    paths = []
    for goal in ("desk in office 3", "toilet", "microwave"):
        result = planner.plan(start, goal)
        out.print(f"[bold]plan: {start.removeprefix('object:')} in office 1 -> {goal}[/bold]")
        print_plan(smap, result, indent="    ")
        paths.append((result.waypoints, f"{goal} ({result.mode})"))
    picture = render_map(smap, output / "example_office.png", title="example office (synthetic furniture)",
                         paths=paths)
    out.print(f"  picture      : {picture}")
