"""The vehicle state as a typed, validated tuple."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import DimensionError, ParameterError, describe
from ..geometry import is_rotation, project_so3
from ..validation import real_array

__all__ = ["VehicleState"]


class VehicleState(NamedTuple):
    """State on TSE(3): ``p_n`` [m] (NED), ``R_nb`` (body FRD -> NED), ``nu_b`` [m/s],
    ``omega_b`` [rad/s] (body frame), the paper's ``(b, R, nu, Omega)``.

    The class itself is a plain NamedTuple: ``VehicleState(p, R, nu, om)`` stores what it
    is given, unchecked and uncopied (the loop builds one per step from views of its state
    vector). Build states with :meth:`make`, which checks and copies; every entry point
    that takes a state (``simulate``, the compiled engines, the controllers' methods)
    checks it again and names the field it refuses."""

    p_n: NDArray[np.float64]
    R_nb: NDArray[np.float64]
    nu_b: NDArray[np.float64]
    omega_b: NDArray[np.float64]

    @classmethod
    def make(cls, p_n=(0.0, 0.0, 0.0), R_nb=None, nu_b=(0.0, 0.0, 0.0), omega_b=(0.0, 0.0, 0.0),
             *, name: str = "initial") -> "VehicleState":
        """Validated copy of the inputs (never aliases them). ``R_nb`` defaults to I; a
        matrix within 1e-6 of SO(3) is re-projected, anything further is an error."""
        out = []
        for field, val in (("p_n", p_n), ("nu_b", nu_b), ("omega_b", omega_b)):
            try:
                a = real_array(val)
            except TypeError:
                raise ParameterError(f"{name}.{field}: expected 3 real numbers, got {describe(val)}") from None
            if a.shape != (3,):
                raise DimensionError(f"{name}.{field}: expected 3 numbers, got shape {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ParameterError(f"{name}.{field}: expected finite numbers, got {a.tolist()}")
            out.append(a)
        try:
            R = np.eye(3) if R_nb is None else real_array(R_nb)
        except TypeError:
            raise ParameterError(f"{name}.R_nb: expected a 3x3 rotation matrix of real numbers, got "
                                 f"{describe(R_nb)}") from None
        if R.shape != (3, 3):
            raise DimensionError(f"{name}.R_nb: expected a 3x3 rotation matrix, got shape {R.shape}")
        if not is_rotation(R, atol=1e-6):
            raise ParameterError(f"{name}.R_nb: expected a rotation matrix (R^T R = I, det R = +1), got {R.tolist()}")
        return cls(out[0], project_so3(R), out[1], out[2])
