"""Regressions of the session-8 eighth fuzz run (issue 7), fixed in session 9: each test fails
on the code before (8c30e6a).

The references' rule: every rate a trajectory constructor accepts (angular rate, frequency
``2 pi f``, speed, peak rate and acceleration of a flip, the time scale ``1 / duration``)
is at most ``trajectories.base.MAX_RATE`` and every radius / amplitude / offset / centre at
most ``MAX_COORDINATE``, so that ``sample(t)`` for any ``|t| <= MAX_TIME`` is finite or a
named auvtrack error; a waypoint mission lasts at most ``MAX_TIME``.
"""

from __future__ import annotations

import math
import random
import warnings

import numpy as np
import pytest

from auvtrack.errors import AuvtrackError, ConfigError, ParameterError
from auvtrack.trajectories import (AttitudeFlip, ConstantTwist, CsvTrajectory, CurveTrajectory, FigureEight, Helix,
                                   Sinusoid, StationKeeping, WaypointMission, figure_eight, helix_with_attitude)
from auvtrack.trajectories import base, waypoints
from auvtrack.trajectories.base import MAX_COORDINATE, MAX_RATE, MAX_TIME

TIMES = (0.0, 1.0, -1.0, 1234.5, 3.3e7, MAX_TIME, -MAX_TIME)


def _finite(traj, times=TIMES) -> bool:
    return all(np.all(np.isfinite(field)) for t in times for field in traj.sample(t))


def _flip(duration, theta_final=math.pi, **kw):
    return AttitudeFlip(np.zeros(3), np.eye(3), [1, 0, 0], duration, theta_final=theta_final, **kw)


def test_one_rate_and_one_coordinate_limit_for_all_references():
    assert waypoints.MAX_RATE is base.MAX_RATE and waypoints.MAX_COORDINATE is base.MAX_COORDINATE


# -- 01 / 12: AttitudeFlip ---------------------------------------------------------------------

@pytest.mark.parametrize("duration", [5e-324, 1e-300, 0.9e-6])
@pytest.mark.parametrize("theta", [math.pi, 0.0])
def test_flip_duration_below_one_over_max_rate_is_refused(duration, theta):
    """5e-324 s was accepted and sample() raised a bare ZeroDivisionError (T * T = 0)."""
    with pytest.raises(ParameterError, match=r"^duration: expected at least 1e-06 s .* got "):
        _flip(duration, theta)


def test_flip_just_inside_the_limits_samples_finite():
    assert _finite(_flip(1e-6, 1e-12))
    T = 20.0  # the peak rate 35/16 theta / T binds
    assert _finite(_flip(T, 0.999 * MAX_RATE * T * 16 / 35))
    T = 1e-2  # the peak angular acceleration 84 sqrt(5) / 25 theta / T^2 binds
    assert _finite(_flip(T, -0.999 * MAX_RATE * T * T * 25 / (84 * math.sqrt(5))))


@pytest.mark.parametrize("duration, theta, what", [
    (20.0, 1e15, "rate"), (20.0, 1e308, "rate"), (20.0, -1.001 * MAX_RATE * 20 * 16 / 35, "rate"),
    (1e-2, 1.001 * MAX_RATE * 1e-4 * 25 / (84 * math.sqrt(5)), "angular acceleration"),
])
def test_flip_peak_rate_and_acceleration_at_most_max_rate(duration, theta, what):
    """theta_final = 1e15 rad in 20 s was accepted and spun at 1e14 rad/s (1e308: inf)."""
    with pytest.raises(ParameterError, match=rf"^theta_final: a rotation of .* in duration = .* peaks at a {what} "
                                             r"of .* expected at most MAX_RATE = 1e\+06"):
        _flip(duration, theta)


def test_flip_velocity_and_start_are_bounded():
    with pytest.raises(ParameterError, match=r"^velocity_n: expected a magnitude of at most 1e\+06 m/s"):
        _flip(20.0, velocity_n=[1e308, 0, 0])
    with pytest.raises(ParameterError, match=r"^t_start: expected a magnitude of at most 1e\+12 s"):
        _flip(20.0, t_start=1e300)


# -- 02 / 03: curves, sinusoids, constant twists -------------------------------------------------

