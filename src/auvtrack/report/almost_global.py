"""Section "almost-global convergence": the bundled study ``almost_global`` (Haar-random
initial attitude errors, random rates and offsets, two vehicles, plus the saddle starts of
Lemma 1), run with :func:`auvtrack.studies.run_study` into the report's scratch folder and
read with :func:`auvtrack.studies.summarize` and :func:`auvtrack.studies.figure`.
"""

from __future__ import annotations

import math

import numpy as np

from .document import FigureFile, Numbers, Section, Table, save_figure_files

__all__ = ["build"]

_SADDLE = {1: "diag(1,-1,-1)", 2: "diag(-1,1,-1)", 3: "diag(-1,-1,1)"}


def _settling_figure(ctx, ds, summary):
    import matplotlib.pyplot as plt

    cells = summary["cells"]
    fig, axes = plt.subplots(1, len(cells), figsize=(5.5 * len(cells), 3.8), constrained_layout=True, squeeze=False)
    done = ds["done"].values == 1
    for c, (ax, cell) in enumerate(zip(axes[0], cells)):
        m = done & (ds["cell"].values == c)
        ts = ds["settling_time"].values[m]
        ok = np.isfinite(ts)
        ax.hist(ts[ok], bins=40, color=f"C{c}")
        ax.set(xlabel="settling time [s] (0.05 m, 2 deg)", ylabel="runs",
               title=f"{cell['label']}: {cell['converged']}/{cell['runs']} converged, {int((~ok).sum())} not settled")
    return save_figure_files(fig, ctx.out, "almost_global_settling",
                             "Settling-time histogram of the almost-global study, one panel per vehicle")


def _saddle_figure(ctx, rows):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.6), constrained_layout=True)
    labels = [f"{r['cell']}\n{_SADDLE[r['saddle']]}" for r in rows]
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [r["escape_time"] for r in rows], 0.4, label="left the saddle (attitude error < 90 deg)")
    ax.bar(x + 0.2, [r["settling_time"] for r in rows], 0.4, label="settled at Q = I")
    ax.set_xticks(x, labels, fontsize=7)
    ax.set(ylabel="time [s]", title="Starts 0.001 deg from the saddles of Lemma 1")
    ax.legend(fontsize=8)
    return save_figure_files(fig, ctx.out, "almost_global_saddles",
                             "Saddle starts (perturbed by 0.001 deg about a random axis): time to leave the saddle "
                             "and settling time, per vehicle and saddle")


