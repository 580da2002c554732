"""Body-frame disturbance wrenches: :class:`~auvtrack.disturbances.base.WrenchDisturbance` members.

A wrench disturbance is called as ``w(t, p_n, R_nb, nu_b, omega_b)`` and returns the
paper's uncertain force and moment ``(phi_u_b, tau_u_b)`` in the body frame, [N] and
[N m] (eq. (2)).

Every member states a *declared bound* ``|phi_u| <= max_force``, ``|tau_u| <= max_torque``
and reports ``bound_ratio(t, p_n, R_nb, nu_b, omega_b) = max(|phi_u| / max_force,
|tau_u| / max_torque)`` (with ``0/0 = 0``): ``<= 1`` inside the bound. By default
``max_force`` and ``max_torque`` are the largest magnitudes the member can produce, so
its ratio never exceeds 1; an explicit smaller ``max_force``/``max_torque`` declares a
bound the disturbance violates, and the ratio reports by how much.

Members
-------
:class:`ConstantWrench`, :class:`ConstantWorldForce`, :class:`StepWrench`,
:class:`SinusoidWrench`, :class:`TetherDrag`, :class:`SumOfWrenches`.
"""

from __future__ import annotations

import math
from dataclasses import KW_ONLY, dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, ParameterError, describe
from ..geometry import cross
from ..models.params import RHO_RANGE
from ..validation import as_float, as_vector, readonly, shaped_array, take_items
from .base import check_call_time
from .currents import ConstantCurrent, DepthProfileCurrent, GaussMarkovCurrent, _g, _magnitude, _norm3, _ratio

__all__ = [
    "ConstantWrench",
    "ConstantWorldForce",
    "StepWrench",
    "SinusoidWrench",
    "TetherDrag",
    "SumOfWrenches",
]

_ZERO3 = (0.0, 0.0, 0.0)

#: tether diameters [m] and lengths [m] accepted: a 0.1 mm fibre to a 1 m cable; 0.1 m to 100 km
#: (the scenario's ``tether`` keys use the same ranges)
TETHER_DIAMETER = (1e-4, 1.0)
TETHER_LENGTH = (0.1, 1e5)
#: drag coefficients C_d [-] of a tether, a cylinder in cross-flow: about 1.2 below the drag
#: crisis (Re ~ 1e3-2e5, a 8 mm tether at 0.1-10 m/s), 0.3 past it and down to ~0.1 for a faired
#: cable; up to ~10 in creeping flow (Re ~ 1, a 0.1 mm fibre at 1 cm/s). Outside, no tether:
#: 1e-6 had been accepted as a drag that changes nothing
TETHER_DRAG_COEFFICIENT = (0.1, 10.0)
#: a tether's attachment lies within this distance [m] of C_G in the library (no vehicle is as
#: large; a scenario holds it within 3 body sizes of its own vehicle, sim.scenario.TETHER_REACH)
TETHER_MAX_REACH = 100.0


def _in_range(name: str, value: float, bounds: tuple[float, float], unit: str) -> float:
    """``value`` when in ``[bounds[0], bounds[1]]``; ParameterError naming ``name`` otherwise."""
    lo, hi = bounds
    if not lo <= value <= hi:
        raise ParameterError(f"{name}: expected {lo:g} to {hi:g} {unit}, got {describe(value)}")
    return value


def _set_bounds(obj: Any, force_max: float, torque_max: float) -> None:
    """Fill ``max_force``/``max_torque``: the given defaults when None, else validated."""
    for name, default in (("max_force", force_max), ("max_torque", torque_max)):
        val = getattr(obj, name)
        object.__setattr__(obj, name, float(default) if val is None else as_float(f"disturbance.{name}", val, nonnegative=True))


def _bound_text(obj: Any) -> str:
    return f"|F| <= {_g(obj.max_force)} N, |tau| <= {_g(obj.max_torque)} N m"


def _wrench_ratio(obj: Any, force_b: NDArray, torque_b: NDArray) -> float:
    return max(_ratio(_norm3(force_b), obj.max_force), _ratio(_norm3(torque_b), obj.max_torque))


