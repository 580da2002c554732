"""Regressions of the session-6 fuzz findings (issue 7): the scenario keys a message names,
nonsense that used to run, and the study limits. Each test fails on the code before."""

import re
from pathlib import Path

import numpy as np
import pytest

from auvtrack.cli import EXIT_CONFIG, main
from auvtrack.errors import AuvtrackError, ConfigError, GainError, StabilityError
from auvtrack.sim.scenario import build_run, load_scenario, parse_scenario

from scenario_text import station_keeping_text  # tests/scenario_text.py

BASE = station_keeping_text(0.2)
BUNDLED = Path(__file__).resolve().parents[1] / "src" / "auvtrack" / "scenarios"


def _build(text):
    return build_run(parse_scenario(text, "s.toml"))


def _error(text, exc=ConfigError):
    with pytest.raises(exc) as info:
        _build(text)
    return str(info.value)


def test_vbar_weight_that_overflows_is_refused_before_the_run(tmp_path, capsys):
    """controller.L_nu = 5e-324 (now below the gains' range) had made the weight c of (33)
    infinite and the run fail with LinAlgError while writing its results (exit 1). Gains,
    eps and P within their ranges can still overflow c: P = 1e-300 (a bound of 1e150 N)."""
    text = (BUNDLED / "internal_model_rejection.toml").read_text().replace("L_nu = 30.0", "L_nu = 1e-12")
    text = text.replace("P = [0.01, 0.01, 0.01]", "P = [1e-300, 1e-300, 1e-300]")
    text = text.replace("duration = 60.0", "duration = 0.2")
    (tmp_path / "s.toml").write_text(text)
    for engine in ("compiled", "reference"):
        assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "-o", str(tmp_path),
                     "--engine", engine]) == EXIT_CONFIG
        err = capsys.readouterr().err
        # session 8: the bound of 1e150 N is refused first, by its terminal speed against the step
        assert "internal_model.force.P: its peak force" in err and "Traceback" not in err, err
    assert not list(tmp_path.glob("*.nc"))
    from unittest import mock

    from auvtrack.sim.simulate import check_vbar_weights

    with mock.patch("auvtrack.sim.scenario._check_disturbance_speeds", lambda *a: None):  # the weight check itself
        run = build_run(parse_scenario(text, "s.toml"))
    with pytest.raises(AuvtrackError, match=r"controller\.L_nu.*V_bar \(33"):
        check_vbar_weights(run.compensator, run.controller)


def test_vbar_weights_of_ordinary_gains_pass():
    from auvtrack.sim.simulate import check_vbar_weights

    run = build_run(load_scenario(BUNDLED / "internal_model_rejection.toml"))
    check_vbar_weights(run.compensator, run.controller)  # no error
    c_phi, _, c_tau, _ = run.compensator.vbar_weights(run.controller.gains)
    assert 0 < c_phi < np.inf and 0 < c_tau < np.inf


def test_step_message_names_the_cause_gains_or_speed(tmp_path, capsys):
    def err(text):
        (tmp_path / "s.toml").write_text(text)
        assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "-o", str(tmp_path)]) == EXIT_CONFIG
        return capsys.readouterr().err

    gains = err(BASE.replace("L_nu = 30.0", "L_nu = 1e9"))
    assert "simulation.dt" in gains and "from the controller gains" in gains, gains
    speed = err(BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]', 'type = "line"\nspeed = 900.0'))
    assert "speed scale" in speed and "at rest" in speed, speed
    absurd = err(BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]', 'type = "line"\nspeed = 1e308'))
    assert "trajectory.speed" in absurd and "1000" in absurd, absurd  # beyond SPEED_LIMIT, before any step check


@pytest.mark.parametrize("extra, key", [
    ('[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [5.0, 0, 0]\nfrequency_hz = 1e6\n',
     "disturbance[0].frequency_hz"),
    ('[[disturbance]]\ntype = "constant"\nforce = [1.0, 0, 0]\n[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [1.0, 0, 0]\n'
     'frequency_hz = 21.0\n', "disturbance[1].frequency_hz"),
])
def test_disturbances_faster_than_the_step_are_refused(extra, key):
    msg = _error(BASE + extra, StabilityError)
    assert msg.startswith(key) and "10 steps per period" in msg and "<= 20 Hz" in msg, msg


