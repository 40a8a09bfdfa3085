"""The metric layer: occupancy grids and Nav2-style costmaps.

Frames and indices (see DESIGN.md):

* The **map frame** is metric: x to the right, y up, yaw in radians.
* A grid is indexed ``(row, col)``; row 0 is the *top* row of the image, exactly as the
  map_server image is stored. The ``origin`` is the map-frame pose ``(x, y, yaw)`` of the
  lower-left corner of cell ``(row=H-1, col=0)``, as ROS ``map_server`` defines it.
* Occupancy cells are ``int8`` like ``nav_msgs/OccupancyGrid``: 0 free ... 100 occupied,
  -1 unknown. Costmap cells are ``uint8`` with Nav2 values: 0 free, 1-252 inflated cost,
  253 inscribed, 254 lethal, 255 unknown. All conversions between the two live here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .errors import MapValueError

#: Cell size (m) of the grids the project makes: floor plans rasterised, SLAM maps built.
DEFAULT_RESOLUTION = 0.05

#: Cell index/indices: a Python or numpy integer, or an integer array (row or col).
CellIndex = int | np.integer | np.ndarray

UNKNOWN = -1
FREE = 0
OCCUPIED = 100
#: Occupancy value from which a cell counts as an obstacle (map_server's default 0.65).
OCCUPIED_THRESHOLD = 65

COST_FREE = 0
COST_INSCRIBED = 253
COST_LETHAL = 254
COST_UNKNOWN = 255
#: Largest grid (cells) read from an image or segmented into rooms: 50 M cells (e.g. 7000 x 7000,
#: 350 m x 350 m at 0.05 m). Segmentation keeps ~20 bytes of working arrays per cell and
#: ``build`` (segmentation, then the navigation graph) peaks near 65 bytes per cell, so the
#: limit costs at most ~3.5 GB; images claiming more are refused from their header, before
#: decoding.
MAX_CELLS = 50_000_000


def _readonly(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view


def _check_geometry(resolution: float, origin: tuple[float, float, float]) -> tuple:
    if not (isinstance(resolution, int | float) and math.isfinite(resolution) and resolution > 0):
        raise MapValueError(f"resolution must be a finite number > 0 (metres/cell), got {resolution!r}")
    if len(origin) != 3 or not all(math.isfinite(float(v)) for v in origin):
        raise MapValueError(f"origin must be three finite numbers (x, y, yaw), got {origin!r}")
    return tuple(float(v) for v in origin)


class _GridFrame:
    """World <-> cell transforms shared by occupancy grids and costmaps."""

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float]

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        rows, cols = self.data.shape  # 2-D: checked on construction
        return rows, cols

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        return int(self.data.shape[1])

    def cell_to_world(self, row: CellIndex, col: CellIndex) -> tuple:
        """Map-frame ``(x, y)`` in metres of the centre of cell(s) ``(row, col)``."""
        row = np.asarray(row, dtype=float)
        col = np.asarray(col, dtype=float)
        u = (col + 0.5) * self.resolution
        v = (self.height - 1 - row + 0.5) * self.resolution
        ox, oy, yaw = self.origin
        if yaw == 0.0:
            return ox + u, oy + v
        c, s = math.cos(yaw), math.sin(yaw)
        return ox + c * u - s * v, oy + s * u + c * v

    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """Integer ``(row, col)`` of the cell(s) containing map-frame point(s) ``(x, y)`` (m).

        Points outside the grid give indices outside ``[0, H) x [0, W)``; check with
        :meth:`in_bounds`.
        """
        u, v = self.world_to_grid_metres(x, y)
        col = np.floor(u / self.resolution).astype(np.int64)
        row = self.height - 1 - np.floor(v / self.resolution).astype(np.int64)
        return row, col

    def world_to_grid_metres(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """Point(s) in the grid's own axes (metres from the origin corner, before yaw)."""
        ox, oy, yaw = self.origin
        dx = np.asarray(x, dtype=float) - ox
        dy = np.asarray(y, dtype=float) - oy
        if yaw == 0.0:
            return dx, dy
        c, s = math.cos(yaw), math.sin(yaw)
        return c * dx + s * dy, -s * dx + c * dy

    def in_bounds(self, row: CellIndex, col: CellIndex) -> np.ndarray:
        """Whether cell index/indices lie inside the grid."""
        row = np.asarray(row)
        col = np.asarray(col)
        return (row >= 0) & (row < self.height) & (col >= 0) & (col < self.width)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` in metres of the grid's area (for yaw = 0)."""
        ox, oy, _ = self.origin
        return ox, ox + self.width * self.resolution, oy, oy + self.height * self.resolution


@dataclass(frozen=True, eq=False)
class OccupancyGrid(_GridFrame):
    """A 2D occupancy grid.

    Parameters
    ----------
    data : (H, W) array of int8
        -1 unknown, 0 free ... 100 occupied; row 0 is the top row (largest y).
    resolution : float
        Cell size in metres.
    origin : (x, y, yaw)
        Map-frame pose of the lower-left corner of cell ``(H-1, 0)`` (metres, radians).

    Examples
    --------
    >>> g = OccupancyGrid(np.zeros((2, 3), np.int8), 0.5, (1.0, 2.0, 0.0))
    >>> [float(v) for v in g.cell_to_world(1, 0)]
    [1.25, 2.25]
    >>> [int(v) for v in g.world_to_cell(2.4, 2.9)]
    [0, 2]
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        data = np.asarray(self.data)
        if data.ndim != 2 or data.size == 0:
            raise MapValueError(f"occupancy data must be a non-empty 2D array, got shape {data.shape}")
        if data.dtype != np.int8:
            if not np.issubdtype(data.dtype, np.integer):
                raise MapValueError(f"occupancy data must be integers, got dtype {data.dtype}")
            if data.min() < -1 or data.max() > 100:
                raise MapValueError("occupancy values must lie in -1..100")
            data = data.astype(np.int8)
        elif data.min() < -1 or data.max() > 100:
            raise MapValueError("occupancy values must lie in -1..100")
        object.__setattr__(self, "data", _readonly(data))
        object.__setattr__(self, "origin", _check_geometry(self.resolution, self.origin))
        object.__setattr__(self, "resolution", float(self.resolution))

    @property
    def unknown(self) -> np.ndarray:
        """Boolean mask of unknown cells."""
        return self.data < 0

    @property
    def occupied(self) -> np.ndarray:
        """Boolean mask of obstacle cells (value >= :data:`OCCUPIED_THRESHOLD`)."""
        return self.data >= OCCUPIED_THRESHOLD

    @property
    def free(self) -> np.ndarray:
        """Boolean mask of known cells below the obstacle threshold."""
        return (self.data >= 0) & (self.data < OCCUPIED_THRESHOLD)

    def with_data(self, data: np.ndarray) -> OccupancyGrid:
        """A grid with the same geometry and new cells."""
        if data.shape != self.shape:
            raise MapValueError(f"new data has shape {data.shape}, grid has {self.shape}")
        return OccupancyGrid(data, self.resolution, self.origin)


@dataclass(frozen=True, eq=False)
class Costmap(_GridFrame):
    """A Nav2-style costmap (uint8 cells, same geometry as the grid it came from).

    ``robot_radius`` and ``inflation_radius`` are in metres. A robot's centre may stand on
    cells whose cost is below :data:`COST_INSCRIBED`; see :attr:`traversable`.
    """

    data: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    robot_radius: float
    inflation_radius: float

    def __post_init__(self) -> None:
        data = np.asarray(self.data)
        if data.ndim != 2 or data.dtype != np.uint8:
            raise MapValueError(f"costmap data must be a 2D uint8 array, got {data.dtype} {data.shape}")
        object.__setattr__(self, "data", _readonly(data))
        object.__setattr__(self, "origin", _check_geometry(self.resolution, self.origin))

    @property
    def traversable(self) -> np.ndarray:
        """Cells where the robot's centre can be without touching an obstacle."""
        return self.data < COST_INSCRIBED

    @property
    def lethal(self) -> np.ndarray:
        return self.data == COST_LETHAL


def distance_to_zero(mask: np.ndarray, *, border_is_zero: bool = False) -> np.ndarray:
    """Exact Euclidean distance (cells, float32) from each nonzero cell of ``mask`` (row, col) to
    the centre of the nearest zero cell; with ``border_is_zero`` the cells just outside the
    array count as zero, so a mask with no zero at its edge still has finite distances.

    OpenCV's precise transform (``DIST_MASK_PRECISE``) gives values a few 1e-5 off that differ
    between its serial and parallel code paths, so which of two equally distant cells is
    farthest (a room's anchor, say) changed from run to run. A squared distance between cell
    centres is an integer: rounding it makes the result exact, and the same on every run
    (exact to 2,000 cells, 100 m at 5 cm).

    >>> distance_to_zero(np.array([[0, 1, 1, 1]], np.uint8)).tolist()
    [[0.0, 1.0, 2.0, 3.0]]
    """
    m = np.pad(mask, 1) if border_is_zero else mask
    d = cv2.distanceTransform(m.astype(np.uint8, copy=False), cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float64)
    exact = np.sqrt(np.rint(d * d)).astype(np.float32)
    return exact[1:-1, 1:-1] if border_is_zero else exact


def inflate(
    grid: OccupancyGrid,
    robot_radius: float,
    *,
    inflation_radius: float | None = None,
    cost_scaling_factor: float = 3.0,
    unknown_is_obstacle: bool = False,
) -> Costmap:
    """Nav2 costmap of ``grid`` inflated for a round robot.

    Cost of a non-obstacle cell at distance ``d`` (metres, cell centre to nearest obstacle
    cell centre), as Nav2's ``InflationLayer`` computes it:

    * ``d == 0``: 254 (lethal: the obstacle itself),
    * ``d <= robot_radius``: 253 (inscribed: the robot would touch the obstacle),
    * ``d <= inflation_radius``: ``int(252 * exp(-cost_scaling_factor * (d - robot_radius)))``,
    * farther: 0.

    Unknown cells stay 255. They are not inflated unless ``unknown_is_obstacle``.

    Parameters
    ----------
    grid : OccupancyGrid
    robot_radius : float
        Inscribed radius of the robot in metres (>= 0).
    inflation_radius : float, optional
        Radius of the decaying cost band in metres; default ``robot_radius + 0.5``.
    cost_scaling_factor : float
        Decay rate of the cost per metre (Nav2's parameter of the same name).
    unknown_is_obstacle : bool
        Also inflate around unknown cells (for maps whose unknown area is outside walls).

    Examples
    --------
    >>> g = OccupancyGrid(np.array([[0, 0, 0, 100]], np.int8), 0.1)
    >>> inflate(g, 0.15, inflation_radius=0.15).data.tolist()
    [[0, 0, 253, 254]]
    """
    if not (math.isfinite(robot_radius) and robot_radius >= 0):
        raise MapValueError(f"robot_radius must be a finite number >= 0 (metres), got {robot_radius}")
    if inflation_radius is None:
        inflation_radius = robot_radius + 0.5
    if not (math.isfinite(inflation_radius) and inflation_radius >= robot_radius):
        raise MapValueError(
            f"inflation_radius ({inflation_radius}) must be finite and >= robot_radius ({robot_radius})"
        )
    obstacle = grid.occupied
    if unknown_is_obstacle:
        obstacle = obstacle | grid.unknown
    cost = np.zeros(grid.shape, np.uint8)
    if obstacle.any():
        # distance (in cells) from each cell centre to the nearest obstacle cell centre
        d = distance_to_zero(~obstacle) * grid.resolution
        band = (d > robot_radius) & (d <= inflation_radius)
        cost[band] = (252.0 * np.exp(-cost_scaling_factor * (d[band] - robot_radius))).astype(np.uint8)
        # tolerance: distances from the transform carry float32 rounding
        cost[d <= robot_radius + 1e-6] = COST_INSCRIBED
    cost[grid.occupied] = COST_LETHAL
    cost[grid.unknown] = COST_UNKNOWN
    return Costmap(cost, grid.resolution, grid.origin, float(robot_radius), float(inflation_radius))


def costmap_to_occupancy(costmap: Costmap) -> OccupancyGrid:
    """Occupancy grid of a costmap: lethal -> 100, unknown -> -1, anything else -> 0."""
    data = np.zeros(costmap.shape, np.int8)
    data[costmap.data == COST_LETHAL] = OCCUPIED
    data[costmap.data == COST_UNKNOWN] = UNKNOWN
    return OccupancyGrid(data, costmap.resolution, costmap.origin)
