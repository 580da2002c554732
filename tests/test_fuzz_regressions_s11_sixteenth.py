"""Regressions of the sixteenth fuzz run (issue 7, session 11, on 6c4d9f3): each test fails
on that code (the store cases are in tests/test_store_damage.py).

The dotted-key limit's false positives (dots in multi-line strings) and misses (inline
tables, quoted parts), text-likes and complex numbers taken as bounds, masked 0-d times,
integrator fields returning nonsense, endless iterators, results files declaring a
million thrusters, metadata numbers beyond the float range and text that is no UTF-8,
input names ending in ``/.``.
"""

from __future__ import annotations

import itertools
import time
from collections import UserString

import numpy as np
import pytest

import auvtrack
from auvtrack.control import printed_forms
from auvtrack.control.geometric import ReferenceBounds
from auvtrack.disturbances import StepWrench, SumOfWrenches
from auvtrack.errors import ArgumentTypeError, ConfigError, ParameterError, ResultFileError
from auvtrack.integrators import integrate_fixed, integrate_reference, rkmk4_step
from auvtrack.io import read_result, save_result
from auvtrack.io.files import as_path, parse_toml
from auvtrack.trajectories import StationKeeping, ThrustSchedule
from auvtrack.validation import as_float

VEH = auvtrack.load_vehicle("bluerov2_heavy")
CTRL = auvtrack.GeometricController(VEH, auvtrack.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
STATE = auvtrack.VehicleState.make(p_n=[0.5, 0.0, 0.0])


@pytest.fixture(scope="module")
def result():
    return auvtrack.simulate(VEH, CTRL, StationKeeping([0, 0, 0]), STATE, 0.2, dt=0.01, control_rate=50.0)


# -- the dotted-key limit ---------------------------------------------------------------------------
@pytest.mark.parametrize("text", [
    'description = """\nSee the notes' + "." * 70 + ' = good\n[ref' + "." * 70 + ']\n"""\nx = 1\n',
    "description = '" + "a." * 80 + "'\nK = 2\n", "# " + "a.b" * 80 + " = 1\nx = 1\n",
    "x = [\n[" + ", ".join(["1.5"] * 200) + "],\n]\nt = 1979-05-27T07:32:00.999\n"], ids=range(4))
def test_dots_in_strings_comments_and_values_are_no_key(text):
    parse_toml(text, "s.toml")  # valid TOML: refused as "a key of 71 dotted parts" before


@pytest.mark.parametrize("text", [
    "x = { " + ".".join(["a"] * 100_000) + " = 1 }\n", "x = [{ " + ".".join(["a"] * 100_000) + " = 1 }]\n",
    '[","' + '.a' * 100_000 + "]\n", ".".join(['"q.q"'] * 100_000) + " = 1\n"],
    ids=["inline", "inline_row", "quoted_header", "quoted_parts"])
def test_long_dotted_keys_in_every_form_are_refused_at_once(text):
    """Inline tables and quoted parts had slipped past the limit: 54-64 s for 200 KB."""
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"a key of \d+ dotted parts; expected at most 64"):
        parse_toml(text, "s.toml")
    assert time.perf_counter() - start < 5.0


# -- numbers ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [bytearray(b"1"), memoryview(b"1"), np.complex128(1 + 5j), UserString("1")],
                         ids=["bytearray", "memoryview", "complex", "userstring"])
def test_text_likes_and_complex_are_no_bounds(value):
    with pytest.raises(ParameterError, match="expected a non-negative number"):
        ReferenceBounds(speed=value, angular_rate=1.0)


def test_a_user_string_is_no_number():
    """float(UserString('1')) is 1.0: simulate(duration=UserString('1')) had completed."""
    with pytest.raises(ConfigError, match="got '1'"):
        as_float("duration", UserString("1"))


@pytest.mark.parametrize("t", [np.ma.masked, np.ma.masked_array(5.0, mask=True)], ids=["masked", "masked_5"])
def test_a_masked_time_is_no_time(t):
    with pytest.raises(ConfigError, match="t: expected a finite time"):
        StationKeeping([0, 0, 0]).sample(t)


