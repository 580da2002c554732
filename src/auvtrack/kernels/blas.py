"""BLAS ``dgemv`` as a ctypes function for the compiled allocation (no numba here).

:func:`auvtrack.kernels._loop.allocate_saturating` needs the matrix-vector products of the
active-set method bit for bit as numpy computes them: the saturated problem is
ill-conditioned along the null space of B, where a one-ulp difference in a product moves
the thrusts by ~1e-7 relative. numba's ``np.dot`` calls the same BLAS routine (scipy's
``cython_blas.dgemv``) but needs numba's reference counting, which costs more than the
products in that function (~170 ns per call, plus ~35 ns per product). The kernel calls
the routine itself through this function pointer instead, compiled without reference
counting (same routine, same arguments as numba's ``np.dot``: identical numbers, tested).

The tuple of :func:`gemv_args` ``(dgemv, dims, consts, trans)`` travels in the packed
thrusters (:func:`auvtrack.kernels.packing.pack_actuators`, entries 13-16).
"""

from __future__ import annotations

import ctypes

import numpy as np

_VP = ctypes.c_void_p
#: Fortran ``dgemv(trans, m, n, alpha, a, lda, x, incx, beta, y, incy)``, every argument by reference
DGEMV_PROTO = ctypes.CFUNCTYPE(None, _VP, _VP, _VP, _VP, _VP, _VP, _VP, _VP, _VP, _VP, _VP)
_DGEMV = None


def dgemv_function():
    """The BLAS ``dgemv`` numba's ``np.dot`` uses (``scipy.linalg.cython_blas``), as a
    ctypes function of :data:`DGEMV_PROTO`; looked up once per process."""
    global _DGEMV
    if _DGEMV is None:
        from scipy.linalg import cython_blas

        capsule = cython_blas.__pyx_capi__["dgemv"]
        api = ctypes.pythonapi
        api.PyCapsule_GetName.restype = ctypes.c_char_p
        api.PyCapsule_GetName.argtypes = [ctypes.py_object]
        api.PyCapsule_GetPointer.restype = ctypes.c_void_p
        api.PyCapsule_GetPointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
        address = api.PyCapsule_GetPointer(capsule, api.PyCapsule_GetName(capsule))
        _DGEMV = DGEMV_PROTO(address)
    return _DGEMV


def gemv_args(n: int) -> tuple:
    """``(dgemv, dims, consts, trans)`` for products with the ``(n, 6)`` and ``(n, n)``
    matrices of ``n`` thrusters (C order, so BLAS sees their transposes): ``dims`` int32
    ``[6, n, 1]`` (the rows of the transposed matrix for the two shapes, the increment),
    ``consts`` ``[1.0, 0.0]`` (alpha, beta), ``trans`` the byte ``'T'``."""
    return (dgemv_function(), np.array([6, n, 1], dtype=np.int32), np.array([1.0, 0.0]),
            np.array([ord("T")], dtype=np.uint8))
