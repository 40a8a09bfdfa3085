/* IntelliMove's page: a client of the service's /api/v1 routes, nothing more (docs/service.md).
 *
 * The map is Leaflet (vendor/leaflet) with L.CRS.Simple: a LatLng is (y, x) in metres in the
 * map frame of the floor shown. The grid and the rooms are two image overlays (grid.png and
 * rooms.png, downsampled by the service), so the largest floor is two images, never a DOM
 * element per cell; room names, doors, objects, lifts and stairs are markers.
 *
 * For tests and tools the page exposes `window.intellimove`:
 *   ready         a Promise, resolved once the first floor is drawn and the event stream asked for
 *   state         {map, kind, floor, floors, version, live, start, plan, planStale, drawn, error}
 *                 where `drawn` maps a floor ("" on a floor's map) to the [lat, lng] points of the
 *                 plan's line drawn there, read back from the Leaflet polyline
 *   map           the Leaflet map
 *   objectLatLng(id) / doorOpen(id)  what the markers of the floor shown say now (null: none)
 *   pointOf(x, y) the page pixel of a map point (to click it)
 */
(function () {
  "use strict";

  const TOKEN_KEY = "intellimove.token";
  const $ = (id) => document.getElementById(id);
  let token = sessionStorage.getItem(TOKEN_KEY);
  let readyResolve;
  const ready = new Promise((resolve) => { readyResolve = resolve; });

  const state = {
    map: null, kind: null, floor: null, floors: [], version: 0, live: false,
    start: null, plan: null, planStale: false, drawn: {}, error: null, categories: [],
  };
  const layouts = new Map();         // floor key ("" for a floor's map) -> the layout JSON, kept current
  const images = new Map();          // "grid:F" / "rooms:F" -> blob URL
  let lmap = null;
  let layers = null;                 // the Leaflet layers of the floor shown
  let markers = { objects: new Map(), doors: new Map(), rooms: new Map() };
  let dragging = null;               // the id of the object being dragged (events wait for its drop)
  let socket = null;
  let retry = 500;
  let lastPlanBody = null;

  class Denied extends Error {}
  class ApiError extends Error {
    constructor(status, message) { super(message); this.status = status; }
  }

  const key = (floor) => floor || "";
  const apiMap = () => "/api/v1/maps/" + encodeURIComponent(state.map);
  const floorQuery = (floor) => (floor ? "?floor=" + encodeURIComponent(floor) : "");
  const fmt = (v, d = 1) => (typeof v === "number" ? v.toFixed(d) : "?");

  // --- HTTP -------------------------------------------------------------------------------------
  async function api(path, { method = "GET", body, blob = false } = {}) {
    const headers = {};
    if (token) headers.Authorization = "Bearer " + token;
    if (body !== undefined) headers["Content-Type"] = "application/json";
    let r;
    try {
      r = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
    } catch (err) {
      throw new ApiError(0, "the service does not answer (" + err.message + ")");
    }
    if (r.status === 401) {
      denied();
      throw new Denied("wrong or missing token");
    }
    if (blob && r.ok) return r.blob();
    let doc = null;
    try { doc = await r.json(); } catch (_) { doc = null; }
    if (!r.ok) throw new ApiError(r.status, (doc && doc.error) || "HTTP " + r.status);
    return doc;
  }

  // --- the token -------------------------------------------------------------------------------
  function denied() {
    const hadToken = Boolean(token);
    token = null;
    sessionStorage.removeItem(TOKEN_KEY);
    teardown();
    $("app").hidden = true;
    $("fatal").hidden = true;
    $("gate").hidden = false;
    $("gate-message").textContent = hadToken
      ? "Wrong or missing token: the service refused it. Nothing of the map is shown."
      : "Enter the token the service was started with (wrong or missing token: nothing of the map is shown).";
    setStatus("wrong or missing token", "down");
    $("token-input").value = "";
    $("token-input").focus();
  }

  $("token-form").addEventListener("submit", (e) => {
    e.preventDefault();
    token = $("token-input").value.trim();
    if (token) sessionStorage.setItem(TOKEN_KEY, token);
    $("gate").hidden = true;
    boot();
  });

  function teardown() {
    if (socket) { socket.onclose = null; socket.close(); socket = null; }
    if (lmap) { lmap.remove(); lmap = null; }
    for (const url of images.values()) URL.revokeObjectURL(url);
    images.clear();
    layouts.clear();
    markers = { objects: new Map(), doors: new Map(), rooms: new Map() };
    layers = null;
    Object.assign(state, { map: null, floor: null, plan: null, drawn: {}, live: false });
  }

  function setStatus(text, kind) {
    const s = $("status");
    s.textContent = text;
    s.className = "status" + (kind ? " " + kind : "");
  }

  // --- start ---------------------------------------------------------------------------------------
  async function boot() {
    let maps;
    try {
      maps = (await api("/api/v1/maps")).maps;
    } catch (err) {
      if (!(err instanceof Denied)) fatal("Cannot list the maps: " + err.message);
      return;
    }
    const wanted = decodeURIComponent((location.pathname.match(/^\/maps\/([^/]+)/) || [])[1] || "");
    const chosen = wanted ? maps.find((m) => m.name === wanted) : maps[0];
    if (!chosen) {
      fatal(wanted ? `No map “${wanted}” here. Maps: ${maps.map((m) => m.name).join(", ") || "none"}.`
                   : "This service serves no map.");
      return;
    }
    const sel = $("map-select");
    sel.replaceChildren(...maps.map((m) => new Option(m.name, m.name, false, m.name === chosen.name)));
    $("map-pick").hidden = maps.length < 2;
    $("map-name").textContent = maps.length < 2 ? chosen.name : "";
    Object.assign(state, { map: chosen.name, kind: chosen.kind, floors: chosen.floors || [], version: chosen.version });
    document.title = "IntelliMove · " + chosen.name;
    try {
      const floors = state.kind === "building" ? state.floors : [null];
      const docs = await Promise.all(floors.map((f) => api(apiMap() + "/layout" + floorQuery(f))));
      docs.forEach((doc, i) => layouts.set(key(floors[i]), doc));
      state.version = Math.min(...docs.map((d) => d.version));
      state.categories = docs[0].categories;
      setupForm();
      $("app").hidden = false;
      makeMap();
      const asked = new URLSearchParams(location.search).get("floor");
      await showFloor(state.kind === "building" ? (floors.includes(asked) ? asked : floors[0]) : null, true);
      connect();
      if (window.innerWidth > 760 && !$("goal").value) $("goal").focus();
      readyResolve(true);
    } catch (err) {
      if (!(err instanceof Denied)) fatal("Cannot load the map: " + err.message);
    }
  }

  function fatal(text) {
    $("fatal").textContent = text;
    $("fatal").hidden = false;
    state.error = text;
    setStatus("error", "down");
  }

  $("map-select").addEventListener("change", (e) => {
    location.href = "/maps/" + encodeURIComponent(e.target.value);
  });
  $("floor-select").addEventListener("change", (e) => { showFloor(e.target.value, false); });

  // --- the form ------------------------------------------------------------------------------------
  function setupForm() {
    const building = state.kind === "building";
    $("floor-pick").hidden = !building;
    $("floor-select").replaceChildren(...state.floors.map((f) => new Option(f, f)));
    for (const el of document.querySelectorAll(".floor-only")) el.hidden = building;
    for (const el of document.querySelectorAll(".building-only")) el.hidden = !building;
    const names = new Map();
    for (const doc of layouts.values()) for (const c of doc.connectors) names.set(c.name, c);
    $("connectors").replaceChildren(...[...names.values()].map((c) => {
      const label = document.createElement("label");
      label.className = "check";
      const box = document.createElement("input");
      box.type = "checkbox";
      box.value = c.name;
      box.addEventListener("change", () => refreshConnectors());
      label.append(box, ` ${c.name} (${c.type})`);
      return label;
    }));
    if (!names.size) $("connectors").textContent = "none on this building";
    $("room-category").replaceChildren(...state.categories.map((c) => new Option(c, c)));
    refreshNames();
  }

  function namesOf(doc) {
    if (!doc._edited) return doc.names;
    const rooms = new Map(doc.rooms.map((r) => [r.id, r]));
    const out = new Set([...doc.rooms.map((r) => r.name).sort(), ...[...new Set(doc.rooms.map((r) => r.category))].sort()]);
    for (const o of [...doc.objects].sort((a, b) => a.label.localeCompare(b.label))) out.add(o.label);
    for (const o of doc.objects) if (rooms.has(o.room)) out.add(`${o.label} in ${rooms.get(o.room).name}`);
    return [...out];
  }

  let namesTimer = null;
  function namesSoon() {  // a detection stream changes many objects: rebuild the lists once for them
    if (namesTimer === null) namesTimer = setTimeout(() => { namesTimer = null; refreshNames(); }, 250);
  }

  function refreshNames() {
    const goal = new Set();
    const rooms = new Set();
    if (state.kind === "building") {
      const floorsOf = new Map();
      for (const [f, doc] of layouts) {
        for (const n of namesOf(doc)) {
          goal.add(n);
          if (!floorsOf.has(n)) floorsOf.set(n, []);
          floorsOf.get(n).push(f);
        }
      }
      // a name on several floors is also offered with its floor ("master suite on L3")
      for (const [n, fs] of floorsOf) if (fs.length > 1) for (const f of fs) goal.add(`${n} on ${f}`);
    } else {
      const doc = layouts.get("");
      for (const n of namesOf(doc)) goal.add(n);
      for (const r of doc.rooms) { rooms.add(r.name); rooms.add(r.category); }
    }
    const options = (set) => [...set].slice(0, 3000).map((n) => { const o = document.createElement("option"); o.value = n; return o; });
    $("goal-names").replaceChildren(...options(goal));
    $("room-names").replaceChildren(...options(rooms));
  }

  // --- the map -------------------------------------------------------------------------------------
  function makeMap() {
    lmap = L.map("map", { crs: L.CRS.Simple, zoomSnap: 0.25, zoomDelta: 0.5, wheelPxPerZoomLevel: 90,
                          minZoom: -6, maxZoom: 8, attributionControl: true, keyboard: true });
    lmap.attributionControl.setPrefix("Leaflet");
    lmap.on("click", (e) => setStartPoint(e.latlng.lng, e.latlng.lat, state.floor));
    lmap.on("zoomend moveend", declutter);
  }

  function bounds(doc) {
    const [x0, x1, y0, y1] = doc.grid.extent;
    return L.latLngBounds([y0, x0], [y1, x1]);
  }

  function gridBounds(doc) {
    // grid.png is padded to a whole number of steps at its right and bottom (smaller y) edges
    const g = doc.grid;
    const cell = g.resolution * g.step;
    const [x0, , , y1] = g.extent;
    return L.latLngBounds([y1 - Math.ceil(g.height / g.step) * cell, x0], [y1, x0 + Math.ceil(g.width / g.step) * cell]);
  }

  async function image(which, floor, fresh) {
    const k = which + ":" + key(floor);
    if (images.has(k) && !fresh) return images.get(k);
    const blob = await api(apiMap() + "/" + which + ".png" + floorQuery(floor), { blob: true });
    if (images.has(k)) URL.revokeObjectURL(images.get(k));
    const url = URL.createObjectURL(blob);
    images.set(k, url);
    return url;
  }

  async function showFloor(floor, first) {
    const doc = layouts.get(key(floor));
    const [grid, rooms] = await Promise.all([image("grid", floor), image("rooms", floor)]);
    const refit = first || !layers || layers.extent !== doc.grid.extent.join();
    if (layers) layers.group.remove();
    state.floor = floor;
    $("floor-select").value = floor || "";
    if (state.kind === "building") {
      const u = new URL(location.href);
      u.searchParams.set("floor", floor);
      history.replaceState(null, "", u);
    }
    if (refit) {  // the view first: markers get their elements once the map has one
      lmap.setMaxBounds(bounds(doc).pad(0.5));
      lmap.fitBounds(bounds(doc), { padding: [10, 10] });
    }
    const group = L.layerGroup().addTo(lmap);
    layers = {
      group, extent: doc.grid.extent.join(),
      grid: L.imageOverlay(grid, gridBounds(doc), { className: "im-grid", interactive: false }).addTo(group),
      rooms: L.imageOverlay(rooms, bounds(doc), { className: "im-rooms", interactive: false, opacity: 1 }).addTo(group),
      plan: L.layerGroup().addTo(group),
      marks: L.layerGroup().addTo(group),
      objects: L.layerGroup().addTo(group),
    };
    markers = { objects: new Map(), doors: new Map(), rooms: new Map() };
    for (const r of doc.rooms) roomMarker(r);
    for (const d of doc.doors) doorMarker(d);
    for (const o of doc.objects) objectMarker(o);
    for (const c of doc.connectors) connectorMarker(c);
    drawPlan();
    drawStart();
    declutter();
  }

  function declutter() {
    if (!lmap || !layers) return;
    const pxPerMetre = Math.pow(2, lmap.getZoom());
    const el = lmap.getContainer();
    el.classList.toggle("labels-off", pxPerMetre < 2);
    el.classList.toggle("small-marks", pxPerMetre < 10);
    // a room's name where it fits in the room (roughly: its width against the room's)
    for (const [id, m] of markers.rooms) {
      const r = roomById(id);
      const e = m.getElement();
      if (r && e) e.classList.toggle("cramped", r.name.length * 7 > 1.1 * roomWidth(r) * pxPerMetre);
    }
    // object labels where they do not crowd: few objects in view, or close enough to read them
    const view = lmap.getBounds();
    let inView = 0;
    for (const m of markers.objects.values()) if (view.contains(m.getLatLng())) inView += 1;
    el.classList.toggle("objlabels-off", inView > 80 && pxPerMetre < 28);
    el.classList.toggle("objects-faint", inView > 150 && pxPerMetre < 8);
  }

  function roomMarker(r) {
    const m = L.marker([r.anchor[1], r.anchor[0]], {
      icon: roomIcon(r), keyboard: true,
      title: `${r.name} (${r.category}): click to rename`, riseOnHover: true, zIndexOffset: -100,
    }).addTo(layers.marks);
    m.on("click", () => editRoom(r.id));
    m.getElement().dataset.room = r.id;
    markers.rooms.set(r.id, m);
  }

  function roomWidth(r) {
    if (r._width === undefined) {
      const xs = (r.polygon || []).map((p) => p[0]);
      r._width = xs.length ? Math.max(...xs) - Math.min(...xs) : Math.sqrt(r.area || 0);
    }
    return r._width;
  }

  function roomIcon(r) {
    const order = orderOf(r.id);
    const html = `<span>${order ? `<b class="order">${order}</b>` : ""}${escapeHtml(r.name)}</span>`;
    return L.divIcon({ className: "im-room", html, iconSize: null });
  }

  function doorMarker(d) {
    const m = L.marker([d.center[1], d.center[0]], {
      icon: doorIcon(d), keyboard: true,
      title: doorTitle(d), zIndexOffset: 200,
    }).addTo(layers.marks);
    m.on("click", () => toggleDoor(d.id));
    const el = m.getElement();
    el.dataset.door = d.id;
    el.dataset.open = d.open;
    el.setAttribute("role", "button");
    el.setAttribute("aria-label", doorTitle(d));
    markers.doors.set(d.id, m);
  }

  function doorIcon(d) {
    return L.divIcon({ className: "im-door" + (d.open ? "" : " closed"), html: "<span></span>", iconSize: [16, 16] });
  }

  function doorTitle(d) {
    return `door ${d.id}: ${d.open ? "open" : "closed"} (click to ${d.open ? "close" : "open"} it)`;
  }

  function objectMarker(o) {
    const html = `<span class="dot"></span><span class="lbl">${escapeHtml(o.label)}</span>`;
    const m = L.marker([o.y, o.x], {
      icon: L.divIcon({ className: "im-obj", html, iconSize: [10, 10] }), draggable: true, keyboard: true,
      title: `${o.id} (${o.label}): drag to move it`, autoPan: true,
    }).addTo(layers.objects);
    const el = m.getElement();
    el.dataset.object = o.id;
    m.on("dragstart", () => { dragging = o.id; });
    m.on("dragend", () => moveObject(o.id, m));
    markers.objects.set(o.id, m);
  }

  function connectorMarker(c) {
    const closed = closedConnectors().includes(c.name);
    const sign = c.type === "lift" ? "⇅" : "≣";
    const html = `<span>${sign} ${escapeHtml(c.name)}</span>`;
    const m = L.marker([c.y, c.x], {
      icon: L.divIcon({ className: "im-conn" + (closed ? " closed" : ""), html, iconSize: null }),
      title: `${c.name} (${c.type}) stops on ${c.floors.join(", ")}`, keyboard: false, zIndexOffset: 300,
    }).addTo(layers.marks);
    m.getElement().dataset.connector = c.name;
  }

  function refreshConnectors() {
    if (state.floor !== null) showFloor(state.floor, false);
  }

  function escapeHtml(s) {
    return String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c]);
  }

  // --- the start -----------------------------------------------------------------------------------
  function setStartPoint(x, y, floor) {
    const text = `${x.toFixed(2)}, ${y.toFixed(2)}` + (floor ? ` on ${floor}` : "");
    $("start").value = text;
    state.start = { xy: [Number(x.toFixed(2)), Number(y.toFixed(2))], floor: floor || null };
    drawStart();
  }

  function parseStart(text) {
    const m = text.match(/^\s*(-?\d+(?:\.\d+)?)\s*[, ]\s*(-?\d+(?:\.\d+)?)\s*(?:on\s+(.+?))?\s*$/);
    if (m) return { xy: [Number(m[1]), Number(m[2])], floor: m[3] || (state.kind === "building" ? state.floor : null) };
    return { name: text.trim() };
  }

  function drawStart() {
    if (!layers) return;
    if (layers.start) layers.start.remove();
    layers.start = null;
    const s = state.start;
    if (s && s.xy && key(s.floor) === key(state.floor)) {
      layers.start = L.marker([s.xy[1], s.xy[0]], {
        icon: L.divIcon({ className: "im-pin start", html: "<span>start</span>", iconSize: null }),
        interactive: false, keyboard: false, zIndexOffset: 1000,
      }).addTo(layers.group);
    }
  }

  // --- plans ---------------------------------------------------------------------------------------
  $("plan-form").addEventListener("submit", (e) => { e.preventDefault(); plan(); });
  $("replan").addEventListener("click", () => plan());
  $("start").addEventListener("change", () => {
    state.start = $("start").value.trim() ? parseStart($("start").value) : null;
    drawStart();
  });

  function listOf(id) {
    return $(id).value.split(",").map((s) => s.trim()).filter(Boolean);
  }

  function closedConnectors() {
    return [...document.querySelectorAll("#connectors input:checked")].map((b) => b.value);
  }

  async function plan() {
    const goal = $("goal").value.trim();
    const startText = $("start").value.trim();
    if (!goal || !startText) {
      showError(!goal ? "Type a goal first." : "Set the start: click the map or type a name.", []);
      (goal ? $("start") : $("goal")).focus();
      return;
    }
    const start = parseStart(startText);
    state.start = start;
    drawStart();
    const body = { goal, start: start.xy ? { xy: start.xy } : { name: start.name }, cost: $("cost").value };
    if (start.xy && start.floor) body.floor = start.floor;
    if (state.kind === "building") {
      body.closed = closedConnectors();
      body.stairs = $("stairs").checked;
    } else {
      body.avoid = listOf("avoid");
      body.forbid = listOf("forbid");
    }
    lastPlanBody = body;
    $("plan-button").disabled = true;
    try {
      const doc = await api(apiMap() + "/plan", { method: "POST", body });
      state.plan = doc;
      state.planStale = false;
      state.error = null;
      $("stale").hidden = true;
      showPlan(doc);
      const floors = planFloors(doc);
      if (state.kind === "building" && floors.length && !floors.includes(state.floor)) {
        await showFloor(floors[0], false);
      } else {
        drawPlan();
      }
      fitPlan();
    } catch (err) {
      if (err instanceof Denied) return;
      state.plan = null;
      state.drawn = {};
      drawPlan();
      showError(err.message, err.status === 404 ? suggestions(err.message, goal) : []);
    } finally {
      $("plan-button").disabled = false;
    }
  }

  function planFloors(doc) {
    return doc.legs ? doc.legs.map((l) => l.floor) : [null];
  }

  function legsOf(doc) {
    if (!doc) return [];
    if (doc.legs) return doc.legs;
    return [{ floor: null, waypoints: doc.waypoints, rooms: doc.rooms, semantic_path: doc.semantic_path, cost_m: doc.cost_m }];
  }

  function drawPlan() {
    if (!layers) return;
    layers.plan.clearLayers();
    state.drawn = {};
    const legs = legsOf(state.plan);
    for (const leg of legs) {
      if (key(leg.floor) !== key(state.floor) || !leg.waypoints || !leg.waypoints.length) continue;
      const pts = leg.waypoints.map(([x, y]) => [y, x]);
      L.polyline(pts, { color: "#ffffff", weight: 9, opacity: 0.9, interactive: false }).addTo(layers.plan);
      const line = L.polyline(pts, { color: state.planStale ? "#8a8f98" : "#0b57d0", weight: 5, opacity: 1,
                                     interactive: false, dashArray: state.planStale ? "8 8" : null,
                                     className: "im-path" }).addTo(layers.plan);
      state.drawn[key(leg.floor)] = line.getLatLngs().map((p) => [p.lat, p.lng]);
    }
    const last = legs[legs.length - 1];
    if (last && last.waypoints && last.waypoints.length && key(last.floor) === key(state.floor)) {
      const [x, y] = last.waypoints[last.waypoints.length - 1];
      L.marker([y, x], { icon: L.divIcon({ className: "im-pin goal", html: "<span>goal</span>", iconSize: null }),
                         interactive: false, keyboard: false, zIndexOffset: 900 }).addTo(layers.plan);
    }
    for (const [id, m] of markers.rooms) {
      const r = roomById(id);
      if (r) m.setIcon(roomIcon(r));
      m.getElement().dataset.room = id;
    }
  }

  function fitPlan() {
    // the route in view: on a small screen always, else when it is not in view already
    const pts = state.drawn[key(state.floor)];
    if (pts && pts.length > 1 && lmap) {
      const b = L.latLngBounds(pts);
      if (window.innerWidth <= 760 || !lmap.getBounds().contains(b)) {
        lmap.fitBounds(b.pad(0.15), { maxZoom: Math.max(lmap.getZoom(), lmap.getBoundsZoom(b) - 0.5) });
      }
    }
  }

  function orderOf(roomId) {
    const p = state.plan;
    if (!p || !p.visiting_order || !p.visiting_order.length || state.kind === "building") return 0;
    const k = p.visiting_order.indexOf(roomId);
    return k < 0 || k >= 12 ? 0 : k + 1;  // the first rooms of the tour are numbered on the map
  }

  function roomById(id, floor = state.floor) {
    const doc = layouts.get(key(floor));
    return doc ? doc.rooms.find((r) => r.id === id) : null;
  }

  function nodeName(node, floor) {
    const [kind, id] = [node.slice(0, node.indexOf(":")), node.slice(node.indexOf(":") + 1)];
    if (kind === "room") { const r = roomById(Number(id), floor); return r ? r.name : node; }
    if (kind === "object") {
      const doc = layouts.get(key(floor));
      const o = doc && doc.objects.find((q) => q.id === id);
      return o ? `${o.label} (${o.id})` : id;
    }
    return node;
  }

  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "class") e.className = v; else if (k.startsWith("data-")) e.setAttribute(k, v); else e[k] = v;
    }
    e.append(...children.filter((c) => c !== null && c !== undefined));
    return e;
  }

  function roomsLine(rooms) {
    const names = (rooms || []).map((r) => (typeof r === "string" ? r : r.name));
    const p = el("p", { class: "path" });
    names.forEach((n, i) => { if (i) p.append(" → "); p.append(el("span", { class: "step" }, n)); });
    return p;
  }

  function showPlan(doc) {
    $("result").hidden = false;
    $("plan-error").hidden = true;
    const out = el("div", { class: "out", id: "plan-summary" });
    const building = Boolean(doc.legs);
    const cost = building ? doc.cost : doc.cost_m;
    const targetFloor = building ? doc.goal_floor : null;
    out.append(el("h3", {}, "To " + nodeName(doc.target, targetFloor) + (targetFloor ? ` on ${targetFloor}` : "")));
    out.append(el("div", { class: "cost", "data-cost": cost }, `${fmt(cost, 1)} m`),
               el("div", { class: "hint" }, `${doc.mode} plan · made on version ${doc.version}` +
                  (doc.objective && doc.objective.kind === "time" ? " · cost: time" : "")));
    if (building) {
      const legs = el("ol", { id: "legs" });
      for (const leg of doc.legs) {
        const b = el("button", { type: "button", class: "link", "data-floor": leg.floor }, `show ${leg.floor}`);
        b.addEventListener("click", () => showFloor(leg.floor, false).then(fitPlan));
        legs.append(el("li", { "data-leg": leg.floor }, el("b", {}, leg.floor + ": "), (leg.rooms || []).join(" → "),
                       ` · ${fmt(leg.cost_m, 1)} m `, b));
      }
      out.append(el("h3", {}, "Legs"), legs);
      if (doc.transitions && doc.transitions.length) {
        out.append(el("h3", {}, "Transitions"),
                   el("ul", { id: "transitions" }, ...doc.transitions.map((t) =>
                     el("li", {}, `${t.name} (${t.type}): ${t.from_floor} → ${t.to_floor}` +
                        (t.cost !== undefined ? ` · ${fmt(t.cost, 0)} m equivalent` : "")))));
      }
    } else {
      out.append(el("h3", {}, "Through"), roomsLine(doc.rooms));
    }
    if (doc.ranked_rooms && doc.ranked_rooms.length) {
      out.append(el("h3", {}, "Likely rooms (discovery)"),
                 el("ol", { id: "ranked" }, ...doc.ranked_rooms.slice(0, 8).map((r) =>
                   el("li", {}, `${r.name} (${r.category}) · ${fmt(r.score, 3)}`))));
    }
    if (doc.visiting_order && doc.visiting_order.length) {
      const names = doc.visiting_order.map((id) => { const r = roomById(id, building ? doc.goal_floor : null); return r ? r.name : `room ${id}`; });
      out.append(el("h3", {}, "Visiting order"),
                 el("ol", { id: "visiting" }, ...names.slice(0, 20).map((n) => el("li", {}, n))),
                 names.length > 20 ? el("p", { class: "hint" }, `… and ${names.length - 20} more`) : null);
    }
    for (const n of doc.notes || []) out.append(el("p", { class: "hint" }, n));
    const path = building ? doc.legs.flatMap((l) => l.semantic_path) : doc.semantic_path;
    out.append(el("details", {}, el("summary", {}, "Semantic path"), el("p", { class: "ids", id: "semantic-path" }, path.join(" → "))));
    $("plan-out").replaceChildren(out);
  }

  function suggestions(message, goal) {
    const cut = message.search(/; closest[^:]*:/);
    if (cut < 0) return [];
    const quoted = (s) => [...s.matchAll(/'((?:[^'\\]|\\.)*)'|"((?:[^"\\]|\\.)*)"/g)].map((m) => m[1] ?? m[2]);
    const names = quoted(message.slice(cut));
    const before = quoted(message.slice(0, cut));
    const fragment = before.length > 1 && goal.includes(before[1]) ? before[1] : goal;
    return names.map((n) => goal.replace(fragment, n));
  }

  function showError(text, alternatives) {
    $("result").hidden = false;
    $("stale").hidden = true;
    $("plan-out").replaceChildren();
    const box = $("plan-error");
    box.hidden = false;
    state.error = text;
    box.replaceChildren(el("div", { id: "error-text" }, text));
    if (alternatives.length) {
      const row = el("div", { id: "suggestions" }, el("span", { class: "hint" }, "Did you mean: "));
      for (const a of alternatives) {
        const b = el("button", { type: "button", class: "link" }, a);
        b.addEventListener("click", () => { $("goal").value = a; plan(); });
        row.append(b);
      }
      box.append(row);
    }
  }

  function markStale(version) {
    if (!state.plan || state.planStale || version <= state.plan.version) return;
    state.planStale = true;
    $("stale").hidden = false;
    drawPlan();
  }

  // --- edits (every one through the API; the event stream brings them back) -------------------------------
  async function toggleDoor(id) {
    const doc = layouts.get(key(state.floor));
    const d = doc.doors.find((q) => q.id === id);
    if (!d) return;
    const body = { state: d.open ? "closed" : "open" };
    if (state.floor) body.floor = state.floor;
    try {
      const r = await api(`${apiMap()}/doors/${id}`, { method: "POST", body });
      applyAll(r.events);
    } catch (err) {
      if (!(err instanceof Denied)) log(`door ${id}: ${err.message}`, true);
    }
  }

  async function moveObject(id, m) {
    const ll = m.getLatLng();
    const body = { x: Number(ll.lng.toFixed(3)), y: Number(ll.lat.toFixed(3)) };
    if (state.floor) body.floor = state.floor;
    try {
      const r = await api(`${apiMap()}/objects/${encodeURIComponent(id)}`, { method: "PATCH", body });
      dragging = null;
      applyAll(r.events);
    } catch (err) {
      dragging = null;
      const o = layouts.get(key(state.floor)).objects.find((q) => q.id === id);
      if (o) m.setLatLng([o.y, o.x]);
      if (!(err instanceof Denied)) log(`${id}: ${err.message}`, true);
    }
  }

  function editRoom(id) {
    const r = roomById(id);
    if (!r) return;
    for (const m of markers.rooms.values()) m.getElement().classList.remove("selected");
    const m = markers.rooms.get(id);
    if (m) m.getElement().classList.add("selected");
    $("room-form").hidden = false;
    $("room-form").dataset.editing = id;
    $("room-id").textContent = `${id}${state.floor ? ` on ${state.floor}` : ""}`;
    $("room-name").value = r.name;
    if (![...$("room-category").options].some((o) => o.value === r.category)) $("room-category").append(new Option(r.category, r.category));
    $("room-category").value = r.category;
    $("room-message").textContent = "";
    $("room-name").focus();
  }

  $("room-cancel").addEventListener("click", () => {
    $("room-form").hidden = true;
    for (const m of markers.rooms.values()) m.getElement().classList.remove("selected");
  });

  $("room-form").addEventListener("submit", async (e) => {
    e.preventDefault();
    const id = Number($("room-form").dataset.editing);
    const r = roomById(id);
    const body = {};
    if ($("room-name").value.trim() !== r.name) body.name = $("room-name").value.trim();
    if ($("room-category").value !== r.category) body.category = $("room-category").value;
    if (!Object.keys(body).length) { $("room-message").textContent = "Nothing changed."; return; }
    if (state.floor) body.floor = state.floor;
    try {
      const out = await api(`${apiMap()}/rooms/${id}`, { method: "PATCH", body });
      applyAll(out.events);
      $("room-message").textContent = `Saved (version ${out.version}).`;
    } catch (err) {
      if (!(err instanceof Denied)) $("room-message").textContent = err.message;
    }
  });

  // --- live: the event stream ------------------------------------------------------------------------
  function connect() {
    if (!state.map) return;
    const proto = location.protocol === "https:" ? "wss:" : "ws:";
    let url = `${proto}//${location.host}${apiMap()}/events?since=${state.version}`;
    if (token) url += "&token=" + encodeURIComponent(token);
    const ws = new WebSocket(url);
    socket = ws;
    ws.onmessage = (e) => {
      let ev;
      try { ev = JSON.parse(e.data); } catch (_) { return; }
      onEvent(ev);
    };
    ws.onclose = () => {
      if (socket !== ws) return;
      state.live = false;
      setStatus(`reconnecting… (version ${state.version})`, "down");
      setTimeout(() => { if (socket === ws) connect(); }, retry);
      retry = Math.min(retry * 2, 10000);
      // a refused token shows as a closed socket: ask the API, which says 401 if so
      api("/api/v1/maps").catch(() => {});
    };
  }

  function onEvent(ev) {
    if (ev.kind === "hello") {
      state.live = true;
      retry = 500;
      setStatus(`live · version ${Math.max(state.version, ev.version)}`, "live");
      return;
    }
    if (ev.kind === "reset") { reload(); return; }
    if (ev.kind === "plan_replaced") { log(`robot ${ev.robot}: plan replaced${ev.error ? ` (${ev.error})` : ""}`); return; }
    applyAll([ev]);
  }

  async function reload() {
    const floors = state.kind === "building" ? state.floors : [null];
    const docs = await Promise.all(floors.map((f) => api(apiMap() + "/layout" + floorQuery(f))));
    docs.forEach((doc, i) => layouts.set(key(floors[i]), doc));
    state.version = Math.max(state.version, ...docs.map((d) => d.version));
    refreshNames();
    await showFloor(state.floor, false);
    markStale(state.version);
  }

  function applyAll(events) {
    for (const ev of events || []) apply(ev);
  }

  function apply(ev) {
    if (typeof ev.version !== "number") return;
    const doc = layouts.get(key(ev.floor));
    if (!doc) return;
    const shown = key(ev.floor) === key(state.floor);
    const fresh = ev.version > state.version;
    state.version = Math.max(state.version, ev.version);
    if (state.live) setStatus(`live · version ${state.version}`, "live");
    const where = ev.floor ? ` on ${ev.floor}` : "";
    if (ev.kind === "door") {
      const d = doc.doors.find((q) => q.id === ev.id);
      if (!d) return;
      d.open = ev.open;
      if (shown && markers.doors.has(d.id)) {
        const m = markers.doors.get(d.id);
        m.setIcon(doorIcon(d));
        const e = m.getElement();
        e.dataset.door = d.id;
        e.dataset.open = d.open;
        e.title = doorTitle(d);
        e.setAttribute("role", "button");
        e.setAttribute("aria-label", doorTitle(d));
      }
      if (fresh) log(`v${ev.version}: door ${d.id}${where} ${d.open ? "opened" : "closed"}`);
    } else if (ev.kind === "object_added" || ev.kind === "object_moved") {
      const o = ev.object;
      doc._edited = true;
      const k = doc.objects.findIndex((q) => q.id === o.id);
      if (k < 0) doc.objects.push(o); else doc.objects[k] = o;
      if (shown) {
        const m = markers.objects.get(o.id);
        if (!m) objectMarker(o);
        else if (dragging !== o.id) m.setLatLng([o.y, o.x]);
        const e = markers.objects.get(o.id).getElement();
        if (e) e.classList.add("moved");
      }
      if (fresh) log(`v${ev.version}: ${o.id}${where} ${ev.kind === "object_added" ? "appeared" : "moved"} at (${fmt(o.x, 2)}, ${fmt(o.y, 2)})`);
      namesSoon();
    } else if (ev.kind === "object_removed") {
      doc._edited = true;
      doc.objects = doc.objects.filter((q) => q.id !== ev.id);
      if (shown && markers.objects.has(ev.id)) {
        markers.objects.get(ev.id).remove();
        markers.objects.delete(ev.id);
      }
      if (fresh) log(`v${ev.version}: ${ev.id}${where} removed`);
      namesSoon();
    } else if (ev.kind === "room") {
      const r = doc.rooms.find((q) => q.id === ev.id);
      if (!r) return;
      doc._edited = true;
      const recolour = ev.category !== undefined && ev.category !== r.category;
      if (ev.name !== undefined) r.name = ev.name;
      if (ev.category !== undefined) r.category = ev.category;
      if (shown && markers.rooms.has(r.id)) {
        const m = markers.rooms.get(r.id);
        m.setIcon(roomIcon(r));
        m.getElement().dataset.room = r.id;
      }
      if (recolour) image("rooms", ev.floor || null, true).then((url) => { if (shown && layers) layers.rooms.setUrl(url); });
      if (fresh) log(`v${ev.version}: room ${r.id}${where} is “${r.name}” (${r.category})`);
      if (shown) declutter();
      namesSoon();
    } else {
      return;
    }
    markStale(ev.version);
  }

  function log(text, bad) {
    const li = el("li", bad ? { class: "error" } : {}, text);
    const list = $("log");
    list.prepend(li);
    while (list.children.length > 50) list.lastChild.remove();
  }

  // --- for tests and tools -----------------------------------------------------------------------
  window.intellimove = {
    ready, state, get map() { return lmap; },
    objectLatLng(id) {
      const m = markers.objects.get(id);
      return m ? [m.getLatLng().lat, m.getLatLng().lng] : null;
    },
    doorOpen(id) {
      const m = markers.doors.get(id);
      return m ? m.getElement().dataset.open === "true" : null;
    },
    pointOf(x, y) {
      const p = lmap.latLngToContainerPoint([y, x]);
      const r = lmap.getContainer().getBoundingClientRect();
      return [r.left + p.x, r.top + p.y];
    },
  };

  boot();
})();
