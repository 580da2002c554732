"""Regressions of the eleventh fuzz run (issue 7, session 10, on 633f08a): each test fails
on that code.

Library: a reference subclass's hooks returning nonsense, sums nested 400 deep, the reach
check between samples and without the step check, ``check_water``'s 10,000-part cap,
rounded bounds in ``sample``'s message. Scenario: a thrust switch 1e-9 s before the end,
``apart`` giving two spellings of one number, a look-at point on a long leg, a slow
Gauss-Markov channel refused as pinned, a thrust schedule's step budget named
``trajectory.duration``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import auvtrack
from auvtrack.disturbances import ConstantWrench, GaussMarkovChannel, SumOfWrenches, TetherDrag
from auvtrack.disturbances.wrenches import MAX_SUM_DEPTH
from auvtrack.errors import ConfigError, ParameterError, apart
from auvtrack.trajectories import CsvTrajectory, CurveTrajectory, Helix, StationKeeping, ThrustSchedule, WaypointMission

from scenario_text import bundled_error  # tests/scenario_text.py

VEH = auvtrack.load_vehicle("bluerov2_heavy")
CTRL = auvtrack.GeometricController(VEH, auvtrack.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))


def _run(trajectory, **kw):
    return auvtrack.simulate(VEH, CTRL, trajectory, auvtrack.VehicleState.make(p_n=trajectory.sample(0.0).p_n), 0.2,
                             dt=0.01, control_rate=50.0, **kw)


# -- a subclass's hooks --------------------------------------------------------------------------
@pytest.mark.parametrize("hook, value", [("time_span", "ab"), ("time_span", (0.0, 1.0, 2.0)), ("time_span", (1.0, 0.0)),
                                         ("time_span", (0.0, np.array([1.0, 2.0]))), ("peak_turn_times", None),
                                         ("peak_turn_times", ["ab"]), ("peak_turn_times", [math.nan]),
                                         ("turn_rate_bound", "x"), ("turn_rate_bound", math.nan),
                                         ("turn_rate_bound", -1.0), ("turn_rate_bound", np.array([1.0, 2.0])),
                                         ("position_bound", True)])
def test_a_reference_subclass_hook_returning_nonsense_is_named(hook, value):
    """They had raised bare TypeError / IndexError / ValueError inside simulate, or been taken."""
    sub = type("Mine", (StationKeeping,), {hook: (lambda self, *a: value)})([0.0, 0.0, 3.0])
    with pytest.raises(ParameterError, match=rf"^Mine\.{hook}\(\): expected "):
        _run(sub)


def test_a_position_curve_hook_returning_nonsense_is_named():
    sub = type("MyHelix", (Helix,), {"min_horizontal_speed": lambda self: math.nan})(3.0, 0.1)
    with pytest.raises(ParameterError, match=r"^MyHelix\.min_horizontal_speed\(\): expected None or a non-negative"):
        CurveTrajectory(sub)


# -- sums ------------------------------------------------------------------------------------------
def test_sums_nested_beyond_max_sum_depth_are_refused_when_built():
    w = ConstantWrench([1.0, 0, 0])
    for _ in range(MAX_SUM_DEPTH):
        w = SumOfWrenches([w])  # 32 levels: accepted
    assert _run(StationKeeping([0, 0, 3.0]), disturbance=w).status == "completed"
    with pytest.raises(ConfigError, match=r"^disturbance\.parts: sums nested 33 deep; expected at most 32"):
        SumOfWrenches([w])  # 400 had been built, then a bare RecursionError in the run


def test_check_water_sees_a_tether_among_ten_thousand_parts():
    parts = [ConstantWrench([1e-6, 0, 0])] * 10_000 + [TetherDrag([-0.3, 0, 0], 0.01, 20.0, max_speed=1.0)]
    with pytest.raises(ParameterError, match=r"disturbance\.rho: the tether's water, 1025\.0"):
        _run(StationKeeping([0, 0, 3.0]), disturbance=SumOfWrenches(parts))


# -- the reach ---------------------------------------------------------------------------------------
def _spike():
    t = np.array([0.0, 60.0, 121.0, 121.6, 122.2, 180.0, 240.0])
    p = np.zeros((7, 3))
    p[3, 0] = 5.9e5  # between two of the 101 instants the check samples
    return CsvTrajectory(t, p, np.stack([np.eye(3)] * 7), interpolation="pchip", max_deviation=None)


@pytest.mark.parametrize("check_steps", [True, False])
def test_a_csv_track_beyond_the_reach_between_samples_is_refused(check_steps):
    track = _spike()
    assert 5.9e5 <= track.position_bound() < 6e5
    with pytest.raises(ParameterError, match=r"^trajectory: the reference reaches a coordinate of 590000 m between "
                                             r"the run's samples \(its position_bound\(\)\); expected at most 500000 m"):
        auvtrack.simulate(VEH, CTRL, track, auvtrack.VehicleState.make(), 240.0, dt=0.01, control_rate=50.0,
                          check_steps=check_steps)  # it had run; with check_steps=False there was no reach check


def test_the_reach_message_prints_the_digits_apart():
    with pytest.raises(ParameterError, match=r"reaches a coordinate of 500000\.01 m at t = 0 s; expected at most "
                                             r"500000 m"):
        _run(StationKeeping([500000.01, 0.0, 3.0]))


# -- times and messages ----------------------------------------------------------------------------
def test_sample_names_its_owner_and_prints_an_exact_bound():
    sched = ThrustSchedule(VEH, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), [(0.0, [1.0, 0, 0], [0, 0, 0])],
                           0.3 - 0.1)
    with pytest.raises(ConfigError, match=r"^ThrustSchedule\.sample: t: expected a time in \[0, "
                                          r"0\.19999999999999998\] s, got 0\.2$"):  # "[0, 0.2] s, got 0.2"
        sched.sample(0.2)


def test_a_last_switch_a_hair_before_the_end_is_refused():
    with pytest.raises(ConfigError, match=r"^schedule\[1\]\.t: expected a switch time below duration=1\.0 by at "
                                          r"least 1e-06 s"):
        ThrustSchedule(VEH, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3),
                       [(0.0, [1.0, 0, 0], [0, 0, 0]), (1.0 - 1e-9, [0, 0, 0], [0, 0, 0])], 1.0)
    msg = bundled_error("thrust_schedule", {"t = 25.0": "t = 39.999999999"})
    assert msg.startswith("trajectory.segments[2].t: expected a switch time below simulation.duration = 40 s by at "
                          "least 1e-06 s")


def test_a_thrust_schedules_step_budget_names_simulation_duration():
    msg = bundled_error("thrust_schedule", {"force = [5.0, 0.0, -0.98]": "force = [1000000.0, 0.0, -0.98]"})
    assert msg.startswith("simulation.duration: 40 s of this schedule needs more than 2000 integration steps")


@pytest.mark.parametrize("value, limit, expected", [(1000.5, 1000, ("1000.5", "1000")), (1025, 1000, ("1025", "1000")),
                                                    (0.0999999999, 0.1, ("0.0999999999", "0.1"))])
def test_apart_never_gives_two_spellings_of_one_number(value, limit, expected):
    got = apart(value, limit)
    assert got == expected and float(got[0]) != float(got[1])  # ("1e+03", "1000") had been returned


# -- missions -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("leg, point, dist", [(2000.0, [2.5, 0.0], "0"), (10.0, [5.0, 0.1], "0.1")])
def test_a_look_at_point_on_any_leg_is_refused_with_its_distance(leg, point, dist):
    with pytest.raises(ConfigError, match=rf"^look_at: \[.*\] is {dist} m from the path \(horizontally\)"):
        WaypointMission([[0, 0, 2], [leg, 0, 2]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3,
                        heading="towards", look_at=point)  # 400 samples had missed it on 2000 m (5 m apart)
    WaypointMission([[0, 0, 2], [leg, 0, 2]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3, heading="towards",
                    look_at=[point[0], 0.6])


def test_a_slow_gauss_markov_channel_is_a_bounded_walk_not_a_pinned_one():
    ch = GaussMarkovChannel(mean=0.25, sigma=0.05, mu=1e-15, min=0.1, max=0.4)  # had been refused as "held"
    assert ch.max - ch.min == pytest.approx(0.3)


# -- the twelfth run (on 1a1bba4) ---------------------------------------------------------------------
@pytest.mark.parametrize("hook", ["time_span", "turn_rate_bound", "position_bound", "peak_turn_times"])
def test_a_hook_beyond_the_float_range_is_named_or_infinite(hook):
    """10**400 had raised a bare OverflowError (``float(x)``)."""
    value = {"time_span": (0.0, 10**400), "peak_turn_times": [10**400]}.get(hook, 10**400)
    sub = type("Mine", (StationKeeping,), {hook: (lambda self, *a: value)})([0.0, 0.0, 3.0])
    with pytest.raises(ConfigError):  # named by its hook, or the reach / step check on an infinite bound
        _run(sub)


def test_an_endless_peak_turn_times_is_refused_without_reading_it_all():
    import itertools

    sub = type("Mine", (StationKeeping,), {"peak_turn_times": lambda self: itertools.repeat(0.1)})([0.0, 0.0, 3.0])
    with pytest.raises(ParameterError, match=r"^Mine\.peak_turn_times\(\): expected a sequence of at most 10000"):
        _run(sub)  # it had filled the memory


@pytest.mark.parametrize("T", [0.2, 2.0, 10.0, 1000.0])
def test_a_switch_exactly_one_over_max_rate_before_the_end_is_accepted_at_any_duration(T):
    """The rule had been decided by the rounding of ``T - t`` (refused from 2 s on)."""
    ThrustSchedule(VEH, np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3),
                   [(0.0, [1.0, 0, 0], [0, 0, 0]), (T - 1e-6, [0, 0, 0], [0, 0, 0])], T)


def test_apart_takes_fractions():
    from fractions import Fraction

    from auvtrack.validation import exact_text

    assert apart(Fraction(1, 3), 1.0) == ("0.333", "1") and exact_text(Fraction(1, 2)) == "0.5"


def test_a_mission_bounds_its_reach_by_its_waypoints():
    m = WaypointMission([[0, 0, 2], [10, 0, 2], [10, -7, 3]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3)
    assert m.position_bound() == 10.0
    ts = np.linspace(0.0, m.t_end, 400)
    assert max(float(np.max(np.abs(m.sample(t).p_n))) for t in ts) <= m.position_bound() + 1e-12


def test_a_csv_tracks_reach_counts_only_the_run():
    """A 4 s run had been refused for where the file goes at 8 s."""
    t = np.array([0.0, 2.0, 4.0, 6.0, 8.0, 10.0])
    p = np.zeros((6, 3))
    p[4, 0] = 8e5
    track = CsvTrajectory(t, p, np.stack([np.eye(3)] * 6), interpolation="pchip", max_deviation=None)
    assert track.position_bound(4.0) < 1e-9 < 8e5 <= track.position_bound()
    res = auvtrack.simulate(VEH, CTRL, track, auvtrack.VehicleState.make(), 4.0, dt=0.01, control_rate=50.0)
    assert res.status == "completed"


def test_look_at_on_a_long_corner_is_checked_quickly_and_printed_apart():
    import time

    square = [[0, 0, 2], [400, 0, 2], [400, 400, 2], [0, 400, 2]] * 20 + [[0, 0, 2]]  # 79 wide corners
    t0 = time.perf_counter()
    WaypointMission(square, max_speed=0.5, max_acceleration=0.2, tolerance=50.0, heading="towards",
                    look_at=[200.0, 200.0])  # every 5 cm on every blend had taken minutes
    assert time.perf_counter() - t0 < 20.0
    with pytest.raises(ConfigError, match=r"is 0\.4999 m from the path \(horizontally\); expected at least 0\.5 m"):
        WaypointMission([[0, 0, 2], [10, 0, 2]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3,
                        heading="towards", look_at=[5.0, 0.4999])


@pytest.mark.parametrize("sigma", [5e-324, 1e-300, 1e-12])
def test_a_gauss_markov_sigma_too_small_to_move_the_channel_is_refused(sigma):
    with pytest.raises(ParameterError, match=r"^GaussMarkovChannel\.sigma: .* expected 0 \(a constant channel\) or at "
                                             r"least 1e-09"):
        GaussMarkovChannel(mean=0.3, sigma=sigma, mu=0.1, min=0.1, max=0.5)


def test_a_scenario_angle_channels_range_is_judged_in_degrees():
    """A 5e-8 deg range had been refused with radian values ("expected above 1e-09")."""
    msg = bundled_error("gauss_markov_observer", {"sigma = 0.5, mu = 0.1, min = -5.0, max = 5.0":
                                                  "sigma = 0.5, mu = 0.1, min = 0.0, max = 5e-8"})
    assert msg.startswith("current.vertical_angle_deg.max: max - min = 5e-08 deg; expected above 5.73e-08 deg")


def test_the_tethers_drag_rates_add_up():
    from pathlib import Path

    BUNDLED = Path(auvtrack.__file__).parent / "scenarios"
    tethers = "".join(f'\n[[disturbance]]\ntype = "tether"\nattachment = [-0.2, 0.0, 0.0]\ndiameter = 0.01\n'
                      f'length = 300.0\nmax_speed = 1.0\n' for _ in range(30))
    text = (BUNDLED / "station_keeping.toml").read_text() + tethers
    from auvtrack.sim.scenario import build_run, parse_scenario

    with pytest.raises(ConfigError, match=r"^disturbance\[1\]\.attachment: the tether's drag with 1 other tether at"):
        build_run(parse_scenario(text, "t.toml", folder=BUNDLED))  # one alone passes; 30 had passed one by one


def test_a_vehicle_file_named_like_a_section_keeps_the_section_prefix(tmp_path, monkeypatch):
    from pathlib import Path

    BUNDLED = Path(auvtrack.__file__).parent / "scenarios"
    src = Path(auvtrack.__file__).parent / "models" / "vehicles" / "bluerov2_heavy.toml"
    bad = src.read_text().replace('mass = { value = 13.5,', 'mass = { value = -5.0,', 1)
    assert bad != src.read_text()
    (tmp_path / "current.toml").write_text(bad)
    text = (BUNDLED / "station_keeping.toml").read_text().replace('name = "bluerov2_heavy"', 'name = "current.toml"', 1)
    from auvtrack.sim.scenario import build_run, parse_scenario

    monkeypatch.chdir(tmp_path)  # the file named "current.toml", as in its folder
    with pytest.raises(ConfigError) as info:
        build_run(parse_scenario(text, "t.toml", folder="."))
    assert str(info.value).startswith("vehicle: ") and "current.toml: parameters.mass" in str(info.value)


# -- the thirteenth run (on a176d31) ----------------------------------------------------------------
@pytest.mark.parametrize("bad", ["x", 1 + 0j, [1.0], np.array([1.5]), object(), 10**400, "1", True, math.nan])
def test_position_bound_checks_its_t_end(bad):
    from auvtrack.trajectories import CsvTrajectory as Csv

    track = Csv([0.0, 1.0, 2.0, 3.0], np.zeros((4, 3)), np.stack([np.eye(3)] * 4))
    mission = WaypointMission([[0, 0, 2], [10, 0, 2]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3)
    for ref in (track, mission, StationKeeping([0.0, 0.0, 3.0])):
        with pytest.raises(ParameterError, match=rf"^{type(ref).__name__}\.position_bound: t_end: expected None"):
            ref.position_bound(bad)  # bare ValueError / TypeError / OverflowError, or "1" and True taken


def test_a_position_bound_hook_without_t_end_still_works():
    sub = type("Old", (StationKeeping,), {"position_bound": lambda self: 3.0})([0.0, 0.0, 3.0])
    assert _run(sub).status == "completed"  # the hook's first form had raised a bare TypeError


def test_a_missions_bound_counts_only_the_path_travelled_by_the_run():
    far = WaypointMission([[0, 0, 1], [6e5, 0, 1]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3)
    assert far.position_bound() == 6e5 and far.position_bound(2.0) < 2.0
    assert _run(far).status == "completed"  # a 0.2 s run had been refused for the waypoint 6e5 m ahead


def test_the_summed_tether_message_gives_its_count_and_both_rates():
    from pathlib import Path

    bundled = Path(auvtrack.__file__).parent / "scenarios"
    tethers = "".join('\n[[disturbance]]\ntype = "tether"\nattachment = [-0.2, 0.0, 0.0]\ndiameter = 0.01\n'
                      'length = 300.0\nmax_speed = 1.0\n' for _ in range(3))
    from auvtrack.sim.scenario import build_run, parse_scenario

    with pytest.raises(ConfigError, match=r"with 1 other tether at .* 1/s in all \(\S+ 1/s this one, 2 k v"):
        build_run(parse_scenario((bundled / "station_keeping.toml").read_text() + tethers, "t.toml", folder=bundled))


def test_look_at_with_blends_passing_near_is_checked_quickly():
    import time

    star = [[2.5, 2.5, 2.0], [2.5, -2.5, 2.0], [-2.5, -2.5, 2.0], [-2.5, 2.5, 2.0]] * 20 + [[2.5, 2.5, 2.0]]
    t0 = time.perf_counter()
    WaypointMission(star, max_speed=0.5, max_acceleration=0.2, tolerance=1.0, heading="towards", look_at=[0.0, 0.0])
    assert time.perf_counter() - t0 < 20.0  # every 5 cm near the point had taken 76 s on 300 corners


def test_a_csv_reach_counts_the_interval_the_run_ends_in_up_to_its_end():
    t = np.array([0.0, 2.0, 4.0, 60.0, 62.0])
    p = np.zeros((5, 3))
    p[3:, 0] = 8e5
    track = CsvTrajectory(t, p, np.stack([np.eye(3)] * 5), interpolation="pchip", max_deviation=None)
    assert track.position_bound(4.5) < 1e3 < 8e5 <= track.position_bound()  # the whole 4-60 s interval had counted


def test_a_vehicle_file_named_like_a_key_keeps_the_vehicle_prefix(tmp_path, monkeypatch):
    from pathlib import Path

    from auvtrack.sim.scenario import build_run, parse_scenario

    src = Path(auvtrack.__file__).parent / "models" / "vehicles" / "bluerov2_heavy.toml"
    text0 = (Path(auvtrack.__file__).parent / "scenarios" / "station_keeping.toml").read_text()
    monkeypatch.chdir(tmp_path)
    for name in ("simulation.vehicle", "vehicle.params"):
        (tmp_path / name).write_text(src.read_text().replace("mass = { value = 13.5,", "mass = { value = -5.0,", 1))
        text = text0.replace('name = "bluerov2_heavy"', f'name = "{name}"', 1)
        with pytest.raises(ConfigError) as info:
            build_run(parse_scenario(text, "t.toml", folder="."))
        assert str(info.value).startswith(f"vehicle: {name}: parameters.mass"), str(info.value)
