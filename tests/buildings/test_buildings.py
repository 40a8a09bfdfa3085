"""Buildings: RMF import, manifests, the bundle on disk, cross-floor plans, bad input."""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from tinybuilding import SHIFT, building_doc, lift, write

from intellimove.core.building import Building, Connector, Floor, Stop
from intellimove.core.errors import GoalNotFound, MapFormatError, MapValueError, NoPathError
from intellimove.core.grid import COST_INSCRIBED
from intellimove.core.semantic_map import Room
from intellimove.graph.costs import CostModel
from intellimove.importers.building import auto_connectors
from intellimove.importers.rmf import read_rmf_building
from intellimove.io.building import load_building, read_manifest, save_building
from intellimove.pipeline import import_building
from intellimove.planning.building import BuildingCosts, BuildingPlanner, split_floor


@pytest.fixture(scope="session")
def tiny_rmf(tmp_path_factory) -> Path:
    return write(tmp_path_factory.mktemp("rmf") / "tiny.building.yaml", building_doc())


@pytest.fixture(scope="session")
def tiny_building(tiny_rmf):
    building, _layers = import_building(tiny_rmf, resolution=0.1)
    return building


@pytest.fixture(scope="session")
def two_lift_building(tmp_path_factory):
    """Three levels; lift A near the lobby (west), lift B in the east room."""
    doc = building_doc(3, {"lift A": lift(3.0, 6.0, ["L1", "L2", "L3"]),
                           "lift B": lift(10.0, 6.5, ["L1", "L2", "L3"])})
    path = write(tmp_path_factory.mktemp("rmf2") / "two.building.yaml", doc)
    return import_building(path, resolution=0.1)[0]


@dataclass
class Ran:
    returncode: int
    stdout: str
    stderr: str


@pytest.fixture
def run(monkeypatch, capsys):
    """The command in this process (``intellimove.cli.main``): exit code, stdout, stderr."""
    from intellimove import cli

    def call(*args) -> Ran:
        monkeypatch.setattr("sys.argv", ["intellimove", *map(str, args)])
        monkeypatch.delenv("INTELLIMOVE_DEBUG", raising=False)
        capsys.readouterr()
        with pytest.raises(SystemExit) as exited:
            cli.main()
        got = capsys.readouterr()
        return Ran(int(exited.value.code or 0), got.out, got.err)

    return call


def one_line_exit_2(proc, *fragments):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("intellimove: error:"), proc.stderr
    for f in fragments:
        assert f in lines[0], lines[0]


def valid_on(planner, waypoints) -> bool:
    cm = planner.nav.costmap
    pts = [np.asarray(waypoints[0])]
    for a, b in itertools.pairwise(waypoints):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / 0.02)))
        pts += [a + t * (b - a) for t in np.linspace(0, 1, n + 1)[1:]]
    p = np.array(pts)
    r, c = cm.world_to_cell(p[:, 0], p[:, 1])
    return bool((cm.data[r, c] < COST_INSCRIBED).all())


def test_rmf_levels_become_floors_with_rooms_names_and_a_registered_lift(tiny_building):
    b = tiny_building
    assert [f.name for f in b.floors] == ["L1", "L2"] and [f.elevation for f in b.floors] == [0.0, 4.0]
    l1 = b.floor("L1").map
    names = {r.name: r.category for r in l1.rooms.values()}
    assert names["lobby"] == "lobby" and names["kitchen"] == "kitchen" and names["lift A"] == "elevator"
    assert [o.label for o in l1.objects.values()] == ["charger"]  # a charger is a place, not a room name
    assert "library" in {r.name for r in b.floor("L2").map.rooms.values()}  # the level prefix dropped
    (c,) = b.connectors
    assert c.kind == "lift" and c.floors == ("L1", "L2")
    s1, s2 = c.stops
    # the same cabin in each level's own frame: the upper drawing is shifted by SHIFT metres
    assert abs((s2.x - s1.x) - SHIFT[0]) < 0.15 and abs((s2.y - s1.y) - SHIFT[1]) < 0.15
    assert b.floor("L1").map.rooms[s1.room].category == "elevator"


