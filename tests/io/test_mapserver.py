import numpy as np
import pytest
import yaml
from PIL import Image

from intellimove.core.errors import MapFormatError
from intellimove.core.grid import OccupancyGrid
from intellimove.io.mapserver import load_map, save_map

GREYS = [0, 50, 128, 205, 254, 255]


def write_map(tmp_path, pixels, *, mode=None, negate=0, image="map.pgm", **overrides):
    arr = np.asarray(pixels, np.uint8)
    Image.fromarray(arr).save(tmp_path / image)
    meta = {"image": image, "resolution": 0.05, "origin": [1.0, 2.0, 0.0], "negate": negate,
            "occupied_thresh": 0.65, "free_thresh": 0.196}
    if mode:
        meta["mode"] = mode
    meta.update(overrides)
    meta = {k: v for k, v in meta.items() if v is not None}
    (tmp_path / "map.yaml").write_text(yaml.safe_dump(meta))
    return tmp_path / "map.yaml"


def test_trinary_values_match_map_server(tmp_path):
    g = load_map(write_map(tmp_path, [GREYS]))
    # occ = 1 - grey/255: 1.0, 0.80 -> occupied; 0.50, 0.196078 (just above 0.196) -> unknown
    assert g.data.tolist() == [[100, 100, -1, -1, 0, 0]]
    assert g.resolution == 0.05 and g.origin == (1.0, 2.0, 0.0)


def test_negate_swaps_black_and_white(tmp_path):
    g = load_map(write_map(tmp_path, [GREYS], negate=1))
    # occ = grey/255: 50 -> 0.196078, just above free_thresh -> unknown
    assert g.data.tolist() == [[0, -1, -1, 100, 100, 100]]


def test_scale_mode_interpolates_between_thresholds(tmp_path):
    g = load_map(write_map(tmp_path, [GREYS], mode="scale"))
    # 128: rint((0.49804 - 0.196) / (0.65 - 0.196) * 100) = 67; 205: just above free -> 0
    assert g.data.tolist() == [[100, 100, 67, 0, 0, 0]]


def test_scale_mode_alpha_marks_unknown(tmp_path):
    rgba = np.zeros((1, 2, 4), np.uint8)
    rgba[..., :3] = 254
    rgba[0, 0, 3] = 255
    rgba[0, 1, 3] = 0
    Image.fromarray(rgba).save(tmp_path / "m.png")
    (tmp_path / "map.yaml").write_text(yaml.safe_dump(
        {"image": "m.png", "resolution": 0.1, "origin": [0, 0, 0], "negate": 0, "occupied_thresh": 0.65,
         "free_thresh": 0.196, "mode": "scale"}))
    assert load_map(tmp_path / "map.yaml").data.tolist() == [[0, -1]]


def test_trinary_averages_alpha_in_like_map_server(tmp_path):
    la = np.array([[[205, 255]]], np.uint8)  # unknown grey, opaque
    Image.fromarray(la, "LA").save(tmp_path / "m.png")
    (tmp_path / "map.yaml").write_text(yaml.safe_dump(
        {"image": "m.png", "resolution": 0.1, "origin": [0, 0, 0], "negate": 0, "occupied_thresh": 0.65,
         "free_thresh": 0.196}))
    # (3 * 205/255 + 1) / 4 = 0.853 -> occ 0.147 < 0.196: map_server reads it as free
    assert load_map(tmp_path / "map.yaml").data.tolist() == [[0]]


def test_raw_mode_takes_values_as_they_are(tmp_path):
    g = load_map(write_map(tmp_path, [[0, 50, 100, 101, 255]], mode="raw"))
    assert g.data.tolist() == [[0, 50, 100, -1, -1]]


def test_ascii_pgm_and_absolute_image_path(tmp_path):
    pgm = tmp_path / "sub" / "ascii.pgm"
    pgm.parent.mkdir()
    pgm.write_text("P2\n3 2\n255\n0 205 254\n254 254 0\n")
    (tmp_path / "map.yaml").write_text(yaml.safe_dump(
        {"image": str(pgm), "resolution": 0.1, "origin": [0, 0, 0], "negate": 0, "occupied_thresh": 0.65,
         "free_thresh": 0.196}))
    g = load_map(tmp_path / "map.yaml")
    assert g.data.tolist() == [[100, -1, 0], [0, 0, 100]]  # image row 0 = top row of the map


def test_sixteen_bit_pgm(tmp_path):
    # a 16-bit P5 file as map_saver's peers write it: maxval 65535, big-endian samples
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 1\n65535\n" + np.array([[0, 65535]], ">u2").tobytes())
    (tmp_path / "map.yaml").write_text(yaml.safe_dump(
        {"image": "m.pgm", "resolution": 0.1, "origin": [0, 0, 0], "negate": 0, "occupied_thresh": 0.65,
         "free_thresh": 0.196}))
    assert load_map(tmp_path / "map.yaml").data.tolist() == [[100, 0]]


