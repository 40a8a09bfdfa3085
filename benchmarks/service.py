"""The service under load: plans over HTTP with 1-128 waiting clients, detections and edits beside them.

    python benchmarks/service.py [--duration 6] [--clients 1,8,32,128] [--data ../shared/data]

Starts ``intellimove serve`` on loopback (one server process) with the bundled example office
(furnished, seed 0) and the Open-RMF clinic (two floors, four lifts; skipped with a note when the
shared data is absent), then drives it with ``benchmarks/_load.py``: closed-loop clients on one
connection each, every one waiting for its answer before it asks again, for ``--duration`` seconds
per row (at most 20,000 requests). Requests are 400 known-target plans per map, seeded (a start
on a free cell well inside a room -- on a random floor of the clinic -- and a room name, category
or object label as goal; plans the map cannot make are dropped in a warm-up pass).

Rows: the client's own ceiling on ``/healthz`` (so the figures below are the server's, not the
client's), plans per map and client count, then the office again with a detector streaming 10
frames/s (the project's detection simulator along a tour) and an edit a second (a door, an
object moved) beside 8 and 32 plan clients. Latency is wall time per request (ms); the server's
CPU time per request (user + system, from Linux's ``/proc``) is what a request costs the server
whatever share of the two cores the load client takes in that run. The run ends
by checking that every acknowledged change is in the map, over HTTP and in the folder after the
server stopped (``load_bundle`` replays its journal).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _load import Result, paced, request, run
from intellimove.core.grid import distance_to_zero
from intellimove.io.bundle import load_bundle, save_bundle
from intellimove.io.detections import frame_records

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def prepare(work: Path, data: Path) -> dict[str, Path]:
    from intellimove.io.building import save_building
    from intellimove.pipeline import example_office_path, import_building, import_floorplan

    maps = {}
    smap, _ = import_floorplan(example_office_path(), furnished=True, seed=0)
    maps["office"] = save_bundle(smap, work / "office")
    clinic = data / "buildings" / "rmf" / "clinic" / "clinic.building.yaml"
    if clinic.is_file():
        building, _ = import_building(clinic)
        maps["clinic"] = save_building(building, work / "clinic")
    else:
        print(f"note: {clinic} not found: the clinic rows are skipped")
    return maps


def floors_of(path: Path) -> dict[str | None, Path]:
    from intellimove.io.building import is_building, load_building

    if not is_building(path):
        return {None: path}
    return {f.name: Path(f.source) for f in load_building(path).floors}


def plan_bodies(path: Path, n: int, seed: int) -> list[bytes]:
    """``n`` seeded plan requests: a start well inside a room, a room name, category or label."""
    rng = random.Random(seed)
    floors = {f: load_bundle(p) for f, p in floors_of(path).items()}
    cells = {}
    for f, smap in floors.items():
        inside = distance_to_zero((smap.room_labels > 0) & smap.grid.free, border_is_zero=True)
        cells[f] = np.argwhere(inside * smap.grid.resolution > 0.6)
    out = []
    for _ in range(n):
        f = rng.choice(list(floors))
        smap = floors[f]
        r, c = cells[f][rng.randrange(len(cells[f]))]
        x, y = (float(v) for v in smap.grid.cell_to_world(r, c))
        where = rng.choice(list(floors))
        there = floors[where]
        goals = ([r.name for r in there.rooms.values()] + sorted({r.category for r in there.rooms.values()})
                 + sorted({o.label for o in there.objects.values()}))
        goal = rng.choice(goals)
        if f is not None and rng.random() < 0.5:
            goal = f"{goal} on {where}"
        body = {"goal": goal, "start": {"xy": [round(x, 3), round(y, 3)]}}
        if f is not None:
            body["floor"] = f
        out.append(json.dumps(body).encode())
    return out


def detection_bodies(path: Path, seconds: float) -> list[bytes]:
    """One request per frame of a simulated detector touring the map, enough for ``seconds`` at
    10 frames/s: the tour again and again, each lap later in time (frames must not go back)."""
    from dataclasses import replace

    from intellimove.evaluation.detections import simulate

    tour = simulate(load_bundle(path), seed=0).frames
    span = tour[-1].time - tour[0].time + 1.0
    frames = [replace(fr, index=fr.index + lap * len(tour), time=fr.time + lap * span)
              for lap in range(int(seconds * 10) // len(tour) + 1) for fr in tour][: int(seconds * 10) + 10]
    return [("\n".join(json.dumps(r) for r in frame_records(fr)) + "\n").encode() for fr in frames]


def edit_bodies(path: Path, n: int) -> list[tuple[str, str, dict]]:
    """``n`` edits a second's operator makes: door toggles and object moves inside their room."""
    smap = load_bundle(path)
    rng = random.Random(1)
    doors = sorted(d.id for d in smap.doors.values())
    objects = sorted(o for o, v in smap.objects.items() if v.room is not None)
    state = {d: True for d in doors}
    out = []
    for _ in range(n):
        if rng.random() < 0.5:
            d = rng.choice(doors)
            state[d] = not state[d]
            out.append(("POST", f"/doors/{d}", {"state": "open" if state[d] else "closed"}))
        else:
            oid = rng.choice(objects)
            o = smap.objects[oid]
            out.append(("PATCH", f"/objects/{oid.replace('#', '%23')}",
                        {"x": round(o.x + rng.uniform(-0.3, 0.3), 3), "y": round(o.y + rng.uniform(-0.3, 0.3), 3)}))
    return out


