"""The Lyapunov function V of eq. (12) and its time derivative.

    V = v'M v/2 + x'N x/2 + w'J w/2 + Phi(tr(K - K Q))                    (12)

(extension: ``x'N x/2`` is ``gains.potential.value(x, N)``, the paper's by default)
    along the closed loop (8)-(9), errata:  V' = -v'L_nu v - w'L_Om w

:func:`lyapunov_rate` computes V' by the chain rule from the *plant's* state derivative
(independently of how the control law was derived), so that comparing it with
:func:`dissipation_rate` tests the control law, the plant and the errata together.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..geometry import cross, hat
from ..trajectories.base import ReferenceSample
from . import checks
from .errors import TrackingErrors
from .gains import GeometricGains, check_gains

__all__ = ["lyapunov_function", "lyapunov_rate", "dissipation_rate", "attitude_potential_argument"]


def attitude_potential_argument(Q: NDArray, K: NDArray) -> NDArray:
    """``s = tr(K - K Q) = sum_i k_i (1 - Q_ii)`` >= 0 (Section III-B)."""
    return np.sum(K * (1.0 - np.diagonal(Q, axis1=-2, axis2=-1)), axis=-1)


def lyapunov_function(err: TrackingErrors, M: NDArray, J: NDArray, gains: GeometricGains) -> float:
    """V of eq. (12) with the controller's M [kg], J [kg m^2] (arrays (3, 3)); returns [J].

    ``x'N x/2`` is ``gains.potential.value(x, N)`` (extension; identical for the default
    :class:`~auvtrack.control.gains.QuadraticPotential`).
    """
    fn = "lyapunov_function"
    return _lyapunov_function(checks.errors(fn, err), checks.array(fn, "M", M, (3, 3)),
                              checks.array(fn, "J", J, (3, 3)), check_gains(fn, gains))


def _lyapunov_function(err: TrackingErrors, M: NDArray, J: NDArray, gains: GeometricGains) -> float:
    """:func:`lyapunov_function` on checked arguments (the loop's path)."""
    x, Q, v, w = err.x, err.Q, err.v, err.w
    s = attitude_potential_argument(Q, gains.K)
    U = gains.potential.value(x, gains.N)  # (12): x'N x/2, or U(x) (extension)
    return float(0.5 * v @ M @ v + U + 0.5 * w @ J @ w + gains.shaping.phi(s))  # (12)


def dissipation_rate(err: TrackingErrors, gains: GeometricGains) -> float:
    """``v'L_nu v + w'L_Om w`` >= 0; the predicted V' is its negative (Theorem 1, errata)."""
    return _dissipation_rate(checks.errors("dissipation_rate", err), check_gains("dissipation_rate", gains))


def _dissipation_rate(err: TrackingErrors, gains: GeometricGains) -> float:
    """:func:`dissipation_rate` on checked arguments (the loop's path)."""
    return float(err.v @ gains.L_nu @ err.v + err.w @ gains.L_omega @ err.w)


def lyapunov_rate(
    err: TrackingErrors,
    R_nb: NDArray,
    nu_b: NDArray,
    omega_b: NDArray,
    dp_n: NDArray,
    dnu_b: NDArray,
    domega_b: NDArray,
    ref: ReferenceSample,
    M: NDArray,
    J: NDArray,
    gains: GeometricGains,
) -> float:
    """dV/dt by the chain rule from the state derivative ``(dp_n, R hat(Omega), dnu, dOmega)``.

    Uses only the definitions (4) and (12) and ``R_r' = R_r hat(Omega_r)`` (3):
    ``x' = -Omega_r x x + R_r^T (b' - b_r')``, ``Q' = -hat(Omega_r) Q + Q hat(Omega)``,
    ``v' = nu' - Q'^T nu_r - Q^T nu_r'``, ``w' = Omega' - Q'^T Omega_r - Q^T Omega_r'``;
    ``d/dt U(x) = grad U(x) . x'`` (``x'N x'`` for the paper's potential).

    ``R_nb`` and ``M``, ``J`` are (3, 3), the other arrays (3,); ``err`` from
    :func:`~auvtrack.control.tracking_errors`, ``ref`` a ReferenceSample.
    """
    fn = "lyapunov_rate"
    err, ref, gains = checks.errors(fn, err), checks.reference(fn, ref), check_gains(fn, gains)
    R_nb, M, J = (checks.array(fn, n, a, (3, 3)) for n, a in (("R_nb", R_nb), ("M", M), ("J", J)))
    nu_b, omega_b, dp_n, dnu_b, domega_b = (checks.array(fn, n, a, (3,)) for n, a in (
        ("nu_b", nu_b), ("omega_b", omega_b), ("dp_n", dp_n), ("dnu_b", dnu_b), ("domega_b", domega_b)))
    return _lyapunov_rate(err, R_nb, nu_b, omega_b, dp_n, dnu_b, domega_b, ref, M, J, gains)


def _lyapunov_rate(err, R_nb, nu_b, omega_b, dp_n, dnu_b, domega_b, ref, M, J, gains) -> float:
    """:func:`lyapunov_rate` on checked arguments (the recorder's path)."""
    x, Q, v, w = err.x, err.Q, err.v, err.w
    R_r = ref.R_nr
    dx = -cross(ref.omega_r, x) + R_r.T @ (dp_n - R_r @ ref.nu_r0)
    dQ = -hat(ref.omega_r) @ Q + Q @ hat(omega_b)
    nu_r = ref.nu_r0 + cross(ref.omega_r, x)
    dnu_r = ref.dnu_r0 + cross(ref.domega_r, x) + cross(ref.omega_r, dx)
    dv = dnu_b - dQ.T @ nu_r - Q.T @ dnu_r
    dw = domega_b - dQ.T @ ref.omega_r - Q.T @ ref.domega_r
    s = attitude_potential_argument(Q, gains.K)
    ds = -np.sum(gains.K * np.diagonal(dQ))
    dU = gains.potential.rate(x, dx, gains.N)  # d/dt of x'N x/2 (12), or of U(x) (extension)
    return float(v @ M @ dv + dU + w @ J @ dw + gains.shaping.dphi(s) * ds)
