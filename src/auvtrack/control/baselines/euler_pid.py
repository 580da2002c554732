"""PID tracking on NED position and ZYX Euler angles, with model feed-forward.

Source: the MIMO nonlinear PID of Fossen, *Handbook of Marine Craft Hydrodynamics and
Motion Control*, Wiley 2011 (2nd ed. 2021), chapter "Motion Control Systems" (PID control
of marine craft, "MIMO nonlinear PID" with gravity compensation and reference
feed-forward), which writes the PID in the generalised coordinates
``eta = (p_n, Theta)``, ``Theta = (roll, pitch, yaw)`` (ZYX), and maps the generalised
force to the body frame by the transpose of the kinematic Jacobian
``J(eta) = diag(R(Theta), T(Theta))``, ``eta' = J(eta) nu`` (Fossen 2011, Ch. 2)::

    e_p = p_n - p_r,                  e_p' = R nu - R_r nu_r0          (NED)
    e_T = wrap(Theta - Theta_r),      e_T' = T(Theta) Omega - T(Theta_r) Omega_r
    z'  = (e_p, e_T)                  (integral state, n_states = 6, anti-windup clamp)
    phi = phi_ff - R^T    (Kp_p e_p + Kd_p e_p' + Ki_p z_p)
    tau = tau_ff - T(Theta)^T (Kp_a e_T + Kd_a e_T' + Ki_a z_T)

    T(Theta) = [[1, s_roll tan(pitch), c_roll tan(pitch)],
                [0, c_roll,            -s_roll          ],
                [0, s_roll / c_pitch,   c_roll / c_pitch ]]

``(phi_ff, tau_ff)`` is :func:`~auvtrack.control.baselines.open_loop.body_feedforward`:
the inverse dynamics of the reference (inertia, Coriolis/Munk, drag) resolved in the
body frame plus restoring compensation at the measured attitude; on the reference with
``z = 0`` the demand is exactly the open-loop thrust.

The singularity, implemented as vehicles run it
-----------------------------------------------
``T(Theta)`` is singular at pitch = +-90 deg (gimbal lock): the Euler rates and the map
``T^T`` of the attitude PID contain ``1/cos(pitch)``, and roll and yaw are undefined there
(the angles are extracted as ``roll = atan2(R32, R33)``, ``pitch = atan2(-R31, hypot(R32,
R33))``, ``yaw = atan2(R21, R11)``, which jump by 180 deg when the pitch passes 90 deg).
Nothing here repairs that. The only guard keeps the numbers finite: ``cos(pitch)`` is
replaced by ``sign(cos) * max(|cos|, cos_pitch_min)`` (default ``cos_pitch_min = 1e-2``,
i.e. within 0.57 deg of +-90 deg; ``1/cos <= 100``), and :meth:`describe` reports it.
Near the singularity the law's gain grows like ``1/cos(pitch)`` and its Euler errors jump,
so its tracking degrades; it does not crash.

The anti-windup is a clamp on the integral (conditional integration): a component of
``z`` stops integrating when it has reached ``+-integral_limit`` and its error would push it
further, and ``demand`` uses ``z`` clipped to the limit (so an integrator stage that
overshoots cannot either).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import GainError, describe
from ...models.params import VehicleParams
from ...trajectories.base import ReferenceSample
from ...validation import as_float, as_vector, set_field
from ...validation import spd_matrix as _spd
from ..gains import spd_matrix

from ..checks import check_protocol_call, compensation as _compensation, measurement, reference
from ..checks import check_rate_args
from .open_loop import _body_feedforward, block_rate, check_params, drag_rate

__all__ = ["EulerPIDController", "euler_zyx", "euler_rate_matrix", "wrap_angle"]

MAX_POLE = 1e4
MIN_POLE = 1e-4  # a time constant of ~3 h; ki = a^3 m is then ~1e-12 m
"""Largest pole [1/s] of :meth:`EulerPIDController.default_gains` (ki = a^3 m stays finite)."""


def wrap_angle(a: NDArray) -> NDArray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a) + math.pi) % (2.0 * math.pi) - math.pi


def euler_zyx(R: NDArray) -> NDArray:
    """ZYX Euler angles ``(roll, pitch, yaw)`` of ``R = Rz(yaw) Ry(pitch) Rx(roll)`` by the
    textbook formulas (Fossen 2011, Sec. 2.2); ill-defined roll and yaw at pitch = +-90 deg."""
    roll = math.atan2(R[2, 1], R[2, 2])
    pitch = math.atan2(-R[2, 0], math.hypot(R[2, 1], R[2, 2]))
    yaw = math.atan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def euler_rate_matrix(theta: NDArray, cos_min: float) -> NDArray:
    """``T(Theta)`` with ``Theta' = T(Theta) Omega`` (ZYX), ``cos(pitch)`` guarded by ``cos_min``."""
    sr, cr = math.sin(theta[0]), math.cos(theta[0])
    sp, cp = math.sin(theta[1]), math.cos(theta[1])
    cp = math.copysign(max(abs(cp), cos_min), cp)  # the documented guard; nothing else is changed
    tp = sp / cp
    return np.array([[1.0, sr * tp, cr * tp], [0.0, cr, -sr], [0.0, sr / cp, cr / cp]])


