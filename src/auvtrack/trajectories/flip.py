"""A large attitude manoeuvre: rest-to-rest rotation about a fixed body axis.

``R_nr(t) = R0 exp(theta(t) hat(a))`` with a fixed unit axis ``a`` (body frame) and a
septic rest-to-rest profile ``theta(t) = theta_f s(tau)``, ``tau = (t - t_start)/T``
clipped to [0, 1], ``s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7``: s and its
first three derivatives are 0 at tau = 0, s = 1 and the derivatives 0 at tau = 1, so
theta is C^3 and the reference torque ``J omega_r'`` starts and ends smoothly. Because
``hat(a)`` commutes with ``exp(theta hat(a))``, eq. (3) gives exactly
``omega_r = theta' a`` and ``omega_r' = theta'' a``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ..errors import ParameterError, describe
from ..geometry import cross, exp_so3
from ..validation import as_float, as_rotation, as_vector, set_field
from .base import MAX_COORDINATE, MAX_RATE, MAX_TIME, ReferenceSample, Trajectory, check_limit, check_sample_time

__all__ = ["AttitudeFlip", "septic_profile"]

_DS_PEAK = 35.0 / 16.0
"""Peak of ds/dtau = 140 tau^3 (1 - tau)^3, at tau = 1/2: the flip's peak rate is
``_DS_PEAK |theta_final| / duration``."""
_DDS_PEAK = 84.0 * math.sqrt(5.0) / 25.0
"""Peak of |d2s/dtau2| = 420 tau^2 (1 - tau)^2 |1 - 2 tau|, at tau = (5 -+ sqrt 5) / 10
(7.513): the flip's peak angular acceleration is ``_DDS_PEAK |theta_final| / duration^2``."""


def septic_profile(tau: float) -> tuple[float, float, float]:
    """``(s, ds/dtau, d2s/dtau2)`` of the septic rest-to-rest profile, tau clipped to [0, 1]
    (a real number, not NaN: ConfigError / ParameterError naming ``tau``)."""
    if type(tau) is not float or not -math.inf < tau < math.inf:  # the sample path: a finite float
        tau = as_float("septic_profile: tau", tau)
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    t2 = tau * tau
    t3 = t2 * tau
    s = t2 * t2 * (35.0 - 84.0 * tau + 70.0 * t2 - 20.0 * t3)
    ds = t3 * (140.0 - 420.0 * tau + 420.0 * t2 - 140.0 * t3)
    dds = t2 * (420.0 - 1680.0 * tau + 2100.0 * t2 - 840.0 * t3)
    return s, ds, dds


