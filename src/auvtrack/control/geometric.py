"""The almost-global tracking law, eq. (8)-(9) of the paper as corrected in the errata.

    phi_c = -L_nu v + M Q^T nu_r' + (Q^T Omega_r) x (M nu) - D_nu(nu) nu
            - (W - B) R^T e3 - Q^T N x - phi_u^c                               (8), (25)
    tau_c = -L_Om w + J Q^T Omega_r' + (Q^T Omega_r) x (J Q^T Omega_r)
            + (Q^T nu_r) x (M Q^T nu_r) - D_Om(Omega) Omega
            + B r_B x (R^T e3) + Phi'(tr(K - KQ)) S(Q) - tau_u^c                (9), (26)

with ``S(Q) = sum_i k_i e_i x (Q^T e_i)`` (7), ``nu = v + Q^T nu_r``, ``R^T e3 = Q^T R_r^T e3``
and the full ``nu_r'`` of the errata. Along the closed loop with the controller's model
equal to the plant, ``V' = -v'L_nu v - w'L_Om w`` exactly (Theorem 1, errata).

Extensions (not in the paper; docs/bounded_law.md):

* ``Q^T N x`` is ``Q^T grad U(x)`` for the gains' position potential U (the paper's
  ``x'N x/2`` by default; :class:`~auvtrack.control.gains.SaturatedPotential` bounds it);
* :meth:`GeometricController.wrench_bound` declares a bound on ``|phi_c|``, ``|tau_c|``
  from bounds on the velocity errors, the position error and the reference;
* ``printed=`` re-introduces printed forms that the errata correct (:data:`PRINTED_FORMS`),
  so that their effect can be seen; they break Theorem 1 on purpose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, ConfigError, DimensionError, ParameterError, describe
from ..geometry import cross
from ..models.params import VehicleParams
from ..models.plant import drag_force, drag_moment
from ..trajectories.base import ReferenceSample
from . import checks
from .checks import check_protocol_call
from .errors import TrackingErrors, _tracking_errors
from .gains import GeometricGains, check_gains, morse_gradient_max
from ..validation import as_float, real_array, shaped_array, take_items
from ..conventions import NOT_NUMBERS
from ..geometry.so3 import _is_text
from .lyapunov import (_dissipation_rate, _lyapunov_function, _lyapunov_rate, attitude_potential_argument,
                       dissipation_rate,
                       lyapunov_function, lyapunov_rate)

__all__ = ["morse_gradient", "geometric_control", "ControlOutput", "GeometricController", "GeometricCertificate",
           "linearised_rate", "PRINTED_FORMS", "printed_forms", "ReferenceBounds", "WrenchBound"]

#: The printed forms of (8)-(9) that the errata correct, selectable with ``printed=``:
#: name -> what the printed equation does instead of the errata's reading.
PRINTED_FORMS: dict[str, str] = {
    "buoyancy": "(8) as printed: restoring cancellation -rho g Vol R^T e3 = -B R^T e3 "
                "instead of -(W - B) R^T e3 (errata (8))",
    "morse_sign": "(9) with the Morse term flipped: -Phi' S(Q) instead of +Phi' S(Q) "
                  "(errata (9): drives Q to a rotation by pi)",
    "nu_r0_dot": "(8) with nu_r0' in place of the full nu_r' = nu_r0' + Omega_r' x x + Omega_r x (Q v) "
                 "(errata (4)-(6))",
}


def printed_forms(value: Any) -> frozenset[str]:
    """Validate a selection of printed forms: a name or an iterable of names from
    :data:`PRINTED_FORMS`. Raises :class:`~auvtrack.errors.ParameterError` naming the field."""
    if value is None:
        return frozenset()
    if isinstance(value, str):
        value = [value]
    if isinstance(value, (bytes, dict)) or hasattr(value, "keys"):  # a mapping is not a selection of names
        raise ParameterError(f"GeometricController.printed: expected a list of names from {sorted(PRINTED_FORMS)}, "
                             f"got {describe(value)}")
    try:
        names = take_items("GeometricController.printed", value)
    except TypeError:
        raise ParameterError(f"GeometricController.printed: expected a list of names from {sorted(PRINTED_FORMS)}, "
                             f"got {describe(value)}") from None
    bad = [n for n in names if not isinstance(n, str) or n not in PRINTED_FORMS]
    if bad:
        raise ParameterError(f"GeometricController.printed: unknown printed form(s) {describe(bad)}; "
                             f"expected a subset of {sorted(PRINTED_FORMS)}")
    return frozenset(names)


def morse_gradient(Q: NDArray, K: NDArray) -> NDArray:
    """``S(Q) = sum_i k_i e_i x (Q^T e_i)`` (eq. (7)); ``hat(S) = Q^T K - K Q``.

    Parameters
    ----------
    Q : array (..., 3, 3), attitude errors ``R_r^T R``
    K : array (3,), the Morse gains ``k_i`` (GeometricGains.K)

    Returns
    -------
    array (..., 3)
    """
    try:
        Qa = real_array(Q)
    except TypeError:
        raise ArgumentTypeError(f"morse_gradient: Q: expected real numbers of shape (..., 3, 3), "
                                f"got {describe(Q)}") from None
    if Qa.shape[-2:] != (3, 3):
        raise DimensionError(f"morse_gradient: Q: expected shape (..., 3, 3), got shape {Qa.shape}")
    return _morse_gradient(Qa, shaped_array("morse_gradient: K", K, (3,), finite=True))


def _morse_gradient(Q: NDArray, K: NDArray) -> NDArray:
    """:func:`morse_gradient` on checked arrays (the law's per-step path)."""
    k1, k2, k3 = K[0], K[1], K[2]
    return np.stack(
        [
            k2 * Q[..., 1, 2] - k3 * Q[..., 2, 1],
            k3 * Q[..., 2, 0] - k1 * Q[..., 0, 2],
            k1 * Q[..., 0, 1] - k2 * Q[..., 1, 0],
        ],
        axis=-1,
    )


def geometric_control(
    err: TrackingErrors,
    R_nb: NDArray,
    nu_b: NDArray,
    omega_b: NDArray,
    ref: ReferenceSample,
    params: VehicleParams,
    gains: GeometricGains,
    phi_comp: NDArray | None = None,
    tau_comp: NDArray | None = None,
    *,
    printed: frozenset[str] = frozenset(),
) -> tuple[NDArray, NDArray]:
    """Control force and torque ``(phi_c, tau_c)`` in the body frame, eq. (8)-(9) / (25)-(26).

    Parameters
    ----------
    err : TrackingErrors
        Errors of (4) (with the full ``nu_r'`` of the errata in ``err.dnu_r``).
    R_nb : array (3, 3), body -> NED attitude R
    nu_b : array (3,), body linear velocity nu [m/s]
    omega_b : array (3,), body angular velocity Omega [rad/s]
    ref : ReferenceSample
    params : VehicleParams
        The controller's (nominal) model, which may differ from the plant's.
    gains : GeometricGains
    phi_comp, tau_comp : array (3,) or None
        Disturbance compensation ``phi_u^c`` [N], ``tau_u^c`` [N m] (eq. 25-26).
    printed : frozenset of str
        Printed forms to use instead of the errata's (names in :data:`PRINTED_FORMS`, already
        see :func:`printed_forms`); empty (the default) is the corrected law.

    Returns
    -------
    (phi_c [N], tau_c [N m]), arrays (3,) in the body frame.

    Raises an :class:`~auvtrack.errors.AuvtrackError` naming the argument for arguments of
    the wrong type or shape (NaN passes: a diverging run is the loop's to detect).
    """
    fn = "geometric_control"
    err = checks.errors(fn, err)
    R_nb, nu_b, omega_b = (checks.array(fn, n, a, s) for n, a, s in
                           (("R_nb", R_nb, (3, 3)), ("nu_b", nu_b, (3,)), ("omega_b", omega_b, (3,))))
    ref = checks.reference(fn, ref)
    params, gains = checks.params(fn, params), check_gains(fn, gains)
    phi_comp = None if phi_comp is None else checks.array(fn, "phi_comp", phi_comp, (3,))
    tau_comp = None if tau_comp is None else checks.array(fn, "tau_comp", tau_comp, (3,))
    return _geometric_control(err, R_nb, nu_b, omega_b, ref, params, gains, phi_comp, tau_comp,
                              printed=printed_forms(printed))


def _geometric_control(err: TrackingErrors, R_nb: NDArray, nu_b: NDArray, omega_b: NDArray,
                       ref: ReferenceSample, params: VehicleParams, gains: GeometricGains,
                       phi_comp: NDArray | None = None, tau_comp: NDArray | None = None, *,
                       printed: frozenset[str] = frozenset()) -> tuple[NDArray, NDArray]:
    """:func:`geometric_control` on checked arguments (the loop's per-step path)."""
    M, J = params.M, params.J
    Q, v, w, x = err.Q, err.v, err.w, err.x
    g_b = R_nb[2, :]  # R^T e3 = Q^T R_r^T e3 (errata)
    a = Q.T @ ref.omega_r  # Q^T Omega_r
    b = Q.T @ err.nu_r  # Q^T nu_r
    # errata (4)-(6): the full nu_r'; printed (8): nu_r0' alone
    dnu_r = ref.dnu_r0 if "nu_r0_dot" in printed else err.dnu_r
    # errata (8): cancel (W - B) R^T e3; printed (8): rho g Vol R^T e3 = B R^T e3
    hydrostatic = params.B if "buoyancy" in printed else params.W - params.B
    phi_c = (
        -gains.L_nu @ v
        + M @ (Q.T @ dnu_r)
        + cross(a, M @ nu_b)
        - drag_force(nu_b, params)
        - hydrostatic * g_b  # errata: restoring cancellation is -(W - B) R^T e3
        - Q.T @ gains.potential.gradient(x, gains.N)  # (8): Q^T N x; extension: Q^T grad U(x)
    )  # (8)
    morse = gains.shaping.dphi(attitude_potential_argument(Q, gains.K)) * _morse_gradient(Q, gains.K)  # (7), (9)
    if "morse_sign" in printed:
        morse = -morse  # the sign flip the errata warn about (9)
    tau_c = (
        -gains.L_omega @ w
        + J @ (Q.T @ ref.domega_r)
        + cross(a, J @ a)
        + cross(b, M @ b)
        - drag_moment(omega_b, params)
        + params.B * cross(params.r_B, g_b)  # cancels the righting moment
        + morse  # +Phi'(tr(K - KQ)) S(Q): restoring (errata: do not flip)
    )  # (9)
    if phi_comp is not None:
        phi_c = phi_c - phi_comp  # (25)
    if tau_comp is not None:
        tau_c = tau_c - tau_comp  # (26)
    return phi_c, tau_c


class ControlOutput(NamedTuple):
    """What the controller computed at one sample."""

    force_b: NDArray[np.float64]
    torque_b: NDArray[np.float64]
    errors: TrackingErrors
    V: float
    dissipation: float  # v'L_nu v + w'L_Om w; predicted V' = -dissipation


def linearised_rate(Minv: NDArray, Jinv: NDArray, gains: GeometricGains) -> float:
    """Largest |eigenvalue| [1/s] of the linearised closed loop (8)-(9) about the reference.

    Translational and rotational blocks ``[[0, I], [-M^-1 N, -M^-1 L_nu]]`` and
    ``[[0, I], [-J^-1 Phi'(0) H, -J^-1 L_Om]]`` with ``H = diag(k2+k3, k1+k3, k1+k2)``
    the Hessian of tr(K - KQ) at I (Lemma 1).
    """
    k1, k2, k3 = gains.K
    with np.errstate(all="ignore"):
        H = np.diag([k2 + k3, k1 + k3, k1 + k2]) * float(gains.shaping.dphi(0.0))
    rates = []
    with np.errstate(all="ignore"):  # a shaping whose Phi'(0) is 1e308: inf entries, inf rate
        for Ainv, S, L in ((Minv, gains.N, gains.L_nu), (Jinv, H, gains.L_omega)):
            A = np.block([[np.zeros((3, 3)), np.eye(3)], [-Ainv @ S, -Ainv @ L]])
            rates.append(checks.spectral_radius(A))
    return float(max(rates))


def _bound(name: str, value: Any) -> float:
    try:
        # float(b"1") is 1.0 and float(np.complex128(1+5j)) drops the 5j: text and complex are no bound
        if isinstance(value, (*NOT_NUMBERS, complex, np.complexfloating)) or _is_text(value):
            raise TypeError
        x = float(value)
    except OverflowError:  # float(10**400): beyond the float range, but a bound all the same (inf)
        x = math.inf if value > 0 else math.nan
    except (TypeError, ValueError):
        x = math.nan
    if not (x >= 0 and not math.isnan(x)):
        raise ParameterError(f"{name}: expected a non-negative number (inf allowed), got {describe(value)}")
    return x


@dataclass(frozen=True)
class ReferenceBounds:
    """Bounds on the reference of (3) over the run (Euclidean norms, SI units).

    Parameters
    ----------
    speed : ``sup |nu_r^0|`` [m/s]
    angular_rate : ``sup |Omega_r|`` [rad/s]
    acceleration : ``sup |nu_r^0'|`` [m/s^2]
    angular_acceleration : ``sup |Omega_r'|`` [rad/s^2]
    """

    speed: float = 0.0
    angular_rate: float = 0.0
    acceleration: float = 0.0
    angular_acceleration: float = 0.0

    def __post_init__(self) -> None:
        for name in ("speed", "angular_rate", "acceleration", "angular_acceleration"):
            object.__setattr__(self, name, _bound(f"ref_bounds.{name}", getattr(self, name)))


class WrenchBound(NamedTuple):
    """A declared bound on the demanded wrench of (8)-(9), with the bound of each term."""

    force: float  # bound on |phi_c| [N]
    torque: float  # bound on |tau_c| [N m]
    force_terms: dict  # term of (8) -> bound on its norm [N]
    torque_terms: dict  # term of (9) -> bound on its norm [N m]


def _spectral(A: NDArray) -> tuple[float, float]:
    """(lambda_min, lambda_max) of a symmetric matrix."""
    e = np.linalg.eigvalsh(0.5 * (A + A.T))
    return float(e[0]), float(e[-1])


def _drag_bound(lin: NDArray, quad: NDArray, speed: float) -> float:
    """``sup_{|u| <= speed} |(d_lin + d_quad |u|) u| <= max_i (d_lin_i + d_quad_i speed) speed``."""
    if speed == 0.0:
        return 0.0
    return float(np.max(lin + quad * speed) * speed) if math.isfinite(speed) else math.inf


def _mul(a: float, b: float) -> float:
    """Product with ``0 * inf = 0`` (a term that vanishes whatever the other factor)."""
    return 0.0 if a == 0.0 or b == 0.0 else a * b


@dataclass(frozen=True, eq=False)
class GeometricCertificate:
    """The Lyapunov function V of eq. (12) with the controller's M, J and gains
    (a :class:`~auvtrack.interfaces.LyapunovCertificate`)."""

    M: NDArray
    J: NDArray
    gains: GeometricGains

    def V(self, err: TrackingErrors) -> float:
        return _lyapunov_function(checks.errors("GeometricCertificate.V", err), self.M, self.J, self.gains)  # (12)

    def dissipation(self, err: TrackingErrors) -> float:
        # Theorem 1: V' = -dissipation
        return _dissipation_rate(checks.errors("GeometricCertificate.dissipation", err), self.gains)

    def rate(self, err, R_nb, nu_b, omega_b, dp_n, dnu_b, domega_b, ref) -> float:
        err = checks.errors("GeometricCertificate.rate", err)
        return _lyapunov_rate(err, *(checks.array("GeometricCertificate.rate", n, a, s) for n, a, s in (
            ("R_nb", R_nb, (3, 3)), ("nu_b", nu_b, (3,)), ("omega_b", omega_b, (3,)), ("dp_n", dp_n, (3,)),
            ("dnu_b", dnu_b, (3,)), ("domega_b", domega_b, (3,)))),
            checks.reference("GeometricCertificate.rate", ref), self.M, self.J, self.gains)


def _state_array(name: str, value: Any, shape: tuple[int, ...]) -> NDArray[np.float64]:
    """A finite real array of ``shape`` for :meth:`GeometricController.__call__`."""
    return shaped_array(f"GeometricController: {name}", value, shape, finite=True)


@dataclass(frozen=True, eq=False)
class GeometricController:
    """The paper's almost-global tracking controller (Section III-B, errata).

    A :class:`~auvtrack.interfaces.Controller` without internal state; its
    :attr:`certificate` is V of eq. (12).

    Parameters
    ----------
    params : VehicleParams
        The controller's model of the vehicle (M, J, drag, W, B, r_B).
    gains : GeometricGains
    printed : iterable of str, optional
        Printed forms of (8)-(9) to use instead of the errata's corrected ones, a subset of
        :data:`PRINTED_FORMS` (``"buoyancy"``, ``"morse_sign"``, ``"nu_r0_dot"``); empty by
        default (the corrected law). They break Theorem 1 on purpose, to show each typo.

    Examples
    --------
    >>> from auvtrack.models import load_vehicle
    >>> from auvtrack.trajectories import StationKeeping
    >>> import numpy as np
    >>> ctrl = GeometricController(load_vehicle("bluerov2_heavy"),
    ...                            GeometricGains(K=[1, 2, 3], L_nu=20, L_omega=2, N=10))
    >>> out = ctrl(0.0, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3),
    ...            StationKeeping(np.zeros(3), np.eye(3)).sample(0.0))
    >>> round(out.V, 12)
    0.0
    """

    params: VehicleParams
    gains: GeometricGains
    printed: frozenset = field(default=frozenset())
    n_states = 0

    def __post_init__(self) -> None:
        if not isinstance(self.params, VehicleParams):
            raise ConfigError(f"GeometricController.params: expected a VehicleParams, got {describe(self.params)}")
        if not isinstance(self.gains, GeometricGains):
            raise ConfigError(f"GeometricController.gains: expected a GeometricGains, got {describe(self.gains)}")
        object.__setattr__(self, "printed", printed_forms(self.printed))
        object.__setattr__(self, "certificate", GeometricCertificate(self.params.M, self.params.J, self.gains))

    def __call__(self, t, p_n, R_nb, nu_b, omega_b, ref: ReferenceSample,
                 phi_comp=None, tau_comp=None) -> ControlOutput:
        """The law (8)-(9) with its errors, V (12) and dissipation at one sample.

        Checks its arguments (the loop calls :meth:`demand`, which does not): ``t`` a
        finite number [s], ``p_n``, ``nu_b``, ``omega_b`` (3,) and ``R_nb`` (3, 3) of
        finite real numbers (``R_nb`` is not tested for orthogonality: an integrator's
        stage may be slightly off SO(3)), ``ref`` a ReferenceSample,
        ``phi_comp``/``tau_comp`` None or (3,); ConfigError / DimensionError /
        ParameterError naming the argument otherwise.
        """
        as_float("GeometricController: t", t)
        p_n, nu_b, omega_b = (_state_array(n, a, (3,)) for n, a in (("p_n", p_n), ("nu_b", nu_b), ("omega_b", omega_b)))
        R_nb = _state_array("R_nb", R_nb, (3, 3))
        phi_comp = None if phi_comp is None else _state_array("phi_comp", phi_comp, (3,))
        tau_comp = None if tau_comp is None else _state_array("tau_comp", tau_comp, (3,))
        ref = checks.reference("GeometricController", ref)
        err = _tracking_errors(p_n, R_nb, nu_b, omega_b, ref)
        f, tq = _geometric_control(err, R_nb, nu_b, omega_b, ref, self.params, self.gains, phi_comp, tau_comp,
                                   printed=self.printed)
        V = _lyapunov_function(err, self.params.M, self.params.J, self.gains)
        return ControlOutput(f, tq, err, V, _dissipation_rate(err, self.gains))

    # -- the Controller protocol (auvtrack.interfaces) ---------------------------------
    def initial_state(self, t, meas, ref) -> NDArray:
        check_protocol_call("GeometricController.initial_state", t, meas, ref)
        return np.zeros(0)

    def demand(self, t, meas, ref: ReferenceSample, xi, compensation=None) -> tuple[NDArray, NDArray]:
        (p_n, R_nb, nu_b, omega_b), ref, _ = check_protocol_call("GeometricController.demand", t, meas, ref, xi, 0)
        err = _tracking_errors(p_n, R_nb, nu_b, omega_b, ref)  # (4)
        comp = checks.compensation("GeometricController.demand", compensation) or (None, None)
        return _geometric_control(err, R_nb, nu_b, omega_b, ref, self.params, self.gains, *comp,
                                  printed=self.printed)  # (8)-(9), (25)-(26)

    def derivative(self, t, meas, ref, xi) -> NDArray:
        check_protocol_call("GeometricController.derivative", t, meas, ref, xi, 0)
        return np.zeros(0)

    def rate_bound(self, plant, speed_scale: float = 1.0) -> float:
        checks.check_rate_args("GeometricController.rate_bound", plant, speed_scale)  # (speed not used: drag cancelled)
        return linearised_rate(plant.M_inv, plant.J_inv, self.gains)

    def wrench_bound(self, v_max: float, w_max: float, ref_bounds: ReferenceBounds | None = None,
                     x_max: float = math.inf) -> WrenchBound:
        """A declared bound on ``|phi_c|`` [N] and ``|tau_c|`` [N m] of (8)-(9).

        Valid at every state with ``|v| <= v_max``, ``|w| <= w_max``, ``|x| <= x_max`` and every
        reference sample within ``ref_bounds`` (and for the active printed forms), without
        the disturbance compensation of (25)-(26). It is the sum of the bounds on the norms
        of the terms of (8)-(9) (see ``force_terms``/``torque_terms`` and docs/bounded_law.md):
        with ``U0, W0, A0, B0`` the bounds on ``|nu_r^0|, |Omega_r|, |nu_r^0'|, |Omega_r'|``,
        ``|nu_r| <= U0 + W0 x_max``, ``|nu| <= v_max + |nu_r|``, ``|Omega| <= w_max + W0``,
        ``|nu_r'| <= A0 + B0 x_max + W0 v_max``.

        The position error enters only through ``nu_r = nu_r^0 + Omega_r x x`` and the
        potential gradient: with a :class:`~auvtrack.control.gains.SaturatedPotential` and a
        reference that does not rotate (``W0 = B0 = 0``) the bound is finite for
        ``x_max = inf``; otherwise an infinite ``x_max`` gives an infinite force bound.

        Parameters
        ----------
        v_max : float
            Bound on the translational velocity error ``|v|`` [m/s].
        w_max : float
            Bound on the angular velocity error ``|w|`` [rad/s].
        ref_bounds : ReferenceBounds, optional
            Bounds on the reference (default: station keeping, all zero).
        x_max : float, optional
            Bound on the position error ``|x|`` [m] (default inf).

        Returns
        -------
        WrenchBound
        """
        v_max, w_max, x_max = (_bound(n, val) for n, val in (("v_max", v_max), ("w_max", w_max),
                                                                  ("x_max", x_max)))
        rb = ReferenceBounds() if ref_bounds is None else ref_bounds
        if not isinstance(rb, ReferenceBounds):
            raise ParameterError(f"ref_bounds: expected a ReferenceBounds, got {describe(ref_bounds)}")
        p, g = self.params, self.gains
        U0, W0, A0, B0 = rb.speed, rb.angular_rate, rb.acceleration, rb.angular_acceleration
        nu_r = U0 + _mul(W0, x_max)  # |nu_r0 + Omega_r x x| (errata (4))
        nu = v_max + nu_r  # |v + Q^T nu_r|
        om = w_max + W0  # |w + Q^T Omega_r|
        dnu_r = A0 if "nu_r0_dot" in self.printed else A0 + _mul(B0, x_max) + _mul(W0, v_max)  # errata
        lo_M, hi_M = _spectral(p.M)
        lo_J, hi_J = _spectral(p.J)
        lin, quad = np.asarray(p.linear_damping, float), np.asarray(p.quadratic_damping, float)
        force = {  # (8)
            "L_nu v": _mul(_spectral(g.L_nu)[1], v_max),
            "M Q^T nu_r'": _mul(hi_M, dnu_r),
            "(Q^T Omega_r) x M nu": _mul(W0 * hi_M, nu),
            "D_nu(nu) nu": _drag_bound(lin[:3], quad[:3], nu),
            "restoring": abs(p.B if "buoyancy" in self.printed else p.W - p.B),
            "Q^T grad U(x)": g.potential.gradient_bound(g.N, x_max),
        }
        # |a x J a| = |a x (J - c I) a| <= |a|^2 (lambda_max - lambda_min)/2 with c the mid-point
        morse = morse_gradient_max(g.K)
        if not hasattr(g.shaping, "dphi_max"):
            raise ParameterError(f"GeometricGains.shaping: {describe(g.shaping)} has no dphi_max(s_max); "
                                 f"the torque bound needs sup Phi'")
        s_max = 2.0 * morse  # tr(K - KQ) = (1 - cos th) n'(tr K - K) n <= 2 (tr K - min k)
        torque = {  # (9)
            "L_Om w": _mul(_spectral(g.L_omega)[1], w_max),
            "J Q^T Omega_r'": _mul(hi_J, B0),
            "(Q^T Omega_r) x J Q^T Omega_r": _mul(0.5 * (hi_J - lo_J), W0 * W0),
            "(Q^T nu_r) x M Q^T nu_r": _mul(0.5 * (hi_M - lo_M), nu_r * nu_r),
            "D_Om(Omega) Omega": _drag_bound(lin[3:], quad[3:], om),
            "B r_B x R^T e3": abs(p.B) * float(np.linalg.norm(p.r_B)),
            "Phi' S(Q)": float(g.shaping.dphi_max(s_max)) * morse,  # (7): max |S| = tr K - min k
        }
        return WrenchBound(float(sum(force.values())), float(sum(torque.values())), force, torque)

    def describe(self) -> str:
        g = self.gains
        text = (
            f"geometric (Sanyal & Chyba eq. 8-9), K={g.K.tolist()}, L_nu=diag{np.diag(g.L_nu).tolist()}, "
            f"L_omega=diag{np.diag(g.L_omega).tolist()}, N=diag{np.diag(g.N).tolist()}, Phi={g.shaping.kind}"
        )
        kind = getattr(g.potential, "kind", type(g.potential).__name__)
        if kind != "quadratic":
            text += f", U={kind}" + (f"(scale={g.potential.scale:g})" if hasattr(g.potential, "scale") else "")
        if self.printed:
            text += ", PRINTED forms (errata-corrected terms replaced, Theorem 1 broken): " + ", ".join(
                sorted(self.printed))
        return text
