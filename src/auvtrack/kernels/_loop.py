"""The full compiled closed loop: thrusters (allocation, saturation, lag), compensator,
disturbance wrench, currents and measurement noise, in the zero-order-hold mode of
:func:`auvtrack.sim.simulate`.

One control period, as ``simulate`` (docs/seams.md):

1. the measurement (true state, or corrupted by pre-drawn noise) and the reference;
2. the compensator's output (momentum observer, ``phi_u^c = R^T F_hat``, ``tau_u^c =
   tau_hat``; or the paper's (27)-(28) from the generator (29)-(30) or from the observer's
   estimates), then the geometric law (8)-(9) minus the compensation (25)-(26);
3. the thruster commands: ideal (the demand), the clipped pseudo-inverse, or the
   saturating box-constrained least squares (:func:`allocate_saturating`, the active-set
   method of :class:`auvtrack.actuators.SaturatingAllocator` step for step), **held**;
4. ``n_sub`` RKMK4 steps of the augmented state ``(R, p, nu, Omega, xi, T)``: plant under
   the thrust produced (the first-order lag ``T' = (u - T)/tau`` moves within the period),
   the disturbance wrench and the current at the stage time and state; the observer state
   with the measurement held and the **applied** wrench; the paper's generator (which
   depends on no other state) over the same steps (:func:`generator_steps`);
5. one row of :data:`FULL_COLUMNS` every ``record_every`` periods (the state, demand,
   applied wrench, thrust, saturated flag, compensation and dissipated energy; the
   Python side derives the remaining result variables with the numpy recorder).

Thruster data arrive as a tuple ``act = (ai, B, pinv, lo, hi, tau, Hz, Gz, hz, c, r, rinv,
table)`` built by :func:`auvtrack.kernels.packing.pack_actuators`; the environment as a
float vector ``E`` (:data:`auvtrack.kernels.packing.ENV_SIZE`), the arrays ``gm_vel``,
``gm_slope`` (Gauss-Markov current path), ``D`` (the disturbance's parts and a depth
profile, :func:`auvtrack.kernels.packing.pack_disturbance`) and ``noise`` (pre-drawn,
scaled normals, one row of 12 per control instant); a run's state between two segments as
the carry (:data:`auvtrack.kernels.packing.CARRY_FIXED`).

This module imports numba; import it only through :mod:`auvtrack.kernels`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._core import (_rk_comb, add, cross, dexp_inv_so3, dissipation_rate, dot, drag_force, drag_moment,
                    exp_so3, geometric_control, lyapunov_function, mat, mm, mtv, mv, neg, potential_gradient,
                    reference, rotation_angle, scl, shaping_dphi, sub, tracking_errors, vec)
from ._core import body_accelerations_current, nominal_wrench, pmv  # nominal_wrench: _rivals uses it too
from ._core import _table_ref, reference_table
from ._rivals import advance_controller_state, controller_demand, controller_initial_state, controller_kind, \
    controller_state_ok, uncertified
from .packing import (RECORD_SIZE, C_COMP, C_CTRL, C_DISS_PREV, C_DISSIPATED, C_DIVERGED, C_DONE, C_FINAL_ATT,
                      C_FINAL_PE, C_K, C_LAST_OUT, C_N_CHECK, C_PEAK_PE, C_STARTED, C_T_LAST, C_V0, C_V_LAST,
                      CARRY_FIXED, CTRL_SLOTS)

_JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")
_DIVERGENCE_LIMIT = 1e6

# -- the row written per record (Python reads it through packing.FULL_COLUMNS) -------------
# t 0 | p 1:4 | R 4:13 | nu 13:16 | om 16:19 | f_d 19:22 | t_d 22:25 | f_app 25:28 | t_app 28:31
# phi_comp 31:34 | tau_comp 34:37 | saturated 37 | dissipated 38 | V 39 | dissipation 40
# x 41:44 | v 44:47 | w 47:50 | position_error 50 | attitude_error 51 | ref_p_n 52:55 | ref_R_nr 55:64
# ref_nu_r0 64:67 | ref_omega_r 67:70 | V_dot 70 | phi_u 71:74 | tau_u 74:77 | Q 77:86 | thrust 86:86+n
FULL_FIXED = 86


# ---------------------------------------------------------------------------------
# thrusters
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def _matvec(A, x, out):
    """``out = A @ x`` (plain loops, row by row)."""
    m, n = A.shape
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += A[i, j] * x[j]
        out[i] = s


@njit(inline="always", _nrt=False, **_JIT)
def _gemv(act, square, a, x, y):
    """``y = A x`` by BLAS ``dgemv`` (``act[13:17]``, :mod:`auvtrack.kernels.blas`) for the
    C-order matrix ``A`` (n, 6), or (n, n) when ``square``: in column order it is the
    transpose, so ``dgemv('T', k, n, 1, A, k, x, 1, 0, y, 1)`` with ``k`` = 6 or n, the call
    numba's ``np.dot`` makes. ``a``, ``x``, ``y`` are the arrays (their first elements)."""
    f, dims, consts, tr = act[13], act[14], act[15], act[16]
    k = dims[1:].ctypes.data if square else dims.ctypes.data
    f(tr.ctypes.data, k, dims[1:].ctypes.data, consts.ctypes.data, a.ctypes.data, k, x.ctypes.data,
      dims[2:].ctypes.data, consts[1:].ctypes.data, y.ctypes.data, dims[2:].ctypes.data)


@njit(_nrt=False, **_JIT)
def allocate_saturating(w, act, u, work):
    """:meth:`SaturatingAllocator.solve` compiled: thrusts ``u`` (n,) for the demanded
    wrench ``w`` (6,); returns the number of active-set iterations (0: the pseudo-inverse
    solution was inside the limits). ``work`` is a (6, n) work array.

    Same steps, same tests, same tie-breaking (first index on ties) as the numpy method:
    fast path ``B^+ w`` when inside the box; else, in ``z = (u - c)/r``, start from the
    clipped pseudo-inverse, Newton steps on the free set with the precomputed inverse
    ``table[free]``, a step leaving the box is cut at the first bound reached, at a
    subproblem minimum the most violating fixed variable is freed; at most ``max_iter``
    iterations.

    The matrix-vector products are BLAS ``dgemv`` (:func:`_gemv`: the routine numpy's ``@``
    and numba's ``np.dot`` call), so for the same demand the thrusts are bit for bit those
    of numpy: the saturated problem is ill-conditioned along the null space of B (the
    Tikhonov weight is 1e-10), where a one-ulp difference in a product moves the thrusts
    by ~1e-7 relative. Compiled without reference counting (``_nrt=False``; it allocates
    nothing): with it, unpacking ``act`` cost more than the products."""
    ai, B, pinv, lo, hi, tau, Hz, Gz, hz, c, r, rinv, table = act[:13]
    gz, z, s, grad, d, zn = work[0], work[1], work[2], work[3], work[4], work[5]
    n = ai[1]
    max_iter = ai[3]
    exact_box = ai[4]
    _gemv(act, False, pinv, w, u)
    worst = -math.inf
    for i in range(n):
        a = lo[i] - u[i]
        b = u[i] - hi[i]
        m = a if a > b else b
        if m > worst:
            worst = m
    if worst <= 0.0:
        return 0
    _gemv(act, False, Gz, w, gz)
    gmax = 0.0
    for i in range(n):
        gz[i] -= hz[i]
        if abs(gz[i]) > gmax:
            gmax = abs(gz[i])
    free = 0
    for i in range(n):
        zi = (u[i] - c[i]) * rinv[i]
        if abs(zi) < 1.0:
            s[i] = 0.0
            z[i] = zi
            free |= 1 << i
        else:
            si = 1.0 if zi > 0.0 else (-1.0 if zi < 0.0 else 0.0)
            s[i] = si
            z[i] = si
    tol = 1e-12 * (1.0 + gmax)
    _gemv(act, True, Hz, z, grad)
    for i in range(n):
        grad[i] -= gz[i]
    it = max_iter
    for itr in range(1, max_iter + 1):
        _gemv(act, True, table[free], grad, d)
        amax = 0.0
        for i in range(n):
            zn[i] = z[i] - d[i]
            if abs(zn[i]) > amax:
                amax = abs(zn[i])
        if amax > 1.0:  # cut the step at the first bound reached; fix it there
            t_min = math.inf
            k = -1
            for i in range(n):
                if abs(zn[i]) > 1.0:
                    t = (z[i] + (1.0 if d[i] > 0.0 else -1.0)) / d[i]
                    if t < t_min:
                        t_min = t
                        k = i
            tc = min(max(t_min, 0.0), 1.0)
            for i in range(n):
                z[i] = z[i] - tc * d[i]
            sk = -1.0 if d[k] > 0.0 else 1.0
            z[k] = sk
            s[k] = sk
            free &= ~(1 << k)
            _gemv(act, True, Hz, z, grad)
            for i in range(n):
                grad[i] -= gz[i]
            continue
        for i in range(n):
            z[i] = zn[i]
        _gemv(act, True, Hz, z, grad)
        for i in range(n):
            grad[i] -= gz[i]
        vmax = -math.inf
        j = -1
        for i in range(n):
            vi = s[i] * grad[i]
            if vi > vmax:
                vmax = vi
                j = i
        if vmax <= tol:
            it = itr
            break
        s[j] = 0.0
        free |= 1 << j
    for i in range(n):
        ui = c[i] + r[i] * z[i]
        if exact_box == 0:
            ui = min(max(ui, lo[i]), hi[i])
        u[i] = ui
    return it


