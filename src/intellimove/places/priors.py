"""The object-room priors tables the package ships, with their provenance.

``data/priors.json`` is built by :mod:`intellimove.places.build` from real data (see
``docs/places.md`` and ``data/PROVENANCE.md``):

* **procthor** -- AI2 ProcTHOR placement annotations (Apache-2.0): per object type a weight
  0/1/2 per room type (kitchen, living room, bedroom, bathroom); plausibility = weight / 2;
* **housekeep** -- Housekeep crowd votes (MIT): of 10 annotators, how many marked a
  receptacle of the room type as a correct place; plausibility = votes / 10, source room
  types mapped onto the vocabulary (several onto one category: the largest value);
* **r2v** -- fixtures of the R2V floor plans (MIT): plausibility = share of the fixture's
  instances found in rooms of the category, divided by the largest share.

Each source says which categories it covers; a *fallback* source (the synthetic furnishing
table) speaks for an object only in categories no real source that knows the object covers.
The plausibility of an object in a category is the weighted mean over the sources that know
the object and cover the category, with a pseudo-source of weight :data:`SHRINK` that says 0
(:meth:`PriorTables.plausibility`): a category only one weak source speaks for (Housekeep's
crowd votes saturate: a toaster gets 10/10 in the home office and in the kitchen) then counts
less than one that several sources agree on. It is a number in [0, 1], not a probability.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from typing import Any

from ..core.errors import MapFormatError
from ..core.vocabulary import normal_form

SCHEMA_VERSION = 1
#: Weight of the base-rate pseudo-source in :meth:`PriorTables.plausibility`.
SHRINK = 0.25


@dataclass(frozen=True)
class Source:
    """One table: its categories, weight in the mean, and ``object -> {category: value}``."""

    name: str
    categories: tuple[str, ...]
    weight: float
    objects: Mapping[str, Mapping[str, float]]
    info: Mapping[str, Any] = field(default_factory=dict)
    fallback: bool = False  # speaks only for categories no other source that knows the object covers


@dataclass(frozen=True)
class PriorTables:
    """The sources, merged on demand. Keys are :func:`~intellimove.core.vocabulary.normal_form` labels."""

    sources: tuple[Source, ...]
    shrink: float = SHRINK

    @property
    def categories(self) -> tuple[str, ...]:
        seen: dict[str, None] = {}
        for s in self.sources:
            seen.update(dict.fromkeys(s.categories))
        return tuple(seen)

    def labels(self) -> set[str]:
        return {o for s in self.sources for o in s.objects}

    def knows(self, key: str) -> bool:
        return any(key in s.objects for s in self.sources)

    def plausibility(self, key: str) -> dict[str, float]:
        """``{category: value in [0, 1]}`` over the categories some source that knows
        ``key`` covers; empty when no source knows it."""
        num: dict[str, float] = {}
        den: dict[str, float] = {}
        covered = {c for s in self.sources if not s.fallback and key in s.objects for c in s.categories}
        for s in self.sources:
            row = s.objects.get(key)
            if row is None:
                continue
            for c in s.categories:
                if s.fallback and c in covered:
                    continue
                num[c] = num.get(c, 0.0) + s.weight * float(row.get(c, 0.0))
                den[c] = den.get(c, 0.0) + s.weight
        return {c: num[c] / (den[c] + self.shrink) for c in num if den[c] > 0}

    def without(self, keys: Iterable[str]) -> PriorTables:
        """The same tables with ``keys`` removed from every source (leave-one-object-out)."""
        drop = {normal_form(k) for k in keys} | set(keys)
        return PriorTables(tuple(Source(s.name, s.categories, s.weight,
                                        {o: r for o, r in s.objects.items() if o not in drop}, s.info,
                                        s.fallback)
                                 for s in self.sources), self.shrink)

    def only(self, names: Iterable[str]) -> PriorTables:
        keep = set(names)
        return PriorTables(tuple(s for s in self.sources if s.name in keep), self.shrink)


def tables_from_document(doc: Mapping[str, Any], where: str = "priors") -> PriorTables:
    """Build :class:`PriorTables` from the JSON document written by the build script."""
    if not isinstance(doc, Mapping) or doc.get("schema_version") != SCHEMA_VERSION:
        raise MapFormatError(f"{where}: schema_version must be {SCHEMA_VERSION}")
    sources = []
    for name, s in doc.get("sources", {}).items():
        try:
            cats = tuple(str(c) for c in s["categories"])
            weight = float(s["weight"])
            objects = {str(o): {str(c): float(v) for c, v in row.items()} for o, row in s["objects"].items()}
        except (KeyError, TypeError, ValueError) as err:
            raise MapFormatError(f"{where}: source {name!r} is malformed ({err})") from None
        for o, row in objects.items():
            for c, v in row.items():
                if c not in cats or not 0.0 <= v <= 1.0:
                    raise MapFormatError(f"{where}: source {name!r} object {o!r}: {c}={v} (expected a "
                                         f"category of the source and a value in [0, 1])")
        info = {k: v for k, v in s.items() if k not in ("categories", "weight", "objects", "fallback")}
        sources.append(Source(name, cats, weight, objects, info, bool(s.get("fallback", False))))
    if not sources:
        raise MapFormatError(f"{where}: no sources")
    return PriorTables(tuple(sources))


def _read_data(name: str) -> str:
    return (resources.files("intellimove.places") / "data" / name).read_text(encoding="utf-8")


@cache
def shipped_document(name: str = "priors.json") -> dict[str, Any]:
    """The JSON document shipped in ``intellimove/places/data/``."""
    try:
        return json.loads(_read_data(name))
    except (OSError, json.JSONDecodeError) as err:
        raise MapFormatError(f"intellimove/places/data/{name}: cannot be read ({err})") from None


@cache
def shipped_tables() -> PriorTables:
    """The shipped priors tables (loaded once)."""
    return tables_from_document(shipped_document(), "intellimove/places/data/priors.json")
