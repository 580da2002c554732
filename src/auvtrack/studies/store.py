"""The results store: one Zarr (format 2) group, readable with ``xarray.open_zarr``.

Layout (``<out>/<study name>.zarr``)::

    .zgroup .zattrs .zmetadata     consolidated metadata, written once when the store is created
    run/ seed/ done/ status/ ...   one array per summary field, dimension ``run``, Zarr chunk = study chunk
    initial_attitude/ ...          sampled parameters: (run,), (run, xyz) or (run, wxyz)
    trajectory/                    optional (run, sample, column) decimated records
    saddles/                       group: the runs started at the saddles of Lemma 1 (dimension ``case``)
    .progress/chunk-000012.done    one empty marker per finished chunk (the only record of completion)

Atomicity: the store is created in a temporary folder and renamed into place. A chunk's
files are encoded (each array's own codec, from its ``.zarray``) into a temporary folder
beside the store (``.<name>.zarr.chunk-K.<pid>.tmp``), then moved into the store with
``os.replace`` (atomic on one file system) and the marker is created last. A process killed at any point leaves either the
previous chunk file or the complete new one; a chunk without its marker is recomputed on
resume (its numbers are the same, so a file moved before the kill is rewritten unchanged).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, ResultFileError, describe
from .integrity import read_json

__all__ = ["Var", "StudyStore", "open_results", "FORMAT_VERSION"]

FORMAT_VERSION = 2  # 2: peak_thrust, peak_thruster_use, time_saturated (full compiled loop)


@dataclass(frozen=True)
class Var:
    name: str
    dtype: str
    dims: tuple[str, ...]
    tail: tuple[int, ...] = ()  # extra dimension lengths after the first
    fill: Any = None
    attrs: dict | None = None


def _zarr():
    try:
        import zarr
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ResultFileError(f"the study store needs zarr: pip install 'auvtrack[scale]' ({exc})") from None
    return zarr


def _create_arrays(root: Path, groups: dict[str, tuple[int, int, list[Var], dict]], attrs: dict) -> None:
    """``groups``: path ('' = root) -> (length, chunk, variables, group attrs)."""
    zarr = _zarr()
    g0 = zarr.open_group(str(root), mode="w", zarr_format=2)
    g0.attrs.update(attrs)
    for gpath, (n, chunk, variables, gattrs) in groups.items():
        g = g0 if gpath == "" else g0.create_group(gpath)
        if gpath:
            g.attrs.update(gattrs)
        for v in variables:
            # integer arrays get no fill value (xarray would decode one as a mask and turn them into floats);
            # their unwritten chunks read as 0
            fill = (np.nan if v.fill is None else v.fill) if np.dtype(v.dtype).kind == "f" else None
            a = g.create_array(v.name, shape=(n, *v.tail), chunks=(chunk, *v.tail), dtype=v.dtype,
                               fill_value=fill, attributes={"_ARRAY_DIMENSIONS": list(v.dims), **(v.attrs or {})})
            del a
    zarr.consolidate_metadata(str(root))


class StudyStore:
    """A results store on disk (see the module docstring)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)

    # -- creation / opening ---------------------------------------------------------
    def exists(self) -> bool:
        return self.path.exists()

    def attrs(self) -> dict:
        try:
            a = read_json(self.path / ".zattrs")
        except (OSError, ValueError) as exc:
            raise ResultFileError(f"store {describe(str(self.path))}: not a study store ({exc})") from None
        if not isinstance(a, dict):
            raise ResultFileError(f"store {describe(str(self.path))}: not a study store (.zattrs holds a "
                                  f"{type(a).__name__}, expected a table)")
        return a

    def check_compatible(self, fingerprint: str, numbers: str, chunk_size: int, expected: dict | None = None,
                         layout: dict | None = None, chunk_key: str = "chunk_size") -> None:
        """The store holds this very study (same numbers and chunking), else an error.

        ``chunk_key`` names where ``chunk_size`` came from in the message: the argument
        (``chunk_size``, the CLI's ``--chunk-size``) or the study file (``study.chunk_size``).

        ``expected``: the root attributes this study writes (``study_name``, ``runs``, ``seed``,
        ...) and ``layout`` its ``.layout.json`` table: when the store's fingerprint is this
        study's, an attribute or a layout that differs is damage (ResultFileError, naming it),
        not another study. A store whose ``study_fingerprint_numbers`` and ``chunk_size`` are this
        study's but whose ``study_fingerprint`` is not, is damaged too (the fingerprint is a
        function of those)."""
        a = self.attrs()
        fmt = a.get("auvtrack_study_format")
        if _int(fmt) and 0 < fmt < FORMAT_VERSION:
            raise ResultFileError(f"store {describe(str(self.path))}: written by an older auvtrack (study store format {fmt}, "
                                  f"this version writes {FORMAT_VERSION} with the thruster summaries); it is still "
                                  f"readable, but cannot be resumed: give another --out or remove it")
        self.check_format(a)
        from .integrity import check_attributes

        check_attributes(self.path, a, self.layout())
        where = f"store {str(self.path)!r}"
        if a["study_fingerprint"] == fingerprint:
            for key, want in (expected or {}).items():
                if a.get(key) != want:
                    raise ResultFileError(f"{where}: attribute {key} = {describe(a.get(key))} contradicts its "
                                          f"study_fingerprint {fingerprint}, which is this study's (with {key} = "
                                          f"{describe(want)}); the store is damaged: remove it and run the study "
                                          f"again")
            if layout is not None and json.loads(json.dumps(layout)) != self._layout_json():
                raise ResultFileError(f"{where}: .layout.json does not describe the study of its study_fingerprint "
                                      f"{fingerprint} (this study); the store is damaged: remove it and run the "
                                      f"study again")
            return
        if a["study_fingerprint_numbers"] == numbers:
            if a["chunk_size"] != chunk_size:
                raise ConfigError(f"{chunk_key}: {chunk_size}, but the store {describe(str(self.path))} was started with "
                                  f"chunk_size {a['chunk_size']}; resume with that (or remove the store)")
            raise ResultFileError(f"{where}: attribute study_fingerprint = {describe(a['study_fingerprint'])} contradicts its "
                                  f"study_fingerprint_numbers and chunk_size {chunk_size}, which are this study's "
                                  f"(fingerprint {fingerprint}); the store is damaged: remove it and run the study "
                                  f"again")
        raise ConfigError(f"store {describe(str(self.path))}: holds another study (name {describe(a.get('study_name'))}, "
                          f"{a.get('runs')} runs, fingerprint {a.get('study_fingerprint_numbers')}); it is not "
                          f"resumed: give another --out or remove the store")

    def check_format(self, a: dict, readable=(FORMAT_VERSION,)) -> None:
        """``auvtrack_study_format`` is one of ``readable``, else a ResultFileError."""
        fmt = a.get("auvtrack_study_format")
        if "auvtrack_study_format" not in a:
            raise ResultFileError(f"store {describe(str(self.path))}: not an auvtrack study store (no attribute "
                                  f"auvtrack_study_format); give another --out or remove it")
        if not (_int(fmt) and fmt in readable):
            newer = " (a newer auvtrack?)" if _int(fmt) and fmt > FORMAT_VERSION else ""
            raise ResultFileError(f"store {describe(str(self.path))}: not an auvtrack study store of format "
                                  f"{' or '.join(map(str, readable))}: attribute auvtrack_study_format = "
                                  f"{describe(fmt)}{newer}; give another --out or remove it")

    def validate(self, readable=(FORMAT_VERSION,)) -> dict:
        """Attributes, layout and every array's metadata checked against each other
        (:mod:`.integrity`); returns the layout. ResultFileError (naming the attribute or
        array) for a damaged store."""
        from .integrity import check_attributes, check_metadata

        a = self.attrs()
        self.check_format(a, readable)
        lay = self.layout()
        check_attributes(self.path, a, lay)
        check_metadata(self.path, lay, a)
        return lay

    def create(self, groups: dict, attrs: dict, initial: dict[str, np.ndarray] | None = None) -> None:
        if self.path.exists():
            raise ResultFileError(f"store {describe(str(self.path))}: already exists")
        tmp = self.path.with_name(f".{self.path.name}.creating.{os.getpid()}")
        self.clean_temporaries()  # also a creating folder a killed sweep left
        shutil.rmtree(tmp, ignore_errors=True)
        from ..io.atomic import deferred_signals

        try:
            # zarr writes the metadata from its own event-loop thread: a signal in the middle had removed the
            # folder while that thread still wrote into it (left behind, and zarr's exit-time traceback), so the
            # signal waits until zarr has returned
            with deferred_signals():
                _create_arrays(tmp, groups, {**attrs, "auvtrack_study_format": FORMAT_VERSION})
            for name, data in (initial or {}).items():  # encoded here: Zarr's writer took hours for 1e8 runs
                meta = _read_array_meta(tmp, "", name)
                for ck, blob in _encoded_chunks(name, meta, 0, data):
                    (tmp / name / ck).write_bytes(blob)
            (tmp / ".progress").mkdir()
            (tmp / ".layout.json").write_text(json.dumps(_layout_to_json(groups)))
            os.rename(tmp, self.path)
        except BaseException:
            with deferred_signals():  # a second signal may not cut the removal short (it left the folder)
                shutil.rmtree(tmp, ignore_errors=True)
            raise

    def _layout_json(self):
        try:
            return read_json(self.path / ".layout.json")
        except (OSError, ValueError) as exc:
            raise ResultFileError(f"store {describe(str(self.path))}: damaged .layout.json ({exc}); remove the store "
                                  f"and run the study again") from None

    def layout(self) -> dict:
        """The groups of ``.layout.json``: ``{'' | 'saddles': (length, chunk, [Var], attrs)}``."""
        d = self._layout_json()
        try:
            out = _layout_from_json(d)
            problem = _layout_problem(out)
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            problem = f"{type(exc).__name__}: {exc}"
        if problem:
            raise ResultFileError(f"store {describe(str(self.path))}: damaged .layout.json ({problem}); remove the store "
                                  f"and run the study again") from None
        return out

    def incomplete_chunks(self, done: set[int], saddles_done: bool = False) -> dict[str, str]:
        """The finished chunks whose files are not all there or damaged (a file removed,
        truncated; :func:`.integrity.damaged_chunks`): ``{marker key: 'file: why'}`` (``chunk-K``
        of the runs, ``saddles`` for the saddle group). A missing array folder, or a chunk
        file that is a folder, is an error."""
        from .integrity import damaged_chunks

        lay = self.layout()
        out = {f"chunk-{k:06d}": why for k, why in damaged_chunks(self.path, lay, "", done).items()}
        if saddles_done and "saddles" in lay:
            for why in damaged_chunks(self.path, lay, "saddles", {0}).values():
                out["saddles"] = why
        return out

    def forget(self, key: str) -> None:
        """Remove a marker (``chunk-K``, ``saddles``), so that its runs are computed again."""
        with contextlib.suppress(FileNotFoundError):
            self._marker(key).unlink()

    # -- progress ---------------------------------------------------------------------
    def _marker(self, key: str) -> Path:
        return self.path / ".progress" / f"{key}.done"

    def is_done(self, key: str) -> bool:
        return self._marker(key).exists()

    def done_chunks(self) -> set[int]:
        out = set()
        for p in (self.path / ".progress").glob("chunk-*.done"):
            digits = p.name[6:-5]
            if digits.isascii() and digits.isdigit():  # chunk--00001.done had been chunk -1, counted as the last chunk
                out.add(int(digits))
        return out

    def clean_temporaries(self) -> None:
        """Remove the temporary folders of killed sweeps of this store: chunk folders
        (``.NAME.chunk-K.PID.tmp``) and creation folders (``.NAME.creating.PID``) of
        processes that no longer run."""
        for p in self.path.parent.glob(f".{self.path.name}.*.tmp"):
            shutil.rmtree(p, ignore_errors=True)
        for p in self.path.parent.glob(f".{self.path.name}.creating.*"):
            pid = p.name.rsplit(".", 1)[-1]
            if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
                shutil.rmtree(p, ignore_errors=True)

    # -- writing ----------------------------------------------------------------------
    def _array_meta(self, group: str, name: str):
        """``(dtype, chunk shape, fill value, codec)`` of an array, read once from its ``.zarray``."""
        cache = self.__dict__.setdefault("_meta", {})
        m = cache.get((group, name))
        if m is None:
            m = cache[(group, name)] = _read_array_meta(self.path, group, name)
        return m

    def write(self, key: str, group: str, start: int, arrays: dict[str, np.ndarray]) -> None:
        """Write ``arrays`` (rows ``start:start+len``, chunk aligned) of ``group`` atomically
        and mark ``key`` done.

        Each chunk is encoded here with the array's own codec (its ``.zarray``: Blosc) into
        a temporary folder beside the store and moved in with ``os.replace``; the marker is
        written last. (Zarr's own writer costs ~50 synchronous hand-offs to its I/O thread
        per chunk, 0.1-0.6 s per chunk of the client's time on a busy machine.) A chunk that
        reaches past the end of the array is padded with the fill value, as Zarr does."""
        _zarr()
        tmp = self.path.with_name(f".{self.path.name}.{key}.{os.getpid()}.tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        try:
            dest = self.path / group if group else self.path
            moves = []
            where = f"{group}/" if group else ""
            for name in arrays:  # checked before any file is moved: a failed write leaves the store as it was
                meta = self._array_meta(group, name)
                for k in range(start // meta[1][0], -(-(start + len(arrays[name])) // meta[1][0])):
                    ck = ".".join([str(k)] + ["0"] * (len(meta[1]) - 1))
                    if (dest / name / ck).is_dir() or not (dest / name).is_dir():
                        what = "is a folder" if (dest / name / ck).is_dir() else "has no array folder"
                        raise ResultFileError(f"store {describe(str(self.path))}: chunk file {where}{name}/{ck} {what}; "
                                              f"nothing of {key} was written (remove it, or the store)")
            for name, data in arrays.items():
                tmp.mkdir(exist_ok=True)
                for ck, blob in _encoded_chunks(name, self._array_meta(group, name), start, data):
                    f = tmp / f"{name}.{ck}"  # one flat folder: each directory removed costs ~2 ms here
                    f.write_bytes(blob)
                    moves.append((f, dest / name / ck))
            delay = float(os.environ.get("AUVTRACK_TEST_CHUNK_DELAY", "0") or 0)
            for i, (src, dst) in enumerate(moves):
                os.replace(src, dst)
                if delay and i == 0:  # tests only: widen the window between the moves and the marker
                    import time

                    time.sleep(delay)
            marker_tmp = self.path / ".progress" / f".{key}.{os.getpid()}"
            marker_tmp.write_text("")
            os.replace(marker_tmp, self._marker(key))
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def _read_array_meta(root: Path, group: str, name: str):
    """``(dtype, chunk shape, fill value, codec)`` of an array from its ``.zarray``."""
    import numcodecs

    path = (root / group / name if group else root / name) / ".zarray"
    try:
        z = read_json(path)
    except (OSError, ValueError) as exc:
        raise ResultFileError(f"store {describe(str(root))}: array {describe(name)}: unreadable metadata ({exc})") from None
    if z.get("zarr_format") != 2 or z.get("filters") or z.get("order", "C") != "C" or \
            z.get("dimension_separator", ".") != ".":
        raise ResultFileError(f"store {describe(str(root))}: array {describe(name)}: expected a Zarr 2 array in C "
                              f"order without filters, got {z}")
    dt = np.dtype(z["dtype"])
    fill = z.get("fill_value")
    fill = 0 if fill is None else {"NaN": np.nan, "Infinity": np.inf, "-Infinity": -np.inf}.get(fill, fill)
    codec = numcodecs.get_codec(z["compressor"]) if z.get("compressor") else None
    return dt, tuple(z["chunks"]), fill, codec


def _encoded_chunks(name: str, meta, start: int, data):
    """``(chunk key, encoded bytes)`` of rows ``start:start+len(data)`` of an array with
    ``meta = (dtype, chunks, fill, codec)``, as Zarr 2 stores them; the last chunk of the
    array is padded with the fill value, as Zarr does."""
    dt, chunks, fill, codec = meta
    a = np.asarray(data).astype(dt, copy=False)
    c0 = chunks[0]
    if start % c0 or a.shape[1:] != chunks[1:]:
        raise ValueError(f"store write {describe(name)}: rows {start}.. of shape {a.shape} do not align with the "
                         f"chunks {chunks}")
    for k in range(start // c0, -(-(start + len(a)) // c0)):
        part = a[k * c0 - start:(k + 1) * c0 - start]
        if len(part) < c0:  # the last chunk of the array
            block = np.full(chunks, fill, dtype=dt)
            block[:len(part)] = part
            part = block
        raw = np.ascontiguousarray(part).tobytes()
        yield ".".join([str(k)] + ["0"] * (len(chunks) - 1)), (codec.encode(raw) if codec is not None else raw)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _layout_to_json(groups):
    return {g: [n, c, [dict(name=v.name, dtype=v.dtype, dims=list(v.dims), tail=list(v.tail),
                            fill=(None if v.fill is None else (v.fill if not isinstance(v.fill, float) or np.isfinite(v.fill) else "nan")),
                            attrs=v.attrs) for v in vs], ga]
            for g, (n, c, vs, ga) in groups.items()}


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _layout_problem(lay: dict) -> str | None:
    """What is wrong with a layout read from ``.layout.json`` (None: nothing)."""
    if "" not in lay:
        return "no root group"
    for g, (n, c, vs, ga) in lay.items():
        if g not in ("", *GROUPS):
            return f"unknown group {g!r}"
        if not (_int(n) and n >= 1 and _int(c) and c >= 1) or not isinstance(ga, dict) or not vs:
            return f"group {g!r}: length {n!r}, chunk {c!r}, {len(vs)} arrays"
        for v in vs:
            if not (isinstance(v.name, str) and v.name and "/" not in v.name and not v.name.startswith(".")) \
                    or not all(_int(t) and t >= 1 for t in v.tail) or len(v.dims) != 1 + len(v.tail):
                return f"group {g!r}: array {v.name!r}"
            np.dtype(v.dtype)
    return None


def _layout_from_json(d):
    out = {}
    for g, (n, c, vs, ga) in d.items():
        out[g] = (n, c, [Var(v["name"], v["dtype"], tuple(v["dims"]), tuple(v["tail"]),
                             (np.nan if v["fill"] == "nan" else v["fill"]), v["attrs"]) for v in vs], ga)
    return out


GROUPS = ("saddles",)
"""The groups of a store besides its root (``open_results(path, group=...)``)."""


def open_results(path: str | Path, group: str | None = None, completed_only: bool = False):
    """The store as an :class:`xarray.Dataset` (``group="saddles"`` for the saddle runs);
    ``completed_only`` keeps the runs of finished chunks."""
    import xarray as xr

    from ..errors import InputFileError
    from ..io.files import as_path
    from ..validation import as_bool

    p = as_path("store", path, error=InputFileError, kind="folder")
    completed_only = as_bool("completed_only", completed_only)
    if group is not None and (not isinstance(group, str) or group not in GROUPS):
        raise ConfigError(f"group: expected None or one of {GROUPS}, got {describe(group)}")
    if not (p / ".zattrs").is_file():
        raise ResultFileError(f"store {describe(str(p))}: not a study store (no .zattrs)")
    if group is not None and not (p / group / ".zgroup").is_file():
        raise ResultFileError(f"store {describe(str(p))}: has no {describe(group)} group (the study has no saddle runs)")
    from .integrity import damaged_chunks

    st = StudyStore(p)
    lay = st.validate(readable=tuple(range(1, FORMAT_VERSION + 1)))
    done = {"": st.done_chunks(), "saddles": {0} if st.is_done("saddles") else set()}
    for g in lay:
        for k, why in sorted(damaged_chunks(p, lay, g, done.get(g, set()), present=True).items()):
            raise ResultFileError(f"store {describe(str(p))}: chunk file {why}; resume the sweep to compute it again")
    for meta in (p / ".zgroup", p / ".zmetadata", *((p / group / ".zgroup",) if group else ())):
        try:  # what zarr reads itself: a FIFO .zgroup had hung the open, a link to /dev/zero filled the memory
            if os.path.lexists(meta):
                read_json(meta)
        except (OSError, ValueError) as exc:
            raise ResultFileError(f"store {describe(str(p))}: {meta.name} is unreadable ({exc}); resume the sweep "
                                  f"in a new folder") from None
    try:
        ds = xr.open_zarr(str(p), group=group, consolidated=True)
    except Exception as exc:  # noqa: BLE001 - a damaged store: zarr and xarray raise many kinds
        raise ResultFileError(f"store {describe(str(p))}: cannot be read ({type(exc).__name__}: {exc})") from None
    if completed_only and group is None:
        ds = ds.isel(run=np.flatnonzero(ds["done"].values == 1))
    return ds