@njit(**_JIT)
def thruster_command(f_d, t_d, act, u, w6, work):
    """Thrust commands ``u`` for the demand (``ai[0]``: 1 clipped pseudo-inverse, 2 saturating)."""
    ai, B, pinv, lo, hi = act[0], act[1], act[2], act[3], act[4]
    n = ai[1]
    for i in range(3):
        w6[i] = f_d[i]
        w6[3 + i] = t_d[i]
    if ai[0] == 1:
        _gemv(act, False, pinv, w6, u)
        for i in range(n):
            u[i] = min(max(u[i], lo[i]), hi[i])
        return 0
    return allocate_saturating(w6, act, u, work)


@njit(inline="always", **_JIT)
def thruster_wrench(B, thrust):
    """``(B u)[:3], (B u)[3:]``."""
    n = thrust.shape[0]
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    for j in range(n):
        u = thrust[j]
        a0 += B[0, j] * u
        a1 += B[1, j] * u
        a2 += B[2, j] * u
        a3 += B[3, j] * u
        a4 += B[4, j] * u
        a5 += B[5, j] * u
    return (a0, a1, a2), (a3, a4, a5)


@njit(**_JIT)
def saturated_flag(B, u, f_d, t_d):
    """``||B u - w|| > 1e-9 ||w|| + 1e-12`` (ThrusterActuators.saturated)."""
    f, tq = thruster_wrench(B, u)
    e = 0.0
    ww = 0.0
    for i in range(3):
        e += (f[i] - f_d[i]) ** 2 + (tq[i] - t_d[i]) ** 2
        ww += f_d[i] * f_d[i] + t_d[i] * t_d[i]
    return math.sqrt(e) > 1e-9 * math.sqrt(ww) + 1e-12


# ---------------------------------------------------------------------------------
# plant with current (constant or with a_c), observer
# ---------------------------------------------------------------------------------
@njit(inline="always", **_JIT)
def current_at(t, E, gm_vel, gm_slope):
    """``(mode, v_c, a_c)`` at ``t`` of a current that depends on time only: ``E[0]`` 0 none,
    1 constant ``E[1:4]``, 2 Gauss-Markov path (grid step ``E[4]``, linear interpolation, as
    GaussMarkovCurrent.__call__); 3 (a depth profile, evaluated at the state by
    :func:`depth_current`) gives still water here."""
    kind = int(E[0])
    if kind == 0 or kind == 3:
        return 0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    if kind == 1:
        return 1, (E[1], E[2], E[3]), (0.0, 0.0, 0.0)
    step = E[4]
    n = gm_slope.shape[0]
    k = min(max(int(t / step), 0), n - 1)
    dt = t - k * step
    a = (gm_slope[k, 0], gm_slope[k, 1], gm_slope[k, 2])
    v = (gm_vel[k, 0] + a[0] * dt, gm_vel[k, 1] + a[1] * dt, gm_vel[k, 2] + a[2] * dt)
    return 2, v, a


@njit(inline="always", **_JIT)
def depth_current(p, R, nu, D):
    """``(2, v_c, a_c)`` of DepthProfileCurrent at the state: each NED component linear in
    the depth ``z = p[2]`` between the table's depths (rows ``D[0, 2] ..`` of ``D``: depth,
    v_c, slope), held beyond them; ``a_c = dv_c/dz * (R nu)[2]`` (zero outside the table; at
    a table depth the segment below), as DepthProfileCurrent.__call__."""
    r0 = int(D[0, 2])
    n = int(D[0, 3])
    z = p[2]
    k = -1  # searchsorted(depths, z, side="right") - 1
    for i in range(n):
        if D[r0 + i, 0] <= z:
            k = i
        else:
            break
    if k < 0:
        return 2, (D[r0, 1], D[r0, 2], D[r0, 3]), (0.0, 0.0, 0.0)
    if k >= n - 1:
        e = r0 + n - 1
        return 2, (D[e, 1], D[e, 2], D[e, 3]), (0.0, 0.0, 0.0)
    row = D[r0 + k]
    dz = z - row[0]
    dpz = R[6] * nu[0] + R[7] * nu[1] + R[8] * nu[2]  # (R nu)[2], the depth rate
    return 2, (row[1] + row[4] * dz, row[2] + row[5] * dz, row[3] + row[6] * dz), (row[4] * dpz, row[5] * dpz,
                                                                                  row[6] * dpz)


@njit(**_JIT)
def _internal_model_channel(d, o, t, b, scale):
    """One channel of InternalModelDisturbance at ``t`` (``ConingChannel.closed_form`` and
    ``_channel``): the closed-form solution of (29)-(30),
    ``Xi_bar = exp(t hat(zeta)) Xi0``,
    ``eta_bar = e^{-eps t} eta_bar0 - kappa (eps I + hat(zeta))^-1 (exp(t hat(zeta)) - e^{-eps t} I) Xi0``,
    then ``Xi = Xi_bar + b eta_bar`` (18) and
    ``phi = P^-1/2 (scale (eta_bar + Xi x eta_bar) + e^{-eps t} exp(t hat(zeta)) e0)`` (16)-(17), (21).
    Row ``d`` from ``o``: zeta (3), eps, kappa, Xi0 (3), eta_bar0 (3), resolvent (9), P^-1/2 (9), e0 (3)."""
    zeta = (d[o], d[o + 1], d[o + 2])
    eps, kappa = d[o + 3], d[o + 4]
    Xi0 = (d[o + 5], d[o + 6], d[o + 7])
    eta0 = (d[o + 8], d[o + 9], d[o + 10])
    Em = exp_so3(scl(t, zeta))
    decay = math.exp(-eps * t)
    Xi_bar = mv(Em, Xi0)  # (30)
    Ed = (Em[0] - decay, Em[1], Em[2], Em[3], Em[4] - decay, Em[5], Em[6], Em[7], Em[8] - decay)
    eta = sub(scl(decay, eta0), scl(kappa, mv(mat(d, o + 11), mv(Ed, Xi0))))  # (29), closed form
    Xi = add(Xi_bar, scl(b, eta))  # (18)
    transient = scl(math.exp(-eps * t), mv(exp_so3(scl(t, zeta)), (d[o + 29], d[o + 30], d[o + 31])))  # (21)
    return mv(mat(d, o + 20), add(scl(scale, add(eta, cross(Xi, eta))), transient))  # (16)-(17)


