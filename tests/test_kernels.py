"""The compiled kernels (auvtrack.kernels) against their numpy references.

Each kernel is compared with the readable implementation at random inputs (to ~1e-12
relative), the closed loop with :func:`auvtrack.sim.simulate` on the default BlueROV2
helix scenario over the whole 60 s run (1e-9 relative), and the batched driver with
the single run (bit for bit). Skipped only when numba cannot be imported.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("numba")

from auvtrack import GeometricController, GeometricGains, LogShaping, VehicleState, kernels, simulate  # noqa: E402
from auvtrack.errors import ConfigError, NotCompiledError  # noqa: E402
from auvtrack.control.errors import tracking_errors  # noqa: E402
from auvtrack.control.geometric import geometric_control  # noqa: E402
from auvtrack.control.lyapunov import dissipation_rate, lyapunov_function  # noqa: E402
from auvtrack.disturbances import ConstantCurrent  # noqa: E402
from auvtrack.geometry import dexp_inv_so3, euler_zyx_to_matrix, exp_so3, random_rotations, rotation_angle  # noqa: E402
from auvtrack.integrators.lie_rk4 import rkmk4_step  # noqa: E402
from auvtrack.models import load_vehicle  # noqa: E402
from auvtrack.models.plant import body_accelerations  # noqa: E402
from auvtrack.trajectories import ConstantTwist, StationKeeping, figure_eight, helix_with_attitude  # noqa: E402
from auvtrack.trajectories.base import ReferenceSample, Trajectory  # noqa: E402
from auvtrack.trajectories.curves import CurveTrajectory, Helix, Sinusoid  # noqa: E402

RTOL = 1e-12
LOOP_RTOL = 1e-9


def T(a):
    """numpy array -> flat tuple of Python floats (the kernels' vector/matrix type)."""
    return tuple(float(v) for v in np.ravel(a))


def close(a, b, rtol=RTOL, scale=None):
    """``|a - b| <= rtol * max(|b|, scale)`` entrywise over the whole array."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.ndim == 1 and b.ndim == 2:  # a kernel's row-major 9-tuple against a 3x3 matrix
        a = a.reshape(b.shape)
    assert a.shape == b.shape, (a.shape, b.shape)
    s = max(float(np.abs(b).max()), 1e-300 if scale is None else scale)
    err = float(np.abs(a - b).max()) / s
    assert err <= rtol, f"relative error {err:.3g} > {rtol:g}"
    return err


def ref_tuple(s: ReferenceSample):
    return (T(s.p_n), T(s.R_nr), T(s.nu_r0), T(s.omega_r), T(s.dnu_r0), T(s.domega_r))


@pytest.fixture(scope="module")
def helix_run():
    """The bundled helix_default scenario, built from the public API."""
    veh = load_vehicle("bluerov2_heavy")
    ctrl = GeometricController(veh, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    traj = helix_with_attitude(radius=3.0, speed=0.4, climb_rate=0.05, roll_amplitude=math.radians(12.0),
                               pitch_amplitude=math.radians(10.0), roll_frequency=0.02, pitch_frequency=0.03,
                               center=(0.0, 0.0), z0=2.0)
    r0 = traj.sample(0.0)
    x = np.array([2.0, -1.5, 1.5])
    Q = euler_zyx_to_matrix(np.radians([40.0, -30.0, 150.0]))
    nu_r = r0.nu_r0 + np.cross(r0.omega_r, x)  # initial state given as the tracking error
    init = VehicleState.make(r0.p_n + r0.R_nr @ x, r0.R_nr @ Q, np.array([-0.3, 0.0, 0.0]) + Q.T @ nu_r,
                             np.radians([0.0, 0.0, 10.0]) + Q.T @ r0.omega_r)
    return veh, ctrl, traj, init


def random_state(rng, scale=1.0):
    return (rng.normal(size=3) * 3 * scale, random_rotations(1, rng)[0], rng.normal(size=3) * scale,
            rng.normal(size=3) * scale)


# -- availability and laziness ------------------------------------------------------------

def test_available_is_truthy_with_a_reason():
    ok = kernels.available()
    assert ok and ok == True and "numba" in ok.reason  # noqa: E712


def test_package_does_not_import_numba_elsewhere():
    import subprocess
    import sys

    code = ("import sys, auvtrack, auvtrack.sim, auvtrack.kernels, auvtrack.kernels.packing; "
            "from auvtrack.kernels import pack_params; print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_numba_loads_without_the_scipy_linalg_package():
    """kernels.available() imports numba's numpy support with scipy.linalg.cython_blas
    loaded alone (blas.prepare_numba): the scipy.linalg package is not imported, and a later
    import of it still works and holds the same extension module the kernels call."""
    import subprocess
    import sys

    code = ("import sys; from auvtrack import kernels; assert kernels.available(); "
            "print('scipy.linalg' in sys.modules, 'numba.np.arraymath' in sys.modules); "
            "from auvtrack.kernels.blas import _cython_blas, dgemv_function; m = _cython_blas(); dgemv_function(); "
            "import scipy.linalg, numpy as np; "
            "print(scipy.linalg.cython_blas is m, float(scipy.linalg.solve(np.eye(2) * 2.0, np.ones(2))[0]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True", "True", "0.5"], out.stdout + out.stderr


def test_blas_dgemv_is_numpys_product(rng):
    """The ctypes dgemv the allocation calls gives numpy's ``A @ x`` bit for bit for the
    allocation's shapes ((n, 6) and (n, n), 8 thrusters)."""
    from numba import njit

    from auvtrack.kernels._loop import _gemv
    from auvtrack.kernels.blas import gemv_args

    @njit
    def product(act, square, A, x, y):
        _gemv(act, square, A, x, y)

    n = 8
    act = (None,) * 13 + gemv_args(n)
    for _ in range(200):
        for square, k in ((False, 6), (True, n)):
            A = rng.normal(size=(n, k)) * 10.0 ** rng.uniform(-3, 3)
            x, y = rng.normal(size=k), np.zeros(n)
            product(act, square, A, x, y)
            np.testing.assert_array_equal(y, A @ x)


def test_missing_numba_reports_a_reason(monkeypatch):
    import builtins
    import importlib

    real_import = builtins.__import__

    def fake_import(name, *args, **kwargs):
        if name == "numba" or name.startswith("numba."):
            raise ImportError("No module named 'numba'")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", fake_import)
    fresh = importlib.import_module("auvtrack.kernels")
    monkeypatch.setattr(fresh, "_AVAILABLE", None)
    ok = fresh.available()
    assert not ok and ok == False and "numba cannot be imported" in ok.reason  # noqa: E712
    monkeypatch.setattr(fresh, "_AVAILABLE", None)  # re-probe later with the real import


# -- SO(3) --------------------------------------------------------------------------------

@pytest.mark.parametrize("scale", [1e-5, 1e-3, 0.01, 0.5, 2.0, 3.1])
def test_exp_and_dexp_inv(rng, scale):
    for _ in range(50):
        w = rng.normal(size=3)
        w *= scale / np.linalg.norm(w)
        z = rng.normal(size=3)
        close(np.reshape(kernels.exp_so3(T(w)), (3, 3)), exp_so3(w), 1e-15, scale=1.0)
        close(kernels.dexp_inv_so3(T(w), T(z)), dexp_inv_so3(w, z), 1e-14)
        close(kernels.dexp_inv_so3(T(-w), T(z)), dexp_inv_so3(-w, z), 1e-14)


def test_rotation_angle(rng):
    Rs = random_rotations(200, rng)
    ang = [kernels.rotation_angle(T(R)) for R in Rs]
    close(ang, rotation_angle(Rs), 1e-13, scale=1.0)
    for a in (1e-9, 1e-4, math.pi - 1e-7):
        R = exp_so3(np.array([0.3, -0.4, 0.5]) / np.sqrt(0.5) * a)
        assert abs(kernels.rotation_angle(T(R)) - a) <= 1e-14 * max(a, 1e-3)


# -- references ---------------------------------------------------------------------------

REFERENCES = {
    "station": StationKeeping(p_n=[1.0, -2.0, 5.0], R_nr=euler_zyx_to_matrix([0.1, -0.2, 2.0])),
    "line": ConstantTwist.line([0.0, 1.0, 2.0], euler_zyx_to_matrix([0.0, 0.1, 0.5]), 0.7),
    "helix_twist": ConstantTwist.helix([0.0, 0.0, 5.0], 3.0, 0.5, 0.05),
    "screw": ConstantTwist([1.0, 2.0, 3.0], euler_zyx_to_matrix([0.3, 0.2, -1.0]), [0.4, -0.1, 0.2],
                           [0.05, -0.1, 0.2]),
    "helix_with_attitude": helix_with_attitude(),
    "helix_ccw_offset": helix_with_attitude(radius=2.0, speed=0.3, clockwise=False, yaw_offset=math.pi),
    "figure_eight": figure_eight(),
    "prescribed_yaw": CurveTrajectory(Helix(2.0, 0.2, 0.1, center=[1.0, 2.0], z0=3.0, phase=0.3),
                                      roll=Sinusoid(0.1, 0.05, 0.2, 0.01, 0.0), pitch=Sinusoid(0.2, 0.03),
                                      yaw=Sinusoid(0.3, 0.02, 0.0, 1.0, 0.05)),
}


@pytest.mark.parametrize("name", sorted(REFERENCES))
def test_reference_families(name):
    traj = REFERENCES[name]
    A = kernels.pack_reference(traj)
    for t in np.concatenate([[0.0, 1e-3, 0.01], np.linspace(0.0, 300.0, 37)]):
        got = kernels.reference(float(t), A)
        want = ref_tuple(traj.sample(float(t)))
        for g, w in zip(got, want):
            close(g, w, 1e-12, scale=1.0)


def test_pack_rejects_uncompiled_parts():
    from auvtrack.trajectories import AttitudeFlip

    with pytest.raises(NotCompiledError):
        kernels.pack_reference(AttitudeFlip(np.zeros(3), np.eye(3), np.array([1.0, 0, 0]), 5.0))
    with pytest.raises(NotCompiledError):
        kernels.pack_current(lambda t, p, dp: (np.zeros(3), np.zeros(3)))


# -- errors, plant, law, V ------------------------------------------------------------------

def nondiagonal_vehicle():
    """The anisotropic body with full (non-diagonal) inertia and added mass: the general path."""
    veh = load_vehicle("anisotropic_test_body")
    return veh.replace(inertia_cg=np.array([[1.5, 0.2, -0.1], [0.2, 3.0, 0.3], [-0.1, 0.3, 4.0]]),
                       added_mass=np.array([[10.0, 2.0, 1.0], [2.0, 50.0, -3.0], [1.0, -3.0, 90.0]]),
                       added_inertia=np.array([[0.5, 0.1, 0.0], [0.1, 0.7, 0.05], [0.0, 0.05, 0.9]]))


@pytest.mark.parametrize("vehicle", ["bluerov2_heavy", "anisotropic_test_body", "odin_sphere", "nondiagonal"])
def test_plant_accelerations(rng, vehicle):
    veh = nondiagonal_vehicle() if vehicle == "nondiagonal" else load_vehicle(vehicle)
    P = kernels.pack_params(veh)
    for k in range(100):
        p, R, nu, om = random_state(rng)
        f, tq = rng.normal(size=3) * 50, rng.normal(size=3) * 5
        want = body_accelerations(R, nu, om, f, tq, veh)
        got = kernels.body_accelerations(T(R), T(nu), T(om), T(f), T(tq), P, False, T(np.zeros(3)))
        for g, w in zip(got, want):
            close(g, w)
        vc = rng.normal(size=3) * 0.5
        want = body_accelerations(R, nu, om, f, tq, veh, vc, np.zeros(3))  # ConstantCurrent: a_c = 0
        got = kernels.body_accelerations(T(R), T(nu), T(om), T(f), T(tq), P, True, T(vc))
        for g, w in zip(got, want):
            close(g, w)


@pytest.mark.parametrize("vehicle", ["bluerov2_heavy", "anisotropic_test_body", "odin_sphere", "nondiagonal"])
def test_diagonal_model_path_is_the_dense_product(rng, vehicle):
    """pack_params flags a model whose M, J, M^-1, J^-1, M_A are all diagonal; the kernels
    then skip the zero products, which gives the dense product's numbers exactly."""
    from auvtrack.kernels.packing import P_DIAGONAL

    veh = nondiagonal_vehicle() if vehicle == "nondiagonal" else load_vehicle(vehicle)
    P = kernels.pack_params(veh)
    diagonal = all(np.count_nonzero(A - np.diag(np.diag(A))) == 0
                   for A in (veh.M, veh.J, veh.M_inv, veh.J_inv, veh.added_mass))
    assert P[P_DIAGONAL] == (1.0 if diagonal else 0.0)
    assert diagonal == (vehicle != "nondiagonal")
    dense = P.copy()
    dense[P_DIAGONAL] = 0.0
    for _ in range(50):
        p, R, nu, om = random_state(rng)
        f, tq, vc = rng.normal(size=3) * 50, rng.normal(size=3) * 5, rng.normal(size=3) * 0.5
        for cur in (False, True):
            a = kernels.body_accelerations(T(R), T(nu), T(om), T(f), T(tq), P, cur, T(vc))
            b = kernels.body_accelerations(T(R), T(nu), T(om), T(f), T(tq), dense, cur, T(vc))
            np.testing.assert_array_equal(np.array(a), np.array(b))


@pytest.mark.parametrize("shaping", [None, LogShaping(0.7)])
def test_errors_law_lyapunov(rng, shaping):
    veh = nondiagonal_vehicle() if shaping is None else load_vehicle("anisotropic_test_body")
    kw = {} if shaping is None else {"shaping": shaping}
    L_nu = np.array([[30.0, 2.0, 0.0], [2.0, 25.0, 1.0], [0.0, 1.0, 20.0]])  # non-diagonal SPD gains too
    gains = GeometricGains(K=[1.0, 2.5, 1.7], L_nu=L_nu, L_omega=[1.5, 2.0, 2.5], N=np.diag([10.0, 12.0, 9.0]),
                           **kw)
    P, G = kernels.pack_params(veh), kernels.pack_gains(gains)
    trajs = [REFERENCES["helix_with_attitude"], REFERENCES["screw"], REFERENCES["figure_eight"]]
    for k in range(60):
        ref = trajs[k % 3].sample(float(rng.uniform(0, 100)))
        p, R, nu, om = random_state(rng)
        p = ref.p_n + p
        e = tracking_errors(p, R, nu, om, ref)
        ek = kernels.tracking_errors(T(p), T(R), T(nu), T(om), ref_tuple(ref))
        for g, w in zip(ek, (e.x, e.Q, e.v, e.w, e.nu_r, e.dnu_r)):
            close(g, w)
        want = geometric_control(e, R, nu, om, ref, veh, gains)
        got = kernels.geometric_control(*ek, T(R), T(nu), T(om), ref_tuple(ref), P, G)
        for g, w in zip(got, want):
            close(g, w)
        x, Q, v, w = ek[:4]
        close(kernels.lyapunov_function(x, Q, v, w, P, G), lyapunov_function(e, veh.M, veh.J, gains))
        close(kernels.dissipation_rate(v, w, G), dissipation_rate(e, gains))


# -- one RKMK4 step --------------------------------------------------------------------------

@pytest.mark.parametrize("h", [0.001, 0.005, 0.01, 0.1])
@pytest.mark.parametrize("vehicle", ["bluerov2_heavy", "nondiagonal"])
def test_rkmk4_step(rng, h, vehicle):
    veh = nondiagonal_vehicle() if vehicle == "nondiagonal" else load_vehicle(vehicle)
    P = kernels.pack_params(veh)
    for k in range(40):
        p, R, nu, om = random_state(rng, scale=2.0)
        f, tq = rng.normal(size=3) * 50, rng.normal(size=3) * 5
        vc = rng.normal(size=3) * 0.3 if k % 2 else None

        def field(t, RR, zz):
            a_c = None if vc is None else np.zeros(3)
            dnu, dom = body_accelerations(RR, zz[3:6], zz[6:9], f, tq, veh, vc, a_c)
            return zz[6:9], np.concatenate([RR @ zz[3:6], dnu, dom, [0.0]])

        R1, z1 = rkmk4_step(field, 0.0, R, np.concatenate([p, nu, om, [0.0]]), h)
        got = kernels.rkmk4_step_zoh(T(R), T(p), T(nu), T(om), h, T(f), T(tq), P, vc is not None,
                                     T(np.zeros(3) if vc is None else vc))
        for g, w in zip(got, (R1, z1[0:3], z1[3:6], z1[6:9])):
            close(g, w, scale=1.0)


# -- the closed loop against simulate() -------------------------------------------------------

FIELDS = ("p_n", "R_nb", "nu_b", "omega_b", "x", "v", "w", "force_b", "torque_b", "V", "dissipation",
          "dissipated", "attitude_error")


def compare_runs(res, run, rtol=LOOP_RTOL):
    """Every recorded field, every sample, relative to the field's largest magnitude."""
    assert run.status == res.status
    np.testing.assert_array_equal(run.t, res.t)
    errs = {}
    for k in FIELDS:
        a, b = getattr(run, k), getattr(res, k)
        assert a.shape == b.shape, k
        errs[k] = close(a, b, rtol)
    np.testing.assert_allclose(run.position_error, np.linalg.norm(res.x, axis=1), rtol=0, atol=1e-12)
    return errs


def test_closed_loop_helix_default(helix_run):
    veh, ctrl, traj, init = helix_run
    res = simulate(veh, ctrl, traj, init, 60.0, dt=0.005, control_rate=100.0)
    run = kernels.run_zoh(veh, ctrl, traj, init, 60.0, dt=0.005, control_rate=100.0)
    compare_runs(res, run)  # measured ~1e-14 relative (docs/kernels.md); the contract is LOOP_RTOL
    s, sk = res.summary(), run.summary_dict()
    assert sk["settling_time"] == s.settling_time
    assert abs(sk["final_position_error"] - s.final_position_error) <= 1e-12
    assert abs(math.degrees(sk["final_attitude_error"]) - s.final_attitude_error_deg) <= 1e-9
    assert sk["V_initial"] == pytest.approx(s.V_initial, rel=1e-13)
    assert abs(sk["peak_position_error"] - s.peak_position_error) <= 1e-12


@pytest.mark.parametrize("case", ["log_dt10_record", "station_mismatch", "twist_current", "figure_eight"])
def test_closed_loop_variants(helix_run, case):
    veh, ctrl, traj, init = helix_run
    kw = dict(dt=0.005, control_rate=100.0)
    current = None
    if case == "log_dt10_record":
        ctrl = GeometricController(veh, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0,
                                                       shaping=LogShaping(0.5)))
        kw = dict(dt=0.01, control_rate=50.0, record_dt=0.1)
    elif case == "station_mismatch":
        traj = StationKeeping(p_n=[1.0, 2.0, 3.0], R_nr=euler_zyx_to_matrix([0.0, 0.0, 1.0]))
        model = veh.replace(mass=veh.mass * 1.1, linear_damping=veh.linear_damping * 0.8)
        ctrl = GeometricController(model, ctrl.gains)
    elif case == "twist_current":
        traj = REFERENCES["helix_twist"]
        current = ConstantCurrent([0.2, -0.1, 0.05])
    elif case == "figure_eight":
        traj = REFERENCES["figure_eight"]
    res = simulate(veh, ctrl, traj, init, 20.0, current=current, **kw)
    run = kernels.run_zoh(veh, ctrl, traj, init, 20.0, current=current, **kw)
    compare_runs(res, run)


