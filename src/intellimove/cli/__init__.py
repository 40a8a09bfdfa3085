"""The ``intellimove`` command.

Every command turns library errors (:class:`IntelliMoveError`) into one line on stderr and
exit code 2; nothing here is imported by the library.

Each verb lives in the module :data:`VERBS` names, which only parses its options and prints
its results (the work is in :mod:`intellimove.pipeline` and the stages). A module is
imported when one of its verbs runs, so that a verb does not pay for the imports of the
others (OpenCV, SciPy, the planner): the option defaults come from the library itself.
"""

from __future__ import annotations

import importlib
import os
import sys

import click

from ..core.errors import IntelliMoveError
from ._output import err

#: Verb -> ``module:command`` in this package.
VERBS = {
    "import-floorplan": "imports:import_floorplan_cmd",
    "import-dsg": "imports:import_dsg_cmd",
    "import-building": "building:import_building_cmd",
    "export-dsg": "exports:export_dsg_cmd",
    "export-ros": "exports:export_ros",
    "export-route-graph": "exports:export_route_graph_cmd",
    "slam": "build:slam",
    "build": "build:build",
    "segment": "rooms:segment",
    "info": "maps:info",
    "render": "maps:render",
    "plan": "plan:plan",
    "rank-rooms": "places:rank_rooms",
    "categorize": "places:categorize",
    "simulate-detections": "objects:simulate_detections",
    "map-objects": "objects:map_objects",
    "demo": "demo:demo",
    "serve": "serve:serve",
    "export-mcap": "foxglove:export_mcap",
}


class _Verbs(click.Group):
    """A group whose commands are imported from :data:`VERBS` when first asked for."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(VERBS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in VERBS:
            return None
        module, name = VERBS[cmd_name].split(":")
        command: click.Command = getattr(importlib.import_module(f"{__name__}.{module}"), name)
        return command


@click.group(cls=_Verbs, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="intellimove")
def app() -> None:
    """Semantic robot navigation: build hierarchical semantic maps and plan on them."""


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