@njit(inline="always", **_JIT)
def coning_signal(Sinv, eta, Xi):
    """``P^-1/2 (I + hat(Xi)) eta`` (ConingChannel.signal: (16) with Xi, (27) with Xi_bar)."""
    return mv(Sinv, add(eta, cross(Xi, eta)))


@njit(inline="always", **_JIT)
def _generator_rates(eta, Xi, eps, kappa, zeta):
    """(29)-(30), errata: ``(-eps eta_bar - kappa Xi_bar, zeta x Xi_bar)`` (ConingChannel.rates)."""
    return sub(scl(-eps, eta), scl(kappa, Xi)), cross(zeta, Xi)


@njit(**_JIT)
def generator_steps(eta, Xi, eps, kappa, zeta, h, n_steps, with_eta):
    """``n_steps`` RK4 steps of the generator (29)-(30) of one channel (``with_eta`` False:
    only ``Xi' = zeta x Xi``, as with observer estimates). Its state enters no other state's
    derivative and no other state enters its own, so these are exactly the generator's
    stages of ``rkmk4_step`` on the whole closed-loop state (same operations, same order)."""
    hh = 0.5 * h
    h6 = h / 6.0
    z3 = (0.0, 0.0, 0.0)
    for _ in range(n_steps):
        if with_eta:
            a1, b1 = _generator_rates(eta, Xi, eps, kappa, zeta)
            a2, b2 = _generator_rates(add(eta, scl(hh, a1)), add(Xi, scl(hh, b1)), eps, kappa, zeta)
            a3, b3 = _generator_rates(add(eta, scl(hh, a2)), add(Xi, scl(hh, b2)), eps, kappa, zeta)
            a4, b4 = _generator_rates(add(eta, scl(h, a3)), add(Xi, scl(h, b3)), eps, kappa, zeta)
            eta = _rk_comb(eta, h6, a1, a2, a3, a4)
        else:
            b1 = cross(zeta, Xi)
            b2 = cross(zeta, add(Xi, scl(hh, b1)))
            b3 = cross(zeta, add(Xi, scl(hh, b2)))
            b4 = cross(zeta, add(Xi, scl(h, b3)))
            a1 = z3
        Xi = _rk_comb(Xi, h6, b1, b2, b3, b4)
    return eta, Xi


@njit(inline="always", **_JIT)
def disturbance_at(t, p, R, nu, om, D):
    """``(phi_u, tau_u)`` [N, N m, body] of the disturbance wrench at time ``t`` and the
    state: the sum over the parts in rows ``1 .. D[0, 0]`` of ``D`` (packing.pack_disturbance),
    each as its class's ``__call__``: 1 ConstantWrench, 2 ConstantWorldForce, 3 StepWrench,
    4 SinusoidWrench, 5 TetherDrag, 6 InternalModelDisturbance; added in order from zero,
    as SumOfWrenches."""
    f = (0.0, 0.0, 0.0)
    tq = (0.0, 0.0, 0.0)
    for j in range(1, int(D[0, 0]) + 1):
        d = D[j]
        kind = d[0]
        if kind == 1.0:  # ConstantWrench
            pf, pt = (d[1], d[2], d[3]), (d[4], d[5], d[6])
        elif kind == 2.0:  # ConstantWorldForce: R^T F_n
            pf, pt = mtv(R, (d[1], d[2], d[3])), (d[4], d[5], d[6])
        elif kind == 3.0:  # StepWrench: the last step with t_i <= t, zero before the first
            r0 = int(d[1])
            i = -1
            for m in range(int(d[2])):
                if D[r0 + m, 0] <= t:
                    i = m
                else:
                    break
            if i < 0:
                pf, pt = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
            else:
                sr = D[r0 + i]
                pf, pt = (sr[1], sr[2], sr[3]), (sr[4], sr[5], sr[6])
        elif kind == 4.0:  # SinusoidWrench: bias + amplitude sin(2 pi f t + phase)
            sn = math.sin(2.0 * math.pi * d[7] * t + d[8])
            pf = (d[9] + d[1] * sn, d[10] + d[2] * sn, d[11] + d[3] * sn)
            pt = (d[12] + d[4] * sn, d[13] + d[5] * sn, d[14] + d[6] * sn)
        elif kind == 5.0:  # TetherDrag: F_n = -k |v_n| v_n at the attachment, v_n = R (nu + omega x a)
            a = (d[1], d[2], d[3])
            vn = mv(R, add(nu, cross(om, a)))
            c = -d[4] * math.sqrt(vn[0] ** 2 + vn[1] ** 2 + vn[2] ** 2)
            pf = mtv(R, scl(c, vn))
            pt = cross(a, pf)
        else:  # InternalModelDisturbance, (16)-(18)
            b = d[1] * math.sin(2.0 * math.pi * d[2] * t)  # b(t) of (18)
            pf = _internal_model_channel(d, 4, t, b, d[3])
            pt = _internal_model_channel(d, 36, t, b, d[3])
        f = add(f, pf)
        tq = add(tq, pt)
    return f, tq


@njit(inline="always", **_JIT)
def observer_estimates(xF, xT, R, nu, om, P, kF, kT):
    """``MomentumObserver.estimates``: ``(F_hat_n, tau_hat_b)``."""
    F = add(xF, scl(kF, mv(R, pmv(P, 0, nu))))
    T = add(xT, scl(kT, pmv(P, 9, om)))
    return F, T


@njit(inline="always", **_JIT)
def observer_derivative(xF, xT, R, nu, om, f_c, t_c, P, kF, kT):
    """``MomentumObserver.derivative`` for the applied control ``(f_c, t_c)``."""
    F, T = observer_estimates(xF, xT, R, nu, om, P, kF, kT)
    f_nom, t_nom = nominal_wrench(R, nu, om, P)
    f_known = sub(f_nom, cross(pmv(P, 0, nu), om))
    dzF = sub(scl(-kF, F), scl(kF, mv(R, add(f_known, f_c))))
    dzT = sub(scl(-kT, T), scl(kT, add(t_nom, t_c)))
    return dzF, dzT


# ---------------------------------------------------------------------------------
# recorded-only quantities: V' (chain rule), lumped disturbance (recorder.Recorder)
# ---------------------------------------------------------------------------------
@njit(**_JIT)
def hat(a):
    return (0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)


