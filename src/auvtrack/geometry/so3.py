"""The rotation group SO(3).

Conventions (stated once, used everywhere in auvtrack):

* A rotation is a 3x3 proper orthogonal matrix ``R_ab`` mapping coordinates in frame
  ``b`` to frame ``a``: ``p_a = R_ab @ p_b``. The vehicle attitude is ``R_nb`` (body FRD
  to world NED), the paper's ``R``.
* ``hat(w) @ z == np.cross(w, z)`` (the paper's ``w^x``); ``vee`` is its inverse.
* ``exp_so3(w) = expm(hat(w))``: rotation by ``|w|`` rad about ``w/|w|``.
* ``log_so3`` returns the rotation vector with angle in ``[0, pi]``.
* Quaternions are scalar-first ``(w, x, y, z)``, unit norm, ``w >= 0`` on output.
* Euler angles are ZYX (yaw-pitch-roll, Fossen's Theta): ``R = Rz(yaw) Ry(pitch)
  Rx(roll)``, passed and returned in the order ``(roll, pitch, yaw)``, radians.
  Degrees appear only at the edges (scenario files, CLI, figures).

All functions accept a leading batch shape: vectors ``(..., 3)``, matrices
``(..., 3, 3)``. Exp, log and dexp^-1 use Taylor expansions near the singular angles so
that they stay accurate to rounding near 0 and near pi.

Inputs must be real numbers: strings, booleans, complex numbers and objects raise
ConfigError, wrong shapes DimensionError, each naming the argument. The conversions
(Euler angles, quaternions, ``project_so3``, ``rot_x/y/z``) also reject NaN/inf
(ParameterError); the maps the integrators call every step (``hat``, ``exp_so3``,
``dexp_inv_so3``, ``log_so3``) let NaN through so that a diverging state reaches the
simulator's divergence check; ``exp_so3`` of a finite angle whose norm overflows (1.5e308 on
every axis) is NaN for the same reason (it had raised a bare "math domain error").
"""

from __future__ import annotations

import math
from collections import UserString

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import ConfigError, DimensionError, ParameterError, describe
from ..conventions import NOT_NUMBERS

__all__ = [
    "cross",
    "hat",
    "vee",
    "exp_so3",
    "log_so3",
    "dexp_inv_so3",
    "project_so3",
    "random_rotations",
    "is_rotation",
    "rotation_angle",
    "quat_wxyz_to_matrix",
    "matrix_to_quat_wxyz",
    "euler_zyx_to_matrix",
    "matrix_to_euler_zyx",
    "rot_x",
    "rot_y",
    "rot_z",
]

_SMALL_ANGLE_SQ = 1e-6  # below this theta^2 the Taylor series (error < theta^6/5040) is used


def _real(x: ArrayLike, name: str, what: str) -> NDArray[np.float64]:
    """``x`` as a float array, only from real numbers (numpy would also turn ``"1"``,
    ``True`` and ``1+0j`` into floats). The float64 ndarray of the integrators' hot loop
    passes through at the cost of two attribute reads; everything else is converted.
    Raises ConfigError naming ``name`` for strings, booleans, complex, objects, ragged
    nesting (validation.real_array cannot be used: validation imports geometry)."""
    if type(x) is np.ndarray and x.dtype == np.float64:
        return x
    if type(x) is float:
        return np.array(x)
    if isinstance(x, (bool, np.bool_)) or _is_text(x) or x is None or _has_bool(x):
        raise ConfigError(f"{name}: expected {what} (real numbers), got {describe(x)}")
    if isinstance(x, np.ma.MaskedArray) and np.ma.getmaskarray(x).any():  # asarray uses the hidden values
        raise ConfigError(f"{name}: expected {what} (real numbers), got a masked array with masked entries")
    if _too_long(x):
        raise ConfigError(f"{name}: expected {what} (real numbers), got a sequence of more than {MAX_LAZY_ITEMS} items")
    try:
        a = np.asarray(x)
    except (ValueError, MemoryError, OverflowError):  # ragged nesting; a lazy sequence too large to hold
        raise ConfigError(f"{name}: expected {what} (real numbers), got {describe(x)}") from None
    if a.dtype.kind not in "iuf":
        raise ConfigError(f"{name}: expected {what} (real numbers), got {describe(x)}")
    return np.asarray(a, dtype=float)


