"""Regressions of the session-8 eighth fuzz run (issue 7), fixed in session 9: each test
fails on the code before (8c30e6a). The lead's share: shared validation helpers."""

import warnings

import numpy as np
import pytest

from auvtrack.errors import ParameterError
from auvtrack.trajectories import AttitudeFlip
from auvtrack.validation import as_vector


@pytest.mark.parametrize("v, expected", [([1e308, 1e308, 0.0], [2 ** -0.5, 2 ** -0.5, 0.0]),
                                         ([-1.7e308, 0.0, 0.0], [-1.0, 0.0, 0.0]),
                                         ([3.0, 4.0, 0.0], [0.6, 0.8, 0.0])])
def test_a_unit_vector_of_a_finite_vector_whose_norm_overflows_is_its_direction(v, expected):
    """as_vector(unit=True) of [1e308, 1e308, 0] had overflowed in the norm (a RuntimeWarning)
    and returned a zero axis, which AttitudeFlip then accepted (a flip about no axis)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        u = as_vector("axis", v, unit=True)
    np.testing.assert_allclose(u, expected, rtol=0, atol=1e-15)
    assert abs(np.linalg.norm(u) - 1.0) < 1e-15
    flip = AttitudeFlip(np.zeros(3), np.eye(3), v, 20.0)
    R = flip.sample(20.0).R_nr
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert abs(np.trace(R) - (1 + 2 * np.cos(np.pi))) < 1e-12  # a half turn about the axis


def test_a_zero_or_tiny_direction_is_still_refused():
    for v in ([0.0, 0.0, 0.0], [1e-13, 0.0, 0.0]):
        with pytest.raises(ParameterError, match="axis: expected a non-zero direction"):
            as_vector("axis", v, unit=True)


# -- the study runner's step check: the scenario key, and the reference's turn --------------
def _group(control_rate_hz, omega_z):
    from types import SimpleNamespace

    import auvtrack as A
    from auvtrack.trajectories import ConstantTwist

    rov = A.load_vehicle("bluerov2_heavy")
    ctrl = A.GeometricController(rov, A.GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    run = SimpleNamespace(plant=rov, controller=ctrl, compensator=None, actuators=None,
                          trajectory=ConstantTwist(np.zeros(3), np.eye(3), np.zeros(3), [0.0, 0.0, omega_z]))
    sc = SimpleNamespace(simulation=SimpleNamespace(dt=0.005, control_rate_hz=control_rate_hz, duration=2.0))
    return run, sc


def test_a_studys_step_check_names_the_control_rate_key_and_sees_the_reference_turn():
    """The runner's per-group check (studies.runner._step_size_failures) is simulate's:
    the too slow control rate is named by its scenario key, and a reference turning faster
    than the control rate is refused (it had been left to diverge in every run)."""
    from auvtrack.studies.runner import _step_size_failures

    X = np.zeros((2, 18))
    X[1, 12:15] = [0.5, 0.0, 0.0]
    assert _step_size_failures(*_group(100.0, 0.5), X) == [None, None]
    slow = _step_size_failures(*_group(0.5, 0.0), X)
    assert all(m and m.startswith("simulation.control_rate_hz: 0.5 Hz is too slow") for m in slow), slow
    fast = _step_size_failures(*_group(100.0, 150.0), X)
    assert all(m and "the reference turns at |omega_r| = 150 rad/s" in m for m in fast), fast


def test_a_huge_finite_scenario_force_is_named_with_its_value():
    """|force| of [1e200, 0, 0] N had overflowed to "peak force inf N", and then to the
    library's "closed_loop_rate_bound: speed_scale: ... inf" (a name the file does not have)."""
    from auvtrack.errors import StabilityError
    from auvtrack.sim.scenario import build_run, parse_scenario

    from scenario_text import station_keeping_text

    text = station_keeping_text(2.0) + '[[disturbance]]\ntype = "constant"\nforce = [1e200, 0.0, 0.0]\n'
    with pytest.raises(StabilityError, match=r"^disturbance\[0\]\.force: its peak force 1e\+200 N"):
        build_run(parse_scenario(text, "s.toml"))


def test_simulate_compiled_checks_its_check_steps_flag():
    import auvtrack as A
    from auvtrack.errors import ArgumentTypeError
    from auvtrack.kernels import simulate_compiled
    from auvtrack.trajectories import StationKeeping

    rov = A.load_vehicle("bluerov2_heavy")
    ctrl = A.GeometricController(rov, A.GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    with pytest.raises(ArgumentTypeError, match="simulate_compiled: check_steps: expected True or False"):
        simulate_compiled(rov, ctrl, StationKeeping([0.0, 0.0, 2.0]), A.VehicleState.make(), 0.1,
                          check_steps=np.ones(2))


# -- the ninth run's findings -----------------------------------------------------------------
@pytest.fixture(scope="module")
def loop():
    import auvtrack as A

    rov = A.load_vehicle("bluerov2_heavy")
    return rov, A.GeometricController(rov, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))


