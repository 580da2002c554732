"""The closed loop's seams (issue 6): controller selection, actuators in the loop, the result
schema in files, comparisons, the bounded law against thruster limits, and edge reports."""

from __future__ import annotations

import numpy as np
import pytest

from auvtrack import GeometricController, GeometricGains, VehicleState, load_vehicle, simulate
from auvtrack.actuators import IdealActuation, thrusters_from_vehicle
from auvtrack.errors import ConfigError, ParameterError
from auvtrack.schema import RESULT_VARIABLES
from auvtrack.sim.result import SimulationResult
from auvtrack.sim.scenario import load_scenario, parse_scenario, run_scenario
from auvtrack.trajectories import StationKeeping

GAINS = GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30, L_omega=1.5, N=15)


@pytest.fixture(scope="module")
def rov():
    return load_vehicle("bluerov2_heavy")


@pytest.fixture(scope="module")
def saturating_run(rov):
    """Station keeping from 8 m off with the thrusters: the demand exceeds their reach."""
    ctrl = GeometricController(rov, GAINS)
    x0 = VehicleState.make(p_n=[6.0, -5.0, 0.0])
    return simulate(rov, ctrl, StationKeeping(np.zeros(3), np.eye(3)), x0, 10.0,
                    actuators=thrusters_from_vehicle(rov))


