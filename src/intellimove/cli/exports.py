"""Verbs that write a bundle for other tools: ``export-dsg`` (Spark-DSG JSON), ``export-ros`` (ROS 2 bag)."""

from __future__ import annotations

from pathlib import Path

import click

from ..core.errors import IntelliMoveError
from ._output import PATH, out


@click.command("export-dsg")
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Spark-DSG JSON file to write.")
def export_dsg_cmd(bundle: Path, output: Path) -> None:
    """Write BUNDLE as a Spark-DSG scene graph (JSON, the encoding spark_dsg 1.1 saves)."""
    from ..exporters.dsg import map_to_dsg
    from ..io.atomic import check_output_path
    from ..io.bundle import load_bundle
    from ..io.dsg import write_dsg_json

    if output.suffix.lower() != ".json":
        raise IntelliMoveError(f"{output}: the output must be a .json file (Spark-DSG's JSON encoding)")
    check_output_path(output, "-o/--output")
    smap = load_bundle(bundle)
    doc = map_to_dsg(smap)
    write_dsg_json(doc, output)
    layers: dict[int, int] = {}
    for n in doc["nodes"]:
        layers[n["layer"]] = layers.get(n["layer"], 0) + 1
    doors = sum(1 for n in doc["nodes"] if n["attributes"]["name"].startswith("door:"))
    out.print(f"[bold]{bundle} -> {output}[/bold]")
    out.print(f"  nodes        : {len(doc['nodes'])} ({layers.get(4, 0)} rooms, {layers.get(3, 0)} places of "
              f"which {doors} doors, {layers.get(2, 0)} objects); {len(doc['edges'])} edges")


@click.command("export-ros")
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="ROS 2 bag folder to write (must not exist).")
def export_ros(bundle: Path, output: Path) -> None:
    """Write BUNDLE as a ROS 2 bag: /map (OccupancyGrid), /rooms, /doors, /objects (MarkerArray)."""
    from ..exporters.ros import write_ros_bag
    from ..io.atomic import check_output_path
    from ..io.bundle import load_bundle

    check_output_path(output, "-o/--output", directory=True)
    smap = load_bundle(bundle)
    counts = write_ros_bag(smap, output)
    out.print(f"[bold]{bundle} -> {output}/[/bold] (ROS 2 bag, sqlite3)")
    out.print(f"  topics       : {', '.join(counts)}; {len(smap.rooms)} room, {len(smap.doors)} door and "
              f"{len(smap.objects)} object markers")
