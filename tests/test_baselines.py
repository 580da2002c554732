"""Rival controllers (auvtrack.control.baselines) against the geometric law.

Mathematical checks: the open-loop wrench is the inverse dynamics of eq. (2); on the
reference every law demands exactly that wrench; the Euler-angle law is singular at
pitch 90 deg where the geometric law is smooth; sign-free quaternion feedback unwinds.
Closed-loop runs use the small ZOH loop below (100 Hz control, dt = 0.005, RKMK4, the
controller's own state integrated with the plant).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvtrack.control import GeometricController, GeometricGains
from auvtrack.control.baselines import (
    CONTROLLERS,
    EulerPIDController,
    OpenLoopController,
    QuaternionController,
    SlidingModeController,
    reference_wrench,
)
from auvtrack.errors import ConfigError, GainError, ParameterError
from auvtrack.geometry import cross, exp_so3, rot_y, rotation_angle
from auvtrack.integrators.lie_rk4 import rkmk4_step
from auvtrack.interfaces import Controller
from auvtrack.models.plant import body_accelerations, drag_force
from auvtrack.trajectories import AttitudeFlip, StationKeeping, figure_eight

FEEDBACK = ("euler_pid", "quaternion", "sliding_mode")
DT, PERIOD = 0.005, 0.01  # 200 Hz integration, 100 Hz zero-order-hold control


def geometric(params):
    """The paper's law with the bundled scenarios' gains (circle.toml)."""
    return GeometricController(params, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))


def closed_loop(plant, ctrl, traj, R0, p0, T, v_c=None, xi0=None):
    """Plant + controller under a zero-order hold; returns errors, traveled angle, torques.

    The integrated state is (R, [p, nu, omega, xi]); ``xi`` (the controller's own state)
    follows ``ctrl.derivative`` at every RKMK4 stage, the wrench is held over each period.
    """
    p0 = np.asarray(p0, float)
    R = np.asarray(R0, float)
    z = np.concatenate([p0, np.zeros(6)])
    xi = ctrl.initial_state(0.0, (p0, R, np.zeros(3), np.zeros(3)), traj.sample(0.0)) if xi0 is None else xi0
    z = np.concatenate([z, np.asarray(xi, float)])
    held = {}

    def field(t, R, z):
        p, nu, om, xi = z[:3], z[3:6], z[6:9], z[9:]
        dnu, dom = body_accelerations(R, nu, om, held["f"], held["t"], plant, v_c)
        dxi = ctrl.derivative(t, (p, R, nu, om), traj.sample(t), xi) if ctrl.n_states else xi
        return om, np.concatenate([R @ nu, dnu, dom, dxi])

    hold = round(PERIOD / DT)
    pos, att, travel, tmax = [], [], 0.0, 0.0
    for k in range(round(T / DT)):
        t = k * DT
        if k % hold == 0:
            held["f"], held["t"] = ctrl.demand(t, (z[:3], R, z[3:6], z[6:9]), traj.sample(t), z[9:])
            tmax = max(tmax, float(np.abs(held["t"]).max()))
        R, z = rkmk4_step(field, t, R, z, DT)
        assert np.all(np.isfinite(z)), f"{ctrl.describe()}: diverged at t = {t:g}"
        ref = traj.sample(t + DT)
        travel += float(np.linalg.norm(z[6:9])) * DT  # angle traveled: integral of |Omega|
        pos.append(float(np.linalg.norm(z[:3] - ref.p_n)))
        att.append(float(rotation_angle(ref.R_nr.T @ R)))
    return {"pos": np.array(pos), "att": np.degrees(att), "travel": math.degrees(travel), "torque_max": tmax}


def samples():
    """Reference samples with non-zero twist and twist rate (both derivatives matter)."""
    flip = AttitudeFlip(p0_n=[1, 2, 5], R0_nr=exp_so3([0.3, -0.2, 1.0]), axis=[1, 2, 3], duration=6.0,
                        velocity_n=[0.3, -0.2, 0.1])
    eight = figure_eight(angular_rate=0.2, roll_amplitude=0.4, pitch_amplitude=0.3)
    return [flip.sample(1.7), flip.sample(4.2), eight.sample(3.0), eight.sample(11.0)]


# -- the open-loop feed-forward is the inverse dynamics of eq. (2) ------------------------
@pytest.mark.parametrize("vehicle", ["rov", "aniso"])
def test_open_loop_is_inverse_dynamics(vehicle, request):
    P = request.getfixturevalue(vehicle)
    ctrl = OpenLoopController(P)
    for ref in samples():
        f, tq = ctrl.demand(0.0, (ref.p_n, ref.R_nr, ref.nu_r0, ref.omega_r), ref, np.zeros(0))
        # the measurement is never read: a state far off the reference gives the same wrench
        off = (ref.p_n + 5.0, ref.R_nr[[1, 2, 0]], ref.nu_r0 - 1.0, ref.omega_r + 2.0)
        assert all(np.array_equal(a, b) for a, b in zip((f, tq), ctrl.demand(0.0, off, ref, np.zeros(0))))
        # the plant driven by it at the reference state has the reference's accelerations
        dnu, dom = body_accelerations(ref.R_nr, ref.nu_r0, ref.omega_r, f, tq, P)
        np.testing.assert_allclose(dnu, ref.dnu_r0, atol=1e-12)
        np.testing.assert_allclose(dom, ref.domega_r, atol=1e-12)
        # closed form of eq. (2), errata, solved for the wrench
        g = ref.R_nr.T @ np.array([0.0, 0.0, 1.0])
        Mn = P.M @ ref.nu_r0
        f_cf = P.M @ ref.dnu_r0 - cross(Mn, ref.omega_r) - drag_force(ref.nu_r0, P) - (P.W - P.B) * g
        d_om = -(P.linear_damping[3:] + P.quadratic_damping[3:] * np.abs(ref.omega_r)) * ref.omega_r
        t_cf = (P.J @ ref.domega_r - cross(P.J @ ref.omega_r, ref.omega_r) - cross(Mn, ref.nu_r0) - d_om
                + P.B * cross(P.r_B, g))
        np.testing.assert_allclose(f, f_cf, atol=1e-12)
        np.testing.assert_allclose(tq, t_cf, atol=1e-12)


@pytest.mark.parametrize("vehicle", ["rov", "aniso"])
def test_on_the_reference_every_law_demands_the_feedforward(vehicle, request):
    P = request.getfixturevalue(vehicle)
    laws = [CONTROLLERS[k].default_gains(P) for k in CONTROLLERS] + [geometric(P)]
    comp = (np.array([0.3, -1.0, 2.0]), np.array([0.1, 0.05, -0.2]))
    for ref in samples():
        meas = (ref.p_n, ref.R_nr, ref.nu_r0, ref.omega_r)  # zero tracking error
        f_ff, t_ff = reference_wrench(ref, P)
        for c in laws:
            xi = c.initial_state(0.0, meas, ref)
            assert xi.shape == (c.n_states,)
            f, tq = c.demand(0.0, meas, ref, xi)
            np.testing.assert_allclose(f, f_ff, atol=1e-9, err_msg=c.describe())
            np.testing.assert_allclose(tq, t_ff, atol=1e-9, err_msg=c.describe())
            fc, tc = c.demand(0.0, meas, ref, xi, comp)  # eq. (25)-(26): compensation subtracted
            np.testing.assert_allclose(fc, f_ff - comp[0], atol=1e-9)
            np.testing.assert_allclose(tc, t_ff - comp[1], atol=1e-9)


def test_registry_and_protocol(rov):
    assert set(CONTROLLERS) == {"euler_pid", "quaternion", "sliding_mode", "open_loop"}
    states = {"euler_pid": 6, "quaternion": 8, "sliding_mode": 0, "open_loop": 0}
    for key, cls in CONTROLLERS.items():
        c = cls.default_gains(rov)
        assert isinstance(c, Controller) and c.certificate is None and c.params is rov
        assert c.n_states == states[key]
        # the linearised rate allows dt = 0.005 and 100 Hz control (sim's step-size checks)
        rate = c.rate_bound(rov, 0.5)
        assert 0 < rate and rate * DT < 2.0 and rate * PERIOD < 1.0
        assert isinstance(c.describe(), str)
    assert "cos_pitch_min=0.01" in CONTROLLERS["euler_pid"].default_gains(rov).describe()


# -- gains validation ---------------------------------------------------------------------
@pytest.mark.parametrize("build, field", [
    (lambda P: EulerPIDController.default_gains(P, kp_pos=[1.0, -2.0, 3.0]), "EulerPIDController.kp_pos"),
    (lambda P: EulerPIDController.default_gains(P, kd_att=[[1, 2, 0], [0, 1, 0], [0, 0, 1]]),
     "EulerPIDController.kd_att"),
    (lambda P: EulerPIDController.default_gains(P, ki_pos=-1.0), "EulerPIDController.ki_pos"),
    (lambda P: EulerPIDController.default_gains(P, integral_limit=[1, 1, 1, 1, 0, 1]),
     "EulerPIDController.integral_limit"),
    (lambda P: EulerPIDController.default_gains(P, cos_pitch_min=1.5), "EulerPIDController.cos_pitch_min"),
    (lambda P: EulerPIDController.default_gains(P, cos_pitch_min=0.0), "EulerPIDController.cos_pitch_min"),
    (lambda P: QuaternionController.default_gains(P, kp_att=0.0), "QuaternionController.kp_att"),
    (lambda P: QuaternionController.default_gains(P, kd_pos=float("nan")), "QuaternionController.kd_pos"),
    (lambda P: QuaternionController.default_gains(P, shortest_path="yes"), "QuaternionController.shortest_path"),
    (lambda P: SlidingModeController.default_gains(P, phi_pos=[0.1, 0.0, 0.1]), "SlidingModeController.phi_pos"),
    (lambda P: SlidingModeController.default_gains(P, k_att=-3.0), "SlidingModeController.k_att"),
    (lambda P: SlidingModeController.default_gains(P, lambda_att=[1, 1]), "SlidingModeController.lambda_att"),
    (lambda P: SlidingModeController.default_gains(P, switching="sign"), "SlidingModeController.switching"),
])
def test_gain_validation_names_the_field(rov, build, field):
    with pytest.raises(ParameterError, match=field.replace(".", r"\.")) as info:
        build(rov)
    assert "expected" in str(info.value)


def test_gain_errors_are_gain_errors_and_params_checked(rov):
    with pytest.raises(GainError, match="EulerPIDController.kp_att: expected a positive definite matrix"):
        EulerPIDController.default_gains(rov, kp_att=[1.0, 0.0, 1.0])
    for cls in CONTROLLERS.values():
        with pytest.raises(ConfigError, match="params: expected a VehicleParams"):
            cls.default_gains("not params")


# -- Euler angles: singular at pitch 90 deg; the geometric law is smooth there ------------
def _attitude_jacobian(ctrl, pitch, h=1e-7):
    """d torque / d (body rotation vector) at zero error, reference pitched by ``pitch``."""
    ref = StationKeeping([0.0, 0.0, 5.0], rot_y(pitch)).sample(0.0)
    xi = np.zeros(ctrl.n_states)

    def torque(e):
        return ctrl.demand(0.0, (ref.p_n, ref.R_nr @ exp_so3(e), np.zeros(3), np.zeros(3)), ref, xi)[1]

    return np.column_stack([(torque(h * e) - torque(-h * e)) / (2 * h) for e in np.eye(3)])


def test_euler_pid_sensitivity_blows_up_at_pitch_90_geometric_does_not(rov):
    pid, geo = EulerPIDController.default_gains(rov), geometric(rov)
    base_pid = np.linalg.norm(_attitude_jacobian(pid, 0.0), 2)
    base_geo = np.linalg.norm(_attitude_jacobian(geo, 0.0), 2)
    for deg in (45.0, 80.0, 89.0, 89.9):
        c = math.cos(math.radians(deg))
        ratio_pid = np.linalg.norm(_attitude_jacobian(pid, math.radians(deg)), 2) / base_pid
        ratio_geo = np.linalg.norm(_attitude_jacobian(geo, math.radians(deg)), 2) / base_geo
        assert ratio_pid > 0.1 / c**2  # grows like 1/cos^2: T^T times the Euler angles' own 1/cos
        assert ratio_geo < 2.0  # the geometric law's gain is the same at every attitude
    # at exactly 90 deg the demand is guarded: finite and bounded by the clipped 1/cos
    ref = StationKeeping([0.0, 0.0, 5.0], rot_y(math.pi / 2)).sample(0.0)
    bound = np.linalg.norm(pid.kp_att, 2) * math.pi * math.sqrt(3) * (1 + 2 / pid.cos_pitch_min)
    for e in (np.zeros(3), [0.05, 0.0, 0.0], [0.0, 0.0, 0.05], [0.03, -0.02, 0.04]):
        R = ref.R_nr @ exp_so3(np.asarray(e, float))
        f, tq = pid.demand(0.0, (ref.p_n, R, np.zeros(3), np.zeros(3)), ref, np.zeros(6))
        _, t_ff = reference_wrench(ref, rov)
        assert np.all(np.isfinite(tq)) and np.linalg.norm(tq - t_ff) <= bound
        _, tg = geo.demand(0.0, (ref.p_n, R, np.zeros(3), np.zeros(3)), ref, np.zeros(0))
        assert np.linalg.norm(tg - t_ff) < 0.5  # a 3-degree error: a fraction of a N m


def test_euler_pid_anti_windup_clamp(rov):
    pid = EulerPIDController.default_gains(rov)
    ref = StationKeeping([0.0, 0.0, 5.0]).sample(0.0)
    meas = (np.array([1.0, -1.0, 5.0]), np.eye(3), np.zeros(3), np.zeros(3))  # e_p = (1, -1, 0)
    lim = pid.integral_limit
    at_limit = np.concatenate([[lim[0], lim[1], 0.0], np.zeros(3)])
    d = pid.derivative(0.0, meas, ref, at_limit)
    assert d[0] == 0.0  # pushing outward at the limit: frozen
    assert d[1] == -1.0  # pulling back inside: integrates
    over = at_limit * 10
    np.testing.assert_allclose(pid.demand(0.0, meas, ref, over)[0], pid.demand(0.0, meas, ref, at_limit)[0])


# -- quaternion sign: unwinding -----------------------------------------------------------
def test_quaternion_law_turns_the_long_way_from_350_degrees(rov):
    ref = StationKeeping([0.0, 0.0, 5.0]).sample(0.0)
    R = exp_so3(math.radians(-10.0) * np.array([0.0, 0.0, 1.0]))  # -10 deg in yaw ...
    meas = (ref.p_n, R, np.zeros(3), np.zeros(3))
    q = QuaternionController.default_gains(rov)
    xi = q.initial_state(0.0, meas, ref)
    assert xi[0] > 0  # a fresh estimator picks the short-way sign ...
    xi_350 = xi.copy()
    xi_350[:4] *= -1.0  # ... whose negative is the quaternion of +350 deg about z
    assert math.isclose(2 * math.acos(-xi_350[0]), math.radians(10.0), rel_tol=1e-9)
    tz_350 = q.demand(0.0, meas, ref, xi_350)[1][2]
    tz_short = q.demand(0.0, meas, ref, xi)[1][2]
    tz_geo = geometric(rov).demand(0.0, meas, ref, np.zeros(0))[1][2]
    tz_switch = QuaternionController.default_gains(rov, shortest_path=True).demand(0.0, meas, ref, xi_350)[1][2]
    assert tz_geo > 0 and tz_short > 0 and tz_switch > 0  # +10 deg back about z: the short way
    assert tz_350 < 0  # the sign-free law pushes on through -180 deg: the long way
    np.testing.assert_allclose(tz_350, -tz_short, rtol=1e-12)


# -- closed loop ---------------------------------------------------------------------------
STATION = StationKeeping([0.0, 0.0, 5.0])
R_START = exp_so3(np.radians([15.0, -10.0, 25.0]))  # about 31 deg of attitude error
P_START = [1.0, -0.5, 5.5]  # 1.2 m of position error


@pytest.mark.parametrize("key", FEEDBACK)
def test_station_keeping_converges(rov, key):
    out = closed_loop(rov, CONTROLLERS[key].default_gains(rov), STATION, R_START, P_START, T=20.0)
    assert out["pos"][0] > 1.0 and out["att"][0] > 25.0
    assert out["pos"][-1] < 0.02 and out["att"][-1] < 0.2, (key, out["pos"][-1], out["att"][-1])


def test_open_loop_drifts_under_current_feedback_tracks(rov):
    v_c = np.array([0.2, 0.1, 0.0])  # NED [m/s], constant
    T = 20.0
    runs = {k: closed_loop(rov, CONTROLLERS[k].default_gains(rov), STATION, np.eye(3), STATION.p_n, T, v_c=v_c)
            for k in CONTROLLERS}
    assert runs["open_loop"]["pos"][-1] > 3.0  # carried away with the water (nothing corrects it)
    assert runs["euler_pid"]["pos"][-1] < 0.05  # the integral removes the offset
    assert runs["sliding_mode"]["pos"][-1] < 0.1  # the boundary layer leaves |s| <= phi d / K
    # the quaternion PD has no integral: static offset |drag(v_c)| / kp_pos, as predicted
    offset = np.linalg.norm(-drag_force(-v_c, rov)) / 15.0
    assert abs(runs["quaternion"]["pos"][-1] - offset) < 0.1 * offset
    for k in FEEDBACK:
        assert runs[k]["pos"].max() < 0.7, k


def test_euler_pid_degrades_through_pitch_90_geometric_does_not(rov):
    flip = AttitudeFlip(p0_n=STATION.p_n, R0_nr=np.eye(3), axis=[0.0, 1.0, 0.0], duration=10.0, t_start=1.0)
    pid = closed_loop(rov, EulerPIDController.default_gains(rov), flip, np.eye(3), STATION.p_n, T=14.0)
    geo = closed_loop(rov, geometric(rov), flip, np.eye(3), STATION.p_n, T=14.0)
    assert geo["att"].max() < 1.0  # tracks the 180-degree pitch flip closely
    assert pid["att"].max() > 30.0  # Euler errors jump by 180 deg at gimbal lock
    assert pid["torque_max"] > 100 * geo["torque_max"]  # the 1/cos(pitch) gain, up to the guard


def test_quaternion_law_unwinds_geometric_does_not(rov):
    R0 = exp_so3(math.radians(-10.0) * np.array([0.0, 0.0, 1.0]))
    q = QuaternionController.default_gains(rov)
    xi = q.initial_state(0.0, (STATION.p_n, R0, np.zeros(3), np.zeros(3)), STATION.sample(0.0))
    xi[:4] *= -1.0  # the estimator's quaternion after a full turn: the sign of +350 deg
    unw = closed_loop(rov, q, STATION, R0, STATION.p_n, T=12.0, xi0=xi)
    geo = closed_loop(rov, geometric(rov), STATION, R0, STATION.p_n, T=12.0)
    assert unw["travel"] > 180.0 and unw["att"].max() > 170.0  # went the long way round
    assert geo["travel"] < 20.0 and geo["att"].max() < 10.5  # turned 10 deg back
    assert unw["att"][-1] < 1.0 and geo["att"][-1] < 0.1  # both end at the reference
