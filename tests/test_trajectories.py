"""Tests of auvtrack.trajectories: eq. (3) by finite differences for every family, closed
forms, the RotationSpline frame, and input validation.

Finite differences use the 4th-order central stencil
``f'(t) ~ (f(t-2h) - 8 f(t-h) + 8 f(t+h) - f(t+2h)) / (12 h)`` with h = 1e-3 s
(truncation ~ h^4 |f^(5)| / 30 < 1e-12 here, rounding ~ 1e-13 |f|); the stated tolerance
is relative to ``max(1, |expected|)``: 1e-9 for the closed-form families and the splines,
1e-7 for the ODE-based ThrustSchedule (dense-output interpolant of an rtol 1e-11
solution); the errors measured are ~1e-11 and ~1e-9 respectively. Sample times keep the
stencil off knots, switch times and profile ends, where higher derivatives jump by design.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import auvtrack
from auvtrack.errors import ConfigError
from auvtrack.geometry import exp_so3, hat, random_rotations, rot_z, matrix_to_euler_zyx, matrix_to_quat_wxyz
from auvtrack.models import kinetic_energy, load_vehicle
from auvtrack.trajectories import (
    AttitudeFlip,
    ConstantTwist,
    CsvTrajectory,
    CurveTrajectory,
    FigureEight,
    Helix,
    ReferenceSample,
    Sinusoid,
    StationKeeping,
    ThrustSchedule,
    Trajectory,
    figure_eight,
    helix_with_attitude,
    sample_many,
)

EXAMPLE_CSV = Path(auvtrack.__file__).parent / "scenarios" / "example_track.csv"
H = 1e-3


def fd(f, t: float, h: float = H):
    """4th-order central difference of ``f`` at ``t``."""
    return (f(t - 2 * h) - 8 * f(t - h) + 8 * f(t + h) - f(t + 2 * h)) / (12 * h)


def rel_err(actual, expected) -> float:
    actual, expected = np.asarray(actual), np.asarray(expected)
    return float(np.abs(actual - expected).max() / max(1.0, np.abs(expected).max()))


def _rot(seed: int) -> np.ndarray:
    return random_rotations(1, np.random.default_rng(seed))[0]


# ---------------------------------------------------------------------------------
# One instance of every family: (trajectory, admissible time windows, tolerance)
# ---------------------------------------------------------------------------------

def _thrust_schedule(vehicle: str) -> ThrustSchedule:
    return ThrustSchedule(
        load_vehicle(vehicle),
        p0_n=[1.0, -2.0, 3.0],
        R0_nr=_rot(3),
        nu0=[0.3, -0.1, 0.05],
        omega0=[0.05, 0.1, -0.2],
        schedule=[
            (0.0, [20.0, 5.0, -3.0], [0.5, -0.3, 1.0]),
            (3.0, [-10.0, 0.0, 8.0], [0.0, 0.8, -0.5]),
            (6.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ],
        duration=9.0,
    )


def _between(edges, margin=0.05):
    """Time windows between consecutive breakpoints, shrunk by ``margin``."""
    return [(a + margin, b - margin) for a, b in zip(edges[:-1], edges[1:])]


CASES = {
    "station_keeping": lambda: (StationKeeping([1.0, 2.0, 3.0], _rot(1)), [(0.0, 100.0)], 1e-9),
    "line": lambda: (ConstantTwist.line([0.0, 1.0, 2.0], _rot(2), 1.2), [(0.0, 60.0)], 1e-9),
    "circle": lambda: (ConstantTwist.circle([5.0, 5.0, 4.0], 3.0, 0.5, heading=0.3), [(0.0, 60.0)], 1e-9),
    "helix_twist": lambda: (
        ConstantTwist.helix([0.0, 0.0, 2.0], 3.0, 0.4, 0.05, clockwise=False), [(0.0, 60.0)], 1e-9),
    "screw": lambda: (
        ConstantTwist([1.0, 2.0, 3.0], _rot(4), [0.3, -0.2, 0.1], [0.05, -0.1, 0.2]), [(0.0, 60.0)], 1e-9),
    "helix_with_attitude": lambda: (helix_with_attitude(), [(0.0, 200.0)], 1e-9),
    "figure_eight": lambda: (figure_eight(), [(0.0, 300.0)], 1e-9),
    "curve_prescribed_yaw": lambda: (
        CurveTrajectory(
            Helix(radius=2.0, angular_rate=-0.3, climb_rate=-0.1, center=[1.0, 2.0], z0=5.0, phase=0.7),
            roll=Sinusoid(amplitude=0.4, frequency=0.05, phase=0.3, offset=0.1, rate=0.05),
            pitch=Sinusoid(amplitude=0.6, frequency=0.04, phase=1.0, offset=0.3),
            yaw=Sinusoid(amplitude=0.5, frequency=0.03, offset=1.0, rate=-0.2),
        ),
        [(0.0, 100.0)],
        1e-9,
    ),
    "figure_eight_backwards": lambda: (
        CurveTrajectory(FigureEight(5.0, 3.0, -0.2, [0.0, 0.0, 3.0], 0.5),
                        pitch=Sinusoid(amplitude=1.2, frequency=0.1), yaw_offset=math.pi),
        [(0.0, 60.0)],
        1e-9,
    ),
    "flip": lambda: (
        AttitudeFlip([0.0, 0.0, 5.0], _rot(5), axis=[1.0, 1.0, 0.0], duration=10.0, t_start=2.0,
                     velocity_n=[0.2, 0.0, 0.05]),
        _between([0.0, 2.0, 12.0, 20.0]),
        1e-9,
    ),
    "thrust_anisotropic": lambda: (_thrust_schedule("anisotropic_test_body"), _between([0.0, 3.0, 6.0, 9.0]), 1e-7),
    "thrust_bluerov2": lambda: (_thrust_schedule("bluerov2_heavy"), _between([0.0, 3.0, 6.0, 9.0]), 1e-7),
    "csv_example": lambda: (CsvTrajectory.from_csv(EXAMPLE_CSV), _between(list(np.arange(41.0)), 0.1), 1e-9),
}

_BUILT: dict[str, tuple] = {}


def case(name: str):
    if name not in _BUILT:
        _BUILT[name] = CASES[name]()
    return _BUILT[name]


def sample_times(windows, n: int, seed: int) -> list[float]:
    rng = np.random.default_rng(seed)
    idx = rng.integers(len(windows), size=n)
    return [float(rng.uniform(*windows[i])) for i in idx]


@pytest.mark.parametrize("name", list(CASES))
def test_eq3_kinematics_and_twist_derivative_by_finite_differences(name):
    traj, windows, tol = case(name)
    assert isinstance(traj, Trajectory)
    for t in sample_times(windows, 6, seed=len(name)):
        s = traj.sample(t)
        # R is a rotation to rounding
        assert np.abs(s.R_nr.T @ s.R_nr - np.eye(3)).max() < 1e-12
        assert abs(np.linalg.det(s.R_nr) - 1.0) < 1e-12
        # (a) eq. (3): p_n' = R_nr nu_r0
        dp = fd(lambda u: traj.sample(u).p_n, t)
        assert rel_err(dp, s.R_nr @ s.nu_r0) < tol, (name, t)
        # (b) eq. (3): R_nr^T R_nr' = hat(omega_r), a skew matrix
        A = s.R_nr.T @ fd(lambda u: traj.sample(u).R_nr, t)
        assert np.abs(A + A.T).max() < tol
        assert rel_err(A, hat(s.omega_r)) < tol, (name, t)
        # (c) the returned twist derivatives are the derivatives of the twist
        assert rel_err(fd(lambda u: traj.sample(u).nu_r0, t), s.dnu_r0) < tol, (name, t)
        assert rel_err(fd(lambda u: traj.sample(u).omega_r, t), s.domega_r) < tol, (name, t)


@pytest.mark.parametrize("name", list(CASES))
def test_sample_types_shapes_and_kind(name):
    traj, windows, _ = case(name)
    s = traj.sample(windows[0][0])
    assert isinstance(s, ReferenceSample)
    assert [np.shape(f) for f in s] == [(3,), (3, 3), (3,), (3,), (3,), (3,)]
    assert all(np.asarray(f).dtype == np.float64 and np.all(np.isfinite(f)) for f in s)
    assert traj.kind in {"station_keeping", "constant_twist", "curve", "flip", "thrust_schedule", "csv"}
    assert isinstance(traj.describe(), str) and traj.describe()
    many = sample_many(traj, np.linspace(*windows[0], 5))
    assert many.R_nr.shape == (5, 3, 3) and many.dnu_r0.shape == (5, 3)


@pytest.mark.parametrize("name", ["station_keeping", "screw", "flip", "helix_with_attitude", "csv_example"])
def test_trajectories_are_immutable(name):
    traj, _, _ = case(name)
    field0 = dataclasses.fields(traj)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(traj, field0, None)
    arrays = [v for v in vars(traj).values() if isinstance(v, np.ndarray)]
    for a in arrays:
        with pytest.raises(ValueError):
            a[...] = 0.0


# ---------------------------------------------------------------------------------
# Closed forms
# ---------------------------------------------------------------------------------

def test_circle_has_stated_radius_and_returns_after_one_period():
    center, r, V = np.array([5.0, -2.0, 4.0]), 3.0, 0.5
    for clockwise in (True, False):
        ref = ConstantTwist.circle(center, r, V, heading=0.7, clockwise=clockwise)
        period = 2 * math.pi * r / V
        s0, s1 = ref.sample(0.0), ref.sample(period)
        assert np.abs(s1.p_n - s0.p_n).max() < 1e-12
        assert np.abs(s1.R_nr - s0.R_nr).max() < 1e-12
        for t in np.linspace(0.0, period, 17):
            s = ref.sample(t)
            assert abs(np.linalg.norm(s.p_n[:2] - center[:2]) - r) < 1e-12
            assert abs(s.p_n[2] - center[2]) < 1e-12
            assert abs(np.linalg.norm(s.R_nr @ s.nu_r0) - V) < 1e-12
        # a clockwise (seen from above, NED) circle has a positive yaw rate
        assert np.sign(ref.sample(0.0).omega_r[2]) == (1.0 if clockwise else -1.0)
        # quarter period: heading turned by pi/2 in the stated sense
        yaw = matrix_to_euler_zyx(ref.sample(period / 4).R_nr)[2]
        assert abs(math.remainder(yaw - 0.7 - (1 if clockwise else -1) * math.pi / 2, 2 * math.pi)) < 1e-12


def test_constant_twist_helix_descends_climb_rate_times_t():
    center, r, V, w = np.array([1.0, 2.0, 3.0]), 2.5, 0.4, 0.05
    ref = ConstantTwist.helix(center, r, V, w)
    z0 = ref.sample(0.0).p_n[2]
    assert z0 == pytest.approx(center[2], abs=1e-12)
    for t in (1.0, 17.3, 100.0):
        s = ref.sample(t)
        assert s.p_n[2] - z0 == pytest.approx(w * t, abs=1e-12)
        assert np.linalg.norm(s.p_n[:2] - center[:2]) == pytest.approx(r, abs=1e-12)
        assert s.R_nr[:, 2] == pytest.approx([0.0, 0.0, 1.0], abs=1e-14)  # body z stays down


def test_line_is_straight_at_constant_speed():
    R0 = _rot(7)
    ref = ConstantTwist.line([1.0, 2.0, 3.0], R0, 0.8)
    for t in (0.0, 2.5, 40.0):
        s = ref.sample(t)
        assert s.p_n == pytest.approx(np.array([1.0, 2.0, 3.0]) + 0.8 * t * R0[:, 0], abs=1e-12)
        assert np.abs(s.R_nr - R0).max() < 1e-15


def test_screw_motion_matches_product_of_exponentials_at_integer_steps():
    ref = case("screw")[0]
    g1 = ref.sample(1.0)
    R, p = ref.R0_nr.copy(), ref.p0_n.copy()
    for k in range(1, 6):  # g(k) = g(0) exp(zeta)^k
        p = p + R @ (ref.R0_nr.T @ (g1.p_n - ref.p0_n))
        R = R @ (ref.R0_nr.T @ g1.R_nr)
        s = ref.sample(float(k))
        assert np.abs(s.R_nr - R).max() < 1e-12 and np.abs(s.p_n - p).max() < 1e-11


def test_helix_with_attitude_geometry():
    ref = helix_with_attitude(radius=3.0, speed=0.4, climb_rate=0.05, center=(1.0, -1.0), z0=2.0)
    for t in np.linspace(0.0, 120.0, 13):
        s = ref.sample(t)
        assert np.linalg.norm(s.p_n[:2] - [1.0, -1.0]) == pytest.approx(3.0, abs=1e-12)
        assert s.p_n[2] == pytest.approx(2.0 + 0.05 * t, abs=1e-12)
        v = s.R_nr @ s.nu_r0
        assert np.linalg.norm(v[:2]) == pytest.approx(0.4, abs=1e-12)
        # yaw follows the horizontal tangent
        yaw = matrix_to_euler_zyx(s.R_nr)[2]
        assert abs(math.remainder(yaw - math.atan2(v[1], v[0]), 2 * math.pi)) < 1e-10
    # attitude really changes: roll reaches ~12 deg, pitch ~10 deg
    rpy = np.array([matrix_to_euler_zyx(s) for s in sample_many(ref, np.linspace(0, 100, 401)).R_nr])
    assert np.abs(rpy[:, 0]).max() == pytest.approx(math.radians(12.0), rel=1e-3)
    assert np.abs(rpy[:, 1]).max() == pytest.approx(math.radians(10.0), rel=1e-3)


def test_level_tangent_yaw_has_no_sway():
    ref = CurveTrajectory(FigureEight(6.0, 4.0, 0.1, [0.0, 0.0, 2.0]))
    for t in np.linspace(0.0, 70.0, 29):
        s = ref.sample(t)
        assert abs(s.nu_r0[1]) < 1e-14 and s.nu_r0[0] > 0.0
        assert abs(s.omega_r[0]) < 1e-14 and abs(s.omega_r[1]) < 1e-14


def test_figure_eight_speed_never_vanishes_and_crosses_at_center():
    f = FigureEight(amplitude_x=8.0, amplitude_y=3.0, angular_rate=0.05, center=[1.0, 2.0, 4.0])
    ts = np.linspace(0.0, 2 * math.pi / 0.05, 4001)
    hs = np.array([np.linalg.norm(f.derivatives(t)[1][:2]) for t in ts])
    assert hs.min() > 0.05 * 3.0 * 0.99  # minimum |w| B at cos(wt) = 0
    for k in range(3):
        assert f.derivatives(k * math.pi / 0.05)[0] == pytest.approx([1.0, 2.0, 4.0], abs=1e-12)


def test_flip_is_rest_to_rest_and_ends_exactly_at_R0_exp_pi_axis():
    R0 = _rot(11)
    axis = np.array([0.0, 0.6, 0.8])
    flip = AttitudeFlip([0.0, 0.0, 5.0], R0, axis=axis, duration=8.0, t_start=1.5)
    R_end = R0 @ exp_so3(math.pi * axis)
    for t in (1.5 + 8.0, 12.0, 100.0):
        s = flip.sample(t)
        assert np.abs(s.R_nr - R_end).max() < 1e-12
        assert not np.any(s.omega_r) and not np.any(s.domega_r)
    for t in (0.0, 1.5):
        s = flip.sample(t)
        assert np.abs(s.R_nr - R0).max() < 1e-12
        assert not np.any(s.omega_r) and not np.any(s.domega_r)
    # half way: half the angle, peak rate 35/16 theta_f / T about the axis
    mid = flip.sample(1.5 + 4.0)
    assert np.abs(mid.R_nr - R0 @ exp_so3(0.5 * math.pi * axis)).max() < 1e-12
    assert mid.omega_r == pytest.approx(35.0 / 16.0 * math.pi / 8.0 * axis, abs=1e-12)
    # the rotation is a genuine flip: body z ends opposite when the axis is horizontal
    roll = AttitudeFlip([0.0, 0.0, 5.0], np.eye(3), axis=[1.0, 0.0, 0.0], duration=5.0)
    assert roll.sample(5.0).R_nr[:, 2] == pytest.approx([0.0, 0.0, -1.0], abs=1e-15)


def test_flip_with_translation_moves_in_a_straight_line():
    flip = AttitudeFlip([1.0, 2.0, 3.0], _rot(12), axis=[0, 0, 1], duration=4.0, velocity_n=[0.5, -0.1, 0.2])
    for t in (0.0, 1.3, 2.0, 7.0):
        s = flip.sample(t)
        assert s.p_n == pytest.approx([1.0 + 0.5 * t, 2.0 - 0.1 * t, 3.0 + 0.2 * t], abs=1e-14)
        assert s.R_nr @ s.nu_r0 == pytest.approx([0.5, -0.1, 0.2], abs=1e-14)


def test_thrust_schedule_kinetic_energy_decays_without_thrust():
    p = load_vehicle("anisotropic_test_body")
    neutral = p.replace(volume=p.mass / p.rho, r_B=np.zeros(3))  # W = B, C_B at C_G: no restoring work
    ref = ThrustSchedule(neutral, [0, 0, 0], _rot(13), [0.8, -0.3, 0.2], [0.3, -0.4, 0.5],
                         [(0.0, [0, 0, 0], [0, 0, 0])], duration=20.0)
    ts = np.linspace(0.0, 20.0, 81)
    S = sample_many(ref, ts)
    T = kinetic_energy(S.nu_r0, S.omega_r, neutral)
    assert np.all(np.diff(T) < 0.0)
    assert T[-1] < 0.05 * T[0]
    # dT/dt equals the (negative) drag power: the Munk and Coriolis terms do no work
    dT = np.einsum("ni,ij,nj->n", S.nu_r0, neutral.M, S.dnu_r0) + np.einsum(
        "ni,ij,nj->n", S.omega_r, neutral.J, S.domega_r)
    drag = -np.einsum("ni,ni->n", S.nu_r0, (neutral.linear_damping[:3] + neutral.quadratic_damping[:3]
                                            * np.abs(S.nu_r0)) * S.nu_r0) - np.einsum(
        "ni,ni->n", S.omega_r, (neutral.linear_damping[3:] + neutral.quadratic_damping[3:]
                                * np.abs(S.omega_r)) * S.omega_r)
    assert dT == pytest.approx(drag, rel=1e-9, abs=1e-12)


def test_thrust_schedule_splitting_a_segment_changes_nothing_and_state_is_continuous():
    p = load_vehicle("bluerov2_heavy")
    args = (p, [0, 0, 2], np.eye(3), [0.1, 0, 0], [0, 0, 0.1])
    w = ([15.0, -4.0, 2.0], [0.3, 0.2, -0.4])
    one = ThrustSchedule(*args, [(0.0, *w)], duration=8.0)
    two = ThrustSchedule(*args, [(0.0, *w), (3.3, *w)], duration=8.0)
    for t in (1.0, 3.3, 5.0, 8.0):
        a, b = one.sample(t), two.sample(t)
        for fa, fb in zip(a, b):
            assert np.abs(fa - fb).max() < 1e-8
    # across a real switch the pose and twist are continuous, the twist derivative jumps
    ref = case("thrust_bluerov2")[0]
    before, after = ref.sample(3.0 - 1e-9), ref.sample(3.0)
    assert np.abs(before.p_n - after.p_n).max() < 1e-8
    assert np.abs(before.nu_r0 - after.nu_r0).max() < 1e-8
    assert np.abs(before.dnu_r0 - after.dnu_r0).max() > 0.1


# random knots are sparse for their own turns: the spline warns (SparseTrackWarning), which is right here
@pytest.mark.filterwarnings("ignore::auvtrack.trajectories.csv_track.SparseTrackWarning")
def test_csv_reproduces_knots():
    rng = np.random.default_rng(21)
    t = np.cumsum(rng.uniform(0.5, 1.5, 12))
    p = rng.normal(size=(12, 3)) * 3
    R = np.array([exp_so3(v) for v in np.cumsum(rng.normal(size=(12, 3)) * 0.4, axis=0)])
    ref = CsvTrajectory(t, p, R)
    for i in range(12):
        s = ref.sample(t[i])
        assert np.abs(s.p_n - p[i]).max() < 1e-12
        assert np.abs(s.R_nr - R[i]).max() < 1e-9


def test_csv_of_sampled_screw_motion_recovers_the_body_twist():
    """The RotationSpline frame finding: its rate is the body rate (here constant),
    not the world rate R omega (which rotates)."""
    exact = ConstantTwist([1.0, 2.0, 3.0], _rot(4), [0.4, -0.1, 0.05], [0.1, -0.05, 0.3])
    ts = np.arange(0.0, 20.0 + 1e-9, 0.25)
    S = sample_many(exact, ts)
    ref = CsvTrajectory(ts, S.p_n, S.R_nr)
    worst_world = 0.0
    for t in np.linspace(2.0, 18.0, 23):
        e, s = exact.sample(t), ref.sample(t)
        assert rel_err(s.p_n, e.p_n) < 1e-4
        assert np.linalg.norm(s.omega_r - e.omega_r) < 1e-3 * np.linalg.norm(e.omega_r)
        assert np.linalg.norm(s.nu_r0 - e.nu_r0) < 1e-3 * np.linalg.norm(e.nu_r0)
        assert np.linalg.norm(s.domega_r) < 1e-3 and np.linalg.norm(s.dnu_r0) < 1e-3
        worst_world = max(worst_world, np.linalg.norm(s.R_nr @ e.omega_r - s.omega_r))
    assert worst_world > 0.05  # body and world rates really differ on this track


def test_csv_agrees_with_constant_twist_helix():
    exact = ConstantTwist.helix([0.0, 0.0, 2.0], 3.0, 0.4, 0.05)
    ts = np.arange(0.0, 40.0 + 1e-9, 0.25)
    S = sample_many(exact, ts)
    ref = CsvTrajectory(ts, S.p_n, S.R_nr)
    for t in np.linspace(3.0, 37.0, 18):
        e, s = exact.sample(t), ref.sample(t)
        for name in ("nu_r0", "omega_r"):
            a, b = getattr(s, name), getattr(e, name)
            assert np.linalg.norm(a - b) < 1e-3 * np.linalg.norm(b), name


def test_csv_file_formats_agree(tmp_path):
    ref = CsvTrajectory.from_csv(EXAMPLE_CSV)
    assert ref.t.size == 41 and ref.t_start == 0.0 and ref.t_end == 40.0
    rpy = np.degrees(matrix_to_euler_zyx(ref.R_nr))
    q = matrix_to_quat_wxyz(ref.R_nr) * 3.0  # un-normalised on purpose
    euler_file, quat_file = tmp_path / "euler.csv", tmp_path / "quat.csv"
    with open(euler_file, "w") as fh:
        fh.write("# comment line\nyaw_deg, t, x, y, z, roll_deg, pitch_deg\n")
        for i in range(41):
            fh.write(",".join(repr(float(v)) for v in (rpy[i, 2], ref.t[i], *ref.p_n[i], rpy[i, 0], rpy[i, 1])) + "\n\n")
    with open(quat_file, "w") as fh:
        fh.write("t,x,y,z,qw,qx,qy,qz\n")
        for i in range(41):
            fh.write(",".join(repr(float(v)) for v in (ref.t[i], *ref.p_n[i], *q[i])) + "\n")
    for other in (CsvTrajectory.from_csv(euler_file), CsvTrajectory.from_csv(quat_file)):
        for t in (0.0, 13.7, 40.0):
            for fa, fb in zip(ref.sample(t), other.sample(t)):
                assert np.abs(fa - fb).max() < 1e-9


# ---------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------

def _bad_flip(**kw):
    base = dict(p0_n=[0, 0, 0], R0_nr=np.eye(3), axis=[1, 0, 0], duration=5.0)
    base.update(kw)
    return AttitudeFlip(**base)


def _bad_thrust(schedule, duration=5.0, **kw):
    base = dict(params=load_vehicle("bluerov2_heavy"), p0_n=[0, 0, 0], R0_nr=np.eye(3), nu0=[0, 0, 0],
                omega0=[0, 0, 0], schedule=schedule, duration=duration)
    base.update(kw)
    return ThrustSchedule(**base)


_Z = [0.0, 0.0, 0.0]

BAD_INPUTS = [
    (lambda: StationKeeping([0, 0]), r"p_n: expected shape \(3,\)"),
    (lambda: StationKeeping([0, 0, np.nan]), r"p_n: expected 3 finite numbers"),
    (lambda: StationKeeping([0, 0, 0], np.diag([1.0, 1.0, -1.0])), r"R_nr: expected a 3x3 rotation"),
    (lambda: StationKeeping([0, 0, 0], 2 * np.eye(3)), r"R_nr: expected a 3x3 rotation"),
    (lambda: ConstantTwist([0, 0, 0], np.eye(3), [1, 0], _Z), r"nu_r0: expected shape"),
    (lambda: ConstantTwist.circle(_Z, -1.0, 0.5), r"radius: expected a positive finite number, got -1.0"),
    (lambda: ConstantTwist.circle(_Z, 2.0, 0.0), r"speed: expected a non-zero finite number, got 0.0"),
    (lambda: ConstantTwist.helix(_Z, 2.0, 0.5, float("inf")), r"climb_rate: expected a finite number"),
    (lambda: Helix(radius=0.0, angular_rate=0.1), r"radius: expected a positive finite number, got 0.0"),
    (lambda: Helix(radius=1.0, angular_rate=0.0), r"angular_rate: expected a non-zero"),
    (lambda: Helix(radius=1.0, angular_rate=0.1, center=[0, 0, 0]), r"center: expected shape \(2,\)"),
    (lambda: FigureEight(-1.0, 2.0, 0.1), r"amplitude_x: expected a positive"),
    (lambda: FigureEight(1.0, 2.0, 0.1, depth_amplitude="deep"), r"depth_amplitude: expected a finite number"),
    (lambda: Sinusoid(amplitude=0.1, frequency=-1.0), r"frequency: expected a non-negative"),
    (lambda: CurveTrajectory(Helix(1.0, 0.1), pitch=Sinusoid(amplitude=math.radians(81.0))),
     r"pitch: expected \|offset\| \+ \|amplitude\| < 1.396 rad"),
    (lambda: CurveTrajectory(Helix(1.0, 0.1), pitch=Sinusoid(amplitude=0.7, offset=0.7)), r"pitch: expected"),
    (lambda: CurveTrajectory(Helix(1.0, 0.1), pitch=Sinusoid(rate=0.01)), r"pitch: expected .* rate = 0"),
    (lambda: CurveTrajectory("helix"), r"curve: expected a PositionCurve"),
    (lambda: CurveTrajectory(Helix(1.0, 0.1), yaw=Sinusoid(), yaw_offset=1.0), r"yaw_offset: expected 0"),
    (lambda: helix_with_attitude(pitch_amplitude=math.radians(85.0)), r"pitch: expected"),
    (lambda: helix_with_attitude(speed=-0.3), r"speed: expected a positive finite number, got -0.3"),
    (lambda: _bad_flip(axis=[0, 0, 0]), r"axis: expected a non-zero direction"),
    (lambda: _bad_flip(duration=0.0), r"duration: expected a positive finite number, got 0.0"),
    (lambda: _bad_flip(theta_final=float("nan")), r"theta_final: expected a finite number"),
    (lambda: _bad_thrust([(0.0, [1, 0, 0], _Z), (0.0, _Z, _Z)]), r"schedule\[1\].t: expected strictly increasing"),
    (lambda: _bad_thrust([(0.0, _Z, _Z), (2.0, _Z, _Z), (1.0, _Z, _Z)]), r"schedule\[2\].t: expected strictly"),
    (lambda: _bad_thrust([(1.0, _Z, _Z)]), r"schedule\[0\].t: expected the first switch time to be 0.0"),
    (lambda: _bad_thrust([(0.0, [1, 0], _Z)]), r"schedule\[0\].force_b: expected shape \(3,\)"),
    (lambda: _bad_thrust([(0.0, _Z, [1, 0, 0, 0])]), r"schedule\[0\].torque_b: expected shape \(3,\)"),
    (lambda: _bad_thrust([(0.0, _Z)]), r"schedule\[0\]: expected \(t, force_b\(3\), torque_b\(3\)\)"),
    (lambda: _bad_thrust([]), r"schedule: expected at least one"),
    (lambda: _bad_thrust([(0.0, _Z, _Z), (6.0, _Z, _Z)]), r"schedule\[1\].t: expected a switch time below"),
    (lambda: _bad_thrust([(0.0, _Z, _Z)], duration=-1.0), r"duration: expected a positive"),
    (lambda: _bad_thrust([(0.0, _Z, _Z)], params="bluerov2"), r"params: expected a VehicleParams"),
    (lambda: _bad_thrust([(0.0, _Z, _Z)], nu0=[0, 0]), r"nu0: expected shape \(3,\)"),
    (lambda: CsvTrajectory([0.0, 1.0, 2.0], np.zeros((3, 3)), np.tile(np.eye(3), (3, 1, 1))),
     r"t: expected at least 4 knot times"),
    (lambda: CsvTrajectory([0.0, 1.0, 1.0, 2.0], np.zeros((4, 3)), np.tile(np.eye(3), (4, 1, 1))),
     r"t: expected strictly increasing times, got t\[2\]=1.0 after t\[1\]=1.0"),
    (lambda: CsvTrajectory([0.0, 1.0, 2.0, 3.0], np.zeros((4, 2)), np.tile(np.eye(3), (4, 1, 1))),
     r"p_n: expected shape \(4, 3\)"),
    (lambda: CsvTrajectory([0.0, 1.0, 2.0, 3.0], np.full((4, 3), np.inf), np.tile(np.eye(3), (4, 1, 1))),
     r"p_n: expected finite positions"),
    (lambda: CsvTrajectory([0.0, 1.0, 2.0, 3.0], np.zeros((4, 3)), np.tile(2 * np.eye(3), (4, 1, 1))),
     r"R_nr: expected rotation matrices"),
    (lambda: CsvTrajectory([0.0, 1.0, 2.0, 3.0], np.zeros((4, 3)),
                           np.stack([np.eye(3), np.eye(3), rot_z(3.0), rot_z(3.0)])),
     r"R_nr: expected consecutive attitudes less than 2.827 rad apart"),
]


@pytest.mark.parametrize("make, match", BAD_INPUTS, ids=[m for _, m in BAD_INPUTS])
def test_bad_inputs_raise_config_error_naming_the_field(make, match):
    with pytest.raises(ConfigError, match=match):
        make()


@pytest.mark.parametrize("t", [-0.1, 9.01])
def test_thrust_schedule_query_outside_range(t):
    with pytest.raises(ConfigError, match=r"t: expected a time in \[0, 9\] s"):
        case("thrust_anisotropic")[0].sample(t)
    # NaN: refused by the guard of every trajectory (trajectories.base), see tests/test_sample_guard.py
    with pytest.raises(ConfigError, match=r"ThrustSchedule\.sample: t: expected a finite time in s, got nan"):
        case("thrust_anisotropic")[0].sample(float("nan"))


@pytest.mark.parametrize("t", [-1e-6, 40.5])
def test_csv_query_outside_range(t):
    with pytest.raises(ConfigError, match=r"t: expected a time in \[0, 40\] s"):
        case("csv_example")[0].sample(t)


def _write(tmp_path, text: str) -> Path:
    path = tmp_path / "track.csv"
    path.write_text(text)
    return path


_ROWS = "".join(f"{i},{i},0,1,1,0,0,0\n" for i in range(5))

BAD_FILES = [
    ("t,x,y,z,qw,qx,qy,qz,speed\n" + "".join(f"{i},{i},0,1,1,0,0,0,1\n" for i in range(5)),
     r"unknown column\(s\) \['speed'\]"),
    ("t,x,y,qw,qx,qy,qz\n" + "".join(f"{i},{i},0,1,0,0,0\n" for i in range(5)), r"missing required column\(s\) \['z'\]"),
    ("t,x,y,z,qw,qx,qy\n" + "".join(f"{i},{i},0,1,1,0,0\n" for i in range(5)), r"missing attitude column\(s\) \['qz'\]"),
    ("t,x,y,z\n" + "".join(f"{i},{i},0,1\n" for i in range(5)), r"expected attitude columns"),
    ("t,x,y,z,qw,qx,qy,qz,yaw_deg\n" + "".join(f"{i},{i},0,1,1,0,0,0,0\n" for i in range(5)), r"got both"),
    ("t,x,y,z,qw,qx,qy,qz\n" + _ROWS.replace("2,2,0,1,1,0,0,0", "2,2,0,1,0,0,0,0"),
     r"data row 3: qw, qx, qy, qz: expected a non-zero quaternion"),
    ("t,x,y,z,qw,qx,qy,qz\n" + _ROWS.replace("3,3,0,1", "3,3,zero,1"), r"data row 4, column y: expected a number"),
    ("t,x,y,z,qw,qx,qy,qz\n" + _ROWS.replace("3,3,0,1", "3,3,nan,1"), r"data row 4, column y: expected a finite"),
    ("t,x,y,z,qw,qx,qy,qz\n" + _ROWS.replace("4,4,0,1,1,0,0,0", "4,4,0,1,1,0,0"), r"data row 5: expected 8 values"),
    ("t,x,y,z,qw,qx,qy,qz\n" + _ROWS.replace("4,4,", "3,4,"), r"t: expected strictly increasing"),
    ("t,x,y,z,qw,qx,qy,qz\n" + "".join(f"{i},{i},0,1,1,0,0,0\n" for i in range(3)), r"expected at least 4 data rows"),
    ("t,t,x,y,z,qw,qx,qy,qz\n" + "".join(f"{i},{i},{i},0,1,1,0,0,0\n" for i in range(5)), r"duplicates \['t'\]"),
    ("", r"expected a header row"),
]


@pytest.mark.parametrize("text, match", BAD_FILES, ids=[m for _, m in BAD_FILES])
def test_bad_csv_files(tmp_path, text, match):
    with pytest.raises(ConfigError, match=match):
        CsvTrajectory.from_csv(_write(tmp_path, text))


def test_missing_csv_file(tmp_path):
    from auvtrack.errors import InputFileError  # a file that cannot be read: exit 4 in the CLI

    with pytest.raises(InputFileError, match=r"path: expected a readable CSV file.*nope\.csv.*does not exist"):
        CsvTrajectory.from_csv(tmp_path / "nope.csv")


def test_good_minimal_csv_normalises_quaternions(tmp_path):
    text = "t,x,y,z,qw,qx,qy,qz\n" + "".join(f"{i},{i},0,1,2,0,0,0\n" for i in range(5))
    ref = CsvTrajectory.from_csv(_write(tmp_path, text))
    s = ref.sample(2.5)
    assert np.abs(s.R_nr - np.eye(3)).max() < 1e-15
    assert s.nu_r0 == pytest.approx([1.0, 0.0, 0.0], abs=1e-12)


def test_tangent_yaw_undefined_for_vertical_path():
    ref = CurveTrajectory(Helix(radius=1.0, angular_rate=0.1), yaw=None)
    ref.sample(1.0)  # fine

    class Vertical(Helix):
        def derivatives(self, t):
            return np.array([0, 0, t]), np.array([0.0, 0.0, 1.0]), np.zeros(3), np.zeros(3)

    with pytest.raises(ConfigError, match=r"yaw: the path tangent is undefined"):
        CurveTrajectory(Vertical(radius=1.0, angular_rate=0.1)).sample(1.0)
    # a prescribed yaw makes it valid
    s = CurveTrajectory(Vertical(radius=1.0, angular_rate=0.1), yaw=Sinusoid(offset=0.5)).sample(1.0)
    assert s.R_nr @ s.nu_r0 == pytest.approx([0.0, 0.0, 1.0], abs=1e-15)