def test_cross_floor_plan_legs_transitions_and_validity(tiny_building):
    bp = BuildingPlanner(tiny_building)
    start = tiny_building.floor("L1").map.rooms[1].anchor
    plan = bp.plan("L1", start, "library on L2")
    assert [leg.floor for leg in plan.legs] == ["L1", "L2"]
    assert [(t.type, t.name, t.from_floor, t.to_floor) for t in plan.transitions] == [("lift", "lift A", "L1", "L2")]
    assert plan.legs[0].plan.room_names[-1] == "lift A" and plan.legs[1].plan.room_names[0] == "lift A"
    assert plan.legs[1].plan.room_names[-1] == "library"
    for leg in plan.legs:
        assert valid_on(bp.planners[leg.floor], np.asarray(leg.plan.waypoints))
    lifted = BuildingCosts().lift_wait + BuildingCosts().lift_per_floor
    assert plan.cost == pytest.approx(sum(leg.plan.cost for leg in plan.legs) + lifted)
    doc = plan.to_json()
    assert set(doc["legs"][0]) >= {"floor", "semantic_path", "waypoints"}
    assert doc["transitions"][0] == {"type": "lift", "name": "lift A", "from_floor": "L1", "to_floor": "L2",
                                     "cost": round(lifted, 4)}
    # a goal without a floor searches the building; one on the start floor needs no lift
    assert bp.plan("L1", start, "library").goal_floor == "L2"
    assert bp.plan("L1", start, "kitchen").transitions == []
    with pytest.raises(NoPathError, match="lift"):
        bp.plan("L1", start, "library", costs=BuildingCosts(closed=frozenset({"LIFT A"})))
    with pytest.raises(MapValueError, match="no lift or stairway"):
        bp.plan("L1", start, "library", costs=BuildingCosts(closed=frozenset({"lift Z"})))
    with pytest.raises(GoalNotFound):
        bp.plan("L1", start, "kitchen on L2")


def test_the_cheaper_lift_is_taken_and_matches_brute_force(two_lift_building):
    b = two_lift_building
    bp = BuildingPlanner(b)
    east = b.floor("L1").map.rooms[2].anchor  # the kitchen, where lift B stands
    plan = bp.plan("L1", east, "library on L3")
    costs = BuildingCosts()
    options = {}
    for c in b.connectors:  # brute force: each lift, legs planned on their own
        s, t = c.stop_on("L1"), c.stop_on("L3")
        assert s is not None and t is not None
        options[c.name] = (bp.planners["L1"].plan(east, s.node).cost + costs.lift_wait + 2 * costs.lift_per_floor
                           + bp.planners["L3"].plan(t.point, "library").cost)
    best = min(options, key=options.__getitem__)
    assert plan.transitions[0].name == best
    assert plan.cost <= 1.02 * options[best]
    assert len(plan.legs) == 2 and plan.transitions[0].to_floor == "L3"


def test_floor_suffixes():
    b = Building.__new__(Building)  # split_floor reads the floor names only
    b.name, b.floors, b.connectors = "b", [], []
    for f in ("L1", "L2", "3"):
        b.floors.append(Floor(f, 0.0, None))  # type: ignore[arg-type]
    assert split_floor(b, "kitchen on L2") == ("kitchen", "L2")
    assert split_floor(b, "desk in office 3 on floor 2") == ("desk in office 3", "L2")
    assert split_floor(b, "printer on the second floor") == ("printer", "L2")
    assert split_floor(b, "sofa on level 3") == ("sofa", "3")
    assert split_floor(b, "book on shelf") == ("book on shelf", None)  # not a floor: the whole text
    b.floors = [Floor("L1", 0.0, None), Floor("L2", 4.0, None), Floor("3", 8.0, None)]  # type: ignore[arg-type]
    assert split_floor(b, "kitchen on the ground floor") == ("kitchen", "L1")  # the lowest floor
    assert split_floor(b, "spa on the top floor") == ("spa", "3")
    assert split_floor(b, "ball on the ground") == ("ball on the ground", None)  # no floor word: not a floor
    for goal, raw in (("suite on L9", "L9"), ("kitchen on the fifth floor", "fifth"), ("desk on 7", "7"),
                      ("bed on level attic", "attic")):
        with pytest.raises(GoalNotFound, match=f"has no floor '{raw}' \\(floors: L1, L2, 3\\)"):
            split_floor(b, goal)


