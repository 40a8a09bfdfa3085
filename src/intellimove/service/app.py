"""The HTTP and WebSocket face of :class:`~intellimove.live.MapService`: it only translates.

:func:`create_app` gives an ASGI application (FastAPI) serving the maps it is handed under
``/api/v1`` (``docs/service.md`` lists every route with an example). Requests become
``MapService`` calls, results become JSON; the library's errors become status codes with one
line of JSON, ``{"error": "..."}``: 422 for a bad body or value, 404 for an unknown map, id or
goal (with the closest names), 409 for a goal that cannot be reached, 401 without the token,
413 for a body over its cap, 503 when a map can no longer be changed. Nothing else is ever
sent: no traceback, no half-done change (a rejected request changes nothing).
"""

from __future__ import annotations

import asyncio
import hmac
import json
import logging
from collections import deque
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException as StarletteHTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from ..core.errors import (
    GoalNotFound,
    IntelliMoveError,
    MissingExtraError,
    NoPathError,
    UnknownIdError,
)
from ..live import MapService, PlanOptions, Pose, ServiceUnavailable
from .models import DoorBody, MoveBody, ObjectBody, PlanBody, RankBody, RobotBody, RoomBody

log = logging.getLogger("intellimove.service")

#: Largest request body (bytes): detections may carry many frames, everything else is small.
MAX_DETECTIONS_BODY = 8 * 1024 * 1024
MAX_BODY = 64 * 1024
#: Events a WebSocket client may fall behind by before it is told to reconnect.
MAX_QUEUE = 10_000
#: Paths anyone may fetch: the health check and the page (which holds no map data).
OPEN_PATHS = ("/healthz", "/", "/favicon.ico")
OPEN_PREFIXES = ("/static/", "/maps/")



def _json(doc: Any, status: int = 200) -> Response:
    """``doc`` as JSON, serialised once (FastAPI's encoder walks every value of a plan first)."""
    return Response(json.dumps(doc, allow_nan=False, separators=(",", ":")).encode("utf-8"), status_code=status,
                     media_type="application/json")


def _error(status: int, message: str, headers: Mapping[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status, headers=dict(headers or {}))


def _field_error(exc: RequestValidationError) -> str:
    """One line for pydantic's errors: the first one, its place (``start.xy.0``) and message."""
    errors = exc.errors()
    if not errors:
        return "invalid request"
    first = errors[0]
    loc = ".".join(str(p) for p in first.get("loc", ()) if p not in ("body",)) or "body"
    more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
    if first.get("type") == "json_invalid":
        return f"body: not valid JSON ({first.get('ctx', {}).get('error', 'malformed')})"
    return f"{loc}: {first.get('msg', 'invalid')}{more}"


class _Guard:
    """ASGI middleware: the bearer token (constant-time comparison) and the body caps."""

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app = app
        self.token = token.encode("utf-8") if token else None

    def _authorised(self, scope: Scope) -> bool:
        if self.token is None:
            return True
        path = scope.get("path", "")
        if scope["type"] == "http" and (path in OPEN_PATHS or path.startswith(OPEN_PREFIXES)):
            return True
        given = b""
        for key, value in scope.get("headers", ()):
            if key == b"authorization" and value[:7].lower() == b"bearer ":
                given = value[7:].strip()
        if not given and scope["type"] == "websocket":
            query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
            given = query.get("token", [""])[0].encode("utf-8")
        return hmac.compare_digest(given, self.token)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        if not self._authorised(scope):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008, "reason": "missing or wrong token"})
                return
            await _error(401, "missing or wrong token: send 'Authorization: Bearer TOKEN'",
                         {"WWW-Authenticate": "Bearer"})(scope, receive, send)
            return
        if scope["type"] == "websocket":
            await self.app(scope, receive, send)
            return
        cap = MAX_DETECTIONS_BODY if scope.get("path", "").endswith("/detections") else MAX_BODY
        declared = next((v for k, v in scope.get("headers", ()) if k == b"content-length"), None)
        if declared is not None and (not declared.isdigit() or int(declared) > cap):
            await _error(413, f"body: more than {cap:,} bytes")(scope, receive, send)
            return
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] == "http.disconnect":
                return
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            if size > cap:
                await _error(413, f"body: more than {cap:,} bytes")(scope, receive, send)
                return
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        sent = False
        if cap == MAX_BODY:  # every body but detections is JSON, whatever its Content-Type says
            scope = {**scope, "headers": [(k, v) for k, v in scope.get("headers", ()) if k != b"content-type"]
                     + [(b"content-type", b"application/json")]}

        async def replay() -> Message:
            nonlocal sent
            if not sent:
                sent = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        await self.app(scope, replay, send)


