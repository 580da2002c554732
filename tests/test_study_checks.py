"""A study file is refused, naming the key, before any run (issue 7): sampling ranges that
overflow or leave a parameter's range, a bad ``[saddles] duration``, saddles for a cell of
a rival law, ``apply = "scale"`` on grids, and varied parameters the runs do not read.
Only ``parse_study`` and the sampling functions run here (nothing is simulated)."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from auvtrack.errors import ConfigError
from auvtrack.studies import parse_study
from auvtrack.studies import sampling

from scenario_text import study_head  # tests/scenario_text.py

BASE = study_head("st", 4, 1, 2, controller="{controller}") + textwrap.dedent("""
    [base.simulation]
    duration = 0.2
    dt = 0.01
    control_rate_hz = 100.0

    [base.actuators]
    type = "ideal"
""")


def study_text(vary: str, extra: str = "", controller: str = "") -> str:
    return BASE.format(controller=controller) + textwrap.dedent(vary) + textwrap.dedent(extra)


def refused(text: str) -> str:
    with pytest.raises(ConfigError) as exc:
        parse_study(text)
    return str(exc.value)


# -- 1. sampling ranges ------------------------------------------------------------------

@pytest.mark.parametrize("parameter", ["initial.velocity", "initial.position", "controller.N"])
def test_uniform_whose_width_overflows_is_refused(parameter):
    msg = refused(study_text(f"""
        [[vary]]
        parameter = "{parameter}"
        distribution = "uniform"
        low = -1e308
        high = 1e308
    """))
    assert "vary[0].high" in msg and "overflows" in msg


@pytest.mark.parametrize("mean, std", [(0.0, 1e308), (1e308, 1e307), (-1.79e308, 1e306)])
def test_normal_whose_draws_can_overflow_is_refused(mean, std):
    # |mean| + 14 std is not a float: mean + std z overflows for some |z| < 14
    msg = refused(study_text(f"""
        [[vary]]
        parameter = "controller.N"
        distribution = "normal"
        mean = {mean!r}
        std = {std!r}
    """))
    assert "vary[0].std" in msg and "overflows" in msg


@pytest.mark.parametrize("parameter, low, high, key", [
    ("initial.velocity", -0.1, 1e5, "vary[0].high"),            # beyond the speed limit of [initial]
    ("initial.angular_velocity_deg_s", -1e7, 0.0, "vary[0].low"),
    ("controller.N", -5.0, 15.0, "vary[0].low"),                 # a gain must be positive
])
def test_uniform_bounds_outside_the_parameter_range_are_refused(parameter, low, high, key):
    # every uniform draw lies in [low, high]: both ends are built as values before any run
    msg = refused(study_text(f"""
        [[vary]]
        parameter = "{parameter}"
        distribution = "uniform"
        low = {low!r}
        high = {high!r}
    """))
    assert key in msg
    st = parse_study(study_text(f"""
        [[vary]]
        parameter = "{parameter}"
        distribution = "uniform"
        low = 0.5
        high = 1.0
    """))  # inside the range: accepted, and the draws lie between the bounds
    v = np.asarray(sampling.sample_run(st, 0).random_values[parameter])
    assert np.all((0.5 <= v) & (v <= 1.0))


# -- 2. [saddles] duration -----------------------------------------------------------------

@pytest.mark.parametrize("duration", [1e-9, 0.005, 0.015, 1e7])
def test_bad_saddle_duration_is_refused_before_any_run(duration):
    msg = refused(study_text("""
        [[vary]]
        parameter = "initial.attitude"
        distribution = "haar"
    """, f"""
        [saddles]
        duration = {duration!r}
    """))
    assert msg.split(": ", 1)[1].startswith("saddles.duration"), msg


def test_saddle_scenario_takes_the_saddle_duration():
    st = parse_study(study_text("""
        [[vary]]
        parameter = "initial.attitude"
        distribution = "haar"
    """, """
        [saddles]
        duration = 0.3
    """))
    assert sampling.saddle_scenario(st, 0).simulation.duration == 0.3
    assert sampling.build_scenario(st, sampling.sample_run(st, 0)).simulation.duration == 0.2


# -- 3. saddles and the controller of every grid cell --------------------------------------

def test_saddles_with_a_rival_grid_cell_are_refused():
    msg = refused(study_text("""
        [[vary]]
        parameter = "controller.type"
        distribution = "grid"
        values = ["geometric", "euler_pid"]
    """, """
        [saddles]
        perturbation_deg = 0.001
    """))
    assert "saddles" in msg and "grid cell 1" in msg and "euler_pid" in msg


# -- 4. apply = "scale" ----------------------------------------------------------------------

def test_scale_multiplies_the_base_value_on_grids():
    st = parse_study(study_text("""
        [[vary]]
        parameter = "controller.N"
        distribution = "grid"
        values = [15.0, 0.5]
        apply = "scale"

        [[vary]]
        parameters = ["controller.K", "controller.L_omega"]
        distribution = "grid"
        levels = [[2.0, 1.0], [[1.0, 2.0, 3.0], 2.0]]
        apply = "scale"
    """, "", ""))
    got = []
    for c in range(st.grid_size):
        sc = sampling.build_scenario(st, sampling.sample_run(st, c))
        got.append((sc.controller.N, tuple(sc.controller.K), sc.controller.L_omega))
    assert got == [(225.0, (2.0, 3.0, 4.0), 1.5), (225.0, (1.0, 3.0, 6.0), 3.0),
                   (7.5, (2.0, 3.0, 4.0), 1.5), (7.5, (1.0, 3.0, 6.0), 3.0)]


@pytest.mark.parametrize("vary, key", [
    ("""
        [[vary]]
        parameter = "vehicle.name"
        distribution = "grid"
        values = ["odin_sphere"]
        apply = "scale"
    """, "vary[0].apply"),  # no vehicle.name in [base]
    ("""
        [[vary]]
        parameter = "controller.variant"
        distribution = "grid"
        values = ["printed"]
        apply = "scale"
    """, "vary[0].apply"),  # a string parameter
    ("""
        [[vary]]
        parameter = "controller.N"
        distribution = "grid"
        values = [2.0, "two"]
        apply = "scale"
    """, "vary[0].values[1]"),
    ("""
        [[vary]]
        parameter = "controller.K"
        distribution = "grid"
        values = [[1.0, 2.0]]
        apply = "scale"
    """, "vary[0].values[0]"),  # (3,) times (2,) does not broadcast
])
def test_scale_needs_numbers(vary, key):
    text = study_text(vary)
    if "controller.variant" in vary:
        text = text.replace('N = 15.0\n', 'N = 15.0\nvariant = "corrected"\n', 1)
    assert key in refused(text)


# -- 5. varied parameters the runs do not read -----------------------------------------------

@pytest.mark.parametrize("vary, controller", [
    ("""
        [[vary]]
        parameter = "controller.K"
        distribution = "grid"
        values = [[1.0, 1.5, 2.0], [2.0, 3.0, 4.0]]
    """, 'type = "euler_pid"'),
    ("""
        [[vary]]
        parameter = "controller.N"
        distribution = "log_uniform"
        low = 5.0
        high = 20.0
    """, 'type = "quaternion"'),
    ("""
        [[vary]]
        parameter = "controller.euler_pid.kp_att"
        distribution = "grid"
        values = [1.0, 2.0]
    """, ""),  # the base law is the geometric one
    ("""
        [[vary]]
        parameter = "controller.type"
        distribution = "grid"
        values = ["geometric", "euler_pid"]

        [[vary]]
        parameter = "controller.L_nu"
        distribution = "grid"
        values = [20.0, 30.0]
    """, ""),  # the PID cells would repeat one run
])
def test_varying_a_parameter_the_law_ignores_is_refused(vary, controller):
    msg = refused(study_text(vary, controller=controller))
    assert "vary[" in msg and ".parameter" in msg and "not used by controller.type" in msg
    # the same law and gains paired by levels: a placeholder gain in the PID level is accepted
    st = parse_study(study_text("""
        [[vary]]
        parameters = ["controller.type", "controller.K"]
        distribution = "grid"
        levels = [["geometric", [1.0, 1.5, 2.0]], ["geometric", [2.0, 3.0, 4.0]], ["euler_pid", [1.0, 1.5, 2.0]]]
    """))
    assert st.grid_size == 3
