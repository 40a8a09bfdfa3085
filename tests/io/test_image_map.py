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
