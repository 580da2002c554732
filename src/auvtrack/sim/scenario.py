"""Scenario files: one TOML file -> validated objects -> a simulation.

Sections: ``[scenario]`` (name, description), ``[vehicle]``, ``[trajectory]`` (``type`` selects
the family), ``[controller]``, ``[initial]``, ``[simulation]``, ``[output]``. Every key is
checked; an unknown key, a wrong type or a bad value is a :class:`~auvtrack.errors.ConfigError`
that names the key (``controller.K``), the value and what was expected. Units are SI;
keys ending in ``_deg`` or ``_deg_s`` take degrees (the only place degrees are accepted).
See ``docs/scenarios.md`` for the full key reference.
"""

from __future__ import annotations

import math
import sys
import re
import warnings
from os import PathLike
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, Strict, ValidationError, field_validator, model_validator

from ..control import GeometricController, GeometricGains, LinearShaping, LogShaping
from ..disturbances.currents import MIN_RANGE
from ..disturbances.wrenches import TETHER_DIAMETER, TETHER_DRAG_COEFFICIENT, TETHER_LENGTH
from ..errors import ArgumentTypeError, AuvtrackError, ConfigError, InputFileError, StabilityError, apart, describe
from ..geometry import euler_zyx_to_matrix, quat_wxyz_to_matrix
from ..models import VehicleParams, load_vehicle
from ..models.params import RHO_RANGE, bundled_vehicles
from ..trajectories import (AttitudeFlip, ConstantTwist, CsvTrajectory, FeasibilityWarning, StationKeeping,
                            ThrustSchedule, Trajectory, figure_eight, helix_with_attitude)
from ..trajectories.base import MAX_RATE, apart_in_time
from ..trajectories.flip import septic_profile
from ..validation import exact_text
from .result import SimulationResult
from .simulate import simulate
from .state import VehicleState

__all__ = ["Scenario", "load_scenario", "parse_scenario", "scenario_from_dict", "build_run", "run_scenario", "bundled_scenarios",
           "bundled_scenario_path", "DEFAULT_SCENARIO"]

DEFAULT_SCENARIO = "helix_default"

# Sections validate strictly (a TOML value must have the documented type: no "1.0" or true
# for a number, no "yes" for a boolean; an integer is accepted where a float is expected).
# TOML arrays arrive as lists, so the tuples themselves are lax; their elements are strict.
Vec3 = Annotated[tuple[float, float, float], Strict(False)]
#: an angle in degrees within one turn either way (1e308 degrees is no attitude: every value
#: that large is a multiple of 360 in floating point)
AngleDeg = Annotated[float, Field(ge=-360.0, le=360.0)]
Angles3Deg = Annotated[tuple[AngleDeg, AngleDeg, AngleDeg], Strict(False)]
#: the scale of the world and of a vehicle's motion: beyond these a value is no vehicle's
#: (1e308 m had reached the integrator and ended as "diverged", naming no key)
#: positions stay well inside the loops' divergence limit (|state| <= 1e6, sim.simulate._DIVERGENCE_LIMIT):
#: a circle centred 2e6 m away had ended "diverged" at its first step
POSITION_LIMIT, SPEED_LIMIT, RATE_LIMIT_DEG_S = 1e5, 1e3, 1e5  # m, m/s, deg/s
Coordinate = Annotated[float, Field(ge=-POSITION_LIMIT, le=POSITION_LIMIT)]
Speed = Annotated[float, Field(ge=-SPEED_LIMIT, le=SPEED_LIMIT)]
RateDeg = Annotated[float, Field(ge=-RATE_LIMIT_DEG_S, le=RATE_LIMIT_DEG_S)]
Position3 = Annotated[tuple[Coordinate, Coordinate, Coordinate], Strict(False)]
Velocity3 = Annotated[tuple[Speed, Speed, Speed], Strict(False)]
Rate3Deg = Annotated[tuple[RateDeg, RateDeg, RateDeg], Strict(False)]
Length = Annotated[float, Field(gt=0, le=POSITION_LIMIT)]  # a positive size [m]: a radius, an amplitude
TimeS = Annotated[float, Field(ge=0, le=1e12)]  # a time within a run [s] (trajectories.base.MAX_TIME)
Matrix3 = Union[float, Vec3, Annotated[tuple[Vec3, Vec3, Vec3], Strict(False)]]


class _Section(BaseModel):
    #: library parameter -> scenario key, for the messages of errors raised while building
    #: (:func:`keyed_message`); a parameter that is also a key of the section needs no entry
    _KEYS: ClassVar[dict[str, str]] = {}

    def time_scales(self) -> dict[str, float]:
        """``{scenario key: seconds}``: the shortest times over which this part of the
        scenario changes (a period, a manoeuvre's length); checked against the step by
        :func:`_check_time_scales`."""
        return {}

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, strict=True)


class _Attitude(_Section):
    """Attitude as ZYX Euler angles (roll, pitch, yaw) in degrees or a (w, x, y, z) quaternion."""

    _KEYS: ClassVar[dict[str, str]] = {"quaternion": "quaternion_wxyz", "q": "quaternion_wxyz",
                                       "R_nb": "attitude_rpy_deg / quaternion_wxyz",
                                       "R_nr": "attitude_rpy_deg / quaternion_wxyz",
                                       "p_n": "position", "nu_b": "velocity", "omega_b": "angular_velocity_deg_s"}

    attitude_rpy_deg: Angles3Deg | None = None
    quaternion_wxyz: Annotated[tuple[float, float, float, float], Strict(False)] | None = None

    @model_validator(mode="after")
    def _one_attitude(self):
        if self.attitude_rpy_deg is not None and self.quaternion_wxyz is not None:
            raise ValueError("give attitude_rpy_deg or quaternion_wxyz, not both")
        return self

    def rotation(self) -> np.ndarray:
        if self.quaternion_wxyz is not None:
            return quat_wxyz_to_matrix(self.quaternion_wxyz)
        if self.attitude_rpy_deg is not None:
            return euler_zyx_to_matrix(np.radians(self.attitude_rpy_deg))
        return np.eye(3)


class ScenarioMeta(_Section):
    # a file-name stem for the outputs: no path, not "." / ".." (hidden "...nc"), short enough for a file system
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", max_length=128)
    description: str = ""

    @field_validator("name")
    @classmethod
    def _not_a_dot_name(cls, name: str) -> str:
        if name in (".", ".."):
            raise ValueError(f"expected a file-name stem (outputs are NAME.nc, NAME.png), got {describe(name)}")
        return name


class VehicleSection(_Section):
    name: str = Field(default="bluerov2_heavy", min_length=1)  # a bundled key or a .toml path (from the scenario)


# -- trajectories -----------------------------------------------------------------------

class StationKeepingSpec(_Attitude):
    type: Literal["station_keeping"]
    position: Position3 = (0.0, 0.0, 0.0)

    def build(self, ctx):
        return StationKeeping(np.array(self.position), self.rotation())


class LineSpec(_Attitude):
    type: Literal["line"]
    start: Position3 = (0.0, 0.0, 0.0)
    speed: Speed

    def build(self, ctx):
        return ConstantTwist.line(np.array(self.start), self.rotation(), self.speed)


class CircleSpec(_Section):
    type: Literal["circle"]
    _KEYS: ClassVar[dict[str, str]] = {"angular_rate": "speed / radius", "center_n": "center"}
    center: Position3 = (0.0, 0.0, 0.0)
    radius: Annotated[float, Field(le=POSITION_LIMIT)]
    speed: Speed
    heading_deg: AngleDeg = 0.0
    clockwise: bool = True

    def build(self, ctx):
        return ConstantTwist.circle(np.array(self.center), self.radius, self.speed, math.radians(self.heading_deg),
                                    self.clockwise)


class HelixSpec(CircleSpec):
    type: Literal["helix"]  # type: ignore[assignment]
    climb_rate: Speed = 0.0

    def build(self, ctx):
        return ConstantTwist.helix(np.array(self.center), self.radius, self.speed, self.climb_rate,
                                   math.radians(self.heading_deg), self.clockwise)


class ConstantTwistSpec(_Attitude):
    type: Literal["constant_twist"]
    start: Position3 = (0.0, 0.0, 0.0)
    velocity: Velocity3
    angular_velocity_deg_s: Rate3Deg

    def build(self, ctx):
        return ConstantTwist(np.array(self.start), self.rotation(), np.array(self.velocity),
                             np.radians(self.angular_velocity_deg_s))


#: the smallest flip or oscillation amplitude [deg]: far below an attitude sensor's resolution (~0.1 deg)
MIN_FLIP_DEG = 0.01


class _Oscillations(_Section):
    """Tangent yaw plus an offset, sinusoidal roll and pitch (degrees and Hz at this edge)."""

    roll_amplitude_deg: AngleDeg = 12.0
    pitch_amplitude_deg: AngleDeg = 10.0
    roll_frequency_hz: float = Field(default=0.02, ge=0)
    pitch_frequency_hz: float = Field(default=0.03, ge=0)
    yaw_offset_deg: AngleDeg = 0.0

    _KEYS: ClassVar[dict[str, str]] = {
        "pitch": "pitch_amplitude_deg", "roll": "roll_amplitude_deg", "roll_amplitude": "roll_amplitude_deg",
        "pitch_amplitude": "pitch_amplitude_deg", "roll_frequency": "roll_frequency_hz",
        "pitch_frequency": "pitch_frequency_hz", "yaw_offset": "yaw_offset_deg", "angular_rate": "speed / radius",
        "center_n": "center"}

    @model_validator(mode="after")
    def _oscillations_that_oscillate(self):
        for axis in ("roll", "pitch"):
            amp, freq = getattr(self, f"{axis}_amplitude_deg"), getattr(self, f"{axis}_frequency_hz")
            if 0.0 < abs(amp) < MIN_FLIP_DEG and f"{axis}_amplitude_deg" in self.model_fields_set:  # 1e-9 deg had run
                raise ValueError(f"{axis}_amplitude_deg: {amp:.12g} deg is below an attitude sensor's resolution and "
                                 f"changes nothing; expected |{axis}_amplitude_deg| >= {MIN_FLIP_DEG:g} deg (or 0)")
            if amp != 0.0 and freq == 0.0 and f"{axis}_amplitude_deg" in self.model_fields_set:
                raise ValueError(f"{axis}_frequency_hz: 0 keeps the {axis} at amplitude * sin(0) = 0, so "
                                 f"{axis}_amplitude_deg = {amp:g} changes nothing; expected a frequency > 0 (or "
                                 f"{axis}_amplitude_deg = 0)")
            if amp == 0.0 and freq > 0.0 and f"{axis}_frequency_hz" in self.model_fields_set:
                raise ValueError(f"{axis}_frequency_hz: {freq:g} Hz with {axis}_amplitude_deg = 0 changes nothing; "
                                 f"expected a non-zero {axis}_amplitude_deg (or leave {axis}_frequency_hz out)")
        return self

    def time_scales(self) -> dict[str, float]:
        return {f"{k}": 1.0 / getattr(self, k) for k in ("roll_frequency_hz", "pitch_frequency_hz") if getattr(self, k) > 0}

    def oscillations(self) -> dict[str, float]:
        return dict(roll_amplitude=math.radians(self.roll_amplitude_deg),
                    pitch_amplitude=math.radians(self.pitch_amplitude_deg),
                    roll_frequency=self.roll_frequency_hz, pitch_frequency=self.pitch_frequency_hz,
                    yaw_offset=math.radians(self.yaw_offset_deg))


class HelixAttitudeSpec(_Oscillations):
    type: Literal["helix_attitude"]
    radius: Length = 3.0
    speed: Speed = 0.4
    climb_rate: Speed = 0.05
    center: Annotated[tuple[Coordinate, Coordinate], Strict(False)] = (0.0, 0.0)  # within POSITION_LIMIT, as every
    z0: Coordinate = 2.0  # position (1e6 m had diverged at the first step)
    clockwise: bool = True

    def build(self, ctx):
        return helix_with_attitude(radius=self.radius, speed=self.speed, climb_rate=self.climb_rate,
                                   center=self.center, z0=self.z0, clockwise=self.clockwise, **self.oscillations())


class FigureEightSpec(_Oscillations):
    type: Literal["figure_eight"]
    amplitude_x: Length = 8.0
    amplitude_y: Length = 8.0
    period: float = Field(default=2 * math.pi / 0.04, gt=0, le=1e7)  # 1e7 s: 116 days per loop
    center: Position3 = (0.0, 0.0, 5.0)  # within POSITION_LIMIT
    depth_amplitude: Coordinate = 1.0
    roll_amplitude_deg: AngleDeg = 10.0
    pitch_amplitude_deg: AngleDeg = 8.0
    pitch_frequency_hz: float = Field(default=0.015, ge=0)

    _KEYS: ClassVar[dict[str, str]] = {**_Oscillations._KEYS, "angular_rate": "period", "center_n": "center"}

    def time_scales(self) -> dict[str, float]:
        return {**super().time_scales(), "period": self.period}

    def build(self, ctx):
        return figure_eight(amplitude_x=self.amplitude_x, amplitude_y=self.amplitude_y,
                            angular_rate=2 * math.pi / self.period, center_n=self.center,
                            depth_amplitude=self.depth_amplitude, **self.oscillations())