# -- integrator fields --------------------------------------------------------------------------------
E3 = np.eye(3)


@pytest.mark.parametrize("out", [None, (1, 2, 3), ("a", "b"), (np.zeros(3), None)], ids=range(4))
@pytest.mark.parametrize("call", [
    lambda f: integrate_fixed(f, 0.0, E3, np.ones(3), 0.01, 10),
    lambda f: integrate_reference(f, 0.0, E3, np.ones(3), 0.1),
    lambda f: rkmk4_step(f, 0.0, E3, np.ones(3), 0.01)], ids=["fixed", "reference", "step"])
def test_a_field_returning_nonsense_is_named(call, out):
    """A bare TypeError / ValueError from inside the step."""
    with pytest.raises(ArgumentTypeError, match=r"field: expected \(omega \(3,\), dz \(3,\)\)"):
        call(lambda t, R, z: out)


def test_a_field_of_the_wrong_shape_is_named():
    from auvtrack.errors import DimensionError

    with pytest.raises(DimensionError, match="got shapes"):
        integrate_fixed(lambda t, R, z: (np.zeros(3), np.zeros(2)), 0.0, E3, np.ones(3), 0.01, 1)


# -- endless iterators ---------------------------------------------------------------------------------
@pytest.mark.parametrize("call", [
    lambda: printed_forms(itertools.count()), lambda: StepWrench(itertools.count()),
    lambda: SumOfWrenches(itertools.count()),
    lambda: ThrustSchedule(VEH, [0, 0, 0], np.eye(3), [0, 0, 0], [0, 0, 0], itertools.count(), 10.0)],
    ids=["printed", "steps", "parts", "schedule"])
def test_an_endless_iterator_is_refused_not_read_for_ever(call):
    """list(itertools.count()) had filled the memory, deaf to Ctrl-C."""
    with pytest.raises(ConfigError, match="expected at most 1000000 items"):
        call()


def test_read_result_refuses_an_endless_list_of_variables(tmp_path, result):
    path = save_result(result, tmp_path / "r.nc")
    with pytest.raises(ResultFileError, match="variables: expected at most 1000000 items"):
        read_result(path, variables=itertools.count())


# -- results files and metadata ----------------------------------------------------------------------
def test_a_results_file_declaring_a_million_thrusters_is_refused(tmp_path, result):
    """143 kB declaring 4 million had been read to 1.2 GB before it was refused."""
    import netCDF4

    path = save_result(result, tmp_path / "r.nc")
    with netCDF4.Dataset(path, "a") as ds:
        ds.createDimension("thruster", 1_000_000)
    with pytest.raises(ResultFileError, match="declares 1000000 thrusters, more than the 1000"):
        read_result(path)


def test_metadata_numbers_beyond_the_float_range_and_non_utf8_text_are_named(result):
    with pytest.raises(ParameterError, match=r"metadata\['dt'\]: expected a number within the float range"):
        result.with_metadata(dt=10**400)
    with pytest.raises(ConfigError, match=r"metadata\['note'\]: expected text in UTF-8"):
        result.with_metadata(note="\udcff")


# -- names ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["t.csv/.", "t.csv/..", "a/."])
def test_a_file_name_ending_in_a_dot_part_names_a_folder(name):
    """Path("t.csv/.") is t.csv, while the system sees a folder: the file had been read."""
    with pytest.raises(ConfigError, match="which names a folder; expected a file name"):
        as_path("trajectory.file", name, error=ConfigError)


# -- the seventeenth run (on cc38c57) -------------------------------------------------------------------
@pytest.mark.parametrize("text", [
    'description = "' + "." * 70 + '"\ndt = 5e-' + "0" * 40_000 + "3\n",
    'd = "' + "." * 70 + '"\n' + "a" * 100_000 + " = 1\n"], ids=["zeros", "long_bare_key"])
