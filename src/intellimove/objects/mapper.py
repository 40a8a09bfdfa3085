"""The incremental object mapper: a detector's stream in, one instance per real object out.

:class:`ObjectMapper` keeps a set of *tracks* — candidate objects with a fused position
(Gaussian, map frame), a label distribution (detections per label) and an existence score
(:mod:`.existence`). Each :class:`~.detections.Frame`:

1. **associate** its detections to tracks near the sensor, one global assignment per frame
   (:mod:`.association`: Mahalanobis gate, label cost, a new track when nothing fits);
2. **fuse** each associated detection into its track (a static Kalman update with a small
   random-walk process noise, so a nudged object follows), count its label, add a hit;
3. **start** a tentative track for every detection left over;
4. **count a miss** for every track the frame may have seen but did not, weighted by the
   probability that it was in view: its uncertain position against the edges of the field of
   view and range (:func:`.visibility.view_probability`), and in line of sight on the
   occupancy grid with walls widened by a cell — a track behind a wall, out of range or
   beside the view keeps its score, one at the edge of the view loses a part of a miss;
5. **merge** tracks of one label that have converged on one place (duplicates);
6. **confirm** tracks with enough detections and score (they enter the map: *added*),
   **delete** tracks whose score fell (confirmed ones leave the map: *removed*). An instance
   that vanished and an instance of its label that appeared after it was last seen are taken
   to be one object that *moved*: the new place keeps the old id.

The semantic map — and, when given, the :class:`~intellimove.planning.SemanticPlanner` built
on it — is updated in place as instances are added, removed, moved, or their fused position
drifts by more than ``sync_distance``; :meth:`ObjectMapper.flush` writes the final fused
values. Edges of objects that were removed or moved are dropped from ``smap.edges``
(:func:`intellimove.graph.edges.build_graph` recomputes them).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from ..core.detections import Frame
from ..core.errors import MapValueError
from ..core.semantic_map import ObjectInstance, SemanticMap, object_node
from .association import CHI2_2_95, CHI2_2_99, assign, association_costs, inverse2
from .existence import ExistenceModel
from .rooms import ROOM_SEARCH, assign_room
from .visibility import LineOfSight, view_probability

_I2 = np.eye(2)
_TOGETHER = "together"  # a pair of tracks detected in one frame: two objects
_NEGLIGIBLE_VIEW = 0.01  # in view less likely than this: no miss (< 0.4 % of one), no line of sight computed


@dataclass(frozen=True)
class MapperConfig:
    """Parameters of :class:`ObjectMapper` (metres, radians, seconds).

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
    :func:`~.rooms.assign_room`.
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


class EventKind(StrEnum):
    ADDED = "added"  # a new instance entered the map
    MERGED = "merged"  # a duplicate instance (``other``) was fused into ``id``
    MOVED = "moved"  # instance ``id`` is now at (x, y), it was at ``origin``
    REMOVED = "removed"  # instance ``id`` was expected in view but not seen, and left the map


@dataclass(frozen=True)
class MapEvent:
    """A change of the object layer, at ``frame`` (its number) and ``time`` (s); positions
    are map frame (m). For ``moved``: ``origin`` is where it was, ``other`` the id the new
    place had been added under (if it had been). For ``merged``: ``other`` is the duplicate."""

    kind: EventKind
    frame: int
    time: float
    id: str
    label: str
    x: float
    y: float
    room: int | None
    other: str | None = None
    origin: tuple[float, float] | None = None


@dataclass(frozen=True)
class Track:
    """A read-only view of one track (see :meth:`ObjectMapper.tracks`)."""

    id: str | None  # None while tentative
    label: str
    label_counts: tuple[tuple[str, int], ...]
    x: float
    y: float
    covariance: tuple[float, float, float]
    existence: float  # P(exists)
    hits: int
    confirmed: bool
    from_map: bool  # came from the input map's object layer
    first_seen: float  # s; -inf for an instance of the input map not seen yet
    last_seen: float


@dataclass
class _Vanished:
    id: str
    label: str
    x: float
    y: float
    last_seen: float


