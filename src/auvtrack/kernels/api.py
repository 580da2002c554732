"""Python front ends of the compiled closed loop: validation, packing, allocation.

:func:`run_zoh` mirrors :func:`auvtrack.sim.simulate` (sampled mode, ideal actuation,
no disturbance hooks) and :func:`run_zoh_batch` runs many initial states in parallel,
both on the full compiled loop (:mod:`auvtrack.kernels._loop`) with ideal actuation. Both
return plain arrays; the column layout is :data:`auvtrack.kernels.packing.RECORD_COLUMNS`.

The full loop (thrusters, observer, disturbance wrench, currents, noise), from
:mod:`auvtrack.kernels.compiled`:

* ``kernel_supports(run) -> (bool, reason)`` for a ``build_run`` Run or a mapping of
  components;
* ``simulate_compiled(plant, controller, trajectory, initial, duration, **simulate_kwargs)``
  -> the :class:`~auvtrack.sim.SimulationResult` of ``simulate`` (all schema variables),
  ``metadata["path"] = "compiled"``, ``metadata["run_wall_time_s"]``;
* ``run_scenario_compiled(sc, progress=None, *, controller_type=None, ideal_actuation=False,
  fallback=True)``: ``run_scenario`` on the kernel when supported, else on ``simulate``
  (``path = "reference"``);
* ``run_compiled_batch(...)``: N initial states in parallel;
* ``simulate_compiled_chunks(..., chunk_records=...)`` / ``run_scenario_compiled_chunks(sc, chunk_records)``:
  the same run as consecutive SimulationResult pieces (memory per piece).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import ArgumentTypeError, NotCompiledError, describe
from ..sim.simulate import _MAX_SAMPLES, _MAX_STEPS, check_components
from ..validation import is_iterable
from .compiled import (kernel_supports, run_compiled_batch, run_scenario_compiled,  # noqa: F401
                       run_scenario_compiled_chunks, simulate_compiled, simulate_compiled_chunks)
from .packing import RECORD_COLUMNS, RECORD_SIZE, SUMMARY_FIELDS, SUMMARY_SIZE, new_carry, pack_params, pack_state

__all__ = ["MAX_BATCH_STEPS", "KernelRun", "KernelBatch", "run_zoh", "run_zoh_batch", "loop_timing", "kernel_supports",
           "simulate_compiled", "run_scenario_compiled", "run_compiled_batch", "simulate_compiled_chunks",
           "run_scenario_compiled_chunks"]


@dataclass(frozen=True)
class KernelRun:
    """Result of :func:`run_zoh`: ``records`` (n, RECORD_SIZE) and the summary vector."""

    records: NDArray[np.float64]
    summary: NDArray[np.float64]
    status: str

    def __post_init__(self) -> None:  # summary=None had raised AttributeError later; any status had passed
        from ..validation import shaped_array

        r = self.records
        if not (isinstance(r, np.ndarray) and r.ndim == 2 and r.shape[1] == RECORD_SIZE and r.dtype.kind == "f"):
            raise ArgumentTypeError(f"KernelRun.records: expected a float array of shape (n, {RECORD_SIZE}), got "
                                    f"{describe(r)}")
        object.__setattr__(self, "summary", shaped_array("KernelRun.summary", self.summary, (SUMMARY_SIZE,)))
        if not isinstance(self.status, str) or self.status not in ("completed", "diverged"):
            raise ArgumentTypeError(f"KernelRun.status: expected 'completed' or 'diverged', got {describe(self.status)}")

    def __getattr__(self, name):  # columns by name: run.t, run.p_n, run.R_nb (n, 3, 3), ...
        cols = RECORD_COLUMNS
        if name in cols:
            s, w = cols[name]
            a = self.records[:, s:s + w]
            if w == 1:
                return a[:, 0]
            return a.reshape(-1, 3, 3) if w == 9 else a
        raise AttributeError(name)

    def summary_dict(self) -> dict[str, float]:
        return dict(zip(SUMMARY_FIELDS, self.summary.tolist()))


@dataclass(frozen=True)
class KernelBatch:
    """Result of :func:`run_zoh_batch`: ``summaries`` (N, SUMMARY_SIZE) and, with
    ``decimate``, ``records`` (N, n, RECORD_SIZE) (NaN after a divergence)."""

    summaries: NDArray[np.float64]
    records: NDArray[np.float64] | None

    def __getattr__(self, name):  # summary fields by name: batch.settling_time, ...
        if name in SUMMARY_FIELDS:
            return self.summaries[:, SUMMARY_FIELDS.index(name)]
        raise AttributeError(name)


MAX_BATCH_STEPS = _MAX_STEPS
"""Most vehicle-steps (vehicles x integration steps of each) of one batch call
(:func:`run_zoh_batch`, :func:`~auvtrack.kernels.run_compiled_batch`): one run's own limit
(``sim.simulate._MAX_STEPS``, ~10 minutes on one core compiled). A batch runs inside numba
from start to end, where no signal handler (Ctrl-C, an alarm) and no progress callback
runs, so one call may last no longer than the longest single run; a larger study is split
into calls (as ``auvtrack study`` does)."""


def _timing(duration, dt, control_rate, record_dt, *, max_samples: int | None = _MAX_SAMPLES):
    """``(period, dt, n_sub, n_periods, rec_every)`` of a compiled run, from ``simulate``'s
    own check (:func:`~auvtrack.sim.simulate.run_timing`, with its sample and step caps;
    a batch's vehicles each have a single run's limits). Continuous control is not compiled."""
    from ..sim.simulate import run_timing

    if control_rate is None:
        raise NotCompiledError("kernels: only sampled (zero-order-hold) control is compiled; expected a "
                               "control_rate")
    tm = run_timing(duration, dt, control_rate, record_dt, max_samples=max_samples)
    return tm.period, tm.dt, tm.n_sub, tm.n_periods, tm.rec_every


def _tolerances(position_tolerance, attitude_tolerance_deg) -> tuple[float, float]:
    """The settling tolerances [m], [rad] of a compiled run: finite positive numbers."""
    from ..validation import as_float

    return (as_float("position_tolerance", position_tolerance, positive=True),
            math.radians(as_float("attitude_tolerance_deg", attitude_tolerance_deg, positive=True)))


loop_timing = _timing


def _initial(fn: str, initial):
    """A VehicleState from a VehicleState or a 4-sequence (checked by VehicleState.make)."""
    from ..sim.simulate import check_initial

    return check_initial(fn, initial)


def _ideal_loop_arrays(plant, controller, trajectory, current, period, n_periods):
    """What the full loop needs for ideal actuation, no compensator, no noise."""
    from .compiled import reference_arrays
    from .packing import pack_actuators, pack_environment

    from .rival_packing import pack_controller

    Pp, Pc, G = pack_params(plant), pack_params(controller.params), pack_controller(controller)
    Ref, table = reference_arrays(trajectory, period, n_periods)
    E, gm_vel, gm_slope, D = pack_environment(current, None, None)
    return Pp, Pc, G, Ref, table, E, gm_vel, gm_slope, D, pack_actuators(None)


def run_zoh(plant, controller, trajectory, initial, duration: float, *, dt: float = 0.005,
            control_rate: float = 100.0, record_dt: float | None = None, current=None,
            position_tolerance: float = 0.05, attitude_tolerance_deg: float = 2.0) -> KernelRun:
    """Compiled closed loop, the sampled mode of :func:`auvtrack.sim.simulate`, with ideal
    actuation: the full loop (:func:`auvtrack.kernels.simulate_compiled`'s) without
    thrusters, compensator or noise, writing its compact rows (:data:`RECORD_COLUMNS`).

    ``plant``: :class:`~auvtrack.models.VehicleParams`; ``controller``: a
    :class:`~auvtrack.control.GeometricController` (its ``params`` may differ from the
    plant's); ``trajectory``: any Trajectory (StationKeeping, ConstantTwist, a
    Helix/FigureEight CurveTrajectory in the loop, others sampled at the control instants);
    ``initial``: a :class:`~auvtrack.sim.VehicleState` (or 4-tuple), checked and re-projected
    as :meth:`~auvtrack.sim.VehicleState.make` does (as ``simulate`` and a batch row are); ``current``:
    ``None``, a NED 3-vector or a current the full loop runs (ConstantCurrent,
    GaussMarkovCurrent, DepthProfileCurrent). No step-size check is done (call
    :func:`auvtrack.sim.simulate.check_step_sizes` first if in doubt).
    """
    from ._loop import run_full_kernel

    check_components(plant, controller, trajectory, fn="run_zoh")
    initial = _initial("run_zoh", initial)
    period, dt, n_sub, n_periods, rec_every = _timing(duration, dt, control_rate, record_dt)
    Pp, Pc, G, Ref, table, E, gm_vel, gm_slope, D, act = _ideal_loop_arrays(plant, controller, trajectory, current,
                                                                           period, n_periods)
    out = np.empty((n_periods // rec_every + 1, RECORD_SIZE))  # the loop's compact rows (the first n written)
    summary = np.zeros(SUMMARY_SIZE)
    n = run_full_kernel(Pp, Pc, G, Ref, table, E, gm_vel, gm_slope, D, np.zeros((0, 12)), act, new_carry(initial, 0),
                        0, period, dt, n_sub, n_periods, n_periods, rec_every, out,
                        *_tolerances(position_tolerance, attitude_tolerance_deg), summary)
    status = "diverged" if summary[6] else "completed"
    return KernelRun(out[:n], summary, status)


def pack_initials(initials) -> NDArray[np.float64]:
    """The batch's initial states as a new ``(N, 18)`` array (:func:`pack_state` layout),
    checked and projected as :meth:`auvtrack.sim.VehicleState.make` does for a single run:
    finite numbers, ``R_nb`` within 1e-6 of SO(3), then re-projected onto it (the same SVD,
    row by row bit for bit), so that row ``i`` of a batch is the single run of
    ``initials[i]`` exactly, whatever the input's rounding. ``initials``: an ``(N, 18)``
    array or a sequence of VehicleState (or 4-tuples)."""
    from ..errors import ConfigError, DimensionError, ParameterError, describe
    from ..geometry import project_so3

    from ..validation import real_array

    if isinstance(initials, np.ndarray):
        try:
            X0 = real_array(initials)  # a copy: the caller's array is left alone; not strings
        except TypeError:
            raise ConfigError(f"kernels: initials: expected real numbers, got {describe(initials)}") from None
    elif not is_iterable(initials, sized=True):  # the class dict, a 0-d array, a str
        raise ArgumentTypeError(f"kernels: initials: expected an (N, 18) array or a sequence of VehicleState, "
                                f"got {describe(initials)}")
    else:
        rows = []
        for i, st in enumerate(initials):  # pack_state's layout, from real numbers only
            what = "a VehicleState or (p_n (3,), R_nb (3, 3), nu_b (3,), omega_b (3,))"
            try:
                if isinstance(st, (str, bytes)) or len(st) != 4:
                    raise TypeError
                parts = [real_array(a).ravel() for a in st]
            except TypeError:
                raise ConfigError(f"kernels: initials[{i}]: expected {what}, got {describe(st)}") from None
            if [a.size for a in parts] != [3, 9, 3, 3]:
                raise DimensionError(f"kernels: initials[{i}]: expected {what}, got sizes {[a.size for a in parts]}")
            rows.append(np.concatenate(parts))
        X0 = np.stack(rows) if rows else np.zeros((0, 18))
    if X0.ndim != 2 or X0.shape[1] != 18:
        raise DimensionError(f"kernels: initials: expected shape (N, 18) (p_n, R_nb row-major, nu_b, omega_b), "
                             f"got {X0.shape}")
    bad = ~np.isfinite(X0).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ParameterError(f"kernels: initials[{i}]: expected finite numbers, got {X0[i].tolist()}")
    R = X0[:, 3:12].reshape(-1, 3, 3)
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(1, 2)) if len(R) else np.zeros(0)
    bad = (err > 1e-6) | (np.abs(np.linalg.det(R) - 1.0) > 1e-6 if len(R) else np.zeros(0, bool))
    if bad.any():  # the tolerance of VehicleState.make
        i = int(np.flatnonzero(bad)[0])
        raise ParameterError(f"kernels: initials[{i}].R_nb: expected a rotation matrix (R^T R = I, det R = +1), "
                             f"got {R[i].tolist()}")
    if len(R):
        X0[:, 3:12] = project_so3(R).reshape(-1, 9)
    return np.ascontiguousarray(X0)


def batch_buffers(initials, n_periods: int, rec_every: int, decimate: int | None, width: int, n_sub: int):
    """The packed initial states ``X0`` (N, 18), the record buffer ``(N, rows, width)`` (no
    rows when ``decimate`` is None), the decimation ``d`` and the summary buffer of a batch;
    at most :data:`MAX_BATCH_STEPS` vehicle-steps (``n_periods * n_sub`` steps a vehicle)
    in all, else a ParameterError naming the duration and the vehicles."""
    from ..errors import ParameterError

    X0 = pack_initials(initials)
    N = X0.shape[0]
    if N * n_periods * n_sub > MAX_BATCH_STEPS:  # 1e6 s had run for minutes inside numba, deaf to Ctrl-C
        raise ParameterError(f"kernels: simulation.duration: {N} vehicles x {n_periods * n_sub} integration steps "
                             f"each is {N * n_periods * n_sub} vehicle-steps; expected at most {MAX_BATCH_STEPS:.0e} "
                             "in one batch call (a shorter duration, a larger dt or fewer vehicles a call)")
    if decimate is None:
        return X0, np.empty((N, 0, width)), 1, np.zeros((N, SUMMARY_SIZE))
    from ..errors import ConfigError
    from ..validation import as_int

    try:  # 10**400 overflowed numba's int64 typing; a run has at most _MAX_STEPS samples to thin
        d = as_int("kernels: decimate", decimate, minimum=1, maximum=_MAX_STEPS)
    except ConfigError as exc:
        raise ParameterError(str(exc)) from None
    n_rec = n_periods // rec_every + 1
    if N * ((n_rec - 1) // d + 1) > _MAX_SAMPLES:
        raise ParameterError(f"kernels: decimate = {d}: {N} vehicles x {(n_rec - 1) // d + 1} rows is more than "
                             f"{_MAX_SAMPLES:.0e} samples; expected a larger decimate, fewer vehicles or "
                             "summaries only (decimate=None)")
    return X0, np.full((N, (n_rec - 1) // d + 1, width), np.nan), d, np.zeros((N, SUMMARY_SIZE))


def run_zoh_batch(plant, controller, trajectory, initials, duration: float, *, dt: float = 0.005,
                  control_rate: float = 100.0, record_dt: float | None = None, current=None,
                  decimate: int | None = None, position_tolerance: float = 0.05,
                  attitude_tolerance_deg: float = 2.0) -> KernelBatch:
    """:func:`run_zoh` for ``N`` initial states in parallel (numba ``prange``): the full
    loop's batch (:func:`auvtrack.kernels.run_compiled_batch`) with ideal actuation.

    ``initials``: an array (N, 18) of packed states (:func:`~auvtrack.kernels.packing.pack_state`)
    or a sequence of VehicleState. Settling is judged at every ``record_dt`` as in
    :func:`run_zoh`; with ``decimate = d`` the rows of every ``d``-th record are kept,
    ``records[i] == run_zoh(... initials[i] ...).records[::d]`` exactly. Each vehicle has
    :func:`run_zoh`'s size limits, the call at most :data:`MAX_BATCH_STEPS` vehicle-steps.
    """
    from ._loop import run_full_batch

    check_components(plant, controller, trajectory, fn="run_zoh_batch")
    # a vehicle has run_zoh's limits (sample and step caps), the call MAX_BATCH_STEPS in all
    period, dt, n_sub, n_periods, rec_every = _timing(duration, dt, control_rate, record_dt)
    Pp, Pc, G, Ref, table, E, gm_vel, gm_slope, D, act = _ideal_loop_arrays(plant, controller, trajectory, current,
                                                                           period, n_periods)
    X0, out, d, summaries = batch_buffers(initials, n_periods, rec_every, decimate, RECORD_SIZE, n_sub)
    run_full_batch(Pp, Pc, G, Ref, table, E, gm_vel, gm_slope, D, np.zeros((0, 12)), act, X0, period, dt, n_sub,
                          n_periods, rec_every, d, out, *_tolerances(position_tolerance, attitude_tolerance_deg),
                          summaries)
    return KernelBatch(summaries, out if decimate is not None else None)


def cache_is_warm() -> bool:
    """Whether the compiled loop (``_loop._run_full``) has an entry in numba's on-disk
    cache. Without one, its first call compiles it: about a minute here (cold 43 s,
    docs/performance.md), once per install and machine; ``auvtrack run`` says so first.
    True where numba's cache layout is not the one this reads (nothing is announced)."""
    import os

    from ._loop import _run_full

    try:
        return os.path.exists(_run_full._cache._cache_file._index_path)
    except AttributeError:  # another numba's internals
        return True
