"""Give the operating system back the compiler's code pages once the compiled loop is loaded.

Loading numba's cached closed loop touches about 50 MiB of LLVM's machine code and
read-only data (``libllvmlite.so``: file-backed, clean pages, ~70 MiB resident in all).
The run that follows executes only the loaded loop, never LLVM, yet those pages stay
resident, and they are a third of a long ``auvtrack run``'s peak memory (docs/performance.md,
"Memory of long runs"). :func:`release_compiler_pages` asks Linux to reclaim them
(``madvise(MADV_PAGEOUT)``, Linux >= 5.4) and returns malloc's free heap
(``malloc_trim``).

This changes no result: ``MADV_PAGEOUT`` is a hint that never alters memory contents (a
page used again is read back from the library file, as any page the kernel evicts under
memory pressure), it only acts on mappings that are not writable, and pages shared with
another process are left alone. Where it is not available (not Linux, an older kernel, no
``ctypes``) it does nothing and returns 0.
"""

from __future__ import annotations

import sys

#: ``MADV_PAGEOUT`` from ``<linux/mman.h>`` (Linux 5.4): reclaim the pages of the range now.
MADV_PAGEOUT = 21

#: the shared library whose pages are released (numba's LLVM)
COMPILER_LIBRARY = "libllvmlite"


def resident_bytes() -> int:
    """This process's resident set size [bytes] (``/proc/self/statm``); 0 where unknown."""
    try:
        with open("/proc/self/statm", "rb") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return 0
    import mmap

    return pages * mmap.PAGESIZE


def library_mappings(fragment: str = COMPILER_LIBRARY) -> list[tuple[int, int, str]]:
    """``(start, end, permissions)`` of this process's mappings of files whose name contains
    ``fragment`` (``/proc/self/maps``); empty where there is no ``/proc``."""
    out = []
    try:
        with open("/proc/self/maps") as f:
            for line in f:
                parts = line.split()
                if len(parts) >= 6 and fragment in parts[5].rsplit("/", 1)[-1]:
                    start, end = (int(x, 16) for x in parts[0].split("-"))
                    out.append((start, end, parts[1]))
    except OSError:
        return []
    return out


def release_compiler_pages() -> int:
    """Ask the OS to reclaim this process's resident pages of LLVM's library (its mappings
    that are not writable) and return malloc's free memory; the resident bytes released
    (0 where unsupported, or nothing was resident).

    Call it once the compiled functions a job needs are loaded (``auvtrack run`` does so
    after the first piece of the run). Compiling or loading another function later still
    works: LLVM's pages are read back from the file as they are used.
    """
    if not sys.platform.startswith("linux"):
        return 0
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        madvise = libc.madvise
    except (OSError, AttributeError, ImportError):
        return 0
    madvise.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int]
    madvise.restype = ctypes.c_int
    before = resident_bytes()
    for start, end, perms in library_mappings():
        if "w" not in perms:  # code and read-only data; a writable page keeps its contents here
            if madvise(start, end - start, MADV_PAGEOUT) != 0:
                break  # EINVAL: a kernel without MADV_PAGEOUT (< 5.4); the other mappings would fail alike
    trim = getattr(libc, "malloc_trim", None)  # glibc
    if trim is not None:
        trim.argtypes = [ctypes.c_size_t]
        trim(0)
    return max(before - resident_bytes(), 0)


def release_after_first(pieces):
    """``pieces`` (an iterator of a compiled run's result pieces), unchanged, with
    :func:`release_compiler_pages` called once the first piece is computed (the compiled
    loop is loaded by then)."""
    it = iter(pieces)
    for piece in it:
        release_compiler_pages()
        yield piece
        break
    yield from it
