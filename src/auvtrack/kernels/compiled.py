"""Dispatch of a whole run to the compiled loop: :func:`kernel_supports`,
:func:`simulate_compiled` (same signature and result as :func:`auvtrack.sim.simulate`)
and :func:`run_scenario_compiled` (same as :func:`auvtrack.sim.scenario.run_scenario`,
falling back to the reference loop when the kernel does not support the scenario).

The compiled loop (:mod:`auvtrack.kernels._loop`) integrates the closed loop and records,
per sample, the true state, the demanded and applied wrench, the thrust, the saturated
flag, the compensation and the dissipated energy. Every other result variable (errors,
V, V', phi_u, tau_u, V_bar, the reference, bound ratios) is then derived from those
samples with the numpy :class:`~auvtrack.sim.recorder.Recorder`, exactly as ``simulate``
derives it from its own state, so the two results agree to the agreement of the states
(tested to 1e-9 relative on every supported bundled scenario, tests/test_kernels.py).

``kernel_supports`` and this module import no numba; ``simulate_compiled`` compiles on
first use (cached on disk, docs/kernels.md).
"""

from __future__ import annotations

import time as _time
from collections.abc import Mapping
from typing import Any, Callable

import numpy as np

from ..conventions import NOT_NUMBERS
from ..errors import ArgumentTypeError, NotCompiledError, ParameterError, describe
from ..validation import as_callback

__all__ = ["kernel_supports", "simulate_compiled", "simulate_compiled_chunks", "run_scenario_compiled",
           "run_scenario_compiled_chunks", "run_compiled_batch", "COMPONENTS"]

#: the components of a run, as in :class:`auvtrack.sim.scenario.Run` / ``simulate``'s arguments
COMPONENTS = ("plant", "controller", "trajectory", "initial", "actuators", "current", "disturbance", "compensator",
              "noise")


def _get(run, name):
    if isinstance(run, Mapping):
        return run.get(name)
    return getattr(run, name, None)


def _same_model(a, b) -> bool:
    """Whether two VehicleParams pack to the same numbers (the kernel's view of a model)."""
    from .packing import pack_params

    if a is b:
        return True
    try:
        return bool(np.array_equal(pack_params(a), pack_params(b)))
    except (AttributeError, TypeError, ValueError):
        return False


