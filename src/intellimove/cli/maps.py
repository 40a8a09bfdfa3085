"""Verbs that look at a bundle: ``info`` (text or JSON), ``render`` (a picture)."""

from __future__ import annotations

import json
from pathlib import Path

import click
from rich.table import Table

from ._output import PATH, out, print_summary


@click.command("info")
@click.argument("bundle", type=PATH)
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def info(bundle: Path, as_json: bool) -> None:
    """Layers, counts, categories, connectivity and warnings of BUNDLE (or of each floor and
    connector of a building folder)."""
    from ..io.building import is_building
    from ..io.bundle import load_bundle

    if is_building(bundle):
        from .building import info_building

        info_building(bundle, as_json)
        return

    smap = load_bundle(bundle)
    summary = smap.describe()
    if as_json:
        out.print_json(json.dumps(summary))
        return
    print_summary(smap, title=str(bundle))
    c = summary["connectivity"]
    out.print(f"  connectivity : {c['room_pairs_with_doors']} room pairs joined by doors; "
              f"{c['components']} connected part(s), largest {c['largest_component_rooms']} rooms")
    if c["isolated_rooms"]:
        out.print(f"                 isolated rooms: {', '.join(c['isolated_rooms'])}")
    table = Table(title="rooms", show_edge=False, pad_edge=False)
    for col in ("id", "name", "category", "label", "area m^2", "doors", "objects"):
        table.add_column(col, justify="right" if col in ("id", "area m^2", "doors", "objects") else "left")
    for r in smap.rooms.values():
        table.add_row(str(r.id), r.name, r.category, r.label, f"{r.area:.1f}",
                      str(len(smap.doors_of(r.id))), str(len(smap.objects_in(r.id))))
    out.print(table)
    if smap.warnings:
        out.print(f"[bold]warnings ({len(smap.warnings)})[/bold]")
        for w in smap.warnings:
            out.print(f"  - {w}")


@click.command("render")
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="PNG file to write.")
@click.option("--objects/--no-objects", default=True, show_default=True, help="Draw objects.")
@click.option("--graph/--no-graph", default=True, show_default=True, help="Draw the room graph.")
def render(bundle: Path, output: Path, objects: bool, graph: bool) -> None:
    """Draw BUNDLE: grid, rooms by category, doors, objects and the room graph. A building
    folder: the floors side by side with their lifts and stairs, and one picture per floor."""
    from ..exporters.render import render_map
    from ..io.atomic import check_output_path
    from ..io.building import is_building
    from ..io.bundle import load_bundle

    if is_building(bundle):
        from .building import render_building_cmd

        render_building_cmd(bundle, output)
        return

    check_output_path(output, "-o/--output")
    smap = load_bundle(bundle)
    render_map(smap, output, title=bundle.name, show_objects=objects, show_graph=graph)
    out.print(f"wrote {output}")
