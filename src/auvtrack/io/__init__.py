"""Result files: netCDF-4 through the netCDF4 library (streamed piece by piece or whole),
written atomically.

The names are imported on first use (PEP 562): ``auvtrack.io.atomic`` (the signal ledger
the command line installs first) loads without numpy and netCDF4.
"""

_LAZY = {"read_result": "netcdf", "result_to_dataset": "netcdf", "save_result": "netcdf", "thin_indices": "netcdf",
         "ResultWriter": "writer", "write_pieces": "writer"}

__all__ = ["save_result", "read_result", "result_to_dataset", "thin_indices", "ResultWriter", "write_pieces"]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'auvtrack.io' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