def kernel_supports(run_components, *, control_rate: Any = "from-scenario", duration: float | None = None,
                    _packs: dict | None = None) -> tuple[bool, str]:
    """Whether the compiled loop can run these components; ``(True, "")`` or ``(False, reason)``.

    ``run_components``: a :class:`~auvtrack.sim.scenario.Run` (``build_run``) or a mapping
    with the keys of :data:`COMPONENTS` (missing keys = None). ``control_rate``: the
    controller rate [Hz] (``None``: continuous control, not compiled); by default taken
    from the Run's scenario (100 Hz when there is none). ``duration`` [s] checks that a
    Gauss-Markov path covers the run (default: the scenario's duration).

    Compiled: the :class:`~auvtrack.GeometricController` (corrected law or its printed
    forms, linear or log shaping, quadratic or saturated potential; any controller model:
    mismatch) and the rival laws of :mod:`auvtrack.control.baselines` (EulerPIDController,
    QuaternionController, SlidingModeController, OpenLoopController;
    :mod:`~auvtrack.kernels.rival_packing`), every
    :class:`~auvtrack.trajectories.Trajectory` (StationKeeping, ConstantTwist and
    CurveTrajectory on a Helix or FigureEight evaluated in the loop, any other sampled at
    the control instants); ideal actuation or ThrusterActuators (clipped pseudo-inverse or
    saturating allocation, <= 10 thrusters, with or without lag); current None,
    ConstantCurrent, GaussMarkovCurrent or DepthProfileCurrent; disturbance None,
    ConstantWrench, ConstantWorldForce, StepWrench, SinusoidWrench, TetherDrag,
    InternalModelDisturbance or a SumOfWrenches of them; compensator None,
    ObserverCompensation or PaperRejection (generator or observer estimates);
    MeasurementNoise; sampled (zero-order-hold) control only. User-defined classes are
    not compiled (the reason names them).
    """
    from . import available

    sc = _get(run_components, "scenario")
    if isinstance(control_rate, str) and control_rate == "from-scenario":
        control_rate = 100.0
        if sc is not None:
            r = sc.simulation.control_rate_hz
            control_rate = None if r == "continuous" else r
    from ..validation import as_float

    if duration is None and sc is not None:
        duration = float(sc.simulation.duration)
    if duration is not None:  # "ten" answered (True, "") before
        duration = as_float("kernel_supports: duration", duration, positive=True)
    if control_rate is not None:
        control_rate = as_float("kernel_supports: control_rate", control_rate, positive=True)
    if control_rate is None:
        return False, "continuous control (control_rate_hz = 'continuous') is not compiled"
    ctrl = _get(run_components, "controller")
    from .packing import pack_actuators, pack_environment, pack_noise, reference_is_analytic
    from .rival_packing import pack_controller

    checks = (("trajectory", lambda: reference_is_analytic(_get(run_components, "trajectory"))),
              ("controller", lambda: pack_controller(ctrl)),
              ("actuators", lambda: pack_actuators(_get(run_components, "actuators"))),
              ("disturbances", lambda: pack_environment(_get(run_components, "current"),
                                                        _get(run_components, "disturbance"),
                                                        _get(run_components, "compensator"))),
              ("noise", lambda: pack_noise(_get(run_components, "noise"), 0)))
    for what, fn in checks:
        try:
            packed = fn()
        except NotCompiledError as exc:
            return False, str(exc).removeprefix("kernels: ")
        if _packs is not None:  # run_compiled_batch reuses them instead of packing twice (~0.2 ms a call)
            _packs[what] = packed
    observer = getattr(_get(run_components, "compensator"), "observer", None)
    if observer is not None and not _same_model(observer.params, getattr(ctrl, "params", None)):
        # the compiled observer (and the paper's rejection with its estimates) uses the controller's model
        return False, "an observer whose vehicle model differs from the controller's is not compiled"
    cur = _get(run_components, "current")
    if cur is not None and type(cur).__name__ == "GaussMarkovCurrent" and duration is not None:
        if float(cur.times[-1]) < float(duration) * (1.0 - 1e-12):
            return False, "the Gauss-Markov current's path is shorter than the run"
    ok = available()
    if not ok:
        return False, ok.reason
    return True, ""


def _validate(plant, controller, trajectory, initial, duration, dt, control_rate, record_dt, actuators,
              compensator, check_steps):
    """The checks and counts of ``simulate`` (the same functions: same errors, same messages)."""
    from ..control.checks import check_flag
    from ..sim.simulate import (check_components, check_initial, check_reference_reach, check_step_sizes_of_run,
                                check_time_span, run_timing)

    check_components(plant, controller, trajectory, initial, actuators, fn="simulate_compiled")
    initial = check_initial("simulate_compiled", initial)  # None or a class: an ArgumentTypeError
    tm = run_timing(duration, dt, control_rate, record_dt)
    check_time_span("simulate_compiled", trajectory, tm.duration)
    if check_flag("simulate_compiled", "check_steps", check_steps):
        check_step_sizes_of_run(plant, controller, trajectory, initial, tm, compensator, actuators)
    else:
        check_reference_reach(trajectory, tm)
    return initial, tm.duration, tm.dt, tm.period, tm.n_sub, tm.rec_every, tm.n_periods


