"""Thruster layout: where the thrusters are, where they push, and how hard they can push.

Convention (docs/actuators.md): thruster ``i`` sits at ``r_i`` (body FRD, from C_G) [m]
and a thrust ``u_i`` [N] acts along the unit vector ``d_i``; ``u_i < 0`` is reverse
thrust. The body wrench of a thrust vector ``u`` (n,) is linear in ``u``::

    [force_b; torque_b] = B u,   B[:, i] = [d_i; r_i x d_i]

(rigid-body statics: the force ``d_i u_i`` applied at ``r_i`` has moment ``r_i x d_i u_i``
about C_G; the same matrix as the thruster model of von Benzon et al. 2022.)

``B`` (6, n) is the thrust configuration matrix. Six independent wrench directions (a
fully actuated vehicle, as the paper's controller needs) require ``rank B = 6``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError, DimensionError, ParameterError, describe
from ..validation import as_text, is_iterable, readonly, real_array, set_field

__all__ = ["ThrusterLayout", "WRENCH_AXES"]

#: Names of the six wrench components, in the order of the rows of B.
WRENCH_AXES = ("force x (surge)", "force y (sway)", "force z (heave)",
               "torque x (roll)", "torque y (pitch)", "torque z (yaw)")
_SHORT = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


def _matrix(name: str, value, n: int | None, cols: int | None) -> NDArray[np.float64]:
    """A finite float array of shape (n, cols) (cols None: (n,)); n None: any n >= 1."""
    try:
        a = real_array(value)  # not "1", True or 1+0j
    except TypeError:
        raise ConfigError(f"{name}: expected an array of finite numbers, got {describe(value)}") from None
    ok = (a.ndim == (1 if cols is None else 2) and a.shape[0] >= 1 and (n is None or a.shape[0] == n)
          and (cols is None or a.shape[1] == cols))
    if not ok:
        want = ("n" if n is None else n,) + (() if cols is None else (cols,))
        raise DimensionError(f"{name}: expected shape {want}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name}: expected finite numbers, got {describe(a.tolist())}")
    return a


def _rref(M: NDArray[np.float64], tol: float = 1e-9) -> NDArray[np.float64]:
    """Reduced row echelon form of the rows of M (a canonical basis of their span, so that a
    null space containing pure wrench axes is reported as those axes)."""
    M = M.copy()
    r = 0
    for c in range(M.shape[1]):
        if r == M.shape[0]:
            break
        p = r + int(np.argmax(np.abs(M[r:, c])))
        if abs(M[p, c]) < tol:
            continue
        M[[r, p]] = M[[p, r]]
        M[r] /= M[r, c]
        for i in range(M.shape[0]):
            if i != r:
                M[i] -= M[i, c] * M[r]
        r += 1
    return M[:r]


def _combination(v: NDArray[np.float64]) -> str:
    """A wrench direction (6,) as a readable axis or combination of axes."""
    terms = [(c, _SHORT[k]) for k, c in enumerate(v) if abs(c) > 1e-6]
    if len(terms) == 1:
        return WRENCH_AXES[_SHORT.index(terms[0][1])]
    return " + ".join(f"{c:.3g} {a}" for c, a in terms).replace("+ -", "- ")


#: thrusters lie within this distance of the body origin [m] (a ship is ~300 m long)
MAX_LEVER_ARM = 1e3


@dataclass(frozen=True, eq=False)
class ThrusterLayout:
    """Validated, immutable thruster geometry and limits of one vehicle.

    Parameters
    ----------
    positions : array_like (n, 3)
        Thruster centres ``r_i`` relative to C_G, body FRD [m].
    directions : array_like (n, 3)
        Unit thrust directions ``d_i`` of a positive command (norm 1 to 1e-6; stored
        re-normalised).
    thrust_min, thrust_max : array_like (n,)
        Thrust limits [N], ``thrust_min <= 0 <= thrust_max`` and ``thrust_min <
        thrust_max`` (``thrust_min = -max_reverse``).
    time_constants : array_like (n,) or None
        First-order time constants [s] (> 0); None: instantaneous thrust.
    names : tuple of str, optional
        One per thruster (default ``T1..Tn``).
    vehicle : str
        Name used in error messages.

    Raises
    ------
    ParameterError
        Bad values, or ``rank B < 6``: the message names the vehicle and the wrench
        directions (the null space of ``B^T``) that no thrust can produce.

    Examples
    --------
    >>> from auvtrack.models import load_vehicle
    >>> lay = ThrusterLayout.from_vehicle(load_vehicle("bluerov2_heavy"))
    >>> lay.n, lay.configuration_matrix.shape, lay.rank
    (8, (6, 8), 6)
    """

    positions: NDArray[np.float64]
    directions: NDArray[np.float64]
    thrust_min: NDArray[np.float64]
    thrust_max: NDArray[np.float64]
    time_constants: NDArray[np.float64] | None = None
    names: tuple[str, ...] = ()
    vehicle: str = "<layout>"

    def __post_init__(self) -> None:
        v = as_text("ThrusterLayout.vehicle", self.vehicle)
        pos = _matrix(f"{v}: thruster positions", self.positions, None, 3)
        n = pos.shape[0]
        with np.errstate(over="ignore"):  # |1e308 m| overflows to inf, which is also too far
            far = np.flatnonzero(np.linalg.norm(pos, axis=1) > MAX_LEVER_ARM) if n else []
        if len(far):  # 1e308 m had been reported as "B has rank 1" (the torque rows swamp the force rows)
            raise ParameterError(f"{v}: thruster {far[0]} position: expected within {MAX_LEVER_ARM:g} m of the body "
                                 f"origin, got {pos[far[0]].tolist()} m")
        d = _matrix(f"{v}: thruster directions", self.directions, n, 3)
        norms = np.linalg.norm(d, axis=1)
        bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-6)
        if bad.size:
            raise ParameterError(f"{v}: thruster direction {bad[0]}: expected a unit vector, "
                                 f"got {d[bad[0]].tolist()} of norm {norms[bad[0]]:.6g}")
        d = d / norms[:, None]
        lo = _matrix(f"{v}: thrust_min", self.thrust_min, n, None)
        hi = _matrix(f"{v}: thrust_max", self.thrust_max, n, None)
        for i in range(n):
            if not (lo[i] <= 0.0 <= hi[i]) or not lo[i] < hi[i]:
                raise ParameterError(f"{v}: thruster {i} limits: expected thrust_min <= 0 <= thrust_max "
                                     f"with thrust_min < thrust_max [N], got [{lo[i]:g}, {hi[i]:g}]")
        tau = None
        if self.time_constants is not None:
            tau = _matrix(f"{v}: time_constants", self.time_constants, n, None)
            if np.any(tau <= 0):
                i = int(np.flatnonzero(tau <= 0)[0])
                raise ParameterError(f"{v}: thruster {i} time constant: expected > 0 s, got {tau[i]:g}")
        if not is_iterable(self.names):
            raise ConfigError(f"{v}: names: expected a sequence of {n} strings, got {describe(self.names)}")
        names = tuple(as_text(f"{v}: names[{i}]", s) for i, s in enumerate(self.names)) or tuple(
            f"T{i + 1}" for i in range(n))
        if len(names) != n:
            raise DimensionError(f"{v}: names: expected {n} names, got {len(names)}")
        dup = sorted({s for s in names if names.count(s) > 1})
        if dup:
            raise ParameterError(f"{v}: names: expected distinct thruster names, got {dup} more than once")
        for name, val in (("positions", pos), ("directions", d), ("thrust_min", lo), ("thrust_max", hi),
                          ("time_constants", tau)):
            set_field(self, name, None if val is None else readonly(val))
        set_field(self, "names", names)
        # B[:, i] = [d_i; r_i x d_i]: moment of d_i u_i applied at r_i (docs/actuators.md)
        B = np.vstack([d.T, np.cross(pos, d).T])
        set_field(self, "_B", readonly(B))
        U, s, _ = np.linalg.svd(B)
        rank = int(np.sum(s > 1e-9 * s[0])) if s.size and s[0] > 0 else 0
        set_field(self, "_rank", rank)
        if rank < 6:
            missing = [_combination(v) for v in _rref(U[:, rank:].T)]  # null space of B^T
            raise ParameterError(
                f"{v}: thruster configuration matrix B (6 x {n}) has rank {rank}, expected 6 (full "
                f"actuation); no thrust produces the body wrench direction(s) {missing} "
                f"(null space of B^T); add or re-orient thrusters")

    # -- construction -------------------------------------------------------------
    @classmethod
    def from_vehicle(cls, params) -> "ThrusterLayout":
        """The layout of a :class:`~auvtrack.models.VehicleParams`' ``[[thrusters]]``.

        ``thrust_min = -max_reverse``, ``thrust_max = max_forward``; time constants are
        used if every thruster gives one, and must then be given for all.
        """
        from ..models.params import VehicleParams

        if not isinstance(params, VehicleParams):
            raise ConfigError(f"ThrusterLayout.from_vehicle: params: expected a VehicleParams (auvtrack.load_vehicle), "
                              f"got {describe(params)}")
        ths = tuple(params.thrusters)
        if not ths:
            raise ParameterError(f"{params.key}: thrusters: expected at least 6 [[thrusters]] entries "
                                 f"for thrust allocation, got none")
        taus = [t.time_constant_s for t in ths]
        if all(t is None for t in taus):
            tau = None
        elif any(t is None for t in taus):
            missing = [t.name for t in ths if t.time_constant_s is None]
            raise ParameterError(f"{params.key}: thrusters {missing}: time_constant_s missing while "
                                 f"other thrusters give one; expected all or none")
        else:
            tau = np.array(taus, dtype=float)
        return cls(
            positions=np.array([t.position_b for t in ths], dtype=float),
            directions=np.array([t.direction_b for t in ths], dtype=float),
            thrust_min=-np.array([t.max_reverse for t in ths], dtype=float),
            thrust_max=np.array([t.max_forward for t in ths], dtype=float),
            time_constants=tau,
            names=tuple(t.name for t in ths),
            vehicle=str(params.key),
        )

    # -- derived ------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of thrusters."""
        return int(self.positions.shape[0])

    @property
    def configuration_matrix(self) -> NDArray[np.float64]:
        """B (6, n): ``(force_b, torque_b) = B @ thrust`` [N, N m per N]."""
        return self._B  # type: ignore[attr-defined]

    @property
    def rank(self) -> int:
        return self._rank  # type: ignore[attr-defined]

    def component_bounds(self) -> NDArray[np.float64]:
        """(6, 2) ``[min, max]`` of each wrench component alone, the others left free.

        Component ``k`` of ``B u`` over the box is extremal at ``u_i = u_max`` or
        ``u_min`` by the sign of ``B[k, i]``; [N] for forces, [N m] for torques.
        """
        B = self.configuration_matrix
        hi = np.maximum(B * self.thrust_max, B * self.thrust_min).sum(axis=1)
        lo = np.minimum(B * self.thrust_max, B * self.thrust_min).sum(axis=1)
        return np.column_stack([lo, hi])

    def axis_authority(self) -> NDArray[np.float64]:
        """(6, 2) largest *pure* wrench along ``-e_k`` and ``+e_k`` (every other component
        zero), as positive magnitudes [N] or [N m].

        Each entry is the linear programme ``max s  s.t.  B u = s e_k,  u_min <= u <= u_max``
        (solved with scipy's HiGHS; a diagnostic, not used in the loop).
        """
        from scipy.optimize import linprog

        B, n = self.configuration_matrix, self.n
        out = np.zeros((6, 2))
        bounds = list(zip(self.thrust_min.tolist(), self.thrust_max.tolist())) + [(0.0, None)]
        for k in range(6):
            for j, sign in enumerate((-1.0, 1.0)):
                A_eq = np.hstack([B, -sign * np.eye(6)[:, [k]]])  # B u - sign s e_k = 0
                c = np.zeros(n + 1)
                c[-1] = -1.0
                res = linprog(c, A_eq=A_eq, b_eq=np.zeros(6), bounds=bounds, method="highs")
                out[k, j] = res.x[-1] if res.status == 0 else 0.0
        return out

    def describe(self) -> str:
        tau = "instantaneous" if self.time_constants is None else \
            f"first-order, tau = {np.unique(self.time_constants).tolist()} s"
        return (f"{self.n} thrusters of {self.vehicle} ({tau}), limits "
                f"[{self.thrust_min.min():g}, {self.thrust_max.max():g}] N")
