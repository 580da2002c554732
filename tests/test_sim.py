"""The simulation loop, its result object, result files and the step-size checks."""

import numpy as np
import pytest

from auvtrack import GeometricController, GeometricGains, SimulationResult, VehicleState, simulate
from auvtrack.disturbances import ConstantWrench
from auvtrack.errors import ParameterError, ResultFileError, StabilityError
from auvtrack.geometry import exp_so3
from auvtrack.sim.result import ARRAY_FIELDS
from auvtrack.trajectories import ConstantTwist, StationKeeping


@pytest.fixture(scope="module")
def setup(rov):
    ctrl = GeometricController(rov, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30, L_omega=1.5, N=15))
    ref = ConstantTwist.helix(center_n=[0, 0, 2.0], radius=3.0, speed=0.4, climb_rate=0.05)
    return rov, ctrl, ref


@pytest.fixture(scope="module")
def result(setup):
    rov, ctrl, ref = setup
    x0 = VehicleState.make([1.0, 2.0, 3.0], exp_so3([0.2, -0.4, 2.5]), [0.1, 0, 0], [0, 0, 0.1])
    return simulate(rov, ctrl, ref, x0, 30.0, dt=0.005, control_rate=100.0)


def test_zoh_run_converges_and_records_every_control_step(result):
    assert result.status == "completed"
    assert len(result.t) == 3001 and np.allclose(np.diff(result.t), 0.01)
    s = result.summary()
    assert s.final_position_error < 1e-3 and s.final_attitude_error_deg < 0.05
    assert s.settling_time is not None and 3.0 < s.settling_time < 20.0
    assert s.peak_force > 0 and s.peak_torque > 0
    # at each sample the control is computed from that state, so the identity holds there
    assert np.abs(result.V_dot + result.dissipation).max() < 1e-9 * result.V[0]
    # between samples the held control does not, but the budget is close at 100 Hz
    assert np.abs(result.V + result.dissipated - result.V[0]).max() < 1e-2 * result.V[0]


def test_summary_values_match_the_arrays(result):
    s = result.summary()
    pe = np.linalg.norm(result.x, axis=1)
    assert s.peak_position_error == pytest.approx(pe.max())
    assert s.rms_position_error == pytest.approx(np.sqrt(np.mean(pe**2)))
    assert s.final_attitude_error_deg == pytest.approx(np.degrees(result.attitude_error[-1]))
    assert s.peak_force == pytest.approx(np.linalg.norm(result.force_b, axis=1).max())
    after = result.t >= s.settling_time
    ae = np.degrees(result.attitude_error)
    assert np.all(pe[after] <= 0.05) and np.all(ae[after] <= 2.0)  # inside the tolerances from then on
    last_out = np.nonzero((pe > 0.05) | (ae > 2.0))[0][-1]
    assert result.t[last_out + 1] == pytest.approx(s.settling_time)  # and not before
    assert "settling time" in s.table()


def test_simulate_never_mutates_its_inputs(setup):
    rov, ctrl, ref = setup
    p, R, nu, om = np.array([1.0, 2, 3]), exp_so3([0.1, 0.2, 0.3]), np.array([0.1, 0, 0]), np.zeros(3)
    x0 = VehicleState.make(p, R, nu, om)
    copies = [a.copy() for a in x0]
    M_before = rov.M.copy()
    simulate(rov, ctrl, ref, x0, 1.0)
    for a, b in zip(x0, copies):
        assert np.array_equal(a, b)
    assert np.array_equal(rov.M, M_before)
    # and a state made from user arrays does not alias them
    p[0] = 99.0
    assert x0.p_n[0] == 1.0


def test_result_arrays_are_read_only(result):
    with pytest.raises(ValueError):
        result.p_n[0, 0] = 1.0


def test_results_file_round_trip(result, tmp_path):
    path = result.save(tmp_path / "run.nc")
    back = SimulationResult.load(path)
    for name in ARRAY_FIELDS:
        assert np.array_equal(getattr(back, name), getattr(result, name), equal_nan=True), name
    assert np.array_equal(back.t, result.t)
    assert back.status == result.status and back.metadata == result.metadata
    import xarray as xr

    with xr.open_dataset(path) as ds:
        assert ds["p_n"].attrs["units"] == "m" and ds["p_n"].attrs["frame"] == "NED"
        assert ds["torque_b"].attrs["units"] == "N m"
        assert ds["time"].attrs["units"] == "s"
        assert "NED" in ds.attrs["frames"]
    assert [p.name for p in tmp_path.iterdir()] == ["run.nc"]  # no temporary left behind


