"""What happens when things go wrong (docs/failures.md): signals during a write, file
modes, unreadable inputs, unwritable outputs, non-finite results, loose types, sizes."""

import dataclasses
import json
import re
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from auvtrack.cli import EXIT_CONFIG, EXIT_DIVERGED, EXIT_IO, EXIT_OK, main
from auvtrack.errors import ConfigError, InputFileError, ParameterError, ResultFileError
from auvtrack.sim.result import SimulationResult
from auvtrack.sim.scenario import build_run, load_scenario, parse_scenario, run_scenario

import auvtrack

SRC = str(Path(auvtrack.__file__).resolve().parents[1])  # the package under test, also in subprocesses

from scenario_text import station_keeping_text  # noqa: E402  (tests/scenario_text.py)

BASE = station_keeping_text(0.2)

# a force of 1e100 N pushes the state out of the finite range within a step (positions of
# 1e155 m, the old way to diverge, are now refused: beyond scenario.POSITION_LIMIT). The
# scenario refuses this force too (its terminal speed against the step: session 8), so the
# runs below that must diverge skip that one check (UNCHECKED_RUN) to reach the loop's own
# divergence handling; tests/test_fuzz_regressions_s8.py shows the refusal.
DIVERGING = BASE + '[[disturbance]]\ntype = "constant"\nforce = [1e100, 0.0, 0.0]\n'
UNCHECKED_RUN = ("import sys, auvtrack.sim.scenario as s; s._check_disturbance_speeds = lambda *a: None; "
                 "from auvtrack.cli import console_main; console_main(sys.argv[1:])")


def _env(**extra):
    env = dict(os.environ, PYTHONPATH=SRC, MPLBACKEND="Agg")
    env.update(extra)
    return env


def _temp_files(folder: Path) -> list[Path]:
    return [p for p in folder.iterdir() if p.name.startswith(".")]


@pytest.fixture(scope="module")
def result():
    return run_scenario(parse_scenario(BASE, "t.toml"))


# -- 1, 2: signals during the write -------------------------------------------------