def test_divergence_is_reported(helix_run):
    veh, ctrl, traj, init = helix_run
    stiff = GeometricController(veh, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=3000.0, L_omega=150.0, N=15.0))
    run = kernels.run_zoh(veh, stiff, traj, init, 5.0, dt=0.05, control_rate=20.0)
    res = simulate(veh, stiff, traj, init, 5.0, dt=0.05, control_rate=20.0, check_steps=False)
    assert run.status == res.status == "diverged"
    assert len(run.t) == len(res.t)
    assert math.isnan(run.summary_dict()["settling_time"])


def test_run_zoh_is_the_full_loop_with_ideal_actuation(helix_run):
    """run_zoh is a view of the full loop (ideal actuation): its columns are
    simulate_compiled's variables sample for sample, bit for bit."""
    veh, ctrl, traj, init = helix_run
    # both validate and re-project the initial state as VehicleState.make does
    run = kernels.run_zoh(veh, ctrl, traj, init, 10.0, dt=0.005, control_rate=100.0, record_dt=0.05)
    res = kernels.simulate_compiled(veh, ctrl, traj, init, 10.0, dt=0.005, control_rate=100.0, record_dt=0.05)
    np.testing.assert_array_equal(run.t, res.t)
    for k in ("p_n", "R_nb", "nu_b", "omega_b", "x", "v", "w", "force_b", "torque_b", "V", "dissipation",
              "dissipated"):
        np.testing.assert_array_equal(getattr(run, k), getattr(res, k), err_msg=k)
    close(run.attitude_error, res.attitude_error, 1e-13, scale=1.0)
    assert run.summary_dict()["settling_time"] == res.summary().settling_time


