"""The rigid-motion group SE(3), as pairs ``(R, p)`` or 4x4 homogeneous matrices.

A twist is given as two body-frame vectors, angular ``omega`` (rad/s) and linear ``v``
(m/s), never packed, so that no (v, omega) versus (omega, v) ordering can be confused.
Every argument must be real and finite (ConfigError / ParameterError naming it): these
maps are not called inside the integrators, so NaN need not pass through.
``exp_se3(omega, v)`` is the group element reached after unit time at constant body
twist from the identity: ``g' = g [[hat(omega), v], [0, 0]]`` (the paper's eq. (3)).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .so3 import _as_mat, _as_vec, _rodrigues_coefficients, exp_so3, hat, log_so3

__all__ = ["exp_se3", "log_se3", "se3_matrix", "se3_inverse"]


def _left_jacobian_coefficients(theta_sq: NDArray) -> tuple[NDArray, NDArray]:
    """B = (1 - cos t)/t^2 and C = (t - sin t)/t^3, with series near 0."""
    _, B = _rodrigues_coefficients(theta_sq)
    small = theta_sq < 1e-4
    t = np.sqrt(np.where(small, 1.0, theta_sq))
    C = np.where(
        small,
        1.0 / 6.0 - theta_sq / 120.0 + theta_sq**2 / 5040.0,
        (t - np.sin(t)) / (t * np.where(small, 1.0, theta_sq)),
    )
    return B, C


def exp_se3(omega: ArrayLike, v: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Exponential of the twist (omega, v). Returns ``(R, p)`` of shapes (..., 3, 3), (..., 3)."""
    omega = _as_vec(omega, "omega", finite=True)
    v = _as_vec(v, "v", finite=True)
    with np.errstate(over="ignore", invalid="ignore"):  # huge angles: replaced below
        theta_sq = np.einsum("...i,...i->...", omega, omega)
        B, C = _left_jacobian_coefficients(theta_sq)
        W = hat(omega)
        Vmat = np.eye(3) + B[..., None, None] * W + C[..., None, None] * (W @ W)
    huge = theta_sq > 1e200  # |omega| > 1e100: C's t^3 overflows from 5.6e102 (p had been v), t^2 from 1.3e154
    if omega.ndim == 1 and huge:
        Vmat = _left_jacobian_unit_axis(omega)
    elif np.any(huge):
        Vmat[huge] = [_left_jacobian_unit_axis(u) for u in omega[huge]]
    return exp_so3(omega), np.einsum("...ij,...j->...i", Vmat, v)


def _left_jacobian_unit_axis(omega: NDArray) -> NDArray:
    """``I + (1 - cos t)/t K + (1 - sin(t)/t) K^2`` with ``K = hat(omega / t)`` (no ``t^2``)."""
    t = math.hypot(*map(float, omega))
    if t == math.inf:  # the norm itself overflows: NaN, as exp_so3
        return np.full((3, 3), math.nan)
    K = hat(omega / t)
    return np.eye(3) + (2.0 * math.sin(0.5 * t) ** 2 / t) * K + (1.0 - math.sin(t) / t) * (K @ K)


def log_se3(R: ArrayLike, p: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Inverse of :func:`exp_se3` for rotation angles below pi. Returns ``(omega, v)``."""
    R = _as_mat(R, "R", finite=True)
    p = _as_vec(p, "p", finite=True)
    omega = log_so3(R)
    theta_sq = np.einsum("...i,...i->...", omega, omega)
    B, C = _left_jacobian_coefficients(theta_sq)
    W = hat(omega)
    Vmat = np.eye(3) + B[..., None, None] * W + C[..., None, None] * (W @ W)
    return omega, np.linalg.solve(Vmat, p[..., None])[..., 0]


def se3_matrix(R: ArrayLike, p: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous 4x4 matrix ``[[R, p], [0, 1]]`` (the paper's g)."""
    R = _as_mat(R, "R", finite=True)
    p = _as_vec(p, "p", finite=True)
    g = np.zeros(np.broadcast_shapes(R.shape[:-2], p.shape[:-1]) + (4, 4))
    g[..., :3, :3] = R
    g[..., :3, 3] = p
    g[..., 3, 3] = 1.0
    return g


def se3_inverse(R: ArrayLike, p: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Group inverse ``(R^T, -R^T p)``, new arrays (no output is a view of an input, as in
    every map here: ``R.T`` had been a writable view of the caller's ``R``)."""
    R = _as_mat(R, "R", finite=True)
    p = _as_vec(p, "p", finite=True)
    Rt = np.swapaxes(R, -1, -2).copy()
    return Rt, -np.einsum("...ij,...j->...i", Rt, p)
