"""Running a study: chunks of runs, compiled batch kernel or numpy reference, serial or Dask.

:func:`run_study` is the library entry point behind ``auvtrack sweep``. A chunk (``chunk_size``
consecutive run indices) is the unit of work, of transfer and of storage: a worker
computes it with :func:`run_chunk` (pure: its numbers depend only on the study and the run
indices) and returns small numpy arrays; the client process alone writes the store
(:class:`~auvtrack.studies.store.StudyStore`), so workers need no shared file system.
"""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ArgumentTypeError, AuvtrackError, ConfigError, NotCompiledError, ResultFileError, describe
from .sampling import (RunSample, build_scenario, grid_cells, grid_level_indices, initial_errors, initial_states,
                       parameter_variable, sample_run, saddle_scenario, saddle_states)
from .store import StudyStore, Var
from .study import INITIAL_PARAMETERS, Study
from ..conventions import NOT_NUMBERS

__all__ = ["run_study", "run_chunk", "run_saddles", "StudyRun", "SUMMARY_VARIABLES", "STATUS_CODES", "PATH_CODES",
           "kernel_support", "study_layout", "chunk_ranges"]

STATUS_CODES = {"completed": 0, "diverged": 1, "failed": 2}
PATH_CODES = {"reference": 0, "compiled": 1}

# name, dtype, units/meaning
SUMMARY_VARIABLES: list[tuple[str, str, str]] = [
    ("seed", "u8", "64-bit fingerprint of the run's SeedSequence(seed, spawn_key=(run,))"),
    ("done", "i1", "1 when the run's chunk is finished"),
    ("cell", "i4", "grid cell index (0 without grid entries)"),
    ("status", "i1", "0 completed, 1 diverged, 2 failed (invalid step sizes or gains)"),
    ("path", "i1", "0 numpy reference simulate(), 1 compiled full-loop batch kernel"),
    ("converged", "i1", "1 when completed and settled within the tolerances"),
    ("settling_time", "f8", "s (NaN: not settled)"),
    ("final_position_error", "f8", "m"),
    ("final_attitude_error_deg", "f8", "deg"),
    ("rms_position_error", "f8", "m"),
    ("rms_attitude_error_deg", "f8", "deg"),
    ("peak_position_error", "f8", "m"),
    ("peak_attitude_error_deg", "f8", "deg"),
    ("peak_force", "f8", "N, largest |force_b| of the applied wrench (= demanded with ideal actuation)"),
    ("peak_torque", "f8", "N m"),
    ("peak_thrust", "f8", "N, largest |thrust| over the thrusters and samples (NaN: ideal actuation)"),
    ("peak_thruster_use", "f8", "1, largest |thrust| / limit on that side (1 = at the limit; NaN: ideal actuation)"),
    ("time_saturated", "f8", "1, fraction of samples where the demanded wrench was out of the thrusters' reach "
                             "(0: ideal actuation)"),
    ("V_initial", "f8", "J, Lyapunov function (14)"),
    ("V_final", "f8", "J"),
    ("final_time", "f8", "s"),
    ("initial_rotation_angle_deg", "f8", "deg, angle of the initial attitude error Q(0)"),
    ("initial_position_error", "f8", "m, |x(0)|"),
]
VECTOR_SUMMARY = [("initial_rotation_axis", "unit axis of Q(0) (log map)")]


def chunk_ranges(n_runs: int, chunk: int) -> list[tuple[int, int]]:
    return [(s, min(n_runs, s + chunk)) for s in range(0, n_runs, chunk)]


# -- which engine ----------------------------------------------------------------------

def kernel_support(run, sc) -> str | None:
    """``None`` when the compiled full loop (:func:`auvtrack.kernels.kernel_supports`:
    thrusters, observer, wrenches, currents, noise, saturated potential) reproduces this
    run, else the reason why not."""
    from .. import kernels

    sim = sc.simulation
    rate = None if sim.control_rate_hz == "continuous" else sim.control_rate_hz
    ok, why = kernels.kernel_supports(run, control_rate=rate, duration=float(sim.duration))
    if not ok:
        return why
    try:
        from ..kernels.api import loop_timing

        loop_timing(sim.duration, sim.dt, rate, sim.record_dt)
    except (NotCompiledError, ValueError, TypeError) as exc:
        return str(exc)
    return None


# -- per-run metrics --------------------------------------------------------------------

def _metrics(t, pe, ae, fb, tb, V, status: str, tol_p: float, tol_a_deg: float) -> dict[str, float]:
    """Summary of one run from its records (the definitions of SimulationResult.summary)."""
    n = len(t)
    nan = math.nan
    if n == 0:
        return dict(settling_time=nan, converged=0)
    pe = np.ascontiguousarray(pe)
    ae = np.degrees(np.ascontiguousarray(ae))
    inside = (pe <= tol_p) & (ae <= tol_a_deg)
    outside = np.nonzero(~inside)[0]
    if len(outside) == 0:
        settle = float(t[0])
    elif outside[-1] == n - 1:
        settle = nan
    else:
        settle = float(t[outside[-1] + 1])
    if status != "completed":
        settle = nan
    fn = np.sqrt(fb[:, 0] ** 2 + fb[:, 1] ** 2 + fb[:, 2] ** 2)
    tn = np.sqrt(tb[:, 0] ** 2 + tb[:, 1] ** 2 + tb[:, 2] ** 2)

    def mx(a):
        a = a[np.isfinite(a)]
        return float(a.max()) if len(a) else nan

    return dict(settling_time=settle, converged=int(status == "completed" and math.isfinite(settle)),
                final_position_error=float(pe[-1]), final_attitude_error_deg=float(ae[-1]),
                rms_position_error=float(np.sqrt(np.mean(pe ** 2))), rms_attitude_error_deg=float(np.sqrt(np.mean(ae ** 2))),
                peak_position_error=mx(pe), peak_attitude_error_deg=mx(ae), peak_force=mx(fn), peak_torque=mx(tn),
                V_initial=float(V[0]), V_final=float(V[-1]), final_time=float(t[-1]))