def test_time_scales_at_the_limit_run():
    ok = BASE + '[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [1.0, 0, 0]\nfrequency_hz = 20.0\n'
    assert _build(ok).disturbance is not None


def test_a_flip_shorter_than_ten_steps_is_refused():
    text = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]', 'type = "flip"\nduration = 1e-6')
    msg = _error(text, StabilityError)
    assert msg.startswith("trajectory.duration: 1e-06 s is too short") and ">= 0.05 s" in msg, msg


def test_thrust_schedule_errors_name_the_segments_key():
    text = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                        'type = "thrust_schedule"\n[[trajectory.segments]]\nt = 0.1')
    # the [[trajectory.segments]] table ends [trajectory]: the rest of the file follows it
    msg = _error(text)
    assert msg.startswith("trajectory.segments[0].t: expected the first switch time"), msg


@pytest.mark.parametrize("line, key", [("attitude_rpy_deg = [1e308, 0, 0]", "initial.attitude_rpy_deg"),
                                       ("attitude_rpy_deg = [0, 0, 400]", "initial.attitude_rpy_deg")])
def test_angles_beyond_one_turn_are_refused(line, key):
    text = BASE.replace("[initial]\n", f"[initial]\n{line}\n")
    with pytest.raises(ConfigError, match=re.escape(key)):
        parse_scenario(text, "s.toml")


def test_allocation_keys_with_ideal_actuation_are_refused():
    msg = _error(BASE + '[actuators]\ntype = "ideal"\nallocation = "pseudo_inverse"\n')
    assert msg.startswith("actuators.allocation: set, but type = 'ideal'"), msg
    assert _build(BASE + '[actuators]\ntype = "ideal"\n').actuators is None


def test_empty_results_name_is_refused_and_figure_option_overrides_an_empty_figure(tmp_path, capsys):
    with pytest.raises(ConfigError, match="output.results"):
        parse_scenario(BASE + '[output]\nresults = ""\n', "s.toml")
    (tmp_path / "s.toml").write_text(BASE + '[output]\nfigure = ""\n')
    fig = tmp_path / "wanted.png"
    assert main(["run", str(tmp_path / "s.toml"), "-q", "-o", str(tmp_path), "--figure", str(fig)]) == 0
    assert fig.is_file()
    assert main(["run", str(tmp_path / "s.toml"), "-q", "-o", str(tmp_path)]) == 0
    assert not (tmp_path / "t.png").exists()  # the file's figure = "" still means no figure


@pytest.mark.parametrize("cmd", [["run", "{f}/"], ["plot", "{f}/"], ["animate", "{f}/"], ["sweep", "{f}/"],
                                 ["compare", "{f}/"]])
def test_a_trailing_slash_on_an_input_file_is_a_usage_error(tmp_path, capsys, cmd):
    f = tmp_path / "s.toml"
    f.write_text(BASE)
    assert main([c.format(f=f) for c in cmd]) == EXIT_CONFIG
    assert "a trailing slash names a folder" in capsys.readouterr().err


def test_study_run_counts_are_checked(tmp_path):
    from auvtrack.studies import load_study, run_study

    st = load_study("almost_global")
    for kw, key in [(dict(runs=0), "runs"), (dict(runs=2.5), "runs"), (dict(runs="3"), "runs"),
                    (dict(chunk_size=0), "chunk_size"), (dict(runs=10**9), "runs")]:
        with pytest.raises(ConfigError, match=re.escape(key) + ": expected an integer >= 1"):
            run_study(st, tmp_path, scheduler="serial", max_chunks=0, progress=False, **kw)
    # an invalid draw names its run: tests/test_reliability.py::test_a_study_with_invalid_draws_leaves_no_store


def test_a_large_study_store_is_created_quickly_with_its_run_index(tmp_path):
    """The run index was written through Zarr's own writer, chunk by chunk: 1e8 runs were
    still being created after minutes. Now it is encoded directly; the store reads back."""
    from auvtrack.studies import load_study, open_results, run_study

    st = load_study("almost_global")
    run_study(st, tmp_path, runs=2_000_001, chunk_size=1000, scheduler="serial", max_chunks=0, progress=False)
    ds = open_results(tmp_path / "almost_global.zarr")
    run = ds["run"].values
    assert run.shape == (2_000_001,) and np.array_equal(run, np.arange(2_000_001))
    assert int(ds["done"].sum()) == 0


