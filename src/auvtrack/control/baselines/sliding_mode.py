"""Sliding-mode tracking with a model-based equivalent control and a boundary layer.

Sources: Slotine & Li, *Applied Nonlinear Control*, Prentice Hall 1991, Ch. 7 (sliding
surfaces ``s = e' + Lambda e``, equivalent control, the boundary layer ``sat(s/phi)``
that trades chattering for a tracking precision ``|e| <= phi/Lambda``); Fossen,
*Handbook of Marine Craft Hydrodynamics and Motion Control*, Wiley 2011 (2nd ed. 2021),
sliding-mode control in the chapter on advanced motion control, and the MSS toolbox /
PythonVehicleSimulator (ExSMC.m, ``integralSMC``) where the same structure -- model-based
equivalent control plus a saturated switching term -- is used for SISO autopilots. The
6-DOF form below applies that structure to eq. (2) (errata), with the position error of
the paper's eq. (4) and the SO(3) logarithm as attitude error::

    x, Q, v, w, nu_r, nu_r'       the errors of eq. (4) (errata: nu_r = nu_r0 + Omega_r x x)
    a   = Q^T nu_r,   x_b = Q^T x,   u = log(Q)     (rotation vector, |u| <= pi)
    s_p = v + Lambda_p x_b                          [m/s]
    s_a = w + Lambda_a u                            [rad/s]

Differentiating with ``x' = Q v``, ``Q' = Q hat(w)``, ``u' = dexp^{-1}_{-u}(w)`` and eq. (2),
the equivalent control (``s' = 0`` for the model) plus the switching term is::

    phi = M [Q^T nu_r' - w x a - Lambda_p (v - w x x_b)] - f_nom(R, nu, Omega)
          - K_p sat(s_p / phi_p)
    tau = J [Q^T Omega_r' - w x Q^T Omega_r - Lambda_a dexp^{-1}_{-u}(w)] - t_nom(R, nu, Omega)
          - K_a sat(s_a / phi_a)

with ``(f_nom, t_nom)`` the modelled right-hand side of eq. (2)
(:func:`auvtrack.models.plant.nominal_wrench`: Coriolis, Munk, drag, restoring at the
measured state). With an exact model ``M s_p' = -K_p sat(s_p/phi_p)``: outside the layer
``|s|`` decreases at a constant rate ``K/M`` (reaching in finite time), inside it decays
exponentially at ``K/(phi M)``; on the surface the pose errors decay at ``Lambda``. A
disturbance of size ``d < K`` leaves ``|s| <= phi d/K`` and hence ``|x| <~ phi d/(K Lambda)``.
On the reference all errors vanish and the demand is exactly the open-loop thrust.
``sat`` (default) or ``tanh`` may be chosen as the switching function. ``log`` is
discontinuous at 180 deg of attitude error (the sliding surface flips there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import GainError, describe
from ...geometry import cross, dexp_inv_so3, log_so3
from ...models.params import VehicleParams
from ...models.plant import nominal_wrench
from ...trajectories.base import ReferenceSample
from ...validation import as_vector, real_array, set_field
from ..checks import check_protocol_call, compensation as _compensation, measurement, reference
from ..errors import _tracking_errors
from ..gains import spd_matrix
from ..checks import check_rate_args
from .open_loop import check_params, drag_rate

__all__ = ["SlidingModeController"]

_SWITCHING = {"sat": lambda y: np.clip(y, -1.0, 1.0), "tanh": np.tanh}


def _positive3(name: str, value) -> NDArray:
    try:  # one number for all three axes; "1", True and 1+0j are not numbers (real_array)
        a = real_array(value)  # before any np.ndim: a list nested deeper than 64 raised ValueError there
        value = np.broadcast_to(a, (3,)) if a.ndim == 0 else value
    except TypeError:
        pass  # as_vector names the field
    arr = as_vector(name, value)
    if np.any(arr <= 0):
        raise GainError(f"{name}: expected 3 positive numbers (or one), got {arr.tolist()}")
    return arr


@dataclass(frozen=True, eq=False)
class SlidingModeController:
    """Sliding-mode tracking law (module docstring); no internal state, no certificate.

    Parameters
    ----------
    params : VehicleParams
        The controller's model (equivalent control).
    lambda_pos, lambda_att : SPD [1/s], the sliding-surface slopes
    k_pos : 3 positive [N], switching gains on ``s_p`` (body axes)
    k_att : 3 positive [N m], switching gains on ``s_a``
    phi_pos : 3 positive [m/s], boundary-layer widths on ``s_p``
    phi_att : 3 positive [rad/s], boundary-layer widths on ``s_a``
    switching : "sat" (default) or "tanh"
    """

    params: VehicleParams
    lambda_pos: NDArray
    lambda_att: NDArray
    k_pos: NDArray
    k_att: NDArray
    phi_pos: NDArray
    phi_att: NDArray
    switching: str = "sat"
    n_states = 0
    certificate = None

    def __post_init__(self) -> None:
        check_params("SlidingModeController", self.params)
        for name in ("lambda_pos", "lambda_att"):
            set_field(self, name, spd_matrix(f"SlidingModeController.{name}", getattr(self, name)))
        for name in ("k_pos", "k_att", "phi_pos", "phi_att"):
            set_field(self, name, _positive3(f"SlidingModeController.{name}", getattr(self, name)))
        if not isinstance(self.switching, str) or self.switching not in _SWITCHING:
            raise GainError(
                f"SlidingModeController.switching: expected one of {sorted(_SWITCHING)}, got {describe(self.switching)}")

    @classmethod
    def default_gains(cls, params: VehicleParams, **overrides) -> "SlidingModeController":
        """Gains that track well on the BlueROV2 Heavy at 100 Hz: surfaces at 0.8 1/s
        (position) and 2 1/s (attitude); switching 30 N / 3 N m with layers 0.15 m/s and
        0.3 rad/s (layer rates K/(phi M) of about 10 and 27 1/s)."""
        g = dict(lambda_pos=0.8, lambda_att=2.0, k_pos=30.0, k_att=3.0, phi_pos=0.15, phi_att=0.3)
        g.update(overrides)
        return cls(params, **g)

    def surfaces(self, meas, ref: ReferenceSample):
        """``(s_p, s_a, err, u)``: the sliding variables, the errors of eq. (4) and ``log Q``,
        for a measurement ``(p_n, R_nb, nu_b, omega_b)`` and a ReferenceSample."""
        fn = "SlidingModeController.surfaces"
        return self._surfaces(measurement(fn, meas), reference(fn, ref))

    def _surfaces(self, meas, ref: ReferenceSample):
        p_n, R_nb, nu_b, omega_b = meas
        err = _tracking_errors(p_n, R_nb, nu_b, omega_b, ref)  # (4), errata
        u = log_so3(err.Q)
        x_b = err.Q.T @ err.x
        return err.v + self.lambda_pos @ x_b, err.w + self.lambda_att @ u, err, u

    # -- the Controller protocol ----------------------------------------------------
    def initial_state(self, t, meas, ref) -> NDArray:
        check_protocol_call("SlidingModeController.initial_state", t, meas, ref)
        return np.zeros(0)

    def demand(self, t, meas, ref: ReferenceSample, xi, compensation=None) -> tuple[NDArray, NDArray]:
        meas, ref, xi = check_protocol_call("SlidingModeController.demand", t, meas, ref, xi, 0)
        compensation = _compensation("SlidingModeController.demand", compensation)
        p_n, R_nb, nu_b, omega_b = meas
        P = self.params
        s_p, s_a, err, u = self._surfaces(meas, ref)
        Qt = err.Q.T
        a = Qt @ err.nu_r
        x_b = Qt @ err.x
        om_r_b = Qt @ ref.omega_r
        sw = _SWITCHING[self.switching]
        f_nom, t_nom = nominal_wrench(R_nb, nu_b, omega_b, P)  # modelled RHS of (2)
        f = (P.M @ (Qt @ err.dnu_r - cross(err.w, a) - self.lambda_pos @ (err.v - cross(err.w, x_b)))
             - f_nom - self.k_pos * sw(s_p / self.phi_pos))
        tq = (P.J @ (Qt @ ref.domega_r - cross(err.w, om_r_b) - self.lambda_att @ dexp_inv_so3(-u, err.w))
              - t_nom - self.k_att * sw(s_a / self.phi_att))
        if compensation is not None:
            f, tq = f - compensation[0], tq - compensation[1]  # (25)-(26)
        return f, tq

    def derivative(self, t, meas, ref, xi) -> NDArray:
        check_protocol_call("SlidingModeController.derivative", t, meas, ref, xi, 0)
        return np.zeros(0)

    def rate_bound(self, plant, speed_scale: float = 1.0) -> float:
        """Fastest rate [1/s]: the boundary-layer rates ``K/(phi m)`` (the linear gain of
        ``sat`` inside the layer, with the plant's masses), the surface slopes and the drag."""
        plant, speed_scale = check_rate_args("SlidingModeController.rate_bound", plant, speed_scale)
        with np.errstate(over="ignore"):  # k = 1e308 over phi = 0.1: inf, the "no step is stable" rate
            layer_p = np.max(self.k_pos / self.phi_pos * np.diag(plant.M_inv))
            layer_a = np.max(self.k_att / self.phi_att * np.diag(plant.J_inv))
        slopes = max(np.linalg.eigvalsh(self.lambda_pos).max(), np.linalg.eigvalsh(self.lambda_att).max())
        return float(max(layer_p, layer_a, slopes, drag_rate(plant, speed_scale)))

    def describe(self) -> str:
        d = lambda A: np.round(np.diag(A), 6).tolist()  # noqa: E731
        return (
            f"sliding mode (Slotine & Li Ch. 7 / Fossen), s = velocity error + Lambda pose error (SO(3) log), "
            f"equivalent control + {self.switching} boundary layer, lambda_pos={d(self.lambda_pos)}, "
            f"lambda_att={d(self.lambda_att)}, k_pos={self.k_pos.tolist()}, k_att={self.k_att.tolist()}, "
            f"phi_pos={self.phi_pos.tolist()}, phi_att={self.phi_att.tolist()}"
        )
