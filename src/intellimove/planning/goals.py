"""Goal resolution: from what a person says to graph nodes of the semantic map.

A goal (string or :class:`Goal`) resolves to candidate nodes, tried in this order:

1. a node id: ``object:desk#2``, ``room:3``, ``door:7`` — or an object id alone, ``desk#2``;
2. ``X in Y``: objects labelled X inside the rooms Y names (a room name or a category);
3. a room name: ``office 3`` -- spelled as the map writes it or with other spacing,
   underscores or case (``Office_3``; :func:`~intellimove.core.vocabulary.name_key`);
4. an object label: ``desk``, ``Desks``, ``couch`` (case, plurals and the synonyms of
   :mod:`intellimove.core.vocabulary`); a label matches itself, labels whose last word it is
   (``chair`` -> ``office chair``) and its :data:`~intellimove.core.vocabulary.KINDS`;
5. a name the room's source gave it (:attr:`Room.label <intellimove.core.semantic_map.Room>`:
   an RMF vertex name ``L3_master_suite``, a floor-plan label ``SHARED OFFICE``, a Matterport
   region name ``tv room``), by the same key -- unless the phrase is a category's own name
   (``office`` stays every office, not only the rooms labelled ``OFFICE``);
6. a room category: ``kitchen``, ``a conference room``, ``meeting rooms``
   (:data:`~intellimove.core.vocabulary.CATEGORY_SYNONYMS`);
7. an object label the map lacks but the discovery ranker knows -> discovery, unless the
   phrase looks like a name or a code (a digit or an underscore:
   :func:`~intellimove.core.vocabulary.looks_like_name`): that is :class:`GoalNotFound` with the
   closest names of the map, never a search for an object called ``B2-114``.

A phrase shaped like a room name -- a category or one of its synonyms and a number, ``room 3``,
``office 12``, ``corridor 9``, ``meeting room 2`` -- that names no room of the map raises
:class:`GoalNotFound` listing the closest room names the map has (:meth:`GoalResolver.missing_room`);
it never becomes a discovery of an *object* called "room 3". A map whose objects carry that very
label still resolves it as those objects.

Leading verbs and articles ("go to the", "find a") are ignored. A phrase that names nothing
raises :class:`GoalNotFound` before discovery is tried (:func:`why_names_nothing`): only
request verbs (``"go to"``), only function words (``"in"``, ``"find a"``:
:data:`~intellimove.core.vocabulary.FUNCTION_WORDS`), or a dangling relation (``"chair in"``,
``"in kitchen"``) -- unless the map itself has a room or object of that name. Anything else
the steps above do not resolve raises :class:`GoalNotFound` too; both list the closest known
words.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable
from dataclasses import dataclass, field

from ..core.errors import GoalNotFound, IntelliMoveError
from ..core.semantic_map import NodeKind, SemanticMap, door_node, object_node, room_node
from ..core.vocabulary import (
    FUNCTION_WORDS,
    KINDS,
    RELATION_WORDS,
    STAND_INS,
    category_table,
    looks_like_name,
    name_key,
    synonym_table,
    words,
)
from ..places.rankers import RoomRanker

#: Longest goal (characters) resolved: no room name, object label or "X in Y" is near it, and
#: longer text (a pasted paragraph, a 10,000-digit ``room:`` id) is refused before any work.
MAX_GOAL_LENGTH = 200

#: ``<category words> <number>``: the shape of a room name (``room 3``, ``office #12``, ``corridor no. 9``).
_ROOM_NAME = re.compile(r"^(?P<head>[a-z][a-z ]*?)(?:\s+(?:no\.?|number))?\s*#?\s*(?P<number>\d+)$")

_LEADING = re.compile(r"^(?:(?:please|go|navigate|drive|move|head|get|take me|bring me|find|search for|"
                      r"look for|fetch|to|towards|the|a|an|any|some|nearest|closest)\s+)+")


@dataclass(frozen=True)
class Goal:
    """A structured goal: an object ``label`` or ``instance`` id, and/or a ``room`` (name or
    category) that either is the goal or, with an object, constrains where it may be."""

    label: str | None = None
    instance: str | None = None
    room: str | None = None
    door: int | None = None

    def text(self) -> str:
        if self.instance:
            return self.instance
        if self.door is not None:
            return f"door:{self.door}"
        if self.label and self.room:
            return f"{self.label} in {self.room}"
        return self.label or self.room or ""


@dataclass(frozen=True)
class ResolvedGoal:
    """What a goal names. ``nodes`` are candidate graph nodes (empty in discovery);
    ``rooms`` are the rooms a discovery may search (all rooms when unconstrained)."""

    text: str
    kind: str  # instance | object | room | category | door | object in room | unknown object
    nodes: tuple[str, ...]
    label: str | None = None
    rooms: tuple[int, ...] = field(default_factory=tuple)

    @property
    def is_discovery(self) -> bool:
        return not self.nodes and self.kind == "unknown object"


def normalise(text: str) -> str:
    """Lower-case, single spaces, no leading verbs/articles or trailing punctuation."""
    t = re.sub(r"\s+", " ", text.strip().lower()).strip(" .!?")
    return _LEADING.sub("", t).strip()


def why_names_nothing(phrase: str) -> str | None:
    """Why a goal phrase (already normalised) cannot name an object, room or
    category, or ``None`` when it may: it has no word; it is only function words (``"in"``,
    ``"a"``, ``"on the"``); it is only request verbs (``"find"``, ``"go"``); or it starts or
    ends with a function word -- a relation with nothing on one side (``"chair in"``,
    ``"in kitchen"``) or a stray article or pronoun (``"desk the"``). Does not look at any map:
    a map's own room or label of that name wins (:class:`GoalResolver` checks that first)."""
    ws = words(phrase)
    if not ws:
        return "has no word"
    if all(w in FUNCTION_WORDS for w in ws):
        return "names no object, room or category (only function words such as 'in', 'a', 'the')"
    if not _LEADING.sub("", phrase + " ").strip():
        return "is only a request verb (say what to go to: an object, a room or a category)"
    for w, side in ((ws[0], "before"), (ws[-1], "after")):
        if w in RELATION_WORDS:
            return f"is a dangling relation (nothing {side} {w!r})"
        if w in FUNCTION_WORDS:
            return f"has a stray {w!r} (name the object, room or category alone)"
    return None


