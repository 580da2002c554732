"""Open-loop (feed-forward only) control: the inverse dynamics of eq. (2) along the reference.

Source: the plant model of the paper, eq. (2) as corrected in the errata (see
:mod:`auvtrack.models.plant`); computing the nominal thrust by inverting the rigid-body
and hydrodynamic model along the desired motion is the "model-based feedforward" of
Fossen, *Handbook of Marine Craft Hydrodynamics and Motion Control*, Wiley 2011
(2nd ed. 2021), in the chapters on motion control (PID with reference feedforward).

Setting ``nu = nu_r0``, ``Omega = Omega_r``, ``R = R_r`` in eq. (2) and solving for the
control wrench that produces the reference's accelerations ``nu_r0'``, ``Omega_r'``::

    phi_ff = M nu_r0' - (M nu_r0) x Omega_r - D_nu(nu_r0) nu_r0 - (W - B) R_r^T e3
    tau_ff = J Omega_r' - (J Omega_r) x Omega_r - (M nu_r0) x nu_r0
             - D_Om(Omega_r) Omega_r + B r_B x (R_r^T e3)

computed here as ``(M nu_r0' - f_nom, J Omega_r' - t_nom)`` with ``(f_nom, t_nom)`` the
modelled right-hand side :func:`auvtrack.models.plant.nominal_wrench` that
:func:`~auvtrack.models.plant.body_accelerations` uses, so that
``body_accelerations(R_r, nu_r0, Omega_r, phi_ff, tau_ff) == (nu_r0', Omega_r')`` exactly
when the controller's model is the plant. No measurement enters: a vehicle started on the
reference follows it in still water with an exact model, and drifts under any
disturbance, current or model error (nothing corrects it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...models.params import VehicleParams
from ...models.plant import body_accelerations, nominal_wrench, restoring_wrench
from ...trajectories.base import ReferenceSample
from ...validation import shaped_array
from ..checks import (array, check_protocol_call, check_rate_args, compensation as _compensation,
                      params as checks_params, reference, spectral_radius)

__all__ = ["OpenLoopController", "reference_wrench", "body_feedforward", "check_params", "drag_rate", "block_rate"]


def check_params(owner: str, params) -> None:
    """Raise ArgumentTypeError (a ConfigError and a TypeError) naming ``owner`` unless
    ``params`` is a VehicleParams (:func:`auvtrack.control.checks.params`)."""
    checks_params(owner, params)


def reference_wrench(ref: ReferenceSample, params: VehicleParams,
                     v_c_n: NDArray | None = None) -> tuple[NDArray, NDArray]:
    """Inverse dynamics of eq. (2) (errata) along the reference, in the reference body frame.

    The wrench ``(phi_ff, tau_ff)`` with which the model ``params`` at ``(R_r, nu_r0,
    Omega_r)`` has exactly the accelerations ``(nu_r0', Omega_r')`` (module docstring).

    Parameters
    ----------
    ref : ReferenceSample
        The reference at one instant.
    params : VehicleParams
        The vehicle model.
    v_c_n : ndarray, shape (3,), or None
        A known *constant* current, NED [m/s]. Then the hydrodynamic terms act on the
        velocity relative to the water, ``nu_rel = nu_r0 - R_r^T v_c`` (errata, "With an
        ocean current"; :func:`~auvtrack.models.plant.body_accelerations`), and the wrench
        is the one that gives the reference's accelerations in that current. ``None``:
        still water.

    Returns
    -------
    force, torque : ndarray, shape (3,)
        [N], [N m], reference body frame.
    """
    fn = "reference_wrench"
    v_c_n = None if v_c_n is None else shaped_array(f"{fn}: v_c_n", v_c_n, (3,), finite=True)
    return _reference_wrench(reference(fn, ref), checks_params(fn, params), v_c_n)


def _reference_wrench(ref: ReferenceSample, params: VehicleParams,
                      v_c_n: NDArray | None = None) -> tuple[NDArray, NDArray]:
    """:func:`reference_wrench` on checked arguments (the controllers' per-step path)."""
    if v_c_n is not None:
        # (2) with the current is affine in the wrench, M nu' = f(state, v_c) + phi: take
        # f from the plant's own accelerations at zero wrench, then phi = M (nu_r0' - nu'_0)
        zero = np.zeros(3)
        a_nu, a_om = body_accelerations(ref.R_nr, ref.nu_r0, ref.omega_r, zero, zero, params,
                                        v_c_n, None)
        return params.M @ (ref.dnu_r0 - a_nu), params.J @ (ref.domega_r - a_om)
    f_nom, t_nom = nominal_wrench(ref.R_nr, ref.nu_r0, ref.omega_r, params)  # RHS of (2) without control
    return params.M @ ref.dnu_r0 - f_nom, params.J @ ref.domega_r - t_nom


def body_feedforward(R_nb: NDArray, ref: ReferenceSample, params: VehicleParams) -> tuple[NDArray, NDArray]:
    """The feed-forward of the PID and quaternion laws, in the *vehicle's* body frame.

    The reference's inertia, Coriolis/Munk and drag terms of :func:`reference_wrench`,
    rotated from the reference body frame into the vehicle body frame by ``Q^T = R^T R_r``
    (a desired NED acceleration resolved in the body, as vehicles do), plus the restoring
    cancellation at the *measured* attitude (Fossen's ``g(eta)`` compensation)::

        phi = Q^T [M nu_r0' - (M nu_r0) x Omega_r - D_nu(nu_r0) nu_r0] - (W - B) R^T e3
        tau = Q^T [J Omega_r' - (J Omega_r) x Omega_r - (M nu_r0) x nu_r0 - D_Om(Omega_r) Omega_r]
              + B r_B x (R^T e3)

    On the reference (``R = R_r``) it equals :func:`reference_wrench`. ``R_nb`` (3, 3) is
    the measured attitude (body -> NED), ``ref`` a ReferenceSample.
    """
    fn = "body_feedforward"
    return _body_feedforward(array(fn, "R_nb", R_nb, (3, 3)), reference(fn, ref), checks_params(fn, params))


def _body_feedforward(R_nb: NDArray, ref: ReferenceSample, params: VehicleParams) -> tuple[NDArray, NDArray]:
    """:func:`body_feedforward` on checked arguments (the controllers' per-step path)."""
    Qt = R_nb.T @ ref.R_nr
    f_ref, t_ref = _reference_wrench(ref, params)
    f_rest_r, t_rest_r = restoring_wrench(ref.R_nr, params)
    f_rest, t_rest = restoring_wrench(R_nb, params)
    # reference_wrench = dynamic part - restoring(R_r); swap in the measured restoring terms
    return Qt @ (f_ref + f_rest_r) - f_rest, Qt @ (t_ref + t_rest_r) - t_rest


def drag_rate(plant: VehicleParams, speed_scale: float = 1.0) -> float:
    """The plant's fastest drag rate [1/s] linearised at ``speed_scale`` [m/s, rad/s]
    (a held control does not cancel drag within a sample); inf when it overflows (a speed of
    1e308 m/s: no step is stable), without a RuntimeWarning."""
    with np.errstate(over="ignore"):
        drag = plant.linear_damping + 2.0 * plant.quadratic_damping * speed_scale
        return float(max(np.max(drag[:3] * np.diag(plant.M_inv)), np.max(drag[3:] * np.diag(plant.J_inv))))


def block_rate(Ainv: NDArray, *gains: NDArray) -> float:
    """Largest |eigenvalue| [1/s] of the linear loop ``A e^(n) = -sum_k G_k e^(k)`` written
    in companion form; ``gains`` are ``(G_0, G_1, ...)`` (e.g. ``(Ki, Kp, Kd)`` for a PID);
    inf when a gain times the inverse inertia overflows (:func:`~auvtrack.control.checks.spectral_radius`)."""
    n = len(gains)
    A = np.zeros((3 * n, 3 * n))
    for k in range(n - 1):
        A[3 * k:3 * k + 3, 3 * k + 3:3 * k + 6] = np.eye(3)
    with np.errstate(all="ignore"):  # kp_att = 1e308: inf entries, refused by spectral_radius
        for k, G in enumerate(gains):
            A[3 * (n - 1):, 3 * k:3 * k + 3] = -Ainv @ G
    return spectral_radius(A)


@dataclass(frozen=True, eq=False)
class OpenLoopController:
    """Feed-forward of the nominal thrust only (a :class:`~auvtrack.interfaces.Controller`).

    ``demand`` returns :func:`reference_wrench` (minus the compensation, if any, as in
    eq. (25)-(26)); the measurement is ignored. No internal state, no certificate.

    Parameters
    ----------
    params : VehicleParams
        The controller's model of the vehicle (M, J, drag, W, B, r_B).
    """

    params: VehicleParams
    n_states = 0
    certificate = None

    def __post_init__(self) -> None:
        check_params("OpenLoopController", self.params)

    @classmethod
    def default_gains(cls, params: VehicleParams) -> "OpenLoopController":
        """The open-loop controller has no gains; for symmetry with the feedback laws."""
        return cls(params)

    def initial_state(self, t, meas, ref) -> NDArray:
        check_protocol_call("OpenLoopController.initial_state", t, meas, ref)
        return np.zeros(0)

    def demand(self, t, meas, ref: ReferenceSample, xi, compensation=None) -> tuple[NDArray, NDArray]:
        meas, ref, xi = check_protocol_call("OpenLoopController.demand", t, meas, ref, xi, 0)
        compensation = _compensation("OpenLoopController.demand", compensation)
        f, tq = _reference_wrench(ref, self.params)
        if compensation is not None:
            f, tq = f - compensation[0], tq - compensation[1]  # (25)-(26)
        return f, tq

    def derivative(self, t, meas, ref, xi) -> NDArray:
        check_protocol_call("OpenLoopController.derivative", t, meas, ref, xi, 0)
        return np.zeros(0)

    def rate_bound(self, plant, speed_scale: float = 1.0) -> float:
        """The plant's own fastest drag rate at ``speed_scale`` [1/s] (no feedback adds any)."""
        plant, speed_scale = check_rate_args("OpenLoopController.rate_bound", plant, speed_scale)
        return drag_rate(plant, speed_scale)

    def describe(self) -> str:
        return "open loop (inverse dynamics of eq. 2 along the reference, no feedback)"
