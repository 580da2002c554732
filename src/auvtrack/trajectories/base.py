"""The reference-trajectory interface (the paper's eq. (3)).

A reference is a curve ``g_r(t) = (R_nr(t), p_nr(t))`` on SE(3) with body twist
``zeta_r = (Omega_r, nu_r0)``: ``p_nr' = R_nr nu_r0`` and ``R_nr' = R_nr hat(Omega_r)``.
Every trajectory returns, at any time, the pose, the twist (the pose's first derivative)
and the twist's time derivative (the pose's second derivative), all exact: the controller
(eq. (8)-(9)) needs ``nu_r0'`` and ``Omega_r'`` for the feed-forward ``nu_r'``.
"""

from __future__ import annotations

import functools
import inspect
import itertools
import math
import numbers
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, ParameterError, describe
from ..geometry.so3 import _has_bool
from ..validation import as_series, real_array
from ..conventions import NOT_NUMBERS

__all__ = ["ReferenceSample", "Trajectory", "sample_many", "check_sample_time", "real_values", "check_limit",
           "MAX_TIME", "MAX_RATE", "MAX_COORDINATE", "MIN_SPEED"]

MAX_TIME = 1e12
"""Largest accepted ``|t|`` [s] (~31 700 years): beyond it ``omega t`` keeps no digit of an
angle below 2 pi, and ``t = 1e300`` overflows the closed forms (exp of a constant twist)."""
MAX_RATE = 1e6
"""Largest accepted rate of a reference, far beyond any vehicle: angular rates [rad/s],
angular frequencies ``2 pi f`` [rad/s], speeds [m/s] and accelerations [m/s^2, rad/s^2]
(a mission's limits, a flip's peak rate). With it and :data:`MAX_COORDINATE` every
derivative up to the third (``r w^3 <= 1e25``) and the phase ``w t`` over ``|t| <=
MAX_TIME`` (1e18) stay finite; 1e308 had overflowed the samples."""
MAX_COORDINATE = 1e7
"""Largest accepted ``|coordinate|`` of a reference [m] (a waypoint, a centre, a start
position, a look-at point, a survey's extent), radius / amplitude / offset [m or rad] and
angle [rad] (a phase, a yaw or yaw offset, a survey's orientation): with :data:`MAX_RATE`
it keeps every product of the closed forms finite, and an angle keeps its digits below
2 pi to ~1e-9 rad."""
MIN_SPEED = 1e-6
"""Smallest speed [m/s] of a moving reference (a circle's or helix's, a mission's limits,
with its acceleration [m/s^2], lateral-acceleration [m/s^2] and yaw-rate [rad/s] limits):
below it the run's duration is not representable in practice (5e-324 rad/s had made a
mission infinite; a 1e-300 m/s circle had run as "a straight line at 0 m/s", its radius and
direction unused)."""


class ReferenceSample(NamedTuple):
    """Reference state at one time. All vectors shape (3,), matrices (3, 3), SI units.

    Attributes
    ----------
    p_n : position of the reference frame origin in NED [m] (paper: b_r)
    R_nr : attitude, reference frame -> NED (paper: R_r)
    nu_r0 : linear velocity in the reference frame [m/s] (paper: nu_r^0)
    omega_r : angular velocity in the reference frame [rad/s] (paper: Omega_r)
    dnu_r0 : time derivative of nu_r0 [m/s^2]
    domega_r : time derivative of omega_r [rad/s^2]
    """

    p_n: NDArray[np.float64]
    R_nr: NDArray[np.float64]
    nu_r0: NDArray[np.float64]
    omega_r: NDArray[np.float64]
    dnu_r0: NDArray[np.float64]
    domega_r: NDArray[np.float64]


def check_sample_time(traj: object, t: object) -> object:
    """``t`` unchanged if it is a real number (int, float, numpy scalar or 0-d array - then
    as a Python number; not a bool) with
    ``|t| <= MAX_TIME``; otherwise :class:`~auvtrack.errors.ConfigError` (not a number) or
    :class:`~auvtrack.errors.ParameterError` (NaN, inf, beyond 1e12 s) naming
    ``<Class>.sample: t``. ``traj`` may also be a name (a string)."""
    if type(t) is float:  # the loop's case, checked first; the chained comparison also rejects NaN
        if -MAX_TIME <= t <= MAX_TIME:
            return t
    elif isinstance(t, numbers.Real) and not isinstance(t, NOT_NUMBERS):
        # compared as a float: np.float16 casts MAX_TIME to its own inf, so float16 inf had passed
        x = float(t) if isinstance(t, np.floating) else t
        if -MAX_TIME <= x <= MAX_TIME:
            return t
    elif (isinstance(t, np.ndarray) and t.ndim == 0 and t.dtype.kind in "iuf"  # np.array(1.0): a number
          and not np.ma.getmaskarray(t).any()):  # np.ma.masked: no time (item() is the hidden value)
        return check_sample_time(traj, t.item())
    else:
        raise ConfigError(f"{_owner(traj)}: t: expected a finite time in s (a real number), got {describe(t)}")
    finite = not (t != t or t == math.inf or t == -math.inf)  # math.isfinite(10**400) would overflow
    bound = f" with |t| <= {MAX_TIME:g}" if finite else ""
    raise ParameterError(f"{_owner(traj)}: t: expected a finite time in s{bound}, got {describe(t)}")


