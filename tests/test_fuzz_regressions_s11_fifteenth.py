"""Regressions of the fifteenth fuzz run (issue 7, session 11, on 0493b19): each test fails
on that code.

An np.matrix through ``cross``'s fast path (a wrong result and a corrupted heap), a float16
infinite time, bytearray and memoryview read as numbers, refusals printing raw values with
``repr``, digit counts of huge integers, path-likes giving bytes or an int, seeds of
thousands of digits.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import auvtrack
from auvtrack.control import ObserverCompensation, MomentumObserver
from auvtrack.control.baselines import QuaternionController, SlidingModeController
from auvtrack.disturbances import ConstantWrench, MeasurementNoise
from auvtrack.errors import AuvtrackError, ConfigError, InputFileError, ResultFileError, int_digits
from auvtrack.geometry import cross
from auvtrack.io import read_result, save_result
from auvtrack.report import write_report
from auvtrack.sim import check_step_sizes
from auvtrack.sim.result import RunInfo
from auvtrack.sim.scenario import build_run, load_scenario
from auvtrack.studies import load_study
from auvtrack.trajectories import StationKeeping
from auvtrack.validation import SEED_LIMIT, as_seed

SCENARIOS = Path(auvtrack.__file__).parent / "scenarios"
VEH = auvtrack.load_vehicle("bluerov2_heavy")
GAINS = auvtrack.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20)
CTRL = auvtrack.GeometricController(VEH, GAINS)
STATE = auvtrack.VehicleState.make(p_n=[0.5, 0.0, 0.0])
REF0 = StationKeeping([0, 0, 0]).sample(0.0)


@pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")  # numpy's word on np.matrix
def test_cross_of_an_np_matrix_is_the_cross_product():
    """np.matrix took the fast path into np.stack: matrix([[-0, -0, -0]]) and, later, SIGSEGV."""
    got = cross(np.asmatrix([0.1, -0.2, 0.3]), np.array([1.0, 0.0, 0.0]))
    assert type(got) is np.ndarray
    np.testing.assert_allclose(np.ravel(got), [0.0, 0.3, 0.2], atol=1e-15)
    np.testing.assert_array_equal(cross(np.array([1, 2, 3]), np.array([4, 5, 6])), [-3.0, 6.0, -3.0])


def test_cross_of_an_np_matrix_leaves_the_heap_intact():
    """In a fresh process, as the corruption showed only when the heap was used afterwards."""
    child = ("import gc, numpy as np\nfrom auvtrack.geometry import cross\n"
             "a = np.asmatrix([0.1, -0.2, 0.3]); b = np.array([1.0, 0.0, 0.0])\n"
             "for _ in range(35): cross(a, b)\n"
             "xs = [np.ones(k % 4999 + 1) for k in range(20000)]; del xs; gc.collect(); print('ok')\n")
    proc = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-500:]


@pytest.mark.parametrize("call", [
    lambda t: StationKeeping([0, 0, 0]).sample(t),
    lambda t: CTRL.demand(t, STATE, REF0, CTRL.initial_state(0.0, STATE, REF0)),
    lambda t: ObserverCompensation(MomentumObserver(VEH, 5.0, 5.0)).output(
        t, np.zeros(6), np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3))], ids=["sample", "demand", "observer"])
def test_a_float16_infinite_time_is_refused(call):
    """1e12 compared with a float16 is the float16 inf: np.float16('inf') had passed."""
    with pytest.raises(ConfigError, match=r"t: expected a finite time"):
        call(np.float16("inf"))
    call(np.float16(0.5))  # a finite float16 time is a time


@pytest.mark.parametrize("text", [bytearray(b"abc"), memoryview(b"abc")], ids=["bytearray", "memoryview"])
def test_bytes_like_values_are_no_numbers(text):
    """numpy read them as 97, 98, 99: StationKeeping at (97, 98, 99) had completed."""
    for call in (lambda: auvtrack.VehicleState.make(p_n=text), lambda: ConstantWrench(text),
                 lambda: StationKeeping(text), lambda: auvtrack.GeometricGains(K=text, L_nu=40, L_omega=4, N=20)):
        with pytest.raises(ConfigError):
            call()


def test_a_memoryview_of_floats_is_numbers():
    p = np.array([0.5, 0.0, 0.0])
    np.testing.assert_array_equal(auvtrack.VehicleState.make(p_n=memoryview(p)).p_n, p)


class _BadRepr:
    def __repr__(self):
        raise RuntimeError("no repr")


def _deep(levels: int) -> list:
    deep: list = [0.0]
    for _ in range(levels):
        deep = [deep]
    return deep


@pytest.mark.parametrize("value", [_deep(5000), 10**5000, _BadRepr(), "x" * 10**6],
                         ids=["deep_list", "huge_int", "bad_repr", "long_text"])
def test_refusals_print_any_value(value):
    """repr() inside the message had raised RecursionError / ValueError / the user's error, or
    printed a 1 MB message."""
    for call in (lambda: QuaternionController(VEH, 1.0, 1.0, 1.0, 1.0, shortest_path=value),
                 lambda: SlidingModeController(VEH, lambda_pos=1.0, lambda_att=1.0, k_pos=1.0, k_att=1.0,
                                               phi_pos=0.1, phi_att=0.1, switching=value),
                 lambda: write_report("/tmp/auvtrack-never-written-report", only=[value])):
        with pytest.raises(ConfigError) as info:
            call()
        assert len(str(info.value)) < 400


@pytest.mark.parametrize("value, digits", [(1, 1), (10**400, 401), (10**4299, 4300), (10**5000, 5001),
                                           (-(10**5000), 5001)], ids=["one", "401", "4300", "5001", "negative"])
def test_int_digits_counts_beyond_pythons_str_limit(value, digits):
    assert int_digits(value) == digits


def test_refusals_of_huge_integers_give_their_digit_count():
    """len(str(10**5000)) had raised ValueError in place of the refusal."""
    with pytest.raises(ConfigError, match=r"5001 digits"):
        check_step_sizes(VEH, CTRL, 0.01, None, speed_scale=10**5000)
    with pytest.raises(ConfigError, match=r"5001 digits"):
        RunInfo(dt=10**5000)


class _FsBytes:
    def __fspath__(self):
        return b"/tmp/none.toml"


class _FsInt:
    def __fspath__(self):
        return 5


@pytest.mark.parametrize("path", [_FsBytes(), _FsInt()], ids=["bytes", "int"])
def test_a_path_like_giving_no_str_is_refused_by_name(path, tmp_path):
    """os.fspath's TypeError had escaped load_scenario, load_study, read_result and save_result."""
    res = auvtrack.simulate(VEH, CTRL, StationKeeping([0, 0, 0]), STATE, 0.05)
    for call in (lambda: load_scenario(path), lambda: load_study(path), lambda: read_result(path),
                 lambda: save_result(res, path)):
        with pytest.raises(AuvtrackError, match=r"expected a (file path|results file)|file path"):
            call()