def cpu_seconds(pid: int) -> float | None:
    """CPU seconds (user + system, every thread) process ``pid`` has used, from Linux's
    ``/proc``; ``None`` elsewhere."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def row(name: str, clients: int, res: Result, extra: str = "", cpu: float | None = None) -> str:
    """A table row; ``cpu``: the server's CPU seconds over the run (per request in the row)."""
    if res.conflicts:
        extra = f"{extra}; {res.conflicts} answered 409 (a door the edits closed)".lstrip("; ")
    per = f"{cpu / len(res.latencies) * 1e3:.2f}" if cpu is not None and res.latencies else "-"
    return (f"| {name} | {clients} | {res.rate:,.0f} | {res.pct(50) * 1e3:.2f} | {res.pct(99) * 1e3:.2f} | "
            f"{res.failures} | {per} | {extra} |")


async def bench(port: int, pid: int, maps: dict[str, Path], clients: list[int],
                duration: float) -> tuple[list[str], dict]:
    lines = ["| what | clients | requests/s | p50 ms | p99 ms | errors | server CPU ms / request | note |",
             "|---|---|---|---|---|---|---|---|"]
    cap = 20_000

    async def measured(work):  # the run's result and the server's CPU seconds during it
        before = cpu_seconds(pid)
        res = await work
        after = cpu_seconds(pid)
        return res, (None if before is None or after is None else after - before)

    health = request("GET", "/healthz")
    for n in clients:
        res, cpu = await measured(run(port, lambda c, k: health, clients=n, duration=min(duration, 3.0),
                                      max_requests=cap))
        lines.append(row("/healthz (client ceiling)", n, res, cpu=cpu))
    checks: dict = {}
    for name, path in maps.items():
        bodies = plan_bodies(path, 400, seed=0)
        route = f"/api/v1/maps/{name}/plan"
        warm = await run(port, lambda c, k, b=bodies, r=route: request("POST", r, b[k]), clients=1, duration=600,
                         max_requests=len(bodies), keep_bodies=True)
        ok = [b for b, s in zip(bodies, warm.statuses, strict=False) if s == 200]
        note = f"{len(ok)} of {len(bodies)} requests plannable"
        for n in clients:
            res, cpu = await measured(run(port, lambda c, k, b=ok, n=n, r=route: request(
                "POST", r, b[(k * n + c) % len(b)]), clients=n, duration=duration, max_requests=cap))
            lines.append(row(f"plan, {name}", n, res, note, cpu))
            note = ""
    # detections and edits beside the plans, on the office
    office = maps["office"]
    bodies = plan_bodies(office, 400, seed=0)
    route = "/api/v1/maps/office/plan"
    frames = detection_bodies(office, 2 * duration)
    edits = edit_bodies(office, int(duration) + 2)
    acked_edits: list[tuple[str, str, dict, dict]] = []
    det_events: list[dict] = []
    for n in (8, 32):
        if n not in clients:
            continue
        plans = run(port, lambda c, k, n=n: request("POST", route, bodies[(k * n + c) % len(bodies)]),
                    clients=n, duration=duration, max_requests=cap)
        dets = paced(port, [request("POST", "/api/v1/maps/office/detections", f, content_type="application/x-ndjson")
                            for f in frames], rate=10.0, duration=duration)
        eds = paced(port, [request(m, f"/api/v1/maps/office{r}", json.dumps(b).encode()) for m, r, b in edits],
                    rate=1.0, duration=duration)
        p, d, e = await asyncio.gather(plans, dets, eds)
        lines.append(row("plan, office + detections + edits", n, p))
        lines.append(row("  detection frame (10/s)", 1, d, f"{len(d.latencies)} frames"))
        lines.append(row("  edit (1/s)", 1, e, f"{len(e.latencies)} edits"))
        for (m, r, b), status, body in zip(edits, e.statuses, e.bodies, strict=False):
            if status < 400:
                acked_edits.append((m, r, b, json.loads(body)))
        for status, body in zip(d.statuses, d.bodies, strict=False):
            if status < 400:
                det_events += json.loads(body)["events"]
        frames = frames[len(d.latencies):] or frames  # the detector goes on where it stopped
        # (a second pass re-sends old frames: those are refused as out of time order, 4xx)
    checks["edits"], checks["events"] = acked_edits, det_events
    return lines, checks


