"""RKMK4: order four, R on SO(3) to rounding over a million steps, agreement with scipy."""

import numpy as np
import pytest

from auvtrack.geometry import exp_so3, hat
from auvtrack.integrators import integrate_fixed, integrate_reference, rkmk4_step

J = np.diag([2.0, 4.0, 6.0])
J_inv = np.linalg.inv(J)


def forced_free_body(t, R, z):
    """Euler's equations of an anisotropic body with a time-varying torque; z = Omega."""
    return z, J_inv @ (np.cross(J @ z, z) + np.array([np.sin(t), 0.3 * np.cos(2 * t), -0.2]))


def test_order_four_on_the_product_manifold():
    R0, z0 = exp_so3([0.3, -0.2, 0.5]), np.array([1.0, 0.5, -2.0])
    _, R_ref, z_ref = integrate_reference(forced_free_body, 0.0, R0, z0, 2.0)
    errs = []
    for n in (20, 40, 80, 160):
        R, z = integrate_fixed(forced_free_body, 0.0, R0, z0, 2.0 / n, n)
        errs.append(max(np.abs(R - R_ref[0]).max(), np.abs(z - z_ref[0]).max()))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(order - 4.0) < 0.25), (errs, order)


def test_wrong_dexp_sign_would_be_only_second_order():
    """The body-velocity RKMK needs dexp^-1 at -u; using +u drops the order to 2 (this shows
    the order test can fail)."""
    from auvtrack.geometry import dexp_inv_so3

    def step_wrong(f, t, R, z, h):
        om1, k1 = f(t, R, z)
        U1 = h * om1
        om2, k2 = f(t + h / 2, R @ exp_so3(U1 / 2), z + h / 2 * k1)
        U2 = h * dexp_inv_so3(U1 / 2, om2)
        om3, k3 = f(t + h / 2, R @ exp_so3(U2 / 2), z + h / 2 * k2)
        U3 = h * dexp_inv_so3(U2 / 2, om3)
        om4, k4 = f(t + h, R @ exp_so3(U3), z + h * k3)
        U4 = h * dexp_inv_so3(U3, om4)
        return R @ exp_so3((U1 + 2 * U2 + 2 * U3 + U4) / 6), z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    R0, z0 = np.eye(3), np.array([1.0, 0.5, -2.0])
    _, R_ref, _ = integrate_reference(forced_free_body, 0.0, R0, z0, 2.0)
    errs = []
    for n in (40, 80):
        R, z = R0, z0
        for k in range(n):
            R, z = step_wrong(forced_free_body, k * 2.0 / n, R, z, 2.0 / n)
        errs.append(np.abs(R - R_ref[0]).max())
    assert np.log2(errs[0] / errs[1]) < 3.0


def test_inputs_are_not_modified():
    R0, z0 = exp_so3([0.3, -0.2, 0.5]), np.array([1.0, 0.5, -2.0])
    Rc, zc = R0.copy(), z0.copy()
    rkmk4_step(forced_free_body, 0.0, R0, z0, 0.01)
    assert np.array_equal(R0, Rc) and np.array_equal(z0, zc)


@pytest.mark.slow
def test_rotation_stays_on_so3_over_many_steps():
    """|R^T R - I| stays at rounding level (a random walk of ~1e-16 per step), with no
    projection; integrating the nine entries of R with classical RK4 instead drifts.
    (2e5 steps on the numpy reference; the compiled copy runs 1e6 below.)"""
    omega = np.array([0.3, -0.7, 1.1])
    empty = np.zeros(0)
    field = lambda t, R, z: (omega * np.cos(0.01 * t), empty)
    R = np.eye(3)
    h = 1e-3
    worst = 0.0
    for k in range(200_000):
        R, _ = rkmk4_step(field, k * h, R, empty, h)
        if k % 20_000 == 0:
            worst = max(worst, np.abs(R.T @ R - np.eye(3)).max())
    worst = max(worst, np.abs(R.T @ R - np.eye(3)).max())
    assert worst < 1e-12
    assert abs(np.linalg.det(R) - 1.0) < 1e-12
    # contrast: RK4 on the embedded 9-vector, far fewer steps with a larger step
    Y = np.eye(3)
    f = lambda t, Y: Y @ hat(omega * np.cos(0.01 * t))
    hb = 0.05
    for k in range(20_000):
        t = k * hb
        k1 = f(t, Y)
        k2 = f(t + hb / 2, Y + hb / 2 * k1)
        k3 = f(t + hb / 2, Y + hb / 2 * k2)
        k4 = f(t + hb, Y + hb * k3)
        Y = Y + hb / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert np.abs(Y.T @ Y - np.eye(3)).max() > 1e-8


def test_compiled_rkmk4_keeps_R_on_so3_over_a_million_steps(compiled_kernels):
    """The compiled RKMK4 (auvtrack.kernels, the same stages as rkmk4_step) on the
    anisotropic body moving freely under its own drag and restoring wrench: no projection.
    Over 3e4 steps its orthogonality error equals the numpy reference's (the same
    rounding, to 10 %); over 10^6 steps it stays below 1e-9 (measured 1.3e-10: a drift of
    ~1e-16 per step), while RK4 on the nine entries drifts by 1e-8 in 2e4 steps above."""
    kernels = compiled_kernels
    from auvtrack.models import load_vehicle
    from auvtrack.models.plant import body_accelerations
    from auvtrack.sim import VehicleState

    body = load_vehicle("anisotropic_test_body")
    st = VehicleState.make(nu_b=[0.2, -0.1, 0.05], omega_b=[0.3, -0.7, 1.1])
    zero = np.zeros(3)
    P, x0 = kernels.pack_params(body), kernels.pack_state(st)
    orth = lambda R: np.abs(R.T @ R - np.eye(3)).max()  # noqa: E731

    n = 30_000
    Rk = kernels.integrate_zoh_steps(P, x0, zero, zero, 1e-3, n, False, zero)[3:12].reshape(3, 3)

    def field(t, R, z):
        dnu, dom = body_accelerations(R, z[3:6], z[6:9], zero, zero, body)
        return z[6:9], np.concatenate([R @ z[3:6], dnu, dom])

    R, z = np.eye(3), np.concatenate([zero, st.nu_b, st.omega_b])
    for k in range(n):
        R, z = rkmk4_step(field, k * 1e-3, R, z, 1e-3)
    assert np.abs(R - Rk).max() < 1e-11
    assert orth(Rk) == pytest.approx(orth(R), rel=0.1, abs=1e-15)
    out = kernels.integrate_zoh_steps(P, x0, zero, zero, 1e-3, 1_000_000, False, zero)
    R = out[3:12].reshape(3, 3)
    assert orth(R) < 1e-9 and abs(np.linalg.det(R) - 1.0) < 1e-9
