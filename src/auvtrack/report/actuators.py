"""Section "actuator limits": the paper's guarantee assumes the demanded wrench is applied
("provided that actuator bounds are not exceeded"). ``large_error_flip`` (quadratic
position potential, eq. (12)) and ``large_error_flip_bounded`` (saturated potential with
a declared force bound, docs/bounded_law.md) fly the same start with the BlueROV2's eight
T200 thrusters; ``large_error_flip`` with ideal actuation shows the unconstrained demand.
"""

from __future__ import annotations

import numpy as np

from ..plotting import tracking_figure
from .document import Numbers, Section, Table, save_figure_files
from .theorem1 import identity_metrics

__all__ = ["build"]


def build(ctx) -> Section:
    """The actuator-limits section (see the module docstring)."""
    n = Numbers("actuators")
    quad_sc = ctx.shortened("large_error_flip")
    bnd_sc = ctx.shortened("large_error_flip_bounded")
    runs = {"quadratic potential, thrusters": (quad_sc, ctx.run("large_error_flip", quad_sc)),
            "saturated potential, thrusters": (bnd_sc, ctx.run("large_error_flip_bounded", bnd_sc)),
            "quadratic potential, ideal": (quad_sc, ctx.run("large_error_flip/ideal", quad_sc, ideal=True))}
    rows, summ = [], {}
    for label, (sc, res) in runs.items():
        s = res.summary()
        th = s.thrusters
        summ[label] = s
        rows.append([sc.scenario.name, label, sc.simulation.duration, sc.simulation.dt, s.peak_force_demand,
                     s.peak_torque_demand, s.peak_force, None if th is None else 100 * th.peak_use,
                     None if th is None else 100 * th.saturated_fraction, identity_metrics(res)["residual_max"],
                     s.settling_time, s.final_position_error, s.final_attitude_error_deg,
                     "converged" if s.converged else s.status])
    table = Table("actuators", "The same large-error start (about 6 m and 170 degrees off) with the quadratic and "
                  "the saturated position potential: demanded and applied wrench, thruster use against the limits, "
                  "time saturated, residual of the Theorem 1 identity, settling",
                  ["scenario", "law, actuation", "duration [s]", "dt [s]", "peak demanded |force| [N]",
                   "peak demanded |torque| [N m]", "peak applied |force| [N]", "peak thruster use [%]",
                   "time saturated [%]", "max residual of V' identity [W]", "settling time [s]",
                   "final position error [m]", "final attitude error [deg]", "status"], rows)
    q, b, i = (summ[k] for k in runs)
    bound = bnd_sc.controller.potential.force_bound

    def settle(s, key: str) -> str:
        if s.settling_time is None:
            return "does not settle within the run"
        return f"settles after {n(key, s.settling_time, 's', '.1f', 'settling time, ' + key)}"

    claim = ("The introduction promises practically global asymptotic tracking \"provided that actuator bounds are not "
             "exceeded\"; the analysis assumes the demanded wrench is applied. A bounded Phi' gives a bounded torque, "
             "but the quadratic position term N x of (8) grows with the offset.")
    quad_sat = n("quad_sat", 100 * q.thrusters.saturated_fraction, "%", ".1f", "time saturated, quadratic")
    bnd_use = n("bnd_use", 100 * b.thrusters.peak_use, "%", ".0f", "peak thruster use, saturated potential")
    bnd_sat = n("bnd_sat", 100 * b.thrusters.saturated_fraction, "%", ".1f", "time saturated, saturated potential")
    finding = (f"From the same start the quadratic potential demands up to "
               f"{n('quad_demand', q.peak_force_demand, 'N', '.3g', 'peak demanded force, quadratic')} "
               f"(ideal actuation: {n('ideal_demand', i.peak_force_demand, 'N', '.3g', 'peak force, ideal')}); the "
               f"thrusters deliver at most {n('quad_applied', q.peak_force, 'N', '.3g', 'peak applied force')} and "
               f"are saturated {quad_sat} of the time"
               + (", outside the paper's assumption" if q.thrusters.saturated_fraction > 0 else "")
               + f"; the run {settle(q, 'quad_settle')}. The saturated potential "
               f"(|grad U| < {n('force_bound', bound, 'N', '.3g', 'declared force bound')}) demands at most "
               f"{n('bnd_demand', b.peak_force_demand, 'N', '.3g', 'peak demanded force, saturated potential')}, "
               f"uses {bnd_use} of the limits, saturates {bnd_sat} of the time and {settle(b, 'bnd_settle')}.")
    figs = [_figure(ctx, runs),
            save_figure_files(tracking_figure(runs["saturated potential, thrusters"][1],
                                              title="large_error_flip_bounded: thrusters against their limits"),
                              ctx.out, "actuators_bounded_tracking",
                              "The bounded law with the thrusters: position, errors, V, wrench, each thruster against "
                              "its limits and the demanded against the applied wrench (auvtrack.plotting."
                              "tracking_figure)")]
    return Section("actuators", "Actuator limits and the bounded law", claim, finding, n, figs, [table])


def _figure(ctx, runs):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for k, (label, (sc, res)) in enumerate(runs.items()):
        col = f"C{k}"
        if res.thrusters["names"]:
            axes[0].plot(res.t, 100 * res.thrust_use_over_time(), color=col, lw=1, label=label)
        axes[1].plot(res.t, np.linalg.norm(res.force_demand_b, axis=1), color=col, lw=1, label=f"{label}: demanded")
        axes[2].semilogy(res.t, np.maximum(np.asarray(res.position_error), 1e-9), color=col, lw=1, label=label)
    axes[0].axhline(100.0, color="k", ls="--", lw=1, label="thrust limit")
    axes[0].set(xlabel="t [s]", ylabel="largest thruster use [% of its limit]", title="Thrusters against their limits")
    axes[1].set(xlabel="t [s]", ylabel="|force| [N]", title="Demanded force", yscale="log")
    axes[2].set(xlabel="t [s]", ylabel="|x| [m]", title="Position error")
    for ax in axes:
        ax.legend(fontsize=7)
    return save_figure_files(fig, ctx.out, "actuators_limits",
                             "Quadratic against saturated position potential from the same large error: thruster use, "
                             "demanded force, position error")