def _thrust_metrics(thrust, saturated, thrust_max, thrust_min) -> dict[str, float]:
    """Peak thrust, peak thruster use and time saturated from the recorded thrusts
    ((n, n_thrusters)) and saturated flags: the definitions of
    :meth:`~auvtrack.sim.SimulationResult.thruster_use` (NaN / 0 without thrusters)."""
    hi, lo = np.asarray(thrust_max, float), np.asarray(thrust_min, float)
    if len(hi) == 0 or len(thrust) == 0:
        return dict(peak_thrust=math.nan, peak_thruster_use=math.nan, time_saturated=0.0)
    u = np.asarray(thrust, float)
    fwd = np.nan_to_num(np.nanmax(np.maximum(u, 0.0), axis=0))
    rev = np.nan_to_num(np.nanmin(np.minimum(u, 0.0), axis=0))
    use = np.maximum(np.where(hi > 0, fwd / np.where(hi > 0, hi, 1.0), 0.0),
                     np.where(lo < 0, rev / np.where(lo < 0, lo, 1.0), 0.0))
    sat = np.asarray(saturated, float)
    sat = sat[np.isfinite(sat)]
    return _use_fields(fwd, rev, float(sat.mean()) if sat.size else 0.0, float(use.max()))


def _use_fields(peak_forward, peak_reverse, saturated_fraction: float, peak_use: float) -> dict[str, float]:
    peak = max(float(np.max(peak_forward)), float(-np.min(peak_reverse)))
    return dict(peak_thrust=peak, peak_thruster_use=float(peak_use), time_saturated=float(saturated_fraction))


def _thruster_use_fields(use) -> dict[str, float]:
    """The same fields from :class:`~auvtrack.sim.result.ThrusterUse` (``summary().thrusters``)."""
    if use is None:
        return dict(peak_thrust=math.nan, peak_thruster_use=math.nan, time_saturated=0.0)
    return _use_fields(np.asarray(use.peak_forward, float), np.asarray(use.peak_reverse, float),
                       use.saturated_fraction, use.peak_use)


def _metrics_complete(t, pe, ae, fb, tb, V, tol_p: float, tol_a_deg: float) -> dict[str, np.ndarray]:
    """:func:`_metrics` of ``k`` completed runs that have all ``n`` records, at once: ``t,
    pe, ae, V`` (k, n), ``fb, tb`` (k, n, 3); the same numbers bit for bit (each row is
    reduced on its own, in the order of the one-run version)."""
    k, n = pe.shape
    nan = math.nan
    pe = np.ascontiguousarray(pe)
    ae = np.degrees(np.ascontiguousarray(ae))
    outside = ~((pe <= tol_p) & (ae <= tol_a_deg))
    rows = np.arange(k)
    last = n - 1 - np.argmax(outside[:, ::-1], axis=1)  # last sample outside the tolerances
    any_out = outside.any(axis=1)
    settle = np.where(any_out, t[rows, np.minimum(last + 1, n - 1)], t[:, 0])
    settle = np.where(any_out & (last == n - 1), nan, settle)
    fn = np.sqrt(fb[:, :, 0] ** 2 + fb[:, :, 1] ** 2 + fb[:, :, 2] ** 2)
    tn = np.sqrt(tb[:, :, 0] ** 2 + tb[:, :, 1] ** 2 + tb[:, :, 2] ** 2)

    def mx(a):  # the largest finite value of each row, NaN if none
        fin = np.isfinite(a)
        m = np.where(fin, a, -np.inf).max(axis=1)
        return np.where(fin.any(axis=1), m, nan)

    return dict(settling_time=settle, converged=np.isfinite(settle).astype(int), final_position_error=pe[:, -1],
                final_attitude_error_deg=ae[:, -1], rms_position_error=np.sqrt(np.mean(pe ** 2, axis=1)),
                rms_attitude_error_deg=np.sqrt(np.mean(ae ** 2, axis=1)), peak_position_error=mx(pe),
                peak_attitude_error_deg=mx(ae), peak_force=mx(fn), peak_torque=mx(tn), V_initial=V[:, 0],
                V_final=V[:, -1], final_time=t[:, -1])


