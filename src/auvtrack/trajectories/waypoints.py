"""Missions from waypoints: a polygon with blended corners, timed within speed and
acceleration limits, with an exact body twist and twist derivative.

Geometry (arc length ``s`` [m]). The polygon ``W_0 .. W_{n-1}`` (NED) is followed along
straight legs; at every interior waypoint whose turn angle ``Delta`` is non-zero the
corner is replaced by a *smoothstep-heading blend* of length ``L`` in the plane of the
two legs: with ``e1`` the incoming direction, ``e2`` the unit normal towards the outgoing
one in that plane and ``u = sigma / L`` (``sigma`` the arc length from the blend start)

    theta(u) = Delta S5(u),   S5(u) = 10 u^3 - 15 u^4 + 6 u^5        (quintic smoothstep)
    T = cos(theta) e1 + sin(theta) e2,   p = p_start + L int_0^u T dw

so the curvature ``kappa = theta_s = Delta S5'(u) / L`` rises from 0 and returns to 0 with
``kappa_s = Delta S5''(u) / L^2`` also 0 at both ends (S5' = S5'' = 0 at u = 0, 1): the
path is C^3 in arc length across every join (a clothoid-like blend whose curvature is a
quartic bump, not a linear ramp). Its peak curvature is ``(15/8) Delta / L`` (S5' <= 15/8
at u = 1/2), so a minimum turn radius ``r`` gives ``L = 15 Delta r / 8``. By the symmetry
``theta(1-u) = Delta - theta(u)`` the chord points along the bisector, so the blend starts
``d = L A / (1 + cos Delta)`` before the corner, ``A = int_0^1 cos(theta) du``, and its
point closest to the corner (the apex, u = 1/2) lies at ``dev = |p(1/2) - W_j|`` from it;
``dev`` bounds both the distance of the path from the polygon and the miss of the
waypoint (every other path point is closer to the polygon's legs). The integrals are
evaluated by 24-point Gauss-Legendre quadrature (error < 1e-15 for |Delta| <= 3 rad, the
integrand being entire and slowly varying).

Timing (speed ``v = s'``). The vehicle starts and ends at rest. On each blend the speed is
constant, ``v_j <= min(v_leg, sqrt(a_lat / kappa_max), yaw_rate_max / kappa_max)`` (lateral
acceleration ``v^2 kappa``, yaw rate ``v kappa``); on a straight it ramps between the blend
speeds and a cruise speed with cubic-smoothstep speed ramps

    v(tau) = v0 + (v1 - v0) S3(tau),   S3 = 3 tau^2 - 2 tau^3,   tau = (t - t0) / T_r

whose acceleration ``(v1 - v0) 6 tau (1 - tau) / T_r`` is 0 at both ends (so ``s''`` is
continuous everywhere) and peaks at ``1.5 |v1 - v0| / T_r``; ``T_r = 1.5 |v1 - v0| / a_max``
makes the peak exactly ``a_max``. A ramp covers ``(v0 + v1) T_r / 2 = 0.75 |v1^2 - v0^2| /
a_max`` (``int S3 = 1/2``); forward and backward passes over the blend speeds (as in
time-optimal velocity planning) make every ramp fit its straight.

Attitude. ``heading = "path"``: level, yaw along the horizontal tangent (plus an offset),
``psi_s = (T_x T'_y - T_y T'_x) / h2`` with ``h2 = T_x^2 + T_y^2`` (derivative of atan2),
``psi' = psi_s v``, ``psi'' = psi_ss v^2 + psi_s a`` (chain rule); ``"fixed"``: a constant
yaw; ``"towards"``: level, yaw towards a point; ``"waypoints"``: an attitude per waypoint,
``R = R_i exp(phi S5(tau) hat(k))`` with ``phi k = log(R_i^T R_{i+1})`` between the times
the path passes waypoints i and i+1, so ``Omega_r = k phi S5'(tau) / T_i`` (body frame: the
increment is on the right and commutes with its own axis) and ``Omega_r' = k phi S5''(tau)
/ T_i^2``, both 0 at every waypoint. Then (eq. (3))

    nu_r0 = R^T p',   nu_r0' = R^T p'' - Omega_r x nu_r0,   p' = v T,   p'' = a T + v^2 T_s.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ArgumentTypeError, ConfigError, DimensionError, apart, describe
from ..geometry import cross, exp_so3, hat, is_rotation, log_so3, project_so3, rot_z, rotation_angle
from ..validation import as_float, as_vector, readonly, set_field
from .base import (MAX_COORDINATE, MAX_RATE, MAX_TIME, MIN_SPEED, ReferenceSample, Trajectory, check_limit, check_t_end,
                   real_values)

__all__ = ["WaypointMission", "FeasibilityReport", "SegmentDemand", "FeasibilityWarning", "HEADINGS", "MAX_TURN_DEG", "MAX_WAYPOINTS", "MIN_LEG",
           "MAX_COORDINATE", "MIN_SPEED", "attitudes_from_headings",
           "blend_geometry"]

HEADINGS = ("path", "fixed", "towards", "waypoints")
MAX_WAYPOINTS = 10_000
"""Most waypoints a mission takes (a survey's line count is checked against it)."""
MAX_FEASIBILITY_SAMPLES = 100_000
"""Most time samples :meth:`WaypointMission.feasibility` takes (dt >= duration / this)."""
MIN_LEG = 1e-6
"""Shortest leg between consecutive waypoints [m] (a shorter one repeats a waypoint)."""
MAX_TURN_DEG = 170.0
"""Largest turn angle at a waypoint [deg]; the blend's set-back ``d`` grows as 1/(1 + cos Delta)."""

_GL_X, _GL_W = np.polynomial.legendre.leggauss(24)  # nodes / weights on [-1, 1]
_S5_PEAK = 15.0 / 8.0  # max S5'(u) = 30 u^2 (1-u)^2 at u = 1/2
_RAMP = 1.5  # peak of S3'(tau) = 6 tau (1 - tau) at tau = 1/2


def _s5(u: float) -> tuple[float, float, float]:
    """Quintic smoothstep S5 = 10u^3 - 15u^4 + 6u^5 and its first two derivatives."""
    return (u**3 * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


def _chord(delta: float, u: float) -> tuple[float, float]:
    """``int_0^u (cos, sin)(delta S5(w)) dw`` by 24-point Gauss-Legendre quadrature."""
    if u <= 0.0:
        return 0.0, 0.0
    w = 0.5 * u * (_GL_X + 1.0)
    th = delta * w**3 * (10.0 - 15.0 * w + 6.0 * w * w)
    h = 0.5 * u
    return float(h * (_GL_W @ np.cos(th))), float(h * (_GL_W @ np.sin(th)))


def blend_geometry(delta: float) -> tuple[float, float]:
    """Per unit blend length: the set-back ``d / L`` and the corner deviation ``dev / L``.

    Parameters
    ----------
    delta : float
        Turn angle [rad], in (0, pi).

    Returns
    -------
    (float, float)
        ``d / L = A / (1 + cos delta)`` and ``|p(1/2) - W| / L`` (module docstring).
    """
    A, _ = _chord(delta, 1.0)
    d = A / (1.0 + math.cos(delta))
    cx, cy = _chord(delta, 0.5)  # apex relative to the blend start, in (e1, e2)
    return d, math.hypot(cx - d, cy)


# -- feasibility report ------------------------------------------------------------------

class FeasibilityWarning(UserWarning):
    """The thrust-feasibility check of a mission was skipped or simplified (ideal
    actuation: nothing to check against; a current that is not constant: still water)."""


@dataclass(frozen=True)
class SegmentDemand:
    """The worst thrust demand of the reference on one segment (leg or turn).

    Attributes
    ----------
    index : int
        Position of the segment in the mission (0-based, legs and turns interleaved).
    label : str
        ``"leg 2 (waypoint 2 -> 3)"`` or ``"turn at waypoint 3"``.
    t_start, t_end : float
        Time span of the segment [s].
    t_worst : float
        Time of the largest demand on it [s].
    force, torque : tuple of float
        Demanded body wrench there (reference frame) [N], [N m].
    ratio : float
        Demand over reach: the demanded wrench divided by the largest wrench the thrusters
        (within ``margin`` of their limits) produce in the same direction; > 1 infeasible.
    saturated : bool
        Whether the saturating allocator failed to reproduce the demand at some sample.
    """

    index: int
    label: str
    t_start: float
    t_end: float
    t_worst: float
    force: tuple[float, float, float]
    torque: tuple[float, float, float]
    ratio: float
    saturated: bool

    def describe(self) -> str:
        f, tq = (float(np.linalg.norm(x)) for x in (self.force, self.torque))
        f, tq = (x if x > 1e-9 else 0.0 for x in (f, tq))  # rounding noise of an exactly zero component
        return (f"{self.label} (t = {self.t_start:.1f}-{self.t_end:.1f} s): at t = {self.t_worst:.2f} s the "
                f"reference needs |force| {f:.3g} N, |torque| {tq:.3g} N m, {self.ratio:.2f} times what the "
                f"thrusters can produce in that direction")


@dataclass(frozen=True)
class FeasibilityReport:
    """Inverse-dynamics thrust demand of a mission against a thruster layout.

    Attributes
    ----------
    segments : tuple of SegmentDemand
        One per leg / turn, in order.
    margin : float
        Fraction of every thruster limit the feed-forward was allowed to use.
    vehicle : str
    current : tuple of float or None
        The constant current (NED [m/s]) the demand was computed in; None: still water.
    """

    segments: tuple[SegmentDemand, ...]
    margin: float
    vehicle: str
    current: tuple[float, float, float] | None = None

    @property
    def feasible(self) -> bool:
        """No segment saturates the allocation."""
        return not any(s.saturated for s in self.segments)

    @property
    def infeasible(self) -> tuple[SegmentDemand, ...]:
        return tuple(s for s in self.segments if s.saturated)

    @property
    def peak_ratio(self) -> float:
        """Largest demand/reach ratio over the mission (< 1: within reach everywhere)."""
        return max((s.ratio for s in self.segments), default=0.0)

    def message(self) -> str:
        bad = self.infeasible
        water = ("" if self.current is None else
                 " in the current (" + ", ".join(f"{c:g}" for c in self.current) + ") m/s NED")
        head = (f"the reference needs more than {100 * self.margin:.0f} % of the thrust of {self.vehicle}{water} on "
                f"{len(bad)} segment(s)")
        return head + ": " + "; ".join(s.describe() for s in bad[:5]) + (" ..." if len(bad) > 5 else "")


# -- the mission ---------------------------------------------------------------------------

@dataclass(frozen=True)
class _Piece:
    s0: float
    length: float
    kind: str  # "line" | "blend"
    index: int  # segment index
    label: str
    start: NDArray[np.float64]
    e1: NDArray[np.float64]
    e2: NDArray[np.float64]
    delta: float


@dataclass(frozen=True)
class _Timing:
    t0: float
    T: float
    s0: float
    v0: float
    dv: float


@dataclass(frozen=True, eq=False)
class WaypointMission(Trajectory):
    """A timed, smooth SE(3) reference through a polygon of waypoints.

    The mission starts at rest at the first waypoint at t = 0: :meth:`sample` takes
    ``0 <= t`` (after ``t_end`` it holds the last waypoint), unlike the periodic and
    closed-form references, which take any ``|t| <= MAX_TIME``.

    Parameters
    ----------
    waypoints : array_like, shape (n, 3)
        Positions, NED [m], n >= 2; consecutive ones at least ``MIN_LEG`` (1e-6 m) apart.
    max_speed : float
        Cruise speed limit [m/s] (> 0).
    max_acceleration : float
        Tangential acceleration limit [m/s^2] (> 0).
    tolerance : float
        Largest allowed distance of the path from the polygon and from every waypoint [m].
    turn_radius : float or None
        Minimum radius of curvature of the corner blends [m]; ``None``: the largest blend
        within ``tolerance`` and half of each adjacent leg.
    max_lateral_acceleration : float or None
        ``v^2 kappa`` limit in turns [m/s^2]; default ``max_acceleration``.
    max_yaw_rate : float or None
        Path-rate limit ``v kappa`` in turns [rad/s]; default none.
    speeds : array_like, shape (n-1,), or None
        Per-leg cruise speed [m/s], each capped by ``max_speed``.
    heading : {"path", "fixed", "towards", "waypoints"}
        Yaw along the path tangent (level), a constant yaw, yaw towards ``look_at``
        (level), or one attitude per waypoint (``attitudes``).
    yaw : float
        ``"fixed"``: the yaw [rad]; ``"path"``/``"towards"``: an offset added [rad].
    look_at : array_like, shape (2,) or (3,), or None
        ``"towards"``: the point (north, east) [m] to face.
    attitudes : array_like, shape (n, 3, 3), or None
        ``"waypoints"``: reference -> NED attitude at each waypoint; consecutive ones less
        than 0.9 pi rad apart.

    Notes
    -----
    Formulas and their derivation are in the module docstring. After the last waypoint
    the reference holds its final pose at rest (``t >= t_end``). The pieces (legs and
    turns) are listed by :attr:`segments`; :meth:`feasibility` checks the thrust demand.

    Examples
    --------
    >>> from auvtrack.trajectories import WaypointMission
    >>> m = WaypointMission([[0, 0, 2], [10, 0, 2], [10, 10, 2]], max_speed=0.5,
    ...                     max_acceleration=0.05, tolerance=0.5)
    >>> round(float(m.corner_deviation.max()), 3) <= 0.5, m.segments[1]
    (True, 'turn at waypoint 1')
    """

    kind: ClassVar[str] = "waypoints"

    waypoints: NDArray[np.float64]
    max_speed: float
    max_acceleration: float
    tolerance: float
    turn_radius: float | None = None
    max_lateral_acceleration: float | None = None
    max_yaw_rate: float | None = None
    speeds: NDArray[np.float64] | None = None
    heading: str = "path"
    yaw: float = 0.0
    look_at: NDArray[np.float64] | None = None
    attitudes: NDArray[np.float64] | None = None
    _pieces: Any = field(init=False, repr=False)
    _timing: Any = field(init=False, repr=False)

    # -- construction -------------------------------------------------------------------
    def __post_init__(self) -> None:
        W = real_values("waypoints", self.waypoints, "positions (n, 3) [m]")
        if W is None or W.ndim != 2 or W.shape[1] != 3 or W.shape[0] < 2:
            raise DimensionError(f"waypoints: expected shape (n, 3) with n >= 2, got "
                                 f"{describe(self.waypoints) if W is None else W.shape}")
        if not np.all(np.isfinite(W)):
            raise ConfigError(f"waypoints: expected finite positions, got {describe(W.tolist())}")
        if W.shape[0] > MAX_WAYPOINTS:
            raise ConfigError(f"waypoints: expected at most {MAX_WAYPOINTS} waypoints, got {W.shape[0]}")
        if np.abs(W).max() > MAX_COORDINATE:
            got, most = apart(float(np.abs(W).max()), MAX_COORDINATE)  # 1e7 (1 + 1e-12) had read "1e+07"
            raise ConfigError(f"waypoints: expected coordinates within +-{most} m, got {got} m")
        n = W.shape[0]
        legs = np.diff(W, axis=0)
        lengths = np.linalg.norm(legs, axis=1)
        if np.any(lengths < MIN_LEG):
            i = int(np.argmax(lengths < MIN_LEG))
            raise ConfigError(f"waypoints: waypoint {i + 1} repeats waypoint {i} ({W[i].tolist()}); expected "
                              f"distinct consecutive waypoints")
        dirs = legs / lengths[:, None]
        vmax = as_float("max_speed", self.max_speed, positive=True)
        if vmax < MIN_SPEED:
            raise ConfigError(f"max_speed: expected at least {MIN_SPEED:g} m/s, got {describe(vmax)}")
        amax = as_float("max_acceleration", self.max_acceleration, positive=True)
        tol = as_float("tolerance", self.tolerance, positive=True)
        radius = None if self.turn_radius is None else as_float("turn_radius", self.turn_radius, positive=True)
        alat = amax if self.max_lateral_acceleration is None else as_float(
            "max_lateral_acceleration", self.max_lateral_acceleration, positive=True)
        wmax = None if self.max_yaw_rate is None else as_float("max_yaw_rate", self.max_yaw_rate, positive=True)
        for name, value, floor, unit in (("max_acceleration", amax, MIN_SPEED, "m/s^2"), ("tolerance", tol, 1e-6, "m"),
                                         ("turn_radius", radius, 1e-6, "m"),
                                         ("max_lateral_acceleration", alat, MIN_SPEED, "m/s^2"),
                                         ("max_yaw_rate", wmax, MIN_SPEED, "rad/s")):
            if value is not None and value < floor:
                raise ConfigError(f"{name}: expected at least {floor:g} {unit}, got {describe(value)}")
        for name, value, ceiling, unit in (("max_speed", vmax, MAX_RATE, "m/s"), ("max_acceleration", amax, MAX_RATE, "m/s^2"),
                                           ("max_lateral_acceleration", alat, MAX_RATE, "m/s^2"),
                                           ("max_yaw_rate", wmax, MAX_RATE, "rad/s"), ("tolerance", tol, MAX_COORDINATE, "m"),
                                           ("turn_radius", radius, MAX_COORDINATE, "m")):
            if value is not None and value > ceiling:  # beyond: the timing's squares and products overflow
                raise ConfigError(f"{name}: expected at most {ceiling:g} {unit}, got {describe(value)}")
        if self.speeds is None:
            v_leg = np.full(n - 1, vmax)
        else:
            sp = real_values("speeds", self.speeds, "one speed per leg [m/s]")
            if sp.shape != (n - 1,):
                raise DimensionError(f"speeds: expected one speed per leg, shape ({n - 1},), got {sp.shape}")
            if not np.all(np.isfinite(sp)) or np.any(sp < MIN_SPEED):
                raise ConfigError(f"speeds: expected positive finite speeds >= {MIN_SPEED:g} [m/s], got "
                                  f"{describe(sp.tolist())}")
            v_leg = np.minimum(sp, vmax)
        if not isinstance(self.heading, str) or self.heading not in HEADINGS:
            raise ConfigError(f"heading: expected one of {list(HEADINGS)}, got {describe(self.heading)}")
        yaw = as_float("yaw", self.yaw)
        check_limit("yaw", yaw, MAX_COORDINATE, "rad")  # an angle, as a Sinusoid's offset
        look = None
        if self.heading == "towards":
            if self.look_at is None:
                raise ConfigError("look_at: heading = 'towards' needs the point to face (north, east) [m]")
            look = real_values("look_at", self.look_at, "a point (north, east) [m]").reshape(-1)
            if look.shape not in ((2,), (3,)) or not np.all(np.isfinite(look)):
                raise ConfigError(f"look_at: expected a finite point (north, east) [m], got {describe(self.look_at)}")
            look = look[:2]
            check_limit("look_at", look, MAX_COORDINATE, "m")
        elif self.look_at is not None:
            raise ConfigError("look_at: only used with heading = 'towards'")
        att = None
        if self.heading == "waypoints":
            if self.attitudes is None:
                raise ConfigError("attitudes: heading = 'waypoints' needs one attitude per waypoint")
            att = real_values("attitudes", self.attitudes, "rotation matrices (n, 3, 3)")
            if att.shape != (n, 3, 3):
                raise DimensionError(f"attitudes: expected shape ({n}, 3, 3), one per waypoint, got {att.shape}")
            for i in range(n):
                if not is_rotation(att[i], atol=1e-6):
                    raise ConfigError(f"attitudes: expected rotation matrices, got {describe(att[i].tolist())} "
                                      f"at waypoint {i}")
            att = project_so3(att)
            steps = rotation_angle(np.swapaxes(att[:-1], -1, -2) @ att[1:])
            if np.any(steps >= 0.9 * math.pi):
                i = int(np.argmax(steps >= 0.9 * math.pi))
                raise ConfigError(f"attitudes: expected consecutive attitudes less than {0.9 * math.pi:.3f} rad "
                                  f"apart, got {steps[i]:.3f} rad between waypoints {i} and {i + 1}")
        elif self.attitudes is not None:
            raise ConfigError("attitudes: only used with heading = 'waypoints'")

        # corners: turn angle, blend length L, set-back d (module docstring)
        delta = np.zeros(n)
        L = np.zeros(n)
        d = np.zeros(n)
        dev = np.zeros(n)
        for j in range(1, n - 1):
            c = float(np.clip(dirs[j - 1] @ dirs[j], -1.0, 1.0))
            delta[j] = math.acos(c)
            if delta[j] < 1e-9:
                delta[j] = 0.0
                continue
            if delta[j] > math.radians(MAX_TURN_DEG):
                raise ConfigError(f"waypoints: the turn at waypoint {j} is {math.degrees(delta[j]):.1f} deg; expected "
                                  f"at most {MAX_TURN_DEG:g} deg (insert a waypoint to split a reversal)")
            d_per, dev_per = blend_geometry(delta[j])
            room = 0.5 * min(lengths[j - 1], lengths[j])  # each corner may use half of each adjacent leg
            if radius is None:
                L[j] = min(tol / dev_per, room / d_per)
            else:
                L[j] = _S5_PEAK * delta[j] * radius  # kappa_max = (15/8) Delta / L = 1 / r
                if L[j] * dev_per > tol * (1 + 1e-12):
                    raise ConfigError(
                        f"turn_radius: {radius:g} m makes the turn at waypoint {j} ({math.degrees(delta[j]):.0f} deg) "
                        f"deviate {L[j] * dev_per:.3g} m from the waypoint, more than tolerance = {tol:g} m; expected "
                        f"turn_radius <= {tol / dev_per / (_S5_PEAK * delta[j]):.3g} m")
                if L[j] * d_per > room * (1 + 1e-12):
                    raise ConfigError(
                        f"turn_radius: {radius:g} m makes the turn at waypoint {j} start {L[j] * d_per:.3g} m before "
                        f"it, more than half of the adjacent leg ({2 * room:.3g} m); expected turn_radius <= "
                        f"{room / d_per / (_S5_PEAK * delta[j]):.3g} m")
            d[j] = L[j] * d_per
            dev[j] = L[j] * dev_per

        # pieces in arc length
        pieces: list[_Piece] = []
        s = 0.0
        idx = 0
        for i in range(n - 1):
            a = W[i] + d[i] * dirs[i]
            ln = lengths[i] - d[i] - d[i + 1]
            pieces.append(_Piece(s, ln, "line", idx, f"leg {i} (waypoint {i} -> {i + 1})", a, dirs[i], dirs[i],
                                 0.0))
            s += ln
            idx += 1
            j = i + 1
            if j < n - 1 and L[j] > 0.0:
                e1 = dirs[j - 1]
                e2 = dirs[j] - (dirs[j] @ e1) * e1
                e2 = e2 / np.linalg.norm(e2)
                pieces.append(_Piece(s, L[j], "blend", idx, f"turn at waypoint {j}", W[j] - d[j] * e1, e1, e2,
                                     delta[j]))
                s += L[j]
                idx += 1
        set_field(self, "_pieces", pieces)
        set_field(self, "_s_starts", [p.s0 for p in pieces])

        # speed at every interior waypoint (constant through its blend), 0 at both ends
        node = np.zeros(n)
        for j in range(1, n - 1):
            cap = min(v_leg[j - 1], v_leg[j])
            if L[j] > 0.0:
                kmax = _S5_PEAK * delta[j] / L[j]
                cap = min(cap, math.sqrt(alat / kmax))  # v^2 kappa <= a_lat
                if wmax is not None:
                    cap = min(cap, wmax / kmax)  # v kappa <= yaw-rate limit
            node[j] = cap
        straight = lengths - d[:-1] - d[1:]
        k = 0.75 / amax  # ramp distance = k |v1^2 - v0^2| (module docstring)
        for i in range(n - 1):  # forward pass: reachable from the previous node
            node[i + 1] = min(node[i + 1], math.sqrt(node[i] ** 2 + straight[i] / k))
        for i in range(n - 2, -1, -1):  # backward pass: can stop / slow for the next node
            node[i] = min(node[i], math.sqrt(node[i + 1] ** 2 + straight[i] / k))
        timing: list[_Timing] = []
        t = 0.0
        for p in pieces:
            if p.kind == "blend":
                j = int(p.label.rsplit(" ", 1)[1])
                timing.append(_Timing(t, p.length / node[j], p.s0, node[j], 0.0))
                t += p.length / node[j]
                continue
            i = int(p.label.split(" ")[1])
            va, vb = node[i], node[i + 1]
            vc = min(v_leg[i], math.sqrt(0.5 * (straight[i] / k + va * va + vb * vb)))
            vc = max(vc, va, vb)  # rounding guard; the passes guarantee this
            sa = k * (vc * vc - va * va)
            sb = k * (vc * vc - vb * vb)
            sc = max(straight[i] - sa - sb, 0.0)
            s0 = p.s0
            for v0, v1, dist in ((va, vc, sa), (vc, vc, sc), (vc, vb, sb)):
                if dist <= 1e-12:
                    continue
                T = _RAMP * abs(v1 - v0) / amax if v1 != v0 else dist / v0  # peak accel = a_max
                timing.append(_Timing(t, T, s0, v0, v1 - v0))
                t += T
                s0 += dist
        if not t <= MAX_TIME:  # each limit has its floor, yet a long path at the slowest ones takes longer
            raise ConfigError(
                f"max_speed: the mission's {s:.6g} m take {t:.6g} s within these limits (max_speed = {describe(vmax)} m/s, "
                f"max_acceleration = {describe(amax)} m/s^2, max_lateral_acceleration = {describe(alat)} m/s^2, max_yaw_rate = "
                f"{describe(wmax)} rad/s, speeds); expected a mission of at most {MAX_TIME:g} s: raise the limits or "
                f"shorten the path")
        set_field(self, "_timing", timing)
        set_field(self, "_t_starts", [tm.t0 for tm in timing])
        set_field(self, "_t_end", t)
        set_field(self, "_s_end", s)

        # waypoint passing times (apex of the blend, or the waypoint itself)
        t_wp = np.zeros(n)
        t_wp[-1] = t
        for p in pieces:
            if p.kind == "blend":
                j = int(p.label.rsplit(" ", 1)[1])
                t_wp[j] = self._time_at(p.s0 + 0.5 * p.length)
            elif p.index > 0 and pieces[p.index - 1].kind == "line":
                j = int(p.label.split(" ")[1])
                t_wp[j] = self._time_at(p.s0)
        for name, value in (("waypoints", W), ("speeds", v_leg), ("look_at", look), ("attitudes", att)):
            set_field(self, name, None if value is None else readonly(value))
        for name, value in (("max_speed", vmax), ("max_acceleration", amax), ("tolerance", tol),
                            ("turn_radius", radius), ("max_lateral_acceleration", alat), ("max_yaw_rate", wmax),
                            ("yaw", yaw)):
            set_field(self, name, value)
        set_field(self, "_t_wp", readonly(t_wp))
        set_field(self, "_dev", readonly(dev))
        set_field(self, "_node", readonly(node))
        if att is not None:
            set_field(self, "_rotvec", [log_so3(att[i].T @ att[i + 1]) for i in range(n - 1)])
        self._check_heading()

    def position_bound(self, t_end: float | None = None) -> float:
        """A bound on ``|coordinate|`` [m] over ``[0, t_end]`` (the whole mission for None):
        the smaller of the waypoints' largest (the path, legs and the blends inside their
        corners, lies in their convex hull) and the first waypoint's plus the arc length
        travelled by ``t_end`` (a 2 s run had been refused for a waypoint 6e5 m ahead)."""
        t_end = check_t_end(self, t_end)
        hull = float(np.max(np.abs(self.waypoints)))
        if t_end is None:
            return hull
        travelled = self._progress(max(t_end, 0.0))[0]
        return min(hull, float(np.max(np.abs(self.waypoints[0]))) + travelled)

    def _check_heading(self) -> None:
        """Reject a tangent yaw where the path is vertical and a look-at point on the path."""
        if self.heading == "path":
            for p in self._pieces:
                for u in np.linspace(0.0, 1.0, 9 if p.kind == "blend" else 1):
                    T = self._geom(p, p.s0 + u * p.length)[1]
                    if T[0] ** 2 + T[1] ** 2 < 1e-4:
                        raise ConfigError(
                            f"heading: 'path' follows the horizontal tangent, undefined on {p.label} (vertical); "
                            f"expected heading = 'fixed' or 'waypoints' for vertical legs")
        elif self.heading == "towards":
            # the horizontal distance to every piece: exact on a line, every 5 cm on a blend (400 samples of
            # the whole path had missed a point on a 2000 m leg, and printed the sample's distance)
            near = math.inf
            for p in self._pieces:
                if p.kind == "line":
                    a, d = p.start[:2], p.e1[:2] * p.length
                    w = float(np.clip(np.dot(self.look_at - a, d) / max(float(np.dot(d, d)), 1e-300), 0.0, 1.0))
                    near = min(near, math.hypot(*(self.look_at - a - w * d)))
                    continue
                # the distance is 1-Lipschitz in arc length: on [a, b] it is at least (d_a + d_b - (b - a)) / 2,
                # so bisect only where that bound is below 0.5 m (every 5 cm on every blend had taken 110 s on
                # 300 corners, and 76 s where the blends pass near the point)
                def dist(u, p=p):
                    return math.hypot(*(self.look_at - self._geom(p, p.s0 + u * p.length)[0][:2]))

                stack = [(0.0, 1.0, dist(0.0), dist(1.0))]
                while stack and near >= 0.5:
                    a, b, da, db = stack.pop()
                    near = min(near, da, db)
                    span = (b - a) * p.length
                    if (da + db - span) / 2.0 >= 0.5 or span < 1e-3:
                        continue
                    m = 0.5 * (a + b)
                    dm = dist(m)
                    stack += [(a, m, da, dm), (m, b, dm, db)]
            if near < 0.5:
                got, least = apart(near, 0.5)  # 0.4999 had read "0.5 m ... at least 0.5 m"
                raise ConfigError(f"look_at: {self.look_at.tolist()} is {got} m from the path (horizontally); "
                                  f"expected at least {least} m (the yaw towards it is undefined on it)")

    # -- evaluation -----------------------------------------------------------------------
    def _piece_at(self, s: float) -> _Piece:
        return self._pieces[max(bisect.bisect_right(self._s_starts, s) - 1, 0)]

    def _time_at(self, s: float) -> float:
        """Inverse of s(t) by bisection (used at construction only)."""
        lo, hi = 0.0, self._t_end
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if self._progress(mid)[0] < s:
                lo = mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def _progress(self, t: float) -> tuple[float, float, float]:
        """Arc length [m], speed [m/s] and tangential acceleration [m/s^2] at ``t``."""
        if t >= self._t_end:
            return self._s_end, 0.0, 0.0
        tm = self._timing[max(bisect.bisect_right(self._t_starts, t) - 1, 0)]
        tau = (t - tm.t0) / tm.T
        # v = v0 + dv S3(tau); s = s0 + T (v0 tau + dv (tau^3 - tau^4 / 2)); a = dv S3'(tau) / T
        s = tm.s0 + tm.T * (tm.v0 * tau + tm.dv * (tau**3 - 0.5 * tau**4))
        v = tm.v0 + tm.dv * tau * tau * (3.0 - 2.0 * tau)
        a = tm.dv * 6.0 * tau * (1.0 - tau) / tm.T
        return s, v, a

    def _geom(self, p: _Piece, s: float):
        """Position, unit tangent T and its arc-length derivatives T_s, T_ss at ``s``."""
        sig = min(max(s - p.s0, 0.0), p.length)
        if p.kind == "line":
            z = np.zeros(3)
            return p.start + sig * p.e1, p.e1, z, z
        u = sig / p.length
        S, dS, ddS = _s5(u)
        th = p.delta * S
        th_s = p.delta * dS / p.length  # curvature kappa
        th_ss = p.delta * ddS / p.length**2
        c, sn = math.cos(th), math.sin(th)
        T = c * p.e1 + sn * p.e2
        N = -sn * p.e1 + c * p.e2
        cx, cy = _chord(p.delta, u)
        pos = p.start + p.length * (cx * p.e1 + cy * p.e2)
        return pos, T, th_s * N, th_ss * N - th_s * th_s * T  # T_s = kappa N, T_ss = kappa_s N - kappa^2 T

    def _yaw_path(self, T, Ts, Tss, v, a):
        # psi = atan2(T_y, T_x): psi_s = c / h2, psi_ss = (c_s h2 - c h2_s) / h2^2 (quotient rule)
        h2 = T[0] ** 2 + T[1] ** 2
        c = T[0] * Ts[1] - T[1] * Ts[0]
        cs = T[0] * Tss[1] - T[1] * Tss[0]
        h2s = 2.0 * (T[0] * Ts[0] + T[1] * Ts[1])
        psi_s = c / h2
        psi_ss = (cs * h2 - c * h2s) / (h2 * h2)
        return math.atan2(T[1], T[0]) + self.yaw, psi_s * v, psi_ss * v * v + psi_s * a

    def _yaw_towards(self, pos, dp, ddp):
        # psi = atan2(dy, dx) with delta = q - p: same quotient rule in time, delta' = -p', delta'' = -p''
        dx, dy = self.look_at[0] - pos[0], self.look_at[1] - pos[1]
        ex, ey, fx, fy = -dp[0], -dp[1], -ddp[0], -ddp[1]
        h2 = dx * dx + dy * dy
        c = dx * ey - dy * ex
        cs = dx * fy - dy * fx
        h2s = 2.0 * (dx * ex + dy * ey)
        return math.atan2(dy, dx) + self.yaw, c / h2, (cs * h2 - c * h2s) / (h2 * h2)

    def _attitude_waypoints(self, t: float):
        n = self.waypoints.shape[0]
        tw = self._t_wp
        if t >= tw[-1]:
            z = np.zeros(3)
            return self.attitudes[-1], z, z
        i = min(max(int(np.searchsorted(tw, t, side="right")) - 1, 0), n - 2)
        Ti = tw[i + 1] - tw[i]
        tau = (t - tw[i]) / Ti
        S, dS, ddS = _s5(tau)
        r = self._rotvec[i]
        # R = R_i exp(S5 hat(r)); body rate r S5' / T_i, its derivative r S5'' / T_i^2 (module docstring)
        return self.attitudes[i] @ exp_so3(S * r), r * dS / Ti, r * ddS / (Ti * Ti)

    def sample(self, t: float) -> ReferenceSample:
        t = float(t)
        if not (t >= 0.0 and math.isfinite(t)):
            raise ConfigError(f"{type(self).__name__}.sample: t: expected a finite time >= 0 s (a mission starts "
                              f"at its first waypoint at t = 0), got {describe(t)}")
        s, v, a = self._progress(t)
        p = self._piece_at(s)
        pos, T, Ts, Tss = self._geom(p, s)
        dp = v * T  # p' = s' T
        ddp = a * T + v * v * Ts  # p'' = s'' T + s'^2 T_s
        if self.heading == "waypoints":
            R, omega, domega = self._attitude_waypoints(t)
        else:
            if self.heading == "path":
                psi, dpsi, ddpsi = self._yaw_path(T, Ts, Tss, v, a)
            elif self.heading == "towards":
                psi, dpsi, ddpsi = self._yaw_towards(pos, dp, ddp)
            else:
                psi, dpsi, ddpsi = self.yaw, 0.0, 0.0
            R = rot_z(psi)  # level: R_nr = Rz(psi), so Omega_r = psi' e3 (eq. (3))
            omega = np.array([0.0, 0.0, dpsi])
            domega = np.array([0.0, 0.0, ddpsi])
        nu = R.T @ dp  # eq. (3): p' = R nu_r0
        dnu = R.T @ ddp - cross(omega, nu)  # d/dt (R^T p') with R' = R hat(Omega_r), eq. (3)
        return ReferenceSample(pos, R, nu, omega, dnu, domega)

    # -- properties -------------------------------------------------------------------------
    @property
    def t_end(self) -> float:
        """Time at which the last waypoint is reached [s]; the pose is held afterwards."""
        return float(self._t_end)

    @property
    def length(self) -> float:
        """Path length [m]."""
        return float(self._s_end)

    @property
    def corner_deviation(self) -> NDArray[np.float64]:
        """(n,) distance of the path from each waypoint [m] (0 at the ends and straight joins)."""
        return self._dev

    @property
    def waypoint_times(self) -> NDArray[np.float64]:
        """(n,) time at which the path passes (the apex nearest) each waypoint [s]."""
        return self._t_wp

    @property
    def segments(self) -> list[str]:
        """Labels of the legs and turns, in order (the ``index`` of :class:`SegmentDemand`)."""
        return [p.label for p in self._pieces]

    def segment_times(self) -> list[tuple[float, float]]:
        """(t_start, t_end) [s] of every segment of :attr:`segments`."""
        ends = [self._time_at(p.s0 + p.length) if p is not self._pieces[-1] else self._t_end
                for p in self._pieces]
        return list(zip([0.0] + ends[:-1], ends))

    def segment_at(self, t: float) -> int:
        """Index of the segment the reference is on at time ``t`` [s] (a finite number)."""
        return self._piece_at(self._progress(as_float("t", t))[0]).index

    def describe(self) -> str:
        return (f"waypoint mission, {self.waypoints.shape[0]} waypoints, {self.length:.1f} m in {self.t_end:.1f} s, "
                f"heading {self.heading}")

    # -- thrust feasibility -------------------------------------------------------------------
    def feasibility(self, params, layout=None, *, margin: float = 1.0, dt: float = 0.1,
                    weights: Sequence[float] | None = None, current: ArrayLike | None = None) -> FeasibilityReport:
        """Inverse-dynamics wrench along the mission against the thrusters' reach.

        Parameters
        ----------
        params : VehicleParams
            The vehicle (M, J, drag, W, B, r_B) whose inverse dynamics of eq. (2) give the
            demand (:func:`~auvtrack.control.baselines.open_loop.reference_wrench`).
        layout : ThrusterLayout or None
            Default: ``ThrusterLayout.from_vehicle(params)``.
        margin : float
            Fraction of every thruster limit the feed-forward may use, in (0, 1]
            (the rest is left for feedback).
        dt : float
            Sampling step [s] (every segment is also sampled at its midpoint).
        weights : sequence of 6 floats or None
            Weights of the saturating allocator (as the scenario's ``[actuators]``).
        current : array_like, shape (3,), or None
            A known constant current, NED [m/s]: drag and added-mass terms act on the
            velocity relative to the water (errata), so a leg against the current needs
            more thrust and one with it less. ``None``: still water.

        Returns
        -------
        FeasibilityReport
            Per segment: worst demand, demand/reach ratio, whether the saturating
            allocation (the run's criterion, :meth:`ThrusterActuators.saturated`) fails.
        """
        from scipy.optimize import linprog

        from ..actuators import SaturatingAllocator, ThrusterLayout
        from ..control.baselines.open_loop import reference_wrench

        margin = as_float("margin", margin, positive=True)
        if not 0.01 <= margin <= 1.0:
            raise ConfigError(f"margin: expected a fraction of the thrust limits in [0.01, 1], got {describe(margin)}")
        dt = as_float("dt", dt, positive=True)
        dt_min = self._t_end / MAX_FEASIBILITY_SAMPLES
        if dt < dt_min:  # the check costs one allocation per sample: refuse instead of hanging
            raise ConfigError(f"dt: expected a sampling step >= {dt_min:.6g} s (the mission's {self._t_end:.6g} s "
                              f"in at most {MAX_FEASIBILITY_SAMPLES} samples), got {describe(dt)}")
        v_c = None if current is None else as_vector("current", current)
        if layout is not None and not isinstance(layout, ThrusterLayout):
            raise ArgumentTypeError(f"layout: expected a ThrusterLayout or None, got {describe(layout)}")
        lay = ThrusterLayout.from_vehicle(params) if layout is None else layout
        B = lay.configuration_matrix
        lo, hi = lay.thrust_min * margin, lay.thrust_max * margin
        alloc = SaturatingAllocator(B, lo, hi, weights=weights)
        spans = self.segment_times()
        times = np.unique(np.concatenate([np.arange(0.0, self._t_end, dt), [0.5 * (a + b) for a, b in spans],
                                          [self._t_end]]))
        Bpinv = np.linalg.pinv(B)
        worst: dict[int, tuple[float, float, NDArray, bool]] = {}
        for t in times:
            seg = self.segment_at(t) if t < self._t_end else len(self._pieces) - 1
            f, tq = reference_wrench(self.sample(float(t)), params, v_c)  # relative-velocity drag with a current
            w = np.concatenate([f, tq])
            u = alloc.allocate(w)
            err = float(np.linalg.norm(B @ u - w))
            sat = err > 1e-9 * float(np.linalg.norm(w)) + 1e-12  # ThrusterActuators.saturated
            up = Bpinv @ w
            use = float(np.max(np.where(up >= 0, up / hi, up / lo)))  # min-norm thrust against its limits
            score = (1.0 + err) if sat else min(use, 1.0) * 0.999999  # rank saturated samples above the rest
            prev = worst.get(seg)
            if prev is None or score > prev[0]:
                worst[seg] = (score, float(t), w, sat or (prev is not None and prev[3]))
            elif sat:
                worst[seg] = (prev[0], prev[1], prev[2], True)
        out = []
        for seg, (score, t, w, sat) in sorted(worst.items()):
            nw = float(np.linalg.norm(w))
            if nw < 1e-12:
                ratio = 0.0
            else:
                # largest s with B u = s w inside the limits (a linear programme): reach along w
                A_eq = np.hstack([B, -w[:, None]])
                res = linprog(np.r_[np.zeros(lay.n), -1.0], A_eq=A_eq, b_eq=np.zeros(6),
                              bounds=list(zip(lo.tolist(), hi.tolist())) + [(0.0, None)], method="highs")
                ratio = 1.0 / res.x[-1] if res.status == 0 and res.x[-1] > 0 else math.inf
            p = self._pieces[seg]
            out.append(SegmentDemand(seg, p.label, spans[seg][0], spans[seg][1], t, tuple(w[:3].tolist()),
                                     tuple(w[3:].tolist()), float(ratio), bool(sat)))
        return FeasibilityReport(tuple(out), margin, str(getattr(params, "key", "the vehicle")),
                                 None if v_c is None else tuple(float(c) for c in v_c))


def attitudes_from_headings(headings: ArrayLike) -> NDArray[np.float64]:
    """(n, 3, 3) level attitudes ``Rz(psi_i)`` from headings [rad]."""
    h = real_values("headings", headings, "headings [rad]").reshape(-1)
    if h.size == 0 or not np.all(np.isfinite(h)):
        raise ConfigError(f"headings: expected at least one finite heading [rad], got {describe(h.tolist())}")
    return np.stack([rot_z(x) for x in h])