def _signal_during_a_write(tmp_path, sig, pattern: str, options: list[str], **env) -> tuple[Path, int, str]:
    """``auvtrack run`` of BASE into ``tmp_path/out`` with ``options``, the signal ``sig``
    sent to it 0.2 s after a temporary file matching ``pattern`` appears (the hook
    ``AUVTRACK_TEST_WRITE_DELAY`` in ``env`` holds each atomic write open); returns the
    output folder, the exit code and stderr, failing on a hang."""
    sc = tmp_path / "t.toml"
    sc.write_text(BASE)
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    proc = subprocess.Popen([sys.executable, "-m", "auvtrack", "run", str(sc), "-q", "-o", str(out), *options],
                            env=_env(**env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(out.glob(pattern)):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, f"the write of {pattern} never started"
        time.sleep(0.02)
    time.sleep(0.2)  # inside the write
    proc.send_signal(sig)  # to the process only, as kill(1) does
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:  # the hang of the issue
        proc.kill()
        pytest.fail("the process hung after the signal")
    assert "Traceback" not in err
    return out, proc.returncode, err


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_during_the_write_is_deferred_and_leaves_the_old_file(tmp_path, sig, code):
    (tmp_path / "out").mkdir()
    old = tmp_path / "out" / "t.nc"
    old.write_bytes(b"old result")
    # the hook sleeps after the temporary file is written and before the rename (docs/failures.md)
    out, rc, err = _signal_during_a_write(tmp_path, sig, ".t.nc.*.part", ["--no-figure"],
                                          AUVTRACK_TEST_WRITE_DELAY="3")
    assert rc == code, err
    assert old.read_bytes() == b"old result"  # the old result is intact
    assert not _temp_files(out)


def test_sigterm_outside_the_write_exits_143(tmp_path):
    sc = tmp_path / "t.toml"
    sc.write_text(BASE.replace("duration = 0.2", "duration = 600.0"))
    # the numpy loop (a 600 s run takes well over 4 s there; the compiled one would be done)
    proc = subprocess.Popen([sys.executable, "-m", "auvtrack", "run", str(sc), "-q", "-o", str(tmp_path),
                             "--engine", "reference"],
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    assert "Traceback" not in err and "terminated" in err
    assert not list(tmp_path.glob("*.nc")) and not _temp_files(tmp_path)


# -- the figure process of auvtrack run (plotting/worker.py) ---------------------------------

def test_figure_process_draws_in_a_child_and_hands_back_its_error(tmp_path):
    from auvtrack.plotting.worker import FigureProcess

    def draw(results, figure, title):
        if title == "fail":
            raise ResultFileError(f"figure {str(figure)!r}: cannot be written (test)")
        figure.write_text(f"{os.getpid()} {results.name} {title}")
        return [figure]

    fp = FigureProcess.start(draw, allow_threads=True)  # (dask tests in this worker may leave threads)
    assert fp is not None
    pid = fp._pid
    try:
        assert fp.draw(tmp_path / "r.nc", tmp_path / "f.txt", "t") == [tmp_path / "f.txt"]
    finally:
        fp.close()
    child, name, title = (tmp_path / "f.txt").read_text().split()
    assert int(child) == pid != os.getpid() and (name, title) == ("r.nc", "t")
    with pytest.raises(ChildProcessError):  # reaped
        os.waitpid(pid, os.WNOHANG)
    fp = FigureProcess.start(draw, allow_threads=True)
    try:
        with pytest.raises(ResultFileError, match="cannot be written"):  # the same exception: the same exit code
            fp.draw(tmp_path / "r.nc", tmp_path / "g.txt", "fail")
    finally:
        fp.close()
    fp = FigureProcess.start(draw, allow_threads=True)  # never asked (the run failed): closing ends the child
    pid = fp._pid
    fp.close()
    with pytest.raises(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)
    fp = FigureProcess.start(draw, allow_threads=True)  # a child killed (OOM, kill -9): no answer, None
    os.kill(fp._pid, signal.SIGKILL)
    time.sleep(0.2)
    try:
        assert fp.draw(tmp_path / "r.nc", tmp_path / "h.txt", "t") is None  # auvtrack run then draws itself
    finally:
        fp.close()
    assert not (tmp_path / "h.txt").exists()


def test_figure_process_is_off_with_the_variable(monkeypatch):
    from auvtrack.plotting.worker import FigureProcess

    monkeypatch.setenv("AUVTRACK_FIGURE_PROCESS", "0")
    assert FigureProcess.start(lambda *a: []) is None


def test_figure_from_the_figure_process_is_the_in_process_figure(tmp_path):
    sc = tmp_path / "t.toml"
    sc.write_text(BASE)
    figures = {}
    for flag in ("1", "0"):
        out = tmp_path / flag
        out.mkdir()
        r = subprocess.run([sys.executable, "-m", "auvtrack", "run", str(sc), "-q", "-o", str(out)],
                           env=_env(AUVTRACK_FIGURE_PROCESS=flag), capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        assert f"figure     {out / 't.png'}" in r.stdout
        figures[flag] = (out / "t.png").read_bytes()
        assert not _temp_files(out)
    assert figures["1"] == figures["0"]


@pytest.mark.parametrize("sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_while_the_figure_process_writes_leaves_no_figure_and_no_temporary(tmp_path, sig, code):
    # the hook sleeps inside each atomic write: the results file (parent), then the figure (child)
    out, rc, err = _signal_during_a_write(tmp_path, sig, ".t.png.*.part", [], AUVTRACK_TEST_WRITE_DELAY="2",
                                          AUVTRACK_FIGURE_PROCESS="1")
    assert rc == code, err
    assert (out / "t.nc").exists() and not (out / "t.png").exists()  # the results were done; no figure
    assert not _temp_files(out)


def test_stale_temp_files_of_the_same_target_are_swept(tmp_path, result):
    stale = [tmp_path / ".r.nc.abcd1234.part", tmp_path / ".fig.png.abcd1234.part", tmp_path / ".fig.abcd1234.png"]
    fresh = tmp_path / ".r.nc.zzzz9999.part"  # maybe another writer's: kept
    other = tmp_path / ".other.nc.abcd1234.part"
    for p in stale + [fresh, other]:
        p.write_bytes(b"x")
    old = time.time() - 3600
    for p in stale + [other]:
        os.utime(p, (old, old))
    result.save(tmp_path / "r.nc")
    from auvtrack.plotting import save_figure, tracking_figure

    save_figure(tracking_figure(result), tmp_path / "fig.png")
    assert not any(p.exists() for p in stale)
    assert fresh.exists() and other.exists()


# -- 9: file modes -------------------------------------------------------------------

def test_written_files_follow_the_umask_and_keep_an_existing_mode(tmp_path, result):
    from auvtrack.plotting import save_figure, tracking_figure

    old_mask = os.umask(0o002)
    try:
        result.save(tmp_path / "new.nc")
        save_figure(tracking_figure(result), tmp_path / "new.png")
        existing = tmp_path / "old.nc"
        existing.write_bytes(b"")
        os.chmod(existing, 0o664)
        os.umask(0o077)
        result.save(existing)
    finally:
        os.umask(old_mask)
    assert stat.S_IMODE((tmp_path / "new.nc").stat().st_mode) == 0o664
    assert stat.S_IMODE((tmp_path / "new.png").stat().st_mode) == 0o664
    assert stat.S_IMODE(existing.stat().st_mode) == 0o664  # replaced, mode kept


# -- 3, 11: input files ----------------------------------------------------------------

def _scenario_with(tmp_path, extra_toml: str, name="s.toml") -> Path:
    p = tmp_path / name
    p.write_text(BASE.replace("[controller]", extra_toml + "\n[controller]", 1)
                 if extra_toml.startswith("[vehicle]") else BASE + extra_toml)
    return p


CSV_TRAJ = '[trajectory]\ntype = "csv"\nfile = "{f}"'


@pytest.mark.parametrize("kind", ["scenario", "vehicle", "csv", "profile"])
@pytest.mark.parametrize("problem", ["latin1", "missing", "directory", "fifo"])
def test_unreadable_input_files_exit_4_and_name_the_file(tmp_path, capsys, kind, problem):
    target = tmp_path / {"scenario": "s.toml", "vehicle": "veh.toml", "csv": "track.csv", "profile": "prof.csv"}[kind]
    if kind == "scenario":
        scen = target
    elif kind == "vehicle":
        scen = tmp_path / "s.toml"
        scen.write_text('[vehicle]\nname = "veh.toml"\n' + BASE)
    elif kind == "csv":
        scen = tmp_path / "s.toml"
        scen.write_text(BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                                     'type = "csv"\nfile = "track.csv"'))
    else:
        scen = tmp_path / "s.toml"
        scen.write_text(BASE + '[current]\ntype = "depth_profile"\nfile = "prof.csv"\n')
    if problem == "latin1":
        target.write_bytes((BASE if kind == "scenario" else "# caf\xe9\n").encode("latin-1") + b"# \xe9\n")
    elif problem == "directory":
        target.mkdir()
    elif problem == "fifo":
        os.mkfifo(target)
    code = main(["run", str(scen), "-q", "-o", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == EXIT_IO, err
    assert target.name in err
    expected = {"latin1": "expected UTF-8", "missing": "does not exist", "directory": "is a directory",
                "fifo": "is not a regular file"}[problem]
    assert expected in err
    assert not list(tmp_path.glob("*.nc")) and not list(tmp_path.glob("*.png")) and not _temp_files(tmp_path)


def test_huge_and_deeply_nested_scenarios_are_clean_errors(tmp_path, capsys):
    big = tmp_path / "big.toml"
    big.write_bytes(os.urandom(3 << 20))
    assert main(["run", str(big), "-o", str(tmp_path)]) == EXIT_IO
    assert "limit" in capsys.readouterr().err
    comments = tmp_path / "comments.toml"
    comments.write_text(BASE + ("# " + "x" * 98 + "\n") * 20_000)
    assert main(["run", str(comments), "-o", str(tmp_path)]) == EXIT_IO
    assert "limit" in capsys.readouterr().err
    deep = tmp_path / "deep.toml"
    deep.write_text(BASE + "x = " + "[" * 1000 + "]" * 1000 + "\n")
    assert main(["run", str(deep), "-o", str(tmp_path)]) == EXIT_CONFIG
    assert "nested" in capsys.readouterr().err
    deep.write_text(BASE + "x = " + "[" * 100 + "]" * 100 + "\n")
    assert main(["run", str(deep), "-o", str(tmp_path)]) == EXIT_CONFIG
    assert "nested" in capsys.readouterr().err


def test_empty_scenario_argument_is_an_error_not_the_default(tmp_path, capsys):
    assert main(["run", "", "-o", str(tmp_path)]) == EXIT_CONFIG
    assert "got ''" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


# -- 8: bundled data only for bare names of the right kind ---------------------------------

def test_wrong_paths_do_not_fall_back_to_bundled_files(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                              'type = "csv"\nfile = "mydata/example_track.csv"'))
    with pytest.raises(InputFileError, match=r"trajectory\.file .*mydata/example_track\.csv.*does not exist"):
        load_scenario(p)
    p.write_text('[vehicle]\nname = "vehicles/helix.toml"\n' + BASE)
    with pytest.raises(InputFileError, match=r"vehicle\.name .*vehicles/helix\.toml"):
        load_scenario(p)
    p.write_text('[vehicle]\nname = "helix.toml"\n' + BASE)  # a bundled scenario is no vehicle
    with pytest.raises(InputFileError, match=r"vehicle\.name"):
        load_scenario(p)
    # bare names of the right kind still find the bundled files
    p.write_text('[vehicle]\nname = "odin_sphere.toml"\n' + BASE.replace(
        'type = "station_keeping"\nposition = [0.0, 0.0, 2.0]', 'type = "csv"\nfile = "example_track.csv"'))
    sc = load_scenario(p)
    assert build_run(sc).plant.key == "odin_sphere"


# -- 4: output paths checked before the run ------------------------------------------------

@pytest.mark.parametrize("args, code, match", [
    (["--figure", "{d}/fig.xyz"], EXIT_CONFIG, r"figure .*fig\.xyz.*expected a file name ending in one of"),
    (["--figure", "{d}/fig.txt"], EXIT_CONFIG, r"fig\.txt"),
    (["--figure", "{d}/fig"], EXIT_CONFIG, r"no suffix"),
    (["--figure", "{d}/r.png", "--results", "{d}/r.png"], EXIT_CONFIG, r"same file as the results file"),
    (["--results", "{d}/r.txt"], EXIT_CONFIG, r"expected a file name ending in one of \.nc, \.nc4 .*got '\.txt'"),
    (["--results", "{d}/r"], EXIT_CONFIG, r"got no suffix"),
    (["--results", "{d}/missing/r.nc"], EXIT_IO, r"results file .*folder .*missing.* does not exist"),
    (["--results", "{d}"], EXIT_IO, r"results file .*is a directory"),
    (["--figure", "{d}/missing/f.png"], EXIT_IO, r"figure .*does not exist"),
    (["-o", "{d}/afile"], EXIT_IO, r"--output-dir: .*afile.* is not a folder"),
])
def test_bad_output_paths_fail_before_simulating(tmp_path, capsys, args, code, match):
    (tmp_path / "afile").write_text("")
    sc = tmp_path / "s.toml"
    sc.write_text(BASE)
    argv = ["run", str(sc), "-q"] + [a.format(d=tmp_path) for a in args]
    if "-o" not in args:
        argv += ["-o", str(tmp_path)]
    assert main(argv) == code
    cap = capsys.readouterr()
    import re

    assert re.search(match, cap.err), cap.err
    assert "scenario   t" not in cap.out  # nothing was simulated
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "s.toml"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into a read-only folder")
def test_read_only_folder_fails_before_simulating(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        assert main(["run", "station_keeping", "-q", "-o", str(ro)]) == EXIT_IO
    finally:
        ro.chmod(0o755)
    assert "not writable" in capsys.readouterr().err


@pytest.mark.skipif(not Path("/sys").is_dir(), reason="needs /sys (read-only even for root)")
def test_unwritable_folder_fails_before_simulating_even_as_root(capsys):
    """The same check where chmod cannot stop root (CI runs as root): sysfs refuses new files."""
    assert main(["run", "station_keeping", "-q", "-o", "/sys"]) == EXIT_IO
    cap = capsys.readouterr()
    assert "not writable" in cap.err and "scenario   t" not in cap.out


def test_figure_write_error_names_the_figure(tmp_path, result):
    from auvtrack.plotting import save_figure, tracking_figure

    fig = tracking_figure(result)

    def broken(*a, **k):
        raise OSError(28, "No space left on device")

    fig.savefig = broken
    with pytest.raises(ResultFileError, match=r"figure .*f\.png.*could not be written.*No space"):
        save_figure(fig, tmp_path / "f.png")
    assert not list(tmp_path.iterdir())


# -- 5: non-finite values ------------------------------------------------------------------

def test_diverged_run_exits_3_with_its_results_and_no_numpy_warnings(tmp_path):
    sc = tmp_path / "div.toml"
    sc.write_text(DIVERGING)
    proc = subprocess.run([sys.executable, "-c", UNCHECKED_RUN, "run", str(sc), "-q", "-o", str(tmp_path)],
                          env=_env(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == EXIT_DIVERGED, proc.stderr
    assert "Traceback" not in proc.stderr and "RuntimeWarning" not in proc.stderr
    assert "diverged" in proc.stderr
    assert (tmp_path / "t.nc").is_file() and (tmp_path / "t.png").is_file()


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_plot_of_non_finite_values_draws(tmp_path, capsys, result, bad):
    V = np.array(result.V)
    V[0], V[len(V) // 2] = bad, bad
    p = result.replace(V=V, p_n=np.where(np.arange(len(V))[:, None] == 3, bad, result.p_n)).save(
        tmp_path / "r.nc")
    assert main(["plot", str(p), "-o", str(tmp_path / "f.png")]) == EXIT_OK, capsys.readouterr().err
    assert (tmp_path / "f.png").stat().st_size > 1000


# -- 10: plot never destroys its input; damaged files exit 4 ---------------------------------

def test_plot_refuses_to_overwrite_its_input(tmp_path, capsys, result):
    p = result.save(tmp_path / "run.png")
    before = p.read_bytes()
    assert main(["plot", str(p)]) == EXIT_CONFIG
    assert "is the results file being read" in capsys.readouterr().err
    assert main(["plot", str(p), "-o", str(tmp_path / "." / "run.png")]) == EXIT_CONFIG
    assert p.read_bytes() == before


@pytest.mark.parametrize("damage", ["drop_variable", "bad_json", "json_list", "no_status", "short_variable"])
def test_damaged_results_file_exits_4(tmp_path, capsys, result, damage):
    import xarray as xr

    good = result.save(tmp_path / "good.nc")
    with xr.open_dataset(good) as ds:
        ds = ds.load()
    if damage == "drop_variable":
        ds = ds.drop_vars("V")
    elif damage == "bad_json":
        ds.attrs["metadata_json"] = "{not json"
    elif damage == "json_list":
        ds.attrs["metadata_json"] = "[1, 2]"
    elif damage == "no_status":
        del ds.attrs["status"]
    else:
        ds = ds.assign(V=("t2", np.zeros(3)))
    ds.to_netcdf(tmp_path / "bad.nc")
    assert main(["plot", str(tmp_path / "bad.nc"), "-o", str(tmp_path / "f.png")]) == EXIT_IO
    err = capsys.readouterr().err
    assert "bad.nc" in err
    assert not (tmp_path / "f.png").exists()


# -- 12: strict types ------------------------------------------------------------------------

@pytest.mark.parametrize("old, new, key", [
    ("duration = 0.2", "duration = true", "simulation.duration"),
    ("duration = 0.2", 'duration = "1.0"', "simulation.duration"),
    ("duration = 0.2", "duration = 0.2\nrecord_dt = true", "simulation.record_dt"),
    ('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
     'type = "circle"\nradius = 1.0\nspeed = 0.1\nclockwise = "yes"', "trajectory.clockwise"),
    ("position = [0.0, 0.0, 2.0]", 'position = [0.0, "0", 2.0]', "trajectory.position[1]"),
    ("L_nu = 30.0", "L_nu = true", "controller.L_nu"),
    ('name = "t"', "name = 5", "scenario.name"),
])
def test_values_must_have_the_documented_type(old, new, key):
    with pytest.raises(ConfigError, match=re.escape(key)):
        parse_scenario(BASE.replace(old, new, 1), "t.toml")


def test_int_is_accepted_where_a_float_is_expected():
    sc = parse_scenario(BASE.replace("duration = 0.2", "duration = 1").replace("L_nu = 30.0", "L_nu = 30"))
    assert sc.simulation.duration == 1.0 and isinstance(sc.simulation.duration, float)


# -- 13: library entry points ------------------------------------------------------------------

def test_library_entry_points_check_types_and_finiteness(tmp_path):
    from auvtrack.models import load_vehicle

    for bad in (None, 3, 1.5, "", b"bluerov2_heavy"):
        with pytest.raises(ConfigError, match="vehicle: expected a bundled vehicle"):
            load_vehicle(bad)
    for bad in (None, 3):
        with pytest.raises(ConfigError, match="scenario: expected a file path"):
            load_scenario(bad)
    with pytest.raises(ConfigError, match="expected the scenario as TOML text"):
        parse_scenario(None)
    from importlib import resources

    text = (resources.files("auvtrack.models") / "vehicles" / "bluerov2_heavy.toml").read_text()
    import re

    huge = tmp_path / "huge.toml"
    huge.write_text(re.sub(r"(?m)^mass = \{ value = [0-9.]+", "mass = { value = 1e308", text, count=1))
    assert "value = 1e308" in huge.read_text()
    with pytest.raises(ParameterError, match=r"huge\.toml: (parameters: )?W = mass g: expected a finite value"):
        load_vehicle(huge)


# -- 14: sizes ------------------------------------------------------------------------------------

def test_scenario_text_is_stored_once(tmp_path, result):
    import xarray as xr

    p = result.save(tmp_path / "r.nc")
    with xr.open_dataset(p) as ds:
        assert "run_scenario_toml" not in ds.attrs
        assert json.loads(ds.attrs["metadata_json"])["scenario_toml"] == BASE
    assert SimulationResult.load(p).metadata["scenario_toml"] == BASE


def test_csv_row_limit(tmp_path, monkeypatch):
    import auvtrack.io.files as files
    from auvtrack.trajectories import CsvTrajectory

    monkeypatch.setattr(files, "MAX_CSV_ROWS", 10)
    p = tmp_path / "track.csv"
    p.write_text("t,x,y,z,qw,qx,qy,qz\n" + "".join(f"{i},0,0,0,1,0,0,0\n" for i in range(11)))
    with pytest.raises(ConfigError, match=r"11 data rows, more than the limit of 10"):
        CsvTrajectory.from_csv(p)


# -- 16: messages ------------------------------------------------------------------------------------

def test_oscillation_frequency_is_named_by_its_key():
    text = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                        'type = "helix_attitude"\nroll_frequency_hz = -0.1')
    with pytest.raises(ConfigError, match=r"trajectory\.roll_frequency_hz"):
        run_scenario(parse_scenario(text, "t.toml"))


def test_csv_track_shorter_than_the_run_fails_before_it(tmp_path):
    text = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                        'type = "csv"\nfile = "example_track.csv"').replace("duration = 0.2", "duration = 100.0")
    sc = parse_scenario(text, "t.toml")
    with pytest.raises(ConfigError, match=r"trajectory\.file .*covers 0-40 s.*0-100 s \(simulation\.duration\)"):
        build_run(sc)


def test_library_writes_never_replace_a_device_fifo_or_folder(tmp_path):
    """save_result renamed its file over a character device (/dev/null became a plain
    file in the fuzz run): the atomic writer refuses any target that is not a regular file."""
    from auvtrack.errors import ResultFileError
    from auvtrack.io import save_result
    from auvtrack.io.atomic import atomic_write
    from auvtrack.sim.scenario import parse_scenario, run_scenario

    res = run_scenario(parse_scenario(station_keeping_text(0.2), "t.toml"))
    fifo = tmp_path / "pipe.nc"
    os.mkfifo(fifo)
    folder = tmp_path / "folder.nc"
    folder.mkdir()
    for target in (fifo, folder):  # (a device takes the same branch; not tried on a real one)
        with pytest.raises(ResultFileError, match="is (not a regular file|a directory)"):
            save_result(res, target)
        with pytest.raises(ResultFileError):
            atomic_write(target, lambda tmp: Path(tmp).write_text("x"))
    assert fifo.is_fifo() and folder.is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.nc", "pipe.nc"]  # no temporary left


# -- session 5's fuzz run of the library API -------------------------------------------------

def _kernel_case():
    from auvtrack import GeometricController, GeometricGains, VehicleState, load_vehicle
    from auvtrack.trajectories import StationKeeping

    v = load_vehicle("bluerov2_heavy")
    c = GeometricController(v, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    return v, c, StationKeeping([0.0, 0.0, 1.0]), VehicleState.make([0.5, 0.0, 1.0])


@pytest.mark.parametrize("call, match", [
    (lambda k, v, c, tr, s0: k.run_zoh(v, c, tr, s0, "1"), r"simulation\.duration: expected a positive"),
    (lambda k, v, c, tr, s0: k.run_zoh(v, c, tr, s0, True), r"simulation\.duration"),
    (lambda k, v, c, tr, s0: k.run_zoh(v, c, tr, s0, 1.0, dt=0.0), r"simulation\.dt: expected a positive"),
    (lambda k, v, c, tr, s0: k.run_zoh(v, c, tr, s0, 1.0, dt=float("nan")), r"simulation\.dt"),
    (lambda k, v, c, tr, s0: k.run_zoh(v, c, tr, s0, 1.0, dt=1e-300), r"simulation\.dt: .* expected at most 1e12"),
    (lambda k, v, c, tr, s0: k.run_zoh(v, c, tr, s0, 1e6), r"needs 1e\+08 samples; expected at most 5e\+06"),
    (lambda k, v, c, tr, s0: k.simulate_compiled(v, c, tr, s0, 1e6), r"needs 1e\+08 samples"),
    (lambda k, v, c, tr, s0: k.simulate_compiled(v, c, tr, s0, 1.0, position_tolerance=float("nan")),
     r"position_tolerance: expected a positive"),
    (lambda k, v, c, tr, s0: k.run_zoh(v, c, tr, s0, 1.0, attitude_tolerance_deg=-1.0), r"attitude_tolerance_deg"),
    (lambda k, v, c, tr, s0: k.run_zoh_batch(v, c, tr, [s0], 1.0, decimate=2.5), r"decimate: expected an integer >= 1"),
    (lambda k, v, c, tr, s0: k.run_zoh_batch(v, c, tr, [s0], 1.0, decimate=True), r"decimate"),
    # a vehicle has run_zoh's sample cap (1e5 s: 1e7 samples); 3 x 2e6 rows pass it, not the batch's
    (lambda k, v, c, tr, s0: k.run_zoh_batch(v, c, tr, [s0] * 3, 1e5, decimate=1), r"needs 1e\+07 samples"),
    (lambda k, v, c, tr, s0: k.run_zoh_batch(v, c, tr, [s0] * 3, 2e4, decimate=1), r"3 vehicles x 2000001 rows"),
    (lambda k, v, c, tr, s0: k.simulate_compiled(v, c, tr, s0, 1.0, control_rate=np.array([1.0, 2.0])),
     r"control_rate(_hz)?: expected a positive"),
])
def test_compiled_front_ends_check_their_arguments_like_simulate(compiled_kernels, call, match):
    from auvtrack.errors import ConfigError

    with pytest.raises(ConfigError, match=match):
        call(compiled_kernels, *_kernel_case())


def test_numbers_must_be_real_numbers_not_strings_booleans_or_complex():
    from auvtrack import GeometricGains, VehicleState, load_vehicle
    from auvtrack.errors import ConfigError

    for bad in (["1", "2", "3"], [True, False, True], [1 + 1j, 0, 0], [[1, 2], [3]], "abc"):
        with pytest.raises(ConfigError, match=r"initial\.p_n: expected 3 real numbers"):
            VehicleState.make(p_n=bad)
    with pytest.raises(ConfigError, match=r"GeometricGains\.K"):
        GeometricGains(K=["1", "2", "3"], L_nu=1.0, L_omega=1.0, N=1.0)
    with pytest.raises(ConfigError, match=r"GeometricGains\.L_nu"):
        GeometricGains(K=[1.0, 2.0, 3.0], L_nu=np.eye(3) * (1 + 1j), L_omega=1.0, N=1.0)
    veh = load_vehicle("bluerov2_heavy")
    with pytest.raises(ConfigError, match=r"VehicleParams\.r_B"):
        veh.replace(r_B=["0", "0", "0"])
    for change in (dict(mass=1e308), dict(g=1e308), dict(volume=1e308)):
        with pytest.raises(ConfigError, match=r"VehicleParams: (W|B) = .*: expected a finite value"):
            veh.replace(**change)
    assert VehicleState.make(p_n=np.array([1, 2, 3])).p_n.tolist() == [1.0, 2.0, 3.0]  # integers are numbers


# -- session 5's fuzz run of scenario files and the CLI --------------------------------------

def test_outputs_may_not_be_the_runs_own_input_files(tmp_path, capsys):
    sc = tmp_path / "s.toml"
    text = station_keeping_text(0.2)
    sc.write_text(text)
    assert main(["run", str(sc), "-q", "--no-figure", "--results", str(sc)]) == EXIT_CONFIG
    assert "is a file this run reads" in capsys.readouterr().err
    assert sc.read_text() == text  # not destroyed
    png = tmp_path / "s.png"  # a scenario file named like the figure
    png.write_text(text)
    assert main(["run", str(png), "-q", "-o", str(tmp_path), "--figure", str(png)]) == EXIT_CONFIG
    assert png.read_text() == text and not (tmp_path / "t.nc").exists()


@pytest.mark.parametrize("sim, match", [
    ("duration = 60000.0", r"needs 6e\+06 samples; expected at most 5e\+06"),  # the compiled path too
    ("duration = 10000000.0\nrecord_dt = 1000000.0", r"2e\+09 integration steps; expected at most 1e\+09"),
])
def test_run_size_limits_hold_on_every_engine_before_the_run(tmp_path, capsys, sim, match):
    sc = tmp_path / "s.toml"
    sc.write_text(station_keeping_text(1.0).replace("duration = 1.0", sim))
    for engine in ("auto", "reference"):
        t0 = time.perf_counter()
        assert main(["run", str(sc), "-q", "--no-figure", "-o", str(tmp_path), "--engine", engine]) == EXIT_CONFIG
        assert re.search(match, capsys.readouterr().err)
        assert time.perf_counter() - t0 < 30 and not (tmp_path / "t.nc").exists()


def test_a_bundled_vehicle_key_is_not_shadowed_by_a_local_file(tmp_path, monkeypatch):
    from auvtrack import load_vehicle

    monkeypatch.chdir(tmp_path)
    (tmp_path / "bluerov2_heavy").mkdir()
    assert load_vehicle("bluerov2_heavy").key == "bluerov2_heavy"


def test_empty_path_options_are_usage_errors(tmp_path, capsys):
    sc = tmp_path / "s.toml"
    sc.write_text(station_keeping_text(0.2))
    for opt in ("--results", "--figure", "-o"):
        assert main(["run", str(sc), "-q", opt, ""]) == EXIT_CONFIG
        assert "empty string" in capsys.readouterr().err


def test_figure_titles_are_cut_and_warnings_are_one_line(monkeypatch, capsys):
    import warnings

    from auvtrack import cli

    assert cli._figure_title("a\nb " + "x" * 1000).startswith("a b xxx") and len(cli._figure_title("x" * 10**6)) == 160

    def command(args):
        warnings.warn("the track\n  is sparse", UserWarning)
        return 0

    monkeypatch.setattr(cli, "_cmd_vehicles", command)
    assert main(["vehicles"]) == 0
    err = capsys.readouterr().err
    assert err == "auvtrack: WARNING: the track is sparse\n"


def test_a_sweep_with_a_bad_scheduler_leaves_no_store(tmp_path, capsys):
    pytest.importorskip("distributed")
    assert main(["sweep", "almost_global", "--runs", "4", "--out", str(tmp_path), "--scheduler",
                 "tcp://127.0.0.1:1"]) == EXIT_CONFIG
    assert "cannot connect" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def _damaged(tmp_path, src, name, damage):
    import shutil

    import netCDF4

    out = tmp_path / name
    shutil.copy(src, out)
    with netCDF4.Dataset(out, "a") as ds:
        damage(ds)
    return out


def test_incomplete_result_files_are_refused_by_every_reader(tmp_path, capsys):
    """read_result checks every variable's shape and type, the thrusters' variables and the
    metadata, whatever a command reads (plot accepted files that --3d refused)."""
    from auvtrack.io import read_result

    from auvtrack.sim.scenario import bundled_scenario_path

    sc = tmp_path / "s.toml"  # the default scenario (8 thrusters), 0.5 s
    sc.write_text(bundled_scenario_path("helix_default").read_text().replace("duration = 60.0", "duration = 0.5"))
    good = tmp_path / "good.nc"
    assert main(["run", str(sc), "-q", "--no-figure", "--results", str(good), "--engine", "reference"]) in (
        EXIT_OK, EXIT_DIVERGED)
    read_result(good)
    cases = {
        "no_thrust.nc": lambda ds: ds.renameVariable("thrust", "other"),
        "no_metadata.nc": lambda ds: ds.delncattr("metadata_json"),
        "R_shape.nc": lambda ds: (ds.renameVariable("R_nb", "R_old"),
                                  ds.createVariable("R_nb", "f8", ("time", "axis"))),
        "V_text.nc": lambda ds: (ds.renameVariable("V", "V_old"), ds.createVariable("V", str, ("time",))),
    }
    for name, damage in cases.items():
        bad = _damaged(tmp_path, good, name, damage)
        with pytest.raises(ResultFileError, match="metadata_json|not a complete auvtrack result"):
            read_result(bad, variables=["p_n"])  # a partial read refuses it too
        for argv in (["plot", str(bad), "-o", str(tmp_path / "f.png")], ["plot", "--3d", str(bad), "-o",
                                                                         str(tmp_path / "g.png")]):
            assert main(argv) == EXIT_IO, (name, argv)
        capsys.readouterr()


def test_simulate_checks_its_hooks_and_keeps_the_path_it_ran(compiled_kernels):
    from auvtrack import simulate
    from auvtrack.disturbances import ConstantCurrent, ConstantWrench

    v, c, tr, s0 = _kernel_case()
    wrench = ConstantWrench([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    bad = [(dict(current=wrench), r"current: expected a current field"),  # ran with its force as a velocity
           (dict(current=[0.1, 0.0, 0.0]), r"current: expected a current field"),
           (dict(disturbance=ConstantCurrent([0.1, 0.0, 0.0])), r"disturbance: expected a wrench"),
           (dict(disturbance=5), r"disturbance"), (dict(compensator="x"), r"compensator: expected"),
           (dict(noise=0.01), r"noise: expected a MeasurementNoise"), (dict(progress="x"), r"progress"),
           (dict(metadata="abc"), r"metadata: expected a mapping")]
    for kw, match in bad:
        with pytest.raises(TypeError, match=match):
            simulate(v, c, tr, s0, 0.1, **kw)
        if "current" not in kw or callable(kw["current"]):
            if "progress" not in kw:
                with pytest.raises(TypeError, match=match):
                    compiled_kernels.simulate_compiled(v, c, tr, s0, 0.1, **kw)
    res = simulate(v, c, tr, s0, 0.1, metadata={"path": "compiled", "note": "x"})
    assert res.metadata["path"] == "reference" and res.metadata["note"] == "x"


def test_scenario_names_are_safe_file_stems_and_output_folders_are_named(tmp_path, capsys):
    for name in ("..", ".", "x" * 129):
        sc = tmp_path / "s.toml"
        sc.write_text(station_keeping_text(0.2, name=name))
        assert main(["run", str(sc), "-q", "--no-figure", "-o", str(tmp_path)]) == EXIT_CONFIG
        assert "scenario.name" in capsys.readouterr().err
    afile = tmp_path / "afile"
    afile.write_text("x")
    sc.write_text(station_keeping_text(0.2))
    for argv in (["run", str(sc), "-o", str(afile)], ["compare", str(sc), "-o", str(afile)],
                 ["sweep", "almost_global", "--out", str(afile)]):
        assert main(argv) == EXIT_IO
        assert "is not a folder" in capsys.readouterr().err


def test_run_chunk_indices_are_checked():
    from auvtrack.studies import load_study
    from auvtrack.studies.runner import run_chunk

    study = load_study("almost_global").with_overrides(10, None)
    for start, stop in ((0, 10 ** 12), (5, 2), (-1, 3), (0.0, 2), (None, 2), (True, 2)):
        with pytest.raises(ConfigError, match="run_chunk"):
            run_chunk(study, start, stop)


def test_output_names_stay_in_the_output_folder_and_vehicle_names_are_not_empty(tmp_path, capsys):
    sc = tmp_path / "s.toml"
    for section in ('[output]\nresults = "../escape.nc"\n', '[output]\nfigure = "/tmp/x.png"\n',
                    '[vehicle]\nname = ""\n'):
        sc.write_text(station_keeping_text(0.2) + section)
        assert main(["run", str(sc), "-q", "-o", str(tmp_path)]) == EXIT_CONFIG
        err = capsys.readouterr().err
        assert "output.results" in err or "output.figure" in err or "vehicle.name" in err
    assert not (tmp_path.parent / "escape.nc").exists()


def test_gain_message_names_the_close_pair(capsys):
    from auvtrack import GeometricGains
    from auvtrack.errors import GainError

    with pytest.raises(GainError, match=r"1 and 1 are closer|1\.5 and 1\.5"):
        GeometricGains(K=[1.0, 1.5, 1.5], L_nu=1.0, L_omega=1.0, N=1.0)
    GeometricGains(K=[1.0, 1.5, 1e8], L_nu=1.0, L_omega=1.0, N=1.0)  # distinct (gaps > 1e-9 x 1e8)


def test_a_study_with_invalid_draws_leaves_no_store(tmp_path, capsys):
    """A normal draw that makes controller.N negative fails the run (exit 2); the store this
    sweep created and wrote nothing into is removed."""
    study = tmp_path / "bad.toml"
    study.write_text('[study]\nname = "bad"\nruns = 8\nseed = 1\nchunk_size = 8\n'
                     '[base.scenario]\nname = "b"\n[base.trajectory]\ntype = "station_keeping"\n'
                     '[base.controller]\nK = [1.0, 1.5, 2.0]\nL_nu = 30.0\nL_omega = 1.5\nN = 15.0\n'
                     '[base.simulation]\nduration = 1.0\n[base.actuators]\ntype = "ideal"\n'
                     '[[vary]]\nparameter = "controller.N"\ndistribution = "normal"\nmean = 15.0\nstd = 20.0\n')
    # (seed 1: the first draw is valid, so the up-front check passes and a later run fails)
    code = main(["sweep", str(study), "--out", str(tmp_path), "--scheduler", "serial", "--no-figure"])
    err = capsys.readouterr().err
    assert code == EXIT_CONFIG, err
    assert re.search(r"run \d+ \(grid cell 0, seed \d+\): controller\.N", err), err  # which run drew it
    assert not (tmp_path / "bad.zarr").exists()


def test_csv_numbers_in_csv_syntax_and_a_trailing_slash_is_not_the_file(tmp_path):
    from auvtrack.io.files import check_input_file, csv_number

    assert csv_number(" 1e3 ") == 1000.0
    for cell in ("1_000", "1e_3", "abc"):
        with pytest.raises(ValueError):
            csv_number(cell)
    f = tmp_path / "s.toml"
    f.write_text("x")
    assert check_input_file(str(f), "scenario") == f
    with pytest.raises(InputFileError):
        check_input_file(str(f) + "/", "scenario")
