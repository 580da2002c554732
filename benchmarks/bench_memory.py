"""Peak memory of a long ``auvtrack run`` (issue 7 item 14: a 3600 s run under 200 MB peak).

    python benchmarks/bench_memory.py [--duration 3600] [--main-ref main] [--no-main] [--src PATH]

The default scenario (helix_default: BlueROV2 Heavy with its 8 thrusters, recorded every
control period, 0.01 s) with ``duration`` set to 3600 s: 360 001 samples, a 277 MB results
file. Each variant runs in a fresh child process, the numba cache warmed first by a short
run of the same tree (not measured); its peak resident memory is the child's
``ru_maxrss`` from ``os.wait4`` (the larger of the process and the figure process it
forks and waits for), its wall time the child's. Variants:

* ``main``: ``auvtrack run -q`` of ``--main-ref`` (``git archive``): the baseline, same run;
* ``this``: this tree's ``auvtrack run -q`` (streamed pieces, the figure in a forked process);
* ``this, --no-figure``: the run and its file alone;
* ``this, in-process figure``: ``AUVTRACK_FIGURE_PROCESS=0`` (matplotlib in the same process).

``--src PATH`` (repeatable) measures other trees instead of this one. The peak is printed in
MiB and in MB (10^6 bytes; the target's unit), with the load average before and after (a
shared machine; docs/performance.md).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_run import SRC, child_env, export_tree, run_child  # noqa: E402

TARGET_MB = 200.0


def long_scenario(folder: Path, duration: float, src: Path) -> Path:
    """The default scenario with ``duration``, written to ``folder``."""
    sys.path.insert(0, str(src))
    from auvtrack.sim.scenario import DEFAULT_SCENARIO, bundled_scenario_path

    text = bundled_scenario_path(DEFAULT_SCENARIO).read_text()
    assert "duration = 60.0" in text
    path = folder / "long.toml"
    text = text.replace("duration = 60.0", f"duration = {duration}").replace('"helix_default.nc"', '"long.nc"')
    path.write_text(text.replace('"helix_default.png"', '"long.png"'))
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=3600.0)
    ap.add_argument("--main-ref", default="main")
    ap.add_argument("--no-main", action="store_true")
    ap.add_argument("--src", type=Path, action="append", default=None,
                    help="tree to measure instead of this one (repeatable)")
    a = ap.parse_args()

    print(f"load average {os.getloadavg()} (start), nproc {os.cpu_count()}, {time.strftime('%Y-%m-%d %H:%M:%S %Z')}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_memory_") as tmp:
        tmp = Path(tmp)
        scen = long_scenario(tmp, a.duration, SRC)
        run = [sys.executable, "-m", "auvtrack", "run", str(scen), "-q", "-o", "."]
        variants = []
        if not a.no_main:
            variants.append(("main", export_tree(HERE.parent, a.main_ref), run, {}))
        for src in a.src or [SRC]:
            tag = "this" if src.resolve() == SRC else str(src)
            variants += [(tag, src.resolve(), run, {}),
                         (f"{tag}, --no-figure", src.resolve(), run + ["--no-figure"], {}),
                         (f"{tag}, in-process figure", src.resolve(), run, {"AUVTRACK_FIGURE_PROCESS": "0"})]
        for i, (name, src, cmd, extra) in enumerate(variants):
            out = tmp / f"variant{i}"
            out.mkdir()
            env = dict(child_env(src), **extra)
            # warm the numba cache of that tree on a short run (not measured)
            run_child([sys.executable, "-m", "auvtrack", "run", "-q", "--no-figure", "-o", "."], env=env, cwd=out)
            wall, mib, code, err = run_child(cmd, env=env, cwd=out)
            if code not in (0, 3):
                raise SystemExit(f"{name}: exit {code}\n{err}")
            rows.append((name, mib, wall, (out / "long.nc").stat().st_size / 1e6))
            print(f"  {name}: {mib:.0f} MiB, {wall:.1f} s", flush=True)
    print(f"load average {os.getloadavg()} (end)")
    w = max(len(r[0]) for r in rows)
    print(f"{'variant':{w}s} {'peak RSS [MiB]':>15s} {'[MB]':>7s} {'< 200 MB':>9s} {'wall [s]':>9s} {'file [MB]':>10s}")
    for name, mib, wall, size in rows:
        mb = mib * 2**20 / 1e6
        print(f"{name:{w}s} {mib:15.0f} {mb:7.0f} {'yes' if mb < TARGET_MB else 'no':>9s} {wall:9.1f} {size:10.0f}")


if __name__ == "__main__":
    main()
