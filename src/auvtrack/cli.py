"""The ``auvtrack`` command line.

Exit codes (stable, for scripts):

=====  ==========================================================
0      success
2      bad usage or an invalid scenario / vehicle file (message names the key)
3      the simulation ran but diverged (results are still written)
4      a file could not be read or written (missing, a folder, not UTF-8, too large, ...)
130    interrupted by SIGINT (Ctrl-C); 143: terminated by SIGTERM
1      an unexpected internal error (a bug: please report it)
=====  ==========================================================

Output paths are checked before the simulation starts; see ``docs/failures.md``.
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import threading
import warnings
from pathlib import Path
from typing import NamedTuple, Sequence

from . import __version__
from .errors import AuvtrackError, ConfigError, InputFileError, NotCompiledError, ResultFileError, describe

EXIT_OK, EXIT_INTERNAL, EXIT_CONFIG, EXIT_DIVERGED, EXIT_IO = 0, 1, 2, 3, 4
EXIT_SIGINT, EXIT_SIGTERM = 130, 143

__all__ = ["main", "console_main", "build_parser"]


def _output_folder(out: Path, option: str) -> Path:
    """``out`` if it is an existing, writable folder, else a ResultFileError (exit 4) that
    says which of the three it is not (checked before any work)."""
    from .io.files import check_utf8_name

    check_utf8_name(out, option, ResultFileError)  # NUL, beyond PATH_MAX: before exists() raises
    if not out.exists():
        raise ResultFileError(f"{option}: folder {describe(str(out))} does not exist")
    if not out.is_dir():
        raise ResultFileError(f"{option}: {describe(str(out))} is not a folder")
    if not os.access(out, os.W_OK):
        raise ResultFileError(f"{option}: folder {describe(str(out))} is not writable")
    return out


def _path_arg(text: str) -> Path:
    """An argparse path: an empty string is a usage error (``Path("")`` would be ``.``)."""
    if text == "":
        raise argparse.ArgumentTypeError("expected a path, got an empty string")
    return Path(text)


def _input_arg(text: str) -> str:
    """An input file (or bundled name) argument: not empty, and no trailing slash
    (``Path("s.toml/")`` is ``s.toml``, so ``run s.toml/`` had run the file)."""
    if text == "":
        raise argparse.ArgumentTypeError("expected a file, got ''")
    from .io.files import folder_ending

    if folder_ending(text):  # Path("s.toml/.") is s.toml
        raise argparse.ArgumentTypeError(f"{describe(text)}: a trailing slash names a folder; expected a file")
    return text


def _output_file_arg(text: str) -> Path:
    """An output *file* option (``--results``, ``--figure``, plot's ``-o``): not empty, no
    trailing slash (``r.nc/`` names a folder, yet ``Path`` drops the slash)."""
    from .io.files import folder_ending

    if folder_ending(text) and text.strip("/" + os.sep):  # "/" alone: the root, refused as a folder later
        raise argparse.ArgumentTypeError(f"{describe(text)}: a trailing slash names a folder; expected a file name")
    return _path_arg(text)


def _input_path_arg(text: str) -> Path:
    return Path(_input_arg(text))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="auvtrack",
        description="Geometric trajectory tracking of AUVs on SE(3) (Sanyal & Chyba 2009, with errata).",
        epilog="Exit codes: 0 ok, 2 invalid input, 3 diverged, 4 file error, 1 internal error.",
    )
    p.add_argument("--version", action="version", version=f"auvtrack {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", help="simulate a scenario file (default: the bundled helix demo)",
                         description="Simulate a scenario and write a results file (netCDF) and a figure (PNG).")
    run.add_argument("scenario", nargs="?", default=None, type=_input_arg,
                     help="scenario TOML file or bundled scenario name (see 'auvtrack scenarios'); "
                          "default: helix_default")
    run.add_argument("-o", "--output-dir", type=_path_arg, default=Path("."),
                     help="folder for the results file and figure (default: current folder)")
    run.add_argument("--results", type=_output_file_arg, default=None, help="results file path (overrides [output].results)")
    run.add_argument("--figure", type=_output_file_arg, default=None, help="figure path (overrides [output].figure)")
    run.add_argument("--no-figure", action="store_true", help="do not draw the figure")
    run.add_argument("-q", "--quiet", action="store_true", help="no progress bar, summary only")
    run.add_argument("--engine", choices=("auto", "compiled", "reference"), default="auto",
                     help="auto (default): the compiled loop (numba, the 'fast' extra) when the scenario's parts "
                          "are compiled, else the numpy reference; compiled: require it; reference: numpy")
    run.add_argument("--compress", action="store_true",
                     help="compress the results file (zlib level 4, lossless; about 1.5x smaller, slower to write)")

    plot = sub.add_parser("plot", help="redraw the figure from a results file",
                          description="Draw the tracking figure from a results file written by 'auvtrack run'.")
    plot.add_argument("result", type=_input_path_arg, help="results file (.nc)")
    plot.add_argument("more", type=_input_path_arg, nargs="*", metavar="MORE", help="further results files (with --overlay)")
    plot.add_argument("-o", "--output", type=_output_file_arg, default=None,
                      help="figure path (default: RESULT with .png; RESULT_3d.png with --3d, "
                           "RESULT_overlay.png with --overlay)")
    plot.add_argument("--3d", dest="three_d", action="store_true",
                      help="3D path against the reference with body frames (NED, down is down)")
    plot.add_argument("--overlay", action="store_true",
                      help="all the results files in one figure: 3D paths, position and attitude errors")

    veh = sub.add_parser("vehicles", help="list the bundled vehicles",
                         description="List the bundled vehicles with their main parameters.")
    veh.add_argument("-v", "--verbose", action="store_true", help="also print every parameter's source")

    sub.add_parser("scenarios", help="list the bundled scenarios", description="List the bundled scenario files.")

    cmp_ = sub.add_parser("compare", help="run a scenario with several controllers and compare them",
                          description="Run one scenario once per controller (same vehicle, reference, initial "
                                      "state, disturbances and thrusters) and print one table and one overlay figure.")
    cmp_.add_argument("scenario", type=_input_arg, help="scenario TOML file or bundled name (e.g. compare_flip)")
    cmp_.add_argument("--controllers", default="geometric,euler_pid,quaternion,sliding_mode,open_loop",
                      help="comma-separated controller types (default: all five)")
    cmp_.add_argument("-o", "--output-dir", type=_path_arg, default=Path("."),
                      help="folder for the table (CSV) and the overlay figure (default: current folder)")
    cmp_.add_argument("--no-figure", action="store_true", help="do not draw the overlay figure")
    _add_sweep_parser(sub)
    _add_animate_parser(sub)
    _add_report_parser(sub)
    return p


def _err(msg: str) -> None:
    print(f"auvtrack: error: {msg}", file=sys.stderr)


def _cmd_run(args) -> int:
    from .sim.scenario import DEFAULT_SCENARIO, load_scenario

    if args.no_figure and args.figure is not None:  # one of them would be ignored
        raise ConfigError(f"--figure {describe(str(args.figure))} and --no-figure: expected one of the two")
    sc = load_scenario(args.scenario if args.scenario is not None else DEFAULT_SCENARIO)
    out = _output_folder(args.output_dir, "--output-dir")
    name = sc.scenario.name
    results = args.results or out / (sc.output.results or f"{name}.nc")
    # --figure overrides [output] figure = "" (no figure) as the command line overrides the file
    figure = None if args.no_figure else (args.figure or (None if sc.output.figure == "" else
                                                          out / (sc.output.figure or f"{name}.png")))
    _check_outputs(results, figure, _input_files(sc, args.scenario))
    # the figure is drawn in a forked process that imports matplotlib meanwhile (plotting/worker.py)
    from .plotting.worker import FigureProcess

    worker = FigureProcess.start(_draw_file) if figure is not None else None
    try:
        return _run_and_report(args, sc, results, figure, worker)
    finally:
        if worker is not None:
            worker.close()


def _run_and_report(args, sc, results: Path, figure: Path | None, worker) -> int:
    """``auvtrack run`` after its checks: the run, its summary, the figure (by ``worker``,
    a :class:`~auvtrack.plotting.worker.FigureProcess`, when there is one)."""
    name = sc.scenario.name
    bar = None
    progress = None
    if not args.quiet:
        from tqdm import tqdm

        # shown only after 2 s and only on a terminal (disable=None)
        bar = tqdm(total=100, desc=name, unit="%", delay=2.0, leave=False, file=sys.stderr, disable=None,
                   bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}")

        def progress(frac: float) -> None:
            pct = int(100 * frac)
            if pct > bar.n:
                bar.update(pct - bar.n)

    if not args.quiet and args.engine != "reference":
        _announce_compilation()
    try:
        run = stream_run(_run_pieces(sc, args.engine, progress), results, compress=args.compress)
    finally:
        if bar is not None:
            bar.close()
    summary = run.summary
    print(f"scenario   {name}: {sc.scenario.description}")
    info = run.info
    print(f"vehicle    {info.vehicle}    trajectory {info.trajectory}")
    print(f"controller {info.controller}")
    if "model_mismatch" in run.metadata:  # a scenario fact (run_scenario), not a component's
        print(f"model      controller's model differs from the plant: {run.metadata['model_mismatch']}")
    if info.measurement_noise != "none":
        print(f"noise      {info.measurement_noise}")
    print(f"run        {info.duration:g} s, dt {info.dt:g} s, "
          f"{info.control_mode} at {info.control_rate_hz:g} Hz, "
          f"wall time {info.wall_time_s:.2f} s")
    why = run.metadata.get("kernel_unsupported")
    print(f"path       {run.metadata.get('path', 'reference')}"
          f" (loop {float(run.metadata.get('run_wall_time_s', info.wall_time_s)):.3g} s)"
          + (f"; not compiled: {why}" if why else ""))
    print(summary.table())
    if summary.thrusters is not None and summary.thrusters.demand_exceeded:
        _warn(f"the demanded wrench exceeded the thrusters' limits during "
              f"{100 * summary.thrusters.saturated_fraction:.1f} % of the run: it lies outside the paper's "
              f"guarantee (Theorem 1 assumes the demand is applied)")
    if summary.critical_point is not None:
        _warn(f"the run ended at rest at the saddle Q = {summary.critical_point} of Lemma 1, not at Q = I")
    print(f"results    {results}")
    if figure is not None:
        title = _figure_title(f"{name}: {sc.scenario.description}")
        paths = worker.draw(results, figure, title) if worker is not None else None
        for path in (paths if paths is not None else _draw_file(results, figure, title)):  # (a child gone: here)
            print(f"figure     {path}")
    if run.status != "completed":
        _err(f"simulation {run.status}: {run.message}")
        return EXIT_DIVERGED
    return EXIT_OK


#: characters of a figure title (a scenario's description can be up to its file's 1 MiB;
#: matplotlib lays out every character: 200 KB of title took 30 s)
TITLE_CHARS = 160


def _figure_title(text: str) -> str:
    """``text`` on one line, cut to :data:`TITLE_CHARS` characters (with an ellipsis)."""
    text = " ".join(text.split())
    return text if len(text) <= TITLE_CHARS else text[:TITLE_CHARS - 3] + "..."


def _announce_compilation() -> None:
    """One line on stderr when the compiled loop is not in numba's cache yet (its first use
    on this machine compiles it, ~45 s here)."""
    from . import kernels

    if kernels.available() and not kernels.cache_is_warm():
        print("auvtrack: compiling the closed-loop kernels for this machine (once per install, about a "
              "minute; the next runs load them from the cache)", file=sys.stderr, flush=True)


class StreamedRun(NamedTuple):
    """What ``auvtrack run`` reports of a run written by :func:`stream_run` (the samples are
    in the file only)."""

    path: Path
    summary: object  # TrackingSummary
    info: object  # RunInfo
    status: str
    message: str
    metadata: dict
    n_samples: int


def stream_run(pieces, results: Path, *, compress: bool = False) -> StreamedRun:
    """Consume ``pieces`` (an iterator of consecutive :class:`~auvtrack.sim.SimulationResult`
    pieces of one run): append each to the results file as it comes
    (:func:`auvtrack.io.write_pieces`, atomic: renamed into place at the end) and add it
    to the summary (:class:`~auvtrack.sim.result.SummaryAccumulator`); only the piece in
    hand is kept in memory. Status, message, metadata and info are the last piece's, with
    the wall times summed over the pieces (:func:`auvtrack.sim.result.run_metadata`)."""
    from .io.atomic import check_interrupted
    from .io.writer import write_pieces
    from .sim.result import SummaryAccumulator

    acc = SummaryAccumulator()

    def observe(piece) -> None:
        check_interrupted()  # a signal whose exception was swallowed (a ctypes callback) stops here
        acc.add(piece)

    write_pieces(pieces, results, compress=compress, observe=observe, metadata=acc.metadata)
    return StreamedRun(Path(results), acc.summary(), acc.info, acc.status, acc.message, acc.metadata(), acc.n)


#: samples per piece of a streamed run (about 1 MB of result per piece)
CHUNK_RECORDS = 1000


def _run_pieces(sc, engine: str, progress):
    """``auvtrack run``'s loop, as an iterator of consecutive result pieces for
    :func:`stream_run`: the compiled kernel where it applies (``auto``), or as asked
    (:func:`auvtrack.sim.compare.run_with_engine`).

    The compiled engines stream: pieces of :data:`CHUNK_RECORDS` samples
    (:func:`auvtrack.kernels.run_scenario_compiled_chunks`; they concatenate to
    ``run_scenario_compiled``'s result bit for bit), so a 3600 s run's memory does not grow
    with its length (docs/performance.md, "Memory of long runs"). The reference engine
    (``simulate``), and ``auto`` on a scenario the kernel does not run, give one piece."""
    from . import kernels
    from .sim.compare import run_with_engine

    try:
        if engine == "reference" or not kernels.available():  # the reference loop, or numba missing
            return iter((run_with_engine(sc, progress, engine=engine),))
        from .kernels.residency import release_after_first

        # LLVM's pages, resident since numba's import and the loop's loading, are released once
        # the loop runs: ~70 MiB the run does not use (kernels/residency.py)
        return release_after_first(kernels.run_scenario_compiled_chunks(sc, CHUNK_RECORDS, progress,
                                                                       fallback=engine == "auto"))
    except NotCompiledError as exc:  # --engine compiled and a part (or numba) not compiled
        raise ConfigError(f"--engine compiled: {str(exc).removeprefix('kernels: ')}") from None


def _run_with_engine(sc, engine: str, progress):
    """``auvtrack run``'s loop as one result (:func:`_run_pieces` joined)."""
    from .sim.result import SimulationResult

    return SimulationResult.concatenate(_run_pieces(sc, engine, progress))


def _cmd_plot(args) -> int:
    from .io.files import check_input_file

    if args.three_d or args.overlay or args.more:
        return _cmd_plot_views(args)

    check_input_file(args.result, "results file")
    fig_path = args.output or args.result.with_suffix(".png")
    if _same_path(fig_path, args.result):
        raise ConfigError(f"figure {describe(str(fig_path))}: is the results file being read; give another path with -o")
    _check_outputs(None, fig_path)
    for path in _draw_file(args.result, fig_path, None):
        print(f"figure     {path}")
    return EXIT_OK


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning during a command as one ``auvtrack: WARNING:`` line (not Python's source
    path and code line)."""
    _warn(" ".join(str(message).split()))


class _quiet_numerics:
    """numpy RuntimeWarnings (overflow, invalid value) off while a command runs: a diverging
    run is reported by its status, and non-finite values are drawn as gaps."""

    def __enter__(self):
        self._w = warnings.catch_warnings()
        self._w.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)
        warnings.showwarning = _one_line_warning  # restored with the filters on exit
        import numpy as np

        self._e = np.errstate(all="ignore")
        self._e.__enter__()

    def __exit__(self, *exc):
        self._e.__exit__(*exc)
        return self._w.__exit__(*exc)


def _same_path(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except (OSError, RuntimeError):  # Python 3.11's resolve() raises RuntimeError on a symlink loop
        return False


def _disturbance_path(path: Path) -> Path:
    return path.with_name(f"{path.stem}_disturbance{path.suffix or '.png'}")


def _input_files(sc, scenario_arg) -> list[Path]:
    """The files a run reads: the scenario file, and every string of the scenario that names
    an existing file beside it (a CSV track, a vehicle file, a depth profile)."""
    found = [Path(scenario_arg)] if scenario_arg is not None and Path(scenario_arg).is_file() else []
    return found + _files_named(_without_outputs(sc.model_dump()), sc.folder)


def _without_outputs(tables):
    """``tables`` without its ``[output]`` table: the results file and figure it names are the
    run's outputs, not inputs (a scenario with ``[output] results = ...`` had been refused on its
    second run in its own folder: "is a file this run reads")."""
    return {k: v for k, v in tables.items() if k != "output"} if isinstance(tables, dict) else tables


def _study_inputs(study, study_arg) -> list[Path]:
    """The files a sweep reads: the study file, its base scenario file, and every file the
    base names (the figure ``<name>.png`` in ``-o`` had replaced any of them)."""
    found = [Path(study_arg)] if Path(study_arg).is_file() else []
    from .io.files import parse_toml

    try:
        raw = parse_toml(study.text, "study") if study.text else {}
    except ConfigError:
        raw = {}
    return found + _files_named(_without_outputs(raw), study.folder) + _files_named(_without_outputs(study.base),
                                                                             study.folder)


def _files_named(tables, folder) -> list[Path]:
    """Every string in ``tables`` (nested dicts and lists) that names an existing file
    relative to ``folder``."""
    found: list[Path] = []

    def walk(value) -> None:
        if isinstance(value, dict):
            for v in value.values():
                walk(v)
        elif isinstance(value, (list, tuple)):
            for v in value:
                walk(v)
        elif isinstance(value, str) and value and len(value) < 4096:
            try:
                p = Path(folder) / value
                if p.is_file():
                    found.append(p)
            except (OSError, ValueError):  # not a path (a description): nothing to protect
                pass

    walk(tables)
    return found


#: the names a results file may have (it is always netCDF-4, docs/results.md)
RESULTS_FORMATS = {"nc": "netCDF-4", "nc4": "netCDF-4"}


def _check_outputs(results: Path | None, figure: Path | None, inputs: Sequence[Path] = (),
                   others: Sequence[tuple[str, Path]] = ()) -> None:
    """Before any work: the results file and the figure can be written, in a format the
    figure backend knows, are not the same file, and are none of the run's ``inputs``."""
    from .io.files import check_output_path, figure_formats

    if results is not None:
        check_output_path(results, "results file")
    if figure is not None:
        check_output_path(figure, "figure", figure_formats(figure.suffix))
        check_output_path(_disturbance_path(figure), "disturbance figure", figure_formats(figure.suffix))
        if results is not None and (_same_path(figure, results) or _same_path(_disturbance_path(figure), results)):
            raise ConfigError(f"figure {describe(str(figure))}: is the same file as the results file {describe(str(results))}; "
                              f"give a different --figure or [output].figure")
    for what, path in others:  # further outputs of a command (compare's table)
        check_output_path(path, what)
    outputs = [("results file", results), ("figure", figure),
               ("disturbance figure", _disturbance_path(figure) if figure is not None else None), *others]
    for what, out in outputs:
        for src in inputs:
            if out is not None and _same_path(out, src):
                raise ConfigError(f"{what} {describe(str(out))}: is a file this run reads ({describe(str(src))}); writing it would "
                                  "destroy it: give another name")
    suffix = results.suffix.lower().lstrip(".") if results is not None else "nc"
    if suffix not in RESULTS_FORMATS:  # netCDF-4 under a .txt name ("--results r.txt") had been written silently
        raise ConfigError(f"results file {describe(str(results))}: expected a file name ending in one of "
                          f"{', '.join('.' + k for k in RESULTS_FORMATS)} (the file is netCDF-4), got "
                          + (f"'.{suffix}'" if suffix else "no suffix"))