def simulate_compiled(plant, controller, trajectory, initial, duration: float, *, dt: float = 0.005,
                      control_rate: float | None = 100.0, actuators=None, current=None, disturbance=None,
                      compensator=None, noise=None, record_dt: float | None = None, check_steps: bool = True,
                      progress: Callable[[float], None] | None = None, metadata: dict[str, Any] | None = None,
                      position_tolerance: float = 0.05, attitude_tolerance_deg: float = 2.0,
                      derive: str = "kernel"):
    """:func:`auvtrack.sim.simulate` on the compiled loop; returns the same
    :class:`~auvtrack.sim.SimulationResult` (every schema variable, same status and
    message) with ``metadata["path"] = "compiled"`` and ``metadata["run_wall_time_s"]``
    the compiled loop's wall time (``wall_time_s``: loop plus the derivation of the
    recorded variables, ``derive_wall_time_s``: the latter alone).

    ``derive``: ``"kernel"`` (default) takes every variable from the kernel's rows (V',
    phi_u, tau_u and the reference computed in the loop at each recorded sample, V_bar and
    the bound ratios here); ``"recorder"`` re-derives all of them from the recorded states
    with the numpy :class:`~auvtrack.sim.recorder.Recorder` (slow, ~0.2 ms per sample; a
    cross-check). Raises NotCompiledError (with the reason) for components the kernel does not
    support: check with :func:`kernel_supports` first. ``progress`` is called once, with
    1.0, after the loop (the loop itself does not call back into Python).

    The run is one segment of :func:`simulate_compiled_chunks` (all records in one piece).
    """
    _check_progress("simulate_compiled", progress)
    run = _prepare(plant, controller, trajectory, initial, duration, dt, control_rate, actuators, current, disturbance,
                   compensator, noise, record_dt, check_steps, metadata, position_tolerance, attitude_tolerance_deg,
                   derive)
    (res,) = _pieces(run, run.n_rec, None, final_only=True)
    if progress is not None:
        progress(1.0)
    return res


def simulate_compiled_chunks(plant, controller, trajectory, initial, duration: float, *, chunk_records: int = 1000,
                             dt: float = 0.005, control_rate: float | None = 100.0, actuators=None, current=None,
                             disturbance=None, compensator=None, noise=None, record_dt: float | None = None,
                             check_steps: bool = True, progress: Callable[[float], None] | None = None,
                             metadata: dict[str, Any] | None = None, position_tolerance: float = 0.05,
                             attitude_tolerance_deg: float = 2.0, derive: str = "kernel"):
    """:func:`simulate_compiled` in pieces: an iterator of consecutive
    :class:`~auvtrack.sim.SimulationResult` of at most ``chunk_records`` samples each.

    The pieces do not overlap; concatenated along time they are :func:`simulate_compiled`'s
    result bit for bit in every schema variable (``t`` included). Each piece is one segment
    of the compiled loop, resumed from the carry the previous one handed back (state,
    compensator and thruster states, dissipated energy and the trapezoid's previous rate,
    settling bookkeeping, next control instant), and its variables are derived alone, so
    the memory a piece needs grows with ``chunk_records``, not with the run: the sampled
    reference (a Trajectory without an analytic kernel) and the noise draws are made per
    piece as well. Every piece but the last has ``status = "running"``; the last carries the
    run's status and message (``"completed"``, or ``"diverged"``, after which no piece
    follows). ``metadata`` of a piece adds ``piece`` (index), ``first_record`` (index of its
    first sample in the run) and ``final`` (bool); wall times are the piece's.
    ``progress(fraction)`` is called after each piece. Validation (same errors as
    ``simulate``) happens at the call, before the first piece.

    Parameters
    ----------
    chunk_records : int
        Samples per piece (>= 1); larger than the run: one piece.
    Other parameters: as :func:`simulate_compiled`.

    Examples
    --------
    >>> from auvtrack.sim.scenario import build_run, bundled_scenario_path, load_scenario
    >>> r = build_run(load_scenario(bundled_scenario_path("station_keeping")))
    >>> pieces = list(simulate_compiled_chunks(r.plant, r.controller, r.trajectory, r.initial, 1.0,
    ...                                        chunk_records=40, actuators=r.actuators))
    >>> [len(p.t) for p in pieces], [p.status for p in pieces]
    ([40, 40, 21], ['running', 'running', 'completed'])
    """
    if isinstance(chunk_records, NOT_NUMBERS) or not isinstance(chunk_records, (int, np.integer)) or chunk_records < 1:
        raise ParameterError(f"chunk_records: expected a positive integer (samples per piece), got "
                             f"{describe(chunk_records)}")
    _check_progress("simulate_compiled_chunks", progress)
    run = _prepare(plant, controller, trajectory, initial, duration, dt, control_rate, actuators, current, disturbance,
                   compensator, noise, record_dt, check_steps, metadata, position_tolerance, attitude_tolerance_deg,
                   derive)
    return _pieces(run, int(chunk_records), progress, final_only=False)


