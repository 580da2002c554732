"""Regressions of the session-7 fuzz findings (issue 7): each test fails on the code
before (d1bc958). The library-argument checks of the control layer are in
tests/test_entry_checks_control.py; the damaged stores in tests/test_store_damage.py."""

import re
from pathlib import Path

import numpy as np
import pytest

import auvtrack as A
from auvtrack.cli import EXIT_CONFIG, EXIT_IO, main
from auvtrack.errors import AuvtrackError, ConfigError, DimensionError, ParameterError, ResultFileError
from auvtrack.sim.scenario import build_run, parse_scenario

from scenario_text import station_keeping_text  # tests/scenario_text.py

BASE = station_keeping_text(0.2)
BUNDLED = Path(__file__).resolve().parents[1] / "src" / "auvtrack" / "scenarios"


def _error(text, exc=ConfigError) -> str:
    with pytest.raises(exc) as info:
        build_run(parse_scenario(text, "s.toml"))
    return str(info.value)


# -- scenario files ------------------------------------------------------------------------
@pytest.mark.parametrize("rate, what", [("0.0", "expected a positive number"), ("-1.0", "expected a positive number"),
                                        ("5e-324", "period inf s"), ("1e308", "period 1e-308 s")])
def test_control_rate_is_checked_by_its_key(tmp_path, capsys, rate, what):
    """0 Hz was a ZeroDivisionError traceback (exit 1); 5e-324 Hz blamed simulation.dt."""
    (tmp_path / "s.toml").write_text(BASE + f"control_rate_hz = {rate}\n")
    assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "-o", str(tmp_path)]) == EXIT_CONFIG
    err = capsys.readouterr().err
    assert "simulation.control_rate_hz: expected" in err and what in err and "Traceback" not in err, err
    assert "Value error" not in err and not list(tmp_path.glob("*.nc"))


@pytest.mark.parametrize("kind", ["euler_pid", "quaternion", "sliding_mode", "open_loop"])
def test_a_rival_controller_runs_with_an_observer(kind):
    """check_vbar_weights asked a rival (no V, so no V_bar) for geometric gains: exit 2."""
    text = BASE.replace("[controller]\n", f'[controller]\ntype = "{kind}"\n') + \
        '[rejection]\ntype = "observer"\nk_F = 1.0\nk_T = 1.0\n'
    run = build_run(parse_scenario(text, "s.toml"))
    res = A.simulate(run.plant, run.controller, run.trajectory, run.initial, 0.1, compensator=run.compensator)
    assert res.status == "completed" and np.all(np.isnan(res.V_bar))


def test_flips_and_steps_that_the_run_cannot_show_are_refused():
    flip = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                        'type = "flip"\nposition = [0.0, 0.0, 2.0]\nangle_deg = ANGLE\nduration = 0.1\nt_start = START')
    assert "trajectory.t_start: expected a start time below simulation.duration = 0.2 s" in _error(
        flip.replace("ANGLE", "180.0").replace("START", "5.0"))
    msg = _error(flip.replace("ANGLE", "1e6").replace("START", "0.0"), AuvtrackError)
    assert msg.startswith("trajectory.angle_deg: 1e+06 deg in 0.1 s is one turn every") and "per turn" in msg, msg
    build_run(parse_scenario(flip.replace("ANGLE", "720.0").replace("START", "0.05"), "s.toml"))  # 2 turns, 20 steps
    steps = BASE + '[[disturbance]]\ntype = "steps"\nsteps = [{t = 0.1, force = [1.0, 0, 0]}, {t = 0.5}]\n'
    assert _error(steps).startswith("disturbance[0].steps[1].t: expected a step time below simulation.duration")


def test_noise_that_the_open_loop_controller_never_reads_is_refused():
    text = BASE.replace("[controller]\n", '[controller]\ntype = "open_loop"\n') + \
        "[noise]\nposition_std = [0.01, 0.01, 0.01]\nseed = 1\n"
    assert _error(text).startswith("noise: the open-loop controller does not read the measurement")
    # compare names its controllers and runs the feedback laws with the same noise
    build_run(parse_scenario(text, "s.toml"), controller_type="geometric")


