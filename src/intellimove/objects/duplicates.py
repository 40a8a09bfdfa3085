"""Duplicates: two tracks of one object, and which of them goes on.

An outlier detection starts a second track beside the first, a nudged object leaves its old
track behind. The rules the mapper applies to such pairs of tracks of one label (positions in
the map frame, m):

* **exclusive frames** (:class:`PairEvidence`): two tracks within ``pair_radius`` that were
  never detected in one frame are one object once, in ``exclusive_frames`` frames, one was
  detected while the other was expected in view but missed; two detected in one frame are two
  objects for good;
* **one place** (:func:`one_place`): tracks that converged — statistically one place, or so
  close that two objects would overlap — are one object;
* **heir** (:func:`heir`): a confirmed track that dies while a younger track of its label
  within its footprint took its detections is continued by that track;
* which track of two goes on: :func:`rank` (merging) and :func:`older` (identity).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .association import inverse2
from .tracks import TrackStore

#: Tracks further apart than this (m) are never merged as one place.
MERGE_RADIUS = 1.0


class PairEvidence:
    """The exclusive-frames evidence on pairs of nearby tracks of one label (module docstring),
    keyed by the tracks' uids: pairs detected together, and for the others the frames in which
    each one alone was detected while the other was missed."""

    def __init__(self, tracks: TrackStore, *, radius: float, frames: int) -> None:
        self.tracks = tracks
        self.radius = radius
        self.frames = frames
        self._together: set[tuple[int, int]] = set()
        self._wins: dict[tuple[int, int], list[int]] = {}

    def key(self, a: int, b: int) -> tuple[int, int]:
        """The key of the pair of tracks in slots ``a`` and ``b``."""
        ua, ub = int(self.tracks.uid[a]), int(self.tracks.uid[b])
        return (ua, ub) if ua < ub else (ub, ua)

    def observe(self, detected: np.ndarray, missed: np.ndarray, resolve: Callable[[int, int], None]) -> None:
        """Count one frame: tracks ``detected`` in it under their own label, tracks ``missed``
        (expected in view, not detected). Pairs of one label within :attr:`radius` detected
        together are two objects for good; a pair with :attr:`frames` frames in which just one
        was detected is one object: ``resolve(winner, loser)`` is called at once, with the
        track detected more often as the winner."""
        st = self.tracks
        if not len(detected):
            return
        det = detected.tolist()
        pts = st.mu[detected]
        for i, a in enumerate(det):
            for j in range(i + 1, len(det)):
                if st.top[a] == st.top[det[j]] and math.dist(pts[i], pts[j]) < self.radius:
                    key = self.key(a, det[j])
                    self._together.add(key)
                    self._wins.pop(key, None)
        for o in missed.tolist():
            d = np.hypot(pts[:, 0] - st.mu[o, 0], pts[:, 1] - st.mu[o, 1])
            for i in np.flatnonzero(d < self.radius).tolist():
                a = det[i]
                if not (st.alive[a] and st.alive[o]) or st.top[a] != st.top[o]:
                    continue
                key = self.key(a, o)
                if key in self._together:
                    continue
                wins = self._wins.setdefault(key, [0, 0])
                a_first = key[0] == st.uid[a]
                wins[0 if a_first else 1] += 1
                if wins[0] + wins[1] >= self.frames:
                    del self._wins[key]
                    a_wins, o_wins = (wins[0], wins[1]) if a_first else (wins[1], wins[0])
                    resolve(a if a_wins >= o_wins else o, o if a_wins >= o_wins else a)

    def possible_duplicate(self, c: int) -> bool:
        """Whether tentative track ``c`` may be a second track of a confirmed instance: one of
        its label within :attr:`radius` that it was never detected together with."""
        st = self.tracks
        live = st.confirmed_slots()
        live = live[st.top[live] == st.top[c]]
        d = np.hypot(st.mu[live, 0] - st.mu[c, 0], st.mu[live, 1] - st.mu[c, 1])
        return any(self.key(c, o) not in self._together for o in live[d < self.radius].tolist())

    def prune(self) -> None:
        """Forget the pairs of tracks that died."""
        live = set(self.tracks.uid[self.tracks.live()].tolist())
        self._together = {k for k in self._together if k[0] in live and k[1] in live}
        self._wins = {k: v for k, v in self._wins.items() if k[0] in live and k[1] in live}


def with_namesakes(tracks: TrackStore, slots: list[int]) -> list[int]:
    """Those of ``slots`` (live tracks) with another live track of their label within
    :data:`MERGE_RADIUS`: the only ones :func:`one_place` can merge."""
    if not slots:
        return []
    st = tracks
    live = st.live()
    t = np.array(slots)
    d = np.hypot(st.mu[t, 0, None] - st.mu[None, live, 0], st.mu[t, 1, None] - st.mu[None, live, 1])
    close = (d < MERGE_RADIUS) & (live[None, :] != t[:, None]) & (st.top[live][None, :] == st.top[t][:, None])
    return t[close.any(axis=1)].tolist()


def around(tracks: TrackStore, s: int) -> list[tuple[int, float]]:
    """``(slot, distance in m)`` of the other live tracks within :data:`MERGE_RADIUS` of
    track ``s``, in slot order."""
    st = tracks
    live = st.live()
    live = live[live != s]
    if not len(live):
        return []
    d = st.mu[live] - st.mu[s]
    dist = np.hypot(d[:, 0], d[:, 1])
    return list(zip(live[dist < MERGE_RADIUS].tolist(), dist[dist < MERGE_RADIUS].tolist(), strict=True))


def one_place(tracks: TrackStore, s: int, o: int, gap: float, *, merge_gate: float) -> bool:
    """Whether tracks ``s`` and ``o``, ``gap`` metres apart, are at one place: their squared
    Mahalanobis distance within ``merge_gate``, or centres nearer than half the shorter side
    of the smaller footprint."""
    st = tracks
    delta = st.mu[o] - st.mu[s]
    sm = st.P[o] + st.P[s]
    d2 = float(delta @ inverse2(sm[None])[0] @ delta)
    return not (d2 > merge_gate and gap >= min(st.half_side[s], st.half_side[o]))


def rank(tracks: TrackStore, s: int) -> tuple[bool, bool, int, float]:
    """Of two tracks merged into one, the one of higher rank goes on: confirmed, from the input
    map, more detections, seen first."""
    st = tracks
    return (bool(st.confirmed[s]), bool(st.from_map[s]), int(st.hits[s]), -float(st.first_seen[s]))


def older(tracks: TrackStore, a: int, b: int) -> bool:
    """Whether track ``a``'s identity is older than ``b``'s: from the input map, else seen first."""
    st = tracks
    return (bool(st.from_map[a]), -float(st.first_seen[a])) > (bool(st.from_map[b]), -float(st.first_seen[b]))


def heir(tracks: TrackStore, s: int, label: str) -> int | None:
    """A younger track of ``label`` within the footprint of dying confirmed track ``s`` that
    was detected after ``s`` last was: the same object, whose detections it took (a duplicate
    that won); the nearest such, or ``None``."""
    st = tracks
    live = st.live()
    live = live[live != s]
    if not len(live):
        return None
    d = np.hypot(st.mu[live, 0] - st.mu[s, 0], st.mu[live, 1] - st.mu[s, 1])
    ok = ((d < np.maximum(st.radius[live], st.radius[s])) & (st.last_seen[live] > st.last_seen[s])
          & (st.first_seen[live] > st.first_seen[s]))
    cand = [(float(dist), c) for dist, c in zip(d[ok].tolist(), live[ok].tolist(), strict=True)
            if st.label_of(c) == label]
    return min(cand)[1] if cand else None
