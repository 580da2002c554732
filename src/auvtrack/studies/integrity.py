"""Checks of a study store against itself: attributes, layout, array metadata, chunk files.

A store is damaged (:class:`~auvtrack.errors.ResultFileError`, CLI exit 4, naming the store
and the attribute, array or chunk) when

* a root attribute the sweep writes is missing or of the wrong kind, or contradicts another
  one: ``runs`` / ``chunk_size`` against the root group of ``.layout.json``; ``study_name``,
  ``seed`` and the tolerances against the ``[study]`` table of ``study_toml`` (``runs`` and
  ``chunk_size`` there may be overridden on the command line, so they are not compared);
* an array's ``.zarray`` (what the store's own writer reads) or its copy in ``.zmetadata``
  (what xarray reads) differs from what the layout implies: Zarr 2, C order, no filters,
  ``shape = (length, *tail)``, ``chunks = (chunk, *tail)``, the layout's dtype and fill value,
  a compressor (the same for every array: the store is created with one codec), and
  ``_ARRAY_DIMENSIONS``;
* a chunk file is a folder.

A chunk file that is missing, or whose bytes do not hold one encoded chunk of the array
(shorter than its Blosc header, a size other than the header's, or decoding to another
number of bytes), is reported by :func:`damaged_chunks`; a resumed sweep computes that
chunk again (its numbers do not change) and :func:`~.store.open_results` refuses it.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import tomllib
from pathlib import Path

import numpy as np

from ..errors import ResultFileError, describe

__all__ = ["check_attributes", "check_metadata", "damaged_chunks", "chunk_problem"]

_HEX16 = re.compile(r"[0-9a-f]{16}")


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _real(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _attribute_rules():
    from .study import MAX_CHUNK_SIZE, MAX_RUNS

    return {
        "study_name": (lambda v: isinstance(v, str) and re.fullmatch(r"[A-Za-z0-9_.-]+", v) is not None,
                       "a study name ([A-Za-z0-9_.-]+)"),
        "description": (lambda v: isinstance(v, str), "a string"),
        "runs": (lambda v: _int(v) and 1 <= v <= MAX_RUNS, f"an integer in [1, {MAX_RUNS}]"),
        "chunk_size": (lambda v: _int(v) and 1 <= v <= MAX_CHUNK_SIZE, f"an integer in [1, {MAX_CHUNK_SIZE}]"),
        "seed": (lambda v: _int(v) and v >= 0, "an integer >= 0"),
        "study_fingerprint": (lambda v: isinstance(v, str) and _HEX16.fullmatch(v) is not None,
                              "16 hexadecimal digits"),
        "study_fingerprint_numbers": (lambda v: isinstance(v, str) and _HEX16.fullmatch(v) is not None,
                                      "16 hexadecimal digits"),
        "study_toml": (lambda v: isinstance(v, str), "the study file's text"),
        "position_tolerance": (lambda v: _real(v) and v > 0, "a finite number > 0 (m)"),
        "attitude_tolerance_deg": (lambda v: _real(v) and 0 < v < 180, "a number in (0, 180) (deg)"),
    }


def _damaged(path: Path, what: str) -> ResultFileError:
    return ResultFileError(f"store {str(path)!r}: {what}; the store is damaged: remove it and run the study again")


def check_attributes(path: Path, attrs: dict, layout: dict) -> None:
    """The root attributes are present, of their kinds, and agree with each other, with the
    layout and with the ``[study]`` table of ``study_toml`` (see the module docstring)."""
    for key, (ok, expected) in _attribute_rules().items():
        if key not in attrs:
            raise _damaged(path, f"attribute {key} is missing")
        if not ok(attrs[key]):
            raise _damaged(path, f"attribute {key} = {describe(attrs[key])}: expected {expected}")
    n, chunk = layout[""][0], layout[""][1]
    for key, value in (("runs", n), ("chunk_size", chunk)):
        if attrs[key] != value:
            raise _damaged(path, f"attribute {key} = {describe(attrs[key])} contradicts .layout.json ({value} "
                                 f"{'runs' if key == 'runs' else 'runs per chunk'})")
    text = attrs["study_toml"]
    if not text:  # a study built from a dict (study_from_dict) has no text
        return
    try:
        table = tomllib.loads(text).get("study", {})
    except tomllib.TOMLDecodeError as exc:
        raise _damaged(path, f"attribute study_toml is not TOML ({exc})") from None
    if not isinstance(table, dict):
        raise _damaged(path, "attribute study_toml has no [study] table")
    from .study import StudyMeta

    for key, field in (("study_name", "name"), ("seed", "seed"), ("position_tolerance", "position_tolerance"),
                       ("attitude_tolerance_deg", "attitude_tolerance_deg")):
        value = table.get(field, StudyMeta.model_fields[field].default)
        if attrs[key] != value:
            raise _damaged(path, f"attribute {key} = {describe(attrs[key])} contradicts study_toml ({field} = {describe(value)})")


#: largest metadata file of a store read (a study's are kilobytes; one linked to /dev/zero had
#: been read until the memory ran out)
MAX_METADATA_BYTES = 64 << 20


def read_json(file: Path):
    """The JSON of a store's metadata file: a regular file (symbolic links followed) of at most
    :data:`MAX_METADATA_BYTES`, nested as deeply as Python's parser reaches. Otherwise OSError
    or ValueError (the callers' messages name the store and the file)."""
    st = os.stat(file)
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{file.name} is not a regular file (a FIFO, socket or device)")
    if st.st_size > MAX_METADATA_BYTES:
        raise ValueError(f"{file.name} is {st.st_size} bytes, more than {MAX_METADATA_BYTES}")
    try:
        return json.loads(file.read_text())
    except RecursionError:  # deeply nested arrays: json's own recursion
        raise ValueError(f"{file.name} is nested too deeply") from None


def _read_json(path: Path, file: Path, what: str):
    try:
        return read_json(file)
    except (OSError, ValueError) as exc:
        raise _damaged(path, f"{what}: unreadable ({exc})") from None


def _expected_fill(v):
    if np.dtype(v.dtype).kind != "f":
        return None
    return math.nan if v.fill is None else float(v.fill)


def _same_fill(got, want) -> bool:
    if want is None:
        return got is None
    if isinstance(want, float) and math.isnan(want):
        return got == "NaN"
    return _real(got) and float(got) == want


def _check_array(path: Path, where: str, z, v, n: int, chunk: int) -> None:
    """``z`` (a ``.zarray`` table) is the array ``v`` of a group of ``n`` rows in chunks of ``chunk``."""
    if not isinstance(z, dict):
        raise _damaged(path, f"{where}: expected a table, got {describe(z)}")
    want_dtype = np.dtype(v.dtype)
    try:
        dtype = np.dtype(z.get("dtype")) if isinstance(z.get("dtype"), str) else None
    except TypeError:
        dtype = None
    checks = (
        ("zarr_format", z.get("zarr_format") == 2, "2"),
        ("order", z.get("order", "C") == "C", "'C'"),
        ("filters", not z.get("filters"), "null"),
        ("dimension_separator", z.get("dimension_separator", ".") == ".", "'.'"),
        ("shape", z.get("shape") == [n, *v.tail], str([n, *v.tail])),
        ("chunks", z.get("chunks") == [chunk, *v.tail], str([chunk, *v.tail])),
        ("dtype", dtype == want_dtype, repr(want_dtype.str)),
        ("fill_value", _same_fill(z.get("fill_value"), _expected_fill(v)),  # zarr's string "NaN", not JSON's NaN
         "null" if _expected_fill(v) is None else
         ("the string 'NaN'" if math.isnan(_expected_fill(v)) else repr(_expected_fill(v)))),
        ("compressor", isinstance(z.get("compressor"), dict) and isinstance(z["compressor"].get("id"), str),
         "a codec (every array of the store is compressed)"),
    )
    for key, ok, expected in checks:
        if not ok:
            raise _damaged(path, f"{where}: {key} = {describe(z.get(key))}, expected {expected}")
    import numcodecs

    try:
        numcodecs.get_codec(dict(z["compressor"]))
    except Exception as exc:  # noqa: BLE001 - numcodecs raises several kinds for a bad codec table
        raise _damaged(path, f"{where}: compressor {describe(z['compressor'])} is not a codec ({exc})") from None


def check_metadata(path: Path, layout: dict, attrs: dict) -> None:
    """Every array of the layout: its ``.zarray`` and ``.zattrs`` and their copies in
    ``.zmetadata`` as the layout implies (see the module docstring)."""
    cons = _read_json(path, path / ".zmetadata", ".zmetadata")
    meta = cons.get("metadata") if isinstance(cons, dict) else None
    if not isinstance(meta, dict):
        raise _damaged(path, ".zmetadata: expected a table with 'metadata'")
    if meta.get(".zattrs") != attrs:
        diff = sorted(k for k in set(attrs) | set(meta.get(".zattrs") or {})
                      if not isinstance(meta.get(".zattrs"), dict) or attrs.get(k) != meta[".zattrs"].get(k))
        raise _damaged(path, f".zattrs and its copy in .zmetadata differ (attributes {', '.join(diff)})")
    known = {".zattrs", ".zgroup"} | {f"{g}/{f}" for g in layout if g for f in (".zattrs", ".zgroup")} | {
        f"{g + '/' if g else ''}{v.name}/{f}" for g, (_, _, variables, _) in layout.items() for v in variables
        for f in (".zarray", ".zattrs")}
    ghosts = sorted(k for k in meta if k not in known)
    if ghosts:  # an array named only in .zmetadata had been opened as an all-NaN variable
        raise _damaged(path, f".zmetadata names {', '.join(map(repr, ghosts))}, which the store's layout does not hold")
    compressor = None
    for g, (n, chunk, variables, gattrs) in layout.items():
        prefix = f"{g}/" if g else ""
        if g:
            got = _read_json(path, path / g / ".zattrs", f"{g}/.zattrs")
            if got != gattrs or meta.get(f"{g}/.zattrs") != gattrs:
                raise _damaged(path, f"group {describe(g)}: attributes {describe(got)} differ from .layout.json's "
                                     f"{describe(gattrs)} (or from their copy in .zmetadata)")
        for v in variables:
            where = f"array {prefix + v.name!r}"
            if not (path / prefix / v.name).is_dir():
                raise _damaged(path, f"{where} is missing")
            z = _read_json(path, path / prefix / v.name / ".zarray", f"{where}: .zarray")
            _check_array(path, f"{where}: .zarray", z, v, n, chunk)
            if meta.get(f"{prefix}{v.name}/.zarray") != z:
                raise _damaged(path, f"{where}: .zarray and its copy in .zmetadata differ")
            if compressor is None:
                compressor = z["compressor"]
            elif z["compressor"] != compressor:
                raise _damaged(path, f"{where}: compressor {describe(z['compressor'])} differs from the other "
                                     f"arrays' {describe(compressor)}")
            za = _read_json(path, path / prefix / v.name / ".zattrs", f"{where}: .zattrs")
            if not isinstance(za, dict) or za.get("_ARRAY_DIMENSIONS") != list(v.dims) or \
                    meta.get(f"{prefix}{v.name}/.zattrs") != za:
                raise _damaged(path, f"{where}: attributes {describe(za)} do not name its dimensions "
                                     f"{list(v.dims)} (or differ from their copy in .zmetadata)")


def chunk_problem(file: Path, nbytes: int, codec) -> str | None:
    """Why ``file`` does not hold one encoded chunk of ``nbytes`` raw bytes (None: it does).
    A Blosc chunk is checked by its 16-byte header (raw and encoded sizes), then, like any
    other codec's, by decoding it (a consistent header over bytes that do not decompress
    had passed, and numcodecs' RuntimeError reached the user at the first read)."""
    try:
        st = file.stat()
        size = st.st_size
        if not stat.S_ISREG(st.st_mode):
            return "not a regular file (a FIFO, socket or device)"
        if size > nbytes + nbytes // 8 + 1024:  # no codec's encoding is that much larger: not read whole
            return f"{size} bytes, more than any encoding of {nbytes} bytes"
        with open(file, "rb") as fh:
            head = fh.read()
    except OSError as exc:
        return f"unreadable ({exc.strerror or exc})"
    if codec.codec_id == "blosc":
        if len(head) < 16:
            return f"{size} bytes, shorter than a Blosc header"
        raw, enc = int.from_bytes(head[4:8], "little"), int.from_bytes(head[12:16], "little")
        if enc != size or raw != nbytes:
            return f"{size} bytes, its Blosc header says {enc} bytes encoding {raw} (expected {nbytes})"
    try:
        out = codec.decode(head)
    except Exception as exc:  # noqa: BLE001 - any codec's error
        return f"does not decode ({type(exc).__name__}: {exc})"
    if len(memoryview(out).cast("B")) != nbytes:
        return f"decodes to {len(memoryview(out).cast('B'))} bytes, expected {nbytes}"
    return None


def damaged_chunks(path: Path, layout: dict, group: str, required: set[int], present: bool = False) -> dict[int, str]:
    """The chunks of ``group`` whose file of some array is missing (of the ``required``
    chunks: the finished ones) or damaged (:func:`chunk_problem`; the required chunks, and
    with ``present`` every chunk file there): ``{chunk: 'array/key is ...'}``. Every array of
    a finished chunk has its file (a chunk writes them all). A chunk file that is a folder
    is an error naming it."""
    import numcodecs

    n, chunk, variables, _ = layout[group]
    prefix = f"{group}/" if group else ""
    out: dict[int, str] = {}
    for v in variables:
        folder = path / prefix / v.name
        if not folder.is_dir():
            raise _damaged(path, f"array {describe(prefix + v.name)} is missing")
        try:
            z = read_json(folder / ".zarray")
        except (OSError, ValueError) as exc:
            raise _damaged(path, f"array {describe(prefix + v.name)}: unreadable .zarray ({exc})") from None
        codec = numcodecs.get_codec(dict(z["compressor"]))
        nbytes = int(np.prod([chunk, *v.tail])) * np.dtype(v.dtype).itemsize
        tail = ".0" * len(v.tail)
        wanted = {k for k in required if 0 <= k < -(-n // chunk)}  # a stray marker past the end: no chunk
        if present:  # the files there (a listing: a large store has many chunks)
            key = re.compile(r"(\d+)" + re.escape(tail))
            wanted |= {int(m.group(1)) for e in os.scandir(folder) if (m := key.fullmatch(e.name))}
        for k in sorted(wanted):
            f = folder / f"{k}{tail}"
            if f.is_dir():
                raise ResultFileError(f"store {describe(str(path))}: chunk file {prefix}{v.name}/{k}{tail} is a folder; "
                                      f"remove that folder (the chunk is then computed again on resume)")
            if f.exists() and not f.is_file():  # a FIFO had hung both readers
                raise ResultFileError(f"store {describe(str(path))}: chunk file {prefix}{v.name}/{k}{tail} is not a regular "
                                      f"file; remove it (the chunk is then computed again on resume)")
            if not f.exists():
                if k in required:  # (a chunk not finished may have no file yet)
                    out.setdefault(k, f"{prefix}{v.name}/{k}{tail} is missing")
                continue
            why = chunk_problem(f, nbytes, codec)
            if why is not None:
                out.setdefault(k, f"{prefix}{v.name}/{k}{tail} is damaged ({why})")
    return out