def test_thruster_far_away_and_massless_vehicle_are_named(tmp_path):
    from auvtrack.actuators import ThrusterLayout

    with pytest.raises(ParameterError, match=r"thruster 0 position: expected within 1000 m"):
        ThrusterLayout(positions=[[1e308, 0, 0]] + [[0, 0, 0]] * 5, directions=np.eye(6, 3).tolist(),
                       thrust_min=[-1] * 6, thrust_max=[1] * 6)
    veh = A.load_vehicle("bluerov2_heavy")
    import dataclasses

    with pytest.raises(ParameterError, match=r"radius of gyration sqrt\(J/m\) = inf m"):
        dataclasses.replace(veh, mass=5e-324)


# -- studies ---------------------------------------------------------------------------------
STUDY = """
[study]
name = "st"
runs = 2
chunk_size = 2
@META@
[base]
scenario = "station_keeping"
[base.simulation]
duration = 0.2
dt = 0.01
@BASE@
"""


@pytest.mark.parametrize("extra, base_extra, message", [
    ("", "[[vary]]\nparameter = \"simulation.dt\"\ndistribution = \"grid\"\nvalues = [0.003]\n",
     "base (grid cell 0): simulation.dt: expected a step that divides the control period"),
    ("attitude_tolerance_deg = 1e308\n", "", "study.attitude_tolerance_deg"),
    ("attitude_tolerance_deg = 180.0\n", "", "study.attitude_tolerance_deg"),
    ("position_tolerance = 1e300\n", "", "study.position_tolerance"),
    ("", "[base.output]\nresults = \"x.nc\"\n", "base.output: a study writes only its store"),
    ("", "[base.controller]\ntype = \"euler_pid\"\n[saddles]\n", "saddles: the saddles of Lemma 1"),
])
def test_study_nonsense_is_refused_before_any_run(extra, base_extra, message):
    from auvtrack.studies.study import parse_study

    text = STUDY.replace("@META@\n", extra).replace("@BASE@\n", base_extra)
    with pytest.raises(ConfigError) as info:
        parse_study(text, "st.toml")
    assert message in str(info.value), str(info.value)


# -- results -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def result():
    veh = A.load_vehicle("bluerov2_heavy")
    ctrl = A.GeometricController(veh, A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20))
    from auvtrack.trajectories import StationKeeping

    return A.simulate(veh, ctrl, StationKeeping(np.zeros(3)), A.VehicleState.make(p_n=[0.5, 0, 0]), 0.2)


def test_result_indexing_keeps_time_order_and_range(result):
    n = len(result.t)
    for key, exc in [([10 ** 6], ParameterError), ([-n - 1], ParameterError), ([3, 1], ParameterError),
                     ([2, 2], ParameterError), (slice(0, 3, 0), ParameterError), (slice(None, None, -1), ParameterError),
                     (slice(0.5, 2), ConfigError), ([[0, 1]], ConfigError)]:
        with pytest.raises(exc):
            result[key]
    assert np.array_equal(result[[-1]].t, result.t[-1:]) and np.array_equal(result[::2].t, result.t[::2])


@pytest.mark.parametrize("update, message", [
    (dict(dt="fast"), "metadata['dt']: expected a number"), (dict(duration=-1.0), "non-negative"),
    (dict(vehicle=None), "metadata['vehicle']: expected text"), (dict(note=b"x"), "expected None, a bool"),
    (dict(note=np.arange(3)), "expected None, a bool"), (dict(note=10 ** 30), "within int64"),
    (dict(note="a\0b"), "NUL")])