#: most items of a lazy sequence (a ``range``, a user's Sequence: anything sized that is not a
#: list, tuple or array) converted to an array: ``range(10**18)`` had raised a bare MemoryError,
#: and a Sequence of length 1e12 had run for ever
MAX_LAZY_ITEMS = 10_000_000


def _too_long(x: object) -> bool:
    """``x`` is a sized object other than a list, tuple or ndarray with more than
    :data:`MAX_LAZY_ITEMS` items (or a length that does not fit an index)."""
    if isinstance(x, (list, tuple, np.ndarray)) or not hasattr(type(x), "__len__"):
        return False
    try:
        return len(x) > MAX_LAZY_ITEMS
    except OverflowError:  # len(range(10**20))
        return True
    except Exception:  # noqa: BLE001 - no usable length: numpy decides
        return False


def _is_text(x: object) -> bool:
    """A str, bytes, bytearray, ``collections.UserString`` or memoryview of bytes: text, never
    numbers (numpy reads ``bytearray(b"abc")`` as 97, 98, 99, and ``float(UserString("1"))``
    is 1.0; fifteenth and sixteenth fuzz runs)."""
    return (isinstance(x, (str, bytes, bytearray, UserString))
            or (isinstance(x, memoryview) and x.format in ("B", "b", "c")))


def _has_bool(x: object) -> bool:
    """True if a (nested) list or tuple holds a bool: ``np.asarray([True, 0, 0])`` is int.

    Walked with a stack, not by recursion: a list nested 1200 deep had raised RecursionError
    here (numpy then refuses it: more than 64 dimensions). Every value is touched once."""
    stack, seen = [x], set()
    while stack:
        v = stack.pop()
        if isinstance(v, (bool, np.bool_)):
            return True
        if isinstance(v, (list, tuple)) and id(v) not in seen:  # a list holding itself: once
            seen.add(id(v))
            stack.extend(v)
    return False


def _finite(a: NDArray[np.float64], name: str, what: str) -> NDArray[np.float64]:
    """``a`` unchanged if every entry is finite, else ParameterError naming ``name``."""
    if not np.isfinite(a).all():
        raise ParameterError(f"{name}: expected {what} of finite numbers, got {describe(a.tolist())}")
    return a


def _as_vec(w: ArrayLike, name: str = "vector", *, finite: bool = False) -> NDArray[np.float64]:
    """Real vectors of shape (..., 3); with ``finite=True`` also no NaN/inf. The maps used
    inside the integrators (hat, exp, dexp^-1, log) keep ``finite=False``: a diverging
    state must reach the simulator's divergence check as NaN, not raise here."""
    w = _real(w, name, "shape (..., 3)")
    if w.shape[-1:] != (3,):
        raise DimensionError(f"{name}: expected shape (..., 3), got {w.shape}")
    return _finite(w, name, "shape (..., 3)") if finite else w


def _as_mat(R: ArrayLike, name: str = "matrix", *, finite: bool = False) -> NDArray[np.float64]:
    """Real matrices of shape (..., 3, 3); ``finite`` as in :func:`_as_vec`."""
    R = _real(R, name, "shape (..., 3, 3)")
    if R.shape[-2:] != (3, 3):
        raise DimensionError(f"{name}: expected shape (..., 3, 3), got {R.shape}")
    return _finite(R, name, "shape (..., 3, 3)") if finite else R


_F64 = np.dtype(np.float64)


def cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross product of 3-vectors, ``a x b``; broadcasts over leading axes.

    ``numpy.cross`` costs ~20 us on a single pair; this costs ~1 us, which matters in the
    plant and controller evaluated four times per integration step. Anything but float
    arrays (lists, strings) takes the checked path (ConfigError for non-real input).
    """
    # only float ndarrays themselves: an np.matrix (a subclass) through np.stack had given a wrong
    # result and corrupted the heap (fifteenth fuzz run)
    if type(a) is np.ndarray and type(b) is np.ndarray and a.dtype == _F64 and b.dtype == _F64:
        try:
            return _cross(a, b)
        except ValueError:  # not 3-vectors: the checked path names them
            pass
    a, b = _as_vec(a, "cross: a"), _as_vec(b, "cross: b")  # check, convert and retry
    try:
        return _cross(a, b)
    except ValueError:
        raise DimensionError(f"cross: a and b: shapes {a.shape} and {b.shape} do not broadcast") from None


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    if a.ndim == 1 and b.ndim == 1:
        a0, a1, a2 = a.tolist()  # Python floats: 3x faster than numpy scalars here (ValueError unless 3)
        b0, b1, b2 = b.tolist()
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    if a.shape[-1:] != (3,) or b.shape[-1:] != (3,):
        raise ValueError("not 3-vectors")  # (..., 4) arrays lost their last entry silently
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def hat(w: ArrayLike) -> NDArray[np.float64]:
    """Skew-symmetric matrix of ``w``: ``hat(w) @ z == cross(w, z)``. Shape (..., 3, 3)."""
    w = _as_vec(w, "hat argument")
    out = np.zeros(w.shape[:-1] + (3, 3))
    out[..., 0, 1] = -w[..., 2]
    out[..., 0, 2] = w[..., 1]
    out[..., 1, 0] = w[..., 2]
    out[..., 1, 2] = -w[..., 0]
    out[..., 2, 0] = -w[..., 1]
    out[..., 2, 1] = w[..., 0]
    return out


def vee(W: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`hat` (of the skew part of ``W``). Shape (..., 3)."""
    W = _as_mat(W, "vee argument")
    return 0.5 * np.stack(
        [W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]],
        axis=-1,
    )


