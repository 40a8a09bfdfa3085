"""The ``plan`` verb: a semantic and a metric path from a start to a goal in a bundle."""

from __future__ import annotations

import json
from pathlib import Path

import click

from ..core.errors import IntelliMoveError
from ..graph.costs import KINDS
from ..places.backends import RANKER_NAMES, make_ranker
from ..places.rankers import FurnishingRanker, RoomRanker
from ..planning import SemanticPlanner
from ._output import PATH, keyword_default, node_name, out, print_plan

#: The synthetic-furnishing table ranks too (``--ranker furnishing``), though it is no discovery backend.
FURNISHING = "furnishing"


def _start(start: str | None, start_xy: tuple[float, float] | None) -> tuple[float, float] | str:
    """The one start given: ``--from`` (anything a goal can name) or ``--from-xy`` (map frame, m).
    Both or neither is an :class:`IntelliMoveError` (one line, exit 2), not click's usage text."""
    if start is None and start_xy:
        return start_xy
    if start is not None and not start_xy:
        return start
    given = "both were given" if start is not None else "neither was given"
    raise IntelliMoveError(f"give exactly one of --from and --from-xy as the start ({given})")


@click.command("plan")
@click.argument("bundle", type=PATH)
@click.option("--from", "start", help='Start: anything a goal can name ("bookcase in office 1").')
@click.option("--from-xy", "start_xy", type=float, nargs=2, help="Start as map-frame X Y in metres.")
@click.option("--to", "goal", required=True, help='Goal: "desk in office 3", "kitchen", "microwave", ...')
@click.option("--avoid", multiple=True, help="Room name or category to avoid (repeatable).")
@click.option("--forbid", multiple=True, help="Room name or category never to cross (repeatable).")
@click.option("--closed-door", "closed", type=int, multiple=True, help="Door id to treat as closed (repeatable).")
@click.option("--cost", type=click.Choice(KINDS), default=keyword_default(SemanticPlanner.cost_model, "kind"),
              show_default=True)
@click.option("--robot-radius", type=float, help="Robot radius in metres (default: the bundle's).")
@click.option("--json", "as_json", is_flag=True, help="Print the plan as JSON.")
@click.option("--render", "picture", type=PATH, help="Also draw the plan over the map to this PNG.")
@click.option("--ranker", "ranker_name", type=click.Choice((*RANKER_NAMES, FURNISHING)),
              default=keyword_default(make_ranker, "name"), show_default=True,
              help="Discovery ranker for objects the map lacks.")
@click.option("--ros-bag", "ros_bag", type=PATH, help="Also write map, plan, rooms, doors and objects as a ROS 2 bag "
              "folder (needs the 'ros' extra).")
@click.option("--from-floor", "start_floor",
              help="Building: the floor the start is on (not needed for a --from name on one floor only).")
@click.option("--closed", "closed_connectors", multiple=True, help='Building: a lift or stairway out of use '
              '("lift A"; repeatable).')
@click.option("--stairs", is_flag=True, help="Building: the robot may take stairs (off for a wheeled robot).")
def plan(bundle: Path, start: str | None, start_xy: tuple[float, float] | None, goal: str, avoid: tuple[str, ...],
         forbid: tuple[str, ...], closed: tuple[int, ...], cost: str, robot_radius: float | None, as_json: bool,
         picture: Path | None, ranker_name: str, ros_bag: Path | None, start_floor: str | None,
         closed_connectors: tuple[str, ...], stairs: bool) -> None:
    """Plan in BUNDLE (a map bundle, or a building folder) from a start to a
    goal: semantic path and collision-free metric path (per floor, with the lifts/stairs between)."""
    from ..io.atomic import check_output_path
    from ..io.building import is_building
    from ..io.bundle import load_bundle

    if is_building(bundle):
        from .building import plan_building

        extra = [n for n, v in (("--avoid", avoid), ("--forbid", forbid), ("--closed-door", closed),
                                ("--ros-bag", ros_bag)) if v]
        if extra or cost != "distance":
            what = ", ".join(extra) or "--cost"
            raise IntelliMoveError(f"{bundle}: {what} is for one floor's bundle, not a building")
        plan_building(bundle, start=start, start_xy=start_xy, start_floor=start_floor, goal=goal,
                      closed=closed_connectors, stairs=stairs, robot_radius=robot_radius, as_json=as_json,
                      picture=picture, ranker_name=ranker_name)
        return
    if start_floor is not None or closed_connectors or stairs:
        raise IntelliMoveError(f"{bundle}: --from-floor, --closed and --stairs are for a building folder")

    origin = _start(start, start_xy)
    if picture is not None:
        check_output_path(picture, "--render")
    if ros_bag is not None:  # before planning: no picture written for a bag that cannot be
        from ..io.rosbag import import_rosbags

        if ros_bag.exists():
            raise IntelliMoveError(f"{ros_bag}: exists; --ros-bag writes a new ROS 2 bag folder")
        if not ros_bag.parent.is_dir():
            raise IntelliMoveError(f"{ros_bag}: folder {ros_bag.parent} does not exist (--ros-bag)")
        import_rosbags("--ros-bag")
    smap = load_bundle(bundle)
    ranker: RoomRanker = FurnishingRanker() if ranker_name == FURNISHING else make_ranker(ranker_name)
    planner = SemanticPlanner(smap, robot_radius=robot_radius, ranker=ranker)
    costs = planner.cost_model(cost, avoid=avoid, forbid=forbid, closed_doors=closed)
    result = planner.plan(origin, goal, costs=costs)
    if picture:
        from ..exporters.render import render_map

        render_map(smap, picture, title=f"{bundle.name}: {goal}", paths=[(result.waypoints, goal)])
    if ros_bag is not None:
        from ..exporters.ros import write_ros_bag

        write_ros_bag(smap, ros_bag, waypoints=result.waypoints)
    if as_json:
        out.print_json(json.dumps({**result.to_json(), "build_s": round(planner.build_seconds, 3)}))
        return
    out.print(f"[bold]{origin} -> {goal}[/bold] (planner built in {planner.build_seconds:.2f} s)")
    print_plan(smap, result)
    if planner.closed_by_radius:
        out.print(f"  note         : doors too narrow for radius {planner.robot_radius} m: "
                  f"{', '.join(node_name(smap, f'door:{d}') for d in planner.closed_by_radius)}")
    if picture:
        out.print(f"  picture      : {picture}")
    if ros_bag is not None:
        out.print(f"  ROS 2 bag    : {ros_bag} (/map, /plan, /rooms, /doors, /objects)")
