"""A read-only mapping that pickles and deep-copies.

``types.MappingProxyType`` is read-only but cannot be pickled, so a frozen object holding
one (``VehicleParams.provenance``, ``SimulationResult.metadata``) could be neither sent to
a worker process nor ``copy.deepcopy``-ed. :class:`FrozenMapping` keeps a private dict
copy, exposes only the read side of :class:`collections.abc.Mapping` and pickles as
``FrozenMapping(dict(...))``.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

__all__ = ["FrozenMapping"]


class FrozenMapping(Mapping):
    """Read-only view of a private copy of ``data`` (keys in insertion order).

    Equal to any mapping with the same items (``Mapping.__eq__``); item assignment,
    deletion and attribute assignment raise TypeError / AttributeError as for
    ``MappingProxyType``.

    Examples
    --------
    >>> import pickle
    >>> m = FrozenMapping({"a": 1})
    >>> pickle.loads(pickle.dumps(m)) == {"a": 1}
    True
    """

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[Any, Any] | None = None) -> None:
        object.__setattr__(self, "_data", dict(data or {}))

    def __getitem__(self, key: Any) -> Any:
        return self._data[key]

    def __iter__(self) -> Iterator[Any]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __contains__(self, key: object) -> bool:
        return key in self._data

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __reduce__(self):
        return (type(self), (dict(self._data),))

    def __or__(self, other: Mapping[Any, Any]) -> dict:
        return {**self._data, **other}

    def copy(self) -> dict:
        """A plain mutable ``dict`` of the items (as ``MappingProxyType.copy``)."""
        return dict(self._data)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._data!r})"
