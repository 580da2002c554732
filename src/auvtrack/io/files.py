"""Reading input files and checking output paths, with errors that name the file.

Every input file (scenario, vehicle, CSV track, depth profile) is read through
:func:`read_text`: it must exist, be a regular file (a directory or a FIFO is refused
before it is opened, so a FIFO never blocks), be no larger than a limit and be UTF-8
text. Failures raise :class:`~auvtrack.errors.InputFileError` (CLI exit code 4), naming
the key the path came from, the path and what was expected.

Output paths are checked by :func:`check_output_path` *before* a simulation starts: the
folder exists and is writable, the path is not a folder or a special file, and (for a
figure) the suffix names a format matplotlib can write. See ``docs/failures.md``.
"""

from __future__ import annotations

import os
import re
import stat
import sys
import tempfile
from os import PathLike
from pathlib import Path

from ..errors import ConfigError, InputFileError, ResultFileError, describe

__all__ = ["MAX_SCENARIO_BYTES", "MAX_VEHICLE_BYTES", "MAX_CSV_BYTES", "MAX_CSV_ROWS", "check_input_file",
           "read_text", "as_path", "check_output_path", "figure_formats", "COMMON_FIGURE_FORMATS", "csv_number"]

MAX_SCENARIO_BYTES = 1 << 20
"""Largest scenario file read (1 MiB); the text is stored in every results file."""
MAX_VEHICLE_BYTES = 1 << 20
"""Largest vehicle file read (1 MiB)."""
MAX_CSV_BYTES = 32 << 20
"""Largest CSV track or depth profile read (32 MiB)."""
MAX_CSV_ROWS = 100_000
"""Most data rows in a CSV track or depth profile (a spline over more takes gigabytes)."""


def _label(path: str | PathLike[str], what: str) -> str:
    return f"{what} {describe(str(path))}"


