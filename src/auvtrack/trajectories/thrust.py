"""A reference produced by the nominal vehicle model under a piecewise-constant wrench.

This is how open-loop motion planners (the paper's refs. [6]-[8]) produce references:
the nominal plant, eq. (1)-(2) (errata), is integrated from an initial state under a
schedule of constant body wrenches. The reference therefore satisfies eq. (3) with
``(nu_r0, omega_r) = (nu, Omega)`` of the model, and ``(nu_r0', omega_r')`` is the
model's acceleration, evaluated exactly at the interpolated state.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import Any, ClassVar, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError, SimulationError, describe
from ..geometry import project_so3
from ..models.params import MAX_THRUST, VehicleParams
from ..models.plant import body_accelerations, pack_state, plant_rhs, unpack_state
from ..validation import as_float, as_rotation, as_vector, check_time, readonly, set_field, take_items
from .base import MAX_COORDINATE, MAX_RATE, ReferenceSample, Trajectory, apart_in_time, check_limit

__all__ = ["ThrustSchedule"]

MAX_DURATION = 1e5
"""Longest schedule [s] (27.8 h): the whole reference is integrated at construction."""

_RTOL = 1e-11
#: integration steps of the whole schedule at most (DOP853 at rtol 1e-11; ~1 ms a step, 5 ms on
#: a loaded machine): a construction of seconds, not of hours (7 N and 0.32 N m on a BlueROV2 for
#: 2400 s, within MAX_DURATION, had integrated for over a minute and reached 258 s in 2000 steps;
#: the bundled schedule takes ~150 steps)
MAX_SCHEDULE_STEPS = 2_000
_ATOL = 1e-12


@dataclass(frozen=True, eq=False)
class ThrustSchedule(Trajectory):
    """Nominal-model response to a piecewise-constant body wrench, over ``[0, duration]``.

    Each segment ``[t_i, t_{i+1})`` (the last ends at ``duration``) is integrated
    separately at construction with ``solve_ivp`` (DOP853, rtol 1e-11, atol 1e-12, dense
    output) on the 18-state ``[p_n, R_nb row-major, nu_b, omega_b]`` with
    ``R' = R hat(omega)`` (eq. (1), which is eq. (3) for the reference). At a query the
    dense output is read, ``R`` is projected onto SO(3), ``nu_r0 = nu``,
    ``omega_r = omega`` and ``(nu_r0', omega_r')`` come from
    :func:`~auvtrack.models.plant.body_accelerations` with that segment's wrench (exact
    for the interpolated state). At a switch time the new segment's wrench is used.

    Parameters
    ----------
    params : VehicleParams
        The nominal vehicle (restoring forces, drag, added mass all included).
    p0_n : array_like, shape (3,)
        Initial position, NED [m].
    R0_nr : array_like, shape (3, 3)
        Initial attitude, body -> NED.
    nu0 : array_like, shape (3,)
        Initial body linear velocity [m/s].
    omega0 : array_like, shape (3,)
        Initial body angular velocity [rad/s].
    schedule : sequence of (t_i, force_b, torque_b)
        Switch time [s] (the first must be 0, strictly increasing, all below
        ``duration``), applied body force (3,) [N] and torque (3,) [N m] - the control
        wrench ``phi_c, tau_c`` of eq. (2), on top of the restoring and drag terms.
    duration : float
        End time [s], positive, at most :data:`MAX_DURATION` (1e5 s); queries outside
        ``[0, duration]`` raise ConfigError.

    Examples
    --------
    >>> import numpy as np
    >>> from auvtrack.models import load_vehicle
    >>> from auvtrack.trajectories import ThrustSchedule
    >>> rov = load_vehicle("bluerov2_heavy")
    >>> ref = ThrustSchedule(rov, p0_n=[0, 0, 2], R0_nr=np.eye(3), nu0=[0, 0, 0], omega0=[0, 0, 0],
    ...                      schedule=[(0.0, [20.0, 0, 0], [0, 0, 0]), (5.0, [0, 0, 0], [0, 0, 2.0])],
    ...                      duration=10.0)
    >>> bool(ref.sample(5.0).nu_r0[0] > 0.3)
    True
    """

    kind: ClassVar[str] = "thrust_schedule"

    params: VehicleParams
    p0_n: NDArray[np.float64]
    R0_nr: NDArray[np.float64]
    nu0: NDArray[np.float64]
    omega0: NDArray[np.float64]
    schedule: Sequence[tuple[float, ArrayLike, ArrayLike]]
    duration: float
    _times: NDArray[np.float64] = field(init=False, repr=False)
    _wrenches: tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...] = field(init=False, repr=False)
    _segments: tuple[Any, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not isinstance(self.params, VehicleParams):
            raise ConfigError(f"params: expected a VehicleParams (see load_vehicle), got {describe(self.params)}")
        set_field(self, "p0_n", as_vector("p0_n", self.p0_n))
        set_field(self, "R0_nr", as_rotation("R0_nr", self.R0_nr))
        set_field(self, "nu0", as_vector("nu0", self.nu0))
        set_field(self, "omega0", as_vector("omega0", self.omega0))
        # the limits of every reference (trajectories.base): 1e200 had reached plant_rhs as "t: ... nan"
        check_limit("p0_n", self.p0_n, MAX_COORDINATE, "m")
        check_limit("nu0", self.nu0, MAX_RATE, "m/s")
        check_limit("omega0", self.omega0, MAX_RATE, "rad/s")
        T = as_float("duration", self.duration, positive=True)
        if T > MAX_DURATION:  # DOP853 with rtol 1e-11 over 1e308 s never ends
            raise ConfigError(f"duration: expected at most {MAX_DURATION:g} s (integrated at construction), got {describe(T)}")
        set_field(self, "duration", T)
        times, wrenches, clean = self._check_schedule(self.schedule, T)
        set_field(self, "schedule", clean)
        set_field(self, "_times", readonly(times))
        set_field(self, "_wrenches", wrenches)
        set_field(self, "_segments", self._integrate(times, wrenches, T))

    @staticmethod
    def _check_schedule(schedule: Any, T: float):
        try:
            rows = take_items("schedule", schedule)
        except TypeError:
            raise ConfigError(
                f"schedule: expected a sequence of (t, force_b, torque_b), got {describe(schedule)}"
            ) from None
        if not rows:
            raise ConfigError("schedule: expected at least one (t, force_b, torque_b) entry, got []")
        if len(rows) > MAX_SCHEDULE_STEPS:  # each segment is integrated: 90,000 had built for over 100 s
            raise ConfigError(f"schedule: {len(rows)} segments; expected at most {MAX_SCHEDULE_STEPS} (each is "
                              f"integrated at construction, MAX_SCHEDULE_STEPS steps in all)")
        times: list[float] = []
        wrenches = []
        for i, row in enumerate(rows):
            try:
                t, f, tau = row
            except (TypeError, ValueError):
                raise ConfigError(
                    f"schedule[{i}]: expected (t, force_b(3), torque_b(3)), got {describe(row)}"
                ) from None
            times.append(as_float(f"schedule[{i}].t", t))
            wrenches.append((as_vector(f"schedule[{i}].force_b", f), as_vector(f"schedule[{i}].torque_b", tau)))
            for key, value, unit in (("force_b", wrenches[-1][0], "N"), ("torque_b", wrenches[-1][1], "N m")):
                check_limit(f"schedule[{i}].{key}", value, MAX_THRUST, unit, " (models.params.MAX_THRUST per axis)")
        if times[0] != 0.0:
            raise ConfigError(f"schedule[0].t: expected the first switch time to be 0.0 s, got {describe(times[0])}")
        for i in range(1, len(times)):
            if not times[i] > times[i - 1]:
                raise ConfigError(
                    f"schedule[{i}].t: expected strictly increasing switch times, got {describe(times[i])} "
                    f"after {describe(times[i - 1])}"
                )
            if not apart_in_time(times[i], times[i - 1], 1.0 / MAX_RATE):  # as CSV knots (1e-9 s had been taken)
                raise ConfigError(
                    f"schedule[{i}].t: expected switch times at least {1.0 / MAX_RATE:g} s apart (a time scale of at "
                    f"most MAX_RATE = {MAX_RATE:g} 1/s), got {describe(times[i])} after {describe(times[i - 1])}")
        if not apart_in_time(T, times[-1], 1.0 / MAX_RATE):  # 1e-9 s before the end had been taken: it never acts
            raise ConfigError(
                f"schedule[{len(times) - 1}].t: expected a switch time below duration={describe(T)} by at least "
                f"{1.0 / MAX_RATE:g} s, got {describe(times[-1])}"
            )
        clean = tuple((t, f, tau) for t, (f, tau) in zip(times, wrenches))
        return np.array(times), tuple(wrenches), clean

    def _integrate(self, times: NDArray, wrenches, T: float) -> tuple[Any, ...]:
        """Each segment integrated as ``solve_ivp(method="DOP853", dense_output=True)`` does
        (the same steps, the same OdeSolution), at most :data:`MAX_SCHEDULE_STEPS` steps in all."""
        from scipy.integrate import DOP853, OdeSolution  # lazily (import cost)

        x = pack_state(self.p0_n, self.R0_nr, self.nu0, self.omega0)
        ends = list(times[1:]) + [T]
        segments = []
        steps = 0
        for t0, t1, (f, tau) in zip(times, ends, wrenches):
            u = np.concatenate([f, tau])
            solver = DOP853(lambda t, y: plant_rhs(t, y, u, self.params), float(t0), x, float(t1),  # eq. (1)-(2)
                            rtol=_RTOL, atol=_ATOL)
            ts, pieces = [float(t0)], []
            while solver.status == "running":
                solver.step()
                if solver.status == "failed":
                    raise SimulationError(f"schedule segment [{t0:g}, {t1:g}] s: integration failed: step size "
                                          f"became too small")
                ts.append(solver.t)
                pieces.append(solver.dense_output())
                steps += 1
                if steps > MAX_SCHEDULE_STEPS:
                    raise ConfigError(
                        f"duration: {T:g} s of this schedule needs more than {MAX_SCHEDULE_STEPS} integration steps "
                        f"(reached t = {solver.t:.4g} s; the vehicle's response is fast for so long a schedule); "
                        f"expected a shorter duration or a gentler schedule")
            segments.append(OdeSolution(ts, pieces))
            p, R, nu, om = unpack_state(solver.y.copy())
            x = pack_state(p, project_so3(R), nu, om)  # restart each segment on SO(3)
        return tuple(segments)

    def time_span(self) -> tuple[float, float]:
        """``(0, duration)``: the schedule is integrated over it only."""
        return 0.0, self.duration

    def sample(self, t: float) -> ReferenceSample:
        t = check_time("ThrustSchedule.sample: t", t, 0.0, self.duration)
        i = max(0, bisect.bisect_right(self._times.tolist(), t) - 1)
        p, R, nu, om = unpack_state(self._segments[i](t))
        R = project_so3(R)
        f, tau = self._wrenches[i]
        dnu, dom = body_accelerations(R, nu, om, f, tau, self.params)  # eq. (2); nu_r0 = nu, omega_r = Omega in eq. (3)
        return ReferenceSample(p.copy(), R, nu.copy(), om.copy(), dnu, dom)

    @property
    def switch_times(self) -> NDArray[np.float64]:
        """Switch times of the schedule [s] (read-only)."""
        return self._times

    def describe(self) -> str:
        return (f"{self.params.key} under {len(self._times)} constant-thrust segment(s) "
                f"over {self.duration:g} s")
