"""Position curves with a ZYX-Euler attitude: helices and figure-eights with attitude changes.

A :class:`PositionCurve` gives ``p_n(t)`` in NED with exact derivatives up to third
order. :class:`CurveTrajectory` adds an attitude ``R_nr = Rz(yaw) Ry(pitch) Rx(roll)``
(yaw along the horizontal path tangent, or prescribed; roll and pitch sinusoidal) and
returns the body twist of eq. (3) and its derivative in closed form:

    nu_r0    = R^T p'                         (eq. (3): p' = R nu_r0)
    omega_r  = E(roll, pitch) eta'            (eq. (3): R' = R hat(omega_r)), eta = (roll, pitch, yaw)
    nu_r0'   = R^T p'' - omega_r x nu_r0
    omega_r' = E' eta' + E eta''

with the ZYX Euler-rate map (Fossen 2011, eq. (2.29), inverted)

    E = [[1,       0,         -sin(pitch)          ],
         [0,  cos(roll),  sin(roll) cos(pitch)     ],
         [0, -sin(roll),  cos(roll) cos(pitch)     ]].

The tangent yaw is ``atan2(y', x')`` with ``yaw' = (x' y'' - y' x'') / (x'^2 + y'^2)``.
E is singular at pitch = +-pi/2 (gimbal lock), so the pitch excursion is limited to
80 degrees (1.396 rad).
"""

from __future__ import annotations

import functools
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError, ParameterError, describe
from ..geometry import cross, euler_zyx_to_matrix
from ..validation import as_bool, as_float, as_vector, set_field
from .base import (MAX_COORDINATE, MAX_RATE, MIN_SPEED, ReferenceSample, Trajectory, check_limit, check_sample_time,
                   call_hook, hook_value)

__all__ = [
    "PositionCurve",
    "Helix",
    "FigureEight",
    "Sinusoid",
    "CurveTrajectory",
    "figure_eight",
    "helix_with_attitude",
    "MAX_PITCH",
]

MAX_PITCH = math.radians(80.0)
"""Largest allowed |pitch| excursion [rad] (80 degrees), well away from gimbal lock."""

def _check_lengths(**values: object) -> None:
    """Each keyword (a radius, amplitude, centre [m]) at most MAX_COORDINATE in magnitude."""
    for name, value in values.items():
        check_limit(name, value, MAX_COORDINATE, "m")


def _check_rates(**values: tuple[float, str]) -> None:
    """Each keyword's ``(value, unit)`` (an angular rate, a speed) at most MAX_RATE in
    magnitude: with :func:`_check_lengths`, ``r w^3`` and ``w t`` stay finite."""
    for name, (value, unit) in values.items():
        check_limit(name, value, MAX_RATE, unit)


def _check_angle_profile(prefix: str, amplitude: float, frequency: float, offset: float, rate: float) -> None:
    """A Sinusoid's (or a factory's ``roll_`` / ``pitch_``) amplitude and offset at most
    MAX_COORDINATE rad, rate and angular frequency ``2 pi frequency`` at most MAX_RATE
    (frequency 1e308 Hz had overflowed ``om**2`` in evaluate)."""
    check_limit(f"{prefix}amplitude", amplitude, MAX_COORDINATE, "rad")
    check_limit(f"{prefix}offset", offset, MAX_COORDINATE, "rad")
    check_limit(f"{prefix}rate", rate, MAX_RATE, "rad/s")
    check_limit(f"{prefix}frequency", frequency, MAX_RATE / (2.0 * math.pi), "Hz", " (2 pi frequency <= MAX_RATE)")


Derivs = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


