"""The compiled controllers other than the corrected geometric law: its printed forms and
the rival laws of :mod:`auvtrack.control.baselines` (Euler-angle PID with its integral
state and anti-windup, quaternion PD with its propagated quaternions, sliding mode on the
SO(3) log surfaces with a boundary layer, open loop).

Each function mirrors its numpy reference term by term and in the same order of
operations (the reference is named in each docstring); the controller comes packed in
``G`` (:mod:`auvtrack.kernels.rival_packing`). The full loop (:mod:`auvtrack.kernels._loop`)
calls, per control period:

* :func:`controller_demand` where it would call ``geometric_control`` (``controller_kind(G)
  != 0``), with the errors (4) of the measurement;
* :func:`advance_controller_state` after the plant's ``n_sub`` RKMK4 steps: the controller
  state (``STATE_SLOTS`` floats, one array) integrated by the same RK4 stages as
  ``simulate()`` integrates it inside the augmented state. Its rate depends only on the
  state and on the measurement and reference **held** over the period
  (``Controller.derivative(t, meas, ref, xi)``), not on the plant's stages, so integrating
  it on its own gives the numbers of the coupled integration (RK4 acts entrywise);
* :func:`uncertified`: the rivals have no certificate, so V, V' and the dissipation are
  recorded NaN and nothing is dissipated (as the numpy Recorder does).

This module imports numba; import it only through :mod:`auvtrack.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._core import (add, cross, dexp_inv_so3, geometric_control, mat, mtm, mtv, mv, neg, nominal_wrench, scl,
                    sub, vec)
from .rival_packing import (BLOCK, FIRST_UNCERTIFIED, KIND_EULER_PID, KIND_PRINTED,
                            KIND_QUATERNION, KIND_SLIDING_MODE, PARAMS_SIZE, PRINTED_GAINS, PRINTED_MODEL, STATE_SLOTS)

_JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")
_DIVERGENCE_LIMIT = 1e6  # as sim.simulate: |state| beyond this ends the run


@njit(**_JIT)
def controller_kind(G):
    """The kind code of the packed controller (0: the corrected geometric law, ``G`` = its gains only)."""
    return G[BLOCK] if G.shape[0] > BLOCK else 0.0


@njit(**_JIT)
def uncertified(G):
    """Whether the controller has no Lyapunov certificate (the rival laws)."""
    return controller_kind(G) >= FIRST_UNCERTIFIED


# ---------------------------------------------------------------------------------
# SO(3) and quaternions: auvtrack.geometry.so3, control.baselines.quaternion
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def matrix_to_quat(R):
    """``so3.matrix_to_quat_wxyz``: Shepperd's method (largest pivot, first on ties),
    normalised, scalar part >= 0; a 4-tuple ``(w, x, y, z)``."""
    m00, m11, m22 = R[0], R[4], R[8]
    tr = m00 + m11 + m22
    piv = (1.0 + tr, 1.0 + 2.0 * m00 - tr, 1.0 + 2.0 * m11 - tr, 1.0 + 2.0 * m22 - tr)
    k = 0
    for i in range(1, 4):
        if piv[i] > piv[k]:
            k = i
    s21, s02, s10 = R[7] - R[5], R[2] - R[6], R[3] - R[1]
    a21, a02, a10 = R[7] + R[5], R[2] + R[6], R[3] + R[1]
    if k == 0:
        q = (piv[0], s21, s02, s10)
    elif k == 1:
        q = (s21, piv[1], a10, a02)
    elif k == 2:
        q = (s02, a10, piv[2], a21)
    else:
        q = (s10, a02, a21, piv[3])
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    q = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
    if q[0] < 0.0:
        return (-q[0], -q[1], -q[2], -q[3])
    return q


@njit(**_JIT)
def log_so3(R):
    """``so3.log_so3``: the rotation vector (angle in [0, pi]) through the quaternion."""
    q = matrix_to_quat(R)
    w = q[0]
    s = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if s < 1e-8:  # theta/s by its series 2/w (1 - s^2/3)
        f = 2.0 / w * (1.0 - s ** 2 / 3.0)
    else:
        f = 2.0 * math.atan2(s, w) / s
    return (f * q[1], f * q[2], f * q[3])


@njit(**_JIT)
def quat_mul(a, b):
    """``quaternion.quat_mul``: Hamilton product, scalar first."""
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


@njit(**_JIT)
def lift_quaternion(R, xc, i):
    """``quaternion.lift_quaternion``: the quaternion of ``R`` with the sign of ``xc[i:i+4]``."""
    q = matrix_to_quat(R)
    if q[0] * xc[i] + q[1] * xc[i + 1] + q[2] * xc[i + 2] + q[3] * xc[i + 3] < 0.0:
        return (-q[0], -q[1], -q[2], -q[3])
    return q


# ---------------------------------------------------------------------------------
# feed-forward: control.baselines.open_loop
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def restoring_wrench(R, P):
    """``plant.restoring_wrench``: ``(W - B) R^T e3`` and ``-B r_B x R^T e3`` (errata, eq. 2)."""
    g = (R[6], R[7], R[8])
    return scl(P[46] - P[47], g), scl(-P[47], cross(vec(P, 49), g))


@njit(**_JIT)
def reference_wrench(ref, P):
    """``open_loop.reference_wrench``: the inverse dynamics of eq. (2) along the reference,
    ``(M nu_r0' - f_nom, J Omega_r' - t_nom)`` at ``(R_r, nu_r0, Omega_r)``."""
    f_nom, t_nom = nominal_wrench(ref[1], ref[2], ref[3], P)
    return sub(mv(mat(P, 0), ref[4]), f_nom), sub(mv(mat(P, 9), ref[5]), t_nom)


@njit(**_JIT)
def body_feedforward(R, ref, P):
    """``open_loop.body_feedforward``: :func:`reference_wrench` without its restoring part,
    rotated into the vehicle's body by ``Q^T = R^T R_r``, plus the restoring cancellation at
    the measured attitude."""
    Qt = mtm(R, ref[1])
    f_ref, t_ref = reference_wrench(ref, P)
    f_rest_r, t_rest_r = restoring_wrench(ref[1], P)
    f_rest, t_rest = restoring_wrench(R, P)
    return sub(mv(Qt, add(f_ref, f_rest_r)), f_rest), sub(mv(Qt, add(t_ref, t_rest_r)), t_rest)


# ---------------------------------------------------------------------------------
# Euler-angle PID: control.baselines.euler_pid
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def euler_angles(R):
    """``euler_pid.euler_zyx``: ``(roll, pitch, yaw)`` by the textbook formulas."""
    return (math.atan2(R[7], R[8]), math.atan2(-R[6], math.hypot(R[7], R[8])), math.atan2(R[3], R[0]))


@njit(**_JIT)
def euler_rate_matrix(th, cos_min):
    """``euler_pid.euler_rate_matrix``: ``T(Theta)``, ``cos(pitch)`` guarded by ``cos_min``."""
    sr, cr = math.sin(th[0]), math.cos(th[0])
    sp, cp = math.sin(th[1]), math.cos(th[1])
    cp = math.copysign(max(abs(cp), cos_min), cp)
    tp = sp / cp
    return (1.0, sr * tp, cr * tp, 0.0, cr, -sr, 0.0, sr / cp, cr / cp)


@njit(**_JIT)
def wrap_angle(a):
    """``euler_pid.wrap_angle``: to [-pi, pi) (the remainder has the divisor's sign, as numpy's)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@njit(**_JIT)
