"""The room-category vocabulary and the normalisation of source labels onto it.

Every room carries one category from :data:`VOCABULARY` (what planners, rankers and
pictures use) and keeps its source's own label beside it. :func:`normalise_label` maps the
labels of the office/school floor plans (see ``docs/floorplans.md``) and common spellings
from other sources; a label it does not know becomes ``"room"`` (and a warning upstream).
"""

from __future__ import annotations

import re

#: Room categories, the order used in legends.
VOCABULARY: tuple[str, ...] = (
    "office",
    "conference room",
    "classroom",
    "lab",
    "library",
    "kitchen",
    "dining room",
    "bathroom",
    "corridor",
    "lobby",
    "stairs",
    "elevator",
    "storage",
    "utility room",
    "gym",
    "shop",
    "bedroom",
    "living room",
    "balcony",
    "room",
)

#: Categories of open circulation space: spaces of one open area are cut, not walled, apart.
OPEN_AREA: frozenset[str] = frozenset({"corridor", "lobby"})

# Source label (upper case, single spaces) -> category. Office/school floors first
# (labels documented in goldleaf3i/rooms `XML standard/labels`), then R2V and others.
_LABELS: dict[str, str] = {
    "OFFICE": "office",
    "SHARED OFFICE": "office",
    "EXECUTIVE OFFICE": "office",
    "CUBICULE": "office",  # [sic] in the source: a small cubicle office
    "CUBICLE": "office",
    "OPENSPACE": "office",
    "OPEN SPACE": "office",
    "SMALL ADMINISTRATIVE": "office",
    "MEDIUM ADMINISTRATIVE": "office",
    "BIG ADMINISTRATIVE": "office",
    "RECEPTION": "lobby",
    "CONFERENCE ROOM": "conference room",
    "CONFERENCE HALL": "conference room",
    "CONFERENCE": "conference room",
    "MEETING ROOM": "conference room",
    "CLASSROOM": "classroom",
    "SMALL": "classroom",  # multipurpose teaching room
    "MEDIUM": "classroom",  # multipurpose teaching room
    "LAB": "lab",
    "LABORATORY": "lab",
    "LIBRARY": "library",
    "KITCHEN": "kitchen",
    "CANTEEN": "dining room",
    "DINING ROOM": "dining room",
    "BATHROOM": "bathroom",
    "WASHROOM": "bathroom",  # the basin anteroom in front of the toilets
    "RESTROOM": "bathroom",
    "WASHING ROOM": "bathroom",
    "TOILET": "bathroom",
    "CORRIDOR": "corridor",
    "HALL": "lobby",
    "LOBBY": "lobby",
    "ENTRANCE": "lobby",
    "STAIRS": "stairs",
    "STAIRCASE": "stairs",
    "ELEVATOR": "elevator",
    "LIFT": "elevator",
    "CLOSET": "storage",
    "STORAGE": "storage",
    "MEDIUM SERVICE": "utility room",  # server, boiler, storage rooms
    "BIG SERVICE": "utility room",
    "COLLECTIVE SERVICE ROOM": "utility room",
    "LAUNDRY ROOM": "utility room",
    "PS": "utility room",  # R2V pipe shaft
    "GYM": "gym",
    "CONVENIENCE STORE": "shop",
    "BEDROOM": "bedroom",
    "LIVING ROOM": "living room",
    "BALCONY": "balcony",
}


def canonical_label(label: str) -> str:
    """Upper-case, ``_``/``-`` as spaces, single spaces: the key :func:`normalise_label` uses."""
    return re.sub(r"\s+", " ", re.sub(r"[_\-]", " ", label)).strip().upper()


def normalise_label(label: str) -> str | None:
    """Category of a source room label, or ``None`` when the label is not known.

    >>> normalise_label("SHARED OFFICE"), normalise_label("washing_room"), normalise_label("?")
    ('office', 'bathroom', None)
    """
    key = canonical_label(label)
    if key.lower() in VOCABULARY:
        return key.lower()
    return _LABELS.get(key)


def label_table() -> dict[str, str]:
    """The whole source-label table (for documentation and tests)."""
    return dict(_LABELS)