@pytest.mark.parametrize("build, message", [
    (lambda: Helix(3.0, 1e308), r"^angular_rate: expected a magnitude of at most 1e\+06 rad/s, got 1e\+308"),
    (lambda: Helix(3.0, -1.001e6), r"^angular_rate: "),
    (lambda: Helix(1e8, 0.1), r"^radius: expected a magnitude of at most 1e\+07 m"),
    (lambda: Helix(3.0, 0.1, climb_rate=1e300), r"^climb_rate: "),
    (lambda: Helix(3.0, 0.1, center=[1e300, 0]), r"^center: "),
    (lambda: FigureEight(8.0, 6.0, 1e308), r"^angular_rate: "),
    (lambda: FigureEight(1e300, 6.0, 0.1), r"^amplitude_x: "),
    (lambda: FigureEight(8.0, 6.0, 0.1, depth_amplitude=-1e300), r"^depth_amplitude: "),
    (lambda: figure_eight(angular_rate=1e308), r"^angular_rate: "),
    (lambda: figure_eight(roll_frequency=1e200), r"^roll_frequency: expected a magnitude of at most 159155 Hz "
                                                 r"\(2 pi frequency <= MAX_RATE\)"),
    (lambda: helix_with_attitude(speed=1e308), r"^speed: expected a magnitude of at most 1e\+06 m/s"),
    (lambda: helix_with_attitude(radius=1e-300), r"^speed / radius: .* expected a positive rate of at most "
                                                 r"MAX_RATE = 1e\+06 rad/s"),
    (lambda: helix_with_attitude(pitch_amplitude=1e300), r"^pitch_amplitude: "),
    (lambda: Sinusoid(0.1, 1e308), r"^frequency: expected a magnitude of at most 159155 Hz"),
    (lambda: Sinusoid(0.1, 1e200), r"^frequency: "),
    (lambda: Sinusoid(0.1, 1.001 * MAX_RATE / (2 * math.pi)), r"^frequency: "),
    (lambda: Sinusoid(rate=1e308), r"^rate: expected a magnitude of at most 1e\+06 rad/s"),
    (lambda: Sinusoid(amplitude=1e300), r"^amplitude: "),
    (lambda: Sinusoid(offset=-1e300), r"^offset: "),
    (lambda: ConstantTwist(np.zeros(3), np.eye(3), [0, 0, 0], [1e200, 0, 0]), r"^omega_r: "),
    (lambda: ConstantTwist(np.zeros(3), np.eye(3), [1e308, 0, 0], [0, 0, 0]), r"^nu_r0: "),
    (lambda: ConstantTwist.line(np.zeros(3), np.eye(3), 1e308), r"^speed: "),
    (lambda: ConstantTwist.circle(np.zeros(3), 1e-300, 1.0), r"^radius, speed: expected a yaw rate speed / radius "
                                                            r"of at most MAX_RATE"),
    (lambda: ConstantTwist.helix(np.zeros(3), 3.0, 1.0, 1e308), r"^climb_rate: "),
])
def test_curve_and_twist_rates_beyond_max_rate_are_refused(build, message):
    """Helix(angular_rate=1e308) and Sinusoid(frequency=1e308) were accepted and sample()
    raised a bare OverflowError / ValueError (math domain error)."""
    with pytest.raises(ParameterError, match=message):
        build()


def test_curves_just_inside_the_limits_sample_finite():
    w = MAX_RATE
    f = 0.999 * MAX_RATE / (2 * math.pi)
    for traj in (CurveTrajectory(Helix(MAX_COORDINATE, -w, MAX_RATE, [MAX_COORDINATE, -MAX_COORDINATE])),
                 CurveTrajectory(FigureEight(MAX_COORDINATE, MAX_COORDINATE, w, depth_amplitude=MAX_COORDINATE)),
                 CurveTrajectory(Helix(3.0, 0.1), roll=Sinusoid(MAX_COORDINATE, f, offset=MAX_COORDINATE, rate=w),
                                 yaw=Sinusoid(MAX_COORDINATE, f, rate=-w)),
                 helix_with_attitude(radius=1.0, speed=MAX_RATE),
                 ConstantTwist(np.zeros(3), np.eye(3), [w, -w, w], [w, w, -w])):
        assert _finite(traj)


# -- 10: WaypointMission ---------------------------------------------------------------------------

CORNER = [[0, 0, 1], [5, 0, 1], [5, 5, 1]]


@pytest.mark.parametrize("name", ["max_yaw_rate", "max_lateral_acceleration"])
def test_mission_limits_below_min_speed_are_refused(name):
    """max_yaw_rate = 5e-324 was accepted: t_end = inf and sample() gave NaN positions."""
    for value in (5e-324, 0.9e-6):
        with pytest.raises(ConfigError, match=rf"^{name}: expected at least 1e-06 "):
            WaypointMission(CORNER, max_speed=0.5, max_acceleration=0.2, tolerance=0.3, **{name: value})
    m = WaypointMission(CORNER, max_speed=0.5, max_acceleration=0.2, tolerance=0.3, **{name: 1e-6})
    assert m.t_end <= MAX_TIME and _finite(m, (0.0, 0.5 * m.t_end, m.t_end))


