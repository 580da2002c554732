"""Validated gains of the tracking law (8)-(9) and the attitude shaping function Phi.

``K = diag(k1, k2, k3)`` with distinct positive entries (errata: Lemma 1 needs only
distinct k_i; any order is accepted), ``L_nu``, ``L_Omega`` and ``N`` symmetric positive
definite. ``Phi`` is C2 with ``Phi(0) = 0`` and ``Phi' > 0`` (errata: the class-K bound on
Phi' of the paper contradicts Phi'(0) > 0 and is dropped).

Extension (not in the paper): the position potential ``x'N x/2`` of (12), whose gradient
``N x`` enters (8) as ``Q^T N x``, is an object ``U`` (:class:`QuadraticPotential`, the
default, or :class:`SaturatedPotential`, whose gradient is bounded); (12) uses ``U(x)`` and
(8) uses ``Q^T grad U(x)``. Any C2, positive definite, radially unbounded ``U`` keeps
``V' = -v'L_nu v - w'L_Om w`` exact because ``d/dt U(x) = grad U . Q v`` (4). See
docs/bounded_law.md.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, ConfigError, DimensionError, GainError, ParameterError, describe
from ..validation import as_float, real_array
from ..validation import spd_matrix as _spd
from . import checks
from ..conventions import NOT_NUMBERS

__all__ = ["AttitudeShaping", "LinearShaping", "LogShaping", "PositionPotential", "QuadraticPotential",
           "SaturatedPotential", "GeometricGains", "spd_matrix", "morse_gradient_max", "check_gains"]


class AttitudeShaping(Protocol):
    """The function Phi of Section III-B: C2, Phi(0) = 0, Phi' > 0."""

    def phi(self, s: float) -> float: ...

    def dphi(self, s: float) -> float: ...

    def dphi_max(self, s_max: float) -> float:
        """``sup Phi'(s)`` over ``0 <= s <= s_max`` (used by the declared torque bound)."""
        ...


GAIN_RANGE = (1e-12, 1e12)
"""Smallest and largest accepted gain (entries of K, eigenvalues of L_nu, L_omega, N) in SI
units: beyond them the products of the law (8)-(9) lose all precision or overflow."""


SCALE_RANGE = GAIN_RANGE
"""Smallest and largest accepted :class:`SaturatedPotential` scale ``s`` [sqrt(N m)]: ``s^2``
[J] then lies in ``[1e-24, 1e24]`` and never overflows or underflows (``s = 1.4e154`` had
made ``s**2`` raise OverflowError, ``s = 1e-200`` had made ``U(0)`` NaN), and with ``N`` in
:data:`GAIN_RANGE` the force bound ``sqrt(lambda_max(N)) s`` is within ``[1e-18, 1e18]`` N,
beyond any thrust (:data:`~auvtrack.models.params.MAX_THRUST` is 1e6 N): a larger ``s``
bounds nothing, use :class:`QuadraticPotential`."""


def _positive(name: str, value: Any, unit: str) -> float:
    """A positive finite float, not a bool or a string (GainError naming ``name``)."""
    try:
        return as_float(name, value, positive=True)
    except ConfigError:
        raise GainError(f"{name}: expected a positive finite number [{unit}], got {describe(value)}") from None


def _gain_vector(name: str, value: Any) -> NDArray[np.float64]:
    """3 real positive finite numbers within :data:`GAIN_RANGE` (GainError / DimensionError)."""
    try:
        k = real_array(value)
    except (TypeError, ValueError):
        raise GainError(f"{name}: expected 3 distinct positive numbers, got {describe(value)}") from None
    if k.shape != (3,):
        raise DimensionError(f"{name}: expected 3 numbers (k1, k2, k3), got shape {k.shape}")
    lo, hi = GAIN_RANGE
    if not np.all(np.isfinite(k)) or np.any(k < lo) or np.any(k > hi):
        raise GainError(f"{name}: expected positive finite numbers in [{lo:g}, {hi:g}] N m, got {k.tolist()}")
    return k


