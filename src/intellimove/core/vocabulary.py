"""The one vocabulary every stage uses: room categories and object labels, with their synonyms.

Rooms. Every room carries one category from :data:`VOCABULARY` (what planners, rankers and
pictures use) and keeps its source's own label beside it. :func:`normalise_label` maps the
labels of the office/school floor plans (see ``docs/floorplans.md``) and common spellings
from other sources; a label it does not know becomes ``"room"`` (and a warning upstream).
:data:`CATEGORY_SYNONYMS` are the other words people use for a category in a goal.

Objects. An object label's *normal form* is lower case, words of letters and digits separated
by single spaces, each word singular (``"Coffee-Mugs"`` -> ``"coffee mug"``).
:data:`OBJECT_SYNONYMS` joins other names of one object onto its canonical name, the name
maps, goals and the priors tables all use (``couch`` -> ``sofa``). :data:`STAND_INS` are
names of *related* objects that the discovery priors answer for with a near neighbour's row
(an oven is found where stoves are) but that a goal never confuses (a goal "oven" does not
match a stove). :data:`KINDS` lists labels a more general goal word also matches
(``sink`` matches a ``washing basin``); a label also matches labels whose last word it is
(``chair`` -> ``office chair``). All tables are hand-made generic English with no room
knowledge.
"""

from __future__ import annotations

import functools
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
#: Categories one passes through between floors: no object-room table covers them, and
#: discovery ranks them last for an object no source places there.
PASSAGES: frozenset[str] = frozenset({"stairs", "elevator"})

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


def name_key(name: str) -> str:
    """The key two spellings of one room name share: lower case, without spaces, ``_``, ``-``,
    ``.`` or ``#`` (``"L3_master_suite"``, ``"l3 master suite"`` -> ``"l3mastersuite"``;
    ``"room 1"`` and ``"room1"`` -> ``"room1"``). Names of one map's rooms are unique by it.

    >>> name_key("L3_master_suite"), name_key("Room #1"), name_key("B2-114")
    ('l3mastersuite', 'room1', 'b2114')
    """
    return re.sub(r"[\s_\-.#]+", "", name.casefold())


def looks_like_name(phrase: str) -> bool:
    """Whether a goal phrase is shaped like a proper name or a code -- it has a digit or an
    underscore (``room15``, ``L3_master_suite``, ``B2-114``) -- rather than words a detector
    emits (``coffee mug``, ``CoffeeMachine``): such a phrase is never an object to search for.

    >>> looks_like_name("L3_master_suite"), looks_like_name("B2-114"), looks_like_name("coffee mug")
    (True, True, False)
    """
    return re.search(r"[\d_]", phrase) is not None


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


# --- room-category synonyms ---------------------------------------------------------------
#: Other words for a room category (in goals): category -> words.
CATEGORY_SYNONYMS: dict[str, tuple[str, ...]] = {
    "conference room": ("meeting room", "conference", "boardroom"),
    "bathroom": ("restroom", "washroom", "toilets", "lavatory", "wc room"),
    "kitchen": ("kitchenette",),
    "corridor": ("hallway", "hall way", "passage", "passageway"),
    "lobby": ("entrance", "reception", "foyer", "hall", "entrance hall"),
    "stairs": ("staircase", "stairwell", "stair"),
    "elevator": ("lift",),
    "storage": ("storeroom", "store room", "storage room", "closet"),
    "utility room": ("service room", "server room"),
    "dining room": ("canteen", "cafeteria"),
    "classroom": ("class room",),
    "lab": ("laboratory",),
    "gym": ("gymnasium",),
    # the generic category: a room nothing (no object, no telling shape) says more about
    "room": ("space", "area", "unnamed room", "plain room"),
}


@functools.cache
def category_table() -> dict[str, str]:
    """Category or other word for it -> category (built once; do not mutate)."""
    out = {c: c for c in VOCABULARY}
    out.update({alt: c for c, alts in CATEGORY_SYNONYMS.items() for alt in alts})
    return out


