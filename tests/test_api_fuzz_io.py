"""Regressions of the library-API fuzz run (io, plotting, studies, report): bad paths,
flags and objects give auvtrack errors naming the argument, the writer leaves no
temporary file on any error, and what ``save_result`` writes ``read_result`` reads back
(a result with no samples and a message with NUL are refused at the save)."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from auvtrack.errors import ConfigError, InputFileError, ResultFileError
from auvtrack.geometry import euler_zyx_to_matrix
from auvtrack.io import ResultWriter, read_result, save_result, thin_indices, write_pieces
from auvtrack.sim import SimulationResult


def _result(n=21):
    t = np.linspace(0.0, 2.0, n)
    p = np.stack([t, 0.1 * t, 0.2 * t], axis=1)
    R = np.stack([euler_zyx_to_matrix([0.0, 0.0, 0.3 * s]) for s in t])
    return SimulationResult(t, {"p_n": p, "R_nb": R, "ref_p_n": p + 0.3, "ref_R_nr": R, "x": -0.3 + 0 * p,
                                "Q": np.broadcast_to(np.eye(3), (n, 3, 3))}, metadata={"vehicle": "synthetic"})


def _leftovers(folder):
    return sorted(x for x in os.listdir(folder) if x.endswith(".part") or x.endswith(".probe"))


# -- as_path: the one check of a path argument ----------------------------------------------

@pytest.mark.parametrize("value", [b"/tmp/x.nc", None, 1, 2.5, float("nan"), ["a"]])
def test_as_path_refuses_what_is_not_a_path(value):
    from auvtrack.io.files import as_path

    with pytest.raises(ResultFileError, match=r"^results file: expected a file path \(a str or os.PathLike\), got"):
        as_path("results file", value)
    with pytest.raises(InputFileError, match=r"^store: expected a folder path"):
        as_path("store", value, error=InputFileError, kind="folder")


def test_as_path_refuses_empty_and_undecodable_names(tmp_path):
    from auvtrack.io.files import as_path

    with pytest.raises(ResultFileError, match="results file: expected a file path, got an empty string"):
        as_path("results file", "")
    with pytest.raises(ResultFileError, match="in UTF-8"):
        as_path("results file", os.fsdecode(b"\xff.nc"))
    assert as_path("results file", tmp_path / "a.nc") == tmp_path / "a.nc"


# -- the writer: paths, close arguments, no temporary file left ------------------------------

@pytest.mark.parametrize("value", [b"/tmp/x.nc", None, 3])
def test_writer_and_write_pieces_refuse_non_paths(value):
    with pytest.raises(ResultFileError, match="results file: expected a file path"):
        ResultWriter(value)
    with pytest.raises(ResultFileError, match="results file: expected a file path"):
        write_pieces([_result()], value)


def test_empty_output_path_is_named_as_empty_not_as_the_current_folder():
    for call in (lambda: ResultWriter(""), lambda: write_pieces([_result()], "")):
        with pytest.raises(ResultFileError, match="expected a file path, got an empty string"):
            call()


@pytest.mark.parametrize("kwargs, match", [
    (dict(metadata="1"), r"metadata: expected a mapping"),
    (dict(metadata=[("a", 1)]), r"metadata: expected a mapping"),
    (dict(metadata={(1, 2): "tuple key"}), r"metadata: expected a mapping JSON can store"),
    (dict(status="bogus"), r"status: expected one of \('completed', 'diverged', 'running'\), got 'bogus'"),
    (dict(status=1), r"status: expected one of"),
    (dict(message=object()), r"message: expected a string"),
    (dict(message="a\x00b"), r"message: expected text without NUL"),
])
def test_close_refuses_bad_arguments_and_removes_the_temporary_file(tmp_path, kwargs, match):
    target = tmp_path / "r.nc"
    w = ResultWriter(target)
    w.append(_result())
    assert _leftovers(tmp_path)  # the hidden .r.nc.XXXX.part exists while writing
    with pytest.raises(ConfigError, match=match):
        w.close(**kwargs)
    assert os.listdir(tmp_path) == []  # neither the target nor the temporary file
    assert w.closed


def test_close_with_good_arguments_round_trips(tmp_path):
    w = ResultWriter(tmp_path / "r.nc")
    w.append(_result())
    w.close(status="diverged", message="stopped", metadata={"vehicle": "v", "k": 2})
    back = read_result(tmp_path / "r.nc")
    assert back["status"] == "diverged" and back["message"] == "stopped"
    assert back["metadata"]["k"] == 2


def test_write_pieces_refuses_non_callable_hooks(tmp_path):
    for name in ("observe", "metadata"):
        with pytest.raises(ConfigError, match=rf"write_pieces: {name}: expected a callable {name}\(piece\) or None, got 'x'"):
            write_pieces([_result()], tmp_path / "r.nc", **{name: "x"})
    assert os.listdir(tmp_path) == []


# -- round trip: what is saved can be read --------------------------------------------------

def test_a_result_without_samples_is_refused_at_the_save(tmp_path):
    empty = SimulationResult(np.zeros(0), {}, status="diverged", message="before the first sample")
    with pytest.raises(ResultFileError, match="has no samples"):
        save_result(empty, tmp_path / "e.nc")
    assert os.listdir(tmp_path) == []  # no unreadable file, no temporary file


def test_a_message_with_nul_is_refused_not_altered(tmp_path):
    res = _result().replace(message="before\x00after")
    with pytest.raises(ConfigError, match="message: expected text without NUL"):
        save_result(res, tmp_path / "m.nc")
    assert os.listdir(tmp_path) == []
    ok = _result().replace(message="before after \u00e9")
    save_result(ok, tmp_path / "ok.nc")
    assert read_result(tmp_path / "ok.nc")["message"] == ok.message  # every other text is kept exactly


def test_result_to_dataset_and_thin_indices_check_arguments():
    from auvtrack.io import result_to_dataset

    with pytest.raises(ConfigError, match="result: expected a SimulationResult, got None"):
        result_to_dataset(None)
    for n in (-1, float("nan"), "3", True, 2.0):
        with pytest.raises(ConfigError, match="^n: expected an integer >= 0"):
            thin_indices(n, 10)
    # the decimation itself: ceil(n / max_points) and the last sample when the step misses it
    assert thin_indices(25, 10) == (3, False) and thin_indices(26, 10) == (3, True)
    assert thin_indices(5, 10) == (1, False)


# -- figures: paths, first arguments, titles, counts ----------------------------------------

@pytest.fixture()
def plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    yield plt
    plt.close("all")


def test_save_figure_checks_the_path_as_the_cli_does(tmp_path, plt):
    from auvtrack.plotting import save_figure

    (tmp_path / "sub").mkdir()
    os.mkfifo(tmp_path / "fifo.png")
    for value in (b"/tmp/x.png", None, 1):
        with pytest.raises(ResultFileError, match="figure: expected a file path"):
            save_figure(plt.figure(), value)
    with pytest.raises(ConfigError, match=r"figure .*'1'.*expected a file name ending in one of .*got no suffix"):
        save_figure(plt.figure(), "1")
    with pytest.raises(ConfigError, match="figure: expected a file path, got an empty string"):
        save_figure(plt.figure(), "")
    with pytest.raises(ResultFileError, match="is not a regular file"):
        save_figure(plt.figure(), tmp_path / "fifo.png")
    os.mkdir(tmp_path / "dir.png")
    with pytest.raises(ResultFileError, match="is a directory"):
        save_figure(plt.figure(), tmp_path / "dir.png")
    with pytest.raises(ConfigError, match="fig: expected a matplotlib Figure, got None"):
        save_figure(None, tmp_path / "f.png")
    assert sorted(os.listdir(tmp_path)) == ["dir.png", "fifo.png", "sub"]
    assert save_figure(plt.figure(), tmp_path / "f.png") == tmp_path / "f.png"
    assert (tmp_path / "f.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figure_functions_check_their_first_argument_and_options(tmp_path):
    from auvtrack.plotting import (animate, comparison_figure, disturbance_figure, overlay_figure, path_3d_figure,
                                   tracking_figure)

    res = _result()
    cases = [
        (lambda: tracking_figure(None), "result: expected a SimulationResult, got None"),
        (lambda: disturbance_figure("x"), "result: expected a SimulationResult"),
        (lambda: path_3d_figure({"a": res}), "result: expected a SimulationResult"),
        (lambda: tracking_figure(res, title=np.ones(2)), "title: expected a string or None"),
        (lambda: path_3d_figure(res, n_frames=None), "n_frames: expected an integer >= 1, got None"),
        (lambda: path_3d_figure(res, title=3), "title: expected a string or None"),
        (lambda: comparison_figure(["a"]), "results: expected a mapping of labels to SimulationResult"),
        (lambda: comparison_figure({"a": None}), r"results\['a'\]: expected a SimulationResult"),
        (lambda: overlay_figure({"a": 1}), r"results\['a'\]: expected a SimulationResult"),
        (lambda: overlay_figure(None), "results: expected a mapping"),
        (lambda: animate(None, tmp_path / "a.gif"), "result: expected a SimulationResult"),
        (lambda: animate(res, tmp_path / "a.gif", fps=None), "fps: expected an integer >= 1, got None"),
        (lambda: animate(res, tmp_path / "a.gif", fps=2.5), "fps: expected an integer >= 1"),
        (lambda: animate(res, tmp_path / "a.gif", progress="1"), "progress: expected true or false, got '1'"),
        (lambda: animate(res, tmp_path / "a.gif", title=1.0), "title: expected a string or None"),
    ]
    for call, match in cases:
        with pytest.raises(ConfigError, match=match):
            call()
    for value in (b"/tmp/a.gif", None, 7):
        with pytest.raises(ResultFileError, match="animation: expected a file path"):
            animate(res, value, progress=False)
    assert os.listdir(tmp_path) == []


# -- report folder --------------------------------------------------------------------------

def test_check_output_folder_refuses_non_paths_and_undecodable_names(tmp_path):
    from auvtrack.report import check_output_folder

    for value in (b"/tmp/rep", None, 1):
        with pytest.raises(ResultFileError, match=r"^out: expected a folder path \(a str or os.PathLike\)"):
            check_output_folder(value)
    with pytest.raises(ResultFileError, match="in UTF-8"):
        check_output_folder(os.fsdecode(bytes(tmp_path / "rep")) + os.fsdecode(b"\xff"))
    with pytest.raises(ConfigError, match="^--out: expected a folder path, got an empty string"):
        check_output_folder("", "--out")  # the CLI's name for the argument
    assert check_output_folder(tmp_path / "rep") == tmp_path / "rep"


# -- studies --------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def study():
    from auvtrack.studies import bundled_studies, load_study

    return load_study(bundled_studies()[0]).with_overrides(runs=2, chunk_size=2)


def _fake_ds():
    import xarray as xr

    return xr.Dataset({"done": ("run", np.array([1], dtype=np.int8))})


def test_study_figure_checks_the_path_and_writes_only_what_it_returns(tmp_path, study):
    from auvtrack.studies import figure

    (tmp_path / "sub").mkdir()
    os.mkfifo(tmp_path / "fifo")
    ds = _fake_ds()
    for bad in (tmp_path / "sub", tmp_path / "fifo", tmp_path / "noext"):
        with pytest.raises(ConfigError, match=r"figure .*expected a file name ending in one of .*got no suffix"):
            figure(ds, bad)
    with pytest.raises(ConfigError, match="figure: expected a file path, got an empty string"):
        figure(ds, "")
    os.mkdir(tmp_path / "dir.png")
    with pytest.raises(ResultFileError, match="is a directory"):
        figure(ds, tmp_path / "dir.png")
    with pytest.raises(ResultFileError, match="folder .* does not exist"):
        figure(ds, tmp_path / "missing" / "f.png")
    for value in (b"/tmp/f.png", None, 1):
        with pytest.raises(ResultFileError, match="figure: expected a file path"):
            figure(ds, value)
    with pytest.raises(ConfigError, match="ds: expected a study dataset"):
        figure(None, tmp_path / "f.png")
    with pytest.raises(ConfigError, match="title: expected a string or None"):
        figure(ds, tmp_path / "f.png", title=1)
    assert sorted(os.listdir(tmp_path)) == ["dir.png", "fifo", "sub"]  # nothing written beside them


def test_summarize_and_report_check_their_arguments():
    from auvtrack.studies import report, summarize

    ds = _fake_ds()
    for value, match in ((-1, "slowest: expected an integer >= 0, got -1"), (None, "slowest: expected an integer"),
                         (1.5, "slowest: expected an integer"), (True, "slowest: expected an integer")):
        with pytest.raises(ConfigError, match=match):
            summarize(ds, slowest=value)
    with pytest.raises(ConfigError, match="saddles: expected a study dataset"):
        summarize(ds, saddles="1")
    with pytest.raises(ConfigError, match="ds: expected a study dataset"):
        summarize(None)
    with pytest.raises(ConfigError, match="summary: expected the dict summarize"):
        report("x")


def test_open_results_checks_path_group_and_flag(tmp_path):
    from auvtrack.studies import open_results

    for value in (b"/tmp/s.zarr", None, 1):
        with pytest.raises(InputFileError, match="store: expected a folder path"):
            open_results(value)
    with pytest.raises(ConfigError, match="completed_only: expected true or false, got '1'"):
        open_results(tmp_path, completed_only="1")
    with pytest.raises(ConfigError, match=r"group: expected None or one of \('saddles',\), got 'nope'"):
        open_results(tmp_path, group="nope")
    (tmp_path / ".zattrs").write_text("{}")
    with pytest.raises(ResultFileError, match="has no 'saddles' group"):
        open_results(tmp_path, group="saddles")


def test_run_chunk_and_run_study_check_flags_before_work(tmp_path, study):
    from auvtrack.studies import run_chunk, run_study

    cases = [
        (lambda: run_chunk(study, 0, 2, engine="warp-drive"), ConfigError, "engine: expected 'auto', 'compiled'"),
        (lambda: run_chunk(study, 0, 2, threads="1"), ConfigError, "threads: expected an integer >= 1, got '1'"),
        (lambda: run_chunk(study, 0, 2, threads=0), ConfigError, "threads: expected an integer >= 1, got 0"),
        (lambda: run_chunk(None, 0, 2), ConfigError, "study: expected a Study"),
        (lambda: run_study(study, tmp_path, progress=object()), ConfigError, "progress: expected true or false"),
        (lambda: run_study(study, tmp_path, max_chunks="1"), ConfigError, "max_chunks: expected an integer >= 0"),
        (lambda: run_study(study, tmp_path, engine=["auto"]), ConfigError, "engine: expected"),
        (lambda: run_study(study, None), ResultFileError, r"out: expected a folder path \(a str or os.PathLike\)"),
        (lambda: run_study(study, b"/tmp"), ResultFileError, "out: expected a folder path"),
        (lambda: run_study(study, ""), ResultFileError, "out: expected a folder path, got an empty string"),
        (lambda: run_study(study, tmp_path, store=b"/tmp/s.zarr"), ResultFileError, "store: expected a folder path"),
        (lambda: run_study(study, tmp_path / "missing"), ResultFileError, r"^out: folder .*missing' does not exist"),
        (lambda: run_study(None, tmp_path), ConfigError, "study: expected a Study"),
    ]
    for call, error, match in cases:
        with pytest.raises(error, match=match):
            call()
    assert os.listdir(tmp_path) == []  # no store created


def test_study_flags_and_folder(study):
    from auvtrack.studies import parse_study

    with pytest.raises(ConfigError, match="include_chunking: expected true or false, got 'no'"):
        study.fingerprint(include_chunking="no")
    assert study.fingerprint(True) == study.fingerprint() != study.fingerprint(False)
    # the chunk size is the only difference between the two fingerprints
    assert study.with_overrides(chunk_size=1).fingerprint(False) == study.fingerprint(False)
    assert study.with_overrides(chunk_size=1).fingerprint(True) != study.fingerprint(True)
    for value in (math.nan, None, b"."):
        with pytest.raises(InputFileError, match="folder: expected a folder path"):
            parse_study(study.text, folder=value)