class _Bounded:
    """Shared ``declared_bound``/``bound_ratio`` for members with max_force/max_torque."""

    def declared_bound(self) -> str:
        return _bound_text(self)

    def bound_ratio(self, t, p_n=None, R_nb=None, nu_b=None, omega_b=None) -> float:
        """``max(|F| / max_force, |tau| / max_torque)`` at the given state."""
        f, tq = self(t, p_n, R_nb, nu_b, omega_b)  # type: ignore[operator]
        return _wrench_ratio(self, f, tq)


# ---------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ConstantWrench(_Bounded):
    """A constant body-frame disturbance force and moment.

    Parameters
    ----------
    force_b : array_like, shape (3,)
        Force in the body frame [N].
    torque_b : array_like, shape (3,), optional
        Moment about C_G in the body frame [N m]; default zero.
    max_force, max_torque : float, optional
        Declared bounds [N], [N m]; default ``|force_b|`` and ``|torque_b|``.

    Examples
    --------
    >>> w = ConstantWrench([3.0, 4.0, 0.0], [0.0, 0.0, 0.5])
    >>> f, tq = w(0.0, None, np.eye(3), np.zeros(3), np.zeros(3))
    >>> f.tolist(), tq.tolist()
    ([3.0, 4.0, 0.0], [0.0, 0.0, 0.5])
    >>> w.declared_bound()
    '|F| <= 5 N, |tau| <= 0.5 N m'
    >>> ConstantWrench([3.0, 4.0, 0.0], max_force=2.5).bound_ratio(0.0)
    2.0
    """

    force_b: NDArray[np.float64]
    torque_b: NDArray[np.float64] = _ZERO3  # type: ignore[assignment]
    max_force: float | None = None
    max_torque: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "force_b", as_vector("disturbance.force_b", self.force_b))
        object.__setattr__(self, "torque_b", as_vector("disturbance.torque_b", self.torque_b))
        _set_bounds(self, _magnitude("disturbance.force_b", self.force_b),
                    _magnitude("disturbance.torque_b", self.torque_b))

    def __call__(self, t, p_n=None, R_nb=None, nu_b=None, omega_b=None):
        check_call_time(self, t)
        return self.force_b, self.torque_b


@dataclass(frozen=True, eq=False)
class ConstantWorldForce(_Bounded):
    """A force constant in NED plus a constant body-frame moment.

    Returns ``phi_u_b = R_nb^T force_n``: in the body frame the force turns with the
    vehicle (the case an observer that estimates an inertial-frame constant rejects
    exactly), while ``R_nb phi_u_b = force_n`` stays constant.

    Parameters
    ----------
    force_n : array_like, shape (3,)
        Force in NED [N].
    torque_b : array_like, shape (3,), optional
        Moment about C_G in the body frame [N m]; default zero.
    max_force, max_torque : float, optional
        Declared bounds [N], [N m]; default ``|force_n|`` and ``|torque_b|``.

    Examples
    --------
    >>> from auvtrack.geometry import rot_z
    >>> w = ConstantWorldForce([1.0, 0.0, 0.0])
    >>> f, _ = w(0.0, None, rot_z(np.pi / 2), np.zeros(3), np.zeros(3))
    >>> np.round(f, 12).tolist()
    [0.0, -1.0, 0.0]
    """

    force_n: NDArray[np.float64]
    torque_b: NDArray[np.float64] = _ZERO3  # type: ignore[assignment]
    max_force: float | None = None
    max_torque: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "force_n", as_vector("disturbance.force_n", self.force_n))
        object.__setattr__(self, "torque_b", as_vector("disturbance.torque_b", self.torque_b))
        _set_bounds(self, _magnitude("disturbance.force_n", self.force_n),
                    _magnitude("disturbance.torque_b", self.torque_b))

    def __call__(self, t, p_n, R_nb, nu_b=None, omega_b=None):
        check_call_time(self, t)
        return shaped_array("ConstantWorldForce: R_nb", R_nb, (3, 3)).T @ self.force_n, self.torque_b

    def bound_ratio(self, t, p_n=None, R_nb=None, nu_b=None, omega_b=None) -> float:
        """``max(|force_n| / max_force, |torque_b| / max_torque)`` (independent of R)."""
        return _wrench_ratio(self, self.force_n, self.torque_b)


