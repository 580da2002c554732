"""Streamed results (issue 7 item 14): a run written piece by piece (io.writer.ResultWriter)
is the file save_result writes, the summary of the pieces is the run's summary, pieces
concatenate back to the run, the writer is atomic under errors and signals, and its
memory does not grow with the run."""

import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

import auvtrack
from auvtrack.errors import ResultFileError
from auvtrack.io import ResultWriter, read_result, result_to_dataset, save_result, thin_indices, write_pieces
from auvtrack.sim.result import SimulationResult, SummaryAccumulator, _BlockSum
from auvtrack.sim.scenario import bundled_scenario_path, load_scenario, parse_scenario, run_scenario

from scenario_text import station_keeping_text

SRC = str(Path(auvtrack.__file__).resolve().parents[1])


def _short(name: str, duration: float) -> SimulationResult:
    text = bundled_scenario_path(name).read_text()
    sc = parse_scenario(text.replace("duration = 60.0", f"duration = {duration}"), f"{name}.toml")
    assert sc.simulation.duration == duration
    return run_scenario(sc)


@pytest.fixture(scope="module")
def runs():
    """Thrusters saturating at the start (helix_default), compensation, bound ratios and a
    current (current_observer), ideal actuation (station keeping), and a diverged run."""
    from unittest import mock

    # 1e100 N is refused by the scenario's speed check (session 8): skipped here to reach the loop's divergence
    diverging = station_keeping_text(0.5) + '[[disturbance]]\ntype = "constant"\nforce = [1e100, 0.0, 0.0]\n'
    with mock.patch("auvtrack.sim.scenario._check_disturbance_speeds", lambda *a: None):
        diverged = run_scenario(parse_scenario(diverging, "d.toml"))
    return {"helix_default": _short("helix_default", 6.0), "current_observer": _short("current_observer", 3.0),
            "ideal": run_scenario(parse_scenario(station_keeping_text(2.0), "t.toml"), ideal_actuation=True),
            "diverged": diverged}