# --- object labels -------------------------------------------------------------------------
#: Canonical object name -> other names for the same object (all in normal form).
OBJECT_SYNONYMS: dict[str, tuple[str, ...]] = {
    "sofa": ("couch", "settee"),
    "trash can": ("bin", "trash bin", "garbage can", "garbage bin", "rubbish bin", "waste basket",
                  "wastebasket", "litter bin", "dustbin"),
    "refrigerator": ("fridge",),
    "television": ("tv", "telly", "tv set"),
    "monitor": ("display", "computer screen", "computer monitor"),
    "computer": ("pc", "workstation", "desktop", "desktop computer"),
    "laptop": ("notebook computer",),
    "cell phone": ("cellphone", "mobile phone", "smartphone"),
    "projector": ("beamer",),
    "plant": ("potted plant", "houseplant", "house plant"),
    "bookcase": ("bookshelf", "book shelf"),
    "cabinet": ("cupboard",),
    "coffee machine": ("coffee maker", "coffeemaker", "espresso machine"),
    "microwave": ("microwave oven",),
    "sink": (),
    "washing basin": ("basin", "washbasin", "wash basin"),
    "toilet": ("wc", "lavatory", "loo", "toilet bowl"),
    "bathtub": ("bath", "bath tub", "tub"),
    "stove": ("cooker", "range", "stove top", "stovetop", "hob"),
    "fire extinguisher": ("extinguisher",),
    "water fountain": ("drinking fountain", "water dispenser"),
    "office chair": ("desk chair", "swivel chair"),
    "armchair": ("easy chair", "arm chair"),
    "conference table": ("meeting table",),
    "nightstand": ("night stand",),
    "shoe": ("sneaker", "trainer"),
    "pan": ("frying pan", "skillet"),
    "pot": ("saucepan", "cooking pot"),
    "dishwasher": ("dishwasher machine",),
    "faucet": ("tap",),
    "remote control": ("remote",),
    "blanket": ("duvet", "quilt", "comforter"),
    "hair dryer": ("hairdryer", "blow dryer"),
}

#: Related objects the discovery priors answer for with a neighbour's row (not synonyms).
STAND_INS: dict[str, str] = {
    "oven": "stove",
    "bedside table": "nightstand",
    "wardrobe": "closet",
    "teapot": "kettle",
    "glass": "cup",
    "tumbler": "cup",
    "phone": "cell phone",
}

#: A general object word -> labels it also matches in a goal.
KINDS: dict[str, tuple[str, ...]] = {
    "sink": ("washing basin",),
}


@functools.cache
def synonym_table() -> dict[str, str]:
    """Other name -> canonical object name, from :data:`OBJECT_SYNONYMS` (built once; do not mutate)."""
    return {alt: canon for canon, alts in OBJECT_SYNONYMS.items() for alt in alts}


@functools.cache
def _key_table() -> dict[str, str]:
    return {**synonym_table(), **STAND_INS}


def canonical_object_label(label: str) -> str:
    """The canonical name of an object label already in normal form (``tv`` -> ``television``,
    ``couch`` -> ``sofa``: :data:`OBJECT_SYNONYMS`), else the label itself."""
    return synonym_table().get(label, label)


_IRREGULAR = {"knives": "knife", "shelves": "shelf", "leaves": "leaf", "loaves": "loaf", "dice": "die",
              "mice": "mouse", "feet": "foot", "teeth": "tooth", "geese": "goose", "men": "man",
              "women": "woman", "children": "child", "people": "person", "scarves": "scarf",
              "wolves": "wolf", "halves": "half", "calves": "calf"}
_KEEP = {"glasses", "scissors", "pants", "trousers", "shorts", "jeans", "tongs", "pliers", "binoculars",
         "headphones", "earphones", "clothes", "news", "species", "series", "chess", "lens", "bus", "gas",
         "dress", "glass", "grass", "class", "boss", "mattress", "canvas", "cactus", "octopus",
         "hummus", "asparagus", "iris", "virus", "bonus", "atlas", "lotus", "walrus", "abacus",
         "christmas", "boots", "blinds"}


def singular(word: str) -> str:
    """English singular of one lower-case word (rules plus a few irregular nouns).

    >>> singular("knives"), singular("mugs"), singular("dishes"), singular("glass")
    ('knife', 'mug', 'dish', 'glass')
    """
    if word in _KEEP or len(word) <= 3:
        return word
    if word in _IRREGULAR:
        return _IRREGULAR[word]
    for suffix, repl in (("ies", "y"), ("ches", "ch"), ("shes", "sh"), ("sses", "ss"), ("xes", "x"),
                         ("zes", "z"), ("oes", "o")):
        if word.endswith(suffix) and len(word) > len(suffix) + 1:
            return word[: -len(suffix)] + repl
    if word.endswith("s") and not word.endswith(("ss", "us", "is")):
        return word[:-1]
    return word