def pid_errors(G, p, R, nu, om, ref):
    """``EulerPIDController.errors``: ``(e_p, e_p', e_Theta, e_Theta', T(Theta))``."""
    cmin = G[BLOCK + 62]
    th = euler_angles(R)
    th_r = euler_angles(ref[1])
    T = euler_rate_matrix(th, cmin)
    T_r = euler_rate_matrix(th_r, cmin)
    e_p = sub(p, ref[0])
    de_p = sub(mv(R, nu), mv(ref[1], ref[2]))
    e_t = (wrap_angle(th[0] - th_r[0]), wrap_angle(th[1] - th_r[1]), wrap_angle(th[2] - th_r[2]))
    de_t = sub(mv(T, om), mv(T_r, ref[3]))
    return e_p, de_p, e_t, de_t, T


@njit(**_JIT)
def _clip(a, lim):
    return min(max(a, -lim), lim)


@njit(**_JIT)
def pid_demand(G, xc, p, R, nu, om, ref, P):
    """``EulerPIDController.demand`` (without the compensation, subtracted by the loop):
    ``phi = phi_ff - R^T F_p``, ``tau = tau_ff - T^T F_t`` with the clamped integral."""
    o = BLOCK
    e_p, de_p, e_t, de_t, T = pid_errors(G, p, R, nu, om, ref)
    zp = (_clip(xc[0], G[o + 56]), _clip(xc[1], G[o + 57]), _clip(xc[2], G[o + 58]))
    zt = (_clip(xc[3], G[o + 59]), _clip(xc[4], G[o + 60]), _clip(xc[5], G[o + 61]))
    f_ff, t_ff = body_feedforward(R, ref, P)
    F_p = add(add(mv(mat(G, o + 2), e_p), mv(mat(G, o + 11), de_p)), mv(mat(G, o + 20), zp))  # NED
    F_t = add(add(mv(mat(G, o + 29), e_t), mv(mat(G, o + 38), de_t)), mv(mat(G, o + 47), zt))  # Euler
    return sub(f_ff, mtv(R, F_p)), sub(t_ff, mtv(T, F_t))  # J(eta)^T to the body


