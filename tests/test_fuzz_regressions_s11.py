"""Regressions of the fourteenth fuzz run (issue 7, session 11, on 510c872): each test fails
on that code.

Library: values whose ``repr`` fails inside a refusal, NUL characters and over-long paths,
0-d and masked arrays, numpy's time and complex scalars, a None among ``write_pieces``'
pieces, hooks that are not methods, a results path ending in ``/``. Scenario and CLI: a
message check that looked a file up beyond PATH_MAX, a bundled fallback lost there, an
``--output-dir`` beyond PATH_MAX.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import auvtrack
from auvtrack import cli
from auvtrack.control import MomentumObserver
from auvtrack.errors import (ArgumentTypeError, ConfigError, InputFileError, ParameterError,
                             ResultFileError, describe)
from auvtrack.geometry import exp_so3
from auvtrack.io import ResultWriter, read_result, save_result, write_pieces
from auvtrack.report import check_output_folder
from auvtrack.sim.scenario import build_run, load_scenario
from auvtrack.sim.simulate import check_initial
from auvtrack.studies import load_study, open_results
from auvtrack.trajectories import CurveTrajectory, Helix, StationKeeping
from auvtrack.validation import as_float, as_int, as_seed, is_iterable

VEH = auvtrack.load_vehicle("bluerov2_heavy")
GAINS = auvtrack.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20)
CTRL = auvtrack.GeometricController(VEH, GAINS)
START = auvtrack.VehicleState.make(p_n=[0.5, 0.0, 0.0])
SCENARIOS = Path(auvtrack.__file__).parent / "scenarios"


def _run(trajectory=None, controller=CTRL, **kw):
    trajectory = StationKeeping([0.0, 0.0, 0.0]) if trajectory is None else trajectory
    return auvtrack.simulate(VEH, controller, trajectory, START, 0.2, dt=0.01, control_rate=50.0, **kw)


@pytest.fixture(scope="module")
def short_result():
    return _run()


def _deep(levels: int) -> list:
    deep = [0.0]
    for _ in range(levels):
        deep = [deep]
    return deep


class _BadRepr:
    def __repr__(self):
        raise ValueError("no repr")


# -- describe(): the refusal comes out whatever the value --------------------------------------
@pytest.mark.parametrize("value, expected", [
    (10**5000, "<integer of about 5001 digits>"), (-10**5000, "<-integer of about 5001 digits>"),
    (_deep(1200), "<list nested too deep to print>"), (_BadRepr(), "<_BadRepr object>"),
    ([10**5000, 0, 0], "[<integer of about 5001 digits>, 0, 0]"),
    (list(range(10**6)), "[0, 1, 2, 3, ...] (1000000 items)"), ([1.5, 2], "[1.5, 2]")],
    ids=["huge_int", "huge_negative_int", "deep_list", "bad_repr", "list_of_huge_int", "long_list", "plain"])
def test_describe_never_raises(value, expected):
    """repr() raised ValueError (> 4300 digits), RecursionError (1200 deep) or the user's error."""
    assert describe(value) == expected


@pytest.mark.parametrize("call, error", [
    (lambda: auvtrack.VehicleState.make(p_n=10**5000), ParameterError),
    (lambda: StationKeeping([10**5000, 0, 0]), ConfigError),
    (lambda: StationKeeping([0, 0, 0]).position_bound(-10**5000), ParameterError),
    (lambda: auvtrack.VehicleState.make(p_n=_deep(1200)), ParameterError),
    (lambda: auvtrack.GeometricGains(K=_deep(1200), L_nu=40, L_omega=4, N=20), ParameterError),
    (lambda: Helix(_BadRepr(), 0.1), ConfigError)], ids=range(6))
def test_a_value_repr_cannot_print_is_still_refused_by_name(call, error):
    with pytest.raises(error):
        call()


# -- file names the system cannot look up --------------------------------------------------------
NUL_CALLS = [
    (lambda p: read_result(p + "x\x00.nc"), ResultFileError),
    (lambda p: auvtrack.load_vehicle(p + "v\x00.toml"), InputFileError),
    (lambda p: load_study(p + "s\x00.toml"), InputFileError),
    (lambda p: load_scenario(p + "q\x00.toml"), InputFileError),
    (lambda p: check_output_folder(p + "r\x00"), ResultFileError),
]


@pytest.mark.parametrize("call, error", NUL_CALLS)
def test_a_nul_in_a_file_name_is_refused_by_name(tmp_path, call, error):
    """os.stat had raised a bare ValueError("embedded null byte")."""
    with pytest.raises(error, match="without NUL characters"):
        call(str(tmp_path) + "/")