def test_metadata_that_a_file_cannot_give_back_is_refused(result, update, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        result.with_metadata(**update)


def test_with_metadata_rebuilds_info_and_round_trips(result, tmp_path):
    from auvtrack.sim import SimulationResult

    r = result.with_metadata(dt=0.01, note="n", seed=np.int64(3), flag=True)
    assert r.info.dt == 0.01 and r.metadata["seed"] == 3 and type(r.metadata["seed"]) is int
    r.save(tmp_path / "r.nc")
    back = SimulationResult.load(tmp_path / "r.nc")
    assert back.info.dt == r.info.dt and {k: back.metadata[k] for k in ("note", "seed", "flag")} == \
        {"note": "n", "seed": 3, "flag": True}


# -- library messages ----------------------------------------------------------------------------
def test_messages_name_the_argument_given():
    from auvtrack.control import SaturatedPotential
    from auvtrack.control.baselines import EulerPIDController
    from auvtrack.geometry import cross
    from auvtrack.trajectories import helix_with_attitude

    with pytest.raises(ParameterError, match=r"^speed / radius: 0.4 m/s on a radius of 5e-324 m"):
        helix_with_attitude(radius=5e-324)
    with pytest.raises(AuvtrackError, match=r"^pole_att: expected a pole in \[0.0001, 10000\]"):
        EulerPIDController.default_gains(A.load_vehicle("bluerov2_heavy"), pole_att=5e-324)
    with pytest.raises(AuvtrackError, match=r"for_force_bound.force: 5e-324 N"):
        SaturatedPotential.for_force_bound(5e-324, 20.0)
    with pytest.raises(DimensionError, match=r"cross: a: expected shape \(\.\.\., 3\), got \(2, 4\)"):
        cross(np.ones((2, 4)), np.ones((2, 4)))  # the 4th column had been dropped silently
    with pytest.raises(DimensionError, match=r"do not broadcast"):
        cross(np.ones((2, 3)), np.ones((3, 3)))


@pytest.mark.parametrize("kind", ["euler_pid", "quaternion", "sliding_mode", "open_loop"])
def test_rival_rate_bounds_check_plant_and_speed(kind):
    from auvtrack.control.baselines import CONTROLLERS

    veh = A.load_vehicle("bluerov2_heavy")
    ctl = CONTROLLERS[kind].default_gains(veh)
    assert ctl.rate_bound(veh, 1.0) > 0
    with pytest.raises(ConfigError, match=r"rate_bound: plant: expected a VehicleParams"):
        ctl.rate_bound(None)
    with pytest.raises(ParameterError, match=r"rate_bound: speed_scale"):
        ctl.rate_bound(veh, 10 ** 400)


def test_compensator_methods_check_their_arguments():
    import auvtrack.control as C
    import auvtrack.disturbances as D

    veh = A.load_vehicle("bluerov2_heavy")
    im = D.InternalModel(D.ConingChannel(P=np.eye(3) * 0.01, estimate0=[5.0, -3.0, 2.0]),
                         D.ConingChannel(P=1.0, estimate0=[0, 0, 0.2], eps=0.05, name="torque"))
    Z3, E3 = np.zeros(3), np.eye(3)
    for comp in (C.PaperRejection(im), C.ObserverCompensation(C.MomentumObserver(veh, 2.0, 2.0))):
        xi = comp.initial_state(Z3, E3, Z3, Z3)
        name = type(comp).__name__
        with pytest.raises(DimensionError, match=rf"{name}.derivative: xi: expected shape \({comp.size},\)"):
            comp.derivative(0.0, xi[:-1], Z3, E3, Z3, Z3, Z3, Z3)
        with pytest.raises(ConfigError, match=rf"{name}.output: t"):
            comp.output(None, xi, Z3, E3, Z3, Z3)
        with pytest.raises(ConfigError, match=r"vbar_weights: gains: expected a GeometricGains"):
            comp.vbar_weights(None)
    for call in (lambda: im.force.rates(None, Z3), lambda: im.force.from_eta(None),
                 lambda: im.force.ellipsoid_ratio([np.nan, 0, 0])):
        with pytest.raises(AuvtrackError, match=r"^force\."):
            call()


# -- the report folder -------------------------------------------------------------------------
def test_report_folder_checks_name_the_argument_and_keep_foreign_files(tmp_path):
    from auvtrack.report import MARKER, check_output_folder
    from auvtrack.report.build import _write_marker

    (tmp_path / "f").write_text("x")
    with pytest.raises(ResultFileError, match=r"^out: "):
        check_output_folder(tmp_path / "f")
    with pytest.raises(ResultFileError, match=r"^--out: "):
        check_output_folder(tmp_path / "f", "--out")
    fake = tmp_path / "fake"
    (fake / MARKER).mkdir(parents=True)  # a folder named like the marker is no report
    (fake / "notes.txt").write_text("mine")
    with pytest.raises(ResultFileError, match="is not an auvtrack report"):
        check_output_folder(fake)
    old = tmp_path / "old"
    old.mkdir()
    (old / "report.html").write_text("r")
    _write_marker(old)
    assert check_output_folder(old) == old  # a report as written
    (old / "notes.txt").write_text("mine")
    with pytest.raises(ResultFileError, match="holds 1 file\\(s\\) the report did not write"):
        check_output_folder(old)


# -- results files given to the readers ---------------------------------------------------------
def _damaged(result, tmp_path, edit) -> Path:
    import json

    import netCDF4

    f = tmp_path / "r.nc"
    result.save(f)
    with netCDF4.Dataset(str(f), "a") as d:
        edit(d, json)
    return f


@pytest.mark.parametrize("edit, message", [
    (lambda d, json: d["time"].__setitem__(3, np.nan), "time: expected finite, strictly increasing"),
    (lambda d, json: d["time"].__setitem__(3, float(d["time"][2])), "time: expected finite, strictly increasing"),
    (lambda d, json: d.setncattr("status", "exploded"), "attribute status: expected one of"),
    (lambda d, json: d.setncattr("metadata_json", json.dumps({"dt": "x"})), "metadata['dt']: expected a number"),
    (lambda d, json: d.setncattr("metadata_json", json.dumps({"vehicle": 5})), "metadata['vehicle']: expected text"),
])
def test_every_reader_refuses_the_same_bad_file(result, tmp_path, capsys, edit, message):
    """read_result checked ``time`` only on the samples it kept (max_points), so ``plot``
    drew a file ``animate`` refused; ``status`` and the metadata were not checked at all."""
    from auvtrack.io import read_result

    f = _damaged(result, tmp_path, edit)
    for kw in ({}, {"max_points": 5}):
        with pytest.raises(ResultFileError, match=re.escape(message)):
            read_result(f, **kw)
    for cmd in (["plot", str(f), "-o", str(tmp_path / "p.png")], ["plot", str(f), "--3d", "-o", str(tmp_path / "q.png")]):
        assert main(cmd) == 4
        assert message in capsys.readouterr().err
    assert not list(tmp_path.glob("*.png"))


def test_positions_beyond_the_plot_range_are_left_out_like_inf(result, tmp_path, capsys):
    """+-1e308 m: animate had printed a traceback (axis limits -inf, inf), plot --3d blamed
    its own output ('arange: cannot compute length')."""
    def edit(d, json):
        p = d["p_n"][:]
        d["p_n"][:] = np.where(np.arange(p.shape[0])[:, None] % 2 == 0, 1e308, -1e308)

    f = _damaged(result, tmp_path, edit)
    for cmd in (["plot", str(f), "-o", str(tmp_path / "p.png")], ["plot", str(f), "--3d", "-o", str(tmp_path / "q.png")],
                ["animate", str(f), "-o", str(tmp_path / "a.gif"), "--every", "10", "-q"]):
        assert main(cmd) == 0, capsys.readouterr().err
    assert (tmp_path / "q.png").stat().st_size > 0 and (tmp_path / "a.gif").stat().st_size > 0


# -- the second fuzz run of the library API ------------------------------------------------------
def test_second_api_run_findings():
    import dataclasses

    import auvtrack.control as C
    import auvtrack.disturbances as D
    from auvtrack import validation as V
    from auvtrack.integrators import integrate_reference
    from auvtrack.sim import RunInfo

    lam, s = 20.0, 1.0
    assert C.SaturatedPotential(s).gradient_bound(lam * np.eye(3), 1e308) == pytest.approx(np.sqrt(lam) * s)  # overflow
    assert C.SaturatedPotential(s).gradient_bound(lam * np.eye(3), 2.0) == pytest.approx(lam * 2 / np.sqrt(81.0))
    with pytest.raises(ParameterError, match=r"LogShaping.dphi: s: expected the argument tr\(K - KQ\) >= 0"):
        C.LogShaping().dphi(-1.0)  # ZeroDivisionError
    field = lambda t, R, z: (np.array([0.0, 0.0, 0.1]), np.zeros(0))  # noqa: E731
    t, R, z = integrate_reference(field, 0.0, np.eye(3), [], 1.0)  # an empty state: a reshape error
    assert z.shape == (len(t), 0) and np.allclose(R[-1], A.geometry.exp_so3([0, 0, 0.1]), atol=1e-8)
    with pytest.raises(ParameterError, match=r"\|t\| <= 1e\+12"):
        integrate_reference(field, 0.0, np.eye(3), [], 1e308)  # 34 s until the evaluation cap
    with pytest.raises(DimensionError, match=r"field: expected \(omega \(3,\), dz \(0,\)\)"):
        integrate_reference(lambda t, R, z: (np.zeros(3), np.zeros(2)), 0.0, np.eye(3), [], 1.0)
    ch = D.ConingChannel(P=np.eye(3) * 0.01, estimate0=[5.0, -3.0, 2.0])
    with pytest.raises(ValueError, match="read-only"):
        ch.sqrtP[...] = 0  # had changed the channel's closed form
    for call, match in [(lambda: RunInfo(bounds=None), "RunInfo.bounds"), (lambda: RunInfo(dt="x"), "RunInfo.dt"),
                        (lambda: A.load_vehicle("bluerov2_heavy").replace(nope=1), "VehicleParams.replace: nope"),
                        (lambda: V.spd_matrix("x", np.eye(3), semi=np.ones(2)), "semi"),
                        (lambda: V.as_text("x", "a", nonempty=np.ones(2)), "nonempty"),
                        (lambda: V.shaped_array("x", [1, 2], shape=np.array([2, 0])), "shape"),
                        (lambda: V.shaped_array("x", [1, 2], (2,), finite=np.ones(2)), "finite"),
                        (lambda: V.readonly(1 + 0j), "readonly"), (lambda: V.readonly(10 ** 400), "readonly")]:
        with pytest.raises(ConfigError, match=match):
            call()
    with pytest.raises(ConfigError, match=r"expected a time in \[1e\+400|expected a time in \[1000"):
        V.check_time("t", 1.0, 10 ** 400, 2.0)


def test_result_replace_and_thruster_use_name_the_bad_keyword(result):
    import dataclasses

    from auvtrack.sim.result import ThrusterUse

    with pytest.raises(ConfigError, match=r"SimulationResult.replace: foo: not a result variable"):
        result.replace(foo=1)
    with pytest.raises(AttributeError):  # as it always was
        result.replace(t=result.t)
    tu = ThrusterUse(("a", "b"), (1.0, 2.0), (-1.0, 0.0), (5.0, 5.0), (-5.0, -5.0), 0.0, 0.4)
    for change, match in [(dict(saturated_fraction=None), "saturated_fraction"), (dict(saturated_fraction=2.0), r"\[0, 1\]"),
                          (dict(peak_forward=(1.0,)), "peak_forward: expected 2 real numbers"), (dict(names="ab"), "names")]:
        with pytest.raises(ConfigError, match=match):
            dataclasses.replace(tu, **change)


def test_a_results_file_without_thruster_names_is_refused_by_every_reader(tmp_path, capsys):
    from auvtrack.io import read_result
    from auvtrack.sim import SimulationResult

    src = tmp_path / "full.nc"  # a short run of the default vehicle, which has 8 thrusters
    (tmp_path / "s.toml").write_text(BASE)
    assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "--results", str(src)]) == 0
    capsys.readouterr()
    import xarray as xr

    ds = xr.open_dataset(src).load()
    ds.drop_vars("thruster").to_netcdf(tmp_path / "nonames.nc")
    f = tmp_path / "nonames.nc"
    with pytest.raises(ResultFileError, match=r"missing variable 'thruster' \(the names of the 8 thrusters"):
        read_result(f)
    with pytest.raises(ResultFileError, match=r"missing variable 'thruster'"):
        SimulationResult.load(f)
    for cmd in (["plot", str(f), "-o", str(tmp_path / "p.png")], ["plot", str(f), "--3d", "-o", str(tmp_path / "q.png")],
                ["animate", str(f), "-o", str(tmp_path / "a.gif"), "--every", "10", "-q"]):
        assert main(cmd) == 4
        assert "missing variable 'thruster'" in capsys.readouterr().err