class PositionCurve(ABC):
    """A smooth curve ``p_n(t)`` in NED with exact derivatives up to third order."""

    kind: ClassVar[str] = "abstract"

    def __init_subclass__(cls, **kwargs) -> None:  # as Trajectory.sample: the time is checked first
        super().__init_subclass__(**kwargs)
        fn = cls.__dict__.get("derivatives")
        if fn is None or getattr(fn, "__isabstractmethod__", False) or getattr(fn, "_checks_time", False):
            return

        @functools.wraps(fn)
        def derivatives(self, t):
            return fn(self, check_sample_time(f"{type(self).__name__}.derivatives", t))

        derivatives._checks_time = True
        cls.derivatives = derivatives

    @abstractmethod
    def derivatives(self, t: float) -> Derivs:
        """``(p, p', p'', p''')`` at time ``t`` [s], NED, units m, m/s, m/s^2, m/s^3."""

    def min_horizontal_speed(self) -> float | None:
        """The least ``sqrt(x'^2 + y'^2)`` over all t [m/s], or None when not known in
        closed form (a :class:`CurveTrajectory` that yaws along the tangent needs it to be
        at least ``MIN_SPEED``; an unknown one is checked at each sample)."""
        return None


@dataclass(frozen=True, eq=False)
class Helix(PositionCurve):
    """Circular helix about a vertical axis.

    ``x = cx + r cos(w t + phase)``, ``y = cy + r sin(w t + phase)``,
    ``z = z0 + climb_rate t`` (NED: x north, y east, z down).

    Parameters
    ----------
    radius : float
        Radius r [m], positive.
    angular_rate : float
        w [rad/s], non-zero, ``|w| <= MAX_RATE`` (1e6; lengths at most MAX_COORDINATE,
        1e7 m, :mod:`auvtrack.trajectories.base`); positive runs clockwise seen from above.
        The horizontal speed is ``|w| r``.
    climb_rate : float, optional
        Rate of change of depth z [m/s]; NED, so a positive value descends. Default 0.
    center : array_like, shape (2,), optional
        Horizontal centre (north, east) [m]. Default (0, 0).
    z0 : float, optional
        Depth at t = 0 [m]. Default 0.
    phase : float, optional
        Angle of the start point about the centre [rad], from north. Default 0.

    Examples
    --------
    >>> from auvtrack.trajectories import Helix
    >>> h = Helix(radius=3.0, angular_rate=0.125, climb_rate=0.05, z0=2.0)
    >>> p, dp, ddp, dddp = h.derivatives(0.0)
    >>> p.tolist(), dp.tolist()
    ([3.0, 0.0, 2.0], [-0.0, 0.375, 0.05])
    """

    kind: ClassVar[str] = "helix"

    radius: float
    angular_rate: float
    climb_rate: float = 0.0
    center: NDArray[np.float64] = field(default_factory=lambda: np.zeros(2))
    z0: float = 0.0
    phase: float = 0.0

    def __post_init__(self) -> None:
        set_field(self, "radius", as_float("radius", self.radius, positive=True))
        set_field(self, "angular_rate", as_float("angular_rate", self.angular_rate, nonzero=True))
        set_field(self, "climb_rate", as_float("climb_rate", self.climb_rate))
        set_field(self, "center", as_vector("center", self.center, 2))
        set_field(self, "z0", as_float("z0", self.z0))
        set_field(self, "phase", as_float("phase", self.phase))
        check_limit("phase", self.phase, MAX_COORDINATE, "rad")  # an angle, as a Sinusoid's offset
        _check_lengths(radius=self.radius, center=self.center, z0=self.z0)
        _check_rates(angular_rate=(self.angular_rate, "rad/s"), climb_rate=(self.climb_rate, "m/s"))

    def derivatives(self, t: float) -> Derivs:
        r, w = self.radius, self.angular_rate
        a = w * float(t) + self.phase
        c, s = math.cos(a), math.sin(a)
        p = np.array([self.center[0] + r * c, self.center[1] + r * s, self.z0 + self.climb_rate * t])
        dp = np.array([-r * w * s, r * w * c, self.climb_rate])
        ddp = np.array([-r * w**2 * c, -r * w**2 * s, 0.0])
        dddp = np.array([r * w**3 * s, -r * w**3 * c, 0.0])
        return p, dp, ddp, dddp

    def min_horizontal_speed(self) -> float:
        """``|w| r`` [m/s], the same at every t."""
        return abs(self.angular_rate) * self.radius


