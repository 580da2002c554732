"""Regressions of the library-API fuzz run (sim, kernels front ends, trajectories,
disturbances, models, actuators, control): every bad input gives a specific auvtrack
error naming the argument, read-only objects stay read-only, vehicles and results pickle.

Each case failed on the code before the fix: a hang, a bare Python/numpy/numba error,
or a silent acceptance of nonsense."""

from __future__ import annotations

import copy
import math
import pickle
import time

import numpy as np
import pytest

import auvtrack as A
from auvtrack import kernels as K
from auvtrack.actuators import SaturatingAllocator, thrusters_from_vehicle
from auvtrack.control import ReferenceBounds
from auvtrack.control.baselines import EulerPIDController
from auvtrack.disturbances import ConstantCurrent, GaussMarkovChannel, MeasurementNoise, TetherDrag
from auvtrack.errors import ArgumentTypeError, AuvtrackError, ConfigError, ParameterError, StabilityError
from auvtrack.models.frozen_mapping import FrozenMapping
from auvtrack.sim import SimulationResult, check_step_sizes
from auvtrack.trajectories import ConstantTwist, StationKeeping, WaypointMission, lawnmower_waypoints, survey

E3, Z3 = np.eye(3), np.zeros(3)


@pytest.fixture(scope="module")
def veh():
    return A.load_vehicle("bluerov2_heavy")


@pytest.fixture(scope="module")
def ctrl(veh):
    return A.GeometricController(veh, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))


@pytest.fixture(scope="module")
def run_kw(veh, ctrl):
    return dict(plant=veh, controller=ctrl, trajectory=StationKeeping([0, 0, 0]),
                initial=A.VehicleState.make(p_n=[0.5, 0, 0]), duration=0.3)


@pytest.fixture(scope="module")
def mission():
    return WaypointMission([[0, 0, 1], [5, 0, 1], [5, 5, 1]], max_speed=0.5, max_acceleration=0.2, tolerance=0.3)


# -- 1. feasibility's sampling step ---------------------------------------------------------
@pytest.mark.parametrize("dt", [5e-324, 1e-9])
def test_feasibility_refuses_a_step_below_the_sample_cap_at_once(veh, mission, dt):
    from auvtrack.trajectories.waypoints import MAX_FEASIBILITY_SAMPLES

    t0 = time.perf_counter()
    limit = mission.t_end / MAX_FEASIBILITY_SAMPLES
    with pytest.raises(ConfigError, match=rf"dt: expected a sampling step >= {limit:.6g} s"):
        mission.feasibility(veh, dt=dt)
    assert time.perf_counter() - t0 < 10.0  # the old code never returned for 5e-324 (16 s capped, 2 cores)


@pytest.mark.parametrize("dt", ["0.1", True, math.nan, -0.1, 0.0])
def test_feasibility_dt_is_a_positive_number(veh, mission, dt):
    with pytest.raises(ConfigError, match=r"dt: expected a positive finite number"):
        mission.feasibility(veh, dt=dt)


# -- 2. simulate / compiled front ends ------------------------------------------------------
@pytest.mark.parametrize("fn", ["simulate", "simulate_compiled"])
@pytest.mark.parametrize("initial", [None, A.VehicleState, "abcd", {"p_n": Z3}])
def test_initial_that_is_no_state_is_an_argument_type_error(run_kw, fn, initial):
    f = A.simulate if fn == "simulate" else K.simulate_compiled
    err, where = (ArgumentTypeError, f"{fn}: ") if initial is None else (ParameterError, "")  # check_components'
    with pytest.raises(err, match=rf"{where}initial: expected a VehicleState"):
        f(**{**run_kw, "initial": initial})


def test_run_zoh_initial_class(run_kw):
    with pytest.raises(ArgumentTypeError, match=r"run_zoh: initial: expected a VehicleState"):
        K.run_zoh(run_kw["plant"], run_kw["controller"], run_kw["trajectory"], A.VehicleState, 0.3)


@pytest.mark.parametrize("hook", ["current", "disturbance", "compensator", "noise", "progress"])
@pytest.mark.parametrize("cls", [int, TetherDrag])
def test_a_class_is_never_a_hook(run_kw, hook, cls):
    with pytest.raises(ArgumentTypeError, match=rf"simulate: {hook}: expected an instance, got the class"):
        A.simulate(**{**run_kw, hook: cls})


