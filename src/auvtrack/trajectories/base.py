"""The reference-trajectory interface (the paper's eq. (3)).

A reference is a curve ``g_r(t) = (R_nr(t), p_nr(t))`` on SE(3) with body twist
``zeta_r = (Omega_r, nu_r0)``: ``p_nr' = R_nr nu_r0`` and ``R_nr' = R_nr hat(Omega_r)``.
Every trajectory returns, at any time, the pose, the twist (the pose's first derivative)
and the twist's time derivative (the pose's second derivative), all exact: the controller
(eq. (8)-(9)) needs ``nu_r0'`` and ``Omega_r'`` for the feed-forward ``nu_r'``.
"""

from __future__ import annotations

import functools
import math
import numbers
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, ParameterError, describe

__all__ = ["ReferenceSample", "Trajectory", "sample_many", "check_sample_time"]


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
    """``t`` unchanged if it is a finite real number (int, float, numpy scalar; not a bool);
    otherwise :class:`~auvtrack.errors.ConfigError` (not a number) or
    :class:`~auvtrack.errors.ParameterError` (NaN, inf) naming ``<Class>.sample: t``."""
    if type(t) is float:  # the loop's case, checked first
        if math.isfinite(t):
            return t
    elif isinstance(t, numbers.Real) and not isinstance(t, (bool, np.bool_)):
        if math.isfinite(t):
            return t
    else:
        raise ConfigError(f"{type(traj).__name__}.sample: t: expected a finite time in s (a real number), "
                          f"got {describe(t)}")
    raise ParameterError(f"{type(traj).__name__}.sample: t: expected a finite time in s, got {describe(t)}")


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
        if fn is None or getattr(fn, "__isabstractmethod__", False) or getattr(fn, "_checks_time", False):
            return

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


def sample_many(traj: Trajectory, times: NDArray[np.float64]) -> ReferenceSample:
    """Sample at many times; every field gains a leading axis of len(times)."""
    samples = [traj.sample(float(t)) for t in np.asarray(times, dtype=float)]
    return ReferenceSample(*(np.stack(field) for field in zip(*samples)))
