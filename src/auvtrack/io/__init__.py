"""Result files: netCDF-4 through the netCDF4 library (streamed piece by piece or whole),
written atomically."""

from .netcdf import read_result, result_to_dataset, save_result, thin_indices
from .writer import ResultWriter, write_pieces

__all__ = ["save_result", "read_result", "result_to_dataset", "thin_indices", "ResultWriter", "write_pieces"]