def real_values(name: str, value: object, what: str) -> NDArray[np.float64]:
    """``value`` as a new float array of real numbers, for the array arguments of the
    trajectory constructors (shape checked by the caller): strings, booleans, complex
    numbers, objects and ragged lists raise ConfigError ``"<name>: expected <what> (real
    numbers), got <value>"`` (numpy would convert the first three silently)."""
    try:
        if _has_bool(value):  # np.asarray([True, 0.3]) is a float array: real_array cannot see the bool
            raise TypeError("a boolean in the list")
        return real_array(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name}: expected {what} (real numbers), got {describe(value)}") from None


def check_limit(name: str, value, limit: float, unit: str, why: str = "") -> None:
    """Nothing if ``|value|`` (a number, or the largest ``|component|`` of an array) is at
    most ``limit``; otherwise ParameterError ``"<name>: expected a magnitude of at most
    <limit> <unit><why>, got <value>"`` (the constructors' check against :data:`MAX_RATE`
    and :data:`MAX_COORDINATE`). ``value`` is already finite."""
    if value is None:
        return
    magnitude = float(np.max(np.abs(value))) if isinstance(value, np.ndarray) else abs(value)
    if not magnitude <= limit:
        shown = value.tolist() if isinstance(value, np.ndarray) else value
        raise ParameterError(f"{name}: expected a magnitude of at most {limit:g} {unit}{why}, got {describe(shown)}")


def _owner(traj: object) -> str:
    """``traj`` itself (a name), ``<Class>.sample`` for a trajectory, ``<Class>`` otherwise
    (the disturbances, whose ``__call__(t, ...)`` checks its time with this function too)."""
    if isinstance(traj, str):
        return traj
    return f"{type(traj).__name__}.sample" if isinstance(traj, Trajectory) else type(traj).__name__


class Trajectory(ABC):
    """A reference trajectory on SE(3). Subclasses are immutable after construction.

    Every subclass's ``sample`` is wrapped (``__init_subclass__``) so that a time that is
    not a finite real number (NaN, inf, a string, a bool) raises a ConfigError /
    ParameterError naming ``t`` (:func:`check_sample_time`) before the subclass sees it.
    """

    #: short identifier used in scenario files (``[trajectory] type = ...``)
    kind: str = "abstract"

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        fn = cls.__dict__.get("sample")
        if (fn is None or not callable(fn) or getattr(fn, "__isabstractmethod__", False)
                or getattr(fn, "_checks_time", False)):
            return  # not callable (sample = 5.0): refused by name where the reference is used

        @functools.wraps(fn)
        def sample(self, t, *args, **kwargs):
            return fn(self, check_sample_time(self, t), *args, **kwargs)

        sample._checks_time = True
        cls.sample = sample

    @abstractmethod
    def sample(self, t: float) -> ReferenceSample:
        """Pose, twist and twist derivative at time ``t`` [s] (a finite real number)."""

    def describe(self) -> str:
        """One line for summaries and figure titles."""
        return self.kind

    def turn_rate_bound(self) -> float | None:
        """An upper bound on ``|omega_r(t)|`` [rad/s] over all t, where the reference's form
        gives one (``sim.simulate.reference_turn`` takes it with its samples, which a profile
        oscillating at the control rate can fall between); None by default (sampled only)."""
        return None

    def position_bound(self, t_end: float | None = None) -> float | None:
        """A bound [m] on ``max |p_n component|`` over ``[0, t_end]`` (its whole span for
        None), when it is known beyond the run checks' samples (a CSV track's spline between
        its knots, a mission's waypoints); None by default (sampled only)."""
        check_t_end(self, t_end)
        return None

    def time_span(self) -> tuple[float, float] | None:
        """``(t0, t1)`` [s] when the reference is defined on that interval only (a thrust
        schedule, a CSV track: a run must lie within it), None when every ``|t| <= MAX_TIME``
        is (the default)."""
        return None

    def peak_turn_times(self) -> tuple[float, ...]:
        """Times [s] at which ``|omega_r|`` peaks in a manoeuvre shorter than a run's control
        period, which the step check's samples (``sim.simulate.reference_turn``) could fall
        between; none by default (smooth references, sampled)."""
        return ()


def _real(x) -> float | None:
    """``x`` as a float when it is one real number (not a bool, not an array), else None; an
    integer or fraction beyond the float range is +-inf (10**400 had raised OverflowError)."""
    if isinstance(x, NOT_NUMBERS) or not isinstance(x, numbers.Real):
        return None
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def apart_in_time(later: float, earlier: float, gap: float) -> bool:
    """``later - earlier >= gap`` up to the rounding of the two times (4 ulps of the larger):
    ``2.0 - 1.999999`` is 1e-6 less 1e-16."""
    return later - earlier >= gap - 4.0 * math.ulp(max(abs(later), abs(earlier)))


