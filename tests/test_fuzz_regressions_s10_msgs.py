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

BUNDLED = Path(auvtrack.__file__).parent / "scenarios"


def _error(name: str, edits: dict[str, str]) -> str:
    text = (BUNDLED / f"{name}.toml").read_text()
    for old, new in edits.items():
        assert old in text, old
        text = text.replace(old, new)
    with pytest.raises(ConfigError) as info:
        build_run(parse_scenario(text, f"{name}.toml", folder=BUNDLED))
    return str(info.value)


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
