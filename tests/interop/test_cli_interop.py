"""The interop commands through click's CliRunner (and one subprocess for the error line)."""

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from conftest import SHARED_DATA
from intellimove.cli import app
from intellimove.core.errors import IntelliMoveError

GRAPHS = SHARED_DATA / "scene_graphs"
APARTMENT = GRAPHS / "apartment_dsg.json"
HOUSE = GRAPHS / "example_mp3d_scene.house"
needs_data = pytest.mark.skipif(not (APARTMENT.is_file() and HOUSE.is_file()),
                                reason=f"shared scene graphs not found at {GRAPHS}")


def invoke(*args):
    result = CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=True)
    if result.exception and not isinstance(result.exception, SystemExit | IntelliMoveError):
        raise result.exception
    return result


@needs_data
def test_three_imports_plans_and_a_bag(tmp_path):
    r = invoke("import-dsg", APARTMENT, "-o", tmp_path / "apt", "--labels", _labels(tmp_path))
    assert r.exit_code == 0, r.output
    assert "1 rooms" in r.output and "0 doors" in r.output and "7 objects in 3 labels" in r.output
    assert "69/185 reach the slice at z = 1.45 m (floor 0.95 m)" in r.output
    r = invoke("plan", tmp_path / "apt", "--from-xy", "-15.1", "-3.7", "--to", "table", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["target"].startswith("object:table#")

    r = invoke("import-floorplan", HOUSE, "-o", tmp_path / "house")
    assert r.exit_code == 0, r.output
    assert "10 rooms" in r.output and "9 doors" in r.output and "120 objects" in r.output
    assert "10/10 connect their rooms" in r.output
    r = invoke("plan", tmp_path / "house", "--from", "bed", "--to", "oven", "--ros-bag", tmp_path / "bag")
    assert r.exit_code == 0, r.output
    assert "bedroom 1 -> door 1" in r.output and "ROS 2 bag    : " in r.output
    assert (tmp_path / "bag" / "metadata.yaml").is_file()

    r = invoke("export-dsg", tmp_path / "house", "-o", tmp_path / "house.json")
    assert r.exit_code == 0, r.output
    assert "10 rooms" in r.output and "which 9 doors" in r.output and "120 objects" in r.output
    r = invoke("import-dsg", tmp_path / "house.json", "-o", tmp_path / "again")
    assert r.exit_code == 0, r.output
    assert "10 rooms" in r.output and "9 doors" in r.output and "120 objects" in r.output
    r = invoke("plan", tmp_path / "again", "--from", "bed", "--to", "oven", "--json")
    assert json.loads(r.output)["rooms"][-1]["name"] == "kitchen 1"

    r = invoke("export-ros", tmp_path / "again", "-o", tmp_path / "bag2")
    assert r.exit_code == 0 and "10 room, 9 door and 120 object markers" in r.output


def _labels(tmp_path):
    path = tmp_path / "labels.json"
    path.write_text('{"5": "chair", "11": "lamp", "16": "table"}')
    return path


def test_bad_input_errors(tmp_path):
    r = invoke("import-dsg", tmp_path / "none.json", "-o", tmp_path / "out")
    assert "none.json: scene graph file does not exist" in str(r.exception)
    (tmp_path / "cut.json").write_text('{"nodes": [{"id": 1, "layer": 3, "attr')
    r = invoke("import-dsg", tmp_path / "cut.json", "-o", tmp_path / "out")
    assert "not valid JSON (truncated file?)" in str(r.exception) and not (tmp_path / "out").exists()
    (tmp_path / "l.json").write_text('["chair"]')
    r = invoke("import-dsg", tmp_path / "cut.json", "-o", tmp_path / "out", "--labels", tmp_path / "l.json")
    assert "--labels must be a JSON object of label names" in str(r.exception)
    r = invoke("export-dsg", tmp_path, "-o", tmp_path / "g.txt")
    assert "the output must be a .json file" in str(r.exception)
    (tmp_path / "bag").mkdir()
    r = invoke("plan", tmp_path, "--from-xy", "0", "0", "--to", "x", "--ros-bag", tmp_path / "bag")
    assert "exists; --ros-bag writes a new ROS 2 bag folder" in str(r.exception)
    r = invoke("plan", tmp_path, "--from-xy", "0", "0", "--to", "x", "--render", tmp_path / "p.png",
               "--ros-bag", tmp_path / "nodir" / "bag")
    assert str(r.exception) == f"{tmp_path / 'nodir' / 'bag'}: folder {tmp_path / 'nodir'} does not exist (--ros-bag)"
    assert not (tmp_path / "p.png").exists()                 # checked before planning and drawing
    r = invoke("import-dsg", tmp_path / "cut.json", "-o", tmp_path / "out", "--floor-z", "nan")
    assert str(r.exception) == "--floor-z must be a finite height in metres, got nan"
    (tmp_path / "x.house").write_text("ASCII 1.1\nH x\n")
    r = invoke("import-dsg", tmp_path / "x.house", "-o", tmp_path / "out")
    assert str(r.exception) == (f"{tmp_path / 'x.house'}: not a JSON scene graph (Expecting value: line 1 column 1 "
                                "(char 0)); expected a .json, .sparkdsg or .bson file (Matterport .house files are "
                                "floor plans: import-floorplan)")
    (tmp_path / "extra.json").write_text('{"nodes": [], "edges": []}}')
    r = invoke("import-dsg", tmp_path / "extra.json", "-o", tmp_path / "out")
    assert str(r.exception) == f"{tmp_path / 'extra.json'}: not valid JSON: Extra data: line 1 column 27 (char 26)"
    assert not (tmp_path / "out").exists()


def test_error_is_one_line_on_stderr(tmp_path):
    (tmp_path / "cut.json").write_text('{"nodes": [')
    proc = subprocess.run([sys.executable, "-m", "intellimove", "import-dsg", str(tmp_path / "cut.json"), "-o",
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().startswith("intellimove: error: ") and len(proc.stderr.strip().splitlines()) == 1


def _outlier_graph(tmp_path):
    from intellimove.io.dsg import symbol_value

    nodes = [{"id": symbol_value("p", k), "layer": 3, "attributes": {"position": [x, 0.0, 0.5], "distance": 0.6}}
             for k, x in enumerate((0.0, 0.5, 1e7))]
    path = tmp_path / "far.json"
    path.write_text(json.dumps({"nodes": nodes, "edges": []}))
    return path


def _cut_house(tmp_path):
    lines = HOUSE.read_text().splitlines()
    fifth_object = [k for k, line in enumerate(lines) if line.startswith("O ")][4]
    path = tmp_path / "cut.house"
    path.write_text("\n".join(lines[:fifth_object]) + "\n")
    return path


@pytest.mark.parametrize("case", ["outlier place", "cut house"])
def test_bad_files_give_one_line_and_exit_2(tmp_path, case):
    if case == "cut house":
        if not HOUSE.is_file():
            pytest.skip(f"shared Matterport house not found at {HOUSE}")
        path = _cut_house(tmp_path)
        args = ["import-floorplan", str(path)]
        message = f"{path}: H line declares 187 objects, found 4 (truncated file?)"
    else:
        path = _outlier_graph(tmp_path)
        args = ["import-dsg", str(path)]
        message = (f"{path}: the places span 1e+07 m x 2.183 m (200000044 x 44 cells at 0.05 m): more than 25,000,000 "
                   "cells; the place furthest out is nodes[2] (place p(2)) at x = 1e+07 m, y = 0 m with distance "
                   "0.6 m; check that place or --resolution")
    proc = subprocess.run([sys.executable, "-m", "intellimove", *args, "-o", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    assert (proc.returncode, proc.stderr.strip()) == (2, f"intellimove: error: {message}")
    assert not (tmp_path / "out").exists()
