"""Regressions of the session-8 eighth fuzz run (issue 7), fixed in session 9: each test fails
on the code before (8c30e6a).

This file: the simulation entry points, the step checks, the controllers' rate bounds, the
vehicle's limit messages and the allocators (defects 05, 06, 08, 09, 12 and 16 a-c of the
library API tester)."""

import math
import warnings

import numpy as np
import pytest

import auvtrack as A
from auvtrack.actuators import PseudoInverseAllocator, SaturatingAllocator, thrusters_from_vehicle
from auvtrack.control.baselines import EulerPIDController, QuaternionController, SlidingModeController
from auvtrack.errors import ArgumentTypeError, DimensionError, ParameterError, StabilityError
from auvtrack.models.params import BUOYANCY_RATIO
from auvtrack.sim import check_step_sizes
from auvtrack.sim.simulate import closed_loop_rate_bound
from auvtrack.trajectories import AttitudeFlip, ConstantTwist, StationKeeping


@pytest.fixture(scope="module")
def ctrl(rov):  # rov: conftest's BlueROV2 Heavy
    return A.GeometricController(rov, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))


def _station(rov, ctrl, duration=0.05, **kw):
    return A.simulate(rov, ctrl, StationKeeping([0, 0, 0]), A.VehicleState.make(p_n=[0.5, 0, 0]), duration, **kw)


# -- 05: check_steps is a bool -----------------------------------------------------------------
@pytest.mark.parametrize("bad", [np.ones(2), "no", math.nan, object(), 1, None])
def test_simulate_check_steps_must_be_a_bool(rov, ctrl, bad):
    with pytest.raises(ArgumentTypeError, match=r"^simulate: check_steps: expected True or False, got"):
        _station(rov, ctrl, check_steps=bad)


@pytest.mark.parametrize("good", [True, False, np.bool_(True), np.bool_(False)])
def test_simulate_check_steps_accepts_bools(rov, ctrl, good):
    assert _station(rov, ctrl, check_steps=good).status == "completed"


# -- 06: compensator_source is a string or None ------------------------------------------------
@pytest.mark.parametrize("bad", [object(), 1.5, b"rejection.eps"])
def test_check_step_sizes_compensator_source_type(rov, ctrl, bad):
    with pytest.raises(ArgumentTypeError, match=r"^check_step_sizes: compensator_source: expected a scenario key"):
        check_step_sizes(rov, ctrl, 0.005, 0.01, compensator_rate=1e6, compensator_source=bad)


def test_check_step_sizes_compensator_source_str_or_none(rov, ctrl):
    with pytest.raises(StabilityError, match=r"^rejection\.eps: 1e\+06 1/s is too fast"):
        check_step_sizes(rov, ctrl, 0.005, 0.01, compensator_rate=1e6, compensator_source="rejection.eps")
    with pytest.raises(StabilityError, match=r"^rejection: the compensator's rate"):
        check_step_sizes(rov, ctrl, 0.005, 0.01, compensator_rate=1e6, compensator_source=None)


# -- 08: closed_loop_rate_bound's arguments ----------------------------------------------------
def test_closed_loop_rate_bound_refuses_an_infinite_speed_like_a_negative_one(rov, ctrl):
    for bad in (math.inf, -1.0):
        with pytest.raises(ParameterError, match=r"^closed_loop_rate_bound: speed_scale: expected a non-negative "
                                                 r"finite number"):
            closed_loop_rate_bound(rov, ctrl, bad)
    assert math.isfinite(closed_loop_rate_bound(rov, ctrl, 1e3))  # just inside: a large finite speed


def test_closed_loop_rate_bound_overflow_is_inf_without_a_warning(rov, ctrl):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the RuntimeWarning "overflow in multiply" had been issued
        assert closed_loop_rate_bound(rov, ctrl, 1e308) == math.inf
        # check_step_sizes says so by name, infinite speed included (it does not ask the controller)
        for speed in (1e308, math.inf):
            with pytest.raises(StabilityError, match=r"^dt: no step is stable: .*speed scale"):  # its argument
                check_step_sizes(rov, ctrl, 0.005, 0.01, speed_scale=speed)


@pytest.mark.parametrize("bad", [None, "abc", object()])
def test_closed_loop_rate_bound_needs_a_controller(rov, bad):
    with pytest.raises(ArgumentTypeError, match=r"^closed_loop_rate_bound: controller: expected an "
                                                r"auvtrack\.interfaces\.Controller"):
        closed_loop_rate_bound(rov, bad)
    with pytest.raises(ArgumentTypeError, match=r"^check_step_sizes: controller: expected"):
        check_step_sizes(rov, bad, 0.005, 0.01)


