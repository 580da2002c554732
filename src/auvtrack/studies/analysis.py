"""Reading a finished (or partial) study: the report table and the convergence figure."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import ConfigError, ResultFileError, describe

__all__ = ["summarize", "report", "figure"]


def _check_dataset(name: str, ds, needs: str = "done") -> None:
    """ConfigError unless ``ds`` is a study dataset (``open_results``) holding ``needs``."""
    if not (hasattr(ds, "data_vars") and hasattr(ds, "sizes")) or needs not in ds.data_vars:
        raise ConfigError(f"{name}: expected a study dataset (auvtrack.studies.open_results) with a {describe(needs)} "
                          f"variable, got {describe(ds)}")


class _Columns:
    """The variables of a study dataset as numpy arrays, each read from the store once (a
    lazy ``ds[name].values`` read it again per grid cell); a chunk that cannot be decoded is a
    ResultFileError naming the store and the variable (numcodecs' RuntimeError had been a
    traceback, exit 1)."""

    def __init__(self, ds, group: str = ""):
        self._ds, self._cache, self._prefix = ds, {}, f"{group}/" if group else ""

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._cache:
            try:
                self._cache[name] = np.asarray(self._ds[name].values)
            except (KeyError, ConfigError):
                raise
            except Exception as exc:
                where = self._ds.encoding.get("source", "(in memory)")
                raise ResultFileError(f"study store {describe(str(where))}: variable {describe(self._prefix + name)} cannot be read "
                                      f"({type(exc).__name__}: {describe(str(exc), 200)}); the store is damaged: "
                                      f"remove it and run the study again") from None
        return self._cache[name]


def _cell_labels(ds, col: _Columns) -> list[str]:
    cells = col["cell"]
    n = int(cells.max()) + 1 if ds.sizes.get("run", 0) else 1
    labels = [f"cell {c}" for c in range(n)]
    for name, var in ds.data_vars.items():
        if var.attrs.get("distribution") == "grid" and "levels" in var.attrs:
            levels = json.loads(var.attrs["levels"])
            if var.attrs.get("parameter") == "vehicle.name":
                for c in range(n):
                    idx = col[name][cells == c]
                    if len(idx):
                        labels[c] = str(levels[int(idx[0])])
    return labels


def summarize(ds, saddles=None, slowest: int = 5) -> dict:
    """Per grid cell: runs, fraction converged, settling-time percentiles, the slowest runs,
    thruster use (cells with thrusters: peak use, runs and time saturated); and the saddle
    runs (when given). ``slowest``: how many of the slowest runs per cell are listed (>= 0)."""
    from ..validation import as_int

    _check_dataset("ds", ds)
    if saddles is not None:
        _check_dataset("saddles", saddles)
    slowest = as_int("slowest", slowest, minimum=0)
    col = _Columns(ds)
    sad = _Columns(saddles, "saddles") if saddles is not None else None
    done = col["done"] == 1
    cells = col["cell"]
    labels = _cell_labels(ds, col)
    out = {"runs": int(done.sum()), "of": int(ds.sizes["run"]), "cells": []}
    for c, label in enumerate(labels):
        m = done & (cells == c)
        conv = col["converged"][m] == 1
        ts = col["settling_time"][m]
        idx = col["run"][m]
        finite = np.isfinite(ts)
        order = np.argsort(np.where(finite, ts, np.inf))[::-1]
        slow = [dict(run=int(idx[i]), settling_time=float(ts[i]),
                     initial_angle_deg=float(col["initial_rotation_angle_deg"][m][i]),
                     initial_axis=[round(float(a), 3) for a in col["initial_rotation_axis"][m][i]],
                     status=int(col["status"][m][i]), converged=bool(conv[i])) for i in order[:slowest]]
        pct = np.percentile(ts[finite], [5, 50, 90, 99, 100]).tolist() if finite.any() else [math.nan] * 5
        thr = None
        if "peak_thrust" in ds.data_vars:  # stores of format >= 2
            pk = col["peak_thrust"][m]
            use = col["peak_thruster_use"][m]
            sat = col["time_saturated"][m]
            has = np.isfinite(pk)
            if has.any():
                thr = dict(runs=int(has.sum()), peak_thrust_max=float(pk[has].max()),
                           peak_use_percentiles=dict(zip(["p50", "p90", "max"],
                                                         np.percentile(use[has], [50, 90, 100]).tolist())),
                           runs_saturated=int((sat[has] > 0).sum()),
                           time_saturated_mean=float(np.nanmean(sat[has])),
                           time_saturated_max=float(np.nanmax(sat[has])),
                           fraction_converged_saturated=float(conv[has & (sat > 0)].mean())
                           if (has & (sat > 0)).any() else math.nan)
        out["cells"].append(dict(label=label, thrusters=thr, runs=int(m.sum()), converged=int(conv.sum()),
                                 fraction_converged=float(conv.mean()) if m.any() else math.nan,
                                 diverged=int((col["status"][m] == 1).sum()),
                                 failed=int((col["status"][m] == 2).sum()),
                                 compiled=int((col["path"][m] == 1).sum()),
                                 settling_percentiles=dict(zip(["p5", "p50", "p90", "p99", "max"], pct)),
                                 slowest=slow))
    if saddles is not None and "done" in saddles and (sad["done"] == 1).any():
        rows = []
        for j in range(saddles.sizes["case"]):
            c = int(sad["cell"][j])
            rows.append(dict(cell=labels[c] if 0 <= c < len(labels) else c, saddle=int(sad["saddle"][j]),
                             left=bool(sad["left_saddle"][j]), escape_time=float(sad["escape_time"][j]),
                             converged=bool(sad["converged"][j]),
                             settling_time=float(sad["settling_time"][j]),
                             final_attitude_error_deg=float(sad["final_attitude_error_deg"][j])))
        out["saddles"] = rows
    return out


_SADDLE_NAMES = {1: "diag(1,-1,-1)", 2: "diag(-1,1,-1)", 3: "diag(-1,-1,1)"}


def _settled(t: float, prefix: str = "") -> str:
    """A settling time for the text summary: NaN is a run that never settled."""
    return f"{prefix}{t:.2f} s" if math.isfinite(t) else "not settled"


def _start(run: dict) -> str:
    """A run's initial rotation: angle and axis (no axis for the identity, whose axis is NaN)."""
    if not math.isfinite(run["initial_angle_deg"]):
        return "initial attitude not recorded"
    if all(math.isfinite(a) for a in run["initial_axis"]):
        return f"angle {run['initial_angle_deg']:.1f} deg, axis {run['initial_axis']}"
    return f"angle {run['initial_angle_deg']:.1f} deg"