def test_trinary_round_trip_writes_map_saver_pixels(tmp_path):
    rng = np.random.default_rng(1)
    data = rng.choice(np.array([-1, 0, 100], np.int8), size=(17, 23))
    grid = OccupancyGrid(data, 0.05, (-3.25, 4.5, 0.3))
    image = save_map(grid, tmp_path / "out.yaml")
    assert image.name == "out.pgm"
    meta = yaml.safe_load((tmp_path / "out.yaml").read_text())
    assert meta == {"image": "out.pgm", "mode": "trinary", "resolution": 0.05, "origin": [-3.25, 4.5, 0.3],
                    "negate": 0, "occupied_thresh": 0.65, "free_thresh": 0.196}
    pixels = np.asarray(Image.open(image))
    assert set(np.unique(pixels).tolist()) <= {0, 205, 254}
    assert np.array_equal(pixels == 254, data == 0) and np.array_equal(pixels == 0, data == 100)
    back = load_map(tmp_path / "out.yaml")
    assert np.array_equal(back.data, data) and back.origin == grid.origin and back.resolution == 0.05
    assert not list(tmp_path.glob(".*tmp"))


def test_non_trinary_grid_round_trips_in_scale_mode(tmp_path):
    data = np.arange(-1, 101, dtype=np.int8).reshape(6, 17)
    grid = OccupancyGrid(data, 0.1)
    image = save_map(grid, tmp_path / "m.yaml")
    assert image.suffix == ".png"
    assert np.array_equal(load_map(tmp_path / "m.yaml").data, data)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"resolution": None}, "missing key 'resolution'"),
        ({"resolution": "fine"}, "'resolution' must be a number"),
        ({"resolution": -0.05}, "'resolution' must be > 0"),
        ({"resolution": float("nan")}, "'resolution' must be finite"),
        ({"origin": [0, 0]}, "'origin' must be a list of three"),
        ({"origin": [0, float("nan"), 0]}, "'origin' must be a list of three"),
        ({"negate": 2}, "'negate' must be 0 or 1"),
        ({"mode": "binary"}, "'mode' must be one of"),
        ({"free_thresh": 0.9}, "must not exceed 'occupied_thresh'"),
        ({"occupied_thresh": 1.5}, r"'occupied_thresh' must lie in \[0.0, 1.0\]"),
        ({"image": ""}, "'image' must be a non-empty file name"),
        ({"image": "nowhere.pgm"}, "nowhere.pgm: image file does not exist"),
    ],
)
def test_bad_metadata_names_file_and_key(tmp_path, overrides, match):
    path = write_map(tmp_path, [[254, 0]], **{k: v for k, v in overrides.items() if k != "image"})
    if "image" in overrides:
        meta = yaml.safe_load(path.read_text())
        meta["image"] = overrides["image"]
        path.write_text(yaml.safe_dump(meta))
    with pytest.raises(MapFormatError, match=match):
        load_map(path)


def test_yaml_syntax_error_and_non_mapping(tmp_path):
    (tmp_path / "a.yaml").write_text("image: [map.pgm\nresolution: 0.05\n")
    with pytest.raises(MapFormatError, match=r"a\.yaml: not valid YAML"):
        load_map(tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(MapFormatError, match="expected a YAML mapping"):
        load_map(tmp_path / "b.yaml")
    with pytest.raises(MapFormatError, match="map YAML file does not exist"):
        load_map(tmp_path / "missing.yaml")


def test_corrupt_and_truncated_images(tmp_path):
    path = write_map(tmp_path, [[254, 0]])
    (tmp_path / "map.pgm").write_bytes(b"this is not an image")
    with pytest.raises(MapFormatError, match=r"map\.pgm: not a readable image"):
        load_map(path)
    (tmp_path / "map.pgm").write_bytes(b"P5\n100 100\n255\n" + bytes(500))
    with pytest.raises(MapFormatError, match=r"map\.pgm: not a readable image"):
        load_map(path)


def test_saving_over_a_map_leaves_the_two_files_and_the_yaml_names_the_image(tmp_path):
    first = OccupancyGrid(np.array([[0, 100], [-1, 0]], np.int8), 0.05, (0.0, 0.0, 0.0))
    second = OccupancyGrid(np.array([[100, 0], [0, -1]], np.int8), 0.05, (1.9, 0.0, 0.0))
    save_map(first, tmp_path / "out.yaml")
    image = save_map(second, tmp_path / "out.yaml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.pgm", "out.yaml"]
    assert image == tmp_path / "out.pgm"
    assert yaml.safe_load((tmp_path / "out.yaml").read_text())["image"] == "out.pgm"
    back = load_map(tmp_path / "out.yaml")
    assert back.data.tolist() == second.data.tolist() and back.origin == second.origin
