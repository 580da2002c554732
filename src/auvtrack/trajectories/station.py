"""Station keeping: a constant reference pose (eq. (3) with zero twist)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from ..validation import as_rotation, as_vector, set_field
from .base import MAX_COORDINATE, ReferenceSample, Trajectory, check_limit

__all__ = ["StationKeeping"]


@dataclass(frozen=True, eq=False)
class StationKeeping(Trajectory):
    """Hold a fixed pose: ``g_r(t) = g_r(0)``, ``zeta_r = 0``.

    Parameters
    ----------
    p_n : array_like, shape (3,)
        Position to hold, NED [m].
    R_nr : array_like, shape (3, 3), optional
        Attitude to hold, reference -> NED (default: identity, facing north, level).

    Examples
    --------
    >>> import numpy as np
    >>> from auvtrack.trajectories import StationKeeping
    >>> ref = StationKeeping(p_n=[1.0, 2.0, 5.0])
    >>> s = ref.sample(3.0)
    >>> s.p_n.tolist(), float(np.abs(s.nu_r0).max())
    ([1.0, 2.0, 5.0], 0.0)
    """

    kind: ClassVar[str] = "station_keeping"

    p_n: NDArray[np.float64]
    R_nr: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        set_field(self, "p_n", as_vector("p_n", self.p_n))
        check_limit("p_n", self.p_n, MAX_COORDINATE, "m")  # like every reference's positions
        set_field(self, "R_nr", as_rotation("R_nr", self.R_nr))

    def sample(self, t: float) -> ReferenceSample:
        z = np.zeros(3)
        # eq. (3) with zeta_r = 0: p_n' = 0, R_nr' = 0
        return ReferenceSample(self.p_n.copy(), self.R_nr.copy(), z, z.copy(), z.copy(), z.copy())

    def describe(self) -> str:
        return f"station keeping at {np.round(self.p_n, 3).tolist()} m"
