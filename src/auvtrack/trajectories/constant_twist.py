"""Constant body twist: straight lines, circles and helices, in closed form.

For a constant twist ``zeta_r = (omega_r, nu_r0)`` eq. (3), ``g_r' = g_r zeta_r``, has the
exact solution ``g_r(t) = g_r(0) exp(t zeta_r)``; :func:`auvtrack.geometry.exp_se3`
evaluates that exponential in closed form (Rodrigues), so pose, twist and twist
derivative (zero) are exact for every ``t``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ParameterError, describe
from ..geometry import exp_se3, rot_z
from ..validation import as_bool, as_float, as_rotation, as_vector, set_field
from .base import MAX_COORDINATE, MAX_RATE, MIN_SPEED, ReferenceSample, Trajectory, check_limit

__all__ = ["ConstantTwist"]


@dataclass(frozen=True, eq=False)
class ConstantTwist(Trajectory):
    """The screw motion ``g_r(t) = g_r(0) exp_se3(t omega_r, t nu_r0)`` (eq. (3)).

    ``omega_r = 0`` gives a straight line; ``omega_r`` parallel to the body z axis with
    ``nu_r0`` horizontal gives a circle in the horizontal plane; a ``nu_r0`` with a
    component along ``omega_r`` gives a helix about an axis parallel to
    ``R0_nr omega_r``. The convenience constructors :meth:`line`, :meth:`circle` and
    :meth:`helix` build the common cases from geometric quantities.

    Parameters
    ----------
    p0_n : array_like, shape (3,)
        Initial position, NED [m].
    R0_nr : array_like, shape (3, 3)
        Initial attitude, reference -> NED.
    nu_r0 : array_like, shape (3,)
        Constant linear velocity in the reference (body) frame [m/s].
    omega_r : array_like, shape (3,)
        Constant angular velocity in the reference (body) frame [rad/s].

    Examples
    --------
    >>> import numpy as np
    >>> from auvtrack.trajectories import ConstantTwist
    >>> ref = ConstantTwist.circle(center_n=[0.0, 0.0, 5.0], radius=3.0, speed=0.5)
    >>> period = 2 * np.pi * 3.0 / 0.5
    >>> bool(np.allclose(ref.sample(period).p_n, ref.sample(0.0).p_n, atol=1e-12))
    True
    >>> ref.sample(1.0).omega_r.tolist()  # yaw rate V / r, turning right (clockwise from above)
    [0.0, 0.0, 0.16666666666666666]
    """

    kind: ClassVar[str] = "constant_twist"

    p0_n: NDArray[np.float64]
    R0_nr: NDArray[np.float64]
    nu_r0: NDArray[np.float64]
    omega_r: NDArray[np.float64]

    def __post_init__(self) -> None:
        set_field(self, "p0_n", as_vector("p0_n", self.p0_n))
        set_field(self, "R0_nr", as_rotation("R0_nr", self.R0_nr))
        set_field(self, "nu_r0", as_vector("nu_r0", self.nu_r0))
        set_field(self, "omega_r", as_vector("omega_r", self.omega_r))
        check_limit("p0_n", self.p0_n, MAX_COORDINATE, "m")
        check_limit("nu_r0", self.nu_r0, MAX_RATE, "m/s")  # 1e200 had made exp_se3(t zeta_r) NaN
        check_limit("omega_r", self.omega_r, MAX_RATE, "rad/s")

    # -- convenience constructors ---------------------------------------------------
    @classmethod
    def line(cls, p0_n: ArrayLike, R0_nr: ArrayLike, speed: float) -> "ConstantTwist":
        """Straight line along the initial body x axis at ``speed`` [m/s].

        ``nu_r0 = (speed, 0, 0)``, ``omega_r = 0``: ``p_n(t) = p0_n + t speed R0_nr e1``.
        """
        v = as_float("speed", speed)
        check_limit("speed", v, MAX_RATE, "m/s")
        return cls(p0_n, R0_nr, (v, 0.0, 0.0), (0.0, 0.0, 0.0))

    @classmethod
    def circle(cls, center_n: ArrayLike, radius: float, speed: float, heading: float = 0.0,
               clockwise: bool = True) -> "ConstantTwist":
        """Level circle about ``center_n`` at constant forward ``speed``.

        The vehicle stays level (roll = pitch = 0), moves forward at ``speed`` [m/s] and
        turns at yaw rate ``speed / radius`` [rad/s]: ``nu_r0 = (V, 0, 0)``,
        ``omega_r = (0, 0, +-V/r)``. ``clockwise=True`` (seen from above, NED) is a right
        turn, positive yaw rate, centre on the vehicle's starboard side. At ``t = 0`` the
        yaw is ``heading`` [rad] and the vehicle is at ``center_n - r R_z(heading) e2``
        (clockwise) or ``center_n + r R_z(heading) e2``. Period ``2 pi r / V``.
        """
        return cls.helix(center_n, radius, speed, 0.0, heading=heading, clockwise=clockwise)

    @classmethod
    def helix(cls, center_n: ArrayLike, radius: float, speed: float, climb_rate: float,
              heading: float = 0.0, clockwise: bool = True) -> "ConstantTwist":
        """Helix about the vertical axis through ``center_n``, body z kept vertical.

        Like :meth:`circle` (horizontal tangential ``speed`` V [m/s], yaw rate ``V/r``),
        plus a constant velocity ``climb_rate`` w [m/s] along body z, which stays along
        NED down: ``nu_r0 = (V, 0, w)``, ``omega_r = (0, 0, +-V/r)``, so the depth is
        ``z(t) = center_n[2] + w t`` (positive ``climb_rate`` descends, NED). The
        horizontal projection is the circle of radius ``r`` about ``center_n[:2]``.
        """
        c = as_vector("center_n", center_n)
        r = as_float("radius", radius, positive=True)
        v = as_float("speed", speed, nonzero=True)
        w = as_float("climb_rate", climb_rate)
        psi = as_float("heading", heading)
        sign = 1.0 if as_bool("clockwise", clockwise) else -1.0
        check_limit("center_n", c, MAX_COORDINATE, "m")
        check_limit("radius", r, MAX_COORDINATE, "m")
        check_limit("speed", v, MAX_RATE, "m/s")
        if abs(v) < MIN_SPEED:
            raise ParameterError(f"speed: expected |speed| >= MIN_SPEED = {MIN_SPEED:g} m/s on a circle or helix (slower "
                                 f"is station keeping: radius and clockwise unused), got {describe(v)}")
        check_limit("climb_rate", w, MAX_RATE, "m/s")
        if not abs(v / r) <= MAX_RATE:  # a subnormal radius: name the arguments, not the derived omega_r
            raise ParameterError(f"radius, speed: expected a yaw rate speed / radius of at most MAX_RATE = "
                                 f"{MAX_RATE:g} rad/s, got speed = {describe(v)} m/s over radius = {describe(r)} m")
        R0 = rot_z(psi)
        # centre of curvature on the starboard (+y) side for a right turn
        p0 = c - sign * r * R0[:, 1]
        return cls(p0, R0, (v, 0.0, w), (0.0, 0.0, sign * v / r))

    # -------------------------------------------------------------------------------
    def sample(self, t: float) -> ReferenceSample:
        t = float(t)
        dR, dp = exp_se3(t * self.omega_r, t * self.nu_r0)  # g_r(t) = g_r(0) exp(t zeta_r), eq. (3)
        R = self.R0_nr @ dR  # eq. (3): R_nr' = R_nr hat(omega_r)
        p = self.p0_n + self.R0_nr @ dp  # eq. (3): p_n' = R_nr nu_r0
        z = np.zeros(3)
        return ReferenceSample(p, R, self.nu_r0.copy(), self.omega_r.copy(), z, z.copy())  # eq. (3): zeta_r' = 0

    def describe(self) -> str:
        speed = float(np.linalg.norm(self.nu_r0))
        rate = float(np.linalg.norm(self.omega_r))
        if rate == 0.0:
            return f"straight line at {speed:.3g} m/s"
        return f"constant twist: {speed:.3g} m/s, {rate:.3g} rad/s"

