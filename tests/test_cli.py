import json
import subprocess
import sys

import pytest
from PIL import Image

from conftest import needs_floors, shared_floors


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "intellimove", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def assert_one_line_error(proc, *fragments):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("intellimove: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    for f in fragments:
        assert f in lines[0]


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    return out, run("demo", "-o", out)


def test_demo_writes_bundle_picture_and_one_plan_per_mode(demo):
    out, proc = demo
    assert proc.returncode == 0, proc.stderr
    assert "example office" in proc.stdout and "synthetic" in proc.stdout
    for mode in ("multi-target", "discovery"):
        assert f"mode         : {mode}" in proc.stdout
    assert "ranked rooms : kitchen 1" in proc.stdout
    assert (out / "example_office" / "semantic.json").is_file()
    with Image.open(out / "example_office.png") as img:
        assert img.width > 1500 and img.height > 800


def test_import_info_render(tiny_floor, tmp_path):
    bundle = tmp_path / "b"
    proc = run("import-floorplan", tiny_floor, "-o", bundle, "--furnish", "--seed", "4")
    assert proc.returncode == 0, proc.stderr
    assert "2/2 connect their rooms" in proc.stdout
    proc = run("info", bundle)
    assert proc.returncode == 0 and "office 1" in proc.stdout and "kitchen 1" in proc.stdout
    assert "isolated rooms: kitchen 1" in proc.stdout
    info = json.loads(run("info", bundle, "--json").stdout)
    assert info["rooms"] == 4 and info["doors"] == 2 and info["connectivity"]["components"] == 2
    proc = run("render", bundle, "-o", tmp_path / "m.png", "--no-objects")
    assert proc.returncode == 0 and (tmp_path / "m.png").stat().st_size > 10_000


def test_bad_inputs_give_one_line_and_exit_2(tmp_path):
    assert_one_line_error(run("import-floorplan", tmp_path / "none.xml", "-o", tmp_path / "out"),
                          "none.xml", "does not exist")
    bad = tmp_path / "bad.xml"
    bad.write_text("<building><scale/></building>")
    assert_one_line_error(run("import-floorplan", bad, "-o", tmp_path / "out"), "bad.xml", "<scale>")
    assert not (tmp_path / "out").exists()
    assert_one_line_error(run("info", tmp_path), "semantic.json", "not a bundle")
    assert_one_line_error(run("render", tmp_path / "nope", "-o", tmp_path / "x.png"), "does not exist")
    assert not (tmp_path / "x.png").exists()


def test_usage_errors_exit_2():
    proc = run("import-floorplan")
    assert proc.returncode == 2 and "Missing argument" in proc.stderr


@needs_floors
@pytest.mark.parametrize("index", [0, 20, 40])
def test_import_and_render_a_shared_floor(tmp_path, index):
    floor = shared_floors()[index]
    assert run("import-floorplan", floor, "-o", tmp_path / "b", "--furnish").returncode == 0
    assert run("render", tmp_path / "b", "-o", tmp_path / "b.png").returncode == 0


def test_plan_command(demo, tmp_path):
    bundle = demo[0] / "example_office"
    proc = run("plan", bundle, "--from", "bookcase in office 1", "--to", "desk in office 3", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["mode"] == "multi-target" and doc["semantic_path"][-1].startswith("object:desk#")
    assert doc["rooms"][0]["name"] == "office 1" and doc["rooms"][-1]["name"] == "office 3"
    proc = run("plan", bundle, "--from-xy", "30", "20", "--to", "kitchen", "--avoid", "lobby 1", "--cost", "time",
               "--render", tmp_path / "p.png")
    assert proc.returncode == 0, proc.stderr
    assert "semantic path" in proc.stdout and "time =" in proc.stdout and (tmp_path / "p.png").is_file()


def test_plan_errors(tiny_floor, tmp_path):
    bundle = tmp_path / "b"
    assert run("import-floorplan", tiny_floor, "-o", bundle, "--furnish").returncode == 0
    # a real but unseen object ("stapler") is a discovery goal for the priors ranker; no word is not
    assert_one_line_error(run("plan", bundle, "--from-xy", "1", "4", "--to", "monitr"), "monitr",
                          "closest known")
    assert_one_line_error(run("plan", bundle, "--from-xy", "-5", "-5", "--to", "kitchen"), "outside the map")
    assert_one_line_error(run("plan", bundle, "--from-xy", "1", "4", "--to", "kitchen 1"), "cannot be reached")
    assert_one_line_error(run("plan", bundle, "--from-xy", "1", "4", "--to", "corridor", "--avoid", "attic"),
                          "attic")
    proc = run("plan", bundle, "--to", "kitchen")
    assert proc.returncode == 2 and "exactly one of --from and --from-xy" in proc.stderr