@dataclass(frozen=True, eq=False)
class FigureEight(PositionCurve):
    """Lemniscate of Gerono in the horizontal plane, optionally tilted in depth.

    ``x = cx + A sin(w t)``, ``y = cy + (B/2) sin(2 w t)``, ``z = cz + D sin(w t)``.
    The horizontal speed ``|w| sqrt(A^2 cos^2(wt) + B^2 cos^2(2wt))`` never vanishes for
    A, B > 0 (cos(wt) = 0 forces cos(2wt) = -1), so the path heading is always defined.
    The crossing point is ``center`` (passed at t = k pi / w); the two lobes lie north and
    south of it, the northern one deeper by ``2 D`` when ``D > 0``. Period ``2 pi / |w|``.

    Parameters
    ----------
    amplitude_x : float
        A [m], half the north-south extent, positive.
    amplitude_y : float
        B [m], the east-west extent of the whole figure is B, positive.
    angular_rate : float
        w [rad/s], non-zero.
    center : array_like, shape (3,), optional
        Crossing point (north, east, down) [m]. Default (0, 0, 0).
    depth_amplitude : float, optional
        D [m], depth oscillation amplitude. Default 0 (level figure).

    Examples
    --------
    >>> from auvtrack.trajectories import FigureEight
    >>> f = FigureEight(amplitude_x=8.0, amplitude_y=6.0, angular_rate=0.05, center=[0, 0, 4])
    >>> f.derivatives(0.0)[0].tolist()
    [0.0, 0.0, 4.0]
    """

    kind: ClassVar[str] = "figure_eight"

    amplitude_x: float
    amplitude_y: float
    angular_rate: float
    center: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    depth_amplitude: float = 0.0

    def __post_init__(self) -> None:
        set_field(self, "amplitude_x", as_float("amplitude_x", self.amplitude_x, positive=True))
        set_field(self, "amplitude_y", as_float("amplitude_y", self.amplitude_y, positive=True))
        set_field(self, "angular_rate", as_float("angular_rate", self.angular_rate, nonzero=True))
        set_field(self, "center", as_vector("center", self.center, 3))
        set_field(self, "depth_amplitude", as_float("depth_amplitude", self.depth_amplitude))
        _check_lengths(amplitude_x=self.amplitude_x, amplitude_y=self.amplitude_y, center=self.center,
                       depth_amplitude=self.depth_amplitude)
        _check_rates(angular_rate=(self.angular_rate, "rad/s"))

    def derivatives(self, t: float) -> Derivs:
        A, B, D, w = self.amplitude_x, 0.5 * self.amplitude_y, self.depth_amplitude, self.angular_rate
        a = w * float(t)
        s1, c1, s2, c2 = math.sin(a), math.cos(a), math.sin(2 * a), math.cos(2 * a)
        p = self.center + np.array([A * s1, B * s2, D * s1])
        dp = np.array([A * w * c1, 2 * B * w * c2, D * w * c1])
        ddp = np.array([-A * w**2 * s1, -4 * B * w**2 * s2, -D * w**2 * s1])
        dddp = np.array([-A * w**3 * c1, -8 * B * w**3 * c2, -D * w**3 * c1])
        return p, dp, ddp, dddp

    def min_horizontal_speed(self) -> float:
        """``|w| sqrt(min_u A^2 u + B^2 (2u - 1)^2)`` over ``u = cos^2(wt)`` in [0, 1] [m/s]
        (``cos 2wt = 2u - 1``): ``|w| sqrt(A^2/2 - A^4 / (16 B^2))`` where ``A <= 2B``, else
        ``|w| B`` (at u = 0)."""
        A, B = self.amplitude_x, self.amplitude_y
        q = A / B  # in units of B: A^2 / 2 - A^4 / (16 B^2) = B^2 (q^2 / 2 - q^4 / 16)
        f = q * q * (0.5 - q * q / 16.0) if q <= 2.0 else 1.0
        return abs(self.angular_rate) * B * math.sqrt(f)