def _thrust_metrics_complete(thrust, saturated, thrust_max, thrust_min) -> dict[str, np.ndarray]:
    """:func:`_thrust_metrics` of ``k`` runs with all their records at once: ``thrust`` (k, n,
    n_thrusters), ``saturated`` (k, n); the same numbers bit for bit."""
    hi, lo = np.asarray(thrust_max, float), np.asarray(thrust_min, float)
    k = thrust.shape[0]
    if len(hi) == 0 or thrust.shape[1] == 0:
        return dict(peak_thrust=np.full(k, math.nan), peak_thruster_use=np.full(k, math.nan),
                    time_saturated=np.zeros(k))
    fwd = np.nan_to_num(np.nanmax(np.maximum(thrust, 0.0), axis=1))
    rev = np.nan_to_num(np.nanmin(np.minimum(thrust, 0.0), axis=1))
    use = np.maximum(np.where(hi > 0, fwd / np.where(hi > 0, hi, 1.0), 0.0),
                     np.where(lo < 0, rev / np.where(lo < 0, lo, 1.0), 0.0))
    sat = np.asarray(saturated, float)
    fin = np.isfinite(sat)
    cnt = fin.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(cnt > 0, np.where(fin, sat, 0.0).sum(axis=1) / np.maximum(cnt, 1), 0.0)  # 0/1 flags: exact
    return dict(peak_thrust=np.maximum(fwd.max(axis=1), -rev.min(axis=1)), peak_thruster_use=use.max(axis=1),
                time_saturated=frac)


# -- one group of runs sharing plant, controller and reference ------------------------------

# records of one run_compiled_batch call: small enough that malloc reuses the buffer of the
# previous sub-batch (above ~32 MB every call maps fresh pages: measured 1.9 against 1.6 ms of
# CPU per almost_global run) and the worker stays small (peak RSS 310 -> 231 MiB)
_SUB_BATCH_BYTES = 16e6


def _step_size_failures(run, sc, X) -> list[str | None]:
    """Per packed state (rows of ``X``), the step-size error ``simulate`` would raise (None:
    accepted). The check grows with the initial speed, so the group's fastest start is tried
    first."""
    from ..sim.simulate import REFERENCE_SAMPLES, _check_step_sizes, reference_turn

    sim = sc.simulation
    period = 1.0 / sim.control_rate_hz
    ref_speed = float(np.linalg.norm(run.trajectory.sample(0.0).nu_r0))
    comp = run.compensator.rate_bound() if run.compensator is not None else 0.0
    act = float(run.actuators.rate_bound()) if hasattr(run.actuators, "rate_bound") else 0.0
    # the group's reference turns as simulate's check sees it (sim.simulate.check_step_sizes_of_run)
    turn = reference_turn(run.trajectory, sim.duration, min(REFERENCE_SAMPLES, int(sim.duration / period) + 1), period)

    def check(nu):
        try:
            _check_step_sizes(run.plant, run.controller, sim.dt, period, ref_speed + float(np.linalg.norm(nu)) + 0.5,
                              comp, act, period_key="simulation.control_rate_hz", reference_turn=turn)
        except AuvtrackError as exc:
            return str(exc)
        return None

    if len(X) == 0:
        return []
    fastest = max(range(len(X)), key=lambda j: float(np.linalg.norm(X[j, 12:15])))
    if check(X[fastest, 12:15]) is None:
        return [None] * len(X)
    return [check(x[12:15]) for x in X]