def test_thrusters_in_the_loop_never_exceed_limits_and_apply_what_they_produce(rov, saturating_run):
    res = saturating_run
    hi, lo = res.thrusters["thrust_max"], res.thrusters["thrust_min"]
    assert res.thrust.shape == (len(res.t), 8)
    assert np.all(res.thrust <= hi + 1e-9) and np.all(res.thrust >= lo - 1e-9)
    # the applied wrench is the configuration matrix times the thrust (first-order lag included)
    act = thrusters_from_vehicle(rov)
    for k in (0, len(res.t) // 3, -1):
        f, tq = act.wrench(res.thrust[k])
        assert np.allclose(f, res.force_b[k], atol=1e-9) and np.allclose(tq, res.torque_b[k], atol=1e-9)
    use = res.summary().thrusters
    assert use.demand_exceeded and 0 < use.saturated_fraction < 1 and use.peak_use == pytest.approx(1.0, abs=1e-9)
    # where not saturated, the commands reproduce the demand exactly (allocation is exact)
    k = int(np.nonzero(res.saturated < 0.5)[0][-1])
    cmd = act.command(res.force_demand_b[k], res.torque_demand_b[k])
    f, tq = act.wrench(cmd)
    assert np.allclose(f, res.force_demand_b[k], atol=1e-9) and np.allclose(tq, res.torque_demand_b[k], atol=1e-9)


def test_ideal_actuation_applies_the_demand_exactly(rov):
    ctrl = GeometricController(rov, GAINS)
    res = simulate(rov, ctrl, StationKeeping(np.zeros(3), np.eye(3)), VehicleState.make(p_n=[1.0, 0, 0]), 2.0,
                   actuators=IdealActuation())
    assert np.array_equal(res.force_b, res.force_demand_b) and np.array_equal(res.torque_b, res.torque_demand_b)
    assert res.thrust.shape == (len(res.t), 0) and res.summary().thrusters is None


def test_observer_does_not_mistake_saturation_for_a_disturbance(rov, saturating_run):
    """No disturbance acts: the observer sees the APPLIED wrench, so while the thrusters
    saturate its estimate stays at zero (an observer fed the demand would 'see' the gap)."""
    from auvtrack.control import MomentumObserver, ObserverCompensation

    comp = ObserverCompensation(MomentumObserver(rov, 3.0, 3.0))
    res = simulate(rov, GeometricController(rov, GAINS), StationKeeping(np.zeros(3), np.eye(3)),
                   VehicleState.make(p_n=[6.0, -5.0, 0.0]), 10.0, actuators=thrusters_from_vehicle(rov),
                   compensator=comp)
    assert res.summary().thrusters.saturated_fraction > 0.02
    gap = np.linalg.norm(res.force_demand_b - res.force_b, axis=1).max()
    assert gap > 20.0  # N: the saturation is large
    # what remains is the digital observer's sampling error (measurement held over 10 ms while
    # the lagged thrust moves), about 1 % of the gap it would otherwise report
    assert np.abs(res.phi_comp).max() < 0.02 * gap and np.abs(res.tau_comp).max() < 0.05
    assert np.abs(res.phi_u).max() < 1e-6 * gap  # and nothing is lumped into phi_u either


def test_results_file_carries_thrust_and_limits(saturating_run, tmp_path):
    import xarray as xr

    path = saturating_run.save(tmp_path / "run.nc")
    with xr.open_dataset(path) as ds:
        assert ds["thrust"].dims == ("time", "thruster") and ds["thrust"].attrs["units"] == "N"
        assert ds["thrust_max"].dims == ("thruster",) and float(ds["thrust_max"][0]) == pytest.approx(51.5)
        assert float(ds["thrust_min"][0]) == pytest.approx(-40.2)
        for name in ("force_demand_b", "torque_demand_b", "force_b", "torque_b", "saturated"):
            assert name in ds and ds[name].attrs["units"] == RESULT_VARIABLES[name].unit
        assert list(ds["thruster"].values) == list(saturating_run.thrusters["names"])
    back = SimulationResult.load(path)
    for name in RESULT_VARIABLES:
        assert np.array_equal(getattr(back, name), getattr(saturating_run, name), equal_nan=True), name
    assert back.thrusters["names"] == saturating_run.thrusters["names"]


def test_every_schema_variable_is_an_attribute(saturating_run):
    for name in RESULT_VARIABLES:
        assert getattr(saturating_run, name).shape[0] == len(saturating_run.t)
    with pytest.raises(AttributeError, match="no variable"):
        saturating_run.no_such_variable
    with pytest.raises(AttributeError):
        saturating_run.status = "x"


SHORT = """
[scenario]
name = "t"
[trajectory]
type = "station_keeping"
[controller]
type = "{ctype}"
K = [1.0, 1.5, 2.0]
L_nu = 30.0
L_omega = 1.5
N = 15.0
{extra}
[initial]
position = [0.5, 0.0, 0.0]
[simulation]
duration = 2.0
"""


@pytest.mark.parametrize("ctype", ["geometric", "euler_pid", "quaternion", "sliding_mode", "open_loop"])
def test_scenario_selects_each_controller(ctype):
    res = run_scenario(parse_scenario(SHORT.format(ctype=ctype, extra="")))
    assert res.status == "completed" and res.metadata["controller"].split()[0].lower().startswith(ctype.split("_")[0][:4])
    assert np.isnan(res.V).all() == (ctype != "geometric")
    if ctype != "open_loop":  # feedback closes the 0.5 m offset
        assert res.position_error[-1] < 0.5


def test_rival_gain_overrides_and_unknown_keys():
    sc = parse_scenario(SHORT.format(ctype="euler_pid", extra="[controller.euler_pid]\nkp_pos = [40.0, 40.0, 40.0]"))
    assert "40" in run_scenario(sc).metadata["controller"]
    with pytest.raises(ConfigError, match=r"controller\.euler_pid\.kp: unknown key; expected one of"):
        run_scenario(parse_scenario(SHORT.format(ctype="euler_pid", extra="[controller.euler_pid]\nkp = 1.0")))


def test_printed_variant_from_the_scenario():
    sc = parse_scenario(SHORT.format(ctype="geometric", extra='variant = "printed"\nprinted = ["morse_sign"]'))
    assert "morse_sign" in run_scenario(sc).metadata["controller"]
    with pytest.raises(ConfigError, match="controller.printed"):
        run_scenario(parse_scenario(SHORT.format(ctype="geometric", extra='variant = "printed"')))
    with pytest.raises(ConfigError, match="controller.printed"):
        parse_scenario(SHORT.format(ctype="geometric", extra='variant = "printed"\nprinted = ["typo"]'))


def test_bounded_law_keeps_the_large_error_flip_within_the_thrusters():
    plain = run_scenario(load_scenario("large_error_flip")).summary()
    bounded = run_scenario(load_scenario("large_error_flip_bounded")).summary()
    assert plain.thrusters.saturated_fraction > 0.03 and plain.peak_force_demand > 200
    assert bounded.thrusters.saturated_fraction == 0.0 and bounded.thrusters.peak_use < 1.0
    assert plain.converged and bounded.converged


def test_compare_cli_prints_one_table_and_writes_csv_and_figure(tmp_path, capsys):
    from auvtrack.cli import main

    (tmp_path / "s.toml").write_text(SHORT.format(ctype="geometric", extra=""))
    code = main(["compare", str(tmp_path / "s.toml"), "--controllers", "geometric,open_loop", "-o", str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0
    assert "final pos [m]" in out and "time" not in out.split("\n")[0] and out.count("converged") >= 2
    assert (tmp_path / "t_compare.csv").read_text().count("\n") == 3
    assert (tmp_path / "t_compare.png").stat().st_size > 10_000
    assert main(["compare", str(tmp_path / "s.toml"), "--controllers", "geometric,pid"]) == 2


def test_run_warns_when_the_demand_exceeds_the_limits(tmp_path, capsys):
    from auvtrack.cli import main

    (tmp_path / "s.toml").write_text(SHORT.format(ctype="geometric", extra="").replace(
        "position = [0.5, 0.0, 0.0]", "position = [8.0, 0.0, 0.0]"))
    assert main(["run", str(tmp_path / "s.toml"), "-o", str(tmp_path), "--no-figure", "-q"]) == 0
    err = capsys.readouterr().err
    assert "WARNING" in err and "exceeded the thrusters' limits" in err


def test_a_run_started_at_a_saddle_is_reported(rov):
    """Exactly at diag(1,-1,-1) (pi about e1), at rest: an equilibrium the run does not leave."""
    res = simulate(rov, GeometricController(rov, GAINS), StationKeeping(np.zeros(3), np.eye(3)),
                   VehicleState.make(R_nb=np.diag([1.0, -1.0, -1.0])), 2.0)
    s = res.summary()
    assert s.critical_point == "diag(1,-1,-1)" and not s.converged
    assert "saddle of Lemma 1" in s.table()


def test_no_sample_summary_does_not_crash():
    res = SimulationResult(np.zeros(0), {}, status="diverged", message="before the first sample")
    s = res.summary()
    assert s.n_samples == 0 and "none recorded" in s.table()


def test_absurd_durations_are_a_clear_error(rov):
    args = (rov, GeometricController(rov, GAINS), StationKeeping(np.zeros(3), np.eye(3)), VehicleState.make())
    with pytest.raises(ParameterError, match="simulation.duration"):
        simulate(*args, 1e308)
    with pytest.raises(ParameterError, match="simulation.record_dt"):
        simulate(*args, 1.0, record_dt=1e308)


def test_wrong_component_types_are_named(rov):
    traj = StationKeeping(np.zeros(3), np.eye(3))
    ctrl = GeometricController(rov, GAINS)
    with pytest.raises(TypeError, match="plant: expected a VehicleParams"):
        simulate(None, ctrl, traj, VehicleState.make(), 1.0)
    with pytest.raises(TypeError, match="controller: expected"):
        simulate(rov, object(), traj, VehicleState.make(), 1.0)
    with pytest.raises(TypeError, match="trajectory: expected"):
        simulate(rov, ctrl, None, VehicleState.make(), 1.0)
    with pytest.raises(TypeError, match="actuators: expected"):
        simulate(rov, ctrl, traj, VehicleState.make(), 1.0, actuators=object())
    with pytest.raises(ConfigError, match="simulation.duration: expected a positive finite number, got '1'"):
        simulate(rov, ctrl, traj, VehicleState.make(), "1")


def test_vehicles_verbose_prints_values_and_thrusters(capsys):
    from auvtrack.cli import main

    assert main(["vehicles", "-v"]) == 0
    out = capsys.readouterr().out
    assert "thrusters (8)" in out and "+51.5/-40.2" in out  # the BlueROV2's T200 limits
    assert "[13.5]" in out or " 13.5 [kg]" in out  # the mass value itself, not only its source


def test_scenarios_listing_is_aligned(capsys):
    from auvtrack.cli import main

    assert main(["scenarios"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln]
    starts = {ln.index(ln.split()[1], len(ln.split()[0])) for ln in lines}
    assert len(starts) == 1  # the second column starts at the same place on every line


def test_results_pickle_round_trip(saturating_run):
    import pickle

    back = pickle.loads(pickle.dumps(saturating_run))
    for name in RESULT_VARIABLES:
        assert np.array_equal(getattr(back, name), getattr(saturating_run, name), equal_nan=True), name
    assert back.thrusters["names"] == saturating_run.thrusters["names"] and back.metadata == saturating_run.metadata


# -- typed run facts (RunInfo, DeclaredBound) carry the summary and the CLI ------------------

def test_run_info_is_typed_and_survives_the_results_file(rov, tmp_path):
    from auvtrack.disturbances import ConstantCurrent, ConstantWrench
    from auvtrack.sim import DeclaredBound, RunInfo

    dist = ConstantWrench([2.0, 0.0, 0.0], [0.0, 0.0, 0.1])
    cur = ConstantCurrent([0.05, 0.0, 0.0])
    res = simulate(rov, GeometricController(rov, GAINS), StationKeeping(np.zeros(3), np.eye(3)),
                   VehicleState.make(p_n=[0.5, 0, 0]), 1.0, disturbance=dist, current=cur)
    info = res.info
    assert isinstance(info, RunInfo)
    assert info.bounds == (DeclaredBound("disturbance", dist.declared_bound()),
                           DeclaredBound("current", cur.declared_bound()))
    assert (info.vehicle, info.controller_model, info.control_mode, info.control_rate_hz, info.dt, info.duration) == (
        "bluerov2_heavy", "bluerov2_heavy", "zero-order hold", 100.0, 0.005, 1.0)
    assert info.compensator == "none" and info.has_disturbances and info.wall_time_s > 0
    # the summary takes the typed record; the text is derived from it
    summ = res.summary()
    assert summ.declared_bounds == info.bounds
    assert summ.declared_bound == f"{dist.declared_bound()}; {cur.declared_bound()}"
    # files keep the string keys they always had, and a loaded result rebuilds the record
    assert res.metadata["disturbance_bound"] == dist.declared_bound()
    assert res.metadata["current_bound"] == cur.declared_bound() and res.metadata["compensator"] == "none"
    assert RunInfo.from_metadata(res.metadata) == info
    back = SimulationResult.load(res.save(tmp_path / "r.nc"))
    assert back.info == info and back.summary().declared_bounds == info.bounds


def test_summary_reads_the_record_not_metadata_strings(rov):
    from auvtrack.sim import DeclaredBound, RunInfo

    res = simulate(rov, GeometricController(rov, GAINS), StationKeeping(np.zeros(3), np.eye(3)),
                   VehicleState.make(p_n=[0.5, 0, 0]), 0.5)
    assert res.info.bounds == () and not res.info.has_disturbances and "declared bound" not in res.summary().table()
    typed = res.replace(info=RunInfo(vehicle="x", bounds=(DeclaredBound("disturbance", "|F| <= 3 N"),)))
    assert typed.metadata == res.metadata  # info replaced alone: the file form is untouched
    assert "|F| <= 3 N" in typed.summary().table()
    # an old file's metadata without the keys: defaults, no crash
    old = res.replace(metadata={"vehicle": "bluerov2_heavy"})
    assert old.info.vehicle == "bluerov2_heavy" and old.info.bounds == () and old.info.compensator == "none"
    assert old.summary().compensator == "none"
    with pytest.raises(TypeError, match="info: expected a RunInfo"):
        res.replace(info={"vehicle": "x"})


@pytest.mark.parametrize("engine", ["auto", "reference"])
def test_run_says_which_loop_ran_and_records_its_wall_time(tmp_path, capsys, engine):
    from auvtrack.cli import main
    from auvtrack.kernels import available

    assert main(["run", "station_keeping", "-q", "--no-figure", "-o", str(tmp_path), "--engine", engine]) == 0
    out = capsys.readouterr().out
    res = SimulationResult.load(tmp_path / "station_keeping.nc")
    expected = "compiled" if engine == "auto" and available() else "reference"
    assert res.metadata["path"] == expected and f"path       {expected}" in out
    assert 0 < float(res.metadata["run_wall_time_s"]) <= float(res.metadata["wall_time_s"]) + 1e-9


def test_engine_compiled_refuses_an_unsupported_scenario(tmp_path, capsys, compiled_kernels):
    from auvtrack.cli import main

    # every bundled scenario runs compiled; continuous control does not
    from auvtrack.sim.scenario import bundled_scenario_path

    text = bundled_scenario_path("station_keeping").read_text()
    src = tmp_path / "continuous.toml"
    src.write_text(text.replace("control_rate_hz = 100.0", 'control_rate_hz = "continuous"'))
    out = tmp_path / "out"
    out.mkdir()
    code = main(["run", str(src), "-q", "--no-figure", "-o", str(out), "--engine", "compiled"])
    err = capsys.readouterr().err
    assert code == 2 and "--engine compiled" in err and "continuous" in err
    assert not list(out.iterdir())