def test_seeds_lie_below_2_to_the_128():
    """A 5001-digit seed had been taken; repr() of the noise then raised ValueError."""
    assert as_seed("s", SEED_LIMIT - 1) == 2**128 - 1
    for seed in (SEED_LIMIT, 10**5000):
        with pytest.raises(ConfigError, match=r"noise\.seed: expected a non-negative integer below 2\*\*128"):
            MeasurementNoise([0.01] * 3, [0.001] * 3, [0.01] * 3, [0.001] * 3, seed)


# -- signals tester ---------------------------------------------------------------------------------
def test_a_results_file_declaring_more_samples_than_any_run_is_refused(tmp_path, monkeypatch):
    """A 0.7 MB file declaring 20 million samples had been read for minutes, to 10 GB; the
    limit is lowered here so that a small file stands for it."""
    import auvtrack.io.netcdf as netcdf

    res = auvtrack.simulate(VEH, CTRL, StationKeeping([0, 0, 0]), STATE, 0.2, dt=0.01, control_rate=50.0)
    path = save_result(res, tmp_path / "r.nc")
    monkeypatch.setattr(netcdf, "MAX_SAMPLES", len(res.t) - 1)
    with pytest.raises(ResultFileError, match=rf"declares {len(res.t)} time samples, more than the {len(res.t) - 1}"):
        read_result(path)
    monkeypatch.setattr(netcdf, "MAX_SAMPLES", len(res.t))
    assert len(read_result(path)["t"]) == len(res.t)


def test_a_signal_held_while_the_temporary_file_is_made_leaves_no_file(tmp_path, monkeypatch):
    """A signal that came after the block's own check, raised as the block ended, had left
    .r.nc.XXXXXXXX.part (4 of 18 traced positions in `auvtrack run`)."""
    import contextlib

    import auvtrack.io.atomic as atomic

    @contextlib.contextmanager
    def held_then_raised():
        yield atomic._Pending()
        raise KeyboardInterrupt  # the held SIGINT, delivered as the block ends

    monkeypatch.setattr(atomic, "deferred_signals", held_then_raised)
    with pytest.raises(KeyboardInterrupt):
        atomic.AtomicFile(tmp_path / "r.nc")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["dangling", "loop"])
def test_a_store_that_is_a_symlink_to_nothing_is_named(tmp_path, kind):
    """The final rename onto it had failed with "[Errno 20] Not a directory" naming an internal folder."""
    from auvtrack.studies import run_study

    link = tmp_path / "almost_global.zarr"
    link.symlink_to("nowhere" if kind == "dangling" else "almost_global.zarr")
    with pytest.raises(ResultFileError, match=r"is a symbolic link to nothing"):
        run_study(load_study("almost_global"), tmp_path, runs=2, scheduler="serial")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["almost_global.zarr"]