def _check_progress(fn: str, progress) -> None:
    """``progress`` is None or a callable ``progress(fraction)`` (checked at the call,
    before the loop: not when the first piece is done)."""
    as_callback(f"{fn}: progress", progress, "progress(fraction)")


class _Prepared:
    """A validated, packed run (what every segment of the loop needs)."""

    __slots__ = ("plant", "controller", "trajectory", "act_obj", "current", "disturbance", "compensator", "noise",
                 "duration", "dt", "period", "n_sub", "rec_every", "n_periods", "n_rec", "Pp", "Pc", "G", "Ref",
                 "analytic", "act", "E", "gm_vel", "gm_slope", "D", "n_thr", "x0", "initial", "pos_tol", "att_tol",
                 "derive", "metadata")


def _prepare(plant, controller, trajectory, initial, duration, dt, control_rate, actuators, current, disturbance,
             compensator, noise, record_dt, check_steps, metadata, position_tolerance, attitude_tolerance_deg,
             derive) -> _Prepared:
    from ..actuators import IdealActuation
    from .packing import REF_SIZE, pack_actuators, pack_environment, pack_params, pack_reference, reference_is_analytic
    from .rival_packing import pack_controller

    if not isinstance(derive, str) or derive not in ("kernel", "recorder"):
        raise ParameterError(f"kernels: derive: expected 'kernel' or 'recorder', got {describe(derive)}")
    if control_rate is None:
        raise NotCompiledError("kernels: continuous control (control_rate=None) is not compiled")
    from ..sim.simulate import check_components, check_hooks, check_vbar_weights, check_water

    # simulate's type errors first (a NED vector is also a current here)
    check_components(plant, controller, trajectory, None, actuators, fn="simulate_compiled")
    check_hooks(current if callable(current) else None, disturbance, compensator, noise, None, metadata)
    check_vbar_weights(compensator, controller)
    check_water(plant, disturbance, "simulate_compiled")
    ok, why = kernel_supports(dict(plant=plant, controller=controller, trajectory=trajectory, actuators=actuators,
                                   current=current, disturbance=disturbance, compensator=compensator, noise=noise),
                              control_rate=control_rate, duration=duration)
    if not ok:
        raise NotCompiledError(f"kernels: {why}")
    r = _Prepared()
    r.act_obj = IdealActuation() if actuators is None else actuators
    r.initial, r.duration, r.dt, r.period, r.n_sub, r.rec_every, r.n_periods = _validate(
        plant, controller, trajectory, initial, duration, dt, control_rate, record_dt, r.act_obj, compensator,
        check_steps)
    r.plant, r.controller, r.trajectory = plant, controller, trajectory
    r.current, r.disturbance, r.compensator, r.noise = current, disturbance, compensator, noise
    r.n_rec = r.n_periods // r.rec_every + 1
    r.Pp, r.Pc, r.G = pack_params(plant), pack_params(controller.params), pack_controller(controller)
    r.analytic = reference_is_analytic(trajectory)
    r.Ref = pack_reference(trajectory) if r.analytic else np.zeros(REF_SIZE)
    r.act = pack_actuators(actuators)
    r.E, r.gm_vel, r.gm_slope, r.D = pack_environment(current, disturbance, compensator)
    r.n_thr = int(r.act[0][1])
    from .api import _tolerances

    r.pos_tol, r.att_tol = _tolerances(position_tolerance, attitude_tolerance_deg)
    r.derive, r.metadata = derive, metadata
    return r


