"""The simulation report the paper promised (``auvtrack report``).

Sanyal & Chyba (2009) close with "In forthcoming work, we will use these analytical
control laws in numerical simulations to demonstrate their effectiveness". The report
regenerates, from the bundled scenarios and the bundled study, every figure and table of
that study and writes one folder: ``report.html`` (self-contained: figures as base64 PNG,
inline CSS, no external resource), each figure as PNG and PDF, each table as CSV, and
``numbers.csv`` with every number the text quotes. Sections (docs/report.md):

* Lemma 1: ``tr(K - KQ)`` on SO(3), its critical points, Hessians and indices;
* Theorem 1: large initial errors, ``V(t)`` and ``V' = -v'L_nu v - w'L_Om w``;
* the almost-global study: convergence, settling times, saddle starts;
* the printed equations run literally beside the corrected ones (errata);
* Section V: the internal model, an unknown current, the observer, mismatch, noise;
* actuator limits and the bounded law;
* rival controllers, and a survey mission under a current.

``write_report(out, quick=True)`` is the reduced version (about a minute on 2 cores).
"""

from __future__ import annotations

from .build import MARKER, REPORT_FILE, SECTIONS, ReportOutcome, check_output_folder, write_report
from .runs import FULL, QUICK, ReportSettings

__all__ = ["write_report", "check_output_folder", "ReportOutcome", "ReportSettings", "QUICK", "FULL", "SECTIONS",
           "MARKER", "REPORT_FILE"]