@njit(**_JIT)
def lyapunov_rate(x, Q, v, w, R, nu, om, dp, dnu, dom, ref, Pc, G):
    """``control.lyapunov.lyapunov_rate``: dV/dt by the chain rule along the plant."""
    R_r, nu_r0, om_r, dnu_r0, dom_r = ref[1], ref[2], ref[3], ref[4], ref[5]
    dx = add(neg(cross(om_r, x)), mtv(R_r, sub(dp, mv(R_r, nu_r0))))
    H = hat(om_r)
    A = mm(H, Q)
    B = mm(Q, hat(om))
    dQ = (B[0] - A[0], B[1] - A[1], B[2] - A[2], B[3] - A[3], B[4] - A[4], B[5] - A[5], B[6] - A[6],
          B[7] - A[7], B[8] - A[8])
    nu_r = add(nu_r0, cross(om_r, x))
    dnu_r = add(add(dnu_r0, cross(dom_r, x)), cross(om_r, dx))
    dv = sub(sub(dnu, mtv(dQ, nu_r)), mtv(Q, dnu_r))
    dw = sub(sub(dom, mtv(dQ, om_r)), mtv(Q, dom_r))
    s = G[0] * (1.0 - Q[0]) + G[1] * (1.0 - Q[4]) + G[2] * (1.0 - Q[8])
    ds = -(G[0] * dQ[0] + G[1] * dQ[4] + G[2] * dQ[8])
    if G[32] == 0.0:
        dU = dot(x, mv(mat(G, 21), dx))
    else:
        dU = dot(potential_gradient(x, G), dx)
    return dot(v, pmv(Pc, 0, dv)) + dU + dot(w, pmv(Pc, 9, dw)) + shaping_dphi(s, G) * ds


@njit(**_JIT)
def recorded_derivatives(t, p, R, nu, om, x, Q, v, w, ref, fa, ta, Pp, Pc, G, E, gm_vel, gm_slope, D):
    """``(V', phi_u, tau_u)`` at a sample, as ``Recorder.record``: the true plant's
    accelerations under the applied wrench (disturbance and current at ``t`` and the
    state), V' by the chain rule, the lumped disturbance seen through the controller's model."""
    f, tq = fa, ta
    if D[0, 0] > 0.0:
        phi_d, tau_d = disturbance_at(t, p, R, nu, om, D)
        f, tq = add(fa, phi_d), add(ta, tau_d)
    if D[0, 1] != 0.0:
        mode, vc, ac = depth_current(p, R, nu, D)
    else:
        mode, vc, ac = current_at(t, E, gm_vel, gm_slope)
    dnu, dom = body_accelerations_current(R, nu, om, f, tq, Pp, mode, vc, ac)
    Vd = lyapunov_rate(x, Q, v, w, R, nu, om, mv(R, nu), dnu, dom, ref, Pc, G)
    f_nom, t_nom = nominal_wrench(R, nu, om, Pc)
    phi_u = sub(sub(pmv(Pc, 0, dnu), f_nom), fa)
    tau_u = sub(sub(pmv(Pc, 9, dom), t_nom), ta)
    return Vd, phi_u, tau_u


# ---------------------------------------------------------------------------------
# one stage of the vector field, one RKMK4 step
# ---------------------------------------------------------------------------------
# Thruster work array TH (14, n) of one run: rows 0-5 B, 6 tau, 7 the held command,
# 8-11 the stage rates of the thruster states, 12 the states T, 13 a stage's states.
# One array instead of five: numba reference-counts every array bound in an inlined call,
# which in the stage function cost more than the arithmetic (and :func:`_advance`, where
# the stages are inlined, is compiled without reference counting: it allocates nothing).
TH_TAU, TH_CMD, TH_K, TH_T, TH_TS = 6, 7, 8, 12, 13

#: how :func:`rkmk4_step_full` moves the thrust: no lag (the held wrench), a lag per
#: thruster (the states through the RK stages), or one time constant for all (the wrench)
LAG_NONE, LAG_EACH, LAG_EQUAL = 0, 1, 2


@njit(inline="always", **_JIT)
def _field(tt, R, p, nu, om, xF, xT, cur, obs, D, Pp, f, tq):
    """``(dp, dnu, dom, dxF, dxT)`` at one stage (time ``tt``) under the thrusters' wrench
    ``(f, tq)`` (body frame). ``cur = (mode, v_c, a_c)`` at the stage time (a depth profile
    in ``D`` is evaluated here, at the stage state); ``obs`` the observer's terms that are
    constant over the period (measurement held); ``D`` the disturbance parts
    (:func:`disturbance_at`, at the stage time and state, as ``simulate``'s plant_accel)."""
    fa, ta = f, tq
    if D[0, 0] > 0.0:
        phi_u, tau_u = disturbance_at(tt, p, R, nu, om, D)
        fa, ta = add(f, phi_u), add(tq, tau_u)
    if D[0, 1] != 0.0:
        cur = depth_current(p, R, nu, D)
    dnu, dom = body_accelerations_current(R, nu, om, fa, ta, Pp, cur[0], cur[1], cur[2])
    dp = mv(R, nu)
    if obs[0] != 0.0:  # MomentumObserver.derivative with the measurement held
        kF, kT, c1, c2, f_known, t_nom, mR = obs[1], obs[2], obs[3], obs[4], obs[5], obs[6], obs[7]
        F = add(xF, c1)
        T = add(xT, c2)
        dxF = sub(scl(-kF, F), scl(kF, mv(mR, add(f_known, f))))
        dxT = sub(scl(-kT, T), scl(kT, add(t_nom, tq)))
    else:
        dxF, dxT = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return dp, dnu, dom, dxF, dxT


@njit(inline="always", **_JIT)
def _lag_stage(TH, srow, ks):
    """The wrench ``B T`` of the stage's thrusts ``TH[srow]`` and their rates
    ``T' = (u - T)/tau`` into ``TH[ks]`` (ThrusterActuators.derivative)."""
    for j in range(TH.shape[1]):
        TH[ks, j] = (TH[TH_CMD, j] - TH[srow, j]) / TH[TH_TAU, j]
    return _th_wrench(TH, srow)


@njit(inline="always", **_JIT)
def _stage_T(TH, hh, ks):
    for i in range(TH.shape[1]):
        TH[TH_TS, i] = TH[TH_T, i] + hh * TH[ks, i]


@njit(inline="always", **_JIT)
def _lerp(a, c, d):
    """``a + c d`` (3-vectors)."""
    return (a[0] + c * d[0], a[1] + c * d[1], a[2] + c * d[2])


@njit(inline="always", **_JIT)
def _acc2(s, k):
    """``s + 2 k``: the running sum ``k1 + 2 k2 + 2 k3 + k4`` of RK4, in its order."""
    return (s[0] + 2.0 * k[0], s[1] + 2.0 * k[1], s[2] + 2.0 * k[2])


