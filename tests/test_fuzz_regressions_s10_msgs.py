"""Regressions of the ninth fuzz run's low message findings (issue 7, left in session 9),
fixed in session 10: each message names the key or argument the user set (each test fails
on the code before, 3ae0450)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

import auvtrack
from auvtrack.errors import ConfigError, StabilityError
from auvtrack.sim.scenario import build_run, parse_scenario

from scenario_text import bundled_error  # tests/scenario_text.py

BUNDLED = Path(auvtrack.__file__).parent / "scenarios"


_error = bundled_error  # tests/scenario_text.py


def test_a_mission_too_long_for_the_thrust_check_names_the_scenarios_keys():
    """A 0.001 m/s survey lasts ~2.7e5 s: the message had been "trajectory: dt: expected a
    sampling step >= ..." and no trajectory key is called ``dt``."""
    msg = _error("survey", {"max_speed = 0.5": "max_speed = 0.001"})
    assert msg.startswith("trajectory.check_feasibility: the mission lasts ")
    assert "max_speed = 0.001 m/s" in msg and "check_feasibility = false" in msg and " dt:" not in msg


def test_the_same_mission_without_the_thrust_check_builds():
    text = (BUNDLED / "survey.toml").read_text().replace("max_speed = 0.5", "max_speed = 0.001")
    text = text.replace("check_feasibility = true", "check_feasibility = false")
    build_run(parse_scenario(text, "survey.toml", folder=BUNDLED))


SCHEDULE = "segments = ["


@pytest.mark.parametrize("spin, torque_named", [("[1e6, 0.0, 0.0]", False), ("[1e200, 0.0, 0.0]", False),
                                               ("[0.0, 0.0, 0.0]", True)])
def test_a_thrust_schedules_spin_names_the_larger_part(spin, torque_named):
    """``angular_velocity_deg_s = [1e6, 0, 0]`` had been blamed on a segment's torque (which
    alone gives ~95 turns), at 1e200 deg/s as "inf turns"; a torque large enough is still
    named when it is the larger part."""
    edits = {SCHEDULE: f"angular_velocity_deg_s = {spin}\n{SCHEDULE}"}
    if torque_named:
        edits["torque = [0.0, 0.0, 0.3]"] = "torque = [0.0, 0.0, 300.0]"
    msg = _error("thrust_schedule", edits)
    if torque_named:
        assert msg.startswith("trajectory.segments[1].torque: [0.0, 0.0, 300.0] N m would spin the vehicle")
    else:
        assert msg.startswith(f"trajectory.angular_velocity_deg_s: [{float(spin[1:-1].split(',')[0])!r}, 0.0, 0.0] "
                              f"deg/s would spin the vehicle up to ")
        assert "inf turns" not in msg and "from the initial spin" in msg


def test_a_thrust_schedules_initial_velocity_is_named_when_it_is_the_larger_part():
    msg = _error("thrust_schedule", {SCHEDULE: f"velocity = [1e6, 0.0, 0.0]\n{SCHEDULE}"})
    assert msg.startswith("trajectory.velocity: [1000000.0, 0.0, 0.0] m/s would drive the reference up to ")


