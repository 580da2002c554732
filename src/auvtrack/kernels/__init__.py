"""Compiled (numba) closed-loop kernels: an optional fast path beside the numpy reference.

The readable numpy implementation (:mod:`auvtrack.models.plant`, :mod:`auvtrack.control`,
:mod:`auvtrack.integrators.lie_rk4`, :func:`auvtrack.sim.simulate`) stays the reference;
these kernels reproduce it to rounding (tested in ``tests/test_kernels.py``). Install with
``pip install auvtrack[fast]`` (numba). Nothing else in auvtrack imports numba: this
package loads it lazily, on first access to a compiled name.

Check first::

    >>> from auvtrack import kernels
    >>> ok = kernels.available()          # falsy, with .reason, when numba is missing
    >>> isinstance(ok.reason, str)
    True

Public names (see docs/kernels.md):

* :func:`available` (no numba import needed),
* pure-numpy packing: :func:`pack_params`, :func:`pack_gains`, :func:`pack_reference`,
  :func:`pack_state`, :data:`RECORD_COLUMNS`, :data:`SUMMARY_FIELDS`,
* front ends: :func:`run_zoh`, :func:`run_zoh_batch` (lazy, need numba; the full loop with
  ideal actuation, rows in the :data:`RECORD_COLUMNS` layout),
* the full loop (thrusters, observer, disturbances, noise): :func:`kernel_supports` (no
  numba needed), :func:`simulate_compiled` (a ``simulate()`` result),
  :func:`run_scenario_compiled` (``run_scenario`` with fallback), :func:`run_compiled_batch`,
  :func:`simulate_compiled_chunks` / :func:`run_scenario_compiled_chunks` (the same run in
  consecutive pieces, memory per piece),
* raw kernels (lazy): ``exp_so3``, ``dexp_inv_so3``, ``tracking_errors``,
  ``body_accelerations``, ``geometric_control``, ``lyapunov_function``,
  ``dissipation_rate``, ``reference``, ``rkmk4_step_zoh``, ``integrate_zoh_steps`` (the bare
  integrator), ``reference_table``, ``run_full_kernel``, ``run_full_batch_kernel``.

The compiled code is cached on disk (numba ``cache=True``): next to these sources in
``__pycache__``, or under ``$NUMBA_CACHE_DIR`` when set (use that in CI and for
read-only installs).
"""

from __future__ import annotations

from .._lazy import lazy_names

from .compiled import kernel_supports
from .packing import (FULL_COLUMNS, FULL_FIXED, pack_actuators, pack_environment, pack_noise)
from .packing import (RECORD_COLUMNS, RECORD_SIZE, SUMMARY_FIELDS, SUMMARY_SIZE, pack_current, pack_gains,
                      pack_params, pack_reference, pack_state, record_slices)

__all__ = [
    "available", "Availability", "pack_params", "pack_gains", "pack_reference", "pack_state", "pack_current",
    "record_slices", "RECORD_COLUMNS", "RECORD_SIZE", "SUMMARY_FIELDS", "SUMMARY_SIZE", "run_zoh",
    "run_zoh_batch", "KernelRun", "KernelBatch", "kernel_supports", "simulate_compiled", "run_scenario_compiled",
    "run_compiled_batch", "simulate_compiled_chunks", "run_scenario_compiled_chunks", "pack_actuators", "pack_environment", "pack_noise", "FULL_COLUMNS", "FULL_FIXED",
    "MAX_BATCH_STEPS",
]

MIN_NUMBA = (0, 59)

_LAZY = {
    "run_zoh": "api", "run_zoh_batch": "api", "simulate_compiled": "api", "run_scenario_compiled": "api",
    "run_compiled_batch": "api", "run_scenario_compiled_chunks": "api",
    "run_full_kernel": "_loop", "run_full_batch_kernel": "_loop",
    "allocate_saturating": "_loop", "thruster_command": "_loop", "KernelRun": "api", "KernelBatch": "api", "loop_timing": "api",
    "cache_is_warm": "api", "MAX_BATCH_STEPS": "api",
    "integrate_zoh_steps": "_core", "reference_table": "_core", "simulate_compiled_chunks": "api",
    "exp_so3": "_core", "dexp_inv_so3": "_core", "tracking_errors": "_core", "body_accelerations": "_core",
    "geometric_control": "_core", "lyapunov_function": "_core", "dissipation_rate": "_core",
    "reference": "_core", "rkmk4_step_zoh": "_core", "controller_output": "_core", "rotation_angle": "_core",
    "attitude_potential_argument": "_core", "morse_gradient": "_core", "drag_force": "_core",
    "drag_moment": "_core", "euler_zyx": "_core",
}


class Availability:
    """Truthy when the compiled kernels can be used; ``reason`` says why not (or the numba version)."""

    __slots__ = ("ok", "reason")

    def __init__(self, ok: bool, reason: str) -> None:
        self.ok, self.reason = ok, reason

    def __bool__(self) -> bool:
        return self.ok

    def __eq__(self, other) -> bool:
        return bool(self) == bool(other) if isinstance(other, (bool, Availability)) else NotImplemented

    def __hash__(self) -> int:
        return hash(self.ok)

    def __repr__(self) -> str:
        return f"Availability({self.ok}, {self.reason!r})"


_AVAILABLE: Availability | None = None


def available() -> Availability:
    """Whether numba (>= 0.59) imports here; falsy with a ``reason`` otherwise.

    Importing numba (and its numpy support, :func:`auvtrack.kernels.blas.prepare_numba`) is
    the only side effect (nothing is compiled).
    """
    global _AVAILABLE
    if _AVAILABLE is None:
        try:
            import numba
        except Exception as exc:  # ImportError, or a numba that refuses this numpy
            _AVAILABLE = Availability(False, f"numba cannot be imported ({type(exc).__name__}: {exc}); "
                                             "install the extra: pip install 'auvtrack[fast]'")
        else:
            try:
                ver = tuple(int(x) for x in numba.__version__.split(".")[:2])
            except ValueError:
                ver = MIN_NUMBA
            if ver < MIN_NUMBA:
                _AVAILABLE = Availability(False, f"numba {numba.__version__} is too old; expected >= 0.59")
            else:
                from .blas import prepare_numba

                try:
                    prepare_numba()  # numba's numpy support, its BLAS check without all of scipy.linalg
                except Exception as exc:  # e.g. numba's BLAS integer-width check refusing this scipy
                    _AVAILABLE = Availability(False, f"numba's numpy support cannot be imported "
                                                     f"({type(exc).__name__}: {exc})")
                else:
                    _AVAILABLE = Availability(True, f"numba {numba.__version__}")
    return _AVAILABLE


def _require_numba(name: str) -> None:
    if name == "MAX_BATCH_STEPS":  # a number: readable without numba
        return
    ok = available()
    if not ok:
        raise ImportError(f"auvtrack.kernels.{name}: {ok.reason}")


__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals(), _require_numba)
