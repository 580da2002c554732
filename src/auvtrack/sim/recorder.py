"""The recorder: one sample of every variable of :data:`auvtrack.schema.RESULT_VARIABLES`.

It evaluates, from the *true* state, the tracking errors (4), the controller's Lyapunov
function V (12) and its chain-rule rate V', the dissipation, the lumped disturbance
``phi_u, tau_u`` (what the controller's model and the applied control do not explain),
V_bar (33, corrected) and the disturbance models' bound ratios. Buffers are allocated
from the schema table, filled with NaN, and truncated to the samples written.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import NDArray

from ..control.errors import _tracking_errors as tracking_errors
from ..models.plant import lumped_disturbance
from ..schema import RESULT_VARIABLES, sample_shape

__all__ = ["Recorder"]

_NAN3 = np.full(3, np.nan)


class Recorder:
    """Preallocated buffers for ``n_rec`` samples of a run.

    Parameters
    ----------
    n_rec : int
        Number of samples.
    controller : Controller
        Its ``params`` (the model that defines ``phi_u``) and ``certificate`` (V, or None).
    n_thrusters : int
        Width of the ``thrust`` variable.
    plant_accel : callable
        ``plant_accel(t, p_n, R_nb, nu_b, omega_b, force_b, torque_b) -> (dnu_b, domega_b)``,
        the true plant's accelerations (disturbances and current included).
    compensator, disturbance, current : optional components (for V_bar and bound ratios).
    """

    def __init__(self, n_rec: int, controller, n_thrusters: int, plant_accel: Callable,
                 compensator=None, disturbance=None, current=None) -> None:
        self.buffers: dict[str, NDArray] = {
            name: np.full((n_rec,) + sample_shape(var, n_thrusters), np.nan)
            for name, var in RESULT_VARIABLES.items() if not var.derived
        }
        self.n = 0
        self._model = controller.params
        self.certificate = getattr(controller, "certificate", None)
        self._accel = plant_accel
        self._disturbance = disturbance if hasattr(disturbance, "bound_ratio") else None
        self._current = current if hasattr(current, "bound_ratio") else None
        self._vbar = None
        self._vbar_defined = compensator is None or self.certificate is not None
        if compensator is not None and self.certificate is not None:  # V_bar (33) needs the geometric law's V
            self._vbar = compensator.vbar_weights(getattr(controller, "gains", None))

    def record(self, t: float, p, R, nu, om, ref, demand, applied, thrust, saturated: bool,
               compensation, dissipated: float) -> None:
        """Write sample ``self.n`` from the true state ``(p, R, nu, om)`` and the loop's
        signals; ``demand``/``applied``/``compensation`` are ``(force_b, torque_b)`` pairs."""
        i = self.n
        b = self.buffers
        dp = R @ nu
        f, tq = applied
        dnu, dom = self._accel(t, p, R, nu, om, f, tq)
        e = tracking_errors(p, R, nu, om, ref)  # (4)
        if self.certificate is not None:
            V, diss = self.certificate.V(e), self.certificate.dissipation(e)  # (12), Theorem 1
            Vdot = self.certificate.rate(e, R, nu, om, dp, dnu, dom, ref)
        else:
            V = diss = Vdot = np.nan
        phi_u, tau_u = lumped_disturbance(R, nu, om, dnu, dom, f, tq, self._model)  # eq. (2)
        phi_c, tau_c = compensation
        for key, val in (("p_n", p), ("R_nb", R), ("nu_b", nu), ("omega_b", om), ("ref_p_n", ref.p_n),
                         ("ref_R_nr", ref.R_nr), ("ref_nu_r0", ref.nu_r0), ("ref_omega_r", ref.omega_r),
                         ("x", e.x), ("Q", e.Q), ("v", e.v), ("w", e.w),
                         ("force_demand_b", demand[0]), ("torque_demand_b", demand[1]),
                         ("force_b", f), ("torque_b", tq), ("phi_u", phi_u), ("tau_u", tau_u),
                         ("phi_comp", phi_c), ("tau_comp", tau_c), ("thrust", thrust)):
            b[key][i] = val
        b["saturated"][i] = 1.0 if saturated else 0.0
        b["V"][i], b["V_dot"][i], b["dissipation"][i] = V, Vdot, diss
        b["dissipated"][i] = dissipated
        if self._vbar is not None:
            c_phi, W_phi, c_tau, W_tau = self._vbar
            pt, tt = phi_u - phi_c, tau_u - tau_c
            b["V_bar"][i] = V + 0.5 * c_phi * pt @ W_phi @ pt + 0.5 * c_tau * tt @ W_tau @ tt  # (33), errata
        elif self._vbar_defined:
            b["V_bar"][i] = V
        if self._disturbance is not None:
            b["disturbance_bound_ratio"][i] = self._disturbance.bound_ratio(t, p, R, nu, om)
        if self._current is not None:
            b["current_bound_ratio"][i] = self._current.bound_ratio(t, p, dp)
        self.n += 1

    def arrays(self) -> dict[str, NDArray]:
        """The samples written so far."""
        return {k: v[: self.n] for k, v in self.buffers.items()}
