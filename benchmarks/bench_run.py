"""``auvtrack run`` end to end, in fresh processes (issue 8: under 2 s warm for the default scenario).

    python benchmarks/bench_run.py [--repeat 5] [--scenario helix_default] [--main-ref main] [--no-main]

Times ``python -m auvtrack run -q -o TMP [SCENARIO]`` as a child process, wall clock and
peak RSS (``os.wait4``), for

* this tree (the ``src`` beside this script), ``--engine auto`` (compiled when supported);
* this tree, ``--no-figure`` (the figure's share);
* this tree, ``--engine reference`` (the numpy loop: a baseline);
* the current main (``git archive MAIN_REF src`` exported once to
  ``$TMPDIR/auvtrack-bench-<commit>``), ``--engine auto`` and ``--engine reference``: the
  baselines of the same run.

Every variant runs once first (warm numba cache, file-system cache), then the variants
take turns ``--repeat`` times so that the machine's load falls on all of them alike. The
load average is printed before and after (the development machine is shared: compare the
rows of one run only; docs/performance.md). The child's CPU time (user + system, from
``os.wait4``) is printed too: on a loaded machine it moves much less than the wall time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"


LAST_CPU = [0.0]  # CPU time (user + system) [s] of the last child, for the caller that wants it


def run_child(cmd: list[str], *, env: dict[str, str], cwd: str | Path) -> tuple[float, float, int, str]:
    """Run ``cmd``; returns (wall time [s], peak RSS of the child [MiB], exit code, stderr);
    the child's CPU time (user + system) is left in ``LAST_CPU[0]``."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    LAST_CPU[0] = usage.ru_utime + usage.ru_stime
    return wall, usage.ru_maxrss / 1024, proc.returncode, err


def export_tree(repo: Path, ref: str) -> Path:
    """``src`` of ``ref`` exported once (``git archive``) to a folder named by its commit."""
    sha = subprocess.run(["git", "-C", str(repo), "rev-parse", ref], check=True, capture_output=True,
                         text=True).stdout.strip()
    dest = Path(tempfile.gettempdir()) / f"auvtrack-bench-{sha[:12]}"
    if not (dest / "src" / "auvtrack").is_dir():
        dest.mkdir(parents=True, exist_ok=True)
        archive = subprocess.run(["git", "-C", str(repo), "archive", sha, "src"], check=True, capture_output=True)
        subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return dest / "src"


def child_env(src: Path) -> dict[str, str]:
    env = dict(os.environ, PYTHONPATH=str(src), MPLBACKEND="Agg")
    env.pop("AUVTRACK_TEST_WRITE_DELAY", None)
    return env


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenario", default=None, help="scenario name or file (default: the default scenario)")
    ap.add_argument("--main-ref", default="main", help="git ref of the baseline (default: main)")
    ap.add_argument("--no-main", action="store_true", help="skip the main baseline")
    ap.add_argument("--extra-src", type=Path, action="append", default=[], metavar="PATH",
                    help="also time another tree's src (repeatable), --engine auto")
    a = ap.parse_args()

    scen = [] if a.scenario is None else [a.scenario]
    variants: dict[str, tuple[Path, list[str]]] = {
        "this, auto": (SRC, []),
        "this, --no-figure": (SRC, ["--no-figure"]),
        "this, --engine reference": (SRC, ["--engine", "reference"]),
    }
    for extra in a.extra_src:
        variants[f"{extra}, auto"] = (extra.resolve(), [])
    if not a.no_main:
        main_src = export_tree(HERE.parent, a.main_ref)
        variants["main, auto"] = (main_src, [])
        variants["main, --engine reference"] = (main_src, ["--engine", "reference"])
    print(f"load average {os.getloadavg()} (start), nproc {os.cpu_count()}, {time.strftime('%Y-%m-%d %H:%M:%S %Z')}")
    times: dict[str, list[float]] = {k: [] for k in variants}
    cpu: dict[str, list[float]] = {k: [] for k in variants}
    rss: dict[str, list[float]] = {k: [] for k in variants}
    with tempfile.TemporaryDirectory(prefix="bench_run_") as tmp:
        for rep in range(a.repeat + 1):  # round 0: warm-up (numba cache, file cache), not counted
            for i, (name, (src, extra)) in enumerate(variants.items()):
                out = Path(tmp) / f"variant{i}"
                out.mkdir(exist_ok=True)
                cmd = [sys.executable, "-m", "auvtrack", "run", *scen, "-q", "-o", str(out), *extra]
                wall, mib, code, err = run_child(cmd, env=child_env(src), cwd=out)
                if code not in (0, 3):
                    raise SystemExit(f"{name}: exit {code}\n{err}")
                if rep:
                    times[name].append(wall)
                    cpu[name].append(LAST_CPU[0])
                    rss[name].append(mib)
    print(f"load average {os.getloadavg()} (end)")
    w = max(28, *(len(k) for k in variants))
    print(f"{'variant':{w}s} {'wall min [s]':>12s} {'median':>8s} {'max':>8s} {'CPU min [s]':>12s} {'median':>8s} "
          f"{'peak RSS [MiB]':>15s}")
    for name in variants:
        ts, cs = times[name], cpu[name]
        print(f"{name:{w}s} {min(ts):12.2f} {statistics.median(ts):8.2f} {max(ts):8.2f} {min(cs):12.2f} "
              f"{statistics.median(cs):8.2f} {max(rss[name]):15.0f}")


if __name__ == "__main__":
    main()