def closest(phrase: str, vocabulary: Iterable[str], *, always: bool = True) -> str:
    """``"; closest known: 'a', 'b'"`` -- up to five words of ``vocabulary`` closest to the
    words of ``phrase`` that are no function words (difflib, ratio >= 0.6). With ``always``
    and none that close, the five closest to the whole phrase whatever their ratio (a phrase
    of function words has no other words to match); ``""`` when there are none."""
    vocab = sorted(set(vocabulary))
    rest = " ".join(w for w in words(phrase[:200]) if w not in FUNCTION_WORDS)
    close = difflib.get_close_matches(rest, vocab, n=5, cutoff=0.6) if rest else []
    if always and not close:
        close = difflib.get_close_matches(phrase[:100], vocab, n=5, cutoff=0.0)
    return f"; closest known: {', '.join(repr(c) for c in close)}" if close else ""


def object_label_error(label: str, ranker: RoomRanker) -> IntelliMoveError | None:
    """Why an object name given alone (``rank-rooms OBJECT``) cannot be ranked, as the error
    to raise, or ``None`` when ``ranker`` can rank it: it names nothing
    (:func:`why_names_nothing` of its normalised form), it is longer than :data:`MAX_GOAL_LENGTH`
    characters, or ``ranker`` does not know it. The message suggests the closest object names of
    the shipped priors tables and synonyms."""
    from ..places.priors import shipped_tables

    if len(label) > MAX_GOAL_LENGTH:
        return GoalNotFound(f"OBJECT {label[:40]!r}... is {len(label):,} characters long; an object name may have "
                            f"at most {MAX_GOAL_LENGTH}")
    phrase = normalise(label)
    why = why_names_nothing(phrase)
    if why is None and ranker.knows(label):
        return None
    vocab = [*shipped_tables().labels(), *synonym_table(), *STAND_INS]
    if why is not None:
        return IntelliMoveError(f"OBJECT {label[:100]!r}: {phrase[:100]!r} {why}{closest(phrase, vocab)}")
    return IntelliMoveError(f"the {ranker.name} ranker knows nothing about {label[:100]!r} (no table, synonym "
                            f"or word of it is known; try --ranker embedding){closest(phrase, vocab, always=True)}")


def _singulars(word: str) -> list[str]:
    out = [word]
    head, _, last = word.rpartition(" ")
    pre = f"{head} " if head else ""
    rules = [("ves", "f"), ("ies", "y"), ("ches", "ch"), ("shes", "sh"), ("xes", "x"), ("sses", "ss"), ("s", "")]
    for suffix, repl in rules:
        if last.endswith(suffix) and len(last) > len(suffix) + 1 and not last.endswith("ss"):
            out.append(pre + last[: -len(suffix)] + repl)
    return out