def _has_disturbances(result) -> bool:
    return result.info.has_disturbances


def _draw_file(results: Path, path: Path, title: str | None) -> list[Path]:
    """The figures of a results file, reading only the variables they draw, decimated to
    what they draw (:data:`~auvtrack.plotting.figures.FIGURE_VARIABLES`, ``MAX_POINTS``), so
    a long run's figure does not load the run. ``title`` None: the scenario's name and
    description from the file."""
    from .plotting.figures import FIGURE_VARIABLES, MAX_POINTS
    from .sim.result import SimulationResult

    res = SimulationResult.load(results, variables=FIGURE_VARIABLES, max_points=MAX_POINTS)
    if title is None:
        name, desc = res.metadata.get("scenario_name"), res.metadata.get("scenario_description")
        title = f"{name}: {desc}" if name and desc else name
        title = str(title) if title is not None else None
    return _draw(res, path, None if title is None else _figure_title(title))  # a 1 MB description took minutes


def _draw(result, path: Path, title: str | None) -> list[Path]:
    """The tracking figure, and with disturbances also ``<stem>_disturbance<suffix>``
    (phi_u against phi_u^c, tau_u against tau_u^c, V and V_bar)."""
    from .plotting.figures import disturbance_figure, save_figure, tracking_figure

    out = [save_figure(tracking_figure(result, title=title), path)]
    if _has_disturbances(result):
        dpath = _disturbance_path(path)
        out.append(save_figure(disturbance_figure(result, title=title), dpath))
    return out


