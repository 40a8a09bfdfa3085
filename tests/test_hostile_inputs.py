"""Hostile input to every reader: each case must raise an IntelliMoveError naming the file (and
the line or field), quickly and without large allocations (issue 16, "Limits and what each
reader validates" in docs/errors.md).

Most cases are generated (Hypothesis) at the library level, where time and memory can be
measured in-process; a few go through the command, asserting exit 2 and one stderr line.
"""

from __future__ import annotations

import json
import math
import struct
import subprocess
import sys
import tempfile
import time
import tracemalloc
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import TINY_PORTALS, TINY_SPACES, floorplan_xml
from intellimove.core.errors import (
    DetectionFormatError,
    GoalNotFound,
    IntelliMoveError,
    MapFormatError,
    MapValueError,
    RecordingFormatError,
    brief,
)
from intellimove.core.grid import MAX_CELLS
from intellimove.importers.floorplan import import_xml_file
from intellimove.importers.limits import MAX_CELLS as IMPORT_MAX_CELLS
from intellimove.io.bundle import load_bundle, save_bundle
from intellimove.io.carmen import read_carmen
from intellimove.io.detections import read_detections
from intellimove.io.dsg import read_dsg
from intellimove.io.floorplan_r2v import read_r2v
from intellimove.io.image_map import load_image_map, read_grey_image
from intellimove.io.mapserver import load_map

#: Per-case budgets: seconds and peak Python/numpy allocation (tracemalloc), MB.
SECONDS, PEAK_MB = 3.0, 64

CASES = settings(max_examples=25, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def refused(call: Callable[[], Any], error: type[IntelliMoveError], *fragments: str) -> str:
    """Run ``call``; assert it raises ``error`` whose one-line message holds every fragment,
    within :data:`SECONDS` and :data:`PEAK_MB`. Returns the message."""
    tracemalloc.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(error) as info:
            call()
    finally:
        seconds = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
    message = str(info.value)
    assert "\n" not in message and len(message) < 1000, message
    for f in fragments:
        assert f in message, (f, message)
    assert seconds < SECONDS, (seconds, message)
    assert peak < PEAK_MB, (peak, message)
    return message


_ROOT = tempfile.TemporaryDirectory(prefix="hostile-")  # removed at the end of the module (or at exit)


@pytest.fixture(scope="module", autouse=True)
def _remove_scratch():
    yield
    _ROOT.cleanup()


def scratch() -> Path:
    """A fresh folder for one generated case (Hypothesis runs many cases per test)."""
    return Path(tempfile.mkdtemp(dir=_ROOT.name))


# ----------------------------------------------------------------------------- messages

json_values = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=300),
                           lambda inner: st.lists(inner, max_size=20) | st.dictionaries(st.text(max_size=30), inner,
                                                                                        max_size=20),
                           max_leaves=200)


@CASES
@given(value=json_values, limit=st.integers(20, 200))
def test_brief_is_bounded_and_exact_for_small_values(value, limit):
    shown = brief(value, limit)
    assert len(shown) <= limit
    if isinstance(value, str) and len(repr(value)) <= limit:
        assert shown == repr(value)


def test_brief_never_expands_an_alias_bomb():
    doc = yaml.safe_load("a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{k}: &{k} [{', '.join([f'*{p}'] * 9)}]\n" for p, k in zip("abcdefgh", "bcdefghi", strict=True)))
    t0 = time.perf_counter()
    assert brief(doc["i"]) == "<a list of 9 items>" and time.perf_counter() - t0 < 0.1
    assert brief(10 ** 5000).startswith("<an integer of about 50")


# ----------------------------------------------------------------------------- map.yaml

GOOD_YAML = {"image": "map.pgm", "resolution": 0.05, "origin": [0.0, 0.0, 0.0], "negate": 0,
             "occupied_thresh": 0.65, "free_thresh": 0.196}
BOMB = "".join(f"{k}: &{k} [{', '.join([f'*{p}'] * 9)}]\n" for p, k in zip("abcdefgh", "bcdefghi", strict=True))


