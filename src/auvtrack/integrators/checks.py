"""Entry checks of the integrators: each bad argument is an auvtrack error naming the
function, the argument, the value and what was expected (issue 7: no bare exception, no
hang). Values that pass are returned unchanged in number (a rotation is not re-projected,
so results stay bit for bit)."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, DimensionError, ParameterError, describe
from ..validation import as_float, as_int, real_array
from ..conventions import NOT_NUMBERS

__all__ = ["MAX_FIXED_STEPS", "ROTATION_TOL", "check_field", "checked_field", "check_real", "check_steps", "check_rotation",
           "check_state_vector"]

#: steps of one ``integrate_fixed`` call at most: 1e7 numpy RKMK4 steps are already minutes
MAX_FIXED_STEPS = 10_000_000

#: how far from SO(3) a given rotation may be (max |R^T R - I| and |det R - 1|); the
#: tolerance of :func:`auvtrack.validation.as_rotation`
ROTATION_TOL = 1e-6


def check_field(fn: str, field: Any) -> None:
    """``field(t, R, z) -> (omega, dz)`` must be callable (a class is not a field)."""
    if isinstance(field, type) or not callable(field):
        raise ArgumentTypeError(f"{fn}: field: expected a vector field field(t, R, z) -> (omega, dz), "
                                f"got {describe(field)}")


def checked_field(fn: str, field: Any, n: int):
    """``field`` wrapped so that each of its returns is checked: a pair ``(omega (3,), dz (n,))``
    of real numbers, else an ArgumentTypeError / DimensionError naming ``fn``'s ``field`` (a
    field returning None or strings had raised a bare TypeError inside a step)."""
    def checked(t, R, z):
        out = field(t, R, z)
        try:
            om, dz = out
            om, dz = real_array(om), real_array(dz)
        except (TypeError, ValueError):
            raise ArgumentTypeError(f"{fn}: field: expected (omega (3,), dz ({n},)), real numbers, from "
                                    f"field(t, R, z), got {describe(out)}") from None
        if om.shape != (3,) or dz.shape != (n,):
            raise DimensionError(f"{fn}: field: expected (omega (3,), dz ({n},)) from field(t, R, z), got shapes "
                                 f"{om.shape} and {dz.shape}")
        return om, dz
    return checked


def check_real(fn: str, name: str, value: Any, *, positive: bool = False, nonzero: bool = False) -> float:
    """A finite (optionally positive or non-zero) real number: a string, a bool or an
    object is an ArgumentTypeError, NaN, inf, 10**400 or a value out of range a
    ParameterError."""
    if type(value) is float and math.isfinite(value) and (value > 0.0 or not positive) and (value or not nonzero):
        return value  # the per-step path
    if isinstance(value, NOT_NUMBERS) or not (
            isinstance(value, numbers.Real) or (isinstance(value, np.ndarray) and value.ndim == 0
                                                and value.dtype.kind in "iuf")):
        what = "a positive finite number" if positive else "a non-zero finite number" if nonzero else "a finite number"
        raise ArgumentTypeError(f"{fn}: {name}: expected {what}, got {describe(value)}")
    return as_float(f"{fn}: {name}", value, positive=positive, nonzero=nonzero)


def check_steps(fn: str, n_steps: Any, *, name: str = "n_steps", maximum: int = MAX_FIXED_STEPS) -> int:
    """A count in ``[0, maximum]`` (an int, not 2.0 or True)."""
    if isinstance(n_steps, NOT_NUMBERS) or not isinstance(n_steps, numbers.Integral):
        raise ArgumentTypeError(f"{fn}: {name}: expected an integer >= 0 and <= {maximum}, got {describe(n_steps)}")
    return as_int(f"{fn}: {name}", n_steps, minimum=0, maximum=maximum)


def check_rotation(fn: str, name: str, R: Any) -> NDArray[np.float64]:
    """``R`` as a (3, 3) float array that is a rotation to :data:`ROTATION_TOL`; a float
    ndarray is returned as it is (no copy, no re-projection: the numbers stay exact)."""
    if not (type(R) is np.ndarray and R.shape == (3, 3) and R.dtype == np.float64):
        try:
            R = real_array(R)
        except TypeError:
            raise ArgumentTypeError(f"{fn}: {name}: expected a 3x3 rotation matrix, got {describe(R)}") from None
        if R.shape != (3, 3):
            raise DimensionError(f"{fn}: {name}: expected a 3x3 rotation matrix, got shape {R.shape}")
    if not _is_rotation(R):
        raise ParameterError(f"{fn}: {name}: expected a 3x3 rotation matrix (R^T R = I and det R = +1 to "
                             f"{ROTATION_TOL:g}), got {describe(R.tolist())}")
    return R


def _is_rotation(R: NDArray[np.float64]) -> bool:
    """``geometry.is_rotation(R, ROTATION_TOL)`` for one (3, 3) float array in plain
    floats (4 us instead of 15: rkmk4_step checks it at every call): every entry finite,
    max |R^T R - I| and |det R - 1| within the tolerance."""
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    if not math.isfinite(a + b + c + d + e + f + g + h + i):  # NaN or inf anywhere
        return False
    err = max(abs(a * a + d * d + g * g - 1.0), abs(b * b + e * e + h * h - 1.0), abs(c * c + f * f + i * i - 1.0),
              abs(a * b + d * e + g * h), abs(a * c + d * f + g * i), abs(b * c + e * f + h * i))
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    return err <= ROTATION_TOL and abs(det - 1.0) <= ROTATION_TOL


def check_state_vector(fn: str, name: str, z: Any) -> NDArray[np.float64]:
    """``z`` as a 1-D float array of finite numbers (any length, 0 included); a float
    ndarray is returned as it is."""
    if not (type(z) is np.ndarray and z.ndim == 1 and z.dtype == np.float64):
        try:
            z = real_array(z)
        except TypeError:
            raise ArgumentTypeError(f"{fn}: {name}: expected a 1-D array of finite numbers, "
                                    f"got {describe(z)}") from None
        if z.ndim != 1:
            raise DimensionError(f"{fn}: {name}: expected a 1-D array of finite numbers, got shape {z.shape}")
    if not np.isfinite(z).all():
        raise ParameterError(f"{fn}: {name}: expected finite numbers, got {describe(z.tolist())}")
    return z
