"""Writing the report: check the output folder, compute every section into a temporary
folder beside it, write the HTML, CSV and figure files, then put the folder in place.

The target is either missing, empty or a previous report (it holds :data:`MARKER`); any
other folder is refused, so a report never deletes files it did not write. Everything
is written into ``.NAME.XXXXXXXX.report-tmp`` beside the target, which replaces the target
by renames only when complete, with SIGINT / SIGTERM deferred
(:func:`auvtrack.io.atomic.deferred_signals`). A signal or an error before that removes
the temporary folder and leaves the target as it was (the CLI exits 130 / 143, or with
the error's code). A temporary folder left by SIGKILL is removed by the next report into
the same target once it is older than :data:`auvtrack.io.atomic.STALE_AFTER_S`.
"""

from __future__ import annotations

import datetime as _dt
import importlib.util
import os
import secrets
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..errors import ArgumentTypeError, ConfigError, ResultFileError, describe
from .document import NUMBERS_FILE, Section, numbers_table, render_html, write_csv
from ..validation import as_bool, as_callback, as_text
from .runs import FULL, QUICK, ReportContext, ReportSettings

__all__ = ["SECTIONS", "MARKER", "REPORT_FILE", "ReportOutcome", "check_output_folder", "write_report"]

MARKER = ".auvtrack-report"
"""File inside a report folder that marks it as one (a later report may replace it)."""
REPORT_FILE = "report.html"
"""The self-contained HTML file of the report."""


def _sections() -> list[tuple[str, Callable[[ReportContext], Section]]]:
    from . import actuators, almost_global, lemma1, printed, rejection, rivals, survey, theorem1

    return [("Lemma 1", lemma1.build), ("Theorem 1", theorem1.build), ("almost-global study", almost_global.build),
            ("printed equations", printed.build), ("Section V", rejection.build), ("actuator limits", actuators.build),
            ("rival controllers", rivals.build), ("survey under a current", survey.build)]


SECTIONS = ("lemma1", "theorem1", "almost_global", "printed", "section5", "actuators", "rivals", "survey")
"""The section keys, in the report's order (the HTML anchors)."""


@dataclass(frozen=True)
class ReportOutcome:
    """What :func:`write_report` wrote.

    Attributes
    ----------
    folder : Path
        The report folder.
    html : Path
        Its HTML file.
    files : tuple of str
        Every file written (names inside ``folder``).
    sections : tuple of Section
    wall_time_s : float
    """

    folder: Path
    html: Path
    files: tuple[str, ...]
    sections: tuple[Section, ...]
    wall_time_s: float


def _sweep_stale(target: Path) -> None:
    """Remove this target's temporary and replaced folders left by a killed report."""
    from ..io.atomic import STALE_AFTER_S

    now = time.time()
    parent = target.parent if str(target.parent) else Path(".")
    for cand in [*parent.glob(f".{target.name}.*.report-tmp"), *parent.glob(f".{target.name}.*.report-old")]:
        try:
            if cand.is_dir() and not cand.is_symlink() and now - cand.stat().st_mtime >= STALE_AFTER_S:
                shutil.rmtree(cand, ignore_errors=True)
        except OSError:
            pass


