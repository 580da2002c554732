"""pytest (--doctest-modules): skip collecting the numba modules when numba is missing."""

try:
    import numba  # noqa: F401
except Exception:  # pragma: no cover - depends on the environment
    collect_ignore = ["_core.py", "_loop.py", "api.py", "_rivals.py"]
