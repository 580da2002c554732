"""Tests of waypoint missions, the lawnmower survey, their thrust-feasibility check and
the CSV tracks' sparse-row handling.

Finite differences use the 4th-order central stencil of tests/test_trajectories.py with
h = 1e-3 s; sample times keep the stencil 0.01 s off segment joins and ramp ends (where
the third derivative of the path jumps by design: the law needs only continuity of the
twist and of its derivative, checked separately across every join).
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from auvtrack.errors import ConfigError
from auvtrack.geometry import euler_zyx_to_matrix, hat, rot_z
from auvtrack.models import load_vehicle
from auvtrack.sim.scenario import build_run, load_scenario, parse_scenario, run_scenario
from auvtrack.trajectories import (CsvTrajectory, WaypointMission, attitudes_from_headings, lawnmower_waypoints,
                                   survey)
from auvtrack.trajectories.waypoints import blend_geometry

H = 1e-3
SQUARE = [[0.0, 0.0, 2.0], [10.0, 0.0, 2.0], [12.0, 8.0, 3.0], [2.0, 10.0, 3.0], [-3.0, 4.0, 2.5]]


def fd(f, t, h=H):
    return (f(t - 2 * h) - 8 * f(t - h) + 8 * f(t + h) - f(t + 2 * h)) / (12 * h)


def rel_err(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


def _polyline_distance(points: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Distance of each point (m, 3) to the polyline through W (n, 3)."""
    a, b = W[:-1], W[1:]
    ab = b - a
    t = np.clip(np.einsum("mkj,kj->mk", points[:, None, :] - a[None], ab) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    closest = a[None] + t[..., None] * ab[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=2).min(axis=1)


MISSIONS = {
    "path": lambda: WaypointMission(SQUARE, max_speed=0.6, max_acceleration=0.08, tolerance=0.4),
    "path_radius_speeds": lambda: WaypointMission(SQUARE, max_speed=0.6, max_acceleration=0.08, tolerance=0.6,
                                                  turn_radius=1.0, speeds=[0.5, 0.3, 0.6, 0.4],
                                                  max_yaw_rate=math.radians(10), yaw=0.3),
    "fixed": lambda: WaypointMission(SQUARE, max_speed=0.5, max_acceleration=0.05, tolerance=0.3, heading="fixed",
                                     yaw=1.0),
    "towards": lambda: WaypointMission(SQUARE, max_speed=0.5, max_acceleration=0.05, tolerance=0.3,
                                       heading="towards", look_at=[5.0, 4.0]),
    "waypoints": lambda: WaypointMission(
        SQUARE, max_speed=0.5, max_acceleration=0.05, tolerance=0.3, heading="waypoints",
        attitudes=euler_zyx_to_matrix(np.radians([[0, 0, 0], [10, -5, 60], [0, 5, 120], [-10, 0, 200],
                                                  [0, 0, 250]]))),
    "collinear_speeds": lambda: WaypointMission([[0, 0, 1], [5, 0, 1], [10, 0, 1], [10, 5, 1]], max_speed=0.5,
                                                max_acceleration=0.05, tolerance=0.3, speeds=[0.5, 0.2, 0.4]),
    "survey": lambda: survey([0.0, 0.0], 20.0, 20.0, 4.0, 3.0, max_speed=0.5, max_acceleration=0.1, tolerance=0.5,
                             turn_radius=1.0, orientation=0.4),
}
_BUILT: dict = {}


def mission(name):
    if name not in _BUILT:
        _BUILT[name] = MISSIONS[name]()
    return _BUILT[name]


def _breaks(m: WaypointMission) -> np.ndarray:
    """Every time where a higher derivative may jump: segment joins, ramp ends, waypoint passes."""
    return np.unique(np.r_[[tm.t0 for tm in m._timing], m.t_end, m.waypoint_times])


def _smooth_times(m, n, seed):
    rng = np.random.default_rng(seed)
    br = _breaks(m)
    out = []
    while len(out) < n:
        t = float(rng.uniform(0.02, m.t_end + 5.0))
        if np.min(np.abs(br - t)) > 0.01:
            out.append(t)
    return out


@pytest.mark.parametrize("name", list(MISSIONS))
def test_passes_within_tolerance_of_every_waypoint(name):
    m = mission(name)
    ts = np.linspace(0.0, m.t_end, int(m.t_end / 0.02))
    P = np.array([m.sample(t).p_n for t in ts])
    miss = np.array([np.linalg.norm(P - w, axis=1).min() for w in m.waypoints])
    assert np.all(miss <= m.tolerance + 1e-3), miss  # sampled at 0.02 s * 0.6 m/s: 0.012 m grid
    assert np.all(m.corner_deviation <= m.tolerance * (1 + 1e-12))
    np.testing.assert_allclose(m.sample(0.0).p_n, m.waypoints[0], atol=1e-12)
    np.testing.assert_allclose(m.sample(m.t_end).p_n, m.waypoints[-1], atol=1e-9)
    # the apex (closest point) is reached at waypoint_times and its distance is corner_deviation
    for j, t in enumerate(m.waypoint_times):
        assert abs(np.linalg.norm(m.sample(t).p_n - m.waypoints[j]) - m.corner_deviation[j]) < 1e-6


@pytest.mark.parametrize("name", list(MISSIONS))
def test_max_deviation_from_polygon_is_within_tolerance(name):
    m = mission(name)
    ts = np.linspace(0.0, m.t_end, 4000)
    P = np.array([m.sample(t).p_n for t in ts])
    dist = _polyline_distance(P, m.waypoints)
    assert dist.max() <= m.tolerance * (1 + 1e-9)
    assert dist.max() <= m.corner_deviation.max() + 1e-9


@pytest.mark.parametrize("name", list(MISSIONS))
def test_derivatives_match_finite_differences(name):
    m = mission(name)
    for t in _smooth_times(m, 12, seed=len(name)):
        s = m.sample(t)
        assert np.abs(s.R_nr.T @ s.R_nr - np.eye(3)).max() < 1e-12
        assert rel_err(fd(lambda u: m.sample(u).p_n, t), s.R_nr @ s.nu_r0) < 1e-8, t  # p' = R nu_r0
        dR = fd(lambda u: m.sample(u).R_nr, t)
        assert rel_err(s.R_nr.T @ dR, hat(s.omega_r)) < 1e-8, t  # R' = R hat(Omega_r)
        assert rel_err(fd(lambda u: m.sample(u).nu_r0, t), s.dnu_r0) < 1e-8, t
        assert rel_err(fd(lambda u: m.sample(u).omega_r, t), s.domega_r) < 1e-8, t


@pytest.mark.parametrize("name", list(MISSIONS))
def test_twist_and_twist_derivative_are_continuous_across_joins(name):
    m = mission(name)
    eps = 1e-7
    for t in _breaks(m):
        if t <= eps:
            continue
        a, b = m.sample(t - eps), m.sample(t + eps)
        for field in ("p_n", "nu_r0", "omega_r", "dnu_r0", "domega_r"):
            # a jump would show as O(1); a continuous field moves by O(eps * next derivative)
            assert np.abs(getattr(a, field) - getattr(b, field)).max() < 1e-5, (name, t, field)
        assert np.abs(a.R_nr - b.R_nr).max() < 1e-5


@pytest.mark.parametrize("name", list(MISSIONS))
def test_speed_and_acceleration_limits(name):
    m = mission(name)
    ts = np.linspace(0.0, m.t_end + 2.0, 6000)
    speed, acc, lat = [], [], []
    for t in ts:
        s = m.sample(t)
        v = s.R_nr @ s.nu_r0
        a = s.R_nr @ (s.dnu_r0 + np.cross(s.omega_r, s.nu_r0))  # p'' in NED
        speed.append(np.linalg.norm(v))
        along = a @ v / max(np.linalg.norm(v), 1e-12)
        acc.append(abs(along))
        lat.append(np.linalg.norm(a - along * v / max(np.linalg.norm(v), 1e-12)))
    assert max(speed) <= m.max_speed * (1 + 1e-9)
    assert max(acc) <= m.max_acceleration * (1 + 1e-6)
    assert max(lat) <= m.max_lateral_acceleration * (1 + 1e-6)
    assert m.sample(m.t_end + 10.0).nu_r0 @ m.sample(m.t_end + 10.0).nu_r0 == 0.0


def test_per_leg_speeds_and_yaw_rate_limit():
    m = mission("path_radius_speeds")
    for seg, (a, b) in zip(m.segments, m.segment_times()):
        ts = np.linspace(a, b, 50)
        v = max(np.linalg.norm(m.sample(t).nu_r0) for t in ts)
        if seg.startswith("leg"):
            i = int(seg.split()[1])
            assert v <= m.speeds[i] * (1 + 1e-9)
        w = max(abs(m.sample(t).omega_r[2]) for t in ts)
        assert w <= math.radians(10) * (1 + 1e-6)


def test_turn_radius_gives_the_minimum_radius_of_curvature():
    m = mission("path_radius_speeds")
    kmax = 0.0
    for t in np.linspace(0.0, m.t_end, 8000):
        s = m.sample(t)
        v = np.linalg.norm(s.nu_r0)
        if v > 1e-3:
            a = s.dnu_r0 + np.cross(s.omega_r, s.nu_r0)
            kmax = max(kmax, np.linalg.norm(np.cross(s.nu_r0, a)) / v**3)  # kappa = |v x a| / |v|^3
    assert 1.0 / kmax >= 1.0 * (1 - 1e-4)
    assert 1.0 / kmax <= 1.0 * (1 + 1e-2)


def test_heading_modes():
    m = mission("path")
    for t in _smooth_times(m, 20, seed=1):
        s = m.sample(t)
        v = s.R_nr @ s.nu_r0
        if np.linalg.norm(v[:2]) > 1e-3:  # yaw along the horizontal velocity, level
            assert abs(math.atan2(v[1], v[0]) - math.atan2(s.R_nr[1, 0], s.R_nr[0, 0])) % (2 * math.pi) < 1e-6
        assert abs(s.R_nr[2, 2] - 1.0) < 1e-12
    f = mission("fixed")
    np.testing.assert_allclose(f.sample(37.0).R_nr, rot_z(1.0), atol=1e-15)
    tw = mission("towards")
    for t in (3.0, 50.0, 101.0):
        s = tw.sample(t)
        x = s.R_nr[:2, 0]
        d = np.array([5.0, 4.0]) - s.p_n[:2]
        assert abs(x @ d / np.linalg.norm(d) - 1.0) < 1e-12
    wp = mission("waypoints")
    for j, t in enumerate(wp.waypoint_times):
        np.testing.assert_allclose(wp.sample(t).R_nr, wp.attitudes[j], atol=1e-9)
        np.testing.assert_allclose(wp.sample(t).omega_r, 0.0, atol=1e-9)
    R = attitudes_from_headings([0.0, 1.0])
    np.testing.assert_allclose(R[1], rot_z(1.0))


def test_blend_geometry_matches_quadrature():
    from scipy.integrate import quad

    for delta in (0.2, math.pi / 2, 2.5):
        th = lambda u: delta * (10 * u**3 - 15 * u**4 + 6 * u**5)  # noqa: E731
        A = quad(lambda u: math.cos(th(u)), 0, 1, epsabs=1e-14)[0]
        cx = quad(lambda u: math.cos(th(u)), 0, 0.5, epsabs=1e-14)[0]
        cy = quad(lambda u: math.sin(th(u)), 0, 0.5, epsabs=1e-14)[0]
        d, dev = blend_geometry(delta)
        assert abs(d - A / (1 + math.cos(delta))) < 1e-13
        assert abs(dev - math.hypot(cx - d, cy)) < 1e-13


def test_lawnmower_waypoints():
    W = lawnmower_waypoints([1.0, 2.0], 10.0, 10.0, 2.0, 4.0)
    assert W.shape == (12, 3)
    np.testing.assert_allclose(W[:4, :2], [[1, 2], [11, 2], [11, 4], [1, 4]])
    assert np.all(W[:, 2] == 4.0)
    Wp = lawnmower_waypoints([0.0, 0.0], 10.0, 4.0, 2.0, 0.0, orientation=math.pi / 2, side=-1)
    np.testing.assert_allclose(Wp[1, :2], [0.0, 10.0], atol=1e-12)
    np.testing.assert_allclose(Wp[2, :2], [2.0, 10.0], atol=1e-12)  # port of east-going lines is north


@pytest.mark.parametrize("kwargs, match", [
    (dict(waypoints=[[0, 0, 0]]), r"waypoints: expected shape \(n, 3\) with n >= 2"),
    (dict(waypoints=[[0, 0, 0], [0, 0, 0]]), r"waypoints: waypoint 1 repeats waypoint 0"),
    (dict(waypoints=[[0, 0, 0], [10, 0, 0], [0, 0.1, 0]]), r"waypoints: the turn at waypoint 1 is 179"),
    (dict(max_speed=0.0), r"max_speed"),
    (dict(max_acceleration=-1.0), r"max_acceleration"),
    (dict(tolerance=float("nan")), r"tolerance"),
    (dict(turn_radius=5.0), r"turn_radius: 5 m makes the turn at waypoint 1 .* expected turn_radius <="),
    (dict(turn_radius=1.5, tolerance=5.0), r"turn_radius: 1.5 m .* more than half of the adjacent leg"),
    (dict(speeds=[1.0]), r"speeds: expected one speed per leg"),
    (dict(speeds=[1.0, -1.0]), r"speeds: expected positive"),
    (dict(heading="north"), r"heading: expected one of"),
    (dict(heading="towards"), r"look_at: heading = 'towards' needs"),
    (dict(heading="towards", look_at=[2.5, 0.0]), r"look_at: .* from the path"),
    (dict(look_at=[5.0, 0.0]), r"look_at: only used with heading = 'towards'"),
    (dict(heading="waypoints"), r"attitudes: heading = 'waypoints' needs"),
    (dict(heading="waypoints", attitudes=np.eye(3)[None].repeat(2, 0)), r"attitudes: expected shape \(3, 3, 3\)"),
    (dict(waypoints=[[0, 0, 0], [0, 0, 5], [5, 0, 5]]), r"heading: 'path' .* undefined on leg 0"),
])
def test_bad_mission_inputs_name_the_key(kwargs, match):
    base = dict(waypoints=[[0, 0, 0], [5, 0, 0], [5, 5, 0]], max_speed=0.5, max_acceleration=0.1, tolerance=0.5)
    with pytest.raises(ConfigError, match=match):
        WaypointMission(**{**base, **kwargs})


# ---------------------------------------------------------------------------------
# Thrust feasibility against a run with thrusters
# ---------------------------------------------------------------------------------

def _scenario(trajectory: str, duration: float = 60.0, extra: str = "") -> str:
    return f"""
[scenario]
name = "mission_test"
[vehicle]
name = "bluerov2_heavy"
[trajectory]
{trajectory}
[controller]
K = [1.0, 1.5, 2.0]
L_nu = 30.0
L_omega = 1.5
N = 15.0
[initial]
frame = "reference"
[simulation]
duration = {duration}
dt = 0.005
control_rate_hz = 100.0
record_dt = 0.1
{extra}
"""


RECT = 'type = "waypoints"\npositions = [[0, 0, 2], [12, 0, 2], [12, 6, 2], [0, 6, 2]]\n' \
       'max_acceleration = 0.2\ntolerance = 0.5\nturn_radius = 1.0\nthrust_margin = 1.0\n'


def test_feasibility_check_flags_a_too_fast_mission_before_running():
    with pytest.raises(ConfigError, match=r"trajectory\.max_speed / max_acceleration: infeasible mission: .*"
                                          r"leg 0 \(waypoint 0 -> 1\) \(t = 0\.0-.* s\): at t = .* 1\.08 times"):
        run_scenario(parse_scenario(_scenario(RECT + "max_speed = 0.95\n")))


@pytest.mark.slow
@pytest.mark.parametrize("speed, feasible", [(0.85, True), (0.95, False)])
def test_feasibility_check_agrees_with_a_run_with_thrusters(speed, feasible):
    m = WaypointMission([[0, 0, 2], [12, 0, 2], [12, 6, 2], [0, 6, 2]], max_speed=speed, max_acceleration=0.2,
                        tolerance=0.5, turn_radius=1.0)
    report = m.feasibility(load_vehicle("bluerov2_heavy"))
    assert report.feasible is feasible
    assert (report.peak_ratio < 1.0) is feasible
    sc = parse_scenario(_scenario(RECT + f"max_speed = {speed}\ncheck_feasibility = false\n", duration=55.0))
    use = run_scenario(sc).summary().thrusters
    assert use.demand_exceeded is not feasible
    if feasible:
        assert use.peak_use < 1.0
    else:  # saturated where the check said: on the long legs
        assert use.saturated_fraction > 0.05


def test_bundled_survey_scenario_is_checked_and_feasible():
    sc = load_scenario("survey")
    m = sc.trajectory.build({"vehicle": load_vehicle("bluerov2_heavy"), "duration": 330.0, "folder": "."})
    assert m.waypoints.shape == (12, 3)  # six lines
    assert m.corner_deviation.max() <= 0.5
    assert m.t_end <= sc.simulation.duration
    assert m.feasibility(load_vehicle("bluerov2_heavy"), margin=0.8).feasible


@pytest.mark.slow
def test_bundled_survey_scenario_converges():
    res = run_scenario(load_scenario("survey"))
    s = res.summary()
    assert s.converged and s.status == "completed"
    assert s.final_position_error < 1e-3 and s.final_attitude_error_deg < 1e-3
    assert not s.thrusters.demand_exceeded and s.thrusters.peak_use < 0.8
    late = np.asarray(res.position_error)[res.t > 20.0]
    assert late.max() < 0.06  # after the initial error decays (measured 0.041 m: the thrusters' 0.1 s lag in ramps)
    assert s.settling_time is not None and s.settling_time < 20.0


# ---------------------------------------------------------------------------------
# The thrust check with a known constant current, and with ideal actuation
# ---------------------------------------------------------------------------------

CURRENT = '[current]\ntype = "constant"\nvelocity = [-0.2, 0.0, 0.0]\n'  # 0.2 m/s flowing south


def test_reference_wrench_in_a_current_is_the_inverse_of_the_plant():
    """With a known constant current the feed-forward makes the plant (errata: drag on the
    velocity relative to the water) follow the reference exactly; zero current = still water."""
    from auvtrack.control.baselines import reference_wrench
    from auvtrack.models.plant import body_accelerations, drag_force

    rov = load_vehicle("bluerov2_heavy")
    m = MISSIONS["waypoints"]()
    v_c = np.array([0.15, -0.1, 0.02])
    for t in np.linspace(0.0, m.t_end, 23):
        r = m.sample(float(t))
        f0, t0 = reference_wrench(r, rov)
        fz, tz = reference_wrench(r, rov, np.zeros(3))
        assert rel_err(fz, f0) < 1e-12 and rel_err(tz, t0) < 1e-12
        f, tq = reference_wrench(r, rov, v_c)
        a_nu, a_om = body_accelerations(r.R_nr, r.nu_r0, r.omega_r, f, tq, rov, v_c, None)
        assert rel_err(a_nu, r.dnu_r0) < 1e-12 and rel_err(a_om, r.domega_r) < 1e-12
    # on a straight at cruise speed (no acceleration, level, no rotation) the extra force is
    # exactly the change of drag from the ground to the relative velocity
    line = WaypointMission([[0, 0, 2], [30, 0, 2]], max_speed=0.5, max_acceleration=0.1, tolerance=0.5)
    r = line.sample(0.5 * line.t_end)
    assert np.abs(r.dnu_r0).max() < 1e-12 and np.abs(r.omega_r).max() < 1e-12
    f0, _ = reference_wrench(r, rov)
    f, _ = reference_wrench(r, rov, v_c)
    nu_rel = r.nu_r0 - r.R_nr.T @ v_c
    np.testing.assert_allclose(f - f0, -(drag_force(nu_rel, rov) - drag_force(r.nu_r0, rov)), atol=1e-12)


def test_feasibility_check_accounts_for_a_known_constant_current():
    """0.75 m/s round the rectangle fits in still water (0.69 of the reach); against a
    0.2 m/s current the northbound leg needs 1.08 of it and the southbound one less."""
    rov = load_vehicle("bluerov2_heavy")
    m = WaypointMission([[0, 0, 2], [12, 0, 2], [12, 6, 2], [0, 6, 2]], max_speed=0.75, max_acceleration=0.2,
                        tolerance=0.5, turn_radius=1.0)
    still = m.feasibility(rov)
    cur = m.feasibility(rov, current=[-0.2, 0.0, 0.0])
    assert still.feasible and still.current is None and 0.6 < still.peak_ratio < 0.75
    assert not cur.feasible and cur.current == (-0.2, 0.0, 0.0)
    assert [s.label for s in cur.infeasible] == ["leg 0 (waypoint 0 -> 1)"]
    legs = {s.label: (a, s.ratio) for a, s in zip(still.segments, cur.segments)}
    assert legs["leg 0 (waypoint 0 -> 1)"][1] > 1.05 > legs["leg 0 (waypoint 0 -> 1)"][0].ratio
    assert legs["leg 2 (waypoint 2 -> 3)"][1] < 0.7 * legs["leg 2 (waypoint 2 -> 3)"][0].ratio  # with the current
    with pytest.raises(ConfigError, match=r"infeasible mission: the reference needs more than 100 % of the thrust of "
                                          r"bluerov2_heavy in the current \(-0\.2, 0, 0\) m/s NED on 1 segment\(s\): "
                                          r"leg 0 \(waypoint 0 -> 1\)"):
        run_scenario(parse_scenario(_scenario(RECT + "max_speed = 0.75\n", extra=CURRENT)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # still water: checked, feasible, nothing said
        build_run(parse_scenario(_scenario(RECT + "max_speed = 0.75\n")))


@pytest.mark.slow
def test_feasibility_in_a_current_agrees_with_a_run_with_thrusters():
    """The flagged leg is where the run (current known to nobody but the observer) saturates first."""
    sc = parse_scenario(_scenario(RECT + "max_speed = 0.75\ncheck_feasibility = false\n", duration=50.0,
                                  extra=CURRENT + '[rejection]\ntype = "observer"\nk_F = 1.0\nk_T = 2.0\n'))
    run = build_run(sc)
    res = run_scenario(sc)
    seg = np.array([run.trajectory.segment_at(t) for t in res.t])
    sat = np.nan_to_num(res.saturated) > 0.5
    assert seg[np.flatnonzero(sat)[0]] == 0  # leg 0, against the current
    assert sat[seg == 0].mean() > 0.3


@pytest.mark.parametrize("how", ["file", "argument", "no thrusters"])
def test_ideal_actuation_skips_the_thrust_check_and_says_so(how, tmp_path):
    """A mission the thrusters cannot fly (1.08 of their reach) is not refused when the
    demand is applied as it is; the skipped check is reported."""
    text = _scenario(RECT + "max_speed = 0.95\n", extra='[actuators]\ntype = "ideal"\n' if how == "file" else "")
    if how == "no thrusters":  # the BlueROV2 Heavy's file without its [[thrusters]]
        from importlib import resources

        body = (resources.files("auvtrack.models") / "vehicles" / "bluerov2_heavy.toml").read_text()
        body = body.split("[[thrusters]]")[0]
        (tmp_path / "bare.toml").write_text(body.replace('key = "bluerov2_heavy"', 'key = "bare"'))
        text = text.replace('name = "bluerov2_heavy"', 'name = "bare.toml"')
    sc = parse_scenario(text, folder=tmp_path)
    with pytest.warns(UserWarning, match=r"trajectory\.check_feasibility: the thrust check was skipped: "
                      + (r"vehicle '.*' has no \[\[thrusters\]\]" if how == "no thrusters"
                         else r"\[actuators\] type = 'ideal'")):
        run = build_run(sc, ideal_actuation=how == "argument")
    assert run.actuators is None
    quiet = parse_scenario(text.replace("thrust_margin = 1.0", "thrust_margin = 1.0\ncheck_feasibility = false"),
                           folder=tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        build_run(quiet, ideal_actuation=how == "argument")


def test_a_current_that_is_not_constant_is_left_out_of_the_check_and_said():
    gm = ('[current]\ntype = "gauss_markov"\nseed = 1\nstep = 0.1\n'
          'speed = { mean = 0.2, sigma = 0.01, mu = 0.05, min = 0.1, max = 0.3 }\n')
    with pytest.warns(UserWarning, match=r"assumes still water: the 'gauss_markov' current is not constant"):
        build_run(parse_scenario(_scenario(RECT + "max_speed = 0.5\n", extra=gm)))


@pytest.mark.parametrize("trajectory, match", [
    ('type = "waypoints"\npositions = [[0, 0, 0]]', r"trajectory\.positions: .*at least 2"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0], [5, 5, 0]]\nturn_radius = 9.0',
     r"trajectory\.turn_radius: 9 m makes the turn at waypoint 1"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nmax_speed = "fast"', r"trajectory\.max_speed"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nspeeds = [0.1, 0.2]', r"trajectory\.speeds: expected"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nheadings_deg = [0.0]',
     r"trajectory\.headings_deg: expected one per waypoint \(2\), got 1"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nheadings_deg = [0, 0]\nheading = "path"',
     r"trajectory\.headings_deg: only used with heading = 'waypoints'"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nheadings_deg = [0, 0]\n'
     'attitudes_rpy_deg = [[0, 0, 0], [0, 0, 0]]',
     r"trajectory\.attitudes_rpy_deg: give one of"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nheading = "towards"',
     r"trajectory\.look_at: heading = 'towards' needs"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nheading = "waypoints"',
     r"trajectory\.heading: 'waypoints' needs"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nthrust_margin = 1.5', r"trajectory\.thrust_margin"),
    ('type = "waypoints"\npositions = [[0, 0, 0], [5, 0, 0]]\nspeed = 1.0', r"trajectory\.speed: unknown key"),
    ('type = "survey"\nlength = 10.0\nwidth = 1.0\nline_spacing = 2.0\ndepth = 2.0',
     r"trajectory\.width: expected at least line_spacing"),
    ('type = "survey"\nlength = 10.0\nwidth = 4.0\nline_spacing = 2.0\ndepth = 2.0\nturn_radius = 2.0\ntolerance = 2.0',
     r"trajectory\.turn_radius: 2 m .* more than half of the adjacent leg"),
    ('type = "survey"\nlength = 10.0\nwidth = 4.0\nline_spacing = 2.0', r"trajectory\.depth: missing required key"),
    ('type = "survey"\nlength = 10.0\nwidth = 4.0\nline_spacing = 2.0\ndepth = 1\nside = "left"',
     r"trajectory\.side"),
])
def test_scenario_errors_name_the_key(trajectory, match):
    with pytest.raises(ConfigError, match=match):
        run_scenario(parse_scenario(_scenario(trajectory, duration=1.0)))


def test_scenario_waypoint_attitudes_and_towards():
    base = 'type = "waypoints"\npositions = [[0, 0, 2], [6, 0, 2], [6, 6, 2]]\n'
    ctx = {"vehicle": load_vehicle("bluerov2_heavy"), "duration": 1.0, "folder": "."}
    m = parse_scenario(_scenario(base + "headings_deg = [0, 90, 180]")).trajectory.build(ctx)
    np.testing.assert_allclose(m.sample(m.t_end).R_nr, rot_z(math.pi), atol=1e-12)
    q90 = "[0.7071067811865476, 0, 0, 0.7071067811865476]"
    m = parse_scenario(_scenario(base + f"quaternions_wxyz = [[1, 0, 0, 0], {q90}, [0, 0, 0, 1]]")
                       ).trajectory.build(ctx)
    np.testing.assert_allclose(m.sample(m.t_end).R_nr, rot_z(math.pi), atol=1e-12)
    m = parse_scenario(_scenario(base + 'heading = "towards"\nlook_at = [3.0, 3.0]')).trajectory.build(ctx)
    s = m.sample(5.0)
    d = np.array([3.0, 3.0]) - s.p_n[:2]
    assert abs(s.R_nr[:2, 0] @ d / np.linalg.norm(d) - 1.0) < 1e-12
    m = parse_scenario(_scenario(base + 'heading = "fixed"\nheading_deg = 45')).trajectory.build(ctx)
    np.testing.assert_allclose(m.sample(5.0).R_nr, rot_z(math.pi / 4), atol=1e-15)


# ---------------------------------------------------------------------------------
# CSV tracks with sparse rows: the six-corner lawnmower given by its corners
# ---------------------------------------------------------------------------------

def _lawnmower_csv(tmp_path: Path) -> tuple[Path, np.ndarray]:
    """A 10 m x 10 m lawnmower (4 lines, 6 corners) as 8 CSV rows, timed at 0.5 m/s, yaw per leg."""
    W = lawnmower_waypoints([0.0, 0.0], 10.0, 10.0, 10.0 / 3.0, 2.0)
    t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1)) / 0.5]
    yaw = [math.degrees(math.atan2(*(W[min(i, 6) + 1] - W[min(i, 6)])[[1, 0]])) for i in range(8)]
    rows = ["t,x,y,z,roll_deg,pitch_deg,yaw_deg"] + [f"{t[i]},{W[i, 0]},{W[i, 1]},{W[i, 2]},0,0,{yaw[i]}"
                                                      for i in range(8)]
    path = tmp_path / "lawnmower.csv"
    path.write_text("\n".join(rows) + "\n")
    return path, W