@njit(inline="always", **_JIT)
def rkmk4_step_full(R, p, nu, om, xF, xT, t, h, c1, c2, c4, obs, D, Pp, TH, lag, f_fix, t_fix, lc):
    """One RKMK4 step (``lie_rk4.rkmk4_step``) of the augmented state ``(R, p, nu, Omega,
    xi)`` and the thrusts; ``c1, c2, c4`` the current at the stage times ``t, t + h/2, t + h``.

    ``lag``: :data:`LAG_NONE` applies the held wrench ``(f_fix, t_fix)``; :data:`LAG_EACH`
    carries the thrusts ``TH[12]`` through the stages (one time constant per thruster);
    :data:`LAG_EQUAL` (one time constant tau for all) uses that the lag is linear with the
    command u held: RK4 on ``e' = -e/tau``, ``e = T - u``, gives the stage values
    ``e_s = c_s e`` (``c_1 = 1``, ``c_2 = 1 + z/2``, ``c_3 = 1 + c_2 z/2``, ``c_4 = 1 + c_3 z``,
    ``z = -h/tau``) and ``e_{k+1} = P(z) e``, ``P(z) = 1 + z + z^2/2 + z^3/6 + z^4/24``, and it
    commutes with the map ``w = B T``: the stage wrench is ``B u + c_s B e``, with ``B u =
    (f_fix, t_fix)`` and ``lc = (c_2, c_3, c_4, P)``. Same numbers as LAG_EACH up to rounding.

    The weighted sums ``k1 + 2 k2 + 2 k3 + k4`` are accumulated stage by stage in the
    reference's order of operations (bit for bit the same), so that fewer stage rates stay
    live."""
    hh = 0.5 * h
    t_mid, t_end = t + 0.5 * h, t + h  # the stage times of rkmk4_step
    if lag == LAG_EQUAL:
        fT, tT = _th_wrench(TH, TH_T)
        df, dt_ = sub(fT, f_fix), sub(tT, t_fix)
        f1, t1 = fT, tT
    elif lag == LAG_EACH:
        f1, t1 = _lag_stage(TH, TH_T, TH_K)
    else:
        f1, t1 = f_fix, t_fix
    dp1, dn1, do1, dF1, dT1 = _field(t, R, p, nu, om, xF, xT, c1, obs, D, Pp, f1, t1)
    U1 = scl(h, om)
    u = scl(0.5, U1)
    R2 = mm(R, exp_so3(u))
    p2, nu2, om2 = _lerp(p, hh, dp1), _lerp(nu, hh, dn1), _lerp(om, hh, do1)
    xF2, xT2 = _lerp(xF, hh, dF1), _lerp(xT, hh, dT1)
    sp, sn, so, sF, sT, sU = dp1, dn1, do1, dF1, dT1, U1
    if lag == LAG_EQUAL:
        f2, t2 = _lerp(f_fix, lc[0], df), _lerp(t_fix, lc[0], dt_)
    elif lag == LAG_EACH:
        _stage_T(TH, hh, TH_K)
        f2, t2 = _lag_stage(TH, TH_TS, TH_K + 1)
    else:
        f2, t2 = f_fix, t_fix
    dp2, dn2, do2, dF2, dT2 = _field(t_mid, R2, p2, nu2, om2, xF2, xT2, c2, obs, D, Pp, f2, t2)
    U2 = scl(h, dexp_inv_so3(neg(u), om2))
    u = scl(0.5, U2)
    R3 = mm(R, exp_so3(u))
    p3, nu3, om3 = _lerp(p, hh, dp2), _lerp(nu, hh, dn2), _lerp(om, hh, do2)
    xF3, xT3 = _lerp(xF, hh, dF2), _lerp(xT, hh, dT2)
    sp, sn, so, sF, sT, sU = _acc2(sp, dp2), _acc2(sn, dn2), _acc2(so, do2), _acc2(sF, dF2), _acc2(sT, dT2), \
        _acc2(sU, U2)
    if lag == LAG_EQUAL:
        f3, t3 = _lerp(f_fix, lc[1], df), _lerp(t_fix, lc[1], dt_)
    elif lag == LAG_EACH:
        _stage_T(TH, hh, TH_K + 1)
        f3, t3 = _lag_stage(TH, TH_TS, TH_K + 2)
    else:
        f3, t3 = f_fix, t_fix
    dp3, dn3, do3, dF3, dT3 = _field(t_mid, R3, p3, nu3, om3, xF3, xT3, c2, obs, D, Pp, f3, t3)
    U3 = scl(h, dexp_inv_so3(neg(u), om3))
    R4 = mm(R, exp_so3(U3))
    p4, nu4, om4 = _lerp(p, h, dp3), _lerp(nu, h, dn3), _lerp(om, h, do3)
    xF4, xT4 = _lerp(xF, h, dF3), _lerp(xT, h, dT3)
    sp, sn, so, sF, sT, sU = _acc2(sp, dp3), _acc2(sn, dn3), _acc2(so, do3), _acc2(sF, dF3), _acc2(sT, dT3), \
        _acc2(sU, U3)
    if lag == LAG_EQUAL:
        f4, t4 = _lerp(f_fix, lc[2], df), _lerp(t_fix, lc[2], dt_)
    elif lag == LAG_EACH:
        _stage_T(TH, h, TH_K + 2)
        f4, t4 = _lag_stage(TH, TH_TS, TH_K + 3)
    else:
        f4, t4 = f_fix, t_fix
    dp4, dn4, do4, dF4, dT4 = _field(t_end, R4, p4, nu4, om4, xF4, xT4, c4, obs, D, Pp, f4, t4)
    U4 = scl(h, dexp_inv_so3(neg(U3), om4))
    sU = add(sU, U4)
    uu = (sU[0] / 6.0, sU[1] / 6.0, sU[2] / 6.0)
    h6 = h / 6.0
    Rn = mm(R, exp_so3(uu))
    pn = _lerp(p, h6, add(sp, dp4))
    nun = _lerp(nu, h6, add(sn, dn4))
    omn = _lerp(om, h6, add(so, do4))
    xFn = _lerp(xF, h6, add(sF, dF4))
    xTn = _lerp(xT, h6, add(sT, dT4))
    if lag == LAG_EQUAL:  # T <- u + P(z) (T - u)
        Pz = lc[3]
        for i in range(TH.shape[1]):
            ui = TH[TH_CMD, i]
            TH[TH_T, i] = ui + Pz * (TH[TH_T, i] - ui)
    elif lag == LAG_EACH:
        for i in range(TH.shape[1]):
            TH[TH_T, i] = TH[TH_T, i] + h6 * (TH[TH_K, i] + 2.0 * TH[TH_K + 1, i] + 2.0 * TH[TH_K + 2, i]
                                              + TH[TH_K + 3, i])
    return Rn, pn, nun, omn, xFn, xTn


@njit(inline="always", **_JIT)
def _th_wrench(TH, row):
    """``B TH[row]`` (row 12: the thrusts, 7: the held commands) as ``(force, torque)``."""
    n = TH.shape[1]
    a0 = a1 = a2 = a3 = a4 = a5 = 0.0
    for j in range(n):
        u = TH[row, j]
        a0 += TH[0, j] * u
        a1 += TH[1, j] * u
        a2 += TH[2, j] * u
        a3 += TH[3, j] * u
        a4 += TH[4, j] * u
        a5 += TH[5, j] * u
    return (a0, a1, a2), (a3, a4, a5)


@njit(inline="always", **_JIT)
def _lag_mode(TH, lag, dt):
    """``(mode, lc)``: :data:`LAG_EQUAL` when every thruster has the same time constant
    tau, else LAG_EACH (LAG_NONE without lag); with LAG_EQUAL ``lc`` the RK4 stage factors
    of the lag for the step ``dt`` (:func:`rkmk4_step_full`), else zeros. Once per run."""
    zero = (0.0, 0.0, 0.0, 0.0)
    if not lag:
        return LAG_NONE, zero
    tau = TH[TH_TAU, 0]
    for i in range(1, TH.shape[1]):
        if TH[TH_TAU, i] != tau:
            return LAG_EACH, zero
    z = -dt / tau
    s2 = 1.0 + 0.5 * z
    s3 = 1.0 + 0.5 * z * s2
    s4 = 1.0 + z * s3
    return LAG_EQUAL, (s2, s3, s4, 1.0 + z / 6.0 * (1.0 + 2.0 * s2 + 2.0 * s3 + s4))