@njit(**_JIT)
def _sign(a):
    """``np.sign``: -1, 0, 1, NaN for NaN."""
    if a > 0.0:
        return 1.0
    if a < 0.0:
        return -1.0
    return a  # 0.0 or NaN


# ---------------------------------------------------------------------------------
# quaternion PD: control.baselines.quaternion
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def quaternion_demand(G, xc, p, R, nu, om, ref, P):
    """``QuaternionController.demand`` (without the compensation): PD on the body position
    and velocity errors, ``-sigma Kp eps_e - Kd w`` on the error quaternion of the lifted
    quaternions, plus :func:`body_feedforward`."""
    o = BLOCK
    R_r = ref[1]
    Qt = mtm(R, R_r)
    q = lift_quaternion(R, xc, 0)
    q_r = lift_quaternion(R_r, xc, 4)
    q_e = quat_mul((q_r[0], -q_r[1], -q_r[2], -q_r[3]), q)
    sigma = 1.0
    if G[o + 38] != 0.0 and not q_e[0] >= 0.0:
        sigma = -1.0
    x_b = mtv(R, sub(p, ref[0]))
    v_b = sub(nu, mv(Qt, ref[2]))
    w = sub(om, mv(Qt, ref[3]))
    f_ff, t_ff = body_feedforward(R, ref, P)
    f = sub(sub(f_ff, mv(mat(G, o + 2), x_b)), mv(mat(G, o + 11), v_b))
    tq = sub(sub(t_ff, scl(sigma, mv(mat(G, o + 20), (q_e[1], q_e[2], q_e[3])))), mv(mat(G, o + 29), w))
    return f, tq


# ---------------------------------------------------------------------------------
# sliding mode: control.baselines.sliding_mode
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def _switch(y, tanh):
    return math.tanh(y) if tanh else min(max(y, -1.0), 1.0)


