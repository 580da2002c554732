"""Overlay figure of several runs of one scenario (``auvtrack compare``)."""

from __future__ import annotations

import numpy as np

from .checks import check_results, check_title
from .figures import _pyplot

__all__ = ["comparison_figure"]


def comparison_figure(results: dict, title: str | None = None):
    """Position error, attitude error, peak thrust use (or ``|force|``) and ``|torque|`` over time,
    one line per controller. ``results`` maps a label to a SimulationResult."""
    check_results("results", results)
    check_title(title)
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), constrained_layout=True, sharex=True)
    for i, (name, res) in enumerate(results.items()):
        col = f"C{i % 10}"
        t = res.t
        axes[0, 0].semilogy(t, np.maximum(res.position_error, 1e-9), color=col, label=name)
        axes[0, 1].plot(t, np.degrees(res.attitude_error), color=col, label=name)
        use = res.thrust_use_over_time()
        if use is not None:
            axes[1, 0].plot(t, 100 * use, color=col, label=name)
        else:
            axes[1, 0].plot(t, np.linalg.norm(res.force_b, axis=1), color=col, label=name)
        axes[1, 1].plot(t, np.linalg.norm(res.torque_b, axis=1), color=col, label=name)
    any_thr = any(r.thrusters["names"] for r in results.values())
    axes[0, 0].set(ylabel="position error |x| [m]", title="Position error")
    axes[0, 1].set(ylabel="attitude error [deg]", title="Attitude error (rotation angle of Q)")
    if any_thr:
        axes[1, 0].axhline(100, color="k", ls="--", lw=1, label="thrust limit")
        axes[1, 0].set(ylabel="largest thruster use [% of limit]", title="Thrust against limits")
    else:
        axes[1, 0].set(ylabel="|force| applied [N]", title="Applied force")
    axes[1, 1].set(ylabel="|torque| applied [N m]", title="Applied torque")
    for ax in axes.flat:
        ax.legend(fontsize=8)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    return fig
