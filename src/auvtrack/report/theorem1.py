"""Section "Theorem 1": tracking from large initial errors, ``V(t)`` of eq. (12) and the
identity ``V' = -v'L_nu v - w'L_Om w`` (errata) along the closed loop.

``V'`` is the recorded ``V_dot``: the chain rule of V along the *plant's* state
derivative (:func:`auvtrack.control.lyapunov.lyapunov_rate`), independent of the control
law; the dissipation ``v'L_nu v + w'L_Om w`` is computed from the errors. Their sum is the
residual of the identity. With the zero-order hold the identity holds at each control
instant (the recorded samples), where the held control equals the law.
"""

from __future__ import annotations

import numpy as np

from ..models import load_vehicle
from .document import Numbers, Section, Table, save_figure_files
from .runs import finite_max

__all__ = ["identity_metrics", "build"]


def identity_metrics(res) -> dict[str, float]:
    """Residual of ``V' = -dissipation``, monotonicity of V and the energy balance of a run.

    Returns
    -------
    dict
        ``residual_max`` [W] (max ``|V' + v'L_nu v + w'L_Om w|``), ``residual_rel`` (over the
        largest dissipation), ``dV_max_rel`` (largest ``V[k+1] - V[k]`` over ``V(0)``),
        ``balance_rel`` (max ``|V(t) + int dissipation - V(0)|`` over ``V(0)``), ``V0``, ``V_end`` [J].
    """
    r = np.abs(np.asarray(res.V_dot) + np.asarray(res.dissipation))
    diss = finite_max(res.dissipation)
    V = np.asarray(res.V)
    V0 = float(V[0])
    dV = np.diff(V)
    return dict(residual_max=finite_max(r), residual_rel=finite_max(r) / diss if diss > 0 else float("nan"),
                dV_max_rel=max(finite_max(dV), 0.0) / V0, V0=V0, V_end=float(V[-1]),
                balance_rel=finite_max(np.abs(V + np.asarray(res.dissipated) - V0)) / V0)


def _row(label: str, actuation: str, sc, res) -> list:
    s = res.summary()
    m = identity_metrics(res)
    th = s.thrusters
    return [label, actuation, sc.simulation.duration, sc.simulation.dt, float(np.degrees(res.attitude_error[0])),
            float(res.position_error[0]), m["V0"], m["V_end"], m["residual_max"], m["residual_rel"], m["dV_max_rel"],
            m["balance_rel"], None if th is None else 100 * th.saturated_fraction, s.final_position_error,
            s.final_attitude_error_deg, s.settling_time, "converged" if s.converged else s.status]


def _figures(ctx, runs):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for i, (label, res) in enumerate(runs.items()):
        V = np.asarray(res.V)
        col = f"C{i}"
        axes[0].semilogy(res.t, np.where(V > 0, V, np.nan), color=col, label=f"V(t), {label}")
        budget = V[0] - np.asarray(res.dissipated)
        axes[0].semilogy(res.t, np.where(budget > 1e-3 * V[0], budget, np.nan), color=col, ls=":", lw=1.2,
                         label="V(0) - int(v'L v + w'L w)" if i == 0 else None)
        axes[1].plot(res.t, res.V_dot, color=col, lw=1, label=f"V' (chain rule), {label}")
        axes[1].plot(res.t, -np.asarray(res.dissipation), color="k", ls=":", lw=1,
                     label="-(v'L_nu v + w'L_Om w)" if i == 0 else None)
    axes[0].set(xlabel="t [s]", ylabel="V [J]", title="Lyapunov function (12)")
    axes[1].set(xlabel="t [s]", ylabel="[W]", title="V' against -v'L_nu v - w'L_Om w", yscale="symlog")
    for ax in axes:
        ax.legend(fontsize=7)
    f1 = save_figure_files(fig, ctx.out, "theorem1_lyapunov",
                           "Left: V(t) (solid) and V(0) minus the integrated dissipation (dotted, drawn down to "
                           "1e-3 V(0)): they coincide when the demand is applied (Theorem 1) and part with the "
                           "thrusters. Right: V'(t) by the chain rule along the plant against -v'L_nu v - w'L_Om w "
                           "(dotted)")
    fig, ax = plt.subplots(figsize=(11, 3.8), constrained_layout=True)
    for i, (label, res) in enumerate(runs.items()):
        r = np.abs(np.asarray(res.V_dot) + np.asarray(res.dissipation))
        ax.semilogy(res.t, np.where(r > 0, r, np.nan), color=f"C{i}", lw=1, label=label)
    ax.set(xlabel="t [s]", ylabel="|V' + v'L_nu v + w'L_Om w| [W]",
           title="Residual of the identity of Theorem 1 (rounding when the demand is applied)")
    ax.legend(fontsize=8)
    f2 = save_figure_files(fig, ctx.out, "theorem1_residual",
                           "Residual of V' = -v'L_nu v - w'L_Om w at every recorded control instant; zero samples "
                           "(exact cancellation) are not drawn")
    return [f1, f2]