def test_the_dotted_key_scan_is_linear(text):
    """A long run of key characters without a dot had made the scan quadratic (20 s for 80 kB)."""
    start = time.perf_counter()
    parse_toml(text, "s.toml")
    assert time.perf_counter() - start < 2.0


def test_an_escaped_triple_quote_does_not_end_a_multi_line_string():
    text = 'description = """\nsee \\""" ' + ".".join(["a"] * 70) + ' = 1\n"""\nx = 1\n'
    assert parse_toml(text, "s.toml")["x"] == 1


@pytest.mark.parametrize("value", [range(10**18), range(10**20)], ids=["1e18", "1e20"])
def test_a_huge_lazy_sequence_is_refused_by_name(value):
    """np.asarray(range(10**18)) had raised a bare MemoryError."""
    from auvtrack.geometry import exp_so3

    with pytest.raises(ConfigError, match="more than 10000000 items"):
        exp_so3(value)
    with pytest.raises(ConfigError, match="p_n"):
        auvtrack.VehicleState.make(p_n=value)


@pytest.mark.parametrize("call", [
    lambda p: save_result(RESULT_SHORT(), p, compress=np.timedelta64(1, "s")),
    lambda p: __import__("auvtrack.io", fromlist=["ResultWriter"]).ResultWriter(p, expected_samples=np.timedelta64(1, "s"))],
    ids=["compress", "expected_samples"])
def test_a_timedelta64_is_no_count(tmp_path, call):
    with pytest.raises(ResultFileError, match="expected"):
        call(tmp_path / "r.nc")


def RESULT_SHORT():
    return auvtrack.simulate(VEH, CTRL, StationKeeping([0, 0, 0]), STATE, 0.1, dt=0.01, control_rate=50.0)


@pytest.mark.parametrize("args", [["plot", "r.nc", "-o", "fig.png/."], ["plot", "r.nc/."]], ids=["output", "input"])
def test_cli_names_ending_in_a_dot_part_are_refused(tmp_path, monkeypatch, args):
    """plot -o fig.png/. had written fig.png; plot r.nc/. had read r.nc."""
    from auvtrack import cli

    monkeypatch.chdir(tmp_path)
    save_result(RESULT_SHORT(), tmp_path / "r.nc")
    assert cli.main(args) == cli.EXIT_CONFIG  # argparse's usage error
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.nc"]


def test_a_csv_quaternion_whose_norm_overflows_is_named(tmp_path):
    """Cells past ~1.3e154 overflowed the norm to inf: scipy's bare "Found zero norm quaternions"."""
    from auvtrack.trajectories import CsvTrajectory

    (tmp_path / "t.csv").write_text("t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1e300,0,0,0\n" + "".join(f"{k},{k},0,0,1,0,0,0\n" for k in range(1, 6)))
    with pytest.raises(ConfigError, match=r"data row 1: qw, qx, qy, qz: expected a quaternion whose norm is a finite"):
        CsvTrajectory.from_csv(tmp_path / "t.csv")


def test_a_depth_profile_header_past_csvs_field_limit_is_named(tmp_path):
    """csv's own _csv.Error had escaped: a traceback, exit 1."""
    from auvtrack.disturbances import DepthProfileCurrent

    (tmp_path / "p.csv").write_text('"' + "d" * 200_000 + '",north,east,down\n0,0,0,0\n10,0,0,0\n')
    with pytest.raises(ConfigError, match=r"line 1: not a CSV header row"):
        DepthProfileCurrent.from_csv(tmp_path / "p.csv")


def test_a_study_with_many_invalid_levels_is_refused_at_once():
    """The problem lines were de-duplicated with a list's `in`: 170,000 levels had not ended in 60 s."""
    from auvtrack.studies import parse_study

    from scenario_text import study_head  # tests/scenario_text.py

    text = study_head("many", 4, 5, 2) + '[[vary]]\nparameter = "controller.K"\nlevels = [' + \
        ", ".join(["-1.0"] * 100_000) + "]\n"
    start = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        parse_study(text)
    assert time.perf_counter() - start < 10.0
    assert len(str(info.value).splitlines()) <= 22
