"""Quaternion (Euler-parameter) feedback tracking, sign-free: it unwinds.

Sources: Fjellstad & Fossen, "Position and attitude tracking of AUV's: a quaternion
feedback approach", IEEE J. Oceanic Eng. 19(4):512-518, 1994, and "Singularity-free
tracking of unmanned underwater vehicles in 6 DOF", Proc. 33rd IEEE CDC, 1994: the
attitude error is the vector part ``eps_e`` of the error quaternion, which, unlike Euler
angles, has no kinematic singularity. The PD form used here, ``tau = ff - Kp eps_e -
Kd w``, is the quaternion feedback of Wen & Kreutz-Delgado, "The attitude control
problem", IEEE Trans. Automat. Contr. 36(10):1148-1162, 1991 (also Fossen, *Handbook of
Marine Craft Hydrodynamics and Motion Control*, Wiley 2011/2021, Ch. 2 on unit
quaternions and the motion-control chapters). Fjellstad & Fossen's passivity-based
``s``-variable form with adaptation is *not* reproduced; the attitude error measure and
its sign convention, which is what this baseline exists to show, are the same.

    q_e = q_r^* (x) q                (Q = R_r^T R),  q_e = (eta_e, eps_e)
    w   = Omega - Q^T Omega_r,       x_b = R^T (p_n - p_r),   v_b = nu - Q^T nu_r0
    phi = phi_ff - Kp_pos x_b - Kd_pos v_b
    tau = tau_ff - Kp_att sigma eps_e - Kd_att w,   sigma = 1 (default) or sign(eta_e)

with ``(phi_ff, tau_ff)`` the body-frame reference feed-forward
:func:`~auvtrack.control.baselines.open_loop.body_feedforward` (exactly the open-loop
thrust on the reference).

Unwinding
---------
A rotation matrix determines its quaternion only up to sign; a vehicle's attitude
estimator propagates a *continuous* quaternion ``q' = q (x) (0, Omega)/2``, whose sign
after a full turn is the opposite of where it started. This controller does the same: its
state (``n_states = 8``) holds the propagated quaternions of the vehicle and of the
reference, which fix the sign of the quaternions lifted from the measured ``R`` and from
``R_r`` (the continuous lift; only the sign is taken from the state, so integration drift
does not enter the law). With ``sigma = 1`` (``shortest_path=False``, the default: the
classic sign-free feedback) the law has a stable equilibrium at ``q_e = +1`` and an
unstable one at ``q_e = -1``, the *same* attitude: started at an attitude error of -10 deg
whose quaternion carries the sign of +350 deg (``eta_e < 0``), it turns the vehicle 350 deg
the long way round instead of 10 deg back (Bhat & Bernstein, Syst. Control Lett. 39, 2000:
no continuous feedback on SO(3) is globally stabilising; Mayhew, Sanfelice & Teel, IEEE TAC
56(11), 2011, on unwinding). ``shortest_path=True`` is the switching alternative
``sigma = sign(eta_e)``: it always rotates the short way but is discontinuous at 180 deg
(chattering under noise there; hysteretic switching, Mayhew et al., is the remedy, not
implemented here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import GainError, describe
from ...geometry import matrix_to_quat_wxyz
from ...models.params import VehicleParams
from ...trajectories.base import ReferenceSample
from ...validation import as_float, set_field
from ..gains import spd_matrix
from ..checks import check_protocol_call, compensation as _compensation, controller_state, measurement, reference
from ..checks import check_rate_args
from .open_loop import _body_feedforward, block_rate, check_params, drag_rate

__all__ = ["QuaternionController", "quat_mul", "quat_conj", "lift_quaternion"]


def quat_mul(a: NDArray, b: NDArray) -> NDArray:
    """Hamilton product of scalar-first quaternions: ``R(a (x) b) = R(a) R(b)``."""
    a0, a1, a2, a3 = a.tolist()
    b0, b1, b2, b3 = b.tolist()
    return np.array([
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    ])


def quat_conj(q: NDArray) -> NDArray:
    """Conjugate (inverse of a unit quaternion)."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def lift_quaternion(R: NDArray, q_prev: NDArray) -> NDArray:
    """The quaternion of ``R`` with the sign closest to ``q_prev`` (the continuous lift)."""
    q = matrix_to_quat_wxyz(R)
    return -q if float(q @ q_prev) < 0.0 else q


