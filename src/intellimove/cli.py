"""The ``intellimove`` command.

Every command turns library errors (:class:`IntelliMoveError`) into one line on stderr and
exit code 2; nothing here is imported by the library.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import click
from rich.console import Console
from rich.table import Table

from .core.errors import IntelliMoveError

out = Console(highlight=False, soft_wrap=True)
err = Console(stderr=True, highlight=False, soft_wrap=True)
PATH = click.Path(path_type=Path)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="intellimove")
def app() -> None:
    """Semantic robot navigation: build hierarchical semantic maps and plan on them."""


def _print_summary(smap, *, title: str) -> None:
    s = smap.summary()
    g = s["grid"]
    out.print(f"[bold]{title}[/bold]")
    out.print(f"  metric layer : {g['cols']} x {g['rows']} cells at {g['resolution']} m "
              f"({g['size_m'][0]} x {g['size_m'][1]} m, {g['free_area_m2']} m^2 free)")
    cats = ", ".join(f"{k} {v}" for k, v in s["categories"].items())
    out.print(f"  room layer   : {s['rooms']} rooms ({cats}); {s['doors']} doors")
    synthetic = sum(o.source == "synthetic" for o in smap.objects.values())
    tag = f", {synthetic} synthetic" if synthetic else ""
    out.print(f"  object layer : {s['objects']} objects in {len(s['object_labels'])} labels{tag}")
    kinds = ", ".join(f"{v} {k}" for k, v in sorted(s["edges"].items()))
    out.print(f"  graph        : {len(smap.node_ids())} nodes, {len(smap.edges)} edges ({kinds}); "
              f"weights in metres for a robot of radius {smap.robot_radius} m")


@app.command("import-floorplan")
@click.argument("floorplan", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Bundle directory to write.")
@click.option("--resolution", default=0.05, show_default=True, help="Cell size in metres.")
@click.option("--robot-radius", default=0.2, show_default=True, help="Robot radius (m) for graph weights.")
@click.option("--furnish", is_flag=True, help="Add synthetic furniture (marked synthetic).")
@click.option("--seed", default=0, show_default=True, help="Seed for the synthetic furniture.")
@click.option("--categorize/--no-categorize", default=True, show_default=True,
              help="Give rooms without a known category one from the categorizer.")
@click.option("--pixels-per-metre", type=float, help="R2V plans: scale to use instead of the estimate.")
def import_floorplan_cmd(floorplan: Path, output: Path, resolution: float, robot_radius: float,
                         furnish: bool, seed: int, categorize: bool, pixels_per_metre: float | None) -> None:
    """Convert FLOORPLAN (office/school XML, R2V text or a Matterport3D .house, told apart by
    content) into a bundle (map.yaml, map.pgm, rooms.png, semantic.json)."""
    from .importers.floorplan import FloorplanReport
    from .io.bundle import save_bundle
    from .pipeline import import_floorplan

    if not (resolution > 0):
        raise IntelliMoveError(f"--resolution must be > 0 metres, got {resolution}")
    t0 = time.perf_counter()
    smap, report = import_floorplan(floorplan, resolution=resolution, robot_radius=robot_radius,
                                    furnished=furnish, seed=seed, categorize=categorize,
                                    pixels_per_metre=pixels_per_metre)
    save_bundle(smap, output)
    dt = time.perf_counter() - t0
    _print_summary(smap, title=f"{floorplan.name} -> {output}/")
    if isinstance(report, FloorplanReport):  # XML plans and houses
        n_ok = sum(p.connected for p in report.portals)
        out.print(f"  portals      : {n_ok}/{len(report.portals)} connect their rooms in the grid")
        for p in report.portals:
            if not p.connected:
                names = " - ".join(smap.rooms[r].name if r in smap.rooms else f"room {r}" for r in p.rooms)
                out.print(f"    not connected: portal {p.portal_id} ({names})")
    else:
        prov = smap.provenance
        out.print(f"  scale        : {prov['pixels_per_metre']:.1f} px/m ({prov['scale_method']})")
        out.print(f"  doors        : {report.interior_doors} between rooms, {report.openings} open cuts, "
                  f"{report.exterior_doors} to the outside (closed), {report.unresolved_doors} unresolved")
        if report.labels_lost or report.unlabelled_rooms:
            out.print(f"  labels       : {report.labels_lost} lost, {report.unlabelled_rooms} closed regions "
                      "without a label")
    cat = smap.provenance.get("categorization")
    if cat is not None:
        out.print(f"  categorized  : {len(cat['changed'])} room(s) without a known category "
                  f"({cat['domain']} model)")
    if smap.warnings:
        out.print(f"  warnings     : {len(smap.warnings)} (see `intellimove info {output}`)")
    out.print(f"  done in {dt:.2f} s")


def _read_labels(path: Path | None) -> dict[int, str] | None:
    """``--labels FILE``: a JSON object ``{"5": "chair", ...}`` (semantic label id -> name)."""
    if path is None:
        return None
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise IntelliMoveError(f"{path}: --labels file does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise IntelliMoveError(f"{path}: --labels is not valid JSON ({e})") from e
    if not isinstance(doc, dict) or not all(isinstance(v, str) and v.strip() for v in doc.values()):
        raise IntelliMoveError(f'{path}: --labels must be a JSON object of label names, e.g. {{"5": "chair"}}')
    try:
        return {int(k): v for k, v in doc.items()}
    except ValueError:
        raise IntelliMoveError(f"{path}: --labels keys must be integer label ids") from None


@app.command("import-dsg")
@click.argument("graph", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Bundle directory to write.")
@click.option("--resolution", default=0.05, show_default=True, help="Cell size in metres.")
@click.option("--robot-radius", default=0.2, show_default=True, help="Robot radius (m) for graph weights.")
@click.option("--slice-height", default=0.5, show_default=True,
              help="Height (m) above the floor at which the places' free-space spheres are cut.")
@click.option("--floor-z", type=float, default=None, help="Floor height (m) in the graph's frame [default: estimated].")
@click.option("--labels", "labels_path", type=PATH, default=None,
              help='JSON {"<semantic_label>": "name"} for object labels the graph has no names for.')
@click.option("--categorize/--no-categorize", default=True, show_default=True,
              help="Give rooms without a known category one from the categorizer.")
def import_dsg_cmd(graph: Path, output: Path, resolution: float, robot_radius: float, slice_height: float,
                   floor_z: float | None, labels_path: Path | None, categorize: bool) -> None:
    """Convert a Hydra / Spark-DSG scene graph (JSON; .sparkdsg/.bson with the 'dsg' extra) into a bundle."""
    from .io.bundle import save_bundle
    from .pipeline import import_dsg

    if not (math.isfinite(resolution) and resolution > 0):
        raise IntelliMoveError(f"--resolution must be a finite number > 0 metres, got {resolution}")
    if not (math.isfinite(slice_height) and slice_height > 0):
        raise IntelliMoveError(f"--slice-height must be a finite number > 0 metres, got {slice_height}")
    if floor_z is not None and not math.isfinite(floor_z):
        raise IntelliMoveError(f"--floor-z must be a finite height in metres, got {floor_z}")
    t0 = time.perf_counter()
    smap, report = import_dsg(graph, resolution=resolution, robot_radius=robot_radius, slice_height=slice_height,
                              floor_z=floor_z, labels=_read_labels(labels_path), categorize=categorize)
    save_bundle(smap, output)
    _print_summary(smap, title=f"{graph.name} -> {output}/")
    out.print(f"  places       : {report.places_used}/{report.places_total} reach the slice at z = "
              f"{report.slice_z:.2f} m (floor {report.floor_z:.2f} m); place edges split by the raster: "
              f"{report.disconnected_edges}")
    out.print(f"  rooms from   : {'the graph' if report.rooms_from == 'graph' else 'segmenting the metric layer'}")
    if smap.warnings:
        out.print(f"  warnings     : {len(smap.warnings)} (see `intellimove info {output}`)")
    out.print(f"  done in {time.perf_counter() - t0:.2f} s")


@app.command("export-dsg")
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Spark-DSG JSON file to write.")
def export_dsg_cmd(bundle: Path, output: Path) -> None:
    """Write BUNDLE as a Spark-DSG scene graph (JSON, the encoding spark_dsg 1.1 saves)."""
    from .exporters.dsg import map_to_dsg
    from .io.bundle import load_bundle
    from .io.dsg import write_dsg_json

    if output.suffix.lower() != ".json":
        raise IntelliMoveError(f"{output}: the output must be a .json file (Spark-DSG's JSON encoding)")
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


@app.command("rank-rooms")
@click.argument("obj", metavar="OBJECT")
@click.option("--rooms", required=True, help='Comma-separated room categories, e.g. "kitchen,bathroom,bedroom".')
@click.option("--ranker", "ranker_name", type=click.Choice(["priors", "embedding", "llm"]), default="priors",
              show_default=True, help="Discovery backend (embedding needs [embed]; llm needs INTELLIMOVE_LLM_*).")
@click.option("--json", "as_json", is_flag=True, help='Print [{"room": ..., "score": ...}, ...].')
def rank_rooms(obj: str, rooms: str, ranker_name: str, as_json: bool) -> None:
    """Rank ROOMS by how likely they hold OBJECT, best first."""
    from .core.semantic_map import Room
    from .core.vocabulary import normalise_label
    from .places import make_ranker

    names = [n.strip() for n in rooms.split(",") if n.strip()]
    if not names:
        raise IntelliMoveError("--rooms names no room")
    if len(set(names)) != len(names):
        raise IntelliMoveError(f"--rooms names a room twice: {rooms!r}")
    if not obj.strip():
        raise IntelliMoveError("OBJECT is empty")
    room_list = [Room(i + 1, n, normalise_label(n) or n.lower(), (0.0, 0.0), 1.0) for i, n in enumerate(names)]
    ranker = make_ranker(ranker_name)
    if not ranker.knows(obj):
        raise IntelliMoveError(f"the {ranker_name} ranker knows nothing about {obj!r} "
                               "(no table, synonym or word of it is known; try --ranker embedding)")
    t0 = time.perf_counter()
    ranked = ranker.rank(obj, room_list)
    dt = (time.perf_counter() - t0) * 1000
    if as_json:
        out.print_json(json.dumps([{"room": names[r - 1], "score": round(s, 6)} for r, s in ranked]))
        return
    table = Table(title=f"where is a {obj}? ({ranker_name}, {dt:.2f} ms)", show_edge=False, pad_edge=False)
    table.add_column("room")
    table.add_column("score", justify="right")
    for r, s in ranked:
        table.add_row(names[r - 1], f"{s:.3f}")
    out.print(table)
    note = getattr(ranker, "last_error", None)
    if note:
        err.print(f"intellimove: note: llm failed ({note}); scores are the offline ranker's", markup=False)


@app.command()
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, help="Bundle to write (default: BUNDLE itself, replaced atomically).")
@click.option("--all", "all_rooms", is_flag=True, help="Re-score every room, not just those of category 'room'.")
@click.option("--domain", type=click.Choice(["residential", "office"]),
              help="Model to use (default: from the bundle's building type).")
def categorize(bundle: Path, output: Path | None, all_rooms: bool, domain: str | None) -> None:
    """Fill in (or with --all re-score) the room categories of BUNDLE."""
    from .io.bundle import load_bundle, save_bundle
    from .places import categorize_rooms

    smap = load_bundle(bundle)
    new = categorize_rooms(smap, domain=domain, all_rooms=all_rooms)
    save_bundle(new, output or bundle)
    probs = new.provenance["categorization"]["rooms"]
    table = Table(title=f"{bundle} ({new.provenance['categorization']['domain']} model)", show_edge=False,
                  pad_edge=False)
    for col in ("id", "name", "was", "category", "p", "next best"):
        table.add_column(col, justify="right" if col in ("id", "p") else "left")
    for rid, r in new.rooms.items():
        ps = list(probs[str(rid)].items())
        runner = f"{ps[1][0]} {ps[1][1]:.2f}" if len(ps) > 1 else ""
        table.add_row(str(rid), r.name, smap.rooms[rid].category, r.category,
                      f"{probs[str(rid)].get(r.category, 0.0):.2f}", runner)
    out.print(table)
    changed = new.provenance["categorization"]["changed"]
    out.print(f"{len(changed)} room(s) changed category; wrote {output or bundle}/")


@app.command()
@click.argument("bundle", type=PATH)
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def info(bundle: Path, as_json: bool) -> None:
    """Layers, counts, categories, connectivity and warnings of BUNDLE."""
    import rustworkx as rx

    from .io.bundle import load_bundle

    smap = load_bundle(bundle)
    rooms_graph = rx.PyGraph()
    idx = {rid: rooms_graph.add_node(rid) for rid in smap.rooms}
    for a, b, _ in smap.room_connectivity():
        rooms_graph.add_edge(idx[a], idx[b], None)
    parts = sorted((sorted(rooms_graph[i] for i in comp) for comp in rx.connected_components(rooms_graph)),
                   key=len, reverse=True)
    isolated = [smap.rooms[p[0]].name for p in parts if len(p) == 1]
    summary = smap.summary()
    summary["connectivity"] = {
        "room_pairs_with_doors": len(smap.room_connectivity()),
        "components": len(parts),
        "largest_component_rooms": len(parts[0]) if parts else 0,
        "isolated_rooms": isolated,
    }
    summary["warnings"] = smap.warnings
    summary["provenance"] = smap.provenance
    if as_json:
        out.print_json(json.dumps(summary))
        return
    _print_summary(smap, title=str(bundle))
    c = summary["connectivity"]
    out.print(f"  connectivity : {c['room_pairs_with_doors']} room pairs joined by doors; "
              f"{c['components']} connected part(s), largest {c['largest_component_rooms']} rooms")
    if isolated:
        out.print(f"                 isolated rooms: {', '.join(isolated)}")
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


@app.command()
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="PNG file to write.")
@click.option("--objects/--no-objects", default=True, show_default=True, help="Draw objects.")
@click.option("--graph/--no-graph", default=True, show_default=True, help="Draw the room graph.")
def render(bundle: Path, output: Path, objects: bool, graph: bool) -> None:
    """Draw BUNDLE: grid, rooms by category, doors, objects and the room graph."""
    from .exporters.render import render_map
    from .io.bundle import load_bundle

    smap = load_bundle(bundle)
    render_map(smap, output, title=bundle.name, show_objects=objects, show_graph=graph)
    out.print(f"wrote {output}")


def _node_name(smap, node: str) -> str:
    kind, key = node.split(":", 1)
    if kind == "room":
        return smap.rooms[int(key)].name
    if kind == "door":
        door = smap.doors[int(key)]
        a, b = (smap.rooms[r].name for r in door.rooms)
        return f"{'opening' if door.kind.value == 'opening' else 'door'} {key} ({a} | {b})"
    return key


def _print_plan(smap, plan, *, indent: str = "  ") -> None:
    unit = plan.objective["unit"]
    out.print(f"{indent}mode         : {plan.mode} ({plan.goal.kind}, {len(plan.goal.nodes)} candidate(s))")
    out.print(f"{indent}semantic path: {' -> '.join(_node_name(smap, n) for n in plan.semantic_path)}")
    to_centre = " (counted on to the object's centre)" if plan.target.startswith("object:") else ""
    out.print(f"{indent}metric path  : {len(plan.waypoints)} waypoints, {plan.cost:.2f} m; optimised "
              f"{plan.objective['kind']} = {plan.objective['value']:.2f} {unit}{to_centre}")
    if plan.ranked_rooms:
        top = ", ".join(f"{r.name} {r.score:.2f}" for r in plan.ranked_rooms[:5])
        out.print(f"{indent}ranked rooms : {top}")
        order = ", ".join(smap.rooms[r].name for r in plan.visiting_order[:8])
        out.print(f"{indent}visit order  : {order}")
    for note in plan.notes:
        out.print(f"{indent}note         : {note}")
    out.print(f"{indent}time         : {plan.timing_ms['total']:.2f} ms "
              f"(semantic search {plan.timing_ms['semantic']:.2f} ms)")


@app.command()
@click.argument("bundle", type=PATH)
@click.option("--from", "start", help='Start: anything a goal can name ("bookcase in office 1").')
@click.option("--from-xy", "start_xy", type=float, nargs=2, help="Start as map-frame X Y in metres.")
@click.option("--to", "goal", required=True, help='Goal: "desk in office 3", "kitchen", "microwave", ...')
@click.option("--avoid", multiple=True, help="Room name or category to avoid (repeatable).")
@click.option("--forbid", multiple=True, help="Room name or category never to cross (repeatable).")
@click.option("--closed-door", "closed", type=int, multiple=True, help="Door id to treat as closed (repeatable).")
@click.option("--cost", type=click.Choice(["distance", "time"]), default="distance", show_default=True)
@click.option("--robot-radius", type=float, help="Robot radius in metres (default: the bundle's).")
@click.option("--json", "as_json", is_flag=True, help="Print the plan as JSON.")
@click.option("--render", "picture", type=PATH, help="Also draw the plan over the map to this PNG.")
@click.option("--ranker", "ranker_name", type=click.Choice(["priors", "embedding", "llm", "furnishing"]),
              default="priors", show_default=True, help="Discovery ranker for objects the map lacks.")
@click.option("--ros-bag", "ros_bag", type=PATH, help="Also write map, plan, rooms, doors and objects as a ROS 2 bag "
              "folder (needs the 'ros' extra).")
def plan(bundle: Path, start: str | None, start_xy: tuple[float, float] | None, goal: str, avoid: tuple[str, ...],
         forbid: tuple[str, ...], closed: tuple[int, ...], cost: str, robot_radius: float | None, as_json: bool,
         picture: Path | None, ranker_name: str, ros_bag: Path | None) -> None:
    """Plan in BUNDLE from a start to a goal: semantic path and collision-free metric path."""
    from .io.bundle import load_bundle
    from .places.rankers import FurnishingRanker
    from .planning import SemanticPlanner

    if (start is None) == (not start_xy):
        raise click.UsageError("give exactly one of --from and --from-xy")
    if ros_bag is not None:  # before planning: no picture written for a bag that cannot be
        from .io.rosbag import import_rosbags

        if ros_bag.exists():
            raise IntelliMoveError(f"{ros_bag}: exists; --ros-bag writes a new ROS 2 bag folder")
        if not ros_bag.parent.is_dir():
            raise IntelliMoveError(f"{ros_bag}: folder {ros_bag.parent} does not exist (--ros-bag)")
        import_rosbags("--ros-bag")
    smap = load_bundle(bundle)
    if ranker_name == "furnishing":
        ranker = FurnishingRanker()
    else:
        from .places import make_ranker

        ranker = make_ranker(ranker_name)
    planner = SemanticPlanner(smap, robot_radius=robot_radius, ranker=ranker)
    costs = planner.cost_model(cost, avoid=avoid, forbid=forbid, closed_doors=closed)
    result = planner.plan(tuple(start_xy) if start_xy else start, goal, costs=costs)
    if picture:
        from .exporters.render import render_map

        render_map(smap, picture, title=f"{bundle.name}: {goal}", paths=[(result.waypoints, goal)])
    if ros_bag is not None:
        from .exporters.ros import write_ros_bag

        write_ros_bag(smap, ros_bag, waypoints=result.waypoints)
    if as_json:
        out.print_json(json.dumps({**result.to_json(), "build_s": round(planner.build_seconds, 3)}))
        return
    out.print(f"[bold]{start or tuple(start_xy)} -> {goal}[/bold] (planner built in {planner.build_seconds:.2f} s)")
    _print_plan(smap, result)
    if planner.closed_by_radius:
        out.print(f"  note         : doors too narrow for radius {planner.robot_radius} m: "
                  f"{', '.join(_node_name(smap, f'door:{d}') for d in planner.closed_by_radius)}")
    if picture:
        out.print(f"  picture      : {picture}")
    if ros_bag is not None:
        out.print(f"  ROS 2 bag    : {ros_bag} (/map, /plan, /rooms, /doors, /objects)")


@app.command("export-ros")
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="ROS 2 bag folder to write (must not exist).")
def export_ros(bundle: Path, output: Path) -> None:
    """Write BUNDLE as a ROS 2 bag: /map (OccupancyGrid), /rooms, /doors, /objects (MarkerArray)."""
    from .exporters.ros import write_ros_bag
    from .io.bundle import load_bundle

    smap = load_bundle(bundle)
    counts = write_ros_bag(smap, output)
    out.print(f"[bold]{bundle} -> {output}/[/bold] (ROS 2 bag, sqlite3)")
    out.print(f"  topics       : {', '.join(counts)}; {len(smap.rooms)} room, {len(smap.doors)} door and "
              f"{len(smap.objects)} object markers")


@app.command()
@click.option("-o", "--output", type=PATH, default=Path("intellimove-demo"), show_default=True,
              help="Folder for the demo's files.")
def demo(output: Path) -> None:
    """Import and furnish the bundled example office, plan one plan of each mode, draw it all."""
    from .exporters.render import render_map
    from .io.bundle import save_bundle
    from .pipeline import example_office_path, import_floorplan
    from .planning import SemanticPlanner

    t0 = time.perf_counter()
    smap, raster = import_floorplan(example_office_path(), furnished=True, seed=0)
    bundle = output / "example_office"
    save_bundle(smap, bundle)
    t1 = time.perf_counter()
    _print_summary(smap, title=f"IntelliMove demo: the example office -> {bundle}/")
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
        _print_plan(smap, result, indent="    ")
        paths.append((result.waypoints, f"{goal} ({result.mode})"))
    picture = render_map(smap, output / "example_office.png", title="example office (synthetic furniture)",
                         paths=paths)
    out.print(f"  picture      : {picture}")


# --- objects: simulated detections and object mapping ----------------------------------------
def _progress():
    """A progress bar on stderr, shown only on a terminal."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=err, transient=True, disable=not err.is_terminal)


