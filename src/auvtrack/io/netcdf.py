"""netCDF-4 result files (the format ocean scientists already read).

Each array of :class:`~auvtrack.sim.SimulationResult` becomes a variable over ``time``
(and ``axis`` / ``row, col``) with ``units``, ``frame`` and ``long_name`` attributes; the
run's metadata (vehicle, controller, step sizes, the scenario text) are global attributes.
Writing and reading go through the netCDF4 library directly (:mod:`auvtrack.io.writer`,
:func:`read_result`); xarray is imported only by :func:`result_to_dataset`. Files are
written to a temporary file in the target folder and renamed into place, so an
interrupted write never leaves a half-written file under the target name.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

import numpy as np

from ..errors import ConfigError, InputFileError, ResultFileError, describe
from ..schema import MAX_SAMPLES, MAX_THRUSTERS, RESULT_VARIABLES, RUN_VARIABLES, sample_shape
from ..validation import is_iterable, take_items
from .files import as_path, check_input_file
from .writer import FORMAT, ResultWriter, global_attributes, variable_attributes
from ..conventions import NOT_NUMBERS

__all__ = ["result_to_dataset", "save_result", "read_result", "thin_indices"]

_FORMAT = FORMAT


def result_to_dataset(result):
    """An :class:`xarray.Dataset` with one variable per row of :data:`auvtrack.schema.RESULT_VARIABLES`
    (over ``time``) and of :data:`~auvtrack.schema.RUN_VARIABLES` (over ``thruster``; only with
    thrusters). ``result`` is a :class:`~auvtrack.sim.SimulationResult` (read by attribute).
    The same variables and attributes as the files :func:`save_result` writes."""
    from ..sim.result import SimulationResult

    if not isinstance(result, SimulationResult):
        raise ConfigError(f"result: expected a SimulationResult, got {describe(result)}")
    import xarray as xr

    names = tuple(result.thrusters["names"])
    data_vars = {}
    for name, var in RESULT_VARIABLES.items():
        if "thruster" in var.dims and not names:
            continue  # ideal actuation: no thruster dimension
        data_vars[name] = (("time",) + var.dims, np.asarray(getattr(result, name)), variable_attributes(var))
    if names:
        for name, var in RUN_VARIABLES.items():
            data_vars[name] = (var.dims, np.asarray(result.thrusters[name]), variable_attributes(var))
    coords = {"time": ("time", np.asarray(result.t), {"units": "s", "long_name": "simulation time"}),
              "axis": ["x", "y", "z"], "row": [0, 1, 2], "col": [0, 1, 2]}
    if names:
        coords["thruster"] = ("thruster", list(names), {"long_name": "thruster name"})
    return xr.Dataset(data_vars, coords=coords, attrs=global_attributes(result.status, result.message,
                                                                          result.metadata))


def _path(path) -> Path:
    """``path`` as a Path: a non-empty str or os.PathLike (not None, bytes or a number), a
    file name (not ending in ``/``: ``r.nc/`` had been the file ``r.nc``), in UTF-8."""
    return as_path("results file", path)  # also a PathLike giving bytes or an int


def save_result(result, path: str | Path, *, compress: bool | int = False) -> Path:
    """Write ``result`` to ``path`` (netCDF-4) atomically; returns the path.

    The streaming :class:`~auvtrack.io.writer.ResultWriter` with one piece. SIGINT /
    SIGTERM are deferred over the write and the rename (:mod:`auvtrack.io.atomic`): an
    interrupted write leaves the old file, if any, unchanged and no temporary file. The
    scenario text is stored once, inside ``metadata_json``. ``compress``: zlib (lossless),
    ``True`` or a level 0-9."""
    from ..sim.result import SimulationResult

    path = _path(path)
    ok = isinstance(result, SimulationResult)
    # the writer checks the folder and compress first (it creates no file until the first append)
    w = ResultWriter(path, compress=compress, expected_samples=len(result.t) if ok else None)
    if not ok:
        raise ResultFileError(f"results file {describe(str(path))}: result: expected a SimulationResult, got {describe(result)}")
    w.append(result)
    return w.close()


def thin_indices(n: int, max_points: int | None) -> tuple[int, bool]:
    """Decimation of ``n`` samples to at most ``max_points`` (about): every ``step``-th
    sample from the first, and the last one (``include_last``) when the step misses it.
    Returns ``(step, include_last)``; ``(1, False)`` keeps every sample."""
    from ..validation import as_int

    n = as_int("n", n, minimum=0)
    if max_points is not None and (isinstance(max_points, NOT_NUMBERS) or not isinstance(
            max_points, (int, np.integer)) or max_points < 1):
        raise ConfigError(f"max_points: expected a positive integer or None, got {describe(max_points)}")
    if max_points is None or n <= max_points:
        return 1, False
    step = -(-n // max_points)
    return step, (n - 1) % step != 0


def _read(v, n: int, step: int, last: bool) -> np.ndarray:
    chunks = v.chunking()
    if chunks != "contiguous":  # a cache of two chunks: the library's default (64 MiB per variable) would
        nbytes = v.dtype.itemsize * int(np.prod(chunks))  # keep a whole long run's variable in memory
        v.set_var_chunk_cache(size=max(2 * nbytes, 1 << 16), nelems=11, preemption=1.0)
    a = np.asarray(v[0:n:step]) if step > 1 else np.asarray(v[:])
    if last:
        a = np.concatenate([a, np.asarray(v[n - 1:n])])
    return a


def _check_shapes(ds, label: str, n: int) -> None:
    """Every result variable in ``ds`` has the schema's shape ``(n, *sample_shape)`` and a
    numeric type, and a file with thrusters has all of theirs (the thrusts, their limits):
    one file is complete or not for every command, whatever variables a command reads."""
    n_thr = ds.dimensions["thruster"].size if "thruster" in ds.dimensions else 0
    if n_thr > MAX_THRUSTERS:
        raise ResultFileError(f"{label}: declares {n_thr} thrusters, more than the {MAX_THRUSTERS} a results file holds")
    bad = []
    for name, var in RESULT_VARIABLES.items():
        if name not in ds.variables:
            if n_thr and "thruster" in var.dims:
                bad.append(f"{name} missing (the file has {n_thr} thrusters)")
            continue
        want = (n, *sample_shape(var, n_thr))
        v = ds[name]
        if tuple(v.dimensions[1:]) != tuple(var.dims):  # first: p_n over (time, xyz) had been read as (time, axis),
            bad.append(f"{name} over {v.dimensions} (expected {('time', *var.dims)})")  # a renamed thruster as 0 of them
        elif tuple(v.shape) != want or np.dtype(v.dtype).kind != "f":  # auvtrack writes float64 only
            bad.append(f"{name} {tuple(v.shape)} {v.dtype} (expected {want} floating-point numbers)")
    for name, var in RUN_VARIABLES.items():
        if n_thr and (name not in ds.variables or tuple(ds[name].shape) != (n_thr,)):
            got = (f"got {tuple(ds[name].shape)} over {ds[name].dimensions}" if name in ds.variables else "missing")
            bad.append(f"{name}: expected {n_thr} values, one per thruster ({got})")
    if bad:
        raise ResultFileError(f"{label}: not a complete auvtrack result: {'; '.join(bad)}")


def _thruster_names(var, label: str) -> tuple[str, ...]:
    """The ``thruster`` variable: one non-empty name (text) per thruster, over ``('thruster',)``
    (integers, NaN and a 2-D array had been read as names)."""
    if var.dimensions != ("thruster",) or var.dtype is not str:
        raise ResultFileError(f"{label}: variable 'thruster': expected one name (text) per thruster over "
                              f"('thruster',), got {getattr(var.dtype, '__name__', var.dtype)} over {var.dimensions}")
    names = tuple(var[:])
    if not all(isinstance(x, str) and x for x in names):
        raise ResultFileError(f"{label}: variable 'thruster': expected non-empty names, got {describe(list(names))}")
    return names


def read_result(path: str | Path, *, variables: Iterable[str] | None = None, max_points: int | None = None) -> dict:
    """Read a file written by :func:`save_result` or :class:`~auvtrack.io.writer.ResultWriter`
    (or by the xarray writer of earlier versions): the keyword arguments of
    :class:`~auvtrack.sim.SimulationResult` (``t``, ``arrays``, ``thrusters``, ``status``,
    ``message``, ``metadata``). Use :meth:`SimulationResult.load` for the object.

    ``variables``: read only these schema variables (the others are left out; the file is
    still checked to hold all of them); ``max_points``: read about that many samples,
    every k-th and the last (:func:`thin_indices`), as the figures draw them. Reading
    goes through netCDF4 directly, one variable at a time."""
    import json

    import netCDF4

    path = _path(path)
    label = f"results file {str(path)!r}"
    if variables is not None and not is_iterable(variables):  # a str, the class dict, a 0-d array
        raise ResultFileError(f"{label}: variables: expected a list of result variable names, got {describe(variables)}")
    thin_indices(0, max_points)  # checks max_points before the file is opened
    try:
        check_input_file(path, "results file")  # also the UTF-8 and length checks of the name
    except InputFileError as exc:
        raise ResultFileError(str(exc)) from None
    try:
        wanted = list(RESULT_VARIABLES) if variables is None else take_items(f"{label}: variables", variables)
    except ConfigError as exc:  # an endless iterator of names
        raise ResultFileError(str(exc)) from None
    if not all(isinstance(name, str) for name in wanted):
        raise ResultFileError(f"{label}: variables: expected names (strings), got {describe(wanted)}")
    wanted = list(dict.fromkeys(wanted))
    unknown = [name for name in wanted if name not in RESULT_VARIABLES]
    if unknown:
        raise ResultFileError(f"{label}: variables: {unknown} are not result variables; see auvtrack.schema.RESULT_VARIABLES")
    try:
        ds = netCDF4.Dataset(str(path), "r")
    except Exception as exc:  # netCDF4 raises OSError/ValueError variants
        raise ResultFileError(f"{label}: not a readable netCDF file ({exc})") from None
    try:
        ds.set_auto_maskandscale(False)
        attrs = {k: ds.getncattr(k) for k in ds.ncattrs()}
        fmt = attrs.get("auvtrack_format")
        if not (isinstance(fmt, str) and fmt == FORMAT):  # [1, 2] had leaked numpy's "truth value ... ambiguous"
            raise ResultFileError(f"{label}: expected auvtrack_format = {describe(FORMAT)}, got {describe(fmt)}")
        required = [name for name, var in RESULT_VARIABLES.items() if "thruster" not in var.dims]
        missing = [name for name in ("time", *required) if name not in ds.variables]
        if missing:
            raise ResultFileError(f"{label}: missing variable(s) {missing}; not a complete auvtrack result")
        if "status" not in attrs:
            raise ResultFileError(f"{label}: missing global attribute 'status'")
        if "metadata_json" not in attrs:
            raise ResultFileError(f"{label}: missing global attribute 'metadata_json'")
        try:
            metadata = json.loads(attrs["metadata_json"])
        except (TypeError, ValueError) as exc:
            raise ResultFileError(f"{label}: attribute metadata_json: expected a JSON object ({exc})") from None
        if not isinstance(metadata, dict):
            raise ResultFileError(f"{label}: attribute metadata_json: expected a JSON object, "
                                  f"got {type(metadata).__name__}")
        from ..sim.result import STATUSES, check_metadata

        try:  # what a result accepts: the same check as SimulationResult's (dt a number, vehicle text, ...)
            metadata = check_metadata("metadata_json", metadata)
        except ConfigError as exc:
            raise ResultFileError(f"{label}: attribute {exc}") from None
        if not isinstance(attrs["status"], str) or attrs["status"] not in STATUSES:
            raise ResultFileError(f"{label}: attribute status: expected one of {STATUSES}, got {describe(attrs['status'])}")
        n = ds["time"].shape[0] if ds["time"].ndim == 1 else -1
        bad = [name for name in RESULT_VARIABLES if name in ds.variables
               and (ds[name].ndim == 0 or ds[name].shape[0] != n or ds[name].dimensions[0] != "time")]
        if bad or n < 0:
            raise ResultFileError(f"{label}: variable(s) {bad}: expected {n} time samples to match 'time'")
        if n < 1:
            raise ResultFileError(f"{label}: has no samples; not a complete auvtrack result")
        if n > MAX_SAMPLES:  # 0.7 MB declaring 20 million samples had been read for minutes, to 10 GB
            raise ResultFileError(f"{label}: declares {n} time samples, more than the {MAX_SAMPLES} any run records")
        _check_shapes(ds, label, n)
        step, last = thin_indices(n, max_points)
        if np.dtype(ds["time"].dtype).kind != "f":
            raise ResultFileError(f"{label}: time: expected floating-point seconds, got {ds['time'].dtype}")
        t_all = np.asarray(ds["time"][:])  # all of it: a thinned check missed a NaN between samples
        if not (np.all(np.isfinite(t_all)) and np.all(np.diff(t_all) > 0)):
            raise ResultFileError(f"{label}: time: expected finite, strictly increasing sample times")
        t = t_all[0:n:step] if step > 1 else t_all
        if last:  # as _read: the thinned samples and the last one
            t = np.concatenate([t, t_all[n - 1:n]])
        arrays = {name: _read(ds[name], n, step, last) for name in wanted if name in ds.variables}
        thrusters = {}
        n_thr = len(ds.dimensions["thruster"]) if "thruster" in ds.dimensions else 0
        if n_thr and "thruster" not in ds.variables:  # readers had disagreed: some drew it, others refused
            raise ResultFileError(f"{label}: missing variable 'thruster' (the names of the {n_thr} thrusters its "
                                  f"thrusts are for); not a complete auvtrack result")
        if "thruster" in ds.variables:
            thrusters = {"names": _thruster_names(ds["thruster"], label)}
            for name in RUN_VARIABLES:
                if name in ds.variables:
                    var = ds[name]  # integers, strings and other shapes had been read, and the readers disagreed
                    if var.dimensions != ("thruster",) or np.dtype(var.dtype).kind != "f":
                        raise ResultFileError(f"{label}: variable {describe(name)}: expected floating-point newtons over "
                                              f"('thruster',), got {var.dtype} over {var.dimensions}")
                    thrusters[name] = np.asarray(var[:])
    except ResultFileError:
        raise
    except Exception as exc:
        raise ResultFileError(f"{label}: could not be read ({exc})") from None
    finally:
        ds.close()
    return dict(t=t, arrays=arrays, thrusters=thrusters, status=str(attrs["status"]),
                message=str(attrs.get("message", "")), metadata=metadata)
