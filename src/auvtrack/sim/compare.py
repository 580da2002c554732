"""Run one scenario with several controllers and compare them.

Every controller sees the same vehicle, reference, initial state, disturbances, current,
noise and actuators (thruster limits included); only ``[controller] type`` changes. The
geometric law takes the scenario's gains; a rival law takes its ``default_gains`` with the
overrides of ``[controller.<type>]``.

Each run goes through the compiled loop (:func:`auvtrack.kernels.run_scenario_compiled`)
when numba is available and :func:`~auvtrack.kernels.kernel_supports` accepts the run, else
through :func:`~auvtrack.sim.simulate`; the table's ``path`` column and each result's
``metadata["path"]`` say which ran (``kernel_unsupported``: why not compiled).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from typing import Callable, Sequence

from ..errors import ArgumentTypeError, ConfigError, describe
from .result import SimulationResult

__all__ = ["ComparisonRow", "Comparison", "compare_controllers", "run_with_engine", "COLUMNS"]

#: column key -> (header, unit) of the comparison table
COLUMNS = {
    "controller": ("controller", ""),
    "final_position": ("final pos", "m"),
    "rms_position": ("RMS pos", "m"),
    "peak_position": ("peak pos", "m"),
    "final_attitude": ("final att", "deg"),
    "rms_attitude": ("RMS att", "deg"),
    "peak_attitude": ("peak att", "deg"),
    "settling_time": ("settling", "s"),
    "peak_thrust": ("peak thrust", "N"),
    "peak_use": ("peak use", "%"),
    "time_saturated": ("saturated", "%"),
    "status": ("status", ""),
    "path": ("path", ""),
}


@dataclass(frozen=True)
class ComparisonRow:
    """One controller's figures of merit (SI; attitude in degrees)."""

    controller: str
    final_position: float
    rms_position: float
    peak_position: float
    final_attitude: float
    rms_attitude: float
    peak_attitude: float
    settling_time: float | None
    peak_thrust: float  # N, max |thrust| over thrusters (ideal actuation: max |force|)
    peak_use: float | None  # % of the limit (None: ideal actuation)
    time_saturated: float | None  # % of samples
    status: str  # "converged", "not converged" or "diverged"
    path: str = "reference"  # the loop that ran: "compiled" or "reference" (metadata["path"])

    @classmethod
    def from_result(cls, name: str, res: SimulationResult) -> "ComparisonRow":
        """The row of controller ``name`` for its result ``res``."""
        if not isinstance(res, SimulationResult):
            raise ArgumentTypeError(f"ComparisonRow.from_result: res: expected a SimulationResult, got {describe(res)}")
        if not isinstance(name, str):
            raise ArgumentTypeError(f"ComparisonRow.from_result: name: expected a controller name, got {describe(name)}")
        s = res.summary()
        th = s.thrusters
        if th is not None:
            peak = max(max(th.peak_forward), -min(th.peak_reverse))
        else:
            peak = s.peak_force
        status = "diverged" if res.status != "completed" else ("converged" if s.converged else "not converged")
        return cls(name, s.final_position_error, s.rms_position_error, s.peak_position_error,
                   s.final_attitude_error_deg, s.rms_attitude_error_deg, s.peak_attitude_error_deg,
                   s.settling_time, peak, None if th is None else 100 * th.peak_use,
                   None if th is None else 100 * th.saturated_fraction, status,
                   str(res.metadata.get("path", "reference")))

    def cells(self) -> list[str]:
        def f(x, fmt=".3g"):
            return "-" if x is None else format(x, fmt)

        return [self.controller, f(self.final_position), f(self.rms_position), f(self.peak_position),
                f(self.final_attitude), f(self.rms_attitude), f(self.peak_attitude),
                "not settled" if self.settling_time is None else f(self.settling_time, ".2f"),
                f(self.peak_thrust), f(self.peak_use, ".0f"), f(self.time_saturated, ".1f"), self.status, self.path]


