"""The R2V reader and the wall-line rasterisation, on a tiny hand-made plan."""

import math

import pytest

from intellimove.core.errors import MapFormatError
from intellimove.core.grid import FREE, OCCUPIED
from intellimove.core.semantic_map import DoorKind
from intellimove.importers.r2v import rasterise_wallplan
from intellimove.io.floorplan_r2v import estimate_scale, looks_like_r2v, read_r2v
from intellimove.pipeline import floorplan_format

# A 4 m x 3 m flat at 50 px/m: a bedroom (left) and a restroom (right) split by a wall with
# a 0.8 m door; a front door on the bedroom's outer wall; a toilet (0.8 m) in the restroom.
TINY = [
    "0\t0\t200\t0\twall\t1\t1",
    "200\t0\t200\t150\twall\t1\t1",
    "200\t150\t0\t150\twall\t1\t1",
    "0\t150\t0\t0\twall\t1\t1",
    "100\t0\t100\t150\twall\t1\t1",
    "100\t50\t100\t90\tdoor\t1\t1",
    "0\t60\t0\t100\tdoor\t2\t1",
    "30\t60\t70\t80\tbedroom\t1\t1",
    "130\t100\t170\t120\trestroom\t1\t1",
    "120\t20\t160\t40\ttoilet\t1\t1",
    "10\t10\t10\t10\tpoint\t1\t1",
]


def write(tmp_path, lines, name="plan.txt"):
    p = tmp_path / name
    p.write_text("\n".join(ln + "\t" for ln in lines) + "\n")
    return p


def test_reader_parses_rows_and_estimates_scale(tmp_path):
    plan = read_r2v(write(tmp_path, TINY))
    assert len(plan.walls) == 5 and len(plan.doors) == 2 and len(plan.labels) == 2 and len(plan.icons) == 1
    assert plan.labels[0].kind == "bedroom" and plan.labels[0].line == 8
    assert plan.pixels_per_metre == pytest.approx(50.0)  # doors 40 px / 0.8 m, toilet 40 px / 0.8 m
    assert "3 size ratios" in plan.scale_method
    assert read_r2v(write(tmp_path, TINY), pixels_per_metre=25).pixels_per_metre == 25


def test_scale_is_a_median(tmp_path):
    plan = read_r2v(write(tmp_path, [*TINY, "0\t0\t0\t400\tdoor\t1\t1"]))  # one absurd 5 m "door"
    assert plan.pixels_per_metre == pytest.approx(50.0)
    with pytest.raises(MapFormatError, match="estimate the scale"):
        estimate_scale([], [])


def test_rasterised_rooms_doors_and_objects(tmp_path):
    result = rasterise_wallplan(read_r2v(write(tmp_path, TINY)))
    smap, report = result.map, result.report
    assert report.interior_doors == 1 and report.exterior_doors == 1 and report.labels_lost == 0
    assert sorted((r.label, r.category) for r in smap.rooms.values()) == [("bedroom", "bedroom"),
                                                                          ("restroom", "bathroom")]
    bed = next(r for r in smap.rooms.values() if r.label == "bedroom")
    rest = next(r for r in smap.rooms.values() if r.label == "restroom")
    assert bed.area == pytest.approx(6.0, rel=0.15) and rest.area == pytest.approx(6.0, rel=0.15)
    (door,) = smap.doors.values()
    assert door.rooms == tuple(sorted((bed.id, rest.id))) and door.kind is DoorKind.DOOR
    assert door.width == pytest.approx(0.8) and door.center[0] == pytest.approx(2.5, abs=0.1)
    assert abs(abs(door.yaw) - math.pi / 2) < 1e-6  # the door runs along the vertical wall
    (toilet,) = smap.objects.values()
    assert toilet.label == "toilet" and toilet.room == rest.id and toilet.size[0] == pytest.approx(0.8)
    # the interior door is a free strip joining the rooms; the front door is walled up
    row, col = smap.grid.world_to_cell(*door.center)
    assert smap.grid.data[row, col] == FREE
    row, col = smap.grid.world_to_cell(0.5, 0.5 + (150 - 80) / 50)
    assert smap.grid.data[row, col] == OCCUPIED
    assert smap.provenance["importer"] == "floorplan-r2v" and smap.provenance["doors"]["exterior_closed"] == 1


def test_open_plan_is_split_between_labels(tmp_path):
    lines = [ln for ln in TINY if not ln.startswith("100\t0\t100\t150\twall") and "\tdoor\t1" not in ln]
    result = rasterise_wallplan(read_r2v(write(tmp_path, lines)))
    smap, report = result.map, result.report
    assert len(smap.rooms) == 2 and report.openings == 1
    (cut,) = [d for d in smap.doors.values() if d.kind is DoorKind.OPENING]
    assert cut.width == pytest.approx(3.0, abs=0.3)


@pytest.mark.parametrize(("line", "message"), [
    ("0\t0\t200\twall\t1\t1", ":3: expected 7 tab-separated fields"),
    ("0\t0\tabc\t0\twall\t1\t1", ":3: x2 must be a number, got 'abc'"),
    ("0\t0\tnan\t0\twall\t1\t1", ":3: x2 must be finite"),
    ("0\t0\t10\t0\twall\t1.5\t1", ":3: a must be an integer"),
    ("0\t0\t10\t0\tsofa\t1\t1", ":3: unknown category 'sofa'"),
])
def test_malformed_lines_name_file_and_line(tmp_path, line, message):
    path = write(tmp_path, [*TINY[:2], line, *TINY[2:]])
    with pytest.raises(MapFormatError, match=message) as info:
        read_r2v(path)
    assert str(path) in str(info.value)


def test_other_bad_files(tmp_path):
    with pytest.raises(MapFormatError, match="does not exist"):
        read_r2v(tmp_path / "none.txt")
    with pytest.raises(MapFormatError, match="no wall rows"):
        read_r2v(write(tmp_path, ["30\t60\t70\t80\tbedroom\t1\t1"]))
    with pytest.raises(MapFormatError, match="estimate the scale"):
        read_r2v(write(tmp_path, TINY[:5]))
    with pytest.raises(MapFormatError, match="pixels per metre must be > 0"):
        read_r2v(write(tmp_path, TINY), pixels_per_metre=0)
    plan = read_r2v(write(tmp_path, [*TINY, "10\t10\t20\t20\tspecial\t3"]))  # a real file drops a field
    assert any("6 fields" in w for w in plan.warnings)


def test_absurd_scale_is_an_error_not_a_huge_grid(tmp_path):
    plan = read_r2v(write(tmp_path, TINY), pixels_per_metre=0.001)
    with pytest.raises(MapFormatError, match="check the scale"):
        rasterise_wallplan(plan)


def test_format_detection(tmp_path, tiny_floor):
    r2v = write(tmp_path, TINY, "plan.dat")
    assert looks_like_r2v(r2v) and floorplan_format(r2v) == "r2v"
    assert not looks_like_r2v(tiny_floor) and floorplan_format(tiny_floor) == "xml"