LONG_NAME = "a" * 300
LONG_PATH = "/tmp/" + ("d" * 200 + "/") * 25 + "x.nc"


@pytest.mark.parametrize("call, error, what", [
    (lambda: auvtrack.load_vehicle("/tmp/" + LONG_NAME), InputFileError, "at most 255 bytes"),
    (lambda: load_study("/tmp/" + LONG_NAME + ".toml"), InputFileError, "at most 255 bytes"),
    (lambda: load_scenario("/tmp/" + LONG_NAME + ".toml"), InputFileError, "at most 255 bytes"),
    (lambda: ResultWriter(LONG_PATH), ResultFileError, "at most 4095 bytes"),
    (lambda: open_results(LONG_PATH), InputFileError, "at most 4095 bytes"),
    (lambda: check_output_folder(LONG_PATH), ResultFileError, "at most 4095 bytes")])
def test_an_over_long_file_name_is_refused_by_name(call, error, what):
    """They had raised a bare OSError [Errno 36] File name too long."""
    with pytest.raises(error, match=what):
        call()


def test_a_nul_in_a_scenario_file_name_exits_4_naming_the_key(tmp_path):
    """TOML spells NUL "\\u0000": `auvtrack run` had exited 1 with a traceback."""
    text = (SCENARIOS / "csv_track.toml").read_text()
    assert 'file = "example_track.csv"' in text
    (tmp_path / "s.toml").write_text(text.replace('file = "example_track.csv"', 'file = "example\\u0000track.csv"'))
    proc = subprocess.run([sys.executable, "-m", "auvtrack", "run", str(tmp_path / "s.toml"), "-q", "--no-figure",
                           "-o", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 4, proc.stderr
    assert "Traceback" not in proc.stderr
    assert "trajectory.file" in proc.stderr and "NUL" in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def _long_relative_folder(root: Path, length: int) -> str:
    """A relative folder of ``length`` characters under ``root``, the working folder
    (created by its relative name: ``root`` joined to it is beyond PATH_MAX)."""
    assert Path.cwd() == root
    parts: list[str] = []
    while len("/".join(parts)) < length - 201:
        parts.append("d" * 200)
    parts.append("e" * (length - len("/".join(parts)) - 1))
    rel = "/".join(parts)
    assert len(rel) == length
    Path(rel).mkdir(parents=True)
    return rel


def test_a_message_check_beyond_path_max_keeps_the_real_error(tmp_path, monkeypatch):
    """build_run's test whether a message's head names a file (folder/trajectory.positions,
    beyond PATH_MAX) had raised a bare OSError, and the CLI had said "file error" (exit 4)."""
    monkeypatch.chdir(tmp_path)
    rel = _long_relative_folder(tmp_path, 4080)  # rel/s.toml opens; rel/trajectory.positions is too long
    text = (SCENARIOS / "line.toml").read_text()
    old = 'type = "line"\nstart = [0.0, 0.0, 2.0]\nattitude_rpy_deg = [0.0, 0.0, 30.0]\nspeed = 0.5'
    assert old in text
    text = text.replace(old, 'type = "waypoints"\npositions = [[0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [5.0, 0.0, 2.0]]\n'
                             'max_speed = 0.5\nmax_acceleration = 0.05')
    Path(rel, "s.toml").write_text(text)
    with pytest.raises(ConfigError, match=r"^trajectory\.positions: waypoint 1 repeats waypoint 0"):
        build_run(load_scenario(f"{rel}/s.toml"))


def test_a_folder_named_like_the_key_does_not_double_the_prefix(tmp_path):
    text = (SCENARIOS / "line.toml").read_text()
    old = 'type = "line"\nstart = [0.0, 0.0, 2.0]\nattitude_rpy_deg = [0.0, 0.0, 30.0]\nspeed = 0.5'
    text = text.replace(old, 'type = "waypoints"\npositions = [[0.0, 0.0, 2.0], [0.0, 0.0, 2.0], [5.0, 0.0, 2.0]]\n'
                             'max_speed = 0.5\nmax_acceleration = 0.05')
    (tmp_path / "s.toml").write_text(text)
    (tmp_path / "trajectory.positions").mkdir()
    with pytest.raises(ConfigError, match=r"^trajectory\.positions: waypoint 1"):
        build_run(load_scenario(tmp_path / "s.toml"))


def test_a_bundled_file_is_found_from_a_folder_beyond_path_max(tmp_path, monkeypatch):
    """folder/current_profile.csv beyond PATH_MAX: the lookup's OSError had escaped load_scenario."""
    monkeypatch.chdir(tmp_path)
    rel = _long_relative_folder(tmp_path, 4080)
    Path(rel, "s.toml").write_text((SCENARIOS / "sheared_current_tether.toml").read_text())
    build_run(load_scenario(f"{rel}/s.toml"))  # the bundled current_profile.csv


def test_an_output_dir_beyond_path_max_is_named(tmp_path, monkeypatch, capsys):
    """It had read "file error: [Errno 36] File name too long", naming no option."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s").mkdir()
    assert cli.main(["run", "line", "-q", "--no-figure", "-o", "s/../" * 900]) == cli.EXIT_IO
    err = capsys.readouterr().err
    assert "--output-dir" in err and "at most 4095 bytes" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s"]


# -- 0-d arrays, None and other items where pieces or sequences are expected -------------------
def test_is_iterable_asks_iter_itself():
    assert is_iterable([1]) and is_iterable((x for x in ())) and is_iterable(np.zeros(2))
    assert not is_iterable(np.array(1.0)) and not is_iterable(dict) and not is_iterable("ab")
    assert not is_iterable(np.array(1.0), sized=True) and not is_iterable((x for x in ()), sized=True)


def test_0d_arrays_where_sequences_are_expected_are_named(tmp_path, short_result):
    path = save_result(short_result, tmp_path / "r.nc")
    with pytest.raises(ResultFileError, match="variables: expected a list"):
        read_result(path, variables=np.array(1.0))
    with pytest.raises(ArgumentTypeError, match="write_pieces: pieces: expected an iterable"):
        write_pieces(np.array(1.0), tmp_path / "w.nc")
    with pytest.raises(ArgumentTypeError, match="run_zoh: initial: expected a VehicleState"):
        check_initial("run_zoh", np.array(1.0))  # the compiled front ends' check (len() of unsized object)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.nc"]


@pytest.mark.parametrize("bad, index", [([1.0], 0), (["x", "y"], 0)])
def test_write_pieces_names_an_item_that_is_no_piece(tmp_path, bad, index):
    """'float' object has no attribute 't' (AttributeError)."""
    with pytest.raises(ArgumentTypeError, match=rf"pieces\[{index}\]: expected a SimulationResult piece"):
        write_pieces(bad, tmp_path / "w.nc")
    assert list(tmp_path.iterdir()) == []


def test_a_none_among_the_pieces_is_refused_not_taken_as_their_end(tmp_path, short_result):
    """[p0, p1, None, p2, p3] had written 8 of 16 samples, as 'completed'."""
    pieces = list(short_result.pieces(4))
    assert len(pieces) >= 3
    with pytest.raises(ArgumentTypeError, match=r"pieces\[2\]: expected a SimulationResult piece, got None"):
        write_pieces(pieces[:2] + [None] + pieces[2:], tmp_path / "w.nc")
    assert list(tmp_path.iterdir()) == []
    out = write_pieces(pieces, tmp_path / "w.nc")  # the same pieces without the None: the whole run
    assert len(read_result(out)["t"]) == len(short_result.t)


# -- hooks and methods that are not methods ------------------------------------------------------
@pytest.mark.parametrize("hook, value", [
    ("position_bound", 5.0), ("turn_rate_bound", None), ("time_span", property(lambda self: (0.0, 10.0))),
    ("peak_turn_times", staticmethod(abs)), ("position_bound", staticmethod(lambda a, b, c: 1.0))])
@pytest.mark.parametrize("check_steps", [True, False])
def test_a_hook_that_is_not_such_a_method_is_named(hook, value, check_steps):
    """They had raised bare TypeError ("'float' object is not callable") inside simulate."""
    sub = type("Mine", (StationKeeping,), {hook: value})([0.0, 0.0, 0.0])
    with pytest.raises(ParameterError, match=rf"^Mine\.{hook}: expected a method {hook}\("):
        _run(sub, check_steps=check_steps)


def test_a_curve_hook_that_is_not_a_method_is_named():
    sub = type("MyHelix", (Helix,), {"min_horizontal_speed": 1.0})(3.0, 0.1)
    with pytest.raises(ParameterError, match=r"^MyHelix\.min_horizontal_speed: expected a method"):
        CurveTrajectory(sub)


def test_a_sample_or_demand_that_is_not_a_method_is_named():
    sub = type("X", (StationKeeping,), {"sample": 5.0})([0.0, 0.0, 0.0])
    with pytest.raises(ArgumentTypeError, match=r"trajectory: expected .*sample\(t\)"):
        _run(sub)
    ctrl = type("C2", (auvtrack.GeometricController,), {"demand": None})(VEH, GAINS)
    with pytest.raises(ArgumentTypeError, match=r"controller: .*a method \.demand"):
        _run(controller=ctrl)


# -- masked arrays --------------------------------------------------------------------------------
MASKED = np.ma.masked_array([1.0, 0.0, 0.0], mask=[1, 0, 0])


def test_masked_entries_are_refused_not_read_through_the_mask():
    """derivative had raised numpy.ma's IndexError; make and exp_so3 used the hidden 1.0."""
    ob = MomentumObserver(VEH, 5.0, 5.0)
    with pytest.raises(ConfigError, match="nu_b"):
        ob.derivative(np.zeros(6), np.eye(3), MASKED, np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ParameterError, match="p_n"):
        auvtrack.VehicleState.make(p_n=MASKED)
    with pytest.raises(ConfigError, match="masked entries"):
        exp_so3(MASKED)


def test_a_masked_array_without_masked_entries_is_its_values():
    plain = np.ma.masked_array([0.1, 0.2, 0.3], mask=[0, 0, 0])
    np.testing.assert_array_equal(exp_so3(plain), exp_so3(np.array([0.1, 0.2, 0.3])))
    np.testing.assert_array_equal(auvtrack.VehicleState.make(p_n=plain).p_n, [0.1, 0.2, 0.3])


# -- numpy's time and complex scalars -------------------------------------------------------------
TD = np.timedelta64(1, "s")


@pytest.mark.parametrize("call", [
    lambda: StationKeeping([0, 0, 0]).sample(TD), lambda: CurveTrajectory(Helix(3.0, 0.1)).sample(TD),
    lambda: StationKeeping([0, 0, 0]).position_bound(TD), lambda: as_int("n", TD), lambda: as_seed("s", TD),
    lambda: as_float("x", TD)], ids=range(6))
def test_a_timedelta64_is_no_number(call):
    """np.timedelta64 subclasses np.signedinteger: numpy's UFuncTypeError, bare TypeError."""
    with pytest.raises(ConfigError):
        call()


@pytest.mark.parametrize("value", [np.complex128(0.01 + 5j), np.complex64(0.01 + 5j), np.complex128(0.01)])
def test_a_numpy_complex_scalar_is_no_real_number(value):
    """float() had dropped the imaginary part: Helix(radius=0.01+5j) had radius 0.01."""
    with pytest.raises(ConfigError, match="radius: expected a positive finite number"):
        Helix(value, 0.1)
    with pytest.raises(ConfigError, match="dt"):
        auvtrack.simulate(VEH, CTRL, StationKeeping([0, 0, 0]), START, 0.2, dt=value, control_rate=50.0)


# -- a results path ending in / --------------------------------------------------------------------
@pytest.mark.parametrize("name", ["newdir/", "r.nc/"])
def test_a_results_path_ending_in_a_slash_is_refused(tmp_path, short_result, name):
    """save_result(res, 'out/r.nc/') had written the file out/r.nc."""
    with pytest.raises(ResultFileError, match="ends in '/', which names a folder"):
        save_result(short_result, str(tmp_path) + "/" + name)
    assert list(tmp_path.iterdir()) == []
    save_result(short_result, tmp_path / "r.nc")
    with pytest.raises(ResultFileError, match="ends in '/'"):
        read_result(str(tmp_path / "r.nc") + "/")




# -- lists nested deeper than numpy's 64 dimensions ------------------------------------------------
def test_a_list_nested_too_deep_is_refused_by_name():
    """The bool scan recursed (RecursionError) and np.ndim raised numpy's ValueError."""
    from auvtrack.control import LogShaping
    from auvtrack.control.baselines import SlidingModeController
    from auvtrack.geometry import cross

    with pytest.raises(ConfigError, match=r"^cross: a: expected"):
        cross(_deep(1200), np.zeros(3))
    with pytest.raises(ArgumentTypeError, match=r"^LogShaping\.phi: s: expected"):
        LogShaping().phi(_deep(1200))
    with pytest.raises(ConfigError, match=r"SlidingModeController\.k_pos"):
        SlidingModeController(VEH, lambda_pos=1.0, lambda_att=1.0, k_pos=_deep(100), k_att=1.0, phi_pos=0.1,
                              phi_att=0.1)


def test_the_bool_scan_visits_a_list_holding_itself_once():
    from auvtrack.geometry.so3 import _has_bool

    loop: list = [1.0]
    loop.append(loop)
    assert not _has_bool(loop) and _has_bool([loop, [0.0, [True]]]) and _has_bool((0, np.bool_(False)))
