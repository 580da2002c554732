"""Momentum-based disturbance observer (errata, "a state estimation scheme" of Section IV).

With the controller's model ``(M, J, D, W, B, r_B)``, using only ``R, nu, Omega`` and the
applied control (no accelerations):

    F_hat   = z_F + k_F R M nu,
    z_F'    = -k_F F_hat - k_F R (D_nu nu + f_rest + phi_c)          =>  F_hat' = k_F (R phi_u - F_hat)
    tau_hat = z_T + k_T J Omega,
    z_T'    = -k_T tau_hat - k_T ((J Omega) x Omega + (M nu) x nu + D_Om Omega + tau_rest + tau_c)
                                                                     =>  tau_hat' = k_T (tau_u - tau_hat)
    phi_u^c = R^T F_hat,   tau_u^c = tau_hat

The force is estimated in the inertial frame, where a current's force on a slowly moving
vehicle is nearly constant. For a constant inertial force and a constant body moment the
estimation errors decay as ``e^{-k t}``, and ``V_bar = V + c_F/2 |F~|^2 + c_T/2 |tau~|^2``
is non-increasing when ``c k lambda_min(L) >= 1/4`` (errata).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, describe
from ..validation import as_float
from ..geometry import cross
from ..models.params import VehicleParams
from ..models.plant import nominal_wrench
from .checks import array, compensator_call, measurement

_P0 = np.zeros(3)  # a stand-in position for the checks of calls that take no position

__all__ = ["MomentumObserver", "ObserverCompensation"]


@dataclass(frozen=True, eq=False)
class MomentumObserver:
    """The observer above, with state ``xi = [z_F (3), z_T (3)]``.

    Parameters
    ----------
    params : VehicleParams
        The controller's model of the vehicle.
    k_F, k_T : float
        Observer bandwidths [1/s] for force and moment.

    Examples
    --------
    >>> import numpy as np
    >>> from auvtrack.models import load_vehicle
    >>> obs = MomentumObserver(load_vehicle("bluerov2_heavy"), k_F=2.0, k_T=2.0)
    >>> xi = obs.initial_state(np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))
    >>> F, tau = obs.estimates(xi, np.eye(3), np.zeros(3), np.zeros(3))
    >>> F.tolist(), tau.tolist()
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    """

    params: VehicleParams
    k_F: float
    k_T: float

    size = 6

    def __post_init__(self) -> None:
        if not isinstance(self.params, VehicleParams):
            raise ConfigError(f"MomentumObserver: params: expected the controller's VehicleParams, got "
                              f"{describe(self.params)}")
        object.__setattr__(self, "k_F", as_float("rejection.k_F", self.k_F, positive=True))
        object.__setattr__(self, "k_T", as_float("rejection.k_T", self.k_T, positive=True))

    def initial_state(self, p_n, R_nb, nu_b, omega_b) -> NDArray:
        """State (6,) for zero initial estimates, from the measured state."""
        p_n, R_nb, nu_b, omega_b = measurement("MomentumObserver.initial_state", (p_n, R_nb, nu_b, omega_b), "")
        return np.concatenate([-self.k_F * (R_nb @ (self.params.M @ nu_b)), -self.k_T * (self.params.J @ omega_b)])

    def estimates(self, xi: NDArray, R_nb, nu_b, omega_b) -> tuple[NDArray, NDArray]:
        """``(F_hat_n, tau_hat_b)``: force in NED [N], moment in body [N m], from the
        observer state ``xi`` (6,) and the measured ``R_nb`` (3, 3), ``nu_b``, ``omega_b`` (3,)."""
        fn = "MomentumObserver.estimates"
        xi = array(fn, "xi", xi, (6,))
        _, R_nb, nu_b, omega_b = measurement(fn, (_P0, R_nb, nu_b, omega_b), "")
        F_hat = xi[0:3] + self.k_F * (R_nb @ (self.params.M @ nu_b))
        tau_hat = xi[3:6] + self.k_T * (self.params.J @ omega_b)
        return F_hat, tau_hat

    def derivative(self, xi: NDArray, R_nb, nu_b, omega_b, force_c, torque_c) -> NDArray:
        """``xi'`` for the applied control ``(phi_c, tau_c)`` (the total, compensation included)."""
        fn = "MomentumObserver.derivative"
        force_c, torque_c = array(fn, "force_c", force_c, (3,)), array(fn, "torque_c", torque_c, (3,))
        _, R_nb, nu_b, omega_b = measurement(fn, (_P0, R_nb, nu_b, omega_b), "")  # checked before nominal_wrench
        F_hat, tau_hat = self.estimates(xi, R_nb, nu_b, omega_b)
        f_nom, t_nom = nominal_wrench(R_nb, nu_b, omega_b, self.params)
        # f_nom includes (M nu) x Omega; R (M nu x Omega) cancels against d/dt(R) M nu, so it is removed here
        f_known = f_nom - cross(self.params.M @ nu_b, omega_b)
        dzF = -self.k_F * F_hat - self.k_F * (R_nb @ (f_known + force_c))
        dzT = -self.k_T * tau_hat - self.k_T * (t_nom + torque_c)
        return np.concatenate([dzF, dzT])

    def vbar_weights(self, gains) -> tuple[float, float]:
        """``(c_F, c_T)`` with ``c k lambda_min(L) = 1/4`` (errata), the smallest weights for
        which ``V_bar`` is non-increasing under constant disturbances."""
        from .gains import check_gains

        check_gains("MomentumObserver.vbar_weights", gains)
        lF = float(np.linalg.eigvalsh(gains.L_nu).min())
        lT = float(np.linalg.eigvalsh(gains.L_omega).min())
        return 1.0 / (4.0 * self.k_F * lF), 1.0 / (4.0 * self.k_T * lT)


