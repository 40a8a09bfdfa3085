"""The parameters of the object mapper (:class:`MapperConfig`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..core.errors import MapValueError
from ..core.semantic_map import ROOM_SEARCH
from .association import CHI2_2_95, CHI2_2_99
from .existence import ExistenceModel


@dataclass(frozen=True)
class MapperConfig:
    """Parameters of :class:`~.mapper.ObjectMapper` (metres, radians, seconds).

    ``default_sigma``: position standard deviation assumed for a detection without a
    covariance. ``gate``/``label_cost``: association (:mod:`.association`). ``existence``:
    the existence filter. ``process_noise``: random walk of an object's position, m per
    sqrt(s). ``prior_sigma``: standard deviation of instances taken from the input map
    without a covariance. ``min_confidence``: detections below it are ignored.
    ``range_edge``/``angle_edge``: how gradually the detector's range and field of view end
    (standard deviations, m and rad), blurring the limits in the probability that a frame had
    an instance in view (:func:`.visibility.view_probability`), which weights its miss;
    ``sight_margin``: cells by which walls are widened for the line of sight. ``clear_view``:
    that probability from which a frame clearly saw a place (for duplicates and newcomers).
    ``merge_gate``: chi-square bound under which two tracks of one label are one object;
    ``pair_radius``/``exclusive_frames``: two tracks of one label within ``pair_radius``
    metres are one object once in ``exclusive_frames`` frames one was detected while the
    other was expected but missed, and never both were detected in one frame (two real
    objects in view are both detected in most frames: ``p_detect^2``).
    ``newcomer_views``: frames with its place in clear view before its first detection that
    (``clear_view``) make an instance a *newcomer* — something that appeared where the robot had looked before,
    the only kind that can be the new place of a moved object (an object merely seen for the
    first time is not).
    ``sync_distance``: drift of a fused position that is pushed to the map at once.
    ``object_radius``: footprint radius assumed when no size is known. ``room_search``: see
    :func:`~intellimove.core.semantic_map.assign_room`.
    """

    default_sigma: float = 0.15
    gate: float = CHI2_2_99
    label_cost: float = 6.0
    existence: ExistenceModel = field(default_factory=ExistenceModel)
    process_noise: float = 0.005
    prior_sigma: float = 0.1
    min_confidence: float = 0.0
    range_edge: float = 0.05
    angle_edge: float = math.radians(1.0)
    clear_view: float = 0.95
    sight_margin: int = 1
    merge_gate: float = CHI2_2_95
    pair_radius: float = 1.0
    exclusive_frames: int = 5
    newcomer_views: int = 3
    sync_distance: float = 0.2
    object_radius: float = 0.25
    room_search: float = ROOM_SEARCH

    def __post_init__(self) -> None:
        positive = ("default_sigma", "gate", "prior_sigma", "merge_gate", "pair_radius", "sync_distance",
                    "object_radius")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise MapValueError(f"mapper {name} must be a finite number > 0, got {v!r}")
        for name in ("label_cost", "process_noise", "min_confidence", "range_edge", "angle_edge", "room_search"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise MapValueError(f"mapper {name} must be a finite number >= 0, got {v!r}")
        if self.min_confidence > 1:
            raise MapValueError(f"mapper min_confidence must lie in [0, 1], got {self.min_confidence}")
        if not (isinstance(self.clear_view, int | float) and 0 < self.clear_view <= 1):
            raise MapValueError(f"mapper clear_view must lie in (0, 1], got {self.clear_view!r}")
        if not isinstance(self.newcomer_views, int) or self.newcomer_views < 1:
            raise MapValueError(f"mapper newcomer_views must be a whole number >= 1, got {self.newcomer_views!r}")
        if not isinstance(self.exclusive_frames, int) or self.exclusive_frames < 1:
            raise MapValueError(f"mapper exclusive_frames must be a whole number >= 1, got {self.exclusive_frames!r}")
        if not isinstance(self.sight_margin, int) or self.sight_margin < 0:
            raise MapValueError(f"mapper sight_margin must be a whole number of cells >= 0, got {self.sight_margin!r}")