class _Store:
    """Struct-of-arrays storage of tracks; a slot is reused after its track dies."""

    def __init__(self, capacity: int = 256) -> None:
        self.n = 0
        self.free: list[int] = []
        self.mu = np.zeros((capacity, 2))
        self.P = np.zeros((capacity, 2, 2))
        self.logodds = np.zeros(capacity)
        self.hits = np.zeros(capacity, np.int64)
        self.alive = np.zeros(capacity, bool)
        self.confirmed = np.zeros(capacity, bool)
        self.from_map = np.zeros(capacity, bool)
        self.t_update = np.zeros(capacity)
        self.first_seen = np.zeros(capacity)
        self.last_seen = np.zeros(capacity)
        self.size_sum = np.zeros((capacity, 3))
        self.size_n = np.zeros(capacity)
        self.radius = np.zeros(capacity)  # half the longer side of the footprint (m)
        self.half_side = np.zeros(capacity)  # half the shorter side (m)
        self.counts = np.zeros((capacity, 8))
        self.pseudo = np.full(capacity, -1, np.int64)  # label of an input-map instance (a pseudo-count)
        self.top = np.zeros(capacity, np.int64)  # the most frequent label (pseudo-count included)
        self.ids: list[str | None] = [None] * capacity
        self.base: list[ObjectInstance | None] = [None] * capacity  # the input-map instance, if any
        self.pushed: list[ObjectInstance | None] = [None] * capacity  # what the map holds for it
        self.fresh = np.zeros(capacity, bool)  # added in this run and not (yet) taken for a moved one
        self.uid = np.zeros(capacity, np.int64)  # never reused, unlike slots
        self.next_uid = 1

    def _grow(self) -> None:
        cap = len(self.alive)
        for name in ("mu", "P", "logodds", "hits", "alive", "confirmed", "from_map", "t_update", "first_seen",
                     "last_seen", "size_sum", "size_n", "radius", "half_side", "counts", "pseudo", "top", "fresh",
                     "uid"):
            a = getattr(self, name)
            b = np.zeros((2 * cap, *a.shape[1:]), a.dtype)
            if name == "pseudo":
                b[:] = -1
            b[:cap] = a
            setattr(self, name, b)
        self.ids += [None] * cap
        self.base += [None] * cap
        self.pushed += [None] * cap

    def add_label_column(self) -> None:
        k = self.counts.shape[1]
        self.counts = np.concatenate([self.counts, np.zeros((len(self.counts), k))], axis=1)

    def new(self) -> int:
        if self.free:
            s = self.free.pop()
        else:
            if self.n == len(self.alive):
                self._grow()
            s = self.n
            self.n += 1
        self.alive[s] = True
        self.uid[s] = self.next_uid
        self.next_uid += 1
        self.confirmed[s] = self.from_map[s] = self.fresh[s] = False
        self.hits[s] = 0
        self.size_sum[s] = 0.0
        self.size_n[s] = 0.0
        self.counts[s] = 0.0
        self.pseudo[s] = -1
        self.ids[s] = self.base[s] = self.pushed[s] = None
        return s

    def kill(self, s: int) -> None:
        self.alive[s] = False
        self.confirmed[s] = False
        self.ids[s] = self.base[s] = self.pushed[s] = None
        self.free.append(s)

    def live(self) -> np.ndarray:
        return np.flatnonzero(self.alive[: self.n])

    def relabel(self, slots: np.ndarray | list[int]) -> None:
        """Recompute :attr:`top` of ``slots`` after their counts changed."""
        slots = np.asarray(slots, dtype=np.int64)
        c = self.counts[slots].copy()
        has = self.pseudo[slots] >= 0
        c[np.flatnonzero(has), self.pseudo[slots][has]] += 1.0
        self.top[slots] = np.argmax(c, axis=1)