def test_interrupted_write_leaves_no_file(result, tmp_path, monkeypatch):
    from auvtrack.io.writer import ResultWriter

    real_open = ResultWriter._open

    def boom(self, first):
        real_open(self, first)  # the temporary file exists, its variables defined
        raise RuntimeError("disk full")

    monkeypatch.setattr(ResultWriter, "_open", boom)
    with pytest.raises(ResultFileError, match="could not be written"):
        result.save(tmp_path / "run.nc")
    assert list(tmp_path.iterdir()) == []


def test_an_existing_results_file_survives_a_failed_overwrite(result, tmp_path, monkeypatch):
    path = result.save(tmp_path / "run.nc")
    before = path.read_bytes()
    from auvtrack.io.writer import ResultWriter

    real_open = ResultWriter._open

    def interrupted(self, first):
        real_open(self, first)
        raise KeyboardInterrupt

    monkeypatch.setattr(ResultWriter, "_open", interrupted)
    with pytest.raises(KeyboardInterrupt):
        result.save(path)
    assert path.read_bytes() == before and len(list(tmp_path.iterdir())) == 1


def test_loading_a_foreign_file_is_a_clear_error(tmp_path):
    bad = tmp_path / "x.nc"
    bad.write_text("not netcdf")
    with pytest.raises(ResultFileError, match="not a readable netCDF"):
        SimulationResult.load(bad)
    with pytest.raises(ResultFileError, match="does not exist"):
        SimulationResult.load(tmp_path / "missing.nc")
    with pytest.raises(ResultFileError, match="folder"):
        pass_result = None  # noqa: F841
        from auvtrack.io import save_result

        save_result(None, tmp_path / "no" / "such" / "dir.nc")


def test_step_too_large_is_rejected_with_the_limit(setup):
    rov, ctrl, ref = setup
    stiff = GeometricController(rov, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=6000, L_omega=1.5, N=15))
    with pytest.raises(StabilityError, match=r"simulation\.dt: 0\.01 s is too large.*expected dt <="):
        simulate(rov, stiff, ref, VehicleState.make(), 1.0, dt=0.01, control_rate=100.0)
    with pytest.raises(StabilityError, match=r"control_rate_hz: 10 Hz is too slow"):
        simulate(rov, GeometricController(rov, GeometricGains(K=[1, 2, 3], L_nu=300, L_omega=2, N=15)), ref,
                 VehicleState.make(), 1.0, dt=0.01, control_rate=10.0)


def test_unchecked_large_step_diverges_and_says_so(setup):
    rov, ctrl, ref = setup
    stiff = GeometricController(rov, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=3000, L_omega=1.5, N=15))
    res = simulate(rov, stiff, ref, VehicleState.make([1.0, 0, 0]), 5.0, dt=0.05, control_rate=20.0,
                   check_steps=False)
    assert res.status == "diverged" and "finite range" in res.message
    assert len(res.t) < 101


@pytest.mark.parametrize("kw, match", [
    (dict(dt=0.003), r"simulation\.dt: expected a step that divides the control period"),
    (dict(dt=-1.0), r"simulation\.dt: expected a positive"),
    (dict(dt=float("nan")), r"simulation\.dt"),
    (dict(control_rate=0.0), r"control_rate_hz: expected a positive"),
    (dict(record_dt=0.015), r"record_dt: expected a multiple"),
])
def test_bad_simulation_settings(setup, kw, match):
    rov, ctrl, ref = setup
    with pytest.raises(ParameterError, match=match):
        simulate(rov, ctrl, ref, VehicleState.make(), 1.0, **kw)


def test_bad_initial_state_is_named():
    with pytest.raises(ParameterError, match=r"initial\.R_nb: expected a rotation"):
        VehicleState.make(R_nb=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(ParameterError, match=r"initial\.nu_b: expected finite"):
        VehicleState.make(nu_b=[0, float("nan"), 0])


def test_disturbance_hook_moves_the_equilibrium_by_F_over_N(rov):
    """A constant unknown body force F (kept aligned by station keeping at R = I) shifts the
    equilibrium by F / N exactly: the closed-loop's quasi-static offset."""
    N = 15.0
    ctrl = GeometricController(rov, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30, L_omega=1.5, N=N))
    F = np.array([3.0, -1.5, 0.0])
    res = simulate(rov, ctrl, StationKeeping(np.zeros(3), np.eye(3)), VehicleState.make(), 40.0,
                   disturbance=ConstantWrench(F, np.zeros(3)))
    assert np.allclose(res.x[-1], F / N, atol=1e-4)


def test_duration_and_record_interval_must_fit_the_sampling(setup):
    rov, ctrl, ref = setup
    with pytest.raises(ParameterError, match=r"simulation\.duration: expected a multiple of the control period"):
        simulate(rov, ctrl, ref, VehicleState.make(), 1.005)
    with pytest.raises(ParameterError, match=r"simulation\.record_dt: expected a divisor of the duration"):
        simulate(rov, ctrl, ref, VehicleState.make(), 1.0, record_dt=0.3)