def _same_array(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


def _same_attr(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray) or isinstance(a, np.generic):
        return _same_array(a, b)
    return type(a) is type(b) and a == b


def _netcdf_contents(path):
    """Dimensions (sizes), variables (dtype, dims, attributes, values) and global attributes
    as netCDF4 sees them (no decoding)."""
    import netCDF4

    with netCDF4.Dataset(path) as ds:
        ds.set_auto_maskandscale(False)
        dims = {k: len(d) for k, d in ds.dimensions.items()}
        var = {k: (v.dtype, v.dimensions, {a: v.getncattr(a) for a in v.ncattrs()}, v[:]) for k, v in ds.variables.items()}
        attrs = {a: ds.getncattr(a) for a in ds.ncattrs()}
    return dims, var, attrs


def _assert_same_file(a, b, *, skip_attrs=()):
    da, va, ga = _netcdf_contents(a)
    db, vb, gb = _netcdf_contents(b)
    assert da == db
    assert list(va) == list(vb)
    for k in va:
        (ta, dma, aa, xa), (tb, dmb, ab, xb) = va[k], vb[k]
        assert ta == tb and dma == dmb, k
        assert list(aa) == list(ab) and all(_same_attr(aa[n], ab[n]) for n in aa), (k, aa, ab)
        assert _same_array(xa, xb), k
    assert list(ga) == list(gb)
    for n in ga:
        if n not in skip_attrs:
            assert _same_attr(ga[n], gb[n]), n


# -- the file -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["helix_default", "current_observer", "ideal", "diverged"])
@pytest.mark.parametrize("samples", [1, 7, 250, 10**9])
def test_a_run_written_in_pieces_is_the_file_save_result_writes(runs, tmp_path, name, samples):
    res = runs[name]
    saved = save_result(res, tmp_path / "saved.nc")
    streamed = write_pieces(res.pieces(samples), tmp_path / "streamed.nc", expected_samples=len(res.t))
    _assert_same_file(saved, streamed)
    # and the same without the length known in advance (other chunking, same contents)
    _assert_same_file(saved, write_pieces(res.pieces(samples), tmp_path / "unknown.nc"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["saved.nc", "streamed.nc", "unknown.nc"]


@pytest.mark.parametrize("name", ["helix_default", "ideal"])
def test_the_file_has_what_the_xarray_writer_wrote(runs, tmp_path, name):
    """Two writers agreeing: the netCDF4 writer against xarray's to_netcdf of the same
    Dataset (what save_result wrote before): identical to xarray, and variable for variable
    the same types, attributes (_FillValue NaN included) and values to netCDF4."""
    import xarray as xr

    res = runs[name]
    ours = save_result(res, tmp_path / "ours.nc")
    ds = result_to_dataset(res)
    ds.attrs.pop("run_scenario_toml", None)
    ds.to_netcdf(tmp_path / "xr.nc", engine="netcdf4", format="NETCDF4")
    with xr.open_dataset(ours) as a, xr.open_dataset(tmp_path / "xr.nc") as b:
        xr.testing.assert_identical(a.load(), b.load())
    da, va, ga = _netcdf_contents(ours)
    db, vb, gb = _netcdf_contents(tmp_path / "xr.nc")
    assert da == db and set(va) == set(vb) and list(ga) == list(gb)
    for k in va:
        assert va[k][0] == vb[k][0] and va[k][1] == vb[k][1], k
        assert set(va[k][2]) == set(vb[k][2]) and all(_same_attr(va[k][2][n], vb[k][2][n]) for n in va[k][2]), k
        assert _same_array(va[k][3], vb[k][3]), k


def test_read_result_and_xarray_read_a_streamed_file_like_a_saved_one(runs, tmp_path):
    import xarray as xr

    res = runs["current_observer"]
    saved = res.save(tmp_path / "saved.nc")
    streamed = write_pieces(res.pieces(33), tmp_path / "streamed.nc")
    a, b = read_result(saved), read_result(streamed)
    assert a.keys() == b.keys()
    assert _same_array(a["t"], b["t"]) and a["metadata"] == b["metadata"] == res.metadata
    assert all(_same_array(a["arrays"][k], b["arrays"][k]) for k in a["arrays"])
    assert all(_same_array(a["arrays"][k], res.arrays[k]) for k in res.arrays)
    with xr.open_dataset(saved) as x, xr.open_dataset(streamed) as y:
        xr.testing.assert_identical(x.load(), y.load())
    back = SimulationResult.load(streamed)
    assert back.summary() == res.summary() and back.info == res.info


def test_compression_is_lossless_and_smaller(runs, tmp_path):
    res = runs["helix_default"]
    plain = res.save(tmp_path / "plain.nc")
    small = write_pieces(res.pieces(100), tmp_path / "small.nc", compress=True)
    _assert_same_file(plain, small)
    assert small.stat().st_size < 0.8 * plain.stat().st_size
    import netCDF4

    with netCDF4.Dataset(small) as ds:
        assert ds["p_n"].filters()["zlib"] and ds["p_n"].filters()["shuffle"]
    with pytest.raises(ResultFileError, match=r"compress: expected False, True or a zlib level 0-9, got 11"):
        ResultWriter(tmp_path / "x.nc", compress=11)


def test_partial_reads_for_figures(runs, tmp_path):
    """variables= reads only those (the others NaN); max_points= reads every k-th sample and
    the last, the samples thinned() draws from a result in memory."""
    from auvtrack.plotting.figures import FIGURE_VARIABLES, thinned

    res = runs["helix_default"]
    path = res.save(tmp_path / "r.nc")
    n = len(res.t)
    for max_points in (10, 77, 600, n - 1, n, 10 * n):
        step, last = thin_indices(n, max_points)
        idx = np.r_[np.arange(0, n, step), [n - 1] if last else []].astype(int)
        assert idx[-1] == n - 1 and len(idx) <= max_points + 1 and np.all(np.diff(idx) > 0)
        part = SimulationResult.load(path, variables=FIGURE_VARIABLES, max_points=max_points)
        assert _same_array(part.t, res.t[idx])
        for k in res.arrays:
            if k in FIGURE_VARIABLES:
                assert _same_array(part.arrays[k], res.arrays[k][idx]), k
            else:
                assert np.isnan(part.arrays[k]).all(), k
        mem = thinned(res, max_points)
        assert _same_array(mem.t, part.t)
    with pytest.raises(ResultFileError, match=r"variables: \['nope'\] are not result variables"):
        read_result(path, variables=["p_n", "nope"])


# -- pieces and summaries -----------------------------------------------------------------------

def _same_summary(a, b):
    import dataclasses

    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        same = (x == y) or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))
        assert same, (f.name, x, y)


@pytest.mark.parametrize("name", ["helix_default", "current_observer", "ideal", "diverged"])
@pytest.mark.parametrize("samples", [1, 2, 3, 64, 599, 4096, 10**9])
def test_the_summary_of_the_pieces_is_the_summary_of_the_run(runs, name, samples):
    res = runs[name]
    acc = SummaryAccumulator()
    for piece in res.pieces(samples):
        acc.add(piece)
    _same_summary(acc.summary(), res.summary())
    assert acc.n == len(res.t) and acc.status == res.status and acc.metadata() == res.metadata
    whole = SimulationResult.concatenate(res.pieces(samples))
    assert all(_same_array(whole.arrays[k], res.arrays[k]) for k in res.arrays) and _same_array(whole.t, res.t)
    assert whole.metadata == res.metadata and whole.info == res.info and whole.status == res.status


def test_summary_closed_forms_across_piece_boundaries(runs):
    """Settling time, RMS, peaks and the largest V increase of a crafted run, against
    their definitions, with the last sample outside the tolerances at the end of a piece,
    inside a piece and at the very end."""
    base = runs["ideal"]
    n = len(base.t)
    rng = np.random.default_rng(7)
    for last_out in (0, 49, 50, 99, n - 2, n - 1):
        x = np.zeros((n, 3))
        x[: last_out + 1, 0] = rng.uniform(0.06, 2.0, last_out + 1)  # outside the 5 cm tolerance
        V = rng.uniform(0.0, 1.0, n)
        res = base.replace(x=x, V=V, Q=np.tile(np.eye(3), (n, 1, 1)), attitude_error=np.zeros(n))
        expect = None if last_out == n - 1 else float(base.t[last_out + 1])
        pe = np.abs(x[:, 0])
        for samples in (1, 50, 51, n):
            acc = SummaryAccumulator()
            for piece in res.pieces(samples):
                acc.add(piece)
            s = acc.summary()
            assert s.settling_time == expect, (last_out, samples)
            assert s.rms_position_error == pytest.approx(math.sqrt(np.mean(pe**2)), rel=1e-14)
            assert s.peak_position_error == pe.max() and s.final_position_error == pe[-1]
            assert s.max_V_increase == max(np.diff(V).max(), 0.0) and s.V_initial == V[0] and s.V_final == V[-1]


def test_block_sum_does_not_depend_on_the_cut(rng):
    a = rng.standard_normal(3 * _BlockSum.BLOCK + 123) ** 2
    ref = _BlockSum()
    ref.add(a)
    for cuts in ([], [1], [4095, 4096, 4097], sorted(rng.integers(0, len(a), 40))):
        s = _BlockSum()
        for part in np.split(a, cuts):
            s.add(part)
        assert s.value() == ref.value()
    assert ref.value() == pytest.approx(math.fsum(a), rel=1e-13)


def test_slices_are_read_only_views_and_concatenate_checks_the_pieces(runs):
    res = runs["helix_default"]
    piece = res[10:20]
    assert len(piece.t) == 10 and np.shares_memory(piece.p_n, res.p_n) and not piece.p_n.flags.writeable
    assert piece.metadata == res.metadata and piece.thrusters["names"] == res.thrusters["names"]
    assert _same_array(res[np.array([0, 5, 9])].x, res.x[[0, 5, 9]])
    with pytest.raises(ValueError, match=r"piece 1: expected its first time after"):
        SimulationResult.concatenate([res[10:20], res[15:30]])
    with pytest.raises(ValueError, match=r"piece 1: expected the thrusters of piece 0"):
        SimulationResult.concatenate([res[:5], runs["ideal"][5:10]])
    with pytest.raises(ValueError, match="pieces: samples: expected an integer >= 1"):
        next(res.pieces(0))


def test_streamed_pieces_report_their_own_wall_times(runs):
    """Pieces as auvtrack.kernels streams them (metadata 'piece', 'first_record', 'final'
    and each piece's own wall times): the run's metadata drops the piece keys and sums
    the wall times; the info carries the sum."""
    res = runs["current_observer"]
    pieces = []
    for i, p in enumerate(res.pieces(100)):
        meta = dict(p.metadata, piece=i, first_record=100 * i, final=False, wall_time_s=0.5, run_wall_time_s=0.25)
        pieces.append(p.replace(metadata=meta, status="running"))
    pieces[-1] = pieces[-1].replace(metadata=dict(pieces[-1].metadata, final=True), status=res.status)
    whole = SimulationResult.concatenate(pieces)
    expect = dict(res.metadata, wall_time_s=0.5 * len(pieces), run_wall_time_s=0.25 * len(pieces))
    assert whole.metadata == expect and whole.info.wall_time_s == 0.5 * len(pieces)
    acc = SummaryAccumulator()
    for p in pieces:
        acc.add(p)
    assert acc.metadata() == expect and acc.info == whole.info and acc.status == "completed"


# -- the writer's failures ---------------------------------------------------------------------

def test_a_bad_piece_aborts_the_write_and_leaves_the_old_file(runs, tmp_path):
    res, other = runs["helix_default"], runs["ideal"]
    target = tmp_path / "r.nc"
    target.write_bytes(b"old result")
    with pytest.raises(ResultFileError, match=r"piece 1: expected the thrusters"):
        write_pieces([res[:10], other[10:20]], target)
    with pytest.raises(ResultFileError, match=r"piece 1: expected its first time after the previous piece's last"):
        write_pieces([res[:10], res[5:20]], target)

    def failing():
        yield res[:10]
        raise RuntimeError("the run broke")

    with pytest.raises(RuntimeError, match="the run broke"):
        write_pieces(failing(), target)
    with pytest.raises(ResultFileError, match="nothing to write"):
        write_pieces([], target)
    assert target.read_bytes() == b"old result"
    assert [p.name for p in tmp_path.iterdir()] == ["r.nc"]
    with pytest.raises(ResultFileError, match="folder"):
        ResultWriter(tmp_path / "no" / "r.nc")


_SLOW_STREAM = """
import sys, time
sys.path.insert(0, {src!r})
from auvtrack.cli import main
from auvtrack.io import write_pieces
from auvtrack.io.atomic import Terminated, raise_terminated
from auvtrack.sim.result import SimulationResult
import signal
signal.signal(signal.SIGTERM, raise_terminated)
res = SimulationResult.load({source!r})

def slow():
    for p in res.pieces(100):   # 7 pieces
        yield p
        time.sleep(0.3)   # the run goes on between pieces
    print("all pieces written", flush=True)   # then the close: AUVTRACK_TEST_WRITE_DELAY before the rename

try:
    write_pieces(slow(), {target!r})
except KeyboardInterrupt:
    sys.exit(130)
except Terminated:
    sys.exit(143)
"""


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize("when", ["between pieces", "at the rename"])
def test_a_signal_during_a_streamed_write_leaves_the_old_file_and_no_temporary(runs, tmp_path, sig, code, when):
    source = runs["helix_default"].save(tmp_path / "source.nc")
    out = tmp_path / "out"
    out.mkdir()
    target = out / "r.nc"
    target.write_bytes(b"old result")
    env = dict(os.environ, PYTHONPATH=SRC)
    if when == "at the rename":  # the hook sleeps after the file is closed, before the rename
        env["AUVTRACK_TEST_WRITE_DELAY"] = "3"
    proc = subprocess.Popen([sys.executable, "-c", _SLOW_STREAM.format(src=SRC, source=str(source), target=str(target))],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list(out.glob(".r.nc.*.part")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the write never started"
        time.sleep(0.02)
    # between pieces: the temporary file exists from the first piece on (7 pieces x 0.3 s);
    # at the rename: after the last piece the close sleeps 3 s before renaming
    if when == "at the rename":
        assert proc.stdout.readline() == "all pieces written\n"
    time.sleep(0.5)
    assert proc.poll() is None
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == code, err
    assert target.read_bytes() == b"old result"
    assert [p.name for p in out.iterdir()] == ["r.nc"]


# -- memory -------------------------------------------------------------------------------------

def _long_run(template: SimulationResult, n_pieces: int):
    """``n_pieces`` consecutive pieces, each a copy of ``template`` shifted in time."""
    span = float(template.t[-1] - template.t[0]) + float(template.t[1] - template.t[0])
    for i in range(n_pieces):
        arrays = {k: np.array(v) for k, v in template.arrays.items()}
        yield SimulationResult(template.t + i * span, arrays, thrusters=template.thrusters, status=template.status,
                               metadata=template.metadata)


def test_streaming_memory_does_not_grow_with_the_run(runs, tmp_path):
    """Peak Python/numpy memory (tracemalloc) of writing and summarising a run of 10 and of
    100 pieces: the same, about two pieces, not the run (which is 10 x larger)."""
    from auvtrack.cli import stream_run

    template = runs["helix_default"][:500]
    piece_bytes = sum(a.nbytes for a in template.arrays.values())
    peaks = {}
    for n_pieces in (10, 100):
        tracemalloc.start()
        run = stream_run(_long_run(template, n_pieces), tmp_path / f"long{n_pieces}.nc")
        peaks[n_pieces] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert run.n_samples == 500 * n_pieces
    assert peaks[100] < 1.5 * peaks[10], peaks
    assert peaks[100] < 6 * piece_bytes, (peaks, piece_bytes)  # the whole run is 100 pieces
    back = SimulationResult.load(tmp_path / "long100.nc", variables=["p_n"])
    assert len(back.t) == 50_000 and _same_array(back.p_n[-500:], template.p_n)


# -- the command --------------------------------------------------------------------------------

def test_auvtrack_run_streams_and_its_figure_reads_the_file(tmp_path, capsys, monkeypatch):
    """The run command's consumer takes any iterator of pieces: pieces of a whole run give
    the same file and report as the whole run (the wiring of a streaming engine)."""
    from auvtrack import cli

    sc = tmp_path / "t.toml"
    sc.write_text(station_keeping_text(1.0))
    assert cli.main(["run", str(sc), "-q", "-o", str(tmp_path / "."), "--engine", "reference"]) == 0
    whole_out = capsys.readouterr().out
    whole = SimulationResult.load(tmp_path / "t.nc")
    (tmp_path / "t.nc").rename(tmp_path / "whole.nc")
    real = cli._run_pieces

    def in_pieces(*a, **k):
        (res,) = list(real(*a, **k))
        return res.pieces(7)

    monkeypatch.setattr(cli, "_run_pieces", in_pieces)
    loaded = []
    monkeypatch.setenv("AUVTRACK_FIGURE_PROCESS", "0")  # the figure's read is watched in this process
    real_load = SimulationResult.load.__func__
    monkeypatch.setattr(SimulationResult, "load", classmethod(lambda cls, p, **k: loaded.append(k) or
                                                              real_load(cls, p, **k)))
    assert cli.main(["run", str(sc), "-q", "-o", str(tmp_path), "--engine", "reference"]) == 0
    out = capsys.readouterr().out
    strip = lambda s: [ln for ln in s.splitlines() if not ln.startswith(("run ", "path "))]  # noqa: E731
    assert strip(out) == strip(whole_out)
    _assert_same_file(tmp_path / "t.nc", tmp_path / "whole.nc",
                      skip_attrs=("metadata_json", "run_wall_time_s", "run_run_wall_time_s"))
    assert _same_array(SimulationResult.load(tmp_path / "t.nc").p_n, whole.p_n)
    from auvtrack.plotting.figures import FIGURE_VARIABLES, MAX_POINTS

    assert loaded[0] == {"variables": FIGURE_VARIABLES, "max_points": MAX_POINTS}  # the figure's read
