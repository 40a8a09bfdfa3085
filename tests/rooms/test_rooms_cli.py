import json
import subprocess
import sys

import numpy as np
from PIL import Image
from room_grids import corridor_with_rooms

from intellimove.io.mapserver import save_map


def run(*args):
    return subprocess.run([sys.executable, "-m", "intellimove", *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def one_line_error(proc, *fragments):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("intellimove: error: "), proc.stderr
    for f in fragments:
        assert f in lines[0], lines[0]


def corridor_image(path):
    grid = corridor_with_rooms()
    Image.fromarray(np.where(grid.free, 255, 0).astype(np.uint8)).save(path)
    return grid


def test_cli_lists_every_method_and_the_default_first():
    from click.testing import CliRunner

    from intellimove import rooms
    from intellimove.cli import app

    for verb in ("segment", "build"):
        text = CliRunner().invoke(app, [verb, "--help"], terminal_width=200).output
        listed = text.split("--method [", 1)[1].split("]", 1)[0].split("|")
        assert set(listed) == set(rooms.METHODS) and listed[0] == rooms.DEFAULT_METHOD, (verb, listed)
        assert f"[default: {rooms.DEFAULT_METHOD}]" in text


def test_segment_an_image_and_a_map_yaml(tmp_path):
    grid = corridor_image(tmp_path / "floor.png")
    proc = run("segment", tmp_path / "floor.png", "--resolution", 0.05, "-o", tmp_path / "rooms.png")
    assert proc.returncode == 0, proc.stderr
    assert "4 rooms, 3 doors" in proc.stdout
    with Image.open(tmp_path / "rooms.png") as img:
        assert img.mode.startswith("I") and img.size == (grid.width, grid.height)
        labels = np.asarray(img)
    assert set(np.unique(labels).tolist()) == {0, 1, 2, 3, 4}
    assert (labels > 0).sum() == grid.free.sum()
    save_map(grid, tmp_path / "map.yaml")
    proc = run("segment", tmp_path / "map.yaml", "--method", "voronoi", "-o", tmp_path / "r2.png")
    assert proc.returncode == 0, proc.stderr


def test_segment_errors(tmp_path):
    corridor_image(tmp_path / "floor.png")
    one_line_error(run("segment", tmp_path / "floor.png", "-o", tmp_path / "r.png"), "needs --resolution")
    one_line_error(run("segment", tmp_path / "floor.png", "--resolution", 0.05, "-o", tmp_path / "r.txt"),
                   "must be a .png")
    one_line_error(run("segment", tmp_path / "nope.png", "--resolution", 0.05, "-o", tmp_path / "r.png"),
                   "nope.png", "does not exist")
    colour = np.zeros((20, 20, 3), np.uint8)
    colour[..., 0] = 255
    Image.fromarray(colour).save(tmp_path / "colour.png")
    one_line_error(run("segment", tmp_path / "colour.png", "--resolution", 0.05, "-o", tmp_path / "r.png"),
                   "colour image")
    save_map(corridor_with_rooms(), tmp_path / "map.yaml")
    one_line_error(run("segment", tmp_path / "map.yaml", "--resolution", 0.05, "-o", tmp_path / "r.png"),
                   "--resolution is for images only")
    proc = run("segment", tmp_path / "floor.png", "--resolution", 0.05, "--method", "magic", "-o", tmp_path / "r.png")
    assert proc.returncode == 2 and "magic" in proc.stderr
    assert not (tmp_path / "r.png").exists()


def test_build_a_bundle_that_info_and_render_accept(tmp_path):
    save_map(corridor_with_rooms(), tmp_path / "map.yaml")
    proc = run("build", tmp_path / "map.yaml", "-o", tmp_path / "b", "--robot-radius", 0.25)
    assert proc.returncode == 0, proc.stderr
    assert "4 rooms" in proc.stdout and "3 doors" in proc.stdout
    info = json.loads(run("info", tmp_path / "b", "--json").stdout)
    assert info["rooms"] == 4 and info["doors"] == 3 and info["connectivity"]["components"] == 1
    assert info["provenance"]["method"] == "constriction"
    proc = run("render", tmp_path / "b", "-o", tmp_path / "b.png")
    assert proc.returncode == 0 and (tmp_path / "b.png").stat().st_size > 10_000


def test_build_errors(tmp_path):
    one_line_error(run("build", tmp_path / "none.yaml", "-o", tmp_path / "b"), "none.yaml", "does not exist")
    (tmp_path / "bad.yaml").write_text("image: x.pgm\nresolution: -1\n")
    one_line_error(run("build", tmp_path / "bad.yaml", "-o", tmp_path / "b"), "bad.yaml")
    assert not (tmp_path / "b").exists()