def _xy(x: float, y: float) -> str:
    return f"({x:.2f}, {y:.2f})"


def _room_name(smap, room: int | None) -> str:
    return smap.rooms[room].name if room in smap.rooms else "no room"


@app.command("simulate-detections")
@click.argument("bundle", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Detections file (JSON Lines) to write.")
@click.option("--fov", default=90.0, show_default=True, help="Camera field of view in degrees.")
@click.option("--range", "max_range", default=4.0, show_default=True, help="Camera range in metres.")
@click.option("--min-range", default=0.3, show_default=True, help="Closest detectable distance in metres.")
@click.option("--noise", default=0.1, show_default=True, help="Position noise, standard deviation per axis (m).")
@click.option("--miss", default=0.1, show_default=True, help="Probability that an object in view is missed.")
@click.option("--false-positives", default=0.05, show_default=True,
              help="False positives per frame, per object in view (at least one object's worth).")
@click.option("--confusion", default=0.0, show_default=True, help="Probability of a similar but wrong label.")
@click.option("--no-covariance", is_flag=True, help="Do not write a covariance with each detection.")
@click.option("--speed", default=0.5, show_default=True, help="Robot speed in m/s.")
@click.option("--rate", default=4.0, show_default=True, help="Camera frames per second.")
@click.option("--turn-rate", default=0.8, show_default=True, help="Turning speed in rad/s.")
@click.option("--no-look-around", is_flag=True, help="Do not turn a full circle at each room.")
@click.option("--passes", default=1, show_default=True, help="Tours of the building (back and forth).")
@click.option("--start", type=float, nargs=2, help="Start at map-frame X Y (m); default: the best-connected room.")
@click.option("--move", "n_move", default=0, show_default=True,
              help="Number of random objects to change part-way (some moved, some removed).")
@click.option("--move-at", default=0.5, show_default=True, help="When they change, as a fraction of the run.")
@click.option("--remove-share", default=0.5, show_default=True, help="Share of the --move objects removed.")
@click.option("--move-object", "move_ids", multiple=True, help="Object id to move part-way (repeatable).")
@click.option("--remove-object", "remove_ids", multiple=True, help="Object id to remove part-way (repeatable).")
@click.option("--frame", "position", type=click.Choice(["map", "sensor-xy", "sensor-polar"]), default="sensor-polar",
              show_default=True, help="How positions are written.")
@click.option("--seed", default=0, show_default=True, help="Seed of every random draw.")
@click.option("--truth", type=PATH, help="Also write what really happened (JSON): route, changes, objects.")
def simulate_detections(bundle: Path, output: Path, fov: float, max_range: float, min_range: float, noise: float,
                        miss: float, false_positives: float, confusion: float, no_covariance: bool, speed: float,
                        rate: float, turn_rate: float, no_look_around: bool, passes: int,
                        start: tuple[float, float] | None, n_move: int, move_at: float, remove_share: float,
                        move_ids: tuple[str, ...], remove_ids: tuple[str, ...], position: str, seed: int,
                        truth: Path | None) -> None:
    """Drive a simulated robot through BUNDLE and write what its camera detects (BUNDLE's objects
    are the truth) to a detections file."""
    from .evaluation.detections import CameraModel, Changes, NoiseModel, RouteModel, simulate
    from .io.atomic import atomic_file
    from .io.bundle import load_bundle
    from .io.detections import write_detections
    from .planning import SemanticPlanner

    smap = load_bundle(bundle)
    camera = CameraModel(math.radians(fov), max_range, min_range)
    noise_model = NoiseModel(noise, miss, false_positives, confusion, report_covariance=not no_covariance)
    route = RouteModel(speed, rate, turn_rate, not no_look_around, passes, tuple(start) if start else None)
    changes = Changes(n_move, move_at, remove_share, tuple(move_ids), tuple(remove_ids))
    for f in (output, truth):
        if f is not None and not f.parent.is_dir():
            raise IntelliMoveError(f"{f}: folder {f.parent} does not exist")
    t0 = time.perf_counter()
    planner = SemanticPlanner(smap)
    with _progress() as bar:
        task = bar.add_task("simulating", total=None)
        sim = simulate(smap, camera=camera, noise=noise_model, route=route, changes=changes, seed=seed,
                       planner=planner, progress=lambda done, total: bar.update(task, completed=done, total=total))
    settings = {**sim.settings, "bundle": str(bundle)}
    n_lines = write_detections(output, sim.frames, position=position, header={"source": "intellimove "
                                                                                         "simulate-detections",
                                                                                "settings": settings})
    n_true = sum(len(v) for v in sim.visible)
    out.print(f"[bold]{bundle} -> {output}[/bold] ({n_lines} lines, in {time.perf_counter() - t0:.1f} s)")
    out.print(f"  route        : {len(sim.rooms_visited)} rooms, {passes} pass(es), {len(sim.frames)} frames "
              f"({sim.frames[-1].time:.0f} s at {rate:g} Hz)")
    if sim.rooms_skipped:
        out.print(f"  not reached  : {', '.join(_room_name(smap, r) for r in sim.rooms_skipped)}")
    out.print(f"  detections   : {sim.n_detections} ({n_true} objects in view over all frames; noise {noise} m, "
              f"miss {miss:.0%}, false positives {false_positives:.0%}, confusion {confusion:.0%}, seed {seed})")
    for c in sim.changes:
        where = (f"moved to {_room_name(smap, c.room_to)} {_xy(*c.target)}" if c.target is not None else "removed")
        out.print(f"  change       : frame {c.frame} ({c.time:.0f} s): {c.id} in {_room_name(smap, c.room_from)} "
                  f"{_xy(*c.origin)} {where}")
    if truth is not None:
        doc = {"format": "intellimove-simulation-truth", "version": 1, "detections": str(output),
               "settings": settings, "rooms_visited": sim.rooms_visited, "rooms_skipped": sim.rooms_skipped,
               "changes": [{"frame": c.frame, "time": c.time, "id": c.id, "label": c.label, "from": list(c.origin),
                            "to": None if c.target is None else list(c.target), "room_from": c.room_from,
                            "room_to": c.room_to} for c in sim.changes],
               "objects_after": [{"id": o.id, "label": o.label, "x": o.x, "y": o.y, "room": o.room}
                                 for o in sim.truth_after.values()]}
        with atomic_file(truth, "w") as handle:
            json.dump(doc, handle, indent=1)
        out.print(f"  truth        : {truth}")


@app.command("map-objects")
@click.argument("bundle", type=PATH)
@click.argument("detections", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Bundle directory to write.")
@click.option("--fresh", is_flag=True, help="Ignore BUNDLE's objects: map the object layer from scratch.")
@click.option("--skip-invalid", is_flag=True, help="Skip malformed lines (each is reported) instead of stopping.")
@click.option("--p-detect", default=0.9, show_default=True, help="Probability that the detector sees an object "
              "in view.")
@click.option("--min-hits", default=3, show_default=True, help="Detections before an instance is confirmed (>= 2).")
@click.option("--default-sigma", default=0.15, show_default=True,
              help="Position std (m) for detections without covariance.")
@click.option("--min-confidence", default=0.0, show_default=True, help="Ignore detections below this confidence.")
@click.option("--list", "listed", default=12, show_default=True, help="How many changes of each kind to list.")
def map_objects(bundle: Path, detections: Path, output: Path, fresh: bool, skip_invalid: bool, p_detect: float,
                min_hits: int, default_sigma: float, min_confidence: float, listed: int) -> None:
    """Fuse DETECTIONS (JSON Lines) into BUNDLE's object layer and write the result to a new bundle,
    printing what was added, merged, moved and removed."""

    from .core.errors import DetectionFormatError
    from .graph import build_graph
    from .io.bundle import load_bundle, save_bundle
    from .io.detections import read_detections
    from .objects.existence import ExistenceModel
    from .objects.mapper import MapperConfig, ObjectMapper, summarise

    smap = load_bundle(bundle)
    config = MapperConfig(default_sigma=default_sigma, min_confidence=min_confidence,
                          existence=ExistenceModel(p_detect=p_detect, min_hits=min_hits))
    size = detections.stat().st_size if detections.is_file() else 0
    t0 = time.perf_counter()
    with _progress() as bar:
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
        before = dict(smap.objects)
        mapper = ObjectMapper(smap, config=config, keep_objects=not fresh)
        task = bar.add_task("mapping", total=len(log.frames))
        events = mapper.run(log.frames, progress=lambda n: bar.update(task, completed=n) if n % 100 == 0 else None)
        t2 = time.perf_counter()
    after = dict(smap.objects)
    mapped = build_graph(smap)
    mapped.provenance = {**mapped.provenance, "objects": {
        "mapped_from": str(detections), "frames": len(log.frames), "detections": log.n_detections,
        "skipped_lines": [e.line for e in log.skipped], "fresh": fresh,
        "config": {"p_detect": p_detect, "min_hits": min_hits, "default_sigma": default_sigma,
                   "min_confidence": min_confidence}}}
    save_bundle(mapped, output)
    changes = summarise({} if fresh else before, after, events)
    out.print(f"[bold]{bundle} + {detections} -> {output}/[/bold]")
    out.print(f"  read         : {log.lines} lines, {len(log.frames)} frames, {log.n_detections} detections "
              f"in {t1 - t0:.2f} s")
    if log.skipped:
        out.print(f"  skipped      : {len(log.skipped)} malformed line(s):")
        for e in log.skipped[:listed]:
            out.print(f"    {detections}:{e.line}: {e.message}", markup=False)
        if len(log.skipped) > listed:
            out.print(f"    ... and {len(log.skipped) - listed} more")
    rate = log.n_detections / (t2 - t1) if t2 > t1 else float("inf")
    out.print(f"  mapped       : {len(after)} objects in {t2 - t1:.2f} s ({rate:,.0f} detections/s); "
              f"{len(changes['added'])} added, {len(changes['merged'])} merged, {len(changes['moved'])} moved, "
              f"{len(changes['removed'])} removed, {len(changes['updated'])} re-observed, "
              f"{len(changes['unchanged'])} not seen")
    s = mapper.stats
    out.print(f"  detections   : {s['associated']} fused into instances, {s['started']} started a candidate, "
              f"{s['ignored']} below --min-confidence; {s['misses']} expected sightings missed")
    kinds = [e.kind.value for e in events]
    out.print("  during run   : " + ", ".join(f"{kinds.count(k)} {k}" for k in ("added", "moved", "removed", "merged"))
              + " (events as they happened; the lines above compare the result with the input)")

    def listing(title: str, rows: list[str]) -> None:
        for i, row in enumerate(rows[:listed]):
            out.print(f"  {title if i == 0 else '':13s}: {row}", markup=False)
        if len(rows) > listed:
            out.print(f"  {'':13s}  ... and {len(rows) - listed} more")

    listing("added", [f"{o.id} ({o.label}) in {_room_name(smap, o.room)} {_xy(o.x, o.y)}, "
                     f"{sum(n for _, n in o.label_counts)} detections" for o in (after[i] for i in changes["added"])])
    listing("merged", [f"{kept} <- {gone} (one object seen as two)" for kept, gone in changes["merged"]])
    listing("moved", [f"{oid} ({b.label}) {_room_name(smap, a.room)} {_xy(a.x, a.y)} -> {_room_name(smap, b.room)} "
                     f"{_xy(b.x, b.y)}, {math.hypot(b.x - a.x, b.y - a.y):.2f} m" for oid, a, b in changes["moved"]])
    listing("removed", [f"{oid} ({before[oid].label}) in {_room_name(smap, before[oid].room)} "
                       f"{_xy(before[oid].x, before[oid].y)}: expected in view, not seen"
                       for oid in changes["removed"]])
    if changes["updated"]:
        shifts = sorted(math.hypot(after[i].x - before[i].x, after[i].y - before[i].y) for i in changes["updated"])
        out.print(f"  re-observed  : {len(shifts)} objects, position shift median {shifts[len(shifts) // 2]:.3f} m, "
                  f"max {shifts[-1]:.3f} m")




#: The room segmentation methods of ``intellimove.rooms.METHODS``, default first; spelled out
#: here so that the CLI starts without importing OpenCV (a test keeps the two in step).
ROOM_METHODS = ("constriction", "morphological", "distance", "voronoi")


def _method_option(f):
    return click.option("--method", type=click.Choice(ROOM_METHODS), default=ROOM_METHODS[0], show_default=True,
                        help="Room segmentation method (see docs/rooms.md).")(f)


@app.command()
@click.argument("map_path", metavar="MAP", type=PATH)
@_method_option
@click.option("-o", "--output", type=PATH, required=True, help="16-bit PNG of room ids to write.")
@click.option("--resolution", type=float, default=None,
              help="Metres per pixel; required when MAP is an image rather than a map.yaml.")
def segment(map_path: Path, method: str, output: Path, resolution: float | None) -> None:
    """Segment MAP (map.yaml, or an image: grey >= 250 free) into rooms: one id per room, 0 = none."""
    from PIL import Image

    from .io.atomic import atomic_file
    from .io.image_map import load_image_map
    from .io.mapserver import load_map
    from .rooms import segment_rooms

    if output.suffix.lower() != ".png":
        raise IntelliMoveError(f"{output}: the output must be a .png file (16-bit room ids)")
    if map_path.suffix.lower() in (".yaml", ".yml"):
        if resolution is not None:
            raise IntelliMoveError(f"{map_path}: --resolution is for images only; a map.yaml gives its own")
        grid = load_map(map_path)
    else:
        if resolution is None:
            raise IntelliMoveError(f"{map_path}: an image needs --resolution (metres per pixel)")
        grid = load_image_map(map_path, resolution)
    seg = segment_rooms(grid, method)
    if not output.parent.is_dir():
        raise IntelliMoveError(f"{output}: folder {output.parent} does not exist")
    with atomic_file(output) as handle:
        Image.fromarray(seg.labels).save(handle, format="PNG")
    area = float(grid.free.sum()) * grid.resolution ** 2
    out.print(f"{map_path.name}: {seg.n_rooms} rooms, {len(seg.doors)} doors in {area:.0f} m^2 of free space "
              f"({method}, {seg.seconds:.2f} s) -> {output}")


@app.command()
@click.argument("source", metavar="MAP.yaml|RECORDING", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="Bundle directory to write.")
@_method_option
@click.option("--robot-radius", default=0.2, show_default=True, help="Robot radius (m) for graph weights.")
@click.option("--resolution", default=0.05, show_default=True,
              help="Grid cell size (m) when SOURCE is a recording.")
def build(source: Path, output: Path, method: str, robot_radius: float, resolution: float) -> None:
    """Turn a bare SLAM map (map_server MAP.yaml) or a RECORDING (CARMEN log, ROS bag: SLAM
    first) into a bundle: rooms, doors and graph."""
    from .io.bundle import save_bundle
    from .pipeline import build_from_grid, build_from_map

    if not (robot_radius >= 0):
        raise IntelliMoveError(f"--robot-radius must be >= 0 metres, got {robot_radius}")
    t0 = time.perf_counter()
    if source.suffix.lower() in (".yaml", ".yml"):
        smap = build_from_map(source, method=method, robot_radius=robot_radius)
    else:
        from dataclasses import asdict

        from .io.recording import read_recording
        from .slam.occupancy import OccupancyConfig
        from .slam.slam import SlamConfig

        if not (resolution > 0):
            raise IntelliMoveError(f"--resolution must be > 0 metres, got {resolution}")
        _need_gtsam()
        rec = read_recording(source)
        config = SlamConfig()
        result = _map_with_progress(rec, config, OccupancyConfig(resolution=resolution, max_range=config.max_range))
        smap = build_from_grid(result.grid, method=method, robot_radius=robot_radius,
                               provenance={"source": str(source), "slam": asdict(result.stats)})
        out.print(f"  slam         : {result.stats.scans} scans, "
                  f"{result.stats.loop_closures + result.stats.refine_closures} loop closures, {result.seconds:.1f} s")
    save_bundle(smap, output)
    _print_summary(smap, title=f"{source.name} -> {output}/ ({method})")
    if smap.warnings:
        out.print(f"  warnings     : {len(smap.warnings)} (see `intellimove info {output}`)")
    out.print(f"  done in {time.perf_counter() - t0:.2f} s")


@app.command()
@click.argument("recording", type=PATH)
@click.option("-o", "--output", type=PATH, required=True, help="map_server YAML to write (image written next to it).")
@click.option("--trajectory", "trajectory_path", type=PATH, default=None,
              help="Trajectory file (timestamp x y theta per scan) [default: <output>_trajectory.txt].")
@click.option("--picture", type=PATH, default=None, help="Also draw the map and trajectory to this PNG.")
@click.option("--resolution", default=0.05, show_default=True, help="Grid cell size in metres.")
@click.option("--max-range", default=30.0, show_default=True, help="Laser returns beyond this (m) are not used.")
@click.option("--loop-closure/--no-loop-closure", default=True, show_default=True,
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
    from .io.mapserver import save_map
    from .io.recording import read_recording
    from .io.trajectory import write_trajectory
    from .slam.occupancy import OccupancyConfig
    from .slam.slam import SlamConfig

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
    t0 = time.perf_counter()
    rec = read_recording(recording, scan_topic=scan_topic, odom_topic=odom_topic, base_frame=base_frame)
    config = SlamConfig(max_range=max_range, loop_closure=loop_closure)
    occ = OccupancyConfig(resolution=resolution, max_range=max_range)
    result = _map_with_progress(rec, config, occ, trinary=not probabilities)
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
        from .exporters.render import render_occupancy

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
    from .core.errors import MissingExtraError
    from .slam.pose_graph import gtsam_available

    if not gtsam_available():
        raise MissingExtraError("loop closure needs GTSAM: install the 'slam' extra (pip install 'intellimove[slam]'), "
                                "or run with --no-loop-closure for scan matching alone")


def _map_with_progress(rec, config, occupancy, *, trinary: bool = True):
    """:func:`intellimove.pipeline.map_recording` with a progress bar on stderr."""
    from .pipeline import map_recording

    names = {"scans": "matching scans, closing loops", "refine": "refining loop closures",
             "grid": "ray casting the grid"}
    with _progress() as bar:
        tasks: dict[str, int] = {}

        def progress(stage: str, done: int, total: int) -> None:
            if stage not in tasks:
                tasks[stage] = bar.add_task(names.get(stage, stage), total=total)
            bar.update(tasks[stage], completed=done, total=total)

        return map_recording(rec, config=config, occupancy=occupancy, trinary=trinary, progress=progress)


def main() -> None:
    """Entry point: run the app, turning IntelliMove errors into one line and exit code 2."""
    try:
        code = app(standalone_mode=False)
    except IntelliMoveError as e:
        err.print(f"intellimove: error: {e}", markup=False)
        sys.exit(2)
    except click.ClickException as e:
        e.show()
        sys.exit(e.exit_code)
    except click.exceptions.Abort:
        err.print("intellimove: aborted", markup=False)
        sys.exit(130)
    except KeyboardInterrupt:
        sys.exit(130)
    except Exception as e:  # a bug: one line unless asked for the traceback
        if os.environ.get("INTELLIMOVE_DEBUG"):
            raise
        err.print(f"intellimove: internal error: {type(e).__name__}: {e} "
                  "(set INTELLIMOVE_DEBUG=1 for the traceback and please report it)", markup=False)
        sys.exit(1)
    sys.exit(code or 0)


if __name__ == "__main__":
    main()
