"""High-accuracy adaptive reference path: scipy ``solve_ivp`` on the embedded state.

``R`` is integrated as nine free entries (``R' = R hat(omega)``, eq. (1)), so it drifts
off SO(3) by about the tolerance; that is acceptable for a reference used to check the
fixed-step Lie-group integrator, and the drift is reported.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, DimensionError, ParameterError, SimulationError, describe
from ..geometry import hat
from ..validation import as_series
from .checks import check_field, check_real, check_rotation, check_state_vector, check_steps, checked_field
from .lie_rk4 import VectorField

__all__ = ["integrate_reference", "METHODS", "MAX_EVALUATIONS", "RTOL_MIN", "ATOL_MIN"]

#: the solve_ivp methods
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")

#: evaluations of ``field`` of one call at most (default): a bound so that no span, no
#: tolerance and no stiff field runs for ever (a DOP853 step costs 12; ~16 us an evaluation
#: of a small field, so a few seconds; the reference runs of the tests need far fewer)
MAX_EVALUATIONS = 100_000  # the bundled references need < 1000; 5e5 had taken 34 s on a loaded machine

#: the smallest relative tolerance: scipy raises anything below 100 * machine epsilon to it
RTOL_MIN = 100 * np.finfo(float).eps

#: the smallest absolute tolerance: below it the error test asks for digits beyond the
#: rounding of the state (and atol = 0 rejects every step at an exact zero entry of R)
ATOL_MIN = 1e-20


class _Budget(Exception):
    """Raised inside scipy's loop when the evaluation budget is spent."""


def integrate_reference(field: VectorField, t0: float, R0: NDArray, z0: NDArray, t1: float,
                        *, rtol: float = 1e-12, atol: float = 1e-12, method: str = "DOP853",
                        t_eval: NDArray | None = None, max_evaluations: int = MAX_EVALUATIONS):
    """Integrate ``(R, z)`` from ``t0`` to ``t1`` > ``t0`` [s] with an adaptive scipy method.

    Returns ``(t, R, z)`` at ``t_eval`` (default: the final time only), shapes (n,),
    (n, 3, 3), (n, len(z0)).

    Every argument is checked before the first evaluation (an auvtrack error naming
    ``integrate_reference``, the argument and the value): finite times with ``t1 > t0``
    and a finite span, ``R0`` a rotation to 1e-6, ``z0`` finite, ``rtol`` in
    [:data:`RTOL_MIN`, 1), ``atol`` >= :data:`ATOL_MIN` and finite, ``method`` one of
    :data:`METHODS`, ``t_eval`` increasing within ``[t0, t1]``. ``max_evaluations``
    bounds the work: a run that needs more evaluations of ``field`` raises
    SimulationError (naming the time reached) instead of running for ever.
    """
    fn = "integrate_reference"
    check_field(fn, field)
    t0, t1 = check_real(fn, "t0", t0), check_real(fn, "t1", t1)
    if not (t1 > t0 and np.isfinite(t1 - t0)):
        raise ParameterError(f"{fn}: t1: expected a time after t0 = {describe(t0)} s (a finite span), got {describe(t1)}")
    from ..trajectories.base import MAX_TIME

    if not (abs(t0) <= MAX_TIME and abs(t1) <= MAX_TIME):  # t1 = 1e308 had run until the evaluation cap
        raise ParameterError(f"{fn}: t0, t1: expected times with |t| <= {MAX_TIME:g} s (as every reference), got "
                             f"{describe(t0)}, {describe(t1)}")
    R0 = check_rotation(fn, "R0", R0)
    z0 = check_state_vector(fn, "z0", z0)
    rtol = check_real(fn, "rtol", rtol, positive=True)
    if not RTOL_MIN <= rtol < 1.0:
        raise ParameterError(f"{fn}: rtol: expected a relative tolerance in [{RTOL_MIN:.3g}, 1), got {describe(rtol)}")
    atol = check_real(fn, "atol", atol, positive=True)
    if atol < ATOL_MIN:
        raise ParameterError(f"{fn}: atol: expected an absolute tolerance >= {ATOL_MIN:g}, got {describe(atol)}")
    if not isinstance(method, str):
        raise ArgumentTypeError(f"{fn}: method: expected one of {', '.join(METHODS)}, got {describe(method)}")
    if method not in METHODS:
        raise ParameterError(f"{fn}: method: expected one of {', '.join(METHODS)}, got {describe(method)}")
    if t_eval is not None:
        t_eval = as_series(f"{fn}: t_eval", t_eval, increasing=True)
        if t_eval[0] < t0 or t_eval[-1] > t1:
            raise ParameterError(f"{fn}: t_eval: expected times within [t0, t1] = [{describe(t0)}, {describe(t1)}] s, got "
                                 f"{describe(float(t_eval[0]))} to {describe(float(t_eval[-1]))}")
    max_evaluations = check_steps(fn, max_evaluations, name="max_evaluations", maximum=10**9)

    from scipy.integrate import solve_ivp  # lazily: scipy.integrate costs ~0.5 s to import

    n = len(z0)
    count = [0, t0]
    checked = checked_field(fn, field, n)

    def rhs(t, y):
        if count[0] >= max_evaluations:
            raise _Budget
        count[0] += 1
        count[1] = t
        R = y[:9].reshape(3, 3)
        om, dz = checked(t, R, y[9:])  # else a scipy error from deep inside
        return np.concatenate([(R @ hat(om)).ravel(), dz])

    y0 = np.concatenate([np.asarray(R0, float).ravel(), np.asarray(z0, float)])
    try:
        sol = solve_ivp(rhs, (t0, t1), y0, method=method, rtol=rtol, atol=atol,
                        t_eval=[t1] if t_eval is None else t_eval)
    except _Budget:
        raise SimulationError(
            f"{fn}: max_evaluations: {max_evaluations} evaluations of the field reached only t = {count[1]:.6g} s "
            f"of [{t0:g}, {t1:g}] s; expected a shorter span, looser tolerances (rtol = {rtol:g}, atol = "
            f"{atol:g}) or a larger max_evaluations") from None
    if not sol.success:
        raise SimulationError(f"reference integration failed: {sol.message}")
    Y = sol.y.T
    return sol.t, Y[:, :9].reshape(-1, 3, 3), Y[:, 9:]  # (k, n), n = 0 included
