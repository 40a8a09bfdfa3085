"""A real server on loopback for the service tests (uvicorn in a thread, stopped at the end), and
the tiny bundle they serve; the ``serve`` fixture (tests/conftest.py) starts them."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="the service needs the 'serve' extra (pip install '.[serve]')")
pytest.importorskip("httpx", reason="the service tests need httpx (pip install '.[test]')")

import uvicorn

from intellimove.core.semantic_map import ObjectInstance
from intellimove.graph import build_graph
from intellimove.io.bundle import save_bundle
from tinymaps import two_rooms


def tiny_bundle(folder: Path) -> Path:
    """The two-room map of tests/tinymaps.py with a desk and a chair, as a bundle."""
    smap = build_graph(two_rooms([ObjectInstance("desk#1", "desk", 1.5, 1.0, room=1),
                                  ObjectInstance("chair#1", "chair", 5.0, 1.0, room=2)]))
    return save_bundle(smap, folder)


class LiveServer:
    """``app`` served by uvicorn on 127.0.0.1 (an ephemeral port) in a daemon thread."""

    def __init__(self, app) -> None:
        self.server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning",
                                                    lifespan="off", access_log=False))
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def __enter__(self) -> LiveServer:
        self.thread.start()
        deadline = time.monotonic() + 20
        while not self.server.started:
            if time.monotonic() > deadline or not self.thread.is_alive():
                raise RuntimeError("the test server did not start")
            time.sleep(0.02)
        self.port = self.server.servers[0].sockets[0].getsockname()[1]
        self.url = f"http://127.0.0.1:{self.port}"
        return self

    def __exit__(self, *exc) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=20)
