"""Room categorization: a probability per category from objects, geometry and neighbours.

For each room of a :class:`~intellimove.core.semantic_map.SemanticMap` the model combines, as a
multinomial (conditional) logit,

* **geometry and topology** -- log area, its square, elongation (1 - sqrt of the ratio of
  the principal second moments of the room's cells), log of the widest inscribed circle's
  diameter, number of doors, whether it has exactly one door, whether it joins an open
  area through an opening, the share of its outline that faces unknown space (outside);
  and, where the training rooms had an object layer, whether the room holds no object;
* **objects** -- ``alpha * sum_o LLR(o, c)``: the log likelihood ratio of category c given
  each object label, from the object counts of the training rooms (smoothed), or for a
  label no training room held, from the shipped priors (:class:`~.rankers.PriorsRanker`);
* **neighbours** -- ``gamma * mean_n sum_c' P1(c' | n) A[c', c]`` added to the first-pass
  logits, where ``P1`` is the first-pass (no-neighbour) probability of each room joined by a
  door or opening and ``A[c', c] = log P(neighbour c' | c) / P(neighbour c')`` is learned
  from the training maps; only ``gamma`` is fitted in this second pass, so neighbours adjust
  the first pass rather than re-weigh it.

Models are fitted per *domain* (``residential`` from the R2V plans, ``office`` from the
office/school floors) by L-BFGS on the cross-entropy with an L2 penalty, and shipped in
``data/categorizer.json`` (built by :mod:`intellimove.places.build`).
:func:`categorize_rooms` fills in rooms of category ``room`` (or all rooms).

Rooms without evidence. Geometry alone does not tell an office from a lobby or a classroom
(41.9 % over 16 categories on the office/school floors, and on raw SLAM maps, whose rooms
border unknown space everywhere, the office model called 45 of the Intel lab's 57 rooms
``lobby``, with a median p of 0.81). So a room that holds no object, categorised by a model that never saw objects
(``office``, the default for SLAM maps), gets what geometry can tell: ``corridor`` when
:func:`is_corridor` says so, else the vocabulary's generic category ``room``. The rule --
slenderness (area over the square of the widest inscribed circle's diameter) >=
:data:`CORRIDOR_MIN_SLENDERNESS` and area >= :data:`CORRIDOR_MIN_AREA` -- was tuned on half of
the office/school floors and is measured on the other half by ``benchmarks/places.py``
(docs/places.md). An elongation bound gains 0.2 points on the tuned half and is left out: it
would reject the L-shaped and ring corridors that slenderness alone accepts. A model fitted with an object
layer (``residential``: R2V rooms with and without fixtures) keeps its own guess for such rooms.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass, field, replace
from functools import cache
from typing import Any

import cv2
import numpy as np
from scipy import ndimage, optimize

from ..core.errors import IntelliMoveError, MapFormatError
from ..core.grid import UNKNOWN, distance_to_zero
from ..core.semantic_map import DoorKind, Room, SemanticMap
from ..core.vocabulary import name_key, normal_form

GEOMETRY = ("log_area", "log_area_sq", "elongation", "log_width", "doors", "one_door", "opening",
            "exposure")
EMPTY = "no_objects"
DOMAINS = ("residential", "office")
_MAX_SAME_LABEL = 3  # repeated objects of one label count at most this often
#: ``fallback(label) -> {category: plausibility in [0, 1]}`` for object labels no training room
#: held (e.g. :meth:`~.rankers.PriorsRanker.category_scores`); empty when nothing is known.
LabelScores = Callable[[str], Mapping[str, float]]


#: Corridor rule (:func:`is_corridor`): area / (widest inscribed diameter)^2, unitless.
CORRIDOR_MIN_SLENDERNESS = 3.0
#: Corridor rule: smallest corridor area, m^2 (a narrow closet or a stair flight is no corridor).
CORRIDOR_MIN_AREA = 12.0
#: The vocabulary's generic category: a room nothing tells more about.
GENERIC = "room"


def _slenderness(inside: np.ndarray, resolution: float) -> float:
    """Area over the square of the widest inscribed circle's diameter (unitless) of a room's
    cells ``inside`` (bool, (row, col)) with their holes filled -- clutter and furniture
    standing inside a room (specks of occupied or unknown cells on a SLAM map) would otherwise
    shrink the circle and make any cluttered room look slender. ``resolution`` in m/cell."""
    filled = ndimage.binary_fill_holes(inside)
    dist = distance_to_zero(filled, border_is_zero=True)
    width = max(2.0 * float(dist.max()) * resolution, resolution)
    return float(filled.sum()) * resolution * resolution / (width * width)


def slenderness(geometry: Mapping[str, float]) -> float:
    """A room's slenderness from :attr:`RoomFeatures.geometry`: its area over the square of its
    widest inscribed circle's diameter, holes filled (unitless): about 1 for a square room,
    its length-to-width ratio for a straight corridor, more for an L, a T or a ring."""
    return geometry["slenderness"]


def is_corridor(geometry: Mapping[str, float]) -> bool:
    """Whether a room's shape alone says corridor (see the module docstring; ``geometry`` is
    :attr:`RoomFeatures.geometry`, areas in m^2, widths in m)."""
    return slenderness(geometry) >= CORRIDOR_MIN_SLENDERNESS and math.exp(geometry["log_area"]) >= CORRIDOR_MIN_AREA


def geometric_category(geometry: Mapping[str, float]) -> str:
    """``corridor`` when :func:`is_corridor`, else the generic ``room``."""
    return "corridor" if is_corridor(geometry) else GENERIC


@dataclass(frozen=True)
class RoomFeatures:
    """What the categorizer sees of one room."""

    room: int
    geometry: dict[str, float]
    objects: tuple[str, ...]
    neighbours: tuple[int, ...]


def room_features(smap: SemanticMap) -> dict[int, RoomFeatures]:
    """:class:`RoomFeatures` of every room of ``smap`` (areas in m^2, widths in m)."""
    res = smap.grid.resolution
    labels = smap.room_labels
    unknown = smap.grid.data == UNKNOWN
    near_unknown = cv2.dilate(unknown.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
    boxes = ndimage.find_objects(labels.astype(np.int32))
    nbrs: dict[int, set[int]] = {r: set() for r in smap.rooms}
    n_doors: Counter[int] = Counter()
    n_open: Counter[int] = Counter()
    for d in smap.doors.values():
        a, b = d.rooms
        nbrs[a].add(b)
        nbrs[b].add(a)
        for r in d.rooms:
            (n_open if d.kind is DoorKind.OPENING else n_doors)[r] += 1
    objs: dict[int, list[str]] = {r: [] for r in smap.rooms}
    for o in smap.objects.values():
        if o.room in objs:
            objs[o.room].append(normal_form(o.label))
    out: dict[int, RoomFeatures] = {}
    for rid, room in smap.rooms.items():
        sl = boxes[rid - 1] if rid - 1 < len(boxes) else None
        geo = {k: 0.0 for k in GEOMETRY} | {"slenderness": 1.0}
        if sl is not None:
            pad = (slice(max(0, sl[0].start - 1), sl[0].stop + 1), slice(max(0, sl[1].start - 1), sl[1].stop + 1))
            inside = labels[pad] == rid
            rr, cc = np.nonzero(inside)
            area = max(room.area, len(rr) * res * res, res * res)
            if len(rr) > 2:
                ev = np.linalg.eigvalsh(np.cov(np.stack([rr, cc]).astype(float)))
                elong = 1.0 - math.sqrt(max(ev[0], 1e-9) / max(ev[1], 1e-9))
            else:
                elong = 0.0
            dist = distance_to_zero(inside, border_is_zero=True)
            width = max(2.0 * float(dist.max()) * res, res)
            edge = inside & (cv2.erode(inside.astype(np.uint8), np.ones((3, 3), np.uint8)) == 0)
            exposure = float((edge & near_unknown[pad]).sum()) / max(1, int(edge.sum()))
            geo = {"log_area": math.log(area), "log_area_sq": math.log(area) ** 2, "elongation": elong,
                   "log_width": math.log(width), "doors": float(n_doors[rid]), "one_door": float(n_doors[rid] == 1),
                   "opening": float(n_open[rid] > 0), "exposure": exposure,
                   "slenderness": _slenderness(inside, res)}
        out[rid] = RoomFeatures(rid, geo, tuple(objs[rid]), tuple(sorted(nbrs[rid])))
    return out


@dataclass
class CategorizerModel:
    """A fitted categorizer of one domain (see module docstring)."""

    domain: str
    classes: tuple[str, ...]
    mean: np.ndarray
    std: np.ndarray
    theta1: np.ndarray  # first pass: (C, G+1) per-class weights, then alpha
    theta2: np.ndarray  # second pass: (C, G+1), then alpha, gamma
    adjacency: np.ndarray  # (C, C) A[c', c]
    llr: dict[str, dict[str, float]]  # object label -> {class: LLR}
    prior: np.ndarray  # (C,) class frequencies
    uses_objects: bool
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def n_geo(self) -> int:
        return len(GEOMETRY) + int(self.uses_objects)

    # --- features -------------------------------------------------------------------------
    def _geo(self, f: RoomFeatures) -> np.ndarray:
        g = [f.geometry[k] for k in GEOMETRY]
        if self.uses_objects:
            g.append(float(not f.objects))
        return (np.array(g) - self.mean) / self.std

    def object_llr(self, label: str, fallback: LabelScores | None = None) -> np.ndarray:
        """LLR of each class given one object label (0 when nothing is known)."""
        row = self.llr.get(label)
        if row is not None:
            return np.array([row.get(c, 0.0) for c in self.classes])
        if fallback is None:
            return np.zeros(len(self.classes))
        scores = fallback(label)
        if not scores:
            return np.zeros(len(self.classes))
        p = np.array([scores.get(c, 0.05) + 0.05 for c in self.classes])
        p = p / p.sum()
        return np.log(p * len(self.classes))

    def _obj(self, f: RoomFeatures, fallback: LabelScores | None) -> np.ndarray:
        total = np.zeros(len(self.classes))
        for label, n in Counter(f.objects).items():
            total += min(n, _MAX_SAME_LABEL) * self.object_llr(label, fallback)
        return total

    def predict_proba(self, feats: Mapping[int, RoomFeatures], fallback: LabelScores | None = None, *,
                      neighbours: bool = True) -> dict[int, np.ndarray]:
        """``room id -> probability per class`` (order of :attr:`classes`); with
        ``neighbours=False`` the first pass alone (for ablations)."""
        ids = list(feats)
        if not ids:
            return {}
        geo = np.stack([self._geo(feats[i]) for i in ids])
        obj = np.stack([self._obj(feats[i], fallback) for i in ids])
        p1 = _softmax(_logits(self.theta1, geo, obj, None))
        index = {r: k for k, r in enumerate(ids)}
        if not neighbours:
            return {r: p1[k] for r, k in index.items()}
        neigh = _neighbour_term(ids, feats, index, p1, self.adjacency)
        p2 = _softmax(_logits(self.theta2, geo, obj, neigh))
        return {r: p2[k] for r, k in index.items()}

    # --- JSON -----------------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        return {"domain": self.domain, "classes": list(self.classes), "geometry": list(GEOMETRY),
                "uses_objects": self.uses_objects, "mean": _r(self.mean), "std": _r(self.std),
                "theta1": _r(self.theta1), "theta2": _r(self.theta2), "adjacency": _r(self.adjacency),
                "prior": _r(self.prior), "llr": {k: {c: round(v, 5) for c, v in row.items()}
                                                 for k, row in sorted(self.llr.items())},
                "info": self.info}

    @classmethod
    def from_json(cls, doc: Mapping[str, Any], where: str = "categorizer") -> CategorizerModel:
        try:
            if list(doc["geometry"]) != list(GEOMETRY):
                raise MapFormatError(f"{where}: geometry features {doc['geometry']} differ from {list(GEOMETRY)}")
            classes = tuple(doc["classes"])
            m = cls(str(doc["domain"]), classes, np.array(doc["mean"], float), np.array(doc["std"], float),
                    np.array(doc["theta1"], float), np.array(doc["theta2"], float),
                    np.array(doc["adjacency"], float),
                    {str(k): {str(c): float(v) for c, v in row.items()} for k, row in doc["llr"].items()},
                    np.array(doc["prior"], float), bool(doc["uses_objects"]), dict(doc.get("info", {})))
        except (KeyError, TypeError, ValueError) as err:
            raise MapFormatError(f"{where}: malformed categoriser model ({err})") from None
        n = len(classes)
        if m.theta1.size != n * (m.n_geo + 1) + 1 or m.theta2.size != n * (m.n_geo + 1) + 2 or \
                m.adjacency.shape != (n, n):
            raise MapFormatError(f"{where}: model arrays do not fit {n} classes")
        return m


def _r(a: np.ndarray) -> list:
    return np.round(np.asarray(a, float), 6).tolist()


def _softmax(z: np.ndarray) -> np.ndarray:
    z = z - z.max(axis=1, keepdims=True)
    e = np.exp(z)
    return e / e.sum(axis=1, keepdims=True)


def _logits(theta: np.ndarray, geo: np.ndarray, obj: np.ndarray, neigh: np.ndarray | None) -> np.ndarray:
    c = obj.shape[1]
    g1 = np.concatenate([np.ones((len(geo), 1)), geo], axis=1)
    w = theta[: c * g1.shape[1]].reshape(c, g1.shape[1])
    z = g1 @ w.T + theta[c * g1.shape[1]] * obj
    if neigh is not None:
        z = z + theta[c * g1.shape[1] + 1] * neigh
    return z


def _neighbour_term(ids: Sequence[int], feats: Mapping[int, RoomFeatures], index: Mapping[int, int],
                    p1: np.ndarray, adjacency: np.ndarray) -> np.ndarray:
    out = np.zeros((len(ids), adjacency.shape[0]))
    for k, r in enumerate(ids):
        ns = [index[n] for n in feats[r].neighbours if n in index]
        if ns:
            out[k] = (p1[ns] @ adjacency).mean(axis=0)
    return out


def _fit(geo: np.ndarray, obj: np.ndarray, neigh: np.ndarray | None, y: np.ndarray, n_classes: int,
         l2: float, fit_alpha: bool) -> np.ndarray:
    n, gdim = geo.shape[0], geo.shape[1] + 1
    n_par = n_classes * gdim + 1 + (neigh is not None)
    onehot = np.eye(n_classes)[y]

    def loss(theta: np.ndarray) -> tuple[float, np.ndarray]:
        if not fit_alpha:
            theta = theta.copy()
            theta[n_classes * gdim] = 1.0
        z = _logits(theta, geo, obj, neigh)
        z = z - z.max(axis=1, keepdims=True)
        logp = z - np.log(np.exp(z).sum(axis=1, keepdims=True))
        p = np.exp(logp)
        w = theta[: n_classes * gdim].reshape(n_classes, gdim)
        val = -float((onehot * logp).sum()) / n + l2 * float((w[:, 1:] ** 2).sum())
        d = (p - onehot) / n
        g1 = np.concatenate([np.ones((n, 1)), geo], axis=1)
        grad = np.zeros(n_par)
        gw = d.T @ g1
        gw[:, 1:] += 2 * l2 * w[:, 1:]
        grad[: n_classes * gdim] = gw.ravel()
        grad[n_classes * gdim] = float((d * obj).sum()) if fit_alpha else 0.0
        if neigh is not None:
            grad[n_classes * gdim + 1] = float((d * neigh).sum())
        return val, grad

    theta0 = np.zeros(n_par)
    theta0[n_classes * gdim] = 1.0
    res = optimize.minimize(loss, theta0, jac=True, method="L-BFGS-B", options={"maxiter": 500})
    theta = res.x
    if not fit_alpha:
        theta[n_classes * gdim] = 1.0
    return theta


def _fit_gamma(z1: np.ndarray, neigh: np.ndarray, y: np.ndarray) -> float:
    """The neighbour weight gamma >= 0 that minimises the cross-entropy of
    ``softmax(z1 + gamma * neigh)`` with the first-pass logits ``z1`` held fixed."""
    onehot = np.eye(z1.shape[1])[y]

    def loss(g: float) -> float:
        z = z1 + g * neigh
        z = z - z.max(axis=1, keepdims=True)
        return -float((onehot * (z - np.log(np.exp(z).sum(axis=1, keepdims=True)))).sum()) / len(y)

    return float(optimize.minimize_scalar(loss, bounds=(0.0, 5.0), method="bounded").x)


def train_categorizer(maps: Sequence[tuple[SemanticMap, Mapping[int, str]]], *, domain: str,
                      fallback: LabelScores | None = None, l2: float = 1e-3, pseudo: float = 1.0) -> CategorizerModel:
    """Fit a model on ``(map, {room id: true category})`` pairs (rooms left out of the mapping
    still count as neighbours). ``fallback(label) -> {category: plausibility}`` scores labels
    no training room held (default: none)."""
    feats_per_map = [room_features(m) for m, _ in maps]
    truth = [(k, r, c) for k, (_, lab) in enumerate(maps) for r, c in lab.items()]
    if not truth:
        raise IntelliMoveError("no labelled rooms to train the categoriser on")
    classes = tuple(sorted({c for _, _, c in truth}))
    cidx = {c: i for i, c in enumerate(classes)}
    y = np.array([cidx[c] for _, _, c in truth])
    prior = np.bincount(y, minlength=len(classes)) / len(y)
    uses_objects = any(feats_per_map[k][r].objects for k, r, _ in truth)
    # object LLRs from the training rooms' objects (smoothed towards the class prior)
    counts: dict[str, np.ndarray] = {}
    for k, r, c in truth:
        for label, n in Counter(feats_per_map[k][r].objects).items():
            counts.setdefault(label, np.zeros(len(classes)))[cidx[c]] += min(n, _MAX_SAME_LABEL)
    room_counts = np.bincount(y, minlength=len(classes)).astype(float)
    llr = {}
    for label, cnt in counts.items():
        # P(label in room | c) against P(label in room), smoothed
        p_c = (cnt + pseudo * prior) / (room_counts + pseudo)
        p_all = (cnt.sum() + pseudo * prior.sum()) / (room_counts.sum() + pseudo)
        llr[label] = {c: float(np.log(p_c[i] / p_all)) for i, c in enumerate(classes)}
    stats = np.array([[f.geometry[g] for g in GEOMETRY] + ([float(not f.objects)] if uses_objects else [])
                      for fm in feats_per_map for f in fm.values()])
    mean, std = stats.mean(axis=0), stats.std(axis=0)
    std[std < 1e-9] = 1.0
    model = CategorizerModel(domain, classes, mean, std, np.zeros(0), np.zeros(0),
                             np.zeros((len(classes), len(classes))), llr, prior, uses_objects)
    geo = np.stack([model._geo(feats_per_map[k][r]) for k, r, _ in truth])
    obj = np.stack([model._obj(feats_per_map[k][r], fallback) for k, r, _ in truth])
    model.theta1 = _fit(geo, obj, None, y, len(classes), l2, uses_objects)
    # adjacency log-ratios from true labels of both ends
    adj = np.ones((len(classes), len(classes)))  # Laplace
    for k, (_, lab) in enumerate(maps):
        for r, c in lab.items():
            for n in feats_per_map[k][r].neighbours:
                if n in lab:
                    adj[cidx[lab[n]], cidx[c]] += 1
    p_nb = adj.sum(axis=1) / adj.sum()
    model.adjacency = np.log((adj / adj.sum(axis=0, keepdims=True)) / p_nb[:, None])
    # second pass on first-pass probabilities of every room of each map
    neigh_rows = []
    for k, (_, lab) in enumerate(maps):
        fm = feats_per_map[k]
        ids = list(fm)
        g_all = np.stack([model._geo(fm[i]) for i in ids])
        o_all = np.stack([model._obj(fm[i], fallback) for i in ids])
        p1 = _softmax(_logits(model.theta1, g_all, o_all, None))
        index = {r: j for j, r in enumerate(ids)}
        nt = _neighbour_term(ids, fm, index, p1, model.adjacency)
        for r in lab:
            neigh_rows.append(nt[index[r]])
    model.theta2 = np.append(model.theta1, _fit_gamma(_logits(model.theta1, geo, obj, None), np.stack(neigh_rows), y))
    model.info = {"rooms": len(truth), "maps": len(maps), "classes": {c: int((y == i).sum())
                                                                       for i, c in enumerate(classes)}}
    return model


# --- shipped models and the map-level entry point ---------------------------------------------

@cache
def shipped_models() -> dict[str, CategorizerModel]:
    """The fitted models shipped in ``data/categorizer.json``, by domain."""
    from .priors import shipped_document

    doc = shipped_document("categorizer.json")
    where = "intellimove/places/data/categorizer.json"
    try:
        return {d: CategorizerModel.from_json(m, f"{where} model {d}") for d, m in doc["models"].items()}
    except (KeyError, AttributeError) as err:
        raise MapFormatError(f"{where}: no models ({err})") from None


def map_domain(smap: SemanticMap) -> str:
    """``residential`` for R2V imports and residential building types, else ``office``."""
    kind = str(smap.provenance.get("building_type", "")).upper()
    return "residential" if kind in ("RESIDENTIAL", "HOUSE", "APARTMENT", "HOME") else "office"


def _default_fallback() -> LabelScores:
    from .rankers import PriorsRanker

    return PriorsRanker().category_scores


def _model_for(smap: SemanticMap, model: CategorizerModel | None, domain: str | None) -> CategorizerModel:
    if model is not None:
        return model
    domain = domain or map_domain(smap)
    models = shipped_models()
    if domain not in models:
        raise IntelliMoveError(f"no categorizer for domain {domain!r} (have {', '.join(sorted(models))})")
    return models[domain]


def categorize(smap: SemanticMap, *, model: CategorizerModel | None = None,
               domain: str | None = None) -> dict[int, dict[str, float]]:
    """``room id -> {category: probability}`` for every room of ``smap`` (the model's own
    probabilities; :func:`categorize_rooms` decides what a room without evidence becomes)."""
    model = _model_for(smap, model, domain)
    return _probabilities(model, room_features(smap))


def _probabilities(model: CategorizerModel, feats: Mapping[int, RoomFeatures]) -> dict[int, dict[str, float]]:
    probs = model.predict_proba(feats, _default_fallback())
    return {r: {c: float(p[i]) for i, c in enumerate(model.classes)} for r, p in probs.items()}


def _default_known() -> Callable[[str], bool]:
    """Whether the shipped priors tables know an object label by name, by a head word or by a
    shared word (word vectors alone, which score any word at all, do not count)."""
    from .rankers import PriorsRanker

    ranker = PriorsRanker()
    return lambda label: any(what != "word vectors" for _, what, _ in ranker.evidence(label))


def choose_category(features: RoomFeatures, probs: Mapping[str, float], model: CategorizerModel,
                    known: Callable[[str], bool] | None = None) -> tuple[str, str]:
    """``(category, basis)`` for one room: the most probable category when the room holds an
    object whose label says something -- one the model's own object table holds or
    ``known(label)`` (default: the shipped priors tables know it) -- (basis ``"objects"``) or
    ``model`` was fitted with an object layer (``"model"``); else :func:`geometric_category`
    (``"geometry"``: ``corridor`` or ``room``). Objects named only by an id such as
    ``"label 16"`` are no evidence."""
    known = known or _default_known()
    if any(label in model.llr or known(label) for label in features.objects):
        return max(probs.items(), key=lambda kv: kv[1])[0], "objects"
    if model.uses_objects:
        return max(probs.items(), key=lambda kv: kv[1])[0], "model"
    return geometric_category(features.geometry), "geometry"


def categorize_rooms(smap: SemanticMap, *, model: CategorizerModel | None = None, domain: str | None = None,
                     all_rooms: bool = False, keep_names: Collection[int] = ()) -> SemanticMap:
    """A copy of ``smap`` whose rooms of category ``room`` (every room with ``all_rooms``) get
    a category from :func:`choose_category`: the most probable one where there is evidence,
    else ``corridor`` or ``room`` from geometry alone (never a guess such as ``lobby``); names
    follow (``"bedroom 2"``, ``"room 3"``, ``"corridor 2"``, numbered in room-id order after
    the names the map keeps), except for the rooms in ``keep_names`` (names their source gave
    them, such as an RMF vertex's), which keep theirs. A number whose name another room has,
    in any spelling (:func:`~intellimove.core.vocabulary.name_key`: ``room1`` is ``room 1``),
    is skipped, so a person can tell every two rooms apart. The probabilities of every room and
    the basis of each choice go to ``provenance["categorisation"]``. Nothing else changes."""
    model = _model_for(smap, model, domain)
    feats = room_features(smap)
    probs = _probabilities(model, feats)
    known = _default_known()
    used: Counter[str] = Counter()
    basis: dict[str, str] = {}
    renamed = {rid for rid, r in smap.rooms.items() if (all_rooms or r.category == "room") and rid not in keep_names}
    for r in smap.rooms.values():
        if not (all_rooms or r.category == "room"):
            used[r.category] += 1
    taken = {name_key(r.name) for rid, r in smap.rooms.items() if rid not in renamed}
    rooms: dict[int, Room] = {}
    changed = []
    for rid in sorted(smap.rooms):
        r = smap.rooms[rid]
        if all_rooms or r.category == "room":
            best, basis[str(rid)] = choose_category(feats[rid], probs[rid], model, known)
            name = r.name
            if rid in renamed:
                used[best] += 1
                while name_key(f"{best} {used[best]}") in taken:
                    used[best] += 1
                name = f"{best} {used[best]}"
                taken.add(name_key(name))
            new = replace(r, category=best, name=name)
            if new.category != r.category:
                changed.append(rid)
            rooms[rid] = new
        else:
            rooms[rid] = r
    prov = dict(smap.provenance)
    prov["categorisation"] = {
        "domain": model.domain, "all_rooms": all_rooms, "changed": changed, "basis": basis,
        "rooms": {str(r): {c: round(p, 4) for c, p in sorted(ps.items(), key=lambda kv: -kv[1])[:3]}
                  for r, ps in probs.items()},
    }
    return replace(smap, rooms=rooms, provenance=prov, warnings=list(smap.warnings))


def build_categorizer_document(data: str | os.PathLike, r2v_maps: Sequence[SemanticMap],
                               priors_doc: dict[str, Any]) -> dict[str, Any]:
    """Fit the shipped models: ``residential`` on the R2V plans, ``office`` on the office/
    school floors (``data/floorplans/offices/*.xml``)."""
    from .priors import tables_from_document
    from .rankers import PriorsRanker

    fallback = PriorsRanker(tables_from_document(priors_doc)).category_scores
    res = [(m, labelled_rooms_r2v(m)) for m in r2v_maps]
    offices = office_maps(data)
    models = {
        "residential": train_categorizer(res, domain="residential", fallback=fallback),
        "office": train_categorizer([(m, labelled_rooms(m)) for m in offices], domain="office", fallback=fallback),
    }
    return {"schema_version": 1, "built_by": "python -m intellimove.places.build ../shared/data",
            "sources": {"residential": "R2V plans (MIT, see priors.json)",
                        "office": "office/school floor plans of the shared data (goldleaf3i/generativeCMLgraphs, MIT)"},
            "models": {d: m.to_json() for d, m in models.items()}}


def labelled_rooms_r2v(smap: SemanticMap) -> dict[int, str]:
    """``room id -> category`` for rooms of an R2V map that carry a known label."""
    return {r.id: r.category for r in smap.rooms.values() if r.label and r.category != "room"}


def labelled_rooms(smap: SemanticMap) -> dict[int, str]:
    return {r.id: r.category for r in smap.rooms.values() if r.category != "room"}


def office_maps(data: str | os.PathLike) -> list[SemanticMap]:
    """The office/school floors of the shared data, rasterised (no graph)."""
    from pathlib import Path

    from ..importers.floorplan import rasterise_floorplan
    from ..io.floorplan_xml import read_floorplan_xml

    folder = Path(data) / "floorplans" / "offices"
    return [rasterise_floorplan(read_floorplan_xml(p)).map for p in sorted(folder.glob("*.xml"))]