@pytest.mark.parametrize("current, err", [("1", ArgumentTypeError), (["1", "0", "0"], ArgumentTypeError),
                                          ([math.nan, 0, 0], ParameterError), ([1.0, 0], ParameterError)])
def test_compiled_current_errors(run_kw, current, err):
    with pytest.raises(err, match=r"kernels: current: expected a finite NED 3-vector"):
        K.simulate_compiled(**{**run_kw, "current": current})
    with pytest.raises(err, match=r"kernels: current"):
        K.run_zoh(run_kw["plant"], run_kw["controller"], run_kw["trajectory"], run_kw["initial"], 0.3,
                  current=current)


@pytest.mark.parametrize("decimate", [10 ** 400, 2 ** 63, 0, True, 2.0])
def test_batch_decimate_is_a_bounded_integer(run_kw, decimate):
    args = (run_kw["plant"], run_kw["controller"], run_kw["trajectory"], [run_kw["initial"]], 0.3)
    for f in (K.run_compiled_batch, K.run_zoh_batch):
        with pytest.raises(ParameterError, match=r"kernels: decimate: expected an integer >= 1"):
            f(*args, decimate=decimate)


# -- 3. vehicles pickle and deep-copy -------------------------------------------------------
def _same_vehicle(a, b):
    for f in ("key", "name", "mass", "volume", "rho", "g", "description", "approximate", "thrusters",
              "provenance", "sources"):
        assert getattr(a, f) == getattr(b, f), f
    for f in ("inertia_cg", "added_mass", "added_inertia", "r_B", "linear_damping", "quadratic_damping", "M", "J"):
        assert np.array_equal(getattr(a, f), getattr(b, f)), f
        assert not getattr(b, f).flags.writeable, f