@dataclass(frozen=True)
class Sinusoid:
    """An angle profile ``offset + rate t + amplitude sin(2 pi frequency t + phase)`` [rad].

    Parameters
    ----------
    amplitude : float, optional
        [rad]. Default 0.
    frequency : float, optional
        [Hz] (cycles per second), non-negative, ``2 pi frequency <= MAX_RATE`` (1e6 rad/s;
        ``|rate|`` too, ``|amplitude|`` and ``|offset|`` at most MAX_COORDINATE). Default 0.
    phase : float, optional
        [rad]. Default 0.
    offset : float, optional
        Constant part [rad]. Default 0.
    rate : float, optional
        Constant drift [rad/s] (e.g. a steady yaw rate). Default 0.

    Examples
    --------
    >>> from auvtrack.trajectories import Sinusoid
    >>> Sinusoid(amplitude=0.2, frequency=0.25).evaluate(1.0)[0]
    0.2
    """

    amplitude: float = 0.0
    frequency: float = 0.0
    phase: float = 0.0
    offset: float = 0.0
    rate: float = 0.0

    def __post_init__(self) -> None:
        set_field(self, "amplitude", as_float("amplitude", self.amplitude))
        set_field(self, "frequency", as_float("frequency", self.frequency, nonnegative=True))
        set_field(self, "phase", as_float("phase", self.phase))
        check_limit("phase", self.phase, MAX_COORDINATE, "rad")  # as the offset (_check_angle_profile)
        set_field(self, "offset", as_float("offset", self.offset))
        set_field(self, "rate", as_float("rate", self.rate))
        _check_angle_profile("", self.amplitude, self.frequency, self.offset, self.rate)

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """Angle [rad], rate [rad/s] and acceleration [rad/s^2] at ``t`` [s]."""
        t = check_sample_time("Sinusoid.evaluate", t)
        om = 2.0 * math.pi * self.frequency
        a = om * t + self.phase
        s, c = math.sin(a), math.cos(a)
        return (self.offset + self.rate * t + self.amplitude * s,
                self.rate + self.amplitude * om * c,
                -self.amplitude * om**2 * s)

    @property
    def max_abs(self) -> float:
        """Largest ``|angle|`` over all t (infinite with a non-zero ``rate``)."""
        return math.inf if self.rate != 0.0 else abs(self.offset) + abs(self.amplitude)

    @property
    def max_rate(self) -> float:
        """Largest ``|angle'|`` over all t [rad/s]: ``|rate| + |amplitude| 2 pi frequency``."""
        return abs(self.rate) + abs(self.amplitude) * 2.0 * math.pi * self.frequency


