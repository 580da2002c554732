"""Peak memory of a long ``auvtrack run`` (issue 7 item 14: a 3600 s run under 200 MB peak).

    python benchmarks/bench_memory.py [--duration 3600] [--main-ref main] [--no-main] [--src PATH]

The default scenario (helix_default: BlueROV2 Heavy with its 8 thrusters, recorded every
control period, 0.01 s) with ``duration`` set to 3600 s: 360 001 samples, a 277 MB results
file. Each variant runs in a fresh child process; its peak resident memory is the child's
``ru_maxrss`` (``os.wait4``), its wall time the child's. Variants:

* ``main``: the current main's ``auvtrack run -q`` (whole result, xarray writer): the baseline;
* ``this, whole``: this tree's ``auvtrack run -q`` (the result as one piece through the
  streaming writer; the compiled loop still builds the whole result);
* ``this, streamed``: what ``auvtrack run`` does once the compiled loop yields pieces:
  ``cli.stream_run`` over ``kernels.run_scenario_compiled_chunks(sc, CHUNK_RECORDS)``,
  then the figure from the file (``cli._draw_file``). Where ``auvtrack.kernels`` has no
  ``run_scenario_compiled_chunks`` yet (helper kcov's branch), a stand-in feeds the same
  number of samples: the first 60 s of the run, compiled once, repeated with shifted times
  (``pieces(CHUNK_RECORDS)``), so the consumer (writer, summary, figure) is measured at full
  size while the loop's own memory is the 60 s run's. The line printed says which.

``--src PATH`` (repeatable) runs the streamed variant on other trees (e.g. this branch
with kcov's ``kernels/``, where the real chunked loop runs). Prints the load average before and after (a shared machine; docs/performance.md).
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

_STREAMED = r"""
import sys, time
from pathlib import Path
import numpy as np
from auvtrack import cli, kernels
from auvtrack.sim.result import SimulationResult
from auvtrack.sim.scenario import load_scenario, parse_scenario

scenario, results, figure, duration = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]), float(sys.argv[4])
sc = load_scenario(scenario)
chunks = getattr(kernels, "run_scenario_compiled_chunks", None)
if chunks is not None:
    how = "kernels.run_scenario_compiled_chunks"
    pieces = chunks(sc, cli.CHUNK_RECORDS)
else:
    how = "stand-in: the first 60 s repeated"
    head = parse_scenario(scenario.read_text().replace(f"duration = {duration}", "duration = 60.0"), "head.toml")
    first = kernels.run_scenario_compiled(head)[:-1]  # 6000 samples; the run's last sample comes from the end
    span = 60.0
    n_rep = int(round(duration / span))

    def pieces_of():
        for i in range(n_rep + 1):
            block = first if i < n_rep else first[:1]
            shifted = SimulationResult(block.t + i * span, {k: np.array(v) for k, v in block.arrays.items()},
                                       thrusters=block.thrusters, status=block.status, message=block.message,
                                       metadata=block.metadata, info=block.info)
            yield from shifted.pieces(cli.CHUNK_RECORDS)

    pieces = pieces_of()
t0 = time.perf_counter()
run = cli.stream_run(pieces, results)
cli._draw_file(results, figure, "long run")
print(f"{how}: {run.n_samples} samples, {results.stat().st_size / 1e6:.0f} MB file, "
      f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
"""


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
                    help="tree of a streamed variant (repeatable; default: this one)")
    a = ap.parse_args()

    print(f"load average {os.getloadavg()} (start), nproc {os.cpu_count()}, {time.strftime('%Y-%m-%d %H:%M:%S %Z')}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_memory_") as tmp:
        tmp = Path(tmp)
        scen = long_scenario(tmp, a.duration, SRC)
        variants = [("this, whole", SRC, [sys.executable, "-m", "auvtrack", "run", str(scen), "-q", "-o", "."])]
        if not a.no_main:
            variants.insert(0, ("main", export_tree(HERE.parent, a.main_ref),
                                [sys.executable, "-m", "auvtrack", "run", str(scen), "-q", "-o", "."]))
        for src in a.src or [SRC]:
            label = "this, streamed" + ("" if src.resolve() == SRC else f" ({src})")
            variants.append((label, src.resolve(),
                             [sys.executable, "-c", _STREAMED, str(scen), "long.nc", "long.png", repr(a.duration)]))
        for i, (name, src, cmd) in enumerate(variants):
            out = tmp / f"variant{i}"
            out.mkdir()
            # warm the numba cache of that tree on a short run (not measured)
            run_child([sys.executable, "-m", "auvtrack", "run", "-q", "--no-figure", "-o", "."], env=child_env(src),
                      cwd=out)
            wall, mib, code, err = run_child(cmd, env=child_env(src), cwd=out)
            if code not in (0, 3):
                raise SystemExit(f"{name}: exit {code}\n{err}")
            note = err.strip().splitlines()[-1] if name.startswith("this, streamed") and err.strip() else ""
            rows.append((name, mib, wall, (out / "long.nc").stat().st_size / 1e6, note))
            print(f"  {name}: {mib:.0f} MiB, {wall:.1f} s", flush=True)
    print(f"load average {os.getloadavg()} (end)")
    w = max(len(r[0]) for r in rows)
    print(f"{'variant':{w}s} {'peak RSS [MiB]':>15s} {'wall [s]':>9s} {'file [MB]':>10s}")
    for name, mib, wall, size, note in rows:
        print(f"{name:{w}s} {mib:15.0f} {wall:9.1f} {size:10.0f}  {note}")


if __name__ == "__main__":
    main()