def _rodrigues_coefficients(theta_sq: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """A = sin(t)/t and B = (1 - cos t)/t^2, exact to rounding for all t."""
    small = theta_sq < _SMALL_ANGLE_SQ
    theta = np.sqrt(np.where(small, 1.0, theta_sq))
    A = np.where(small, 1.0 - theta_sq / 6.0 + theta_sq**2 / 120.0, np.sin(theta) / theta)
    B = np.where(
        small,
        0.5 - theta_sq / 24.0 + theta_sq**2 / 720.0,
        # 2 sin^2(t/2)/t^2 avoids the cancellation in 1 - cos(t)
        2.0 * np.sin(0.5 * theta) ** 2 / np.where(small, 1.0, theta_sq),
    )
    return A, B


def _exp_so3_single(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """Fast path of :func:`exp_so3` for one vector (the integrator's hot loop)."""
    x, y, z = float(w[0]), float(w[1]), float(w[2])
    t2 = x * x + y * y + z * z
    if t2 < _SMALL_ANGLE_SQ:
        A = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
        B = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    else:
        if t2 == math.inf:
            if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):  # |w| >= 1.3e154: t^2 overflows
                return _exp_so3_unit_axis(x, y, z)
            # a diverging state: NaN, which the loop's divergence check reports
            return np.full((3, 3), math.nan)  # (sin of an overflowing angle had raised "math domain error")
        t = math.sqrt(t2)
        A = math.sin(t) / t
        B = 2.0 * math.sin(0.5 * t) ** 2 / t2
    xx, yy, zz, xy, xz, yz = x * x, y * y, z * z, x * y, x * z, y * z
    return np.array(
        [
            [1.0 - B * (yy + zz), B * xy - A * z, B * xz + A * y],
            [B * xy + A * z, 1.0 - B * (xx + zz), B * yz - A * x],
            [B * xz - A * y, B * yz + A * x, 1.0 - B * (xx + yy)],
        ]
    )


def _exp_so3_unit_axis(x: float, y: float, z: float) -> NDArray[np.float64]:
    """Rodrigues' formula ``I + sin(t) K + (1 - cos t) K^2`` with the unit axis ``K = hat(w / t)``,
    for a finite ``w`` whose ``t^2`` overflows (``exp_so3([1e155, 0, 0])`` had been all NaN)."""
    t = math.hypot(x, y, z)  # no overflow of t^2; t itself overflows only beyond 1.8e308
    if t == math.inf:  # a diverging state: NaN for the divergence check, as for non-finite vectors
        return np.full((3, 3), math.nan)
    K = hat(np.array([x / t, y / t, z / t]))
    return np.eye(3) + math.sin(t) * K + 2.0 * math.sin(0.5 * t) ** 2 * (K @ K)


def exp_so3(w: ArrayLike) -> NDArray[np.float64]:
    """Exponential map so(3) -> SO(3) (Rodrigues' formula). Shape (..., 3) -> (..., 3, 3)."""
    w = _as_vec(w, "rotation vector")
    if w.ndim == 1:
        return _exp_so3_single(w)
    with np.errstate(over="ignore", invalid="ignore"):  # huge angles: replaced below
        theta_sq = np.einsum("...i,...i->...", w, w)
        A, B = _rodrigues_coefficients(theta_sq)
        W = hat(w)
        R = np.eye(3) + A[..., None, None] * W + B[..., None, None] * (W @ W)
    huge = np.isinf(theta_sq) & np.all(np.isfinite(w), axis=-1)
    if np.any(huge):
        R[huge] = [_exp_so3_unit_axis(*map(float, v)) for v in w[huge]]
    return R


def _matrix_to_quat_unnormalised(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Shepperd's method: the largest of the four candidate pivots keeps it well conditioned."""
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = m00 + m11 + m22
    # candidates for 4 w^2, 4 x^2, 4 y^2, 4 z^2
    piv = np.stack([1 + tr, 1 + 2 * m00 - tr, 1 + 2 * m11 - tr, 1 + 2 * m22 - tr], axis=-1)
    k = np.argmax(piv, axis=-1)
    s21, s02, s10 = R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]
    a21, a02, a10 = R[..., 2, 1] + R[..., 1, 2], R[..., 0, 2] + R[..., 2, 0], R[..., 1, 0] + R[..., 0, 1]
    q = np.empty(R.shape[:-2] + (4,))
    cand = [
        np.stack([piv[..., 0], s21, s02, s10], axis=-1),
        np.stack([s21, piv[..., 1], a10, a02], axis=-1),
        np.stack([s02, a10, piv[..., 2], a21], axis=-1),
        np.stack([s10, a02, a21, piv[..., 3]], axis=-1),
    ]
    for i in range(4):
        sel = k == i
        q[sel] = cand[i][sel]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def log_so3(R: ArrayLike) -> NDArray[np.float64]:
    """Logarithm SO(3) -> so(3) as a rotation vector with angle in [0, pi].

    Computed through the unit quaternion (Shepperd), so it stays accurate near 0 and
    near pi, where ``arccos((tr R - 1)/2)`` loses all precision. At exactly pi the sign
    of the axis is arbitrary (both rotation vectors give the same rotation).
    """
    R = _as_mat(R, "rotation matrix")
    q = _matrix_to_quat_unnormalised(R)
    w, v = q[..., 0], q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    theta = 2.0 * np.arctan2(s, w)
    small = s < 1e-8
    # theta / s, with its series 2/w (1 + s^2/(3 w^2)...) near s = 0 (w ~ 1 there)
    factor = np.where(small, 2.0 / np.where(small, w, 1.0) * (1.0 - s**2 / 3.0), theta / np.where(small, 1.0, s))
    return factor[..., None] * v


def rotation_angle(R: ArrayLike) -> NDArray[np.float64]:
    """Angle of rotation in [0, pi] rad, accurate near 0 and pi. Shape (..., 3, 3) -> (...)."""
    return np.linalg.norm(log_so3(R), axis=-1)


def dexp_inv_so3(u: ArrayLike, w: ArrayLike) -> NDArray[np.float64]:
    """Inverse of the right-trivialised differential of exp at ``u``, applied to ``w``.

    If ``R(t) = exp(u(t))`` then ``R' R^T = hat(dexp_u(u'))``; this returns
    ``dexp_u^{-1}(w) = w - u x w / 2 + c(|u|) u x (u x w)`` with
    ``c(t) = (1 - (t/2) cot(t/2)) / t^2`` (series ``1/12 + t^2/720 + t^4/30240`` near 0).
    For body (left-trivialised) velocities use ``dexp_inv_so3(-u, w)``.
    """
    u = _as_vec(u, "u")
    w = _as_vec(w, "w")
    if u.ndim == 1 and w.ndim == 1:
        u0, u1, u2 = u.tolist()
        t2s = u0 * u0 + u1 * u1 + u2 * u2  # Python floats: an overflow is inf, without a numpy warning
        if t2s == math.inf:  # a diverging state: NaN, which the loop's divergence check reports
            return np.full(3, math.nan)
        if t2s < 1e-4:
            cs = 1.0 / 12.0 + t2s / 720.0 + t2s * t2s / 30240.0
        else:
            hs = 0.5 * math.sqrt(t2s)
            cs = (1.0 - hs / math.tan(hs)) / t2s
        uxw = cross(u, w)
        return w - 0.5 * uxw + cs * cross(u, uxw)
    t2 = np.einsum("...i,...i->...", u, u)
    small = t2 < 1e-4
    t = np.sqrt(np.where(small, 1.0, t2))
    half = 0.5 * t
    c = np.where(
        small,
        1.0 / 12.0 + t2 / 720.0 + t2**2 / 30240.0,
        (1.0 - half * np.cos(half) / np.sin(half)) / np.where(small, 1.0, t2),
    )
    uxw = cross(u, w)
    return w - 0.5 * uxw + c[..., None] * cross(u, uxw)


def project_so3(A: ArrayLike) -> NDArray[np.float64]:
    """Closest rotation to ``A`` in the Frobenius norm (SVD; det fixed to +1)."""
    A = _as_mat(A, "matrix to project", finite=True)
    U, _, Vt = np.linalg.svd(A)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    D = np.zeros(A.shape[:-2] + (3, 3))
    D[..., 0, 0] = 1.0
    D[..., 1, 1] = 1.0
    D[..., 2, 2] = d
    return U @ D @ Vt


def is_rotation(R: ArrayLike, atol: float = 1e-9) -> bool:
    """True when every matrix in ``R`` is orthogonal with determinant +1 to ``atol``.

    ``R`` of any shape: anything that is not real (..., 3, 3) finite numbers is no
    rotation (False). ``atol`` must be a finite non-negative real number:
    ConfigError (not a number) or ParameterError (NaN, inf, negative: the answer would be
    always False or always True) naming ``is_rotation: atol``."""
    if type(atol) is not float or not 0.0 <= atol < math.inf:  # a float in range is the fast path
        _check_atol(atol)
    try:
        R = _real(R, "R", "a 3x3 matrix")
    except ConfigError:
        return False
    if R.shape[-2:] != (3, 3) or not np.all(np.isfinite(R)):
        return False
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max()
    return bool(err <= atol and np.all(np.abs(np.linalg.det(R) - 1.0) <= atol))


def _check_atol(atol: object) -> None:
    """Refuse a tolerance of :func:`is_rotation` that is not a finite non-negative number."""
    what = "a finite non-negative number"
    if isinstance(atol, NOT_NUMBERS) or not isinstance(atol, (int, float, np.integer, np.floating)):
        raise ConfigError(f"is_rotation: atol: expected {what}, got {describe(atol)}")
    try:
        ok = 0.0 <= float(atol) < math.inf  # NaN fails both comparisons
    except OverflowError:  # an int beyond the float range
        ok = False
    if not ok:
        raise ParameterError(f"is_rotation: atol: expected {what}, got {describe(atol)}")


def random_rotations(n: int, rng: np.random.Generator) -> NDArray[np.float64]:
    """``n`` rotations drawn from the Haar (uniform) measure on SO(3). Shape (n, 3, 3).

    ``rng`` is an explicit ``numpy.random.Generator``; no global random state is used.
    """
    from scipy.spatial.transform import Rotation

    if isinstance(n, NOT_NUMBERS) or not isinstance(n, (int, np.integer)) or not 0 <= n <= 10**7:
        raise ConfigError(f"n: expected an integer in [0, 1e7], got {describe(n)}")
    if not isinstance(rng, np.random.Generator):
        raise ConfigError(f"rng: expected a numpy.random.Generator (numpy.random.default_rng(seed)), "
                          f"got {describe(rng)}")
    # Shoemake's method: a Gaussian 4-vector normalised is uniform on S^3, hence Haar on SO(3).
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return Rotation.from_quat(q, scalar_first=True).as_matrix().reshape(n, 3, 3)


def quat_wxyz_to_matrix(q: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) to rotation matrix. Rejects a zero or non-finite q."""
    from scipy.spatial.transform import Rotation

    q = _real(q, "quaternion", "shape (..., 4) as (w, x, y, z)")
    if q.shape[-1:] != (4,):
        raise DimensionError(f"quaternion: expected shape (..., 4) as (w, x, y, z), got {q.shape}")
    n = np.linalg.norm(q, axis=-1)
    if not np.all(np.isfinite(q)) or np.any(n < 1e-12):
        raise DimensionError(f"quaternion: expected a finite non-zero (w, x, y, z), got {describe(q.tolist())}")
    flat = Rotation.from_quat(q.reshape(-1, 4), scalar_first=True).as_matrix()
    return flat.reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat_wxyz(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix to unit quaternion (w, x, y, z) with w >= 0."""
    R = _as_mat(R, "rotation matrix")
    return _matrix_to_quat_unnormalised(R)


def euler_zyx_to_matrix(rpy: ArrayLike) -> NDArray[np.float64]:
    """ZYX Euler angles ``(roll, pitch, yaw)`` in rad to ``R = Rz(yaw) Ry(pitch) Rx(roll)``.

    Shapes: ``(..., 3)`` to ``(..., 3, 3)``. The entries in closed form (Fossen 2011,
    eq. 2.18); tests hold it against ``scipy.spatial.transform.Rotation.from_euler("ZYX")``,
    which is not imported here because it costs ~0.2 s on the ``auvtrack run`` path.
    """
    rpy = _as_vec(rpy, "Euler angles (roll, pitch, yaw)", finite=True)
    cf, sf = np.cos(rpy[..., 0]), np.sin(rpy[..., 0])
    ct, st = np.cos(rpy[..., 1]), np.sin(rpy[..., 1])
    cp, sp = np.cos(rpy[..., 2]), np.sin(rpy[..., 2])
    R = np.empty(rpy.shape[:-1] + (3, 3))
    R[..., 0, 0] = cp * ct
    R[..., 0, 1] = cp * st * sf - sp * cf
    R[..., 0, 2] = cp * st * cf + sp * sf
    R[..., 1, 0] = sp * ct
    R[..., 1, 1] = sp * st * sf + cp * cf
    R[..., 1, 2] = sp * st * cf - cp * sf
    R[..., 2, 0] = -st
    R[..., 2, 1] = ct * sf
    R[..., 2, 2] = ct * cf
    return R


def matrix_to_euler_zyx(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix to ZYX Euler angles ``(roll, pitch, yaw)`` in rad.

    Pitch lies in [-pi/2, pi/2]; at pitch = +-pi/2 (gimbal lock) roll is set to 0.
    """
    from scipy.spatial.transform import Rotation
    import warnings

    R = _as_mat(R, "rotation matrix", finite=True)
    if not is_rotation(R, atol=1e-6):
        raise ParameterError(f"rotation matrix: expected rotation matrices (R^T R = I, det R = +1, to 1e-6), "
                             f"got {describe(R.tolist())}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # gimbal-lock notice; documented above
        ypr = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_euler("ZYX")
    return ypr[:, ::-1].reshape(R.shape[:-2] + (3,))


def _elementary(angle: ArrayLike, axis: int) -> NDArray[np.float64]:
    a = _finite(_real(angle, "angle", "an angle in rad"), "angle", "angles in rad")
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def rot_x(angle: ArrayLike) -> NDArray[np.float64]:
    """Rotation by ``angle`` rad about the x axis."""
    return _elementary(angle, 0)


def rot_y(angle: ArrayLike) -> NDArray[np.float64]:
    """Rotation by ``angle`` rad about the y axis."""
    return _elementary(angle, 1)


def rot_z(angle: ArrayLike) -> NDArray[np.float64]:
    """Rotation by ``angle`` rad about the z axis."""
    return _elementary(angle, 2)