@dataclass(frozen=True, eq=False)
class ObserverCompensation:
    """Disturbance compensation from the observer alone: ``phi_u^c = R^T F_hat``,
    ``tau_u^c = tau_hat`` (errata)."""

    observer: MomentumObserver
    c_F: float | None = None
    c_T: float | None = None

    kind = "observer"

    def __post_init__(self) -> None:
        if not isinstance(self.observer, MomentumObserver):
            raise ConfigError(f"ObserverCompensation: observer: expected a MomentumObserver, got "
                              f"{describe(self.observer)}")
        for name in ("c_F", "c_T"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, as_float(f"rejection.{name}", getattr(self, name), positive=True))

    @property
    def size(self) -> int:
        return self.observer.size

    def rate_sources(self) -> dict[str, float]:
        """The observer's gains [1/s] by scenario key."""
        return {"rejection.k_F": self.observer.k_F, "rejection.k_T": self.observer.k_T}

    def rate_bound(self) -> float:
        """Fastest rate [1/s] of the observer (for the step checks)."""
        return max(self.rate_sources().values())

    def initial_state(self, p_n, R_nb, nu_b, omega_b) -> NDArray:
        return self.observer.initial_state(p_n, R_nb, nu_b, omega_b)

    def output(self, t, xi, p_n, R_nb, nu_b, omega_b) -> tuple[NDArray, NDArray]:
        xi, (p_n, R_nb, nu_b, omega_b) = compensator_call("ObserverCompensation.output", t, xi, self.size,
                                                          (p_n, R_nb, nu_b, omega_b))
        F_hat, tau_hat = self.observer.estimates(xi, R_nb, nu_b, omega_b)
        return R_nb.T @ F_hat, tau_hat

    def derivative(self, t, xi, p_n, R_nb, nu_b, omega_b, force_c, torque_c) -> NDArray:
        xi, (p_n, R_nb, nu_b, omega_b) = compensator_call("ObserverCompensation.derivative", t, xi, self.size,
                                                          (p_n, R_nb, nu_b, omega_b))
        return self.observer.derivative(xi, R_nb, nu_b, omega_b, force_c, torque_c)

    def vbar_weights(self, gains):
        """``(c_phi, W_phi, c_tau, W_tau)`` for ``V_bar = V + c/2 phi~' W phi~ + ...``."""
        cF, cT = self.observer.vbar_weights(gains)
        return (self.c_F if self.c_F is not None else cF), np.eye(3), (self.c_T if self.c_T is not None else cT), np.eye(3)

    def describe(self) -> str:
        return f"momentum observer (errata), k_F = {self.observer.k_F:g} 1/s, k_T = {self.observer.k_T:g} 1/s"
