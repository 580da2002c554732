"""The simulation loop: plant + sampled (or continuous) controller + actuators + integrator.

The loop only wires the interfaces of :mod:`auvtrack.interfaces` together: a
:class:`~auvtrack.interfaces.Controller` (demanded body wrench), optional
:class:`~auvtrack.interfaces.Actuators` (allocation, saturation, thruster lag; default
:class:`~auvtrack.actuators.IdealActuation`), an optional compensator, disturbances and
current, the plant (``models.plant``), a :class:`~auvtrack.trajectories.Trajectory` and
the RKMK4 integrator. The controller runs at its own sample rate with a zero-order hold
(default 100 Hz): the thruster *commands* are held; the plant is integrated with a fixed
step ``dt`` that divides the control period. With ``control_rate=None`` the whole chain is
evaluated inside every integrator stage ("continuous" control), which is what Theorem 1
analyses; then the dissipated energy ``int (v'L_nu v + w'L_Om w) dt`` is integrated as an
extra state and ``V(t) + dissipated(t) = V(0)`` holds to integrator accuracy.

The state vector's blocks are named once in :class:`~auvtrack.sim.layout.StateLayout`;
what is recorded is named once in :data:`auvtrack.schema.RESULT_VARIABLES` and written by
the :class:`~auvtrack.sim.recorder.Recorder`.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Mapping
from typing import Any, Callable, NamedTuple

import numpy as np

from .. import __version__
from ..actuators import IdealActuation
from ..control.baselines.open_loop import drag_rate
from ..control.checks import check_flag, check_rate_args, params as check_params
from ..control.errors import _tracking_errors as tracking_errors
from ..errors import ArgumentTypeError, GainError, ParameterError, StabilityError, apart, describe, int_digits
from ..geometry import rotation_angle
from ..integrators.lie_rk4 import RK4_STABILITY_LIMIT, rkmk4_step_unchecked as rkmk4_step
from ..models.params import VehicleParams
from ..models.plant import body_accelerations
from ..schema import MAX_SAMPLES
from ..trajectories.base import MAX_TIME, Trajectory, call_hook, call_position_bound, hook_span, hook_times, hook_value
from ..validation import as_callback, as_float, as_int, is_iterable
from .layout import StateLayout
from .recorder import Recorder
from .result import DeclaredBound, RunInfo, SimulationResult
from .state import VehicleState

__all__ = ["simulate", "check_initial", "check_step_sizes", "closed_loop_rate_bound", "plant_accelerations", "check_components",
           "check_hooks"]

_DIVERGENCE_LIMIT = 1e6  # |state| entries beyond this end the run as "diverged"
_MAX_SAMPLES = MAX_SAMPLES  # schema: also the readers' limit


def closed_loop_rate_bound(plant: VehicleParams, controller, speed_scale: float = 1.0) -> float:
    """Largest rate [1/s] of the closed loop: the controller's linearised rate
    (``controller.rate_bound``) and the plant's own drag rate at ``speed_scale`` (a held
    control does not cancel drag within a sample).

    ``speed_scale`` is a finite non-negative speed [m/s, rad/s] (inf is refused like -1); a
    rate beyond the float range (a speed of 1e308 m/s, gains of 1e308) is ``inf``, for which
    :func:`check_step_sizes` says that no step is stable. ``controller`` is an
    :class:`~auvtrack.interfaces.Controller` (None and strings had been taken as one)."""
    plant, speed_scale = check_rate_args("closed_loop_rate_bound", plant, speed_scale)  # NaN had returned NaN
    check_controller("closed_loop_rate_bound", controller)
    return _closed_loop_rate(plant, controller, speed_scale)


def _closed_loop_rate(plant: VehicleParams, controller, speed_scale: float) -> float:
    """:func:`closed_loop_rate_bound` on checked arguments; an infinite speed gives inf
    (the step checks' "no step is stable") without asking the controller."""
    if speed_scale == math.inf:
        return math.inf
    rates = [float(controller.rate_bound(plant, speed_scale))] if hasattr(controller, "rate_bound") else []
    rates += [drag_rate(plant, speed_scale), restoring_rate(plant)]
    return math.inf if any(math.isnan(r) for r in rates) else float(max(rates))


def restoring_rate(plant: VehicleParams) -> float:
    """The pendulum rate ``sqrt(B |r_B| / lambda_min(J)) [1/s]`` of the buoyancy moment (2):
    the plant's own oscillation about level, which a held control does not cancel within a
    sample (a 1e9 kg body with a 1 kg m^2 inertia had diverged at its first step unnamed)."""
    check_params("restoring_rate", plant, "plant")
    with np.errstate(all="ignore"):
        return float(math.sqrt(max(plant.B, 0.0) * float(np.linalg.norm(plant.r_B))
                               / float(np.linalg.eigvalsh(plant.J)[0])))


#: the scenario key of the control rate, which the run's messages name (``check_step_sizes``
#: itself names its argument ``control_period``)
_RATE_KEY = "simulation.control_rate_hz"


def check_step_sizes(plant: VehicleParams, controller, dt: float,
                     control_period: float | None, speed_scale: float = 1.0,
                     compensator_rate: float = 0.0, actuator_rate: float = 0.0,
                     compensator_source: str | None = None, *, period_key: str = "control_period") -> None:
    """Raise :class:`StabilityError` when ``dt`` or the control period is too large.

    ``compensator_source``: the scenario key of the compensator's fastest rate (named in
    the message; default the generic "observer gain, eps, kappa or coning rate").
    ``period_key``: the name a too long control period is given, ``"control_period"`` (in s)
    or a scenario's ``"simulation.control_rate_hz"`` (the rate in Hz).

    The integrator needs ``dt * lambda_max < 2.785`` (RK4's real stability limit; we ask
    for 2.0 to keep accuracy), thruster lags included. A zero-order-hold loop sampled at
    ``T`` needs roughly ``T * lambda_max < 1`` (beyond that the sampled loop can go unstable).
    """
    if not isinstance(period_key, str) or period_key not in ("control_period", _RATE_KEY):  # an array: bare ValueError
        raise ParameterError(f"check_step_sizes: period_key: expected 'control_period' or {describe(_RATE_KEY)}, got "
                             f"{describe(period_key)}")
    _check_step_sizes(plant, controller, dt, control_period, speed_scale, compensator_rate, actuator_rate,
                      compensator_source, period_key=period_key)


def _check_step_sizes(plant, controller, dt, control_period, speed_scale=1.0, compensator_rate=0.0,
                      actuator_rate=0.0, compensator_source=None, *, period_key: str = _RATE_KEY,
                      reference_turn: tuple[float, float] = (0.0, 0.0)) -> None:
    """:func:`check_step_sizes`, naming the control period ``period_key`` (the scenario's
    control rate in Hz for a run, the argument ``control_period`` in s for a direct call),
    with the reference's fastest turn ``reference_turn = (|omega_r| [rad/s], t [s])`` among
    the closed loop's rates: the error dynamics (4) are written in the reference frame, so a
    frame turning at Omega adds Omega to their Jacobian (a reference turning at 1e14 rad/s had
    just "diverged")."""
    direct = period_key == "control_period"  # a call of check_step_sizes: its own arguments' names
    dt_key = "dt" if direct else "simulation.dt"
    dt = as_float(dt_key, dt, positive=True)  # NaN and -1 passed every comparison below
    if control_period is not None:
        control_period = as_float("control_period", control_period, positive=True)
    speed_scale = _rate("speed_scale", speed_scale)  # inf (speed = 1e308): "no step is stable" below
    compensator_rate, actuator_rate = (_rate(name, r) for name, r in (("compensator_rate", compensator_rate),
                                                                      ("actuator_rate", actuator_rate)))
    if compensator_source is not None and not isinstance(compensator_source, str):  # had been an AttributeError
        raise ArgumentTypeError(f"check_step_sizes: compensator_source: expected a scenario key (a string) or None, "
                                f"got {describe(compensator_source)}")
    check_params("check_step_sizes", plant, "plant")
    check_controller("check_step_sizes", controller)
    if math.isinf(actuator_rate):
        raise StabilityError("actuator_rate: inf 1/s: no step is stable (a zero thruster time constant); expected a "
                             "finite rate" if direct else
                             "simulation.dt: no step is stable: the thrusters' rate is infinite (a zero time "
                             "constant); expected a positive thruster time constant")
    lam = _closed_loop_rate(plant, controller, speed_scale)
    w_ref, t_ref = reference_turn
    if compensator_rate * (control_period or dt) > 1.0:
        T = control_period or dt
        src = compensator_source or "rejection: the compensator's rate (observer gain, eps, kappa or coning rate)"
        deg = src.endswith("_deg_s")  # a coning rate in the file's deg/s (101 1/s had been printed for 5760 deg/s)
        got, most = ((f"{math.degrees(compensator_rate):.4g} deg/s", f"{math.degrees(1.0 / T):.4g} deg/s") if deg else
                     (f"{compensator_rate:.3g} 1/s", f"{1.0 / T:.3g} 1/s"))
        raise StabilityError(
            f"{src}: {got} is too fast for "
            f"the {'control period' if control_period else 'step'} {T:g} s; expected rate * T <= 1, i.e. a rate "
            f"<= {most} (or a faster control rate)"
        )
    if dt * actuator_rate > 2.0:
        raise StabilityError(
            f"{dt_key}: {dt:g} s is too large for the thrusters' time constant {1.0 / actuator_rate:.3g} s; "
            f"expected dt <= {2.0 / actuator_rate:.3g} s"
        )

    turning = not w_ref <= lam  # the reference's turn is the fastest rate (NaN: a turn beyond the float range)
    fastest = (w_ref if math.isfinite(w_ref) else math.inf) if turning else lam

    def cause(T: float, limit: float) -> str:
        if turning:
            where = (f"at t = {t_ref:.6g} s" if math.isfinite(t_ref) else
                     "at times between the control instants (the bound of its profiles' rates)")
            return (f" from the reference: the reference turns at |omega_r| = {w_ref:.3g} rad/s {where} "
                    f"(the trajectory's rates)" if math.isfinite(w_ref) else
                    f" from the reference: its angular rate |omega_r| at t = {t_ref:.6g} s is not finite (a turn "
                    f"beyond the float range; the trajectory's rates)")
        return _rate_cause(plant, controller, speed_scale, T, limit)

    if dt * fastest > 2.0 or not math.isfinite(fastest):
        raise StabilityError(
            f"{dt_key}: {dt:g} s is too large for stability: the closed loop's fastest rate is "
            f"{fastest:.3g} 1/s{cause(dt, 2.0)}, so RK4 needs dt*rate < 2 (limit "
            f"{RK4_STABILITY_LIMIT}); expected dt <= {2.0 / fastest:.3g} s" if math.isfinite(fastest) else
            f"{dt_key}: no step is stable: the closed loop's fastest rate is not finite"
            f"{cause(dt, 2.0)}; expected finite, physical speeds{', reference rates' if turning else ''} and gains"
        )
    if control_period is not None and control_period * fastest > 1.0:
        got = (f"{1 / control_period:g} Hz is too slow" if period_key == _RATE_KEY else
               f"{control_period:g} s is too long")
        most = (f"a rate >= {fastest:.3g} Hz" if period_key == _RATE_KEY else
                f"a period <= {1.0 / fastest:.3g} s")
        raise StabilityError(
            f"{period_key}: {got}: the closed loop's fastest rate is {fastest:.3g} 1/s"
            f"{cause(control_period, 1.0)}; expected {most} (or {'a slower reference' if turning else 'smaller gains'})"
        )


def _rate(name: str, value) -> float:
    """A rate [1/s] or speed [m/s]: a non-negative number, ``inf`` allowed (a zero time constant)."""
    if isinstance(value, (float, np.floating)) and value == math.inf:  # float(10**400) overflows: not here
        return math.inf
    if type(value) is int and abs(value) >= 2 ** 1024:  # as float() rounds it: an OverflowError
        raise ParameterError(f"check_step_sizes: {name}: expected a non-negative number (float inf allowed), got an "
                             f"integer beyond the float range ({int_digits(value)} digits)")
    return as_float(name, value, nonnegative=True)


def check_step_sizes_of_run(plant, controller, trajectory, initial, timing: "RunTiming", compensator=None,
                            actuators=None) -> None:
    """:func:`check_step_sizes` for a run from ``initial`` on ``trajectory``: the speed
    scale is the reference's speed at t = 0 plus the initial speed plus 0.5 m/s, and the
    reference's fastest turn (:func:`reference_turn`) is one of the closed loop's rates."""
    ref0 = trajectory.sample(0.0)
    u_ref, u_init = float(np.linalg.norm(ref0.nu_r0)), float(np.linalg.norm(initial.nu_b))
    speed = u_ref + u_init + 0.5
    sources = compensator.rate_sources() if hasattr(compensator, "rate_sources") else {}
    fastest = max(sources, key=sources.get) if sources else None
    w_ref, t_w, far, t_far = _reference_scan(trajectory, timing.duration, _run_reference_times(timing))
    _check_reach(trajectory, far, t_far, timing.duration)
    try:
        _check_step_sizes(plant, controller, timing.dt, None if timing.continuous else timing.period, speed,
                          compensator.rate_bound() if compensator is not None else 0.0,
                          float(actuators.rate_bound()) if hasattr(actuators, "rate_bound") else 0.0,
                          compensator_source=fastest, reference_turn=(w_ref, t_w))
    except StabilityError as exc:
        if "speed scale" not in str(exc):
            raise
        # say where the speed comes from: a 1 m offset from a frame turning at 100 rad/s starts at 100 m/s
        w_r = float(np.linalg.norm(ref0.omega_r))
        turning = (f"; the initial velocity includes Omega_r x x, the motion of the initial offset with the "
                   f"reference frame turning at |Omega_r| = {w_r:.3g} rad/s" if u_init > u_ref and w_r > 0 else "")
        raise StabilityError(f"{exc}. The speed scale is |nu_r0(0)| = {u_ref:.3g} m/s + |initial nu_b| = "
                             f"{u_init:.3g} m/s + 0.5 m/s{turning}") from None


#: times at which :func:`reference_turn` samples a run's reference (0 to the duration; at
#: most the run's control instants): ~5 ms on a helix, where the run samples it 100 times
#: per simulated second
REFERENCE_SAMPLES = 101
#: the most samples :func:`reference_turn` takes (each is one ``sample(t)`` call)
MAX_REFERENCE_SAMPLES = 100_000


def _reference_times(duration: float, samples: int, period: float | None) -> list[float]:
    """The times :func:`reference_turn` samples: ``samples`` in ``[0, duration]``, control
    instants ``k * period`` with ``period``."""
    if period is None:
        return np.linspace(0.0, duration, samples).tolist()
    n = max(int(round(duration / period)), 0)
    return [k * period for k in sorted({round(i * n / max(samples - 1, 1)) for i in range(samples)})]


def reference_turn(trajectory: Trajectory, duration: float, samples: int = REFERENCE_SAMPLES,
                   period: float | None = None) -> tuple[float, float]:
    """``(max |omega_r| [rad/s], t [s])``: the reference's fastest turn over ``samples``
    times in ``[0, duration]`` (NaN where a sample's rate is not finite: a turn beyond the
    float range). With ``period`` the times are control instants ``k * period`` (the times
    the loop samples the reference anyway, so a tabulated reference gains no new ones), and
    the reference's own :meth:`~auvtrack.trajectories.base.Trajectory.peak_turn_times`; its
    :meth:`~auvtrack.trajectories.base.Trajectory.turn_rate_bound`, when larger, is returned
    with the time NaN (a profile turning between the instants). A sample that raises an ArithmeticError ends the scan (the run reports it as it happens).

    ``duration`` is in ``[0, MAX_TIME]``, ``samples`` an integer in ``[1, MAX_REFERENCE_SAMPLES]``
    and ``period`` None or positive with at most ``1e9`` periods in ``duration`` (each had
    been taken unchecked: bare ZeroDivisionError / OverflowError, 1e9 samples for minutes)."""
    if not isinstance(trajectory, Trajectory) and not callable(getattr(trajectory, "sample", None)):
        raise ArgumentTypeError(f"reference_turn: trajectory: expected a Trajectory (with sample(t)), got "
                                f"{describe(trajectory)}")
    duration = as_float("reference_turn: duration", duration, nonnegative=True)
    if duration > MAX_TIME:
        raise ParameterError(f"reference_turn: duration: expected at most MAX_TIME = {MAX_TIME:g} s, got {describe(duration)}")
    samples = as_int("reference_turn: samples", samples, minimum=1, maximum=MAX_REFERENCE_SAMPLES)
    if period is not None:
        period = as_float("reference_turn: period", period, positive=True)
        if not duration / period <= _MAX_STEPS:
            raise ParameterError(f"reference_turn: period: {describe(period)} s gives {duration / period:.3g} periods in "
                                 f"duration = {describe(duration)} s; expected at most {_MAX_STEPS:g}")
    return _reference_scan(trajectory, duration, _reference_times(duration, samples, period))[:2]


def _reference_scan(trajectory, duration: float, times: list[float]) -> tuple[float, float, float, float]:
    """:func:`reference_turn` at ``times`` (the reference's peak turn times added), and the
    largest ``|p_n|`` entry [m] of the samples with its time: ``(w, t_w, p, t_p)``."""
    known = isinstance(trajectory, Trajectory)
    peaks = hook_times(trajectory, call_hook(trajectory, "peak_turn_times")) if known else []
    times = times + [t for t in peaks if 0.0 <= t <= duration]
    # a profile at the control rate: samples miss it
    bound = hook_value(trajectory, "turn_rate_bound", call_hook(trajectory, "turn_rate_bound")) if known else None
    best, when, far, where = 0.0, 0.0, 0.0, 0.0
    with np.errstate(all="ignore"):
        for t in times:
            try:
                ref = trajectory.sample(t)
                w = float(np.linalg.norm(ref.omega_r))
                p = float(np.max(np.abs(ref.p_n)))
            except ArithmeticError:
                break
            if not p <= far:  # a non-finite position is beyond any reach: inf
                far, where = (p if math.isfinite(p) else math.inf), t
            if not math.isfinite(w):
                return math.nan, t, far, where
            if w > best:
                best, when = w, t
    if bound is not None and bound > best:
        return float(bound), math.nan, far, where  # no time: "up to" in the message
    return best, when, far, where


#: the farthest a reference may go from the origin [m]: half the divergence limit, so that a
#: vehicle on it is not stopped as "diverged" (a mission at 1e6 m had ended so at t = 0.01 s)
REFERENCE_REACH = 0.5 * _DIVERGENCE_LIMIT


def _run_reference_times(timing: "RunTiming") -> list[float]:
    """The control instants at which a run's checks sample its reference."""
    return _reference_times(timing.duration, min(REFERENCE_SAMPLES, timing.n_periods + 1), timing.period)


def _check_reach(trajectory: Trajectory, far: float, t_far: float, duration: float) -> None:
    """ParameterError when the sampled reach ``far`` [m] (at ``t_far``) or the reference's
    own ``position_bound()`` (a CSV track's between its samples: a spike between two of
    them had "completed" 8e5 m away) is beyond :data:`REFERENCE_REACH`."""
    bound = hook_value(trajectory, "position_bound", call_position_bound(trajectory, duration)) \
        if isinstance(trajectory, Trajectory) else None
    where = f"at t = {t_far:.6g} s"
    if bound is not None and bound > far:
        far, where = bound, "between the run's samples (its position_bound())"
    if not far <= REFERENCE_REACH:
        got, most = apart(far, REFERENCE_REACH)  # 500000.01 had read "500000 ... at most 500000"
        raise ParameterError(
            f"trajectory: the reference reaches a coordinate of {got} m {where}; expected at most {most} m from the "
            f"origin (half the run's divergence limit {_DIVERGENCE_LIMIT:g}: a state beyond it ends a run as "
            f"diverged; move the origin of the reference closer)")


def check_reference_reach(trajectory: Trajectory, timing: "RunTiming") -> None:
    """The reach check of :func:`check_step_sizes_of_run` alone (a run with
    ``check_steps=False`` is still refused a reference that would end it as diverged)."""
    _, _, far, t_far = _reference_scan(trajectory, timing.duration, _run_reference_times(timing))
    _check_reach(trajectory, far, t_far, timing.duration)


def _rate_cause(plant: VehicleParams, controller, speed_scale: float, T: float, limit: float) -> str:
    """What makes the closed loop too fast for the step ``T``: the run's speed (quadratic
    drag grows with it) when the loop at rest would be slow enough, else the gains."""
    with np.errstate(all="ignore"):
        at_rest = _closed_loop_rate(plant, controller, 0.0)
    if math.isfinite(at_rest) and at_rest * T <= limit:
        return (f" at the run's speed scale {speed_scale:.3g} m/s (reference speed plus initial velocity: quadratic "
                f"drag; {at_rest:.3g} 1/s at rest)")
    restoring = restoring_rate(plant)
    if restoring * T > limit and restoring >= at_rest:  # the vehicle's own pendulum mode is the fastest rate
        # (a control period of 1e308 s had blamed a 1.9 1/s pendulum for a 21 1/s loop)
        return (f" from the vehicle's restoring moment: its pendulum rate sqrt(B |r_B| / J_min) is {restoring:.3g} "
                f"1/s (mass, volume, r_B and inertia of the vehicle)")
    return " from the controller gains (controller.*) and the vehicle's damping"


def plant_accelerations(plant: VehicleParams, disturbance=None, current=None) -> Callable:
    """``accel(t, p_n, R_nb, nu_b, omega_b, force_b, torque_b) -> (dnu_b, domega_b)``: eq. (2),
    errata, for the true plant under the applied wrench, the disturbance wrench and the current."""
    def accel(t, p, R, nu, om, f, tq):
        if disturbance is not None:
            phi_u, tau_u = disturbance(t, p, R, nu, om)
            f, tq = f + phi_u, tq + tau_u
        v_c = a_c = None
        if current is not None:
            v_c, a_c = current(t, p, R @ nu)
        return body_accelerations(R, nu, om, f, tq, plant, v_c, a_c)

    return accel


#: integration steps of one run at most: 1e9 steps are ~10 minutes compiled and days in numpy
_MAX_STEPS = 1_000_000_000


def check_run_size(duration: float, dt: float, record_dt: float, n_steps: int, n_samples: int, *,
                   max_samples: int | None = _MAX_SAMPLES) -> None:
    """The size limits of one run (``simulate``, the compiled loop and each vehicle of a
    batch alike): at most ``max_samples`` recorded samples (:data:`_MAX_SAMPLES`; None: no
    limit) and :data:`_MAX_STEPS` integration steps, or a ParameterError naming
    ``simulation.duration``. The counts are printed with the digits that tell them from
    the limit (5,000,002 samples had read "5e+06; expected at most 5e+06")."""
    from ..errors import apart

    if max_samples is not None and n_samples > max_samples:
        got, most = apart(n_samples, max_samples)
        raise ParameterError(
            f"simulation.duration: {duration:g} s at a record interval of {record_dt:g} s needs {got} "
            f"samples; expected at most {most} (a shorter duration or a larger record_dt)")
    if n_steps > _MAX_STEPS:
        got, most = apart(n_steps, _MAX_STEPS)
        raise ParameterError(
            f"simulation.duration: {duration:g} s at dt = {dt:g} s is {got} integration steps; expected at "
            f"most {most} (a shorter duration or a larger dt)")


def _count(name: str, total: float, unit: float, what: str) -> int:
    """``total / unit`` as a whole number of periods, or a ParameterError naming ``name``."""
    ratio = total / unit
    if not math.isfinite(ratio) or ratio > 1e12:
        raise ParameterError(f"{name}: {total:g} s is {ratio:.3g} {what}s of {unit:g} s; expected at most 1e12")
    return int(round(ratio))


def _accepts(fn, n: int) -> bool:
    """Whether ``fn`` can be called with ``n`` positional arguments (True where its
    signature cannot be read)."""
    import inspect

    try:
        inspect.signature(fn).bind(*range(n))
    except TypeError:
        return False
    except ValueError:  # a builtin without a signature
        return True
    return True


def check_hooks(current=None, disturbance=None, compensator=None, noise=None, progress=None,
                metadata=None) -> None:
    """Types of ``simulate``'s optional hooks at the entry point (a TypeError naming the
    argument): a current is called ``current(t, p_n, dp_n)``, a disturbance
    ``disturbance(t, p_n, R_nb, nu_b, omega_b)`` (a ConstantWrench given as the current
    ran with its force read as a water velocity), a compensator has the
    :class:`~auvtrack.interfaces.Compensator` methods, noise a ``sampler()``, progress is
    callable and metadata a mapping."""
    from ..interfaces import Compensator

    for name, hook in (("current", current), ("disturbance", disturbance), ("compensator", compensator),
                       ("noise", noise), ("progress", progress), ("metadata", metadata)):
        if isinstance(hook, type):  # int(...) is callable and its signature unreadable: a class is never a hook
            raise ArgumentTypeError(f"simulate: {name}: expected an instance, got the class {hook.__name__}")
    if current is not None and not (callable(current) and _accepts(current, 3) and not _accepts(current, 5)):
        raise ArgumentTypeError(f"simulate: current: expected a current field current(t, p_n, dp_n) -> (v_c_n, a_c_n) "
                        f"(auvtrack.disturbances), got {type(current).__name__}")
    if disturbance is not None and not (callable(disturbance) and _accepts(disturbance, 5)):
        raise ArgumentTypeError(f"simulate: disturbance: expected a wrench disturbance(t, p_n, R_nb, nu_b, omega_b) -> "
                        f"(phi_u_b, tau_u_b) (auvtrack.disturbances), got {type(disturbance).__name__}")
    if compensator is not None and not isinstance(compensator, Compensator):
        raise ArgumentTypeError(f"simulate: compensator: expected an auvtrack.interfaces.Compensator (ObserverCompensation, "
                        f"PaperRejection), got {type(compensator).__name__}")
    if noise is not None and not callable(getattr(noise, "sampler", None)):
        raise ArgumentTypeError(f"simulate: noise: expected a MeasurementNoise, got {type(noise).__name__}")
    as_callback("simulate: progress", progress, "progress(fraction)")
    if metadata is not None and not isinstance(metadata, Mapping):
        raise ArgumentTypeError(f"simulate: metadata: expected a mapping of names to values, got {type(metadata).__name__}")


def check_time_span(fn: str, trajectory: Trajectory, duration: float) -> None:
    """A reference defined only on ``trajectory.time_span()`` (a thrust schedule, a CSV
    track) covers the run's ``[0, duration]``, else a ParameterError before the run (it had
    stopped part-way: "t: expected a time in [0, 0.1] s, got 0.12")."""
    span = hook_span(trajectory, call_hook(trajectory, "time_span"))
    if span is not None and not (span[0] <= 0.0 and duration <= span[1]):
        raise ParameterError(f"{fn}: duration: {describe(duration)} s, but the reference ({type(trajectory).__name__}) is "
                             f"defined on [{describe(span[0])}, {describe(span[1])}] s only; expected a run within it (a shorter "
                             f"duration, or a reference that covers [0, duration])")


def check_water(plant: VehicleParams, disturbance, fn: str = "simulate") -> None:
    """One water per run: a :class:`~auvtrack.disturbances.TetherDrag` (also inside a
    :class:`~auvtrack.disturbances.SumOfWrenches`) has the vehicle's ``rho``, as a scenario's
    tether (the default tether in sea water on a fresh-water vehicle had run "completed")."""
    from ..disturbances.wrenches import TetherDrag

    stack, seen = [disturbance], set()
    while stack:  # parts of parts (10,000 parts had hidden the last), each once
        d = stack.pop()
        if id(d) in seen:
            continue
        seen.add(id(d))
        if isinstance(d, TetherDrag) and d.rho != plant.rho:
            raise ParameterError(f"{fn}: disturbance.rho: the tether's water, {describe(d.rho)} kg/m^3, is not the vehicle's "
                                 f"rho = {describe(plant.rho)} kg/m^3; expected one water per run (TetherDrag(..., "
                                 f"rho=plant.rho))")
        parts = getattr(d, "parts", None)
        if isinstance(parts, (list, tuple)):
            stack.extend(parts)


def check_vbar_weights(compensator, controller) -> None:
    """The weights of ``V_bar`` (33, errata) that the run will record must be finite: a
    damping gain of 5e-324 is positive, yet ``c = 1/(4 eps lambda_min(L))`` overflows, and
    the run failed only while writing its results. V_bar needs the geometric law's V: a
    rival controller (no ``certificate``) records no V_bar and has no weights to check."""
    if compensator is None or getattr(controller, "certificate", None) is None:
        return
    gains = getattr(controller, "gains", None)
    with np.errstate(all="ignore"):
        weights = compensator.vbar_weights(gains)
    c_phi, W_phi, c_tau, W_tau = weights
    if all(np.all(np.isfinite(w)) for w in weights):
        return
    lam = {name: float(np.linalg.eigvalsh(getattr(gains, name)).min()) for name in ("L_nu", "L_omega")
           if gains is not None and hasattr(gains, name)}
    raise GainError(
        f"controller.L_nu / controller.L_omega: the weights of V_bar (33, errata) for {compensator.kind} compensation "
        f"are not finite (c_phi = {float(c_phi):.3g}, c_tau = {float(c_tau):.3g}); expected damping gains, rates "
        f"(eps, observer gains) and bound sets P for which the smallest c with c eps P >= L^-1/4 is a finite number, "
        f"got lambda_min = " + ", ".join(f"{k} {v:.3g}" for k, v in lam.items()))


def check_components(plant, controller, trajectory, initial=None, actuators=None, *, fn: str = "simulate") -> None:
    """Types at the public entry points (``simulate``, the compiled front ends named by
    ``fn``): an :class:`~auvtrack.errors.ArgumentTypeError` naming the argument instead
    of an AttributeError from deep inside. ``initial`` and ``actuators`` are checked when
    given (None: the caller checks or defaults them)."""
    if not isinstance(plant, VehicleParams):
        raise ArgumentTypeError(f"{fn}: plant: expected a VehicleParams (auvtrack.load_vehicle), got "
                                f"{describe(plant)}")
    check_controller(fn, controller)
    if not isinstance(trajectory, Trajectory) or not callable(getattr(trajectory, "sample", None)):
        raise ArgumentTypeError(f"{fn}: trajectory: expected an auvtrack.trajectories.Trajectory (with a method "
                                f"sample(t)), got {describe(trajectory)}")
    if initial is not None and not isinstance(initial, VehicleState):
        raise ParameterError(f"initial: expected a VehicleState, got {type(initial).__name__}")
    if actuators is not None:
        for attr in ("command", "thrust", "wrench", "derivative", "initial_state", "n_states", "names"):
            if not hasattr(actuators, attr):
                raise ArgumentTypeError(f"{fn}: actuators: expected an auvtrack.interfaces.Actuators (missing "
                                        f".{attr}), got {describe(actuators)}")
            if attr not in ("n_states", "names") and not callable(getattr(actuators, attr)):
                raise ArgumentTypeError(f"{fn}: actuators: expected an auvtrack.interfaces.Actuators (a method "
                                        f".{attr}), got .{attr} = {describe(getattr(actuators, attr))}")


def check_controller(fn: str, controller) -> None:
    """``controller`` has the :class:`~auvtrack.interfaces.Controller` protocol's methods
    and a VehicleParams model (``rate_bound`` is optional: without it only the plant's own
    rates are checked), else an ArgumentTypeError naming ``fn``'s ``controller``."""
    for attr in ("demand", "initial_state", "derivative", "params", "n_states"):
        if not hasattr(controller, attr):
            raise ArgumentTypeError(f"{fn}: controller: expected an auvtrack.interfaces.Controller (missing "
                                    f".{attr}), got {describe(controller)}")
        if attr in ("demand", "initial_state", "derivative") and not callable(getattr(controller, attr)):
            raise ArgumentTypeError(f"{fn}: controller: expected an auvtrack.interfaces.Controller (a method "
                                    f".{attr}), got .{attr} = {describe(getattr(controller, attr))}")
    if not isinstance(controller.params, VehicleParams):
        raise ArgumentTypeError(f"{fn}: controller: expected a controller with a VehicleParams model (.params), "
                                f"got {describe(controller.params)}")


def check_initial(fn: str, initial) -> VehicleState:
    """A validated private copy of ``initial``, a :class:`VehicleState` or a 4-sequence
    ``(p_n, R_nb, nu_b, omega_b)`` (checked by :meth:`VehicleState.make`); anything else
    (None, a class, a string, a mapping) is an :class:`~auvtrack.errors.ArgumentTypeError`
    naming ``fn``'s ``initial``."""
    if (isinstance(initial, type) or not is_iterable(initial, sized=True)  # a 0-d array has __len__ and no len
            or not hasattr(initial, "__getitem__") or isinstance(initial, Mapping) or len(initial) != 4):
        raise ArgumentTypeError(f"{fn}: initial: expected a VehicleState or (p_n, R_nb, nu_b, omega_b), "
                                f"got {describe(initial)}")
    return VehicleState.make(*initial)


class RunTiming(NamedTuple):
    """The counts of one run: ``n_periods`` control periods of ``n_sub`` steps ``dt``,
    a record every ``rec_every`` periods (``period = dt`` for continuous control)."""

    duration: float
    dt: float
    period: float
    n_sub: int
    n_periods: int
    rec_every: int
    record_dt: float
    continuous: bool

    @property
    def n_steps(self) -> int:
        return self.n_periods * self.n_sub

    @property
    def n_samples(self) -> int:
        return self.n_periods // self.rec_every + 1


def run_timing(duration, dt, control_rate, record_dt, *, max_samples: int | None = _MAX_SAMPLES) -> RunTiming:
    """The one check of a run's times for ``simulate`` and every compiled front end:
    finite positive numbers (not strings or booleans), a step that divides the control
    period, a record interval that is a multiple of it and divides the duration, a
    duration of whole periods, and the size limits (:func:`check_run_size`;
    ``max_samples=None``: no sample limit). ``control_rate=None`` is
    continuous control (the period is ``dt``; ``record_dt`` defaults to ~0.01 s)."""
    duration = as_float("simulation.duration", duration, positive=True)
    dt = as_float("simulation.dt", dt, positive=True)
    if dt > duration * (1.0 + 1e-9):  # before the control rate, whose range would be empty
        raise ParameterError(f"simulation.dt: {dt:g} s is longer than the run (duration {duration:g} s); expected "
                             f"a step of at most the duration")
    continuous = control_rate is None
    if continuous:
        period, n_sub = dt, 1
    else:
        rate = as_float("simulation.control_rate_hz", control_rate, positive=True)
        period = 1.0 / rate
        if not dt * (1.0 - 1e-9) <= period <= duration * (1.0 + 1e-9):  # 1e308 Hz had blamed dt, 5e-324 Hz "inf s"
            raise ParameterError(
                f"simulation.control_rate_hz: expected a control period 1/rate between dt = {dt:g} s and the "
                f"duration {duration:g} s (a rate in [{1.0 / duration:g}, {1.0 / dt:g}] Hz), got {rate:g} Hz")
        n_sub = _count("simulation.dt", period, dt, "step")
        if n_sub < 1 or abs(n_sub * dt - period) > 1e-9 * period:
            raise ParameterError(
                f"simulation.dt: expected a step that divides the control period {period:g} s (1 / the control rate "
                f"{rate:g} Hz: simulation.control_rate_hz, simulate's control_rate), got dt = {dt:g} s")
    if record_dt is None:
        record_dt = period * max(1, round(0.01 / period)) if continuous else period
    record_dt = as_float("simulation.record_dt", record_dt, positive=True)
    unit = "dt" if continuous else "the control period"
    rec_every = _count("simulation.record_dt", record_dt, period, "control period")
    if rec_every < 1 or abs(rec_every * period - record_dt) > 1e-9 * record_dt:
        raise ParameterError(f"simulation.record_dt: expected a multiple of {unit} ({period:g} s), got {describe(record_dt)} s")
    n_periods = _count("simulation.duration", duration, period, "control period")
    if n_periods < 1 or abs(n_periods * period - duration) > 1e-9 * max(1.0, duration):
        raise ParameterError(f"simulation.duration: expected a multiple of the "
                             f"{'step dt' if continuous else 'control period'} {period:g} s, got {describe(duration)} s")  # :g: "40"
    if n_periods % rec_every:
        raise ParameterError(f"simulation.record_dt: expected a divisor of the duration {describe(duration)} s (so that the "
                             f"final state is recorded), got {describe(record_dt)} s")  # :g had read 5e+06 for 5000000.01
    timing = RunTiming(duration, dt, period, n_sub, n_periods, rec_every, record_dt, continuous)
    check_run_size(duration, dt, record_dt, timing.n_steps, timing.n_samples, max_samples=max_samples)
    return timing


def simulate(
    plant: VehicleParams,
    controller,
    trajectory: Trajectory,
    initial: VehicleState,
    duration: float,
    *,
    dt: float = 0.005,
    control_rate: float | None = 100.0,
    actuators=None,
    current=None,
    disturbance=None,
    compensator=None,
    noise=None,
    record_dt: float | None = None,
    check_steps: bool = True,
    progress: Callable[[float], None] | None = None,
    metadata: dict[str, Any] | None = None,
) -> SimulationResult:
    """Simulate the closed loop and return a :class:`SimulationResult`.

    Parameters
    ----------
    plant : VehicleParams
        The true vehicle (may differ from ``controller.params``, the controller's model).
    controller : Controller
        Any :class:`~auvtrack.interfaces.Controller`, e.g. :class:`~auvtrack.GeometricController`.
    trajectory : Trajectory
    initial : VehicleState
        Initial state; not modified (every input is left untouched).
    duration : float
        Simulated time [s].
    dt : float
        Integration step [s] (RKMK4). Must divide the control period.
    control_rate : float or None
        Controller sample rate [Hz] with zero-order hold; ``None`` evaluates the control
        law continuously (in every integrator stage).
    actuators : Actuators, optional
        Allocation, limits and thruster dynamics (:class:`~auvtrack.actuators.ThrusterActuators`);
        default :class:`~auvtrack.actuators.IdealActuation` (the demand is applied).
    current, disturbance : optional hooks, see :mod:`auvtrack.disturbances`. Objects with
        ``declared_bound()``/``bound_ratio()`` have their bound recorded and checked.
    compensator : optional disturbance compensation, :class:`~auvtrack.control.PaperRejection`
        (eq. 25-30) or :class:`~auvtrack.control.ObserverCompensation`. In sampled mode
        its state is advanced with the measurement held over the period; it sees the
        wrench the actuators *applied*.
    noise : optional :class:`~auvtrack.disturbances.MeasurementNoise`: the controller and the
        compensator see the corrupted state (sampled mode only); errors and V are recorded
        from the true state.
    record_dt : float, optional
        Recording interval [s]; default the control period (continuous mode: the multiple of
        dt nearest 0.01 s).
        Must be a multiple of the control period (of dt in continuous mode).
    check_steps : bool
        Run :func:`check_step_sizes` first (default True).
    progress : callable, optional
        Called with the fraction done (0..1) after each recorded sample.
    metadata : dict, optional
        Stored in the result (e.g. the scenario text).

    Returns
    -------
    SimulationResult
        ``status`` is ``"completed"`` or ``"diverged"`` (state non-finite or > 1e6).

    Examples
    --------
    >>> import numpy as np
    >>> from auvtrack import load_vehicle, GeometricController, GeometricGains, VehicleState
    >>> from auvtrack.trajectories import StationKeeping
    >>> veh = load_vehicle("bluerov2_heavy")
    >>> ctrl = GeometricController(veh, GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    >>> res = simulate(veh, ctrl, StationKeeping(np.zeros(3), np.eye(3)),
    ...                VehicleState.make(p_n=[1.0, 0, 0]), 20.0)
    >>> bool(res.summary().final_position_error < 1e-3)
    True
    """
    actuators = IdealActuation() if actuators is None else actuators
    check_components(plant, controller, trajectory, initial, actuators)
    check_hooks(current, disturbance, compensator, noise, progress, metadata)
    check_vbar_weights(compensator, controller)
    check_water(plant, disturbance)
    initial = check_initial("simulate", initial)  # validated private copy
    if control_rate is None and noise is not None:
        raise ParameterError("noise: measurement noise needs sampled control (control_rate_hz), not continuous")
    timing = run_timing(duration, dt, control_rate, record_dt)
    duration, dt, period, n_sub, n_periods, rec_every, record_dt, continuous = timing
    n_rec = timing.n_samples
    check_time_span("simulate", trajectory, duration)
    if check_flag("simulate", "check_steps", check_steps):  # "no" and nan had been true, an array had raised
        check_step_sizes_of_run(plant, controller, trajectory, initial, timing, compensator, actuators)
    else:
        check_reference_reach(trajectory, timing)

    plant_accel = plant_accelerations(plant, disturbance, current)

    zero3 = np.zeros(3)

    def demand(t, meas, ref, xi_ctrl, xi_comp):
        """Compensation (25)-(26) from the compensator state, then the controller's law."""
        if compensator is None:
            return controller.demand(t, meas, ref, xi_ctrl, None), (zero3, zero3)
        comp = compensator.output(t, xi_comp, *meas)
        return controller.demand(t, meas, ref, xi_ctrl, comp), comp

    p0, R, nu0, om0 = (np.array(a) for a in initial)
    ref0 = trajectory.sample(0.0)
    lay = StateLayout(controller.n_states, compensator.size if compensator is not None else 0, actuators.n_states)
    z = lay.pack(p0, nu0, om0, 0.0, np.asarray(controller.initial_state(0.0, initial, ref0), dtype=float),
                 compensator.initial_state(p0, R, nu0, om0) if compensator is not None else np.zeros(0),
                 np.asarray(actuators.initial_state(), dtype=float))
    recorder = Recorder(n_rec, controller, len(actuators.names), plant_accel, compensator, disturbance, current)
    sampler = noise.sampler() if noise is not None else None
    n_thr = len(actuators.names)

    def derivative(tt, RR, zz, meas, ref, cmd):
        """The closed loop's vector field ``(Omega, z')`` with the thruster commands ``cmd``."""
        s = lay.view(zz)
        thrust = actuators.thrust(cmd, s.actuators)
        f, tq = actuators.wrench(thrust)
        dnu, dom = plant_accel(tt, s.p_n, RR, s.nu_b, s.omega_b, f, tq)
        d_ctrl = controller.derivative(tt, meas, ref, s.controller)
        # digital compensator: the measurement is held over the period; it sees the APPLIED wrench
        d_comp = (compensator.derivative(tt, s.compensator, *meas, f, tq) if compensator is not None
                  else s.compensator)
        d_act = actuators.derivative(cmd, s.actuators)
        return d_ctrl, d_comp, d_act, f, tq, dnu, dom

    if continuous:
        def field(tt, RR, zz):
            s = lay.view(zz)
            meas = VehicleState(s.p_n, RR, s.nu_b, s.omega_b)
            ref = trajectory.sample(tt)
            (f_d, t_d), _ = demand(tt, meas, ref, s.controller, s.compensator)
            cmd = actuators.command(f_d, t_d)
            d_ctrl, d_comp, d_act, _, _, dnu, dom = derivative(tt, RR, zz, meas, ref, cmd)
            diss = recorder.certificate.dissipation(_errors(meas, ref)) if recorder.certificate is not None else 0.0
            return s.omega_b, lay.pack(RR @ s.nu_b, dnu, dom, diss, d_ctrl, d_comp, d_act)

    status, message = "completed", ""
    wall0 = _time.perf_counter()
    dissipated = 0.0
    diss_prev = 0.0
    t = 0.0
    # divergence shows as non-finite numbers: numpy's overflow warnings are not needed for it
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        try:
            for k in range(n_periods + 1):
                t = k * period
                s = lay.view(z)
                if continuous:
                    dissipated = float(s.dissipated[0])
                if k % rec_every == 0 or not continuous:
                    true = VehicleState(s.p_n, R, s.nu_b, s.omega_b)
                    meas = VehicleState(*sampler.corrupt(*true)) if sampler is not None else true
                    ref = trajectory.sample(t)
                    (f_d, t_d), comp = demand(t, meas, ref, s.controller, s.compensator)
                    cmd = actuators.command(f_d, t_d)
                    if not continuous and recorder.certificate is not None:
                        # ZOH: the dissipated energy is the trapezoidal integral of the sampled rate (true state)
                        diss = recorder.certificate.dissipation(_errors(true, ref))
                        if k > 0:
                            dissipated += 0.5 * (diss_prev + diss) * period
                        diss_prev = diss
                    if k % rec_every == 0:
                        thrust = actuators.thrust(cmd, s.actuators)
                        applied = actuators.wrench(thrust)
                        sat = _saturated(actuators, cmd, f_d, t_d) if n_thr else False
                        recorder.record(t, *true, ref, (f_d, t_d), applied, thrust if n_thr else (),
                                        sat, comp, dissipated)
                        if progress is not None:
                            progress(min(1.0, t / duration))
                if k == n_periods:
                    break
                if continuous:
                    R, z = rkmk4_step(field, t, R, z, dt)
                else:
                    def field(tt, RR, zz, meas=meas, ref=ref, cmd=cmd):
                        d_ctrl, d_comp, d_act, _, _, dnu, dom = derivative(tt, RR, zz, meas, ref, cmd)
                        v = lay.view(zz)
                        return v.omega_b, lay.pack(RR @ v.nu_b, dnu, dom, 0.0, d_ctrl, d_comp, d_act)

                    for j in range(n_sub):
                        R, z = rkmk4_step(field, t + j * dt, R, z, dt)
                if not (np.all(np.isfinite(z)) and np.all(np.isfinite(R))) or np.abs(z).max() > _DIVERGENCE_LIMIT:
                    status = "diverged"
                    message = f"state left the finite range after t = {t + period:.6g} s"
                    break
        except (ArithmeticError, ValueError) as exc:
            if isinstance(exc, ValueError) and "math domain" not in str(exc):
                raise
            status = "diverged"
            message = f"numerical overflow near t = {t:.6g} s ({exc})"
    if recorder.n == 0:  # diverged before the first sample: record the initial state as it was
        status, message = "diverged", message or "diverged before the first sample"
    wall = _time.perf_counter() - wall0
    arrays = recorder.arrays()
    bounds = tuple(DeclaredBound(source, str(c.declared_bound())) for source, c in
                   (("disturbance", disturbance), ("current", current))
                   if hasattr(c, "declared_bound") and c.declared_bound())
    info = RunInfo(
        vehicle=plant.key,
        controller_model=controller.params.key,
        controller=controller.describe(),
        actuators=actuators.describe() if hasattr(actuators, "describe") else type(actuators).__name__,
        trajectory=trajectory.describe(),
        compensator=compensator.describe() if compensator is not None else "none",
        measurement_noise=noise.declared_bound() if noise is not None else "none",
        control_mode="continuous" if continuous else "zero-order hold",
        control_rate_hz=0.0 if continuous else 1.0 / period,
        dt=dt,
        duration=duration,
        wall_time_s=wall,
        bounds=bounds,
        auvtrack_version=__version__,
    )
    meta = info.to_metadata()  # the serialised form, for files
    # which loop ran (auvtrack.kernels.simulate_compiled writes "compiled") and its wall time
    meta.update(metadata or {})
    meta.update(path="reference", run_wall_time_s=wall)  # after the caller's: which loop ran is a fact
    return SimulationResult(
        t=np.arange(recorder.n) * rec_every * period, arrays=arrays,
        attitude_error=rotation_angle(arrays["Q"]) if recorder.n else np.zeros(0),
        thrusters={"names": tuple(actuators.names), "thrust_max": np.asarray(actuators.thrust_max, dtype=float),
                   "thrust_min": np.asarray(actuators.thrust_min, dtype=float)},
        status=status, message=message, metadata=meta, info=info,
    )


def _errors(state, ref):
    return tracking_errors(*state, ref)  # (4)


def _saturated(actuators, cmd, f_d, t_d) -> bool:
    """Whether the commands' wrench falls short of the demand (beyond rounding)."""
    if hasattr(actuators, "saturated"):
        return bool(actuators.saturated(cmd, (f_d, t_d)))
    f, tq = actuators.wrench(cmd)
    scale = 1.0 + float(np.abs(f_d).max() + np.abs(t_d).max())
    return bool(np.abs(f - f_d).max() + np.abs(tq - t_d).max() > 1e-9 * scale)