def test_vehicle_pickle_and_deepcopy_round_trip(veh, run_kw):
    for twin in (pickle.loads(pickle.dumps(veh)), copy.deepcopy(veh)):
        _same_vehicle(veh, twin)
        with pytest.raises(TypeError):
            twin.provenance["mass"] = None  # still read-only
        with pytest.raises(AttributeError):
            twin.mass = 1.0
    ctrl2 = pickle.loads(pickle.dumps(run_kw["controller"]))
    copy.deepcopy(run_kw["controller"])
    twin = ctrl2.params
    a = A.simulate(**run_kw)
    b = A.simulate(**{**run_kw, "plant": twin, "controller": ctrl2})
    for name in ("p_n", "R_nb", "nu_b", "omega_b", "force_demand_b"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name  # the same numbers, bit for bit


def test_frozen_mapping_is_read_only_and_pickles():
    m = FrozenMapping({"a": 1, "b": [2]})
    assert m == {"a": 1, "b": [2]} and list(m) == ["a", "b"] and len(m) == 2
    assert pickle.loads(pickle.dumps(m)) == m and copy.deepcopy(m) == m
    with pytest.raises(TypeError):
        m["c"] = 3
    with pytest.raises(TypeError):
        del m["a"]
    with pytest.raises(AttributeError):
        m._data = {}


# -- 4. extreme finite numbers --------------------------------------------------------------
def test_subnormal_line_spacing():
    with pytest.raises(ConfigError, match=r"^line_spacing: expected at least 1e-06 m"):  # a mission's shortest leg
        lawnmower_waypoints([0, 0], 20.0, 10.0, 5e-324, 2.0)
    with pytest.raises(ConfigError, match=r"line_spacing"):
        survey([0, 0], 20.0, 10.0, 5e-324, 2.0, max_speed=0.5, max_acceleration=0.2, tolerance=0.3)


def test_allocator_regularization_lower_bound(veh):
    act = thrusters_from_vehicle(veh)
    lo, hi = act.layout.thrust_min, act.layout.thrust_max
    for reg in (5e-324, 1e-300, 1e-15):
        with pytest.raises(ParameterError, match=r"SaturatingAllocator.regularization: expected a number in \[1e-14"):
            SaturatingAllocator(act._B, lo, hi, regularization=reg)
    a = SaturatingAllocator(act._B, lo, hi, regularization=1e-14)  # the bound itself: H invertible
    w = act._B @ (0.3 * hi)
    assert np.allclose(act._B @ a.allocate(w), w, atol=1e-9)  # a reachable wrench is met exactly


def test_euler_pid_pole_bound(veh):
    for kw in ({"pole_pos": 1e308}, {"pole_att": 1e5}):
        with pytest.raises(A.errors.GainError, match=rf"{next(iter(kw))}: expected a pole in \[0.0001, 10000\]"):
            EulerPIDController.default_gains(veh, **kw)
    EulerPIDController.default_gains(veh, pole_pos=1e4)


def test_reference_and_wrench_bounds_big_and_bytes(ctrl):
    assert ReferenceBounds(speed=10 ** 400).speed == math.inf  # a bound beyond the float range: inf is allowed
    for bad in (b"1", True, "1", -10 ** 400):
        with pytest.raises(ParameterError, match=r"ref_bounds.speed: expected a non-negative number"):
            ReferenceBounds(speed=bad)
    assert ctrl.wrench_bound(10 ** 400, 1.0).force == math.inf
    with pytest.raises(ParameterError, match=r"v_max"):
        ctrl.wrench_bound(b"2", 1.0)


def test_circle_subnormal_radius_names_its_arguments():
    with pytest.raises(ParameterError, match=r"radius, speed: .*speed = 1.0 m/s over radius = 5e-324 m"):
        ConstantTwist.circle([0, 0, 0], 5e-324, 1.0)
    c = ConstantTwist.circle([0, 0, 0], 2.0, 1.0)
    assert c.omega_r[2] == 0.5  # omega = V / r


# -- 5. strings and flags read as values ----------------------------------------------------
def test_run_scenario_compiled_flags():
    from auvtrack.sim.scenario import load_scenario
    from importlib import resources

    sc = load_scenario(str(resources.files("auvtrack") / "scenarios" / "line.toml"))
    with pytest.raises(ConfigError, match=r"ideal_actuation: expected true or false, got 'no'"):
        K.run_scenario_compiled(sc, ideal_actuation="no")
    with pytest.raises(ConfigError, match=r"fallback: expected true or false, got nan"):
        K.run_scenario_compiled(sc, fallback=math.nan)


def test_kernel_supports_duration(run_kw):
    comps = {k: run_kw[k] for k in ("plant", "controller", "trajectory", "initial")}
    for bad in ("ten", math.nan, -1.0):
        with pytest.raises(ConfigError, match=r"kernel_supports: duration"):
            K.kernel_supports(comps, duration=bad)
    with pytest.raises(ConfigError, match=r"kernel_supports: control_rate"):
        K.kernel_supports(comps, control_rate="100")


def test_pack_noise_count():
    noise = MeasurementNoise(0.02, 0.01, 0.03, 0.001, seed=42)
    for bad in ("3", True, 3.0, -1, 10 ** 400):
        with pytest.raises(ConfigError, match=r"n_samples: expected an integer >= 0"):
            K.pack_noise(noise, bad)
    assert K.pack_noise(noise, 3).shape == (3, 12)


def test_segment_at_time(mission):
    for bad, err in (("1", ConfigError), (math.nan, ParameterError), (None, ConfigError)):
        with pytest.raises(err, match=r"t: expected a finite number"):
            mission.segment_at(bad)
    assert mission.segment_at(0.0) == 0 and mission.segment_at(mission.t_end) == len(mission.segments) - 1


@pytest.mark.parametrize("copy_flag", ["no", None, 0])
def test_result_copy_flag(copy_flag):
    with pytest.raises(ConfigError, match=r"SimulationResult.copy: expected true or false"):
        SimulationResult(np.arange(3.0), {"p_n": np.zeros((3, 3))}, copy=copy_flag)


def test_check_step_sizes_checks_its_numbers(veh, ctrl):
    from auvtrack.sim.simulate import _check_step_sizes

    for dt in (math.nan, -1.0, None, "0.01"):
        with pytest.raises(ConfigError, match=r"^dt: expected a positive finite number"):  # its own argument
            check_step_sizes(veh, ctrl, dt, 0.01)
    with pytest.raises(ConfigError, match=r"control_period"):
        check_step_sizes(veh, ctrl, 0.005, -0.01)
    with pytest.raises(StabilityError, match=r"^actuator_rate: inf 1/s: no step is stable"):
        check_step_sizes(veh, ctrl, 0.005, 0.01, actuator_rate=math.inf)
    with pytest.raises(StabilityError, match=r"^simulation\.dt: no step is stable: the thrusters' rate is infinite"):
        _check_step_sizes(veh, ctrl, 0.005, 0.01, actuator_rate=math.inf)  # a run's: the scenario's key
    with pytest.raises(StabilityError, match=r"time constant 0.01 s; expected dt <= 0.02 s"):
        check_step_sizes(veh, ctrl, 0.05, None, actuator_rate=100.0)  # 2 / rate, 1 / rate
    check_step_sizes(veh, ctrl, 0.005, 0.01)


def test_gauss_markov_coefficients_step():
    ch = GaussMarkovChannel(0.2, 0.05, 0.1, 0.0, 0.5)
    for h in (math.nan, -1.0, "1"):
        with pytest.raises(ConfigError, match=r"coefficients: h"):
            ch.coefficients(h)
    a, b = ch.coefficients(2.0)
    assert a == math.exp(-0.1 * 2.0)  # a = exp(-mu h)
    assert math.isclose(b, 0.05 * math.sqrt((1 - math.exp(-0.4)) / 0.2), rel_tol=1e-14)


def test_tether_drag_state_arguments():
    td = TetherDrag(Z3, diameter=0.008, length=40.0, max_speed=1.5)
    for args, name in (((0.0, Z3, E3, None, Z3), "nu_b"), ((0.0, Z3, E3, Z3, "x"), "omega_b"),
                       ((0.0, Z3, None, Z3, Z3), "R_nb")):
        with pytest.raises(ConfigError, match=rf"TetherDrag: {name}"):
            td(*args)
    f, tq = td(0.0, Z3, E3, np.array([1.0, 0, 0]), Z3)
    assert f[0] < 0 and np.all(np.isfinite(f))  # drag opposes the motion


# -- 6. results: read-only metadata, typed errors -------------------------------------------
def test_result_metadata_is_read_only_and_result_pickles(run_kw):
    r = A.simulate(**run_kw)
    with pytest.raises(TypeError):
        r.metadata["vehicle"] = "hacked"
    assert r.metadata["vehicle"] == "bluerov2_heavy"
    r2 = pickle.loads(pickle.dumps(r))
    assert dict(r2.metadata) == dict(r.metadata) and np.array_equal(r2.p_n, r.p_n)
    r3 = r.with_metadata(kernel_unsupported="why")
    assert r3.metadata["kernel_unsupported"] == "why" and "kernel_unsupported" not in r.metadata
    assert r3.info == r.info
    assert np.shares_memory(r3.p_n, r.p_n)  # no copy of the samples


def test_result_info_and_index_errors(run_kw):
    r = A.simulate(**run_kw)
    with pytest.raises(ArgumentTypeError, match=r"info: expected a RunInfo"):
        SimulationResult(r.t, {"p_n": r.p_n}, info=object())
    for key in ("p_n", 1.5, [[0, 1]]):
        with pytest.raises(ArgumentTypeError, match=r"expected a slice or 1-D integer indices"):
            r[key]


# -- 7. messages name the argument ----------------------------------------------------------
def test_messages_name_the_argument():
    with pytest.raises(ConfigError, match=r"^ConstantCurrent.v_c_n"):
        ConstantCurrent(v_c_n="x")
    with pytest.raises(ConfigError, match=r"^GaussMarkovChannel.constant: value"):
        GaussMarkovChannel.constant(value=math.nan)


def test_every_error_here_is_an_auvtrack_error():
    assert issubclass(ArgumentTypeError, AuvtrackError) and issubclass(ArgumentTypeError, TypeError)


# -- objects where arrays or records are meant (bare AttributeError / TypeError before) ----------
def test_objects_that_are_not_what_is_meant(veh, mission, run_kw):
    from auvtrack.sim import RunInfo

    r = A.simulate(**run_kw)
    cases = [(lambda: K.pack_params("bluerov2_heavy"), r"pack_params: params: expected a VehicleParams"),
             (lambda: K.pack_state(None), r"pack_state: state: expected a VehicleState"),
             (lambda: K.pack_state("abcd"), r"pack_state: state"),
             (lambda: RunInfo.from_metadata(None), r"from_metadata: meta: expected a mapping"),
             (lambda: SimulationResult.concatenate([1.0]), r"concatenate: piece 0: expected a SimulationResult"),
             (lambda: SimulationResult.concatenate([r, 1.0]), r"concatenate: piece 1: expected a SimulationResult"),
             (lambda: mission.feasibility(veh, layout="x"), r"layout: expected a ThrusterLayout")]
    for f, text in cases:
        with pytest.raises(ConfigError, match=text):
            f()
    x = K.pack_state(run_kw["initial"])  # the layout [p_n, R_nb row-major, nu_b, omega_b]
    assert np.array_equal(x, np.concatenate([run_kw["initial"].p_n, run_kw["initial"].R_nb.ravel(), Z3, Z3]))