@dataclass(frozen=True, eq=False)
class CurveTrajectory(Trajectory):
    """A position curve with ZYX-Euler attitude; exact twist by the Euler-rate map.

    Parameters
    ----------
    curve : PositionCurve
        The path ``p_n(t)`` (e.g. :class:`Helix`, :class:`FigureEight`).
    roll, pitch : Sinusoid, optional
        Roll and pitch profiles [rad] (default: zero). ``|pitch|`` must stay below
        80 degrees (1.396 rad), so ``pitch.rate`` must be 0.
    yaw : Sinusoid or None, optional
        Prescribed yaw [rad]; ``None`` (default) follows the horizontal path tangent,
        ``yaw = atan2(y', x') + yaw_offset``.
    yaw_offset : float, optional
        Added to the tangent yaw [rad] (e.g. pi to move backwards). Must be 0 with a
        prescribed ``yaw``.

    Notes
    -----
    The formulas are in the module docstring; all are eq. (3) written in Euler angles.
    A tangent yaw is undefined where the horizontal speed vanishes; :meth:`sample` raises
    :class:`~auvtrack.errors.ConfigError` there (never the case for the bundled curves).

    Examples
    --------
    >>> import numpy as np
    >>> from auvtrack.trajectories import CurveTrajectory, Helix, Sinusoid
    >>> ref = CurveTrajectory(Helix(radius=3.0, angular_rate=0.1, climb_rate=0.05),
    ...                       roll=Sinusoid(amplitude=0.2, frequency=0.02))
    >>> s = ref.sample(10.0)
    >>> bool(np.allclose(s.R_nr @ s.nu_r0, ref.curve.derivatives(10.0)[1]))
    True
    """

    kind: ClassVar[str] = "curve"

    curve: PositionCurve
    roll: Sinusoid = field(default_factory=Sinusoid)
    pitch: Sinusoid = field(default_factory=Sinusoid)
    yaw: Sinusoid | None = None
    yaw_offset: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.curve, PositionCurve):
            raise ConfigError(f"curve: expected a PositionCurve (Helix, FigureEight, ...), got {describe(self.curve)}")
        for name in ("roll", "pitch"):
            if not isinstance(getattr(self, name), Sinusoid):
                raise ConfigError(f"{name}: expected a Sinusoid, got {describe(getattr(self, name))}")
        if self.yaw is not None and not isinstance(self.yaw, Sinusoid):
            raise ConfigError(f"yaw: expected a Sinusoid or None (follow the path tangent), got {describe(self.yaw)}")
        if not self.pitch.max_abs < MAX_PITCH:
            raise ConfigError(
                "pitch: expected |offset| + |amplitude| < 1.396 rad (80 deg) and rate = 0 "
                f"(away from gimbal lock), got offset={describe(self.pitch.offset)}, "
                f"amplitude={describe(self.pitch.amplitude)}, rate={describe(self.pitch.rate)}"
            )
        set_field(self, "yaw_offset", as_float("yaw_offset", self.yaw_offset))
        check_limit("yaw_offset", self.yaw_offset, MAX_COORDINATE, "rad")
        if self.yaw is not None and self.yaw_offset != 0.0:
            raise ConfigError(
                f"yaw_offset: expected 0 with a prescribed yaw (put it in yaw.offset), got {describe(self.yaw_offset)}"
            )
        slowest = (hook_value(self.curve, "min_horizontal_speed", call_hook(self.curve, "min_horizontal_speed"))
                   if self.yaw is None else None)
        if slowest is not None and not slowest >= MIN_SPEED:  # had been refused only when sampled
            raise ConfigError(
                f"curve: the yaw follows the path tangent, which needs a horizontal speed of at least MIN_SPEED = "
                f"{MIN_SPEED:g} m/s at every t; this {type(self.curve).__name__}'s falls to {slowest:.3g} m/s "
                f"(a larger angular_rate or size, or a prescribed yaw)")

    def turn_rate_bound(self) -> float | None:
        """``|omega_r| <= |roll'| + |pitch'| + |yaw'|`` over all t: the ZYX Euler-rate map's
        columns are unit vectors (eq. (3) in Euler angles). The yaw rate is the prescribed
        profile's, or a helix's ``|angular_rate|`` along its tangent; None for another
        curve's tangent yaw (its rate follows the curvature: sampled instead)."""
        if self.yaw is not None:
            yaw = self.yaw.max_rate
        elif isinstance(self.curve, Helix):
            yaw = abs(self.curve.angular_rate)
        else:
            return None
        return self.roll.max_rate + self.pitch.max_rate + yaw

    def _yaw(self, t: float, dp: NDArray, ddp: NDArray, dddp: NDArray) -> tuple[float, float, float]:
        if self.yaw is not None:
            return self.yaw.evaluate(t)
        dx, dy = dp[0], dp[1]
        h2 = dx * dx + dy * dy
        if h2 < 1e-18:
            raise ConfigError(
                f"yaw: the path tangent is undefined at t={describe(t)} s (horizontal speed {math.sqrt(h2):.3g} m/s); "
                "expected a prescribed yaw for a path that stops or moves vertically"
            )
        c = dx * ddp[1] - dy * ddp[0]
        dc = dx * dddp[1] - dy * dddp[0]
        dh2 = 2.0 * (dx * ddp[0] + dy * ddp[1])
        return math.atan2(dy, dx) + self.yaw_offset, c / h2, (dc * h2 - c * dh2) / (h2 * h2)

    def sample(self, t: float) -> ReferenceSample:
        t = float(t)
        p, dp, ddp, dddp = self.curve.derivatives(t)
        phi, dphi, ddphi = self.roll.evaluate(t)
        th, dth, ddth = self.pitch.evaluate(t)
        psi, dpsi, ddpsi = self._yaw(t, dp, ddp, dddp)
        R = euler_zyx_to_matrix(np.array([phi, th, psi]))  # R_nr of eq. (3) = Rz(yaw) Ry(pitch) Rx(roll)
        sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(th), math.cos(th)
        E = np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])
        dE = np.array([
            [0.0, 0.0, -ct * dth],
            [0.0, -sf * dphi, cf * ct * dphi - sf * st * dth],
            [0.0, -cf * dphi, -sf * ct * dphi - cf * st * dth],
        ])
        deta = np.array([dphi, dth, dpsi])
        ddeta = np.array([ddphi, ddth, ddpsi])
        omega = E @ deta  # eq. (3): R' = R hat(omega_r), ZYX Euler-rate map
        domega = dE @ deta + E @ ddeta  # d/dt of the line above
        nu = R.T @ dp  # eq. (3): p' = R nu_r0
        dnu = R.T @ ddp - cross(omega, nu)  # d/dt (R^T p') with R' = R hat(omega_r), eq. (3)
        return ReferenceSample(p, R, nu, omega, dnu, domega)

    def describe(self) -> str:
        heading = "tangent yaw" if self.yaw is None else "prescribed yaw"
        return f"{self.curve.kind} curve, {heading}"