def check_t_end(owner: object, t_end) -> float | None:
    """The ``t_end`` [s] of :meth:`Trajectory.position_bound`: None or a finite real number
    (a string, a list or 10**400 had raised bare ValueError / TypeError / OverflowError)."""
    if t_end is None:
        return None
    x = _real(t_end)
    if x is None or not math.isfinite(x):
        raise ParameterError(f"{type(owner).__name__}.position_bound: t_end: expected None or a finite time [s], got "
                             f"{describe(t_end)}")
    return x


def _binds(fn, args: tuple) -> bool:
    """``fn`` can be called with ``args`` (True when it has no signature to read)."""
    try:
        inspect.signature(fn).bind(*args)
    except TypeError:
        return False
    except ValueError:  # a builtin without a signature: called as documented
        return True
    return True


def _hook_method(owner: object, hook: str, form: str):
    """``owner.<hook>``, checked to be callable: a value or a property set in its place had
    raised a bare "'float' object is not callable" inside a run (fourteenth fuzz run)."""
    fn = getattr(owner, hook)
    if not callable(fn):
        raise ParameterError(f"{type(owner).__name__}.{hook}: expected a method {form}, got {describe(fn)}")
    return fn


def call_hook(owner: object, hook: str):
    """``owner.<hook>()``, a reference's optional hook without arguments (``time_span``,
    ``peak_turn_times``, ``turn_rate_bound``, ``min_horizontal_speed``), or a ParameterError
    naming ``<Class>.<hook>`` when the subclass made it something else than such a method:
    a value, a property, a function of other arguments (``staticmethod(abs)``)."""
    fn = _hook_method(owner, hook, f"{hook}()")
    if not _binds(fn, ()):
        raise ParameterError(f"{type(owner).__name__}.{hook}: expected a method {hook}(), got {describe(fn)}, "
                             f"which takes other arguments")
    return fn()


def call_position_bound(trajectory: "Trajectory", t_end: float):
    """``trajectory.position_bound(t_end)``, or ``position_bound()`` for a subclass written
    without the argument (the first form of the hook)."""
    fn = _hook_method(trajectory, "position_bound", "position_bound(t_end=None)")
    for args in ((t_end,), ()):
        if _binds(fn, args):
            return fn(*args)
    raise ParameterError(f"{type(trajectory).__name__}.position_bound: expected a method position_bound(t_end=None), "
                         f"got {describe(fn)}, which takes other arguments")


def hook_value(owner: object, hook: str, value, *, nonnegative: bool = True) -> float | None:
    """The result of a reference's optional rate hook (``turn_rate_bound()``,
    ``min_horizontal_speed()``): None, or a non-negative number (inf allowed); anything else
    from a subclass is a ParameterError naming ``<Class>.<hook>()`` (a string, an array or
    NaN had raised bare TypeError / ValueError inside a run, or been taken)."""
    if value is None:
        return None
    x = _real(value)
    if x is None or math.isnan(x) or (nonnegative and x < 0.0):
        raise ParameterError(f"{type(owner).__name__}.{hook}(): expected None or a non-negative number, got "
                             f"{describe(value)}")
    return x


def hook_times(owner: object, value, limit: int = 10_000) -> list[float]:
    """``peak_turn_times()`` checked: finite times [s], at most ``limit`` of them."""
    try:
        items = list(itertools.islice(value, limit + 1))  # an endless iterator had filled the memory
    except TypeError:
        items = None
    times = [] if items is None else [_real(t) for t in items[: limit + 1]]
    if items is None or len(items) > limit or any(t is None or not math.isfinite(t) for t in times):
        raise ParameterError(f"{type(owner).__name__}.peak_turn_times(): expected a sequence of at most {limit} "
                             f"finite times [s], got {describe(value)}")
    return times


def hook_span(owner: object, value) -> tuple[float, float] | None:
    """``time_span()`` checked: None, or two finite times ``t0 < t1`` [s]."""
    if value is None:
        return None
    pair = None
    if isinstance(value, (tuple, list)) and len(value) == 2:
        pair = (_real(value[0]), _real(value[1]))
    if pair is None or None in pair or not all(math.isfinite(t) for t in pair) or not pair[0] < pair[1]:
        raise ParameterError(f"{type(owner).__name__}.time_span(): expected None or (t0, t1), two finite times "
                             f"with t0 < t1 [s], got {describe(value)}")
    return pair


def sample_many(traj: Trajectory, times: NDArray[np.float64]) -> ReferenceSample:
    """Sample at many times (a 1-D list of at least one finite time [s]); every field gains
    a leading axis of len(times)."""
    if not isinstance(traj, Trajectory):
        raise ConfigError(f"sample_many: traj: expected a Trajectory, got {describe(traj)}")
    samples = [traj.sample(float(t)) for t in as_series("sample_many: times", times)]
    return ReferenceSample(*(np.stack(field) for field in zip(*samples)))