def test_check_step_sizes_names_its_own_arguments():
    """A direct call had named ``simulation.dt`` (a scenario key) for its ``dt`` and for an
    infinite ``actuator_rate`` or ``speed_scale``; a run still names the scenario's key."""
    from auvtrack.sim.simulate import check_step_sizes

    veh = auvtrack.load_vehicle("bluerov2_heavy")
    ctrl = auvtrack.GeometricController(veh, auvtrack.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    with pytest.raises(StabilityError, match=r"^actuator_rate: inf 1/s: no step is stable"):
        check_step_sizes(veh, ctrl, 0.005, 0.01, actuator_rate=math.inf)
    with pytest.raises(StabilityError, match=r"^dt: no step is stable"):
        check_step_sizes(veh, ctrl, 0.005, 0.01, speed_scale=math.inf)
    with pytest.raises(StabilityError, match=r"^dt: 1 s is too large for stability"):
        check_step_sizes(veh, ctrl, 1.0, None)
    with pytest.raises(StabilityError, match=r"^simulation\.dt: 1 s is too large for stability"):
        check_step_sizes(veh, ctrl, 1.0, None, period_key="simulation.control_rate_hz")


# -- the ninth run's API messages (its item 24) ------------------------------------------------
def test_a_waypoint_just_beyond_the_limit_prints_the_digits_that_tell_it_apart():
    from auvtrack.trajectories import WaypointMission

    with pytest.raises(ConfigError, match=r"within \+-1e\+07 m, got 10000000.00001 m$"):  # had read "got 1e+07 m"
        WaypointMission([[0, 0, 1], [1e7 * (1 + 1e-12), 0, 1]], max_speed=1.0, max_acceleration=1.0, tolerance=0.3)


def test_a_record_interval_that_does_not_divide_the_duration_prints_both_in_full():
    from auvtrack.trajectories import StationKeeping

    veh = auvtrack.load_vehicle("bluerov2_heavy")
    ctrl = auvtrack.GeometricController(veh, auvtrack.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    with pytest.raises(ConfigError, match=r"divisor of the duration 5000000\.01 s .*got 100\.0 s"):  # "5e+06 s"
        auvtrack.simulate(veh, ctrl, StationKeeping([0, 0, 0]), auvtrack.VehicleState.make(), 5000000.01,
                          record_dt=100.0)


@pytest.mark.parametrize("kw, named", [(dict(bias_force=[1.7e308, 1.7e308, 0]), "bias_force"),
                                       (dict(bias_torque=[0, -1.7e308, 1.7e308]), "bias_torque")])
def test_an_overflowing_sinusoid_wrench_names_its_larger_part(kw, named):
    from auvtrack.disturbances import SinusoidWrench

    with pytest.raises(ConfigError, match=rf"^disturbance\.{named}: expected a wrench of finite size"):
        SinusoidWrench([1, 0, 0], [0, 0, 1], 0.1, **kw)  # had named force_amplitude / torque_amplitude


@pytest.mark.parametrize("kw, named", [(dict(length=5e-324), "length"), (dict(line_spacing=5e-7), "line_spacing")])
def test_a_survey_leg_below_a_missions_shortest_names_its_key(kw, named):
    from auvtrack.trajectories import lawnmower_waypoints
    from auvtrack.trajectories.waypoints import MIN_LEG

    args = dict(origin=[0, 0], length=10.0, width=10.0, line_spacing=5.0, depth=3.0) | kw
    args["width"] = 2 * args["line_spacing"]  # two lines
    with pytest.raises(ConfigError, match=rf"^{named}: expected at least 1e-06 m"):  # "waypoint 1 repeats 0"
        lawnmower_waypoints(**args)
    assert MIN_LEG == 1e-6


def test_a_mission_sampled_before_it_starts_names_its_owner():
    from auvtrack.trajectories import WaypointMission

    m = WaypointMission([[0, 0, 1], [5, 0, 1]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3)
    with pytest.raises(ConfigError, match=r"^WaypointMission\.sample: t: expected a finite time >= 0 s"):
        m.sample(-1.0)
    assert m.sample(m.t_end + 100.0).p_n.tolist() == [5.0, 0.0, 1.0]  # after the end: the last waypoint


def test_the_batch_cap_is_exported_by_kernels_without_numba():
    import subprocess
    import sys

    code = ("import sys; from auvtrack import kernels; from auvtrack.kernels import api; "
            "assert kernels.MAX_BATCH_STEPS == api.MAX_BATCH_STEPS == 10**9; print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**__import__("os").environ, "PYTHONPATH": str(Path(auvtrack.__file__).parents[1])})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
