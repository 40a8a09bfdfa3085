"""Readable ids for new instances: ``<label>#<n>``, numbered per label after every number used."""

from __future__ import annotations

from collections.abc import Container


class InstanceIds:
    """Hands out instance ids ``<prefix>#<n>``; the prefix is the label with spaces and ``:``
    turned into ``_``, ``n`` one more than the highest number seen for that prefix.

    Examples
    --------
    >>> ids = InstanceIds(); ids.reserve("office_chair#7")
    >>> ids.new("office chair", taken={"office_chair#8"})
    'office_chair#9'
    """

    def __init__(self) -> None:
        self._numbers: dict[str, int] = {}

    def reserve(self, oid: str) -> None:
        """Number no new id at or below ``oid``'s number, if it has one."""
        prefix, _, number = oid.rpartition("#")
        if prefix and number.isdigit():
            self._numbers[prefix] = max(self._numbers.get(prefix, 0), int(number))

    def new(self, label: str, taken: Container[str]) -> str:
        """A new id for an instance of ``label``, not in ``taken``."""
        prefix = "_".join(label.replace(":", "_").split())
        k = self._numbers.get(prefix, 0) + 1
        while f"{prefix}#{k}" in taken:
            k += 1
        self._numbers[prefix] = k
        return f"{prefix}#{k}"
