"""Ideal actuation: the demanded wrench is applied exactly (no thrusters, no limits)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..validation import shaped_array
from .thrusters import _demand

__all__ = ["IdealActuation"]

_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)


class IdealActuation:
    """An :class:`~auvtrack.interfaces.Actuators` with no thrusters: the command is the
    demanded wrench ``(force_b, torque_b)`` stacked as a (6,) vector and is applied as is.

    This is what the paper's analysis assumes ("provided that actuator bounds are not
    exceeded"); results of runs with it carry no thruster variables.

    Examples
    --------
    >>> act = IdealActuation()
    >>> f, t = act.wrench(act.thrust(act.command(np.ones(3), np.zeros(3)), act.initial_state()))
    >>> f.tolist(), t.tolist()
    ([1.0, 1.0, 1.0], [0.0, 0.0, 0.0])
    """

    names: tuple[str, ...] = ()
    thrust_min = _EMPTY
    thrust_max = _EMPTY
    n_states = 0

    def initial_state(self) -> NDArray:
        return np.zeros(0)

    def command(self, force_b, torque_b) -> NDArray:
        """``[force_b, torque_b]`` (6,) from two (3,) real arrays [N], [N m]
        (DimensionError / ConfigError otherwise; NaN passes)."""
        return _demand("IdealActuation.command", force_b, torque_b)

    def thrust(self, command, state) -> NDArray:
        return command

    def wrench(self, thrust) -> tuple[NDArray, NDArray]:
        """(6,) command -> ``(force_b, torque_b)``."""
        if not (type(thrust) is np.ndarray and thrust.shape == (6,) and thrust.dtype.kind == "f"):
            thrust = shaped_array("IdealActuation.wrench: thrust", thrust, (6,))
        return thrust[:3], thrust[3:]

    def derivative(self, command, state) -> NDArray:
        return state

    def rate_bound(self) -> float:
        return 0.0

    def describe(self) -> str:
        return "ideal (demanded wrench applied, no thruster limits)"