class _PlanLane:
    """Plans (and other reads) one at a time on the event loop, yielding between two of them, so
    that a change (a detection frame, an edit) waits for at most the plan under way rather than
    for every plan already asked for: changes are acknowledged in milliseconds under load."""

    def __init__(self) -> None:
        self._queue: deque[tuple[Callable[[], Any], asyncio.Future[Any]]] = deque()
        self._worker: asyncio.Task[None] | None = None

    async def run(self, call: Callable[[], Any]) -> Any:
        future: asyncio.Future[Any] = asyncio.get_running_loop().create_future()
        self._queue.append((call, future))
        if self._worker is None or self._worker.done():
            self._worker = asyncio.ensure_future(self._work())
        return await future

    async def _work(self) -> None:
        while self._queue:
            call, future = self._queue.popleft()
            if not future.cancelled():
                try:
                    future.set_result(call())
                except Exception as exc:  # handed to the request that asked, which answers it
                    future.set_exception(exc)
            await asyncio.sleep(0)  # let the loop read new requests: changes run before the next plan


def create_app(services: Mapping[str, MapService], *, token: str | None = None,
               page: Path | None = None) -> ASGIApp:
    """The ASGI application serving ``services`` (by name); with ``token`` every route but
    ``/healthz`` and the page needs ``Authorization: Bearer TOKEN``. ``page`` is the folder of
    the browser page's static files (served at ``/`` and ``/static/``), if any."""
    app = FastAPI(title="IntelliMove", version="1", summary="Semantic maps and plans, live",
                  docs_url="/api/v1/docs", openapi_url="/api/v1/openapi.json", redoc_url=None,
                  redirect_slashes=False)

    lane = _PlanLane()

    def get(name: str) -> MapService:
        service = services.get(name)
        if service is None:
            raise UnknownIdError(f"no map {name!r} (maps: {', '.join(sorted(services)) or 'none'})")
        return service

    # --- errors -----------------------------------------------------------------------------
    @app.exception_handler(RequestValidationError)
    async def _invalid(_: Request, exc: RequestValidationError) -> JSONResponse:
        return _error(422, _field_error(exc))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        what = {404: "no such route", 405: "method not allowed"}.get(exc.status_code, str(exc.detail))
        return _error(exc.status_code, f"{request.method} {request.url.path}: {what} (the routes: /api/v1/docs)")

    @app.exception_handler(IntelliMoveError)
    async def _refused(_: Request, exc: IntelliMoveError) -> JSONResponse:
        status = (404 if isinstance(exc, UnknownIdError | GoalNotFound) else 409 if isinstance(exc, NoPathError)
                  else 503 if isinstance(exc, ServiceUnavailable) else 501 if isinstance(exc, MissingExtraError)
                  else 422)
        return _error(status, str(exc).splitlines()[0] if str(exc) else type(exc).__name__)

    @app.exception_handler(Exception)
    async def _internal(_: Request, exc: Exception) -> JSONResponse:
        log.exception("internal error")
        return _error(500, f"internal error: {type(exc).__name__} (the server log has the details)")

    # --- reading ------------------------------------------------------------------------------
    @app.get("/healthz")
    async def healthz() -> Response:
        return _json({"ok": True, "maps": len(services)})

    @app.get("/api/v1/maps")
    async def maps() -> Response:
        return _json({"maps": [s.summary() for s in services.values()]})

    @app.get("/api/v1/maps/{name}")
    async def info(name: str) -> Response:
        return _json(get(name).info())

    @app.get("/api/v1/maps/{name}/rooms")
    async def rooms(name: str, floor: str | None = None) -> Response:
        return _json(get(name).layer("rooms", floor))

    @app.get("/api/v1/maps/{name}/doors")
    async def doors(name: str, floor: str | None = None) -> Response:
        return _json(get(name).layer("doors", floor))

    @app.get("/api/v1/maps/{name}/objects")
    async def objects(name: str, floor: str | None = None) -> Response:
        return _json(get(name).layer("objects", floor))

    @app.get("/api/v1/maps/{name}/picture.png", response_class=Response)
    async def picture(name: str, floor: str | None = None) -> Response:
        data = await run_in_threadpool(get(name).picture, floor)
        return Response(data, media_type="image/png")

    @app.get("/api/v1/maps/{name}/layout")
    async def layout(name: str, floor: str | None = None) -> Response:
        return _json(get(name).layout(floor))

    @app.get("/api/v1/maps/{name}/grid.png", response_class=Response)
    async def grid_image(name: str, floor: str | None = None) -> Response:
        data = await run_in_threadpool(get(name).image, "grid", floor)
        return Response(data, media_type="image/png", headers={"Cache-Control": "max-age=3600"})

    @app.get("/api/v1/maps/{name}/rooms.png", response_class=Response)
    async def rooms_image(name: str, floor: str | None = None) -> Response:
        return Response(await run_in_threadpool(get(name).image, "rooms", floor), media_type="image/png")

    # --- plans --------------------------------------------------------------------------------
    @app.post("/api/v1/maps/{name}/plan")
    async def plan(name: str, body: PlanBody) -> Response:
        start = (body.start.xy[0], body.start.xy[1]) if body.start.xy is not None else str(body.start.name)
        service, options = get(name), _options(body)
        return _json(await lane.run(lambda: service.plan(body.goal, start, floor=body.floor, options=options)))

    @app.post("/api/v1/maps/{name}/rank-rooms")
    async def rank_rooms(name: str, body: RankBody) -> Response:
        service = get(name)
        return _json(await lane.run(lambda: service.rank_rooms(body.object, floor=body.floor, rooms=body.rooms)))

    # --- changes --------------------------------------------------------------------------------
    @app.post("/api/v1/maps/{name}/detections")
    async def detections(name: str, request: Request, floor: str | None = None) -> Response:
        return _json(get(name).detections(await request.body(), floor=floor))

    @app.post("/api/v1/maps/{name}/doors/{door_id}")
    async def door(name: str, door_id: int, body: DoorBody, floor: str | None = None) -> Response:
        return _json(get(name).set_door(door_id, body.state == "open", floor=body.floor or floor))

    @app.post("/api/v1/maps/{name}/objects")
    async def add_object(name: str, body: ObjectBody, floor: str | None = None) -> Response:
        size = None if body.size is None else (body.size[0], body.size[1], body.size[2])
        added = get(name).add_object(body.label, body.x, body.y, yaw=body.yaw, floor=body.floor or floor,
                                     object_id=body.id, size=size, room=body.room)
        return _json(added, 201)

    @app.patch("/api/v1/maps/{name}/objects/{object_id:path}")
    async def move_object(name: str, object_id: str, body: MoveBody, floor: str | None = None) -> Response:
        return _json(get(name).move_object(object_id, body.x, body.y, yaw=body.yaw, room=body.room,
                                           floor=body.floor or floor))

    @app.delete("/api/v1/maps/{name}/objects/{object_id:path}")
    async def remove_object(name: str, object_id: str, floor: str | None = None) -> Response:
        return _json(get(name).remove_object(object_id, floor=floor))

    @app.patch("/api/v1/maps/{name}/rooms/{room_id}")
    async def room(name: str, room_id: int, body: RoomBody, floor: str | None = None) -> Response:
        return _json(get(name).update_room(room_id, name=body.name, category=body.category,
                                           floor=body.floor or floor))

    # --- robots -----------------------------------------------------------------------------------
    @app.put("/api/v1/maps/{name}/robots/{robot_id}")
    async def put_robot(name: str, robot_id: str, body: RobotBody) -> Response:
        pose = Pose(body.pose.x, body.pose.y, body.pose.yaw, body.floor)
        return _json(get(name).put_robot(robot_id, pose, goal=body.goal, options=_options(body)))

    @app.get("/api/v1/maps/{name}/robots")
    async def robots(name: str) -> Response:
        service = get(name)
        listed = [service.robot(r)["robot"] for r in sorted(service.robots)]
        return _json({"robots": listed, "version": service.version})

    @app.get("/api/v1/maps/{name}/robots/{robot_id}")
    async def robot(name: str, robot_id: str) -> Response:
        return _json(get(name).robot(robot_id))

    @app.delete("/api/v1/maps/{name}/robots/{robot_id}", status_code=204, response_class=Response)
    async def remove_robot(name: str, robot_id: str) -> Response:
        get(name).remove_robot(robot_id)
        return Response(status_code=204)

    # --- the event stream --------------------------------------------------------------------------
    @app.websocket("/api/v1/maps/{name}/events")
    async def events(ws: WebSocket, name: str) -> None:
        service = services.get(name)
        since_text = ws.query_params.get("since")
        if service is None or (since_text is not None and not since_text.lstrip("-").isdigit()):
            await ws.close(code=1008, reason="no such map" if service is None else "since: expected a version")
            return
        await ws.accept()
        loop = asyncio.get_running_loop()
        queue: asyncio.Queue[dict[str, Any] | None] = asyncio.Queue()

        def put(event: dict[str, Any]) -> None:
            if queue.qsize() >= MAX_QUEUE:
                queue.put_nowait(None)  # too slow: told to reconnect with its last version
            else:
                queue.put_nowait(event)

        def push(event: dict[str, Any]) -> None:  # called where the change was made, under the map's lock
            loop.call_soon_threadsafe(put, event)

        backlog = service.subscribe(push, since=None if since_text is None else int(since_text))
        reader: asyncio.Future[str] | None = None
        try:
            await ws.send_text(json.dumps({"kind": "hello", "map": name, "version": service.version}))
            if backlog is None:
                await ws.send_text(json.dumps({"kind": "reset", "version": service.version,
                                               "reason": "events after that version are no longer kept: reload"}))
            for old in backlog or ():
                await ws.send_text(json.dumps(old))
            reader = asyncio.ensure_future(ws.receive_text())
            while True:
                getter = asyncio.ensure_future(queue.get())
                done, _ = await asyncio.wait({getter, reader}, return_when=asyncio.FIRST_COMPLETED)
                if reader in done:
                    getter.cancel()
                    try:
                        reader.result()  # a client's messages are ignored; its leaving ends the stream
                    except (WebSocketDisconnect, RuntimeError):
                        break
                    reader = asyncio.ensure_future(ws.receive_text())
                    continue
                event: dict[str, Any] | None = getter.result()
                if event is None:
                    await ws.close(code=1013, reason="too far behind: reconnect with ?since=<last version>")
                    break
                await ws.send_text(json.dumps(event))
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            service.unsubscribe(push)
            if reader is not None:
                reader.cancel()

    if page is not None and page.is_dir():
        from fastapi.staticfiles import StaticFiles

        index = (page / "index.html").read_bytes() if (page / "index.html").is_file() else b""

        @app.get("/", response_class=Response, include_in_schema=False)
        async def home() -> Response:
            return Response(index, media_type="text/html; charset=utf-8")

        @app.get("/maps/{name}", response_class=Response, include_in_schema=False)
        async def map_page(name: str) -> Response:
            return Response(index, media_type="text/html; charset=utf-8")

        app.mount("/static", StaticFiles(directory=page), name="static")

    return _Guard(app, token)


def _options(body: PlanBody | RobotBody) -> PlanOptions:
    return PlanOptions(avoid=tuple(body.avoid), forbid=tuple(body.forbid), closed=tuple(body.closed), cost=body.cost,
                       stairs=body.stairs)