def figure_eight(
    amplitude_x: float = 8.0,
    amplitude_y: float = 8.0,
    angular_rate: float = 0.04,
    center_n: ArrayLike = (0.0, 0.0, 5.0),
    depth_amplitude: float = 1.0,
    roll_amplitude: float = math.radians(10.0),
    pitch_amplitude: float = math.radians(8.0),
    roll_frequency: float = 0.02,
    pitch_frequency: float = 0.015,
    yaw_offset: float = 0.0,
) -> CurveTrajectory:
    """A figure-eight (:class:`FigureEight`) with tangent yaw and roll/pitch oscillations.

    Parameters
    ----------
    amplitude_x, amplitude_y : float
        Extent of the lemniscate [m] (see :class:`FigureEight`).
    angular_rate : float
        Its angular rate [rad/s]; the period is ``2 pi / angular_rate`` (157 s by
        default, peak speed 0.45 m/s).
    center_n : array_like, shape (3,)
        Crossing point, NED [m].
    depth_amplitude : float
        Depth oscillation [m].
    roll_amplitude, pitch_amplitude : float
        [rad] (defaults 10 and 8 degrees).
    roll_frequency, pitch_frequency : float
        [Hz].
    yaw_offset : float
        Added to the tangent yaw [rad].

    Examples
    --------
    >>> from auvtrack.trajectories import figure_eight
    >>> figure_eight().kind
    'curve'
    """
    curve = FigureEight(amplitude_x, amplitude_y, angular_rate, as_vector("center_n", center_n), depth_amplitude)
    return _tangent_yaw_with_oscillations(curve, roll_amplitude, roll_frequency, pitch_amplitude,
                                          pitch_frequency, yaw_offset)