def _pieces(r: _Prepared, chunk_records: int, progress, *, final_only: bool):
    """The run in segments of ``chunk_records`` samples: a generator of SimulationResult."""
    from ._loop import run_full_kernel
    from .packing import FULL_FIXED, REF_ROW, SUMMARY_SIZE, new_carry, noise_stream, sample_reference_table

    carry = new_carry(r.initial, r.n_thr)
    draw = noise_stream(r.noise)
    empty_table = np.empty((0, REF_ROW))
    summary = np.zeros(SUMMARY_SIZE)
    first = 0  # index of the piece's first sample in the run
    piece = 0
    while first < r.n_rec:
        n_piece = min(chunk_records, r.n_rec - first)
        k0 = first * r.rec_every
        k1 = min((first + n_piece) * r.rec_every - 1, r.n_periods)  # the control instants of this piece
        table = empty_table if r.analytic else sample_reference_table(r.trajectory, r.period, k0, k1)
        nz = draw(k1 - k0 + 1)
        out = np.full((n_piece, FULL_FIXED + r.n_thr), np.nan)
        wall0 = _time.perf_counter()
        n = run_full_kernel(r.Pp, r.Pc, r.G, r.Ref, table, r.E, r.gm_vel, r.gm_slope, r.D, nz, r.act, carry, k0, r.period,
                            r.dt, r.n_sub, r.n_periods, k1, r.rec_every, out, r.pos_tol, r.att_tol, summary)
        loop_wall = _time.perf_counter() - wall0
        diverged = bool(summary[6])
        last = diverged or first + n_piece >= r.n_rec
        status, message = "running", ""
        if diverged:
            status, message = "diverged", f"state left the finite range after t = {summary[7]:.6g} s"
        elif last:
            status = "completed"
        res = _result(r, out[:n], first, status, message, loop_wall)
        del out, table, nz
        if not final_only:
            res = res.with_metadata(piece=piece, first_record=first, final=last)
        if progress is not None:
            progress(min(1.0, (first + n - 1) * r.rec_every * r.period / r.duration))
        yield res
        if last:
            return
        first += n_piece
        piece += 1


def _result(r: _Prepared, rows, first: int, status: str, message: str, loop_wall: float):
    """The SimulationResult of the recorded rows ``rows`` (samples ``first ..`` of the run)."""
    from .. import __version__
    from ..geometry import rotation_angle
    from ..sim.result import SimulationResult

    wall1 = _time.perf_counter()
    n = rows.shape[0]
    ctrl, comp, dist, cur = r.controller, r.compensator, r.disturbance, r.current
    if r.derive == "recorder":
        arrays = _derive_with_recorder(rows, n, r.plant, ctrl, r.trajectory, r.act_obj, r.n_thr, cur, dist, comp)
    else:
        arrays = _arrays_from_rows(rows, ctrl, r.n_thr, cur, dist, comp)
    derive_wall = _time.perf_counter() - wall1
    meta = {
        "auvtrack_version": __version__,
        "vehicle": r.plant.key,
        "controller_model": ctrl.params.key,
        "controller": ctrl.describe(),
        "actuators": r.act_obj.describe() if hasattr(r.act_obj, "describe") else type(r.act_obj).__name__,
        "trajectory": r.trajectory.describe(),
        "dt": r.dt,
        "control_rate_hz": 1.0 / r.period,
        "control_mode": "zero-order hold",
        "duration": r.duration,
        "wall_time_s": loop_wall + derive_wall,
        "compensator": comp.describe() if comp is not None else "none",
        "disturbance_bound": dist.declared_bound() if hasattr(dist, "declared_bound") else "",
        "current_bound": cur.declared_bound() if hasattr(cur, "declared_bound") else "",
        "measurement_noise": r.noise.declared_bound() if r.noise is not None else "none",
    }
    meta.update(r.metadata or {})
    meta.update(path="compiled", run_wall_time_s=loop_wall, derive_wall_time_s=derive_wall)
    act = r.act_obj
    return SimulationResult(
        t=np.arange(first, first + n) * r.rec_every * r.period, arrays=arrays,  # simulate's t, sample for sample
        attitude_error=rotation_angle(arrays["Q"]) if n else np.zeros(0),
        thrusters={"names": tuple(act.names), "thrust_max": np.asarray(act.thrust_max, dtype=float),
                   "thrust_min": np.asarray(act.thrust_min, dtype=float)},
        status=status, message=message, metadata=meta,
    )