def words(label: str) -> list[str]:
    """Lower-case words of letters/digits, CamelCase split (``"CoffeeMachine"`` -> coffee, machine)."""
    spaced = re.sub(r"(?<=[a-z])(?=[A-Z])", " ", label)
    return re.findall(r"[a-z0-9]+", spaced.lower())


def normal_form(label: str) -> str:
    """The key the priors tables use: words, each singular, single spaces; synonyms and
    stand-ins resolved.

    >>> normal_form("Coffee-Mugs"), normal_form("Fridge"), normal_form("TrashCans"), normal_form("oven")
    ('coffee mug', 'refrigerator', 'trash can', 'stove')
    """
    key = " ".join(singular(w) for w in words(label))
    return _key_table().get(key, key)


def candidates(label: str) -> list[tuple[str, float]]:
    """Keys to try for a label, with how much each stands for it, best first: the whole
    normal form (1.0), then shorter tails (the compound's head: ``"coffee mug"`` -> ``"mug"``,
    0.8 and less the more words are dropped), then synonyms and stand-ins of each."""
    ws = [singular(w) for w in words(label)]
    out: list[tuple[str, float]] = []
    seen: set[str] = set()
    for k in range(len(ws)):
        tail = " ".join(ws[k:])
        weight = 1.0 if k == 0 else 0.8 / k
        for key in (tail, _key_table().get(tail, tail)):
            if key and key not in seen:
                seen.add(key)
                out.append((key, weight))
    return out


# --- function words ------------------------------------------------------------------------
def _closed(text: str) -> frozenset[str]:
    """The words of ``text`` (separated by white space), as a set."""
    return frozenset(text.split())


#: Articles and other determiners.
DETERMINERS: frozenset[str] = _closed(
    "a an the this that these those my your his her its our their some any each every no all both "
    "either neither another other such what which whatever whichever")
#: Personal, possessive, reflexive and indefinite pronouns, and the adverbs "here"/"there".
PRONOUNS: frozenset[str] = _closed(
    "i me you he she it we they us him them mine yours hers ours theirs myself yourself himself "
    "herself itself ourselves themselves who whom whose someone something anything nothing everything "
    "somewhere anywhere there here")
#: Prepositions: the words that relate an object to a place ("in", "near", "behind").
PREPOSITIONS: frozenset[str] = _closed(
    "in on at to from of for with by into onto upon within without through across along around over "
    "under above below behind beside besides between beneath near nearby inside outside off up down out "
    "about against among amid toward towards via per than as like past beyond after before during until "
    "till since next")
#: Conjunctions.
CONJUNCTIONS: frozenset[str] = _closed(
    "and or but nor so yet if then because while although though whether unless")
#: Auxiliary and modal verbs -- but not ``can``, which is also an object (a tin can).
AUXILIARIES: frozenset[str] = _closed(
    "is am are was were be been being do does did done has have had having shall will would should "
    "could may might must not")
#: English function words, a closed list (the union of the five above). A phrase of these
#: alone names no object, room or place: a goal "in", "find a" or "the" is no goal. Words
#: that are also object names are left out on purpose -- ``can`` (a tin can, a watering
#: can) and ``one`` (a one dollar bill); no name of the LVIS vocabulary or of the priors
#: tables is made of them alone (``tests/places/test_function_words.py``).
FUNCTION_WORDS: frozenset[str] = DETERMINERS | PRONOUNS | PREPOSITIONS | CONJUNCTIONS | AUXILIARIES
#: Function words that relate two things: a goal ending or starting with one dangles
#: (``"chair in"``, ``"in kitchen"``).
RELATION_WORDS: frozenset[str] = PREPOSITIONS | CONJUNCTIONS


def function_words_only(phrase: str) -> bool:
    """Whether ``phrase`` has no word outside :data:`FUNCTION_WORDS` (true too when it has no
    word at all): such a phrase names nothing.

    >>> function_words_only("in"), function_words_only("on the"), function_words_only("a can")
    (True, True, False)
    """
    return all(w in FUNCTION_WORDS for w in words(phrase))
