"""Compiled scalar kernels (numba): SO(3), errors (4), plant (1)-(2), law (8)-(9), V (12).

Every 3-vector is a 3-tuple of float64 and every 3x3 matrix a row-major 9-tuple, so the
hot paths allocate nothing and LLVM keeps them in registers. Each kernel mirrors its
numpy reference term by term and in the same order of operations (the reference is named
in each docstring); model constants come from the flat arrays of
:mod:`auvtrack.kernels.packing`. ``fastmath`` is off: no reassociation, no FMA contraction,
so the kernels agree with numpy to rounding and the batched driver reproduces the single
run bit for bit.

This module imports numba; import it only through :mod:`auvtrack.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .packing import P_DIAGONAL, REF_ROW

_JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")

_SMALL_ANGLE_SQ = 1e-6  # as auvtrack.geometry.so3 (exp): below it the Taylor series
_SMALL_DEXP_SQ = 1e-4  # as auvtrack.geometry.so3.dexp_inv_so3 (and the SE(3) C coefficient)
# exp_so3 and dexp_inv_so3 here use longer series up to theta^2 = 1e-2 (theta <= 0.1 rad: a
# step of 10 ms at 10 rad/s), so that the integrator's stages call no sin/tan: the terms
# left out are below 2e-22 relative, the reference's closed forms are as accurate (a few ulp)
_SERIES_SQ = 1e-2


# ---------------------------------------------------------------------------------
# small linear algebra on tuples
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def vec(a, i):
    """The 3-tuple ``a[i:i+3]``."""
    return (a[i], a[i + 1], a[i + 2])


@njit(**_JIT)
def mat(a, i):
    """The row-major 9-tuple ``a[i:i+9]``."""
    return (a[i], a[i + 1], a[i + 2], a[i + 3], a[i + 4], a[i + 5], a[i + 6], a[i + 7], a[i + 8])


@njit(**_JIT)
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**_JIT)
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**_JIT)
def scl(s, a):
    return (s * a[0], s * a[1], s * a[2])


@njit(**_JIT)
def neg(a):
    return (-a[0], -a[1], -a[2])


@njit(**_JIT)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**_JIT)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_JIT)
def mv(M, v):
    """``M @ v``."""
    return (M[0] * v[0] + M[1] * v[1] + M[2] * v[2],
            M[3] * v[0] + M[4] * v[1] + M[5] * v[2],
            M[6] * v[0] + M[7] * v[1] + M[8] * v[2])


@njit(**_JIT)
def pmv(P, i, v):
    """``A @ v`` for the model matrix ``A = P[i:i+9]`` (M 0, J 9, M^-1 18, J^-1 27, M_A 36)
    of a packed model ``P``: three products when the model's matrices are diagonal
    (``P[P_DIAGONAL]``), else :func:`mv`. For finite ``v`` the same numbers up to the sign
    of a zero: the dense product only adds the exact zeros ``0 * v_j`` (an infinite
    component gives NaN there, not here; the loop stops at such a state either way)."""
    if P[P_DIAGONAL] != 0.0:
        return (P[i] * v[0], P[i + 4] * v[1], P[i + 8] * v[2])
    return mv((P[i], P[i + 1], P[i + 2], P[i + 3], P[i + 4], P[i + 5], P[i + 6], P[i + 7], P[i + 8]), v)


@njit(**_JIT)
def mtv(M, v):
    """``M.T @ v``."""
    return (M[0] * v[0] + M[3] * v[1] + M[6] * v[2],
            M[1] * v[0] + M[4] * v[1] + M[7] * v[2],
            M[2] * v[0] + M[5] * v[1] + M[8] * v[2])


@njit(**_JIT)
def mm(A, B):
    """``A @ B``."""
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6], A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6], A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6], A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@njit(**_JIT)
def mtm(A, B):
    """``A.T @ B``."""
    return (A[0] * B[0] + A[3] * B[3] + A[6] * B[6], A[0] * B[1] + A[3] * B[4] + A[6] * B[7],
            A[0] * B[2] + A[3] * B[5] + A[6] * B[8],
            A[1] * B[0] + A[4] * B[3] + A[7] * B[6], A[1] * B[1] + A[4] * B[4] + A[7] * B[7],
            A[1] * B[2] + A[4] * B[5] + A[7] * B[8],
            A[2] * B[0] + A[5] * B[3] + A[8] * B[6], A[2] * B[1] + A[5] * B[4] + A[8] * B[7],
            A[2] * B[2] + A[5] * B[5] + A[8] * B[8])


@njit(**_JIT)
def quad(v, M, w):
    """``v @ M @ w``."""
    return dot(v, mv(M, w))


# ---------------------------------------------------------------------------------
# SO(3): auvtrack.geometry.so3
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def exp_so3(w):
    """Rodrigues' formula ``I + A W + B W^2``, ``A = sin(t)/t``, ``B = (1 - cos t)/t^2``, as
    ``so3._exp_so3_single``; below ``t^2 = 1e-2`` the Taylor series of A and B to ``t^10``
    (``sum (-1)^k t^2k / (2k+1)!`` and ``/ (2k+2)!``; the first term left out is below
    ``t^12/13! < 2e-22``) instead of the reference's three terms below 1e-6 and sin above:
    equal to rounding (tested to 1e-15), and no sin call in the integrator's stages."""
    x, y, z = w[0], w[1], w[2]
    t2 = x * x + y * y + z * z
    if t2 < _SERIES_SQ:
        A = 1.0 + t2 * (-1.0 / 6.0 + t2 * (1.0 / 120.0 + t2 * (-1.0 / 5040.0 + t2 * (1.0 / 362880.0
                                                                                  + t2 * (-1.0 / 39916800.0)))))
        B = 0.5 + t2 * (-1.0 / 24.0 + t2 * (1.0 / 720.0 + t2 * (-1.0 / 40320.0 + t2 * (1.0 / 3628800.0
                                                                                  + t2 * (-1.0 / 479001600.0)))))
    else:
        t = math.sqrt(t2)
        A = math.sin(t) / t
        sh = math.sin(0.5 * t)
        B = 2.0 * (sh * sh) / t2
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    return (1.0 - B * (yy + zz), B * xy - A * z, B * xz + A * y,
            B * xy + A * z, 1.0 - B * (xx + zz), B * yz - A * x,
            B * xz - A * y, B * yz + A * x, 1.0 - B * (xx + yy))


