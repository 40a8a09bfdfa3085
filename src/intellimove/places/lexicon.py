"""Object labels as words: normalisation, singulars, synonyms, compound heads.

The priors tables key objects by a *normal form*: lower case, words of letters and digits
separated by single spaces, each word singular (``"Coffee-Mugs"`` -> ``"coffee mug"``).
:data:`SYNONYMS` joins common alternative names of household and office objects onto one
name (hand-made, generic English; it carries no room knowledge).
"""

from __future__ import annotations

import re

# alternative name -> canonical name (both in normal form). Generic English synonyms only.
SYNONYMS: dict[str, str] = {
    "refrigerator": "fridge",
    "couch": "sofa",
    "settee": "sofa",
    "tv": "television",
    "telly": "television",
    "tv set": "television",
    "armchair": "arm chair",
    "cellphone": "cell phone",
    "mobile phone": "cell phone",
    "smartphone": "cell phone",
    "phone": "cell phone",
    "notebook computer": "laptop",
    "computer monitor": "monitor",
    "wc": "toilet",
    "lavatory": "toilet",
    "loo": "toilet",
    "toilet bowl": "toilet",
    "bath": "bathtub",
    "bath tub": "bathtub",
    "tub": "bathtub",
    "wash basin": "washing basin",
    "washbasin": "washing basin",
    "basin": "washing basin",
    "cooker": "stove",
    "oven": "stove",
    "range": "stove",
    "stove top": "stove",
    "stovetop": "stove",
    "hob": "stove",
    "trash can": "waste basket",
    "garbage can": "waste basket",
    "bin": "waste basket",
    "wastebasket": "waste basket",
    "dustbin": "waste basket",
    "rubbish bin": "waste basket",
    "coffee maker": "coffee machine",
    "coffeemaker": "coffee machine",
    "espresso machine": "coffee machine",
    "houseplant": "house plant",
    "potted plant": "house plant",
    "plant": "house plant",
    "night stand": "nightstand",
    "bedside table": "nightstand",
    "cupboard": "cabinet",
    "wardrobe": "closet",
    "bookshelf": "bookcase",
    "book shelf": "bookcase",
    "sneaker": "shoe",
    "trainer": "shoe",
    "pc": "desktop",
    "desktop computer": "desktop",
    "computer": "desktop",
    "teapot": "kettle",
    "frying pan": "pan",
    "skillet": "pan",
    "saucepan": "pot",
    "cooking pot": "pot",
    "tumbler": "cup",
    "glass": "cup",
    "dishwasher machine": "dishwasher",
    "microwave oven": "microwave",
    "tap": "faucet",
    "remote": "remote control",
    "duvet": "blanket",
    "quilt": "blanket",
    "comforter": "blanket",
    "hairdryer": "hair dryer",
    "blow dryer": "hair dryer",
}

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
    """The key the tables use: words, each singular, single spaces; synonyms resolved.

    >>> normal_form("Coffee-Mugs"), normal_form("Refrigerator"), normal_form("TrashCan")
    ('coffee mug', 'fridge', 'waste basket')
    """
    ws = [singular(w) for w in words(label)]
    key = " ".join(ws)
    return SYNONYMS.get(key, key)


def candidates(label: str) -> list[tuple[str, float]]:
    """Keys to try for a label, with how much each stands for it, best first: the whole
    normal form (1.0), then shorter tails (the compound's head: ``"coffee mug"`` -> ``"mug"``,
    0.8 and less the more words are dropped), then synonyms of each."""
    ws = [singular(w) for w in words(label)]
    out: list[tuple[str, float]] = []
    seen: set[str] = set()
    for k in range(len(ws)):
        tail = " ".join(ws[k:])
        weight = 1.0 if k == 0 else 0.8 / k
        for key in (tail, SYNONYMS.get(tail, tail)):
            if key and key not in seen:
                seen.add(key)
                out.append((key, weight))
    return out