@dataclass(frozen=True)
class Comparison:
    """The rows and the full results, in the order the controllers were given."""

    scenario: str
    rows: tuple[ComparisonRow, ...]
    results: dict[str, SimulationResult]

    def table(self) -> str:
        heads = [h + (f" [{u}]" if u else "") for h, u in COLUMNS.values()]
        body = [r.cells() for r in self.rows]
        widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(heads)]
        line = lambda cells: "  ".join(c.rjust(w) if i else c.ljust(w)  # noqa: E731
                                       for i, (c, w) in enumerate(zip(cells, widths)))
        why: dict[str, list[str]] = {}
        for name, res in self.results.items():
            if res.metadata.get("kernel_unsupported"):
                why.setdefault(str(res.metadata["kernel_unsupported"]), []).append(name)
        notes = [f"not compiled ({', '.join(names)}): {reason}" for reason, names in why.items()]
        return "\n".join([line(heads), "  ".join("-" * w for w in widths)] + [line(b) for b in body] + notes)

    def to_csv(self) -> str:
        out = io.StringIO()
        w = csv.writer(out)
        w.writerow([h + (f" [{u}]" if u else "") for h, u in COLUMNS.values()])
        for r in self.rows:
            w.writerow(r.cells())
        return out.getvalue()


def run_with_engine(sc, progress: Callable[[float], None] | None = None, *, controller_type: str | None = None,
                    engine: str = "auto") -> SimulationResult:
    """Scenario ``sc`` (with ``[controller] type`` replaced by ``controller_type``, if given)
    on the loop ``engine`` selects; one run of the comparison.

    ``engine``: ``"auto"`` (default) the compiled loop where it applies, else the reference
    loop; ``"reference"`` always :func:`~auvtrack.sim.simulate`; ``"compiled"`` the compiled
    loop or :class:`~auvtrack.errors.NotCompiledError`. ``metadata["path"]`` says which ran,
    ``metadata["kernel_unsupported"]`` why the compiled loop did not (``auto``).
    """
    from .scenario import run_scenario

    if not isinstance(engine, str) or engine not in ("auto", "reference", "compiled"):
        raise ConfigError(f"engine: expected 'auto', 'reference' or 'compiled', got {describe(engine)}")
    if engine == "reference":
        return run_scenario(sc, progress=progress, controller_type=controller_type)
    from ..kernels import available

    ok = available()
    if not ok and engine == "auto":
        res = run_scenario(sc, progress=progress, controller_type=controller_type)
        return res.with_metadata(kernel_unsupported=ok.reason)  # metadata is read-only
    from ..errors import NotCompiledError
    from ..kernels import run_scenario_compiled

    if not ok:
        raise NotCompiledError(f"kernels: {ok.reason}")
    return run_scenario_compiled(sc, progress, controller_type=controller_type, fallback=engine == "auto")


def compare_controllers(sc, controllers: Sequence[str], progress: Callable[[str, float], None] | None = None, *,
                        engine: str = "auto") -> Comparison:
    """Run scenario ``sc`` (a :class:`~auvtrack.sim.scenario.Scenario`) once per controller type,
    each through :func:`run_with_engine` (``engine`` as there: the compiled loop where it applies).

    Examples
    --------
    >>> from auvtrack.sim.scenario import load_scenario
    >>> cmp = compare_controllers(load_scenario("station_keeping"), ["geometric", "open_loop"])
    >>> [r.controller for r in cmp.rows]
    ['geometric', 'open_loop']
    """
    from .scenario import CONTROLLER_TYPES

    from ..validation import as_callback

    as_callback("compare_controllers: progress", progress, "progress(name, fraction)")  # before any run
    if isinstance(controllers, (bytes, dict)) or not isinstance(controllers, (str, list, tuple)) or \
            not all(isinstance(c, str) for c in (controllers.split(",") if isinstance(controllers, str) else controllers)):
        raise ArgumentTypeError(f"compare_controllers: controllers: expected a list of names from "
                                f"{list(CONTROLLER_TYPES)}, got {describe(controllers)}")
    if isinstance(controllers, str):
        controllers = controllers.split(",")
    names = [c.strip() for c in controllers if c.strip()]
    if not names:
        raise ConfigError(f"controllers: expected a comma-separated list of {list(CONTROLLER_TYPES)}, got nothing")
    bad = [c for c in names if c not in CONTROLLER_TYPES]
    if bad:
        raise ConfigError(f"controllers: unknown controller {describe(bad[0])}; expected some of {list(CONTROLLER_TYPES)}")
    if len(set(names)) != len(names):
        raise ConfigError(f"controllers: each controller once, got {names}")
    results: dict[str, SimulationResult] = {}
    for name in names:
        cb = (lambda frac, name=name: progress(name, frac)) if progress is not None else None
        results[name] = run_with_engine(sc, cb, controller_type=name, engine=engine)
    rows = tuple(ComparisonRow.from_result(n, r) for n, r in results.items())
    return Comparison(sc.scenario.name, rows, results)
