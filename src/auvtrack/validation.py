"""Input checks shared by the whole package: the one copy of "a finite positive number",
"3 finite numbers", "a rotation matrix".

Every check raises :class:`~auvtrack.errors.ConfigError` (or a subclass) with a message
``"<field>: expected <what>, got <value>"``, and returns a clean float or a read-only
float array so that the frozen dataclasses stay immutable.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import ArgumentTypeError, ConfigError, DimensionError, ParameterError, describe
from .geometry import is_rotation, project_so3
from .geometry.so3 import MAX_LAZY_ITEMS, _has_bool, _is_text, _too_long
from .conventions import NOT_NUMBERS

__all__ = ["as_float", "as_vector", "as_rotation", "as_seed", "spd_matrix", "readonly", "check_time", "set_field",
           "real_array", "as_bool", "as_int", "as_text", "as_series", "shaped_array", "as_callback", "is_iterable", "take_items", "MAX_ITEMS"]


#: most items a list argument is read to: an endless iterator (``itertools.count()``) had filled
#: the memory, and ``list()`` in C does not stop for Ctrl-C (sixteenth fuzz run)
MAX_ITEMS = 1_000_000


def take_items(name: str, value: Any, limit: int = MAX_ITEMS) -> list:
    """The items of the iterable ``value`` as a list, reading at most ``limit + 1`` of them:
    more is a ConfigError naming ``name``. A value that is not iterable raises TypeError, for
    the caller's own message."""
    items = list(itertools.islice(value, limit + 1))
    if len(items) > limit:
        raise ConfigError(f"{name}: expected at most {limit} items, got more (an endless iterator?)")
    return items


def is_iterable(value: Any, *, sized: bool = False) -> bool:
    """True if ``value`` can be iterated (and, with ``sized``, has a length), strings and
    bytes excepted. Asks ``iter()`` (and ``len()``) themselves: a 0-d array and the class
    ``dict`` have ``__iter__`` attributes and refuse both (fourteenth fuzz run). Making an
    iterator consumes nothing, generators included."""
    if isinstance(value, (str, bytes)):
        return False
    try:
        iter(value)
        if sized:
            len(value)
    except TypeError:
        return False
    return True


def real_array(value: Any) -> NDArray[np.float64]:
    """``value`` as a new float array, only from real numbers: numpy would also turn
    ``"1"``, ``True`` and ``1+0j`` into floats (silently dropping an imaginary part).
    Raises TypeError (which the callers turn into their ConfigError naming the field)
    for strings, bytes, booleans, complex numbers, objects and ragged nesting."""
    if isinstance(value, (bool, np.bool_)) or _is_text(value):
        raise TypeError(f"not a number: {type(value).__name__}")
    if isinstance(value, np.ma.MaskedArray) and np.ma.getmaskarray(value).any():  # asarray uses hidden values
        raise TypeError("a masked array with masked entries")
    if _too_long(value):
        raise TypeError(f"a sequence of more than {MAX_LAZY_ITEMS} items")
    try:
        a = np.asarray(value)
    except (ValueError, OverflowError, MemoryError) as exc:  # ragged nesting; int beyond int64; range(10**18)
        raise TypeError(str(exc) or type(exc).__name__) from None
    if a.dtype.kind not in "iuf":
        raise TypeError(f"not real numbers (dtype {a.dtype})")
    if a.dtype.kind in "iu" and isinstance(value, (list, tuple)) and _has_bool(value):
        raise TypeError("not real numbers (a boolean among them)")  # numpy makes [True, 0, 0] ints
    with np.errstate(over="raise"):
        try:
            return np.array(a, dtype=float)
        except FloatingPointError:
            raise TypeError("an integer beyond the float range") from None


def _bad_option(fn: str, name: str, option: str, value: Any, what: str):
    """The ArgumentTypeError of a helper called with a malformed option (a programming
    error of the caller, not a bad value of ``name``)."""
    raise ArgumentTypeError(f"validation.{fn}({describe(name)}): {option}: expected {what}, got {describe(value)}")


