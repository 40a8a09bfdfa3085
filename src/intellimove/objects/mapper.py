"""The incremental object mapper: a detector's stream in, one instance per real object out.

:class:`ObjectMapper` keeps a set of *tracks* (:mod:`.tracks`) — candidate objects with a
fused position (Gaussian, map frame), a label distribution (detections per label) and an
existence score (:mod:`.existence`). Each :class:`~intellimove.core.detections.Frame`
(:meth:`ObjectMapper.process`, whose steps are methods of their own):

1. **predict and associate** its detections to tracks near the sensor, one global assignment
   per frame (:mod:`.association`: Mahalanobis gate on the covariance grown by a random walk,
   label cost, a new track when nothing fits);
2. **update** each associated track with its detection (a static Kalman update,
   :mod:`.fusion`), count its label, add a hit;
3. **start** a tentative track for every detection left over;
4. **count a miss** for every track the frame may have seen but did not, weighted by the
   probability that it was in view: its uncertain position against the edges of the field of
   view and range, and in line of sight on the occupancy grid with walls widened by a cell
   (:mod:`.visibility`) — a track behind a wall, out of range or beside the view keeps its
   score, one at the edge of the view loses a part of a miss;
5. **one object, two tracks** (:mod:`.duplicates`): pairs of one label of which one is
   detected while the other is missed, tracks that died while a younger one took their
   detections, and tracks of one label that converged on one place are merged;
6. **confirm** tracks with enough detections and score (they enter the map: *added*),
   **remove** tracks whose score fell (confirmed ones leave the map: *removed*). An instance
   that vanished and an instance of its label that appeared after it was last seen are taken
   to be one object that *moved*: the new place keeps the old id (:mod:`.moves`).

The semantic map — and, when given, the :class:`~intellimove.planning.SemanticPlanner` built
on it — is updated in place as instances are added, removed, moved, or their fused position
drifts by more than ``sync_distance``; :meth:`ObjectMapper.flush` writes the final fused
values. Every such edit is a :data:`~.changes.MapChange` made by one method,
:meth:`ObjectMapper._publish`, through the map's :class:`~intellimove.graph.editor.MapEditor`
(the planner's, when there is one): it keeps the edges of changed objects consistent (without
a navigation graph built yet, a changed object waits for its edges until
:meth:`~intellimove.graph.editor.MapEditor.complete_edges`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import overload

import numpy as np

from ..core.detections import Detection, Frame, Sensor
from ..core.errors import MapValueError
from ..core.semantic_map import ObjectInstance, SemanticMap, assign_room
from ..graph.editor import MapEditor
from .association import assign, association_costs
from .changes import MapChange, ObjectPlanner, PutObject, RemoveObject
from .config import MapperConfig
from .duplicates import PairEvidence, around, heir, older, one_place, rank, with_namesakes
from .events import EventKind, MapEvent, summarise
from .fusion import predict_covariance
from .ids import InstanceIds
from .moves import MoveDetector, Vanished
from .tracks import Track, TrackStore
from .visibility import LineOfSight, SensorHistory, ViewModel

__all__ = ["EventKind", "MapEvent", "MapperConfig", "ObjectMapper", "Track", "summarise"]

#: A frame concerns the tracks within this many metres beyond its range (or its farthest detection).
_REACH_MARGIN = 1.0
#: The pair evidence of dead tracks is forgotten every this many frames.
_PRUNE_EVERY = 500


@dataclass(frozen=True)
class _Detections:
    """A frame's detections as arrays: positions ``z`` ``(n, 2)`` (m, map frame), covariances
    ``r`` ``(n, 2, 2)`` (m²), label numbers ``(n,)`` and reported sizes (m)."""

    z: np.ndarray
    r: np.ndarray
    labels: np.ndarray
    sizes: list[tuple[float, float, float] | None]

    def __len__(self) -> int:
        return len(self.sizes)


@dataclass(frozen=True)
class _Assignment:
    """A frame's detections paired with tracks: detection ``rows`` and track ``slots`` of the
    pairs, the predicted covariances of those tracks (m²); detections left ``unmatched``;
    tracks near the sensor left ``unpaired``."""

    rows: np.ndarray
    slots: np.ndarray
    p_pred: np.ndarray
    unmatched: list[int]
    unpaired: np.ndarray


class ObjectMapper:
    """Fuse frames of detections into the object layer of ``smap`` (see the module docstring).

    Parameters
    ----------
    smap : SemanticMap
        The map to keep up to date (in place). With ``planner``, ``planner.smap``.
    planner : SemanticPlanner, optional
        A planner on ``smap``: the mapper edits through its map editor, so that its next plan
        sees every change.
    editor : MapEditor, optional
        The editor that owns ``smap``'s changes (default: the planner's, else a new one).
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

    def __init__(self, smap: SemanticMap, *, planner: ObjectPlanner | None = None, editor: MapEditor | None = None,
                 config: MapperConfig | None = None, keep_objects: bool = True) -> None:
        if planner is not None and planner.smap is not smap:
            raise MapValueError("the planner plans on another map than the one given to the mapper")
        if editor is None:
            editor = planner.editor if planner is not None else MapEditor(smap)
        if editor.smap is not smap or (planner is not None and planner.editor is not editor):
            raise MapValueError("the editor edits another map than the one given to the mapper")
        self.smap = smap
        self.planner = planner
        self.editor = editor
        self.config = cfg = config or MapperConfig()
        self.existence = cfg.existence
        self.sight = LineOfSight(smap.grid, grow=cfg.sight_margin, step=0.5)
        self.events: list[MapEvent] = []
        self.stats = {"frames": 0, "detections": 0, "ignored": 0, "associated": 0, "started": 0, "misses": 0}
        self._tracks = TrackStore(object_radius=cfg.object_radius)
        self._ids = InstanceIds()
        self._history = SensorHistory()
        self._view = ViewModel(self.sight, range_edge=cfg.range_edge, angle_edge=cfg.angle_edge)
        self._pairs = PairEvidence(self._tracks, radius=cfg.pair_radius, frames=cfg.exclusive_frames)
        self._moves = MoveDetector(self._tracks, self._history, self._view, clear_view=cfg.clear_view,
                                   newcomer_views=cfg.newcomer_views)
        self._frame = -1
        self._time = -math.inf
        for oid in smap.objects:
            self._ids.reserve(oid)
        if not keep_objects:
            for oid in list(smap.objects):
                self._publish(RemoveObject(oid))
        sigma2 = cfg.prior_sigma ** 2
        for obj in list(smap.objects.values()):
            self._tracks.add_instance(obj, obj.covariance or (sigma2, 0.0, sigma2), self.existence.maximum)

    @property
    def last_time(self) -> float:
        """Time (s) of the last frame processed (``-inf`` before the first): the next frame's
        time may not be earlier."""
        return self._time

    # --- one frame --------------------------------------------------------------------------
    def process(self, frame: Frame) -> list[MapEvent]:
        """Fuse one frame; returns the events it caused (also appended to :attr:`events`)."""
        first_event = len(self.events)
        dets = self._begin(frame)
        near = self._near(frame.sensor, dets)
        pairs = self._associate(dets, near)
        self._update(dets, pairs)
        born = self._start(dets, pairs.unmatched)
        looked, expected = self._count_misses(pairs.unpaired)
        self._weigh_pairs(dets, pairs, born, expected)
        self._remove_dead(looked)
        self._prune_pairs()
        seen_now = pairs.slots.tolist() + born
        touched = [s for s in seen_now if self._tracks.alive[s]]
        self._merge_duplicates(touched, set(seen_now))
        self._confirm_or_sync(touched)
        return self.events[first_event:]

    def _begin(self, frame: Frame) -> _Detections:
        """Check the time order, record the frame's sensor and count it; its detections not
        below ``min_confidence``."""
        if frame.time < self._time:
            raise MapValueError(f"frame {frame.index} at {frame.time} s comes before the previous frame "
                                f"({self._time} s): frames must be given in time order")
        self._frame, self._time = frame.index, frame.time
        self._history.append(frame.time, frame.sensor)
        self.stats["frames"] += 1
        self.stats["detections"] += len(frame.detections)
        dets = [d for d in frame.detections if d.confidence >= self.config.min_confidence]
        self.stats["ignored"] += len(frame.detections) - len(dets)
        return self._arrays(dets)

    def _arrays(self, dets: list[Detection]) -> _Detections:
        """``dets`` as arrays; a detection without a covariance gets ``default_sigma``."""
        if not dets:
            return _Detections(np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros(0, np.int64), [])
        var = self.config.default_sigma ** 2
        z = np.array([(d.x, d.y) for d in dets])
        r = np.array([[[d.cov[0], d.cov[1]], [d.cov[1], d.cov[2]]] if d.cov is not None
                      else [[var, 0.0], [0.0, var]] for d in dets])
        labels = np.array([self._tracks.label_number(d.label) for d in dets], dtype=np.int64)
        return _Detections(z, r, labels, [d.size for d in dets])

    def _near(self, sensor: Sensor, dets: _Detections) -> np.ndarray:
        """The tracks the frame may concern: within its range or its farthest detection, and
        :data:`_REACH_MARGIN`, of the sensor."""
        reach = sensor.range
        if len(dets):
            reach = max(reach, float(np.hypot(dets.z[:, 0] - sensor.x, dets.z[:, 1] - sensor.y).max()))
        return self._tracks.within(sensor.x, sensor.y, reach + _REACH_MARGIN)

    def _associate(self, dets: _Detections, near: np.ndarray) -> _Assignment:
        """Predict the covariances of tracks ``near`` to this frame (a random walk since their
        last update; none for an input-map instance not updated yet) and pair them with the
        detections in one global assignment (:mod:`.association`)."""
        cfg, st = self.config, self._tracks
        if not (len(dets) and len(near)):
            none = np.zeros(0, np.int64)
            return _Assignment(none, none, np.zeros((0, 2, 2)), list(range(len(dets))), near)
        p_pred = predict_covariance(st.P[near], st.t_update[near], self._time, cfg.process_noise)
        cost = association_costs(dets.z, dets.r, dets.labels, st.mu[near], p_pred, st.label_shares(near),
                                 gate=cfg.gate, label_cost=cfg.label_cost)
        pairs, unmatched = assign(cost, cfg.gate)
        if not pairs:
            none = np.zeros(0, np.int64)
            return _Assignment(none, none, np.zeros((0, 2, 2)), unmatched, near)
        rows = np.array([i for i, _ in pairs], dtype=np.int64)
        cols = np.array([j for _, j in pairs], dtype=np.int64)
        return _Assignment(rows, near[cols], p_pred[cols], unmatched, np.delete(near, cols))

    def _update(self, dets: _Detections, pairs: _Assignment) -> None:
        """Fuse each paired detection into its track: position, label, size, a hit."""
        if not len(pairs.slots):
            return
        rows = pairs.rows
        self._tracks.update(pairs.slots, dets.z[rows], dets.r[rows], pairs.p_pred, dets.labels[rows],
                            [dets.sizes[i] for i in rows.tolist()], self._time, hit=self.existence.hit,
                            cap=self.existence.maximum)
        self.stats["associated"] += len(pairs.slots)

    def _start(self, dets: _Detections, unmatched: list[int]) -> list[int]:
        """A tentative track for each of detections ``unmatched``; their slots."""
        born = [self._tracks.start(dets.z[i], dets.r[i], int(dets.labels[i]), self._time, self.existence.hit,
                                   dets.sizes[i]) for i in unmatched]
        self.stats["started"] += len(born)
        return born

    def _count_misses(self, unpaired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tracks ``unpaired`` (near the sensor, not detected) lose existence by the chance
        that this frame had them in view, in line of sight (:class:`.visibility.ViewModel`).
        Returns those it may have seen at all and those it clearly saw (``clear_view``): the
        expected sightings missed."""
        none = np.zeros(0, np.int64)
        if not len(unpaired):
            return none, none
        st = self._tracks
        q = self._view.probability(self._history.last(), st.mu[unpaired], st.P[unpaired], st.radius[unpaired])
        looked = unpaired[q > 0]
        st.add_logodds(looked, self.existence.partial_miss(q[q > 0]))
        expected = unpaired[q >= self.config.clear_view]
        self.stats["misses"] += len(expected)
        return looked, expected

    def _weigh_pairs(self, dets: _Detections, pairs: _Assignment, born: list[int], expected: np.ndarray) -> None:
        """Count the frame's evidence on nearby tracks of one label being one object or two
        (:class:`.duplicates.PairEvidence`): the tracks detected under their own label (and the
        new ones) against those ``expected`` but missed; a pair found to be one is resolved."""
        st = self._tracks
        own = pairs.slots[st.top[pairs.slots] == dets.labels[pairs.rows]]
        self._pairs.observe(np.concatenate([own, np.array(born, np.int64)]), expected, resolve=self._resolve)

    def _remove_dead(self, looked: np.ndarray) -> None:
        """Remove the tracks of ``looked`` whose existence fell below ``delete``."""
        st = self._tracks
        for s in looked.tolist():
            if st.alive[s] and st.logodds[s] < self.existence.delete:
                self._delete(s)

    def _prune_pairs(self) -> None:
        """Every :data:`_PRUNE_EVERY` frames, forget the pair evidence of dead tracks."""
        if self.stats["frames"] % _PRUNE_EVERY == 0:  # frame numbers may skip
            self._pairs.prune()

    def _merge_duplicates(self, touched: list[int], seen_now: set[int]) -> None:
        """Merge each of tracks ``touched`` (detected or started in this frame) with the tracks
        of its label at one place (:func:`.duplicates.one_place`)."""
        st = self._tracks
        for s in with_namesakes(st, touched):
            if st.alive[s]:
                self._merge_around(s, seen_now)

    def _merge_around(self, s: int, seen_now: set[int]) -> None:
        """Fuse into ``s`` (or ``s`` into) each track of its label at one place with it that
        was not detected in this frame together with it; the track of higher
        :func:`.duplicates.rank` goes on."""
        st = self._tracks
        label = st.label_of(s)
        for o, gap in around(st, s):
            if (o in seen_now and s in seen_now) or st.label_of(o) != label:
                continue  # both detected in this frame: two objects
            if not one_place(st, s, o, gap, merge_gate=self.config.merge_gate):
                continue
            keep, gone = (s, o) if rank(st, s) >= rank(st, o) else (o, s)
            self._absorb(keep, gone)
            if gone == s:
                return

    def _confirm_or_sync(self, touched: list[int]) -> None:
        """Confirm those of tracks ``touched`` that earned it and are no possible duplicate;
        push the confirmed ones that drifted to the map."""
        st, ex = self._tracks, self.existence
        for s in touched:
            if not st.alive[s]:
                continue
            if st.confirmed[s]:
                if self._needs_push(s):
                    self._push(s)
            elif st.hits[s] >= ex.min_hits and st.logodds[s] >= ex.confirm and not self._pairs.possible_duplicate(s):
                self._confirm(s)

    # --- life and death of instances --------------------------------------------------------
    def _confirm(self, s: int) -> None:
        """Track ``s`` enters the map: as the new place of a vanished instance (*moved*), else
        as a new instance (*added*)."""
        st = self._tracks
        label = st.label_of(s)
        old = self._moves.old_place_of(s)
        if old is not None:
            st.confirm(s, old.id, fresh=False)
            obj = self._push(s)
            self._event(EventKind.MOVED, old.id, label, obj.x, obj.y, obj.room, origin=(old.x, old.y))
            return
        st.confirm(s, self._ids.new(label, self.smap.objects), fresh=True)
        obj = self._push(s)
        self._event(EventKind.ADDED, obj.id, label, obj.x, obj.y, obj.room)

    def _delete(self, s: int) -> None:
        """Track ``s``'s existence fell: a tentative one dies; a confirmed one is continued by
        its heir, or moved to a newcomer of its label, or leaves the map (*removed*)."""
        st = self._tracks
        if not st.confirmed[s]:
            st.drop(s)
            return
        oid, label = st.instance_id(s), st.label_of(s)
        successor = heir(st, s, label)
        if successor is not None:
            self._inherit(s, successor)
            return
        pushed = st.pushed[s]
        x, y = (pushed.x, pushed.y) if pushed is not None else tuple(st.mu[s])
        last_seen = float(st.last_seen[s])
        st.drop(s)
        c = self._moves.new_place_of(label, last_seen, x, y)
        if c is not None:
            added_as = st.instance_id(c)
            self._publish(RemoveObject(added_as))
            self._publish(RemoveObject(oid))
            st.take_over(c, oid)
            obj = self._push(c)
            self._event(EventKind.MOVED, oid, label, obj.x, obj.y, obj.room, other=added_as, origin=(x, y))
            return
        self._publish(RemoveObject(oid))
        self._moves.vanish(Vanished(oid, label, x, y, last_seen))
        self._event(EventKind.REMOVED, oid, label, x, y, pushed.room if pushed is not None else None)

    def _resolve(self, winner: int, loser: int) -> None:
        """Two tracks of one object: the winner (detected where the loser was missed) keeps
        its position; the instance keeps the older identity."""
        st = self._tracks
        if st.confirmed[loser] and (not st.confirmed[winner] or older(st, loser, winner)):
            self._inherit(loser, winner)
        elif st.confirmed[loser]:
            oid = st.instance_id(loser)
            st.drop(loser)
            self._publish(RemoveObject(oid))
            obj = self._push(winner)
            self._event(EventKind.MERGED, obj.id, obj.label, obj.x, obj.y, obj.room, other=oid)
        else:
            st.drop(loser)

    def _inherit(self, s: int, heir: int) -> None:
        """Track ``heir`` continues confirmed instance ``s``, which dies; an instance ``heir``
        held is *merged* into it."""
        st = self._tracks
        oid = st.instance_id(s)
        was = st.ids[heir] if st.confirmed[heir] else None
        st.inherit(heir, s, min_logodds=self.existence.confirm)
        st.drop(s)
        if was is not None:
            self._publish(RemoveObject(was))
        obj = self._push(heir)
        if was is not None:
            self._event(EventKind.MERGED, oid, obj.label, obj.x, obj.y, obj.room, other=was)

    def _absorb(self, keep: int, gone: int) -> None:
        """Fuse track ``gone`` into ``keep``; an instance ``gone`` held leaves the map (*merged*
        into ``keep``'s, if it has one)."""
        st = self._tracks
        st.absorb(keep, gone)
        if not st.confirmed[gone]:
            st.drop(gone)
            return
        oid = st.instance_id(gone)
        self._publish(RemoveObject(oid))
        st.drop(gone)
        if st.confirmed[keep]:
            obj = self._push(keep)
            self._event(EventKind.MERGED, obj.id, obj.label, obj.x, obj.y, obj.room, other=oid)

    def _event(self, kind: EventKind, oid: str, label: str, x: float, y: float, room: int | None,
               other: str | None = None, origin: tuple[float, float] | None = None) -> None:
        self.events.append(MapEvent(kind, self._frame, self._time, oid, label, float(x), float(y), room, other,
                                    origin))

    # --- the map ----------------------------------------------------------------------------
    def _instance(self, s: int) -> ObjectInstance:
        """The map's instance for confirmed track ``s`` (its current fused values)."""
        st = self._tracks
        base = st.base[s]
        if base is not None and st.hits[s] == 0:
            return base  # an input-map instance not seen yet stays as it was
        x, y = (round(float(v), 4) for v in st.mu[s])
        p = st.P[s]
        cov = (float(f"{p[0, 0]:.6g}"), float(f"{p[0, 1]:.6g}"), float(f"{p[1, 1]:.6g}"))
        mean = st.mean_size(s)
        if mean is not None:
            size = (round(float(mean[0]), 3), round(float(mean[1]), 3), round(float(mean[2]), 3))
        else:
            size = base.size if base is not None else (0.0, 0.0, 0.0)
        room = assign_room(self.smap, x, y, search=self.config.room_search)
        return ObjectInstance(
            id=st.ids[s] or "?", label=st.label_of(s), x=x, y=y, yaw=base.yaw if base is not None else 0.0,
            size=size, confidence=round(self.existence.probability(float(st.logodds[s])), 4), room=room,
            source="detected", covariance=cov, label_counts=st.label_counts(s))

    def _needs_push(self, s: int) -> bool:
        """Whether confirmed track ``s`` drifted by more than ``sync_distance`` from what the
        map holds for it, or changed label."""
        pushed = self._tracks.pushed[s]
        if pushed is None:
            return True
        x, y = self._tracks.mu[s]
        return (math.hypot(x - pushed.x, y - pushed.y) > self.config.sync_distance
                or pushed.label != self._tracks.label_of(s))

    def _push(self, s: int) -> ObjectInstance:
        """Put confirmed track ``s``'s current instance in the map; what the map now holds."""
        obj = self._publish(PutObject(self._instance(s)))
        self._tracks.set_pushed(s, obj)
        return obj

    @overload
    def _publish(self, change: PutObject) -> ObjectInstance: ...

    @overload
    def _publish(self, change: RemoveObject) -> None: ...

    def _publish(self, change: MapChange) -> ObjectInstance | None:
        """Make ``change`` to the map through its editor (which keeps the map's edges and the
        planner's navigation graph consistent): the one place where the mapper edits the map.
        A put returns the instance the map now holds."""
        if isinstance(change, RemoveObject):
            if change.id in self.smap.objects:
                self.editor.remove_object(change.id)
            return None
        return self.editor.add_object(change.instance)

    # --- whole runs and results -------------------------------------------------------------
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
        st = self._tracks
        for s in st.confirmed_slots().tolist():
            if (st.pushed[s] is None or st.hits[s] > 0) and self._instance(s) != st.pushed[s]:
                self._push(s)

    def tracks(self, *, tentative: bool = False) -> list[Track]:
        """Every confirmed track (and with ``tentative`` the unconfirmed ones too)."""
        st = self._tracks
        return [st.view(s, self.existence.probability(float(st.logodds[s]))) for s in st.live().tolist()
                if st.confirmed[s] or tentative]

    def near(self, x: float, y: float, radius: float, *, label: str | None = None) -> list[str]:
        """Ids of the confirmed instances (of ``label``, if given) within ``radius`` metres of
        map point ``(x, y)``, nearest first."""
        st = self._tracks
        return [st.instance_id(s) for s in st.confirmed_near(x, y, radius, label=label)]

    def instances(self) -> list[ObjectInstance]:
        """The confirmed instances with their current fused values (what :meth:`flush` writes)."""
        return [self._instance(s) for s in self._tracks.confirmed_slots().tolist()]