def _argument(owner: str, s: Any):
    """The shaping's argument ``s = tr(K - K Q)`` (12): a real number or array (a float as it
    is: the per-step path). Its sign is not tested (an integrator stage slightly off SO(3)
    gives ``s`` of order -1e-16)."""
    if type(s) is float or type(s) is np.float64:
        return s
    try:
        a = real_array(s)  # before np.ndim, which raised ValueError on a list nested deeper than 64
        return a if a.ndim else float(a)
    except TypeError:
        raise ArgumentTypeError(f"{owner}: s: expected the argument tr(K - KQ) of Phi (real numbers), "
                                f"got {describe(s)}") from None


def _extent(owner: str, name: str, value: Any) -> float:
    """A bound ``>= 0`` that may be infinite (``x_max``, ``s_max``); NaN is refused."""
    if isinstance(value, NOT_NUMBERS) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise ArgumentTypeError(f"{owner}: {name}: expected a non-negative number or inf, got {describe(value)}")
    try:
        x = float(value)
    except OverflowError:
        x = math.inf  # an integer beyond the float range bounds nothing
    if not x >= 0.0:
        raise ParameterError(f"{owner}: {name}: expected a non-negative number or inf, got {describe(value)}")
    return x


def _x_and_N(owner: str, x: Any, N: Any) -> tuple[NDArray, NDArray]:
    """A position error ``x`` (3,) [m] and the gain ``N`` (3, 3) [N/m] of a potential."""
    return checks.array(owner, "x", x, (3,)), checks.array(owner, "N", N, (3, 3))


def morse_gradient_max(K: NDArray) -> float:
    """``max over Q in SO(3) of |S(Q)| = tr K - min_i k_i`` [same unit as K].

    ``S(Q)`` is the Morse gradient of (7). The maximum is attained at the rotations by
    ``+-pi/2`` about the axis ``e_j`` of the smallest ``k_j``. Derivation (docs/bounded_law.md):
    ``u . S(Q) = -tr(hat(u) K Q)`` so, by von Neumann's trace inequality on SO(3),
    ``max_Q |S| = max_|u|=1 ||hat(u) K||_*``; with ``c_l = u_l^2`` the nuclear norm squared is
    ``sum k^2 - sum c_l k_l^2 + 2 sqrt(sum c_l p_l^2)`` (``p_l`` the product of the other two
    k), concave on the simplex and maximal at the vertex of the smallest k, where it is
    ``(k_i + k_j)^2``.

    Parameters
    ----------
    K : array (3,) of positive numbers ``(k1, k2, k3)`` [N m]

    Returns
    -------
    float
    """
    k = _gain_vector("morse_gradient_max.K", K)
    return float(np.sum(k) - np.min(k))


@dataclass(frozen=True)
class LinearShaping:
    """``Phi(s) = s`` (the default; errata)."""

    kind: str = field(default="linear", init=False)

    def phi(self, s):
        return _argument("LinearShaping.phi", s)

    def dphi(self, s):
        s = _argument("LinearShaping.dphi", s)
        return 1.0 if np.ndim(s) == 0 else np.ones_like(s)

    def dphi_max(self, s_max: float) -> float:
        """``Phi' = 1`` everywhere."""
        _extent("LinearShaping.dphi_max", "s_max", s_max)
        return 1.0


@dataclass(frozen=True)
class LogShaping:
    """``Phi(s) = a log(1 + s/a)``: ``Phi' = 1/(1 + s/a)`` in (0, 1], so the Morse torque
    ``Phi' S(Q)`` shrinks at large attitude errors; ``a`` [same unit as K] sets the knee."""

    scale: float = 1.0
    kind: str = field(default="log", init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "scale", _positive("LogShaping.scale", self.scale, "same unit as K"))

    def _s(self, method: str, s):
        """``s`` above ``-scale`` (where log(1 + s/a) ends); ``s = tr(K - KQ) >= 0`` up to rounding."""
        s = _argument(f"LogShaping.{method}", s)
        if not np.all(np.asarray(s) > -self.scale):
            raise ParameterError(f"LogShaping.{method}: s: expected the argument tr(K - KQ) >= 0 of Phi (at least "
                                 f"above -scale = {-self.scale:g}), got {describe(s)}")
        return s

    def phi(self, s):
        return self.scale * np.log1p(self._s("phi", s) / self.scale)

    def dphi(self, s):
        return 1.0 / (1.0 + self._s("dphi", s) / self.scale)

    def dphi_max(self, s_max: float) -> float:
        """``Phi'`` is decreasing, so its supremum on ``[0, s_max]`` is ``Phi'(0) = 1``."""
        _extent("LogShaping.dphi_max", "s_max", s_max)
        return float(self.dphi(0.0))