@pytest.mark.parametrize("kind", [EulerPIDController, QuaternionController, SlidingModeController])
def test_rival_rate_bounds_refuse_an_infinite_speed(rov, kind):
    ctl = kind.default_gains(rov)
    with pytest.raises(ParameterError, match=r"rate_bound: speed_scale: expected a non-negative finite number"):
        ctl.rate_bound(rov, math.inf)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert ctl.rate_bound(rov, 1e308) == math.inf


# -- 09: huge attitude gains -------------------------------------------------------------------
@pytest.mark.parametrize("make", [
    lambda v: EulerPIDController(v, [1] * 3, [1] * 3, [0] * 3, [1e308] * 3, [1] * 3, [0] * 3),
    lambda v: EulerPIDController(v, [1] * 3, [1] * 3, [0] * 3, [1] * 3, [1e308] * 3, [0] * 3),
    lambda v: EulerPIDController(v, [1] * 3, [1] * 3, [0] * 3, [1] * 3, [1] * 3, [1e308] * 3),
    lambda v: QuaternionController(v, [1] * 3, [1] * 3, [1] * 3, [1e308] * 3),
    lambda v: QuaternionController(v, [1] * 3, [1] * 3, [1e308] * 3, [1] * 3),
    lambda v: SlidingModeController.default_gains(v, k_att=1e308),
], ids=["pid kp_att", "pid kd_att", "pid ki_att", "quat kd_att", "quat kp_att", "smc k_att"])
def test_huge_gains_give_no_stable_step_naming_the_gains(rov, make):
    ctl = make(rov)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rate = ctl.rate_bound(rov, 1.0)  # numpy's LinAlgError had escaped
    assert rate == math.inf or rate > 1e150, rate  # kp_att / 2 J^-1 stays finite: its square root, 1e154 1/s
    with pytest.raises(StabilityError, match=r"^simulation\.dt: (no step is stable|.* too large).*from the "
                                             r"controller gains"):
        A.simulate(rov, ctl, StationKeeping([0, 0, 0]), A.VehicleState.make(p_n=[0.5, 0, 0]), 0.2)


def test_spectral_radius(rov):
    from auvtrack.control.checks import spectral_radius

    assert spectral_radius(np.diag([1.0, -3.0])) == 3.0
    assert spectral_radius(np.array([[0.0, math.inf], [1.0, 0.0]])) == math.inf
    assert spectral_radius(np.array([[0.0, math.nan], [1.0, 0.0]])) == math.inf
    assert math.isfinite(EulerPIDController.default_gains(rov).rate_bound(rov))  # just inside: the defaults


# -- 12: the reference's own turn rate in the step check ---------------------------------------
@pytest.mark.parametrize("w, refused", [(99.0, False), (101.0, True)])
def test_step_check_sees_the_reference_turn(rov, ctrl, w, refused):
    """A frame turning at Omega adds Omega to the error dynamics' Jacobian: at 100 Hz the
    reference may turn at up to 100 rad/s."""
    ref = ConstantTwist(np.zeros(3), np.eye(3), np.zeros(3), [0.0, 0.0, w])
    run = lambda: A.simulate(rov, ctrl, ref, A.VehicleState.make(omega_b=[0, 0, w]), 0.02)  # noqa: E731
    if refused:
        with pytest.raises(StabilityError, match=r"^simulation\.control_rate_hz: 100 Hz is too slow: the closed loop's "
                                                 r"fastest rate is 101 1/s from the reference: the reference turns "
                                                 r"at \|omega_r\| = 101 rad/s at t = 0 s.*a slower reference"):
            run()
    else:
        run()


def test_huge_flip_is_refused_at_the_step_check(rov, ctrl):
    """A flip of 1e5 rad in 20 s (within the references' own MAX_RATE) turns at 1.1e4 rad/s:
    refused by the step check naming the turn; a reference whose rate is not finite (a
    user's Trajectory) gets "no step is stable"."""
    from auvtrack.sim.simulate import reference_turn
    from auvtrack.trajectories.base import ReferenceSample, Trajectory

    fast = AttitudeFlip(np.zeros(3), np.eye(3), [1, 0, 0], 20.0, theta_final=1e5)
    w, t = reference_turn(fast, 20.0)
    assert w == pytest.approx(float(np.linalg.norm(fast.sample(10.0).omega_r))) and t == 10.0
    with pytest.raises(StabilityError, match=r"^simulation\.dt: .*the reference turns at \|omega_r\| = 1\.09e\+04 "
                                             r"rad/s at t = 10 s"):
        A.simulate(rov, ctrl, fast, A.VehicleState.make(), 20.0)

    class Spinning(Trajectory):
        def sample(self, t):
            w_r = np.array([0.0, 0.0, math.inf if t > 0.05 else 0.0])
            return ReferenceSample(np.zeros(3), np.eye(3), np.zeros(3), w_r, np.zeros(3), np.zeros(3))

    with pytest.raises(StabilityError, match=r"^simulation\.dt: no step is stable: .*its angular rate \|omega_r\| "
                                             r"at t = .* is not finite"):
        A.simulate(rov, ctrl, Spinning(), A.VehicleState.make(), 0.2)


