"""The one netCDF-4 writer of results files, through the netCDF4 library (no xarray).

:class:`ResultWriter` appends consecutive pieces of one run (:class:`~auvtrack.sim.SimulationResult`
objects holding consecutive samples) to a results file, so that a long run is written
while it goes on and never held whole in memory; :func:`~auvtrack.io.save_result` is the
same writer with one piece. The file has what files always had (``auvtrack_format =
"auvtrack-result-1"``): one variable per row of :data:`auvtrack.schema.RESULT_VARIABLES`
over ``time`` (and ``axis`` / ``row, col`` / ``thruster``) with ``units``, ``long_name``,
``frame`` and ``_FillValue = NaN``, the per-run :data:`~auvtrack.schema.RUN_VARIABLES`
over ``thruster`` (only with thrusters), the coordinates ``time``, ``axis``, ``row``,
``col``, ``thruster``, and the global attributes of :func:`global_attributes`. What
differs from the files xarray wrote before: ``time`` is an unlimited dimension and the
variables are chunked along it (optionally zlib-compressed, lossless); readers
(:func:`~auvtrack.io.read_result`, ``xarray.open_dataset``) see the same data.

The file is atomic (:class:`~auvtrack.io.atomic.AtomicFile`): it is written to a hidden
temporary file in the target's folder and renamed over the target only by
:meth:`ResultWriter.close`, with SIGINT / SIGTERM deferred over each piece's write and over
the close and rename; on an error, a signal or :meth:`ResultWriter.abort` the temporary
file is removed and the target is left as it was. Global attributes (status, message,
metadata) are written at the close, from the last piece, since a run's status and wall
time are known only at its end. A writer dropped without :meth:`~ResultWriter.close` or
:meth:`~ResultWriter.abort` (garbage-collected, or still open at interpreter exit) is
aborted by a finalizer: its temporary file is removed.
"""

from __future__ import annotations

import json
import weakref
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

import numpy as np

from ..conventions import NOT_NUMBERS
from ..errors import ArgumentTypeError, AuvtrackError, ConfigError, ResultFileError, describe
from ..schema import DIM_SIZES, RESULT_VARIABLES, RUN_VARIABLES
from ..validation import as_callback, is_iterable

__all__ = ["ResultWriter", "write_pieces", "global_attributes", "variable_attributes", "FORMAT",
           "MIN_CHUNK_SAMPLES", "MAX_CHUNK_SAMPLES"]

FORMAT = "auvtrack-result-1"
"""The ``auvtrack_format`` global attribute of every results file."""

MIN_CHUNK_SAMPLES = 1024
"""Fewest samples per chunk along ``time`` when the run's length is not known in advance."""
MAX_CHUNK_SAMPLES = 8192
"""Most samples per chunk (a 3 x 3 variable's chunk is then 576 KiB)."""

#: global attributes every file has, before the run's own
_FIXED_ATTRS = {
    "title": "auvtrack closed-loop simulation",
    "Conventions": "CF-1.8",
    "auvtrack_format": FORMAT,
    "references": "Sanyal & Chyba, Robust Feedback Tracking of AUVs with Disturbance Rejection, ACC 2009 "
                  "(with auvtrack errata)",
    "frames": "world NED (z down), body FRD with origin at C_G",
}


def global_attributes(status: str, message: str, metadata: Mapping[str, Any]) -> dict[str, Any]:
    """The global attributes of a results file: the fixed ones, ``status``, ``message``,
    ``metadata_json`` (the whole metadata as JSON) and ``run_<key>`` for each metadata value
    that is a str, int or float (not a bool).

    ``status`` must be one of :data:`auvtrack.sim.result.STATUSES` (what the reader
    accepts), ``message`` a str without NUL (netCDF drops it silently) and ``metadata`` a
    mapping; otherwise :class:`~auvtrack.errors.ConfigError` naming the argument."""
    from ..sim.result import STATUSES

    if not isinstance(status, str) or status not in STATUSES:
        raise ConfigError(f"status: expected one of {STATUSES}, got {describe(status)}")
    if not isinstance(message, str):
        raise ConfigError(f"message: expected a string, got {describe(message)}")
    if "\0" in message:
        raise ConfigError(f"message: expected text without NUL characters (netCDF drops them), got {describe(message)}")
    if not isinstance(metadata, Mapping):
        raise ConfigError(f"metadata: expected a mapping (dict) of run metadata, got {describe(metadata)}")
    try:
        metadata_json = json.dumps(dict(metadata), default=str)
    except (TypeError, ValueError) as exc:  # a key that is not a str, int, float, bool or None; a cycle
        raise ConfigError(f"metadata: expected a mapping JSON can store, got {describe(metadata)} ({exc})") from None
    attrs: dict[str, Any] = dict(_FIXED_ATTRS)
    attrs.update(status=status, message=message, metadata_json=metadata_json)
    for k, v in metadata.items():
        if isinstance(v, (str, int, float)) and not isinstance(v, bool):
            attrs[f"run_{k}"] = v
    return attrs


