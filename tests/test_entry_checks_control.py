"""Bad arguments to the control layer's public functions and to the Controller protocol
methods give an auvtrack error naming the function and the argument (issue 7), never a
bare TypeError/ValueError/LinAlgError from inside numpy; correct arguments give the same
numbers as before (the per-step fast paths return the loop's arrays untouched)."""

import numpy as np
import pytest

import auvtrack as A
import auvtrack.control as C
from auvtrack.control import checks
from auvtrack.control.baselines import (EulerPIDController, OpenLoopController, QuaternionController,
                                        SlidingModeController, body_feedforward, reference_wrench)
from auvtrack.errors import ArgumentTypeError, AuvtrackError
from auvtrack.models import body_accelerations
from auvtrack.trajectories import StationKeeping

VEH = A.load_vehicle("bluerov2_heavy")
G = A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20)
CTRL = A.GeometricController(VEH, G)
E3, Z3 = np.eye(3), np.zeros(3)
REF = StationKeeping(Z3).sample(0.0)
ERR = C.tracking_errors(Z3, E3, Z3, Z3, REF)
MEAS = (Z3, E3, Z3, Z3)
OBS = C.MomentumObserver(VEH, 1.0, 1.0)

#: values no argument of these functions accepts (NaN is let through on purpose: a
#: diverging run is the loop's to detect)
BAD = [None, "1", b"1", True, 1 + 0j, [], [True, 0, 0], np.ones(2), object(), {}]

CALLS = {
    "tracking_errors(p_n)": lambda b: C.tracking_errors(b, E3, Z3, Z3, REF),
    "tracking_errors(R_nb)": lambda b: C.tracking_errors(Z3, b, Z3, Z3, REF),
    "tracking_errors(ref)": lambda b: C.tracking_errors(Z3, E3, Z3, Z3, b),
    "geometric_control(err)": lambda b: C.geometric_control(b, E3, Z3, Z3, REF, VEH, G),
    "geometric_control(R_nb)": lambda b: C.geometric_control(ERR, b, Z3, Z3, REF, VEH, G),
    "geometric_control(nu_b)": lambda b: C.geometric_control(ERR, E3, b, Z3, REF, VEH, G),
    "geometric_control(ref)": lambda b: C.geometric_control(ERR, E3, Z3, Z3, b, VEH, G),
    "geometric_control(params)": lambda b: C.geometric_control(ERR, E3, Z3, Z3, REF, b, G),
    "geometric_control(gains)": lambda b: C.geometric_control(ERR, E3, Z3, Z3, REF, VEH, b),
    "morse_gradient(Q)": lambda b: C.morse_gradient(b, G.K),
    "morse_gradient(K)": lambda b: C.morse_gradient(E3, b),
    "lyapunov_function(err)": lambda b: C.lyapunov_function(b, VEH.M, VEH.J, G),
    "lyapunov_function(M)": lambda b: C.lyapunov_function(ERR, b, VEH.J, G),
    "lyapunov_function(gains)": lambda b: C.lyapunov_function(ERR, VEH.M, VEH.J, b),
    "lyapunov_rate(domega_b)": lambda b: C.lyapunov_rate(ERR, E3, Z3, Z3, Z3, Z3, b, REF, VEH.M, VEH.J, G),
    "dissipation_rate(err)": lambda b: C.dissipation_rate(b, G),
    "dissipation_rate(gains)": lambda b: C.dissipation_rate(ERR, b),
    "certificate.V(err)": lambda b: CTRL.certificate.V(b),
    "body_feedforward(R_nb)": lambda b: body_feedforward(b, REF, VEH),
    "body_feedforward(ref)": lambda b: body_feedforward(E3, b, VEH),
    "body_feedforward(params)": lambda b: body_feedforward(E3, REF, b),
    "reference_wrench(ref)": lambda b: reference_wrench(b, VEH),
    "SaturatedPotential.gradient(x)": lambda b: C.SaturatedPotential(1.0).gradient(b, E3),
    "SaturatedPotential.gradient(N)": lambda b: C.SaturatedPotential(1.0).gradient(Z3, b),
    "SaturatedPotential.rate(dx)": lambda b: C.SaturatedPotential(1.0).rate(Z3, b, E3),
    "QuadraticPotential.gradient_bound(N)": lambda b: C.QuadraticPotential().gradient_bound(b),
    "QuadraticPotential.gradient_bound(x_max)": lambda b: C.QuadraticPotential().gradient_bound(E3, b),
    "SaturatedPotential.gradient_bound(x_max)": lambda b: C.SaturatedPotential(1.0).gradient_bound(E3, b),
    "LogShaping.dphi_max(s_max)": lambda b: C.LogShaping().dphi_max(b),
    "MomentumObserver.initial_state(p_n)": lambda b: OBS.initial_state(b, E3, Z3, Z3),
    "MomentumObserver.estimates(xi)": lambda b: OBS.estimates(b, E3, Z3, Z3),
    "MomentumObserver.derivative(force_c)": lambda b: OBS.derivative(np.zeros(6), E3, Z3, Z3, b, Z3),
    "ObserverCompensation.output(t)": lambda b: C.ObserverCompensation(OBS).output(b, np.zeros(6), Z3, E3, Z3, Z3),
}
# v_c_n may be None (still water), the optional compensation too
OPTIONAL = {
    "reference_wrench(v_c_n)": lambda b: reference_wrench(REF, VEH, b),
    "body_accelerations(v_c_n)": lambda b: body_accelerations(E3, Z3, Z3, Z3, Z3, VEH, b),
    "body_accelerations(a_c_n)": lambda b: body_accelerations(E3, Z3, Z3, Z3, Z3, VEH, Z3, b),
}
CONTROLLERS = [CTRL, EulerPIDController.default_gains(VEH), QuaternionController.default_gains(VEH),
               SlidingModeController.default_gains(VEH), OpenLoopController(VEH)]


