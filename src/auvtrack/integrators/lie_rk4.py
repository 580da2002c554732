"""Fourth-order Runge-Kutta-Munthe-Kaas (RKMK4) on SO(3) x R^n.

The state is ``(R, z)``: a rotation with body angular velocity ``omega`` (``R' = R hat(omega)``,
eq. (1)) and a Euclidean vector ``z``. A vector field returns ``(omega, dz)``. The rotation
is advanced as ``R_{k+1} = R_k exp(u)`` where ``u`` solves ``u' = dexp^{-1}_{-u}(omega)``
with classical RK4 (Munthe-Kaas 1998; Iserles et al., Acta Numerica 2000, Sec. 4); the
Euclidean part uses the same stages, so the scheme has order 4 on the product manifold
and ``R`` stays on SO(3) to rounding (it only ever multiplies rotations).

The classical RK4 stability interval on the negative real axis is ``h |lambda| < 2.785``.

:func:`rkmk4_step` and :func:`integrate_fixed` check their arguments (``integrators.checks``:
an auvtrack error naming the function, the argument and the value); the closed loop
(``sim.simulate``), whose state is checked where it enters and whose divergence to NaN is
a run status, steps with :func:`rkmk4_step_unchecked`, the same stages without the checks.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from numpy.typing import NDArray

from ..geometry import dexp_inv_so3, exp_so3
from .checks import check_field, check_real, check_rotation, check_state_vector, check_steps, checked_field

__all__ = ["VectorField", "rkmk4_step", "rkmk4_step_unchecked", "integrate_fixed", "RK4_STABILITY_LIMIT"]

RK4_STABILITY_LIMIT = 2.785
"""|h lambda| at which classical RK4 loses stability on the negative real axis."""

VectorField = Callable[[float, NDArray, NDArray], tuple[NDArray, NDArray]]


def rkmk4_step(field: VectorField, t: float, R: NDArray, z: NDArray, h: float) -> tuple[NDArray, NDArray]:
    """One RKMK4 step of size ``h`` != 0 [s] (negative: backward in time) from ``(R, z)``
    at time ``t`` [s]; returns the new ``(R, z)``, shapes (3, 3) and (n,).

    ``R`` must be a rotation to 1e-6, ``z`` finite, ``field`` callable (else an
    ArgumentTypeError, DimensionError or ParameterError naming ``rkmk4_step`` and the
    argument). Never modifies its inputs.
    """
    fn = "rkmk4_step"
    check_field(fn, field)
    t, h = check_real(fn, "t", t), check_real(fn, "h", h, nonzero=True)
    z = check_state_vector(fn, "z", z)
    return rkmk4_step_unchecked(checked_field(fn, field, len(z)), t, check_rotation(fn, "R", R), z, h)


def rkmk4_step_unchecked(field: VectorField, t: float, R: NDArray, z: NDArray, h: float
                         ) -> tuple[NDArray, NDArray]:
    """:func:`rkmk4_step` without the argument checks (the closed loop's per-step path:
    ``R`` and ``z`` are float arrays it made, and a NaN is its divergence status)."""
    om1, k1 = field(t, R, z)
    U1 = h * om1  # dexp^{-1}_0 = identity
    u = 0.5 * U1
    om2, k2 = field(t + 0.5 * h, R @ exp_so3(u), z + 0.5 * h * k1)
    U2 = h * dexp_inv_so3(-u, om2)  # body velocity: u' = dexp^{-1}_{-u}(omega)
    u = 0.5 * U2
    om3, k3 = field(t + 0.5 * h, R @ exp_so3(u), z + 0.5 * h * k2)
    U3 = h * dexp_inv_so3(-u, om3)
    u = U3
    om4, k4 = field(t + h, R @ exp_so3(u), z + h * k3)
    U4 = h * dexp_inv_so3(-u, om4)
    u = (U1 + 2.0 * U2 + 2.0 * U3 + U4) / 6.0
    return R @ exp_so3(u), z + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def integrate_fixed(field: VectorField, t0: float, R0: NDArray, z0: NDArray, h: float, n_steps: int
                    ) -> tuple[NDArray, NDArray]:
    """``n_steps`` (0 to ``checks.MAX_FIXED_STEPS``) RKMK4 steps of size ``h`` != 0 [s] from
    ``(R0, z0)`` at ``t0`` [s]; returns the final ``(R, z)``, shapes (3, 3) and (n,).

    The arguments are checked as in :func:`rkmk4_step` (and ``n_steps`` is an integer in
    range) before the first step.
    """
    fn = "integrate_fixed"
    check_field(fn, field)
    t0, h = check_real(fn, "t0", t0), check_real(fn, "h", h, nonzero=True)
    n_steps = check_steps(fn, n_steps)
    R = np.array(check_rotation(fn, "R0", R0), dtype=float)
    z = np.array(check_state_vector(fn, "z0", z0), dtype=float)
    field = checked_field(fn, field, len(z))
    t = t0
    for k in range(n_steps):
        R, z = rkmk4_step_unchecked(field, t, R, z, h)
        t = t0 + (k + 1) * h
    return R, z