# -- batched == single ------------------------------------------------------------------------

def test_batch_equals_single_sample_for_sample(helix_run, rng):
    veh, ctrl, traj, init = helix_run
    X0 = np.stack([kernels.pack_state(random_state(rng, 0.5)) for _ in range(6)]
                  + [kernels.pack_state(init)])
    X0[:, 0:3] += traj.sample(0.0).p_n
    d = 7
    batch = kernels.run_zoh_batch(veh, ctrl, traj, X0, 20.0, dt=0.005, decimate=d)
    summ_only = kernels.run_zoh_batch(veh, ctrl, traj, X0, 20.0, dt=0.005)
    assert summ_only.records is None
    n_rec = kernels.SUMMARY_FIELDS.index("n_records")  # rows stored: the only field that depends on decimate
    np.testing.assert_array_equal(np.delete(summ_only.summaries, n_rec, 1), np.delete(batch.summaries, n_rec, 1))
    assert (batch.n_records == 20.0 / 0.01 // d + 1).all() and (summ_only.n_records == 0).all()
    for i in range(len(X0)):
        p, R = X0[i, 0:3], X0[i, 3:12].reshape(3, 3)
        single = kernels.run_zoh(veh, ctrl, traj, VehicleState(p, R, X0[i, 12:15], X0[i, 15:18]), 20.0, dt=0.005)
        np.testing.assert_array_equal(batch.records[i], single.records[::d])
        np.testing.assert_array_equal(np.delete(batch.summaries[i], n_rec), np.delete(single.summary, n_rec))
    assert np.isfinite(batch.final_position_error).all()


# -- the full loop: thrusters, observer, disturbances, noise (simulate_compiled) ------------

from auvtrack.actuators import thrusters_from_vehicle  # noqa: E402
from auvtrack.disturbances import ConstantWorldForce, ConstantWrench  # noqa: E402
from auvtrack.schema import RESULT_VARIABLES  # noqa: E402
from auvtrack.sim.scenario import (build_run, bundled_scenario_path, bundled_scenarios, load_scenario,  # noqa: E402
                                   run_scenario)

#: bundled scenarios whose reference has no analytic kernel: sampled at the control instants
SAMPLED_REFERENCE = {"compare_flip", "compare_pitch90", "flip", "csv_track", "thrust_schedule", "survey"}

#: Scenarios whose thrusters saturate in the ill-conditioned case of the saturating
#: allocation: with more free thrusters than wrench components the box QP is regularised
#: only by eps = 1e-10 ||W B||^2 along the null space of B, so a one-ulp change of the
#: demand moves the thrusts by ~1e-7 relative in numpy itself (and through the thrust lag
#: the state by up to ~3e-9). There the contract is: within 10x the reference's own
#: one-ulp sensitivity (measured in the test), and 1e-9 where that is below 1e-10.
SENSITIVE = {"compare_current", "gauss_markov_mismatch", "helix_default", "large_error_flip", "odin_station"}

#: rounding scale of derived variables that can be ~0: the terms they are computed from
COMPANIONS = {"phi_u": ("force_b", "force_demand_b"), "tau_u": ("torque_b", "torque_demand_b"),
              "phi_comp": ("force_b",), "tau_comp": ("torque_b",), "V_dot": ("dissipation",)}


def _scale(res, name):
    vals = [np.asarray(getattr(res, k), float) for k in (name,) + COMPANIONS.get(name, ())]
    return max([float(np.nanmax(np.abs(v))) for v in vals if v.size and np.isfinite(v).any()] + [1e-300])


def result_errors(got, ref):
    """Largest |got - ref| / scale of every schema variable over every sample (NaN patterns equal)."""
    assert got.status == ref.status and got.message == ref.message
    np.testing.assert_array_equal(got.t, ref.t)
    errs = {}
    for k in RESULT_VARIABLES:
        a, b = np.asarray(getattr(got, k), float), np.asarray(getattr(ref, k), float)
        assert a.shape == b.shape, k
        np.testing.assert_array_equal(np.isnan(a), np.isnan(b), err_msg=k)
        m = ~np.isnan(b)
        errs[k] = float(np.abs(a[m] - b[m]).max()) / _scale(ref, k) if m.any() else 0.0
    return errs


def assert_batch_rows_equal(rec, single, d, keys):
    """The batch's records ``rec`` of one vehicle (every ``d``-th sample) equal the single
    run ``single`` bit for bit in the variables ``keys`` and the thrusts."""
    cols = kernels.FULL_COLUMNS
    for k in keys:
        s, w = cols[k]
        np.testing.assert_array_equal(rec[:, s:s + w].reshape(getattr(single, k)[::d].shape),
                                      getattr(single, k)[::d], err_msg=k)
    np.testing.assert_array_equal(rec[:, kernels.FULL_FIXED:], single.thrust[::d])


class _OneUlp:
    """The reference's own sensitivity: the same thrusters, the demanded force one ulp up."""

    def __init__(self, actuators):
        self._a = actuators

    def __getattr__(self, name):
        return getattr(self._a, name)

    def command(self, force_b, torque_b):
        return self._a.command(np.nextafter(force_b, np.inf), torque_b)


def test_bundled_scenarios_listed():
    names = set(bundled_scenarios())
    assert SENSITIVE <= names and SAMPLED_REFERENCE <= names


@pytest.mark.parametrize("name", bundled_scenarios())
def test_bundled_scenario_agrees_with_simulate(name):
    sc = load_scenario(bundled_scenario_path(name))
    run = build_run(sc)
    ok, why = kernels.kernel_supports(run)
    assert ok, why  # every bundled scenario runs compiled
    ref = run_scenario(sc)
    got = kernels.run_scenario_compiled(sc, fallback=False)
    assert got.metadata["path"] == "compiled" and got.metadata["run_wall_time_s"] > 0
    assert set(ref.metadata) <= set(got.metadata)
    assert got.thrusters["names"] == ref.thrusters["names"]
    if name in SAMPLED_REFERENCE:  # the table holds trajectory.sample(k T) itself: the same numbers
        for k in ("ref_p_n", "ref_R_nr", "ref_nu_r0", "ref_omega_r"):
            np.testing.assert_array_equal(getattr(got, k), getattr(ref, k), err_msg=k)
    errs = result_errors(got, ref)
    bad = {k: e for k, e in errs.items() if e > LOOP_RTOL}
    if not bad:
        return
    assert name in SENSITIVE, bad
    sim = sc.simulation
    pert = simulate(run.plant, run.controller, run.trajectory, run.initial, sim.duration, dt=sim.dt,
                    control_rate=sim.control_rate_hz, current=run.current, disturbance=run.disturbance,
                    compensator=run.compensator, noise=run.noise, actuators=_OneUlp(run.actuators))
    assert_within_own_sensitivity(got, ref, pert)


# -- sampled references ------------------------------------------------------------------------

class _Logged(Trajectory):
    """A user-defined Trajectory (not packable): delegates to ``inner`` and logs the times asked."""

    kind = "logged"

    def __init__(self, inner):
        self.inner, self.times = inner, []

    def sample(self, t):
        self.times.append(t)
        return self.inner.sample(t)


def test_zoh_loop_reads_the_reference_only_at_control_instants():
    """simulate() in sampled mode asks for the reference at t = k T only (the controller holds
    it over the period; records are control instants), which is what makes a table exact."""
    sc = load_scenario(bundled_scenario_path("flip"))
    run = build_run(sc)
    traj = _Logged(run.trajectory)
    period = 1.0 / 100.0
    simulate(run.plant, run.controller, traj, run.initial, 2.0, dt=0.005, control_rate=100.0, record_dt=0.05)
    instants = {k * period for k in range(201)}
    assert set(traj.times) <= instants and len(set(traj.times)) == 201


def test_user_trajectory_runs_on_a_sampled_table():
    """A Trajectory the loop has no kernel for runs from its samples; wrapping the analytic
    helix that way gives the analytic kernel's run to 1e-12 (the kernel's reference agrees
    with sample() to ~1e-14) and the reference path's numbers to the loop contract."""
    sc = load_scenario(bundled_scenario_path("helix"))
    run = build_run(sc)
    wrapped = _Logged(run.trajectory)
    assert kernels.kernel_supports({**_components(run), "trajectory": wrapped}) == (True, "")
    kw = dict(actuators=run.actuators, current=run.current, compensator=run.compensator)
    args = (run.plant, run.controller)
    table = kernels.simulate_compiled(*args, wrapped, run.initial, 10.0, **kw)
    assert sorted(set(wrapped.times)) == [k * 0.01 for k in range(1001)]
    analytic = kernels.simulate_compiled(*args, run.trajectory, run.initial, 10.0, **kw)
    ref = simulate(*args, wrapped, run.initial, 10.0, **kw)
    for k in ("ref_p_n", "ref_R_nr", "ref_nu_r0", "ref_omega_r"):
        np.testing.assert_array_equal(getattr(table, k), getattr(ref, k), err_msg=k)
    assert max(result_errors(table, analytic).values()) <= 1e-12
    assert max(result_errors(table, ref).values()) <= LOOP_RTOL


def test_not_a_trajectory_is_not_compiled():
    ok, why = kernels.kernel_supports({"controller": build_run(load_scenario(bundled_scenario_path("line"))).controller,
                                       "trajectory": object()})
    assert not ok and "trajectory object is not compiled" in why


def _components(run):
    return {k: getattr(run, k) for k in ("plant", "controller", "trajectory", "initial", "actuators", "current",
                                          "disturbance", "compensator", "noise")}


# -- thrusters ---------------------------------------------------------------------------------

@pytest.mark.parametrize("torque_weight", [1.0, 10.0])
def test_saturating_allocation_bit_for_bit(rng, torque_weight):
    veh = load_vehicle("bluerov2_heavy")
    act = thrusters_from_vehicle(veh, torque_weight=torque_weight)
    A = kernels.pack_actuators(act)
    n = int(A[0][1])
    u, w6, work = np.zeros(n), np.zeros(6), np.zeros((6, n))
    n_sat = 0
    for _ in range(500):
        w = rng.normal(size=6) * np.array([60, 60, 60, 8, 8, 8]) * rng.uniform(0.1, 3.0)
        want, it = act.allocator.solve(w)
        got_it = kernels.thruster_command(T(w[:3]), T(w[3:]), A, u, w6, work)
        assert got_it == it
        np.testing.assert_array_equal(u, want)  # same algorithm, same BLAS products: identical thrusts
        n_sat += it > 0
    assert n_sat > 100  # the active-set path is exercised


def test_pseudo_inverse_allocation_and_iteration_cap(rng):
    from auvtrack.actuators import SaturatingAllocator

    veh = load_vehicle("bluerov2_heavy")
    act = thrusters_from_vehicle(veh, allocation="pseudo_inverse")
    A = kernels.pack_actuators(act)
    n = int(A[0][1])
    u, w6, work = np.zeros(n), np.zeros(6), np.zeros((6, n))
    for _ in range(100):
        w = rng.normal(size=6) * 80.0
        kernels.thruster_command(T(w[:3]), T(w[3:]), A, u, w6, work)
        np.testing.assert_array_equal(u, act.command(w[:3], w[3:]))
    act = thrusters_from_vehicle(veh)
    act.allocator = SaturatingAllocator(act._B, act.thrust_min, act.thrust_max, max_iter=1)  # capped
    A = kernels.pack_actuators(act)
    for _ in range(100):
        w = rng.normal(size=6) * 200.0
        want, it = act.allocator.solve(w)
        assert kernels.thruster_command(T(w[:3]), T(w[3:]), A, u, w6, work) == it
        np.testing.assert_array_equal(u, want)


def _short_run(name="large_error_flip", duration=20.0, one_ulp=False, **changes):
    sc = load_scenario(bundled_scenario_path(name))
    run = build_run(sc)
    kw = dict(plant=run.plant, controller=run.controller, trajectory=run.trajectory, initial=run.initial,
              actuators=run.actuators, current=run.current, disturbance=run.disturbance,
              compensator=run.compensator, noise=run.noise)
    kw.update(changes)
    args = [kw.pop(k) for k in ("plant", "controller", "trajectory", "initial")]
    ref = simulate(*args, duration, **kw)
    got = kernels.simulate_compiled(*args, duration, **kw)
    if not one_ulp:
        return got, ref
    kw["actuators"] = _OneUlp(kw["actuators"])
    return got, ref, simulate(*args, duration, **kw)


def assert_within_own_sensitivity(got, ref, pert):
    """The contract of SENSITIVE: every variable within 10x the reference's own one-ulp
    sensitivity (and 1e-9 where that is below 1e-10); the saturated flag, a threshold
    (``|B u - w| > 1e-9 |w|``) on a residual that is at the threshold while the thrusters
    move off their limits, may flip at a few isolated samples (<= 0.5 %)."""
    errs, own = result_errors(got, ref), result_errors(pert, ref)
    assert own["thrust"] > 1e-9  # why the case is sensitive
    flips = int(np.sum(got.saturated != ref.saturated))
    assert flips <= max(1, 0.005 * len(ref.t)), flips
    bad = {k: (e, own[k]) for k, e in errs.items()
           if k != "saturated" and e > max(LOOP_RTOL if own[k] < 1e-10 else 0.0, 10 * own[k])}
    assert not bad, bad


def _thrusters_with_lags(veh, taus, allocation="pseudo_inverse"):
    import dataclasses

    from auvtrack.actuators import ThrusterActuators, ThrusterLayout

    layout = dataclasses.replace(ThrusterLayout.from_vehicle(veh), time_constants=np.asarray(taus, float))
    return ThrusterActuators(layout, allocation=allocation, weights=None if allocation == "pseudo_inverse" else
                             [1.0] * 6)


@pytest.mark.parametrize("case", ["pseudo_inverse", "no_lag", "torque_weights", "ideal", "unequal_lags"])
def test_thruster_variants(case):
    veh = load_vehicle("bluerov2_heavy")
    act = {"pseudo_inverse": lambda: thrusters_from_vehicle(veh, allocation="pseudo_inverse"),
           "no_lag": lambda: thrusters_from_vehicle(veh, dynamics=False),
           "torque_weights": lambda: thrusters_from_vehicle(veh, torque_weight=10.0),
           "ideal": lambda: None,
           "unequal_lags": lambda: _thrusters_with_lags(veh, np.linspace(0.05, 0.2, 8))}[case]()
    exact = case in ("pseudo_inverse", "ideal", "unequal_lags")
    got, ref, *pert = _short_run(actuators=act, one_ulp=not exact)
    assert ref.saturated.any() or case == "ideal"  # the limits are reached in this run
    assert got.thrust.shape == ref.thrust.shape
    errs = result_errors(got, ref)
    if exact:
        assert max(errs.values()) <= LOOP_RTOL, errs
    else:  # the saturating allocation in its ill-conditioned case, see SENSITIVE
        assert_within_own_sensitivity(got, ref, pert[0])


def test_equal_lags_carry_the_wrench_through_the_stages():
    """With one time constant for all thrusters the loop moves the wrench B T through the RK
    stages and the thrusts once per step by the RK4 factor P(-h/tau) (_loop.LAG_EQUAL); the
    per-thruster stages (LAG_EACH, taken when one tau differs by one ulp) give the same run
    to rounding, and P is RK4's amplification 1 + z + z^2/2 + z^3/6 + z^4/24."""
    veh = load_vehicle("bluerov2_heavy")
    tau = np.full(8, 0.1)
    tau_ulp = tau.copy()
    tau_ulp[3] = np.nextafter(0.1, 1.0)
    run = build_run(load_scenario(bundled_scenario_path("large_error_flip")))

    def compiled(taus):
        return kernels.simulate_compiled(run.plant, run.controller, run.trajectory, run.initial, 20.0, dt=0.005,
                                         actuators=_thrusters_with_lags(veh, taus), current=run.current,
                                         disturbance=run.disturbance, compensator=run.compensator, noise=run.noise)

    equal, each = compiled(tau), compiled(tau_ulp)
    assert np.abs(equal.thrust).max() > 10.0  # the thrusters work
    errs = result_errors(equal, each)
    assert max(errs.values()) <= 1e-11, errs  # measured 5.3e-15 (R_nb), 2026-12-14
    z = -0.005 / 0.1
    c2 = 1 + z / 2
    c3 = 1 + z / 2 * c2
    c4 = 1 + z * c3
    assert abs(1 + z / 6 * (1 + 2 * c2 + 2 * c3 + c4) - (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)) <= 2.3e-16


# -- observer, wrench disturbances, saturated potential -----------------------------------------

@pytest.mark.parametrize("case", ["observer_wrench", "observer_world_force", "wrench_no_observer", "observer_ideal"])
def test_observer_and_disturbances(case):
    from auvtrack.control import MomentumObserver, ObserverCompensation

    sc = load_scenario(bundled_scenario_path("current_observer"))
    run = build_run(sc)
    comp = ObserverCompensation(MomentumObserver(run.controller.params, 1.5, 2.5))
    dist = {"observer_wrench": ConstantWrench([3.0, -2.0, 4.0], [0.2, -0.1, 0.3]),
            "observer_world_force": ConstantWorldForce([5.0, 1.0, -2.0], [0.0, 0.1, 0.0]),
            "wrench_no_observer": ConstantWrench([3.0, -2.0, 4.0], [0.2, -0.1, 0.3]),
            "observer_ideal": ConstantWrench([3.0, -2.0, 4.0])}[case]
    kw = dict(disturbance=dist, compensator=None if case == "wrench_no_observer" else comp)
    if case == "observer_ideal":
        kw["actuators"] = None
    got, ref = _short_run("current_observer", 30.0, **kw)
    errs = result_errors(got, ref)
    assert max(errs.values()) <= LOOP_RTOL, errs
    if kw["compensator"] is not None:
        assert np.abs(ref.phi_comp[-1]).max() > 0.5 and np.isfinite(got.V_bar).all()
        assert got.disturbance_bound_ratio.max() == ref.disturbance_bound_ratio.max()


def test_kernel_supports_reasons():
    sc = load_scenario(bundled_scenario_path("station_keeping"))
    run = build_run(sc)
    assert kernels.kernel_supports(run) == (True, "")
    assert kernels.kernel_supports(run, control_rate=None)[0] is False
    comps = dict(plant=run.plant, controller=run.controller, trajectory=run.trajectory, actuators=run.actuators)
    from auvtrack.control.baselines import CONTROLLERS

    assert kernels.kernel_supports({**comps, "controller": CONTROLLERS["euler_pid"].default_gains(run.plant)})[0]
    ok, why = kernels.kernel_supports({**comps, "controller": object()})  # rivals: tests/test_kernels_rivals.py
    assert not ok and "controller object is not compiled" in why
    ok, why = kernels.kernel_supports({**comps, "current": lambda t, p, dp: (np.zeros(3), np.zeros(3))})
    assert not ok and "current" in why


def test_divergence_full_loop():
    veh = load_vehicle("bluerov2_heavy")
    sc = load_scenario(bundled_scenario_path("station_keeping"))
    run = build_run(sc, ideal_actuation=True)
    stiff = GeometricController(veh, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=3000.0, L_omega=150.0, N=15.0))
    kw = dict(dt=0.05, control_rate=20.0, check_steps=False)
    ref = simulate(veh, stiff, run.trajectory, run.initial, 5.0, **kw)
    got = kernels.simulate_compiled(veh, stiff, run.trajectory, run.initial, 5.0, **kw)
    assert got.status == ref.status == "diverged" and got.message == ref.message
    assert len(got.t) == len(ref.t)


