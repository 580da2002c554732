"""Thrust allocation: a demanded body wrench ``w = (force_b, torque_b)`` -> thrusts ``u``.

Two allocators share one call signature, ``allocate(wrench (6,)) -> u (n,)``:

:class:`PseudoInverseAllocator`
    ``u = B^+ w`` with ``B^+ = B^T (B B^T)^-1`` precomputed: the minimum-norm solution of
    ``B u = w`` (Penrose 1955), optionally clipped to the limits afterwards. Clipping is
    cheap but can distort the wrench badly (a saturated yaw demand leaks into roll, ...).

:class:`SaturatingAllocator`
    The box-constrained weighted least-squares problem (docs/actuators.md)::

        minimise   ||W (B u - w)||^2 + eps ||u||^2   over  u_min <= u <= u_max

    with ``W = diag(weights)`` (6 positive weights set by the scenario; larger torque
    weights keep the attitude when the thrusters saturate) and a tiny Tikhonov term
    ``eps = regularization * ||W B||_2^2`` that makes the solution unique and, when the
    demand is achievable, selects (up to O(eps)) the minimum-norm thrust among those that
    produce it. Fast path: when ``B^+ w`` is inside the limits it is returned as is; it
    reproduces ``w`` exactly and is the exact minimum-norm solution, with no O(eps) bias.

Solver of the saturated case: a primal active-set method for the strictly convex box QP
``min 1/2 u^T H u - g^T u``, ``H = A^T A + eps I``, ``g = A^T W w``, ``A = W B`` (Nocedal &
Wright 2006, Algorithm 16.3; on a box it is the method of Stark & Parker 1995's BVLS with
a positive definite Hessian). Each iteration fixes some thrusters at a bound and takes the
Newton step on the others; a step that would leave the box is cut at the first bound
reached (that thruster joins the fixed set); at a subproblem minimum the bound multipliers
are the gradient components, and the fixed thruster whose multiplier has the wrong sign
(the most violating one) is freed. Between two subproblem minima at most n bounds are
added, and the objective strictly decreases from one subproblem minimum to the next (the
Hessian is positive definite), so no free set is revisited and the method ends after
finitely many steps (at most ``2^n`` subproblem minima; for the BlueROV2 with random
saturated demands about 3 iterations on average, 11-12 at most in 2000 draws). It starts from the
clipped pseudo-inverse solution. ``max_iter`` caps the loop (the iterate is always inside
the limits, so a capped call still returns admissible thrusts).

The variables are scaled to ``z = (u - c) / r`` in ``[-1, 1]^n`` (centre c, half-width r
of the box) so that the bound checks are one ``|z| <= 1`` test.

Speed: for ``n <= 10`` the inverses of ``H_FF`` for all ``2^n`` free sets F are computed
once, embedded in n x n matrices that are zero outside F, so a Newton step is one (n, n)
mat-vec with no indexing or factorisation per call; the tests and reductions over n numbers
run on Python lists and the mat-vecs use ``ndarray.dot`` (docs/actuators.md, timings). The
allocator keeps no state: its result depends on the demand only. A compiled (numba) version would need
the same data as plain arrays: the (2^n, n, n) table, ``H``, ``g``, the limits, the free
set as an int64 bit mask, fixed-size work arrays of length n allocated once, no Python
objects or exceptions inside the loop, and the same iteration cap.
"""

from __future__ import annotations

from operator import mul as _mul, sub as _sub

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, DimensionError, ParameterError, describe
from ..validation import as_bool, as_float, as_int, real_array

__all__ = ["PseudoInverseAllocator", "SaturatingAllocator", "weighted_error"]

_TABLE_MAX_N = 10  # precompute the 2^n subproblem inverses up to this many thrusters
MIN_REGULARIZATION = 1e-14
"""Smallest relative Tikhonov weight: eps = 1e-14 ||W B||^2 is still ~100 ulps of the Hessian's
largest eigenvalue, so H = B^T W^2 B + eps I stays invertible for a rank-deficient B."""


def _real(name: str, value) -> NDArray[np.float64]:
    try:
        return real_array(value)
    except TypeError:
        raise ConfigError(f"{name}: expected an array of real numbers, got {describe(value)}") from None


def _wrench(owner: str, wrench) -> NDArray:
    """The demanded wrench as a (6,) real array: a float ndarray passes with two attribute
    tests (the per-step path); NaN passes (the thrusts are then NaN and the loop reports
    the divergence)."""
    if type(wrench) is np.ndarray and wrench.shape == (6,) and wrench.dtype.kind == "f":
        return wrench
    w = _real(f"{owner}: wrench", wrench)
    if w.shape != (6,):
        raise DimensionError(f"{owner}: wrench: expected shape (6,) (force_b, torque_b) [N, N m], got "
                             f"{describe(wrench)} of shape {w.shape}")
    return w