# -- scenario tester --------------------------------------------------------------------------------
def test_a_toml_integer_past_pythons_digit_limit_is_refused_by_name():
    """tomllib's ValueError had escaped parse_toml: a traceback, exit 1."""
    from auvtrack.io.files import parse_toml

    with pytest.raises(ConfigError, match=r"^s\.toml: an integer literal of more than 4300 digits"):
        parse_toml("x = " + "9" * 5000 + "\n", "s.toml")


def test_a_key_of_too_many_dotted_parts_is_refused_at_once():
    """tomllib's time grows with the square of the parts: 100,000 parts had not ended in 60 s."""
    import time

    from auvtrack.io.files import MAX_KEY_PARTS, parse_toml

    start = time.perf_counter()
    with pytest.raises(ConfigError, match=r"^s\.toml: line 2: a key of 100000 dotted parts"):
        parse_toml("a = 1\n" + ".".join(["k"] * 100_000) + " = 1\n", "s.toml")
    with pytest.raises(ConfigError, match=r"line 1: a key of 70 dotted parts"):
        parse_toml("[" + ".".join(["t"] * 70) + "]\n", "s.toml")
    assert time.perf_counter() - start < 2.0
    nested = parse_toml(".".join(["k"] * MAX_KEY_PARTS) + " = 1\n", "s.toml")  # at the limit: parsed
    for _ in range(MAX_KEY_PARTS):
        nested = nested["k"]
    assert nested == 1
    rows = parse_toml("x = [\n[" + ", ".join(["1.5"] * 200) + "],\n]\n", "s.toml")  # an array's row is no key
    assert rows["x"][0][:2] == [1.5, 1.5]


def _line_with_vehicle(name: str) -> str:
    text = (SCENARIOS / "line.toml").read_text()
    assert '[vehicle]\nname = "bluerov2_heavy"' in text
    return text.replace('[vehicle]\nname = "bluerov2_heavy"', f'[vehicle]\nname = "{name}"')


def test_a_bare_vehicle_file_name_is_looked_up_beside_the_scenario(tmp_path, monkeypatch):
    """It had been looked up in the working folder: another folder's `myveh` ran silently."""
    vehicles = Path(auvtrack.__file__).parent / "models" / "vehicles"
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "myveh").write_text((vehicles / "bluerov2_heavy.toml").read_text())
    (tmp_path / "b" / "myveh").write_text((vehicles / "odin_sphere.toml").read_text())
    (tmp_path / "a" / "s.toml").write_text(_line_with_vehicle("myveh"))
    for cwd in ("a", "b"):
        monkeypatch.chdir(tmp_path / cwd)
        assert build_run(load_scenario(tmp_path / "a" / "s.toml")).plant.key == "bluerov2_heavy"
    (tmp_path / "a" / "myveh").unlink()
    with pytest.raises(ConfigError, match=r"^vehicle\.name: expected a bundled vehicle"):
        build_run(load_scenario(tmp_path / "a" / "s.toml"))  # b/myveh is not the scenario's


def test_a_nul_vehicle_name_is_a_file_error(tmp_path):
    (tmp_path / "s.toml").write_text(_line_with_vehicle("\\u0000"))
    with pytest.raises(InputFileError, match=r"^vehicle\.name .*without NUL characters"):
        build_run(load_scenario(tmp_path / "s.toml"))


@pytest.mark.parametrize("old, new, key", [
    ('file = "example_track.csv"', 'file = "example_track.csv/"', "trajectory.file")])
def test_an_input_file_key_ending_in_a_slash_is_refused(tmp_path, old, new, key):
    """The / had been dropped: "t.csv/" read t.csv, and "current_profile.csv/" lost the bundled file."""
    text = (SCENARIOS / "csv_track.toml").read_text()
    assert old in text
    (tmp_path / "s.toml").write_text(text.replace(old, new))
    with pytest.raises(InputFileError, match=rf"^{key} .*ends in '/', which names a folder"):
        load_scenario(tmp_path / "s.toml")


def test_an_output_through_a_symlink_loop_is_no_traceback(tmp_path, monkeypatch, capsys):
    """Path.resolve() raises RuntimeError on a loop in Python 3.11: `plot -o loop.png` had exited 1."""
    from auvtrack import cli

    monkeypatch.chdir(tmp_path)
    res = auvtrack.simulate(VEH, CTRL, StationKeeping([0, 0, 0]), STATE, 0.2, dt=0.01, control_rate=50.0)
    save_result(res, tmp_path / "r.nc")
    (tmp_path / "loop.png").symlink_to("loop.png")
    assert cli._same_path(Path("loop.png"), Path("r.nc")) is False
    code = cli.main(["plot", "r.nc", "-o", "loop.png"])
    assert code in (cli.EXIT_OK, cli.EXIT_IO) and "Traceback" not in capsys.readouterr().err