# -- environment: time- and state-dependent wrenches, depth-profile current ---------------------

def _wrench_parts():
    from auvtrack.disturbances import SinusoidWrench, StepWrench, TetherDrag

    return [ConstantWrench([3.0, -2.0, 4.0], [0.2, -0.1, 0.3]), ConstantWorldForce([5.0, 1.0, -2.0], [0.0, 0.1, 0.0]),
            StepWrench([(1.0, [2.0, 0, 0], [0, 0, 0.1]), (3.0, [0, 1.0, -1.0], [0.05, 0, 0.2])]),
            SinusoidWrench([2.0, 1.0, 3.0], [0.05, 0.05, 0.0], 0.125, phase=0.3, bias_force=[0.1, 0, 0],
                           bias_torque=[0, 0, -0.02]),
            TetherDrag([-0.2, 0.0, -0.1], diameter=0.0076, length=30.0, max_speed=1.0)]


def test_disturbance_kernel_equals_the_classes(rng):
    """Each wrench class and their sum (nested sums flattened) at random times and states,
    and the step at its switch times (the new value from t_i on), to 1e-14."""
    from auvtrack.disturbances import SumOfWrenches
    from auvtrack.kernels import _loop
    from auvtrack.kernels.packing import pack_disturbance

    parts = _wrench_parts()
    cases = parts + [SumOfWrenches(parts), SumOfWrenches([parts[2], SumOfWrenches(parts[3:])])]
    for d in cases:
        D = pack_disturbance(d)
        for t in np.concatenate([[0.0, 0.999999, 1.0, 3.0, 3.0000001], rng.uniform(0.0, 20.0, 30)]):
            p, R, nu, om = random_state(rng)
            got = _loop.disturbance_at(float(t), T(p), T(R), T(nu), T(om), D)
            want = d(float(t), p, R, nu, om)
            for g, w in zip(got, want):
                close(g, w, 1e-14, scale=1e-300 if np.any(w) else 1.0)


