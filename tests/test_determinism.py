"""The same inputs give the same bytes: the demo and a floor import, each run in two processes
with different hash seeds and OpenCV thread counts (its parallel code paths once gave room
anchors that moved between runs), compared file by file."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = (ROOT / ".." / "shared" / "data").resolve()
OFFICES = DATA / "floorplans" / "offices"
RAW = DATA / "room_segmentation_raw" / "full"

#: Runs the CLI with OpenCV limited to argv[1] threads.
_CLI = "import sys, cv2; cv2.setNumThreads(int(sys.argv.pop(1))); from intellimove.cli import main; main()"


def run_twice(tmp_path: Path, *args: str) -> tuple[Path, Path]:
    outs = []
    for k, (seed, threads) in enumerate([("1", "0"), ("2", "1")]):
        out = tmp_path / f"run{k}"
        env = {**os.environ, "PYTHONHASHSEED": seed}
        proc = subprocess.run([sys.executable, "-c", _CLI, threads, *args, "-o", str(out)], env=env,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
        outs.append(out)
    return outs[0], outs[1]


def assert_same_files(a: Path, b: Path) -> int:
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for rel in files:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), f"{rel} differs between the two runs"
    return len(files)


def test_demo_twice_same_bytes(tmp_path):
    a, b = run_twice(tmp_path, "demo")
    assert assert_same_files(a, b) >= 5  # the bundle's four files and the picture


@pytest.mark.skipif(not OFFICES.is_dir(), reason=f"shared floor plans not found at {OFFICES}")
def test_floor_import_twice_same_bytes(tmp_path):
    a, b = run_twice(tmp_path, "import-floorplan", str(OFFICES / "office__poli.xml"), "--furnish")
    assert assert_same_files(a, b) == 4


@pytest.mark.skipif(not RAW.is_dir(), reason=f"shared raw SLAM maps not found at {RAW}")
def test_raw_map_rooms_twice_same_bytes(tmp_path):
    """A cluttered raw SLAM map whose room 8 anchor moved by 0.11 m between one and two OpenCV
    threads (rooms from the image as ``segment`` reads it, saved as a bundle)."""
    code = ("import sys, cv2; cv2.setNumThreads(int(sys.argv[1])); import intellimove as im; "
            "from intellimove.io.image_map import load_image_map; "
            "im.save_bundle(im.build_from_grid(load_image_map(sys.argv[2], resolution=0.05)), sys.argv[3])")
    outs = []
    for k, (seed, threads) in enumerate([("1", "0"), ("2", "1")]):
        outs.append(tmp_path / f"run{k}")
        proc = subprocess.run([sys.executable, "-c", code, threads, str(RAW / "map_with_clutter.png"), str(outs[-1])],
                              env={**os.environ, "PYTHONHASHSEED": seed}, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
    assert assert_same_files(*outs) == 4
