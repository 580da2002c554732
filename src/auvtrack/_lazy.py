"""Names of a package imported on first use (PEP 562), the one copy for ``auvtrack``,
``auvtrack.io`` and ``auvtrack.kernels``: ``import auvtrack.cli`` then loads no numpy."""

from __future__ import annotations

import importlib
from typing import Callable


def lazy_names(package: str, table: dict[str, str], namespace: dict,
               check: Callable[[str], None] | None = None) -> tuple[Callable, Callable]:
    """``(__getattr__, __dir__)`` for ``package``: ``table`` maps a name to the submodule
    (relative, without the dot) that defines it; the value is stored in ``namespace`` (the
    package's globals) on first use. ``check(name)`` runs before the import (it may
    raise, e.g. ImportError when numba is missing)."""

    def __getattr__(name: str):
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        if check is not None:
            check(name)
        value = getattr(importlib.import_module(f".{module}", package), name)
        namespace[name] = value  # once: later lookups are ordinary attribute reads
        return value

    def __dir__():
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