class ObjectMapper:
    """Fuse frames of detections into the object layer of ``smap`` (see the module docstring).

    Parameters
    ----------
    smap : SemanticMap
        The map to keep up to date (in place). With ``planner``, ``planner.smap``.
    planner : SemanticPlanner, optional
        Updated through ``add_object`` (also for moves) / ``remove_object`` so that its
        next plan sees every change.
    config : MapperConfig, optional
    keep_objects : bool
        Start from the map's objects as confirmed instances (default) or clear the object
        layer and map from scratch.

    Examples
    --------
    >>> mapper = ObjectMapper(smap)                       # doctest: +SKIP
    >>> for frame in read_detections("run.jsonl").frames:  # doctest: +SKIP
    ...     mapper.process(frame)
    >>> mapper.flush(); smap.objects                      # doctest: +SKIP
    """

    def __init__(self, smap: SemanticMap, *, planner: Any = None, config: MapperConfig | None = None,
                 keep_objects: bool = True) -> None:
        if planner is not None and planner.smap is not smap:
            raise MapValueError("the planner plans on another map than the one given to the mapper")
        self.smap = smap
        self.planner = planner
        self.config = config or MapperConfig()
        self.existence = self.config.existence
        self.sight = LineOfSight(smap.grid, grow=self.config.sight_margin, step=0.5)
        self.events: list[MapEvent] = []
        self.stats = {"frames": 0, "detections": 0, "ignored": 0, "associated": 0, "started": 0, "misses": 0}
        self._store = _Store()
        self._labels: dict[str, int] = {}
        self._label_names: list[str] = []
        self._numbers: dict[str, int] = {}
        self._vanished: list[_Vanished] = []
        self._pairs: dict[tuple[int, int], Any] = {}  # (uid, uid) -> [wins, wins] or _TOGETHER
        self._frame = -1
        self._time = -math.inf
        self._sensors = np.empty((1024, 7))  # per frame: time, x, y, yaw, fov, range, min_range
        self._n_sensors = 0
        for oid in smap.objects:
            self._reserve(oid)
        if not keep_objects:
            for oid in list(smap.objects):
                self._drop(oid)
        for obj in list(smap.objects.values()):
            self._from_map(obj)

    # --- labels and ids -------------------------------------------------------------------
    def _label(self, name: str) -> int:
        k = self._labels.get(name)
        if k is None:
            k = self._labels[name] = len(self._label_names)
            self._label_names.append(name)
            if k >= self._store.counts.shape[1]:
                self._store.add_label_column()
        return k

    def _reserve(self, oid: str) -> None:
        prefix, _, number = oid.rpartition("#")
        if prefix and number.isdigit():
            self._numbers[prefix] = max(self._numbers.get(prefix, 0), int(number))

    def _new_id(self, label: str) -> str:
        prefix = "_".join(label.replace(":", "_").split())
        k = self._numbers.get(prefix, 0) + 1
        while f"{prefix}#{k}" in self.smap.objects:
            k += 1
        self._numbers[prefix] = k
        return f"{prefix}#{k}"

    # --- the map ------------------------------------------------------------------------
    def _drop_edges(self, oid: str) -> None:
        node = object_node(oid)
        if any(e.u == node or e.v == node for e in self.smap.edges):
            self.smap.edges = [e for e in self.smap.edges if e.u != node and e.v != node]

    def _put(self, obj: ObjectInstance) -> ObjectInstance:
        old = self.smap.objects.get(obj.id)
        if old is not None and (old.x, old.y) != (obj.x, obj.y):
            self._drop_edges(obj.id)
        if self.planner is not None:
            obj = self.planner.add_object(obj)
        else:
            self.smap.objects[obj.id] = obj
            self.smap.invalidate_graph()
        return obj

    def _drop(self, oid: str) -> None:
        self._drop_edges(oid)
        if self.planner is not None:
            self.planner.remove_object(oid)
        else:
            self.smap.objects.pop(oid, None)
            self.smap.invalidate_graph()

    def _from_map(self, obj: ObjectInstance) -> None:
        st = self._store
        s = st.new()
        st.mu[s] = (obj.x, obj.y)
        cov = obj.covariance or (self.config.prior_sigma ** 2, 0.0, self.config.prior_sigma ** 2)
        st.P[s] = [[cov[0], cov[1]], [cov[1], cov[2]]]
        st.logodds[s] = self.existence.maximum
        st.confirmed[s] = st.from_map[s] = True
        st.t_update[s] = self._time
        st.first_seen[s] = st.last_seen[s] = -math.inf
        for lab, n in obj.label_counts:
            st.counts[s, self._label(lab)] += n
        st.pseudo[s] = self._label(obj.label)
        st.relabel([s])
        if any(obj.size):
            st.size_sum[s] = obj.size
            st.size_n[s] = 1.0
        self._footprint(s)
        st.ids[s] = obj.id
        st.base[s] = st.pushed[s] = obj

    def _instance(self, s: int) -> ObjectInstance:
        """The map's instance for confirmed track ``s`` (its current fused values)."""
        st = self._store
        base = st.base[s]
        counts = st.counts[s]
        label = self._label_of(s)
        if base is not None and st.hits[s] == 0:
            return base  # an input-map instance not seen yet stays as it was
        x, y = (round(float(v), 4) for v in st.mu[s])
        p = st.P[s]
        cov = (float(f"{p[0, 0]:.6g}"), float(f"{p[0, 1]:.6g}"), float(f"{p[1, 1]:.6g}"))
        order = np.argsort(-counts, kind="stable")
        label_counts = tuple((self._label_names[k], int(counts[k])) for k in order if counts[k] > 0)
        size = tuple(round(float(v), 3) for v in st.size_sum[s] / st.size_n[s]) if st.size_n[s] else (0.0, 0.0, 0.0)
        if base is not None and not st.size_n[s]:
            size = base.size
        room = assign_room(self.smap, x, y, search=self.config.room_search)
        return ObjectInstance(
            id=st.ids[s] or "?", label=label, x=x, y=y, yaw=base.yaw if base is not None else 0.0,
            size=size, confidence=round(self.existence.probability(float(st.logodds[s])), 4), room=room,
            source="detected", covariance=cov, label_counts=label_counts)

    def _label_of(self, s: int) -> str:
        """The instance's label: its most frequent detected label (an input-map instance's own
        label counts as one detection)."""
        return self._label_names[int(self._store.top[s])]

    def _push(self, s: int) -> ObjectInstance:
        st = self._store
        obj = self._put(self._instance(s))
        st.pushed[s] = obj
        return obj

    def _needs_push(self, s: int) -> bool:
        pushed = self._store.pushed[s]
        if pushed is None:
            return True
        x, y = self._store.mu[s]
        return math.hypot(x - pushed.x, y - pushed.y) > self.config.sync_distance or pushed.label != self._label_of(s)

    # --- one frame ------------------------------------------------------------------------
    def process(self, frame: Frame) -> list[MapEvent]:
        """Fuse one frame; returns the events it caused (also appended to :attr:`events`)."""
        if frame.time < self._time:
            raise MapValueError(f"frame {frame.index} at {frame.time} s comes before the previous frame "
                                f"({self._time} s): frames must be given in time order")
        cfg, st = self.config, self._store
        first_event = len(self.events)
        self._frame, self._time = frame.index, frame.time
        t = frame.time
        sensor = frame.sensor
        if self._n_sensors == len(self._sensors):
            self._sensors = np.concatenate([self._sensors, np.empty_like(self._sensors)])
        self._sensors[self._n_sensors] = (t, sensor.x, sensor.y, sensor.yaw, sensor.fov, sensor.range, sensor.min_range)
        self._n_sensors += 1
        self.stats["frames"] += 1
        self.stats["detections"] += len(frame.detections)
        dets = [d for d in frame.detections if d.confidence >= cfg.min_confidence]
        self.stats["ignored"] += len(frame.detections) - len(dets)

        live = st.live()
        reach = sensor.range
        if dets:
            z = np.array([(d.x, d.y) for d in dets])
            reach = max(reach, float(np.hypot(z[:, 0] - sensor.x, z[:, 1] - sensor.y).max()))
            var = cfg.default_sigma ** 2
            r = np.array([[[d.cov[0], d.cov[1]], [d.cov[1], d.cov[2]]] if d.cov is not None
                          else [[var, 0.0], [0.0, var]] for d in dets])
            labels = np.array([self._label(d.label) for d in dets], dtype=np.int64)
        near = live[np.hypot(st.mu[live, 0] - sensor.x, st.mu[live, 1] - sensor.y) <= reach + 1.0] \
            if len(live) else live

        # 1. associate
        pairs: list[tuple[int, int]] = []
        unmatched = list(range(len(dets)))
        p_pred = None
        if dets and len(near):
            last = st.t_update[near]  # -inf: an input-map instance not updated yet (no drift counted)
            q = cfg.process_noise ** 2 * np.where(np.isfinite(last), np.maximum(t - last, 0.0), 0.0)
            p_pred = st.P[near] + q[:, None, None] * _I2
            counts = st.counts[near].copy()
            has_pseudo = st.pseudo[near] >= 0
            counts[np.flatnonzero(has_pseudo), st.pseudo[near][has_pseudo]] += 1.0
            share = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1e-12)
            cost = association_costs(z, r, labels, st.mu[near], p_pred, share, gate=cfg.gate,
                                     label_cost=cfg.label_cost)
            pairs, unmatched = assign(cost, cfg.gate)

        # 2. fuse
        matched = np.array([near[j] for _, j in pairs], dtype=np.int64)
        if len(pairs):
            rows = np.array([i for i, _ in pairs])
            cols = np.array([j for _, j in pairs])
            pp = p_pred[cols]
            rr = r[rows]
            k = pp @ inverse2(pp + rr)
            st.mu[matched] += np.einsum("nij,nj->ni", k, z[rows] - st.mu[matched])
            ik = _I2 - k
            st.P[matched] = ik @ pp @ ik.transpose(0, 2, 1) + k @ rr @ k.transpose(0, 2, 1)
            st.t_update[matched] = t
            st.last_seen[matched] = t
            st.hits[matched] += 1
            st.logodds[matched] = np.minimum(st.logodds[matched] + self.existence.hit, self.existence.maximum)
            np.add.at(st.counts, (matched, labels[rows]), 1.0)
            st.relabel(matched)
            for i, s in zip(rows.tolist(), matched.tolist(), strict=True):
                self._size(s, dets[i].size)
            self.stats["associated"] += len(pairs)

        # 3. start tentative tracks
        born = []
        for i in unmatched:
            s = st.new()
            st.mu[s] = z[i]
            st.P[s] = r[i]
            st.logodds[s] = self.existence.hit
            st.hits[s] = 1
            st.t_update[s] = st.first_seen[s] = st.last_seen[s] = t
            st.counts[s, labels[i]] = 1.0
            st.top[s] = labels[i]
            self._size(s, dets[i].size)
            born.append(s)
        self.stats["started"] += len(born)

        # 4. misses: in view (with probability q) but not detected
        looked = expected = np.zeros(0, np.int64)
        rest = np.delete(near, [j for _, j in pairs]) if pairs else near
        if len(rest):
            q = self._in_view(sensor, rest)
            looked = rest[q > 0]
            st.logodds[looked] += self.existence.partial_miss(q[q > 0])
            expected = rest[q >= cfg.clear_view]
            self.stats["misses"] += len(expected)
        own = matched[st.top[matched] == labels[rows]] if len(pairs) else matched
        self._exclusion(np.concatenate([own, np.array(born, np.int64)]), expected)
        for s in looked.tolist():
            if st.alive[s] and st.logodds[s] < self.existence.delete:
                self._delete(s)
        if self.stats["frames"] % 500 == 0:  # frame numbers may skip
            self._prune_pairs()

        # 5. merge duplicates, 6. confirm and sync
        touched = [s for s in matched.tolist() + born if st.alive[s]]
        seen_now = set(matched.tolist()) | set(born)
        if touched:
            live = st.live()
            t_ = np.array(touched)
            d = np.hypot(st.mu[t_, 0, None] - st.mu[None, live, 0], st.mu[t_, 1, None] - st.mu[None, live, 1])
            close = (d < 1.0) & (live[None, :] != t_[:, None]) & (st.top[live][None, :] == st.top[t_][:, None])
            for s in t_[close.any(axis=1)].tolist():
                if st.alive[s]:
                    self._merge_around(s, seen_now)
        ex = self.existence
        for s in touched:
            if not st.alive[s]:
                continue
            if not st.confirmed[s]:
                if st.hits[s] >= ex.min_hits and st.logodds[s] >= ex.confirm and not self._possible_duplicate(s):
                    self._confirm(s)
            elif self._needs_push(s):
                self._push(s)
        return self.events[first_event:]

    def _size(self, s: int, size: tuple[float, float, float] | None) -> None:
        st = self._store
        if size is not None:
            st.size_sum[s] += size
            st.size_n[s] += 1.0
        self._footprint(s)

    def _footprint(self, s: int) -> None:
        """Half the longer and the shorter side of track ``s``'s footprint (m), from the sizes
        its detections reported (else :attr:`MapperConfig.object_radius` for both)."""
        st = self._store
        mean = st.size_sum[s] / st.size_n[s] if st.size_n[s] else np.zeros(3)
        if min(mean[0], mean[1]) > 0:
            st.radius[s], st.half_side[s] = max(mean[0], mean[1]) / 2.0, min(mean[0], mean[1]) / 2.0
        else:
            st.radius[s] = st.half_side[s] = self.config.object_radius

    def _in_view(self, sensor, slots: np.ndarray) -> np.ndarray:
        """The probability that this frame (whose sensor is the last in the history) had each of
        tracks ``slots`` in view: their position uncertainty against the limits of the view
        and range, and 0 where the line of sight is blocked or the chance is negligible."""
        cfg, st = self.config, self._store
        pts = st.mu[slots]
        q = view_probability(self._sensors[self._n_sensors - 1, 1:], pts, st.P[slots], range_edge=cfg.range_edge,
                             angle_edge=cfg.angle_edge)
        q[q < _NEGLIGIBLE_VIEW] = 0.0
        idx = np.flatnonzero(q)
        if len(idx):
            q[idx] *= self.sight.clear((sensor.x, sensor.y), pts[idx],
                                       stop_short=np.minimum(0.5 * st.radius[slots[idx]], 0.3))
        return q

    # --- life and death ---------------------------------------------------------------------
    def _event(self, kind: EventKind, oid: str, label: str, x: float, y: float, room: int | None,
               other: str | None = None, origin: tuple[float, float] | None = None) -> None:
        self.events.append(MapEvent(kind, self._frame, self._time, oid, label, float(x), float(y), room, other,
                                    origin))

    def _confirm(self, s: int) -> None:
        st = self._store
        st.confirmed[s] = True
        label = self._label_of(s)
        x, y = st.mu[s]
        gone = [v for v in self._vanished if v.label == label and v.last_seen < st.first_seen[s]]
        if gone and self._newcomer(s):
            v = min(gone, key=lambda v: math.hypot(v.x - x, v.y - y))
            self._vanished.remove(v)
            st.ids[s] = v.id
            obj = self._push(s)
            self._event(EventKind.MOVED, v.id, label, obj.x, obj.y, obj.room, origin=(v.x, v.y))
            return
        st.ids[s] = self._new_id(label)
        st.fresh[s] = True
        obj = self._push(s)
        self._event(EventKind.ADDED, obj.id, label, obj.x, obj.y, obj.room)

    def _delete(self, s: int) -> None:
        st = self._store
        if not st.confirmed[s]:
            st.kill(s)
            return
        oid, label = st.ids[s], self._label_of(s)
        assert oid is not None
        heir = self._heir(s, label)
        if heir is not None:
            self._inherit(s, heir)
            return
        pushed = st.pushed[s]
        x, y = (pushed.x, pushed.y) if pushed is not None else tuple(st.mu[s])
        last_seen = float(st.last_seen[s])
        st.kill(s)
        # did it reappear elsewhere already? (an instance of its label first seen after it was last)
        cand = [c for c in st.live().tolist() if st.confirmed[c] and st.fresh[c] and self._label_of(c) == label
                and st.first_seen[c] > last_seen and self._newcomer(c)]
        if cand:
            c = min(cand, key=lambda c: math.hypot(st.mu[c, 0] - x, st.mu[c, 1] - y))
            added_as = st.ids[c]
            assert added_as is not None
            self._drop(added_as)
            self._drop(oid)
            st.ids[c] = oid
            st.fresh[c] = False
            st.pushed[c] = None
            obj = self._push(c)
            self._event(EventKind.MOVED, oid, label, obj.x, obj.y, obj.room, other=added_as, origin=(x, y))
            return
        self._drop(oid)
        self._vanished.append(_Vanished(oid, label, x, y, last_seen))
        self._event(EventKind.REMOVED, oid, label, x, y, pushed.room if pushed is not None else None)

    def _newcomer(self, s: int) -> bool:
        """Whether track ``s`` appeared where the robot had looked: its place clearly in view
        (``clear_view``, in line of sight) in at least ``newcomer_views`` frames before its first
        detection. Checked only when a move is considered (rare), against every past frame."""
        st, cfg = self._store, self.config
        need = cfg.newcomer_views
        hist = self._sensors[:self._n_sensors]
        hist = hist[hist[:, 0] < st.first_seen[s]]
        if len(hist) < need:
            return False
        x, y = st.mu[s]
        clear = view_probability(hist[:, 1:], st.mu[s], st.P[s], range_edge=cfg.range_edge,
                                 angle_edge=cfg.angle_edge) >= cfg.clear_view
        seen = 0
        stop = min(0.5 * float(st.radius[s]), 0.3)
        for k in np.flatnonzero(clear)[::-1][:200].tolist():  # latest first: lines of sight only as needed
            seen += bool(self.sight.clear((hist[k, 1], hist[k, 2]), np.array([[x, y]]), stop_short=stop)[0])
            if seen >= need:
                return True
        return False

    def _exclusion(self, detected: np.ndarray, missed: np.ndarray) -> None:
        """Update the pair evidence (``pair_radius``, ``exclusive_frames``): ``detected`` tracks
        were detected in this frame under their own label, ``missed`` ones expected but not
        detected at all. Two tracks of one label
        detected in one frame are two objects for good; a pair with ``exclusive_frames`` frames
        in which just one was detected is one object, and the track detected more often wins
        (:meth:`_resolve`)."""
        st, cfg = self._store, self.config
        if not len(detected):
            return
        det = detected.tolist()
        pts = st.mu[detected]
        for i, a in enumerate(det):
            for j in range(i + 1, len(det)):
                if st.top[a] == st.top[det[j]] and math.dist(pts[i], pts[j]) < cfg.pair_radius:
                    self._pairs[self._key(a, det[j])] = _TOGETHER
        for o in missed.tolist():
            d = np.hypot(pts[:, 0] - st.mu[o, 0], pts[:, 1] - st.mu[o, 1])
            for i in np.flatnonzero(d < cfg.pair_radius).tolist():
                a = det[i]
                if not (st.alive[a] and st.alive[o]) or st.top[a] != st.top[o]:
                    continue
                key = self._key(a, o)
                wins = self._pairs.get(key)
                if wins is _TOGETHER:
                    continue
                if wins is None:
                    wins = self._pairs[key] = [0, 0]
                wins[0 if key[0] == st.uid[a] else 1] += 1
                if wins[0] + wins[1] >= cfg.exclusive_frames:
                    del self._pairs[key]
                    a_wins = wins[0 if key[0] == st.uid[a] else 1]
                    o_wins = wins[1 if key[0] == st.uid[a] else 0]
                    self._resolve(a if a_wins >= o_wins else o, o if a_wins >= o_wins else a)

    def _key(self, a: int, b: int) -> tuple[int, int]:
        ua, ub = int(self._store.uid[a]), int(self._store.uid[b])
        return (ua, ub) if ua < ub else (ub, ua)

    def _resolve(self, winner: int, loser: int) -> None:
        """Two tracks of one object: the winner (detected where the loser was missed) keeps
        its position; the instance keeps the older identity."""
        st = self._store
        if st.confirmed[loser] and (not st.confirmed[winner] or self._older(loser, winner)):
            self._inherit(loser, winner)
        elif st.confirmed[loser]:
            oid = st.ids[loser]
            assert oid is not None
            st.kill(loser)
            self._drop(oid)
            obj = self._push(winner)
            self._event(EventKind.MERGED, obj.id, obj.label, obj.x, obj.y, obj.room, other=oid)
        else:
            st.kill(loser)

    def _older(self, a: int, b: int) -> bool:
        st = self._store
        return (bool(st.from_map[a]), -float(st.first_seen[a])) > (bool(st.from_map[b]), -float(st.first_seen[b]))

    def _possible_duplicate(self, c: int) -> bool:
        """Whether tentative track ``c`` may be a second track of a confirmed instance: one of
        its label within ``pair_radius`` that it was never detected together with."""
        st = self._store
        live = st.live()
        live = live[st.confirmed[live] & (st.top[live] == st.top[c])]
        d = np.hypot(st.mu[live, 0] - st.mu[c, 0], st.mu[live, 1] - st.mu[c, 1])
        return any(self._pairs.get(self._key(c, o)) is not _TOGETHER
                   for o in live[d < self.config.pair_radius].tolist())

    def _prune_pairs(self) -> None:
        st = self._store
        live = set(st.uid[st.live()].tolist())
        self._pairs = {k: v for k, v in self._pairs.items() if k[0] in live and k[1] in live}

    def _heir(self, s: int, label: str) -> int | None:
        """A younger track of ``label`` within the footprint of dying confirmed track ``s``
        that was detected after ``s`` last was: the same object, whose detections it took
        (a duplicate that won); ``None`` if there is none."""
        st = self._store
        live = st.live()
        live = live[live != s]
        if not len(live):
            return None
        d = np.hypot(st.mu[live, 0] - st.mu[s, 0], st.mu[live, 1] - st.mu[s, 1])
        ok = ((d < np.maximum(st.radius[live], st.radius[s])) & (st.last_seen[live] > st.last_seen[s])
              & (st.first_seen[live] > st.first_seen[s]))
        cand = [(float(dist), c) for dist, c in zip(d[ok].tolist(), live[ok].tolist(), strict=True)
                if self._label_of(c) == label]
        return min(cand)[1] if cand else None

    def _inherit(self, s: int, heir: int) -> None:
        """Track ``heir`` continues confirmed instance ``s``, which dies (module docstring)."""
        st = self._store
        oid = st.ids[s]
        assert oid is not None
        was = st.ids[heir] if st.confirmed[heir] else None
        st.ids[heir], st.pushed[heir], st.base[heir] = oid, st.pushed[s], st.base[s]
        st.confirmed[heir] = True
        st.from_map[heir] = st.from_map[s]
        st.fresh[heir] = st.fresh[s]
        st.pseudo[heir] = st.pseudo[s]
        st.relabel([heir])
        st.first_seen[heir] = min(st.first_seen[heir], st.first_seen[s])
        st.hits[heir] += st.hits[s]  # the instance's detections: both tracks'
        st.logodds[heir] = max(st.logodds[heir], self.existence.confirm)
        st.kill(s)
        if was is not None:
            self._drop(was)
        obj = self._push(heir)
        if was is not None:
            self._event(EventKind.MERGED, oid, obj.label, obj.x, obj.y, obj.room, other=was)

    def _merge_around(self, s: int, seen_now: set[int]) -> None:
        """Fuse into ``s`` (or ``s`` into) a track of its label that is the same object: both
        not detected in this frame, and either statistically one place (``merge_gate``) or
        so close that two objects would overlap (centres nearer than half the shorter side
        of the smaller footprint)."""
        st, cfg = self._store, self.config
        live = st.live()
        live = live[live != s]
        if not len(live):
            return
        d = st.mu[live] - st.mu[s]
        dist = np.hypot(d[:, 0], d[:, 1])
        label = self._label_of(s)
        for o, gap in zip(live[dist < 1.0].tolist(), dist[dist < 1.0].tolist(), strict=True):
            if (o in seen_now and s in seen_now) or self._label_of(o) != label:
                continue  # both detected in this frame: two objects
            delta = st.mu[o] - st.mu[s]
            sm = st.P[o] + st.P[s]
            d2 = float(delta @ inverse2(sm[None])[0] @ delta)
            if d2 > cfg.merge_gate and gap >= min(st.half_side[s], st.half_side[o]):
                continue
            keep, gone = (s, o) if self._rank(s) >= self._rank(o) else (o, s)
            self._absorb(keep, gone)
            if gone == s:
                return

    def _rank(self, s: int) -> tuple:
        st = self._store
        return (bool(st.confirmed[s]), bool(st.from_map[s]), int(st.hits[s]), -float(st.first_seen[s]))

    def _absorb(self, keep: int, gone: int) -> None:
        st = self._store
        info = inverse2(st.P[[keep, gone]])
        p = inverse2((info[0] + info[1])[None])[0]
        st.mu[keep] = p @ (info[0] @ st.mu[keep] + info[1] @ st.mu[gone])
        st.P[keep] = p
        st.counts[keep] += st.counts[gone]
        st.relabel([keep])
        st.hits[keep] += st.hits[gone]
        st.size_sum[keep] += st.size_sum[gone]
        st.size_n[keep] += st.size_n[gone]
        st.logodds[keep] = max(st.logodds[keep], st.logodds[gone])
        st.first_seen[keep] = min(st.first_seen[keep], st.first_seen[gone])
        st.last_seen[keep] = max(st.last_seen[keep], st.last_seen[gone])
        st.t_update[keep] = max(st.t_update[keep], st.t_update[gone])
        if st.confirmed[gone]:
            oid = st.ids[gone]
            assert oid is not None
            self._drop(oid)
            st.kill(gone)
            if st.confirmed[keep]:
                obj = self._push(keep)
                self._event(EventKind.MERGED, obj.id, obj.label, obj.x, obj.y, obj.room, other=oid)
            return
        st.kill(gone)

    # --- whole runs and results -----------------------------------------------------------------
    def run(self, frames: Iterable[Frame], *, progress: Callable[[int], None] | None = None) -> list[MapEvent]:
        """:meth:`process` every frame, then :meth:`flush`; ``progress`` is called with the
        number of frames done. Returns the events of the run."""
        first = len(self.events)
        for n, frame in enumerate(frames, start=1):
            self.process(frame)
            if progress is not None:
                progress(n)
        self.flush()
        return self.events[first:]

    def flush(self) -> None:
        """Write every confirmed instance's current fused values to the map (and planner)."""
        st = self._store
        for s in st.live().tolist():
            if st.confirmed[s] and (st.pushed[s] is None or st.hits[s] > 0):
                new = self._instance(s)
                if new != st.pushed[s]:
                    self._push(s)

    def tracks(self, *, tentative: bool = False) -> list[Track]:
        """Every confirmed track (and with ``tentative`` the unconfirmed ones too)."""
        st = self._store
        out = []
        for s in st.live().tolist():
            if not (st.confirmed[s] or tentative):
                continue
            c = st.counts[s]
            order = np.argsort(-c, kind="stable")
            p = st.P[s]
            out.append(Track(st.ids[s] if st.confirmed[s] else None, self._label_of(s),
                             tuple((self._label_names[k], int(c[k])) for k in order if c[k] > 0),
                             float(st.mu[s, 0]), float(st.mu[s, 1]),
                             (float(p[0, 0]), float(p[0, 1]), float(p[1, 1])),
                             self.existence.probability(float(st.logodds[s])), int(st.hits[s]),
                             bool(st.confirmed[s]), bool(st.from_map[s]), float(st.first_seen[s]),
                             float(st.last_seen[s])))
        return out

    def near(self, x: float, y: float, radius: float, *, label: str | None = None) -> list[str]:
        """Ids of the confirmed instances (of ``label``, if given) within ``radius`` metres of
        map point ``(x, y)``, nearest first."""
        st = self._store
        live = st.live()
        live = live[st.confirmed[live]]
        d = np.hypot(st.mu[live, 0] - x, st.mu[live, 1] - y)
        hits = sorted((float(dist), s) for dist, s in zip(d.tolist(), live.tolist(), strict=True) if dist <= radius)
        return [st.ids[s] for _, s in hits if label is None or self._label_of(s) == label]  # type: ignore[misc]

    def instances(self) -> list[ObjectInstance]:
        """The confirmed instances with their current fused values (what :meth:`flush` writes)."""
        st = self._store
        return [self._instance(s) for s in st.live().tolist() if st.confirmed[s]]


def summarise(before: dict[str, ObjectInstance], after: dict[str, ObjectInstance], events: list[MapEvent], *,
              moved_at: float = 0.5) -> dict[str, list[Any]]:
    """What a run changed in an object layer, for people: ``added`` (ids new in ``after``),
    ``removed`` (ids gone), ``moved`` (ids whose position changed by more than ``moved_at``
    metres: ``(id, from, to)``), ``merged`` (duplicates fused: ``(kept id, fused id)``),
    ``updated`` (ids re-observed that stayed within ``moved_at``) and ``unchanged``."""
    added = sorted(set(after) - set(before))
    removed = sorted(set(before) - set(after))
    moved, updated, unchanged = [], [], []
    for oid in sorted(set(before) & set(after)):
        a, b = before[oid], after[oid]
        if a == b:
            unchanged.append(oid)
        elif math.hypot(a.x - b.x, a.y - b.y) > moved_at:
            moved.append((oid, a, b))
        else:
            updated.append(oid)
    merged = [(e.id, e.other) for e in events if e.kind is EventKind.MERGED]
    return {"added": added, "removed": removed, "moved": moved, "merged": merged, "updated": updated,
            "unchanged": unchanged}