# -- 16 a: limit messages never print a refused value as its limit ------------------------------
def test_apart():
    from auvtrack.models.params import apart

    assert apart(0.0999999999, 0.1) == ("0.0999999999", "0.1")
    assert apart(0.5, 0.1) == ("0.5", "0.1")
    assert apart(math.inf, 1e3) == ("inf", "1000")


def test_buoyancy_just_outside_is_not_printed_as_the_limit(rov):
    lo = BUOYANCY_RATIO[0]
    rov.replace(volume=lo * (1 + 1e-9) * rov.mass / rov.rho)  # just inside
    with pytest.raises(ParameterError, match=r"B/W = rho volume / mass = 0\.0999999999; expected 0\.1 to 10"):
        rov.replace(volume=lo * (1 - 1e-9) * rov.mass / rov.rho)


def test_centre_of_buoyancy_just_outside_is_not_printed_as_the_limit(rov):
    from auvtrack.models.params import MAX_EXTENT, apart, body_length_scale

    limit = MAX_EXTENT * body_length_scale(rov.mass, rov.inertia_cg, rov.volume)
    rov.replace(r_B=[0.0, 0.0, limit * (1 - 1e-9)])
    with pytest.raises(ParameterError, match=r"VehicleParams\.r_B") as info:
        rov.replace(r_B=[0.0, 0.0, limit * (1 + 1e-9)])
    got, most = apart(limit * (1 + 1e-9), limit)
    assert f"is {got} m from C_G" in str(info.value) and f"({most} m;" in str(info.value) and got != most


# -- 16 b: check_step_sizes names its own argument ---------------------------------------------
def test_check_step_sizes_names_control_period(rov, ctrl):
    check_step_sizes(rov, ctrl, 0.005, 0.01)  # just inside
    with pytest.raises(StabilityError, match=r"^control_period: 1e\+308 s is too long: the closed loop's fastest rate "
                                             r"is 21 1/s from the controller gains .*expected a period <= 0\.04"):
        check_step_sizes(rov, ctrl, 0.005, 1e308)
    # a run still names the scenario key of the control rate
    with pytest.raises(StabilityError, match=r"^simulation\.control_rate_hz: 10 Hz is too slow"):
        _station(rov, ctrl, 0.2, control_rate=10.0)


# -- 16 c: the allocators name thrust_min / thrust_max -----------------------------------------
@pytest.fixture(scope="module")
def config(rov):
    L = thrusters_from_vehicle(rov).layout
    return np.vstack([L.directions.T, np.cross(L.positions, L.directions).T]), L.thrust_min, L.thrust_max


@pytest.mark.parametrize("cls", [PseudoInverseAllocator, SaturatingAllocator])
def test_allocators_name_the_thrust_limits(config, cls):
    B, lo, hi = config
    cls(B, lo, hi)
    with pytest.raises(DimensionError, match=rf"^{cls.__name__}\.thrust_min: expected shape \(8,\)"):
        cls(B, math.nan, hi)
    with pytest.raises(DimensionError, match=rf"^{cls.__name__}\.thrust_max: expected shape \(8,\)"):
        cls(B, lo, hi[:7])
    with pytest.raises(ParameterError, match=rf"^{cls.__name__}\.thrust_max: expected finite numbers"):
        cls(B, lo, np.where(np.arange(8) == 3, math.nan, hi))


def test_check_step_sizes_period_key_for_the_scenario_path(rov, ctrl):
    """What a study's step check (studies.runner) passes to keep naming the scenario key."""
    with pytest.raises(StabilityError, match=r"^simulation\.control_rate_hz: 1e-308 Hz is too slow"):
        check_step_sizes(rov, ctrl, 0.005, 1e308, period_key="simulation.control_rate_hz")
    with pytest.raises(ParameterError, match=r"^check_step_sizes: period_key: expected 'control_period' or"):
        check_step_sizes(rov, ctrl, 0.005, 0.01, period_key="rate")
