"""Cost of the scenario checks added in session 8 (issue 7): the internal model's bound (15)
(``ConingChannel.peak_ratio``), the speed check of disturbances and currents against the
step, tether, vehicle and period checks. Times ``load_scenario`` + ``build_run`` of every
bundled scenario, ``load_study("almost_global")`` (each grid cell is built), and
``peak_ratio`` alone on three channels (few turns, the bundled one, >5000 turns). Session 9
added the run's step check, ``check_step_sizes_of_run`` (which every ``simulate`` and
compiled run calls first; it now samples the reference's turn at up to 101 control
instants): timed per bundled scenario as ``step:<name>``. With
``--baseline SRC`` (the ``src`` folder of a checkout before the checks, e.g. a worktree of
5264c20) the scenario and study timings run on that code too, interleaved, in the same
conditions; compare only within one run.

    python benchmarks/bench_scenario_checks.py [--baseline /path/to/old/src]
"""

import argparse
import os
import subprocess
import sys

BUILD = r"""
import glob, os, time, warnings
warnings.simplefilter("ignore")
import auvtrack
from auvtrack.sim.scenario import build_run, load_scenario
from auvtrack.studies import load_study
folder = os.path.join(os.path.dirname(auvtrack.__file__), "scenarios")
files = sorted(glob.glob(os.path.join(folder, "*.toml")))
for f in files:  # warm: imports, vehicle files, scipy
    build_run(load_scenario(f))
rows = []
for f in files:
    best = 1e9
    for _ in range(5):
        t0 = time.perf_counter(); build_run(load_scenario(f)); best = min(best, time.perf_counter() - t0)
    rows.append((os.path.basename(f)[:-5], best))
best = 1e9
for _ in range(3):
    t0 = time.perf_counter(); load_study("almost_global"); best = min(best, time.perf_counter() - t0)
rows.append(("study:almost_global", best))
from auvtrack.sim.simulate import check_step_sizes_of_run, run_timing
for f in files:  # the run's step check, as simulate calls it
    sc = load_scenario(f); run = build_run(sc); sim = sc.simulation
    rate = None if sim.control_rate_hz == "continuous" else sim.control_rate_hz
    tm = run_timing(sim.duration, sim.dt, rate, sim.record_dt)
    best = 1e9
    for _ in range(5):
        t0 = time.perf_counter()
        check_step_sizes_of_run(run.plant, run.controller, run.trajectory, run.initial, tm, run.compensator,
                                run.actuators)
        best = min(best, time.perf_counter() - t0)
    rows.append(("step:" + os.path.basename(f)[:-5], best))
print(";".join(f"{n}={t:.5f}" for n, t in rows))
"""


def _timings(src: str) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=src, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-c", BUILD], env=env, capture_output=True, text=True, check=True)
    return {k: float(v) for k, v in (item.split("=") for item in p.stdout.strip().split(";"))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", help="src folder of the code before the checks")
    args = ap.parse_args()
    import time

    import numpy as np

    from auvtrack.disturbances.internal_model import ConingChannel

    print("load average", os.getloadavg())
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    now = _timings(here)
    old = _timings(args.baseline) if args.baseline else {}
    now2 = _timings(here) if args.baseline else {}  # interleaved: now, before, now
    print(f"{'load_scenario + build_run [ms]':36s} {'now':>9s} {'before':>9s}")
    for name, t in now.items():
        t = min(t, now2.get(name, t))
        b = f"{1e3 * old[name]:9.2f}" if name in old else f"{'-':>9s}"
        print(f"{name:36s} {1e3 * t:9.2f} {b}")
    for prefix, label in (("", "all bundled scenarios"), ("step:", "step checks of all bundled")):
        names = [n for n in now if (n.startswith(prefix) if prefix else ":" not in n)]
        total = sum(min(now[n], now2.get(n, now[n])) for n in names)
        if old:
            print(f"{label:36s} {1e3 * total:9.2f} {1e3 * sum(old.get(n, 0.0) for n in names):9.2f}")
    channels = {
        "few turns (60 s, 4 deg/s)": (ConingChannel(P=[0.01] * 3, estimate0=[5, -3, 2], Xi0=[0.1, 0, 0.2], eps=0.02,
                                                    zeta=np.radians([0, 2, 4]), kappa=0.01), 60.0),
        "2000 turns (grid 4e4)": (ConingChannel(P=np.eye(3), estimate0=[0.3, 0, 0], Xi0=[0.5, 0.2, 0], eps=0.01,
                                                zeta=[0, 0, 2 * np.pi * 2000 / 600], kappa=0.1), 600.0),
        "1e5 turns (decay-angle bound)": (ConingChannel(P=np.eye(3), estimate0=[0.3, 0, 0], Xi0=[0.5, 0.2, 0],
                                                        eps=1e-3, zeta=[0, 0, 62.8], kappa=0.1), 1e4),
    }
    for name, (ch, T) in channels.items():
        ch.peak_ratio(T)
        best = 1e9
        for _ in range(5):
            t0 = time.perf_counter(); ch.peak_ratio(T); best = min(best, time.perf_counter() - t0)
        print(f"peak_ratio, {name:30s} {1e3 * best:9.2f} ms")


if __name__ == "__main__":
    main()