@pytest.mark.parametrize("t_start", [0.375, 0.1])
def test_a_flip_between_the_step_checks_samples_is_seen(loop, t_start):
    """A 180-degree flip in 0.05 s (peak 137 rad/s) at 20 Hz control: refused when it started
    at a sampled instant, run when it fell between two of the 101 samples (ninth run)."""
    import auvtrack as A
    from auvtrack.errors import StabilityError

    flip = AttitudeFlip(np.zeros(3), np.eye(3), [1, 0, 0], 0.05, t_start=t_start)
    assert flip.peak_turn_times() == (t_start + 0.025,)
    with pytest.raises(StabilityError, match=r"the reference turns at \|omega_r\| = 137 rad/s at t = "):
        A.simulate(*loop, flip, A.VehicleState.make(), 40.0, control_rate=20.0)


@pytest.mark.parametrize("phase", [np.pi / 2, 0.0])
def test_a_profile_turning_between_the_control_instants_is_seen(loop, phase):
    """A yaw sinusoid at the control rate, phase pi/2: ~0 rad/s at every control instant,
    628 rad/s between them; it had run and diverged at 0.01 s. The curve's bound
    |roll'| + |pitch'| + |yaw'| (the Euler-rate map's columns are unit vectors) is seen."""
    import auvtrack as A
    from auvtrack.errors import StabilityError
    from auvtrack.trajectories import CurveTrajectory, Helix, Sinusoid

    ref = CurveTrajectory(Helix(3.0, 0.1), yaw=Sinusoid(1.0, 100.0, phase=phase))
    assert ref.turn_rate_bound() == pytest.approx(200 * np.pi)
    dense = max(np.linalg.norm(ref.sample(t).omega_r) for t in np.arange(0.0, 0.02, 1e-5))
    assert dense <= ref.turn_rate_bound() * (1 + 1e-12)
    with pytest.raises(StabilityError, match=r"the reference turns at \|omega_r\| = 628 rad/s"):
        A.simulate(*loop, ref, A.VehicleState.make(p_n=[3, 0, 0]), 2.0)


def test_the_curve_turn_bound_holds_over_random_profiles():
    from auvtrack.trajectories import CurveTrajectory, FigureEight, Helix, Sinusoid

    rng = np.random.default_rng(9)
    for _ in range(30):
        s = [Sinusoid(*rng.uniform(0, 0.3, 2), phase=rng.uniform(0, 6)) for _ in range(3)]
        helix = CurveTrajectory(Helix(3.0, rng.uniform(-0.5, 0.5)), roll=s[0], pitch=s[1])
        prescribed = CurveTrajectory(FigureEight(5.0, 3.0, 0.1), roll=s[0], pitch=s[1], yaw=s[2])
        for ref in (helix, prescribed):
            w = max(np.linalg.norm(ref.sample(t).omega_r) for t in np.linspace(0, 30, 301))
            assert w <= ref.turn_rate_bound() * (1 + 1e-12)
    assert CurveTrajectory(FigureEight(5.0, 3.0, 0.1)).turn_rate_bound() is None  # tangent yaw: sampled


def test_csv_knots_within_max_rate_of_each_other():
    """Finite knots within the limits, an 8e5 m jump in 0.07 s beside knots 2.6e-6 s apart, had
    made scipy's splines NaN: a bare ValueError from the constructor (ninth run)."""
    from auvtrack.trajectories import CsvTrajectory
    from auvtrack.trajectories.base import MAX_RATE

    t = np.array([0.0, 1.0, 1.07, 2.0])
    R = np.broadcast_to(np.eye(3), (4, 3, 3))
    ok = np.array([[0.0, 0, 0], [1, 0, 0], [1 + 0.9 * MAX_RATE * 0.07, 0, 0], [2e5, 0, 0]])
    CsvTrajectory(t, ok, R)
    bad = ok.copy()
    bad[2, 0] = 1 + 1.1 * MAX_RATE * 0.07
    with pytest.raises(ParameterError, match=r"p_n: rows 1 and 2 are 1\.1e\+06 m/s apart .* expected at most "
                                             r"MAX_RATE = 1e\+06 m/s between knots"):
        CsvTrajectory(t, bad, R)