def _cmd_vehicles(args) -> int:
    import numpy as np

    from .models import bundled_vehicles, load_vehicle

    print(f"{'key':24s} {'m [kg]':>8s} {'W-B [N]':>8s}  {'M diag [kg]':24s} {'J diag [kg m^2]':24s} name")
    for key in bundled_vehicles():
        v = load_vehicle(key)
        M = np.round(v.M.diagonal(), 2).tolist()
        J = np.round(v.J.diagonal(), 3).tolist()
        flag = " (approximate)" if v.approximate and "approximate" not in v.name else ""
        print(f"{key:24s} {v.mass:8.2f} {v.W - v.B:8.3f}  {str(M):24s} {str(J):24s} {v.name}{flag}")
        if args.verbose:
            _print_vehicle_details(v)
    return EXIT_OK


def _print_vehicle_details(v) -> None:
    """Every parameter with its value, unit, status and source; the thruster layout."""
    import numpy as np

    values = {"mass": v.mass, "volume": v.volume, "rho": v.rho, "g": v.g, "inertia_cg": v.inertia_cg,
              "added_mass": v.added_mass, "added_inertia": v.added_inertia, "r_B": v.r_B,
              "linear_damping": v.linear_damping, "quadratic_damping": v.quadratic_damping}

    def fmt(val) -> str:
        a = np.asarray(val, dtype=float)
        if a.ndim == 2 and np.allclose(a, np.diag(np.diag(a))):
            a = np.diag(a)
        return f"{float(a):g}" if a.ndim == 0 else "[" + ", ".join(f"{x:g}" for x in a.ravel()) + "]"

    print("    derived: M = diag" + fmt(np.diag(v.M)) + " kg, J = diag" + fmt(np.diag(v.J)) + " kg m^2, "
          f"W = {v.W:.4g} N, B = {v.B:.4g} N")
    print("    damping (X_u, Y_v, Z_w, K_p, M_q, N_r): linear " + fmt(v.linear_damping) + ", quadratic "
          + fmt(v.quadratic_damping))
    for pname, prov in v.provenance.items():
        note = f" - {prov.note}" if prov.note else ""
        val = fmt(values[pname]) if pname in values else ""
        print(f"    {pname:24s} {val:>22s} [{prov.unit}] {prov.status}, {prov.source}{note}")
    if v.thrusters:
        print(f"    thrusters ({len(v.thrusters)}): name, position [m], direction, forward/reverse limit [N], "
              f"time constant [s], source")
        for th in v.thrusters:
            tau = "-" if getattr(th, "time_constant_s", None) is None else f"{th.time_constant_s:g}"
            print(f"      {th.name:6s} {fmt(th.position_b):>24s} {fmt(np.round(th.direction_b, 4)):>26s} "
                  f"+{th.max_forward:g}/-{th.max_reverse:g}  {tau:>5s}  {getattr(th, 'source', '') or ''}")
    else:
        print("    thrusters: none in the file (ideal actuation only)")
    for sk, sv in v.sources.items():
        print(f"    source {sk}: {sv}")