class FlipSpec(_Attitude):
    type: Literal["flip"]
    position: Position3 = (0.0, 0.0, 0.0)  # the other references' limits (had been any finite vector)
    axis: Vec3 = (1.0, 0.0, 0.0)
    angle_deg: float = Field(default=180.0, ge=-1e9, le=1e9)
    duration: Annotated[float, Field(gt=0, le=1e12)]
    t_start: TimeS = 0.0
    velocity: Velocity3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _a_flip(self):
        if abs(self.angle_deg) < MIN_FLIP_DEG:  # 1.8e-4 deg had been accepted
            raise ValueError(f"angle_deg: {self.angle_deg:.12g} deg is no flip (the reference keeps station to below "
                             f"an attitude sensor's resolution); expected |angle_deg| >= {MIN_FLIP_DEG:g}, or "
                             f"type = 'station_keeping'")
        return self

    def time_scales(self) -> dict[str, float]:
        # the manoeuvre, and the time one turn takes at the mean rate (1e6 deg in 20 s was 1.4 steps a turn)
        turns = abs(self.angle_deg) / 360.0
        return {"duration": self.duration, **({"angle_deg": self.duration / turns} if turns > 1.0 else {})}

    def build(self, ctx):
        if self.t_start >= ctx["duration"]:
            raise ConfigError(f"trajectory.t_start: expected a start time below simulation.duration = "
                              f"{ctx['duration']:g} s, got {describe(self.t_start)} (the flip would start after the run ends)")
        within = ctx["duration"] - self.t_start
        done = septic_profile(within / self.duration)[0]
        if done < MIN_FLIP_FRACTION:  # 2e7 s in a 40 s run had turned 0.0 deg: a station keeping in disguise
            lo, hi = 0.0, 1.0  # the tau at which the profile reaches MIN_FLIP_FRACTION
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if septic_profile(mid)[0] < MIN_FLIP_FRACTION else (lo, mid)
            raise ConfigError(
                f"trajectory.duration: a flip of {exact_text(self.duration)} s from t_start = {exact_text(self.t_start)} s "
                f"has turned "
                f"{done * abs(self.angle_deg):.4g} deg of its {abs(self.angle_deg):g} deg ({100 * done:.4g} %) when the "
                f"run ends (simulation.duration = {ctx['duration']:g} s); expected at least "
                f"{100 * MIN_FLIP_FRACTION:g} % of the angle within the run, i.e. duration <= {within / hi:.5g} s "
                f"(or a longer run)")
        return AttitudeFlip(np.array(self.position), self.rotation(), np.array(self.axis), self.duration,
                            math.radians(self.angle_deg), self.t_start, np.array(self.velocity))


class ThrustSegment(_Section):
    t: TimeS
    force: Vec3 = (0.0, 0.0, 0.0)
    torque: Vec3 = (0.0, 0.0, 0.0)


#: turns a thrust schedule's body may make at most (bounded from its torques before it is integrated:
#: a torque of 1e30 N m made the integration run for ever)
MAX_SCHEDULE_TURNS = 1e4


class ThrustScheduleSpec(_Attitude):
    type: Literal["thrust_schedule"]
    vehicle: str | None = None  # default: the scenario's vehicle
    position: Vec3 = (0.0, 0.0, 0.0)
    velocity: Vec3 = (0.0, 0.0, 0.0)
    angular_velocity_deg_s: Vec3 = (0.0, 0.0, 0.0)
    segments: list[ThrustSegment] = Field(min_length=1)

    def build(self, ctx):
        duration = float(ctx["duration"])  # the schedule covers the run: [0, simulation.duration]
        for i, seg in enumerate(self.segments):
            if not apart_in_time(duration, seg.t, 1.0 / MAX_RATE):  # 1e-9 s before the end had been taken
                raise ConfigError(f"trajectory.segments[{i}].t: expected a switch time below simulation.duration = "
                                  f"{duration:g} s by at least {1.0 / MAX_RATE:g} s, got {describe(seg.t)} (the segment would "
                                  f"start as the run ends)")
        params = ctx["vehicle"] if self.vehicle is None else _load_vehicle(self.vehicle, ctx["folder"],
                                                                             "trajectory.vehicle")
        # the schedule is integrated (DOP853, rtol 1e-11) at construction: its cost grows with the turns the
        # body makes; |omega| <= |omega0| + max|tau| T / lambda_min(J) (Euler's equations, drag only slows it)
        T = float(ctx["duration"])
        lam = float(np.linalg.eigvalsh(params.J).min())
        tau = max(_length(seg.torque) for seg in self.segments)
        spun = _length(np.radians(self.angular_velocity_deg_s)) * T / (2 * math.pi)  # initial spin
        torqued = tau * T / lam * T / (2 * math.pi)
        turns = spun + torqued
        if not turns <= MAX_SCHEDULE_TURNS:
            i = max(range(len(self.segments)), key=lambda j: float(np.linalg.norm(self.segments[j].torque)))
            culprit = (f"trajectory.angular_velocity_deg_s: {list(self.angular_velocity_deg_s)} deg/s" if spun >= torqued
                       else f"trajectory.segments[{i}].torque: {list(self.segments[i].torque)} N m")  # the larger part
            top, _ = apart(turns, MAX_SCHEDULE_TURNS)
            raise ConfigError(
                f"{culprit} would spin the vehicle up to {top} turns in {T:g} s ({spun:.3g} from the initial "
                f"spin, {torqued:.3g} from the torques, bound from lambda_min(J) = {lam:.3g} kg m^2); expected at "
                f"most {MAX_SCHEDULE_TURNS:g} turns (smaller torques, angular_velocity_deg_s or a shorter run)")
        # and the speed: |v| <= |v0| + min(F T / lambda_min(M), terminal speed against drag); 1e10 N had
        # integrated for 93 s (1e30: for ever) into a reference at 1e4 m/s
        f_max = max(_length(seg.force) for seg in self.segments)
        v0 = _length(self.velocity)
        m_min = float(np.linalg.eigvalsh(params.M).min())
        with np.errstate(all="ignore"):
            reach = min(f_max * T / m_min, _terminal_speed(f_max, params.linear_damping[:3],
                                                           params.quadratic_damping[:3]) or math.inf)
        if not v0 + reach <= SPEED_LIMIT:
            i = max(range(len(self.segments)), key=lambda j: float(np.linalg.norm(self.segments[j].force)))
            culprit = (f"trajectory.velocity: {list(self.velocity)} m/s" if v0 >= reach
                       else f"trajectory.segments[{i}].force: {list(self.segments[i].force)} N")  # the larger part
            top, most = apart(v0 + reach, SPEED_LIMIT)  # 1000.28 had read "up to 1e+03 ... at most 1000"
            raise ConfigError(
                f"{culprit} would drive the reference up to {top} m/s in {T:g} s ({v0:.6g} initially, "
                f"{reach:.3g} from the forces, bound from lambda_min(M) = {m_min:.3g} kg and the drag); expected "
                f"at most {most} m/s (smaller forces, velocity or a shorter run)")
        try:
            return ThrustSchedule(params, np.array(self.position), self.rotation(), np.array(self.velocity),
                                  np.radians(self.angular_velocity_deg_s),
                                  [(s.t, s.force, s.torque) for s in self.segments], ctx["duration"])
        except ConfigError as exc:  # the library's schedule[i].force_b is the file's segments[i].force
            msg = re.sub(r"^(ThrustSchedule\.)?schedule(\[(\d+)\](\.(t|force|torque)(_b)?)?)?",
                         lambda m: "trajectory.segments" + (f"[{m[3]}]" if m[3] else "") + (f".{m[5]}" if m[5] else ""),
                         str(exc))  # the count too: "schedule: 90000 segments" had kept the library's name
            msg = re.sub(r"^duration:", "simulation.duration:", msg)  # the schedule covers the run
            raise type(exc)(msg) from None


class CsvSpec(_Section):
    type: Literal["csv"]
    file: str
    interpolation: Literal["cubic", "pchip"] = "cubic"  # pchip: shape-preserving, C^1 (csv_track module docstring)
    max_deviation: float | None = Field(default=0.25, gt=0)  # m; warn when the track strays farther from its rows

    def build(self, ctx):
        path = _resolve(self.file, ctx["folder"], "trajectory.file")
        traj = CsvTrajectory.from_csv(path, interpolation=self.interpolation, max_deviation=self.max_deviation)
        duration = ctx.get("duration", traj.t_end)
        if traj.t_start > 0.0 or traj.t_end < duration:
            raise ConfigError(
                f"trajectory.file {describe(str(path))}: the track covers {exact_text(traj.t_start)}-{exact_text(traj.t_end)} s, "
                f"expected it to cover the run, 0-{exact_text(float(duration))} s (simulation.duration)"  # :g: "0-4 s"
            )
        return traj


class _MissionSpec(_Section):
    """Timing, corner and heading keys shared by ``waypoints`` and ``survey`` (docs/missions.md)."""

    max_speed: float = Field(default=0.5, gt=0)  # m/s
    max_acceleration: float = Field(default=0.1, gt=0)  # m/s^2, along the path
    max_lateral_acceleration: float | None = Field(default=None, gt=0)  # m/s^2 in turns (default max_acceleration)
    max_yaw_rate_deg_s: float | None = Field(default=None, ge=1e-3, le=RATE_LIMIT_DEG_S)  # 1e-3: 50 h a half turn
    tolerance: float = Field(default=0.5, gt=0)  # m, largest distance of the path from the polygon / waypoints
    turn_radius: float | None = Field(default=None, gt=0)  # m, minimum radius of curvature (default: from tolerance)
    heading: Literal["path", "fixed", "towards"] = "path"
    heading_deg: AngleDeg = 0.0  # "fixed": the yaw; "path" / "towards": an offset
    look_at: Annotated[tuple[float, float], Strict(False)] | None = None  # "towards": (north, east) [m]
    check_feasibility: bool = True  # inverse-dynamics thrust demand against the vehicle's thrusters, before running
    thrust_margin: float = Field(default=0.8, ge=0.01, le=1)  # fraction of each thruster limit the reference may use


    # library parameter -> scenario key (errors name the key of the file)
    _KEYS: ClassVar[dict[str, str]] = {
        "waypoints": "positions", "max_yaw_rate": "max_yaw_rate_deg_s", "yaw": "heading_deg",
        "attitudes": "attitudes_rpy_deg / quaternions_wxyz / headings_deg"}

    def _mission_kwargs(self) -> dict:
        return dict(max_speed=self.max_speed, max_acceleration=self.max_acceleration, tolerance=self.tolerance,
                    turn_radius=self.turn_radius, max_lateral_acceleration=self.max_lateral_acceleration,
                    max_yaw_rate=None if self.max_yaw_rate_deg_s is None else math.radians(self.max_yaw_rate_deg_s),
                    yaw=math.radians(self.heading_deg), look_at=self.look_at)

    def _finish(self, make, ctx):
        """Build the mission, name errors by their key and check the thrust demand."""
        try:
            traj = make()
        except ConfigError as exc:
            msg = str(exc)
            name, _, rest = msg.partition(":")
            key = self._KEYS.get(name, name)
            raise type(exc)(f"trajectory.{key}:{rest}" if name.isidentifier() else f"trajectory: {msg}") from None
        veh = ctx.get("vehicle")
        if not self.check_feasibility or veh is None:
            return traj
        if ctx.get("ideal_actuation", False) or not veh.thrusters:
            why = ("[actuators] type = 'ideal'" if veh.thrusters else f"vehicle {veh.key!r} has no [[thrusters]]")
            warnings.warn(FeasibilityWarning(
                f"trajectory.check_feasibility: the thrust check was skipped: {why}, so the demanded wrench is "
                f"applied whatever its size (no thruster limits to check the mission against); set "
                f"check_feasibility = false to silence this"), stacklevel=2)
            return traj
        current = ctx.get("current")
        v_c = None
        if isinstance(current, ConstantCurrentSpec):
            v_c = np.array(current.velocity, dtype=float)  # drag on the velocity relative to the water
        elif current is not None:
            warnings.warn(FeasibilityWarning(
                f"trajectory.check_feasibility: the thrust check assumes still water: the {current.type!r} current "
                f"is not constant (only a constant current is included in the demand)"), stacklevel=2)
        from ..trajectories.waypoints import MAX_FEASIBILITY_SAMPLES

        step = 0.1  # WaypointMission.feasibility's default sampling step [s]
        if traj.t_end > step * MAX_FEASIBILITY_SAMPLES:  # its "dt" is no key of the scenario's
            raise ConfigError(
                f"trajectory.check_feasibility: the mission lasts {traj.t_end:.6g} s, longer than the thrust check "
                f"covers ({MAX_FEASIBILITY_SAMPLES} samples {step:g} s apart: {step * MAX_FEASIBILITY_SAMPLES:g} s); "
                f"expected a shorter mission (max_speed = {self.max_speed:g} m/s higher, or shorter legs) or "
                f"check_feasibility = false")
        report = traj.feasibility(veh, margin=self.thrust_margin, current=v_c, dt=step)
        if not report.feasible:
            raise ConfigError(
                f"trajectory.max_speed / max_acceleration: infeasible mission: {report.message()}; expected "
                f"a slower mission (lower max_speed, max_acceleration or max_lateral_acceleration, a larger "
                f"turn_radius), a larger thrust_margin, or check_feasibility = false")
        return traj


