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


def test_demo_writes_bundle_and_picture(tmp_path):
    proc = run("demo", "-o", tmp_path / "demo")
    assert proc.returncode == 0, proc.stderr
    assert "example office" in proc.stdout and "synthetic" in proc.stdout
    assert (tmp_path / "demo" / "example_office" / "semantic.json").is_file()
    with Image.open(tmp_path / "demo" / "example_office.png") as img:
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
