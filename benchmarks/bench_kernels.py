"""Time the compiled closed-loop kernels against the numpy reference loop.

Run:  PYTHONPATH=src python benchmarks/bench_kernels.py [--repeat N] [--batch-sizes 1,100,10000]

Workload: the bundled default scenario (BlueROV2 Heavy, helix with attitude changes,
large initial error), 60 s simulated, geometric law at 100 Hz with zero-order hold,
recording every control period (6001 rows).

Prints
* microseconds per RKMK4 integration step for the kernel (:func:`auvtrack.kernels.run_zoh`,
  best of ``--repeat``) and for the numpy reference :func:`auvtrack.sim.simulate`
  (the baseline, measured in the same run), at dt = 0.01 s and 0.005 s; the per-step
  time includes the control law, the reference and the recording (amortised);
* the bare integrator (held wrench, no control) per step;
* batch throughput of :func:`auvtrack.kernels.run_zoh_batch` in vehicle-steps per second
  at N = 1, 100, 10000 (summaries only), on all numba threads;
* first-call compile time with an empty on-disk cache against a warm cache (fresh
  interpreters with their own ``NUMBA_CACHE_DIR``).

Full loop (``--full``, the default; ``--full-only`` skips the sections above): the
compiled closed loop with the BlueROV2's 8 thrusters (saturating active-set allocation,
first-order lag 0.1 s) and the momentum observer, through
:func:`auvtrack.kernels.simulate_compiled` (a complete ``simulate()`` result) against
:func:`auvtrack.sim.simulate` on the bundled scenarios ``current_observer`` (station
keeping under an unknown current, observer) and ``helix_default`` + observer (k_F = k_T =
2) + the same current: us per RKMK4 step of the compiled loop alone (``run_wall_time_s``),
of the whole call (loop + deriving V', phi_u, ... with the numpy recorder) and of numpy;
and the batch throughput of :func:`auvtrack.kernels.run_compiled_batch` at N = 1, 100,
10000 (wall time, and CPU time per vehicle-step: the work per core, steadier when other jobs
share the machine; the load average after each row).

Targets (issue): <= 0.5 us per integration step after compilation; >= 5e6 vehicle-steps/s.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SRC = str(Path(__file__).resolve().parents[1] / "src")
if SRC not in sys.path:
    sys.path.insert(0, SRC)

from auvtrack import GeometricController, GeometricGains, VehicleState, kernels, load_vehicle, simulate  # noqa: E402
from auvtrack.geometry import euler_zyx_to_matrix, exp_so3  # noqa: E402
from auvtrack.trajectories import helix_with_attitude  # noqa: E402

DURATION = 60.0
RATE = 100.0


def scenario():
    veh = load_vehicle("bluerov2_heavy")
    ctrl = GeometricController(veh, GeometricGains(K=[1.0, 1.5, 2.0], L_nu=30.0, L_omega=1.5, N=15.0))
    traj = helix_with_attitude()
    r0 = traj.sample(0.0)
    x = np.array([2.0, -1.5, 1.5])
    Q = euler_zyx_to_matrix(np.radians([40.0, -30.0, 150.0]))
    nu_r = r0.nu_r0 + np.cross(r0.omega_r, x)
    init = VehicleState.make(r0.p_n + r0.R_nr @ x, r0.R_nr @ Q, np.array([-0.3, 0.0, 0.0]) + Q.T @ nu_r,
                             np.radians([0.0, 0.0, 10.0]) + Q.T @ r0.omega_r)
    return veh, ctrl, traj, init


def best(fn, repeat):
    return best_wall_cpu(fn, repeat)[0]


def best_wall_cpu(fn, repeat):
    """(best wall time, best CPU time of this process) over ``repeat`` calls [s]. On a
    shared machine the CPU time (all threads) is the steadier measure of the work per core:
    it does not count the time the process waits for a core."""
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus)


def machine() -> str:
    model = ""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
        model = next((ln.split(":", 1)[1].strip() for ln in out.splitlines() if ln.startswith("Model name")), "")
    except OSError:
        pass
    import numba

    return (f"{platform.machine()}, nproc {os.cpu_count()}, {model or platform.processor()}; Python "
            f"{platform.python_version()}, numpy {np.__version__}, numba {numba.__version__} "
            f"({numba.get_num_threads()} threads, layer {numba.config.THREADING_LAYER})")


_COMPILE_SNIPPET = r"""
import sys, time
t0 = time.perf_counter()
sys.path.insert(0, {src!r})
sys.path.insert(0, {bench!r})
from bench_kernels import scenario
from auvtrack import kernels
import numpy as np
veh, ctrl, traj, init = scenario()
t1 = time.perf_counter()
kernels.run_zoh(veh, ctrl, traj, init, 0.02, dt=0.005)
t2 = time.perf_counter()
kernels.run_zoh_batch(veh, ctrl, traj, np.stack([kernels.pack_state(init)] * 2), 0.02, dt=0.005)
t3 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2)
"""


def compile_times():
    """(import, first run_zoh, first run_zoh_batch) in s, cold cache then warm cache."""
    code = _COMPILE_SNIPPET.format(src=SRC, bench=str(Path(__file__).resolve().parent))
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for _ in ("cold", "warm"):
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            out.append(tuple(float(v) for v in r.stdout.split()))
    return out


def full_workloads():
    """(name, components dict, duration, dt, rate) of the full-loop benchmark."""
    from auvtrack.control import MomentumObserver, ObserverCompensation
    from auvtrack.disturbances import ConstantCurrent
    from auvtrack.sim.scenario import build_run, bundled_scenario_path, load_scenario

    out = []
    for name in ("current_observer", "helix_default"):
        sc = load_scenario(bundled_scenario_path(name))
        run = build_run(sc)
        comps = dict(plant=run.plant, controller=run.controller, trajectory=run.trajectory, initial=run.initial,
                     actuators=run.actuators, current=run.current, disturbance=run.disturbance,
                     compensator=run.compensator, noise=run.noise)
        if name == "helix_default":
            comps["compensator"] = ObserverCompensation(MomentumObserver(run.controller.params, 2.0, 2.0))
            comps["current"] = ConstantCurrent([0.2, 0.1, 0.0])
            name = "helix_default + observer + current"
        out.append((name, comps, float(sc.simulation.duration), float(sc.simulation.dt),
                    float(sc.simulation.control_rate_hz)))
    return out


def bench_full(args) -> None:
    import numba

    work = full_workloads()
    print("\nfull loop: 8 thrusters (saturating allocation, lag 0.1 s) + momentum observer + constant current")
    print(f"{'workload':>36} {'steps':>6} {'loop [us/step]':>15} {'call [us/step]':>15} {'numpy [us/step]':>16} "
          f"{'loop speed-up':>14} {'saturated':>10} {'max rel. diff (state)':>22}")
    for name, c, duration, dt, rate in work:
        args_ = [c["plant"], c["controller"], c["trajectory"], c["initial"], duration]
        kw = {k: c[k] for k in ("actuators", "current", "disturbance", "compensator", "noise")}
        kw.update(dt=dt, control_rate=rate)
        kernels.simulate_compiled(c["plant"], c["controller"], c["trajectory"], c["initial"], 0.02, **kw)
        n_steps = int(round(duration / dt))
        loops, calls = [], []
        got = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            got = kernels.simulate_compiled(*args_, **kw)
            calls.append(time.perf_counter() - t0)
            loops.append(got.metadata["run_wall_time_s"])
        t0 = time.perf_counter()
        ref = simulate(*args_, **kw)
        tn = time.perf_counter() - t0
        diff = max(float(np.abs(getattr(got, k) - getattr(ref, k)).max() / np.abs(getattr(ref, k)).max())
                   for k in ("p_n", "R_nb", "nu_b", "omega_b", "force_b", "torque_b", "V"))
        print(f"{name:>36} {n_steps:6d} {1e6 * min(loops) / n_steps:15.3f} {1e6 * min(calls) / n_steps:15.1f} "
              f"{1e6 * tn / n_steps:16.1f} {tn / min(loops):14.0f} {ref.saturated.mean():10.3f} {diff:22.2e}")

    name, c, _, dt, rate = work[1]
    kw = {k: c[k] for k in ("actuators", "current", "disturbance", "compensator", "noise")}
    rng = np.random.default_rng(2009)
    sizes = [int(s) for s in args.batch_sizes.split(",") if s]
    X_all = np.empty((max(sizes), 18))
    p, R, nu, om = c["initial"]
    for i in range(max(sizes)):
        X_all[i] = kernels.pack_state((p + rng.normal(size=3), R @ exp_so3(rng.normal(size=3) * 0.5),
                                       nu + 0.1 * rng.normal(size=3), om + 0.05 * rng.normal(size=3)))
    kernels.run_compiled_batch(c["plant"], c["controller"], c["trajectory"], X_all[:2], 0.02, dt=dt, **kw)
    max_threads = numba.config.NUMBA_NUM_THREADS
    n_steps = int(round(args.batch_duration / dt))
    print(f"\nfull-loop batch ({name}; summaries only, {args.batch_duration:g} s per vehicle, dt {dt:g} s, "
          f"{rate:g} Hz; load average before: {os.getloadavg()[0]:.2f}):")
    print(f"{'N':>6} {'threads':>7} {'wall [s]':>9} {'vehicle-steps/s':>16} {'us/vehicle-step':>16} "
          f"{'CPU us/veh-step':>16} {'settled':>8} {'load':>5}")
    for N in sizes:
        for threads in sorted({1, max_threads}):
            numba.set_num_threads(threads)
            out = None

            def batch():
                nonlocal out
                out = kernels.run_compiled_batch(c["plant"], c["controller"], c["trajectory"], X_all[:N],
                                                 args.batch_duration, dt=dt, control_rate=rate, **kw)

            tw, tc = best_wall_cpu(batch, args.repeat if N <= 100 else 2)
            r = N * n_steps / tw
            print(f"{N:6d} {threads:7d} {tw:9.3f} {r:16.3e} {1e6 / r:16.3f} {1e6 * tc / (N * n_steps):16.3f} "
                  f"{float(np.mean(np.isfinite(out.settling_time))):8.2f} {os.getloadavg()[0]:5.2f}")
    numba.set_num_threads(max_threads)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="kernel repeats (best of); numpy runs once per dt")
    ap.add_argument("--numpy-repeat", type=int, default=1)
    ap.add_argument("--batch-sizes", default="1,100,10000")
    ap.add_argument("--batch-duration", type=float, default=10.0, help="simulated s per vehicle in the batch")
    ap.add_argument("--batch-dt", default="0.01,0.005")
    ap.add_argument("--no-compile", action="store_true", help="skip the cold/warm cache measurement")
    ap.add_argument("--full-only", action="store_true", help="only the full loop (thrusters + observer)")
    args = ap.parse_args()

    ok = kernels.available()
    if not ok:
        sys.exit(f"kernels unavailable: {ok.reason}")
    print(f"machine: {machine()}")
    print(f"load average at start: {os.getloadavg()}")
    if args.full_only:
        bench_full(args)
        return
    veh, ctrl, traj, init = scenario()
    kernels.run_zoh(veh, ctrl, traj, init, 0.02, dt=0.005)  # compile (or load the cache) before timing

    print(f"\n60 s closed loop, {RATE:g} Hz ZOH control, recording every period "
          f"({int(DURATION * RATE) + 1} rows)")
    print(f"{'dt [s]':>7} {'steps':>6} {'kernel [us/step]':>17} {'numpy [us/step]':>16} {'speed-up':>9} "
          f"{'max rel. diff':>14}")
    for dt in (0.01, 0.005):
        n_steps = int(round(DURATION / dt))
        tk = best(lambda: kernels.run_zoh(veh, ctrl, traj, init, DURATION, dt=dt), args.repeat)
        res = None

        def ref():
            nonlocal res
            res = simulate(veh, ctrl, traj, init, DURATION, dt=dt, control_rate=RATE)

        tn = best(ref, args.numpy_repeat)
        run = kernels.run_zoh(veh, ctrl, traj, init, DURATION, dt=dt)
        diff = max(float(np.abs(getattr(run, k) - getattr(res, k)).max() / np.abs(getattr(res, k)).max())
                   for k in ("p_n", "R_nb", "nu_b", "omega_b", "force_b", "torque_b", "V"))
        print(f"{dt:7.3f} {n_steps:6d} {1e6 * tk / n_steps:17.3f} {1e6 * tn / n_steps:16.1f} "
              f"{tn / tk:9.0f} {diff:14.2e}")

    # the bare integrator: held wrench, no control / reference / recording
    x0 = kernels.pack_state(init)
    f, tq = np.array([1.0, -2.0, 3.0]), np.array([0.1, 0.2, -0.1])
    kernels.integrate_zoh_steps(kernels.pack_params(veh), x0, f, tq, 0.005, 10, False, np.zeros(3))
    n_bare = 200_000
    tb = best(lambda: kernels.integrate_zoh_steps(kernels.pack_params(veh), x0, f, tq, 0.005, n_bare, False,
                                                  np.zeros(3)), args.repeat)
    print(f"bare RKMK4 step (held wrench, plant only): {1e6 * tb / n_bare:.3f} us/step")

    # batch throughput
    rng = np.random.default_rng(2009)
    sizes = [int(s) for s in args.batch_sizes.split(",") if s]
    X_all = np.empty((max(sizes), 18))
    for i in range(max(sizes)):
        p, R, nu, om = init
        X_all[i] = kernels.pack_state((p + rng.normal(size=3), R @ exp_so3(rng.normal(size=3) * 0.5),
                                       nu + 0.1 * rng.normal(size=3), om + 0.05 * rng.normal(size=3)))
    kernels.run_zoh_batch(veh, ctrl, traj, X_all[:2], 0.02, dt=0.005)  # compile
    import numba

    print(f"\nnumba threading layer in use: {numba.threading_layer()}")
    max_threads = numba.config.NUMBA_NUM_THREADS
    print(f"\nbatch throughput (summaries only, {args.batch_duration:g} s per vehicle, 100 Hz control; "
          f"load average before: {os.getloadavg()[0]:.2f}):")
    print(f"{'dt [s]':>7} {'N':>6} {'threads':>7} {'wall [s]':>9} {'vehicle-steps/s':>16} {'us/vehicle-step':>16} "
          f"{'settled':>8}")
    for dt in (float(s) for s in args.batch_dt.split(",")):
        n_steps = int(round(args.batch_duration / dt))
        for N in sizes:
            X0 = X_all[:N]
            for threads in sorted({1, max_threads}):
                numba.set_num_threads(threads)
                out = None

                def batch():
                    nonlocal out
                    out = kernels.run_zoh_batch(veh, ctrl, traj, X0, args.batch_duration, dt=dt)

                tw = best(batch, args.repeat if N <= 100 else 2)
                rate = N * n_steps / tw
                settled = float(np.mean(np.isfinite(out.settling_time)))
                print(f"{dt:7.3f} {N:6d} {threads:7d} {tw:9.3f} {rate:16.3e} {1e6 / rate:16.3f} {settled:8.2f}")
    numba.set_num_threads(max_threads)
    print(f"load average after: {os.getloadavg()[0]:.2f}")

    bench_full(args)

    if not args.no_compile:
        (ci, c1, cb), (wi, w1, wb) = compile_times()
        print("\ncompile (fresh interpreter, own NUMBA_CACHE_DIR):")
        print(f"  cold cache: import {ci:.2f} s, first run_zoh {c1:.2f} s, first run_zoh_batch {cb:.2f} s")
        print(f"  warm cache: import {wi:.2f} s, first run_zoh {w1:.2f} s, first run_zoh_batch {wb:.2f} s")


if __name__ == "__main__":
    main()
