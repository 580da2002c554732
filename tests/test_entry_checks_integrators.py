"""Issue 7 (library-API fuzz run): every bad argument of the integrators, of the option
arguments of ``auvtrack.validation`` and of a few kernel / io / plotting entry points is an
auvtrack error naming the function, the argument and the value, raised before any work
(no hang: an infinite or absurd span, a step count of 10**400 or a zero tolerance is
refused before the first evaluation of the field, and the adaptive reference has a bound
on its evaluations). The checks change no number: the checked step is the unchecked one
bit for bit, and a rotation passed in is not re-projected."""

from __future__ import annotations

import numpy as np
import pytest

from auvtrack.errors import ArgumentTypeError, AuvtrackError, ConfigError, DimensionError, ParameterError, SimulationError
from auvtrack.geometry import exp_so3
from auvtrack.integrators import integrate_fixed, integrate_reference, rkmk4_step

E3 = np.eye(3)
Z2 = np.ones(2)
NAN, INF = float("nan"), float("inf")


class Endless(BaseException):
    """Raised by :class:`Counted` beyond its limit: an unchecked call that would run for
    ever fails the test instead of hanging it (not an Exception: nothing catches it)."""


class Counted:
    """A decaying field ``(omega, dz) = ((0, 0, 0.1), -z)`` that counts its evaluations
    and raises :class:`Endless` after ``limit`` of them."""

    def __init__(self, limit: int = 20_000):
        self.calls, self.limit = 0, limit

    def __call__(self, t, R, z):
        self.calls += 1
        if self.calls > self.limit:
            raise Endless(f"{self.limit} evaluations: the call was not refused up front")
        return np.array([0.0, 0.0, 0.1]), -z


def _ref(**kw):
    args = dict(t0=0.0, R0=E3, z0=Z2, t1=1.0)
    args.update(kw)
    field = args.pop("field") if "field" in args else Counted()
    return field, lambda: integrate_reference(field, args.pop("t0"), args.pop("R0"), args.pop("z0"),
                                              args.pop("t1"), **args)


def _fixed(**kw):
    args = dict(t0=0.0, R0=E3, z0=Z2, h=0.01, n_steps=3)
    args.update(kw)
    field = args.pop("field") if "field" in args else Counted()
    return field, lambda: integrate_fixed(field, **args)


def _step(**kw):
    args = dict(t=0.0, R=E3, z=Z2, h=0.01)
    args.update(kw)
    field = args.pop("field") if "field" in args else Counted()
    return field, lambda: rkmk4_step(field, **args)