def reference_arrays(trajectory, period: float, n_periods: int, k0: int = 0):
    """``(Ref, table)`` for the loop: the packed analytic reference and an empty table, or
    (any other Trajectory) a zero ``Ref`` and the reference sampled at the control instants
    ``k0 .. n_periods`` (:func:`~auvtrack.kernels.packing.sample_reference_table`)."""
    from .packing import REF_ROW, REF_SIZE, pack_reference, reference_is_analytic, sample_reference_table

    if reference_is_analytic(trajectory):
        return pack_reference(trajectory), np.empty((0, REF_ROW))
    return np.zeros(REF_SIZE), sample_reference_table(trajectory, period, k0, n_periods)


def _cols(rows, name):
    from .packing import FULL_COLUMNS

    s, w = FULL_COLUMNS[name]
    a = rows[:, s:s + w]
    if w == 1:
        return a[:, 0].copy()
    return a.reshape(-1, 3, 3).copy() if w == 9 else a.copy()


def _arrays_from_rows(rows, controller, n_thr, current, disturbance, compensator):
    """The schema's recorded variables from the kernel rows (V_bar, bound ratios here)."""
    from ..schema import RESULT_VARIABLES
    from .packing import FULL_FIXED

    n = rows.shape[0]
    arrays = {}
    for name in ("p_n", "R_nb", "nu_b", "omega_b", "ref_p_n", "ref_R_nr", "ref_nu_r0", "ref_omega_r", "x", "Q", "v",
                 "w", "force_demand_b", "torque_demand_b", "force_b", "torque_b", "saturated", "V", "V_dot",
                 "dissipation", "dissipated", "phi_u", "tau_u", "phi_comp", "tau_comp"):
        arrays[name] = _cols(rows, name)
    arrays["thrust"] = rows[:, FULL_FIXED:FULL_FIXED + n_thr].copy()
    V = arrays["V"]
    if compensator is not None and getattr(controller, "certificate", None) is not None:
        c_phi, W_phi, c_tau, W_tau = compensator.vbar_weights(getattr(controller, "gains", None))
        pt, tt = arrays["phi_u"] - arrays["phi_comp"], arrays["tau_u"] - arrays["tau_comp"]
        arrays["V_bar"] = (V + 0.5 * c_phi * np.einsum("ni,ij,nj->n", pt, W_phi, pt)
                           + 0.5 * c_tau * np.einsum("ni,ij,nj->n", tt, W_tau, tt))  # (33), errata
    else:
        arrays["V_bar"] = V.copy()
    ratio_d = np.full(n, np.nan)
    ratio_c = np.full(n, np.nan)
    t, p, R, nu, om = rows[:, 0], arrays["p_n"], arrays["R_nb"], arrays["nu_b"], arrays["omega_b"]
    if hasattr(disturbance, "bound_ratio"):
        for i in range(n):
            ratio_d[i] = disturbance.bound_ratio(float(t[i]), p[i], R[i], nu[i], om[i])
    if hasattr(current, "bound_ratio"):
        for i in range(n):
            ratio_c[i] = current.bound_ratio(float(t[i]), p[i], R[i] @ nu[i])
    arrays["disturbance_bound_ratio"] = ratio_d
    arrays["current_bound_ratio"] = ratio_c
    assert set(arrays) == {k for k, v in RESULT_VARIABLES.items() if not v.derived}
    return arrays