def test_the_provisional_handler_copes_with_a_half_imported_atomic_module(monkeypatch):
    """A signal while auvtrack.io.atomic was being imported: the console handler read
    atomic.SIGNALS from the half-initialised module (AttributeError traceback, exit 1)."""
    import sys
    import types

    from auvtrack import console

    half = types.ModuleType("auvtrack.io.atomic")  # no SIGNALS yet
    monkeypatch.setitem(sys.modules, "auvtrack.io.atomic", half)
    ended = []
    monkeypatch.setattr(console.os, "_exit", lambda code: ended.append(code))
    monkeypatch.setattr(console.os, "write", lambda fd, data: None)
    import signal

    console._end_at_once(signal.SIGINT, None)
    assert ended == [130]


# -- the second fuzz run of scenario files --------------------------------------------------------
@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                         'type = "helix_attitude"\nradius = 1e308'), "trajectory.radius"),
    (lambda t: t.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                         'type = "figure_eight"\nperiod = 1e308'), "trajectory.period"),
    (lambda t: t + '[[disturbance]]\ntype = "tether"\ndiameter = 0.01\nlength = 1e30\nmax_speed = 1.0\n',
     "disturbance[0].length"),
    (lambda t: t + '[[disturbance]]\ntype = "sinusoid"\nfrequency_hz = 0.1\n', "every force and torque of this wrench"),
    (lambda t: t + '[[disturbance]]\ntype = "sinusoid"\nforce_amplitude = [1.0, 0, 0]\nfrequency_hz = 0.0\n',
     "disturbance[0].frequency_hz"),
    (lambda t: t + '[[disturbance]]\ntype = "constant"\n', "every force and torque"),
    (lambda t: t + '[[disturbance]]\ntype = "steps"\nsteps = [{t = 0.0}]\n', "every force and torque"),
    (lambda t: t + '[current]\ntype = "constant"\nvelocity = [0.0, 0.0, 0.0]\n', "current.velocity: [0, 0, 0]"),
    (lambda t: t + '[current]\ntype = "constant"\nvelocity = [0.2, 0.1, 0.0]\nmax_speed = 0.01\n',
     "current.max_speed: the declared bound 0.01 m/s is below"),
    (lambda t: t + '[current]\ntype = "depth_profile"\ndepths = [0.0, 10.0]\nvelocities = [[0.3, 0, 0], [0.1, 0, 0]]\n'
                   'max_speed = 0.001\n', "current.max_speed: the declared bound 0.001"),
    (lambda t: t.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                         'type = "flip"\nangle_deg = 0.0\nduration = 0.1'), "trajectory.angle_deg: 0 deg is no flip"),
    (lambda t: t.replace("[controller]\n", "[controller.sliding_mode]\nlambda_poss = 1.0\n[controller]\n"),
     "controller.sliding_mode.lambda_poss: unknown key"),
    (lambda t: t + '[actuators]\nallocation = "pseudo_inverse"\ntorque_weight = 2.0\n', "actuators.torque_weight"),
    (lambda t: t.replace('[trajectory]\ntype = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                         '[trajectory]\ntype = "csv"\nfile = ""'), "trajectory.file: expected a file name, got ''"),
])
def test_second_scenario_run_findings(tmp_path, capsys, edit, message):
    (tmp_path / "s.toml").write_text(edit(BASE))
    assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "-o", str(tmp_path)]) == EXIT_CONFIG
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and "(got {" not in err, err
    assert not list(tmp_path.glob("*.nc"))


