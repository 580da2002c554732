"""Measurement noise on the state the controller sees.

:class:`MeasurementNoise` is the immutable description (standard deviations and a seed);
:meth:`MeasurementNoise.sampler` returns a fresh stateful :class:`NoiseSampler` that
corrupts measurements one after the other from its own
``numpy.random.default_rng(SeedSequence(seed))`` (no global random state).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, DimensionError, ParameterError, describe
from ..geometry import exp_so3
from ..validation import as_seed, real_array, shaped_array
from .currents import _g

__all__ = ["MeasurementNoise", "NoiseSampler"]

MAX_ATTITUDE_STD = 2.0 * np.pi
"""Largest attitude noise standard deviation [rad] (the scenario's 360 deg)."""

_FIELDS = (
    ("position_std", "m"),
    ("attitude_std", "rad"),
    ("velocity_std", "m/s"),
    ("angular_velocity_std", "rad/s"),
)


def _std3(name: str, value: object) -> NDArray[np.float64]:
    try:
        a = real_array(value)  # not "1", True or 1+0j
    except (TypeError, ValueError):
        raise ConfigError(f"noise.{name}: expected a number or 3 numbers, got {describe(value)}") from None
    if a.shape == ():
        a = np.full(3, float(a))
    if a.shape != (3,):
        raise DimensionError(f"noise.{name}: expected a number or 3 numbers, got shape {a.shape}")
    if not (np.all(np.isfinite(a)) and np.all(a >= 0.0)):
        raise ParameterError(f"noise.{name}: expected non-negative finite standard deviations, got {a.tolist()}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class MeasurementNoise:
    """Independent zero-mean Gaussian noise on position, attitude and velocities.

    A measurement ``(p_n, R_nb, nu_b, omega_b)`` becomes

        (p_n + n_p,  R_nb exp(n_theta),  nu_b + n_nu,  omega_b + n_omega),

    with ``n_theta`` a rotation vector in the body frame (right perturbation), and each
    component of each ``n`` independent with the given standard deviation.

    Parameters
    ----------
    position_std : float or array_like (3,)
        Standard deviation of ``n_p`` per NED axis [m].
    attitude_std : float or array_like (3,)
        Standard deviation of ``n_theta`` per body axis [rad], at most ``MAX_ATTITUDE_STD``
        (2 pi).
    velocity_std : float or array_like (3,)
        Standard deviation of ``n_nu`` per body axis [m/s].
    angular_velocity_std : float or array_like (3,)
        Standard deviation of ``n_omega`` per body axis [rad/s].
    seed : int
        Seed of the ``numpy.random.SeedSequence`` every sampler starts from.

    Examples
    --------
    >>> noise = MeasurementNoise(0.01, 0.002, 0.005, 0.001, seed=3)
    >>> a, b = noise.sampler(), noise.sampler()
    >>> x = (np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))
    >>> pa, Ra, _, _ = a.corrupt(*x)
    >>> pb, Rb, _, _ = b.corrupt(*x)
    >>> bool(np.array_equal(pa, pb) and np.array_equal(Ra, Rb))
    True
    >>> bool(np.allclose(Ra.T @ Ra, np.eye(3)))
    True
    """

    position_std: NDArray[np.float64]
    attitude_std: NDArray[np.float64]
    velocity_std: NDArray[np.float64]
    angular_velocity_std: NDArray[np.float64]
    seed: int

    def __post_init__(self) -> None:
        for name, _unit in _FIELDS:
            object.__setattr__(self, name, _std3(name, getattr(self, name)))
        if not np.all(self.attitude_std <= MAX_ATTITUDE_STD):  # 1e200 rad: "completed" in one engine, not the other
            raise ParameterError(f"noise.attitude_std: expected at most 2 pi = {MAX_ATTITUDE_STD:.6g} rad per axis (a "
                                 f"full turn: a larger spread is already a uniformly random attitude), got "
                                 f"{self.attitude_std.tolist()}")
        object.__setattr__(self, "seed", as_seed("noise.seed", self.seed))

    def sampler(self) -> "NoiseSampler":
        """A fresh sampler; every sampler of this object yields the same sequence."""
        return NoiseSampler(self)

    def declared_bound(self) -> str:
        """Text description (Gaussian noise has no hard bound)."""
        parts = []
        for name, unit in _FIELDS:
            v = getattr(self, name)
            text = _g(float(v[0])) if np.all(v == v[0]) else "(" + ", ".join(_g(float(x)) for x in v) + ")"
            parts.append(f"{name.removesuffix('_std').replace('_', ' ')} {text} {unit}")
        return "Gaussian measurement noise, std: " + ", ".join(parts)


class NoiseSampler:
    """Stateful sampler of a :class:`MeasurementNoise` (create with ``noise.sampler()``).

    Each :meth:`corrupt` draws 12 standard normals from the sampler's generator in the
    order ``n_p (3), n_theta (3), n_nu (3), n_omega (3)``, scaled by the stds.

    Examples
    --------
    >>> s = MeasurementNoise(0.0, 0.0, 0.1, 0.0, seed=1).sampler()
    >>> p, R, nu, om = s.corrupt(np.ones(3), np.eye(3), np.zeros(3), np.zeros(3))
    >>> p.tolist(), bool(np.array_equal(R, np.eye(3))), bool(np.any(nu != 0.0))
    ([1.0, 1.0, 1.0], True, True)
    >>> s.count
    1
    """

    def __init__(self, noise: MeasurementNoise) -> None:
        if not isinstance(noise, MeasurementNoise):
            raise ConfigError(f"noise: expected a MeasurementNoise, got {describe(noise)}")
        self.noise = noise
        self._rng = np.random.default_rng(np.random.SeedSequence(noise.seed))
        self._std = np.concatenate(
            [noise.position_std, noise.attitude_std, noise.velocity_std, noise.angular_velocity_std]
        )
        self.count = 0

    def corrupt(
        self,
        p_n: NDArray[np.float64],
        R_nb: NDArray[np.float64],
        nu_b: NDArray[np.float64],
        omega_b: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Noisy copies ``(p', R', nu', omega')`` (inputs untouched); ``R'`` is a rotation."""
        # shaped_array: float ndarrays pass as they are (the loop's case); "1", True, 1+0j
        # and wrong shapes raise ConfigError / DimensionError naming the argument
        p = shaped_array("NoiseSampler.corrupt: p_n", p_n, (3,))
        R = shaped_array("NoiseSampler.corrupt: R_nb", R_nb, (3, 3))
        nu = shaped_array("NoiseSampler.corrupt: nu_b", nu_b, (3,))
        om = shaped_array("NoiseSampler.corrupt: omega_b", omega_b, (3,))
        n = self._rng.standard_normal(12) * self._std
        self.count += 1
        return p + n[0:3], R @ exp_so3(n[3:6]), nu + n[6:9], om + n[9:12]
