import json

import numpy as np
import pytest
from PIL import Image

from intellimove.core.errors import MapFormatError
from intellimove.io import bundle as bundle_io
from intellimove.io.bundle import load_bundle, save_bundle
from intellimove.pipeline import import_floorplan


@pytest.fixture
def tiny_map(tiny_floor):
    smap, _ = import_floorplan(tiny_floor, furnished=True, seed=3)
    return smap


@pytest.fixture
def saved(tiny_map, tmp_path):
    return save_bundle(tiny_map, tmp_path / "bundle")


def assert_same_map(a, b):
    assert np.array_equal(a.grid.data, b.grid.data)
    assert (a.grid.resolution, a.grid.origin) == (b.grid.resolution, b.grid.origin)
    assert np.array_equal(a.room_labels, b.room_labels) and b.room_labels.dtype == np.uint16
    assert a.rooms == b.rooms and a.doors == b.doors and a.objects == b.objects
    assert a.edges == b.edges
    assert (a.robot_radius, a.provenance, a.warnings) == (b.robot_radius, b.provenance, b.warnings)


def test_round_trip_is_lossless(tiny_map, saved):
    assert sorted(p.name for p in saved.iterdir()) == ["map.pgm", "map.yaml", "rooms.png", "semantic.json"]
    back = load_bundle(saved)
    assert_same_map(tiny_map, back)
    assert back.objects and all(o.source == "synthetic" for o in back.objects.values())
    # saving what was loaded gives the same files
    again = save_bundle(back, saved.parent / "again")
    for name in ("semantic.json", "map.yaml"):
        assert (again / name).read_text() == (saved / name).read_text()


def test_saving_replaces_an_existing_bundle_but_not_other_folders(tiny_map, saved, tmp_path):
    save_bundle(tiny_map, saved)
    assert_same_map(tiny_map, load_bundle(saved))
    other = tmp_path / "photos"
    other.mkdir()
    (other / "cat.jpg").write_bytes(b"x")
    with pytest.raises(MapFormatError, match="exists and is not a bundle"):
        save_bundle(tiny_map, other)
    assert (other / "cat.jpg").exists()


def test_a_crash_while_saving_leaves_no_partial_bundle(tiny_map, tmp_path, monkeypatch):
    def boom(_doc):
        raise RuntimeError("disk full")

    monkeypatch.setattr(bundle_io, "_dumps", boom)
    with pytest.raises(RuntimeError):
        save_bundle(tiny_map, tmp_path / "b")
    assert [p.name for p in tmp_path.iterdir()] == ["tiny.xml"]


def edit_json(path, change):
    doc = json.loads((path / "semantic.json").read_text())
    change(doc)
    (path / "semantic.json").write_text(json.dumps(doc))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.update(schema_version=99), r"schema_version: expected 1"),
        (lambda d: d["grid"].update(width=5), r"grid is 5x\d+ cells but .*map\.yaml holds"),
        (lambda d: d["grid"].update(resolution=0.1), "grid resolution/origin .* disagree"),
        (lambda d: d["rooms"][0].update(anchor=[1.0]), r"rooms\[0\]\.anchor: expected a list of 2 finite numbers"),
        (lambda d: d["rooms"][1].update(category=7), r"rooms\[1\]\.category: expected a string"),
        (lambda d: d["rooms"].pop(), r"room label image holds ids with no room: \[4\]"),
        (lambda d: d["doors"][0].update(rooms=[1, 9]), "door 1 names room 9, which does not exist"),
        (lambda d: d["doors"][0].update(open="yes"), r"doors\[0\]\.open: expected true or false"),
        (lambda d: d["objects"][0].update(confidence=2.0), r"objects\[0\]: object .* confidence must lie"),
        (lambda d: d["objects"][0].update(room=42), "is in room 42, which does not exist"),
        (lambda d: d["edges"][0].update(weight=-1), r"edges\[0\]\.weight: expected a number >= 0"),
        (lambda d: d["edges"][0].update(u="room:77"), "names node room:77, which does not exist"),
        (lambda d: d.pop("rooms"), "rooms: expected a list, got nothing"),
    ],
)
def test_inconsistent_semantic_json_names_the_field(saved, change, match):
    edit_json(saved, change)
    with pytest.raises(MapFormatError, match=match) as info:
        load_bundle(saved)
    assert str(saved) in str(info.value)


def test_malformed_json_missing_files_and_wrong_room_image(saved, tmp_path):
    (saved / "semantic.json").write_text('{"schema_version": 1,')
    with pytest.raises(MapFormatError, match=r"semantic\.json: not valid JSON"):
        load_bundle(saved)
    with pytest.raises(MapFormatError, match="bundle directory does not exist"):
        load_bundle(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(MapFormatError, match="is not a bundle"):
        load_bundle(tmp_path / "empty")


def test_room_image_of_the_wrong_size(tiny_map, tmp_path):
    path = save_bundle(tiny_map, tmp_path / "b")
    Image.fromarray(np.zeros((3, 3), np.uint16)).save(path / "rooms.png")
    with pytest.raises(MapFormatError, match=r"rooms\.png: image is 3x3 but the map is"):
        load_bundle(path)
    (path / "rooms.png").write_bytes(b"\x89PNG\r\n\x1a\n broken")
    with pytest.raises(MapFormatError, match=r"rooms\.png: not a readable image"):
        load_bundle(path)


def test_saving_where_a_file_stands_in_the_way_names_the_path(tiny_map, tmp_path):
    from intellimove.io.atomic import OutputPathError

    (tmp_path / "afile").write_text("x")
    with pytest.raises(OutputPathError, match=r"afile/b: -o/--output \(a bundle\): .*afile is not a folder"):
        save_bundle(tiny_map, tmp_path / "afile" / "b")
    with pytest.raises(OutputPathError, match="must be a directory, but a file of that name exists"):
        save_bundle(tiny_map, tmp_path / "afile")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "tiny.xml"]


def test_an_interrupted_save_is_read_through_the_version_its_yaml_names(tiny_map, saved):
    """The state a save killed after its commit point leaves: map.yaml names a hidden image
    version, and the rooms and semantic document of that version are the ones read."""
    token = "0123456789abcdef"
    for name in ("map.pgm", "rooms.png", "semantic.json"):
        (saved / f".{name.split('.')[0]}.v-{token}.{name.split('.')[1]}").write_bytes((saved / name).read_bytes())
    edit_json(saved, lambda d: d.update(warnings=["the usual semantic.json is not the committed one"]))
    yaml_text = (saved / "map.yaml").read_text()
    (saved / "map.yaml").write_text(yaml_text.replace("image: map.pgm", f"image: .map.v-{token}.pgm"))
    assert_same_map(tiny_map, load_bundle(saved))