def _simulate_group(sc, run, X, engine: str, tol_p, tol_a, keep_every: int, n_samples: int):
    """The runs from the packed initial states ``X`` (n, 18) of one scenario. Returns (rows:
    list[dict], trajectories (n, n_samples, 39) or None, path, message)."""
    from ..kernels.packing import FULL_COLUMNS, FULL_FIXED, RECORD_COLUMNS, RECORD_SIZE

    sim = sc.simulation
    rate = None if sim.control_rate_hz == "continuous" else sim.control_rate_hz
    reason = kernel_support(run, sc) if engine != "reference" else "engine = 'reference'"
    if engine == "compiled" and reason is not None:
        raise ConfigError(f"engine 'compiled': {reason}")
    path = "compiled" if reason is None else "reference"
    n = len(X)
    trajs = np.full((n, n_samples, RECORD_SIZE), np.nan) if keep_every else None
    failed = None
    rows = []
    if path == "compiled":
        from .. import kernels
        from ..kernels.api import loop_timing

        errors = _step_size_failures(run, sc, X)
        ok = [j for j in range(n) if errors[j] is None]
        failed = next((e for e in errors if e is not None), None)
        rows = [dict(status=STATUS_CODES["failed"], converged=0) for _ in range(n)]
        if not ok:
            return rows, trajs, path, failed
        c = {k: s for k, (s, w) in FULL_COLUMNS.items()}
        # FULL_COLUMNS -> the 39 columns of RECORD_COLUMNS (the store's trajectory layout)
        to_record = np.concatenate([np.arange(FULL_COLUMNS[k][0], FULL_COLUMNS[k][0] + w)
                                    for k, (_, w) in RECORD_COLUMNS.items()])
        acts = run.actuators
        hi = np.asarray(getattr(acts, "thrust_max", ()), float) if acts is not None else np.zeros(0)
        lo = np.asarray(getattr(acts, "thrust_min", ()), float) if acts is not None else np.zeros(0)
        n_thr = len(hi)
        _, _, _, n_periods, rec_every = loop_timing(sim.duration, sim.dt, rate, sim.record_dt)
        n_rec = n_periods // rec_every + 1
        sub = max(1, int(_SUB_BATCH_BYTES // (n_rec * (FULL_FIXED + n_thr) * 8)))
        Xok = np.ascontiguousarray(X[ok])
        for a in range(0, len(ok), sub):
            b = kernels.run_compiled_batch(run.plant, run.controller, run.trajectory, Xok[a:a + sub], sim.duration,
                                           dt=sim.dt, control_rate=rate, record_dt=sim.record_dt,
                                           actuators=run.actuators, current=run.current,
                                           disturbance=run.disturbance, compensator=run.compensator, noise=run.noise,
                                           decimate=1, position_tolerance=tol_p, attitude_tolerance_deg=tol_a)
            recs, summ = b.records, b.summaries
            m_all = summ[:, 8].astype(int)
            full = (summ[:, 6] == 0) & (m_all == recs.shape[1])  # completed with every record: all at once
            if full.any():
                r = recs if full.all() else recs[full]  # (a view when every run completed)
                cols = _metrics_complete(r[:, :, c["t"]], r[:, :, c["position_error"]], r[:, :, c["attitude_error"]],
                                         r[:, :, c["force_b"]:c["force_b"] + 3], r[:, :, c["torque_b"]:c["torque_b"] + 3],
                                         r[:, :, c["V"]], tol_p, tol_a)
                cols.update(_thrust_metrics_complete(r[:, :, FULL_FIXED:FULL_FIXED + n_thr], r[:, :, c["saturated"]],
                                                     hi, lo))
                names = list(cols)
                values = [cols[k].tolist() for k in names]
                for q, i in enumerate(np.flatnonzero(full)):
                    row = {k: v[q] for k, v in zip(names, values)}
                    row["status"] = STATUS_CODES["completed"]
                    rows[ok[a + i]] = row
            for i in np.flatnonzero(~full):  # diverged (or short) runs one by one
                m = int(m_all[i])
                r = recs[i, :m]
                status = "diverged" if summ[i, 6] else "completed"
                row = _metrics(r[:, 0], r[:, c["position_error"]], r[:, c["attitude_error"]],
                               r[:, c["force_b"]:c["force_b"] + 3], r[:, c["torque_b"]:c["torque_b"] + 3],
                               r[:, c["V"]], status, tol_p, tol_a)
                row.update(_thrust_metrics(r[:, FULL_FIXED:FULL_FIXED + n_thr], r[:, c["saturated"]], hi, lo))
                row["status"] = STATUS_CODES[status]
                rows[ok[a + i]] = row
            if keep_every:
                for i in range(recs.shape[0]):
                    d = recs[i, :int(m_all[i]):keep_every][:n_samples]
                    trajs[ok[a + i], :len(d)] = d[:, to_record]
            del b, recs
        return rows, trajs, path, failed
    from ..sim.simulate import simulate

    from ..sim.state import VehicleState

    for j, x in enumerate(X):
        st = VehicleState.make(x[0:3], x[3:12].reshape(3, 3), x[12:15], x[15:18])
        try:
            res = simulate(run.plant, run.controller, run.trajectory, st, sim.duration, dt=sim.dt, control_rate=rate,
                           record_dt=sim.record_dt, current=run.current, disturbance=run.disturbance,
                           compensator=run.compensator, noise=run.noise, actuators=run.actuators)
        except AuvtrackError as exc:
            rows.append(dict(status=STATUS_CODES["failed"], converged=0))
            failed = str(exc)
            continue
        status = "completed" if res.status == "completed" else "diverged"
        row = _metrics(res.t, res.position_error, res.attitude_error, res.force_b, res.torque_b, res.V, status, tol_p,
                       tol_a)
        row.update(_thruster_use_fields(res.summary(tol_p, tol_a).thrusters if len(res.t) else None))
        row["status"] = STATUS_CODES[status]
        rows.append(row)
        if keep_every:
            rec = _records_of(res)[::keep_every][:n_samples]
            trajs[j, :len(rec)] = rec
    return rows, trajs, path, failed


def _records_of(res) -> np.ndarray:
    from ..kernels.packing import RECORD_COLUMNS, RECORD_SIZE

    out = np.full((len(res.t), RECORD_SIZE), np.nan)
    for name, (s, w) in RECORD_COLUMNS.items():
        try:
            a = np.asarray(getattr(res, name), float)
        except (AttributeError, KeyError):
            continue
        out[:, s:s + w] = a.reshape(len(res.t), -1)[:, :w]
    return out


def _quiet():
    import contextlib

    @contextlib.contextmanager
    def cm():
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            yield

    return cm()


# -- a chunk ------------------------------------------------------------------------------

def _check_study(name: str, study) -> None:
    """ConfigError unless ``study`` is a :class:`Study` whose sections have their types
    (``model_copy(update=...)`` skips pydantic's validation)."""
    from .study import SaddleSpec, StudyMeta, VarySpec

    if not isinstance(study, Study):
        raise ConfigError(f"{name}: expected a Study (auvtrack.studies.load_study), got {describe(study)}")
    for key, ok, expected in (("study", isinstance(study.study, StudyMeta), "a StudyMeta ([study])"),
                              ("base", isinstance(study.base, dict), "a table (the base scenario)"),
                              ("vary", isinstance(study.vary, list) and all(isinstance(v, VarySpec)
                                                                            for v in study.vary),
                               "a list of VarySpec ([[vary]])"),
                              ("saddles", study.saddles is None or isinstance(study.saddles, SaddleSpec),
                               "None or a SaddleSpec ([saddles])")):
        if not ok:
            raise ConfigError(f"{name}.{key}: expected {expected}, got {describe(getattr(study, key))} (a Study "
                              f"changed with model_copy(update=...), which skips validation?)")


def _check_engine(engine) -> None:
    if not isinstance(engine, str) or engine not in ("auto", "compiled", "reference"):
        raise ConfigError(f"engine: expected 'auto', 'compiled' or 'reference', got {describe(engine)}")


def run_chunk(study: Study, start: int, stop: int, engine: str = "auto", threads: int | None = None) -> dict:
    """Compute runs ``start..stop-1``; returns ``{variable: array}`` (rows in run order)
    and ``_messages`` (failures, one per configuration). Pure: the same arrays for the same
    study and indices, whatever the chunking, the process or the thread count."""
    from ..sim.scenario import build_run
    from ..validation import as_int

    _check_study("run_chunk: study", study)
    _check_engine(engine)
    if threads is not None:
        as_int("threads", threads, minimum=1)
    for what, value in (("start", start), ("stop", stop)):
        if isinstance(value, NOT_NUMBERS) or not isinstance(value, (int, np.integer)):
            raise ConfigError(f"run_chunk: {what}: expected a run index (an integer), got {describe(value)}")
    if not 0 <= start <= stop <= study.n_runs:
        raise ConfigError(f"run_chunk: expected 0 <= start <= stop <= runs = {study.n_runs}, got start = {start}, "
                          f"stop = {stop}")
    if threads is not None:
        try:
            import numba

            numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
        except ImportError:
            pass
    meta = study.study
    cells = grid_cells(study)
    layout = study_layout(study)
    n_samples = layout["n_samples"]
    samples = [sample_run(study, i, cells) for i in range(start, stop)]
    n = len(samples)
    out: dict[str, np.ndarray] = {}
    for name, dtype, _ in SUMMARY_VARIABLES:
        out[name] = np.full(n, np.nan if np.dtype(dtype).kind == "f" else 0, dtype=dtype)
    out["initial_rotation_axis"] = np.full((n, 3), np.nan)
    for v in layout["parameters"]:
        out[v.name] = np.full((n, *v.tail), v.fill if v.fill is not None else np.nan, dtype=v.dtype)
    if meta.trajectories_every:
        out["trajectory"] = np.full((n, n_samples, 39), np.nan)
    messages = []
    groups: dict[tuple, list[int]] = {}
    for j, s in enumerate(samples):
        groups.setdefault(s.config_key(), []).append(j)
    with _quiet():
        for key, members in groups.items():
            s0 = samples[members[0]]
            try:
                sc = build_scenario(study, s0)
                run = build_run(sc)
                X = initial_states(sc, run.trajectory, [samples[j].initial_values for j in members])
            except AuvtrackError as exc:  # a drawn value the scenario refuses: say which run drew it
                raise type(exc)(f"run {s0.index} (grid cell {s0.cell}, seed {s0.seed}): {exc}") from None
            rows, trajs, path, msg = _simulate_group(sc, run, X, engine, meta.position_tolerance,
                                                     meta.attitude_tolerance_deg, meta.trajectories_every, n_samples)
            if msg:
                messages.append(f"grid cell {s0.cell}, run {s0.index}: {msg}")
            for j, row in zip(members, rows):
                for k, v in row.items():
                    out[k][j] = v
            idx = np.asarray(members)
            out["path"][idx] = PATH_CODES[path]
            ang, axis, x0 = initial_errors(run.trajectory, X)
            out["initial_rotation_angle_deg"][idx] = ang
            out["initial_rotation_axis"][idx] = axis
            out["initial_position_error"][idx] = x0
            if trajs is not None:
                out["trajectory"][idx] = trajs
    for j, s in enumerate(samples):
        out["seed"][j] = s.seed
        out["done"][j] = 1
        out["cell"][j] = s.cell
        _store_parameters(study, s, out, j, layout)
    out["_messages"] = messages
    return out


def _store_parameters(study: Study, s: RunSample, out: dict, j: int, layout) -> None:
    for v in study.random_entries:
        out[parameter_variable(v.parameter)][j] = s.random_values[v.parameter]
    if study.grid_entries:
        idx = grid_level_indices(study, s.cell)
        for e, li in zip(study.grid_entries, idx):
            names = [e.parameter] if e.parameter is not None else e.parameters
            for pi, name in enumerate(names):
                val = e.values[li] if e.values is not None else e.levels[li][pi]
                var = parameter_variable(name)
                if layout["grid_kind"][name] == "number":
                    out[var][j] = float(val)
                else:
                    out[var][j] = li


# -- layout -------------------------------------------------------------------------------

def _n_records(sc) -> int:
    sim = sc.simulation
    if sim.control_rate_hz == "continuous":
        period = sim.dt
        rec = sim.record_dt or period * max(1, round(0.01 / period))
    else:
        period = 1.0 / sim.control_rate_hz
        rec = sim.record_dt or period
    return int(round(sim.duration / rec)) + 1


def study_layout(study: Study) -> dict:
    """Store variables of the sampled parameters and the trajectory sample count."""
    from .sampling import RunSample

    cells = grid_cells(study)
    params: list[Var] = []
    grid_kind: dict[str, str] = {}
    for v in study.random_entries:
        name = v.parameter
        if name == "initial.attitude":
            params.append(Var(parameter_variable(name), "f8", ("run", "wxyz"), (4,),
                              attrs={"parameter": name, "meaning": "drawn attitude (error, in frame reference) as a "
                                                                   "unit quaternion w >= 0", "distribution": "haar"}))
        else:
            vec = name in INITIAL_PARAMETERS or any(isinstance(x, tuple) for x in (v.low, v.high, v.mean, v.std))
            params.append(Var(parameter_variable(name), "f8", ("run", "xyz") if vec else ("run",), (3,) if vec else (),
                              attrs={"parameter": name, "distribution": v.distribution, "apply": v.apply}))
    for e in study.grid_entries:
        names = [e.parameter] if e.parameter is not None else e.parameters
        for pi, name in enumerate(names):
            vals = e.values if e.values is not None else [lev[pi] for lev in e.levels]
            number = all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in vals)
            grid_kind[name] = "number" if number else "level"
            if number:
                params.append(Var(parameter_variable(name), "f8", ("run",), attrs={"parameter": name,
                                                                                     "distribution": "grid"}))
            else:
                import json

                params.append(Var(parameter_variable(name), "i4", ("run",), fill=-1, attrs={
                    "parameter": name, "distribution": "grid", "meaning": "index into levels",
                    "levels": json.dumps(vals)}))
    n_samples = 0
    if study.study.trajectories_every:
        d = study.study.trajectories_every
        for c in range(len(cells)):
            sc = build_scenario(study, RunSample(0, 0, c, scenario_values=dict(cells[c])))
            n_samples = max(n_samples, (_n_records(sc) - 1) // d + 1)
    return {"parameters": params, "grid_kind": grid_kind, "n_samples": n_samples, "cells": cells}


def _groups(study: Study) -> dict:
    import json

    from ..kernels.packing import RECORD_COLUMNS

    meta = study.study
    lay = study_layout(study)
    vs = [Var("run", "i8", ("run",), fill=-1)]
    for name, dtype, units in SUMMARY_VARIABLES:
        fill = -1 if name in ("status", "path", "cell") else None
        vs.append(Var(name, dtype, ("run",), fill=fill, attrs={"units": units}))
    vs.append(Var("initial_rotation_axis", "f8", ("run", "xyz"), (3,), attrs={"units": "1"}))
    vs += lay["parameters"]
    if meta.trajectories_every:
        cols = []
        for k, (s, w) in RECORD_COLUMNS.items():
            cols += [k] if w == 1 else [f"{k}_{i}" for i in range(w)]
        vs.append(Var("trajectory", "f8", ("run", "sample", "column"), (lay["n_samples"], 39),
                      attrs={"columns": json.dumps(cols), "every": meta.trajectories_every,
                             "meaning": "decimated records (auvtrack.kernels RECORD_COLUMNS); NaN after the end"}))
    groups = {"": (study.n_runs, meta.chunk_size, vs, {})}
    if study.saddles is not None and study.saddles.enabled:
        n = 3 * len(lay["cells"])
        sv = [Var("case", "i8", ("case",), fill=-1), Var("cell", "i4", ("case",), fill=-1),
              Var("saddle", "i4", ("case",), fill=-1, attrs={"meaning": "1: diag(1,-1,-1), 2: diag(-1,1,-1), "
                                                                         "3: diag(-1,-1,1)"}),
              Var("perturbation_axis", "f8", ("case", "xyz"), (3,)),
              Var("left_saddle", "i1", ("case",), attrs={"meaning": "attitude error fell below 90 deg"}),
              Var("escape_time", "f8", ("case",), attrs={"units": "s, first time the attitude error < 90 deg"})]
        for name, dtype, units in SUMMARY_VARIABLES:
            if name not in ("seed", "cell"):
                sv.append(Var(name, dtype, ("case",), attrs={"units": units}))
        groups["saddles"] = (n, n, sv, {"perturbation_deg": study.saddles.perturbation_deg})
    return groups


# -- saddles ------------------------------------------------------------------------------

def run_saddles(study: Study, engine: str = "auto") -> dict:
    """The three saddle starts of every grid cell (see :func:`~.sampling.saddle_states`)."""
    from ..kernels.packing import RECORD_COLUMNS, pack_state
    from ..sim.scenario import build_run

    _check_study("run_saddles: study", study)
    _check_engine(engine)
    if study.saddles is None or not study.saddles.enabled:
        raise ConfigError("run_saddles: study: has no [saddles] section (or it is disabled)")
    meta = study.study
    cells = grid_cells(study)
    rows: dict[str, list] = {}
    with _quiet():
        for c in range(len(cells)):
            sc = saddle_scenario(study, c)
            run = build_run(sc)
            starts = saddle_states(study, run.trajectory, c)
            X = np.stack([pack_state(st) for st, _, _ in starts])
            res, trajs, path, msg = _simulate_group(sc, run, X, engine, meta.position_tolerance,
                                                    meta.attitude_tolerance_deg, 1, _n_records(sc))
            angs, _, x0s = initial_errors(run.trajectory, X)
            for j, (row, (st, axis, Q)) in enumerate(zip(res, starts)):
                tr = trajs[j]
                ae = np.degrees(tr[:, RECORD_COLUMNS["attitude_error"][0]])
                below = np.flatnonzero(ae < 90.0)
                full = dict(case=3 * c + j, cell=c, saddle=j + 1, perturbation_axis=axis, path=PATH_CODES[path],
                            left_saddle=int(len(below) > 0),
                            escape_time=float(tr[below[0], 0]) if len(below) else math.nan,
                            initial_rotation_angle_deg=float(angs[j]), initial_position_error=float(x0s[j]), done=1,
                            **row)
                for k, v in full.items():
                    rows.setdefault(k, []).append(v)
    return {k: np.asarray(v) for k, v in rows.items()}


# -- the driver ---------------------------------------------------------------------------

@dataclass
class StudyRun:
    """What :func:`run_study` did: the store, how many runs were computed now and before."""

    store: Path
    runs: int
    computed: int
    resumed: int
    wall_time_s: float
    scheduler: str
    messages: list[str] = field(default_factory=list)

    def dataset(self, group: str | None = None):
        from .store import open_results

        return open_results(self.store, group)


def _local_cluster(LocalCluster, n: int):
    """A LocalCluster of ``n`` single-threaded worker processes that ignore SIGINT: they
    are started with SIGINT ignored, which a new Python process keeps (so a Ctrl-C at the
    terminal, sent to the whole process group, reaches this process only, which cancels
    the work and closes the cluster, instead of printing a traceback from every worker)."""
    import signal
    import threading

    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                            silence_logs=40)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def _client(scheduler: str | None):
    """(client, cluster or None, label); ``scheduler``: None/'local' (LocalCluster, one
    single-threaded worker process per core, unless Dask's configuration names a
    scheduler), an address, or 'serial' (no Dask)."""
    if scheduler is not None and not isinstance(scheduler, str):  # 0, b"serial", ["serial"]: distributed's TypeError
        raise ArgumentTypeError(f"scheduler: expected None, 'local', 'serial' or a scheduler address (a string), got "
                                f"{describe(scheduler)}")
    if scheduler == "serial":
        return None, None, "serial"
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError as exc:
        if scheduler in (None, "local"):
            warnings.warn(f"dask.distributed is not installed ({exc}); running serially in this process "
                          f"(pip install 'auvtrack[scale]')", RuntimeWarning, stacklevel=3)
            return None, None, "serial (no dask)"
        raise ConfigError(f"scheduler {describe(scheduler)}: needs dask.distributed: pip install 'auvtrack[scale]'") from None
    if scheduler is None:
        configured = dask.config.get("scheduler-address", None) or dask.config.get("scheduler_address", None)
        if configured:
            scheduler = configured
    if scheduler in (None, "local"):
        n = os.cpu_count() or 1
        cluster = _local_cluster(LocalCluster, n)
        return Client(cluster), cluster, f"local ({n} worker processes)"
    try:
        return Client(scheduler, timeout="20s"), None, scheduler
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"scheduler {describe(scheduler)}: cannot connect ({exc})") from None


