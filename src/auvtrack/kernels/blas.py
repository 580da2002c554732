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
import functools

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
        address = _capsule_pointer(_cython_blas().__pyx_capi__["dgemv"])
        _DGEMV = DGEMV_PROTO(address)
    return _DGEMV


def _capsule_name(capsule) -> bytes:
    get_name = ctypes.PYFUNCTYPE(ctypes.c_char_p, ctypes.py_object)(("PyCapsule_GetName", ctypes.pythonapi))
    return get_name(capsule) or b""


def _capsule_pointer(capsule) -> int:
    """The pointer in a PyCapsule (own prototypes: ``ctypes.pythonapi``'s shared ones stay as they are)."""
    get_pointer = ctypes.PYFUNCTYPE(ctypes.c_void_p, ctypes.py_object, ctypes.c_char_p)(
        ("PyCapsule_GetPointer", ctypes.pythonapi))
    return get_pointer(capsule, _capsule_name(capsule))


_NAME = "scipy.linalg.cython_blas"


def _standalone_cython_blas():
    """The extension module ``scipy.linalg.cython_blas`` loaded by itself, without the
    ``scipy.linalg`` package (whose import takes 0.15-0.3 s here), or None where this
    layout is not found. The extension is one object per process: a later ``import
    scipy.linalg`` gets this same module."""
    import importlib.machinery
    import importlib.util
    import os
    import sys

    try:
        import scipy

        folder = os.path.join(os.path.dirname(scipy.__file__), "linalg")
        path = next((p for p in (os.path.join(folder, "cython_blas" + s) for s in importlib.machinery.EXTENSION_SUFFIXES)
                     if os.path.exists(p)), None)
        if path is None:
            return None
        loader = importlib.machinery.ExtensionFileLoader(_NAME, path)
        module = importlib.util.module_from_spec(importlib.util.spec_from_file_location(_NAME, path, loader=loader))
        loader.exec_module(module)
        return module if "dgemv" in getattr(module, "__pyx_capi__", {}) else None
    except Exception:  # noqa: BLE001 - any layout this does not know: the package import instead
        return None
    finally:
        sys.modules.pop(_NAME, None)  # so that a later package import sets the module up as usual


_MODULE = None


def _cython_blas():
    """``scipy.linalg.cython_blas``: the one already imported, else loaded alone
    (:func:`_standalone_cython_blas`), else by the ordinary import; found once per process
    (loading the extension again on every batch call cost ~0.1 ms)."""
    global _MODULE
    if _MODULE is None:
        import sys

        module = None
        if _NAME not in sys.modules and "scipy.linalg" not in sys.modules:
            module = _standalone_cython_blas()
        if module is None:
            from scipy.linalg import cython_blas as module
        _MODULE = module
    return _MODULE


def prepare_numba():
    """Import numba's numpy support with ``scipy.linalg.cython_blas`` loaded alone: numba
    checks at that import that BLAS is there (``import scipy.linalg.cython_blas``), which
    otherwise imports the whole ``scipy.linalg`` package (0.15-0.3 s of ``auvtrack run``;
    the kernels call BLAS only through :func:`dgemv_function`). Nothing changes for a later
    ``import scipy.linalg`` (the module leaves ``sys.modules`` again)."""
    import sys

    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    module = _cython_blas()
    sys.modules[_NAME] = module
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if "scipy.linalg" not in sys.modules:
            sys.modules.pop(_NAME, None)


@functools.cache
def _fortran_int():
    """The BLAS integer of this ``dgemv``, read from its capsule's name (its C signature,
    e.g. ``void (char *, int *, int *, ...)``): int32, or int64 for an ILP64 build."""
    name = _capsule_name(_cython_blas().__pyx_capi__["dgemv"]).decode("ascii", "replace")
    args = name[name.find("(") + 1:].split(",")
    m = args[1].strip() if len(args) > 1 else "int *"
    if m in ("int *", "int*"):
        return np.int32
    if "64" in m or "long" in m:
        return np.int64
    raise RuntimeError(f"kernels: BLAS dgemv with an unknown integer type ({name!r})")


def gemv_args(n: int) -> tuple:
    """``(dgemv, dims, consts, trans)`` for products with the ``(n, 6)`` and ``(n, n)``
    matrices of ``n`` thrusters (C order, so BLAS sees their transposes): ``dims`` int32
    ``[6, n, 1]`` (the rows of the transposed matrix for the two shapes, the increment),
    ``consts`` ``[1.0, 0.0]`` (alpha, beta), ``trans`` the byte ``'T'`` (``dims`` int64 for
    an ILP64 BLAS, from the routine's signature)."""
    return (dgemv_function(), np.array([6, n, 1], dtype=_fortran_int()), np.array([1.0, 0.0]),
            np.array([ord("T")], dtype=np.uint8))
