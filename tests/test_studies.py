"""auvtrack.studies and ``auvtrack sweep``: seeds, invariance, Dask, resume, store, spec errors, saddles."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from auvtrack.cli import main
from auvtrack.errors import ConfigError
from auvtrack.studies import load_study, parse_study
from auvtrack.studies.runner import run_chunk, run_saddles, run_study
from auvtrack.studies.sampling import run_seed_sequence
from auvtrack.studies.store import open_results

SRC = str(Path(__file__).resolve().parents[1] / "src")

STUDY = textwrap.dedent("""
    [study]
    name = "small"
    runs = 24
    seed = 7
    chunk_size = 24

    [base.scenario]
    name = "small_base"

    [base.trajectory]
    type = "station_keeping"
    position = [0.0, 0.0, 3.0]

    [base.controller]
    K = [1.0, 1.5, 2.0]
    L_nu = 30.0
    L_omega = 1.5
    N = 15.0

    [base.initial]
    frame = "reference"

    [base.simulation]
    duration = 6.0
    dt = 0.01
    record_dt = 0.05

    [base.actuators]
    type = "ideal"

    [[vary]]
    distribution = "grid"
    parameter = "vehicle.name"
    values = ["bluerov2_heavy", "anisotropic_test_body"]

    [[vary]]
    parameter = "initial.attitude"
    distribution = "haar"

    [[vary]]
    parameter = "initial.angular_velocity_deg_s"
    distribution = "uniform"
    low = -20.0
    high = 20.0

    [[vary]]
    parameter = "initial.position"
    distribution = "normal"
    std = 0.5

    [[vary]]
    parameter = "controller.N"
    distribution = "log_uniform"
    low = 5.0
    high = 20.0
""")

# the full compiled loop: thrusters (saturating allocation, lag), observer, constant current and
# wrench, measurement noise, saturated potential; gains high enough that the thrusters saturate
STUDY_FULL = """
[study]
name = "full"
runs = 8
seed = 11
chunk_size = 8

[base.scenario]
name = "full_base"

[base.vehicle]
name = "bluerov2_heavy"

[base.trajectory]
type = "station_keeping"
position = [0.0, 0.0, 3.0]

[base.controller]
K = [4.0, 6.0, 8.0]
L_nu = 30.0
L_omega = 1.5
N = 40.0

[base.controller.potential]
kind = "saturated"
force_bound = 200.0

[base.initial]
frame = "reference"

[base.simulation]
duration = 4.0
dt = 0.01
control_rate_hz = 100.0
record_dt = 0.05

[base.actuators]
type = "thrusters"

[base.current]
type = "constant"
velocity = [0.2, 0.1, 0.0]

[[base.disturbance]]
type = "constant"
force = [2.0, -1.0, 0.5]
torque = [0.1, 0.0, -0.2]

[base.rejection]
type = "observer"
k_F = 1.0
k_T = 2.0

[base.noise]
position_std = 0.01
attitude_std_deg = 0.3
velocity_std = 0.01
angular_velocity_std_deg_s = 0.3
seed = 3

[[vary]]
parameter = "initial.attitude"
distribution = "haar"

[[vary]]
parameter = "initial.angular_velocity_deg_s"
distribution = "uniform"
low = -40.0
high = 40.0