def _flag(fn: str, name: str, option: str, value: Any) -> bool:
    """An option flag: True or False (numpy's too); the slow path of the identity tests."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    _bad_option(fn, name, option, value, "True or False")


def _count_option(fn: str, name: str, option: str, value: Any, *, optional: bool = False) -> int | None:
    """An integer option (None too when ``optional``); the slow path of ``type(v) is int``."""
    if value is None and optional:
        return None
    if isinstance(value, (int, np.integer)) and not isinstance(value, NOT_NUMBERS):
        return int(value)
    _bad_option(fn, name, option, value, "an integer or None" if optional else "an integer")


def _bound_option(fn: str, name: str, option: str, value: Any) -> None:
    """A time bound of :func:`check_time` that would not compare: the error path only."""
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        return
    if isinstance(value, NOT_NUMBERS) or not isinstance(value, (int, float, np.integer, np.floating)):
        _bad_option(fn, name, option, value, "a real number (a time in s)")


def shaped_array(name: str, value: Any, shape: tuple[int, ...], *, finite: bool = False) -> NDArray[np.float64]:
    """``value`` as a float array of ``shape`` from real numbers (ConfigError /
    DimensionError / ParameterError naming ``name``); a float ndarray of that shape is
    returned as it is (a per-step path: no copy). ``finite=False`` lets NaN through (a
    diverging run is detected by the loop)."""
    if type(value) is np.ndarray and value.shape == shape and value.dtype.kind == "f":
        a = value
    else:
        if type(shape) is not tuple or not all(type(n) is int and n >= 0 for n in shape):
            _bad_option("shaped_array", name, "shape", shape, "a tuple of non-negative integers")
        try:
            a = real_array(value)
        except TypeError:
            raise ConfigError(f"{name}: expected real numbers of shape {shape}, got {describe(value)}") from None
        if a.shape != shape:
            raise DimensionError(f"{name}: expected shape {shape}, got {describe(value)} of shape {a.shape}")
    if finite is not False and finite is not True:
        finite = _flag("shaped_array", name, "finite", finite)
    if finite and not np.all(np.isfinite(a)):
        raise ParameterError(f"{name}: expected finite numbers, got {describe(a.tolist())}")
    return a


def set_field(obj: object, name: str, value: Any) -> None:
    """Assign to a field of a frozen dataclass inside ``__post_init__``."""
    object.__setattr__(obj, name, value)


def readonly(a: Any) -> NDArray[np.float64]:
    """A float copy of ``a`` (real numbers) with the write flag cleared."""
    try:
        arr = np.array(a, dtype=float)
    except (TypeError, ValueError, OverflowError):  # complex, text, an int beyond float (10**400)
        raise ArgumentTypeError(f"validation.readonly: expected real numbers, got {describe(a)}") from None
    arr.setflags(write=False)
    return arr


def as_float(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
             nonzero: bool = False) -> float:
    """A finite float, optionally positive / non-negative / non-zero (flags: True or
    False, else an ArgumentTypeError naming the flag)."""
    if positive is not False and positive is not True:  # identity tests: the value path stays fast
        positive = _flag("as_float", name, "positive", positive)
    if nonnegative is not False and nonnegative is not True:
        nonnegative = _flag("as_float", name, "nonnegative", nonnegative)
    if nonzero is not False and nonzero is not True:
        nonzero = _flag("as_float", name, "nonzero", nonzero)
    if positive:
        what = "a positive finite number"
    elif nonnegative:
        what = "a non-negative finite number"
    elif nonzero:
        what = "a non-zero finite number"
    else:
        what = "a finite number"
    try:
        # "1.0" and True are not numbers here; float(np.complex128(1+5j)) drops the 5j with a warning
        if isinstance(value, (*NOT_NUMBERS, complex, np.complexfloating)) or _is_text(value):
            raise TypeError
        if isinstance(value, np.ndarray) and value.dtype.kind not in "iuf":  # a 0-d object array
            raise TypeError
        x = float(value)
    except OverflowError:  # float(10**400)
        raise ParameterError(f"{name}: expected {what}, got an integer beyond the float range") from None
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected {what}, got {describe(value)}") from None
    if (not math.isfinite(x) or (positive and x <= 0.0) or (nonnegative and x < 0.0)
            or (nonzero and x == 0.0)):
        raise ParameterError(f"{name}: expected {what}, got {describe(value)}")
    return x


def as_vector(name: str, value: Any, size: int = 3, *, unit: bool = False) -> NDArray[np.float64]:
    """A finite read-only vector of length ``size``; with ``unit=True`` it is normalised
    (a zero vector is rejected)."""
    if type(size) is not int or size < 0:
        size = _count_option("as_vector", name, "size", size)
        if size < 0:
            _bad_option("as_vector", name, "size", size, "an integer >= 0")
    if unit is not False and unit is not True:
        unit = _flag("as_vector", name, "unit", unit)
    try:
        arr = real_array(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected {size} finite numbers, got {describe(value)}") from None
    if arr.shape != (size,):
        raise DimensionError(f"{name}: expected shape ({size},), got {describe(value)} of shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}: expected {size} finite numbers, got {describe(arr.tolist())}")
    if unit:
        with np.errstate(over="ignore"):
            n = float(np.linalg.norm(arr))
        if n < 1e-12:
            raise ParameterError(f"{name}: expected a non-zero direction vector, got {describe(arr.tolist())}")
        if n == math.inf:  # a finite vector whose norm overflows ([1e308, 1e308, 0] had become a zero axis)
            arr = arr / float(np.max(np.abs(arr)))
            n = float(np.linalg.norm(arr))
        arr = arr / n
    return readonly(arr)


def as_rotation(name: str, value: Any) -> NDArray[np.float64]:
    """A rotation matrix (orthogonal to 1e-6, det +1), re-projected onto SO(3) so that
    it is a rotation to rounding; read-only."""
    try:
        R = real_array(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected a 3x3 rotation matrix, got {describe(value)}") from None
    if R.shape != (3, 3):
        raise DimensionError(f"{name}: expected a 3x3 rotation matrix, got shape {R.shape}")
    if not is_rotation(R, atol=1e-6):
        raise ConfigError(
            f"{name}: expected a 3x3 rotation matrix (R^T R = I, det R = +1), got {describe(R.tolist())}"
        )
    return readonly(project_so3(R))


def exact_text(b: float) -> str:
    """A bound as ``:g`` writes it when that is exact, else every digit (a span ending at
    0.19999999999999998 had read "[0, 0.2] s, got 0.2")."""
    b = float(b)
    short = f"{b:g}"
    return short if float(short) == b else repr(b)


def check_time(name: str, t: float, t_min: float, t_max: float) -> float:
    """``t`` as a float, rejecting values outside ``[t_min, t_max]`` (or non-finite)."""
    x = as_float(name, t) if not isinstance(t, float) else t  # "1" and True are no times
    try:  # zero cost unless the bounds do not compare (None, "0", an array): no check on the value path
        if t_min <= x <= t_max:  # also rejects NaN
            return x
    except (TypeError, ValueError):
        pass
    _bound_option("check_time", name, "t_min", t_min)
    _bound_option("check_time", name, "t_max", t_max)
    lo, hi = (exact_text(b) if isinstance(b, float) else describe(b) for b in (t_min, t_max))  # 10**400 has no :g
    raise ConfigError(f"{name}: expected a time in [{lo}, {hi}] s, got {describe(t)}")


#: seeds lie below 2**128, the size of ``numpy.random.SeedSequence().entropy`` (a seed of 5001
#: digits had been taken, and the repr of the object holding it then raised ValueError)
SEED_LIMIT = 2**128


def as_seed(name: str, value: Any) -> int:
    """A non-negative integer seed below :data:`SEED_LIMIT` for ``numpy.random.SeedSequence``."""
    if (isinstance(value, NOT_NUMBERS) or not isinstance(value, (int, np.integer)) or value < 0
            or value >= SEED_LIMIT):
        raise ConfigError(f"{name}: expected a non-negative integer below 2**128, got {describe(value)}")
    return int(value)


def as_bool(name: str, value: Any) -> bool:
    """A boolean flag: only ``True``/``False`` (numpy's too); ``"no"`` and ``0`` are
    not flags (``bool("no")`` is True)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigError(f"{name}: expected true or false, got {describe(value)}")
    return bool(value)


def as_int(name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """An integer (not a bool, not a float such as 2.0) within ``[minimum, maximum]``."""
    lo = "" if minimum is None else f" >= {minimum}"
    hi = "" if maximum is None else f"{' and' if lo else ''} <= {maximum}"
    what = f"an integer{lo}{hi}"
    if minimum is not None and type(minimum) is not int:
        minimum = _count_option("as_int", name, "minimum", minimum, optional=True)
    if maximum is not None and type(maximum) is not int:
        maximum = _count_option("as_int", name, "maximum", maximum, optional=True)
    if isinstance(value, NOT_NUMBERS) or not isinstance(value, (int, np.integer)):
        raise ConfigError(f"{name}: expected {what}, got {describe(value)}")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise ConfigError(f"{name}: expected {what}, got {describe(value)}")
    return int(value)


def as_text(name: str, value: Any, *, nonempty: bool = True) -> str:
    """A string (optionally non-empty after stripping blanks)."""
    if nonempty is not True and nonempty is not False:
        nonempty = _flag("as_text", name, "nonempty", nonempty)
    if not isinstance(value, str) or (nonempty and not value.strip()):
        what = "a non-empty string" if nonempty else "a string"
        raise ConfigError(f"{name}: expected {what}, got {describe(value)}")
    return value


def as_series(name: str, value: Any, *, min_length: int = 1, increasing: bool = False) -> NDArray[np.float64]:
    """A read-only 1-D array of finite real numbers of any length >= ``min_length``;
    with ``increasing=True`` strictly increasing (sample times)."""
    if type(min_length) is not int:
        min_length = _count_option("as_series", name, "min_length", min_length)
    if increasing is not False and increasing is not True:
        increasing = _flag("as_series", name, "increasing", increasing)
    what = f"a list of at least {min_length} finite numbers"
    if increasing:
        what += " in strictly increasing order"
    try:
        a = real_array(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected {what}, got {describe(value)}") from None
    if a.ndim != 1 or a.size < min_length:
        raise DimensionError(f"{name}: expected {what}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name}: expected {what}, got non-finite values")
    if increasing and a.size > 1 and not np.all(np.diff(a) > 0):
        k = int(np.argmax(~(np.diff(a) > 0)))
        raise ParameterError(f"{name}: expected {what}, got {describe(float(a[k]))} then {describe(float(a[k + 1]))} at index {k + 1}")
    return readonly(a)


def spd_matrix(name: str, value: Any, *, semi: bool = False, error: type = ParameterError) -> NDArray[np.float64]:
    """A read-only symmetric positive (semi-)definite 3x3 matrix from a scalar (times I),
    3 diagonal entries or a 3x3 nested list; raises ``error`` (a ParameterError subclass)
    or DimensionError naming ``name`` otherwise."""
    if semi is not True and semi is not False:
        semi = _flag("spd_matrix", name, "semi", semi)
    try:
        a = real_array(value)
    except (TypeError, ValueError):
        raise error(f"{name}: expected a number, 3 numbers or a 3x3 matrix, got {describe(value)}") from None
    if a.shape == () and not np.isfinite(a):  # inf * I would warn on inf * 0 before the refusal
        raise error(f"{name}: expected finite numbers, got {describe(value)}")
    if a.shape == ():
        a = a * np.eye(3)
    elif a.shape == (3,):
        a = np.diag(a)
    if a.shape != (3, 3):
        raise DimensionError(f"{name}: expected a number, 3 diagonal entries or a 3x3 matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise error(f"{name}: expected finite numbers, got {describe(a.tolist())}")
    if not np.allclose(a, a.T, rtol=0, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise error(f"{name}: expected a symmetric matrix, got {describe(a.tolist())}")
    eig = np.linalg.eigvalsh(a)
    if (semi and eig.min() < 0) or (not semi and eig.min() <= 0):
        what = "positive semi-definite" if semi else "positive definite"
        raise error(f"{name}: expected a {what} matrix, got eigenvalues {np.round(eig, 12).tolist()}")
    return readonly(a)


def as_callback(name: str, value: Any, signature: str):
    """``value`` if it is None or a callable object that is not a class (``int`` is
    callable, and calling it with a progress fraction "works"), else ArgumentTypeError
    naming ``name`` and the expected ``signature`` (e.g. ``"progress(fraction)"``)."""
    if value is None:
        return None
    if isinstance(value, type):
        raise ArgumentTypeError(f"{name}: expected a callable {signature} or None, got the class {value.__name__}")
    if not callable(value):
        raise ArgumentTypeError(f"{name}: expected a callable {signature} or None, got {describe(value)}")
    return value