BAD_CALLS = [
    # (label, maker, kwargs, error type, message start)
    ("reference t1=inf", _ref, dict(t1=INF), ParameterError, "integrate_reference: t1: expected a finite number"),
    ("reference t1=nan", _ref, dict(t1=NAN), ParameterError, "integrate_reference: t1:"),
    ("reference t0=nan", _ref, dict(t0=NAN), ParameterError, "integrate_reference: t0: expected a finite"),
    ("reference t1<t0", _ref, dict(t1=-1.0), ParameterError, "integrate_reference: t1: expected a time after t0"),
    ("reference span inf", _ref, dict(t0=-1e308, t1=1e308), ParameterError, "integrate_reference: t1: .*finite span"),
    ("reference t1='1'", _ref, dict(t1="1"), ArgumentTypeError, "integrate_reference: t1: expected a finite number"),
    ("reference atol=0", _ref, dict(atol=0.0), ParameterError, "integrate_reference: atol: expected a positive"),
    ("reference atol=nan", _ref, dict(atol=NAN), ParameterError, "integrate_reference: atol:"),
    ("reference atol=1e-300", _ref, dict(atol=1e-300), ParameterError, "integrate_reference: atol: .*>= 1e-20"),
    ("reference rtol=nan", _ref, dict(rtol=NAN), ParameterError, "integrate_reference: rtol:"),
    ("reference rtol=inf", _ref, dict(rtol=INF), ParameterError, "integrate_reference: rtol:"),
    ("reference rtol=1e-30", _ref, dict(rtol=1e-30), ParameterError, r"integrate_reference: rtol: .*\[2.22e-14, 1\)"),
    ("reference rtol=2", _ref, dict(rtol=2.0), ParameterError, "integrate_reference: rtol:"),
    ("reference method='x'", _ref, dict(method="x"), ParameterError,
     "integrate_reference: method: expected one of RK45, RK23, DOP853"),
    ("reference method=1", _ref, dict(method=1), ArgumentTypeError, "integrate_reference: method:"),
    ("reference t_eval beyond t1", _ref, dict(t_eval=[5.0]), ParameterError,
     r"integrate_reference: t_eval: expected times within \[t0, t1\] = \[0.0, 1.0\] s, got 5.0 to 5.0"),
    ("reference t_eval before t0", _ref, dict(t_eval=[-0.5, 0.5]), ParameterError, "integrate_reference: t_eval:"),
    ("reference t_eval decreasing", _ref, dict(t_eval=[0.5, 0.2]), ParameterError,
     "integrate_reference: t_eval: .*increasing"),
    ("reference field=None", _ref, dict(field=None), ArgumentTypeError, "integrate_reference: field: expected a vector"),
    ("reference R0=2I", _ref, dict(R0=2 * E3), ParameterError, "integrate_reference: R0: expected a 3x3 rotation"),
    ("reference z0 nan", _ref, dict(z0=[NAN, 0.0]), ParameterError, "integrate_reference: z0: expected finite"),
    ("reference max_evaluations=-1", _ref, dict(max_evaluations=-1), AuvtrackError,
     "integrate_reference: max_evaluations:"),
    ("fixed n_steps=10**400", _fixed, dict(n_steps=10**400), AuvtrackError, "integrate_fixed: n_steps: expected an "
     "integer >= 0 and <= 10000000"),
    ("fixed n_steps=-5", _fixed, dict(n_steps=-5), AuvtrackError, "integrate_fixed: n_steps: .* got -5"),
    ("fixed n_steps=2.0", _fixed, dict(n_steps=2.0), ArgumentTypeError, "integrate_fixed: n_steps:"),
    ("fixed n_steps=True", _fixed, dict(n_steps=True), ArgumentTypeError, "integrate_fixed: n_steps:"),
    ("fixed h=nan", _fixed, dict(h=NAN), ParameterError, "integrate_fixed: h: expected a non-zero finite number"),
    ("fixed h=0", _fixed, dict(h=0.0), ParameterError, "integrate_fixed: h: expected a non-zero finite number"),
    ("fixed h=-inf", _fixed, dict(h=-INF), ParameterError, "integrate_fixed: h:"),
    ("fixed t0=inf", _fixed, dict(t0=INF), ParameterError, "integrate_fixed: t0:"),
    ("fixed field=None", _fixed, dict(field=None), ArgumentTypeError, "integrate_fixed: field:"),
    ("fixed R0=[nan,0,0]", _fixed, dict(R0=[NAN, 0, 0]), DimensionError,
     r"integrate_fixed: R0: expected a 3x3 rotation matrix, got shape \(3,\)"),
    ("fixed R0 nan", _fixed, dict(R0=np.full((3, 3), NAN)), ParameterError, "integrate_fixed: R0:"),
    ("fixed R0 reflection", _fixed, dict(R0=-E3), ParameterError, r"integrate_fixed: R0: .*det R = \+1"),
    ("fixed R0='I'", _fixed, dict(R0="I"), ArgumentTypeError, "integrate_fixed: R0:"),
    ("fixed z0 2-D", _fixed, dict(z0=np.ones((2, 2))), DimensionError, "integrate_fixed: z0:"),
    ("step R=2I", _step, dict(R=2 * E3), ParameterError, r"rkmk4_step: R: expected a 3x3 rotation matrix .*2\.0"),
    ("step h='1'", _step, dict(h="1"), ArgumentTypeError, "rkmk4_step: h: expected a non-zero finite number, got '1'"),
    ("step h=10**400", _step, dict(h=10**400), ParameterError, "rkmk4_step: h:"),
    ("step t=None", _step, dict(t=None), ArgumentTypeError, "rkmk4_step: t:"),
    ("step field=class", _step, dict(field=int), ArgumentTypeError, "rkmk4_step: field:"),
    ("step z=['a']", _step, dict(z=["a"]), ArgumentTypeError, "rkmk4_step: z:"),
]