def check_input_file(path: str | PathLike[str], what: str, max_bytes: int | None = None) -> Path:
    """``path`` as a Path if it is an existing, readable regular file of at most
    ``max_bytes``; otherwise :class:`InputFileError` naming ``what`` (e.g. ``"trajectory.file"``)."""
    if not isinstance(path, (str, PathLike)):
        raise InputFileError(f"{what}: expected a file path (str or os.PathLike), got {describe(path)}")
    p = Path(path)
    if str(path) == "":
        raise InputFileError(f"{what}: expected a file path, got an empty string")
    check_utf8_name(p, what, InputFileError)
    try:
        st = os.stat(os.fspath(path))  # the name as given: "s.toml/" is not the file s.toml (Path drops the /)
    except FileNotFoundError:
        raise InputFileError(f"{_label(p, what)}: does not exist") from None
    except OSError as exc:
        raise InputFileError(f"{_label(p, what)}: cannot be read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputFileError(f"{_label(p, what)}: is a directory, expected a file")
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{_label(p, what)}: is not a regular file (a FIFO, socket or device)")
    if max_bytes is not None and st.st_size > max_bytes:
        raise InputFileError(
            f"{_label(p, what)}: is {st.st_size} bytes, more than the limit of {max_bytes} bytes "
            f"({max_bytes / 2**20:.3g} MiB; see docs/failures.md)"
        )
    return p


def read_text(path: str | PathLike[str], what: str, max_bytes: int | None = None) -> str:
    """The UTF-8 text of a regular file (see :func:`check_input_file`); a UTF-8 byte-order
    mark is dropped. Not UTF-8 -> :class:`InputFileError` giving the byte offset."""
    p = check_input_file(path, what, max_bytes)
    try:
        with open(p, "rb") as fh:
            data = fh.read(max_bytes + 1 if max_bytes is not None else -1)
    except OSError as exc:
        raise InputFileError(f"{_label(p, what)}: cannot be read ({exc.strerror or exc})") from None
    if max_bytes is not None and len(data) > max_bytes:  # grew since stat
        raise InputFileError(f"{_label(p, what)}: is more than the limit of {max_bytes} bytes")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputFileError(
            f"{_label(p, what)}: expected UTF-8 text, got byte {data[exc.start]:#04x} at offset {exc.start} "
            f"(save the file as UTF-8)"
        ) from None


#: Suffixes every supported matplotlib (>= 3.8, with its Pillow dependency) writes: a figure
#: path ending in one of them is checked without importing matplotlib (~0.3-0.4 s, which
#: ``auvtrack run`` spends in its figure process instead: plotting/worker.py)
COMMON_FIGURE_FORMATS = frozenset({"eps", "jpeg", "jpg", "pdf", "png", "ps", "raw", "rgba", "svg", "svgz", "tif",
                                   "tiff", "webp"})


def figure_formats(suffix: str | None = None) -> dict[str, str]:
    """File suffixes (without the dot) matplotlib can write, with their descriptions.

    With ``suffix`` (``".png"`` or ``"png"``) in :data:`COMMON_FIGURE_FORMATS`: that one
    only, and matplotlib is found but not imported."""
    import importlib.util

    if "matplotlib" not in sys.modules and importlib.util.find_spec("matplotlib") is None:
        raise ConfigError("figures need matplotlib: pip install 'auvtrack[plot]', or run with --no-figure")
    key = None if suffix is None else suffix.lower().lstrip(".")
    if key in COMMON_FIGURE_FORMATS:
        return {key: "figure"}
    from matplotlib.backend_bases import FigureCanvasBase

    formats = dict(FigureCanvasBase.get_supported_filetypes())
    import shutil

    if not any(shutil.which(tex) for tex in ("xelatex", "pdflatex", "lualatex")):
        formats.pop("pgf", None)  # matplotlib writes PGF through LaTeX: refused before the run, not after it
    return formats


#: bytes of one file or folder name at most (NAME_MAX of Linux, macOS and Windows file systems)
MAX_NAME_BYTES = 255
#: bytes of a whole path at most (Linux's PATH_MAX of 4096, less the terminating NUL)
MAX_PATH_BYTES = 4095


def check_utf8_name(path: Path, what: str, error: type = ResultFileError) -> None:
    """``error`` unless ``path`` can be spelled in UTF-8, has no NUL character and is within
    the system's name limits (:data:`MAX_NAME_BYTES` per part, :data:`MAX_PATH_BYTES` in all).

    netCDF-C opens files by a UTF-8 name, so a name with undecodable bytes (``\\xff.nc``)
    failed only after the run; a NUL (TOML's ``"\\u0000"``) had raised a bare ValueError
    from ``os.stat`` and an over-long path a bare ``[Errno 36]`` OSError."""
    text = str(path)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise error(f"{_label(path, what)}: expected a file name in UTF-8 (netCDF and the figure writers "
                    f"need one), got undecodable bytes") from None
    if "\x00" in text:
        raise error(f"{_label(path, what)}: expected a file name without NUL characters, got one at "
                    f"character {text.index(chr(0))}")
    longest = max((len(os.fsencode(part)) for part in Path(path).parts), default=0)
    if longest > MAX_NAME_BYTES:  # the OS said "[Errno 36] File name too long" and printed all of it
        raise error(f"{_label(path, what)}: expected names of at most {MAX_NAME_BYTES} bytes per folder or "
                    f"file, got one of {longest} bytes")
    if len(os.fsencode(text)) > MAX_PATH_BYTES:
        raise error(f"{_label(path, what)}: expected a path of at most {MAX_PATH_BYTES} bytes, got one of "
                    f"{len(os.fsencode(text))} bytes")


def folder_ending(name: str) -> str | None:
    """The ending that makes ``name`` a folder to the system although ``Path(name)`` drops
    it: ``"/"`` (``r.nc/``), ``"/."`` or ``"/.."`` (``t.csv/.``); None for a file name."""
    if name.endswith(("/", os.sep)):
        return "/"
    base = os.path.basename(name)
    return "/" + base if base in (".", "..") else None


def as_path(what: str, value: object, *, error: type = ResultFileError, kind: str = "file") -> Path:
    """``value`` as a Path if it is a path a library call can take: a non-empty ``str`` or
    ``os.PathLike`` giving a ``str`` (not bytes, None or a number), spelled in UTF-8
    (:func:`check_utf8_name`). Otherwise ``error`` (:class:`ResultFileError` for an output,
    :class:`InputFileError` for an input) naming ``what``; ``kind`` is ``"file"`` or
    ``"folder"``."""
    raw = value
    if isinstance(value, PathLike):
        try:
            raw = os.fspath(value)
        except TypeError:
            raw = None
    if not isinstance(raw, str):
        raise error(f"{what}: expected a {kind} path (a str or os.PathLike), got {describe(value)}")
    if raw == "":
        raise error(f"{what}: expected a {kind} path, got an empty string")
    ending = folder_ending(raw) if kind == "file" else None
    if ending:  # Path drops it: "r.nc/" had written the file r.nc, "t.csv/." had read t.csv
        raise error(f"{what} {describe(raw)}: ends in '{ending}', which names a folder; expected a file name")
    p = Path(raw)
    check_utf8_name(p, what, error)
    return p


def check_output_path(path: str | PathLike[str], what: str, formats: dict[str, str] | None = None) -> Path:
    """Check, before any work, that ``path`` can be written: its folder exists, is a folder
    and is writable (a probe file is created and removed), and ``path`` is not a folder or
    a special file. With ``formats``, the suffix must be one of its keys (a figure).

    Raises :class:`ResultFileError` (exit code 4) for the file system and
    :class:`ConfigError` (exit code 2) for an unsupported format."""
    if isinstance(path, str) and path == "":  # a ConfigError (exit code 2), as the CLI always gave
        raise ConfigError(f"{what}: expected a file path, got an empty string")
    p = as_path(what, path)
    if formats is not None:
        suffix = p.suffix.lower().lstrip(".")
        if suffix not in formats:
            raise ConfigError(
                f"{what} {describe(str(p))}: expected a file name ending in one of "
                f"{', '.join('.' + k for k in sorted(formats))}, got "
                + (f"'.{suffix}'" if suffix else "no suffix")
            )
    check_utf8_name(p, what, ResultFileError)
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.exists():
        raise ResultFileError(f"{_label(p, what)}: folder {describe(str(folder))} does not exist")
    if not folder.is_dir():
        raise ResultFileError(f"{_label(p, what)}: {describe(str(folder))} is not a folder")
    if p.is_dir():
        raise ResultFileError(f"{_label(p, what)}: is a directory, expected a file name")
    if p.exists() and not p.is_file():
        raise ResultFileError(f"{_label(p, what)}: is not a regular file (a FIFO, socket or device)")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".probe", dir=folder)
    except OSError as exc:
        raise ResultFileError(
            f"{_label(p, what)}: folder {describe(str(folder))} is not writable ({exc.strerror or exc})"
        ) from None
    os.close(fd)
    os.unlink(probe)
    return p


