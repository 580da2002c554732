"""Argument checks of the control layer's public functions and of the Controller protocol.

The law's helpers (:func:`~auvtrack.control.tracking_errors`, :func:`~auvtrack.control.geometric_control`,
the controllers' ``demand``/``derivative``, ...) run once per control step or integrator
stage, so every check here has a fast path: a float ``numpy.ndarray`` of the right shape
(what the simulation loop passes) is accepted after a type and shape test, without a copy.
Anything else goes through :func:`auvtrack.validation.shaped_array`, which converts real
numbers and raises an :class:`~auvtrack.errors.AuvtrackError` naming ``owner: argument``,
the value and the expected shape. NaN passes (a diverging run is detected by the loop).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, DimensionError, ParameterError, describe
from ..models.params import VehicleParams
from ..trajectories.base import MAX_TIME, ReferenceSample
from ..validation import as_float, real_array, shaped_array
from .errors import TrackingErrors
from ..conventions import NOT_NUMBERS

__all__ = ["array", "time", "measurement", "reference", "params", "errors", "compensation",
           "controller_state", "check_protocol_call", "compensator_call", "check_rate_args", "spectral_radius",
           "check_flag", "MEAS_FIELDS"]

_ND = np.ndarray
_S3, _S33 = (3,), (3, 3)
#: The measurement ``meas`` of the Controller protocol: ``(p_n, R_nb, nu_b, omega_b)``.
MEAS_FIELDS = (("p_n", _S3), ("R_nb", _S33), ("nu_b", _S3), ("omega_b", _S3))
_REF_FIELDS = (("p_n", _S3), ("R_nr", _S33), ("nu_r0", _S3), ("omega_r", _S3), ("dnu_r0", _S3), ("domega_r", _S3))
_ERR_FIELDS = (("x", _S3), ("Q", _S33), ("v", _S3), ("w", _S3), ("nu_r", _S3), ("dnu_r", _S3))


def _float_arrays(items) -> bool:
    """The six items of a ReferenceSample or TrackingErrors, ``(3,), (3, 3), (3,) x 4``,
    all float ndarrays of those shapes (the loop's case; written out: a loop over the
    items costs three times as much, and this runs every control period)."""
    a, M, b, c, d, e = items
    return (type(a) is _ND and a.shape == _S3 and a.dtype.kind == "f" and type(M) is _ND and M.shape == _S33
            and M.dtype.kind == "f" and type(b) is _ND and b.shape == _S3 and b.dtype.kind == "f"
            and type(c) is _ND and c.shape == _S3 and c.dtype.kind == "f" and type(d) is _ND
            and d.shape == _S3 and d.dtype.kind == "f" and type(e) is _ND and e.shape == _S3
            and e.dtype.kind == "f")


def array(owner: str, name: str, value: Any, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """``value`` as a float array of ``shape``; the loop's float ndarray as it is."""
    if type(value) is _ND and value.shape == shape and value.dtype.kind == "f":
        return value
    return shaped_array(f"{owner}: {name}", value, shape)


def time(owner: str, t: Any) -> float:
    """A real time [s] with ``|t| <= MAX_TIME`` (1e12 s); NaN and inf are refused."""
    if type(t) is float and -MAX_TIME <= t <= MAX_TIME:  # the loop's case; also false for NaN
        return t
    if isinstance(t, NOT_NUMBERS) or not isinstance(t, numbers.Real):
        raise ArgumentTypeError(f"{owner}: t: expected a time in s (a real number), got {describe(t)}")
    # compared as a float: np.float16 casts MAX_TIME to its own inf, so float16 inf had passed
    if not -MAX_TIME <= (float(t) if isinstance(t, np.floating) else t) <= MAX_TIME:
        raise ParameterError(f"{owner}: t: expected a finite time in s with |t| <= {MAX_TIME:g}, got {describe(t)}")
    return float(t)