def report(summary: dict) -> str:
    """The summary as text (printed by ``auvtrack sweep``)."""
    if not isinstance(summary, dict) or not {"runs", "of", "cells"} <= summary.keys():
        raise ConfigError(f"summary: expected the dict summarize() returns, got {describe(summary)}")
    lines = [f"runs       {summary['runs']} of {summary['of']} finished"]
    for c in summary["cells"]:
        p = c["settling_percentiles"]
        lines.append(f"{c['label']}: {c['runs']} runs, converged {c['converged']} "
                     f"({100 * c['fraction_converged']:.2f} %), diverged {c['diverged']}, failed {c['failed']}, "
                     f"compiled {c['compiled']}")
        lines.append(f"    settling time [s]: p5 {p['p5']:.2f}  median {p['p50']:.2f}  p90 {p['p90']:.2f}  "
                     f"p99 {p['p99']:.2f}  max {p['max']:.2f}" if math.isfinite(p["max"]) else
                     "    settling time [s]: no run settled")
        t = c.get("thrusters")
        if t is not None:
            u = t["peak_use_percentiles"]
            lines.append(f"    thrusters: peak use (of the limit) median {100 * u['p50']:.1f} %  p90 {100 * u['p90']:.1f} %"
                         f"  max {100 * u['max']:.1f} % (peak thrust {t['peak_thrust_max']:.1f} N); saturated in "
                         f"{t['runs_saturated']} runs ({100 * t['runs_saturated'] / max(1, t['runs']):.2f} %), "
                         f"time saturated mean {100 * t['time_saturated_mean']:.2f} %  max "
                         f"{100 * t['time_saturated_max']:.1f} %")
        lines.append("    slowest: " + "; ".join(
            f"run {s['run']} {_settled(s['settling_time'])} ({_start(s)})" for s in c["slowest"][:3]))
    if "saddles" in summary:
        lines.append("saddle starts (Lemma 1, tiny perturbation):")
        for r in summary["saddles"]:
            lines.append(f"    {str(r['cell']):24s} Q0 ~ {_SADDLE_NAMES[r['saddle']]:14s} left {'yes' if r['left'] else 'NO '}"
                         + (f" (attitude error < 90 deg at {r['escape_time']:.2f} s)" if math.isfinite(r["escape_time"])
                            else " (attitude error >= 90 deg to the end)") + ", converged "
                         f"{'yes' if r['converged'] else 'NO'}, {_settled(r['settling_time'], 'settled ')}, final "
                         f"{r['final_attitude_error_deg']:.2g} deg")
    return "\n".join(lines)


