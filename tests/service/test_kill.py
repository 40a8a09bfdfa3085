"""``kill -9`` of a real server during a stream of edits: every acknowledged change survives."""

from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import httpx
import pytest

from intellimove.io.bundle import load_bundle
from intellimove.io.journal import map_version
from intellimove.io.mapserver import load_map
from intellimove.live import MapService
from servicekit import tiny_bundle

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_server(folder: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "intellimove", "serve", str(folder), "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"the server exited: {proc.stderr.read().decode() if proc.stderr else ''}")
        try:
            if httpx.get(url + "/healthz", timeout=1).status_code == 200:
                return proc, url
        except httpx.TransportError:
            time.sleep(0.05)
    proc.kill()
    raise RuntimeError("the server did not start in 60 s")


def edit(rng: random.Random, state: dict, k: int) -> tuple[str, str, dict | None, dict]:
    """A random edit (method, route, body) and the state after it (``state``: door + objects)."""
    new = {"door": state["door"], "objects": dict(state["objects"])}
    roll = rng.random()
    extra = sorted(o for o in state["objects"] if o.startswith("plant"))
    if roll < 0.3:
        new["door"] = not state["door"]
        return "POST", "/doors/1", {"state": "open" if new["door"] else "closed"}, new
    if roll < 0.6 or not extra:
        x, y = round(rng.uniform(0.5, 5.5), 3), round(rng.uniform(0.5, 3.5), 3)
        if 2.9 < x < 3.2:
            x = 2.5
        oid = f"plant#{k}"
        new["objects"][oid] = (x, y)
        return "POST", "/objects", {"label": "plant", "x": x, "y": y, "id": oid}, new
    if roll < 0.85:
        oid = rng.choice(extra)
        x, y = round(rng.uniform(0.5, 2.5), 3), round(rng.uniform(0.5, 3.5), 3)
        new["objects"][oid] = (x, y)
        return "PATCH", f"/objects/{oid.replace('#', '%23')}", {"x": x, "y": y}, new
    oid = rng.choice(extra)
    del new["objects"][oid]
    return "DELETE", f"/objects/{oid.replace('#', '%23')}", None, new


def observed(folder: Path) -> dict:
    smap = load_bundle(folder)
    return {"door": smap.doors[1].is_open,
            "objects": {o.id: (o.x, o.y) for o in smap.objects.values() if o.id.startswith("plant")}}


@pytest.mark.skipif(os.name != "posix", reason="kill -9 is a POSIX signal")
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kill_minus_nine_loses_no_acknowledged_change(tmp_path, seed):
    folder = tiny_bundle(tmp_path / "two")
    proc, url = start_server(folder)
    rng = random.Random(seed)
    killer = threading.Timer(rng.uniform(0.3, 1.5), lambda: proc.send_signal(signal.SIGKILL))
    state = {"door": True, "objects": {}}
    acknowledged = [state]
    in_flight = None
    with httpx.Client(base_url=url + "/api/v1/maps/two", timeout=10) as client:
        killer.start()
        for k in range(100_000):
            method, route, body, after = edit(rng, state, k)
            in_flight = after
            try:
                r = client.request(method, route, json=body)
            except httpx.TransportError:
                break
            assert r.status_code in (200, 201), r.text
            state = after
            acknowledged.append(state)
            in_flight = None
    killer.join()
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert len(acknowledged) > 5, "the server was killed before it acknowledged anything"
    # the folder holds every acknowledged change (and at most the one in flight), whole
    got = observed(folder)
    assert got in (state, in_flight), (len(acknowledged), got, state)
    n = len(acknowledged) - 1
    assert map_version(load_bundle(folder)) in (n, n + 1)
    assert load_map(folder / "map.yaml").shape == load_bundle(folder).grid.shape  # map_server still loads it
    # a restarted service resumes from there, and goes on
    again = MapService(folder)
    assert again.version == map_version(load_bundle(folder))
    again.set_door(1, not got["door"])
    assert observed(folder)["door"] is (not got["door"])