class PositionPotential(Protocol):
    """A position potential ``U(x)`` replacing ``x'N x/2`` in (12) (extension, not in the paper).

    Requirements: C2, ``U(0) = 0``, positive definite, radially unbounded, ``grad U(0) = 0``
    with Hessian ``N`` at 0 (so the linearisation about the reference is unchanged).
    ``x`` is the position error [m] of (4), shape (3,); ``N`` [N/m] the SPD stiffness.
    """

    kind: str

    def value(self, x: NDArray, N: NDArray) -> float: ...

    def gradient(self, x: NDArray, N: NDArray) -> NDArray: ...

    def rate(self, x: NDArray, dx: NDArray, N: NDArray) -> float: ...

    def gradient_bound(self, N: NDArray, x_max: float = math.inf) -> float: ...


@dataclass(frozen=True)
class QuadraticPotential:
    """``U(x) = x'N x/2``, ``grad U = N x``: the paper's potential of (12) and (8) (the default)."""

    kind: str = field(default="quadratic", init=False)

    def value(self, x, N):
        """``x'N x/2`` [J] (12)."""
        x, N = _x_and_N("QuadraticPotential.value", x, N)
        return 0.5 * x @ N @ x

    def gradient(self, x, N):
        """``N x`` [N], shape (3,) (8)."""
        x, N = _x_and_N("QuadraticPotential.gradient", x, N)
        return N @ x

    def rate(self, x, dx, N):
        """``dU/dt = x'N x'`` [W] for ``dx = x'`` [m/s]."""
        x, N = _x_and_N("QuadraticPotential.rate", x, N)
        return x @ N @ checks.array("QuadraticPotential.rate", "dx", dx, (3,))

    def hessian(self, x, N):
        """``N`` [N/m], shape (3, 3)."""
        x, N = _x_and_N("QuadraticPotential.hessian", x, N)
        return np.array(N, dtype=float)

    def gradient_bound(self, N, x_max: float = math.inf) -> float:
        """``max_{|x| <= x_max} |N x| = lambda_max(N) x_max`` [N] (infinite for unbounded x)."""
        N = spd_matrix("QuadraticPotential.gradient_bound: N", N)
        x_max = _extent("QuadraticPotential.gradient_bound", "x_max", x_max)
        lam = float(np.linalg.eigvalsh(N)[-1])
        return lam * x_max if math.isfinite(x_max) else math.inf