def figure(ds, path: str | Path, title: str | None = None) -> Path:
    """Convergence time over the initial rotation axis (azimuth/elevation) and angle, one
    row per grid cell; runs that did not converge are drawn as black crosses.

    ``path`` is checked before drawing (:func:`auvtrack.io.files.check_output_path`): a
    figure suffix (``.png``, ``.pdf``, ...; :class:`~auvtrack.errors.ConfigError` without
    one), an existing writable folder, not a folder or a FIFO
    (:class:`~auvtrack.errors.ResultFileError`). Returns the path written."""
    from ..io.files import as_path, check_output_path, figure_formats
    from ..plotting.checks import check_title
    from ..plotting.figures import save_figure

    _check_dataset("ds", ds)
    check_title(title)
    if isinstance(path, str) and path == "":
        raise ConfigError("figure: expected a file path, got an empty string")
    p = check_output_path(path, "figure", figure_formats(as_path("figure", path).suffix))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    col = _Columns(ds)
    done = col["done"] == 1
    cells = col["cell"]
    labels = _cell_labels(ds, col)
    n = len(labels)
    fig, axes = plt.subplots(n, 2, figsize=(11, 3.6 * n), squeeze=False)
    for c in range(n):
        m = done & (cells == c)
        ang = col["initial_rotation_angle_deg"][m]
        ax3 = col["initial_rotation_axis"][m]
        ts = col["settling_time"][m]
        conv = col["converged"][m] == 1
        az = np.degrees(np.arctan2(ax3[:, 1], ax3[:, 0]))
        el = np.degrees(np.arcsin(np.clip(ax3[:, 2], -1, 1)))
        a0, a1 = axes[c]
        sc = a0.scatter(ang[conv], ts[conv], s=3, c=ts[conv], cmap="viridis")
        a0.scatter(ang[~conv], np.full((~conv).sum(), np.nanmax(ts) if np.isfinite(ts).any() else 0), marker="x",
                   color="k", s=12, label="not converged")
        a0.set_xlabel("initial rotation angle of Q(0) [deg]")
        a0.set_ylabel("settling time [s]")
        a0.set_title(f"{labels[c]}: {conv.sum()}/{m.sum()} converged")
        a1.scatter(az[conv], el[conv], s=3, c=ts[conv], cmap="viridis")
        a1.scatter(az[~conv], el[~conv], marker="x", color="k", s=12)
        a1.set_xlabel("axis azimuth [deg]")
        a1.set_ylabel("axis elevation [deg]")
        a1.set_xlim(-180, 180)
        a1.set_ylim(-90, 90)
        fig.colorbar(sc, ax=a1, label="settling time [s]")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return save_figure(fig, p, dpi=110)