@njit(_nrt=False, **_JIT)
def _advance(t, R, p, nu, om, xF, xT, dt, n_sub, gm, E, gm_vel, gm_slope, cur, obs, D, Pp, TH, mode, lc, f_fix,
             t_fix):
    """The ``n_sub`` RKMK4 steps of one control period. ``gm``: the current is the
    Gauss-Markov path (evaluated at each stage time), else the constant ``cur``; ``mode``
    and ``lc`` as :func:`_lag_mode` (the thrusts ``TH[12]`` lag the held commands ``TH[7]``,
    else the held wrench ``(f_fix, t_fix)`` is applied). Compiled without reference
    counting (``_nrt=False``: it allocates nothing; every array is the caller's), which
    removes the atomic increments of the arrays bound in the inlined stages."""
    if mode == LAG_EQUAL:  # the wrench of the held command
        f_fix, t_fix = _th_wrench(TH, TH_CMD)
    for j in range(n_sub):
        tj = t + j * dt
        if gm:
            c1 = current_at(tj, E, gm_vel, gm_slope)
            c2 = current_at(tj + 0.5 * dt, E, gm_vel, gm_slope)
            c4 = current_at(tj + dt, E, gm_vel, gm_slope)
        else:
            c1 = c2 = c4 = cur
        R, p, nu, om, xF, xT = rkmk4_step_full(R, p, nu, om, xF, xT, tj, dt, c1, c2, c4, obs, D, Pp, TH, mode,
                                               f_fix, t_fix, lc)
    return R, p, nu, om, xF, xT


@njit(**_JIT)
def _ok(a, limit):
    for i in range(3):
        if not math.isfinite(a[i]) or abs(a[i]) > limit:
            return False
    return True


@njit(**_JIT)
def _finite_full(R, p, nu, om, xF, xT, TH):
    lim = _DIVERGENCE_LIMIT
    if not (_ok(p, lim) and _ok(nu, lim) and _ok(om, lim) and _ok(xF, lim) and _ok(xT, lim)):
        return False
    for i in range(TH.shape[1]):
        if not math.isfinite(TH[TH_T, i]) or abs(TH[TH_T, i]) > lim:
            return False
    for i in range(9):
        if not math.isfinite(R[i]):
            return False
    return True


@njit(**_JIT)
def _put3(row, i, a):
    row[i] = a[0]
    row[i + 1] = a[1]
    row[i + 2] = a[2]


# -- the carry: everything one segment of a run hands to the next (layout: packing.CARRY_*) --
@njit(**_JIT)
def _compact_row(row, t, p, R, nu, om, x, v, w, f, tq, V, diss, dissipated, att, pe):
    """One row of :data:`~auvtrack.kernels.packing.RECORD_COLUMNS` (39 columns)."""
    row[0] = t
    for i in range(3):
        row[1 + i] = p[i]
        row[13 + i] = nu[i]
        row[16 + i] = om[i]
        row[19 + i] = x[i]
        row[22 + i] = v[i]
        row[25 + i] = w[i]
        row[28 + i] = f[i]
        row[31 + i] = tq[i]
    for i in range(9):
        row[4 + i] = R[i]
    row[34] = V
    row[35] = diss
    row[36] = dissipated
    row[37] = att
    row[38] = pe


@njit(**_JIT)
def fresh_carry(x0, n):
    """The carry of a run that has not started: the packed initial state ``x0`` (18), the
    rest zero (the loop sets the compensator's initial state and the bookkeeping)."""
    c = np.zeros(CARRY_FIXED + n)
    for i in range(18):
        c[i] = x0[i]
    return c