def test_a_100_kb_vehicle_name_is_a_file_error(tmp_path, capsys):
    """A name no system can look up: exit 4 since session 11 (a file error found while the
    run is built keeps its code; it had been 2, and trajectory.file's had been 4)."""
    (tmp_path / "s.toml").write_text(BASE.replace('[scenario]', '[vehicle]\nname = "' + "x" * 100_000 + '"\n[scenario]'))
    assert main(["run", str(tmp_path / "s.toml"), "-q", "--no-figure", "-o", str(tmp_path)]) == EXIT_IO
    err = capsys.readouterr().err
    assert "vehicle.name 'xxx" in err and "at most 255 bytes" in err and "Traceback" not in err, err
    assert not list(tmp_path.glob("*.nc"))


def test_b_amplitude_is_a_rate_checked_against_the_step():
    text = (BUNDLED / "internal_model_rejection.toml").read_text()
    assert "[[disturbance]]" in text
    text = re.sub(r"duration = [0-9.]+", "duration = 0.2", text)
    assert text.count("b_amplitude = 0.3") == 1
    text = text.replace("b_amplitude = 0.3", "b_amplitude = 1e30")
    msg = _error(text, AuvtrackError)
    assert "b_amplitude: |b| = 1e+30 1/s" in msg and "<= 20 1/s" in msg, msg