def test_depth_current_kernel_equals_the_class(rng):
    """DepthProfileCurrent's interpolation (held above and below the table, the segment
    below at a table depth) and a_c = dv_c/dz (R nu)_z, to 1e-15."""
    from auvtrack.disturbances import DepthProfileCurrent
    from auvtrack.kernels import _loop
    from auvtrack.kernels.packing import pack_disturbance

    cur = DepthProfileCurrent.from_csv("current_profile.csv")
    D = pack_disturbance(None, cur)
    for z in np.concatenate([[-1.0, 0.0, 2.0, 5.0, 19.999, 20.0, 25.0], rng.uniform(-2.0, 22.0, 40)]):
        _, R, nu, _ = random_state(rng)
        p = np.array([1.0, -2.0, z])
        mode, v, a = _loop.depth_current(T(p), T(R), T(nu), D)
        v_want, a_want = cur(0.0, p, R @ nu)
        assert mode == 2
        close(v, v_want, 1e-15, scale=1.0)
        close(a, a_want, 1e-15, scale=1.0)


def test_uncompiled_disturbance_is_named():
    from auvtrack.kernels.packing import pack_disturbance
    from auvtrack.disturbances import SumOfWrenches

    class Gust:
        def __call__(self, t, p, R, nu, om):
            return np.zeros(3), np.zeros(3)

        def declared_bound(self):
            return ""

        def bound_ratio(self, *a):
            return 0.0

    with pytest.raises(NotCompiledError, match="disturbance Gust is not compiled"):
        pack_disturbance(SumOfWrenches([ConstantWrench([1.0, 0, 0]), Gust()]))