@njit(**_JIT)
def _run_full(Pp, Pc, G, Ref, ref_table, E, gm_vel, gm_slope, D, noise, act, carry, k_base, period, dt, n_sub,
              n_periods, k_end, check_every, store_every, out, pos_tol, att_tol, summary):
    """One segment of a closed-loop run: the control instants ``k = carry[C_K] .. k_end``
    (and the periods after them; the run ends at ``n_periods``), resumed from and handed
    back through ``carry`` (:func:`fresh_carry` for a new run; state, compensator and
    thruster states, dissipated energy and the trapezoid's previous value, settling
    bookkeeping, next ``k``), so that consecutive segments are one run bit for bit.

    Rows of :data:`FULL_FIXED` + n columns (or, when ``out`` has
    :data:`~auvtrack.kernels.packing.RECORD_SIZE` columns, the compact rows of
    ``RECORD_COLUMNS``) every ``store_every`` periods into ``out`` (none if it has no rows); settling checked every ``check_every`` periods; ``ref_table`` (when it
    has rows) and ``noise`` hold the instants from ``k_base`` on. ``summary`` as
    :data:`~auvtrack.kernels.packing.SUMMARY_FIELDS` for the run so far (``summary[7]`` the
    final time, ``simulate``'s ``t``); returns the number of rows written."""
    use_table = ref_table.shape[0] > 0
    has_noise = noise.shape[0] > 0
    ai, B, pinv, lo, hi, tau = act[0], act[1], act[2], act[3], act[4], act[5]
    mode_act = ai[0]
    n = ai[1]
    lag = mode_act != 0 and ai[2] != 0
    p = vec(carry, 0)
    R = mat(carry, 3)
    nu = vec(carry, 12)
    om = vec(carry, 15)
    comp_kind = int(E[12])  # 0 none, 1 momentum observer, 2 paper (25)-(30) generator, 3 paper, observer estimates
    has_comp = comp_kind != 0
    has_obs = comp_kind == 1 or comp_kind == 3
    paper = comp_kind >= 2
    kF, kTq = E[13], E[14]
    z3 = (0.0, 0.0, 0.0)
    # the controller: G is kernels.rival_packing.pack_controller (kind 0: the corrected law's gains)
    ck = controller_kind(G)
    no_cert = uncertified(G)
    TH = np.zeros((14, n))
    for i in range(n):
        for r in range(6):
            TH[r, i] = B[r, i]
        TH[TH_TAU, i] = tau[i]
    if carry[C_STARTED] == 0.0:  # a new run
        if has_obs:  # zero initial estimates (MomentumObserver.initial_state)
            xF = scl(-kF, mv(R, pmv(Pc, 0, nu)))
            xT = scl(-kTq, pmv(Pc, 9, om))
        else:
            xF, xT = z3, z3
        # the paper's generator from its initial estimates (PaperRejection.initial_state)
        eta_f, Xi_f, eta_t, Xi_t = vec(E, 39), vec(E, 42), vec(E, 68), vec(E, 71)
        xc = controller_initial_state(G, R, _table_ref(ref_table, 0) if use_table else reference(0.0, Ref))
        dissipated = 0.0
        diss_prev = 0.0
        last_out = -1
        n_check = 0
        peak_pe = 0.0
        final_pe = math.nan
        final_att = math.nan
        V0 = math.nan
        V_last = math.nan
        t_last = 0.0
        k0 = 0
    else:
        xF, xT = vec(carry, C_COMP), vec(carry, C_COMP + 3)
        eta_f, Xi_f = vec(carry, C_COMP + 6), vec(carry, C_COMP + 9)
        eta_t, Xi_t = vec(carry, C_COMP + 12), vec(carry, C_COMP + 15)
        xc = np.empty(CTRL_SLOTS)
        for i in range(CTRL_SLOTS):
            xc[i] = carry[C_CTRL + i]
        for i in range(n):
            TH[TH_T, i] = carry[CARRY_FIXED + i]
        dissipated = carry[C_DISSIPATED]
        diss_prev = carry[C_DISS_PREV]
        last_out = int(carry[C_LAST_OUT])
        n_check = int(carry[C_N_CHECK])
        peak_pe = carry[C_PEAK_PE]
        final_pe = carry[C_FINAL_PE]
        final_att = carry[C_FINAL_ATT]
        V0 = carry[C_V0]
        V_last = carry[C_V_LAST]
        t_last = carry[C_T_LAST]
        k0 = int(carry[C_K])
    lag_mode, lag_c = _lag_mode(TH, lag, dt)
    cmd = np.zeros(n)
    w6 = np.zeros(6)
    work = np.zeros((6, n))
    gm = E[0] == 2.0
    cur = current_at(0.0, E, gm_vel, gm_slope)
    store = out.shape[0] > 0
    compact = out.shape[1] == RECORD_SIZE  # rows of RECORD_COLUMNS instead of FULL_COLUMNS
    n_rows = 0
    diverged = carry[C_DIVERGED]
    done = carry[C_DONE] != 0.0 or diverged != 0.0
    k_stop = min(k_end, n_periods)
    k = k0
    have_V = have_check = False  # V and the attitude error of the segment's last instant / check
    Vx, VQ, Vv, Vw = z3, (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0), z3, z3
    Q_check = VQ
    while not done and k <= k_stop:
        t = k * period
        ref = _table_ref(ref_table, k - k_base) if use_table else reference(t, Ref)
        if has_noise:
            nz = noise[k - k_base]
            mp = (p[0] + nz[0], p[1] + nz[1], p[2] + nz[2])
            mR = mm(R, exp_so3((nz[3], nz[4], nz[5])))
            mnu = (nu[0] + nz[6], nu[1] + nz[7], nu[2] + nz[8])
            mom = (om[0] + nz[9], om[1] + nz[10], om[2] + nz[11])
        else:
            mp, mR, mnu, mom = p, R, nu, om
        meas = (mp, mR, mnu, mom)
        if has_obs:
            Fh, Th = observer_estimates(xF, xT, mR, mnu, mom, Pc, kF, kTq)
            if comp_kind == 1:
                phi_c, tau_c = mtv(mR, Fh), Th  # ObserverCompensation.output
            else:  # (27)-(28) with the observer's estimates: eta_bar = P^1/2 R^T F_hat, P^1/2 tau_hat
                phi_c = coning_signal(mat(E, 25), mv(mat(E, 16), mtv(mR, Fh)), Xi_f)
                tau_c = coning_signal(mat(E, 54), mv(mat(E, 45), Th), Xi_t)
            # the observer's terms that do not change over the period (measurement held)
            c1 = scl(kF, mv(mR, pmv(Pc, 0, mnu)))
            c2 = scl(kTq, pmv(Pc, 9, mom))
            f_nom, t_nom = nominal_wrench(mR, mnu, mom, Pc)
            f_known = sub(f_nom, cross(pmv(Pc, 0, mnu), mom))
            obs = (1.0, kF, kTq, c1, c2, f_known, t_nom, mR)
        else:
            if paper:  # (27)-(28): P^1/2 phi_u^c = (I + hat(Xi_bar)) eta_bar
                phi_c, tau_c = coning_signal(mat(E, 25), eta_f, Xi_f), coning_signal(mat(E, 54), eta_t, Xi_t)
            else:
                phi_c, tau_c = z3, z3
            obs = (0.0, 0.0, 0.0, z3, z3, z3, z3, (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0))
        mx, mQ, mv_, mw, mnu_r, mdnu_r = tracking_errors(mp, mR, mnu, mom, ref)
        if ck == 0.0:
            f_d, t_d = geometric_control(mx, mQ, mv_, mw, mnu_r, mdnu_r, mR, mnu, mom, ref, Pc, G)
        else:  # printed forms, rival laws (kernels._rivals)
            f_d, t_d = controller_demand(G, xc, mx, mQ, mv_, mw, mnu_r, mdnu_r, mp, mR, mnu, mom, ref, Pc)
        if has_comp:  # (25)-(26): the law minus the compensation
            f_d, t_d = sub(f_d, phi_c), sub(t_d, tau_c)
        if has_noise:
            x, Q, v, w, nu_r, dnu_r = tracking_errors(p, R, nu, om, ref)
        else:
            x, Q, v, w = mx, mQ, mv_, mw
        # V (12) where it is used: the first instant, a stored row; the last instant's from
        # its errors after the loop (the same numbers as computing it every period)
        row_now = store and k % store_every == 0 and k % check_every == 0 and n_rows < out.shape[0]
        V = math.nan
        if not no_cert and (k == 0 or row_now):
            V = lyapunov_function(x, Q, v, w, Pc, G)
        Vx, VQ, Vv, Vw = x, Q, v, w
        have_V = True
        diss = 0.0 if no_cert else dissipation_rate(v, w, G)  # no certificate: nothing dissipated (Recorder)
        # actuators: commands held over the period
        if mode_act == 0:
            f_fix, t_fix = f_d, t_d
        else:
            # fast path of both allocations inline (B^+ w); the active set only when it leaves the box
            for i in range(3):
                w6[i] = f_d[i]
                w6[3 + i] = t_d[i]
            _matvec(pinv, w6, cmd)  # plain loops: a BLAS call costs ~75 ns here, 4x the product
            if mode_act == 1:
                for i in range(n):
                    cmd[i] = min(max(cmd[i], lo[i]), hi[i])
            else:
                inside = True
                for i in range(n):
                    if not (lo[i] - cmd[i] <= 0.0 and cmd[i] - hi[i] <= 0.0):
                        inside = False
                if not inside:  # w6 holds the demand
                    allocate_saturating(w6, act, cmd, work)
            if lag:
                f_fix, t_fix = z3, z3
                for i in range(n):
                    TH[TH_CMD, i] = cmd[i]
            else:
                f_fix, t_fix = thruster_wrench(B, cmd)
        if k > 0:
            dissipated += 0.5 * (diss_prev + diss) * period  # trapezoid of the sampled rate
        else:
            V0 = V
        diss_prev = diss
        t_last = t
        if k % check_every == 0:
            pe = math.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2])
            # the attitude error only where it decides (pe within tolerance) or is stored; the
            # last check's from its Q after the loop
            att = rotation_angle(Q) if (pe <= pos_tol or row_now) else math.inf
            if not (pe <= pos_tol and att <= att_tol):
                last_out = n_check
            if pe > peak_pe:
                peak_pe = pe
            final_pe = pe
            Q_check = Q
            have_check = True
            n_check += 1
            if row_now and compact:
                # the compact row (packing.RECORD_COLUMNS): the state, errors, applied wrench, V
                row = out[n_rows]
                if mode_act == 0:
                    fa, ta = f_d, t_d
                else:
                    fa, ta = thruster_wrench(B, TH[TH_T] if lag else cmd)
                _compact_row(row, t, p, R, nu, om, x, v, w, fa, ta, V, math.nan if no_cert else diss, dissipated,
                             att, pe)
                n_rows += 1
            elif row_now:
                row = out[n_rows]
                row[0] = t
                _put3(row, 1, p)
                for i in range(9):
                    row[4 + i] = R[i]
                _put3(row, 13, nu)
                _put3(row, 16, om)
                _put3(row, 19, f_d)
                _put3(row, 22, t_d)
                if mode_act == 0:
                    fa, ta = f_d, t_d
                    row[37] = 0.0
                else:
                    thr = TH[TH_T] if lag else cmd
                    fa, ta = thruster_wrench(B, thr)
                    for i in range(n):
                        row[FULL_FIXED + i] = thr[i]
                    row[37] = 1.0 if saturated_flag(B, cmd, f_d, t_d) else 0.0
                _put3(row, 25, fa)
                _put3(row, 28, ta)
                _put3(row, 31, phi_c)
                _put3(row, 34, tau_c)
                row[38] = dissipated
                row[39] = V
                row[40] = diss
                _put3(row, 41, x)
                _put3(row, 44, v)
                _put3(row, 47, w)
                row[50] = pe
                row[51] = att
                _put3(row, 52, ref[0])
                for i in range(9):
                    row[55 + i] = ref[1][i]
                _put3(row, 64, ref[2])
                _put3(row, 67, ref[3])
                Vd, phi_u, tau_u = recorded_derivatives(t, p, R, nu, om, x, Q, v, w, ref, fa, ta, Pp, Pc, G, E,
                                                        gm_vel, gm_slope, D)
                row[70] = Vd
                if no_cert:
                    row[40] = row[70] = math.nan
                _put3(row, 71, phi_u)
                _put3(row, 74, tau_u)
                for i in range(9):
                    row[77 + i] = Q[i]
                n_rows += 1
        if k == n_periods:
            done = True
            break
        R, p, nu, om, xF, xT = _advance(t, R, p, nu, om, xF, xT, dt, n_sub, gm, E, gm_vel, gm_slope, cur, obs, D,
                                        Pp, TH, lag_mode, lag_c, f_fix, t_fix)
        if ck != 0.0:  # the controller's state, the measurement and reference held (simulate's field)
            advance_controller_state(G, xc, dt, n_sub, mp, mR, mnu, mom, ref)
        finite = controller_state_ok(xc)
        if paper:  # the generator (29)-(30) over the same steps (decoupled: exact stages)
            eta_f, Xi_f = generator_steps(eta_f, Xi_f, E[34], E[35], vec(E, 36), dt, n_sub, comp_kind == 2)
            eta_t, Xi_t = generator_steps(eta_t, Xi_t, E[63], E[64], vec(E, 65), dt, n_sub, comp_kind == 2)
            lim = _DIVERGENCE_LIMIT
            finite = finite and _ok(eta_f, lim) and _ok(Xi_f, lim) and _ok(eta_t, lim) and _ok(Xi_t, lim)
        k += 1
        if not (finite and _finite_full(R, p, nu, om, xF, xT, TH)):
            diverged = 1.0
            t_last = t + period  # simulate's message: "after t = {t + period}"
            done = True
    if have_V:
        V_last = math.nan if no_cert else lyapunov_function(Vx, VQ, Vv, Vw, Pc, G)
    if have_check:
        final_att = rotation_angle(Q_check)
    # hand the run over to the next segment
    for i in range(3):
        carry[i] = p[i]
        carry[12 + i] = nu[i]
        carry[15 + i] = om[i]
        carry[C_COMP + i] = xF[i]
        carry[C_COMP + 3 + i] = xT[i]
        carry[C_COMP + 6 + i] = eta_f[i]
        carry[C_COMP + 9 + i] = Xi_f[i]
        carry[C_COMP + 12 + i] = eta_t[i]
        carry[C_COMP + 15 + i] = Xi_t[i]
    for i in range(9):
        carry[3 + i] = R[i]
    for i in range(n):
        carry[CARRY_FIXED + i] = TH[TH_T, i]
    for i in range(CTRL_SLOTS):
        carry[C_CTRL + i] = xc[i]
    carry[C_DISSIPATED] = dissipated
    carry[C_DISS_PREV] = diss_prev
    carry[C_LAST_OUT] = last_out
    carry[C_N_CHECK] = n_check
    carry[C_PEAK_PE] = peak_pe
    carry[C_FINAL_PE] = final_pe
    carry[C_FINAL_ATT] = final_att
    carry[C_V0] = V0
    carry[C_V_LAST] = V_last
    carry[C_T_LAST] = t_last
    carry[C_K] = k
    carry[C_DIVERGED] = diverged
    carry[C_STARTED] = 1.0
    carry[C_DONE] = 1.0 if done else 0.0
    summary[0] = final_pe
    summary[1] = final_att
    if diverged != 0.0 or last_out == n_check - 1:
        summary[2] = math.nan
    else:
        summary[2] = (last_out + 1) * check_every * period
    summary[3] = peak_pe
    summary[4] = V0
    summary[5] = V_last
    summary[6] = diverged
    summary[7] = t_last
    summary[8] = n_rows
    return n_rows