def test_bundle_round_trip_and_cli(tiny_building, tmp_path, run):
    out = save_building(tiny_building, tmp_path / "b")
    assert (out / "building.yaml").is_file() and (out / "floor_L1" / "map.yaml").is_file()
    back = load_building(out)
    assert [f.name for f in back.floors] == ["L1", "L2"]
    for a, c in zip(back.connectors, tiny_building.connectors, strict=True):
        assert (a.kind, a.name, [(s.floor, s.room) for s in a.stops]) == (c.kind, c.name, [(s.floor, s.room)
                                                                                           for s in c.stops])
        assert np.allclose([(s.x, s.y, s.yaw) for s in a.stops], [(s.x, s.y, s.yaw) for s in c.stops], atol=1e-4)
    proc = run("plan", out, "--from-floor", "L1", "--from", "lobby", "--to", "library on L2", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert [leg["floor"] for leg in doc["legs"]] == ["L1", "L2"] and doc["transitions"][0]["name"] == "lift A"
    one_line_exit_2(run("plan", out, "--from-floor", "L1", "--from", "lobby", "--to", "library on L2",
                        "--closed", "lift A"), "cannot be reached", "(L2 holds it): no lift or stairway of floor L1 is "
                    "open; stairs are off (a wheeled robot); closed: lift A")
    one_line_exit_2(run("plan", out, "--from-floor", "L1", "--from", "lobby", "--to", "library", "--closed", "nope"),
                    "has no lift or stairway 'nope' (connectors: lift A)")
    one_line_exit_2(run("plan", out, "--from-floor", "L7", "--from", "lobby", "--to", "library"), "no floor 'L7'")
    one_line_exit_2(run("plan", out, "--from-floor", "L1", "--from", "lobby", "--to", "library on L9"),
                    "building 'tiny' has no floor 'L9' (floors: L1, L2)")
    proc = run("plan", out, "--from-floor", "L2", "--from", "library", "--to", "kitchen on the ground floor", "--json")
    assert proc.returncode == 0 and json.loads(proc.stdout)["goal_floor"] == "L1", proc.stderr
    pic = tmp_path / "b.png"
    proc = run("render", out, "-o", pic)
    assert proc.returncode == 0 and pic.is_file() and (tmp_path / "b_L1.png").is_file(), proc.stderr
    assert run("info", out).returncode == 0


def test_import_building_robot_radius_zero_is_zero_and_a_negative_one_an_error(tiny_rmf, tmp_path, run):
    proc = run("import-building", tiny_rmf, "-o", tmp_path / "r0", "--robot-radius", "0")
    assert proc.returncode == 0, proc.stderr
    assert {f.map.robot_radius for f in load_building(tmp_path / "r0").floors} == {0.0}
    one_line_exit_2(run("import-building", tiny_rmf, "-o", tmp_path / "rn", "--robot-radius", "-1"),
                    "--robot-radius must be")
    assert not (tmp_path / "rn").exists()


def test_bad_rmf_files_fail_with_one_line_and_write_nothing(tmp_path, run):
    cases = {
        "no level": building_doc(lifts={"lift A": {**lift(3.0, 6.0, ["L1"]), "level_doors": {}}}),
        "names level(s) 'L9'": building_doc(lifts={"lift A": lift(3.0, 6.0, ["L1", "L9"])}),
        "at least two": building_doc(lifts={"lift A": lift(3.0, 6.0, ["L1"])}),
    }
    # malformed values of the right keys (once tracebacks: unhashable lists, NaN and inf in the SVD)
    bad_ref = building_doc(lifts={"lift A": {**lift(3.0, 6.0, ["L1", "L2"]), "reference_floor_name": ["L1"]}})
    cases["is not a level of the file"] = bad_ref
    cases["names door"] = building_doc(lifts={"lift A": {**lift(3.0, 6.0, ["L1"]),
                                                         "level_doors": {"L1": ["d"], "L2": {"a": 1}}}})
    nan_fid = building_doc()
    nan_fid["levels"]["L2"]["fiducials"][0][0] = float("nan")
    cases["fiducial 0 must be"] = nan_fid
    inf_dist = building_doc()
    inf_dist["levels"]["L2"]["measurements"][0][2] = {"distance": [3, float("inf")]}
    cases["needs a distance > 0 m"] = inf_dist
    for k, (fragment, doc) in enumerate(cases.items()):
        path = write(tmp_path / f"bad{k}.building.yaml", doc)
        with pytest.raises(MapFormatError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
            read_rmf_building(path, resolution=0.1)
    out = tmp_path / "out"
    one_line_exit_2(run("import-building", tmp_path / "bad0.building.yaml", "-o", out), "serves no level")
    assert not out.exists()


def test_manifest_errors_name_the_field_and_write_nothing(tmp_path, tiny_building, run):
    floors = save_building(tiny_building, tmp_path / "b")
    good = {"name": "m", "floors": [{"name": "1", "elevation": 0, "source": str(floors / "floor_L1")},
                                    {"name": "2", "elevation": 4, "source": str(floors / "floor_L2")}]}
    def lift_stops(floor: str, room: str) -> list[dict]:
        return [{"type": "lift", "name": "A", "stops": [{"floor": "1", "room": "lift A"},
                                                         {"floor": floor, "room": room}]}]

    bad = {
        "floors[1].source": {**good, "floors": [good["floors"][0], {**good["floors"][1], "source": "nope.xml"}]},
        "connectors[0].stops[1].floor '9'": {**good, "connectors": lift_stops("9", "x")},
        "connectors[0].stops[1].room 'lift Q'": {**good, "connectors": lift_stops("2", "lift Q")},
        "is an elevator room": {**good, "connectors": [
            {"type": "stairs", "name": "S", "stops": [{"floor": "1", "room": "lift A"}, {"floor": "2", "room": 1}]}]},
    }
    for k, (fragment, doc) in enumerate(bad.items()):
        path = write(tmp_path / f"m{k}.yaml", doc)
        out = tmp_path / f"out{k}"
        with pytest.raises(MapFormatError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
            import_building(path)
        if k == 0:
            one_line_exit_2(run("import-building", path, "-o", out), "floors[1].source")
            assert not out.exists()
    deep = tmp_path / "deep.yaml"
    deep.write_text("name: " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(MapFormatError, match="nested 5000 levels"):
        read_manifest(deep)
    m = read_manifest(write(tmp_path / "ok.yaml", {**good, "connectors": "auto"}))
    assert m.connectors == "auto" and [f.name for f in m.floors] == ["1", "2"]
    building, layers = import_building(tmp_path / "ok.yaml")
    assert [(c.kind, c.floors) for c in building.connectors] == [("lift", ("1", "2"))]
    assert layers.report and not layers.unpaired


def test_a_stop_pose_outside_its_map_or_room_is_refused(tmp_path, tiny_building, run):
    floors = save_building(tiny_building, tmp_path / "b")
    base = {"name": "m", "floors": [{"name": "1", "elevation": 0, "source": str(floors / "floor_L1")},
                                    {"name": "2", "elevation": 4, "source": str(floors / "floor_L2")}]}
    l1 = tiny_building.floor("L1").map
    lobby = next(r for r in l1.rooms.values() if r.name == "lobby")
    for k, (pose, fragment) in enumerate((((9999, 9999), "pose (9999.00, 9999.00) lies outside that floor's map"),
                                          (lobby.anchor, "is in room 'lobby'"))):
        doc = {**base, "connectors": [{"type": "lift", "name": "A", "stops": [
            {"floor": "1", "room": "lift A", "x": pose[0], "y": pose[1]}, {"floor": "2", "room": "lift A"}]}]}
        path = write(tmp_path / f"m{k}.yaml", doc)
        one_line_exit_2(run("import-building", path, "-o", tmp_path / f"o{k}"), "connectors[0].stops[0]", fragment)
        assert not (tmp_path / f"o{k}").exists()
    # the same check on a bundle (load_building) and on the model
    text = (floors / "building.yaml").read_text()
    s1 = tiny_building.connectors[0].stops[0]
    (floors / "building.yaml").write_text(text.replace(f"x: {round(s1.x, 4)}", "x: 9999.0", 1))
    with pytest.raises(MapFormatError, match=r"building.yaml: lift 'lift A': stop on floor 'L1': pose \(9999"):
        load_building(floors)
    with pytest.raises(MapValueError, match="not in its room"):
        Building("x", list(tiny_building.floors), [Connector("lift", "A", (
            Stop("L1", s1.room, *lobby.anchor), tiny_building.connectors[0].stops[1]))])


def test_manifest_and_bundle_fields_are_checked_where_they_are_written(tmp_path, tiny_building, run, monkeypatch):
    import intellimove.io.building as iob

    floors = save_building(tiny_building, tmp_path / "b")
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "map.yaml").write_text("image: x.pgm\n")
    good = {"name": "m", "floors": [{"name": "1", "elevation": 0, "source": str(floors / "floor_L1")},
                                    {"name": "2", "elevation": 4, "source": str(floors / "floor_L2")}]}
    lifts = [{"type": "lift", "name": n, "stops": [{"floor": "1", "room": "lift A"}, {"floor": "2", "room": "lift A"}]}
             for n in ("A", "a")]
    cases = {"floors[1].source": {**good, "floors": [good["floors"][0], {**good["floors"][1],
                                                                         "source": str(tmp_path / "broken")}]},
             "connectors[1].name 'a' is already the name of connectors[0]": {**good, "connectors": lifts}}
    for k, (fragment, doc) in enumerate(cases.items()):
        one_line_exit_2(run("import-building", write(tmp_path / f"m{k}.yaml", doc), "-o", tmp_path / f"o{k}"),
                        f"m{k}.yaml: {fragment}")
        assert not (tmp_path / f"o{k}").exists()
    text = (floors / "building.yaml").read_text()
    calls: list[Path] = []
    real = iob.read_yaml_file
    monkeypatch.setattr(iob, "read_yaml_file", lambda p, **kw: calls.append(p) or real(p, **kw))
    assert load_building(floors).warnings == [] and len(calls) == 1  # building.yaml is read once
    for bad, fragment in (({"warnings: []": "warnings: abc"}, "warnings must be a list of texts, got 'abc'"),
                          ({"source: floor_L2": "source: ../b/floor_L2"},
                           "floors[1].source '../b/floor_L2' must be the name of a floor folder")):
        edited = text
        for a, b in bad.items():
            assert a in edited
            edited = edited.replace(a, b)
        (floors / "building.yaml").write_text(edited)
        one_line_exit_2(run("info", floors), "building.yaml: " + fragment)
    (floors / "building.yaml").write_text(text)


def test_auto_pairs_by_kind_then_relative_position(tiny_building):
    l1, l2 = tiny_building.floors
    report: list[str] = []
    unpaired: list[str] = []
    got = auto_connectors([l1, l2], report, unpaired)
    assert [(c.kind, c.floors) for c in got] == [("lift", ("L1", "L2"))] and not unpaired
    # the lift room of the upper floor moved to the other end of its outline: no pair, reported
    m2 = l2.map
    far = {rid: (r if r.category != "elevator" else type(r)(**{**r.__dict__, "anchor": (m2.grid.extent[1] - 1.0,
                                                                                     m2.grid.extent[2] + 1.0)}))
           for rid, r in m2.rooms.items()}
    moved = Floor("L2", 4.0, type(m2)(m2.grid, m2.room_labels, far, m2.doors))
    unpaired.clear()
    assert auto_connectors([l1, moved], [], unpaired) == []
    assert len(unpaired) == 1 and "apart" in unpaired[0], unpaired  # the rejected pair is reported once


def test_stairs_are_off_for_a_wheeled_robot_unless_asked(tiny_building):
    l1, l2 = tiny_building.floors
    lobby1 = next(r for r in l1.map.rooms.values() if r.name == "lobby")
    room2 = min(l2.map.rooms.values(), key=lambda r: r.id)
    stairs = Connector("stairs", "stairs B", (Stop("L1", lobby1.id, *lobby1.anchor),
                                              Stop("L2", room2.id, *room2.anchor)))
    b = Building("s", [l1, l2], [*tiny_building.connectors, stairs])
    bp = BuildingPlanner(b, costs=BuildingCosts(closed=frozenset({"lift A"})))
    with pytest.raises(NoPathError, match="stairs are off"):
        bp.plan("L1", lobby1.anchor, "library on L2")
    plan = bp.plan("L1", lobby1.anchor, "library on L2", costs=BuildingCosts(stairs=True, closed=frozenset({"lift A"})))
    assert [(t.type, t.name) for t in plan.transitions] == [("stairs", "stairs B")]
    g = b.graph()
    named = {(g[u], g[v], d["kind"], round(d["weight"], 6)) for u, v, d in g.weighted_edge_list()}
    want = {(f"{f.name}/{e.u}", f"{f.name}/{e.v}", str(e.kind), round(float(e.weight), 6))
            for f in b.floors for e in f.map.edges}
    (a1, a2), (s1, s2) = tiny_building.connectors[0].stops, stairs.stops
    want |= {(f"L1/{a1.node}", f"L2/{a2.node}", "lift", 15.0 + 2.0),  # metre equivalents, as BuildingCosts
             (f"L1/{s1.node}", f"L2/{s2.node}", "stairs", 12.0)}
    assert named == want and len(g.edge_list()) == len(want)
    g3 = b.graph(lift_wait=1.0, lift_per_floor=0.5, stairs_per_floor=3.0)
    assert sorted((d["kind"], d["floors"], d["weight"]) for d in g3.edges() if "floors" in d) == [
        ("lift", 1, 1.5), ("stairs", 1, 3.0)]


def test_unreachable_goals_name_the_actual_cause(tiny_building):
    wide = BuildingPlanner(tiny_building, robot_radius=0.6)  # wider than the 1 m doors allow
    with pytest.raises(NoPathError, match=r"'kitchen' cannot be reached from floor L1 \(L1 holds it\): on L1 itself: "
                                          r".*doors too narrow for radius 0.6 m"):
        wide.plan("L1", "lobby", "kitchen")
    with pytest.raises(NoPathError, match=r"\(L2 holds it\): the start reaches none of floor L1's open connectors "
                                          r"\(lift A\) for a robot of radius 0.6 m"):
        wide.plan("L1", "lobby", "library on L2")
    with pytest.raises(NoPathError, match=r"no lift or stairway of floor L1 is open.*closed: lift A"):
        BuildingPlanner(tiny_building).plan("L1", "lobby", "library on L2",
                                            costs=BuildingCosts(closed=frozenset({"LIFT a"})))


def test_model_invariants(tiny_building):
    l1, l2 = tiny_building.floors
    with pytest.raises(MapValueError, match="floor 'L9'"):
        Building("x", [l1, l2], [Connector("lift", "A", (Stop("L1", 1, *l1.map.rooms[1].anchor), Stop("L9", 1, 0, 0)))])
    with pytest.raises(MapValueError, match="at least two"):
        Connector("lift", "A", (Stop("L1", 1, 0, 0),))
    with pytest.raises(MapValueError, match="appear twice"):
        Building("x", [l1, Floor("L1", 3.0, l2.map)])


def test_a_change_of_lifts_walks_the_middle_floor(tmp_path):
    doc = building_doc(3, {"lift A": lift(3.0, 6.0, ["L1", "L2"]), "lift B": lift(10.0, 6.5, ["L2", "L3"])})
    building = import_building(write(tmp_path / "chain.building.yaml", doc), resolution=0.1)[0]
    bp = BuildingPlanner(building)
    start = building.floor("L1").map.rooms[1].anchor
    plan = bp.plan("L1", start, "library on L3")
    assert [leg.floor for leg in plan.legs] == ["L1", "L2", "L3"]
    assert [(t.name, t.from_floor, t.to_floor) for t in plan.transitions] == [("lift A", "L1", "L2"),
                                                                              ("lift B", "L2", "L3")]
    middle = plan.legs[1].plan
    assert middle.room_names[0] == "lift A" and middle.room_names[-1] == "lift B"
    for leg in plan.legs:
        assert valid_on(bp.planners[leg.floor], np.asarray(leg.plan.waypoints))
    # a time model prices the middle floor's walk in seconds too (not the build's metres)
    tm = CostModel(kind="time")
    timed = bp.plan("L1", start, "library on L3", floor_costs=tm)
    assert [t.name for t in timed.transitions] == ["lift A", "lift B"]
    (a1, a2), (b2, b3) = (building.connector(n).stops for n in ("lift A", "lift B"))
    seconds = (bp.planners["L1"].goal_cost(start, [a1.node], costs=tm)
               + bp.planners["L2"].goal_cost(a2.point, [b2.node], costs=tm)
               + bp.planners["L3"].goal_cost(b3.point, "library", costs=tm))
    assert timed.objective == pytest.approx(seconds + sum(t.cost for t in timed.transitions), rel=1e-6)


def test_a_manifest_of_a_bundle_and_a_slam_map_with_a_stop_by_pose(tmp_path, tiny_building):
    folder = save_building(tiny_building, tmp_path / "b")
    _, s2 = tiny_building.connectors[0].stops
    doc = {"name": "mixed",
           "floors": [{"name": "A", "elevation": 0, "source": str(folder / "floor_L1")},
                      {"name": "B", "elevation": 3.5, "source": str(folder / "floor_L2" / "map.yaml")}],
           "connectors": [{"type": "lift", "name": "L", "stops": [{"floor": "A", "room": "lift A"},
                                                                    {"floor": "B", "x": s2.x, "y": s2.y}]}]}
    building, _ = import_building(write(tmp_path / "mixed.yaml", doc))
    b_map = building.floor("B").map
    assert b_map.provenance["source"].endswith("map.yaml")  # rooms from segmentation of the bare grid
    (c,) = building.connectors
    assert c.stop_on("B").room == b_map.room_at(s2.x, s2.y)
    plan = BuildingPlanner(building).plan("A", building.floor("A").map.rooms[1].anchor,
                                          f"room:{b_map.room_at(9.0 + SHIFT[0], 4.0 + SHIFT[1])} on B")
    assert [t.name for t in plan.transitions] == ["L"] and plan.legs[-1].floor == "B"


def test_auto_on_two_slam_floors_says_why_nothing_is_paired(tmp_path, tiny_building, run):
    folder = save_building(tiny_building, tmp_path / "b")
    doc = {"name": "slam", "connectors": "auto",
           "floors": [{"name": n, "source": str(folder / f"floor_{f}" / "map.yaml")} for n, f in (("A", "L1"),
                                                                                             ("B", "L2"))]}
    proc = run("import-building", write(tmp_path / "slam.yaml", doc), "-o", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    assert "0 connector(s)" in proc.stdout
    for f in ("A", "B"):
        assert f"unpaired : floor {f} has no stairs or elevator rooms" in proc.stdout, proc.stdout
    assert "warning  : " in proc.stdout and "floors 'A' and 'B' have the same elevation (0 m" in proc.stdout
    assert any("same elevation" in w for w in load_building(tmp_path / "o").warnings)


def test_discovery_ranks_the_rooms_of_every_floor_together(tiny_building):
    bp = BuildingPlanner(tiny_building)
    start = tiny_building.floor("L1").map.rooms[1].anchor
    plan = bp.plan("L1", start, "find a book")  # no floor holds one: rank rooms of the building
    assert plan.mode == "discovery"
    rooms, where = [], []
    for f in tiny_building.floors:  # the ranker sees every room of the building at once
        for r in f.map.rooms.values():
            rooms.append(Room(len(rooms) + 1, r.name, r.category, r.anchor, r.area))
            where.append((f.name, r.id))
    ranked = bp.planners["L1"].ranker.rank("book", rooms)
    top = ranked[0][1]
    best = {(where[k - 1][0], f"room:{where[k - 1][1]}") for k, s in ranked if s == top}
    assert (plan.goal_floor, plan.target) in best
