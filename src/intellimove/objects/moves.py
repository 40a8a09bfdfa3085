"""Moves: an instance that vanished and a newcomer of its label are one object that moved.

A *newcomer* is a track that appeared where the robot had looked before: its place clearly in
view (``clear_view``, in line of sight) in at least ``newcomer_views`` frames before its first
detection. An object merely seen for the first time — a room not toured before, a first
mapping run — is not, and is never taken for a moved one. Whichever is found first, the old
place empty or the new one confirmed, the other is matched to it, nearest first (there is no
distance limit), and the new place keeps the old id. Positions are map frame (m), times s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .tracks import TrackStore
from .visibility import SensorHistory, ViewModel


@dataclass(frozen=True)
class Vanished:
    """An instance that left the map: where it was and when it was last seen."""

    id: str
    label: str
    x: float
    y: float
    last_seen: float


class MoveDetector:
    """Pairs vanished instances with newcomers (module docstring), on the tracks of
    ``tracks``, the frames of ``history`` and the view model ``view``."""

    def __init__(self, tracks: TrackStore, history: SensorHistory, view: ViewModel, *, clear_view: float,
                 newcomer_views: int) -> None:
        self.tracks = tracks
        self.history = history
        self.view = view
        self.clear_view = clear_view
        self.newcomer_views = newcomer_views
        self.vanished: list[Vanished] = []

    def is_newcomer(self, s: int) -> bool:
        """Whether track ``s`` appeared where the robot had looked: its place clearly in view
        in at least ``newcomer_views`` frames before its first detection. Checked only when a
        move is considered (rare), against every past frame."""
        st = self.tracks
        return self.view.seen_clearly(self.history.before(st.first_seen[s]), st.mu[s], st.P[s], st.radius[s],
                                      clear_view=self.clear_view, frames=self.newcomer_views)

    def old_place_of(self, s: int) -> Vanished | None:
        """For track ``s``, about to be confirmed: the vanished instance that moved to it — of
        its label, last seen before ``s`` was first seen, the nearest — if ``s`` is a newcomer
        (that instance is then no longer counted as vanished); else ``None``."""
        st = self.tracks
        label = st.label_of(s)
        x, y = st.mu[s]
        gone = [v for v in self.vanished if v.label == label and v.last_seen < st.first_seen[s]]
        if not (gone and self.is_newcomer(s)):
            return None
        v = min(gone, key=lambda v: math.hypot(v.x - x, v.y - y))
        self.vanished.remove(v)
        return v

    def new_place_of(self, label: str, last_seen: float, x: float, y: float) -> int | None:
        """For an instance of ``label`` last seen at ``last_seen`` and leaving the map at map
        point ``(x, y)``: the track it moved to — a confirmed newcomer of its label added in
        this run, first seen after ``last_seen``, the nearest — or ``None``."""
        st = self.tracks
        cand = [c for c in st.confirmed_slots().tolist() if st.fresh[c] and st.label_of(c) == label
                and st.first_seen[c] > last_seen and self.is_newcomer(c)]
        if not cand:
            return None
        return min(cand, key=lambda c: math.hypot(st.mu[c, 0] - x, st.mu[c, 1] - y))

    def vanish(self, v: Vanished) -> None:
        """Remember ``v``, which left the map, for a newcomer of its label to come."""
        self.vanished.append(v)
