"""Section IV-V: the internal model, the paper's rejection law (25)-(30) and the momentum
observer of the errata, shown where they work and where they cannot."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from auvtrack import GeometricController, GeometricGains, VehicleState, simulate
from auvtrack.control import MomentumObserver, ObserverCompensation, PaperRejection, minimal_vbar_weight
from auvtrack.disturbances.internal_model import ConingChannel, InternalModel, InternalModelDisturbance
from auvtrack.errors import ConfigError, ParameterError
from auvtrack.geometry import exp_so3
from auvtrack.models.plant import drag_force
from auvtrack.trajectories import StationKeeping, figure_eight


def model(eps=0.05, kappa=0.02):
    force = ConingChannel(P=[1 / 64.0, 1 / 100.0, 1 / 144.0], estimate0=[4.0, -3.0, 2.0], Xi0=[0.1, -0.05, 0.2],
                          eps=eps, zeta=[0.0, 0.05, 0.1], kappa=kappa, name="force")
    torque = ConingChannel(P=[4.0, 4.0, 9.0], estimate0=[0.2, 0.1, -0.15], Xi0=[0.0, 0.1, 0.0],
                           eps=eps, zeta=[0.1, 0.0, 0.0], kappa=kappa, name="torque")
    return InternalModel(force, torque)


def aniso_ctrl(aniso, **kw):
    g = dict(K=[3.0, 5.0, 7.0], L_nu=[60.0, 70.0, 80.0], L_omega=[6.0, 7.0, 8.0], N=[30.0, 35.0, 40.0])
    g.update(kw)
    return GeometricController(aniso, GeometricGains(**g))


def test_closed_form_solves_eq_29_30():
    ch = model().force
    y0 = np.concatenate([ch.eta_bar0, ch.Xi0])
    sol = solve_ivp(lambda t, y: np.concatenate(ch.rates(y[:3], y[3:])), (0, 40), y0, rtol=1e-12, atol=1e-14,
                    t_eval=[0.0, 7.3, 40.0])
    for k, t in enumerate(sol.t):
        eta, Xi = ch.closed_form(t)
        assert np.allclose(eta, sol.y[:3, k], atol=1e-10) and np.allclose(Xi, sol.y[3:, k], atol=1e-12)
    # |Xi_bar| is constant under (30): zeta x Xi_bar is a rotation
    assert np.linalg.norm(ch.closed_form(33.0)[1]) == pytest.approx(np.linalg.norm(ch.Xi0), rel=1e-12)


def test_the_b_term_of_18_never_changes_the_disturbance():
    m = model()
    d0 = InternalModelDisturbance(m)
    d1 = InternalModelDisturbance(m, b_amplitude=0.5, b_frequency=0.2)
    for t in np.linspace(0, 30, 31):
        f0, t0 = d0(t, None, None, None, None)
        f1, t1 = d1(t, None, None, None, None)
        assert np.allclose(f0, f1, atol=1e-12) and np.allclose(t0, t1, atol=1e-12)  # b eta x eta = 0


def test_inside_the_internal_model_phi_u_equals_phi_u_c_at_every_step(aniso):
    """(16)+(18)+(27): phi_u - phi_u^c = b eta_bar x eta_bar = 0 to rounding (errata); the
    compensator integrates (29)-(30) numerically, the disturbance uses the closed form."""
    m = model()
    ref = figure_eight(amplitude_x=4.0, amplitude_y=3.0, angular_rate=0.1, center_n=(0, 0, 5.0))
    dist = InternalModelDisturbance(m, b_amplitude=0.3, b_frequency=0.1)
    res = simulate(aniso, aniso_ctrl(aniso), ref, VehicleState.make(ref.sample(0).p_n + [0.5, 0, 0], ref.sample(0).R_nr),
                   30.0, disturbance=dist, compensator=PaperRejection(m))
    scale = np.abs(res.phi_u).max()
    assert scale > 1.0
    assert np.abs(res.phi_tilde).max() < 1e-10 * scale
    assert np.abs(res.tau_tilde).max() < 1e-10 * np.abs(res.tau_u).max()
    s = res.summary()
    assert s.final_position_error < 2e-3 and s.bound_held
    # without the compensation the same disturbance moves the vehicle off the reference
    bare = simulate(aniso, aniso_ctrl(aniso), ref, VehicleState.make(ref.sample(0).p_n + [0.5, 0, 0], ref.sample(0).R_nr),
                    30.0, disturbance=dist)
    assert bare.summary().final_position_error > 20 * s.final_position_error


def test_the_generators_transient_decays_as_exp_minus_eps(aniso):
    eps = 0.2
    m = model(eps=eps)
    e0f, e0t = np.array([0.3, -0.2, 0.1]), np.array([0.0, 0.2, 0.1])
    dist = InternalModelDisturbance(m, transient_force=e0f, transient_torque=e0t)
    res = simulate(aniso, aniso_ctrl(aniso), StationKeeping(np.zeros(3)), VehicleState.make(), 20.0,
                   disturbance=dist, compensator=PaperRejection(m), record_dt=0.5)
    Sf = m.force.sqrtP
    mag = np.linalg.norm(res.phi_tilde @ Sf.T, axis=1)  # |P^1/2 phi~|
    assert np.allclose(mag, np.linalg.norm(e0f) * np.exp(-eps * res.t), rtol=1e-8)
    slope = np.polyfit(res.t, np.log(mag), 1)[0]
    assert slope == pytest.approx(-eps, rel=1e-8)


def test_a_violated_bound_is_reported(aniso):
    m = model()
    inside = InternalModelDisturbance(m)
    assert inside.bound_ratio(0.0, None, None, None, None) < 1.0
    bad = InternalModelDisturbance.violating(m, margin=0.25)
    assert bad.bound_ratio(0.0, None, None, None, None) == pytest.approx(1.25, rel=1e-12)
    res = simulate(aniso, aniso_ctrl(aniso), StationKeeping(np.zeros(3)), VehicleState.make(), 5.0,
                   disturbance=bad, compensator=PaperRejection(m))
    s = res.summary()
    assert s.bound_held is False and s.peak_bound_ratio == pytest.approx(1.25, rel=1e-9)
    assert "VIOLATED" in s.table() and "(15)" in s.table()
    # and the paper's scheme no longer cancels it
    assert s.peak_force_comp_error > 0.1
    with pytest.raises(ParameterError, match="disturbance.margin"):
        InternalModelDisturbance.violating(m, margin=-0.1)


# -- constant current: offset |F|/lambda(N), the paper's scheme keeps it, the observer removes it

@pytest.fixture(scope="module")
def current_runs(rov):
    from auvtrack.disturbances.currents import ConstantCurrent

    N = 15.0
    ctrl = GeometricController(rov, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=N))
    cur = ConstantCurrent([0.2, 0.1, 0.0])
    ref = StationKeeping(np.array([0.0, 0.0, 3.0]))
    x0 = VehicleState.make([0.0, 0.0, 3.0])
    m = InternalModel(ConingChannel(P=1 / 400.0, estimate0=[2.0, 0, 0], eps=0.1, name="force"),
                      ConingChannel(P=1.0, estimate0=[0, 0, 0], eps=0.1, name="torque"))
    obs = MomentumObserver(rov, k_F=1.0, k_T=2.0)
    runs = {
        "none": simulate(rov, ctrl, ref, x0, 60.0, current=cur),
        "paper": simulate(rov, ctrl, ref, x0, 60.0, current=cur, compensator=PaperRejection(m)),
        "observer": simulate(rov, ctrl, ref, x0, 60.0, current=cur, compensator=ObserverCompensation(obs)),
        "paper+observer": simulate(rov, ctrl, ref, x0, 60.0, current=cur,
                                   compensator=PaperRejection(m, estimates="observer", observer=obs)),
    }
    return rov, N, cur, runs


def test_unknown_constant_current_leaves_the_predicted_offset(current_runs):
    rov, N, cur, runs = current_runs
    res = runs["none"]
    R = res.R_nb[-1]
    F_b = drag_force(-R.T @ cur.v_c_n, rov)  # the water's drag on a vehicle at rest
    predicted = np.linalg.norm(F_b) / N
    assert predicted > 0.3
    assert res.position_error[-1] == pytest.approx(predicted, rel=0.05)
    # the paper's generator decays to zero: no rejection, the same offset (errata)
    assert runs["paper"].position_error[-1] == pytest.approx(predicted, rel=0.05)


@pytest.mark.parametrize("name", ["observer", "paper+observer"])
def test_the_observer_removes_the_offset(current_runs, name):
    res = current_runs[3][name]
    assert res.position_error[-1] < 1e-3
    assert np.degrees(res.attitude_error[-1]) < 0.1


def test_observer_error_decays_exactly_as_exp_minus_k(aniso):
    """Constant NED force and body moment: |F~(t)| = |F| e^{-k_F t}, |tau~| = |tau| e^{-k_T t}."""
    from auvtrack.disturbances.wrenches import ConstantWorldForce

    F, tau = np.array([5.0, -3.0, 2.0]), np.array([0.5, 0.2, -0.4])
    kF, kT = 0.8, 1.5
    comp = ObserverCompensation(MomentumObserver(aniso, kF, kT))
    ref = figure_eight(amplitude_x=4.0, amplitude_y=3.0, angular_rate=0.1, center_n=(0, 0, 5.0))
    res = simulate(aniso, aniso_ctrl(aniso), ref, VehicleState.make(ref.sample(0).p_n, ref.sample(0).R_nr), 8.0,
                   disturbance=ConstantWorldForce(F, tau), compensator=comp, control_rate=None, dt=0.005,
                   record_dt=0.5)
    assert np.allclose(np.linalg.norm(res.phi_tilde, axis=1), np.linalg.norm(F) * np.exp(-kF * res.t), rtol=1e-7)
    assert np.allclose(np.linalg.norm(res.tau_tilde, axis=1), np.linalg.norm(tau) * np.exp(-kT * res.t), rtol=1e-7)


def test_vbar_is_non_increasing_with_the_errata_weights(aniso):
    """V_bar = V + c_F/2|F~|^2 + c_T/2|tau~|^2 with c k lambda_min(L) = 1/4 never increases under a
    constant disturbance; with a much smaller weight it does (the condition matters)."""
    from auvtrack.disturbances.wrenches import ConstantWorldForce

    F, tau = np.array([8.0, -5.0, 3.0]), np.array([1.0, 0.5, -0.8])
    ctrl = aniso_ctrl(aniso)
    ref = figure_eight(amplitude_x=4.0, amplitude_y=3.0, angular_rate=0.1, center_n=(0, 0, 5.0))
    r0 = ref.sample(0.0)
    x0 = VehicleState.make(r0.p_n, r0.R_nr, r0.nu_r0, r0.omega_r)  # on the reference: V(0) = 0
    obs = MomentumObserver(aniso, 0.5, 0.7)
    kw = dict(disturbance=ConstantWorldForce(F, tau), control_rate=None, dt=0.005, record_dt=0.02)
    good = simulate(aniso, ctrl, ref, x0, 30.0, compensator=ObserverCompensation(obs), **kw)
    cF, cT = obs.vbar_weights(ctrl.gains)
    assert cF * 0.5 * 60.0 == pytest.approx(0.25)
    assert np.diff(good.V_bar).max() <= 1e-9 * good.V_bar[0]
    assert good.V_bar[-1] < 1e-3 * good.V_bar[0]
    # V itself is not monotone: the disturbance first pushes the vehicle off the reference
    assert good.V[0] < 1e-12 and good.V.max() > 1e-3 * good.V_bar[0]
    small = simulate(aniso, ctrl, ref, x0, 30.0, compensator=ObserverCompensation(obs, c_F=cF / 100, c_T=cT / 100), **kw)
    assert np.diff(small.V_bar).max() > 1e-6 * small.V_bar[0]


def test_identity_32_holds_with_any_lumped_disturbance(aniso):
    """V' = -v'L_nu v + v'phi~ - w'L_Om w + w'tau~ (32, sign corrected), pointwise, with a
    current, a wrench, a mismatched model and a compensator at once."""
    from auvtrack.disturbances.currents import ConstantCurrent
    from auvtrack.disturbances.wrenches import ConstantWorldForce

    model_c = aniso.replace(mass=aniso.mass * 1.1, inertia_cg=aniso.inertia_cg * 0.8,
                            quadratic_damping=aniso.quadratic_damping * 1.3)
    ctrl = aniso_ctrl(model_c)
    ref = figure_eight(amplitude_x=4.0, amplitude_y=3.0, angular_rate=0.1, center_n=(0, 0, 5.0))
    res = simulate(aniso, ctrl, ref, VehicleState.make(ref.sample(0).p_n + [0.3, 0, 0], ref.sample(0).R_nr), 10.0,
                   current=ConstantCurrent([0.2, -0.1, 0.05]), disturbance=ConstantWorldForce([3, 0, 1], [0, 0.2, 0]),
                   compensator=ObserverCompensation(MomentumObserver(model_c, 1.0, 1.0)))
    pred = -res.dissipation + np.einsum("ij,ij->i", res.v, res.phi_tilde) + np.einsum("ij,ij->i", res.w, res.tau_tilde)
    assert np.abs(res.V_dot - pred).max() < 1e-9 * (1 + np.abs(res.V_dot).max())
    # and the uncompensated identity is visibly broken by the disturbance
    assert np.abs(res.V_dot + res.dissipation).max() > 1e-3


def test_minimal_vbar_weight_is_the_matrix_condition():
    ch = model(eps=0.1).force
    L = np.diag([20.0, 30.0, 40.0])
    c = minimal_vbar_weight(ch, L)
    M = c * ch.eps * ch.P - np.linalg.inv(L) / 4
    assert np.linalg.eigvalsh(M).min() == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.eigvalsh(0.99 * c * ch.eps * ch.P - np.linalg.inv(L) / 4).min() < 0


def test_bad_rejection_settings(rov):
    with pytest.raises(ParameterError, match=r"force\.eps"):
        ConingChannel(P=1.0, estimate0=[1, 0, 0], eps=0.0)
    with pytest.raises(ParameterError, match=r"force\.P.*positive definite"):
        ConingChannel(P=[1.0, -1.0, 1.0], estimate0=[1, 0, 0])
    with pytest.raises(ParameterError, match=r"rejection\.k_F"):
        MomentumObserver(rov, k_F=-1.0, k_T=1.0)
    with pytest.raises(ConfigError, match=r"rejection\.estimates"):
        PaperRejection(model(), estimates="kalman")
    with pytest.raises(ConfigError, match="needs an observer"):
        PaperRejection(model(), estimates="observer")


def test_the_literal_gain_condition_31_gives_an_undamped_loop(rov):
    """(31) prints L_nu = 4 gamma P; with the internal model of current_paper.toml that is
    L_nu = 4 (0.1)(1/400) = 1e-3 N s/m: the position loop is practically undamped (errata)."""
    L_31 = 4 * 0.1 * (1 / 400.0)
    ctrl = GeometricController(rov, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=L_31, L_omega=1.5, N=15.0))
    res = simulate(rov, ctrl, StationKeeping(np.zeros(3)), VehicleState.make([1.0, 0, 0]), 60.0)
    late = res.t > 40.0
    assert res.position_error[late].max() > 0.95  # still swinging with ~the initial amplitude
    zeta = L_31 / (2 * np.sqrt(15.0 * rov.M[0, 0]))
    assert zeta < 1e-4


def test_same_seed_same_run_for_gauss_markov_noise_and_mismatch():
    from auvtrack.sim.scenario import bundled_scenario_path, parse_scenario, run_scenario

    text = bundled_scenario_path("gauss_markov_observer").read_text().replace("duration = 120.0", "duration = 8.0")
    a = run_scenario(parse_scenario(text))
    b = run_scenario(parse_scenario(text))
    for name in ("p_n", "phi_u", "phi_comp", "V_bar"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert np.all(a.current_bound_ratio <= 1.0)
    c = run_scenario(parse_scenario(text.replace("seed = 2009", "seed = 2010")))
    assert not np.array_equal(a.p_n, c.p_n)
    assert "M +0.2" in a.metadata["model_mismatch"]


def test_cli_disturbance_scenario_reports_bounds_and_draws_phi_u_against_phi_u_c(tmp_path, capsys):
    from auvtrack.cli import main

    assert main(["run", "-q", "current_observer", "-o", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "declared bound" in out and "(held)" in out and "force comp. error" in out
    assert (tmp_path / "current_observer_disturbance.png").stat().st_size > 10_000
    res_file = tmp_path / "current_observer.nc"
    from auvtrack.sim.result import SimulationResult

    res = SimulationResult.load(res_file)
    assert res.position_error[-1] < 1e-3 and np.isfinite(res.V_bar).all()


@pytest.mark.parametrize("snippet, match", [
    ('[rejection]\ntype = "kalman"', r"rejection\.type"),
    ('[rejection]\ntype = "observer"', r"rejection: the observer needs k_F and k_T"),
    ('[rejection]\ntype = "paper"', r"needs an \[internal_model\] section"),
    ('[[disturbance]]\ntype = "gust"', r"disturbance\[0\]\.type: expected one of \['constant'"),
    ('[[disturbance]]\ntype = "constant"\nforcee = [1, 0, 0]', r"disturbance\[0\]\.forcee: unknown key; expected one of"),
    ('[current]\ntype = "constant"\nvelocity = [0.1, 0.0]', r"current\.velocity"),
    ('[mismatch]\nM = -1.5', r"mismatch"),
    ('[noise]\nposition_std = -0.1\nseed = 1', r"noise"),
    ('[[disturbance]]\ntype = "internal_model"', r"needs an \[internal_model\] section"),
    ('[current]\ntype = "gauss_markov"\nseed = 1\nspeed = { mean = 0.5, min = 0.0, max = 0.4 }',
     r"current\.speed\.mean: expected min <= mean"),
])
def test_bad_disturbance_sections_name_the_key(snippet, match, minimal_scenario):
    from auvtrack.sim.scenario import build_run, parse_scenario

    with pytest.raises(ConfigError, match=match):
        build_run(parse_scenario(minimal_scenario + snippet))


@pytest.mark.parametrize("snippet, match", [
    ('[rejection]\ntype = "observer"\nk_F = 1.0\nk_T = 1.0\nestimates = "observer"', r"rejection\.estimates: not used"),
    ('[rejection]\ntype = "none"\nk_F = 1.0', r"rejection\.k_F: not used"),
    ('[rejection]\ntype = "observer"\nk_F = 1.0\nk_T = 1.0\nc_F = -2.0', r"rejection\.c_F: expected a positive"),
    ('[rejection]\ntype = "observer"\nk_F = 600.0\nk_T = 1.0', r"rejection\.k_F: 600 1/s is too fast"),
    ('[rejection]\ntype = "observer"\nk_F = 1.0\nk_T = 700.0', r"rejection\.k_T: 700 1/s is too fast"),
])
def test_rejection_settings_that_would_be_ignored_or_unstable_are_errors(snippet, match, minimal_scenario):
    from auvtrack.sim.scenario import parse_scenario, run_scenario

    with pytest.raises(ConfigError, match=match):
        run_scenario(parse_scenario(minimal_scenario + snippet))


def test_paper_law_with_observer_estimates_rejects_a_coning_vector():
    m = model()  # Xi0 != 0
    from auvtrack.models import load_vehicle

    with pytest.raises(ConfigError, match="coning correction"):
        PaperRejection(m, estimates="observer", observer=MomentumObserver(load_vehicle("bluerov2_heavy"), 1.0, 1.0))


def test_vbar_of_33_is_non_increasing_for_the_paper_law(aniso):
    """Generator plus its own transient (Proposition 1's setting): with the smallest weight c
    of the errata, V_bar = V + c/2 (phi~'P phi~ + tau~'P tau~) never increases."""
    m = model(eps=0.2)
    dist = InternalModelDisturbance(m, transient_force=[0.3, -0.2, 0.1], transient_torque=[0.0, 0.2, 0.1])
    ctrl = aniso_ctrl(aniso)
    comp = PaperRejection(m)
    res = simulate(aniso, ctrl, StationKeeping(np.zeros(3)), VehicleState.make(), 20.0, disturbance=dist,
                   compensator=comp, control_rate=None, dt=0.005, record_dt=0.02)
    assert res.V[0] < 1e-12 and res.V.max() > 1e-4 * res.V_bar[0]  # V alone rises
    assert np.diff(res.V_bar).max() <= 1e-9 * res.V_bar[0]
    cf, _, ct, _ = comp.vbar_weights(ctrl.gains)
    assert cf == pytest.approx(minimal_vbar_weight(m.force, ctrl.gains.L_nu))


def test_a_neutral_body_moves_with_accelerating_water(aniso):
    """Froude-Krylov: in a uniform but accelerating current a neutral body (W = B, r_B = 0)
    keeps nu = R^T v_c(t) exactly (the pressure gradient pushes it with the water)."""
    from auvtrack.models import body_accelerations

    P_ = aniso.replace(volume=aniso.mass / aniso.rho, r_B=np.zeros(3),
                       linear_damping=aniso.linear_damping, quadratic_damping=aniso.quadratic_damping)
    R = exp_so3([0.3, -0.5, 1.0])
    v_c, a_c = np.array([0.2, -0.1, 0.05]), np.array([0.03, 0.02, -0.01])
    dnu, dom = body_accelerations(R, R.T @ v_c, np.zeros(3), np.zeros(3), np.zeros(3), P_, v_c, a_c)
    assert np.allclose(dnu, R.T @ a_c, atol=1e-14) and np.allclose(dom, 0, atol=1e-14)


def test_the_cone_bound_is_checked_too():
    """A disturbance inside the ellipsoid but coning further than the declared half-angle
    (the transient e(t) pointing sideways) is reported as outside its bound."""
    m = InternalModel(ConingChannel(P=1 / 100.0, estimate0=[5.0, 0, 0], Xi0=[0, 0, 0.1], eps=0.05, name="force"),
                      ConingChannel(P=1.0, estimate0=[0.1, 0, 0], eps=0.05, name="torque"))
    inside = InternalModelDisturbance(m)
    assert inside.bound_ratio(0.0, None, None, None, None) <= 1.0 + 1e-12
    assert inside.cone_half_angle(m.force) == pytest.approx(np.arctan(0.1))
    sideways = InternalModelDisturbance(m, transient_force=[0.0, 0.3, 0.0])  # |eta| stays < 1
    f0, _ = sideways(0.0, None, None, None, None)
    assert m.force.ellipsoid_ratio(f0) < 1.0
    assert sideways.bound_ratio(0.0, None, None, None, None) > 1.5