# -- the paper's rejection (25)-(30) and internal-model disturbance (16)-(18) -------------------

def _internal_model(zeta_f=(0.0, 2.0, 4.0), zeta_t=(3.0, 0.0, 0.0), Xi0_f=(0.1, 0.0, 0.2), Xi0_t=(0.0, 0.1, 0.0)):
    from auvtrack.disturbances.internal_model import ConingChannel, InternalModel

    f = ConingChannel(P=[[0.01, 0.002, 0.0], [0.002, 0.012, 0.0], [0.0, 0.0, 0.009]], estimate0=[5.0, -3.0, 2.0],
                      Xi0=Xi0_f, eps=0.02, zeta=np.radians(zeta_f), kappa=0.01, name="force")
    t = ConingChannel(P=[4.0, 3.0, 5.0], estimate0=[0.2, -0.1, 0.1], Xi0=Xi0_t, eps=0.05, zeta=np.radians(zeta_t),
                      kappa=0.02, name="torque")
    return InternalModel(f, t)


def test_internal_model_disturbance_kernel_equals_the_class(rng):
    """(16)-(18) with the closed-form generator (29)-(30), b(t), the transient (21) and a
    scale != 1, against InternalModelDisturbance, to 1e-13 of its size."""
    from auvtrack.disturbances.internal_model import InternalModelDisturbance
    from auvtrack.kernels import _loop
    from auvtrack.kernels.packing import pack_disturbance

    d = InternalModelDisturbance(_internal_model(), b_amplitude=0.3, b_frequency=0.05, transient_force=[0.2, 0, -0.1],
                                 transient_torque=[0.0, 0.05, 0.0], scale=1.3)
    D = pack_disturbance(d)
    for t in np.concatenate([[0.0], rng.uniform(0.0, 300.0, 60)]):
        p, R, nu, om = random_state(rng)
        got = _loop.disturbance_at(float(t), T(p), T(R), T(nu), T(om), D)
        for g, w in zip(got, d(float(t), p, R, nu, om)):
            close(g, w, 1e-13)


@pytest.mark.parametrize("with_eta", [True, False])
def test_generator_steps_are_rkmk4s_stages(with_eta):
    """The generator (29)-(30) integrated alone equals, bit for bit, its part of rkmk4_step
    on the closed-loop state, because its derivative depends on no other state: the numpy
    integrator with PaperRejection.derivative (generator estimates), or (observer estimates)
    (30) alone, 400 steps."""
    from auvtrack.control import PaperRejection
    from auvtrack.geometry import cross as gcross
    from auvtrack.kernels import _loop

    model = _internal_model()
    comp, ch = PaperRejection(model), model.force

    def field(t, R, z):
        if with_eta:
            # the generator's estimates read no measurement: any state gives the same derivative
            z3 = np.zeros(3)
            d = comp.derivative(t, np.concatenate([z, np.zeros(6)]), z3, np.eye(3), z3, z3, z3, z3)[:6]
        else:
            d = np.concatenate([np.zeros(3), gcross(ch.zeta, z[3:6])])
        return np.zeros(3), d

    h, n = 0.005, 400
    R, z = np.eye(3), np.concatenate([ch.eta_bar0, ch.Xi0])
    for j in range(n):
        R, z = rkmk4_step(field, j * h, R, z, h)
    got = _loop.generator_steps(T(ch.eta_bar0), T(ch.Xi0), ch.eps, ch.kappa, T(ch.zeta), h, n, with_eta)
    np.testing.assert_array_equal(np.concatenate(got), z)
    assert np.abs(z[3:] - ch.Xi0).max() > 1e-3  # Xi_bar turned