[[vary]]
parameter = "initial.position"
distribution = "normal"
std = 3.0
"""

SUMMARY = ["seed", "done", "cell", "status", "path", "converged", "settling_time", "final_position_error",
           "final_attitude_error_deg", "rms_position_error", "rms_attitude_error_deg", "peak_force", "peak_torque",
           "V_initial", "V_final", "initial_rotation_angle_deg", "initial_attitude", "initial_position",
           "controller_N", "vehicle_name", "peak_thrust", "peak_thruster_use", "time_saturated"]
THRUST = ["peak_thrust", "peak_thruster_use", "time_saturated"]


def _same(a: dict, b: dict, keys=SUMMARY) -> None:
    for k in keys:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        assert x.shape == y.shape, k
        assert np.array_equal(x.view(np.uint8) if x.dtype.kind == "f" else x,
                              y.view(np.uint8) if y.dtype.kind == "f" else y), k  # bit for bit


def _ds_dict(path):
    ds = open_results(path)
    return {k: ds[k].values for k in SUMMARY}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    (folder / "small.toml").write_text(STUDY)
    return load_study(folder / "small.toml")


def test_seeds_are_spawned_per_run_index():
    kids = np.random.SeedSequence(123).spawn(5)
    for i in range(5):
        assert np.array_equal(run_seed_sequence(123, i).generate_state(4), kids[i].generate_state(4))


def test_chunking_and_threads_give_identical_numbers(small, tmp_path):
    whole = run_chunk(small, 0, 24)
    assert (whole["path"] == 1).all() and (whole["done"] == 1).all()
    parts = [run_chunk(small, a, b, threads=1) for a, b in ((0, 5), (5, 6), (6, 17), (17, 24))]
    joined = {k: np.concatenate([p[k] for p in parts]) for k in SUMMARY}
    _same(whole, joined)
    # through the store, with two different chunk sizes
    r1 = run_study(small, tmp_path, scheduler="serial", progress=False, store=tmp_path / "a.zarr")
    r2 = run_study(small, tmp_path, scheduler="serial", progress=False, chunk_size=5, store=tmp_path / "b.zarr")
    assert r1.computed == r2.computed == 24
    _same(_ds_dict(r1.store), _ds_dict(r2.store))
    _same(_ds_dict(r1.store), whole)


def test_local_dask_cluster_matches_in_process(small, full, tmp_path):
    distributed = pytest.importorskip("distributed")
    serial = run_chunk(small, 0, 24)
    serial_full = run_chunk(full, 0, 8)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        res = run_study(small, tmp_path, scheduler=cluster.scheduler_address, chunk_size=3, progress=False)
        res_full = run_study(full, tmp_path, scheduler=cluster.scheduler_address, chunk_size=3, progress=False)
        with distributed.Client(cluster) as client:
            pids = set(client.run(os.getpid).values())
    assert len(pids) == 2 and os.getpid() not in pids  # two separate worker processes
    _same(_ds_dict(res.store), serial)
    ds = open_results(res_full.store)  # thrusters, observer, current, wrench, noise: 2 workers = in process
    keys = [k for k in SUMMARY if k in serial_full]
    _same({k: ds[k].values for k in keys}, serial_full, keys=keys)


def test_store_reads_back_with_xarray(small, tmp_path):
    import xarray as xr

    res = run_study(small, tmp_path, scheduler="serial", progress=False, chunk_size=10)
    ds = xr.open_zarr(str(res.store))
    assert ds.sizes["run"] == 24 and ds.sizes["xyz"] == 3 and ds.sizes["wxyz"] == 4
    assert (ds["run"].values == np.arange(24)).all() and (ds["done"].values == 1).all()
    assert ds.attrs["study_name"] == "small" and ds.attrs["runs"] == 24
    q = ds["initial_attitude"].values
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0) and (q[:, 0] >= 0).all()
    assert set(np.unique(ds["vehicle_name"].values)) == {0, 1}
    assert ds["settling_time"].attrs["units"].startswith("s")
    # resuming a finished store computes nothing; another study into it is refused
    again = run_study(small, tmp_path, scheduler="serial", progress=False, chunk_size=10)
    assert again.computed == 0 and again.resumed == 24
    with pytest.raises(ConfigError, match="chunk_size 10"):
        run_study(small, tmp_path, scheduler="serial", progress=False, chunk_size=7)
    with pytest.raises(ConfigError, match="another study"):
        run_study(small, tmp_path, scheduler="serial", progress=False, runs=30, chunk_size=10)


def test_ideal_actuation_has_no_thruster_summaries(small):
    out = run_chunk(small, 0, 4)
    assert np.isnan(out["peak_thrust"]).all() and np.isnan(out["peak_thruster_use"]).all()
    assert (out["time_saturated"] == 0).all()


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study_full")
    (folder / "full.toml").write_text(STUDY_FULL)
    return load_study(folder / "full.toml")


def test_full_loop_study_runs_compiled_and_matches_numpy(full):
    ker = run_chunk(full, 0, 3, engine="compiled")
    ref = run_chunk(full, 0, 3, engine="reference")
    assert (ker["path"] == 1).all() and (ref["path"] == 0).all() and (ker["status"] == 0).all()
    for k in ("final_position_error", "rms_position_error", "peak_force", "V_initial", "rms_attitude_error_deg",
              "peak_thrust", "peak_thruster_use", "time_saturated"):
        assert np.allclose(ref[k], ker[k], rtol=1e-7, atol=1e-9), k
    assert np.array_equal(np.isnan(ref["settling_time"]), np.isnan(ker["settling_time"]))
    assert (ker["time_saturated"] > 0).all() and np.allclose(ker["peak_thruster_use"].max(), 1.0)
    assert (ker["peak_thrust"] <= 51.5 + 1e-9).all()  # T200 forward limit at 16 V, 5.25 kgf


def test_full_loop_chunking_and_threads_are_bit_identical(full, tmp_path):
    whole = run_chunk(full, 0, 8, threads=2)
    parts = [run_chunk(full, a, b, threads=1) for a, b in ((0, 3), (3, 5), (5, 8))]
    joined = {k: np.concatenate([p[k] for p in parts]) for k in SUMMARY if k in whole}
    _same(whole, joined, keys=list(joined))
    r1 = run_study(full, tmp_path, scheduler="serial", progress=False, store=tmp_path / "a.zarr")
    r2 = run_study(full, tmp_path, scheduler="serial", progress=False, chunk_size=3, store=tmp_path / "b.zarr")
    ds1, ds2 = open_results(r1.store), open_results(r2.store)
    _same({k: ds1[k].values for k in THRUST}, {k: ds2[k].values for k in THRUST}, keys=THRUST)
    _same({k: ds1[k].values for k in THRUST}, {k: whole[k] for k in THRUST}, keys=THRUST)


def test_numpy_reference_agrees_with_the_kernel(small):
    ref = run_chunk(small, 0, 4, engine="reference")
    ker = run_chunk(small, 0, 4, engine="compiled")
    assert (ref["path"] == 0).all() and (ker["path"] == 1).all()
    for k in ("final_position_error", "rms_position_error", "peak_force", "V_initial", "rms_attitude_error_deg"):
        assert np.allclose(ref[k], ker[k], rtol=1e-7, atol=1e-9), k
    assert np.array_equal(np.isnan(ref["settling_time"]), np.isnan(ker["settling_time"]))
    for k in THRUST:
        assert np.array_equal(ref[k], ker[k], equal_nan=True), k  # ideal actuation: NaN, NaN, 0


def test_resume_after_sigkill_matches_an_uninterrupted_run(tmp_path):
    study = STUDY.replace("runs = 24", "runs = 40").replace("chunk_size = 24", "chunk_size = 4")
    (tmp_path / "s.toml").write_text(study)
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "AUVTRACK_TEST_CHUNK_DELAY": "0.3"}
    out = tmp_path / "killed"
    out.mkdir()
    cmd = [sys.executable, "-m", "auvtrack", "sweep", str(tmp_path / "s.toml"), "--out", str(out), "--scheduler",
           "serial", "--no-figure", "-q"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    progress = out / "small.zarr" / ".progress"
    deadline = time.time() + 60
    while time.time() < deadline and (not progress.is_dir() or len(list(progress.glob("*.done"))) < 2):
        time.sleep(0.05)
    time.sleep(0.15)  # inside a commit: files moved, marker not yet written (delay 0.3 s)
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    n_done = len(list(progress.glob("chunk-*.done")))
    assert 2 <= n_done < 10, n_done
    ds = open_results(out / "small.zarr")  # readable after the kill
    assert int(ds["done"].values.sum()) >= 4 * n_done
    env.pop("AUVTRACK_TEST_CHUNK_DELAY")
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=120)
    assert not list(tmp_path.glob("killed/.small.zarr.*"))  # temporaries cleaned
    ref = run_study(load_study(tmp_path / "s.toml"), tmp_path, scheduler="serial", progress=False,
                    store=tmp_path / "ref.zarr")
    _same(_ds_dict(out / "small.zarr"), _ds_dict(ref.store))


def test_batch_metrics_equal_the_one_run_metrics():
    """The summaries of a sub-batch computed at once (_metrics_complete,
    _thrust_metrics_complete) are those of _metrics / _thrust_metrics run by run, bit for
    bit: settled early, settled at the first sample, never settled, saturated or not."""
    from auvtrack.studies.runner import _metrics, _metrics_complete, _thrust_metrics, _thrust_metrics_complete

    rng = np.random.default_rng(5)
    k, n, m = 7, 61, 8
    t = np.tile(np.arange(n) * 0.05, (k, 1))
    decay = np.exp(-np.arange(n) / rng.uniform(3.0, 30.0, (k, 1)))
    pe, ae = 2.0 * decay * rng.uniform(0.5, 1.5, (k, n)), np.radians(90.0) * decay
    pe[1], ae[1] = 1e-3, 1e-3  # inside from the first sample
    pe[2, -1] = 1.0  # outside at the last sample: not settled
    fb, tb, V = rng.normal(size=(k, n, 3)) * 50, rng.normal(size=(k, n, 3)), rng.uniform(0, 9, (k, n))
    thrust = np.clip(rng.normal(size=(k, n, m)) * 40, -40.0, 51.5)
    sat = (rng.uniform(size=(k, n)) < 0.3).astype(float)
    sat[3] = 0.0
    hi, lo = np.full(m, 51.5), np.full(m, -40.0)
    cols = _metrics_complete(t, pe, ae, fb, tb, V, 0.05, 2.0)
    cols.update(_thrust_metrics_complete(thrust, sat, hi, lo))
    assert np.isnan(cols["settling_time"][2]) and cols["settling_time"][1] == 0.0
    for i in range(k):
        one = _metrics(t[i], pe[i], ae[i], fb[i], tb[i], V[i], "completed", 0.05, 2.0)
        one.update(_thrust_metrics(thrust[i], sat[i], hi, lo))
        for name, v in one.items():
            assert np.array_equal(np.float64(v).view(np.uint64), np.float64(cols[name][i]).view(np.uint64)), (i, name)


def test_initial_states_of_a_group_are_those_of_single_runs(small):
    """initial_states for many draws at once: each row equal bit for bit to the row
    computed alone (no dependence on the other runs of the chunk), and to the formula of
    build_run (p = p_r + R_r x, R = R_r Q, nu = v + Q^T nu_r, Omega = w + Q^T Omega_r)
    written with numpy products, to rounding; the initial errors recovered from the states."""
    from auvtrack.sim.scenario import build_run
    from auvtrack.studies.sampling import build_scenario, initial_errors, initial_states, sample_run

    samples = [sample_run(small, i) for i in range(0, 24, 2)]  # one grid cell
    sc = build_scenario(small, samples[0])
    traj = build_run(sc).trajectory
    vals = [s.initial_values for s in samples]
    X = initial_states(sc, traj, vals)
    for j, v in enumerate(vals):
        assert np.array_equal(initial_states(sc, traj, [v])[0], X[j])
    r0 = traj.sample(0.0)
    ang, axis, x0 = initial_errors(traj, X)
    for j, v in enumerate(vals):
        w, x, y, z = v["initial.attitude"]
        Q = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
        pos = v["initial.position"]
        nu_r = r0.nu_r0 + np.cross(r0.omega_r, pos)
        ref = np.concatenate([r0.p_n + r0.R_nr @ pos, (r0.R_nr @ Q).ravel(), Q.T @ nu_r,
                              np.radians(v["initial.angular_velocity_deg_s"]) + Q.T @ r0.omega_r])
        assert np.allclose(X[j], ref, rtol=0, atol=1e-14)
        assert abs(x0[j] - np.linalg.norm(pos)) < 1e-14
        assert abs(np.radians(ang[j]) - 2 * np.arctan2(np.linalg.norm([x, y, z]), w)) < 1e-14


@pytest.mark.parametrize("edit, key", [
    (("[study]", "[study]\nbogus = 1"), "study.bogus: unknown key"),
    (('low = -20.0\n', ''), "vary[2].low: missing required key"),
    (('std = 0.5', 'std = 0.5\nlow = 1.0'), "vary[3].low: not used"),
    (('distribution = "haar"', 'distribution = "haar"\nspread = 2'), "vary[1].spread: unknown key"),
    (('L_nu = 30.0', 'L_nu = "thirty"'), "controller.L_nu"),
    (('duration = 6.0', 'duration = 6.0\nsteps = 3'), "simulation.steps: unknown key"),
    (('runs = 24', 'runs = "24"'), "study.runs"),
    (('parameter = "controller.N"', 'parameter = "initial.position"'), "varied twice"),
    (('distribution = "haar"', 'distribution = "uniform"'), "vary[1].distribution"),
])
def test_spec_errors_name_the_key(edit, key):
    with pytest.raises(ConfigError) as exc:
        parse_study(STUDY.replace(*edit, 1))
    assert key in str(exc.value)


def test_cli_reports_bad_study_with_exit_2(tmp_path, capsys):
    (tmp_path / "bad.toml").write_text(STUDY.replace("seed = 7", "seed = -1"))
    assert main(["sweep", str(tmp_path / "bad.toml"), "--out", str(tmp_path), "--scheduler", "serial"]) == 2
    assert "study.seed" in capsys.readouterr().err
    assert main(["sweep", "almost_global", "--out", str(tmp_path / "missing"), "--scheduler", "serial"]) == 4


def test_saddle_runs_leave_the_saddles():
    st = load_study("almost_global")
    res = run_saddles(st)
    assert len(res["saddle"]) == 6 and set(res["saddle"]) == {1, 2, 3}
    assert (np.abs(res["initial_rotation_angle_deg"] - 180.0) < 0.01).all()  # started at the saddles
    assert (res["left_saddle"] == 1).all() and (res["converged"] == 1).all()
    assert (res["final_attitude_error_deg"] < 1e-6).all()


def test_almost_global_short(tmp_path, capsys):
    rc = main(["sweep", "almost_global", "--runs", "200", "--chunk-size", "100", "--out", str(tmp_path),
               "--scheduler", "serial", "-q"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "bluerov2_heavy: 100 runs, converged 100 (100.00 %)" in out
    assert "anisotropic_test_body: 100 runs, converged 100 (100.00 %)" in out
    assert out.count("left yes") == 6 and (tmp_path / "almost_global.png").stat().st_size > 10_000
    sad = open_results(tmp_path / "almost_global.zarr", group="saddles")
    assert (sad["converged"].values == 1).all()
    ds = open_results(tmp_path / "almost_global.zarr")
    assert ds["initial_rotation_angle_deg"].max() > 150.0 and ds["converged"].all()
    assert (ds["path"].values == 1).all()  # thrusters and all on the compiled loop
    rov = ds["cell"].values == 0  # BlueROV2 Heavy with its thrusters; the anisotropic body ideal
    assert np.isfinite(ds["peak_thrust"].values[rov]).all() and np.isnan(ds["peak_thrust"].values[~rov]).all()
    assert (ds["peak_thruster_use"].values[rov] <= 1.0 + 1e-12).all() and (ds["time_saturated"].values[~rov] == 0).all()
    assert "thrusters" in out


def test_store_of_an_older_format_is_not_resumed(small, tmp_path):
    import json

    from auvtrack.errors import ResultFileError

    res = run_study(small, tmp_path, scheduler="serial", progress=False, max_chunks=0)
    attrs = json.loads((res.store / ".zattrs").read_text())
    (res.store / ".zattrs").write_text(json.dumps({**attrs, "auvtrack_study_format": 1}))
    with pytest.raises(ResultFileError, match="older auvtrack"):
        run_study(small, tmp_path, scheduler="serial", progress=False)


def test_sigterm_stops_cleanly_and_keeps_finished_chunks(tmp_path):
    study = STUDY.replace("runs = 24", "runs = 40").replace("chunk_size = 24", "chunk_size = 4")
    (tmp_path / "s.toml").write_text(study)
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", ""),
           "AUVTRACK_TEST_CHUNK_DELAY": "0.3"}
    cmd = [sys.executable, "-m", "auvtrack", "sweep", str(tmp_path / "s.toml"), "--out", str(tmp_path),
           "--scheduler", "serial", "--no-figure", "-q"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    progress = tmp_path / "small.zarr" / ".progress"
    deadline = time.time() + 60
    while time.time() < deadline and (not progress.is_dir() or not list(progress.glob("*.done"))):
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 143, err
    n_done = len(list(progress.glob("chunk-*.done")))
    assert 1 <= n_done < 10
    assert not list(tmp_path.glob(".small.zarr.*"))  # no temporaries left behind
    ds = open_results(tmp_path / "small.zarr")
    assert int(ds["done"].values.sum()) == 4 * n_done


def test_base_scenario_file_that_is_not_toml_names_the_file(tmp_path):
    (tmp_path / "broken.toml").write_text("[scenario\nname = 1\n")
    text = '[study]\nname = "b"\nruns = 2\nseed = 1\n[base]\nscenario = "broken.toml"\n'
    with pytest.raises(ConfigError, match=r"base\.scenario .*broken\.toml.*not valid TOML"):
        parse_study(text, folder=tmp_path)