def _store_attributes(study, meta, fp, fpn, compare: bool = False) -> dict:
    """The root attributes of ``study``'s store; ``compare``: only those a resumed store must
    have the same (not the description, the text or the version that wrote it)."""
    a = {"study_name": meta.name, "runs": study.n_runs, "chunk_size": meta.chunk_size, "seed": meta.seed,
         "study_fingerprint_numbers": fpn, "position_tolerance": meta.position_tolerance,
         "attitude_tolerance_deg": meta.attitude_tolerance_deg}
    if compare:
        return a
    return {**a, "description": meta.description, "study_fingerprint": fp, "study_toml": study.text,
            "auvtrack_version": _version(), "status_codes": "0 completed, 1 diverged, 2 failed",
            "path_codes": "0 reference (numpy simulate), 1 compiled (numba batch kernel)"}


def _create_store(st, study, meta, fp, fpn) -> None:
    """A new store for ``study`` with its attributes and the run index."""
    st.create(_groups(study), _store_attributes(study, meta, fp, fpn),
              initial={"run": np.arange(study.n_runs, dtype="i8")})


def run_study(study: Study, out: str | Path = ".", *, runs: int | None = None, chunk_size: int | None = None,
              scheduler: str | None = None, engine: str = "auto", progress: bool | None = None,
              store: str | Path | None = None, max_chunks: int | None = None) -> StudyRun:
    """Run (or resume) ``study`` into ``<out>/<name>.zarr`` (or ``store``).

    ``scheduler``: ``None``/``"local"`` a LocalCluster of one process per core (or the
    scheduler in Dask's configuration), ``"serial"`` in this process, else the address
    of an existing scheduler (used unchanged). ``engine``: ``"auto"`` (compiled kernel when
    supported), ``"compiled"`` (error when not) or ``"reference"`` (numpy ``simulate``).
    Finished chunks of an existing store of the same study are kept (resume); SIGINT /
    SIGTERM (KeyboardInterrupt / Terminated) stop after cancelling pending work, the
    chunks written so far stay valid. ``max_chunks`` stops after that many new chunks."""
    from ..io.files import as_path
    from ..validation import as_bool, as_int

    _check_study("study", study)
    _check_engine(engine)
    if progress is not None:
        as_bool("progress", progress)
    if max_chunks is not None:
        as_int("max_chunks", max_chunks, minimum=0)
    out_path = as_path("out", out, kind="folder")
    study = study.with_overrides(runs, chunk_size)
    meta = study.study
    what = "store" if store is not None else "out"
    path = as_path("store", store, kind="folder") if store is not None else out_path / f"{meta.name}.zarr"
    if not path.parent.is_dir():
        raise ResultFileError(f"{what}: folder {describe(str(path.parent))} does not exist")
    if not os.access(path.parent, os.W_OK):
        raise ResultFileError(f"{what}: folder {describe(str(path.parent))} is not writable")
    if path.is_symlink() and not path.exists():  # dangling or a loop: the final rename had failed on it
        raise ResultFileError(f"store {describe(str(path))}: is a symbolic link to nothing (dangling or a loop); "
                              f"expected a store folder or a new name")
    st = StudyStore(path)
    fp, fpn = study.fingerprint(), study.fingerprint(include_chunking=False)
    early = None
    if not st.exists():  # a bad --scheduler fails before a new store is created (none is left behind)
        early = _client(scheduler)
    if st.exists():
        if not path.is_dir():
            raise ResultFileError(f"store {describe(str(path))}: exists and is not a folder")
        from .store import _layout_to_json

        st.check_compatible(fp, fpn, meta.chunk_size, expected=_store_attributes(study, meta, fp, fpn, compare=True),
                            layout=_layout_to_json(_groups(study)),
                            chunk_key="study.chunk_size" if chunk_size is None else "chunk_size")
        st.validate()  # attributes, layout and array metadata against each other: ResultFileError naming them
        st.clean_temporaries()
        if not (path / ".progress").is_dir():
            raise ResultFileError(f"store {describe(str(path))}: its .progress folder is missing (the record of finished "
                                  f"chunks); remove the store and run the study again")
        # a chunk file missing or damaged (truncated...): computed again, to the same numbers
        for key, what in sorted(st.incomplete_chunks(st.done_chunks(), st.is_done("saddles")).items()):
            label = "the saddle runs are" if key == "saddles" else f"chunk {int(key[6:])} is"
            warnings.warn(f"store {str(path)!r}: {label} marked done but {what}; it is computed again", stacklevel=2)
            st.forget(key)
    else:
        try:
            _create_store(st, study, meta, fp, fpn)
        except BaseException:
            if early is not None and early[0] is not None:
                early[0].close()
                if early[1] is not None:
                    early[1].close()
            raise
    ranges = chunk_ranges(study.n_runs, meta.chunk_size)
    done = st.done_chunks()
    todo = [k for k in range(len(ranges)) if k not in done]
    if max_chunks is not None:
        todo = todo[:max_chunks]
    resumed = sum(ranges[k][1] - ranges[k][0] for k in done if k < len(ranges))
    need_saddles = study.saddles is not None and study.saddles.enabled and not st.is_done("saddles")
    t0 = time.perf_counter()
    messages: list[str] = []
    bar = None
    if progress is None or progress:
        from tqdm import tqdm

        bar = tqdm(total=study.n_runs, initial=resumed, unit="run", desc=meta.name, file=sys.stderr, smoothing=0.3,
                   disable=None if progress is None else False, dynamic_ncols=True)
    computed = 0

    def commit(k, res):
        nonlocal computed
        from ..io.atomic import deferred_signals

        messages.extend(res.pop("_messages", []))
        a, b = ranges[k]
        res["run"] = np.arange(a, b, dtype="i8")  # also rewritten: a damaged run index is repaired with its chunk
        with deferred_signals():
            st.write(f"chunk-{k:06d}", "", a, res)
        computed += b - a
        if bar is not None:
            bar.update(b - a)

    client = cluster = None
    label = "serial"
    try:
        if early is not None:
            client, cluster, label = early
        elif todo or need_saddles:
            client, cluster, label = _client(scheduler)
        if client is None:
            for k in todo:
                a, b = ranges[k]
                commit(k, run_chunk(study, a, b, engine))
            if need_saddles:
                res = run_saddles(study, engine)
                from ..io.atomic import deferred_signals

                with deferred_signals():
                    st.write("saddles", "saddles", 0, res)
        else:
            from distributed import as_completed

            nworkers = max(1, sum(client.nthreads().values()))
            window = 2 * nworkers
            pending = list(todo)
            futs = {}

            def submit(k):
                a, b = ranges[k]
                f = client.submit(run_chunk, study, a, b, engine, 1, pure=False,
                                  key=f"auvtrack-{meta.name}-{fp}-chunk-{k}-{os.getpid()}")
                futs[f] = k
                return f

            saddle_future = client.submit(run_saddles, study, engine, pure=False) if need_saddles else None
            ac = as_completed([submit(pending.pop(0)) for _ in range(min(window, len(pending)))])
            if saddle_future is not None:
                ac.add(saddle_future)
            for f in ac:
                res = f.result()
                if f is saddle_future:
                    from ..io.atomic import deferred_signals

                    with deferred_signals():
                        st.write("saddles", "saddles", 0, res)
                else:
                    commit(futs.pop(f), res)
                f.release()
                if pending:
                    ac.add(submit(pending.pop(0)))
    except AuvtrackError:
        # an invalid study found while running (a drawn value out of range): a store this call
        # created and wrote nothing into is removed, so a failed run leaves no output behind
        if early is not None and computed == 0 and not st.is_done("saddles"):
            import shutil

            shutil.rmtree(path, ignore_errors=True)
        raise
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            try:
                client.close(timeout=10)
            except Exception:  # noqa: BLE001 - shutting down after an interrupt
                pass
        if cluster is not None:
            try:
                cluster.close(timeout=10)
            except Exception:  # noqa: BLE001
                pass
    return StudyRun(path, study.n_runs, computed, resumed, time.perf_counter() - t0, label, messages)


def _version() -> str:
    from .. import __version__

    return __version__