@dataclass(frozen=True, eq=False)
class StepWrench(_Bounded):
    """A piecewise-constant body wrench: zero before the first step.

    ``w(t) = (force_i, torque_i)`` for ``t_i <= t < t_{i+1}`` (the new value applies at
    ``t = t_i``), the last step holding forever.

    Parameters
    ----------
    steps : sequence of (t_i, force_b, torque_b)
        Strictly increasing switch times [s], ``>= 0`` (runs start at 0), with the body force [N] and moment [N m]
        (3-vectors) applied from then on.
    max_force, max_torque : float, optional
        Declared bounds; default the largest ``|force_i|`` and ``|torque_i|``.

    Attributes
    ----------
    times : ndarray (n,)
    forces_b, torques_b : ndarray (n, 3)

    Examples
    --------
    >>> w = StepWrench([(1.0, [2.0, 0, 0], [0, 0, 0]), (3.0, [0, 1.0, 0], [0, 0, 0.2])])
    >>> [w(t, None, None, None, None)[0].tolist() for t in (0.5, 1.0, 2.0, 3.0, 9.0)]
    [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]
    >>> w.declared_bound()
    '|F| <= 2 N, |tau| <= 0.2 N m'
    """

    steps: Sequence[tuple[float, Any, Any]]
    max_force: float | None = None
    max_torque: float | None = None

    def __post_init__(self) -> None:
        try:
            items = take_items("disturbance.steps", self.steps)
        except TypeError:
            raise ConfigError(f"disturbance.steps: expected a list of (t, force_b, torque_b), got {describe(self.steps)}") from None
        if not items:
            raise ConfigError("disturbance.steps: expected at least one (t, force_b, torque_b) step, got []")
        times, forces, torques, norm = [], [], [], []
        for i, step in enumerate(items):
            if not isinstance(step, (tuple, list)) or len(step) != 3:
                raise ConfigError(
                    f"disturbance.steps[{i}]: expected a triple (t [s], force_b [N], torque_b [N m]), got {describe(step)}"
                )
            t_i = as_float(f"disturbance.steps[{i}].t", step[0], nonnegative=True)  # runs start at t = 0
            f_i = as_vector(f"disturbance.steps[{i}].force_b", step[1])
            q_i = as_vector(f"disturbance.steps[{i}].torque_b", step[2])
            times.append(t_i)
            forces.append(f_i)
            torques.append(q_i)
            norm.append((t_i, tuple(f_i.tolist()), tuple(q_i.tolist())))
        t_arr = np.array(times)
        if np.any(np.diff(t_arr) <= 0.0):
            raise ConfigError(f"disturbance.steps: expected strictly increasing step times [s], got {times}")
        set_ = object.__setattr__
        set_(self, "steps", tuple(norm))
        set_(self, "times", readonly(t_arr))
        set_(self, "forces_b", readonly(np.array(forces)))
        set_(self, "torques_b", readonly(np.array(torques)))
        zero = np.zeros(3)
        set_(self, "_zero", readonly(zero))
        _set_bounds(
            self,
            float(np.max(np.linalg.norm(self.forces_b, axis=1))),  # type: ignore[attr-defined]
            float(np.max(np.linalg.norm(self.torques_b, axis=1))),  # type: ignore[attr-defined]
        )

    def __call__(self, t, p_n=None, R_nb=None, nu_b=None, omega_b=None):
        i = int(np.searchsorted(self.times, check_call_time(self, t), side="right")) - 1  # type: ignore[attr-defined]
        if i < 0:
            return self._zero, self._zero  # type: ignore[attr-defined]
        return self.forces_b[i], self.torques_b[i]  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class SinusoidWrench(_Bounded):
    """A sinusoidal body wrench (e.g. wave forcing) about a constant bias.

    ``F(t) = bias_force + force_amplitude sin(2 pi frequency t + phase)`` and likewise for
    the moment, component-wise, with one common phase.

    Parameters
    ----------
    force_amplitude : array_like, shape (3,)
        Force amplitude per body axis [N] (signed).
    torque_amplitude : array_like, shape (3,)
        Moment amplitude per body axis [N m] (signed).
    frequency : float
        Frequency [Hz], ``>= 0``.
    phase : float, optional
        Phase [rad] at ``t = 0``; default 0.
    bias_force, bias_torque : array_like, shape (3,), optional
        Constant offsets [N], [N m]; default zero.
    max_force, max_torque : float, optional
        Declared bounds; default the exact maxima over time,
        ``max(|bias + amplitude|, |bias - amplitude|)`` (the norm is convex in the sine).

    Examples
    --------
    >>> w = SinusoidWrench([1.0, 0, 0], [0, 0, 0.1], frequency=0.5, bias_force=[0, 2.0, 0])
    >>> f, tq = w(0.5, None, None, None, None)   # sin(pi/2) = 1
    >>> np.round(f, 12).tolist(), np.round(tq, 12).tolist()
    ([1.0, 2.0, 0.0], [0.0, 0.0, 0.1])
    >>> round(w.max_force, 6)
    2.236068
    """

    force_amplitude: NDArray[np.float64]
    torque_amplitude: NDArray[np.float64]
    frequency: float
    phase: float = 0.0
    bias_force: NDArray[np.float64] = _ZERO3  # type: ignore[assignment]
    bias_torque: NDArray[np.float64] = _ZERO3  # type: ignore[assignment]
    max_force: float | None = None
    max_torque: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("force_amplitude", "torque_amplitude", "bias_force", "bias_torque"):
            set_(self, name, as_vector(f"disturbance.{name}", getattr(self, name)))
        set_(self, "frequency", as_float("disturbance.frequency", self.frequency, nonnegative=True))
        set_(self, "phase", as_float("disturbance.phase", self.phase))
        bf, af, bt, at = self.bias_force, self.force_amplitude, self.bias_torque, self.torque_amplitude
        with np.errstate(over="ignore"):  # bias + amplitude may overflow: refused by name below
            peaks = [max(_norm3(b + a), _norm3(b - a)) for b, a in ((bf, af), (bt, at))]
        for peak, b, a in zip(peaks, ("bias_force", "bias_torque"), ("force_amplitude", "torque_amplitude")):
            if not math.isfinite(peak):
                if np.max(np.abs(getattr(self, b))) > np.max(np.abs(getattr(self, a))):  # name the larger part
                    a, b = b, a
                raise ParameterError(f"disturbance.{a}: expected a wrench of finite size, got {a} = "
                                     f"{describe(getattr(self, a).tolist())} with {b} = "
                                     f"{describe(getattr(self, b).tolist())} (|{b} +- {a}| overflows)")
        _set_bounds(self, *peaks)

    def __call__(self, t, p_n=None, R_nb=None, nu_b=None, omega_b=None):
        s = math.sin(2.0 * math.pi * self.frequency * check_call_time(self, t) + self.phase)
        return self.bias_force + self.force_amplitude * s, self.bias_torque + self.torque_amplitude * s