def map_folder(fields: dict[str, str], *, pgm: bytes = b"P5\n4 4\n255\n" + bytes([254] * 16)) -> Path:
    """A folder with map.yaml (``fields``: key -> YAML text of its value) and map.pgm."""
    folder = scratch()
    (folder / "map.pgm").write_bytes(pgm)
    text = "a: &a [x, x, x, x, x, x, x, x, x]\n" + BOMB + "".join(f"{k}: {v}\n" for k, v in fields.items())
    (folder / "map.yaml").write_text(text)
    return folder / "map.yaml"


hostile_yaml_values = st.sampled_from([
    "*i", "[*i, *i, *i]", "{a: *i}", "'" + "x" * 5000 + "'", "1" + "0" * 400, "-" + "9" * 400, ".nan", ".inf",
    "-.inf", "[1, 2]", "[1, 2, 3, 4]", "[.nan, 0, 0]", "[1" + "0" * 400 + ", 0, 0]", "null", "true", "''",
    "[]", "{}", "-1", "0", "2", "abc", "[[[[[[1]]]]]]",
])


@CASES
@given(key=st.sampled_from(sorted(GOOD_YAML)), value=hostile_yaml_values)
def test_map_yaml_fields_are_checked_and_quoted_briefly(key, value):
    fields = {k: json.dumps(v) for k, v in GOOD_YAML.items()}
    fields[key] = value
    path = map_folder(fields)
    try:
        load_map(path)
    except IntelliMoveError as err:
        message = str(err)
        assert message.startswith(str(path)) and "\n" not in message and len(message) < 600, message
    else:  # a few values are valid for some keys (negate: true, thresholds 0)
        assert key in ("negate", "occupied_thresh", "free_thresh", "origin", "resolution", "image")


def test_map_yaml_alias_bomb_in_origin_is_refused_at_once():
    path = map_folder({**{k: json.dumps(v) for k, v in GOOD_YAML.items()}, "origin": "*i"})
    refused(lambda: load_map(path), MapFormatError, str(path), "'origin'", "<a list of 9 items>")


def test_map_yaml_nested_deeply_names_the_file():
    folder = scratch()
    (folder / "map.yaml").write_text("origin: " + "[" * 5000 + "]" * 5000 + "\n")
    refused(lambda: load_map(folder / "map.yaml"), MapFormatError, str(folder / "map.yaml"))


# ----------------------------------------------------------------------------- image headers

