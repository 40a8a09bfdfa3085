import json
import math

import pytest

from intellimove.io.bundle import load_bundle
from intellimove.io.detections import read_detections
from test_cli import assert_one_line_error, run


@pytest.fixture(scope="module")
def moved(tmp_path_factory):
    """A furnished tiny floor, a run in which its desk moves, and the map made from that run."""
    from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml

    tmp = tmp_path_factory.mktemp("objects")
    (tmp / "tiny.xml").write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    assert run("import-floorplan", tmp / "tiny.xml", "-o", tmp / "b", "--furnish", "--seed", "2").returncode == 0
    desk = next(o for o in load_bundle(tmp / "b").objects.values() if o.label == "desk")
    sim = run("simulate-detections", tmp / "b", "-o", tmp / "d.jsonl", "--passes", "2", "--move-object", desk.id,
              "--seed", "1", "--truth", tmp / "truth.json")
    mapped = run("map-objects", tmp / "b", tmp / "d.jsonl", "-o", tmp / "b2")
    return tmp, desk, sim, mapped


def test_simulate_then_map_reports_the_move(moved):
    tmp, desk, sim, mapped = moved
    assert sim.returncode == 0, sim.stderr
    assert "route        : 3 rooms, 2 pass(es)" in sim.stdout and "not reached  : kitchen 1" in sim.stdout
    assert f"{desk.id} in office 1" in sim.stdout and "moved to office 1" in sim.stdout
    truth = json.loads((tmp / "truth.json").read_text())
    (change,) = truth["changes"]
    log = read_detections(tmp / "d.jsonl")
    assert log.header["settings"]["seed"] == 1 and log.frames and not log.skipped
    assert mapped.returncode == 0, mapped.stderr
    assert f"moved        : {desk.id} (desk) office 1" in mapped.stdout, mapped.stdout
    assert "during run   : 0 added, 1 moved" in mapped.stdout, mapped.stdout  # removed first, then found
    after = load_bundle(tmp / "b2")
    new = after.objects[desk.id]
    assert math.dist((new.x, new.y), change["to"]) < 0.15 and new.source == "detected" and new.covariance
    assert any(e.u == new.node_id or e.v == new.node_id for e in after.edges)  # the graph was rebuilt
    assert after.provenance["objects"]["frames"] == len(log.frames)


def test_a_plan_made_after_the_move_goes_where_the_desk_is_now(moved):
    tmp, desk, _, _ = moved
    start = next(r for r in load_bundle(tmp / "b").rooms.values() if r.name == "corridor 2").anchor
    plans = []
    for bundle in ("b", "b2"):
        proc = run("plan", tmp / bundle, "--from-xy", *start, "--to", desk.id, "--json")
        assert proc.returncode == 0, proc.stderr
        plans.append(json.loads(proc.stdout))
    truth = json.loads((tmp / "truth.json").read_text())
    old, new = plans[0]["waypoints"][-1], plans[1]["waypoints"][-1]
    to = truth["changes"][0]["to"]
    assert math.dist(new, to) < math.dist(old, to) and math.dist(old, new) > 0.5


def test_malformed_detections_stop_with_the_line_and_write_nothing(moved, tmp_path):
    tmp = moved[0]
    lines = (tmp / "d.jsonl").read_text().splitlines()
    bad = tmp_path / "bad.jsonl"
    bad.write_text("\n".join(lines[:5] + ['{"time": 1e9, "frame": 99999, "sensor": {"x": 1}}'] + lines[5:]) + "\n")
    proc = run("map-objects", tmp / "b", bad, "-o", tmp_path / "out")
    assert_one_line_error(proc, f"{bad}:6: sensor.y: expected a finite number, got nothing", "nothing was written")
    assert not (tmp_path / "out").exists()
    proc = run("map-objects", tmp / "b", bad, "-o", tmp_path / "out", "--skip-invalid", "--fresh")
    assert proc.returncode == 0, proc.stderr
    assert "skipped      : 1 malformed line(s)" in proc.stdout and f"{bad}:6: sensor.y" in proc.stdout
    assert "added        :" in proc.stdout and (tmp_path / "out" / "semantic.json").is_file()


def test_object_commands_fail_cleanly(moved, tmp_path):
    tmp = moved[0]
    assert_one_line_error(run("map-objects", tmp / "b", tmp_path / "none.jsonl", "-o", tmp_path / "o"),
                          "none.jsonl", "does not exist")
    assert_one_line_error(run("simulate-detections", tmp / "b", "-o", tmp_path / "no" / "d.jsonl"), "does not exist")
    assert_one_line_error(run("simulate-detections", tmp / "b", "-o", tmp_path / "d.jsonl", "--miss", "2"),
                          "miss_rate must lie in [0, 1]")
    assert_one_line_error(run("simulate-detections", tmp / "b", "-o", tmp_path / "d.jsonl", "--move-object", "x#1"),
                          "no such object")
    assert not (tmp_path / "d.jsonl").exists()
    (tmp_path / "empty.jsonl").write_text('{"format": "intellimove-detections", "version": 1}\n')
    assert_one_line_error(run("map-objects", tmp / "b", tmp_path / "empty.jsonl", "-o", tmp_path / "o"),
                          "empty.jsonl: no frames", "nothing was written")
    assert not (tmp_path / "o").exists()