@njit(**_JIT)
def sliding_mode_demand(G, x, Q, v, w, nu_r, dnu_r, R, nu, om, ref, P):
    """``SlidingModeController.demand`` (without the compensation): the equivalent control
    of eq. (2) on the surfaces ``s_p = v + Lambda_p Q^T x``, ``s_a = w + Lambda_a log Q``
    plus ``-K sw(s / phi)``, ``sw`` = sat or tanh."""
    o = BLOCK
    Lp, La = mat(G, o + 2), mat(G, o + 11)
    tanh = G[o + 32] != 0.0
    u = log_so3(Q)
    x_b = mtv(Q, x)
    s_p = add(v, mv(Lp, x_b))
    s_a = add(w, mv(La, u))
    a = mtv(Q, nu_r)
    om_r_b = mtv(Q, ref[3])
    f_nom, t_nom = nominal_wrench(R, nu, om, P)  # modelled RHS of (2)
    sw_p = (G[o + 20] * _switch(s_p[0] / G[o + 26], tanh), G[o + 21] * _switch(s_p[1] / G[o + 27], tanh),
            G[o + 22] * _switch(s_p[2] / G[o + 28], tanh))
    sw_a = (G[o + 23] * _switch(s_a[0] / G[o + 29], tanh), G[o + 24] * _switch(s_a[1] / G[o + 30], tanh),
            G[o + 25] * _switch(s_a[2] / G[o + 31], tanh))
    acc_p = sub(sub(mtv(Q, dnu_r), cross(w, a)), mv(Lp, sub(v, cross(w, x_b))))
    acc_a = sub(sub(mtv(Q, ref[5]), cross(w, om_r_b)), mv(La, dexp_inv_so3(neg(u), w)))
    f = sub(sub(mv(mat(P, 0), acc_p), f_nom), sw_p)
    tq = sub(sub(mv(mat(P, 9), acc_a), t_nom), sw_a)
    return f, tq


# ---------------------------------------------------------------------------------
# the loop's entry points
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def controller_demand(G, xc, x, Q, v, w, nu_r, dnu_r, p, R, nu, om, ref, P):
    """The demanded body wrench of the packed controller ``G`` (kind != 0) from the
    measurement ``(p, R, nu, om)``, its errors (4) ``(x, Q, v, w, nu_r, dnu_r)``, the
    reference sample, the controller state ``xc`` and the controller's model ``P``; the loop
    subtracts the compensation (25)-(26) afterwards, as every law's ``demand`` does."""
    kind = controller_kind(G)
    if kind == KIND_PRINTED:  # GeometricController(printed=...): (8)-(9) with the printed terms
        dn = ref[4] if G[BLOCK + 4] != 0.0 else dnu_r  # printed (8): nu_r0' instead of the full nu_r'
        return geometric_control(x, Q, v, w, nu_r, dn, R, nu, om, ref,
                                 G[BLOCK + PRINTED_MODEL:BLOCK + PRINTED_MODEL + PARAMS_SIZE],
                                 G[BLOCK + PRINTED_GAINS:BLOCK + PRINTED_MODEL])
    if kind == KIND_EULER_PID:
        return pid_demand(G, xc, p, R, nu, om, ref, P)
    if kind == KIND_QUATERNION:
        return quaternion_demand(G, xc, p, R, nu, om, ref, P)
    if kind == KIND_SLIDING_MODE:
        return sliding_mode_demand(G, x, Q, v, w, nu_r, dnu_r, R, nu, om, ref, P)
    return reference_wrench(ref, P)  # KIND_OPEN_LOOP


@njit(**_JIT)
def controller_initial_state(G, R, ref):
    """``controller.initial_state(0, initial, ref(0))`` in an array of ``STATE_SLOTS``:
    zeros (the PID integral), or the quaternions of the vehicle and of the reference with
    scalar part >= 0 (the quaternion law)."""
    xc = np.zeros(STATE_SLOTS)
    if controller_kind(G) == KIND_QUATERNION:
        q, q_r = matrix_to_quat(R), matrix_to_quat(ref[1])
        for i in range(4):
            xc[i] = q[i]
            xc[4 + i] = q_r[i]
    return xc