def check_output_folder(out: str | os.PathLike, name: str = "out") -> Path:
    """Check, before any work, that the report can be written to ``out``.

    ``out`` may be missing (its parent must exist and be writable), an empty folder, or a
    previous report (it holds the regular file :data:`MARKER`, and no file the report did
    not write: the marker lists them), and must be writable. Raises
    :class:`~auvtrack.errors.ResultFileError` (CLI exit code 4) naming the problem and
    ``name`` (the argument; the CLI passes ``--out``).
    """
    from ..io.files import as_path

    name = as_text("check_output_folder: name", name)
    if isinstance(out, str) and out == "":
        raise ConfigError(f"{name}: expected a folder path, got an empty string")
    p = as_path(name, out, kind="folder")  # not bytes, None or a number; a name in UTF-8
    parent = p.parent if str(p.parent) else Path(".")
    if p.exists() or p.is_symlink():
        if not p.is_dir():
            raise ResultFileError(f"{name}: {describe(str(p))} is a file, expected a folder (the report's folder is "
                                  f"created if missing)")
        if p.is_symlink():
            raise ResultFileError(f"{name}: {describe(str(p))} is a symbolic link; give the folder itself")
        if not os.access(p, os.W_OK | os.X_OK):
            raise ResultFileError(f"{name}: folder {describe(str(p))} is not writable")
        entries = sorted(e.name for e in p.iterdir())
        others = [e for e in entries if e != MARKER]
        if entries and not (p / MARKER).is_file():  # a folder named like the marker is no marker
            raise ResultFileError(f"{name}: folder {describe(str(p))} holds {len(entries)} other file(s) (e.g. "
                                  f"{describe(entries[0])}) and is not an auvtrack report; give a new or empty "
                                  f"folder (a report replaces the folder as a whole)")
        listed = _marker_files(p / MARKER)
        foreign = [e for e in others if listed is not None and e not in listed]
        if foreign:  # a user's file put into an old report would be deleted with it
            raise ResultFileError(f"{name}: folder {describe(str(p))} is a previous report, but also holds "
                                  f"{len(foreign)} file(s) the report did not write (e.g. {describe(foreign[0])}); "
                                  f"move them out first (a report replaces the folder as a whole)")
    if not parent.is_dir():
        raise ResultFileError(f"{name}: folder {describe(str(parent))} does not exist")
    try:
        probe = _make_dir(parent, f".{p.name}.", ".probe")
    except OSError as exc:
        raise ResultFileError(f"{name}: folder {describe(str(parent))} is not writable ({exc.strerror or exc}); the "
                              f"report is written beside {describe(str(p))} and renamed into place") from None
    os.rmdir(probe)
    return p


_MARKER_HEAD = "auvtrack report folder: replaced as a whole by the next 'auvtrack report'"


def _marker_files(marker: Path) -> set[str] | None:
    """The top-level names a report wrote, from its marker (None for a marker of an older
    report, which did not list them)."""
    try:
        lines = marker.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError:
        return set()
    if len(lines) < 2 or lines[1] != "files:":
        return None
    return set(lines[2:])


def _write_marker(folder: Path) -> None:
    """:data:`MARKER`, listing the folder's top-level names (checked before a replacement)."""
    names = sorted(e.name for e in folder.iterdir() if e.name != MARKER)
    (folder / MARKER).write_text("\n".join([_MARKER_HEAD, "files:", *names]) + "\n", encoding="utf-8")


def _check_tools() -> None:
    missing = [m for m in ("matplotlib", "zarr") if importlib.util.find_spec(m) is None]
    if missing:
        raise ConfigError(f"report: needs {' and '.join(missing)}: pip install 'auvtrack[plot,scale]' "
                          f"(and 'auvtrack[fast]' for the compiled loop)")


def write_report(out: str | os.PathLike = "report", *, quick: bool = False,
                 log: Callable[[str], None] | None = None, only: list[str] | tuple[str, ...] | None = None,
                 _option: str = "out") -> ReportOutcome:
    """Compute the report and write it into the folder ``out`` (see the module docstring).

    Parameters
    ----------
    out : path
        The report folder (created, or replaced when it holds a previous report).
    quick : bool
        The reduced report (:data:`~auvtrack.report.runs.QUICK`): about a minute on 2 cores.
    log : callable or None
        ``log(line)`` receives the progress lines (default: stderr).
    only : list or tuple of str, or None
        Keys of :data:`SECTIONS` to compute, at least one (default: all; for tests and drafts).

    Raises
    ------
    ConfigError
        A bad argument (``quick`` not a bool, ``log`` not callable, ``only`` not a list of
        section keys), checked before any file is touched.

    Returns
    -------
    ReportOutcome
    """
    import sys

    quick = as_bool("write_report: quick", quick)
    as_callback("write_report: log", log, "log(line)")
    wanted = list(SECTIONS) if only is None else _section_keys(only)
    emit = log or (lambda line: print(line, file=sys.stderr, flush=True))
    target = check_output_folder(out, _option)
    _check_tools()
    settings: ReportSettings = QUICK if quick else FULL
    from ..io.atomic import deferred_signals

    _sweep_stale(target)
    parent = target.parent if str(target.parent) else Path(".")
    t0, c0 = time.perf_counter(), time.process_time()
    tmp = _make_dir(parent, f".{target.name}.", ".report-tmp")
    try:
        work = tmp / ".work"
        work.mkdir()
        ctx = ReportContext(settings, tmp, work, emit)
        import matplotlib

        matplotlib.use("Agg")
        sections: list[Section] = []
        todo = [(k, t, b) for k, (t, b) in zip(SECTIONS, _sections()) if k in wanted]
        for i, (key, title, build) in enumerate(todo, 1):
            emit(f"report: [{i}/{len(todo)}] {title} ...")
            ts, cs = time.perf_counter(), time.process_time()
            sec = build(ctx)
            sec.wall_time_s, sec.cpu_time_s = time.perf_counter() - ts, time.process_time() - cs
            sections.append(sec)
            emit(f"report: [{i}/{len(todo)}] {title} done ({sec.wall_time_s:.1f} s, CPU {sec.cpu_time_s:.1f} s)")
        shutil.rmtree(work)
        files = _write_files(tmp, sections, settings, time.perf_counter() - t0)
        _write_marker(tmp)
        with deferred_signals():  # the swap: old report out, new one in; a signal waits for it
            _swap(tmp, target)
            tmp = None
    finally:
        if tmp is not None:
            with deferred_signals():
                shutil.rmtree(tmp, ignore_errors=True)
    elapsed = time.perf_counter() - t0
    emit(f"report: written {target / REPORT_FILE} ({len(files)} files, {elapsed:.1f} s, CPU "
         f"{time.process_time() - c0:.1f} s)")
    return ReportOutcome(target, target / REPORT_FILE, tuple(files), tuple(sections), elapsed)