@njit(**_JIT)
def dexp_inv_so3(u, w):
    """``dexp_u^{-1}(w) = w - u x w / 2 + c(|u|) u x (u x w)``, as ``so3.dexp_inv_so3``;
    ``c(t) = (1 - (t/2) cot(t/2))/t^2 = sum_k (-1)^(k+1) B_2k t^(2k-2) / (2k)!`` (Bernoulli
    numbers ``B_2k``) by its series to ``t^10`` below ``t^2 = 1e-2`` (first term left out
    ``< 2e-22`` relative; the closed form loses ~1e-16/t^2 there to cancellation), the closed
    form above. RKMK4 calls it with ``-u`` (body velocities)."""
    t2s = dot(u, u)
    if t2s < _SERIES_SQ:
        cs = 1.0 / 12.0 + t2s * (1.0 / 720.0 + t2s * (1.0 / 30240.0 + t2s * (1.0 / 1209600.0 + t2s * (
            1.0 / 47900160.0 + t2s * (691.0 / 1307674368000.0)))))
    else:
        hs = 0.5 * math.sqrt(t2s)
        cs = (1.0 - hs / math.tan(hs)) / t2s
    uxw = cross(u, w)
    uuxw = cross(u, uxw)
    return (w[0] - 0.5 * uxw[0] + cs * uuxw[0], w[1] - 0.5 * uxw[1] + cs * uuxw[1],
            w[2] - 0.5 * uxw[2] + cs * uuxw[2])


@njit(**_JIT)
def rotation_angle(Q):
    """Angle of ``Q`` in [0, pi]: ``atan2(|vee(Q - Q^T)|/2, (tr Q - 1)/2)`` (accurate near 0 and pi)."""
    a = Q[7] - Q[5]
    b = Q[2] - Q[6]
    c = Q[3] - Q[1]
    s = 0.5 * math.sqrt(a * a + b * b + c * c)
    co = 0.5 * (Q[0] + Q[4] + Q[8] - 1.0)
    return math.atan2(s, co)


