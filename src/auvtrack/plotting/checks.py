"""Entry checks of the public figure functions: the run(s) drawn, the title and the
frame counts, checked before matplotlib is imported, so that ``None`` or a wrong object
gives a :class:`~auvtrack.errors.ConfigError` naming the argument instead of an
AttributeError deep inside a drawing call."""

from __future__ import annotations

import numbers
from typing import Any, Mapping

from ..errors import ArgumentTypeError, ConfigError, ParameterError, describe
from ..validation import as_int

__all__ = ["check_result", "check_results", "check_title", "positive_int", "check_dpi", "MAX_FPS", "MAX_DPI", "MIN_DPI"]

#: the largest frame rate of an animation: a GIF frame lasts int(1000 / fps) ms, 0 beyond it
MAX_FPS = 1000

MAX_DPI = 1000
MIN_DPI = 10
"""The coarsest [dots per inch]: below ~6 dpi FreeType refuses the labels' size ("invalid ppem
value", a write error at dpi 1-5 in the ninth fuzz run); 10 dpi is a 70x60 pixel thumbnail."""
"""The finest figure or animation [dots per inch]: a frame of the default 7x6 in at 1000 dpi is
42 megapixels, a 12x8 in figure 96 (10**400 had overflowed inside matplotlib, 1e5 ran out of memory)."""


def check_result(name: str, value: Any):
    """``value`` if it is a :class:`~auvtrack.sim.SimulationResult`, else ConfigError naming ``name``."""
    from ..sim.result import SimulationResult

    if not isinstance(value, SimulationResult):
        raise ConfigError(f"{name}: expected a SimulationResult, got {describe(value)}")
    return value


def check_results(name: str, value: Any) -> Mapping[str, Any]:
    """``value`` if it is a non-empty mapping of str labels to SimulationResult objects."""
    if not isinstance(value, Mapping):
        raise ConfigError(f"{name}: expected a mapping of labels to SimulationResult objects, got {describe(value)}")
    if not value:
        raise ConfigError(f"{name}: expected at least one result")
    for label, res in value.items():
        if not isinstance(label, str):
            raise ConfigError(f"{name}: expected str labels, got {describe(label)}")
        check_result(f"{name}[{label!r}]", res)
    return value


def check_title(title: Any, name: str = "title") -> str | None:
    """``title`` if it is None or a str."""
    if title is not None and not isinstance(title, str):
        raise ConfigError(f"{name}: expected a string or None, got {describe(title)}")
    return title


def positive_int(name: str, value: Any, *, optional: bool = False) -> int | None:
    """A positive int (None allowed with ``optional``)."""
    if optional and value is None:
        return None
    return as_int(name, value, minimum=1)


def check_dpi(value: Any) -> int:
    """``value`` as an int if it is an integer number of dots per inch from
    :data:`MIN_DPI` to :data:`MAX_DPI` (not a bool): else ArgumentTypeError (not an integer) or ParameterError
    (out of range) naming ``dpi``, before anything is drawn or written."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ArgumentTypeError(f"dpi: expected an integer number of dots per inch, got {describe(value)}")
    if not MIN_DPI <= value <= MAX_DPI:
        raise ParameterError(f"dpi: expected {MIN_DPI} to {MAX_DPI} dots per inch, got {describe(value)}")
    return int(value)
