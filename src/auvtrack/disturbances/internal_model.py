"""The paper's internal model of bounded uncertain inputs, Section IV, with the errata.

For one channel (force ``phi`` or moment ``tau``) with ellipsoid matrix ``P``:

    phi' P phi <= 1                                                      (15)
    P^1/2 phi = (I + hat(Xi)) P^1/2 phi_bar                              (16), (17)
    Xi = Xi_bar + b eta_bar,   eta_bar = P^1/2 phi_bar                   (18) (errata: the consistent reading of (22))
    eta_bar' = -eps eta_bar - kappa Xi_bar,   Xi_bar' = zeta x Xi_bar    (29)-(30), errata: rate constant kappa

Because ``eta_bar x eta_bar = 0`` the term ``b eta_bar`` of (18) never changes ``phi``: a
disturbance that satisfies (16)+(18) equals the generator's signal exactly (errata: the
internal model assumes the disturbance is already known). (29)-(30) are solved here in
closed form for constant ``eps, zeta, kappa``:

    Xi_bar(t)  = exp(t hat(zeta)) Xi_bar(0)
    eta_bar(t) = e^{-eps t} eta_bar(0) - kappa (eps I + hat(zeta))^-1 (exp(t hat(zeta)) - e^{-eps t} I) Xi_bar(0)

The disturbance generator :class:`InternalModelDisturbance` can add "the generator's own
decaying transient" ``e(t) = e^{-eps t} exp(t hat(zeta)) e0`` (the solution of (21)), and
can be scaled to violate the declared bound by a chosen margin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, ConfigError, ParameterError, describe
from ..geometry import cross, exp_so3, hat
from ..validation import as_float, as_text, as_vector, readonly, shaped_array, spd_matrix
from .base import check_call_time

#: accepted decay rates eps [1/s] of the internal model (29), like the gains' range
RATE_RANGE = (1e-12, 1e12)

#: the largest ellipsoid measure ``sqrt(phi' P phi)`` (15) a generated signal may start at: 1e12
#: times its declared bound, far past any violation a study asks for
#: (:meth:`InternalModelDisturbance.violating` allows a margin of at most :data:`MAX_MARGIN`) and
#: far inside overflow (scale = 1e308 had reached the loop as an infinite force, reported as
#: "force.ellipsoid_ratio: value")
MAX_START_RATIO = 1e12
#: the largest margin by which :meth:`InternalModelDisturbance.violating` leaves the bound (15)
MAX_MARGIN = 1e6

__all__ = ["ConingChannel", "InternalModel", "InternalModelDisturbance"]


@dataclass(frozen=True, eq=False)
class ConingChannel:
    """One channel of the internal model (force or moment), eq. (15)-(18), (29)-(30).

    Parameters
    ----------
    P : SPD 3x3 (or 3 diagonal entries) [1/N^2 or 1/(N m)^2], the ellipsoid (15)
    estimate0 : (3,) initial estimate ``phi_bar(0)`` [N or N m]; it must lie in the bound
        set (15), ``estimate0' P estimate0 <= 1``: Section IV, "the ellipsoidal magnitude
        bounds given by (15) are also satisfied by the force estimate" (ParameterError
        naming ``<name>.estimate0`` otherwise)
    Xi0 : (3,) initial coning vector estimate ``Xi_bar(0)`` [-]
    eps : decay rate [1/s] (> 0)
    zeta : (3,) coning rate [rad/s]
    kappa : rate constant coupling Xi_bar into eta_bar [1/s] (errata)
    name : "force" or "torque" (for messages)
    """

    P: NDArray[np.float64]
    estimate0: NDArray[np.float64]
    Xi0: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    eps: float = 0.1
    zeta: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    kappa: float = 0.0
    name: str = "force"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "name", as_text("ConingChannel.name", self.name))
        P = spd_matrix(f"{self.name}.P", self.P)
        set_(self, "P", P)
        w, V = np.linalg.eigh(P)
        set_(self, "_sqrtP", readonly(V @ np.diag(np.sqrt(w)) @ V.T))  # sqrtP is public: read-only
        set_(self, "_sqrtP_inv", readonly(V @ np.diag(1.0 / np.sqrt(w)) @ V.T))
        set_(self, "estimate0", as_vector(f"{self.name}.estimate0", self.estimate0))
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is inf: refused below
            r0 = self.ellipsoid_ratio(self.estimate0)
        if not r0 <= 1.0 + 1e-12:  # Section IV: the estimate satisfies (15) too; also rejects an overflow (nan)
            raise ParameterError(
                f"{self.name}.estimate0: expected an estimate inside the bound set (15), "
                f"estimate0' P estimate0 <= 1, got {describe(self.estimate0.tolist())} with "
                f"sqrt(estimate0' P estimate0) = {r0:.6g}"
            )
        set_(self, "Xi0", as_vector(f"{self.name}.Xi0", self.Xi0))
        set_(self, "zeta", as_vector(f"{self.name}.zeta", self.zeta))
        set_(self, "eps", as_float(f"{self.name}.eps", self.eps, positive=True))
        if not RATE_RANGE[0] <= self.eps <= RATE_RANGE[1]:  # 1e-300: V_bar's weight c ~ 1/eps (33) overflows
            raise ParameterError(f"{self.name}.eps: expected a decay rate in [{RATE_RANGE[0]:g}, {RATE_RANGE[1]:g}] "
                                 f"1/s, got {describe(self.eps)}")
        set_(self, "kappa", as_float(f"{self.name}.kappa", self.kappa, nonnegative=True))
        for key, rate in (("zeta", math.hypot(*map(float, self.zeta))), ("kappa", self.kappa)):
            if not rate <= RATE_RANGE[1]:  # zeta = 1e308 had made closed_form(1.8) NaN silently
                raise ParameterError(f"{self.name}.{key}: expected a rate of at most {RATE_RANGE[1]:g} 1/s, got "
                                     f"{describe(getattr(self, key).tolist() if key == 'zeta' else self.kappa)} "
                                     f"(|{key}| = {rate:.3g} 1/s)")
        set_(self, "_resolvent", np.linalg.inv(self.eps * np.eye(3) + hat(self.zeta)))

    @property
    def sqrtP(self) -> NDArray[np.float64]:
        """The positive definite square root P^1/2."""
        return self._sqrtP  # type: ignore[attr-defined]

    @property
    def eta_bar0(self) -> NDArray[np.float64]:
        return self.sqrtP @ self.estimate0

    def closed_form(self, t: float) -> tuple[NDArray, NDArray]:
        """``(eta_bar(t), Xi_bar(t))``, the exact solution of (29)-(30)."""
        t = check_call_time(f"{self.name}.closed_form", t)
        E = exp_so3(t * self.zeta)
        decay = math.exp(-self.eps * t)
        Xi = E @ self.Xi0  # (30)
        # (E - decay I) Xi0 = (E Xi0 - Xi0) + (1 - decay) Xi0, the last with expm1: eps t = 2e-12 had lost 5 digits
        drift = (Xi - self.Xi0) - math.expm1(-self.eps * t) * self.Xi0
        eta = decay * self.eta_bar0 - self.kappa * (self._resolvent @ drift)  # (29)
        return eta, Xi

    def rates(self, eta_bar: NDArray, Xi_bar: NDArray) -> tuple[NDArray, NDArray]:
        """Right-hand side of (29)-(30) as corrected: ``(-eps eta - kappa Xi, zeta x Xi)``;
        ``eta_bar``, ``Xi_bar`` of shape (3,)."""
        eta_bar, Xi_bar = _vec3(self, "rates", "eta_bar", eta_bar), _vec3(self, "rates", "Xi_bar", Xi_bar)
        return -self.eps * eta_bar - self.kappa * Xi_bar, cross(self.zeta, Xi_bar)

    def signal(self, eta_bar: NDArray, Xi: NDArray) -> NDArray:
        """``P^-1/2 (I + hat(Xi)) eta_bar`` (eq. (16) with Xi, eq. (27) with Xi_bar); (3,) each."""
        eta_bar, Xi = _vec3(self, "signal", "eta_bar", eta_bar), _vec3(self, "signal", "Xi", Xi)
        return self._sqrtP_inv @ (eta_bar + cross(Xi, eta_bar))  # type: ignore[attr-defined]

    def from_eta(self, eta: NDArray) -> NDArray:
        """``P^-1/2 eta`` (3,): the signal of the normalised state ``eta`` (16)."""
        return self._sqrtP_inv @ _vec3(self, "from_eta", "eta", eta)  # type: ignore[attr-defined]

    def peak_ratio(self, t1: float, transient=None) -> tuple[float, float]:
        """``(ratio, t)``: the largest ellipsoid measure ``sqrt(phi' P phi)`` (15) over
        ``[0, t1]`` of the model's signal ``phi = P^-1/2 (I + hat(Xi_bar)) eta_bar`` (16),
        (27) with the generator's closed form (29)-(30), plus ``P^-1/2`` times the
        transient ``e^{-eps t} exp(t hat(zeta)) e0`` (21) when ``transient = e0`` (3,) is
        given; and the time it is reached. The ``b eta_bar`` of (18) changes nothing
        (``eta_bar x eta_bar = 0``); the measure is ``|P^1/2 phi|``. ``t1`` a time [s] in
        ``[0, 1e12]``, like every time a disturbance is evaluated at.

        The search stops after 40 decay times ``1/eps`` (the signal's norm is constant from
        there). Up to 5000 turns of ``zeta`` in that span: a grid of at least 2001 times with 20
        per turn; its local maxima (end points included) ranked by the parabola through their
        three samples and the top 5 (and the end points) refined by a bounded scalar search (``scipy.optimize.minimize_scalar``; the grid alone had
        under-estimated peaks by up to 1.2 %). Beyond 5000 turns: the maximum over decay level
        and angle taken independently (``_peak_over_decay_and_angle``), an upper bound tight to
        the decay within one turn (a grid capped at 1e5 times had missed 45 %).

        The paper assumes the model's signal satisfies (15) (Section IV: "the ellipsoidal
        magnitude bounds given by (15) are also satisfied by the force estimate"); a scenario
        refuses a model that leaves it (:mod:`auvtrack.sim.scenario`)."""
        from ..trajectories.base import MAX_TIME

        t1 = as_float(f"{self.name}.peak_ratio: t1", t1)
        if not 0.0 <= t1 <= MAX_TIME:  # as every time a disturbance is evaluated at
            raise ParameterError(f"{self.name}.peak_ratio: t1: expected a time in [0, {MAX_TIME:g}] s, got {describe(t1)}")
        e0 = None if transient is None else as_vector(f"{self.name}.peak_ratio: transient", transient)
        omega = math.hypot(*map(float, self.zeta))
        # x(t) = d U(theta) + E(theta) B with d = e^{-eps t}, theta = |zeta| t (see _parts): after
        # 40 decay times (d < 5e-18) |x| = |B|, constant, so the search stops there
        T = min(t1, 40.0 / self.eps)
        best = []
        if T < t1:
            best.append((float(np.linalg.norm(self._parts(e0)[2])), t1))
        turns = T * omega / (2 * math.pi)
        if turns <= 5000:  # 20 samples a turn at most 1e5
            best.append(self._peak_on_grid(T, e0, int(max(2001, 20 * turns + 1))))
        else:  # d and theta as independent: an upper bound, tight when d changes little within a turn
            best.append(self._peak_over_decay_and_angle(T, e0))
        r, t = max(best)
        return (math.inf, t) if math.isnan(r) else (r, t)

    def _parts(self, e0: NDArray | None) -> tuple[NDArray, NDArray, NDArray]:
        """``(a, c, B)`` with ``P^1/2 phi(t) = d (a + (E c) x a + E e0) + E B``: from (29)-(30),
        ``eta_bar = d a + E b``, ``a = eta_bar(0) + kappa R Xi0``, ``b = -kappa R Xi0``
        (``R = (eps I + hat(zeta))^-1`` commutes with ``E = exp(t hat(zeta))``), ``Xi_bar = E c``,
        ``c = Xi0``, and ``B = b + c x b`` (a rotation keeps cross products)."""
        with np.errstate(all="ignore"):
            Rx = self._resolvent @ self.Xi0
            a = self.eta_bar0 + self.kappa * Rx
            b = -self.kappa * Rx
            return a, self.Xi0, b + np.cross(self.Xi0, b)

    def _peak_on_grid(self, T: float, e0, n: int) -> tuple[float, float]:
        """The largest ``|P^1/2 phi|`` on ``n`` times of ``[0, T]``: the local maxima within 5 % of
        the largest (end points included), ranked by the parabola through their three samples,
        the top 5 and the end points refined by a bounded scalar search between their grid
        neighbours."""
        from scipy.optimize import minimize_scalar

        t = np.linspace(0.0, T, n)
        r = self._scaled_norm(t, e0)
        i = int(np.argmax(r))
        best = (float(r[i]), float(t[i]))
        if not math.isfinite(best[0]) or n < 3:
            return best
        pad = np.concatenate([[-np.inf], r, [-np.inf]])
        peaks = np.flatnonzero((pad[1:-1] >= pad[:-2]) & (pad[1:-1] >= pad[2:]) & (r >= 0.95 * best[0]))
        # rank the peaks by their parabola through the three samples (ends: by the sample), refine the top 5
        inner = (peaks > 0) & (peaks < n - 1)
        rank = r[peaks].copy()
        j = peaks[inner]
        curv = 2 * r[j] - r[j - 1] - r[j + 1]
        with np.errstate(all="ignore"):
            rank[inner] = np.where(curv > 0, r[j] + (r[j + 1] - r[j - 1]) ** 2 / (8 * curv), r[j])
        ends = peaks[~inner]  # no parabola to rank them by: always refined
        # and the first and last 3 peaks of the band: |d U + V| is convex in the decay d, so under a slow decay the
        # peak is in the first or the last turns, where a parabola's error can outweigh the decay between turns
        for j in np.unique(np.concatenate([peaks[inner][np.argsort(rank[inner])[::-1][:5]], ends, peaks[:3],
                                           peaks[-3:]])):
            lo, hi = float(t[max(j - 1, 0)]), float(t[min(j + 1, n - 1)])
            res = minimize_scalar(lambda s: -self._scaled_norm_at(s, e0), bounds=(lo, hi), method="bounded",
                                  options={"xatol": 1e-9 * (hi - lo)})
            if -res.fun > best[0]:
                best = (float(-res.fun), float(res.x))
        return best

    def _peak_over_decay_and_angle(self, T: float, e0) -> tuple[float, float]:
        """``max |d U(theta) + E(theta) B|`` over ``d`` in ``[e^{-eps T}, 1]`` and every angle:
        with more than 5000 turns of ``zeta`` in ``[0, T]`` each decay level meets every angle
        within a turn, so this bound is the peak to within the decay over one turn. For a
        fixed angle ``|d U + V|^2`` is a convex quadratic in ``d``, so its maximum is at
        ``d = 1`` (reported at t = 0) or ``d = e^{-eps T}`` (at t = T): a search over the
        angle alone, on 3600 angles refined by a bounded scalar search."""
        from scipy.optimize import minimize_scalar

        a, c, B = self._parts(e0)
        n_axis = self.zeta / math.hypot(*map(float, self.zeta))

        def norm(theta, d):
            E = exp_so3(np.atleast_1d(theta)[:, None] * n_axis)
            U = a + np.cross(E @ c, a) + (E @ e0 if e0 is not None else 0.0)
            with np.errstate(all="ignore"):
                return np.linalg.norm(d * U + E @ B, axis=1)

        best = (-math.inf, 0.0)
        grid = np.linspace(0.0, 2 * math.pi, 3600, endpoint=False)
        for d, t_rep in ((1.0, 0.0), (math.exp(-self.eps * T), T)):
            r = norm(grid, d)
            k = int(np.nanargmax(r)) if np.any(np.isfinite(r)) else 0
            value = float(r[k])
            if math.isfinite(value):
                step = grid[1] - grid[0]
                res = minimize_scalar(lambda th: -float(norm(th, d)[0]), bounds=(grid[k] - step, grid[k] + step),
                                      method="bounded", options={"xatol": 1e-13})
                value = max(value, float(-res.fun))
            best = max(best, (value, t_rep))
        return best

    def _scaled_norm_at(self, t: float, e0: NDArray | None) -> float:
        """:meth:`_scaled_norm` at one time ``t`` [s] (the refinement's many single calls)."""
        E = exp_so3(t * self.zeta)  # (3, 3): the single-vector path
        d = math.exp(-self.eps * t)
        with np.errstate(all="ignore"):
            Xi = E @ self.Xi0
            eta = d * self.eta_bar0 - self.kappa * (self._resolvent @ ((Xi - self.Xi0) - math.expm1(-self.eps * t)
                                                                        * self.Xi0))
            x = eta + np.cross(Xi, eta)
            if e0 is not None:
                x = x + d * (E @ e0)
            r = float(np.linalg.norm(x))
        return math.inf if math.isnan(r) else r

    def _scaled_norm(self, t: NDArray, e0: NDArray | None) -> NDArray:
        """``|P^1/2 phi(t)|`` of :meth:`peak_ratio` at the times ``t`` (n,); NaN becomes inf."""
        E = exp_so3(t[:, None] * self.zeta)  # (n, 3, 3)
        decay = np.exp(-self.eps * t)[:, None]
        with np.errstate(all="ignore"):  # Xi0 = 1e300 overflows: inf, reported as such
            Xi = E @ self.Xi0  # (30)
            drift = (Xi - self.Xi0) - np.expm1(-self.eps * t)[:, None] * self.Xi0  # (E - decay I) Xi0, as closed_form
            eta = decay * self.eta_bar0 - self.kappa * (drift @ self._resolvent.T)  # (29), errata
            x = eta + np.cross(Xi, eta)  # P^1/2 phi of (16)
            if e0 is not None:
                x = x + decay * (E @ e0)  # (21)
            r = np.linalg.norm(x, axis=1)
        return np.where(np.isnan(r), np.inf, r)

    def ellipsoid_ratio(self, value: NDArray) -> float:
        """``sqrt(value' P value)``: <= 1 inside the bound (15); ``value`` (3,) finite."""
        value = shaped_array(f"{self.name}.ellipsoid_ratio: value", value, (3,), finite=True)
        return float(np.sqrt(max(value @ self.P @ value, 0.0)))


def _vec3(ch, method: str, name: str, value) -> NDArray:
    """A (3,) float array for a channel method (the loop's arrays as they are; NaN passes)."""
    if type(value) is np.ndarray and value.shape == (3,) and value.dtype.kind == "f":
        return value
    return shaped_array(f"{ch.name}.{method}: {name}", value, (3,))


@dataclass(frozen=True, eq=False)
class InternalModel:
    """The force and moment channels of Section IV."""

    force: ConingChannel
    torque: ConingChannel

    def __post_init__(self) -> None:
        for name in ("force", "torque"):
            if not isinstance(getattr(self, name), ConingChannel):
                raise ConfigError(f"InternalModel.{name}: expected a ConingChannel, got {describe(getattr(self, name))}")


@dataclass(frozen=True, eq=False)
class InternalModelDisturbance:
    """A disturbance generated by the internal model (16)-(18) (body frame).

    Parameters
    ----------
    model : InternalModel
    b_amplitude, b_frequency : the unknown scalar ``b(t) = b_amplitude sin(2 pi f t)`` of (18)
        (the same b for both channels) [-, Hz]
    transient_force, transient_torque : ``e0`` of the generator's transient ``e(t)`` [-]
        (in the ``P^1/2``-scaled space), which decays as ``e^{-eps t}`` (21)
    scale : multiplies the model's signal; ``scale != 1`` leaves the model. Use
        :meth:`violating` to exceed the declared bound by a margin. The signal at ``t = 0``
        (scaled model plus transient) must stay within :data:`MAX_START_RATIO` times the
        bound (15); ``2 pi b_frequency`` [1/s] must lie within :data:`RATE_RANGE`.

    Examples
    --------
    >>> ch = ConingChannel(P=[1e-2, 1e-2, 1e-2], estimate0=[5.0, 0, 0], eps=0.05, name="force")
    >>> tq = ConingChannel(P=[1.0, 1.0, 1.0], estimate0=[0, 0, 0.2], eps=0.05, name="torque")
    >>> d = InternalModelDisturbance(InternalModel(ch, tq))
    >>> f, t = d(0.0, None, None, None, None)
    >>> f.tolist(), round(d.bound_ratio(0.0, None, None, None, None), 3)
    ([5.0, 0.0, 0.0], 0.5)
    """

    model: InternalModel
    b_amplitude: float = 0.0
    b_frequency: float = 0.0
    transient_force: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    transient_torque: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    scale: float = 1.0

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.model, InternalModel):
            raise ConfigError(f"disturbance.model: expected an InternalModel, got {describe(self.model)}")
        set_(self, "transient_force", as_vector("disturbance.transient_force", self.transient_force))
        set_(self, "transient_torque", as_vector("disturbance.transient_torque", self.transient_torque))
        for name in ("b_amplitude", "b_frequency", "scale"):
            set_(self, name, as_float(f"disturbance.{name}", getattr(self, name)))
        f_max = RATE_RANGE[1] / (2.0 * math.pi)  # 2 pi f within the rates' range
        if not abs(self.b_frequency) <= f_max:  # 1e308 Hz: sin(inf t) is NaN
            raise ParameterError(f"disturbance.b_frequency: expected |b_frequency| <= {f_max:.4g} Hz (2 pi f within "
                                 f"{RATE_RANGE[1]:g} 1/s, the rates' range), got {describe(self.b_frequency)}")
        # at t = 0: b = 0 and Xi = Xi0, so |P^1/2 phi(0)| = |scale (I + hat(Xi0)) eta_bar(0) + e0| (16), (21); a
        # model whose own signal is that large (a huge Xi0) is the model's: the scenario's check of (15) names it
        for ch, key in ((self.model.force, "transient_force"), (self.model.torque, "transient_torque")):
            with np.errstate(all="ignore"):
                own = ch.eta_bar0 + cross(ch.Xi0, ch.eta_bar0)
                model = float(np.linalg.norm(own))
                total = float(np.linalg.norm(self.scale * own + getattr(self, key)))
            if model <= MAX_START_RATIO and not total <= MAX_START_RATIO:
                name = "scale" if abs(self.scale) * model > 0.5 * MAX_START_RATIO else key
                value = repr(self.scale) if name == "scale" else describe(getattr(self, key).tolist())
                raise ParameterError(
                    f"disturbance.{name}: {value} makes the {ch.name} signal start at sqrt(phi' P phi) = "
                    f"{total:.4g} (scale = {describe(self.scale)} times the model's {model:.4g}, plus {key}); expected "
                    f"at most {MAX_START_RATIO:g} times the bound (15)")

    @classmethod
    def violating(cls, model: InternalModel, margin: float, **kw) -> "InternalModelDisturbance":
        """The model's signal rescaled so that at t = 0 its larger ellipsoid measure
        ``sqrt(phi' P phi)`` is ``1 + margin``: outside the declared bound (15) by ``margin``."""
        margin = as_float("disturbance.margin", margin, nonnegative=True)
        if margin > MAX_MARGIN:
            raise ParameterError(f"disturbance.margin: expected at most 1e6 (1 + margin times the bound), got {describe(margin)}")
        base = cls(model, **kw)
        r0 = base._peak_ratio_at(0.0)
        if r0 <= 0:
            raise ParameterError("disturbance.margin: the model's signal is zero at t = 0; nothing to scale")
        return cls(model, scale=(1.0 + margin) / r0, **kw)

    def _channel(self, ch: ConingChannel, e0: NDArray, t: float) -> NDArray:
        eta_bar, Xi_bar = ch.closed_form(t)
        b = self.b_amplitude * math.sin(2 * math.pi * self.b_frequency * t)
        Xi = Xi_bar + b * eta_bar  # (18)
        transient = math.exp(-ch.eps * t) * (exp_so3(t * ch.zeta) @ e0)  # solves (21)
        return ch.from_eta(self.scale * (eta_bar + cross(Xi, eta_bar)) + transient)  # (16)-(17)

    def __call__(self, t, p_n, R_nb, nu_b, omega_b):
        t = check_call_time(self, t)
        return (self._channel(self.model.force, self.transient_force, t),
                self._channel(self.model.torque, self.transient_torque, t))

    def _peak_ratio_at(self, t: float) -> float:
        f, tq = self(t, None, None, None, None)
        return max(self.model.force.ellipsoid_ratio(f), self.model.torque.ellipsoid_ratio(tq))

    def declared_bound(self) -> str:
        a = [math.degrees(self.cone_half_angle(ch)) for ch in (self.model.force, self.model.torque)]
        return (f"(15): phi' P_phi phi <= 1 and tau' P_tau tau <= 1 (ratio = sqrt of it); "
                f"cone half-angles {a[0]:.3g} deg (force), {a[1]:.3g} deg (torque) about P^1/2 phi_bar")

    def cone_half_angle(self, ch: ConingChannel) -> float:
        """``atan(max_t |Xi(t)|)`` (Section IV) with ``|Xi| <= |Xi_bar(0)| + |b| max_t |eta_bar(t)|``;
        the maximum of ``|eta_bar|`` is taken on a grid over 20 decay times (it settles there),
        at most over the longest time a reference or disturbance is evaluated at."""
        from ..trajectories.base import MAX_TIME

        if not isinstance(ch, ConingChannel):
            raise ArgumentTypeError(f"InternalModelDisturbance.cone_half_angle: ch: expected a ConingChannel, "
                                    f"got {describe(ch)}")

        grid = np.linspace(0.0, min(20.0 / ch.eps, MAX_TIME), 2001)
        eta_max = max(float(np.linalg.norm(ch.closed_form(t)[0])) for t in grid)
        return math.atan(float(np.linalg.norm(ch.Xi0)) + abs(self.b_amplitude) * eta_max)

    def bound_ratio(self, t, p_n, R_nb, nu_b, omega_b) -> float:
        """The largest of: the ellipsoid measure ``sqrt(phi' P phi)`` (15) of each channel, and
        the angle between ``P^1/2 phi`` and ``P^1/2 phi_bar`` over the declared cone half-angle."""
        alphas = self._alphas()
        ratios = [self._peak_ratio_at(t)]
        for ch, value, alpha in zip((self.model.force, self.model.torque), self(t, None, None, None, None), alphas):
            eta_bar = ch.closed_form(t)[0]
            eta = ch.sqrtP @ value
            n1, n2 = float(np.linalg.norm(eta_bar)), float(np.linalg.norm(eta))
            if n1 < 1e-12 or n2 < 1e-12:
                continue
            angle = math.atan2(float(np.linalg.norm(cross(eta_bar, eta))), float(eta_bar @ eta))
            ratios.append(angle / alpha if alpha > 0 else (0.0 if angle < 1e-9 else math.inf))
        return max(ratios)

    def _alphas(self) -> tuple[float, float]:
        cached = self.__dict__.get("_alpha_cache")
        if cached is None:
            cached = (self.cone_half_angle(self.model.force), self.cone_half_angle(self.model.torque))
            object.__setattr__(self, "_alpha_cache", cached)
        return cached