@dataclass(frozen=True, eq=False)
class QuaternionController:
    """Quaternion PD feedback with model feed-forward (module docstring).

    Parameters
    ----------
    params : VehicleParams
        The controller's model (feed-forward).
    kp_pos, kd_pos : SPD [N/m], [N s/m] (body-frame position and velocity errors)
    kp_att : SPD [N m] on the error quaternion's vector part (``|eps_e| = sin(angle/2)``)
    kd_att : SPD [N m s/rad]
    shortest_path : bool
        False (default): sign-free ``-Kp eps_e``, which unwinds; True: ``-Kp sign(eta_e) eps_e``.
    renormalise : float
        Rate [1/s] of the term ``renormalise (1 - |q|^2) q`` that keeps the propagated
        quaternions at unit norm (only their sign is used).
    """

    params: VehicleParams
    kp_pos: NDArray
    kd_pos: NDArray
    kp_att: NDArray
    kd_att: NDArray
    shortest_path: bool = False
    renormalise: float = 1.0
    n_states = 8
    certificate = None

    def __post_init__(self) -> None:
        check_params("QuaternionController", self.params)
        for name in ("kp_pos", "kd_pos", "kp_att", "kd_att"):
            set_field(self, name, spd_matrix(f"QuaternionController.{name}", getattr(self, name)))
        if not isinstance(self.shortest_path, (bool, np.bool_)):
            raise GainError(f"QuaternionController.shortest_path: expected True or False, got {describe(self.shortest_path)}")
        set_field(self, "shortest_path", bool(self.shortest_path))
        set_field(self, "renormalise",
                  as_float("QuaternionController.renormalise", self.renormalise, nonnegative=True))

    @classmethod
    def default_gains(cls, params: VehicleParams, **overrides) -> "QuaternionController":
        """Gains that track well on the BlueROV2 Heavy at 100 Hz: the translational PD
        equals the geometric scenario gains (N=15, L_nu=30); ``kp_att = 6`` on
        ``eps_e ~ angle/2`` is a small-angle stiffness of 3 N m/rad."""
        g = dict(kp_pos=15.0, kd_pos=30.0, kp_att=6.0, kd_att=1.5)
        g.update(overrides)
        return cls(params, **g)

    def attitude_error(self, meas, ref: ReferenceSample, xi) -> NDArray:
        """The error quaternion ``q_e = q_r^* (x) q`` (4,) of the lifted quaternions, for a
        measurement ``(p_n, R_nb, nu_b, omega_b)``, a ReferenceSample and the state ``xi`` (8,)."""
        fn = "QuaternionController.attitude_error"
        return self._attitude_error(measurement(fn, meas), reference(fn, ref), controller_state(fn, xi, 8))

    def _attitude_error(self, meas, ref: ReferenceSample, xi) -> NDArray:
        q = lift_quaternion(meas[1], xi[:4])
        q_r = lift_quaternion(ref.R_nr, xi[4:])
        return quat_mul(quat_conj(q_r), q)

    # -- the Controller protocol ----------------------------------------------------
    def initial_state(self, t, meas, ref) -> NDArray:
        """Both quaternions with scalar part >= 0 (a fresh estimator's choice)."""
        meas, ref, _ = check_protocol_call("QuaternionController.initial_state", t, meas, ref)
        return np.concatenate([matrix_to_quat_wxyz(meas[1]), matrix_to_quat_wxyz(ref.R_nr)])

    def demand(self, t, meas, ref: ReferenceSample, xi, compensation=None) -> tuple[NDArray, NDArray]:
        meas, ref, xi = check_protocol_call("QuaternionController.demand", t, meas, ref, xi, 8)
        compensation = _compensation("QuaternionController.demand", compensation)
        p_n, R_nb, nu_b, omega_b = meas
        Qt = R_nb.T @ ref.R_nr  # Q^T
        q_e = self._attitude_error(meas, ref, xi)
        sigma = (1.0 if q_e[0] >= 0.0 else -1.0) if self.shortest_path else 1.0
        x_b = R_nb.T @ (p_n - ref.p_n)
        v_b = nu_b - Qt @ ref.nu_r0
        w = omega_b - Qt @ ref.omega_r
        f_ff, t_ff = _body_feedforward(R_nb, ref, self.params)
        f = f_ff - self.kp_pos @ x_b - self.kd_pos @ v_b
        tq = t_ff - sigma * (self.kp_att @ q_e[1:]) - self.kd_att @ w
        if compensation is not None:
            f, tq = f - compensation[0], tq - compensation[1]  # (25)-(26)
        return f, tq

    def derivative(self, t, meas, ref, xi) -> NDArray:
        """Strapdown propagation ``q' = q (x) (0, Omega)/2`` of both quaternions (+ renormalisation)."""
        meas, ref, xi = check_protocol_call("QuaternionController.derivative", t, meas, ref, xi, 8)
        q, q_r = xi[:4], xi[4:]
        k = self.renormalise
        dq = 0.5 * quat_mul(q, np.concatenate([[0.0], meas[3]])) + k * (1.0 - q @ q) * q
        dq_r = 0.5 * quat_mul(q_r, np.concatenate([[0.0], ref.omega_r])) + k * (1.0 - q_r @ q_r) * q_r
        return np.concatenate([dq, dq_r])

    def rate_bound(self, plant, speed_scale: float = 1.0) -> float:
        """Fastest rate [1/s] of the PD loop linearised at zero error (``eps_e ~ angle/2``,
        so the attitude stiffness is ``kp_att/2``), the renormalisation (``2 renormalise``)
        and the plant's drag."""
        plant, speed_scale = check_rate_args("QuaternionController.rate_bound", plant, speed_scale)
        return max(block_rate(plant.M_inv, self.kp_pos, self.kd_pos),
                   block_rate(plant.J_inv, 0.5 * self.kp_att, self.kd_att),
                   2.0 * self.renormalise, drag_rate(plant, speed_scale))

    def describe(self) -> str:
        d = lambda A: np.round(np.diag(A), 6).tolist()  # noqa: E731
        mode = "sign(eta_e) switching (shortest path)" if self.shortest_path else "sign-free (unwinds)"
        return (
            f"quaternion PD (Fjellstad & Fossen 1994 error quaternion, Wen & Kreutz-Delgado form) + "
            f"model feed-forward, {mode}, kp_pos={d(self.kp_pos)}, kd_pos={d(self.kd_pos)}, "
            f"kp_att={d(self.kp_att)}, kd_att={d(self.kd_att)}"
        )
