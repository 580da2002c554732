"""Result files: netCDF-4 through the netCDF4 library (streamed piece by piece or whole),
written atomically.

The names are imported on first use (PEP 562): ``auvtrack.io.atomic`` (the signal ledger
the command line installs first) loads without numpy and netCDF4.
"""

from .._lazy import lazy_names

_LAZY = {"read_result": "netcdf", "result_to_dataset": "netcdf", "save_result": "netcdf", "thin_indices": "netcdf",
         "ResultWriter": "writer", "write_pieces": "writer"}

__all__ = ["save_result", "read_result", "result_to_dataset", "thin_indices", "ResultWriter", "write_pieces"]


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