def test_a_results_name_that_is_not_utf8_fails_before_the_run(tmp_path, capsys):
    import os

    from auvtrack.errors import ResultFileError
    from auvtrack.io import read_result

    (tmp_path / "s.toml").write_text(BASE)
    bad = os.fsdecode(os.fsencode(str(tmp_path)) + b"/\xff\xfe.nc")
    assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "--results", bad]) == 4
    out, err = capsys.readouterr()
    assert "expected a file name in UTF-8" in err and out == "", (out, err)  # no summary: nothing ran
    assert os.listdir(tmp_path) == ["s.toml"]
    Path(bad).write_bytes(b"")  # a file of that name exists: reading it is refused by name, not "does not exist"
    with pytest.raises(ResultFileError, match="expected a file name in UTF-8"):
        read_result(bad)


def _traj(t):
    return BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]', t)


@pytest.mark.parametrize("text, key", [
    (_traj('type = "circle"\nradius = 2.0\nspeed = 0.0'), "trajectory.speed"),
    (_traj('type = "circle"\nradius = 0.0\nspeed = 1.0'), "trajectory.radius:"),
    (_traj('type = "helix_attitude"\npitch_amplitude_deg = 100.0'), "trajectory.pitch_amplitude_deg:"),
    (_traj('type = "survey"\nlength = 10.0\nwidth = 10.0\nline_spacing = 5.0\ndepth = 1e308'),
     "trajectory.depth:"),
    (BASE.replace("[initial]\n", "[initial]\nquaternion_wxyz = [0.0, 0.0, 0.0, 0.0]\n"), "initial.quaternion_wxyz:"),
    (BASE + '[[disturbance]]\ntype = "constant"\nforce = [1.0, 0, 0]\n[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [1.0, 0, 0]\n'
            'frequency_hz = -0.1\n', "disturbance[1].frequency_hz:"),
])
def test_library_errors_are_named_by_the_scenario_key(text, key):
    """Library parameter names (angular_rate, pitch, positions, quaternion) had led the
    messages; now the key of the file does, with the disturbance's index (or the schema's
    line for it, when the schema already refuses the value)."""
    msg = _error(text)
    assert msg.startswith(key) or f"invalid scenario:\n  {key}" in msg, msg


def test_keyed_message_leaves_other_messages_alone():
    from auvtrack.sim.scenario import CircleSpec, keyed_message

    spec = CircleSpec(type="circle", radius=1.0, speed=1.0)
    assert keyed_message("trajectory", spec, "angular_rate: expected x") == "trajectory.speed / radius: expected x"
    assert keyed_message("trajectory", spec, "ConstantTwist.radius: bad") == "trajectory.radius: bad"
    assert keyed_message("trajectory", spec, "unknown_name: bad") == "unknown_name: bad"
    assert keyed_message("trajectory", spec, "trajectory.radius: bad") == "trajectory.radius: bad"
    assert keyed_message("trajectory", spec, "a sentence: with a colon") == "a sentence: with a colon"


def test_a_damaged_study_store_is_repaired_or_refused(tmp_path, capsys):
    """A chunk file removed from a finished store had been 'resumed' as done, its runs NaN;
    now the chunk is computed again, to the same numbers. A .zattrs holding a list, or a
    missing .progress folder, are exit 4 naming the store; a creation folder a killed sweep
    left is removed."""
    import os
    import shutil

    import xarray as xr

    argv = ["sweep", "almost_global", "--runs", "20", "--chunk-size", "10", "--scheduler", "serial",
            "--out", str(tmp_path), "-q", "--no-figure"]
    assert main(argv) == 0
    store = tmp_path / "almost_global.zarr"
    with xr.open_zarr(store) as ds:
        before = ds["V_final"].values.copy()
    (store / "V_final" / "1").unlink()
    dead = tmp_path / ".almost_global.zarr.creating.999999999"  # no such process
    dead.mkdir()
    capsys.readouterr()
    assert main(argv) == 0
    assert "chunk 1 is marked done but V_final/1 is missing; it is computed again" in capsys.readouterr().err
    with xr.open_zarr(store) as ds:
        assert np.array_equal(ds["V_final"].values, before)
    assert not dead.exists()
    capsys.readouterr()
    shutil.move(store / ".progress", tmp_path / "progress")
    assert main(argv) == 4 and ".progress folder is missing" in capsys.readouterr().err
    shutil.move(tmp_path / "progress", store / ".progress")
    (store / ".zattrs").write_text("[1, 2]")
    assert main(argv) == 4 and "holds a list" in capsys.readouterr().err
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".")]


