"""Verbs that import a floor plan or a scene graph into a bundle: ``import-floorplan``, ``import-dsg``."""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import click

from ..core.errors import IntelliMoveError
from ..core.grid import DEFAULT_RESOLUTION
from ..core.semantic_map import DEFAULT_ROBOT_RADIUS
from ..importers.dsg import DEFAULT_SLICE_HEIGHT
from ._output import PATH, out, print_summary


def bundle_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """``-o/--output`` (the bundle to write), ``--resolution`` and ``--robot-radius`` (metres)."""
    for option in reversed((
        click.option("-o", "--output", type=PATH, required=True, help="Bundle directory to write."),
        click.option("--resolution", default=DEFAULT_RESOLUTION, show_default=True, help="Cell size in metres."),
        click.option("--robot-radius", default=DEFAULT_ROBOT_RADIUS, show_default=True,
                     help="Robot radius (m) for graph weights."),
    )):
        command = option(command)
    return command


@click.command("import-floorplan")
@click.argument("floorplan", type=PATH)
@bundle_options
@click.option("--furnish", is_flag=True, help="Add synthetic furniture (marked synthetic).")
@click.option("--seed", default=0, show_default=True, help="Seed for the synthetic furniture.")
@click.option("--categorize/--no-categorize", default=True, show_default=True,
              help="Give rooms without a known category one from the categoriser.")
@click.option("--pixels-per-metre", type=float, help="R2V plans: scale to use instead of the estimate.")
def import_floorplan_cmd(floorplan: Path, output: Path, resolution: float, robot_radius: float,
                         furnish: bool, seed: int, categorize: bool, pixels_per_metre: float | None) -> None:
    """Convert FLOORPLAN (office/school XML, R2V text or a Matterport3D .house, told apart by
    content) into a bundle (map.yaml, map.pgm, rooms.png, semantic.json)."""
    from ..importers.floorplan import FloorplanReport
    from ..io.bundle import check_bundle_path, save_bundle
    from ..pipeline import import_floorplan

    check_bundle_path(output)
    if not (resolution > 0):
        raise IntelliMoveError(f"--resolution must be > 0 metres, got {resolution}")
    t0 = time.perf_counter()
    smap, report = import_floorplan(floorplan, resolution=resolution, robot_radius=robot_radius,
                                    furnished=furnish, seed=seed, categorize=categorize,
                                    pixels_per_metre=pixels_per_metre)
    save_bundle(smap, output)
    dt = time.perf_counter() - t0
    print_summary(smap, title=f"{floorplan.name} -> {output}/")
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
    cat = smap.provenance.get("categorisation")
    if cat is not None:
        out.print(f"  categorised  : {len(cat['changed'])} room(s) without a known category "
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


@click.command("import-dsg")
@click.argument("graph", type=PATH)
@bundle_options
@click.option("--slice-height", default=DEFAULT_SLICE_HEIGHT, show_default=True,
              help="Height (m) above the floor at which the places' free-space spheres are cut.")
@click.option("--floor-z", type=float, default=None, help="Floor height (m) in the graph's frame [default: estimated].")
@click.option("--labels", "labels_path", type=PATH, default=None,
              help='JSON {"<semantic_label>": "name"} for object labels the graph has no names for.')
@click.option("--categorize/--no-categorize", default=True, show_default=True,
              help="Give rooms without a known category one from the categoriser.")
def import_dsg_cmd(graph: Path, output: Path, resolution: float, robot_radius: float, slice_height: float,
                   floor_z: float | None, labels_path: Path | None, categorize: bool) -> None:
    """Convert a Hydra / Spark-DSG scene graph (JSON; .sparkdsg/.bson with the 'dsg' extra) into a bundle."""
    from ..io.bundle import check_bundle_path, save_bundle
    from ..pipeline import import_dsg

    check_bundle_path(output)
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
    print_summary(smap, title=f"{graph.name} -> {output}/")
    out.print(f"  places       : {report.places_used}/{report.places_total} reach the slice at z = "
              f"{report.slice_z:.2f} m (floor {report.floor_z:.2f} m); place edges split by the raster: "
              f"{report.disconnected_edges}")
    out.print(f"  rooms from   : {'the graph' if report.rooms_from == 'graph' else 'segmenting the metric layer'}")
    if smap.warnings:
        out.print(f"  warnings     : {len(smap.warnings)} (see `intellimove info {output}`)")
    out.print(f"  done in {time.perf_counter() - t0:.2f} s")