@pytest.mark.parametrize("label, maker, kwargs, error, message", BAD_CALLS, ids=[c[0] for c in BAD_CALLS])
def test_bad_argument_is_refused_before_any_evaluation(label, maker, kwargs, error, message):
    field, call = maker(**kwargs)
    with pytest.raises(error, match="^" + message):
        call()
    assert getattr(field, "calls", 0) == 0


def test_reference_evaluation_budget_ends_an_endless_span():
    """A span no adaptive method covers in the budget: the evaluations are bounded (here
    600), and the error names the bound and the time reached. (t1 = 1e308 is refused up
    front: |t| <= 1e12 s, as every reference.)"""
    field = Counted()
    with pytest.raises(SimulationError, match=r"^integrate_reference: max_evaluations: 600 evaluations of the field "
                                              r"reached only t = "):
        integrate_reference(field, 0.0, E3, Z2, 1e12, max_evaluations=600)
    assert field.calls == 600
    with pytest.raises(ParameterError, match=r"\|t\| <= 1e\+12"):
        integrate_reference(field, 0.0, E3, Z2, 1e308)


def test_checked_step_is_the_unchecked_one_bit_for_bit():
    """The checks change no number: the same stages, and a rotation 1e-9 off SO(3) is
    used as given (not re-projected), in rkmk4_step and integrate_fixed alike."""
    from auvtrack.integrators.lie_rk4 import rkmk4_step_unchecked

    R = exp_so3([0.3, -0.2, 0.5]) + 1e-9 * np.array([[1.0, 0, 0], [0, 0, 0], [0, 0, 0]])
    z = np.array([1.0, 0.5])
    field = Counted()
    R1, z1 = rkmk4_step(field, 0.1, R, z, 0.01)
    R2, z2 = rkmk4_step_unchecked(field, 0.1, R, z, 0.01)
    assert np.array_equal(R1, R2) and np.array_equal(z1, z2)
    Rf, zf = integrate_fixed(field, 0.1, R.tolist(), z.tolist(), 0.01, 5)
    Ru, zu = R, z
    for k in range(5):
        Ru, zu = rkmk4_step_unchecked(field, 0.1 + k * 0.01, Ru, zu, 0.01)
    assert np.array_equal(Rf, Ru) and np.array_equal(zf, zu)
    R0, z0 = integrate_fixed(field, 0.0, R, z, 0.01, 0)  # zero steps: the start, as floats
    assert np.array_equal(R0, R) and np.array_equal(z0, z)


def test_closed_loop_steps_unchecked():
    """simulate keeps its per-step path free of the checks (a NaN there is its
    "diverged" status, not an argument error)."""
    import importlib

    from auvtrack.integrators.lie_rk4 import rkmk4_step_unchecked

    sim_module = importlib.import_module("auvtrack.sim.simulate")
    assert sim_module.rkmk4_step is rkmk4_step_unchecked


# -- auvtrack.validation: malformed options -------------------------------------------------

def _v():
    import auvtrack.validation as V

    return V