def test_paper_rejection_with_observer_estimates_agrees():
    """PaperRejection with the momentum observer's estimates (eq. 27 with eta_bar = P^1/2 R^T F_hat)
    under a constant current and a constant world force: compiled = simulate to 1e-9."""
    from auvtrack.control import MomentumObserver, PaperRejection

    run = build_run(load_scenario(bundled_scenario_path("current_paper")))
    zero = (0.0, 0.0, 0.0)
    comp = PaperRejection(_internal_model(zero, zero, zero, zero), estimates="observer",
                          observer=MomentumObserver(run.controller.params, 1.0, 1.5))
    got, ref = _short_run("current_paper", 20.0, compensator=comp, disturbance=ConstantWorldForce([3.0, -1.0, 2.0]))
    errs = result_errors(got, ref)
    assert max(errs.values()) <= LOOP_RTOL, errs
    assert np.abs(ref.phi_comp[-1]).max() > 1.0  # the estimates are at work


class _Gust:
    """A user-defined disturbance class: the loop cannot compile it."""

    def __call__(self, t, p_n, R_nb, nu_b, omega_b):
        return np.array([1.0, 0.0, 0.5 * math.sin(t)]), np.zeros(3)

    def declared_bound(self):
        return "|F| <= 1.2 N"

    def bound_ratio(self, t, p_n, R_nb, nu_b, omega_b):
        return 1.0


def test_user_component_falls_back_with_a_one_line_notice(monkeypatch):
    """A scenario whose run holds a user-defined disturbance class runs on the reference
    path with the reason in one line (``auvtrack run`` prints it); fallback=False raises."""
    import auvtrack.sim.scenario as scenario_module

    real = scenario_module.build_run
    monkeypatch.setattr(scenario_module, "build_run",
                        lambda sc, **kw: real(sc, **kw).model_copy(update={"disturbance": _Gust()}))
    text = bundled_scenario_path("circle").read_text().replace("duration = 40.0", "duration = 2.0")
    sc = scenario_module.parse_scenario(text, folder=bundled_scenario_path("circle").parent)
    res = kernels.run_scenario_compiled(sc)
    why = res.metadata["kernel_unsupported"]
    assert res.metadata["path"] == "reference" and res.status == "completed"
    assert "disturbance _Gust is not compiled" in why and "\n" not in why
    assert np.allclose(res.disturbance_bound_ratio, 1.0)  # the user's class ran
    (piece,) = kernels.run_scenario_compiled_chunks(sc, 50)
    assert piece.metadata["path"] == "reference" and len(piece.t) == len(res.t)
    with pytest.raises(NotCompiledError, match="_Gust"):
        kernels.run_scenario_compiled(sc, fallback=False)
    with pytest.raises(NotCompiledError, match="_Gust"):
        kernels.run_scenario_compiled_chunks(sc, 50, fallback=False)


# -- resumable segments: the run in pieces (simulate_compiled_chunks) ------------------------

def _concatenated(pieces):
    return {k: np.concatenate([np.asarray(getattr(p, k)) for p in pieces]) for k in list(RESULT_VARIABLES) + ["t"]}


def _assert_pieces_are_the_run(pieces, whole, chunk):
    """No overlap, at most ``chunk`` samples each, the concatenation equal to the whole run
    bit for bit (NaN where it has NaN), the last piece with the run's status and message."""
    assert all(len(p.t) <= chunk for p in pieces) and all(len(p.t) for p in pieces)
    assert [p.metadata["first_record"] for p in pieces] == list(np.cumsum([0] + [len(p.t) for p in pieces[:-1]]))
    cat = _concatenated(pieces)
    for k, a in cat.items():
        np.testing.assert_array_equal(a, np.asarray(getattr(whole, k)), err_msg=k)
    assert [p.status for p in pieces[:-1]] == ["running"] * (len(pieces) - 1)
    assert (pieces[-1].status, pieces[-1].message) == (whole.status, whole.message)
    assert [p.metadata["final"] for p in pieces] == [False] * (len(pieces) - 1) + [True]


@pytest.mark.parametrize("chunk", [1, 7, 10**6])
@pytest.mark.parametrize("name", ["current_observer", "gauss_markov_observer", "flip"])
def test_chunks_concatenate_to_the_whole_run(name, chunk):
    """Thrusters with lag + observer + current; Gauss-Markov current + noise + mismatch;
    a sampled reference: the pieces resume from the carry and are the run bit for bit."""
    run = build_run(load_scenario(bundled_scenario_path(name)))
    c = _components(run)
    args = [c.pop(k) for k in ("plant", "controller", "trajectory", "initial")]
    whole = kernels.simulate_compiled(*args, 8.0, **c)
    pieces = list(kernels.simulate_compiled_chunks(*args, 8.0, chunk_records=chunk, **c))
    assert len(pieces) == -(-801 // chunk)
    _assert_pieces_are_the_run(pieces, whole, chunk)


@pytest.mark.parametrize("chunk", [1, 7])
@pytest.mark.parametrize("ctype", ["euler_pid", "quaternion"])
def test_chunks_carry_the_controllers_state(ctype, chunk):
    """A law with its own state (the PID's integral, the quaternion law's propagated
    quaternions) resumes from the carry: the pieces are the run bit for bit."""
    from auvtrack.kernels import packing, rival_packing

    assert packing.CTRL_SLOTS == rival_packing.STATE_SLOTS
    run = build_run(load_scenario(bundled_scenario_path("compare_current")), controller_type=ctype)
    assert run.controller.n_states > 0
    c = _components(run)
    args = [c.pop(k) for k in ("plant", "controller", "trajectory", "initial")]
    whole = kernels.simulate_compiled(*args, 6.0, **c)
    pieces = list(kernels.simulate_compiled_chunks(*args, 6.0, chunk_records=chunk, **c))
    _assert_pieces_are_the_run(pieces, whole, chunk)


@pytest.mark.parametrize("chunk", [1, 7, 10**6])
def test_chunks_of_a_diverging_run(chunk):
    """A run that diverges mid-way: the piece where it diverges is the last, with simulate's
    status and message; the concatenation is the whole (diverged) run."""
    veh = load_vehicle("bluerov2_heavy")
    run = build_run(load_scenario(bundled_scenario_path("station_keeping")), ideal_actuation=True)
    stiff = GeometricController(veh, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=3000.0, L_omega=150.0, N=15.0))
    kw = dict(dt=0.05, control_rate=20.0, check_steps=False)
    ref = simulate(veh, stiff, run.trajectory, run.initial, 5.0, **kw)
    whole = kernels.simulate_compiled(veh, stiff, run.trajectory, run.initial, 5.0, **kw)
    assert whole.status == ref.status == "diverged" and whole.message == ref.message
    assert len(whole.t) < 101
    pieces = list(kernels.simulate_compiled_chunks(veh, stiff, run.trajectory, run.initial, 5.0, chunk_records=chunk,
                                                   **kw))
    _assert_pieces_are_the_run(pieces, whole, chunk)


def test_chunk_memory_grows_with_the_piece_not_the_run():
    """Peak Python-side memory (tracemalloc sees numpy's buffers) of a streamed run is that
    of its pieces: a 10x longer run in pieces of 200 samples needs about the same peak,
    far below the size of its whole result."""
    import tracemalloc

    run = build_run(load_scenario(bundled_scenario_path("current_observer")))
    c = _components(run)
    args = [c.pop(k) for k in ("plant", "controller", "trajectory")]
    init = c.pop("initial")

    def peak(duration):
        it = kernels.simulate_compiled_chunks(*args, init, duration, chunk_records=200, **c)
        tracemalloc.start()
        n = 0
        for piece in it:
            n += len(piece.t)
            del piece
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return p, n

    kernels.simulate_compiled(*args, init, 1.0, **c)  # compiled before measuring
    short, n_short = peak(20.0)
    long, n_long = peak(200.0)
    assert (n_short, n_long) == (2001, 20001)
    whole_bytes = n_long * (kernels.FULL_FIXED + 8) * 8  # the loop's rows alone, one piece
    assert long < 1.5 * short + 200_000 and long < whole_bytes / 5, (short, long, whole_bytes)