def variable_attributes(var) -> dict[str, str]:
    """``units``, ``long_name`` and (when there is one) ``frame`` of a schema row."""
    attrs = {"units": var.unit, "long_name": var.description}
    if var.frame:
        attrs["frame"] = var.frame
    return attrs


def _remove_unfinished(file, ds) -> None:
    """Close the dataset ``ds`` and remove the hidden temporary file of ``file`` (an
    AtomicFile; either may be None); the target is left as it was. :meth:`ResultWriter.abort`,
    and the finalizer (``weakref.finalize``, which also runs at interpreter exit) of a
    writer dropped after its first piece without close or abort."""
    try:
        if ds is not None and ds.isopen():
            ds.close()
    except Exception:  # already broken: the file is removed anyway
        pass
    if file is not None:
        file.discard()


def _label(path: Path) -> str:
    return f"results file {str(path)!r}"


def _compression_level(compress: bool | int) -> int:
    if isinstance(compress, bool):
        return 4 if compress else 0
    if isinstance(compress, (int, np.integer)) and not isinstance(compress, NOT_NUMBERS) and 0 <= int(compress) <= 9:
        return int(compress)
    raise ResultFileError(f"compress: expected False, True or a zlib level 0-9, got {describe(compress)}")


class ResultWriter:
    """Write one run to a netCDF-4 results file, piece by piece (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The results file. Its folder must exist; an existing file is replaced only when
        :meth:`close` succeeds.
    compress : bool or int
        ``False`` (default): no compression; ``True``: zlib level 4 with the byte shuffle
        filter (lossless); an int 0-9: that zlib level.
    expected_samples : int, optional
        The run's number of samples if known; it sets the chunk length along ``time``
        (at most :data:`MAX_CHUNK_SAMPLES`). Unknown: the first piece's length, between
        :data:`MIN_CHUNK_SAMPLES` and :data:`MAX_CHUNK_SAMPLES`.

    Examples
    --------
    >>> with ResultWriter("run.nc") as w:              # doctest: +SKIP
    ...     for piece in pieces:                        # consecutive SimulationResult pieces
    ...         w.append(piece)

    Leaving the ``with`` block normally closes the file (renames it into place); an
    exception aborts it (no file, the old one unchanged). Memory: one piece at a time,
    plus the netCDF library's chunk cache (two chunks per variable).
    """

    def __init__(self, path: str | Path, *, compress: bool | int = False,
                 expected_samples: int | None = None) -> None:
        from .files import as_path

        self.path = as_path("results file", path)
        folder = self.path.parent if str(self.path.parent) else Path(".")
        if not folder.is_dir():
            raise ResultFileError(f"{_label(self.path)}: folder {describe(str(folder))} does not exist")
        if self.path.is_dir():
            raise ResultFileError(f"{_label(self.path)}: is a directory, expected a file name")
        self._level = _compression_level(compress)
        if expected_samples is not None and (isinstance(expected_samples, NOT_NUMBERS)
                                             or not isinstance(expected_samples, (int, np.integer))
                                             or expected_samples < 0):
            raise ResultFileError(f"expected_samples: expected a non-negative integer, got {describe(expected_samples)}")
        self._expected = None if expected_samples is None else int(expected_samples)
        self._chunk = 0  # set when the first piece arrives
        self.n = 0  # samples written
        self.pieces = 0
        self._file = None  # AtomicFile
        self._ds = None  # netCDF4.Dataset
        self._finalizer: weakref.finalize | None = None  # removes the temporary file of a dropped writer
        self._names: tuple[str, ...] | None = None
        self._t_last: float | None = None
        self._status, self._message, self._metadata = "completed", "", {}

    # -- the file ---------------------------------------------------------------------
    def _open(self, first) -> None:
        """Create the temporary file and define every dimension and variable from the
        first piece (its thrusters fix the ``thruster`` dimension)."""
        import netCDF4

        from .atomic import AtomicFile, deferred_signals

        names = tuple(str(x) for x in first.thrusters["names"])
        if self._expected is not None:
            self._chunk = min(max(self._expected, 1), MAX_CHUNK_SAMPLES)
        else:
            self._chunk = min(max(len(first.t), MIN_CHUNK_SAMPLES), MAX_CHUNK_SAMPLES)
        with deferred_signals():  # a signal as AtomicFile returns: raised once self._file holds it (abort)
            self._file = AtomicFile(self.path)
        ds = self._ds = netCDF4.Dataset(str(self._file.tmp), "w", format="NETCDF4")
        self._finalizer = weakref.finalize(self, _remove_unfinished, self._file, ds)  # holds no reference to self
        ds.set_auto_maskandscale(False)
        ds.createDimension("time", None)
        for d, size in DIM_SIZES.items():
            ds.createDimension(d, size)
        if names:
            ds.createDimension("thruster", len(names))
        comp = dict(compression="zlib", complevel=self._level, shuffle=True) if self._level else {}

        def make(name, var, dims, chunk_lead):
            shape = tuple(len(names) if d == "thruster" else DIM_SIZES[d] for d in var.dims)
            kw = dict(comp)
            if chunk_lead is not None:
                chunks = (chunk_lead,) + shape
                nbytes = 8 * int(np.prod(chunks))
                # a small cache per variable: written chunks leave memory (the default is 64 MiB each)
                kw.update(chunksizes=chunks, chunk_cache=max(2 * nbytes, 1 << 16))
            v = ds.createVariable(name, "f8", dims, fill_value=np.nan, **kw)
            v.setncatts(variable_attributes(var))
            return v

        for name, var in RESULT_VARIABLES.items():
            if "thruster" in var.dims and not names:
                continue  # ideal actuation: no thruster dimension
            make(name, var, ("time",) + var.dims, self._chunk)
        if names:
            for name, var in RUN_VARIABLES.items():
                make(name, var, var.dims, None)[:] = np.asarray(first.thrusters[name], dtype=float)
        tv = ds.createVariable("time", "f8", ("time",), fill_value=np.nan, chunksizes=(self._chunk,),
                               chunk_cache=max(16 * self._chunk, 1 << 16), **comp)
        tv.setncatts({"units": "s", "long_name": "simulation time"})
        ds.createVariable("axis", str, ("axis",))[:] = np.array(["x", "y", "z"], dtype=object)
        for d in ("row", "col"):
            ds.createVariable(d, "i8", (d,))[:] = np.arange(3, dtype=np.int64)
        if names:
            th = ds.createVariable("thruster", str, ("thruster",))
            th.setncattr("long_name", "thruster name")
            th[:] = np.array(names, dtype=object)
        self._names = names

    def append(self, piece) -> None:
        """Write the samples of ``piece`` (a :class:`~auvtrack.sim.SimulationResult`) after
        those already written. Its thrusters must be the first piece's and its first time
        after the previous piece's last; its status, message and metadata replace the
        previous piece's (the last piece's are written at :meth:`close`)."""
        from ..sim.result import SimulationResult
        from .atomic import deferred_signals

        if self.closed:
            raise ResultFileError(f"{_label(self.path)}: the writer is closed")
        if not isinstance(piece, SimulationResult):  # nothing written yet: the writer stays usable
            raise ArgumentTypeError(f"ResultWriter.append: piece: expected a SimulationResult, got {describe(piece)}")
        t = np.asarray(piece.t, dtype=float)
        k = len(t)
        names = tuple(str(x) for x in piece.thrusters["names"])
        if self._names is not None and names != self._names:
            self.abort()
            raise ResultFileError(f"{_label(self.path)}: piece {self.pieces}: expected the thrusters {self._names} "
                                  f"of the first piece, got {names}")
        if k and self._t_last is not None and not t[0] > self._t_last:
            self.abort()
            raise ResultFileError(f"{_label(self.path)}: piece {self.pieces}: expected its first time after the "
                                  f"previous piece's last, t = {self._t_last:.9g} s, got t = {t[0]:.9g} s")
        try:
            with deferred_signals():  # a piece is written whole; a signal is delivered after it
                if self._ds is None:
                    self._open(piece)
                ds, n0 = self._ds, self.n
                if k:
                    ds["time"][n0:n0 + k] = t
                    for name, var in RESULT_VARIABLES.items():
                        if name in ds.variables:
                            ds[name][n0:n0 + k] = np.asarray(piece.arrays[name], dtype=float)
        except BaseException as exc:
            self.abort()
            if isinstance(exc, (KeyboardInterrupt, SystemExit)) or not isinstance(exc, Exception):
                raise
            if isinstance(exc, ResultFileError):
                raise
            raise ResultFileError(f"{_label(self.path)}: could not be written: {exc}") from exc
        self.n += k
        self.pieces += 1
        if k:
            self._t_last = float(t[-1])
        self._status, self._message, self._metadata = piece.status, piece.message, dict(piece.metadata)

    def close(self, *, status: str | None = None, message: str | None = None,
              metadata: Mapping[str, Any] | None = None) -> Path:
        """Write the global attributes (from the last piece, or as given), close the file
        and rename it over the target; returns the path. SIGINT / SIGTERM are deferred
        over this; a signal meanwhile leaves the target unchanged (see
        :meth:`~auvtrack.io.atomic.AtomicFile.commit`)."""
        if self._ds is None:
            self.abort()
            raise ResultFileError(f"{_label(self.path)}: nothing to write (no piece was appended)")
        ds = self._ds
        try:
            if self.n == 0:  # every reader refuses such a file (read_result: "has no samples")
                raise ResultFileError(f"{_label(self.path)}: has no samples; a results file holds at least one")
            attrs = global_attributes(self._status if status is None else status,
                                      self._message if message is None else message,
                                      self._metadata if metadata is None else metadata)
        except BaseException as exc:
            self.abort(ds)  # the hidden temporary file goes on every error
            if isinstance(exc, AuvtrackError) or not isinstance(exc, Exception):
                raise
            raise ResultFileError(f"{_label(self.path)}: could not be written: {exc}") from exc
        attrs.pop("run_scenario_toml", None)  # already in metadata_json: store the text once

        def finish():
            ds.setncatts(attrs)
            ds.close()

        try:
            self._ds = None
            path = self._file.commit(finish)
            self._finalizer.detach()
            return path
        except Exception as exc:
            self.abort(ds)
            raise ResultFileError(f"{_label(self.path)}: could not be written: {exc}") from exc
        except BaseException:
            self.abort(ds)
            raise

    def abort(self, ds=None) -> None:
        """Close and remove the temporary file; the target is left as it was."""
        ds = ds if ds is not None else self._ds
        self._ds = None
        _remove_unfinished(self._file, ds)
        if self._finalizer is not None:
            self._finalizer.detach()

    def __enter__(self) -> "ResultWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            if not self.closed:
                self.close()
        else:
            self.abort()

    @property
    def closed(self) -> bool:
        """True after :meth:`close` or :meth:`abort`."""
        return self._ds is None and self._file is not None


