import numpy as np
import pytest
from PIL import Image

from intellimove.core.errors import MapFormatError, MapValueError
from intellimove.core.grid import FREE, OCCUPIED
from intellimove.io.image_map import load_image_map, read_grey_image


@pytest.mark.parametrize("mode", ["L", "LA", "RGB", "RGBA"])
def test_grey_valued_images_in_any_mode(tmp_path, mode):
    grey = np.array([[0, 205, 249], [250, 254, 255]], np.uint8)
    img = Image.fromarray(grey).convert(mode)
    img.save(tmp_path / "m.png")
    grid = load_image_map(tmp_path / "m.png", 0.05)
    assert grid.data.tolist() == [[OCCUPIED] * 3, [FREE] * 3]
    assert grid.resolution == 0.05 and grid.shape == (2, 3)


def test_colour_transparent_missing_and_bad_resolution(tmp_path):
    rgb = np.zeros((4, 4, 3), np.uint8)
    rgb[1, 1] = (255, 0, 0)
    Image.fromarray(rgb).save(tmp_path / "colour.png")
    with pytest.raises(MapFormatError, match=r"colour\.png: is a colour image"):
        read_grey_image(tmp_path / "colour.png")
    rgba = np.full((4, 4, 4), 255, np.uint8)
    rgba[0, 0, 3] = 0
    Image.fromarray(rgba).save(tmp_path / "alpha.png")
    with pytest.raises(MapFormatError, match="transparent"):
        read_grey_image(tmp_path / "alpha.png")
    with pytest.raises(MapFormatError, match="does not exist"):
        read_grey_image(tmp_path / "none.png")
    (tmp_path / "junk.png").write_bytes(b"not a png")
    with pytest.raises(MapFormatError, match=r"junk\.png: not a readable image"):
        read_grey_image(tmp_path / "junk.png")
    Image.fromarray(np.zeros((3, 3), np.uint16)).save(tmp_path / "deep.png")
    with pytest.raises(MapFormatError, match="8-bit grey"):
        read_grey_image(tmp_path / "deep.png")
    Image.fromarray(np.zeros((3, 3), np.uint8)).save(tmp_path / "ok.png")
    with pytest.raises(MapValueError, match="resolution"):
        load_image_map(tmp_path / "ok.png", 0)


def test_huge_images_are_refused_before_decoding(tmp_path, monkeypatch):
    import intellimove.io.imagefile as imf

    Image.fromarray(np.zeros((30, 30), np.uint8)).save(tmp_path / "big.png")
    monkeypatch.setattr(imf, "MAX_CELLS", 100)
    with pytest.raises(MapFormatError, match=r"big.png: image of 30 x 30 pixels \(900 cells\) is larger than the "
                                             r"limit of 100 cells"):
        read_grey_image(tmp_path / "big.png")


def test_image_levels_find_the_unknown_grey_of_a_slam_map_and_none_in_a_drawing():
    from intellimove.io.image_map import ImageLevels, image_levels

    rng = np.random.default_rng(0)
    saver = rng.choice(np.array([0, 205, 254], np.uint8), size=(40, 40), p=[0.1, 0.5, 0.4])
    assert image_levels(saver) == ImageLevels(231, 205, 3)
    render = rng.choice(np.array([0, 228, 230, 231, 240, 255], np.uint8), size=(40, 40),
                        p=[0.1, 0.05, 0.4, 0.05, 0.05, 0.35])
    assert image_levels(render) == ImageLevels(231, 230, 3)  # lighter than 231: free above it
    drawing = rng.choice(np.array([0, 255], np.uint8), size=(40, 40), p=[0.3, 0.7])
    assert image_levels(drawing) == ImageLevels(250, None, 3)
    speckled = drawing.copy()
    speckled[:3, :] = 180  # 7.5 % of the pixels: furniture, not a background
    assert image_levels(speckled).unknown is None


def test_read_image_map_reads_the_levels_it_found(tmp_path):
    from intellimove.core.grid import UNKNOWN
    from intellimove.io.image_map import read_image_map

    grey = np.array([[0, 205, 207, 220], [230, 231, 254, 205]], np.uint8).repeat(5, axis=0)
    Image.fromarray(grey).save(tmp_path / "m.png")
    grid, levels = read_image_map(tmp_path / "m.png", 0.05)
    assert (levels.free_threshold, levels.unknown) == (231, 205)
    assert grid.data[0].tolist() == [OCCUPIED, UNKNOWN, UNKNOWN, OCCUPIED]
    assert grid.data[-1].tolist() == [OCCUPIED, FREE, FREE, UNKNOWN]
    assert "grey >= 231 free, 205 +- 3 unknown" in levels.describe()
    with pytest.raises(MapValueError, match="resolution"):
        read_image_map(tmp_path / "m.png", -1.0)