class WaypointsSpec(_MissionSpec):
    type: Literal["waypoints"]
    positions: list[Position3] = Field(min_length=2)  # NED [m], within POSITION_LIMIT as other positions
    speeds: list[float] | None = None  # per leg [m/s], at most max_speed
    headings_deg: list[AngleDeg] | None = None  # per waypoint (level attitude)
    attitudes_rpy_deg: list[Angles3Deg] | None = None  # per waypoint
    quaternions_wxyz: list[Annotated[tuple[float, float, float, float], Strict(False)]] | None = None
    heading: Literal["path", "fixed", "towards", "waypoints"] | None = None  # default: "waypoints" with attitudes
    _KEYS: ClassVar[dict[str, str]] = {**_MissionSpec._KEYS, "quaternion": "quaternions_wxyz",
                                       "quaternions": "quaternions_wxyz"}

    @model_validator(mode="after")
    def _leg_speeds_within_max_speed(self):
        fast = [i for i, v in enumerate(self.speeds or []) if v > self.max_speed]
        if fast:  # the cap had silently replaced them
            raise ValueError(f"speeds: leg {fast[0]}'s {self.speeds[fast[0]]:g} m/s is above max_speed = "
                             f"{self.max_speed:g} m/s, which caps every leg; expected leg speeds <= max_speed")
        return self

    @model_validator(mode="after")
    def _heading_offset_used(self):
        per_waypoint = self.heading == "waypoints" or (self.heading is None and any(
            getattr(self, k) is not None for k in ("headings_deg", "attitudes_rpy_deg", "quaternions_wxyz")))
        if per_waypoint and "heading_deg" in self.model_fields_set:
            raise ValueError("heading_deg: set, but the attitudes come from the waypoints (heading = 'waypoints'); "
                             "expected no heading_deg")
        return self

    def build(self, ctx):
        from ..trajectories import WaypointMission, attitudes_from_headings

        given = [k for k in ("headings_deg", "attitudes_rpy_deg", "quaternions_wxyz") if getattr(self, k) is not None]
        if len(given) > 1:
            raise ConfigError(f"trajectory.{given[1]}: give one of headings_deg, attitudes_rpy_deg or "
                              f"quaternions_wxyz, not both {given[0]} and {given[1]}")
        heading = self.heading or ("waypoints" if given else "path")
        if given and heading != "waypoints":
            raise ConfigError(f"trajectory.{given[0]}: only used with heading = 'waypoints' (got {describe(heading)})")
        if heading == "waypoints" and not given:
            raise ConfigError("trajectory.heading: 'waypoints' needs headings_deg, attitudes_rpy_deg or "
                              "quaternions_wxyz (one per waypoint)")
        att = None
        if given:
            values = getattr(self, given[0])
            if len(values) != len(self.positions):
                raise ConfigError(f"trajectory.{given[0]}: expected one per waypoint ({len(self.positions)}), "
                                  f"got {len(values)}")
            if given[0] == "headings_deg":
                att = attitudes_from_headings(np.radians(values))
            elif given[0] == "attitudes_rpy_deg":
                att = euler_zyx_to_matrix(np.radians(values))
            else:
                att = np.stack([quat_wxyz_to_matrix(q) for q in values])
        kw = self._mission_kwargs()
        return self._finish(lambda: WaypointMission(np.array(self.positions), speeds=self.speeds, heading=heading,
                                                    attitudes=att, **kw), ctx)


class SurveySpec(_MissionSpec):
    type: Literal["survey"]
    origin: Annotated[tuple[Coordinate, Coordinate], Strict(False)] = (0.0, 0.0)  # first corner (north, east) [m]
    length: Length  # m, along the lines
    width: Length  # m, across the lines
    line_spacing: Length  # m
    depth: Coordinate  # m, NED (positive down)
    orientation_deg: AngleDeg = 0.0  # direction of the first line, from north
    side: Literal["starboard", "port"] = "starboard"  # where the next lines lie

    _KEYS: ClassVar[dict[str, str]] = {**_MissionSpec._KEYS, "waypoints": "origin / length / width / depth",
                                       "positions": "origin / length / width / depth"}

    def build(self, ctx):
        from ..trajectories import survey

        kw = self._mission_kwargs()
        return self._finish(lambda: survey(self.origin, self.length, self.width, self.line_spacing, self.depth,
                                           orientation=math.radians(self.orientation_deg),
                                           side=1 if self.side == "starboard" else -1, heading=self.heading, **kw),
                            ctx)


TrajectorySpec = Annotated[
    Union[StationKeepingSpec, LineSpec, CircleSpec, HelixSpec, ConstantTwistSpec, HelixAttitudeSpec,
          FigureEightSpec, FlipSpec, ThrustScheduleSpec, CsvSpec, WaypointsSpec, SurveySpec],
    Field(discriminator="type"),
]
TRAJECTORY_TYPES = {
    "station_keeping": StationKeepingSpec, "line": LineSpec, "circle": CircleSpec, "helix": HelixSpec,
    "constant_twist": ConstantTwistSpec, "helix_attitude": HelixAttitudeSpec, "figure_eight": FigureEightSpec,
    "flip": FlipSpec, "thrust_schedule": ThrustScheduleSpec, "csv": CsvSpec, "waypoints": WaypointsSpec,
    "survey": SurveySpec,
}


# -- controller, initial state, simulation, output --------------------------------------

class ShapingSection(_Section):
    kind: Literal["linear", "log"] = "linear"
    scale: float | None = None

    def build(self):
        if self.kind == "linear":
            if self.scale is not None:
                raise ConfigError("controller.shaping.scale: only used with kind = 'log'")
            return LinearShaping()
        return LogShaping(1.0 if self.scale is None else self.scale)


class PotentialSection(_Section):
    """The position potential of the geometric law: the paper's ``x'N x/2`` or one whose
    gradient saturates (extension, docs/bounded_law.md) at ``force_bound`` [N] (or ``scale``)."""

    kind: Literal["quadratic", "saturated"] = "quadratic"
    force_bound: float | None = Field(default=None, gt=0)  # N
    scale: float | None = Field(default=None, gt=0)  # sqrt(N m)

    def build(self, N):
        from ..control.gains import QuadraticPotential, SaturatedPotential

        given = [k for k in ("force_bound", "scale") if getattr(self, k) is not None]
        if self.kind == "quadratic":
            if given:
                raise ConfigError(f"controller.potential.{given[0]}: only used with kind = 'saturated'")
            return QuadraticPotential()
        if len(given) != 1:
            raise ConfigError("controller.potential: kind = 'saturated' needs exactly one of force_bound [N] "
                              "or scale [sqrt(N m)]")
        if self.force_bound is not None:
            try:
                return SaturatedPotential.for_force_bound(self.force_bound, N)
            except ConfigError as exc:  # the derived scale is refused: say which key of the file made it
                if not str(exc).startswith("SaturatedPotential.scale"):
                    raise
                raise type(exc)(f"controller.potential.force_bound: {describe(self.force_bound)} N gives no usable "
                                f"saturation scale ({exc})") from None
        return SaturatedPotential(self.scale)


CONTROLLER_TYPES = ("geometric", "euler_pid", "quaternion", "sliding_mode", "open_loop")
ControllerType = Literal["geometric", "euler_pid", "quaternion", "sliding_mode", "open_loop"]
_RIVAL_TYPES = CONTROLLER_TYPES[1:]
Gain = Union[float, Annotated[tuple[float, ...], Strict(False)]]


class ControllerSection(_Section):
    """``type`` selects the law; the geometric law's gains are K, L_nu, L_omega, N (needed
    whenever the geometric law runs, including in ``auvtrack compare``); a rival law's
    gains default to its ``default_gains`` and may be overridden in ``[controller.<type>]``."""

    type: ControllerType = "geometric"
    K: Vec3 | None = None
    L_nu: Matrix3 | None = None
    L_omega: Matrix3 | None = None
    N: Matrix3 | None = None
    shaping: ShapingSection = ShapingSection()
    potential: PotentialSection = PotentialSection()
    variant: Literal["corrected", "printed"] = "corrected"
    printed: list[Literal["buoyancy", "morse_sign", "nu_r0_dot"]] | None = None
    euler_pid: dict[str, Gain] | None = None
    quaternion: dict[str, Gain | bool] | None = None
    sliding_mode: dict[str, Gain | bool] | None = None


class InitialSection(_Attitude):
    """``frame = "world"``: absolute state. ``frame = "reference"``: the initial *error*:
    position offset x in the reference frame, attitude error Q, and velocity errors v, w."""

    frame: Literal["world", "reference"] = "world"
    position: Position3 = (0.0, 0.0, 0.0)
    velocity: Velocity3 = (0.0, 0.0, 0.0)
    angular_velocity_deg_s: Rate3Deg = (0.0, 0.0, 0.0)


class SimulationSection(_Section):
    duration: float = Field(gt=0)
    dt: float = Field(default=0.005, gt=0)
    control_rate_hz: float | Literal["continuous"] = 100.0
    record_dt: float | None = Field(default=None, gt=0)

    @field_validator("control_rate_hz")
    @classmethod
    def _a_rate(cls, rate):
        if rate != "continuous" and not rate > 0.0:
            raise ValueError(f'expected a positive number [Hz] or "continuous", got {describe(rate)}')
        return rate

    @model_validator(mode="after")
    def _period_within_run(self):
        """The control period ``1/control_rate_hz`` lies in ``[dt, duration]`` (a rate of
        5e-324 Hz had been reported as "simulation.dt: inf s", 0 Hz as a traceback)."""
        if self.dt > self.duration * (1.0 + 1e-9):  # first: else the rate's range below is empty ("[2, 1] Hz")
            raise ValueError(f"dt: {describe(self.dt)} s is longer than the run (simulation.duration = {describe(self.duration)} s); "
                             f"expected a step of at most the duration")
        if self.control_rate_hz != "continuous":
            period = 1.0 / self.control_rate_hz
            if period < self.dt * (1.0 - 1e-9) or period > self.duration * (1.0 + 1e-9):
                raise ValueError(f"control_rate_hz: expected a control period 1/rate between simulation.dt = "
                                 f"{self.dt:g} s and simulation.duration = {self.duration:g} s (a rate in "
                                 f"[{1.0 / self.duration:g}, {1.0 / self.dt:g}] Hz), got {self.control_rate_hz:g} Hz "
                                 f"(period {period:g} s)")
        return self


class OutputSection(_Section):
    results: str | None = None  # default <name>.nc
    figure: str | None = None  # default <name>.png; "" disables

    @field_validator("results", "figure")
    @classmethod
    def _a_file_name(cls, name: str | None) -> str | None:
        # names inside --output-dir: "../x.nc" or "/tmp/x.nc" wrote outside it (use --results / --figure for that)
        if name and (not _is_bare(name) or name in (".", "..")):
            raise ValueError(f"expected a file name without a folder (it is written into --output-dir), got {describe(name)}")
        return name

    @field_validator("results")
    @classmethod
    def _results_named(cls, name: str | None) -> str | None:
        if name is not None and not name.strip():  # "" had meant the default, silently
            raise ValueError("expected a file name (leave the key out for <scenario name>.nc), got ''")
        return name



# -- disturbances, uncertainty and rejection (Section IV-V) --------------------------------

class ChannelSection(_Section):
    """One channel of the internal model (16)-(18), (29)-(30)."""

    P: Matrix3  # 1/N^2 (force) or 1/(N m)^2 (torque)
    estimate0: Vec3  # phi_bar_u(0) [N] or tau_bar_u(0) [N m]
    Xi0: Vec3 = (0.0, 0.0, 0.0)
    eps: float = 0.1  # 1/s
    zeta_deg_s: Vec3 = (0.0, 0.0, 0.0)
    kappa: float = Field(default=0.0, ge=0.0, le=1e12)  # 1/s (errata); the rates' range (RATE_RANGE)

    @field_validator("zeta_deg_s")
    @classmethod
    def _a_coning_rate(cls, zeta):
        from ..disturbances.internal_model import RATE_RANGE

        rate = math.radians(math.hypot(*zeta))
        if not rate <= RATE_RANGE[1]:  # 1e160 deg/s had been named "zeta" in rad/s, or "inf 1/s"
            raise ValueError(f"expected a coning rate of at most {math.degrees(RATE_RANGE[1]):.4g} deg/s "
                             f"({RATE_RANGE[1]:g} rad/s), got |zeta| = {math.degrees(rate):.4g} deg/s")
        return zeta

    def build(self, name: str):
        from ..disturbances.internal_model import ConingChannel

        return ConingChannel(P=self.P, estimate0=self.estimate0, Xi0=self.Xi0, eps=self.eps,
                             zeta=np.radians(self.zeta_deg_s), kappa=self.kappa, name=name)


class InternalModelSection(_Section):
    force: ChannelSection
    torque: ChannelSection

    def build(self):
        from ..disturbances.internal_model import InternalModel

        return InternalModel(self.force.build("internal_model.force"), self.torque.build("internal_model.torque"))


class _Limits(_Section):
    max_force: float | None = None  # N, declared bound (default: the largest the model produces)
    max_torque: float | None = None  # N m

    #: the keys that set this wrench's force and torque (named when they are too large for the step)
    WRENCH_KEYS: ClassVar[tuple[str, str]] = ("force", "torque")

    def peaks(self) -> tuple[float, float]:
        """The largest |force| [N] and |torque| [N m] this wrench takes (for the declared bound)."""
        return 0.0, 0.0

    def peak_wrench(self, built, duration: float) -> tuple[float, float]:
        """The largest |force| [N] and |torque| [N m] of the built disturbance over the run."""
        return self.peaks()

    @model_validator(mode="after")
    def _bound_holds(self):
        f, t = self.peaks()
        if type(self).peaks is not _Limits.peaks and f == 0.0 and t == 0.0:  # set and changing nothing
            raise ValueError("type: every force and torque of this wrench is 0, so it would change nothing; "
                             "expected a non-zero wrench (or leave the [[disturbance]] out)")
        for key, peak, bound in (("max_force", f, self.max_force), ("max_torque", t, self.max_torque)):
            if bound is not None and peak > bound * (1 + 1e-12):
                raise ValueError(f"{key}: the declared bound {bound:g} is below the wrench's own peak {peak:.6g}; "
                                 f"expected a bound >= {peak:.6g} (a bound that does not hold certifies nothing)")
        return self