def write_pieces(pieces: Iterable, path: str | Path, *, compress: bool | int = False,
                 expected_samples: int | None = None, observe: Callable[[Any], None] | None = None,
                 metadata: Callable[[], Mapping[str, Any]] | None = None) -> Path:
    """Write an iterable of consecutive pieces of one run to ``path`` (:class:`ResultWriter`);
    returns the path. ``observe(piece)`` is called for each piece after it is written
    (e.g. :meth:`~auvtrack.sim.result.SummaryAccumulator.add`); ``metadata()``, called at
    the close, gives the metadata to write (default: the last piece's).

    Without ``expected_samples`` the second piece is asked for before the first is
    written (two pieces in memory at most): a run of one piece (a whole result) is then
    written as exactly one chunk."""
    as_callback("write_pieces: observe", observe, "observe(piece)")
    as_callback("write_pieces: metadata", metadata, "metadata(piece)")
    from ..sim.result import SimulationResult

    if isinstance(pieces, (SimulationResult, Mapping)) or not is_iterable(pieces):  # the class dict, a 0-d array
        raise ArgumentTypeError(f"write_pieces: pieces: expected an iterable of SimulationResult pieces (one "
                                f"result: [result]), got {describe(pieces)}")
    it = iter(pieces)
    end = object()  # not None: a None among the pieces had ended the file early, as 'completed'
    count = 0

    def following():
        nonlocal count
        piece = next(it, end)
        if piece is not end and not isinstance(piece, SimulationResult):
            raise ArgumentTypeError(f"write_pieces: pieces[{count}]: expected a SimulationResult piece, got "
                                    f"{describe(piece)}")
        count += piece is not end
        return piece

    with ResultWriter(path, compress=compress, expected_samples=expected_samples) as w:
        head = [following()]
        if head[0] is end:
            raise ResultFileError(f"{_label(w.path)}: nothing to write (no piece)")
        if expected_samples is None:
            head.append(following())
            if head[-1] is end:  # one piece: its length is the run's
                head.pop()
                w._expected = len(head[0].t)
        while True:
            piece = head.pop(0) if head else following()
            if piece is end:
                break
            w.append(piece)
            if observe is not None:
                observe(piece)
            piece = None  # only the piece being computed or written stays alive
        w.close(metadata=None if metadata is None else metadata())
    return w.path