def _fields(owner: str, name: str, value: Any, fields, kind: str) -> tuple:
    """The items of a fixed-length tuple-like ``value``, each checked for its shape."""
    if isinstance(value, (str, bytes, dict)) or not isinstance(value, (tuple, list)):
        raise ArgumentTypeError(f"{owner}: {name}: expected {kind}, got {describe(value)}")
    if len(value) != len(fields):
        raise DimensionError(f"{owner}: {name}: expected {kind} ({len(fields)} items), got {len(value)} items")
    return tuple(array(owner, f"{name}.{f}" if name else f, v, s) for (f, s), v in zip(fields, value))


def measurement(owner: str, meas: Any, name: str = "meas") -> tuple:
    """``meas = (p_n (3,), R_nb (3, 3), nu_b (3,), omega_b (3,))`` (a VehicleState or a tuple).

    Returned as it is when it already holds float arrays of those shapes (the loop's
    VehicleState), else as a tuple of checked arrays. Messages name ``<name>.p_n`` (or
    ``p_n`` alone for ``name=""``: a function taking the four as separate arguments).
    """
    if isinstance(meas, tuple) and len(meas) == 4:
        p, R, nu, om = meas
        if (type(p) is _ND and p.shape == _S3 and p.dtype.kind == "f" and type(R) is _ND and R.shape == _S33
                and R.dtype.kind == "f" and type(nu) is _ND and nu.shape == _S3 and nu.dtype.kind == "f"
                and type(om) is _ND and om.shape == _S3 and om.dtype.kind == "f"):
            return meas
    return _fields(owner, name, meas, MEAS_FIELDS, "a measurement (p_n, R_nb, nu_b, omega_b)")


def reference(owner: str, ref: Any) -> ReferenceSample:
    """A :class:`~auvtrack.trajectories.base.ReferenceSample` whose fields have their shapes."""
    if not isinstance(ref, ReferenceSample):
        raise ArgumentTypeError(f"{owner}: ref: expected a ReferenceSample (trajectory.sample(t)), got {describe(ref)}")
    if _float_arrays(ref):
        return ref
    return ReferenceSample(*_fields(owner, "ref", ref, _REF_FIELDS, "a ReferenceSample"))


def errors(owner: str, err: Any):
    """A :class:`~auvtrack.control.errors.TrackingErrors` whose fields have their shapes."""
    if not isinstance(err, TrackingErrors):
        raise ArgumentTypeError(f"{owner}: err: expected TrackingErrors (tracking_errors(...)), got {describe(err)}")
    if _float_arrays(err):
        return err
    return TrackingErrors(*_fields(owner, "err", err, _ERR_FIELDS, "TrackingErrors"))


def params(owner: str, value: Any, name: str = "params") -> VehicleParams:
    """A :class:`~auvtrack.models.params.VehicleParams` (auvtrack.load_vehicle)."""
    if not isinstance(value, VehicleParams):
        raise ArgumentTypeError(f"{owner}: {name}: expected a VehicleParams, got {describe(value)}")
    return value


def compensation(owner: str, comp: Any):
    """``None`` or ``(phi_u^c (3,), tau_u^c (3,))`` [N], [N m] of (25)-(26)."""
    if comp is None:
        return None
    return _fields(owner, "compensation", comp, (("phi", _S3), ("tau", _S3)),
                   "None or a compensation (phi_u^c, tau_u^c)")


def controller_state(owner: str, xi: Any, size: int) -> NDArray[np.float64]:
    """The controller's internal state ``xi`` of shape ``(size,)``."""
    return array(owner, "xi", xi, (size,))


def check_protocol_call(owner: str, t: Any, meas: Any, ref: Any, xi: Any = None, size: int | None = None) -> tuple:
    """The arguments of a Controller protocol method (``initial_state(t, meas, ref)``,
    ``demand(t, meas, ref, xi, ...)``, ``derivative(t, meas, ref, xi)``): ``t`` a time [s],
    ``meas`` a measurement, ``ref`` a ReferenceSample and, with ``size``, ``xi`` of shape
    ``(size,)``. Returns ``(meas, ref, xi)`` checked (``xi`` None without ``size``)."""
    global _last_checked
    time(owner, t)
    last_meas, last_ref = _last_checked
    if meas is not last_meas or ref is not last_ref:  # the loop passes one (meas, ref) to every stage
        meas, ref = measurement(owner, meas), reference(owner, ref)
        _last_checked = (meas, ref)  # kept alive, so identity cannot be an id reused by a new object
    return meas, ref, (None if size is None else controller_state(owner, xi, size))