class ConstantWrenchSpec(_Limits):
    type: Literal["constant"]
    force: Vec3 = (0.0, 0.0, 0.0)  # N, body
    torque: Vec3 = (0.0, 0.0, 0.0)  # N m, body

    def peaks(self):
        return _length(self.force), _length(self.torque)

    def build(self, ctx):
        from ..disturbances import ConstantWrench

        return ConstantWrench(self.force, self.torque, max_force=self.max_force, max_torque=self.max_torque)


class WorldForceSpec(_Limits):
    type: Literal["world_force"]
    WRENCH_KEYS: ClassVar[tuple[str, str]] = ("force_n", "torque")
    force_n: Vec3  # N, constant in NED
    torque: Vec3 = (0.0, 0.0, 0.0)  # N m, body

    def peaks(self):
        return _length(self.force_n), _length(self.torque)

    def build(self, ctx):
        from ..disturbances import ConstantWorldForce

        return ConstantWorldForce(self.force_n, self.torque, max_force=self.max_force, max_torque=self.max_torque)


class StepsSpec(_Limits):
    type: Literal["steps"]
    WRENCH_KEYS: ClassVar[tuple[str, str]] = ("steps", "steps")
    steps: list[ThrustSegment] = Field(min_length=1)

    def peaks(self):
        return max(_length(st.force) for st in self.steps), max(_length(st.torque) for st in self.steps)

    def build(self, ctx):
        from ..disturbances import StepWrench

        for i, st in enumerate(self.steps):
            if st.t >= ctx["duration"]:
                raise ConfigError(f"steps[{i}].t: expected a step time below simulation.duration = "
                                  f"{ctx['duration']:g} s, got {describe(st.t)} (the step would come after the run ends)")

        return StepWrench([(st.t, st.force, st.torque) for st in self.steps], max_force=self.max_force,
                          max_torque=self.max_torque)


class SinusoidSpec(_Limits):
    type: Literal["sinusoid"]
    _KEYS: ClassVar[dict[str, str]] = {"frequency": "frequency_hz", "phase": "phase_deg"}
    force_amplitude: Vec3 = (0.0, 0.0, 0.0)
    torque_amplitude: Vec3 = (0.0, 0.0, 0.0)
    frequency_hz: float = Field(gt=0)  # 0 is a constant wrench (bias + amplitude sin(phase)): use type "constant"
    phase_deg: AngleDeg = 0.0
    bias_force: Vec3 = (0.0, 0.0, 0.0)
    bias_torque: Vec3 = (0.0, 0.0, 0.0)

    def peaks(self):  # |bias + a s| is convex in s = sin(...) in [-1, 1]: its maximum is at s = +-1
        b_f, a_f, b_t, a_t = (np.array(v) for v in (self.bias_force, self.force_amplitude, self.bias_torque,
                                                    self.torque_amplitude))
        return max(_length(b_f + a_f), _length(b_f - a_f)), max(_length(b_t + a_t), _length(b_t - a_t))

    @property
    def WRENCH_KEYS(self) -> tuple[str, str]:  # the amplitude, or the bias when the amplitude is 0
        return ("force_amplitude" if any(self.force_amplitude) else "bias_force",
                "torque_amplitude" if any(self.torque_amplitude) else "bias_torque")

    @model_validator(mode="after")
    def _a_sinusoid(self):
        if not any(self.force_amplitude) and not any(self.torque_amplitude):  # frequency and phase set, ignored
            raise ValueError("force_amplitude / torque_amplitude: both 0, so frequency_hz and phase_deg change "
                             "nothing (the wrench is its bias); expected a non-zero amplitude, or type = 'constant'")
        return self

    def time_scales(self) -> dict[str, float]:
        return {"frequency_hz": 1.0 / self.frequency_hz} if self.frequency_hz > 0 else {}

    def build(self, ctx):
        from ..disturbances import SinusoidWrench

        return SinusoidWrench(self.force_amplitude, self.torque_amplitude, self.frequency_hz,
                              math.radians(self.phase_deg), self.bias_force, self.bias_torque,
                              max_force=self.max_force, max_torque=self.max_torque)


#: a tether attachment lies within this many body sizes (:func:`body_size`) of C_G
TETHER_REACH = 3.0


class TetherSpec(_Section):
    type: Literal["tether"]
    attachment: Position3 = (0.0, 0.0, 0.0)  # m, body
    # a 7.6 nm or 7.6 km tether, or one of 30 um, had been accepted (docs/failures.md: tether ranges)
    diameter: Annotated[float, Field(ge=TETHER_DIAMETER[0], le=TETHER_DIAMETER[1])]  # m
    length: Annotated[float, Field(ge=TETHER_LENGTH[0], le=TETHER_LENGTH[1])]  # m (1e30 m had run and diverged)
    # TETHER_DRAG_COEFFICIENT: 1e-6 had been accepted, a drag that changes nothing
    drag_coefficient: float = Field(default=1.2, ge=TETHER_DRAG_COEFFICIENT[0], le=TETHER_DRAG_COEFFICIENT[1])
    # kg/m^3; default the vehicle's own rho (one water per run); 1e-6 (a tether in vacuum) had run
    rho: Annotated[float, Field(ge=RHO_RANGE[0], le=RHO_RANGE[1])] | None = None
    max_speed: Annotated[float, Field(gt=0, le=SPEED_LIMIT)]  # m/s, for the declared bound
    WRENCH_KEYS: ClassVar[tuple[str, str]] = ("length", "attachment")

    def peak_wrench(self, built, duration: float) -> tuple[float, float]:
        return 0.0, 0.0  # a drag opposes the motion: it drives no speed (its stiffness is checked in build)

    def build(self, ctx):
        from ..disturbances import TetherDrag

        veh, dt = ctx["vehicle"], ctx["dt"]
        size = body_size(veh)
        reach = math.sqrt(sum(a * a for a in self.attachment))
        if reach > TETHER_REACH * size:  # 100 m from a 0.5 m vehicle had ended "diverged" at its first step
            raise ConfigError(
                f"attachment: {list(self.attachment)} m is {reach:.3g} m from C_G, outside the vehicle "
                f"({veh.key}: body size {size:.3g} m, the farthest thruster or the body length scale); "
                f"expected a point on the hull, within {TETHER_REACH:g} body sizes ({TETHER_REACH * size:.3g} m)")
        ref_speed, at = _attachment_speed(ctx["trajectory"], np.array(self.attachment, float), ctx["duration"])
        if self.max_speed < ref_speed * (1 - 1e-9):  # 1e-6 m/s on a 0.3 m/s line: bound "VIOLATED" 9e10 times
            raise ConfigError(
                f"max_speed: {self.max_speed:g} m/s is below the speed of the attachment point on the reference, "
                f"{ref_speed:.4g} m/s at t = {at:.4g} s (through still water, as the drag); expected max_speed >= "
                f"{ref_speed:.4g} m/s (a bound that does not hold certifies nothing)")
        if self.rho is not None and self.rho != veh.rho:  # 100 beside a 1000 kg/m^3 vehicle had run without a word
            got, want = apart(self.rho, veh.rho)  # 1000.0000001 had read "1000 ... rho = 1000"
            raise ConfigError(f"rho: {got} kg/m^3 is not the vehicle's water ({veh.key}: rho = {want} "
                              f"kg/m^3; one water per run, as the buoyancy's); expected rho = {describe(veh.rho)} or no rho")
        rho = veh.rho
        td = TetherDrag(self.attachment, self.diameter, self.length, self.drag_coefficient, rho,
                        max_speed=self.max_speed)
        # linearised drag of k |v| v at |v| = max_speed: 2 k v; on the rotation through the lever arm
        k2v = 2.0 * td._k * self.max_speed
        rates = {"length": k2v / float(np.linalg.eigvalsh(veh.M)[0]),
                 "attachment": k2v * reach * reach / float(np.linalg.eigvalsh(veh.J)[0])}
        total = ctx.setdefault("tether_rates", {"length": 0.0, "attachment": 0.0, "count": 0})  # they add up
        for name in rates:  # (30 tethers of 30 m had passed one by one where one of 900 m was refused)
            total[name] += rates[name]
        total["count"] += 1
        count, own = total["count"], rates[max(rates, key=rates.get)]
        rates = {name: total[name] for name in rates}
        key = max(rates, key=rates.get)
        if rates[key] * dt > 2.0:  # RK4's real stability limit 2.785, asked 2.0 as in check_step_sizes
            raise StabilityError(
                f"{key}: the tether's drag{f' with {count - 1} other tether' + 's' * (count > 2) if count > 1 else ''} at max_speed = "
                f"{self.max_speed:g} m/s damps the "
                f"{'rotation' if key == 'attachment' else 'motion'} at {rates[key]:.3g} 1/s"
                f"{f' in all ({own:.3g} 1/s this one,' if count > 1 else ' ('} 2 k v "
                f"{'|r|^2 / J_min' if key == 'attachment' else '/ M_min'}, k = rho C_d d L / 2 = {td._k:.3g} kg/m), too "
                f"fast for simulation.dt = {dt:g} s; expected dt * rate <= 2 (a shorter or thinner tether, an "
                f"attachment nearer C_G, or a smaller dt)")
        return td


def body_size(veh: VehicleParams) -> float:
    """A vehicle's size [m]: its farthest thruster from C_G, or its body length scale
    (:func:`auvtrack.models.params.body_length_scale`: radius of gyration or the cube root of
    the volume) when that is larger (a vehicle file gives no hull dimensions)."""
    from ..models.params import body_length_scale

    arms = [math.sqrt(sum(c * c for c in th.position_b)) for th in veh.thrusters]
    return max(arms + [body_length_scale(veh.mass, veh.inertia_cg, veh.volume)])


def _attachment_speed(trajectory, r_b: np.ndarray, duration: float, n: int = 101) -> tuple[float, float]:
    """The largest speed ``|nu_r0 + Omega_r x r_b|`` [m/s] of the body point ``r_b`` moving with
    the reference, over ``n`` times of the run, and its time [s]."""
    best = (0.0, 0.0)
    for t in np.linspace(0.0, duration, n):
        ref = trajectory.sample(float(t))
        v = float(np.linalg.norm(ref.nu_r0 + np.cross(ref.omega_r, r_b)))
        if v > best[0]:
            best = (v, float(t))
    return best


class InternalModelWrenchSpec(_Section):
    type: Literal["internal_model"]
    b_amplitude: float = 0.0
    b_frequency_hz: float = 0.0
    transient_force: Vec3 = (0.0, 0.0, 0.0)
    transient_torque: Vec3 = (0.0, 0.0, 0.0)
    margin: float | None = None  # set: violate the declared bound (15) by this margin

    @model_validator(mode="after")
    def _b_that_changes(self):
        if self.b_amplitude != 0.0 and self.b_frequency_hz == 0.0:  # b(t) = b_amplitude sin(0) = 0
            raise ValueError(f"b_frequency_hz: 0 keeps b(t) = b_amplitude sin(2 pi f t) at 0, so b_amplitude = "
                             f"{self.b_amplitude:g} changes nothing; expected a frequency > 0 (or b_amplitude = 0)")
        if self.b_amplitude == 0.0 and self.b_frequency_hz > 0.0:
            raise ValueError(f"b_frequency_hz: {self.b_frequency_hz:g} Hz with b_amplitude = 0 changes nothing; "
                             f"expected a non-zero b_amplitude (or leave b_frequency_hz out)")
        return self

    @property
    def WRENCH_KEYS(self) -> tuple[str, str]:
        if any(self.transient_force) or any(self.transient_torque):
            return "transient_force", "transient_torque"
        if self.margin is not None:
            return "margin", "margin"
        return "internal_model.force.P", "internal_model.torque.P"  # the bound (15) itself: whole keys

    def peak_wrench(self, built, duration: float) -> tuple[float, float]:
        # |phi| <= |P^1/2 phi| / sqrt(lambda_min(P)), |P^1/2 phi| <= scale peak_ratio + |e0| (16), (21): an
        # upper bound from the closed form (sampling the disturbance 2001 times had cost 100 ms a build)
        out = []
        for ch, e0 in ((built.model.force, built.transient_force), (built.model.torque, built.transient_torque)):
            with np.errstate(all="ignore"):
                r = abs(built.scale) * ch.peak_ratio(duration)[0] + float(np.linalg.norm(e0))
                out.append(r / math.sqrt(float(np.linalg.eigvalsh(ch.P)[0])))
        return out[0], out[1]

    def time_scales(self) -> dict[str, float]:
        # |b| is the fastest rate of the cone's axis (|eta| <= 1 in (18)): 1e30 had blown the state up
        return {**({"b_frequency_hz": 1.0 / self.b_frequency_hz} if self.b_frequency_hz > 0 else {}),
                **({"b_amplitude": 1.0 / abs(self.b_amplitude)} if self.b_amplitude else {})}

    def build(self, ctx):
        from ..disturbances.internal_model import InternalModelDisturbance

        if ctx["internal_model"] is None:
            raise ConfigError("disturbance: type 'internal_model' needs an [internal_model] section")
        kw = dict(b_amplitude=self.b_amplitude, b_frequency=self.b_frequency_hz,
                  transient_force=self.transient_force, transient_torque=self.transient_torque)
        if self.margin is not None:
            return InternalModelDisturbance.violating(ctx["internal_model"], self.margin, **kw)
        return InternalModelDisturbance(ctx["internal_model"], **kw)


DisturbanceSpec = Annotated[
    Union[ConstantWrenchSpec, WorldForceSpec, StepsSpec, SinusoidSpec, TetherSpec, InternalModelWrenchSpec],
    Field(discriminator="type"),
]
DISTURBANCE_TYPES = {"constant": ConstantWrenchSpec, "world_force": WorldForceSpec, "steps": StepsSpec,
                     "sinusoid": SinusoidSpec, "tether": TetherSpec, "internal_model": InternalModelWrenchSpec}