@njit(**_JIT)
def euler_zyx(phi, th, psi):
    """``Rz(psi) Ry(th) Rx(phi)`` (so3.euler_zyx_to_matrix)."""
    return _euler_zyx_sc(math.sin(phi), math.cos(phi), math.sin(th), math.cos(th), math.sin(psi), math.cos(psi))


@njit(**_JIT)
def _euler_zyx_sc(sf, cf, st, ct, sp, cp):
    return (cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf,
            sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf,
            -st, ct * sf, ct * cf)


# ---------------------------------------------------------------------------------
# references: auvtrack.trajectories (station, constant_twist, curves)
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def _sinusoid(A, i, t):
    amp, freq, phase, offset, rate = A[i], A[i + 1], A[i + 2], A[i + 3], A[i + 4]
    om = 2.0 * math.pi * freq
    a = om * t + phase
    s, c = math.sin(a), math.cos(a)
    return offset + rate * t + amp * s, rate + amp * om * c, -amp * (om * om) * s


@njit(**_JIT)
def reference(t, A):
    """``(p_n, R_nr, nu_r0, omega_r, dnu_r0, domega_r)`` of the packed reference at ``t``."""
    kind = int(A[0])
    z3 = (0.0, 0.0, 0.0)
    if kind == 0:  # StationKeeping: zeta_r = 0
        return vec(A, 1), mat(A, 4), z3, z3, z3, z3
    if kind == 1:  # ConstantTwist: g_r(t) = g_r(0) exp_se3(t omega_r, t nu_r0), eq. (3)
        R0 = mat(A, 4)
        nu0 = vec(A, 13)
        om0 = vec(A, 16)
        w = scl(t, om0)
        v = scl(t, nu0)
        x, y, z = w[0], w[1], w[2]
        t2 = x * x + y * y + z * z
        if t2 < _SMALL_ANGLE_SQ:
            B = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
        else:
            th = math.sqrt(t2)
            sh = math.sin(0.5 * th)
            B = 2.0 * (sh * sh) / t2
        if t2 < _SMALL_DEXP_SQ:
            C = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0
        else:
            th = math.sqrt(t2)
            C = (th - math.sin(th)) / (th * t2)
        # V = I + B W + C W^2, W^2 = w w^T - |w|^2 I
        W2 = (-(y * y + z * z), x * y, x * z, x * y, -(x * x + z * z), y * z, x * z, y * z, -(x * x + y * y))
        Vm = (1.0 + C * W2[0], -B * z + C * W2[1], B * y + C * W2[2],
              B * z + C * W2[3], 1.0 + C * W2[4], -B * x + C * W2[5],
              -B * y + C * W2[6], B * x + C * W2[7], 1.0 + C * W2[8])
        dp = mv(Vm, v)
        R = mm(R0, exp_so3(w))
        p = add(vec(A, 1), mv(R0, dp))
        return p, R, nu0, om0, z3, z3
    # CurveTrajectory: position curve + ZYX Euler attitude (curves.py)
    curve = int(A[1])
    if curve == 0:  # Helix
        r, w, climb = A[2], A[3], A[4]
        a = w * t + A[8]
        c, s = math.cos(a), math.sin(a)
        w2 = w * w
        w3 = w2 * w
        p = (A[5] + r * c, A[6] + r * s, A[7] + climb * t)
        dp = (-r * w * s, r * w * c, climb)
        ddp = (-r * w2 * c, -r * w2 * s, 0.0)
        dddp = (r * w3 * s, -r * w3 * c, 0.0)
    else:  # FigureEight
        Ax, Bh, D, w = A[2], 0.5 * A[3], A[8], A[4]
        a = w * t
        s1, c1, s2, c2 = math.sin(a), math.cos(a), math.sin(2.0 * a), math.cos(2.0 * a)
        w2 = w * w
        w3 = w2 * w
        p = (A[5] + Ax * s1, A[6] + Bh * s2, A[7] + D * s1)
        dp = (Ax * w * c1, 2.0 * Bh * w * c2, D * w * c1)
        ddp = (-Ax * w2 * s1, -4.0 * Bh * w2 * s2, -D * w2 * s1)
        dddp = (-Ax * w3 * c1, -8.0 * Bh * w3 * c2, -D * w3 * c1)
    phi, dphi, ddphi = _sinusoid(A, 10, t)
    th, dth, ddth = _sinusoid(A, 15, t)
    if A[20] != 0.0:
        psi, dpsi, ddpsi = _sinusoid(A, 21, t)
        sp, cp = math.sin(psi), math.cos(psi)
    else:  # tangent yaw psi = atan2(y', x') + yaw_offset, its sine and cosine without atan2:
        dx, dy = dp[0], dp[1]  # (dx, dy)/h and the offset's (A[27], A[28]) by the angle sum
        h2 = dx * dx + dy * dy
        cc = dx * ddp[1] - dy * ddp[0]
        dc = dx * dddp[1] - dy * dddp[0]
        dh2 = 2.0 * (dx * ddp[0] + dy * ddp[1])
        h = math.sqrt(h2)
        ca, sa = (dx / h, dy / h) if h > 0.0 else (1.0, 0.0)  # atan2(0, 0) = 0
        sp, cp = sa * A[27] + ca * A[28], ca * A[27] - sa * A[28]
        dpsi = cc / h2
        ddpsi = (dc * h2 - cc * dh2) / (h2 * h2)
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(th), math.cos(th)
    R = _euler_zyx_sc(sf, cf, st, ct, sp, cp)
    E = (1.0, 0.0, -st, 0.0, cf, sf * ct, 0.0, -sf, cf * ct)
    dE = (0.0, 0.0, -ct * dth,
          0.0, -sf * dphi, cf * ct * dphi - sf * st * dth,
          0.0, -cf * dphi, -sf * ct * dphi - cf * st * dth)
    deta = (dphi, dth, dpsi)
    ddeta = (ddphi, ddth, ddpsi)
    omega = mv(E, deta)  # eq. (3), ZYX Euler-rate map
    domega = add(mv(dE, deta), mv(E, ddeta))
    nu = mtv(R, dp)  # p' = R nu_r0
    dnu = sub(mtv(R, ddp), cross(omega, nu))
    return p, R, nu, omega, dnu, domega