def png_header(width: int, height: int) -> bytes:
    """A PNG whose IHDR claims ``width`` x ``height`` 8-bit grey pixels, with a tiny IDAT."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + \
        chunk(b"IEND", b"")


big_sizes = st.tuples(st.integers(1, 2 ** 31 - 1), st.integers(1, 2 ** 31 - 1)).filter(
    lambda wh: wh[0] * wh[1] > MAX_CELLS)


@CASES
@given(size=big_sizes, kind=st.sampled_from(["pgm", "png"]))
def test_images_larger_than_the_limit_are_refused_from_the_header(size, kind):
    w, h = size
    folder = scratch()
    path = folder / f"map.{kind}"
    path.write_bytes(png_header(w, h) if kind == "png" else b"P5\n%d %d\n255\n" % (w, h) + b"\0" * 64)
    fragments = (str(path), f"{w} x {h} pixels", f"{MAX_CELLS:,} cells")
    refused(lambda: read_grey_image(path), MapFormatError, *fragments)
    (folder / "map.yaml").write_text(yaml.safe_dump({**GOOD_YAML, "image": path.name}))
    refused(lambda: load_map(folder / "map.yaml"), MapFormatError, *fragments)


@CASES
@given(resolution=st.sampled_from([0.0, -1.0, math.nan, math.inf, -math.inf]) | st.floats(max_value=0))
def test_image_map_resolution_must_be_finite_and_positive(resolution):
    path = scratch() / "m.pgm"
    path.write_bytes(b"P5\n2 2\n255\n" + bytes([254] * 4))
    refused(lambda: load_image_map(path, resolution), MapValueError, "resolution")


# ----------------------------------------------------------------------------- JSON

def nested(depth: int) -> str:
    return "[" * depth + "]" * depth


@CASES
@given(depth=st.integers(2000, 100_000), digits=st.integers(4301, 20_000), which=st.sampled_from(["deep", "long"]))
def test_semantic_json_deep_or_long_integers(depth, digits, which, tiny_bundle):
    bundle = scratch() / "b"
    import shutil
    shutil.copytree(tiny_bundle, bundle)
    doc = json.loads((bundle / "semantic.json").read_text())
    text = json.dumps(doc, indent=1)
    bad = nested(depth) if which == "deep" else "9" * digits
    text = text.replace('"schema_version": 1', f'"schema_version": 1, "x": {bad}')
    (bundle / "semantic.json").write_text(text)
    expected = "nested more than" if which == "deep" else "integer of more than 4300 digits"
    refused(lambda: load_bundle(bundle), MapFormatError, str(bundle / "semantic.json"), expected, "at line 2")


@pytest.fixture(scope="module")
def tiny_bundle(tmp_path_factory):
    from tinymaps import two_rooms
    out = tmp_path_factory.mktemp("bundle") / "b"
    save_bundle(two_rooms(), out)
    return out


HEADER = {"format": "intellimove-detections", "version": 1}
SENSOR = {"x": 1.0, "y": 2.0, "yaw": 0.0, "fov": 1.5, "range": 4.0}
RECORD = {"time": 0.5, "frame": 1, "sensor": SENSOR, "label": "chair", "confidence": 0.8,
          "position": {"frame": "map", "x": 3.0, "y": 4.0}}


@CASES
@given(depth=st.integers(2000, 100_000), digits=st.integers(4301, 20_000), which=st.sampled_from(["deep", "long"]),
       line=st.integers(2, 6))
def test_detections_line_deep_or_long_integer(depth, digits, which, line):
    path = scratch() / "d.jsonl"
    lines = [json.dumps(HEADER)] + [json.dumps(RECORD)] * 5
    bad = nested(depth) if which == "deep" else "9" * digits
    lines[line - 1] = '{"time": ' + bad + "}"
    path.write_text("\n".join(lines) + "\n")
    refused(lambda: read_detections(path), DetectionFormatError, f"{path}:{line}:", "invalid JSON")


fields = ["time", "frame", "sensor", "label", "confidence", "position"]


@CASES
@given(field=st.sampled_from(fields), value=json_values, line=st.integers(2, 4))
def test_detections_fields_with_any_json_value(field, value, line):
    path = scratch() / "d.jsonl"
    bad = {**RECORD, field: value}
    lines = [json.dumps(HEADER)] + [json.dumps(RECORD)] * 3
    lines[line - 1] = json.dumps(bad)
    path.write_text("\n".join(lines) + "\n")
    try:
        read_detections(path)
    except DetectionFormatError as err:
        message = str(err)
        assert message.startswith(f"{path}:{line}: ") and "\n" not in message and len(message) < 700, message
    # a generated value may be valid (a label string, a number in range): no error is fine


def dsg_doc() -> dict:
    return {"directed": False, "multigraph": False, "nodes": [], "edges": [], "layer_ids": [], "mesh": {}}


@CASES
@given(depth=st.integers(2000, 100_000), digits=st.integers(4301, 20_000), which=st.sampled_from(["deep", "long"]))
def test_dsg_json_deep_or_long_integer(depth, digits, which):
    path = scratch() / "g.json"
    bad = nested(depth) if which == "deep" else "9" * digits
    path.write_text('{"nodes": [\n{"id": ' + bad + "}]}")
    expected = "nested more than" if which == "deep" else "integer of more than 4300 digits at line 2"
    refused(lambda: read_dsg(path), MapFormatError, str(path), expected)


# ----------------------------------------------------------------------------- CARMEN

def flaser(declared: int, held: int, t: float = 1.0) -> str:
    ranges = " ".join(["1.5"] * held)
    return f"FLASER {declared} {ranges} 0 0 0 0 0 0 {t} host {t}"


@CASES
@given(declared=st.integers(1, 400), held=st.integers(1, 400), line=st.integers(1, 3))
def test_flaser_beam_count_must_match(declared, held, line):
    path = scratch() / "run.log"
    lines = [flaser(10, 10, k + 1.0) for k in range(3)]
    lines[line - 1] = flaser(declared, held, line)
    path.write_text("\n".join(lines) + "\n")
    if declared == held:
        assert len(read_carmen(path).scans) == 3
    else:
        refused(lambda: read_carmen(path), RecordingFormatError, f"{path}:{line}:")


@CASES
@given(junk=st.text(alphabet=st.characters(blacklist_categories=["Cs"], blacklist_characters="\n\r\x0b\x0c\x1c\x1d"
                                           "\x1e\x85\u2028\u2029"), min_size=1, max_size=2000),
       field=st.integers(1, 20))
def test_carmen_junk_fields_are_named_by_line(junk, field):
    parts = flaser(10, 10).split()
    parts[min(field, len(parts) - 1)] = junk
    text = " ".join(parts)
    path = scratch() / "run.log"
    path.write_text(flaser(10, 10, 0.5) + "\n" + text + "\n")
    try:
        read_carmen(path)
    except RecordingFormatError as err:
        message = str(err)
        assert message.startswith(f"{path}") and "\n" not in message and len(message) < 600, message


# ----------------------------------------------------------------------------- floor plans

@CASES
@given(x=st.sampled_from([2e6, 1e9, 1e15, 1e300]) | st.floats(2e5, 1e12))
def test_floorplan_far_vertex_is_refused_before_allocating(x):
    spaces = [*TINY_SPACES[:-1], ("s_kitchen", "KITCHEN", [(50, 30), (int(x), 30), (100, 60), (50, 60)])]
    path = scratch() / "f.xml"
    path.write_text(floorplan_xml(spaces, TINY_PORTALS))
    refused(lambda: import_xml_file(path), MapFormatError, str(path), f"{IMPORT_MAX_CELLS:,} cells")


@CASES
@given(resolution=st.sampled_from([0.0, -1.0, math.nan, math.inf]) | st.floats(1e-12, 1e-4))
def test_floorplan_resolution_is_checked(resolution):
    path = scratch() / "f.xml"
    path.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    err = MapFormatError if 0 < resolution < math.inf else MapValueError
    refused(lambda: import_xml_file(path, resolution=resolution), err, str(path))


def test_floorplan_scale_of_a_thousand_km_per_pixel_and_degenerate_spaces():
    path = scratch() / "f.xml"
    km = ("<scale><represented_distance><value>1</value><um>pixel</um></represented_distance>"
          "<real_distance><value>1000000</value><um>m</um></real_distance></scale>")
    path.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS, scale=km))
    refused(lambda: import_xml_file(path), MapFormatError, str(path), "cells")
    flat = [(sid, label, [(0, 0), (10, 0), (20, 0)]) for sid, label, _ in TINY_SPACES]
    path.write_text(floorplan_xml(flat, []))
    refused(lambda: import_xml_file(path), MapFormatError, str(path), "every space polygon is degenerate")


@CASES
@given(x=st.sampled_from([1e9, -1e9, 2e6, 1e300]) | st.floats(1e5, 1e12))
def test_house_far_vertex_is_refused_before_allocating(x):
    """A floor vertex far out: the reader's opening search and the raster check cost nothing
    of the extent (once 373 GiB for x = 1e9)."""
    from conftest import tiny_house
    from intellimove.importers.house import import_house_file

    path = scratch() / "far.house"
    path.write_text(tiny_house(portal="").replace("V  5 1  F  6 0 0", f"V  5 1  F  {x!r} 0 0"))
    refused(lambda: import_house_file(path), MapFormatError, str(path), f"{IMPORT_MAX_CELLS:,} cells")


@CASES
@given(x=st.sampled_from([1e308, -1e308, 2e6]) | st.floats(1e6 + 1, 1e300))
def test_r2v_absurd_coordinates(x):
    path = scratch() / "plan.txt"
    path.write_text(f"0\t0\t{x!r}\t0\twall\t1\t1\n0\t0\t0\t100\twall\t1\t1\n100\t0\t100\t100\twall\t1\t1\n")
    refused(lambda: read_r2v(path), MapFormatError, f"{path}:1:", "x2")


# ----------------------------------------------------------------------------- goals and words

@CASES
@given(n=st.integers(201, 20_000), form=st.sampled_from(["room:{}", "{}", "find a {}", "{} in kitchen"]))
def test_long_goals_are_refused(n, form, corridor):
    from intellimove.planning.goals import GoalResolver
    text = form.format("9" * n if form.startswith("room") else "desk " * (n // 5 + 1))
    refused(lambda: GoalResolver(corridor).resolve(text), GoalNotFound, "characters long", "at most 200")


@pytest.fixture(scope="module")
def corridor():
    from tinymaps import two_rooms
    return two_rooms()


def test_a_ten_thousand_letter_word_splits_fast():
    from intellimove.places.static_vectors import shipped_vectors
    vectors = shipped_vectors()
    if vectors is None:
        pytest.skip("package built without static vectors")
    t0 = time.perf_counter()
    for word in ("a" * 10_000, "chair" * 2000, "xq" * 5000):
        vectors.forget(word)
        vectors.embed(word)
    assert time.perf_counter() - t0 < 2.0


# ----------------------------------------------------------------------------- ROS bags

def test_bag_with_nan_odometry_or_zero_angle_increment(tmp_path):
    pytest.importorskip("rosbags")
    import importlib.util
    spec = importlib.util.spec_from_file_location("rosbag_cases", Path(__file__).parent / "io" / "test_rosbag.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from intellimove.io.recording import read_recording

    w = module.BagWriter(2)
    for t in (1.0, 2.0):
        w.scan(t, [1.0, 2.0, 3.0])
        w.odom(t, x=float("nan") if t == 2.0 else 0.0, y=0.0, yaw=0.0)
    path = w.write(tmp_path / "nan_odom")
    refused(lambda: read_recording(path), RecordingFormatError, str(path), "'/odom' message 2",
            "pose.position.x is nan")
    w = module.BagWriter(2)
    w.scan(1.0, [1.0, 2.0, 3.0])
    w.items[-1][3].angle_increment = 0.0
    w.odom(1.0, 0.0, 0.0, 0.0)
    path = w.write(tmp_path / "zero_inc")
    refused(lambda: read_recording(path), RecordingFormatError, str(path), "'/scan' message 1",
            "angle_increment is 0")


# ----------------------------------------------------------------------------- the command

def run(*args: object) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "intellimove", *map(str, args)], capture_output=True, text=True,
                          timeout=120)


def one_line(proc: subprocess.CompletedProcess, *fragments: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("intellimove: error: "), proc.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def test_cli_image_limits_and_resolution(tmp_path):
    ten = tmp_path / "ten.pgm"  # 100 M pixels: between Pillow's warning and error; no warning printed
    ten.write_bytes(b"P5\n10000 10000\n255\n" + b"\0" * 64)
    one_line(run("segment", ten, "--resolution", "0.05", "-o", tmp_path / "x.png"), str(ten), "10000 x 10000")
    small = tmp_path / "m.pgm"
    small.write_bytes(b"P5\n4 4\n255\n" + bytes([254] * 16))
    for bad in ("-1", "nan", "inf"):
        one_line(run("segment", small, "--resolution", bad, "-o", tmp_path / "x.png"), str(small), "--resolution")
    (tmp_path / "map.yaml").write_text(yaml.safe_dump({**GOOD_YAML, "image": "m.pgm", "resolution": 0.5}))
    one_line(run("build", tmp_path / "map.yaml", "-o", tmp_path / "out"), str(tmp_path / "map.yaml"), "too coarse")
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "out").exists()


def test_cli_rank_rooms_caps_its_object_and_rooms():
    one_line(run("rank-rooms", "a" * 10_000, "--rooms", "kitchen,bathroom"), "10,000 characters long", "at most 200")
    one_line(run("rank-rooms", "mug", "--rooms", "kitchen," + "b" * 300), "--rooms", "at most 200")


def test_cli_floorplan_and_yaml_bomb(tmp_path):
    plan = tmp_path / "f.xml"
    plan.write_text(floorplan_xml(TINY_SPACES, TINY_PORTALS))
    one_line(run("import-floorplan", plan, "--resolution", "inf", "-o", tmp_path / "o"), str(plan), "resolution")
    one_line(run("import-floorplan", plan, "--resolution", "1e-5", "-o", tmp_path / "o"), str(plan), "cells")
    path = map_folder({**{k: json.dumps(v) for k, v in GOOD_YAML.items()}, "origin": "*i"})
    one_line(run("build", path, "-o", tmp_path / "o"), str(path), "origin")
    assert not (tmp_path / "o").exists()


def test_numpy_is_quiet_on_hostile_input():
    with np.errstate(all="raise"):  # the readers' checks run before any arithmetic could overflow
        path = scratch() / "plan.txt"
        path.write_text("0\t0\t1e308\t0\twall\t1\t1\n")
        refused(lambda: read_r2v(path), MapFormatError, str(path))