def build(ctx) -> Section:
    """The Theorem 1 section (see the module docstring)."""
    n = Numbers("theorem1")
    flip_sc = ctx.shortened("large_error_flip")
    roll_sc = ctx.shortened("flip", cap=27.0)  # quick: the flip ends at 25 s
    runs = {"large_error_flip, ideal": ctx.run("large_error_flip/ideal", flip_sc, ideal=True),
            "flip, ideal": ctx.run("flip/ideal", roll_sc, ideal=True),
            "large_error_flip, thrusters": ctx.run("large_error_flip", flip_sc)}
    rows = [_row("large_error_flip", "ideal (demand applied)", flip_sc, runs["large_error_flip, ideal"]),
            _row("flip", "ideal (demand applied)", roll_sc, runs["flip, ideal"]),
            _row("large_error_flip", "8 T200 thrusters", flip_sc, runs["large_error_flip, thrusters"])]
    table = Table("theorem1", "Theorem 1 along three runs: initial errors, V, the residual of V' = -v'L_nu v - "
                  "w'L_Om w (absolute and over the largest dissipation), the largest increase of V and the energy "
                  "balance |V(t) + int dissipation - V(0)| (both over V(0)), final errors",
                  ["scenario", "actuation", "duration [s]", "dt [s]", "initial attitude error [deg]",
                   "initial position error [m]", "V(0) [J]", "V(end) [J]", "max residual [W]", "residual / max diss",
                   "max V increase / V(0)", "balance error / V(0)", "time saturated [%]", "final position error [m]",
                   "final attitude error [deg]", "settling time [s]", "status"], rows)
    ideal = [runs["large_error_flip, ideal"], runs["flip, ideal"]]
    mi = [identity_metrics(r) for r in ideal]
    mt = identity_metrics(runs["large_error_flip, thrusters"])
    si = [r.summary() for r in ideal]
    st = runs["large_error_flip, thrusters"].summary()
    rel = max(m["residual_rel"] for m in mi)
    taus = [t.time_constant_s for t in load_vehicle(flip_sc.vehicle.name).thrusters
            if getattr(t, "time_constant_s", None) is not None]
    lag = max(taus) if taus else 0.0
    all_conv = all(s.converged for s in si)
    claim = ("Theorem 1: without disturbances the law (8)-(9) gives V' = -v'L_nu v - w'L_Om w <= 0 for V of (12), "
             "and the tracking errors converge to (0, I, 0, 0) from almost every initial state, however large "
             "(the demanded wrench being applied).")
    att0 = n("att0", float(np.degrees(ideal[0].attitude_error[0])), "deg", ".0f", "initial attitude error")
    pos0 = n("pos0", float(ideal[0].position_error[0]), "m", ".2f", "initial offset")
    res_rel = n("residual_rel", rel, "", ".1e", "largest residual over the largest dissipation, ideal")
    dv_rel = n("dV_rel", max(m["dV_max_rel"] for m in mi), "", ".1e", "largest V increase over V(0), ideal")
    fin_p = n("final_pos", max(s.final_position_error for s in si), "m", ".1e", "largest final position error")
    fin_a = n("final_att", max(s.final_attitude_error_deg for s in si), "deg", ".1e", "largest final attitude error")
    sat = n("sat", 100 * st.thrusters.saturated_fraction, "%", ".1f", "time saturated with thrusters")
    finding = (f"From a {att0} attitude error and {pos0} offset (large_error_flip) and through a 180-degree roll flip "
               f"of the reference (flip), the identity holds to {res_rel} of the dissipation, V never increases by "
               f"more than {dv_rel} of V(0), and the final errors are {fin_p} and {fin_a}"
               + (" (both runs converged), as the theorem says. " if all_conv else
                  " - NOT all runs converged within their duration. ")
               + f"With the BlueROV2's thrusters, whose thrust lags the command by "
               f"{n('lag', lag, 's', '.2g', 'thruster time constant')} and whose limits the demand exceeds {sat} of "
               f"the time, the identity fails by up to "
               f"{n('residual_thr', mt['residual_max'], 'W', '.3g', 'largest residual with thrusters')}: the theorem "
               f"assumes the demand is applied, which real thrusters do not do.")
    return Section("theorem1", "Theorem 1: large initial errors, V and V'", claim, finding, n, _figures(ctx, runs),
                   [table])
