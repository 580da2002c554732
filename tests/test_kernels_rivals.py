"""The compiled rival controllers and printed forms of the geometric law (kernels._rivals,
kernels.rival_packing) against their numpy references.

Each kernel is compared with the readable implementation at random inputs (1e-12
relative), including the edge cases of each law (pitch near +-90 deg, attitude errors near
180 deg, an integral at its clamp, both quaternion signs); each rival runs the three
comparison scenarios (compare_flip, compare_pitch90, compare_current) on the compiled
loop and with simulate(), and every schema variable must agree over the whole run within
1e-9 of its scale; the batch equals single runs bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("numba")

from test_kernels import LOOP_RTOL, T, assert_batch_rows_equal, close, ref_tuple, result_errors  # noqa: E402  (tests/test_kernels.py)

from auvtrack import GeometricController, GeometricGains, LogShaping, kernels, simulate  # noqa: E402
from auvtrack.control.baselines import CONTROLLERS, body_feedforward, reference_wrench  # noqa: E402
from auvtrack.control.baselines.euler_pid import euler_zyx  # noqa: E402
from auvtrack.control.errors import tracking_errors  # noqa: E402
from auvtrack.control.geometric import PRINTED_FORMS, geometric_control  # noqa: E402
from auvtrack.errors import NotCompiledError  # noqa: E402
from auvtrack.geometry import euler_zyx_to_matrix, exp_so3, log_so3, matrix_to_quat_wxyz, random_rotations  # noqa: E402
from auvtrack.kernels import _rivals  # noqa: E402
from auvtrack.kernels.rival_packing import BLOCK, NEUTRAL_GAINS, controller_kind, pack_controller  # noqa: E402
from auvtrack.models import load_vehicle  # noqa: E402
from auvtrack.sim.scenario import build_run, bundled_scenario_path, load_scenario, run_scenario  # noqa: E402
from auvtrack.sim.state import VehicleState  # noqa: E402
from auvtrack.trajectories.base import ReferenceSample  # noqa: E402

RIVALS = ("euler_pid", "quaternion", "sliding_mode", "open_loop")
SCENARIOS = ("compare_flip", "compare_pitch90", "compare_current")


@pytest.fixture(scope="module")
def rov():
    return load_vehicle("bluerov2_heavy")


def random_rotations_with_edges(rng, n):
    """Random rotations plus the edges: pitch within 1e-3 rad of +-90 deg, rotations by
    pi - 1e-9 and exactly pi (Shepperd's other pivots), the identity."""
    Rs = list(random_rotations(n, rng))
    for pitch in (0.5 * math.pi - 1e-3, -0.5 * math.pi + 1e-4, 0.5 * math.pi):
        Rs.append(euler_zyx_to_matrix([rng.uniform(-3, 3), pitch, rng.uniform(-3, 3)]))
    for ax in np.eye(3):
        Rs.append(exp_so3((math.pi - 1e-9) * ax))
        Rs.append(exp_so3(math.pi * ax))
    Rs.append(np.eye(3))
    return Rs


def random_reference(rng, R_r):
    return ReferenceSample(rng.normal(size=3), R_r, rng.normal(size=3), 0.5 * rng.normal(size=3),
                           rng.normal(size=3), rng.normal(size=3))


# -- small kernels against geometry and control.baselines ---------------------------------------

def test_quaternion_and_log(rng):
    for R in random_rotations_with_edges(rng, 300):
        q, q_ref = np.array(_rivals.matrix_to_quat(T(R))), matrix_to_quat_wxyz(R)
        if q_ref[0] < 1e-6:  # w ~ 0: the sign is a rounding choice; the rotation is the same
            q, q_ref = q * np.sign(q @ q_ref), q_ref
        close(q, q_ref, 1e-12, scale=1.0)
        close(_rivals.log_so3(T(R)), log_so3(R), 1e-12, scale=math.pi)
        close(_rivals.euler_angles(T(R)), euler_zyx(R), 1e-12, scale=math.pi)


def test_feedforward_and_reference_wrench(rng, rov):
    P = kernels.pack_params(rov)
    for R in random_rotations_with_edges(rng, 50):
        ref = random_reference(rng, random_rotations(1, rng)[0])
        want = body_feedforward(R, ref, rov)
        got = _rivals.body_feedforward(T(R), ref_tuple(ref), P)
        close(got[0], want[0], 1e-12)
        close(got[1], want[1], 1e-12)
        for a, b in zip(_rivals.reference_wrench(ref_tuple(ref), P), reference_wrench(ref, rov)):
            close(a, b, 1e-12)


def _law_inputs(rng, R, ref):
    meas = VehicleState(rng.normal(size=3), R, rng.normal(size=3), rng.normal(size=3))
    err = tracking_errors(*meas, ref)
    mt = tuple(T(a) for a in meas)
    e = (T(err.x), T(err.Q), T(err.v), T(err.w), T(err.nu_r), T(err.dnu_r))
    return meas, mt, e


def _rival(name, params, **over):
    return CONTROLLERS[name].default_gains(params, **over)


@pytest.mark.parametrize("name,over", [
    ("euler_pid", {}), ("quaternion", {}), ("quaternion", {"shortest_path": True}),
    ("sliding_mode", {}), ("sliding_mode", {"switching": "tanh", "phi_pos": 0.01}), ("open_loop", {})])
def test_rival_demand_at_random_states(rng, rov, name, over):
    """Each law's demand, compiled, against its numpy ``demand`` (1e-12 of the wrench's size),
    at random states and states (references) on the edges; the PID with its integral inside,
    at and beyond the clamp, the quaternion law with both signs of its propagated state."""
    ctrl = _rival(name, rov, **over)
    G, P = pack_controller(ctrl), kernels.pack_params(rov)
    Rs = random_rotations_with_edges(rng, 40)
    for R in Rs:
        ref = random_reference(rng, Rs[rng.integers(len(Rs))])
        meas, mt, e = _law_inputs(rng, R, ref)
        xi = ctrl.initial_state(0.0, meas, ref)
        if name == "euler_pid":
            xi = rng.normal(size=6) * ctrl.integral_limit * 1.5  # inside, at and beyond the clamp
        elif name == "quaternion":
            xi = xi * rng.choice([-1.0, 1.0], size=2).repeat(4)  # either sign of both lifts
        xc = np.zeros(8)
        xc[:xi.size] = xi
        f, tq = ctrl.demand(0.0, meas, ref, xi)
        got = _rivals.controller_demand(G, xc, *e, *mt, ref_tuple(ref), P)
        scale = max(np.abs(f).max(), np.abs(tq).max())
        close(got[0], f, 1e-12, scale=scale)
        close(got[1], tq, 1e-12, scale=scale)


@pytest.mark.parametrize("name", ["euler_pid", "quaternion"])
def test_controller_state_rk4_equals_the_coupled_integration(rng, rov, name):
    """The controller state advanced on its own over a period equals the controller block
    of ``rkmk4_step`` on the whole augmented state (RK4 acts entrywise and the rate depends
    only on the held measurement and reference): the identity the loop relies on."""
    from auvtrack.integrators.lie_rk4 import rkmk4_step

    ctrl = _rival(name, rov)
    G = pack_controller(ctrl)
    n = ctrl.n_states
    for trial in range(20):
        R = random_rotations(1, rng)[0]
        ref = random_reference(rng, random_rotations(1, rng)[0])
        meas, mt, _ = _law_inputs(rng, R, ref)
        xi = ctrl.initial_state(0.0, meas, ref) if name == "quaternion" else \
            rng.normal(size=6) * ctrl.integral_limit * (1.0 if trial % 2 else 0.999)
        h, n_sub = 0.005, 2
        z = np.concatenate([rng.normal(size=9), xi])  # a plant-like block beside the controller's

        def field(t, RR, zz):
            return np.ones(3), np.concatenate([-zz[:9], ctrl.derivative(t, meas, ref, zz[9:])])

        Rz = np.eye(3)
        for j in range(n_sub):
            Rz, z = rkmk4_step(field, j * h, Rz, z, h)
        xc = np.zeros(8)
        xc[:n] = xi
        _rivals.advance_controller_state(G, xc, h, n_sub, *mt, ref_tuple(ref))
        close(xc[:n], z[9:], 1e-14)  # the same RK4 combination; the rates agree to rounding


@pytest.mark.parametrize("shaping", [None, LogShaping(0.7)])
def test_printed_forms_at_random_states(rng, rov, shaping):
    """Each printed form (and all three) through the packed law (negated K and log scale
    for ``morse_sign``, W := 2B for ``buoyancy``, nu_r0' for ``nu_r0_dot``) equals numpy's
    ``geometric_control(printed=...)`` to 1e-12."""
    kw = {} if shaping is None else {"shaping": shaping}
    gains = GeometricGains(K=[1.0, 1.5, 2.5], L_nu=[20.0, 25.0, 30.0], L_omega=2.0, N=10.0, **kw)
    P = kernels.pack_params(rov)
    for printed in [(p,) for p in PRINTED_FORMS] + [tuple(PRINTED_FORMS)]:
        ctrl = GeometricController(rov, gains, printed=printed)
        G = pack_controller(ctrl)
        assert controller_kind(ctrl) == 1 and np.array_equal(G[:BLOCK], kernels.pack_gains(gains))
        for R in random_rotations_with_edges(rng, 20):
            ref = random_reference(rng, random_rotations(1, rng)[0])
            meas, mt, e = _law_inputs(rng, R, ref)
            err = tracking_errors(*meas, ref)
            f, tq = geometric_control(err, R, meas[2], meas[3], ref, rov, gains, printed=ctrl.printed)
            got = _rivals.controller_demand(G, np.zeros(8), *e, *mt, ref_tuple(ref), P)
            scale = max(np.abs(f).max(), np.abs(tq).max())
            close(got[0], f, 1e-12, scale=scale)
            close(got[1], tq, 1e-12, scale=scale)


def test_packing_layout_and_rejections(rov):
    ctrl = GeometricController(rov, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    assert np.array_equal(pack_controller(ctrl), kernels.pack_gains(ctrl.gains))  # the corrected law: unchanged
    for i, name in enumerate(RIVALS):
        G = pack_controller(_rival(name, rov))
        assert G[BLOCK] == 2 + i and np.array_equal(G[:BLOCK], NEUTRAL_GAINS)
    pid = _rival("euler_pid", rov)
    G = pack_controller(pid)
    assert np.array_equal(G[BLOCK + 2:BLOCK + 11], pid.kp_pos.ravel()) and G[BLOCK + 62] == pid.cos_pitch_min

    class MyLaw(type(pid)):
        pass

    for other in (MyLaw(**{k: getattr(pid, k) for k in ("params", "kp_pos", "kd_pos", "ki_pos", "kp_att", "kd_att",
                                                        "ki_att")}), object()):
        with pytest.raises(NotCompiledError, match=f"controller {type(other).__name__} is not compiled"):
            pack_controller(other)
        sc = load_scenario(bundled_scenario_path("compare_current"))
        run = build_run(sc)
        ok, why = kernels.kernel_supports({"plant": run.plant, "controller": other, "trajectory": run.trajectory})
        assert not ok and type(other).__name__ in why and "EulerPIDController" in why


# -- closed loop: the comparison scenarios, compiled against simulate() ------------------------------

def compiled_and_reference(name, ctype):
    """``(compiled, reference, run)``: the scenario with ``[controller] type = ctype``."""
    sc = load_scenario(bundled_scenario_path(name))
    run = build_run(sc, controller_type=ctype)
    ok, why = kernels.kernel_supports(run)
    assert ok, why  # the AttitudeFlip reference of compare_flip/pitch90 is sampled at the control instants
    ref = run_scenario(sc, controller_type=ctype)
    got = kernels.run_scenario_compiled(sc, controller_type=ctype, fallback=False)
    return got, ref, run


#: The run that no implementation can reproduce to 1e-9: the Euler PID on compare_pitch90.
#: At t ~ 12.4 s the pitch passes within 0.3 deg of 90 deg, where roll and yaw are
#: extracted from two entries of R that are both ~0 and the 1/cos(pitch) guard multiplies
#: the attitude gains by up to 100; numpy's own run moves by 5e-3 (relative, ideal
#: actuation) when its demanded force moves by one ulp, and with the thrusters, which
#: saturate from 12.5 s on, by O(1) (peak attitude error 59 instead of 74 deg). The
#: contract there: every variable within 1e-9 at every sample before the one where the
#: reference's own one-ulp run departs by 1e-10, then within 10x that sensitivity.
CHAOTIC = {("compare_pitch90", "euler_pid")}


def sample_errors(a, b):
    """Per sample, the largest |a - b| / scale over every schema variable (as result_errors)."""
    from test_kernels import _scale

    from auvtrack.schema import RESULT_VARIABLES

    out = np.zeros(len(b.t))
    for k in RESULT_VARIABLES:
        d = np.abs(np.asarray(getattr(a, k), float) - np.asarray(getattr(b, k), float)).reshape(len(b.t), -1)
        out = np.maximum(out, np.where(np.isnan(d), 0.0, d).max(axis=1) / _scale(b, k))
    return out


@pytest.mark.parametrize("ctype", RIVALS)
@pytest.mark.parametrize("name", SCENARIOS)
def test_rival_on_the_comparison_scenarios_agrees_with_simulate(name, ctype):
    got, ref, run = compiled_and_reference(name, ctype)
    assert got.metadata["path"] == "compiled" and got.metadata["controller"] == ref.metadata["controller"]
    errs = result_errors(got, ref)  # NaN patterns equal: V, V_dot, dissipation, V_bar NaN in both
    assert np.isnan(got.V).all() and np.isnan(got.V_dot).all() and (got.dissipated == 0.0).all()
    bad = {k: e for k, e in errs.items() if e > LOOP_RTOL}
    if (name, ctype) not in CHAOTIC:
        assert not bad, bad
        assert got.summary().settling_time == ref.summary().settling_time
        return
    from test_kernels import _OneUlp

    sim = run.scenario.simulation
    pert = simulate(run.plant, run.controller, run.trajectory, run.initial, sim.duration, dt=sim.dt,
                    control_rate=sim.control_rate_hz, actuators=_OneUlp(run.actuators))
    own_t, got_t = sample_errors(pert, ref), sample_errors(got, ref)
    onset = int(np.argmax(own_t > 1e-10))
    assert 0.3 * len(ref.t) < onset  # chaotic, but only from the singularity on
    assert got_t[:onset].max() <= LOOP_RTOL, (ref.t[np.argmax(got_t > LOOP_RTOL)], ref.t[onset])
    own = result_errors(pert, ref)
    assert own["R_nb"] > 0.1  # why the case is exempt: numpy's own result moves by O(1)
    worse = {k: (e, own[k]) for k, e in errs.items() if e > 10 * own[k]}
    assert not worse, worse
    assert got.summary().converged and ref.summary().converged


@pytest.mark.parametrize("printed", [("buoyancy",), ("morse_sign",), ("nu_r0_dot",), tuple(PRINTED_FORMS)])
def test_printed_variants_agree_with_simulate(rov, printed):
    """The printed forms on the loop (helix with attitude, ideal actuation: the printed
    buoyancy leaves a 2(W-B) force error, the flipped Morse term drives Q away from I)."""
    sc = load_scenario(bundled_scenario_path("helix"))
    run = build_run(sc, ideal_actuation=True)
    ctrl = GeometricController(run.controller.params, run.controller.gains, printed=printed)
    assert kernels.kernel_supports(dict(plant=run.plant, controller=ctrl, trajectory=run.trajectory)) == (True, "")
    args = (run.plant, ctrl, run.trajectory, run.initial, 20.0)
    ref = simulate(*args)
    got = kernels.simulate_compiled(*args)
    errs = result_errors(got, ref)
    assert max(errs.values()) <= LOOP_RTOL, errs
    assert np.isfinite(got.V).all()  # the printed law keeps its V (12) recorded


def _projection_fixed_point(R):
    """A rotation that ``VehicleState.make`` (which re-projects onto SO(3), as
    simulate_compiled does with its initial state) leaves bit for bit unchanged, or None:
    the batch takes its packed states as they are."""
    for _ in range(10):
        R2 = VehicleState.make(R_nb=R).R_nb
        if np.array_equal(R2, R):
            return R
        R = R2
    return None


@pytest.mark.parametrize("ctype", ["quaternion", "euler_pid"])
def test_rival_batch_equals_single(rng, ctype):
    """run_compiled_batch of a law with a state (the quaternions lifted from each vehicle's
    own initial attitude; the PID integral) equals single runs bit for bit."""
    sc = load_scenario(bundled_scenario_path("compare_current"))
    run = build_run(sc, controller_type=ctype)
    ini = run.initial
    states = [ini]
    while len(states) < 4:
        R = _projection_fixed_point(exp_so3(rng.normal(size=3) * 1.2) @ ini.R_nb)
        if R is not None:
            states.append(VehicleState(ini.p_n + rng.normal(size=3), R, ini.nu_b + 0.1 * rng.normal(size=3),
                                       ini.omega_b + 0.1 * rng.normal(size=3)))
    X0 = np.stack([kernels.pack_state(st) for st in states])
    kw = dict(actuators=run.actuators, current=run.current)
    d = 4
    batch = kernels.run_compiled_batch(run.plant, run.controller, run.trajectory, X0, 10.0, decimate=d, **kw)
    for i, st in enumerate(states):
        single = kernels.simulate_compiled(run.plant, run.controller, run.trajectory, st, 10.0, **kw)
        rec = batch.records[i]
        assert_batch_rows_equal(rec, single, d, ("p_n", "R_nb", "nu_b", "omega_b", "force_demand_b",
                                                 "torque_demand_b", "dissipated"))
        assert np.isnan(batch.summaries[i, kernels.SUMMARY_FIELDS.index("V_final")])
    assert np.isfinite(batch.final_position_error).all()


# -- auvtrack compare on the compiled loop ------------------------------------------------------

def _short(name, duration, seconds, continuous=False):
    from auvtrack.sim.scenario import parse_scenario

    text = bundled_scenario_path(name).read_text()
    assert text.count(f"duration = {duration}") == 1
    if continuous:
        assert text.count("control_rate_hz = 100.0") == 1
        text = text.replace("control_rate_hz = 100.0", 'control_rate_hz = "continuous"')
    text = text.replace("t_start = 5.0", f"t_start = {min(5.0, float(seconds) / 2)}")  # the flip within the run
    if float(seconds) < 15.0:  # and turning within it (a flip that turns < 1 % in the run is refused)
        text = text.replace("duration = 15.0", f"duration = {float(seconds) / 2}")
    return parse_scenario(text.replace(f"duration = {duration}", f"duration = {seconds}"))


def test_compare_runs_compiled_and_records_the_path():
    from auvtrack.sim.compare import compare_controllers

    sc = _short("compare_current", "60.0", "5.0")
    names = ["geometric", *RIVALS]
    cmp_ = compare_controllers(sc, names)
    ref = compare_controllers(sc, names, engine="reference")
    assert [r.path for r in cmp_.rows] == ["compiled"] * 5 and [r.path for r in ref.rows] == ["reference"] * 5
    assert cmp_.to_csv().splitlines()[1].endswith(",compiled") and "path" in cmp_.table().splitlines()[0]
    for name in RIVALS:  # the geometric law saturates here: test_kernels.SENSITIVE
        errs = result_errors(cmp_.results[name], ref.results[name])
        assert max(errs.values()) <= LOOP_RTOL, (name, errs)


def test_compare_falls_back_and_says_why():
    """A scenario the loop does not compile runs on the reference path, and the table says why."""
    from auvtrack.errors import ConfigError
    from auvtrack.sim.compare import compare_controllers, run_with_engine

    sc = _short("compare_flip", "40.0", "2.0", continuous=True)  # every bundled scenario compiles; this does not
    ok, why = kernels.kernel_supports(build_run(sc, controller_type="open_loop"))
    assert not ok and "continuous control" in why
    cmp_ = compare_controllers(sc, ["open_loop", "quaternion"])
    assert [r.path for r in cmp_.rows] == ["reference"] * 2
    assert f"not compiled (open_loop, quaternion): {why}" in cmp_.table()
    assert cmp_.results["quaternion"].metadata["kernel_unsupported"] == why
    with pytest.raises(NotCompiledError, match="continuous control"):
        run_with_engine(sc, controller_type="open_loop", engine="compiled")
    with pytest.raises(ConfigError, match="engine: expected 'auto', 'reference' or 'compiled', got 'fast'"):
        run_with_engine(sc, engine="fast")