def _number(name: str) -> int:
    """The number a room name ends with (``"room 12"`` -> 12), else 0."""
    m = re.search(r"(\d+)$", name)
    return int(m.group(1)) if m else 0


def _check_length(text: str | None, what: str) -> None:
    """:class:`GoalNotFound` when ``text`` is longer than :data:`MAX_GOAL_LENGTH` characters."""
    if text is not None and len(text) > MAX_GOAL_LENGTH:
        raise GoalNotFound(f"{what} {text[:40]!r}... is {len(text):,} characters long; a goal may have at most "
                           f"{MAX_GOAL_LENGTH} (a room name, an object label, or 'X in Y')")


class GoalResolver:
    """Resolves goals against one semantic map (see module docstring)."""

    def __init__(self, smap: SemanticMap, known_label=None) -> None:
        """``known_label(label) -> bool`` says whether discovery can handle a label
        absent from the map (the discovery ranker's ``knows``)."""
        self.smap = smap
        self.known_label = known_label or (lambda _label: False)
        self.refresh()

    def refresh(self) -> None:
        """Re-read the map's labels and rooms (after objects were added or removed)."""
        smap = self.smap
        self.synonym_of = synonym_table()
        self.labels: dict[str, list[str]] = {}  # by canonical label: a map's "tv" is a "television"
        for o in smap.objects.values():
            label = o.label.lower()
            self.labels.setdefault(self.synonym_of.get(label, label), []).append(o.id)
        self.room_names = {r.name.lower(): r.id for r in smap.rooms.values()}
        self.room_keys = {name_key(r.name): r.name.lower() for r in smap.rooms.values()}
        self.source_names: dict[str, list[int]] = {}  # by name_key of the source's own label
        for r in sorted(smap.rooms.values(), key=lambda r: r.id):
            if r.label.strip():
                self.source_names.setdefault(name_key(r.label), []).append(r.id)
        self.source_labels = sorted({r.label.lower() for r in smap.rooms.values() if r.label.strip()})
        self.by_category: dict[str, list[int]] = {}
        for r in smap.rooms.values():
            self.by_category.setdefault(r.category, []).append(r.id)
        self.category_of = category_table()

    # --- pieces -------------------------------------------------------------------------
    def canonical_label(self, phrase: str) -> tuple[str, list[str]] | None:
        """``(canonical label, object ids)`` for an object phrase; ids may be empty when the
        label is known only to discovery. ``None`` when nothing knows the phrase."""
        spaced = " ".join(phrase.replace("_", " ").split())  # an object id's spelling, "coffee_mug"
        for cand in dict.fromkeys([*_singulars(phrase), *_singulars(spaced)]):
            canon = self.synonym_of.get(cand, cand)
            if canon in self.labels:
                return canon, list(self.labels[canon])
            kinds = KINDS.get(canon, ())
            heads = [lab for lab in self.labels if lab.endswith(" " + canon) or lab in kinds]
            if heads:
                return canon, [i for lab in sorted(heads) for i in self.labels[lab]]
        for cand in _singulars(phrase):
            canon = self.synonym_of.get(cand, cand)
            if self.known_label(canon):
                return canon, []
        return None

    def room_name(self, phrase: str) -> str | None:
        """The map's room name ``phrase`` spells: itself, or a room-name shape (``office #2``,
        ``classroom no. 2``, ``hallway 3`` for ``corridor 3``) written as the map writes it."""
        if phrase in self.room_names:
            return phrase
        key = self.room_keys.get(name_key(phrase))
        if key is not None:
            return key
        m = _ROOM_NAME.match(phrase)
        if m is None:
            return None
        head, number = m.group("head").strip(), m.group("number")
        heads = [head, *(self.category_of[c] for c in _singulars(head) if c in self.category_of)]
        return next((f"{h} {number}" for h in heads if f"{h} {number}" in self.room_names), None)

    def rooms_named(self, phrase: str, *, sources: bool = True) -> tuple[str, list[int]] | None:
        """``("room" | "category", room ids)`` for a room name, a source's room label (with
        ``sources``; not a category's own name) or a category phrase."""
        name = self.room_name(phrase)
        if name is not None:
            return "room", [self.room_names[name]]
        category = next((cat for cand in _singulars(phrase) if (cat := self.category_of.get(cand)) is not None), None)
        if sources:
            labelled = self.source_names.get(name_key(phrase))
            if labelled and not (category is not None and category in _singulars(phrase)):
                return "room", list(labelled)
        if category is not None:
            return "category", list(self.by_category.get(category, []))
        return None

    def missing_room(self, text: str, phrase: str) -> GoalNotFound | None:
        """The error for a phrase shaped like a room name (a category or a synonym of one, then
        a number: ``room 3``, ``office 12``) that names no room of this map, or ``None`` when the
        phrase has another shape or the map has such a room. The message lists up to five room
        names of the map: those of the same category nearest in number first, then the names
        closest in spelling (difflib)."""
        m = _ROOM_NAME.match(phrase)
        if m is None or self.room_name(phrase) is not None:
            return None
        head, number = m.group("head").strip(), int(m.group("number"))
        category = next((self.category_of[c] for c in _singulars(head) if c in self.category_of), None)
        if category is None:
            return None
        same = sorted(((abs(_number(n) - number), n) for n, r in self.room_names.items()
                       if self.smap.rooms[r].category == category), key=lambda t: (t[0], t[1]))
        ordered = sorted((n for _, n in same), key=lambda n: (_number(n), n))
        has = (f"its rooms of category {category!r}: {ordered[0]!r}" if len(ordered) == 1 else
               f"its {len(ordered)} rooms of category {category!r}: {ordered[0]!r} ... {ordered[-1]!r}"
               if ordered else f"it has no room of category {category!r}")

        def hint() -> str:
            names = [n for _, n in same[:3]]
            names += [n for n in difflib.get_close_matches(phrase, list(self.room_names), n=5, cutoff=0.0)
                      if n not in names]
            return f"; closest room names: {', '.join(repr(n) for n in names[:5])}" if names else ""

        return GoalNotFound(f"goal {text[:100]!r}: this map has no room named {phrase!r} ({has})", hint)

    def vocabulary(self) -> list[str]:
        words = set(self.labels) | set(self.room_names) | set(self.category_of) | set(self.synonym_of)
        return sorted(words | set(self.source_labels))

    def _name_like(self, text: str, phrase: str) -> GoalNotFound:
        """The error for a phrase shaped like a name or a code (:func:`looks_like_name`) that
        names no room, source label or object of this map: the five names of the map (rooms,
        source labels, object labels) closest in spelling, whatever their score."""
        def hint() -> str:
            names = sorted(set(self.room_names) | set(self.source_labels) | set(self.labels))
            close = difflib.get_close_matches(phrase, names, n=5, cutoff=0.0)
            return f"; closest names: {', '.join(repr(c) for c in close)}" if close else ""

        spaced = " ".join(phrase.replace("_", " ").split())
        also = f" (for an object to search for, write it in words: {spaced!r})" \
            if "_" in phrase and not re.search(r"\d", phrase) else ""
        return GoalNotFound(f"goal {text[:100]!r}: {phrase[:100]!r} looks like a name or a code (it has a digit or "
                            f"an underscore) and names no room or object of this map{also}", hint)

    def _names_nothing(self, text: str, phrase: str) -> GoalNotFound | None:
        """The error for a phrase that names nothing (:func:`why_names_nothing`), unless the
        map has a room or object label of that very name; suggestions as :meth:`_not_found`,
        for the phrase's other words first, else the best matches whatever their score."""
        if self.room_name(phrase) is not None or name_key(phrase) in self.source_names or any(
                self.synonym_of.get(c, c) in self.labels for c in _singulars(phrase)):
            return None
        why = why_names_nothing(phrase)
        if why is None:
            return None
        return GoalNotFound(f"goal {text[:100]!r}: {phrase[:100]!r} {why}", lambda: closest(phrase, self.vocabulary()))

    def _not_found(self, text: str, phrase: str, what: str = "nothing in this map") -> GoalNotFound:
        def hint() -> str:
            close = difflib.get_close_matches(phrase, self.vocabulary(), n=5, cutoff=0.6)
            return f"; closest known: {', '.join(repr(c) for c in close)}" if close else ""

        return GoalNotFound(f"goal {text!r}: {phrase!r} matches {what}", hint)

    # --- resolution ----------------------------------------------------------------------
    def resolve(self, goal: str | Goal) -> ResolvedGoal:
        if isinstance(goal, Goal):
            for name in ("label", "instance", "room"):
                _check_length(getattr(goal, name), f"goal {name}")
            return self._resolve_structured(goal)
        text = goal
        _check_length(text, "goal")
        raw = text.strip()
        if not raw:
            raise GoalNotFound("goal is empty")
        node = self._node(raw)
        if node is not None:
            return node
        phrase = normalise(raw)
        if not phrase:
            raise GoalNotFound(f"goal {text!r} names nothing")
        node = self._node(phrase)
        if node is not None:
            return node
        if " in " in phrase:
            what, _, where = phrase.rpartition(" in ")
            return self._relational(text, normalise(what), normalise(where))
        nothing = self._names_nothing(text, phrase)
        if nothing is not None:
            raise nothing
        named = self.rooms_named(phrase, sources=False)
        if named is not None and named[0] == "room":
            return ResolvedGoal(text, "room", tuple(room_node(r) for r in named[1]), rooms=tuple(named[1]))
        label = self.canonical_label(phrase)
        if label is not None and label[1]:
            canon, ids = label
            kind = "instance" if len(ids) == 1 and phrase == ids[0] else "object"
            return ResolvedGoal(text, kind, tuple(object_node(i) for i in ids), label=canon)
        sourced = self.rooms_named(phrase)  # the map's objects first: a region labelled "toilet" holds one
        if sourced is not None and sourced[0] == "room":
            return ResolvedGoal(text, "room", tuple(room_node(r) for r in sourced[1]), rooms=tuple(sourced[1]))
        if label is not None:
            canon, _ids = label
            if named is None:
                missing = self.missing_room(text, phrase)
                if missing is not None:
                    raise missing
                if looks_like_name(phrase):
                    raise self._name_like(text, phrase)
                return ResolvedGoal(text, "unknown object", (), label=canon, rooms=tuple(self.smap.rooms))
        if named is not None:
            if not named[1]:
                raise GoalNotFound(f"goal {text!r}: this map has no {phrase}")
            return ResolvedGoal(text, "category", tuple(room_node(r) for r in named[1]), rooms=tuple(named[1]))
        raise self.missing_room(text, phrase) or (self._name_like(text, phrase) if looks_like_name(phrase)
                                                  else self._not_found(text, phrase))

    def _node(self, phrase: str) -> ResolvedGoal | None:
        kind, sep, key = phrase.partition(":")
        if sep and kind in (NodeKind.ROOM, NodeKind.DOOR, NodeKind.OBJECT):
            if kind == NodeKind.OBJECT and key in self.smap.objects:
                return ResolvedGoal(phrase, "instance", (object_node(key),), label=self.smap.objects[key].label)
            if kind in (NodeKind.ROOM, NodeKind.DOOR) and key.isdigit():
                ident = int(key)
                table = self.smap.rooms if kind == NodeKind.ROOM else self.smap.doors
                if ident in table:
                    nid = room_node(ident) if kind == NodeKind.ROOM else door_node(ident)
                    return ResolvedGoal(phrase, kind, (nid,),
                                        rooms=(ident,) if kind == NodeKind.ROOM else ())
            raise GoalNotFound(f"goal {phrase!r}: no such node in this map")
        if "#" in phrase:
            for oid in (phrase, phrase.replace(" ", "_")):
                if oid in self.smap.objects:
                    return ResolvedGoal(phrase, "instance", (object_node(oid),), label=self.smap.objects[oid].label)
        return None

    def _relational(self, text: str, what: str, where: str) -> ResolvedGoal:
        for part in (what, where):
            nothing = self._names_nothing(text, part)
            if nothing is not None:
                raise nothing
        named = self.rooms_named(where)
        if named is None:
            raise self._not_found(text, where, "no room name or category")
        rooms = set(named[1])
        if not rooms:
            raise GoalNotFound(f"goal {text!r}: this map has no {where}")
        label = self.canonical_label(what)
        if label is None:
            raise self._not_found(text, what, "no object label")
        canon, ids = label
        inside = [i for i in ids if self.smap.objects[i].room in rooms]
        if inside:
            return ResolvedGoal(text, "object in room", tuple(object_node(i) for i in inside), label=canon,
                                rooms=tuple(sorted(rooms)))
        if looks_like_name(what):
            raise self._name_like(text, what)
        if self.known_label(canon):
            return ResolvedGoal(text, "unknown object", (), label=canon, rooms=tuple(sorted(rooms)))
        raise GoalNotFound(f"goal {text!r}: no {canon} in {where} and discovery does not know {canon!r}")

    def _resolve_structured(self, goal: Goal) -> ResolvedGoal:
        if goal.instance:
            return self.resolve(goal.instance if ":" in goal.instance else f"object:{goal.instance}")
        if goal.door is not None:
            return self.resolve(f"door:{goal.door}")
        if goal.label and goal.room:
            return self._relational(goal.text(), normalise(goal.label), normalise(goal.room))
        if goal.label or goal.room:
            return self.resolve(goal.label or goal.room)  # type: ignore[arg-type]
        raise GoalNotFound("structured goal names nothing (give label, instance, room or door)")
