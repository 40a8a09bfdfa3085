"""The served maps, live in Foxglove: a ``foxglove-sdk`` WebSocket server beside the HTTP one.

:class:`FoxgloveBridge` is one more client of the :class:`~intellimove.live.MapService` objects:
it publishes every map's channels (:mod:`intellimove.exporters.foxglove`) when it starts, and
after every change the service makes (a detection, an edit: the floor's changed layer) and every
plan (the latest plan of each map), from a worker thread so that the service is never held up.
A Foxglove user asks for plans through

* the ``plan`` service: a JSON request ``{"goal": ..., "start": {"xy": [x, y]} | {"name": ...} |
  [x, y], "floor": ..., "map": ...}`` (``map`` defaults to the first map served), the plan JSON (as
  ``POST /plan`` answers) or ``{"error": "..."}`` back;
* a ``/goal`` topic the client publishes JSON on (same fields): the plan appears on ``/M/plan``.

With ``record``, everything published is also written to an MCAP file (closed by :meth:`close`);
with ``port`` ``None`` there is no WebSocket server, only the recording.
A client that subscribes to a channel gets its latest message at once (Foxglove does not latch).
"""

from __future__ import annotations

import functools
import json
import logging
import queue
import threading
from pathlib import Path
from typing import Any

from ..core.errors import IntelliMoveError, MissingExtraError
from ..exporters.foxglove import FloorView, FoxglovePublisher, publish_all
from ..live import MapService

try:
    import foxglove
    from foxglove.websocket import Capability, ServerListener
except ImportError as _err:  # this module is imported only when Foxglove output is asked for
    raise MissingExtraError(f"Foxglove output needs the 'foxglove' extra ({_err.name} is missing): "
                            "pip install 'intellimove[foxglove]'") from None

#: Topic clients publish goals on.
GOAL_TOPIC = "/goal"

log = logging.getLogger("intellimove.service")


