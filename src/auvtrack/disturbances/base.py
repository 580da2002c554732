"""Protocols of the plant's two disturbance hooks.

* A :class:`CurrentField` gives the water velocity in NED at the vehicle, and its rate of
  change along the vehicle's path. The plant applies the hydrodynamic terms (added-mass
  Coriolis, Munk moment, drag) to the velocity relative to the water (errata, eq. (2)).
* A :class:`WrenchDisturbance` gives the paper's uncertain force and moment
  ``(phi_u, tau_u)`` in the body frame (eq. (2)).

The members live in :mod:`.currents` and :mod:`.wrenches`; every member also states a
*declared bound* (``declared_bound()``, a human-readable text) and reports its own size
relative to it (``bound_ratio(t, ...)``, ``<= 1`` inside the bound).

Every member's ``__call__(t, ...)`` first checks ``t`` with :func:`check_call_time`
(the trajectories' check: a real number, not a bool, ``|t| <= 1e12`` s; ConfigError /
ParameterError naming the class and ``t``), which costs ~0.1 us per call.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray


from ..trajectories.base import check_sample_time as check_call_time  # the one copy of "a finite time t"

__all__ = ["CurrentField", "WrenchDisturbance", "check_call_time"]


@runtime_checkable
class CurrentField(Protocol):
    def __call__(
        self, t: float, p_n: NDArray[np.float64], dp_n: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return ``(v_c_n, a_c_n)``: current velocity [m/s] and its time derivative along
        the path ``p_n(t)`` moving at ``dp_n`` [m/s^2], both in NED."""


@runtime_checkable
class WrenchDisturbance(Protocol):
    def __call__(
        self, t: float, p_n: NDArray[np.float64], R_nb: NDArray[np.float64],
        nu_b: NDArray[np.float64], omega_b: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return ``(phi_u_b, tau_u_b)``: disturbance force [N] and moment [N m], body frame."""
