"""End-to-end benchmark of the bundled almost-global study (10,000 runs + 6 saddle runs;
the BlueROV2 Heavy half with its eight thrusters, allocation and lag, on the compiled full loop).

    PYTHONPATH=src python benchmarks/bench_study.py [--runs 10000] [--scheduler local|serial|ADDRESS]

Measures, in one process: the whole ``run_study`` (cluster start, sampling, compiled full-loop
batch kernel, metrics, Zarr writes; summaries only), the peak resident memory of this process
and of the Dask workers, the report, and as baseline the numpy ``simulate()`` cost per
run on a few runs of the same study (``engine="reference"``), extrapolated to all runs.
Targets (issue): under 20 s on 2 cores, peak memory under 1 GiB.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _cpu_s() -> float:
    """User + system CPU time of this process [s]: on a shared machine the steadier measure
    of the work (the wall time also counts the waits for a core)."""
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=10_000)
    ap.add_argument("--scheduler", default="local")
    ap.add_argument("--baseline-runs", type=int, default=4)
    a = ap.parse_args()

    from auvtrack.studies import analysis, load_study
    from auvtrack.studies.runner import run_chunk, run_study
    from auvtrack.studies.store import open_results

    print(f"machine: nproc {os.cpu_count()}, load average {os.getloadavg()} (start)")
    study = load_study("almost_global")
    # compile / fill the numba cache outside the timing, in another process: the client of
    # `auvtrack sweep` never imports numba (the workers do), and its peak memory is measured
    src = str(Path(__file__).resolve().parents[1] / "src")
    subprocess.run([sys.executable, "-c", "import sys; sys.path.insert(0, sys.argv[1]); "
                    "from auvtrack.studies import load_study; from auvtrack.studies.runner import run_chunk; "
                    "run_chunk(load_study('almost_global'), 0, 2)", src], check=True)
    tmp = Path(tempfile.mkdtemp(prefix="bench_study_"))
    worker_rss, worker_cpu = [], []
    try:
        c0 = _cpu_s()
        t0 = time.perf_counter()
        cluster = None
        sched = a.scheduler
        if sched == "local":  # the same LocalCluster run_study would start, kept to ask the workers' peak RSS
            from distributed import Client, LocalCluster

            cluster = LocalCluster(n_workers=os.cpu_count(), threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
            sched = cluster.scheduler_address
        res = run_study(study, tmp, runs=a.runs, scheduler=sched, progress=False)
        wall = time.perf_counter() - t0
        client_cpu = _cpu_s() - c0
        if cluster is not None:
            with Client(cluster) as client:
                worker_rss = list(client.run(_rss_mib).values())
                worker_cpu = list(client.run(_cpu_s).values())
            cluster.close()
            print(f"peak RSS of the Dask workers: {', '.join(f'{r:.0f}' for r in worker_rss)} MiB")
            print(f"CPU time: client {client_cpu:.1f} s, workers {', '.join(f'{c:.1f}' for c in worker_cpu)} s "
                  f"(sum {client_cpu + sum(worker_cpu):.1f} s; on two free cores the wall time is about "
                  f"max(workers) plus the cluster start)")
        ds = open_results(res.store)
        summary = analysis.summarize(ds, open_results(res.store, group="saddles"))
        size = sum(f.stat().st_size for f in res.store.rglob("*") if f.is_file())
        print(f"study: {a.runs} runs + saddles, scheduler {res.scheduler}: {wall:.2f} s end to end "
              f"({a.runs / wall:.0f} runs/s), store {size / 2**20:.1f} MiB")
        print(f"peak RSS of this process: {_rss_mib():.0f} MiB"
              + (f"; client + workers {_rss_mib() + sum(worker_rss):.0f} MiB" if worker_rss else ""))
        print(f"load average after the study: {os.getloadavg()}")
        print(analysis.report(summary))
        if a.baseline_runs <= 0:  # no baseline asked (the study's numbers above stand alone)
            return
        # numpy reference per-run cost on the same study
        t1 = time.perf_counter()
        ref = run_chunk(study, 0, a.baseline_runs, engine="reference")
        per_run = (time.perf_counter() - t1) / a.baseline_runs
        assert (ref["path"] == 0).all()
        t2 = time.perf_counter()
        ker = run_chunk(study, 0, 500)
        per_run_k = (time.perf_counter() - t2) / 500
        print(f"numpy simulate(): {per_run:.2f} s per run (mean of {a.baseline_runs}, both vehicles) -> "
              f"{per_run * a.runs / 3600:.2f} h for {a.runs} runs on one core")
        print(f"compiled, in process (500 runs, all threads): {1e3 * per_run_k:.2f} ms per run; "
              f"speed-up of the study end to end over numpy on one core: {per_run * a.runs / wall:.0f}x")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