def helix_with_attitude(
    radius: float = 3.0,
    speed: float = 0.4,
    climb_rate: float = 0.05,
    roll_amplitude: float = math.radians(12.0),
    pitch_amplitude: float = math.radians(10.0),
    roll_frequency: float = 0.02,
    pitch_frequency: float = 0.03,
    center: ArrayLike = (0.0, 0.0),
    z0: float = 2.0,
    clockwise: bool = True,
    yaw_offset: float = 0.0,
) -> CurveTrajectory:
    """The default demo reference: a descending helix with tangent yaw and roll/pitch
    oscillations (BlueROV2 Heavy scale).

    Parameters
    ----------
    radius : float
        [m] (default 3).
    speed : float
        Horizontal tangential speed V [m/s] (default 0.4); the angular rate is ``V/r``.
    climb_rate : float
        Rate of change of depth [m/s], positive descends (NED); default 0.05.
    roll_amplitude, pitch_amplitude : float
        [rad] (defaults 12 and 10 degrees).
    roll_frequency, pitch_frequency : float
        [Hz] (defaults 0.02 and 0.03: 50 s and 33 s periods).
    center : array_like, shape (2,)
        Horizontal centre (north, east) [m].
    z0 : float
        Depth at t = 0 [m].
    clockwise : bool
        Direction seen from above (clockwise = turning to starboard).
    yaw_offset : float
        Added to the tangent yaw [rad].

    Examples
    --------
    >>> from auvtrack.trajectories import helix_with_attitude
    >>> ref = helix_with_attitude()
    >>> round(float(ref.sample(0.0).p_n[2]), 6), round(float(ref.sample(20.0).p_n[2]), 6)
    (2.0, 3.0)
    """
    V = as_float("speed", speed, positive=True)
    r = as_float("radius", radius, positive=True)
    check_limit("speed", V, MAX_RATE, "m/s")
    check_limit("radius", r, MAX_COORDINATE, "m")
    if V < MIN_SPEED:  # the tangent yaw's floor (CurveTrajectory), named by this argument
        raise ParameterError(f"speed: expected at least MIN_SPEED = {MIN_SPEED:g} m/s (the yaw follows the path "
                             f"tangent), got {describe(V)}")
    w = V / r if as_bool("clockwise", clockwise) else -V / r
    if not (0.0 < abs(w) <= MAX_RATE):  # the rate V/r under- or overflows (5e-324 m/s, or m)
        raise ParameterError(f"speed / radius: {describe(V)} m/s on a radius of {describe(r)} m gives an angular rate V/r = "
                             f"{describe(abs(w))} rad/s; expected a positive rate of at most MAX_RATE = {MAX_RATE:g} rad/s "
                             f"(speed and radius of similar scale)")
    curve = Helix(r, w, climb_rate, center, z0)
    return _tangent_yaw_with_oscillations(curve, roll_amplitude, roll_frequency, pitch_amplitude,
                                          pitch_frequency, yaw_offset)


def _tangent_yaw_with_oscillations(curve: PositionCurve, roll_amplitude: float, roll_frequency: float,
                                   pitch_amplitude: float, pitch_frequency: float,
                                   yaw_offset: float) -> CurveTrajectory:
    """Yaw along the path tangent (plus an offset), sinusoidal roll and pitch (the
    factories' argument names in the messages, not Sinusoid's)."""
    roll_amplitude = as_float("roll_amplitude", roll_amplitude)
    pitch_amplitude = as_float("pitch_amplitude", pitch_amplitude)
    roll_frequency = as_float("roll_frequency", roll_frequency, nonnegative=True)
    pitch_frequency = as_float("pitch_frequency", pitch_frequency, nonnegative=True)
    for prefix, amplitude, frequency in (("roll_", roll_amplitude, roll_frequency),
                                         ("pitch_", pitch_amplitude, pitch_frequency)):
        _check_angle_profile(prefix, amplitude, frequency, 0.0, 0.0)
    return CurveTrajectory(
        curve,
        roll=Sinusoid(amplitude=roll_amplitude, frequency=roll_frequency),
        pitch=Sinusoid(amplitude=pitch_amplitude, frequency=pitch_frequency),
        yaw=None,
        yaw_offset=yaw_offset,
    )