@dataclass(frozen=True, eq=False)
class EulerPIDController:
    """PID on NED position and ZYX Euler angles with model feed-forward (module docstring).

    A :class:`~auvtrack.interfaces.Controller` with a 6-entry integral state
    ``z = (int e_p dt [m s], int e_Theta dt [rad s])`` and no certificate.

    Parameters
    ----------
    params : VehicleParams
        The controller's model (feed-forward).
    kp_pos, kd_pos : SPD (scalar, 3 diagonal entries or 3x3) [N/m], [N s/m]
    ki_pos : positive semi-definite [N/(m s)]
    kp_att, kd_att : SPD [N m/rad], [N m s/rad]
    ki_att : positive semi-definite [N m/(rad s)]
    integral_limit : 6 positive numbers, the clamp on ``|z|`` [m s] x3, [rad s] x3
    cos_pitch_min : the guard on ``cos(pitch)``, in (0, 1)
    """

    params: VehicleParams
    kp_pos: NDArray
    kd_pos: NDArray
    ki_pos: NDArray
    kp_att: NDArray
    kd_att: NDArray
    ki_att: NDArray
    integral_limit: NDArray = (5.0, 5.0, 5.0, 1.0, 1.0, 1.0)
    cos_pitch_min: float = 1e-2
    n_states = 6
    certificate = None

    def __post_init__(self) -> None:
        check_params("EulerPIDController", self.params)
        for name in ("kp_pos", "kd_pos", "kp_att", "kd_att"):
            set_field(self, name, spd_matrix(f"EulerPIDController.{name}", getattr(self, name)))
        for name in ("ki_pos", "ki_att"):
            set_field(self, name, _spd(f"EulerPIDController.{name}", getattr(self, name), semi=True, error=GainError))
        lim = as_vector("EulerPIDController.integral_limit", self.integral_limit, size=6)
        if np.any(lim <= 0):
            raise GainError(f"EulerPIDController.integral_limit: expected 6 positive numbers, got {lim.tolist()}")
        set_field(self, "integral_limit", lim)
        c = as_float("EulerPIDController.cos_pitch_min", self.cos_pitch_min, positive=True)
        if c >= 1.0:
            raise GainError(f"EulerPIDController.cos_pitch_min: expected a number in (0, 1), got {describe(c)}")
        set_field(self, "cos_pitch_min", c)

    @classmethod
    def default_gains(cls, params: VehicleParams, pole_pos: float = 0.6, pole_att: float = 1.5,
                      **overrides) -> "EulerPIDController":
        """Gains by pole placement on the linearised, drag-free loop of each axis,
        ``m s^3 + kd s^2 + kp s + ki = m (s + a)^3``: ``kd = 3 a m``, ``kp = 3 a^2 m``,
        ``ki = a^3 m`` with ``m`` the diagonal of ``params.M`` (``a = pole_pos`` = 0.6 1/s)
        and of ``params.J`` (``a = pole_att`` = 1.5 1/s). On the BlueROV2 Heavy this gives
        kp_pos = (21.4, 22.3, 34.8) N/m, kd_pos = (35.7, 37.1, 57.9) N s/m, ki_pos =
        (4.3, 4.5, 7.0) N/(m s), kp_att = (3.0, 2.5, 4.0) N m/rad, kd_att = (2.0, 1.6, 2.7),
        ki_att = (1.5, 1.2, 2.0); it tracks well at 100 Hz (test_baselines)."""
        check_params("EulerPIDController", params)
        a, b = as_float("pole_pos", pole_pos, positive=True), as_float("pole_att", pole_att, positive=True)
        for name, pole in (("pole_pos", a), ("pole_att", b)):
            if not MIN_POLE <= pole <= MAX_POLE:  # a^3 m overflows for a = 1e308 and vanishes for 5e-324
                raise GainError(f"{name}: expected a pole in [{MIN_POLE:g}, {MAX_POLE:g}] 1/s, got {describe(pole)}")
        m, j = np.diag(params.M), np.diag(params.J)
        g = dict(kp_pos=3 * a * a * m, kd_pos=3 * a * m, ki_pos=a ** 3 * m,
                 kp_att=3 * b * b * j, kd_att=3 * b * j, ki_att=b ** 3 * j)
        g.update(overrides)
        return cls(params, **g)

    # -- errors ---------------------------------------------------------------------
    def errors(self, meas, ref: ReferenceSample) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
        """``(e_p, e_p', e_Theta, e_Theta', T(Theta))`` of the module docstring, for a
        measurement ``(p_n, R_nb, nu_b, omega_b)`` and a ReferenceSample."""
        return self._errors(measurement("EulerPIDController.errors", meas), reference("EulerPIDController.errors", ref))

    def _errors(self, meas, ref: ReferenceSample) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
        p_n, R_nb, nu_b, omega_b = meas
        th = euler_zyx(R_nb)
        th_r = euler_zyx(ref.R_nr)
        T = euler_rate_matrix(th, self.cos_pitch_min)
        T_r = euler_rate_matrix(th_r, self.cos_pitch_min)
        e_p = p_n - ref.p_n
        de_p = R_nb @ nu_b - ref.R_nr @ ref.nu_r0
        e_t = wrap_angle(th - th_r)
        de_t = T @ omega_b - T_r @ ref.omega_r
        return e_p, de_p, e_t, de_t, T

    # -- the Controller protocol ----------------------------------------------------
    def initial_state(self, t, meas, ref) -> NDArray:
        check_protocol_call("EulerPIDController.initial_state", t, meas, ref)
        return np.zeros(6)

    def demand(self, t, meas, ref: ReferenceSample, xi, compensation=None) -> tuple[NDArray, NDArray]:
        meas, ref, xi = check_protocol_call("EulerPIDController.demand", t, meas, ref, xi, 6)
        compensation = _compensation("EulerPIDController.demand", compensation)
        R_nb = meas[1]
        e_p, de_p, e_t, de_t, T = self._errors(meas, ref)
        z = np.clip(xi, -self.integral_limit, self.integral_limit)
        f_ff, t_ff = _body_feedforward(R_nb, ref, self.params)
        F_p = self.kp_pos @ e_p + self.kd_pos @ de_p + self.ki_pos @ z[:3]  # generalised force, NED
        F_t = self.kp_att @ e_t + self.kd_att @ de_t + self.ki_att @ z[3:]  # generalised torque, Euler
        f = f_ff - R_nb.T @ F_p  # J(eta)^T maps generalised forces to the body
        tq = t_ff - T.T @ F_t
        if compensation is not None:
            f, tq = f - compensation[0], tq - compensation[1]  # (25)-(26)
        return f, tq

    def derivative(self, t, meas, ref, xi) -> NDArray:
        meas, ref, xi = check_protocol_call("EulerPIDController.derivative", t, meas, ref, xi, 6)
        e_p, _, e_t, _, _ = self._errors(meas, ref)
        e = np.concatenate([e_p, e_t])
        xi = np.asarray(xi, dtype=float)
        winding = (np.abs(xi) >= self.integral_limit) & (np.sign(e) == np.sign(xi))
        return np.where(winding, 0.0, e)

    def rate_bound(self, plant, speed_scale: float = 1.0) -> float:
        """Fastest rate [1/s] of the PID loop linearised at level attitude (``T = I``),
        ``A e''' + Kd e'' + Kp e' + Ki e = 0`` per block, and of the plant's drag.

        Near pitch +-90 deg the attitude gains are multiplied by up to ``1/cos_pitch_min``
        (the singularity); this linearisation does not include that."""
        plant, speed_scale = check_rate_args("EulerPIDController.rate_bound", plant, speed_scale)
        return max(block_rate(plant.M_inv, self.ki_pos, self.kp_pos, self.kd_pos),
                   block_rate(plant.J_inv, self.ki_att, self.kp_att, self.kd_att),
                   drag_rate(plant, speed_scale))

    def describe(self) -> str:
        d = lambda A: np.round(np.diag(A), 6).tolist()  # noqa: E731
        return (
            f"Euler-angle PID (Fossen MIMO nonlinear PID, ZYX, NED) + model feed-forward, "
            f"kp_pos={d(self.kp_pos)}, kd_pos={d(self.kd_pos)}, ki_pos={d(self.ki_pos)}, "
            f"kp_att={d(self.kp_att)}, kd_att={d(self.kd_att)}, ki_att={d(self.ki_att)}, "
            f"integral_limit={self.integral_limit.tolist()}, "
            f"singular at pitch +-90 deg: 1/cos(pitch) guarded with cos_pitch_min={self.cos_pitch_min:g}"
        )