@pytest.mark.parametrize("text, key", [
    (_traj('type = "thrust_schedule"\n[[trajectory.segments]]\nt = 0.0\ntorque = [1e30, 1e30, 1e30]'),
     "trajectory.segments[0].torque"),  # integrated for ever before
    (BASE + '[[disturbance]]\ntype = "tether"\nattachment = [1e308, 0, 0]\ndiameter = 0.01\nlength = 10.0\n'
            'max_speed = 1.0\n', "attachment"),  # had said "a value is out of the representable range"
    (BASE + "[noise]\nseed = 1\nattitude_std_deg = -1.3\n", "attitude_std_deg"),  # had said attitude_std, in rad
    (BASE.replace("N = 15.0", 'N = 15.0\n[controller.potential]\nkind = "saturated"\nforce_bound = 5e-324'),
     "controller.potential.force_bound"),  # had blamed scale, which the file does not set
])
def test_more_keys_named_and_absurd_schedules_refused(text, key):
    with pytest.raises(ConfigError) as info:
        _build(text)
    assert key in str(info.value), str(info.value)


def test_read_result_refuses_integer_variables_and_bad_times(tmp_path, capsys):
    import netCDF4

    from auvtrack.errors import ResultFileError
    from auvtrack.io import read_result

    (tmp_path / "s.toml").write_text(BASE)
    assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "-o", str(tmp_path)]) == 0
    good = tmp_path / "t.nc"
    read_result(good)
    for label, change in [("int V", lambda ds: ds.renameVariable("V", "V_old") or
                           ds.createVariable("V", "i4", ("time",)).__setitem__(slice(None), 1)),
                          ("decreasing time", lambda ds: ds["time"].__setitem__(slice(None), ds["time"][::-1]))]:
        bad = tmp_path / f"{label.replace(' ', '_')}.nc"
        bad.write_bytes(good.read_bytes())
        with netCDF4.Dataset(bad, "a") as ds:
            change(ds)
        with pytest.raises(ResultFileError, match="not a complete auvtrack result|time: expected"):
            read_result(bad)
        assert main(["plot", str(bad), "-o", str(tmp_path / "x.png")]) == 4
    assert not (tmp_path / "x.png").exists()


def test_the_compensators_fastest_rate_is_named_by_its_key(tmp_path, capsys):
    """A coning rate of 1e6 deg/s was reported as "the compensator's rate (observer gain or
    eps)" in a scenario without an observer."""
    text = (BUNDLED / "internal_model_rejection.toml").read_text().replace("zeta_deg_s = [3.0, 0.0, 0.0]",
                                                                          "zeta_deg_s = [1e6, 0.0, 0.0]")
    (tmp_path / "s.toml").write_text(text.replace("duration = 60.0", "duration = 0.2"))
    assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "-o", str(tmp_path)]) == EXIT_CONFIG
    err = capsys.readouterr().err
    assert "internal_model.torque.zeta_deg_s: 1e+06 deg/s is too fast" in err, err


def test_a_sinusoids_declared_bound_is_checked_against_its_exact_peak():
    """|bias + a sin| peaks at sin = +-1 (convex): bias 3 N and amplitude 4 N along x reach
    7 N, so max_force = 6 does not hold; 7 does."""
    wrench = '[[disturbance]]\ntype = "sinusoid"\nfrequency_hz = 0.5\nforce_amplitude = [4.0, 0, 0]\n' \
             'bias_force = [3.0, 0, 0]\n'
    with pytest.raises(ConfigError, match=r"max_force: the declared bound 6 is below the wrench's own peak 7"):
        parse_scenario(BASE + wrench + "max_force = 6.0\n", "s.toml")
    parse_scenario(BASE + wrench + "max_force = 7.0\n", "s.toml")
