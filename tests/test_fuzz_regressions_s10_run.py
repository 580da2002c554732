"""Regressions of the tenth fuzz run (issue 7, session 10): each test fails on the code the
run tested (5b48d2f).

Scenario tester: references far from the origin "diverged" with the vehicle on them;
thrust-schedule switch times 1e-9 s apart; Gauss-Markov ranges a hair wide; limits printed
with too few digits; a library name in a count message. API tester: public helpers that
raised bare exceptions (``reference_turn``, ``errors.apart``, ``check_step_sizes``'
``period_key``); attitude noise on which the engines disagreed; a tether in other water; a
tabulated reference shorter than the run.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import auvtrack
from auvtrack.disturbances import GaussMarkovChannel, MeasurementNoise, SumOfWrenches, TetherDrag
from auvtrack.errors import ArgumentTypeError, AuvtrackError, ConfigError, ParameterError, apart
from auvtrack.sim.scenario import build_run, parse_scenario

from scenario_text import bundled_error  # tests/scenario_text.py
from auvtrack.sim.simulate import MAX_REFERENCE_SAMPLES, REFERENCE_REACH, check_step_sizes, reference_turn
from auvtrack.trajectories import CurveTrajectory, Helix, StationKeeping, ThrustSchedule

BUNDLED = Path(auvtrack.__file__).parent / "scenarios"
VEH = auvtrack.load_vehicle("bluerov2_heavy")
CTRL = auvtrack.GeometricController(VEH, auvtrack.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))


_scenario_error = bundled_error  # tests/scenario_text.py


def _run(trajectory, initial=None, **kw):
    initial = auvtrack.VehicleState.make(p_n=trajectory.sample(0.0).p_n) if initial is None else initial
    return auvtrack.simulate(VEH, CTRL, trajectory, initial, 0.2, dt=0.01, control_rate=50.0, **kw)


# -- a reference within reach of the run ------------------------------------------------------
def test_a_reference_beyond_half_the_divergence_limit_is_refused_before_the_run():
    """A station 1e6 m away, the vehicle on it, had ended "diverged" at t = 0.01 s."""
    far = StationKeeping([1e6, 0.0, 3.0])
    with pytest.raises(ParameterError, match=r"^trajectory: the reference reaches a coordinate of 1e\+06 m at t = 0 s; "
                                             r"expected at most 500000 m"):
        _run(far)
    assert _run(StationKeeping([REFERENCE_REACH, 0.0, 3.0])).status == "completed"


def test_scenario_waypoints_and_survey_have_the_position_limit():
    msg = _scenario_error("survey", {"origin = [0.0, 0.0]": "origin = [1e6, 0.0]"})
    assert "trajectory.origin[0]: Input should be less than or equal to 100000" in msg


# -- thrust schedules ---------------------------------------------------------------------------
def _schedule(times, duration=1.0):
    return ThrustSchedule(VEH, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3),
                          [(t, [1.0, 0, 0], [0, 0, 0]) for t in times], duration)


def test_thrust_schedule_switch_times_at_least_one_over_max_rate_apart():
    with pytest.raises(ConfigError, match=r"^schedule\[2\]\.t: expected switch times at least 1e-06 s apart"):
        _schedule([0.0, 0.5, 0.5 + 1e-9])
    _schedule([0.0, 0.5, 0.5 + 2e-6])


def test_a_scenario_schedules_segment_count_names_its_key():
    segs = ", ".join(f"{{ t = {0.001 * i}, force = [1.0, 0.0, 0.0], torque = [0.0, 0.0, 0.0] }}" for i in range(2001))
    msg = _scenario_error("thrust_schedule", {"segments = [": f"segments = [{segs}, "})
    assert msg.startswith("trajectory.segments: 2") and "expected at most 2000" in msg


def test_a_reference_shorter_than_the_run_is_refused_before_it_in_both_engines():
    short = _schedule([0.0], duration=0.1)
    assert short.time_span() == (0.0, 0.1) and StationKeeping([0, 0, 0]).time_span() is None
    with pytest.raises(ParameterError, match=r"^simulate: duration: 0\.2 s, but the reference \(ThrustSchedule\) is "
                                             r"defined on \[0\.0, 0\.1\] s only"):
        _run(short)
    kernels = pytest.importorskip("auvtrack.kernels")
    if kernels.available():
        with pytest.raises(ParameterError, match=r"^simulate_compiled: duration: 0\.2 s"):
            kernels.simulate_compiled(VEH, CTRL, short, auvtrack.VehicleState.make(), 0.2, dt=0.01, control_rate=50.0)


# -- Gauss-Markov channels ------------------------------------------------------------------------
@pytest.mark.parametrize("width", [0.0, 1e-15, 5e-10])
def test_a_gauss_markov_range_too_narrow_for_its_noise_is_refused(width):
    with pytest.raises(ParameterError, match=r"^GaussMarkovChannel\.max: .* so sigma = 1\.0 and mu = 1\.0 are never "
                                             r"used; expected max - min above 1e-09"):
        GaussMarkovChannel(mean=0.0, sigma=1.0, mu=1.0, min=0.0, max=width)


def test_gauss_markov_ranges_that_the_noise_can_move_in_are_accepted():
    GaussMarkovChannel(mean=0.0, sigma=1.0, mu=1.0, min=0.0, max=1e-7)  # saturated, yet it moves
    GaussMarkovChannel(mean=0.3, sigma=0.02, mu=0.0, min=0.1, max=0.5)  # a random walk
    GaussMarkovChannel(mean=0.25, sigma=0.05, mu=1e-15, min=0.1, max=0.4)  # the eleventh run: a bounded walk
    GaussMarkovChannel.constant(0.2)  # sigma = 0: min = max is the constant channel
    with pytest.raises(ParameterError, match=r"1e-12 of the limits"):
        GaussMarkovChannel(mean=1e6, sigma=1e-3, mu=1e-3, min=1e6, max=1e6 + 1e-7)


# -- messages print the digits that tell a value from its limit -----------------------------------
def test_a_tether_rho_a_hair_off_the_vehicles_prints_its_digits():
    text = (BUNDLED / "sheared_current_tether.toml").read_text()
    assert "[[disturbance]]" in text and 'type = "tether"' in text
    text = text.replace('type = "tether"', 'type = "tether"\nrho = 1000.0000001', 1)
    with pytest.raises(ConfigError, match=r"rho: 1000\.0000001 kg/m\^3 is not the vehicle's water \(bluerov2_heavy: "
                                          r"rho = 1000 kg/m\^3"):
        build_run(parse_scenario(text, "t.toml", folder=BUNDLED))


def test_a_duration_a_hair_off_the_control_period_prints_its_digits():
    with pytest.raises(ConfigError, match=r"^simulation\.duration: .* got 40\.0000001 s$"):
        auvtrack.simulate(VEH, CTRL, StationKeeping([0, 0, 0]), auvtrack.VehicleState.make(), 40.0000001)


# -- public helpers raise auvtrack errors -------------------------------------------------------
HELIX = CurveTrajectory(Helix(3.0, 0.1))


@pytest.mark.parametrize("args, kw, match", [
    ((HELIX, 10.0), dict(period=0.0), r"reference_turn: period: expected a positive finite number"),
    ((HELIX, 10.0), dict(period=5e-324), r"reference_turn: period: 5e-324 s gives inf periods"),
    ((HELIX, math.inf), dict(period=0.01), r"reference_turn: duration: expected a non-negative finite"),
    ((HELIX, -1.0), {}, r"reference_turn: duration"),
    ((HELIX, 2e12), {}, r"reference_turn: duration: expected at most MAX_TIME"),
    ((None, 10.0), {}, r"reference_turn: trajectory: expected a Trajectory"),
    ((HELIX, 10.0), dict(samples=-1), r"reference_turn: samples: expected an integer >= 1"),
    ((HELIX, 10.0), dict(samples=2.5), r"reference_turn: samples"),
    ((HELIX, 10.0), dict(samples=10**9, period=0.01), rf"reference_turn: samples: .* <= {MAX_REFERENCE_SAMPLES}"),
])
def test_reference_turn_checks_its_arguments(args, kw, match):
    with pytest.raises(AuvtrackError, match=match):  # had been bare ZeroDivisionError, OverflowError, TypeError
        reference_turn(*args, **kw)


def test_reference_turn_on_good_arguments_is_the_helix_rate():
    w, t = reference_turn(HELIX, 10.0, period=0.01)
    assert w == pytest.approx(0.1, rel=1e-12) and (math.isnan(t) or 0.0 <= t <= 10.0)  # sampled or the bound


@pytest.mark.parametrize("args, kw", [((1.0, 2.0), dict(digits=-1)), ((1.0, 2.0), dict(digits=2.0)),
                                      ((None, 1.0), {}), ((10**400, 1.0), {}), (("1", 1.0), {}), ((1.0, True), {})])
def test_apart_checks_its_arguments(args, kw):
    with pytest.raises(ArgumentTypeError, match=r"^apart: "):
        apart(*args, **kw)


def test_apart_keeps_its_answers():
    assert apart(0.0999999999, 0.1) == ("0.0999999999", "0.1")
    assert apart(np.float64(5000002), np.int64(5000000)) == apart(5000002, 5000000) == ("5000002", "5e+06")  # numpy
    assert apart(math.inf, 1.0) == ("inf", "1")


@pytest.mark.parametrize("bad", [np.array([1.0, 1.0]), 1.5, None, b"control_period"])
def test_check_step_sizes_period_key_of_any_type_is_named(bad):
    with pytest.raises(ParameterError, match=r"^check_step_sizes: period_key: expected 'control_period'"):
        check_step_sizes(VEH, CTRL, 0.005, 0.01, period_key=bad)  # an array: numpy's "truth value ... ambiguous"


# -- noise and water ---------------------------------------------------------------------------------
def test_attitude_noise_beyond_a_full_turn_is_refused():
    """1e200 rad had "completed" in simulate and "diverged" in simulate_compiled."""
    with pytest.raises(ParameterError, match=r"^noise\.attitude_std: expected at most 2 pi"):
        MeasurementNoise(0.01, 1e200, 0.01, 0.001, seed=1)
    MeasurementNoise(0.01, 2 * math.pi, 0.01, 0.001, seed=1)


def test_a_library_tether_in_other_water_is_refused_by_simulate():
    td = TetherDrag([-0.3, 0, 0], 0.01, 20.0, max_speed=1.0)  # the default rho 1025: sea water
    for dist in (td, SumOfWrenches([td])):
        with pytest.raises(ParameterError, match=r"^simulate: disturbance\.rho: the tether's water, 1025\.0 kg/m\^3, "
                                                 r"is not the vehicle's rho = 1000\.0"):
            _run(StationKeeping([0, 0, 3.0]), disturbance=dist)
    same = TetherDrag([-0.3, 0, 0], 0.01, 20.0, rho=VEH.rho, max_speed=1.0)
    assert _run(StationKeeping([0, 0, 3.0]), disturbance=same).status == "completed"


def test_a_csv_track_shorter_than_the_run_is_refused_before_it():
    from auvtrack.trajectories import CsvTrajectory

    track = CsvTrajectory([0.0, 0.04, 0.07, 0.1], [[0, 0, 3.0], [0.004, 0, 3.0], [0.007, 0, 3.0], [0.01, 0, 3.0]],
                          [np.eye(3)] * 4)
    assert track.time_span() == (0.0, 0.1)
    with pytest.raises(ParameterError, match=r"^simulate: duration: 0\.2 s, but the reference \(CsvTrajectory\)"):
        _run(track)  # had stopped part-way: "t: expected a time in [0, 0.1] s, got 0.12"


def test_csv_knots_a_hair_too_fast_print_their_digits():
    from auvtrack.trajectories import CsvTrajectory

    with pytest.raises(ParameterError, match=r"^p_n: rows 0 and 1 are 1\.001e\+06 m/s apart .* MAX_RATE = 1e\+06 m/s"):
        CsvTrajectory([0.0, 0.001, 1.0, 2.0], [[0, 0, 0], [1001.0, 0, 0], [1001.0, 0, 0], [1001.0, 0, 0]],
                      [np.eye(3)] * 4)