def _protocol_calls(ctl):
    xi = ctl.initial_state(0.0, MEAS, REF)
    calls = {
        "demand(t)": lambda b: ctl.demand(b, MEAS, REF, xi),
        "demand(meas)": lambda b: ctl.demand(0.0, b, REF, xi),
        "demand(ref)": lambda b: ctl.demand(0.0, MEAS, b, xi),
        "derivative(meas)": lambda b: ctl.derivative(0.0, b, REF, xi),
        "initial_state(ref)": lambda b: ctl.initial_state(0.0, MEAS, b),
        "initial_state(t)": lambda b: ctl.initial_state(b, MEAS, REF),
    }
    if ctl.n_states:  # an empty state may be given as []
        calls["demand(xi)"] = lambda b: ctl.demand(0.0, MEAS, REF, b)
        calls["derivative(xi)"] = lambda b: ctl.derivative(0.0, MEAS, REF, b)
    return calls


for _ctl in CONTROLLERS:
    for _name, _f in _protocol_calls(_ctl).items():
        CALLS[f"{type(_ctl).__name__}.{_name}"] = _f
        OPTIONAL[f"{type(_ctl).__name__}.demand(compensation)"] = (
            lambda ctl: lambda b: ctl.demand(0.0, MEAS, REF, ctl.initial_state(0.0, MEAS, REF), b))(_ctl)


def _id(value) -> str:
    return type(value).__name__ if isinstance(value, object) and type(value) is object else repr(value)


@pytest.mark.parametrize("bad", BAD, ids=_id)
@pytest.mark.parametrize("call", sorted(CALLS))
def test_bad_argument_is_an_auvtrack_error(call, bad):
    with pytest.raises(AuvtrackError) as info:
        CALLS[call](bad)
    fn = call.split("(")[0].split(".")[-1]
    assert fn in str(info.value) or call.split(".")[0] in str(info.value), str(info.value)


@pytest.mark.parametrize("bad", [b for b in BAD if b is not None], ids=_id)
@pytest.mark.parametrize("call", sorted(OPTIONAL))
def test_bad_optional_argument_is_an_auvtrack_error(call, bad):
    with pytest.raises(AuvtrackError):
        OPTIONAL[call](bad)


def test_messages_name_function_argument_and_shape():
    with pytest.raises(ArgumentTypeError, match=r"GeometricController.demand: meas: expected a measurement"):
        CTRL.demand(0.0, None, REF, np.zeros(0))
    with pytest.raises(AuvtrackError, match=r"tracking_errors: R_nb: expected shape \(3, 3\)"):
        C.tracking_errors(Z3, np.ones(3), Z3, Z3, REF)
    with pytest.raises(AuvtrackError, match=r"EulerPIDController.demand: xi: expected shape \(6,\)"):
        CONTROLLERS[1].demand(0.0, MEAS, REF, np.zeros(5))
    with pytest.raises(AuvtrackError, match=r"geometric_control: ref: expected a ReferenceSample"):
        C.geometric_control(ERR, E3, Z3, Z3, None, VEH, G)
    with pytest.raises(AuvtrackError, match=r"body_accelerations: a_c_n: .* without its velocity"):
        body_accelerations(E3, Z3, Z3, Z3, Z3, VEH, None, Z3)
    with pytest.raises(AuvtrackError, match=r"x_max: expected a non-negative number or inf, got nan"):
        C.QuadraticPotential().gradient_bound(E3, float("nan"))


def test_fast_paths_return_the_loops_arrays_and_lists_give_the_same_numbers():
    """The checks neither copy the loop's arrays nor change any number: lists and tuples of
    the same values give bit-identical results."""
    m = tuple(np.array(a, dtype=float) for a in ((0.3, -0.2, 0.1), A.geometry.exp_so3([0.2, -0.1, 0.3]),
                                                   (0.1, 0.0, -0.2), (0.0, 0.05, 0.1)))
    assert checks.measurement("x", m) is m
    assert checks.reference("x", REF) is REF
    assert checks.errors("x", ERR) is ERR
    for ctl in CONTROLLERS:
        xi = ctl.initial_state(0.0, m, REF)
        f1, t1 = ctl.demand(0.0, m, REF, xi)
        as_lists = tuple(a.tolist() for a in m)
        ref_lists = type(REF)(*(a.tolist() for a in REF))
        f2, t2 = ctl.demand(0, as_lists, ref_lists, xi.tolist())
        assert np.array_equal(f1, f2) and np.array_equal(t1, t2), type(ctl).__name__
    e1 = C.tracking_errors(*m, REF)
    e2 = C.tracking_errors(*(a.tolist() for a in m), REF)
    assert all(np.array_equal(a, b) for a, b in zip(e1, e2))


def test_nan_state_passes_so_the_loop_detects_divergence():
    nan3 = np.full(3, np.nan)
    f, tq = CTRL.demand(0.0, (nan3, E3, Z3, Z3), REF, np.zeros(0))
    assert np.isnan(f).all()