#: the last (meas, ref) pair :func:`check_protocol_call` accepted: within a control period
#: the loop hands the same tuple and sample to ``demand`` and to each stage's ``derivative``
#: (tuples are immutable; a float array keeps its dtype, and reshaping one in place is not
#: a protocol anyone follows)
_last_checked: tuple = (None, None)


def check_rate_args(owner: str, plant, speed_scale) -> tuple[VehicleParams, float]:
    """The arguments of a controller's ``rate_bound(plant, speed_scale)``: a VehicleParams
    and a speed [m/s, rad/s] that is a finite non-negative number (inf had passed where -1
    was refused as "expected a non-negative finite number"; the step checks handle a run
    whose speed overflows without asking the controller)."""
    params(owner, plant, "plant")
    return plant, as_float(f"{owner}: speed_scale", speed_scale, nonnegative=True)


def spectral_radius(A: NDArray) -> float:
    """Largest ``|eigenvalue|`` [1/s] of a linearised loop's matrix ``A``; ``inf`` when an
    entry is not finite (a gain of 1e308 times an inverse mass overflows) or the eigenvalues
    are not (numpy had raised a bare LinAlgError): the step checks then say that no step is
    stable, naming the gains.

    ``A`` is a non-empty square matrix of real numbers (a float32/float64 ndarray as it is,
    anything else converted to float); else an ArgumentTypeError (not real numbers) or a
    DimensionError (not a non-empty square matrix) naming ``spectral_radius: A``."""
    if type(A) is not _ND or A.ndim != 2 or A.shape[0] != A.shape[1] or not A.size or A.dtype.char not in "fd":
        A = _square_matrix(A)  # the callers' float matrices skip this
    if not np.all(np.isfinite(A)):
        return math.inf
    with np.errstate(all="ignore"):
        rate = float(np.abs(np.linalg.eigvals(A)).max())
    return rate if math.isfinite(rate) else math.inf


def _square_matrix(A: Any) -> NDArray[np.float64]:
    """The slow path of :func:`spectral_radius`: numpy had raised LinAlgError for a scalar or a
    (3, 4) matrix, ValueError for a (0, 0) one and TypeError for None or "1"."""
    owner, what = "spectral_radius: A", "a non-empty square matrix of real numbers"
    try:
        a = real_array(A)
    except TypeError:
        raise ArgumentTypeError(f"{owner}: expected {what}, got {describe(A)}") from None
    if a.ndim != 2 or a.shape[0] != a.shape[1] or not a.size:
        raise DimensionError(f"{owner}: expected {what} (shape (n, n), n >= 1), got {describe(A)} of shape {a.shape}")
    return a


def check_flag(owner: str, name: str, value: Any) -> bool:
    """A boolean argument of a public entry point: ``True``/``False`` (numpy's too), else an
    :class:`~auvtrack.errors.ArgumentTypeError` naming ``owner: name`` (``"no"``, NaN and
    ``object()`` are truthy, an array has no truth value)."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ArgumentTypeError(f"{owner}: {name}: expected True or False, got {describe(value)}")


def compensator_call(owner: str, t: Any, xi: Any, size: int, state: tuple) -> tuple:
    """The arguments of a Compensator method (``output(t, xi, p_n, R_nb, nu_b, omega_b)``,
    ``derivative(...)``): a time [s], the state ``xi`` of shape ``(size,)`` and the measured
    ``(p_n, R_nb, nu_b, omega_b)``. Returns ``(xi, state)`` checked."""
    time(owner, t)
    return controller_state(owner, xi, size), measurement(owner, state, "")