def run_full_kernel(Pp, Pc, G, Ref, ref_table, E, gm_vel, gm_slope, D, noise, act, carry, k_base, period, dt, n_sub,
                    n_periods, k_end, record_every, out, pos_tol, att_tol, summary):
    """One segment of a single run of the full loop (:func:`_run_full`): control instants
    ``carry[C_K] .. k_end``, rows every ``record_every`` periods into ``out``; the reference
    from ``ref_table`` (one row per control instant from ``k_base`` on) when it has rows,
    else evaluated from ``Ref``. A whole run is one segment with ``k_end = n_periods``.

    A Python function, not a compiled one: a compiled wrapper had numba optimise the whole
    loop a second time when it linked :func:`_run_full` in (two ~1 MB objects; a cold
    compile of 88 s). The call costs a microsecond more per segment."""
    return _run_full(Pp, Pc, G, Ref, ref_table, E, gm_vel, gm_slope, D, noise, act, carry, k_base, period, dt, n_sub,
                     n_periods, k_end, record_every, record_every, out, pos_tol, att_tol, summary)


@njit(cache=True, fastmath=False, nogil=True, parallel=True, error_model="numpy")
def run_full_batch_kernel(Pp, Pc, G, Ref, ref_table, E, gm_vel, gm_slope, D, noise, act, X0, period, dt, n_sub,
                          n_periods, record_every, decimate, out, pos_tol, att_tol, summaries):
    """``X0.shape[0]`` runs of the full loop in parallel (``prange``); the reference table
    (``ref_table`` when it has rows, else evaluated from ``Ref``), the current path and the
    noise are shared; ``out`` (N, n_rows, width) or (N, 0, width)."""
    N = X0.shape[0]
    table = ref_table if ref_table.shape[0] > 0 else reference_table(Ref, period, n_periods)
    for i in prange(N):
        _run_full(Pp, Pc, G, Ref, table, E, gm_vel, gm_slope, D, noise, act, fresh_carry(X0[i], act[0][1]), 0, period,
                  dt, n_sub, n_periods, n_periods, record_every, record_every * decimate, out[i], pos_tol, att_tol,
                  summaries[i])
    return N


def run_full_batch(Pp, Pc, G, Ref, ref_table, E, gm_vel, gm_slope, D, noise, act, X0, period, dt, n_sub,
                   n_periods, record_every, decimate, out, pos_tol, att_tol, summaries):
    """:func:`run_full_batch_kernel`, or, for a single vehicle, the same run on the calling
    thread: a parallel launch for one vehicle gains nothing and waits for a second core
    (1.3 -> 8.6 ms for a 10 s run when another job holds that core). Both call
    :func:`_run_full` with the same arguments (a fresh carry, the reference tabulated once),
    so the rows are the same bit for bit. (Not for more vehicles on one thread: each call
    from Python types its ~20 arguments again, ~0.4 ms a vehicle in a study's workers.)"""
    N = X0.shape[0]
    if N > 1:
        return run_full_batch_kernel(Pp, Pc, G, Ref, ref_table, E, gm_vel, gm_slope, D, noise, act, X0, period, dt,
                                     n_sub, n_periods, record_every, decimate, out, pos_tol, att_tol, summaries)
    # the prange kernel's loop, on this thread (not shared through a compiled helper: numba
    # would optimise the whole loop once more for it, ~40 s of a cold compile)
    table = ref_table if ref_table.shape[0] > 0 else reference_table(Ref, period, n_periods)
    for i in range(N):
        _run_full(Pp, Pc, G, Ref, table, E, gm_vel, gm_slope, D, noise, act, fresh_carry(X0[i], act[0][1]), 0, period,
                  dt, n_sub, n_periods, n_periods, record_every, record_every * decimate, out[i], pos_tol, att_tol,
                  summaries[i])
    return N