def test_a_thrust_schedule_has_a_step_budget_and_the_references_limits():
    import auvtrack as A
    from auvtrack.errors import ConfigError
    from auvtrack.trajectories import ThrustSchedule
    from auvtrack.trajectories.thrust import MAX_SCHEDULE_STEPS

    rov = A.load_vehicle("bluerov2_heavy")
    sched = [(0.0, [0.0, 7.0, 0.0], [0.32, 0.0, 0.0])]
    with pytest.raises(ConfigError, match=f"duration: 2400 s of this schedule needs more than {MAX_SCHEDULE_STEPS} "
                                          "integration steps"):
        ThrustSchedule(rov, [0, 0, 0], np.eye(3), [0, 0, 0], [0, 0, 0.014], sched, 2400.0)
    for kw, match in [(dict(nu0=[1e200, 0, 0]), "nu0: expected a magnitude of at most 1e\\+06 m/s"),
                      (dict(omega0=[0, 0, 2e6]), "omega0: expected a magnitude of at most 1e\\+06 rad/s"),
                      (dict(p0_n=[2e7, 0, 0]), "p0_n: expected a magnitude of at most 1e\\+07 m")]:
        args = dict(p0_n=[0, 0, 0], nu0=[0, 0, 0], omega0=[0, 0, 0]) | kw
        with pytest.raises(ParameterError, match=match):
            ThrustSchedule(rov, args["p0_n"], np.eye(3), args["nu0"], args["omega0"], sched, 10.0)
    with pytest.raises(ParameterError, match=r"schedule\[0\]\.force_b: expected a magnitude of at most 1e\+06 N"):
        ThrustSchedule(rov, [0, 0, 0], np.eye(3), [0, 0, 0], [0, 0, 0], [(0.0, [1e9, 0, 0], [0, 0, 0])], 10.0)


def test_a_library_tether_is_attached_within_reach():
    from auvtrack.disturbances import TetherDrag
    from auvtrack.disturbances.wrenches import TETHER_MAX_REACH

    TetherDrag([TETHER_MAX_REACH, 0, 0], 0.01, 20.0, max_speed=1.0)
    with pytest.raises(ParameterError, match=r"disturbance\.attachment_b: expected a point on the vehicle, within "
                                             r"100 m of C_G, got \[1000\.0, 0\.0, 0\.0\]"):
        TetherDrag([1000.0, 0, 0], 0.01, 20.0, max_speed=1.0)


def test_scenario_findings_of_the_ninth_run(tmp_path):
    """A circle at 1e-300 m/s had run as "a straight line at 0 m/s"; helix_attitude's centre
    and z0 had no position bound (1e6 m diverged at the first step); a torque of 1e308 N m had
    overflowed the speed check's bisection into a library name; a thrust schedule of more
    segments than the step budget had built for minutes."""
    import re

    from auvtrack.errors import AuvtrackError, ConfigError
    from auvtrack.sim.scenario import build_run, parse_scenario
    from auvtrack.trajectories import ThrustSchedule
    from auvtrack.trajectories.thrust import MAX_SCHEDULE_STEPS

    from scenario_text import station_keeping_text

    def error(text):
        with pytest.raises(AuvtrackError) as info:
            build_run(parse_scenario(text, "s.toml"))
        return str(info.value)

    base = station_keeping_text(2.0)
    circle = base.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                          'type = "circle"\ncenter = [0.0, 0.0, 2.0]\nradius = 3.0\nspeed = 1e-300')
    assert "speed: expected |speed| >= MIN_SPEED = 1e-06 m/s on a circle or helix" in error(circle)
    helix = base.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]', 'type = "helix_attitude"\nz0 = 1e6')
    assert re.search(r"trajectory\.z0: .*less than or equal to 100000", error(helix))
    torque = base + '[[disturbance]]\ntype = "constant"\ntorque = [1e308, 0.0, 0.0]\n'
    assert error(torque).startswith("disturbance[0].torque: its peak torque 1e+308 N m")
    import auvtrack as A

    rows = [(float(k), [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]) for k in range(MAX_SCHEDULE_STEPS + 1)]
    with pytest.raises(ConfigError, match=f"schedule: {MAX_SCHEDULE_STEPS + 1} segments; expected at most"):
        ThrustSchedule(A.load_vehicle("bluerov2_heavy"), [0, 0, 0], np.eye(3), [0, 0, 0], [0, 0, 0], rows, 1e4)


def test_a_scenario_naming_its_own_results_file_runs_twice_in_its_folder(tmp_path, monkeypatch):
    """The [output] results of a scenario had counted as one of its inputs once it existed:
    the second run in the scenario's folder was refused, "is a file this run reads"."""
    from auvtrack import cli

    from scenario_text import station_keeping_text

    (tmp_path / "s.toml").write_text(station_keeping_text(0.2) + '[output]\nresults = "mine.nc"\nfigure = ""\n')
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert cli.main(["run", "s.toml", "-q"]) == 0
    assert (tmp_path / "mine.nc").is_file()


def test_a_gauss_markov_step_just_over_its_correlation_time_reads_so():
    """0.1000001 s against 1/mu = 0.1 s had read "0.1 s is longer than ... 0.1 s"."""
    from auvtrack.disturbances import GaussMarkovChannel, GaussMarkovCurrent
    from auvtrack.errors import ConfigError

    ch = GaussMarkovChannel(mean=0.2, sigma=0.05, mu=10.0, min=0.0, max=0.5)
    with pytest.raises(ConfigError, match=r"current\.step: 0\.1000001 s is longer than the correlation time "
                                          r"1/mu = 0\.1 s"):
        GaussMarkovCurrent(speed=ch, duration=10.0, step=0.1000001, seed=1)
    GaussMarkovCurrent(speed=ch, duration=10.0, step=0.1, seed=1)