def _cmd_scenarios(args) -> int:
    from .sim.scenario import bundled_scenarios, load_scenario

    rows = [(name, (sc := load_scenario(name)).trajectory.type, sc.controller.type, sc.scenario.description)
            for name in bundled_scenarios()]
    w0 = max(len(r[0]) for r in rows)
    w1 = max(len(r[1]) for r in rows)
    w2 = max(len(r[2]) for r in rows)
    for name, traj, ctrl, desc in rows:
        print(f"{name:{w0}s}  {traj:{w1}s}  {ctrl:{w2}s}  {desc}")
    return EXIT_OK


def _cmd_compare(args) -> int:
    from .sim.compare import compare_controllers
    from .sim.scenario import load_scenario

    sc = load_scenario(args.scenario)
    out = _output_folder(args.output_dir, "--output-dir")
    name = sc.scenario.name
    csv_path = out / f"{name}_compare.csv"
    # before any run: the table and the figure can be written and are none of the inputs
    _check_outputs(None, None if args.no_figure else out / f"{name}_compare.png", _input_files(sc, args.scenario),
                   others=[("table", csv_path)])
    print(f"scenario   {name}: {sc.scenario.description}")
    cmp_ = compare_controllers(sc, args.controllers.split(","))
    print(cmp_.table())
    saturated = [r.controller for r in cmp_.rows if r.time_saturated]
    if saturated:
        _warn(f"the demanded wrench exceeded the thrusters' limits for {', '.join(saturated)}: those runs lie "
              f"outside the paper's guarantee (Theorem 1 assumes the demand is applied)")
    if not args.no_figure:  # the figure first: a figure that fails leaves no table behind
        from .plotting import comparison_figure, save_figure

        fig = comparison_figure(cmp_.results, title=_figure_title(f"{name}: {sc.scenario.description}"))
        fig_path = save_figure(fig, out / f'{name}_compare.png')
    from .io.atomic import atomic_write

    atomic_write(csv_path, lambda tmp: Path(tmp).write_text(cmp_.to_csv()))
    print(f"table      {csv_path}")
    if not args.no_figure:
        print(f"figure     {fig_path}")
    return EXIT_DIVERGED if any(r.status == "diverged" for r in cmp_.rows) else EXIT_OK