BAD_OPTIONS = [
    # (label, malformed call, message, the same option well formed (numpy's types too), its value)
    ("as_int minimum='1'", lambda V: V.as_int("x", 3, minimum="1"), r"validation.as_int\('x'\): minimum: expected an "
     "integer or None, got '1'", lambda V: V.as_int("x", 3, minimum=np.int64(1)), 3),
    ("as_int maximum=2.5", lambda V: V.as_int("x", 3, maximum=2.5), r"validation.as_int\('x'\): maximum:",
     lambda V: V.as_int("x", 3, maximum=3), 3),
    ("check_time t_min=None", lambda V: V.check_time("t", 1.0, None, 2.0),
     r"validation.check_time\('t'\): t_min: expected a real number", lambda V: V.check_time("t", 1.0, 0, 2.0), 1.0),
    ("check_time t_max='2'", lambda V: V.check_time("t", 1.0, 0.0, "2"), r"validation.check_time\('t'\): t_max:",
     lambda V: V.check_time("t", 2.0, 0.0, np.float64(2.0)), 2.0),
    ("check_time t_max=array", lambda V: V.check_time("t", 1.0, 0.0, np.ones(2)),
     r"validation.check_time\('t'\): t_max:", lambda V: V.check_time("t", 1.0, 0.0, np.array(2.0)), 1.0),
    ("as_series min_length=None", lambda V: V.as_series("x", [1.0], min_length=None),
     r"validation.as_series\('x'\): min_length: expected an integer, got None",
     lambda V: V.as_series("x", [], min_length=0).size, 0),
    ("as_series increasing='yes'", lambda V: V.as_series("x", [1.0], increasing="yes"),
     r"validation.as_series\('x'\): increasing: expected True or False",
     lambda V: V.as_series("x", [1.0, 2.0], increasing=np.True_).tolist(), [1.0, 2.0]),
    ("as_float positive=ones(2)", lambda V: V.as_float("x", 1.0, positive=np.ones(2)),
     r"validation.as_float\('x'\): positive: expected True or False, got array",
     lambda V: V.as_float("x", 2, positive=np.True_), 2.0),
    ("as_float nonzero='no'", lambda V: V.as_float("x", 1.0, nonzero="no"), r"validation.as_float\('x'\): nonzero:",
     lambda V: V.as_float("x", -1.0, nonzero=True), -1.0),
    ("as_vector size=None", lambda V: V.as_vector("x", [1, 2, 3], size=None),
     r"validation.as_vector\('x'\): size: expected an integer, got None",
     lambda V: V.as_vector("x", [1, 2], size=np.int64(2)).tolist(), [1.0, 2.0]),
    ("as_vector size=-1", lambda V: V.as_vector("x", [1, 2, 3], size=-1), r"validation.as_vector\('x'\): size:",
     lambda V: V.as_vector("x", [], size=0).size, 0),
    ("as_vector unit=1", lambda V: V.as_vector("x", [1, 2, 3], unit=1), r"validation.as_vector\('x'\): unit:",
     lambda V: V.as_vector("x", [0, 3, 4], unit=True).tolist(), [0.0, 0.6, 0.8]),
]


@pytest.mark.parametrize("label, call, message, good, value", BAD_OPTIONS, ids=[c[0] for c in BAD_OPTIONS])
def test_malformed_option_of_a_validation_helper(label, call, message, good, value):
    """A malformed option is an ArgumentTypeError naming the helper, the field and the
    option; the option well formed (an int, a numpy int or bool) still works."""
    V = _v()
    with pytest.raises(ArgumentTypeError, match="^" + message):
        call(V)
    assert good(V) == value


def test_a_value_error_stays_the_values_error():
    """The options' checks run after the value's on the error path of check_time: an
    out-of-range time is still the ConfigError naming the time, not an option error."""
    V = _v()
    with pytest.raises(ConfigError, match=r"^t: expected a time in \[0, 1\] s, got nan"):
        V.check_time("t", NAN, 0.0, 1.0)
    with pytest.raises(ArgumentTypeError, match=r"^validation.check_time\('t'\): t_max:"):
        V.check_time("t", 5.0, 0.0, None)


# -- kernels, io, plotting, check_step_sizes ------------------------------------------------

def _others():
    import auvtrack.kernels as K
    from auvtrack.io import ResultWriter, write_pieces
    from auvtrack.sim.scenario import bundled_scenario_path, load_scenario

    sc = load_scenario(bundled_scenario_path("station_keeping"))
    return K, ResultWriter, write_pieces, sc


OTHER = [
    ("pack_gains(None)", lambda K, RW, WP, sc, tmp: K.pack_gains(None), ArgumentTypeError,
     "kernels: pack_gains: gains: expected a GeometricGains"),
    ("run_scenario_compiled(None)", lambda K, RW, WP, sc, tmp: K.run_scenario_compiled(None), ArgumentTypeError,
     "run_scenario_compiled: sc: expected a Scenario"),
    ("run_scenario_compiled(controller_type=['x'])",
     lambda K, RW, WP, sc, tmp: K.run_scenario_compiled(sc, controller_type=["x"]), ArgumentTypeError,
     r"run_scenario_compiled: controller_type: expected None or one of geometric, .*got \['x'\]"),
    ("run_scenario_compiled_chunks(progress='1')",
     lambda K, RW, WP, sc, tmp: K.run_scenario_compiled_chunks(sc, 500, progress="1"), ArgumentTypeError,
     "run_scenario_compiled_chunks: progress: expected a callable"),
    ("ResultWriter.append(None)", lambda K, RW, WP, sc, tmp: RW(tmp / "a.nc").append(None), ArgumentTypeError,
     "ResultWriter.append: piece: expected a SimulationResult, got None"),
    ("write_pieces(None)", lambda K, RW, WP, sc, tmp: WP(None, tmp / "b.nc"), ArgumentTypeError,
     "write_pieces: pieces: expected an iterable of SimulationResult pieces"),
]


