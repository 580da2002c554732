"""What the report runs and how: its settings (full or ``--quick``), bundled scenarios
with section overrides, and one entry point for a run (compiled loop when it applies).

Nothing here simulates by itself: a run is :func:`auvtrack.kernels.run_scenario_compiled`
(numba, which falls back to :func:`auvtrack.sim.scenario.run_scenario` for the parts it
does not compile) or, without numba, ``run_scenario``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["ReportSettings", "ReportContext", "scenario", "QUICK", "FULL"]


@dataclass(frozen=True)
class ReportSettings:
    """How much the report computes.

    Attributes
    ----------
    quick : bool
        The reduced report (CI): shorter runs, a larger step, a smaller study.
    max_duration : float or None
        Cap on every run's duration [s] (a section may set its own cap for a run); None:
        the scenario's own duration.
    dt : float or None
        Integration step [s] replacing the scenario's (None: the scenario's).
    study_runs : int or None
        Runs of the almost-global study (None: the study file's 10,000).
    newton_starts : int
        Haar-random starts of the Newton search for critical points (Lemma 1).
    """

    quick: bool
    max_duration: float | None
    dt: float | None
    study_runs: int | None
    newton_starts: int

    def describe(self) -> str:
        if not self.quick:
            return ("Full report: every scenario with its own duration and step, the almost-global study with all "
                    "its runs.")
        return (f"Quick report (--quick): runs cut to at most {self.max_duration:g} s (unless a section says "
                f"otherwise), integration step {self.dt:g} s, the almost-global study with {self.study_runs} runs, "
                f"{self.newton_starts} Newton starts, a smaller survey. The numbers differ from the full report "
                f"by these reductions; each table gives the duration and step of its runs.")

    def duration(self, full: float, cap: float | None = None) -> float:
        """The duration of a run [s]: ``full``, or in quick mode at most ``cap`` (default
        :attr:`max_duration`)."""
        if not self.quick:
            return float(full)
        c = self.max_duration if cap is None else cap
        return float(min(full, c)) if c is not None else float(full)


QUICK = ReportSettings(quick=True, max_duration=30.0, dt=0.01, study_runs=300, newton_starts=100)
"""The ``--quick`` settings (about a minute on 2 cores with a warm numba cache)."""
FULL = ReportSettings(quick=False, max_duration=None, dt=None, study_runs=None, newton_starts=1000)
"""The full report's settings."""


def scenario(name: str, **sections: dict[str, Any]):
    """A bundled scenario with some sections' keys replaced (merged key by key, as a
    study's ``[base]``: :func:`auvtrack.studies.study.resolve_base`), validated.

    Examples
    --------
    >>> sc = scenario("station_keeping", simulation={"duration": 5.0})
    >>> sc.simulation.duration, sc.scenario.name
    (5.0, 'station_keeping')
    """
    from ..sim.scenario import bundled_scenario_path, scenario_from_dict
    from ..studies.study import resolve_base

    folder = bundled_scenario_path(name).parent
    data = resolve_base({"scenario": name, **sections}, str(folder), f"report: scenario {name!r}")
    return scenario_from_dict(data, f"report: scenario {name!r}", folder)


@dataclass
class ReportContext:
    """What every section gets: the settings, a scratch folder, a log, a cache of runs.

    Attributes
    ----------
    settings : ReportSettings
    out : Path
        Where figures and tables go (the report's temporary folder).
    work : Path
        Scratch folder (removed before the report is put in place), e.g. for the study's store.
    log : callable
        ``log(text)`` prints a progress line (stderr in the CLI).
    """

    settings: ReportSettings
    out: Path
    work: Path
    log: Callable[[str], None] = field(default=lambda text: print(text, file=sys.stderr))
    _cache: dict = field(default_factory=dict)
    paths: dict = field(default_factory=dict)

    def shortened(self, name: str, cap: float | None = None, **sections: dict[str, Any]):
        """Bundled scenario ``name`` with ``sections`` merged, its duration and step as the
        settings say (:meth:`ReportSettings.duration`, :attr:`ReportSettings.dt`)."""
        sc = scenario(name, **sections)
        sim = dict(sections.get("simulation", {}))
        sim["duration"] = self.settings.duration(sc.simulation.duration, cap)
        if self.settings.dt is not None and "dt" not in sim:
            sim["dt"] = max(self.settings.dt, sc.simulation.dt)
        return scenario(name, **{**sections, "simulation": sim})

    def run(self, key: str, sc, *, ideal: bool = False, controller_type: str | None = None):
        """The result of scenario ``sc`` (cached under ``key``): the compiled loop when numba
        is there and the scenario's parts are compiled, else the numpy reference.
        ``ideal``: the demanded wrench is applied (the paper's assumption)."""
        if key in self._cache:
            return self._cache[key]
        from ..kernels import available
        from ..sim.scenario import run_scenario

        t0 = time.perf_counter()
        if available():
            from ..kernels import run_scenario_compiled

            res = run_scenario_compiled(sc, ideal_actuation=ideal, controller_type=controller_type)
        else:
            res = run_scenario(sc, ideal_actuation=ideal, controller_type=controller_type)
            res.metadata["path"] = "reference"
        path = res.metadata.get("path", "reference")
        self.paths[key] = path
        self.log(f"    {key}: {sc.simulation.duration:g} s at dt {sc.simulation.dt:g} s, {path} loop, "
                 f"{time.perf_counter() - t0:.1f} s")
        self._cache[key] = res
        return res


def finite_max(a) -> float:
    """Largest finite value of ``a`` (NaN when there is none)."""
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.max()) if a.size else float("nan")
