"""The object mapper's tracks: candidate objects, kept as parallel arrays in a :class:`TrackStore`.

A track has a fused position (a Gaussian: mean and 2x2 covariance, map frame, m and m²),
detections per label, an existence score (log-odds, :mod:`.existence`), its detections'
mean size and footprint, and times (s). It is *tentative* until it is *confirmed* and holds an
instance id; instances of the input map start confirmed. Tracks live in *slots*, indices
into the arrays; a slot is reused after its track dies, each track's ``uid`` never is.

The arrays are public for reading (vectorised queries over many slots); every change goes
through a method, so that the fields of a track always change together.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.semantic_map import ObjectInstance
from .fusion import fuse_two, kalman_update

#: The per-slot arrays, grown together.
_ARRAYS = ("mu", "P", "logodds", "hits", "alive", "confirmed", "from_map", "t_update", "first_seen", "last_seen",
           "size_sum", "size_n", "radius", "half_side", "counts", "pseudo", "top", "fresh", "uid")


@dataclass(frozen=True)
class Track:
    """A read-only view of one track (see :meth:`~.mapper.ObjectMapper.tracks`)."""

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


class TrackStore:
    """Struct-of-arrays storage of tracks, and their label vocabulary.

    Per slot: ``mu`` (2,) and ``P`` (2, 2) the fused position (m, m²); ``logodds`` existence;
    ``hits`` detections; ``alive``, ``confirmed``, ``from_map`` (an input-map instance);
    ``t_update``, ``first_seen``, ``last_seen`` (s; ``-inf`` for an input-map instance not
    seen yet); ``size_sum``/``size_n`` the reported sizes (m); ``radius``/``half_side`` half
    the longer and the shorter side of the footprint (m); ``counts`` detections per label
    number; ``pseudo`` the label number of an input-map instance's own label (counted as one
    detection, a pseudo-count) or -1; ``top`` the most frequent label (pseudo-count included);
    ``fresh``: added in this run and not (yet) taken for a moved one; ``uid``; ``ids`` the
    instance id of a confirmed track; ``base`` the input-map instance; ``pushed`` what the map
    holds for it.

    ``object_radius`` (m): the footprint assumed when no size is known.
    """

    def __init__(self, *, object_radius: float, capacity: int = 256) -> None:
        self.object_radius = object_radius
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
        self.radius = np.zeros(capacity)
        self.half_side = np.zeros(capacity)
        self.counts = np.zeros((capacity, 8))
        self.pseudo = np.full(capacity, -1, np.int64)
        self.top = np.zeros(capacity, np.int64)
        self.fresh = np.zeros(capacity, bool)
        self.uid = np.zeros(capacity, np.int64)
        self.next_uid = 1
        self.ids: list[str | None] = [None] * capacity
        self.base: list[ObjectInstance | None] = [None] * capacity
        self.pushed: list[ObjectInstance | None] = [None] * capacity
        self._labels: dict[str, int] = {}
        self._label_names: list[str] = []

    # --- labels -----------------------------------------------------------------------------
    def label_number(self, name: str) -> int:
        """The column of label ``name`` in :attr:`counts` (a new one for a label not seen yet)."""
        k = self._labels.get(name)
        if k is None:
            k = self._labels[name] = len(self._label_names)
            self._label_names.append(name)
            if k >= self.counts.shape[1]:
                width = self.counts.shape[1]
                self.counts = np.concatenate([self.counts, np.zeros((len(self.counts), width))], axis=1)
        return k

    def label_of(self, s: int) -> str:
        """Track ``s``'s label: its most frequent detected label (an input-map instance's own
        label counts as one detection)."""
        return self._label_names[int(self.top[s])]

    def label_counts(self, s: int) -> tuple[tuple[str, int], ...]:
        """``(label, detections)`` of track ``s``, most frequent first (the pseudo-count not included)."""
        c = self.counts[s]
        order = np.argsort(-c, kind="stable")
        return tuple((self._label_names[k], int(c[k])) for k in order if c[k] > 0)

    def label_shares(self, slots: np.ndarray) -> np.ndarray:
        """``(len(slots), labels)``: the fraction of each track's detections per label
        (pseudo-count included)."""
        c = self._counts_with_pseudo(slots)
        return c / np.maximum(c.sum(axis=1, keepdims=True), 1e-12)

    def _counts_with_pseudo(self, slots: np.ndarray) -> np.ndarray:
        c = self.counts[slots].copy()
        has = self.pseudo[slots] >= 0
        c[np.flatnonzero(has), self.pseudo[slots][has]] += 1.0
        return c

    def _relabel(self, slots: np.ndarray | list[int]) -> None:
        """Recompute :attr:`top` of ``slots`` after their counts changed."""
        slots = np.asarray(slots, dtype=np.int64)
        self.top[slots] = np.argmax(self._counts_with_pseudo(slots), axis=1)

    # --- queries ----------------------------------------------------------------------------
    def live(self) -> np.ndarray:
        """The slots of the live tracks, in slot order."""
        return np.flatnonzero(self.alive[: self.n])

    def confirmed_slots(self) -> np.ndarray:
        """The slots of the live confirmed tracks, in slot order."""
        live = self.live()
        return live[self.confirmed[live]]

    def within(self, x: float, y: float, radius: float) -> np.ndarray:
        """The live tracks whose mean lies within ``radius`` metres of map point ``(x, y)``."""
        live = self.live()
        if not len(live):
            return live
        return live[np.hypot(self.mu[live, 0] - x, self.mu[live, 1] - y) <= radius]

    def confirmed_near(self, x: float, y: float, radius: float, *, label: str | None = None) -> list[int]:
        """The confirmed tracks (of ``label``, if given) within ``radius`` metres of map point
        ``(x, y)``, nearest first."""
        live = self.confirmed_slots()
        d = np.hypot(self.mu[live, 0] - x, self.mu[live, 1] - y)
        hits = sorted((float(dist), s) for dist, s in zip(d.tolist(), live.tolist(), strict=True) if dist <= radius)
        return [s for _, s in hits if label is None or self.label_of(s) == label]

    def instance_id(self, s: int) -> str:
        """The instance id of confirmed track ``s``."""
        oid = self.ids[s]
        assert oid is not None, f"track {s} holds no instance"
        return oid

    def mean_size(self, s: int) -> np.ndarray | None:
        """The mean size its detections reported (m, ``(3,)``), or ``None`` if none did."""
        return self.size_sum[s] / self.size_n[s] if self.size_n[s] else None

    def view(self, s: int, existence: float) -> Track:
        """A :class:`Track` of slot ``s``; ``existence`` is its P(exists)."""
        p = self.P[s]
        return Track(self.ids[s] if self.confirmed[s] else None, self.label_of(s), self.label_counts(s),
                     float(self.mu[s, 0]), float(self.mu[s, 1]), (float(p[0, 0]), float(p[0, 1]), float(p[1, 1])),
                     existence, int(self.hits[s]), bool(self.confirmed[s]), bool(self.from_map[s]),
                     float(self.first_seen[s]), float(self.last_seen[s]))

    # --- new tracks -------------------------------------------------------------------------
    def start(self, z: np.ndarray, r: np.ndarray, label: int, t: float, logodds: float,
              size: tuple[float, float, float] | None) -> int:
        """A tentative track from one detection at ``z`` (m) with covariance ``r`` (m²) of
        label number ``label`` at time ``t`` (s); its slot."""
        s = self._new()
        self.mu[s] = z
        self.P[s] = r
        self.logodds[s] = logodds
        self.hits[s] = 1
        self.t_update[s] = self.first_seen[s] = self.last_seen[s] = t
        self.counts[s, label] = 1.0
        self.top[s] = label
        self.add_size(s, size)
        return s

    def add_instance(self, obj: ObjectInstance, covariance: tuple[float, float, float], logodds: float) -> int:
        """A confirmed track for instance ``obj`` of the input map, with position covariance
        ``(var_x, cov_xy, var_y)`` (m²), never updated nor seen (times ``-inf``); its slot."""
        s = self._new()
        self.mu[s] = (obj.x, obj.y)
        cov = covariance
        self.P[s] = [[cov[0], cov[1]], [cov[1], cov[2]]]
        self.logodds[s] = logodds
        self.confirmed[s] = self.from_map[s] = True
        self.t_update[s] = self.first_seen[s] = self.last_seen[s] = -math.inf
        for lab, n in obj.label_counts:
            k = self.label_number(lab)  # first: a new label may widen (replace) the counts array
            self.counts[s, k] += n
        self.pseudo[s] = self.label_number(obj.label)
        self._relabel([s])
        if any(obj.size):
            self.size_sum[s] = obj.size
            self.size_n[s] = 1.0
        self._footprint(s)
        self.ids[s] = obj.id
        self.base[s] = self.pushed[s] = obj
        return s

    def _new(self) -> int:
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

    def _grow(self) -> None:
        cap = len(self.alive)
        for name in _ARRAYS:
            a = getattr(self, name)
            b = np.zeros((2 * cap, *a.shape[1:]), a.dtype)
            if name == "pseudo":
                b[:] = -1
            b[:cap] = a
            setattr(self, name, b)
        self.ids += [None] * cap
        self.base += [None] * cap
        self.pushed += [None] * cap

    # --- updates ----------------------------------------------------------------------------
    def update(self, slots: np.ndarray, z: np.ndarray, r: np.ndarray, p_pred: np.ndarray, labels: np.ndarray,
               sizes: list[tuple[float, float, float] | None], t: float, *, hit: float, cap: float) -> None:
        """Fuse one detection into each of tracks ``slots`` (distinct): positions ``z``
        (m) with covariances ``r`` (m²) into the predicted covariances ``p_pred``, label
        numbers ``labels``, reported ``sizes``, at time ``t`` (s); log-odds ``hit`` is added,
        up to ``cap``."""
        self.mu[slots], self.P[slots] = kalman_update(self.mu[slots], p_pred, z, r)
        self.t_update[slots] = t
        self.last_seen[slots] = t
        self.hits[slots] += 1
        self.logodds[slots] = np.minimum(self.logodds[slots] + hit, cap)
        np.add.at(self.counts, (slots, labels), 1.0)
        self._relabel(slots)
        for s, size in zip(slots.tolist(), sizes, strict=True):
            self.add_size(s, size)

    def add_logodds(self, slots: np.ndarray, delta: np.ndarray) -> None:
        """Add ``delta`` to the existence log-odds of tracks ``slots`` (distinct)."""
        self.logodds[slots] += delta

    def add_size(self, s: int, size: tuple[float, float, float] | None) -> None:
        """Count a reported ``size`` (m; ``None``: not reported) and renew the footprint."""
        if size is not None:
            self.size_sum[s] += size
            self.size_n[s] += 1.0
        self._footprint(s)

    def _footprint(self, s: int) -> None:
        """Half the longer and the shorter side of track ``s``'s footprint (m), from the sizes
        its detections reported (else :attr:`object_radius` for both)."""
        mean = self.size_sum[s] / self.size_n[s] if self.size_n[s] else np.zeros(3)
        if min(mean[0], mean[1]) > 0:
            self.radius[s], self.half_side[s] = max(mean[0], mean[1]) / 2.0, min(mean[0], mean[1]) / 2.0
        else:
            self.radius[s] = self.half_side[s] = self.object_radius

    def set_pushed(self, s: int, obj: ObjectInstance) -> None:
        """Record that the map now holds ``obj`` for track ``s``."""
        self.pushed[s] = obj

    # --- identities -------------------------------------------------------------------------
    def confirm(self, s: int, oid: str, *, fresh: bool) -> None:
        """Track ``s`` enters the map as instance ``oid`` (``fresh``: a new one of this run)."""
        self.confirmed[s] = True
        self.ids[s] = oid
        self.fresh[s] = fresh

    def take_over(self, s: int, oid: str) -> None:
        """Confirmed track ``s`` continues instance ``oid`` (an instance that moved to it): not
        fresh any more, and the map holds nothing for it under that id yet."""
        self.ids[s] = oid
        self.fresh[s] = False
        self.pushed[s] = None

    def inherit(self, heir: int, s: int, *, min_logodds: float) -> None:
        """Track ``heir`` continues confirmed track ``s``: its instance (id, base, what the map
        holds), whether it came from the map or is fresh, its label's pseudo-count, its first
        sighting and its detections; its log-odds at least ``min_logodds``. ``s`` stays as it
        is (:meth:`drop` it)."""
        self.ids[heir], self.pushed[heir], self.base[heir] = self.ids[s], self.pushed[s], self.base[s]
        self.confirmed[heir] = True
        self.from_map[heir] = self.from_map[s]
        self.fresh[heir] = self.fresh[s]
        self.pseudo[heir] = self.pseudo[s]
        self._relabel([heir])
        self.first_seen[heir] = min(self.first_seen[heir], self.first_seen[s])
        self.hits[heir] += self.hits[s]  # the instance's detections: both tracks'
        self.logodds[heir] = max(self.logodds[heir], min_logodds)

    def absorb(self, keep: int, gone: int) -> None:
        """Fuse track ``gone`` into track ``keep``, two estimates of one object: positions (in
        information form), detections, sizes, the higher existence, the earliest first and the
        latest last sighting. ``gone`` stays as it is (:meth:`drop` it); ``keep``'s footprint
        is not renewed."""
        self.mu[keep], self.P[keep] = fuse_two(self.mu[keep], self.P[keep], self.mu[gone], self.P[gone])
        self.counts[keep] += self.counts[gone]
        self._relabel([keep])
        self.hits[keep] += self.hits[gone]
        self.size_sum[keep] += self.size_sum[gone]
        self.size_n[keep] += self.size_n[gone]
        self.logodds[keep] = max(self.logodds[keep], self.logodds[gone])
        self.first_seen[keep] = min(self.first_seen[keep], self.first_seen[gone])
        self.last_seen[keep] = max(self.last_seen[keep], self.last_seen[gone])
        self.t_update[keep] = max(self.t_update[keep], self.t_update[gone])

    def drop(self, s: int) -> None:
        """Track ``s`` dies; its slot is free for a new track."""
        self.alive[s] = False
        self.confirmed[s] = False
        self.ids[s] = self.base[s] = self.pushed[s] = None
        self.free.append(s)