def build(ctx) -> Section:
    """The almost-global section (see the module docstring)."""
    from ..studies import figure, load_study, open_results, run_study, summarize

    study = load_study("almost_global")
    runs = ctx.settings.study_runs or study.n_runs
    ctx.log(f"    almost_global: {runs} runs + saddle starts (serial, {('compiled' if _compiled() else 'numpy')})")
    res = run_study(study, ctx.work, runs=runs, scheduler="serial", progress=False)
    ds = open_results(res.store).load()
    sad = open_results(res.store, group="saddles").load() if study.saddles is not None else None
    summary = summarize(ds, sad)
    base = study.base.get("simulation", {})
    n = Numbers("almost_global")
    cell_rows = []
    for cell in summary["cells"]:
        p = cell["settling_percentiles"]
        t = cell["thrusters"] or {}
        u = t.get("peak_use_percentiles", {})
        cell_rows.append([cell["label"], "thrusters" if cell["thrusters"] else "ideal", cell["runs"], cell["converged"],
                          cell["fraction_converged"], cell["diverged"], cell["failed"], cell["compiled"], p["p5"],
                          p["p50"], p["p90"], p["p99"], p["max"],
                          100 * u["p50"] if u else None, 100 * u["max"] if u else None, t.get("runs_saturated")])
    cells = Table("almost_global_cells", f"Almost-global study, {runs} runs ({summary['runs']} finished): per vehicle, "
                  f"runs converged (0.05 m, 2 deg at the end of {base.get('duration', 30.0):g} s), settling-time "
                  f"percentiles, peak thruster use", ["vehicle", "actuation", "runs", "converged", "fraction converged",
                                                      "diverged", "failed", "compiled", "settling p5 [s]",
                                                      "settling median [s]", "settling p90 [s]", "settling p99 [s]",
                                                      "settling max [s]", "peak thruster use median [%]",
                                                      "peak thruster use max [%]", "runs saturated"], cell_rows)
    saddles = summary.get("saddles", [])
    sad_table = Table("almost_global_saddles", f"Saddle starts, {study.saddles.perturbation_deg:g} deg from each "
                      f"saddle of Lemma 1, {study.saddles.duration:g} s",
                      ["vehicle", "saddle", "left saddle", "escape time [s]", "converged", "settling time [s]",
                       "final attitude error [deg]"],
                      [[r["cell"], _SADDLE[r["saddle"]], r["left"], r["escape_time"], r["converged"],
                        r["settling_time"], r["final_attitude_error_deg"]] for r in saddles])
    figs = []
    for suffix in ("png", "pdf"):
        figure(ds, ctx.out / f"almost_global_map.{suffix}", f"almost_global: {runs} runs")
    figs.append(FigureFile("almost_global_map", "Settling time over the initial rotation angle of Q(0) (left) and "
                           "over its rotation axis, azimuth and elevation (right); crosses: not converged "
                           "(auvtrack.studies.figure)", (ctx.out / "almost_global_map.png").read_bytes()))
    figs.append(_settling_figure(ctx, ds, summary))
    if saddles:
        figs.append(_saddle_figure(ctx, saddles))
    ds.close()
    if sad is not None:
        sad.close()
    total = sum(c["runs"] for c in summary["cells"])
    conv = sum(c["converged"] for c in summary["cells"])
    worst = max((c["settling_percentiles"]["max"] for c in summary["cells"]), default=math.nan)
    slow = max((s for c in summary["cells"] for s in c["slowest"][:1]), key=lambda s: s["settling_time"]
               if math.isfinite(s["settling_time"]) else math.inf, default=None)
    left = sum(r["left"] for r in saddles)
    sconv = sum(r["converged"] for r in saddles)
    per = "; ".join(f"{c['label']} {n('conv_' + c['label'], 100 * c['fraction_converged'], '%', '.2f', 'converged')}"
                    for c in summary["cells"])
    claim = ("Theorem 1 and Lemma 2: the domain of attraction of (0, I, 0, 0) is almost global: only the "
             "lower-dimensional stable manifolds of the three saddle points (rotations by pi) fail to converge, a set "
             "of measure zero; a start near a saddle leaves it.")
    finding = (f"Of {n('runs', total, what='runs finished')} runs from Haar-uniform attitude errors (up to 180 deg), "
               f"random rates and offsets, {n('converged', conv, what='runs converged')} converged ({per}); the "
               f"slowest settled after {n('settling_max', worst, 's', '.2f', 'largest settling time')}"
               + (f", from a {n('slow_angle', slow['initial_angle_deg'], 'deg', '.1f', 'initial angle of the slowest')}"
                  f" rotation" if slow is not None else "")
               + f". All {n('saddle_runs', len(saddles), what='saddle starts')} saddle starts "
               + ("left their saddle" if left == len(saddles) else f"- but only {left} - left their saddle")
               + f" (after {n('escape_min', min(r['escape_time'] for r in saddles), 's', '.2f', 'earliest escape')} to "
               f"{n('escape_max', max(r['escape_time'] for r in saddles), 's', '.2f', 'latest escape')}) and "
               f"{n('saddle_converged', sconv, what='saddle starts converged')} converged to Q = I. "
               + ("No run ended away from Q = I: consistent with almost-global convergence."
                  if conv == total and sconv == len(saddles) else
                  "Some runs did not converge within the run: see the tables (a finite run length, thruster limits or "
                  "a disagreement with the claim)."))
    notes = [f"Study `almost_global` (src/auvtrack/studies/bundled), seed {study.study.seed}, "
             f"{runs} of its {study.n_runs} runs; the BlueROV2 Heavy flies with its eight saturating, lagged T200 "
             f"thrusters, the anisotropic test body with ideal actuation (docs/studies.md)."]
    return Section("almost_global", "Almost-global convergence: the Monte Carlo study", claim, finding, n, figs,
                   [cells, sad_table], notes)


def _compiled() -> bool:
    from ..kernels import available

    return bool(available())
