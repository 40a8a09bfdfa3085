"""The page (``src/intellimove/service/page/``) in a real headless Chromium against a real server on
loopback: Playwright drives Debian's ``chromium`` (never a browser download). The page exposes what
it drew as ``window.intellimove`` (app.js says what), so the tests compare the drawn plan with the
API's waypoints instead of reading pixels.

Set ``INTELLIMOVE_PAGE_SHOTS=DIR`` to save the screenshots the docs show (docs/img/).
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from urllib.parse import quote

import httpx
import pytest

from servicekit import LiveServer, tiny_bundle

sync_api = pytest.importorskip("playwright.sync_api", reason="the page tests need playwright (pip install '.[test]')")


def _chromium() -> str | None:
    for candidate in (os.environ.get("INTELLIMOVE_CHROMIUM"), shutil.which("chromium"), "/usr/bin/chromium",
                      shutil.which("chromium-browser")):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


CHROMIUM = _chromium()
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium to drive (apt-get install chromium; .ci/run installs it where it can)")

RMF = (Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "buildings" / "rmf").resolve()
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--disable-dev-shm-usage"]
TOKEN = "page-token-0123456789abcdef"
SHOTS = os.environ.get("INTELLIMOVE_PAGE_SHOTS")
WAIT = 15_000  # ms: the longest any one step may take


def shot(page, name: str) -> None:
    if SHOTS:
        page.wait_for_timeout(500)  # the zoom to the route has ended
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(SHOTS) / name))


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield b
        b.close()


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """The example office (furnished) and, when the shared data is there, the Open-RMF hotel,
    served with the page and no token."""
    from intellimove.io.building import save_building
    from intellimove.io.bundle import save_bundle
    from intellimove.live import MapService
    from intellimove.pipeline import example_office_path, import_building, import_floorplan
    from intellimove.service import create_app, page_folder

    root = tmp_path_factory.mktemp("page")
    smap, _ = import_floorplan(example_office_path(), furnished=True, seed=0)
    services = {"office": MapService(save_bundle(smap, root / "office"))}
    if RMF.is_dir():
        building, _ = import_building(RMF / "hotel" / "hotel.building.yaml")
        save_building(building, root / "hotel")
        services["hotel"] = MapService(root / "hotel")
    with LiveServer(create_app(services, page=page_folder())) as server:
        yield server
    for s in services.values():
        s.close()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    pg = context.new_page()
    pg.set_default_timeout(WAIT)
    errors: list[str] = []
    pg.on("pageerror", lambda e: errors.append(str(e)))
    yield pg
    context.close()
    assert not errors, errors


def open_map(page, url: str) -> None:
    page.goto(url)
    page.wait_for_function("window.intellimove && window.intellimove.state.live")


def api(server, name: str) -> httpx.Client:
    return httpx.Client(base_url=f"{server.url}/api/v1/maps/{name}", timeout=30)


def as_latlng(waypoints) -> list[list[float]]:
    return [[y, x] for x, y in waypoints]


def close_to(a, b, tol: float = 1e-9) -> bool:
    return len(a) == len(b) and all(abs(p - q) <= tol for u, v in zip(a, b, strict=True)
                                    for p, q in zip(u, v, strict=True))


def room(layout, name: str) -> dict:
    return next(r for r in layout["rooms"] if r["name"] == name)


def test_plan_from_a_clicked_start(page, served):
    c = api(served, "office")
    layout = c.get("/layout").json()
    open_map(page, served.url + "/")  # the first map at /
    assert page.locator(".im-grid").count() == 1 and page.locator(".im-rooms").count() == 1
    assert page.locator(".im-room").count() == len(layout["rooms"])
    assert page.locator(".im-door").count() == len(layout["doors"])
    assert page.locator(".im-obj").count() == len(layout["objects"])
    ax, ay = room(layout, "office 1")["anchor"]
    (x, y), (mx, my) = page.evaluate('''([x, y]) => {  // a point of office 1 with no marker on it
        for (let d = 1; d < 40; d += 0.25) for (const [u, v] of [[0, -d], [d, 0], [0, d], [-d, 0]]) {
            const [px, py] = window.intellimove.pointOf(x + u, y + v);
            const el = document.elementFromPoint(px, py);
            if (el && !el.closest(".leaflet-marker-icon")) return [[px, py], [x + u, y + v]]; } }''', [ax, ay])
    page.mouse.click(x, y)  # the start: a click on the map
    start = page.evaluate("window.intellimove.state.start")["xy"]
    assert math.hypot(start[0] - mx, start[1] - my) < 0.2, (start, mx, my)
    assert page.input_value("#start") == f"{start[0]:.2f}, {start[1]:.2f}"
    page.fill("#goal", "desk in office 3")
    page.press("#goal", "Enter")  # the keyboard plans
    page.wait_for_function("window.intellimove.state.plan")
    drawn = page.evaluate("window.intellimove.state.drawn")[""]
    truth = c.post("/plan", json={"goal": "desk in office 3", "start": {"xy": start}}).json()
    assert close_to(drawn, as_latlng(truth["waypoints"])) and len(drawn) > 2
    summary = page.inner_text("#plan-summary")
    assert f"{truth['cost_m']:.1f} m" in summary and "office 1 → " in summary and summary.count("office 3") >= 1
    shot(page, "page-office.png")

    # an unknown goal: the service's one line and its suggestions, one click away
    page.fill("#goal", "desk in ofice 3")
    page.press("#goal", "Enter")
    page.wait_for_selector("#suggestions")
    assert "closest" in page.inner_text("#error-text")
    page.locator("#suggestions button", has_text="desk in office 3").first.click()
    page.wait_for_function("(window.intellimove.state.plan || {goal: {}}).goal.text === 'desk in office 3'")

    # a discovery: the ranked rooms and the visiting order
    page.fill("#goal", "toaster")
    page.press("#goal", "Enter")
    page.wait_for_selector("#visiting li")
    assert page.locator("#ranked li").count() >= 3 and "kitchen" in page.inner_text("#ranked")

    # a phone's width: the map and the goal box, nothing wider than the screen
    page.set_viewport_size({"width": 390, "height": 844})
    page.wait_for_timeout(200)
    box = page.locator("#map").bounding_box()
    assert box["width"] >= 380 and box["height"] >= 300
    assert page.locator("#goal").is_visible()
    assert page.evaluate("document.documentElement.scrollWidth") <= 390
    page.fill("#goal", "desk in office 3")
    page.press("#goal", "Enter")
    page.wait_for_function("window.intellimove.state.plan.goal.text === 'desk in office 3'")
    shot(page, "page-phone.png")


def test_edits_through_the_page(page, served):
    c = api(served, "office")
    layout = c.get("/layout").json()
    start = room(layout, "lobby 1")["anchor"]
    goal = "desk in office 3"
    body = {"goal": goal, "start": {"xy": start}}
    first = c.post("/plan", json=body).json()
    # a door on the route whose closing leaves another route
    door = next(int(n.split(":")[1]) for n in first["semantic_path"] if n.startswith("door:")
                and c.post("/plan", json={**body, "closed": [int(n.split(":")[1])]}).status_code == 200)
    open_map(page, served.url + "/maps/office")
    page.fill("#start", f"{start[0]}, {start[1]}")
    page.fill("#goal", goal)
    page.press("#goal", "Enter")
    page.wait_for_function("window.intellimove.state.plan")
    assert page.evaluate("window.intellimove.state.plan.semantic_path") == first["semantic_path"]
    try:
        page.locator(f'[data-door="{door}"]').click()  # close it
        page.wait_for_function(f"window.intellimove.doorOpen({door}) === false")
        assert next(d for d in c.get("/doors").json()["doors"] if d["id"] == door)["open"] is False
        assert page.locator(f'[data-door="{door}"].closed').count() == 1
        page.wait_for_selector("#stale", state="visible")  # the plan shown was made before
        page.press("#goal", "Enter")
        page.wait_for_function("!window.intellimove.state.planStale")
        again = page.evaluate("window.intellimove.state.plan")
        assert f"door:{door}" not in again["semantic_path"]
        truth = c.post("/plan", json=body).json()
        assert again["semantic_path"] == truth["semantic_path"]
        assert close_to(page.evaluate("window.intellimove.state.drawn")[""], as_latlng(truth["waypoints"]))
    finally:
        c.post(f"/doors/{door}", json={"state": "open"})
    page.wait_for_function(f"window.intellimove.doorOpen({door}) === true")  # and back, through the stream

    # drag an object: the service moves it
    def on_top(o) -> bool:  # its marker is what a press at its place reaches
        return page.evaluate('''([id, x, y]) => { const [px, py] = window.intellimove.pointOf(x, y);
            const el = document.elementFromPoint(px, py); const m = el && el.closest("[data-object]");
            return Boolean(m) && m.dataset.object === id; }''', [o["id"], o["x"], o["y"]])

    plant = next(o for o in layout["objects"] if o["label"] == "plant" and on_top(o))
    x, y = page.evaluate("([x, y]) => window.intellimove.pointOf(x, y)", [plant["x"], plant["y"]])
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x + 10, y + 4, steps=4)
    page.mouse.move(x + 20, y + 8, steps=4)
    page.mouse.up()
    page.wait_for_function(f"window.intellimove.state.version > {again['version'] + 1}")
    moved = next(o for o in c.get("/objects").json()["objects"] if o["id"] == plant["id"])
    assert moved["x"] > plant["x"] + 0.2 and moved["y"] < plant["y"] - 0.05, (plant, moved)
    assert close_to([page.evaluate(f"window.intellimove.objectLatLng({json.dumps(plant['id'])})")],
                    [[moved["y"], moved["x"]]], tol=1e-3)

    # rename a room and set its category
    office = room(layout, "office 19")
    page.locator(f'.im-room[data-room="{office["id"]}"]').click()
    page.fill("#room-name", "lab 7")
    page.select_option("#room-category", "lab")
    page.click("#room-form button[type=submit]")
    label = f"""document.querySelector('.im-room[data-room="{office["id"]}"]').textContent"""
    page.wait_for_function(label + ".includes('lab 7')")
    got = next(r for r in c.get("/rooms").json()["rooms"] if r["id"] == office["id"])
    assert (got["name"], got["category"]) == ("lab 7", "lab")
    page.wait_for_selector("#goal-names option[value='lab 7']", state="attached")  # the goal box knows it now
    c.patch(f"/rooms/{office['id']}", json={"name": "office 19", "category": "office"})
    page.wait_for_function(label + ".includes('office 19')")


def detection_lines(layout, moved: str, new_xy: tuple[float, float], sensor_at: list[float]) -> str:
    """Frames of a sensor in the middle of a room: everything within range seen where it is but
    ``moved``, whose old place is seen empty and which shows up at ``new_xy`` from frame 6 on."""
    sx, sy = sensor_at
    sensor = {"x": sx, "y": sy, "yaw": 0.0, "fov": 6.28, "range": 12.0}
    lines = []
    for k in range(1, 15):
        t = 0.25 * k
        for o in layout["objects"]:
            if o["id"] != moved and math.hypot(o["x"] - sx, o["y"] - sy) <= 12.0:
                lines.append({"time": t, "frame": k, "sensor": sensor, "label": o["label"], "confidence": 0.9,
                              "position": {"frame": "map", "x": o["x"], "y": o["y"]}})
        if k > 5:
            label = next(o["label"] for o in layout["objects"] if o["id"] == moved)
            lines.append({"time": t, "frame": k, "sensor": sensor, "label": label, "confidence": 0.9,
                          "position": {"frame": "map", "x": new_xy[0], "y": new_xy[1]}})
        else:
            lines.append({"time": t, "frame": k, "sensor": sensor})
    return "\n".join(json.dumps(line) for line in lines) + "\n"


def test_detections_move_markers_without_a_reload(page, served):
    c = api(served, "office")
    layout = c.get("/layout").json()
    conference = room(layout, "conference room 1")
    board = next(o for o in layout["objects"] if o["label"] == "whiteboard")
    open_map(page, served.url + "/maps/office")
    page.evaluate("window.__same_page = true")
    assert close_to([page.evaluate("window.intellimove.objectLatLng('whiteboard#1')")], [[board["y"], board["x"]]])
    page.fill("#start", "office 1")
    page.fill("#goal", "whiteboard")
    page.press("#goal", "Enter")
    page.wait_for_function("window.intellimove.state.plan")
    new = (conference["anchor"][0] + 1.0, conference["anchor"][1] - 1.5)
    r = c.post("/detections", content=detection_lines(layout, board["id"], new, conference["anchor"])).json()
    kinds = {(e["kind"], e.get("id") or e["object"]["id"]) for e in r["events"]}
    assert ("object_removed", board["id"]) in kinds and ("object_added", board["id"]) in kinds, r["events"]
    placed = next(e["object"] for e in r["events"] if e["kind"] == "object_added" and e["object"]["id"] == board["id"])
    page.wait_for_function(f"""(() => {{ const p = window.intellimove.objectLatLng('whiteboard#1');
        return p && Math.abs(p[0] - {placed['y']}) < 1e-6 && Math.abs(p[1] - {placed['x']}) < 1e-6; }})()""")
    assert page.evaluate("window.intellimove.state.planStale") is True
    assert page.locator("#stale").is_visible()
    assert page.evaluate("window.__same_page") is True  # no reload
    assert page.evaluate("window.intellimove.state.version") == r["version"]
    # another client adds an object, then removes it: the marker appears and goes
    added = c.post("/objects", json={"label": "printer", "x": new[0] - 2.0, "y": new[1]}).json()["object"]
    page.wait_for_selector(f'[data-object="{added["id"]}"]')
    assert "printer" in page.inner_text("#log")
    assert c.delete("/objects/" + quote(added["id"], safe="")).status_code == 200
    page.wait_for_selector(f'[data-object="{added["id"]}"]', state="detached")
    assert page.evaluate("window.__same_page") is True


@pytest.mark.skipif(not RMF.is_dir(), reason=f"shared RMF buildings not found at {RMF}")
def test_hotel_floors_and_a_plan_to_l3(page, served):
    c = api(served, "hotel")
    open_map(page, served.url + "/maps/hotel")
    assert page.evaluate("window.intellimove.state.floor") == "L1"
    assert page.locator(".im-conn[data-connector='Lift1']").count() == 1  # lifts marked on each floor
    page.select_option("#floor-select", "L3")
    page.wait_for_function("window.intellimove.state.floor === 'L3'")
    assert page.locator(".im-conn[data-connector='Lift2']").count() == 1
    l3 = c.get("/layout?floor=L3").json()
    assert page.locator(".im-room").count() == len(l3["rooms"])
    assert page.locator("#goal-names option[value='master suite on L3']").count() == 1
    page.fill("#start", "lobby")
    page.fill("#goal", "master suite on L3")
    page.press("#goal", "Enter")
    page.wait_for_function("window.intellimove.state.plan")
    truth = c.post("/plan", json={"goal": "master suite on L3", "start": {"name": "lobby"}}).json()
    legs = {leg["floor"]: leg for leg in truth["legs"]}
    assert truth["goal_floor"] == "L3" and set(legs) == {"L1", "L3"}
    assert page.evaluate("window.intellimove.state.floor") == "L3"
    assert close_to(page.evaluate("window.intellimove.state.drawn")["L3"], as_latlng(legs["L3"]["waypoints"]))
    assert "Lift2 (lift): L1 → L3" in page.inner_text("#transitions")
    assert "master suite" in page.inner_text("#plan-summary")
    shot(page, "page-hotel.png")
    page.click("#legs button[data-floor='L1']")
    page.wait_for_function("window.intellimove.state.floor === 'L1' && window.intellimove.state.drawn.L1")
    assert close_to(page.evaluate("window.intellimove.state.drawn")["L1"], as_latlng(legs["L1"]["waypoints"]))
    # a closed lift: the plan takes the other one
    page.click("#options summary")
    page.check("#connectors input[value='Lift2']")
    page.press("#goal", "Enter")
    page.wait_for_function("window.intellimove.state.plan.transitions[0].name === 'Lift1'")


def test_a_wrong_token_sees_nothing(browser, tmp_path):
    from intellimove.live import MapService
    from intellimove.service import create_app, page_folder

    service = MapService(tiny_bundle(tmp_path / "two"))
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    pg = context.new_page()
    pg.set_default_timeout(WAIT)
    answered: list[tuple[str, int]] = []
    pg.on("response", lambda r: answered.append((r.url, r.status)))
    try:
        with LiveServer(create_app({"two": service}, token=TOKEN, page=page_folder())) as server:
            pg.goto(server.url + "/maps/two")
            pg.wait_for_selector("#gate", state="visible")
            assert pg.locator("#app").is_hidden()
            pg.fill("#token-input", "not-the-token-at-all")
            pg.press("#token-input", "Enter")
            pg.wait_for_function("document.getElementById('gate-message').textContent.includes('Wrong or missing')")
            assert pg.locator("#app").is_hidden() and pg.locator("#gate").is_visible()
            assert pg.locator(".leaflet-marker-icon, .leaflet-image-layer").count() == 0
            assert not [u for u, s in answered if "/api/v1/" in u and s == 200], answered
            # the right one opens the map, and the tab keeps it across a reload
            pg.fill("#token-input", TOKEN)
            pg.press("#token-input", "Enter")
            pg.wait_for_function("window.intellimove.state.live")
            assert pg.locator(".im-room").count() == 2 and pg.locator("#gate").is_hidden()
            pg.reload()
            pg.wait_for_function("window.intellimove.state.live")
            assert pg.locator("#gate").is_hidden()
    finally:
        context.close()
        service.close()