class ConstantCurrentSpec(_Section):
    type: Literal["constant"]
    velocity: Velocity3  # m/s, NED
    max_speed: float | None = None

    @model_validator(mode="after")
    def _a_current_within_its_bound(self):
        speed = float(np.linalg.norm(self.velocity))
        if speed == 0.0:
            raise ValueError("velocity: [0, 0, 0] is still water, a current that changes nothing; expected a "
                             "non-zero velocity (or leave [current] out)")
        _check_speed_bound(self.max_speed, speed)
        return self

    def build(self, ctx):
        from ..disturbances import ConstantCurrent

        return ConstantCurrent(self.velocity, max_speed=self.max_speed)

    def speed_bound(self, built) -> float:
        """The current's largest speed [m/s] (for the run's speed scale)."""
        return float(np.linalg.norm(self.velocity))


def _check_speed_bound(max_speed: float | None, speed: float) -> None:
    """A current's declared bound must hold for its own speed (as a wrench's, `_Limits`)."""
    if max_speed is not None and speed > max_speed * (1 + 1e-12):
        raise ValueError(f"max_speed: the declared bound {max_speed:g} m/s is below the current's own speed "
                         f"{speed:.6g} m/s; expected a bound >= {speed:.6g} (a bound that does not hold certifies "
                         f"nothing)")


class GMChannelSection(_Section):
    mean: float
    sigma: float = 0.0
    mu: float = 0.0
    min: float
    max: float

    def time_scales(self) -> dict[str, float]:
        return {"mu": 1.0 / self.mu} if self.mu > 0 else {}


#: samples of a Gauss-Markov current's precomputed path at most (its step against the run)
MAX_GM_SAMPLES = 1e6


class GaussMarkovSpec(_Section):
    type: Literal["gauss_markov"]
    speed: GMChannelSection  # m/s; sigma in m/s/sqrt(s)
    horizontal_angle_deg: GMChannelSection | None = None  # from North toward East
    vertical_angle_deg: GMChannelSection | None = None  # positive: downward component
    step: float = Field(default=0.1, gt=0)
    seed: int

    @model_validator(mode="after")
    def _physical_channels(self):
        for name in ("horizontal_angle_deg", "vertical_angle_deg"):
            c = getattr(self, name)
            if c is not None and not all(abs(v) <= 360.0 for v in (c.mean, c.min, c.max)):
                raise ValueError(f"{name}: expected mean, min and max within +-360 degrees, got "
                                 f"mean={c.mean:g}, min={c.min:g}, max={c.max:g}")
        if not all(abs(v) <= SPEED_LIMIT for v in (self.speed.mean, self.speed.min, self.speed.max)):
            raise ValueError(f"speed: expected mean, min and max within +-{SPEED_LIMIT:g} m/s, got "
                             f"mean={self.speed.mean:g}, min={self.speed.min:g}, max={self.speed.max:g}")
        return self

    def time_scales(self) -> dict[str, float]:
        out = {}
        for name in ("speed", "horizontal_angle_deg", "vertical_angle_deg"):
            c = getattr(self, name)
            if c is not None:
                out.update({f"{name}.{k}": v for k, v in c.time_scales().items()})
        return out

    def build(self, ctx):
        from ..disturbances import GaussMarkovChannel, GaussMarkovCurrent
        from ..disturbances.currents import check_gauss_markov_step

        duration = float(ctx["duration"])
        names = ("speed", "horizontal_angle_deg", "vertical_angle_deg")
        check_gauss_markov_step(self.step, duration, {f"current.{name}": getattr(self, name).mu for name in names
                                                      if getattr(self, name) is not None},
                                duration_key="simulation.duration")
        if duration / self.step > MAX_GM_SAMPLES:  # step = 1e-7 s had precomputed for 36 s
            raise ConfigError(f"current.step: {self.step:g} s is {duration / self.step:.3g} samples of the "
                              f"{duration:g} s run; expected at most {MAX_GM_SAMPLES:g} (a larger step)")

        def ch(c, label):
            f = math.radians if label.endswith("_deg") else float
            try:  # checked in the file's units first: the messages give the file's values (not radians)
                GaussMarkovChannel(mean=c.mean, sigma=c.sigma, mu=c.mu, min=c.min, max=c.max)
                if f is math.radians and c.sigma > 0.0:  # the library's MIN_RANGE is in rad: said in degrees
                    least = math.degrees(MIN_RANGE)
                    for what, value in (("sigma", c.sigma), ("max - min", c.max - c.min)):
                        if value < least or (what != "sigma" and value == least):
                            raise ConfigError(f"GaussMarkovChannel.{'sigma' if what == 'sigma' else 'max'}: {what} = "
                                              f"{describe(value)} deg; expected {'at least' if what == 'sigma' else 'above'} "
                                              f"{least:.3g} deg (1e-9 rad: a channel that does not move is sigma = 0)")
                return GaussMarkovChannel(mean=f(c.mean), sigma=f(c.sigma), mu=c.mu, min=f(c.min), max=f(c.max))
            except ConfigError as exc:  # name the scenario key, not the class
                raise type(exc)(str(exc).replace("GaussMarkovChannel.", f"current.{label}.")) from None

        kw = {}
        if self.horizontal_angle_deg is not None:
            kw["horizontal_angle"] = ch(self.horizontal_angle_deg, "horizontal_angle_deg")
        if self.vertical_angle_deg is not None:
            kw["vertical_angle"] = ch(self.vertical_angle_deg, "vertical_angle_deg")
        return GaussMarkovCurrent(speed=ch(self.speed, "speed"), duration=ctx["duration"] + 1.0, seed=self.seed,
                                  step=self.step, **kw)

    def speed_bound(self, built) -> float:
        return max(abs(self.speed.min), abs(self.speed.max))


class DepthProfileSpec(_Section):
    type: Literal["depth_profile"]
    file: str | None = None  # CSV: depth, north, east, down
    depths: list[float] | None = None
    velocities: list[Vec3] | None = None
    max_speed: float | None = None

    def build(self, ctx):
        from ..disturbances import DepthProfileCurrent

        if self.file is not None:
            if self.depths is not None or self.velocities is not None:
                raise ConfigError("current: give 'file' or 'depths' + 'velocities', not both")
            cur = DepthProfileCurrent.from_csv(_resolve(self.file, ctx["folder"], "current.file"),
                                               max_speed=self.max_speed)
        elif self.depths is None or self.velocities is None:
            raise ConfigError("current: depth_profile needs 'file' or both 'depths' and 'velocities'")
        else:
            cur = DepthProfileCurrent(np.array(self.depths), np.array(self.velocities), max_speed=self.max_speed)
        try:
            _check_speed_bound(self.max_speed, float(np.linalg.norm(cur.velocities_n, axis=1).max()))
        except ValueError as exc:
            raise ConfigError(f"current.{exc}") from None
        return cur

    def speed_bound(self, built) -> float:
        return float(np.linalg.norm(built.velocities_n, axis=1).max())


CurrentSpec = Annotated[Union[ConstantCurrentSpec, GaussMarkovSpec, DepthProfileSpec], Field(discriminator="type")]
CURRENT_TYPES = {"constant": ConstantCurrentSpec, "gauss_markov": GaussMarkovSpec, "depth_profile": DepthProfileSpec}


class MismatchSection(_Section):
    """The controller's model differs from the plant by these fractions (fixed), or by
    uniform draws in [-f, f] when ``seed`` is given."""

    M: float = 0.0
    J: float = 0.0
    damping: float = 0.0
    W: float = 0.0
    B: float = 0.0
    r_B: float = 0.0
    seed: int | None = None

    @model_validator(mode="after")
    def _some_mismatch(self):
        if all(getattr(self, k) == 0.0 for k in ("M", "J", "damping", "W", "B", "r_B")):
            raise ValueError("expected a non-zero fraction (M, J, damping, W, B or r_B), got none: the section "
                             "would change nothing (leave it out)")
        return self


class NoiseSection(_Section):
    position_std: Coordinate | Position3 = 0.0  # m
    attitude_std_deg: AngleDeg | Angles3Deg = 0.0
    velocity_std: Speed | Velocity3 = 0.0  # m/s
    angular_velocity_std_deg_s: RateDeg | Rate3Deg = 0.0
    seed: int

    @model_validator(mode="after")
    def _some_noise(self):
        stds = ("position_std", "attitude_std_deg", "velocity_std", "angular_velocity_std_deg_s")
        for k in stds:  # here, in the file's units (the library would say attitude_std, in radians)
            v = getattr(self, k)
            if np.any(np.asarray(v, dtype=float) < 0.0):
                raise ValueError(f"{k}: expected non-negative standard deviations, got {v}")
        if all(np.all(np.asarray(getattr(self, k), dtype=float) == 0.0) for k in stds):  # only a seed: no noise
            raise ValueError(f"expected a non-zero standard deviation ({', '.join(stds)}), got none: the section "
                             f"would add no noise (leave it out)")
        return self


class RejectionSection(_Section):
    type: Literal["none", "paper", "observer"] = "none"
    estimates: Literal["generator", "observer"] = "generator"  # paper only
    k_F: float | None = None  # 1/s
    k_T: float | None = None  # 1/s
    c: float | None = None  # paper: weight of (33); default the smallest that works (errata)
    c_F: float | None = None  # observer: weights of V_bar; default c k lambda_min(L) = 1/4
    c_T: float | None = None

class ActuatorsSection(_Section):
    """``type = "thrusters"`` (default when the vehicle file has a thruster layout) or
    ``"ideal"`` (the demanded wrench is applied, the paper's assumption)."""

    type: Literal["thrusters", "ideal"] | None = None
    allocation: Literal["saturating", "pseudo_inverse"] = "saturating"
    force_weight: float = Field(default=1.0, gt=0)  # weights of the wrench error under saturation
    torque_weight: float = Field(default=1.0, gt=0)
    dynamics: bool = True  # the thrusters' first-order lag, where the vehicle file gives time constants

    def build(self, vehicle: VehicleParams):
        kind = self.type or ("thrusters" if vehicle.thrusters else "ideal")
        if kind == "ideal":
            unused = sorted(self.model_fields_set - {"type"})
            if unused:  # the allocation keys configure thrusters, which ideal actuation does not have
                why = "type = 'ideal'" if self.type else f"vehicle {vehicle.key!r} has no [[thrusters]] layout"
                raise ConfigError(f"actuators.{unused[0]}: set, but {why}: the demanded wrench is applied as it is "
                                  f"(no thrusters to allocate to); expected no {', '.join(unused)} key with ideal "
                                  f"actuation")
            return None
        if not vehicle.thrusters:
            raise ConfigError(f"actuators.type: 'thrusters', but vehicle {describe(vehicle.key)} has no [[thrusters]] layout")
        weights = sorted({"force_weight", "torque_weight"} & self.model_fields_set)
        if self.allocation == "pseudo_inverse" and weights:  # set and then dropped (the library refuses it)
            raise ConfigError(f"actuators.{weights[0]}: set, but allocation = 'pseudo_inverse' has no weights (they "
                              f"weigh the wrench error of the saturating allocation); expected no {', '.join(weights)} "
                              f"with it")
        from ..actuators import thrusters_from_vehicle

        return thrusters_from_vehicle(vehicle, allocation=self.allocation, force_weight=self.force_weight,
                                      torque_weight=self.torque_weight, dynamics=self.dynamics)


class Scenario(_Section):
    """A validated scenario file. Build the objects with :func:`build_run`."""

    scenario: ScenarioMeta
    vehicle: VehicleSection = VehicleSection()
    trajectory: TrajectorySpec
    controller: ControllerSection
    initial: InitialSection = InitialSection()
    simulation: SimulationSection
    output: OutputSection = OutputSection()
    internal_model: InternalModelSection | None = None
    disturbance: list[DisturbanceSpec] = Field(default_factory=list)
    current: CurrentSpec | None = None
    mismatch: MismatchSection | None = None
    noise: NoiseSection | None = None
    rejection: RejectionSection = RejectionSection()
    actuators: ActuatorsSection = ActuatorsSection()
    folder: str = Field(default=".", exclude=True)  # where relative paths resolve
    text: str = Field(default="", exclude=True)  # the file as written

    @model_validator(mode="after")
    def _internal_model_used(self):
        used = self.rejection.type == "paper" or any(d.type == "internal_model" for d in self.disturbance)
        if self.internal_model is not None and not used:
            raise ValueError("internal_model: set, but nothing uses it; expected rejection.type = 'paper' or a "
                             "[[disturbance]] of type 'internal_model' (or no [internal_model] section)")
        if self.internal_model is not None:
            _check_internal_model_bound(self)
        return self