def _section_keys(only: object) -> list[str]:
    """``only`` of :func:`write_report` as a list of keys of :data:`SECTIONS`: a list or
    tuple of them (not one string, a bool or a number); ConfigError naming ``only``."""
    what = f"a list of section keys, some of {list(SECTIONS)}, or None"
    if not isinstance(only, (list, tuple)):  # a str would be taken letter by letter
        raise ArgumentTypeError(f"write_report: only: expected {what}, got {describe(only)}")
    bad = [k for k in only if not isinstance(k, str) or k not in SECTIONS]
    if bad:
        raise ConfigError(f"write_report: only: unknown section {describe(bad[0])}; expected some of {list(SECTIONS)}")
    if not only:
        raise ConfigError(f"write_report: only: expected at least one section key, some of {list(SECTIONS)}, got "
                          f"{describe(only)}")
    return list(only)


def _make_dir(parent: Path, prefix: str, suffix: str) -> Path:
    """A new folder ``parent/<prefix>XXXXXXXX<suffix>`` with the umask's permissions (0777
    minus the umask, as ``mkdir`` gives; ``tempfile.mkdtemp`` would give 0700)."""
    for _ in range(100):
        path = parent / f"{prefix}{secrets.token_hex(4)}{suffix}"
        try:
            os.mkdir(path, 0o777)
            return path
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name {prefix}XXXXXXXX{suffix} in {describe(str(parent))}")


def _swap(tmp: Path, target: Path) -> None:
    if target.exists():
        old = _make_dir(tmp.parent, f".{target.name}.", ".report-old")
        os.rmdir(old)
        os.rename(target, old)
        os.rename(tmp, target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.rename(tmp, target)


def _write_files(folder: Path, sections: list[Section], settings: ReportSettings, elapsed: float) -> list[str]:
    from .. import __version__

    files = []
    for s in sections:
        for f in s.figures:
            files += [f"{f.name}.png", f"{f.name}.pdf"]
        for t in s.tables:
            files.append(write_csv(t, folder).name)
    files.append(write_csv(numbers_table(sections), folder).name)
    import platform

    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    try:
        load = " / ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "n/a"
    from ..kernels import available

    ok = available()
    intro = [f"auvtrack {__version__}, generated {now} on {platform.machine()} ({os.cpu_count()} cores, load average "
             f"{load}), Python {platform.python_version()}; computed in {elapsed:.0f} s.",
             "Sanyal & Chyba (ACC 2009) end with: \"In forthcoming work, we will use these analytical control laws in "
             "numerical simulations to demonstrate their effectiveness\". This report is that simulation study, run on "
             "the equations as corrected in the project's errata (docs/theory.md); every number in the text is "
             f"computed when the report is made (all of them are listed in `{NUMBERS_FILE}`).",
             "Runs use the compiled loop (numba) where it covers the scenario, the numpy reference otherwise"
             + ("" if ok else f" (numba is not available here: {ok.reason})") + "."]
    files = sorted(set(files)) + [REPORT_FILE]
    html = render_html("auvtrack: a simulation report on Sanyal & Chyba (2009)", intro, sections, files,
                       banner=settings.describe())
    (folder / REPORT_FILE).write_text(html, encoding="utf-8")
    return files