def _derive_with_recorder(rows, n_rec, plant, controller, trajectory, act_obj, n_thr, current, disturbance,
                          compensator):
    """Every variable re-derived from the recorded states by the numpy Recorder (as ``simulate``)."""
    from ..sim.recorder import Recorder
    from ..sim.simulate import plant_accelerations

    plant_accel = plant_accelerations(plant, disturbance, current)

    recorder = Recorder(n_rec, controller, n_thr, plant_accel, compensator, disturbance, current)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        for row in rows:
            t = float(row[0])
            c = {k: _cols(row[None, :], k)[0] for k in ("p_n", "R_nb", "nu_b", "omega_b", "force_demand_b",
                                                      "torque_demand_b", "phi_comp", "tau_comp")}
            demand = (c["force_demand_b"], c["torque_demand_b"])
            if n_thr:
                from .packing import FULL_FIXED

                thrust = row[FULL_FIXED:FULL_FIXED + n_thr].copy()
                applied = act_obj.wrench(thrust)
            else:
                thrust, applied = (), demand
            recorder.record(t, c["p_n"], c["R_nb"], c["nu_b"], c["omega_b"], trajectory.sample(t), demand, applied,
                            thrust, bool(_cols(row[None, :], "saturated")[0]), (c["phi_comp"], c["tau_comp"]),
                            float(_cols(row[None, :], "dissipated")[0]))
    return recorder.arrays()


def run_scenario_compiled(sc, progress=None, *, controller_type: str | None = None, ideal_actuation: bool = False,
                          fallback: bool = True):
    """:func:`auvtrack.sim.scenario.run_scenario` through the compiled loop when
    :func:`kernel_supports` allows it, else (``fallback``) through ``simulate``.

    The result's metadata says which ran: ``path`` (``"compiled"`` or ``"reference"``),
    ``run_wall_time_s`` (the loop's wall time) and, on the reference path,
    ``kernel_unsupported`` (the reason, one line; ``auvtrack run`` prints it). With
    ``fallback=False`` an unsupported scenario raises NotCompiledError (a NotImplementedError).
    """
    _check_progress("run_scenario_compiled", progress)
    run, why = _scenario_run(sc, controller_type, ideal_actuation, fallback)
    if why:
        return _reference_fallback(sc, progress, controller_type, ideal_actuation, why)
    return _scenario_call(simulate_compiled, sc, run, progress)


def run_scenario_compiled_chunks(sc, chunk_records: int = 1000, progress=None, *, controller_type: str | None = None,
                                 ideal_actuation: bool = False, fallback: bool = True):
    """:func:`run_scenario_compiled` in pieces of at most ``chunk_records`` samples (an
    iterator of SimulationResult, see :func:`simulate_compiled_chunks`; the scenario's
    metadata is in every piece). On the reference path (``fallback`` and a scenario the
    kernel does not run) the iterator yields one piece, the whole ``run_scenario`` result."""
    _check_progress("run_scenario_compiled_chunks", progress)
    run, why = _scenario_run(sc, controller_type, ideal_actuation, fallback, "run_scenario_compiled_chunks")
    if why:
        return iter([_reference_fallback(sc, progress, controller_type, ideal_actuation, why)])
    return _scenario_call(simulate_compiled_chunks, sc, run, progress, chunk_records=chunk_records)


def _scenario_run(sc, controller_type, ideal_actuation, fallback, fn: str = "run_scenario_compiled"):
    """``(build_run(sc), "")``, or ``(run, reason)`` when the kernel does not run it and
    ``fallback``; NotCompiledError without ``fallback``."""
    from ..sim.scenario import CONTROLLER_TYPES, Scenario, build_run
    from ..validation import as_bool

    if not isinstance(sc, Scenario):
        raise ArgumentTypeError(f"{fn}: sc: expected a Scenario (auvtrack.sim.scenario.load_scenario),"
                                f" got {describe(sc)}")
    if controller_type is not None and not isinstance(controller_type, str):
        raise ArgumentTypeError(f"{fn}: controller_type: expected None or one of "
                                f"{', '.join(CONTROLLER_TYPES)}, got {describe(controller_type)}")
    ideal_actuation = as_bool("ideal_actuation", ideal_actuation)  # "no" is truthy: not a flag
    fallback = as_bool("fallback", fallback)
    run = build_run(sc, controller_type=controller_type, ideal_actuation=ideal_actuation)
    ok, why = kernel_supports(run)
    if not ok and not fallback:
        raise NotCompiledError(f"kernels: {why}")
    return run, ("" if ok else " ".join(why.split()))