def _check_internal_model_bound(sc: "Scenario") -> None:
    """The internal model's signal (16) with the generator (29)-(30), and each internal-model
    disturbance with its transient (21) unless it sets ``margin``, satisfy the declared
    bound (15) over the run (Section IV: the estimates satisfy (15) too). ``Xi0 = [10, 0, 20]``
    had run with the bound reported 95 times exceeded; ``1e5`` had ended "diverged"."""
    T = sc.simulation.duration
    for name in ("force", "torque"):
        spec = getattr(sc.internal_model, name)
        try:
            ch = spec.build(f"internal_model.{name}")
        except AuvtrackError:  # reported by name when the run is built
            return
        r, t = ch.peak_ratio(T)
        if r > 1.0 + 1e-9:
            # kappa's coupling (29) alone, when the cone without it stays inside: kappa = 1e4 had blamed Xi0
            key = "Xi0"
            if spec.kappa > 0 and spec.model_copy(update={"kappa": 0.0}).build(name).peak_ratio(T)[0] <= 1.0 + 1e-9:
                key = "kappa"
            raise ValueError(
                f"internal_model.{name}.{key}: the internal model's {name} P^-1/2 (I + hat(Xi_bar)) eta_bar of (16), "
                f"(29)-(30) leaves the declared bound (15): sqrt(phi' P phi) reaches {r:.7g} at t = {t:.4g} s "
                f"(Xi0 = {list(spec.Xi0)}, kappa = {spec.kappa:g} 1/s); expected at most 1 over the run (a smaller "
                f"|Xi0| or kappa, or a smaller estimate0)")
        for i, d in enumerate(sc.disturbance):
            if d.type != "internal_model" or d.margin is not None:
                continue
            key = f"transient_{name}"
            r, t = ch.peak_ratio(T, getattr(d, key))
            if r > 1.0 + 1e-9:
                raise ValueError(
                    f"disturbance[{i}].{key}: the disturbance with its transient (21) leaves the declared bound (15) of "
                    f"internal_model.{name}: sqrt(phi' P phi) reaches {r:.7g} at t = {t:.4g} s; expected at most 1 "
                    f"over the run (a smaller {key}, or set margin to exceed the bound on purpose)")


# -- loading ------------------------------------------------------------------------------

def _is_bare(name: str) -> bool:
    """A file name without any folder part (``track.csv``, not ``data/track.csv``)."""
    return bool(name) and Path(name).name == name and "/" not in name and "\\" not in name


def _bundled_file(name: str, key: str) -> Path | None:
    """The bundled file a bare ``name`` stands for, of the kind ``key`` expects, or None:
    ``.csv`` data next to the bundled scenarios, ``.toml`` vehicles in ``models/vehicles``."""
    from importlib import resources

    if not _is_bare(name):
        return None
    suffix = Path(name).suffix.lower()
    if key in ("trajectory.file", "current.file") and suffix == ".csv":
        cand = Path(str(resources.files("auvtrack") / "scenarios" / name))
    elif key.endswith("vehicle.name") or key == "trajectory.vehicle":
        if suffix != ".toml":
            return None
        cand = Path(str(resources.files("auvtrack.models") / "vehicles" / name))
    else:
        return None
    return cand if cand.is_file() else None


def _resolve(name: str, folder: str, key: str) -> Path:
    """``name`` relative to the scenario's folder; a *bare* file name that is not there may
    name a bundled file of the right kind (see :func:`_bundled_file`). The file must be
    a readable regular file, else :class:`InputFileError` naming ``key``."""
    from ..io.files import as_path, check_input_file

    if not name.strip():  # Path("") is the scenario's folder: "'.': is a directory" had named neither
        raise ConfigError(f"{key}: expected a file name, got {describe(name)}")
    # before exists(): a 100 KB name raised "[Errno 36]" there; "track.csv/" (a folder) had read track.csv
    p = as_path(key, name, error=InputFileError)
    if not p.is_absolute():
        cand = Path(folder) / p
        if not _exists(cand):  # beyond PATH_MAX: the bundled file, or check_input_file's refusal
            bundled = _bundled_file(name, key)
            if bundled is not None:
                return bundled
        p = cand
    return check_input_file(p, key)


def _vehicle_file(name: str, folder: str) -> bool:
    """A scenario's vehicle ``name`` names a file, not a bundled vehicle: it ends in
    ``.toml``, has a folder part, or is no bundled key and a file of that name lies beside
    the scenario (looked up there, not in the working folder: a bare ``myveh`` had loaded
    whatever ``./myveh`` held)."""
    return (name.endswith(".toml") or not _is_bare(name)
            or (name not in bundled_vehicles() and _exists(Path(folder) / name)))


def _load_vehicle(name: str, folder: str, key: str = "vehicle.name") -> VehicleParams:
    from ..io.files import check_utf8_name

    check_utf8_name(Path(name), key, InputFileError)  # a bare 100 KB name had raised "[Errno 36]" unnamed
    if _vehicle_file(name, folder):
        return load_vehicle(_resolve(name, folder, key))
    if name not in bundled_vehicles():  # load_vehicle(name) would look for ./name
        raise ConfigError(f"{key}: expected a bundled vehicle {bundled_vehicles()} or a path to a .toml file, "
                          f"got {describe(name)}")
    return load_vehicle(name)


def _check_files(sc: "Scenario") -> None:
    """Every file a scenario names exists, is a regular file within the size limit and is
    UTF-8 (:class:`InputFileError`, exit code 4, otherwise), checked when the scenario is
    loaded rather than part-way through building the run (where errors become ConfigError)."""
    from ..io.files import MAX_CSV_BYTES, MAX_VEHICLE_BYTES, read_text

    files = []
    if _vehicle_file(sc.vehicle.name, sc.folder):
        files.append((sc.vehicle.name, "vehicle.name", MAX_VEHICLE_BYTES))
    tr = sc.trajectory
    if isinstance(tr, CsvSpec):
        files.append((tr.file, "trajectory.file", MAX_CSV_BYTES))
    if isinstance(tr, ThrustScheduleSpec) and tr.vehicle is not None and _vehicle_file(tr.vehicle, sc.folder):
        files.append((tr.vehicle, "trajectory.vehicle", MAX_VEHICLE_BYTES))
    if isinstance(sc.current, DepthProfileSpec) and sc.current.file is not None:
        files.append((sc.current.file, "current.file", MAX_CSV_BYTES))
    for name, key, limit in files:
        read_text(_resolve(name, sc.folder, key), key, limit)


def _allowed_keys(loc: tuple) -> list[str] | None:
    model: Any = Scenario
    for part in loc[:-1]:
        if isinstance(part, int):
            continue
        if model in _UNIONS and part in _UNIONS[model]:
            model = _UNIONS[model][part]
            continue
        field = getattr(model, "model_fields", {}).get(part)
        if field is None:
            return None
        ann = field.annotation
        if part in _UNION_FIELDS:
            model = _UNION_FIELDS[part]
        elif isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
        elif part in _LIST_FIELDS:
            model = _LIST_FIELDS[part]
        else:
            inner = [a for a in getattr(ann, "__args__", ()) if isinstance(a, type) and issubclass(a, BaseModel)]
            if len(inner) != 1:
                return None
            model = inner[0]
    if model in _UNIONS:
        return ["type"]
    return sorted(k for k, f in model.model_fields.items() if not f.exclude)


_UNIONS: dict[Any, dict[str, type]] = {}
_UNION_FIELDS: dict[str, Any] = {}
_LIST_FIELDS: dict[str, type] = {}
_TAGS: set[str] = set()


def _register_unions() -> None:
    _UNIONS.update({TrajectorySpec: TRAJECTORY_TYPES, DisturbanceSpec: DISTURBANCE_TYPES, CurrentSpec: CURRENT_TYPES})
    _UNION_FIELDS.update({"trajectory": TrajectorySpec, "disturbance": DisturbanceSpec, "current": CurrentSpec})
    _LIST_FIELDS.update({"segments": ThrustSegment, "steps": ThrustSegment})
    for tags in _UNIONS.values():
        _TAGS.update(tags)


def _format_validation_error(exc: ValidationError, origin: str) -> str:
    if not _UNIONS:
        _register_unions()
    lines = []
    for err in exc.errors():
        loc = tuple(err["loc"])
        # drop the union tags pydantic inserts after a union-valued key
        parts = [str(p) for i, p in enumerate(loc)
                 if not (str(p) in _TAGS and i > 0 and str(loc[i - 1 if not isinstance(loc[i - 1], int) else i - 2])
                         in _UNION_FIELDS)]
        key = re.sub(r"\.(\d+)(?=\.|$)", r"[\1]", ".".join(parts))  # disturbance.0.length -> disturbance[0].length
        if err["type"] == "extra_forbidden":
            allowed = _allowed_keys(loc)
            hint = f"; expected one of {allowed}" if allowed else ""
            lines.append(f"{key}: unknown key{hint}")
        elif err["type"] == "missing":
            lines.append(f"{key}: missing required key")
        elif err["type"] in ("union_tag_invalid", "union_tag_not_found"):
            owner = next((str(p) for p in reversed(loc) if str(p) in _UNION_FIELDS), "trajectory")
            tags = sorted(_UNIONS[_UNION_FIELDS[owner]])
            got = err["input"].get("type") if isinstance(err.get("input"), dict) else None
            lines.append(f"{key}.type: expected one of {tags}, got {describe(got)}" if got is not None
                         else f"{key}.type: missing; expected one of {tags}")
        elif err["type"] == "value_error":  # our validators' messages name the value themselves
            msg = str(err.get("ctx", {}).get("error", err["msg"]))
            sub = re.match(r"([A-Za-z_][\w]*): ", msg)
            if sub and isinstance(err.get("input"), dict):  # a section's check naming one of its keys
                key, msg = f"{key}.{sub.group(1)}" if key else sub.group(1), msg[sub.end():]
            plain = " got " in f" {msg}" or isinstance(err.get("input"), dict)  # a section's own check says it all
            if not key:  # the whole scenario's check: its message names its keys ("internal_model.force.Xi0: ...")
                lines.append(msg)
            else:
                lines.append(f"{key}: {msg}" if plain else f"{key}: {msg} (got {describe(err.get('input'))})")
        else:
            lines.append(f"{key}: {err['msg']} (got {describe(err.get('input'))})")
    return f"{origin}: invalid scenario:\n  " + "\n  ".join(lines)


_MAX_DEPTH = 32  # tables and arrays nested deeper than this are no scenario


def _depth(value, limit: int, level: int = 0) -> int:
    if level > limit:
        return level
    if isinstance(value, dict):
        return max((_depth(v, limit, level + 1) for v in value.values()), default=level)
    if isinstance(value, list):
        return max((_depth(v, limit, level + 1) for v in value), default=level)
    return level


def parse_scenario(text: str, origin: str = "<scenario>", folder: str | Path = ".") -> Scenario:
    """Validate scenario TOML text; raises :class:`ConfigError` naming every bad key."""
    from ..io.files import MAX_SCENARIO_BYTES, parse_toml

    if not isinstance(text, str):
        raise ConfigError(f"{origin}: expected the scenario as TOML text (str), got {type(text).__name__}")
    if len(text) > MAX_SCENARIO_BYTES:
        raise ConfigError(f"{origin}: {len(text)} characters, more than the limit of {MAX_SCENARIO_BYTES} "
                          f"(docs/failures.md)")
    data = parse_toml(text, origin)
    return scenario_from_dict(data, origin, folder, text)