@dataclass(frozen=True)
class SaturatedPotential:
    """``U(x) = s^2 (sqrt(1 + x'N x/s^2) - 1)`` with ``grad U = N x / sqrt(1 + x'N x/s^2)``.

    Extension (not in the paper). ``U`` is C-infinity, positive definite, strictly convex
    (Hessian ``>= N / (1 + x'Nx/s^2)^(3/2)``), radially unbounded (``U ~ s sqrt(x'Nx)``), and
    equals ``x'N x/2`` to second order at 0. Its gradient is bounded:
    ``|grad U(x)| < sqrt(lambda_max(N)) s`` for all x (the supremum, approached along the top
    eigenvector of N as ``|x| -> infinity``), and for ``|x| <= x_max``
    ``|grad U| <= lambda_max x_max / sqrt(1 + lambda_max x_max^2 / s^2)`` (attained).

    Parameters
    ----------
    scale : float
        ``s`` [sqrt(J) = sqrt(N m)] in :data:`SCALE_RANGE` ``[1e-12, 1e12]``: ``s^2`` is the
        potential energy ``x'N x`` at which the potential turns from quadratic to linear.
        The force bound is ``sqrt(lambda_max(N)) s`` [N]; :meth:`for_force_bound` picks ``s``
        from it. Beyond the range ``s^2`` overflows or underflows (GainError naming
        ``SaturatedPotential.scale``).
    """

    scale: float
    kind: str = field(default="saturated", init=False)

    def __post_init__(self) -> None:
        scale = _positive("SaturatedPotential.scale", self.scale, "sqrt(N m)")
        lo, hi = SCALE_RANGE
        if not lo <= scale <= hi:  # 1.4e154 had overflowed s**2 in value()/gradient() (a bare OverflowError)
            raise GainError(f"SaturatedPotential.scale: expected a scale in [{lo:g}, {hi:g}] sqrt(N m) "
                            f"(SCALE_RANGE: s^2 stays within the float range; for no bound use "
                            f"QuadraticPotential), got {describe(self.scale)}")
        object.__setattr__(self, "scale", scale)

    @classmethod
    def for_force_bound(cls, force: float, N: Any) -> "SaturatedPotential":
        """The potential whose gradient bound ``sqrt(lambda_max(N)) s`` equals ``force`` [N]."""
        force = _positive("SaturatedPotential.for_force_bound.force", force, "N")
        lam = float(np.linalg.eigvalsh(spd_matrix("SaturatedPotential.for_force_bound.N", N))[-1])
        scale = force / math.sqrt(lam)
        lo, hi = SCALE_RANGE
        if not lo <= scale <= hi:
            raise GainError(f"SaturatedPotential.for_force_bound.force: {describe(force)} N with lambda_max(N) = {lam:.3g} N/m "
                            f"gives the scale force/sqrt(lambda_max) = {describe(scale)}; expected a force for which it is "
                            f"in [{lo:g}, {hi:g}] sqrt(N m) (SCALE_RANGE)")
        return cls(scale)

    def _root(self, x, N):
        return np.sqrt(1.0 + (x @ N @ x) / self.scale**2)

    def value(self, x, N):
        """``s^2 (sqrt(1 + x'N x/s^2) - 1)`` [J], computed without cancellation."""
        x, N = _x_and_N("SaturatedPotential.value", x, N)
        q = x @ N @ x
        return q / (1.0 + self._root(x, N))  # = s^2 (r - 1), since (r - 1)(r + 1) = q/s^2

    def gradient(self, x, N):
        """``N x / sqrt(1 + x'N x/s^2)`` [N], shape (3,)."""
        x, N = _x_and_N("SaturatedPotential.gradient", x, N)
        return (N @ x) / self._root(x, N)

    def rate(self, x, dx, N):
        """``grad U(x) . dx`` [W]."""
        return self.gradient(x, N) @ checks.array("SaturatedPotential.rate", "dx", dx, (3,))

    def hessian(self, x, N):
        """``N/r - (N x)(N x)' / (s^2 r^3)`` with ``r = sqrt(1 + x'N x/s^2)`` [N/m]."""
        x, N = _x_and_N("SaturatedPotential.hessian", x, N)
        r = self._root(x, N)
        g = N @ x
        return N / r - np.outer(g, g) / (self.scale**2 * r**3)

    def gradient_bound(self, N, x_max: float = math.inf) -> float:
        """``sup_{|x| <= x_max} |grad U| = lambda_max x_max / sqrt(1 + lambda_max x_max^2/s^2)``
        [N]; ``sqrt(lambda_max(N)) s`` for ``x_max = inf`` (a supremum, not attained)."""
        N = spd_matrix("SaturatedPotential.gradient_bound: N", N)
        x_max = _extent("SaturatedPotential.gradient_bound", "x_max", x_max)
        lam = float(np.linalg.eigvalsh(N)[-1])
        if not math.isfinite(x_max):
            return math.sqrt(lam) * self.scale
        u = math.sqrt(lam) * x_max / self.scale  # the bound is sqrt(lam) s u / sqrt(1 + u^2)
        return math.sqrt(lam) * self.scale * (1.0 if u > 1e150 else u / math.sqrt(1.0 + u * u))


