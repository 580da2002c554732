"""What the report runs and how: its settings (full or ``--quick``), bundled scenarios
with section overrides, and one entry point for a run (compiled loop when it applies).

Nothing here simulates by itself: a run is :func:`auvtrack.sim.compare.run_with_engine`
(the compiled loop of :mod:`auvtrack.kernels` where it applies, else
:func:`auvtrack.sim.scenario.run_scenario`), as for ``auvtrack compare``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..validation import as_bool, as_float, as_int, set_field

__all__ = ["ReportSettings", "ReportContext", "scenario", "QUICK", "FULL"]


@dataclass(frozen=True)
class ReportSettings:
    """How much the report computes.

    Attributes
    ----------
    quick : bool
        The reduced report (CI): shorter numpy runs with a larger step, a smaller study.
    max_duration : float or None
        Cap on the duration [s] of every run the compiled loop does not cover (a section may
        set its own cap); None: the scenario's own duration. Compiled runs keep theirs.
    dt : float or None
        Integration step [s] of those runs, replacing the scenario's (None: the scenario's).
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

    def __post_init__(self) -> None:
        set_field(self, "quick", as_bool("ReportSettings.quick", self.quick))
        for name in ("max_duration", "dt"):
            if getattr(self, name) is not None:
                set_field(self, name, as_float(f"ReportSettings.{name}", getattr(self, name), positive=True))
        if self.study_runs is not None:
            set_field(self, "study_runs", as_int("ReportSettings.study_runs", self.study_runs, minimum=1))
        set_field(self, "newton_starts", as_int("ReportSettings.newton_starts", self.newton_starts, minimum=1))

    def describe(self) -> str:
        if not self.quick:
            return ("Full report: every scenario with its own duration and step, the almost-global study with all "
                    "its runs.")
        return (f"Quick report (--quick): the runs the compiled loop does not cover (numpy reference loop) are cut "
                f"to at most {self.max_duration:g} s (unless a section says otherwise) with an integration step of "
                f"{self.dt:g} s; compiled runs keep their duration and step. The almost-global study has "
                f"{self.study_runs} runs, the Newton search {self.newton_starts} starts, and the survey is smaller. "
                f"The numbers differ from the full report by these reductions; each table gives the duration and "
                f"step of its runs.")

    def duration(self, full: float, cap: float | None = None) -> float:
        """The duration of a run [s]: ``full``, or in quick mode at most ``cap`` (default
        :attr:`max_duration`); both positive finite numbers [s] (ConfigError /
        ParameterError naming ``ReportSettings.duration: full`` or ``cap`` otherwise)."""
        full = as_float("ReportSettings.duration: full", full, positive=True)
        if cap is not None:
            cap = as_float("ReportSettings.duration: cap", cap, positive=True)
        if not self.quick:
            return full
        c = self.max_duration if cap is None else cap
        return min(full, c) if c is not None else full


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
        """Bundled scenario ``name`` with ``sections`` merged; in quick mode, when the
        compiled loop does not cover it (:func:`auvtrack.kernels.kernel_supports`), with
        the duration and step the settings say (:meth:`ReportSettings.duration`,
        :attr:`ReportSettings.dt`)."""
        sc = scenario(name, **sections)
        if not self.settings.quick or self.compiled(sc):
            return sc
        sim = dict(sections.get("simulation", {}))
        sim["duration"] = self.settings.duration(sc.simulation.duration, cap)
        if self.settings.dt is not None and "dt" not in sim:
            sim["dt"] = max(self.settings.dt, sc.simulation.dt)
        return scenario(name, **{**sections, "simulation": sim})

    def compiled(self, sc) -> bool:
        """Whether the compiled loop runs scenario ``sc`` here (numba present, every part compiled)."""
        from ..kernels import available, kernel_supports
        from ..sim.scenario import build_run

        return bool(available()) and kernel_supports(build_run(sc))[0]

    def run(self, key: str, sc, *, ideal: bool = False, controller_type: str | None = None):
        """The result of scenario ``sc`` (cached under ``key``) through
        :func:`auvtrack.sim.compare.run_with_engine`: the compiled loop when numba is there
        and the scenario's parts are compiled, else the numpy reference. ``ideal``: with
        ``[actuators] type = "ideal"`` (the demanded wrench is applied, the paper's assumption)."""
        if key in self._cache:
            return self._cache[key]
        from ..sim.compare import run_with_engine

        if ideal:
            sc = sc.model_copy(update={"actuators": sc.actuators.model_copy(update={"type": "ideal"})})
        t0 = time.perf_counter()
        res = run_with_engine(sc, None, controller_type=controller_type)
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