def scenario_from_dict(data: dict, origin: str = "<scenario>", folder: str | Path = ".", text: str = "") -> Scenario:
    """Validate an already parsed scenario (the tables of a TOML file); every file it
    names must exist (:class:`~auvtrack.errors.InputFileError` otherwise)."""
    if not isinstance(data, dict):
        raise ConfigError(f"{origin}: expected the scenario's tables as a dict, got {type(data).__name__}")
    if _depth(data, _MAX_DEPTH) > _MAX_DEPTH:
        raise ConfigError(f"{origin}: arrays or tables nested more than {_MAX_DEPTH} deep; no scenario key is")
    for reserved in ("folder", "text"):
        if reserved in data:
            raise ConfigError(f"{origin}: {reserved}: unknown key")
    try:
        sc = Scenario.model_validate({**data, "folder": str(folder), "text": text})
    except ValidationError as exc:
        raise ConfigError(_format_validation_error(exc, origin)) from None
    _check_files(sc)
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file (or a bundled scenario by name).

    A missing file, a folder or a special file, an unreadable file, one larger than
    :data:`~auvtrack.io.files.MAX_SCENARIO_BYTES` or not UTF-8 raises
    :class:`~auvtrack.errors.InputFileError`."""
    from ..io.files import MAX_SCENARIO_BYTES, as_path, read_text

    if not isinstance(path, (str, PathLike)):
        raise ConfigError(f"scenario: expected a file path or a bundled scenario name, got {describe(path)}")
    if str(path) == "":
        raise ConfigError(f"scenario: expected a file path or a bundled scenario name, got '' "
                          f"(bundled: {bundled_scenarios()})")
    # a str, or a PathLike giving one (not bytes or an int); NUL, too long: before p.exists() raises
    p = as_path("scenario", path, error=InputFileError)
    if not p.exists() and not p.suffix and _is_bare(str(p)):
        bundled = bundled_scenario_path(str(p), must_exist=False)
        if bundled.is_file():
            p = bundled
        else:
            raise InputFileError(f"scenario {describe(str(p))}: no such file and no bundled scenario of that name "
                                 f"(bundled: {bundled_scenarios()})")
    text = read_text(p, "scenario", MAX_SCENARIO_BYTES)
    return parse_scenario(text, str(p), p.parent)


def bundled_scenarios() -> list[str]:
    from importlib import resources

    folder = resources.files("auvtrack") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def bundled_scenario_path(name: str, must_exist: bool = True) -> Path:
    """The path of the bundled scenario ``name`` (``"helix_default"`` or ``"helix_default.toml"``)."""
    from importlib import resources

    from ..validation import as_bool

    if not isinstance(name, str) or not name:
        raise ArgumentTypeError(f"bundled_scenario_path: name: expected a bundled scenario name, got {describe(name)}")
    must_exist = as_bool("bundled_scenario_path: must_exist", must_exist)  # "no" had been true

    fname = name if "." in name else f"{name}.toml"
    p = Path(str(resources.files("auvtrack") / "scenarios" / fname))
    if must_exist and not p.is_file():
        raise ConfigError(f"scenario: no bundled scenario {describe(name)}; expected one of {bundled_scenarios()}")
    return p


class Run(BaseModel):
    """Everything :func:`~auvtrack.sim.simulate` needs, built from a scenario."""

    model_config = ConfigDict(arbitrary_types_allowed=True, frozen=True)
    scenario: Scenario
    plant: Any
    controller: Any
    trajectory: Any
    initial: Any
    disturbance: Any = None
    current: Any = None
    noise: Any = None
    compensator: Any = None
    actuators: Any = None


#: The library's parameter names -> the scenario's keys, per section. Library constructors
#: name their own parameters (``GeometricGains.K: expected ...``); :func:`build_run`
#: reports the same error under the key of the scenario file (``controller.K: expected ...``).
SCENARIO_KEYS: dict[str, dict[str, str]] = {
    "controller": {
        "GeometricGains.K": "controller.K",
        "GeometricGains.L_nu": "controller.L_nu",
        "GeometricGains.L_omega": "controller.L_omega",
        "GeometricGains.N": "controller.N",
        "GeometricGains.shaping": "controller.shaping",
        "GeometricGains.potential": "controller.potential",
        "LogShaping.scale": "controller.shaping.scale",
        "SaturatedPotential.scale": "controller.potential.scale",
        "SaturatedPotential.for_force_bound.force": "controller.potential.force_bound",
        "SaturatedPotential.for_force_bound.N": "controller.N",
        "GeometricController.printed": "controller.printed",
    },
    "actuators": {
        "ThrusterActuators.allocation": "actuators.allocation",
        "ThrusterActuators.weights": "actuators.allocation",
        "SaturatingAllocator.weights": "actuators.force_weight / actuators.torque_weight",
    },
}


def _exists(path: Path) -> bool:
    """``path`` exists; False for a name the system cannot look up (a folder and a name
    joined beyond PATH_MAX: the lookup's bare OSError had replaced the real error)."""
    try:
        return path.exists()
    except (OSError, ValueError):
        return False


def keyed_message(section: str, spec: object, message: str) -> str:
    """``message`` of a library error raised while building ``section`` from ``spec``, led by
    the scenario key: ``"angular_rate: ..."`` from a circle is ``"trajectory.speed / radius:
    ..."``, ``"radius: ..."`` is ``"trajectory.radius: ..."``. The leading name (its last
    dotted part, with an index ``[i]``) is looked up in the spec's ``_KEYS``, then among its
    keys; a message whose name is neither, or that already starts with ``section``, is
    returned unchanged."""
    if message.startswith(section):
        return message
    m = re.match(r"^([A-Za-z_][\w.]*)(\[\d+\])?((?:\.\w+)*):(.*)$", message, re.S)
    if m is None or spec is None:
        return message
    name = m[1].rsplit(".", 1)[-1]
    keys = getattr(type(spec), "_KEYS", {})
    fields = getattr(type(spec), "model_fields", {})
    if name in keys:
        key = keys[name]
    elif name in fields:
        key = name
    else:
        return message
    return f"{section}.{key}{m[2] or ''}{m[3] or ''}:{m[4]}"


def scenario_message(section: str, message: str) -> str:
    """``message`` of a library error raised while building ``section``, with the library's
    parameter name at its start replaced by the scenario key (:data:`SCENARIO_KEYS`).

    Parameters
    ----------
    section : str
        The scenario section being built (``"controller"``).
    message : str
        The library's message (``"GeometricGains.K: expected distinct k_i ..."``).

    Returns
    -------
    str
        E.g. ``"controller.K: expected distinct k_i ..."``; unchanged if no name matches.
    """
    for lib, key in SCENARIO_KEYS.get(section, {}).items():
        if message.startswith(lib) and message[len(lib):len(lib) + 1] in (":", " ", ""):
            return key + message[len(lib):]
    return message


def _check_size(sim) -> None:
    """The run's times and size limits (:func:`auvtrack.sim.simulate.run_timing`, the
    engines' own check) from the ``[simulation]`` numbers alone, before anything is built:
    a study checks every grid cell with it before its first run."""
    from .simulate import run_timing

    rate = sim.control_rate_hz
    run_timing(sim.duration, sim.dt, None if rate == "continuous" else rate, sim.record_dt)


#: a period set in the file (a ``*_hz`` key, a figure eight's ``period``) is at most this many
#: runs long: the signal then reaches at least sin(2 pi / 1000) = 0.6 % of its amplitude (defaults
#: are not judged: a 0.2 s run of the default helix is a smoke test)
MAX_PERIOD_OVER_RUN = 1000.0

#: a flip turns at least this fraction of its angle within the run
MIN_FLIP_FRACTION = 0.01

#: a period or manoeuvre spans at least this many integration steps: RK4 then resolves a
#: sinusoid to ~1e-4 of its amplitude; a 1 MHz disturbance at dt = 5 ms was aliased silently
MIN_STEPS_PER_TIME_SCALE = 10


def _check_time_scales(sc: Scenario) -> None:
    """Every time scale of the reference and the disturbances (periods, a flip's length)
    spans at least :data:`MIN_STEPS_PER_TIME_SCALE` steps of ``simulation.dt``."""
    dt, run = sc.simulation.dt, sc.simulation.duration
    parts = [("trajectory", sc.trajectory)] + [(f"disturbance[{i}]", d) for i, d in enumerate(sc.disturbance)]
    if sc.current is not None:
        parts.append(("current", sc.current))
    for where, spec in parts:
        for key, T in spec.time_scales().items():
            if (key.endswith("_hz") or key == "period") and key in spec.model_fields_set and T > MAX_PERIOD_OVER_RUN * run:
                # 1e-9 Hz in a 0.5 s run: a 1 N sinusoid stayed below 3e-9 N, a section that changed nothing
                raise ConfigError(
                    f"{where}.{key}: a period of {T:.4g} s is more than {MAX_PERIOD_OVER_RUN:g} times the run "
                    f"(simulation.duration = {run:g} s): the run sees {run / T:.3g} of one period, and the signal "
                    f"changes by at most 2 pi duration / period = {2 * math.pi * run / T:.2g} of its amplitude; expected a period <= {MAX_PERIOD_OVER_RUN * run:.4g} s"
                    + (f", i.e. >= {1.0 / (MAX_PERIOD_OVER_RUN * run):.4g} Hz" if key.endswith("_hz") else "")
                    + (" (or a longer run)" if where == "trajectory" else " (or a constant wrench, or a longer run)"))
            if not T >= MIN_STEPS_PER_TIME_SCALE * dt:  # also NaN
                if key == "b_amplitude":  # a rate [1/s]: its time scale is 1/|b|
                    raise StabilityError(
                        f"{where}.b_amplitude: |b| = {1.0 / T:g} 1/s turns the cone of (18) faster than simulation.dt "
                        f"= {dt:g} s resolves; expected at least {MIN_STEPS_PER_TIME_SCALE} steps per 1/|b|, i.e. "
                        f"|b_amplitude| <= {1.0 / (MIN_STEPS_PER_TIME_SCALE * dt):.4g} 1/s (or a smaller dt)")
                if key == "angle_deg":  # a flip of many turns: T is the time of one turn
                    raise StabilityError(
                        f"{where}.angle_deg: {spec.angle_deg:g} deg in {spec.duration:g} s is one turn every {T:.3g} s, "
                        f"too fast for simulation.dt = {dt:g} s; expected at least {MIN_STEPS_PER_TIME_SCALE} steps "
                        f"per turn, i.e. |angle_deg| <= {360.0 * spec.duration / (MIN_STEPS_PER_TIME_SCALE * dt):.4g} "
                        f"deg (or a longer duration, or a smaller dt)")
                hz = key.endswith("_hz")
                if key.endswith("mu"):  # a Gauss-Markov rate [1/s]: its time scale is 1/mu
                    raise StabilityError(
                        f"{where}.{key}: {1.0 / T:g} 1/s (time scale {T:.3g} s) is too fast for simulation.dt = "
                        f"{dt:g} s; expected at least {MIN_STEPS_PER_TIME_SCALE} steps per time scale, i.e. "
                        f"<= {1.0 / (MIN_STEPS_PER_TIME_SCALE * dt):.4g} 1/s (or a smaller dt)")
                got = f"{1.0 / T:g} Hz (period {T:.3g} s)" if hz else f"{T:g} s"
                want = (f"<= {1.0 / (MIN_STEPS_PER_TIME_SCALE * dt):.4g} Hz" if hz else
                        f">= {MIN_STEPS_PER_TIME_SCALE * dt:.4g} s")
                raise StabilityError(
                    f"{where}.{key}: {got} is too {'fast' if hz else 'short'} for simulation.dt = {dt:g} s; expected at least "
                    f"{MIN_STEPS_PER_TIME_SCALE} steps per {'period' if hz or key == 'period' else 'manoeuvre'}, "
                    f"i.e. {want} (or a smaller dt)")


def build_run(sc: Scenario, *, controller_type: str | None = None, ideal_actuation: bool = False) -> Run:
    """Construct vehicle, trajectory, controller, actuators and initial state; library
    errors are re-raised as :class:`ConfigError` prefixed by the section they came from.

    ``controller_type`` replaces ``[controller] type`` (for comparisons);
    ``ideal_actuation`` applies the demanded wrench whatever ``[actuators]`` says."""
    sc, controller_type, ideal_actuation = check_run_arguments("build_run", sc, controller_type, ideal_actuation)
    def keyed(name: str, msg: str) -> str:  # led by a scenario key already (simulation.duration): kept
        head = msg.split(":", 1)[0]
        key = re.fullmatch(r"([a-z_]+)\.[a-z_]\w*(\[\d+\])?(\.[a-z_]\w*(\[\d+\])?)*", head)
        if head and _exists(Path(sc.folder or ".") / head) and (Path(sc.folder or ".") / head).is_file():
            # "simulation.vehicle: ..." names a file: prefixed (a folder of that name does not)
            return f"{name}: {msg}"
        led = key is not None and key[1] in Scenario.model_fields and not re.search(r"\.(toml|csv|nc|json)$", head)
        return msg if msg.startswith(name) or led else f"{name}: {msg}"  # "current.toml: ..." is a file

    def section(name, fn, spec=None):
        try:
            return fn()
        except AuvtrackError as exc:  # ConfigError and the others; a file's error stays one (exit code 4)
            error = InputFileError if isinstance(exc, InputFileError) else ConfigError
            raise error(keyed(name, keyed_message(name, spec, scenario_message(name, str(exc))))) from None
        except (OverflowError, ZeroDivisionError, FloatingPointError, np.linalg.LinAlgError) as exc:
            raise ConfigError(f"{name}: a value is out of the representable range ({exc})") from None
        except ValueError as exc:
            if str(exc) != "math domain error":
                raise
            raise ConfigError(f"{name}: a value is out of the representable range ({exc})") from None

    _check_size(sc.simulation)  # before any component is built (a thrust schedule integrates the whole run)
    _check_time_scales(sc)
    veh = section("vehicle", lambda: _load_vehicle(sc.vehicle.name, sc.folder))
    # the mission's thrust check needs the actuation and a known constant current (docs/missions.md)
    ideal = ideal_actuation or sc.actuators.type == "ideal"
    ctx = {"vehicle": veh, "folder": sc.folder, "duration": sc.simulation.duration, "dt": sc.simulation.dt,
           "ideal_actuation": ideal,
           "current": sc.current}
    traj: Trajectory = section("trajectory", lambda: sc.trajectory.build(ctx), sc.trajectory)
    ctx["trajectory"] = traj
    model = veh
    if sc.mismatch is not None:
        from ..disturbances import mismatched

        mm = sc.mismatch
        model = section("mismatch", lambda: mismatched(veh, M=mm.M, J=mm.J, damping=mm.damping, W=mm.W, B=mm.B,
                                                       r_B=mm.r_B, seed=mm.seed))
    ctrl = section("controller", lambda: build_controller(sc.controller, model, controller_type))
    actuators = None if ideal_actuation else section("actuators", lambda: sc.actuators.build(veh), sc.actuators)
    ctx["internal_model"] = (section("internal_model", sc.internal_model.build)
                             if sc.internal_model is not None else None)
    parts = [section(f"disturbance[{i}]", lambda d=d: d.build(ctx), d) for i, d in enumerate(sc.disturbance)]
    if len(parts) > 1:
        from ..disturbances import SumOfWrenches

        disturbance = SumOfWrenches(parts)
    else:
        disturbance = parts[0] if parts else None
    current = section("current", lambda: sc.current.build(ctx), sc.current) if sc.current is not None else None
    noise = None
    if sc.noise is not None:
        from ..disturbances import MeasurementNoise

        nz = sc.noise
        noise = section("noise", lambda: MeasurementNoise(
            np.asarray(nz.position_std, float), np.radians(nz.attitude_std_deg), np.asarray(nz.velocity_std, float),
            np.radians(nz.angular_velocity_std_deg_s), nz.seed))
    compensator = section("rejection", lambda: _build_compensator(sc.rejection, ctx["internal_model"], model))
    if noise is not None and compensator is None and controller_type is None and sc.controller.type == "open_loop":
        # set and then ignored (compare, which names its controllers, runs the feedback laws with it)
        raise ConfigError("noise: the open-loop controller does not read the measurement, so the noise would change "
                          "nothing; expected no [noise] table with controller.type = 'open_loop' (or a [rejection] "
                          "that reads the measurement)")

    def initial():
        ini = sc.initial
        R = ini.rotation()
        if ini.frame == "world":
            return VehicleState.make(ini.position, R, ini.velocity, np.radians(ini.angular_velocity_deg_s))
        r0 = traj.sample(0.0)
        x, Q = np.array(ini.position), R
        nu_r = r0.nu_r0 + np.cross(r0.omega_r, x)  # errata: nu_r = nu_r0 + Omega_r x x
        return VehicleState.make(r0.p_n + r0.R_nr @ x, r0.R_nr @ Q, np.array(ini.velocity) + Q.T @ nu_r,
                                 np.radians(ini.angular_velocity_deg_s) + Q.T @ r0.omega_r)

    x0 = section("initial", initial, sc.initial)
    if ctrl is not None and (parts or current is not None):
        _check_disturbance_speeds(sc, veh, ctrl, traj, x0, parts, current, compensator, actuators)
    return Run(scenario=sc, plant=veh, controller=ctrl, trajectory=traj, initial=x0, disturbance=disturbance,
               current=current, noise=noise, compensator=compensator, actuators=actuators)



def _length(v) -> float:
    """``|v|`` of a vector of the file as numpy computes it, or ``math.hypot``'s when that
    overflows: a force of 1e200 N is 1e200 N (it had been named "peak force inf N")."""
    with np.errstate(over="ignore"):
        n = float(np.linalg.norm(v))
    return n if n < math.inf else math.hypot(*(float(x) for x in np.ravel(v)))


def _terminal_speed(force: float, linear: np.ndarray, quadratic: np.ndarray) -> float:
    """The largest speed [m/s or rad/s] at which ``linear v + quadratic v^2 = force`` on one
    axis (the weakest; axes without drag are left out: their rate does not grow with speed)."""
    speeds = []
    for a, b in zip(map(float, linear), map(float, quadratic)):  # Python floats: an overflow is inf, unwarned
        if b > 0:
            speeds.append((-a + math.sqrt(a * a + 4.0 * b * force)) / (2.0 * b))
        elif a > 0:
            speeds.append(force / a)
    return max(speeds, default=0.0)


def _drag_at(speed: float, linear: np.ndarray, quadratic: np.ndarray) -> float:
    """The smallest drag ``linear v + quadratic v^2`` [N or N m] over the axes at ``speed``
    (the force that drives the weakest axis to it; the inverse of :func:`_terminal_speed`)."""
    drags = [a * speed + b * speed * speed for a, b in zip(linear, quadratic) if a > 0 or b > 0]
    return min(drags, default=math.inf)


def _check_disturbance_speeds(sc, veh, ctrl, traj, x0, parts, current, compensator, actuators) -> None:
    """The speeds that the disturbances' peak force and torque (their terminal speeds against
    the vehicle's drag) and the current add to the run's speed scale keep the closed loop's
    fastest rate within the step and the control period (the check of
    :func:`~auvtrack.sim.simulate.check_step_sizes_of_run`). A constant force of 1e7 N, a current
    of 1e3 m/s or ``margin = 1e5`` had ended "diverged" at the first step without a key."""
    from .simulate import closed_loop_rate_bound

    T, dt = sc.simulation.duration, sc.simulation.dt
    rate = sc.simulation.control_rate_hz
    limit = min(2.0 / dt, math.inf if rate == "continuous" else float(rate))  # dt * lam <= 2, T * lam <= 1
    ref0 = traj.sample(0.0)
    base = float(np.linalg.norm(ref0.nu_r0)) + float(np.linalg.norm(x0.nu_b)) + 0.5
    with np.errstate(all="ignore"):
        if not closed_loop_rate_bound(veh, ctrl, base) <= limit:
            return  # the run's own step check names it (simulate)
        lin, quad = veh.linear_damping, veh.quadratic_damping
        extras = {}  # key -> (speed it adds, value, unit)
        force = torque = 0.0
        for i, (spec, built) in enumerate(zip(sc.disturbance, parts)):
            f, tq = spec.peak_wrench(built, T)
            force, torque = force + f, torque + tq
            kf, kt = (k if k.startswith("internal_model.") else f"disturbance[{i}].{k}" for k in spec.WRENCH_KEYS)
            extras[kf] = (_terminal_speed(f, lin[:3], quad[:3]), f, "N")
            extras.setdefault(kt, (0.0, 0.0, "N m"))
            if _terminal_speed(tq, lin[3:], quad[3:]) > extras[kt][0]:
                extras[kt] = (_terminal_speed(tq, lin[3:], quad[3:]), tq, "N m")
        if current is not None:
            v_c = sc.current.speed_bound(current)
            extras["current"] = (v_c, v_c, "m/s")
        speed = base + _terminal_speed(force, lin[:3], quad[:3]) + _terminal_speed(torque, lin[3:], quad[3:]) +             (extras["current"][0] if "current" in extras else 0.0)
        speed = min(speed, sys.float_info.max)  # 1e200 N: a terminal speed past the float range, a finite scale
        lam = closed_loop_rate_bound(veh, ctrl, speed)
        if lam <= limit:
            return
        lo, hi = base, speed  # the largest speed scale the step allows (geometric steps across decades)
        for _ in range(200):
            mid = math.sqrt(lo) * math.sqrt(hi) if hi > 2.0 * lo else lo + 0.5 * (hi - lo)  # no lo * hi overflow
            lo, hi = (mid, hi) if closed_loop_rate_bound(veh, ctrl, mid) <= limit else (lo, mid)
            if hi - lo <= 1e-6 * lo:
                break
    key = max(extras, key=lambda k: extras[k][0])
    v, value, unit = extras[key]
    room = max(lo - base, 0.0)  # what the disturbances and the current may add together
    v_c = extras["current"][0] if "current" in extras else 0.0
    v_f, w_t = _terminal_speed(force, lin[:3], quad[:3]), _terminal_speed(torque, lin[3:], quad[3:])
    parts = [f"{base:.3g} m/s (the reference and the initial state)"]
    if v_c:
        parts.append(f"{v_c:.3g} m/s (the current)")
    if v_f:
        parts.append(f"{v_f:.3g} m/s (the terminal speed under the disturbances' summed peak force {force:.4g} N)")
    if w_t:
        parts.append(f"{w_t:.3g} rad/s (under their summed peak torque {torque:.4g} N m)")
    others = {"current": v_f + w_t, "N": v_c + w_t, "N m": v_c + v_f}["current" if key == "current" else unit]
    left = room - others  # what this part may add with the others unchanged
    if left <= 0:
        want = "smaller parts: the others alone exceed what the step allows"
    elif key == "current":
        want = f"a current of at most {left:.3g} m/s with these disturbances"
    elif unit == "N":
        want = f"a summed peak force of at most {_drag_at(left, lin[:3], quad[:3]):.3g} N with the rest unchanged"
    else:
        want = f"a summed peak torque of at most {_drag_at(left, lin[3:], quad[3:]):.3g} N m with the rest unchanged"
    what = (f"the current's speed {v:.4g} m/s, the largest part," if key == "current" else
            f"its peak {'force' if unit == 'N' else 'torque'} {value:.4g} {unit}, the largest part,")
    raise StabilityError(
        f"{key}: {what} makes the run's speed scale {speed:.3g}: {' + '.join(parts)}; there the closed loop's "
        f"fastest rate is {lam:.3g} 1/s, too fast for "
        + (f"simulation.dt = {dt:g} s (dt * rate = {dt * lam:.4g}, expected <= 2)" if dt * lam > 2.0 else
           f"the control period 1/simulation.control_rate_hz = {1.0 / float(rate):g} s (period * rate = "
           f"{lam / float(rate):.4g}, expected <= 1)")
        + f"; expected {want} (at most {room:.3g} added to the speed scale in all; or a smaller "
        f"{'dt' if dt * lam > 2.0 else 'control period'})")


def check_run_arguments(fn: str, sc, controller_type, ideal_actuation) -> tuple:
    """The arguments of :func:`build_run` / :func:`run_scenario`: a Scenario (load_scenario),
    None or a controller type name, a bool (``controller_type=0`` had run the geometric law,
    ``ideal_actuation="no"`` had been true)."""
    from ..validation import as_bool

    if not isinstance(sc, Scenario):
        raise ArgumentTypeError(f"{fn}: sc: expected a Scenario (auvtrack.sim.scenario.load_scenario), got "
                                f"{describe(sc)}")
    if controller_type is not None and (not isinstance(controller_type, str) or
                                        controller_type not in CONTROLLER_TYPES):
        raise ArgumentTypeError(f"{fn}: controller_type: expected None or one of {list(CONTROLLER_TYPES)}, got "
                                f"{describe(controller_type)}")
    return sc, controller_type, as_bool(f"{fn}: ideal_actuation", ideal_actuation)


def build_controller(c: ControllerSection, model: VehicleParams, type: str | None = None):
    """The controller of ``[controller]`` (or of ``type``, for comparisons) on ``model``."""
    _check_rival_blocks(c)
    kind = type or c.type
    if kind == "geometric":
        missing = [k for k in ("K", "L_nu", "L_omega", "N") if getattr(c, k) is None]
        if missing:
            raise ConfigError(f"controller.{missing[0]}: missing required key (the geometric law needs K, L_nu, "
                              f"L_omega and N)")
        if c.variant == "corrected" and c.printed:
            raise ConfigError("controller.printed: only used with variant = 'printed'")
        if c.variant == "printed" and not c.printed:
            raise ConfigError("controller.printed: variant = 'printed' needs the list of printed forms to use, "
                              "e.g. printed = ['buoyancy', 'morse_sign', 'nu_r0_dot']")
        gains = GeometricGains(K=c.K, L_nu=c.L_nu, L_omega=c.L_omega, N=c.N, shaping=c.shaping.build(),
                               potential=c.potential.build(c.N))
        if c.variant == "printed":
            return GeometricController(model, gains, printed=frozenset(c.printed))
        return GeometricController(model, gains)
    from ..control.baselines import CONTROLLERS

    if kind not in CONTROLLERS:
        raise ConfigError(f"controller.type: expected one of {list(CONTROLLER_TYPES)}, got {describe(kind)}")
    cls = CONTROLLERS[kind]
    overrides = dict(getattr(c, kind, None) or {})
    return cls.default_gains(model, **overrides) if overrides else cls.default_gains(model)


def _check_rival_blocks(c: ControllerSection) -> None:
    """The keys of every ``[controller.<rival>]`` block, whichever law runs (a misspelt key
    in a block that ``compare`` reads had passed while the geometric law ran)."""
    import dataclasses

    from ..control.baselines import CONTROLLERS

    for kind, cls in CONTROLLERS.items():
        block = getattr(c, kind, None) or {}
        allowed = sorted(f.name for f in dataclasses.fields(cls) if f.init and f.name != "params")
        unknown = sorted(set(block) - set(allowed))
        if unknown:
            raise ConfigError(f"controller.{kind}.{unknown[0]}: unknown key; expected one of {allowed}")


def _build_compensator(rj: RejectionSection, internal_model, model: VehicleParams):
    from ..control import MomentumObserver, ObserverCompensation, PaperRejection

    def observer():
        if rj.k_F is None or rj.k_T is None:
            raise ConfigError("rejection: the observer needs k_F and k_T [1/s]")
        return MomentumObserver(model, rj.k_F, rj.k_T)

    used = {"none": {"type"}, "observer": {"type", "k_F", "k_T", "c_F", "c_T"},
            "paper": {"type", "estimates", "c"} | ({"k_F", "k_T"} if rj.estimates == "observer" else set())}[rj.type]
    unused = sorted(rj.model_fields_set - used)
    if unused:
        raise ConfigError(f"rejection.{unused[0]}: not used with type = {describe(rj.type)}"
                          + (f" and estimates = {describe(rj.estimates)}" if rj.type == "paper" else "")
                          + f"; keys used: {sorted(used)}")
    if rj.type == "none":
        return None
    if rj.type == "observer":
        return ObserverCompensation(observer(), c_F=rj.c_F, c_T=rj.c_T)
    if internal_model is None:
        raise ConfigError("rejection: type 'paper' needs an [internal_model] section (P, eps, zeta, kappa, estimates)")
    obs = observer() if rj.estimates == "observer" else None
    return PaperRejection(internal_model, estimates=rj.estimates, observer=obs, c=rj.c)


def _mismatch_metadata(run: Run) -> dict[str, str]:
    if run.controller.params is run.plant:
        return {}
    from ..disturbances import mismatch_report

    rep = mismatch_report(run.plant, run.controller.params)
    return {"model_mismatch": ", ".join(f"{k} {v:+.3g}" for k, v in rep.items() if k != "max_abs")}


def run_scenario(sc: Scenario, progress=None, *, controller_type: str | None = None,
                 ideal_actuation: bool = False) -> SimulationResult:
    """Build and simulate a scenario; the result's metadata holds the scenario text.

    ``controller_type`` runs another ``[controller] type``; ``ideal_actuation`` ignores the
    thrusters (the demanded wrench is applied), as the paper's analysis assumes."""
    from ..validation import as_callback

    check_run_arguments("run_scenario", sc, controller_type, ideal_actuation)
    as_callback("run_scenario: progress", progress, "progress(fraction)")
    run = build_run(sc, controller_type=controller_type, ideal_actuation=ideal_actuation)
    sim = sc.simulation
    rate = None if sim.control_rate_hz == "continuous" else sim.control_rate_hz
    try:
        return simulate(run.plant, run.controller, run.trajectory, run.initial, sim.duration, dt=sim.dt,
                        control_rate=rate, record_dt=sim.record_dt, progress=progress, current=run.current,
                        disturbance=run.disturbance, compensator=run.compensator, noise=run.noise,
                        actuators=run.actuators,
                        metadata={"scenario_name": sc.scenario.name, "scenario_description": sc.scenario.description,
                                  "scenario_toml": sc.text, **_mismatch_metadata(run)})
    except ConfigError as exc:
        raise ConfigError(simulation_keyed(str(exc))) from None


def simulation_keyed(msg: str) -> str:
    """A run's error message led by its scenario key: one that already names a section
    (``internal_model.force.zeta_deg_s: ...``) as it is, any other under ``simulation:``."""
    section = re.split(r"[.:\[ ]", msg, maxsplit=1)[0]
    return msg if section in Scenario.model_fields else f"simulation: {msg}"
