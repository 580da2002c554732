"""Thrusters as an :class:`~auvtrack.interfaces.Actuators`: allocation, limits, first-order lag.

Chain of one call (interfaces.py): ``command(force_b, torque_b)`` allocates the demanded
wrench to thrust commands within the limits (:mod:`.allocation`); the loop holds them and
integrates the thruster states with ``derivative``; ``thrust(command, state)`` is the
thrust produced and ``wrench(thrust) = B @ thrust`` the applied body wrench (:mod:`.layout`).

First-order thrust response (docs/actuators.md)::

    T_i' = (u_i - T_i) / tau_i,   T_i(0) = 0
    => for a step command c:  T_i(t) = c (1 - exp(-t / tau_i))

A command within the limits keeps the state within the limits (the state is a convex
combination of past commands), so the applied thrust never exceeds them either.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, describe
from ..validation import shaped_array
from .allocation import PseudoInverseAllocator, SaturatingAllocator
from .layout import ThrusterLayout

__all__ = ["ThrusterActuators"]

_ALLOCATIONS = ("saturating", "pseudo_inverse")


def _demand(owner: str, force_b, torque_b) -> NDArray[np.float64]:
    """``[force_b, torque_b]`` (6,) from two (3,) real arrays (DimensionError/ConfigError
    naming ``owner`` otherwise). Per-step path: two attribute tests per float array."""
    if not (type(force_b) is np.ndarray and force_b.shape == (3,) and force_b.dtype.kind == "f"):
        force_b = shaped_array(f"{owner}: force_b", force_b, (3,))
    if not (type(torque_b) is np.ndarray and torque_b.shape == (3,) and torque_b.dtype.kind == "f"):
        torque_b = shaped_array(f"{owner}: torque_b", torque_b, (3,))
    return np.concatenate((force_b, torque_b))


class ThrusterActuators:
    """Thrusters of a :class:`ThrusterLayout` behind the Actuators protocol.

    Parameters
    ----------
    layout : ThrusterLayout
        Geometry, limits and (optional) time constants.
    allocation : {"saturating", "pseudo_inverse"}
        ``"saturating"``: box-constrained weighted least squares (the wrench closest to the
        demand that the limits allow); ``"pseudo_inverse"``: minimum-norm solution clipped
        to the limits.
    weights : array_like (6,), optional
        Diagonal of W for ``(Fx, Fy, Fz, Mx, My, Mz)`` in the saturating allocation
        (default ones); e.g. ``(1, 1, 1, 10, 10, 10)`` keeps the attitude first.

    Attributes
    ----------
    names : tuple of str
    thrust_min, thrust_max : (n,) [N]
    n_states : int
        n with time constants (first-order lag), else 0.

    Examples
    --------
    >>> from auvtrack.models import load_vehicle
    >>> act = ThrusterActuators(ThrusterLayout.from_vehicle(load_vehicle("bluerov2_heavy")))
    >>> u = act.command(np.array([10.0, 0.0, 5.0]), np.zeros(3))
    >>> f, t = act.wrench(u)
    >>> (np.round(f, 9) + 0.0).tolist(), (np.round(t, 9) + 0.0).tolist()
    ([10.0, 0.0, 5.0], [0.0, 0.0, 0.0])
    """

    def __init__(self, layout: ThrusterLayout, allocation: str = "saturating", weights=None) -> None:
        if not isinstance(layout, ThrusterLayout):
            raise ConfigError(f"ThrusterActuators.layout: expected a ThrusterLayout, got {describe(layout)}")
        if not isinstance(allocation, str) or allocation not in _ALLOCATIONS:
            raise ConfigError(f"ThrusterActuators.allocation: expected one of {_ALLOCATIONS}, got {describe(allocation)}")
        if allocation == "pseudo_inverse" and weights is not None:
            raise ConfigError("ThrusterActuators.weights: only used by allocation = 'saturating', "
                              "got weights with 'pseudo_inverse'")
        self.layout = layout
        self.allocation = allocation
        B = layout.configuration_matrix
        self._B = B
        self._n_shape = (layout.n,)
        self.names = layout.names
        self.thrust_min = layout.thrust_min
        self.thrust_max = layout.thrust_max
        self._tau = layout.time_constants
        self.n_states = 0 if self._tau is None else layout.n
        if allocation == "saturating":
            self.allocator = SaturatingAllocator(B, self.thrust_min, self.thrust_max, weights=weights)
        else:
            self.allocator = PseudoInverseAllocator(B, self.thrust_min, self.thrust_max, clip=True)

    # -- the Actuators protocol -----------------------------------------------------
    def initial_state(self) -> NDArray[np.float64]:
        """(n_states,) zeros: thrusters at rest."""
        return np.zeros(self.n_states)

    def command(self, force_b, torque_b) -> NDArray[np.float64]:
        """Demanded body wrench ([N], [N m], (3,) each) -> (n,) thrust commands [N] within
        the limits. Raises DimensionError / ConfigError for other shapes or non-numbers
        (two attribute tests per call on float arrays); a NaN demand gives NaN thrusts."""
        return self.allocator.allocate(_demand("ThrusterActuators.command", force_b, torque_b))

    def thrust(self, command, state) -> NDArray[np.float64]:
        """(n,) thrust produced [N]: the command (instantaneous) or the lagged state (n_states,)."""
        if self._tau is None:
            return self._vector("thrust", "command", command, self._n_shape)
        return self._vector("thrust", "state", state, (self.n_states,))

    def _vector(self, method: str, name: str, value, shape) -> NDArray[np.float64]:
        """A float array of ``shape`` (the loop's arrays as they are)."""
        if type(value) is np.ndarray and value.shape == shape and value.dtype.kind == "f":
            return value
        return shaped_array(f"ThrusterActuators.{method}: {name}", value, shape)

    def wrench(self, thrust) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(n,) thrust [N] -> ``(force_b, torque_b)`` = ``(B u)[:3], (B u)[3:]``."""
        if not (type(thrust) is np.ndarray and thrust.shape == self._n_shape and thrust.dtype.kind == "f"):
            thrust = shaped_array("ThrusterActuators.wrench: thrust", thrust, self._n_shape)
        w = self._B @ thrust
        return w[:3], w[3:]

    def derivative(self, command, state) -> NDArray[np.float64]:
        """(n_states,) ``(command - state) / tau`` [N/s] (first-order lag); empty if none."""
        if self._tau is None:
            return np.zeros(0)
        command = self._vector("derivative", "command", command, self._n_shape)
        return (command - self._vector("derivative", "state", state, (self.n_states,))) / self._tau

    def rate_bound(self) -> float:
        """``max 1 / tau`` [1/s] (0 without time constants)."""
        return 0.0 if self._tau is None else float(np.max(1.0 / self._tau))

    def describe(self) -> str:
        return f"{self.layout.describe()}; {self.allocator.describe()}"

    # -- helpers for the loop -------------------------------------------------------
    def saturated(self, command, demand) -> bool:
        """Whether ``B @ command`` differs from the demand by more than 1e-9 relative.

        ``demand`` is ``(force_b, torque_b)`` or the stacked (6,) wrench; the test is
        ``||B u - w|| > 1e-9 ||w|| + 1e-12`` (the absolute floor only matters for a zero
        demand).
        """
        w = _demand("ThrusterActuators.saturated", *demand) if isinstance(demand, tuple) and len(demand) == 2 \
            else shaped_array("ThrusterActuators.saturated: demand", demand, (6,))
        command = shaped_array("ThrusterActuators.saturated: command", command, self._n_shape)
        err = float(np.linalg.norm(self._B @ command - w))
        return err > 1e-9 * float(np.linalg.norm(w)) + 1e-12