@njit(**_JIT)
def _rates(G, kind, y, out, e, om, om_r):
    """``controller.derivative(t, meas, ref, y)`` into ``out`` with the measurement and the
    reference held: ``e`` the PID's errors ``(e_p, e_Theta)``, ``om`` the measured and
    ``om_r`` the reference angular velocity (quaternion propagation)."""
    if kind == KIND_EULER_PID:  # conditional integration: a component at its limit, pushed further, stops
        for i in range(6):
            wind = abs(y[i]) >= G[BLOCK + 56 + i] and _sign(e[i]) == _sign(y[i])
            out[i] = 0.0 if wind else e[i]
    else:  # q' = q (x) (0, Omega)/2 + k (1 - |q|^2) q for the vehicle and the reference
        _propagate(G[BLOCK + 39], y, out, 0, om)
        _propagate(G[BLOCK + 39], y, out, 4, om_r)


@njit(**_JIT)
def _propagate(k, y, out, j, w):
    """``QuaternionController.derivative`` for the quaternion ``y[j:j+4]`` and rate ``w``."""
    q = (y[j], y[j + 1], y[j + 2], y[j + 3])
    m = quat_mul(q, (0.0, w[0], w[1], w[2]))
    c = k * (1.0 - (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]))
    for i in range(4):
        out[j + i] = 0.5 * m[i] + c * q[i]


@njit(**_JIT)
def advance_controller_state(G, xc, h, n_sub, p, R, nu, om, ref):
    """The controller state over one control period: ``n_sub`` RK4 steps of ``h`` as
    ``lie_rk4.rkmk4_step`` takes them (stages ``y + (h/2) k1``, ``y + (h/2) k2``,
    ``y + h k3``; ``y + (h/6)(k1 + 2 k2 + 2 k3 + k4)``) with the measurement
    ``(p, R, nu, om)`` and the reference held. No-op for stateless controllers."""
    kind = controller_kind(G)
    if kind != KIND_EULER_PID and kind != KIND_QUATERNION:
        return
    n = int(G[BLOCK + 1])
    e = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if kind == KIND_EULER_PID:
        e_p, _, e_t, _, _ = pid_errors(G, p, R, nu, om, ref)
        e = (e_p[0], e_p[1], e_p[2], e_t[0], e_t[1], e_t[2])
    om_r = ref[3]
    K = np.empty((5, STATE_SLOTS))  # k1..k4 and the stage state
    hh = 0.5 * h
    h6 = h / 6.0
    y = K[4]
    for _ in range(n_sub):
        _rates(G, kind, xc, K[0], e, om, om_r)
        for i in range(n):
            y[i] = xc[i] + hh * K[0, i]
        _rates(G, kind, y, K[1], e, om, om_r)
        for i in range(n):
            y[i] = xc[i] + hh * K[1, i]
        _rates(G, kind, y, K[2], e, om, om_r)
        for i in range(n):
            y[i] = xc[i] + h * K[2, i]
        _rates(G, kind, y, K[3], e, om, om_r)
        for i in range(n):
            xc[i] = xc[i] + h6 * (K[0, i] + 2.0 * K[1, i] + 2.0 * K[2, i] + K[3, i])


@njit(**_JIT)
def controller_state_ok(xc):
    """Finite and within the divergence limit (``simulate`` checks the whole state ``z``)."""
    for i in range(xc.shape[0]):
        if not math.isfinite(xc[i]) or abs(xc[i]) > _DIVERGENCE_LIMIT:
            return False
    return True


__all__ = ["controller_kind", "uncertified", "controller_demand", "controller_initial_state",
           "advance_controller_state", "controller_state_ok", "matrix_to_quat", "log_so3", "euler_angles",
           "body_feedforward", "reference_wrench"]