def test_compare_and_sweep_never_overwrite_their_inputs(tmp_path, capsys):
    """compare's <name>_compare.csv / .png and sweep's <name>.png had replaced the scenario,
    the track or the study file of the same name (exit 0)."""
    (tmp_path / "t_compare.csv").write_text(BASE)  # a scenario named like compare's table
    assert main(["compare", str(tmp_path / "t_compare.csv"), "--no-figure", "--controllers", "geometric",
                 "-o", str(tmp_path)]) == EXIT_CONFIG
    assert "table" in capsys.readouterr().err and (tmp_path / "t_compare.csv").read_text() == BASE
    study = STUDY.replace("@META@\n", "").replace("@BASE@\n", "").replace('name = "st"', 'name = "st"')
    (tmp_path / "st.png").write_text(study)
    assert main(["sweep", str(tmp_path / "st.png"), "--scheduler", "serial", "-q", "-o", str(tmp_path)]) == EXIT_CONFIG
    assert "is a file this run reads" in capsys.readouterr().err and (tmp_path / "st.png").read_text() == study
    assert not list(tmp_path.glob("*.zarr"))


# -- the third fuzz run of the library API ---------------------------------------------------------
def test_third_api_run_findings(result, tmp_path):
    from auvtrack.io import write_pieces
    from auvtrack.plotting import animate
    from auvtrack.sim import SimulationResult
    from auvtrack.sim.compare import ComparisonRow, compare_controllers
    from auvtrack.sim.scenario import build_run, bundled_scenario_path, load_scenario, run_scenario
    from auvtrack.studies import load_study, run_study

    sc = load_scenario("station_keeping")
    for call, match in [
        (lambda: run_scenario(None), "run_scenario: sc: expected a Scenario"),
        (lambda: build_run("line.toml"), "build_run: sc: expected a Scenario"),
        (lambda: bundled_scenario_path(None), "bundled_scenario_path: name"),
        (lambda: run_scenario(sc, controller_type=0), "controller_type: expected None or one of"),
        (lambda: run_scenario(sc, controller_type=["geometric"]), "controller_type"),
        (lambda: run_scenario(sc, ideal_actuation="no"), "ideal_actuation: expected true or false"),
        (lambda: run_scenario(sc, progress=int), "progress: expected a callable progress(fraction) or None, got the class"),
        (lambda: compare_controllers(sc, None), "compare_controllers: controllers"),
        (lambda: compare_controllers(sc, ["geometric"], progress="x"), "compare_controllers: progress"),
        (lambda: ComparisonRow.from_result("g", None), "from_result: res"),
        (lambda: write_pieces([result], tmp_path / "w.nc", observe=SimulationResult), "got the class SimulationResult"),
        (lambda: animate(result, tmp_path / "a.gif", progress=int), "got the class int"),
        (lambda: animate(result, tmp_path / "a.gif", dpi=10 ** 400), "dpi"),
        (lambda: run_study(load_study("almost_global"), tmp_path, scheduler=0, runs=2), "scheduler: expected None"),
        (lambda: A.simulate(result.plant if False else A.load_vehicle("bluerov2_heavy"),
                            A.GeometricController(A.load_vehicle("bluerov2_heavy"),
                                                  A.GeometricGains(K=[2, 3, 4], L_nu=40, L_omega=4, N=20)),
                            __import__("auvtrack.trajectories", fromlist=["x"]).StationKeeping(np.zeros(3)),
                            A.VehicleState.make(), 0.3, control_rate=1e308),
         "simulation.control_rate_hz: expected a control period 1/rate between dt"),
    ]:
        with pytest.raises(ConfigError, match=re.escape(match)):
            call()
    assert not list(tmp_path.iterdir())  # nothing written by a refused call


