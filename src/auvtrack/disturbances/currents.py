"""Ocean-current fields: :class:`~auvtrack.disturbances.base.CurrentField` members.

A current field returns ``(v_c_n, a_c_n)``: the water velocity at the vehicle in NED
[m/s] and its rate of change along the vehicle's path [m/s^2]. The plant applies the
hydrodynamic terms to ``nu_rel = nu - R^T v_c`` and uses ``a_c_n`` in the added-mass
reaction (:func:`auvtrack.models.plant.body_accelerations`).

Every field also states a *declared bound* and reports its own size relative to it:

* ``declared_bound() -> str``, e.g. ``"|v_c| <= 0.5 m/s"``;
* ``bound_ratio(t, p_n, dp_n) -> float`` (same arguments as ``__call__``): ``<= 1`` when
  the field is inside its declared bound at time ``t``, ``> 1`` outside.

Members
-------
:class:`ConstantCurrent`
    Uniform steady current.
:class:`GaussMarkovCurrent`
    Uniform current whose speed and direction are bounded first-order Gauss-Markov
    (Ornstein-Uhlenbeck) processes, as in uuv_simulator / DAVE.
:class:`DepthProfileCurrent`
    Steady current that varies with depth only (a sheared profile), e.g. read from CSV.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, DimensionError, InputFileError, ParameterError, describe
from ..validation import as_float, as_seed, as_series, as_vector, readonly, real_array, shaped_array
from .base import check_call_time

__all__ = [
    "ConstantCurrent",
    "GaussMarkovChannel",
    "GaussMarkovCurrent",
    "DepthProfileCurrent",
]

_CSV_COLUMNS = ("depth", "north", "east", "down")

MIN_RANGE = 1e-9
"""A Gauss-Markov channel with ``sigma > 0`` needs ``sigma`` at least this [per sqrt(s)] and
``max - min`` above it [m/s or rad] ..."""
MIN_RANGE_OF_VALUE = 1e-12
"""... and above this fraction of ``max(|min|, |max|)`` (the limits' own rounding): a
narrower clip holds the channel at its mean to below any sensor's resolution
(``max = min + 1e-15`` had "completed" with sigma and mu unused). A range narrow against
the spread ``sigma / sqrt(2 mu)`` is a legitimate saturated channel (a bounded random walk)."""


# ---------------------------------------------------------------------------------
# small shared helpers (also used by wrenches.py and noise.py)
# ---------------------------------------------------------------------------------


def _ratio(size: float, bound: float) -> float:
    """``size / bound`` with ``0/0 = 0`` and ``x/0 = inf`` for ``x > 0``."""
    if bound > 0.0:
        return float(size) / bound
    return 0.0 if size <= 0.0 else math.inf


def _g(x: float) -> str:
    return f"{x:.4g}"


def _norm3(v: NDArray[np.float64]) -> float:
    """``|v|`` of a 3-vector as a float, ``inf`` only when ``|v|`` itself overflows.

    The sum of squares (bit-identical to the earlier results) when it is a normal finite
    number; ``math.hypot`` (which scales, so neither overflows nor underflows) otherwise:
    ``float ** 2`` had raised a bare OverflowError for a component of 1e200."""
    x, y, z = float(v[0]), float(v[1]), float(v[2])
    s = x * x + y * y + z * z  # products do not raise: an overflow is inf
    if 1e-290 < s < math.inf:
        return math.sqrt(s)
    return math.hypot(x, y, z)


def _magnitude(name: str, v: NDArray[np.float64]) -> float:
    """``|v|`` for a declared bound (e.g. ``max_speed``); ParameterError naming ``name``
    when it overflows (each component finite, ``[1e308, 1e308, 0]`` is not)."""
    n = _norm3(v)
    if not math.isfinite(n):
        raise ParameterError(f"{name}: expected a vector of finite length, got {describe(v.tolist())} "
                             f"(its length overflows)")
    return n


# ---------------------------------------------------------------------------------
# ConstantCurrent
# ---------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ConstantCurrent:
    """A uniform, steady current.

    Parameters
    ----------
    v_c_n : array_like, shape (3,)
        Current velocity in NED [m/s].
    max_speed : float, optional
        Declared bound on ``|v_c|`` [m/s]; defaults to ``|v_c_n|`` (so the ratio is 1,
        or 0 in still water). A smaller value declares a bound the current exceeds.

    Examples
    --------
    >>> c = ConstantCurrent([0.3, 0.4, 0.0])
    >>> v, a = c(0.0, [0.0, 0.0, 5.0], [1.0, 0.0, 0.0])
    >>> v.tolist(), a.tolist()
    ([0.3, 0.4, 0.0], [0.0, 0.0, 0.0])
    >>> c.declared_bound()
    '|v_c| <= 0.5 m/s'
    >>> ConstantCurrent([0.3, 0.4, 0.0], max_speed=0.25).bound_ratio(0.0)
    2.0
    """

    v_c_n: NDArray[np.float64]
    max_speed: float | None = None

    def __post_init__(self) -> None:
        v = as_vector("ConstantCurrent.v_c_n (current.velocity_n)", self.v_c_n)  # argument and scenario key
        object.__setattr__(self, "v_c_n", v)
        if self.max_speed is None:
            object.__setattr__(self, "max_speed", _magnitude("ConstantCurrent.v_c_n (current.velocity_n)", v))
        else:
            object.__setattr__(self, "max_speed", as_float("current.max_speed", self.max_speed, nonnegative=True))
        object.__setattr__(self, "_zero", readonly(np.zeros(3)))

    def __call__(self, t, p_n=None, dp_n=None):
        check_call_time(self, t)
        return self.v_c_n, self._zero  # type: ignore[attr-defined]

    def declared_bound(self) -> str:
        return f"|v_c| <= {_g(self.max_speed)} m/s"

    def bound_ratio(self, t, p_n=None, dp_n=None) -> float:
        """``|v_c| / max_speed``."""
        return _ratio(_norm3(self.v_c_n), self.max_speed)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------
# Gauss-Markov current
# ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class GaussMarkovChannel:
    """One bounded first-order Gauss-Markov (Ornstein-Uhlenbeck) channel.

    The channel ``x`` follows the stochastic differential equation

        dx = -mu (x - mean) dt + sigma dW,

    with ``W`` a standard Wiener process, sampled exactly on a grid of step ``h``
    (see :meth:`step`) and clipped to ``[min, max]`` after every step.

    Parameters
    ----------
    mean : float
        Value the process relaxes to, in the channel's unit (m/s or rad); also the
        initial value. Must lie in ``[min, max]``.
    sigma : float
        Diffusion intensity, in channel unit per sqrt(second) (e.g. m/s/sqrt(s)): over a
        short time ``h`` the random increment has standard deviation ``sigma sqrt(h)``.
        Without clipping and for ``mu > 0`` the stationary standard deviation is
        ``sigma / sqrt(2 mu)`` (variance ``sigma^2 / (2 mu)``). It is *not* a per-step
        standard deviation, so the statistics do not depend on the grid step.
    mu : float
        Mean-reversion rate [1/s] (inverse correlation time), ``>= 0``. ``mu = 0`` is
        the limiting case of a (clipped) random walk.
    min, max : float
        Finite hard limits of the channel, ``min <= mean <= max``; when ``sigma > 0``,
        ``max - min`` above ``MIN_RANGE`` (1e-9) and ``MIN_RANGE_OF_VALUE`` (1e-12) of ``max(|min|, |max|)``
        (``min = max`` with ``sigma = 0`` is a constant channel, :meth:`constant`).

    Examples
    --------
    >>> ch = GaussMarkovChannel(mean=0.3, sigma=0.02, mu=0.1, min=0.1, max=0.5)
    >>> round(ch.stationary_std, 6)
    0.044721
    >>> GaussMarkovChannel.constant(0.2).sigma
    0.0
    """

    mean: float
    sigma: float
    mu: float
    min: float
    max: float

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mean", as_float("GaussMarkovChannel.mean", self.mean))
        set_(self, "sigma", as_float("GaussMarkovChannel.sigma", self.sigma, nonnegative=True))
        set_(self, "mu", as_float("GaussMarkovChannel.mu", self.mu, nonnegative=True))
        set_(self, "min", as_float("GaussMarkovChannel.min", self.min))
        set_(self, "max", as_float("GaussMarkovChannel.max", self.max))
        if not (self.min <= self.mean <= self.max):
            # the key out of order: min above max (or above the mean) is min's, else mean's (min = 70 > max had blamed mean)
            key = "min" if self.min > self.max or (self.min > self.mean and self.mean <= self.max) else "mean"
            raise ParameterError(
                f"GaussMarkovChannel.{key}: expected min <= mean <= max, got "
                f"min={describe(self.min)}, mean={describe(self.mean)}, max={describe(self.max)}"
            )
        if 0.0 < self.sigma < MIN_RANGE:  # 5e-324 had run "completed" with a channel that never moved
            raise ParameterError(f"GaussMarkovChannel.sigma: {describe(self.sigma)} moves the channel by less than "
                                 f"{MIN_RANGE:g} per sqrt(s); expected 0 (a constant channel) or at least {MIN_RANGE:g}")
        width = self.max - self.min  # the clip holds x within it: sigma and mu had been ignored at 0 or 1e-15
        if self.sigma > 0.0 and not (width > MIN_RANGE and
                                     width > MIN_RANGE_OF_VALUE * max(abs(self.min), abs(self.max))):
            near = (f"equals min, which holds the channel at {self.mean!r} for good" if width == 0.0 else
                    f"is only {width:.3g} above min = {self.min!r}, which holds the channel within that of "
                    f"{self.mean!r}")
            raise ParameterError(
                f"GaussMarkovChannel.max: {describe(self.max)} {near}, so sigma = {describe(self.sigma)} and mu = {describe(self.mu)} are "
                f"never used; expected max - min above {MIN_RANGE:g} and {MIN_RANGE_OF_VALUE:g} of the limits (or "
                f"sigma = 0 for a constant channel)"
            )

    @classmethod
    def constant(cls, value: float) -> "GaussMarkovChannel":
        """A channel frozen at ``value`` (``sigma = 0``, ``min = max = value``)."""
        v = as_float("GaussMarkovChannel.constant: value", value)
        return cls(mean=v, sigma=0.0, mu=0.0, min=v, max=v)

    @property
    def stationary_std(self) -> float:
        """``sigma / sqrt(2 mu)`` of the unclipped process (``inf`` if ``mu = 0 < sigma``)."""
        if self.sigma == 0.0:
            return 0.0
        return math.inf if self.mu == 0.0 else self.sigma / math.sqrt(2.0 * self.mu)

    def coefficients(self, h: float) -> tuple[float, float]:
        """``(a, b)`` of the exact step ``x' = mean + a (x - mean) + b N(0, 1)``.

        ``a = exp(-mu h)`` and ``b = sigma sqrt((1 - exp(-2 mu h)) / (2 mu))``
        (``b = sigma sqrt(h)`` for ``mu = 0``); ``h`` [s] a finite non-negative step.
        """
        h = as_float("GaussMarkovChannel.coefficients: h", h, nonnegative=True)
        if self.mu == 0.0:
            return 1.0, self.sigma * math.sqrt(h)
        return math.exp(-self.mu * h), self.sigma * math.sqrt(-math.expm1(-2.0 * self.mu * h) / (2.0 * self.mu))

    def path(self, normals: NDArray[np.float64], h: float) -> NDArray[np.float64]:
        """Clipped exact-OU path of ``len(normals) + 1`` samples starting at ``mean``, from
        standard normal draws ``normals`` (n,) and a positive step ``h`` [s]."""
        normals = as_series("GaussMarkovChannel.path: normals", normals, min_length=0)
        h = as_float("GaussMarkovChannel.path: h", h, positive=True)
        out = np.empty(len(normals) + 1)
        m, lo, hi = self.mean, self.min, self.max
        x = min(max(m, lo), hi)
        out[0] = x
        a, b = self.coefficients(h)
        if b == 0.0:  # deterministic: x0 = mean is a fixed point
            out[1:] = x
            return out
        for k, z in enumerate(normals.tolist(), start=1):
            x = m + (x - m) * a + b * z
            if x < lo:
                x = lo
            elif x > hi:
                x = hi
            out[k] = x
        return out

    def ratio(self, x: float) -> float:
        """``|x - c| / w`` with ``c``, ``w`` the centre and half-width of ``[min, max]``:
        ``<= 1`` iff ``x`` is within the limits (``0``/``inf`` for a zero-width range)."""
        x = as_float("GaussMarkovChannel.ratio: x", x)
        c, w = 0.5 * (self.min + self.max), 0.5 * (self.max - self.min)
        return _ratio(abs(x - c), w)

    def describe_limits(self, unit: str) -> str:
        return f"[{_g(self.min)}, {_g(self.max)}] {unit}"


def check_gauss_markov_step(step: float, duration: float, mus: dict[str, float], *,
                            duration_key: str = "current.duration") -> None:
    """A grid step ``step`` [s] that samples a Gauss-Markov path over ``duration`` [s]
    (named ``duration_key``): shorter than the duration (one sample would make the current
    constant), and at most every correlation time ``1/mu`` of the channels ``mus``
    (``{"current.speed": mu, ...}``, 1/s), which the path otherwise does not resolve.
    ConfigError naming ``current.step`` otherwise; used by :class:`GaussMarkovCurrent` and
    the scenario's ``[current]``."""
    if not step < duration:  # one sample for the whole run: sigma and mu set and never used
        raise ConfigError(f"current.step: {step:g} s is not shorter than {duration_key} = {duration:g} s, "
                          f"so the current would be constant; expected a step below the duration")
    for name, mu in mus.items():
        if mu > 0 and step > 1.0 / mu:  # 0.5 s against 1/mu = 0.1 s had passed
            from ..errors import apart  # the digits that tell them apart (0.1000001 had read "0.1 ... 0.1 s")

            got, most = apart(step, 1.0 / mu, 4)
            raise ConfigError(f"current.step: {got} s is longer than the correlation time 1/mu = "
                              f"{most} s of {name}, which the sampled path then does not "
                              f"resolve; expected step <= {most} s (or a smaller {name}.mu)")


def _default_psi() -> GaussMarkovChannel:
    return GaussMarkovChannel.constant(0.0)


def _default_gamma() -> GaussMarkovChannel:
    return GaussMarkovChannel.constant(0.0)


@dataclass(frozen=True, eq=False, kw_only=True)
class GaussMarkovCurrent:
    """A uniform current with Gauss-Markov speed and direction (uuv_simulator / DAVE).

    Speed ``s`` [m/s], horizontal angle ``psi`` [rad, from North towards East] and
    vertical angle ``gamma`` [rad, positive when the current has a downward component]
    are independent bounded first-order Gauss-Markov processes
    (:class:`GaussMarkovChannel`), and

        v_c_n = s (cos(gamma) cos(psi), cos(gamma) sin(psi), sin(gamma)).

    The whole path is generated at construction on the grid ``t_k = k * step``,
    ``k = 0..N`` with ``N = ceil(duration / step)``, by the exact Ornstein-Uhlenbeck
    step

        x_{k+1} = mean + (x_k - mean) e^{-mu h} + sigma sqrt((1 - e^{-2 mu h}) / (2 mu)) z_k,

    clipped to ``[min, max]``, from ``x_0 = mean``. The normals ``z`` are
    ``default_rng(SeedSequence(seed)).standard_normal((N, 3))``, columns (speed, psi,
    gamma): the same seed gives the same path, and a longer ``duration`` extends it
    without changing its beginning.

    Between grid points ``v_c_n`` is interpolated linearly in ``t``, so ``a_c_n`` is the
    piecewise-constant slope of that interpolant (the right-hand segment at a grid
    point). The field is uniform in space: ``p_n`` and ``dp_n`` are ignored.

    Parameters
    ----------
    speed : GaussMarkovChannel
        Speed channel [m/s]; requires ``min >= 0``. Its ``max`` is the declared bound on
        ``|v_c|``.
    duration : float
        Length of the generated path [s]; evaluating past the grid raises ConfigError.
    seed : int
        Seed of the ``numpy.random.SeedSequence``.
    horizontal_angle, vertical_angle : GaussMarkovChannel, optional
        ``psi`` and ``gamma`` channels [rad]; default constant 0 (a current to the North).
    step : float, optional
        Grid step ``h`` [s], default 0.1: below ``duration`` and at most every channel's
        correlation time ``1/mu`` (:func:`check_gauss_markov_step`).

    Attributes
    ----------
    times : ndarray (N+1,)
        Grid [s].
    speed_path, horizontal_angle_path, vertical_angle_path : ndarray (N+1,)
        Channel samples [m/s], [rad], [rad].
    velocity_path : ndarray (N+1, 3)
        ``v_c_n`` at the grid points [m/s].

    Notes
    -----
    ``bound_ratio(t)`` is the maximum of three channel ratios at ``t`` (channels
    interpolated linearly like the velocity):

    * speed: ``s / speed.max`` (the current's size against its declared maximum), or
      ``1 + (speed.min - s) / speed.max`` if ``s`` fell below ``speed.min``;
    * each angle: ``|x - c| / w`` with ``c``, ``w`` the centre and half-width of its
      limits (:meth:`GaussMarkovChannel.ratio`).

    Each is ``<= 1`` exactly when its channel is within its limits, so the ratio is
    ``<= 1`` everywhere by construction (clipping; linear interpolation between points
    inside an interval stays inside); also ``|v_c(t)| <= speed.max``.

    Examples
    --------
    >>> cur = GaussMarkovCurrent(
    ...     speed=GaussMarkovChannel(mean=0.3, sigma=0.05, mu=0.2, min=0.0, max=0.5),
    ...     horizontal_angle=GaussMarkovChannel(mean=0.5, sigma=0.05, mu=0.1, min=0.2, max=0.8),
    ...     duration=60.0, seed=7)
    >>> v, a = cur(0.0, None, None)
    >>> bool(np.isclose(np.linalg.norm(v), 0.3))
    True
    >>> cur.declared_bound().split(" (")[0]
    '|v_c| <= 0.5 m/s'
    >>> bool(max(cur.bound_ratio(t) for t in np.linspace(0.0, 60.0, 601)) <= 1.0)
    True
    """

    speed: GaussMarkovChannel
    duration: float
    seed: int
    horizontal_angle: GaussMarkovChannel = field(default_factory=_default_psi)
    vertical_angle: GaussMarkovChannel = field(default_factory=_default_gamma)
    step: float = 0.1

    times: NDArray[np.float64] = field(init=False, repr=False)
    speed_path: NDArray[np.float64] = field(init=False, repr=False)
    horizontal_angle_path: NDArray[np.float64] = field(init=False, repr=False)
    vertical_angle_path: NDArray[np.float64] = field(init=False, repr=False)
    velocity_path: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name in ("speed", "horizontal_angle", "vertical_angle"):
            ch = getattr(self, name)
            if not isinstance(ch, GaussMarkovChannel):
                raise ConfigError(f"current.{name}: expected a GaussMarkovChannel, got {describe(ch)}")
        if self.speed.min < 0.0:
            raise ParameterError(
                f"current.speed.min: expected a non-negative speed [m/s], got {describe(self.speed.min)}"
            )
        set_(self, "duration", as_float("current.duration", self.duration, positive=True))
        set_(self, "step", as_float("current.step", self.step, positive=True))
        set_(self, "seed", as_seed("current.seed", self.seed))
        # step = 1e308 (or 1e15) had given a one-sample path
        check_gauss_markov_step(self.step, self.duration, {f"current.{name}": getattr(self, name).mu for name in
                                                           ("speed", "horizontal_angle", "vertical_angle")})
        steps = self.duration / self.step  # may be inf (1e308 / 0.1): compared before int()
        if not steps <= 50_000_000:
            raise ConfigError(
                f"current.step: expected at most 5e7 grid steps over duration {self.duration} s, "
                f"got step {self.step} s ({steps:.3g} steps)"
            )
        n = max(1, int(math.ceil(steps - 1e-9)))
        rng = np.random.default_rng(np.random.SeedSequence(self.seed))
        z = rng.standard_normal((n, 3))
        h = self.step
        s = self.speed.path(z[:, 0], h)
        psi = self.horizontal_angle.path(z[:, 1], h)
        gam = self.vertical_angle.path(z[:, 2], h)
        cg = np.cos(gam)
        vel = s[:, None] * np.stack([cg * np.cos(psi), cg * np.sin(psi), np.sin(gam)], axis=1)
        slope = np.diff(vel, axis=0) / h
        times = np.arange(n + 1) * h
        for name, arr in (("times", times), ("speed_path", s), ("horizontal_angle_path", psi),
                          ("vertical_angle_path", gam), ("velocity_path", vel)):
            arr.setflags(write=False)
            set_(self, name, arr)
        slope.setflags(write=False)
        set_(self, "_slope", slope)
        set_(self, "_n", n)
        set_(self, "_t_end", float(times[-1]) * (1.0 + 1e-12) + 1e-12)

    # -- evaluation ---------------------------------------------------------------
    def _locate(self, t: float) -> tuple[int, float]:
        t = float(check_call_time(self, t))
        if not (-1e-12 <= t <= self._t_end):  # type: ignore[attr-defined]
            raise ConfigError(
                f"current.duration: the Gauss-Markov path covers t in [0, {_g(float(self.times[-1]))}] s "
                f"(duration {_g(self.duration)} s); got t = {describe(t)} s. Increase current.duration."
            )
        k = min(max(int(t / self.step), 0), self._n - 1)  # type: ignore[attr-defined]
        return k, t - k * self.step

    def __call__(self, t, p_n=None, dp_n=None):
        """``(v_c_n, a_c_n)`` [m/s], [m/s^2] at time ``t`` [s]."""
        k, dt = self._locate(t)
        a = self._slope[k]  # type: ignore[attr-defined]
        return self.velocity_path[k] + a * dt, a.copy()

    def channels(self, t: float) -> tuple[float, float, float]:
        """``(s, psi, gamma)`` at ``t``, each interpolated linearly on the grid."""
        k, dt = self._locate(t)
        f = dt / self.step
        return tuple(  # type: ignore[return-value]
            float(x[k] + (x[k + 1] - x[k]) * f)
            for x in (self.speed_path, self.horizontal_angle_path, self.vertical_angle_path)
        )

    # -- declared bound -----------------------------------------------------------
    def declared_bound(self) -> str:
        sp = self.speed
        return (
            f"|v_c| <= {_g(sp.max)} m/s (speed in {sp.describe_limits('m/s')}, "
            f"horizontal angle in {self.horizontal_angle.describe_limits('rad')}, "
            f"vertical angle in {self.vertical_angle.describe_limits('rad')})"
        )

    def bound_ratio(self, t, p_n=None, dp_n=None) -> float:
        """Max of the speed and angle ratios at ``t`` (see Notes); ``<= 1`` inside."""
        s, psi, gam = self.channels(t)
        sp = self.speed
        r_s = _ratio(s, sp.max) if s >= sp.min else 1.0 + _ratio(sp.min - s, sp.max)
        return max(r_s, self.horizontal_angle.ratio(psi), self.vertical_angle.ratio(gam))


# ---------------------------------------------------------------------------------
# Depth profile
# ---------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class DepthProfileCurrent:
    """A steady current that varies with depth: ``v_c = v_c(z)``, ``z = p_n[2]`` [m, down].

    Each NED component is interpolated linearly between the table's depths (as
    ``numpy.interp``) and held constant above the first and below the last depth. Along
    the path ``a_c_n = dv_c/dz * dz/dt = dv_c/dz * dp_n[2]`` (zero outside the table; at a
    table depth the slope of the segment below is used).

    Parameters
    ----------
    depths : array_like, shape (N,)
        Strictly increasing depths [m], ``N >= 2``.
    velocities_n : array_like, shape (N, 3)
        Current velocity in NED at each depth [m/s].
    max_speed : float, optional
        Declared bound on ``|v_c|`` [m/s]; defaults to the table's largest ``|v_c|``
        (which bounds the interpolant, so the ratio is then ``<= 1``).

    Examples
    --------
    >>> cur = DepthProfileCurrent([0.0, 10.0], [[0.3, 0.0, 0.0], [0.1, 0.0, 0.0]])
    >>> v, a = cur(0.0, [0.0, 0.0, 5.0], [1.0, 0.0, 0.5])
    >>> np.round(v, 12).tolist(), np.round(a, 12).tolist()
    ([0.2, 0.0, 0.0], [-0.01, 0.0, 0.0])
    >>> cur.declared_bound()
    '|v_c| <= 0.3 m/s'
    >>> prof = DepthProfileCurrent.from_csv("current_profile.csv")  # bundled example
    >>> prof.depths.tolist()
    [0.0, 2.0, 5.0, 10.0, 15.0, 20.0]
    """

    depths: NDArray[np.float64]
    velocities_n: NDArray[np.float64]
    max_speed: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        try:
            d = real_array(self.depths)  # not strings, booleans or complex numbers
            V = real_array(self.velocities_n)
        except (TypeError, ValueError):
            raise ConfigError(
                f"current.depths/current.velocities_n: expected numeric arrays, got "
                f"{describe(self.depths)}, {describe(self.velocities_n)}"
            ) from None
        if d.ndim != 1 or d.shape[0] < 2:
            raise DimensionError(f"current.depths: expected at least 2 depths in a 1-D array, got shape {d.shape}")
        if V.shape != (d.shape[0], 3):
            raise DimensionError(
                f"current.velocities_n: expected shape ({d.shape[0]}, 3) (one NED velocity per depth), got {V.shape}"
            )
        if not np.all(np.isfinite(d)):
            raise ParameterError(f"current.depths: expected finite numbers, got {describe(d.tolist())}")
        if not np.all(np.isfinite(V)):
            raise ParameterError(f"current.velocities_n: expected finite numbers, got {describe(V.tolist())}")
        if not np.all(np.diff(d) > 0.0):
            raise ParameterError(f"current.depths: expected strictly increasing depths [m], got {describe(d.tolist())}")
        slope = np.diff(V, axis=0) / np.diff(d)[:, None]
        for arr in (d, V, slope):
            arr.setflags(write=False)
        set_(self, "depths", d)
        set_(self, "velocities_n", V)
        set_(self, "_slope", slope)
        table_max = float(np.max(np.linalg.norm(V, axis=1)))
        set_(self, "_table_max", table_max)
        if self.max_speed is None:
            set_(self, "max_speed", table_max)
        else:
            set_(self, "max_speed", as_float("current.max_speed", self.max_speed, nonnegative=True))

    def _segment(self, z: float) -> int:
        """Index ``k`` with ``depths[k] <= z < depths[k+1]``; -1 above, N-1 at/below the end."""
        return int(np.searchsorted(self.depths, z, side="right")) - 1

    def _velocity(self, z: float) -> NDArray[np.float64]:
        k = self._segment(z)
        if k < 0:
            return self.velocities_n[0].copy()
        if k >= len(self.depths) - 1:
            return self.velocities_n[-1].copy()
        return self.velocities_n[k] + self._slope[k] * (z - self.depths[k])  # type: ignore[attr-defined]

    def _gradient(self, z: float) -> NDArray[np.float64]:
        k = self._segment(z)
        if k < 0 or k >= len(self.depths) - 1:
            return np.zeros(3)
        return self._slope[k].copy()  # type: ignore[attr-defined]

    @staticmethod
    def _depth(method: str, z: Any) -> float:
        """``z`` as a finite depth [m] (a float is the fast path); ConfigError /
        ParameterError naming ``DepthProfileCurrent.<method>: z`` otherwise."""
        if type(z) is float and math.isfinite(z):
            return z
        return as_float(f"DepthProfileCurrent.{method}: z", z)

    def velocity(self, z: float) -> NDArray[np.float64]:
        """``v_c_n(z)`` [m/s] at depth ``z`` [m] (a finite real number)."""
        return self._velocity(self._depth("velocity", z))

    def gradient(self, z: float) -> NDArray[np.float64]:
        """``dv_c_n/dz`` [1/s] at depth ``z`` [m] (zero outside the table)."""
        return self._gradient(self._depth("gradient", z))

    def __call__(self, t, p_n, dp_n):
        """``(v_c_n, a_c_n)`` [m/s], [m/s^2] at position ``p_n`` (3,) [m] moving at ``dp_n``
        (3,) [m/s]; a NaN state gives NaN or held values (the loop detects the divergence)."""
        check_call_time(self, t)
        if type(p_n) is not np.ndarray or p_n.shape != (3,) or p_n.dtype.kind != "f":  # the loop's case inline
            p_n = shaped_array("DepthProfileCurrent: p_n", p_n, (3,))
        if type(dp_n) is not np.ndarray or dp_n.shape != (3,) or dp_n.dtype.kind != "f":
            dp_n = shaped_array("DepthProfileCurrent: dp_n", dp_n, (3,))
        z = float(p_n[2])
        return self._velocity(z), self._gradient(z) * float(dp_n[2])

    def declared_bound(self) -> str:
        return f"|v_c| <= {_g(self.max_speed)} m/s"

    def bound_ratio(self, t, p_n, dp_n=None) -> float:
        """``|v_c(z)| / max_speed``."""
        z = float(shaped_array("DepthProfileCurrent.bound_ratio: p_n", p_n, (3,))[2])
        return _ratio(_norm3(self._velocity(z)), self.max_speed)  # type: ignore[arg-type]

    @classmethod
    def from_csv(cls, path: str | Path, *, max_speed: float | None = None) -> "DepthProfileCurrent":
        """Read a profile from CSV with a header row ``depth, north, east, down``.

        Units: depth [m, positive down], velocity components [m/s] in NED. Columns may
        appear in any order; blank lines and text after ``#`` are ignored. A bare file
        name that does not exist is looked up among the bundled scenario files
        (``auvtrack/scenarios``).
        """
        from ..io.files import as_path

        p = as_path("depth profile", path, error=InputFileError)  # not bytes, None or a number
        if not p.is_file() and p.parent == Path("."):
            from importlib import resources

            bundled = Path(str(resources.files("auvtrack") / "scenarios" / p.name))
            if bundled.is_file():
                p = bundled
        from ..io.files import MAX_CSV_BYTES, MAX_CSV_ROWS, csv_number, read_text

        origin = str(p)
        text = read_text(p, "depth profile", MAX_CSV_BYTES)  # InputFileError: missing, not a file, not UTF-8
        lines = []
        for lineno, raw in enumerate(text.splitlines(), start=1):
            text = raw.split("#", 1)[0].strip()
            if text:
                lines.append((lineno, text))
        if not lines:
            raise ConfigError(f"{origin}: expected a header row {', '.join(_CSV_COLUMNS)}, got an empty file")
        if len(lines) > MAX_CSV_ROWS + 1:
            raise ConfigError(f"{origin}: {len(lines) - 1} data rows, more than the limit of {MAX_CSV_ROWS}")
        head_no, head = lines[0]
        try:
            header = [h.strip().lower() for h in next(csv.reader(io.StringIO(head)))]
        except csv.Error as exc:  # a field past csv's 131,072-character limit
            raise ConfigError(f"{origin}: line {head_no}: not a CSV header row ({exc})") from None
        unknown = [h for h in header if h not in _CSV_COLUMNS]
        if unknown:
            raise ConfigError(
                f"{origin}: line {head_no}: unknown column(s) {unknown}; expected the columns {list(_CSV_COLUMNS)}"
            )
        if len(set(header)) != len(header) or set(header) != set(_CSV_COLUMNS):
            raise ConfigError(
                f"{origin}: line {head_no}: expected each of the columns {list(_CSV_COLUMNS)} exactly once, got {header}"
            )
        idx = [header.index(c) for c in _CSV_COLUMNS]
        rows = []
        for lineno, text in lines[1:]:
            try:
                cells = [c.strip() for c in next(csv.reader(io.StringIO(text)))]
            except csv.Error as exc:  # e.g. a cell longer than the csv module's field limit
                raise ConfigError(f"{origin}: line {lineno}: not a CSV row ({exc})") from None
            if len(cells) != len(header):
                raise ConfigError(f"{origin}: line {lineno}: expected {len(header)} values, got {len(cells)}: {describe(text)}")
            try:
                vals = [csv_number(cells[i]) for i in idx]
            except ValueError:
                raise ConfigError(f"{origin}: line {lineno}: expected numbers, got {describe(text)}") from None
            if not all(math.isfinite(v) and abs(v) < 1e150 for v in vals):  # (their squares must stay finite)
                raise ParameterError(f"{origin}: line {lineno}: expected finite numbers of physical size, got "
                                     f"{describe(text)}")
            rows.append(vals)
        if len(rows) < 2:
            raise ConfigError(f"{origin}: expected at least 2 data rows (depths), got {len(rows)}")
        data = np.array(rows)
        try:
            return cls(data[:, 0], data[:, 1:4], max_speed=max_speed)
        except ParameterError as exc:
            raise type(exc)(f"{origin}: {exc}") from None

    def replace(self, **changes: Any) -> "DepthProfileCurrent":
        """A validated copy with some fields changed."""
        return dataclasses.replace(self, **changes)
