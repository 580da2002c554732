"""Regressions of the session-8 eighth fuzz run (issue 7), fixed in session 9: each test
fails on the code before (8c30e6a). The lead's share: shared validation helpers."""

import warnings

import numpy as np
import pytest

from auvtrack.errors import ParameterError
from auvtrack.trajectories import AttitudeFlip
from auvtrack.validation import as_vector


@pytest.mark.parametrize("v, expected", [([1e308, 1e308, 0.0], [2 ** -0.5, 2 ** -0.5, 0.0]),
                                         ([-1.7e308, 0.0, 0.0], [-1.0, 0.0, 0.0]),
                                         ([3.0, 4.0, 0.0], [0.6, 0.8, 0.0])])
def test_a_unit_vector_of_a_finite_vector_whose_norm_overflows_is_its_direction(v, expected):
    """as_vector(unit=True) of [1e308, 1e308, 0] had overflowed in the norm (a RuntimeWarning)
    and returned a zero axis, which AttitudeFlip then accepted (a flip about no axis)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        u = as_vector("axis", v, unit=True)
    np.testing.assert_allclose(u, expected, rtol=0, atol=1e-15)
    assert abs(np.linalg.norm(u) - 1.0) < 1e-15
    flip = AttitudeFlip(np.zeros(3), np.eye(3), v, 20.0)
    R = flip.sample(20.0).R_nr
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert abs(np.trace(R) - (1 + 2 * np.cos(np.pi))) < 1e-12  # a half turn about the axis


def test_a_zero_or_tiny_direction_is_still_refused():
    for v in ([0.0, 0.0, 0.0], [1e-13, 0.0, 0.0]):
        with pytest.raises(ParameterError, match="axis: expected a non-zero direction"):
            as_vector("axis", v, unit=True)


# -- the study runner's step check: the scenario key, and the reference's turn --------------
def _group(control_rate_hz, omega_z):
    from types import SimpleNamespace

    import auvtrack as A
    from auvtrack.trajectories import ConstantTwist

    rov = A.load_vehicle("bluerov2_heavy")
    ctrl = A.GeometricController(rov, A.GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    run = SimpleNamespace(plant=rov, controller=ctrl, compensator=None, actuators=None,
                          trajectory=ConstantTwist(np.zeros(3), np.eye(3), np.zeros(3), [0.0, 0.0, omega_z]))
    sc = SimpleNamespace(simulation=SimpleNamespace(dt=0.005, control_rate_hz=control_rate_hz, duration=2.0))
    return run, sc


def test_a_studys_step_check_names_the_control_rate_key_and_sees_the_reference_turn():
    """The runner's per-group check (studies.runner._step_size_failures) is simulate's:
    the too slow control rate is named by its scenario key, and a reference turning faster
    than the control rate is refused (it had been left to diverge in every run)."""
    from auvtrack.studies.runner import _step_size_failures

    X = np.zeros((2, 18))
    X[1, 12:15] = [0.5, 0.0, 0.0]
    assert _step_size_failures(*_group(100.0, 0.5), X) == [None, None]
    slow = _step_size_failures(*_group(0.5, 0.0), X)
    assert all(m and m.startswith("simulation.control_rate_hz: 0.5 Hz is too slow") for m in slow), slow
    fast = _step_size_failures(*_group(100.0, 150.0), X)
    assert all(m and "the reference turns at |omega_r| = 150 rad/s" in m for m in fast), fast


def test_a_huge_finite_scenario_force_is_named_with_its_value():
    """|force| of [1e200, 0, 0] N had overflowed to "peak force inf N", and then to the
    library's "closed_loop_rate_bound: speed_scale: ... inf" (a name the file does not have)."""
    from auvtrack.errors import StabilityError
    from auvtrack.sim.scenario import build_run, parse_scenario

    from scenario_text import station_keeping_text

    text = station_keeping_text(2.0) + '[[disturbance]]\ntype = "constant"\nforce = [1e200, 0.0, 0.0]\n'
    with pytest.raises(StabilityError, match=r"^disturbance\[0\]\.force: its peak force 1e\+200 N"):
        build_run(parse_scenario(text, "s.toml"))


def test_simulate_compiled_checks_its_check_steps_flag():
    import auvtrack as A
    from auvtrack.errors import ArgumentTypeError
    from auvtrack.kernels import simulate_compiled
    from auvtrack.trajectories import StationKeeping

    rov = A.load_vehicle("bluerov2_heavy")
    ctrl = A.GeometricController(rov, A.GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    with pytest.raises(ArgumentTypeError, match="simulate_compiled: check_steps: expected True or False"):
        simulate_compiled(rov, ctrl, StationKeeping([0.0, 0.0, 2.0]), A.VehicleState.make(), 0.1,
                          check_steps=np.ones(2))