def test_mission_longer_than_max_time_is_refused():
    """At the slowest limits a long path took beyond MAX_TIME (inf with a subnormal limit)."""
    with pytest.raises(ConfigError, match=r"^max_speed: the mission's 1e\+07 m take .* expected a mission of at most "
                                          r"1e\+12 s"):
        WaypointMission([[0, 0, 0], [1e7, 0, 0]], max_speed=1e-6, max_acceleration=1.0, tolerance=0.3)
    m = WaypointMission([[0, 0, 0], [1e5, 0, 0]], max_speed=1e-6, max_acceleration=1.0, tolerance=0.3)
    assert 1e10 < m.t_end <= MAX_TIME and _finite(m, (0.0, 0.5 * m.t_end))


# -- CsvTrajectory (the same class of defect, found checking the other constructors) ------------

def _csv(dt, scale=1.0):
    t = np.arange(5.0) * dt
    return CsvTrajectory(t, np.arange(15.0).reshape(5, 3) * scale, np.repeat(np.eye(3)[None], 5, axis=0),
                         max_deviation=None)


def test_csv_knots_closer_than_one_over_max_rate_are_refused():
    """Knots 1e-300 s apart were accepted by the checks and scipy raised a bare ValueError."""
    for dt in (1e-300, 0.9e-6):
        with pytest.raises(ParameterError, match=r"^t: expected knots at least 1e-06 s apart"):
            _csv(dt)
    with pytest.raises(ParameterError, match=r"^p_n: expected a magnitude of at most 1e\+07 m"):
        _csv(1.0, 1e300)
    with pytest.raises(ParameterError, match=r"^p_n: rows 0 and 1 are .* m/s apart"):  # ninth run: knot speeds
        _csv(1e-6, MAX_COORDINATE / 15)
    assert _finite(_csv(1e-6, 0.1), (1.5e-6, 2.5e-6))


# -- the property: accepted means finite (or a named error) for every |t| <= MAX_TIME ------------

_VALUES = (5e-324, 1e-300, 1e-12, 1e-6, 0.3, 1.0, 3.0, 1e6, 1e7, 1e12, 1e200, 1e308, -1e308, -3.0, -1e-300, 0.0)


def _builders(v):
    def vec(n=3):
        return [v() for _ in range(n)]
    return {
        "Helix": lambda: CurveTrajectory(Helix(v(), v(), v(), vec(2), v(), v())),
        "FigureEight": lambda: CurveTrajectory(FigureEight(v(), v(), v(), vec(3), v())),
        "Sinusoid": lambda: CurveTrajectory(Helix(3.0, 0.1), roll=Sinusoid(*vec(5)), yaw=Sinusoid(*vec(5))),
        "figure_eight": lambda: figure_eight(v(), v(), v(), vec(3), *vec(6)),
        "helix_with_attitude": lambda: helix_with_attitude(*vec(7), vec(2), v()),
        "ConstantTwist": lambda: ConstantTwist(vec(), np.eye(3), vec(), vec()),
        "ConstantTwist.helix": lambda: ConstantTwist.helix(vec(), v(), v(), v(), v()),
        "AttitudeFlip": lambda: AttitudeFlip(vec(), np.eye(3), vec(), v(), v(), v(), vec()),
        "StationKeeping": lambda: StationKeeping(vec()),
        "WaypointMission": lambda: WaypointMission(CORNER, max_speed=v(), max_acceleration=v(), tolerance=v(),
                                                   max_yaw_rate=v(), max_lateral_acceleration=v()),
    }


@pytest.mark.parametrize("kind", list(_builders(None)))
def test_an_accepted_reference_samples_finite_for_any_time(kind):
    """Random huge / tiny finite inputs: before the fix Helix, FigureEight, Sinusoid, the
    factories, ConstantTwist, AttitudeFlip and WaypointMission raised bare errors or gave
    inf / NaN for some accepted inputs."""
    rng = random.Random(20261215)
    build = _builders(lambda: rng.choice(_VALUES))[kind]
    for _ in range(300):
        with warnings.catch_warnings():  # numpy's overflow warning of as_vector(unit=True) on a 1e308 axis
            warnings.simplefilter("ignore")
            try:
                traj = build()
            except AuvtrackError:
                continue
        for t in TIMES:
            try:
                sample = traj.sample(t)
            except AuvtrackError:  # a named error (e.g. an undefined tangent yaw) is within the rule
                continue
            assert all(np.all(np.isfinite(field)) for field in sample), (traj, t, sample)