def csv_number(cell: str) -> float:
    """A CSV cell as a float, in CSV's number syntax: Python's ``1_000`` is refused
    (ValueError, as for any other text that is not a number)."""
    if "_" in cell:
        raise ValueError(f"not a number: {describe(cell)}")
    return float(cell)


def parse_toml(text: str, origin: str) -> dict:
    """The tables of TOML ``text``; a :class:`~auvtrack.errors.ConfigError` naming
    ``origin`` (the file or key it came from) for text that is not valid TOML or is nested
    too deeply for the parser."""
    import tomllib

    _check_dotted_keys(text, origin)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{origin}: not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{origin}: not valid TOML: arrays or tables nested too deeply") from None
    except ValueError:  # not TOMLDecodeError (caught above): an integer past Python's int-to-str limit
        raise ConfigError(f"{origin}: an integer literal of more than 4300 digits; expected numbers within the "
                          f"float range") from None


#: most parts of one dotted key (``a.b.c = 1`` has 3): tomllib's time grows with the square of
#: the count (40,000 parts took 85 s); auvtrack's files nest a few levels
MAX_KEY_PARTS = 64

#: a run of dotted key parts (a quoted part is blanked to ""), from a part's start: the lookbehind
#: and the possessive parts keep the scan linear (a 40,000-character bare run had taken 20 s)
_DOTTED = re.compile(r'(?<![A-Za-z0-9_-])(?:(?:[A-Za-z0-9_-]++|"")[ \t]*+\.[ \t]*+)+(?:[A-Za-z0-9_-]++|"")')
_SPECIAL = re.compile(r"[\"'#]")


def _end_of_basic(text: str, k: int, close: str, limit: int) -> int:
    """The index after the first ``close`` at or after ``k`` (before ``limit``) not escaped
    by an odd run of backslashes; ``limit`` if there is none (unterminated)."""
    while True:
        j = text.find(close, k, limit)
        if j < 0:
            return limit
        slashes = len(text[k:j]) - len(text[k:j].rstrip("\\"))
        if slashes % 2 == 0:
            return j + len(close)
        k = j + 1


def _toml_syntax(text: str) -> str:
    """``text`` with every string (multi-line ones included, escapes honoured) blanked to
    ``""`` and every comment removed, its newlines kept (so line numbers stay): one linear
    pass. What is left is keys, headers, numbers, dates and punctuation."""
    out, i, n = [], 0, len(text)
    while True:
        m = _SPECIAL.search(text, i)
        if m is None:
            out.append(text[i:])
            return "".join(out)
        k = m.start()
        out.append(text[i:k])
        eol = text.find("\n", k)
        eol = n if eol < 0 else eol
        c = text[k]
        if c == "#":
            i = eol
            continue
        if text.startswith(c * 3, k):  # a multi-line string: literal ones have no escapes
            end = text.find(c * 3, k + 3) if c == "'" else _end_of_basic(text, k + 3, c * 3, n)
            end = n if end < 0 else (end + 3 if c == "'" else end)
            while text.startswith(c, end) and end < n:  # up to two quotes of the content close it
                end += 1
        else:
            end = text.find(c, k + 1, eol) if c == "'" else _end_of_basic(text, k + 1, c, eol)
            end = eol if end < 0 else (end + 1 if c == "'" else end)
        out.append('""' + "\n" * text.count("\n", k, end))
        i = end


def _check_dotted_keys(text: str, origin: str) -> None:
    """ConfigError naming the line of a key (or table header) of more than
    :data:`MAX_KEY_PARTS` dotted parts. Outside strings and comments such a run can only be
    a key: no TOML value holds more than one dot (``1.5``, ``1979-05-27T07:32:00.999``)."""
    if text.count(".") <= MAX_KEY_PARTS:
        return
    syntax = _toml_syntax(text)
    for m in _DOTTED.finditer(syntax):
        parts = m[0].count(".") + 1
        if parts > MAX_KEY_PARTS:
            line = syntax.count("\n", 0, m.start()) + 1
            raise ConfigError(f"{origin}: line {line}: a key of {parts} dotted parts; expected at most {MAX_KEY_PARTS}")