@dataclass(frozen=True, eq=False)
class TetherDrag:
    """Quadratic drag of a paid-out tether, acting at its attachment point (no anchor).

    With ``v_n = R (nu + omega x attachment_b)`` the NED velocity of the attachment
    point [m/s] (through still water: the current is not included)::

        F_n = -0.5 rho C_d d L |v_n| v_n,   force_b = R^T F_n,
        torque_b = attachment_b x force_b.

    Parameters
    ----------
    attachment_b : array_like, shape (3,)
        C_G -> attachment point in the body frame [m].
    diameter : float
        Tether diameter ``d`` [m], in :data:`TETHER_DIAMETER`.
    length : float
        Paid-out length ``L`` [m], in :data:`TETHER_LENGTH`.
    drag_coefficient : float, optional
        ``C_d`` of a cylinder in cross flow [-], in :data:`TETHER_DRAG_COEFFICIENT`, default 1.2.
    rho : float, optional
        Water density [kg/m^3], in :data:`auvtrack.models.params.RHO_RANGE`, default 1025
        (sea water). It must be the vehicle's own ``rho``: ``simulate`` refuses a tether in
        other water (one water per run; pass ``rho=plant.rho``, as a scenario does).
    max_speed : float (keyword only)
        Speed [m/s] of the attachment point used for the declared bound
        ``|F| <= 0.5 rho C_d d L max_speed^2``, ``|tau| <= |attachment_b| * that``.

    Examples
    --------
    >>> td = TetherDrag([-0.5, 0.0, 0.0], diameter=0.01, length=50.0, max_speed=1.0)
    >>> f, tq = td(0.0, None, np.eye(3), np.array([1.0, 0.0, 0.0]), np.zeros(3))
    >>> np.round(f, 6).tolist()
    [-307.5, 0.0, 0.0]
    >>> td.declared_bound()
    '|F| <= 307.5 N, |tau| <= 153.8 N m (tether drag at |v| <= 1 m/s)'
    """

    attachment_b: NDArray[np.float64]
    diameter: float
    length: float
    drag_coefficient: float = 1.2
    rho: float = 1025.0
    _: KW_ONLY
    max_speed: float

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "attachment_b", as_vector("disturbance.attachment_b", self.attachment_b))
        reach = _norm3(self.attachment_b)
        if not reach <= TETHER_MAX_REACH:  # 1e3 m had run "completed", 1e200 m diverged unnamed
            raise ParameterError(f"disturbance.attachment_b: expected a point on the vehicle, within "
                                 f"{TETHER_MAX_REACH:g} m of C_G, got {describe(self.attachment_b.tolist())} "
                                 f"({reach:.4g} m away)")
        # a tether of length 0 or drag coefficient 0 exerts nothing: its bound ratio would be 0/0; rho = 1e-300,
        # 1e308 or diameter = 5e-324 had run (a drag of nothing, or a divergence)
        for key, bounds, unit in (("diameter", TETHER_DIAMETER, "m"), ("length", TETHER_LENGTH, "m"),
                                  ("drag_coefficient", TETHER_DRAG_COEFFICIENT, "(a cylinder in cross-flow)"),
                                  ("rho", RHO_RANGE, "kg/m^3")):
            name = f"disturbance.{key}"
            set_(self, key, _in_range(name, as_float(name, getattr(self, key), positive=True), bounds, unit))
        set_(self, "max_speed", as_float("disturbance.max_speed", self.max_speed, positive=True))
        k = 0.5 * self.rho * self.drag_coefficient * self.diameter * self.length  # at most 1e10 kg/m: finite
        f_max = k * self.max_speed * self.max_speed  # not ** 2: float ** raises OverflowError
        if not (math.isfinite(f_max) and f_max > 0.0):
            raise ParameterError(
                f"disturbance.max_speed: expected a speed whose declared force bound 0.5 rho C_d d L "
                f"max_speed^2 is a positive finite number, got max_speed={describe(self.max_speed)} with "
                f"0.5 rho C_d d L = {k:.4g} kg/m"
            )
        if not math.isfinite(_norm3(self.attachment_b) * f_max):
            raise ParameterError(
                f"disturbance.attachment_b: expected a lever arm whose declared moment bound "
                f"|attachment_b| * {f_max:.4g} N is finite, got {describe(self.attachment_b.tolist())}")
        set_(self, "_k", k)

    @property
    def max_force(self) -> float:
        """Declared force bound ``0.5 rho C_d d L max_speed^2`` [N]."""
        return self._k * self.max_speed**2  # type: ignore[attr-defined]

    @property
    def max_torque(self) -> float:
        """Declared moment bound ``|attachment_b| max_force`` [N m]."""
        return _norm3(self.attachment_b) * self.max_force

    def __call__(self, t, p_n, R_nb, nu_b, omega_b):
        check_call_time(self, t)
        R = shaped_array("TetherDrag: R_nb", R_nb, (3, 3))  # None became a NaN array (a NaN wrench)
        v_b = (shaped_array("TetherDrag: nu_b", nu_b, (3,))
               + cross(shaped_array("TetherDrag: omega_b", omega_b, (3,)), self.attachment_b))
        v_n = R @ v_b
        F_n = -self._k * _norm3(v_n) * v_n  # type: ignore[attr-defined]
        force_b = R.T @ F_n
        return force_b, cross(self.attachment_b, force_b)

    def declared_bound(self) -> str:
        return f"{_bound_text(self)} (tether drag at |v| <= {_g(self.max_speed)} m/s)"

    def bound_ratio(self, t, p_n, R_nb, nu_b, omega_b) -> float:
        """``max(|F| / max_force, |tau| / max_torque)`` = ``(|v| / max_speed)^2`` for the force."""
        f, tq = self(t, p_n, R_nb, nu_b, omega_b)
        return _wrench_ratio(self, f, tq)


