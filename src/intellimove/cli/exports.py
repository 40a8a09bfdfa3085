"""Verbs that write a bundle for other tools: ``export-dsg`` (Spark-DSG JSON), ``export-ros`` (ROS 2 bag),
``export-route-graph`` (Nav2 Route Server GeoJSON graphs)."""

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


@click.command("export-route-graph")
@click.argument("path", type=PATH)
@click.option("-o", "--output", type=PATH, required=True,
              help="A .geojson file for a bundle; for a building, a new (or empty) folder: <floor>.geojson per "
                   "floor and connectors.json.")
@click.option("--frame", default="map", show_default=True, help="The nodes' frame (properties.frame).")
def export_route_graph_cmd(path: Path, output: Path, frame: str) -> None:
    """Write the navigation graph of PATH (a bundle or a building folder) as the GeoJSON graph
    Nav2's Route Server loads: room anchors, door crossings and lift/stairs stops as nodes,
    directed edges weighted by the planner's geodesic metres."""
    from ..exporters import route_graph as rg
    from ..io.atomic import check_output_path
    from ..io.building import is_building, load_building
    from ..io.bundle import load_bundle
    from ..planning.planner import SemanticPlanner

    if not frame.strip():
        raise IntelliMoveError("--frame must name a frame, got an empty string")
    if not is_building(path):
        if output.suffix.lower() not in (".geojson", ".json"):
            raise IntelliMoveError(f"{output}: the output must be a .geojson file (Nav2's GeoJSON graph)")
        check_output_path(output, "-o/--output")
        doc = rg.route_graph(SemanticPlanner(load_bundle(path)), name=path.name, frame=frame)
        rg.write_route_graph(doc, output)
        out.print(f"[bold]{path} -> {output}[/bold] (Nav2 route graph, frame {frame!r})")
        _print_route_graph("graph", doc)
        return
    check_output_path(output, "-o/--output", directory=True)
    if output.is_dir() and any(output.iterdir()):
        raise IntelliMoveError(f"{output}: exists and is not empty; a building's route graphs are written to a new "
                               "(or empty) folder (-o/--output)")
    graphs, connectors = rg.building_route_graphs(load_building(path), frame=frame)
    rg.write_building_route_graphs(graphs, connectors, output)
    out.print(f"[bold]{path} -> {output}/[/bold] (Nav2 route graphs, frame {frame!r}; "
              f"{len(connectors['connectors'])} connector(s) in {rg.CONNECTORS_FILE})")
    for name, doc in graphs.items():
        _print_route_graph(name, doc)


def _print_route_graph(title: str, doc: dict) -> None:
    metas = [f["properties"]["metadata"] for f in doc["features"] if f["geometry"]["type"] == "Point"]
    crossings = [m["door"] for m in metas if "door" in m]
    left = doc["intellimove"]["doors_left_out"]
    out.print(f"  {title:<13}: {len(metas)} nodes ({sum('category' in m for m in metas)} room anchors, "
              f"{len(crossings)} crossings of {len(set(crossings))} doors, {sum('connector' in m for m in metas)} "
              f"lift/stairs stops); {len(doc['features']) - len(metas)} directed edges")
    if left["closed"] or left["too_narrow"]:
        out.print(f"  {'left out':<13}: closed doors {left['closed']}; too narrow for radius "
                  f"{doc['intellimove']['robot_radius']} m: {left['too_narrow']}")
