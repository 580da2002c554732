"""The paper's disturbance-rejection law, eq. (25)-(30), as corrected in the errata.

    P^1/2 phi_u^c = (I + hat(Xi_bar)) P^1/2 phi_bar_u                      (27), (28)
    eta_bar' = -eps eta_bar - kappa Xi_bar,   Xi_bar' = zeta x Xi_bar       (29), (30), errata
    phi_c, tau_c: the law (8)-(9) minus phi_u^c, tau_u^c                   (25), (26)

With ``estimates = "generator"`` the estimates ``phi_bar_u, tau_bar_u`` are the solution of
(29) from their initial values: an open-loop signal generator into which no measurement
enters (errata). It rejects a disturbance only if that disturbance equals the generated
signal, or differs from it by the generator's own decaying transient. With
``estimates = "observer"`` the estimates come from the momentum observer
(:mod:`auvtrack.control.observer`), "a state estimation scheme" as the paper suggests,
and (30) still rotates ``Xi_bar``.

``V_bar = V + c/2 (phi~' P_phi phi~ + tau~' P_tau tau~)`` (33, errata) is non-increasing
under Proposition 1's condition when ``c eps P >= L^-1 / 4`` (not ``L = 4 gamma P`` as
printed in (31)); :meth:`PaperRejection.vbar_weights` returns the smallest such c.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..disturbances.internal_model import ConingChannel, InternalModel
from ..errors import ArgumentTypeError, ConfigError, GainError, describe
from ..validation import as_float, spd_matrix
from ..geometry import cross
from .checks import array, compensator_call, measurement
from .gains import check_gains
from .observer import MomentumObserver

__all__ = ["PaperRejection", "minimal_vbar_weight"]


def minimal_vbar_weight(ch: ConingChannel, L: NDArray) -> float:
    """Smallest ``c`` with ``c eps P - L^-1/4 >= 0`` (errata on (31)/(33)).

    Parameters
    ----------
    ch : ConingChannel
        The channel: its ``P`` (3, 3) and ``eps`` [1/s].
    L : float, array_like (3,) or (3, 3)
        The damping gain of the channel's loop (``L_nu`` [N s/m] for the force,
        ``L_omega`` [N m s] for the moment): symmetric positive definite, given as
        :class:`~auvtrack.control.GeometricGains` takes it (a scalar times I, 3 diagonal
        entries or a 3x3 matrix). Otherwise GainError / DimensionError naming
        ``minimal_vbar_weight: L``.

    Returns
    -------
    float
        ``c`` (``inf`` when ``L`` or ``eps P`` is too small for a finite weight).
    """
    if not isinstance(ch, ConingChannel):
        raise ArgumentTypeError(f"minimal_vbar_weight: ch: expected a ConingChannel, got {describe(ch)}")
    L = spd_matrix("minimal_vbar_weight: L", L, error=GainError)
    Sinv = ch._sqrtP_inv  # type: ignore[attr-defined]
    with np.errstate(all="ignore"):
        A = Sinv @ np.linalg.inv(L) @ Sinv / (4.0 * ch.eps)
        if not np.all(np.isfinite(A)):  # L or eps P too small for a finite weight: the caller says which
            return float("inf")
        return float(np.linalg.eigvalsh(0.5 * (A + A.T)).max())


@dataclass(frozen=True, eq=False)
class PaperRejection:
    """Rejection law (25)-(30). State: ``[eta_phi, Xi_phi, eta_tau, Xi_tau]`` (generator) or
    ``[z_F, z_T, Xi_phi, Xi_tau]`` (observer estimates).

    Parameters
    ----------
    model : InternalModel
        P, eps, zeta, kappa and the initial estimates of both channels.
    estimates : "generator" or "observer"
    observer : MomentumObserver, required with ``estimates="observer"``
    c : weight of (33); default the smallest that makes V_bar non-increasing
    """

    model: InternalModel
    estimates: str = "generator"
    observer: MomentumObserver | None = None
    c: float | None = None

    kind = "paper"

    def __post_init__(self) -> None:
        if not isinstance(self.model, InternalModel):
            raise ArgumentTypeError(f"rejection.model: expected an InternalModel, got {describe(self.model)}")
        if not isinstance(self.estimates, str) or self.estimates not in ("generator", "observer"):
            raise ConfigError(f"rejection.estimates: expected 'generator' or 'observer', got {describe(self.estimates)}")
        if (self.estimates == "observer") != (self.observer is not None):
            raise ConfigError("rejection.estimates: 'observer' needs an observer (k_F, k_T), 'generator' none")
        if self.observer is not None and not isinstance(self.observer, MomentumObserver):
            raise ArgumentTypeError(f"rejection.observer: expected a MomentumObserver or None, got "
                                    f"{describe(self.observer)}")
        if self.observer is not None:
            ch = (self.model.force, self.model.torque)
            if any(np.any(c.Xi0 != 0) or np.any(c.zeta != 0) for c in ch):
                raise ConfigError(
                    "rejection.estimates: with observer estimates phi_bar_u already converges to phi_u, so the "
                    "coning correction (I + hat(Xi_bar)) of (27) would rotate it away and leave an offset; "
                    "expected internal_model Xi0 = 0 and zeta_deg_s = 0, got non-zero values")
        if self.c is not None:
            object.__setattr__(self, "c", as_float("rejection.c", self.c, positive=True))

    @property
    def size(self) -> int:
        return 12

    def initial_state(self, p_n, R_nb, nu_b, omega_b) -> NDArray:
        p_n, R_nb, nu_b, omega_b = measurement("PaperRejection.initial_state", (p_n, R_nb, nu_b, omega_b), "")
        f, t = self.model.force, self.model.torque
        if self.observer is None:
            return np.concatenate([f.eta_bar0, f.Xi0, t.eta_bar0, t.Xi0])
        return np.concatenate([self.observer.initial_state(p_n, R_nb, nu_b, omega_b), f.Xi0, t.Xi0])

    def _etas(self, xi, R_nb, nu_b, omega_b):
        f, t = self.model.force, self.model.torque
        if self.observer is None:
            return xi[0:3], xi[3:6], xi[6:9], xi[9:12]
        F_hat, tau_hat = self.observer.estimates(xi[0:6], R_nb, nu_b, omega_b)
        return f.sqrtP @ (R_nb.T @ F_hat), xi[6:9], t.sqrtP @ tau_hat, xi[9:12]

    def output(self, t, xi, p_n, R_nb, nu_b, omega_b) -> tuple[NDArray, NDArray]:
        xi, (p_n, R_nb, nu_b, omega_b) = compensator_call("PaperRejection.output", t, xi, self.size,
                                                          (p_n, R_nb, nu_b, omega_b))
        eta_f, Xi_f, eta_t, Xi_t = self._etas(xi, R_nb, nu_b, omega_b)
        return self.model.force.signal(eta_f, Xi_f), self.model.torque.signal(eta_t, Xi_t)  # (27), (28)

    def derivative(self, t, xi, p_n, R_nb, nu_b, omega_b, force_c, torque_c) -> NDArray:
        fn = "PaperRejection.derivative"
        xi, (p_n, R_nb, nu_b, omega_b) = compensator_call(fn, t, xi, self.size, (p_n, R_nb, nu_b, omega_b))
        force_c, torque_c = array(fn, "force_c", force_c, (3,)), array(fn, "torque_c", torque_c, (3,))
        f, tq = self.model.force, self.model.torque
        if self.observer is None:
            d_eta_f, d_Xi_f = f.rates(xi[0:3], xi[3:6])  # (29)
            d_eta_t, d_Xi_t = tq.rates(xi[6:9], xi[9:12])  # (30)
            return np.concatenate([d_eta_f, d_Xi_f, d_eta_t, d_Xi_t])
        dz = self.observer.derivative(xi[0:6], R_nb, nu_b, omega_b, force_c, torque_c)
        return np.concatenate([dz, cross(f.zeta, xi[6:9]), cross(tq.zeta, xi[9:12])])  # (30)

    def rate_sources(self) -> dict[str, float]:
        """The rates [1/s] of the compensator's own dynamics by scenario key: eps, kappa and
        the coning rate ``|zeta|`` of (29)-(30) per channel, and the observer's gains."""
        out = {}
        for label, ch in (("force", self.model.force), ("torque", self.model.torque)):
            out[f"internal_model.{label}.eps"] = ch.eps
            out[f"internal_model.{label}.kappa"] = ch.kappa
            out[f"internal_model.{label}.zeta_deg_s"] = float(np.linalg.norm(ch.zeta))
        if self.observer is not None:
            out["rejection.k_F"], out["rejection.k_T"] = self.observer.k_F, self.observer.k_T
        return out

    def rate_bound(self) -> float:
        """Fastest rate [1/s] of the compensator's own dynamics (for the step checks)."""
        return max(self.rate_sources().values())

    def vbar_weights(self, gains):
        """``(c_phi, P_phi, c_tau, P_tau)`` of (33) as corrected; with observer estimates the
        observer's error dynamics govern phi~, so its weights (errata) are used, with W = I."""
        gains = check_gains("PaperRejection.vbar_weights", gains)
        if self.observer is not None:
            cF, cT = self.observer.vbar_weights(gains)
            return (self.c if self.c is not None else cF), np.eye(3), (self.c if self.c is not None else cT), np.eye(3)
        f, t = self.model.force, self.model.torque
        cf = self.c if self.c is not None else minimal_vbar_weight(f, gains.L_nu)
        ct = self.c if self.c is not None else minimal_vbar_weight(t, gains.L_omega)
        return cf, f.P, ct, t.P

    def describe(self) -> str:
        f = self.model.force
        src = "open-loop generator (29)-(30)" if self.observer is None else (
            f"momentum observer k_F = {self.observer.k_F:g}, k_T = {self.observer.k_T:g}")
        return f"paper rejection (25)-(30), eps = {f.eps:g} 1/s, estimates from {src}"