MAX_SUM_DEPTH = 32
"""Deepest nesting of :class:`SumOfWrenches` (each level is a Python call in every wrench,
bound and kernel packing)."""


@dataclass(frozen=True, eq=False)
class SumOfWrenches:
    """The sum of several wrench disturbances.

    ``declared_bound`` joins the parts' texts with ``" + "``; ``bound_ratio`` is the
    largest of the parts' ratios (each part is judged against its own bound).

    Parameters
    ----------
    parts : sequence of wrench disturbances
        Each must be callable as a :class:`~auvtrack.disturbances.base.WrenchDisturbance`
        and provide ``declared_bound`` and ``bound_ratio``.

    Examples
    --------
    >>> w = SumOfWrenches([ConstantWrench([1.0, 0, 0]), ConstantWrench([0, 2.0, 0], max_force=1.0)])
    >>> w(0.0, None, None, None, None)[0].tolist()
    [1.0, 2.0, 0.0]
    >>> w.declared_bound()
    '|F| <= 1 N, |tau| <= 0 N m + |F| <= 1 N, |tau| <= 0 N m'
    >>> w.bound_ratio(0.0, None, None, None, None)
    2.0
    """

    parts: Sequence[Any]

    def __post_init__(self) -> None:
        try:
            parts = tuple(take_items("disturbance.parts", self.parts))
        except TypeError:
            raise ConfigError(f"disturbance.parts: expected a list of wrench disturbances, got {describe(self.parts)}") from None
        if not parts:
            raise ConfigError("disturbance.parts: expected at least one wrench disturbance, got []")
        for i, p in enumerate(parts):
            if isinstance(p, (ConstantCurrent, GaussMarkovCurrent, DepthProfileCurrent, type)):
                raise ConfigError(
                    f"disturbance.parts[{i}]: expected a wrench disturbance (force and moment), got "
                    f"{describe(p)} (a current or a class; currents go to simulate(current=...))"
                )
            if not (callable(p) and hasattr(p, "declared_bound") and hasattr(p, "bound_ratio")):
                raise ConfigError(
                    f"disturbance.parts[{i}]: expected a wrench disturbance with declared_bound() and "
                    f"bound_ratio(), got {describe(p)}"
                )
        depth = 1 + max((p._depth for p in parts if isinstance(p, SumOfWrenches)), default=0)
        if depth > MAX_SUM_DEPTH:  # 400 levels had been built, then a bare RecursionError in the run
            raise ConfigError(f"disturbance.parts: sums nested {depth} deep; expected at most {MAX_SUM_DEPTH} "
                              f"(list the parts in one SumOfWrenches: the sum is the same)")
        object.__setattr__(self, "parts", parts)
        object.__setattr__(self, "_depth", depth)

    def __call__(self, t, p_n, R_nb, nu_b, omega_b):
        check_call_time(self, t)
        force = np.zeros(3)
        torque = np.zeros(3)
        for p in self.parts:
            f, tq = p(t, p_n, R_nb, nu_b, omega_b)
            force = force + f
            torque = torque + tq
        return force, torque

    def declared_bound(self) -> str:
        return " + ".join(p.declared_bound() for p in self.parts)

    def bound_ratio(self, t, p_n, R_nb, nu_b, omega_b) -> float:
        return max(float(p.bound_ratio(t, p_n, R_nb, nu_b, omega_b)) for p in self.parts)

