"""Flat float64 parameter arrays for the compiled kernels (pure numpy; no numba here).

The kernels read every model constant from a flat ``float64`` array, so that one compiled
specialisation serves every vehicle, gain set and reference. The layouts are fixed here
and nowhere else; the ``*_SIZE`` constants and index names below are the contract with
:mod:`auvtrack.kernels._core`.

Plant / controller model (:func:`pack_params`, length :data:`PARAMS_SIZE`)::

    [0:9]   M (row-major)         [9:18]  J         [18:27] M^-1      [27:36] J^-1
    [36:45] added mass M_A        [45]    mass m    [46]    W = m g   [47]    B = rho g Vol
    [48]    rho Vol               [49:52] r_B       [52:58] linear damping  [58:64] quadratic damping
    [64]    1 when M, J, M^-1, J^-1 and M_A are all diagonal (the kernels then skip the zeros), else 0

Gains (:func:`pack_gains`, length :data:`GAINS_SIZE`)::

    [0:3] K   [3:12] L_nu   [12:21] L_omega   [21:30] N   [30] shaping (0 linear, 1 log)   [31] log scale a
    [32] position potential (0 quadratic x'N x/2, 1 SaturatedPotential)   [33] its scale s

Reference (:func:`pack_reference`, length :data:`REF_SIZE`), ``[0]`` = kind::

    0 station keeping : [1:4] p_n, [4:13] R_nr
    1 constant twist  : [1:4] p0_n, [4:13] R0_nr, [13:16] nu_r0, [16:19] omega_r
    2 curve + Euler attitude : [1] curve (0 helix, 1 figure-eight),
        helix  [2] radius [3] angular_rate [4] climb_rate [5:7] center [7] z0 [8] phase
        fig-8  [2] A [3] B (amplitude_y) [4] angular_rate [5:8] center [8] depth_amplitude
        [10:15] roll sinusoid (amplitude, frequency, phase, offset, rate), [15:20] pitch,
        [20] yaw mode (0 tangent, 1 prescribed), [21:26] yaw sinusoid, [26] yaw_offset,
        [27] cos(yaw_offset), [28] sin(yaw_offset)

Initial state (:func:`pack_state`): ``[p_n (3), R_nb (9, row-major), nu_b (3), omega_b (3)]``.

Sampled reference (:func:`sample_reference_table`, for any other
:class:`~auvtrack.trajectories.Trajectory`): one row of :data:`REF_ROW` per control instant
``k T``, ``[p_n (3), R_nr (9, row-major), nu_r0 (3), omega_r (3), dnu_r0 (3), domega_r (3)]``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, NotCompiledError, ParameterError, describe
from ..validation import real_array

__all__ = [
    "PARAMS_SIZE", "GAINS_SIZE", "REF_SIZE", "STATE_SIZE", "RECORD_COLUMNS", "RECORD_SIZE", "SUMMARY_FIELDS",
    "SUMMARY_SIZE", "pack_params", "pack_gains", "pack_reference", "pack_state", "pack_current", "record_slices",
    "REF_ROW", "sample_reference_table", "reference_is_analytic",
]

PARAMS_SIZE = 65
#: index of the flag "M, J, M^-1, J^-1 and M_A are all diagonal" in a packed model
P_DIAGONAL = 64
GAINS_SIZE = 34
REF_SIZE = 32
STATE_SIZE = 18
REF_ROW = 24  # one sampled reference: p_n (3), R_nr (9), nu_r0, omega_r, dnu_r0, domega_r

REF_STATION, REF_TWIST, REF_CURVE = 0, 1, 2
CURVE_HELIX, CURVE_FIGURE_EIGHT = 0, 1

#: columns of one recorded row, ``name -> (start, width)``
RECORD_COLUMNS: dict[str, tuple[int, int]] = {}
_cols = [("t", 1), ("p_n", 3), ("R_nb", 9), ("nu_b", 3), ("omega_b", 3), ("x", 3), ("v", 3), ("w", 3),
         ("force_b", 3), ("torque_b", 3), ("V", 1), ("dissipation", 1), ("dissipated", 1),
         ("attitude_error", 1), ("position_error", 1)]
_i = 0
for _name, _w in _cols:
    RECORD_COLUMNS[_name] = (_i, _w)
    _i += _w
RECORD_SIZE = _i  # 39

#: fields of the per-run summary vector (batch driver); times in s, angles in rad
SUMMARY_FIELDS = ("final_position_error", "final_attitude_error", "settling_time", "peak_position_error",
                  "V_initial", "V_final", "diverged", "final_time", "n_records")
SUMMARY_SIZE = len(SUMMARY_FIELDS)


def record_slices() -> dict[str, slice]:
    """``name -> slice`` into a record row (see :data:`RECORD_COLUMNS`)."""
    return {k: slice(s, s + w) for k, (s, w) in RECORD_COLUMNS.items()}


def pack_params(params) -> NDArray[np.float64]:
    """Pack a :class:`~auvtrack.models.VehicleParams` (plant or controller model).

    Examples
    --------
    >>> from auvtrack.models import load_vehicle
    >>> P = pack_params(load_vehicle("anisotropic_test_body"))
    >>> P.shape, P[[0, 4, 8]].tolist()
    ((65,), [40.0, 80.0, 120.0])
    """
    from ..models.params import VehicleParams

    if not isinstance(params, VehicleParams):
        raise ArgumentTypeError(f"kernels: pack_params: params: expected a VehicleParams (auvtrack.load_vehicle), "
                                f"got {describe(params)}")
    P = np.zeros(PARAMS_SIZE)
    P[0:9] = np.asarray(params.M, float).ravel()
    P[9:18] = np.asarray(params.J, float).ravel()
    P[18:27] = np.asarray(params.M_inv, float).ravel()
    P[27:36] = np.asarray(params.J_inv, float).ravel()
    P[36:45] = np.asarray(params.added_mass, float).ravel()
    P[45] = float(params.mass)
    P[46] = float(params.W)
    P[47] = float(params.B)
    P[48] = float(params.rho) * float(params.volume)
    P[49:52] = np.asarray(params.r_B, float)
    P[52:58] = np.asarray(params.linear_damping, float)
    P[58:64] = np.asarray(params.quadratic_damping, float)
    blocks = P[0:45].reshape(5, 3, 3)
    P[P_DIAGONAL] = 1.0 if not np.any(blocks[:, ~np.eye(3, dtype=bool)]) else 0.0
    return P


def pack_gains(gains) -> NDArray[np.float64]:
    """Pack a :class:`~auvtrack.control.GeometricGains` (linear or log shaping; quadratic
    or saturated position potential).

    Examples
    --------
    >>> from auvtrack.control import GeometricGains, LogShaping
    >>> G = pack_gains(GeometricGains(K=[1, 2, 3], L_nu=10, L_omega=1, N=5, shaping=LogShaping(0.5)))
    >>> G[:3].tolist(), G[30:32].tolist()
    ([1.0, 2.0, 3.0], [1.0, 0.5])
    """
    from ..control.gains import GeometricGains, LinearShaping, LogShaping, QuadraticPotential, SaturatedPotential

    if not isinstance(gains, GeometricGains):
        raise ArgumentTypeError(f"kernels: pack_gains: gains: expected a GeometricGains (auvtrack.control), "
                                f"got {describe(gains)}")
    G = np.zeros(GAINS_SIZE)
    G[0:3] = np.asarray(gains.K, float)
    G[3:12] = np.asarray(gains.L_nu, float).ravel()
    G[12:21] = np.asarray(gains.L_omega, float).ravel()
    G[21:30] = np.asarray(gains.N, float).ravel()
    sh = gains.shaping
    if isinstance(sh, LinearShaping):
        G[30], G[31] = 0.0, 1.0
    elif isinstance(sh, LogShaping):
        G[30], G[31] = 1.0, float(sh.scale)
    else:
        raise NotCompiledError(f"kernels: shaping {type(sh).__name__} is not compiled; expected LinearShaping "
                                  "or LogShaping")
    pot = getattr(gains, "potential", None)
    if pot is None or type(pot) is QuadraticPotential:
        G[32], G[33] = 0.0, 1.0
    elif type(pot) is SaturatedPotential:
        G[32], G[33] = 1.0, float(pot.scale)
    else:
        raise NotCompiledError(f"kernels: position potential {type(pot).__name__} is not compiled; expected "
                                  "QuadraticPotential or SaturatedPotential")
    return G


def _pack_sinusoid(out: NDArray, i: int, s) -> None:
    out[i:i + 5] = (s.amplitude, s.frequency, s.phase, s.offset, s.rate)


def pack_reference(trajectory) -> NDArray[np.float64]:
    """Pack a reference: :class:`~auvtrack.trajectories.StationKeeping`,
    :class:`~auvtrack.trajectories.ConstantTwist` or a
    :class:`~auvtrack.trajectories.CurveTrajectory` on a :class:`Helix` or
    :class:`FigureEight` (e.g. :func:`~auvtrack.trajectories.helix_with_attitude`).

    Examples
    --------
    >>> from auvtrack.trajectories import helix_with_attitude
    >>> pack_reference(helix_with_attitude())[:4].tolist()
    [2.0, 0.0, 3.0, 0.13333333333333333]
    """
    from ..trajectories.constant_twist import ConstantTwist
    from ..trajectories.curves import CurveTrajectory, FigureEight, Helix
    from ..trajectories.station import StationKeeping

    out = np.zeros(REF_SIZE)
    if isinstance(trajectory, StationKeeping):
        out[0] = REF_STATION
        out[1:4] = trajectory.p_n
        out[4:13] = np.asarray(trajectory.R_nr, float).ravel()
    elif isinstance(trajectory, ConstantTwist):
        out[0] = REF_TWIST
        out[1:4] = trajectory.p0_n
        out[4:13] = np.asarray(trajectory.R0_nr, float).ravel()
        out[13:16] = trajectory.nu_r0
        out[16:19] = trajectory.omega_r
    elif isinstance(trajectory, CurveTrajectory):
        out[0] = REF_CURVE
        c = trajectory.curve
        if type(c) is Helix:
            out[1] = CURVE_HELIX
            out[2:9] = (c.radius, c.angular_rate, c.climb_rate, c.center[0], c.center[1], c.z0, c.phase)
        elif type(c) is FigureEight:
            out[1] = CURVE_FIGURE_EIGHT
            out[2:9] = (c.amplitude_x, c.amplitude_y, c.angular_rate, c.center[0], c.center[1], c.center[2],
                        c.depth_amplitude)
        else:
            raise NotCompiledError(f"kernels: curve {type(c).__name__} is not compiled; expected Helix or "
                                      "FigureEight")
        _pack_sinusoid(out, 10, trajectory.roll)
        _pack_sinusoid(out, 15, trajectory.pitch)
        if trajectory.yaw is None:
            out[20] = 0.0
        else:
            out[20] = 1.0
            _pack_sinusoid(out, 21, trajectory.yaw)
        out[26] = trajectory.yaw_offset
        out[27], out[28] = math.cos(trajectory.yaw_offset), math.sin(trajectory.yaw_offset)
    else:
        raise NotCompiledError(
            f"kernels: trajectory {type(trajectory).__name__} is not compiled; expected StationKeeping, "
            "ConstantTwist or CurveTrajectory (Helix/FigureEight)")
    return out


def reference_is_analytic(trajectory) -> bool:
    """Whether the loop evaluates ``trajectory`` itself (:func:`pack_reference` packs it);
    any other :class:`~auvtrack.trajectories.Trajectory` runs on a sampled table
    (:func:`sample_reference_table`). Raises NotCompiledError for an object that is not a
    Trajectory."""
    from ..trajectories.base import Trajectory

    try:
        pack_reference(trajectory)
    except NotCompiledError:
        if not isinstance(trajectory, Trajectory):
            raise NotCompiledError(f"kernels: trajectory {type(trajectory).__name__} is not compiled; expected an "
                                   "auvtrack.trajectories.Trajectory") from None
        return False
    return True


def sample_reference_table(trajectory, period: float, k0: int, k1: int) -> NDArray[np.float64]:
    """``trajectory.sample(k * period)`` for ``k = k0 .. k1`` (inclusive), one row of
    :data:`REF_ROW` each, shape ``(k1 - k0 + 1, REF_ROW)``.

    In the zero-order-hold loop the controller, the compensator and the recorder read the
    reference only at the control instants ``t_k = k T`` (``simulate`` samples it there and
    holds the sample over the period), so the table is the reference the numpy loop sees,
    number for number: same call, same ``t = k * period``. Memory: 192 bytes per control
    instant (docs/kernels.md).

    Examples
    --------
    >>> from auvtrack.trajectories import AttitudeFlip
    >>> import numpy as np
    >>> flip = AttitudeFlip(np.zeros(3), np.eye(3), np.array([1.0, 0.0, 0.0]), 5.0)
    >>> tab = sample_reference_table(flip, 0.01, 0, 100)
    >>> tab.shape, bool(np.array_equal(tab[50, 3:12], flip.sample(50 * 0.01).R_nr.ravel()))
    ((101, 24), True)
    """
    k0, k1 = int(k0), int(k1)
    out = np.empty((max(k1 - k0 + 1, 0), REF_ROW))
    for i, k in enumerate(range(k0, k1 + 1)):
        s = trajectory.sample(k * period)  # t = k * period, as simulate's loop
        row = out[i]
        row[0:3] = s.p_n
        row[3:12] = np.ravel(s.R_nr)
        row[12:15] = s.nu_r0
        row[15:18] = s.omega_r
        row[18:21] = s.dnu_r0
        row[21:24] = s.domega_r
    return out


def pack_state(state) -> NDArray[np.float64]:
    """``[p_n, R_nb (row-major), nu_b, omega_b]`` from a :class:`~auvtrack.sim.VehicleState`
    (or any 4-tuple of arrays), length 18 (packed as given: no re-projection)."""
    try:
        p, R, nu, om = state
        parts = [real_array(x).ravel() for x in (p, R, nu, om)]
    except (TypeError, ValueError):
        raise ArgumentTypeError(f"kernels: pack_state: state: expected a VehicleState or (p_n, R_nb, nu_b, omega_b), "
                                f"got {describe(state)}") from None
    if [a.size for a in parts] != [3, 9, 3, 3]:
        raise ParameterError(f"kernels: pack_state: state: expected sizes [3, 9, 3, 3], got {[a.size for a in parts]}")
    return np.concatenate(parts).astype(float)


def pack_current(current) -> tuple[bool, NDArray[np.float64]]:
    """``(has_current, v_c_n)`` from ``None``, a 3-vector or a
    :class:`~auvtrack.disturbances.ConstantCurrent` (steady, uniform: ``a_c = 0``)."""
    from ..disturbances.currents import ConstantCurrent

    if current is None:
        return False, np.zeros(3)
    if isinstance(current, ConstantCurrent):
        v = np.asarray(current.v_c_n, dtype=float)
    elif callable(current):
        raise NotCompiledError(f"kernels: current {type(current).__name__} is not compiled; expected None, a "
                                  "NED 3-vector or a ConstantCurrent")
    else:
        try:  # real numbers only: np.asarray("1", dtype=float) is 1.0
            v = real_array(current)
        except TypeError:
            raise ArgumentTypeError(f"kernels: current: expected a finite NED 3-vector or a ConstantCurrent, "
                                    f"got {describe(current)}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ParameterError(f"kernels: current: expected a finite NED 3-vector or a ConstantCurrent, "
                             f"got {describe(current)}")
    return True, np.array(v, dtype=float)


# ---------------------------------------------------------------------------------
# the full loop (kernels._loop): thrusters, environment, noise
# ---------------------------------------------------------------------------------

#: Environment vector ``E`` of the full loop::
#:
#:     [0] current (0 none, 1 constant, 2 Gauss-Markov, 3 depth profile: in D)  [1:4] constant v_c_n
#:     [4] GM grid step  [5] 1 if there is a disturbance wrench (its parts in D)
#:     [12] compensator (0 none, 1 momentum observer, 2 PaperRejection with the generator,
#:          3 PaperRejection with observer estimates)  [13] k_F  [14] k_T
#:     [16:45] the paper's force channel, [45:74] its torque channel, each: P^1/2 (9), P^-1/2 (9),
#:          eps, kappa, zeta (3), eta_bar(0) = P^1/2 phi_bar(0) (3), Xi_bar(0) (3)
ENV_SIZE = 80

#: fixed columns of a full-loop row (``_loop``); ``thrust`` takes the next n columns
FULL_COLUMNS: dict[str, tuple[int, int]] = {}
_i = 0
for _name, _w in [("t", 1), ("p_n", 3), ("R_nb", 9), ("nu_b", 3), ("omega_b", 3), ("force_demand_b", 3),
                  ("torque_demand_b", 3), ("force_b", 3), ("torque_b", 3), ("phi_comp", 3), ("tau_comp", 3),
                  ("saturated", 1), ("dissipated", 1), ("V", 1), ("dissipation", 1), ("x", 3), ("v", 3), ("w", 3),
                  ("position_error", 1), ("attitude_error", 1), ("ref_p_n", 3), ("ref_R_nr", 9), ("ref_nu_r0", 3),
                  ("ref_omega_r", 3), ("V_dot", 1), ("phi_u", 3), ("tau_u", 3), ("Q", 9)]:
    FULL_COLUMNS[_name] = (_i, _w)
    _i += _w
FULL_FIXED = _i  # 86


#: The carry of a run between two segments of the loop (``_loop._run_full``), a float vector
#: of ``CARRY_FIXED + n_thrusters``::
#:
#:     [0:18] state p_n, R_nb (row-major), nu_b, omega_b (pack_state's layout)
#:     [18:36] compensator states   [36] dissipated energy   [37] the trapezoid's previous rate
#:     [38] last check sample outside the tolerances   [39] check samples so far   [40] peak |x|
#:     [41] last |x|   [42] last attitude error   [43] V(0)   [44] last V   [45] last time
#:     [46] next control instant k   [47] diverged   [48] started   [49] finished
#:     [50:58] the controller's state (kernels._rivals, rival_packing.STATE_SLOTS)
#:     [58:58+n] thruster states
C_STATE, C_COMP, C_DISSIPATED, C_DISS_PREV, C_LAST_OUT, C_N_CHECK, C_PEAK_PE = 0, 18, 36, 37, 38, 39, 40
C_FINAL_PE, C_FINAL_ATT, C_V0, C_V_LAST, C_T_LAST, C_K, C_DIVERGED, C_STARTED, C_DONE = 41, 42, 43, 44, 45, 46, 47, 48, 49
C_CTRL, CTRL_SLOTS = 50, 8  # CTRL_SLOTS == rival_packing.STATE_SLOTS (tested)
CARRY_FIXED = C_CTRL + CTRL_SLOTS


def new_carry(initial, n_thrusters: int) -> NDArray[np.float64]:
    """The carry of a run that has not started: the initial state, the rest zero (the loop
    sets the compensator's initial state and its bookkeeping at ``k = 0``)."""
    c = np.zeros(CARRY_FIXED + int(n_thrusters))
    c[:STATE_SIZE] = pack_state(initial)
    return c


def pack_actuators(actuators) -> tuple:
    """The thruster tuple ``(ai, B, pinv, lo, hi, tau, Hz, Gz, hz, c, r, rinv, table, dgemv,
    dims, consts, trans)`` of the full loop from ``None``/:class:`~auvtrack.actuators.IdealActuation`
    (``ai[0] = 0``) or a :class:`~auvtrack.actuators.ThrusterActuators` with the clipped
    pseudo-inverse (``ai[0] = 1``) or the saturating allocation (``ai[0] = 2``, <= 10
    thrusters: its precomputed table of ``2^n`` subproblem inverses is used as is).
    ``ai = [mode, n, has_lag, max_iter, exact_box]`` (int64); the last four, BLAS ``dgemv``
    and its arguments (:func:`auvtrack.kernels.blas.gemv_args`)."""
    from ..actuators import IdealActuation, PseudoInverseAllocator, SaturatingAllocator, ThrusterActuators
    from .blas import gemv_args

    z1, z2 = np.zeros(0), np.zeros((0, 0))
    if actuators is None or type(actuators) is IdealActuation:
        return (np.array([0, 0, 0, 0, 1], dtype=np.int64), np.zeros((6, 0)), np.zeros((0, 6)), z1, z1, z1, z2,
                np.zeros((0, 6)), z1, z1, z1, z1, np.zeros((1, 0, 0))) + gemv_args(0)
    if type(actuators) is not ThrusterActuators:
        raise NotCompiledError(f"kernels: actuators {type(actuators).__name__} are not compiled; expected "
                                  "IdealActuation or ThrusterActuators")
    B = np.ascontiguousarray(actuators._B, dtype=float)
    n = B.shape[1]
    lo = np.array(actuators.thrust_min, dtype=float)
    hi = np.array(actuators.thrust_max, dtype=float)
    tau_src = actuators._tau
    tau = np.ones(n) if tau_src is None else np.array(tau_src, dtype=float)
    lag = 0 if tau_src is None else 1
    al = actuators.allocator
    if type(al) is PseudoInverseAllocator:
        if not al.clip:
            raise NotCompiledError("kernels: an unclipped pseudo-inverse allocation is not compiled")
        return (np.array([1, n, lag, 0, 1], dtype=np.int64), B, np.ascontiguousarray(al.pinv, dtype=float), lo, hi, tau,
                np.zeros((n, n)), np.zeros((n, 6)), np.zeros(n), np.zeros(n), np.ones(n), np.ones(n),
                np.zeros((1, n, n))) + gemv_args(n)
    if type(al) is not SaturatingAllocator:
        raise NotCompiledError(f"kernels: allocator {type(al).__name__} is not compiled")
    if al._table is None:
        raise NotCompiledError(f"kernels: saturating allocation of {n} thrusters (> 10) is not compiled "
                                  "(no precomputed subproblem table)")
    ai = np.array([2, n, lag, int(al.max_iter), 1 if al._exact_box else 0], dtype=np.int64)
    f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
    return (ai, B, f(al.pinv), lo, hi, tau, f(al._Hz), f(al._Gz), f(al._hz), f(al._c), f(al._r), f(al._rinv),
            f(al._table)) + gemv_args(n)


#: Width of a row of the disturbance array ``D`` (:func:`pack_disturbance`).
DIST_WIDTH = 72
DIST_CONSTANT_WRENCH, DIST_WORLD_FORCE, DIST_STEPS, DIST_SINUSOID, DIST_TETHER, DIST_INTERNAL_MODEL = 1, 2, 3, 4, 5, 6


def pack_disturbance(disturbance=None, current=None) -> NDArray[np.float64]:
    """The array ``D`` (rows of :data:`DIST_WIDTH` floats) the loop evaluates at every stage:
    the disturbance wrench's parts and a depth-profile current. Raises NotCompiledError for
    parts it does not know (e.g. a user-defined class)::

        row 0 (header): [0] number of parts P, [1] 1 if the current is a depth profile,
                        [2] its first row, [3] its number of depths N
        rows 1..P, one part each, [0] = kind:
          1 ConstantWrench      [1:4] force_b, [4:7] torque_b
          2 ConstantWorldForce  [1:4] force_n, [4:7] torque_b
          3 StepWrench          [1] first row of its steps, [2] their number;
                                a step row: [0] t_i, [1:4] force_b, [4:7] torque_b
          4 SinusoidWrench      [1:4] force amplitude, [4:7] torque amplitude, [7] frequency,
                                [8] phase, [9:12] bias force, [12:15] bias torque
          5 TetherDrag          [1:4] attachment_b, [4] 0.5 rho C_d d L
          6 InternalModelDisturbance  [1] b amplitude, [2] b frequency, [3] scale; the force
                                channel from [4], the torque channel from [36], each: zeta (3),
                                eps, kappa, Xi0 (3), eta_bar0 (3), (eps I + hat(zeta))^-1 (9),
                                P^-1/2 (9), the transient's e0 (3)
        depth rows: [0] depth, [1:4] v_c_n, [4:7] slope to the next depth (0 in the last)

    A SumOfWrenches contributes its parts in order (nested sums flattened); a single
    disturbance is one part.
    """
    from ..disturbances.currents import DepthProfileCurrent
    from ..disturbances.internal_model import InternalModelDisturbance
    from ..disturbances.wrenches import (ConstantWorldForce, ConstantWrench, SinusoidWrench, StepWrench,
                                         SumOfWrenches, TetherDrag)

    parts: list = []

    def flatten(d):
        if type(d) is SumOfWrenches:
            for q in d.parts:
                flatten(q)
        else:
            parts.append(d)

    if disturbance is not None:
        flatten(disturbance)
    rows = [np.zeros(DIST_WIDTH) for _ in range(1 + len(parts))]
    extra: list = []
    first_extra = 1 + len(parts)
    for j, d in enumerate(parts, start=1):
        r = rows[j]
        if type(d) is ConstantWrench:
            r[0], r[1:4], r[4:7] = DIST_CONSTANT_WRENCH, d.force_b, d.torque_b
        elif type(d) is ConstantWorldForce:
            r[0], r[1:4], r[4:7] = DIST_WORLD_FORCE, d.force_n, d.torque_b
        elif type(d) is StepWrench:
            r[0], r[1], r[2] = DIST_STEPS, first_extra + len(extra), len(d.times)
            for t_i, f_i, q_i in zip(d.times, d.forces_b, d.torques_b):
                e = np.zeros(DIST_WIDTH)
                e[0], e[1:4], e[4:7] = t_i, f_i, q_i
                extra.append(e)
        elif type(d) is SinusoidWrench:
            r[0], r[1:4], r[4:7], r[7], r[8] = DIST_SINUSOID, d.force_amplitude, d.torque_amplitude, d.frequency, d.phase
            r[9:12], r[12:15] = d.bias_force, d.bias_torque
        elif type(d) is TetherDrag:
            r[0], r[1:4], r[4] = DIST_TETHER, d.attachment_b, d._k
        elif type(d) is InternalModelDisturbance:
            r[0], r[1], r[2], r[3] = DIST_INTERNAL_MODEL, d.b_amplitude, d.b_frequency, d.scale
            for o, ch, e0 in ((4, d.model.force, d.transient_force), (36, d.model.torque, d.transient_torque)):
                r[o:o + 3], r[o + 3], r[o + 4], r[o + 5:o + 8] = ch.zeta, ch.eps, ch.kappa, ch.Xi0
                r[o + 8:o + 11], r[o + 11:o + 20] = ch.eta_bar0, np.ravel(ch._resolvent)
                r[o + 20:o + 29], r[o + 29:o + 32] = np.ravel(ch._sqrtP_inv), e0
        else:
            raise NotCompiledError(f"kernels: disturbance {type(d).__name__} is not compiled; expected None, "
                                   "ConstantWrench, ConstantWorldForce, StepWrench, SinusoidWrench, TetherDrag, "
                                   "InternalModelDisturbance or a SumOfWrenches of them")
    rows[0][0] = len(parts)
    if type(current) is DepthProfileCurrent:
        rows[0][1:4] = 1.0, first_extra + len(extra), len(current.depths)
        for i, z in enumerate(current.depths):
            e = np.zeros(DIST_WIDTH)
            e[0], e[1:4] = z, current.velocities_n[i]
            if i < len(current.depths) - 1:
                e[4:7] = current._slope[i]
            extra.append(e)
    return np.ascontiguousarray(np.stack(rows + extra))


def pack_environment(current=None, disturbance=None, compensator=None):
    """``(E, gm_vel, gm_slope, D)`` for the full loop: the current (None, a NED vector,
    ConstantCurrent, GaussMarkovCurrent: its pre-drawn path, or DepthProfileCurrent: in
    ``D``), the disturbance wrench (:func:`pack_disturbance`) and the compensator (None,
    ObserverCompensation or PaperRejection, eq. (25)-(30), with either estimates). Raises
    NotCompiledError for anything else."""
    from ..control.observer import ObserverCompensation
    from ..control.rejection import PaperRejection
    from ..disturbances.currents import ConstantCurrent, DepthProfileCurrent, GaussMarkovCurrent

    E = np.zeros(ENV_SIZE)
    gm_vel = np.zeros((1, 3))
    gm_slope = np.zeros((1, 3))
    if isinstance(current, GaussMarkovCurrent) and type(current) is GaussMarkovCurrent:
        E[0] = 2.0
        E[4] = float(current.step)
        gm_vel = np.ascontiguousarray(current.velocity_path, dtype=float)
        gm_slope = np.ascontiguousarray(current._slope, dtype=float)
    elif type(current) is DepthProfileCurrent:
        E[0] = 3.0
    elif current is not None:
        if not (current.__class__ is ConstantCurrent or not callable(current)):
            raise NotCompiledError(f"kernels: current {type(current).__name__} is not compiled; expected None, a "
                                      "NED 3-vector, ConstantCurrent, GaussMarkovCurrent or DepthProfileCurrent")
        has, v = pack_current(current)
        E[0] = 1.0
        E[1:4] = v
    D = pack_disturbance(disturbance, current)
    E[5] = 1.0 if D[0, 0] > 0 else 0.0
    if compensator is not None:
        if type(compensator) is ObserverCompensation:
            E[12] = 1.0
        elif type(compensator) is PaperRejection:
            E[12] = 2.0 if compensator.observer is None else 3.0
            for o, ch in ((16, compensator.model.force), (45, compensator.model.torque)):
                E[o:o + 9], E[o + 9:o + 18] = np.ravel(ch.sqrtP), np.ravel(ch._sqrtP_inv)
                E[o + 18], E[o + 19], E[o + 20:o + 23] = ch.eps, ch.kappa, ch.zeta
                E[o + 23:o + 26], E[o + 26:o + 29] = ch.eta_bar0, ch.Xi0
        else:
            raise NotCompiledError(f"kernels: compensator {type(compensator).__name__} is not compiled; expected "
                                      "None, ObserverCompensation or PaperRejection")
        if compensator.observer is not None:
            E[13] = float(compensator.observer.k_F)
            E[14] = float(compensator.observer.k_T)
    return E, gm_vel, gm_slope, D


def pack_noise(noise, n_samples: int) -> NDArray[np.float64]:
    """The scaled normals ``(n_samples, 12)`` a fresh ``noise.sampler()`` would draw, one
    row per control instant (``n_p, n_theta, n_nu, n_omega``); ``(0, 12)`` without noise.
    ``n_samples``: an integer in [0, 1e9] (not "3", not True)."""
    from ..sim.simulate import _MAX_STEPS
    from ..validation import as_int

    n_samples = as_int("kernels: pack_noise: n_samples", n_samples, minimum=0, maximum=_MAX_STEPS)
    return noise_stream(noise)(n_samples)


def noise_stream(noise):
    """``draw(m) -> (m, 12)``: the next ``m`` rows of scaled normals of one fresh
    ``noise.sampler()`` (consecutive draws continue the same stream, so a run drawn piece
    by piece sees the numbers of one draw); ``(0, 12)`` without noise."""
    if noise is None:
        return lambda m: np.zeros((0, 12))
    from ..disturbances.noise import MeasurementNoise

    if type(noise) is not MeasurementNoise:
        raise NotCompiledError(f"kernels: noise {type(noise).__name__} is not compiled; expected "
                                  "MeasurementNoise")
    s = noise.sampler()
    return lambda m: np.ascontiguousarray(s._rng.standard_normal((int(m), 12)) * s._std)