# ---------------------------------------------------------------------------------
# tracking errors (4): auvtrack.control.errors.tracking_errors
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def tracking_errors(p, R, nu, om, ref):
    """``(x, Q, v, w, nu_r, dnu_r)`` of eq. (4) with the errata's ``nu_r`` and ``nu_r'``."""
    p_r, R_r, nu_r0, om_r, dnu_r0, dom_r = ref
    x = mtv(R_r, sub(p, p_r))
    Q = mtm(R_r, R)
    nu_r = add(nu_r0, cross(om_r, x))
    v = sub(nu, mtv(Q, nu_r))
    w = sub(om, mtv(Q, om_r))
    dnu_r = add(add(dnu_r0, cross(dom_r, x)), cross(om_r, mv(Q, v)))
    return x, Q, v, w, nu_r, dnu_r


# ---------------------------------------------------------------------------------
# plant (1)-(2), errata: auvtrack.models.plant
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def drag_force(nu, P):
    """``-(d_lin + d_quad |nu|) * nu`` (plant.drag_force)."""
    return (-(P[52] + P[58] * abs(nu[0])) * nu[0], -(P[53] + P[59] * abs(nu[1])) * nu[1],
            -(P[54] + P[60] * abs(nu[2])) * nu[2])


@njit(**_JIT)
def drag_moment(om, P):
    """``-(d_lin + d_quad |Omega|) * Omega`` (plant.drag_moment)."""
    return (-(P[55] + P[61] * abs(om[0])) * om[0], -(P[56] + P[62] * abs(om[1])) * om[1],
            -(P[57] + P[63] * abs(om[2])) * om[2])


