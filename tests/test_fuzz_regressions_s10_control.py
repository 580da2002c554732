"""Regressions of the tenth API fuzz run, control layer (/tmp/f17/api/defects 02 and 06)."""

import math
import re

import numpy as np
import pytest

import auvtrack as A
from auvtrack import control as C
from auvtrack.control.checks import spectral_radius
from auvtrack.errors import ArgumentTypeError, ConfigError, DimensionError, GainError
from auvtrack.sim.scenario import build_run, parse_scenario
from auvtrack.trajectories import StationKeeping

from scenario_text import station_keeping_text  # tests/scenario_text.py


# -- 02: spectral_radius (in control.checks.__all__) had raised numpy's errors ------------------
@pytest.mark.parametrize("bad, error", [
    (1.0, DimensionError),  # numpy's LinAlgError (0-dimensional array)
    (np.ones((3, 4)), DimensionError),  # LinAlgError: last 2 dimensions must be square
    (np.ones((0, 0)), DimensionError),  # ValueError: zero-size array to max()
    (np.ones((2, 3, 3)), DimensionError),  # had returned one radius for a stack of matrices
    ([1.0, 2.0], DimensionError),
    (None, ArgumentTypeError),  # TypeError from np.isfinite
    ("1", ArgumentTypeError),
    (b"1", ArgumentTypeError),
    ([[True, False], [False, True]], ArgumentTypeError),
    ([[1.0 + 0j]], ArgumentTypeError),
    ([[1.0, 2.0], [3.0]], ArgumentTypeError),  # ragged
    (object(), ArgumentTypeError),
])
def test_spectral_radius_refuses_what_is_no_square_matrix(bad, error):
    with pytest.raises(error, match=r"^spectral_radius: A: expected a non-empty square matrix of real numbers"):
        spectral_radius(bad)


def test_spectral_radius_on_good_input_is_unchanged():
    assert spectral_radius(np.diag([1.0, -3.0])) == 3.0
    assert spectral_radius([[1, 2], [3, 4]]) == spectral_radius(np.array([[1.0, 2.0], [3.0, 4.0]]))
    assert spectral_radius(np.eye(3, dtype=int)) == 1.0
    assert spectral_radius(np.float32([[0.0, 2.0], [2.0, 0.0]])) == 2.0
    assert spectral_radius(np.ones((1, 1))) == 1.0
    # non-finite entries still give inf: the step checks' "no step is stable ... gains"
    assert spectral_radius(np.array([[0.0, math.inf], [1.0, 0.0]])) == math.inf
    assert spectral_radius([[0.0, math.nan], [1.0, 0.0]]) == math.inf


# -- 06: SaturatedPotential(1.4e154): scale**2 had overflowed --------------------------------
LO, HI = 1e-12, 1e12  # control.gains.SCALE_RANGE


def test_scale_range_is_documented():
    from auvtrack.control import gains

    assert gains.SCALE_RANGE == (LO, HI)
    assert "[1e-12, 1e12]" in C.SaturatedPotential.__doc__


@pytest.mark.parametrize("scale", [1.4e154, 1e200, 1e308, 1.0000001e12, 1e-13, 1e-200, 5e-324])
def test_saturation_scale_beyond_its_range_is_refused(scale):
    """value()/gradient() had raised a bare OverflowError (1.4e154 and up), simulate had ended
    "diverged" at t = 0 where simulate_compiled completed; 1e-200 had made U(0) NaN."""
    with pytest.raises(GainError, match=r"^SaturatedPotential\.scale: expected a scale in \[1e-12, 1e\+12\] "
                                        r"sqrt\(N m\).*got " + re.escape(repr(scale))):
        C.SaturatedPotential(scale)


@pytest.mark.parametrize("scale", [LO, 1e-6, 3.0, 1e6, HI])
def test_value_and_gradient_finite_over_the_range(scale):
    U = C.SaturatedPotential(scale)
    rng = np.random.default_rng(10)
    for lam in (1e-12, 1.0, 20.0, 1e12):  # N over GAIN_RANGE
        N = lam * np.eye(3)
        for r in [0.0, 1e-300, *np.geomspace(1e-12, 1e100, 25)]:
            x = rng.standard_normal(3)
            x *= r / np.linalg.norm(x)
            g, u = U.gradient(x, N), U.value(x, N)
            assert np.all(np.isfinite(g)) and math.isfinite(u) and u >= 0.0, (scale, lam, r, g, u)
            assert np.linalg.norm(g) <= math.sqrt(lam) * scale * (1 + 1e-12)


def test_force_bound_beyond_the_scale_range_names_the_force():
    with pytest.raises(GainError, match=r"^SaturatedPotential\.for_force_bound\.force: 1e\+30 N .*SCALE_RANGE"):
        C.SaturatedPotential.for_force_bound(1e30, 20.0)
    assert C.SaturatedPotential.for_force_bound(50.0, 20.0).scale == pytest.approx(50.0 / math.sqrt(20.0))
    base = station_keeping_text(0.2)
    with pytest.raises(ConfigError, match=r"^controller\.potential\.scale: expected a scale in"):
        build_run(parse_scenario(base.replace(
            "N = 15.0", 'N = 15.0\n[controller.potential]\nkind = "saturated"\nscale = 1e200'), "s.toml"))


def test_engines_agree_at_the_largest_scale():
    """At 1e200 simulate had said "diverged" (0 samples), simulate_compiled "completed"."""
    pytest.importorskip("numba")
    from auvtrack.kernels import simulate_compiled

    v = A.load_vehicle("bluerov2_heavy")
    gains = A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20, potential=C.SaturatedPotential(HI))
    ctl = A.GeometricController(v, gains)
    args = (v, ctl, StationKeeping([0, 0, 0]), A.VehicleState.make(p_n=[0.5, 0, 0]), 0.2)
    py = A.simulate(*args, dt=0.01, control_rate=50.0)
    jit = simulate_compiled(*args, dt=0.01, control_rate=50.0)
    assert py.status == jit.status == "completed", (py.message, jit.message)
    assert len(py.t) == len(jit.t) == 11
    np.testing.assert_allclose(py.p_n, jit.p_n, rtol=0, atol=1e-12)
