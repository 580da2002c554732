"""Regressions of the session-8 eighth fuzz run (issue 7), fixed in session 9: each test
fails on the code before (8c30e6a). Files, kernels' front ends, geometry and figures
(the library API tester's items 04, 11, 13, 15 and 16d)."""

import gc
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import auvtrack as A
from auvtrack.errors import ArgumentTypeError, AuvtrackError, ParameterError, ResultFileError
from auvtrack.io import ResultWriter, read_result, save_result, write_pieces
from auvtrack.trajectories import StationKeeping

SRC = str(Path(A.__file__).resolve().parents[1])


@pytest.fixture(scope="module")
def loop():
    v = A.load_vehicle("bluerov2_heavy")
    c = A.GeometricController(v, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    tr, s = StationKeeping([0, 0, 0]), A.VehicleState.make(p_n=[0.5, 0, 0])
    return v, c, tr, s, A.simulate(v, c, tr, s, 0.3)


def _temp_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


# -- 04: a class where an iterable is expected ----------------------------------------------
@pytest.mark.parametrize("cls", [dict, list, tuple])
def test_a_class_is_not_an_iterable_of_variables_pieces_or_initial_states(loop, tmp_path, cls):
    """``hasattr(dict, "__iter__")`` is True for the class, so the checks had let it through
    to a bare "TypeError: 'type' object is not iterable"; the protocol is the type's."""
    v, c, tr, s, res = loop
    path = save_result(res, tmp_path / "r.nc")
    with pytest.raises(ResultFileError, match=re.escape(f"variables: expected a list of result variable names, "
                                                        f"got <class '{cls.__name__}'>")):
        read_result(path, variables=cls)
    with pytest.raises(ArgumentTypeError, match="write_pieces: pieces: expected an iterable"):
        write_pieces(cls, tmp_path / "w.nc")
    from auvtrack import kernels as K

    pytest.importorskip("numba")
    for fn in (K.run_zoh_batch, K.run_compiled_batch):
        with pytest.raises(ArgumentTypeError, match=r"kernels: initials: expected an \(N, 18\) array or a sequence"):
            fn(v, c, tr, cls, 0.3)
    # the instances are what they were: a list of names, a list of pieces, a list of states
    assert set(read_result(path, variables=["p_n"])["arrays"]) == {"p_n"}
    assert write_pieces([res], tmp_path / "w.nc").exists()
    from auvtrack.kernels.api import pack_initials

    assert pack_initials([s]).shape == (1, 18) and pack_initials(()).shape == (0, 18)
    assert not list(tmp_path.glob(".*.part"))


# -- 11: a dropped ResultWriter leaves no temporary file ------------------------------------
def test_a_dropped_writer_removes_its_temporary_file_when_collected(loop, tmp_path):
    res = loop[-1]
    w = ResultWriter(tmp_path / "run.nc")
    w.append(next(iter(res.pieces(20))))
    assert len(_temp_files(tmp_path)) == 1
    del w
    gc.collect()
    assert _temp_files(tmp_path) == [] and not (tmp_path / "run.nc").exists()
    # a writer closed or aborted is left alone by the finalizer (the file stays, the old one too)
    w = ResultWriter(tmp_path / "run.nc")
    for piece in res.pieces(20):
        w.append(piece)
    path = w.close()
    del w
    gc.collect()
    assert path.exists() and read_result(path)["t"].shape == res.t.shape
    w = ResultWriter(path)
    w.append(next(iter(res.pieces(20))))
    w.abort()
    del w
    gc.collect()
    assert _temp_files(tmp_path) == [] and read_result(path)["t"].shape == res.t.shape


def test_a_writer_open_at_interpreter_exit_removes_its_temporary_file(tmp_path):
    """A writer still referenced when the interpreter exits (no close, no abort, no del)."""
    code = ("import sys, auvtrack as A\n"
            "from auvtrack.io import ResultWriter\n"
            "from auvtrack.trajectories import StationKeeping\n"
            "v = A.load_vehicle('bluerov2_heavy')\n"
            "c = A.GeometricController(v, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))\n"
            "res = A.simulate(v, c, StationKeeping([0, 0, 0]), A.VehicleState.make(p_n=[0.5, 0, 0]), 0.1)\n"
            f"w = ResultWriter({str(tmp_path / 'run.nc')!r})\n"
            "w.append(res)\n"
            "print(len([p for p in __import__('os').listdir(sys.argv[1]) if p.endswith('.part')]))\n")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": SRC})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "1"  # it was there while the writer lived
    assert _temp_files(tmp_path) == [] and not (tmp_path / "run.nc").exists()


# -- 13: se3_inverse returns new arrays --------------------------------------------------------
@pytest.mark.parametrize("shape", [(), (4,)])
def test_se3_inverse_does_not_alias_its_input(shape):
    from auvtrack.geometry import exp_so3, se3_inverse

    rng = np.random.default_rng(3)
    R = exp_so3(rng.normal(size=shape + (3,)))
    p = rng.normal(size=shape + (3,))
    R0, p0 = R.copy(), p.copy()
    Ri, pi = se3_inverse(R, p)
    assert not np.shares_memory(Ri, R) and not np.shares_memory(pi, p)
    np.testing.assert_array_equal(Ri, np.swapaxes(R0, -1, -2))  # the same numbers
    Ri[...] = 99.0
    pi[...] = 99.0
    np.testing.assert_array_equal(R, R0)
    np.testing.assert_array_equal(p, p0)


# -- 15: a batch has a single run's limits per vehicle and MAX_BATCH_STEPS in all -------------
@pytest.fixture
def no_kernel(monkeypatch):
    """The batch's compiled call replaced by a stub: the checks run, no step is integrated."""
    pytest.importorskip("numba")
    from auvtrack.kernels import _loop

    calls = []
    monkeypatch.setattr(_loop, "run_full_batch", lambda *a: calls.append(a[11].shape[0]))
    return calls


@pytest.mark.parametrize("fn_name", ["run_zoh_batch", "run_compiled_batch"])
def test_a_batch_vehicle_has_the_sample_cap_of_a_single_run(loop, no_kernel, fn_name):
    """duration = 1e6 s had run for minutes inside numba (deaf to SIGALRM and Ctrl-C)
    while run_zoh refused it at once: the same message now, for every batch."""
    from auvtrack import kernels as K

    v, c, tr, s, _ = loop
    fn = getattr(K, fn_name)
    with pytest.raises(ParameterError) as single:
        K.run_zoh(v, c, tr, s, 1e6)
    with pytest.raises(ParameterError) as batch:
        fn(v, c, tr, [s], 1e6)
    assert str(batch.value) == str(single.value) and "expected at most 5e+06" in str(batch.value)
    # the cap (5e6 samples at record_dt = 0.01 s: 5e6 - 1 periods): just inside runs, one more period is refused
    fn(v, c, tr, [s], 49999.99)
    assert no_kernel == [1]
    with pytest.raises(ParameterError, match=r"simulation.duration: 50000 s at a record interval of 0.01 s needs "
                                             r"5000002 samples; expected at most 5e\+06"):
        fn(v, c, tr, [s], 50000.01)


def test_a_batch_call_has_at_most_max_batch_steps_vehicle_steps():
    pytest.importorskip("numba")
    from auvtrack.kernels.api import MAX_BATCH_STEPS, batch_buffers
    from auvtrack.kernels.packing import RECORD_SIZE, pack_state

    X = np.tile(pack_state(A.VehicleState.make()), (10, 1))
    n_sub = 2
    n_periods = MAX_BATCH_STEPS // (10 * n_sub)
    X0, out, d, summaries = batch_buffers(X, n_periods, 1, None, RECORD_SIZE, n_sub)  # exactly the limit
    assert X0.shape == (10, 18) and out.shape == (10, 0, RECORD_SIZE) and summaries.shape[0] == 10
    with pytest.raises(ParameterError, match=r"kernels: simulation.duration: 10 vehicles x 1000000000 integration "
                                             r"steps each is 10000000000 vehicle-steps; expected at most 1e\+09"):
        batch_buffers(X, n_periods * 10, 1, None, RECORD_SIZE, n_sub)
    with pytest.raises(ParameterError, match=r"11 vehicles x 100000000 integration steps each is 1100000000 "
                                             r"vehicle-steps; expected at most 1e\+09 in one batch call"):
        batch_buffers(np.vstack([X, X[:1]]), n_periods, 1, None, RECORD_SIZE, n_sub)  # one vehicle more


def test_a_large_batch_is_refused_before_it_runs(loop, no_kernel):
    from auvtrack import kernels as K

    v, c, tr, s, _ = loop
    with pytest.raises(ParameterError, match="vehicle-steps"):  # 2e6 steps each (1e4 s at dt = 0.005) x 1000
        K.run_zoh_batch(v, c, tr, [s] * 1000, 1e4, record_dt=1.0)
    assert no_kernel == []
    K.run_zoh_batch(v, c, tr, [s] * 500, 1e4, record_dt=1.0)  # 1e9 vehicle-steps: the limit
    assert no_kernel == [500]


# -- 16 (d): save_figure's dpi --------------------------------------------------------------
def test_save_figure_names_a_bad_dpi_before_writing(loop, tmp_path):
    pytest.importorskip("matplotlib")
    from auvtrack.plotting import figures as F
    from auvtrack.plotting.checks import MAX_DPI

    res = loop[-1]
    for bad, exc, match in [(10 ** 400, ParameterError, f"dpi: expected 10 to {MAX_DPI} dots per inch"),
                            (MAX_DPI + 1, ParameterError, f"dpi: expected 10 to {MAX_DPI} dots per inch, got 1001"),
                            (0, ParameterError, "dpi: expected 10 to"), (5, ParameterError, "dpi: expected 10 to"),
                            (150.0, ArgumentTypeError, "dpi: expected an integer number of dots per inch"),
                            (True, ArgumentTypeError, "dpi: expected an integer"),
                            ("110", ArgumentTypeError, "dpi: expected an integer")]:
        with pytest.raises(exc, match=re.escape(match)):
            F.save_figure(F.tracking_figure(res), tmp_path / "f.png", dpi=bad)
    assert list(tmp_path.iterdir()) == []
    assert F.save_figure(F.tracking_figure(res), tmp_path / "f.png", dpi=np.int64(20)).exists()


def test_animate_and_save_figure_share_the_dpi_rule(loop, tmp_path):
    pytest.importorskip("matplotlib")
    from auvtrack.plotting import views
    from auvtrack.plotting.checks import MAX_DPI

    assert views.MAX_DPI == MAX_DPI == 1000
    with pytest.raises(ParameterError, match=re.escape(f"dpi: expected 10 to {MAX_DPI} dots per inch, got 1001")):
        views.animate(loop[-1], tmp_path / "a.gif", dpi=MAX_DPI + 1)
    with pytest.raises(AuvtrackError, match="dpi"):
        views.animate(loop[-1], tmp_path / "a.gif", dpi=2.5)