@njit(inline="always", **_JIT)
def body_accelerations_current(R, nu, om, f_b, t_b, P, mode, vc, ac):
    """``(nu', Omega')`` of eq. (2) (errata) for the applied body wrench, as
    ``plant.body_accelerations``: ``mode`` 0 still water, 1 steady current ``vc`` (NED,
    ``a_c = 0``; hydrodynamic terms on ``nu_rel = nu - R^T v_c``), 2 current ``vc`` with
    rate ``ac`` (added-mass reaction and Froude-Krylov)."""
    g_b = (R[6], R[7], R[8])
    f_rest = scl(P[46] - P[47], g_b)
    t_rest = scl(-P[47], cross(vec(P, 49), g_b))
    if mode == 0:
        Mnu = pmv(P, 0, nu)
        f = add(add(cross(Mnu, om), drag_force(nu, P)), f_rest)
        t = add(add(add(cross(pmv(P, 9, om), om), cross(Mnu, nu)), drag_moment(om, P)), t_rest)
        return pmv(P, 18, add(f, f_b)), pmv(P, 27, add(t, t_b))
    nu_c = mtv(R, vc)
    nu_rel = sub(nu, nu_c)
    if mode == 1:
        dnu_c = neg(cross(om, nu_c))
    else:
        dnu_c = sub(mtv(R, ac), cross(om, nu_c))
    MAnu_rel = pmv(P, 36, nu_rel)
    f = add(add(add(add(cross(add(scl(P[45], nu), MAnu_rel), om), drag_force(nu_rel, P)), f_rest), f_b),
            pmv(P, 36, dnu_c))
    if mode == 2:
        f = add(f, scl(P[48], mtv(R, ac)))  # Froude-Krylov
    t = add(add(add(add(cross(pmv(P, 9, om), om), cross(MAnu_rel, nu_rel)), drag_moment(om, P)), t_rest), t_b)
    return pmv(P, 18, f), pmv(P, 27, t)


@njit(**_JIT)
def body_accelerations(R, nu, om, f_b, t_b, P, has_current, vc):
    """:func:`body_accelerations_current` with no current or a steady one ``vc`` (``a_c = 0``)."""
    return body_accelerations_current(R, nu, om, f_b, t_b, P, 1 if has_current else 0, vc, (0.0, 0.0, 0.0))


@njit(inline="always", **_JIT)
def nominal_wrench(R, nu, om, P):
    """``plant.nominal_wrench``: the modelled part of (2) without control and disturbance."""
    g_b = (R[6], R[7], R[8])
    f_rest = scl(P[46] - P[47], g_b)
    t_rest = scl(-P[47], cross(vec(P, 49), g_b))
    Mnu = pmv(P, 0, nu)
    f = add(add(cross(Mnu, om), drag_force(nu, P)), f_rest)
    t = add(add(add(cross(pmv(P, 9, om), om), cross(Mnu, nu)), drag_moment(om, P)), t_rest)
    return f, t


# ---------------------------------------------------------------------------------
# the law (8)-(9) and V (12): auvtrack.control.geometric / lyapunov
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def attitude_potential_argument(Q, G):
    """``s = tr(K - KQ) = sum k_i (1 - Q_ii)``."""
    return G[0] * (1.0 - Q[0]) + G[1] * (1.0 - Q[4]) + G[2] * (1.0 - Q[8])


@njit(**_JIT)
def shaping_phi(s, G):
    """``Phi(s)``: ``s`` (linear) or ``a log(1 + s/a)`` (log)."""
    if G[30] == 0.0:
        return s
    return G[31] * math.log1p(s / G[31])


@njit(**_JIT)
def shaping_dphi(s, G):
    """``Phi'(s)``: 1 (linear) or ``1/(1 + s/a)`` (log)."""
    if G[30] == 0.0:
        return 1.0
    return 1.0 / (1.0 + s / G[31])


@njit(**_JIT)
def morse_gradient(Q, G):
    """``S(Q) = sum_i k_i e_i x (Q^T e_i)`` (7)."""
    k1, k2, k3 = G[0], G[1], G[2]
    return (k2 * Q[5] - k3 * Q[7], k3 * Q[6] - k1 * Q[2], k1 * Q[1] - k2 * Q[3])