def spd_matrix(name: str, value: Any):
    """A gain matrix: :func:`auvtrack.validation.spd_matrix` raising :class:`GainError`."""
    return _spd(name, value, error=GainError)


@dataclass(frozen=True, eq=False)
class GeometricGains:
    """Gains of the control law (8)-(9).

    Parameters
    ----------
    K : 3 distinct positive numbers ``(k1, k2, k3)`` [N m] (Morse function weights); every
        gain (entries of K, eigenvalues of L_nu, L_omega, N) lies in :data:`GAIN_RANGE`
        ``[1e-12, 1e12]`` (SI units)
    L_nu : SPD 3x3 (or 3 diagonal entries / scalar) [N s/m], translational damping
    L_omega : SPD [N m s], rotational damping
    N : SPD [N/m], position stiffness
    shaping : Phi, :class:`LinearShaping` (default) or :class:`LogShaping`
    potential : position potential U (extension), :class:`QuadraticPotential` (default,
        the paper's ``x'N x/2``) or :class:`SaturatedPotential` (bounded gradient)

    Examples
    --------
    >>> g = GeometricGains(K=[1.0, 2.0, 3.0], L_nu=10.0, L_omega=[1, 1, 1], N=5.0)
    >>> g.K.tolist()
    [1.0, 2.0, 3.0]
    """

    K: NDArray[np.float64]
    L_nu: NDArray[np.float64]
    L_omega: NDArray[np.float64]
    N: NDArray[np.float64]
    shaping: Any = field(default_factory=LinearShaping)
    potential: Any = field(default_factory=QuadraticPotential)

    def __post_init__(self) -> None:
        k = _gain_vector("GeometricGains.K", self.K)
        ks = np.sort(k)
        gaps = np.diff(ks)
        if np.any(gaps <= 1e-9 * ks[-1]):
            i = int(np.argmin(gaps))
            raise GainError(
                f"GeometricGains.K: expected distinct k_i (Lemma 1: equal weights make the critical "
                f"points of tr(K - KQ) non-isolated) whose gaps exceed 1e-9 x the largest, got {k.tolist()}: "
                f"{ks[i]:g} and {ks[i + 1]:g} are closer than {1e-9 * ks[-1]:.3g}"
            )
        k.setflags(write=False)
        object.__setattr__(self, "K", k)
        lo, hi = GAIN_RANGE
        for name, unit in (("L_nu", "N s/m"), ("L_omega", "N m s"), ("N", "N/m")):
            m = spd_matrix(f"GeometricGains.{name}", getattr(self, name))
            big = float(np.abs(m).max())
            eig = np.linalg.eigvalsh(m / big) * big  # scaled: no overflow for entries near 1e308
            if eig[0] < lo or eig[-1] > hi:
                raise GainError(f"GeometricGains.{name}: expected eigenvalues in [{lo:g}, {hi:g}] {unit}, "
                                f"got {[float(f'{e:.6g}') for e in eig]}")
            object.__setattr__(self, name, m)
        for name in ("shaping", "potential"):
            if isinstance(getattr(self, name), type):
                raise GainError(f"GeometricGains.{name}: expected an instance (e.g. LogShaping(1.0)), "
                                f"got the class {getattr(self, name).__name__}")
        if not (hasattr(self.shaping, "phi") and hasattr(self.shaping, "dphi")):
            raise GainError(f"GeometricGains.shaping: expected an AttitudeShaping, got {describe(self.shaping)}")
        if not all(hasattr(self.potential, m) for m in ("value", "gradient", "rate")):
            raise GainError(f"GeometricGains.potential: expected a PositionPotential (QuadraticPotential or "
                            f"SaturatedPotential), got {describe(self.potential)}")


def check_gains(owner: str, value: Any) -> GeometricGains:
    """``value`` if it is a :class:`GeometricGains`, else ArgumentTypeError naming ``owner: gains``."""
    if not isinstance(value, GeometricGains):
        raise ArgumentTypeError(f"{owner}: gains: expected a GeometricGains, got {describe(value)}")
    return value