def _warn(msg: str) -> None:
    print(f"auvtrack: WARNING: {msg}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (never calls sys.exit itself)."""
    return _main_with_handlers(argv, restore=True)


def _main_with_handlers(argv: Sequence[str] | None, *, restore: bool) -> int:
    """:func:`main` with auvtrack's SIGINT / SIGTERM handlers over the command; afterwards
    both are ignored, then the earlier handlers are restored (``restore``) or left ignored
    (the program, which ends next: :func:`console_main`).

    A signal as the command returns is its exit code (130 / 143), not a traceback (the
    tenth fuzz run: one restored handler beside ``raise_for_signal`` on the other had let
    a KeyboardInterrupt or Terminated out, -2 / exit 1). Every bytecode from the handlers'
    installation to SIG_IGN is inside the ``try``, and ``raise_for_signal`` raises once
    per burst (:data:`~auvtrack.io.atomic.SIGNAL_BURST_S`), so the ``except`` that ignores
    both is not itself interrupted."""
    from .io.atomic import SIGNALS, Terminated, raise_for_signal

    # the handlers first, before numpy loads: a signal from here on is exit 130/143, no traceback
    from ._signal_order import arm, disarm

    main_thread = threading.current_thread() is threading.main_thread()
    armed = arm()  # the arrival order of two signals (the first decides the exit code)
    SIGNALS.reset()
    old: dict = {}
    hook = sys.unraisablehook
    try:
        if main_thread:
            sys.unraisablehook = _swallowed_signal_hook(hook)
            for s in (signal.SIGINT, signal.SIGTERM):
                old[s] = signal.signal(s, raise_for_signal)
        code = _main(argv)
        for s in old:
            signal.signal(s, signal.SIG_IGN)  # done: no handler of ours is left to raise
        return code
    except (KeyboardInterrupt, Terminated):  # a signal outside _main's own handling (as it returned)
        for s in old:
            signal.signal(s, signal.SIG_IGN)  # a second signal of the burst is only noted meanwhile
        return _interrupted(SIGNALS.first or signal.SIGINT)
    finally:
        for s in old:
            signal.signal(s, signal.SIG_IGN)  # also after an unexpected exception
        if restore:
            for s, h in old.items():
                signal.signal(s, h)
        sys.unraisablehook = hook
        if armed:
            disarm()


def _swallowed_signal_hook(previous):
    """``sys.unraisablehook`` over a command: the interrupt that a signal handler raised
    inside a C callback, which swallows it (llvmlite's ctypes callbacks while numba loads),
    is not printed ("Exception ignored on calling ctypes callback function" and a
    traceback, eighth fuzz run): the signal is noted (``io.atomic.SIGNALS``) and the
    command stops at its next :func:`~auvtrack.io.atomic.check_interrupted`. Any other
    unraisable exception goes to ``previous``."""
    from .io.atomic import SIGNALS, Terminated

    def hook(unraisable) -> None:
        if isinstance(unraisable.exc_value, (KeyboardInterrupt, Terminated)) and SIGNALS.first is not None:
            return
        previous(unraisable)

    return hook


def _main(argv: Sequence[str] | None) -> int:
    from .io.atomic import SIGNALS, Terminated, check_interrupted

    try:
        parser = build_parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as exc:  # argparse exits on --help / usage errors
            return int(exc.code or 0)
    except (KeyboardInterrupt, Terminated):
        return _interrupted(SIGNALS.first or signal.SIGINT)
    if args.command is None:
        parser.print_help()
        return EXIT_CONFIG
    handlers = {"run": _cmd_run, "plot": _cmd_plot, "vehicles": _cmd_vehicles, "scenarios": _cmd_scenarios,
                "compare": _cmd_compare, "sweep": _cmd_sweep}
    handlers["animate"] = _cmd_animate
    handlers["report"] = _cmd_report
    try:
        with _quiet_numerics():
            code = handlers[args.command](args)
        check_interrupted()  # a signal whose exception a library swallowed: reported, not lost
        return code
    except BaseException as exc:
        if SIGNALS.first is not None and not isinstance(exc, SystemExit):  # the first signal decides
            return _interrupted(SIGNALS.first)
        if isinstance(exc, (ResultFileError, InputFileError)):  # also ConfigError: first
            _err(str(exc))
            return EXIT_IO
        if isinstance(exc, AuvtrackError):  # ConfigError and the others
            _err(_as_options(str(exc)))
            return EXIT_CONFIG
        if isinstance(exc, OSError):
            _err(f"file error: {describe(str(exc), 300)}")  # an OS message can hold a 100 KB name
            return EXIT_IO
        if isinstance(exc, (KeyboardInterrupt, Terminated)):  # raised without a signal (tests, callers)
            return _interrupted(signal.SIGINT if isinstance(exc, KeyboardInterrupt) else signal.SIGTERM)
        raise


#: library keywords the command line sets through an option: a message led by one names the option
_OPTIONS = {"runs": "--runs", "chunk_size": "--chunk-size", "controllers": "--controllers", "scheduler": "--scheduler"}


def _as_options(message: str) -> str:
    """``message`` with a leading library keyword (``chunk_size: 0 ...``) named as its option
    (``--chunk-size: 0 ...``): ``run_study`` and ``compare_controllers`` name their arguments."""
    m = re.match(r"(runs|chunk_size|controllers|scheduler)(?=[: ])", message)
    return _OPTIONS[m.group(1)] + message[m.end():] if m else message


def _interrupted(signum: int) -> int:
    if threading.current_thread() is threading.main_thread():  # the code is decided: a late signal changes nothing
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)
    if signum == signal.SIGINT:
        _err("interrupted")
        return EXIT_SIGINT
    _err("terminated")
    return EXIT_SIGTERM


