"""``intellimove slam`` on a small synthetic CARMEN log, run as a subprocess."""

import json

import numpy as np
import pytest

from intellimove.io.mapserver import load_map
from intellimove.io.trajectory import read_trajectory
from intellimove.slam.pose_graph import gtsam_available
from slam_world import loop_poses, simulate_recording, write_carmen
from test_cli import assert_one_line_error, run


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    truth = loop_poses()
    path = write_carmen(tmp_path_factory.mktemp("log") / "loop.log", simulate_recording(truth, seed=5))
    return path, truth


@pytest.mark.skipif(not gtsam_available(), reason="GTSAM not installed (pip install 'intellimove[slam]')")
def test_slam_writes_map_trajectory_and_picture(log, tmp_path):
    path, truth = log
    out = tmp_path / "out" / "map.yaml"
    proc = run("slam", path, "-o", out, "--picture", tmp_path / "map.png")
    assert proc.returncode == 0, proc.stderr
    assert "loop closure" in proc.stdout and "faster than the recording" in proc.stdout
    grid = load_map(out)
    assert grid.resolution == 0.05 and grid.occupied.any() and grid.free.sum() * 0.0025 > 100
    traj = read_trajectory(out.parent / "map_trajectory.txt")
    assert len(traj) == len(truth)
    assert np.hypot(*(traj.poses[:, :2] - truth[:, :2]).T).max() < 0.1
    assert (tmp_path / "map.png").stat().st_size > 10_000


def test_slam_without_loop_closure_and_custom_trajectory_path(log, tmp_path):
    path, truth = log
    proc = run("slam", path, "-o", tmp_path / "m.yaml", "--no-loop-closure", "--trajectory", tmp_path / "poses.txt",
               "--probabilities", "--resolution", "0.1")
    assert proc.returncode == 0, proc.stderr
    assert load_map(tmp_path / "m.yaml").resolution == 0.1
    assert (tmp_path / "m.png").is_file()              # probabilities are written in scale mode (PNG)
    assert len(read_trajectory(tmp_path / "poses.txt")) == len(truth)


def test_slam_bad_input_is_one_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.log"
    bad.write_text("FLASER 3 1.0 2.0 3.0 0 0 0 0 0 0 1.0 h 1.0\nFLASER 3 1.0 oops 3.0 0 0 0 0 0 0 2.0 h 2.0\n")
    assert_one_line_error(run("slam", bad, "-o", tmp_path / "m.yaml"), "bad.log:2", "range 2", "'oops'")
    assert not list(tmp_path.glob("m*"))
    assert_one_line_error(run("slam", tmp_path / "none.log", "-o", tmp_path / "m.yaml"), "does not exist")
    empty = tmp_path / "empty.log"
    empty.write_text("# nothing here\n")
    assert_one_line_error(run("slam", empty, "-o", tmp_path / "m.yaml"), "no laser scans")
    assert_one_line_error(run("slam", bad, "-o", tmp_path / "m.png"), "must name a map_server .yaml")


def test_missing_extras_are_named(log, tmp_path):
    """With GTSAM or rosbags unimportable, the command says which extra to install."""
    import os
    import subprocess
    import sys

    fake = tmp_path / "fake"
    for name in ("gtsam", "rosbags"):
        (fake / name).mkdir(parents=True)
        (fake / name / "__init__.py").write_text(f"raise ImportError('{name} hidden by the test')\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(fake), os.environ.get("PYTHONPATH", "")])}

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "intellimove", *map(str, args)], capture_output=True,
                              text=True, env=env, timeout=300)

    path, _ = log
    assert_one_line_error(cli("slam", path, "-o", tmp_path / "m.yaml"), "'slam' extra", "--no-loop-closure")
    assert not (tmp_path / "m.yaml").exists()
    assert cli("slam", path, "-o", tmp_path / "m.yaml", "--no-loop-closure").returncode == 0
    (tmp_path / "x.bag").write_bytes(b"")
    assert_one_line_error(cli("slam", tmp_path / "x.bag", "-o", tmp_path / "b.yaml", "--no-loop-closure"),
                          "'ros' extra", "pip install 'intellimove[ros]'")


@pytest.mark.skipif(not gtsam_available(), reason="GTSAM not installed (pip install 'intellimove[slam]')")
def test_build_runs_the_whole_pipeline_from_a_recording(log, tmp_path):
    path, _ = log
    bundle = tmp_path / "b"
    proc = run("build", path, "-o", bundle)
    assert proc.returncode == 0, proc.stderr
    assert "slam         :" in proc.stdout and "rooms" in proc.stdout
    info = json.loads(run("info", bundle, "--json").stdout)
    assert info["rooms"] >= 1 and info["provenance"]["slam"]["scans"] > 0
    proc = run("plan", bundle, "--from", "room:1", "--to", "room:1", "--json")
    assert proc.returncode == 0, proc.stderr