# -- the third fuzz run of scenario files ----------------------------------------------------------
def test_third_scenario_run_findings():
    from auvtrack.studies.study import parse_study

    centred = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                           'type = "circle"\ncenter = [0.0, 0.0, 2e6]\nradius = 2.0\nspeed = 0.5')
    assert "trajectory.center[2]" in _error(centred)  # it had run and ended "diverged" at the first step
    wp = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                      'type = "waypoints"\npositions = [[0, 0, 2], [5, 0, 2], [5, 5, 2]]\nspeeds = [2.0, 0.2]')
    assert "trajectory.speeds: leg 0's 2 m/s is above max_speed = 0.5 m/s" in _error(wp)
    grid = STUDY.replace("@META@\n", "").replace("@BASE@\n", '[[vary]]\nparameter = "controller.N"\n'
                                                              'distribution = "grid"\nvalues = [10.0, 10.0]\n')
    with pytest.raises(ConfigError, match=r"vary\[0\]\.values\[1\]: 10\.0 is given twice"):
        parse_study(grid, "st.toml")


def test_gauss_markov_step_and_yaw_rate_are_checked_against_the_run():
    gm = BASE + ('[current]\ntype = "gauss_markov"\nseed = 1\nstep = STEP\n[current.speed]\nmean = 0.2\n'
                 'sigma = 0.05\nmu = 0.1\nmin = 0.0\nmax = 0.5\n')
    assert _error(gm.replace("STEP", "1e5")).startswith("current.step: 100000 s is not shorter than")
    assert "expected at most 1e+06" in _error(gm.replace("STEP", "1e-7"))
    build_run(parse_scenario(gm.replace("STEP", "0.05"), "s.toml"))
    wp = BASE.replace('type = "station_keeping"\nposition = [0.0, 0.0, 2.0]',
                      'type = "waypoints"\npositions = [[0, 0, 2], [5, 0, 2], [5, 5, 2]]\nmax_yaw_rate_deg_s = 1e-9')
    assert "trajectory.max_yaw_rate_deg_s" in _error(wp)  # had blamed "trajectory: dt"
