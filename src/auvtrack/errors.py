"""Exception types raised by auvtrack.

Every error raised for bad user input derives from :class:`AuvtrackError` and names the
offending field, the value received and what was expected, so that a scenario author
can fix the file without reading a traceback.
"""

from __future__ import annotations

import numbers
import sys

__all__ = [
    "AuvtrackError",
    "ConfigError",
    "ParameterError",
    "DimensionError",
    "GainError",
    "StabilityError",
    "SimulationError",
    "ResultFileError",
    "InputFileError",
    "NotCompiledError",
    "ArgumentTypeError",
]


class AuvtrackError(Exception):
    """Base class of every exception auvtrack raises on purpose."""


class ConfigError(AuvtrackError, ValueError):
    """A scenario or vehicle file is malformed (unknown key, wrong type, bad value)."""


class ParameterError(ConfigError):
    """A physical parameter is invalid (NaN, wrong sign, not positive definite)."""


class DimensionError(ParameterError):
    """An array has the wrong shape."""


class GainError(ParameterError):
    """Controller gains violate the theory's assumptions (e.g. equal k_i in K)."""


class StabilityError(ConfigError):
    """A step size is too large for the integrator or the sampled closed loop."""


class SimulationError(AuvtrackError, RuntimeError):
    """A simulation could not be completed (e.g. the state diverged to NaN)."""


class ResultFileError(AuvtrackError, OSError):
    """A results file cannot be written or read back."""


class NotCompiledError(AuvtrackError, NotImplementedError):
    """A component the compiled loop (``auvtrack.kernels``) does not cover.

    Not an unfinished feature: the numpy reference loop runs every component, and
    ``kernel_supports`` / ``run_scenario_compiled(fallback=True)`` catch this error to fall
    back to it; the message names the component and what is compiled.
    """


class InputFileError(ConfigError, OSError):
    """An input file (scenario, vehicle, CSV track, depth profile) is missing, is not a
    regular file, cannot be read, is too large or is not UTF-8 text (CLI exit code 4).

    Also a :class:`ConfigError` (the type these errors had before, so existing handlers
    still catch them) and an :class:`OSError`."""


class ArgumentTypeError(ConfigError, TypeError):
    """A library call got an argument of the wrong type (``simulate(None, ...)``): a
    :class:`ConfigError` for auvtrack's callers and exit codes, and a :class:`TypeError`
    as Python callers expect."""


def int_digits(value: int) -> int:
    """The number of decimal digits of the integer ``value``: exact up to Python's limit on
    int-to-str conversion (4300 digits), within one beyond it (``len(str(10**5000))`` raises)."""
    n = abs(int(value))
    if n.bit_length() <= 14_000:  # 14000 bits < 4300 digits
        return len(str(n))
    return int(n.bit_length() * 0.30102999566398120) + 1


def describe(value: object, limit: int = 120) -> str:
    """Short printable form of a value for error messages; never raises.

    ``repr`` itself fails for an integer of more than 4300 digits (ValueError), a list
    nested about 1000 deep (RecursionError) and an object whose ``__repr__`` raises: such
    values are described by their type and size instead, so that the refusal that calls
    this still comes out (fourteenth fuzz run). Long lists and tuples are shown by their
    first items and their length."""
    if type(value) in (list, tuple) and len(value) > 32:  # 10**6 floats: no 20 MB repr
        head = describe(value[:4], limit)
        return f"{head[:-1]}, ...{head[-1]} ({len(value)} items)"
    try:
        text = repr(value)
    except RecursionError:
        text = f"<{type(value).__name__} nested too deep to print>"
    except ValueError:
        if isinstance(value, numbers.Integral):  # past sys.get_int_max_str_digits()
            text = f"<{'-' if value < 0 else ''}integer of about {int_digits(value)} digits>"
        elif isinstance(value, (list, tuple)):  # [10**5000, 0, 0]: item by item
            items = ", ".join(describe(x, limit) for x in value)
            text = f"[{items}]" if isinstance(value, list) else f"({items})"
        else:
            text = f"<{type(value).__name__} object>"
    except Exception:  # a user __repr__ that raises
        text = f"<{type(value).__name__} object>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def apart(value: float, limit: float, digits: int = 3) -> tuple[str, str]:
    """``value`` and the ``limit`` it broke as two strings of ``digits`` significant digits,
    or as many more as they need to read differently: a refused value never prints as its
    limit (B/W = 0.0999999999 had read "B/W = 0.1; expected 0.1 to 10").

    ``value`` and ``limit`` are real numbers (floats, or integers within the float range),
    ``digits`` an integer in [1, 17]."""
    for name, x in (("value", value), ("limit", limit)):
        if (isinstance(x, bool) or not isinstance(x, numbers.Real)
                or (isinstance(x, numbers.Integral) and abs(x) > sys.float_info.max)):  # 10**400: OverflowError
            raise ArgumentTypeError(f"apart: {name}: expected a real number (float), got {describe(x)}")
    if isinstance(digits, bool) or not isinstance(digits, numbers.Integral) or not 1 <= digits <= 17:
        raise ArgumentTypeError(f"apart: digits: expected an integer in [1, 17], got {describe(digits)}")
    try:
        value, limit, digits = float(value), float(limit), int(digits)  # a Fraction has no :g format
    except OverflowError:
        raise ArgumentTypeError(f"apart: expected real numbers within the float range, got {describe(value)} and "
                                f"{describe(limit)}") from None
    for d in range(digits, 18):
        a, b = _digits(value, d), _digits(limit, d)
        if float(a) != float(b):  # as numbers: "1e+03" and "1000" had been told apart (1000.5 against 1000)
            return a, b
    return repr(float(value)), repr(float(limit))


def _digits(x: float, d: int) -> str:
    """``x`` to ``d`` significant digits, as ``:g`` writes it when that is the same number
    (1000, not 1e+03), and ``:g``'s exact form whatever ``d`` (1025, not 1.02e+03)."""
    s, plain = f"{x:.{d}g}", f"{x:g}"
    return plain if float(plain) in (float(s), float(x)) else s