@pytest.mark.parametrize("label, call, error, message", OTHER, ids=[c[0] for c in OTHER])
def test_other_entry_points(label, call, error, message, tmp_path):
    K, RW, WP, sc = _others()
    with pytest.raises(error, match="^" + message):
        call(K, RW, WP, sc, tmp_path)


def test_check_step_sizes_speed_beyond_the_float_range(rov):
    from auvtrack.control import GeometricController, GeometricGains
    from auvtrack.sim import check_step_sizes

    ctrl = GeometricController(rov, GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    with pytest.raises(ParameterError, match=r"^check_step_sizes: speed_scale: .*beyond the float range"):
        check_step_sizes(rov, ctrl, 0.005, 0.01, speed_scale=10**400)


@pytest.fixture
def short_run(rov):
    import auvtrack as A
    from auvtrack.trajectories import StationKeeping

    ctrl = A.GeometricController(rov, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    return A.simulate(rov, ctrl, StationKeeping(np.zeros(3)), A.VehicleState.make(p_n=[0.5, 0, 0]), 0.3)


def test_animate_frame_rate_beyond_any_gif(short_run, tmp_path):
    from auvtrack.plotting import animate

    with pytest.raises(ConfigError, match=r"^fps: expected an integer <= 1000 "):
        animate(short_run, tmp_path / "a.gif", fps=10**400, max_frames=3, progress=False)


def test_path_figure_stride_beyond_the_run_draws_one_frame(short_run):
    """frames_every larger than the run (10**400 overflowed numpy's arange) is one frame,
    as frames_every = len(t) is."""
    import matplotlib.pyplot as plt

    from auvtrack.plotting import path_3d_figure
    from auvtrack.plotting.views import _frame_indices

    assert _frame_indices(31, 10**400, 15).tolist() == _frame_indices(31, 31, 15).tolist() == [0]
    plt.close(path_3d_figure(short_run, frames_every=10**400))


def test_fast_rotation_test_agrees_with_geometry_is_rotation(rng):
    """The per-call test of rkmk4_step (plain floats) decides as geometry.is_rotation at
    the same tolerance: Haar rotations, perturbations below and above 1e-6, reflections,
    a non-finite entry."""
    from auvtrack.geometry import is_rotation, random_rotations
    from auvtrack.integrators.checks import ROTATION_TOL, _is_rotation

    Rs = random_rotations(100, rng)
    cases = (list(Rs) + [Q + 1e-8 * rng.standard_normal((3, 3)) for Q in Rs]
             + [Q + 1e-5 * rng.standard_normal((3, 3)) for Q in Rs] + [-Q for Q in Rs])
    bad = Rs[0].copy()
    bad[1, 2] = np.inf
    cases.append(bad)
    got = [_is_rotation(Q) for Q in cases]
    assert got == [is_rotation(Q, atol=ROTATION_TOL) for Q in cases]
    assert sum(got) == 200  # the exact and the slightly perturbed ones, no other


def test_a_negative_step_integrates_backward():
    """h < 0 is allowed (a finite difference of V uses it, tests/test_control.py): n steps
    forward then n back return to the start to the scheme's error, O(h^5) a step."""
    field = Counted()
    R0, z0 = exp_so3([0.3, -0.2, 0.5]), np.array([1.0, 0.5])
    R1, z1 = integrate_fixed(field, 0.0, R0, z0, 0.01, 50)
    R2, z2 = integrate_fixed(field, 0.5, R1, z1, -0.01, 50)
    assert np.abs(R2 - R0).max() < 1e-10 and np.abs(z2 - z0).max() < 1e-10
    assert np.abs(z1 - z0 * np.exp(-0.5)).max() < 1e-10  # dz = -z: the closed form
