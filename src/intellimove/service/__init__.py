"""``intellimove serve``: maps behind HTTP and a WebSocket (needs the ``serve`` extra).

:func:`create_app` translates between HTTP/JSON and :class:`intellimove.live.MapService`;
``docs/service.md`` documents the routes, the security model and how to run it beside a robot.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from ..core.errors import MissingExtraError


def page_folder() -> Path:
    """The folder of the browser page's static files, shipped in the package."""
    return Path(str(resources.files("intellimove") / "service" / "page"))


def create_app(*args: Any, **kwargs: Any) -> Any:
    """:func:`intellimove.service.app.create_app`, imported when first called (FastAPI is an extra)."""
    try:
        from .app import create_app as make
    except ImportError as err:
        raise MissingExtraError(f"serving maps needs the 'serve' extra ({err.name} is missing): "
                                "pip install 'intellimove[serve]'") from None
    return make(*args, **kwargs)


__all__ = ["create_app", "page_folder"]