def test_sparse_lawnmower_csv_warns_with_cubic_and_pchip_stays_on_the_polygon(tmp_path):
    path, W = _lawnmower_csv(tmp_path)
    with pytest.warns(UserWarning, match=r"lawnmower\.csv: the cubic interpolation strays 5\.3\d m from the polygon "
                                         r".*interpolation = 'pchip'"):
        cubic = CsvTrajectory.from_csv(path)
    assert cubic.knot_deviation > 5.0  # the overshoot of the C^2 spline
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        pchip = CsvTrajectory.from_csv(path, interpolation="pchip")
    ts = np.linspace(0.0, pchip.t_end, 5000)
    P = np.array([pchip.sample(t).p_n for t in ts])
    assert _polyline_distance(P, W).max() < 1e-9  # on the legs of the axis-aligned pattern
    assert pchip.knot_deviation < 1e-9
    # the same corners as a waypoint mission: within its tolerance, C^2 in time
    m = WaypointMission(W, max_speed=0.5, max_acceleration=0.1, tolerance=0.3)
    Pm = np.array([m.sample(t).p_n for t in np.linspace(0.0, m.t_end, 5000)])
    assert _polyline_distance(Pm, W).max() <= 0.3


def test_sparse_csv_scenario_keys(tmp_path):
    path, _ = _lawnmower_csv(tmp_path)
    text = _scenario(f'type = "csv"\nfile = "{path.name}"\ninterpolation = "pchip"', duration=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        traj = parse_scenario(text, folder=tmp_path).trajectory.build({"folder": str(tmp_path), "duration": 10.0})
    assert traj.interpolation == "pchip"
    text = _scenario(f'type = "csv"\nfile = "{path.name}"\nmax_deviation = 6.0', duration=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        parse_scenario(text, folder=tmp_path).trajectory.build({"folder": str(tmp_path), "duration": 10.0})
    with pytest.raises(ConfigError, match=r"trajectory\.interpolation"):
        parse_scenario(_scenario(f'type = "csv"\nfile = "{path.name}"\ninterpolation = "akima"'), folder=tmp_path)
    with pytest.raises(ConfigError, match=r"interpolation: expected one of"):
        CsvTrajectory.from_csv(path, interpolation="linear")
    with pytest.raises(ConfigError, match=r"max_deviation: expected a positive number"):
        CsvTrajectory.from_csv(path, max_deviation=-1.0)


def test_mission_pickles_and_is_immutable():
    import pickle

    m = mission("path")
    m2 = pickle.loads(pickle.dumps(m))
    for t in (0.0, 17.3, 55.5, m.t_end + 1.0):
        a, b = m.sample(t), m2.sample(t)
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    with pytest.raises(Exception):
        m.max_speed = 2.0
    with pytest.raises(ValueError):
        m.waypoints[0, 0] = 1.0