@dataclass(frozen=True, eq=False)
class AttitudeFlip(Trajectory):
    """Rotate by ``theta_final`` about a fixed body axis, rest to rest, in ``duration``.

    Parameters
    ----------
    p0_n : array_like, shape (3,)
        Position at t = 0, NED [m].
    R0_nr : array_like, shape (3, 3)
        Attitude before the manoeuvre, reference -> NED.
    axis : array_like, shape (3,)
        Rotation axis in the body (reference) frame; normalised here, must be non-zero.
    duration : float
        T [s], at least ``1 / MAX_RATE`` (1e-6 s).
    theta_final : float, optional
        Total rotation angle [rad]; default pi (a 180-degree flip). The peak rate
        ``35/16 |theta_final| / T`` and peak angular acceleration ``7.513 |theta_final| / T^2``
        are at most :data:`~auvtrack.trajectories.base.MAX_RATE` (1e6).
    t_start : float, optional
        Start of the manoeuvre [s] (default 0); the attitude is R0 before it and
        ``R0 exp(theta_final hat(axis))`` after ``t_start + duration``.
    velocity_n : array_like, shape (3,), optional
        Constant translation velocity in NED [m/s] (default 0), so that
        ``p_n = p0_n + velocity_n t`` and ``nu_r0 = R_nr^T velocity_n``.

    Examples
    --------
    >>> import numpy as np
    >>> from auvtrack.trajectories import AttitudeFlip
    >>> flip = AttitudeFlip(p0_n=[0, 0, 5], R0_nr=np.eye(3), axis=[1, 0, 0], duration=20.0)
    >>> np.round(flip.sample(20.0).R_nr, 12).tolist()   # rolled upside down
    [[1.0, 0.0, 0.0], [0.0, -1.0, -0.0], [0.0, 0.0, -1.0]]
    >>> float(np.linalg.norm(flip.sample(20.0).omega_r))
    0.0
    """

    kind: ClassVar[str] = "flip"

    p0_n: NDArray[np.float64]
    R0_nr: NDArray[np.float64]
    axis: NDArray[np.float64]
    duration: float
    theta_final: float = math.pi
    t_start: float = 0.0
    velocity_n: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        set_field(self, "p0_n", as_vector("p0_n", self.p0_n))
        set_field(self, "R0_nr", as_rotation("R0_nr", self.R0_nr))
        set_field(self, "axis", as_vector("axis", self.axis, unit=True))
        set_field(self, "duration", as_float("duration", self.duration, positive=True))
        set_field(self, "theta_final", as_float("theta_final", self.theta_final))
        set_field(self, "t_start", as_float("t_start", self.t_start))
        set_field(self, "velocity_n", as_vector("velocity_n", self.velocity_n))
        self._check_rates()

    def _check_rates(self) -> None:
        """Every rate of the reference at most MAX_RATE (5e-324 s had divided by zero in
        sample, theta_final = 1e308 rad spun at inf rad/s): the time scale 1 / duration,
        the peak rate and the peak angular acceleration of the profile, the velocity."""
        T, th = self.duration, abs(self.theta_final)
        check_limit("duration", T, MAX_TIME, "s")
        check_limit("t_start", self.t_start, MAX_TIME, "s")
        if not 1.0 / T <= MAX_RATE:
            raise ParameterError(f"duration: expected at least {1.0 / MAX_RATE:g} s (a time scale 1 / duration of at "
                                 f"most MAX_RATE = {MAX_RATE:g} 1/s), got {describe(T)}")
        for what, peak, unit in (("rate", _DS_PEAK * th / T, "rad/s"),
                                 ("angular acceleration", _DDS_PEAK * th / T / T, "rad/s^2")):
            if not peak <= MAX_RATE:
                raise ParameterError(
                    f"theta_final: a rotation of {describe(self.theta_final)} rad in duration = {describe(T)} s peaks at a {what} of "
                    f"{peak:.6g} {unit}; expected at most MAX_RATE = {MAX_RATE:g} {unit} (a smaller theta_final or "
                    f"a longer duration)")
        check_limit("velocity_n", self.velocity_n, MAX_RATE, "m/s")
        check_limit("p0_n", self.p0_n, MAX_COORDINATE, "m")

    def angle(self, t: float) -> tuple[float, float, float]:
        """``(theta, theta', theta'')`` at ``t`` [rad, rad/s, rad/s^2]."""
        T = self.duration
        s, ds, dds = septic_profile((float(check_sample_time("AttitudeFlip.angle", t)) - self.t_start) / T)
        return self.theta_final * s, self.theta_final * ds / T, self.theta_final * dds / (T * T)

    def sample(self, t: float) -> ReferenceSample:
        t = float(t)
        th, dth, ddth = self.angle(t)
        R = self.R0_nr @ exp_so3(th * self.axis)  # solves eq. (3) R' = R hat(theta' a)
        omega = dth * self.axis  # eq. (3): R^T R' = hat(theta' a)
        domega = ddth * self.axis  # d/dt of omega_r (a fixed)
        p = self.p0_n + self.velocity_n * t  # integral of eq. (3) p' = R nu_r0 = velocity_n
        nu = R.T @ self.velocity_n  # eq. (3): p' = R nu_r0 = velocity_n
        dnu = -cross(omega, nu)  # d/dt (R^T v) with R' = R hat(omega_r), eq. (3)
        return ReferenceSample(p, R, nu, omega, dnu, domega)

    def peak_turn_times(self) -> tuple[float, ...]:
        """The septic profile's rate peaks at mid-manoeuvre: ``35/16 |theta_final| / T``."""
        return (self.t_start + 0.5 * self.duration,)

    def describe(self) -> str:
        return (f"attitude manoeuvre: {math.degrees(self.theta_final):.0f} deg about "
                f"{np.round(self.axis, 3).tolist()} in {self.duration:g} s")