class FoxgloveBridge:
    """Publishes ``services`` on a Foxglove WebSocket server at ``host``:``port`` (and, with
    ``record``, to an MCAP file); see the module docstring."""

    def __init__(self, services: dict[str, MapService], *, host: str = "127.0.0.1", port: int | None = 8765,
                 record: Path | None = None) -> None:
        if not services:
            raise IntelliMoveError("the Foxglove bridge needs at least one map")
        self.services = services
        self.context = foxglove.Context()
        self.writer = foxglove.open_mcap(record, context=self.context) if record is not None else None
        self.publisher = FoxglovePublisher(self.context)
        self._jobs: queue.Queue[tuple[str, str, Any] | None] = queue.Queue()
        self._plans: dict[str, dict[str, Any]] = {}  # the latest plan of each map, not yet published
        self._plans_lock = threading.Lock()
        self.views: dict[str, dict[str | None, FloorView]] = {}
        for name, s in services.items():
            self.views[name] = {f: self._view(s, f) for f in s.floors}
            connectors = s.building_planner.building.connectors if s.building_planner is not None else []
            publish_all(self.publisher, name, list(self.views[name].values()), connectors)
            s.subscribe(functools.partial(self._event, name))
            s.on_plan(functools.partial(self._plan_made, name))
        self.server = None
        if port is not None:
            service = foxglove.Service("plan", schema=foxglove.ServiceSchema("intellimove/plan"),
                                       handler=self._plan_call)
            self.server = foxglove.start_server(name="IntelliMove", host=host, port=port, context=self.context,
                                                capabilities=[Capability.ClientPublish, Capability.Services],
                                                supported_encodings=["json"], services=[service],
                                                server_listener=_Listener(self))
        self._worker = threading.Thread(target=self._work, name="foxglove publisher", daemon=True)
        self._worker.start()

    @property
    def port(self) -> int | None:
        """The WebSocket server's port (``None`` when only recording)."""
        return None if self.server is None else int(self.server.port)

    @staticmethod
    def _view(service: MapService, floor: str | None) -> FloorView:
        bp = service.building_planner
        elevation = bp.building.floor(floor).elevation if bp is not None and floor is not None else 0.0
        return FloorView(service.name, floor, elevation, service.floors[floor].smap)

    # --- publishing (one worker thread: the service is never held up) ---------------------------
    def _event(self, name: str, event: dict[str, Any]) -> None:
        self._jobs.put(("event", name, event))

    def _plan_made(self, name: str, plan: dict[str, Any]) -> None:
        """Keep the latest plan of a map; a burst of plans is published once, the last of them."""
        with self._plans_lock:
            queued = name in self._plans
            self._plans[name] = plan
        if not queued:
            self._jobs.put(("plan", name, None))

    def _work(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            kind, name, payload = job
            try:
                if kind == "event":
                    self._publish_change(name, payload)
                elif kind == "plan":
                    with self._plans_lock:
                        plan = self._plans.pop(name)
                    self._publish_plan(name, plan)
                else:
                    self.publisher.republish(payload)
            except Exception:  # one failed message must not end the stream
                log.exception("foxglove publishing failed")

    def _publish_plan(self, name: str, plan: dict[str, Any]) -> None:
        self.publisher.publish_plan(name, plan, {f: v.frame for f, v in self.views[name].items()})

    def _publish_change(self, name: str, event: dict[str, Any]) -> None:
        kind = event.get("kind", "")
        if kind == "plan_replaced":
            if event.get("plan"):
                self._publish_plan(name, event["plan"])
            return
        view = self.views[name][event.get("floor")]
        rooms, doors, objects = self.services[name].copy_layers(view.floor)
        if kind == "door":
            self.publisher.publish_layer(view, "doors", doors)
        elif kind == "room":
            self.publisher.publish_layer(view, "rooms", rooms)
        else:
            self.publisher.publish_layer(view, "objects", objects)

    # --- what clients ask -------------------------------------------------------------------
    def _plan_request(self, data: bytes) -> dict[str, Any]:
        try:
            req = json.loads(data)
        except (ValueError, UnicodeDecodeError) as err:
            return {"error": f"request: not JSON ({err})"}
        if not isinstance(req, dict):
            return {"error": "request: expected a JSON object"}
        name = req.get("map") or next(iter(self.services))
        service = self.services.get(name) if isinstance(name, str) else None
        if service is None:
            return {"error": f"map: no map {name!r} (maps: {', '.join(self.services)})"}
        start = req.get("start")
        if isinstance(start, dict):
            start = start.get("xy", start.get("name"))
        if isinstance(start, list) and len(start) == 2 and all(isinstance(v, int | float) for v in start):
            start = (float(start[0]), float(start[1]))
        if not isinstance(start, str | tuple) or not isinstance(req.get("goal"), str):
            return {"error": 'request: expected {"goal": "...", "start": {"xy": [x, y]} or {"name": "..."}}'}
        try:
            return service.plan(req["goal"], start, floor=req.get("floor"))
        except IntelliMoveError as err:
            return {"error": str(err)}

    def _plan_call(self, request: Any) -> bytes:
        return json.dumps(self._plan_request(request.payload)).encode("utf-8")

    def _goal(self, data: bytes) -> None:
        answer = self._plan_request(data)
        if "error" in answer and self.server is not None:
            self.server.publish_status(f"{GOAL_TOPIC}: {answer['error']}", foxglove.StatusLevel.Error)

    def close(self) -> None:
        """Stop the server, the publisher and the recording."""
        self._jobs.put(None)
        self._worker.join(timeout=10)
        if self.server is not None:
            self.server.stop()
        if self.writer is not None:
            self.writer.close()


class _Listener(ServerListener):
    """The server's listener: a subscription gets the channel's latest message at once; a message
    on ``/goal`` asks for a plan."""

    def __init__(self, bridge: FoxgloveBridge) -> None:
        self.bridge = bridge
        self.topics: dict[tuple[int, int], str] = {}

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.bridge._jobs.put(("republish", "", channel.topic))

    def on_client_advertise(self, client: Any, channel: Any) -> None:
        self.topics[(client.id, channel.id)] = channel.topic

    def on_client_unadvertise(self, client: Any, client_channel_id: int) -> None:
        self.topics.pop((client.id, client_channel_id), None)

    def on_message_data(self, client: Any, client_channel_id: int, data: bytes) -> None:
        if self.topics.get((client.id, client_channel_id)) == GOAL_TOPIC:
            self.bridge._goal(data)
