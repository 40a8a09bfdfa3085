"""A least-recently-used cache bounded in bytes (what the navigation graph and the planner keep
beyond their fields: routing matrices per cost model, semantic-graph fields made on demand)."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

import numpy as np

V = TypeVar("V")


def nbytes_of(value: object) -> int:
    """Bytes held by ``value``'s arrays: an ndarray, or the arrays among a tuple's, a list's, a
    dict's values or an object's attributes (one level deep; other objects count 0)."""
    if isinstance(value, np.ndarray):
        return int(value.nbytes)
    if isinstance(value, tuple | list):
        return sum(int(v.nbytes) for v in value if isinstance(v, np.ndarray))
    if isinstance(value, dict):
        return sum(int(v.nbytes) for v in value.values() if isinstance(v, np.ndarray))
    attrs = getattr(value, "__dict__", None)
    return nbytes_of(attrs) if isinstance(attrs, dict) else 0


class ByteCache(Generic[V]):
    """Values kept by key while their bytes (:func:`nbytes_of`, or the size given to
    :meth:`put`) add up to at most ``max_bytes``; the least recently used go first. A value
    larger than the whole budget is returned but not kept. ``hits``/``misses`` count look-ups."""

    def __init__(self, max_bytes: int, name: str = "") -> None:
        self.max_bytes = int(max_bytes)
        self.name = name
        self._items: OrderedDict[Hashable, tuple[V, int]] = OrderedDict()
        self.nbytes = 0
        self.hits = 0
        self.misses = 0

    def __len__(self) -> int:
        return len(self._items)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._items

    def get(self, key: Hashable) -> V | None:
        item = self._items.get(key)
        if item is None:
            self.misses += 1
            return None
        self.hits += 1
        self._items.move_to_end(key)
        return item[0]

    def put(self, key: Hashable, value: V, nbytes: int | None = None) -> V:
        size = nbytes_of(value) if nbytes is None else int(nbytes)
        self.pop(key)
        if size > self.max_bytes:
            return value
        while self._items and self.nbytes + size > self.max_bytes:
            _, (_, old) = self._items.popitem(last=False)
            self.nbytes -= old
        self._items[key] = (value, size)
        self.nbytes += size
        return value

    def get_or_make(self, key: Hashable, make: Callable[[], V]) -> V:
        """The value of ``key``, made by ``make()`` (and kept) when absent."""
        value = self.get(key)
        return self.put(key, make()) if value is None else value

    def pop(self, key: Hashable) -> None:
        item = self._items.pop(key, None)
        if item is not None:
            self.nbytes -= item[1]

    def clear(self) -> None:
        self._items.clear()
        self.nbytes = 0

    def report(self) -> dict[str, int]:
        """``{"bytes", "max_bytes", "entries", "hits", "misses"}``."""
        return {"bytes": self.nbytes, "max_bytes": self.max_bytes, "entries": len(self._items),
                "hits": self.hits, "misses": self.misses}