def _reference_fallback(sc, progress, controller_type, ideal_actuation, why):
    from ..sim.scenario import run_scenario

    res = run_scenario(sc, progress, controller_type=controller_type, ideal_actuation=ideal_actuation)
    return res.with_metadata(path="reference", run_wall_time_s=res.metadata["wall_time_s"], kernel_unsupported=why)


def _scenario_call(fn, sc, run, progress, **kw):
    from ..errors import ConfigError
    from ..sim.scenario import _mismatch_metadata

    sim = sc.simulation
    try:
        return fn(run.plant, run.controller, run.trajectory, run.initial, sim.duration, dt=sim.dt,
                  control_rate=sim.control_rate_hz, record_dt=sim.record_dt, progress=progress,
                  current=run.current, disturbance=run.disturbance, compensator=run.compensator,
                  noise=run.noise, actuators=run.actuators,
                  metadata={"scenario_name": sc.scenario.name, "scenario_description": sc.scenario.description,
                            "scenario_toml": sc.text, **_mismatch_metadata(run)}, **kw)
    except ConfigError as exc:
        from ..sim.scenario import simulation_keyed

        raise ConfigError(simulation_keyed(str(exc))) from None


def run_compiled_batch(plant, controller, trajectory, initials, duration: float, *, dt: float = 0.005,
                       control_rate: float = 100.0, actuators=None, current=None, disturbance=None,
                       compensator=None, noise=None, record_dt: float | None = None, decimate: int | None = None,
                       position_tolerance: float = 0.05, attitude_tolerance_deg: float = 2.0):
    """The full compiled loop (thrusters, observer, disturbances) for ``N`` initial states
    in parallel (numba ``prange``): a :class:`~auvtrack.kernels.api.KernelBatch`.

    ``initials``: (N, 18) packed states or a sequence of VehicleState. ``summaries`` as
    :func:`~auvtrack.kernels.run_zoh_batch`; with ``decimate = d``, ``records`` is
    ``(N, n, FULL_FIXED + n_thrusters)`` in the layout :data:`~auvtrack.kernels.packing.FULL_COLUMNS`
    (thrusts in the last columns), every ``d``-th recorded row; a batch row is bit for bit
    the row of a single run (``N = 1``). Every vehicle sees the same current path and the
    same noise draws (a fresh sampler of ``noise``, as ``simulate`` per run). No step-size check.
    Each vehicle has a single run's size limits, the call at most
    :data:`~auvtrack.kernels.api.MAX_BATCH_STEPS` vehicle-steps.
    """
    from ._loop import run_full_batch
    from .api import KernelBatch, batch_buffers
    from .packing import FULL_FIXED, pack_noise, pack_params
    from .api import _tolerances, loop_timing
    from ..sim.simulate import check_components

    check_components(plant, controller, trajectory, None, actuators, fn="run_compiled_batch")
    packs: dict = {}
    ok, why = kernel_supports(dict(plant=plant, controller=controller, trajectory=trajectory, actuators=actuators,
                                   current=current, disturbance=disturbance, compensator=compensator, noise=noise),
                              control_rate=control_rate, duration=duration, _packs=packs)
    if not ok:
        raise NotCompiledError(f"kernels: {why}")
    # a vehicle has a single run's limits (sample and step caps), the call MAX_BATCH_STEPS in all
    period, dt, n_sub, n_periods, rec_every = loop_timing(duration, dt, control_rate, record_dt)
    Pp, Pc, G = pack_params(plant), pack_params(controller.params), packs["controller"]
    Ref, table = reference_arrays(trajectory, period, n_periods)
    act = packs["actuators"]
    E, gm_vel, gm_slope, D = packs["disturbances"]
    nz = pack_noise(noise, n_periods + 1)
    X0, out, d, summaries = batch_buffers(initials, n_periods, rec_every, decimate, FULL_FIXED + int(act[0][1]), n_sub)
    run_full_batch(Pp, Pc, G, Ref, table, E, gm_vel, gm_slope, D, nz, act, X0, period, dt, n_sub, n_periods, rec_every,
                          d, out, *_tolerances(position_tolerance, attitude_tolerance_deg), summaries)
    return KernelBatch(summaries, out if decimate is not None else None)
