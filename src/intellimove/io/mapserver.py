"""ROS ``map_server`` maps: a YAML metadata file plus a PGM or PNG image.

Reading follows Nav2's ``nav2_map_server/map_io.cpp`` (which keeps ROS 1 ``map_server``'s
trinary behaviour) exactly:

* ``image`` is relative to the YAML file's folder unless absolute.
* Required keys: ``image``, ``resolution`` (m/cell, > 0), ``origin`` ``[x, y, yaw]`` (pose of
  the lower-left corner of the lower-left pixel), ``negate`` (0/1 or bool),
  ``occupied_thresh`` and ``free_thresh`` (in [0, 1]). ``mode`` is optional: ``trinary``
  (default), ``scale`` or ``raw``.
* Per pixel, ``shade`` is the mean of the R, G, B channels scaled to [0, 1] (grey images: the
  grey value). In *trinary* mode an alpha channel is averaged in as a fourth channel, as
  map_server has always done. ``occ = shade`` if ``negate`` else ``1 - shade``.
* trinary: ``occ > occupied_thresh`` -> 100, ``occ < free_thresh`` -> 0, else -1.
* scale: a pixel that is not fully opaque -> -1; otherwise as trinary, except that values
  between the thresholds become ``rint((occ - free) / (occupied - free) * 100)``.
* raw: ``round(shade * 255)``, values above 100 -> -1 (``negate`` is ignored).
* The image's top row is the map's top row (largest y); in memory we keep that order.

Writing follows Nav2's ``map_saver``: trinary images hold 254 free, 0 occupied, 205 unknown.
We write ``free_thresh: 0.196`` (ROS 1 ``map_saver``'s value) rather than Nav2's 0.25,
because with 0.25 the unknown grey 205 (``occ = 0.196``) reads back as *free*; with 0.196 the
map loads unchanged in ROS 1 ``map_server``, Nav2 and here. Grids with values other than
-1/0/100 are written in ``scale`` mode as a PNG with alpha (thresholds 0 and 1), which reads
back unchanged in Nav2 and here.
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from PIL import Image

from ..core.errors import MapFormatError, MapValueError, brief
from ..core.grid import OccupancyGrid
from .atomic import replace_files
from .imagefile import IMAGE_ERRORS, open_image
from .jsontext import is_finite_number

MODES = ("trinary", "scale", "raw")
SAVE_OCCUPIED_THRESH = 0.65
SAVE_FREE_THRESH = 0.196


#: Largest map YAML read (bytes): map_server's seven keys take ~200 bytes.
MAX_YAML_BYTES = 1 << 20
#: Deepest ``[``/``{`` nesting read: PyYAML's scanner is quadratic in it (5,000 levels: seconds).
MAX_YAML_DEPTH = 64
_YAML_TOKENS = re.compile(r"\"(?:[^\"\\]|\\.)*\"|'(?:[^']|'')*'|#[^\n]*|[\[{]|[\]}]")


def _flow_depth(text: str) -> int:
    """Deepest nesting of YAML flow collections (``[``, ``{``) in ``text``, outside quotes and
    comments: a linear scan, run before the parser."""
    depth = deepest = 0
    for m in _YAML_TOKENS.finditer(text):
        ch = m.group()
        if ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(0, depth - 1)
    return deepest


def read_yaml_file(path: Path, *, max_bytes: int = MAX_YAML_BYTES, what: str = "YAML file") -> Any:
    """``path`` parsed with ``yaml.safe_load`` after checking its size (at most ``max_bytes``)
    and the nesting of its ``[ ]``/``{ }`` (PyYAML's scanner is quadratic in it; at most
    :data:`MAX_YAML_DEPTH`). ``what`` names the file's kind in messages. Every failure is a
    :class:`MapFormatError` naming the file."""
    try:
        size = path.stat().st_size
    except OSError as e:
        raise MapFormatError(f"{path}: cannot read the {what} ({e.strerror or e})") from None
    if size > max_bytes:
        raise MapFormatError(f"{path}: {size:,} bytes, larger than the {max_bytes:,} a {what} may have")
    try:
        text = path.read_text(encoding="utf-8")
        depth = _flow_depth(text)
        if depth > MAX_YAML_DEPTH:
            raise MapFormatError(f"{path}: not valid YAML ([ ] or {{ }} nested {depth} levels deep; a {what} has "
                                 f"at most {MAX_YAML_DEPTH})")
        return yaml.safe_load(text)
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise MapFormatError(f"{path}: not valid YAML ({brief(' '.join(str(err).split()), 160)})") from None
    except RecursionError:
        raise MapFormatError(f"{path}: not valid YAML (lists or mappings nested too deeply)") from None
    except OSError as e:
        raise MapFormatError(f"{path}: cannot read the {what} ({e.strerror or e})") from None


def _number(doc: dict, key: str, where: str, *, lo: float | None = None, hi: float | None = None,
            positive: bool = False) -> float:
    if key not in doc:
        raise MapFormatError(f"{where}: missing key '{key}'")
    value = doc[key]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MapFormatError(f"{where}: '{key}' must be a number, got {brief(value)}")
    if not is_finite_number(value):
        raise MapFormatError(f"{where}: '{key}' must be finite, got {brief(value)}")
    value = float(value)
    if positive and value <= 0:
        raise MapFormatError(f"{where}: '{key}' must be > 0, got {value}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise MapFormatError(f"{where}: '{key}' must lie in [{lo}, {hi}], got {value}")
    return value


def read_image_channels(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """Pixels of a PGM/PNG/... image as ``(rgb_mean, alpha)`` in [0, 1], shape (H, W).

    Raises :class:`MapFormatError` naming the file when it is missing, not an image, or
    truncated.
    """
    if not path.is_file():
        raise MapFormatError(f"{path}: image file does not exist")
    img: Image.Image  # the file's image, then the converted one
    try:
        with open_image(path) as img:
            img.load()
            mode = img.mode
            if mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
                mode = img.mode
            if mode in ("I;16", "I;16B", "I;16L", "I"):
                arr = np.asarray(img, dtype=np.float64)
                top = 65535.0 if arr.max() > 255 or mode.startswith("I;16") else 255.0
                return np.clip(arr / top, 0.0, 1.0), None
            if mode == "1":
                img = img.convert("L")
                mode = "L"
            if mode not in ("L", "LA", "RGB", "RGBA"):
                raise MapFormatError(f"{path}: unsupported image mode {brief(mode)} (expected grey or RGB)")
            arr = np.asarray(img, dtype=np.float64) / 255.0
    except IMAGE_ERRORS as err:
        raise MapFormatError(f"{path}: not a readable image ({err})") from err
    if arr.ndim == 2:
        return arr, None
    if mode == "LA":
        return arr[..., 0], arr[..., 1]
    rgb = arr[..., :3].mean(axis=2)
    return rgb, (arr[..., 3] if mode == "RGBA" else None)


def parse_map_yaml(path: str | os.PathLike) -> dict:
    """Read and validate map_server metadata; returns the fields with ``image`` resolved."""
    path = Path(path)
    if not path.is_file():
        raise MapFormatError(f"{path}: map YAML file does not exist")
    doc = read_yaml_file(path, max_bytes=MAX_YAML_BYTES, what="map YAML (it holds seven short keys)")
    if not isinstance(doc, dict):
        raise MapFormatError(f"{path}: expected a YAML mapping of map_server keys, got {type(doc).__name__}")
    where = str(path)
    image = doc.get("image")
    if not isinstance(image, str) or not image.strip():
        raise MapFormatError(f"{where}: 'image' must be a non-empty file name, got {brief(image)}")
    origin = doc.get("origin")
    if (not isinstance(origin, list) or len(origin) != 3
            or not all(is_finite_number(v) for v in origin)):
        raise MapFormatError(
            f"{where}: 'origin' must be a list of three finite numbers [x, y, yaw], got {brief(origin)}")
    negate = doc.get("negate")
    if negate not in (0, 1, True, False) or negate is None:
        raise MapFormatError(f"{where}: 'negate' must be 0 or 1, got {brief(negate)}")
    mode = doc.get("mode", "trinary")
    if mode not in MODES:
        raise MapFormatError(f"{where}: 'mode' must be one of {', '.join(MODES)}, got {brief(mode)}")
    meta = {
        "image": (path.parent / image) if not os.path.isabs(image) else Path(image),
        "resolution": _number(doc, "resolution", where, positive=True),
        "origin": tuple(float(v) for v in origin),
        "negate": bool(negate),
        "occupied_thresh": _number(doc, "occupied_thresh", where, lo=0.0, hi=1.0),
        "free_thresh": _number(doc, "free_thresh", where, lo=0.0, hi=1.0),
        "mode": mode,
    }
    if meta["free_thresh"] > meta["occupied_thresh"]:
        raise MapFormatError(
            f"{where}: 'free_thresh' ({meta['free_thresh']}) must not exceed 'occupied_thresh' "
            f"({meta['occupied_thresh']})"
        )
    return meta


def occupancy_from_pixels(shade: np.ndarray, alpha: np.ndarray | None, *, negate: bool,
                          occupied_thresh: float, free_thresh: float, mode: str) -> np.ndarray:
    """Occupancy values (int8) of image pixels, by map_server's rules (module docstring)."""
    if mode == "raw":
        value = np.round(shade * 255.0)
        return np.where(value <= 100, value, -1).astype(np.int8)
    if mode == "trinary" and alpha is not None:
        shade = (3.0 * shade + alpha) / 4.0
    occ = shade if negate else 1.0 - shade
    out = np.full(shade.shape, -1, np.int8)
    out[occ > occupied_thresh] = 100
    out[occ < free_thresh] = 0
    if mode == "scale":
        between = (occ <= occupied_thresh) & (occ >= free_thresh)
        span = occupied_thresh - free_thresh
        if span > 0:
            out[between] = np.rint((occ[between] - free_thresh) / span * 100.0).astype(np.int8)
        if alpha is not None:
            out[alpha < 1.0] = -1
    return out


def load_map(path: str | os.PathLike) -> OccupancyGrid:
    """Load a map_server map (``map.yaml`` and its image) as an :class:`OccupancyGrid`."""
    meta = parse_map_yaml(path)
    shade, alpha = read_image_channels(meta["image"])
    data = occupancy_from_pixels(
        shade, alpha, negate=meta["negate"], occupied_thresh=meta["occupied_thresh"],
        free_thresh=meta["free_thresh"], mode=meta["mode"],
    )
    try:
        return OccupancyGrid(data, meta["resolution"], meta["origin"])
    except MapValueError as err:
        raise MapFormatError(f"{path}: {err}") from err


def _is_trinary(data: np.ndarray) -> bool:
    return bool(np.isin(data, (-1, 0, 100)).all())


def encode_map(grid: OccupancyGrid, *, mode: str | None = None, image_name: str = "map.pgm") -> tuple[bytes, dict]:
    """The image file (bytes) and the YAML metadata (a dict naming ``image_name``) that
    :func:`save_map` writes for ``grid``; ``mode`` as there."""
    if mode is None:
        mode = "trinary" if _is_trinary(grid.data) else "scale"
    if mode not in MODES:
        raise MapValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    data = grid.data.astype(np.int16)
    unknown = (data < 0) | (data > 100)
    if mode == "trinary":
        pixels = np.full(data.shape, 205, np.uint8)
        pixels[~unknown & (data <= round(SAVE_FREE_THRESH * 100))] = 254
        pixels[~unknown & (data >= round(SAVE_OCCUPIED_THRESH * 100))] = 0
        image = Image.fromarray(pixels)
        occupied_thresh, free_thresh = SAVE_OCCUPIED_THRESH, SAVE_FREE_THRESH
    elif mode == "scale":
        grey = np.round((100.0 - np.clip(data, 0, 100)) / 100.0 * 255.0).astype(np.uint8)
        grey[unknown] = 128
        alpha = np.where(unknown, 0, 255).astype(np.uint8)
        image = Image.fromarray(np.dstack([grey, grey, grey, alpha]))
        occupied_thresh, free_thresh = 1.0, 0.0
    else:
        pixels = np.where(unknown, 255, data).astype(np.uint8)
        image = Image.fromarray(pixels)
        occupied_thresh, free_thresh = SAVE_OCCUPIED_THRESH, SAVE_FREE_THRESH
    buffer = io.BytesIO()
    image.save(buffer, format="PNG" if Path(image_name).suffix.lower() == ".png" else "PPM")
    meta = {
        "image": image_name,
        "mode": mode,
        "resolution": grid.resolution,
        "origin": [float(v) for v in grid.origin],
        "negate": 0,
        "occupied_thresh": occupied_thresh,
        "free_thresh": free_thresh,
    }
    return buffer.getvalue(), meta


def map_yaml_text(meta: dict, image: str) -> bytes:
    """The ``map.yaml`` text of ``meta`` (from :func:`encode_map`) naming the image file ``image``."""
    text = yaml.safe_dump({**meta, "image": image}, sort_keys=False, default_flow_style=None)
    return text.encode("utf-8")


def default_image_name(path: str | os.PathLike, grid: OccupancyGrid, mode: str | None = None) -> str:
    """The image name :func:`save_map` gives the map ``path`` (``map.yaml`` -> ``map.pgm``, or
    ``map.png`` in scale mode)."""
    if mode is None:
        mode = "trinary" if _is_trinary(grid.data) else "scale"
    return Path(path).with_suffix(".png" if mode == "scale" else ".pgm").name


def committed_image(path: str | os.PathLike) -> str | None:
    """The ``image:`` an existing map YAML names (as written), or None when there is none or
    it cannot be read; for writers deciding what to replace, never raises."""
    try:
        doc = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError, yaml.YAMLError, RecursionError):
        return None
    image = doc.get("image") if isinstance(doc, dict) else None
    return image if isinstance(image, str) and image.strip() else None


def save_map(grid: OccupancyGrid, path: str | os.PathLike, *, mode: str | None = None,
             image_name: str | None = None) -> Path:
    """Write ``grid`` as ``path`` (YAML) plus an image next to it; returns the image path.

    ``mode`` defaults to ``trinary`` (PGM) when every cell is -1, 0 or 100 and to ``scale``
    (PNG with alpha) otherwise, so the saved map always loads back unchanged. The YAML is
    the commit point (:func:`intellimove.io.atomic.replace_files`): over an existing map the
    image is written and ``fsync``-ed under a hidden new name, the YAML is replaced to name
    it, then the image takes its usual name and the YAML is replaced once more, so that the
    YAML always names the complete old or new image.
    """
    path = Path(path)
    if image_name is None:
        image_name = default_image_name(path, grid, mode)
    data, meta = encode_map(grid, mode=mode, image_name=image_name)
    replace_files(path.parent, path.name, {image_name: data},
                  lambda names: map_yaml_text(meta, names[image_name]))
    return path.parent / image_name
