"""Tracking errors, eq. (4) of the paper with the errata's reading of nu_r.

    x = R_r^T (b - b_r),   Q = R_r^T R,
    nu_r = nu_r0 + Omega_r x x               (always; never nu_r0 alone)
    v = nu - Q^T nu_r,     w = Omega - Q^T Omega_r
    x' = Q v,  Q' = Q hat(w)                 (4)
    nu_r' = nu_r0' + Omega_r' x x + Omega_r x (Q v)   (errata: depends on the state)
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..geometry import cross
from ..trajectories.base import ReferenceSample

__all__ = ["TrackingErrors", "tracking_errors"]


class TrackingErrors(NamedTuple):
    """Errors of eq. (4) and the feed-forward quantities the control law needs.

    Attributes
    ----------
    x : ndarray (3,)
        Position error in the reference frame [m].
    Q : ndarray (3, 3)
        Attitude error ``R_r^T R``.
    v : ndarray (3,)
        Translational velocity error (body frame) [m/s].
    w : ndarray (3,)
        Angular velocity error (body frame) [rad/s].
    nu_r : ndarray (3,)
        ``nu_r0 + Omega_r x x`` [m/s].
    dnu_r : ndarray (3,)
        Full time derivative of ``nu_r`` [m/s^2].
    """

    x: NDArray[np.float64]
    Q: NDArray[np.float64]
    v: NDArray[np.float64]
    w: NDArray[np.float64]
    nu_r: NDArray[np.float64]
    dnu_r: NDArray[np.float64]


def tracking_errors(
    p_n: NDArray, R_nb: NDArray, nu_b: NDArray, omega_b: NDArray, ref: ReferenceSample
) -> TrackingErrors:
    """Compute the errors of eq. (4) from the vehicle state and the reference sample.

    Parameters
    ----------
    p_n : array (3,), position in NED [m]
    R_nb : array (3, 3), attitude body -> NED
    nu_b, omega_b : arrays (3,), body velocities [m/s], [rad/s]
    ref : ReferenceSample (``trajectory.sample(t)``)

    Raises an :class:`~auvtrack.errors.AuvtrackError` naming the argument for a value that
    is not real numbers of these shapes (NaN passes: a diverging run is the loop's to detect).
    """
    from . import checks

    p_n, R_nb, nu_b, omega_b = checks.measurement("tracking_errors", (p_n, R_nb, nu_b, omega_b), "")
    return _tracking_errors(p_n, R_nb, nu_b, omega_b, checks.reference("tracking_errors", ref))


def _tracking_errors(p_n: NDArray, R_nb: NDArray, nu_b: NDArray, omega_b: NDArray,
                     ref: ReferenceSample) -> TrackingErrors:
    """:func:`tracking_errors` on arguments already checked (the loop's per-step path)."""
    R_r = ref.R_nr
    x = R_r.T @ (p_n - ref.p_n)  # (4): x = R_r^T (b - b_r)
    Q = R_r.T @ R_nb  # (4): Q = R_r^T R
    nu_r = ref.nu_r0 + cross(ref.omega_r, x)  # errata: nu_r = nu_r0 + Omega_r x x
    v = nu_b - Q.T @ nu_r  # (4)
    w = omega_b - Q.T @ ref.omega_r  # (4)
    dnu_r = ref.dnu_r0 + cross(ref.domega_r, x) + cross(ref.omega_r, Q @ v)  # errata, x' = Q v
    return TrackingErrors(x, Q, v, w, nu_r, dnu_r)
