"""What the verbs share: the two consoles, the path type, and the printing of maps and plans.

Positions printed are map-frame metres; nothing here computes more than a label.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click
from rich.console import Console

if TYPE_CHECKING:
    from rich.progress import Progress

    from ..core.semantic_map import SemanticMap
    from ..planning.planner import Plan

out = Console(highlight=False, soft_wrap=True)
err = Console(stderr=True, highlight=False, soft_wrap=True)
PATH = click.Path(path_type=Path)


def keyword_default(func: Callable[..., Any], name: str) -> Any:
    """The default of ``func``'s parameter ``name``: an option's default taken from the library."""
    return inspect.signature(func).parameters[name].default


def print_summary(smap: SemanticMap, *, title: str) -> None:
    """The layers of ``smap`` in four lines under ``title``."""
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


def node_name(smap: SemanticMap, node: str) -> str:
    """A graph node id (``room:3``, ``door:7``, ``object:desk#2``) as people read it."""
    kind, key = node.split(":", 1)
    if kind == "room":
        return smap.rooms[int(key)].name
    if kind == "door":
        door = smap.doors[int(key)]
        a, b = (smap.rooms[r].name for r in door.rooms)
        return f"{'opening' if door.kind.value == 'opening' else 'door'} {key} ({a} | {b})"
    return key


def print_plan(smap: SemanticMap, plan: Plan, *, indent: str = "  ") -> None:
    """Mode, semantic path, metric path (m), discovery ranking and timing of ``plan``."""
    unit = plan.objective["unit"]
    out.print(f"{indent}mode         : {plan.mode} ({plan.goal.kind}, {len(plan.goal.nodes)} candidate(s))")
    out.print(f"{indent}semantic path: {' -> '.join(node_name(smap, n) for n in plan.semantic_path)}")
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


def progress_bar() -> Progress:
    """A progress bar on stderr, shown only on a terminal."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=err, transient=True, disable=not err.is_terminal)


def xy(x: float, y: float) -> str:
    """A map-frame position (m) as ``(x, y)`` with centimetres."""
    return f"({x:.2f}, {y:.2f})"


def room_name(smap: SemanticMap, room: int | None) -> str:
    """The name of room ``room`` of ``smap``, or ``no room``."""
    return smap.rooms[room].name if room is not None and room in smap.rooms else "no room"