@njit(**_JIT)
def geometric_control(x, Q, v, w, nu_r, dnu_r, R, nu, om, ref, P, G):
    """``(phi_c, tau_c)`` of eq. (8)-(9) (errata) with the controller's model ``P``."""
    om_r, dom_r = ref[3], ref[5]
    g_b = (R[6], R[7], R[8])
    a = mtv(Q, om_r)
    b = mtv(Q, nu_r)
    phi = add(neg(mv(mat(G, 3), v)), pmv(P, 0, mtv(Q, dnu_r)))
    phi = add(phi, cross(a, pmv(P, 0, nu)))
    phi = sub(phi, drag_force(nu, P))
    phi = sub(phi, scl(P[46] - P[47], g_b))
    phi = sub(phi, mtv(Q, potential_gradient(x, G)))  # (8): Q^T N x, or Q^T grad U(x)
    s = attitude_potential_argument(Q, G)
    tau = add(neg(mv(mat(G, 12), w)), pmv(P, 9, mtv(Q, dom_r)))
    tau = add(tau, cross(a, pmv(P, 9, a)))
    tau = add(tau, cross(b, pmv(P, 0, b)))
    tau = sub(tau, drag_moment(om, P))
    tau = add(tau, scl(P[47], cross(vec(P, 49), g_b)))
    tau = add(tau, scl(shaping_dphi(s, G), morse_gradient(Q, G)))  # (9)
    return phi, tau


@njit(**_JIT)
def potential_gradient(x, G):
    """``grad U(x)``: ``N x`` (quadratic, the paper's) or ``N x / sqrt(1 + x'N x/s^2)``
    (control.gains.SaturatedPotential, ``G[32] = 1``, ``s = G[33]``)."""
    Nx = mv(mat(G, 21), x)
    if G[32] == 0.0:
        return Nx
    r = math.sqrt(1.0 + dot(x, Nx) / (G[33] * G[33]))
    return (Nx[0] / r, Nx[1] / r, Nx[2] / r)


@njit(**_JIT)
def potential_value(x, G):
    """``U(x)``: ``x'N x/2`` or ``q / (1 + sqrt(1 + q/s^2))``, ``q = x'N x`` (SaturatedPotential.value)."""
    q = quad(x, mat(G, 21), x)
    if G[32] == 0.0:
        return 0.5 * q
    return q / (1.0 + math.sqrt(1.0 + q / (G[33] * G[33])))


@njit(**_JIT)
def lyapunov_function(x, Q, v, w, P, G):
    """V of eq. (12) with the controller's M, J (and the gains' position potential U)."""
    s = attitude_potential_argument(Q, G)
    return (0.5 * quad(v, mat(P, 0), v) + potential_value(x, G) + 0.5 * quad(w, mat(P, 9), w)
            + shaping_phi(s, G))


@njit(**_JIT)
def dissipation_rate(v, w, G):
    """``v'L_nu v + w'L_Om w`` (Theorem 1: V' = -dissipation)."""
    return quad(v, mat(G, 3), v) + quad(w, mat(G, 12), w)


@njit(**_JIT)
def controller_output(t, p, R, nu, om, Pc, G, Ref):
    """Reference sample, errors, law, V and dissipation at one control instant."""
    return controller_output_ref(p, R, nu, om, reference(t, Ref), Pc, G)


@njit(**_JIT)
def controller_output_ref(p, R, nu, om, ref, Pc, G):
    """Errors, law, V and dissipation for a given reference sample."""
    x, Q, v, w, nu_r, dnu_r = tracking_errors(p, R, nu, om, ref)
    f, tq = geometric_control(x, Q, v, w, nu_r, dnu_r, R, nu, om, ref, Pc, G)
    V = lyapunov_function(x, Q, v, w, Pc, G)
    diss = dissipation_rate(v, w, G)
    return f, tq, x, Q, v, w, V, diss