def console_main(argv: Sequence[str] | None = None) -> None:
    """The ``auvtrack`` program (its console script and ``python -m auvtrack``):
    :func:`main`, then the process ends with its exit code, without the interpreter's
    teardown where that is safe (:func:`exit_without_teardown`)."""
    exit_without_teardown(_main_with_handlers(argv, restore=False))  # the signals stay ignored until then


def exit_without_teardown(code: int) -> None:
    """End the process with ``code`` once everything is written, skipping the interpreter's
    teardown: with numba loaded it takes ~0.15 s (freeing every module's objects, LLVM's
    static destructors), a tenth of a short ``auvtrack run``.

    SIGINT and SIGTERM are ignored from here on (the command has its exit code). The
    ``atexit`` handlers still run (logging's flush, finalizers registered for exit) and
    the standard streams are flushed; then ``os._exit``. Every file auvtrack writes is
    closed and renamed into place before :func:`main` returns, so nothing is lost. The
    ordinary ``sys.exit`` is used instead when a non-daemon thread is still running (an
    ordinary exit waits for it: a sweep's thread pools), and when ``AUVTRACK_FAST_EXIT=0``;
    a SIGINT or SIGTERM during that wait ends the process at once, with the command's code.
    """
    others = [t for t in threading.enumerate() if t is not threading.main_thread() and not t.daemon]
    on_main = threading.current_thread() is threading.main_thread()
    if others or os.environ.get("AUVTRACK_FAST_EXIT", "1") == "0":
        if on_main:  # main() has restored the earlier handlers: a late SIGTERM had ended the process -15
            import atexit

            for s in (signal.SIGINT, signal.SIGTERM):  # while the exit waits for the threads: end at once
                signal.signal(s, lambda signum, frame: _end_now(code))
            # then ignored: the interpreter's teardown resets a Python handler to SIG_DFL, not SIG_IGN
            # (atexit runs after the wait for the threads; the last registered runs first)
            atexit.register(lambda: [signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)])
        sys.exit(code)
    if on_main:  # the work is done: a late signal changes nothing
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)
    import atexit

    atexit._run_exitfuncs()  # CPython's (and PyPy's) own exit-time call of the handlers
    _end_now(code)