def test_chunk_records_must_be_positive():
    from auvtrack.errors import ParameterError

    run = build_run(load_scenario(bundled_scenario_path("station_keeping")))
    for bad in (0, -3, 2.5, True):
        with pytest.raises(ParameterError, match="chunk_records"):
            kernels.simulate_compiled_chunks(run.plant, run.controller, run.trajectory, run.initial, 1.0,
                                             chunk_records=bad)


def test_run_scenario_compiled_chunks():
    sc = load_scenario(bundled_scenario_path("line"))
    whole = kernels.run_scenario_compiled(sc, fallback=False)
    pieces = list(kernels.run_scenario_compiled_chunks(sc, 250, fallback=False))
    _assert_pieces_are_the_run(pieces, whole, 250)
    assert all(p.metadata["scenario_name"] == "line" and p.metadata["path"] == "compiled" for p in pieces)


# -- batch == single with thrusters and the observer ------------------------------------------

def test_full_batch_equals_single(rng):
    from auvtrack.sim.state import VehicleState as VS

    sc = load_scenario(bundled_scenario_path("current_observer"))
    run = build_run(sc)
    x0 = kernels.pack_state(run.initial)
    X0 = np.stack([x0] + [x0 + np.concatenate([rng.normal(size=3), np.zeros(9), 0.1 * rng.normal(size=6)])
                          for _ in range(4)])
    # attitudes off the identity, 1e-9 off SO(3): both paths re-project them alike (pack_initials)
    R = random_rotations(4, rng) + 1e-9 * rng.normal(size=(4, 3, 3))
    X0[1:, 3:12] = R.reshape(4, 9)
    given = X0.copy()
    kw = dict(actuators=run.actuators, current=run.current, compensator=run.compensator)
    d = 3
    batch = kernels.run_compiled_batch(run.plant, run.controller, run.trajectory, X0, 10.0, decimate=d, **kw)
    summ = kernels.run_compiled_batch(run.plant, run.controller, run.trajectory, X0, 10.0, **kw)
    n_rec = kernels.SUMMARY_FIELDS.index("n_records")
    np.testing.assert_array_equal(np.delete(summ.summaries, n_rec, 1), np.delete(batch.summaries, n_rec, 1))
    cols = kernels.FULL_COLUMNS
    for i in range(len(X0)):
        st = VS(X0[i, 0:3], X0[i, 3:12].reshape(3, 3), X0[i, 12:15], X0[i, 15:18])
        single = kernels.simulate_compiled(run.plant, run.controller, run.trajectory, st, 10.0, **kw)
        rec = batch.records[i]
        assert_batch_rows_equal(rec, single, d, ("p_n", "R_nb", "nu_b", "omega_b", "force_demand_b",
                                                 "torque_demand_b", "phi_comp", "dissipated"))
        np.testing.assert_array_equal(rec[:, cols["saturated"][0]], single.saturated[::d])
    np.testing.assert_array_equal(X0, given)  # the caller's array is not changed


def test_serial_batch_path_equals_the_parallel_kernel(rng):
    """One vehicle runs on the calling thread (_loop.run_full_batch): the same rows and
    summaries as the prange kernel, bit for bit (and the kernel on one thread as on two)."""
    import numba

    sc = load_scenario(bundled_scenario_path("current_observer"))
    run = build_run(sc)
    X0 = np.stack([kernels.pack_state(run.initial)] * 3)
    X0[:, 3:12] = random_rotations(3, rng).reshape(3, 9)
    kw = dict(actuators=run.actuators, current=run.current, compensator=run.compensator, decimate=5)
    args = (run.plant, run.controller, run.trajectory)
    threads = numba.get_num_threads()
    par = kernels.run_compiled_batch(*args, X0, 4.0, **kw)
    one = kernels.run_compiled_batch(*args, X0[1:2], 4.0, **kw)
    numba.set_num_threads(1)
    try:
        ser = kernels.run_compiled_batch(*args, X0, 4.0, **kw)
    finally:
        numba.set_num_threads(threads)
    np.testing.assert_array_equal(ser.summaries, par.summaries)
    np.testing.assert_array_equal(ser.records, par.records)
    np.testing.assert_array_equal(one.summaries[0], par.summaries[1])
    np.testing.assert_array_equal(one.records[0], par.records[1])


def test_batch_initial_states_are_checked_like_single_ones():
    from auvtrack.errors import DimensionError, ParameterError
    from auvtrack.kernels.api import pack_initials

    x = np.concatenate([np.zeros(3), np.eye(3).ravel(), np.zeros(6)])
    with pytest.raises(DimensionError, match=r"initials: expected shape \(N, 18\).*got \(2, 17\)"):
        pack_initials(np.zeros((2, 17)))
    bad = np.stack([x, x])
    bad[1, 13] = np.nan
    with pytest.raises(ParameterError, match=r"initials\[1\]: expected finite numbers"):
        pack_initials(bad)
    bad = np.stack([x, x])
    bad[1, 3:12] = np.diag([1.0, 1.0, -1.0]).ravel()  # orthogonal, det -1
    with pytest.raises(ParameterError, match=r"initials\[1\]\.R_nb: expected a rotation matrix"):
        pack_initials(bad)
    bad[1, 3:12] = (1 + 1e-5) * np.eye(3).ravel()  # beyond VehicleState.make's 1e-6
    with pytest.raises(ParameterError, match=r"initials\[1\]\.R_nb"):
        pack_initials(bad)
    near = np.stack([x, x])
    near[1, 3:12] = (1 + 1e-8) * np.eye(3).ravel()
    np.testing.assert_array_equal(pack_initials(near)[1, 3:12], VehicleState.make(R_nb=near[1, 3:12].reshape(3, 3))
                                  .R_nb.ravel())
    assert pack_initials([]).shape == (0, 18)


def test_derived_variables_kernel_equal_recorder():
    """V', phi_u, tau_u, the reference and V_bar from the kernel's rows equal the numpy
    Recorder's, re-derived from the same recorded states (to rounding)."""
    sc = load_scenario(bundled_scenario_path("current_observer"))
    run = build_run(sc)
    kw = dict(actuators=run.actuators, current=run.current, compensator=run.compensator,
              disturbance=ConstantWorldForce([2.0, -1.0, 3.0], [0.1, 0.0, -0.1]))
    a = kernels.simulate_compiled(run.plant, run.controller, run.trajectory, run.initial, 10.0, **kw)
    b = kernels.simulate_compiled(run.plant, run.controller, run.trajectory, run.initial, 10.0, derive="recorder",
                                  **kw)
    errs = result_errors(a, b)
    assert max(errs.values()) <= 1e-12, errs
    for k in ("p_n", "R_nb", "thrust", "force_demand_b", "phi_comp", "dissipated"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))


def test_an_observer_with_its_own_model_is_not_compiled(aniso, rov):
    """The compiled observer uses the controller's model: an observer given another model
    must not run there with the wrong numbers (it did, 0.12 m off); it falls back."""
    from auvtrack.control import MomentumObserver, ObserverCompensation

    ctrl = GeometricController(rov, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    own = ObserverCompensation(MomentumObserver(rov, 2.0, 2.0))
    other = ObserverCompensation(MomentumObserver(aniso, 2.0, 2.0))
    base = dict(plant=rov, controller=ctrl, trajectory=StationKeeping([0.0, 0.0, 1.0]))
    assert kernels.kernel_supports(dict(base, compensator=own)) == (True, "")
    ok, why = kernels.kernel_supports(dict(base, compensator=other))
    assert not ok and "observer" in why and "model" in why
    init = VehicleState.make([0.5, 0.0, 1.0])
    with pytest.raises(NotCompiledError, match="observer"):
        kernels.simulate_compiled(rov, ctrl, base["trajectory"], init, 1.0, compensator=other)
    with pytest.raises(ConfigError, match="MomentumObserver: params"):
        MomentumObserver(None, 2.0, 2.0)
    with pytest.raises(ConfigError, match="ObserverCompensation: observer"):
        ObserverCompensation(None)