def expected_state(checks: dict) -> tuple[dict[int, bool], dict[str, tuple[float, float] | None]]:
    """Door states and object places (None: removed) that the acknowledged changes leave."""
    doors: dict[int, bool] = {}
    objects: dict[str, tuple[float, float] | None] = {}
    events = [e for _, _, _, ans in checks["edits"] for e in ans["events"]] + checks["events"]
    for e in sorted(events, key=lambda e: e["version"]):
        if e["kind"] == "door":
            doors[e["id"]] = e["open"]
        elif e["kind"] == "object_removed":
            objects[e["id"]] = None
        else:
            objects[e["object"]["id"]] = (e["object"]["x"], e["object"]["y"])
    return doors, objects


def verify(doors: dict[int, bool], objects: dict[str, tuple[float, float] | None], layers: dict) -> list[str]:
    problems = []
    held_doors = {d["id"]: d["open"] for d in layers["doors"]}
    held = {o["id"]: (o["x"], o["y"]) for o in layers["objects"]}
    for d, state in doors.items():
        if held_doors.get(d) != state:
            problems.append(f"door {d}: acknowledged {state}, map holds {held_doors.get(d)}")
    for oid, place in objects.items():
        got = held.get(oid)
        if (place is None) != (got is None) or (place is not None and got is not None and math.dist(place, got) > 1e-6):
            problems.append(f"object {oid}: acknowledged {place}, map holds {got}")
    return problems


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=6.0, help="seconds per row")
    ap.add_argument("--clients", default="1,8,32,128")
    ap.add_argument("--data", type=Path, default=ROOT / ".." / "shared" / "data")
    args = ap.parse_args()
    clients = [int(c) for c in args.clients.split(",")]
    with tempfile.TemporaryDirectory(prefix="intellimove-service-bench-") as tmp:
        t0 = time.perf_counter()
        maps = prepare(Path(tmp), args.data)
        port = free_port()
        server = subprocess.Popen([sys.executable, "-m", "intellimove", "serve", *map(str, maps.values()),
                                   "--port", str(port)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=ROOT,
                                  env={**os.environ, "PYTHONUNBUFFERED": "1"})
        try:
            assert server.stdout is not None
            for line in server.stdout:
                if line.startswith(b"serving"):
                    break
            else:
                raise SystemExit("the server did not start")
            print(f"maps ready and served in {time.perf_counter() - t0:.0f} s; server pid {server.pid}, port {port}")
            import httpx

            lines, checks = asyncio.run(bench(port, server.pid, maps, clients, args.duration))
            print("\n".join(lines))
            doors, objects = expected_state(checks)
            base = f"http://127.0.0.1:{port}/api/v1/maps/office"
            live = {"doors": httpx.get(base + "/doors").json()["doors"],
                    "objects": httpx.get(base + "/objects").json()["objects"]}
            problems = verify(doors, objects, live)
        finally:
            server.send_signal(signal.SIGTERM)
            server.wait(timeout=120)
        smap = load_bundle(maps["office"])
        from intellimove.io.bundle import door_json, object_json

        problems += verify(doors, objects, {"doors": [door_json(d) for d in smap.doors.values()],
                                            "objects": [object_json(o) for o in smap.objects.values()]})
        n = len(checks["edits"]) + len(checks["events"])
        print(f"\nacknowledged changes checked: {len(checks['edits'])} edits, {len(checks['events'])} detection "
              f"events ({n} in all), over HTTP and in the folder after the server stopped: "
              + ("all present" if not problems else f"{len(problems)} MISSING: " + "; ".join(problems[:5])))


if __name__ == "__main__":
    main()