def _check(owner: str, B, thrust_min, thrust_max) -> tuple[NDArray, NDArray, NDArray]:
    """An allocator's ``(B, thrust_min, thrust_max)``; messages name ``owner.thrust_min``
    (a scalar NaN had read "thrust limits: expected shape (8,), got (1,)", naming neither)."""
    B = _real("configuration matrix B", B)
    if B.ndim != 2 or B.shape[0] != 6 or B.shape[1] < 6:
        raise DimensionError(f"configuration matrix B: expected shape (6, n) with n >= 6, got {B.shape}")
    n = B.shape[1]
    if not np.all(np.isfinite(B)):
        raise ParameterError(f"{owner}: configuration matrix B: expected finite numbers")
    limits = []
    for name, value in (("thrust_min", thrust_min), ("thrust_max", thrust_max)):
        a = _real(f"{owner}.{name}", value).reshape(-1)
        if a.shape != (n,):
            raise DimensionError(f"{owner}.{name}: expected shape ({n},) (one limit [N] per column of B), got "
                                 f"{describe(value)} of shape {np.shape(value)}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"{owner}.{name}: expected finite numbers [N], got {describe(a.tolist())}")
        limits.append(a)
    lo, hi = limits
    if np.any(lo > 0) or np.any(hi < 0) or np.any(lo >= hi):
        raise ParameterError(f"thrust limits: expected thrust_min <= 0 <= thrust_max, thrust_min < thrust_max "
                             f"[N], got {lo.tolist()} and {hi.tolist()}")
    if np.linalg.matrix_rank(B) < 6:
        raise ParameterError("configuration matrix B: expected rank 6 (see ThrusterLayout for the missing "
                             "directions)")
    for a in (B, lo, hi):
        a.setflags(write=False)
    return B, lo, hi


def weighted_error(B: NDArray, u: NDArray, wrench: NDArray, weights: NDArray | None = None) -> float:
    """``||W (B u - w)||^2`` [N^2 with unit weights], the allocation objective without the
    Tikhonov term."""
    B, u, wrench = _real("weighted_error: B", B), _real("weighted_error: u", u), _real("weighted_error: wrench", wrench)
    if B.ndim != 2 or B.shape[0] != 6 or u.shape != (B.shape[1],) or wrench.shape != (6,):
        raise DimensionError(f"weighted_error: expected B (6, n), u (n,) and wrench (6,), got shapes {B.shape}, "
                             f"{u.shape} and {wrench.shape}")
    if weights is not None:
        weights = _real("weighted_error: weights", weights)
        if weights.shape != (6,):
            raise DimensionError(f"weighted_error: weights: expected shape (6,), got {weights.shape}")
    r = B @ u - wrench
    if weights is not None:
        r = r * weights
    return float(r @ r)


class PseudoInverseAllocator:
    """Minimum-norm allocation ``u = B^+ w`` (Penrose 1955), clipped to the limits.

    Parameters
    ----------
    B : array_like (6, n)
        Configuration matrix, rank 6.
    thrust_min, thrust_max : array_like (n,)
        Limits [N].
    clip : bool
        Clip ``u`` to the limits (default). Without clipping the limits are ignored.

    Examples
    --------
    >>> import numpy as np
    >>> alloc = PseudoInverseAllocator(np.hstack([np.eye(6), np.eye(6)]), -np.ones(12), np.ones(12))
    >>> alloc.allocate(np.array([1.0, 0, 0, 0, 0, 4.0])).round(12).tolist()[:6]
    [0.5, 0.0, 0.0, 0.0, 0.0, 1.0]
    """

    def __init__(self, B, thrust_min, thrust_max, clip: bool = True) -> None:
        self.B, self.thrust_min, self.thrust_max = _check("PseudoInverseAllocator", B, thrust_min, thrust_max)
        self.clip = as_bool("PseudoInverseAllocator.clip", clip)
        pinv = np.linalg.pinv(self.B)  # B^T (B B^T)^-1 for full row rank (Penrose 1955)
        pinv.setflags(write=False)
        self.pinv = pinv

    def allocate(self, wrench) -> NDArray[np.float64]:
        """(6,) demanded ``(force_b, torque_b)`` [N, N m] -> (n,) thrusts [N]."""
        u = self.pinv @ _wrench("PseudoInverseAllocator.allocate", wrench)
        if self.clip:
            u = np.minimum(np.maximum(u, self.thrust_min), self.thrust_max)
        return u

    def describe(self) -> str:
        return "pseudo-inverse allocation" + (", clipped to the thrust limits" if self.clip else "")


class SaturatingAllocator:
    """Saturation-aware allocation: thrusts within the limits whose weighted wrench error
    ``||W (B u - w)||^2`` is smallest (module docstring: problem, solver, tie-breaking).

    Parameters
    ----------
    B : array_like (6, n)
        Configuration matrix, rank 6.
    thrust_min, thrust_max : array_like (n,)
        Limits [N], ``thrust_min <= 0 <= thrust_max``.
    weights : array_like (6,), optional
        Positive diagonal of W for ``(Fx, Fy, Fz, Mx, My, Mz)``; default ones. E.g.
        ``(1, 1, 1, 10, 10, 10)`` gives torque priority over force when saturated.
    regularization : float
        Relative Tikhonov weight: ``eps = regularization * ||W B||_2^2`` (default 1e-10).
    max_iter : int, optional
        Iteration cap of the active-set loop (default ``4 n + 20``).

    Examples
    --------
    >>> import numpy as np
    >>> B = np.hstack([np.eye(6), np.eye(6)])
    >>> alloc = SaturatingAllocator(B, -np.ones(12), np.ones(12))
    >>> alloc.allocate(np.array([1.0, 0, 0, 0, 0, 4.0]))[[0, 5, 6, 11]].round(9).tolist()
    [0.5, 1.0, 0.5, 1.0]
    """

    def __init__(self, B, thrust_min, thrust_max, weights=None, regularization: float = 1e-10,
                 max_iter: int | None = None) -> None:
        self.B, self.thrust_min, self.thrust_max = _check("SaturatingAllocator", B, thrust_min, thrust_max)
        n = self.B.shape[1]
        what = "6 positive finite numbers (Fx, Fy, Fz, Mx, My, Mz)"
        try:
            w = np.ones(6) if weights is None else real_array(weights).reshape(-1)
        except TypeError:
            raise ConfigError(f"SaturatingAllocator.weights: expected {what}, got {describe(weights)}") from None
        if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ParameterError(f"SaturatingAllocator.weights: expected {what}, got {describe(weights)}")
        regularization = as_float("SaturatingAllocator.regularization", regularization, positive=True)
        if not MIN_REGULARIZATION <= regularization < 1e-3:  # below: eps vanishes against ||W B||^2 (singular H)
            raise ParameterError(f"SaturatingAllocator.regularization: expected a number in "
                                 f"[{MIN_REGULARIZATION:g}, 1e-3), got {describe(regularization)}")
        self.weights = w
        self.weights.setflags(write=False)
        self.n = n
        self.max_iter = 4 * n + 20 if max_iter is None else as_int("SaturatingAllocator.max_iter", max_iter, minimum=1)
        A = w[:, None] * self.B  # W B
        self.eps = float(regularization * np.linalg.norm(A, 2) ** 2)
        H = A.T @ A + self.eps * np.eye(n)  # Hessian of 1/2 (||A u - W w||^2 + eps ||u||^2)
        G = A.T * w  # g = G w = B^T W^2 w, the linear term
        # Work in z = (u - c) / r in [-1, 1]^n (c centre, r half-width of the box), where the
        # bound checks are |z_i| <= 1: Hz = D H D, gz = D (g - H c), D = diag(r).
        lo, hi = self.thrust_min, self.thrust_max
        self._c = (lo + hi) / 2
        self._r = (hi - lo) / 2
        self._rinv = 1.0 / self._r
        # If c + r and c - r round to hi and lo exactly, then c + r z is in [lo, hi] for every
        # |z| <= 1 (rounding is monotonic) and the final clip can be skipped.
        self._exact_box = bool(np.all(self._c + self._r == hi) and np.all(self._c - self._r == lo))
        # the same numbers as Python lists, for the loops over n of the solver
        self._lo_list, self._hi_list = lo.tolist(), hi.tolist()
        self._c_list, self._rinv_list = self._c.tolist(), self._rinv.tolist()
        self._Hz = self._r[:, None] * H * self._r
        self._Gz = self._r[:, None] * G
        self._hz = self._r * (H @ self._c)
        self._H, self._G = H, G
        self.pinv = np.linalg.pinv(self.B)  # fast path: B^+ w (Penrose 1955)
        self._bits = (1 << np.arange(n)).astype(np.int64)
        self._full = (1 << n) - 1
        self._table: NDArray | None = None
        self._cache: dict[int, NDArray] = {}
        if n <= _TABLE_MAX_N:
            self._table = np.stack([self._sub_inverse(m) for m in range(1 << n)])
        for a in (self._H, self._G, self._Hz, self._Gz, self._hz, self._c, self._r, self._rinv, self.pinv):
            a.setflags(write=False)

    def _sub_inverse(self, mask: int) -> NDArray[np.float64]:
        """n x n matrix equal to inv(Hz_FF) on the free set F = bits of mask, 0 elsewhere."""
        F = [i for i in range(self.n) if mask >> i & 1]
        P = np.zeros((self.n, self.n))
        if F:
            P[np.ix_(F, F)] = np.linalg.inv(self._Hz[np.ix_(F, F)])
        return P

    def _P(self, mask: int) -> NDArray[np.float64]:
        if self._table is not None:
            return self._table[mask]
        P = self._cache.get(mask)
        if P is None:
            P = self._cache[mask] = self._sub_inverse(mask)
        return P

    def objective(self, u, wrench) -> float:
        """``||W (B u - w)||^2`` (without the Tikhonov term)."""
        return weighted_error(self.B, u, wrench, self.weights)

    def allocate(self, wrench) -> NDArray[np.float64]:
        """(6,) demanded ``(force_b, torque_b)`` [N, N m] -> (n,) thrusts [N] within the limits."""
        return self.solve(wrench)[0]

    def solve(self, wrench) -> tuple[NDArray[np.float64], int]:
        """Like :meth:`allocate`, also returning the number of active-set iterations
        (0: fast path, the pseudo-inverse solution was inside the limits).

        The result depends only on ``wrench`` (no state is kept between calls).
        """
        # Per iteration two (n, n) mat-vecs (the Newton step from the table, the gradient from
        # the iterate) and one or two vector updates in numpy; the tests, reductions and the
        # step cut run on Python lists of n floats (a numpy call costs ~0.2-1 us at this size,
        # ``ndarray.dot`` about half of ``@``). The arithmetic is operation for operation the
        # same as the all-numpy version (same results to the bit).
        if not (type(wrench) is np.ndarray and wrench.shape == (6,) and wrench.dtype.kind == "f"):
            wrench = _wrench("SaturatingAllocator.allocate", wrench)
        u = self.pinv.dot(wrench)  # ndarray.dot: the same BLAS product as @, less call overhead
        ul = u.tolist()
        if all(a <= x <= b for a, x, b in zip(self._lo_list, ul, self._hi_list)):  # exact comparisons
            return u, 0  # exact minimum-norm solution of B u = w
        Hz, gz, table = self._Hz, self._Gz.dot(wrench) - self._hz, self._table
        # start: the clipped pseudo-inverse solution, clipped thrusters fixed at their bound
        z = [(x - ci) * ri for x, ci, ri in zip(ul, self._c_list, self._rinv_list)]  # (u - c) / r
        s = [0.0] * self.n  # +1: fixed at the upper bound, -1: at the lower bound, 0: free
        free = self._full
        for i, zi in enumerate(z):
            if zi >= 1.0:
                z[i] = s[i] = 1.0
                free ^= 1 << i
            elif zi <= -1.0:
                z[i] = s[i] = -1.0
                free ^= 1 << i
        gzl = gz.tolist()
        tol = 1e-12 * (1.0 + max(max(gzl), -min(gzl)))  # 1e-12 (1 + max |g_i|)
        zv = np.array(z)  # the iterate as an array (for the mat-vecs) and as a list (for the loops)
        grad = Hz.dot(zv) - gz  # always from the iterate (no drift)
        for it in range(1, self.max_iter + 1):
            # minus the Newton step on the free variables, 0 on the fixed
            dv = (table[free] if table is not None else self._P(free)).dot(grad)
            znv = zv - dv
            zn = znv.tolist()
            if max(zn) > 1.0 or min(zn) < -1.0:  # cut the step at the first bound reached; fix it there
                d = dv.tolist()
                t_min, k = np.inf, -1
                for i, zni in enumerate(zn):
                    if zni > 1.0 or zni < -1.0:
                        t = (z[i] + (1.0 if d[i] > 0.0 else -1.0)) / d[i]  # to z_i = -sign(d_i)
                        if t < t_min:
                            t_min, k = t, i
                zv = zv - min(max(t_min, 0.0), 1.0) * dv
                zv[k] = s[k] = -1.0 if d[k] > 0.0 else 1.0
                z = zv.tolist()
                free ^= 1 << k
                grad = Hz.dot(zv) - gz
                continue
            zv, z = znv, zn
            grad = Hz.dot(zv) - gz
            # KKT on the box: at a lower bound grad_i >= 0, at an upper bound grad_i <= 0
            viol = list(map(_mul, s, grad.tolist()))
            vmax = max(viol)
            if vmax <= tol:
                break
            j = viol.index(vmax)  # free the most violating fixed variable
            s[j] = 0.0
            free |= 1 << j
        else:
            it = self.max_iter  # capped: z is inside the box but may not be optimal
        u = self._c + self._r * zv
        if self._exact_box:
            return u, it
        return np.minimum(np.maximum(u, self.thrust_min), self.thrust_max), it  # exact limits despite rounding of c +- r

    def describe(self) -> str:
        return (f"saturation-aware allocation (box-constrained weighted least squares, active set), "
                f"weights {self.weights.tolist()}")