# ---------------------------------------------------------------------------------
# RKMK4 on SO(3) x R^n with a held wrench: auvtrack.integrators.lie_rk4.rkmk4_step
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def rkmk4_step_zoh(R, p, nu, om, h, f_b, t_b, P, has_current, vc):
    """One RKMK4 step of the plant with the wrench ``(f_b, t_b)`` held.

    Same stages as ``rkmk4_step``: ``u`` solves ``u' = dexp^{-1}_{-u}(omega)`` by RK4;
    ``R_{k+1} = R exp(u)``; the Euclidean part ``z = (p, nu, Omega)`` uses the same stages.
    """
    # stage 1
    dn1, do1 = body_accelerations(R, nu, om, f_b, t_b, P, has_current, vc)
    dp1 = mv(R, nu)
    U1 = scl(h, om)
    u = scl(0.5, U1)
    hh = 0.5 * h
    # stage 2
    R2 = mm(R, exp_so3(u))
    p2, nu2, om2 = add(p, scl(hh, dp1)), add(nu, scl(hh, dn1)), add(om, scl(hh, do1))
    dn2, do2 = body_accelerations(R2, nu2, om2, f_b, t_b, P, has_current, vc)
    dp2 = mv(R2, nu2)
    U2 = scl(h, dexp_inv_so3(neg(u), om2))
    u = scl(0.5, U2)
    # stage 3
    R3 = mm(R, exp_so3(u))
    p3, nu3, om3 = add(p, scl(hh, dp2)), add(nu, scl(hh, dn2)), add(om, scl(hh, do2))
    dn3, do3 = body_accelerations(R3, nu3, om3, f_b, t_b, P, has_current, vc)
    dp3 = mv(R3, nu3)
    U3 = scl(h, dexp_inv_so3(neg(u), om3))
    # stage 4
    R4 = mm(R, exp_so3(U3))
    p4, nu4, om4 = add(p, scl(h, dp3)), add(nu, scl(h, dn3)), add(om, scl(h, do3))
    dn4, do4 = body_accelerations(R4, nu4, om4, f_b, t_b, P, has_current, vc)
    dp4 = mv(R4, nu4)
    U4 = scl(h, dexp_inv_so3(neg(U3), om4))
    uu = ((U1[0] + 2.0 * U2[0] + 2.0 * U3[0] + U4[0]) / 6.0, (U1[1] + 2.0 * U2[1] + 2.0 * U3[1] + U4[1]) / 6.0,
          (U1[2] + 2.0 * U2[2] + 2.0 * U3[2] + U4[2]) / 6.0)
    h6 = h / 6.0
    Rn = mm(R, exp_so3(uu))
    pn = _rk_comb(p, h6, dp1, dp2, dp3, dp4)
    nun = _rk_comb(nu, h6, dn1, dn2, dn3, dn4)
    omn = _rk_comb(om, h6, do1, do2, do3, do4)
    return Rn, pn, nun, omn


@njit(**_JIT)
def _rk_comb(z, h6, k1, k2, k3, k4):
    return (z[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            z[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            z[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]))


# ---------------------------------------------------------------------------------
# the reference at every control instant (shared by a batch's vehicles)
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def reference_table(Ref, period, n_periods):
    """The reference at every control instant ``k T``, one row of :data:`REF_ROW` each
    (the batch shares it between vehicles; the values are those of :func:`reference`)."""
    out = np.empty((n_periods + 1, REF_ROW))
    for k in range(n_periods + 1):
        ref = reference(k * period, Ref)
        row = out[k]
        for i in range(3):
            row[i] = ref[0][i]
            row[12 + i] = ref[2][i]
            row[15 + i] = ref[3][i]
            row[18 + i] = ref[4][i]
            row[21 + i] = ref[5][i]
        for i in range(9):
            row[3 + i] = ref[1][i]
    return out


@njit(**_JIT)
def _table_ref(T, k):
    """Row ``k`` of a reference table as the tuple :func:`reference` returns."""
    row = T[k]
    return vec(row, 0), mat(row, 3), vec(row, 12), vec(row, 15), vec(row, 18), vec(row, 21)


@njit(**_JIT)
def integrate_zoh_steps(Pp, x0, f_arr, t_arr, dt, n_steps, has_current, vc_arr):
    """``n_steps`` RKMK4 steps with a constant wrench from the packed state ``x0``;
    returns the packed final state (benchmarking / testing of the bare integrator)."""
    vc = vec(vc_arr, 0)
    p, R, nu, om = vec(x0, 0), mat(x0, 3), vec(x0, 12), vec(x0, 15)
    f, tq = vec(f_arr, 0), vec(t_arr, 0)
    for _ in range(n_steps):
        R, p, nu, om = rkmk4_step_zoh(R, p, nu, om, dt, f, tq, Pp, has_current, vc)
    out = np.empty(18)
    for i in range(3):
        out[i] = p[i]
        out[12 + i] = nu[i]
        out[15 + i] = om[i]
    for i in range(9):
        out[3 + i] = R[i]
    return out
