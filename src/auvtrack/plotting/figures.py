"""Figures from a :class:`~auvtrack.sim.SimulationResult`; each function returns a Figure.

matplotlib is imported only when a figure is made. :func:`tracking_figure` and
:func:`disturbance_figure` draw on a bare :class:`matplotlib.figure.Figure` with the Agg
canvas (pyplot is not imported) unless pyplot is already in use, in which case they are
ordinary pyplot figures (``plt.show()`` works). They are kept cheap to draw: fixed margins
instead of constrained layout, titles at a fixed height, decades only on log axes, lines
of at most :data:`MAX_POINTS` samples (:func:`thinned`); a results file is read for them
with only :data:`FIGURE_VARIABLES`, decimated (``SimulationResult.load(path,
variables=FIGURE_VARIABLES, max_points=MAX_POINTS)``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import AuvtrackError, ConfigError, ResultFileError, describe

__all__ = ["tracking_figure", "disturbance_figure", "save_figure", "FIGURE_VARIABLES", "MAX_POINTS"]

#: the result variables the tracking and disturbance figures draw (all that they read)
FIGURE_VARIABLES = ("p_n", "ref_p_n", "attitude_error", "x", "V", "dissipated", "force_b", "torque_b", "thrust",
                    "saturated", "force_demand_b", "torque_demand_b", "phi_u", "phi_comp", "tau_u", "tau_comp",
                    "disturbance_bound_ratio", "current_bound_ratio", "V_bar")


def _subplots(nrows: int, ncols: int, figsize: tuple[float, float]):
    """A figure with a grid of axes: through pyplot when pyplot is already in use, else a
    bare Figure on the Agg canvas (no pyplot import, no figure manager)."""
    import sys

    if "matplotlib.pyplot" in sys.modules:
        fig, axes = _pyplot().subplots(nrows, ncols, figsize=figsize, squeeze=False)
        return fig, axes
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:  # pragma: no cover - depends on the installation
        raise AuvtrackError("figures need matplotlib: pip install 'auvtrack[plot]'") from None
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, squeeze=False)


def _title(ax, text: str) -> None:
    # a fixed title height: skips matplotlib's automatic placement (a third of the draw time)
    ax.set_title(text, y=1.0)


_SUPERSCRIPT = str.maketrans("-0123456789", "\u207b\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079")


def _decade_label(value: float, pos=None) -> str:
    """``10^k`` with a Unicode superscript exponent: plain text, as matplotlib's mathtext
    label looks, without parsing mathtext (0.15 s per figure); "" between decades."""
    if not (value > 0 and np.isfinite(value)):
        return ""
    k = float(np.log10(value))
    e = round(k)
    return "10" + str(int(e)).translate(_SUPERSCRIPT) if abs(k - e) < 1e-9 else ""


def _log_decades(ax) -> None:
    """Decade ticks only on a log y axis, labelled ``10^k`` as plain text (minor ticks
    and mathtext labels cost more to draw than the lines)."""
    from matplotlib.ticker import FuncFormatter, NullLocator

    ax.yaxis.set_minor_locator(NullLocator())
    ax.yaxis.set_major_formatter(FuncFormatter(_decade_label))


def _pyplot():
    try:
        import matplotlib
    except ImportError:  # pragma: no cover - depends on the installation
        raise AuvtrackError("figures need matplotlib: pip install 'auvtrack[plot]'") from None
    if "matplotlib.pyplot" not in __import__("sys").modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


MAX_POINTS = 2000  # samples drawn per line; the results file keeps every sample


def thinned(result, max_points: int = MAX_POINTS):
    """``result`` with every k-th sample (and the last), so that at most ``max_points``
    are drawn: a figure of a long run draws in a fraction of the time and looks the same
    at screen resolution (spikes shorter than k samples may be missed; the files and the
    summary use every sample). The same choice of samples as ``read_result(...,
    max_points=...)`` reading a file (:func:`auvtrack.io.thin_indices`)."""
    from ..io.netcdf import thin_indices

    n = len(result.t)
    if n <= max_points or not hasattr(result, "arrays"):
        return result
    step, last = thin_indices(n, max_points)
    idx = np.arange(0, n, step)
    return result[np.r_[idx, n - 1] if last else idx]


def tracking_figure(result, title: str | None = None):
    """Position against reference, attitude error, V(t), forces and torques; with thrusters
    also each thruster against its limits and the demanded against the applied wrench."""
    from .checks import check_result, check_title

    check_result("result", result)
    check_title(title)
    result = thinned(result)
    t = result.t
    names = tuple(getattr(result, "thrusters", {}).get("names", ()))
    ncol = 3 if names else 2
    fig, axes = _subplots(2, ncol, (6 * ncol, 8))
    fig.subplots_adjust(left=0.3 / ncol, right=1 - 0.3 / ncol, bottom=0.065, top=0.915, wspace=0.42, hspace=0.3)
    ax = axes[0, 0]
    for i, (lab, col) in enumerate(zip("NED", ("C0", "C1", "C2"))):
        ax.plot(t, _finite(result.p_n[:, i]), color=col, label=f"{lab} vehicle")
        ax.plot(t, _finite(result.ref_p_n[:, i]), color=col, ls="--", lw=1, label=f"{lab} reference")
    ax.set(xlabel="t [s]", ylabel="position [m] (NED)")
    _title(ax, "Position against reference")
    ax.legend(ncol=3, fontsize=8)

    ax = axes[0, 1]
    ax.plot(t, _finite(np.degrees(result.attitude_error)), color="C3", label="attitude error |log Q|")
    ax.set(xlabel="t [s]", ylabel="attitude error [deg]")
    _title(ax, "Attitude error and position error")
    ax2 = ax.twinx()
    ax2.plot(t, _finite(result.position_error), color="C0", ls="-.", label="|x| position error")
    ax2.set_ylabel("position error [m]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=8)

    ax = axes[1, 0]
    Vf = np.where(np.isfinite(result.V), result.V, np.nan)  # a diverged run may hold NaN / inf
    V0 = float(Vf[0]) if len(Vf) and np.isfinite(Vf[0]) else 1.0
    pos = np.isfinite(Vf) & (Vf > 0)
    floor = max(float(np.min(Vf[pos])) if np.any(pos) else 1e-12, 1e-12 * V0)
    top = max(float(np.max(Vf[pos])) if np.any(pos) else V0, V0, floor)
    ax.semilogy(t, np.where(pos, Vf, np.nan), color="C4", label="V(t), eq. (12)")
    budget = V0 - np.where(np.isfinite(result.dissipated), result.dissipated, np.nan)
    # V(0) - int(v'L v + w'L w) equals V(t) (Theorem 1) up to integration error; shown while meaningful
    shown = np.where(budget > 1e-3 * V0, budget, np.nan)
    ax.semilogy(t, shown, color="k", ls=":", lw=1.2, label="V(0) - integral of v'L v + w'L w")
    if top < 1e300:  # V may rise (disturbances, saturation): the limits follow it, not only V(0)
        ax.set_ylim(0.5 * floor, 2.0 * max(V0, top, floor))
    ax.set(xlabel="t [s]", ylabel="V [J]")
    _title(ax, "Lyapunov function")
    _log_decades(ax)
    ax.legend(fontsize=8)

    ax = axes[1, 1]
    for i, lab in enumerate("xyz"):
        ax.plot(t, _finite(result.force_b[:, i]), label=f"force {lab} [N]")
    ax.set(xlabel="t [s]", ylabel="force [N] (body FRD)")
    _title(ax, "Control force and torque")
    ax3 = ax.twinx()
    for i, lab in enumerate("xyz"):
        ax3.plot(t, _finite(result.torque_b[:, i]), ls="--", lw=1, label=f"torque {lab} [N m]")
    ax3.set_ylabel("torque [N m]")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax3.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, ncol=2, fontsize=7)

    if names:
        _thrust_panel(axes[0, 2], result, names)
        ax = axes[1, 2]
        ax.plot(t, np.linalg.norm(result.force_demand_b, axis=1), color="C0", ls="--", label="|force| demanded")
        ax.plot(t, np.linalg.norm(result.force_b, axis=1), color="C0", label="|force| applied")
        ax4 = ax.twinx()
        ax4.plot(t, np.linalg.norm(result.torque_demand_b, axis=1), color="C3", ls="--", label="|torque| demanded")
        ax4.plot(t, np.linalg.norm(result.torque_b, axis=1), color="C3", label="|torque| applied")
        ax.set(xlabel="t [s]", ylabel="|force| [N]")
        _title(ax, "Demanded against applied wrench")
        ax4.set_ylabel("|torque| [N m]")
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax4.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, fontsize=7)

    info = result.info
    fig.suptitle(title or f"{info.vehicle}: {info.trajectory} "
                 f"[{result.status}]", fontsize=11)
    return fig


def _thrust_panel(ax, result, names) -> None:
    """Each thruster's thrust with its forward and reverse limits (dashed); shaded where
    the demanded wrench was out of reach."""
    t = result.t
    hi, lo = result.thrusters["thrust_max"], result.thrusters["thrust_min"]
    for i, name in enumerate(names):
        ax.plot(t, result.thrust[:, i], lw=1, color=f"C{i % 10}", label=name)
    for lim in sorted(set(np.round(hi, 6)) | set(np.round(lo, 6))):
        ax.axhline(lim, color="k", ls="--", lw=0.8)
    sat = np.nan_to_num(result.saturated) > 0.5
    if sat.any():
        ax.fill_between(t, 0, 1, where=sat, transform=ax.get_xaxis_transform(), color="r", alpha=0.12,
                        label="demand out of reach")
    ax.set(xlabel="t [s]", ylabel="thrust [N]")
    _title(ax, "Thruster commands against their limits (dashed)")
    ax.legend(ncol=3, fontsize=7)


def disturbance_figure(result, title: str | None = None):
    """Uncertain inputs against their compensation: phi_u vs phi_u^c, tau_u vs tau_u^c,
    the compensation errors, and V with V_bar (eq. (33), errata)."""
    from .checks import check_result, check_title

    check_result("result", result)
    check_title(title)
    result = thinned(result)
    t = result.t
    fig, axes = _subplots(2, 2, (12, 8))
    fig.subplots_adjust(left=0.07, right=0.93, bottom=0.065, top=0.915, wspace=0.4, hspace=0.3)
    for ax, actual, comp, name, unit in ((axes[0, 0], _finite(result.phi_u), _finite(result.phi_comp), "phi", "N"),
                                         (axes[0, 1], _finite(result.tau_u), _finite(result.tau_comp), "tau", "N m")):
        for i, (lab, col) in enumerate(zip("xyz", ("C0", "C1", "C2"))):
            ax.plot(t, actual[:, i], color=col, label=f"{name}_u {lab}")
            ax.plot(t, comp[:, i], color=col, ls="--", lw=1, label=f"{name}_u^c {lab}")
        ax.set(xlabel="t [s]", ylabel=f"[{unit}] (body FRD)")
        _title(ax, f"{'Force' if name == 'phi' else 'Moment'}: disturbance (solid) and compensation (dashed)")
        ax.legend(ncol=3, fontsize=7)
    ax = axes[1, 0]
    pt = _finite(np.linalg.norm(result.phi_tilde, axis=1))
    tt = _finite(np.linalg.norm(result.tau_tilde, axis=1))
    ax.semilogy(t, np.where(pt > 0, pt, np.nan), label="|phi_u - phi_u^c| [N]")
    ax.semilogy(t, np.where(tt > 0, tt, np.nan), label="|tau_u - tau_u^c| [N m]")
    ratio = _finite(np.fmax(result.disturbance_bound_ratio, result.current_bound_ratio))
    if np.any(np.isfinite(ratio)):
        ax2 = ax.twinx()
        ax2.plot(t, ratio, color="k", lw=1, label="size / declared bound")
        ax2.axhline(1.0, color="r", ls=":", lw=1)
        ax2.set_ylabel("size / declared bound")
        ax2.legend(loc="upper right", fontsize=8)
    ax.set(xlabel="t [s]", ylabel="compensation error")
    _title(ax, "Compensation errors")
    _log_decades(ax)
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[1, 1]
    ax.semilogy(t, np.where(_finite(result.V) > 0, _finite(result.V), np.nan), color="C4", label="V, eq. (12)")
    ax.semilogy(t, np.where(_finite(result.V_bar) > 0, _finite(result.V_bar), np.nan), color="C5", ls="--", label="V_bar, eq. (33) (errata)")
    ax.set(xlabel="t [s]", ylabel="[J]")
    _title(ax, "Lyapunov functions")
    _log_decades(ax)
    ax.legend(fontsize=8)
    info = result.info
    fig.suptitle(title or f"{info.vehicle}: disturbances, compensation: {info.compensator}",
                 fontsize=11)
    return fig


#: values beyond this magnitude are left out of figures like inf and NaN: matplotlib cannot
#: place ticks on an axis that spans +-1e308 ("arange: cannot compute length", "Axis limits
#: -inf, inf"); a run that diverges passes through such values before it overflows
PLOT_LIMIT = 1e15


def _finite(a):
    """``a`` with inf, and values beyond :data:`PLOT_LIMIT`, replaced by NaN."""
    a = np.asarray(a, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.where(np.abs(a) <= PLOT_LIMIT, a, np.nan)


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Save atomically (temporary file then rename, SIGINT / SIGTERM deferred; see
    :mod:`auvtrack.io.atomic`) and close the figure. The format is the path's suffix
    (it must have one of the canvas's formats, as the CLI requires: :class:`ConfigError`
    otherwise); a path that cannot be written (a folder, a FIFO, a missing folder, not a
    str or path) raises :class:`ResultFileError` naming the figure; ``dpi`` is an integer from 1
    to :data:`~auvtrack.plotting.checks.MAX_DPI` (ArgumentTypeError / ParameterError naming
    it, before anything is written). Returns ``path``."""
    import sys

    from ..io.atomic import atomic_write
    from ..io.files import check_output_path

    if not (hasattr(fig, "savefig") and hasattr(fig, "canvas")):  # before the finally: close(None) closes
        raise ConfigError(f"fig: expected a matplotlib Figure, got {describe(fig)}")  # the current figure
    try:
        from .checks import check_dpi

        dpi = check_dpi(dpi)  # 10**400 had been a ResultFileError "could not be written: int too large"
        path = check_output_path(path, "figure", dict(fig.canvas.get_supported_filetypes()))
        fmt = path.suffix.lower().lstrip(".")
        try:
            # PNG: zlib level 1 (the default 6 spends 0.1 s more for files ~8 % smaller)
            extra = {"pil_kwargs": {"compress_level": 1}} if fmt == "png" else {}
            atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt, **extra))
        except Exception as exc:
            raise ResultFileError(f"figure {describe(str(path))}: could not be written: {exc}") from exc
    finally:
        if "matplotlib.pyplot" in sys.modules:  # a pyplot figure: release it (a bare Figure needs nothing)
            sys.modules["matplotlib.pyplot"].close(fig)
    return path