def _end_now(code: int) -> None:
    """Flush the standard streams and end the process with ``code`` (``os._exit``)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError, AttributeError):  # a closed pipe or stream: as at an ordinary exit
            pass
    os._exit(code)


def _add_sweep_parser(sub) -> None:
    sw = sub.add_parser("sweep", help="run a Monte Carlo / grid study into a Zarr store (resumable)",
                        description="Run a study file (or the bundled 'almost_global') into <out>/<name>.zarr; an "
                                    "interrupted sweep resumes where it stopped. Exit codes: 0 done, 2 invalid study, "
                                    "3 done but some runs diverged or failed, 4 file error, 130/143 interrupted "
                                    "(finished chunks are kept).")
    sw.add_argument("study", type=_input_arg, help="study TOML file or bundled study name (almost_global)")
    sw.add_argument("--runs", type=int, default=None, help="number of runs (overrides [study].runs)")
    sw.add_argument("-o", "--out", type=_path_arg, default=Path("."), help="folder for the store and figure (default: .)")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="Dask scheduler address (tcp://host:8786), 'local' (default: a LocalCluster, one process "
                         "per core, unless Dask's configuration names a scheduler) or 'serial' (this process)")
    sw.add_argument("--chunk-size", type=int, default=None, metavar="K", help="runs per chunk (overrides [study])")
    sw.add_argument("--engine", choices=("auto", "compiled", "reference"), default="auto",
                    help="compiled kernel when supported (auto), always, or the numpy reference")
    sw.add_argument("--no-figure", action="store_true", help="do not draw the convergence figure")
    sw.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def _cmd_sweep(args) -> int:
    from .studies import analysis
    from .studies.runner import run_study
    from .studies.store import open_results
    from .studies.study import load_study

    study = load_study(args.study)
    if args.runs is not None and args.runs < 1:
        raise ConfigError(f"--runs: expected a positive integer, got {args.runs}")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise ConfigError(f"--chunk-size: expected a positive integer, got {args.chunk_size}")
    out = _output_folder(args.out, "--out")
    name = study.study.name
    fig_path = None if args.no_figure else out / f"{name}.png"
    if fig_path is not None:
        _check_outputs(None, fig_path, _study_inputs(study, args.study))
    res = run_study(study, out, runs=args.runs, chunk_size=args.chunk_size, scheduler=args.scheduler,
                    engine=args.engine, progress=False if args.quiet else None)
    print(f"study      {name}: {study.study.description}")
    print(f"store      {res.store}  ({res.computed} runs computed now, {res.resumed} resumed, "
          f"{res.wall_time_s:.1f} s, {res.scheduler})")
    for m in res.messages[:5]:
        _warn(m)
    ds = open_results(res.store)
    sad = open_results(res.store, group="saddles") if study.saddles is not None and study.saddles.enabled else None
    summary = analysis.summarize(ds, sad)
    print(analysis.report(summary))
    if fig_path is not None:
        with _quiet_numerics():
            print(f"figure     {analysis.figure(ds, fig_path, f'{name}: {study.study.description}')}")
    bad = any(c["diverged"] or c["failed"] for c in summary["cells"])
    return EXIT_DIVERGED if bad else EXIT_OK


def _cmd_plot_views(args) -> int:
    """``plot --3d`` (one file) and ``plot --overlay`` (one or more files)."""
    from .io.files import check_input_file, check_output_path, figure_formats
    from .sim.result import SimulationResult

    inputs = [args.result, *args.more]
    if len(inputs) > 1 and not args.overlay:
        raise ConfigError(f"plot: {len(inputs)} results files given: several files need --overlay")
    for p in inputs:
        check_input_file(p, "results file")
    tag = "_overlay" if args.overlay else "_3d"
    fig_path = args.output or args.result.with_name(f"{args.result.stem}{tag}.png")
    for p in inputs:
        if _same_path(fig_path, p):
            raise ConfigError(f"figure {describe(str(fig_path))}: is a results file being read; give another path with -o")
    check_output_path(fig_path, "figure", figure_formats())
    from .plotting import save_figure
    from .plotting.figures import MAX_POINTS
    from .plotting.views import VIEW_VARIABLES, overlay_figure, path_3d_figure

    results = {}
    for p in inputs:  # only what the views draw, decimated: a long run is not loaded whole
        label = p.stem if p.stem not in results else str(p)
        results[label] = SimulationResult.load(p, variables=VIEW_VARIABLES, max_points=MAX_POINTS)
    if args.overlay:
        fig = overlay_figure(results, title=f"{len(results)} runs: " + ", ".join(results))
    else:
        res = results[args.result.stem]
        name = res.metadata.get("scenario_name")
        fig = path_3d_figure(res, title=f"{name}: 3D path (NED, body frames FRD)" if name else None)
    print(f"figure     {save_figure(fig, fig_path)}")
    return EXIT_OK


def _add_animate_parser(sub) -> None:
    an = sub.add_parser("animate", help="animate a run from a results file (MP4 with ffmpeg, else GIF)",
                        description="Animate a run: the body frame moving along the path, the reference, the "
                                    "errors. Writes MP4 where ffmpeg is found, GIF otherwise. Exit codes: 0 ok, "
                                    "2 bad option or format (.mp4 without ffmpeg), 4 file error, 130/143 "
                                    "interrupted (no partial file is left).")
    an.add_argument("result", type=_input_path_arg, help="results file (.nc)")
    an.add_argument("-o", "--output", type=_output_file_arg, default=None,
                    help="animation path, .gif or .mp4 (default: RESULT with .mp4 if ffmpeg is found, else .gif)")
    an.add_argument("--fps", type=int, default=20, help="frames per second (default: 20)")
    an.add_argument("--every", type=int, default=None, metavar="K",
                    help="one frame every K samples (default: real time, at most 200 frames)")
    an.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def _cmd_animate(args) -> int:
    from .io.files import check_input_file, check_output_path
    from .plotting.views import animate, animation_formats, default_animation_suffix
    from .sim.result import SimulationResult

    if args.fps < 1:
        raise ConfigError(f"--fps: expected a positive integer, got {args.fps}")
    if args.every is not None and args.every < 1:
        raise ConfigError(f"--every: expected a positive integer, got {args.every}")
    check_input_file(args.result, "results file")
    out = args.output or args.result.with_suffix(default_animation_suffix())
    if _same_path(out, args.result):
        raise ConfigError(f"animation {describe(str(out))}: is the results file being read; give another path with -o")
    if out.suffix.lower() == ".mp4" and "mp4" not in animation_formats():
        raise ConfigError(f"animation {describe(str(out))}: MP4 needs ffmpeg, which was not found on the PATH; "
                          f"install ffmpeg or give a .gif path with -o")
    check_output_path(out, "animation", {"gif": "GIF", "mp4": "MP4"})
    from .plotting.views import VIEW_VARIABLES

    res = SimulationResult.load(args.result, variables=VIEW_VARIABLES)  # all samples (--every counts them)
    print(f"animation  {animate(res, out, fps=args.fps, every=args.every, progress=not args.quiet)}")
    return EXIT_OK


def _add_report_parser(sub) -> None:
    rp = sub.add_parser("report", help="regenerate the simulation report the paper promised (HTML, PNG/PDF, CSV)",
                        description="Run the bundled scenarios and the almost-global study and write the report into "
                                    "DIR: report.html (self-contained, opens offline), every figure as PNG and PDF, "
                                    "every table as CSV (docs/report.md). The folder is written beside DIR and renamed "
                                    "into place when complete. Exit codes: 0 written, 2 invalid option or a missing "
                                    "extra (matplotlib, zarr), 4 DIR cannot be written (a file, not writable, a folder "
                                    "of other files), 130/143 interrupted (DIR unchanged, nothing left behind).")
    rp.add_argument("-o", "--out", type=_path_arg, default=Path("report"),
                    help="report folder (default: report); created, or replaced when it holds a previous report")
    rp.add_argument("--quick", action="store_true",
                    help="reduced durations and study size (about a minute on 2 cores); stated in the report")


def _cmd_report(args) -> int:
    from .report import write_report

    write_report(args.out, quick=args.quick, _option="--out")
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
