"""Thruster layout, allocation and first-order thrusters (docs/actuators.md).

What is shown: an unsaturated demand is reproduced exactly by the minimum-norm thrust;
over random full-rank layouts and random demands the saturation-aware allocation never
leaves the limits, is never worse than clipping the pseudo-inverse solution, and agrees
with scipy's BVLS; the first-order lag matches its closed form; a rank-deficient layout is
rejected with the missing wrench directions; every bundled vehicle is fully actuated.
"""

import numpy as np
import pytest
from hypothesis import given, seed, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import lsq_linear

from auvtrack.actuators import (IdealActuation, PseudoInverseAllocator, SaturatingAllocator, ThrusterActuators,
                                ThrusterLayout, WRENCH_AXES)
from auvtrack.errors import ConfigError, ParameterError
from auvtrack.interfaces import Actuators
from auvtrack.models import bundled_vehicles, load_vehicle
from auvtrack.models.params import vehicle_from_dict

TORQUE_FIRST = np.array([1.0, 1.0, 1.0, 10.0, 10.0, 10.0])


@pytest.fixture(scope="module")
def rov_layout():
    return ThrusterLayout.from_vehicle(load_vehicle("bluerov2_heavy"))


def _random_layout(rng, n):
    """A random layout with B well conditioned (cond < 1e3) and asymmetric limits."""
    while True:
        pos = rng.uniform(-0.4, 0.4, size=(n, 3))
        d = rng.normal(size=(n, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        B = np.vstack([d.T, np.cross(pos, d).T])
        s = np.linalg.svd(B, compute_uv=False)
        if s[-1] > 1e-3 * s[0]:
            return ThrusterLayout(pos, d, -rng.uniform(5, 50, n), rng.uniform(5, 60, n), vehicle="random")


def _bvls(alloc, w):
    """Reference: scipy's BVLS on min ||W (B u - w)||^2 over the box (no Tikhonov term)."""
    A = alloc.weights[:, None] * alloc.B
    res = lsq_linear(A, alloc.weights * w, bounds=(alloc.thrust_min, alloc.thrust_max), method="bvls",
                     tol=1e-15, lsmr_tol=None)
    return res.x


# -- unsaturated: exact minimum-norm solution ---------------------------------------------
def test_unsaturated_allocation_is_exact_and_minimum_norm(rov_layout, rng):
    B = rov_layout.configuration_matrix
    sat = SaturatingAllocator(B, rov_layout.thrust_min, rov_layout.thrust_max, weights=TORQUE_FIRST)
    pinv = PseudoInverseAllocator(B, rov_layout.thrust_min, rov_layout.thrust_max, clip=False)
    null = np.linalg.svd(B)[2][6:].T  # (8, 2) basis of the null space of B
    checked = 0
    for _ in range(300):
        w = rng.normal(size=6) * [20, 20, 20, 2, 2, 2]
        u, iters = sat.solve(w)
        if iters:
            continue
        checked += 1
        # B u = w to rounding, and u is the pseudo-inverse solution itself (the fast path)
        assert np.abs(B @ u - w).max() < 1e-12
        assert np.array_equal(u, pinv.allocate(w))
        # minimum norm: equal to LAPACK's minimum-norm least-squares solution, and orthogonal
        # to the null space (any other exact solution u + N c is longer)
        assert np.allclose(u, np.linalg.lstsq(B, w, rcond=None)[0], rtol=0, atol=1e-12)
        assert np.abs(null.T @ u).max() < 1e-12
    assert checked > 250


def test_thruster_actuators_reproduce_unsaturated_wrench(rov_layout):
    act = ThrusterActuators(rov_layout, weights=TORQUE_FIRST)
    f, t = np.array([12.0, -7.0, 9.0]), np.array([0.5, -0.3, 1.1])
    u = act.command(f, t)
    f2, t2 = act.wrench(u)
    assert np.abs(f2 - f).max() < 1e-12 and np.abs(t2 - t).max() < 1e-12
    assert not act.saturated(u, (f, t))


# -- property tests over random layouts and wrenches ----------------------------------------
@seed(20090610)
@settings(max_examples=60, deadline=None)
@given(layout_seed=st.integers(0, 2**32 - 1), n=st.integers(6, 9), scale=st.floats(0.1, 4.0),
       torque_weight=st.sampled_from([1.0, 10.0, 100.0]))
def test_saturating_allocation_properties(layout_seed, n, scale, torque_weight):
    rng = np.random.default_rng(layout_seed)
    lay = _random_layout(rng, n)
    weights = np.array([1.0, 1.0, 1.0, torque_weight, torque_weight, torque_weight])
    B, lo, hi = lay.configuration_matrix, lay.thrust_min, lay.thrust_max
    sat = SaturatingAllocator(B, lo, hi, weights=weights)
    clip = PseudoInverseAllocator(B, lo, hi, clip=True)
    authority = lay.component_bounds()[:, 1]
    for _ in range(8):
        w = rng.normal(size=6) * authority * scale
        u, iters = sat.solve(w)
        assert iters < sat.max_iter, "active set did not terminate"
        uc = clip.allocate(w)
        # 1. never outside the limits (both allocators)
        assert np.all(u >= lo) and np.all(u <= hi)
        assert np.all(uc >= lo) and np.all(uc <= hi)
        # 2. never worse than clipping the minimum-norm solution (the Tikhonov term of
        #    relative size 1e-10 may cost at most eps (|uc|^2 - |u|^2))
        J, Jc = sat.objective(u, w), sat.objective(uc, w)
        assert J <= Jc + sat.eps * (uc @ uc) + 1e-12 * (1 + Jc)
        # 3. agrees with scipy's BVLS in the objective
        ub = _bvls(sat, w)
        Jb = sat.objective(ub, w)
        assert abs(J - Jb) <= 1e-9 * (1.0 + Jb), (J, Jb)


@seed(4)
@settings(max_examples=25, deadline=None)
@given(layout_seed=st.integers(0, 2**32 - 1))
def test_saturating_allocation_solves_its_regularised_problem(layout_seed):
    """Two implementations of the same strictly convex problem (weighted error + eps |u|^2,
    which fixes the tie-break): the active set and scipy's BVLS on the stacked system."""
    rng = np.random.default_rng(layout_seed)
    lay = _random_layout(rng, 8)
    sat = SaturatingAllocator(lay.configuration_matrix, lay.thrust_min, lay.thrust_max,
                              weights=rng.uniform(0.5, 20, 6), regularization=1e-6)
    A = np.vstack([sat.weights[:, None] * sat.B, np.sqrt(sat.eps) * np.eye(8)])
    for _ in range(5):
        w = rng.normal(size=6) * lay.component_bounds()[:, 1] * rng.uniform(0.3, 3)
        u, iters = sat.solve(w)
        if iters == 0:
            continue
        ref = lsq_linear(A, np.concatenate([sat.weights * w, np.zeros(8)]),
                         bounds=(sat.thrust_min, sat.thrust_max), method="bvls", tol=1e-15).x
        assert np.abs(u - ref).max() < 1e-6 * (1 + np.abs(ref).max())


def test_feasible_demand_outside_the_pseudo_inverse_box_is_met_with_minimum_norm(rov_layout, rng):
    """A demand B u_f with u_f inside the limits but B^+ w outside: still met (to the O(eps)
    Tikhonov bias) and with a thrust no longer than u_f nor than BVLS's."""
    B, lo, hi = rov_layout.configuration_matrix, rov_layout.thrust_min, rov_layout.thrust_max
    sat = SaturatingAllocator(B, lo, hi)
    found = 0
    for _ in range(2000):
        u_f = rng.uniform(lo, hi)
        w = B @ u_f
        u, iters = sat.solve(w)
        if iters == 0:
            continue
        found += 1
        assert np.linalg.norm(B @ u - w) < 1e-6 * np.linalg.norm(w)
        assert u @ u <= u_f @ u_f + 1e-6
        ub = _bvls(sat, w)
        assert u @ u <= ub @ ub + 1e-6
    assert found > 20


def test_torque_weights_keep_the_attitude_when_saturated(rov_layout):
    """A saturating surge demand with a feasible yaw torque: with torque weights the yaw
    torque is kept almost exactly and the force gives way; unit weights split the error."""
    B, lo, hi = rov_layout.configuration_matrix, rov_layout.thrust_min, rov_layout.thrust_max
    w = np.array([400.0, 0.0, 0.0, 0.0, 0.0, 20.0])
    errs = {}
    for name, wts in (("unit", np.ones(6)), ("torque", np.array([1, 1, 1, 1e3, 1e3, 1e3]))):
        u = SaturatingAllocator(B, lo, hi, weights=wts).allocate(w)
        errs[name] = np.abs(B @ u - w)
    assert errs["torque"][5] < 0.05 * errs["unit"][5]
    assert errs["torque"][5] < 0.1  # N m, out of 20


def test_iteration_cap_still_returns_admissible_thrusts(rov_layout):
    sat = SaturatingAllocator(rov_layout.configuration_matrix, rov_layout.thrust_min, rov_layout.thrust_max,
                              max_iter=1)
    u, iters = sat.solve(np.array([500.0, -300.0, 400.0, 50.0, -50.0, 50.0]))
    assert np.all(u >= sat.thrust_min) and np.all(u <= sat.thrust_max)


# -- first-order thrusters ------------------------------------------------------------------
def test_first_order_step_response_matches_closed_form():
    act = ThrusterActuators(ThrusterLayout.from_vehicle(load_vehicle("anisotropic_test_body")))
    tau = act.layout.time_constants
    assert act.n_states == 8 and np.array_equal(act.initial_state(), np.zeros(8))
    assert act.rate_bound() == pytest.approx(1 / 0.05)
    c = act.command(np.array([40.0, -20.0, 30.0]), np.array([2.0, -1.0, 3.0]))
    # fine fixed-step RK4 of T' = (c - T) / tau from T = 0 (the command is held)
    h, T, x = 1e-4, 0.25, act.initial_state()
    for _ in range(round(T / h)):
        k1 = act.derivative(c, x)
        k2 = act.derivative(c, x + h / 2 * k1)
        k3 = act.derivative(c, x + h / 2 * k2)
        k4 = act.derivative(c, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    exact = c * (1 - np.exp(-T / tau))  # closed form of the first-order lag
    assert np.abs(x - exact).max() < 1e-10 * np.abs(c).max()
    # an adaptive reference integrator agrees at intermediate times too
    sol = solve_ivp(lambda t, y: act.derivative(c, y), (0, T), np.zeros(8), rtol=1e-11, atol=1e-12,
                    dense_output=True)
    for t in (0.01, 0.05, 0.2):
        assert np.allclose(sol.sol(t), c * (1 - np.exp(-t / tau)), rtol=1e-8, atol=1e-9)
    # the applied thrust is the lagged state, within the limits
    assert np.array_equal(act.thrust(c, x), x)
    assert np.all(x >= act.thrust_min) and np.all(x <= act.thrust_max)


def test_instantaneous_thrusters_have_no_state():
    act = ThrusterActuators(ThrusterLayout.from_vehicle(load_vehicle("odin_sphere")), allocation="pseudo_inverse")
    assert act.n_states == 0 and act.rate_bound() == 0.0
    u = act.command(np.array([1.0, 2.0, 3.0]), np.zeros(3))
    assert np.array_equal(act.thrust(u, act.initial_state()), u)
    assert act.derivative(u, act.initial_state()).shape == (0,)


def test_actuators_protocol_and_saturation_flag(rov_layout):
    for act in (ThrusterActuators(rov_layout), ThrusterActuators(rov_layout, "pseudo_inverse"), IdealActuation()):
        assert isinstance(act, Actuators)
    act = ThrusterActuators(rov_layout)
    assert act.names == tuple(f"T{i}" for i in range(1, 9))
    demand = (np.array([500.0, 0.0, 0.0]), np.zeros(3))
    u = act.command(*demand)
    assert act.saturated(u, demand) and act.saturated(u, np.concatenate(demand))
    assert not act.saturated(act.command(np.zeros(3), np.zeros(3)), np.zeros(6))
    assert "saturation-aware" in act.describe() and "bluerov2_heavy" in act.describe()
    with pytest.raises(ConfigError, match="allocation: expected one of"):
        ThrusterActuators(rov_layout, allocation="qp")
    with pytest.raises(ParameterError, match="weights: expected 6 positive"):
        ThrusterActuators(rov_layout, weights=[1, 1, 1, 0, 1, 1])


# -- layouts --------------------------------------------------------------------------------
def test_configuration_matrix_columns():
    rng = np.random.default_rng(7)
    lay = _random_layout(rng, 7)
    B = lay.configuration_matrix
    for i in range(7):
        r, d = lay.positions[i], lay.directions[i]
        assert np.allclose(B[:, i], np.concatenate([d, np.cross(r, d)]), atol=1e-15)
    u = rng.normal(size=7)
    f = (lay.directions * u[:, None]).sum(axis=0)
    m = np.cross(lay.positions, lay.directions * u[:, None]).sum(axis=0)
    assert np.allclose(B @ u, np.concatenate([f, m]), atol=1e-14)


def test_rank_deficient_layout_names_the_missing_directions():
    # 8 horizontal thrusters in the plane z = 0: no heave force, no roll or pitch torque
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    pos = np.column_stack([0.3 * np.cos(ang), 0.3 * np.sin(ang), np.zeros(8)])
    d = np.column_stack([np.cos(ang + 1.0), np.sin(ang + 1.0), np.zeros(8)])
    with pytest.raises(ParameterError) as exc:
        ThrusterLayout(pos, d, -np.ones(8), np.ones(8), vehicle="flat_rov")
    msg = str(exc.value)
    assert "flat_rov" in msg and "rank 3" in msg
    for axis in ("force z (heave)", "torque x (roll)", "torque y (pitch)"):
        assert axis in msg
    # a combination: every thruster along x at y = z = 0 except a single vertical one:
    # Fy, Mx, Mz missing and My tied to Fz
    pos = np.array([[0.0, 0.0, 0.0]] * 5 + [[0.2, 0.0, 0.0]])
    d = np.array([[1.0, 0, 0]] * 5 + [[0, 0, 1.0]])
    with pytest.raises(ParameterError, match=r"rank 2.*force y \(sway\)") as exc:
        ThrusterLayout(pos, d, -np.ones(6), np.ones(6), vehicle="sled")
    assert "Fz" in str(exc.value) and "My" in str(exc.value)


@pytest.mark.parametrize("kwargs, match", [
    (dict(directions=[[1.0, 1.0, 0]] * 6), "expected a unit vector"),
    (dict(thrust_min=np.ones(6)), r"thruster 0 limits: expected thrust_min <= 0 <= thrust_max"),
    (dict(thrust_max=-np.ones(6)), "thruster 0 limits"),
    (dict(time_constants=np.zeros(6)), "time constant: expected > 0 s, got 0"),
    (dict(positions=np.zeros((5, 3))), r"directions: expected shape \(5, 3\)"),
    (dict(names=("a",)), "expected 6 names"),
])
def test_layout_validation(kwargs, match):
    base = dict(positions=np.zeros((6, 3)), directions=np.vstack([np.eye(3), np.eye(3)]),
                thrust_min=-np.ones(6), thrust_max=np.ones(6), vehicle="v")
    base.update(kwargs)
    with pytest.raises(ParameterError, match=match):
        ThrusterLayout(**base)


def test_bundled_vehicle_layouts_are_full_rank_and_report_their_authority(capsys):
    table = {}
    for key in bundled_vehicles():
        lay = ThrusterLayout.from_vehicle(load_vehicle(key))
        assert lay.rank == 6 and lay.n == 8
        pure, comp = lay.axis_authority(), lay.component_bounds()
        # a pure wrench along one axis can never exceed that component with the others free
        assert np.all(pure[:, 1] <= comp[:, 1] + 1e-9) and np.all(pure[:, 0] <= -comp[:, 0] + 1e-9)
        assert np.all(pure > 0)
        table[key] = pure
        with capsys.disabled():
            print(f"\n{key}: pure-axis authority (-, +) [N, N m]")
            for k, axis in enumerate(WRENCH_AXES):
                print(f"  {axis:18s} {pure[k, 0]:8.2f} {pure[k, 1]:8.2f}")
    rov = table["bluerov2_heavy"]
    # 4 horizontal T200 at 45 deg: (51.5 + 40.2) * 2 cos 45 = 129.7 N sway and surge
    assert rov[1] == pytest.approx([129.68, 129.68], abs=0.01) and rov[0] == pytest.approx([129.68, 129.68], abs=0.01)
    # 4 vertical T200 pushing up: 206 N up (-z), 160.8 N down
    assert rov[2] == pytest.approx([206.0, 160.8])
    assert table["odin_sphere"][2] == pytest.approx([80.0, 80.0])


# -- vehicle files --------------------------------------------------------------------------
def _vehicle(**thruster):
    th = {"position_m": [0, 0, 0], "direction": [1, 0, 0], "max_forward_N": 1, "max_reverse_N": 1}
    th.update(thruster)
    return {"vehicle": {"key": "t", "name": "T"}, "sources": {"s": "test"},
            "parameters": {"mass": {"value": 1.0, "unit": "kg", "source": "s", "status": "estimate"},
                           "volume": {"value": 0.001, "unit": "m^3", "source": "s", "status": "estimate"},
                           "inertia_cg": {"value": [1, 1, 1], "unit": "kg m^2", "source": "s", "status": "estimate"}},
            "thrusters": [th]}


def test_thruster_fields_are_loaded():
    rov = load_vehicle("bluerov2_heavy")
    assert all(t.time_constant_s == 0.1 and t.source == "layout" and t.status == "estimate" for t in rov.thrusters)
    assert "t200_lag" in rov.sources and "vonbenzon2022" in rov.sources["layout"]
    assert all(t.status == "derived" for t in load_vehicle("anisotropic_test_body").thrusters)
    assert all(t.time_constant_s is None for t in load_vehicle("odin_sphere").thrusters)
    v = vehicle_from_dict(_vehicle(time_constant_s=0.2, source="s", status="measured"))
    assert v.thrusters[0].time_constant_s == 0.2


@pytest.mark.parametrize("field, match", [
    (dict(time_constant_s=-0.1), r"f\.toml: thrusters\[0\]\.time_constant_s: expected a positive finite number \[s\], got -0\.1"),
    (dict(time_constant_s="fast"), r"thrusters\[0\]\.time_constant_s: expected a positive.*'fast'"),
    (dict(source="nowhere"), r"thrusters\[0\]\.source: expected one of the \[sources\] keys \['s'\], got 'nowhere'"),
    (dict(status="guess"), r"thrusters\[0\]\.status: expected one of \('measured', 'estimate', 'derived'\), got 'guess'"),
    (dict(lag=1.0), r"thrusters\[0\]\.lag: unknown key; expected one of \['direction', 'max_forward_N'"),
])
def test_bad_thruster_fields_are_config_errors(field, match):
    with pytest.raises(ConfigError, match=match):
        vehicle_from_dict(_vehicle(**field), "f.toml")


def test_layout_from_vehicle_errors():
    params = load_vehicle("bluerov2_heavy")
    ths = list(params.thrusters)
    ths[3] = type(ths[3])(**{**ths[3].__dict__, "time_constant_s": None})
    with pytest.raises(ParameterError, match=r"bluerov2_heavy: thrusters \['T4'\]: time_constant_s missing"):
        ThrusterLayout.from_vehicle(params.replace(thrusters=tuple(ths)))
    with pytest.raises(ParameterError, match="bluerov2_heavy: thrusters: expected at least 6"):
        ThrusterLayout.from_vehicle(params.replace(thrusters=()))


def test_thrust_use_over_time_peaks_at_the_summary_peak():
    """SimulationResult.thrust_use_over_time (the report's and the comparison figure's curve)
    is |thrust| over the limit on its side at every sample; its maximum is the summary's peak
    use; None with ideal actuation."""
    from auvtrack.sim.scenario import bundled_scenario_path, parse_scenario, run_scenario

    text = bundled_scenario_path("helix_default").read_text().replace("duration = 60.0", "duration = 3.0")
    res = run_scenario(parse_scenario(text, "t.toml"))
    use = res.thrust_use_over_time()
    assert use.shape == res.t.shape and np.all(use >= 0)
    assert use.max() == res.thruster_use().peak_use
    hi, lo = res.thrusters["thrust_max"], res.thrusters["thrust_min"]
    for i in (0, len(use) // 3, len(use) - 1):  # by hand: each thruster against the limit on its side
        assert use[i] == max(u / h if u >= 0 else u / l for u, h, l in zip(res.thrust[i], hi, lo))
    assert use.max() > 0.5  # the large initial error drives the thrusters hard
    ideal = run_scenario(parse_scenario(text + '\n[actuators]\ntype = "ideal"\n', "t.toml"))
    assert ideal.thrust_use_over_time() is None
